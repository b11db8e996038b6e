"""The seed paper's unicycle (Kapitanyuk et al. 2017, eq. 1), for its kinematic results.

p_dot = s m(alpha) + w,  alpha_dot = u,  with constant speed s, wind w
and the turn rate u taken directly from the command's ``heading_rate_cmd_rad_s``
(there is no roll: the unicycle turns at any rate).  Under a zero-order hold of u
the motion is integrated exactly (arcs of a circle plus the drift w t), so for a
constant wind (the paper's case) the step size does not change the trajectory; a
varying wind (:class:`~uavguide.sim.wind.WindModel`) is held over each step.
Altitude stays constant.
"""

from __future__ import annotations

import math

from uavguide.geometry.angles import wrap_pi_exact
from uavguide.sim.model import FlightStatus, NoAngleOfAttack
from uavguide.sim.wind import WindEstimator, WindModel
from uavguide.types import AttitudeCommand, VehicleState


class UnicycleModel(NoAngleOfAttack):
    name = "unicycle"

    def __init__(self, *, north_m: float, east_m: float, altitude_m: float, heading_rad: float,
                 speed_m_s: float, wind_ned_m_s=(0.0, 0.0, 0.0), t0_s: float = 0.0,
                 wind: WindModel | None = None, estimator: WindEstimator | None = None):
        self.t_s = t0_s
        self.n, self.e, self.h = north_m, east_m, altitude_m
        self.alpha = heading_rad
        self.s = speed_m_s
        self.wind_model = wind if wind is not None else WindModel(wind_ned_m_s)
        self.estimator = estimator
        # the estimate when it needs no computing: None (call the estimator), else a vector
        # (a true estimate of a constant steady wind is that wind)
        self._fixed_estimate = None if estimator is None or not estimator.is_truth \
            or not self.wind_model.steady_is_constant else self.wind_model.mean_ned_m_s
        #: the true wind (NED, m/s) acting now
        self.wind = self.wind_model.velocity_ned(t0_s, north_m, east_m, -altitude_m)
        self.u = 0.0
        self._status: FlightStatus | None = None

    @property
    def status(self) -> FlightStatus | None:
        return self._status

    def step(self, cmd: AttitudeCommand, dt_s: float) -> None:
        u = cmd.heading_rate_cmd_rad_s
        a0, s = self.alpha, self.s
        if not self.wind_model.is_constant:
            self.wind = self.wind_model.velocity_ned(self.t_s, self.n, self.e, -self.h)
        if abs(u * dt_s) < 1e-9:
            dn, de = s * math.cos(a0) * dt_s, s * math.sin(a0) * dt_s
        else:
            a1 = a0 + u * dt_s
            dn = s / u * (math.sin(a1) - math.sin(a0))
            de = -s / u * (math.cos(a1) - math.cos(a0))
        self.n += dn + self.wind[0] * dt_s
        self.e += de + self.wind[1] * dt_s
        self.alpha = wrap_pi_exact(a0 + u * dt_s)
        self.u = u
        self.t_s += dt_s
        if not all(math.isfinite(v) for v in (self.n, self.e, self.alpha)):
            self._status = FlightStatus.NON_FINITE_STATE

    def state(self) -> VehicleState:
        a, s, w = self.alpha, self.s, self.wind
        est = self._fixed_estimate
        if est is None:
            est = w if self.estimator is None else self.estimator.estimate(
                self.t_s, self.wind_model.steady_ned(self.t_s, self.h), w)
        return VehicleState(
            t_s=self.t_s, north_m=self.n, east_m=self.e, down_m=-self.h,
            v_north_m_s=s * math.cos(a) + w[0], v_east_m_s=s * math.sin(a) + w[1], v_down_m_s=0.0,
            roll_rad=0.0, pitch_rad=0.0, yaw_rad=a,
            roll_rate_rad_s=0.0, pitch_rate_rad_s=0.0, yaw_rate_rad_s=self.u,
            airspeed_m_s=s, wind_north_m_s=est[0], wind_east_m_s=est[1], wind_down_m_s=est[2])

    def extra_values(self) -> dict[str, tuple[float, ...]]:
        a, s = self.alpha, self.s
        return {"air": (0.0, 0.0, s * math.cos(a), s * math.sin(a), 0.0) + tuple(self.wind)}

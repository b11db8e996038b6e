"""Reduced-order autopilot model of a fixed-wing aircraft (the fast fallback).

The roll / flight-path variant of Beard & McLain's guidance model used by Zhao et
al. (HGVF): the autopilot's closed loops are low-order responses, the airframe a
point mass in a coordinated turn.  State (SI, NED, radians):

  north_m, east_m, h_m        position (h = -down)
  psi                         heading, clockwise from North
  phi, p                      roll and roll rate
  gamma                       flight-path angle (climb positive)
  va                          airspeed

Dynamics, with the commands held over a step:
  p_dot     = roll_kp (phi_c - phi) - roll_kd p       (second-order roll loop)
  phi_dot   = p,   |p| <= roll-rate limit,  |phi| <= roll limit
  gamma_dot = k_gamma (gamma_c - gamma),    |gamma_c| <= flight-path limit
  psi_dot   = g tan(phi) / va                          (coordinated turn)
  va_dot    = k_va (va_eq - va);  va_eq = va_trim + (thrust - thrust_trim) * dva/dthrust,
              or va_eq = airspeed command when thrust is left to the autopilot
  n_dot = va cos(gamma) cos(psi) + w_n,  e_dot = va cos(gamma) sin(psi) + w_e,
  h_dot = va sin(gamma) - w_d
The wind w is the mission's :class:`~uavguide.sim.wind.WindModel` (mean, shear, turning
direction, gusts, Dryden turbulence), evaluated at the aircraft at the start of each
step and held over it; the aircraft flies in the air mass (its airspeed is relative
to the air from the first step).  Integrated by classical RK4 at a fixed step; limits
are applied on the commands and, after each step, on the states.  Deterministic: no
clock, and the turbulence and estimate noise are seeded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from uavguide.commands import G_M_S2
from uavguide.geometry.angles import wrap_pi_exact
from uavguide.sim.model import FlightStatus, NoAngleOfAttack
from uavguide.sim.wind import WindEstimator, WindModel
from uavguide.types import AttitudeCommand, VehicleState


@dataclass(frozen=True, slots=True)
class ReducedParams:
    roll_limit_rad: float = math.radians(45.0)
    roll_rate_limit_rad_s: float = math.radians(180.0)
    flight_path_limit_rad: float = math.radians(15.0)
    roll_kp: float = 36.0
    roll_kd: float = 10.8
    flight_path_gain_1_s: float = 2.0
    airspeed_gain_1_s: float = 4.2
    airspeed_trim_m_s: float = 11.5
    thrust_trim: float = 0.5
    airspeed_per_thrust_m_s: float = 20.0
    min_airspeed_m_s: float = 0.5


class ReducedOrderModel(NoAngleOfAttack):
    name = "reduced"

    def __init__(self, params: ReducedParams, *, north_m: float, east_m: float, altitude_m: float,
                 heading_rad: float, airspeed_m_s: float, wind_ned_m_s=(0.0, 0.0, 0.0), t0_s: float = 0.0,
                 wind: WindModel | None = None, estimator: WindEstimator | None = None):
        self.p = params
        self.t_s = t0_s
        self.x = [north_m, east_m, altitude_m, heading_rad, 0.0, 0.0, 0.0, airspeed_m_s]
        self.wind_model = wind if wind is not None else WindModel(wind_ned_m_s)
        self.estimator = estimator
        # the estimate when it needs no computing: None (call the estimator), else a vector
        # (a true estimate of a constant steady wind is that wind)
        self._fixed_estimate = None if estimator is None or not estimator.is_truth \
            or not self.wind_model.steady_is_constant else self.wind_model.mean_ned_m_s
        self._status: FlightStatus | None = None
        self._wn, self._we, self._wd = self.wind_model.velocity_ned(t0_s, north_m, east_m, -altitude_m)
        self._cmd = (0.0, 0.0, airspeed_m_s)

    @property
    def wind(self) -> tuple[float, float, float]:
        """The true wind (NED, m/s) acting on the aircraft now."""
        return self._wn, self._we, self._wd

    @property
    def status(self) -> FlightStatus | None:
        return self._status

    def step(self, cmd: AttitudeCommand, dt_s: float) -> None:
        p = self.p
        phi_c = max(-p.roll_limit_rad, min(p.roll_limit_rad, cmd.roll_rad))
        gamma_c = max(-p.flight_path_limit_rad, min(p.flight_path_limit_rad, cmd.flight_path_rad))
        if cmd.thrust is not None:
            va_eq = p.airspeed_trim_m_s + (cmd.thrust - p.thrust_trim) * p.airspeed_per_thrust_m_s
        else:
            va_eq = cmd.airspeed_cmd_m_s
        n, e, h, psi, phi, pr, gamma, va = self.x
        if not self.wind_model.is_constant:
            self._wn, self._we, self._wd = self.wind_model.velocity_ned(self.t_s, n, e, -h)
        # Classical RK4 of the module docstring's equations.  Position does not feed
        # back into the derivatives, so only attitude/speed need stage values.
        g = G_M_S2
        kp, kd, kg, kv = p.roll_kp, p.roll_kd, p.flight_path_gain_1_s, p.airspeed_gain_1_s
        vmin = p.min_airspeed_m_s
        wn, we, wd = self._wn, self._we, self._wd
        cos, sin, tan = math.cos, math.sin, math.tan
        h2 = 0.5 * dt_s

        # The four stages written out (no calls: this is the simulator's hot path).
        # Stage i evaluates the derivatives at (psi, phi, p, gamma, va) + c_i k_{i-1}.
        vg = va * cos(gamma)
        n1, e1, h1 = vg * cos(psi) + wn, vg * sin(psi) + we, va * sin(gamma) - wd
        s1 = g * tan(phi) / (va if va > vmin else vmin)
        f1, p1, g1, v1 = pr, kp * (phi_c - phi) - kd * pr, kg * (gamma_c - gamma), kv * (va_eq - va)

        ps, ph, pq, ga, vv = psi + h2 * s1, phi + h2 * f1, pr + h2 * p1, gamma + h2 * g1, va + h2 * v1
        vg = vv * cos(ga)
        n2, e2, h2_ = vg * cos(ps) + wn, vg * sin(ps) + we, vv * sin(ga) - wd
        s2 = g * tan(ph) / (vv if vv > vmin else vmin)
        f2, p2, g2, v2 = pq, kp * (phi_c - ph) - kd * pq, kg * (gamma_c - ga), kv * (va_eq - vv)

        ps, ph, pq, ga, vv = psi + h2 * s2, phi + h2 * f2, pr + h2 * p2, gamma + h2 * g2, va + h2 * v2
        vg = vv * cos(ga)
        n3, e3, h3 = vg * cos(ps) + wn, vg * sin(ps) + we, vv * sin(ga) - wd
        s3 = g * tan(ph) / (vv if vv > vmin else vmin)
        f3, p3, g3, v3 = pq, kp * (phi_c - ph) - kd * pq, kg * (gamma_c - ga), kv * (va_eq - vv)

        ps, ph, pq, ga, vv = psi + dt_s * s3, phi + dt_s * f3, pr + dt_s * p3, gamma + dt_s * g3, va + dt_s * v3
        vg = vv * cos(ga)
        n4, e4, h4 = vg * cos(ps) + wn, vg * sin(ps) + we, vv * sin(ga) - wd
        s4 = g * tan(ph) / (vv if vv > vmin else vmin)
        f4, p4, g4, v4 = pq, kp * (phi_c - ph) - kd * pq, kg * (gamma_c - ga), kv * (va_eq - vv)

        h6 = dt_s / 6.0
        xn = [n + h6 * (n1 + 2.0 * n2 + 2.0 * n3 + n4), e + h6 * (e1 + 2.0 * e2 + 2.0 * e3 + e4),
              h + h6 * (h1 + 2.0 * h2_ + 2.0 * h3 + h4), psi + h6 * (s1 + 2.0 * s2 + 2.0 * s3 + s4),
              phi + h6 * (f1 + 2.0 * f2 + 2.0 * f3 + f4), pr + h6 * (p1 + 2.0 * p2 + 2.0 * p3 + p4),
              gamma + h6 * (g1 + 2.0 * g2 + 2.0 * g3 + g4), va + h6 * (v1 + 2.0 * v2 + 2.0 * v3 + v4)]
        # state limits: roll rate, roll, flight-path angle
        rr = p.roll_rate_limit_rad_s
        xn[5] = max(-rr, min(rr, xn[5]))
        if abs(xn[4]) > p.roll_limit_rad:
            xn[4] = math.copysign(p.roll_limit_rad, xn[4])
            if xn[5] * xn[4] > 0:
                xn[5] = 0.0
        xn[6] = max(-p.flight_path_limit_rad, min(p.flight_path_limit_rad, xn[6]))
        xn[3] = wrap_pi_exact(xn[3])
        self.x = xn
        self._cmd = (phi_c, gamma_c, va_eq)
        self.t_s += dt_s
        if not math.isfinite(sum(xn)):  # any NaN or inf makes the sum non-finite
            self._status = FlightStatus.NON_FINITE_STATE
        elif xn[2] < 0.0:
            self._status = FlightStatus.GROUND_IMPACT

    def state(self) -> VehicleState:
        n, e, h, psi, phi, pr, gamma, va = self.x
        p = self.p
        yaw_rate = G_M_S2 * math.tan(phi) / (va if va > p.min_airspeed_m_s else p.min_airspeed_m_s)
        gamma_rate = p.flight_path_gain_1_s * (self._cmd[1] - gamma)
        cg = math.cos(gamma)
        w = self.wind
        est = self._fixed_estimate
        if est is None:
            est = w if self.estimator is None else self.estimator.estimate(
                self.t_s, self.wind_model.steady_ned(self.t_s, h), w)
        # body rates (p, q, r) of the Euler-angle rates (phi_dot, theta_dot, psi_dot), Z-Y-X,
        # with the pitch theta = gamma (the model flies at zero angle of attack):
        #   p = phi_dot - psi_dot sin(theta),  q = theta_dot cos(phi) + psi_dot sin(phi) cos(theta),
        #   r = -theta_dot sin(phi) + psi_dot cos(phi) cos(theta)
        # (MAVLink ATTITUDE carries body rates; the SITL sends these as they are)
        sphi, cphi, sg = math.sin(phi), math.cos(phi), math.sin(gamma)
        # positional (the field order of VehicleState): a third of the keyword cost
        return VehicleState(
            self.t_s, n, e, -h,
            va * cg * math.cos(psi) + w[0], va * cg * math.sin(psi) + w[1], -va * sg + w[2],
            phi, gamma, psi,
            pr - yaw_rate * sg, gamma_rate * cphi + yaw_rate * sphi * cg, -gamma_rate * sphi + yaw_rate * cphi * cg,
            va, est[0], est[1], est[2])

    def extra_values(self) -> dict[str, tuple[float, ...]]:
        n, e, h, psi, phi, pr, gamma, va = self.x
        cg = math.cos(gamma)
        return {"air": (0.0, 0.0, va * cg * math.cos(psi), va * cg * math.sin(psi), -va * math.sin(gamma))
                + self.wind}

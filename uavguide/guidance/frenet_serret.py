"""Frenet-Serret virtual-target path following (Satici, Tick, Shen and Gans, "Path-Following
Control for Mobile Robots Localized via Sensor-Fused Visual Homography", Theorem 1), on any
path of the project through the path-query interface (``uavguide.paths.query``).
See docs/frenet_serret.md.

Conventions: horizontal NE (x North, y East), metres, m/s, seconds.  Angles clockwise from
North; the path's signed curvature kappa is d(course)/ds, > 0 turning right; a turn rate is
positive turning right.  Written in the coordinates (x = North, y = East) these are the
paper's right-handed plane conventions (angle from x towards y), so its equations hold as
printed with x2 the offset along n = (-t_E, t_N), i.e. to the RIGHT of the direction of
travel seen from above.

The virtual target is a point gamma(s) of the path, moved by the law (its arc length s is the
law's internal state, advanced by s_dot times the time step between two states).  With the
vehicle at p, course chi and ground speed v (the paper's unicycle speed u10: the course and
the ground speed are used, so the equations describe the ground track in wind)::

    [x1, x2] = R(theta_f)^T (p - gamma(s))       along / across the tangent at gamma(s)
    x3       = chi - theta_f                     course error (wrapped to +-pi)
    x1_dot = v cos x3 - (1 - kappa x2) s_dot     (paper eq. 8a)
    x2_dot = v sin x3 - kappa x1 s_dot           (8b)
    x3_dot = omega - kappa s_dot                 (omega the course rate)

Theorem 1 (eq. 10), written in units of a length L (``length_scale_m``) and seconds: the
paper adds x2 (a length) to turn rates, so its law is tied to its units; with tilde
quantities x~ = x / L, u~ = v / L, kappa~ = kappa L (L = 1 m is the paper's law verbatim in
metres)::

    u2 = x2~ - u~ kappa~ cos x3 + lambda2 u~ sin x3 - lambda3 kappa~ x1~      (10b)
    s_dot = v cos x3 + lambda3 x1                 (10c, = L u3~)
    omega = -u2

with lambda2 > 0 (dimensionless in these units), lambda3 > 0 (1/s) and lambda3 / lambda2 <= u~
(their stability condition).  The sign: the paper's eq. (8c) prints x3_dot = -omega - kappa
s_dot, which contradicts its eq. (1c) theta_dot = omega and the derivation (7); its proof
(eq. 13) uses x3_dot = -(u2 + kappa u3), which a course rate omega = -u2 realises.  Then
along the flight (their eq. 12-14)::

    V = (x1~^2 + x2~^2) / 2 + u~ (1 - cos x3),   V_dot = -lambda3 x1~^2 - lambda2 u~^2 sin^2 x3 <= 0

(a last term (1 - cos x3) / lambda2 would not give their eq. 13; u~ (1 - cos x3) does, so that is
the one used).  On the path with its course (x = 0) omega =
v kappa: the curvature feed-forward.

Fixed-wing adaptation (docs/frenet_serret.md):

* far from the path the x2 term grows without bound and the vehicle would circle (no course
  balances it once |x2| > lambda2 v (1 s)); the x2 in u2 is clamped to +-lambda2 v sin(capture)
  (1 s), so far away the law holds the capture angle to the path (``capture_angle_rad``;
  None: the paper's law unclamped).  Inside the clamp the law and V above are the paper's;
* the course rate omega becomes the heading rate u = omega v / (V_a cos(chi - psi)) (the
  constant-wind relation between course and heading rate), cos(chi - psi) kept >= 0.3;
* the roll limit saturates the bank (``uavguide.commands.attitude_command``); the airspeed is
  the airframe's constant, so v varies with the wind and the proof (constant u10) holds
  exactly only in still air.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from uavguide.commands import OuterLoopConfig, attitude_command
from uavguide.geometry.angles import wrap_pi_exact
from uavguide.guidance.base import (
    MIN_HORIZONTAL_TANGENT,
    QueryLaw,
    ground_velocity_ne,
    horizontal_tangent,
)
from uavguide.types import GuidanceDiagnostics, GuidanceOutput, VehicleState

if TYPE_CHECKING:
    from uavguide.paths.query import PathQuery

MIN_SPEED_M_S = 0.1            # below this the velocity is the heading at this speed
MIN_COS_CRAB = 0.3             # cos(chi - psi) is kept above this in the course -> heading rate


def course_rate_to_heading_rate(course_rate_rad_s: float, ground_speed_m_s: float, airspeed_m_s: float,
                                course_rad: float, heading_rad: float) -> float:
    """Heading rate that turns the ground track at ``course_rate_rad_s`` in a constant wind:
    chi_dot = psi_dot V_a cos(chi - psi) / V_g, so psi_dot = chi_dot V_g / (V_a cos(chi - psi))
    (cos kept >= ``MIN_COS_CRAB``; in still air psi_dot = chi_dot)."""
    c = max(math.cos(course_rad - heading_rad), MIN_COS_CRAB)
    return course_rate_rad_s * ground_speed_m_s / (max(airspeed_m_s, MIN_SPEED_M_S) * c)


def frenet_errors(px: float, py: float, course_rad: float, fx: float, fy: float, tx: float, ty: float
                  ) -> tuple[float, float, float]:
    """(x1, x2, x3) of the paper's eq. (5): the vehicle at (px, py) with ``course_rad`` in the
    Frenet-Serret frame at (fx, fy) with unit tangent (tx, ty); x2 > 0 right of travel."""
    dx, dy = px - fx, py - fy
    x1 = dx * tx + dy * ty
    x2 = -dx * ty + dy * tx
    x3 = wrap_pi_exact(course_rad - math.atan2(ty, tx))
    return x1, x2, x3


def satici_controls(x1: float, x2: float, x3: float, kappa_1_m: float, speed_m_s: float, *,
                    lambda2: float, lambda3_1_s: float, length_scale_m: float = 1.0,
                    x2_limit_m: float | None = None) -> tuple[float, float]:
    """(course rate omega = -u2 in rad/s, virtual-point speed s_dot in m/s) of Theorem 1 in
    units of ``length_scale_m`` (module docstring); x2 in u2 clamped to +-``x2_limit_m``."""
    L = length_scale_m
    x2c = x2 if x2_limit_m is None else max(-x2_limit_m, min(x2_limit_m, x2))
    u, k, x1t, x2t = speed_m_s / L, kappa_1_m * L, x1 / L, x2c / L
    u2 = x2t - u * k * math.cos(x3) + lambda2 * u * math.sin(x3) - lambda3_1_s * k * x1t
    s_dot = speed_m_s * math.cos(x3) + lambda3_1_s * x1
    return -u2, s_dot


def lyapunov(x1: float, x2: float, x3: float, speed_m_s: float, length_scale_m: float = 1.0) -> float:
    """V = (x1~^2 + x2~^2) / 2 + u~ (1 - cos x3) (paper eq. 12, units of ``length_scale_m``)."""
    L = length_scale_m
    return 0.5 * ((x1 / L) ** 2 + (x2 / L) ** 2) + speed_m_s / L * (1.0 - math.cos(x3))


class FrenetSerretLaw(QueryLaw):
    """Satici et al.'s virtual-target law on a path query (``uavguide.paths.query.PathQuery``)."""

    name = "frenet_serret"
    extra_channels = {"frenet_serret": ("x1_m", "x2_m", "x3_rad", "s_m", "s_dot_m_s", "course_rate_rad_s",
                                        "lyapunov")}

    def __init__(self, query: PathQuery, *, outer: OuterLoopConfig, lambda2: float = 3.5, lambda3_1_s: float = 0.3,
                 length_scale_m: float = 60.0, capture_angle_rad: float | None = math.radians(60.0),
                 path_is_3d: bool = False) -> None:
        if not (lambda2 > 0 and lambda3_1_s > 0 and length_scale_m > 0):
            raise ValueError("lambda2, lambda3_1_s and length_scale_m must be > 0")
        if capture_angle_rad is not None and not (0.0 < capture_angle_rad <= 0.5 * math.pi):
            raise ValueError("capture_angle_rad must be in (0, pi/2] or None")
        super().__init__(query, outer, path_is_3d)
        self.lambda2, self.lambda3_1_s, self.length_scale_m = float(lambda2), float(lambda3_1_s), float(length_scale_m)
        self.capture_angle_rad = capture_angle_rad
        self._s: float | None = None
        self._s_dot = 0.0
        self._t: float | None = None

    @property
    def s_m(self) -> float | None:
        """The virtual point's arc length (None before the first step)."""
        return self._s

    def _advance(self, state: VehicleState) -> float:
        q = self.query
        if self._s is None or self._t is None:        # (both None before the first step)
            # start at the nearest point of the path (the paper leaves the start open)
            self._s = q.nearest(state.north_m, state.east_m, state.down_m, t_s=state.t_s).s_m
        else:
            dt = state.t_s - self._t if state.t_s > self._t else 0.0
            s = self._s + self._s_dot * dt
            if q.length_m is not None:
                s = s % q.length_m if q.closed else max(0.0, min(q.length_m, s))
            self._s = s
        self._t = state.t_s
        return self._s

    def step(self, state: VehicleState) -> GuidanceOutput:
        px, py = state.north_m, state.east_m
        vx, vy, vg = ground_velocity_ne(state)
        course = math.atan2(vy, vx)
        s = self._advance(state)
        f = self.query.at(s, t_s=state.t_s)
        tx, ty, kappa, th = horizontal_tangent(f, vx, vy, vg)      # kappa per metre of horizontal arc
        th = max(th, MIN_HORIZONTAL_TANGENT)  # a vertical tangent: the arc-length rate stays finite
        x1, x2, x3 = frenet_errors(px, py, course, f.north_m, f.east_m, tx, ty)
        lim = None if self.capture_angle_rad is None else self.lambda2 * vg * math.sin(self.capture_angle_rad)
        omega, s_dot_h = satici_controls(x1, x2, x3, kappa, vg, lambda2=self.lambda2, lambda3_1_s=self.lambda3_1_s,
                                         length_scale_m=self.length_scale_m, x2_limit_m=lim)
        self._s_dot = s_dot_h / th            # horizontal speed -> the query's arc length rate
        heading_rate = course_rate_to_heading_rate(omega, vg, state.airspeed_m_s, course, state.yaw_rad)
        gamma, gamma_sat = self._hold_path_altitude(state, f, th, vg)
        cmd = attitude_command(self.outer, state, heading_rate, gamma, gamma_sat)
        course_ref = math.atan2(ty, tx)
        diag = GuidanceDiagnostics(x2, course_ref, omega, heading_rate, x3, False)
        self._extra = (x1, x2, x3, s, self._s_dot, omega, lyapunov(x1, x2, x3, vg, self.length_scale_m))
        if self._at_open_end(s) and x1 >= 0.0:
            self._done = True
        return GuidanceOutput(cmd, diag)

"""Bang-bang path tracking with a landing curve (Koh and Cho, "A path tracking control system
for autonomous mobile robots: an experimental investigation", Mechatronics 4(8), 1994,
section 3.2 and the Appendix; the algorithm of their "A smooth path tracking algorithm for
wheeled mobile robots with dynamic constraints", J. Intelligent and Robotic Systems, 1999),
on any path of the project through the path-query interface (``uavguide.paths.query``).
See docs/bang_bang.md.  Equation numbers are those of the 1994 paper.

Conventions: horizontal NE (x North, y East), metres, m/s, seconds; angles clockwise from
North; the path's signed curvature kappa = d(course)/ds > 0 turning right; turn rates
positive turning right; the cross-track error d > 0 right of the path's direction of travel.
In wind the ground track stands for the robot's motion: the course chi for its heading and
the ground speed V_g for its linear velocity (v_t = V_g: the target moves at the vehicle's
ground speed).

Per step, at the path point nearest to the vehicle (tangent course chi_p, curvature kappa):

* the landing curve (eq. 12) y_L = C_x x_L^3 in a local frame whose origin is the contact
  point on the path's tangent line, x_L along the tangent, y_L pointing across the line away
  from the vehicle's side.  It passes through the vehicle at
  x_L = -a, y_L = -|d|, a = (|d| / C_x)^(1/3)  (the contact point lies a ahead of the foot);
* its slope there S = 3 C_x a^2 = 3 C_x (|d| / C_x)^(2/3) (eq. 14b) and curvature
  kappa_L = 6 C_x x_L / (1 + S^2)^(3/2) (eq. A3; eq. 15b);
* the intermediate target course (eqs. 13-14a) chi_t' = chi_p - sgn(d) atan(S);
* the intermediate target turn rate (eq. 15a) omega_t' = omega_t + sgn(d) V_g |kappa_L|,
  omega_t = kappa V_g (the target moving along the path);
* the bang-bang law (eqs. 16a-d) with the course-rate limits omega_m, alpha_m::

      omega_s = omega_t' + sqrt(2 alpha_m |chi_t' - chi|) sgn(chi_t' - chi)
      omega_s = clamp(omega_s, +-omega_m)
      omega   = omega_c + clamp(omega_s - omega_c, +-alpha_m dt)

  with omega_c the turn rate the law commanded last, dt the state's time step (first step,
  or after a time gap: omega = omega_s).

Fixed-wing adaptation (docs/bang_bang.md): the rotational limits are the heading-rate limits
omega_max = g tan(phi_max) / V_a (the roll-limited turn rate) and alpha_max from the roll-rate
limit, d(psi_dot)/dt = g (1 + tan^2 phi) phi_dot / V_a, taken at phi = 0 (its smallest value)
times a margin.  The law keeps its last *heading-rate* command; with
k = V_a cos(chi - psi) / V_g (course rate per heading rate in a constant wind, cos kept
>= ``MIN_COS_CRAB``) the course-rate limits are omega_m = k omega_max, alpha_m = k alpha_max,
the last command is k psi_dot_c in course rate, and the result is turned back into the heading
rate psi_dot = omega / k = omega V_g / (V_a cos(chi - psi)): so the heading rate keeps within
omega_max and changes by at most alpha_max dt per step, in wind too.  The landing
coefficient C_x comes from the paper's curvature conditions (eqs. 18-19) at the mission's
worst ground speed (``uavguide.laws.bang_bang``).
"""

from __future__ import annotations

import math
from types import MappingProxyType
from typing import TYPE_CHECKING, NamedTuple

from uavguide.commands import OuterLoopConfig, attitude_command
from uavguide.geometry.angles import wrap_pi_exact
from uavguide.guidance.base import QueryLaw, ground_velocity_ne, horizontal_tangent
from uavguide.types import GuidanceDiagnostics, GuidanceOutput, VehicleState

if TYPE_CHECKING:
    from uavguide.paths.query import PathQuery

#: the constant of the landing curve's maximum curvature, |kappa|_max = (C_x / BETA)^(1/2)
#: (eq. A6; the paper's beta = 18 x 5^(-5/2))
BETA = 18.0 * 5.0 ** -2.5
MIN_SPEED_M_S = 0.1             # below this the velocity is the heading at this speed
MIN_COS_CRAB = 0.3              # cos(chi - psi) kept above this (as uavguide.guidance.frenet_serret)
MAX_STEP_GAP_S = 1.0            # a longer time step than this: the last command is forgotten
FINISH_CROSS_TRACK_M = 10.0     # an open path is finished at its end within this of it


class LandingPoint(NamedTuple):
    """The landing curve y_L = C_x x_L^3 at the vehicle (local frame of the module docstring)."""

    x_l_m: float          # the vehicle's x_L (<= 0: behind the contact point)
    y_l_m: float          # its y_L = C_x x_L^3 = -|d|
    slope: float          # S = dy_L/dx_L = 3 C_x x_L^2 (eq. 14b), >= 0
    curvature_1_m: float  # kappa_L = 6 C_x x_L / (1 + S^2)^(3/2) (eq. A3), <= 0 in the local frame
    angle_rad: float      # atan(S) (eq. 14a): the target course's angle to the path tangent


def landing_coefficient_bounds(speed_m_s: float, omega_max_rad_s: float, alpha_max_rad_s2: float
                               ) -> tuple[float, float]:
    """The paper's two upper bounds on C_x (1/m^2): (eq. 19a) beta (omega_max / v_t)^2 from the
    curvature limit omega_max / v_t, and (eq. 19b) alpha_max / (6 v_t^2) from the limit
    alpha_max / v_t on the curvature's time rate (the curve's dkappa/dx_L is at most 6 C_x, at
    the contact point, eqs. A4, A7)."""
    v = float(speed_m_s)
    if not (v > 0 and omega_max_rad_s > 0 and alpha_max_rad_s2 > 0):
        raise ValueError("speed, omega_max and alpha_max must be > 0")
    return BETA * (omega_max_rad_s / v) ** 2, alpha_max_rad_s2 / (6.0 * v * v)


def landing_coefficient(speed_m_s: float, omega_max_rad_s: float, alpha_max_rad_s2: float) -> float:
    """The largest C_x satisfying both conditions (the paper's recommendation)."""
    return min(landing_coefficient_bounds(speed_m_s, omega_max_rad_s, alpha_max_rad_s2))


def landing_curve(cross_track_m: float, c_x_1_m2: float) -> LandingPoint:
    """The landing curve through a vehicle ``cross_track_m`` (either sign) from the tangent
    line, at the vehicle."""
    if not c_x_1_m2 > 0:
        raise ValueError("the landing coefficient must be > 0")
    a = (abs(cross_track_m) / c_x_1_m2) ** (1.0 / 3.0)
    x = -a
    s = 3.0 * c_x_1_m2 * a * a
    kap = 6.0 * c_x_1_m2 * x / (1.0 + s * s) ** 1.5
    return LandingPoint(x, c_x_1_m2 * x ** 3, s, kap, math.atan(s))


def bang_bang_rate(last_rate: float | None, angle_error_rad: float, target_rate: float,
                   rate_max: float, accel_max: float, dt_s: float) -> tuple[float, float]:
    """(rate command, safe rate omega_s) of eqs. 16a-d: the time-optimal approach of an angle
    to a target angle ``angle_error_rad`` ahead that moves at ``target_rate``, under
    |rate| <= ``rate_max`` and |d rate / dt| <= ``accel_max``; ``last_rate`` None: no last
    command (the safe rate is commanded)."""
    safe = target_rate + math.copysign(math.sqrt(2.0 * accel_max * abs(angle_error_rad)), angle_error_rad)
    safe = max(-rate_max, min(rate_max, safe))
    if last_rate is None:
        return safe, safe
    step = accel_max * dt_s
    return last_rate + max(-step, min(step, safe - last_rate)), safe


class BangBangLaw(QueryLaw):
    """Koh and Cho's bang-bang tracking with a landing curve, on a path query."""

    name = "bang_bang"
    extra_channels = MappingProxyType({"bang_bang": ("d_m", "landing_angle_rad", "landing_curvature_1_m",
                                                     "safe_rate_rad_s", "course_rate_rad_s", "s_m")})

    def __init__(self, query: PathQuery, *, outer: OuterLoopConfig, landing_coefficient_1_m2: float,
                 turn_rate_max_rad_s: float, turn_accel_max_rad_s2: float, path_is_3d: bool = False) -> None:
        if not (landing_coefficient_1_m2 > 0 and turn_rate_max_rad_s > 0 and turn_accel_max_rad_s2 > 0):
            raise ValueError("landing_coefficient_1_m2, turn_rate_max_rad_s and turn_accel_max_rad_s2 must be > 0")
        super().__init__(query, outer, path_is_3d)
        self.c_x = float(landing_coefficient_1_m2)
        self.omega_max = float(turn_rate_max_rad_s)
        self.alpha_max = float(turn_accel_max_rad_s2)
        self._last: tuple[float, float] | None = None      # (t_s, heading-rate command)

    def step(self, state: VehicleState) -> GuidanceOutput:
        px, py = state.north_m, state.east_m
        vx, vy, vg = ground_velocity_ne(state)
        course = math.atan2(vy, vx)
        va = max(state.airspeed_m_s, MIN_SPEED_M_S)
        q = self._nearest(state)
        tx, ty, kappa, th = horizontal_tangent(q, vx, vy, vg)      # kappa per metre of horizontal arc
        d = -(px - q.north_m) * ty + (py - q.east_m) * tx
        chi_p = math.atan2(ty, tx)
        lc = landing_curve(d, self.c_x)
        sgn = 1.0 if d > 0.0 else -1.0 if d < 0.0 else 0.0
        chi_t = chi_p - sgn * lc.angle_rad                                   # eq. 13
        omega_t = kappa * vg + sgn * vg * abs(lc.curvature_1_m)               # eq. 15a
        err = wrap_pi_exact(chi_t - course)
        # course rate per heading rate in a constant wind
        k = va * max(math.cos(course - state.yaw_rad), MIN_COS_CRAB) / vg
        last = None
        if self._last is not None:
            dt = state.t_s - self._last[0]
            if 0.0 <= dt <= MAX_STEP_GAP_S:
                last = k * self._last[1]
            else:
                dt = 0.0
        else:
            dt = 0.0
        omega, safe = bang_bang_rate(last, err, omega_t, k * self.omega_max, k * self.alpha_max, dt)
        heading_rate = omega / k
        self._last = (state.t_s, heading_rate)
        gamma, gamma_sat = self._hold_path_altitude(state, q, th, vg)
        cmd = attitude_command(self.outer, state, heading_rate, gamma, gamma_sat)
        diag = GuidanceDiagnostics(d, chi_t, omega, heading_rate, -err, False)
        self._extra = (d, lc.angle_rad, lc.curvature_1_m, safe, omega, q.s_m)
        if self._at_open_end(q.s_m) and vx * tx + vy * ty > 0.0 and abs(d) < FINISH_CROSS_TRACK_M:
            self._done = True
        return GuidanceOutput(cmd, diag)

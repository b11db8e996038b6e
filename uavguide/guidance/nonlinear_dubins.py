"""Nonlinear path following of a Dubins path (Tsourdos, Shanmugavel and White, "Cooperative
Path Planning of Unmanned Aerial Vehicles", Wiley 2011, sections 5.1-5.2), on lines, arcs
(circles) and the lines and helices of the Dubins-airplane planner through the path-query
interface (``uavguide.paths.query``).  See docs/nonlinear_dubins.md.

Conventions: horizontal NE (x North, y East), metres, m/s, seconds; angles clockwise from
North; the path's signed curvature kappa = d(course)/ds > 0 turning right; turn rates
positive turning right; d > 0 right of the path's direction of travel seen from above.  In
the coordinates (x = North, y = East) these are the book's right-handed plane conventions.

The path axes (t_c, n_c) sit at the point p_c of the path nearest to the vehicle (the
vehicle lies on the normal n_c at distance d).  With the vehicle's course theta (the book's
yaw angle: the ground track is used, so the equations describe it in wind), ground speed V,
and the path tangent's course phi, the book's eqs. (5.16)-(5.20) are::

    V_c   = V cos(theta - phi) / (1 - kappa d)     (5.20: speed of p_c along the path)
    d_dot = V sin(theta - phi)                     (5.18)
    phi_dot = kappa V_c                            (5.19)

V_c is indeterminate at d = 1 / kappa (the vehicle at the arc's centre, eq. 5.21); the law
keeps 1 - kappa d >= ``MIN_CENTRE_FACTOR`` there.  The text available to the project stops
at eq. (5.22) (the straight line: V_c = V cos theta, d_dot = V sin theta) before the book's
turn-rate law; the law here is a Lyapunov design on those error dynamics (docs): with
e = theta - phi and

    omega = kappa V_c - k_d V sigma(d) - k_e sin e,    sigma(d) = d_b tanh(d / d_b)

the function W = k_d int_0^d sigma + (1 - cos e) has W_dot = -k_e sin^2 e <= 0 for constant
V (e_dot = omega - kappa V_c), and (d, e) -> 0 (LaSalle: sin e = 0 forces sigma(d) = 0).
Linearised on a line (5.22 with sin e ~ e): d_ddot + k_e d_dot + k_d V^2 d = 0, so from a
natural period T and damping zeta, k_d = (2 pi / T)^2 / V_a^2 and k_e = 2 zeta (2 pi / T).
The saturation level d_b = k_e sin(capture) / (k_d V) makes the far-away equilibrium
sin e = -k_d V sigma / k_e tend to the capture angle (the unsaturated law would circle once
k_d V |d| > k_e).

Fixed-wing adaptation (docs/nonlinear_dubins.md): the course rate omega becomes the heading
rate omega V / (V_a cos(theta - psi)) (constant wind); the roll limit saturates the bank in
``uavguide.commands.attitude_command`` (g tan(phi_max) / V_a = 0.853 rad/s at 11.5 m/s and
45 deg); the airspeed is the airframe's constant, so V varies with the wind.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from uavguide.commands import OuterLoopConfig, attitude_command
from uavguide.geometry.angles import wrap_pi_exact
from uavguide.geometry.constants import TWO_PI
from uavguide.guidance.base import QueryLaw, ground_velocity_ne, horizontal_tangent
from uavguide.guidance.frenet_serret import course_rate_to_heading_rate
from uavguide.types import GuidanceDiagnostics, GuidanceOutput, VehicleState

if TYPE_CHECKING:
    from uavguide.paths.query import PathQuery

MIN_SPEED_M_S = 0.1             # below this the velocity is the heading at this speed
MIN_CENTRE_FACTOR = 0.2         # 1 - kappa d kept >= this (eq. 5.21: V_c indeterminate at the centre)


def path_errors(px: float, py: float, course_rad: float, cx: float, cy: float, tx: float, ty: float
                ) -> tuple[float, float]:
    """(d, theta - phi): the signed distance from the path point (cx, cy) with unit tangent
    (tx, ty) (> 0 right of travel) and the course error, wrapped to +-pi."""
    d = -(px - cx) * ty + (py - cy) * tx
    return d, wrap_pi_exact(course_rad - math.atan2(ty, tx))


def gains(period_s: float, damping: float, airspeed_m_s: float) -> tuple[float, float]:
    """(k_d in 1/m^2, k_e in 1/s) for the linearised natural period and damping at ``airspeed_m_s``."""
    w = TWO_PI / period_s
    return w * w / (airspeed_m_s * airspeed_m_s), 2.0 * damping * w


def turn_rate(d_m: float, e_rad: float, kappa_1_m: float, speed_m_s: float, k_d: float, k_e: float,
              d_b_m: float | None) -> tuple[float, float]:
    """(course rate omega in rad/s, V_c in m/s) of the law in the module docstring
    (``d_b_m`` None: sigma(d) = d, no saturation)."""
    sig = d_m if d_b_m is None else d_b_m * math.tanh(d_m / d_b_m)
    vc = speed_m_s * math.cos(e_rad) / max(1.0 - kappa_1_m * d_m, MIN_CENTRE_FACTOR)
    return kappa_1_m * vc - k_d * speed_m_s * sig - k_e * math.sin(e_rad), vc


class NonlinearDubinsLaw(QueryLaw):
    """Tsourdos et al.'s (d, theta - phi) path following on a path query."""

    name = "nonlinear_dubins"
    extra_channels = {"nonlinear_dubins": ("d_m", "e_rad", "v_c_m_s", "course_rate_rad_s", "s_m")}

    def __init__(self, query: PathQuery, *, outer: OuterLoopConfig, period_s: float = 15.0, damping: float = 0.8,
                 capture_angle_rad: float | None = math.radians(60.0), path_is_3d: bool = False) -> None:
        if not (period_s > 0 and damping > 0):
            raise ValueError("period_s and damping must be > 0")
        if capture_angle_rad is not None and not (0.0 < capture_angle_rad <= 0.5 * math.pi):
            raise ValueError("capture_angle_rad must be in (0, pi/2] or None")
        super().__init__(query, outer, path_is_3d)
        self.period_s, self.damping = float(period_s), float(damping)
        self.k_d, self.k_e = gains(self.period_s, self.damping, outer.airspeed_cmd_m_s)
        self.capture_angle_rad = capture_angle_rad

    def step(self, state: VehicleState) -> GuidanceOutput:
        px, py = state.north_m, state.east_m
        vx, vy, vg = ground_velocity_ne(state)
        course = math.atan2(vy, vx)
        q = self._nearest(state)
        tx, ty, kappa, th = horizontal_tangent(q, vx, vy, vg)      # kappa per metre of horizontal arc
        d, e = path_errors(px, py, course, q.north_m, q.east_m, tx, ty)
        d_b = None if self.capture_angle_rad is None else self.k_e * math.sin(self.capture_angle_rad) / (self.k_d * vg)
        omega, vc = turn_rate(d, e, kappa, vg, self.k_d, self.k_e, d_b)
        heading_rate = course_rate_to_heading_rate(omega, vg, state.airspeed_m_s, course, state.yaw_rad)
        gamma, gamma_sat = self._hold_path_altitude(state, q, th, vg)
        cmd = attitude_command(self.outer, state, heading_rate, gamma, gamma_sat)
        diag = GuidanceDiagnostics(d, math.atan2(ty, tx), omega, heading_rate, e, False)
        self._extra = (d, e, vc, omega, q.s_m)
        if self._at_open_end(q.s_m) and math.cos(e) > 0 and abs(d) < 3.0 * (d_b if d_b is not None else 10.0):
            self._done = True
        return GuidanceOutput(cmd, diag)

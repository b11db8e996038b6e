"""PX4's nonlinear path-following guidance, NPFG (Stastny and Siegwart, "On Flying Backwards:
Preventing Run-away of Small, Low-speed, Fixed-wing UAVs in Strong Winds", IROS 2019), on
any path of the project through the path-query interface (``uavguide.paths.query``).
See docs/npfg.md.

Conventions: horizontal NE (x North, y East), metres, m/s; the 2-D cross product is
a x b = a_N b_E - a_E b_N; a lateral acceleration is positive to the right (a right turn);
the path's signed curvature is d(course)/ds, > 0 turning right.  Wind w is the wind estimate
of the state (the air mass's velocity over the ground).

Per step, with V_g the ground speed, V_a the airspeed, period T and damping zeta:

    T_b  = T zeta                                  the track-error time constant
    e_b  = V_g T_b  (V_g >= 1 m/s; below, T_b (V_g^2 + 1) / 2: smooth, positive)
    e    = |c - p|, e_hat = (c - p) / e            c: the nearest point of the path
    e_n  = min(e / e_b, 1)
    th_l = (pi / 2) (1 - e_n)^2                    the look-ahead angle
    b    = cos(th_l) e_hat + sin(th_l) t_hat       the ground bearing to fly (unit)

The air velocity that makes the ground velocity point along b, for a wind w with components
w_b = w . b along and w_c = b x w across it:

    a_ref = sqrt(V_a^2 - w_c^2) b - (w - w_b b)                  (feasible: |w_c| < V_a and
                                                                  sqrt(V_a^2 - w_c^2) + w_b > 0)
    a_inf = V_a * unit(sqrt(max(|w|^2 - V_a^2, 0)) b - w)       (infeasible: the least drift)

blended by the bearing feasibility f in [0, 1] (a smooth ramp over ``FEASIBILITY_BUFFER_M_S`` of
margin), a_ref = unit(f a_ref + (1 - f) a_inf) V_a.  The commanded lateral acceleration is

    a_fb = V_a k_p eta,   k_p = 4 pi zeta / T,   eta = angle from the air velocity to a_ref (+-90 deg)
    a_ff = V_a (1 + w_t / sqrt(V_a^2 - w_n^2)) kappa max(v_g . t_hat, 0)
    a    = a_fb + sin^2(th_l) a_ff

where w_t, w_n are the wind along and across the path tangent: a_ff is the air-relative turn
that keeps the ground track on a path of curvature kappa in that wind (the crab angle changes
as the path turns; docs/npfg.md derives it).  The acceleration becomes the heading rate a / V_a
for the shared outer loop (bank atan(a / g)).  Left out of PX4's implementation: the minimum
period from the roll time constant and the airspeed-reference increase in excess wind (the
airspeed command stays the airframe's; docs/npfg.md).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from uavguide.commands import OuterLoopConfig, attitude_command
from uavguide.geometry.angles import wrap_pi_exact
from uavguide.guidance.base import QueryLaw, ground_velocity_ne
from uavguide.types import GuidanceDiagnostics, GuidanceOutput, VehicleState

if TYPE_CHECKING:
    from uavguide.paths.query import PathQuery

FEASIBILITY_BUFFER_M_S = 1.5     # the bearing-feasibility ramp (m/s of airspeed margin)
MIN_SPEED_M_S = 0.1              # below this the velocity is the heading at this speed
MIN_TRACK_ERROR_M = 1e-6         # nearer than this: on the path (e_hat undefined, th_l = pi/2)
HALF_PI = 0.5 * math.pi


def _cross(ax: float, ay: float, bx: float, by: float) -> float:
    return ax * by - ay * bx


def track_error_bound_m(ground_speed_m_s: float, time_constant_s: float) -> float:
    """e_b: V_g T_b above 1 m/s, T_b (V_g^2 + 1) / 2 below (equal and tangent at 1 m/s)."""
    if ground_speed_m_s > 1.0:
        return ground_speed_m_s * time_constant_s
    return 0.5 * time_constant_s * (ground_speed_m_s * ground_speed_m_s + 1.0)


def look_ahead_angle_rad(normalised_error: float) -> float:
    """th_l = (pi / 2) (1 - e_n)^2, e_n clamped to [0, 1]."""
    e = max(0.0, min(1.0, normalised_error))
    return HALF_PI * (1.0 - e) ** 2


def bearing_feasibility(wind_cross_m_s: float, wind_along_m_s: float, airspeed_m_s: float) -> float:
    """1 when the ground bearing can be flown with margin, 0 when it cannot, a linear ramp
    over ``FEASIBILITY_BUFFER_M_S`` of the smaller margin between."""
    cross_margin = airspeed_m_s - abs(wind_cross_m_s)
    if cross_margin <= 0.0:
        return 0.0
    along_margin = math.sqrt(airspeed_m_s * airspeed_m_s - wind_cross_m_s * wind_cross_m_s) + wind_along_m_s
    margin = min(cross_margin, along_margin)
    return max(0.0, min(1.0, margin / FEASIBILITY_BUFFER_M_S))


def air_velocity_reference(bx: float, by: float, wx: float, wy: float,
                           airspeed_m_s: float) -> tuple[float, float, float]:
    """(a_N, a_E, feasibility): the air velocity (magnitude V_a) that flies the ground bearing
    b (unit) in the wind w, or the least-drift one where b is infeasible (module docstring)."""
    va = airspeed_m_s
    w_along = wx * bx + wy * by
    w_cross = _cross(bx, by, wx, wy)
    f = bearing_feasibility(w_cross, w_along, va)
    # feasible: cancel the cross wind, the rest along b
    root = math.sqrt(max(va * va - w_cross * w_cross, 0.0))
    fx, fy = root * bx - (wx - w_along * bx), root * by - (wy - w_along * by)
    # infeasible: as much of b as the excess of wind over airspeed allows, against the wind
    k = math.sqrt(max(wx * wx + wy * wy - va * va, 0.0))
    ix, iy = k * bx - wx, k * by - wy
    n_i = math.hypot(ix, iy)
    if n_i > 0.0:
        ix, iy = va * ix / n_i, va * iy / n_i
    else:
        ix, iy = va * bx, va * by
    ax, ay = f * fx + (1.0 - f) * ix, f * fy + (1.0 - f) * iy
    n = math.hypot(ax, ay)
    if n > 0.0:
        ax, ay = va * ax / n, va * ay / n
    else:
        ax, ay = va * bx, va * by
    return ax, ay, f


class NpfgLaw(QueryLaw):
    """NPFG on a path query (``uavguide.paths.query.PathQuery``)."""

    name = "npfg"
    extra_channels = {"npfg": ("track_error_m", "track_error_bound_m", "look_ahead_rad", "feasibility",
                               "lateral_accel_m_s2", "s_m")}

    def __init__(self, query: PathQuery, *, outer: OuterLoopConfig, period_s: float = 10.0, damping: float = 0.7,
                 path_is_3d: bool = False) -> None:
        if not (period_s > 0 and damping > 0):
            raise ValueError("period_s and damping must be > 0")
        super().__init__(query, outer, path_is_3d)
        self.period_s, self.damping = float(period_s), float(damping)
        self.k_p = 4.0 * math.pi * self.damping / self.period_s
        self.time_constant_s = self.period_s * self.damping
        self._climb = (None, None)      # (s, altitude) of the last step: the path's climb rate

    def step(self, state: VehicleState) -> GuidanceOutput:
        px, py = state.north_m, state.east_m
        vx, vy, vg = ground_velocity_ne(state)
        wx, wy = state.wind_north_m_s, state.wind_east_m_s
        va = max(state.airspeed_m_s, MIN_SPEED_M_S)
        q = self._nearest(state)
        tx, ty = q.tangent_ned[0], q.tangent_ned[1]
        th = math.hypot(tx, ty)
        if th > 0.0:
            tx, ty = tx / th, ty / th
        else:                             # a vertical tangent: keep the course
            tx, ty = vx / vg, vy / vg
        ex, ey = q.north_m - px, q.east_m - py
        e = math.hypot(ex, ey)
        e_b = track_error_bound_m(vg, self.time_constant_s)
        if e > MIN_TRACK_ERROR_M:
            ex, ey = ex / e, ey / e
            th_l = look_ahead_angle_rad(e / e_b)
        else:
            ex, ey, th_l = 0.0, 0.0, HALF_PI
        c, s = math.cos(th_l), math.sin(th_l)
        bx, by = c * ex + s * tx, c * ey + s * ty
        nb = math.hypot(bx, by)
        bx, by = bx / nb, by / nb
        arx, ary, feas = air_velocity_reference(bx, by, wx, wy, va)
        # the air velocity now: ground minus wind (the nose, when that vanishes)
        ax, ay = vx - wx, vy - wy
        if math.hypot(ax, ay) < MIN_SPEED_M_S:
            ax, ay = math.cos(state.yaw_rad), math.sin(state.yaw_rad)
        eta = math.atan2(_cross(ax, ay, arx, ary), ax * arx + ay * ary)
        eta = max(-HALF_PI, min(HALF_PI, eta))
        a_fb = va * self.k_p * eta
        w_t = wx * tx + wy * ty
        w_n = _cross(tx, ty, wx, wy)
        root = math.sqrt(max(va * va - w_n * w_n, 1e-6))
        a_ff = va * (1.0 + w_t / root) * q.curvature_1_m * max(vx * tx + vy * ty, 0.0)
        accel = a_fb + s * s * a_ff
        heading_rate = accel / va
        # altitude: the path's, with its climb rate (down along the tangent) fed forward
        gamma, gamma_sat = self._hold_path_altitude(state, q, th, vg, min_th=1e-9)
        cmd = attitude_command(self.outer, state, heading_rate, gamma, gamma_sat)
        course_ref = math.atan2(by, bx)
        course = math.atan2(vy, vx)
        diag = GuidanceDiagnostics(e, course_ref, accel / vg, heading_rate,
                                   wrap_pi_exact(course - course_ref), False)
        self._extra = (e, e_b, th_l, feas, accel, q.s_m)
        if self._at_open_end(q.s_m) and vx * tx + vy * ty >= 0.0 and e < e_b:
            self._done = True
        return GuidanceOutput(cmd, diag)

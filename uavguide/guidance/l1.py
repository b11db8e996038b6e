"""ArduPlane's L1 guidance (Park, Deyst and How 2004, as ArduPilot's AP_L1_Control applies it):
straight legs between waypoints and loiter circles.  See docs/l1.md.

Conventions: positions and velocities are horizontal NE (x North, y East, metres, m/s); the
2-D cross product is a x b = a_N b_E - a_E b_N.  A lateral acceleration (m/s^2) is positive to
the right (a right turn, course increasing clockwise from North), as a positive bank.

**Legs** (A to B, unit direction t_AB).  With V_g the ground speed, period T and damping zeta:

    L1   = max(zeta T V_g / pi, L1_MIN_M)                  the look-ahead distance
    e    = (p - A) x t_AB                                  cross track (m, > 0: left of the leg)
    nu2  = atan2(v x t_AB, v . t_AB)                       the velocity's angle to the leg
    nu1  = asin(clamp(e / L1, -sin 45 deg, +sin 45 deg))   the angle to the L1 point
    nu   = clamp(nu1 + I + nu2, -90 deg, +90 deg)
    a    = 4 zeta^2 V_g^2 / L1 sin(nu)                     K_L1 = 4 zeta^2 (2 at zeta = 1/sqrt 2)

I is the cross-track integrator (gain ``xtrack_i``, 1/s): it integrates nu1 while |nu1| < 5
degrees and is held within +-0.1 rad, so a steady crosswind does not leave a steady offset.
Far behind A (more than L1 from A and more than 45 degrees behind its start), and more than
3 s of flight beyond B, the law steers straight at A (resp. B): nu is the angle from the velocity
to that point, as in ArduPlane.

**Loiter** (centre C, radius R, sense lambda = +1 clockwise seen from above, -1 counter-clockwise):

    omega = 2 pi / T,  K_x = omega^2,  K_v = 2 zeta omega
    r_hat = (p - C) / |p - C|;  v_t = lambda (r_hat x v)  (the speed along the circle's sense)
    e_c   = |p - C| - R;  e_c_dot = v . r_hat
    a_PD  = K_x e_c + K_v e_c_dot  (not below 0 when moving inwards the wrong way round)
    a_circ = lambda (a_PD + v_t^2 / max(R / 2, R + e_c))
    a_cap  = 4 zeta^2 V_g^2 / L1 sin(nu_c),  nu_c = atan2(r_hat x v, -(v . r_hat)) clamped to +-90 deg

Outside the circle (e_c > 0) the capture command a_cap, which steers at the centre, is used
while it asks for less turning in the loiter's sense than a_circ; otherwise a_circ.

The lateral acceleration becomes a heading rate a / Va for the shared outer loop, whose
coordinated turn phi = atan(u Va / g) is then atan(a / g): ArduPlane's bank demand.
The law is pure: no clock (time from the state, for the integrator), no I/O.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from uavguide.commands import OuterLoopConfig, altitude_loop, attitude_command
from uavguide.geometry.angles import wrap_pi_exact
from uavguide.geometry.arrays import FloatArray
from uavguide.geometry.constants import TWO_PI
from uavguide.guidance.base import GuidanceLaw, Vec2Like, ground_velocity_ne
from uavguide.types import GuidanceDiagnostics, GuidanceOutput, VehicleState

L1_MIN_M = 1.0                  # the look-ahead never shrinks below this (m): stopped in a headwind
MIN_SPEED_M_S = 0.1             # below this the velocity is the heading at this speed (as ArduPlane)
SIN_NU1_MAX = math.sqrt(0.5)    # |nu1| <= 45 deg
NU_MAX_RAD = 0.5 * math.pi
XTRACK_I_WINDOW_RAD = math.radians(5.0)
XTRACK_I_LIMIT_RAD = 0.1
BEYOND_B_S = 3.0                # seconds of flight past B after which the law steers at B
HALF_PI = 0.5 * math.pi


def _cross(ax: float, ay: float, bx: float, by: float) -> float:
    return ax * by - ay * bx


def l1_distance_m(period_s: float, damping: float, ground_speed_m_s: float) -> float:
    """L1 = zeta T V_g / pi (at least ``L1_MIN_M``)."""
    return max(damping * period_s * ground_speed_m_s / math.pi, L1_MIN_M)


def l1_lateral_acceleration_m_s2(nu_rad: float, ground_speed_m_s: float, l1_m: float, damping: float) -> float:
    """a = 4 zeta^2 V_g^2 / L1 sin(nu), nu limited to +-90 deg."""
    nu = max(-NU_MAX_RAD, min(NU_MAX_RAD, nu_rad))
    return 4.0 * damping * damping * ground_speed_m_s * ground_speed_m_s / l1_m * math.sin(nu)


class Leg:
    """A straight leg from ``a_ne_m`` to ``b_ne_m`` (horizontal, m), with the altitudes (m above
    home) at both ends; ``infinite``: a line without ends (no steering at A or B)."""

    __slots__ = ("ax", "ay", "bx", "by", "tx", "ty", "length_m", "alt_a_m", "alt_b_m", "infinite")

    def __init__(self, a_ne_m: Vec2Like, b_ne_m: Vec2Like, alt_a_m: float, alt_b_m: float,
                 infinite: bool = False) -> None:
        self.ax, self.ay = float(a_ne_m[0]), float(a_ne_m[1])
        self.bx, self.by = float(b_ne_m[0]), float(b_ne_m[1])
        dx, dy = self.bx - self.ax, self.by - self.ay
        self.length_m = math.hypot(dx, dy)
        if not self.length_m > 1e-6:
            raise ValueError(f"a leg needs two distinct points, got {tuple(a_ne_m)} and {tuple(b_ne_m)}")
        self.tx, self.ty = dx / self.length_m, dy / self.length_m
        self.alt_a_m, self.alt_b_m = float(alt_a_m), float(alt_b_m)
        self.infinite = infinite


class Loiter:
    """A loiter circle: centre (N, E m), radius (m), ``clockwise`` sense seen from above, altitude."""

    __slots__ = ("cx", "cy", "radius_m", "sense", "altitude_m")

    def __init__(self, center_ne_m: Vec2Like, radius_m: float, clockwise: bool, altitude_m: float) -> None:
        if not radius_m > 0:
            raise ValueError(f"a loiter radius must be > 0, got {radius_m}")
        self.cx, self.cy = float(center_ne_m[0]), float(center_ne_m[1])
        self.radius_m = float(radius_m)
        self.sense = 1.0 if clockwise else -1.0
        self.altitude_m = float(altitude_m)


class L1Law(GuidanceLaw):
    """L1 guidance over a list of legs (flown in order; ``closed`` loops) or one loiter."""

    name = "l1"
    extra_channels = {"l1": ("leg_index", "l1_distance_m", "nu_rad", "lateral_accel_m_s2", "xtrack_integral_rad")}

    def __init__(self, segments: Sequence[Leg] | Loiter, *, outer: OuterLoopConfig, period_s: float = 17.0,
                 damping: float = 0.75, xtrack_i: float = 0.02, closed: bool = False,
                 waypoint_radius_m: float = 0.0) -> None:
        if not (period_s > 0 and damping > 0 and xtrack_i >= 0 and waypoint_radius_m >= 0):
            raise ValueError("period_s and damping must be > 0, xtrack_i and waypoint_radius_m >= 0")
        self.loiter: Loiter | None
        self.legs: list[Leg]
        if isinstance(segments, Loiter):
            self.loiter, self.legs = segments, []
        else:
            self.loiter, self.legs = None, list(segments)
        if self.loiter is None and not self.legs:
            raise ValueError("L1 needs at least one leg or a loiter")
        self.outer = outer
        self.period_s, self.damping, self.xtrack_i = float(period_s), float(damping), float(xtrack_i)
        self.closed = closed
        self.waypoint_radius_m = float(waypoint_radius_m)
        self.index = 0
        self._done = False
        self._integral = 0.0
        self._t_prev: float | None = None
        self._altitude = altitude_loop(outer)
        self._extra = (0.0, math.nan, math.nan, math.nan, 0.0)

    @property
    def finished(self) -> bool:
        return self._done

    def extra_values(self) -> dict[str, tuple[float, ...]]:
        return {"l1": self._extra}

    # ------------------------------------------------------------------ geometry
    def _advance(self, px: float, py: float) -> None:
        """Move to the next leg once B is reached (within the waypoint radius or past its finish line)."""
        while not self._done:
            leg = self.legs[self.index]
            along = (px - leg.ax) * leg.tx + (py - leg.ay) * leg.ty
            near_b = math.hypot(px - leg.bx, py - leg.by) <= self.waypoint_radius_m
            if leg.infinite or not (along >= leg.length_m or near_b):
                return
            if self.index + 1 < len(self.legs):
                self.index += 1
            elif self.closed and len(self.legs) > 1:
                self.index = 0
            else:
                self._done = True
            if self.index == 0 and self.closed:
                return                 # one switch per step on a loop

    def _leg_accel(self, leg: Leg, px: float, py: float, vx: float, vy: float, vg: float, l1: float,
                   dt: float) -> tuple[float, float, float]:
        """(lateral acceleration, nu, cross-track error) on a leg."""
        rx, ry = px - leg.ax, py - leg.ay
        dist_a = math.hypot(rx, ry)
        along = rx * leg.tx + ry * leg.ty
        xtrack = _cross(rx, ry, leg.tx, leg.ty)
        if not leg.infinite and dist_a > l1 and along / max(dist_a, 1.0) < -SIN_NU1_MAX:
            ux, uy = -rx / dist_a, -ry / dist_a                  # far behind A: steer at A
            nu = math.atan2(_cross(vx, vy, ux, uy), vx * ux + vy * uy)
            self._integral = 0.0
        elif not leg.infinite and along > leg.length_m + vg * BEYOND_B_S:
            bx, by = leg.bx - px, leg.by - py                    # far beyond B: steer at B
            d = max(math.hypot(bx, by), 1e-9)
            nu = math.atan2(_cross(vx, vy, bx / d, by / d), (vx * bx + vy * by) / d)
            self._integral = 0.0
        else:
            nu2 = math.atan2(_cross(vx, vy, leg.tx, leg.ty), vx * leg.tx + vy * leg.ty)
            s1 = max(-SIN_NU1_MAX, min(SIN_NU1_MAX, xtrack / l1))
            nu1 = math.asin(s1)
            if self.xtrack_i > 0.0 and abs(nu1) < XTRACK_I_WINDOW_RAD:
                self._integral = max(-XTRACK_I_LIMIT_RAD,
                                     min(XTRACK_I_LIMIT_RAD, self._integral + nu1 * self.xtrack_i * dt))
            elif self.xtrack_i == 0.0:
                self._integral = 0.0
            nu = nu1 + self._integral + nu2
        return l1_lateral_acceleration_m_s2(nu, vg, l1, self.damping), nu, xtrack

    def _loiter_accel(self, lo: Loiter, px: float, py: float, vx: float, vy: float, vg: float,
                      l1: float) -> tuple[float, float, float]:
        """(lateral acceleration, nu of the capture, radial error) on the loiter circle."""
        rx, ry = px - lo.cx, py - lo.cy
        r = math.hypot(rx, ry)
        if r < 0.1:                                  # on the centre: any radial direction will do
            ux, uy = (vx / vg, vy / vg)
        else:
            ux, uy = rx / r, ry / r
        xv_cap = _cross(ux, uy, vx, vy)              # speed along the circle, clockwise positive
        lv_cap = -(vx * ux + vy * uy)                # speed towards the centre
        nu = math.atan2(xv_cap, lv_cap)
        a_cap = l1_lateral_acceleration_m_s2(nu, vg, l1, self.damping)
        omega = TWO_PI / self.period_s
        kx, kv = omega * omega, 2.0 * self.damping * omega
        err = r - lo.radius_m
        a_pd = err * kx - lv_cap * kv
        v_t = xv_cap * lo.sense
        if lv_cap < 0.0 and v_t < 0.0:               # flying out and the wrong way round: no inward push
            a_pd = max(a_pd, 0.0)
        a_ctr = v_t * v_t / max(0.5 * lo.radius_m, lo.radius_m + err)
        a_circ = lo.sense * (a_pd + a_ctr)
        if err > 0.0 and lo.sense * a_cap < lo.sense * a_circ:
            return a_cap, nu, err
        return a_circ, nu, err

    # ------------------------------------------------------------------ step
    def step(self, state: VehicleState) -> GuidanceOutput:
        px, py = state.north_m, state.east_m
        vx, vy, vg = ground_velocity_ne(state)
        dt = 0.0 if self._t_prev is None or state.t_s < self._t_prev else state.t_s - self._t_prev
        self._t_prev = state.t_s
        l1 = l1_distance_m(self.period_s, self.damping, vg)
        climb_ref = 0.0
        if self.loiter is not None:
            accel, nu, err = self._loiter_accel(self.loiter, px, py, vx, vy, vg, l1)
            alt_ref = self.loiter.altitude_m
            course_ref = math.atan2(vy, vx) if vg > 0 else state.yaw_rad
            rx, ry = px - self.loiter.cx, py - self.loiter.cy
            if math.hypot(rx, ry) > 0.1:             # the circle's direction where the vehicle is
                course_ref = math.atan2(self.loiter.sense * rx, -self.loiter.sense * ry)
        else:
            self._advance(px, py)
            leg = self.legs[self.index]
            accel, nu, err = self._leg_accel(leg, px, py, vx, vy, vg, l1, dt)
            frac = max(0.0, min(1.0, ((px - leg.ax) * leg.tx + (py - leg.ay) * leg.ty) / leg.length_m))
            alt_ref = leg.alt_a_m + frac * (leg.alt_b_m - leg.alt_a_m)
            if 0.0 < frac < 1.0:
                climb_ref = vg * (leg.alt_b_m - leg.alt_a_m) / leg.length_m
            course_ref = math.atan2(leg.ty, leg.tx)
        va = state.airspeed_m_s if state.airspeed_m_s > MIN_SPEED_M_S else MIN_SPEED_M_S
        heading_rate = accel / va                    # atan(u Va / g) = atan(a / g): ArduPlane's bank
        gamma, gamma_sat = self._altitude.step(state.t_s, alt_ref, -state.down_m, -state.v_down_m_s,
                                               state.airspeed_m_s, climb_ref)
        cmd = attitude_command(self.outer, state, heading_rate, gamma, gamma_sat)
        course = math.atan2(vy, vx)
        diag = GuidanceDiagnostics(err, wrap_pi_exact(course_ref), accel / vg,
                                   heading_rate, wrap_pi_exact(course - course_ref), False)
        self._extra = (float(self.index), l1, nu, accel, self._integral)
        return GuidanceOutput(cmd, diag)

    def segment_polylines(self, spacing_m: float = 1.0, max_points: int = 2000) -> list[FloatArray] | None:
        """Waypoint legs as flown: straight 3-D segments (N, E, down), altitude interpolated
        along each; None for a line or a loiter (the metrics rebuild those from the path spec)."""
        if self.loiter is not None or self.legs[0].infinite:
            return None
        import numpy as np

        out: list[FloatArray] = []
        for leg in self.legs:
            n = int(min(max_points, max(2, math.ceil(leg.length_m / spacing_m) + 1)))
            f = np.linspace(0.0, 1.0, n)
            out.append(np.column_stack([leg.ax + f * (leg.bx - leg.ax), leg.ay + f * (leg.by - leg.ay),
                                        -(leg.alt_a_m + f * (leg.alt_b_m - leg.alt_a_m))]))
        return out

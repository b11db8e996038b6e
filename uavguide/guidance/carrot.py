"""Carrot-chasing path following (A. Tsourdos, B. White and M. Shanmugavel, "Cooperative Path
Planning of Unmanned Aerial Vehicles", Wiley 2011, ch. 5; P. B. Sujit, S. Saripalli and
J. B. Sousa, "Unmanned Aerial Vehicle Path Following: A Survey and Analysis of Algorithms for
Fixed-Wing Unmanned Aerial Vehicles", IEEE Control Systems Magazine 34(1), 2014), on any path
of the project through the path-query interface (``uavguide.paths.query``).
See docs/carrot.md.

Conventions: horizontal NE (x North, y East), metres, m/s; courses chi, headings psi and
line-of-sight angles in radians clockwise from North; a heading rate is positive turning
right (clockwise seen from above).  The wind is the state's estimate.  V_g is the ground
speed, V_a the airspeed.

Per step, with p the vehicle's position, v its ground velocity, delta the look-ahead:

    c      = nearest point of the path to p (arc length s)      the projection
    t      = the path point at s + delta                        the carrot (virtual target)
    psi_d  = atan2(t_E - p_E, t_N - p_N)                        the line of sight to the carrot
    chi_dot_c = kappa wrap(psi_d - chi)                         kappa: the gain (1/s)
    kappa     = gain_1_s clamp(V_g / V_a, 0.5, 2)   (``ground_speed_scheduled``; else gain_1_s)

The source writes u = kappa (psi_d - psi) V_a with psi the heading (a no-wind kinematic
model); here the ground course chi = atan2(v_E, v_N) replaces the heading, so that in wind the
ground track (not the nose) points at the carrot, and the course rate becomes the heading
rate of a coordinated turn in wind (as the HGVF and the vector field do):

    psi_dot_c = chi_dot_c V_g / (V_a cos(chi - psi))

limited to +-g tan(roll limit) / V_a (the rate the roll limit allows; reported as roll
saturation), bank atan(psi_dot_c V_a / g) in ``uavguide.commands.attitude_command``.

On a straight line the carrot is the projection plus delta along the line (Sujit et al.'s
"R + delta"); on a circle of radius R it is the point delta / R radians further round the
circle (their angular look-ahead), seen from a vehicle on the circle at delta / (2 R) inside
the tangent (the inscribed angle).  docs/carrot.md derives the default gain from the
linearisation about a line.

Degenerate states: ground speed below ``MIN_SPEED_M_S``: the course is the heading and the
wind correction is left out; the carrot within ``MIN_LOS_M`` horizontally (a 3-D path's
vertical stretch): the line of sight is the carrot's own tangent course.  Altitude: the
path's at the nearest point, its climb rate fed forward (as NPFG).  The law is pure: no
clock (time from the state), no I/O.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from uavguide.commands import OuterLoopConfig, attitude_command, heading_rate_for_course_rate
from uavguide.geometry.angles import wrap_pi
from uavguide.guidance.base import QueryLaw
from uavguide.types import GuidanceDiagnostics, GuidanceOutput, VehicleState

if TYPE_CHECKING:
    from uavguide.paths.query import PathPoint, PathQuery

MIN_SPEED_M_S = 1e-3          # ground speed below this: the course is the heading
MIN_DENOMINATOR_M_S = 1e-3    # V_a cos(chi - psi) below this: no wind correction of the rate
MIN_LOS_M = 1e-6              # a carrot nearer than this (horizontally): its tangent is the LOS
SCHEDULE_MIN, SCHEDULE_MAX = 0.5, 2.0   # bounds of the gain's ground-speed factor V_g / V_a


def carrot_gain_1_s(airspeed_m_s: float, look_ahead_m: float) -> float:
    """The default gain kappa = 2 V_a / delta: damping 1/sqrt(2) about a line and, in still air,
    exactly the turn rate V_a / R on a circle of radius R (docs/carrot.md)."""
    return 2.0 * airspeed_m_s / look_ahead_m


class CarrotLaw(QueryLaw):
    """Carrot chasing on a path query (``uavguide.paths.query.PathQuery``)."""

    name = "carrot"
    extra_channels = {"carrot": ("track_error_m", "carrot_north_m", "carrot_east_m", "los_rad", "s_m", "gain_1_s")}

    def __init__(self, query: PathQuery, *, outer: OuterLoopConfig, look_ahead_m: float, gain_1_s: float,
                 ground_speed_scheduled: bool = True, path_is_3d: bool = False) -> None:
        if not (look_ahead_m > 0 and gain_1_s > 0):
            raise ValueError("look_ahead_m and gain_1_s must be > 0")
        super().__init__(query, outer, path_is_3d)
        self.look_ahead_m, self.gain_1_s = float(look_ahead_m), float(gain_1_s)
        self.ground_speed_scheduled = bool(ground_speed_scheduled)

    def carrot(self, state: VehicleState) -> tuple[PathPoint, PathPoint]:
        """(nearest path point, carrot point) for ``state`` (advances the nearest-point hint)."""
        q = self._nearest(state)
        return q, self.query.ahead(q, self.look_ahead_m, t_s=state.t_s)

    def step(self, state: VehicleState) -> GuidanceOutput:
        out = self.outer
        px, py = state.north_m, state.east_m
        vx, vy = state.v_north_m_s, state.v_east_m_s
        vg = math.hypot(vx, vy)
        chi = math.atan2(vy, vx) if vg >= MIN_SPEED_M_S else state.yaw_rad
        q, c = self.carrot(state)
        lx, ly = c.north_m - px, c.east_m - py
        singular = math.hypot(lx, ly) < MIN_LOS_M
        if singular:
            los = math.atan2(c.tangent_ned[1], c.tangent_ned[0])
        else:
            los = math.atan2(ly, lx)
        course_err = wrap_pi(los - chi)     # (los is atan2's, in (-pi, pi] already)
        va = state.airspeed_m_s if state.airspeed_m_s > 0.0 else 0.0
        kappa = self.gain_1_s
        if self.ground_speed_scheduled and va > MIN_SPEED_M_S:
            r = vg / va
            kappa *= SCHEDULE_MIN if r < SCHEDULE_MIN else SCHEDULE_MAX if r > SCHEDULE_MAX else r
        course_rate = kappa * course_err
        heading_rate, rate_clamped = heading_rate_for_course_rate(course_rate, vg, va, chi, state.yaw_rad,
                                                                  out.roll_limit_rad)
        # altitude: the path's at the nearest point, its climb rate (down along the tangent) fed forward
        tx, ty, _ = q.tangent_ned
        th = math.hypot(tx, ty)
        gamma, gamma_sat = self._hold_path_altitude(state, q, th, vg, min_th=1e-9)
        cmd = attitude_command(out, state, heading_rate, gamma, gamma_sat, roll_saturated=rate_clamped)
        e = q.distance_m
        diag = GuidanceDiagnostics(e, los, course_rate, heading_rate, -course_err, singular)
        self._extra = (e, c.north_m, c.east_m, los, q.s_m, kappa)
        if self._at_open_end(q.s_m) and vx * tx + vy * ty >= 0.0 and e < self.look_ahead_m:
            self._done = True
        return GuidanceOutput(cmd, diag)

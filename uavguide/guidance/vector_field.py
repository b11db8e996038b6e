"""Beard and McLain's vector-field path following (R. W. Beard and T. W. McLain, "Small
Unmanned Aircraft: Theory and Practice", Princeton 2012, ch. 10; D. R. Nelson, D. B. Barber,
T. W. McLain and R. W. Beard, "Vector Field Path Following for Miniature Air Vehicles",
IEEE Trans. Robotics 2007): straight lines and orbits.  See docs/vector_field.md.

Conventions: horizontal NE (x North, y East), metres, m/s; courses chi and headings psi in
radians clockwise from North; a heading rate is positive turning right (clockwise seen from
above).  The 2-D cross product is a x b = a_N b_E - a_E b_N.  The wind is the state's estimate.

**Straight line** through r with course chi_q (unit direction q = (cos chi_q, sin chi_q)):

    e_py  = -sin(chi_q) (p_N - r_N) + cos(chi_q) (p_E - r_E)     cross track, > 0 right of the line
    chi_c = chi_q - chi_inf (2 / pi) atan(k_path e_py)

Far off the line chi_c tends to chi_q -+ chi_inf (the approach angle); on it chi_c = chi_q.

**Orbit** of centre c, radius rho, sense lambda = +1 clockwise seen from above, -1 counter-
clockwise (a mission circle's ``direction`` +1 is counter-clockwise: lambda = -direction):

    d      = |p - c|,  varphi = atan2(p_E - c_E, p_N - c_N)      the vehicle seen from the centre
    chi_c  = varphi + lambda (pi / 2 + atan(k_orbit (d - rho) / rho))

On the circle chi_c is the tangent in the orbit's sense; far outside it points at the centre,
at the centre it points outwards.

**Course loop** (the book leaves it to the autopilot's course-hold loop; here, as in Nelson
et al.'s Lyapunov design but with a proportional term in place of their sliding mode):

    chi_dot_c = [chi_c_dot]_ff + course_gain wrap(chi_c - chi)
    [chi_c_dot]_ff = d chi_c / dt along the ground velocity v (closed form below; 0 when
                     ``feed_forward`` is off)
        line:  -chi_inf (2 / pi) k_path e_py_dot / (1 + (k_path e_py)^2),  e_py_dot = n . v
        orbit: varphi_dot + lambda (k_orbit / rho) d_dot / (1 + (k_orbit (d - rho) / rho)^2),
               varphi_dot = ((p - c) x v) / d^2,  d_dot = (p - c) . v / d
    psi_dot_c = chi_dot_c V_g / (V_a cos(chi - psi))   (the coordinated turn in wind, as the HGVF)

limited to +-g tan(roll limit) / V_a (the rate the roll limit allows; reported as roll
saturation), bank atan(psi_dot_c V_a / g) in ``uavguide.commands.attitude_command``.

Degenerate states: ground speed below ``MIN_SPEED_M_S``: the course is the heading and the
wind correction is left out; closer than ``MIN_CENTRE_DISTANCE_M`` to the orbit centre (varphi
undefined): the course command is the present course (fly straight out; ``singular``).
The law is pure: no clock (time from the state), no I/O.
"""

from __future__ import annotations

import math

from uavguide.commands import OuterLoopConfig, altitude_loop, attitude_command, heading_rate_for_course_rate
from uavguide.geometry.angles import wrap_pi
from uavguide.guidance.base import GuidanceLaw, Vec2Like
from uavguide.types import GuidanceDiagnostics, GuidanceOutput, VehicleState

MIN_SPEED_M_S = 1e-3          # ground speed below this: the course is the heading
MIN_DENOMINATOR_M_S = 1e-3    # V_a cos(chi - psi) below this: no wind correction of the rate
MIN_CENTRE_DISTANCE_M = 1e-6  # nearer the orbit centre than this: varphi undefined
TWO_OVER_PI = 2.0 / math.pi
HALF_PI = 0.5 * math.pi


def line_course_rad(chi_q_rad: float, cross_track_m: float, chi_inf_rad: float, k_path_1_m: float) -> float:
    """chi_c = chi_q - chi_inf (2 / pi) atan(k_path e_py) (e_py > 0 right of the line)."""
    return chi_q_rad - chi_inf_rad * TWO_OVER_PI * math.atan(k_path_1_m * cross_track_m)


def orbit_course_rad(varphi_rad: float, distance_m: float, radius_m: float, sense: float, k_orbit: float) -> float:
    """chi_c = varphi + lambda (pi / 2 + atan(k_orbit (d - rho) / rho)), lambda = +1 clockwise."""
    return varphi_rad + sense * (HALF_PI + math.atan(k_orbit * (distance_m - radius_m) / radius_m))


class StraightLine:
    """An infinite line through ``point_ne_m`` with course ``course_rad``, at ``altitude_m``."""

    __slots__ = ("rn", "re", "chi_q", "qn", "qe", "altitude_m")

    def __init__(self, point_ne_m: Vec2Like, course_rad: float, altitude_m: float) -> None:
        self.rn, self.re = float(point_ne_m[0]), float(point_ne_m[1])
        self.chi_q = wrap_pi(float(course_rad))
        self.qn, self.qe = math.cos(self.chi_q), math.sin(self.chi_q)
        self.altitude_m = float(altitude_m)


class Orbit:
    """A circle: centre (N, E m), radius (m), ``clockwise`` seen from above, altitude (m)."""

    __slots__ = ("cn", "ce", "radius_m", "sense", "altitude_m")

    def __init__(self, center_ne_m: Vec2Like, radius_m: float, clockwise: bool, altitude_m: float) -> None:
        if not radius_m > 0:
            raise ValueError(f"an orbit radius must be > 0, got {radius_m}")
        self.cn, self.ce = float(center_ne_m[0]), float(center_ne_m[1])
        self.radius_m = float(radius_m)
        self.sense = 1.0 if clockwise else -1.0
        self.altitude_m = float(altitude_m)


class VectorFieldLaw(GuidanceLaw):
    """Beard and McLain's vector field on one straight line or one orbit."""

    name = "vector_field"
    extra_channels = {"vector_field": ("error_m", "course_cmd_rad", "course_rate_ff_rad_s", "course_rate_cmd_rad_s")}

    def __init__(self, path: StraightLine | Orbit, *, outer: OuterLoopConfig, chi_inf_rad: float = math.radians(60.0),
                 k_path_1_m: float = 0.025, k_orbit: float = 4.0, course_gain_1_s: float = 1.0,
                 feed_forward: bool = True) -> None:
        if not (0.0 < chi_inf_rad <= HALF_PI and k_path_1_m > 0 and k_orbit > 0 and course_gain_1_s > 0):
            raise ValueError("need 0 < chi_inf_rad <= pi/2 and k_path_1_m, k_orbit, course_gain_1_s > 0")
        if not isinstance(path, (StraightLine, Orbit)):
            raise TypeError(f"a vector-field path is a StraightLine or an Orbit, got {type(path).__name__}")
        self.path = path
        self.outer = outer
        self.chi_inf_rad, self.k_path_1_m, self.k_orbit = float(chi_inf_rad), float(k_path_1_m), float(k_orbit)
        self.course_gain_1_s = float(course_gain_1_s)
        self.feed_forward = bool(feed_forward)
        self._altitude = altitude_loop(outer)
        self._extra = (math.nan,) * 4

    def extra_values(self) -> dict[str, tuple[float, ...]]:
        return {"vector_field": self._extra}

    def course_command(self, pn: float, pe: float, vn: float, ve: float,
                       chi_rad: float) -> tuple[float, float, float, bool]:
        """(chi_c, its feed-forward rate along v, the error (m), singular) at position p with
        ground velocity v; ``chi_rad`` (the present course) is the command at the orbit centre."""
        p = self.path
        if isinstance(p, StraightLine):
            dn, de = pn - p.rn, pe - p.re
            e = -p.qe * dn + p.qn * de
            chi_c = line_course_rad(p.chi_q, e, self.chi_inf_rad, self.k_path_1_m)
            e_dot = -p.qe * vn + p.qn * ve
            ke = self.k_path_1_m * e
            ff = -self.chi_inf_rad * TWO_OVER_PI * self.k_path_1_m * e_dot / (1.0 + ke * ke)
            return chi_c, ff, e, False
        rn, re = pn - p.cn, pe - p.ce
        d = math.hypot(rn, re)
        rho = p.radius_m
        if d < MIN_CENTRE_DISTANCE_M:
            return chi_rad, 0.0, d - rho, True
        varphi = math.atan2(re, rn)
        chi_c = orbit_course_rad(varphi, d, rho, p.sense, self.k_orbit)
        varphi_dot = (rn * ve - re * vn) / (d * d)
        d_dot = (rn * vn + re * ve) / d
        x = self.k_orbit * (d - rho) / rho
        ff = varphi_dot + p.sense * (self.k_orbit / rho) * d_dot / (1.0 + x * x)
        return chi_c, ff, d - rho, False

    def step(self, state: VehicleState) -> GuidanceOutput:
        out = self.outer
        vn, ve = state.v_north_m_s, state.v_east_m_s
        vg = math.hypot(vn, ve)
        chi = math.atan2(ve, vn) if vg >= MIN_SPEED_M_S else state.yaw_rad
        chi_c, ff, err, singular = self.course_command(state.north_m, state.east_m, vn, ve, chi)
        if not self.feed_forward:
            ff = 0.0
        course_err = wrap_pi(chi_c - chi)
        course_rate = ff + self.course_gain_1_s * course_err
        heading_rate, rate_clamped = heading_rate_for_course_rate(course_rate, vg, state.airspeed_m_s, chi,
                                                                  state.yaw_rad, out.roll_limit_rad)
        gamma, gamma_sat = self._altitude.step(state.t_s, self.path.altitude_m, -state.down_m, -state.v_down_m_s,
                                               state.airspeed_m_s, 0.0)
        cmd = attitude_command(out, state, heading_rate, gamma, gamma_sat, roll_saturated=rate_clamped)
        chi_c = wrap_pi(chi_c)
        diag = GuidanceDiagnostics(err, chi_c, course_rate, heading_rate, -course_err, singular)
        self._extra = (err, chi_c, ff, course_rate)
        return GuidanceOutput(cmd, diag)

"""The 2-D guiding vector field of Kapitanyuk, Garcia de Marina, Proskurnikov and Cao,
"Guiding vector field algorithm for a moving path following problem", IFAC 2017
(seed: gvf-moving-path-following-kapitanyuk-2017).  Equation numbers are the paper's.

Model (1): p_dot = s m(alpha) + w, alpha_dot = u.  The path {phi(r) = 0} is attached
to a frame O_T moving at constant velocity v_T with fixed orientation alpha_T:
r = R(alpha_T)^T (p - p_T), r_dot = R(alpha_T)^T (p_dot - v_T)            (8)

With n = grad phi, tau = E n (E = [[0, 1], [-1, 0]], times ``direction``), e = psi(phi):
  v = tau - k_n e n,  m_d = v / |v|                                       (11, 12)
  v_dot = (E - k_n e I) H r_dot - k_n e_dot n,  e_dot = psi'(phi) n^T r_dot  (13, 14)
  m_d_dot = -(1/|v|) E m_d m_d^T E v_dot,   omega_d = -m_d_dot^T E m_d       (15, 16)
  m_r = r_dot / |r_dot|,  delta = directed angle from m_d to m_r in (-pi, pi]
  u* = omega_d - k_delta delta                                             (22)
  u = u* |r_dot| / (s m_r^T R(alpha_T)^T m)                                (18, 24)

Conventions: (x, y) = (North, East) and angles clockwise from North, so
m(alpha) = (cos alpha, sin alpha) and R(a) = [[cos a, -sin a], [sin a, cos a]]
satisfy the paper's R_dot = -alpha_dot E R; every formula carries over unchanged.
(The paper's Paparazzi flight used East-North axes, so our track of its
sinusoid is the mirror image of its Fig. 4; distances and errors are the same.)
Since m_d^T E m_d = 0, omega_d simplifies to (m_d^T E v_dot) / |v|.

Measured inputs: p and p_dot are the state's position and *ground* velocity (what
GPS gives, = s m + w), alpha is the yaw (heading), s the airspeed.

Singular points (documented rule): where |v| < SINGULAR_V (the field is
undefined: grad phi = 0), the law commands zero turn rate (hold heading), keeps
the last desired course for the diagnostics and sets ``singular = True``.
Holding a heading leaves an isolated singular point within one step, and at a
figure-8 crossing it flies straight through, which is the intended behaviour.

Excess wind (documented rule): let w_r = r_dot - s R^T m be the wind relative
to the frame as the law sees it (ground velocity minus air velocity, path
axes; R^T (w - v_T) in model (1)).  Where |w_r| >= s (the paper's Assumption 1
violated: wind at or above the airspeed, or the frame outrunning the
aircraft), and also where |r_dot| < MIN_REL_SPEED_M_S (no relative course) or
s m_r^T R^T m < MIN_DENOMINATOR_M_S (eq. 18 ill-posed), the law leaves eq. 18
for the rule below.  With |w_r| < s the denominator is
s (s + w_r^T R^T m) / |r_dot| >= s (s - |w_r|) / |r_dot| > 0, so in ordinary
wind none of this happens and the law is eqs. 8-24 unchanged.  (Switching on
the sign of the denominator alone is not enough: in excess wind eq. 18 drives
the heading towards the boundary m perpendicular to r_dot and the two rules
then fight there, a bang-bang roll.)  No heading can then make the course
follow m_d, but the cross-track part of the field is often still achievable,
so the law gives up the along-track part and keeps the cross-track one
(``excess_wind_heading``): with n^ = n / |n| (pointing towards increasing
phi) and t^ = d E n^ (the path's travel direction at the vehicle's level set,
E (a, b) = (b, -a)), the target air direction is

  m* = m_a t^ + m_n n^,  m_n = clip(m_d^T n^ - w_r^T n^ / s, -1, 1),
  m_a = +sqrt(1 - m_n^2),

i.e. the heading whose ground velocity s m* + w_r crosses the level sets at
s m_d^T n^, the rate the field asks for in still air, and of the two such
headings the one that makes the most progress along t^ (it points up the path,
into a headwind).  If the cross-wind component w_r^T n^ is too strong for that
(|m_n| clipped to 1) it heads straight across the path against it, which
minimises the drift.  In a pure headwind along the path (w_r^T n^ = 0) this is
m* = m_d: the heading that maximises the progress m_d^T (s m + w_r) along the
field.  Unlike that pure progress rule (always m* = m_d, blind to the wind) it
also cancels a cross-wind, and unlike choosing the heading that minimises the
angle between the ground velocity and m_d (the idea behind NPFG's bearing
feasibility, Stastny & Siegwart 2019) it is continuous when m_d points
straight into the wind (on the path in a pure headwind): there two mirror-image
headings, one each side of the wind, minimise that angle, and a law that picks
one switches sides each time it crosses the path.  The turn rate is proportional:

  u = -k_delta wrap(alpha - alpha*),  |u| <= g tan(roll limit) / s,

alpha* the heading of m* (world frame, clockwise from North; wrap to
(-pi, pi]; a positive error, heading to the right of alpha*, gives a left
turn).  These steps keep ``singular = True`` (so summaries can count them) and
report eq. 22's u* and delta as usual (0 where |r_dot| ~ 0).  With
s < MIN_REL_SPEED_M_S nothing is achievable and the law holds the heading.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from uavguide.commands import OuterLoopConfig, altitude_loop, attitude_command
from uavguide.geometry.angles import wrap_pi_exact
from uavguide.geometry.arrays import FloatArray
from uavguide.geometry.constants import G_M_S2
from uavguide.guidance.base import GuidanceLaw
from uavguide.paths.spec import Path2D
from uavguide.types import GuidanceDiagnostics, GuidanceOutput, VehicleState

if TYPE_CHECKING:                 # numpy.typing costs about 0.2 s to import: annotations only
    import numpy.typing as npt

SINGULAR_V = 1e-6            # |v| below this: grad phi is (numerically) zero
MIN_REL_SPEED_M_S = 1e-3     # |r_dot| below this: relative course undefined
MIN_DENOMINATOR_M_S = 1e-3   # s m_r^T R^T m below this: eq. 18 not invertible

PSI_KINDS = ("identity", "atan")

#: ``GvfLaw.field``'s terms: (desired course (rad), u* (eq. 22), u (eq. 18; None in excess wind), delta)
FieldTerms = tuple[float, float, float | None, float]


@dataclass(frozen=True, slots=True)
class GvfGains:
    """k_n: convergence gain (1/unit of phi); k_delta: heading gain (1/s);
    psi: the error map e = psi(phi) ("identity" or "atan": e = s atan(phi / s))."""

    k_n: float
    k_delta: float
    psi: str = "identity"
    psi_scale: float = 1.0

    def __post_init__(self) -> None:
        if self.psi not in PSI_KINDS:
            raise ValueError(f"psi must be one of {PSI_KINDS}, got {self.psi!r}")


def _psi(gains: GvfGains, phi: float) -> tuple[float, float]:
    """(e, de/dphi)."""
    if gains.psi == "identity":
        return phi, 1.0
    s = gains.psi_scale
    q = phi / s
    return s * math.atan(q), 1.0 / (1.0 + q * q)


class GvfLaw(GuidanceLaw):
    """The seed's 2-D GVF with wind and a moving frame, plus the shared outer loops."""

    name = "gvf"

    def __init__(self, path: Path2D, gains: GvfGains, outer: OuterLoopConfig) -> None:
        self.path = path
        self.gains = gains
        self.outer = outer
        f = path.frame
        self._c, self._s = math.cos(f.rotation_rad), math.sin(f.rotation_rad)
        self._last_course = 0.0
        self._altitude = altitude_loop(outer)

    def _in_path_frame(self, st: VehicleState) -> tuple[float, float, float, float]:
        """Eq. (8): (r_x, r_y, r_dot_x, r_dot_y), the position and ground velocity relative to
        the moving frame, in its axes (m, m/s)."""
        f = self.path.frame
        c, s = self._c, self._s
        t = st.t_s
        dn = st.north_m - (f.origin_north_m + f.velocity_north_m_s * t)
        de = st.east_m - (f.origin_east_m + f.velocity_east_m_s * t)
        wn, we = st.v_north_m_s - f.velocity_north_m_s, st.v_east_m_s - f.velocity_east_m_s
        return c * dn + s * de, -s * dn + c * de, c * wn + s * we, -s * wn + c * we

    def field(self, st: VehicleState) -> tuple[float, FieldTerms | None]:
        """Evaluate eqs. (8)-(24) at the state.

        Returns ``(e, terms)``: ``terms`` is None at a singular point, else
        ``(desired_course_rad, u_star, u, delta)`` with ``u`` None in excess wind
        (Assumption 1 violated) or where eq. 18 is ill-posed.
        """
        f = self.path.frame
        rx, ry, rdx, rdy = self._in_path_frame(st)
        phi, nx, ny, hxx, hxy, hyy = self.path.curve.eval(rx, ry)
        g = self.gains
        e, dpsi = _psi(g, phi)
        d = self.path.direction
        # tau = d E n,  E (a, b) = (b, -a);  (11)
        kne = g.k_n * e
        vx, vy = d * ny - kne * nx, -d * nx - kne * ny
        vnorm = math.hypot(vx, vy)
        rspeed = math.hypot(rdx, rdy)
        # heading in the path frame: R^T m = (cos(yaw - a_T), sin(yaw - a_T))
        ha = st.yaw_rad - f.rotation_rad
        mx, my = math.cos(ha), math.sin(ha)
        if vnorm < SINGULAR_V or rspeed < MIN_REL_SPEED_M_S:
            return e, None
        mdx, mdy = vx / vnorm, vy / vnorm
        # (13)-(14): v_dot = (d E - k_n e I) H r_dot - k_n e_dot n
        edot = dpsi * (nx * rdx + ny * rdy)
        hrx, hry = hxx * rdx + hxy * rdy, hxy * rdx + hyy * rdy
        vdx = d * hry - kne * hrx - g.k_n * edot * nx
        vdy = -d * hrx - kne * hry - g.k_n * edot * ny
        # (15)-(16): omega_d = (m_d^T E v_dot) / |v|,  a^T E b = a_x b_y - a_y b_x
        omega_d = (mdx * vdy - mdy * vdx) / vnorm
        mrx, mry = rdx / rspeed, rdy / rspeed
        # delta: directed angle from m_d to m_r; sin(delta) = -m_r^T E m_d, cos = m_r^T m_d
        sin_d = -(mrx * mdy - mry * mdx)
        cos_d = mrx * mdx + mry * mdy
        delta = math.atan2(sin_d, cos_d)
        u_star = omega_d - g.k_delta * delta                      # (22)
        sa = st.airspeed_m_s
        denom = sa * (mrx * mx + mry * my)
        desired_course = math.atan2(mdy, mdx) + f.rotation_rad
        # Assumption 1: |w_r| < s, w_r = r_dot - s R^T m (the relative wind the law sees)
        excess = math.hypot(rdx - sa * mx, rdy - sa * my) >= sa
        if excess or denom < MIN_DENOMINATOR_M_S:
            return e, (desired_course, u_star, None, delta)
        u = u_star * rspeed / denom                              # (18), (24)
        return e, (desired_course, u_star, u, delta)

    def excess_wind_heading(self, st: VehicleState) -> float | None:
        """Target heading alpha* (rad, world, clockwise from North) of the excess-wind
        rule (module docstring), or None where it is undefined (|v| or |grad phi| ~ 0,
        airspeed below MIN_REL_SPEED_M_S).  Defined at every state, but the law uses it
        only in excess wind (``field`` returns u None)."""
        s_air = st.airspeed_m_s
        if not s_air >= MIN_REL_SPEED_M_S:
            return None
        f = self.path.frame
        rx, ry, rdx, rdy = self._in_path_frame(st)
        phi, nx, ny = self.path.curve.eval(rx, ry)[:3]
        g = self.gains
        e, _ = _psi(g, phi)
        d = self.path.direction
        kne = g.k_n * e
        vx, vy = d * ny - kne * nx, -d * nx - kne * ny
        vnorm = math.hypot(vx, vy)
        nnorm = math.hypot(nx, ny)
        if vnorm < SINGULAR_V or not nnorm > 0.0:
            return None
        ux, uy = nx / nnorm, ny / nnorm                  # n^
        tx, ty = d * uy, -d * ux                          # t^ = d E n^
        ha = st.yaw_rad - f.rotation_rad                  # heading in the path frame
        # w_r = r_dot - s R^T m: the wind relative to the frame, in path axes
        wrx, wry = rdx - s_air * math.cos(ha), rdy - s_air * math.sin(ha)
        m_n = ((vx * ux + vy * uy) / vnorm) - (wrx * ux + wry * uy) / s_air
        m_n = max(-1.0, min(1.0, m_n))
        m_a = math.sqrt(1.0 - m_n * m_n)
        hx, hy = m_a * tx + m_n * ux, m_a * ty + m_n * uy
        return math.atan2(hy, hx) + f.rotation_rad

    def _excess_wind_turn_rate(self, st: VehicleState) -> float:
        """u = -k_delta wrap(alpha - alpha*), limited to the coordinated-turn rate at the
        roll limit; 0 (hold heading) where alpha* is undefined."""
        target = self.excess_wind_heading(st)
        if target is None:
            return 0.0
        u = -self.gains.k_delta * wrap_pi_exact(st.yaw_rad - target)
        u_max = G_M_S2 * math.tan(self.outer.roll_limit_rad) / st.airspeed_m_s
        return max(-u_max, min(u_max, u))

    def step(self, state: VehicleState) -> GuidanceOutput:
        e, terms = self.field(state)
        singular = terms is None or terms[2] is None
        u: float | None
        if terms is None:
            desired, u_star, u, delta = self._last_course, 0.0, 0.0, 0.0
            # |r_dot| ~ 0 with a defined field: wind at the airspeed (module docstring)
            u = self._excess_wind_turn_rate(state)
        else:
            desired, u_star, u, delta = terms
            self._last_course = desired
            if u is None:                                    # eq. 18 ill-posed: excess wind
                u = self._excess_wind_turn_rate(state)
        gamma, gamma_sat = self._altitude.step(state.t_s, self.path.altitude_m, -state.down_m,
                                               -state.v_down_m_s, state.airspeed_m_s)
        cmd = attitude_command(self.outer, state, u, gamma, gamma_sat)
        # (tracking error, desired course, course rate u*, heading rate u, course error, singular)
        diag = GuidanceDiagnostics(e, wrap_pi_exact(desired), u_star, u, delta, singular)
        return GuidanceOutput(cmd, diag)


def field_direction_ne(path: Path2D, k_n: float, north_m: npt.ArrayLike, east_m: npt.ArrayLike, t_s: float,
                       psi: str = "identity", psi_scale: float = 1.0) -> tuple[FloatArray, FloatArray]:
    """Unit guiding direction m_d (eq. 12) in world (north, east) at the given points.

    Vectorised (arrays of one shape); for a moving frame the field is the one the
    vehicle would see *relative to the frame* at time ``t_s``.  Points where the
    field is singular get NaN.
    """
    f = path.frame
    x, y = f.to_path(np.asarray(north_m, float), np.asarray(east_m, float), t_s)
    phi, nx, ny = path.curve.eval(x, y)[:3]
    phi, nx, ny = (np.broadcast_to(np.asarray(a, float), x.shape) for a in (phi, nx, ny))
    if psi == "identity":
        e = phi
    else:
        e = psi_scale * np.arctan(phi / psi_scale)
    d = path.direction
    vx, vy = d * ny - k_n * e * nx, -d * nx - k_n * e * ny
    norm = np.hypot(vx, vy)
    with np.errstate(invalid="ignore", divide="ignore"):
        mx = np.where(norm < SINGULAR_V, np.nan, vx / norm)
        my = np.where(norm < SINGULAR_V, np.nan, vy / norm)
    c, s = math.cos(f.rotation_rad), math.sin(f.rotation_rad)
    return c * mx - s * my, s * mx + c * my

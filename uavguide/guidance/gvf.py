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
undefined: grad phi = 0), where |r_dot| < MIN_REL_SPEED_M_S (no relative course)
or where s m_r^T R^T m < MIN_DENOMINATOR_M_S (eq. 18 ill-posed: Assumption 1
violated), the law commands zero turn rate (hold heading), keeps the last
desired course for the diagnostics and sets ``singular = True``.  Holding a
heading leaves an isolated singular point within one step, and at a figure-8
crossing it flies straight through, which is the intended behaviour.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uavguide.commands import OuterLoopConfig, flight_path_for_altitude, roll_from_heading_rate, \
    thrust_for_airspeed
from uavguide.paths.spec import Path2D
from uavguide.types import AttitudeCommand, GuidanceDiagnostics, GuidanceOutput, VehicleState

SINGULAR_V = 1e-6            # |v| below this: grad phi is (numerically) zero
MIN_REL_SPEED_M_S = 1e-3     # |r_dot| below this: relative course undefined
MIN_DENOMINATOR_M_S = 1e-3   # s m_r^T R^T m below this: eq. 18 not invertible

PSI_KINDS = ("identity", "atan")


@dataclass(frozen=True, slots=True)
class GvfGains:
    """k_n: convergence gain (1/unit of phi); k_delta: heading gain (1/s);
    psi: the error map e = psi(phi) ("identity" or "atan": e = s atan(phi / s))."""

    k_n: float
    k_delta: float
    psi: str = "identity"
    psi_scale: float = 1.0

    def __post_init__(self):
        if self.psi not in PSI_KINDS:
            raise ValueError(f"psi must be one of {PSI_KINDS}, got {self.psi!r}")


def _psi(gains: GvfGains, phi: float) -> tuple[float, float]:
    """(e, de/dphi)."""
    if gains.psi == "identity":
        return phi, 1.0
    s = gains.psi_scale
    q = phi / s
    return s * math.atan(q), 1.0 / (1.0 + q * q)


class GvfLaw:
    """The seed's 2-D GVF with wind and a moving frame, plus the shared outer loops."""

    name = "gvf"

    def __init__(self, path: Path2D, gains: GvfGains, outer: OuterLoopConfig):
        self.path = path
        self.gains = gains
        self.outer = outer
        f = path.frame
        self._c, self._s = math.cos(f.rotation_rad), math.sin(f.rotation_rad)
        self._last_course = 0.0

    def field(self, st: VehicleState):
        """Evaluate eqs. (8)-(24) at the state.

        Returns ``(e, terms)``: ``terms`` is None at a singular point, else
        ``(desired_course_rad, u_star, u, delta)`` with ``u`` None where eq. 18 is
        ill-posed.
        """
        f = self.path.frame
        c, s = self._c, self._s
        t = st.t_s
        # (8): path-frame position and velocity
        dn = st.north_m - (f.origin_north_m + f.velocity_north_m_s * t)
        de = st.east_m - (f.origin_east_m + f.velocity_east_m_s * t)
        rx, ry = c * dn + s * de, -s * dn + c * de
        wn, we = st.v_north_m_s - f.velocity_north_m_s, st.v_east_m_s - f.velocity_east_m_s
        rdx, rdy = c * wn + s * we, -s * wn + c * we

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
        denom = st.airspeed_m_s * (mrx * mx + mry * my)
        desired_course = math.atan2(mdy, mdx) + f.rotation_rad
        if denom < MIN_DENOMINATOR_M_S:
            return e, (desired_course, u_star, None, delta)
        u = u_star * rspeed / denom                              # (18), (24)
        return e, (desired_course, u_star, u, delta)

    def step(self, state: VehicleState) -> GuidanceOutput:
        e, terms = self.field(state)
        singular = terms is None or terms[2] is None
        if terms is None:
            desired, u_star, u, delta = self._last_course, 0.0, 0.0, 0.0
        else:
            desired, u_star, u, delta = terms
            self._last_course = desired
            if u is None:
                u = 0.0
        out = self.outer
        roll, roll_sat = roll_from_heading_rate(u, state.airspeed_m_s, out.roll_limit_rad)
        gamma, gamma_sat = flight_path_for_altitude(self.path.altitude_m, -state.down_m,
                                                    state.airspeed_m_s, out.altitude_gain_1_s,
                                                    out.flight_path_limit_rad)
        cmd = AttitudeCommand(
            t_s=state.t_s, roll_rad=roll, pitch_rad=gamma + out.pitch_offset_rad,
            flight_path_rad=gamma, thrust=thrust_for_airspeed(out, state.airspeed_m_s),
            airspeed_cmd_m_s=out.airspeed_cmd_m_s, heading_rate_cmd_rad_s=u,
            roll_saturated=roll_sat, pitch_saturated=gamma_sat)
        diag = GuidanceDiagnostics(
            tracking_error=e, desired_course_rad=math.remainder(desired, 2 * math.pi),
            course_rate_cmd_rad_s=u_star, heading_rate_cmd_rad_s=u, course_error_rad=delta,
            singular=singular)
        return GuidanceOutput(cmd, diag)


def field_direction_ne(path: Path2D, k_n: float, north_m, east_m, t_s: float,
                       psi: str = "identity", psi_scale: float = 1.0):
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

"""Singularity-free parametric guiding vector field (Yao, Garcia de Marina and Cao,
"Singularity-free guiding vector field for robot navigation", IEEE TRO 2021),
for a parametric 3-D curve x = f(w) (``uavguide.paths.parametric3d``), flown by a
fixed-wing aircraft through the shared outer loops.

Derivation (re-derived here from the paper's construction; no code was copied)
----------------------------------------------------------------------------
Lift the path to R^4 with the virtual coordinate.  The coordinate the field
lives in is xi = (x_1, x_2, x_3, xi_4) with xi_4 = w / beta, so that
f(w) = f(beta xi_4).  The path is the intersection of the three hypersurfaces

    phi_i(xi) = L (x_i - f_i(beta xi_4)),          i = 1, 2, 3,

whose gradients are  grad phi_i = L (e_i - beta f_i'(w) e_4).  The field is the
paper's "wedge of the gradients plus convergence" form

    chi = s * wedge(grad phi_1, grad phi_2, grad phi_3) - sum_i k_i phi_i grad phi_i.

The wedge (generalised cross product) is the vector u with u . y =
det[grad phi_1; grad phi_2; grad phi_3; y] for all y; for the block matrix
[[I, -beta f'], [y_1:3^T, y_4]] this determinant is y_4 + beta f' . y_1:3, so
wedge = L^3 (beta f', 1): it is tangent to the lifted path and orthogonal to
every grad phi_i.  (The paper writes the variable row first, which gives the
factor (-1)^n = -1 for n = 3.)  Expanding the convergence term,

    chi_i = L ( s L^2 beta f_i'(w) - k_i phi_i ),                   i = 1..3
    chi_4 = L ( s L^2          + beta sum_i k_i phi_i f_i'(w) ).

With s = -1 this is exactly the reference's form (and the paper's (-1)^n sign):
the vehicle then travels towards decreasing w.  ``direction`` = s; the default
s = +1 flies the curve in the sense of increasing w.

Motion.  The aircraft cannot set its speed, so the field is followed with the
horizontal speed normalisation: with V_g the horizontal ground speed,
x_dot_1:3 = V_g chi_1:3 / |chi_1:2|.  In NED chi_3 is the *down* component, so the
reference's "climb rate V_g chi_3 / |chi_1:2|" is the down rate and the climb
command is h_dot = -V_g chi_3 / |chi_1:2|.
The virtual coordinate obeys xi_4_dot = V_g chi_4 / |chi_1:2|, hence

    w_dot = beta V_g chi_4 / |chi_1:2|.

The factor beta is required for consistency: on the path (phi = 0) the field is
s L^3 (beta f', 1), so x_dot = s V_g f' / |f'_1:2| and w_dot = s V_g / |f'_1:2|, i.e.
x_dot = f'(w) w_dot -- the vehicle and the virtual point f(w) move together.
Without beta the virtual point would run away 1/beta = 100 times too fast.

Properties (checked in tests/core/test_pgvf.py):

* chi never vanishes: the wedge is orthogonal to the convergence term, so
  |chi| >= |wedge| = L^3 sqrt(1 + beta^2 |f'|^2) > 0 everywhere.  There is no
  singular point and no mode switch, including at self-intersections.
* chi_4 itself CAN vanish, contrary to a common reading:
  chi_4 = L^3 (s + (beta / L) sum_i k_i e_i f_i'), e = x - f(w) in metres.  It keeps
  the sign s (and |chi_4| >= L^3 (1 - (beta / L) max_i k_i |e| |f'|)) inside the
  tube |e| |f'| < L / (beta max k).  Outside it, when the vehicle is far *behind*
  the virtual point, chi_4 changes sign and w runs back to meet the vehicle;
  that is the field's along-track convergence, not a singularity.
* phi decays along the flow: phi_dot = -(V_g / |chi_1:2|) L^2 (I + beta^2 f' f'^T) K phi.
* The horizontal normalisation |chi_1:2| can vanish (only where the vehicle is
  displaced from f(w) by exactly s f'_1:2 / kappa horizontally, see below): a
  fixed-wing artefact, not a zero of chi.  There |chi_1:2| is floored at
  H_FLOOR * L^3 beta |f'_1:2|, the last desired course is held and the diagnostics
  report ``singular = True``.  This never happens in the test flights.

Gain scaling
------------
Divide chi by L^3 and write e = x - f (metres) and kappa_i = k_i / (L beta):

    chi_1:3 ~ beta (s f' - kappa e),   chi_4 ~ s + beta^2 kappa . (e f').

So L is redundant (it only rescales k), and the geometry is set by two numbers:

* the approach distance d_c = |f'_1:2| / kappa: at a cross-track error e the field
  points atan(e / d_c) towards the path; the cross-track error decays at about
  V_g / d_c.  The public defaults (L = 0.1, beta = 0.01, k_i = 0.001) give
  kappa = 1, i.e. d_c = |f'| metres: about 200-300 m for the paper's paths of
  hundreds of metres, but for a figure-8 of ~100 m half-length it is as soft
  as the path is large.
* the along-track pull beta^2 kappa |f'|: the virtual point's along-track error
  decays at about V_g beta^2 kappa |f'_1:2| = V_g (beta |f'|)^2 / d_c.  With
  beta = 0.01 this is reasonable for |f'| ~ 50-300 m (beta |f'| ~ 0.5-3); for much
  smaller or larger curves choose beta ~ 1 / |f'|_rms.

Chosen default: ``k=None`` scales k to the curve, k_i = L beta F / d_c with
F = rms of |f'_1:2| over the curve and d_c = ``approach_distance_m`` (30 m:
about 1.5-2 minimum turn radii of a small UAV at 12-15 m/s and 45 deg bank, and
V/d_c ~ 0.5 1/s, a factor 2 below k_psi = 1 1/s so the course loop keeps up).
Passing ``k=(0.001, 0.001, 0.001)`` restores the paper's gains.

Course and turn-rate command
----------------------------
desired course chi_d = atan2(chi_2, chi_1) (clockwise from North).  The field's
rotation along the motion: chi_dot_i = L (s L^2 beta f_i'' w_dot - k_i L (x_dot_i - f_i' w_dot))
(x_dot = the measured ground velocity), omega_d = (chi_1 chi_dot_2 - chi_2 chi_dot_1) / |chi_1:2|^2.
Course-rate command u* = omega_d - k_psi wrap(course - chi_d); heading rate
u = u* V_g / (V_a cos(course - heading)) (the wind correction of the 2-D law, eq. 24;
u = u* when that denominator is below 1e-3 m/s), then roll via
``commands.roll_from_heading_rate``.  Flight path gamma_c = atan2(climb, V_g) limited
by the outer loop's flight-path limit; pitch = gamma_c + pitch_offset; thrust by
``commands.thrust_for_airspeed``.

Time: w is explicit internal state, advanced only by ``step`` by forward Euler
with the rate computed at the previous step over dt = state.t_s - previous t_s
(dt <= 0: no advance).  On the first call w = w0, or the parameter of the curve
point nearest (3-D) to the vehicle when w0 is None.  w is never wrapped.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from uavguide.commands import OuterLoopConfig, attitude_command
from uavguide.geometry.angles import clamp, wrap_pi_exact
from uavguide.geometry.arrays import FloatArray, Vec3Like
from uavguide.guidance.base import GuidanceLaw
from uavguide.paths.parametric3d import ParametricCurve3D
from uavguide.types import GuidanceDiagnostics, GuidanceOutput, VehicleState

PAPER_L = 0.1
PAPER_BETA = 0.01
PAPER_K = (0.001, 0.001, 0.001)
DEFAULT_APPROACH_DISTANCE_M = 30.0
H_FLOOR = 1e-6               # |chi_1:2| floor, relative to L^3 beta |f'_1:2|
MIN_DENOMINATOR_M_S = 1e-3   # Va cos(course - heading) below this: u = u*


def scaled_gains(curve: ParametricCurve3D, approach_distance_m: float = DEFAULT_APPROACH_DISTANCE_M,
                 L: float = PAPER_L, beta: float = PAPER_BETA) -> tuple[float, float, float]:
    """k_i = L beta F / d_c with F the rms horizontal |f'| over the curve (module docstring)."""
    d = curve.sample_derivative(720)
    F = float(np.sqrt(np.mean(d[:, 0] ** 2 + d[:, 1] ** 2)))
    if not F > 0:
        F = float(np.sqrt(np.mean(np.sum(d ** 2, axis=1))))
    k = L * beta * F / float(approach_distance_m)
    return (k, k, k)


def field4(curve: ParametricCurve3D, x_ned_m: Vec3Like, w: float, L: float, beta: float, k: Sequence[float],
           direction: int = 1) -> FloatArray:
    """The 4-D field chi(x, w) (module docstring), as a numpy (4,) array."""
    f, d1, _ = curve.eval(float(w))
    s = float(direction)
    phi = [L * (float(x_ned_m[i]) - f[i]) for i in range(3)]
    out = [L * (s * L * L * beta * d1[i] - k[i] * phi[i]) for i in range(3)]
    out.append(L * (s * L * L + beta * sum(k[i] * phi[i] * d1[i] for i in range(3))))
    return np.array(out)


class ParametricGvfLaw(GuidanceLaw):
    """Yao et al.'s singularity-free GVF on a parametric 3-D curve, with the shared outer loops."""

    name = "pgvf"
    extra_channels = {"pgvf": ("w", "target_north_m", "target_east_m", "target_down_m")}

    def __init__(self, curve: ParametricCurve3D, *, outer: OuterLoopConfig, L: float = PAPER_L,
                 beta: float = PAPER_BETA, k: float | Sequence[float] | None = None, k_psi: float = 1.0,
                 w0: float | None = None, direction: int = 1,
                 approach_distance_m: float = DEFAULT_APPROACH_DISTANCE_M):
        if direction not in (1, -1):
            raise ValueError(f"direction must be 1 or -1, got {direction}")
        if not (L > 0 and beta > 0 and k_psi > 0):
            raise ValueError("L, beta and k_psi must be > 0")
        if k is None:
            k = scaled_gains(curve, approach_distance_m, L, beta)
        elif isinstance(k, (int, float)):
            k = (float(k),) * 3
        k = tuple(float(v) for v in k)
        if len(k) != 3 or not all(v > 0 for v in k):
            raise ValueError(f"k must be three positive gains, got {k!r}")
        self.curve = curve
        self.outer = outer
        self.L, self.beta, self.k, self.k_psi = float(L), float(beta), k, float(k_psi)
        self.direction = direction
        self.w0 = w0
        self.w: float | None = None
        self._t_prev: float | None = None
        self._w_dot = 0.0
        self._target = (math.nan, math.nan, math.nan)
        self._last_course = 0.0
        self.last_chi: tuple[float, float, float, float] | None = None

    # ------------------------------------------------------------------ field
    def field(self, x_ned_m: Vec3Like, w: float) -> FloatArray:
        """chi(x, w) in R^4 with this law's gains."""
        return field4(self.curve, x_ned_m, w, self.L, self.beta, self.k, self.direction)

    def reset(self) -> None:
        self.w, self._t_prev, self._w_dot = None, None, 0.0

    # ------------------------------------------------------------------- step
    def step(self, state: VehicleState) -> GuidanceOutput:
        x = (state.north_m, state.east_m, state.down_m)
        if self.w is None:
            self.w = float(self.w0) if self.w0 is not None else self.curve.nearest_w(x)
        elif self._t_prev is not None:               # (set with w by every step)
            dt = state.t_s - self._t_prev
            if dt > 0.0:
                self.w += self._w_dot * dt
        self._t_prev = state.t_s
        w = self.w

        L, beta, k, s = self.L, self.beta, self.k, float(self.direction)
        f, d1, d2 = self.curve.eval(w)
        self._target = f
        e = [x[i] - f[i] for i in range(3)]
        phi = [L * ei for ei in e]
        L2b = L * L * beta
        chi = [L * (s * L2b * d1[i] - k[i] * phi[i]) for i in range(3)]
        chi.append(L * (s * L * L + beta * sum(k[i] * phi[i] * d1[i] for i in range(3))))
        self.last_chi = (chi[0], chi[1], chi[2], chi[3])
        # chi never vanishes (|chi| >= |wedge| = L^3 sqrt(1 + beta^2 |f'|^2)); see docstring
        assert chi[0] * chi[0] + chi[1] * chi[1] + chi[2] * chi[2] + chi[3] * chi[3] > 0.0

        vg = state.ground_speed_m_s
        h = math.hypot(chi[0], chi[1])
        floor = H_FLOOR * L * L2b * math.hypot(d1[0], d1[1])
        singular = not h > floor
        if singular:
            h = max(floor, 1e-300)
        w_dot = beta * vg * chi[3] / h
        self._w_dot = w_dot

        course = state.course_rad
        if singular:
            desired = self._last_course
            omega_d = 0.0
        else:
            desired = math.atan2(chi[1], chi[0])
            self._last_course = desired
            xd = (state.v_north_m_s, state.v_east_m_s, state.v_down_m_s)
            cd = [L * (s * L2b * d2[i] * w_dot - k[i] * L * (xd[i] - d1[i] * w_dot)) for i in range(2)]
            omega_d = (chi[0] * cd[1] - chi[1] * cd[0]) / (h * h)
        delta = wrap_pi_exact(course - desired)
        u_star = omega_d - self.k_psi * delta
        denom = state.airspeed_m_s * math.cos(course - state.yaw_rad)
        u = u_star * vg / denom if denom > MIN_DENOMINATOR_M_S and vg > 0.0 else u_star

        out = self.outer
        climb = -vg * chi[2] / h            # chi_3 is the down component (NED)
        gamma_raw = math.atan2(climb, max(vg, 1e-3))
        gamma = clamp(gamma_raw, -out.flight_path_limit_rad, out.flight_path_limit_rad)
        cmd = attitude_command(out, state, u, gamma, gamma != gamma_raw)
        diag = GuidanceDiagnostics(
            tracking_error=math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]),
            desired_course_rad=wrap_pi_exact(desired), course_rate_cmd_rad_s=u_star,
            heading_rate_cmd_rad_s=u, course_error_rad=delta, singular=singular)
        return GuidanceOutput(cmd, diag)

    # ------------------------------------------------------------ extras/plots
    def extra_values(self) -> dict[str, tuple[float, ...]]:
        """The ``extra_channels`` values of the last step: (w, target N, E, D)."""
        n, e, d = self._target
        return {"pgvf": (math.nan if self.w is None else self.w, n, e, d)}

    def segment_polylines(self, spacing_m: float = 1.0, max_points: int = 2000) -> list[FloatArray]:
        """The curve as one segment, sampled uniformly in its parameter (exact points of the
        curve), at most about ``spacing_m`` apart and at most ``max_points`` points; a closed
        curve's first point is repeated at the end."""
        curve = self.curve
        closed = curve.period_w is not None
        probe = np.asarray(curve.sample(4096), float)
        if closed:
            probe = np.vstack([probe, probe[:1]])
        chord = float(np.max(np.linalg.norm(np.diff(probe, axis=0), axis=1)))
        n = int(min(max_points - 1, max(8, math.ceil(chord * (len(probe) - 1) / spacing_m * 1.01))))
        seg = np.asarray(curve.sample(n if closed else n + 1), float)
        return [np.vstack([seg, seg[:1]]) if closed else seg]

    def polyline_ned(self, spacing_m: float = 1.0) -> FloatArray:
        """(N, 3) points along one period of the curve (or its w_range), ~``spacing_m`` apart
        by arc length; a closed curve's polyline repeats its first point at the end."""
        if not spacing_m > 0:
            raise ValueError("spacing_m must be > 0")
        curve = self.curve
        closed = curve.period_w is not None
        dense = curve.sample(8000)
        if closed:
            dense = np.vstack([dense, dense[:1]])
        seg = np.linalg.norm(np.diff(dense, axis=0), axis=1)
        sarc = np.concatenate([[0.0], np.cumsum(seg)])
        total = float(sarc[-1])
        n = max(2, int(math.ceil(total / spacing_m)) + 1)
        targets = np.linspace(0.0, total, n)
        return np.column_stack([np.interp(targets, sarc, dense[:, i]) for i in range(3)])

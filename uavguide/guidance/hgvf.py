"""Hybrid gradient vector fields (HGVF) of Zhao et al. 2023 (seed:
hybrid-gradient-vector-fields-zhao-2023, sections 2 and 4), for sequences of the 3-D
primitives of ``uavguide.paths.primitives3d`` (lines, helices, arcs).

Field (one primitive, c = (n, e, d) NED metres):
  V = (w1 a1^2 + w2 a2^2) / 2 with w_i = s_i^2, s_i = primitive.surface_scales_m
      (so that s_i a_i ~ metres near the curve; lines: s = (1, 1), helices (R/2, 1)),
  F = -k_conv grad V + k_circ lambda (s1 grad a1) x (s2 grad a2),  returned normalised.
  lambda = lam * primitive.circulation_sign: with lam = +1 the circulation points along the
  primitive's travel direction on the curve (the sign is fixed once, at construction of the
  primitive, from (grad a1 x grad a2) . tangent at the start); lam = -1 reverses it.
  Since the circulation is orthogonal to grad V, dV/dt = -k_conv |grad V|^2 along F.
  k_conv has the unit 1/m: at a distance 1/k_conv from the curve convergence and
  circulation have equal weight (10 m for the paper's k_conv = 0.1).

Surface units (``surface_units``, docs/hgvf.md "Surface units"): the field can be built on
the configuration space measured in a length unit L instead of metres, c~ = c / L.  The
weighted surfaces are then e_i / L and their gradients with respect to c~ are the metre
gradients, so
  F_L(c; k_conv, k_circ) = -k_conv sum_i (e_i / L) grad e_i + k_circ lambda grad e1 x grad e2
                         = F_metres(c; k_conv / L, k_circ)       (e_i = s_i a_i, exactly),
and k_conv has the unit 1/L.  "metres": L = 1 m (the default); "seconds": L = V_a x 1 s, the
design airspeed's metres per second of flight, so k_conv is in 1/s and is the field's own
convergence rate (the linearised cross-track e' = -k_conv e near the curve), the same at
every airspeed; "turn_radius": L = V_a^2 / (g tan(roll limit)); "paper": L = 1 m on the
primitives' unweighted surfaces (s = (1, 1): lines in metres, the helix cylinder
dimensionless, as the primitives write the paper's surfaces).

Commands: chi_c = atan2(F_e, F_n); gamma_c = sat(-asin(F_d / |F|)) within
+-outer.flight_path_limit_rad; a course loop with feed-forward
  chi_dot_c = d(chi_c)/dt along the ground velocity (central finite difference of the field
              of the active primitive at c +- v dt, dt = FD_DT_S) + course_gain wrap(chi_c - chi),
  psi_dot_c = chi_dot_c V_g / (V_a cos(chi - psi))   (coordinated turn in wind, see commands.py),
  limited to +-g tan(roll_limit) / V_a (the rate the roll limit allows, so the unicycle and
  the aircraft see the same bounded command), roll from commands.roll_from_heading_rate.

Switching: ``PathManager`` (half-planes with virtual waypoints, see its docstring).

Singular points: where |F| < SINGULAR_F (only on a helix axis: both terms vanish) the field
falls back to the primitive's start tangent and ``singular`` is set; where the horizontal
part of F is below SINGULAR_F the course command holds the previous one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from uavguide.commands import (
    OuterLoopConfig,
    attitude_command,
    heading_rate_for_course_rate,
)
from uavguide.geometry.angles import clamp, wrap_pi, wrap_pi_exact
from uavguide.geometry.arrays import FloatArray, Vec3Like
from uavguide.geometry.turns import turn_radius_m
from uavguide.guidance.base import GuidanceLaw
from uavguide.paths.primitives3d import Helix3D, Primitive3D
from uavguide.types import GuidanceDiagnostics, GuidanceOutput, VehicleState

SINGULAR_F = 1e-9          # |F| (un-normalised) below this: field undefined
MIN_SPEED_M_S = 1e-3       # ground speed below this: course undefined, use the heading
MIN_DENOMINATOR_M_S = 1e-3  # V_a cos(chi - psi) below this: no wind correction of the rate
FD_DT_S = 0.01             # finite-difference time step of the course-rate feed-forward
PROGRESS_MARGIN_RAD = math.pi / 2  # progress check: theta >= theta_halfplane - margin
#: the ``surface_units`` a law can build its field in (see the module docstring)
SURFACE_UNITS = ("metres", "seconds", "turn_radius", "paper")


def surface_normalisation(units: str, airspeed_m_s: float, roll_limit_rad: float) -> tuple[float, bool]:
    """(length unit L in metres, weighted) of ``units`` for an airframe flying at the design
    airspeed ``airspeed_m_s`` (m/s) with bank limit ``roll_limit_rad``: the field is built on
    e_i / L (weighted: e_i = s_i a_i with the primitive's ``surface_scales_m``; not weighted:
    the raw a_i).  The design airspeed, not the measured one, so that the field is a fixed
    function of position (the course feed-forward differentiates it along the motion)."""
    if units == "metres":
        return 1.0, True
    if units == "paper":
        return 1.0, False
    if not (math.isfinite(airspeed_m_s) and airspeed_m_s > 0.0):
        raise ValueError(f"surface_units {units!r} needs an airspeed > 0 m/s, got {airspeed_m_s}")
    if units == "seconds":
        return float(airspeed_m_s) * 1.0, True          # metres flown in 1 s
    if units == "turn_radius":
        if not 0.0 < roll_limit_rad < math.pi / 2.0:
            raise ValueError(f"surface_units 'turn_radius' needs a roll limit in (0, 90) deg, got {roll_limit_rad} rad")
        return turn_radius_m(float(airspeed_m_s), roll_limit_rad), True
    raise ValueError(f"unknown surface_units {units!r} (expected one of {', '.join(SURFACE_UNITS)})")


def hgvf_field_raw(primitive: Primitive3D, c: Vec3Like, k_conv: float = 0.1, k_circ: float = 1.0, lam: int = +1, *,
                   length_unit_m: float = 1.0, weighted: bool = True) -> tuple[FloatArray, float, float, float]:
    """Un-normalised field and error: (F (3,), error_m, a1_scaled, a2_scaled).

    ``error_m`` = sqrt((s1 a1)^2 + (s2 a2)^2): metres for lines (the distance to the line),
    approximately metres near a helix (radial offset and vertical offset from the coil);
    a1_scaled, a2_scaled are s_i a_i (metres), whatever the units of the field.
    ``length_unit_m`` L and ``weighted``: the surface units (``surface_normalisation``): the
    field uses (s_i a_i) / L, with s = (1, 1) when not ``weighted``.
    """
    a1, a2, g1, g2 = primitive.surfaces(c)
    s1, s2 = primitive.surface_scales_m
    a1s, a2s = s1 * a1, s2 * a2
    err = math.hypot(a1s, a2s)
    if not weighted:
        s1 = s2 = 1.0
    u1, u2 = s1 * a1 / length_unit_m, s2 * a2 / length_unit_m
    # written out on floats: np.cross and array arithmetic on 3-vectors cost ~40 us a step
    x1, y1, z1 = s1 * float(g1[0]), s1 * float(g1[1]), s1 * float(g1[2])
    x2, y2, z2 = s2 * float(g2[0]), s2 * float(g2[1]), s2 * float(g2[2])
    kc = k_circ * lam * primitive.circulation_sign
    f = np.array((-k_conv * (u1 * x1 + u2 * x2) + kc * (y1 * z2 - z1 * y2),
                  -k_conv * (u1 * y1 + u2 * y2) + kc * (z1 * x2 - x1 * z2),
                  -k_conv * (u1 * z1 + u2 * z2) + kc * (x1 * y2 - y1 * x2)))
    return f, err, a1s, a2s


def hgvf_field(primitive: Primitive3D, c: Vec3Like, k_conv: float = 0.1, k_circ: float = 1.0, lam: int = +1, *,
               length_unit_m: float = 1.0, weighted: bool = True) -> FloatArray:
    """Unit guiding direction F / |F| (3,) NED at c; lam = +1 circulates along the primitive's
    travel direction; ``length_unit_m``, ``weighted``: the surface units (``hgvf_field_raw``).
    At a singular point (|F| < SINGULAR_F) returns the start tangent."""
    f = hgvf_field_raw(primitive, c, k_conv, k_circ, lam, length_unit_m=length_unit_m, weighted=weighted)[0]
    norm = float(np.linalg.norm(f))
    if not norm >= SINGULAR_F:
        return primitive.tangent_at(0.0)
    return f / norm


class PathManager:
    """Exactly one active primitive; switches at half-planes (the seed's manoeuvre spaces).

    Each primitive contributes ``primitive.halfplanes(virtual_waypoints)``: for a helix turning
    more than pi, virtual waypoints first (one at the middle for a turn <= 2 pi), then the end.
    The manager waits for the next half-plane (w, n) of the active primitive and moves on when
    (c - w) . n >= 0; after the last half-plane of a primitive the next primitive becomes
    active (closed: after the last one, the one at ``loop_start`` again; open: ``finished`` becomes True,
    ``status`` "path_complete", and the last primitive stays active - its field continues
    along the primitive's extension).  At most one half-plane is passed per ``update``.

    Progress check (helices, ``progress_check=True``): a plane through the axis is crossed
    twice per turn, so a helix half-plane at turn angle theta_k only counts once the vehicle's
    unwrapped turn progress is >= theta_k - pi/2.  The progress is tracked statefully: on
    activation it is the vehicle's wrapped turn angle in (-pi, pi] (``Helix3D.wrapped_turn_rad``),
    then it accumulates the wrapped increments of that angle at each update, so it is
    continuous across +-pi and counts full turns (arcs have no altitude to tell turns apart).

    ``virtual_waypoints=False`` and ``progress_check=False`` give the plain end-half-plane
    strategy the seed improves on (kept for tests and comparisons): a helix turning more than
    pi is then cut short because its end half-plane already holds near its start.
    """

    def __init__(self, primitives: Sequence[Primitive3D], closed: bool, *, virtual_waypoints: bool = True,
                 progress_check: bool = True, loop_start: int = 0) -> None:
        if not primitives:
            raise ValueError("at least one primitive is needed")
        if not 0 <= loop_start < len(primitives):
            raise ValueError(f"loop_start {loop_start} outside the {len(primitives)} primitives")
        self.primitives = list(primitives)
        self.closed = bool(closed)
        #: where a closed sequence starts again: after a guidance path flown once, the loop proper
        self.loop_start = int(loop_start)
        self.virtual_waypoints = bool(virtual_waypoints)
        self.progress_check = bool(progress_check)
        self._planes = [p.halfplanes(self.virtual_waypoints) for p in self.primitives]
        self._plane_turns = [p.halfplane_progress_rad(self.virtual_waypoints) for p in self.primitives]
        self.reset()

    def reset(self) -> None:
        self.active_index = 0
        self.halfplane_index = 0
        self.finished = False
        self.switch_count = 0          # half-planes passed (virtual ones included)
        self.primitive_switches = 0    # changes of the active primitive
        self._progress: float | None = None
        self._last_wrapped = 0.0

    @property
    def active(self) -> Primitive3D:
        return self.primitives[self.active_index]

    @property
    def status(self) -> str:
        return "path_complete" if self.finished else "following"

    @property
    def progress_rad(self) -> float | None:
        """Unwrapped turn progress on the active helix (rad), None for a line / before the
        first update."""
        return self._progress

    def _track_progress(self, c: Vec3Like) -> None:
        prim = self.active
        if not isinstance(prim, Helix3D):
            self._progress = None
            return
        w = prim.wrapped_turn_rad(c)
        if self._progress is None:
            self._progress = w
        else:
            self._progress += wrap_pi_exact(w - self._last_wrapped)
        self._last_wrapped = w

    def update(self, c: Vec3Like) -> bool:
        """Advance with the vehicle position c (NED metres); True if a half-plane was passed."""
        c = np.asarray(c, float)
        self._track_progress(c)
        if self.finished:
            return False
        w, n = self._planes[self.active_index][self.halfplane_index]
        if float(np.dot(c - w, n)) < 0.0:
            return False
        theta_k = self._plane_turns[self.active_index][self.halfplane_index]
        if (self.progress_check and theta_k is not None and self._progress is not None
                and self._progress < theta_k - PROGRESS_MARGIN_RAD):
            return False
        self.switch_count += 1
        if self.halfplane_index + 1 < len(self._planes[self.active_index]):
            self.halfplane_index += 1
            return True
        if self.active_index + 1 < len(self.primitives):
            self.active_index += 1
        elif self.closed:
            self.active_index = self.loop_start
        else:
            self.finished = True
            return True
        self.halfplane_index = 0
        self.primitive_switches += 1
        self._progress = None
        self._track_progress(c)
        return True


class HgvfLaw(GuidanceLaw):
    """The HGVF path-following law over a sequence of primitives (see the module docstring).

    ``airspeed_m_s``: the airspeed used in the turn conversions (None: the measured
    ``state.airspeed_m_s``).  ``course_gain`` in 1/s.  ``surface_units`` names the units of
    the field's surfaces (recorded, not used); ``length_unit_m`` and ``weighted_surfaces`` are
    what ``surface_normalisation`` makes of them (defaults: metres).  The law is a pure
    function of the state apart from the path manager's switching state and the last course
    command (held where the horizontal field vanishes).
    """

    name = "hgvf"
    extra_channels = {"hgvf": ("active_index", "course_cmd_rad", "flight_path_cmd_rad", "finished")}

    def __init__(self, primitives: Sequence[Primitive3D], *, closed: bool, outer: OuterLoopConfig,
                 k_conv: float = 0.1, k_circ: float = 1.0, course_gain: float = 1.0,
                 airspeed_m_s: float | None = None, virtual_waypoints: bool = True, loop_start: int = 0,
                 surface_units: str = "metres", length_unit_m: float = 1.0, weighted_surfaces: bool = True) -> None:
        if surface_units not in SURFACE_UNITS:
            raise ValueError(f"unknown surface_units {surface_units!r} (expected one of {', '.join(SURFACE_UNITS)})")
        if not (math.isfinite(length_unit_m) and length_unit_m > 0.0):
            raise ValueError(f"length_unit_m must be a finite length > 0 m, got {length_unit_m}")
        self.primitives = list(primitives)
        self.manager = PathManager(self.primitives, closed, virtual_waypoints=virtual_waypoints,
                                   loop_start=loop_start)
        self.outer = outer
        self.k_conv = float(k_conv)
        self.k_circ = float(k_circ)
        self.course_gain = float(course_gain)
        self.airspeed_m_s = airspeed_m_s
        self.surface_units = surface_units
        self.length_unit_m = float(length_unit_m)
        self.weighted_surfaces = bool(weighted_surfaces)
        self._last_course = self.primitives[0].start_course_rad
        self._last_extra = (0.0, self._last_course, 0.0, 0.0)

    @property
    def finished(self) -> bool:
        return self.manager.finished

    @property
    def status(self) -> str:
        return self.manager.status

    @property
    def active_index(self) -> int:
        return self.manager.active_index

    def _course(self, prim: Primitive3D, c: FloatArray) -> float | None:
        f = hgvf_field_raw(prim, c, self.k_conv, self.k_circ, length_unit_m=self.length_unit_m,
                           weighted=self.weighted_surfaces)[0]
        if math.hypot(f[0], f[1]) < SINGULAR_F:
            return None
        return math.atan2(f[1], f[0])

    def step(self, state: VehicleState) -> GuidanceOutput:
        c = np.array([state.north_m, state.east_m, state.down_m])
        mgr = self.manager
        mgr.update(c)
        prim = mgr.active
        out = self.outer
        f, err, _, _ = hgvf_field_raw(prim, c, self.k_conv, self.k_circ, length_unit_m=self.length_unit_m,
                                      weighted=self.weighted_surfaces)
        fnorm = float(np.linalg.norm(f))
        singular = not fnorm >= SINGULAR_F
        if singular:
            f, fnorm = prim.tangent_at(0.0), 1.0
        fh = math.hypot(f[0], f[1])
        if fh >= SINGULAR_F * fnorm and fh > 0.0:
            chi_c = math.atan2(f[1], f[0])
        else:
            chi_c = self._last_course
            singular = True
        self._last_course = chi_c
        gamma_raw = -math.asin(clamp(float(f[2]) / fnorm, -1.0, 1.0))
        lim = out.flight_path_limit_rad
        gamma_c = clamp(gamma_raw, -lim, lim)

        # course loop with feed-forward of the field's rotation along the ground velocity
        v = np.array([state.v_north_m_s, state.v_east_m_s, state.v_down_m_s])
        vg = math.hypot(v[0], v[1])
        chi = state.course_rad if vg >= MIN_SPEED_M_S else state.yaw_rad
        ff = 0.0
        if not singular and float(np.linalg.norm(v)) > 0.0:
            ahead = self._course(prim, c + v * FD_DT_S)
            behind = self._course(prim, c - v * FD_DT_S)
            if ahead is not None and behind is not None:
                ff = wrap_pi(ahead - behind) / (2.0 * FD_DT_S)
        course_err = wrap_pi(chi_c - chi)
        course_rate = ff + self.course_gain * course_err

        va = self.airspeed_m_s if self.airspeed_m_s is not None else state.airspeed_m_s
        va = max(float(va), 0.0)
        heading_rate, rate_clamped = heading_rate_for_course_rate(course_rate, vg, va, chi, state.yaw_rad,
                                                                  out.roll_limit_rad)
        # the clamp above is the roll limit: report it as roll saturation
        cmd = attitude_command(out, state, heading_rate, gamma_c, gamma_c != gamma_raw, turn_airspeed_m_s=va,
                               roll_saturated=rate_clamped)
        # course error reported as actual minus desired (the sign GvfLaw uses for delta)
        chi_c_wrapped = wrap_pi(chi_c)
        diag = GuidanceDiagnostics(
            tracking_error=err, desired_course_rad=chi_c_wrapped, course_rate_cmd_rad_s=course_rate,
            heading_rate_cmd_rad_s=heading_rate, course_error_rad=-course_err, singular=singular)
        self._last_extra = (float(mgr.active_index), chi_c_wrapped, gamma_c, float(mgr.finished))
        return GuidanceOutput(cmd, diag)

    def extra_values(self) -> dict[str, tuple[float, ...]]:
        """The ``extra_channels`` values of the last step."""
        return {"hgvf": self._last_extra}

    def segment_polylines(self, spacing_m: float = 1.0, max_points: int | None = None) -> list[FloatArray]:
        """Each primitive sampled uniformly in arc length, (N_i, 3) NED metres, at most
        ``spacing_m`` apart; when a segment would then have more than ``max_points`` points,
        the spacing grows to fit the longest."""
        segs = [p.sample(spacing_m) for p in self.primitives]
        if max_points is not None and max((len(s) for s in segs), default=0) > max_points:
            longest = max(float(np.sum(np.linalg.norm(np.diff(s, axis=0), axis=1))) for s in segs)
            segs = [p.sample(max(spacing_m, longest / (max_points - 2))) for p in self.primitives]
        return segs

    def polyline_ned(self, spacing_m: float = 1.0) -> FloatArray:
        """All primitives sampled in order, (N, 3) NED metres (shared joints not repeated)."""
        segs = self.segment_polylines(spacing_m)
        parts = [segs[0]]
        for seg in segs[1:]:
            if np.allclose(seg[0], parts[-1][-1], atol=1e-9):
                seg = seg[1:]
            parts.append(seg)
        return np.vstack(parts)

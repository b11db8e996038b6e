"""One path-query interface for every path kind: nearest point, arc length, tangent,
signed curvature, and the point a given arc length ahead.

Pure geometry: numpy and math only, no I/O, no clock, nothing from mission/sim/link/laws.

Conventions and units
---------------------
* World frame NED, metres (north, east, down); altitude = -down.
* ``s_m``: arc length (m) along the travel direction.  Closed paths wrap s to [0, length).
  3-D paths: s is the 3-D arc length.  2-D paths: the arc length of the horizontal curve.
* ``tangent_ned``: unit tangent in the travel direction (2-D paths: vertical component 0).
* ``curvature_1_m``: signed horizontal curvature d(course)/ds (1/m), course chi =
  atan2(t_east, t_north) measured clockwise from North, s the path's own arc length:
  > 0 turning right (clockwise seen from above), < 0 turning left, 0 on lines.
  For a helix of radius R and flight-path angle gamma this is direction * cos(gamma) / R
  (the horizontal projection's curvature is 1/R = |kappa| / cos(gamma); the 3-D curvature
  is cos(gamma)^2 / R = R / (R^2 + p^2), p = R tan(gamma) the climb per radian).
* ``distance_m``: horizontal distance for 2-D paths (the down coordinate of the query is
  ignored), 3-D distance for 3-D paths; 0 for ``at()``.

2-D implicit curves (``query_for_path2d``)
------------------------------------------
Travel direction: the GVF tangent tau = direction * E grad(phi), E = [[0, 1], [-1, 0]]
(path frame x North, y East when unrotated).  With phi < 0 inside a closed curve,
direction = +1 flies counter-clockwise seen from above (left turns, curvature < 0),
direction = -1 clockwise (curvature > 0).  Curvature of the implicit curve along tau:
kappa = -direction (g_y^2 h_xx - 2 g_x g_y h_xy + g_x^2 h_yy) / |g|^3.
A moving frame: a query at t_s maps the point into the path frame at t_s, answers there and
maps back (tangent rotated by ``rotation_rad``; a rotation keeps the curvature sign).
down = -altitude_m.  The frame's velocity does not enter the geometry.

* Line: closed form, unbounded (``length_m`` None); s = 0 at the line's point
  (point_x_m, point_y_m); ``at`` extrapolates along the line.
* Circle: closed form; s = 0 at the point of greatest path-frame x (centre + (R, 0)).
* Sinusoid x = A sin(omega y): parameterised by y (u = -direction * y increases along
  travel), arc length tabulated over one period (cubic-Hermite integral of the speed,
  4096 nodes) and extended periodically; unbounded (``length_m`` None, no box needed);
  s = 0 at the path-frame origin.  ``at`` extends the curve.
* Ellipse, Cassini, figure-8, expression (and any other ImplicitCurve2D): traced once by
  predictor-corrector continuation (step = box span / 1500, correction by Newton on the
  normal line, so every vertex is on phi = 0), seeded by marching squares (contourpy) to
  find every component in the box; the box is ``box`` if given, else the curve's
  ``extent_hint()`` grown by 5 %; a curve with neither raises PathError.  At a point where
  grad phi vanishes (the figure-8 crossing) the trace steps straight through, so a figure-8
  is ONE closed traversal: its travel direction agrees with tau on the component's first
  stretch (from s = 0) and is opposite to tau on the other lobe (tau itself reverses at the
  singular point; a continuous flight cannot follow it).  s = 0 at the point of greatest
  path-frame x of each closed component; open components (cut by the box) start where the
  trace enters the box.  Several components are laid end to end in s (ordered by their
  greatest x); ``ahead`` stays on (wraps within) the component of its start point.
  Queries: Hermite interpolation (positions and unit tangents at the vertices) minimised
  in s by safeguarded Newton, then the point is pulled onto phi = 0 along grad phi and the
  tangent and curvature are taken from the analytic gradient and Hessian there.

3-D primitives (``query_for_primitives``): Line3D and Helix3D in sequence, arc length
cumulative from the first primitive's start.  ``closed`` wraps s (the sequence is assumed
to end where it starts).  Exact point/tangent per primitive; nearest by safeguarded Newton
in s on each primitive (helices: sampled every pi/16 of turn first).

Parametric 3-D curves (``query_for_parametric``): arc-length table w <-> s (4096 nodes over
``w_range``, cubic-Hermite integral of |f'|), nearest by node search + safeguarded Newton in
w on the exact curve.  s = 0 at w_range[0]; open curves (period_w None) span w_range.

``at(s)``: closed paths wrap; open bounded paths CLAMP s to [0, length_m] (the end point,
its tangent); unbounded ones (line, sinusoid) extrapolate.  ``ahead(p, d)`` = at(p.s_m + d).

``nearest(..., s_hint_m=s)``: local search.  The answer is the local minimum of distance
reached by descending over the table nodes from the path point at the hint, confined to
the window [s - W, s + W], W = min(HINT_WINDOW_M, HINT_WINDOW_FRACTION * length) (circle:
the exact nearest clamped to the window; sinusoid: the window is +-W in its parameter u,
i.e. at least +-W in s since ds/du >= 1), then refined by safeguarded Newton.  A vehicle on
a figure-8 thus stays on its branch through the crossing, and near the centre of a circle
(or of curvature of an ellipse) the answer moves at most W per call.  Without a hint: the
global nearest (numpy over the table, several candidates refined).  The parametric and
sinusoid queries memoise the last (s, parameter) pair they returned, so that the usual
call (hint = the previous answer's s) skips the s -> parameter inversion; answers do not
depend on it beyond rounding.

Accuracy measured (tests/core/test_path_query.py, against brute force over 1e5 dense samples of
independent parameterisations): nearest distance within 1.3e-7 m (2-D traced curves),
5e-7 m (3-D), 1e-7 m (sinusoid), i.e. at the brute force's own resolution; s consistent
with the dense arc length to 3e-7 m (2-D) and 1e-6 m (3-D; 5e-5 m on an open Lissajous
curve whose parameterisation is stationary at its start); unit tangents to 1e-8; curvature
to the finite differences' own accuracy (rel 2e-4, Cassini 1.1e-3); lengths to 1e-9 rel.

Measured per-call cost: median of 2000 ``nearest(..., s_hint_m=previous s)`` calls,
``time.perf_counter_ns``, a point 3 m beside (and 2 m below) the path moving 1/3 m per
call (20 m/s at 60 Hz), best of three runs on the shared 2-core development machine (load
~1.4; single runs were up to 2x slower): line 3.6 us, circle 5.8 us, sinusoid 23 us,
ellipse 29 us, Cassini 31 us, figure-8 21 us, expression (superellipse + sine term) 20 us,
ellipse on a moving rotated frame 36 us, helix 11 us, closed Dubins-airplane path through
4 waypoints 8 us, ellipse3d 20 us, figure8_3d 21 us, trefoil3d 30 us, lissajous3d 30 us
(p99 of the best run 5-74 us).  Without a hint (global): line/circle 4-6 us, sinusoid
0.16 ms, 3-D 0.2-0.36 ms, 2-D traced curves 0.5-0.7 ms.  Building a traced 2-D query takes
0.05-0.2 s (once).  Since then the sinusoid's hinted search and its ``ahead`` are written
out for the curve and the arc-length table keeps one quartic per interval: a carrot step on
the sinusoid (nearest, ahead and the law) went from 192.6k to 121.5k interpreter
instructions (callgrind; nearest alone about 50k); the parametric curves' table lookups are
cheaper too.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Callable, Iterable, Sequence
from typing import TYPE_CHECKING, NamedTuple, cast

import numpy as np

from uavguide.errors import PathError
from uavguide.geometry.arrays import FloatArray
from uavguide.geometry.constants import TWO_PI

if TYPE_CHECKING:
    from uavguide.paths.implicit2d import Circle, ImplicitCurve2D, Line, Sinusoid
    from uavguide.paths.parametric3d import ParametricCurve3D
    from uavguide.paths.primitives3d import Helix3D, Line3D
    from uavguide.paths.spec import Path2D

HINT_WINDOW_M = 40.0          # half-width of the search window around s_hint_m (m) ...
HINT_WINDOW_FRACTION = 0.25   # ... at most this fraction of a bounded path's length
TRACE_STEPS = 1500            # continuation steps across the box span (2-D traced curves)
SEED_CELLS = 200              # marching-squares cells across the box span (seeds only)
ARC_NODES = 4096              # arc-length table nodes (parametric curves, sinusoid period)
NEWTON_STEPS = 14             # safeguarded Newton iterations of a 1-D minimisation
AHEAD_MEMO_M = 5.0            # sinusoid ``ahead``: Newton from the last answer if within this (m)
AHEAD_NEWTON_STEPS = 5        # ... and converged within this many steps ...
AHEAD_TOL_M = 1e-6            # ... the last taken from an arc-length error below this (m)


#: a point or a derivative of a curve, 2 (path frame x, y) or 3 (NED) components
Vec = Sequence[float]
Vec2 = tuple[float, float]
#: a curve at a parameter: (f, f', f'')
Eval = tuple[Vec, Vec, Vec]
#: what ``_minimise`` returns: (parameter, f, f', f'') at the minimum
Minimum = tuple[float, Vec, Vec, Vec]
#: a path-frame answer of the planar queries: (x_m, y_m, s_m, tangent x, tangent y, curvature_1_m)
PlanarXY = tuple[float, float, float, float, float, float]
#: a path-frame window (xmin_m, xmax_m, ymin_m, ymax_m)
Box = tuple[float, float, float, float]


class PathPoint(NamedTuple):
    north_m: float
    east_m: float
    down_m: float
    s_m: float
    tangent_ned: tuple[float, float, float]
    curvature_1_m: float
    distance_m: float


class PathQuery:
    """Base class; see the module docstring for conventions."""

    closed: bool = False
    length_m: float | None = None

    def nearest(self, north_m: float, east_m: float, down_m: float = 0.0, *, t_s: float = 0.0,
                s_hint_m: float | None = None) -> PathPoint:  # pragma: no cover - abstract
        raise NotImplementedError

    def at(self, s_m: float, *, t_s: float = 0.0) -> PathPoint:  # pragma: no cover - abstract
        raise NotImplementedError

    def ahead(self, p: PathPoint, distance_m: float, *, t_s: float = 0.0) -> PathPoint:
        return self.at(p.s_m + distance_m, t_s=t_s)

    def _window_m(self) -> float:
        if self.length_m is None:
            return HINT_WINDOW_M
        return min(HINT_WINDOW_M, HINT_WINDOW_FRACTION * self.length_m)

    def _wrap_or_clamp(self, s: float) -> float:
        L = self.length_m
        if L is None:
            return s
        if self.closed:
            s = s % L
            return 0.0 if s >= L else s
        return min(max(s, 0.0), L)


# ------------------------------------------------------------------------------------------
# small helpers (math only: they run in the 60 Hz path)
# ------------------------------------------------------------------------------------------
def _kappa(d1: Vec, d2: Vec) -> float:
    """d(course)/ds for a curve with derivatives d1, d2 (any parameter): (x'y'' - y'x'') /
    (x'^2 + y'^2) / |d1|, x North, y East."""
    h2 = d1[0] * d1[0] + d1[1] * d1[1]
    if h2 <= 1e-300:
        return 0.0
    sp = math.sqrt(h2 + (d1[2] * d1[2] if len(d1) > 2 else 0.0))
    return (d1[0] * d2[1] - d1[1] * d2[0]) / h2 / sp


def _minimise(ev: Callable[[float], Eval], p: Vec, lo: float, hi: float, u: float, tol: float) -> Minimum:
    """Minimise |f(u) - p|^2 over [lo, hi] from u by Newton on the derivative, safeguarded by
    bisection (the bracket shrinks by the sign of the derivative; assumes one minimum in it).
    ``ev(u) -> (f, f', f'')`` as tuples of equal length.  Returns (u, f, f', f'')."""
    u = lo if u < lo else hi if u > hi else u       # (written out: 60 Hz path)
    three = len(p) == 3
    tried_end = False
    for _ in range(NEWTON_STEPS):
        f, d1, d2 = ev(u)
        r0, r1 = f[0] - p[0], f[1] - p[1]
        g = r0 * d1[0] + r1 * d1[1]
        h = d1[0] * d1[0] + d1[1] * d1[1] + r0 * d2[0] + r1 * d2[1]
        if three:
            r2 = f[2] - p[2]
            g += r2 * d1[2]
            h += d1[2] * d1[2] + r2 * d2[2]
        stop, u, lo, hi, tried_end = _newton_step(u, g, h, lo, hi, tried_end, tol)
        if stop:
            return u, f, d1, d2
    f, d1, d2 = ev(u)
    return u, f, d1, d2


def _newton_step(u: float, g: float, h: float, lo: float, hi: float, tried_end: bool,
                 tol: float) -> tuple[bool, float, float, float, bool]:
    """One step of :func:`_minimise`'s safeguarded Newton iteration at ``u`` with the
    derivative ``g`` and second derivative ``h`` of the squared distance: (stop, u, lo, hi,
    tried_end).  ``stop``: the minimum is at ``u`` (a zero derivative, convergence to ``tol``,
    or the end of the bracket reached again), whose values the caller has; else ``u`` is the
    next iterate, inside the bracket [lo, hi] shrunk by the sign of ``g``."""
    if g > 0.0:
        hi = u
    elif g < 0.0:
        lo = u
    else:
        return True, u, lo, hi, tried_end
    un = u - g / h if h > 0.0 else 0.5 * (lo + hi)
    if not lo <= un <= hi:
        if h > 0.0 and not tried_end:   # a minimum at the end of the bracket: try the end
            tried_end = True
            un = hi if un > hi else lo
            if un == u:
                return True, u, lo, hi, tried_end
        else:
            un = 0.5 * (lo + hi)
    if abs(un - u) <= tol:      # converged: the values at u are those at un to O(tol)
        return True, u, lo, hi, tried_end
    return False, un, lo, hi, tried_end


def _parabola(x0: float, y0: float, x1: float, y1: float, x2: float, y2: float) -> float:
    """Abscissa of the vertex of the parabola through three points (x1 if degenerate),
    kept within [x0, x2]: the start of the Newton iteration after a node search."""
    a, b = (x1 - x0) * (y1 - y2), (x1 - x2) * (y1 - y0)
    den = a - b
    if den == 0.0:
        return x1
    x = x1 - 0.5 * ((x1 - x0) * a - (x1 - x2) * b) / den
    lo, hi = (x0, x2) if x0 <= x2 else (x2, x0)
    return lo if x < lo else hi if x > hi else x


def _descend(dist2: Callable[[int], float], j: int, jmin: int | None, jmax: int | None,
             maxk: int) -> tuple[int, float, float, float]:
    """Discrete descent of dist2 over the integer nodes from j, within [jmin, jmax] (None:
    no bound), at most maxk steps.  Returns (j, dist2(j-1), dist2(j), dist2(j+1)), inf for
    nodes beyond the bounds."""
    inf = math.inf
    d0 = dist2(j)
    dp = dist2(j + 1) if jmax is None or j < jmax else inf
    dm = dist2(j - 1) if jmin is None or j > jmin else inf
    if dp < d0:
        step = 1
    elif dm < d0:
        step = -1
    else:
        return j, dm, d0, dp
    for _ in range(maxk):
        j += step
        if step > 0:
            dm, d0 = d0, dp
            dp = dist2(j + 1) if jmax is None or j < jmax else inf
            if dp >= d0:
                break
        else:
            dp, d0 = d0, dm
            dm = dist2(j - 1) if jmin is None or j > jmin else inf
            if dm >= d0:
                break
    return j, dm, d0, dp


def _unit3(d1: Vec, d2: Vec) -> tuple[float, float, float]:
    """d1 / |d1|; where f' vanishes (a stationary point of the parameterisation), the
    direction of f'' (the limit of the tangent there)."""
    sp = math.sqrt(d1[0] ** 2 + d1[1] ** 2 + d1[2] ** 2)
    if sp > 0.0:
        return (d1[0] / sp, d1[1] / sp, d1[2] / sp)
    sp = math.sqrt(d2[0] ** 2 + d2[1] ** 2 + d2[2] ** 2) or 1.0
    return (d2[0] / sp, d2[1] / sp, d2[2] / sp)


def _d2(a: Vec, p: Vec) -> float:
    return sum((a[i] - p[i]) ** 2 for i in range(len(p)))


class _ArcTable:
    """s(u) on uniform nodes u0 + i h (i = 0..n) from the speed v = |f'(u)| and its derivative:
    s is the integral of the cubic Hermite interpolant of v (error O(h^5) per interval).

    On interval i, with t = (u - u0) / h - i in [0, 1]:
        s(t) = s_i + c1 t + c2 t^2 + c3 t^3 + c4 t^4,   ds/dt = h * (the interpolant of v)
    c1 = h v_i, c2 = h^2 v'_i / 2, c3 = h (v_i+1 - v_i) - h^2 (2 v'_i + v'_i+1) / 3,
    c4 = h (v_i - v_i+1) / 2 + h^2 (v'_i + v'_i+1) / 4  (the integrals of the Hermite basis);
    kept per interval so that a query is one polynomial, no helper call (60 Hz path)."""

    def __init__(self, u0: float, h: float, v_in: Iterable[float], dv_in: Iterable[float]) -> None:
        self.u0, self.h = float(u0), float(h)
        v = [float(a) for a in v_in]
        dv = [float(a) for a in dv_in]
        self.n = len(v) - 1
        s = [0.0]
        coef: list[tuple[float, float, float, float, float]] = []
        for i in range(self.n):
            v0, v1, d0, d1 = v[i], v[i + 1], h * dv[i], h * dv[i + 1]
            coef.append((s[-1], h * v0, h * d0 / 2, h * (v1 - v0) - h * (2 * d0 + d1) / 3,
                         h * (v0 - v1) / 2 + h * (d0 + d1) / 4))
            s.append(s[-1] + h * (0.5 * (v0 + v1) + (d0 - d1) / 12))
        self.s = s
        self.coef = coef
        self.total = s[-1]

    def s_of(self, u: float) -> float:
        x = (u - self.u0) / self.h
        i = math.floor(x)
        i = 0 if i < 0 else self.n - 1 if i > self.n - 1 else i
        t = x - i
        s0, c1, c2, c3, c4 = self.coef[i]
        return s0 + t * (c1 + t * (c2 + t * (c3 + t * c4)))

    def u_of(self, s: float) -> float:
        i = bisect_right(self.s, s) - 1
        i = 0 if i < 0 else self.n - 1 if i > self.n - 1 else i
        s0, c1, c2, c3, c4 = self.coef[i]
        ds = self.s[i + 1] - s0
        t = (s - s0) / ds if ds > 0 else 0.0
        for _ in range(4):
            sp = c1 + t * (2 * c2 + t * (3 * c3 + t * 4 * c4))
            if sp <= 0:
                break
            dt = (s0 + t * (c1 + t * (c2 + t * (c3 + t * c4))) - s) / sp
            t -= dt
            if abs(dt) < 1e-13:
                break
        return self.u0 + (i + t) * self.h


# ------------------------------------------------------------------------------------------
# 2-D implicit curves
# ------------------------------------------------------------------------------------------
class _Planar(PathQuery):
    """A horizontal path-frame curve riding a MovingFrame at a fixed altitude."""

    def __init__(self, path2d: Path2D) -> None:
        self.path = path2d
        self.curve = path2d.curve
        self.frame = path2d.frame
        self.direction = int(path2d.direction)
        self._down = -float(path2d.altitude_m)
        fr = self.frame
        self._c = math.cos(fr.rotation_rad)
        self._s = math.sin(fr.rotation_rad)
        # the frame's MovingFrame.to_path / to_world, written out with the trigonometry cached
        # (these run twice per guidance step)
        self._o = (fr.origin_north_m, fr.origin_east_m, fr.velocity_north_m_s, fr.velocity_east_m_s)

    # subclasses: _near_xy(x, y, hint) and _at_xy(s) -> (x, y, s, tx, ty, kappa)
    def _near_xy(self, x: float, y: float, hint: float | None) -> PlanarXY:  # pragma: no cover - abstract
        raise NotImplementedError

    def _at_xy(self, s: float) -> PlanarXY:  # pragma: no cover - abstract
        raise NotImplementedError

    def nearest(self, north_m: float, east_m: float, down_m: float = 0.0, *, t_s: float = 0.0,
                s_hint_m: float | None = None) -> PathPoint:
        on, oe, vn, ve = self._o
        c, sn = self._c, self._s
        dn, de = float(north_m) - (on + vn * t_s), float(east_m) - (oe + ve * t_s)
        x, y = c * dn + sn * de, -sn * dn + c * de
        qx, qy, s, tx, ty, k = self._near_xy(x, y, s_hint_m)
        return self._out(qx, qy, s, tx, ty, k, t_s, math.hypot(qx - x, qy - y))

    def at(self, s_m: float, *, t_s: float = 0.0) -> PathPoint:
        qx, qy, s, tx, ty, k = self._at_xy(float(s_m))
        return self._out(qx, qy, s, tx, ty, k, t_s, 0.0)

    def _out(self, qx: float, qy: float, s: float, tx: float, ty: float, k: float, t_s: float,
             dist: float) -> PathPoint:
        on, oe, vn, ve = self._o
        c, sn = self._c, self._s
        return PathPoint(on + vn * t_s + c * qx - sn * qy, oe + ve * t_s + sn * qx + c * qy, self._down, s,
                         (c * tx - sn * ty, sn * tx + c * ty, 0.0), k, dist)


class _LineQuery(_Planar):
    def __init__(self, path2d: Path2D) -> None:
        super().__init__(path2d)
        cv = cast("Line", self.curve)
        a = cv.angle_rad
        self._x0, self._y0 = cv.point_x_m, cv.point_y_m
        self._tx, self._ty = self.direction * math.cos(a), self.direction * math.sin(a)
        self.closed, self.length_m = False, None

    def _near_xy(self, x: float, y: float, hint: float | None) -> PlanarXY:
        return self._at_xy((x - self._x0) * self._tx + (y - self._y0) * self._ty)

    def _at_xy(self, s: float) -> PlanarXY:
        return self._x0 + s * self._tx, self._y0 + s * self._ty, s, self._tx, self._ty, 0.0


class _CircleQuery(_Planar):
    length_m: float

    def __init__(self, path2d: Path2D) -> None:
        super().__init__(path2d)
        cv = cast("Circle", self.curve)
        self._cx, self._cy, self._r = cv.center_x_m, cv.center_y_m, cv.radius_m
        self.closed, self.length_m = True, TWO_PI * self._r

    def _near_xy(self, x: float, y: float, hint: float | None) -> PlanarXY:
        dx, dy = x - self._cx, y - self._cy
        if dx == 0.0 and dy == 0.0:
            s = 0.0 if hint is None else float(hint)
        else:
            s = self._r * ((-self.direction * math.atan2(dy, dx)) % TWO_PI)
        if hint is not None:
            L = self.length_m
            diff = (s - hint + 0.5 * L) % L - 0.5 * L
            w = self._window_m()
            if abs(diff) > w:
                s = hint + math.copysign(w, diff)
        return self._at_xy(s)

    def _at_xy(self, s: float) -> PlanarXY:
        s = self._wrap_or_clamp(s)
        th = -self.direction * s / self._r
        c, sn = math.cos(th), math.sin(th)
        d = self.direction
        return self._cx + self._r * c, self._cy + self._r * sn, s, d * sn, -d * c, -d / self._r


class _SinusoidQuery(_Planar):
    """x = A sin(omega y) parameterised by u = -direction * y (increasing along travel)."""

    def __init__(self, path2d: Path2D) -> None:
        super().__init__(path2d)
        cv = cast("Sinusoid", self.curve)
        self._A, self._w = float(cv.amplitude_m), float(cv.omega_rad_m)
        self.closed, self.length_m = False, None
        flat = self._A == 0.0 or self._w == 0.0
        self._P = 1.0 if flat else TWO_PI / abs(self._w)
        h = self._P / ARC_NODES
        u = np.arange(ARC_NODES + 1, dtype=np.float64) * h      # (the same numbers as int nodes * h)
        _, d1, d2 = self._ev_np(u)
        v = np.hypot(d1[0], d1[1])
        dv = (d1[0] * d2[0] + d1[1] * d2[1]) / v
        self._tab = _ArcTable(0.0, h, v, dv)
        self._SP = self._tab.total
        self._hu = h * 16                  # descent step (u), 256 steps per period
        self._last = (math.nan, 0.0)
        self._last_ahead = (math.nan, 0.0)

    def _ev_np(self, u: FloatArray) -> tuple[tuple[FloatArray, FloatArray], tuple[FloatArray, FloatArray],
                                             tuple[FloatArray, FloatArray]]:
        d, A, w = self.direction, self._A, self._w
        y = -d * u
        sn, cs = np.sin(w * y), np.cos(w * y)
        return (A * sn, y), (-d * A * w * cs, -d + 0 * u), (-A * w * w * sn, 0 * u)

    def _ev(self, u: float) -> tuple[Vec2, Vec2, Vec2]:
        d, A, w = self.direction, self._A, self._w
        y = -d * u
        sn, cs = math.sin(w * y), math.cos(w * y)
        return (A * sn, y), (-d * A * w * cs, -d), (-A * w * w * sn, 0.0)

    def _s_of(self, u: float) -> float:
        n = math.floor(u / self._P)
        return n * self._SP + self._tab.s_of(u - n * self._P)

    def _u_of(self, s: float) -> float:
        n = math.floor(s / self._SP)
        return n * self._P + self._tab.u_of(s - n * self._SP)

    def _result(self, u: float, f: Vec, d1: Vec, d2: Vec) -> PlanarXY:
        sp = math.hypot(d1[0], d1[1])
        s = self._s_of(u)
        self._last = (s, u)       # memo: the next call's hint is usually this s
        return f[0], f[1], s, d1[0] / sp, d1[1] / sp, _kappa(d1, d2)

    def _near_xy(self, x: float, y: float, hint: float | None) -> PlanarXY:
        p = (x, y)
        h = self._hu
        tol = 1e-12 * (1.0 + abs(y))
        if hint is None:
            up = -self.direction * y
            d0 = abs(x - self._A * math.sin(self._w * y)) + h
            n = min(int(2 * d0 / h) + 3, 400001)
            us = np.linspace(up - d0, up + d0, n)
            (fx, fy), _, _ = self._ev_np(us)
            D = (fx - x) ** 2 + (fy - y) ** 2
            loc = np.flatnonzero(np.r_[True, D[1:-1] <= D[:-2], True] & np.r_[True, D[1:-1] <= D[2:], True])
            loc = loc[np.argsort(D[loc])[:4]]
            best: tuple[float, Minimum] | None = None
            for i in loc.tolist():
                lo, hi = us[max(i - 1, 0)], us[min(i + 1, n - 1)]
                res = _minimise(self._ev, p, float(lo), float(hi), float(us[i]), tol)
                dd = _d2(res[1], p)
                if best is None or dd < best[0]:
                    best = (dd, res)
            assert best is not None      # loc holds at least the two ends
            return self._result(*best[1])
        hint = float(hint)
        last = self._last
        u0 = last[1] if hint == last[0] else self._u_of(hint)
        w = self._window_m()          # in u: since ds/du >= 1 the s window is at least +-w
        # The local search of _descend + _parabola + _minimise, written out for this one curve
        # (it is the step's largest cost; tests/core/test_path_query.py checks it against brute force):
        # descent over the nodes u0 + k h (|k| <= w / h) to the local minimum of the squared
        # distance D, the vertex of the parabola through it and its neighbours, then Newton on
        # D'(u) = 0 safeguarded by bisection within one node either side (and the window).
        A, om, d = self._A, self._w, self.direction
        sin, cos = math.sin, math.cos
        maxk = int(w / h)
        yy = -d * u0
        r = A * sin(om * yy) - x
        d0 = r * r + (yy - y) ** 2
        yy = -d * (u0 + h)
        r = A * sin(om * yy) - x
        dp = r * r + (yy - y) ** 2 if maxk > 0 else math.inf
        yy = -d * (u0 - h)
        r = A * sin(om * yy) - x
        dm = r * r + (yy - y) ** 2 if maxk > 0 else math.inf
        j = 0
        if dp < d0:
            while j < maxk:
                j += 1
                dm, d0 = d0, dp
                if j < maxk:
                    yy = -d * (u0 + (j + 1) * h)
                    r = A * sin(om * yy) - x
                    dp = r * r + (yy - y) ** 2
                else:
                    dp = math.inf
                if dp >= d0:
                    break
        elif dm < d0:
            while j > -maxk:
                j -= 1
                dp, d0 = d0, dm
                if j > -maxk:
                    yy = -d * (u0 + (j - 1) * h)
                    r = A * sin(om * yy) - x
                    dm = r * r + (yy - y) ** 2
                else:
                    dm = math.inf
                if dm >= d0:
                    break
        uj = u0 + j * h
        u = _parabola(uj - h, dm, uj, d0, uj + h, dp) if dm < math.inf and dp < math.inf else uj
        lo, hi = uj - h, uj + h
        if lo < u0 - w:
            lo = u0 - w
        if hi > u0 + w:
            hi = u0 + w
        u = lo if u < lo else hi if u > hi else u
        dA, Aw2 = -d * A * om, A * om * om
        tried_end = False
        for _ in range(NEWTON_STEPS):
            yy = -d * u
            sn, cs = sin(om * yy), cos(om * yy)
            r0, r1 = A * sn - x, yy - y
            x1 = dA * cs                      # dx/du; dy/du = -d
            x2 = -Aw2 * sn                    # d2x/du2; d2y/du2 = 0
            g = r0 * x1 - r1 * d
            hh = x1 * x1 + 1.0 + r0 * x2
            stop, u, lo, hi, tried_end = _newton_step(u, g, hh, lo, hi, tried_end, tol)
            if stop:
                break
        else:
            yy = -d * u
            sn, cs = sin(om * yy), cos(om * yy)
            x1, x2 = dA * cs, -Aw2 * sn
        s_u = self._s_of(u)
        self._last = (s_u, u)
        sp = math.sqrt(x1 * x1 + 1.0)
        return A * sn, yy, s_u, x1 / sp, -d / sp, _kappa((x1, -d), (x2, 0.0))

    def _at_xy(self, s: float) -> PlanarXY:
        u = self._u_of(s)
        f, d1, d2 = self._ev(u)
        sp = math.hypot(d1[0], d1[1])
        return f[0], f[1], s, d1[0] / sp, d1[1] / sp, _kappa(d1, d2)

    def ahead(self, p: PathPoint, distance_m: float, *, t_s: float = 0.0) -> PathPoint:
        """``at(p.s_m + distance_m)``, the parameter found by Newton on s(u) from the last
        answer's (a carrot moves a fraction of a metre per step): s(u) is the tabulated arc
        length, ds/du = |f'(u)|; where the last answer is more than AHEAD_MEMO_M away, or
        Newton has not converged in AHEAD_NEWTON_STEPS, the table's own inversion."""
        s = float(p.s_m) + float(distance_m)
        s_last, u = self._last_ahead
        u_s: float | None = None
        if abs(s - s_last) <= AHEAD_MEMO_M:
            A, om, d = self._A, self._w, self.direction
            P, SP = self._P, self._SP
            tab = self._tab
            coef, h_tab, last_i = tab.coef, tab.h, tab.n - 1
            err = s_last - s                  # s(u_last) = s_last: the first step needs no table
            for _ in range(AHEAD_NEWTON_STEPS):
                u -= err / math.sqrt((A * om * math.cos(om * d * u)) ** 2 + 1.0)
                if abs(err) <= AHEAD_TOL_M:   # that step's error is ~ err^2 |s''| / (2 s'): done
                    u_s = u
                    break
                # s(u) = self._s_of(u), written out (the table starts at u = 0)
                n_p = math.floor(u / P)
                xt = (u - n_p * P) / h_tab
                i = int(xt)
                i = last_i if i > last_i else i
                t = xt - i
                s0, c1, c2, c3, c4 = coef[i]
                err = n_p * SP + s0 + t * (c1 + t * (c2 + t * (c3 + t * c4))) - s
        if u_s is None:
            u_s = self._u_of(s)
        self._last_ahead = (s, u_s)
        f, d1, d2 = self._ev(u_s)
        sp = math.hypot(d1[0], d1[1])
        return self._out(f[0], f[1], s, d1[0] / sp, d1[1] / sp, _kappa(d1, d2), t_s, 0.0)


class _Component:
    """One traced component: vertices on phi = 0 with unit tangents, arc lengths, curvature."""

    def __init__(self, X: list[float], Y: list[float], TX: list[float], TY: list[float], K: list[float],
                 S: list[float], closed: bool, offset: float) -> None:
        self.X, self.Y, self.TX, self.TY, self.K, self.S = X, Y, TX, TY, K, S
        self.closed = closed
        self.offset = offset
        self.length = S[-1]
        self.n = len(S) - 1              # segments
        # cubic Hermite per segment in t = (s - S_i) / h_i: P(t) = a + b t + c t^2 + d t^3
        self.coef: list[tuple[float, ...]] = []
        for i in range(self.n):
            h = S[i + 1] - S[i]
            row: list[float] = []
            for P0, P1, T0, T1 in ((X[i], X[i + 1], TX[i], TX[i + 1]), (Y[i], Y[i + 1], TY[i], TY[i + 1])):
                row += [P0, h * T0, -3 * P0 - 2 * h * T0 + 3 * P1 - h * T1, 2 * P0 + h * T0 - 2 * P1 + h * T1]
            self.coef.append(tuple(row))


def _grad_tangent(curve: ImplicitCurve2D, x: float, y: float,
                  direction: int) -> tuple[float, float, float, float] | None:
    _, gx, gy, hxx, hxy, hyy = curve.eval(x, y)
    g2 = gx * gx + gy * gy
    g = math.sqrt(g2)
    if g <= 0.0:
        return None
    tx, ty = direction * gy / g, -direction * gx / g
    k = -direction * (gy * gy * hxx - 2 * gx * gy * hxy + gx * gx * hyy) / (g2 * g)
    return tx, ty, k, g


class _TracedQuery(_Planar):
    """Ellipse, Cassini, figure-8, expression: continuation trace + Hermite + Newton snap."""

    length_m: float

    def __init__(self, path2d: Path2D, box: Box) -> None:
        super().__init__(path2d)
        self._box = box
        self._comps = _trace(self.curve, self.direction, box)
        self.closed = all(c.closed for c in self._comps)
        self.length_m = self._comps[-1].offset + self._comps[-1].length
        self._offsets = [c.offset for c in self._comps]
        span = max(box[1] - box[0], box[3] - box[2])
        self._span = span
        self._ds = span / TRACE_STEPS
        self._sing2 = (1e-6 * float(np.median([_gt[3] for _gt in self._sample_grads()]))) ** 2
        self._snap2 = (1e-9 * span) ** 2
        # numpy segment arrays for the global search
        A: list[FloatArray] = []
        B: list[FloatArray] = []
        Sa: list[FloatArray] = []
        Ci: list[FloatArray] = []
        for ci, c in enumerate(self._comps):
            P = np.column_stack([c.X, c.Y])
            A.append(P[:-1])
            B.append(P[1:])
            Sa.append(np.asarray(c.S[:-1]))
            Ci.append(np.full(c.n, ci))
        self._A, self._B = np.concatenate(A), np.concatenate(B)
        self._Sa, self._Ci = np.concatenate(Sa), np.concatenate(Ci)
        self._AB = self._B - self._A
        self._AB2 = np.maximum(np.sum(self._AB ** 2, axis=1), 1e-300)

    def _sample_grads(self) -> list[tuple[float, float, float, float]]:
        c = self._comps[0]
        idx = range(0, len(c.X), max(1, len(c.X) // 50))
        out = [_grad_tangent(self.curve, c.X[i], c.Y[i], 1) for i in idx]
        return [g for g in out if g is not None] or [(0, 0, 0, 1.0)]

    def _comp_of(self, s: float) -> _Component:
        return self._comps[max(bisect_right(self._offsets, s) - 1, 0)]

    def _herm(self, c: _Component, s: float) -> tuple[Vec2, Vec2, Vec2]:
        """Hermite position, first and second derivative in s at component-local s."""
        if c.closed:
            s = s % c.length
        elif s < 0.0:
            s = 0.0
        elif s > c.length:
            s = c.length
        S = c.S
        i = bisect_right(S, s) - 1
        if i >= c.n:
            i = c.n - 1
        elif i < 0:
            i = 0
        h = S[i + 1] - S[i]
        t = (s - S[i]) / h
        ax, bx, cx, dx, ay, by, cy, dy = c.coef[i]
        return ((ax + t * (bx + t * (cx + t * dx)), ay + t * (by + t * (cy + t * dy))),
                ((bx + t * (2 * cx + 3 * t * dx)) / h, (by + t * (2 * cy + 3 * t * dy)) / h),
                ((2 * cx + 6 * t * dx) / (h * h), (2 * cy + 6 * t * dy) / (h * h)))

    def _finish(self, c: _Component, s: float, f: Vec, d1: Vec, d2: Vec) -> PlanarXY:
        """Pull the Hermite point onto phi = 0 along grad phi; tangent and curvature from the
        analytic derivatives there (oriented like the trace), or from the Hermite near a
        singular point."""
        curve = self.curve
        x, y = f
        d = self.direction
        for _ in range(4):
            phi, gx, gy, hxx, hxy, hyy = curve.eval(x, y)
            g2 = gx * gx + gy * gy
            if g2 <= self._sing2:
                break
            dx, dy = phi * gx / g2, phi * gy / g2
            x, y = x - dx, y - dy
            if dx * dx + dy * dy < self._snap2:   # the derivatives at the previous point serve
                break
        sp = math.hypot(d1[0], d1[1])
        hx, hy = d1[0] / sp, d1[1] / sp
        if g2 <= self._sing2 * 1e8:
            tx, ty, k = hx, hy, _kappa(d1, d2)
        else:
            g = math.sqrt(g2)
            tx, ty = d * gy / g, -d * gx / g
            k = -d * (gy * gy * hxx - 2 * gx * gy * hxy + gx * gx * hyy) / (g2 * g)
            if tx * hx + ty * hy < 0:
                tx, ty, k = -tx, -ty, -k
        if c.closed:
            s = s % c.length
        else:
            s = min(max(s, 0.0), c.length)
        return x, y, c.offset + s, tx, ty, k

    def _near_xy(self, x: float, y: float, hint: float | None) -> PlanarXY:
        p = (x, y)
        tol = 1e-12 * self._span
        if hint is None:
            P = np.array([x, y])
            t = np.clip(np.sum((P - self._A) * self._AB, axis=1) / self._AB2, 0.0, 1.0)
            Q = self._A + t[:, None] * self._AB
            D = np.sum((Q - P) ** 2, axis=1)
            order = np.argsort(D)[:12]
            best: tuple[float, _Component, Minimum] | None = None
            tried: list[tuple[_Component, int]] = []
            for i in order:
                c = self._comps[int(self._Ci[i])]
                j = int(i) - int(np.searchsorted(self._Ci, self._Ci[i]))
                if any(ci is c and abs(j - jj) < 3 for ci, jj in tried):
                    continue
                tried.append((c, j))
                if len(tried) > 4:
                    break
                lo, hi = c.S[max(j - 1, 0)], c.S[min(j + 2, c.n)]
                if c.closed:
                    lo, hi = c.S[j] - 1.5 * self._ds, c.S[j + 1] + 1.5 * self._ds
                s0 = c.S[j] + float(t[i]) * (c.S[j + 1] - c.S[j])
                r = _minimise(lambda s: self._herm(c, s), p, lo, hi, s0, tol)   # (called at once: c is this c)
                dd = _d2(r[1], p)
                if best is None or dd < best[0]:
                    best = (dd, c, r)
            assert best is not None      # the nearest segment is always tried
            _, c, r = best
            return self._finish(c, *r)
        c = self._comp_of(float(hint)) if len(self._comps) > 1 else self._comps[0]
        s0 = float(hint) - c.offset
        S, X, Y, n, L = c.S, c.X, c.Y, c.n, c.length
        if c.closed:
            s0 = s0 % L
        else:
            s0 = min(max(s0, 0.0), L)
        i = bisect_right(S, s0) - 1
        if i >= n:
            i = n - 1
        if s0 - S[i] > S[i + 1] - s0:
            i += 1
        # descent over the vertices from the hint (unwrapped index j), at most the window
        w = self._window_m()
        maxk = int(w / self._ds) + 1
        cl = c.closed

        def dist2(k: int) -> float:
            if cl:
                k %= n
            return (X[k] - x) ** 2 + (Y[k] - y) ** 2

        def s_at(k: int) -> float:
            if cl:
                q, r = divmod(k, n)
                return q * L + S[r]
            return S[k]

        j = i
        d0 = dist2(j)
        dp = dist2(j + 1) if (cl or j < n) else math.inf
        dm = dist2(j - 1) if (cl or j > 0) else math.inf
        step = 1 if dp < d0 else (-1 if dm < d0 else 0)
        for _ in range(maxk if step else 0):
            jn = j + step
            dn = dp if step > 0 else dm
            if step > 0:
                dm, d0 = d0, dn
                dp = dist2(jn + 1) if (cl or jn < n) else math.inf
            else:
                dp, d0 = d0, dn
                dm = dist2(jn - 1) if (cl or jn > 0) else math.inf
            j = jn
            nxt = dp if step > 0 else dm
            if nxt >= d0:
                break
        sj = s_at(j)
        slo = s_at(j - 1) if (cl or j > 0) else sj
        shi = s_at(j + 1) if (cl or j < n) else sj
        lo, hi = max(slo, s0 - w), min(shi, s0 + w)     # s_at(i) = S[i] ~ s0: same unwrapping
        if lo > hi:
            lo = hi = sj
        s_init = _parabola(slo, dm, sj, d0, shi, dp) if slo < sj < shi else sj
        r = _minimise(lambda s: self._herm(c, s), p, lo, hi, s_init, tol)
        return self._finish(c, *r)
    def _at_xy(self, s: float) -> PlanarXY:
        c = self._comps[0] if len(self._comps) == 1 else self._comp_of(self._wrap_or_clamp(s))
        if len(self._comps) == 1:
            sl = s
        else:
            sl = self._wrap_or_clamp(s) - c.offset
        f, d1, d2 = self._herm(c, sl)
        return self._finish(c, sl, f, d1, d2)

    def ahead(self, p: PathPoint, distance_m: float, *, t_s: float = 0.0) -> PathPoint:
        c = self._comp_of(p.s_m)
        qx, qy, s, tx, ty, k = self._at_local(c, p.s_m - c.offset + distance_m)
        return self._out(qx, qy, s, tx, ty, k, t_s, 0.0)

    def _at_local(self, c: _Component, sl: float) -> PlanarXY:
        f, d1, d2 = self._herm(c, sl)
        return self._finish(c, sl, f, d1, d2)


def _project_np(curve: ImplicitCurve2D, x: FloatArray, y: FloatArray,
                steps: int = 8) -> tuple[FloatArray, FloatArray]:
    x, y = np.array(x, float), np.array(y, float)
    for _ in range(steps):
        phi, gx, gy = (np.broadcast_to(np.asarray(v, float), x.shape) for v in curve.eval(x, y)[:3])
        g2 = gx * gx + gy * gy
        ok = g2 > 1e-300
        st = np.where(ok, phi / np.where(ok, g2, 1.0), 0.0)
        x, y = x - st * gx, y - st * gy
    return x, y


def _march(curve: ImplicitCurve2D, q0: Vec2, t0: Vec2, ds: float, box: Box,
           close_to: Vec2 | None) -> tuple[list[Vec2], bool]:
    """Continuation from q0 along t0: points on phi = 0 about ds apart.  Returns (points,
    closed).  Stops on closing back on ``close_to``, on leaving the box, or when stuck."""
    xmin, xmax, ymin, ymax = box
    m = 2 * ds
    span = max(xmax - xmin, ymax - ymin)
    tol = 1e-13 * span
    pts = [q0]
    qx, qy = q0
    tx, ty = t0
    max_steps = int(40 * TRACE_STEPS)
    for k in range(max_steps):
        acc: tuple[float, float, float, float] | None = None
        for mult in (1.0, 2.0, 3.0, 4.5, 6.0):
            st = ds * mult
            px, py = qx + st * tx, qy + st * ty
            nx, ny = -ty, tx
            lam = 0.0
            ok = False
            for _ in range(16):
                phi, gx, gy = curve.eval(px + lam * nx, py + lam * ny)[:3]
                gn = gx * nx + gy * ny
                g = math.hypot(gx, gy)
                if phi == 0.0 or (g > 0 and abs(phi) / g < tol):
                    ok = True
                    break
                if gn == 0.0 or not math.isfinite(gn):
                    break
                dl = -phi / gn
                dl = max(min(dl, st), -st)
                lam += dl
                if abs(dl) < tol:
                    ok = True
                    break
            if not ok or abs(lam) > st:
                continue
            nxp, nyp = px + lam * nx, py + lam * ny
            gt = _grad_tangent(curve, nxp, nyp, 1)
            cx, cy = nxp - qx, nyp - qy
            cl = math.hypot(cx, cy)
            if gt is None:
                ntx, nty = cx / cl, cy / cl
            else:
                ntx, nty = gt[0], gt[1]
                if ntx * tx + nty * ty < 0:
                    ntx, nty = -ntx, -nty
            acc = (nxp, nyp, ntx, nty)
            if ntx * tx + nty * ty >= math.cos(0.35) and (cx * tx + cy * ty) > 0.5 * cl:
                break
        if acc is None:
            return pts, False
        nxp, nyp, ntx, nty = acc
        if close_to is not None and k >= 3:
            ax, ay = close_to[0] - qx, close_to[1] - qy
            sx, sy = nxp - qx, nyp - qy
            L2 = sx * sx + sy * sy
            u = (ax * sx + ay * sy) / L2 if L2 > 0 else -1.0
            if 0.0 <= u <= 1.0 and (ax - u * sx) ** 2 + (ay - u * sy) ** 2 <= (0.25 * ds) ** 2 \
                    and tx * t0[0] + ty * t0[1] > 0.5:
                return pts, True
        pts.append((nxp, nyp))
        qx, qy, tx, ty = nxp, nyp, ntx, nty
        if not (xmin - m <= qx <= xmax + m and ymin - m <= qy <= ymax + m):
            return pts, False
    return pts, False


def _trace(curve: ImplicitCurve2D, direction: int, box: Box) -> list[_Component]:
    import contourpy

    xmin, xmax, ymin, ymax = box
    span = max(xmax - xmin, ymax - ymin)
    if not span > 0:
        raise PathError(f"box {box} is empty: give (xmin_m, xmax_m, ymin_m, ymax_m) with xmin < xmax")
    h = span / SEED_CELLS
    xs = np.arange(xmin, xmax + 0.5 * h, h)
    ys = np.arange(ymin, ymax + 0.5 * h, h)
    Xg, Yg = np.meshgrid(xs, ys, indexing="xy")
    Z = np.broadcast_to(np.asarray(curve.eval(Xg, Yg)[0], float), Xg.shape)
    gen = contourpy.contour_generator(xs, ys, np.array(Z), line_type=contourpy.LineType.Separate)
    lines = [np.asarray(ln, float) for ln in gen.lines(0.0) if len(ln) >= 2]
    if not lines:
        raise PathError(f"the {curve.kind or 'implicit'} curve phi = 0 has no point in the box {box} "
                        "(path frame, metres): give a box that holds the part to fly")
    lines = [np.column_stack(_project_np(curve, ln[:, 0], ln[:, 1])) for ln in lines]
    lines.sort(key=lambda ln: -float(np.max(ln[:, 0])))
    ds = span / TRACE_STEPS
    comps: list[_Component] = []
    traced = np.zeros((0, 2))
    offset = 0.0
    for ln in lines:
        if len(traced):
            sub = ln[:: max(1, len(ln) // 20)]
            dmin = np.sqrt(np.min(np.sum((sub[:, None, :] - traced[None, :, :]) ** 2, axis=2), axis=1))
            if np.median(dmin) < 3 * h:
                continue
        i = int(np.argmax(ln[:, 0]))
        sx, sy = float(ln[i, 0]), float(ln[i, 1])
        # refine the greatest-x point: phi = 0, phi_y = 0 (2x2 Newton), kept if it stays close
        rx, ry = sx, sy
        for _ in range(12):
            phi, gx, gy, _, hxy, hyy = curve.eval(rx, ry)
            det = gx * hyy - gy * hxy
            if det == 0.0:
                break
            dx = (phi * hyy - gy * gy) / det
            dy = (gx * gy - phi * hxy) / det
            rx, ry = rx - dx, ry - dy
            if abs(dx) + abs(dy) < 1e-14 * span:
                break
        if math.isfinite(rx) and math.hypot(rx - sx, ry - sy) < 2 * h:
            sx, sy = rx, ry
        gt = _grad_tangent(curve, sx, sy, direction)
        if gt is None:
            continue
        t0 = (gt[0], gt[1])
        fwd, closed = _march(curve, (sx, sy), t0, ds, box, (sx, sy))
        if closed:
            pts = fwd + [fwd[0]]
        else:
            bwd, _ = _march(curve, (sx, sy), (-t0[0], -t0[1]), ds, box, None)
            pts = bwd[::-1][:-1] + fwd
        if len(pts) < 3:
            continue
        comps.append(_table(curve, direction, pts, closed, offset))
        offset += comps[-1].length
        traced = np.vstack([traced, np.asarray(pts)])
    if not comps:
        raise PathError(f"could not trace the {curve.kind or 'implicit'} curve in the box {box}")
    return comps


def _table(curve: ImplicitCurve2D, direction: int, pts: list[Vec2], closed: bool, offset: float) -> _Component:
    P = np.asarray(pts, float)
    n = len(P)
    X, Y = P[:, 0], P[:, 1]
    # chord directions: central differences (wrapped when closed)
    if closed:
        nxt, prv = np.arange(n) + 1, np.arange(n) - 1
        nxt[n - 1], prv[0] = 1, n - 2
    else:
        nxt = np.minimum(np.arange(n) + 1, n - 1)
        prv = np.maximum(np.arange(n) - 1, 0)
    cd = P[nxt] - P[prv]
    cd /= np.maximum(np.linalg.norm(cd, axis=1), 1e-300)[:, None]
    _, gx, gy, hxx, hxy, hyy = (np.broadcast_to(np.asarray(v, float), X.shape) for v in curve.eval(X, Y))
    g2 = gx * gx + gy * gy
    g = np.sqrt(g2)
    sing = g <= 1e-6 * np.median(g)
    gs = np.where(sing, 1.0, g)
    tx, ty = direction * gy / gs, -direction * gx / gs
    k = -direction * (gy * gy * hxx - 2 * gx * gy * hxy + gx * gx * hyy) / (gs ** 3)
    o = np.sign(tx * cd[:, 0] + ty * cd[:, 1])
    o[o == 0] = 1
    tx, ty, k = tx * o, ty * o, k * o
    tx = np.where(sing, cd[:, 0], tx)
    ty = np.where(sing, cd[:, 1], ty)
    if sing.any():
        idx = np.arange(n)
        k = np.interp(idx, idx[~sing], k[~sing]) if (~sing).any() else np.zeros(n)
    c = np.linalg.norm(np.diff(P, axis=0), axis=1)
    km = 0.5 * (k[:-1] + k[1:])
    S = np.r_[0.0, np.cumsum(c * (1.0 + (c * km) ** 2 / 24.0))]
    return _Component(X.tolist(), Y.tolist(), tx.tolist(), ty.tolist(), k.tolist(), S.tolist(),
                      closed, offset)


def query_for_path2d(path2d: Path2D, box: Iterable[float] | None = None) -> PathQuery:
    """A query for a ``uavguide.paths.spec.Path2D``.  ``box`` = (xmin_m, xmax_m, ymin_m, ymax_m)
    in the path frame: the part of the curve to trace (required for an unbounded curve other
    than a line or a sinusoid; for a bounded one it overrides the extent hint)."""
    from uavguide.paths.implicit2d import Circle, Line, Sinusoid

    curve = path2d.curve
    if path2d.direction not in (1, -1):
        raise PathError(f"direction must be 1 or -1, got {path2d.direction}")
    if isinstance(curve, Line):
        return _LineQuery(path2d)
    if isinstance(curve, Circle):
        return _CircleQuery(path2d)
    if isinstance(curve, Sinusoid):
        return _SinusoidQuery(path2d)
    if box is None:
        hint = curve.extent_hint()
        if hint is None:
            raise PathError(f"the {curve.kind or type(curve).__name__} curve is unbounded (no extent hint): "
                            "pass box=(xmin_m, xmax_m, ymin_m, ymax_m), the path-frame window to "
                            "trace, to query_for_path2d")
        xmin, xmax, ymin, ymax = (float(v) for v in hint)
        mx, my = 0.05 * (xmax - xmin) + 1e-9, 0.05 * (ymax - ymin) + 1e-9
        m = max(mx, my)
        bx = (xmin - m, xmax + m, ymin - m, ymax + m)
    else:
        try:
            box = tuple(float(v) for v in box)
            xmin, xmax, ymin, ymax = box
        except (TypeError, ValueError):
            raise PathError(f"box must be (xmin_m, xmax_m, ymin_m, ymax_m), got {box!r}") from None
        if not (xmin < xmax and ymin < ymax and all(math.isfinite(v) for v in box)):
            raise PathError(f"box must be finite with xmin < xmax and ymin < ymax, got {box!r}")
        bx = (xmin, xmax, ymin, ymax)
    return _TracedQuery(path2d, bx)


# ------------------------------------------------------------------------------------------
# 3-D primitives (Line3D, Helix3D) in sequence
# ------------------------------------------------------------------------------------------
class _Piece:
    def __init__(self, prim: Line3D | Helix3D, s0: float) -> None:
        self.s0 = s0
        self.L = float(prim.length_m)
        if hasattr(prim, "radius_m"):
            hx = cast("Helix3D", prim)
            self.kind = "helix"
            self.cn, self.ce = hx.center_ne_m
            self.R, self.dir = hx.radius_m, hx.direction
            self.a0, self.d0 = hx.start_angle_rad, hx.start_down_m
            cg = math.cos(hx.flight_path_rad)
            self.kth = cg / self.R                      # d theta / ds
            self.pitch = self.R * math.tan(hx.flight_path_rad)
            self.turn = hx.turn_rad
        else:
            self.kind = "line"
            self.c0 = tuple(float(v) for v in prim.point_at(0.0))
            self.t = tuple(float(v) for v in prim.direction_ned)

    def ev(self, s: float) -> Eval:
        if self.kind == "line":
            c, t = self.c0, self.t
            return (c[0] + s * t[0], c[1] + s * t[1], c[2] + s * t[2]), t, (0.0, 0.0, 0.0)
        th = s * self.kth
        a = self.a0 + self.dir * th
        ca, sa = math.cos(a), math.sin(a)
        R, k, d = self.R, self.kth, self.dir
        return ((self.cn + R * ca, self.ce + R * sa, self.d0 - self.pitch * th),
                (-d * R * sa * k, d * R * ca * k, -self.pitch * k),
                (-R * ca * k * k, -R * sa * k * k, 0.0))

    def nearest(self, p: Vec, lo: float, hi: float, s_init: float | None) -> Minimum:
        """Nearest point for s in [lo, hi] (local s); s_init None: global on the interval."""
        if self.kind == "line":
            c, t = self.c0, self.t
            s = (p[0] - c[0]) * t[0] + (p[1] - c[1]) * t[1] + (p[2] - c[2]) * t[2]
            s = min(max(s, lo), hi)
            f, d1, d2 = self.ev(s)
            return s, f, d1, d2
        tol = 1e-12 * (1.0 + self.L)
        if s_init is not None:
            return _minimise(self.ev, p, lo, hi, s_init, tol)
        step = (math.pi / 16) / self.kth
        n = max(2, math.ceil((hi - lo) / step) + 1)
        ss = [lo + (hi - lo) * i / (n - 1) for i in range(n)]
        D = [_d2(self.ev(s)[0], p) for s in ss]
        cand = [i for i in range(n) if (i == 0 or D[i] <= D[i - 1]) and (i == n - 1 or D[i] <= D[i + 1])]
        cand.sort(key=lambda i: D[i])
        best: tuple[float, Minimum] | None = None
        for i in cand[:4]:
            r = _minimise(self.ev, p, ss[max(i - 1, 0)], ss[min(i + 1, n - 1)], ss[i], tol)
            dd = _d2(r[1], p)
            if best is None or dd < best[0]:
                best = (dd, r)
        assert best is not None      # the nearest sample is always a candidate
        return best[1]


class _PrimitivesQuery(PathQuery):
    length_m: float

    def __init__(self, primitives: Iterable[Line3D | Helix3D], closed: bool) -> None:
        prims = list(primitives)
        if not prims:
            raise PathError("query_for_primitives needs at least one primitive")
        self._pieces: list[_Piece] = []
        s0 = 0.0
        for i, pr in enumerate(prims):
            if not (hasattr(pr, "length_m") and hasattr(pr, "point_at")):
                raise PathError(f"primitive {i} is not a Line3D or Helix3D: {pr!r}")
            self._pieces.append(_Piece(pr, s0))
            s0 += float(pr.length_m)
        if not s0 > 0:
            raise PathError("the primitives have zero total length")
        self._starts = [pc.s0 for pc in self._pieces]
        self.length_m = s0
        self.closed = bool(closed)

    def _pt(self, pc: _Piece, s_local: float, r: Minimum, dist: float) -> PathPoint:
        s, f, d1, d2 = r
        sp = math.sqrt(d1[0] ** 2 + d1[1] ** 2 + d1[2] ** 2)
        return PathPoint(f[0], f[1], f[2], self._wrap_or_clamp(pc.s0 + s),
                         (d1[0] / sp, d1[1] / sp, d1[2] / sp), _kappa(d1, d2), dist)

    def nearest(self, north_m: float, east_m: float, down_m: float = 0.0, *, t_s: float = 0.0,
                s_hint_m: float | None = None) -> PathPoint:
        p = (float(north_m), float(east_m), float(down_m))
        best: tuple[float, _Piece, Minimum] | None = None
        if s_hint_m is None:
            for pc in self._pieces:
                r = pc.nearest(p, 0.0, pc.L, None)
                dd = _d2(r[1], p)
                if best is None or dd < best[0]:
                    best = (dd, pc, r)
        else:
            h = self._wrap_or_clamp(float(s_hint_m))
            w = self._window_m()
            L = self.length_m
            shifts = (-L, 0.0, L) if self.closed else (0.0,)
            pieces = self._pieces
            for sh in shifts:
                k0 = max(bisect_right(self._starts, h - w - sh) - 1, 0)
                k1 = bisect_right(self._starts, h + w - sh)
                for pc in pieces[k0:k1]:
                    lo = max(h - w - pc.s0 - sh, 0.0)
                    hi = min(h + w - pc.s0 - sh, pc.L)
                    if lo > hi:
                        continue
                    r = pc.nearest(p, lo, hi, min(max(h - pc.s0 - sh, lo), hi))
                    dd = _d2(r[1], p)
                    if best is None or dd < best[0]:
                        best = (dd, pc, r)
        assert best is not None      # the window always meets a piece
        dd, pc, r = best
        return self._pt(pc, r[0], r, math.sqrt(dd))

    def at(self, s_m: float, *, t_s: float = 0.0) -> PathPoint:
        s = self._wrap_or_clamp(float(s_m))
        i = min(max(bisect_right(self._starts, s) - 1, 0), len(self._pieces) - 1)
        pc = self._pieces[i]
        sl = min(max(s - pc.s0, 0.0), pc.L)
        f, d1, d2 = pc.ev(sl)
        return self._pt(pc, sl, (sl, f, d1, d2), 0.0)


def query_for_primitives(primitives: Iterable[Line3D | Helix3D], closed: bool) -> PathQuery:
    """A query for a sequence of Line3D/Helix3D (a mission's ``primitives`` path or
    ``dubins_airplane.plan_waypoints`` output); ``closed``: s wraps at the total length."""
    return _PrimitivesQuery(primitives, closed)


# ------------------------------------------------------------------------------------------
# parametric 3-D curves
# ------------------------------------------------------------------------------------------
class _ParametricQuery(PathQuery):
    length_m: float
    _px: list[float]
    _py: list[float]
    _pz: list[float]

    def __init__(self, curve: ParametricCurve3D) -> None:
        self.curve = curve
        lo, hi = curve.w_range
        self.closed = curve.period_w is not None
        self._w0, self._w1 = float(lo), float(hi)
        h = (hi - lo) / ARC_NODES
        self._h = h
        ws = lo + h * np.arange(ARC_NODES + 1)
        f, d1, d2 = (np.asarray(a, float) for a in curve._eval_arrays(ws))
        v = np.sqrt(np.sum(d1 ** 2, axis=0))
        if not np.all(np.isfinite(v)):
            raise PathError(f"parametric curve {curve.kind}: f'(w) is not finite on w_range")
        dv = np.sum(d1 * d2, axis=0) / np.where(v > 0, v, 1.0)
        self._tab = _ArcTable(lo, h, v, dv)
        self.length_m = self._tab.total
        self._P = f.T.copy()
        self._px, self._py, self._pz = (f[i].tolist() for i in range(3))
        self._ev = curve.eval
        self._last = (math.nan, 0.0)

    def _result(self, w: float, f: Vec, d1: Vec, d2: Vec, dist: float) -> PathPoint:
        w_rel = w - self._w0
        if self.closed:
            w_rel %= (self._w1 - self._w0)
        s = self._wrap_or_clamp(self._tab.s_of(self._w0 + w_rel))
        self._last = (s, self._w0 + w_rel)     # memo: the next call's hint is usually this s
        t = _unit3(d1, d2)
        return PathPoint(f[0], f[1], f[2], s, t, _kappa(d1, d2), dist)

    def _bracket(self, i: int) -> tuple[float, float]:
        n = ARC_NODES
        h = self._h
        if self.closed:
            return self._w0 + (i - 1) * h, self._w0 + (i + 1) * h
        return self._w0 + max(i - 1, 0) * h, self._w0 + min(i + 1, n) * h

    def nearest(self, north_m: float, east_m: float, down_m: float = 0.0, *, t_s: float = 0.0,
                s_hint_m: float | None = None) -> PathPoint:
        p = (float(north_m), float(east_m), float(down_m))
        tol = 1e-13 * (1.0 + abs(self._w1 - self._w0))
        n = ARC_NODES
        if s_hint_m is None:
            D = np.sum((self._P - np.asarray(p)) ** 2, axis=1)
            if self.closed:
                Dc = D[:-1]
                loc = np.flatnonzero((Dc <= np.roll(Dc, 1)) & (Dc <= np.roll(Dc, -1)))
            else:
                loc = np.flatnonzero(np.r_[True, D[1:-1] <= D[:-2], True] & np.r_[True, D[1:-1] <= D[2:], True])
            loc = loc[np.argsort(D[loc])[:4]]
            best: tuple[float, Minimum] | None = None
            for li in loc:
                lo, hi = self._bracket(int(li))
                r = _minimise(self._ev, p, lo, hi, self._w0 + int(li) * self._h, tol)
                dd = _d2(r[1], p)
                if best is None or dd < best[0]:
                    best = (dd, r)
            assert best is not None      # loc holds at least the nearest node
            dd, r = best
            return self._result(*r, math.sqrt(dd))
        s_h = self._wrap_or_clamp(float(s_hint_m))
        last = self._last
        w_h = last[1] if s_h == last[0] else self._tab.u_of(s_h)
        h = self._h
        i = round((w_h - self._w0) / h)
        px, py, pz = self._px, self._py, self._pz
        x, y, z = p
        maxk = int(self._window_m() / (self.length_m / n)) + 1
        closed = self.closed

        def dist2(k: int) -> float:
            if closed:
                k %= n
            return (px[k] - x) ** 2 + (py[k] - y) ** 2 + (pz[k] - z) ** 2

        if closed:
            j, dm, d0, dp = _descend(dist2, i, None, None, maxk)
        else:
            j, dm, d0, dp = _descend(dist2, i, 0, n, maxk)
        lo, hi = self._bracket(j)
        wj = self._w0 + j * h
        w_init = _parabola(wj - h, dm, wj, d0, wj + h, dp) if dm < math.inf and dp < math.inf else wj
        r = _minimise(self._ev, p, lo, hi, w_init, tol)
        return self._result(*r, math.sqrt(_d2(r[1], p)))

    def at(self, s_m: float, *, t_s: float = 0.0) -> PathPoint:
        s = self._wrap_or_clamp(float(s_m))
        w = self._tab.u_of(s)
        f, d1, d2 = self._ev(w)
        return PathPoint(f[0], f[1], f[2], s, _unit3(d1, d2), _kappa(d1, d2), 0.0)


def query_for_parametric(curve: ParametricCurve3D) -> PathQuery:
    """A query for a ``uavguide.paths.parametric3d.ParametricCurve3D`` (travel: increasing w)."""
    return _ParametricQuery(curve)


__all__ = ["HINT_WINDOW_FRACTION", "HINT_WINDOW_M", "PathPoint", "PathQuery", "query_for_parametric",
           "query_for_path2d", "query_for_primitives"]

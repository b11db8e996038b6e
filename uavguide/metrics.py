"""Flight metrics: Euclidean cross-track error to the path, summaries.

Cross-track error is the distance from the aircraft to the nearest point of the path at
the same instant.  It is computed exactly (to rounding), whatever the span of the flight,
at a cost linear in the number of samples.

2-D implicit curves {phi = 0}.  The curve may ride a moving, rotated frame: every sample
is mapped into the path frame at its own time, which preserves distances.  The line, the
circle, the ellipse and the sinusoid have closed forms (``CLOSED_FORM_KINDS``: |phi| with phi
the signed distance, | |p - c| - R |, Eberly's one-root solution for the ellipse, a bracketed
1-D minimisation over the sinusoid's own parameter), about 4 ms for a 120 s flight (30 ms for
the sinusoid's 300 s) against 0.1 s; every other curve goes through the numeric method below
(:func:`cross_track_numeric_m` gives it for every curve: the check of the closed forms):

1. Coarse curve.  Marching squares (contourpy) on a grid of ``GRID_CELLS`` cells across
   the curve's extent hint (bounded curves: independent of the flight) or, for curves
   without one, across the area the flight covers; the latter box grows until the disc of
   radius d around every sample lies inside it, so that no nearer part of the curve can be
   outside.  Where that grid is coarser than ``BAND_CELL_M``, a band of tiles around the
   samples is contoured at ``BAND_CELL_M`` instead, so that features near the track are
   not lost on long flights.  Vertices are pulled onto phi = 0 by Newton steps along
   grad phi.
2. Refined polylines.  Every chord whose midpoint, projected onto the curve, lies more than
   ``CHORD_TOL_M`` from it, or that is longer than a grid cell, is split at that
   projected midpoint, recursively: every vertex is on the curve and every chord within
   ``CHORD_TOL_M`` of it, however long the flight.
3. Foot point.  From the nearest points of the nearest mutually distinct chords (exact
   nearest-segment search on a KD-tree), Newton on the foot-point conditions phi(q) = 0 and
   (p - q) x grad phi(q) = 0, Jacobian from the analytic Hessian, bounded steps, converged
   to ``FOOT_TOL_M`` in both residuals (metres) plus one step.  A converged q is a point of
   the curve, so |p - q| bounds the distance from above; the polyline distance minus
   ``CHORD_TOL_M`` bounds it from below.  The nearest converged candidate within the bounds
   is kept.  Within ``REGULAR_M`` of a singular point (grad phi = 0, the figure-8
   crossing) Newton is not trusted; there, and wherever no start converges, the candidate
   chords are bisected ``LOCAL_LEVELS`` times around the sample (midpoints projected on the
   curve, nearest halves kept) and the distance to the final chords is used.

Accuracy measured (tests/reports/test_metrics.py: points from independent parametrisations of
every shipped 2-D path, line, circle, ellipse, superellipse expression, figure-8, sinusoid
and the moving Cassini oval, in flights spanning 60 s, 300 s and 1200 s at 11.5 m/s):
points on the path report < 2e-12 m (the figure-8 crossing included), points offset along
the normal report the offset to < 2e-12 m, at every span (floating point at coordinates
of kilometres); random points around each curve agree with a dense independent projection
to < 2e-13 m.  Bound in the worst case (a sample equidistant from two parts of the curve to
within ``CHORD_TOL_M``): 2 * ``CHORD_TOL_M``.  Limitation: a curve without an extent hint
can lose features smaller than about two grid cells (``BAND_CELL_M`` near the track, the
coarse cell far from it), as any sampling would.  Cost, seed sinusoid flight on a shared
2-core machine: about 0.13 s for 18,000 samples (300 s at 60 Hz), 0.5 s for 72,000
(1200 s), i.e. linear in the samples (and in the length of curve within reach).

3-D paths are measured against the polylines the flight log stores (``geometry_ned_m``,
from :func:`uavguide.guidance.base.law_geometry_ned`: exact points of the path, about 1 m
apart, rounded to 1e-6 m).  The nearest chords (exact KD-tree search: the nearest four, the
nearest one's neighbours, and other passes of the path within half a chord) are replaced by
the cubic through four neighbouring vertices (chord-length parameter, one-sided at the ends
of a segment, wrapped on a closed curve), and the distance is minimised on each by a
bounded Newton iteration on its parameter.  Interpolation error O(h^4 / R^3): measured
< 4e-7 m on the shipped 3-D paths (HGVF lines and helices, parametric ellipse, figure-8 and
trefoil) from exact vertices, < 1e-6 m with the stored 1e-6 m rounding, for points on the
path and offset along a normal.  Cost about 0.1 s for 18,000 samples, 0.5 s for 72,000.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from uavguide.names import PATH_TYPES_3D
from uavguide.paths.spec import Path2D

GRID_CELLS = 500            # coarse marching-squares cells along the longer side of the box
BAND_CELL_M = 4.0           # near the track the grid is at least this fine ...
BAND_TILE_CELLS = 64        # ... in tiles of this many cells around every sample (and their neighbours)
BAND_MAX_TILES = 4096       # ... unless the samples spread over more tiles than this
PROJECT_STEPS = 8           # Newton steps pulling a point onto phi = 0
CHORD_TOL_M = 5e-5          # refined polyline: max distance between a chord and the curve
SEGMENT_MIN_M = 1e-7        # refined polyline: chords are never split below this
REFINE_LEVELS = 48          # bisection levels of the refinement
FOOT_TOL_M = 1e-9           # Newton foot point: residuals, metres
FOOT_STEPS = 30             # Newton foot point: max iterations
REGULAR_M = 1e-6            # Newton foot point: at least this far from a singular point (|grad| / |Hessian|)
CANDIDATES = 8              # nearest chords examined per sample
STARTS = 3                  # Newton starts per sample (distinct chords)
LOCAL_LEVELS = 60           # fallback: bisection levels of the local refinement


# ---------------------------------------------------------------------------------------------
# 2-D: polylines on phi = 0
# ---------------------------------------------------------------------------------------------
def _eval(curve, x, y):
    return tuple(np.broadcast_to(np.asarray(v, float), np.shape(x)) for v in curve.eval(x, y))


def _project(curve, x, y, max_step):
    """Pull (x, y) onto phi = 0 by Newton steps along grad phi, each at most ``max_step``
    (scalar or array) long, until |phi| / |grad phi| is at rounding level or PROJECT_STEPS
    steps are taken; points where grad phi vanishes stay where they are."""
    x, y = np.array(x, float), np.array(y, float)
    shape = x.shape
    x, y = x.reshape(-1), y.reshape(-1)
    lim = np.broadcast_to(np.asarray(max_step, float), shape).reshape(-1)
    act = np.arange(x.size)
    for _ in range(PROJECT_STEPS):
        if act.size == 0:
            break
        xa, ya = x[act], y[act]
        phi, gx, gy = _eval(curve, xa, ya)[:3]
        g2 = gx * gx + gy * gy
        ok = g2 > 1e-300
        step = np.where(ok, phi / np.where(ok, g2, 1.0), 0.0)
        step_len = np.abs(step) * np.sqrt(g2)
        la = lim[act]
        scale = np.where(step_len > la, la / np.maximum(step_len, 1e-300), 1.0)
        x[act] = xa - step * gx * scale
        y[act] = ya - step * gy * scale
        act = act[ok & (step_len > 1e-15 * (1.0 + np.abs(xa) + np.abs(ya)))]
    return x.reshape(shape), y.reshape(shape)


def _contour(curve, xs: np.ndarray, ys: np.ndarray, Z: np.ndarray, h: float) -> list[np.ndarray]:
    """Marching-squares polylines of Z = phi on the grid (xs, ys), vertices projected onto the
    curve by steps of at most one cell (which keeps the topology)."""
    import contourpy

    gen = contourpy.contour_generator(xs, ys, Z, line_type=contourpy.LineType.Separate)
    return [np.column_stack(_project(curve, ln[:, 0], ln[:, 1], h))
            for ln in (np.asarray(s, float) for s in gen.lines(0.0)) if len(ln) >= 2]


def _coarse_polylines(path: Path2D, box) -> tuple[list[np.ndarray], float]:
    """Polylines (K, 2) on phi = 0 in box = (xmin, xmax, ymin, ymax), GRID_CELLS cells along its
    longer side; and the cell size (m)."""
    xmin, xmax, ymin, ymax = box
    h = max(xmax - xmin, ymax - ymin, 1e-6) / GRID_CELLS
    xs = np.arange(xmin - h, xmax + 2 * h, h)
    ys = np.arange(ymin - h, ymax + 2 * h, h)
    X, Y = np.meshgrid(xs, ys, indexing="xy")
    return _contour(path.curve, xs, ys, np.array(_eval(path.curve, X, Y)[0], float), h), h


def _tile_keys(x, y, side: float) -> np.ndarray:
    return (np.floor(x / side).astype(np.int64) << 32) + np.floor(y / side).astype(np.int64)


def _band_polylines(path: Path2D, x: np.ndarray, y: np.ndarray, box) -> tuple[list[np.ndarray], np.ndarray]:
    """Polylines on phi = 0 from a grid of BAND_CELL_M cells in the tiles (BAND_TILE_CELLS
    cells square) holding a sample and their eight neighbours, inside box: features near the
    track that the coarse grid of a long flight would miss are kept.  Returns the polylines
    and the tiles' keys (see _tile_keys)."""
    h = BAND_CELL_M
    side = BAND_TILE_CELLS * h
    tiles = np.unique(np.column_stack([np.floor(x / side), np.floor(y / side)]).astype(np.int64), axis=0)
    ring = np.array([(i, j) for i in (-1, 0, 1) for j in (-1, 0, 1)], np.int64)
    tiles = np.unique((tiles[:, None, :] + ring[None, :, :]).reshape(-1, 2), axis=0)
    xmin, xmax, ymin, ymax = box
    inside = ((tiles[:, 0] + 1) * side >= xmin) & (tiles[:, 0] * side <= xmax) \
        & ((tiles[:, 1] + 1) * side >= ymin) & (tiles[:, 1] * side <= ymax)
    tiles = tiles[inside]
    if len(tiles) > BAND_MAX_TILES:         # samples spread over a wide area: the coarse grid only
        return [], np.zeros(0, np.int64)
    keys = (tiles[:, 0] << 32) + tiles[:, 1]
    lines = []
    steps = np.arange(BAND_TILE_CELLS + 1) * h
    for i0 in range(0, len(tiles), 64):
        tl = tiles[i0:i0 + 64]
        xs = tl[:, 0, None] * side + steps[None, :]                  # (T, n)
        ys = tl[:, 1, None] * side + steps[None, :]
        X = np.broadcast_to(xs[:, None, :], (len(tl), len(steps), len(steps)))
        Y = np.broadcast_to(ys[:, :, None], X.shape)
        Z = np.array(_eval(path.curve, X, Y)[0], float)
        for i in range(len(tl)):
            zi = Z[i]
            if not (np.all(zi > 0) or np.all(zi < 0)):
                lines.extend(_contour(path.curve, xs[i], ys[i], zi, h))
    return lines, keys


def _split_runs(lines: list[np.ndarray], keep_chord: list[np.ndarray]) -> list[np.ndarray]:
    """The runs of kept chords of each polyline, as polylines."""
    out = []
    for ln, keep in zip(lines, keep_chord):
        if keep.all():
            out.append(ln)
            continue
        edges = np.diff(np.r_[0, keep.astype(np.int8), 0])
        for s, e in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)):
            out.append(ln[s:e + 1])
    return out


def _refine(curve, lines: list[np.ndarray], seg_max_m: float):
    """Split chords at their midpoints projected onto the curve until every chord lies within
    CHORD_TOL_M of its projected midpoint and is at most ``seg_max_m`` (a grid cell) long
    (never below SEGMENT_MIN_M).  Returns the chords' ends (a, b), each (M, 2)."""
    if not lines:
        return np.zeros((0, 2)), np.zeros((0, 2))
    pts = np.concatenate(lines)
    valid = np.concatenate([np.r_[np.ones(len(ln) - 1, bool), False] for ln in lines])[:-1]
    fresh = valid.copy()                    # chords not checked yet
    for _ in range(REFINE_LEVELS):
        iv = np.flatnonzero(fresh)
        if iv.size == 0:
            break
        a, b = pts[iv], pts[iv + 1]
        length = np.linalg.norm(b - a, axis=1)
        mid = 0.5 * (a + b)
        mx, my = _project(curve, mid[:, 0], mid[:, 1], np.maximum(length, SEGMENT_MIN_M))
        dev = np.hypot(mx - mid[:, 0], my - mid[:, 1])
        split = ((dev > CHORD_TOL_M) | (length > seg_max_m)) & (length > SEGMENT_MIN_M)
        idx = iv[split]
        fresh[:] = False
        fresh[idx] = True
        pts = np.insert(pts, idx + 1, np.column_stack([mx[split], my[split]]), axis=0)
        valid = np.insert(valid, idx + 1, True)
        fresh = np.insert(fresh, idx + 1, True)
    keep = np.flatnonzero(valid)
    return pts[keep], pts[keep + 1]


def _curve_chords(path: Path2D, box, x=None, y=None):
    """Refined chords (a, b) of the curve inside box (path frame), with the band near the
    samples (x, y) when the box's grid is coarser than BAND_CELL_M; and the longest chord
    allowed (the coarse cell)."""
    lines, h = _coarse_polylines(path, box)
    if x is not None and h > BAND_CELL_M:
        band, keys = _band_polylines(path, x, y, box)
        side = BAND_TILE_CELLS * BAND_CELL_M
        # the band replaces the coarse chords that lie in it (both ends in band tiles)
        inband = [np.isin(_tile_keys(ln[:, 0], ln[:, 1], side), keys) for ln in lines]
        lines = _split_runs(lines, [~(f[:-1] & f[1:]) for f in inband]) + band
    a, b = _refine(path.curve, lines, h)
    return a, b, h


def _box_of(x, y, margin_frac=0.25, min_span=1.0):
    xmin, xmax, ymin, ymax = float(np.min(x)), float(np.max(x)), float(np.min(y)), float(np.max(y))
    span = max(xmax - xmin, ymax - ymin, min_span)
    m = margin_frac * span
    return xmin - m, xmax + m, ymin - m, ymax + m


def _hint_box(path: Path2D):
    hint = path.curve.extent_hint()
    if hint is None:
        return None
    xmin, xmax, ymin, ymax = (float(v) for v in hint)
    m = 0.05 * max(xmax - xmin, ymax - ymin, 1e-6)
    return xmin - m, xmax + m, ymin - m, ymax + m


# ---------------------------------------------------------------------------------------------
# nearest chords (any dimension)
# ---------------------------------------------------------------------------------------------
def _chords(lines: list[np.ndarray]):
    """Segment start points a (M, D) and end points b (M, D) of polylines."""
    return np.concatenate([ln[:-1] for ln in lines]), np.concatenate([ln[1:] for ln in lines])


def _point_segment(p, A, B):
    """Nearest points of segments A-B (..., D) to p (..., D): (distance, point, t in [0, 1])."""
    AB = B - A
    t = np.clip(np.einsum("...c,...c->...", p - A, AB)
                / np.maximum(np.einsum("...c,...c->...", AB, AB), 1e-300), 0.0, 1.0)
    c = A + t[..., None] * AB
    return np.linalg.norm(p - c, axis=-1), c, t


def _nearest_chords(pts: np.ndarray, a: np.ndarray, b: np.ndarray, k: int = CANDIDATES):
    """The nearest segments to each point: (distance (N, k), point (N, k, D), segment (N, k)),
    sorted by distance (a segment may appear twice).  The first column is exact.

    The KD-tree holds every segment's end points and the midpoints of pieces of it, each
    piece at most sigma long (sigma: four times the length below which lie the shortest
    segments making 10 % of the total length; at most the longest), so a point x of a
    segment has a piece midpoint m within sigma / 2 of it.  If x is the segment's nearest
    point to p, either x is an end point (an item itself) or p - x is normal to the segment
    and |p - m|^2 <= |p - x|^2 + (sigma / 2)^2.  So when the k-th nearest item lies at r_k,
    no segment left out can be nearer than sqrt(r_k^2 - (sigma / 2)^2): only samples where
    that is below the nearest segment found (near the centre of curvature, or far from a
    path with several nearly equidistant parts) search the whole ball."""
    from scipy.spatial import cKDTree

    length = np.linalg.norm(b - a, axis=1)
    srt = np.sort(length)
    short = srt[min(len(srt) - 1, int(np.searchsorted(np.cumsum(srt), 0.1 * srt.sum())))]
    sigma = float(min(srt[-1], 4.0 * short))
    sigma = sigma if sigma > 0 else max(float(np.max(length)), 1e-300)
    pieces = np.maximum(1, np.ceil(length / sigma - 1e-9)).astype(int)
    owner = np.repeat(np.arange(len(a)), pieces)
    first = np.repeat(np.cumsum(pieces) - pieces, pieces)
    frac = (np.arange(len(owner)) - first + 0.5) / pieces[owner]
    ends = np.r_[np.any(b[:-1] != a[1:], axis=1), True]       # b not the next segment's a
    items = np.concatenate([a[owner] + frac[:, None] * (b - a)[owner], a, b[ends]])
    owner = np.concatenate([owner, np.arange(len(a)), np.flatnonzero(ends)])
    half2 = (0.5 * float(np.max(length / pieces))) ** 2 * (1 + 1e-9) + 1e-24
    m = len(items)
    k = min(k, m)
    tree = cKDTree(items)
    dmid, idx = tree.query(pts, k=k)
    idx = owner[np.asarray(idx).reshape(len(pts), k)]
    dmid = np.asarray(dmid).reshape(len(pts), k)
    d, c, _ = _point_segment(pts[:, None, :], a[idx], b[idx])
    order = np.argsort(d, axis=1, kind="stable")
    d = np.take_along_axis(d, order, 1)
    c = np.take_along_axis(c, order[..., None], 1)
    seg = np.take_along_axis(idx, order, 1)
    if m > k:
        bound = np.sqrt(np.maximum(dmid[:, -1] ** 2 - half2, 0.0))
        todo = np.flatnonzero(bound < d[:, 0])
        radius = np.sqrt(d[todo, 0] ** 2 + half2)
        count = np.asarray(tree.query_ball_point(pts[todo], radius, return_length=True), int)
        todo, count = todo[count > k], count[count > k]
        need = 1 << np.ceil(np.log2(np.maximum(count, 1))).astype(int)   # every item in the ball
        for kk in np.unique(need):
            rows_k = todo[need == kk]
            kk = int(min(kk, m))
            chunk = max(1, (1 << 19) // kk)
            for i0 in range(0, len(rows_k), chunk):
                rows = rows_k[i0:i0 + chunk]
                _, cand = tree.query(pts[rows], k=kk)
                cand = owner[np.asarray(cand).reshape(len(rows), kk)]
                dc, cc, _ = _point_segment(pts[rows][:, None, :], a[cand], b[cand])
                j = np.argmin(dc, axis=1)
                r = np.arange(len(rows))
                better = dc[r, j] < d[rows, 0]
                rows, j, r = rows[better], j[better], r[better]
                d[rows, 0], c[rows, 0], seg[rows, 0] = dc[r, j], cc[r, j], cand[r, j]
    return d, c, seg


def _distinct_starts(c: np.ndarray, sep_m: float, starts: int = STARTS) -> np.ndarray:
    """Column indices (N, starts) into the candidates c (N, k, D): the nearest, then the next
    nearest ones lying more than sep_m from every start already taken (else the nearest)."""
    n, k = c.shape[:2]
    cols = np.zeros((n, starts), int)
    have = np.ones(n, int)
    for j in range(1, k):
        far = np.ones(n, bool)
        for s in range(starts):
            chosen = s < have
            dist = np.linalg.norm(c[:, j] - c[np.arange(n), cols[:, s]], axis=1)
            far &= ~chosen | (dist > sep_m)
        take = far & (have < starts)
        cols[take, have[take]] = j
        have = have + take
    return cols


# ---------------------------------------------------------------------------------------------
# 2-D: Newton on the foot-point conditions
# ---------------------------------------------------------------------------------------------
def _foot_newton(curve, px, py, qx, qy, max_step_m: float):
    """Foot points from starts (qx, qy): Newton on phi(q) = 0, (p - q) x grad phi(q) = 0, each
    step at most ``max_step_m``; a point is converged when both residuals, in metres (|phi| /
    |grad phi| and the tangential offset), are below FOOT_TOL_M (one more step is taken).
    Returns (qx, qy, converged)."""
    qx, qy = np.array(qx, float), np.array(qy, float)
    conv = np.zeros(qx.shape, bool)
    act = np.arange(qx.size)
    tol = FOOT_TOL_M + 1e-15 * (np.abs(px) + np.abs(py))       # floating point at large coordinates
    for _ in range(FOOT_STEPS + 1):
        if act.size == 0:
            break
        x, y = qx[act], qy[act]
        rx, ry = px[act] - x, py[act] - y
        phi, gx, gy, hxx, hxy, hyy = _eval(curve, x, y)
        g = np.hypot(gx, gy)
        f2 = rx * gy - ry * gx
        gs = np.maximum(g, 1e-300)
        # converged, at a regular point: within REGULAR_M of a singular point (grad phi = 0,
        # e.g. a crossing) both residuals vanish for any q, so such a q is not a foot point
        hn = np.sqrt(hxx * hxx + 2.0 * hxy * hxy + hyy * hyy)
        done = (g > hn * REGULAR_M) & (g > 0) & (np.abs(phi) / gs <= tol[act]) & (np.abs(f2) / gs <= tol[act])
        j21 = -gy + rx * hxy - ry * hxx
        j22 = gx + rx * hyy - ry * hxy
        det = gx * j22 - gy * j21
        ok = np.isfinite(det) & (np.abs(det) > 1e-12 * g * np.maximum(np.abs(j21) + np.abs(j22), 1e-300))
        dsafe = np.where(ok, det, 1.0)
        # singular Jacobian (p at a centre of curvature): a step onto the curve along grad phi
        g2 = np.maximum(g * g, 1e-300)
        dx = np.where(ok, (-phi * j22 + f2 * gy) / dsafe, -phi * gx / g2)
        dy = np.where(ok, (-gx * f2 + j21 * phi) / dsafe, -phi * gy / g2)
        step = np.hypot(dx, dy)
        scale = np.where(step > max_step_m, max_step_m / np.maximum(step, 1e-300), 1.0)
        qx[act] = x + dx * scale
        qy[act] = y + dy * scale
        conv[act[done]] = True
        act = act[(g > 0) & np.isfinite(dx) & np.isfinite(dy) & ~done]
    return qx, qy, conv


def _local_refine(curve, p: np.ndarray, A: np.ndarray, B: np.ndarray):
    """Fallback for samples (F, 2) where no Newton start converged (a singular point of the
    curve): bisect their candidate chords A-B (F, K, 2) LOCAL_LEVELS times, each time splitting
    every chord at its midpoint projected onto the curve and keeping the K nearest halves.
    Returns the distance to the nearest final chord (its length is 2^-LOCAL_LEVELS of the
    first ones)."""
    k = A.shape[1]
    for _ in range(LOCAL_LEVELS):
        mid = 0.5 * (A + B)
        length = np.linalg.norm(B - A, axis=2)
        mx, my = _project(curve, mid[..., 0], mid[..., 1], np.maximum(length, 1e-300))
        M = np.stack([mx, my], axis=-1)
        A2 = np.concatenate([A, M], axis=1)
        B2 = np.concatenate([M, B], axis=1)
        d, _, _ = _point_segment(p[:, None, :], A2, B2)
        order = np.argsort(d, axis=1, kind="stable")[:, :k]
        A = np.take_along_axis(A2, order[..., None], 1)
        B = np.take_along_axis(B2, order[..., None], 1)
    return _point_segment(p[:, None, :], A, B)[0].min(axis=1)


def _distance_path_frame(path: Path2D, x: np.ndarray, y: np.ndarray, a, b, seg_max_m: float) -> np.ndarray:
    if len(a) == 0:
        return np.full(len(x), np.inf)
    pts = np.column_stack([x, y])
    d, c, seg = _nearest_chords(pts, a, b)
    d_poly = d[:, 0]
    cols = _distinct_starts(c, 2.0 * seg_max_m)
    best = np.full(len(x), np.inf)
    rows = np.arange(len(x))
    for s in range(cols.shape[1]):
        start = c[rows, cols[:, s]]
        qx, qy, conv = _foot_newton(path.curve, x, y, start[:, 0], start[:, 1], 2.0 * seg_max_m)
        dn = np.hypot(x - qx, y - qy)
        good = conv & (dn <= d_poly + CHORD_TOL_M + FOOT_TOL_M)
        best = np.where(good & (dn < best), dn, best)
    miss = np.flatnonzero(~np.isfinite(best))
    if miss.size:
        local = _local_refine(path.curve, pts[miss], a[seg[miss]], b[seg[miss]])
        best[miss] = np.where(local <= d_poly[miss] + CHORD_TOL_M, local, d_poly[miss])
    return best


def _covers(box, x, y, r) -> np.ndarray:
    xmin, xmax, ymin, ymax = box
    return (x - r >= xmin) & (x + r <= xmax) & (y - r >= ymin) & (y + r <= ymax)


#: curves whose distance has a closed form (the ellipse: an exact 1-D root; the sinusoid: a 1-D
#: minimisation over the curve's own parameter): cross_track_m uses it
CLOSED_FORM_KINDS = ("line", "circle", "ellipse", "sinusoid")
SINUSOID_CELLS_PER_WAVE = 128   # sinusoid: grid cells per wavelength for the bracketing search
SINUSOID_STARTS = 3             # sinusoid: the lowest grid minima refined per sample
SINUSOID_STEPS = 8              # sinusoid: safeguarded Newton steps per bracket


def closed_form_distance_m(curve, x, y) -> np.ndarray:
    """Distance (m) from path-frame points (x, y) (m) to a curve of ``CLOSED_FORM_KINDS``:
    |phi| for the line (its phi is the signed distance), | |p - c| - R | for the circle,
    :func:`ellipse_distance_m` for the ellipse, :func:`sinusoid_distance_m` for the sinusoid."""
    if curve.kind == "line":
        return np.abs(curve.eval(x, y)[0])
    if curve.kind == "circle":
        return np.abs(np.hypot(x - curve.center_x_m, y - curve.center_y_m) - curve.radius_m)
    if curve.kind == "ellipse":
        return ellipse_distance_m(curve, x, y)
    if curve.kind == "sinusoid":
        return sinusoid_distance_m(curve, x, y)
    raise ValueError(f"no closed-form distance to a {curve.kind} curve (use cross_track_m)")


def cross_track_closed_form(path: Path2D, t_s, north_m, east_m) -> np.ndarray:
    """:func:`cross_track_m` for a path of ``CLOSED_FORM_KINDS``, without its checks for
    non-finite samples (the batched kernel calls it every step)."""
    x, y = path.frame.to_path(np.asarray(north_m, float), np.asarray(east_m, float), t_s)
    return closed_form_distance_m(path.curve, x, y)


def cross_track_m(path: Path2D, t_s, north_m, east_m) -> np.ndarray:
    """Distance (m) from each (north, east) at time t to the nearest point of the curve
    (NaN where a sample is not finite): the closed form for a curve of ``CLOSED_FORM_KINDS``,
    else the numeric method of the module docstring (:func:`cross_track_numeric_m`)."""
    if path.curve.kind not in CLOSED_FORM_KINDS:
        return cross_track_numeric_m(path, t_s, north_m, east_m)
    return _cross_track(path, t_s, north_m, east_m, lambda x, y: closed_form_distance_m(path.curve, x, y))


def cross_track_numeric_m(path: Path2D, t_s, north_m, east_m) -> np.ndarray:
    """:func:`cross_track_m` by the numeric method (contours, refined chords, Newton foot
    point) for every curve, closed forms included: the independent check of those forms."""
    return _cross_track(path, t_s, north_m, east_m, lambda x, y: _cross_track_path_frame(path, x, y))


def _cross_track(path: Path2D, t_s, north_m, east_m, distance) -> np.ndarray:
    t_s, north_m, east_m = (np.asarray(v, float) for v in (t_s, north_m, east_m))
    x, y = (np.asarray(v, float).reshape(-1) for v in
            np.broadcast_arrays(*path.frame.to_path(north_m, east_m, t_s)))
    ok = np.isfinite(x) & np.isfinite(y)
    if not ok.all():
        out = np.full(x.size, np.nan)
        if ok.any():
            out[ok] = distance(x[ok], y[ok])
        return out
    if x.size == 0:
        return np.zeros(0)
    return distance(x, y)


def ellipse_distance_m(curve, x, y) -> np.ndarray:
    """Distance (m) from path-frame points (x, y) (m) to an :class:`~uavguide.paths.implicit2d.Ellipse`.

    The nearest point of an ellipse with semi-axes e0 >= e1 to a point (y0, y1) >= 0 of its
    first quadrant (the others by symmetry) is (r0 y0 / (s + r0), y1 / (s + 1)), r0 = (e0/e1)^2,
    s the one root of G(s) = (r0 z0 / (s + r0))^2 + (z1 / (s + 1))^2 - 1 with s > -1, z = y / e
    (D. Eberly, "Distance from a point to an ellipse", Geometric Tools, 2013; the points on an
    axis are his closed cases).  G is decreasing and convex there, so Newton started left of the
    root climbs to it monotonically; it is solved in w = s + 1 (no cancellation near the centre,
    where s -> -1), the rare point not settled after 40 steps by bisection.  Agrees with
    :func:`cross_track_numeric_m` to 1e-9 m (tests/reports/test_metrics.py); about 3 ms for a 120 s
    flight's 7201 samples, against 0.1 s for the numeric method."""
    a, b = curve.semi_major_m, curve.semi_minor_m
    c, s = math.cos(curve.rotation_rad), math.sin(curve.rotation_rad)
    dx, dy = np.asarray(x, float) - curve.center_x_m, np.asarray(y, float) - curve.center_y_m
    u, v = c * dx + s * dy, -s * dx + c * dy
    if a < b:
        a, b, u, v = b, a, v, u
    y0, y1 = np.abs(u), np.abs(v)
    e0, e1 = a, b
    y0, y1 = y0.reshape(-1), y1.reshape(-1)
    out = np.empty(y0.shape)
    # y1 == 0: on the major axis
    m = y1 == 0.0
    if m.any():
        yy = y0[m]
        inner = e0 * yy < e0 * e0 - e1 * e1
        xde0 = np.where(inner, e0 * yy / (e0 * e0 - e1 * e1) if e0 != e1 else 0.0, 1.0)
        x0 = e0 * xde0
        x1 = e1 * np.sqrt(np.maximum(1.0 - xde0 * xde0, 0.0))
        out[m] = np.where(inner, np.hypot(x0 - yy, x1), np.abs(yy - e0))
    m0 = (y0 == 0.0) & ~m
    out[m0] = np.abs(y1[m0] - e1)
    g = ~(m | m0)
    if g.any():
        z0, z1 = y0[g] / e0, y1[g] / e1
        r1 = (e0 / e1) ** 2 - 1.0           # >= 0
        n0 = (r1 + 1.0) * z0
        # Eberly's G in w = s + 1 > 0 (no cancellation near s = -1, the centre):
        # G(w) = (n0 / (w + r1))^2 + (z1 / w)^2 - 1, decreasing and convex, root in [z1, |(n0, z1)|]

        lo, hi = z1.copy(), np.hypot(n0, z1)
        # start at w = 1 (s = 0: the point itself on the curve, where tracks are): one Newton step
        # from there lands left of the root (G convex) or at lo, and from the left Newton rises
        # monotonically to the root
        w = np.minimum(np.maximum(1.0, lo), hi)
        p, q = n0 / (w + r1), z1 / w
        w = np.minimum(np.maximum(w - (p * p + q * q - 1.0) / (-2.0 * (p * p / (w + r1) + q * q / w)), lo), hi)
        act = np.arange(w.size)
        for _ in range(40):                  # Newton from the left: monotone towards the root
            wa, na, za = w[act], n0[act], z1[act]
            p, q = na / (wa + r1), za / wa
            f = p * p + q * q - 1.0
            fp = -2.0 * (p * p / (wa + r1) + q * q / wa)
            wn = np.where(f > 0.0, np.minimum(np.maximum(wa - f / fp, wa), hi[act]), wa)
            w[act] = wn
            act = act[(wn - wa) > 4e-16 * wn]        # settled: the step is at rounding
            if act.size == 0:
                break
        if act.size:                         # not settled after 40 steps: bisect the bracket
            gw = (n0[act] / (w[act] + r1)) ** 2 + (z1[act] / w[act]) ** 2 - 1.0
            la = np.where(gw >= 0.0, w[act], lo[act])
            ha = np.where(gw <= 0.0, w[act], hi[act])
            na, za = n0[act], z1[act]
            for _ in range(64):
                mid = 0.5 * (la + ha)
                gm = (na / (mid + r1)) ** 2 + (za / mid) ** 2 - 1.0
                la, ha = np.where(gm > 0.0, mid, la), np.where(gm > 0.0, ha, mid)
            w[act] = 0.5 * (la + ha)
        x0, x1 = (r1 + 1.0) * y0[g] / (w + r1), y1[g] / w
        out[g] = np.hypot(x0 - y0[g], x1 - y1[g])
    return out


def sinusoid_distance_m(curve, x, y) -> np.ndarray:
    """Distance (m) from path-frame points (x, y) (m) to a :class:`~uavguide.paths.implicit2d.Sinusoid`
    phi = x - A sin(omega y), the graph of x = f(s) = A sin(omega s) over y = s.

    The squared distance to the curve point of parameter s is D(s) = (f(s) - x)^2 + (s - y)^2.
    r, the smaller distance to two points of the curve, (f(y), y) and the nearest crest on the
    sample's side, bounds the distance; as |f(s) - x| >= |x| - |A| everywhere, the nearest point
    has |s - y| <= sqrt(r^2 - (|x| - |A|)^2) =: w (at most about half a wavelength far from
    the curve): D is minimised over [y - w, y + w].  That interval, and one cell beyond each end
    (where r is the distance to a crest at an end, the minimum can lie just inside it), is cut
    into cells of at
    most 1/``SINUSOID_CELLS_PER_WAVE`` of a wavelength (grouped by powers of two, so a batch
    of samples shares one grid shape); the ``SINUSOID_STARTS`` lowest grid minima (a grid
    value no higher than its two neighbours brackets a local minimum of D between them) are
    refined by ``SINUSOID_STEPS`` Newton steps on D' = 0, each kept inside its bracket and
    replaced by a golden-section probe where it would leave it or where D'' <= 0; the lowest
    is kept.  A local minimum missed by the grid would have to lie with its neighbouring
    maximum inside one cell of a 128th of a wavelength, lower than every bracketed one.
    Every value is the distance to a point of the curve, so none is below the true distance.
    Agrees with :func:`cross_track_numeric_m` to 1e-9 m, and at the crests' centres of
    curvature (where the numeric method reaches its 2 ``CHORD_TOL_M`` bound) with the
    radius of curvature (tests/reports/test_metrics.py); about 30 ms for the 18,001 samples of the
    seed sinusoid's 300 s flight, against 0.13 s for the numeric method plus 0.17 s to import
    its KD-tree (scipy.spatial)."""
    amp, om = float(curve.amplitude_m), float(curve.omega_rad_m)
    px, py = np.asarray(x, float).reshape(-1), np.asarray(y, float).reshape(-1)
    out = np.abs(px - amp * np.sin(om * py))           # the distance to (f(y), y)
    if amp == 0.0 or om == 0.0:
        return out.reshape(np.shape(x))                 # the line x = 0: that is the distance
    # a tighter bound far from the curve: the nearest crest on the sample's side
    side = np.where(px * amp >= 0.0, 1.0, -1.0)         # sin(omega s) = side there
    turns = np.round((om * py - side * (0.5 * math.pi)) / (2.0 * math.pi))
    s_c = (side * (0.5 * math.pi) + 2.0 * math.pi * turns) / om
    out = np.minimum(out, np.hypot(px - amp * np.sin(om * s_c), py - s_c))
    # |f(s) - x| >= |x| - |A| on the whole curve, so the nearest point has
    # |s - y| <= sqrt(r^2 - (|x| - |A|)^2) (at most about half a wavelength, whatever r)
    gap = np.maximum(np.abs(px) - abs(amp), 0.0)
    half = np.sqrt(np.maximum((out - gap) * (out + gap), 0.0))
    h_max = 2.0 * math.pi / abs(om) / SINUSOID_CELLS_PER_WAVE
    # cells per sample: a power of two >= 2 w / h_max + 2 (at least 4)
    cells = np.maximum(4, 2 ** np.ceil(np.log2(2.0 * half / h_max + 2.0))).astype(np.int64)
    todo = np.flatnonzero(out > 0.0)                    # 0: on the curve
    half = np.maximum(half, 1e-9 * (1.0 + np.abs(py)))  # a bracket even where it is one point
    for n_cells in np.unique(cells[todo]):
        rows_n = todo[cells[todo] == n_cells]
        n = int(n_cells)
        chunk = max(1, (1 << 18) // (n + 1))
        k = np.arange(n + 1, dtype=float)
        for i0 in range(0, rows_n.size, chunk):
            rows = rows_n[i0:i0 + chunk]
            out[rows] = np.minimum(out[rows], _sinusoid_rows(amp, om, px[rows], py[rows], half[rows], n, k))
    return out.reshape(np.shape(x))


def _sinusoid_rows(amp: float, om: float, px: np.ndarray, py: np.ndarray, half: np.ndarray, n: int,
                   k: np.ndarray) -> np.ndarray:
    """:func:`sinusoid_distance_m` for samples sharing a grid of ``n`` cells over [y - half, y + half]."""
    def sq(s: np.ndarray, qx: np.ndarray, qy: np.ndarray) -> np.ndarray:
        return (amp * np.sin(om * s) - qx) ** 2 + (s - qy) ** 2

    # one cell beyond each end: the ends of [y - w, y + w] are interior grid points (the bound r
    # can be the distance to a crest at an end, beside which the minimum lies)
    step = 2.0 * half / (n - 2)
    s = (py - half - step)[:, None] + step[:, None] * k[None, :]  # (rows, n + 1)
    d = sq(s, px[:, None], py[:, None])
    # interior grid points no higher than both neighbours bracket a local minimum of D
    inner = d[:, 1:-1]
    cand = np.where((inner <= d[:, :-2]) & (inner <= d[:, 2:]), inner, np.inf)
    starts = min(SINUSOID_STARTS, n - 1)
    pick = np.argpartition(cand, starts - 1, axis=1)[:, :starts] + 1
    rows = np.arange(len(px))[:, None]
    usable = np.isfinite(cand[rows, pick - 1])                   # fewer minima than starts
    qx, qy = np.broadcast_to(px[:, None], pick.shape), np.broadcast_to(py[:, None], pick.shape)
    a, b, c = s[rows, pick - 1], s[rows, pick], s[rows, pick + 1]
    db = d[rows, pick]
    golden = 0.3819660112501051                                  # 2 - phi
    aw, a2w2, xaw2 = amp * om, (amp * om) ** 2, qx * (amp * om * om)
    for _ in range(SINUSOID_STEPS):
        # a Newton step on D'(s) / 2 = (s - y) + A w cos(ws) (A sin(ws) - x) where it lands
        # inside the bracket with D'' > 0, else a golden-section probe of the longer side
        sn, cs = np.sin(om * b), np.cos(om * b)
        g = (b - qy) + aw * cs * (amp * sn - qx)
        gp = 1.0 + a2w2 * (cs * cs - sn * sn) + xaw2 * sn
        t = b - g / np.where(gp > 0.0, gp, 1.0)
        left = (b - a) > (c - b)
        probe = np.where(left, b - golden * (b - a), b + golden * (c - b))
        t = np.where((gp > 0.0) & (t > a) & (t < c) & (t != b), t, probe)
        dt = sq(t, qx, qy)
        better = dt < db
        below = t < b
        # t below b: a better t makes (a, t, b), a worse one (t, b, c); above b: (b, t, c) or (a, b, t)
        a, c = np.where(below, np.where(better, a, t), np.where(better, b, a)), \
            np.where(below, np.where(better, b, c), np.where(better, c, t))
        b, db = np.where(better, t, b), np.where(better, dt, db)
    return np.sqrt(np.min(np.where(usable, db, np.inf), axis=1))


def _cross_track_path_frame(path: Path2D, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    box = _hint_box(path)
    if box is not None:                     # the whole curve lies in its extent hint
        a, b, seg_max = _curve_chords(path, box, x, y)
        return _distance_path_frame(path, x, y, a, b, seg_max)
    box = _box_of(x, y)
    for _ in range(12):
        a, b, seg_max = _curve_chords(path, box, x, y)
        if len(a):
            break
        cx, cy = 0.5 * (box[0] + box[1]), 0.5 * (box[2] + box[3])
        r = 1.5 * max(box[1] - box[0], box[3] - box[2])   # nothing found: look 3x wider
        box = (cx - r, cx + r, cy - r, cy + r)
    out = _distance_path_frame(path, x, y, a, b, seg_max)
    for _ in range(4):
        # a nearer part of the curve can lie outside the box only where the disc of radius
        # d around a sample leaves it: grow the box over those discs and measure them again
        miss = np.flatnonzero(~_covers(box, x, y, out))
        if miss.size == 0:
            break
        r = np.where(np.isfinite(out[miss]), out[miss], 0.0)
        xm, ym = x[miss], y[miss]
        box = _box_of(np.concatenate([[box[0], box[1]], xm - r, xm + r]),
                      np.concatenate([[box[2], box[3]], ym - r, ym + r]), margin_frac=0.05)
        a, b, seg_max = _curve_chords(path, box, xm, ym)
        out[miss] = np.minimum(out[miss], _distance_path_frame(path, xm, ym, a, b, seg_max))
    return out


# ---------------------------------------------------------------------------------------------
# 3-D: polylines refined on local cubics
# ---------------------------------------------------------------------------------------------
def _clean_polyline(seg) -> np.ndarray:
    pts = np.asarray(seg, float).reshape(-1, 3)
    if len(pts) < 2:
        return pts
    keep = np.concatenate([[True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-12])
    return pts[keep]


def _cubic_pieces(lines: list[np.ndarray]):
    """Per segment of every polyline, the cubic through its four neighbouring vertices (chord-
    length parameter), as power coefficients in t in [0, 1] over the segment, (M, 4, 3); and
    each segment's previous and next segment (-1: none).  A closed polyline (last vertex =
    first) wraps around; open ends use one-sided stencils; polylines of 2 or 3 vertices get a
    line or a quadratic."""
    out, prev, nxt = [], [], []
    offset = 0
    for ln in lines:
        n = len(ln)
        closed = n >= 4 and np.linalg.norm(ln[-1] - ln[0]) <= 1e-9
        seglen = np.linalg.norm(np.diff(ln, axis=0), axis=1)
        s = np.concatenate([[0.0], np.cumsum(seglen)])
        m = n - 1
        j = np.arange(m)
        if closed:
            idx = j[:, None] + np.arange(-1, 3)[None, :]
            vid = idx % m                          # vertex m is vertex 0
            sv = s[vid] + (idx // m) * s[-1]
            prev.append(offset + (j - 1) % m)
            nxt.append(offset + (j + 1) % m)
        else:
            order = min(4, n)
            vid = np.clip(j - 1, 0, n - order)[:, None] + np.arange(order)[None, :]
            sv = s[vid]
            prev.append(np.where(j > 0, offset + j - 1, -1))
            nxt.append(np.where(j < m - 1, offset + j + 1, -1))
        t = (sv - s[j][:, None]) / np.maximum(seglen[:, None], 1e-300)    # local parameter
        order = t.shape[1]
        V = t[..., None] ** np.arange(order)[None, None, :]                 # (m, order, order)
        coef = np.linalg.solve(V, ln[vid])                                   # (m, order, 3)
        if order < 4:
            coef = np.concatenate([coef, np.zeros((m, 4 - order, 3))], axis=1)
        out.append(coef)
        offset += m
    return np.concatenate(out), np.concatenate(prev), np.concatenate(nxt)


def _min_on_cubic(p: np.ndarray, coef: np.ndarray, t0: np.ndarray, steps: int = 16):
    """Minimise |C(t) - p| over t in [0, 1] for the cubics coef (N, 4, 3), from t0 (N,): Newton
    on (C - p) . C' = 0, steps bounded and clamped to [0, 1], compared with both ends (the
    polyline's vertices).  Returns (distance, point)."""
    c0, c1, c2, c3 = (np.ascontiguousarray(coef[:, i]) for i in range(4))
    t = np.clip(np.asarray(t0, float), 0.0, 1.0).copy()
    act = np.arange(len(t))
    for _ in range(steps):
        if act.size == 0:
            break
        ta = t[act][:, None]
        a0, a1, a2, a3 = c0[act], c1[act], c2[act], c3[act]
        r = a0 + ta * (a1 + ta * (a2 + ta * a3)) - p[act]
        d1 = a1 + ta * (2.0 * a2 + 3.0 * ta * a3)
        d2 = 2.0 * a2 + 6.0 * ta * a3
        g = np.einsum("nc,nc->n", r, d1)
        h = np.einsum("nc,nc->n", d1, d1) + np.einsum("nc,nc->n", r, d2)
        step = np.where(h > 0, -g / np.where(h > 0, h, 1.0), -np.sign(g) * 0.25)
        new = np.clip(ta[:, 0] + np.clip(step, -0.5, 0.5), 0.0, 1.0)
        moved = np.abs(new - ta[:, 0])
        t[act] = new
        act = act[moved > 1e-15]
    best_d = np.full(len(p), np.inf)
    best_c = np.zeros_like(p)
    for tt in (t, 0.0, 1.0):
        tt = np.broadcast_to(np.asarray(tt, float), t.shape)[:, None]
        C = c0 + tt * (c1 + tt * (c2 + tt * c3))
        d = np.linalg.norm(p - C, axis=1)
        better = d < best_d
        best_d = np.where(better, d, best_d)
        best_c = np.where(better[:, None], C, best_c)
    return best_d, best_c


def cross_track_3d(segments_ned_m, north_m, east_m, down_m):
    """3-D cross-track error to a path given as polylines of [n, e, d] points.

    Returns (distance_m, lateral_m, vertical_m): the Euclidean distance to the nearest
    point of the path, and that offset split into its horizontal length and its
    vertical part (positive when the aircraft is above the path).

    The polylines' vertices are taken as exact points of a smooth path: the nearest chords
    (exact search) are replaced by the local cubics through four neighbouring vertices and
    the distance minimised on them (see the module docstring).
    """
    lines = [ln for ln in (_clean_polyline(seg) for seg in segments_ned_m) if len(ln) >= 2]
    pts = np.column_stack([np.asarray(north_m, float).reshape(-1), np.asarray(east_m, float).reshape(-1),
                           np.asarray(down_m, float).reshape(-1)])
    n = len(pts)
    if not lines or n == 0:
        nan = np.full(n, np.nan)
        return np.full(n, np.inf), nan, nan
    ok = np.all(np.isfinite(pts), axis=1)
    if not ok.all():                        # NaN where a sample is not finite
        out = tuple(np.full(n, np.nan) for _ in range(3))
        if ok.any():
            for full, part in zip(out, cross_track_3d(lines, *pts[ok].T)):
                full[ok] = part
        return out
    a, b = _chords(lines)
    coef, prev, nxt = _cubic_pieces(lines)
    d, c, seg = _nearest_chords(pts, a, b)
    rows = np.arange(n)
    # pieces: the cubics of the 4 nearest chords and of the nearest one's neighbours, and of
    # up to STARTS - 1 other chords among the nearest lying apart from it (another pass of the
    # path) and their neighbours; only chords within half the longest chord of the nearest
    seg_max = float(np.max(np.linalg.norm(b - a, axis=1)))
    cols = _distinct_starts(c, 2.0 * seg_max)
    near_enough = d <= d[:, :1] + 0.5 * seg_max
    owner, piece = [], []

    def add(ok, pc):
        ok = ok & (pc >= 0)
        owner.append(rows[ok])
        piece.append(pc[ok])

    for col in range(min(4, seg.shape[1])):
        add(near_enough[:, col], seg[:, col])
    add(np.ones(n, bool), prev[seg[:, 0]])
    add(np.ones(n, bool), nxt[seg[:, 0]])
    for s in range(1, cols.shape[1]):
        use = (cols[:, s] > 0) & near_enough[rows, cols[:, s]]
        j = seg[rows, cols[:, s]]
        for pc in (j, prev[j], nxt[j]):
            add(use, pc)
    key = np.unique(np.concatenate(owner).astype(np.int64) * len(a) + np.concatenate(piece))
    owner, piece = key // len(a), key % len(a)
    AB = b[piece] - a[piece]
    t0 = np.einsum("nc,nc->n", pts[owner] - a[piece], AB) / np.maximum(np.einsum("nc,nc->n", AB, AB), 1e-300)
    dd, cc = _min_on_cubic(pts[owner], coef[piece], t0)
    dist = np.full(n, np.inf)
    np.minimum.at(dist, owner, dd)
    win = dd <= dist[owner]
    near = np.zeros_like(pts)
    near[owner[win]] = cc[win]
    off = pts - near
    return dist, np.hypot(off[:, 0], off[:, 1]), -off[:, 2]


def is_3d(path_spec: dict) -> bool:
    return path_spec.get("type") in PATH_TYPES_3D


def cross_track_is_closed_form(path_spec: dict) -> bool:
    """Whether :func:`cross_track_by_run` measures this path without the numeric method (and
    its KD-tree, scipy.spatial): a 2-D curve of ``CLOSED_FORM_KINDS``."""
    if is_3d(path_spec):
        return False
    from uavguide.paths.spec import path_from_spec

    return path_from_spec(path_spec).curve.kind in CLOSED_FORM_KINDS


def cross_track_by_run(log) -> dict[str, np.ndarray]:
    """Cross-track error (m) at every state sample of every run of a FlightLog: to the 2-D
    curve, or (3-D paths) to the flown 3-D geometry stored in ``meta["geometry_ned_m"]``."""
    if is_3d(log.path):
        return {name: comps[0] for name, comps in cross_track_3d_by_run(log).items()}
    from uavguide.paths.spec import path_from_spec

    path = path_from_spec(log.path)
    out = {}
    for run in log.runs:
        st = run.channels["state"]
        out[run.name] = cross_track_m(path, st["t_s"], st["north_m"], st["east_m"])
    return out


def cross_track_3d_by_run(log) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(distance, lateral, vertical) per run for a 3-D path (see :func:`cross_track_3d`)."""
    geometry = log.meta.get("geometry_ned_m", {})
    out = {}
    for run in log.runs:
        st = run.channels["state"]
        segs: list[Any] = geometry.get(run.name) or next(iter(geometry.values()), [])
        out[run.name] = cross_track_3d(segs, st["north_m"], st["east_m"], st["down_m"])
    return out


def curve_polyline_ne(path: Path2D, t_s: float, bounds_ne: tuple[float, float, float, float]) -> list[np.ndarray]:
    """Polylines (N, 2) of (north_m, east_m) of the curve at time t_s, covering bounds_ne
    (for plots: the coarse marching-squares polylines, vertices on the curve)."""
    nmin, nmax, emin, emax = bounds_ne
    cn = np.array([nmin, nmin, nmax, nmax])
    ce = np.array([emin, emax, emin, emax])
    x, y = path.frame.to_path(cn, ce, t_s)
    box = (float(x.min()), float(x.max()), float(y.min()), float(y.max()))
    out = []
    for ln in _coarse_polylines(path, box)[0]:
        n, e = path.frame.to_world(ln[:, 0], ln[:, 1], t_s)
        out.append(np.column_stack([n, e]))
    return out


def rms(a: np.ndarray) -> float:
    a = np.asarray(a, float)
    return float(math.sqrt(np.mean(a * a))) if a.size else float("nan")

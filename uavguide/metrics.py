"""Flight metrics: Euclidean cross-track error to an implicit curve, summaries.

Cross-track error is the distance from the aircraft to the nearest point of the
curve {phi = 0} at the same instant (the curve may ride a moving frame), found
numerically: the curve is extracted as polylines by marching squares (contourpy)
on a grid around the trajectory, its vertices are pulled onto phi = 0 by Newton
steps, and each position is measured against the nearest polyline segments.
The error of this measure is the chord sagitta, below 1 cm for the shipped paths.
"""

from __future__ import annotations

import math

import numpy as np

from uavguide.paths.spec import Path2D

GRID_CELLS = 500           # cells along the longer side of the extraction box
NEWTON_STEPS = 4


def _curve_polylines_path_frame(path: Path2D, box: tuple[float, float, float, float]) -> list[np.ndarray]:
    """Polylines (K, 2) of (x, y) on phi = 0 inside box = (xmin, xmax, ymin, ymax)."""
    import contourpy

    xmin, xmax, ymin, ymax = box
    span = max(xmax - xmin, ymax - ymin, 1e-6)
    h = span / GRID_CELLS
    xs = np.arange(xmin - h, xmax + 2 * h, h)
    ys = np.arange(ymin - h, ymax + 2 * h, h)
    X, Y = np.meshgrid(xs, ys, indexing="xy")
    Z = np.broadcast_to(np.asarray(path.curve.eval(X, Y)[0], float), X.shape)
    gen = contourpy.contour_generator(xs, ys, Z, line_type=contourpy.LineType.Separate)
    lines = []
    for seg in gen.lines(0.0):
        pts = np.asarray(seg, float)
        if len(pts) < 2:
            continue
        x, y = pts[:, 0].copy(), pts[:, 1].copy()
        for _ in range(NEWTON_STEPS):
            phi, gx, gy = (np.broadcast_to(np.asarray(a, float), x.shape) for a in path.curve.eval(x, y)[:3])
            g2 = gx * gx + gy * gy
            ok = g2 > 1e-12
            step = np.where(ok, phi / np.where(ok, g2, 1.0), 0.0)
            # never move a vertex further than one grid cell (keeps the topology)
            step_len = np.abs(step) * np.sqrt(g2)
            scale = np.where(step_len > h, h / np.maximum(step_len, 1e-300), 1.0)
            x = x - step * gx * scale
            y = y - step * gy * scale
        lines.append(np.column_stack([x, y]))
    return lines


def _box_around(x: np.ndarray, y: np.ndarray, path: Path2D) -> tuple[float, float, float, float]:
    xmin, xmax, ymin, ymax = float(np.min(x)), float(np.max(x)), float(np.min(y)), float(np.max(y))
    hint = path.curve.extent_hint()
    if hint is not None:
        xmin, xmax = min(xmin, hint[0]), max(xmax, hint[1])
        ymin, ymax = min(ymin, hint[2]), max(ymax, hint[3])
    span = max(xmax - xmin, ymax - ymin, 1.0)
    m = 0.25 * span
    return xmin - m, xmax + m, ymin - m, ymax + m


def _distance_to_polylines(px: np.ndarray, py: np.ndarray, lines: list[np.ndarray]) -> np.ndarray:
    from scipy.spatial import cKDTree

    if not lines:
        return np.full(px.shape, np.inf)
    a = np.concatenate([ln[:-1] for ln in lines])
    b = np.concatenate([ln[1:] for ln in lines])
    mid = 0.5 * (a + b)
    seg_len = np.hypot(*(b - a).T)
    tree = cKDTree(mid)
    pts = np.column_stack([px, py])
    k = min(8, len(mid))
    # the nearest segment's midpoint is within (d + L/2) of the point: search enough neighbours
    dist_mid, idx = tree.query(pts, k=k)
    idx = np.atleast_2d(idx.T).T if k == 1 else idx
    A, B = a[idx], b[idx]                         # (N, k, 2)
    AB = B - A
    AP = pts[:, None, :] - A
    denom = np.maximum(np.einsum("nkc,nkc->nk", AB, AB), 1e-300)
    t = np.clip(np.einsum("nkc,nkc->nk", AP, AB) / denom, 0.0, 1.0)
    closest = A + t[..., None] * AB
    d = np.hypot(*(pts[:, None, :] - closest).transpose(2, 0, 1))
    best = d.min(axis=1)
    # exactness guard: if the k-th midpoint is closer than best + half the longest segment,
    # a farther segment could still win; fall back to a wider search for those points.
    far = np.atleast_2d(dist_mid)[:, -1] if k > 1 else dist_mid
    need = far < best + 0.5 * float(seg_len.max()) if len(mid) > k else np.zeros(len(best), bool)
    if np.any(need):
        r = best[need] + 0.5 * float(seg_len.max())
        for j, (p, rad) in zip(np.flatnonzero(need), zip(pts[need], r)):
            cand = np.asarray(tree.query_ball_point(p, rad), int)
            if len(cand) == 0:
                continue
            A1, B1 = a[cand], b[cand]
            AB1 = B1 - A1
            t1 = np.clip(np.einsum("kc,kc->k", p - A1, AB1) / np.maximum(np.einsum("kc,kc->k", AB1, AB1), 1e-300), 0, 1)
            c1 = A1 + t1[:, None] * AB1
            best[j] = min(best[j], float(np.min(np.hypot(*(p - c1).T))))
    return best


def cross_track_m(path: Path2D, t_s, north_m, east_m) -> np.ndarray:
    """Distance (m) from each (north, east) at time t to the nearest point of the curve."""
    t_s, north_m, east_m = (np.asarray(a, float) for a in (t_s, north_m, east_m))
    x, y = path.frame.to_path(north_m, east_m, t_s)
    lines = _curve_polylines_path_frame(path, _box_around(x, y, path))
    return _distance_to_polylines(x, y, lines)


def cross_track_by_run(log) -> dict[str, np.ndarray]:
    """Cross-track error (m) at every state sample of every run of a FlightLog."""
    from uavguide.paths.spec import path_from_spec

    path = path_from_spec(log.path)
    out = {}
    for run in log.runs:
        st = run.channels["state"]
        out[run.name] = cross_track_m(path, st["t_s"], st["north_m"], st["east_m"])
    return out


def curve_polyline_ne(path: Path2D, t_s: float, bounds_ne: tuple[float, float, float, float]) -> list[np.ndarray]:
    """Polylines (N, 2) of (north_m, east_m) of the curve at time t_s, covering bounds_ne."""
    nmin, nmax, emin, emax = bounds_ne
    cn = np.array([nmin, nmin, nmax, nmax])
    ce = np.array([emin, emax, emin, emax])
    x, y = path.frame.to_path(cn, ce, t_s)
    box = (float(x.min()), float(x.max()), float(y.min()), float(y.max()))
    out = []
    for ln in _curve_polylines_path_frame(path, box):
        n, e = path.frame.to_world(ln[:, 0], ln[:, 1], t_s)
        out.append(np.column_stack([n, e]))
    return out


def rms(a: np.ndarray) -> float:
    a = np.asarray(a, float)
    return float(math.sqrt(np.mean(a * a))) if a.size else float("nan")

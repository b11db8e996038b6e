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


def _nearest_on_polylines(pts: np.ndarray, lines: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """(distance, nearest point) from each row of ``pts`` (N, D) to polylines (K_i, D), any D."""
    from scipy.spatial import cKDTree

    if not lines:
        return np.full(len(pts), np.inf), np.full(pts.shape, np.nan)
    a = np.concatenate([ln[:-1] for ln in lines])
    b = np.concatenate([ln[1:] for ln in lines])
    mid = 0.5 * (a + b)
    half = 0.5 * float(np.max(np.linalg.norm(b - a, axis=1)))
    tree = cKDTree(mid)

    def best_of(p, cand):
        A, AB = a[cand], b[cand] - a[cand]
        t = np.clip(np.einsum("kc,kc->k", p - A, AB) / np.maximum(np.einsum("kc,kc->k", AB, AB), 1e-300), 0, 1)
        c = A + t[:, None] * AB
        d = np.linalg.norm(p - c, axis=1)
        j = int(np.argmin(d))
        return d[j], c[j]

    k = min(8, len(mid))
    dist_mid, idx = tree.query(pts, k=k)
    idx = np.asarray(idx).reshape(len(pts), -1)
    dist_mid = np.asarray(dist_mid).reshape(len(pts), -1)
    A, B = a[idx], b[idx]                                          # (N, k, D)
    AB = B - A
    t = np.clip(np.einsum("nkc,nkc->nk", pts[:, None, :] - A, AB)
                / np.maximum(np.einsum("nkc,nkc->nk", AB, AB), 1e-300), 0.0, 1.0)
    closest = A + t[..., None] * AB
    d = np.linalg.norm(pts[:, None, :] - closest, axis=2)
    j = np.argmin(d, axis=1)
    best = d[np.arange(len(pts)), j]
    near = closest[np.arange(len(pts)), j]
    # exactness guard: a segment whose midpoint lies beyond the k-th neighbour can still be
    # nearer by up to half the longest segment; search a ball for those points.
    if len(mid) > k:
        for i in np.flatnonzero(dist_mid[:, -1] < best + half):
            cand = np.asarray(tree.query_ball_point(pts[i], best[i] + half), int)
            if len(cand):
                di, ci = best_of(pts[i], cand)
                if di < best[i]:
                    best[i], near[i] = di, ci
    return best, near


def _distance_to_polylines(px: np.ndarray, py: np.ndarray, lines: list[np.ndarray]) -> np.ndarray:
    return _nearest_on_polylines(np.column_stack([px, py]), lines)[0]


def cross_track_3d(segments_ned_m, north_m, east_m, down_m):
    """3-D cross-track error to a path given as polylines of [n, e, d] points.

    Returns (distance_m, lateral_m, vertical_m): the Euclidean distance to the nearest
    point of the path, and that offset split into its horizontal length and its
    vertical part (positive when the aircraft is above the path).
    """
    lines = [np.asarray(seg, float) for seg in segments_ned_m if len(seg) >= 2]
    pts = np.column_stack([np.asarray(north_m, float), np.asarray(east_m, float), np.asarray(down_m, float)])
    dist, near = _nearest_on_polylines(pts, lines)
    off = pts - near
    return dist, np.hypot(off[:, 0], off[:, 1]), -off[:, 2]


def cross_track_m(path: Path2D, t_s, north_m, east_m) -> np.ndarray:
    """Distance (m) from each (north, east) at time t to the nearest point of the curve."""
    t_s, north_m, east_m = (np.asarray(a, float) for a in (t_s, north_m, east_m))
    x, y = path.frame.to_path(north_m, east_m, t_s)
    lines = _curve_polylines_path_frame(path, _box_around(x, y, path))
    return _distance_to_polylines(x, y, lines)


PATH_TYPES_3D = ("primitives", "waypoints", "parametric")


def is_3d(path_spec: dict) -> bool:
    return path_spec.get("type") in PATH_TYPES_3D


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
        segs = geometry.get(run.name) or next(iter(geometry.values()), [])
        out[run.name] = cross_track_3d(segs, st["north_m"], st["east_m"], st["down_m"])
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

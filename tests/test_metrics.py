"""The cross-track metric against independent geometry.

Points on every shipped path are built from parametrisations written here (not from phi
and not from the metric's own polylines), offsets along the unit normal are checked to be
at the stated distance by a dense sampling of the same parametrisation, and flights
spanning 60 s, 300 s and 1200 s at 11.5 m/s must all be measured exactly (< 1 mm).
"""

import math
import time

import numpy as np
import pytest
from scipy.spatial import cKDTree

from uavguide import metrics
from uavguide.guidance.base import law_geometry_ned
from uavguide.mission.loader import load_mission
from uavguide.paths.primitives3d import Line3D
from uavguide.paths.spec import path_from_spec
from uavguide.sim.build import build_law

AIRSPEED_M_S = 11.5
SPANS_S = (60, 300, 1200)
TOL_M = 1e-3
MISSIONS_2D = ("line_wind", "circle_wind", "ellipse_wind", "expression_wind", "figure8_wind",
               "seed000_sinusoid", "seed000_cassini_moving")
MISSIONS_3D = ("hgvf_figure8_jsbsim", "hgvf_helix_jsbsim", "hgvf_holding_jsbsim", "hgvf_line_jsbsim",
               "hgvf_spath_jsbsim", "hgvf_s1_line", "hgvf_s2_figure8", "hgvf_s3_holding", "hgvf_s4_spath",
               "pgvf_ellipse3d_jsbsim", "pgvf_figure8_jsbsim", "pgvf_trefoil_reduced")


# ------------------------------------------------------------------------------------------
# independent parametrisations of the 2-D curves, in the path frame
# ------------------------------------------------------------------------------------------
def _numeric(xy, h):
    """(x, y, x', y', x'', y'') of a parametrisation xy(t) by central differences."""
    def f(t):
        x, y = xy(t)
        xp, yp = xy(t + h)
        xm, ym = xy(t - h)
        xp2, yp2 = xy(t + 2 * h)
        xm2, ym2 = xy(t - 2 * h)
        return (x, y, (8 * (xp - xm) - (xp2 - xm2)) / (12 * h), (8 * (yp - ym) - (yp2 - ym2)) / (12 * h),
                (xp - 2 * x + xm) / h ** 2, (yp - 2 * y + ym) / h ** 2)
    return f


def parametrisation(spec):
    """f(t) -> (x, y, x', y', x'', y''), and the period of t (None: unbounded curve)."""
    kind = spec["type"]
    if kind == "line":
        x0, y0 = spec.get("point_m", (0.0, 0.0))
        a = math.radians(spec.get("angle_deg", 0.0))
        c, s = math.cos(a), math.sin(a)
        return (lambda t: (x0 + c * t, y0 + s * t, c + 0 * t, s + 0 * t, 0 * t, 0 * t)), None
    if kind == "circle":
        (cx, cy), r = spec["center_m"], spec["radius_m"]
        return (lambda t: (cx + r * np.cos(t), cy + r * np.sin(t), -r * np.sin(t), r * np.cos(t),
                           -r * np.cos(t), -r * np.sin(t))), 2 * math.pi
    if kind == "ellipse":
        (cx, cy), a, b = spec["center_m"], spec["semi_major_m"], spec["semi_minor_m"]
        rot = math.radians(spec.get("rotation_deg", 0.0))
        c, s = math.cos(rot), math.sin(rot)

        def f(t):
            u, v, du, dv = a * np.cos(t), b * np.sin(t), -a * np.sin(t), b * np.cos(t)
            return (cx + c * u - s * v, cy + s * u + c * v, c * du - s * dv, s * du + c * dv,
                    -(c * u - s * v), -(s * u + c * v))
        return f, 2 * math.pi
    if kind == "sinusoid":                    # x = A sin(omega y)
        amp, w = spec["amplitude_m"], spec["omega_rad_m"]
        return (lambda t: (amp * np.sin(w * t), t, amp * w * np.cos(w * t), 1 + 0 * t,
                           -amp * w * w * np.sin(w * t), 0 * t)), None
    if kind == "figure8":                     # lemniscate of Gerono: (L sin t, W sin 2t)
        L, W = spec["half_length_m"], spec["half_width_m"]
        return _numeric(lambda t: (L * np.sin(t), W * np.sin(2 * t)), 1e-4), 2 * math.pi
    if kind == "cassini":                     # polar form, one loop for a > c
        a, c = spec["a_m"], spec["c_m"]

        def xy(t):
            c2 = np.cos(2 * t)
            r = np.sqrt(c * c * c2 + np.sqrt(c ** 4 * c2 * c2 - c ** 4 + a ** 4))
            return r * np.cos(t), r * np.sin(t)
        return _numeric(xy, 1e-4), 2 * math.pi
    if kind == "expression":                  # the shipped superellipse 25((x/100)^4 + (y/100)^4 - 1)
        assert spec["expression"].replace(" ", "") == "25*((x/100)**4+(y/100)**4-1)"

        def xy(t):
            r = 100.0 / (np.cos(t) ** 4 + np.sin(t) ** 4) ** 0.25
            return r * np.cos(t), r * np.sin(t)
        return _numeric(xy, 1e-4), 2 * math.pi
    raise AssertionError(kind)


def _frame(f, t):
    x, y, dx, dy, ddx, ddy = f(t)
    speed = np.hypot(dx, dy)
    rho = speed ** 3 / np.maximum(np.abs(dx * ddy - dy * ddx), 1e-300)
    return x, y, -dy / speed, dx / speed, rho


def _dense_tree(f, period, lo=None, hi=None, n=1_000_001):
    t = np.linspace(0.0, period, n) if period else np.linspace(lo, hi, n)
    x, y = f(t)[:2]
    return cKDTree(np.column_stack([x, y]))


def _on_and_offset_points(name, span_m, rng, n=1500):
    """(path, path-frame points on the curve, offset points, their offsets, filler points)."""
    spec = load_mission(name).path_spec()
    path = path_from_spec(spec)
    f, period = parametrisation(spec)
    if period is None:                        # unbounded: spread along the span
        t = rng.uniform(-span_m / 2, span_m / 2, n)
    else:
        t = rng.uniform(0.0, period, n)
        t[:4] = (0.0, 0.5 * math.pi, math.pi, 1.5 * math.pi)   # incl. the figure-8 crossing
    x, y, nx, ny, rho = _frame(f, t)
    scale = 1.0 if spec["type"] == "cassini" else 100.0
    d = np.minimum(0.5 * rho, rng.uniform(0.001, 0.3, n) * scale) * rng.choice([-1.0, 1.0], n)
    ox, oy = x + d * nx, y + d * ny
    # an offset is at distance |d| only if no other part of the curve is nearer (dense check)
    tree = _dense_tree(f, period, t.min() - 500, t.max() + 500)
    valid = tree.query(np.column_stack([ox, oy]))[0] >= np.abs(d) - 1e-6
    assert valid.mean() > 0.8
    # a flight of that span: a straight leg away from the curve
    s = np.linspace(0.0, 1.0, 500)
    fx, fy = x[0] + 0.7 * span_m * s, y[0] + 0.7 * span_m * s
    return path, (x, y), (ox[valid], oy[valid], d[valid]), (fx, fy), (f, period)


def _measure(path, xs, ys, duration_s, rng):
    """Cross-track of path-frame points placed at random times of a flight (a moving frame
    carries them along)."""
    t = rng.uniform(0.0, duration_s, len(xs))
    north, east = path.frame.to_world(xs, ys, t)
    return metrics.cross_track_m(path, t, north, east)


@pytest.mark.parametrize("duration_s", SPANS_S)
@pytest.mark.parametrize("name", MISSIONS_2D)
def test_2d_points_on_the_path_and_offsets_along_the_normal(name, duration_s):
    rng = np.random.default_rng(7)
    path, (x, y), (ox, oy, d), (fx, fy), _ = _on_and_offset_points(name, AIRSPEED_M_S * duration_s, rng)
    xs, ys = np.concatenate([x, ox, fx]), np.concatenate([y, oy, fy])
    xt = _measure(path, xs, ys, duration_s, rng)
    on, off = xt[:len(x)], xt[len(x):len(x) + len(ox)]
    assert np.all(np.isfinite(xt))
    assert np.max(on) < TOL_M
    assert np.max(np.abs(off - np.abs(d))) < TOL_M
    # in fact exact to rounding
    assert np.max(on) < 1e-8 and np.max(np.abs(off - np.abs(d))) < 1e-8


@pytest.mark.parametrize("name", MISSIONS_2D)
def test_2d_random_points_match_a_dense_independent_projection(name):
    """Anywhere around the curve (near the medial axis too): dense samples of the
    parametrisation, refined by Newton on the parameter."""
    rng = np.random.default_rng(3)
    spec = load_mission(name).path_spec()
    path = path_from_spec(spec)
    f, period = parametrisation(spec)
    scale = 1.6 if spec["type"] == "cassini" else 220.0
    px, py = rng.uniform(-scale, scale, (2, 3000))
    if spec["type"] == "sinusoid":
        px, py = rng.uniform(-120, 120, 3000), rng.uniform(-600, 600, 3000)
    lo, hi = -1500.0, 1500.0
    tgrid = np.linspace(0.0, period, 400_001) if period else np.linspace(lo, hi, 400_001)
    gx, gy = f(tgrid)[:2]
    dd, idx = cKDTree(np.column_stack([gx, gy])).query(np.column_stack([px, py]), k=6)
    ref = dd[:, 0].copy()
    for j in range(idx.shape[1]):
        u = tgrid[idx[:, j]]
        for _ in range(25):
            x, y, dx, dy, ddx, ddy = f(u)
            g = (x - px) * dx + (y - py) * dy
            h = dx * dx + dy * dy + (x - px) * ddx + (y - py) * ddy
            u = u - np.where(h > 0, g / np.where(h > 0, h, 1.0), 0.0)
        x, y = f(u)[:2]
        ref = np.minimum(ref, np.hypot(x - px, y - py))
    xt = _measure(path, px, py, 60.0, rng)
    assert np.max(np.abs(xt - ref)) < 1e-6


def test_a_curve_far_outside_the_flight_is_found_and_measured_exactly():
    """A short flight 2 km from a line: the search box grows until it holds the nearest point."""
    path = path_from_spec({"type": "line", "point_m": [0, 0], "angle_deg": 30})
    rng = np.random.default_rng(1)
    n, e = rng.uniform(-50, 50, 600), 2000.0 + rng.uniform(-50, 50, 600)
    exact = np.abs(-n * math.sin(math.radians(30)) + e * math.cos(math.radians(30)))
    xt = metrics.cross_track_m(path, np.zeros_like(n), n, e)
    assert np.max(np.abs(xt - exact)) < 1e-8


def test_a_small_feature_near_the_track_of_a_long_flight_is_kept():
    """A 15 m circle (an expression, so without an extent hint) under a 1200 s straight flight:
    far smaller than a cell of a grid spanning the flight; measured exactly all along."""
    path = path_from_spec({"type": "expression", "expression": "((x - 3000)**2 + (y - 20)**2 - 225)/30"})
    t = np.arange(0.0, 1200.0, 1 / 60)
    n, e = -5000.0 + AIRSPEED_M_S * t, np.full_like(t, 5.0)
    exact = np.abs(np.hypot(n - 3000.0, e - 20.0) - 15.0)
    xt = metrics.cross_track_m(path, t, n, e)
    assert np.max(np.abs(xt - exact)) < 1e-9


def test_the_moving_frame_is_followed():
    """seed000_cassini_moving: a point fixed in the world is on the curve only at the instant
    the frame carries the curve through it."""
    path = path_from_spec(load_mission("seed000_cassini_moving").path_spec())
    f, _ = parametrisation(load_mission("seed000_cassini_moving").path_spec())
    x, y = f(np.array([0.3]))[:2]
    n0, e0 = path.frame.to_world(x, y, 10.0)
    t = np.array([10.0, 10.0 + 0.05 / 0.2])            # the frame moves 0.2 m/s east
    xt = metrics.cross_track_m(path, t, np.repeat(n0, 2), np.repeat(e0, 2))
    assert xt[0] < 1e-9
    assert 0.0 < xt[1] <= 0.05 + 1e-12


def test_2d_cost_is_linear_in_the_number_of_samples():
    """A weaving flight along the sinusoid, 300 s and 1200 s at 60 Hz (4x the samples and
    4x the curve): the time grows about 4x (< 6x: generous on a shared machine)."""
    path = path_from_spec(load_mission("seed000_sinusoid").path_spec())

    def flight(duration_s):
        t = np.arange(int(60 * duration_s)) / 60.0
        y = AIRSPEED_M_S * t
        x = 50.0 * np.sin(0.0251 * y) + 3.0 * np.sin(0.2 * t) + 0.5 * np.sin(1.3 * t)
        n, e = path.frame.to_world(x, y, t)
        return t, n, e

    def best_time(args, repeats=3):
        out = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            xt = metrics.cross_track_m(path, *args)
            out.append(time.perf_counter() - t0)
        assert np.all(np.isfinite(xt)) and np.max(xt) < 4.0
        return min(out)

    short, long_ = flight(300.0), flight(1200.0)
    best_time(flight(10.0), 1)                              # imports, caches
    assert best_time(long_) < 6.0 * best_time(short)


# ------------------------------------------------------------------------------------------
# 3-D: through law_geometry_ned, as the flight log stores the path
# ------------------------------------------------------------------------------------------
def _primitive_points(p, s):
    """Points, two unit normals and the radius of curvature at arc lengths s of a primitive,
    from its parameters (independent formulas)."""
    if isinstance(p, Line3D):
        u = np.array([math.cos(p.course_rad) * math.cos(p.flight_path_rad),
                      math.sin(p.course_rad) * math.cos(p.flight_path_rad), -math.sin(p.flight_path_rad)])
        pts = p.start_ned_m + s[:, None] * u
        n1 = np.array([-math.sin(p.course_rad), math.cos(p.course_rad), 0.0])
        n2 = np.cross(u, n1)
        return pts, np.tile(n1, (len(s), 1)), np.tile(n2, (len(s), 1)), np.full(len(s), np.inf)
    r, g = p.radius_m, p.flight_path_rad
    turn = s * math.cos(g) / r
    ang = p.start_angle_rad + p.direction * turn
    cn, ce = p.center_ne_m
    pts = np.column_stack([cn + r * np.cos(ang), ce + r * np.sin(ang), p.start_down_m - r * math.tan(g) * turn])
    tangent = np.column_stack([-p.direction * np.sin(ang) * math.cos(g), p.direction * np.cos(ang) * math.cos(g),
                               np.full(len(s), -math.sin(g))])
    n1 = np.column_stack([-np.cos(ang), -np.sin(ang), 0 * ang])       # towards the axis
    return pts, n1, np.cross(tangent, n1), np.full(len(s), r / math.cos(g) ** 2)


def _parametric_points(spec, w):
    """The shipped parametric curves from the formulas of their documentation."""
    cn, ce, cd = spec["center_ned_m"]
    rot = math.radians(spec.get("rotation_deg", 0.0))
    amp = spec.get("altitude_amplitude_m", 0.0)
    if spec["type"] == "ellipse3d":
        x, y, alt = spec["a_m"] * np.cos(w), spec["b_m"] * np.sin(w), amp * np.sin(w)
    elif spec["type"] == "figure8_3d":
        x, y, alt = spec["half_length_m"] * np.sin(w), spec["half_width_m"] * np.sin(2 * w), amp * np.cos(2 * w)
    elif spec["type"] == "trefoil3d":
        s = spec["scale_m"]
        x, y, alt = s * (np.sin(w) + 2 * np.sin(2 * w)), s * (np.cos(w) - 2 * np.cos(2 * w)), amp * np.sin(3 * w)
    else:
        raise AssertionError(spec["type"])
    c, sn = math.cos(rot), math.sin(rot)
    return np.column_stack([cn + c * x - sn * y, ce + sn * x + c * y, cd - alt])


def _parametric_frames(spec, w, h=1e-5):
    p, pp, pm = (_parametric_points(spec, v) for v in (w, w + h, w - h))
    d1, d2 = (pp - pm) / (2 * h), (pp - 2 * p + pm) / h ** 2
    b = np.cross(d1, d2)
    rho = np.linalg.norm(d1, axis=1) ** 3 / np.linalg.norm(b, axis=1)
    b /= np.linalg.norm(b, axis=1)[:, None]
    n1 = np.cross(b, d1 / np.linalg.norm(d1, axis=1)[:, None])
    return p, n1, b, rho


def _path_3d(name, rng, n=2000):
    """(stored polylines, on-path points, two normals, radius of curvature, dense samples)."""
    m = load_mission(name)
    initial = next(iter(m.initial_states_map().values()))
    law = build_law(m, 0.0, initial)
    geometry = law_geometry_ned(law)
    if m.guidance.law == "hgvf":
        prims = [p for p in law.primitives if p.length_m > 0]
        lengths = np.array([p.length_m for p in prims])
        which = rng.choice(len(prims), n, p=lengths / lengths.sum())
        pts, n1, n2, rho = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(n)
        for i in np.unique(which):
            sel = which == i
            s = rng.uniform(0.0, prims[i].length_m, sel.sum())
            s[:2] = (0.0, prims[i].length_m)                        # the joints too
            pts[sel], n1[sel], n2[sel], rho[sel] = _primitive_points(prims[i], s)
        dense = np.vstack([_primitive_points(p, np.linspace(0, p.length_m, int(p.length_m / 0.02) + 2))[0]
                           for p in prims])
    else:
        spec = dict(m.path.curve) if not hasattr(m.path.curve, "model_dump") else m.path.curve.model_dump()
        pts, n1, n2, rho = _parametric_frames(spec, rng.uniform(0.0, 2 * math.pi, n))
        dense = _parametric_points(spec, np.linspace(0.0, 2 * math.pi, 1_000_000))
    return geometry, pts, n1, n2, rho, dense


@pytest.mark.parametrize("name", MISSIONS_3D)
def test_3d_points_on_the_path_and_offsets_along_a_normal(name):
    rng = np.random.default_rng(11)
    geometry, pts, n1, n2, rho, dense = _path_3d(name, rng)
    ang = rng.uniform(0.0, 2 * math.pi, len(pts))
    normal = np.cos(ang)[:, None] * n1 + np.sin(ang)[:, None] * n2
    d = np.minimum(0.5 * rho, rng.uniform(0.01, 20.0, len(pts)))
    off = pts + d[:, None] * normal
    valid = cKDTree(dense).query(off)[0] >= d - 1e-6                 # nothing else nearer
    assert valid.mean() > 0.8
    q = np.vstack([pts, off[valid]])
    dist, lateral, vertical = metrics.cross_track_3d(geometry, q[:, 0], q[:, 1], q[:, 2])
    on, offd = dist[:len(pts)], dist[len(pts):]
    assert np.max(on) < TOL_M and np.max(np.abs(offd - d[valid])) < TOL_M
    # measured: about 1e-6 m (the stored rounding), well below 1 mm
    assert np.max(on) < 1e-5 and np.max(np.abs(offd - d[valid])) < 1e-5
    # the split: horizontal length and height above the path recompose the distance
    assert np.allclose(np.hypot(lateral, vertical), dist, atol=1e-9)
    vert_expected = -(d[valid] * normal[valid][:, 2])               # up = -down
    assert np.max(np.abs(vertical[len(pts):] - vert_expected)) < 1e-5


def test_3d_geometry_is_exact_points_of_the_path():
    """What the log stores: vertices on the path (to the 1e-6 m rounding), about 1 m apart."""
    rng = np.random.default_rng(5)
    for name in ("hgvf_helix_jsbsim", "pgvf_trefoil_reduced", "hgvf_s3_holding"):
        geometry, _, _, _, _, dense = _path_3d(name, rng, n=10)
        verts = np.vstack([np.asarray(s, float) for s in geometry])
        assert cKDTree(dense).query(verts)[0].max() < 0.02     # dense spacing <= 0.02 m
        chords = np.concatenate([np.linalg.norm(np.diff(np.asarray(s, float), axis=0), axis=1) for s in geometry])
        assert chords.max() <= 2.0 and all(len(s) <= 2000 for s in geometry)
        assert np.all(np.round(verts, 6) == verts)


def test_3d_old_logs_with_mm_rounding_and_repeated_end_points_still_measure():
    m = load_mission("hgvf_holding_jsbsim")
    law = build_law(m, 0.0, next(iter(m.initial_states_map().values())))
    old = [np.round(s[::2], 3).tolist() + [np.round(s[-1], 3).tolist()] for s in law.segment_polylines(1.0)]
    p = _primitive_points(law.primitives[1], np.array([50.0, 100.0]))[0]
    dist = metrics.cross_track_3d(old, p[:, 0], p[:, 1], p[:, 2])[0]
    assert np.max(dist) < 2e-3


def test_3d_cost_is_linear_in_the_number_of_samples():
    m = load_mission("hgvf_holding_jsbsim")
    geometry = law_geometry_ned(build_law(m, 0.0, next(iter(m.initial_states_map().values()))))
    verts = np.vstack([np.asarray(s, float) for s in geometry])
    rng = np.random.default_rng(2)

    def best_time(n, repeats=3):
        q = verts[rng.integers(0, len(verts), n)] + rng.normal(0.0, 2.0, (n, 3))
        out = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            metrics.cross_track_3d(geometry, q[:, 0], q[:, 1], q[:, 2])
            out.append(time.perf_counter() - t0)
        return min(out)

    best_time(100, 1)
    assert best_time(72_000) < 6.0 * best_time(18_000)

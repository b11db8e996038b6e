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
from uavguide.laws import build_law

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
    # in fact exact to rounding: measured at most 1.3e-12 m (1200 s of the line), a floor here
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
    assert np.max(np.abs(xt - ref)) < 1e-8         # measured at most 1.0e-13 m: a floor
    if spec["type"] in metrics.CLOSED_FORM_KINDS:  # cross_track_m took the closed form: the numeric too
        t = np.zeros_like(px)
        north, east = path.frame.to_world(px, py, t)
        assert np.max(np.abs(metrics.cross_track_numeric_m(path, t, north, east) - ref)) < 1e-8


def test_a_curve_far_outside_the_flight_is_found_and_measured_exactly():
    """A short flight 2 km from a line: the search box grows until it holds the nearest point."""
    path = path_from_spec({"type": "line", "point_m": [0, 0], "angle_deg": 30})
    rng = np.random.default_rng(1)
    n, e = rng.uniform(-50, 50, 600), 2000.0 + rng.uniform(-50, 50, 600)
    exact = np.abs(-n * math.sin(math.radians(30)) + e * math.cos(math.radians(30)))
    xt = metrics.cross_track_m(path, np.zeros_like(n), n, e)
    assert np.max(np.abs(xt - exact)) < 1e-8       # measured 4.5e-13 m: a floor


def test_a_small_feature_near_the_track_of_a_long_flight_is_kept():
    """A 15 m circle (an expression, so without an extent hint) under a 1200 s straight flight:
    far smaller than a cell of a grid spanning the flight; measured exactly all along."""
    path = path_from_spec({"type": "expression", "expression": "((x - 3000)**2 + (y - 20)**2 - 225)/30"})
    t = np.arange(0.0, 1200.0, 1 / 60)
    n, e = -5000.0 + AIRSPEED_M_S * t, np.full_like(t, 5.0)
    exact = np.abs(np.hypot(n - 3000.0, e - 20.0) - 15.0)
    xt = metrics.cross_track_m(path, t, n, e)
    assert np.max(np.abs(xt - exact)) < 1e-9       # measured 1.8e-12 m: a floor


def test_the_moving_frame_is_followed():
    """seed000_cassini_moving: a point fixed in the world is on the curve only at the instant
    the frame carries the curve through it; 0.25 s later (the frame has moved 0.05 m) it is at
    the distance a dense sampling of the parametrisation gives for its new path-frame place."""
    path = path_from_spec(load_mission("seed000_cassini_moving").path_spec())
    f, period = parametrisation(load_mission("seed000_cassini_moving").path_spec())
    x, y = f(np.array([0.3]))[:2]
    n0, e0 = path.frame.to_world(x, y, 10.0)
    t = np.array([10.0, 10.0 + 0.05 / 0.2])            # the frame moves 0.2 m/s (west)
    xt = metrics.cross_track_m(path, t, np.repeat(n0, 2), np.repeat(e0, 2))
    assert xt[0] < 1e-9                                  # measured 5.6e-17 m
    px, py = path.frame.to_path(n0, e0, t[1])
    exact = _dense_tree(f, period).query(np.column_stack([px, py]))[0][0]   # samples ~7 um apart
    assert 0.03 < exact < 0.05
    assert xt[1] == pytest.approx(exact, abs=1e-8)     # measured 2e-10 m (the sampling)


def test_2d_cost_is_linear_in_the_number_of_samples():
    """A weaving flight along the sinusoid, 300 s and 1200 s at 60 Hz (4x the samples and
    4x the curve): the time grows about 4x (< 8x; a quadratic cost would be 16x)."""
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
            xt = metrics.cross_track_numeric_m(path, *args)      # (cross_track_m has a closed form)
            out.append(time.perf_counter() - t0)
        assert np.all(np.isfinite(xt)) and np.max(xt) < 4.0
        return min(out)

    short, long_ = flight(300.0), flight(1200.0)
    best_time(flight(10.0), 1)                              # imports, caches
    # interleaved, best of 5 each: a busy machine slows both alike; quadratic cost would be 16x
    pairs = [(best_time(short, 1), best_time(long_, 1)) for _ in range(5)]
    assert min(b for _, b in pairs) < 8.0 * min(a for a, _ in pairs)


# ------------------------------------------------------------------------------------------
# closed forms, two-sided: a metric scaled by 0.7, or returning zeros, must fail
# ------------------------------------------------------------------------------------------
def _assert_matches(measured, exact, tol):
    """|measured - exact| < tol everywhere, on distances spread well above tol (so that a
    metric off by a factor, or one returning zeros, is caught by the same check)."""
    assert np.all(np.isfinite(measured))
    assert np.median(exact) > 1e4 * tol and np.max(exact) > 10.0
    assert np.max(np.abs(measured - exact)) < tol
    assert np.max(np.abs(0.7 * measured - exact)) > 1e3 * tol     # the check is discriminating


def test_2d_line_is_the_distance_to_a_line():
    """|(p - p0) x u| for the line through p0 = (12, -7) along 37 deg."""
    path = path_from_spec({"type": "line", "point_m": [12, -7], "angle_deg": 37})
    rng = np.random.default_rng(21)
    n, e = rng.uniform(-300, 300, (2, 2000))
    a = math.radians(37)
    exact = np.abs((n - 12.0) * math.sin(a) - (e + 7.0) * math.cos(a))
    _assert_matches(metrics.cross_track_m(path, np.zeros_like(n), n, e), exact, 1e-8)   # measured 5.7e-14 m


def test_2d_circle_is_the_radial_distance():
    """| |p - c| - R | for the 80 m circle about (30, -40), points inside and outside."""
    path = path_from_spec({"type": "circle", "center_m": [30, -40], "radius_m": 80})
    rng = np.random.default_rng(22)
    rad, ang = rng.uniform(2.0, 250.0, 2000), rng.uniform(0.0, 2 * math.pi, 2000)
    n, e = 30.0 + rad * np.cos(ang), -40.0 + rad * np.sin(ang)
    exact = np.abs(np.hypot(n - 30.0, e + 40.0) - 80.0)
    _assert_matches(metrics.cross_track_m(path, np.zeros_like(n), n, e), exact, 1e-8)   # measured 2.8e-14 m


def test_2d_ellipse_matches_a_brute_force_dense_sampling():
    """A rotated 100 x 40 m ellipse: the nearest of 2 million points of its parametrisation
    (c + R(theta) (a cos t, b sin t), 0.24 mm apart), refined by Newton steps on t, inside
    (near the medial axis too) and outside."""
    cn, ce, a, b, rot = 10.0, 20.0, 100.0, 40.0, math.radians(25)
    path = path_from_spec({"type": "ellipse", "center_m": [cn, ce], "semi_major_m": a, "semi_minor_m": b,
                           "rotation_deg": 25})
    rng = np.random.default_rng(23)
    n, e = cn + rng.uniform(-250, 250, 2000), ce + rng.uniform(-250, 250, 2000)
    qx = math.cos(rot) * (n - cn) + math.sin(rot) * (e - ce)          # in the ellipse's axes
    qy = -math.sin(rot) * (n - cn) + math.cos(rot) * (e - ce)
    grid = np.linspace(0.0, 2 * math.pi, 2_000_001)
    t = grid[cKDTree(np.column_stack([a * np.cos(grid), b * np.sin(grid)])).query(np.column_stack([qx, qy]))[1]]
    for _ in range(8):                     # g(t) = (x(t) - q) . x'(t) = 0
        g = (a * np.cos(t) - qx) * (-a * np.sin(t)) + (b * np.sin(t) - qy) * (b * np.cos(t))
        h = (a * a * np.sin(t) ** 2 - (a * np.cos(t) - qx) * a * np.cos(t)
             + b * b * np.cos(t) ** 2 - (b * np.sin(t) - qy) * b * np.sin(t))
        t = t - np.where(h > 0, g / np.where(h > 0, h, 1.0), 0.0)
    exact = np.hypot(a * np.cos(t) - qx, b * np.sin(t) - qy)
    _assert_matches(metrics.cross_track_m(path, np.zeros_like(n), n, e), exact, 1e-8)   # measured 8.5e-14 m


SINUSOIDS = ((50.0, 0.0251), (5.0, 0.2), (100.0, 0.001), (1.0, 3.0), (-20.0, -0.05), (50.0, 0.2008))


@pytest.mark.parametrize("amp_m, omega_rad_m", SINUSOIDS)
def test_2d_sinusoid_closed_form_is_the_numeric_metric(amp_m, omega_rad_m):
    """The sinusoid's 1-D minimisation (metrics.sinusoid_distance_m) against the numeric method,
    for the seed's sinusoid and steep, flat, mirrored and fine ones: points far on both sides
    (where the nearest point is beside a crest, not across), near the curve and on it; and at
    the crests' centres of curvature, where the distance is the radius of curvature
    1 / (|A| omega^2) (every case here has it below |A|, inside the band), which the numeric
    method reaches only to its 2 CHORD_TOL_M bound."""
    from uavguide.paths.implicit2d import Sinusoid
    from uavguide.paths.spec import Path2D

    curve = Sinusoid(amp_m, omega_rad_m)
    path = Path2D(curve, path_from_spec({"type": "line"}).frame, 1, 0.0)
    rng = np.random.default_rng(11)
    wave = 2 * math.pi / abs(omega_rad_m)
    s = rng.uniform(-wave, wave, 300)
    x = np.concatenate([rng.uniform(-3 * abs(amp_m) - 50, 3 * abs(amp_m) + 50, 3000),
                        amp_m * np.sin(omega_rad_m * s) + rng.normal(0.0, 0.5, s.size),
                        amp_m * np.sin(omega_rad_m * s)])
    y = np.concatenate([rng.uniform(-2 * wave, 2 * wave, 3000), s, s])
    got = metrics.sinusoid_distance_m(curve, x, y)
    want = metrics.cross_track_numeric_m(path, np.zeros_like(x), x, y)
    assert np.max(np.abs(got - want)) < 1e-9           # measured 1e-12 m: the numeric method's floor
    assert np.max(got[-s.size:]) < 1e-9                  # on the curve
    radius = 1.0 / (abs(amp_m) * omega_rad_m ** 2)
    crest = (math.pi / 2 + math.pi * np.arange(-3, 4)) / omega_rad_m
    top = amp_m * np.sin(omega_rad_m * crest)            # +-A
    centre = metrics.sinusoid_distance_m(curve, top - np.sign(top) * radius, crest)
    np.testing.assert_allclose(centre, radius, rtol=1e-12, atol=0)
    assert metrics.sinusoid_distance_m(curve, np.array(3.0), np.array(0.0)).shape == ()


def test_2d_sinusoid_cross_track_is_the_closed_form():
    """cross_track_m takes the sinusoid's closed form: the same numbers, without the KD-tree."""
    path = path_from_spec(load_mission("seed000_sinusoid").path_spec())
    rng = np.random.default_rng(5)
    t = np.linspace(0.0, 300.0, 5000)
    n, e = rng.uniform(-100, 3000, t.size), rng.uniform(-100, 250, t.size)
    x, y = path.frame.to_path(n, e, t)
    assert "sinusoid" in metrics.CLOSED_FORM_KINDS
    np.testing.assert_array_equal(metrics.cross_track_m(path, t, n, e), metrics.sinusoid_distance_m(path.curve, x, y))


def _polyline_3d(points):
    """The path as the flight log stores it: vertices about 1 m apart, rounded to 1e-6 m."""
    return [np.round(points, 6)]


def test_3d_line_is_the_distance_to_a_climbing_line():
    """A 400 m line climbing at 6 deg on course 50 deg: distance |(p - a) x u| and its split
    (height above the path = -(down offset) of p - foot; horizontal = the rest), for points
    whose foot is inside the segment."""
    course, gam = math.radians(50), math.radians(6)
    u = np.array([math.cos(course) * math.cos(gam), math.sin(course) * math.cos(gam), -math.sin(gam)])
    start = np.array([100.0, -50.0, -60.0])
    geometry = _polyline_3d(start + np.linspace(0.0, 400.0, 401)[:, None] * u)
    rng = np.random.default_rng(31)
    s = rng.uniform(20.0, 380.0, 2000)
    p = start + s[:, None] * u + rng.uniform(-60, 60, (2000, 3))
    rel = p - start
    foot = start + (rel @ u)[:, None] * u
    exact = np.linalg.norm(np.cross(rel, u), axis=1)
    ok = ((rel @ u) > 1.0) & ((rel @ u) < 399.0)
    dist, lateral, vertical = metrics.cross_track_3d(geometry, p[ok, 0], p[ok, 1], p[ok, 2])
    _assert_matches(dist, exact[ok], 2e-6)                                  # measured 7.7e-7 m
    # the split needs the foot, which a distance minimum fixes only to ~sqrt(error): looser
    assert np.max(np.abs(vertical - (foot[ok, 2] - p[ok, 2]))) < 3e-5       # measured 1.3e-5 m
    assert np.max(np.abs(lateral - np.hypot(*(p[ok, :2] - foot[ok, :2]).T))) < 1e-4   # measured 3.9e-5 m


def test_3d_helix_radial_offsets_are_at_their_radial_distance():
    """Helix c + R (cos t, sin t), down d0 - k t (R 60 m, 10 m per radian): a point at radius
    rho at the height of the helix point of angle t is at distance |rho - R| (the squared
    distance to the point of angle t + s exceeds (rho - R)^2 by 2 rho R (1 - cos s) + k^2 s^2
    >= 0), its foot at the same height; a point on the axis is at distance R."""
    cn, ce, d0, r, k = 40.0, -30.0, -80.0, 60.0, 10.0
    t = np.linspace(0.0, 4 * math.pi, int(4 * math.pi * math.hypot(r, k)) + 1)      # ~1 m apart
    geometry = _polyline_3d(np.column_stack([cn + r * np.cos(t), ce + r * np.sin(t), d0 - k * t]))
    rng = np.random.default_rng(32)
    ang, rho = rng.uniform(0.3, 4 * math.pi - 0.3, 2000), rng.uniform(0.0, 150.0, 2000)
    n, e, d = cn + rho * np.cos(ang), ce + rho * np.sin(ang), d0 - k * ang
    dist, lateral, vertical = metrics.cross_track_3d(geometry, n, e, d)
    _assert_matches(dist, np.abs(rho - r), 2e-6)                            # measured 6.8e-7 m
    assert np.max(np.abs(lateral - np.abs(rho - r))) < 2e-6                 # measured 6.8e-7 m
    # the foot (hence the vertical part) is only weakly fixed near the axis, where every
    # point of a turn is almost as near: checked away from it
    assert np.max(np.abs(vertical[rho > 20.0])) < 5e-5                      # measured 2.0e-5 m
    axis = metrics.cross_track_3d(geometry, np.full(50, cn), np.full(50, ce), d0 - k * np.linspace(2, 10, 50))[0]
    assert np.max(np.abs(axis - r)) < 1.5e-6                                # measured 5.8e-7 m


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
    # measured: at most 8.2e-7 m (the stored 1e-6 m rounding), well below 1 mm
    assert np.max(on) < 2e-6 and np.max(np.abs(offd - d[valid])) < 2e-6
    # the split: horizontal length and height above the path recompose the distance
    assert np.allclose(np.hypot(lateral, vertical), dist, atol=1e-9)
    vert_expected = -(d[valid] * normal[valid][:, 2])               # up = -down
    # measured at most 9.5e-6 m (pgvf_ellipse3d_jsbsim): the foot is fixed less well than the distance
    assert np.max(np.abs(vertical[len(pts):] - vert_expected)) < 2e-5


def test_3d_geometry_is_exact_points_of_the_path():
    """What the log stores: vertices on the path (to the 1e-6 m rounding), about 1 m apart."""
    rng = np.random.default_rng(5)
    for name in ("hgvf_helix_jsbsim", "pgvf_trefoil_reduced", "hgvf_s3_holding"):
        geometry, _, _, _, _, dense = _path_3d(name, rng, n=10)
        verts = np.vstack([np.asarray(s, float) for s in geometry])
        assert cKDTree(dense).query(verts)[0].max() < 0.02     # dense spacing <= 0.02 m (measured 0.01)
        chords = np.concatenate([np.linalg.norm(np.diff(np.asarray(s, float), axis=0), axis=1) for s in geometry])
        assert chords.max() <= 2.0 and all(len(s) <= 2000 for s in geometry)
        assert np.all(np.round(verts, 6) == verts)


def test_3d_old_logs_with_mm_rounding_and_repeated_end_points_still_measure():
    m = load_mission("hgvf_holding_jsbsim")
    law = build_law(m, 0.0, next(iter(m.initial_states_map().values())))
    old = [np.round(s[::2], 3).tolist() + [np.round(s[-1], 3).tolist()] for s in law.segment_polylines(1.0)]
    p = _primitive_points(law.primitives[1], np.array([50.0, 100.0]))[0]
    dist = metrics.cross_track_3d(old, p[:, 0], p[:, 1], p[:, 2])[0]
    assert np.max(dist) < 1e-3                     # measured 3.9e-4 m (the mm rounding)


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
    # interleaved, best of 5 each: a busy machine slows both alike; quadratic cost would be 16x
    pairs = [(best_time(18_000, 1), best_time(72_000, 1)) for _ in range(5)]
    assert min(b for _, b in pairs) < 8.0 * min(a for a, _ in pairs)


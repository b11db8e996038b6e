"""uavguide.paths.query against outside truth: closed forms (line, circle, helix) and
brute-force nearest points over dense independent samples of every other path kind."""

import math

import numpy as np
import pytest

from uavguide.errors import PathError
from uavguide.paths.dubins_airplane import plan_waypoints
from uavguide.paths.implicit2d import Expression, MovingFrame
from uavguide.paths.parametric3d import build_parametric
from uavguide.paths.primitives3d import Helix3D, Line3D
from uavguide.paths.query import (
    PathPoint,
    query_for_parametric,
    query_for_path2d,
    query_for_primitives,
)
from uavguide.paths.spec import Path2D, path_from_spec


def _p2d(spec, direction=1, frame=None, alt=50.0):
    p = path_from_spec(dict(spec, direction=direction, altitude_m=alt))
    return Path2D(p.curve, frame or MovingFrame(), direction, alt)


# ------------------------------------------------------------------ closed forms
@pytest.mark.parametrize("direction", [1, -1])
def test_line_closed_form(direction):
    a = math.radians(35.0)
    q = query_for_path2d(_p2d({"type": "line", "point_m": [10, -5], "angle_deg": 35}, direction))
    assert q.length_m is None and not q.closed
    u = (direction * math.cos(a), direction * math.sin(a))           # travel direction
    nrm = (-math.sin(a), math.cos(a))                                 # right of angle a
    for along, off in [(0.0, 0.0), (123.0, 7.5), (-80.0, -40.0)]:
        n, e = 10 + along * u[0] + off * nrm[0], -5 + along * u[1] + off * nrm[1]
        p = q.nearest(n, e, 17.0)
        assert p.distance_m == pytest.approx(abs(off), abs=1e-9)
        assert p.s_m == pytest.approx(along, abs=1e-9)
        assert (p.north_m, p.east_m) == pytest.approx((n - off * nrm[0], e - off * nrm[1]), abs=1e-9)
        assert p.tangent_ned == pytest.approx((u[0], u[1], 0.0), abs=1e-12)
        assert p.curvature_1_m == 0.0 and p.down_m == -50.0
    p = q.at(-1000.0)                                  # lines extrapolate
    assert (p.north_m, p.east_m) == pytest.approx((10 - 1000 * u[0], -5 - 1000 * u[1]), abs=1e-9)
    assert q.ahead(p, 250.0).s_m == pytest.approx(-750.0)


@pytest.mark.parametrize("direction", [1, -1])
def test_circle_closed_form_and_sign(direction):
    # tau = direction * E grad(phi) with grad phi ~ (dx, dy)/R: at the northmost point (dx = R)
    # tau = direction * (0, -1): west for +1, i.e. counter-clockwise seen from above (left
    # turns, curvature -1/R); clockwise (right turns, +1/R) for -1.
    c, R = (3.0, 4.0), 80.0
    q = query_for_path2d(_p2d({"type": "circle", "center_m": list(c), "radius_m": R}, direction))
    assert q.closed and q.length_m == pytest.approx(2 * math.pi * R)
    rng = np.random.default_rng(3)
    for n, e in rng.uniform(-200, 200, (40, 2)):
        p = q.nearest(n, e)
        d = math.hypot(n - c[0], e - c[1])
        bearing = math.atan2(e - c[1], n - c[0])
        foot = (c[0] + R * (n - c[0]) / d, c[1] + R * (e - c[1]) / d)
        assert (p.north_m, p.east_m) == pytest.approx(foot, abs=1e-9)
        assert p.distance_m == pytest.approx(abs(d - R), abs=1e-9)
        assert p.s_m == pytest.approx(R * ((-direction * bearing) % (2 * math.pi)), abs=1e-9)
        # travel sense: +1 counter-clockwise = bearing decreasing
        ccw = (-math.sin(bearing), math.cos(bearing))       # clockwise unit (bearing increasing)
        assert p.tangent_ned[:2] == pytest.approx((-direction * ccw[0], -direction * ccw[1]), abs=1e-9)
        assert p.curvature_1_m == pytest.approx(-direction / R, rel=1e-12)
    p = q.at(0.0)
    assert (p.north_m, p.east_m) == pytest.approx((c[0] + R, c[1]), abs=1e-9)
    p2 = q.ahead(p, R * math.pi / 2)                     # a quarter turn: west of centre for +1
    assert (p2.north_m, p2.east_m) == pytest.approx((c[0], c[1] - direction * R), abs=1e-9)
    p3 = q.ahead(p2, 2 * math.pi * R)                    # wraps
    assert p3.s_m == pytest.approx(p2.s_m, abs=1e-9) and p3.north_m == pytest.approx(p2.north_m, abs=1e-9)


def test_circle_near_centre_with_and_without_hint():
    R = 60.0
    q = query_for_path2d(_p2d({"type": "circle", "center_m": [0, 0], "radius_m": R}))
    p = q.nearest(0.0, 0.0)
    assert p.distance_m == pytest.approx(R)
    s = 100.0
    for k in range(200):                               # wandering around the centre
        n, e = 0.3 * math.cos(k * 1.7), 0.3 * math.sin(k * 2.3)
        p = q.nearest(n, e, s_hint_m=s)
        step = (p.s_m - s + q.length_m / 2) % q.length_m - q.length_m / 2
        assert abs(step) <= min(40.0, 0.25 * q.length_m) + 1e-9     # the documented window
        assert p.distance_m == pytest.approx(math.hypot(p.north_m - n, p.east_m - e), abs=1e-12)
        assert p.distance_m == pytest.approx(R, abs=0.43)         # |point| <= 0.3 sqrt(2)
        assert abs(math.hypot(p.north_m, p.east_m) - R) < 1e-9
        s = p.s_m


@pytest.mark.parametrize("direction", [1, -1])
@pytest.mark.parametrize("gamma_deg", [0.0, 8.0, -5.0])
def test_helix_closed_form(direction, gamma_deg):
    g = math.radians(gamma_deg)
    R, a0, d0, turn = 70.0, 0.4, -100.0, 5.0
    h = Helix3D((20.0, -30.0), R, direction, a0, d0, g, turn)
    q = query_for_primitives([h], closed=False)
    assert q.length_m == pytest.approx(R * turn / math.cos(g))
    for th in np.linspace(0.1, 4.9, 9):
        a = a0 + direction * th
        on = (20 + R * math.cos(a), -30 + R * math.sin(a), d0 - R * math.tan(g) * th)
        for off in (0.0, 3.0, -10.0):                  # radial offsets are normal to the helix
            pt = (20 + (R + off) * math.cos(a), -30 + (R + off) * math.sin(a), on[2])
            for hint in (None, R * th / math.cos(g) + 5.0):
                p = q.nearest(*pt, s_hint_m=hint)
                assert p.distance_m == pytest.approx(abs(off), abs=1e-7)
                assert (p.north_m, p.east_m, p.down_m) == pytest.approx(on, abs=1e-7)
                assert p.s_m == pytest.approx(R * th / math.cos(g), abs=1e-7)
                # d(course)/ds = direction cos(gamma) / R (horizontal projection: 1/R)
                assert p.curvature_1_m == pytest.approx(direction * math.cos(g) / R, rel=1e-9)
                t = (-direction * math.sin(a) * math.cos(g), direction * math.cos(a) * math.cos(g), -math.sin(g))
                assert p.tangent_ned == pytest.approx(t, abs=1e-9)
    p = q.at(1e9)                                      # open: clamped to the end
    assert p.s_m == q.length_m
    end = h.end_ned_m
    assert (p.north_m, p.east_m, p.down_m) == pytest.approx(tuple(end), abs=1e-9)


def test_primitives_sequence_closed_wraps_and_lines():
    # holding pattern (missions/hgvf_s3_holding.yaml): two 3000 m legs, two half turns R 600
    prims = [Line3D((0, 0, -200), 0.0, 0.0, 3000), Helix3D((3000, 600), 600, 1, -math.pi / 2, -200, 0.0, math.pi),
             Line3D((3000, 1200, -200), math.pi, 0.0, 3000), Helix3D((0, 600), 600, 1, math.pi / 2, -200, 0.0, math.pi)]
    q = query_for_primitives(prims, closed=True)
    L = 6000 + 1200 * math.pi
    assert q.closed and q.length_m == pytest.approx(L)
    p = q.nearest(1000.0, -20.0, -190.0)
    assert (p.s_m, p.distance_m, p.curvature_1_m) == pytest.approx((1000.0, math.hypot(20, 10), 0.0))
    p = q.nearest(3000.0 + 650.0, 600.0, -200.0)       # on the first turn's apex, 50 m outside
    assert p.s_m == pytest.approx(3000 + 300 * math.pi) and p.distance_m == pytest.approx(50.0)
    assert p.curvature_1_m == pytest.approx(1 / 600)
    p = q.at(L + 10.0)                                 # wraps to s = 10
    assert (p.s_m, p.north_m, p.east_m) == pytest.approx((10.0, 10.0, 0.0))
    p = q.nearest(5.0, 1.0, -200.0, s_hint_m=L - 3.0)  # window across s = 0
    assert p.s_m == pytest.approx(5.0)
    assert q.ahead(q.at(L - 5.0), 15.0).s_m == pytest.approx(10.0)


# ------------------------------------------------------------------ dense brute force
def _brute(P, p):
    """Nearest of dense samples P (N, k), refined by resampling the chord neighbourhood of the
    best samples 200 times finer (still brute force)."""
    D = np.sum((P - p) ** 2, axis=1)
    i = int(np.argmin(D))
    lo, hi = max(i - 1, 0), min(i + 1, len(P) - 1)
    t = np.linspace(0, 1, 201)[:, None]
    Q = np.vstack([P[lo] + t * (P[i] - P[lo]), P[i] + t * (P[hi] - P[i])])
    Dq = np.sum((Q - p) ** 2, axis=1)
    return math.sqrt(float(np.min(Dq))), i


def _fd_tangent_curvature(P, i, k=20):
    """Unit tangent (sample order) and d(course)/ds from dense samples at index i."""
    n = len(P)
    a, b, c = P[(i - k) % n], P[i], P[(i + k) % n]
    t = c - a
    t = t / np.linalg.norm(t)
    u, v = b - a, c - b
    dchi = math.atan2(u[0] * v[1] - u[1] * v[0], u[0] * v[0] + u[1] * v[1])
    return t, dchi / (0.5 * (np.linalg.norm(u) + np.linalg.norm(v)))


def _s_on_samples(P, S, q, j):
    """Arc length of q projected on the chords next to sample j (dense samples P, arc S)."""
    best = (np.inf, S[j])
    for a, b in ((j - 1, j), (j, j + 1)):
        if a < 0 or b >= len(P):
            continue
        d = P[b] - P[a]
        u = float(np.clip((q - P[a]) @ d / (d @ d), 0, 1))
        r = float(np.linalg.norm(P[a] + u * d - q))
        if r < best[0]:
            best = (r, S[a] + u * (S[b] - S[a]))
    return best[1]


def _ellipse_pts(t):
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    x, y = 120 * np.cos(t), 60 * np.sin(t)
    return np.column_stack([-10 + c * x - s * y, 20 + s * x + c * y])


def _cassini_pts(t):  # a > c: one loop, r^2 = c^2 cos 2t + sqrt(c^4 cos^2 2t - c^4 + a^4)
    a, c = 1.1, 1.09
    r2 = c * c * np.cos(2 * t) + np.sqrt(c ** 4 * np.cos(2 * t) ** 2 - c ** 4 + a ** 4)
    r = np.sqrt(r2)
    return np.column_stack([r * np.cos(t), r * np.sin(t)])


def _superellipse_pts(t):  # (x/100)^4 + (y/100)^4 = 1
    c, s = np.cos(t), np.sin(t)
    return np.column_stack([100 * np.sign(c) * np.sqrt(np.abs(c)), 100 * np.sign(s) * np.sqrt(np.abs(s))])


CASES_2D = {
    # name: spec, dense samples (N, 2) in travel-independent order, point scale, box, closed
    "ellipse": ({"type": "ellipse", "center_m": [-10, 20], "semi_major_m": 120, "semi_minor_m": 60,
                 "rotation_deg": 30}, _ellipse_pts, 120.0, None),
    "cassini": ({"type": "cassini", "a_m": 1.1, "c_m": 1.09}, _cassini_pts, 1.55, None),
    "figure8": ({"type": "figure8", "half_length_m": 150, "half_width_m": 60},
                lambda t: np.column_stack([150 * np.sin(t), 60 * np.sin(2 * t)]), 150.0, None),
    "expression": ({"type": "expression", "expression": "(x/100)**4 + (y/100)**4 - 1"},
                   _superellipse_pts, 100.0, (-110, 110, -110, 110)),
}
N_DENSE = 100_000


@pytest.mark.parametrize("name", sorted(CASES_2D))
@pytest.mark.parametrize("direction", [1, -1])
def test_2d_nearest_against_dense_samples(name, direction):
    spec, fn, scale, box = CASES_2D[name]
    path = _p2d(spec, direction)
    q = query_for_path2d(path, box=box)
    P = fn(np.linspace(0, 2 * math.pi, N_DENSE, endpoint=False))
    seg = np.linalg.norm(np.diff(np.vstack([P, P[:1]]), axis=0), axis=1)
    S = np.r_[0.0, np.cumsum(seg)[:-1]]
    L = float(np.sum(seg))
    assert q.closed and q.length_m == pytest.approx(L, rel=1e-8)     # measured < 1e-9
    rng = np.random.default_rng(11)
    offs, errs = [], []
    for n, e in rng.uniform(-2 * scale, 2 * scale, (60, 2)):
        p = q.nearest(n, e, 5.0)
        dist, _ = _brute(P, np.array([n, e]))
        errs.append(abs(p.distance_m - dist))
        assert abs(math.hypot(p.north_m - n, p.east_m - e) - p.distance_m) < 1e-9
        assert abs(path.curve.eval(p.north_m, p.east_m)[0]) < 1e-9 * max(1.0, scale ** 3)
        if p.distance_m > 0.05 * scale:    # unique foot on the samples: compare tangent, curvature
            j = int(np.argmin(np.sum((P - [p.north_m, p.east_m]) ** 2, axis=1)))
            t_fd, k_fd = _fd_tangent_curvature(P, j)
            o = 1.0 if t_fd @ p.tangent_ned[:2] > 0 else -1.0
            assert abs(o * t_fd @ p.tangent_ned[:2] - 1.0) < 1e-7       # measured < 5e-9
            # FD of the samples: measured rel < 1e-3 where |kappa| is large, abs < 7e-6 near flat parts
            assert p.curvature_1_m == pytest.approx(o * k_fd, rel=2e-3, abs=1e-5)
            sj = _s_on_samples(P, S, np.array([p.north_m, p.east_m]), j)
            offs.append((p.s_m - o * sj) % L)
            if name != "figure8":    # the GVF tangent tau = direction * E grad phi
                g = path.curve.eval(p.north_m, p.east_m)[1:3]
                tau = np.array([direction * g[1], -direction * g[0]])
                assert tau @ p.tangent_ned[:2] > 0
    assert max(errs) < 1e-6                                # measured < 1.3e-7 (figure-8)
    offs = np.unwrap(np.array(offs) * 2 * np.pi / L) * L / (2 * np.pi)
    # s agrees with the dense arc length up to a constant: measured ptp < 3e-7 m (figure-8)
    assert np.ptp(offs) < 2e-6


def test_sinusoid_nearest_against_dense_samples():
    A, w = 50.0, 0.0251
    for direction in (1, -1):
        path = _p2d({"type": "sinusoid", "amplitude_m": A, "omega_rad_m": w}, direction)
        q = query_for_path2d(path)
        assert q.length_m is None
        y = np.linspace(-1200, 1200, N_DENSE * 2)
        P = np.column_stack([A * np.sin(w * y), y])
        S = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))]
        S -= np.interp(0.0, y, S)                      # s = 0 at the origin
        rng = np.random.default_rng(5)
        for n, e in rng.uniform(-500, 500, (40, 2)):
            p = q.nearest(n, e)
            dist, _ = _brute(P, np.array([n, e]))
            assert p.distance_m == pytest.approx(dist, abs=1e-6)     # measured < 1e-7
            j = int(np.argmin(np.sum((P - [p.north_m, p.east_m]) ** 2, axis=1)))
            sj = _s_on_samples(P, S, np.array([p.north_m, p.east_m]), j)
            assert p.s_m == pytest.approx(-direction * sj, abs=1e-5)
            t_fd, k_fd = _fd_tangent_curvature(P, j)
            o = -direction                             # samples run along +y; travel along -direction y
            assert o * t_fd @ p.tangent_ned[:2] == pytest.approx(1.0, abs=1e-6)
            assert p.curvature_1_m == pytest.approx(o * k_fd, rel=2e-3, abs=1e-5)   # FD: abs ~1e-6 at inflections
            pa = q.ahead(p, 37.0)
            assert pa.s_m == pytest.approx(p.s_m + 37.0)
            ja = int(np.argmin(np.sum((P - [pa.north_m, pa.east_m]) ** 2, axis=1)))
            saj = _s_on_samples(P, S, np.array([pa.north_m, pa.east_m]), ja)
            assert -direction * (saj - sj) == pytest.approx(37.0, abs=1e-5)


@pytest.mark.parametrize("direction", [1, -1])
def test_sinusoid_hinted_nearest_and_ahead_follow_a_flight(direction):
    # the 60 Hz path: nearest from the last answer's s (its own descent and Newton) and the
    # carrot's ahead() from its last answer (Newton on s(u)); checked at every step against
    # the global search and against at(), over small steps, a reversal and jumps beyond the
    # ahead memo (5 m) that fall back to the table's inversion
    q = query_for_path2d(_p2d({"type": "sinusoid", "amplitude_m": 50, "omega_rad_m": 0.0251}, direction))
    rng = np.random.default_rng(3)
    A, w, yc, off = 50.0, 0.0251, 0.0, 0.0
    hint, worst_d, worst_s, worst_a = None, 0.0, 0.0, 0.0
    for i in range(3000):
        yc += -direction * 0.2 * (1 if i < 2000 else -1)
        if i % 500 == 250:
            yc += 30.0                                 # a jump: the carrot moves ~30 m at once
        off = min(max(off + rng.normal(0, 0.2), -5.0), 5.0)
        nx, ny = 1.0, -A * w * math.cos(w * yc)        # a normal of x = A sin(w y)
        x = A * math.sin(w * yc) + off * nx / math.hypot(nx, ny)
        y = yc + off * ny / math.hypot(nx, ny)
        p = q.nearest(x, y, s_hint_m=hint)
        g = q.nearest(x, y)
        hint = p.s_m
        worst_d = max(worst_d, abs(p.distance_m - g.distance_m))
        worst_s = max(worst_s, abs(p.s_m - g.s_m))
        a, b = q.ahead(p, 25.0), q.at(p.s_m + 25.0)
        worst_a = max(worst_a, math.hypot(a.north_m - b.north_m, a.east_m - b.east_m),
                      abs(a.curvature_1_m - b.curvature_1_m), abs(a.s_m - b.s_m))
    assert worst_d < 1e-9 and worst_s < 1e-6       # measured 5e-14 m / 8e-10 m (the same minimum)
    assert worst_a < 1e-9                          # measured 2e-13


@pytest.mark.parametrize("direction", [1, -1])
def test_open_traced_expression_agrees_with_the_sinusoid_parameterisation(direction):
    # the same curve twice: traced in a box (open component) and by the closed-form y
    # parameterisation of the sinusoid kind
    qe = query_for_path2d(Path2D(Expression("x - 50*sin(0.0251*y)"), MovingFrame(), direction, 0.0),
                          box=(-100, 100, -400, 400))
    qs = query_for_path2d(_p2d({"type": "sinusoid", "amplitude_m": 50, "omega_rad_m": 0.0251}, direction))
    assert not qe.closed and qe.length_m > 800
    rng = np.random.default_rng(1)
    offs = []
    for n, e in rng.uniform([-100, -250], [100, 250], (50, 2)):
        a, b = qe.nearest(n, e), qs.nearest(n, e)
        assert a.distance_m == pytest.approx(b.distance_m, abs=1e-9)         # measured < 5e-14
        assert a.tangent_ned == pytest.approx(b.tangent_ned, abs=1e-8)
        assert a.curvature_1_m == pytest.approx(b.curvature_1_m, abs=1e-8)
        offs.append(a.s_m - b.s_m)
    assert np.ptp(offs) < 1e-5                                               # measured 2e-6
    assert qe.at(-5.0).s_m == 0.0 and qe.at(1e9).s_m == qe.length_m          # open: clamped
    # the trace starts where it enters the box, at y = +400 for direction +1 (travel -y), up
    # to 3 trace steps (800 / 1500 m each) outside it: measured 1.25 m
    assert qe.at(0.0).east_m == pytest.approx(400.0 * direction, abs=3 * 800 / 1500)


def test_expression_without_box_is_refused():
    path = Path2D(Expression("(x/100)**4 + (y/100)**4 - 1"), MovingFrame(), 1, 50.0)
    with pytest.raises(PathError, match="box=.*xmin_m"):
        query_for_path2d(path)


# ------------------------------------------------------------------ hard places
def test_ellipse_near_centre_of_curvature():
    # vertex (a, 0) of an axis-aligned ellipse: centre of curvature at (a - b^2/a, 0)
    a, b = 120.0, 60.0
    q = query_for_path2d(_p2d({"type": "ellipse", "center_m": [0, 0], "semi_major_m": a, "semi_minor_m": b}))
    t = np.linspace(0, 2 * math.pi, N_DENSE, endpoint=False)
    P = np.column_stack([a * np.cos(t), b * np.sin(t)])
    xc = a - b * b / a
    for dx, dy in [(0, 0), (1e-3, 0), (-0.5, 0.2), (0.5, -0.01), (-3, 0), (0, 1e-6)]:
        p = q.nearest(xc + dx, dy)
        dist, _ = _brute(P, np.array([xc + dx, dy]))
        assert p.distance_m == pytest.approx(dist, abs=1e-6)          # measured < 1e-9
        p = q.nearest(xc + dx, dy, s_hint_m=2.0)
        assert p.distance_m < b * b / a + 4          # a local answer near the vertex
        assert abs((p.s_m + 40) % q.length_m - 40) < 45


def test_figure8_crossing_with_hint_stays_on_branch():
    L, W = 150.0, 60.0
    q = query_for_path2d(_p2d({"type": "figure8", "half_length_m": L, "half_width_m": W}))
    for off in (0.0, 2.0, -5.0):                      # on the branch and offset from it
        ts = np.linspace(-0.4, 0.4, 401)              # w = 0 is the crossing
        s_prev, sign = None, None
        for t in ts:
            x, y = L * math.sin(t), W * math.sin(2 * t)
            dx, dy = L * math.cos(t), 2 * W * math.cos(2 * t)
            nn = math.hypot(dx, dy)
            px, py = x - off * dy / nn, y + off * dx / nn
            if s_prev is None:
                p = q.nearest(px, py)
            else:
                p = q.nearest(px, py, s_hint_m=s_prev)
                step = (p.s_m - s_prev + q.length_m / 2) % q.length_m - q.length_m / 2
                assert 0 < abs(step) < 2.0               # no jump to the other branch
                sign = sign or math.copysign(1.0, step)
                assert step * sign > 0                   # monotone in one sense
            branch = (dx / nn, dy / nn)
            assert abs(branch[0] * p.tangent_ned[0] + branch[1] * p.tangent_ned[1]) > 0.99
            assert p.distance_m == pytest.approx(abs(off), abs=2e-2 * (1 + abs(off)))
            s_prev = p.s_m


def test_moving_frame_against_the_query_in_the_frame():
    spec = {"type": "ellipse", "center_m": [-10, 20], "semi_major_m": 120, "semi_minor_m": 60, "rotation_deg": 30}
    rot = math.radians(-70.0)
    fr = MovingFrame(100.0, -50.0, 3.0, 4.0, rot)
    qm = query_for_path2d(_p2d(spec, -1, fr))
    q0 = query_for_path2d(_p2d(spec, -1))
    c, s = math.cos(rot), math.sin(rot)
    rng = np.random.default_rng(9)
    for (n, e), t_s in zip(rng.uniform(-300, 300, (30, 2)), rng.uniform(0, 60, 30)):
        on, oe = 100 + 3 * t_s, -50 + 4 * t_s
        x, y = c * (n - on) + s * (e - oe), -s * (n - on) + c * (e - oe)
        pm = qm.nearest(n, e, t_s=t_s)
        p0 = q0.nearest(x, y)
        assert pm.distance_m == pytest.approx(p0.distance_m, abs=1e-9)
        assert pm.s_m == pytest.approx(p0.s_m, abs=1e-6)
        assert (pm.north_m, pm.east_m) == pytest.approx((on + c * p0.north_m - s * p0.east_m,
                                                         oe + s * p0.north_m + c * p0.east_m), abs=1e-9)
        t0 = p0.tangent_ned
        assert pm.tangent_ned[:2] == pytest.approx((c * t0[0] - s * t0[1], s * t0[0] + c * t0[1]), abs=1e-9)
        assert pm.curvature_1_m == pytest.approx(p0.curvature_1_m, rel=1e-9)
        pa = qm.ahead(pm, 25.0, t_s=t_s + 1.0)        # the frame has moved by (3, 4) m
        pb = q0.ahead(p0, 25.0)
        assert (pa.north_m, pa.east_m) == pytest.approx((on + 3 + c * pb.north_m - s * pb.east_m,
                                                         oe + 4 + s * pb.north_m + c * pb.east_m), abs=1e-9)


# ------------------------------------------------------------------ 3-D: Dubins path, parametric
def _check_3d_dense(q, P, S, L, scale, closed, n_pts=40, seed=0, breaks=()):
    rng = np.random.default_rng(seed)
    lo, hi = P.min(axis=0), P.max(axis=0)
    mid, half = 0.5 * (lo + hi), np.maximum(hi - lo, 1.0)
    offs = []
    for pt in mid + rng.uniform(-1, 1, (n_pts, 3)) * half:
        p = q.nearest(*pt)
        dist, _ = _brute(P, pt)
        assert p.distance_m == pytest.approx(dist, abs=2e-6)        # measured < 5e-7 (Dubins)
        assert math.dist((p.north_m, p.east_m, p.down_m), pt) == pytest.approx(p.distance_m, abs=1e-9)
        j = int(np.argmin(np.sum((P - [p.north_m, p.east_m, p.down_m]) ** 2, axis=1)))
        sj = _s_on_samples(P, S, np.array([p.north_m, p.east_m, p.down_m]), j)
        ds = abs(p.s_m - sj)
        assert min(ds, abs(ds - L)) < 2e-4            # measured < 5e-5 (open Lissajous), else < 1e-6
        near_break = any(abs(S[j] - b) < 25 * (S[1] - S[0]) for b in breaks)
        if (20 <= j < len(P) - 20 or closed) and not near_break:
            t_fd, k_fd = _fd_tangent_curvature(P, j)
            assert t_fd @ p.tangent_ned == pytest.approx(1.0, abs=1e-7)      # measured < 1e-8
            assert p.curvature_1_m == pytest.approx(k_fd, rel=1e-3, abs=1e-5)  # measured rel < 2e-4, abs < 4e-6
        # hinted from a nearby s gives the same answer
        ph = q.nearest(*pt, s_hint_m=p.s_m + 3.0)
        assert ph.distance_m == pytest.approx(p.distance_m, abs=1e-9)    # measured < 1e-13
    return offs


def test_dubins_airplane_waypoints_against_dense_samples():
    wps = [(0, 0, -100), (400, 200, -130), (100, 600, -110), (-300, 250, -100)]
    for closed in (False, True):
        prims = plan_waypoints(wps, radius_m=80.0, max_climb_rad=math.radians(10), closed=closed)
        q = query_for_primitives(prims, closed=closed)
        L = sum(pr.length_m for pr in prims)
        assert q.length_m == pytest.approx(L)
        pts, S = [], []
        s0 = 0.0
        for pr in prims:
            ss = np.linspace(0, pr.length_m, max(2, int(N_DENSE * pr.length_m / L)))
            pts.append(np.array([pr.point_at(s) for s in ss]))
            S.append(s0 + ss)
            s0 += pr.length_m
        P, S = np.vstack(pts), np.concatenate(S)
        keep = np.r_[True, np.linalg.norm(np.diff(P, axis=0), axis=1) > 1e-9]
        breaks = np.cumsum([pr.length_m for pr in prims])[:-1]
        _check_3d_dense(q, P[keep], S[keep], L, 100.0, False, seed=int(closed), breaks=breaks)
        if closed:
            assert q.at(L + 5).s_m == pytest.approx(5.0)
        else:
            assert q.at(L + 5).s_m == pytest.approx(L)


PARAM_SPECS = {
    "ellipse3d": {"type": "ellipse3d", "center_ned_m": [10, -20, -100], "a_m": 150, "b_m": 80,
                  "rotation_deg": 20, "altitude_amplitude_m": 15, "altitude_frequency": 2},
    "lissajous3d": {"type": "lissajous3d", "center_ned_m": [0, 0, -120], "amplitudes_m": [150, 100, 10],
                    "frequencies": [1, 2, 3], "phases_deg": [0, 90, 0]},
    "lissajous_open": {"type": "lissajous3d", "center_ned_m": [0, 0, -120], "amplitudes_m": [150, 100, 10],
                       "frequencies": [1, 1.41421356237, 0.5]},
    "trefoil3d": {"type": "trefoil3d", "center_ned_m": [0, 0, -150], "scale_m": 50, "altitude_amplitude_m": 20},
    "figure8_3d": {"type": "figure8_3d", "center_ned_m": [0, 0, -100], "half_length_m": 150,
                   "half_width_m": 60, "altitude_amplitude_m": 10, "crossing_separation_m": 8},
}


@pytest.mark.parametrize("name", sorted(PARAM_SPECS))
def test_parametric_against_dense_samples(name):
    curve = build_parametric(PARAM_SPECS[name])
    q = query_for_parametric(curve)
    lo, hi = curve.w_range
    closed = curve.period_w is not None
    w = np.linspace(lo, hi, N_DENSE, endpoint=not closed)
    P = np.asarray(curve._eval_arrays(w)[0]).T
    Pc = np.vstack([P, P[:1]]) if closed else P
    seg = np.linalg.norm(np.diff(Pc, axis=0), axis=1)
    S = np.r_[0.0, np.cumsum(seg)]
    L = float(S[-1])
    assert q.closed == closed and q.length_m == pytest.approx(L, rel=1e-6)    # measured < 6e-8
    _check_3d_dense(q, P, S[:len(P)], L, 100.0, closed, seed=3)
    p = q.at(0.3 * L)
    j = int(np.argmin(np.abs(S[:len(P)] - 0.3 * L)))
    assert math.dist((p.north_m, p.east_m, p.down_m), P[j]) < 0.02
    p2 = q.ahead(p, 0.8 * L)
    assert p2.s_m == pytest.approx((1.1 * L) % L if closed else L)


def test_pathpoint_fields():
    q = query_for_path2d(_p2d({"type": "circle", "center_m": [0, 0], "radius_m": 10}))
    p = q.at(3.0)
    assert isinstance(p, PathPoint) and p.distance_m == 0.0 and p._fields == (
        "north_m", "east_m", "down_m", "s_m", "tangent_ned", "curvature_1_m", "distance_m")

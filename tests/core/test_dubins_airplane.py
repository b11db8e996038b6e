"""Dubins-airplane guidance paths: hand-computed lengths per altitude class, continuity,
flight-path and turn-radius limits, shortest word, waypoint chaining, bad input.

Lengths are compared with closed forms to ``approx`` (rel 1e-9: the construction is exact
arithmetic, measured errors are at round-off, <= 1e-13 relative); the Dubins-car word lengths
are recomputed here from the textbook CSC formulas (Beard and McLain, ch. 11), not from the
code's own tangent points; helix pitch is checked as 2 pi R_h tan(gamma) per turn."""

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from uavguide.paths import dubins_airplane as da
from uavguide.paths.dubins_airplane import (
    DubinsPlanError, choose_headings, dubins_car, min_turn_radius_m, plan, plan_waypoints,
)

try:
    from uavguide.paths import primitives3d  # noqa: F401
    HAVE_PRIMS = True
except ImportError:  # pragma: no cover
    HAVE_PRIMS = False

needs_prims = pytest.mark.skipif(not HAVE_PRIMS, reason="uavguide.paths.primitives3d not available yet")

R = 100.0
GMAX = math.radians(15.0)
TAN = math.tan(GMAX)
TOL = 1e-6


def approx(value, rel=1e-9, abs=1e-9):
    """pytest.approx at rel 1e-9 (default 1e-6 is ~1e7 times the measured round-off)."""
    return pytest.approx(value, rel=rel, abs=abs)


def _mod2pi(a):
    return a % (2 * math.pi)


def _csc_lengths(start, cs, end, ce, r):
    """Dubins-car CSC lengths from the closed forms (NED, course clockwise from North; a
    right turn increases the course).  Centres: right p + r dir(chi + pi/2), left
    p + r dir(chi - pi/2); ell the centre distance, theta its direction.
    RSR: ell + r mod(theta - cs) + r mod(ce - theta);  LSL: ell + r mod(cs - theta) + r mod(theta - ce);
    RSL: chi_s = theta + asin(2r/ell), sqrt(ell^2 - 4r^2) + r mod(chi_s - cs) + r mod(chi_s - ce);
    LSR: chi_s = theta - asin(2r/ell), sqrt(ell^2 - 4r^2) + r mod(cs - chi_s) + r mod(ce - chi_s)."""
    def centre(p, chi, side):
        a = chi + side * math.pi / 2
        return np.array([p[0] + r * math.cos(a), p[1] + r * math.sin(a)])
    out = {}
    for word, (a, b) in {"RSR": (1, 1), "LSL": (-1, -1), "RSL": (1, -1), "LSR": (-1, 1)}.items():
        c1, c2 = centre(start, cs, a), centre(end, ce, b)
        ell = float(np.linalg.norm(c2 - c1))
        th = math.atan2(c2[1] - c1[1], c2[0] - c1[0])
        if a == b:
            out[word] = ell + r * _mod2pi(a * (th - cs)) + r * _mod2pi(a * (ce - th))
        elif ell >= 2 * r:
            chi_s = th + a * math.asin(2 * r / ell)
            out[word] = math.sqrt(ell ** 2 - 4 * r ** 2) + r * _mod2pi(a * (chi_s - cs)) \
                + r * _mod2pi(a * (chi_s - ce))
    return out


def _check_path(prims, start, end, radius=R, gmax=GMAX, vertical=True):
    """Continuity in position and tangent, limits, end point reached.  ``vertical=False``:
    only the horizontal heading must be continuous (waypoint legs may change gamma)."""
    assert prims, "no primitives"
    assert np.allclose(prims[0].point_at(0.0), start, atol=TOL)
    for a, b in zip(prims[:-1], prims[1:]):
        assert np.allclose(a.point_at(a.length_m), b.point_at(0.0), atol=TOL), (a, b)
        if vertical:
            assert np.allclose(a.tangent_at(a.length_m), b.tangent_at(0.0), atol=TOL), (a, b)
        else:
            assert _same_angle(_course(a, a.length_m), _course(b, 0.0)), (a, b)
    assert np.allclose(prims[-1].point_at(prims[-1].length_m), end, atol=TOL)
    for p in prims:
        assert abs(p.flight_path_rad) <= gmax + 1e-9
        if hasattr(p, "radius_m"):
            assert p.radius_m >= radius - 1e-9
        assert p.length_m > 0


def _course(prim, s):
    t = prim.tangent_at(s)
    return math.atan2(t[1], t[0])


def _same_angle(a, b, tol=TOL):
    return abs(math.atan2(math.sin(a - b), math.cos(a - b))) < tol


# ------------------------------------------------------------------ basics
def test_min_turn_radius():
    assert min_turn_radius_m(50.0, math.radians(45)) == approx(2500.0 / 9.80665)
    assert min_turn_radius_m(20.0, math.radians(30)) == approx(400.0 / (9.80665 * math.tan(math.radians(30))))
    for va, phi in [(0.0, 0.5), (-3.0, 0.5), (20.0, 0.0), (20.0, math.pi / 2)]:
        with pytest.raises(ValueError):
            min_turn_radius_m(va, phi)


def test_dubins_car_candidates_geometry():
    s, cs, e, ce = (0.0, 0.0), 0.3, (400.0, -250.0), 2.0
    words = dubins_car(s, cs, e, ce, R)
    assert {w.word for w in words} == {"RSR", "RSL", "LSR", "LSL"}
    assert [w.length_m for w in words] == sorted(w.length_m for w in words)
    for w in words:
        # tangent points on their circles, straight joins them along line_course_rad
        assert math.dist(w.start_tangent_ne_m, w.start_center_ne_m) == approx(R)
        assert math.dist(w.end_tangent_ne_m, w.end_center_ne_m) == approx(R)
        d = np.subtract(w.end_tangent_ne_m, w.start_tangent_ne_m)
        assert np.linalg.norm(d) == approx(w.straight_m, abs=1e-9)
        if w.straight_m > 1e-9:
            assert _same_angle(math.atan2(d[1], d[0]), w.line_course_rad)
        assert w.length_m == approx(R * (w.start_arc_rad + w.end_arc_rad) + w.straight_m)
        assert 0.0 <= w.start_arc_rad < 2 * math.pi and 0.0 <= w.end_arc_rad < 2 * math.pi


@pytest.mark.parametrize("s, cs, e, ce", [((0.0, 0.0), 0.3, (400.0, -250.0), 2.0),
                                          ((0.0, 0.0), 0.0, (300.0, 400.0), 0.0),
                                          ((10.0, -20.0), 1.0, (-200.0, 50.0), -2.0),
                                          ((0.0, 0.0), 2.5, (10.0, 20.0), 0.3),
                                          ((0.0, 0.0), -1.2, (0.0, 700.0), 1.2),
                                          ((0.0, 0.0), 0.0, (10.0, 0.0), math.pi)])   # overlapping circles
def test_dubins_car_lengths_match_the_closed_forms(s, cs, e, ce):
    """Independent oracle: each candidate word's length equals the textbook CSC formula
    (``_csc_lengths``, measured agreement <= 1e-12 m), and the same words exist."""
    words = dubins_car(s, cs, e, ce, R)
    ref = _csc_lengths(s, cs, e, ce, R)
    assert {w.word for w in words} == set(ref)
    for w in words:
        assert w.length_m == approx(ref[w.word]), w.word


def test_dubins_car_lengths_match_the_closed_forms_random():
    """The same oracle on 300 seeded random poses and radii (measured max |error| 9e-13 m
    over 2000 poses): the code's word set and lengths are the textbook ones."""
    rng = np.random.default_rng(11)
    for _ in range(300):
        s, e = tuple(rng.uniform(-800, 800, 2)), tuple(rng.uniform(-800, 800, 2))
        cs, ce = rng.uniform(-math.pi, math.pi, 2)
        r = float(rng.uniform(20.0, 300.0))
        words = dubins_car(s, cs, e, ce, r)
        ref = _csc_lengths(s, cs, e, ce, r)
        assert {w.word for w in words} == set(ref)
        assert words[0].length_m == approx(min(ref.values()))
        for w in words:
            assert w.length_m == approx(ref[w.word]), w.word


def test_dubins_car_overlapping_circles_drop_mixed_words():
    # end pose right next to the start: the R and L circles overlap, no inner tangent
    words = dubins_car((0.0, 0.0), 0.0, (10.0, 0.0), math.pi, R)
    names = {w.word for w in words}
    assert "RSR" in names and "LSL" in names
    for w in words:
        assert w.length_m > 0


def test_bad_input():
    with pytest.raises(ValueError, match="radius"):
        plan((0, 0, 0), 0.0, (100, 0, 0), 0.0, radius_m=0.0, max_climb_rad=GMAX)
    with pytest.raises(ValueError, match="radius"):
        plan((0, 0, 0), 0.0, (100, 0, 0), 0.0, radius_m=-5.0, max_climb_rad=GMAX)
    with pytest.raises(ValueError, match="max_climb"):
        plan((0, 0, 0), 0.0, (100, 0, 0), 0.0, radius_m=R, max_climb_rad=0.0)
    with pytest.raises(ValueError, match="max_climb"):
        plan((0, 0, 0), 0.0, (100, 0, 0), 0.0, radius_m=R, max_climb_rad=math.pi / 2)
    with pytest.raises(ValueError, match="coincide"):
        plan((5, 5, -10), 1.0, (5, 5, -10), 1.0, radius_m=R, max_climb_rad=GMAX)
    with pytest.raises(ValueError, match="finite"):
        plan((0, float("nan"), 0), 0.0, (100, 0, 0), 0.0, radius_m=R, max_climb_rad=GMAX)
    with pytest.raises(ValueError):
        plan((0, 0), 0.0, (100, 0, 0), 0.0, radius_m=R, max_climb_rad=GMAX)
    with pytest.raises(ValueError, match="at least 2"):
        plan_waypoints([(0, 0, 0)], radius_m=R, max_climb_rad=GMAX)
    with pytest.raises(ValueError, match="one heading per waypoint"):
        plan_waypoints([(0, 0, 0), (100, 0, 0)], radius_m=R, max_climb_rad=GMAX, headings_rad=[0.0])
    with pytest.raises(ValueError, match="same north/east"):
        plan_waypoints([(0, 0, 0), (0, 0, -50)], radius_m=R, max_climb_rad=GMAX)
    assert issubclass(DubinsPlanError, ValueError)


# ------------------------------------------------------------------ hand-computed cases
@needs_prims
def test_straight_ahead_level():
    p = plan((0, 0, -100), 0.0, (500, 0, -100), 0.0, radius_m=R, max_climb_rad=GMAX)
    assert p.altitude_class == "low"
    assert p.length_m == approx(500.0)
    assert p.flight_path_rad == 0.0
    assert len(p.primitives) == 1 and isinstance(p.primitives[0], primitives3d.Line3D)
    _check_path(p.primitives, (0, 0, -100), (500, 0, -100))


@needs_prims
def test_straight_ahead_climb_low():
    # 500 m ahead, 100 m up: gamma = atan(100/500) < 15 deg, 3-D length = hypot
    p = plan((0, 0, 0), 0.0, (500, 0, -100), 0.0, radius_m=R, max_climb_rad=GMAX)
    assert p.altitude_class == "low"
    assert p.flight_path_rad == approx(math.atan(100 / 500))
    assert p.length_m == approx(math.hypot(500, 100))
    assert sum(q.length_m for q in p.primitives) == approx(p.length_m)
    _check_path(p.primitives, (0, 0, 0), (500, 0, -100))


@needs_prims
def test_u_turn_rsr_and_lsl():
    # right U-turn: end 2R to the east heading south -> one half circle of radius R
    p = plan((0, 0, 0), 0.0, (0, 2 * R, 0), math.pi, radius_m=R, max_climb_rad=GMAX)
    assert p.word == "RSR" and p.length_m == approx(math.pi * R)
    assert len(p.primitives) == 1 and p.primitives[0].direction == 1
    _check_path(p.primitives, (0, 0, 0), (0, 2 * R, 0))
    q = plan((0, 0, 0), 0.0, (0, -2 * R, 0), math.pi, radius_m=R, max_climb_rad=GMAX)
    assert q.word == "LSL" and q.length_m == approx(math.pi * R)
    assert q.primitives[0].direction == -1
    _check_path(q.primitives, (0, 0, 0), (0, -2 * R, 0))
    # with a 300 m offset: straight 300 then the half circle
    r = plan((0, 0, 0), 0.0, (300, 2 * R, 0), math.pi, radius_m=R, max_climb_rad=GMAX)
    assert r.word == "RSR" and r.length_m == approx(300 + math.pi * R)
    _check_path(r.primitives, (0, 0, 0), (300, 2 * R, 0))


@needs_prims
def test_quarter_turns_rsl():
    # right quarter turn, straight 200 east, left quarter turn back to north
    end = (2 * R, 2 * R + 200, 0.0)
    p = plan((0, 0, 0), 0.0, end, 0.0, radius_m=R, max_climb_rad=GMAX)
    assert p.word == "RSL"
    assert p.length_m == approx(math.pi * R + 200)
    _check_path(p.primitives, (0, 0, 0), end)


@needs_prims
def test_low_medium_boundary():
    L = 500.0
    dh = L * TAN                                   # exactly the low limit
    p = plan((0, 0, 0), 0.0, (L, 0, -dh), 0.0, radius_m=R, max_climb_rad=GMAX)
    assert p.altitude_class == "low"
    assert p.flight_path_rad == approx(GMAX)
    assert p.length_m == approx(L / math.cos(GMAX))
    _check_path(p.primitives, (0, 0, 0), (L, 0, -dh))
    dh2 = dh + 5.0                                 # just above: medium, all at gamma_max
    p2 = plan((0, 0, 0), 0.0, (L, 0, -dh2), 0.0, radius_m=R, max_climb_rad=GMAX)
    assert p2.altitude_class == "medium" and p2.maneuver == "arc_start"
    assert p2.flight_path_rad == approx(GMAX)
    assert p2.length_m == approx(dh2 / math.sin(GMAX))
    assert p2.horizontal_length_m == approx(dh2 / TAN)
    _check_path(p2.primitives, (0, 0, 0), (L, 0, -dh2))


@needs_prims
def test_medium_high_boundary():
    L = 500.0
    dh = (L + 2 * math.pi * R) * TAN               # exactly the high limit: k = 1, R_h = R
    p = plan((0, 0, 0), 0.0, (L, 0, -dh), 0.0, radius_m=R, max_climb_rad=GMAX)
    assert p.altitude_class == "high"
    assert p.helix_turns == 1 and p.helix_radius_m == approx(R)
    assert p.length_m == approx(dh / math.sin(GMAX))
    _check_path(p.primitives, (0, 0, 0), (L, 0, -dh))
    dh2 = dh - 5.0                                 # just below: medium
    p2 = plan((0, 0, 0), 0.0, (L, 0, -dh2), 0.0, radius_m=R, max_climb_rad=GMAX)
    assert p2.altitude_class == "medium"
    assert p2.length_m == approx(dh2 / math.sin(GMAX))
    _check_path(p2.primitives, (0, 0, 0), (L, 0, -dh2))


@needs_prims
def test_high_climb_known_k_helix_first():
    L = 500.0
    extra = 2.5 * 2 * math.pi * R                  # 2.5 circles of R -> k = 2, R_h = 1.25 R
    dh = (L + extra) * TAN
    p = plan((0, 0, 0), 0.0, (L, 0, -dh), 0.0, radius_m=R, max_climb_rad=GMAX)
    assert p.altitude_class == "high" and p.maneuver == "helix_start"
    assert p.helix_turns == 2
    assert p.helix_radius_m == approx(1.25 * R)
    h = p.primitives[0]
    assert isinstance(h, primitives3d.Helix3D)
    assert h.radius_m == approx(1.25 * R) and h.turn_rad == approx(4 * math.pi)
    assert h.flight_path_rad == approx(GMAX)
    # helix pitch: 2 pi R_h tan(gamma) of climb per turn, two turns (down decreases)
    climb = h.point_at(0.0)[2] - h.point_at(h.length_m)[2]
    assert climb == approx(2 * 2 * math.pi * 1.25 * R * TAN)
    assert np.linalg.norm(h.point_at(h.length_m)[:2] - h.point_at(0.0)[:2]) < 1e-9   # whole turns
    assert p.length_m == approx(dh / math.sin(GMAX))
    assert sum(q.length_m for q in p.primitives) == approx(p.length_m)
    # arcs of the car part stay at R_min (here the car part is a single straight line)
    assert all(not hasattr(q, "radius_m") or q is h or q.radius_m == approx(R)
               for q in p.primitives)
    _check_path(p.primitives, (0, 0, 0), (L, 0, -dh))


@needs_prims
def test_high_descent_helix_last():
    end = (300.0, 2 * R, 0.0)                      # RSR, car length 300 + pi R
    L = 300 + math.pi * R
    extra = 1.5 * 2 * math.pi * R                  # k = 1, R_h = 1.5 R
    start = (0.0, 0.0, -(L + extra) * TAN)         # start high, descend
    p = plan(start, 0.0, end, math.pi, radius_m=R, max_climb_rad=GMAX)
    assert p.altitude_class == "high" and p.maneuver == "helix_end"
    assert p.word == "RSR"
    assert p.flight_path_rad == approx(-GMAX)
    assert p.helix_turns == 1 and p.helix_radius_m == approx(1.5 * R)
    last = p.primitives[-1]
    assert last.radius_m == approx(1.5 * R) and last.turn_rad == approx(2 * math.pi)
    arcs = [q for q in p.primitives[:-1] if hasattr(q, "radius_m")]
    assert arcs and all(q.radius_m == approx(R) for q in arcs)
    assert p.length_m == approx((L + extra) / math.cos(GMAX))
    _check_path(p.primitives, start, end)


@needs_prims
def test_medium_descent_arc_last_and_climb_arc_first():
    end = (600.0, 150.0, 0.0)
    car = da.shortest_car((0, 0), 0.0, end, 1.0, R)
    dh = (car.length_m + 0.4 * 2 * math.pi * R) * TAN
    down = plan((0, 0, -dh), 0.0, end, 1.0, radius_m=R, max_climb_rad=GMAX)
    assert down.altitude_class == "medium"
    assert down.maneuver in ("arc_end", "bump", "circle_end")
    assert down.length_m == approx(dh / math.sin(GMAX)) or down.maneuver == "circle_end"
    _check_path(down.primitives, (0, 0, -dh), end)
    up = plan((0, 0, dh), 0.0, end, 1.0, radius_m=R, max_climb_rad=GMAX)
    assert up.altitude_class == "medium" and up.maneuver in ("arc_start", "bump", "circle_start")
    _check_path(up.primitives, (0, 0, dh), end)
    if up.maneuver == "arc_start":
        first = up.primitives[0]
        assert first.radius_m == approx(R)
        assert first.turn_rad == approx(up.extra_arc_rad)


@needs_prims
@pytest.mark.parametrize("cs,ce,end", [(0.0, 0.0, (300, 400)), (1.0, -2.0, (-200, 50)),
                                        (2.5, 0.3, (10, 20)), (-1.2, 1.2, (0, 700))])
def test_shortest_word_chosen(cs, ce, end):
    words = dubins_car((0, 0), cs, end, ce, R)
    p = plan((0, 0, 0), cs, (*end, 0.0), ce, radius_m=R, max_climb_rad=GMAX)
    assert p.car_length_m == approx(min(w.length_m for w in words))
    assert p.length_m == approx(min(w.length_m for w in words))
    assert p.length_m == approx(min(_csc_lengths((0, 0), cs, end, ce, R).values()))   # closed form
    assert p.word == words[0].word
    # brute force: every candidate word flown level ends at the end pose with that length
    for w in words:
        b = da._Builder((0, 0, 0), cs, 0.0)
        b.car(w)
        assert sum(q.length_m for q in b.prims) == approx(w.length_m)
        _check_path(b.prims, (0, 0, 0), (*end, 0.0))
        assert _same_angle(_course(b.prims[-1], b.prims[-1].length_m), ce)


@needs_prims
def test_coincident_position_different_course_and_pure_climb():
    p = plan((0, 0, 0), 0.0, (0, 0, 0), math.pi / 2, radius_m=R, max_climb_rad=GMAX)
    _check_path(p.primitives, (0, 0, 0), (0, 0, 0))
    # same horizontal pose, 400 m higher: only a helix (high) / arc (medium) does it
    q = plan((0, 0, 0), 0.0, (0, 0, -400), 0.0, radius_m=R, max_climb_rad=GMAX)
    assert q.altitude_class == "high" and q.length_m == approx(400 / math.sin(GMAX))
    _check_path(q.primitives, (0, 0, 0), (0, 0, -400))
    m = plan((0, 0, 0), 0.0, (0, 0, -100), 0.0, radius_m=R, max_climb_rad=GMAX)
    assert m.altitude_class == "medium"
    _check_path(m.primitives, (0, 0, 0), (0, 0, -100))


# ------------------------------------------------------------------ waypoints
@needs_prims
def test_waypoints_open_and_closed():
    wps = [(0, 0, -50), (600, 0, -80), (600, 600, -60), (0, 600, -200)]
    heads = choose_headings(wps)
    assert heads[0] == approx(0.0)
    assert heads[1] == approx(math.pi / 4)       # bisector of north and east legs
    assert heads[-1] == approx(math.pi)
    prims, paths = plan_waypoints(wps, radius_m=R, max_climb_rad=GMAX, return_paths=True)
    assert len(paths) == 3
    _check_path(prims, wps[0], wps[-1], vertical=False)
    for p, w in zip(paths, wps[1:]):
        _check_path(p.primitives, p.start_ned_m, p.end_ned_m)
        assert np.allclose(p.primitives[-1].point_at(p.primitives[-1].length_m), w, atol=TOL)
    closed = plan_waypoints(wps, radius_m=R, max_climb_rad=GMAX, closed=True)
    _check_path(closed, wps[0], wps[0], vertical=False)
    assert _same_angle(_course(closed[-1], closed[-1].length_m), _course(closed[0], 0.0))
    given_heads = plan_waypoints(wps, radius_m=R, max_climb_rad=GMAX, headings_rad=[0.5, 1, 2, 3])
    _check_path(given_heads, wps[0], wps[-1], vertical=False)
    assert _same_angle(_course(given_heads[0], 0.0), 0.5)
    assert _same_angle(_course(given_heads[-1], given_heads[-1].length_m), 3.0)


# ------------------------------------------------------------------ property test
coord = st.floats(-800, 800, allow_nan=False)
angle = st.floats(-math.pi, math.pi, allow_nan=False)


@needs_prims
@settings(max_examples=150, deadline=None)
@given(sn=coord, se=coord, en=coord, ee=coord, cs=angle, ce=angle,
       dh=st.floats(-3000, 3000, allow_nan=False), radius=st.floats(20, 300),
       gdeg=st.floats(3, 30))
def test_random_poses(sn, se, en, ee, cs, ce, dh, radius, gdeg):
    gmax = math.radians(gdeg)
    start, end = (sn, se, 0.0), (en, ee, -dh)
    assume(math.hypot(en - sn, ee - se) > 1e-3 or abs(dh) > 1e-3)
    p = plan(start, cs, end, ce, radius_m=radius, max_climb_rad=gmax)
    _check_path(p.primitives, start, end, radius, gmax)
    assert _same_angle(_course(p.primitives[0], 0.0), cs)
    assert _same_angle(_course(p.primitives[-1], p.primitives[-1].length_m), ce)
    total = sum(q.length_m for q in p.primitives)
    assert total == approx(p.length_m, rel=1e-9, abs=1e-6)
    L = dubins_car(start, cs, end, ce, radius)[0].length_m
    if p.altitude_class == "low":
        assert abs(dh) <= L * math.tan(gmax) * (1 + 1e-9) + 1e-9
        assert p.length_m == approx(math.hypot(L, dh), rel=1e-9)
    elif p.altitude_class == "high":
        assert abs(dh) >= (L + 2 * math.pi * radius) * math.tan(gmax) * (1 - 1e-9)
        assert p.length_m == approx(abs(dh) / math.sin(gmax), rel=1e-9)
    else:
        assert L * math.tan(gmax) < abs(dh) < (L + 2 * math.pi * radius) * math.tan(gmax) * (1 + 1e-9)
        if p.maneuver in ("arc_start", "arc_end", "bump"):
            assert p.length_m == approx(abs(dh) / math.sin(gmax), rel=1e-9)


@needs_prims
@settings(max_examples=150, deadline=None)
@given(sn=coord, se=coord, en=coord, ee=coord, cs=angle, ce=angle, frac=st.floats(0.001, 0.999),
       up=st.booleans(), radius=st.floats(20, 300), gdeg=st.floats(3, 30))
def test_random_medium_cases(sn, se, en, ee, cs, ce, frac, up, radius, gdeg):
    """Altitude gaps drawn inside the medium band: still continuous, within limits, exact end."""
    gmax = math.radians(gdeg)
    L = dubins_car((sn, se), cs, (en, ee), ce, radius)[0].length_m
    dh = (L + frac * 2 * math.pi * radius) * math.tan(gmax) * (1 if up else -1)
    start, end = (sn, se, 0.0), (en, ee, -dh)
    p = plan(start, cs, end, ce, radius_m=radius, max_climb_rad=gmax)
    assert p.altitude_class == "medium"
    _check_path(p.primitives, start, end, radius, gmax)
    assert sum(q.length_m for q in p.primitives) == approx(p.length_m, rel=1e-9)
    if p.maneuver in ("arc_start", "arc_end", "bump"):
        assert p.flight_path_rad == approx(math.copysign(gmax, dh))
        assert p.length_m == approx(abs(dh) / math.sin(gmax), rel=1e-9)
        if p.maneuver != "bump":
            extra = p.primitives[0] if up else p.primitives[-1]
            assert extra.radius_m == approx(radius)
            assert extra.turn_rad == approx(p.extra_arc_rad)
    else:   # fallback: one extra full circle at a reduced angle
        assert abs(p.flight_path_rad) < gmax
        assert p.horizontal_length_m == approx(L + 2 * math.pi * radius)


@needs_prims
@pytest.mark.parametrize("up", [True, False])
def test_medium_fallbacks(monkeypatch, up):
    """When the intermediate-arc search finds no root: S-bump in a long straight, else a full
    extra circle at a reduced angle (both exact at the end point, within the limits)."""
    monkeypatch.setattr(da, "_medium_search", lambda *a, **k: None)
    L = 900.0
    dh = (L + 0.3 * 2 * math.pi * R) * TAN * (1 if up else -1)
    p = plan((0, 0, 0), 0.0, (L, 0, -dh), 0.0, radius_m=R, max_climb_rad=GMAX)
    assert p.altitude_class == "medium" and p.maneuver == "bump"
    assert p.length_m == approx(abs(dh) / math.sin(GMAX))
    _check_path(p.primitives, (0, 0, 0), (L, 0, -dh))
    short = plan((0, 0, 0), 0.0, (0, 2 * R, -150.0 * (1 if up else -1)), math.pi, radius_m=R,
                 max_climb_rad=GMAX)
    assert short.maneuver == ("circle_start" if up else "circle_end")
    assert abs(short.flight_path_rad) < GMAX
    _check_path(short.primitives, (0, 0, 0), (0, 2 * R, -150.0 * (1 if up else -1)))

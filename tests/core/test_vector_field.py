"""Beard and McLain's vector field (``uavguide.guidance.vector_field``) against the book's
formulas (Small Unmanned Aircraft, ch. 10), written out independently here, and against the
physics of holding a line or a circle."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavguide.commands import G_M_S2, OuterLoopConfig
from uavguide.guidance.vector_field import Orbit, StraightLine, VectorFieldLaw
from uavguide.laws import build_law
from uavguide.mission.loader import mission_from_data
from uavguide.sim.runner import SimOptions, fly_mission
from uavguide.sim.unicycle import UnicycleModel
from builders import state as _state     # level, wings level, 50 m up

OUTER = OuterLoopConfig(roll_limit_rad=math.radians(45.0))
V = 11.5
ROLL_LIMIT = math.radians(45.0)
CHI_INF, K_PATH, K_ORBIT = math.radians(60.0), 0.025, 4.0      # ROSplane's defaults


def _line(course_deg=0.0, point=(0.0, 0.0), **kw):
    return VectorFieldLaw(StraightLine(point, math.radians(course_deg), 50.0), outer=OUTER, **kw)


def _orbit(clockwise=True, radius=80.0, center=(0.0, 0.0), **kw):
    return VectorFieldLaw(Orbit(center, radius, clockwise, 50.0), outer=OUTER, **kw)


def _book_line(chi_q, rn, re, pn, pe):
    """Beard and McLain eq. (10.8) ff.: e_py = -sin(chi_q)(p_n - r_n) + cos(chi_q)(p_e - r_e)."""
    e_py = -math.sin(chi_q) * (pn - rn) + math.cos(chi_q) * (pe - re)
    return chi_q - CHI_INF * 2.0 / math.pi * math.atan(K_PATH * e_py)


def _book_orbit(cn, ce, rho, lam, pn, pe):
    d = math.hypot(pn - cn, pe - ce)
    varphi = math.atan2(pe - ce, pn - cn)
    return varphi + lam * (math.pi / 2 + math.atan(K_ORBIT * (d - rho) / rho))


def test_the_line_field_is_the_books_and_tends_to_the_approach_angle():
    rng = np.random.default_rng(1)
    for _ in range(50):
        chi_q = rng.uniform(-math.pi, math.pi)
        rn, re, pn, pe = rng.uniform(-300, 300, 4)
        law = VectorFieldLaw(StraightLine((rn, re), chi_q, 50.0), outer=OUTER)
        chi_c = law.course_command(pn, pe, 0.0, 0.0, 0.0)[0]
        assert math.remainder(chi_c - _book_line(chi_q, rn, re, pn, pe), 2 * math.pi) == pytest.approx(0.0, abs=1e-12)
    law = _line(30.0)
    chi_q = math.radians(30.0)
    # on the line: the line's course
    on = law.course_command(100 * math.cos(chi_q), 100 * math.sin(chi_q), 0, 0, 0)[0]
    assert on == pytest.approx(chi_q, abs=1e-12)
    # 10 km right of it: chi_q - chi_inf (within (2/pi) chi_inf / (k e) = 0.0027 rad); 10 km left: chi_q + chi_inf
    chi_r = law.course_command(-1e4 * math.sin(chi_q), 1e4 * math.cos(chi_q), 0, 0, 0)[0]   # right normal
    assert chi_r == pytest.approx(chi_q - CHI_INF, abs=0.003)
    chi_l = law.course_command(1e4 * math.sin(chi_q), -1e4 * math.cos(chi_q), 0, 0, 0)[0]
    assert chi_l == pytest.approx(chi_q + CHI_INF, abs=0.003)


def test_the_orbit_field_is_the_books_tangent_on_the_circle_and_inwards_far_out():
    rng = np.random.default_rng(2)
    for _ in range(50):
        cn, ce = rng.uniform(-100, 100, 2)
        rho = rng.uniform(20, 200)
        cw = bool(rng.integers(2))
        pn, pe = rng.uniform(-400, 400, 2)
        law = _orbit(cw, rho, (cn, ce))
        chi_c = law.course_command(pn, pe, 0.0, 0.0, 0.0)[0]
        book = _book_orbit(cn, ce, rho, 1.0 if cw else -1.0, pn, pe)
        assert math.remainder(chi_c - book, 2 * math.pi) == pytest.approx(0.0, abs=1e-12)
    # at d = rho the field is tangent: perpendicular to the radius, in the orbit's sense
    for cw in (True, False):
        law = _orbit(cw, 80.0)
        for th in np.linspace(-math.pi, math.pi, 9):
            pn, pe = 80 * math.cos(th), 80 * math.sin(th)
            chi_c = law.course_command(pn, pe, 0, 0, 0)[0]
            tn, te = math.cos(chi_c), math.sin(chi_c)
            assert tn * pn + te * pe == pytest.approx(0.0, abs=1e-9)           # perpendicular to the radius
            assert (pn * te - pe * tn > 0) == cw                              # clockwise: r x t > 0
        # far outside it points at the centre (within atan(rho / (k d)) = 0.002 rad at 10 km)
        chi_c = law.course_command(1e4, 0.0, 0, 0, 0)[0]
        assert math.remainder(chi_c - math.pi, 2 * math.pi) == pytest.approx(0.0, abs=0.003)


def test_on_the_line_with_its_course_in_still_air_there_is_no_correction():
    for course in (0.0, 30.0, -120.0):
        c = math.radians(course)
        out = _line(course).step(_state(n=55 * math.cos(c), e=55 * math.sin(c), heading_deg=course))
        assert out.command.roll_rad == pytest.approx(0.0, abs=1e-12)
        assert out.command.heading_rate_cmd_rad_s == pytest.approx(0.0, abs=1e-12)


def test_off_the_line_flying_parallel_the_command_is_the_course_loop_on_the_books_field():
    """10 m right of a north line, flying north: e_py_dot = 0 (no feed-forward), psi_dot =
    k (chi_c - chi), bank atan(psi_dot V / g) - to the left."""
    out = _line(0.0).step(_state(e=10.0))
    u = 1.0 * _book_line(0.0, 0.0, 0.0, 0.0, 10.0)
    assert out.command.heading_rate_cmd_rad_s == pytest.approx(u, rel=1e-12)
    assert out.command.roll_rad == pytest.approx(math.atan(u * V / G_M_S2), rel=1e-12) and u < 0


@pytest.mark.parametrize("clockwise", [True, False])
def test_on_the_orbit_in_still_air_the_feed_forward_is_the_centripetal_bank(clockwise):
    """On the circle at its speed and sense the course error is zero; the field's rotation
    along v is V / R, so the bank is atan(V^2 / (g R)) into the turn.  Without the feed-forward
    the proportional loop asks for nothing there (it needs an offset to turn)."""
    R = 80.0
    sign = 1.0 if clockwise else -1.0
    st = _state(n=R, e=0.0, heading_deg=90.0 * sign)
    roll = _orbit(clockwise, R).step(st).command.roll_rad
    assert roll == pytest.approx(sign * math.atan(V * V / (G_M_S2 * R)), rel=1e-9)
    assert _orbit(clockwise, R, feed_forward=False).step(st).command.roll_rad == pytest.approx(0.0, abs=1e-12)


def test_in_a_crosswind_the_course_rate_is_turned_into_the_heading_rate_of_a_coordinated_turn():
    """psi_dot = chi_dot V_g / (V_a cos(chi - psi)): 30 m off the line, crabbing in a 6 m/s tail- and
    2 m/s crosswind (the factor is 1.50 here)."""
    st = _state(e=30.0, heading_deg=-25.0, wind=(6.0, 2.0))
    out = _line(0.0).step(st)
    chi = math.atan2(st.v_east_m_s, st.v_north_m_s)
    vg = math.hypot(st.v_north_m_s, st.v_east_m_s)
    e_dot = st.v_east_m_s
    ff = -CHI_INF * 2 / math.pi * K_PATH * e_dot / (1 + (K_PATH * 30.0) ** 2)
    chi_dot = ff + (_book_line(0.0, 0, 0, 0, 30.0) - chi)
    assert out.diagnostics.course_rate_cmd_rad_s == pytest.approx(chi_dot, rel=1e-12)
    expected = chi_dot * vg / (V * math.cos(chi - st.yaw_rad))
    assert out.command.heading_rate_cmd_rad_s == pytest.approx(expected, rel=1e-12)
    assert abs(expected) > 1.3 * abs(chi_dot)                       # the correction is not negligible here


def test_mirror_symmetry():
    """Reflect the world across the north axis (east -> -east, courses -> -courses, wind
    mirrored; a clockwise orbit becomes counter-clockwise): the roll command changes sign."""
    rng = np.random.default_rng(3)
    for _ in range(60):
        n, e = rng.uniform(-250, 250, 2)
        h = rng.uniform(-180, 180)
        w = rng.uniform(-5, 5, 2)
        a = _line(0.0).step(_state(n, e, h, wind=(w[0], w[1]))).command.roll_rad
        b = _line(0.0).step(_state(n, -e, -h, wind=(w[0], -w[1]))).command.roll_rad
        assert b == pytest.approx(-a, abs=1e-12)
        a = _orbit(True).step(_state(n, e, h, wind=(w[0], w[1]))).command.roll_rad
        b = _orbit(False).step(_state(n, -e, -h, wind=(w[0], -w[1]))).command.roll_rad
        assert b == pytest.approx(-a, abs=1e-12)
    assert any(abs(_orbit(True).step(_state(n, 0.0, 0.0)).command.roll_rad) > 0.1 for n in (40.0, 200.0))


def test_the_linearised_loop_about_a_line_is_two_real_poles():
    """About the line, with the feed-forward, e'' + (aV + k) e' + aVk e = 0, a = chi_inf (2/pi)
    k_path: poles -aV (the field, 0.19 1/s) and -k (the course loop).  From 2 m off, flying
    along the line, on the kinematic unicycle: e = e0 (k exp(-aVt) - aV exp(-kt)) / (k - aV).
    Measured: max deviation 0.0019 m (bound 0.01 m = 0.5 % of e0)."""
    law = _line(0.0)
    e0 = 2.0
    m = UnicycleModel(north_m=0.0, east_m=e0, altitude_m=50.0, heading_rad=0.0, speed_m_s=V)
    dt, ts, es = 1 / 60, [], []
    for _ in range(int(40 / dt)):
        st = m.state()
        ts.append(st.t_s)
        es.append(st.east_m)
        m.step(law.step(st).command, dt)
    ts, es = np.array(ts), np.array(es)
    p1, k = CHI_INF * 2 / math.pi * K_PATH * V, 1.0
    exact = e0 * (k * np.exp(-p1 * ts) - p1 * np.exp(-k * ts)) / (k - p1)
    assert np.max(np.abs(es - exact)) < 0.01
    assert np.all(es > 0)                                              # no overshoot (real poles)


@pytest.mark.parametrize("path, start", [
    ({"type": "line", "angle_deg": 0, "altitude_m": 50}, {"north_m": 0, "east_m": 200, "altitude_m": 50,
                                                           "heading_deg": 180}),
    ({"type": "circle", "radius_m": 80, "altitude_m": 50}, {"north_m": -280, "east_m": 0, "altitude_m": 50,
                                                             "heading_deg": 90}),
])
def test_converges_from_200_m_off_in_4_m_s_of_wind(path, start):
    """Reduced model, 4 m/s wind from the west.  Measured max error after 100 s: line
    1.9e-4 m (bound 5e-4 m; the field's pole is 0.19 1/s), circle 0.090 m (bound 0.25 m).
    The circle's sense is the mission's (direction +1: counter-clockwise, the angle seen
    from the centre decreasing)."""
    data = {"name": "vf", "model": "reduced", "initial_state": start, "path": path,
            "guidance": {"law": "vector_field"}, "wind": {"north_m_s": 0, "east_m_s": 4},
            "sim": {"duration_s": 200, "physics_rate_hz": 60}}
    res = fly_mission(mission_from_data(data, "vf.yaml"), SimOptions())
    st = res.log.runs[0].channels["state"]
    t, n, e = (np.asarray(st[k], float) for k in ("t_s", "north_m", "east_m"))
    err = np.abs(e) if path["type"] == "line" else np.abs(np.hypot(n, e) - 80.0)
    late = t > 100
    assert err[0] > 190 and np.max(err[late]) < (5e-4 if path["type"] == "line" else 0.25)
    if path["type"] == "circle":
        ang = np.unwrap(np.arctan2(e[late], n[late]))
        assert ang[-1] - ang[0] < -2 * math.pi
    else:
        assert n[-1] > n[late][0] + 500                                 # northwards along the line


def test_finite_commands_inside_the_roll_limit_from_random_and_degenerate_states():
    rng = np.random.default_rng(4)
    laws = [_line(17.0), _orbit(True), _orbit(False), _orbit(True, feed_forward=False)]
    for _ in range(300):
        st = _state(*rng.uniform(-500, 500, 2), rng.uniform(-180, 180), speed=rng.uniform(0.0, 25.0),
                    wind=tuple(rng.uniform(-12, 12, 2)))
        for law in laws:
            c = law.step(st).command
            assert c.is_finite() and abs(c.roll_rad) <= ROLL_LIMIT + 1e-12
    degenerate = [_state(speed=0.0), _state(n=0.0, e=0.0), _state(n=1e-9, speed=0.0),
                  _state(speed=4.0, wind=(-4.0, 0.0)),                     # zero ground speed, flying
                  _state(speed=4.0, heading_deg=90.0, wind=(0.0, -4.0))]
    for st in degenerate:
        for law in laws:
            out = law.step(st)
            assert out.command.is_finite() and abs(out.command.roll_rad) <= ROLL_LIMIT + 1e-12
    # on the orbit's centre the field is undefined: reported, and the course is held
    out = _orbit(True).step(_state(heading_deg=40.0))
    assert out.diagnostics.singular and out.command.roll_rad == pytest.approx(0.0, abs=1e-12)


def test_mission_geometry_direction_and_frame():
    base = {"name": "vf", "model": "reduced", "initial_state": {"north_m": 0, "east_m": 0, "altitude_m": 50,
                                                                "heading_deg": 0},
            "guidance": {"law": "vector_field"}, "sim": {"duration_s": 20}}
    law = build_law(mission_from_data({**base, "path": {"type": "line", "angle_deg": 30, "direction": -1,
                                                       "altitude_m": 50, "frame": {"origin_m": [10, 20],
                                                                                    "rotation_deg": 15}}}, "v.yaml"))
    assert math.degrees(law.path.chi_q) == pytest.approx(45.0 - 180.0)
    assert (law.path.rn, law.path.re) == pytest.approx((10.0, 20.0))
    law = build_law(mission_from_data({**base, "path": {"type": "circle", "radius_m": 60, "direction": 1,
                                                       "center_m": [5, 0]}}, "v.yaml"))
    assert law.path.sense == -1.0 and law.path.radius_m == 60.0 and law.path.cn == 5.0
    from uavguide.errors import MissionError

    with pytest.raises(MissionError, match="law 'vector_field' flies paths on a fixed frame"):
        mission_from_data({**base, "path": {"type": "circle", "radius_m": 80, "frame": {"velocity_m_s": [1, 0]}}},
                          "v.yaml")
    with pytest.raises(MissionError):
        mission_from_data({**base, "path": {"type": "ellipse", "semi_major_m": 80, "semi_minor_m": 40}}, "v.yaml")

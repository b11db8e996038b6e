"""The nonlinear (d, theta - phi) path following of Tsourdos, Shanmugavel and White
(``uavguide.guidance.nonlinear_dubins``) against the book's error dynamics (eqs. 5.18-5.20),
computed here, the law's Lyapunov function and linearisation, and the physics of flying a path."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavguide.commands import G_M_S2, OuterLoopConfig
from uavguide.guidance.nonlinear_dubins import NonlinearDubinsLaw
from uavguide.mission.loader import mission_from_data
from uavguide.paths import query as Q
from uavguide.paths.spec import path_from_spec
from uavguide.sim.runner import SimOptions, fly_mission
from uavguide.sim.unicycle import UnicycleModel
from uavguide.summary import flight_summary
from builders import state as _state     # level, wings level, 50 m up

OUTER = OuterLoopConfig(roll_limit_rad=math.radians(45.0))
V = 11.5
ROLL_LIMIT = math.radians(45.0)


def _law(spec, **kw):
    return NonlinearDubinsLaw(Q.query_for_path2d(path_from_spec({"altitude_m": 50.0, **spec})), outer=OUTER, **kw)


def test_the_turn_rate_is_the_law_on_the_books_error_dynamics_and_w_decreases():
    """At random states beside a clockwise circle (still air): d and theta - phi at the radial foot,
    V_c = V cos(theta - phi) / (1 - kappa d) (eq. 5.20), the command omega = kappa V_c - k_d V sigma(d)
    - k_e sin e with k_d = (2 pi / 15)^2 / V^2, k_e = 2 0.8 (2 pi / 15), d_b = k_e sin 60 / (k_d V);
    with d_dot = V sin e (5.18) and e_dot = omega - kappa V_c (5.19), W_dot = -k_e sin^2 e."""
    rng = np.random.default_rng(3)
    R = 80.0
    w = 2 * math.pi / 15.0
    k_d, k_e = w * w / V ** 2, 2 * 0.8 * w
    d_b = k_e * math.sin(math.radians(60)) / (k_d * V)
    assert d_b == pytest.approx(38.0, abs=0.5)
    for _ in range(20):
        ang = rng.uniform(-math.pi, math.pi)
        r = R + rng.uniform(-60, 120)
        n, e = r * math.cos(ang), r * math.sin(ang)
        course = ang + math.pi / 2 + rng.uniform(-1.3, 1.3)
        out = _law({"type": "circle", "radius_m": R, "direction": -1}).step(_state(n, e, math.degrees(course)))
        kappa = 1.0 / R                                 # clockwise: right turns; the centre on the right
        d = R - r                                       # right of travel = towards the centre
        err = math.remainder(course - (ang + math.pi / 2), 2 * math.pi)
        vc = V * math.cos(err) / max(1 - kappa * d, 0.2)
        sig = d_b * math.tanh(d / d_b)
        omega = kappa * vc - k_d * V * sig - k_e * math.sin(err)
        assert out.command.heading_rate_cmd_rad_s == pytest.approx(omega, rel=1e-6, abs=1e-9)
        wdot = k_d * sig * V * math.sin(err) + math.sin(err) * (omega - kappa * vc)
        assert wdot == pytest.approx(-k_e * math.sin(err) ** 2, abs=1e-12)


def test_on_a_line_the_small_error_response_has_the_period_and_damping_asked_for():
    """From 2 m off a northbound line on the unicycle: d_ddot + k_e d_dot + k_d V^2 d = 0 with
    natural period 15 s and damping 0.8; measured largest difference 0.12 % of the start."""
    T, zeta, e0 = 15.0, 0.8, 2.0
    law = _law({"type": "line", "angle_deg": 0}, period_s=T, damping=zeta)
    m = UnicycleModel(north_m=0.0, east_m=e0, altitude_m=50.0, heading_rad=0.0, speed_m_s=V)
    ts, es = [], []
    for _ in range(60 * 60):
        st = m.state()
        ts.append(st.t_s)
        es.append(st.east_m)
        m.step(law.step(st).command, 1 / 60)
    ts, es = np.array(ts), np.array(es)
    w = 2 * math.pi / T
    wd = w * math.sqrt(1 - zeta ** 2)
    exact = e0 * np.exp(-zeta * w * ts) * (np.cos(wd * ts) + zeta / math.sqrt(1 - zeta ** 2) * np.sin(wd * ts))
    assert np.max(np.abs(es - exact)) < 0.004 * e0


def test_equilibrium_on_the_path_with_its_course():
    assert _law({"type": "line", "angle_deg": 0}).step(_state()).command.roll_rad == pytest.approx(0.0, abs=1e-12)
    R = 80.0
    right = _law({"type": "circle", "radius_m": R, "direction": -1}).step(_state(n=R, heading_deg=90.0))
    left = _law({"type": "circle", "radius_m": R, "direction": 1}).step(_state(n=R, heading_deg=-90.0))
    assert right.command.roll_rad == pytest.approx(math.atan(V ** 2 / (G_M_S2 * R)), rel=1e-6)
    assert left.command.roll_rad == pytest.approx(-math.atan(V ** 2 / (G_M_S2 * R)), rel=1e-6)


def test_mirror_symmetry():
    """Reflect path and state about the North axis: every roll command over 60 s changes sign."""
    m1 = UnicycleModel(north_m=-150.0, east_m=40.0, altitude_m=50.0, heading_rad=0.3, speed_m_s=V)
    m2 = UnicycleModel(north_m=-150.0, east_m=-40.0, altitude_m=50.0, heading_rad=-0.3, speed_m_s=V)
    a = _law({"type": "circle", "radius_m": 80.0, "direction": -1, "center_m": [0, 30]})
    b = _law({"type": "circle", "radius_m": 80.0, "direction": 1, "center_m": [0, -30]})
    rolls = []
    for _ in range(3600):
        o1, o2 = a.step(m1.state()), b.step(m2.state())
        rolls.append((o1.command.roll_rad, o2.command.roll_rad))
        m1.step(o1.command, 1 / 60)
        m2.step(o2.command, 1 / 60)
    r = np.array(rolls)
    assert r[:, 0].min() < -0.1 and r[:, 0].max() > 0.15        # turned both ways (measured -0.12, +0.30)
    assert np.max(np.abs(r[:, 0] + r[:, 1])) < 1e-6


@pytest.mark.parametrize("path, start, bound", [
    ({"type": "line", "angle_deg": 0, "altitude_m": 50}, {"north_m": 0, "east_m": 200, "altitude_m": 50,
                                                           "heading_deg": 180}, 4e-9),
    ({"type": "circle", "radius_m": 80, "altitude_m": 50}, {"north_m": -280, "east_m": 0, "altitude_m": 50,
                                                             "heading_deg": 90}, 0.7),
])
def test_converges_from_200_m_off_in_4_m_s_of_wind(path, start, bound):
    """Reduced model, 4 m/s from the west: measured max error after 100 s 1.3e-9 m (line) and
    0.28 m (circle)."""
    data = {"name": "nd", "model": "reduced", "initial_state": start, "path": path,
            "guidance": {"law": "nonlinear_dubins"}, "wind": {"north_m_s": 0, "east_m_s": 4},
            "sim": {"duration_s": 200, "physics_rate_hz": 60}}
    res = fly_mission(mission_from_data(data, "nd.yaml"), SimOptions())
    st = res.log.runs[0].channels["state"]
    t, n, e = (np.asarray(st[k], float) for k in ("t_s", "north_m", "east_m"))
    err = np.abs(e) if path["type"] == "line" else np.abs(np.hypot(n, e) - 80.0)
    assert err[0] > 190 and np.max(err[t > 100]) < bound


def test_commands_are_finite_and_inside_the_roll_limit_from_random_and_degenerate_states():
    rng = np.random.default_rng(11)
    for spec in ({"type": "line", "angle_deg": 30}, {"type": "circle", "radius_m": 80.0}):
        for _ in range(100):
            st = _state(*rng.uniform(-600, 600, 2), rng.uniform(-180, 180), speed=rng.uniform(0, 20),
                        wind=tuple(rng.uniform(-8, 8, 2)))
            c = _law(spec).step(st).command
            assert c.is_finite() and abs(c.roll_rad) <= ROLL_LIMIT + 1e-12
    for st in (_state(speed=V, wind=(-V, 0.0)), _state(speed=0.0), _state(n=0.0, e=0.0, heading_deg=45.0)):
        c = _law({"type": "circle", "radius_m": 80.0}).step(st).command
        assert c.is_finite() and abs(c.roll_rad) <= ROLL_LIMIT + 1e-12


def test_a_closed_dubins_airplane_loop_through_waypoints():
    """Four waypoints (400 m square, 50-60 m altitude), the Dubins-airplane planner's lines and
    helices, 4 m/s wind, reduced model, 300 s: measured steady cross-track RMS 2.61 m, max 13.9 m
    (the minimum-radius turns: their curvature cannot be held over the ground down-wind)."""
    data = {"name": "ndw", "model": "reduced",
            "initial_state": {"north_m": -200, "east_m": -30, "altitude_m": 50, "heading_deg": 0},
            "path": {"type": "waypoints", "waypoints_m": [[0, 0, 50], [400, 0, 60], [400, 400, 60], [0, 400, 50]],
                     "closed": True},
            "guidance": {"law": "nonlinear_dubins"}, "wind": {"north_m_s": 0, "east_m_s": 4},
            "sim": {"duration_s": 300, "physics_rate_hz": 60}}
    s = flight_summary(fly_mission(mission_from_data(data, "ndw.yaml"), SimOptions()))
    assert s["status"] == "completed"
    assert s["steady_cross_track_rms_m"] < 6.0 and s["steady_vertical_rms_m"] < 0.05     # measured 2.61, 0.017


def test_an_open_primitives_path_is_flown_to_its_end():
    """A line then a 180 deg right helix climbing 5 deg, given as primitives, still air: the
    flight ends at the path's end (path_complete) within 0.5 m of it."""
    data = {"name": "ndp", "model": "reduced",
            "initial_state": {"north_m": -50, "east_m": 10, "altitude_m": 50, "heading_deg": 0},
            "path": {"type": "primitives", "segments": [
                {"kind": "line", "start_m": [0, 0, 50], "course_deg": 0, "flight_path_deg": 0, "length_m": 200},
                {"kind": "helix", "center_m": [200, 60], "radius_m": 60, "direction": 1, "start_angle_deg": 270,
                 "start_altitude_m": 50, "flight_path_deg": 5, "turn_deg": 180}]},
            "guidance": {"law": "nonlinear_dubins"}, "sim": {"duration_s": 200, "physics_rate_hz": 60}}
    res = fly_mission(mission_from_data(data, "ndp.yaml"), SimOptions())
    run = res.log.runs[0]
    assert run.status == "path_complete"
    st = run.channels["state"]
    n, e = float(st["north_m"][-1]), float(st["east_m"][-1])
    assert math.hypot(n - 200.0, e - 120.0) < 0.5           # measured 0.13 m


def test_a_path_on_a_moving_frame_and_a_path_type_it_does_not_fly_are_refused():
    from uavguide.errors import MissionError

    data = {"name": "nd", "model": "reduced", "initial_state": {"north_m": 0, "east_m": 0, "altitude_m": 50,
                                                             "heading_deg": 0},
            "path": {"type": "circle", "radius_m": 80, "altitude_m": 50,
                     "frame": {"origin_m": [0, 0], "velocity_m_s": [0, 1]}},
            "guidance": {"law": "nonlinear_dubins"}, "sim": {"duration_s": 10}}
    with pytest.raises((MissionError, ValueError), match="fixed frame"):
        mission_from_data(data, "nd.yaml")
    data["path"] = {"type": "ellipse", "semi_major_m": 150.0, "semi_minor_m": 80.0, "altitude_m": 50}
    with pytest.raises((MissionError, ValueError), match="nonlinear_dubins"):
        mission_from_data(data, "nd.yaml")

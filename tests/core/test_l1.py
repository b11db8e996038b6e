"""ArduPlane's L1 guidance (``uavguide.guidance.l1``) against Park, Deyst and How's closed forms
and ArduPlane's documented meaning of its parameters."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavguide.commands import G_M_S2, OuterLoopConfig
from uavguide.guidance.l1 import L1Law, Leg, Loiter, l1_distance_m
from uavguide.laws import build_law
from uavguide.mission.loader import mission_from_data
from uavguide.sim.runner import SimOptions, fly_mission
from uavguide.sim.unicycle import UnicycleModel
from uavguide.types import VehicleState

OUTER = OuterLoopConfig(roll_limit_rad=math.radians(45.0))
V = 11.5


def _state(n=0.0, e=0.0, course_deg=0.0, speed=V, t=0.0, alt=50.0):
    c = math.radians(course_deg)
    return VehicleState(t, n, e, -alt, speed * math.cos(c), speed * math.sin(c), 0.0, 0.0, 0.0, c,
                        0.0, 0.0, 0.0, speed)


def _north_line(**kw):
    return L1Law([Leg((0.0, 0.0), (1.0, 0.0), 50.0, 50.0, infinite=True)], outer=OUTER, **kw)


def test_the_l1_distance_and_the_lateral_acceleration_are_parks():
    """L1 = zeta T V_g / pi (46.67 m at 17 s, 0.75, 11.5 m/s); 10 m right of a northbound line,
    flying north: nu = asin(-10 / L1), a = 4 zeta^2 V^2 / L1 sin(nu), bank atan(a / g)."""
    l1 = 0.75 * 17.0 * V / math.pi
    assert l1_distance_m(17.0, 0.75, V) == pytest.approx(l1, rel=1e-12)
    out = _north_line(xtrack_i=0.0).step(_state(e=10.0))
    a = 4 * 0.75 ** 2 * V ** 2 / l1 * math.sin(math.asin(-10.0 / l1))          # -1.366 m/s^2: turn left
    assert out.command.roll_rad == pytest.approx(math.atan(a / G_M_S2), rel=1e-9)
    assert out.command.roll_rad < 0
    # the angle to the L1 point is capped at 45 degrees: 100 m off asks what 33 m off asks
    far = _north_line(xtrack_i=0.0).step(_state(e=100.0)).command.roll_rad
    cap = 4 * 0.75 ** 2 * V ** 2 / l1 * math.sin(-math.pi / 4)
    assert far == pytest.approx(math.atan(cap / G_M_S2), rel=1e-9)


def test_on_a_line_the_closed_loop_has_the_period_and_damping_asked_for():
    """Linearised about the line, a = 4 zeta^2 V^2 / L1 (e / L1 + e_dot / V) with L1 = zeta T V / pi
    is e_ddot + 2 zeta w e_dot + w^2 e = 0 with w = 2 pi / T: NAVL1_PERIOD and NAVL1_DAMPING are the
    response's undamped period and damping ratio.  Flown on the kinematic unicycle from 2 m off:
    the first overshoot and the time of the first zero crossing are the closed forms'."""
    T, zeta, e0 = 17.0, 0.75, 2.0
    law = _north_line(period_s=T, damping=zeta, xtrack_i=0.0)
    m = UnicycleModel(north_m=0.0, east_m=e0, altitude_m=50.0, heading_rad=0.0, speed_m_s=V)
    dt, ts, es = 1 / 60, [], []
    for k in range(int(60 / dt)):
        st = m.state()
        ts.append(st.t_s)
        es.append(st.east_m)
        m.step(law.step(st).command, dt)
    ts, es = np.array(ts), np.array(es)
    w = 2 * math.pi / T
    wd = w * math.sqrt(1 - zeta ** 2)
    exact = e0 * np.exp(-zeta * w * ts) * (np.cos(wd * ts) + zeta / math.sqrt(1 - zeta ** 2) * np.sin(wd * ts))
    first_zero = ts[np.argmax(es < 0)]
    exact_zero = (math.pi - math.atan2(math.sqrt(1 - zeta ** 2), zeta)) / wd       # cos + (z/sqrt) sin = 0
    assert first_zero == pytest.approx(exact_zero, rel=0.02)                        # 9.93 s
    overshoot = -es.min() / e0
    assert overshoot == pytest.approx(math.exp(-math.pi * zeta / math.sqrt(1 - zeta ** 2)), rel=0.1)   # 2.8 %
    assert np.max(np.abs(es - exact)) < 0.02 * e0                                   # the whole response


def test_on_the_loiter_circle_the_command_is_the_centripetal_acceleration():
    """On the circle at the circle's speed and direction, a = V^2 / R (the PD terms vanish): bank
    atan(V^2 / (g R)) towards the centre, right for clockwise, left for counter-clockwise."""
    R = 80.0
    for clockwise, course in ((True, 90.0), (False, -90.0)):          # at the north point of the circle
        law = L1Law(Loiter((0.0, 0.0), R, clockwise, 50.0), outer=OUTER)
        roll = law.step(_state(n=R, course_deg=course)).command.roll_rad
        assert roll == pytest.approx((1 if clockwise else -1) * math.atan(V ** 2 / (G_M_S2 * R)), rel=1e-9)


def test_outside_the_circle_it_captures_then_loiters_in_wind():
    """From 250 m out in 4 m/s of wind on the reduced model: captured and held within 1.5 m
    (measured steady RMS 0.45 m, max 1.15 m), the right way round."""
    data = {"name": "l1", "model": "reduced", "initial_state": {"north_m": -250, "east_m": -30, "altitude_m": 50,
                                                                "heading_deg": 0},
            "path": {"type": "circle", "radius_m": 80, "altitude_m": 50, "direction": -1},
            "guidance": {"law": "l1"}, "wind": {"north_m_s": 0, "east_m_s": 4},
            "sim": {"duration_s": 240, "physics_rate_hz": 60}}
    res = fly_mission(mission_from_data(data, "l1.yaml"), SimOptions())
    st = res.log.runs[0].channels["state"]
    t, n, e = (np.asarray(st[k], float) for k in ("t_s", "north_m", "east_m"))
    r = np.hypot(n, e)
    late = t > 120
    assert np.sqrt(np.mean((r[late] - 80.0) ** 2)) < 1.0 and np.max(np.abs(r[late] - 80.0)) < 2.5
    ang = np.unwrap(np.arctan2(e[late], n[late]))
    assert ang[-1] - ang[0] > 2 * math.pi                       # clockwise seen from above: east of north
    # the wind the aircraft felt was the mission's (ground minus air velocity)
    air = res.log.runs[0].channels["air"]
    felt_e = np.asarray(st["v_east_m_s"], float) - np.asarray(air["air_v_east_m_s"], float)
    felt_n = np.asarray(st["v_north_m_s"], float) - np.asarray(air["air_v_north_m_s"], float)
    assert np.max(np.abs(felt_e - 4.0)) < 1e-6 and np.max(np.abs(felt_n)) < 1e-6


def test_waypoint_legs_switch_and_an_open_path_completes():
    data = {"name": "l1w", "model": "reduced", "initial_state": {"north_m": -100, "east_m": -20, "altitude_m": 50,
                                                                 "heading_deg": 0},
            "path": {"type": "waypoints", "waypoints_m": [[0, 0, 50], [400, 0, 70], [400, 400, 70]]},
            "guidance": {"law": "l1"}, "sim": {"duration_s": 200, "physics_rate_hz": 60}}
    m = mission_from_data(data, "l1w.yaml")
    assert m.guidance.waypoint_radius_m == pytest.approx(V ** 2 / (G_M_S2 * math.tan(math.radians(45))))
    res = fly_mission(m, SimOptions())
    run = res.log.runs[0]
    assert run.status == "path_complete"
    st, ex = run.channels["state"], run.channels["l1"]
    t = np.asarray(st["t_s"], float)
    assert t[-1] < 200 * 0.5                                     # ended at the path's end, not the duration
    legs = np.asarray(ex["leg_index"], float)
    assert set(np.unique(legs)) == {0.0, 1.0} and np.all(np.diff(legs) >= 0)
    # on the second leg's middle, east of the first: 70 m above home, on the leg (N = 400)
    mid = (legs == 1) & (np.asarray(st["east_m"]) > 150) & (np.asarray(st["east_m"]) < 300)
    assert np.max(np.abs(np.asarray(st["north_m"])[mid] - 400.0)) < 3.0
    assert np.max(np.abs(-np.asarray(st["down_m"])[mid] - 70.0)) < 1.0


def test_far_behind_the_first_waypoint_it_steers_at_it():
    """More than L1 from A and behind it: the command is the L1 turn towards A itself."""
    law = L1Law([Leg((0.0, 0.0), (400.0, 0.0), 50.0, 50.0)], outer=OUTER, xtrack_i=0.0)
    out = law.step(_state(n=-300.0, e=0.0, course_deg=90.0))     # heading east, A due north
    l1 = l1_distance_m(17.0, 0.75, V)
    a = 4 * 0.75 ** 2 * V ** 2 / l1 * math.sin(-math.pi / 2)     # A is 90 deg to the left
    assert out.command.roll_rad == pytest.approx(max(-math.radians(45), math.atan(a / G_M_S2)), rel=1e-9)


def test_degenerate_states_give_finite_commands():
    law = L1Law(Loiter((0.0, 0.0), 80.0, True, 50.0), outer=OUTER)
    for st in (_state(speed=0.0), _state(n=0.0, e=0.0), _state(n=1e-9, speed=0.0)):
        c = law.step(st).command
        assert c.is_finite() and abs(c.roll_rad) <= math.radians(45) + 1e-12
    line = _north_line()
    assert line.step(_state(e=5.0, speed=0.0)).command.is_finite()


def test_a_moving_frame_is_refused_at_load():
    data = {"name": "l1", "model": "reduced", "initial_state": {"north_m": 0, "east_m": 0, "altitude_m": 50,
                                                                "heading_deg": 0},
            "path": {"type": "circle", "radius_m": 80, "frame": {"velocity_m_s": [1, 0]}},
            "guidance": {"law": "l1"}, "sim": {"duration_s": 20}}
    from uavguide.errors import MissionError

    with pytest.raises(MissionError, match="path.frame.velocity_m_s: law 'l1' flies paths on a fixed frame"):
        mission_from_data(data, "l1.yaml")


def test_a_line_on_a_rotated_frame_and_reversed_is_flown_the_right_way():
    data = {"name": "l1", "model": "reduced", "initial_state": {"north_m": 0, "east_m": 0, "altitude_m": 50,
                                                                "heading_deg": 0},
            "path": {"type": "line", "angle_deg": 30, "direction": -1, "altitude_m": 50,
                     "frame": {"origin_m": [10, 20], "rotation_deg": 15}},
            "guidance": {"law": "l1"}, "sim": {"duration_s": 20}}
    law = build_law(mission_from_data(data, "l1.yaml"))
    leg = law.legs[0]
    assert math.degrees(math.atan2(leg.ty, leg.tx)) == pytest.approx(45.0 - 180.0)
    assert (leg.ax, leg.ay) == pytest.approx((10.0, 20.0))

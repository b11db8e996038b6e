"""Carrot chasing (``uavguide.guidance.carrot``) against the algorithm of Tsourdos, Shanmugavel
and White (Cooperative Path Planning of Unmanned Aerial Vehicles, ch. 5) and Sujit, Saripalli
and Sousa (2014), with the carrot's closed forms on a line and a circle written out here, and
against the physics of holding a line or a circle."""

from __future__ import annotations

import math

import numpy as np
import builders
import pytest

from uavguide.commands import G_M_S2, OuterLoopConfig
from uavguide.guidance.carrot import CarrotLaw
from uavguide.mission.loader import mission_from_data
from uavguide.paths import query as Q
from uavguide.paths.spec import path_from_spec
from uavguide.sim.runner import SimOptions, fly_mission
from uavguide.sim.unicycle import UnicycleModel
from uavguide.summary import flight_summary
from uavguide.types import VehicleState

OUTER = OuterLoopConfig(roll_limit_rad=math.radians(45.0))
V = 11.5
ROLL_LIMIT = math.radians(45.0)
R_MIN = V * V / (G_M_S2 * math.tan(ROLL_LIMIT))     # 13.49 m
DELTA = 2.0 * R_MIN                                  # the default look-ahead, 26.97 m


_state = builders.state      # ground velocity = airspeed along the heading + wind (tests/builders.py)


def _gain(delta):
    """The gain derived in docs/carrot.md, written out here: kappa = 2 V_a / delta."""
    return 2.0 * V / delta


def _law(spec, delta=DELTA, gain=None, **kw):
    query = Q.query_for_path2d(path_from_spec({"altitude_m": 50.0, **spec}))
    return CarrotLaw(query, outer=OUTER, look_ahead_m=delta,
                     gain_1_s=_gain(delta) if gain is None else gain, **kw)


def _circle(direction, radius=80.0, center=(0.0, 0.0), **kw):
    return _law({"type": "circle", "radius_m": radius, "center_m": list(center), "direction": direction}, **kw)


def test_the_carrot_is_delta_ahead_along_the_path():
    """Line (course chi_q through r): carrot = r + ((p - r) . q + delta) q.  Circle (centre c,
    radius R, lambda = +1 clockwise = -direction): carrot = c + R (cos, sin)(theta + lambda delta / R),
    theta = atan2(p_E - c_E, p_N - c_N) (Sujit et al.'s angular look-ahead)."""
    rng = np.random.default_rng(1)
    for _ in range(40):
        ang = rng.uniform(-180, 180)
        rn, re, pn, pe = rng.uniform(-300, 300, 4)
        delta = rng.uniform(5, 100)
        law = _law({"type": "line", "angle_deg": ang, "point_m": [rn, re]}, delta=delta)
        _, c = law.carrot(_state(pn, pe))
        q = (math.cos(math.radians(ang)), math.sin(math.radians(ang)))
        along = (pn - rn) * q[0] + (pe - re) * q[1] + delta
        assert (c.north_m, c.east_m) == pytest.approx((rn + along * q[0], re + along * q[1]), abs=1e-9)
    for _ in range(40):
        cn, ce = rng.uniform(-100, 100, 2)
        R = rng.uniform(20, 200)
        direction = int(rng.choice([-1, 1]))
        delta = rng.uniform(5, 2 * R)
        th = rng.uniform(-math.pi, math.pi)
        d = rng.uniform(0.2, 3.0) * R
        pn, pe = cn + d * math.cos(th), ce + d * math.sin(th)
        _, c = _circle(direction, R, (cn, ce), delta=delta).carrot(_state(pn, pe))
        a = th - direction * delta / R
        assert (c.north_m, c.east_m) == pytest.approx((cn + R * math.cos(a), ce + R * math.sin(a)), abs=1e-6)


def test_the_command_is_the_gain_times_the_line_of_sight_angle_from_the_course():
    """30 m right of a north line, flying north in still air: psi_d = atan2(delta, -30) seen
    from the vehicle, psi_dot = kappa (psi_d - chi), bank atan(psi_dot V / g) - to the left."""
    out = _law({"type": "line", "angle_deg": 0}).step(_state(n=10.0, e=30.0))
    psi_d = math.atan2(-30.0, DELTA)
    u = _gain(DELTA) * psi_d
    assert out.command.heading_rate_cmd_rad_s == pytest.approx(u, rel=1e-12)
    assert out.command.roll_rad == pytest.approx(math.atan(u * V / G_M_S2), rel=1e-12) and u < 0
    # far off, beyond the rate the roll limit allows: the roll limit, reported as saturated
    out = _law({"type": "line", "angle_deg": 0}).step(_state(e=500.0, heading_deg=90.0))
    assert out.command.roll_rad == pytest.approx(-ROLL_LIMIT) and out.command.roll_saturated


def test_in_wind_the_course_not_the_heading_points_at_the_carrot():
    """Crabbing into a 5 m/s crosswind with the ground track straight at the carrot: nothing to
    correct, although the nose points 25 deg off it.  With the heading in place of the course
    (the no-wind form) the command would be kappa times that 25 deg."""
    law = _law({"type": "line", "angle_deg": 0})
    crab = math.asin(5.0 / V)                                       # heading west of north by this
    st = _state(e=0.0, heading_deg=-math.degrees(crab), wind=(0.0, 5.0))
    assert st.v_east_m_s == pytest.approx(0.0, abs=1e-12)
    assert abs(st.yaw_rad) > math.radians(25)
    out = law.step(st)
    assert out.command.roll_rad == pytest.approx(0.0, abs=1e-12)
    # and the course rate becomes a heading rate through psi_dot = chi_dot V_g / (V_a cos(chi - psi))
    st = _state(e=3.0, heading_deg=0.0, wind=(5.0, 2.0))
    out = _law({"type": "line", "angle_deg": 0}).step(st)
    chi = math.atan2(st.v_east_m_s, st.v_north_m_s)
    vg = math.hypot(st.v_north_m_s, st.v_east_m_s)
    kappa = _gain(DELTA) * vg / V                      # scheduled by the ground speed
    chi_dot = kappa * math.remainder(math.atan2(-3.0, DELTA) - chi, 2 * math.pi)
    assert out.diagnostics.course_rate_cmd_rad_s == pytest.approx(chi_dot, rel=1e-12)
    assert out.command.heading_rate_cmd_rad_s == pytest.approx(chi_dot * vg / (V * math.cos(chi - st.yaw_rad)),
                                                               rel=1e-12)
    assert not out.command.roll_saturated and vg / (V * math.cos(chi - st.yaw_rad)) > 1.4


def test_on_the_line_with_its_course_in_still_air_there_is_no_correction():
    for ang in (0.0, 30.0, -120.0):
        a = math.radians(ang)
        law = _law({"type": "line", "angle_deg": ang})
        out = law.step(_state(n=40 * math.cos(a), e=40 * math.sin(a), heading_deg=ang))
        assert out.command.roll_rad == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("direction", [1, -1])
@pytest.mark.parametrize("delta", [DELTA, 15.0, 60.0])
def test_on_the_circle_in_still_air_the_default_gain_gives_exactly_the_centripetal_bank(direction, delta):
    """On the circle with its tangent course, the carrot is delta / (2 R) inside the tangent
    (the inscribed angle) and kappa = 2 V / delta turns that into V / R: the bank is
    atan(V^2 / (g R)) into the turn, for any look-ahead.  Another gain would not hold it."""
    R = 80.0
    sign = -direction                                                # clockwise (-1): right turns
    st = _state(n=R, e=0.0, heading_deg=90.0 * sign)
    roll = _circle(direction, R, delta=delta).step(st).command.roll_rad
    assert roll == pytest.approx(sign * math.atan(V * V / (G_M_S2 * R)), rel=1e-9)
    other = _circle(direction, R, delta=delta, gain=1.5 * _gain(delta)).step(st).command.roll_rad
    assert abs(other - roll) > 0.05


@pytest.mark.parametrize("wind", [(0.0, 4.0), (-4.0, 3.0), (5.0, 0.0)])
def test_in_wind_the_scheduled_gain_turns_the_course_at_the_circles_rate(wind):
    """On the circle, ground velocity along it (V_g = w_t + sqrt(V_a^2 - w_n^2)): the course rate
    asked for is V_g / R at every point, the rate that keeps the ground track on the circle.
    Unscheduled (kappa = 2 V_a / delta) it is V_a / R, which is not."""
    R = 80.0
    for th in np.linspace(0.0, 2 * math.pi, 7)[:-1]:
        n, e = R * math.cos(th), R * math.sin(th)
        chi = th + math.pi / 2                                        # clockwise (direction -1)
        t = (math.cos(chi), math.sin(chi))
        w_t = t[0] * wind[0] + t[1] * wind[1]
        w_n = t[0] * wind[1] - t[1] * wind[0]
        vg = w_t + math.sqrt(V * V - w_n * w_n)
        an, ae = vg * t[0] - wind[0], vg * t[1] - wind[1]
        st = VehicleState(0.0, n, e, -50.0, vg * t[0], vg * t[1], 0.0, 0.0, 0.0, math.atan2(ae, an),
                          0.0, 0.0, 0.0, V, wind[0], wind[1], 0.0)
        out = _circle(-1, R).step(st)
        assert out.diagnostics.course_rate_cmd_rad_s == pytest.approx(vg / R, rel=1e-9)
        fixed = _circle(-1, R, ground_speed_scheduled=False).step(st)
        assert fixed.diagnostics.course_rate_cmd_rad_s == pytest.approx(V / R, rel=1e-9)


def test_the_linearised_loop_about_a_line_has_damping_one_over_root_two():
    """About the line, psi_d - chi = -atan(e / delta) - (chi - chi_q), e' = V sin(chi - chi_q):
    e'' + kappa e' + (kappa V / delta) e = 0; with kappa = 2 V / delta, w_n = sqrt(2) V / delta
    and zeta = 1/sqrt(2).  From 2 m off, flying along the line, on the kinematic unicycle.
    Measured: max deviation from the closed form 0.0033 m (bound 0.01 m), overshoot 4.31 %."""
    law = _law({"type": "line", "angle_deg": 0})
    e0 = 2.0
    m = UnicycleModel(north_m=0.0, east_m=e0, altitude_m=50.0, heading_rad=0.0, speed_m_s=V)
    dt, ts, es = 1 / 60, [], []
    for _ in range(int(30 / dt)):
        st = m.state()
        ts.append(st.t_s)
        es.append(st.east_m)
        m.step(law.step(st).command, dt)
    ts, es = np.array(ts), np.array(es)
    zeta, wn = 1 / math.sqrt(2), math.sqrt(2) * V / DELTA
    wd = wn * math.sqrt(1 - zeta ** 2)
    exact = e0 * np.exp(-zeta * wn * ts) * (np.cos(wd * ts) + zeta / math.sqrt(1 - zeta ** 2) * np.sin(wd * ts))
    assert np.max(np.abs(es - exact)) < 0.01
    assert -es.min() / e0 == pytest.approx(math.exp(-math.pi), rel=0.1)       # overshoot exp(-pi) = 4.3 %


def test_mirror_symmetry():
    """Reflect the world across the north axis (east -> -east, courses -> -courses, wind
    mirrored; a clockwise circle becomes counter-clockwise): the roll command changes sign."""
    rng = np.random.default_rng(3)
    turned = 0
    for _ in range(60):
        n, e = rng.uniform(-250, 250, 2)
        h = rng.uniform(-180, 180)
        w = rng.uniform(-5, 5, 2)
        a = _law({"type": "line", "angle_deg": 0}).step(_state(n, e, h, wind=(w[0], w[1]))).command.roll_rad
        b = _law({"type": "line", "angle_deg": 0}).step(_state(n, -e, -h, wind=(w[0], -w[1]))).command.roll_rad
        assert b == pytest.approx(-a, abs=1e-9)
        a = _circle(-1).step(_state(n, e, h, wind=(w[0], w[1]))).command.roll_rad
        b = _circle(1).step(_state(n, -e, -h, wind=(w[0], -w[1]))).command.roll_rad
        assert b == pytest.approx(-a, abs=1e-9)
        turned += abs(a) > 0.1
    assert turned > 30


@pytest.mark.parametrize("path, start, bound", [
    ({"type": "line", "angle_deg": 0, "altitude_m": 50}, {"north_m": 0, "east_m": 200, "altitude_m": 50,
                                                           "heading_deg": 180}, 1e-5),
    ({"type": "circle", "radius_m": 80, "altitude_m": 50}, {"north_m": -280, "east_m": 0, "altitude_m": 50,
                                                             "heading_deg": 90}, 0.3),
])
def test_converges_from_200_m_off_in_4_m_s_of_wind(path, start, bound):
    """Reduced model, 4 m/s wind from the west, default gains.  Measured max error after 60 s:
    line 4.3e-6 m (bound 1e-5 m), circle 0.137 m (bound 0.3 m), the right way round."""
    data = {"name": "carrot", "model": "reduced", "initial_state": start, "path": path,
            "guidance": {"law": "carrot"}, "wind": {"north_m_s": 0, "east_m_s": 4},
            "sim": {"duration_s": 200, "physics_rate_hz": 60}}
    res = fly_mission(mission_from_data(data, "carrot.yaml"), SimOptions())
    st = res.log.runs[0].channels["state"]
    t, n, e = (np.asarray(st[k], float) for k in ("t_s", "north_m", "east_m"))
    err = np.abs(e) if path["type"] == "line" else np.abs(np.hypot(n, e) - 80.0)
    late = t > 60
    assert err[0] > 190 and np.max(err[late]) < bound
    if path["type"] == "circle":                                     # direction +1: counter-clockwise
        ang = np.unwrap(np.arctan2(e[late], n[late]))
        assert ang[-1] - ang[0] < -2 * math.pi
    else:
        assert n[-1] > n[late][0] + 500


def test_the_seed_sinusoid_in_wind_and_the_ground_speed_schedule():
    """The seed sinusoid (A 50 m, omega 0.0251 rad/m: radius of curvature down to 31.8 m) in
    4 m/s of crosswind, 300 s, default gains.  Measured steady RMS / max 0.71 / 1.42 m (bounds
    1.5 / 3.0 m): the carrot cuts the bends.  Without the ground-speed schedule the circle in
    wind is measured at 1.12 / 1.54 m against 0.091 / 0.137 m with it (bounds: RMS < 0.25 m with it,
    more than 4x that without)."""
    base = {"model": "reduced", "wind": {"north_m_s": 0, "east_m_s": 4},
            "sim": {"duration_s": 300, "physics_rate_hz": 60}}
    data = {**base, "name": "carrot_sin",
            "initial_state": {"north_m": 0, "east_m": 0, "altitude_m": 50, "heading_deg": 0},
            "path": {"type": "sinusoid", "amplitude_m": 50, "omega_rad_m": 0.0251, "direction": -1, "altitude_m": 50,
                     "frame": {"origin_m": [37.53, 73], "rotation_deg": -90}},
            "guidance": {"law": "carrot"}, "geofence": {"radius_m": 4000, "min_altitude_m": 10, "max_altitude_m": 300}}
    s = flight_summary(fly_mission(mission_from_data(data, "s.yaml"), SimOptions()))
    assert s["steady_cross_track_rms_m"] < 1.5 and s["steady_cross_track_max_m"] < 3.0
    rms = {}
    for sched in (True, False):
        circ = {**base, "name": "carrot_c", "initial_state": {"north_m": -200, "east_m": -30, "altitude_m": 50,
                                                              "heading_deg": 0},
                "path": {"type": "circle", "radius_m": 80, "altitude_m": 50},
                "guidance": {"law": "carrot", "ground_speed_scheduled": sched}}
        summary = flight_summary(fly_mission(mission_from_data(circ, "c.yaml"), SimOptions()))
        rms[sched] = summary["steady_cross_track_rms_m"]
    assert rms[True] < 0.25 and rms[False] > 4 * rms[True]


def test_defaults_scale_with_the_airframe_and_an_open_path_completes():
    data = {"name": "cw", "model": "reduced", "initial_state": {"north_m": -100, "east_m": -20, "altitude_m": 50,
                                                                "heading_deg": 0},
            "path": {"type": "waypoints", "waypoints_m": [[0, 0, 50], [400, 0, 60], [400, 400, 60]]},
            "guidance": {"law": "carrot"}, "sim": {"duration_s": 200, "physics_rate_hz": 60}}
    m = mission_from_data(data, "cw.yaml")
    assert m.guidance.look_ahead_m == pytest.approx(DELTA)
    assert m.guidance.gain_1_s == pytest.approx(G_M_S2 * math.tan(ROLL_LIMIT) / V)   # 2 V / (2 R_min)
    fast = mission_from_data({**data, "airframe": {"airspeed_m_s": 20.0}}, "cw.yaml")
    assert fast.guidance.look_ahead_m == pytest.approx(2 * 20.0 ** 2 / G_M_S2)
    given = mission_from_data({**data, "guidance": {"law": "carrot", "look_ahead_m": 50.0}}, "cw.yaml")
    assert given.guidance.look_ahead_m == 50.0 and given.guidance.gain_1_s == pytest.approx(2 * V / 50.0)
    res = fly_mission(m, SimOptions())
    run = res.log.runs[0]
    assert run.status == "path_complete"
    st = run.channels["state"]
    assert np.asarray(st["t_s"], float)[-1] < 150                   # measured 78.4 s
    # on the middle of the second leg: on the path (the law's own distance) and at its altitude
    e, alt = np.asarray(st["east_m"], float), -np.asarray(st["down_m"], float)
    err = np.asarray(run.channels["carrot"]["track_error_m"], float)
    mid = (e > 150) & (e < 300)
    assert mid.any() and np.max(err[mid]) < 0.02 and np.max(np.abs(alt[mid] - 60.0)) < 0.01   # 0.0073, 0.0038 m


def test_finite_commands_inside_the_roll_limit_from_random_and_degenerate_states():
    rng = np.random.default_rng(4)
    laws = [_law({"type": "line", "angle_deg": 17}), _circle(1), _circle(-1),
            _law({"type": "sinusoid", "amplitude_m": 50, "omega_rad_m": 0.0251})]
    for _ in range(200):
        st = _state(*rng.uniform(-500, 500, 2), rng.uniform(-180, 180), speed=rng.uniform(0.0, 25.0),
                    wind=tuple(rng.uniform(-12, 12, 2)))
        for law in laws:
            c = law.step(st).command
            assert c.is_finite() and abs(c.roll_rad) <= ROLL_LIMIT + 1e-12
    degenerate = [_state(speed=0.0), _state(n=0.0, e=0.0), _state(n=1e-9, speed=0.0),
                  _state(speed=4.0, wind=(-4.0, 0.0)), _state(speed=4.0, heading_deg=90.0, wind=(0.0, -4.0))]
    for st in degenerate:
        for law in laws + [_circle(1), _circle(-1)]:                  # fresh: no nearest-point hint
            c = law.step(st).command
            assert c.is_finite() and abs(c.roll_rad) <= ROLL_LIMIT + 1e-12


def test_a_moving_frame_is_refused_at_load():
    from uavguide.errors import MissionError

    data = {"name": "c", "model": "reduced", "initial_state": {"north_m": 0, "east_m": 0, "altitude_m": 50,
                                                               "heading_deg": 0},
            "path": {"type": "circle", "radius_m": 80, "frame": {"velocity_m_s": [1, 0]}},
            "guidance": {"law": "carrot"}, "sim": {"duration_s": 20}}
    with pytest.raises(MissionError, match="law 'carrot' flies paths on a fixed frame"):
        mission_from_data(data, "c.yaml")

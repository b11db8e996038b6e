"""The 2-D GVF law against the seed paper (Kapitanyuk et al. 2017)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavguide.commands import G_M_S2, OuterLoopConfig
from uavguide.guidance.gvf import GvfGains, GvfLaw, field_direction_ne
from uavguide.mission.loader import load_mission, load_mission_text
from uavguide.paths.spec import path_from_spec
from uavguide.sim.reduced import ReducedOrderModel, ReducedParams
from uavguide.sim.runner import SimOptions, fly_mission
from uavguide.sim.unicycle import UnicycleModel
from uavguide.types import VehicleState


def state(n=0.0, e=0.0, hdg=0.0, va=11.5, wind=(0.0, 0.0), t=0.0, alt=50.0):
    vn, ve = va * math.cos(hdg) + wind[0], va * math.sin(hdg) + wind[1]
    return VehicleState(t, n, e, -alt, vn, ve, 0.0, 0.0, 0.0, hdg, 0.0, 0.0, 0.0, va, wind[0], wind[1], 0.0)


def law_for(spec, k_n=0.01, k_delta=1.0):
    return GvfLaw(path_from_spec(spec), GvfGains(k_n, k_delta), OuterLoopConfig())


def test_cassini_moving_frame_converges_from_all_four_initial_conditions():
    """Paper section 4.2 / Fig. 8: e = phi -> 0 from a, b, c, d; we require |phi| < 1e-3
    from 30 s on (measured 4.5e-4 from every start: the frame's motion leaves a small lag)."""
    mission = load_mission("seed000_cassini_moving")
    assert set(mission.initial_states_map()) == {"a", "b", "c", "d"}
    result = fly_mission(mission, SimOptions())
    for run in result.log.runs:
        t = run.channels["diagnostics"]["t_s"]
        e = run.channels["diagnostics"]["tracking_error"]
        assert run.status == "completed"
        assert np.max(np.abs(e[t >= 30.0])) < 1e-3, run.name       # measured 4.5e-4
        assert abs(e[0]) > 0.1, "started off the path"


def test_on_the_path_the_field_is_the_tangent():
    law = law_for({"type": "circle", "radius_m": 80})
    # on the circle at (80, 0), direction +1: tau = E n = E (1, 0) = (0, -1): West
    e, terms = law.field(state(80.0, 0.0, hdg=-math.pi / 2))
    assert e == pytest.approx(0.0)
    assert terms[0] == pytest.approx(-math.pi / 2)
    # flying exactly along it at the right rate: delta = 0 and u = omega_d = V / R
    out = law.step(state(80.0, 0.0, hdg=-math.pi / 2))
    assert out.diagnostics.course_error_rad == pytest.approx(0.0, abs=1e-12)
    assert out.command.heading_rate_cmd_rad_s == pytest.approx(-11.5 / 80, rel=1e-9)


def test_direction_reverses_travel():
    a = law_for({"type": "line", "angle_deg": 0, "direction": 1}).field(state(0, 0))[1][0]
    b = law_for({"type": "line", "angle_deg": 0, "direction": -1}).field(state(0, 0))[1][0]
    assert math.cos(a - b) == pytest.approx(-1.0)


def test_singular_point_is_flagged_and_held():
    law = law_for({"type": "cassini", "a_m": 1.1, "c_m": 1.09}, k_n=1.0, k_delta=10.0)
    out = law.step(state(0.0, 0.0, va=1.0))   # grad phi = 0 at the origin
    assert out.diagnostics.singular
    assert out.command.heading_rate_cmd_rad_s == 0.0
    assert out.command.is_finite()


def test_roll_command_is_the_coordinated_turn_and_is_limited():
    law = law_for({"type": "circle", "radius_m": 80})
    out = law.step(state(80.0, 0.0, hdg=-math.pi / 2))
    u = out.command.heading_rate_cmd_rad_s
    assert out.command.roll_rad == pytest.approx(math.atan(u * 11.5 / 9.80665))
    tight = law_for({"type": "circle", "radius_m": 5}).step(state(5.0, 0.0, hdg=-math.pi / 2))
    assert abs(tight.command.roll_rad) == pytest.approx(math.radians(45))
    assert tight.command.roll_saturated


# ------------------------------------------------- independent oracles of the flown law
# Eqs. 8-24 written again here in matrix form from the path's phi, grad phi and Hessian
# (curve.eval at r), never from the law's intermediate values; omega_d is also checked by
# differentiating the desired course numerically along the motion (no eqs. 13-16 at all).

E_MAT = np.array([[0.0, 1.0], [-1.0, 0.0]])      # the paper's E; angles clockwise from North


def _rot(a):
    return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])


def _oracle(path, k_n, k_delta, st):
    """(desired course (world), omega_d, delta, u*, u) of Kapitanyuk et al. at the state."""
    f = path.frame
    rt = _rot(f.rotation_rad).T                                      # R(alpha_T)^T
    p = np.array([st.north_m - f.origin_north_m - f.velocity_north_m_s * st.t_s,
                  st.east_m - f.origin_east_m - f.velocity_east_m_s * st.t_s])
    r = rt @ p                                                        # (8)
    r_dot = rt @ np.array([st.v_north_m_s - f.velocity_north_m_s, st.v_east_m_s - f.velocity_east_m_s])
    phi, gx, gy, hxx, hxy, hyy = (float(v) for v in path.curve.eval(r[0], r[1]))
    n, hess, d = np.array([gx, gy]), np.array([[hxx, hxy], [hxy, hyy]]), path.direction
    e = phi                                                           # psi = identity
    v = d * E_MAT @ n - k_n * e * n                                   # (11)
    md = v / np.linalg.norm(v)                                        # (12)
    e_dot = n @ r_dot                                                 # (14)
    v_dot = (d * E_MAT - k_n * e * np.eye(2)) @ hess @ r_dot - k_n * e_dot * n   # (13)
    md_dot = -(1.0 / np.linalg.norm(v)) * E_MAT @ np.outer(md, md) @ E_MAT @ v_dot   # (15)
    omega_d = -md_dot @ E_MAT @ md                                    # (16)
    mr = r_dot / np.linalg.norm(r_dot)
    delta = math.remainder(math.atan2(mr[1], mr[0]) - math.atan2(md[1], md[0]), 2 * math.pi)
    u_star = omega_d - k_delta * delta                                # (22)
    m = np.array([math.cos(st.yaw_rad), math.sin(st.yaw_rad)])
    u = u_star * np.linalg.norm(r_dot) / (st.airspeed_m_s * (mr @ rt @ m))   # (18), (24)
    course = math.atan2(md[1], md[0]) + f.rotation_rad
    return course, omega_d, delta, u_star, u


def _desired_course_fd(path, k_n, st, h=1e-4):
    """d/dt of the desired course along the motion, by central differences of m_d (eq. 12)
    at r(t -+ h): the course rate omega_d without eqs. 13-16."""
    f = path.frame
    rt = _rot(f.rotation_rad).T
    vel = np.array([st.v_north_m_s, st.v_east_m_s])
    courses = []
    for dt in (-h, h):
        t = st.t_s + dt
        p = np.array([st.north_m, st.east_m]) + vel * dt
        r = rt @ (p - np.array([f.origin_north_m + f.velocity_north_m_s * t,
                                f.origin_east_m + f.velocity_east_m_s * t]))
        phi, gx, gy = (float(v) for v in path.curve.eval(r[0], r[1])[:3])
        n = np.array([gx, gy])
        v = path.direction * E_MAT @ n - k_n * phi * n
        courses.append(math.atan2(v[1], v[0]))
    return math.remainder(courses[1] - courses[0], 2 * math.pi) / (2 * h)


ORACLE_SPECS = [
    {"type": "circle", "center_m": [10, -20], "radius_m": 80},
    {"type": "ellipse", "center_m": [5, 15], "semi_major_m": 100, "semi_minor_m": 40, "rotation_deg": 30,
     "direction": -1},
    {"type": "sinusoid", "amplitude_m": 50, "omega_rad_m": 0.0251,
     "frame": {"origin_m": [37.5, 73], "velocity_m_s": [0.8, -0.4], "rotation_deg": -90}},
    {"type": "cassini", "a_m": 110, "c_m": 109,
     "frame": {"origin_m": [-20, 10], "velocity_m_s": [0.5, 0.2], "rotation_deg": 20}},
]


@pytest.mark.parametrize("spec", ORACLE_SPECS, ids=lambda s: s["type"])
def test_course_and_heading_rate_match_the_paper_computed_independently(spec):
    """At random states (wind up to 5 m/s, a moving rotated frame for two of the paths),
    the law's desired course, course error delta, u* (eq. 22) and heading rate u (eqs. 18,
    24) equal the oracle above to rounding, and omega_d equals the numerical derivative of
    the desired course along the motion (to the finite-difference error: measured at most
    8.9e-8 rad/s)."""
    path = path_from_spec(spec)
    k_n, k_delta = 0.02, 0.8
    law = GvfLaw(path, GvfGains(k_n, k_delta), OuterLoopConfig())
    rng = np.random.default_rng(4)
    checked = 0
    for _ in range(200):
        n, e = rng.uniform(-150, 150, 2)
        st = state(n, e, hdg=rng.uniform(-math.pi, math.pi), wind=tuple(rng.uniform(-5, 5, 2)),
                   t=rng.uniform(0, 30))
        _, terms = law.field(st)
        if terms is None or terms[2] is None:
            continue
        course, omega_d, delta, u_star, u = _oracle(path, k_n, k_delta, st)
        assert math.remainder(terms[0] - course, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
        assert terms[3] == pytest.approx(delta, abs=1e-9)
        assert terms[1] == pytest.approx(u_star, rel=1e-9, abs=1e-12)
        assert terms[2] == pytest.approx(u, rel=1e-9, abs=1e-12)
        fd = _desired_course_fd(path, k_n, st)
        assert omega_d == pytest.approx(fd, rel=1e-6, abs=2e-7)      # measured 8.9e-8 rad/s
        out = law.step(st)
        assert out.diagnostics.course_rate_cmd_rad_s == pytest.approx(u_star, rel=1e-9, abs=1e-12)
        assert out.command.heading_rate_cmd_rad_s == pytest.approx(u, rel=1e-9, abs=1e-12)
        checked += 1
    assert checked > 150


@pytest.mark.parametrize("spec", ORACLE_SPECS[:3], ids=lambda s: s["type"])
def test_the_flown_field_points_towards_the_path_and_along_it_on_the_path(spec):
    """GvfLaw.field (what the law flies, not the plotting helper): off the path the desired
    direction m_d has grad phi . m_d of the sign of -phi (k_n > 0: towards the path), at the
    rate k_n |phi| |n|^2 / |v| of eq. 11; on the path it is the tangent d E n / |n|.
    The plotting helper field_direction_ne must show that same field."""
    path = path_from_spec(spec)
    k_n = 0.05
    law = GvfLaw(path, GvfGains(k_n, 1.0), OuterLoopConfig())
    f = path.frame
    rt = _rot(f.rotation_rad).T
    rng = np.random.default_rng(0)
    far = 0
    for _ in range(300):
        n, e, t = rng.uniform(-150, 150), rng.uniform(-150, 150), rng.uniform(0, 30)
        st = state(n, e, hdg=0.3, t=t)
        phi, terms = law.field(st)
        r = rt @ np.array([n - f.origin_north_m - f.velocity_north_m_s * t,
                           e - f.origin_east_m - f.velocity_east_m_s * t])
        phi_ref, gx, gy = (float(v) for v in path.curve.eval(r[0], r[1])[:3])
        grad = np.array([gx, gy])
        md = rt @ np.array([math.cos(terms[0]), math.sin(terms[0])])       # path axes
        v = path.direction * E_MAT @ grad - k_n * phi_ref * grad
        assert phi == pytest.approx(phi_ref, abs=1e-9)
        assert grad @ md == pytest.approx(-k_n * phi_ref * (grad @ grad) / np.linalg.norm(v), abs=1e-9)
        if abs(phi_ref) > 1.0:
            far += 1
            assert np.sign(grad @ md) == -np.sign(phi_ref)
        hn, he = field_direction_ne(path, k_n, np.array([n]), np.array([e]), t)
        assert math.remainder(math.atan2(he[0], hn[0]) - terms[0], 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
    assert far > 250
    # on the path: the tangent, in the travel direction
    for t_par in np.linspace(0.1, 6.0, 12):
        st, r, grad = _on_path_state(path, t_par)
        md = rt @ np.array([math.cos(law.field(st)[1][0]), math.sin(law.field(st)[1][0])])
        tangent = path.direction * E_MAT @ grad / np.linalg.norm(grad)
        assert md == pytest.approx(tangent, abs=1e-9)


def _on_path_state(path, angle, t=7.0):
    """A state at time t on the curve (a point near (120 cos a, 120 sin a) in path axes,
    pulled onto phi = 0 by Newton steps along grad phi), with r and grad phi there."""
    f = path.frame
    r = np.array([120.0 * math.cos(angle), 120.0 * math.sin(angle)])
    for _ in range(60):
        phi, gx, gy = (float(v) for v in path.curve.eval(r[0], r[1])[:3])
        grad = np.array([gx, gy])
        r = r - phi * grad / (grad @ grad)
    phi, gx, gy = (float(v) for v in path.curve.eval(r[0], r[1])[:3])
    assert abs(phi) < 1e-9
    p = _rot(f.rotation_rad) @ r + np.array([f.origin_north_m + f.velocity_north_m_s * t,
                                             f.origin_east_m + f.velocity_east_m_s * t])
    return state(p[0], p[1], hdg=0.3, t=t), r, np.array([gx, gy])


@settings(max_examples=300, deadline=None)
@given(n=st.floats(-1e4, 1e4), e=st.floats(-1e4, 1e4), hdg=st.floats(-10, 10),
       va=st.floats(0.0, 40.0), wn=st.floats(-15, 15), we=st.floats(-15, 15),
       kind=st.sampled_from(["line", "circle", "ellipse", "sinusoid", "cassini", "figure8"]))
def test_commands_are_finite_and_within_limits_everywhere(n, e, hdg, va, wn, we, kind):
    specs = {"line": {"type": "line"}, "circle": {"type": "circle", "radius_m": 80},
             "ellipse": {"type": "ellipse", "semi_major_m": 100, "semi_minor_m": 40},
             "sinusoid": {"type": "sinusoid", "amplitude_m": 50, "omega_rad_m": 0.0251},
             "cassini": {"type": "cassini", "a_m": 110, "c_m": 109},
             "figure8": {"type": "figure8", "half_length_m": 150, "half_width_m": 60}}
    out = law_for(specs[kind]).step(state(n, e, hdg, va, (wn, we)))
    assert out.command.is_finite()
    assert abs(out.command.roll_rad) <= math.radians(45) + 1e-12
    assert abs(out.command.flight_path_rad) <= math.radians(15) + 1e-12
    assert out.command.thrust is None or 0.0 <= out.command.thrust <= 1.0


# ------------------------------------------------------- excess wind (Assumption 1 violated)
# Line along North through home (phi = east, the signed distance; n = (0, 1)), flown
# northwards at 11.5 m/s; wind (north, east) is the velocity of the air, so (-13, 0)
# is a 13 m/s headwind.

NORTH_LINE = {"type": "line", "angle_deg": 0, "altitude_m": 50}


def fly_line(wind_ne, model="reduced", k_n=0.01, k_delta=1.0, duration_s=70.0, east_m=30.0,
             heading_rad=0.0, rate_hz=60.0):
    """Fly the GVF law on the North line; returns arrays t, e, singular, u, yaw, north."""
    law = law_for(NORTH_LINE, k_n=k_n, k_delta=k_delta)
    wind = (wind_ne[0], wind_ne[1], 0.0)
    if model == "reduced":
        craft = ReducedOrderModel(ReducedParams(), north_m=0.0, east_m=east_m, altitude_m=50.0,
                                  heading_rad=heading_rad, airspeed_m_s=11.5, wind_ned_m_s=wind)
    else:
        craft = UnicycleModel(north_m=0.0, east_m=east_m, altitude_m=50.0, heading_rad=heading_rad,
                              speed_m_s=11.5, wind_ned_m_s=wind)
    rows = []
    for _ in range(int(round(duration_s * rate_hz))):
        s = craft.state()
        out = law.step(s)
        assert out.command.is_finite()
        rows.append((s.t_s, out.diagnostics.tracking_error, out.diagnostics.singular,
                     out.command.heading_rate_cmd_rad_s, s.yaw_rad, s.north_m))
        craft.step(out.command, 1.0 / rate_hz)
    t, e, sing, u, yaw, north = (np.array(c) for c in zip(*rows))
    return t, e, sing.astype(bool), u, yaw, north


def _big_sign_flips(u, threshold=0.05):
    """Times the turn-rate command swings from one side to the other (|u| > threshold)."""
    big = u[np.abs(u) > threshold]
    return int(np.sum(np.sign(big[1:]) != np.sign(big[:-1])))


@pytest.mark.parametrize("model", ["reduced", "unicycle"])
def test_excess_headwind_still_corrects_the_cross_track_offset(model):
    """13 m/s headwind at 11.5 m/s: every step is in excess wind (flagged singular), the
    aircraft is blown back, but it closes the 30 m offset (holding the heading would
    keep it at 30 m for the whole flight)."""
    t, e, sing, u, yaw, north = fly_line((-13.0, 0.0), model)
    assert abs(e[0]) == pytest.approx(30.0)
    assert sing.all()
    assert north[-1] < -90.0                      # blown back at ~1.5 m/s south: measured -107 m
    assert np.max(np.abs(e[t >= 60.0])) < 0.03    # measured 0.013 m (both models)
    assert np.max(np.abs(e[t >= 20.0])) < 5.0     # not just at the end: 30 m -> 2.6 m (measured) in 20 s
    assert _big_sign_flips(u) <= 1                 # a smooth turn, no bang-bang


EXCESS_HEADWIND_MISSION = """
name: excess_headwind
model: reduced
initial_state: {north_m: 0, east_m: 30, altitude_m: 50, heading_deg: 0}
wind: {north_m_s: -13, east_m_s: 0}
path: {type: line, point_m: [0, 0], angle_deg: 0, altitude_m: 50}
guidance: {law: gvf, k_n: 0.01, k_delta: 1.0, rate_hz: 60}
sim: {duration_s: 70, physics_rate_hz: 60}
"""


def test_excess_headwind_mission_through_the_simulator():
    """The same flight as a mission file: the logged singular flags count the excess-wind steps."""
    result = fly_mission(load_mission_text(EXCESS_HEADWIND_MISSION, "excess.yaml"), SimOptions(model="reduced"))
    run = result.log.runs[0]
    diag = run.channels["diagnostics"]
    t, e = diag["t_s"], diag["tracking_error"]
    assert run.status == "completed"
    assert abs(e[0]) == pytest.approx(30.0)
    assert np.max(np.abs(e[t >= 60.0])) < 0.03    # measured 0.013 m
    assert diag["singular"].all()


def test_excess_wind_with_crosswind_crabs_to_hold_the_line():
    """Wind 12 m/s down the line plus 5 m/s across (13 m/s): the heading cancels the
    cross-wind (s sin(alpha) = -5 on the line) while being blown back."""
    t, e, sing, u, yaw, north = fly_line((-12.0, 5.0), "reduced")
    assert sing.all()
    assert np.max(np.abs(e[t >= 60.0])) < 0.04    # measured 0.016 m
    assert yaw[-1] == pytest.approx(-math.asin(5.0 / 11.5), abs=1.5e-4)   # measured 5.4e-5 rad


def test_tailwind_above_airspeed_flying_backwards_turns_round_and_converges():
    """13 m/s tailwind, starting heading South (flying backwards along the path)."""
    t, e, sing, u, yaw, north = fly_line((13.0, 0.0), "reduced", heading_rad=math.pi)
    assert sing.all()
    assert np.max(np.abs(e[t >= 60.0])) < 5e-4    # measured 1.9e-4 m
    assert abs(math.remainder(yaw[-1], 2 * math.pi)) < 1e-5   # measured 5.8e-7 rad (floor)


def test_wind_just_below_the_airspeed_is_the_ordinary_law_and_converges():
    """11 m/s headwind (< 11.5): Assumption 1 holds, eq. 18 runs at every step and the
    offset decays (slowly: the course follows m_d at ~0.5 m/s of ground speed)."""
    t, e, sing, u, yaw, north = fly_line((-11.0, 0.0), "reduced", k_n=0.02, duration_s=400.0)
    assert not sing.any()
    checkpoints = [np.max(np.abs(e[(t >= a) & (t < a + 100.0)])) for a in (0.0, 100.0, 200.0, 300.0)]
    assert all(b < a for a, b in zip(checkpoints, checkpoints[1:])), checkpoints   # measured 30, 11, 4.1, 1.5 m
    assert abs(e[-1]) < 1.0                        # measured 0.56 m


def test_excess_wind_heading_rule():
    law = law_for(NORTH_LINE, k_n=0.01)
    # 30 m right of the line: v = tau - k_n e n = (1, -0.3); m_d^T n^ = -0.3 / |v|
    vnorm = math.hypot(1.0, 0.3)
    # pure headwind: alpha* = the course of m_d (maximum progress along the field)
    target = law.excess_wind_heading(state(0.0, 30.0, hdg=0.7, wind=(-13.0, 0.0)))
    assert target == pytest.approx(math.atan2(-0.3, 1.0), abs=1e-12)
    # with a cross-wind: the east ground speed is s m_d^T n^, as the field asks in still air
    target = law.excess_wind_heading(state(0.0, 30.0, hdg=0.7, wind=(-12.0, 5.0)))
    assert 11.5 * math.sin(target) + 5.0 == pytest.approx(11.5 * -0.3 / vnorm, abs=1e-12)
    assert math.cos(target) > 0.0                  # the root pointing up the path
    # cross-wind above the airspeed: head straight across, into it (West)
    target = law.excess_wind_heading(state(0.0, 30.0, hdg=0.7, wind=(0.0, 13.0)))
    assert target == pytest.approx(-math.pi / 2, abs=1e-12)
    # nothing achievable without airspeed
    assert law.excess_wind_heading(state(0.0, 30.0, va=0.0, wind=(-13.0, 0.0))) is None


def test_excess_wind_turn_rate_is_proportional_and_limited():
    law = law_for(NORTH_LINE, k_n=0.01, k_delta=0.8)
    target = math.atan2(-0.3, 1.0)
    out = law.step(state(0.0, 30.0, hdg=target + 0.2, wind=(-13.0, 0.0)))
    assert out.diagnostics.singular
    assert out.command.heading_rate_cmd_rad_s == pytest.approx(-0.8 * 0.2, rel=1e-9)
    assert out.command.roll_rad == pytest.approx(math.atan(-0.8 * 0.2 * 11.5 / G_M_S2))
    # far off the target heading: limited to the turn rate at the roll limit (45 deg)
    out = law.step(state(0.0, 30.0, hdg=target - 2.5, wind=(-13.0, 0.0)))
    assert out.command.heading_rate_cmd_rad_s == pytest.approx(G_M_S2 * math.tan(math.radians(45)) / 11.5)
    # wind exactly at the airspeed, heading into it: r_dot = 0, still steered
    out = law.step(state(0.0, 30.0, hdg=0.0, wind=(-11.5, 0.0)))
    assert out.diagnostics.singular
    assert out.command.heading_rate_cmd_rad_s == pytest.approx(-0.8 * (0.0 - target), rel=1e-9)

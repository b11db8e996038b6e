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
    over the second half of the flight and from 40 s on."""
    mission = load_mission("seed000_cassini_moving")
    assert set(mission.initial_states_map()) == {"a", "b", "c", "d"}
    result = fly_mission(mission, SimOptions())
    for run in result.log.runs:
        t = run.channels["diagnostics"]["t_s"]
        e = run.channels["diagnostics"]["tracking_error"]
        assert run.status == "completed"
        assert np.max(np.abs(e[t >= 30.0])) < 1e-3, run.name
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


def test_off_the_path_the_field_points_towards_it():
    for spec in ({"type": "line", "angle_deg": 30}, {"type": "circle", "radius_m": 80},
                 {"type": "sinusoid", "amplitude_m": 50, "omega_rad_m": 0.0251}):
        path = path_from_spec(spec)
        rng = np.random.default_rng(0)
        n, e = rng.uniform(-150, 150, (2, 200))
        dn, de = field_direction_ne(path, 0.05, n, e, 0.0)
        phi, gx, gy = path.curve.eval(n, e)[:3]
        # d phi along the field = grad . m_d has the sign of -phi (eq. 11: v = tau - k_n e n)
        dphi = gx * dn + gy * de
        far = np.abs(phi) > 1.0
        assert np.all(np.sign(dphi[far]) == -np.sign(phi[far]))


def test_wind_correction_of_eq_18():
    """With a crosswind the heading rate is u* |r_dot| / (s m_r.m), not u*."""
    law = law_for({"type": "circle", "radius_m": 80})
    s = state(60.0, 20.0, hdg=0.3, wind=(0.0, 4.0))
    out = law.step(s)
    vn, ve = s.v_north_m_s, s.v_east_m_s
    vg = math.hypot(vn, ve)
    cos_rel = (vn * math.cos(s.yaw_rad) + ve * math.sin(s.yaw_rad)) / vg
    expect = out.diagnostics.course_rate_cmd_rad_s * vg / (s.airspeed_m_s * cos_rel)
    assert out.command.heading_rate_cmd_rad_s == pytest.approx(expect, rel=1e-12)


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
    assert north[-1] < -50.0                      # blown back: ground speed ~1.5 m/s south
    assert np.max(np.abs(e[t >= 60.0])) < 2.0
    assert np.max(np.abs(e[t >= 20.0])) < 5.0     # not just at the end: 30 m -> < 5 m in 20 s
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
    assert np.max(np.abs(e[t >= 60.0])) < 2.0
    assert diag["singular"].all()


def test_excess_wind_with_crosswind_crabs_to_hold_the_line():
    """Wind 12 m/s down the line plus 5 m/s across (13 m/s): the heading cancels the
    cross-wind (s sin(alpha) = -5 on the line) while being blown back."""
    t, e, sing, u, yaw, north = fly_line((-12.0, 5.0), "reduced")
    assert sing.all()
    assert np.max(np.abs(e[t >= 60.0])) < 2.0
    assert yaw[-1] == pytest.approx(-math.asin(5.0 / 11.5), abs=1e-3)


def test_tailwind_above_airspeed_flying_backwards_turns_round_and_converges():
    """13 m/s tailwind, starting heading South (flying backwards along the path)."""
    t, e, sing, u, yaw, north = fly_line((13.0, 0.0), "reduced", heading_rad=math.pi)
    assert sing.all()
    assert np.max(np.abs(e[t >= 60.0])) < 2.0
    assert abs(math.remainder(yaw[-1], 2 * math.pi)) < 1e-2


def test_wind_just_below_the_airspeed_is_the_ordinary_law_and_converges():
    """11 m/s headwind (< 11.5): Assumption 1 holds, eq. 18 runs at every step and the
    offset decays (slowly: the course follows m_d at ~0.5 m/s of ground speed)."""
    t, e, sing, u, yaw, north = fly_line((-11.0, 0.0), "reduced", k_n=0.02, duration_s=400.0)
    assert not sing.any()
    checkpoints = [np.max(np.abs(e[(t >= a) & (t < a + 100.0)])) for a in (0.0, 100.0, 200.0, 300.0)]
    assert all(b < a for a, b in zip(checkpoints, checkpoints[1:])), checkpoints
    assert abs(e[-1]) < 1.0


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

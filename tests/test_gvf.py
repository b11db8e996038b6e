"""The 2-D GVF law against the seed paper (Kapitanyuk et al. 2017)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavguide.commands import OuterLoopConfig
from uavguide.guidance.gvf import GvfGains, GvfLaw, field_direction_ne
from uavguide.mission.loader import load_mission
from uavguide.paths.spec import path_from_spec
from uavguide.sim.runner import SimOptions, fly_mission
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

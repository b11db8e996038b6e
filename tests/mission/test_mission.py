"""Mission files: every shipped mission loads; bad input gives one clear line per problem."""

from __future__ import annotations

import json
import math
import os

import pytest

from uavguide.errors import MissionError
from uavguide.mission.loader import list_shipped_missions, load_mission, load_mission_text
from uavguide.mission.schema import Mission
from uavguide.paths.spec import path_from_spec

BASE = """\
name: t
initial_state: {north_m: 0, east_m: 0, altitude_m: 50, heading_deg: 0}
path: {type: circle, radius_m: 80}
guidance: {k_n: 0.02, k_delta: 1.0}
sim: {duration_s: 10}
"""


def _problems(text: str, name: str = "m.yaml") -> list[str]:
    with pytest.raises(MissionError) as info:
        load_mission_text(text, name)
    assert info.value.source == name
    assert info.value.problems, "a MissionError must carry at least one problem"
    for line in info.value.problems:
        assert line.startswith(f"{name}: "), line
        assert "Traceback" not in line
    return info.value.problems


def _only(text: str, name: str = "m.yaml") -> str:
    problems = _problems(text, name)
    assert len(problems) == 1, problems
    return problems[0]


def _replace(old: str, new: str) -> str:
    assert old in BASE
    return BASE.replace(old, new)


# ------------------------------------------------------------- shipped missions


SEED_MISSIONS = {"seed000_sinusoid", "seed000_cassini_moving"}
EXPECTED = SEED_MISSIONS | {"circle_wind", "ellipse_wind", "line_wind", "figure8_wind", "expression_wind"}


def test_expected_missions_are_shipped():
    assert EXPECTED <= set(list_shipped_missions())


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_shipped_mission_loads(name):
    m = load_mission(name)
    assert m.name == name
    assert m.description.strip()
    assert load_mission(name + ".yaml") == m
    # the spec is JSON-able and builds a path
    spec = m.path_spec()
    assert json.loads(json.dumps(spec)) == spec
    path = path_from_spec(spec)
    assert path.direction in (1, -1)
    json.dumps(m.to_dict())
    assert Mission.model_validate(m.to_dict()) == m
    for state in m.initial_states_map().values():
        assert state.airspeed_m_s is not None and state.airspeed_m_s > 0
    assert m.physics_steps_per_guidance >= 1


def test_seed_sinusoid_numbers():
    m = load_mission("seed000_sinusoid")
    assert m.model == "jsbsim"
    assert m.path.type == "sinusoid"
    assert (m.path.amplitude_m, m.path.omega_rad_m) == (50.0, 0.0251)
    assert m.path.frame.origin_m == (37.53, 73.0)
    assert m.path.frame.velocity_m_s == (0.0, 0.0)
    assert m.path.frame.rotation_rad == pytest.approx(-math.pi / 2)
    assert (m.guidance.k_n, m.guidance.k_delta, m.guidance.psi, m.guidance.rate_hz) == (0.006, 0.8, "identity", 60)
    assert m.airframe.airspeed_m_s == 11.5
    assert m.wind.horizontal_speed_m_s == pytest.approx(4.0)
    assert m.sim.duration_s == 300
    assert m.sim.physics_rate_hz % m.guidance.rate_hz == 0
    assert m.path.altitude_m == 50 and m.initial_state.altitude_m == 50
    s = m.initial_state
    assert s.heading_rad == 0.0
    # roughly 80 m from the path: phi is ~ the offset along path-x there (|grad phi| >= 1)
    p = path_from_spec(m.path_spec())
    x, y = p.frame.to_path(s.north_m, s.east_m, 0.0)
    assert 50 < abs(p.curve.phi(x, y)) < 150


def test_seed_cassini_numbers():
    m = load_mission("seed000_cassini_moving")
    assert m.model == "unicycle"
    assert m.airframe.airspeed_m_s == 1.0
    assert (m.wind.north_m_s, m.wind.east_m_s) == (0.5, 0.0)
    assert (m.path.type, m.path.a_m, m.path.c_m) == ("cassini", 1.1, 1.09)
    assert m.path.frame.origin_m == (0.0, -0.5)
    assert m.path.frame.velocity_m_s == (0.0, -0.2)
    assert m.path.frame.rotation_deg == 0
    assert (m.guidance.k_n, m.guidance.k_delta) == (1.0, 10.0)
    states = m.initial_states_map()
    got = {k: (s.north_m, s.east_m, s.heading_rad) for k, s in states.items()}
    want = {"a": (-0.1, -0.1, -math.pi), "b": (1.0, 0.0, math.pi / 6),
            "c": (-2.0, 0.0, -math.pi / 3), "d": (-0.5, -0.5, math.pi / 6)}
    assert got.keys() == want.keys()
    for k in want:
        assert got[k] == pytest.approx(want[k])
    assert all(s.altitude_m == 0 and s.airspeed_m_s == 1.0 for s in states.values())
    assert m.sim.duration_s == 60


# --------------------------------------------------------------- conversions


def test_radians_properties():
    text = _replace("initial_state: {north_m: 0, east_m: 0, altitude_m: 50, heading_deg: 0}",
                    "initial_state: {north_m: 0, east_m: 0, altitude_m: 50, heading_deg: -90}") + \
        "airframe: {roll_limit_deg: 30, roll_rate_limit_deg_s: 90, flight_path_limit_deg: 10}\n" \
        "noise: {heading_deg: 2}\nhome: {lat_deg: 45, lon_deg: -90}\n"
    m = load_mission_text(text, "m.yaml")
    assert m.airframe.roll_limit_rad == pytest.approx(math.pi / 6)
    assert m.airframe.roll_rate_limit_rad_s == pytest.approx(math.pi / 2)
    assert m.airframe.flight_path_limit_rad == pytest.approx(math.radians(10))
    assert m.initial_state.heading_rad == pytest.approx(-math.pi / 2)
    assert m.noise.heading_rad == pytest.approx(math.radians(2))
    assert (m.home.lat_rad, m.home.lon_rad) == pytest.approx((math.pi / 4, -math.pi / 2))
    # defaults
    d = load_mission_text(BASE, "m.yaml")
    assert d.airframe.roll_limit_rad == pytest.approx(math.pi / 4)
    assert d.airframe.flight_path_limit_rad == pytest.approx(math.radians(15))


def test_path_angles_in_radians():
    m = load_mission_text(_replace("path: {type: circle, radius_m: 80}",
                                   "path: {type: line, angle_deg: 45, frame: {rotation_deg: 180}}"), "m.yaml")
    assert m.path.angle_rad == pytest.approx(math.pi / 4)
    assert m.path.frame.rotation_rad == pytest.approx(math.pi)
    m = load_mission_text(_replace("path: {type: circle, radius_m: 80}",
                                   "path: {type: ellipse, semi_major_m: 2, semi_minor_m: 1, rotation_deg: -30}"),
                          "m.yaml")
    assert m.path.rotation_rad == pytest.approx(-math.pi / 6)


PATHS = {
    "line": "{type: line, point_m: [10, -5], angle_deg: 35}",
    "circle": "{type: circle, center_m: [3, 4], radius_m: 80, direction: -1}",
    "ellipse": "{type: ellipse, center_m: [-10, 20], semi_major_m: 120, semi_minor_m: 60, rotation_deg: 30}",
    "sinusoid": "{type: sinusoid, amplitude_m: 50, omega_rad_m: 0.0251, altitude_m: 30,"
                " frame: {origin_m: [37.53, 73], rotation_deg: -90}}",
    "cassini": "{type: cassini, a_m: 1.1, c_m: 1.09, frame: {origin_m: [0, -0.5], velocity_m_s: [0, -0.2]}}",
    "figure8": "{type: figure8, half_length_m: 150, half_width_m: 60}",
    "expression": "{type: expression, expression: 'x**2/400 + y**2/100 - 1'}",
}


@pytest.mark.parametrize("kind", sorted(PATHS))
def test_path_spec_round_trips(kind):
    m = load_mission_text(_replace("path: {type: circle, radius_m: 80}", f"path: {PATHS[kind]}"), "m.yaml")
    spec = m.path_spec()
    assert spec["type"] == kind
    assert set(spec) >= {"type", "direction", "altitude_m", "frame"}
    assert set(spec["frame"]) == {"origin_m", "velocity_m_s", "rotation_deg"}
    path = path_from_spec(spec)
    assert path.curve.kind == kind
    assert path.direction == m.path.direction
    assert path.altitude_m == m.path.altitude_m
    assert path.frame.rotation_rad == pytest.approx(m.path.frame.rotation_rad)
    assert path.frame.origin_at(2.0) == pytest.approx(
        tuple(o + 2.0 * v for o, v in zip(m.path.frame.origin_m, m.path.frame.velocity_m_s)))
    # the curve's own spec agrees with the mission's parameters
    own = path.curve.to_spec()
    for key, value in own.items():
        assert spec[key] == pytest.approx(value) if not isinstance(value, str) else spec[key] == value


def test_defaults():
    m = load_mission_text(BASE, "m.yaml")
    assert m.model == "jsbsim" and m.guidance.law == "gvf" and m.guidance.psi == "identity"
    assert m.path.direction == 1 and m.path.altitude_m == 0.0
    assert m.wind.ned_m_s == (0.0, 0.0, 0.0)
    assert (m.sim.physics_rate_hz, m.sim.seed, m.guidance.rate_hz) == (240, 0, 60)
    assert m.steady_after_for() == 5.0
    assert (m.home.lat_deg, m.home.lon_deg, m.home.alt_msl_m) == (53.2194, 6.5665, 10.0)
    states = m.initial_states_map()
    assert list(states) == ["main"] and states["main"].airspeed_m_s == 11.5
    assert m.airframe.thrust_mode == "autopilot"


def test_scientific_notation_is_a_number():
    m = load_mission_text(_replace("k_n: 0.02", "k_n: 2e-2"), "m.yaml")
    assert m.guidance.k_n == 0.02


# ------------------------------------------------------------------ bad input


def test_unknown_path_type():
    line = _only(_replace("type: circle, radius_m: 80", "type: spline"))
    assert line.startswith("m.yaml: path.type: unknown path type 'spline'")
    assert "circle" in line and "cassini" in line


def test_negative_airspeed():
    line = _only(BASE + "airframe: {airspeed_m_s: -3}\n")
    assert line == "m.yaml: airframe.airspeed_m_s: must be > 0 (got -3)"


def test_missing_required_field():
    assert _only(_replace("sim: {duration_s: 10}", "sim: {physics_rate_hz: 240}")) == \
        "m.yaml: sim.duration_s: field required"


def test_a_gain_of_another_law_is_named_with_the_law():
    line = _only(_replace("guidance: {k_n: 0.02, k_delta: 1.0}", "guidance: {law: hgvf, k_n: 0.02}")
                 .replace("path: {type: circle, radius_m: 80}",
                          "path: {type: waypoints, waypoints_m: [[0, 0, 50], [400, 0, 50]]}"))
    assert line.startswith("m.yaml: guidance.k_n: unknown field (allowed: "), line
    assert "k_conv" in line and "k_circ" in line


def test_an_unknown_law_lists_the_laws():
    line = _only(_replace("guidance: {k_n: 0.02, k_delta: 1.0}", "guidance: {law: pid}"))
    from uavguide.laws import LAW_NAMES

    assert line == f"m.yaml: guidance.law: unknown guidance law 'pid' (expected one of {', '.join(LAW_NAMES)})", line


def test_a_law_on_a_path_it_cannot_fly_names_both():
    line = _only(_replace("guidance: {k_n: 0.02, k_delta: 1.0}", "guidance: {law: pgvf}"))
    assert line == "m.yaml: path.type: law 'pgvf' flies path types parametric, not 'circle'", line


def test_missing_path_parameter_has_no_tag_in_location():
    assert _only(_replace("radius_m: 80", "center_m: [0, 0]")) == "m.yaml: path.radius_m: field required"


def test_unknown_field():
    line = _only(_replace("radius_m: 80", "radius_m: 80, radius: 3"))
    assert line.startswith("m.yaml: path.radius: unknown field (allowed: ")
    assert "radius_m" in line
    line = _only(BASE + "airfrme: {}\n")
    assert line.startswith("m.yaml: airfrme: unknown field (allowed: ") and "airframe" in line


def test_yaml_syntax_error():
    text = BASE + "wind:\n  north_m_s: [1, 2\n  east_m_s: 3\n"
    line = _only(text)
    assert line.startswith("m.yaml: line ")
    assert "column" in line and "YAML syntax error" in line


def test_duplicate_key():
    line = _only(BASE + "name: u\n")
    assert line.startswith("m.yaml: line 6, column 1: duplicate key 'name'")


def test_physics_rate_not_a_multiple():
    line = _only(_replace("duration_s: 10", "duration_s: 10, physics_rate_hz: 100"))
    assert line.startswith("m.yaml: sim.physics_rate_hz: ")
    assert "multiple" in line and "guidance.rate_hz" in line
    # and a multiple is fine
    load_mission_text(_replace("duration_s: 10", "duration_s: 10, physics_rate_hz: 120"), "m.yaml")


def test_hostile_expression(monkeypatch):
    calls = []
    monkeypatch.setattr(os, "system", lambda *a: calls.append(a) or 0)
    line = _only(_replace("{type: circle, radius_m: 80}",
                          "{type: expression, expression: \"__import__('os').system('x')\"}"))
    assert line.startswith("m.yaml: path.expression: ")
    assert "allowed" in line
    assert calls == []


def test_bad_expression_text():
    line = _only(_replace("{type: circle, radius_m: 80}", "{type: expression, expression: 'x +* y'}"))
    assert line.startswith("m.yaml: path.expression: ")


def test_file_not_found(tmp_path):
    missing = tmp_path / "nope.yaml"
    with pytest.raises(MissionError) as info:
        load_mission(missing)
    assert info.value.problems == [f"{missing}: file not found"]
    with pytest.raises(MissionError) as info:
        load_mission("no_such_mission_xyz")
    (line,) = info.value.problems
    assert line.startswith("no_such_mission_xyz: file not found")


def test_load_from_file(tmp_path):
    f = tmp_path / "mine.yaml"
    f.write_text(BASE + "airframe: {airspeed_m_s: 0}\n", encoding="utf-8")
    with pytest.raises(MissionError) as info:
        load_mission(f)
    assert info.value.problems == [f"{f}: airframe.airspeed_m_s: must be > 0 (got 0)"]
    f.write_text(BASE, encoding="utf-8")
    assert load_mission(str(f)).name == "t"


@pytest.mark.parametrize("text, got", [("- a\n- b\n", "a list"), ("just text\n", "a string"), ("42\n", "a number")])
def test_non_mapping_document(text, got):
    line = _only(text)
    assert line.startswith("m.yaml: top level: must be a mapping")
    assert got in line


def test_empty_document():
    assert _only("").startswith("m.yaml: top level: ")


def test_several_problems_one_line_each():
    text = _replace("duration_s: 10", "duration_s: -1").replace("k_delta: 1.0", "k_delta: x") + \
        "model: jsb\nwind: {north_m_s: true}\n"
    problems = _problems(text)
    assert len(problems) == 4, problems
    joined = "\n".join(problems)
    assert "m.yaml: sim.duration_s: must be > 0 (got -1)" in joined
    assert "m.yaml: guidance.k_delta: must be a number (got 'x')" in joined
    assert "m.yaml: model: must be 'jsbsim', 'reduced' or 'unicycle' (got 'jsb')" in joined
    assert "m.yaml: wind.north_m_s: must be a number (got true)" in joined


def test_initial_state_rules():
    no_state = "\n".join(l for l in BASE.splitlines() if not l.startswith("initial_state")) + "\n"
    assert _only(no_state).startswith("m.yaml: initial_state: field required")
    both = BASE + "initial_states: {a: {north_m: 0, east_m: 0, altitude_m: 0, heading_deg: 0}}\n"
    assert _only(both).startswith("m.yaml: initial_states: ")
    bad_name = no_state + "initial_states: {'a b': {north_m: 0, east_m: 0, altitude_m: 0, heading_deg: 0}}\n"
    assert _only(bad_name).startswith("m.yaml: initial_states.a b: invalid name 'a b'")
    # missing state and another problem: both reported at once
    problems = _problems(no_state + "airframe: {roll_limit_deg: 90}\n")
    assert len(problems) == 2 and any(p.startswith("m.yaml: initial_state: ") for p in problems)
    assert any(p.startswith("m.yaml: airframe.roll_limit_deg: must be <= 80 (got 90)") for p in problems)


def test_nested_locations():
    line = _only(_replace("radius_m: 80", "radius_m: 80, frame: {origin_m: [1, a]}"))
    assert line == "m.yaml: path.frame.origin_m[1]: must be a number (got 'a')"
    line = _only(_replace("radius_m: 80", "radius_m: 80, frame: {origin_m: [1, 2, 3]}"))
    assert line.startswith("m.yaml: path.frame.origin_m: must be a list of 2 numbers")
    line = _only(_replace("radius_m: 80", "radius_m: 80, direction: 2"))
    assert line == "m.yaml: path.direction: must be 1 or -1 (got 2)"


def test_metrics_window_inside_flight():
    line = _only(BASE + "metrics: {steady_after_s: 10}\n")
    assert line.startswith("m.yaml: metrics.steady_after_s: must be < sim.duration_s")
    assert load_mission_text(BASE + "metrics: {steady_after_s: 2}\n", "m.yaml").steady_after_for() == 2.0


def test_not_a_number_values():
    assert _only(_replace("radius_m: 80", "radius_m: .nan")).startswith("m.yaml: path.radius_m: must be")
    assert _only(BASE + "home: {alt_msl_m: .inf}\n").startswith("m.yaml: home.alt_msl_m: must be a finite number")
    assert _only(_replace("duration_s: 10", "duration_s: 10, seed: 1.5")) == \
        "m.yaml: sim.seed: must be an integer (got 1.5)"


def test_mission_is_frozen():
    m = load_mission_text(BASE, "m.yaml")
    with pytest.raises(Exception):
        m.name = "other"  # type: ignore[misc]

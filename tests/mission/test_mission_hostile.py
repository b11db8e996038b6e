"""Hostile mission files are refused quickly, in one line per problem, never with a traceback."""

from __future__ import annotations

import time

import pytest

from uavguide.cli.main import main
from uavguide.errors import MissionError, UavguideError
from uavguide.mission.loader import MAX_MISSION_BYTES, load_mission, load_mission_text

BASE = """\
name: t
model: reduced
initial_state: {north_m: 0, east_m: 0, altitude_m: 50, heading_deg: 0}
path: {type: circle, radius_m: 80}
guidance: {k_n: 0.02, k_delta: 1.0}
sim: {duration_s: 10}
"""
PGVF = BASE.replace("guidance: {k_n: 0.02, k_delta: 1.0}", "guidance: {law: pgvf}")


def _problems(text: str, name: str = "m.yaml", limit_s: float = 5.0) -> list[str]:
    t0 = time.perf_counter()
    with pytest.raises(MissionError) as info:
        load_mission_text(text, name)
    assert time.perf_counter() - t0 < limit_s
    for line in info.value.problems:
        assert line.startswith(f"{name}: "), line
        assert len(line) < 500, line
    return info.value.problems


def _path(path_yaml: str, base: str = BASE) -> str:
    return base.replace("{type: circle, radius_m: 80}", path_yaml)


# ------------------------------------------------------------------- 1. YAML bombs


def _bomb(levels: int = 9, width: int = 10) -> str:
    lines = ["b0: &b0 [" + ", ".join(["lol"] * width) + "]"]
    for i in range(1, levels):
        lines.append(f"b{i}: &b{i} [" + ", ".join([f"*b{i - 1}"] * width) + "]")
    return "junk:\n  " + "\n  ".join(lines) + f"\ndescription: *b{levels - 1}\n"


def test_billion_laughs_is_refused_at_once():
    (line,) = _problems(BASE + _bomb(), limit_s=2.0)
    assert "too large" in line and "aliases" in line
    assert "lol, lol" not in line


def test_recursive_alias_is_refused():
    (line,) = _problems("a: &a [1, *a]\n")
    assert "recursive" in line


def test_deep_nesting_is_refused():
    (line,) = _problems(BASE + "description: " + "[" * 200 + "]" * 200 + "\n")
    assert "nested too deeply" in line


def test_huge_file_is_refused_before_parsing(tmp_path):
    f = tmp_path / "big.yaml"
    f.write_text(BASE + "description: '" + "x" * (MAX_MISSION_BYTES + 10) + "'\n")
    with pytest.raises(MissionError) as info:
        load_mission(str(f))
    (line,) = info.value.problems
    assert line.startswith(f"{f}: file too large")
    (line,) = _problems("#" * (MAX_MISSION_BYTES + 1))
    assert "too large" in line


def test_errors_never_repeat_the_whole_input():
    long_key = "k" * 5000
    for text in (f"{long_key}: 1\n{long_key}: 2\n", BASE.replace("name: t", "name: '" + "n/" * 3000 + "'"),
                 _path("{type: spline" + "x" * 5000 + "}")):
        for line in _problems(text):
            assert len(line) < 400, line


# --------------------------------------------------------------- 2. expressions


@pytest.mark.parametrize("expr, needle", [
    ("10**10**10", "exponent"),
    ("x**10**10", "exponent"),
    ("x**(y**(x**y))", "tower"),
    ("2**(64*64*64*64) + x", "exponent"),
    ("x**65", "exponent"),
    ("x*1e300", "too large"),
    ("x*99999999999999999999", "too large"),
    ("999999*999999*999999*x", "too large"),
    ("x ^ y - 1", "write x**2"),
    ("sin(" * 30 + "x" + ")" * 30, "nested too deeply"),
    ("x + " * 200 + "y", "longer than 500"),
    ("x.__class__", "not allowed"),
    ('__import__("os")', "unknown name"),
])
def test_hostile_expressions_are_refused_at_load(expr, needle):
    t0 = time.perf_counter()
    (line,) = _problems(_path(f"{{type: expression, expression: '{expr}'}}"))
    assert line.startswith("m.yaml: path.expression: ") and needle in line, line
    assert time.perf_counter() - t0 < 3.0


def test_reasonable_expressions_still_load():
    for expr in ("25*((x/100)**4 + (y/100)**4 - 1)", "x**2/400 + y**2/100 - 1", "(x+y)**64 - 1",
                 "sin(x/50) - y/100", "x**(y/1000+1) - 3", "x**-2 + y"):
        m = load_mission_text(_path(f"{{type: expression, expression: '{expr}'}}"), "m.yaml")
        assert m.path.expression == expr


# ---------------------------------------------------------------- 3. numbers


@pytest.mark.parametrize("curve, field", [
    ("{type: trefoil3d, center_ned_m: [0, 0, -50], scale_m: .inf}", "path.curve.scale_m"),
    ("{type: trefoil3d, center_ned_m: [0, 0, .nan], scale_m: 100}", "path.curve.center_ned_m[2]"),
    ("{type: trefoil3d, center_ned_m: [0, 0, -50], scale_m: 1e300}", "path.curve.scale_m"),
    ("{type: lissajous3d, center_ned_m: [0, 0, -50], amplitudes_m: [100, 100, 10], "
     "frequencies: [0, 0, 1e-10]}", "path.curve.frequencies[2]"),
    ("{type: lissajous3d, center_ned_m: [0, 0, -50], amplitudes_m: [100, 100, 10], "
     "frequencies: [1e9, 1, 1]}", "path.curve.frequencies[0]"),
    ("{type: ellipse3d, center_ned_m: [0, 0, -50], a_m: 100, b_m: 50, altitude_frequency: 1e200}",
     "path.curve.altitude_frequency"),
    ("{type: ellipse3d, center_ned_m: [0, 0, -50], a_m: 100, b_m: [1, 2, 3, 4]}", "path.curve.b_m"),
    ("{type: ellipse3d, center_ned_m: [0, 0, -50], a_m: 100, b_m: true}", "path.curve.b_m"),
])
def test_parametric_curve_numbers_are_checked(curve, field):
    problems = _problems(_path(f"{{type: parametric, curve: {curve}}}", PGVF))
    assert any(p.startswith(f"m.yaml: {field}: ") for p in problems), problems


@pytest.mark.parametrize("extra, field", [
    ("wind: {north_m_s: 1e9}", "wind.north_m_s"),
    ("wind: {gusts: [{start_s: 1, velocity_ned_m_s: [0, 0, 500]}]}", "wind.gusts[0].velocity_ned_m_s[2]"),
    ("airframe: {airspeed_m_s: 5000}", "airframe.airspeed_m_s"),
    ("noise: {position_m: 1e12}", "noise.position_m"),
    ("home: {alt_msl_m: 1e300}", "home.alt_msl_m"),
    ("description: '" + "d" * 10001 + "'", "description"),
])
def test_numbers_and_sizes_are_bounded(extra, field):
    problems = _problems(BASE + extra + "\n")
    assert any(p.startswith(f"m.yaml: {field}: ") for p in problems), problems


def test_initial_position_magnitude_is_bounded():
    problems = _problems(BASE.replace("north_m: 0", "north_m: 1e300"))
    assert any(p.startswith("m.yaml: initial_state.north_m: must be <=") for p in problems), problems


def test_run_length_is_bounded():
    problems = _problems(BASE.replace("sim: {duration_s: 10}", "sim: {duration_s: 86400, physics_rate_hz: 4800}"))
    assert any(p.startswith("m.yaml: sim.duration_s: ") and "physics steps" in p for p in problems), problems


def test_counts_are_bounded():
    wps = ", ".join(f"[{i}, 0, 50]" for i in range(1001))
    text = BASE.replace("path: {type: circle, radius_m: 80}", f"path: {{type: waypoints, waypoints_m: [{wps}]}}") \
        .replace("guidance: {k_n: 0.02, k_delta: 1.0}", "guidance: {law: hgvf}")
    assert any(p.startswith("m.yaml: path.waypoints_m: must have at most 1000") for p in _problems(text))
    states = ", ".join(f"r{i}: {{north_m: 0, east_m: 0, altitude_m: 50, heading_deg: 0}}" for i in range(101))
    text = BASE.replace("initial_state: {north_m: 0, east_m: 0, altitude_m: 50, heading_deg: 0}",
                        f"initial_states: {{{states}}}")
    assert any(p.startswith("m.yaml: initial_states: must have at most 100") for p in _problems(text))
    assert any(p.startswith("m.yaml: name: ") for p in _problems(BASE.replace("name: t", "name: " + "n" * 101)))


# ------------------------------------------------------ 4. jsbsim model and names


@pytest.mark.parametrize("model, needle", [
    ("/etc/passwd", "must name an .xml file"),
    ("/no/such/dir/x.xml", "not found"),
    ("no_such_plane", "not shipped"),
    ("../../etc/passwd", "must name an .xml file"),
])
def test_jsbsim_model_is_checked_at_load(model, needle):
    (line,) = _problems(BASE + f"airframe: {{jsbsim_model: '{model}'}}\n")
    assert line.startswith("m.yaml: airframe.jsbsim_model: ") and needle in line, line


def test_jsbsim_model_file_must_follow_jsbsim_layout(tmp_path):
    loose = tmp_path / "plane.xml"
    loose.write_text("<fdm_config/>")
    (line,) = _problems(BASE + f"airframe: {{jsbsim_model: '{loose}'}}\n")
    assert "folder of its own name" in line
    good = tmp_path / "plane" / "plane.xml"
    good.parent.mkdir()
    good.write_text("<fdm_config/>")
    assert load_mission_text(BASE + f"airframe: {{jsbsim_model: '{good}'}}\n", "m.yaml").airframe.jsbsim_model \
        == str(good)
    assert load_mission_text(BASE + "airframe: {jsbsim_model: paparazzi_class}\n", "m.yaml")


@pytest.mark.parametrize("name", ["..", ".", ".hidden", "../up", "a/b"])
def test_mission_name_cannot_escape_the_output_folder(name):
    (line,) = _problems(BASE.replace("name: t", f"name: '{name}'"))
    assert line.startswith("m.yaml: name: "), line


# ------------------------------------------------------- 5. flight failures


@pytest.mark.parametrize("exc", [UavguideError("the law cannot fly this state"),
                                 OverflowError("math range error")])
def test_failure_after_validation_is_a_flight_failure(tmp_path, capsys, monkeypatch, exc):
    from uavguide.guidance import gvf

    def broken(self, *args, **kwargs):
        raise exc

    monkeypatch.setattr(gvf.GvfLaw, "step", broken)
    f = tmp_path / "m.yaml"
    f.write_text(BASE)
    rc = main(["sim", str(f), "--out", str(tmp_path / "o"), "--no-progress", "--duration", "1"])
    err = capsys.readouterr().err
    assert rc == 1
    lines = [ln for ln in err.splitlines() if ln.startswith("error: ")]
    assert len(lines) == 1 and lines[0].startswith("error: mission t: flight failed: "), err
    assert str(exc) in lines[0]
    assert "Traceback" not in err

"""End-to-end: missions fly, meet the foundation targets, and are deterministic."""

import json
import math

import numpy as np
import pytest

from uavguide.cli.main import main
from uavguide.mission.loader import load_mission, load_mission_text
from uavguide.sim.runner import SimOptions, fly_mission
from uavguide.summary import flight_summary, without_timing


def test_seed000_sinusoid_meets_the_foundation_target():
    """Reduced-order model, steady 4 m/s wind: steady cross-track RMS < 1 m, no roll
    saturation; in the mission's light turbulence (the reduced model flies it too, since
    the wind is one model for every aircraft) the RMS stays below 2 m.  Both bounds are the
    foundation targets, not loosened to 2x the measured 0.72 m and 1.58 m; the felt wind is
    the mean wind exactly (the reduced model flies in the air mass)."""
    mission = load_mission("seed000_sinusoid")
    assert mission.wind.east_m_s == 4.0 and mission.guidance.k_n == 0.006
    s = flight_summary(fly_mission(mission, SimOptions(model="reduced", turbulence="none")))
    assert s["status"] == "completed"
    assert s["steady_cross_track_rms_m"] < 1.0         # target; measured 0.72 m
    assert s["steady_roll_cmd_saturated_fraction"] == 0.0
    assert s["cross_track_max_m"] > 20.0, "the mission should start well off the path"
    assert s["felt_wind_ned_m_s"] == pytest.approx([0.0, 4.0, 0.0], abs=1e-6)   # measured exact
    t = flight_summary(fly_mission(mission, SimOptions(model="reduced")))
    assert t["status"] == "completed" and t["steady_cross_track_rms_m"] < 2.0   # target; measured 1.58 m


def test_same_mission_and_seed_give_identical_summaries():
    text = load_mission("circle_wind").model_dump_json()
    data = json.loads(text)
    data["noise"] = {"position_m": 0.5, "velocity_m_s": 0.2, "heading_deg": 1.0}
    data["sim"]["duration_s"] = 40.0
    import yaml
    mission = load_mission_text(yaml.safe_dump(data), "noisy.yaml")
    a = without_timing(flight_summary(fly_mission(mission, SimOptions(model="reduced", seed=7))))
    b = without_timing(flight_summary(fly_mission(mission, SimOptions(model="reduced", seed=7))))
    c = without_timing(flight_summary(fly_mission(mission, SimOptions(model="reduced", seed=8))))
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)
    assert json.dumps(a, sort_keys=True) != json.dumps(c, sort_keys=True), "the seed must matter"


def test_cli_sim_writes_the_four_outputs(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    rc = main(["sim", "line_wind", "--out", "out", "--duration", "30", "--no-progress"])
    assert rc == 0
    out = tmp_path / "out"
    for name in ("flight.mcap", "track.png", "errors.png", "summary.json"):
        assert (out / name).stat().st_size > 1000, name
    s = json.loads((out / "summary.json").read_text())
    for key in ("mission", "law", "model", "duration_s", "status", "cross_track_rms_m", "cross_track_max_m",
                "steady_cross_track_rms_m", "steady_cross_track_max_m", "altitude_rms_m", "roll_cmd_rms_rad",
                "roll_cmd_saturated_fraction", "realtime_factor", "guidance_step_us_p50",
                "guidance_step_us_p99"):
        assert key in s, key
    assert s["duration_s"] == 30.0
    assert "steady" in capsys.readouterr().out
    # the plots can be redrawn from the log alone
    (out / "track.png").unlink()
    assert main(["plot", str(out / "flight.mcap")]) == 0
    assert (out / "track.png").exists()


GOOD = ("name: x\ninitial_state: {north_m: 0, east_m: 0, altitude_m: 50, heading_deg: 0}\n"
        "path: {type: circle, radius_m: 80}\nguidance: {k_n: 0.02, k_delta: 1.0}\nsim: {duration_s: 5}\n")


def test_cli_good_minimal_mission_flies(tmp_path):
    f = tmp_path / "good.yaml"
    f.write_text(GOOD)
    assert main(["sim", str(f), "--out", str(tmp_path / "o"), "--no-progress"]) == 0


def test_altitude_and_airspeed_are_captured_and_held():
    text = (GOOD.replace("altitude_m: 50", "altitude_m: 30").replace("duration_s: 5", "duration_s: 90")
            .replace("radius_m: 80}", "radius_m: 80, altitude_m: 50}")
            + "airframe: {airspeed_m_s: 12.0}\n")
    mission = load_mission_text(text, "climb.yaml")
    init = mission.initial_states_map()["main"]
    assert init.altitude_m == 30.0
    res = fly_mission(mission, SimOptions(model="reduced"))
    st = res.log.runs[0].channels["state"]
    cmd = res.log.runs[0].channels["command"]
    alt = -st["down_m"]
    assert np.max(cmd["flight_path_rad"]) == pytest.approx(math.radians(15))   # climbs at the limit
    assert np.all(np.abs(alt[st["t_s"] > 60] - 50.0) < 0.002)                  # measured 8.0e-4 m
    assert np.all(np.abs(st["airspeed_m_s"][st["t_s"] > 60] - 12.0) < 1e-3)    # measured 0 (floor)


@pytest.mark.parametrize("content, needle", [
    (GOOD.replace("type: circle", "type: spline"), "path.type"),
    (GOOD + "airframe: {airspeed_m_s: -3}\n", "airframe.airspeed_m_s"),
    (GOOD.replace("k_n: 0.02, ", "k_n: -0.02, "), "guidance.k_n"),
    ("[unclosed\n", "YAML"),
])
def test_cli_bad_mission_exits_2_and_flies_nothing(tmp_path, capsys, content, needle):
    f = tmp_path / "bad.yaml"
    f.write_text(content)
    rc = main(["sim", str(f), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2
    assert "bad.yaml" in err and needle in err
    assert not (tmp_path / "o").exists()


def test_non_finite_commands_are_never_applied(monkeypatch):
    """A law that returns NaN: the runner holds the last good command and counts it."""
    from uavguide.guidance import gvf

    real_step = gvf.GvfLaw.step

    def broken(self, st):
        out = real_step(self, st)
        if 5.0 <= st.t_s < 6.0:
            out = out._replace(command=out.command._replace(roll_rad=float("nan")))
        return out

    monkeypatch.setattr(gvf.GvfLaw, "step", broken)
    res = fly_mission(load_mission("circle_wind"), SimOptions(model="reduced", duration_s=10.0))
    rec = res.log.runs[0].channels["command"]["roll_rad"]
    assert np.all(np.isfinite(rec))
    assert res.results[0].rejected_commands == 60


def test_a_model_override_whose_rate_does_not_fit_is_bad_input(tmp_path, capsys, monkeypatch):
    """--model jsbsim on a mission whose fdm_rate_hz is no multiple of the guidance rate: exit 2,
    one line naming the field, nothing flown (the loader checks only the mission's own model)."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "rate.yaml").write_text(
        "name: rate\nmodel: reduced\ninitial_state: {north_m: 0, east_m: 0, altitude_m: 60, heading_deg: 0}\n"
        "path: {type: line, angle_deg: 0, altitude_m: 60}\nguidance: {k_n: 0.05, k_delta: 1.0, rate_hz: 50}\n"
        "sim: {duration_s: 5, physics_rate_hz: 50, fdm_rate_hz: 120}\n")
    assert main(["sim", "rate.yaml", "--model", "jsbsim", "--out", "out", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "sim.fdm_rate_hz: must be an integer multiple of guidance.rate_hz (50 Hz)" in err
    assert "nothing was flown" in err and not (tmp_path / "out" / "flight.mcap").exists()

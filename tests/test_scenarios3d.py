"""The seed's four HGVF scenarios and their JSBSim versions fly to the README's figures."""

import pytest

from uavguide.mission.loader import load_mission
from uavguide.sim.runner import SimOptions, fly_mission
from uavguide.summary import flight_summary


@pytest.mark.parametrize("name, rms_m", [
    ("hgvf_s1_line", 0.5), ("hgvf_s2_figure8", 3.0), ("hgvf_s3_holding", 1.5), ("hgvf_s4_spath", 2.0)])
def test_seed_scenarios_complete_on_the_reduced_model(name, rms_m):
    m = load_mission(name)
    assert (m.model, m.airframe.airspeed_m_s, m.guidance.rate_hz) == ("reduced", 50.0, 10.0)
    s = flight_summary(fly_mission(m, SimOptions()))
    assert s["status"] in ("completed", "path_complete")
    assert s["steady_cross_track_rms_m"] < rms_m


@pytest.mark.parametrize("name", ["hgvf_line_jsbsim", "hgvf_holding_jsbsim", "hgvf_spath_jsbsim",
                                  "hgvf_helix_jsbsim"])
def test_lines_arcs_and_helices_on_jsbsim_in_wind(name):
    """Targets: steady 3-D cross-track RMS <= 2 m, no sustained roll saturation on the curve."""
    m = load_mission(name)
    assert m.model == "jsbsim" and m.wind.east_m_s == 4.0
    s = flight_summary(fly_mission(m, SimOptions()))
    assert s["status"] in ("completed", "path_complete")
    assert s["steady_cross_track_rms_m"] <= 2.0
    assert s["steady_roll_cmd_saturated_fraction"] < 0.01


def test_open_paths_end_with_path_complete():
    res = fly_mission(load_mission("hgvf_spath_jsbsim"), SimOptions(duration_s=200))
    run = res.log.runs[0]
    assert run.status == "path_complete"
    assert run.channels["state"]["t_s"][-1] < 199      # it ended on its own
    assert run.channels["hgvf"]["active_index"][-1] == 2


def test_cli_writes_3d_outputs_and_replots_from_the_log(tmp_path):
    import json

    from uavguide.cli.main import main

    out = tmp_path / "o"
    assert main(["sim", "hgvf_spath_jsbsim", "--out", str(out), "--no-progress"]) == 0
    for name in ("flight.mcap", "track.png", "track3d.png", "errors.png", "attitude.png", "summary.json"):
        assert (out / name).stat().st_size > 1000, name
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "path_complete"
    for key in ("steady_lateral_rms_m", "steady_vertical_rms_m", "flight_path_cmd_saturated_fraction",
                "roll_rate_rms_rad_s", "pitch_rate_rms_rad_s"):
        assert key in s, key
    (out / "track3d.png").unlink()
    assert main(["plot", str(out / "flight.mcap")]) == 0
    assert (out / "track3d.png").exists()

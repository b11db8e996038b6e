"""Edge cases that must be named, not silent: every warning on stderr, in summary.json and in the log."""

from __future__ import annotations

import json
import math

import numpy as np

from uavguide.cli.main import main
from uavguide.log.mcap_log import read_flight_log

HEADWIND = """name: headwind
model: reduced
initial_state: {north_m: 0, east_m: 30, altitude_m: 60, heading_deg: 0}
wind: {north_m_s: -13, east_m_s: 0}
path: {type: line, angle_deg: 0, altitude_m: 60}
guidance: {k_n: 0.01, k_delta: 1.0}
sim: {duration_s: 60, physics_rate_hz: 60}
metrics: {steady_after_s: 30}
"""


def test_headwind_beyond_airspeed_is_warned_and_the_offset_still_corrected(tmp_path, capsys, monkeypatch):
    """13 m/s headwind at 11.5 m/s airspeed, 30 m off the line: the aircraft is blown back but
    closes the lateral offset (the old hold-heading fallback stayed 30 m off)."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "hw.yaml").write_text(HEADWIND)
    rc = main(["sim", "hw.yaml", "--out", "out", "--no-progress"])
    assert rc == 0
    err = capsys.readouterr().err
    assert "warning: wind_near_airspeed:" in err and "warning: wind_above_airspeed:" in err
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    codes = [w["code"] for w in s["warnings"]]
    assert codes == ["wind_near_airspeed", "wind_above_airspeed"]
    assert s["wind_above_airspeed_fraction"] == 1.0
    assert s["steady_cross_track_max_m"] < 1.0
    assert s["felt_wind_ned_m_s"][0] < -12.8                    # it really flew in that wind
    log = read_flight_log(tmp_path / "out" / "flight.mcap")
    assert [w["code"] for w in log.meta["warnings"]] == codes
    st = log.runs[0].channels["state"]
    assert st["north_m"][-1] < -50.0                              # blown back, as physics demands
    png = tmp_path / "out" / "wind.png"                           # felt wind, estimate and mean
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000


def test_a_flight_ending_before_the_steady_window_reports_null_steady_figures(tmp_path, capsys, monkeypatch):
    from uavguide.guidance import gvf

    real = gvf.GvfLaw.step

    def dive(self, st):
        out = real(self, st)
        return out._replace(command=out.command._replace(pitch_rad=math.radians(-15),
                                                         flight_path_rad=math.radians(-15)))

    monkeypatch.setattr(gvf.GvfLaw, "step", dive)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "hw.yaml").write_text(HEADWIND.replace("north_m_s: -13", "north_m_s: 0"))
    rc = main(["sim", "hw.yaml", "--out", "out", "--no-progress"])
    assert rc == 1                                               # ground impact is a failed flight
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert s["status"] == "ground_impact"
    run = s["runs"]["main"]
    assert run["duration_s"] < 30 and run["steady_window_reached"] is False
    for k in ("steady_cross_track_rms_m", "steady_cross_track_max_m", "altitude_rms_m",
              "steady_roll_cmd_saturated_fraction"):
        assert run[k] is None and s[k] is None, k
    assert run["cross_track_rms_m"] is not None                  # whole-flight figures stay
    assert "steady_window_not_reached" in [w["code"] for w in s["warnings"]]
    assert "warning: steady_window_not_reached:" in capsys.readouterr().err


def test_a_benign_mission_has_no_warnings(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "ok.yaml").write_text(HEADWIND.replace("north_m_s: -13", "north_m_s: 3"))
    assert main(["sim", "ok.yaml", "--out", "out", "--no-progress", "--duration", "40"]) == 0
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert s["warnings"] == [] and "warning:" not in capsys.readouterr().err
    assert np.isclose(s["felt_wind_ned_m_s"][0], 3.0, atol=0.05)

"""``uavguide replay``: a logged flight run again through the law.

* regression: a uavguide log replayed with its own law and gains gives its own commands bit
  for bit (and a changed gain does not, so the check can fail);
* open loop: the tlog of the same ``fly`` (the messages on the wire, the vehicle's clock)
  gives the daemon's commands within measured bounds;
* re-fly: the simulator flying the mission from the recorded start, in the log's wind, lands
  within 20 % of the real flight's steady cross-track RMS (JSBSim against the JSBSim SITL).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from uavguide.log.mcap_log import write_flight_log
from uavguide.mission.loader import load_mission
from uavguide.replay import read_flight
from uavguide.replay.run import replay_open_loop, replay_uavguide_log, write_replay_outputs
from uavguide.sim.runner import SimOptions, fly_mission
from repo_paths import ROOT

SHARED_LOGS = ROOT.parent / "shared" / "data" / "logs"
CLI = [sys.executable, "-m", "uavguide.cli.main"]


@pytest.fixture(scope="module")
def sim_log(tmp_path_factory):
    path = tmp_path_factory.mktemp("sim") / "flight.mcap"
    r = fly_mission(load_mission("seed000_sinusoid"), SimOptions(model="reduced", duration_s=60.0))
    write_flight_log(r.log, path)
    return path


def test_a_sim_log_replayed_with_its_own_law_gives_its_commands_bit_for_bit(sim_log, tmp_path):
    result, mission = replay_uavguide_log(sim_log)
    d = result.differences()
    assert result.kind == "regression" and d["exact"], d
    assert d["roll_cmd_compared"] == 3601 and d["roll_cmd_diff_max_rad"] == 0.0
    assert d["flight_path_cmd_diff_max_rad"] == 0.0
    summary, written = write_replay_outputs(result, mission, tmp_path, source={"log": str(sim_log), "format": "mcap"})
    on_disk = json.loads((tmp_path / "replay.json").read_text())
    assert on_disk["exact"] is True and on_disk["cycles"] == 3601
    for key in ("roll_cmd_diff_rms_rad", "roll_cmd_diff_max_rad", "flight_path_cmd_diff_max_rad",
                "recorded_steady_cross_track_rms_m", "realtime_factor"):
        assert key in on_disk
    assert all(p.stat().st_size > 0 for p in written)


def test_a_changed_gain_is_seen_as_a_difference(sim_log):
    result, _ = replay_uavguide_log(sim_log, gains={"k_n": 0.012})          # the mission flies 0.006
    d = result.differences()
    assert result.kind == "open_loop" and not d["exact"]
    assert d["roll_cmd_diff_max_rad"] > math.radians(1.0)


@pytest.mark.slow
def test_a_fly_log_and_its_tlog_reproduce_the_daemons_commands(tmp_path):
    out = tmp_path / "fly"
    p = subprocess.run(CLI + ["fly", "circle_wind", "--sitl-model", "reduced", "--speedup", "4", "--duration", "40",
                              "--log", str(out), "-q"], capture_output=True, text=True, timeout=240)
    assert p.returncode == 0, p.stderr[-2000:]
    # the MCAP: bit for bit
    result, _ = replay_uavguide_log(out / "flight.mcap")
    d = result.differences()
    assert d["exact"] and d["roll_cmd_compared"] > 2000, d
    # the tlog of the same flight: what went over the wire, interpolated at the law's own rate on
    # the vehicle's clock; the daemon predicted each state one round trip ahead, the replay does not
    flight = read_flight(out / "flight.tlog")
    assert flight.source.format == "tlog" and flight.duration_s > 35.0     # the vehicle's 40 s, not 10 s of wall
    res, _ = replay_open_loop(flight, load_mission("circle_wind"), pitch_offset_rad=math.radians(2.25))
    late = res.t_s > res.t_s[0] + 5.0                                    # after the takeover
    droll = np.abs(res.replayed_roll_rad - res.recorded_roll_rad)[late]
    dpitch = np.abs(res.replayed_pitch_rad - res.recorded_pitch_rad)[late]
    # measured: roll RMS 0.05 deg, max 0.6 deg; pitch within 0.3 deg once the altitude loop settled
    assert np.sqrt(np.nanmean(droll ** 2)) < math.radians(0.3)
    assert np.nanmax(droll) < math.radians(2.0)
    assert np.nanmedian(dpitch) < math.radians(0.5)


@pytest.mark.slow
def test_refly_of_a_jsbsim_flight_lands_within_20_percent_of_it(tmp_path):
    out = tmp_path / "fly"
    p = subprocess.run(CLI + ["fly", "seed000_sinusoid", "--speedup", "4", "--duration", "150", "--log", str(out),
                              "-q"], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    p = subprocess.run(CLI + ["replay", str(out / "flight.mcap"), "--refly", "--model", "jsbsim",
                              "--out", str(tmp_path / "replay")], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    r = json.loads((tmp_path / "replay" / "replay.json").read_text())
    real = json.loads((out / "summary.json").read_text())["steady_cross_track_rms_m"]
    assert r["recorded_steady_cross_track_rms_m"] == pytest.approx(real, rel=1e-3)     # the same metric
    refl = r["refly"]["steady_cross_track_rms_m"]
    assert r["refly"]["status"] == "completed"
    assert abs(refl - real) <= 0.2 * real, (real, refl)                 # measured 0.566 m vs 0.540 m
    assert r["refly"]["wind_ned_m_s"][1] == pytest.approx(4.0, abs=0.5)  # the log's estimated wind


def test_a_log_from_another_tool_needs_a_mission_and_says_so(tmp_path):
    from pymavlink.dialects.v20 import ardupilotmega as mav

    from uavguide.log.tlog import TlogWriter

    m = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    path = tmp_path / "moving.tlog"
    with TlogWriter(path) as w:
        for k in range(200):
            t = 1_700_000_000.0 + 0.1 * k
            w.write(m.heartbeat_encode(1, 3, 129, 15, 4).pack(m), t)
            w.write(m.global_position_int_encode(100 * k, 532194000 + 100 * k, 65665000, 60000, 50000, 1000, 0, 0,
                                                 0).pack(m), t)
            w.write(m.attitude_encode(100 * k, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0).pack(m), t)
    p = subprocess.run(CLI + ["replay", str(path)], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "give --mission" in p.stderr and "Traceback" not in p.stderr, p.stderr
    p = subprocess.run(CLI + ["replay", str(path), "--mission", "line_wind", "--out", str(tmp_path / "r")],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert "open_loop replay" in p.stdout and (tmp_path / "r" / "replay.json").exists()
    # uavguide plot draws it too, against the mission's path; without one it says what it needs
    p = subprocess.run(CLI + ["plot", str(path), "--mission", "line_wind", "--out", str(tmp_path / "p")],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    for name in ("track.png", "errors.png", "attitude.png"):
        assert (tmp_path / "p" / name).stat().st_size > 10_000
    p = subprocess.run(CLI + ["plot", str(path)], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "give --mission" in p.stderr


@pytest.mark.skipif(not (SHARED_LOGS / "sample.ulg").exists(), reason="the shared PX4 sample logs are not here")
def test_a_ulog_whose_vehicle_never_moved_is_one_line_exit_2(tmp_path):
    p = subprocess.run(CLI + ["replay", str(SHARED_LOGS / "sample.ulg"), "--mission", "circle_wind",
                              "--out", str(tmp_path)], capture_output=True, text=True, timeout=60)
    errors = [ln for ln in p.stderr.splitlines() if ln.startswith("error:")]
    assert p.returncode == 2 and len(errors) == 1 and "never moved" in errors[0], p.stderr


def test_garbage_is_refused_in_one_line(tmp_path):
    bad = tmp_path / "junk.bin"
    bad.write_bytes(bytes(range(256)) * 40)
    p = subprocess.run(CLI + ["replay", str(bad)], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert len([ln for ln in p.stderr.splitlines() if ln.startswith("error:")]) == 1, p.stderr


def test_the_lead_moves_each_state_as_the_daemon_predicts():
    """--lead: a straight, level state moves v * lead along its velocity (closed form); a turning
    one along the circle of its yaw rate with the wind added (the daemon's propagate_state)."""
    from uavguide.replay.run import SAMPLE_FIELDS, _propagate_rows

    ix = {f: i for i, f in enumerate(SAMPLE_FIELDS)}
    row = np.zeros((2, len(SAMPLE_FIELDS)))
    row[:, ix["v_north_m_s"]] = 12.0
    row[:, ix["airspeed_m_s"]] = 12.0
    row[:, ix["down_m"]] = -50.0
    row[1, ix["yaw_rate_rad_s"]] = 0.2                       # turning: radius 12 / 0.2 = 60 m
    _propagate_rows(row, 0.5)
    assert row[0, ix["north_m"]] == pytest.approx(6.0) and row[0, ix["east_m"]] == pytest.approx(0.0)
    assert row[0, ix["t_s"]] == pytest.approx(0.5)
    ang = 0.2 * 0.5
    assert row[1, ix["north_m"]] == pytest.approx(60.0 * math.sin(ang), rel=1e-9)
    assert row[1, ix["east_m"]] == pytest.approx(60.0 * (1.0 - math.cos(ang)), rel=1e-9)
    assert row[1, ix["yaw_rad"]] == pytest.approx(ang, rel=1e-9)

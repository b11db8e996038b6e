"""`uavguide sim` streams its log while flying: a run killed with SIGKILL (or a power loss)
leaves a flight.mcap that the strict reader refuses and ``recover=True`` / ``uavguide plot``
read up to the last complete chunk; a run that ends (or is stopped) finishes it in place as the
complete log (read back: the flight ``write_flight_log`` writes), or, when the live log failed,
replaces it with ``write_flight_log``'s bytes."""

from __future__ import annotations

import io
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from uavguide.errors import LogError
from uavguide.log.mcap_log import (STATUS_LOG_CUT, LiveFlightLog, read_flight_log,
                                   replace_flight_log, write_flight_log)
from uavguide.mission.loader import load_mission
from uavguide.sim.runner import SimOptions, fly_mission

RATE_HZ = 60.0      # seed000_sinusoid's guidance rate


def _wait_for(pred, timeout_s: float, step_s: float = 0.05) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(step_s)
    return pred()


def _flown_s(path) -> float:
    """The last state time of a (cut) log, 0 when nothing is recoverable yet."""
    try:
        st = read_flight_log(path, recover=True).runs[0].channels["state"]["t_s"]
    except (LogError, IndexError, KeyError):
        return 0.0
    return float(st[-1]) if len(st) else 0.0


def test_sim_killed_with_sigkill_leaves_a_log_that_recover_and_plot_read(tmp_path, capsys):
    out = tmp_path / "out"
    log_path = out / "flight.mcap"
    err_path = tmp_path / "stderr.txt"
    with open(err_path, "w") as err:
        proc = subprocess.Popen([sys.executable, "-m", "uavguide.cli.main", "sim", "seed000_sinusoid",
                                 "--model", "reduced", "--duration", "40000", "--out", str(out),
                                 "--no-progress"], stdout=subprocess.DEVNULL, stderr=err)
    try:
        # the live log appears with the first step (after the imports)
        assert _wait_for(lambda: log_path.exists() or proc.poll() is not None, 15.0), "no live log"
        assert proc.poll() is None, err_path.read_text()
        started = time.monotonic()
        time.sleep(1.5)
        snap = tmp_path / "snapshot.mcap"          # what a kill -9 now would leave
        shutil.copyfile(log_path, snap)
        time.sleep(max(0.0, 3.0 - (time.monotonic() - started)))
        assert proc.poll() is None, err_path.read_text()
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        wall_s = time.monotonic() - started
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
    assert proc.returncode == -signal.SIGKILL
    assert not (out / "summary.json").exists()              # it really died mid-flight
    assert "LOG_FAILED" not in err_path.read_text()

    with pytest.raises(LogError, match="truncated"):
        read_flight_log(log_path)                            # strict: refuses the cut log
    log = read_flight_log(log_path, recover=True)
    assert log.meta["mission"] == "seed000_sinusoid" and log.path["type"]
    run = log.runs[0]
    assert run.status == STATUS_LOG_CUT
    st = run.channels["state"]
    n = len(st["t_s"])
    t_last = float(st["t_s"][-1])
    # every step up to the last complete chunk, on the exact step clock, none missing
    assert np.array_equal(st["t_s"], np.arange(n) / RATE_HZ)
    assert t_last > 5.0
    # plausible: the reduced model flies well below 20000x real time on any machine
    assert t_last < 20000.0 * (wall_s + 15.0)
    for ch in ("command", "diagnostics", "air"):
        assert len(run.channels[ch]["t_s"]) == n, ch         # whole steps only
    assert np.array_equal(run.channels["diagnostics"]["t_s"], st["t_s"])
    assert np.all(np.isfinite(st["north_m"])) and np.all(np.isfinite(st["airspeed_m_s"]))
    # flushed while flying: the 1.5 s before the kill reached the disk
    t_snap = _flown_s(snap)
    assert 0.0 < t_snap < t_last
    rec = log.meta["recovered"]
    assert 0 < rec["bytes_used"] <= rec["file_bytes"] == log_path.stat().st_size
    assert rec["messages"] >= 4 * n + 2                      # 4 channels per step, meta, path

    from uavguide.cli.main import main

    capsys.readouterr()
    assert main(["plot", str(log_path), "--out", str(tmp_path / "plots")]) == 0
    said = capsys.readouterr().err
    m = re.search(r"warning: log_cut: .*flight\.mcap: recovered (\d+) messages from the first "
                  r"(\d+) of (\d+) bytes", said)
    assert m, said
    assert [int(g) for g in m.groups()] == [rec["messages"], rec["bytes_used"], rec["file_bytes"]]
    assert (tmp_path / "plots" / "track.png").stat().st_size > 10_000


def test_a_finished_sim_completes_the_live_log(tmp_path, capsys):
    from uavguide.cli.main import main

    out = tmp_path / "out"
    assert main(["sim", "seed000_sinusoid", "--model", "reduced", "--duration", "20", "--out", str(out),
                 "--no-progress"]) == 0
    assert "LOG_FAILED" not in capsys.readouterr().err
    names = sorted(os.listdir(out))
    assert names == sorted(["flight.mcap", "track.png", "errors.png", "attitude.png", "wind.png",
                            "summary.json"]), names      # no temporary file left behind
    log = read_flight_log(out / "flight.mcap")               # complete: the strict reader reads it
    assert log.runs[0].status == "completed" and "recovered" not in log.meta
    assert "warnings" in log.meta                            # the final meta, summary's warnings in
    # the live log finished in place: it reads back as the log write_flight_log writes
    buf = io.BytesIO()
    write_flight_log(log, buf)
    buf.seek(0)
    again = read_flight_log(buf)
    assert again.meta == log.meta and again.path == log.path
    assert [(r.name, r.status) for r in again.runs] == [(r.name, r.status) for r in log.runs]
    for ra, rb in zip(log.runs, again.runs):
        assert list(ra.channels) == list(rb.channels)
        for ch, cols in ra.channels.items():
            assert list(cols) == list(rb.channels[ch])
            for k, col in cols.items():
                assert np.array_equal(col, rb.channels[ch][k], equal_nan=True), (ch, k)


def _fly_live(tmp_path, mission, opts, **live_options):
    live = LiveFlightLog(tmp_path / "flight.mcap", **live_options)
    try:
        result = fly_mission(mission, opts, log_sink=live)
    finally:
        live.close()
    return live, result


def _same_bytes_as_write_flight_log(tmp_path, result, live) -> None:
    replace_flight_log(result.log, tmp_path / "flight.mcap", live)
    buf = io.BytesIO()
    write_flight_log(result.log, buf)
    assert (tmp_path / "flight.mcap").read_bytes() == buf.getvalue()
    assert os.listdir(tmp_path) == ["flight.mcap"]          # the temporary file is gone


def test_the_complete_log_is_byte_identical_to_write_flight_log(tmp_path):
    """Normal end, a stopped flight, held (rejected) commands and several runs: the log written
    from the rows encoded while flying is the bytes write_flight_log writes."""
    live, result = _fly_live(tmp_path, load_mission("seed000_sinusoid"),
                             SimOptions(model="reduced", duration_s=30.0))
    assert live.failed is None and live.row_texts(result.log.runs[0].name) is not None
    _same_bytes_as_write_flight_log(tmp_path, result, live)

    # several runs (initial states) in one file
    d = tmp_path / "runs"
    d.mkdir()
    live, result = _fly_live(d, load_mission("seed000_cassini_moving"),
                             SimOptions(model="reduced", duration_s=3.0))
    assert len(result.log.runs) > 1
    _same_bytes_as_write_flight_log(d, result, live)


def test_stopped_and_held_commands_give_the_same_bytes(tmp_path, monkeypatch):
    from uavguide.guidance import gvf

    real = gvf.GvfLaw.step
    calls = [0]

    def sometimes_bad(self, state):
        out = real(self, state)
        calls[0] += 1
        if calls[0] % 7 == 0:                                # rejected: the last command is held
            out = out._replace(command=out.command._replace(roll_rad=math.nan))
        if calls[0] == 900:                                  # Ctrl-C mid-flight
            raise KeyboardInterrupt
        return out

    monkeypatch.setattr(gvf.GvfLaw, "step", sometimes_bad)
    live, result = _fly_live(tmp_path, load_mission("circle_wind"),
                             SimOptions(model="reduced", duration_s=60.0))
    assert result.log.runs[0].status == "stopped" and result.results[0].rejected_commands > 100
    _same_bytes_as_write_flight_log(tmp_path, result, live)


def test_a_failing_log_disk_is_reported_once_and_the_flight_goes_on(tmp_path):
    if not os.path.exists("/dev/full"):
        pytest.skip("needs /dev/full")
    failures: list[str] = []
    live = LiveFlightLog("/dev/full", on_failure=failures.append)
    result = fly_mission(load_mission("seed000_sinusoid"), SimOptions(model="reduced", duration_s=20.0),
                         log_sink=live)
    live.close()
    assert len(failures) == 1 and "No space left on device" in failures[0], failures
    assert result.log.runs[0].status == "completed"
    assert len(result.log.runs[0].channels["state"]["t_s"]) == 20 * 60 + 1
    assert live.row_texts(result.log.runs[0].name) is None   # nothing half-kept to reuse
    # the complete log is still written, by the slow path
    replace_flight_log(result.log, tmp_path / "flight.mcap", live)
    buf = io.BytesIO()
    write_flight_log(result.log, buf)
    assert (tmp_path / "flight.mcap").read_bytes() == buf.getvalue()


def test_nothing_flown_leaves_no_live_log(tmp_path):
    live = LiveFlightLog(tmp_path / "flight.mcap")
    live.begin({"mission": "m"}, {"type": "line"})
    live.close()
    assert not (tmp_path / "flight.mcap").exists()

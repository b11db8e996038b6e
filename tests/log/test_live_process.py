"""The live log written by a forked process (uavguide/log/live_process.py): the same log as
written in the flight's own process, a writer that dies or whose disk fails is said once and
the flight goes on (the complete log then written whole), and no writer outlives its parent."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from uavguide.log.live_process import ForkedLiveLog
from uavguide.log.mcap_log import LiveFlightLog, read_flight_log, replace_flight_log
from uavguide.mission.loader import load_mission
from uavguide.sim.runner import SimOptions, fly_mission

from proctools import alive, children

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="the writer is forked (no os.fork here)")
OPTS = SimOptions(model="reduced", duration_s=20.0)


def _same_channels(a, b) -> None:
    assert [(r.name, r.status) for r in a.runs] == [(r.name, r.status) for r in b.runs]
    for ra, rb in zip(a.runs, b.runs):
        assert list(ra.channels) == list(rb.channels)
        for ch, cols in ra.channels.items():
            for k, col in cols.items():
                if k != "guidance_step_us":                  # the one timing column
                    assert np.array_equal(col, rb.channels[ch][k], equal_nan=True), (ch, k)


def test_the_forked_writer_finishes_the_same_log_as_the_flights_own_process(tmp_path):
    mission = load_mission("seed000_cassini_moving")
    logs = {}
    for name, make in (("forked", ForkedLiveLog), ("here", LiveFlightLog)):
        live = make(tmp_path / f"{name}.mcap")
        result = fly_mission(mission, OPTS, log_sink=live)
        live.close()
        result.log.meta["warnings"] = [{"code": "x", "text": "the final meta"}]
        assert live.finish(result.log) is True
        logs[name] = read_flight_log(tmp_path / f"{name}.mcap")          # complete: the strict reader
    assert logs["forked"].meta["warnings"] == [{"code": "x", "text": "the final meta"}]
    strip = lambda m: {k: v for k, v in m.items() if k not in ("start_unix_ns", "start_utc")}  # noqa: E731
    assert strip(logs["forked"].meta) == strip(logs["here"].meta)
    _same_channels(logs["forked"], logs["here"])


@pytest.mark.parametrize("seen_first", ["when_sending", "by_its_report_pipe"])
def test_a_writer_that_dies_is_said_once_and_the_flight_goes_on(tmp_path, seen_first):
    # by_its_report_pipe: the writer is dead before the first step, so the parent learns it from
    # its report pipe's end of file (not from a failed write) and must then send nothing more
    # (it once went on to write to the closed pipe and raised TypeError in the flight)
    import select

    said: list[str] = []
    live = ForkedLiveLog(tmp_path / "flight.mcap", on_failure=said.append)
    os.kill(live._pid, signal.SIGKILL)
    if seen_first == "by_its_report_pipe":
        assert select.select([live._replies], [], [], 30.0)[0], "the dead writer's pipe never ended"
    result = fly_mission(load_mission("circle_wind"), OPTS, log_sink=live)
    live.close()
    assert result.log.runs[0].status == "completed"
    assert len(result.log.runs[0].channels["state"]["t_s"]) == 20 * 60 + 1
    assert live.finish(result.log) is False                  # the caller writes it whole
    assert len(said) == 1 and "log writer" in said[0], said
    replace_flight_log(result.log, tmp_path / "flight.mcap", live)
    _same_channels(read_flight_log(tmp_path / "flight.mcap"), result.log)


def test_a_full_disk_in_the_writer_reaches_the_parent(tmp_path):
    if not os.path.exists("/dev/full"):
        pytest.skip("needs /dev/full")
    said: list[str] = []
    live = ForkedLiveLog("/dev/full", on_failure=said.append)
    result = fly_mission(load_mission("circle_wind"), OPTS, log_sink=live)
    live.close()
    assert result.log.runs[0].status == "completed"
    assert live.finish(result.log) is False                  # it waits for the writer's word
    assert len(said) == 1 and "No space left on device" in said[0], said


def test_rows_that_overflow_the_pipe_of_a_stopped_writer_arrive_whole(tmp_path):
    """The flight writes each batch straight into the pipe while it has room; with the writer
    stopped (SIGSTOP) the pipe fills, a batch goes in part, its rest and every later batch wait
    for the sender thread, and the flight never waits.  Resumed, the writer receives every
    message whole and in order: the same log as written in the flight's own process."""
    mission = load_mission("circle_wind")
    opts = SimOptions(model="reduced", duration_s=300.0)      # about 7 MB of batches: several pipes full
    live = ForkedLiveLog(tmp_path / "forked.mcap")
    os.kill(live._pid, signal.SIGSTOP)
    try:
        t0 = time.monotonic()
        result = fly_mission(mission, opts, log_sink=live)
        flew_s = time.monotonic() - t0
        assert live._queue or live._sending, "the pipe never filled: nothing reached the sender thread"
    finally:
        os.kill(live._pid, signal.SIGCONT)
    live.close()
    assert live.finish(result.log) is True
    here = LiveFlightLog(tmp_path / "here.mcap")
    again = fly_mission(mission, opts, log_sink=here)
    here.close()
    assert here.finish(again.log) is True
    _same_channels(read_flight_log(tmp_path / "forked.mcap"), read_flight_log(tmp_path / "here.mcap"))
    assert flew_s < 120.0                                         # the flight did not wait for the writer


def test_the_writer_ends_with_a_parent_killed_by_sigkill(tmp_path):
    code = textwrap.dedent(f"""
        import time
        from uavguide.log.live_process import ForkedLiveLog
        live = ForkedLiveLog({str(tmp_path / "flight.mcap")!r})
        print(live._pid, flush=True)
        time.sleep(60)
    """)
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        pid = int(proc.stdout.readline())
        assert alive(pid)
    finally:
        proc.kill()
        proc.wait(timeout=10)
    deadline = time.monotonic() + 20.0
    while alive(pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not alive(pid), "the log writer outlived its parent"


def test_a_sim_that_fails_leaves_no_writer_behind(tmp_path, capsys):
    # a flight that fails after validation (here: a rate the model cannot fly) returns at once;
    # the writer forked for its live log must be reaped with it, not left waiting on its pipe
    from uavguide.cli.main import main

    if not os.path.isdir("/proc/self"):
        pytest.skip("needs /proc to list child processes")
    (tmp_path / "rate.yaml").write_text(      # JSBSim's 120 Hz is no multiple of 50 Hz guidance
        "name: rate\nmodel: reduced\ninitial_state: {north_m: 0, east_m: 0, altitude_m: 60, heading_deg: 0}\n"
        "path: {type: line, angle_deg: 0, altitude_m: 60}\nguidance: {k_n: 0.05, k_delta: 1.0, rate_hz: 50}\n"
        "sim: {duration_s: 5, physics_rate_hz: 50, fdm_rate_hz: 120}\n")
    before = children()
    code = main(["sim", str(tmp_path / "rate.yaml"), "--model", "jsbsim", "--no-progress", "--helpers", "2",
                 "--out", str(tmp_path / "out")])
    assert code == 2                           # found by the runner, after the helpers started
    assert children() <= before, "a helper process outlived uavguide sim"

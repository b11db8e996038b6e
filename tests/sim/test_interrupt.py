"""A flight that is stopped (Ctrl-C, SIGTERM) ends with the status ``stopped`` and keeps its
log, summary and plots: the flight so far is not lost, and it is not called completed."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

from uavguide.log.mcap_log import read_flight_log


def test_sigterm_mid_flight_leaves_a_log_and_an_honest_status(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "uavguide.cli.main", "sim", "seed000_sinusoid",
                             "--model", "reduced", "--duration", "40000", "--out", str(out), "--no-progress"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(2.5)                       # imports, then about a second of flying
        assert proc.poll() is None, proc.communicate()
        proc.send_signal(signal.SIGTERM)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
    assert proc.returncode == 1, (stdout, stderr)
    assert "Traceback" not in stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "stopped"
    log = read_flight_log(out / "flight.mcap")           # a complete, strict-readable log
    st = log.runs[0].channels["state"]
    assert log.runs[0].status == "stopped"
    assert 10.0 < st["t_s"][-1] < 40000.0                 # some flight, not all of it
    assert len(log.runs[0].channels["command"]["t_s"]) == len(st["t_s"])
    assert (out / "track.png").exists()

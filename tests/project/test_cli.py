"""Every command of the ``uavguide`` CLI, run end to end as a user runs it (a subprocess).

``sim`` and ``plot`` are run by tests/sim/test_sim.py, ``fly`` with faults by
tests/link/test_fault_matrix.py; here: ``missions``, ``bench-step``, ``bench-link``, ``fly`` over
loopback with each profile, and ``sitl`` in its own process with ``fly --connect`` against it.
Every process a test starts, it stops (``timeout`` bounds each one).
"""

from __future__ import annotations

import json
import re
import subprocess
import sys

import pytest
from linkkit import stop_process

from uavguide.errors import LinkError, LogError, MissionError, PathError, SimError, UavguideError
from uavguide.link.connection import free_udp_port
from uavguide.mission.loader import list_shipped_missions

CLI = [sys.executable, "-m", "uavguide.cli.main"]


def _run(args, timeout_s):
    return subprocess.run(CLI + args, capture_output=True, text=True, timeout=timeout_s)


def test_a_reader_that_stops_early_gets_no_traceback():
    # `uavguide missions | head -1`: the pipe closes after the first line
    p = subprocess.Popen(CLI + ["missions"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    first = p.stdout.readline()
    p.stdout.close()
    err = p.stderr.read().decode()
    rc = p.wait(timeout=60)
    assert first.startswith(b"circle_wind")
    assert "Traceback" not in err and "BrokenPipeError" not in err, err
    assert rc == 141                     # 128 + SIGPIPE, as a tool the pipe ended


def test_missions_lists_every_shipped_mission():
    p = _run(["missions"], 60)
    assert p.returncode == 0, p.stderr
    names = [line.split()[0] for line in p.stdout.splitlines() if line.strip()]
    assert names == list_shipped_missions()


def test_laws_lists_every_law_of_the_registry_with_its_paths():
    from uavguide.laws import LAWS

    p = _run(["laws"], 60)
    assert p.returncode == 0, p.stderr
    heads = [line.split(":")[0] for line in p.stdout.splitlines() if line and not line.startswith(" ")
             and not line.startswith("every law")]
    assert heads == list(LAWS)
    for name, cfg in LAWS.items():
        block = p.stdout.split(f"{name}: ", 1)[1]
        assert f"flies: {', '.join(cfg.path_types)}" in block.splitlines()[1]


def test_bench_step_prints_finite_step_times():
    p = _run(["bench-step", "--samples", "300", "--sim-seconds", "10"], 300)
    assert p.returncode == 0, p.stderr
    rows = re.findall(r"^(\w[\w/ .-]*?)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)\s*$", p.stdout, re.M)
    assert len(rows) >= 5, p.stdout
    for _, p50, p99, mx in rows:
        assert 0.0 < float(p50) <= float(p99) <= float(mx), p.stdout
    assert "real-time factor" in p.stdout


@pytest.mark.slow
def test_bench_link_prints_latency_and_jitter():
    p = _run(["bench-link", "--seconds", "3", "--model", "reduced"], 120)
    assert p.returncode == 0, p.stderr
    m = re.search(r"SET_ATTITUDE_TARGET sent: p50 ([\d.]+) ms, p99 ([\d.]+) ms", p.stdout)
    assert m and 0.0 < float(m.group(1)) <= float(m.group(2)), p.stdout
    assert re.search(r"jitter at 60 Hz: p99 [\d.]+ ms", p.stdout), p.stdout


@pytest.mark.slow
@pytest.mark.parametrize("profile, mode", [("ardupilot", "GUIDED"), ("px4", "OFFBOARD")])
def test_fly_flies_the_builtin_sitl_with_each_profile(tmp_path, profile, mode):
    out = tmp_path / "out"
    # 4x, not 8x: beside two busy loops and a mutation check the daemon at 8x sent 557 targets of 1200
    p = _run(["fly", "circle_wind", "--profile", profile, "--sitl-model", "reduced", "--speedup", "4",
              "--duration", "20", "--log", str(out)], 180)
    assert p.returncode == 0, (p.stdout, p.stderr)
    assert f"in control: sending attitude targets in {mode}" in p.stdout + p.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "completed", s["status"]
    # 60 Hz for 20 s of vehicle time, less the start-up (mode switch; PX4 pre-streams 0.5 s), and
    # on a loaded machine the cycles the daemon skips to keep up
    assert s["link"]["commands_sent"] > 0.6 * 60 * 20, s["link"]["commands_sent"]
    for name in ("flight.mcap", "track.png", "errors.png"):
        assert (out / name).stat().st_size > 0


@pytest.mark.slow
def test_sitl_process_and_fly_connect(tmp_path):
    port = free_udp_port()
    vehicle = subprocess.Popen(CLI + ["sitl", "--model", "reduced", "--listen", f"udpin:127.0.0.1:{port}",
                                      "--speedup", "4", "--duration", "60"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        out = tmp_path / "out"
        p = _run(["fly", "seed000_sinusoid", "--connect", f"udpout:127.0.0.1:{port}", "--take-control",
                  "--duration", "15", "--log", str(out)], 120)
        assert p.returncode == 0, (p.stdout, p.stderr)
        s = json.loads((out / "summary.json").read_text())
        assert s["status"] == "completed" and s["link"]["commands_sent"] > 0.8 * 60 * 15
    finally:
        stop_process(vehicle, 10)


def test_fly_with_no_vehicle_says_where_it_waits_and_exits_1_once(tmp_path):
    from uavguide.link.connection import free_udp_port

    url = f"udpin:127.0.0.1:{free_udp_port()}"
    p = _run(["fly", "circle_wind", "--connect", url, "--heartbeat-timeout", "1.5", "--log", str(tmp_path / "o")], 60)
    assert p.returncode == 1, (p.stdout, p.stderr)                # a missing vehicle is not bad input (2)
    assert f"waiting for a heartbeat on {url} (up to 1.5 s)" in p.stdout
    said = (p.stdout + p.stderr).count("no vehicle heartbeat within 1.5 s")
    assert said == 1 and p.stderr.startswith("error: no vehicle heartbeat within 1.5 s"), (p.stdout, p.stderr)
    assert "status no_vehicle: nothing was flown" in p.stderr and "Traceback" not in p.stderr


def test_a_log_file_given_to_connect_is_refused_in_one_line(tmp_path):
    log = tmp_path / "flight.tlog"
    log.write_bytes(b"\xfe\x09\x00\x01\x01\x00" + bytes(12))      # any content: it is a file, not a link
    p = _run(["fly", "circle_wind", "--connect", str(log), "--log", str(tmp_path / "o")], 60)
    assert p.returncode == 2 and "Traceback" not in p.stderr, p.stderr
    assert p.stderr.startswith(f"error: --connect {log}: this is a telemetry log, not a link to a vehicle")
    assert "uavguide replay" in p.stderr and len(p.stderr.strip().splitlines()) == 1


def test_fly_json_prints_the_summary_alone_on_stdout(tmp_path):
    p = _run(["fly", "circle_wind", "--sitl-model", "reduced", "--speedup", "8", "--duration", "15", "--json",
              "--log", str(tmp_path / "o")], 120)
    assert p.returncode == 0, (p.stdout[-500:], p.stderr[-2000:])
    s = json.loads(p.stdout)                                       # nothing else on stdout
    assert s["status"] == "completed" and s == json.loads((tmp_path / "o" / "summary.json").read_text())
    assert "uavguide fly: in control" in p.stderr and "status completed" in p.stderr
    q = _run(["fly", "circle_wind", "--sitl-model", "reduced", "--speedup", "8", "--duration", "5", "-q",
              "--log", str(tmp_path / "q")], 120)
    assert q.returncode == 0, q.stdout
    assert q.stdout.strip().splitlines() == [f"status completed; wrote {tmp_path / 'q'}"], q.stdout


@pytest.mark.parametrize("exc, code", [
    (SimError("the JSBSim trim failed"), 1),                       # a failure while running
    (LinkError("the vehicle stopped answering"), 1),
    (MissionError("m.yaml", ["m.yaml: path.type: unknown path type 'spline'"]), 2),   # bad input
    (PathError("bad expression"), 2),
    (LogError("flight.mcap: not a uavguide log"), 2),
    (UavguideError("--baud must be a positive baud rate, got 0"), 2),
])
def test_an_error_a_command_raises_maps_to_its_exit_status(monkeypatch, capsys, exc, code):
    from uavguide.cli import campaign as cli_campaign
    from uavguide.cli import main as cli_main

    def command(args):
        raise exc

    monkeypatch.setattr(cli_main, "cmd_missions", command)
    assert cli_main.exit_code_for(exc) == code
    assert cli_main.main(["missions"]) == code
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "Traceback" not in err, err
    if isinstance(exc, MissionError):
        assert err.splitlines() == [f"error: {exc.problems[0]}", "nothing was flown."]
    # `uavguide campaign` on its own maps them the same way (one function: cli.main.run_cli)
    monkeypatch.setattr(cli_campaign, "cmd_campaign", command)
    assert cli_campaign.main(["c.yaml"]) == code
    assert capsys.readouterr().err == err

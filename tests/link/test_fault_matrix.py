"""Every fault of the SITL harness, flown end to end through ``fly()`` (the daemon against the
built-in SITL process on loopback): the daemon names the fault, sends no target on a state far
from the SITL's recorded truth, and ends with the status the fault deserves.

The flights are short (40 s of vehicle time on the reduced model at 8x, faults from 15 s);
``scripts/fault_matrix.py`` flies the same rows on JSBSim for the README and checks the
steady-error goal of the loss + latency row, which short reduced-model flights are too
noisy to judge (a 150 s pair gave 1.11 m clean against 1.90 m, a 300 s one 1.52 against 1.26).  ``fly()`` stops the
SITL process it starts, whatever happens.
"""

from __future__ import annotations

import pytest

from uavguide.flight import fly
from uavguide.sitl.fault_check import KEY, bad_commands, matrix_rows, named_reasons
from uavguide.log.mcap_log import read_flight_log
from uavguide.mission.loader import load_mission

pytestmark = pytest.mark.slow          # 19 SITL flights over MAVLink

SPEEDUP = 8.0
DURATION_S = 40.0
FAULT_AT_S = 15.0
ROWS = matrix_rows(FAULT_AT_S, SPEEDUP)


@pytest.fixture(scope="module")
def mission():
    return load_mission("seed000_sinusoid")


def _fly(mission, tmp_path, row, duration_s=DURATION_S):
    summary = fly(mission, log_dir=tmp_path, duration_s=duration_s, speedup=SPEEDUP, sitl_model="reduced",
                  signing_key=KEY if row.signed else None, sitl_faults=row.specs,
                  sitl_truth_path=tmp_path / "truth.npy", console=None, wall_timeout_s=60.0)
    assert summary is not None, "no guidance cycle ran"
    return summary


@pytest.mark.parametrize("row", ROWS, ids=[r.name for r in ROWS])
def test_each_fault_is_named_never_commanded_on_and_ends_honestly(mission, tmp_path, row):
    s = _fly(mission, tmp_path, row)
    reasons = named_reasons(s)
    assert s["status"] == row.expected_status, (s["status"], reasons, s["link"].get("degraded_reasons"))
    if row.expected_reason is not None:
        assert any(row.expected_reason in r for r in reasons), reasons
    bad = bad_commands(tmp_path / "flight.mcap", tmp_path / "truth.npy")
    assert bad == 0, f"{bad} targets sent on a state more than 10 m / 0.3 rad from the truth"
    # one target per 60 Hz cycle at most; at least 40 % of the cycles it should command: all but
    # the longest fault window (10 s), or until 5 s before the fault for a flight the fault ends
    # (measured beside a full test run: 1782-2343 of 2400 cycles; 744 link dies, 660 reboot)
    ends = ("link_lost", "mode_changed", "vehicle_emergency")
    commanding_s = FAULT_AT_S - 5.0 if row.expected_status in ends else DURATION_S - 10.0
    assert 0.4 * 60.0 * commanding_s <= s["link"]["commands_sent"] <= 60.0 * DURATION_S + 1
    # mission time = vehicle time - t0, the vehicle time guidance began (later when the machine
    # is loaded: the SITL flies from its start, the daemon begins when it has connected)
    log = read_flight_log(tmp_path / "flight.mcap").runs[0].channels
    t0 = next(v - t for v, t in zip(log["link"]["vehicle_t_s"], log["link"]["t_s"]) if t > 0)
    if row.expected_status == "link_lost":
        # lost LINK_LOST_S (3 s) of vehicle time after the link went down, within a cycle or two
        assert s["link"]["link_lost_at_s"], s["link"]
        assert FAULT_AT_S + 2.9 < s["link"]["link_lost_at_s"][-1] + t0 < FAULT_AT_S + 3.5, t0
    if row.expected_status == "vehicle_emergency":
        # the flight ends at once: at the next HEARTBEAT (1 Hz vehicle time) and its cycle,
        # with the vehicle's own words in the log
        flown_s = s["runs"]["main"]["duration_s"]
        assert FAULT_AT_S - 0.1 < flown_s + t0 < FAULT_AT_S + 1.2, (flown_s, t0)   # measured 14.995
        ev = log["event"]
        texts = [d for k, d in zip(ev["kind"], ev["detail"]) if k == "vehicle_text"]
        assert texts and "EMERGENCY" in texts[0] and "aircraft lost (crash)" in texts[0], texts


def test_the_fly_command_exits_1_when_the_link_dies_and_2_on_a_bad_fault(tmp_path):
    import json
    import subprocess
    import sys

    base = [sys.executable, "-m", "uavguide.cli.main", "fly", "seed000_sinusoid", "--sitl-model", "reduced",
            "--speedup", "8", "--duration", "30", "--log", str(tmp_path / "out")]
    p = subprocess.run(base + ["--sitl-fault", "link_down@15"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 1, (p.stdout, p.stderr)
    assert "link lost at mission time" in p.stderr and "Traceback" not in p.stderr
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert s["status"] == "link_lost" and len(s["link"]["link_lost_at_s"]) == 1
    for extra, words in ((["--sitl-fault", "loss:120%"], "loss:120%"),
                         (["--sitl-fault", "loss:5", "--connect", "udpout:127.0.0.1:9"], "--sitl-fault"),
                         (["--target-system", "0"], "--target-system")):
        p = subprocess.run(base + extra, capture_output=True, text=True, timeout=60)
        assert p.returncode == 2 and words in p.stderr and len(p.stderr.strip().splitlines()) == 1, p.stderr

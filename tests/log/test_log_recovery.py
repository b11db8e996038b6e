"""Logs that survive: a log cut by kill -9 or a power loss is read up to its last complete
chunk, and says how much was recovered; the strict reader still refuses it."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from uavguide.errors import LogError
from uavguide.log.mcap_log import STATUS_LOG_CUT, McapFlightWriter, read_flight_log

META = {"mission": "cut", "law": "gvf", "model": "reduced", "steady_after_s": 0.0, "duration_s": 10.0,
        "seed": 0}
PATH = {"type": "line", "angle_deg": 0.0}


def write_rows(dest, n: int, flush_every: int | None = None, close: bool = True):
    w = McapFlightWriter(dest, chunk_size_bytes=4096)
    w.write_meta(META, PATH)
    sizes = []
    for k in range(n):
        w.write_row("main", "state", {"t_s": k / 60.0, "north_m": float(k), "east_m": -0.5 * k})
        if flush_every and (k + 1) % flush_every == 0:
            w.flush()
            sizes.append(((k + 1), os.path.getsize(dest)))
    if close:
        w.write_status("main", "completed", n / 60.0)
        w.close()
    return sizes


def test_a_cut_log_recovers_every_complete_chunk_exactly(tmp_path):
    f = tmp_path / "flight.mcap"
    sizes = write_rows(f, 3000, flush_every=500)
    data = f.read_bytes()
    # cut just after the 4th flush (2000 rows are on disk), and a bit into the next chunk
    rows_on_disk, size = sizes[3]
    for cut in (size, size + 37):
        g = tmp_path / f"cut{cut}.mcap"
        g.write_bytes(data[:cut])
        with pytest.raises(LogError, match="truncated"):
            read_flight_log(g)                                   # strict: refuses
        log = read_flight_log(g, recover=True)
        st = log.runs[0].channels["state"]
        assert len(st["t_s"]) == rows_on_disk                    # everything flushed, nothing more
        assert st["north_m"].tolist() == [float(k) for k in range(rows_on_disk)]   # exact values
        assert log.runs[0].status == STATUS_LOG_CUT              # never "completed"
        rec = log.meta["recovered"]
        assert rec["file_bytes"] == cut and 0 < rec["bytes_used"] <= cut
        assert rec["messages"] >= rows_on_disk
    # a complete log reads the same with or without recover, and says nothing was recovered
    full = read_flight_log(f, recover=True)
    assert "recovered" not in full.meta and full.runs[0].status == "completed"
    assert len(full.runs[0].channels["state"]["t_s"]) == 3000


def test_nothing_recoverable_is_a_clear_error(tmp_path):
    f = tmp_path / "flight.mcap"
    write_rows(f, 10)
    g = tmp_path / "head.mcap"
    g.write_bytes(f.read_bytes()[:20])                          # the header only
    with pytest.raises(LogError, match="head.mcap.*nothing recoverable"):
        read_flight_log(g, recover=True)
    h = tmp_path / "junk.mcap"
    h.write_bytes(b"not an mcap file at all")
    with pytest.raises(LogError, match="not an MCAP file"):
        read_flight_log(h, recover=True)


def test_a_writer_killed_with_sigkill_leaves_a_log_that_plot_recovers(tmp_path, capsys):
    """A process that logs at 60 Hz and flushes every second, killed with SIGKILL mid-flight:
    uavguide plot recovers what was flushed and says so."""
    f = tmp_path / "flight.mcap"
    script = textwrap.dedent(f"""
        import time
        from uavguide.log.mcap_log import McapFlightWriter
        from uavguide.log.record import BOOL_FIELDS, COMMAND_FIELDS, DIAGNOSTIC_FIELDS, STATE_FIELDS
        w = McapFlightWriter({str(f)!r})
        w.write_meta({META!r}, {PATH!r})
        k, last = 0, time.monotonic()

        def row(fields, t, **kw):
            r = {{n: (False if n in BOOL_FIELDS else 0.0) for n in fields}}
            r.update(t_s=t, **kw)
            return r

        while True:
            t = k / 60.0
            w.write_row("main", "state", row(STATE_FIELDS, t, north_m=float(k), airspeed_m_s=11.5))
            w.write_row("main", "command", row(COMMAND_FIELDS, t))
            w.write_row("main", "diagnostics", row(DIAGNOSTIC_FIELDS, t))
            k += 1
            if time.monotonic() - last >= 0.2:
                w.flush(); last = time.monotonic()
                print(k, flush=True)
            time.sleep(0.001)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    try:
        flushed = 0
        end = time.monotonic() + 20.0
        while flushed < 300 and time.monotonic() < end:
            line = proc.stdout.readline()
            if line:
                flushed = int(line)
        assert flushed >= 300, "the writer did not get going"
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        proc.stdout.close()
    log = read_flight_log(f, recover=True)
    n = len(log.runs[0].channels["state"]["t_s"])
    assert n >= flushed                                          # at least what was flushed
    assert log.runs[0].channels["state"]["north_m"].tolist() == [float(k) for k in range(n)]
    from uavguide.cli.main import main

    assert main(["plot", str(f), "--out", str(tmp_path / "plots")]) == 0
    out = capsys.readouterr()
    assert "recovered" in out.err and "messages" in out.err
    assert (tmp_path / "plots" / "track.png").stat().st_size > 10_000


class FullDisk:
    """A binary stream that takes ``room`` bytes, then fails as a full disk does."""

    name = "full-disk.mcap"

    def __init__(self, room: int):
        self.room, self.data = room, bytearray()

    def write(self, b) -> int:
        if len(self.data) + len(b) > self.room:
            raise OSError(28, "No space left on device")
        self.data += b
        return len(b)

    def flush(self) -> None:
        pass

    def tell(self) -> int:
        return len(self.data)


def test_guarded_writer_reports_a_full_disk_once_and_never_raises():
    from uavguide.log.mcap_log import GuardedWriter

    failures = []
    disk = FullDisk(20_000)
    w = GuardedWriter(McapFlightWriter(disk, chunk_size_bytes=4096), failures.append)
    w.write_meta(META, PATH)
    for k in range(20_000):                                      # far more than fits
        w.write_row("main", "state", {"t_s": k / 60.0, "north_m": float(k), "east_m": 0.0})
        if k % 60 == 0:
            w.flush()
    w.write_status("main", "completed", 1.0)
    w.close()                                                    # nothing raised
    assert len(failures) == 1 and "No space left on device" in failures[0]
    assert w.failed == failures[0]
    # what reached the disk before it filled is a recoverable log
    import io

    log = read_flight_log(io.BytesIO(bytes(disk.data)), recover=True)
    n = len(log.runs[0].channels["state"]["t_s"])
    assert n > 100 and log.runs[0].channels["state"]["north_m"].tolist() == [float(k) for k in range(n)]


def test_the_daemon_flies_on_when_its_log_disk_fills(tmp_path, monkeypatch, udp_port):
    """LOG_FAILED: the log's disk fills mid-flight; the daemon says so once, keeps sending
    targets, ends its flight normally and reports the failure."""
    import math
    import threading

    from uavguide.link import companion as D
    from uavguide.sitl.server import SitlVehicle
    from uavguide.log import mcap_log
    from uavguide.mission.loader import load_mission_text

    real = mcap_log.McapFlightWriter

    def small_disk(dest, **kw):                 # the daemon's log file on a 30 kB "disk"
        return real(FullDisk(30_000), chunk_size_bytes=4096)

    monkeypatch.setattr(mcap_log, "McapFlightWriter", small_disk)
    mission = load_mission_text(
        "name: lf\nmodel: reduced\ninitial_state: {north_m: -120, east_m: -50, altitude_m: 50, heading_deg: 90}\n"
        "path: {type: circle, radius_m: 80, altitude_m: 50}\nguidance: {k_n: 0.025, k_delta: 1.0}\n"
        "sim: {duration_s: 60, physics_rate_hz: 60}\n", "lf.yaml")
    port = udp_port
    veh = SitlVehicle(mission, listen=f"udpin:127.0.0.1:{port}", model="reduced", speedup=8.0)
    stop = threading.Event()
    th = threading.Thread(target=veh.run, args=(stop, 600.0), daemon=True)
    th.start()
    said = []
    try:
        comp = D.Companion(mission, connect=f"udpout:127.0.0.1:{port}", log_dir=tmp_path, console=said.append,
                           take_control=True)
        comp.run(duration_s=math.inf, wall_timeout_s=6.0)
    finally:
        stop.set()
        th.join(5.0)
        veh.close()
    failed = [line for line in said if "LOG_FAILED" in line]
    assert len(failed) == 1 and "No space left on device" in failed[0]
    assert comp.log_failure is not None and comp.stats()["log_failed"] == comp.log_failure
    assert comp.commands_sent > 200                              # guidance went on
    assert veh.stats()["targets_accepted"] > 200


def test_a_bad_log_path_is_a_clear_error_before_anything_flies(tmp_path, capsys):
    from uavguide.cli.main import main

    blocker = tmp_path / "a-file"
    blocker.write_text("")
    rc = main(["fly", "circle_wind", "--log", str(blocker / "sub"), "--speedup", "8", "--duration", "5"])
    err = capsys.readouterr().err
    assert rc == 2 and "cannot create the log folder" in err and "Traceback" not in err

"""Interoperability with a standard ground station: MAVProxy (from PyPI) against the SITL
vehicle, and the companion daemon flying through MAVProxy's forwarding; MAVProxy's ``wp`` and
``param`` commands against the SITL's mission and parameter protocols."""

import math
import re
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from linkkit import stop_process

from uavguide.link.companion import Companion
from uavguide.link.connection import free_udp_port, open_connection
from uavguide.link.mission_protocol import download_mission
from uavguide.sitl.server import SitlVehicle
from uavguide.mission.loader import load_mission

MAVPROXY = shutil.which("mavproxy.py", path=str(Path(sys.executable).parent)) or shutil.which("mavproxy.py")
pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(MAVPROXY is None, reason="MAVProxy is not installed (pip install '.[test]')")]


def _until(cond, timeout_s):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.05)
    return False


def test_mavproxy_sees_the_vehicle_changes_mode_and_forwards_for_the_daemon(tmp_path):
    mission = load_mission("circle_wind")
    vport, fport = free_udp_port(), free_udp_port()
    veh = SitlVehicle(mission, model="reduced", listen=f"udpin:127.0.0.1:{vport}", speedup=2.0,
                      initial_mode="LOITER")
    stop = threading.Event()
    th = threading.Thread(target=veh.run, args=(stop, 600.0), daemon=True)
    th.start()
    gcs = subprocess.Popen(
        [sys.executable, MAVPROXY, f"--master=udpout:127.0.0.1:{vport}", f"--out=udpout:127.0.0.1:{fport}",
         "--non-interactive", f"--state-basedir={tmp_path}", "--cmd=mode FBWA"],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, cwd=tmp_path)
    try:
        # the ground station changes the mode ...
        assert _until(lambda: veh.mode_name == "FBWA", 20.0), "MAVProxy did not change the mode"
        # ... and the daemon, connected to MAVProxy's output, takes control through it
        comp = Companion(mission, connect=f"udpin:127.0.0.1:{fport}", log_dir=tmp_path / "fly", console=None,
                         take_control=True)
        comp.run(duration_s=10.0, wall_timeout_s=25.0)
        s = comp.stats()
        assert veh.mode_name == "GUIDED"
        assert s["commands_sent"] > 200
        assert veh.stats().get("targets_accepted", 0) > 200
    finally:
        stop_process(gcs, 5)
        stop.set()
        th.join(5.0)
        veh.close()
    # the ground station saw attitude and position (its telemetry log)
    from pymavlink import mavutil

    tlog = mavutil.mavlink_connection(str(tmp_path / "mav.tlog"))
    seen = set()
    while (m := tlog.recv_match()) is not None:
        seen.add(m.get_type())
    assert {"HEARTBEAT", "ATTITUDE", "GLOBAL_POSITION_INT"} <= seen
    # ... and the daemon's targets it forwarded: replayed from MAVProxy's own tlog, the law gives
    # the commands the daemon sent (uavguide replay, open loop on the vehicle's clock)
    import numpy as np

    from uavguide.replay import read_flight
    from uavguide.replay.run import replay_open_loop

    flight = read_flight(tmp_path / "mav.tlog")
    assert flight.commands.source == "SET_ATTITUDE_TARGET.q" and len(flight.commands) > 200
    res, _ = replay_open_loop(flight, mission, pitch_offset_rad=math.radians(2.25))
    t_first = float(flight.commands.t_s[0])
    late = (res.t_s > t_first + 2.0) & np.isfinite(res.recorded_roll_rad)
    assert late.sum() > 200
    droll = (res.replayed_roll_rad - res.recorded_roll_rad)[late]
    assert np.sqrt(np.mean(droll ** 2)) < math.radians(0.5), np.degrees(np.abs(droll)).max()


class MavproxyConsole:
    """MAVProxy driven through its console: commands on stdin, its stdout read by a thread."""

    def __init__(self, master: str, cwd: Path):
        # no MAVFTP on the SITL: fetch the parameters with PARAM_REQUEST_LIST at once (MAVProxy
        # would fall back to it after its FTP request timed out)
        self.proc = subprocess.Popen(
            [sys.executable, MAVPROXY, f"--master={master}", f"--state-basedir={cwd}", "--cmd=set param_ftp 0"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, cwd=cwd, text=True)
        self.lines: list[str] = []
        self._lock = threading.Lock()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        for line in self.proc.stdout:
            with self._lock:
                self.lines.append(line.rstrip("\n"))

    def send(self, command: str) -> int:
        """Type ``command``; returns the number of lines seen so far (for :meth:`wait_for`)."""
        with self._lock:
            n = len(self.lines)
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()
        return n

    def wait_for(self, pattern: str, timeout_s: float, since: int = 0):
        """The first match of ``pattern`` in a line after line ``since``, waiting at most ``timeout_s``."""
        rx = re.compile(pattern)
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            with self._lock:
                lines = self.lines[since:]
            for line in lines:
                m = rx.search(line)
                if m:
                    return m
            time.sleep(0.05)
        raise AssertionError(f"MAVProxy never printed {pattern!r}; its last lines: {self.lines[-15:]}")

    def stop(self):
        try:
            self.proc.stdin.close()
        except OSError:
            pass
        stop_process(self.proc, 5)
        self._reader.join(5)


WPL = """QGC WPL 110
0\t1\t0\t16\t0\t0\t0\t0\t53.2194000\t6.5665000\t10.000000\t1
1\t0\t3\t16\t0\t5\t0\t0\t53.2201000\t6.5672000\t100.000000\t1
2\t0\t3\t18\t2\t0\t-80\t1\t53.2212000\t6.5683000\t110.000000\t1
3\t0\t3\t178\t0\t14\t-1\t0\t0.0000000\t0.0000000\t0.000000\t1
4\t0\t3\t16\t0\t0\t0\t0\t53.2226000\t6.5694000\t120.500000\t1
"""


def _wpl_rows(text: str) -> list[list[float]]:
    rows = [line.split("\t") for line in text.strip().splitlines()[1:]]
    return [[float(v) for v in row] for row in rows]


def test_mavproxy_wp_load_and_list_and_param_show_and_set(tmp_path):
    mission = load_mission("circle_wind")
    port = free_udp_port()
    veh = SitlVehicle(mission, model="reduced", listen=f"udpin:127.0.0.1:{port}", speedup=2.0, initial_mode="LOITER")
    stop = threading.Event()
    th = threading.Thread(target=veh.run, args=(stop, 3600.0), daemon=True)
    th.start()
    (tmp_path / "mission.txt").write_text(WPL, encoding="ascii")
    gcs = MavproxyConsole(f"udpout:127.0.0.1:{port}", tmp_path)
    ours = None
    try:
        gcs.wait_for(r"Detected vehicle 1:1", 20.0)
        gcs.wait_for(r"Received (\d+) parameters", 20.0)
        # ---- wp load: MAVProxy uploads the file to the SITL
        n = gcs.send("wp load mission.txt")
        gcs.wait_for(r"MISSION_ACK.*ACCEPTED", 20.0, since=n)
        rows = _wpl_rows(WPL)
        items = veh.missions.items()
        assert len(items) == len(rows) == 5
        assert items[0].x == round(mission.home.lat_deg * 1e7)          # item 0 is the vehicle's home
        for it, row in zip(items[1:], rows[1:]):
            seq, _, frame, command, p1, p2, p3, p4, lat, lon, alt, auto = row
            assert (it.seq, it.frame, it.command, it.autocontinue) == (seq, frame, command, auto)
            assert (it.param1, it.param2, it.param3, it.param4, it.z) == (p1, p2, p3, p4, alt)
            assert abs(it.x - lat * 1e7) <= 1 and abs(it.y - lon * 1e7) <= 1   # MAVProxy truncates to degE7
        # ---- our client downloads the same mission (another ground station on the same vehicle)
        ours = open_connection(f"udpout:127.0.0.1:{port}", source_system=250, source_component=190)
        ours.mav.heartbeat_send(6, 8, 0, 0, 0)
        assert [it._replace(current=0) for it in download_mission(ours, 1, 1)] == \
            [it._replace(current=0) for it in items]
        # ---- wp list: MAVProxy downloads it back (and saves it as way.txt)
        n = gcs.send("wp list")
        gcs.wait_for(r"Saved 5 waypoints to", 20.0, since=n)
        back = _wpl_rows((tmp_path / "way.txt").read_text())
        for got, row in zip(back[1:], rows[1:]):
            assert got[2:8] == row[2:8] and got[10] == row[10]
            assert abs(got[8] - row[8]) < 2e-7 and abs(got[9] - row[9]) < 2e-7
        # ---- param show / param set
        n = gcs.send("param show ROLL_LIMIT_DEG")
        m = gcs.wait_for(r"ROLL_LIMIT_DEG\s+([-\d.]+)", 10.0, since=n)
        assert float(m.group(1)) == 45.0
        n = gcs.send("param set ROLL_LIMIT_DEG 30")
        end = time.monotonic() + 10.0
        while veh.params.table.get("ROLL_LIMIT_DEG") != 30.0 and time.monotonic() < end:
            time.sleep(0.05)
        assert veh.params.table.get("ROLL_LIMIT_DEG") == 30.0
        assert veh.vehicle.roll_limit_rad == math.radians(30.0)           # the limit the SITL flies
        n = gcs.send("param show ROLL_LIMIT_DEG")
        m = gcs.wait_for(r"ROLL_LIMIT_DEG\s+([-\d.]+)", 10.0, since=n)
        assert float(m.group(1)) == 30.0
        s = veh.stats()
        assert s["mission_uploads"] == 1 and s["mission_downloads"] >= 2 and s["params_set"] >= 1
        assert s["handler_errors"] == 0
    finally:
        gcs.stop()
        if ours is not None:
            ours.close()
        stop.set()
        th.join(5.0)
        veh.close()
    assert not th.is_alive()


def test_a_mission_uploaded_with_mavproxy_is_flown_with_vehicle_mission(tmp_path):
    """The pilot's way: plan, `wp load` in MAVProxy, then `uavguide fly --vehicle-mission`; judged
    on the SITL's true track against the waypoints placed with pymap3d."""
    import numpy as np
    import pymap3d

    mission = load_mission("circle_wind")
    h = mission.home
    box = [(250.0, 0.0), (250.0, 400.0), (-50.0, 400.0)]                 # north, east m about home
    rows = [f"0\t1\t0\t16\t0\t0\t0\t0\t{h.lat_deg:.7f}\t{h.lon_deg:.7f}\t{h.alt_msl_m:.6f}\t1"]
    for k, (n, e) in enumerate(box, 1):
        lat, lon, _ = pymap3d.ned2geodetic(n, e, -60.0, h.lat_deg, h.lon_deg, h.alt_msl_m)
        rows.append(f"{k}\t0\t3\t16\t0\t0\t0\t0\t{lat:.7f}\t{lon:.7f}\t60.000000\t1")
    (tmp_path / "box.txt").write_text("QGC WPL 110\n" + "\n".join(rows) + "\n", encoding="ascii")
    port = free_udp_port()
    veh = SitlVehicle(mission, model="reduced", listen=f"udpin:127.0.0.1:{port}", speedup=4.0, initial_mode="FBWA")
    veh.truth = []
    stop = threading.Event()
    th = threading.Thread(target=veh.run, args=(stop, 3600.0), daemon=True)
    th.start()
    gcs = MavproxyConsole(f"udpout:127.0.0.1:{port}", tmp_path)
    try:
        gcs.wait_for(r"Detected vehicle 1:1", 20.0)
        n = gcs.send("wp load box.txt")
        gcs.wait_for(r"MISSION_ACK.*ACCEPTED", 20.0, since=n)
        assert len(veh.missions.items()) == 4
        p = subprocess.run([sys.executable, "-m", "uavguide.cli.main", "fly", "--vehicle-mission", "--connect",
                            f"udpout:127.0.0.1:{port}", "--take-control", "--duration", "150",
                            "--log", str(tmp_path / "fly")], capture_output=True, text=True, timeout=240)
        assert p.returncode == 0, (p.stdout[-2000:], p.stderr[-2000:])
        assert "downloaded 4 mission items from vehicle system 1" in p.stdout
    finally:
        gcs.stop()
        stop.set()
        th.join(5.0)
        veh.close()
    truth = np.asarray(veh.truth, float).reshape(-1, 8)
    passes = []
    for n, e in box:
        d = np.hypot(truth[:, 2] - n, truth[:, 3] - e)
        assert d.min() < 15.0, (n, e, float(d.min()))
        passes.append(int(np.argmin(d)))
    assert passes == sorted(passes)

"""Interoperability with a standard ground station: MAVProxy (from PyPI) against the SITL
vehicle, and the companion daemon flying through MAVProxy's forwarding."""

import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from linkkit import stop_process

from uavguide.link.companion import Companion
from uavguide.link.connection import free_udp_port
from uavguide.link.sitl import SitlVehicle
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

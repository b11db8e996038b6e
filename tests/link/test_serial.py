"""``uavguide fly --connect /dev/tty... --baud N`` over a real serial device path.

Two pseudo-terminals joined back to back by a small byte pump stand in for the UART between a
companion computer and the autopilot: the SITL opens one end, the daemon the other, both
through pyserial as they would a /dev/ttyAMA0.  Bounded in time; the pump and the SITL are
stopped by the test."""

from __future__ import annotations

import os
import select
import subprocess
import sys
import threading
import tty

import pytest

from uavguide.flight import fly
from uavguide.mission.loader import load_mission
from uavguide.sitl.server import SitlVehicle

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(not hasattr(os, "openpty"), reason="needs pseudo-terminals (POSIX)")]


class NullModem:
    """Two ptys whose master sides are pumped into each other: a serial cable."""

    def __init__(self):
        self.a_master, a_slave = os.openpty()
        self.b_master, b_slave = os.openpty()
        for fd in (a_slave, b_slave):
            tty.setraw(fd)
        self.a_path, self.b_path = os.ttyname(a_slave), os.ttyname(b_slave)
        self._slaves = (a_slave, b_slave)
        self.bytes = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._pump, daemon=True)
        self._thread.start()

    def _pump(self):
        peer = {self.a_master: self.b_master, self.b_master: self.a_master}
        while not self._stop.is_set():
            ready, _, _ = select.select(list(peer), [], [], 0.05)
            for fd in ready:
                try:
                    data = os.read(fd, 65536)
                    os.write(peer[fd], data)
                    self.bytes += len(data)
                except OSError:        # the other side closed: nothing to carry
                    pass

    def close(self):
        self._stop.set()
        self._thread.join(2.0)
        for fd in (self.a_master, self.b_master, *self._slaves):
            try:
                os.close(fd)
            except OSError:
                pass


def test_fly_over_a_serial_device_at_a_set_baud_rate(tmp_path):
    mission = load_mission("circle_wind")
    cable = NullModem()
    veh = SitlVehicle(mission, model="reduced", listen=cable.b_path, speedup=2.0, initial_mode="FBWA")
    stop = threading.Event()
    th = threading.Thread(target=veh.run, args=(stop, 600.0), daemon=True)
    th.start()
    try:
        summary = fly(mission, connect=cable.a_path, baud=115200, take_control=True, log_dir=tmp_path,
                      duration_s=20.0, console=None, wall_timeout_s=60.0)
    finally:
        stop.set()
        th.join(5.0)
        veh.close()
        cable.close()
    assert summary["status"] == "completed", summary.get("link", {}).get("degraded_reasons")
    link = summary["link"]
    assert link["commands_sent"] > 0.8 * 60 * 20 * 0.9
    assert veh.stats().get("targets_accepted", 0) >= 0.9 * link["commands_sent"]
    assert cable.bytes > 100_000                                          # it all went through the cable
    assert summary["steady_cross_track_rms_m"] is not None


def test_a_serial_device_that_is_not_there_is_one_line(tmp_path):
    p = subprocess.run([sys.executable, "-m", "uavguide.cli.main", "fly", "circle_wind", "--connect",
                        str(tmp_path / "ttyNOPE0"), "--baud", "921600", "--log", str(tmp_path / "out")],
                       capture_output=True, text=True, timeout=60)
    errors = [ln for ln in p.stderr.splitlines() if ln.startswith("error:")]
    assert p.returncode != 0 and len(errors) == 1 and "ttyNOPE0" in errors[0], p.stderr
    assert "Traceback" not in p.stderr

"""Shared helpers for the daemon tests (not a test module): decoded MAVLink messages as if
received from a given source, a bounded wait, and the daemon run in a thread.

On the tests' path through ``[tool.pytest.ini_options] pythonpath``.
"""

from __future__ import annotations

import contextlib
import math
import os
import subprocess
import threading
import time
from types import SimpleNamespace

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import ardupilotmega as mav2  # noqa: E402

from uavguide.link import protocol as P  # noqa: E402
from uavguide.link.connection import open_connection  # noqa: E402

_ENC = mav2.MAVLink(None, srcSystem=1, srcComponent=1)


def received(name, *args, sysid=1, comp=1):
    """A pymavlink message object as if received from (sysid, comp)."""
    m = getattr(_ENC, name.lower() + "_encode")(*args)
    m._header = SimpleNamespace(srcSystem=sysid, srcComponent=comp)
    return m


def until(cond, timeout_s) -> bool:
    """Poll ``cond`` every 10 ms for at most ``timeout_s``; whether it came true."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.01)
    return False


class DaemonRunner:
    """A :class:`uavguide.link.companion.Companion` run in a thread; :meth:`join` stops it (unless
    ``stop=False``: then it runs out its duration) and re-raises nothing but asserts it ended cleanly."""

    def __init__(self, comp, duration_s=math.inf, wall_timeout_s=20.0):
        self.comp, self.stop, self.error = comp, threading.Event(), None
        self.thread = threading.Thread(target=self._run, args=(duration_s, wall_timeout_s), daemon=True)
        self.thread.start()

    def _run(self, d, w):
        try:
            self.comp.run(self.stop, duration_s=d, wall_timeout_s=w)
        except BaseException as exc:  # reported by join()
            self.error = exc

    def join(self, stop=True):
        if stop:
            self.stop.set()
        self.thread.join(25.0)
        assert not self.thread.is_alive()
        assert self.error is None, self.error


def stop_process(proc: subprocess.Popen, timeout_s: float) -> None:
    """Terminate a process a test started; kill it if it does not end within ``timeout_s``."""
    proc.terminate()
    try:
        proc.wait(timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(timeout_s)


#: a calm reduced-order circle mission for the SITL tests
CALM = ("name: calm\nmodel: reduced\n"
        "initial_state: {north_m: 0, east_m: 0, altitude_m: 50, heading_deg: 90}\n"
        "wind: {north_m_s: 0, east_m_s: 0}\n"
        "path: {type: circle, radius_m: 80, altitude_m: 50}\n"
        "guidance: {k_n: 0.025, k_delta: 1.0, rate_hz: 60}\n"
        "sim: {duration_s: 60, physics_rate_hz: 60}\n")
MASK_ATT_ONLY = P.MASK_IGNORE_RATES | P.MASK_IGNORE_THROTTLE     # q only, TECS keeps throttle


class Client:
    """A GCS/companion-like pymavlink client (udpout to the vehicle)."""

    def __init__(self, port: int, key: bytes | None = None, sysid: int = 255, compid: int = 190):
        self.conn = open_connection(f"udpout:127.0.0.1:{port}", source_system=sysid, source_component=compid,
                                    signing_key=key)
        self.mav = self.conn.mav

    def close(self):
        self.conn.close()

    def hello(self, timeout_s: float = 5.0):
        """Introduce ourselves (udpin answers only peers it has heard) and wait for a HEARTBEAT."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            self.mav.heartbeat_send(P.MAV_TYPE_GCS, P.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            hb = self.conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.2)
            if hb is not None:
                return hb
        raise AssertionError("no HEARTBEAT from the vehicle")

    def heartbeat(self, timeout_s: float = 3.0, condition=None):
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            hb = self.conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.1)
            if hb is not None and (condition is None or condition(hb)):
                return hb
        return None

    def command(self, cmd: int, *params, timeout_s: float = 2.0, target=1):
        p = (list(params) + [0.0] * 7)[:7]
        self.mav.command_long_send(target, 1, cmd, 0, *p)
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            ack = self.conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.1)
            if ack is not None and ack.command == cmd:
                return ack.result
        return None

    def collect(self, wall_s: float, types=("ATTITUDE",)) -> list:
        out = []
        end = time.monotonic() + wall_s
        while time.monotonic() < end:
            m = self.conn.recv_match(type=list(types), blocking=True, timeout=0.05)
            if m is not None:
                out.append(m)
        return out

    def drain(self):
        while self.conn.recv_match(blocking=False) is not None:
            pass

    def target(self, roll_deg: float, pitch_deg: float = 0.0, yaw_deg: float = 0.0, mask: int = MASK_ATT_ONLY,
               thrust: float = 0.0, target_system: int = 1):
        q = P.euler_to_quaternion(math.radians(roll_deg), math.radians(pitch_deg), math.radians(yaw_deg))
        self.mav.set_attitude_target_send(0, target_system, 1, mask, q, 0.0, 0.0, 0.0, thrust)

    def stream_targets(self, wall_s: float, hz: float = 50.0, **kw) -> list:
        """Send targets at ``hz`` (wall) for ``wall_s``; returns the ATTITUDE messages seen meanwhile."""
        seen = []
        end = time.monotonic() + wall_s
        while time.monotonic() < end:
            self.target(**kw)
            t_next = time.monotonic() + 1.0 / hz
            while True:
                left = t_next - time.monotonic()
                if left <= 0:
                    break
                m = self.conn.recv_match(type="ATTITUDE", blocking=True, timeout=left)
                if m is not None:
                    seen.append(m)
        return seen

    def wait(self, kind, timeout_s: float = 2.0, cond=None):
        """The first ``kind`` message (meeting ``cond``) within ``timeout_s``, or None."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            m = self.conn.recv_match(type=kind, blocking=True, timeout=0.05)
            if m is not None and (cond is None or cond(m)):
                return m
        return None

    def param(self, name: str, timeout_s: float = 2.0):
        """PARAM_REQUEST_READ by name; the PARAM_VALUE or None."""
        self.mav.param_request_read_send(1, 1, name.encode(), -1)
        return self.wait("PARAM_VALUE", timeout_s, lambda m: m.param_id == name)

    def set_param(self, name: str, value: float, param_type: int = P.MAV_PARAM_TYPE_REAL32, timeout_s: float = 2.0):
        self.drain()
        self.mav.param_set_send(1, 1, name.encode(), value, param_type)
        return self.wait("PARAM_VALUE", timeout_s, lambda m: m.param_id == name)


@contextlib.contextmanager
def vehicle_running(vehicle, duration_s: float, name: str = "sitl"):
    """Run a SitlVehicle's loop in a daemon thread for the ``with`` block; then stop it, close
    the vehicle and check that the thread ended (every thread a test starts, it stops)."""
    stop = threading.Event()
    thread = threading.Thread(target=vehicle.run, kwargs={"stop_event": stop, "duration_s": duration_s},
                              name=name, daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join(timeout=5.0)
        vehicle.close()
        assert not thread.is_alive(), "the vehicle thread did not stop"

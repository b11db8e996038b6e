"""Shared helpers for the daemon tests (not a test module): decoded MAVLink messages as if
received from a given source, a bounded wait, and the daemon run in a thread.

On the tests' path through ``[tool.pytest.ini_options] pythonpath``.
"""

from __future__ import annotations

import math
import os
import subprocess
import threading
import time
from types import SimpleNamespace

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import ardupilotmega as mav2  # noqa: E402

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

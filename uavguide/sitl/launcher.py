"""Start and stop the built-in SITL vehicle in its own process.

The vehicle runs in a child process (``python -c ...child_main``) so that its physics never
share the companion's interpreter (and GIL): the companion sees it only over loopback UDP, as
it would see a real flight controller.  Arguments, the signing key among them, go through the
child's stdin as one JSON line, never the command line.  :func:`stop_sitl` ends it with SIGTERM
(then SIGKILL) and reaps it.
"""

from __future__ import annotations

import json
import signal
import sys
import threading
from typing import Any


def child_main() -> None:
    """Entry point of the SITL process: reads its arguments as JSON from stdin."""
    args = json.loads(sys.stdin.readline())
    stop = threading.Event()
    signal.signal(signal.SIGINT, signal.SIG_IGN)     # the parent stops us with SIGTERM
    signal.signal(signal.SIGTERM, lambda signum, frame: stop.set())
    from uavguide.mission.loader import mission_from_data
    from uavguide.sitl.server import SitlVehicle

    mission = mission_from_data(args["mission"], "<fly>")
    key = bytes.fromhex(args["signing_key"]) if args["signing_key"] else None
    initial_mode = "FBWA" if args["profile"] == "ardupilot" else "AUTO.LOITER"
    extra: dict[str, Any] = {"faults": tuple(args["faults"])} if args.get("faults") else {}
    vehicle = SitlVehicle(mission, model=args["model"], listen=args["listen"], speedup=args["speedup"],
                          autopilot=args["profile"], initial_mode=initial_mode, armed=True, signing_key=key,
                          home=tuple(args["home"]) if args.get("home") else None, **extra)
    if args.get("truth_path"):
        vehicle.truth = []
    try:
        vehicle.run(stop, args["duration_s"])
    finally:
        vehicle.close()
        if vehicle.truth is not None:      # the true state, for checks against what the daemon believed
            import numpy as _np

            _np.save(args["truth_path"], _np.asarray(vehicle.truth, dtype=float).reshape(-1, 8))


def start_sitl(mission, *, port: int, profile: str, speedup: float, model: str,
               signing_key: bytes | None, duration_s: float, faults=(), truth_path=None, home=None):
    """Start the built-in SITL vehicle (``uavguide.sitl.server.SitlVehicle``) in its own process,
    listening on udpin:127.0.0.1:``port``, armed, in FBWA (PX4: AUTO.LOITER), with the fault
    specs ``faults`` (:mod:`uavguide.sitl.faults`).  Arguments (the key too) go through stdin,
    not the command line.  ``truth_path``: the vehicle saves its true state there (``.npy``, one
    row per navigation tick: boot-clock s, physics s, N, E, D m, roll, pitch, yaw rad) when it
    stops.  Returns the ``subprocess.Popen``."""
    import subprocess

    proc = subprocess.Popen([sys.executable, "-c", "from uavguide.sitl.launcher import child_main as m; m()"],
                            stdin=subprocess.PIPE, text=True)
    args = {"mission": mission.to_dict(), "listen": f"udpin:127.0.0.1:{port}", "profile": profile,
            "speedup": float(speedup), "model": model, "duration_s": float(duration_s),
            "signing_key": signing_key.hex() if signing_key else None, "faults": [str(f) for f in faults],
            "truth_path": str(truth_path) if truth_path else None,
            "home": list(home) if home is not None else None}
    stdin = proc.stdin
    assert stdin is not None                     # (stdin=PIPE)
    stdin.write(json.dumps(args) + "\n")
    stdin.close()
    return proc


def stop_sitl(proc, timeout_s: float = 5.0) -> None:
    """Stop a process from :func:`start_sitl` (SIGTERM, then SIGKILL) and reap it."""
    import subprocess

    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(2.0)

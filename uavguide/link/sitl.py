"""A simulated vehicle that speaks MAVLink like ArduPlane (or PX4), for testing companions.

:class:`SitlVehicle` wraps one of uavguide's aircraft models (JSBSim, default, or the
reduced-order model) with its inner-loop autopilot, and answers on a pymavlink
connection (``udpin:127.0.0.1:14550`` by default) the way a fixed-wing flight
controller does, so a companion computer cannot tell the difference.  Written from the
MAVLink message/command definitions and the documented ArduPlane/PX4 behaviour in
``docs/REFERENCE.md`` section 6 (no autopilot code).

Time.  The vehicle has its own clock: physics advances in exact steps at the model rate
(``mission.model_steps_per_guidance(model) * guidance.rate_hz``: 120 Hz JSBSim, 60 Hz
reduced by default) and the vehicle's navigation (commands, stream scheduling, mode
logic) runs once per guidance step (60 Hz).  ``speedup`` N makes vehicle time run N
times faster than the wall clock; a CPU that cannot keep up just runs as fast as it can.
Every ``time_boot_ms`` is vehicle time since start, and every timeout (the 3 s GUIDED
attitude timeout, PX4's 1 s OFFBOARD loss) is in vehicle time: a companion pacing itself
by the wall clock must stream ``speedup`` times faster to look the same.

Identity.  HEARTBEAT at 1 Hz (vehicle time) from (system_id, component 1):
MAV_TYPE_FIXED_WING, MAV_AUTOPILOT_ARDUPILOTMEGA (PX4: MAV_AUTOPILOT_PX4), base_mode =
CUSTOM_MODE_ENABLED (| SAFETY_ARMED when armed), custom_mode = the mode number (PX4:
main << 16 | sub << 24), system_status ACTIVE when armed, STANDBY when disarmed
(EMERGENCY once the simulated aircraft has crashed: its physics then freeze).

Streams.  Nothing but HEARTBEAT is sent until asked (ArduPlane streams per SRx_*
parameters; this vehicle's SRx are all 0).  Streamable: SYS_STATUS (1), ATTITUDE (30),
LOCAL_POSITION_NED (32), GLOBAL_POSITION_INT (33), NAV_CONTROLLER_OUTPUT (62),
VFR_HUD (74), WIND (168: direction the wind comes FROM, deg), HOME_POSITION (242).
Asked with MAV_CMD_SET_MESSAGE_INTERVAL (param1 id, param2 us; -1 stops, 0 = the default
rate of :data:`DEFAULT_INTERVAL_S`), MAV_CMD_REQUEST_MESSAGE (also AUTOPILOT_VERSION),
or the legacy REQUEST_DATA_STREAM grouped like ArduPilot's SRx: POSITION ->
GLOBAL_POSITION_INT + LOCAL_POSITION_NED, EXTRA1 -> ATTITUDE, EXTRA2 -> VFR_HUD,
EXTRA3 -> WIND + SYS_STATUS, EXTENDED_STATUS -> SYS_STATUS + NAV_CONTROLLER_OUTPUT,
ALL -> all of these.  Rates are capped at the 60 Hz navigation tick.

Modes.  GUIDED (ArduPlane 15) / OFFBOARD (PX4) fly attitude targets.  The modes a pilot
flies with the sticks (ArduPlane MANUAL, STABILIZE, TRAINING, ACRO, FBWA, FBWB, CRUISE;
PX4 MANUAL, ALTCTL, POSCTL, ACRO, STABILIZED: :data:`PILOT_MODES`) fly as a pilot with
centred sticks would: wings level, holding the altitude where the mode was entered and the
airspeed (so the aircraft a companion takes over is in trimmed straight flight, whenever it
connects).  Every other mode loiters by itself: a 60 m clockwise circle (uavguide's GVF
circle law + the model's autopilot, airspeed held by the energy controller) around the
position and altitude where the mode was entered (RTL: centred on home, at the entry
altitude); GUIDED too, when its targets time out.  Disarmed, the
vehicle keeps flying (it is in the air) and only reports disarmed.

Attitude targets (SET_ATTITUDE_TARGET, 82), ArduPlane semantics: accepted only in
GUIDED and when addressed to us (target_system ours or 0), else silently dropped.  With
attitude not ignored (type_mask bit 128 clear) roll, pitch and yaw come from q; with it
ignored, each clear rate-ignore bit selects that axis from q (rates are never flown as
rates).  Roll is limited to the airframe roll limit, pitch to +-25 deg; thrust becomes
the throttle when bit 64 is clear, else the energy controller holds the airspeed.  The
yaw angle acts as a raw rudder command (ArduPlane's trap): JSBSim adds yaw / pi (clipped
to [-1, 1]) to its rudder trim; the reduced model has no rudder and ignores it.  Each
axis times out 3 s after its last target and falls back to the loiter; when roll times
out the loiter is re-centred on the current position (the mode stays GUIDED).

PX4 profile: targets (q + thrust) fly in OFFBOARD.  Switching to OFFBOARD is DENIED unless
a valid setpoint (thrust not ignored) arrived in the last 0.5 s; attitude targets
without thrust do not keep OFFBOARD alive; 1 s without one, the vehicle switches to
AUTO.LOITER and loiters around its current position.

TIMESYNC: a request (tc1 = 0) is answered with the vehicle clock in ns as tc1 and the
request's ts1 echoed, as ArduPilot and PX4 do, so a companion can measure the round trip.

Robustness: garbage, truncated frames, bad signatures and unknown messages are counted
and skipped (pymavlink robust parsing); with a signing key, unsigned messages are
refused, and a signature is verified before its timestamp may move the stream's
(:class:`uavguide.link.connection.SignatureCheck`).  Over UDP (udpin) the vehicle answers every peer it has heard from.

Faults (``faults=``, the CLI's ``--fault SPEC``; the language is in
:mod:`uavguide.link.faults`): on a schedule in vehicle time, the link loses, delays,
duplicates or reorders datagrams, goes down, or carries nothing but HEARTBEAT (those are
applied by :class:`uavguide.link.faults.FaultShim` between the vehicle and its
connection); the vehicle's own messages get a GPS glitch or drift (positions only), a
frozen ATTITUDE, wrong time_boot_ms stamps; it forges heartbeats (from another component,
or from another address), sends a signing-timestamp poisoning frame, or reboots (the boot
clock restarts while the physics go on: ``time_boot_ms`` counts from the reboot, so it is
no longer the vehicle time ``t_s``).  ``stats()["faults"]`` counts what each fault did.
"""

from __future__ import annotations

import math
import random
import select
import socket
import signal
import sys
import threading
import time
from collections import deque

from uavguide.commands import altitude_loop, attitude_command
from uavguide.errors import UavguideError
from uavguide.guidance.gvf import GvfGains, GvfLaw
from uavguide.link import protocol as P
from uavguide.link.connection import load_signing_key, open_connection
from uavguide.link.faults import FaultShim, FaultSpecError, parse_faults
from uavguide.paths.spec import path_from_spec
from uavguide.laws import outer_loop_config
from uavguide.sim.build import build_model
from uavguide.types import AttitudeCommand, VehicleState

# ---- message ids the vehicle sends or handles --------------------------------------------
MSG_HEARTBEAT = 0
MSG_SYS_STATUS = 1
MSG_SYSTEM_TIME = 2
MSG_SET_MODE = 11
MSG_ATTITUDE = 30
MSG_LOCAL_POSITION_NED = 32
MSG_GLOBAL_POSITION_INT = 33
MSG_NAV_CONTROLLER_OUTPUT = 62
MSG_REQUEST_DATA_STREAM = 66
MSG_VFR_HUD = 74
MSG_AUTOPILOT_VERSION = 148
MSG_WIND = 168
MSG_HOME_POSITION = 242
MSG_GPS_GLOBAL_ORIGIN = 49

MAV_CMD_GET_MESSAGE_INTERVAL = 510
MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES = 520
MAV_STATE_EMERGENCY = 6
MAV_SEVERITY_EMERGENCY = 0
#: messages carrying time_boot_ms (what a bad_clock fault shifts)
TIMED_MESSAGES = (30, 32, 33)
SIGN_POISON_TIMESTAMP = (1 << 48) - 1

# legacy data streams (MAV_DATA_STREAM) -> messages, grouped like ArduPilot's SRx_* parameters
STREAM_ALL, STREAM_EXTENDED_STATUS, STREAM_POSITION = 0, 2, 6
STREAM_EXTRA1, STREAM_EXTRA2, STREAM_EXTRA3 = 10, 11, 12
STREAMABLE = (MSG_SYS_STATUS, MSG_SYSTEM_TIME, MSG_ATTITUDE, MSG_LOCAL_POSITION_NED, MSG_GLOBAL_POSITION_INT,
              MSG_NAV_CONTROLLER_OUTPUT, MSG_VFR_HUD, MSG_WIND, MSG_HOME_POSITION)
DATA_STREAMS = {
    STREAM_ALL: STREAMABLE,
    STREAM_EXTENDED_STATUS: (MSG_SYS_STATUS, MSG_NAV_CONTROLLER_OUTPUT),
    STREAM_POSITION: (MSG_GLOBAL_POSITION_INT, MSG_LOCAL_POSITION_NED),
    STREAM_EXTRA1: (MSG_ATTITUDE,),
    STREAM_EXTRA2: (MSG_VFR_HUD,),
    STREAM_EXTRA3: (MSG_WIND, MSG_SYS_STATUS),
}
#: interval (vehicle s) used for SET_MESSAGE_INTERVAL with interval 0 ("default rate")
DEFAULT_INTERVAL_S = {
    MSG_HEARTBEAT: 1.0, MSG_SYS_STATUS: 1.0, MSG_SYSTEM_TIME: 1.0, MSG_ATTITUDE: 0.1, MSG_LOCAL_POSITION_NED: 0.2,
    MSG_GLOBAL_POSITION_INT: 0.2, MSG_NAV_CONTROLLER_OUTPUT: 0.5, MSG_VFR_HUD: 0.25, MSG_WIND: 0.5,
    MSG_HOME_POSITION: 1.0,
}
REQUESTABLE = (MSG_HEARTBEAT,) + STREAMABLE + (MSG_AUTOPILOT_VERSION, MSG_GPS_GLOBAL_ORIGIN)

LOITER_RADIUS_M = 60.0
#: modes flown by the pilot's sticks (held centred: wings level, altitude and airspeed held)
PILOT_MODES = {"ardupilot": frozenset(P.ARDUPLANE_MODES[m] for m in
                                      ("MANUAL", "STABILIZE", "TRAINING", "ACRO", "FBWA", "FBWB", "CRUISE")),
               "px4": frozenset(P.px4_custom_mode(m) for m in ("MANUAL", "ALTCTL", "POSCTL", "ACRO", "STABILIZED"))}
LOITER_DIRECTION = -1                      # clockwise seen from above, like ArduPlane's default
LOITER_GAINS = GvfGains(0.025, 1.0)
PITCH_LIMIT_RAD = math.radians(25.0)
PX4_OFFBOARD_ENTRY_WINDOW_S = 0.5          # a valid setpoint this recent allows OFFBOARD
AXES = ("roll", "pitch", "yaw", "thrust")

WGS84_A_M = 6378137.0
WGS84_E2 = 6.69437999014e-3
MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET = 128
MAV_PROTOCOL_CAPABILITY_COMMAND_INT = 256
MAV_PROTOCOL_CAPABILITY_MAVLINK2 = 8192


def _clip(v: float, lo: float, hi: float) -> float:
    return lo if v < lo else hi if v > hi else v


def _parse_mode(autopilot: str, name: str) -> int:
    """custom_mode of a mode name: ArduPlane's names; PX4 'OFFBOARD', 'POSCTL', 'AUTO.LOITER', 'LOITER'..."""
    key = name.strip().upper()
    if autopilot == "px4":
        if key.startswith("AUTO."):
            sub = key[5:]
            if sub in P.PX4_AUTO_SUB:
                return P.px4_custom_mode("AUTO", sub)
        elif key in P.PX4_MAIN:
            return P.px4_custom_mode(key)
        elif key in P.PX4_AUTO_SUB:
            return P.px4_custom_mode("AUTO", key)
        names = [*P.PX4_MAIN, *(f"AUTO.{s}" for s in P.PX4_AUTO_SUB)]
        raise UavguideError(f"unknown PX4 mode {name!r} (known: {', '.join(names)})")
    if key in P.ARDUPLANE_MODES:
        return P.ARDUPLANE_MODES[key]
    raise UavguideError(f"unknown ArduPlane mode {name!r} (known: {', '.join(P.ARDUPLANE_MODES)})")


class SitlVehicle:
    """A simulated fixed-wing vehicle behind a MAVLink connection (see the module docstring).

    Not thread-safe apart from :meth:`stats` and the ``stop_event`` of :meth:`run`:
    one thread runs :meth:`run`; others talk to it over MAVLink.
    """

    def __init__(self, mission, *, model: str = "jsbsim", listen: str = "udpin:127.0.0.1:14550",
                 speedup: float = 1.0, autopilot: str = "ardupilot", initial_mode: str = "LOITER",
                 armed: bool = True, signing_key: bytes | None = None, system_id: int = 1,
                 seed: int | None = None, faults=(), home: tuple[float, float, float] | None = None):
        faults = parse_faults(faults)
        if model not in ("jsbsim", "reduced"):
            raise UavguideError(f"the SITL vehicle flies the jsbsim or reduced model, not {model!r}")
        if autopilot not in ("ardupilot", "px4"):
            raise UavguideError(f"autopilot must be 'ardupilot' or 'px4', got {autopilot!r}")
        if not speedup > 0:
            raise UavguideError(f"speedup must be > 0, got {speedup}")
        if not 1 <= int(system_id) <= 255:
            raise UavguideError(f"system_id must be 1..255, got {system_id}")
        self.mission = mission
        self.model_name = model
        self.autopilot = autopilot
        self.listen = listen
        self.speedup = float(speedup)
        self.system_id = int(system_id)
        self.component_id = P.MAV_COMP_ID_AUTOPILOT1
        self.armed = bool(armed)
        self.custom_mode = _parse_mode(autopilot, initial_mode)
        self._initial_mode = self.custom_mode
        self._px4 = autopilot == "px4"
        self.faults = faults
        self._forged_mode = {}                    # forged_heartbeat fault index -> custom_mode
        for i, f in enumerate(faults):
            if f.kind == "forged_heartbeat":
                name = f.args["mode"] or ("POSCTL" if self._px4 else "MANUAL")
                try:
                    self._forged_mode[i] = _parse_mode(autopilot, name)
                except UavguideError as exc:
                    raise FaultSpecError(f"fault {f.text!r}: {exc}") from None
        self._guided_mode = P.PX4_OFFBOARD if self._px4 else P.ARDUPLANE_GUIDED

        # ---- the aircraft
        initial = next(iter(mission.initial_states_map().values()))
        self.model = build_model(mission, initial, model, seed=mission.sim.seed if seed is None else int(seed))
        self.rate_hz = float(mission.guidance.rate_hz)
        self._sub = mission.model_steps_per_guidance(model)
        self._dt_phys = 1.0 / (self.rate_hz * self._sub)
        self._outer = outer_loop_config(mission, self.model.pitch_offset_rad)
        self._roll_limit = mission.airframe.roll_limit_rad
        self._airspeed_cmd = mission.airframe.airspeed_m_s
        self._fdm = getattr(self.model, "fdm", None)
        self._rudder_trim = float(self._fdm["fcs/rudder-cmd-norm"]) if self._fdm is not None else 0.0
        self._rudder_set = self._rudder_trim
        # the vehicle's home (HOME_POSITION, GPS_GLOBAL_ORIGIN: its local NED origin); default the
        # mission's; elsewhere, the vehicle flies the same flight in its own local frame there
        h = mission.home
        self._home = tuple(float(v) for v in home) if home is not None else \
            (float(h.lat_deg), float(h.lon_deg), float(h.alt_msl_m))
        if not (len(self._home) == 3 and abs(self._home[0]) <= 89.0 and abs(self._home[1]) <= 180.0
                and all(math.isfinite(v) for v in self._home)):
            raise UavguideError(f"home must be LAT,LON,ALT with |lat| <= 89 and |lon| <= 180, got {home!r}")
        lat0 = math.radians(self._home[0])
        wq = math.sqrt(1.0 - WGS84_E2 * math.sin(lat0) ** 2)
        self._r_north = WGS84_A_M * (1.0 - WGS84_E2) / wq ** 3     # meridian radius of curvature
        self._r_east = WGS84_A_M / wq * math.cos(lat0)             # prime vertical radius x cos(lat)

        # ---- clock and navigation state
        self._k = 0                               # navigation ticks done; vehicle time = k / rate_hz
        self.t_s = 0.0
        self._boot_t0 = 0.0                       # vehicle time of the last (re)boot: time_boot_ms = 0
        self.model.t_s = 0.0
        self._state: VehicleState = self.model.state()
        self._last_cmd: AttitudeCommand | None = None
        self._loiter: GvfLaw | None = None
        self._loiter_center = (0.0, 0.0)
        self._loiter_alt = 0.0
        self._target = {a: None for a in AXES}    # axis -> value (ArduPlane: per-axis timeouts)
        self._target_t = {a: -math.inf for a in AXES}
        self._roll_was_fresh = False
        self._px4_valid_t = -math.inf             # last setpoint that keeps OFFBOARD alive
        self.offboard_lost_at_s: float | None = None   # vehicle time of the last OFFBOARD loss
        #: (vehicle time, what happened): mode changes, timeouts (the last 200)
        self.events: deque[tuple[float, str]] = deque(maxlen=200)
        self._enter_mode(self.custom_mode)

        # ---- streams: message id -> interval (vehicle s); next due time
        self._interval = {MSG_HEARTBEAT: 1.0}
        self._next_due = {MSG_HEARTBEAT: 0.0}

        self._stats = {
            "targets_accepted": 0, "targets_dropped": 0, "targets_dropped_not_guided": 0,
            "targets_dropped_other_target": 0, "targets_dropped_invalid": 0,
            "commands": 0, "commands_accepted": 0, "commands_denied": 0, "commands_unsupported": 0,
            "commands_failed": 0, "mode_changes": 0, "offboard_lost": 0, "guided_timeouts": 0,
            "messages_received": 0, "messages_ignored": 0, "bad_data": 0, "handler_errors": 0,
            "messages_sent": 0, "bytes_received": 0, "bytes_sent": 0,
        }
        self._stats_lock = threading.Lock()
        self.conn = open_connection(listen, source_system=self.system_id, source_component=self.component_id,
                                    signing_key=signing_key)
        self._fd = getattr(self.conn, "fd", None)

        # ---- faults: the link ones in the shim, the message ones here (state per fault index)
        self._shim = FaultShim(self.conn, faults) if faults else None
        self._unix0_us = int(time.time() * 1e6)   # UNIX time at vehicle time 0 (SYSTEM_TIME)
        #: set to a list to record the true state every navigation tick (see :meth:`_tick`)
        self.truth: list[tuple] | None = None
        self._fired: set[int] = set()             # one-shot faults done
        self._frozen: dict[int, tuple] = {}       # frozen_attitude -> the ATTITUDE values kept
        self._clock_left = {i: f.args["count"] for i, f in enumerate(faults) if f.kind == "bad_clock"}
        self._forge_next = {i: faults[i].start_s for i in self._forged_mode}   # next forged HEARTBEAT
        self._forgers: dict[int, object] = {}
        self._other_sock: socket.socket | None = None
        self._poison_rng = random.Random(f"sign_poison:{self.system_id}")
        self._model_end_said = False              # the STATUSTEXT on the model's end was sent
        self._crashed = False                     # the ``crash`` fault fired

    # ------------------------------------------------------------------ public

    @property
    def mode_name(self) -> str:
        if self._px4:
            return P.px4_mode_name(self.custom_mode)
        return P.mode_name(P.Profile.ARDUPILOT, self.custom_mode)

    def state(self) -> VehicleState:
        """The true state at the current vehicle time."""
        return self._state

    @property
    def aircraft_end(self) -> str | None:
        """Why the aircraft is lost (the model's FlightStatus value, or ``crash`` from the fault
        of that name), None while it flies."""
        if self._crashed:
            return "crash"
        status = self.model.status
        return None if status is None else getattr(status, "value", str(status))

    def stats(self) -> dict:
        """Counters (targets accepted/dropped, commands, bytes, ...) plus time, mode and status."""
        with self._stats_lock:
            out = dict(self._stats)
        mav = self.conn.mav
        out["bytes_received"] = int(getattr(mav, "total_bytes_received", 0))
        out["bytes_sent"] = int(getattr(mav, "total_bytes_sent", 0))
        out["vehicle_time_s"] = self.t_s
        out["mode"] = self.mode_name
        out["armed"] = self.armed
        out["status"] = self.aircraft_end
        out["faults"] = self._shim.snapshot() if self._shim is not None else {}
        return out

    def close(self) -> None:
        if self._shim is not None:
            self._shim.close()
        if self._other_sock is not None:
            self._other_sock.close()
            self._other_sock = None
        try:
            self.conn.close()
        except Exception:
            pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def run(self, stop_event: threading.Event | None = None, duration_s: float | None = None) -> None:
        """Fly until ``stop_event`` is set or ``duration_s`` of vehicle time have passed."""
        k0 = self._k
        k_end = None if duration_s is None else k0 + int(round(duration_s * self.rate_hz))
        wall0 = time.monotonic()
        speed = self.speedup
        shim = self._shim
        while True:
            if stop_event is not None and stop_event.is_set():
                return
            if k_end is not None and self._k >= k_end:
                return
            if shim is not None:
                shim.pump()
            self._drain()
            self._tick()
            if math.isinf(speed):
                continue
            target = wall0 + (self._k - k0) / self.rate_hz / speed
            now = time.monotonic()
            if now - target > 0.25:
                # the CPU cannot keep up: run as fast as possible, do not sprint to catch up later
                wall0 += now - target
                continue
            while now < target:
                if stop_event is not None and stop_event.is_set():
                    return
                wait = min(target - now, 0.05)
                if shim is not None:
                    release = shim.next_release()
                    if release is not None:
                        wait = max(0.0, min(wait, release - now))
                if self._fd is not None:
                    try:
                        ready, _, _ = select.select([self._fd], [], [], wait)
                    except (OSError, ValueError):
                        ready = []
                        time.sleep(wait)
                    if shim is not None:
                        shim.pump()
                        ready = ready or shim.has_input()
                    if ready:
                        self._drain()
                else:
                    time.sleep(wait)
                    if shim is not None:
                        shim.pump()
                        if shim.has_input():
                            self._drain()
                now = time.monotonic()

    # ------------------------------------------------------------- the tick

    def _tick(self) -> None:
        t = self._k / self.rate_hz
        self.t_s = t
        st = self._state
        if self.truth is not None:
            # boot-clock s, physics s, true position (NED m) and attitude (rad), at this tick
            self.truth.append((t - self._boot_t0, t, st.north_m, st.east_m, st.down_m,
                               st.roll_rad, st.pitch_rad, st.yaw_rad))
        if self._shim is not None:
            self._shim.t_vehicle = t
            self._apply_faults(t, st)
        self._send_due(t, st)
        cmd = self._command(t, st)
        if self.aircraft_end is None:
            if self._fdm is not None:
                self._set_rudder(t)
            step = self.model.step
            for _ in range(self._sub):
                step(cmd, self._dt_phys)
        self._last_cmd = cmd
        self._k += 1
        self.t_s = self._k / self.rate_hz
        end = self.aircraft_end
        if end is None:
            self.model.t_s = self.t_s
            self._state = self.model.state()
        else:
            self._state = self._state._replace(t_s=self.t_s)
            if not self._model_end_said:
                # what ArduPlane does on a crash: MAV_STATE_EMERGENCY in every HEARTBEAT from now on
                # (see _send) and a STATUSTEXT once; the last state goes on being streamed
                self._model_end_said = True
                self.events.append((self.t_s, f"aircraft lost: {end}"))
                self._statustext(MAV_SEVERITY_EMERGENCY, f"SITL: aircraft lost ({end}) at {self.t_s:.1f} s")
        if self._shim is not None:
            self._shim.t_vehicle = self.t_s

    def _fresh(self, axis: str, t: float) -> bool:
        if self._px4:
            return self.custom_mode == P.PX4_OFFBOARD and self._target[axis] is not None
        return (self.custom_mode == P.ARDUPLANE_GUIDED and self._target[axis] is not None
                and t - self._target_t[axis] <= P.ARDUPLANE_ATTITUDE_TIMEOUT_S)

    def _command(self, t: float, st: VehicleState) -> AttitudeCommand:
        if self._px4 and self.custom_mode == P.PX4_OFFBOARD \
                and t - self._px4_valid_t > P.PX4_OFFBOARD_LOSS_TIMEOUT_S:
            self._count("offboard_lost")
            self.offboard_lost_at_s = t
            self.events.append((t, "OFFBOARD lost: AUTO.LOITER"))
            self.custom_mode = P.PX4_LOITER
            self._enter_mode(self.custom_mode)
        roll_fresh = self._fresh("roll", t)
        if not self._px4 and self._roll_was_fresh and not roll_fresh and self.custom_mode == P.ARDUPLANE_GUIDED:
            self._count("guided_timeouts")
            self.events.append((t, "GUIDED targets timed out: loitering"))
            self._set_loiter((st.north_m, st.east_m), st.altitude_m)   # loiter where the targets stopped
        self._roll_was_fresh = roll_fresh
        pitch_fresh = self._fresh("pitch", t)
        thrust_fresh = self._fresh("thrust", t)
        fallback = None
        if not (roll_fresh and pitch_fresh and thrust_fresh):
            fallback = self._pilot_command(st) if self._pilot else self._loiter.step(st).command
        roll = self._target["roll"] if roll_fresh else fallback.roll_rad
        pitch = self._target["pitch"] if pitch_fresh else fallback.pitch_rad
        thrust = self._target["thrust"] if thrust_fresh else fallback.thrust
        return AttitudeCommand(t, roll, pitch, pitch - self.model.pitch_offset_rad, thrust, self._airspeed_cmd,
                               0.0 if fallback is None else fallback.heading_rate_cmd_rad_s)

    def _set_rudder(self, t: float) -> None:
        """ArduPlane's trap: a yaw angle in a GUIDED target is a raw rudder command (yaw / pi)."""
        value = self._rudder_trim
        if not self._px4 and self._fresh("yaw", t):
            value = _clip(self._rudder_trim + self._target["yaw"] / math.pi, -1.0, 1.0)
        if value != self._rudder_set:
            self._fdm["fcs/rudder-cmd-norm"] = value
            self._rudder_set = value

    # ------------------------------------------------------------- modes

    def _set_loiter(self, center_ne, altitude_m: float) -> None:
        self._loiter_center = (float(center_ne[0]), float(center_ne[1]))
        self._loiter_alt = float(altitude_m)
        spec = {"type": "circle", "center_m": list(self._loiter_center), "radius_m": LOITER_RADIUS_M,
                "altitude_m": self._loiter_alt, "direction": LOITER_DIRECTION}
        self._loiter = GvfLaw(path_from_spec(spec), LOITER_GAINS, self._outer)

    def _pilot_command(self, st: VehicleState) -> AttitudeCommand:
        """A pilot mode with the sticks centred: wings level, the entry altitude, the airspeed."""
        gamma, sat = self._pilot_altitude.step(st.t_s, self._loiter_alt, st.altitude_m, -st.v_down_m_s,
                                               st.airspeed_m_s)
        return attitude_command(self._outer, st, 0.0, gamma, sat)

    def _enter_mode(self, custom_mode: int) -> None:
        st = self._state
        rtl = P.PX4_RTL if self._px4 else P.ARDUPLANE_MODES["RTL"]
        center = (0.0, 0.0) if custom_mode == rtl else (st.north_m, st.east_m)
        self._pilot = custom_mode in PILOT_MODES[self.autopilot]
        self._pilot_altitude = altitude_loop(self._outer)
        self._set_loiter(center, st.altitude_m)
        self._target = {a: None for a in AXES}
        self._target_t = {a: -math.inf for a in AXES}
        self._roll_was_fresh = False

    def _known_mode(self, custom_mode: int) -> bool:
        if self._px4:
            main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
            if custom_mode & 0xFFFF or main not in P.PX4_MAIN.values():
                return False
            return sub in P.PX4_AUTO_SUB.values() if main == P.PX4_MAIN["AUTO"] else sub == 0
        return custom_mode in P.ARDUPLANE_MODE_NAMES

    def _request_mode(self, custom_mode: int) -> int:
        """MAV_RESULT of a mode change request."""
        if not self._known_mode(custom_mode):
            return P.MAV_RESULT_FAILED
        if custom_mode == self.custom_mode:
            return P.MAV_RESULT_ACCEPTED
        if self._px4 and custom_mode == P.PX4_OFFBOARD \
                and self.t_s - self._px4_valid_t > PX4_OFFBOARD_ENTRY_WINDOW_S:
            return P.MAV_RESULT_DENIED          # setpoints must already be streaming
        self.custom_mode = custom_mode
        self._count("mode_changes")
        self.events.append((self.t_s, f"mode {self.mode_name}"))
        keep = dict(self._target), dict(self._target_t)
        self._enter_mode(custom_mode)
        if self._px4 and custom_mode == P.PX4_OFFBOARD:
            self._target, self._target_t = keep   # the streamed setpoint is flown at once
        return P.MAV_RESULT_ACCEPTED

    # ------------------------------------------------------------- input

    def _count(self, key: str, n: int = 1) -> None:
        with self._stats_lock:
            self._stats[key] = self._stats.get(key, 0) + n

    def _drain(self, limit: int = 1000) -> None:
        """Handle every message waiting on the connection (non-blocking)."""
        conn = self.conn
        for _ in range(limit):
            try:
                msg = conn.recv_msg()
            except Exception:           # socket errors, parser surprises: count and go on
                self._count("handler_errors")
                msg = None
            if msg is None:
                if self._shim is not None and self._shim.has_input():
                    continue
                if self._fd is None:
                    return
                try:
                    ready, _, _ = select.select([self._fd], [], [], 0)
                except (OSError, ValueError):
                    return
                if not ready:
                    return
                continue
            try:
                self._handle(msg)
            except Exception:
                self._count("handler_errors")

    def _for_us(self, msg) -> bool:
        ts = getattr(msg, "target_system", 0)
        tc = getattr(msg, "target_component", 0)
        return ts in (0, self.system_id) and tc in (0, self.component_id)

    def _handle(self, msg) -> None:
        kind = msg.get_type()
        if kind == "BAD_DATA":
            self._count("bad_data")
            return
        self._count("messages_received")
        if kind == "SET_ATTITUDE_TARGET":
            self._on_attitude_target(msg)
        elif kind == "COMMAND_LONG":
            if self._for_us(msg):
                self._on_command(msg, msg.command, (msg.param1, msg.param2, msg.param3, msg.param4,
                                                    msg.param5, msg.param6, msg.param7))
            else:
                self._count("messages_ignored")
        elif kind == "COMMAND_INT":
            if self._for_us(msg):
                self._on_command(msg, msg.command, (msg.param1, msg.param2, msg.param3, msg.param4,
                                                    float(msg.x), float(msg.y), msg.z))
            else:
                self._count("messages_ignored")
        elif kind == "SET_MODE":
            if msg.target_system in (0, self.system_id):
                self._count("commands")
                if msg.base_mode & P.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
                    result = self._request_mode(int(msg.custom_mode))
                else:
                    result = P.MAV_RESULT_UNSUPPORTED
                self._count_result(result)
                self._ack(msg, MSG_SET_MODE, result)
            else:
                self._count("messages_ignored")
        elif kind == "TIMESYNC":
            # answer a request (tc1 = 0) with our clock in ns and its ts1 echoed, as autopilots do
            if msg.tc1 == 0:
                self.conn.mav.timesync_send(int(self.t_s * 1e9), msg.ts1)
        elif kind == "REQUEST_DATA_STREAM":
            if self._for_us(msg):
                self._on_request_data_stream(msg)
            else:
                self._count("messages_ignored")
        else:
            self._count("messages_ignored")

    def _drop(self, why: str) -> None:
        self._count("targets_dropped")
        self._count(f"targets_dropped_{why}")

    def _on_attitude_target(self, msg) -> None:
        if not self._for_us(msg):
            self._drop("other_target")
            return
        mask = int(msg.type_mask)
        px4 = self._px4
        if px4:
            thrust_raw = msg.thrust_body[0] if mask & P.MASK_USE_THRUST_BODY else msg.thrust
        else:
            thrust_raw = msg.thrust
        use_att = not mask & P.MASK_IGNORE_ATTITUDE
        axes = {"roll": use_att or not mask & P.MASK_IGNORE_ROLL_RATE,
                "pitch": use_att or not mask & P.MASK_IGNORE_PITCH_RATE,
                "yaw": use_att or not mask & P.MASK_IGNORE_YAW_RATE,
                "thrust": not mask & P.MASK_IGNORE_THROTTLE}
        if px4:
            # PX4 flies q + thrust (body rates are not simulated: they keep the last attitude)
            axes["roll"] = axes["pitch"] = axes["yaw"] = use_att
        try:
            roll, pitch, yaw = P.quaternion_to_euler(msg.q) if (axes["roll"] or axes["pitch"] or axes["yaw"]) \
                else (0.0, 0.0, 0.0)
        except ValueError:
            self._drop("invalid")
            return
        thrust = float(thrust_raw)
        if not math.isfinite(thrust) and axes["thrust"]:
            self._drop("invalid")
            return
        if px4:
            valid = axes["thrust"] and (use_att or (mask & P.MASK_IGNORE_RATES) != P.MASK_IGNORE_RATES)
            if valid:
                self._px4_valid_t = self.t_s
        elif self.custom_mode != P.ARDUPLANE_GUIDED:
            self._drop("not_guided")             # ArduPlane: silently ignored outside GUIDED
            return
        values = {"roll": _clip(roll, -self._roll_limit, self._roll_limit),
                  "pitch": _clip(pitch, -PITCH_LIMIT_RAD, PITCH_LIMIT_RAD),
                  "yaw": yaw, "thrust": _clip(thrust, 0.0, 1.0)}
        if px4 and not valid:
            # not a keep-alive; PX4 would still fly its attitude part while OFFBOARD is alive
            if self.custom_mode != P.PX4_OFFBOARD:
                self._drop("not_guided")
                return
        for axis, used in axes.items():
            if used:
                self._target[axis] = values[axis]
                self._target_t[axis] = self.t_s
        self._count("targets_accepted")

    def _count_result(self, result: int) -> None:
        key = {P.MAV_RESULT_ACCEPTED: "commands_accepted", P.MAV_RESULT_DENIED: "commands_denied",
               P.MAV_RESULT_UNSUPPORTED: "commands_unsupported"}.get(result, "commands_failed")
        self._count(key)

    def _ack(self, msg, command: int, result: int) -> None:
        self.conn.mav.command_ack_send(command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent())
        self._count("messages_sent")

    def _on_command(self, msg, command: int, p) -> None:
        self._count("commands")
        after = None
        if command == P.MAV_CMD_DO_SET_MODE:
            if not int(p[0]) & P.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
                result = P.MAV_RESULT_UNSUPPORTED
            elif self._px4:
                # PX4: param2 main mode, param3 sub mode; a full custom_mode in param2 is taken too
                full = int(p[1])
                custom = full if full >= 1 << 16 else (int(p[1]) << 16) | (int(p[2]) << 24)
                result = self._request_mode(custom)
            else:
                result = self._request_mode(int(p[1]))
        elif command == P.MAV_CMD_COMPONENT_ARM_DISARM:
            self.armed = p[0] > 0.5
            result = P.MAV_RESULT_ACCEPTED
        elif command == P.MAV_CMD_SET_MESSAGE_INTERVAL:
            result = self._set_interval(int(p[0]), p[1])
        elif command == MAV_CMD_GET_MESSAGE_INTERVAL:
            mid = int(p[0])
            result = P.MAV_RESULT_ACCEPTED
            after = lambda: self.conn.mav.message_interval_send(  # noqa: E731
                mid, int(round(self._interval[mid] * 1e6)) if mid in self._interval else
                (-1 if mid in REQUESTABLE else 0))
        elif command in (P.MAV_CMD_REQUEST_MESSAGE, MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES):
            mid = MSG_AUTOPILOT_VERSION if command == MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES else int(p[0])
            if mid in REQUESTABLE:
                result = P.MAV_RESULT_ACCEPTED
                after = lambda: self._send(mid, self.t_s, self._state)  # noqa: E731
            else:
                result = P.MAV_RESULT_FAILED
        else:
            result = P.MAV_RESULT_UNSUPPORTED
        self._count_result(result)
        self._ack(msg, command, result)
        if after is not None:
            after()
            self._count("messages_sent")

    def _set_interval(self, mid: int, interval_us: float) -> int:
        if mid not in (MSG_HEARTBEAT,) + STREAMABLE:
            return P.MAV_RESULT_FAILED
        if not math.isfinite(interval_us):
            return P.MAV_RESULT_FAILED
        if interval_us < 0:
            self._interval.pop(mid, None)
            self._next_due.pop(mid, None)
            return P.MAV_RESULT_ACCEPTED
        interval = DEFAULT_INTERVAL_S[mid] if interval_us == 0 else interval_us / 1e6
        self._set_stream(mid, interval)
        return P.MAV_RESULT_ACCEPTED

    def _set_stream(self, mid: int, interval_s: float | None) -> None:
        if interval_s is None:
            self._interval.pop(mid, None)
            self._next_due.pop(mid, None)
            return
        interval_s = max(interval_s, 1.0 / self.rate_hz)       # at most one per navigation tick
        self._interval[mid] = interval_s
        self._next_due[mid] = self.t_s                          # first one at the next tick

    def _on_request_data_stream(self, msg) -> None:
        mids = DATA_STREAMS.get(int(msg.req_stream_id))
        if mids is None:
            return
        on = msg.start_stop != 0 and msg.req_message_rate > 0
        for mid in mids:
            self._set_stream(mid, 1.0 / msg.req_message_rate if on else None)

    # ------------------------------------------------------------- faults

    def _apply_faults(self, t: float, st: VehicleState) -> None:
        """The scheduled message-level faults of this tick (before the streams go out)."""
        for i, f in enumerate(self.faults):
            kind = f.kind
            if kind == "frozen_attitude":
                if f.active(t):
                    if i not in self._frozen:
                        self._frozen[i] = (st.roll_rad, st.pitch_rad, st.yaw_rad, st.roll_rate_rad_s,
                                           st.pitch_rate_rad_s, st.yaw_rate_rad_s)
                else:
                    self._frozen.pop(i, None)
            elif kind == "reboot":
                if i not in self._fired and f.active(t):
                    self._fired.add(i)
                    self._reboot(t)
                    self._shim.count(i)
            elif kind == "crash":
                if i not in self._fired and f.active(t):
                    self._fired.add(i)
                    self._crashed = True
                    self._shim.count(i)
            elif kind == "sign_poison":
                if i not in self._fired and f.active(t) and self._has_peer():
                    self._fired.add(i)
                    self._sign_poison()
                    self._shim.count(i)
            elif kind == "forged_heartbeat":
                if i in self._fired or not f.active(t) or t < self._forge_next[i] - 1e-9:
                    continue
                nxt = self._forge_next[i] + 1.0                # 1 Hz vehicle time
                self._forge_next[i] = nxt if nxt > t + 1e-9 else t + 1.0
                if f.one_shot:
                    self._fired.add(i)
                if self._forge_heartbeat(i, f):
                    self._shim.count(i)

    def _reboot(self, t: float) -> None:
        """The flight controller restarts in the air: boot clock, streams, mode, targets."""
        self._boot_t0 = t
        self._interval = {MSG_HEARTBEAT: 1.0}
        self._next_due = {MSG_HEARTBEAT: t}
        self.custom_mode = self._initial_mode
        self._enter_mode(self.custom_mode)
        self._px4_valid_t = -math.inf
        self.events.append((t, f"reboot: mode {self.mode_name}"))

    def _has_peer(self) -> bool:
        clients = getattr(self.conn, "clients", None)
        return True if clients is None or not getattr(self.conn, "udp_server", False) else bool(clients)

    def _peers(self) -> list:
        if getattr(self.conn, "udp_server", False):
            return list(getattr(self.conn, "clients", ()))
        dest = getattr(self.conn, "destination_addr", None)
        return [dest] if dest else []

    def _frame_maker(self, component: int, signing=None):
        """A pymavlink MAVLink object that only packs frames (no file), as (system, component)."""
        mav = type(self.conn.mav)(None, srcSystem=self.system_id, srcComponent=component)
        mav.robust_parsing = True
        if signing is not None:
            mav.signing = signing
        return mav

    def _heartbeat_msg(self, maker, custom_mode: int, armed: bool):
        base = P.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (P.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
        return maker.heartbeat_encode(P.MAV_TYPE_FIXED_WING,
                                      P.MAV_AUTOPILOT_PX4 if self._px4 else P.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                      base, custom_mode, P.MAV_STATE_ACTIVE if armed else P.MAV_STATE_STANDBY)

    def _forge_heartbeat(self, i: int, f) -> bool:
        """One forged HEARTBEAT of fault ``i``; False if there was no one to send it to."""
        other = f.args["source"] == "other"
        maker = self._forgers.get(i)
        if maker is None:
            if other:
                maker = self._frame_maker(self.component_id)          # a spoofer: no key
            else:
                signing = self.conn.mav.signing if self.conn.mav.signing.sign_outgoing else None
                maker = self._frame_maker(int(f.args["component"]), signing)
            self._forgers[i] = maker
        buf = self._heartbeat_msg(maker, self._forged_mode[i], bool(f.args["armed"])).pack(maker)
        maker.seq = (maker.seq + 1) % 256
        if not other:
            self.conn.write(buf)
            return True
        peers = self._peers()
        if not peers:
            return False
        if self._other_sock is None:
            self._other_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self._other_sock.bind(("127.0.0.1", 0))
            self._other_sock.setblocking(False)
        for addr in peers:
            try:
                self._other_sock.sendto(buf, addr)
            except OSError:
                pass
        return True

    def _sign_poison(self) -> None:
        """A signed-looking HEARTBEAT (link 0, timestamp 2^48-1, wrong signature) on the link."""
        maker = self._frame_maker(self.component_id)
        maker.seq = self.conn.mav.seq
        maker.signing.secret_key = self._poison_rng.randbytes(32)    # not the key: a wrong signature
        maker.signing.sign_outgoing = True
        maker.signing.link_id = 0
        maker.signing.timestamp = SIGN_POISON_TIMESTAMP
        buf = self._heartbeat_msg(maker, self.custom_mode, self.armed).pack(maker)
        self.conn.write(buf)

    def _position_offset(self, t: float) -> tuple[float, float, float]:
        """(north, east, down) m the GPS faults add to the reported position at vehicle time t."""
        n = e = d = 0.0
        for i, f in enumerate(self.faults):
            if f.kind == "gps_glitch" and f.active(t):
                n += f.args["north"]
                e += f.args["east"]
                d += f.args["down"]
                self._shim.count(i)
            elif f.kind == "gps_drift" and f.active(t):
                dt = t - f.start_s
                n += f.args["north"] * dt
                e += f.args["east"] * dt
                self._shim.count(i)
        return n, e, d

    def _stamp(self, mid: int, t: float) -> int:
        """time_boot_ms of a message sent at vehicle time t (boot clock, bad_clock faults)."""
        ms = int(round((t - self._boot_t0) * 1000.0))
        if self._clock_left and mid in TIMED_MESSAGES:
            for i, left in self._clock_left.items():
                f = self.faults[i]
                if left > 0 and f.active(t):
                    self._clock_left[i] = left - 1
                    self._shim.count(i)
                    off = f.args["offset"]
                    ms = 0 if off == "zero" else max(0, ms + int(round(off * 1000.0)))
                    break
        return ms & 0xFFFFFFFF

    # ------------------------------------------------------------- output

    def _send_due(self, t: float, st: VehicleState) -> None:
        for mid, due in list(self._next_due.items()):
            if t >= due - 1e-9:
                self._send(mid, t, st)
                self._count("messages_sent")
                nxt = due + self._interval[mid]
                self._next_due[mid] = nxt if nxt > t + 1e-9 else t + self._interval[mid]

    def _statustext(self, severity: int, text: str) -> None:
        """A STATUSTEXT to every peer (text cut to the field's 50 characters)."""
        try:
            self.conn.mav.statustext_send(severity, text[:50].encode("ascii", "replace"))
            self._count("messages_sent")
        except OSError:
            pass

    def _geodetic(self, north_m: float, east_m: float, down_m: float) -> tuple[int, int, int]:
        """(lat degE7, lon degE7, alt mm MSL) on the local tangent plane at home (as JsbsimModel)."""
        lat = self._home[0] + math.degrees(north_m / self._r_north)
        lon = self._home[1] + math.degrees(east_m / self._r_east)
        return int(round(lat * 1e7)), int(round(lon * 1e7)), int(round((self._home[2] - down_m) * 1000.0))

    def _throttle(self) -> float:
        """Throttle 0..1: JSBSim's actual; reduced model: the command, or the trim estimate."""
        if self._fdm is not None:
            return float(self._fdm["fcs/throttle-pos-norm"])
        cmd = self._last_cmd
        if cmd is not None and cmd.thrust is not None:
            return cmd.thrust
        af = self.mission.airframe
        return _clip(af.thrust_trim + (self._airspeed_cmd - af.airspeed_m_s) / af.airspeed_per_thrust_m_s, 0, 1)

    def _send(self, mid: int, t: float, st: VehicleState) -> None:
        mav = self.conn.mav
        ms = self._stamp(mid, t)
        if self._shim is not None and mid in (MSG_LOCAL_POSITION_NED, MSG_GLOBAL_POSITION_INT):
            on, oe, od = self._position_offset(t)
            if on or oe or od:
                st = st._replace(north_m=st.north_m + on, east_m=st.east_m + oe, down_m=st.down_m + od)
        if mid == MSG_HEARTBEAT:
            base = P.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (P.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)
            status = MAV_STATE_EMERGENCY if self.aircraft_end is not None else \
                P.MAV_STATE_ACTIVE if self.armed else P.MAV_STATE_STANDBY
            mav.heartbeat_send(P.MAV_TYPE_FIXED_WING,
                               P.MAV_AUTOPILOT_PX4 if self._px4 else P.MAV_AUTOPILOT_ARDUPILOTMEGA,
                               base, self.custom_mode, status)
        elif mid == MSG_ATTITUDE:
            if self._frozen:
                i = min(self._frozen)
                self._shim.count(i)
                mav.attitude_send(ms, *self._frozen[i])
            else:
                mav.attitude_send(ms, st.roll_rad, st.pitch_rad, st.yaw_rad, st.roll_rate_rad_s,
                                  st.pitch_rate_rad_s, st.yaw_rate_rad_s)
        elif mid == MSG_GLOBAL_POSITION_INT:
            lat, lon, alt = self._geodetic(st.north_m, st.east_m, st.down_m)

            def cms(v):
                return int(_clip(round(v * 100.0), -32768, 32767))
            mav.global_position_int_send(ms, lat, lon, alt, int(round(-st.down_m * 1000.0)),
                                         cms(st.v_north_m_s), cms(st.v_east_m_s), cms(st.v_down_m_s),
                                         int(round(math.degrees(st.yaw_rad) % 360.0 * 100.0)) % 36000)
        elif mid == MSG_LOCAL_POSITION_NED:
            mav.local_position_ned_send(ms, st.north_m, st.east_m, st.down_m, st.v_north_m_s, st.v_east_m_s,
                                        st.v_down_m_s)
        elif mid == MSG_VFR_HUD:
            heading = int(round(math.degrees(st.yaw_rad) % 360.0)) % 360
            mav.vfr_hud_send(st.airspeed_m_s, st.ground_speed_m_s, heading,
                             int(round(_clip(self._throttle(), 0.0, 1.0) * 100.0)),
                             self._home[2] - st.down_m, -st.v_down_m_s)
        elif mid == MSG_WIND:
            wn, we = st.wind_north_m_s, st.wind_east_m_s
            speed = math.hypot(wn, we)
            direction = math.degrees(math.atan2(-we, -wn)) % 360.0 if speed > 0 else 0.0
            mav.wind_send(direction, speed, st.wind_down_m_s)
        elif mid == MSG_SYS_STATUS:
            sensors = 0x3F | 0x2000 | 0x8000       # gyro, accel, mag, baro, airspeed, GPS, AHRS, attitude
            mav.sys_status_send(sensors, sensors, sensors, 100, 12600, 500, 100, 0, 0, 0, 0, 0, 0)
        elif mid == MSG_NAV_CONTROLLER_OUTPUT:
            cmd = self._last_cmd
            roll = cmd.roll_rad if cmd is not None else 0.0
            pitch = cmd.pitch_rad if cmd is not None else 0.0
            cn, ce = self._loiter_center
            dn, de = cn - st.north_m, ce - st.east_m
            dist = math.hypot(dn, de)
            bearing = int(round(math.degrees(math.atan2(de, dn)))) % 360
            mav.nav_controller_output_send(math.degrees(roll), math.degrees(pitch),
                                           int(round(math.degrees(st.yaw_rad))) % 360, bearing,
                                           int(_clip(round(dist), 0, 65535)),
                                           self._loiter_alt - st.altitude_m,
                                           self._airspeed_cmd - st.airspeed_m_s, dist - LOITER_RADIUS_M)
        elif mid == MSG_SYSTEM_TIME:
            # UNIX time (a GPS-synced clock: it goes on through a reboot) and the boot clock
            mav.system_time_send(self._unix0_us + int(round(t * 1e6)), self._stamp(mid, t))
        elif mid == MSG_HOME_POSITION:
            lat, lon, alt = self._geodetic(0.0, 0.0, 0.0)
            mav.home_position_send(lat, lon, alt, 0.0, 0.0, 0.0, (1.0, 0.0, 0.0, 0.0), 0.0, 0.0, 0.0,
                                   int(round((t - self._boot_t0) * 1e6)))
        elif mid == MSG_GPS_GLOBAL_ORIGIN:
            lat, lon, alt = self._geodetic(0.0, 0.0, 0.0)       # the EKF origin: home
            mav.gps_global_origin_send(lat, lon, alt, int(round(t * 1e6)))
        elif mid == MSG_AUTOPILOT_VERSION:
            caps = (MAV_PROTOCOL_CAPABILITY_MAVLINK2 | MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
                    | MAV_PROTOCOL_CAPABILITY_COMMAND_INT)
            mav.autopilot_version_send(caps, 0, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 0)


def run_sitl(mission_name_or_path, model: str = "jsbsim", listen: str = "udpin:127.0.0.1:14550",
             speedup: float = 1.0, autopilot: str = "ardupilot", duration_s: float | None = None,
             signing_key_file=None, *, initial_mode: str = "LOITER", system_id: int = 1,
             seed: int | None = None, out=None, faults=(), home=None) -> int:
    """The CLI's ``sitl`` command: serve until SIGINT/SIGTERM or ``duration_s`` (vehicle s); returns 0.

    ``faults``: spec strings or :class:`uavguide.link.faults.Fault` objects (a bad spec raises
    :class:`uavguide.link.faults.FaultSpecError` before anything is opened)."""
    from uavguide.mission.loader import load_mission

    out = sys.stdout if out is None else out
    faults = parse_faults(faults)
    mission = load_mission(mission_name_or_path)
    key = load_signing_key(signing_key_file) if signing_key_file else None
    vehicle = SitlVehicle(mission, model=model, listen=listen, speedup=speedup, autopilot=autopilot,
                          initial_mode=initial_mode, signing_key=key, system_id=system_id, seed=seed,
                          faults=faults, home=home)
    stop = threading.Event()
    previous = {}
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, lambda *_: stop.set())
    try:
        print(f"uavguide sitl: {autopilot} fixed-wing (system {system_id}, {model} model, mission "
              f"{mission.name}, mode {vehicle.mode_name}, speedup {speedup:g}"
              f"{', signed' if key else ''}) on {listen}"
              f"{'; faults: ' + ' '.join(str(f) for f in faults) if faults else ''}", file=out, flush=True)
        vehicle.run(stop_event=stop, duration_s=duration_s)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        vehicle.close()
    return 0

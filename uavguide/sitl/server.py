"""The SITL vehicle on its MAVLink connection: receiving, dispatching, the run loop, ``uavguide sitl``.

:class:`SitlVehicle` wraps one of uavguide's aircraft models (JSBSim, default, or the reduced-order
model) with its inner-loop autopilot, and answers on a pymavlink connection
(``udpin:127.0.0.1:14550`` by default) the way a fixed-wing flight controller does, so a companion
computer cannot tell the difference.  Written from the MAVLink message/command definitions, the
MAVLink mission and parameter protocol specifications and the documented ArduPlane/PX4 behaviour
(the README's section on the built-in SITL; no autopilot code).  The concerns live in their own modules:

* :mod:`uavguide.sitl.vehicle`: modes, attitude targets and their timeouts, the aircraft and its
  autopilot, arming, ``reboot`` / ``crash``;
* :mod:`uavguide.sitl.streams`: which message at which rate, the encoders;
* :mod:`uavguide.sitl.missions`: the stored mission and the mission protocol (item 0 is home);
* :mod:`uavguide.sitl.params`: the parameters and the parameter protocol;
* :mod:`uavguide.sitl.faults`: the ``--fault`` language and the transport shim.

Time.  Vehicle time runs ``speedup`` times faster than the wall clock (a CPU that cannot keep up
just runs as fast as it can; ``math.inf``: as fast as it computes).  Every ``time_boot_ms`` and
every flight timeout is vehicle time: a companion pacing itself by the wall clock must stream
``speedup`` times faster to look the same.  The mission protocol's timeouts are wall-clock (they
are about the link).

Identity.  HEARTBEAT at 1 Hz (vehicle time) from (system_id, component 1): MAV_TYPE_FIXED_WING,
MAV_AUTOPILOT_ARDUPILOTMEGA (PX4: MAV_AUTOPILOT_PX4), base_mode = CUSTOM_MODE_ENABLED (|
SAFETY_ARMED when armed), custom_mode = the mode number (PX4: main << 16 | sub << 24),
system_status ACTIVE when armed, STANDBY when disarmed (EMERGENCY once the simulated aircraft has
crashed: its physics then freeze, and one STATUSTEXT of severity EMERGENCY says so).

Commands (COMMAND_LONG / COMMAND_INT, answered with COMMAND_ACK): DO_SET_MODE (and SET_MODE),
COMPONENT_ARM_DISARM, SET_MESSAGE_INTERVAL, GET_MESSAGE_INTERVAL, REQUEST_MESSAGE,
REQUEST_AUTOPILOT_CAPABILITIES, DO_SET_MISSION_CURRENT; anything else is UNSUPPORTED.  Messages
addressed to another system or component are ignored and counted.

TIMESYNC: a request (tc1 = 0) is answered with the vehicle clock in ns as tc1 and the request's
ts1 echoed, as ArduPilot and PX4 do, so a companion can measure the round trip.

Robustness: garbage, truncated frames, bad signatures and unknown messages are counted and
skipped (pymavlink robust parsing); a handler that trips on a hostile message is counted
(``handler_errors``), never fatal.  With a signing key, unsigned messages are refused, and a
signature is verified before its timestamp may move the stream's
(:class:`uavguide.link.connection.SignatureCheck`).  Over UDP (udpin) the vehicle answers every
peer it has heard from.

Faults (``faults=``, the CLI's ``--fault SPEC``; the language is in :mod:`uavguide.sitl.faults`):
on a schedule in vehicle time, the link loses, delays, duplicates or reorders datagrams, goes
down, or carries nothing but HEARTBEAT (applied by :class:`uavguide.sitl.faults.FaultShim`
between the vehicle and its connection); the vehicle's own messages get a GPS glitch or drift
(positions only), a frozen ATTITUDE, wrong time_boot_ms stamps (:mod:`uavguide.sitl.streams`); it
forges heartbeats (from another component, or from another address) or sends a
signing-timestamp poisoning frame (here), or reboots or crashes (:mod:`uavguide.sitl.vehicle`):
after a reboot ``time_boot_ms`` counts from the reboot, so it is no longer the vehicle time
``t_s``.  ``stats()["faults"]`` counts what each fault did.
"""

from __future__ import annotations

import math
import random
import select
import signal
import socket
import sys
import threading
import time
from typing import TYPE_CHECKING, Any

from uavguide.errors import UavguideError
from uavguide.link import protocol as P
from uavguide.link.connection import load_signing_key, open_connection
from uavguide.names import SITL_MODEL_NAMES
from uavguide.sitl.faults import FaultShim, FaultSpecError, parse_faults
from uavguide.sitl.missions import MAX_ITEMS_DEFAULT, MissionServer
from uavguide.sitl.params import ARDUPLANE_PARAMS, PX4_PARAMS, ParamServer, ParamTable
from uavguide.sitl.streams import DATA_STREAMS, REQUESTABLE, STREAM_ALL, Streams
from uavguide.sitl.vehicle import LOITER_RADIUS_M, Vehicle, parse_mode

if TYPE_CHECKING:
    from uavguide.mission.schema import Mission

SIGN_POISON_TIMESTAMP = (1 << 48) - 1

_STATS_KEYS = (
    "targets_accepted", "targets_dropped", "targets_dropped_not_guided", "targets_dropped_other_target",
    "targets_dropped_invalid", "commands", "commands_accepted", "commands_denied", "commands_unsupported",
    "commands_failed", "mode_changes", "offboard_lost", "guided_timeouts", "messages_received",
    "messages_ignored", "bad_data", "handler_errors", "messages_sent", "bytes_received", "bytes_sent",
    "params_listed", "params_read", "params_set", "params_refused", "params_unknown",
    "mission_uploads", "mission_uploads_started", "mission_uploads_refused", "mission_uploads_timed_out",
    "mission_requests_resent", "mission_items_unexpected", "mission_items_out_of_sequence",
    "mission_items_duplicate", "mission_downloads", "mission_requests_invalid", "mission_acks_received",
    "mission_clears", "mission_set_current_refused",
)


class SitlVehicle:
    """A simulated fixed-wing vehicle behind a MAVLink connection (see the module docstring).

    Not thread-safe apart from :meth:`stats` and the ``stop_event`` of :meth:`run`: one thread
    runs :meth:`run`; others talk to it over MAVLink.  ``vehicle`` is the
    :class:`uavguide.sitl.vehicle.Vehicle`, ``streams``, ``missions``, ``params`` its other parts.
    """

    def __init__(self, mission: Mission, *, model: str = "jsbsim", listen: str = "udpin:127.0.0.1:14550",
                 speedup: float = 1.0, autopilot: str = "ardupilot", initial_mode: str = "LOITER",
                 armed: bool = True, signing_key: bytes | None = None, system_id: int = 1,
                 seed: int | None = None, faults=(), home: tuple[float, float, float] | None = None,
                 max_mission_items: int = MAX_ITEMS_DEFAULT):
        faults = parse_faults(faults)
        if model not in SITL_MODEL_NAMES:
            raise UavguideError(f"the SITL vehicle flies the {' or '.join(SITL_MODEL_NAMES)} model, not {model!r}")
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
        self.faults = faults
        self._px4 = autopilot == "px4"
        self._forged_mode = {}                    # forged_heartbeat fault index -> custom_mode
        for i, f in enumerate(faults):
            if f.kind == "forged_heartbeat":
                name = f.args["mode"] or ("POSCTL" if self._px4 else "MANUAL")
                try:
                    self._forged_mode[i] = parse_mode(autopilot, name)
                except UavguideError as exc:
                    raise FaultSpecError(f"fault {f.text!r}: {exc}") from None
        self._stats = dict.fromkeys(_STATS_KEYS, 0)
        self._stats_lock = threading.Lock()
        count = self._count

        self.vehicle = Vehicle(mission, model=model, autopilot=autopilot, initial_mode=initial_mode, armed=armed,
                               seed=seed, home=home, count=count)
        self.conn = open_connection(listen, source_system=self.system_id, source_component=self.component_id,
                                    signing_key=signing_key)
        self._fd = getattr(self.conn, "fd", None)
        # ---- faults: the link ones in the shim, the message ones in the streams, the rest here
        self._shim = FaultShim(self.conn, faults) if faults else None
        caps = (P.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | P.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
                | P.MAV_PROTOCOL_CAPABILITY_COMMAND_INT | P.MAV_PROTOCOL_CAPABILITY_MISSION_INT
                | (P.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE if self._px4
                   else P.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST))
        self.missions = MissionServer(self.conn, lambda: self.vehicle.home, lambda: self.vehicle.in_auto, count,
                                      self._statustext, max_items=max_mission_items)
        self.streams = Streams(self.vehicle, self.conn, faults, self._shim, count,
                               unix0_us=int(time.time() * 1e6), capabilities=caps, missions=self.missions)
        self.params = ParamServer(self._param_table(), self.conn, self._apply_param, count)
        #: set to a list to record the true state every navigation tick (see :meth:`_tick`)
        self.truth: list[tuple] | None = None
        self._fired: set[int] = set()             # one-shot faults done
        self._forge_next = {i: faults[i].start_s for i in self._forged_mode}   # next forged HEARTBEAT
        self._forgers: dict[int, Any] = {}          # pymavlink MAVLink frame makers (untyped)
        self._other_sock: socket.socket | None = None
        self._poison_rng = random.Random(f"sign_poison:{self.system_id}")
        self._handlers = {
            "SET_ATTITUDE_TARGET": lambda m: self.vehicle.on_attitude_target(m, self._for_us(m)),
            "COMMAND_LONG": self._on_command_long, "COMMAND_INT": self._on_command_int,
            "SET_MODE": self._on_set_mode, "TIMESYNC": self._on_timesync,
            "REQUEST_DATA_STREAM": self._addressed(self._on_request_data_stream),
            "PARAM_REQUEST_LIST": self._addressed(self.params.on_request_list),
            "PARAM_REQUEST_READ": self._addressed(self.params.on_request_read),
            "PARAM_SET": self._addressed(self.params.on_set),
            "MISSION_COUNT": self._mission(self.missions.on_count),
            "MISSION_ITEM_INT": self._mission(self.missions.on_item),
            "MISSION_ITEM": self._mission(self.missions.on_item),
            "MISSION_REQUEST_LIST": self._mission(self.missions.on_request_list),
            "MISSION_REQUEST_INT": self._mission(self.missions.on_request),
            "MISSION_REQUEST": self._mission(self.missions.on_request),
            "MISSION_ACK": self._mission(self.missions.on_ack),
            "MISSION_CLEAR_ALL": self._mission(self.missions.on_clear_all),
            "MISSION_SET_CURRENT": self._mission(lambda m, peer: self.missions.set_current(int(m.seq))),
        }

    # ------------------------------------------------------------------ public

    @property
    def mode_name(self) -> str:
        return self.vehicle.mode_name

    @property
    def custom_mode(self) -> int:
        return self.vehicle.custom_mode

    @property
    def armed(self) -> bool:
        return self.vehicle.armed

    @property
    def t_s(self) -> float:
        """Vehicle time (s) since start."""
        return self.vehicle.t_s

    @property
    def model(self):
        return self.vehicle.model

    @property
    def events(self):
        """(vehicle time, what happened): mode changes, timeouts, reboots (the last 200)."""
        return self.vehicle.events

    @property
    def offboard_lost_at_s(self) -> float | None:
        return self.vehicle.offboard_lost_at_s

    @property
    def aircraft_end(self) -> str | None:
        return self.vehicle.aircraft_end

    def state(self):
        """The true state at the current vehicle time."""
        return self.vehicle.st

    def stats(self) -> dict:
        """Counters (targets accepted/dropped, commands, mission and parameter exchanges, bytes, ...)
        plus time, mode and status."""
        with self._stats_lock:
            out: dict[str, Any] = dict(self._stats)
        mav = self.conn.mav
        out["bytes_received"] = int(getattr(mav, "total_bytes_received", 0))
        out["bytes_sent"] = int(getattr(mav, "total_bytes_sent", 0))
        out["vehicle_time_s"] = self.vehicle.t_s
        out["mode"] = self.vehicle.mode_name
        out["armed"] = self.vehicle.armed
        out["status"] = self.vehicle.aircraft_end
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
        v = self.vehicle
        k0 = v.k
        k_end = None if duration_s is None else k0 + int(round(duration_s * v.rate_hz))
        wall0 = time.monotonic()
        speed = self.speedup
        rate = v.rate_hz
        shim = self._shim
        while True:
            if stop_event is not None and stop_event.is_set():
                return
            if k_end is not None and v.k >= k_end:
                return
            if shim is not None:
                shim.pump()
            self._drain()
            self._tick()
            if math.isinf(speed):
                continue
            target = wall0 + (v.k - k0) / rate / speed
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
                    ready: list[Any] | bool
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

    # ------------------------------------------------------------------ the tick

    def _tick(self) -> None:
        v = self.vehicle
        t = v.k / v.rate_hz
        v.t_s = t
        st = v.st
        if self.truth is not None:
            # boot-clock s, physics s, true position (NED m) and attitude (rad), at this tick
            self.truth.append((t - v.boot_t0, t, st.north_m, st.east_m, st.down_m,
                               st.roll_rad, st.pitch_rad, st.yaw_rad))
        shim = self._shim
        if shim is not None:
            shim.t_vehicle = t
            self._apply_faults(t, st)
        self.streams.send_due(t, st)
        if self.missions.upload is not None:
            self.missions.poll()
        if self.params.queue:
            self.params.pump()
        end = v.advance(t, st)
        if end is not None:
            # what ArduPlane does on a crash: MAV_STATE_EMERGENCY in every HEARTBEAT from now on
            # and a STATUSTEXT once; the last state goes on being streamed
            self._statustext(P.MAV_SEVERITY_EMERGENCY, f"SITL: aircraft lost ({end}) at {v.t_s:.1f} s")
        if shim is not None:
            shim.t_vehicle = v.t_s

    # ------------------------------------------------------------------ parameters

    def _param_table(self) -> ParamTable:
        """The profile's parameters with this vehicle's boot values (see :mod:`uavguide.sitl.params`)."""
        v = self.vehicle
        cruise = v.airspeed_cruise_m_s
        boot: dict[str, float] = {}
        for s in (PX4_PARAMS if self._px4 else ARDUPLANE_PARAMS):
            role = s.role
            if role is None:
                boot[s.name] = self.system_id                          # SYSID_THISMAV / MAV_SYS_ID
            elif role == "roll_limit_deg":
                boot[s.name] = math.degrees(v.roll_limit_rad)
            elif role == "pitch_max_deg":
                boot[s.name] = math.degrees(v.pitch_max_rad)
            elif role == "pitch_min_deg":
                boot[s.name] = math.degrees(v.pitch_min_rad)
            elif role == "airspeed_cruise_m_s":
                boot[s.name] = cruise
            elif role == "airspeed_min_m_s":                          # widened to hold the airframe's
                boot[s.name] = min(s.default, cruise)
            elif role == "airspeed_max_m_s":
                boot[s.name] = max(s.default, cruise)
            elif role == "loiter_radius_m":
                boot[s.name] = LOITER_RADIUS_M
            elif role.startswith("stream:"):
                boot[s.name] = 0
        table = ParamTable(PX4_PARAMS if self._px4 else ARDUPLANE_PARAMS, boot, bytewise=self._px4)
        lo = next(table.values[i] for i, s in enumerate(table.specs) if s.role == "airspeed_min_m_s")
        hi = next(table.values[i] for i, s in enumerate(table.specs) if s.role == "airspeed_max_m_s")
        v.set_airspeeds(min_m_s=lo, max_m_s=hi)
        return table

    def _apply_param(self, role: str, value: float) -> None:
        """A parameter with a role changed (PARAM_SET): the vehicle follows it at once."""
        v = self.vehicle
        if role == "roll_limit_deg":
            v.set_roll_limit(math.radians(value))
        elif role == "pitch_max_deg":
            v.pitch_max_rad = math.radians(value)
        elif role == "pitch_min_deg":
            v.pitch_min_rad = math.radians(value)
        elif role == "airspeed_cruise_m_s":
            v.set_airspeeds(cruise_m_s=value)
        elif role == "airspeed_min_m_s":
            v.set_airspeeds(min_m_s=value)
        elif role == "airspeed_max_m_s":
            v.set_airspeeds(max_m_s=value)
        elif role == "loiter_radius_m":
            v.set_loiter_radius(value)
        elif role == "guided_timeout_s":
            v.guided_timeout_s = float(value)
        elif role == "offboard_loss_timeout_s":
            v.offboard_loss_timeout_s = float(value)
        elif role.startswith("stream:"):
            self.streams.data_stream(int(role[7:]), value, value > 0)

    # ------------------------------------------------------------------ input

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

    def _addressed(self, handler):
        """``handler(msg)`` for messages addressed to us; the others are ignored and counted."""
        def handle(msg):
            if self._for_us(msg):
                handler(msg)
            else:
                self._count("messages_ignored")
        return handle

    def _mission(self, handler):
        """``handler(msg, peer)`` of the mission server for messages addressed to us."""
        def handle(msg):
            if self._for_us(msg):
                handler(msg, (msg.get_srcSystem(), msg.get_srcComponent()))
            else:
                self._count("messages_ignored")
        return handle

    def _handle(self, msg) -> None:
        kind = msg.get_type()
        if kind == "BAD_DATA":
            self._count("bad_data")
            return
        self._count("messages_received")
        handler = self._handlers.get(kind)
        if handler is None:
            self._count("messages_ignored")
        else:
            handler(msg)

    def _on_command_long(self, msg) -> None:
        if self._for_us(msg):
            self._on_command(msg, msg.command, (msg.param1, msg.param2, msg.param3, msg.param4,
                                                msg.param5, msg.param6, msg.param7))
        else:
            self._count("messages_ignored")

    def _on_command_int(self, msg) -> None:
        if self._for_us(msg):
            self._on_command(msg, msg.command, (msg.param1, msg.param2, msg.param3, msg.param4,
                                                float(msg.x), float(msg.y), msg.z))
        else:
            self._count("messages_ignored")

    def _on_set_mode(self, msg) -> None:
        if msg.target_system in (0, self.system_id):
            self._count("commands")
            if msg.base_mode & P.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
                result = self.vehicle.request_mode(int(msg.custom_mode))
            else:
                result = P.MAV_RESULT_UNSUPPORTED
            self._count_result(result)
            self._ack(msg, P.MSG_SET_MODE, result)
        else:
            self._count("messages_ignored")

    def _on_timesync(self, msg) -> None:
        # answer a request (tc1 = 0) with our clock in ns and its ts1 echoed, as autopilots do
        if msg.tc1 == 0:
            self.conn.mav.timesync_send(int(self.vehicle.t_s * 1e9), msg.ts1)

    def _on_request_data_stream(self, msg) -> None:
        sid, rate = int(msg.req_stream_id), int(msg.req_message_rate)
        on = msg.start_stop != 0 and rate > 0
        if self.streams.data_stream(sid, rate, msg.start_stop != 0):
            # ArduPilot records the rate in the channel's SRx_ parameter
            for s in ([k for k in DATA_STREAMS if k != STREAM_ALL] if sid == STREAM_ALL else [sid]):
                self.params.set_quietly(f"stream:{s}", rate if on else 0)

    def _count_result(self, result: int) -> None:
        key = {P.MAV_RESULT_ACCEPTED: "commands_accepted", P.MAV_RESULT_DENIED: "commands_denied",
               P.MAV_RESULT_UNSUPPORTED: "commands_unsupported"}.get(result, "commands_failed")
        self._count(key)

    def _ack(self, msg, command: int, result: int) -> None:
        self.conn.mav.command_ack_send(command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent())
        self._count("messages_sent")

    def _on_command(self, msg, command: int, p) -> None:
        self._count("commands")
        v = self.vehicle
        after = None
        if command == P.MAV_CMD_DO_SET_MODE:
            if not int(p[0]) & P.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
                result = P.MAV_RESULT_UNSUPPORTED
            elif self._px4:
                # PX4: param2 main mode, param3 sub mode; a full custom_mode in param2 is taken too
                full = int(p[1])
                custom = full if full >= 1 << 16 else (int(p[1]) << 16) | (int(p[2]) << 24)
                result = v.request_mode(custom)
            else:
                result = v.request_mode(int(p[1]))
        elif command == P.MAV_CMD_COMPONENT_ARM_DISARM:
            result = v.arm(p[0] > 0.5)
        elif command == P.MAV_CMD_SET_MESSAGE_INTERVAL:
            result = self.streams.set_interval(int(p[0]), p[1])
        elif command == P.MAV_CMD_GET_MESSAGE_INTERVAL:
            mid = int(p[0])
            result = P.MAV_RESULT_ACCEPTED
            after = lambda: self.conn.mav.message_interval_send(mid, self.streams.interval_us(mid))  # noqa: E731
        elif command in (P.MAV_CMD_REQUEST_MESSAGE, P.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES):
            mid = P.MSG_AUTOPILOT_VERSION if command == P.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES else int(p[0])
            if mid in REQUESTABLE:
                result = P.MAV_RESULT_ACCEPTED
                after = lambda: self.streams.send(mid, v.t_s, v.st)  # noqa: E731
            else:
                result = P.MAV_RESULT_FAILED
        elif command == P.MAV_CMD_DO_SET_MISSION_CURRENT:
            seq = p[0]
            ok = math.isfinite(seq) and (int(seq) == -1 or self.missions.set_current(int(seq)))
            result = P.MAV_RESULT_ACCEPTED if ok else P.MAV_RESULT_FAILED
        else:
            result = P.MAV_RESULT_UNSUPPORTED
        self._count_result(result)
        self._ack(msg, command, result)
        if after is not None:
            after()
            self._count("messages_sent")

    # ------------------------------------------------------------------ faults

    def _apply_faults(self, t: float, st) -> None:
        """The scheduled message-level faults of this tick (before the streams go out)."""
        shim = self._shim
        if shim is None:                      # no faults (the shim is made when there are)
            return
        for i, f in enumerate(self.faults):
            kind = f.kind
            if kind == "frozen_attitude":
                self.streams.freeze(i, f.active(t), st)
            elif kind == "reboot":
                if i not in self._fired and f.active(t):
                    self._fired.add(i)
                    self.streams.reset(t)
                    self.vehicle.reboot(t)
                    shim.count(i)
            elif kind == "crash":
                if i not in self._fired and f.active(t):
                    self._fired.add(i)
                    self.vehicle.crash()
                    shim.count(i)
            elif kind == "sign_poison":
                if i not in self._fired and f.active(t) and self._has_peer():
                    self._fired.add(i)
                    self._sign_poison()
                    shim.count(i)
            elif kind == "forged_heartbeat":
                if i in self._fired or not f.active(t) or t < self._forge_next[i] - 1e-9:
                    continue
                nxt = self._forge_next[i] + 1.0                # 1 Hz vehicle time
                self._forge_next[i] = nxt if nxt > t + 1e-9 else t + 1.0
                if f.one_shot:
                    self._fired.add(i)
                if self._forge_heartbeat(i, f):
                    shim.count(i)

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
        buf = self.streams.heartbeat_msg(maker, self._forged_mode[i], bool(f.args["armed"])).pack(maker)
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
        buf = self.streams.heartbeat_msg(maker, self.vehicle.custom_mode, self.vehicle.armed).pack(maker)
        self.conn.write(buf)

    # ------------------------------------------------------------------ output

    def _statustext(self, severity: int, text: str) -> None:
        """A STATUSTEXT to every peer (text cut to the field's 50 characters)."""
        try:
            self.conn.mav.statustext_send(severity, text[:50].encode("ascii", "replace"))
            self._count("messages_sent")
        except OSError:
            pass


def run_sitl(mission_name_or_path, model: str = "jsbsim", listen: str = "udpin:127.0.0.1:14550",
             speedup: float = 1.0, autopilot: str = "ardupilot", duration_s: float | None = None,
             signing_key_file=None, *, initial_mode: str = "LOITER", system_id: int = 1,
             seed: int | None = None, out=None, faults=(), home=None) -> int:
    """The CLI's ``sitl`` command: serve until SIGINT/SIGTERM or ``duration_s`` (vehicle s); returns 0.

    ``faults``: spec strings or :class:`uavguide.sitl.faults.Fault` objects (a bad spec raises
    :class:`uavguide.sitl.faults.FaultSpecError` before anything is opened)."""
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

"""The companion loop: fly a mission's guidance law on a real (or simulated) autopilot over MAVLink.

This module receives, propagates, commands and sends; whether to command is decided by the
pure :class:`uavguide.link.supervisor.Supervisor` (arming, mode, geofence, home, staleness,
the vehicle's emergency) and only carried out here.  :func:`uavguide.flight.fly` starts the
built-in SITL when asked and writes the outputs afterwards.

:class:`Companion` connects to a vehicle, identifies itself as an onboard controller
(MAV_TYPE_ONBOARD_CONTROLLER, MAV_AUTOPILOT_INVALID, component 191, heartbeat 1 Hz),
asks for telemetry (MAV_CMD_SET_MESSAGE_INTERVAL; REQUEST_DATA_STREAM when no
COMMAND_ACK comes within 1 s), and runs the mission's law at ``guidance.rate_hz`` on a
schedule in *vehicle time* (estimated from ``time_boot_ms``, so a sped-up SITL flies the
same flight), sending SET_ATTITUDE_TARGET only while the vehicle is armed and in the
profile's guided mode (ArduPlane GUIDED; PX4 OFFBOARD).

With ``take_control=True`` it asks for that mode (MAV_CMD_DO_SET_MODE; for PX4 after
streaming setpoints for ``PX4_PRESTREAM_S``); otherwise it waits and says why.

Failsafes (:class:`Failsafe`; each one a row on the ``failsafe`` channel and a console line):

* ``TELEMETRY_STALE``: position or attitude older than 0.5 s -> no target is sent (the
  autopilot's own timeout takes over: ArduPlane's 3 s GUIDED attitude timeout, PX4's
  COM_OF_LOSS_T); sending resumes once telemetry is fresh.
* ``TELEMETRY_IMPLAUSIBLE``: the same, when the samples are there but the decoder rejected
  them as implausible (a position jump or drift, a velocity that airspeed and wind cannot
  explain, impossible or frozen attitude; :mod:`uavguide.link.telemetry`).
* ``LINK_LOST``: nothing accepted from the vehicle for ``LINK_LOST_S`` (3 s of vehicle time) -> not in
  control any more.  When the vehicle is heard again the daemon asks for its streams again
  and asks for no mode any more: it resumes only when the vehicle reports armed and in the
  guided mode, which the pilot sets (or left set).  A flight that ends with the link lost
  has the status ``link_lost``; one that lost it and got it back, ``degraded``.
* ``MODE_CHANGED``: the vehicle left the guided mode (or was disarmed) while we were in
  control -> stop at once; the daemon stays passive for the rest of the run (it never
  asks for the mode again and sends no more targets, even if the mode comes back).
* ``GEOFENCE``: the aircraft is farther than ``geofence_radius_m`` from home or outside
  ``geofence_alt_band_m`` -> request the profile's return mode (RTL / AUTO.RTL) and stay passive.
* ``COMMAND_INVALID``: the law produced a non-finite or out-of-limit command (or raised):
  that command is not sent; counted and logged with the reason.
* ``VEHICLE_EMERGENCY``: the vehicle's HEARTBEAT reports ``system_status`` EMERGENCY,
  POWEROFF or FLIGHT_TERMINATION (MAVLink: "lost control over parts or over the whole
  airframe ... in mayday and going down"; ArduPlane reports EMERGENCY once it detects a
  crash, the built-in SITL when its aircraft model ends) -> no target is sent any more and
  the flight ends at once with the status ``vehicle_emergency``: it did not complete.

* ``HOME_MISMATCH``: before the first target, the vehicle's home (HOME_POSITION; or its EKF
  origin, GPS_GLOBAL_ORIGIN) is farther than ``home_limit_m`` (default the geofence radius,
  else ``HOME_LIMIT_DEFAULT_M``) from the mission's, or the vehicle said neither within
  ``HOME_WAIT_S`` -> nothing is flown, status ``home_mismatch``.  With ``home="vehicle"`` the
  mission frame is the vehicle's home instead (a shape, not a place).  Positions: the
  decoder places LOCAL_POSITION_NED by the EKF origin (else the home) in the mission frame,
  and GLOBAL_POSITION_INT about the mission's home (:mod:`uavguide.link.telemetry`); the map
  (``location``) is the vehicle's own GLOBAL_POSITION_INT.

The vehicle's STATUSTEXT messages of severity WARNING or worse are said on the console
(``vehicle says: ...``, the first ``STATUSTEXT_SAY_MAX``, then every 100th) and logged as
``vehicle_text`` events; all of them are in ``mavlink_in``.

Log (``<log_dir>/flight.mcap``, :class:`uavguide.log.mcap_log.McapFlightWriter`, run ``main``;
``t_s`` is *mission time* = vehicle time minus the vehicle time of the first guidance cycle,
0 before it):

* ``state`` (the predicted state the law used, stamped with the time it is predicted for:
  the cycle's ``t_s`` plus its ``lead_s``), ``command`` (the command computed; a
  refused command is logged as the last good one, as in ``uavguide sim``), ``diagnostics``
  (with ``guidance_step_us``) - the schema of ``uavguide sim``, so ``uavguide plot`` and
  :func:`read_flight_log` work;
* ``link``: one row per guidance cycle: ``vehicle_t_s``, ``sent`` (0/1), ``armed``,
  ``custom_mode``, ``pos_age_s``, ``att_age_s``, ``cycle_to_send_us``, ``lead_s``;
* ``mavlink_in``: one row per received message: ``wall_s`` (since start), ``msg_id``,
  ``type``, ``src_system``, ``src_component``, ``accepted`` (0/1), ``reason`` (why ignored,
  or null) and ``fields`` (the message's fields as a JSON object,
  :func:`uavguide.log.mavlink_fields.message_fields`: ``fields.roll`` plots in Foxglove);
* ``mavlink_out``: one row per sent message: ``wall_s``, ``msg_id``, ``type``, ``fields``;
* ``failsafe``: ``reason`` (a :class:`Failsafe` name), ``active`` (1 raised / 0 cleared), ``detail``;
* ``event``: ``kind`` (waiting, mode_request, streams, ...) and ``detail``;
* ``location`` (foxglove.LocationFix) and ``transform`` (foxglove.FrameTransform, the aircraft's
  pose for the 3-D panel) at 5 Hz, ``path_geojson`` and ``scene`` (the planned path, traced
  before the flight) at the first cycle, ``status`` at the end; topics ``/uavguide/main/<channel>``.

Beside it ``<log_dir>/flight.tlog`` (:class:`uavguide.log.tlog.TlogWriter`, the format MAVProxy
writes): every message received and sent, raw bytes (signatures included) with its UTC time in
microseconds; MAVProxy, MAVExplorer and ``mavlogdump.py`` read it.  Both logs stop together
on LOG_FAILED.

Who speaks for the vehicle: the vehicle is the system of the first autopilot HEARTBEAT
from component ``target_component`` (1) - or ``target_system`` when given - and it is
*confirmed* only when it also sends time-stamped telemetry; a system that sends heartbeats
but never answers the stream request within ``CANDIDATE_ANSWER_S`` is passed over for
another that heartbeats.  Once confirmed, a UDP link hears only the address the vehicle's
telemetry comes from (:class:`uavguide.link.connection.SourceFilter`; a udpout link only
its peer from the start) and only that system's autopilot component: a heartbeat from
another component or address cannot change the mode or arming the daemon sees.  After a
vehicle reboot (a new clock, see :mod:`uavguide.link.telemetry`) the daemon asks for
streams again, keeps mission time continuous, and resumes only in the guided mode, as after
a link loss.  When telemetry stops while heartbeats go on, streams are asked for again
every ``STREAM_RETRY_S``.

Status at the end (``summary.json`` ``status``; :data:`uavguide.link.supervisor.STATUS_EXIT` gives the exit code of
``uavguide fly``): ``completed`` (0), ``degraded`` (1: the link was lost and came back, the
vehicle rebooted, telemetry was unusable - stale or implausible - in more than
``DEGRADED_FRACTION`` of the guidance cycles and more than ``DEGRADED_MIN_S`` in all, or,
once in control, the daemon did not command in that much of them), ``link_lost`` (1), ``mode_changed`` (1), ``geofence`` (1),
``vehicle_emergency`` (1), ``home_mismatch`` (1, nothing flown), ``stopped`` (1: Ctrl-C/SIGTERM), ``timeout`` (1: the wall-clock limit), ``no_vehicle``
(1, an error line and no outputs).

Latency: once a second the daemon sends TIMESYNC (tc1 = 0, ts1 = its monotonic clock in
ns); an answer counts only when its ts1 is one the daemon sent (a forged or replayed answer is
``timesync_not_ours``).  The round trip's median over the newest 7 (vehicle seconds) is the
*lead* (``lead="auto"``, at most ``LEAD_MAX_S``); half of it is the one-way latency reported in
``summary.json`` (``link.latency_one_way_s``, ``link.round_trip_ms_p50``, ``link.lead_s``).
The daemon's clock of the vehicle lags the vehicle by the downlink latency (it extrapolates
the newest stamp it received) and a command reaches the vehicle an uplink latency later, so
each cycle's state is propagated one round trip ahead of the cycle
(:func:`uavguide.link.telemetry.propagate_state`: a constant turn, and the climb rate moved
by the pitch rate) - the state the vehicle will be in when the command arrives.  The lead
slews at most ``LEAD_SLEW`` of a cycle per cycle.  ``lead="off"`` or a number of seconds
replace the measurement.  Measured on JSBSim (README, "Link latency"): with 20 % loss and
100 ms each way the seed sinusoid's steady error went from 4.1x the clean run to 0.99x-1.40x
(four runs, mean 1.16x).

Raw MAVLink received is rate-limited in both logs: at most ``RAW_LOG_PER_TYPE_HZ`` messages
per second per message type (bursts of ``RAW_LOG_BURST``; real streams are at most 50 Hz); the
rest are counted (``mavlink_in_unlogged`` in the ``link`` block), so a flood cannot fill the disk.

At the end :func:`uavguide.flight.flight_outputs` writes ``summary.json``
(:func:`uavguide.summary.flight_summary` plus a ``link`` block with :meth:`Companion.stats`)
and the plots of ``uavguide sim`` to ``log_dir``.  ``progress`` (a callable) gets the progress
line about once a second (:mod:`uavguide.link.progress`).
"""

from __future__ import annotations

import collections
import inspect
import json
import math
import os
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, cast

import numpy as np

from uavguide.guidance.base import GuidanceLaw, law_geometry_ned
from uavguide.laws import guidance_meta
from uavguide.link import protocol as P
from uavguide.errors import LogError, UavguideError
from uavguide.link.connection import (LinkError, install_source_filter, open_connection, refused_unsigned_source,
                                      signature_check)
from uavguide.link.supervisor import HOME_LIMIT_DEFAULT_M, Decision, Failsafe, Geofence, Supervisor
from uavguide.link.telemetry import TelemetryDecoder
from uavguide.log.mavlink_fields import message_fields
from uavguide.mission.checks import mission_warnings
from uavguide.types import AttitudeCommand

if TYPE_CHECKING:
    from uavguide.link.connection import SourceFilter
    from uavguide.mission.schema import Mission
    from uavguide.link.progress import ProgressLine
    from uavguide.log.mcap_log import GuardedWriter

DEFAULT_PITCH_OFFSET_RAD = math.radians(2.25)   # trim alpha of the Paparazzi-class airframe
STREAM_ACK_WAIT_S = 1.0
RUN_NAME = "main"
LINK_LOST_S = 3.0            # nothing accepted from the vehicle this long (vehicle s): link lost
CANDIDATE_ANSWER_S = 5.0     # a heartbeating system must send telemetry within this (wall s)
STREAM_RETRY_S = 2.0         # telemetry silent while heartbeats go on: ask again this often (vehicle s)
DEGRADED_FRACTION = 0.01     # share of guidance cycles unusable or uncommanded that makes a flight degraded,
DEGRADED_MIN_S = 1.0         # ... and at least this much of it (vehicle s): a sub-second blip is not
RAW_LOG_PER_TYPE_HZ = 250.0
RAW_LOG_BURST = 500.0
LEAD_MAX_S = 0.5             # the state is never predicted further ahead than this (vehicle s)
LEAD_SLEW = 0.25             # the lead moves by at most this share of a cycle per cycle (state time stays monotonic)

STATUSTEXT_SAY_MAX = 20      # vehicle STATUSTEXTs said on the console (then every 100th): a flood cannot drown it

#: message id -> rate (Hz) asked for with MAV_CMD_SET_MESSAGE_INTERVAL
STREAM_RATES_HZ = {P.MSG_ATTITUDE: 50.0,
                   P.MSG_GLOBAL_POSITION_INT: 20.0,
                   P.MSG_LOCAL_POSITION_NED: 20.0,
                   P.MSG_VFR_HUD: 10.0,
                   P.MSG_WIND: 2.0,               # ardupilotmega
                   P.MSG_HOME_POSITION: 1.0,
                   P.MSG_SYSTEM_TIME: 1.0}        # UNIX and boot time: tells a reboot
#: message id -> name, to tell which asked-for stream has not arrived
STREAM_NAMES = {P.MSG_ATTITUDE: "ATTITUDE", P.MSG_GLOBAL_POSITION_INT: "GLOBAL_POSITION_INT",
                P.MSG_LOCAL_POSITION_NED: "LOCAL_POSITION_NED", P.MSG_VFR_HUD: "VFR_HUD",
                P.MSG_WIND: "WIND", P.MSG_HOME_POSITION: "HOME_POSITION", P.MSG_SYSTEM_TIME: "SYSTEM_TIME"}
WATCH_PERIOD_S = 0.05         # the stream checks run at most this often (wall s), not per message
STREAM_REASKS_MAX = 5        # a stream that never comes (unsupported) is asked for this often, then left
#: MAV_DATA_STREAM id -> rate (Hz) for the REQUEST_DATA_STREAM fallback
#: (POSITION 6, EXTRA1 10 = ATTITUDE, EXTRA2 11 = VFR_HUD, EXTRA3 12 = WIND)
DATA_STREAM_RATES_HZ = {P.MAV_DATA_STREAM_POSITION: 20, P.MAV_DATA_STREAM_EXTRA1: 50, P.MAV_DATA_STREAM_EXTRA2: 10,
                        P.MAV_DATA_STREAM_EXTRA3: 2}


class NoVehicleError(LinkError):
    """No vehicle answered within the connect timeout (status ``no_vehicle``, exit 1)."""


def _pct(xs, q) -> float | None:
    return float(np.percentile(np.asarray(xs, float), q)) if len(xs) else None


def lead_setting(lead: str | float) -> str | float:
    """``"auto"``, ``"off"`` (0.0) or a lead in seconds within [0, LEAD_MAX_S]; else UavguideError."""
    if isinstance(lead, str):
        word = lead.strip().lower()
        if word == "auto":
            return "auto"
        if word == "off":
            return 0.0
        try:
            lead = float(word)
        except ValueError:
            raise UavguideError(f"lead must be auto, off or seconds in [0, {LEAD_MAX_S:g}], got {lead!r}") from None
    value = float(lead)
    if not 0.0 <= value <= LEAD_MAX_S:
        raise UavguideError(f"lead must be auto, off or seconds in [0, {LEAD_MAX_S:g}], got {lead!r}")
    return value


class Companion:
    """The guidance daemon for one mission on one vehicle (see the module docstring).

    ``law``: a :class:`uavguide.guidance.base.GuidanceLaw` (default
    ``uavguide.laws.build_law(mission, pitch_offset_rad, the first initial state)``).  ``limits``: :class:`protocol.CommandLimits`
    (default: the airframe's roll limit, pitch within +-25 deg).  ``console``: where
    status lines go (default print; None for silence).
    """

    def __init__(self, mission: Mission, *, connect: str, profile: str | P.Profile = "ardupilot",
                 log_dir: str | os.PathLike | None = None, take_control: bool = False,
                 signing_key: bytes | None = None, pitch_offset_rad: float = DEFAULT_PITCH_OFFSET_RAD,
                 geofence_radius_m: float | None = None,
                 geofence_alt_band_m: tuple[float, float] | None = None,
                 limits: P.CommandLimits | None = None, law: GuidanceLaw | None = None, connect_timeout_s: float = 30.0,
                 source_system: int = 1, console: Callable[[str], None] | None = print,
                 log_mavlink_in: bool = True,
                 target_system: int | None = None, target_component: int = P.MAV_COMP_ID_AUTOPILOT1,
                 lead: str | float = "auto", home: str | None = None, home_limit_m: float | None = None,
                 baud: int = 57600, progress: Callable[[str], None] | None = None, verbose: bool = False):
        from uavguide.laws import build_law

        if home is None:                 # the mission's own choice (home: vehicle in the file)
            home = "vehicle" if getattr(mission.home, "from_vehicle", False) else "mission"
        if home not in ("mission", "vehicle"):
            raise UavguideError(f"home must be 'mission' or 'vehicle', got {home!r}")

        self.mission = mission
        self.url = connect
        self.profile = P.Profile(profile)
        self.facts = P.PROFILES[self.profile]
        self.take_control = bool(take_control)
        self.signing_key = signing_key
        self.pitch_offset_rad = float(pitch_offset_rad)
        fence = getattr(mission, "geofence", None)      # the mission's, unless given here
        if geofence_radius_m is None and fence is not None:
            geofence_radius_m = fence.radius_m
        if geofence_alt_band_m is None and fence is not None:
            geofence_alt_band_m = (fence.min_altitude_m, fence.max_altitude_m)
        self.geofence_radius_m = geofence_radius_m
        self.geofence_alt_band_m = cast("tuple[float, float] | None",
                                        tuple(geofence_alt_band_m) if geofence_alt_band_m else None)
        self.limits = limits or P.CommandLimits(roll_limit_rad=mission.airframe.roll_limit_rad)
        # the run's planned start: a waypoints path's Dubins-airplane guidance path begins there
        # (without it the law would start at the first waypoint's leg wherever the aircraft is)
        self.law = law if law is not None else build_law(mission, self.pitch_offset_rad,
                                                         next(iter(mission.initial_states_map().values())))
        self.rate_hz = float(mission.guidance.rate_hz)
        self.connect_timeout_s = connect_timeout_s
        self.source_system = source_system
        self.console = console
        self.verbose = bool(verbose)         # say every event, not only those meant for the console
        self.baud = int(baud)
        self.progress = progress             # gets the progress line about once a second
        self._progress_line: ProgressLine | None = None
        self.log_mavlink_in = log_mavlink_in
        self.log_dir = Path(log_dir) if log_dir is not None else None
        h = mission.home
        self.target_system = target_system
        self.target_component = int(target_component)
        #: "mission": the path is where the mission's home says (refused when the vehicle's home
        #: is farther than home_limit_m from it); "vehicle": the path is laid around the vehicle's
        #: own home (HOME_POSITION), for missions that are shapes rather than places
        self.home_mode = home
        self.home_limit_m = float(home_limit_m if home_limit_m is not None else
                                  self.geofence_radius_m if self.geofence_radius_m is not None else
                                  HOME_LIMIT_DEFAULT_M)
        self.supervisor = Supervisor(self.profile, take_control=self.take_control,
                                     mission_home=(h.lat_deg, h.lon_deg, h.alt_msl_m), home_mode=home,
                                     home_limit_m=self.home_limit_m,
                                     geofence=Geofence(self.geofence_radius_m, self.geofence_alt_band_m))
        self.decoder = TelemetryDecoder(target_system, (h.lat_deg, h.lon_deg, h.alt_msl_m) if home == "mission"
                                        else None, vehicle_component=self.target_component)
        self.source_filter: SourceFilter | None = None
        self.fallback_thrust = float(mission.airframe.thrust_trim)
        self.conn: Any = None                       # the pymavlink connection (untyped), once open
        self.writer: GuardedWriter | None = None
        self.tlog: GuardedWriter | None = None       # flight.tlog: every message in and out (MAVProxy format)
        self._path_lines: list[np.ndarray] | None = None    # the planned path for the log's map and 3-D scene
        self.log_failure: str | None = None         # LOG_FAILED reason, once the log broke
        self.wall_s = 0.0                           # wall time of the whole run (s), once it ended
        # counters
        self.msgs_in = 0
        self.msgs_in_by_type: dict[str, int] = {}
        self.msgs_out = 0
        self.msgs_out_by_type: dict[str, int] = {}
        self.commands_sent = 0
        self.commands_refused: dict[str, int] = {}
        self.failsafe_counts: dict[str, int] = {}
        self.cycles = 0
        self.cycles_skipped = 0
        self._cycle_to_send_us: list[float] = []
        self._telemetry_to_send_ms: list[float] = []
        self._cycle_walls: list[float] = []
        self._cycle_vts: list[float] = []
        self.step_us: list[float] = []
        # control state
        self.vehicle_component = P.MAV_COMP_ID_AUTOPILOT1
        self.vehicle_found = False
        self._statustexts = 0           # STATUSTEXTs from the vehicle (WARNING or worse)
        # who the vehicle is, and the link's health
        self._candidate_wall: float | None = None      # wall time a heartbeating system became the candidate
        self._passed_over: list[int] = []              # systems that heartbeat but never answered
        self._last_vehicle_wall: float | None = None   # newest accepted message from the vehicle
        self.link_lost_now = False
        self.link_lost_at_s: list[float] = []          # mission times the link was lost
        self._link_lost_wall: float | None = None
        self._epoch = 0
        self._stream_retry_wall = -math.inf
        self._stream_asked: dict[int, float] = {}      # message id -> wall time it was last asked for
        self._type_wall: dict[str, float] = {}         # message type -> wall time of the newest from the vehicle
        self._stream_reasks = 0
        self._stream_reask_count: dict[int, int] = {}  # message id -> re-asks since it last arrived
        self._watch_wall = -math.inf                   # last time the streams were checked
        self._rtts: list[float] = []                   # newest TIMESYNC round trips (wall s)
        self.latency_s = 0.0                           # one-way link latency estimate (vehicle s)
        self.lead_setting = lead_setting(lead)        # "auto", or a fixed lead (vehicle s)
        self.lead_s = 0.0                              # how far ahead this cycle's state is predicted
        self._timesync_sent: collections.deque = collections.deque(maxlen=16)
        self._lead_max_s = 0.0
        self._stream_retries = 0
        self._cycles_started = 0                       # guidance cycles since the first one
        self._cycles_unusable = 0                      # of those, with stale or implausible telemetry
        self._cycles_in_charge = 0                     # cycles since the first target was sent
        self._cycles_uncommanded = 0                   # of those, without a target sent
        self._last_cycle: tuple[float, float] | None = None   # (wall, mission t) of the newest cycle
        self._raw_tokens: dict[str, list[float]] = {}  # message type -> [tokens, wall]
        self.mavlink_in_unlogged: dict[str, int] = {}
        self._t0_vehicle: float | None = None
        self._last_cmd: AttitudeCommand | None = None
        self._stream_request_wall: float | None = None
        self._stream_acks: dict[int, int] = {}
        self._fallback_streams_sent = False
        self.acks: list[tuple[int, int]] = []
        self._unsigned_refused: dict[tuple[int, int], int] = {}   # (system, component) -> count
        self._signing_warned = False
        self._start_wall = time.monotonic()
        self._boot_perf = time.perf_counter()
        self._attitude_has_thrust_body = False
        self._duration_s = float(mission.sim.duration_s)
        #: optional callable: a reason (str) to stop now, or None (fly() uses it to watch the SITL)
        self.abort_check: Callable[[], str | None] | None = None

    # ---------------------------------------------------------------- the supervisor's state
    @property
    def status(self) -> str:
        return self.supervisor.status

    @status.setter
    def status(self, value: str) -> None:
        self.supervisor.status = value

    @property
    def in_control(self) -> bool:
        return self.supervisor.in_control

    @property
    def passive_reason(self) -> Failsafe | None:
        return self.supervisor.passive_reason

    @property
    def telemetry_failsafe(self) -> Failsafe | None:
        return self.supervisor.telemetry_failsafe

    @property
    def flown(self) -> bool:
        """A guidance cycle ran (the log has a flight in it)."""
        return self._t0_vehicle is not None

    # ---------------------------------------------------------------- console / log helpers
    def _log_failed(self, reason: str) -> None:
        """LOG_FAILED: the log can no longer be written (disk full, permission); guidance goes on.
        Both logs (flight.mcap, flight.tlog) stop: a disk that failed one fails the other."""
        if self.log_failure is not None:
            return
        self.log_failure = reason
        for w in (self.writer, self.tlog):
            if w is not None and w.failed is None:
                w.failed = reason
        self.say(f"LOG_FAILED: {reason}; logging stopped, guidance goes on")

    @property
    def commands_refused_total(self) -> int:
        return sum(self.commands_refused.values())

    def say(self, text: str) -> None:
        if self.console is not None:
            self.console(f"uavguide fly: {text}")

    def _mission_t(self, vt: float | None) -> float:
        if vt is None or self._t0_vehicle is None:
            return 0.0
        return max(0.0, vt - self._t0_vehicle)

    def _now_t(self, wall: float | None = None) -> float:
        return self._mission_t(self.decoder.vehicle_time_at(time.monotonic() if wall is None else wall))

    def _row(self, channel: str, values: dict[str, Any]) -> None:
        if self.writer is not None:
            self.writer.write_row(RUN_NAME, channel, values)

    def _event(self, kind: str, detail: str, say: bool = True) -> None:
        self._row("event", {"t_s": self._now_t(), "kind": kind, "detail": detail})
        if say or self.verbose:
            self.say(detail)

    def _failsafe(self, reason: Failsafe, detail: str, active: bool = True, say: bool = True) -> None:
        if active:
            self.failsafe_counts[reason.value] = self.failsafe_counts.get(reason.value, 0) + 1
        self._row("failsafe", {"t_s": self._now_t(), "reason": reason.value, "active": int(active),
                               "detail": detail})
        if say:
            self.say(f"{'FAILSAFE' if active else 'cleared'} {reason.value}: {detail}")

    def _carry_out(self, d: Decision) -> None:
        """Log and say the supervisor's notices, and send what it asked for (but the target)."""
        for n in d.notices:
            if n.failsafe:
                self._failsafe(Failsafe(n.name), n.detail, active=n.active, say=n.say)
            else:
                self._event(n.name, n.detail, say=n.say)
        if d.request_home:
            for mid in (P.MSG_HOME_POSITION, P.MSG_GPS_GLOBAL_ORIGIN):
                self._command_long(P.MAV_CMD_REQUEST_MESSAGE, mid)
        if d.request_mode:
            self._request_mode(self.facts.guided_custom_mode)
        if d.request_return:
            self._request_mode(self.facts.return_custom_mode)

    # ---------------------------------------------------------------- sending
    def _send(self, msg) -> None:
        self.conn.mav.send(msg)
        self._last_send_perf = time.perf_counter()
        if self.tlog is not None:
            self.tlog.write(msg.get_msgbuf(), time.time())    # the bytes sent, signature and all
        self.msgs_out += 1
        t = msg.get_type()
        self.msgs_out_by_type[t] = self.msgs_out_by_type.get(t, 0) + 1
        if self.writer is not None:
            self.writer.write_row(RUN_NAME, "mavlink_out", {
                "t_s": self._now_t(), "wall_s": time.monotonic() - self._start_wall,
                "msg_id": msg.get_msgId(), "type": t, "fields": message_fields(msg)})

    def _boot_ms(self) -> int:
        return int((time.perf_counter() - self._boot_perf) * 1000) & 0xFFFFFFFF

    def _heartbeat(self) -> None:
        self._send(self.conn.mav.heartbeat_encode(P.MAV_TYPE_ONBOARD_CONTROLLER, P.MAV_AUTOPILOT_INVALID,
                                                  0, 0, P.MAV_STATE_ACTIVE))

    def _command_long(self, command: int, *params: float) -> None:
        p = list(params) + [0.0] * (7 - len(params))
        self._send(self.conn.mav.command_long_encode(self.decoder.vehicle_system_id, self.vehicle_component,
                                                     command, 0, *p))

    def _request_mode(self, custom_mode: int) -> None:
        if self.profile == P.Profile.PX4:
            main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
            self._command_long(P.MAV_CMD_DO_SET_MODE, P.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub)
        else:
            self._command_long(P.MAV_CMD_DO_SET_MODE, P.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, custom_mode)

    def _request_streams(self, only: list[int] | None = None) -> None:
        now = time.monotonic()
        for msg_id, hz in STREAM_RATES_HZ.items():
            if only is None or msg_id in only:
                self._command_long(P.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e6 / hz)
                self._stream_asked[msg_id] = now
        if only is not None:
            return
        # a full request waits for its own COMMAND_ACK (else the REQUEST_DATA_STREAM fallback)
        self._stream_acks.clear()
        self._fallback_streams_sent = False
        self._stream_request_wall = now
        self._event("streams", "asked for telemetry with SET_MESSAGE_INTERVAL", say=False)

    def _request_data_streams(self) -> None:
        for sid, hz in DATA_STREAM_RATES_HZ.items():
            self._send(self.conn.mav.request_data_stream_encode(self.decoder.vehicle_system_id,
                                                                self.vehicle_component, sid, hz, 1))
        self._fallback_streams_sent = True
        self._event("streams", "no COMMAND_ACK to SET_MESSAGE_INTERVAL within 1 s: "
                               "asked with REQUEST_DATA_STREAM")

    def _send_target(self, cmd: AttitudeCommand) -> None:
        tgt = P.encode_attitude_target(cmd, self.profile, self.fallback_thrust)
        kw = {"thrust_body": list(tgt.thrust_body)} if self._attitude_has_thrust_body else {}
        self._send(self.conn.mav.set_attitude_target_encode(
            self._boot_ms(), self.decoder.vehicle_system_id, self.vehicle_component, tgt.type_mask,
            list(tgt.q), tgt.body_roll_rate, tgt.body_pitch_rate, tgt.body_yaw_rate, tgt.thrust, **kw))
        self.commands_sent += 1

    # ---------------------------------------------------------------- receiving
    def _drain(self, limit: int = 500) -> None:
        conn = self.conn
        for _ in range(limit):
            try:
                msg = conn.recv_msg()
            except Exception:          # a parser error on hostile input: counted, keep going
                self.decoder.counters["parse_error"] = self.decoder.counters.get("parse_error", 0) + 1
                continue
            if msg is None:
                return
            self._on_message(msg, time.monotonic())

    def _on_message(self, msg, wall: float) -> None:
        self.msgs_in += 1
        mtype = msg.get_type()
        self.msgs_in_by_type[mtype] = self.msgs_in_by_type.get(mtype, 0) + 1
        dec = self.decoder
        if mtype == "BAD_DATA" and self.signing_key is not None:
            src = refused_unsigned_source(msg)
            if src is not None:
                self._unsigned_refused[src] = self._unsigned_refused.get(src, 0) + 1
        if mtype == "TIMESYNC" and self.vehicle_found and msg.get_srcSystem() == dec.vehicle_system_id \
                and msg.get_srcComponent() == dec.vehicle_component and msg.tc1 != 0:
            accepted, reason = self._on_timesync(msg, wall), None
            if not accepted:                 # counted with the decoder's refusals (messages_ignored)
                reason = "timesync_not_ours"
                dec.counters[reason] = dec.counters.get(reason, 0) + 1
        elif mtype == "STATUSTEXT" and self.vehicle_found and msg.get_srcSystem() == dec.vehicle_system_id \
                and msg.get_srcComponent() == dec.vehicle_component:
            accepted, reason = True, None
            self._on_statustext(msg)
        elif mtype == "COMMAND_ACK" and (self.vehicle_found or self._candidate_wall is not None) \
                and msg.get_srcSystem() == dec.vehicle_system_id \
                and msg.get_srcComponent() == dec.vehicle_component:
            accepted, reason = True, None
            self._last_vehicle_wall = wall
            self.acks.append((msg.command, msg.result))
            if msg.command == P.MAV_CMD_SET_MESSAGE_INTERVAL:
                self._stream_acks[msg.command] = msg.result
            elif msg.command == P.MAV_CMD_DO_SET_MODE and msg.result != P.MAV_RESULT_ACCEPTED:
                self._event("mode_request", f"mode change refused (MAV_RESULT {msg.result})")
        else:
            timed_before = dec.last_timed_wall
            accepted = dec.feed(msg, wall)
            reason = None if accepted else dec.last_reject_reason
            if accepted:
                if mtype == "HEARTBEAT" and self._candidate_wall is None and not self.vehicle_found:
                    self._candidate_vehicle(msg, wall)
                if self._candidate_wall is not None or self.vehicle_found:
                    self._last_vehicle_wall = wall
                    self._type_wall[mtype] = wall
                    if self.link_lost_now:
                        self._link_back(wall)
                if not self.vehicle_found and self._candidate_wall is not None \
                        and dec.last_timed_wall is not None and dec.last_timed_wall != timed_before:
                    self._confirm_vehicle(msg)
        if (self.tlog is None and (not self.log_mavlink_in or self.writer is None)) \
                or not self._raw_log_allowed(mtype, wall):
            return
        if self.tlog is not None and mtype != "BAD_DATA":
            self.tlog.write(msg.get_msgbuf(), time.time())
        if self.log_mavlink_in and self.writer is not None:
            try:
                src_s, src_c, mid = msg.get_srcSystem(), msg.get_srcComponent(), msg.get_msgId()
            except Exception:
                src_s = src_c = mid = -1
            self.writer.write_row(RUN_NAME, "mavlink_in", {
                "t_s": self._now_t(wall), "wall_s": wall - self._start_wall, "msg_id": mid, "type": mtype,
                "src_system": src_s, "src_component": src_c, "accepted": int(bool(accepted)),
                "reason": reason, "fields": message_fields(msg)})

    def _on_statustext(self, msg) -> None:
        """Say the vehicle's warnings and worse on the console (bounded), log them as events."""
        severity = msg.severity if isinstance(msg.severity, int) else 7
        if severity > P.MAV_SEVERITY_WARNING:
            return
        text = msg.text if isinstance(msg.text, str) else bytes(msg.text or b"").decode("ascii", "replace")
        text = "".join(c if c.isprintable() else "?" for c in text.rstrip("\x00"))[:50]
        self._statustexts += 1
        n = self._statustexts
        name = P.MAV_SEVERITY_NAMES[severity] if 0 <= severity < len(P.MAV_SEVERITY_NAMES) else str(severity)
        self._event("vehicle_text", f"vehicle says ({name}): {text}",
                    say=n <= STATUSTEXT_SAY_MAX or n % 100 == 0)

    def _timesync(self) -> None:
        """Ask the vehicle for a TIMESYNC round trip (tc1 = 0, ts1 = our monotonic clock in ns)."""
        ts1 = time.monotonic_ns()
        self._timesync_sent.append(ts1)
        self._send(self.conn.mav.timesync_encode(0, ts1))

    def _on_timesync(self, msg, wall: float) -> bool:
        """A TIMESYNC answer: the round trip gives the one-way latency (half of it, in vehicle time)."""
        if msg.ts1 not in self._timesync_sent:      # not an answer to one of ours (forged, replayed)
            return False
        self._timesync_sent.remove(msg.ts1)          # each request is answered once
        rtt = wall - msg.ts1 / 1e9
        if not 0.0 <= rtt <= 5.0:          # absurd: ignored
            return False
        self._last_vehicle_wall = wall
        self._rtts = (self._rtts + [rtt])[-7:]
        # the median of the newest round trips, half of it one way, in vehicle seconds
        self.latency_s = 0.5 * float(np.median(self._rtts)) * self.decoder.clock_rate
        return True

    def _raw_log_allowed(self, mtype: str, wall: float) -> bool:
        """Token bucket per message type (``RAW_LOG_PER_TYPE_HZ``): a flood is counted, not logged."""
        b = self._raw_tokens.get(mtype)
        if b is None:
            if len(self._raw_tokens) >= 512:        # a flood of made-up types: one shared bucket
                mtype = "<other>"
                b = self._raw_tokens.get(mtype)
            if b is None:
                b = self._raw_tokens[mtype] = [RAW_LOG_BURST, wall]
        b[0] = min(RAW_LOG_BURST, b[0] + (wall - b[1]) * RAW_LOG_PER_TYPE_HZ)
        b[1] = wall
        if b[0] >= 1.0:
            b[0] -= 1.0
            return True
        self.mavlink_in_unlogged[mtype] = self.mavlink_in_unlogged.get(mtype, 0) + 1
        return False

    def _candidate_vehicle(self, msg, wall: float) -> None:
        """The first autopilot heartbeat: ask that system for telemetry; it is the vehicle once it answers."""
        self._candidate_wall = wall
        self.vehicle_component = msg.get_srcComponent()
        sysid = self.decoder.vehicle_system_id
        self.conn.mav.srcSystem = sysid          # a companion shares its vehicle's system id
        self.conn.target_system, self.conn.target_component = sysid, self.vehicle_component
        self._event("vehicle", f"heartbeat from system {sysid} component {self.vehicle_component} "
                               f"({P.enum_name('MAV_AUTOPILOT', msg.autopilot)}, "
                               f"{P.enum_name('MAV_TYPE', msg.type)}), mode "
                               f"{P.mode_name(self.profile, msg.custom_mode)}: asking it for telemetry")
        if msg.autopilot != self.facts.vehicle_autopilot:
            self._event("vehicle", f"warning: autopilot {msg.autopilot} is not the {self.profile.value} "
                                   f"profile's ({self.facts.vehicle_autopilot})")
        self._request_streams()

    def _confirm_vehicle(self, msg) -> None:
        """The candidate sent time-stamped telemetry: it is the vehicle; hear only its address."""
        self.vehicle_found = True
        src = None
        if self.source_filter is not None:
            src = self.source_filter.last_source
            self.source_filter.lock(src)
        where = f" from {src[0]}:{src[1]}" if (src is not None and self.source_filter is not None
                                                and self.source_filter.server) else ""
        others = sorted(s for s in self.decoder.other_autopilots if s != self.decoder.vehicle_system_id)
        also = f" (also heard: system {', '.join(map(str, others))}; --target-system picks another)" if others else ""
        self._event("vehicle", f"flying vehicle system {self.decoder.vehicle_system_id} component "
                               f"{self.vehicle_component}: telemetry arriving{where}{also}")

    def _check_candidate(self, now: float) -> None:
        """A heartbeating system that never answers is passed over for another that heartbeats."""
        dec = self.decoder
        if self.vehicle_found or self._candidate_wall is None or now - self._candidate_wall < CANDIDATE_ANSWER_S:
            return
        others = {s: w for s, w in dec.other_autopilots.items()
                  if now - w < 3.0 and s not in self._passed_over}
        if self.target_system is not None or not others:
            if now - self._stream_retry_wall >= STREAM_RETRY_S:    # maybe it was still booting
                self._stream_retry_wall = now
                self._request_streams()
            return
        silent = dec.vehicle_system_id
        self._passed_over.append(cast(int, silent))      # (a candidate has a system id)
        nxt = max(others, key=lambda s: others[s])
        self._event("vehicle", f"system {silent} sent heartbeats but no telemetry within "
                               f"{CANDIDATE_ANSWER_S:g} s: passing it over for system {nxt}")
        dec.use_system(nxt)
        self._candidate_wall = None

    def _link_lost(self, now: float) -> None:
        self.link_lost_now = True
        self._link_lost_wall = now
        t = self._now_t(now)
        self.link_lost_at_s.append(t)
        was = self.supervisor.on_link_lost()
        if self.source_filter is not None:
            self.source_filter.unlock()
        self._failsafe(Failsafe.LINK_LOST, f"nothing from the vehicle for {LINK_LOST_S:g} s at mission time "
                                           f"{t:.1f} s{': not in control any more' if was else ''}")

    def _link_back(self, wall: float) -> None:
        self.link_lost_now = False
        gap = (wall - (self._link_lost_wall or wall)) * self.decoder.clock_rate + LINK_LOST_S
        self.supervisor.on_link_back()
        if self.source_filter is not None and self.source_filter.server:
            self.source_filter.lock(self.source_filter.last_source)
        self._failsafe(Failsafe.LINK_LOST, f"vehicle heard again after about {gap:.1f} s: asking for its "
                                           f"streams again; resuming only in "
                                           f"{P.mode_name(self.profile, self.facts.guided_custom_mode)}",
                       active=False)
        self._request_streams()

    def _on_new_clock(self, now: float) -> None:
        """The decoder adopted a new vehicle clock (a reboot or a jump): keep mission time continuous."""
        dec = self.decoder
        self._epoch = dec.clock_epoch
        rebooted = dec.counters.get("vehicle_reboot", 0) > 0
        # a rebooted vehicle that has forgotten (for us) where its frame is must be placed again first
        self.supervisor.on_new_clock(home_known=dec.vehicle_home is not None or dec.ekf_origin is not None)
        vt = dec.vehicle_time_at(now)
        if self._t0_vehicle is not None and self._last_cycle is not None and vt is not None:
            w, m = self._last_cycle
            self._t0_vehicle = vt - (m + dec.clock_rate * (now - w))
        self._event("vehicle", f"the vehicle's clock {'restarted (reboot)' if rebooted else 'jumped'} "
                               f"(now {vt:.2f} s): asking for streams again; resuming only in "
                               f"{P.mode_name(self.profile, self.facts.guided_custom_mode)}")
        self._request_streams()

    def _signing_problem(self, min_count: int = 1) -> str | None:
        """Why the vehicle's messages are refused, when signing is the reason (None otherwise)."""
        check = signature_check(self.conn)
        if check is not None and check.bad_signature_by_source:
            (sysid, comp), n = max(check.bad_signature_by_source.items(), key=lambda kv: kv[1])
            if n >= min_count:
                return (f"signed messages from the vehicle (system {sysid} component {comp}, {n} so far) "
                        f"fail the signature check: wrong --signing-key?")
        if self._unsigned_refused:
            (sysid, comp), n = max(self._unsigned_refused.items(), key=lambda kv: kv[1])
            if n >= min_count:
                return (f"unsigned messages from system {sysid} component {comp} ({n} so far) are refused "
                        f"because a signing key is set: is signing set up on the vehicle?")
        return None

    def _check_signing_while_waiting(self) -> None:
        if self._signing_warned or self.vehicle_found or self.signing_key is None:
            return
        why = self._signing_problem(min_count=3)
        if why is not None:
            self._signing_warned = True
            self._event("waiting", why)

    # ---------------------------------------------------------------- the guidance cycle
    def _update_lead(self) -> None:
        """Move the lead toward its target (the measured round trip, or the setting) by at most
        ``LEAD_SLEW`` of a cycle."""
        target: float
        if self.lead_setting == "auto":
            target = 2.0 * self.latency_s if self._rtts else 0.0
        else:
            target = cast(float, self.lead_setting)
        target = min(max(target, 0.0), LEAD_MAX_S)
        step = LEAD_SLEW / self.rate_hz
        self.lead_s += max(-step, min(step, target - self.lead_s))
        self._lead_max_s = max(self._lead_max_s, self.lead_s)

    def _cycle(self, vt: float, wall_start: float, perf_start: float) -> None:
        dec, sup = self.decoder, self.supervisor
        self.cycles += 1
        self._cycle_walls.append(wall_start)
        self._cycle_vts.append(vt)
        armed, guided = bool(dec.armed), sup.in_guided(dec.custom_mode)
        d = sup.begin_cycle(vt, armed=armed, guided=guided, custom_mode=dec.custom_mode,
                            system_status=dec.system_status, vehicle_home=dec.vehicle_home,
                            ekf_origin=dec.ekf_origin)
        self._carry_out(d)
        if d.idle:
            self._idle_link_row(vt, armed)
            return
        self._update_lead()
        raw = dec.state_at(vt, ahead_s=self.lead_s)
        if self._t0_vehicle is not None:
            self._cycles_started += 1
            self._cycles_unusable += raw is None
        pos_age, att_age = dec.ages_s(vt)
        sent = False
        link = {"t_s": 0.0, "vehicle_t_s": vt, "sent": 0, "armed": int(armed),
                "custom_mode": dec.custom_mode if dec.custom_mode is not None else -1,
                "pos_age_s": pos_age, "att_age_s": att_age, "cycle_to_send_us": None,
                "lead_s": self.lead_s}
        d = sup.telemetry(vt, fresh=raw is not None, started=self._t0_vehicle is not None,
                          implausible=dec.last_implausible, pos_age_s=pos_age, att_age_s=att_age)
        if raw is None:
            sup.retry_return(d, dec.custom_mode, time.monotonic())
            self._carry_out(d)
            if self._cycles_in_charge:
                self._cycles_in_charge += 1
                self._cycles_uncommanded += 1
            link["t_s"] = t_link = self._mission_t(vt)
            self._row("link", link)
            self._report_progress(wall_start, t_link, None)
            return
        self._carry_out(d)
        if self._t0_vehicle is None:
            self._t0_vehicle = vt
            self._event("start", f"guidance started at vehicle time {vt:.3f} s")
            self._log_path_geometry(raw)
        t = vt - self._t0_vehicle
        self._last_cycle = (wall_start, t)
        st = raw._replace(t_s=t + self.lead_s)       # the time the state is predicted for
        # the law
        t0 = time.perf_counter_ns()
        problem = None
        try:
            out = self.law.step(st)
            cmd, diag = out.command, tuple(out.diagnostics)
            problem = P.command_problem(cmd, self.limits)
        except Exception as exc:      # a broken law must not stop the daemon
            cmd, diag = None, (math.nan, math.nan, math.nan, math.nan, math.nan, False)
            problem = f"law raised {type(exc).__name__}: {exc}"
        step_us = (time.perf_counter_ns() - t0) / 1000.0
        self.step_us.append(step_us)
        if problem is not None:
            self.commands_refused[problem.split(" ")[0]] = self.commands_refused.get(problem.split(" ")[0], 0) + 1
            n = sum(self.commands_refused.values())
            self._failsafe(Failsafe.COMMAND_INVALID, f"not sent: {problem}", say=n <= 3 or n % 100 == 0)
            logged = self._last_cmd if self._last_cmd is not None else AttitudeCommand(
                t, 0.0, 0.0, 0.0, None, st.airspeed_m_s, 0.0)
            logged = logged._replace(t_s=t)
        else:
            assert cmd is not None                   # (no problem: the law gave a command)
            logged = cmd._replace(t_s=t)
            self._last_cmd = logged
        # decide whether to send
        d = sup.decide(vt, time.monotonic(), north_m=st.north_m, east_m=st.east_m, altitude_m=st.altitude_m,
                       command_ok=problem is None, armed=dec.armed, guided=guided, custom_mode=dec.custom_mode)
        if d.send:
            assert cmd is not None                   # (the supervisor sends only a valid command)
            self._send_target(cmd)
            sent = True
        self._carry_out(d)
        if sent or self._cycles_in_charge:
            self._cycles_in_charge += 1
            self._cycles_uncommanded += not sent
        if sent:
            c2s = (self._last_send_perf - perf_start) * 1e6
            self._cycle_to_send_us.append(c2s)
            link["cycle_to_send_us"] = c2s
            link["sent"] = 1
            att = dec.attitude
            if att is not None:
                self._telemetry_to_send_ms.append((time.monotonic() - att.wall_s) * 1e3)
        link["t_s"] = t
        self._row("state", st._asdict())
        self._row("command", logged._asdict())
        self._row("diagnostics", {"t_s": t, **dict(zip(("tracking_error", "desired_course_rad",
                                                        "course_rate_cmd_rad_s", "heading_rate_cmd_rad_s",
                                                        "course_error_rad", "singular"), diag)),
                                  "guidance_step_us": step_us})
        self._row("link", link)
        self._report_progress(wall_start, t, st)
        if self.cycles % 12 == 0 and self.writer is not None:
            # the map: the vehicle's own GLOBAL_POSITION_INT; without one, the state placed at home
            geo = dec.global_geodetic
            if geo is not None:
                lat, lon, alt = geo
            else:
                from uavguide.geometry.geodesy import ned_to_geodetic

                h = self._frame_home()
                lat, lon, alt = (float(v) for v in ned_to_geodetic(st.north_m, st.east_m, st.down_m, *h))
            self.writer.write_location(RUN_NAME, t, float(lat), float(lon), float(alt))
            self.writer.write_pose(RUN_NAME, st.t_s, st.north_m, st.east_m, st.down_m,
                                   st.roll_rad, st.pitch_rad, st.yaw_rad)

    def _plan_path_geometry(self) -> None:
        """The planned path's polylines for the map and the 3-D scene, traced before the flight
        (tracing an implicit curve takes up to a few hundred ms: never in the 60 Hz loop)."""
        from uavguide.log.foxglove import path_polylines_ned

        start = next(iter(self.mission.initial_states_map().values()))
        try:
            self._path_lines = path_polylines_ned(self.mission.path_spec(), law_geometry_ned(self.law),
                                                  center_ne_m=(start.north_m, start.east_m))
        except (UavguideError, ValueError, ArithmeticError) as exc:     # a picture, never a reason to stop
            self._event("log", f"the planned path is not in the log's map: {exc}", say=False)

    def _log_path_geometry(self, st) -> None:
        """The planned path on the map and in the 3-D scene (once, at the first cycle, placed
        about the frame's home as it is then)."""
        if self.writer is not None and self._path_lines is not None:
            self.writer.write_path_geometry(RUN_NAME, self._path_lines, self._frame_home(), t_s=0.0)

    def _report_progress(self, wall: float, t: float, st) -> None:
        """The progress line, about once a second (when someone reads it)."""
        pl, progress = self._progress_line, self.progress
        if pl is None or progress is None or not pl.due(wall):      # (a progress line has a reader)
            return
        sup, dec = self.supervisor, self.decoder
        xt = pl.cross_track_m(st.t_s, st.north_m, st.east_m, st.down_m) if st is not None else None
        failsafe = sup.telemetry_failsafe or sup.passive_reason
        if self.link_lost_now:
            failsafe = Failsafe.LINK_LOST
        progress(pl.line(t_s=t, duration_s=self._duration_s, mode=sup.mode_name(dec.custom_mode),
                         cross_track_m=xt, failsafe=failsafe.value if failsafe is not None else None,
                         sent=self.commands_sent, in_control=sup.in_control))

    def _idle_link_row(self, vt: float, armed: bool) -> None:
        """The ``link`` row of a cycle that ended before the telemetry was read (nothing sent)."""
        dec = self.decoder
        self._row("link", {"t_s": self._mission_t(vt), "vehicle_t_s": vt, "sent": 0, "armed": int(armed),
                           "custom_mode": dec.custom_mode if dec.custom_mode is not None else -1,
                           "pos_age_s": math.nan, "att_age_s": math.nan, "cycle_to_send_us": None,
                           "lead_s": self.lead_s})

    def _frame_home(self) -> tuple[float, float, float]:
        """(lat, lon, alt MSL) of the mission frame's origin: the mission's home, or with
        ``home="vehicle"`` the vehicle's (the mission's until the vehicle has said it)."""
        h = self.mission.home
        if self.home_mode == "vehicle" and self.decoder.vehicle_home is not None:
            return self.decoder.vehicle_home
        return (h.lat_deg, h.lon_deg, h.alt_msl_m)

    # ---------------------------------------------------------------- running
    def _open(self) -> None:
        self.conn = open_connection(self.url, source_system=self.source_system,
                                    source_component=P.MAV_COMP_ID_ONBOARD_COMPUTER,
                                    signing_key=self.signing_key, baud=self.baud)
        if self.progress is not None:
            from uavguide.link.progress import ProgressLine

            from uavguide.laws.npfg import path_query_for

            try:
                query = path_query_for(self.mission, next(iter(self.mission.initial_states_map().values())))
            except (UavguideError, ValueError, ArithmeticError) as exc:
                self._event("progress", f"no cross-track figure on the progress line: {exc}", say=False)
                query = None
            self._progress_line = ProgressLine(query)
        self.source_filter = install_source_filter(self.conn)
        try:
            sig = inspect.signature(self.conn.mav.set_attitude_target_encode)
            self._attitude_has_thrust_body = "thrust_body" in sig.parameters
        except (TypeError, ValueError):
            pass
        if self.log_dir is not None:
            from uavguide.log.mcap_log import GuardedWriter, McapFlightWriter
            from uavguide.log.tlog import TlogWriter

            try:
                self.log_dir.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise UavguideError(f"--log {self.log_dir}: cannot create the log folder: {exc}") from None
            # a failing disk never stops guidance: LOG_FAILED is said once, logging stops
            try:
                self.writer = GuardedWriter(McapFlightWriter(self.log_dir / "flight.mcap",
                                                             start_unix_ns=time.time_ns()), self._log_failed)
                self.tlog = GuardedWriter(TlogWriter(self.log_dir / "flight.tlog"), self._log_failed)
            except (OSError, LogError) as exc:
                raise UavguideError(f"--log {self.log_dir}: cannot write the log: {exc}") from None
            self.writer.write_meta(self._meta(), self.mission.path_spec())
            self._plan_path_geometry()
        self._event("waiting", f"waiting for a heartbeat on {self.url} (up to {self.connect_timeout_s:g} s)")

    def _meta(self) -> dict[str, Any]:
        from uavguide import __version__

        m = self.mission
        return {
            "mission": m.name, "law": m.guidance.law, "model": f"mavlink:{self.profile.value}",
            "uavguide_version": __version__, "guidance_rate_hz": m.guidance.rate_hz,
            "physics_rate_hz": None, "duration_s": self._duration_s, "seed": m.sim.seed,
            "wind_ned_m_s": list(m.wind.ned_m_s), "steady_after_s": m.steady_after_for(self._duration_s),
            "home": {"lat_deg": m.home.lat_deg, "lon_deg": m.home.lon_deg, "alt_msl_m": m.home.alt_msl_m},
            "limits": {"roll_limit_rad": self.limits.roll_limit_rad,
                       "pitch_min_rad": self.limits.pitch_min_rad, "pitch_max_rad": self.limits.pitch_max_rad,
                       "flight_path_limit_rad": m.airframe.flight_path_limit_rad},
            "guidance": guidance_meta(m),          # the law's model: every gain, defaults filled in
            "link": {"url": self.url, "profile": self.profile.value, "take_control": self.take_control,
                     "signed": self.signing_key is not None, "pitch_offset_rad": self.pitch_offset_rad,
                     "geofence_radius_m": self.geofence_radius_m,
                     "geofence_alt_band_m": list(self.geofence_alt_band_m) if self.geofence_alt_band_m else None},
            "mission_spec": m.to_dict(),
            "warnings": [w._asdict() for w in mission_warnings(m)],
        } | ({"geometry_ned_m": {"main": geometry}} if (geometry := law_geometry_ned(self.law)) else {})

    def run(self, stop_event: threading.Event | None = None, duration_s: float | None = None,
            wall_timeout_s: float | None = None) -> str:
        """Fly until ``stop_event`` is set, ``duration_s`` of vehicle time have passed since the
        first guidance cycle (default: the mission's ``sim.duration_s``; pass ``math.inf`` to
        fly until stopped), or ``wall_timeout_s`` of wall time.  Returns the status it ended
        with; :func:`uavguide.flight.flight_outputs` writes the summary and plots."""
        stop_event = stop_event or threading.Event()
        self._duration_s = float(duration_s) if duration_s is not None else float(self.mission.sim.duration_s)
        self._open()
        import gc

        gc.collect()
        gc.freeze()      # long-lived objects out of the collector's way: shorter pauses in the 60 Hz loop
        try:
            self._loop(stop_event, wall_timeout_s)
        finally:
            gc.unfreeze()
            self._finish()
        return self.status

    def _loop(self, stop: threading.Event, wall_timeout_s: float | None) -> None:
        dec = self.decoder
        dt = 1.0 / self.rate_hz
        start = time.monotonic()
        deadline = start + wall_timeout_s if wall_timeout_s is not None else math.inf
        next_hb = start
        next_flush = start + 1.0
        next_vt: float | None = None
        found_deadline = start + self.connect_timeout_s
        while not stop.is_set():
            now = time.monotonic()
            if now >= deadline:
                self.status = "timeout" if self.status == "completed" else self.status
                self._event("stop", "wall-clock timeout")
                return
            if self.abort_check is not None:
                why = self.abort_check()
                if why:
                    if not self.link_lost_now:
                        self._link_lost(now)
                    self._event("stop", why)
                    return
            if now >= next_hb:
                self._heartbeat()
                if self.vehicle_found:
                    self._timesync()     # at the heartbeat's 1 Hz: the link's round trip
                next_hb += 1.0
                if next_hb < now:
                    next_hb = now + 1.0
            if now >= next_flush and self.writer is not None:
                self.writer.flush()
                if self.tlog is not None:
                    self.tlog.flush()
                next_flush = now + 1.0
            if not self.vehicle_found and now >= found_deadline:
                self.status = "no_vehicle"
                if self._candidate_wall is not None or self._passed_over:
                    tried = sorted(set(self._passed_over + [dec.vehicle_system_id or 0]) - {0})
                    why = (f"no telemetry within {self.connect_timeout_s:g} s on {self.url}: heartbeats from "
                           f"system {', '.join(map(str, tried))} but no answer to the stream requests")
                else:
                    why = f"no vehicle heartbeat within {self.connect_timeout_s:g} s on {self.url}"
                signing = self._signing_problem() if self.signing_key is not None else None
                if signing is not None:
                    why = f"{why}: {signing}"
                self._event("stop", why, say=False)     # the exception says it (the CLI: one error line)
                raise NoVehicleError(why)
            if (self._stream_request_wall is not None and not self._stream_acks
                    and not self._fallback_streams_sent and now - self._stream_request_wall >= STREAM_ACK_WAIT_S):
                self._request_data_streams()
            # wait for the next cycle instant (in vehicle time) or the next message
            wait = min(next_hb, next_flush) - now
            if next_vt is not None:
                w = dec.wall_time_of(next_vt)
                wait = min(wait, (w - now) if w is not None else 0.02)
            else:
                wait = min(wait, 0.02)
            if wait > 0.0005:
                self.conn.select(min(wait, 0.05))
            self._drain()
            now = time.monotonic()
            if not self.vehicle_found:
                self._check_signing_while_waiting()
                self._check_candidate(now)
            if dec.vehicle_time_s is None or not self.vehicle_found:
                continue
            self._watch_link(now)
            if dec.clock_epoch != self._epoch:
                self._on_new_clock(now)
                next_vt = None
            if next_vt is None:
                vt_now = cast(float, dec.vehicle_time_at(time.monotonic()))   # (vehicle time known)
                next_vt = math.ceil(vt_now * self.rate_hz) / self.rate_hz
                continue
            perf_start = time.perf_counter()
            wall = time.monotonic()
            vt_now = cast(float, dec.vehicle_time_at(wall))
            if vt_now + 1e-6 < next_vt:
                continue
            if vt_now - next_vt > 5 * dt:        # fell behind (stall, or the vehicle outruns us): skip ahead
                skipped = int((vt_now - next_vt) / dt)
                self.cycles_skipped += skipped
                next_vt += skipped * dt
            self._cycle(next_vt, wall, perf_start)
            if self.supervisor.end_now:
                self._event("stop", f"flight ended: {cast(Failsafe, self.passive_reason).value}", say=False)
                return
            next_vt += dt
            if self._t0_vehicle is not None and next_vt - self._t0_vehicle > self._duration_s + 1e-9:
                self._event("stop", f"flew {self._duration_s:g} s", say=False)
                return
        self.status = "stopped" if self.status == "completed" else self.status
        self._event("stop", "stop requested")

    def _watch_link(self, now: float) -> None:
        """Link loss, and telemetry that stopped while heartbeats go on (a reboot, a lost request)."""
        dec = self.decoder
        last = self._last_vehicle_wall
        # in vehicle time (the wall time scaled by the measured clock rate), like every other timeout
        if not self.link_lost_now and last is not None and (now - last) * dec.clock_rate >= LINK_LOST_S:
            self._link_lost(now)
            return
        if self.link_lost_now or now - self._watch_wall < WATCH_PERIOD_S:
            return
        self._watch_wall = now          # the stream checks below: 20 times a second is plenty
        # a stream asked for that has not arrived (the request or its ACK lost on a lossy link)
        rate = dec.clock_rate           # retries in vehicle time, like the vehicle's own timeouts
        missing = []
        for mid, hz in STREAM_RATES_HZ.items():
            seen = self._type_wall.get(STREAM_NAMES[mid], -math.inf)
            asked = self._stream_asked.get(mid, -math.inf)
            if seen > asked:
                self._stream_reask_count.pop(mid, None)     # it came: a later loss may be asked for again
            if (now - max(seen, asked)) * rate >= max(STREAM_RETRY_S, 3.0 / hz) \
                    and self._stream_reask_count.get(mid, 0) < STREAM_REASKS_MAX:
                self._stream_reask_count[mid] = self._stream_reask_count.get(mid, 0) + 1
                missing.append(mid)
        if missing:
            self._stream_reasks += 1
            self._event("streams", f"asking again for {', '.join(STREAM_NAMES[m] for m in missing)} "
                                   f"(not arriving)", say=self._stream_reasks <= 3)
            self._request_streams(only=missing)
        timed = dec.last_timed_wall
        if (timed is None or (now - timed) * rate >= STREAM_RETRY_S) \
                and (now - self._stream_retry_wall) * rate >= STREAM_RETRY_S:
            self._stream_retry_wall = now
            self._stream_retries += 1
            self._event("streams", "telemetry stopped while the vehicle's heartbeats go on: asking for it again",
                        say=self._stream_retries <= 3)
            self._request_streams()

    def unusable_fraction(self) -> float:
        """Share of the guidance cycles since the first one whose telemetry was stale or implausible."""
        return self._cycles_unusable / self._cycles_started if self._cycles_started else 0.0

    def uncommanded_fraction(self) -> float:
        """Share of the guidance cycles since the first target was sent in which none was sent."""
        return self._cycles_uncommanded / self._cycles_in_charge if self._cycles_in_charge else 0.0

    def degraded_reasons(self) -> list[str]:
        """Why a flight that ran its course is ``degraded`` (empty: it is not)."""
        why = []
        if self.link_lost_at_s:
            why.append(f"link lost at {', '.join(f'{t:.1f}' for t in self.link_lost_at_s)} s")
        if self.decoder.counters.get("vehicle_reboot", 0):
            why.append(f"vehicle rebooted {self.decoder.counters['vehicle_reboot']} time(s)")
        dt = 1.0 / self.rate_hz
        if self.unusable_fraction() > DEGRADED_FRACTION and self._cycles_unusable * dt > DEGRADED_MIN_S:
            why.append(f"telemetry unusable in {100 * self.unusable_fraction():.1f} % of the cycles "
                       f"({self._cycles_unusable * dt:.1f} s)")
        if self.uncommanded_fraction() > DEGRADED_FRACTION and self._cycles_uncommanded * dt > DEGRADED_MIN_S:
            why.append(f"no target sent in {100 * self.uncommanded_fraction():.1f} % of the cycles in control "
                       f"({self._cycles_uncommanded * dt:.1f} s)")
        return why

    def _final_status(self) -> str:
        if self.link_lost_now and self.status not in ("no_vehicle",):
            return "link_lost"
        if self.status == "completed" and self.degraded_reasons():
            return "degraded"
        return self.status

    def stats(self) -> dict[str, Any]:
        """Counters and timing figures of the run so far (JSON-able)."""
        walls, vts = np.asarray(self._cycle_walls), np.asarray(self._cycle_vts)
        jitter: list[float] | np.ndarray = []
        if len(walls) > 2:
            dw, dv = np.diff(walls), np.diff(vts)
            rate = self.decoder.clock_rate
            jitter = np.abs(dw - dv / rate) * 1e3
        sig = getattr(self.conn.mav, "signing", None) if self.conn is not None else None
        check = signature_check(self.conn) if self.conn is not None else None
        ignored = {k: v for k, v in self.decoder.counters.items() if k != "accepted"}
        return {
            "messages_in": self.msgs_in, "messages_in_by_type": dict(self.msgs_in_by_type),
            "messages_accepted": self.decoder.counters.get("accepted", 0),
            "messages_ignored": ignored, "messages_out": self.msgs_out,
            "messages_out_by_type": dict(self.msgs_out_by_type),
            "commands_sent": self.commands_sent, "commands_refused": sum(self.commands_refused.values()),
            "commands_refused_by_reason": dict(self.commands_refused),
            "failsafes": dict(self.failsafe_counts), "cycles": self.cycles, "cycles_skipped": self.cycles_skipped,
            "mode_requests": self.supervisor.mode_requests,
            "return_mode_requests": self.supervisor.return_requests,
            "cycle_to_send_us_p50": _pct(self._cycle_to_send_us, 50),
            "cycle_to_send_us_p99": _pct(self._cycle_to_send_us, 99),
            "telemetry_to_send_ms_p50": _pct(self._telemetry_to_send_ms, 50),
            "telemetry_to_send_ms_p99": _pct(self._telemetry_to_send_ms, 99),
            "cycle_jitter_ms_p99": _pct(jitter, 99),
            "latency_one_way_s": self.latency_s,
            "lead_s": self.lead_s, "lead_max_s": self._lead_max_s,
            "lead_setting": self.lead_setting,
            "round_trip_ms_p50": _pct([r * 1e3 for r in self._rtts], 50),
            "vehicle_clock_rate": self.decoder.clock_rate,
            "signing": None if sig is None or sig.secret_key is None else {
                "good": sig.goodsig_count, "bad": sig.badsig_count, "unsigned": sig.unsigned_count,
                "rejected": sig.reject_count,
                "rejected_by_reason": dict(check.rejects) if check is not None else {},
                "unsigned_refused": sum(self._unsigned_refused.values())},
            "status": self.status,
            "log_failed": self.log_failure,
            "link_lost_at_s": list(self.link_lost_at_s),
            "telemetry_unusable_fraction": self.unusable_fraction(),
            "uncommanded_fraction": self.uncommanded_fraction(),
            "degraded_reasons": self.degraded_reasons(),
            "degraded_fraction": DEGRADED_FRACTION,
            "vehicle_reboots": self.decoder.counters.get("vehicle_reboot", 0),
            "vehicle_clock_jumps": self.decoder.counters.get("vehicle_clock_jump", 0),
            "implausible_samples": self.decoder.implausible_count,
            "passed_over_systems": list(self._passed_over),
            "other_source_dropped": self.source_filter.dropped if self.source_filter is not None else 0,
            "other_source_dropped_by_address": dict(self.source_filter.dropped_by_source)
            if self.source_filter is not None else {},
            "mavlink_in_unlogged": dict(self.mavlink_in_unlogged),
        }

    def _finish(self) -> None:
        t_end = self._now_t()
        self.status = self._final_status()
        if self.status == "link_lost":
            self._event("stop", f"ended with the link lost (lost at mission time "
                                f"{self.link_lost_at_s[-1] if self.link_lost_at_s else t_end:.1f} s)")
        elif self.status == "degraded":
            self._event("stop", f"degraded: {'; '.join(self.degraded_reasons())}")
        if self.writer is not None:
            try:
                self._row("link_stats", {"t_s": t_end, "stats": json.dumps(self.stats(), default=str)})
                self.writer.write_status(RUN_NAME, self.status, t_end)
            finally:
                self.writer.close()
        if self.tlog is not None:
            self.tlog.close()
        if self.conn is not None:
            try:
                self.conn.close()
            except Exception:
                pass
        self.wall_s = time.monotonic() - self._start_wall

"""The companion's supervisor: whether to command, decided from what the vehicle says.

Pure: no sockets, no clock, no log.  The companion loop (:mod:`uavguide.link.companion`)
hands it, once per guidance cycle, what it knows (vehicle time, wall time, arming, mode,
system status, home and origin, whether the telemetry is fresh, the predicted state, whether
the law's command is valid) and carries out what it returns: a :class:`Decision` (send the
target or not; ask for the guided or the return mode; ask for the home) and the
:class:`Notice` lines to log and say.  Every reason not to command is one of the
:class:`Failsafe` names, and the status the flight ends with is the supervisor's
``status``.  The rules (the companion module's docstring has the whole story):

* ``VEHICLE_EMERGENCY``: HEARTBEAT system_status EMERGENCY / POWEROFF / FLIGHT_TERMINATION
  -> the flight ends now.
* ``HOME_MISMATCH``: before the first target, the vehicle's home (or EKF origin) farther
  than ``home_limit_m`` from the mission's, or neither known within ``HOME_WAIT_S``
  (vehicle s) -> nothing is flown.  ``home_mode="vehicle"``: the path is laid around the
  vehicle's home instead (HOME_POSITION needed).
* ``MODE_CHANGED``: in control, then disarmed or out of the guided mode -> passive for good.
* ``TELEMETRY_STALE`` / ``TELEMETRY_IMPLAUSIBLE``: no fresh state (implausible when the
  decoder rejected a sample within the last vehicle second) -> no target this cycle.
* ``GEOFENCE``: the state farther than ``geofence_radius_m`` from home or outside the
  altitude band -> ask for the return mode (again every ``MODE_RETRY_S``, at most 10
  times) and stay passive.
* Otherwise a valid command is sent when armed and in the guided mode; with
  ``take_control`` the guided mode is asked for (PX4: after ``PX4_PRESTREAM_S`` of
  streamed setpoints); after a link loss or a reboot only the pilot's choice of the guided
  mode resumes control.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

from uavguide.geometry.geodesy import geodetic_to_ned
from uavguide.link import protocol as P

PX4_PRESTREAM_S = 0.5          # setpoints streamed before asking for OFFBOARD (vehicle s)
MODE_RETRY_S = 1.0             # a mode request is repeated this often (wall s)
RETURN_REQUESTS_MAX = 10       # the return mode is asked for at most this often (then the pilot's)
HOME_WAIT_S = 10.0             # vehicle s after the first cycle: no home or origin by then -> HOME_MISMATCH
HOME_LIMIT_DEFAULT_M = 1000.0  # the mission's home this far from the vehicle's (no geofence radius): refuse
IMPLAUSIBLE_RECENT_S = 1.0     # a rejected sample this recent (vehicle s) makes stale telemetry "implausible"

#: end status -> exit code of ``uavguide fly``
STATUS_EXIT = {"completed": 0, "degraded": 1, "link_lost": 1, "mode_changed": 1, "geofence": 1,
               "vehicle_emergency": 1, "home_mismatch": 1, "stopped": 1, "timeout": 1, "no_vehicle": 1}


class Failsafe(str, Enum):
    TELEMETRY_STALE = "TELEMETRY_STALE"
    TELEMETRY_IMPLAUSIBLE = "TELEMETRY_IMPLAUSIBLE"
    LINK_LOST = "LINK_LOST"
    MODE_CHANGED = "MODE_CHANGED"
    GEOFENCE = "GEOFENCE"
    COMMAND_INVALID = "COMMAND_INVALID"
    VEHICLE_EMERGENCY = "VEHICLE_EMERGENCY"
    HOME_MISMATCH = "HOME_MISMATCH"


@dataclass(frozen=True)
class Notice:
    """A line for the log (and the console when ``say``): a failsafe raised (``active``) or
    cleared, or an event of kind ``name`` (waiting, control, mode_request, home)."""
    name: str
    detail: str
    failsafe: bool = False
    active: bool = True
    say: bool = True


@dataclass
class Decision:
    """What the companion does this cycle."""
    notices: list[Notice] = field(default_factory=list)
    idle: bool = False            # the cycle ends here (no state read, nothing sent)
    request_home: bool = False    # ask for HOME_POSITION and GPS_GLOBAL_ORIGIN
    send: bool = False            # send this cycle's target
    request_mode: bool = False    # ask for the guided mode
    request_return: bool = False  # ask for the return mode

    def failsafe(self, reason: Failsafe, detail: str, active: bool = True, say: bool = True) -> None:
        self.notices.append(Notice(reason.value, detail, failsafe=True, active=active, say=say))

    def event(self, kind: str, detail: str, say: bool = True) -> None:
        self.notices.append(Notice(kind, detail, say=say))


@dataclass(frozen=True)
class Geofence:
    radius_m: float | None = None                       # horizontal distance from home
    alt_band_m: tuple[float, float] | None = None       # (min, max) altitude above home

    def problem(self, north_m: float, east_m: float, altitude_m: float) -> str | None:
        if self.radius_m is not None:
            d = math.hypot(north_m, east_m)
            if d > self.radius_m:
                return f"{d:.0f} m from home, beyond the {self.radius_m:g} m geofence"
        band = self.alt_band_m
        if band is not None and not (band[0] <= altitude_m <= band[1]):
            return f"altitude {altitude_m:.1f} m outside the band [{band[0]:g}, {band[1]:g}] m"
        return None


class Supervisor:
    """The decisions of one flight (see the module docstring).  ``mission_home``: (lat, lon,
    alt MSL) of the mission's frame; ``home_mode``: "mission" or "vehicle"."""

    def __init__(self, profile: P.Profile, *, take_control: bool, mission_home: tuple[float, float, float],
                 home_mode: str = "mission", home_limit_m: float = HOME_LIMIT_DEFAULT_M,
                 geofence: Geofence = Geofence()):
        if home_mode not in ("mission", "vehicle"):
            raise ValueError(f"home_mode must be 'mission' or 'vehicle', got {home_mode!r}")
        self.profile = P.Profile(profile)
        self.facts = P.PROFILES[self.profile]
        self.take_control = bool(take_control)
        self.mission_home = tuple(float(v) for v in mission_home)
        self.home_mode = home_mode
        self.home_limit_m = float(home_limit_m)
        self.geofence = geofence
        self.status = "completed"
        self.in_control = False                   # armed + guided + we have sent targets
        self.passive_reason: Failsafe | None = None   # MODE_CHANGED/GEOFENCE/...: never command again
        self.end_now = False                      # VEHICLE_EMERGENCY, HOME_MISMATCH: the flight ends
        self.telemetry_failsafe: Failsafe | None = None
        self.home_ok = False
        self.resume_by_pilot_only = False         # after a link loss or reboot: ask for no mode
        self.mode_requests = 0
        self.return_requests = 0
        self._home_asked_vt: float | None = None
        self._waiting: str | None = None
        self._mode_request_wall = -math.inf
        self._return_request_wall = -math.inf
        self._prestream_start_vt: float | None = None

    # ------------------------------------------------------------------ names
    def mode_name(self, custom_mode: int | None) -> str:
        return P.mode_name(self.profile, custom_mode)

    def in_guided(self, custom_mode: int | None) -> bool:
        if custom_mode is None:
            return False
        if self.profile == P.Profile.PX4:
            return (custom_mode >> 16) & 0xFF == (self.facts.guided_custom_mode >> 16) & 0xFF
        return custom_mode == self.facts.guided_custom_mode

    def _in_return(self, custom_mode: int | None) -> bool:
        return custom_mode is not None and (
            custom_mode == self.facts.return_custom_mode
            or (self.profile == P.Profile.PX4 and P.px4_mode_name(custom_mode) == "AUTO.RTL"))

    def _wait(self, d: Decision, why: str) -> None:
        if why != self._waiting:
            self._waiting = why
            d.event("waiting", f"not commanding: {why}")

    # ------------------------------------------------------------------ link events
    def on_link_lost(self) -> bool:
        """The link is lost: not in control any more.  Returns whether it was."""
        was, self.in_control = self.in_control, False
        return was

    def on_link_back(self) -> None:
        self.resume_by_pilot_only = True

    def on_new_clock(self, home_known: bool) -> None:
        """The vehicle rebooted (or its clock jumped): resume only by the pilot's choice; a
        vehicle that no longer says where its frame is must be placed again first."""
        self.in_control = False
        self.resume_by_pilot_only = True
        if not home_known:
            self.home_ok = False
            self._home_asked_vt = None

    # ------------------------------------------------------------------ the cycle
    def begin_cycle(self, vt: float, *, armed: bool, guided: bool, custom_mode: int | None,
                    system_status: int | None, vehicle_home, ekf_origin) -> Decision:
        """Before the state is read: a lost vehicle, where the path is, a pilot taking over."""
        d = Decision()
        lost = P.VEHICLE_LOST_STATES.get(system_status) if system_status is not None else None
        if lost is not None and not self.end_now:
            self._end(Failsafe.VEHICLE_EMERGENCY, "vehicle_emergency")
            d.failsafe(Failsafe.VEHICLE_EMERGENCY,
                       f"the vehicle reports system status {lost}: not commanding, the flight ends")
            d.idle = True
            return d
        if not self.home_ok and self._check_home(d, vt, vehicle_home, ekf_origin):
            d.idle = True
            return d
        if self.in_control and (not armed or not guided) and self.passive_reason is None:
            self.in_control = False
            self.passive_reason = Failsafe.MODE_CHANGED
            self.status = "mode_changed"
            d.failsafe(Failsafe.MODE_CHANGED, "disarmed" if not armed else
                       f"vehicle now in {self.mode_name(custom_mode)}: not commanding any more")
        return d

    def _end(self, reason: Failsafe, status: str) -> None:
        self.end_now = True
        self.in_control = False
        self.passive_reason = reason
        self.status = status

    def _check_home(self, d: Decision, vt: float, vehicle_home, ekf_origin) -> bool:
        """Where the path is, before the first target: True when the flight must end (HOME_MISMATCH)."""
        if self._home_asked_vt is None:
            self._home_asked_vt = vt
            d.request_home = True
        h = self.mission_home
        ref = vehicle_home or (ekf_origin if self.home_mode == "mission" else None)
        if ref is None:
            if vt - self._home_asked_vt < HOME_WAIT_S:
                self._wait(d, "no HOME_POSITION or GPS_GLOBAL_ORIGIN from the vehicle yet: where the path is "
                              "is not known")
                return False
            said = "HOME_POSITION" if self.home_mode == "vehicle" else "HOME_POSITION or GPS_GLOBAL_ORIGIN"
            detail = f"the vehicle sent no {said} within {HOME_WAIT_S:g} s: the path cannot be placed, not flying"
        elif self.home_mode == "vehicle":
            self.home_ok = True
            d.event("home", f"flying the path around the vehicle's home {ref[0]:.7f}, {ref[1]:.7f}, "
                            f"{ref[2]:.1f} m (--home vehicle)")
            return False
        else:
            n, e, _ = geodetic_to_ned(ref[0], ref[1], ref[2], *h)
            dist = math.hypot(float(n), float(e))
            if dist <= self.home_limit_m:
                self.home_ok = True
                d.event("home", f"the vehicle's home is {dist:.0f} m from the mission's (limit "
                                f"{self.home_limit_m:g} m): the path is placed at the mission's home", say=False)
                return False
            where = f"{dist / 1000:.1f} km" if dist >= 1000 else f"{dist:.0f} m"
            detail = (f"the vehicle's home ({ref[0]:.5f}, {ref[1]:.5f}) is {where} from the mission's "
                      f"({h[0]:.5f}, {h[1]:.5f}), beyond the {self.home_limit_m:g} m limit: not flying "
                      f"(--home vehicle flies the path around the vehicle's home)")
        self._end(Failsafe.HOME_MISMATCH, "home_mismatch")
        d.failsafe(Failsafe.HOME_MISMATCH, detail)
        return True

    def telemetry(self, vt: float, *, fresh: bool, started: bool, implausible: tuple[float, str] | None,
                  pos_age_s: float, att_age_s: float) -> Decision:
        """Raise, change or clear the telemetry failsafe.  ``implausible``: (vehicle time, why)
        of the decoder's newest rejected sample; ``started``: guidance has begun."""
        d = Decision()
        if fresh:
            if self.telemetry_failsafe is not None:
                d.failsafe(self.telemetry_failsafe, "telemetry fresh again", active=False)
                self.telemetry_failsafe = None
            return d
        if self.in_control or started:
            kind = Failsafe.TELEMETRY_IMPLAUSIBLE if implausible is not None \
                and vt - implausible[0] <= IMPLAUSIBLE_RECENT_S else Failsafe.TELEMETRY_STALE
            if self.telemetry_failsafe != kind:
                if self.telemetry_failsafe is not None:
                    d.failsafe(self.telemetry_failsafe, f"now {kind.value}", active=False, say=False)
                self.telemetry_failsafe = kind
                detail = f"position {pos_age_s:.2f} s / attitude {att_age_s:.2f} s old"
                if kind == Failsafe.TELEMETRY_IMPLAUSIBLE and implausible is not None:
                    detail = f"samples rejected ({implausible[1]}): {detail}"
                d.failsafe(kind, f"{detail}: not sending")
        return d

    def retry_return(self, d: Decision, custom_mode: int | None, wall_s: float, force: bool = False) -> None:
        """After GEOFENCE: ask for the return mode until the vehicle is in it (bounded)."""
        if self.passive_reason != Failsafe.GEOFENCE:
            return
        if not force and self._in_return(custom_mode):
            return
        if force or (wall_s - self._return_request_wall >= MODE_RETRY_S
                     and self.return_requests < RETURN_REQUESTS_MAX):
            self._return_request_wall = wall_s
            self.return_requests += 1
            d.request_return = True

    def decide(self, vt: float, wall_s: float, *, north_m: float, east_m: float, altitude_m: float,
               command_ok: bool, armed: bool | None, guided: bool, custom_mode: int | None) -> Decision:
        """With a fresh state and the law's command: send it, ask for a mode, or wait (and why).
        ``armed`` None: no heartbeat yet."""
        d = Decision()
        is_armed = bool(armed)
        fence = self.geofence.problem(north_m, east_m, altitude_m) \
            if (self.passive_reason is None and is_armed and self.home_ok) else None
        if fence is not None and (self.in_control or self.take_control):
            self.in_control = False
            self.passive_reason = Failsafe.GEOFENCE
            self.status = "geofence"
            d.failsafe(Failsafe.GEOFENCE, f"{fence}: requesting {self.mode_name(self.facts.return_custom_mode)}")
            self.retry_return(d, custom_mode, wall_s, force=True)
        elif self.passive_reason is not None:
            self.retry_return(d, custom_mode, wall_s)
        elif not self.home_ok:
            pass                          # begin_cycle said why it waits
        elif not is_armed:
            self._wait(d, "vehicle not armed" if armed is not None else "no heartbeat yet")
        elif guided:
            if command_ok:
                d.send = True
                if not self.in_control:
                    self.in_control = True
                    self._waiting = None
                    d.event("control", f"in control: sending attitude targets in {self.mode_name(custom_mode)}")
        elif self.resume_by_pilot_only:
            self._wait(d, f"vehicle in mode {self.mode_name(custom_mode)}: after a link loss or "
                          f"reboot the daemon resumes only when the pilot selects "
                          f"{self.mode_name(self.facts.guided_custom_mode)}")
        elif self.take_control:
            if self.profile == P.Profile.PX4:
                # PX4 accepts OFFBOARD only while setpoints already stream
                d.send = command_ok
                if self._prestream_start_vt is None:
                    self._prestream_start_vt = vt
                ready = vt - self._prestream_start_vt >= PX4_PRESTREAM_S
            else:
                ready = True
            if ready and wall_s - self._mode_request_wall >= MODE_RETRY_S:
                self._mode_request_wall = wall_s
                self.mode_requests += 1
                d.request_mode = True
                d.event("mode_request", f"requesting {self.mode_name(self.facts.guided_custom_mode)} "
                                        f"(vehicle in {self.mode_name(custom_mode)})", say=self.mode_requests <= 3)
        else:
            self._wait(d, f"vehicle in mode {self.mode_name(custom_mode)}, not "
                          f"{self.mode_name(self.facts.guided_custom_mode)} (no --take-control)")
        return d

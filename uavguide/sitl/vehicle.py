"""What the SITL vehicle *does*: its aircraft, modes, attitude targets and their timeouts, arming,
and the faults that act on the vehicle itself (``reboot``, ``crash``).

No I/O: :class:`uavguide.sitl.server.SitlVehicle` feeds it decoded messages and the clock, and
:mod:`uavguide.sitl.streams` reports its state.  Written from the MAVLink message/command
definitions and the documented ArduPlane/PX4 behaviour (the README's section on the built-in
SITL says which; no autopilot code).

Time.  The vehicle has its own clock: physics advances in exact steps at the model rate
(``mission.model_steps_per_guidance(model) * guidance.rate_hz``: 120 Hz JSBSim, 60 Hz reduced by
default) and the vehicle's navigation (commands, stream scheduling, mode logic) runs once per
guidance step (60 Hz).  ``t_s`` is vehicle time since start; ``boot_t0`` the vehicle time of the
last (re)boot, from which ``time_boot_ms`` counts.  Every timeout (the GUIDED attitude timeout,
PX4's OFFBOARD loss) is in vehicle time.

Modes.  GUIDED (ArduPlane 15) / OFFBOARD (PX4) fly attitude targets.  The modes a pilot flies with
the sticks (ArduPlane MANUAL, STABILIZE, TRAINING, ACRO, FBWA, FBWB, CRUISE; PX4 MANUAL, ALTCTL,
POSCTL, ACRO, STABILIZED: :data:`PILOT_MODES`) fly as a pilot with centred sticks would: wings
level, holding the altitude where the mode was entered and the airspeed (so the aircraft a
companion takes over is in trimmed straight flight, whenever it connects).  Every other mode
(AUTO too: the stored mission is not flown) loiters by itself: a clockwise circle of
``loiter_radius_m`` (60 m; the WP_LOITER_RAD / NAV_LOITER_RAD parameter) flown by uavguide's GVF
circle law + the model's autopilot, airspeed held by the energy controller, around the position
and altitude where the mode was entered (RTL: centred on home, at the entry altitude); GUIDED
too, when its targets time out.  Disarmed, the vehicle keeps flying (it is in the air) and only
reports disarmed.  Every roll it flies is limited to ``roll_limit_rad`` (ROLL_LIMIT_DEG /
FW_R_LIM; the airframe's roll limit at boot).

Attitude targets (SET_ATTITUDE_TARGET), ArduPlane semantics: accepted only in GUIDED and when
addressed to us (target_system ours or 0), else silently dropped.  With attitude not ignored
(type_mask bit 128 clear) roll, pitch and yaw come from q; with it ignored, each clear
rate-ignore bit selects that axis from q (rates are never flown as rates).  Roll is limited to
the roll limit, pitch to [``pitch_min_rad``, ``pitch_max_rad``] (+-25 deg at boot;
PTCH_LIM_MAX_DEG / PTCH_LIM_MIN_DEG); thrust becomes the throttle when bit 64 is clear, else the
energy controller holds the airspeed (AIRSPEED_CRUISE within [AIRSPEED_MIN, AIRSPEED_MAX]).  The
yaw angle acts as a raw rudder command (ArduPlane's trap): JSBSim adds yaw / pi (clipped to
[-1, 1]) to its rudder trim; the reduced model has no rudder and ignores it.  Each axis times out
``guided_timeout_s`` (3 s, GUIDED_TIMEOUT) after its last target and falls back to the loiter;
when roll times out the loiter is re-centred on the current position (the mode stays GUIDED).

PX4 profile: targets (q + thrust) fly in OFFBOARD.  Switching to OFFBOARD is DENIED unless a valid
setpoint (thrust not ignored) arrived in the last 0.5 s; attitude targets without thrust do not
keep OFFBOARD alive; ``offboard_loss_timeout_s`` (1 s, COM_OF_LOSS_T) without one, the vehicle
switches to AUTO.LOITER and loiters around its current position.

Faults on the vehicle: ``reboot`` restarts the boot clock and returns to the initial mode (the
physics go on, armed stays; the server clears the streams); ``crash`` loses the aircraft (its
physics freeze, as when the model ends in a stall or an impact).
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from typing import TYPE_CHECKING, Any, cast

from uavguide.commands import altitude_loop, attitude_command
from uavguide.errors import UavguideError
from uavguide.geometry.geodesy import tangent_plane_radii_m
from uavguide.guidance.gvf import GvfGains, GvfLaw
from uavguide.laws import outer_loop_config
from uavguide.link import protocol as P
from uavguide.paths.spec import path_from_spec
from uavguide.sim.build import build_model
from uavguide.types import AttitudeCommand, VehicleState

if TYPE_CHECKING:
    from uavguide.mission.schema import Mission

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


def clip(v: float, lo: float, hi: float) -> float:
    return lo if v < lo else hi if v > hi else v


def parse_mode(autopilot: str, name: str) -> int:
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


class Vehicle:
    """The simulated flight controller's vehicle (see the module docstring).

    ``count(key)`` counts what happened (targets accepted/dropped, mode changes, timeouts)."""

    def __init__(self, mission: Mission, *, model: str, autopilot: str, initial_mode: str, armed: bool,
                 seed: int | None, home, count):
        self.mission = mission
        self.model_name = model
        self.autopilot = autopilot
        self.px4 = autopilot == "px4"
        self.count = count
        self.armed = bool(armed)
        self.custom_mode = parse_mode(autopilot, initial_mode)
        self.initial_mode = self.custom_mode
        # the vehicle's home (HOME_POSITION, GPS_GLOBAL_ORIGIN: its local NED origin); default the
        # mission's; elsewhere, the vehicle flies the same flight in its own local frame there
        h = mission.home
        self.home = tuple(float(v) for v in home) if home is not None else \
            (float(h.lat_deg), float(h.lon_deg), float(h.alt_msl_m))
        if not (len(self.home) == 3 and abs(self.home[0]) <= 89.0 and abs(self.home[1]) <= 180.0
                and all(math.isfinite(v) for v in self.home)):
            raise UavguideError(f"home must be LAT,LON,ALT with |lat| <= 89 and |lon| <= 180, got {home!r}")
        # meridian radius of curvature, prime vertical radius x cos(lat)
        self._r_north, self._r_east = tangent_plane_radii_m(self.home[0])

        # ---- the aircraft
        initial = next(iter(mission.initial_states_map().values()))
        self.model = build_model(mission, initial, model, seed=mission.sim.seed if seed is None else int(seed))
        self.rate_hz = float(mission.guidance.rate_hz)
        self._sub = mission.model_steps_per_guidance(model)
        self._dt_phys = 1.0 / (self.rate_hz * self._sub)
        self._outer = outer_loop_config(mission, self.model.pitch_offset_rad)
        self.roll_limit_rad = mission.airframe.roll_limit_rad
        self.pitch_max_rad = PITCH_LIMIT_RAD
        self.pitch_min_rad = -PITCH_LIMIT_RAD
        self.airspeed_cruise_m_s = float(mission.airframe.airspeed_m_s)
        self.airspeed_min_m_s = 0.0
        self.airspeed_max_m_s = math.inf
        self.airspeed_cmd = self.airspeed_cruise_m_s
        self.loiter_radius_m = LOITER_RADIUS_M
        self.loiter_direction = LOITER_DIRECTION
        self.guided_timeout_s = P.ARDUPLANE_ATTITUDE_TIMEOUT_S
        self.offboard_loss_timeout_s = P.PX4_OFFBOARD_LOSS_TIMEOUT_S
        self._fdm: Any = getattr(self.model, "fdm", None)     # the JSBSim FGFDMExec (untyped), or None
        self._rudder_trim = float(self._fdm["fcs/rudder-cmd-norm"]) if self._fdm is not None else 0.0
        self._rudder_set = self._rudder_trim

        # ---- clock and navigation state
        self.k = 0                                # navigation ticks done; vehicle time = k / rate_hz
        self.t_s = 0.0
        self.boot_t0 = 0.0                        # vehicle time of the last (re)boot: time_boot_ms = 0
        self.model.t_s = 0.0
        self.st: VehicleState = self.model.state()
        self.last_cmd: AttitudeCommand | None = None
        self._loiter: GvfLaw | None = None
        self.loiter_center = (0.0, 0.0)
        self.loiter_alt = 0.0
        # axis -> value (ArduPlane: per-axis timeouts)
        self._target: dict[str, float | None] = {a: None for a in AXES}
        self._target_t = {a: -math.inf for a in AXES}
        self._roll_was_fresh = False
        self._px4_valid_t = -math.inf             # last setpoint that keeps OFFBOARD alive
        self.offboard_lost_at_s: float | None = None   # vehicle time of the last OFFBOARD loss
        #: (vehicle time, what happened): mode changes, timeouts (the last 200)
        self.events: deque[tuple[float, str]] = deque(maxlen=200)
        self._crashed = False                     # the ``crash`` fault fired
        self._end_said = False                    # advance() reported the aircraft's end
        self.enter_mode(self.custom_mode)

    # ------------------------------------------------------------------ status

    @property
    def mode_name(self) -> str:
        if self.px4:
            return P.px4_mode_name(self.custom_mode)
        return P.mode_name(P.Profile.ARDUPILOT, self.custom_mode)

    @property
    def in_auto(self) -> bool:
        return self.custom_mode == (P.px4_custom_mode("AUTO", "MISSION") if self.px4 else P.ARDUPLANE_MODES["AUTO"])

    @property
    def aircraft_end(self) -> str | None:
        """Why the aircraft is lost (the model's FlightStatus value, or ``crash`` from the fault
        of that name), None while it flies."""
        if self._crashed:
            return "crash"
        status = self.model.status
        return None if status is None else getattr(status, "value", str(status))

    def geodetic(self, north_m: float, east_m: float, down_m: float) -> tuple[int, int, int]:
        """(lat degE7, lon degE7, alt mm MSL) on the local tangent plane at home (as JsbsimModel)."""
        lat = self.home[0] + math.degrees(north_m / self._r_north)
        lon = self.home[1] + math.degrees(east_m / self._r_east)
        return int(round(lat * 1e7)), int(round(lon * 1e7)), int(round((self.home[2] - down_m) * 1000.0))

    def throttle(self) -> float:
        """Throttle 0..1: JSBSim's actual; reduced model: the command, or the trim estimate."""
        if self._fdm is not None:
            return float(self._fdm["fcs/throttle-pos-norm"])
        cmd = self.last_cmd
        if cmd is not None and cmd.thrust is not None:
            return cmd.thrust
        af = self.mission.airframe
        return clip(af.thrust_trim + (self.airspeed_cmd - af.airspeed_m_s) / af.airspeed_per_thrust_m_s, 0, 1)

    # ------------------------------------------------------------------ one navigation tick

    def advance(self, t: float, st: VehicleState) -> str | None:
        """Fly one navigation tick from vehicle time ``t`` (state ``st``); the aircraft's end
        reason the first tick it is lost, else None."""
        cmd = self._command(t, st)
        if self.aircraft_end is None:
            if self._fdm is not None:
                self._set_rudder(t)
            step = self.model.step
            for _ in range(self._sub):
                step(cmd, self._dt_phys)
        self.last_cmd = cmd
        self.k += 1
        self.t_s = self.k / self.rate_hz
        end = self.aircraft_end
        if end is None:
            self.model.t_s = self.t_s
            self.st = self.model.state()
            return None
        self.st = self.st._replace(t_s=self.t_s)
        if self._end_said:
            return None
        self._end_said = True
        self.events.append((self.t_s, f"aircraft lost: {end}"))
        return end

    def _fresh(self, axis: str, t: float) -> bool:
        if self.px4:
            return self.custom_mode == P.PX4_OFFBOARD and self._target[axis] is not None
        return (self.custom_mode == P.ARDUPLANE_GUIDED and self._target[axis] is not None
                and t - self._target_t[axis] <= self.guided_timeout_s)

    def _command(self, t: float, st: VehicleState) -> AttitudeCommand:
        if self.px4 and self.custom_mode == P.PX4_OFFBOARD \
                and t - self._px4_valid_t > self.offboard_loss_timeout_s:
            self.count("offboard_lost")
            self.offboard_lost_at_s = t
            self.events.append((t, "OFFBOARD lost: AUTO.LOITER"))
            self.custom_mode = P.PX4_LOITER
            self.enter_mode(self.custom_mode)
        roll_fresh = self._fresh("roll", t)
        if not self.px4 and self._roll_was_fresh and not roll_fresh and self.custom_mode == P.ARDUPLANE_GUIDED:
            self.count("guided_timeouts")
            self.events.append((t, "GUIDED targets timed out: loitering"))
            self.set_loiter((st.north_m, st.east_m), st.altitude_m)    # loiter where the targets stopped
        self._roll_was_fresh = roll_fresh
        pitch_fresh = self._fresh("pitch", t)
        thrust_fresh = self._fresh("thrust", t)
        fallback = None
        if not (roll_fresh and pitch_fresh and thrust_fresh):
            fallback = self._pilot_command(st) if self._pilot else cast(GvfLaw, self._loiter).step(st).command
        # (a fresh axis has its target; the fallback is read only for the others, when it is made)
        tgt, fb = cast("dict[str, float]", self._target), cast(AttitudeCommand, fallback)
        roll = tgt["roll"] if roll_fresh else fb.roll_rad
        lim = self.roll_limit_rad
        roll = -lim if roll < -lim else lim if roll > lim else roll
        pitch = tgt["pitch"] if pitch_fresh else fb.pitch_rad
        thrust = tgt["thrust"] if thrust_fresh else fb.thrust
        return AttitudeCommand(t, roll, pitch, pitch - self.model.pitch_offset_rad, thrust, self.airspeed_cmd,
                               0.0 if fallback is None else fallback.heading_rate_cmd_rad_s)

    def _set_rudder(self, t: float) -> None:
        """ArduPlane's trap: a yaw angle in a GUIDED target is a raw rudder command (yaw / pi)."""
        value = self._rudder_trim
        if not self.px4 and self._fresh("yaw", t):
            value = clip(self._rudder_trim + cast(float, self._target["yaw"]) / math.pi, -1.0, 1.0)
        if value != self._rudder_set:
            self._fdm["fcs/rudder-cmd-norm"] = value
            self._rudder_set = value

    # ------------------------------------------------------------------ modes

    def set_loiter(self, center_ne, altitude_m: float) -> None:
        self.loiter_center = (float(center_ne[0]), float(center_ne[1]))
        self.loiter_alt = float(altitude_m)
        spec = {"type": "circle", "center_m": list(self.loiter_center), "radius_m": self.loiter_radius_m,
                "altitude_m": self.loiter_alt, "direction": self.loiter_direction}
        self._loiter = GvfLaw(path_from_spec(spec), LOITER_GAINS, self._outer)

    def _pilot_command(self, st: VehicleState) -> AttitudeCommand:
        """A pilot mode with the sticks centred: wings level, the entry altitude, the airspeed."""
        gamma, sat = self._pilot_altitude.step(st.t_s, self.loiter_alt, st.altitude_m, -st.v_down_m_s,
                                               st.airspeed_m_s)
        return attitude_command(self._outer, st, 0.0, gamma, sat)

    def enter_mode(self, custom_mode: int) -> None:
        st = self.st
        rtl = P.PX4_RTL if self.px4 else P.ARDUPLANE_MODES["RTL"]
        center = (0.0, 0.0) if custom_mode == rtl else (st.north_m, st.east_m)
        self._pilot = custom_mode in PILOT_MODES[self.autopilot]
        self._pilot_altitude = altitude_loop(self._outer)
        self.set_loiter(center, st.altitude_m)
        self._target = {a: None for a in AXES}
        self._target_t = {a: -math.inf for a in AXES}
        self._roll_was_fresh = False

    def _known_mode(self, custom_mode: int) -> bool:
        if self.px4:
            main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
            if custom_mode & 0xFFFF or main not in P.PX4_MAIN.values():
                return False
            return sub in P.PX4_AUTO_SUB.values() if main == P.PX4_MAIN["AUTO"] else sub == 0
        return custom_mode in P.ARDUPLANE_MODE_NAMES

    def request_mode(self, custom_mode: int) -> int:
        """MAV_RESULT of a mode change request."""
        if not self._known_mode(custom_mode):
            return P.MAV_RESULT_FAILED
        if custom_mode == self.custom_mode:
            return P.MAV_RESULT_ACCEPTED
        if self.px4 and custom_mode == P.PX4_OFFBOARD \
                and self.t_s - self._px4_valid_t > PX4_OFFBOARD_ENTRY_WINDOW_S:
            return P.MAV_RESULT_DENIED          # setpoints must already be streaming
        self.custom_mode = custom_mode
        self.count("mode_changes")
        self.events.append((self.t_s, f"mode {self.mode_name}"))
        keep = dict(self._target), dict(self._target_t)
        self.enter_mode(custom_mode)
        if self.px4 and custom_mode == P.PX4_OFFBOARD:
            self._target, self._target_t = keep   # the streamed setpoint is flown at once
        return P.MAV_RESULT_ACCEPTED

    # ------------------------------------------------------------------ what parameters change

    def set_roll_limit(self, roll_limit_rad: float) -> None:
        self.roll_limit_rad = float(roll_limit_rad)
        self._retune()

    def set_loiter_radius(self, radius_m: float) -> None:
        """ArduPlane's WP_LOITER_RAD: |radius|, clockwise when positive, counter-clockwise when negative."""
        self.loiter_radius_m = abs(float(radius_m))
        self.loiter_direction = LOITER_DIRECTION if radius_m > 0 else -LOITER_DIRECTION
        self.set_loiter(self.loiter_center, self.loiter_alt)

    def set_airspeeds(self, cruise_m_s: float | None = None, min_m_s: float | None = None,
                      max_m_s: float | None = None) -> None:
        """The airspeed held when thrust is left to the vehicle: cruise within [min, max]."""
        if cruise_m_s is not None:
            self.airspeed_cruise_m_s = float(cruise_m_s)
        if min_m_s is not None:
            self.airspeed_min_m_s = float(min_m_s)
        if max_m_s is not None:
            self.airspeed_max_m_s = float(max_m_s)
        cmd = clip(self.airspeed_cruise_m_s, self.airspeed_min_m_s, max(self.airspeed_min_m_s, self.airspeed_max_m_s))
        if cmd != self.airspeed_cmd:
            self.airspeed_cmd = cmd
            self._retune()

    def _retune(self) -> None:
        """The outer loops (loiter, pilot modes) with the current roll limit and airspeed."""
        self._outer = dataclasses.replace(self._outer, roll_limit_rad=self.roll_limit_rad,
                                          airspeed_cmd_m_s=self.airspeed_cmd)
        self._pilot_altitude = altitude_loop(self._outer)
        self.set_loiter(self.loiter_center, self.loiter_alt)

    # ------------------------------------------------------------------ attitude targets, arming

    def arm(self, armed: bool) -> int:
        self.armed = bool(armed)
        return P.MAV_RESULT_ACCEPTED

    def _drop(self, why: str) -> None:
        self.count("targets_dropped")
        self.count(f"targets_dropped_{why}")

    def on_attitude_target(self, msg, for_us: bool) -> None:
        """A SET_ATTITUDE_TARGET (``for_us``: addressed to this vehicle)."""
        if not for_us:
            self._drop("other_target")
            return
        mask = int(msg.type_mask)
        px4 = self.px4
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
        values = {"roll": clip(roll, -self.roll_limit_rad, self.roll_limit_rad),
                  "pitch": clip(pitch, self.pitch_min_rad, self.pitch_max_rad),
                  "yaw": yaw, "thrust": clip(thrust, 0.0, 1.0)}
        if px4 and not valid:
            # not a keep-alive; PX4 would still fly its attitude part while OFFBOARD is alive
            if self.custom_mode != P.PX4_OFFBOARD:
                self._drop("not_guided")
                return
        for axis, used in axes.items():
            if used:
                self._target[axis] = values[axis]
                self._target_t[axis] = self.t_s
        self.count("targets_accepted")

    # ------------------------------------------------------------------ faults on the vehicle

    def reboot(self, t: float) -> None:
        """The flight controller restarts in the air: boot clock, mode, targets (the server
        clears the streams)."""
        self.boot_t0 = t
        self.custom_mode = self.initial_mode
        self.enter_mode(self.custom_mode)
        self._px4_valid_t = -math.inf
        self.events.append((t, f"reboot: mode {self.mode_name}"))

    def crash(self) -> None:
        self._crashed = True

"""Decoding a vehicle's MAVLink telemetry into :class:`uavguide.types.VehicleState` (pure: no sockets).

:class:`TelemetryDecoder` takes pymavlink message objects one at a time
(:meth:`TelemetryDecoder.feed`) and keeps the newest sample of each kind:

* attitude and body rates: ATTITUDE (30)
* position and ground velocity: LOCAL_POSITION_NED (32) is preferred (NED relative to
  the vehicle's EKF origin, shifted onto the mission home when GPS_GLOBAL_ORIGIN (49)
  says where that origin is); GLOBAL_POSITION_INT (33) is the fallback, converted to
  NED around the mission home (or, without one, around HOME_POSITION (242)).
  A LOCAL_POSITION_NED sample is used while it is at most ``max_age_s`` old.
* airspeed: VFR_HUD (74); without a fresh one, |ground velocity - wind|.
* wind: WIND (168, ardupilotmega), which gives the direction the wind comes FROM in
  degrees and its speed: the air-mass velocity is ``-speed * (cos dir, sin dir)``
  (N, E); ``speed_z`` is taken as positive up (wind_down = -speed_z).
* HEARTBEAT (0): mode (custom_mode, base_mode) and armed flag of the autopilot.
* SYS_STATUS (1): battery voltage/remaining, kept for the log.

Rejected messages (``feed`` returns False) are counted in :attr:`TelemetryDecoder.counters`
by reason: ``other_system`` (another system id), ``not_autopilot`` (a heartbeat from a
GCS/companion/non-autopilot component), ``non_finite`` (NaN/inf field), ``out_of_range``
(e.g. |roll| > pi, |lat| > 90 deg, airspeed outside [0, 100] m/s, altitude outside
[-1000, 20000] m MSL), ``unknown_type`` (a type the decoder does not use),
``bad_data`` (pymavlink's BAD_DATA: garbage, bad CRC or signature) and ``reordered``
(older than the newest sample of its kind), ``no_vehicle_yet`` (before the first autopilot
heartbeat when no system id was given).  Accepted ones count in ``accepted``.

Time: the vehicle's clock is the messages' ``time_boot_ms``.  :attr:`vehicle_time_s` is the
newest one seen; :meth:`vehicle_time_at` extrapolates it to a wall-clock instant using the
measured vehicle-clock rate (a SITL may run faster than real time).  A jump back of more
than 10 s is a reboot: every sample is dropped (counter ``vehicle_reboot``).

:meth:`state_at` propagates the newest sample to the requested vehicle time (position at
constant ground velocity, attitude at constant body rates) and returns None when the
position or the attitude is missing or older than ``max_age_s`` (0.5 s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from uavguide.geometry.geodesy import geodetic_to_ned
from uavguide.link import protocol as P
from uavguide.types import VehicleState

STALE_AFTER_S = 0.5
MAX_SPEED_M_S = 150.0
MAX_AIRSPEED_M_S = 100.0
MAX_RATE_RAD_S = 50.0
ALT_MIN_M, ALT_MAX_M = -1000.0, 20000.0
REBOOT_JUMP_S = 10.0
AIRSPEED_STALE_S = 2.0

_FINITE = math.isfinite
_TWO_PI = 2.0 * math.pi

USED_TYPES = frozenset({"ATTITUDE", "GLOBAL_POSITION_INT", "LOCAL_POSITION_NED", "VFR_HUD", "WIND",
                        "HEARTBEAT", "HOME_POSITION", "SYS_STATUS", "GPS_GLOBAL_ORIGIN"})
#: message types a vehicle sends that are fine to see but unused (not counted as unknown)
IGNORED_TYPES = frozenset({"COMMAND_ACK", "STATUSTEXT", "TIMESYNC", "SYSTEM_TIME", "PARAM_VALUE",
                           "AUTOPILOT_VERSION", "NAV_CONTROLLER_OUTPUT", "ATTITUDE_TARGET"})


@dataclass
class Sample:
    """One kept sample: vehicle time (s), wall arrival time (s) and values."""

    t_s: float
    wall_s: float
    values: tuple


def _wrap(a: float) -> float:
    return (a + math.pi) % _TWO_PI - math.pi


class TelemetryDecoder:
    """Newest vehicle telemetry, validated; see the module docstring.

    ``vehicle_system_id``: only messages from this system are used (None: the first
    autopilot heartbeat's system is adopted).  ``home``: the mission home
    ``(lat_deg, lon_deg, alt_msl_m)``, the origin of the mission's NED frame.
    """

    def __init__(self, vehicle_system_id: int | None, home: tuple[float, float, float] | None = None,
                 *, max_age_s: float = STALE_AFTER_S):
        self.vehicle_system_id = vehicle_system_id
        self.mission_home = home
        self.max_age_s = max_age_s
        self.counters: dict[str, int] = {"accepted": 0}
        self._reset()

    def _reset(self) -> None:
        self.attitude: Sample | None = None          # roll, pitch, yaw, p, q, r
        self.local: Sample | None = None             # n, e, d, vn, ve, vd (mission frame)
        self.global_pos: Sample | None = None        # n, e, d, vn, ve, vd (mission frame)
        self.vfr: Sample | None = None               # airspeed, groundspeed, alt, climb
        self.wind: Sample | None = None              # wn, we, wd (wall-timed; WIND has no time)
        self.vehicle_home: tuple[float, float, float] | None = None
        self.ekf_origin: tuple[float, float, float] | None = None
        self._origin_offset = (0.0, 0.0, 0.0)
        self.heartbeat: Sample | None = None         # base_mode, custom_mode, system_status, type, autopilot
        self.battery: tuple[float, float] | None = None
        self.vehicle_time_s: float | None = None
        self._clock_ref: tuple[float, float] | None = None   # (wall, vehicle) of the rate estimate
        self._last_sync: tuple[float, float] | None = None   # newest (wall, vehicle)
        self.clock_rate = 1.0

    # ------------------------------------------------------------------ counting
    def _reject(self, reason: str) -> bool:
        self.counters[reason] = self.counters.get(reason, 0) + 1
        self.last_reject_reason = reason
        return False

    def _accept(self) -> bool:
        self.counters["accepted"] += 1
        self.last_reject_reason = None
        return True

    @property
    def rejected(self) -> int:
        return sum(v for k, v in self.counters.items() if k != "accepted")

    # ------------------------------------------------------------------ time
    def _vehicle_time(self, time_boot_ms, wall_s: float) -> float | None:
        """Vehicle time of a message; updates the clock estimate. None if the time is bad."""
        if not isinstance(time_boot_ms, int) or time_boot_ms < 0:
            return None
        t = time_boot_ms / 1000.0
        vt = self.vehicle_time_s
        if vt is not None and t < vt - REBOOT_JUMP_S:
            self.counters["vehicle_reboot"] = self.counters.get("vehicle_reboot", 0) + 1
            self._reset()
            vt = None
        if vt is None or t > vt:
            self.vehicle_time_s = t
            self._last_sync = (wall_s, t)
            ref = self._clock_ref
            if ref is None:
                self._clock_ref = (wall_s, t)
            else:
                dw, dv = wall_s - ref[0], t - ref[1]
                if dw >= 0.25 and dv > 0:
                    rate = dv / dw
                    # smooth and bound (transport jitter must not make the clock race)
                    self.clock_rate = min(1000.0, max(0.01, 0.7 * self.clock_rate + 0.3 * rate
                                                      if self.counters["accepted"] > 20 else rate))
                    self._clock_ref = (wall_s, t)
        return t

    def vehicle_time_at(self, wall_s: float) -> float | None:
        """Estimated vehicle time (s) at wall-clock instant ``wall_s`` (None before any timed message)."""
        if self._last_sync is None:
            return None
        w0, v0 = self._last_sync
        return v0 + self.clock_rate * (wall_s - w0)

    def wall_time_of(self, vehicle_t_s: float) -> float | None:
        """Wall-clock instant at which the vehicle clock is estimated to read ``vehicle_t_s``."""
        if self._last_sync is None:
            return None
        w0, v0 = self._last_sync
        return w0 + (vehicle_t_s - v0) / self.clock_rate

    # ------------------------------------------------------------------ feeding
    def feed(self, msg, wall_time_s: float) -> bool:
        """Use one pymavlink message; False (and counted) when it is ignored."""
        try:
            mtype = msg.get_type()
        except Exception:
            return self._reject("bad_data")
        if mtype == "BAD_DATA":
            return self._reject("bad_data")
        src = msg.get_srcSystem()
        if self.vehicle_system_id is None:
            if mtype != "HEARTBEAT":
                return self._reject("no_vehicle_yet")
        elif src != self.vehicle_system_id:
            return self._reject("other_system")
        handler = getattr(self, "_on_" + mtype, None) if mtype in USED_TYPES else None
        if handler is None:
            return self._reject("ignored_type" if mtype in IGNORED_TYPES else "unknown_type")
        try:
            return handler(msg, wall_time_s)
        except (AttributeError, TypeError, ValueError, OverflowError):
            return self._reject("bad_data")

    def _timed(self, msg, wall_s: float, current: Sample | None) -> float | None | bool:
        t = self._vehicle_time(msg.time_boot_ms, wall_s)
        if t is None:
            return self._reject("out_of_range")
        if current is not None and self.vehicle_time_s is not None and t < current.t_s:
            return self._reject("reordered")
        return t

    def _on_ATTITUDE(self, m, wall_s: float) -> bool:
        vals = (m.roll, m.pitch, m.yaw, m.rollspeed, m.pitchspeed, m.yawspeed)
        if not all(_FINITE(v) for v in vals):
            return self._reject("non_finite")
        r, p, y, wr, wp, wy = vals
        if abs(r) > math.pi + 1e-6 or abs(p) > 0.5 * math.pi + 1e-6 or abs(y) > _TWO_PI + 1e-6 \
                or max(abs(wr), abs(wp), abs(wy)) > MAX_RATE_RAD_S:
            return self._reject("out_of_range")
        t = self._timed(m, wall_s, self.attitude)
        if t is False:
            return False
        self.attitude = Sample(t, wall_s, (r, p, _wrap(y), wr, wp, wy))
        return self._accept()

    def _on_LOCAL_POSITION_NED(self, m, wall_s: float) -> bool:
        vals = (m.x, m.y, m.z, m.vx, m.vy, m.vz)
        if not all(_FINITE(v) for v in vals):
            return self._reject("non_finite")
        x, y, z, vx, vy, vz = vals
        if max(abs(x), abs(y)) > 1e6 or not (-ALT_MAX_M <= z <= -ALT_MIN_M) \
                or math.sqrt(vx * vx + vy * vy + vz * vz) > MAX_SPEED_M_S:
            return self._reject("out_of_range")
        t = self._timed(m, wall_s, self.local)
        if t is False:
            return False
        on, oe, od = self._origin_offset
        self.local = Sample(t, wall_s, (x + on, y + oe, z + od, vx, vy, vz))
        return self._accept()

    @staticmethod
    def _geodetic_ok(lat_e7: int, lon_e7: int, alt_mm: int) -> bool:
        return abs(lat_e7) <= 900_000_000 and abs(lon_e7) <= 1_800_000_000 \
            and ALT_MIN_M * 1000 <= alt_mm <= ALT_MAX_M * 1000

    def _ned_of(self, lat_deg: float, lon_deg: float, alt_m: float) -> tuple[float, float, float] | None:
        ref = self.mission_home or self.vehicle_home
        if ref is None:
            return None
        n, e, d = geodetic_to_ned(lat_deg, lon_deg, alt_m, *ref)
        return float(n), float(e), float(d)

    def _on_GLOBAL_POSITION_INT(self, m, wall_s: float) -> bool:
        vals = (m.lat, m.lon, m.alt, m.vx, m.vy, m.vz)
        if not all(isinstance(v, int) for v in vals):
            return self._reject("non_finite")
        if not self._geodetic_ok(m.lat, m.lon, m.alt) \
                or math.sqrt(m.vx ** 2 + m.vy ** 2 + m.vz ** 2) / 100.0 > MAX_SPEED_M_S:
            return self._reject("out_of_range")
        t = self._timed(m, wall_s, self.global_pos)
        if t is False:
            return False
        ned = self._ned_of(m.lat * 1e-7, m.lon * 1e-7, m.alt / 1000.0)
        if ned is None:   # no reference yet: keep the clock, not the position
            self.counters["no_home_yet"] = self.counters.get("no_home_yet", 0) + 1
            return self._accept()
        self.global_pos = Sample(t, wall_s, ned + (m.vx / 100.0, m.vy / 100.0, m.vz / 100.0))
        return self._accept()

    def _on_VFR_HUD(self, m, wall_s: float) -> bool:
        vals = (m.airspeed, m.groundspeed, m.alt, m.climb)
        if not all(_FINITE(v) for v in vals):
            return self._reject("non_finite")
        if not (0.0 <= m.airspeed <= MAX_AIRSPEED_M_S) or not (0.0 <= m.groundspeed <= MAX_SPEED_M_S) \
                or not (ALT_MIN_M <= m.alt <= ALT_MAX_M) or abs(m.climb) > MAX_SPEED_M_S:
            return self._reject("out_of_range")
        self.vfr = Sample(self._now_vehicle(wall_s), wall_s, vals)
        return self._accept()

    def _now_vehicle(self, wall_s: float) -> float:
        t = self.vehicle_time_at(wall_s)
        return t if t is not None else 0.0

    def _on_WIND(self, m, wall_s: float) -> bool:
        vals = (m.direction, m.speed, m.speed_z)
        if not all(_FINITE(v) for v in vals):
            return self._reject("non_finite")
        if abs(m.direction) > 360.0 or not (0.0 <= m.speed <= MAX_AIRSPEED_M_S) or abs(m.speed_z) > 50.0:
            return self._reject("out_of_range")
        frm = math.radians(m.direction)
        self.wind = Sample(self._now_vehicle(wall_s), wall_s,
                           (-m.speed * math.cos(frm), -m.speed * math.sin(frm), -m.speed_z))
        return self._accept()

    def _on_HEARTBEAT(self, m, wall_s: float) -> bool:
        if m.type in (P.MAV_TYPE_GCS, P.MAV_TYPE_ONBOARD_CONTROLLER) or m.autopilot == P.MAV_AUTOPILOT_INVALID:
            return self._reject("not_autopilot")
        if self.vehicle_system_id is None:
            self.vehicle_system_id = m.get_srcSystem()
        self.heartbeat = Sample(self._now_vehicle(wall_s), wall_s,
                                (m.base_mode, m.custom_mode, m.system_status, m.type, m.autopilot))
        return self._accept()

    def _on_HOME_POSITION(self, m, wall_s: float) -> bool:
        if not all(isinstance(v, int) for v in (m.latitude, m.longitude, m.altitude)):
            return self._reject("non_finite")
        if not self._geodetic_ok(m.latitude, m.longitude, m.altitude):
            return self._reject("out_of_range")
        self.vehicle_home = (m.latitude * 1e-7, m.longitude * 1e-7, m.altitude / 1000.0)
        return self._accept()

    def _on_GPS_GLOBAL_ORIGIN(self, m, wall_s: float) -> bool:
        if not self._geodetic_ok(m.latitude, m.longitude, m.altitude):
            return self._reject("out_of_range")
        self.ekf_origin = (m.latitude * 1e-7, m.longitude * 1e-7, m.altitude / 1000.0)
        off = self._ned_of(*self.ekf_origin)
        if off is not None:
            self._origin_offset = off
        return self._accept()

    def _on_SYS_STATUS(self, m, wall_s: float) -> bool:
        self.battery = (m.voltage_battery / 1000.0, float(m.battery_remaining))
        return self._accept()

    # ------------------------------------------------------------------ vehicle status
    @property
    def armed(self) -> bool | None:
        hb = self.heartbeat
        return None if hb is None else bool(hb.values[0] & P.MAV_MODE_FLAG_SAFETY_ARMED)

    @property
    def custom_mode(self) -> int | None:
        hb = self.heartbeat
        return None if hb is None else int(hb.values[1])

    def position_sample(self, t_s: float | None = None) -> Sample | None:
        """The position sample in use: LOCAL_POSITION_NED while fresh, else GLOBAL_POSITION_INT."""
        loc, glob = self.local, self.global_pos
        if loc is not None and (t_s is None or t_s - loc.t_s <= self.max_age_s):
            return loc
        return glob if glob is not None else loc

    def ages_s(self, t_s: float) -> tuple[float, float]:
        """(position age, attitude age) at vehicle time ``t_s`` (inf when missing)."""
        pos, att = self.position_sample(t_s), self.attitude
        return (t_s - pos.t_s if pos else math.inf, t_s - att.t_s if att else math.inf)

    # ------------------------------------------------------------------ the state
    def state_at(self, t_vehicle_s: float) -> VehicleState | None:
        """The state propagated to vehicle time ``t_vehicle_s``; None when missing or stale."""
        att, pos = self.attitude, self.position_sample(t_vehicle_s)
        if att is None or pos is None:
            return None
        dta, dtp = t_vehicle_s - att.t_s, t_vehicle_s - pos.t_s
        if dta > self.max_age_s or dtp > self.max_age_s:
            return None
        # never extrapolate backwards by more than a sample gap's worth
        dta, dtp = max(dta, -0.1), max(dtp, -0.1)
        n, e, d, vn, ve, vd = pos.values
        n, e, d = n + vn * dtp, e + ve * dtp, d + vd * dtp
        r, p, y, wr, wp, wy = att.values
        # Euler-angle rates of constant body rates (Z-Y-X), one step over the gap
        sr, cr = math.sin(r), math.cos(r)
        cp = max(math.cos(p), 1e-3)
        tp = math.sin(p) / cp
        r_dot = wr + (wp * sr + wy * cr) * tp
        p_dot = wp * cr - wy * sr
        y_dot = (wp * sr + wy * cr) / cp
        r = _wrap(r + r_dot * dta)
        p = max(-0.5 * math.pi, min(0.5 * math.pi, p + p_dot * dta))
        y = _wrap(y + y_dot * dta)
        wind = self.wind.values if self.wind is not None else (0.0, 0.0, 0.0)
        vfr = self.vfr
        if vfr is not None and t_vehicle_s - vfr.t_s <= AIRSPEED_STALE_S:
            airspeed = float(vfr.values[0])
        else:
            airspeed = math.sqrt((vn - wind[0]) ** 2 + (ve - wind[1]) ** 2 + (vd - wind[2]) ** 2)
        return VehicleState(t_vehicle_s, n, e, d, vn, ve, vd, r, p, y, wr, wp, wy, airspeed,
                            wind[0], wind[1], wind[2])

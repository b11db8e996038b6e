"""Decoding a vehicle's MAVLink telemetry into :class:`uavguide.types.VehicleState` (pure: no sockets).

:class:`TelemetryDecoder` takes pymavlink message objects one at a time
(:meth:`TelemetryDecoder.feed`) and keeps the newest sample of each kind:

* attitude and body rates: ATTITUDE (30)
* position and ground velocity: LOCAL_POSITION_NED (32) is preferred (NED relative to
  the vehicle's EKF origin, shifted onto the mission home when GPS_GLOBAL_ORIGIN (49)
  says where that origin is, else when HOME_POSITION says where the home is, which is where
  ArduPlane and PX4 put the origin; a new placement restarts the local track, counted
  ``origin_placed``); GLOBAL_POSITION_INT (33) is the fallback, converted to
  NED around the mission home (or, without one, around HOME_POSITION (242)).
  A LOCAL_POSITION_NED sample is used while it is at most ``max_age_s`` old.
* airspeed: VFR_HUD (74); without a fresh one, |ground velocity - wind|.
* wind: WIND (168, ardupilotmega), which gives the direction the wind comes FROM in
  degrees and its speed: the air-mass velocity is ``-speed * (cos dir, sin dir)``
  (N, E); ``speed_z`` is taken as positive up (wind_down = -speed_z).
* HEARTBEAT (0): mode (custom_mode, base_mode) and armed flag of the autopilot.
* SYS_STATUS (1): battery voltage/remaining, kept for the log.

Who speaks for the vehicle: only messages from the vehicle's system *and* its autopilot
component (``vehicle_component``, default 1 = MAV_COMP_ID_AUTOPILOT1) are used; mode and
arming come only from that component's HEARTBEAT.

Rejected messages (``feed`` returns False) are counted in :attr:`TelemetryDecoder.counters`
by reason: ``other_system`` (another system id), ``other_component`` (the vehicle's system,
another component), ``not_autopilot`` (a heartbeat from a GCS/companion/non-autopilot),
``non_finite`` (NaN/inf field), ``out_of_range`` (e.g. |roll| > pi, |lat| > 90 deg, airspeed
outside [0, 100] m/s, altitude outside [-1000, 20000] m MSL), ``unknown_type`` (a type the
decoder does not use), ``bad_data`` (pymavlink's BAD_DATA: garbage, bad CRC or signature),
``reordered`` (older than the newest sample of its kind), ``no_vehicle_yet`` (before the
first autopilot heartbeat when no system id was given), ``time_jump`` (see Time) and
``implausible_*`` (see Plausibility).  Accepted ones count in ``accepted``.

Time: the vehicle's clock is the messages' ``time_boot_ms`` (seconds = ms / 1000).
:attr:`vehicle_time_s` is the newest one accepted; :meth:`vehicle_time_at` extrapolates it
to a monotonic wall-clock instant using the measured vehicle-clock rate (a SITL may run
faster than real time).  A sample whose stamp is more than ``CLOCK_JUMP_S`` (+ 50 % of the
rate times the wall time since the last sample) ahead of the extrapolated clock, or more
than ``CLOCK_JUMP_S`` behind the newest stamp, is rejected (``time_jump``) and never moves
the clock.  Such samples are collected as a *candidate clock*; it replaces the tracked one
only when it is consistent - at least ``CLOCK_ADOPT_SAMPLES`` samples of at least two
message types spanning ``CLOCK_ADOPT_SPAN_S`` of their own time, each agreeing with the
candidate's extrapolation, a HEARTBEAT from the vehicle arriving meanwhile - and the old
clock has fallen silent (no sample on it for ``CLOCK_ADOPT_SILENCE_S`` of wall time).  A
candidate behind the old clock is a reboot (every sample dropped, counter
``vehicle_reboot``); one ahead is a clock jump (``vehicle_clock_jump``); both bump
:attr:`clock_epoch`.  SYSTEM_TIME (2) counts as a clock sample, and its UNIX time (when set)
gives the instant of boot, UNIX minus boot time: a different one in two SYSTEM_TIMEs with a
heartbeat in between is a reboot too, even when the new boot clock reads later than the old.

Plausibility: each position sample (per source: LOCAL_POSITION_NED, GLOBAL_POSITION_INT)
is checked against the track so far: its innovation against the previous accepted sample
moved by the mean velocity (at most ``POS_JUMP_GATE_M`` plus what an acceleration of
``ACCEL_MAX_M_S2`` and a velocity error of ``VEL_ERR_M_S`` allow over the gap:
``implausible_position_jump``); the residual of the position against a dead-reckoned track
(the velocity of every sample integrated, pulled to the accepted positions with a
``DR_TIME_CONSTANT_S`` time constant; after ``DR_GAP_S`` without any sample it starts again
from the next one that passes the jump gate), which catches a position drifting away from what the velocity says
(``implausible_position_drift``, beyond ``DR_GATE_M``); the ground velocity against
airspeed plus wind (``implausible_velocity``: | |v - w| - V_a | beyond ``VEL_AIR_GATE_M_S``,
more without a wind estimate).  Rejected positions form a candidate track that is adopted
(counter ``position_reanchored``) after ``REANCHOR_S`` of samples agreeing with their own
integrated velocity within ``REANCHOR_GATE_M`` - a persistent offset, not a drift.
ATTITUDE is checked for body rates beyond a small aircraft's (``MAX_BODY_RATE_RAD_S``:
``implausible_rates``), an attitude change the body rates cannot explain
(``implausible_attitude_jump``), and a frozen attitude: bit-identical values for
``FROZEN_AFTER_S`` while the reported rates or the ground course say it moves
(``implausible_attitude_frozen``).  :attr:`last_implausible` holds the vehicle time and
reason of the newest such rejection (the daemon's TELEMETRY_IMPLAUSIBLE).

:meth:`state_at` propagates the newest sample to the requested vehicle time (position at
constant ground velocity, attitude at constant body rates) and returns None when the
position or the attitude is missing or older than ``max_age_s`` (0.5 s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import cast

from uavguide.geometry.angles import wrap_pi
from uavguide.geometry.constants import TWO_PI
from uavguide.geometry.geodesy import geodetic_to_ned
from uavguide.link import protocol as P
from uavguide.types import VehicleState

STALE_AFTER_S = 0.5
MAX_SPEED_M_S = 150.0
MAX_AIRSPEED_M_S = 100.0
MAX_RATE_RAD_S = 50.0
ALT_MIN_M, ALT_MAX_M = -1000.0, 20000.0
AIRSPEED_STALE_S = 2.0
# vehicle clock tracking (see the module docstring)
CLOCK_JUMP_S = 1.0
CLOCK_RATE_UNCERTAINTY = 0.5
CLOCK_ADOPT_SAMPLES = 10
CLOCK_ADOPT_SPAN_S = 0.5
CLOCK_ADOPT_SILENCE_S = 0.5
UNIX_VALID_US = 1_000_000_000 * 1_000_000   # SYSTEM_TIME's UNIX time is set (after 2001)
BOOT_EPOCH_TOL_S = 2.0                       # UNIX - boot time of one boot agrees within this
# plausibility gates (see the module docstring)
POS_JUMP_GATE_M = 15.0
ACCEL_MAX_M_S2 = 30.0
VEL_ERR_M_S = 5.0
DR_TIME_CONSTANT_S = 5.0
DR_GATE_M = 8.0
DR_GAP_S = 1.0
VEL_AIR_GATE_M_S = 10.0
VEL_AIR_GATE_NO_WIND_M_S = 20.0
REANCHOR_S = 10.0
REANCHOR_GATE_M = 10.0
MAX_BODY_RATE_RAD_S = (10.0, 6.0, 6.0)      # p, q, r: beyond any small fixed-wing's
ATT_JUMP_GATE_RAD = 0.35
FROZEN_AFTER_S = 0.5
FROZEN_RATE_RAD_S = 0.02
FROZEN_COURSE_RAD = 0.15

_FINITE = math.isfinite

USED_TYPES = frozenset({"SYSTEM_TIME", "ATTITUDE", "GLOBAL_POSITION_INT", "LOCAL_POSITION_NED", "VFR_HUD", "WIND",
                        "HEARTBEAT", "HOME_POSITION", "SYS_STATUS", "GPS_GLOBAL_ORIGIN"})
#: message types a vehicle sends that are fine to see but unused (not counted as unknown)
IGNORED_TYPES = frozenset({"COMMAND_ACK", "STATUSTEXT", "TIMESYNC", "PARAM_VALUE",
                           "AUTOPILOT_VERSION", "NAV_CONTROLLER_OUTPUT", "ATTITUDE_TARGET"})

#: counters that are not rejections
INFO_COUNTERS = frozenset({"accepted", "no_home_yet", "vehicle_reboot", "vehicle_clock_jump", "position_reanchored",
                           "origin_placed"})
ORIGIN_MOVE_M = 0.5          # the local origin's placement moving more than this restarts the local track


@dataclass
class Sample:
    """One kept sample: vehicle time (s), wall arrival time (s) and values."""

    t_s: float
    wall_s: float
    values: tuple


class _PositionTrack:
    """Plausibility state of one position source (see the module docstring, Plausibility).

    Values are mission-frame NED (m) and ground velocity NED (m/s).  The dead-reckoned track
    integrates the velocity of every sample, rejected ones too (a GPS glitch or drift leaves
    the velocity alone), so the position is accepted again as soon as it agrees with it.
    """

    __slots__ = ("last", "dr", "dr_t", "dr_v", "cand")

    def __init__(self):
        self.last: tuple | None = None     # (t, n, e, d, vn, ve, vd) of the last accepted sample
        self.dr: tuple | None = None       # the dead-reckoned position (n, e, d) at dr_t
        self.dr_t = 0.0
        self.dr_v = (0.0, 0.0, 0.0)        # the velocity of the newest sample
        self.cand: list | None = None      # [t_start, t, n, e, d, vn, ve, vd]: rejected samples' own track

    def check(self, t: float, vals: tuple) -> str | None:
        """None when ``vals`` at vehicle time ``t`` is plausible (the track moves on), else the reason;
        ``"reanchored"`` when a consistent candidate track is adopted (the sample is used)."""
        if self.last is None:
            self._anchor(t, vals)
            return None
        n, e, d, vn, ve, vd = vals
        ddt = max(0.0, t - self.dr_t)
        pv, dr = self.dr_v, cast(tuple, self.dr)      # (anchored together with self.last)
        drn = dr[0] + 0.5 * (pv[0] + vn) * ddt
        dre = dr[1] + 0.5 * (pv[1] + ve) * ddt
        drd = dr[2] + 0.5 * (pv[2] + vd) * ddt
        self.dr, self.dr_t, self.dr_v = (drn, dre, drd), max(t, self.dr_t), (vn, ve, vd)
        lt, ln, le, ld, lvn, lve, lvd = self.last
        dt = max(0.0, t - lt)
        mvn, mve, mvd = 0.5 * (lvn + vn), 0.5 * (lve + ve), 0.5 * (lvd + vd)
        innov = math.sqrt((n - ln - mvn * dt) ** 2 + (e - le - mve * dt) ** 2 + (d - ld - mvd * dt) ** 2)
        if innov > POS_JUMP_GATE_M + 0.5 * ACCEL_MAX_M_S2 * dt * dt + VEL_ERR_M_S * dt:
            return self._reject(t, vals, "implausible_position_jump")
        rn, re_, rd = n - drn, e - dre, d - drd
        if ddt > DR_GAP_S:
            # no sample at all for a while (a dropout, a lost link): the dead reckoning has
            # nothing to say; the jump gate above, grown with the gap, is the check
            self._anchor(t, vals)
            return None
        if math.sqrt(rn * rn + re_ * re_ + rd * rd) > DR_GATE_M:
            return self._reject(t, vals, "implausible_position_drift")
        k = min(1.0, dt / DR_TIME_CONSTANT_S)
        self.dr = (drn + k * rn, dre + k * re_, drd + k * rd)
        self.last = (t,) + tuple(vals)
        self.cand = None
        return None

    def _anchor(self, t: float, vals: tuple) -> None:
        self.last = (t,) + tuple(vals)
        self.dr, self.dr_t, self.dr_v = tuple(vals[:3]), t, tuple(vals[3:])
        self.cand = None

    def _reject(self, t: float, vals: tuple, reason: str) -> str:
        n, e, d, vn, ve, vd = vals
        c = self.cand
        if c is not None:
            dt = max(0.0, t - c[1])
            pn = c[2] + 0.5 * (c[5] + vn) * dt
            pe = c[3] + 0.5 * (c[6] + ve) * dt
            pd = c[4] + 0.5 * (c[7] + vd) * dt
            # the candidate integrates its own velocity, uncorrected: a drift never stays within the gate
            if math.sqrt((n - pn) ** 2 + (e - pe) ** 2 + (d - pd) ** 2) <= REANCHOR_GATE_M:
                c[1:] = [t, pn, pe, pd, vn, ve, vd]
                if t - c[0] >= REANCHOR_S:
                    self._anchor(t, vals)
                    return "reanchored"
                return reason
        self.cand = [t, t, n, e, d, vn, ve, vd]
        return reason


VD_PREDICT_MAX_S = 0.3      # the climb rate follows the pitch rate over at most this (s)


def propagate_state(position: tuple, attitude: tuple, wind_ned_m_s: tuple, dt_position_s: float,
                    dt_attitude_s: float) -> tuple[float, ...]:
    """Move one position sample ``(n, e, d, v_n, v_e, v_d)`` (m, m/s, NED) by ``dt_position_s``
    and one attitude sample ``(roll, pitch, yaw, p, q, r)`` (rad, rad/s body rates) by
    ``dt_attitude_s``; returns ``(n, e, d, v_n, v_e, v_d, roll, pitch, yaw)``.

    * Attitude: the Euler-angle rates of constant body rates (Z-Y-X), one step.
    * Horizontal: a constant turn at the yaw rate. The velocity through the air turns with the
      heading, the wind ``wind_ned_m_s`` (the air mass's velocity) stays (exact for a steady
      turn).
    * Vertical: the flight-path angle through the air follows the pitch, with the angle of
      attack constant over the gap (gamma_a = theta - alpha), so the climb rate h_dot =
      V_a sin(gamma_a) changes at V_a cos(gamma_a) theta_dot = |v_air,horizontal| theta_dot.
      Sign: down is positive, so v_d falls by |v_air,h| theta_dot dt. This is what a pitch
      command has already started and the climb rate does not show yet; without it a
      prediction over a 200 ms round trip leaves the altitude loop its delay
      (docs: README, "Link latency").  Over at most ``VD_PREDICT_MAX_S`` (a 0.3 s gap: the
      round trip plus a sample's age); beyond that the climb rate is held.
    """
    n, e, d, vn, ve, vd = position
    r, p, y, wr, wp, wy = attitude
    dta, dtp = dt_attitude_s, dt_position_s
    sr, cr = math.sin(r), math.cos(r)
    cp = max(math.cos(p), 1e-3)
    tp = math.sin(p) / cp
    r_dot = wr + (wp * sr + wy * cr) * tp
    p_dot = wp * cr - wy * sr
    y_dot = (wp * sr + wy * cr) / cp
    r = wrap_pi(r + r_dot * dta)
    p = max(-0.5 * math.pi, min(0.5 * math.pi, p + p_dot * dta))
    y = wrap_pi(y + y_dot * dta)
    an, ae = vn - wind_ned_m_s[0], ve - wind_ned_m_s[1]
    wt = y_dot * dtp
    if abs(wt) > 1e-6:
        sw, cw = math.sin(wt), math.cos(wt)
        k1, k2 = sw / y_dot, (1.0 - cw) / y_dot
        n += wind_ned_m_s[0] * dtp + an * k1 - ae * k2
        e += wind_ned_m_s[1] * dtp + ae * k1 + an * k2
        vn, ve = wind_ned_m_s[0] + an * cw - ae * sw, wind_ned_m_s[1] + ae * cw + an * sw
    else:
        n, e = n + vn * dtp, e + ve * dtp
    # the angle of attack holds only over a short gap: the pitch rate moves the climb rate for
    # at most VD_PREDICT_MAX_S, then the climb rate is held (a stale sample cannot run away)
    vd_rate = -math.hypot(an, ae) * p_dot          # d(v_down)/dt, m/s^2
    tv = min(max(dtp, 0.0), VD_PREDICT_MAX_S)
    d += vd * dtp + vd_rate * tv * (dtp - 0.5 * tv)
    vd += vd_rate * tv
    return n, e, d, vn, ve, vd, r, p, y


class TelemetryDecoder:
    """Newest vehicle telemetry, validated; see the module docstring.

    ``vehicle_system_id``: only messages from this system are used (None: the first
    autopilot heartbeat's system is adopted).  ``vehicle_component``: the autopilot
    component that speaks for the vehicle (default 1).  ``home``: the mission home
    ``(lat_deg, lon_deg, alt_msl_m)``, the origin of the mission's NED frame.
    """

    def __init__(self, vehicle_system_id: int | None, home: tuple[float, float, float] | None = None,
                 *, max_age_s: float = STALE_AFTER_S, vehicle_component: int = P.MAV_COMP_ID_AUTOPILOT1):
        self.vehicle_system_id = vehicle_system_id
        self.vehicle_component = int(vehicle_component)
        self.mission_home = home
        self.max_age_s = max_age_s
        self.counters: dict[str, int] = {"accepted": 0}
        #: bumped each time a new vehicle clock is adopted (a reboot or a clock jump)
        self.clock_epoch = 0
        #: autopilot heartbeats from systems other than the one in use: system -> wall time of the newest
        self.other_autopilots: dict[int, float] = {}
        #: wall time of the newest accepted message with a vehicle time stamp (None: none yet)
        self.last_timed_wall: float | None = None
        self._hb_count = 0
        self._reset()

    def _reset(self) -> None:
        self.attitude: Sample | None = None          # roll, pitch, yaw, p, q, r
        self.local: Sample | None = None             # n, e, d, vn, ve, vd (mission frame)
        self.global_pos: Sample | None = None        # n, e, d, vn, ve, vd (mission frame)
        self.vfr: Sample | None = None               # airspeed, groundspeed, alt, climb
        self.wind: Sample | None = None              # wn, we, wd (wall-timed; WIND has no time)
        self.vehicle_home: tuple[float, float, float] | None = None
        self.ekf_origin: tuple[float, float, float] | None = None
        #: the newest accepted GLOBAL_POSITION_INT as (lat deg, lon deg, alt m MSL): the map's position
        self.global_geodetic: tuple[float, float, float] | None = None
        self._origin_offset = (0.0, 0.0, 0.0)
        self.heartbeat: Sample | None = None         # base_mode, custom_mode, system_status, type, autopilot
        self.battery: tuple[float, float] | None = None
        self.vehicle_time_s: float | None = None
        self._clock_ref: tuple[float, float] | None = None   # (wall, vehicle) of the rate estimate
        self._last_sync: tuple[float, float] | None = None   # newest (wall, vehicle)
        self._clock_candidate: dict | None = None
        self.boot_epoch_s: float | None = None       # UNIX time of the boot (SYSTEM_TIME)
        self._epoch_votes: tuple[float, int] | None = None   # (a new boot instant, heartbeats then)
        self.clock_rate = 1.0
        self._tracks = {"local": _PositionTrack(), "global": _PositionTrack()}
        self._att_raw: tuple | None = None           # (t, values) of the newest ATTITUDE received
        self._att_same_since: tuple[float, float | None] | None = None   # (t, course) frozen since
        #: (vehicle time, reason) of the newest implausible sample (None: none since the reset)
        self.last_implausible: tuple[float, str] | None = None

    # ------------------------------------------------------------------ counting
    def _reject(self, reason: str) -> bool:
        self.counters[reason] = self.counters.get(reason, 0) + 1
        self.last_reject_reason: str | None = reason
        return False

    def _implausible(self, t: float, reason: str) -> bool:
        self.last_implausible = (t, reason)
        return self._reject(reason)

    def _accept(self) -> bool:
        self.counters["accepted"] += 1
        self.last_reject_reason = None
        return True

    def _count(self, key: str) -> None:
        self.counters[key] = self.counters.get(key, 0) + 1

    @property
    def rejected(self) -> int:
        return sum(v for k, v in self.counters.items() if k not in INFO_COUNTERS)

    @property
    def implausible_count(self) -> int:
        return sum(v for k, v in self.counters.items() if k.startswith("implausible_"))

    # ------------------------------------------------------------------ time
    def _vehicle_time(self, time_boot_ms, wall_s: float, mtype: str) -> float | None | bool:
        """Vehicle time of a message (s), updating the clock estimate; None if the stamp is not
        a time, False if it jumps away from the tracked clock (counted; see the module docstring)."""
        if not isinstance(time_boot_ms, int) or time_boot_ms < 0:
            return None
        t = time_boot_ms / 1000.0
        if self._last_sync is not None:
            w0, v0 = self._last_sync
            rate = self.clock_rate
            elapsed = max(0.0, wall_s - w0)
            ahead = t - (v0 + rate * elapsed)
            if ahead > CLOCK_JUMP_S + CLOCK_RATE_UNCERTAINTY * rate * elapsed \
                    or t < cast(float, self.vehicle_time_s) - CLOCK_JUMP_S:     # (set with _last_sync)
                if not self._candidate_clock(t, wall_s, mtype):
                    self._reject("time_jump")
                    return False
        self._on_clock(t, wall_s)
        return t

    def _on_clock(self, t: float, wall_s: float) -> None:
        self._clock_candidate = None
        self.last_timed_wall = wall_s
        vt = self.vehicle_time_s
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

    def _candidate_clock(self, t: float, wall_s: float, mtype: str) -> bool:
        """Collect a jumped stamp into the candidate clock; True when that clock is adopted now."""
        c = self._clock_candidate
        rate = self.clock_rate
        if c is not None:
            el = max(0.0, wall_s - c["wall"])
            if abs(t - (c["t"] + rate * el)) > CLOCK_JUMP_S + CLOCK_RATE_UNCERTAINTY * rate * el:
                c = None
        if c is None:
            c = self._clock_candidate = {"t0": t, "t": t, "wall": wall_s, "n": 0, "types": set(),
                                         "hb": self._hb_count}
        c["n"] += 1
        c["types"].add(mtype)
        if t > c["t"]:
            c["t"], c["wall"] = t, wall_s
        silent = self.last_timed_wall is None or wall_s - self.last_timed_wall >= CLOCK_ADOPT_SILENCE_S
        if not (c["n"] >= CLOCK_ADOPT_SAMPLES and len(c["types"]) >= 2 and c["t"] - c["t0"] >= CLOCK_ADOPT_SPAN_S
                and self._hb_count > c["hb"] and silent):
            return False
        behind = t < (self.vehicle_time_s or 0.0)
        rate_kept = self.clock_rate
        if behind:
            self._count("vehicle_reboot")
            hb = self.heartbeat
            self._reset()
            self.heartbeat = hb           # the heartbeat that confirmed the reboot still stands
        else:
            self._count("vehicle_clock_jump")
            self.vehicle_time_s = None
            self._clock_ref = None
        self.clock_rate = rate_kept
        self.clock_epoch += 1
        return True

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
            if mtype == "HEARTBEAT" and self._is_autopilot_heartbeat(msg):
                self.other_autopilots[src] = wall_time_s
            return self._reject("other_system")
        if msg.get_srcComponent() != self.vehicle_component:
            return self._reject("other_component")
        handler = getattr(self, "_on_" + mtype, None) if mtype in USED_TYPES else None
        if handler is None:
            return self._reject("ignored_type" if mtype in IGNORED_TYPES else "unknown_type")
        try:
            return handler(msg, wall_time_s)
        except (AttributeError, TypeError, ValueError, OverflowError):
            return self._reject("bad_data")

    def _timed(self, msg, wall_s: float, current: Sample | None) -> float | bool:
        t = self._vehicle_time(msg.time_boot_ms, wall_s, msg.get_type())
        if t is None:
            return self._reject("out_of_range")
        if t is False:
            return False
        if current is not None and self.vehicle_time_s is not None and t < current.t_s:
            return self._reject("reordered")
        return t

    def _on_SYSTEM_TIME(self, m, wall_s: float) -> bool:
        t = self._vehicle_time(m.time_boot_ms, wall_s, "SYSTEM_TIME")
        if t is None:
            return self._reject("out_of_range")
        if t is False:
            return False
        unix = m.time_unix_usec
        if isinstance(unix, int) and unix > UNIX_VALID_US:
            # UNIX time minus boot time is the instant of boot: one value per boot.  A new one,
            # said twice and with a heartbeat in between, is a reboot even when the new boot
            # clock happens to read later than the old one (a vehicle silent for longer than
            # it had been up)
            epoch = unix / 1e6 - t
            known = self.boot_epoch_s
            if known is None or abs(epoch - known) <= BOOT_EPOCH_TOL_S:
                self.boot_epoch_s = epoch if known is None else known + 0.1 * (epoch - known)
                self._epoch_votes = None
            elif self._epoch_votes is None or abs(epoch - self._epoch_votes[0]) > BOOT_EPOCH_TOL_S:
                self._epoch_votes = (epoch, self._hb_count)
            elif self._hb_count > self._epoch_votes[1]:
                self._count("vehicle_reboot")
                hb, rate = self.heartbeat, self.clock_rate
                self._reset()
                self.heartbeat, self.clock_rate = hb, rate
                self.clock_epoch += 1
                self.boot_epoch_s = epoch
                self._on_clock(t, wall_s)
        return self._accept()

    def _course(self) -> float | None:
        pos = self.position_sample()
        if pos is None:
            return None
        vn, ve = pos.values[3], pos.values[4]
        return math.atan2(ve, vn) if vn * vn + ve * ve > 9.0 else None

    def _on_ATTITUDE(self, m, wall_s: float) -> bool:
        vals = (m.roll, m.pitch, m.yaw, m.rollspeed, m.pitchspeed, m.yawspeed)
        if not all(_FINITE(v) for v in vals):
            return self._reject("non_finite")
        r, p, y, wr, wp, wy = vals
        if abs(r) > math.pi + 1e-6 or abs(p) > 0.5 * math.pi + 1e-6 or abs(y) > TWO_PI + 1e-6 \
                or max(abs(wr), abs(wp), abs(wy)) > MAX_RATE_RAD_S:
            return self._reject("out_of_range")
        t = self._timed(m, wall_s, self.attitude)
        if t is False:
            return False
        # plausibility: rates a small aircraft can have
        if abs(wr) > MAX_BODY_RATE_RAD_S[0] or abs(wp) > MAX_BODY_RATE_RAD_S[1] or abs(wy) > MAX_BODY_RATE_RAD_S[2]:
            return self._implausible(t, "implausible_rates")
        # a frozen attitude: bit-identical samples while the rates or the ground course say it moves
        raw = self._att_raw
        self._att_raw = (t, vals)
        if raw is not None and raw[1] == vals and t > raw[0]:
            if self._att_same_since is None:
                self._att_same_since = (raw[0], self._course())
            t0, course0 = self._att_same_since
            if t - t0 >= FROZEN_AFTER_S:
                course = self._course()
                turned = (course is not None and course0 is not None
                          and abs(wrap_pi(course - course0)) > FROZEN_COURSE_RAD)
                if turned or max(abs(wr), abs(wp), abs(wy)) > FROZEN_RATE_RAD_S:
                    return self._implausible(t, "implausible_attitude_frozen")
        elif raw is None or raw[1] != vals:
            self._att_same_since = None
        # an attitude change the body rates cannot explain (anchored again after 1 s without one)
        prev = self.attitude
        if prev is not None and 0.0 <= t - prev.t_s <= 1.0:
            dt = t - prev.t_s
            pr, pp, py, pwr, pwp, pwy = prev.values
            mr, mp, my = 0.5 * (pwr + wr), 0.5 * (pwp + wp), 0.5 * (pwy + wy)
            sr, cr = math.sin(pr), math.cos(pr)
            cp = max(math.cos(pp), 1e-3)
            dr = (mr + (mp * sr + my * cr) * math.sin(pp) / cp) * dt
            dp = (mp * cr - my * sr) * dt
            dy = (mp * sr + my * cr) / cp * dt
            innov = max(abs(wrap_pi(r - pr - dr)), abs(p - pp - dp), abs(wrap_pi(y - py - dy)) * cp)
            if innov > ATT_JUMP_GATE_RAD + 1.0 * dt:
                return self._implausible(t, "implausible_attitude_jump")
        self.attitude = Sample(t, wall_s, (r, p, wrap_pi(y), wr, wp, wy))
        return self._accept()

    def _position_problem(self, source: str, t: float, vals: tuple) -> str | None:
        """Why a position sample is implausible (None: plausible; see the module docstring)."""
        vn, ve, vd = vals[3], vals[4], vals[5]
        vfr = self.vfr
        if vfr is not None and t - vfr.t_s <= AIRSPEED_STALE_S:
            w = self.wind.values if self.wind is not None else (0.0, 0.0, 0.0)
            gate = VEL_AIR_GATE_M_S if self.wind is not None else VEL_AIR_GATE_NO_WIND_M_S
            air = math.sqrt((vn - w[0]) ** 2 + (ve - w[1]) ** 2 + (vd - w[2]) ** 2)
            if abs(air - vfr.values[0]) > gate:
                return "implausible_velocity"
        why = self._tracks[source].check(t, vals)
        if why == "reanchored":
            self._count("position_reanchored")
            return None
        return why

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
        ned = (x + on, y + oe, z + od, vx, vy, vz)
        why = self._position_problem("local", t, ned)
        if why is not None:
            return self._implausible(t, why)
        self.local = Sample(t, wall_s, ned)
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
        self.global_geodetic = (m.lat * 1e-7, m.lon * 1e-7, m.alt / 1000.0)
        ned = self._ned_of(m.lat * 1e-7, m.lon * 1e-7, m.alt / 1000.0)
        if ned is None:   # no reference yet: keep the clock, not the position
            self._count("no_home_yet")
            return self._accept()
        vals = ned + (m.vx / 100.0, m.vy / 100.0, m.vz / 100.0)
        why = self._position_problem("global", t, vals)
        if why is not None:
            return self._implausible(t, why)
        self.global_pos = Sample(t, wall_s, vals)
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

    @staticmethod
    def _is_autopilot_heartbeat(m) -> bool:
        try:
            return m.type not in (P.MAV_TYPE_GCS, P.MAV_TYPE_ONBOARD_CONTROLLER) \
                and m.autopilot != P.MAV_AUTOPILOT_INVALID
        except AttributeError:
            return False

    def _on_HEARTBEAT(self, m, wall_s: float) -> bool:
        if not self._is_autopilot_heartbeat(m):
            return self._reject("not_autopilot")
        if self.vehicle_system_id is None:
            self.vehicle_system_id = m.get_srcSystem()
        self._hb_count += 1
        self.heartbeat = Sample(self._now_vehicle(wall_s), wall_s,
                                (m.base_mode, m.custom_mode, m.system_status, m.type, m.autopilot))
        return self._accept()

    def _on_HOME_POSITION(self, m, wall_s: float) -> bool:
        if not all(isinstance(v, int) for v in (m.latitude, m.longitude, m.altitude)):
            return self._reject("non_finite")
        if not self._geodetic_ok(m.latitude, m.longitude, m.altitude):
            return self._reject("out_of_range")
        self.vehicle_home = (m.latitude * 1e-7, m.longitude * 1e-7, m.altitude / 1000.0)
        self._update_origin_offset()
        return self._accept()

    def _update_origin_offset(self) -> None:
        """Where LOCAL_POSITION_NED's origin is in the mission frame: the EKF origin
        (GPS_GLOBAL_ORIGIN) when the vehicle said it, else its home (HOME_POSITION; ArduPlane
        and PX4 set the origin at the first home), else the mission frame's own origin."""
        origin = self.ekf_origin or self.vehicle_home
        if origin is None:
            return
        off = self._ned_of(*origin)
        if off is None:
            return
        old = self._origin_offset
        if math.dist(off, old) > ORIGIN_MOVE_M:
            # the local frame was placed anew (the home or origin arrived, or moved): the local
            # samples so far are in the old placement, so the local track starts again rather
            # than seeing the new one as a jump
            self._tracks["local"] = _PositionTrack()
            self.local = None
            self._count("origin_placed")
        self._origin_offset = off

    def _on_GPS_GLOBAL_ORIGIN(self, m, wall_s: float) -> bool:
        if not self._geodetic_ok(m.latitude, m.longitude, m.altitude):
            return self._reject("out_of_range")
        self.ekf_origin = (m.latitude * 1e-7, m.longitude * 1e-7, m.altitude / 1000.0)
        self._update_origin_offset()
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
    def system_status(self) -> int | None:
        """The vehicle's HEARTBEAT system_status (MAV_STATE), None before any heartbeat."""
        hb = self.heartbeat
        return None if hb is None else int(hb.values[2])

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
    def state_at(self, t_vehicle_s: float, ahead_s: float = 0.0) -> VehicleState | None:
        """The state propagated to vehicle time ``t_vehicle_s + ahead_s``; None when missing or
        stale at ``t_vehicle_s`` (the lead ``ahead_s`` >= 0 never makes a sample stale).

        The daemon leads by the link's round trip so that the state is the one the vehicle
        will be in when the command it leads to arrives (:mod:`uavguide.link.companion`)."""
        att, pos = self.attitude, self.position_sample(t_vehicle_s)
        if att is None or pos is None:
            return None
        dta, dtp = t_vehicle_s - att.t_s, t_vehicle_s - pos.t_s
        if dta > self.max_age_s or dtp > self.max_age_s:
            return None
        # never extrapolate backwards by more than a sample gap's worth
        ahead = max(0.0, ahead_s)
        dta, dtp = max(dta, -0.1) + ahead, max(dtp, -0.1) + ahead
        wind = self.wind.values if self.wind is not None else (0.0, 0.0, 0.0)
        n, e, d, vn, ve, vd, r, p, y = propagate_state(pos.values, att.values, wind, dtp, dta)
        wr, wp, wy = att.values[3:]
        vfr = self.vfr
        if vfr is not None and t_vehicle_s - vfr.t_s <= AIRSPEED_STALE_S:
            airspeed = float(vfr.values[0])
        else:
            airspeed = math.sqrt((vn - wind[0]) ** 2 + (ve - wind[1]) ** 2 + (vd - wind[2]) ** 2)
        return VehicleState(t_vehicle_s + ahead, n, e, d, vn, ve, vd, r, p, y, wr, wp, wy, airspeed,
                            wind[0], wind[1], wind[2])

    # ------------------------------------------------------------------ choosing the vehicle
    def use_system(self, system_id: int | None) -> None:
        """Listen to ``system_id`` from now on (None: adopt the next autopilot heartbeat's);
        every sample and the clock of the previous one are dropped."""
        self.vehicle_system_id = system_id
        if system_id is not None:
            self.other_autopilots.pop(system_id, None)
        self.last_timed_wall = None
        self._reset()

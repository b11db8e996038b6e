"""What the SITL vehicle sends, and when: the stream schedule and the message encoders.

The schedule.  Nothing but HEARTBEAT (1 Hz of vehicle time) is sent until asked: ArduPlane streams
per its SRx_* parameters, and this vehicle's SRx are 0 at boot (:mod:`uavguide.sitl.params`).
Streamable: SYS_STATUS, SYSTEM_TIME, ATTITUDE, LOCAL_POSITION_NED, GLOBAL_POSITION_INT,
NAV_CONTROLLER_OUTPUT, VFR_HUD, WIND (the direction the wind comes FROM, deg), HOME_POSITION, and
MISSION_CURRENT.  Asked with MAV_CMD_SET_MESSAGE_INTERVAL (param1 id, param2 us; -1 stops, 0 = the
default rate of :data:`DEFAULT_INTERVAL_S`), MAV_CMD_REQUEST_MESSAGE (also AUTOPILOT_VERSION,
GPS_GLOBAL_ORIGIN), or the legacy REQUEST_DATA_STREAM (and the SR0_* parameters) grouped like
ArduPilot's SRx: POSITION -> GLOBAL_POSITION_INT + LOCAL_POSITION_NED, EXTRA1 -> ATTITUDE,
EXTRA2 -> VFR_HUD, EXTRA3 -> WIND + SYS_STATUS, EXTENDED_STATUS -> SYS_STATUS +
NAV_CONTROLLER_OUTPUT, ALL -> all of these.  Rates are capped at the navigation tick (60 Hz).
A message is due at its first tick after it was asked for, then every interval of vehicle time.

The encoders turn the vehicle's state into messages in MAVLink's units (``time_boot_ms`` from the
vehicle's boot clock; lat/lon degE7 on the local tangent plane at home; cm/s velocities; heading
cdeg).  The message-level faults (``uavguide.sitl.faults``) are applied here, to what is sent and
not to the aircraft: ``gps_glitch`` / ``gps_drift`` offset the positions, ``frozen_attitude``
repeats an ATTITUDE, ``bad_clock`` shifts time_boot_ms of the timed messages.
"""

from __future__ import annotations

import math

from uavguide.link import protocol as P

#: messages carrying time_boot_ms (what a bad_clock fault shifts)
TIMED_MESSAGES = (P.MSG_ATTITUDE, P.MSG_LOCAL_POSITION_NED, P.MSG_GLOBAL_POSITION_INT)

# legacy data streams (MAV_DATA_STREAM) -> messages, grouped like ArduPilot's SRx_* parameters
STREAM_ALL, STREAM_EXTENDED_STATUS, STREAM_POSITION = (P.MAV_DATA_STREAM_ALL, P.MAV_DATA_STREAM_EXTENDED_STATUS,
                                                        P.MAV_DATA_STREAM_POSITION)
STREAM_EXTRA1, STREAM_EXTRA2, STREAM_EXTRA3 = P.MAV_DATA_STREAM_EXTRA1, P.MAV_DATA_STREAM_EXTRA2, P.MAV_DATA_STREAM_EXTRA3
STREAMABLE = (P.MSG_SYS_STATUS, P.MSG_SYSTEM_TIME, P.MSG_ATTITUDE, P.MSG_LOCAL_POSITION_NED,
              P.MSG_GLOBAL_POSITION_INT, P.MSG_NAV_CONTROLLER_OUTPUT, P.MSG_VFR_HUD, P.MSG_WIND,
              P.MSG_HOME_POSITION)
DATA_STREAMS = {
    STREAM_ALL: STREAMABLE,
    STREAM_EXTENDED_STATUS: (P.MSG_SYS_STATUS, P.MSG_NAV_CONTROLLER_OUTPUT),
    STREAM_POSITION: (P.MSG_GLOBAL_POSITION_INT, P.MSG_LOCAL_POSITION_NED),
    STREAM_EXTRA1: (P.MSG_ATTITUDE,),
    STREAM_EXTRA2: (P.MSG_VFR_HUD,),
    STREAM_EXTRA3: (P.MSG_WIND, P.MSG_SYS_STATUS),
}
#: what MAV_CMD_SET_MESSAGE_INTERVAL may schedule
INTERVAL_STREAMABLE = (P.MSG_HEARTBEAT,) + STREAMABLE + (P.MSG_MISSION_CURRENT,)
#: interval (vehicle s) used for SET_MESSAGE_INTERVAL with interval 0 ("default rate")
DEFAULT_INTERVAL_S = {
    P.MSG_HEARTBEAT: 1.0, P.MSG_SYS_STATUS: 1.0, P.MSG_SYSTEM_TIME: 1.0, P.MSG_ATTITUDE: 0.1,
    P.MSG_LOCAL_POSITION_NED: 0.2, P.MSG_GLOBAL_POSITION_INT: 0.2, P.MSG_NAV_CONTROLLER_OUTPUT: 0.5,
    P.MSG_VFR_HUD: 0.25, P.MSG_WIND: 0.5, P.MSG_HOME_POSITION: 1.0, P.MSG_MISSION_CURRENT: 1.0,
}
REQUESTABLE = INTERVAL_STREAMABLE + (P.MSG_AUTOPILOT_VERSION, P.MSG_GPS_GLOBAL_ORIGIN)

_SENSORS = 0x3F | 0x2000 | 0x8000          # gyro, accel, mag, baro, airspeed, GPS, AHRS, attitude


def _cms(v: float) -> int:
    r = round(v * 100.0)
    return -32768 if r < -32768 else 32767 if r > 32767 else int(r)


class Streams:
    """The stream schedule and encoders of one vehicle (see the module docstring).

    ``vehicle``: the :class:`uavguide.sitl.vehicle.Vehicle`; ``conn``: the pymavlink connection
    (``conn.mav`` sends); ``faults``: the parsed fault specs and ``shim`` their counter (None
    without faults); ``count(key)``; ``unix0_us``: UNIX time at vehicle time 0 (SYSTEM_TIME);
    ``capabilities``: AUTOPILOT_VERSION's; ``missions``: the mission server (MISSION_CURRENT)."""

    def __init__(self, vehicle, conn, faults, shim, count, *, unix0_us: int, capabilities: int, missions=None):
        self.vehicle = vehicle
        self.conn = conn
        self.faults = faults
        self.shim = shim
        self.count = count
        self.unix0_us = int(unix0_us)
        self.capabilities = int(capabilities)
        self.missions = missions
        self.interval = {P.MSG_HEARTBEAT: 1.0}     # message id -> interval (vehicle s)
        self.next_due = {P.MSG_HEARTBEAT: 0.0}     # message id -> next due (vehicle s)
        self.min_interval_s = 1.0 / vehicle.rate_hz
        self._frozen: dict[int, tuple] = {}       # frozen_attitude -> the ATTITUDE values kept
        self._clock_left = {i: f.args["count"] for i, f in enumerate(faults) if f.kind == "bad_clock"}
        self._encoders = {
            P.MSG_HEARTBEAT: self._heartbeat, P.MSG_ATTITUDE: self._attitude,
            P.MSG_GLOBAL_POSITION_INT: self._global_position_int, P.MSG_LOCAL_POSITION_NED: self._local_position_ned,
            P.MSG_VFR_HUD: self._vfr_hud, P.MSG_WIND: self._wind, P.MSG_SYS_STATUS: self._sys_status,
            P.MSG_NAV_CONTROLLER_OUTPUT: self._nav_controller_output, P.MSG_SYSTEM_TIME: self._system_time,
            P.MSG_HOME_POSITION: self._home_position, P.MSG_GPS_GLOBAL_ORIGIN: self._gps_global_origin,
            P.MSG_AUTOPILOT_VERSION: self._autopilot_version, P.MSG_MISSION_CURRENT: self._mission_current,
        }

    # ------------------------------------------------------------------ the schedule

    def reset(self, t: float) -> None:
        """As at boot: HEARTBEAT only, the next one now."""
        self.interval = {P.MSG_HEARTBEAT: 1.0}
        self.next_due = {P.MSG_HEARTBEAT: t}

    def send_due(self, t: float, st) -> None:
        next_due, interval = self.next_due, self.interval
        for mid, due in list(next_due.items()):
            if t >= due - 1e-9:
                self.send(mid, t, st)
                self.count("messages_sent")
                nxt = due + interval[mid]
                next_due[mid] = nxt if nxt > t + 1e-9 else t + interval[mid]

    def set_interval(self, mid: int, interval_us: float) -> int:
        """MAV_CMD_SET_MESSAGE_INTERVAL: the MAV_RESULT."""
        if mid not in INTERVAL_STREAMABLE or not math.isfinite(interval_us):
            return P.MAV_RESULT_FAILED
        if interval_us < 0:
            self.set_stream(mid, None)
            return P.MAV_RESULT_ACCEPTED
        self.set_stream(mid, DEFAULT_INTERVAL_S[mid] if interval_us == 0 else interval_us / 1e6)
        return P.MAV_RESULT_ACCEPTED

    def interval_us(self, mid: int) -> int:
        """MESSAGE_INTERVAL's interval_us: the schedule, -1 not streamed (but could be), 0 unknown."""
        if mid in self.interval:
            return int(round(self.interval[mid] * 1e6))
        return -1 if mid in REQUESTABLE else 0

    def set_stream(self, mid: int, interval_s: float | None) -> None:
        if interval_s is None:
            self.interval.pop(mid, None)
            self.next_due.pop(mid, None)
            return
        interval_s = max(interval_s, self.min_interval_s)      # at most one per navigation tick
        self.interval[mid] = interval_s
        self.next_due[mid] = self.vehicle.t_s                  # first one at the next tick

    def data_stream(self, stream_id: int, rate_hz: float, start: bool) -> bool:
        """REQUEST_DATA_STREAM (or an SR0_* parameter): whether ``stream_id`` is one we group."""
        mids = DATA_STREAMS.get(int(stream_id))
        if mids is None:
            return False
        on = start and rate_hz > 0
        for mid in mids:
            self.set_stream(mid, 1.0 / rate_hz if on else None)
        return True

    # ------------------------------------------------------------------ message-level faults

    def freeze(self, i: int, active: bool, st) -> None:
        """frozen_attitude fault ``i``: keep the ATTITUDE of its window start while ``active``."""
        if active:
            if i not in self._frozen:
                self._frozen[i] = (st.roll_rad, st.pitch_rad, st.yaw_rad, st.roll_rate_rad_s,
                                   st.pitch_rate_rad_s, st.yaw_rate_rad_s)
        else:
            self._frozen.pop(i, None)

    def _position_offset(self, t: float) -> tuple[float, float, float]:
        """(north, east, down) m the GPS faults add to the reported position at vehicle time t."""
        n = e = d = 0.0
        for i, f in enumerate(self.faults):
            if f.kind == "gps_glitch" and f.active(t):
                n += f.args["north"]
                e += f.args["east"]
                d += f.args["down"]
                self.shim.count(i)
            elif f.kind == "gps_drift" and f.active(t):
                dt = t - f.start_s
                n += f.args["north"] * dt
                e += f.args["east"] * dt
                self.shim.count(i)
        return n, e, d

    def stamp(self, mid: int, t: float) -> int:
        """time_boot_ms of a message sent at vehicle time t (boot clock, bad_clock faults)."""
        ms = int(round((t - self.vehicle.boot_t0) * 1000.0))
        if self._clock_left and mid in TIMED_MESSAGES:
            for i, left in self._clock_left.items():
                f = self.faults[i]
                if left > 0 and f.active(t):
                    self._clock_left[i] = left - 1
                    self.shim.count(i)
                    off = f.args["offset"]
                    ms = 0 if off == "zero" else max(0, ms + int(round(off * 1000.0)))
                    break
        return ms & 0xFFFFFFFF

    # ------------------------------------------------------------------ the encoders

    def send(self, mid: int, t: float, st) -> None:
        """Send message ``mid`` now (vehicle time ``t``, state ``st``)."""
        ms = self.stamp(mid, t)
        if self.shim is not None and mid in (P.MSG_LOCAL_POSITION_NED, P.MSG_GLOBAL_POSITION_INT):
            on, oe, od = self._position_offset(t)
            if on or oe or od:
                st = st._replace(north_m=st.north_m + on, east_m=st.east_m + oe, down_m=st.down_m + od)
        self._encoders[mid](ms, t, st)

    def heartbeat_msg(self, maker, custom_mode: int, armed: bool):
        """A HEARTBEAT of this vehicle's identity, made with pymavlink MAVLink object ``maker``."""
        base = P.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (P.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
        return maker.heartbeat_encode(P.MAV_TYPE_FIXED_WING,
                                      P.MAV_AUTOPILOT_PX4 if self.vehicle.px4 else P.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                      base, custom_mode, P.MAV_STATE_ACTIVE if armed else P.MAV_STATE_STANDBY)

    def _heartbeat(self, ms, t, st):
        v = self.vehicle
        base = P.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (P.MAV_MODE_FLAG_SAFETY_ARMED if v.armed else 0)
        status = P.MAV_STATE_EMERGENCY if v.aircraft_end is not None else \
            P.MAV_STATE_ACTIVE if v.armed else P.MAV_STATE_STANDBY
        self.conn.mav.heartbeat_send(P.MAV_TYPE_FIXED_WING,
                                     P.MAV_AUTOPILOT_PX4 if v.px4 else P.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                     base, v.custom_mode, status)

    def _attitude(self, ms, t, st):
        if self._frozen:
            i = min(self._frozen)
            self.shim.count(i)
            self.conn.mav.attitude_send(ms, *self._frozen[i])
        else:
            self.conn.mav.attitude_send(ms, st.roll_rad, st.pitch_rad, st.yaw_rad, st.roll_rate_rad_s,
                                        st.pitch_rate_rad_s, st.yaw_rate_rad_s)

    def _global_position_int(self, ms, t, st):
        lat, lon, alt = self.vehicle.geodetic(st.north_m, st.east_m, st.down_m)
        self.conn.mav.global_position_int_send(ms, lat, lon, alt, int(round(-st.down_m * 1000.0)),
                                               _cms(st.v_north_m_s), _cms(st.v_east_m_s), _cms(st.v_down_m_s),
                                               int(round(math.degrees(st.yaw_rad) % 360.0 * 100.0)) % 36000)

    def _local_position_ned(self, ms, t, st):
        self.conn.mav.local_position_ned_send(ms, st.north_m, st.east_m, st.down_m, st.v_north_m_s,
                                              st.v_east_m_s, st.v_down_m_s)

    def _vfr_hud(self, ms, t, st):
        v = self.vehicle
        heading = int(round(math.degrees(st.yaw_rad) % 360.0)) % 360
        throttle = v.throttle()
        throttle = 0.0 if throttle < 0.0 else 1.0 if throttle > 1.0 else throttle
        self.conn.mav.vfr_hud_send(st.airspeed_m_s, st.ground_speed_m_s, heading, int(round(throttle * 100.0)),
                                   v.home[2] - st.down_m, -st.v_down_m_s)

    def _wind(self, ms, t, st):
        wn, we = st.wind_north_m_s, st.wind_east_m_s
        speed = math.hypot(wn, we)
        direction = math.degrees(math.atan2(-we, -wn)) % 360.0 if speed > 0 else 0.0
        self.conn.mav.wind_send(direction, speed, st.wind_down_m_s)

    def _sys_status(self, ms, t, st):
        self.conn.mav.sys_status_send(_SENSORS, _SENSORS, _SENSORS, 100, 12600, 500, 100, 0, 0, 0, 0, 0, 0)

    def _nav_controller_output(self, ms, t, st):
        v = self.vehicle
        cmd = v.last_cmd
        roll = cmd.roll_rad if cmd is not None else 0.0
        pitch = cmd.pitch_rad if cmd is not None else 0.0
        cn, ce = v.loiter_center
        dn, de = cn - st.north_m, ce - st.east_m
        dist = math.hypot(dn, de)
        bearing = int(round(math.degrees(math.atan2(de, dn)))) % 360
        self.conn.mav.nav_controller_output_send(math.degrees(roll), math.degrees(pitch),
                                                 int(round(math.degrees(st.yaw_rad))) % 360, bearing,
                                                 int(min(max(round(dist), 0), 65535)), v.loiter_alt - st.altitude_m,
                                                 v.airspeed_cmd - st.airspeed_m_s, dist - v.loiter_radius_m)

    def _system_time(self, ms, t, st):
        # UNIX time (a GPS-synced clock: it goes on through a reboot) and the boot clock
        self.conn.mav.system_time_send(self.unix0_us + int(round(t * 1e6)), self.stamp(P.MSG_SYSTEM_TIME, t))

    def _home_position(self, ms, t, st):
        lat, lon, alt = self.vehicle.geodetic(0.0, 0.0, 0.0)
        self.conn.mav.home_position_send(lat, lon, alt, 0.0, 0.0, 0.0, (1.0, 0.0, 0.0, 0.0), 0.0, 0.0, 0.0,
                                         int(round((t - self.vehicle.boot_t0) * 1e6)))

    def _gps_global_origin(self, ms, t, st):
        lat, lon, alt = self.vehicle.geodetic(0.0, 0.0, 0.0)       # the EKF origin: home
        self.conn.mav.gps_global_origin_send(lat, lon, alt, int(round(t * 1e6)))

    def _autopilot_version(self, ms, t, st):
        self.conn.mav.autopilot_version_send(self.capabilities, 0, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 0)

    def _mission_current(self, ms, t, st):
        if self.missions is not None:
            self.missions.send_current(counted=False)

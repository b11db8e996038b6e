"""MAVLink telemetry logs (``.tlog``) -> :class:`~uavguide.replay.record.RecordedFlight`.

Read with pymavlink's tlog reader (``mavutil.mavlogfile``, what ``mavlink_connection`` opens for
a tlog), whatever the file is called.  Each message's ``_timestamp`` is the tlog's own stamp,
UTC seconds; ``t_s = 0`` is the first message, ``t0_unix_s`` its stamp.

Who the vehicle is: the system of the first HEARTBEAT from component 1 (the autopilot) whose
``type`` is not a GCS, onboard controller, gimbal or ADS-B receiver and whose ``autopilot`` is
not MAV_AUTOPILOT_INVALID (``system_id=`` picks another).  Vehicle messages are taken from that
system's component 1 only, so a ground station's or a companion computer's HEARTBEAT never
sets the mode.  SET_ATTITUDE_TARGET is taken from any other sender, addressed to the vehicle
(``target_system`` the vehicle or 0).

Field by field (MAVLink common / ardupilotmega definitions):

* position: GLOBAL_POSITION_INT ``lat``, ``lon`` (degE7), ``alt`` (mm above MSL) -> NED about
  the origin; velocity ``vx``, ``vy``, ``vz`` (cm/s, NED).  Without it, LOCAL_POSITION_NED
  ``x``, ``y``, ``z`` (m) and ``vx``, ``vy``, ``vz`` (m/s), NED about the EKF origin.
* origin: GPS_GLOBAL_ORIGIN (the EKF origin: ``latitude``, ``longitude`` degE7, ``altitude``
  mm MSL), else the last HOME_POSITION (same units), else the first GLOBAL_POSITION_INT fix.
* attitude: ATTITUDE ``roll``, ``pitch``, ``yaw`` (rad), ``rollspeed``, ``pitchspeed``,
  ``yawspeed`` (rad/s, body).
* airspeed: VFR_HUD ``airspeed`` (m/s).
* wind: WIND (ardupilotmega) ``direction`` (deg, where the wind comes FROM), ``speed`` (m/s),
  ``speed_z`` (m/s, taken as the NED down component, as ArduPilot fills it from its wind
  vector) -> north = -speed cos(direction), east = -speed sin(direction); else WIND_COV
  ``wind_x``, ``wind_y``, ``wind_z`` (m/s NED, what PX4 sends).
* mode: HEARTBEAT ``custom_mode`` named by pymavlink's mode maps (``mavutil.mode_string_v10``:
  ArduPilot's per-vehicle-type tables, PX4's main/sub modes).
* commands, in order of preference: SET_ATTITUDE_TARGET ``q`` (sent to the vehicle; ignored when
  ``type_mask`` bit 7, attitude ignore, is set), ATTITUDE_TARGET ``q`` (the vehicle's own
  report), NAV_CONTROLLER_OUTPUT ``nav_roll``, ``nav_pitch`` (deg).  Quaternions (w, x, y, z)
  -> Z-Y-X Euler roll and pitch.
"""

from __future__ import annotations

import contextlib
import io
import os

import numpy as np

from uavguide.geometry.geodesy import geodetic_to_ned
from uavguide.replay.record import (GAP_THRESHOLD_S, MIN_MOTION_M, CommandTrack, CorruptLogError,
                                    GeodeticOrigin, LogSource, NoFlightError, RecordedFlight,
                                    Series, assemble_flight, quaternion_to_euler_arrays,
                                    wind_from_direction_to_ned)

AUTOPILOT_COMPONENT = 1
_NOT_A_VEHICLE_TYPES = {6, 18, 26, 27}       # MAV_TYPE GCS, ONBOARD_CONTROLLER, GIMBAL, ADSB
_MAV_AUTOPILOT_INVALID = 8
_WANTED = {"HEARTBEAT", "GLOBAL_POSITION_INT", "LOCAL_POSITION_NED", "ATTITUDE", "VFR_HUD", "WIND",
           "WIND_COV", "HOME_POSITION", "GPS_GLOBAL_ORIGIN", "SET_ATTITUDE_TARGET", "ATTITUDE_TARGET",
           "NAV_CONTROLLER_OUTPUT"}
_ATTITUDE_IGNORE = 128                       # SET_ATTITUDE_TARGET / ATTITUDE_TARGET type_mask bit 7


def _is_vehicle_heartbeat(m) -> bool:
    return (m.get_srcComponent() == AUTOPILOT_COMPONENT and m.type not in _NOT_A_VEHICLE_TYPES
            and m.autopilot != _MAV_AUTOPILOT_INVALID)


def _read_messages(name: str):
    """(messages of the wanted types, first stamp, bytes parsed, bad-data count)."""
    from pymavlink import mavutil

    size = os.path.getsize(name)
    out = []
    first_t = None
    used = 0
    bad = 0
    conn = mavutil.mavlogfile(name, robust_parsing=True)
    try:
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            for _ in range(size + 16):              # every message consumes at least one byte
                m = conn.recv_msg()
                if m is None:
                    break
                mtype = m.get_type()
                if mtype == "BAD_DATA":
                    bad += 1
                    continue
                used += 8 + len(m.get_msgbuf())
                if first_t is None:
                    first_t = float(m._timestamp)
                if mtype in _WANTED:
                    out.append(m)
    finally:
        conn.close()
    return out, first_t, used, bad, size


_TIMED = ("ATTITUDE", "GLOBAL_POSITION_INT", "LOCAL_POSITION_NED")


def _vehicle_clock(timed) -> tuple[float, float] | None:
    """(rate, offset) with vehicle time = rate x tlog stamp + offset, fitted to the vehicle's
    time-stamped messages; None (the tlog's stamps are used) when there are too few, or the
    boot clock restarted or jumped (a reboot: no single line fits within 0.2 s)."""
    if len(timed) < 20:
        return None
    wall = np.array([float(m._timestamp) for m in timed])
    boot = np.array([m.time_boot_ms / 1000.0 for m in timed])
    order = np.argsort(wall, kind="stable")
    wall, boot = wall[order], boot[order]
    if np.ptp(wall) < 1.0 or np.any(np.diff(boot) < -1.0):
        return None
    a, b = np.polyfit(wall - wall[0], boot, 1)
    if not (0.05 < a < 100.0) or np.max(np.abs(a * (wall - wall[0]) + b - boot)) > 0.2 * max(1.0, a):
        return None
    return float(a), float(b - a * wall[0])


def read_tlog(path, *, system_id: int | None = None, min_motion_m: float = MIN_MOTION_M,
              gap_threshold_s: float = GAP_THRESHOLD_S) -> RecordedFlight:
    """The flight of one vehicle in a tlog (see the module docstring for the mapping)."""
    name = os.fspath(path)
    msgs, first_t, used, bad, size = _read_messages(name)
    if first_t is None:
        raise CorruptLogError(f"{name}: no MAVLink message could be read from the tlog", name)
    notes = []
    if used < size:
        notes.append(f"{size - used} of {size} bytes were not complete MAVLink records "
                     f"({bad} bad-data stretches): a cut or damaged file, read up to the damage")
    if system_id is None:
        hb = next((m for m in msgs if m.get_type() == "HEARTBEAT" and _is_vehicle_heartbeat(m)), None)
        if hb is not None:
            system_id = hb.get_srcSystem()
        else:
            pos = next((m for m in msgs if m.get_type() in ("GLOBAL_POSITION_INT", "LOCAL_POSITION_NED")
                        and m.get_srcComponent() == AUTOPILOT_COMPONENT), None)
            if pos is None:
                raise NoFlightError(f"{name}: no flight to replay: no autopilot HEARTBEAT and no "
                                    "position message from an autopilot (component 1)", name, 0.0)
            system_id = pos.get_srcSystem()
            notes.append(f"no autopilot HEARTBEAT: the vehicle is system {system_id}, the sender of "
                         "the first position; no flight modes")

    def vehicle(m) -> bool:
        return m.get_srcSystem() == system_id and m.get_srcComponent() == AUTOPILOT_COMPONENT

    by: dict[str, list] = {k: [] for k in _WANTED}
    for m in msgs:
        mtype = m.get_type()
        if mtype == "SET_ATTITUDE_TARGET":
            if not vehicle(m) and m.target_system in (0, system_id):
                by[mtype].append(m)
        elif vehicle(m):
            by[mtype].append(m)

    # the vehicle's own clock (time_boot_ms), the one its control loops and the companion's
    # cycles run on: a sped-up SITL or a slow link make the tlog's wall stamps another clock
    clock = _vehicle_clock([m for k in _TIMED for m in by.get(k, [])])
    if clock is not None:
        rate, offset = clock
        if abs(rate - 1.0) > 0.01:
            notes.append(f"times are the vehicle's clock (time_boot_ms), which ran {rate:.2f}x the tlog's wall "
                         f"clock")

    def ts(lst) -> np.ndarray:
        if clock is None:
            return np.array([float(m._timestamp) for m in lst], dtype=float)
        return np.array([m.time_boot_ms / 1000.0 if m.get_type() in _TIMED and vehicle(m)
                         else rate * float(m._timestamp) + offset for m in lst], dtype=float)

    def col(lst, attr, scale=1.0) -> np.ndarray:
        return np.array([float(getattr(m, attr)) for m in lst], dtype=float) * scale

    fields: dict[str, str] = {}
    # ---- origin
    origin = None
    if by["GPS_GLOBAL_ORIGIN"]:
        o = by["GPS_GLOBAL_ORIGIN"][0]
        origin = GeodeticOrigin(o.latitude * 1e-7, o.longitude * 1e-7, o.altitude * 1e-3,
                                "EKF origin (GPS_GLOBAL_ORIGIN)")
    elif by["HOME_POSITION"]:
        homes = by["HOME_POSITION"]
        o = homes[-1]
        origin = GeodeticOrigin(o.latitude * 1e-7, o.longitude * 1e-7, o.altitude * 1e-3,
                                "home (the last HOME_POSITION)")
        if len({(h.latitude, h.longitude, h.altitude) for h in homes}) > 1:
            notes.append(f"the home moved ({len(homes)} HOME_POSITION messages): the last is the origin")
    # ---- position and velocity
    velocity = None
    gpi = [m for m in by["GLOBAL_POSITION_INT"] if not (m.lat == 0 and m.lon == 0)]
    if gpi:
        lat = col(gpi, "lat", 1e-7)
        lon = col(gpi, "lon", 1e-7)
        alt = col(gpi, "alt", 1e-3)
        if origin is None:
            origin = GeodeticOrigin(float(lat[0]), float(lon[0]), float(alt[0]),
                                    "first fix (GLOBAL_POSITION_INT)")
        n, e, d = geodetic_to_ned(lat, lon, alt, origin.lat_deg, origin.lon_deg, origin.alt_msl_m)
        t = ts(gpi)
        position = Series(t, {"north_m": n, "east_m": e, "down_m": d})
        velocity = Series(t, {"v_north_m_s": col(gpi, "vx", 0.01), "v_east_m_s": col(gpi, "vy", 0.01),
                              "v_down_m_s": col(gpi, "vz", 0.01)})
        fields.update(position="GLOBAL_POSITION_INT.lat/lon/alt", velocity="GLOBAL_POSITION_INT.vx/vy/vz")
    elif by["LOCAL_POSITION_NED"]:
        lp = by["LOCAL_POSITION_NED"]
        t = ts(lp)
        position = Series(t, {"north_m": col(lp, "x"), "east_m": col(lp, "y"), "down_m": col(lp, "z")})
        velocity = Series(t, {"v_north_m_s": col(lp, "vx"), "v_east_m_s": col(lp, "vy"),
                              "v_down_m_s": col(lp, "vz")})
        fields.update(position="LOCAL_POSITION_NED.x/y/z", velocity="LOCAL_POSITION_NED.vx/vy/vz")
        if by["GPS_GLOBAL_ORIGIN"]:
            pass                                  # LOCAL_POSITION_NED is about the EKF origin
        elif origin is not None:
            notes.append("LOCAL_POSITION_NED is about the EKF origin, which the log does not give: "
                         "the positions are in the autopilot's local frame, not about the home")
            origin = None
    else:
        position = Series(np.zeros(0), {"north_m": np.zeros(0), "east_m": np.zeros(0),
                                        "down_m": np.zeros(0)})
    # ---- attitude, rates
    att = by["ATTITUDE"]
    attitude = rates = None
    if att:
        attitude = Series(ts(att), {"roll_rad": col(att, "roll"), "pitch_rad": col(att, "pitch"),
                                    "yaw_rad": col(att, "yaw")})
        rates = Series(ts(att), {"roll_rate_rad_s": col(att, "rollspeed"),
                                 "pitch_rate_rad_s": col(att, "pitchspeed"),
                                 "yaw_rate_rad_s": col(att, "yawspeed")})
        fields.update(attitude="ATTITUDE.roll/pitch/yaw", rates="ATTITUDE.rollspeed/pitchspeed/yawspeed")
    airspeed = None
    if by["VFR_HUD"]:
        airspeed = Series(ts(by["VFR_HUD"]), {"airspeed_m_s": col(by["VFR_HUD"], "airspeed")})
        fields["airspeed_m_s"] = "VFR_HUD.airspeed"
    wind = None
    if by["WIND"]:
        w = by["WIND"]
        wn, we = wind_from_direction_to_ned(col(w, "direction"), col(w, "speed"))
        wind = Series(ts(w), {"wind_north_m_s": wn, "wind_east_m_s": we,
                              "wind_down_m_s": col(w, "speed_z")})
        fields["wind"] = "WIND.direction (from)/speed/speed_z"
    elif by["WIND_COV"]:
        w = by["WIND_COV"]
        wind = Series(ts(w), {"wind_north_m_s": col(w, "wind_x"), "wind_east_m_s": col(w, "wind_y"),
                              "wind_down_m_s": col(w, "wind_z")})
        fields["wind"] = "WIND_COV.wind_x/wind_y/wind_z"
    # ---- modes
    modes = None
    hbs = [m for m in by["HEARTBEAT"] if _is_vehicle_heartbeat(m)]
    if hbs:
        from pymavlink import mavutil

        modes = (ts(hbs), [mavutil.mode_string_v10(m) for m in hbs])
        fields["mode"] = "HEARTBEAT.custom_mode (pymavlink mode maps)"
    # ---- commands
    commands = []
    for mtype in ("SET_ATTITUDE_TARGET", "ATTITUDE_TARGET"):
        lst = [m for m in by[mtype] if not (m.type_mask & _ATTITUDE_IGNORE)]
        if lst:
            q = np.array([list(m.q) for m in lst], dtype=float)
            r, p, _ = quaternion_to_euler_arrays(q[:, 0], q[:, 1], q[:, 2], q[:, 3])
            commands.append(CommandTrack(f"{mtype}.q", ts(lst), r, p))
    if by["NAV_CONTROLLER_OUTPUT"]:
        nco = by["NAV_CONTROLLER_OUTPUT"]
        commands.append(CommandTrack("NAV_CONTROLLER_OUTPUT.nav_roll/nav_pitch", ts(nco),
                                     np.radians(col(nco, "nav_roll")), np.radians(col(nco, "nav_pitch"))))
    start = first_t if clock is None else rate * first_t + offset
    return assemble_flight(
        LogSource(name, "tlog", None, fields), log_start_s=start, t0_unix_s=first_t,
        position=position, origin=origin, velocity=velocity, attitude=attitude, rates=rates,
        airspeed=airspeed, wind=wind, modes=modes, commands=commands, notes=notes,
        no_position_reason=f"no GLOBAL_POSITION_INT or LOCAL_POSITION_NED from system {system_id} "
                           "component 1",
        min_motion_m=min_motion_m, gap_threshold_s=gap_threshold_s)


__all__ = ["read_tlog"]

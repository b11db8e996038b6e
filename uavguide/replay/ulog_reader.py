"""PX4 ULog files (``.ulg``) -> :class:`~uavguide.replay.record.RecordedFlight`.

Parsed with pyulog (``pyulog.ULog``; BSD-3-Clause, used as a library), whatever the file is
called.  The file format (PX4's "ULog File Format" page): a 16-byte header (magic
``ULog\\x01\\x12\\x35``, version, start time in us), a definitions section (flag bits ``B``,
formats ``F``, info ``I``/``M``, parameters ``P``/``Q``) and a data section (subscriptions
``A``, data ``D``, log strings ``L``/``C``, dropouts ``O``, sync ``S``); each message is
``uint16 size, uint8 type, payload``.  Before handing the file to pyulog the definitions are
walked here (bounded) so that a file that only *starts* like a ULog is refused at once.

Times: each topic's ``timestamp`` (us since boot); ``t_s = 0`` at the header's start time,
``clock_offset_s`` is that time in s; ``t0_unix_s`` from the first GPS sample
(``vehicle_gps_position`` or ``sensor_gps``) with ``time_utc_usec`` set: its UTC minus its
``timestamp``.  Instance 0 of every topic.

Field by field (PX4 uORB message definitions):

* position: ``vehicle_local_position`` ``x``, ``y``, ``z`` (m, NED about its reference
  ``ref_lat``, ``ref_lon`` (deg), ``ref_alt`` (m MSL)); north/east NaN where ``xy_valid`` is
  false, down where ``z_valid`` is false.  Origin: the first valid reference (the EKF origin;
  valid when ``xy_global`` is set, or, in logs without that field, when it is finite and not
  0, 0); samples logged about a later reference (an EKF origin reset) are moved onto the
  first.  Without a valid reference: ``vehicle_global_position`` ``lat``, ``lon`` (deg),
  ``alt`` (m MSL) about ``home_position`` (``lat``, ``lon``, ``alt``) or else its first fix;
  without either, the local frame with no geodetic origin.
* velocity: ``vehicle_local_position`` ``vx``, ``vy``, ``vz`` (m/s NED; NaN where
  ``v_xy_valid`` / ``v_z_valid`` are false).
* attitude: ``vehicle_attitude`` ``q`` (w, x, y, z; rotation body FRD -> NED) -> Z-Y-X Euler.
  Rates: ``vehicle_angular_velocity`` ``xyz`` (rad/s body), or the ``rollspeed``,
  ``pitchspeed``, ``yawspeed`` of older ``vehicle_attitude``.
* airspeed: ``airspeed_validated`` ``true_airspeed_m_s``, else ``airspeed``
  ``true_airspeed_m_s`` (m/s).
* wind: ``wind`` (or the older ``wind_estimate``) ``windspeed_north``, ``windspeed_east``
  (m/s, towards); no vertical wind (NaN).
* mode: ``vehicle_status`` ``nav_state`` named by :data:`NAV_STATE_NAMES` (the
  ``NAVIGATION_STATE_*`` constants of PX4's ``vehicle_status.msg``; logs of old PX4 versions
  used some now-free numbers (6-9, 11, 16) for other modes).
* commands: ``vehicle_attitude_setpoint`` ``q_d`` -> roll, pitch (or ``roll_body``,
  ``pitch_body`` in rad where there is no ``q_d``).
"""

from __future__ import annotations

import contextlib
import io
import os
import struct

import numpy as np

from uavguide.geometry.geodesy import geodetic_to_ned, ned_to_geodetic
from uavguide.replay.record import (GAP_THRESHOLD_S, MIN_MOTION_M, CommandTrack, CorruptLogError,
                                    GeodeticOrigin, LogSource, RecordedFlight, ReplayLogError,
                                    Series, assemble_flight, quaternion_to_euler_arrays)

#: PX4 vehicle_status.nav_state values (NAVIGATION_STATE_* without the prefix)
NAV_STATE_NAMES = {
    0: "MANUAL", 1: "ALTCTL", 2: "POSCTL", 3: "AUTO_MISSION", 4: "AUTO_LOITER", 5: "AUTO_RTL",
    6: "POSITION_SLOW", 8: "ALTITUDE_CRUISE", 10: "ACRO", 12: "DESCEND", 13: "TERMINATION",
    14: "OFFBOARD", 15: "STAB", 17: "AUTO_TAKEOFF", 18: "AUTO_LAND", 19: "AUTO_FOLLOW_TARGET",
    20: "AUTO_PRECLAND", 21: "ORBIT", 22: "AUTO_VTOL_TAKEOFF",
    **{22 + k: f"EXTERNAL{k}" for k in range(1, 9)},
}
TOPICS = ["vehicle_local_position", "vehicle_global_position", "home_position", "vehicle_attitude",
          "vehicle_angular_velocity", "airspeed_validated", "airspeed", "wind", "wind_estimate",
          "vehicle_status", "vehicle_attitude_setpoint", "vehicle_gps_position", "sensor_gps"]
_DEFINITION_TYPES = set(b"BFIMPQ")
_SECTION_END_TYPES = set(b"ALC")
_MAX_DEFINITIONS = 200_000
_MAX_UNKNOWN_TYPES = 3


def nav_state_name(v: int) -> str:
    return NAV_STATE_NAMES.get(int(v), f"NAV_STATE_{int(v)}")


def check_definitions(name: str) -> None:
    """Walk the header and definitions section; :class:`CorruptLogError` when they are not a
    ULog's (a bad header, message types that do not exist, a format that is not text)."""
    with open(name, "rb") as f:
        head = f.read(16)
        if len(head) < 16:
            raise CorruptLogError(f"{name}: ULog cut inside its 16-byte header", name)
        unknown = 0
        for _ in range(_MAX_DEFINITIONS):
            hdr = f.read(3)
            if len(hdr) < 3:
                raise CorruptLogError(f"{name}: ULog cut in its definitions section (no logged "
                                      "data)", name)
            size, mtype = struct.unpack("<HB", hdr)
            if mtype in _SECTION_END_TYPES:
                return
            payload = f.read(size)
            if len(payload) < size:
                raise CorruptLogError(f"{name}: ULog cut in its definitions section (no logged "
                                      "data)", name)
            if mtype == ord("F") and b":" not in payload:
                raise CorruptLogError(f"{name}: damaged ULog: a format definition at byte "
                                      f"{f.tell() - size - 3} is not 'name:fields'", name)
            if mtype not in _DEFINITION_TYPES:
                unknown += 1
                if unknown > _MAX_UNKNOWN_TYPES:
                    raise CorruptLogError(f"{name}: damaged ULog: message types that do not exist "
                                          f"in its definitions section (byte {f.tell() - size - 3})",
                                          name)
        raise CorruptLogError(f"{name}: damaged ULog: more than {_MAX_DEFINITIONS} definitions", name)


def _topic(u, name: str) -> dict[str, np.ndarray] | None:
    for d in u.data_list:
        if d.name == name and d.multi_id == 0 and len(d.data.get("timestamp", ())) > 0:
            return d.data
    return None


def _f(data, key, n) -> np.ndarray:
    v = data.get(key)
    return np.asarray(v, dtype=float) if v is not None else np.full(n, np.nan)


def _flag(data, key, n) -> np.ndarray:
    v = data.get(key)
    return np.asarray(v).astype(bool) if v is not None else np.ones(n, dtype=bool)


def read_ulog(path, *, min_motion_m: float = MIN_MOTION_M,
              gap_threshold_s: float = GAP_THRESHOLD_S) -> RecordedFlight:
    """The flight in a PX4 ULog (mapping: the module docstring)."""
    name = os.fspath(path)
    try:
        from pyulog import ULog
    except ImportError:
        raise ReplayLogError(f"{name}: reading a PX4 ULog needs the pyulog package "
                             "(pip install pyulog)", name) from None
    check_definitions(name)
    sink = io.StringIO()
    with contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink):
        u = ULog(name, message_name_filter_list=TOPICS, disable_str_exceptions=True)
    notes = []
    if u.file_corruption:
        notes.append("pyulog found corrupt or cut data and read around it")
    log_start = float(u.start_timestamp) * 1e-6
    fields: dict[str, str] = {}

    def ts(d) -> np.ndarray:
        return np.asarray(d["timestamp"], dtype=float) * 1e-6

    # ---- UTC
    t0_unix = None
    for gname in ("vehicle_gps_position", "sensor_gps"):
        g = _topic(u, gname)
        if g is not None and "time_utc_usec" in g:
            utc = np.asarray(g["time_utc_usec"], dtype=float)
            ok = np.nonzero(utc > 0)[0]
            if ok.size:
                i = ok[0]
                t0_unix = utc[i] * 1e-6 - (float(g["timestamp"][i]) * 1e-6 - log_start)
                break
    # ---- position, velocity, origin
    lp = _topic(u, "vehicle_local_position")
    gp = _topic(u, "vehicle_global_position")
    origin = None
    velocity = None
    position = Series(np.zeros(0), {})
    why_none = "no vehicle_local_position or vehicle_global_position"
    if lp is not None:
        n_lp = lp["timestamp"].size
        t = ts(lp)
        x, y, z = _f(lp, "x", n_lp), _f(lp, "y", n_lp), _f(lp, "z", n_lp)
        xy_ok, z_ok = _flag(lp, "xy_valid", n_lp), _flag(lp, "z_valid", n_lp)
        rlat, rlon, ralt = _f(lp, "ref_lat", n_lp), _f(lp, "ref_lon", n_lp), _f(lp, "ref_alt", n_lp)
        ref_ok = np.isfinite(rlat) & np.isfinite(rlon) & np.isfinite(ralt) & ~((rlat == 0) & (rlon == 0))
        if "xy_global" in lp:
            ref_ok &= np.asarray(lp["xy_global"]).astype(bool)
        velocity = Series(t, {
            "v_north_m_s": np.where(_flag(lp, "v_xy_valid", n_lp), _f(lp, "vx", n_lp), np.nan),
            "v_east_m_s": np.where(_flag(lp, "v_xy_valid", n_lp), _f(lp, "vy", n_lp), np.nan),
            "v_down_m_s": np.where(_flag(lp, "v_z_valid", n_lp), _f(lp, "vz", n_lp), np.nan)})
        fields["velocity"] = "vehicle_local_position.vx/vy/vz"
        n = np.where(xy_ok, x, np.nan)
        e = np.where(xy_ok, y, np.nan)
        d = np.where(z_ok, z, np.nan)
        if ref_ok.any():
            i0 = int(np.argmax(ref_ok))
            origin = GeodeticOrigin(float(rlat[i0]), float(rlon[i0]), float(ralt[i0]),
                                    "EKF origin (vehicle_local_position.ref_lat/ref_lon/ref_alt)")
            keep = ref_ok
            refs = np.stack([rlat, rlon, ralt], axis=1)
            moved = keep & np.any(refs != refs[i0], axis=1)
            if moved.any():
                for ref in np.unique(refs[moved], axis=0):
                    sel = moved & np.all(refs == ref, axis=1)
                    la, lo, al = ned_to_geodetic(np.nan_to_num(x[sel]), np.nan_to_num(y[sel]),
                                                 np.nan_to_num(z[sel]), *ref)
                    nn, ee, dd = geodetic_to_ned(la, lo, al, origin.lat_deg, origin.lon_deg,
                                                 origin.alt_msl_m)
                    n[sel] = np.where(xy_ok[sel], nn, np.nan)
                    e[sel] = np.where(xy_ok[sel], ee, np.nan)
                    d[sel] = np.where(z_ok[sel], dd, np.nan)
                notes.append(f"the EKF origin moved {len(np.unique(refs[moved], axis=0))} time(s): "
                             "those samples were moved onto the first origin")
            if not keep.all():
                notes.append(f"{int((~keep).sum())} vehicle_local_position samples logged before its "
                             "reference (the EKF origin) was valid are left out")
            position = Series(t[keep], {"north_m": n[keep], "east_m": e[keep], "down_m": d[keep]})
            fields["position"] = "vehicle_local_position.x/y/z"
        elif gp is None:
            position = Series(t, {"north_m": n, "east_m": e, "down_m": d})
            fields["position"] = "vehicle_local_position.x/y/z (no reference)"
            notes.append("vehicle_local_position has no valid reference and there is no global "
                         "position: the local frame, no geodetic origin")
        if not xy_ok.any():
            why_none = "vehicle_local_position.xy_valid is never set"
    if origin is None and gp is not None:
        n_gp = gp["timestamp"].size
        lat, lon, alt = _f(gp, "lat", n_gp), _f(gp, "lon", n_gp), _f(gp, "alt", n_gp)
        ok = np.isfinite(lat) & np.isfinite(lon) & np.isfinite(alt) & ~((lat == 0) & (lon == 0))
        if ok.any():
            home = _topic(u, "home_position")
            if home is not None:
                hl = [float(np.asarray(home[k], dtype=float)[0]) for k in ("lat", "lon", "alt")]
                if all(np.isfinite(hl)) and not (hl[0] == 0 and hl[1] == 0):
                    origin = GeodeticOrigin(hl[0], hl[1], hl[2], "home (home_position)")
            if origin is None:
                i0 = int(np.argmax(ok))
                origin = GeodeticOrigin(float(lat[i0]), float(lon[i0]), float(alt[i0]),
                                        "first fix (vehicle_global_position)")
            nn, ee, dd = geodetic_to_ned(lat[ok], lon[ok], alt[ok], origin.lat_deg, origin.lon_deg,
                                         origin.alt_msl_m)
            position = Series(ts(gp)[ok], {"north_m": nn, "east_m": ee, "down_m": dd})
            fields["position"] = "vehicle_global_position.lat/lon/alt"
        else:
            why_none = "vehicle_global_position has no fix"
    # ---- attitude and rates
    attitude = rates = None
    va = _topic(u, "vehicle_attitude")
    if va is not None and "q[0]" in va:
        r, p, yw = quaternion_to_euler_arrays(va["q[0]"], va["q[1]"], va["q[2]"], va["q[3]"])
        attitude = Series(ts(va), {"roll_rad": r, "pitch_rad": p, "yaw_rad": yw})
        fields["attitude"] = "vehicle_attitude.q"
    av = _topic(u, "vehicle_angular_velocity")
    if av is not None and "xyz[0]" in av:
        rates = Series(ts(av), {"roll_rate_rad_s": _f(av, "xyz[0]", 0), "pitch_rate_rad_s": _f(av, "xyz[1]", 0),
                                "yaw_rate_rad_s": _f(av, "xyz[2]", 0)})
        fields["rates"] = "vehicle_angular_velocity.xyz"
    elif va is not None and "rollspeed" in va:
        rates = Series(ts(va), {"roll_rate_rad_s": _f(va, "rollspeed", 0),
                                "pitch_rate_rad_s": _f(va, "pitchspeed", 0),
                                "yaw_rate_rad_s": _f(va, "yawspeed", 0)})
        fields["rates"] = "vehicle_attitude.rollspeed/pitchspeed/yawspeed"
    # ---- airspeed and wind
    airspeed = None
    for tname in ("airspeed_validated", "airspeed"):
        a = _topic(u, tname)
        if a is not None and "true_airspeed_m_s" in a:
            airspeed = Series(ts(a), {"airspeed_m_s": _f(a, "true_airspeed_m_s", 0)})
            fields["airspeed_m_s"] = f"{tname}.true_airspeed_m_s"
            break
    wind = None
    for tname in ("wind", "wind_estimate"):
        w = _topic(u, tname)
        if w is not None and "windspeed_north" in w:
            wind = Series(ts(w), {"wind_north_m_s": _f(w, "windspeed_north", 0),
                                  "wind_east_m_s": _f(w, "windspeed_east", 0)})
            fields["wind"] = f"{tname}.windspeed_north/windspeed_east"
            break
    # ---- modes
    modes = None
    vs = _topic(u, "vehicle_status")
    if vs is not None and "nav_state" in vs:
        modes = (ts(vs), [nav_state_name(v) for v in vs["nav_state"]])
        fields["mode"] = "vehicle_status.nav_state"
    # ---- commands
    commands = []
    sp = _topic(u, "vehicle_attitude_setpoint")
    if sp is not None:
        if "q_d[0]" in sp:
            r, p, _ = quaternion_to_euler_arrays(sp["q_d[0]"], sp["q_d[1]"], sp["q_d[2]"], sp["q_d[3]"])
            commands.append(CommandTrack("vehicle_attitude_setpoint.q_d", ts(sp), r, p))
        elif "roll_body" in sp:
            commands.append(CommandTrack("vehicle_attitude_setpoint.roll_body/pitch_body", ts(sp),
                                         _f(sp, "roll_body", 0), _f(sp, "pitch_body", 0)))
    if not u.data_list:
        raise CorruptLogError(f"{name}: the ULog holds no logged data (cut before its data?)", name)
    return assemble_flight(
        LogSource(name, "ulog", None, fields), log_start_s=log_start, t0_unix_s=t0_unix,
        position=position, origin=origin, velocity=velocity, attitude=attitude, rates=rates,
        airspeed=airspeed, wind=wind, modes=modes, commands=commands, notes=notes,
        no_position_reason=why_none, min_motion_m=min_motion_m, gap_threshold_s=gap_threshold_s)


__all__ = ["read_ulog", "check_definitions", "NAV_STATE_NAMES", "nav_state_name", "TOPICS"]

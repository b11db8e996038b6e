"""ArduPilot DataFlash binary logs (``.bin``) -> :class:`~uavguide.replay.record.RecordedFlight`.

Read with pymavlink's ``DFReader.DFReader_binary`` (what ``mavlink_connection`` opens for a
``.bin``), whatever the file is called.  The format: records ``A3 95 <type>`` + a body laid out
by that type's FMT record (type 128: ``Type`` B, ``Length`` B (whole record), ``Name`` char[4],
``Format`` char[16], ``Columns`` char[64]); pymavlink applies the format letters' scales
(``c`` int16 x 0.01, ``L`` int32 x 1e-7, ...).  Times are the records' ``TimeUS`` (microseconds
since boot); ``t_s = 0`` at the earliest TimeUS of the records read, ``clock_offset_s`` is that
TimeUS in seconds, and ``t0_unix_s`` comes from the first GPS record with a week number
(GPS time ``GWk`` weeks + ``GMS`` ms after 1980-01-06, minus the 18 s GPS-UTC leap offset in
force since 2017).

Field by field (ArduPilot's log message documentation); instance 0 of GPS, ARSP, IMU and EKF
core 0 (``C``) of XKF1/XKF2:

* position: POS ``Lat``, ``Lng`` (deg), ``Alt`` (m MSL) -> NED about the origin.
* origin: ORGN ``Type`` 0 (EKF origin: ``Lat``, ``Lng``, ``Alt``), else ORGN ``Type`` 1 (AHRS
  home), else the first POS fix.
* velocity: XKF1 (EKF3) or NKF1 (EKF2) ``VN``, ``VE``, ``VD`` (m/s); else GPS ``Spd`` (m/s),
  ``GCrs`` (deg from north), ``VZ`` (m/s, down positive as ArduPilot's NED GPS velocity).
* attitude: ATT ``Roll``, ``Pitch``, ``Yaw`` (deg -> rad); rates IMU ``GyrX/Y/Z`` (rad/s, body).
* airspeed: ARSP ``Airspeed`` (m/s).  Wind: XKF2/NKF2 ``VWN``, ``VWE`` (m/s, the EKF's wind
  velocity, towards); no vertical wind (NaN).
* mode: MODE ``ModeNum`` (or ``Mode``) named by pymavlink's mode map for the vehicle type the
  log's MSG/VER records give (``mavutil.mode_mapping_bynumber``).
* commands: CTUN ``NavRoll``, ``NavPitch`` (deg, the navigation controller's demand), then ATT
  ``DesRoll``, ``DesPitch`` (deg, the attitude controller's target).
* NTUN (navigation tuning: distances, bearings, target position) is not used.
"""

from __future__ import annotations

import contextlib
import io
import os
import struct
import sys
import tempfile
import threading
from typing import Any, cast

import numpy as np

from uavguide.geometry.geodesy import geodetic_to_ned
from uavguide.replay.record import (GAP_THRESHOLD_S, MIN_MOTION_M, CommandTrack, CorruptLogError,
                                    GeodeticOrigin, LogSource, RecordedFlight, Series,
                                    assemble_flight)

GPS_EPOCH_UNIX_S = 315_964_800          # 1980-01-06T00:00:00Z
GPS_UTC_LEAP_S = 18                     # GPS - UTC since 2017-01-01
_TYPES = {"POS", "ATT", "GPS", "XKF1", "NKF1", "XKF2", "NKF2", "ARSP", "CTUN", "MODE", "ORGN", "IMU",
          "MSG", "VER"}


def _instance(m, *names) -> int:
    for n in names:
        v = getattr(m, n, None)
        if v is not None:
            try:
                return int(v)
            except (TypeError, ValueError):
                return -1
    return 0


#: struct codes of the DataFlash format letters (ArduPilot's log format documentation)
_LETTER_SIZES = {"a": "64s", "b": "b", "B": "B", "h": "h", "H": "H", "i": "i", "I": "I", "f": "f",
                 "d": "d", "n": "4s", "N": "16s", "Z": "64s", "c": "h", "C": "H", "e": "i", "E": "I",
                 "L": "i", "M": "B", "q": "q", "Q": "Q", "g": "e"}
_FMT_RECORD = struct.Struct("<3sBB4s16s64s")            # head + Type, Length, Name, Format, Columns
_STDERR_LOCK = threading.Lock()


def check_first_format(name: str) -> None:
    """The file must start with a whole, sane FMT record (:class:`CorruptLogError` if not), so
    that bytes which only begin like a DataFlash log are refused before pymavlink scans them."""
    with open(name, "rb") as f:
        head = f.read(_FMT_RECORD.size)
    if len(head) < _FMT_RECORD.size:
        raise CorruptLogError(f"{name}: DataFlash log cut inside its first FMT record "
                              f"({len(head)} of {_FMT_RECORD.size} bytes)", name)
    _, _type, length, mname, letters, _cols = _FMT_RECORD.unpack(head)
    letters_s = letters.split(b"\0", 1)[0].decode("latin-1")
    name_s = mname.split(b"\0", 1)[0]
    ok = bool(letters_s) and all(c in _LETTER_SIZES for c in letters_s) and bool(name_s) and \
        all(0x20 < c < 0x7F for c in name_s)
    if ok:
        ok = length == 3 + struct.calcsize("<" + "".join(_LETTER_SIZES[c] for c in letters_s))
    if not ok:
        raise CorruptLogError(f"{name}: damaged DataFlash log: its first record is not a valid FMT "
                              "(message format) record", name)


@contextlib.contextmanager
def _quiet_native_stderr():
    """Collect what pymavlink's compiled indexer writes to the C-level stderr (one line per
    damaged byte) instead of letting it reach the terminal; yields a list that receives the
    number of lines.  Without a usable file descriptor 2 nothing is redirected."""
    counter = [0]
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError, AttributeError):
        yield counter
        return
    with _STDERR_LOCK, tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield counter
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            for block in iter(lambda: tmp.read(1 << 20), b""):
                counter[0] += block.count(b"\n")


def _read_records(name: str):
    from pymavlink import DFReader

    check_first_format(name)
    rows: dict[str, list] = {k: [] for k in _TYPES}
    sink = io.StringIO()
    with _quiet_native_stderr() as native, contextlib.redirect_stdout(sink), \
            contextlib.redirect_stderr(sink):
        dfr = DFReader.DFReader_binary(name, zero_time_base=True)
        try:
            for _ in range(dfr.data_len + 16):          # every record consumes >= 3 bytes
                m = dfr.recv_match(type=_TYPES)
                if m is None:
                    break
                t = getattr(m, "TimeUS", None)
                if t is None:
                    continue
                rows[m.get_type()].append(m)
            mav_type = dfr.mav_type
        finally:
            dfr.close()
    complaints = sum(1 for line in sink.getvalue().splitlines() if line.strip()) + native[0]
    return rows, mav_type, complaints


def read_dataflash(path, *, min_motion_m: float = MIN_MOTION_M,
                   gap_threshold_s: float = GAP_THRESHOLD_S) -> RecordedFlight:
    """The flight in an ArduPilot DataFlash ``.bin`` log (mapping: the module docstring)."""
    name = os.fspath(path)
    rows, mav_type, complaints = _read_records(name)
    if not any(rows.values()):
        raise CorruptLogError(f"{name}: no DataFlash record with a time (TimeUS) could be read: "
                              "cut before its data, or damaged", name)
    notes = []
    if complaints:
        notes.append(f"damaged or incomplete bytes: pymavlink complained {complaints} time(s) and "
                     "read around them (a cut or damaged file)")

    def ts(lst) -> np.ndarray:
        return np.array([float(m.TimeUS) * 1e-6 for m in lst], dtype=float)

    def col(lst, attr) -> np.ndarray:
        return np.array([float(getattr(m, attr, np.nan)) for m in lst], dtype=float)

    def inst0(kind, *names) -> list:
        lst = rows[kind]
        if not lst:
            return lst
        ids = sorted({_instance(m, *names) for m in lst})
        return [m for m in lst if _instance(m, *names) == ids[0]]

    log_start = min(float(m.TimeUS) * 1e-6 for lst in rows.values() for m in lst)
    fields: dict[str, str] = {}
    # ---- UTC
    t0_unix = None
    for g in rows["GPS"]:
        wk, ms = getattr(g, "GWk", 0), getattr(g, "GMS", 0)
        if wk and wk > 0:
            utc = GPS_EPOCH_UNIX_S + wk * 604_800 + ms * 1e-3 - GPS_UTC_LEAP_S
            t0_unix = utc - (float(g.TimeUS) * 1e-6 - log_start)
            break
    # ---- origin and position
    origin = None
    for want, label in ((0, "EKF origin (ORGN Type 0)"), (1, "home (ORGN Type 1)")):
        o = next((m for m in rows["ORGN"] if getattr(m, "Type", -1) == want), None)
        if o is not None and not (o.Lat == 0 and o.Lng == 0):
            origin = GeodeticOrigin(float(o.Lat), float(o.Lng), float(o.Alt), label)
            break
    pos = [m for m in rows["POS"] if not (m.Lat == 0 and m.Lng == 0)]
    if pos:
        lat, lon, alt = col(pos, "Lat"), col(pos, "Lng"), col(pos, "Alt")
        if origin is None:
            origin = GeodeticOrigin(float(lat[0]), float(lon[0]), float(alt[0]), "first fix (POS)")
        n, e, d = geodetic_to_ned(lat, lon, alt, origin.lat_deg, origin.lon_deg, origin.alt_msl_m)
        position = Series(ts(pos), {"north_m": n, "east_m": e, "down_m": d})
        fields["position"] = "POS.Lat/Lng/Alt"
    else:
        position = Series(np.zeros(0), {})
    # ---- velocity
    velocity = None
    for kind in ("XKF1", "NKF1"):
        k = inst0(kind, "C")
        if k:
            velocity = Series(ts(k), {"v_north_m_s": col(k, "VN"), "v_east_m_s": col(k, "VE"),
                                      "v_down_m_s": col(k, "VD")})
            fields["velocity"] = f"{kind}.VN/VE/VD"
            break
    if velocity is None:
        g = [m for m in inst0("GPS", "I") if getattr(m, "Status", 3) >= 3]
        if g:
            spd, crs = col(g, "Spd"), np.radians(col(g, "GCrs"))
            velocity = Series(ts(g), {"v_north_m_s": spd * np.cos(crs), "v_east_m_s": spd * np.sin(crs),
                                      "v_down_m_s": col(g, "VZ")})
            fields["velocity"] = "GPS.Spd/GCrs/VZ"
    # ---- attitude, rates, airspeed, wind
    attitude = None
    att = rows["ATT"]
    if att:
        attitude = Series(ts(att), {"roll_rad": np.radians(col(att, "Roll")),
                                    "pitch_rad": np.radians(col(att, "Pitch")),
                                    "yaw_rad": np.radians(col(att, "Yaw"))})
        fields["attitude"] = "ATT.Roll/Pitch/Yaw (deg)"
    rates = None
    imu = inst0("IMU", "I")
    if imu:
        rates = Series(ts(imu), {"roll_rate_rad_s": col(imu, "GyrX"), "pitch_rate_rad_s": col(imu, "GyrY"),
                                 "yaw_rate_rad_s": col(imu, "GyrZ")})
        fields["rates"] = "IMU.GyrX/GyrY/GyrZ"
    airspeed = None
    arsp = inst0("ARSP", "I")
    if arsp:
        airspeed = Series(ts(arsp), {"airspeed_m_s": col(arsp, "Airspeed")})
        fields["airspeed_m_s"] = "ARSP.Airspeed"
    wind = None
    for kind in ("XKF2", "NKF2"):
        k = inst0(kind, "C")
        if k:
            wind = Series(ts(k), {"wind_north_m_s": col(k, "VWN"), "wind_east_m_s": col(k, "VWE")})
            fields["wind"] = f"{kind}.VWN/VWE"
            break
    # ---- modes
    modes = None
    if rows["MODE"]:
        from pymavlink import mavutil

        mapping = mavutil.mode_mapping_bynumber(mav_type) or {}
        names = []
        for m in rows["MODE"]:
            num = getattr(m, "ModeNum", None)
            raw = getattr(m, "Mode", None)
            if isinstance(raw, str) and raw:
                names.append(raw.upper())
            else:
                num = num if num is not None else raw
                try:
                    num = int(cast(Any, num))         # (anything int() refuses: the except below)
                    names.append(mapping.get(num, f"Mode({num})"))
                except (TypeError, ValueError):
                    names.append("")
        modes = (ts(rows["MODE"]), names)
        fields["mode"] = "MODE.ModeNum (pymavlink mode map)"
    # ---- commands
    commands = []
    if rows["CTUN"]:
        c = rows["CTUN"]
        commands.append(CommandTrack("CTUN.NavRoll/NavPitch", ts(c), np.radians(col(c, "NavRoll")),
                                     np.radians(col(c, "NavPitch"))))
    if att and hasattr(att[0], "DesRoll"):
        commands.append(CommandTrack("ATT.DesRoll/DesPitch", ts(att), np.radians(col(att, "DesRoll")),
                                     np.radians(col(att, "DesPitch"))))
    return assemble_flight(
        LogSource(name, "dataflash", None, fields), log_start_s=log_start, t0_unix_s=t0_unix,
        position=position, origin=origin, velocity=velocity, attitude=attitude, rates=rates,
        airspeed=airspeed, wind=wind, modes=modes, commands=commands, notes=notes,
        no_position_reason="no POS record with a fix", min_motion_m=min_motion_m,
        gap_threshold_s=gap_threshold_s)


__all__ = ["read_dataflash", "GPS_EPOCH_UNIX_S", "GPS_UTC_LEAP_S"]

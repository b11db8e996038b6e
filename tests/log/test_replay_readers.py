"""The replay readers: uavguide MCAP, MAVLink tlog, ArduPilot DataFlash and PX4 ULog logs into
one RecordedFlight, and one clear LogError for anything else.

Every log here is written by the test itself, in the format's documented layout, from a known
trajectory (a 150 m circle flown at 15 m/s while climbing); what the reader gives back is
compared with that trajectory and with independent computations (pymap3d for geodetic <-> NED,
scipy's rotations for quaternion <-> Euler, a hand-worked wind case).  The two real PX4 sample
logs (vehicles that do not fly a path), when checked out beside the repository, must be refused
as "no flight".
"""

from __future__ import annotations

import datetime
import math
import os
import struct
import time
from pathlib import Path

import numpy as np
import pymap3d
import pytest
from scipy.spatial.transform import Rotation

from uavguide.errors import LogError
from uavguide.log.mcap_log import start_meta, write_flight_log
from uavguide.log.record import COMMAND_FIELDS, STATE_FIELDS, FlightLog, RunRecord
from uavguide.log.tlog import TlogWriter
from uavguide.replay import (CorruptLogError, Gap, NoFlightError, RecordedFlight, UnknownFormatError,
                             detect_format, read_flight, read_flights)
from uavguide.replay.record import wind_from_direction_to_ned
from uavguide.types import VehicleState
from repo_paths import SHARED_LOGS

HOME = (52.0, 5.0, 10.0)                     # lat deg, lon deg, alt m MSL
OTHER_HOME = (52.01, 5.02, 30.0)             # a second point: must NOT become the origin
T0_UNIX_S = 1_767_225_600.0                  # 2026-01-01T00:00:00Z
DURATION_S = 60.0
GAP = (40.02, 43.02)                         # no position samples inside
R_M, V_M_S, CLIMB_M_S = 150.0, 15.0, 0.5
OMEGA = V_M_S / R_M                          # yaw crosses +-pi at t = pi / OMEGA = 31.4 s


def truth(t):
    """The flown trajectory at times t (s): NED position and velocity, Euler angles."""
    t = np.asarray(t, dtype=float)
    a = OMEGA * t
    n, e, d = R_M * np.sin(a), R_M * (1 - np.cos(a)), -50.0 - CLIMB_M_S * t
    vn, ve, vd = V_M_S * np.cos(a), V_M_S * np.sin(a), np.full(t.shape, -CLIMB_M_S)
    roll = np.full(t.shape, math.atan(V_M_S * OMEGA / 9.80665))
    pitch = 0.05 + 0.01 * np.sin(t)
    yaw = np.angle(np.exp(1j * a))            # course = a, wrapped to (-pi, pi]
    return dict(n=n, e=e, d=d, vn=vn, ve=ve, vd=vd, roll=roll, pitch=pitch, yaw=yaw)


def in_gap(t) -> np.ndarray:
    t = np.asarray(t, dtype=float)
    return (t > GAP[0]) & (t < GAP[1])


def geodetic(n, e, d, ref=HOME):
    lat, lon, h = pymap3d.ned2geodetic(n, e, d, *ref)
    return np.asarray(lat), np.asarray(lon), np.asarray(h)


def ang_diff(a, b) -> np.ndarray:
    return np.abs(np.angle(np.exp(1j * (np.asarray(a) - np.asarray(b)))))


def euler_of_quaternion_wxyz(q) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Independent: scipy's intrinsic Z-Y-X decomposition (scipy orders quaternions x, y, z, w)."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    yaw, pitch, roll = Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_euler("ZYX").T
    return roll, pitch, yaw


def quaternion_wxyz(roll, pitch, yaw) -> np.ndarray:
    x, y, z, w = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_quat()
    return np.array([w, x, y, z])


def one_line_naming(exc: BaseException, path) -> None:
    msg = str(exc)
    assert "\n" not in msg and os.fspath(path) in msg, msg


# =========================================================================== MAVLink tlog

def _tlog_messages():
    """(t_s, sender, message) of a 60 s flight as a tlog records it: the vehicle (1, 1), a GCS
    (255, 190) and a companion computer (1, 191), each with its own heartbeat."""
    from pymavlink.dialects.v20 import ardupilotmega as mav

    veh = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    gcs = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    comp = mav.MAVLink(None, srcSystem=1, srcComponent=191)
    out = []
    origin_lat, origin_lon, origin_alt = HOME
    out.append((0.0, veh, veh.gps_global_origin_encode(round(origin_lat * 1e7), round(origin_lon * 1e7),
                                                       round(origin_alt * 1e3))))
    oh = OTHER_HOME
    out.append((0.001, veh, veh.home_position_encode(round(oh[0] * 1e7), round(oh[1] * 1e7), round(oh[2] * 1e3),
                                                     0, 0, 0, [1, 0, 0, 0], 0, 0, 0)))
    for k in range(int(DURATION_S) + 1):
        mode = 10 if k < 20 else 15                      # ArduPlane AUTO, then GUIDED
        out.append((float(k), veh, veh.heartbeat_encode(1, 3, 1 | 128, mode, 4)))
        # a GCS and a companion (same system, component 191, even claiming ArduPilot): ignored
        out.append((k + 0.5, gcs, gcs.heartbeat_encode(6, 8, 0, 0, 4)))
        out.append((k + 0.6, comp, comp.heartbeat_encode(1, 3, 1, 0, 4)))
    for k in range(int(DURATION_S * 5)):
        t = 0.05 + 0.2 * k
        if in_gap(t):
            continue
        tr = truth(t)
        lat, lon, h = geodetic(tr["n"], tr["e"], tr["d"])
        out.append((t, veh, veh.global_position_int_encode(
            round(t * 1000), round(float(lat) * 1e7), round(float(lon) * 1e7), round(float(h) * 1e3),
            round((float(h) - HOME[2]) * 1e3), round(float(tr["vn"]) * 100), round(float(tr["ve"]) * 100),
            round(float(tr["vd"]) * 100), 0)))
        out.append((t + 0.01, veh, veh.nav_controller_output_encode(
            float(np.degrees(tr["roll"])) + 1.0, 2.5, 0, 0, 0, 0.0, 0.0, 0.0)))
    for k in range(int(DURATION_S * 10) + 1):
        t = 0.1 * k
        tr = truth(t)
        out.append((t, veh, veh.attitude_encode(round(t * 1000), float(tr["roll"]), float(tr["pitch"]),
                                                float(tr["yaw"]), 0.01, -0.02, OMEGA)))
        roll_c, pitch_c = 0.3 * math.sin(0.2 * t), 0.05
        q = quaternion_wxyz(roll_c, pitch_c, 1.0)
        out.append((t + 0.02, comp, comp.set_attitude_target_encode(round(t * 1000), 1, 1, 7, list(q),
                                                                     0.0, 0.0, 0.0, 0.5)))
        out.append((t + 0.03, veh, veh.attitude_target_encode(round(t * 1000), 7,
                                                              list(quaternion_wxyz(0.1, -0.02, 0.0)),
                                                              0.0, 0.0, 0.0, 0.5)))
    for k in range(int(DURATION_S * 4) + 1):
        t = 0.25 * k
        out.append((t, veh, veh.vfr_hud_encode(16.0 + 0.1 * t, 15.0, 90, 50, 50.0, 0.5)))
    for k in range(int(DURATION_S * 2) + 1):
        out.append((0.5 * k, veh, veh.wind_encode(270.0, 5.0, 0.3)))
    out.sort(key=lambda x: x[0])
    return out


def _write_tlog(path, messages):
    """Write with the project's TlogWriter; returns each record's (t_s, type, end byte)."""
    ends = []
    pos = 0
    with TlogWriter(path) as w:
        for t, m, msg in messages:
            pkt = bytes(msg.pack(m))
            w.write(pkt, T0_UNIX_S + t)
            pos += 8 + len(pkt)
            ends.append((t, msg.get_type(), pos))
    return ends


@pytest.fixture(scope="module")
def tlog_flight(tmp_path_factory):
    path = tmp_path_factory.mktemp("tlog") / "flight.tlog"
    msgs = _tlog_messages()
    ends = _write_tlog(path, msgs)
    return path, msgs, ends


def test_tlog_positions_velocities_origin_and_time(tlog_flight):
    path, msgs, _ = tlog_flight
    assert detect_format(path) == "tlog"
    f = read_flight(path)
    assert f.source.format == "tlog" and f.source.path == str(path)
    # the EKF origin (GPS_GLOBAL_ORIGIN) wins over HOME_POSITION
    assert (f.origin.lat_deg, f.origin.lon_deg, f.origin.alt_msl_m) == pytest.approx(HOME, abs=1e-9)
    assert "GPS_GLOBAL_ORIGIN" in f.origin.source
    gpi = [(t, m) for t, _, m in msgs if m.get_type() == "GLOBAL_POSITION_INT"]
    t_exp = np.array([t for t, _ in gpi])
    assert len(f) == len(gpi)
    np.testing.assert_allclose(f.t_s, t_exp, atol=2e-6)        # first message at t = 0
    assert f.t0_unix_s == pytest.approx(T0_UNIX_S, abs=1e-6)
    assert f.start_utc == datetime.datetime(2026, 1, 1, 0, 0, 0, 50000, tzinfo=datetime.timezone.utc)
    # independent conversion of the integers that were sent
    lat = np.array([m.lat for _, m in gpi]) * 1e-7
    lon = np.array([m.lon for _, m in gpi]) * 1e-7
    alt = np.array([m.alt for _, m in gpi]) * 1e-3
    n, e, d = pymap3d.geodetic2ned(lat, lon, alt, *HOME)
    np.testing.assert_allclose(f.north_m, n, atol=1e-6)
    np.testing.assert_allclose(f.east_m, e, atol=1e-6)
    np.testing.assert_allclose(f.down_m, d, atol=1e-6)
    # and the trajectory itself, to the resolution of degE7 / mm
    tr = truth(t_exp)
    np.testing.assert_allclose(f.north_m, tr["n"], atol=0.02)
    np.testing.assert_allclose(f.east_m, tr["e"], atol=0.02)
    np.testing.assert_allclose(f.down_m, tr["d"], atol=0.002)
    np.testing.assert_allclose(f.v_north_m_s, tr["vn"], atol=0.006)
    np.testing.assert_allclose(f.v_east_m_s, tr["ve"], atol=0.006)
    np.testing.assert_allclose(f.v_down_m_s, tr["vd"], atol=0.006)
    assert f.excursion_m > 250.0
    for a in (f.t_s, f.north_m, f.v_east_m_s, f.roll_rad, f.airspeed_m_s, f.wind_east_m_s):
        assert a.dtype == np.float64


def test_tlog_attitude_is_interpolated_with_yaw_unwrapped(tlog_flight):
    path, msgs, _ = tlog_flight
    f = read_flight(path)
    att = [(t, m) for t, _, m in msgs if m.get_type() == "ATTITUDE"]
    ta = np.array([t for t, _ in att])
    pitch = np.array([m.pitch for _, m in att])
    # positions are at 0.05 + 0.2 k, attitude at 0.1 k: the reader interpolates linearly
    np.testing.assert_allclose(f.pitch_rad, np.interp(f.t_s, ta, pitch), atol=1e-6)
    np.testing.assert_allclose(f.roll_rad, truth(f.t_s)["roll"], atol=1e-6)
    np.testing.assert_allclose(f.yaw_rate_rad_s, OMEGA, atol=1e-6)
    # yaw crosses +-pi at 31.4 s; interpolating the wrapped values would give ~0 there
    assert ang_diff(f.yaw_rad, truth(f.t_s)["yaw"]).max() < 2e-3
    near = np.argmin(np.abs(f.t_s - math.pi / OMEGA))
    assert abs(abs(f.yaw_rad[near]) - math.pi) < 0.02
    assert np.all((f.yaw_rad > -math.pi) & (f.yaw_rad <= math.pi))


def test_tlog_airspeed_wind_and_the_wind_direction_worked_by_hand(tlog_flight):
    # by hand: a wind FROM 270 deg (the west) at 5 m/s blows towards the east
    n, e = wind_from_direction_to_ned(270.0, 5.0)
    assert abs(n) < 1e-12 and e == pytest.approx(5.0)
    n, e = wind_from_direction_to_ned(0.0, 4.0)                # from the north: blows south
    assert n == pytest.approx(-4.0) and abs(e) < 1e-12
    path, _, _ = tlog_flight
    f = read_flight(path)
    np.testing.assert_allclose(f.wind_east_m_s, 5.0, atol=1e-6)
    np.testing.assert_allclose(f.wind_north_m_s, 0.0, atol=1e-6)
    np.testing.assert_allclose(f.wind_down_m_s, 0.3, atol=1e-6)
    np.testing.assert_allclose(f.airspeed_m_s, 16.0 + 0.1 * f.t_s, atol=1e-4)


def test_tlog_modes_come_only_from_the_autopilot_heartbeat(tlog_flight):
    path, _, _ = tlog_flight
    f = read_flight(path)
    # the vehicle's heartbeats are at whole seconds: AUTO before 20 s, GUIDED from 20 s.  The
    # companion (component 191) and the GCS send custom_mode 0, which ArduPlane calls MANUAL.
    expected = np.where(np.floor(f.t_s) < 20, "AUTO", "GUIDED")
    assert list(f.mode) == list(expected)
    assert "MANUAL" not in set(f.mode)
    assert f.mode_at(19.99) == "AUTO" and f.mode_at(20.0) == "GUIDED"


def test_tlog_commands_keep_their_own_times(tlog_flight):
    path, msgs, _ = tlog_flight
    f = read_flight(path)
    sat = [(t, m) for t, _, m in msgs if m.get_type() == "SET_ATTITUDE_TARGET"]
    assert f.commands.source == "SET_ATTITUDE_TARGET.q"
    np.testing.assert_allclose(f.commands.t_s, [t for t, _ in sat], atol=2e-6)
    roll_sent = np.array([0.3 * math.sin(0.2 * (t - 0.02)) for t, _ in sat])
    np.testing.assert_allclose(f.commands.roll_rad, roll_sent, atol=1e-6)
    np.testing.assert_allclose(f.commands.pitch_rad, 0.05, atol=1e-6)
    # the independent decomposition of the float32 quaternions that were sent
    r, p, _ = euler_of_quaternion_wxyz([list(m.q) for _, m in sat])
    np.testing.assert_allclose(f.commands.roll_rad, r, atol=1e-8)
    np.testing.assert_allclose(f.commands.pitch_rad, p, atol=1e-8)
    # the other tracks
    at = f.command_tracks["ATTITUDE_TARGET.q"]
    np.testing.assert_allclose(at.roll_rad, 0.1, atol=1e-6)
    np.testing.assert_allclose(at.pitch_rad, -0.02, atol=1e-6)
    nco = f.command_tracks["NAV_CONTROLLER_OUTPUT.nav_roll/nav_pitch"]
    np.testing.assert_allclose(nco.roll_rad, truth(nco.t_s - 0.01)["roll"] + math.radians(1.0), atol=1e-6)
    np.testing.assert_allclose(nco.pitch_rad, math.radians(2.5), atol=1e-7)
    # the setpoint in force is the last one sent (held), NaN before the first
    roll, _ = f.commands.at([sat[5][0] + 0.05, -1.0])
    assert roll[0] == pytest.approx(roll_sent[5], abs=1e-6) and math.isnan(roll[1])


def test_tlog_gap_and_interpolated_states(tlog_flight):
    path, _, _ = tlog_flight
    f = read_flight(path)
    # positions at 0.05 + 0.2 k: the last before the gap is 39.85 (40.05 is in the gap), the
    # first after it 43.05
    assert len(f.gaps) == 1
    g = f.gaps[0]
    assert isinstance(g, Gap) and g.start_s == pytest.approx(39.85, abs=1e-5)
    assert g.duration_s == pytest.approx(3.2, abs=1e-5)
    # a state between two samples: linear in position and velocity (computed here from the
    # record's own samples), a VehicleState with every field
    i = 100
    ta, tb = f.t_s[i], f.t_s[i + 1]
    w = 0.3
    s = f.state_at(ta + w * (tb - ta))
    assert isinstance(s, VehicleState)
    assert s.north_m == pytest.approx((1 - w) * f.north_m[i] + w * f.north_m[i + 1], abs=1e-9)
    assert s.v_east_m_s == pytest.approx((1 - w) * f.v_east_m_s[i] + w * f.v_east_m_s[i + 1], abs=1e-9)
    assert s.airspeed_m_s == pytest.approx(16.0 + 0.1 * (ta + w * (tb - ta)), abs=1e-4)
    assert s.wind_east_m_s == pytest.approx(5.0, abs=1e-6)
    # across the +-pi wrap the interpolated yaw stays near pi (not 0)
    j = int(np.searchsorted(f.t_s, math.pi / OMEGA)) - 1
    s = f.state_at(0.5 * (f.t_s[j] + f.t_s[j + 1]))
    assert abs(abs(s.yaw_rad) - math.pi) < 0.05
    # exactly at a sample: that sample
    assert f.state_at(f.t_s[7]) == f.state(7)
    # in the gap and outside the record: NaN, and covers() says so
    for t in (41.0, -1.0, f.t_s[-1] + 1.0):
        s = f.state_at(t)
        assert s.t_s == t and math.isnan(s.north_m) and math.isnan(s.yaw_rad)
    assert list(f.covers([41.0, 20.0, -1.0])) == [False, True, False]


def test_tlog_cut_mid_packet_reads_up_to_the_cut(tlog_flight, tmp_path):
    path, msgs, ends = tlog_flight
    data = path.read_bytes()
    cut = ends[len(ends) // 2][2] - 5                    # 5 bytes short of a record's end
    g = tmp_path / "cut.tlog"
    g.write_bytes(data[:cut])
    f = read_flight(g)
    whole = [t for t, typ, end in ends if typ == "GLOBAL_POSITION_INT" and end <= cut]
    assert len(f) == len(whole)
    np.testing.assert_allclose(f.t_s, whole, atol=2e-6)
    assert any("not complete MAVLink records" in n for n in f.notes)


def test_tlog_without_a_vehicle_or_without_motion_is_no_flight(tmp_path):
    from pymavlink.dialects.v20 import ardupilotmega as mav

    gcs = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    p = tmp_path / "gcs_only.tlog"
    _write_tlog(p, [(k * 1.0, gcs, gcs.heartbeat_encode(6, 8, 0, 0, 4)) for k in range(5)])
    with pytest.raises(NoFlightError, match="no autopilot HEARTBEAT") as ei:
        read_flight(p)
    one_line_naming(ei.value, p)
    veh = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    lat, lon, h = HOME
    still = [(k * 1.0, veh, veh.heartbeat_encode(1, 3, 1, 10, 4)) for k in range(10)]
    still += [(k * 0.2 + 0.05, veh, veh.global_position_int_encode(k, round(lat * 1e7) + (k % 3),
                                                                   round(lon * 1e7), round(h * 1e3),
                                                                   0, 0, 0, 0, 0)) for k in range(40)]
    still.sort(key=lambda x: x[0])
    p = tmp_path / "parked.tlog"
    _write_tlog(p, still)
    with pytest.raises(NoFlightError, match="never moved more than 5 m") as ei:
        read_flight(p)
    one_line_naming(ei.value, p)
    assert ei.value.excursion_m == pytest.approx(2 * 1e-7 * math.pi / 180 * 6.36e6, rel=0.02)  # 2e-7 deg


# =========================================================================== DataFlash .bin

_DF_STRUCT = {"b": "b", "B": "B", "h": "h", "H": "H", "i": "i", "I": "I", "f": "f", "d": "d", "n": "4s",
              "N": "16s", "Z": "64s", "c": "h", "C": "H", "e": "i", "E": "I", "L": "i", "M": "B",
              "q": "q", "Q": "Q"}
_DF_SCALE = {"c": 100.0, "C": 100.0, "e": 100.0, "E": 100.0, "L": 1e7}


class DataFlashWriter:
    """A DataFlash binary log written from ArduPilot's documented layout: every record is
    A3 95 <type> + a little-endian body; FMT (type 128, 89 bytes) describes each type by
    name, format letters and column names, before that type's first record."""

    HEAD = b"\xa3\x95"

    def __init__(self):
        self.parts: list[bytes] = []
        self.formats: dict[str, tuple[int, str]] = {}
        self.ends: list[tuple[str, float, int]] = []   # (name, TimeUS s, end byte)
        self.records: list[tuple[str, tuple]] = []     # (name, values as given)
        self.size = 0
        self._add(self.HEAD + bytes([128]) + struct.pack("<BB4s16s64s", 128, 89, b"FMT", b"BBnNZ",
                                                         b"Type,Length,Name,Format,Columns"), "FMT", None)

    def _add(self, b: bytes, name: str, t):
        self.parts.append(b)
        self.size += len(b)
        self.ends.append((name, t, self.size))

    def fmt(self, type_id: int, name: str, letters: str, columns: str):
        length = 3 + struct.calcsize("<" + "".join(_DF_STRUCT[c] for c in letters))
        self._add(self.HEAD + bytes([128]) + struct.pack("<BB4s16s64s", type_id, length, name.encode(),
                                                         letters.encode(), columns.encode()), "FMT", None)
        self.formats[name] = (type_id, letters)

    def rec(self, name: str, *values):
        type_id, letters = self.formats[name]
        packed = []
        for c, v in zip(letters, values):
            if c in _DF_SCALE:
                v = round(v * _DF_SCALE[c])
            elif c in "nNZ":
                v = v.encode()
            packed.append(v)
        body = struct.pack("<" + "".join(_DF_STRUCT[c] for c in letters), *packed)
        self.records.append((name, values))
        self._add(self.HEAD + bytes([type_id]) + body, name, values[0] * 1e-6)

    def bytes(self) -> bytes:
        return b"".join(self.parts)


BOOT_US = 5_000_000                    # the log's first record, 5 s after boot
GPS_WEEK, GPS_MS0 = 2400, 300_000_000  # GPS time of the first GPS record


def _dataflash_log() -> DataFlashWriter:
    w = DataFlashWriter()
    w.fmt(129, "MSG", "QZ", "TimeUS,Message")
    w.fmt(130, "ORGN", "QBLLe", "TimeUS,Type,Lat,Lng,Alt")
    w.fmt(131, "POS", "QLLfff", "TimeUS,Lat,Lng,Alt,RelHomeAlt,RelOriginAlt")
    w.fmt(132, "ATT", "QccccCC", "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw")
    w.fmt(133, "XKF1", "QBcccfff", "TimeUS,C,Roll,Pitch,Yaw,VN,VE,VD")
    w.fmt(134, "XKF2", "QBff", "TimeUS,C,VWN,VWE")
    w.fmt(135, "ARSP", "QBf", "TimeUS,I,Airspeed")
    w.fmt(136, "CTUN", "Qcccc", "TimeUS,NavRoll,Roll,NavPitch,Pitch")
    w.fmt(137, "MODE", "QMBB", "TimeUS,Mode,ModeNum,Rsn")
    w.fmt(138, "GPS", "QBBIHBLLefff", "TimeUS,I,Status,GMS,GWk,NSats,Lat,Lng,Alt,Spd,GCrs,VZ")
    w.fmt(139, "IMU", "QBfff", "TimeUS,I,GyrX,GyrY,GyrZ")
    w.rec("MSG", BOOT_US, "ArduPlane V4.5.7 (test)")
    w.rec("ORGN", BOOT_US + 1000, 1, *OTHER_HOME)        # the home: not the origin
    w.rec("ORGN", BOOT_US + 2000, 0, *HOME)              # the EKF origin
    w.rec("MODE", BOOT_US + 3000, 10, 10, 1)             # AUTO
    events = []
    for k in range(int(DURATION_S * 20) + 1):            # 20 Hz
        t = 0.05 * k
        us = BOOT_US + 10_000 + round(t * 1e6)
        ts = (us - BOOT_US) * 1e-6
        tr = truth(ts)
        if k == 400:                                     # 20 s, 5 ms after that POS
            events.append(("MODE", us + 5000, 15, 15, 2))  # GUIDED
        if k % 2 == 0 and not in_gap(ts):
            lat, lon, h = geodetic(tr["n"], tr["e"], tr["d"])
            events.append(("POS", us, float(lat), float(lon), float(h), float(h) - HOME[2], float(-tr["d"])))
        yaw_deg = float(np.degrees(tr["yaw"])) % 360.0
        events.append(("ATT", us + 100, math.degrees(float(tr["roll"])) + 2.0, math.degrees(float(tr["roll"])),
                       -3.0, math.degrees(float(tr["pitch"])), 0.0, yaw_deg))
        if k % 2 == 1:
            for core, bias in ((0, 0.0), (1, 7.0)):      # core 1 is off by 7 m/s: not used
                events.append(("XKF1", us + 200, core, 0.0, 0.0, 0.0, float(tr["vn"]) + bias,
                               float(tr["ve"]), float(tr["vd"])))
            events.append(("XKF2", us + 300, 0, -2.0, 3.0))
            events.append(("XKF2", us + 301, 1, 99.0, 99.0))
            events.append(("ARSP", us + 400, 0, 16.0 + 0.1 * ts))
            events.append(("CTUN", us + 500, math.degrees(0.2 * math.sin(0.1 * ts)), 0.0, 4.0, 0.0))
        if k % 4 == 0:
            lat, lon, h = geodetic(tr["n"], tr["e"], tr["d"])
            events.append(("GPS", us + 600, 0, 3, GPS_MS0 + round(t * 1000), GPS_WEEK, 12, float(lat),
                           float(lon), float(h), V_M_S, math.degrees(OMEGA * ts) % 360.0, -CLIMB_M_S))
            events.append(("IMU", us + 700, 0, 0.01, -0.02, OMEGA))
    events.sort(key=lambda ev: ev[1])
    for ev in events:
        w.rec(*ev)
    return w


@pytest.fixture(scope="module")
def dataflash_flight(tmp_path_factory):
    w = _dataflash_log()
    path = tmp_path_factory.mktemp("df") / "00000042.BIN"
    path.write_bytes(w.bytes())
    return path, w


def test_dataflash_written_here_reads_back_with_the_values_written(dataflash_flight):
    path, w = dataflash_flight
    assert detect_format(path) == "dataflash"
    f = read_flight(path)
    assert f.source.format == "dataflash"
    assert (f.origin.lat_deg, f.origin.lon_deg, f.origin.alt_msl_m) == pytest.approx(HOME, abs=1e-6)
    assert "ORGN Type 0" in f.origin.source
    assert f.clock_offset_s == pytest.approx(BOOT_US * 1e-6)
    pos_t = np.array([t for name, t, _ in w.ends if name == "POS"]) - BOOT_US * 1e-6
    assert len(f) == pos_t.size
    np.testing.assert_allclose(f.t_s, pos_t, atol=1e-9)
    tr = truth(f.t_s)
    # POS Lat/Lng are int32 degE7, Alt a float32
    np.testing.assert_allclose(f.north_m, tr["n"], atol=0.02)
    np.testing.assert_allclose(f.east_m, tr["e"], atol=0.02)
    np.testing.assert_allclose(f.down_m, tr["d"], atol=1e-3)
    # velocity from EKF core 0 (XKF1 C = 0; core 1 is 7 m/s off), interpolated linearly from its
    # 10 Hz onto the POS times, its first/last value held at the ends (as np.interp does)
    xk = [(v[0] * 1e-6 - BOOT_US * 1e-6, v[5], v[6]) for name, v in w.records if name == "XKF1" and v[1] == 0]
    xt, xvn, xve = (np.array(c) for c in zip(*xk))
    np.testing.assert_allclose(f.v_north_m_s, np.interp(f.t_s, xt, xvn), atol=1e-5)
    np.testing.assert_allclose(f.v_east_m_s, np.interp(f.t_s, xt, xve), atol=1e-5)
    np.testing.assert_allclose(f.v_north_m_s[1:-1], tr["vn"][1:-1], atol=1e-3)
    np.testing.assert_allclose(f.v_down_m_s, -CLIMB_M_S, atol=1e-6)
    # attitude in centidegrees, yaw 0..360 deg in the log -> (-pi, pi]
    np.testing.assert_allclose(f.roll_rad, tr["roll"], atol=math.radians(0.006))
    np.testing.assert_allclose(f.pitch_rad, tr["pitch"], atol=math.radians(0.006) + 1e-4)
    assert ang_diff(f.yaw_rad, tr["yaw"]).max() < math.radians(0.05)
    assert np.all((f.yaw_rad > -math.pi) & (f.yaw_rad <= math.pi))
    np.testing.assert_allclose(f.airspeed_m_s, 16.0 + 0.1 * f.t_s, atol=0.01)
    np.testing.assert_allclose(f.wind_north_m_s, -2.0, atol=1e-6)
    np.testing.assert_allclose(f.wind_east_m_s, 3.0, atol=1e-6)
    assert np.isnan(f.wind_down_m_s).all()
    np.testing.assert_allclose(f.yaw_rate_rad_s, OMEGA, atol=1e-6)
    assert list(f.mode) == list(np.where(f.t_s < 20.015, "AUTO", "GUIDED"))
    # POS every 0.1 s from 0.01 s: 40.01 is the last before the gap, 43.11 the first after
    assert len(f.gaps) == 1 and f.gaps[0].start_s == pytest.approx(40.01, abs=1e-6)
    assert f.gaps[0].duration_s == pytest.approx(3.1, abs=1e-6)


def test_dataflash_commands_and_utc(dataflash_flight):
    path, w = dataflash_flight
    f = read_flight(path)
    c = f.commands
    assert c.source == "CTUN.NavRoll/NavPitch"
    ct = np.array([t for name, t, _ in w.ends if name == "CTUN"]) - BOOT_US * 1e-6
    np.testing.assert_allclose(c.t_s, ct, atol=1e-9)
    np.testing.assert_allclose(c.roll_rad, 0.2 * np.sin(0.1 * (ct - 500e-6)), atol=math.radians(0.006))
    np.testing.assert_allclose(c.pitch_rad, math.radians(4.0), atol=1e-9)
    des = f.command_tracks["ATT.DesRoll/DesPitch"]
    np.testing.assert_allclose(des.pitch_rad, math.radians(-3.0), atol=1e-9)
    # GPS week + ms after 1980-01-06, minus 18 leap seconds, back to t_s = 0
    first_gps = next(t for name, t, _ in w.ends if name == "GPS")
    utc = (datetime.datetime(1980, 1, 6, tzinfo=datetime.timezone.utc)
           + datetime.timedelta(weeks=GPS_WEEK, milliseconds=GPS_MS0) - datetime.timedelta(seconds=18))
    assert f.t0_unix_s == pytest.approx(utc.timestamp() - (first_gps - BOOT_US * 1e-6), abs=1e-6)


def test_dataflash_cut_mid_record_reads_up_to_the_cut(dataflash_flight, tmp_path):
    path, w = dataflash_flight
    data = path.read_bytes()
    cut = w.ends[int(len(w.ends) * 0.6)][2] - 7
    g = tmp_path / "cut.bin"
    g.write_bytes(data[:cut])
    f = read_flight(g)
    whole = np.array([t for name, t, end in w.ends if name == "POS" and end <= cut]) - BOOT_US * 1e-6
    assert len(f) == whole.size
    np.testing.assert_allclose(f.t_s, whole, atol=1e-9)
    # cut inside the FMT records: nothing with a time
    h = tmp_path / "fmt_only.bin"
    h.write_bytes(data[:89 * 5 + 11])
    with pytest.raises(CorruptLogError, match="no DataFlash record") as ei:
        read_flight(h)
    one_line_naming(ei.value, h)


def test_dataflash_damaged_in_the_middle_is_read_around_quietly(dataflash_flight, tmp_path, capfd):
    path, w = dataflash_flight
    data = path.read_bytes()
    mid = w.ends[len(w.ends) // 2][2]                     # a record boundary
    g = tmp_path / "damaged.bin"
    g.write_bytes(data[:mid] + np.random.default_rng(2).bytes(20_000) + data[mid:])
    capfd.readouterr()
    f = read_flight(g)
    assert len(f) == len(read_flight(path))               # every POS record is still found
    assert any("damaged or incomplete bytes" in n for n in f.notes)
    out, err = capfd.readouterr()
    assert out == "" and err == ""                        # pymavlink's complaints are kept off the terminal
    # the same bytes where the first FMT record should be: refused before pymavlink scans them
    h = tmp_path / "bad_start.bin"
    h.write_bytes(b"\xa3\x95\x80" + np.random.default_rng(4).bytes(50_000))
    with pytest.raises(CorruptLogError, match="first record is not a valid FMT") as ei:
        read_flight(h)
    one_line_naming(ei.value, h)


def test_dataflash_without_positions_is_no_flight(tmp_path):
    w = DataFlashWriter()
    w.fmt(132, "ATT", "QccccCC", "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw")
    for k in range(50):
        w.rec("ATT", 1_000_000 + k * 20_000, 0.0, 1.0, 0.0, 2.0, 0.0, 90.0)
    p = tmp_path / "att_only.bin"
    p.write_bytes(w.bytes())
    with pytest.raises(NoFlightError, match="no position") as ei:
        read_flight(p)
    one_line_naming(ei.value, p)


# =========================================================================== PX4 ULog

class ULogWriter:
    """A ULog written from PX4's documented file format: the 16-byte header (magic, version 1,
    start time in us), the definitions (flag bits 'B', info 'I', formats 'F'), then the data
    section (subscriptions 'A', data 'D'); every message is uint16 size, uint8 type, payload,
    fields packed little-endian in the order of their format."""

    TYPES = {"uint64_t": "Q", "uint8_t": "B", "bool": "?", "float": "f", "double": "d"}

    def __init__(self, start_us: int):
        self.out = bytearray(b"ULog\x01\x12\x35" + bytes([1]) + struct.pack("<Q", start_us))
        self._msg("B", bytes(16) + struct.pack("<3Q", 0, 0, 0))
        key = b"char[3] sys_name"
        self._msg("I", bytes([len(key)]) + key + b"PX4")
        self.topics: dict[str, tuple[int, str, list[str]]] = {}
        self.ends: list[tuple[str, float, int]] = []

    def _msg(self, kind: str, payload: bytes):
        self.out += struct.pack("<HB", len(payload), ord(kind)) + payload

    def format(self, name: str, fields: list[tuple[str, str]]):
        """fields: (type, name); 'float[4] q' is ('float[4]', 'q')."""
        text = name + ":" + "".join(f"{t} {n};" for t, n in fields)
        self._msg("F", text.encode())
        codes = []
        for t, _ in fields:
            base, _, count = t.partition("[")
            codes.append(self.TYPES[base] * (int(count[:-1]) if count else 1))
        self.topics[name] = (len(self.topics), "<" + "".join(codes), [n for _, n in fields])

    def subscribe_all(self):
        for name, (msg_id, _, _) in self.topics.items():
            self._msg("A", struct.pack("<BH", 0, msg_id) + name.encode())

    def data(self, name: str, *values):
        msg_id, code, _ = self.topics[name]
        flat = []
        for v in values:
            flat.extend(v if isinstance(v, (list, tuple, np.ndarray)) else [v])
        self._msg("D", struct.pack("<H", msg_id) + struct.pack(code, *flat))
        self.ends.append((name, values[0] * 1e-6, len(self.out)))


ULOG_START_US = 1_000_000


def _ulog_log() -> tuple[ULogWriter, dict]:
    w = ULogWriter(ULOG_START_US)
    w.format("vehicle_local_position", [
        ("uint64_t", "timestamp"), ("float", "x"), ("float", "y"), ("float", "z"), ("float", "vx"),
        ("float", "vy"), ("float", "vz"), ("double", "ref_lat"), ("double", "ref_lon"), ("float", "ref_alt"),
        ("bool", "xy_valid"), ("bool", "z_valid"), ("bool", "v_xy_valid"), ("bool", "v_z_valid"),
        ("bool", "xy_global")])
    w.format("vehicle_attitude", [("uint64_t", "timestamp"), ("float[4]", "q")])
    w.format("airspeed_validated", [("uint64_t", "timestamp"), ("float", "true_airspeed_m_s")])
    w.format("wind", [("uint64_t", "timestamp"), ("float", "windspeed_north"), ("float", "windspeed_east")])
    w.format("vehicle_status", [("uint64_t", "timestamp"), ("uint8_t", "nav_state")])
    w.format("vehicle_attitude_setpoint", [("uint64_t", "timestamp"), ("float[4]", "q_d")])
    w.format("vehicle_gps_position", [("uint64_t", "timestamp"), ("uint64_t", "time_utc_usec")])
    w.subscribe_all()
    # from 30 s the EKF logs about a new reference 100 m north and 5 m up of the first
    ref2 = tuple(float(v) for v in geodetic(100.0, 0.0, -5.0))
    events = []
    t_boot0 = 2_000_000                                # first data 1 s after the log starts
    sent = {"q_d": [], "lp_t": []}
    for k in range(int(DURATION_S * 20) + 1):          # 20 Hz
        us = t_boot0 + k * 50_000
        t = (us - t_boot0) * 1e-6                      # trajectory time
        tr = truth(t)
        q = quaternion_wxyz(float(tr["roll"]), float(tr["pitch"]), float(tr["yaw"]))
        events.append((us, "vehicle_attitude", us, q))
        if k % 2 == 0 and not in_gap(t):
            ref = HOME if t < 30.0 else ref2
            if t < 30.0:
                x, y, z = float(tr["n"]), float(tr["e"]), float(tr["d"])
            else:
                la, lo, h = geodetic(tr["n"], tr["e"], tr["d"])
                x, y, z = (float(v) for v in pymap3d.geodetic2ned(la, lo, h, *ref2))
            events.append((us + 10, "vehicle_local_position", us + 10, x, y, z, float(tr["vn"]),
                           float(tr["ve"]), float(tr["vd"]), ref[0], ref[1], ref[2], True, True, True, True,
                           True))
            sent["lp_t"].append(us + 10)
            qd = quaternion_wxyz(0.25 * math.cos(0.1 * t), 0.08, 0.7)
            events.append((us + 20, "vehicle_attitude_setpoint", us + 20, qd))
            sent["q_d"].append(qd)
            events.append((us + 30, "airspeed_validated", us + 30, 17.0 - 0.05 * t))
        if k % 10 == 0:
            events.append((us + 40, "wind", us + 40, -2.0, 3.0))
            events.append((us + 50, "vehicle_status", us + 50, 3 if t < 20.0 else 14))
            events.append((us + 60, "vehicle_gps_position", us + 60, int(T0_UNIX_S * 1e6) + (us + 60 - t_boot0)))
    events.sort(key=lambda ev: ev[0])
    for ev in events:
        w.data(ev[1], *ev[2:])
    return w, {**sent, "ref2": ref2, "t_boot0": t_boot0}


@pytest.fixture(scope="module")
def ulog_flight(tmp_path_factory):
    w, sent = _ulog_log()
    path = tmp_path_factory.mktemp("ulog") / "log_1.ulg"
    path.write_bytes(bytes(w.out))
    return path, w, sent


def test_pyulog_has_no_writer_for_a_new_log():
    """pyulog can only write back a log it parsed (ULog.write_ulog), so the ULogs here are
    written by hand from the documented format; this notices if that changes."""
    pyulog = pytest.importorskip("pyulog")
    assert hasattr(pyulog.ULog, "write_ulog")
    assert not any(hasattr(pyulog.ULog, n) for n in ("add_topic", "add_data", "create"))


def test_ulog_moving_vehicle_reads_with_the_values_written(ulog_flight):
    pytest.importorskip("pyulog")
    path, w, sent = ulog_flight
    assert detect_format(path) == "ulog"
    f = read_flight(path)
    assert f.source.format == "ulog"
    assert (f.origin.lat_deg, f.origin.lon_deg) == pytest.approx(HOME[:2], abs=1e-9)
    assert f.origin.alt_msl_m == pytest.approx(HOME[2], abs=1e-5)      # float32 ref_alt
    assert "EKF origin" in f.origin.source
    lp_t = np.array(sent["lp_t"]) * 1e-6
    assert len(f) == lp_t.size
    np.testing.assert_allclose(f.t_s, lp_t - ULOG_START_US * 1e-6, atol=1e-9)
    assert f.clock_offset_s == pytest.approx(1.0)
    # UTC of t_s = 0: GPS UTC minus its boot time, back to the log start (1 s before the data)
    assert f.t0_unix_s == pytest.approx(T0_UNIX_S - 1.0, abs=1e-6)
    tr = truth(lp_t - sent["t_boot0"] * 1e-6 - 10e-6)
    # samples from 30 s are about the second reference: moved back onto the first (float32 x)
    np.testing.assert_allclose(f.north_m, tr["n"], atol=5e-4)
    np.testing.assert_allclose(f.east_m, tr["e"], atol=5e-4)
    np.testing.assert_allclose(f.down_m, tr["d"], atol=5e-4)
    assert any("EKF origin moved" in n for n in f.notes)
    np.testing.assert_allclose(f.v_north_m_s, tr["vn"], atol=1e-5)
    # attitude from q (50 ms apart, interpolated onto the positions 10 us later)
    assert ang_diff(f.yaw_rad, tr["yaw"]).max() < 1e-3
    np.testing.assert_allclose(f.roll_rad, tr["roll"], atol=1e-5)
    np.testing.assert_allclose(f.pitch_rad, tr["pitch"], atol=1e-4)
    np.testing.assert_allclose(f.airspeed_m_s, 17.0 - 0.05 * (f.t_s - 1.0), atol=1e-4)
    np.testing.assert_allclose(f.wind_north_m_s, -2.0, atol=1e-6)
    np.testing.assert_allclose(f.wind_east_m_s, 3.0, atol=1e-6)
    # the nav_state records: the first 40 us after the first position (which has no mode yet)
    first_s = (sent["t_boot0"] + 50 - ULOG_START_US) * 1e-6
    switch_s = (sent["t_boot0"] + 400 * 50_000 + 50 - ULOG_START_US) * 1e-6
    expected = np.where(f.t_s < first_s, "", np.where(f.t_s < switch_s, "AUTO_MISSION", "OFFBOARD"))
    assert list(f.mode) == list(expected) and f.mode[0] == ""
    assert f.mode_changes[:2] == ((pytest.approx(first_s), "AUTO_MISSION"), (pytest.approx(switch_s), "OFFBOARD"))
    # positions every 0.1 s of trajectory time: 40.0 the last before the gap, 43.1 the first after
    assert len(f.gaps) == 1 and f.gaps[0].start_s == pytest.approx(41.00001, abs=1e-6)
    assert f.gaps[0].duration_s == pytest.approx(3.1, abs=1e-6)


def test_ulog_setpoints_decompose_like_scipy(ulog_flight):
    pytest.importorskip("pyulog")
    path, _, sent = ulog_flight
    f = read_flight(path)
    assert f.commands.source == "vehicle_attitude_setpoint.q_d"
    q32 = np.array(sent["q_d"], dtype=np.float32).astype(float)     # what the file holds
    r, p, _ = euler_of_quaternion_wxyz(q32)
    np.testing.assert_allclose(f.commands.roll_rad, r, atol=1e-8)
    np.testing.assert_allclose(f.commands.pitch_rad, p, atol=1e-8)
    np.testing.assert_allclose(f.commands.pitch_rad, 0.08, atol=1e-6)


def test_ulog_cut_reads_up_to_the_cut_and_damaged_ulogs_are_refused(ulog_flight, tmp_path):
    pytest.importorskip("pyulog")
    path, w, _ = ulog_flight
    data = path.read_bytes()
    cut = w.ends[len(w.ends) // 2][2] - 3
    g = tmp_path / "cut.ulg"
    g.write_bytes(data[:cut])
    f = read_flight(g)
    whole = [t for name, t, end in w.ends if name == "vehicle_local_position" and end <= cut]
    assert len(f) == len(whole)
    np.testing.assert_allclose(f.t_s, np.array(whole) - 1.0, atol=1e-9)
    # the header alone, and the header followed by garbage: one clear error, quickly
    h = tmp_path / "header.ulg"
    h.write_bytes(data[:16])
    with pytest.raises(CorruptLogError, match="definitions") as ei:
        read_flight(h)
    one_line_naming(ei.value, h)
    junk = tmp_path / "junk.ulg"
    junk.write_bytes(data[:16] + np.random.default_rng(3).bytes(2_000_000))
    t0 = time.monotonic()
    with pytest.raises(LogError) as ei:
        read_flight(junk)
    assert time.monotonic() - t0 < 10.0
    one_line_naming(ei.value, junk)


def _shared(name: str) -> Path:
    p = SHARED_LOGS / name
    if not p.is_file():
        pytest.skip(f"{p} is absent: the shared PX4 sample logs are not checked out beside the repository")
    return p


def test_real_hardware_ulog_that_never_moves_is_no_flight():
    pytest.importorskip("pyulog")
    p = _shared("sample.ulg")
    with pytest.raises(NoFlightError, match="never moved more than 5 m") as ei:
        read_flight(p)
    one_line_naming(ei.value, p)
    assert "horizontal position is never valid" in str(ei.value)
    # independently: pyulog's own z samples never spread by a metre
    from pyulog import ULog

    z = ULog(str(p), ["vehicle_local_position"]).get_dataset("vehicle_local_position").data["z"]
    assert ei.value.excursion_m == pytest.approx(abs(float(z[np.argmax(np.abs(z - z[0]))]) - float(z[0])),
                                                 abs=1e-6)


def test_sitl_ulog_with_two_metres_of_climb_is_no_flight():
    pytest.importorskip("pyulog")
    p = _shared("sample_px4_events.ulg")
    with pytest.raises(NoFlightError, match="never moved more than 5 m") as ei:
        read_flight(p)
    one_line_naming(ei.value, p)
    assert 1.5 < ei.value.excursion_m < 5.0
    # a lower threshold reads it: the EKF origin, the climb, the modes PX4 logged
    f = read_flight(p, min_motion_m=1.0)
    from pyulog import ULog

    u = ULog(str(p), ["vehicle_local_position", "vehicle_status"])
    lp = u.get_dataset("vehicle_local_position").data
    ok = np.isfinite(lp["ref_lat"]) & lp["xy_global"].astype(bool)
    assert f.origin.lat_deg == pytest.approx(float(lp["ref_lat"][ok][0]))
    assert f.down_m.min() == pytest.approx(float(lp["z"][ok].min()), abs=1e-5)
    nav = set(u.get_dataset("vehicle_status").data["nav_state"].tolist())
    names = {3: "AUTO_MISSION", 4: "AUTO_LOITER", 5: "AUTO_RTL", 17: "AUTO_TAKEOFF", 18: "AUTO_LAND"}
    assert set(f.mode) - {""} <= {names[v] for v in nav}


# =========================================================================== uavguide MCAP

def _mcap_flight() -> FlightLog:
    runs = []
    for name, moving in (("circle", True), ("parked", False)):
        t = np.arange(0.0, 30.0, 0.1)
        tr = truth(t if moving else np.zeros_like(t))
        state = {f: np.zeros(t.size) for f in STATE_FIELDS}
        state.update(t_s=t, north_m=tr["n"], east_m=tr["e"], down_m=tr["d"], v_north_m_s=tr["vn"],
                     v_east_m_s=tr["ve"], v_down_m_s=tr["vd"], roll_rad=tr["roll"], pitch_rad=tr["pitch"],
                     yaw_rad=tr["yaw"], airspeed_m_s=np.full(t.size, 16.0), wind_east_m_s=np.full(t.size, 2.5))
        tc = t[::2] + 0.05
        command = {f: np.zeros(tc.size) for f in COMMAND_FIELDS}
        command.update(t_s=tc, roll_rad=0.2 * np.sin(tc), pitch_rad=np.full(tc.size, 0.04))
        command["roll_saturated"] = np.zeros(tc.size, dtype=bool)
        command["pitch_saturated"] = np.zeros(tc.size, dtype=bool)
        link = {"t_s": t[::10], "custom_mode": np.where(t[::10] < 15.0, 10.0, 15.0)}
        link["custom_mode"][0] = np.nan                      # no heartbeat yet
        runs.append(RunRecord(name=name, channels={"state": state, "command": command, "link": link}))
    meta = {"mission": "replay-test", "home": {"lat_deg": HOME[0], "lon_deg": HOME[1], "alt_msl_m": HOME[2]},
            "link": {"profile": "ardupilot"}, **start_meta(int(T0_UNIX_S * 1e9))}
    path = {"type": "circle", "center_m": [0.0, 0.0], "radius_m": R_M, "direction": 1, "altitude_m": 50.0}
    return FlightLog(meta=meta, path=path, runs=runs)


def test_mcap_reads_run_by_run(tmp_path):
    flight = _mcap_flight()
    p = tmp_path / "flight.mcap"
    write_flight_log(flight, p)
    assert detect_format(p) == "mcap"
    records = read_flights(p)                             # the parked run has no flight
    assert [r.source.run for r in records] == ["circle"]
    f = read_flight(p)
    st = flight.runs[0].channels["state"]
    for k in ("t_s", "north_m", "east_m", "down_m", "v_north_m_s", "roll_rad", "yaw_rad", "airspeed_m_s",
              "wind_east_m_s"):
        np.testing.assert_array_equal(getattr(f, k), st[k], err_msg=k)
    assert f.origin.lat_deg == HOME[0] and "meta.home" in f.origin.source
    assert f.t0_unix_s == pytest.approx(T0_UNIX_S) and f.clock_offset_s == 0.0
    cmd = flight.runs[0].channels["command"]
    np.testing.assert_array_equal(f.commands.t_s, cmd["t_s"])
    np.testing.assert_array_equal(f.commands.roll_rad, cmd["roll_rad"])
    # link.custom_mode through ArduPlane's mode map: "" before the first, AUTO, then GUIDED
    expected = np.where(f.t_s < 1.0, "", np.where(f.t_s < 15.0, "AUTO", "GUIDED"))
    assert list(f.mode) == list(expected)
    with pytest.raises(NoFlightError, match="never moved") as ei:
        read_flight(p, run="parked")
    one_line_naming(ei.value, p)
    with pytest.raises(LogError, match="no run named 'nope'"):
        read_flight(p, run="nope")


def test_mcap_cut_is_recovered_or_refused_clearly(tmp_path):
    p = tmp_path / "flight.mcap"
    write_flight_log(_mcap_flight(), p)
    data = p.read_bytes()
    full = read_flight(p)
    results = []
    for frac in (0.3, 0.6, 0.9):
        g = tmp_path / f"cut{frac}.mcap"
        g.write_bytes(data[:int(len(data) * frac)])
        try:
            f = read_flight(g)
        except LogError as exc:
            one_line_naming(exc, g)
            results.append(None)
            continue
        # what is recovered is the start of the flight, unchanged
        assert len(f) <= len(full)
        np.testing.assert_array_equal(f.north_m, full.north_m[:len(f)])
        assert any("cut log" in n for n in f.notes)
        results.append(len(f))
    assert any(r for r in results), results


# =========================================================================== not a flight log

@pytest.mark.parametrize("suffix", [".tlog", ".bin", ".ulg", ".mcap", ".jpg", ""])
def test_empty_random_and_foreign_files_get_one_clear_line(tmp_path, suffix):
    rng = np.random.default_rng(11)
    cases = {
        "empty": (b"", "empty file"),
        "random": (rng.bytes(65_536), "no known signature"),
        "jpeg": (b"\xff\xd8\xff\xe0\x00\x10JFIF\x00" + rng.bytes(5000), "JPEG"),
        "text": (b"hello, this is not a log\n" * 20, "no known signature"),
        "dataflash_text": (b"FMT, 128, 89, FMT, BBnNZ, Type,Length,Name,Format,Columns\n", "text log"),
    }
    for label, (data, why) in cases.items():
        p = tmp_path / f"{label}{suffix}"
        p.write_bytes(data)
        with pytest.raises(UnknownFormatError, match=why) as ei:
            read_flight(p)
        one_line_naming(ei.value, p)
    with pytest.raises(UnknownFormatError, match="no such file"):
        read_flight(tmp_path / f"missing{suffix}")


def test_a_directory_is_refused(tmp_path):
    with pytest.raises(UnknownFormatError, match="directory"):
        read_flight(tmp_path)


@pytest.mark.parametrize("magic", [b"\x89MCAP0\r\n", b"ULog\x01\x12\x35\x01", b"\xa3\x95\x80"])
def test_a_signature_followed_by_garbage_is_a_clear_error_quickly(tmp_path, magic):
    p = tmp_path / "damaged.log"
    p.write_bytes(magic + np.random.default_rng(5).bytes(1_000_000))
    t0 = time.monotonic()
    with pytest.raises(LogError) as ei:
        read_flight(p)
    assert time.monotonic() - t0 < 20.0
    one_line_naming(ei.value, p)


def test_a_tlog_that_turns_to_garbage_after_its_first_record(tmp_path):
    from pymavlink.dialects.v20 import ardupilotmega as mav

    veh = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    p = tmp_path / "garbage.tlog"
    _write_tlog(p, [(0.0, veh, veh.heartbeat_encode(1, 3, 1, 10, 4))])
    with open(p, "ab") as fh:
        fh.write(np.random.default_rng(9).bytes(300_000))
    assert detect_format(p) == "tlog"
    t0 = time.monotonic()
    with pytest.raises(NoFlightError, match="no position") as ei:
        read_flight(p)
    assert time.monotonic() - t0 < 30.0
    one_line_naming(ei.value, p)


def test_a_100_mb_random_file_is_refused_by_the_magic_check_at_once(tmp_path):
    p = tmp_path / "big.tlog"
    rng = np.random.default_rng(1)
    with open(p, "wb") as fh:
        for _ in range(100):
            fh.write(rng.bytes(1 << 20))
    t0 = time.monotonic()
    with pytest.raises(UnknownFormatError, match="no known signature"):
        read_flight(p)
    assert time.monotonic() - t0 < 1.0


def test_the_content_decides_not_the_suffix(tlog_flight, tmp_path):
    path, _, _ = tlog_flight
    p = tmp_path / "really_a_tlog.ulg"
    p.write_bytes(path.read_bytes())
    f = read_flight(p)
    assert f.source.format == "tlog" and len(f) > 100
    assert any("name ends .ulg" in n for n in f.notes)


def test_record_type_and_summary(tlog_flight):
    path, _, _ = tlog_flight
    f = read_flight(path)
    assert isinstance(f, RecordedFlight)
    line = f.describe()
    assert str(path) in line and "tlog" in line and "1 gap" in line
    assert f.duration_s == pytest.approx(f.t_s[-1] - f.t_s[0])
    assert np.all(np.diff(f.t_s) > 0)

"""The SITL vehicle's mission and parameter protocols, against our own client
(:mod:`uavguide.link.mission_protocol`) and plain pymavlink messages.

Every test runs the vehicle (reduced model unless said) in a thread over loopback UDP
(127.0.0.1) with a vehicle-time bound, waits are bounded by the wall clock, and the vehicle
thread is stopped and both ends are closed in a ``finally``.
"""

from __future__ import annotations

import contextlib
import math
import struct
import threading
import time

import pytest
from linkkit import CALM, Client

from uavguide.link import protocol as P
from uavguide.link.connection import free_udp_port, open_connection
from uavguide.link.mission_protocol import (MissionDownloadError, MissionItem, MissionUploadError, download_mission,
                                            float_xy, upload_mission)
from uavguide.mission.loader import load_mission_text
from uavguide.sitl.params import ARDUPLANE_PARAMS, PX4_PARAMS
from uavguide.sitl.server import SitlVehicle

G = 9.80665
GLOBAL_REL_INT = 6


@pytest.fixture(scope="module")
def calm():
    return load_mission_text(CALM, "calm.yaml")


class Gcs(Client):
    """A ground station on udpout to the vehicle (its own system id): the shared client, with
    targets at 2 deg of pitch and readings of COMMAND_ACK results."""

    def __init__(self, port: int, sysid: int = 255, compid: int = 190):
        super().__init__(port, sysid=sysid, compid=compid)

    def collect(self, wall_s: float, kinds) -> list:
        return super().collect(wall_s, types=kinds)

    def target(self, roll_deg: float, pitch_deg: float = 2.0):
        super().target(roll_deg, pitch_deg)


@contextlib.contextmanager
def sitl(mission, *, gcs_count: int = 1, **kw):
    """The vehicle in a thread and ``gcs_count`` ground stations (system ids 255, 254, ...)."""
    port = free_udp_port()
    kw.setdefault("model", "reduced")
    kw.setdefault("speedup", 20.0)
    vehicle = SitlVehicle(mission, listen=f"udpin:127.0.0.1:{port}", **kw)
    stop = threading.Event()
    thread = threading.Thread(target=vehicle.run, kwargs={"stop_event": stop, "duration_s": 36000.0},
                              name="sitl", daemon=True)
    thread.start()
    gcss = []
    try:
        for i in range(gcs_count):
            g = Gcs(port, sysid=255 - i)
            gcss.append(g)
            g.hello()
        yield (vehicle, *gcss)
    finally:
        stop.set()
        thread.join(timeout=5.0)
        vehicle.close()
        for g in gcss:
            g.close()
        assert not thread.is_alive(), "the vehicle thread did not stop"


def f32(x: float) -> float:
    return struct.unpack("<f", struct.pack("<f", x))[0]


def home_item(mission) -> MissionItem:
    h = mission.home
    return MissionItem(0, 0, P.MAV_CMD_NAV_WAYPOINT, 0, 1, 0.0, 0.0, 0.0, 0.0, round(h.lat_deg * 1e7),
                       round(h.lon_deg * 1e7), float(h.alt_msl_m))


def some_items(mission, n: int) -> list[MissionItem]:
    """Home, then n items of several kinds (float32-exact parameters, so they survive the wire)."""
    lat0, lon0 = round(mission.home.lat_deg * 1e7), round(mission.home.lon_deg * 1e7)
    out = [home_item(mission)]
    for i in range(1, n + 1):
        if i % 3 == 1:      # a waypoint 0.0001 deg apart, relative altitude
            out.append(MissionItem(i, GLOBAL_REL_INT, 16, 0, 1, 0.0, 5.0, 0.0, 0.0, lat0 + 1000 * i,
                                   lon0 - 700 * i, 50.0 + i))
        elif i % 3 == 2:    # LOITER_TURNS: 2.5 turns, radius -80 m (counter-clockwise)
            out.append(MissionItem(i, GLOBAL_REL_INT, 18, 0, 1, 2.5, 0.0, -80.0, 1.0, lat0 - 500 * i,
                                   lon0 + 1500 * i, 60.25))
        else:               # DO_CHANGE_SPEED 14.5 m/s: no position (MAV_FRAME_MISSION)
            out.append(MissionItem(i, P.MAV_FRAME_MISSION, 178, 0, 1, 0.0, 14.5, -1.0, 0.0, 0, 0, 0.0))
    return out


# =============================================================================== missions

def test_our_client_uploads_and_downloads_the_same_mission(calm):
    with sitl(calm) as (vehicle, g):
        before = download_mission(g.conn, 1, 1)
        assert before == [home_item(calm)._replace(current=1)]          # item 0 is home, alone
        items = some_items(calm, 12)
        upload_mission(g.conn, 1, 1, items)
        got = download_mission(g.conn, 1, 1)
        assert [it._replace(current=0) for it in got] == items          # every field, every item
        assert got[0].current == 1 and not any(it.current for it in got[1:])
        s = vehicle.stats()
        assert s["mission_uploads"] == 1 and s["mission_downloads"] == 2 and s["handler_errors"] == 0
        # an uploaded item 0 is replaced by home (ArduPilot)
        upload_mission(g.conn, 1, 1, [items[0]._replace(x=0, y=0, z=999.0)] + items[1:3])
        got = download_mission(g.conn, 1, 1)
        assert got[0]._replace(current=0) == home_item(calm) and got[1:] == items[1:3]
        # the legacy download: MISSION_REQUEST is answered with MISSION_ITEM, in degrees
        g.drain()
        g.mav.mission_request_send(1, 1, 1, 0)
        m = g.wait("MISSION_ITEM")
        assert m is not None and m.seq == 1 and m.command == 16
        lat, lon = float_xy(items[1])
        assert abs(m.x - lat) < 4e-6 and abs(m.y - lon) < 1e-6 and m.z == items[1].z      # float32 resolution
        # an empty upload clears; MISSION_CLEAR_ALL leaves home alone
        upload_mission(g.conn, 1, 1, [])
        assert len(download_mission(g.conn, 1, 1)) == 1


def test_a_ground_station_speaking_mission_item_is_understood(calm):
    """A GCS answering MISSION_REQUEST_INT with the deprecated MISSION_ITEM (floats, degrees):
    the vehicle takes it and asks it with MISSION_REQUEST from then on."""
    with sitl(calm) as (vehicle, g):
        wps = [(calm.home.lat_deg, calm.home.lon_deg, 10.0), (53.2200123, 6.5670456, 100.0),
               (53.2210789, 6.5680123, 110.0)]
        g.drain()
        g.mav.mission_count_send(1, 1, len(wps), 0)
        kinds = []
        for _ in range(len(wps)):
            req = g.wait(["MISSION_REQUEST_INT", "MISSION_REQUEST"])
            assert req is not None
            kinds.append(req.get_type())
            lat, lon, alt = wps[req.seq]
            g.mav.mission_item_send(1, 1, req.seq, 3, 16, 0, 1, 0.0, 0.0, 0.0, 0.0, lat, lon, alt, 0)
        ack = g.wait("MISSION_ACK")
        assert ack is not None and ack.type == P.MAV_MISSION_ACCEPTED
        assert kinds == ["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_REQUEST"]
        got = download_mission(g.conn, 1, 1)
        # MISSION_ITEM carries float32 degrees (about 0.4 m of resolution here): those, times 1e7
        assert [(it.x, it.y, it.z) for it in got[1:]] == [(round(f32(la) * 1e7), round(f32(lo) * 1e7), z)
                                                          for la, lo, z in wps[1:]]


def test_bad_uploads_are_refused_with_the_right_result_and_the_mission_is_kept(calm):
    with sitl(calm, gcs_count=2, max_mission_items=6) as (vehicle, g, other):
        good = some_items(calm, 3)
        upload_mission(g.conn, 1, 1, good)
        cases = [
            ("a fence", dict(mission_type=P.MAV_MISSION_TYPE_FENCE), good, P.MAV_MISSION_UNSUPPORTED, "count"),
            ("a rally", dict(mission_type=P.MAV_MISSION_TYPE_RALLY), good, P.MAV_MISSION_UNSUPPORTED, "count"),
            ("too many", {}, some_items(calm, 6), P.MAV_MISSION_NO_SPACE, "count"),       # 7 > 6
            ("latitude 95 deg", {}, good[:2] + [good[2]._replace(x=950_000_000)], P.MAV_MISSION_INVALID_PARAM5_X,
             "item"),
            ("longitude 200 deg", {}, good[:2] + [good[2]._replace(y=2_000_000_000)], P.MAV_MISSION_INVALID_PARAM6_Y,
             "item"),
            ("frame 99", {}, good[:1] + [good[1]._replace(frame=99)], P.MAV_MISSION_UNSUPPORTED_FRAME, "item"),
            ("infinite param3", {}, good[:1] + [good[1]._replace(param3=math.inf)], P.MAV_MISSION_INVALID_PARAM3,
             "item"),
            ("NaN altitude", {}, good[:1] + [good[1]._replace(z=math.nan)], P.MAV_MISSION_INVALID_PARAM7, "item"),
        ]
        for what, kw, items, result, stage in cases:
            with pytest.raises(MissionUploadError) as err:
                upload_mission(g.conn, 1, 1, items, **kw)
            assert err.value.result == result and err.value.stage == stage, what
            assert ("MAV_MISSION_" + P.MAV_MISSION_RESULT_NAMES[result]) in str(err.value), what
        assert [it._replace(current=0) for it in download_mission(g.conn, 1, 1)] == good     # unchanged
        # another ground station's upload under way: DENIED until it is abandoned
        g.mav.mission_count_send(1, 1, 3, 0)
        assert g.wait("MISSION_REQUEST_INT") is not None
        with pytest.raises(MissionUploadError) as err:
            upload_mission(other.conn, 1, 1, good[:2])
        assert err.value.result == P.MAV_MISSION_DENIED
        time.sleep(0.25 * 7)                                   # the vehicle gives up on the first
        upload_mission(other.conn, 1, 1, good[:2])
        assert vehicle.stats()["mission_uploads_timed_out"] == 1
        # MISSION_CLEAR_ALL: refused while flying AUTO (ArduPilot), accepted otherwise
        assert g.command(P.MAV_CMD_DO_SET_MODE, 1, P.ARDUPLANE_MODES["AUTO"]) == P.MAV_RESULT_ACCEPTED
        g.drain()
        g.mav.mission_clear_all_send(1, 1, 0)
        assert g.wait("MISSION_ACK").type == P.MAV_MISSION_DENIED
        assert g.command(P.MAV_CMD_DO_SET_MODE, 1, P.ARDUPLANE_MODES["LOITER"]) == P.MAV_RESULT_ACCEPTED
        g.drain()
        g.mav.mission_clear_all_send(1, 1, 0)
        assert g.wait("MISSION_ACK").type == P.MAV_MISSION_ACCEPTED
        assert len(download_mission(g.conn, 1, 1)) == 1


def test_set_current_and_mission_current(calm):
    with sitl(calm) as (vehicle, g):
        upload_mission(g.conn, 1, 1, some_items(calm, 4))
        g.drain()
        g.mav.mission_set_current_send(1, 1, 3)
        cur = g.wait("MISSION_CURRENT")
        assert cur is not None and cur.seq == 3 and cur.total == 4
        assert g.command(P.MAV_CMD_DO_SET_MISSION_CURRENT, 2) == P.MAV_RESULT_ACCEPTED
        assert g.command(P.MAV_CMD_REQUEST_MESSAGE, P.MSG_MISSION_CURRENT) == P.MAV_RESULT_ACCEPTED
        assert g.wait("MISSION_CURRENT", cond=lambda m: m.seq == 2) is not None
        assert download_mission(g.conn, 1, 1)[2].current == 1
        g.drain()
        g.mav.mission_set_current_send(1, 1, 9)                  # no such item: a STATUSTEXT says so
        text = g.wait("STATUSTEXT")
        assert text is not None and "mission item 9 does not exist" in text.text
        assert g.command(P.MAV_CMD_DO_SET_MISSION_CURRENT, 9) == P.MAV_RESULT_FAILED
        assert vehicle.missions.current == 2


def test_a_lossy_link_completes_within_the_retries(calm):
    """20 % of the datagrams lost each way (the SITL's own ``loss`` fault): upload and download
    still complete, by re-requests on both sides."""
    with sitl(calm, faults=("loss:20,seed=3",)) as (vehicle, g):
        sent = {"MISSION_REQUEST_INT": 0, "MISSION_COUNT": 0}
        real_send = g.mav.send

        def counting_send(msg, *a, **kw):
            if msg.get_type() in sent:
                sent[msg.get_type()] += 1
            return real_send(msg, *a, **kw)

        g.mav.send = counting_send
        items = some_items(calm, 20)
        t0 = time.monotonic()
        upload_mission(g.conn, 1, 1, items, retries=10, timeout_s=0.5)
        got = download_mission(g.conn, 1, 1, retries=10, timeout_s=0.5)
        assert [it._replace(current=0) for it in got] == items
        assert time.monotonic() - t0 < 30.0
        s = vehicle.stats()
        assert s["faults"]["loss:20,seed=3"] > 0
        # some requests were lost and made again: by the vehicle (upload) or by us (download)
        assert s["mission_requests_resent"] + sent["MISSION_REQUEST_INT"] - len(items) > 0


def test_download_errors_say_what_went_wrong(calm):
    # nobody there: no answer to MISSION_REQUEST_LIST
    dead = open_connection(f"udpout:127.0.0.1:{free_udp_port()}", source_system=255, source_component=190)
    try:
        t0 = time.monotonic()
        with pytest.raises(MissionDownloadError) as err:
            download_mission(dead, 1, 1, timeout_s=0.1, retries=2)
        assert err.value.stage == "count" and "no answer to MISSION_REQUEST_LIST" in str(err.value)
        assert 0.25 < time.monotonic() - t0 < 2.0                       # 3 tries of 0.1 s
    finally:
        dead.close()
    with sitl(calm) as (vehicle, g):
        # the vehicle refuses a download of an unknown mission type
        with pytest.raises(MissionDownloadError) as err:
            download_mission(g.conn, 1, 1, mission_type=7)
        assert err.value.result == P.MAV_MISSION_UNSUPPORTED
        # the items never come: the vehicle goes silent after its MISSION_COUNT (link down)
        upload_mission(g.conn, 1, 1, some_items(calm, 3))
        real_recv = g.conn.recv_match
        other = []

        def recv(timeout_s):       # the caller's own receive: everything after the count is lost
            m = real_recv(blocking=True, timeout=timeout_s)
            return m if m is None or m.get_type() in ("MISSION_COUNT", "HEARTBEAT") else None

        with pytest.raises(MissionDownloadError) as err:
            download_mission(g.conn, 1, 1, item_timeout_s=0.05, retries=3, recv=recv, on_other=other.append)
        assert err.value.stage == "item" and err.value.seq == 0 and "item 0 of 4 never came" in str(err.value)
        assert other and all(m.get_type() == "HEARTBEAT" for m in other)     # handed over, not swallowed


def test_a_hostile_ground_station_does_not_crash_the_vehicle_and_is_counted(calm):
    with sitl(calm) as (vehicle, g):
        good = some_items(calm, 2)
        upload_mission(g.conn, 1, 1, good)
        raw = g.conn.write
        raw(b"\x00\xff garbage \xfd\xfe" * 20)
        raw(b"\xfd\x09\x00\x00\x00\xff\xbe\x4d\x00")                   # a truncated MAVLink 2 frame
        raw(bytes(range(256)))
        # a parser waiting for the rest of a garbage "frame" eats what follows until its declared
        # length is reached (as on a serial link, see test_sitl.py); 300 zero bytes complete it
        raw(bytes(300))
        # an item nobody asked for, a count of 65535, a request past the end, a stray ACK
        g.mav.mission_item_int_send(1, 1, 7, 6, 16, 0, 1, 0, 0, 0, 0, 1, 2, 3.0, 0)
        g.drain()
        g.mav.mission_count_send(1, 1, 65535, 0)
        assert g.wait("MISSION_ACK").type == P.MAV_MISSION_NO_SPACE
        g.mav.mission_request_int_send(1, 1, 9999, 0)
        assert g.wait("MISSION_ACK").type == P.MAV_MISSION_INVALID_SEQUENCE
        g.mav.mission_ack_send(1, 1, 99, 0)
        g.mav.mission_count_send(1, 1, 3, 77)                          # no such mission type
        assert g.wait("MISSION_ACK").type == P.MAV_MISSION_UNSUPPORTED
        # an upload with an item from ahead (re-requested), then a NaN latitude in a MISSION_ITEM
        g.drain()
        g.mav.mission_count_send(1, 1, 3, 0)
        assert g.wait("MISSION_REQUEST_INT").seq == 0
        g.mav.mission_item_int_send(1, 1, 2, 6, 16, 0, 1, 0, 0, 0, 0, 1, 2, 3.0, 0)
        again = g.wait("MISSION_REQUEST_INT")
        assert again is not None and again.seq == 0
        g.mav.mission_item_send(1, 1, 0, 3, 16, 0, 1, 0, 0, 0, 0, math.nan, 6.5, 3.0, 0)
        assert g.wait("MISSION_ACK").type == P.MAV_MISSION_INVALID
        # parameters: an unknown name gets no answer, a NaN or out-of-range value is refused
        g.drain()
        g.mav.param_set_send(1, 1, b"NO_SUCH_PARAM", 1.0, P.MAV_PARAM_TYPE_REAL32)
        g.mav.param_request_read_send(1, 1, b"", 500)
        assert g.wait("PARAM_VALUE", 0.5) is None
        assert g.set_param("ROLL_LIMIT_DEG", math.nan).param_value == 45.0
        assert g.set_param("ROLL_LIMIT_DEG", 91.0).param_value == 45.0
        assert g.set_param("WP_LOITER_RAD", 0.5, P.MAV_PARAM_TYPE_INT16).param_value == 60.0
        # still flying, still answering, the mission intact
        assert vehicle.mode_name == "LOITER" and vehicle.aircraft_end is None
        assert [it._replace(current=0) for it in download_mission(g.conn, 1, 1)] == good
        s = vehicle.stats()
        assert s["handler_errors"] == 0 and s["bad_data"] >= 3
        assert s["mission_items_unexpected"] >= 1 and s["mission_items_out_of_sequence"] == 1
        assert s["mission_uploads_refused"] >= 3 and s["mission_requests_invalid"] == 1
        assert s["params_unknown"] == 2 and s["params_refused"] == 3


# ============================================================================= parameters

def test_params_list_read_and_set(calm):
    with sitl(calm) as (vehicle, g):
        g.drain()
        g.mav.param_request_list_send(1, 1)
        got = {}
        end = time.monotonic() + 5.0
        while len(got) < len(ARDUPLANE_PARAMS) and time.monotonic() < end:
            m = g.wait("PARAM_VALUE", 0.5)
            if m is not None:
                assert m.param_count == len(ARDUPLANE_PARAMS)
                got[m.param_index] = (m.param_id, m.param_value, m.param_type)
        assert [got[i][0] for i in range(len(ARDUPLANE_PARAMS))] == [s.name for s in ARDUPLANE_PARAMS]
        values = {name: value for name, value, _ in got.values()}
        assert values["ROLL_LIMIT_DEG"] == calm.airframe.roll_limit_deg == 45.0
        assert values["WP_LOITER_RAD"] == 60.0 and values["GUIDED_TIMEOUT"] == 3.0
        assert values["SYSID_THISMAV"] == 1.0 and values["PTCH_LIM_MAX_DEG"] == 25.0
        assert values["AIRSPEED_CRUISE"] == pytest.approx(calm.airframe.airspeed_m_s)
        assert all(values[f"SR0_{s}"] == 0.0 for s in ("EXT_STAT", "POSITION", "EXTRA1", "EXTRA2", "EXTRA3"))
        assert {name: t for name, _, t in got.values()}["WP_LOITER_RAD"] == P.MAV_PARAM_TYPE_INT16
        # read by name and by index
        assert g.param("GUIDED_TIMEOUT").param_value == 3.0
        g.mav.param_request_read_send(1, 1, b"", 1)
        m = g.wait("PARAM_VALUE")
        assert m.param_id == "ROLL_LIMIT_DEG" and m.param_index == 1
        # set: the answer carries the new value; SR0_EXTRA1 starts ATTITUDE at that rate
        assert g.set_param("SR0_EXTRA1", 10, P.MAV_PARAM_TYPE_INT16).param_value == 10.0
        att = g.collect(1.0, ["ATTITUDE"])                # 20 s of vehicle time at 10 Hz
        assert 140 <= len(att) <= 260, len(att)
        assert g.set_param("SR0_EXTRA1", 2.5, P.MAV_PARAM_TYPE_INT16).param_value == 10.0   # not an integer
        assert g.set_param("SR0_EXTRA1", 0, P.MAV_PARAM_TYPE_INT16).param_value == 0.0
        time.sleep(0.1)
        g.drain()
        assert not g.collect(0.3, ["ATTITUDE"])
        # REQUEST_DATA_STREAM records its rate in SR0_POSITION, as ArduPilot does
        g.mav.request_data_stream_send(1, 1, 6, 4, 1)
        time.sleep(0.2)
        assert g.param("SR0_POSITION").param_value == 4.0
        s = vehicle.stats()
        assert s["params_listed"] == 1 and s["params_set"] >= 2 and s["params_refused"] == 1


def _roll_deg(msgs) -> list[float]:
    return [math.degrees(m.roll) for m in msgs]


@pytest.mark.parametrize("model", ["reduced", pytest.param("jsbsim", marks=pytest.mark.slow)])
def test_roll_limit_set_by_param_set_limits_the_bank_flown(calm, model):
    """A hard turn commanded in GUIDED (60 deg of bank asked): the aircraft banks to the 45 deg
    limit; after PARAM_SET ROLL_LIMIT_DEG 25 the same command flies at 25 deg, and so does the
    loiter the vehicle falls back to (its 60 m circle would need ~12.6 deg; a 25 m one, 28)."""
    with sitl(calm, model=model, speedup=10.0) as (vehicle, g):
        assert g.command(P.MAV_CMD_SET_MESSAGE_INTERVAL, P.MSG_ATTITUDE, 50_000) == P.MAV_RESULT_ACCEPTED
        assert g.command(P.MAV_CMD_DO_SET_MODE, 1, P.ARDUPLANE_GUIDED) == P.MAV_RESULT_ACCEPTED
        pitch = math.degrees(vehicle.model.pitch_offset_rad) + 2.0

        def hard_turn(wall_s):
            seen, end = [], time.monotonic() + wall_s
            while time.monotonic() < end:
                g.target(60.0, pitch)
                seen += g.collect(0.02, ["ATTITUDE"])
            return seen

        r = _roll_deg(hard_turn(0.8)[-20:])                 # the last 2 s of 8 s in the turn
        assert all(43.0 < x < 46.5 for x in r), r
        assert g.set_param("ROLL_LIMIT_DEG", 25.0).param_value == 25.0
        r = _roll_deg(hard_turn(0.8)[-20:])
        assert all(23.5 < x < 25.8 for x in r), r
        # the loiter too: WP_LOITER_RAD 25 m would take 28 deg of bank; it flies at the limit
        assert g.set_param("WP_LOITER_RAD", 25, P.MAV_PARAM_TYPE_INT16).param_value == 25.0
        assert g.command(P.MAV_CMD_DO_SET_MODE, 1, P.ARDUPLANE_MODES["LOITER"]) == P.MAV_RESULT_ACCEPTED
        time.sleep(1.0)
        g.drain()
        r = _roll_deg(g.collect(0.5, ["ATTITUDE"]))
        assert r and max(abs(x) for x in r) < 25.8, r
        assert vehicle.aircraft_end is None


def test_loiter_radius_guided_timeout_and_cruise_airspeed_follow_their_parameters(calm):
    with sitl(calm, speedup=20.0) as (vehicle, g):
        assert g.command(P.MAV_CMD_SET_MESSAGE_INTERVAL, P.MSG_ATTITUDE, 200_000) == P.MAV_RESULT_ACCEPTED
        assert g.command(P.MAV_CMD_SET_MESSAGE_INTERVAL, P.MSG_VFR_HUD, 200_000) == P.MAV_RESULT_ACCEPTED
        # WP_LOITER_RAD -120: a 120 m circle, counter-clockwise (a left bank)
        assert g.set_param("WP_LOITER_RAD", -120, P.MAV_PARAM_TYPE_INT16).param_value == -120.0
        # AIRSPEED_CRUISE 13.5 m/s: the energy controller holds it
        assert g.set_param("AIRSPEED_CRUISE", 13.5).param_value == 13.5
        time.sleep(2.0)                                               # 40 s of vehicle time
        g.drain()
        got = g.collect(0.5, ["ATTITUDE", "VFR_HUD"])
        roll = [math.degrees(m.roll) for m in got if m.get_type() == "ATTITUDE"]
        airspeed = [m.airspeed for m in got if m.get_type() == "VFR_HUD"]
        expected = math.degrees(math.atan(13.5 ** 2 / (G * 120.0)))   # 8.8 deg
        assert roll and abs(sum(roll) / len(roll) + expected) < 1.5, (roll, expected)
        assert airspeed and all(abs(a - 13.5) < 0.4 for a in airspeed), airspeed
        # GUIDED_TIMEOUT 1 s: one target, then the vehicle loiters after 1 s, not 3
        assert g.set_param("GUIDED_TIMEOUT", 1.0).param_value == 1.0
        assert g.command(P.MAV_CMD_DO_SET_MODE, 1, P.ARDUPLANE_GUIDED) == P.MAV_RESULT_ACCEPTED
        g.target(10.0)
        time.sleep(0.3)                                               # 6 s of vehicle time
        ev = list(vehicle.events)
        t_target = [t for t, what in ev if what == "mode GUIDED"][-1]
        t_out = [t for t, what in ev if what.startswith("GUIDED targets timed out")][-1]
        assert 0.9 < t_out - t_target < 1.5, (t_target, t_out)


def test_px4_profile_parameters(calm):
    with sitl(calm, autopilot="px4", initial_mode="AUTO.LOITER") as (vehicle, g):
        g.drain()
        g.mav.param_request_list_send(1, 1)
        names = {m.param_id for m in g.collect(1.0, ["PARAM_VALUE"])}
        assert names == {s.name for s in PX4_PARAMS}
        m = g.param("MAV_SYS_ID")
        assert m.param_type == P.MAV_PARAM_TYPE_INT32
        assert struct.unpack("<i", struct.pack("<f", m.param_value))[0] == 1           # byte-wise, as PX4
        assert g.param("FW_R_LIM").param_value == 45.0
        assert g.set_param("FW_R_LIM", 40.0).param_value == 40.0
        assert vehicle.vehicle.roll_limit_rad == pytest.approx(math.radians(40.0))
        assert g.set_param("FW_R_LIM", 30.0).param_value == 40.0                         # PX4's range: 35 .. 75
        two = struct.unpack("<f", struct.pack("<i", 2))[0]
        assert g.set_param("MAV_SYS_ID", two, P.MAV_PARAM_TYPE_REAL32).param_type == P.MAV_PARAM_TYPE_INT32
        assert vehicle.params.table.get("MAV_SYS_ID") == 1.0                             # wrong type: refused
        g.set_param("MAV_SYS_ID", two, P.MAV_PARAM_TYPE_INT32)
        assert vehicle.params.table.get("MAV_SYS_ID") == 2.0
        # the mission protocol is the same
        upload_mission(g.conn, 1, 1, some_items(calm, 2))
        assert len(download_mission(g.conn, 1, 1)) == 3

"""The companion daemon: telemetry decoding, hostile input, failsafes, signing, end to end.

Everything runs on loopback with bounded waits; every vehicle thread/process started here is
stopped by its test (fixtures join them).
"""

from __future__ import annotations

import math
import os
import threading
import time

import pytest

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import ardupilotmega as mav2  # noqa: E402

from uavguide.link import protocol as P  # noqa: E402
from uavguide.link.connection import open_connection  # noqa: E402
from uavguide.flight import fly  # noqa: E402
from uavguide.link.companion import Companion, Failsafe  # noqa: E402
from uavguide.link.connection import free_udp_port  # noqa: E402
from uavguide.link.telemetry import TelemetryDecoder  # noqa: E402
from linkkit import DaemonRunner, received, until  # noqa: E402
from uavguide.types import AttitudeCommand, GuidanceDiagnostics, GuidanceOutput  # noqa: E402

HOME = (53.2194, 6.5665, 10.0)


@pytest.fixture(scope="module")
def mission(circle_mission):
    return circle_mission


# ------------------------------------------------------------------ decoder unit tests

_msg = received


def _att(t_ms, roll=0.1, pitch=0.05, yaw=0.5, p=0.0, q=0.0, r=0.2, **kw):
    return _msg("ATTITUDE", t_ms, roll, pitch, yaw, p, q, r, **kw)


def _lpos(t_ms, x=10.0, y=20.0, z=-50.0, vx=10.0, vy=5.0, vz=0.0, **kw):
    return _msg("LOCAL_POSITION_NED", t_ms, x, y, z, vx, vy, vz, **kw)


def _hb(mode=15, armed=True, typ=P.MAV_TYPE_FIXED_WING, ap=P.MAV_AUTOPILOT_ARDUPILOTMEGA, **kw):
    base = P.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (P.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
    return _msg("HEARTBEAT", typ, ap, base, mode, P.MAV_STATE_ACTIVE, **kw)


def test_decoder_propagates_and_goes_stale():
    d = TelemetryDecoder(1, HOME)
    assert d.feed(_att(1000), 0.0) and d.feed(_lpos(1000), 0.0)
    assert d.feed(_msg("VFR_HUD", 12.0, 11.0, 0, 50, 60.0, 0.0), 0.0)
    st = d.state_at(1.2)
    assert st is not None
    # a constant turn at the Euler yaw rate w (no wind): the velocity (10, 5) m/s turns by w t over
    # t = 0.2 s, and the position follows the arc: integral of R(w s) v ds
    w, t = 0.2 * math.cos(0.1) / math.cos(0.05), 0.2
    arc_n = 10.0 * math.sin(w * t) / w - 5.0 * (1 - math.cos(w * t)) / w
    arc_e = 5.0 * math.sin(w * t) / w + 10.0 * (1 - math.cos(w * t)) / w
    assert st.north_m == pytest.approx(10.0 + arc_n, abs=1e-9) and st.east_m == pytest.approx(20.0 + arc_e, abs=1e-9)
    assert abs(arc_n - 2.0) < 0.05 and abs(arc_e - 1.0) < 0.05       # ~ the straight line
    # the body yaw rate at 0.1 rad bank tilts the nose: Euler pitch rate q cos(roll) - r sin(roll);
    # the climb rate follows the pitch at |v_air,h| theta_dot (v_down falls by it, positive down)
    theta_dot = -0.2 * math.sin(0.1)
    vd_rate = -math.hypot(10.0, 5.0) * theta_dot
    assert st.v_down_m_s == pytest.approx(vd_rate * t, abs=1e-12)
    assert st.down_m == pytest.approx(-50.0 + 0.5 * vd_rate * t * t, abs=1e-12)
    # constant body yaw rate r = 0.2 rad/s (roll 0.1, pitch 0.05): yaw advances ~ r cos(roll)/cos(pitch) * dt
    assert st.yaw_rad == pytest.approx(0.5 + 0.2 * math.cos(0.1) / math.cos(0.05) * 0.2, abs=1e-6)
    assert st.airspeed_m_s == 12.0
    assert d.state_at(1.49) is not None and d.state_at(1.51) is None     # 0.5 s stale limit
    assert d.vehicle_time_s == 1.0


def test_either_stream_alone_going_stale_makes_the_state_stale():
    for stop in ("attitude", "position"):
        d = TelemetryDecoder(1, HOME)
        for k in range(0, 2001, 20):                      # 50 Hz for 2 s; one stream stops at 1 s
            t = k / 1000.0                                # straight and level (no rates: not frozen)
            if stop != "attitude" or k <= 1000:
                assert d.feed(_att(k, r=0.0), t)
            if stop != "position" or k <= 1000:
                assert d.feed(_lpos(k, x=10.0 + 10.0 * t, y=20.0 + 5.0 * t), t)
        assert d.state_at(1.4) is not None and d.state_at(2.0) is None, stop


def test_decoder_wind_from_direction_and_global_fallback():
    d = TelemetryDecoder(1, HOME)
    d.feed(_att(1000), 0.0)
    # wind FROM the west (270 deg) at 4 m/s: air mass moves east
    assert d.feed(_msg("WIND", 270.0, 4.0, 0.0), 0.0)
    # GLOBAL_POSITION_INT 100 m north of home, 50 m above it
    lat = int(round((HOME[0] + 100.0 / 111_250.0) * 1e7))
    assert d.feed(_msg("GLOBAL_POSITION_INT", 1000, lat, int(HOME[1] * 1e7), int((HOME[2] + 50) * 1000),
                       50_000, 300, 400, 0, 9000), 0.0)
    st = d.state_at(1.0)
    assert st.wind_north_m_s == pytest.approx(0.0, abs=1e-9) and st.wind_east_m_s == pytest.approx(4.0)
    assert st.north_m == pytest.approx(100.0, abs=1.0) and st.down_m == pytest.approx(-50.0, abs=0.01)
    assert (st.v_north_m_s, st.v_east_m_s) == (3.0, 4.0)
    # LOCAL_POSITION_NED is preferred while fresh
    d.feed(_lpos(1010, x=5.0), 0.0)
    assert d.state_at(1.01).north_m == pytest.approx(5.0)


def test_decoder_rejects_and_counts():
    d = TelemetryDecoder(1, HOME)
    assert not d.feed(_att(1000, sysid=7), 0.0)
    assert not d.feed(_att(1000, roll=float("nan")), 0.0)
    assert not d.feed(_att(1000, roll=4.0), 0.0)
    assert not d.feed(_lpos(1000, vx=float("inf")), 0.0)
    assert not d.feed(_msg("VFR_HUD", -1.0, 11.0, 0, 50, 60.0, 0.0), 0.0)
    assert not d.feed(_msg("VFR_HUD", 150.0, 11.0, 0, 50, 60.0, 0.0), 0.0)
    assert not d.feed(_msg("GLOBAL_POSITION_INT", 1000, 950_000_000, 0, 0, 0, 0, 0, 0, 0), 0.0)
    assert not d.feed(_msg("GLOBAL_POSITION_INT", 1000, 0, 0, 90_000_000, 0, 0, 0, 0, 0), 0.0)
    assert not d.feed(_msg("SCALED_PRESSURE", 1000, 1013.0, 0.0, 2000), 0.0)
    assert not d.feed(_hb(typ=P.MAV_TYPE_GCS, ap=P.MAV_AUTOPILOT_INVALID), 0.0)
    assert d.feed(_hb(mode=15), 0.0) and d.armed and d.custom_mode == 15
    assert d.feed(_att(2000), 0.0) and not d.feed(_att(1500), 0.0)
    c = d.counters
    assert c["other_system"] == 1 and c["non_finite"] == 2 and c["out_of_range"] == 5
    assert c["unknown_type"] == 1 and c["not_autopilot"] == 1 and c["reordered"] == 1
    assert d.attitude.values[0] == 0.1 and d.state_at(2.0) is None       # no position yet


def test_decoder_vehicle_clock_rate():
    d = TelemetryDecoder(1, HOME)
    for k in range(40):                      # vehicle runs 4x faster than the wall clock
        d.feed(_att(k * 100), k * 0.025)
    assert d.clock_rate == pytest.approx(4.0, rel=1e-6)
    assert d.vehicle_time_at(39 * 0.025 + 0.1) == pytest.approx(3.9 + 0.4)


# ------------------------------------------------------------------ a tiny fake vehicle

class FakeVehicle:
    """Flies east at 11.5 m/s, 50 m up; streams telemetry at 50 Hz; obeys DO_SET_MODE."""

    def __init__(self, port, *, mode=P.ARDUPLANE_MODES["FBWA"], speedup=1.0):
        self.conn = open_connection(f"udpin:127.0.0.1:{port}", source_system=1, source_component=1)
        self.mode, self.speedup, self.armed = mode, speedup, True
        self.cut = threading.Event()
        self.stop = threading.Event()
        self.targets: list[float] = []         # wall arrival times of SET_ATTITUDE_TARGET
        self.mode_requests: list[int] = []
        self.peer = False
        self.t0 = time.monotonic()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def vt(self):
        return (time.monotonic() - self.t0) * self.speedup

    def _run(self):
        mav = self.conn.mav
        next_hb = 0.0
        while not self.stop.is_set():
            self.conn.select(0.02)
            while (m := self.conn.recv_msg()) is not None:
                self.peer = True
                t = m.get_type()
                if t == "SET_ATTITUDE_TARGET":
                    self.targets.append(time.monotonic())
                elif t == "COMMAND_LONG":
                    if m.command == P.MAV_CMD_DO_SET_MODE:
                        self.mode = int(m.param2)
                        self.mode_requests.append(self.mode)
                    mav.command_ack_send(m.command, P.MAV_RESULT_ACCEPTED)
            if not self.peer:
                continue
            vt = self.vt()
            ms = int(vt * 1000)
            if vt >= next_hb:
                base = P.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (P.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)
                mav.heartbeat_send(P.MAV_TYPE_FIXED_WING, P.MAV_AUTOPILOT_ARDUPILOTMEGA, base, self.mode,
                                   P.MAV_STATE_ACTIVE)
                # its home: the test missions' (the daemon places the path by it, HOME_MISMATCH else)
                mav.home_position_send(532194000, 65665000, 10000, 0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0],
                                       0.0, 0.0, 0.0)
                next_hb = vt + 1.0
            if not self.cut.is_set():
                mav.attitude_send(ms, 0.0, 0.05, math.pi / 2, 0.0, 0.0, 0.0)
                mav.local_position_ned_send(ms, -120.0, -50.0 + 11.5 * vt, -50.0, 0.0, 11.5, 0.0)
                mav.vfr_hud_send(11.5, 11.5, 90, 50, 60.0, 0.0)

    def send_raw(self, data: bytes):
        for addr in list(getattr(self.conn, "clients", ())) or [self.conn.last_address]:
            if addr is not None:
                self.conn.port.sendto(data, addr)

    def close(self):
        self.stop.set()
        self.thread.join(2.0)
        self.conn.close()


@pytest.fixture
def fake():
    made = []

    def make(**kw):
        port = free_udp_port()
        v = FakeVehicle(port, **kw)
        made.append(v)
        return v, f"udpout:127.0.0.1:{port}"

    yield make
    for v in made:
        v.close()


DaemonThread = DaemonRunner
_until = until


def _companion(mission, url, tmp_path=None, **kw):
    kw.setdefault("take_control", True)
    return Companion(mission, connect=url, log_dir=tmp_path, console=None, **kw)


def test_hostile_input_is_ignored_and_counted(mission, fake):
    v, url = fake()
    d = DaemonThread(_companion(mission, url))
    try:
        assert _until(lambda: len(v.targets) > 10, 5.0)
        other = mav2.MAVLink(None, srcSystem=42, srcComponent=1)
        good = mav2.MAVLink(None, srcSystem=1, srcComponent=1)
        for _ in range(5):        # well-formed but hostile: another system, NaN, a foreign "MANUAL"
            v.send_raw(good.attitude_encode(int(v.vt() * 1000), 3.0, 0, 0, 0, 0, 0).pack(other))
            v.send_raw(good.attitude_encode(int(v.vt() * 1000), float("nan"), 0, 0, 0, 0, 0).pack(good))
            v.send_raw(good.heartbeat_encode(P.MAV_TYPE_FIXED_WING, P.MAV_AUTOPILOT_ARDUPILOTMEGA, 0,
                                             P.ARDUPLANE_MODES["MANUAL"], 0).pack(other))
            time.sleep(0.02)
        for _ in range(5):        # garbage and truncated frames
            v.send_raw(os.urandom(200))
            v.send_raw(good.attitude_encode(1, 0, 0, 0, 0, 0, 0).pack(good)[:15])
            time.sleep(0.02)
        n = len(v.targets)
        assert _until(lambda: len(v.targets) > n + 30, 5.0), "daemon stopped commanding"
        c = d.comp.decoder.counters
        assert c.get("other_system", 0) >= 10 and c.get("non_finite", 0) >= 5 and c.get("bad_data", 0) >= 1
        assert d.comp.passive_reason is None        # the foreign MANUAL heartbeat changed nothing
    finally:
        d.join()


def test_telemetry_cut_stops_sending_then_resumes(mission, fake):
    v, url = fake()
    d = DaemonThread(_companion(mission, url))
    try:
        assert _until(lambda: len(v.targets) > 20, 5.0)
        v.cut.set()
        t_cut = time.monotonic()
        time.sleep(1.0)
        last = max(v.targets)
        # the 0.5 s stale limit, plus a cycle's scheduling on a loaded machine
        assert last - t_cut < 0.75, f"sent {last - t_cut:.2f} s after the telemetry cut"
        assert d.comp.telemetry_failsafe == Failsafe.TELEMETRY_STALE and d.comp.failsafe_counts.get("TELEMETRY_STALE") == 1
        v.cut.clear()
        assert _until(lambda: max(v.targets) > t_cut + 1.0, 2.0), "did not resume"
        assert d.comp.telemetry_failsafe is None
    finally:
        d.join()


def test_disarming_ends_guidance_for_good(mission, fake):
    v, url = fake()
    d = DaemonThread(_companion(mission, url))
    try:
        assert _until(lambda: len(v.targets) > 20, 5.0)
        v.armed = False                   # still GUIDED, but disarmed: seen with the next heartbeat
        assert _until(lambda: d.comp.passive_reason == Failsafe.MODE_CHANGED, 3.0)
        n = len(v.targets)
        v.armed = True                    # re-armed: the daemon does not take control back
        assert not _until(lambda: len(v.targets) - n > 1, 2.5), "commanded again after re-arming"
        assert d.comp.status == "mode_changed"
    finally:
        d.join()


def test_pilot_mode_change_stops_and_never_retakes(mission, fake):
    v, url = fake()
    d = DaemonThread(_companion(mission, url))
    try:
        assert _until(lambda: len(v.targets) > 20, 5.0)
        # GUIDED, and nothing else; more than once when the vehicle's 1 Hz heartbeat that shows
        # the switch comes after the daemon's 1 s retry (a race of the two clocks, not a fault)
        requests = list(v.mode_requests)
        assert requests and set(requests) == {P.ARDUPLANE_GUIDED}, requests
        v.mode = P.ARDUPLANE_MODES["MANUAL"]      # the pilot takes over; seen with the next heartbeat
        t_change = time.monotonic()
        assert _until(lambda: d.comp.passive_reason == Failsafe.MODE_CHANGED, 3.0)
        t_seen = time.monotonic()
        n, n_requests = len(v.targets), len(v.mode_requests)
        # stopped for good: no target and no mode request over the next 1.5 s (the retry is 1 s)
        assert not _until(lambda: len(v.targets) - n > 1 or len(v.mode_requests) > n_requests, 1.5), \
            "kept sending, or asked for GUIDED again, after the mode change"
        # seen with the next heartbeat (1 Hz: at most about 1 s), plus scheduling on a loaded machine
        assert t_seen - t_change < 2.0
        # the last target left before the change was seen (its arrival noted within 0.3 s)
        assert v.targets[-1] < t_seen + 0.3
    finally:
        d.join()


def test_broken_law_is_not_sent(mission, fake):
    from uavguide.guidance.base import GuidanceLaw

    class NanLaw(GuidanceLaw):
        def step(self, st):
            cmd = AttitudeCommand(st.t_s, float("nan"), 0.0, 0.0, None, 11.5, 0.0)
            return GuidanceOutput(cmd, GuidanceDiagnostics(0.0, 0.0, 0.0, 0.0, 0.0))

    v, url = fake(mode=P.ARDUPLANE_GUIDED)
    d = DaemonThread(_companion(mission, url, law=NanLaw()))
    try:
        assert _until(lambda: d.comp.commands_refused.get("non-finite", 0) > 30, 5.0)
        assert v.targets == [] and d.comp.commands_sent == 0
        assert d.comp.failsafe_counts["COMMAND_INVALID"] > 30
    finally:
        d.join()


# ------------------------------------------------------------------ against the real SITL vehicle

@pytest.fixture
def sitl(mission):
    from uavguide.sitl.server import SitlVehicle

    made = []

    def make(**kw):
        port = free_udp_port()
        kw.setdefault("model", "reduced")
        kw.setdefault("speedup", 8.0)
        veh = SitlVehicle(mission, listen=f"udpin:127.0.0.1:{port}", **kw)
        stop = threading.Event()
        th = threading.Thread(target=veh.run, args=(stop, 600.0), daemon=True)
        th.start()
        made.append((veh, stop, th))
        return veh, f"udpout:127.0.0.1:{port}"

    yield make
    for veh, stop, th in made:
        stop.set()
        th.join(5.0)
        veh.close()


def test_geofence_altitude_band_requests_rtl(mission, sitl):
    veh, url = sitl(initial_mode="FBWA")
    comp = _companion(mission, url, geofence_alt_band_m=(60.0, 120.0))   # it flies at 50 m
    comp.run(duration_s=math.inf, wall_timeout_s=4.0)
    assert comp.failsafe_counts.get("GEOFENCE") == 1 and comp.passive_reason == Failsafe.GEOFENCE
    assert veh.mode_name == "RTL" and comp.commands_sent == 0
    inside = _companion(mission, url, geofence_alt_band_m=(40.0, 120.0))
    # the band alone, both sides: 10 and 200 m are out, 50 m is in
    for alt, out in ((10.0, True), (50.0, False), (200.0, True)):
        problem = inside.supervisor.geofence.problem(0.0, 0.0, alt)
        assert (problem is not None) is out and (not out or "outside the band" in problem), (alt, problem)


def test_geofence_requests_rtl(mission, sitl):
    veh, url = sitl(initial_mode="FBWA")
    comp = _companion(mission, url, geofence_radius_m=100.0)    # starts 120 m from home
    comp.run(duration_s=math.inf, wall_timeout_s=4.0)
    assert comp.failsafe_counts.get("GEOFENCE") == 1 and comp.passive_reason == Failsafe.GEOFENCE
    assert veh.mode_name == "RTL" and comp.commands_sent == 0


def test_signed_link_flies_and_refuses_unsigned(mission, sitl, tmp_path):
    key = bytes(range(32))
    veh, url = sitl(initial_mode="FBWA", signing_key=key)
    comp = _companion(mission, url, signing_key=key)
    d = DaemonThread(comp, wall_timeout_s=8.0)
    try:
        assert _until(lambda: comp.in_control and veh.stats()["targets_accepted"] > 50, 6.0)
        # an unsigned GCS saying "MANUAL" to the vehicle is refused
        gcs = open_connection(url, source_system=255, source_component=190)
        try:
            for _ in range(5):
                gcs.mav.heartbeat_send(P.MAV_TYPE_GCS, P.MAV_AUTOPILOT_INVALID, 0, 0, 0)
                gcs.mav.command_long_send(1, 1, P.MAV_CMD_DO_SET_MODE, 0, 1, P.ARDUPLANE_MODES["MANUAL"],
                                          0, 0, 0, 0, 0)
                time.sleep(0.05)
            time.sleep(0.3)
        finally:
            gcs.close()
        assert veh.mode_name == "GUIDED" and comp.passive_reason is None
    finally:
        d.join()
    # an unsigned companion cannot take control of a signed vehicle
    veh2, url2 = sitl(initial_mode="FBWA", signing_key=key)
    comp2 = _companion(mission, url2)
    comp2.run(duration_s=math.inf, wall_timeout_s=2.5)
    assert veh2.mode_name == "FBWA" and veh2.stats()["targets_accepted"] == 0


def test_fly_builtin_sitl_end_to_end(mission, tmp_path):
    from uavguide.log.mcap_log import read_flight_log

    t0 = time.monotonic()
    # 4x: the daemon's 60 Hz is 240 cycles a wall second; at 8x a machine kept busy by two
    # other processes made it skip half its cycles (1107 targets of 2400)
    summary = fly(mission, log_dir=tmp_path, duration_s=40.0, speedup=4.0, sitl_model="reduced",
                  console=None, wall_timeout_s=40.0)
    assert time.monotonic() - t0 < 40.0
    assert summary["status"] == "completed" and summary["model"] == "mavlink:ardupilot"
    # the second half of 40 s on the 80 m circle: measured 0.21-0.23 m RMS, 0.70 m max
    assert summary["steady_cross_track_rms_m"] < 0.6 and summary["steady_cross_track_max_m"] < 1.8
    link = summary["link"]
    assert link["commands_sent"] > 1500 and link["commands_refused"] == 0     # 60 Hz x 40 s = 2400
    assert link["uncommanded_fraction"] <= 0.01
    # at 4x a 125 ms hiccup of either process is 0.5 s of vehicle time: a stale blip is tolerated
    assert set(link["failsafes"]) <= {"TELEMETRY_STALE"} and link["failsafes"].get("TELEMETRY_STALE", 0) <= 2
    for name in ("flight.mcap", "track.png", "errors.png", "attitude.png", "summary.json"):
        assert (tmp_path / name).stat().st_size > 0
    log = read_flight_log(tmp_path / "flight.mcap")
    ch = log.run("main").channels
    assert {"state", "command", "diagnostics", "link", "mavlink_in", "mavlink_out"} <= set(ch)
    assert len(ch["state"]["t_s"]) == len(ch["command"]["t_s"]) > 2000

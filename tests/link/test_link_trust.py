"""Telemetry the daemon can trust, and honest end states (issue: flight safety under attack).

Each test reproduces one attack or fault found in review - a forged clock stamp, a heartbeat
from another component or address, a vehicle that never answers, a drifting or jumping
position, a frozen attitude, a link that dies and comes back - and checks what the daemon
does about it.  Decoder tests are pure; daemon tests run on loopback with bounded waits and
stop every thread they start.
"""

from __future__ import annotations

import math
import os
import socket
import threading
import time

import pytest

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import ardupilotmega as mav2  # noqa: E402

from uavguide.link import protocol as P  # noqa: E402
from uavguide.link import telemetry as T  # noqa: E402
from uavguide.link.connection import open_connection  # noqa: E402
from uavguide.link.companion import Companion, Failsafe  # noqa: E402
from uavguide.link.connection import free_udp_port  # noqa: E402
from uavguide.link.telemetry import TelemetryDecoder  # noqa: E402
from linkkit import DaemonRunner, received, until  # noqa: E402

HOME = (53.2194, 6.5665, 10.0)
GUIDED, FBWA, MANUAL = P.ARDUPLANE_GUIDED, P.ARDUPLANE_MODES["FBWA"], P.ARDUPLANE_MODES["MANUAL"]


@pytest.fixture(scope="module")
def mission(circle_mission):
    return circle_mission


# ------------------------------------------------------------------ messages for the decoder

_msg = received


def _att(t_ms, roll=0.0, pitch=0.05, yaw=math.pi / 2, p=0.0, q=0.0, r=0.0, **kw):
    return _msg("ATTITUDE", t_ms, roll, pitch, yaw, p, q, r, **kw)


def _lpos(t_ms, x=0.0, y=0.0, z=-50.0, vx=0.0, vy=11.5, vz=0.0, **kw):
    return _msg("LOCAL_POSITION_NED", t_ms, x, y, z, vx, vy, vz, **kw)


def _hb(mode=GUIDED, armed=True, **kw):
    base = P.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (P.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
    return _msg("HEARTBEAT", P.MAV_TYPE_FIXED_WING, P.MAV_AUTOPILOT_ARDUPILOTMEGA, base, mode,
                P.MAV_STATE_ACTIVE, **kw)


def _fly_east(d: TelemetryDecoder, t0_s: float, t1_s: float, *, wall0=0.0, hz=50.0, y0=0.0):
    """Genuine samples of straight flight east at 11.5 m/s (vehicle time = wall time - wall0)."""
    k0, k1 = int(round(t0_s * hz)), int(round(t1_s * hz))
    for k in range(k0, k1):
        t = k / hz
        ms = int(round(t * 1000))
        d.feed(_att(ms), wall0 + t)
        d.feed(_lpos(ms, y=y0 + 11.5 * t), wall0 + t)
        if k % int(hz) == 0:
            d.feed(_hb(), wall0 + t)


# ------------------------------------------------------------------ time

def test_a_day_ahead_stamp_is_rejected_and_moves_nothing():
    d = TelemetryDecoder(1, HOME)
    _fly_east(d, 0.0, 2.0)
    vt = d.vehicle_time_s
    assert not d.feed(_att(int((2.0 + 86400) * 1000)), 2.0)
    assert d.counters["time_jump"] == 1 and d.vehicle_time_s == vt
    assert d.vehicle_time_at(2.0) == pytest.approx(2.0, abs=0.05)
    _fly_east(d, 2.0, 3.0)                    # genuine samples go on being used
    assert d.state_at(2.98) is not None and d.counters.get("reordered", 0) == 0


def test_a_zero_stamp_is_not_a_reboot():
    d = TelemetryDecoder(1, HOME)
    _fly_east(d, 0.0, 2.0)
    assert not d.feed(_att(0), 2.0)
    assert d.counters["time_jump"] == 1 and d.counters.get("vehicle_reboot", 0) == 0
    assert d.armed and d.custom_mode == GUIDED and d.clock_epoch == 0
    assert d.state_at(1.98) is not None


def test_a_position_stamped_ahead_does_not_freeze_the_position():
    d = TelemetryDecoder(1, HOME)
    _fly_east(d, 0.0, 2.0)
    assert not d.feed(_lpos(int(11.5 * 1000), y=11.5 * 11.5), 2.0)
    _fly_east(d, 2.0, 3.0)
    st = d.state_at(2.98)
    assert st is not None and st.east_m == pytest.approx(11.5 * 2.98, abs=0.2)


def test_a_real_reboot_is_adopted_only_when_consistent():
    d = TelemetryDecoder(1, HOME)
    _fly_east(d, 0.0, 5.0)
    # the vehicle reboots at wall 5.0: its clock restarts at 0, heartbeats go on
    d.feed(_hb(mode=FBWA), 5.2)
    for k in range(6):                        # a few samples: not yet adopted
        d.feed(_att(20 * k), 5.3 + 0.02 * k)
        d.feed(_lpos(20 * k, y=70.0), 5.3 + 0.02 * k)
    assert d.counters.get("vehicle_reboot", 0) == 0 and d.counters["time_jump"] >= 12
    d.feed(_hb(mode=FBWA), 5.5)
    for k in range(6, 40):
        d.feed(_att(20 * k), 5.3 + 0.02 * k)
        d.feed(_lpos(20 * k, y=70.0 + 0.23 * k), 5.3 + 0.02 * k)
    assert d.counters["vehicle_reboot"] == 1 and d.clock_epoch == 1
    assert d.vehicle_time_s == pytest.approx(0.78, abs=1e-9)
    assert d.state_at(0.78) is not None and d.custom_mode == FBWA


def test_a_forged_clock_never_wins_while_the_real_one_speaks():
    d = TelemetryDecoder(1, HOME)
    _fly_east(d, 0.0, 2.0)
    # a consistent forged stream stamped an hour ahead, of two types, interleaved with the genuine one
    for k in range(100, 200):
        t = k / 50.0
        ms = int(round(t * 1000))
        d.feed(_att(ms), t)
        d.feed(_lpos(ms, y=11.5 * t), t)
        d.feed(_att(ms + 3_600_000, roll=0.5), t)
        d.feed(_lpos(ms + 3_600_000, y=999.0), t)
        if k % 50 == 0:
            d.feed(_hb(), t)
    assert d.clock_epoch == 0 and d.counters["time_jump"] == 200
    assert d.state_at(3.98).east_m == pytest.approx(11.5 * 3.98, abs=0.2)


def test_system_time_tells_a_reboot_the_stamps_cannot():
    unix0 = 1_765_000_000.0                   # UNIX time of the first boot
    d = TelemetryDecoder(1, HOME)
    for k in range(60):                       # 60 s up, SYSTEM_TIME at 1 Hz: one boot instant
        d.feed(_msg("SYSTEM_TIME", int((unix0 + k) * 1e6), k * 1000), float(k))
        _fly_east(d, float(k), k + 1.0)
    assert d.boot_epoch_s == pytest.approx(unix0, abs=0.01) and d.clock_epoch == 0
    # it reboots at wall 60 and is silent for 70 s: the new boot clock reads 70 s, later than
    # the old clock's 60 s, so the stamps alone look like a continuation
    wall = 130.0
    for k in range(3):
        w = wall + k
        d.feed(_hb(mode=FBWA), w - 0.5)
        assert d.feed(_att((70 + k) * 1000), w)
        d.feed(_msg("SYSTEM_TIME", int((unix0 + w) * 1e6), (70 + k) * 1000), w)
    assert d.counters["vehicle_reboot"] == 1 and d.clock_epoch == 1
    assert d.boot_epoch_s == pytest.approx(unix0 + 60.0, abs=0.01) and d.custom_mode == FBWA


# ------------------------------------------------------------------ who speaks for the vehicle

def test_only_the_autopilot_component_sets_mode_and_arming():
    d = TelemetryDecoder(1, HOME)
    _fly_east(d, 0.0, 1.0)
    assert not d.feed(_hb(mode=MANUAL, armed=False, comp=2), 1.0)
    assert d.counters["other_component"] == 1 and d.armed and d.custom_mode == GUIDED
    assert not d.feed(_att(1000, roll=1.0, comp=2), 1.0)
    # and before any vehicle is chosen, component 2 does not become the vehicle
    d2 = TelemetryDecoder(None, HOME)
    assert not d2.feed(_hb(comp=2), 0.0) and d2.vehicle_system_id is None
    d3 = TelemetryDecoder(None, HOME, vehicle_component=2)        # --target-component 2
    assert d3.feed(_hb(comp=2), 0.0) and d3.vehicle_system_id == 1


# ------------------------------------------------------------------ plausibility

def test_a_position_drifting_away_from_its_velocity_is_rejected():
    d = TelemetryDecoder(1, HOME)
    _fly_east(d, 0.0, 3.0)
    first = None
    for k in range(150, 300):                 # position drifts east at 30 m/s more than the velocity says
        t = k / 50.0
        ms = int(round(t * 1000))
        d.feed(_att(ms), t)
        ok = d.feed(_lpos(ms, y=11.5 * t + 30.0 * (t - 3.0)), t)
        if not ok and first is None:
            first = t
    # the dead-reckoned track follows accepted positions with time constant tau, so its residual
    # grows as r(t) = 30 tau (1 - exp(-t / tau)) and passes the gate at -tau ln(1 - gate / (30 tau)):
    # 0.274 s, caught at the next 50 Hz sample (measured 3.28 s)
    t_gate = -T.DR_TIME_CONSTANT_S * math.log(1.0 - T.DR_GATE_M / (30.0 * T.DR_TIME_CONSTANT_S))
    assert first is not None and 0.0 <= first - 3.0 - t_gate <= 0.02 + 1e-9, first
    # and every later sample stays rejected (measured 136 of 150, all from the first)
    assert d.counters["implausible_position_drift"] == round((5.98 - first) * 50) + 1
    assert d.state_at(5.98) is None and d.last_implausible[1] == "implausible_position_drift"
    assert d.counters.get("position_reanchored", 0) == 0     # a drift is never adopted


def test_a_gps_jump_is_rejected_and_a_lasting_offset_adopted_after_reanchor_s():
    d = TelemetryDecoder(1, HOME)
    _fly_east(d, 0.0, 3.0)
    assert not d.feed(_lpos(3000, x=100.0, y=11.5 * 3.0), 3.0)
    assert d.counters["implausible_position_jump"] == 1
    accepted = []
    for k in range(151, 151 + int(50 * (T.REANCHOR_S + 1))):   # the offset lasts
        t = k / 50.0
        ms = int(round(t * 1000))
        d.feed(_att(ms), t)
        if d.feed(_lpos(ms, x=100.0, y=11.5 * t), t):
            accepted.append(t)
    assert accepted and accepted[0] - 3.0 == pytest.approx(T.REANCHOR_S, abs=0.1)
    assert d.counters["position_reanchored"] == 1


def test_a_velocity_that_airspeed_and_wind_cannot_explain_is_rejected():
    d = TelemetryDecoder(1, HOME)
    d.feed(_msg("WIND", 270.0, 4.0, 0.0), 0.0)          # 4 m/s from the west
    d.feed(_msg("VFR_HUD", 11.5, 15.5, 90, 50, 60.0, 0.0), 0.0)
    assert d.feed(_att(0), 0.0) and d.feed(_lpos(0, vy=15.5), 0.0)     # 11.5 air + 4 wind
    d.feed(_msg("VFR_HUD", 11.5, 15.5, 90, 50, 60.0, 0.0), 0.02)
    assert not d.feed(_lpos(20, y=0.9, vy=45.0), 0.02)                 # 41 m/s through the air at 11.5
    assert d.last_reject_reason == "implausible_velocity"


def test_the_velocity_gate_adds_the_wind():
    """In a 12 m/s wind from the west at 11.5 m/s airspeed, 23.5 m/s east over the ground is
    what the aircraft does (accepted), and 11.5 m/s east - the airspeed without the wind - is
    not (12 m/s through the air too slow, beyond the 10 m/s gate)."""
    for vy, ok in ((23.5, True), (11.5, False)):
        d = TelemetryDecoder(1, HOME)
        d.feed(_msg("WIND", 270.0, 12.0, 0.0), 0.0)
        d.feed(_msg("VFR_HUD", 11.5, 23.5, 90, 50, 60.0, 0.0), 0.0)
        assert d.feed(_att(0), 0.0)
        assert d.feed(_lpos(0, vy=vy), 0.0) is ok, (vy, d.last_reject_reason)
        if not ok:
            assert d.last_reject_reason == "implausible_velocity"


def test_a_frozen_attitude_is_rejected_only_when_the_aircraft_moves():
    d = TelemetryDecoder(1, HOME)
    # straight and level with no rates: identical samples are fine
    for k in range(100):
        t = k / 50.0
        assert d.feed(_att(int(round(t * 1000))), t)
    # turning at 0.2 rad/s but the attitude repeats its last values
    d2 = TelemetryDecoder(1, HOME)
    rejected_at = None
    for k in range(100):
        t = k / 50.0
        ok = d2.feed(_att(int(round(t * 1000)), roll=0.3, r=0.2), t)
        if not ok and rejected_at is None:
            rejected_at = t
    assert rejected_at == pytest.approx(T.FROZEN_AFTER_S, abs=0.03)
    assert d2.last_implausible[1] == "implausible_attitude_frozen"


def test_impossible_rates_and_attitude_jumps_are_rejected():
    d = TelemetryDecoder(1, HOME)
    assert d.feed(_att(0), 0.0)
    assert not d.feed(_att(20, p=20.0), 0.02) and d.last_reject_reason == "implausible_rates"
    assert not d.feed(_att(40, roll=1.2), 0.04) and d.last_reject_reason == "implausible_attitude_jump"
    assert d.feed(_att(60, roll=0.01), 0.06)
    assert d.feed(_att(1200, roll=1.2), 1.2)      # after a second without samples: anchored again


# ------------------------------------------------------------------ a scriptable fake vehicle

class Vehicle:
    """Flies east at 11.5 m/s, 50 m up, from (-120, -50); 50 Hz telemetry; obeys DO_SET_MODE.

    ``silent`` (Event): sends nothing at all; ``drift_from`` (wall s): the position drifts
    east at 30 m/s from then on; ``quiet_until`` (wall s): nothing before then;
    ``timesync_delay_s``: TIMESYNC requests are answered this much later (a slow link).
    """

    def __init__(self, port, *, mode=FBWA):
        self.conn = open_connection(f"udpin:127.0.0.1:{port}", source_system=1, source_component=1)
        self.mode, self.armed = mode, True
        self.silent = threading.Event()
        self.stop = threading.Event()
        self.drift_from = math.inf
        self.quiet_until = 0.0
        self.targets: list[float] = []
        self.mode_requests: list[tuple[float, int]] = []
        self.stream_requests: list[float] = []
        self.peer = False
        self.timesync_delay_s = 0.0
        self.send_home = True
        self._timesync_due: list[tuple[float, int]] = []
        self.t0 = time.monotonic()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        mav = self.conn.mav
        next_hb = 0.0
        while not self.stop.is_set():
            self.conn.select(0.02)
            while (m := self.conn.recv_msg()) is not None:
                self.peer = True
                t = m.get_type()
                now = time.monotonic()
                if t == "SET_ATTITUDE_TARGET":
                    self.targets.append(now)
                elif t == "TIMESYNC" and m.tc1 == 0:
                    self._timesync_due.append((now + self.timesync_delay_s, m.ts1))
                elif t == "COMMAND_LONG":
                    if m.command == P.MAV_CMD_DO_SET_MODE:
                        self.mode = int(m.param2)
                        self.mode_requests.append((now, self.mode))
                    elif m.command == P.MAV_CMD_SET_MESSAGE_INTERVAL:
                        self.stream_requests.append(now)
                    if not self.silent.is_set():
                        mav.command_ack_send(m.command, P.MAV_RESULT_ACCEPTED)
            now = time.monotonic()
            if not self.peer or self.silent.is_set() or now < self.quiet_until:
                continue
            while self._timesync_due and self._timesync_due[0][0] <= now:
                mav.timesync_send(time.monotonic_ns(), self._timesync_due.pop(0)[1])
            vt = now - self.t0
            ms = int(vt * 1000)
            if vt >= next_hb:
                base = P.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (P.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)
                mav.heartbeat_send(P.MAV_TYPE_FIXED_WING, P.MAV_AUTOPILOT_ARDUPILOTMEGA, base, self.mode,
                                   P.MAV_STATE_ACTIVE)
                # its home: the test missions' (the daemon places the path by it, HOME_MISMATCH else)
                if self.send_home:
                    mav.home_position_send(532194000, 65665000, 10000, 0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0],
                                           0.0, 0.0, 0.0)
                next_hb = vt + 1.0
            drift = 30.0 * max(0.0, now - self.drift_from)
            mav.attitude_send(ms, 0.0, 0.05, math.pi / 2, 0.0, 0.0, 0.0)
            mav.local_position_ned_send(ms, -120.0, -50.0 + 11.5 * vt + drift, -50.0, 0.0, 11.5, 0.0)
            mav.vfr_hud_send(11.5, 11.5, 90, 50, 60.0, 0.0)

    def send_raw(self, data: bytes):
        for addr in list(getattr(self.conn, "clients", ())):
            self.conn.port.sendto(data, addr)

    def close(self):
        self.stop.set()
        self.thread.join(2.0)
        self.conn.close()


@pytest.fixture
def vehicle():
    made = []

    def make(**kw):
        v = Vehicle(port := free_udp_port(), **kw)
        made.append(v)
        return v, f"udpout:127.0.0.1:{port}"

    yield make
    for v in made:
        v.close()


Daemon = DaemonRunner
_until = until


def _companion(mission, url, **kw):
    kw.setdefault("take_control", True)
    kw.setdefault("console", None)
    return Companion(mission, connect=url, **kw)


_FORGER = mav2.MAVLink(None, srcSystem=1, srcComponent=1)


def _frame(msg, sysid=1, comp=1) -> bytes:
    _FORGER.srcSystem, _FORGER.srcComponent = sysid, comp
    return msg.pack(_FORGER)


def _forged_heartbeat(mode=MANUAL, armed=False, sysid=1, comp=1) -> bytes:
    base = P.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (P.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
    return _frame(mav2.MAVLink_heartbeat_message(P.MAV_TYPE_FIXED_WING, P.MAV_AUTOPILOT_ARDUPILOTMEGA, base,
                                                 mode, P.MAV_STATE_ACTIVE, 3), sysid, comp)


def test_a_heartbeat_from_component_2_does_not_end_guidance(mission, vehicle):
    v, url = vehicle()
    d = Daemon(_companion(mission, url))
    try:
        assert _until(lambda: len(v.targets) > 20, 8.0)
        for _ in range(3):
            v.send_raw(_forged_heartbeat(comp=2))
            time.sleep(0.05)
        n = len(v.targets)
        # still commanding: 20 more targets (a third of a second at 60 Hz; waited for up to 3 s)
        assert _until(lambda: len(v.targets) - n > 20, 3.0) and d.comp.passive_reason is None
        assert d.comp.decoder.counters["other_component"] >= 3
    finally:
        d.join()


def _heartbeat_with_status(status, comp=1, mode=GUIDED) -> bytes:
    base = P.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | P.MAV_MODE_FLAG_SAFETY_ARMED
    return _frame(mav2.MAVLink_heartbeat_message(P.MAV_TYPE_FIXED_WING, P.MAV_AUTOPILOT_ARDUPILOTMEGA, base,
                                                 mode, status, 3), 1, comp)


def test_vehicle_warnings_reach_the_console_bounded_and_its_emergency_ends_the_flight(mission, vehicle):
    v, url = vehicle()
    said = []
    d = Daemon(_companion(mission, url, console=said.append))
    try:
        assert _until(lambda: len(v.targets) > 20, 8.0)
        # a flood of 300 warnings, and INFO texts that are not said
        for i in range(300):
            v.send_raw(_frame(mav2.MAVLink_statustext_message(P.MAV_SEVERITY_WARNING, f"warn {i}".encode(), 0, 0)))
            v.send_raw(_frame(mav2.MAVLink_statustext_message(6, b"just info", 0, 0)))
            if i % 20 == 19:
                time.sleep(0.01)          # bursts of 40 datagrams: a loaded machine's socket buffer holds them
        # an EMERGENCY heartbeat from another component (a spoofer, a camera): nothing changes
        v.send_raw(_heartbeat_with_status(P.MAV_STATE_EMERGENCY, comp=2))
        _until(lambda: d.comp._statustexts >= 300, 5.0)
        n = len(v.targets)
        assert _until(lambda: len(v.targets) - n > 20, 3.0) and d.comp.passive_reason is None
        got = d.comp._statustexts
        assert got >= 250, got                      # UDP: a few may be lost under load (measured 300)
        warned = [x for x in said if "vehicle says (WARNING)" in x]
        assert len(warned) == 20 + got // 100       # the first 20, then every 100th
        assert not any("just info" in x for x in said)
        # the autopilot itself says EMERGENCY: no more targets, and the flight ends at once
        v.send_raw(_heartbeat_with_status(P.MAV_STATE_EMERGENCY))
        assert _until(lambda: not d.thread.is_alive(), 3.0), "the flight did not end"
        n = len(v.targets)
        time.sleep(0.2)
        assert len(v.targets) == n
        assert d.comp.status == "vehicle_emergency" and d.comp.passive_reason == Failsafe.VEHICLE_EMERGENCY
        assert any("FAILSAFE VEHICLE_EMERGENCY" in x for x in said)
    finally:
        d.join()


def test_a_vehicle_that_never_says_where_home_is_is_not_flown(mission, vehicle, monkeypatch):
    import uavguide.link.supervisor as S

    monkeypatch.setattr(S, "HOME_WAIT_S", 1.5)
    v, url = vehicle()
    v.send_home = False                  # no HOME_POSITION, no GPS_GLOBAL_ORIGIN: where is the path?
    said = []
    d = Daemon(_companion(mission, url, console=said.append))
    try:
        assert _until(lambda: not d.thread.is_alive(), 8.0), "the flight did not end"
        assert d.comp.status == "home_mismatch" and d.comp.passive_reason == Failsafe.HOME_MISMATCH
        assert v.targets == [] and d.comp.commands_sent == 0
        assert any("HOME_MISMATCH" in x and "no HOME_POSITION or GPS_GLOBAL_ORIGIN" in x for x in said), said
        assert any("not known" in x for x in said)          # it said why it waited first
    finally:
        d.join()


def test_a_udpout_link_hears_only_its_peer(mission, vehicle):
    v, url = vehicle()
    d = Daemon(_companion(mission, url))
    try:
        assert _until(lambda: len(v.targets) > 20, 8.0)
        # the daemon's own port, as seen by the vehicle: an attacker on another port sends it "MANUAL"
        daemon_addr = next(iter(v.conn.clients))
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as evil:
            evil.bind(("127.0.0.1", 0))
            for _ in range(5):
                evil.sendto(_forged_heartbeat(), daemon_addr)
                time.sleep(0.02)
        n = len(v.targets)
        # still commanding: 20 more targets (a third of a second at 60 Hz; waited for up to 3 s)
        assert _until(lambda: len(v.targets) - n > 20, 3.0) and d.comp.passive_reason is None
        assert d.comp.stats()["other_source_dropped"] >= 5
    finally:
        d.join()


def test_a_system_that_never_answers_is_passed_over(mission, vehicle):
    v, url = vehicle()
    v.quiet_until = time.monotonic() + 1.5           # the real vehicle speaks only after 1.5 s
    hb42 = _forged_heartbeat(mode=FBWA, armed=True, sysid=42)
    comp = _companion(mission, url)
    d = Daemon(comp)
    try:
        end = time.monotonic() + 1.5
        while time.monotonic() < end:                # system 42 heartbeats first, and never sends telemetry
            if v.peer:
                v.send_raw(hb42)
            time.sleep(0.1)
        assert comp.decoder.vehicle_system_id == 42 and not comp.vehicle_found
        assert _until(lambda: len(v.targets) > 20, 10.0), "never flew the vehicle that answers"
        assert comp.decoder.vehicle_system_id == 1 and comp.stats()["passed_over_systems"] == [42]
    finally:
        d.join()


def test_forged_clock_stamps_change_nothing_in_flight(mission, vehicle):
    v, url = vehicle()
    comp = _companion(mission, url)
    d = Daemon(comp)
    try:
        assert _until(lambda: len(v.targets) > 30, 8.0)
        vt = comp.decoder.vehicle_time_s
        v.send_raw(_frame(mav2.MAVLink_attitude_message(int((vt + 86400) * 1000), 0, 0, 0, 0, 0, 0)))
        v.send_raw(_frame(mav2.MAVLink_attitude_message(0, 0, 0, 0, 0, 0, 0)))
        v.send_raw(_frame(mav2.MAVLink_local_position_ned_message(int((vt + 9.5) * 1000), 0, 0, -50, 0, 0, 0)))
        n = len(v.targets)
        assert _until(lambda: len(v.targets) - n > 40, 4.0), "stopped sending after forged stamps"
        # a day-ahead stamp once made it skip 5,183,999 cycles; a loaded machine may skip a few
        assert comp.cycles_skipped < 30 and comp.decoder.counters["time_jump"] == 3
        assert comp.decoder.counters.get("vehicle_reboot", 0) == 0 and comp.passive_reason is None
        assert comp.telemetry_failsafe is None
    finally:
        d.join()


def test_a_drifting_position_fails_safe_with_telemetry_implausible(mission, vehicle):
    v, url = vehicle()
    comp = _companion(mission, url)
    d = Daemon(comp)
    try:
        assert _until(lambda: len(v.targets) > 30, 8.0)
        v.drift_from = time.monotonic()
        t_drift = v.drift_from
        assert _until(lambda: comp.telemetry_failsafe == Failsafe.TELEMETRY_IMPLAUSIBLE, 3.0)
        time.sleep(0.5)
        assert max(v.targets) - t_drift < 1.6, "kept commanding on a drifting position"
        assert comp.failsafe_counts.get("TELEMETRY_IMPLAUSIBLE") == 1
    finally:
        d.join()


def test_a_lost_link_ends_link_lost(mission, vehicle):
    v, url = vehicle()
    comp = _companion(mission, url)
    d = Daemon(comp, duration_s=8.0)
    try:
        assert _until(lambda: len(v.targets) > 30, 8.0)
        v.silent.set()                         # the vehicle stops talking for good
        t_cut = time.monotonic()
        d.join(stop=False)                     # the flight runs out its duration
    finally:
        d.stop.set()
    assert comp.status == "link_lost" and comp.failsafe_counts.get("LINK_LOST") == 1
    assert len(comp.link_lost_at_s) == 1 and 0.0 < comp.link_lost_at_s[0] < 8.0
    assert max(v.targets) - t_cut < 0.6


def test_a_link_that_comes_back_resumes_only_in_guided_and_ends_degraded(mission, vehicle):
    v, url = vehicle()
    comp = _companion(mission, url)
    d = Daemon(comp, duration_s=16.0)
    try:
        assert _until(lambda: len(v.targets) > 30, 8.0)
        v.silent.set()
        assert _until(lambda: comp.link_lost_now, 5.0)
        v.mode = FBWA                          # meanwhile the pilot switched to FBWA
        n_streams, n_modes = len(v.stream_requests), len(v.mode_requests)
        v.silent.clear()
        assert _until(lambda: not comp.link_lost_now, 3.0)
        assert _until(lambda: len(v.stream_requests) > n_streams, 2.0), "did not ask for streams again"
        time.sleep(1.5)
        n = len(v.targets)
        assert len(v.mode_requests) == n_modes, "asked for GUIDED itself after the link came back"
        v.mode = GUIDED                        # the pilot selects GUIDED: guidance resumes
        t_guided = time.monotonic()
        assert _until(lambda: len(v.targets) > n + 20, 3.0)
        assert min(t for t in v.targets[n:]) > t_guided
        d.join(stop=False)
    finally:
        d.stop.set()
    assert comp.status == "degraded" and len(comp.link_lost_at_s) == 1


def test_a_flood_is_logged_at_a_bounded_rate_and_guidance_goes_on(mission, vehicle, tmp_path):
    from uavguide.link.companion import RAW_LOG_BURST, RAW_LOG_PER_TYPE_HZ
    from uavguide.log.mcap_log import read_flight_log

    v, url = vehicle()
    comp = _companion(mission, url, log_dir=tmp_path)
    d = Daemon(comp)
    flood = _frame(mav2.MAVLink_scaled_pressure_message(1000, 1013.0, 0.0, 2000, 0))
    try:
        assert _until(lambda: len(v.targets) > 30, 8.0)
        t0 = time.monotonic()
        n = len(v.targets)
        sent = 0
        while time.monotonic() - t0 < 1.0:        # as fast as loopback takes it, for a second
            for _ in range(200):
                v.send_raw(flood)
            sent += 200
        flood_s = time.monotonic() - t0
        # guidance went on *during* the flood: 60 targets a second on a quiet machine, 10 beside
        # two busy loops and another test run (scripts/stress_tests.py); a stalled daemon sends none
        during = [t for t in v.targets[n:] if t0 <= t <= t0 + flood_s]
        assert len(during) >= 5, f"guidance stalled under the flood ({len(during)} targets in {flood_s:.1f} s)"
        assert _until(lambda: len(v.targets) - n > 40, 3.0), "guidance did not go on after the flood"
    finally:
        d.join()
    received = comp.msgs_in_by_type.get("SCALED_PRESSURE", 0)
    unlogged = comp.mavlink_in_unlogged.get("SCALED_PRESSURE", 0)
    # a flood beyond the log's bucket (a burst of 500 and 250 a second): more than 5,000 in the
    # second on a quiet machine, 4,103 beside two busy loops and a CI run
    assert received > 2 * (RAW_LOG_BURST + RAW_LOG_PER_TYPE_HZ * (flood_s + 1.0)) and unlogged > 0
    rows = read_flight_log(tmp_path / "flight.mcap").run("main").channels["mavlink_in"]
    logged = sum(1 for t in rows["type"] if t == "SCALED_PRESSURE")
    assert logged + unlogged == received
    assert logged <= RAW_LOG_BURST + RAW_LOG_PER_TYPE_HZ * (flood_s + 1.0)


def test_the_lead_follows_the_measured_round_trip_and_forged_timesyncs_move_nothing(mission, vehicle):
    """The state is predicted one round trip ahead (what TIMESYNC measures); an answer to a
    request the daemon never sent - forged, or replayed - is refused and counted."""
    from uavguide.laws import build_law

    class Spy:       # the law, recording what it was given and the cycle it was given in
        def __init__(self, law):
            self.law, self.seen, self.comp = law, [], None

        def __getattr__(self, name):
            return getattr(self.law, name)

        def step(self, st):
            self.seen.append((self.comp._last_cycle[1], self.comp._t0_vehicle, self.comp.lead_s, st))
            return self.law.step(st)

    v, url = vehicle()
    v.timesync_delay_s = 0.15
    spy = Spy(build_law(mission))
    d = Daemon(comp := _companion(mission, url, law=spy))
    spy.comp = comp
    try:
        # TIMESYNC once a second, median of the newest 7: settled after a few answers. The
        # round trip is the 0.15 s hold plus both ends' scheduling (the fake polls every 20 ms):
        # within 0.03 s of 0.15 s on a quiet machine, 0.19 s beside two busy loops and a CI run
        assert _until(lambda: 0.14 < d.comp.lead_s < 0.23, 12.0), d.comp.lead_s
        assert _until(lambda: len(d.comp._rtts) >= 3, 6.0)
        lead_before = d.comp.lead_s
        # the state is stamped one lead after its cycle, and is where the vehicle is then:
        # the fake flies east at 11.5 m/s from -50 m at vehicle time 0
        t_cycle, t0, lead, st = spy.seen[-1]
        assert lead > 0.14 and st.t_s - t_cycle == pytest.approx(lead, abs=1e-9)
        assert st.east_m == pytest.approx(-50.0 + 11.5 * (t0 + st.t_s), abs=0.1)
        for k in range(10):       # answers that would say the round trip is 0.45 s
            ts1 = time.monotonic_ns() - 450_000_000 - k
            v.send_raw(_frame(mav2.MAVLink_timesync_message(time.monotonic_ns(), ts1)))
            time.sleep(0.02)
        assert _until(lambda: d.comp.decoder.counters.get("timesync_not_ours", 0) >= 10, 3.0)
        time.sleep(1.5)
        # forged answers would have said 0.45 s: the lead stays what the real round trips say
        assert abs(d.comp.lead_s - lead_before) < 0.03 and 0.14 < 2 * d.comp.latency_s < 0.23
    finally:
        d.join()


def test_lead_off_keeps_the_state_at_the_cycle(mission, vehicle):
    v, url = vehicle()
    v.timesync_delay_s = 0.15
    d = Daemon(_companion(mission, url, lead="off"))
    try:
        assert _until(lambda: d.comp.latency_s > 0.05, 12.0)
        assert d.comp.lead_s == 0.0
    finally:
        d.join()


@pytest.mark.parametrize("bad", ["soon", "-0.1", "0.6", "nan", "inf"])
def test_a_bad_lead_is_refused_with_its_value(mission, bad):
    from uavguide.errors import UavguideError
    from uavguide.link.companion import lead_setting

    with pytest.raises(UavguideError, match=r"lead must be auto, off or seconds in \[0, 0.5\], got"):
        lead_setting(bad)

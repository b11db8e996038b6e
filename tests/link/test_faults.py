"""Fault injection in the SITL vehicle: the spec language, the transport shim, and each fault
flown over loopback UDP against a plain pymavlink client.

Every loopback test picks a free port, runs the vehicle (reduced model, speedup 5-10) in a
thread with a vehicle-time bound, and stops the thread and closes both ends in a ``finally``.
Waits are bounded by the wall clock (pytest-timeout is not required).
"""

from __future__ import annotations

import collections
import contextlib
import math
import statistics
import time

import pytest
from linkkit import CALM, vehicle_running

from uavguide.cli.main import main as cli_main
from uavguide.errors import UavguideError
from uavguide.link import protocol as P
from uavguide.link.connection import open_connection, signature_check
from uavguide.sitl.faults import (KINDS, Fault, FaultShim, FaultSpecError, message_id, parse_fault,
                                  parse_faults)
from uavguide.sitl.server import SitlVehicle, run_sitl
from uavguide.mission.loader import load_mission_text

KEY = bytes(range(32))
ATTITUDE, LPN, GPI = 30, 32, 33


# ======================================================================== the language

@pytest.mark.parametrize("spec, kind, args, start, duration", [
    ("loss:30", "loss", {"pct": 30.0, "seed": 0}, 0.0, None),
    ("loss:12.5%,seed=7@10+5", "loss", {"pct": 12.5, "seed": 7}, 10.0, 5.0),
    ("latency:100", "latency", {"ms": 100.0, "jitter": 0.0, "seed": 0}, 0.0, None),
    ("latency:0.2s,jitter=30ms@1500ms", "latency", {"ms": 200.0, "jitter": 30.0, "seed": 0}, 1.5, None),
    ("latency:ms=50,jitter=25", "latency", {"ms": 50.0, "jitter": 25.0, "seed": 0}, 0.0, None),
    ("duplicate:5%", "duplicate", {"pct": 5.0, "seed": 0}, 0.0, None),
    ("reorder:20@3+2s", "reorder", {"pct": 20.0, "seed": 0}, 3.0, 2.0),
    ("dropout@20+5", "dropout", {}, 20.0, 5.0),
    ("gps_glitch", "gps_glitch", {"north": 0.0, "east": 100.0, "down": 0.0}, 0.0, None),
    ("gps_glitch:north=50m,down=-3@30+5", "gps_glitch", {"north": 50.0, "east": 0.0, "down": -3.0}, 30.0, 5.0),
    ("gps_drift@10", "gps_drift", {"north": 0.0, "east": 30.0}, 10.0, None),
    ("gps_drift:north=2m/s", "gps_drift", {"north": 2.0, "east": 0.0}, 0.0, None),
    ("frozen_attitude@4+1.5", "frozen_attitude", {}, 4.0, 1.5),
    ("bad_clock", "bad_clock", {"offset": 86400.0, "count": 1}, 0.0, None),
    ("bad_clock:-5,count=3@2", "bad_clock", {"offset": -5.0, "count": 3}, 2.0, None),
    ("bad_clock:zero", "bad_clock", {"offset": "zero", "count": 1}, 0.0, None),
    ("bad_clock:offset=zero,count=2", "bad_clock", {"offset": "zero", "count": 2}, 0.0, None),
    ("bad_clock:offset=1500ms", "bad_clock", {"offset": 1.5, "count": 1}, 0.0, None),
    ("forged_heartbeat", "forged_heartbeat", {"component": 2, "mode": None, "armed": 0, "source": "vehicle"},
     0.0, None),
    ("forged_heartbeat:5,mode=guided,armed=1,source=other@7", "forged_heartbeat",
     {"component": 5, "mode": "GUIDED", "armed": 1, "source": "other"}, 7.0, None),
    ("sign_poison@12", "sign_poison", {}, 12.0, None),
    ("reboot@60", "reboot", {}, 60.0, None),
    ("link_down@5+2", "link_down", {}, 5.0, 2.0),
    ("link_down", "link_down", {}, 0.0, None),
])
def test_parse_each_kind_with_defaults_and_units(spec, kind, args, start, duration):
    f = parse_fault(spec)
    assert (f.kind, f.args, f.start_s, f.duration_s, f.text) == (kind, args, start, duration, spec)
    assert f.timed == ("@" in spec)
    assert str(f) == spec


def test_every_kind_parses_and_windows():
    for kind in KINDS:
        spec = f"{kind}:1" if kind in ("loss", "latency", "duplicate", "reorder") else kind
        assert parse_fault(spec).kind == kind
    f = parse_fault("dropout@10+5")
    assert not f.active(9.99) and f.active(10.0) and f.active(14.99) and not f.active(15.0)
    g = parse_fault("dropout@10")
    assert g.active(1e9) and not g.active(9.0) and g.end_s == math.inf
    assert parse_fault("dropout").active(0.0)
    assert parse_fault("reboot@3").one_shot and parse_fault("forged_heartbeat@3").one_shot
    assert not parse_fault("forged_heartbeat@3+2").one_shot and not parse_fault("forged_heartbeat").one_shot
    # parse_faults takes strings and Fault objects; several combine, order kept
    fs = parse_faults(["loss:1", parse_fault("reboot@2"), "link_down@4+1"])
    assert [f.kind for f in fs] == ["loss", "reboot", "link_down"]
    assert parse_faults(None) == () and parse_faults("dropout")[0].kind == "dropout"
    assert isinstance(fs[0], Fault) and hash(fs[0]) == hash(parse_fault("loss:1"))


@pytest.mark.parametrize("spec, problem", [
    ("", "empty fault spec"),
    ("lossy:30", "unknown kind 'lossy' (valid kinds: loss, latency"),
    ("LOSS:30", "unknown kind 'LOSS'"),
    ("loss", "loss needs its pct"),
    ("loss:abc", "bad number 'abc' for pct"),
    ("loss:130", "percent outside 0..100"),
    ("loss:-1%", "percent outside 0..100"),
    ("loss:30ms", "bad unit 'ms'"),
    ("loss:30,rate=2", "unknown key 'rate' for loss (valid keys: pct, seed)"),
    ("loss:30,seed=1.5", "bad number '1.5' for seed"),
    ("loss:30,40", "expected key=value, got '40'"),
    ("loss:30,pct=40", "pct given twice"),
    ("latency:-5", "negative time '-5' for ms"),
    ("latency:100,jitter=x", "bad number 'x' for jitter"),
    ("dropout:5", "dropout takes no arguments"),
    ("dropout:mode=1", "unknown key 'mode' for dropout (valid keys: none)"),
    ("gps_glitch:100", "expected key=value, got '100'"),
    ("gps_glitch:west=3", "unknown key 'west'"),
    ("gps_drift:east=3s", "bad unit 's'"),
    ("bad_clock:count=0", "count must be >= 1"),
    ("forged_heartbeat:armed=2", "armed must be 0 or 1"),
    ("forged_heartbeat:source=gcs", "source must be 'vehicle' or 'other'"),
    ("forged_heartbeat:component=300", "component must be 0..255"),
    ("loss:30@-1", "negative time '-1' for the start"),
    ("loss:30@5+-2", "negative time '-2' for the duration"),
    ("loss:30@5+0", "the duration must be > 0"),
    ("loss:30@", "missing start time"),
    ("loss:30@x", "bad number 'x' for the start time"),
    ("loss:30@1@2", "more than one '@'"),
    ("reboot@5+2", "reboot is one-shot"),
    ("loss:30,", "empty argument"),
])
def test_bad_specs_name_the_spec_and_the_problem(spec, problem):
    with pytest.raises(FaultSpecError) as err:
        parse_fault(spec)
    msg = str(err.value)
    assert isinstance(err.value, UavguideError)
    assert msg.startswith(f"fault {spec!r}: ") and problem in msg and "\n" not in msg, msg


def test_cli_bad_fault_exits_2_with_one_line(capsys):
    assert cli_main(["sitl", "--model", "reduced", "--fault", "dropout", "--fault", "loss:150%"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["error: fault 'loss:150%': percent outside 0..100: '150%'"]
    # a mode name is checked against the autopilot's modes (before anything is opened)
    assert cli_main(["sitl", "--model", "reduced", "--autopilot", "px4",
                     "--fault", "forged_heartbeat:mode=GUIDED"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "fault 'forged_heartbeat:mode=GUIDED': unknown PX4 mode 'GUIDED'" in err[0]


def test_run_sitl_lists_the_faults(capsys):
    port = free_udp_port()
    rc = run_sitl("circle_wind", model="reduced", listen=f"udpin:127.0.0.1:{port}", speedup=20.0,
                  duration_s=1.0, faults=["loss:10%", "reboot@0.5"])
    assert rc == 0
    line = capsys.readouterr().out.strip()
    assert line.endswith("; faults: loss:10% reboot@0.5") and f"udpin:127.0.0.1:{port}" in line


# ======================================================================== the shim, offline

class FakeConn:
    def __init__(self):
        self.sent, self.incoming = [], []

    def write(self, buf):
        self.sent.append(bytes(buf))

    def recv(self, n=None):
        return self.incoming.pop(0) if self.incoming else b""


def frame(msgid: int, tag: int) -> bytes:
    """A stand-in MAVLink 2 frame: the shim only looks at the message id."""
    return bytes([0xFD, 1, 0, 0, tag, 1, 1, msgid & 0xFF, 0, 0, tag])


def test_shim_latency_jitter_queue_and_release():
    clock = [100.0]
    conn = FakeConn()
    shim = FaultShim(conn, ["latency:100,jitter=50"], clock=lambda: clock[0])
    for tag in range(20):
        conn.write(frame(30, tag))             # conn.write is the shim's now
        clock[0] += 0.01
    assert conn.sent == [] and shim.next_release() >= 100.1
    assert shim.pump(100.099) == 0 and conn.sent == []        # nothing before 100 ms
    clock[0] = 100.0 + 0.19 + 0.151
    shim.pump()
    assert sorted(conn.sent) == sorted(frame(30, t) for t in range(20))
    assert [b[-1] for b in conn.sent] != list(range(20))       # 50 ms jitter over 10 ms spacing reorders
    # incoming datagrams wait in the queue too, then come out of recv()
    conn.incoming.append(frame(0, 99))
    assert conn.recv() == b"" and not shim.has_input()
    clock[0] += 0.16
    shim.pump()
    assert shim.has_input() and conn.recv() == frame(0, 99)
    assert shim.counts["latency:100,jitter=50"] == 21
    shim.close()
    assert "write" not in vars(conn) and "recv" not in vars(conn)


def test_shim_duplicate_reorder_dropout_link_down_windows():
    conn = FakeConn()
    shim = FaultShim(conn, ["duplicate:100%@0+1", "reorder:100%@1+1", "dropout@2+1", "link_down@3+1"])
    shim.t_vehicle = 0.5
    conn.write(frame(30, 1))
    assert conn.sent == [frame(30, 1)] * 2
    conn.sent.clear()
    shim.t_vehicle = 1.5
    for tag in (2, 3, 4, 5):
        conn.write(frame(30, tag))
    assert [b[-1] for b in conn.sent] == [3, 2, 5, 4]        # each held one goes right after the next
    conn.sent.clear()
    shim.t_vehicle = 2.5
    conn.write(frame(30, 6))
    conn.write(frame(0, 7))
    assert conn.sent == [frame(0, 7)]                        # only HEARTBEAT in a dropout
    conn.sent.clear()
    shim.t_vehicle = 3.5
    conn.write(frame(0, 8))
    conn.incoming.append(frame(0, 9))
    assert conn.recv() == b"" and conn.sent == []
    shim.t_vehicle = 4.5
    conn.write(frame(30, 10))
    conn.incoming.append(frame(0, 11))
    assert conn.sent == [frame(30, 10)] and conn.recv() == frame(0, 11)
    assert shim.snapshot() == {"duplicate:100%@0+1": 1, "reorder:100%@1+1": 2, "dropout@2+1": 1,
                               "link_down@3+1": 2}
    assert message_id(frame(168, 0)) == 168 and message_id(b"\xfe\x00\x00\x01\x01\x1e") == 30


def test_shim_loss_is_seeded_and_independent_per_direction():
    def run(seed):
        conn = FakeConn()
        _shim = FaultShim(conn, [f"loss:50,seed={seed}"])      # it wraps conn in place
        for tag in range(200):
            conn.write(frame(30, tag % 256))
            conn.incoming.append(frame(30, tag % 256))
        got_in = [conn.recv() for _ in range(200)]
        return [b[-1] for b in conn.sent], [b[-1] for b in got_in if b]
    out1, in1 = run(3)
    assert run(3) == (out1, in1) and run(4) != (out1, in1)
    assert 60 < len(out1) < 140 and 60 < len(in1) < 140 and out1 != in1


# ======================================================================== loopback helpers

from uavguide.link.connection import free_udp_port  # noqa: E402  (one helper for a free loopback port)


@pytest.fixture(scope="module")
def calm():
    return load_mission_text(CALM, "calm.yaml")


Rec = collections.namedtuple("Rec", "wall vt msg addr")


class Client:
    """A companion-like pymavlink client (udpout) that records every message it receives with
    the wall time, the vehicle's time and the source address."""

    def __init__(self, port: int, vehicle: SitlVehicle, key: bytes | None = None):
        self.conn = open_connection(f"udpout:127.0.0.1:{port}", source_system=255, source_component=190,
                                    signing_key=key)
        self.mav = self.conn.mav
        self.vehicle = vehicle
        self.port = port
        self.records: list[Rec] = []
        self.last_addr = None
        sock = self.conn.port

        def recv(n=None):
            try:
                data, addr = sock.recvfrom(65535)
            except OSError:
                return b""
            self.last_addr = addr
            return data
        self.conn.recv = recv

    def close(self):
        self.conn.close()

    def poll(self, timeout: float):
        m = self.conn.recv_match(blocking=True, timeout=timeout)
        if m is not None:
            self.records.append(Rec(time.monotonic(), self.vehicle.t_s, m, self.last_addr))
        return m

    def hello(self, timeout_s: float = 5.0):
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            self.mav.heartbeat_send(P.MAV_TYPE_GCS, P.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            t_next = time.monotonic() + 0.1
            while time.monotonic() < t_next:
                m = self.poll(0.02)
                if m is not None and m.get_type() == "HEARTBEAT":
                    return m
        raise AssertionError("no HEARTBEAT from the vehicle")

    def command(self, cmd: int, *params, tries: int = 10, wait_s: float = 0.4):
        """COMMAND_LONG, resent until acknowledged (links may lose either way); (result, rtt_s)."""
        p = (list(params) + [0.0] * 7)[:7]
        for _ in range(tries):
            t0 = time.monotonic()
            self.mav.command_long_send(1, 1, cmd, 0, *p)
            while time.monotonic() < t0 + wait_s:
                m = self.poll(0.02)
                if m is not None and m.get_type() == "COMMAND_ACK" and m.command == cmd:
                    return m.result, time.monotonic() - t0
        raise AssertionError(f"command {cmd} not acknowledged")

    def stream(self, mid: int, interval_us: int, **kw):
        assert self.command(P.MAV_CMD_SET_MESSAGE_INTERVAL, mid, interval_us, **kw)[0] == P.MAV_RESULT_ACCEPTED

    def listen_until(self, t_vehicle: float, wall_max: float = 8.0, heartbeat_every: float = 0.1):
        """Record until the vehicle's clock reaches ``t_vehicle`` (bounded by ``wall_max``)."""
        end = time.monotonic() + wall_max
        next_hb = 0.0
        while self.vehicle.t_s < t_vehicle:
            now = time.monotonic()
            assert now < end, f"the vehicle did not reach t={t_vehicle} s (at {self.vehicle.t_s:.2f})"
            if heartbeat_every and now >= next_hb:
                self.mav.heartbeat_send(P.MAV_TYPE_GCS, P.MAV_AUTOPILOT_INVALID, 0, 0, 0)
                next_hb = now + heartbeat_every
            self.poll(0.01)

    def of(self, kind: str, since: int = 0) -> list[Rec]:
        return [r for r in self.records[since:] if r.msg.get_type() == kind]


@contextlib.contextmanager
def flying(mission, faults, *, speedup: float = 10.0, key: bytes | None = None, **kw):
    port = free_udp_port()
    vehicle = SitlVehicle(mission, model="reduced", listen=f"udpin:127.0.0.1:{port}", speedup=speedup,
                          signing_key=key, faults=faults, **kw)
    with vehicle_running(vehicle, 600.0, "sitl-faults"):
        client = Client(port, vehicle, key)
        try:
            yield vehicle, client
        finally:
            client.close()


def stamps(recs) -> list[int]:
    return [r.msg.time_boot_ms for r in recs]


def binomial_ok(k: int, n: int, p: float, sigmas: float = 4.5) -> bool:
    return abs(k - n * p) <= sigmas * math.sqrt(n * p * (1 - p)) + 2


# ======================================================================== each fault, flown

def test_loss_drops_that_share_both_ways(calm):
    with flying(calm, ["loss:30%"]) as (v, c):
        c.hello()
        c.stream(ATTITUDE, 50_000)
        t0 = v.t_s
        c.listen_until(t0 + 30.0, heartbeat_every=0)
        # uplink: 300 heartbeats, 30 % of them lost on the way in
        before = v.stats()["messages_received"]
        for _ in range(300):
            c.mav.heartbeat_send(P.MAV_TYPE_GCS, P.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            time.sleep(0.001)
        c.listen_until(v.t_s + 2.0, heartbeat_every=0)
        got_in = v.stats()["messages_received"] - before
        counts = v.stats()["faults"]
    att = [s for s in stamps(c.of("ATTITUDE")) if s >= t0 * 1000 + 500]
    clean = (max(att) - min(att)) // 50 + 1               # what a clean link delivers in that span
    assert clean >= 590                     # 30 s listened at 20 Hz, 0.5 s skipped (measured 708: 35 s in all)
    assert binomial_ok(len(set(att)), clean, 0.7), (len(set(att)), clean)
    assert binomial_ok(got_in, 300, 0.7), got_in
    assert counts["loss:30%"] > 0.2 * (clean + 300)


def test_latency_delays_each_way_by_the_added_time(calm):
    speedup = 5.0
    with flying(calm, ["latency:100ms@8"], speedup=speedup) as (v, c):
        c.hello()
        c.stream(ATTITUDE, 50_000)
        _, rtt_clean = c.command(P.MAV_CMD_SET_MESSAGE_INTERVAL, ATTITUDE, 50_000)
        c.listen_until(8.5, heartbeat_every=0)
        _, rtt_late = c.command(P.MAV_CMD_SET_MESSAGE_INTERVAL, ATTITUDE, 50_000, wait_s=1.0)
        c.listen_until(12.0, heartbeat_every=0)
        counts = v.stats()["faults"]
    # arrival wall time minus the send time the vehicle clock says (time_boot_ms / speedup):
    # a constant plus the link delay, as long as the vehicle keeps its pace
    offset = [(r.msg.time_boot_ms, r.wall - r.msg.time_boot_ms / 1000.0 / speedup) for r in c.of("ATTITUDE")]
    before = statistics.median(o for ms, o in offset if 3000 <= ms < 7800)
    during = statistics.median(o for ms, o in offset if ms >= 8500)
    assert 0.095 <= during - before <= 0.16, (before, during)
    assert rtt_clean < 0.1 and rtt_late >= 0.2, (rtt_clean, rtt_late)           # 100 ms each way
    assert counts["latency:100ms@8"] > 50


def test_duplicate_sends_some_datagrams_twice(calm):
    with flying(calm, ["duplicate:50%"]) as (v, c):
        c.hello()
        c.stream(ATTITUDE, 50_000)
        c.listen_until(v.t_s + 20.0)
        counts = v.stats()["faults"]
    att = c.of("ATTITUDE")
    seen = collections.Counter(stamps(att))
    twice = [ms for ms, n in seen.items() if n == 2]
    assert twice and max(seen.values()) == 2
    assert binomial_ok(len(twice), len(seen), 0.5), (len(twice), len(seen))
    first = {}
    for r in att:                                  # the copies are identical
        if r.msg.time_boot_ms in first:
            assert r.msg.get_msgbuf() == first[r.msg.time_boot_ms]
        first[r.msg.time_boot_ms] = r.msg.get_msgbuf()
    assert counts["duplicate:50%"] >= len(twice)


def test_reorder_makes_time_go_backwards_without_losing_anything(calm):
    with flying(calm, ["reorder:30%"]) as (v, c):
        c.hello()
        c.stream(ATTITUDE, 50_000)
        t0 = v.t_s
        c.listen_until(t0 + 20.0)
        counts = v.stats()["faults"]
    s = [ms for ms in stamps(c.of("ATTITUDE")) if ms >= t0 * 1000 + 200]
    back = sum(1 for a, b in zip(s, s[1:]) if b < a)
    assert back >= 40                       # measured 84 of 395 (a held ATTITUDE inverts when an ATTITUDE follows)
    assert len(set(s)) == len(s) and (max(s) - min(s)) // 50 + 1 - len(s) <= 1      # complete, no copies
    assert counts["reorder:30%"] >= back


def test_dropout_stops_telemetry_but_not_heartbeats(calm):
    with flying(calm, ["dropout@8+4"]) as (v, c):
        c.hello()
        c.stream(ATTITUDE, 100_000)
        c.listen_until(15.0)
        counts = v.stats()["faults"]
    att = stamps(c.of("ATTITUDE"))
    assert not [ms for ms in att if 8000 <= ms < 12000]
    assert [ms for ms in att if ms < 8000] and [ms for ms in att if ms >= 12000]
    i_last = max(i for i, r in enumerate(c.records) if r.msg.get_type() == "ATTITUDE" and r.msg.time_boot_ms < 8000)
    i_next = min(i for i, r in enumerate(c.records) if r.msg.get_type() == "ATTITUDE" and r.msg.time_boot_ms >= 12000)
    hbs = [r for r in c.records[i_last:i_next] if r.msg.get_type() == "HEARTBEAT"]
    assert len(hbs) >= 3
    assert counts["dropout@8+4"] >= 38


def _jumps(recs, t_ms):
    """(position jump, velocity jump, dt) across the first pair of samples straddling t_ms."""
    for a, b in zip(recs, recs[1:]):
        if a.msg.time_boot_ms < t_ms <= b.msg.time_boot_ms:
            dt = (b.msg.time_boot_ms - a.msg.time_boot_ms) / 1000.0
            pos = [getattr(b.msg, k) - getattr(a.msg, k) - getattr(a.msg, v) * dt
                   for k, v in (("x", "vx"), ("y", "vy"), ("z", "vz"))]
            vel = [getattr(b.msg, k) - getattr(a.msg, k) for k in ("vx", "vy", "vz")]
            return pos, vel
    raise AssertionError(f"no samples around {t_ms} ms")


def test_gps_glitch_jumps_the_position_not_the_velocity(calm):
    with flying(calm, ["gps_glitch@8+4"]) as (v, c):
        c.hello()
        c.mav.request_data_stream_send(1, 1, 6, 10, 1)      # POSITION: both position messages, same ticks
        c.listen_until(14.0)
        counts = v.stats()["faults"]
    lpn = c.of("LOCAL_POSITION_NED")
    for t_ms, sign in ((8000, 1), (12000, -1)):
        pos, vel = _jumps(lpn, t_ms)
        assert abs(pos[0]) < 3 and abs(pos[1] - sign * 100.0) < 3 and abs(pos[2]) < 1, pos
        assert max(abs(x) for x in vel) < 1.0, vel
    # GLOBAL_POSITION_INT carries the same (offset) position
    by_ms = {r.msg.time_boot_ms: r.msg for r in lpn}
    both = [(by_ms[r.msg.time_boot_ms], r.msg) for r in c.of("GLOBAL_POSITION_INT") if r.msg.time_boot_ms in by_ms]
    inside = [(lp, gp) for lp, gp in both if 8000 <= lp.time_boot_ms < 12000]
    assert len(inside) >= 38                # 4 s at 10 Hz: measured 40
    for lp, gp in inside:
        lat, lon, alt = v.vehicle.geodetic(lp.x, lp.y, lp.z)
        assert abs(gp.lat - lat) <= 2 and abs(gp.lon - lon) <= 2 and abs(gp.relative_alt + lp.z * 1000) <= 2
    _, lon_true, _ = v.vehicle.geodetic(inside[0][0].x, inside[0][0].y - 100.0, inside[0][0].z)
    assert abs(inside[0][1].lon - lon_true) > 5000                   # 100 m east is ~ 1e-3 deg
    assert counts["gps_glitch@8+4"] >= 2 * len(inside)               # each altered position message


def test_gps_drift_grows_at_the_rate(calm):
    with flying(calm, ["gps_drift@8+4"]) as (v, c):
        c.hello()
        c.stream(LPN, 50_000)
        c.listen_until(13.0)
    lpn = [r.msg for r in c.of("LOCAL_POSITION_NED")]
    i0 = max(i for i, m in enumerate(lpn) if m.time_boot_ms < 8000)
    drift = []                      # reported position minus where the reported velocity took it
    n = e = 0.0
    for a, b in zip(lpn[i0:], lpn[i0 + 1:]):
        if b.time_boot_ms >= 12000:
            break
        dt = (b.time_boot_ms - a.time_boot_ms) / 1000.0
        n += (a.vx + b.vx) / 2 * dt
        e += (a.vy + b.vy) / 2 * dt
        drift.append(((b.time_boot_ms - 8000) / 1000.0, b.x - lpn[i0].x - n, b.y - lpn[i0].y - e))
        assert abs(b.vy - a.vy) < 1.0 and abs(b.vx - a.vx) < 1.0        # velocity untouched
    assert len(drift) >= 76                 # 4 s at 20 Hz: measured 80
    ts = [d[0] for d in drift]
    slope_e = statistics.linear_regression(ts, [d[2] for d in drift]).slope
    slope_n = statistics.linear_regression(ts, [d[1] for d in drift]).slope
    assert abs(slope_e - 30.0) < 0.1 and abs(slope_n) < 0.1, (slope_n, slope_e)     # measured 29.99995, 1.4e-4
    assert abs(drift[-1][2] - 30.0 * drift[-1][0]) < 4.0


def test_frozen_attitude_repeats_while_time_advances(calm):
    with flying(calm, ["frozen_attitude@8+3"]) as (v, c):
        c.hello()
        c.stream(ATTITUDE, 50_000)
        c.listen_until(13.0)
        counts = v.stats()["faults"]
    att = [r.msg for r in c.of("ATTITUDE")]
    inside = [m for m in att if 8000 <= m.time_boot_ms < 11000]
    before = [m for m in att if 5000 <= m.time_boot_ms < 8000]
    after = [m for m in att if m.time_boot_ms >= 11000]
    assert len(inside) >= 58 and before and after          # 3 s at 20 Hz: measured 60
    assert len({(m.roll, m.pitch, m.yaw, m.rollspeed, m.yawspeed) for m in inside}) == 1
    t = [m.time_boot_ms for m in inside]
    assert t == sorted(t) and t[-1] - t[0] > 2800
    assert len({m.yaw for m in before}) > 10 and len({m.yaw for m in after}) > 10     # loitering: yaw turns
    assert abs(inside[0].yaw - before[-1].yaw) < 0.05                                 # frozen at the start
    assert counts["frozen_attitude@8+3"] == len(inside)


def test_bad_clock_shifts_exactly_n_stamps(calm):
    with flying(calm, ["bad_clock:100s,count=3@8", "bad_clock:zero,count=2@10"]) as (v, c):
        c.hello()
        c.stream(ATTITUDE, 50_000)
        c.listen_until(12.0)
        counts = v.stats()["faults"]
    att = stamps(c.of("ATTITUDE"))
    shifted = [ms for ms in att if ms > 90_000]
    zero = [i for i, ms in enumerate(att) if ms == 0]
    assert len(shifted) == 3 and all(108_000 <= ms < 108_300 for ms in shifted), shifted
    assert len(zero) == 2 and zero[1] == zero[0] + 1 and 9950 <= att[zero[0] - 1] < 10_000
    normal = [ms for ms in att if 0 < ms < 90_000]
    assert normal == sorted(normal) and max(normal) > 11_000
    assert counts == {"bad_clock:100s,count=3@8": 3, "bad_clock:zero,count=2@10": 2}


def test_forged_heartbeats_from_another_component_and_another_address(calm):
    with flying(calm, ["forged_heartbeat:mode=GUIDED,armed=1@6+3", "forged_heartbeat:source=other,mode=RTL@10"],
                armed=False) as (v, c):
        c.hello()
        c.listen_until(12.0)
        counts = v.stats()["faults"]
    hbs = c.of("HEARTBEAT")
    genuine = [r for r in hbs if r.msg.get_srcComponent() == 1 and r.addr[1] == c.port]
    comp2 = [r for r in hbs if r.msg.get_srcComponent() == 2]
    other = [r for r in hbs if r.addr[1] != c.port]
    assert genuine and all(r.msg.custom_mode == P.ARDUPLANE_MODES["LOITER"]
                           and not r.msg.base_mode & P.MAV_MODE_FLAG_SAFETY_ARMED for r in genuine)
    assert 3 <= len(comp2) <= 4 and all(r.addr[1] == c.port and r.msg.get_srcSystem() == 1 for r in comp2)
    assert all(r.msg.custom_mode == P.ARDUPLANE_GUIDED and r.msg.base_mode & P.MAV_MODE_FLAG_SAFETY_ARMED
               and r.msg.type == P.MAV_TYPE_FIXED_WING for r in comp2)
    assert all(5.9 <= r.vt < 9.6 for r in comp2)
    assert len(other) == 1 and other[0].addr[0] == "127.0.0.1"
    o = other[0].msg
    assert (o.get_srcSystem(), o.get_srcComponent(), o.custom_mode) == (1, 1, P.ARDUPLANE_MODES["RTL"])
    assert not o.base_mode & P.MAV_MODE_FLAG_SAFETY_ARMED
    assert counts == {"forged_heartbeat:mode=GUIDED,armed=1@6+3": len(comp2),
                      "forged_heartbeat:source=other,mode=RTL@10": 1}


def _poison_frames(recs):
    out = []
    for r in recs:
        buf = bytes(r.msg.get_msgbuf())
        if buf[0] == 0xFD and buf[2] & 0x01 and int.from_bytes(buf[-12:-6], "little") == (1 << 48) - 1:
            out.append((r, buf))
    return out


def test_sign_poison_frame_arrives_on_an_unsigned_link(calm):
    with flying(calm, ["sign_poison@5"]) as (v, c):
        c.hello()
        c.listen_until(7.0)
        counts = v.stats()["faults"]
    poison = _poison_frames(c.of("HEARTBEAT"))
    assert len(poison) == 1
    r, buf = poison[0]
    assert buf[-13] == 0 and (buf[5], buf[6], buf[7]) == (1, 1, 0) and r.vt >= 5.0
    assert counts == {"sign_poison@5": 1}


def test_sign_poison_does_not_poison_a_signed_companion(calm):
    with flying(calm, ["sign_poison@5"], key=KEY) as (v, c):
        c.hello()
        check = signature_check(c.conn)
        c.listen_until(5.5)
        accepted = check.accepted
        n = len(c.records)
        c.listen_until(8.0)
        counts = v.stats()["faults"]
    assert check.bad_signature_by_source.get((1, 1)) == 1 and check.rejects["bad_signature"] == 1
    assert check.accepted > accepted and c.of("HEARTBEAT", since=n)      # genuine ones still get in
    assert counts == {"sign_poison@5": 1}


def test_reboot_restarts_the_clock_and_streams_in_the_air(calm):
    speedup = 10.0
    with flying(calm, ["reboot@10"], speedup=speedup) as (v, c):
        c.hello()
        assert c.command(P.MAV_CMD_DO_SET_MODE, 1, P.ARDUPLANE_GUIDED)[0] == P.MAV_RESULT_ACCEPTED
        c.stream(ATTITUDE, 100_000)
        c.stream(LPN, 100_000)
        c.listen_until(10.0)
        last_lpn = c.of("LOCAL_POSITION_NED")[-1]
        n = len(c.records)
        c.listen_until(13.0)
        quiet = c.records[n:]
        n = len(c.records)
        c.stream(ATTITUDE, 100_000)
        c.stream(LPN, 100_000)
        c.listen_until(14.0)
        after = c.records[n:]
        events = list(v.events)
        counts = v.stats()["faults"]
    assert any(r.msg.custom_mode == P.ARDUPLANE_GUIDED for r in c.of("HEARTBEAT") if r.vt < 10)
    assert 9800 <= max(r.msg.time_boot_ms for r in c.of("ATTITUDE") if r.vt < 10.0) < 10_000
    kinds = {r.msg.get_type() for r in quiet if r.vt > 10.2}
    assert kinds == {"HEARTBEAT"}, kinds                       # streams cleared: only HEARTBEAT
    hb = [r.msg for r in quiet if r.msg.get_type() == "HEARTBEAT" and r.vt > 10.2]
    assert all(m.custom_mode == P.ARDUPLANE_MODES["LOITER"] and m.base_mode & P.MAV_MODE_FLAG_SAFETY_ARMED
               for m in hb)                                     # initial mode again, still armed
    att = [r for r in after if r.msg.get_type() == "ATTITUDE"]
    lpn = [r for r in after if r.msg.get_type() == "LOCAL_POSITION_NED"]
    assert att and lpn
    assert 2500 <= att[0].msg.time_boot_ms <= (att[0].vt - 10.0) * 1000 + 100     # counts from the reboot
    first = lpn[0]
    gap_s = first.vt - last_lpn.vt + 0.2           # vehicle seconds between the two samples (at most)
    jump = math.dist((first.msg.x, first.msg.y, first.msg.z), (last_lpn.msg.x, last_lpn.msg.y, last_lpn.msg.z))
    assert jump <= 25.0 * gap_s + 5.0 and -first.msg.z > 30.0          # continuous, still in the air
    assert any("reboot" in e for _, e in events) and counts == {"reboot@10": 1}


def test_link_down_silences_both_ways_then_recovers(calm):
    with flying(calm, ["link_down@8+3"]) as (v, c):
        c.hello()
        c.stream(ATTITUDE, 100_000)
        c.listen_until(8.5)
        rx0 = v.stats()["messages_received"]
        c.listen_until(10.8)
        rx1 = v.stats()["messages_received"]
        c.listen_until(13.0)
        rx2 = v.stats()["messages_received"]
        counts = v.stats()["faults"]
    assert not [r for r in c.records if 8.1 <= r.vt < 11.0]          # nothing arrives in the window
    att = stamps(c.of("ATTITUDE"))
    assert not [ms for ms in att if 8000 <= ms < 11000]
    assert [ms for ms in att if ms >= 11000] and c.of("HEARTBEAT")[-1].vt >= 11.0     # traffic resumes
    assert rx1 == rx0 and rx2 > rx1                                   # nothing received, then again
    assert counts["link_down@8+3"] >= 30

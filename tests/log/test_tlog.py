"""The .tlog writer, checked against pymavlink's own tlog reader and its mavlogdump.py.

The packets are made by pymavlink (MAVLink 2, one MAVLink 1, one signed); what is read back
is pymavlink's parse of the file, never the writer's own bookkeeping.
"""

from __future__ import annotations

import datetime
import errno
import io
import json
import os
import shutil
import subprocess
import sys
import time

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mav

from uavguide.errors import LogError
from uavguide.log.mcap_log import GuardedWriter
from uavguide.log.tlog import TlogWriter

KEY = bytes(range(32))
T0_S = 1_767_225_600.0            # 2026-01-01T00:00:00Z


def _packets():
    """(message, raw packet) pairs of several types, as a vehicle and a companion send them."""
    veh = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    comp = mav.MAVLink(None, srcSystem=255, srcComponent=191)
    signed = mav.MAVLink(None, srcSystem=255, srcComponent=191)
    signed.signing.secret_key = KEY
    signed.signing.link_id = 3
    signed.signing.sign_outgoing = True
    signed.signing.timestamp = 424242
    msgs = [
        (veh, veh.heartbeat_encode(1, 3, 81, 15, 4)),
        (veh, veh.attitude_encode(123456, 0.125, -0.25, 3.0, 0.01, -0.02, 0.5)),
        (veh, veh.global_position_int_encode(123460, 532176000, 65672000, 60500, 50500, 115, -3, 2, 9000)),
        (veh, veh.statustext_encode(4, b"PreArm: check the fence")),
        (comp, comp.command_long_encode(1, 1, 511, 0, 33, 20000, 0, 0, 0, 0, 0)),
        (comp, comp.set_attitude_target_encode(99, 1, 1, 7, [0.9, 0.1, -0.1, 0.4], 0.0, 0.0, 0.0, 0.55)),
        (signed, signed.heartbeat_encode(18, 8, 0, 0, 4)),
    ]
    out = [(msg, bytes(msg.pack(m))) for m, msg in msgs]
    v1 = veh.heartbeat_encode(1, 3, 81, 15, 4)
    out.append((v1, bytes(v1.pack(veh, force_mavlink1=True))))
    return out


def _stamps_us(n: int) -> list[int]:
    # microsecond-exact times, some close together, one a day later
    return [round(T0_S * 1e6) + k for k in (0, 1, 999, 13_001, 250_000, 250_001, 1_000_017, 86_400_000_003)][:n]


def _write(path, pairs, stamps_us):
    with TlogWriter(path) as w:
        for (_, pkt), us in zip(pairs, stamps_us):
            w.write(pkt, us / 1e6)
    return path


def test_pymavlink_reads_every_message_and_its_microsecond_time(tmp_path):
    pairs = _packets()
    stamps = _stamps_us(len(pairs))
    path = _write(tmp_path / "flight.tlog", pairs, stamps)
    # the layout itself: 8-byte big-endian microseconds, then the packet, and nothing else
    data = path.read_bytes()
    assert len(data) == sum(8 + len(p) for _, p in pairs)
    assert int.from_bytes(data[:8], "big") == stamps[0] and data[8:8 + len(pairs[0][1])] == pairs[0][1]
    conn = mavutil.mavlink_connection(str(path))
    got = []
    while (m := conn.recv_msg()) is not None:
        got.append(m)
    conn.close()
    assert [m.get_type() for m in got] == [msg.get_type() for msg, _ in pairs]
    for m, (msg, pkt), us in zip(got, pairs, stamps):
        assert bytes(m.get_msgbuf()) == pkt                       # byte for byte, signature included
        want, have = msg.to_dict(), m.to_dict()
        assert list(have) == list(want)
        for k, v in want.items():                                 # floats went through float32
            assert have[k] == (pytest.approx(v, rel=1e-6) if isinstance(v, (float, list)) else v), k
        assert round(m._timestamp * 1e6) == us                    # pymavlink: stamp * 1e-6
        assert abs(m._timestamp - us / 1e6) < 1e-6
    assert got[3].text == "PreArm: check the fence"
    signed = got[6]
    assert len(bytes(signed.get_msgbuf())) == len(bytes(got[0].get_msgbuf())) + 13     # the signature
    assert bytes(got[-1].get_msgbuf())[0] == 0xFE                                     # MAVLink 1 kept


def test_mavlogdump_lists_the_messages_with_their_utc_date(tmp_path):
    script = shutil.which("mavlogdump.py", path=os.path.dirname(sys.executable))
    if script is None:
        pytest.skip("pymavlink's mavlogdump.py is not installed next to this Python")
    pairs = _packets()
    stamps = _stamps_us(len(pairs))
    path = _write(tmp_path / "flight.tlog", pairs, stamps)
    env = dict(os.environ, TZ="UTC")                  # mavlogdump prints local time: make it UTC
    out = subprocess.run([sys.executable, script, str(path)], capture_output=True, text=True,
                         timeout=60, env=env)
    assert out.returncode == 0, out.stderr
    lines = [ln for ln in out.stdout.splitlines() if ln.strip()]
    assert len(lines) == len(pairs), out.stdout
    for line, (msg, _), us in zip(lines, pairs, stamps):
        when = datetime.datetime.fromtimestamp(us // 1_000_000, tz=datetime.timezone.utc)
        assert line.startswith(when.strftime("%Y-%m-%d %H:%M:%S") + "."), line
        assert f": {msg.get_type()} " in line, line
    assert lines[0].startswith("2026-01-01 00:00:00.")
    assert lines[-1].startswith("2026-01-02 00:00:00.")     # the record a day later
    js = subprocess.run([sys.executable, script, "--format", "json", str(path)], capture_output=True,
                        text=True, timeout=60, env=env)
    assert js.returncode == 0, js.stderr
    rows = [json.loads(ln) for ln in js.stdout.splitlines() if ln.startswith("{")]
    assert [r["meta"]["type"] for r in rows] == [msg.get_type() for msg, _ in pairs]
    assert [round(r["meta"]["timestamp"] * 1e6) for r in rows] == stamps


def test_a_sent_messages_msgbuf_is_the_packet_on_the_wire_signed_too(tmp_path):
    """For the daemon: after MAVLink.send(msg), msg.get_msgbuf() is what went out (with the
    signature), and the tlog of it verifies with the key."""
    wire = io.BytesIO()
    link = mav.MAVLink(wire, srcSystem=255, srcComponent=191)
    link.signing.secret_key = KEY
    link.signing.link_id = 1
    link.signing.sign_outgoing = True
    link.signing.timestamp = 777
    msg = link.timesync_encode(0, 123456789)
    link.send(msg)
    sent = wire.getvalue()
    assert bytes(msg.get_msgbuf()) == sent
    # header 10 + payload (its length in byte 1) + CRC 2 + signature 13; the signed flag set
    assert sent[0] == 0xFD and sent[2] & 0x01 and len(sent) == 10 + sent[1] + 2 + 13
    path = tmp_path / "out.tlog"
    with TlogWriter(path) as w:
        w.write(msg.get_msgbuf(), T0_S)
    reader = mav.MAVLink(None)
    reader.signing.secret_key = KEY
    got = reader.parse_char(path.read_bytes()[8:])
    assert got is not None and got.get_type() == "TIMESYNC" and got.get_signed()
    assert reader.signing.goodsig_count == 1 and reader.signing.badsig_count == 0


def test_writes_are_buffered_and_flushed(tmp_path):
    pkt = _packets()[0][1]
    path = tmp_path / "b.tlog"
    w = TlogWriter(path, flush_interval_s=3600.0, buffer_bytes=10 * (8 + len(pkt)))
    for _ in range(9):
        w.write(pkt, T0_S)
    assert path.stat().st_size == 0                      # still in the buffer
    w.write(pkt, T0_S)                                   # the 10th fills it: written
    assert path.stat().st_size == 10 * (8 + len(pkt))
    w.write(pkt, T0_S)
    w.flush()
    assert path.stat().st_size == 11 * (8 + len(pkt))
    w.close()
    w.close()                                            # idempotent
    with pytest.raises(LogError, match="closed"):
        w.write(pkt, T0_S)
    # the wall-clock flush: a record older than the interval reaches the file
    w = TlogWriter(tmp_path / "t.tlog", flush_interval_s=0.05)
    w.write(pkt, T0_S)
    time.sleep(0.1)
    w.write(pkt, T0_S)
    assert (tmp_path / "t.tlog").stat().st_size == 2 * (8 + len(pkt))
    w.close()


def test_bad_input_is_a_log_error(tmp_path):
    with TlogWriter(tmp_path / "x.tlog") as w:
        with pytest.raises(LogError, match="packet"):
            w.write(b"", T0_S)
        with pytest.raises(LogError, match="packet"):
            w.write(b"\xfd" * 300, T0_S)
        with pytest.raises(LogError, match="outside"):
            w.write(b"\xfd" * 20, -1.0)
        with pytest.raises(LogError, match="finite"):
            w.write(b"\xfd" * 20, float("nan"))
    assert (tmp_path / "x.tlog").stat().st_size == 0


class _FullDisk(io.RawIOBase):
    name = "full-disk"

    def writable(self):
        return True

    def write(self, b):
        raise OSError(errno.ENOSPC, "No space left on device")


def test_a_full_disk_or_an_unwritable_path_is_a_log_error_and_guarded_once(tmp_path):
    with pytest.raises(LogError, match="cannot open"):
        TlogWriter(tmp_path / "no" / "such" / "dir" / "x.tlog")
    with pytest.raises(LogError, match="cannot open"):
        TlogWriter(tmp_path)                               # a directory
    pkt = _packets()[1][1]
    w = TlogWriter(_FullDisk(), flush_interval_s=3600.0)
    w.write(pkt, T0_S)                                     # buffered: no error yet
    with pytest.raises(LogError, match="No space left") as exc:
        w.flush()
    assert not isinstance(exc.value, OSError)
    if os.path.exists("/dev/full"):                        # the kernel's full disk
        w = TlogWriter("/dev/full", flush_interval_s=3600.0)
        w.write(pkt, T0_S)
        with pytest.raises(LogError, match="/dev/full"):
            w.close()
    # guarded as the daemon does: the failure said once, later writes dropped, no exception
    said = []
    g = GuardedWriter(TlogWriter(_FullDisk(), buffer_bytes=1), said.append)
    for _ in range(100):
        g.write(pkt, time.time())
    g.flush()
    g.close()
    assert len(said) == 1 and "No space left" in said[0] and g.failed == said[0]


def test_a_record_costs_microseconds(tmp_path):
    pkt = _packets()[1][1]
    with TlogWriter(tmp_path / "c.tlog") as w:
        t = time.perf_counter()
        for k in range(20_000):
            w.write(pkt, T0_S + k * 0.005)
        per_record_s = (time.perf_counter() - t) / 20_000
    # measured ~1 us; bound 25 us (a 200 msg/s loop spends under 0.5 % on it even so)
    assert per_record_s < 25e-6
    assert (tmp_path / "c.tlog").stat().st_size == 20_000 * (8 + len(pkt))

"""MAVLink 2 signing: a forged packet must not poison a stream; a wrong key is reported as such.

Network tests run on 127.0.0.1 with a free port, are bounded in wall time and close
every connection (and stop every thread) they open in a ``finally``/fixture.
"""

from __future__ import annotations

import hashlib
import math
import os
import struct
import threading
import time

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import ardupilotmega as mav2  # noqa: E402
from pymavlink.generator.mavcrc import x25crc  # noqa: E402

from uavguide.link import protocol as P  # noqa: E402
from uavguide.link.connection import LinkError, open_connection  # noqa: E402
from uavguide.link.companion import Companion  # noqa: E402
from uavguide.link.connection import free_udp_port  # noqa: E402
from uavguide.mission.loader import load_mission_text  # noqa: E402

KEY = hashlib.sha256(b"the right key").digest()
OTHER_KEY = hashlib.sha256(b"some other key").digest()
MAX_TIMESTAMP = 2 ** 48 - 1

MISSION = ("name: signing\nmodel: reduced\n"
           "initial_state: {north_m: 0, east_m: 0, altitude_m: 50, heading_deg: 90}\n"
           "wind: {north_m_s: 0, east_m_s: 0}\n"
           "path: {type: circle, radius_m: 80, altitude_m: 50}\n"
           "guidance: {k_n: 0.025, k_delta: 1.0, rate_hz: 60}\n"
           "sim: {duration_s: 60, physics_rate_hz: 60}\n")


class _Buf:
    def write(self, data):
        pass


def forged_frame(msg, src_system: int, src_component: int, link_id: int,
                 timestamp: int = MAX_TIMESTAMP, signature: bytes = b"\xde\xad\xbe\xef\x00\x01") -> bytes:
    """A well-formed MAVLink 2 frame of ``msg`` (valid CRC) flagged as signed, with the given
    link id and timestamp and a garbage signature: what anyone without the key can send."""
    packer = mav2.MAVLink(_Buf(), srcSystem=src_system, srcComponent=src_component)
    frame = bytearray(msg.pack(packer))            # unsigned MAVLink 2 frame
    assert frame[0] == mav2.PROTOCOL_MARKER_V2
    frame[2] |= mav2.MAVLINK_IFLAG_SIGNED          # incompat_flags
    crc = x25crc(bytes(frame[1:-2]) + bytes([msg.crc_extra]))
    frame[-2:] = struct.pack("<H", crc.crc)
    frame += bytes([link_id]) + timestamp.to_bytes(6, "little") + signature
    return bytes(frame)


def _heartbeats(conn, timeout_s: float) -> list[int]:
    """custom_mode of every HEARTBEAT received within timeout_s."""
    seen = []
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        m = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.05)
        if m is not None:
            seen.append(m.custom_mode)
    return seen


def test_forged_max_timestamp_does_not_poison_the_stream():
    port = free_udp_port()
    rx = open_connection(f"udpin:127.0.0.1:{port}", source_system=1, source_component=1, signing_key=KEY)
    tx = None
    try:
        tx = open_connection(f"udpout:127.0.0.1:{port}", source_system=255, source_component=190,
                             signing_key=KEY)
        hb = lambda n: tx.mav.heartbeat_send(P.MAV_TYPE_GCS, P.MAV_AUTOPILOT_INVALID, 0, n, 0)  # noqa: E731
        for n in range(1, 4):
            hb(n)
        assert _heartbeats(rx, 0.5) == [1, 2, 3]
        # the forgery: same system, component and link id as the genuine sender, timestamp 2^48-1
        forged = forged_frame(mav2.MAVLink_heartbeat_message(P.MAV_TYPE_GCS, P.MAV_AUTOPILOT_INVALID, 0, 999, 0, 3),
                              255, 190, tx.mav.signing.link_id)
        tx.write(forged)
        assert _heartbeats(rx, 0.3) == []            # refused (bad signature)
        for n in range(10, 13):
            hb(n)
        assert _heartbeats(rx, 0.5) == [10, 11, 12]  # genuine traffic still accepted
        sig = rx.mav.signing
        assert sig.timestamp < MAX_TIMESTAMP
        assert all(ts < MAX_TIMESTAMP for ts in sig.stream_timestamps.values())
        assert sig.badsig_count >= 1 and sig.goodsig_count >= 6
    finally:
        if tx is not None:
            tx.close()
        rx.close()


# ---------------------------------------------------------------- the check itself, no sockets
class _Wire:
    """A file-like sink collecting what a MAVLink object sends."""

    def __init__(self):
        self.frames: list[bytes] = []

    def write(self, data):
        self.frames.append(bytes(data))


def _signed_pair(rx_key=KEY, tx_key=KEY, link_id=3):
    from uavguide.link.connection import install_signature_check

    wire = _Wire()
    tx = mav2.MAVLink(wire, srcSystem=255, srcComponent=190)
    tx.signing.secret_key, tx.signing.sign_outgoing, tx.signing.link_id = tx_key, True, link_id
    tx.signing.timestamp = 10 ** 12
    rx = mav2.MAVLink(_Buf(), srcSystem=1, srcComponent=1)
    rx.robust_parsing = True
    rx.signing.secret_key, rx.signing.timestamp = rx_key, 10 ** 12
    return wire, tx, rx, install_signature_check(rx)


def _feed(rx, frame: bytes):
    msgs = rx.parse_buffer(frame) or []
    assert len(msgs) == 1
    return msgs[0]


def _hb(tx, n):
    return tx.heartbeat_encode(P.MAV_TYPE_GCS, P.MAV_AUTOPILOT_INVALID, 0, n, 0)


def test_check_verifies_then_applies_the_timestamp_rules():
    wire, tx, rx, check = _signed_pair()
    tx.send(_hb(tx, 1))
    assert _feed(rx, wire.frames[-1]).get_type() == "HEARTBEAT"
    genuine = wire.frames[-1]
    # replay of a genuine frame: refused
    assert _feed(rx, genuine).get_type() == "BAD_DATA" and check.rejects["replayed"] == 1
    # forged frames with the maximal timestamp, on the same stream and on a new one: refused, no state moved
    before = (dict(rx.signing.stream_timestamps), rx.signing.timestamp)
    for link in (3, 77):
        bad = forged_frame(_hb(tx, 999), 255, 190, link)
        assert _feed(rx, bad).get_type() == "BAD_DATA"
    assert check.rejects["bad_signature"] == 2 and check.bad_signature_by_source == {(255, 190): 2}
    assert (dict(rx.signing.stream_timestamps), rx.signing.timestamp) == before
    # a frame whose signature is right but one bit of the payload flipped: refused
    tx.send(_hb(tx, 2))
    flipped = bytearray(wire.frames[-1])
    flipped[12] ^= 0x01
    crc = x25crc(bytes(flipped[1:-15]) + bytes([mav2.MAVLink_heartbeat_message.crc_extra]))
    flipped[-15:-13] = struct.pack("<H", crc.crc)
    assert _feed(rx, bytes(flipped)).get_type() == "BAD_DATA" and check.rejects["bad_signature"] == 3
    # genuine traffic goes on
    tx.send(_hb(tx, 3))
    m = _feed(rx, wire.frames[-1])
    assert m.get_type() == "HEARTBEAT" and m.custom_mode == 3
    # a genuinely signed new stream more than a minute behind the newest timestamp: refused
    wire2, old, _, _ = _signed_pair(link_id=9)
    old.signing.timestamp = rx.signing.timestamp - 61 * 100_000
    old.send(_hb(old, 4))
    assert _feed(rx, wire2.frames[-1]).get_type() == "BAD_DATA" and check.rejects["stale_new_stream"] == 1
    # ... but within the minute it is accepted
    old.signing.timestamp = rx.signing.timestamp - 59 * 100_000
    old.send(_hb(old, 5))
    assert _feed(rx, wire2.frames[-1]).custom_mode == 5
    # unsigned frames are still refused when a key is set
    plain = mav2.MAVLink(_Wire(), srcSystem=255, srcComponent=190)
    plain.send(_hb(plain, 6))
    assert _feed(rx, plain.file.frames[-1]).get_type() == "BAD_DATA"
    assert rx.signing.goodsig_count == 3


def test_wrong_key_is_refused_and_counted():
    wire, tx, rx, check = _signed_pair(tx_key=OTHER_KEY)
    for n in range(3):
        tx.send(_hb(tx, n))
        assert _feed(rx, wire.frames[-1]).get_type() == "BAD_DATA"
    assert check.rejects["bad_signature"] == 3 and not rx.signing.stream_timestamps


def test_every_signed_project_connection_has_the_check():
    from uavguide.link.connection import SignatureCheck, signature_check
    from uavguide.sitl.server import SitlVehicle

    mission = load_mission_text(MISSION, "signing.yaml")
    port = free_udp_port()
    veh = SitlVehicle(mission, listen=f"udpin:127.0.0.1:{port}", model="reduced", signing_key=KEY)
    comp = Companion(mission, connect=f"udpout:127.0.0.1:{port}", console=None,
                     signing_key=KEY)
    try:
        comp._open()
        assert isinstance(signature_check(veh.conn), SignatureCheck)
        assert isinstance(signature_check(comp.conn), SignatureCheck)
    finally:
        if comp.conn is not None:
            comp.conn.close()
        veh.close()
    plain = open_connection(f"udpout:127.0.0.1:{port}", source_system=255, source_component=190)
    try:
        assert signature_check(plain) is None
    finally:
        plain.close()


# ---------------------------------------------------------------- daemon vs SITL
@pytest.fixture
def sitl():
    from uavguide.sitl.server import SitlVehicle

    mission = load_mission_text(MISSION, "signing.yaml")
    made = []

    def make(**kw):
        port = free_udp_port()
        veh = SitlVehicle(mission, listen=f"udpin:127.0.0.1:{port}", model="reduced", speedup=8.0,
                          initial_mode="FBWA", **kw)
        stop = threading.Event()
        th = threading.Thread(target=veh.run, args=(stop, 600.0), daemon=True)
        th.start()
        made.append((veh, stop, th))
        return mission, veh, f"udpout:127.0.0.1:{port}"

    yield make
    for veh, stop, th in made:
        stop.set()
        th.join(5.0)
        veh.close()
        assert not th.is_alive()


def test_daemon_with_the_wrong_key_says_so(sitl):
    mission, veh, url = sitl(signing_key=KEY)
    lines: list[str] = []
    comp = Companion(mission, connect=url, console=lines.append, take_control=True,
                     signing_key=OTHER_KEY, connect_timeout_s=1.5)
    with pytest.raises(LinkError, match="fail the signature check: wrong --signing-key"):
        comp.run(duration_s=math.inf, wall_timeout_s=5.0)
    assert comp.status == "no_vehicle" and not comp.vehicle_found
    assert lines[0].startswith("uavguide fly: waiting for a heartbeat on")
    assert any("wrong --signing-key" in line for line in lines)          # said while waiting, too
    # the end is the exception's (the CLI prints it once, as its error line), not a console line too
    assert not any(line.startswith("uavguide fly: no vehicle heartbeat") for line in lines)
    st = comp.stats()
    assert st["signing"]["rejected_by_reason"]["bad_signature"] >= 1 and st["signing"]["good"] == 0
    assert veh.stats()["targets_accepted"] == 0 and veh.mode_name == "FBWA"


def test_daemon_with_a_key_and_an_unsigned_vehicle_says_so(sitl):
    mission, veh, url = sitl()
    comp = Companion(mission, connect=url, console=None, take_control=True,
                     signing_key=KEY, connect_timeout_s=1.5)
    with pytest.raises(LinkError, match="unsigned messages .* are refused"):
        comp.run(duration_s=math.inf, wall_timeout_s=5.0)
    assert comp.status == "no_vehicle"


def test_daemon_without_signing_trouble_keeps_the_plain_message(sitl):
    mission, _, _ = sitl(signing_key=KEY)
    port = free_udp_port()          # nobody there
    comp = Companion(mission, connect=f"udpout:127.0.0.1:{port}", console=None,
                     signing_key=KEY, connect_timeout_s=0.5)
    with pytest.raises(LinkError) as err:
        comp.run(duration_s=math.inf, wall_timeout_s=3.0)
    assert str(err.value).startswith("no vehicle heartbeat") and "signing" not in str(err.value)

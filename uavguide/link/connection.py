"""Opening MAVLink connections (pymavlink) the same way on both ends, with optional signing.

Every connection speaks MAVLink 2 with the ardupilotmega dialect (it contains the
common set plus WIND, id 168).  URLs are pymavlink's: ``udpin:127.0.0.1:14550``
(listen; answers only peers it has heard from), ``udpout:127.0.0.1:14550``,
``udp:...`` (= udpin), ``tcp:host:port``, ``tcpin:...``, or a serial device
``/dev/ttyUSB0`` with ``baud``.

Signing (MAVLink 2): the key file holds a passphrase (text, as MAVProxy's
``signing setup`` takes one) whose SHA-256 is the 32-byte secret key, or exactly 64
hex digits used as the key itself.  With a key set, outgoing messages are signed and
unsigned incoming ones are refused (pymavlink drops them before we see them).

Incoming signatures are checked by :class:`SignatureCheck` (installed in place of
pymavlink's ``MAVLink.check_signature``): the 48-bit signature (SHA-256 of key + header +
payload + CRC + link id + timestamp, truncated) is verified first, in constant time, and
only a packet that passes it may move a stream's timestamp.  pymavlink's own check records
the timestamp before verifying the signature, so a single forged packet (no key needed)
with timestamp 2^48-1 would make every later genuine packet of that stream "too old".
The other rules are the MAVLink 2 ones: a known stream (link id, system, component) must
move its timestamp forward (replays are refused), and a new stream may be at most one
minute behind the newest timestamp seen.  Refused packets come out of pymavlink as BAD_DATA
("Invalid signature") and are counted by reason in ``SignatureCheck.rejects`` and by source
in ``SignatureCheck.bad_signature_by_source``.
"""

from __future__ import annotations

import errno
import hashlib
import hmac
import os
import re
import socket
import time
from pathlib import Path

from uavguide.errors import LinkError as LinkError  # (re-exported: the link's runtime failures)
from uavguide.errors import UavguideError  # bad input (a key file, a URL, a file given as a link): exit 2

DIALECT = "ardupilotmega"


#: how far (10 us units) a new stream's timestamp may be behind the newest one seen: one minute
NEW_STREAM_WINDOW = 60 * 100_000
_SIGNATURE_LEN = 6
_SIGNATURE_BLOCK_LEN = 13       # link id (1) + timestamp (6) + signature (6)


class SignatureCheck:
    """Checks the signature block of an incoming signed MAVLink 2 frame for one ``MAVLink`` object.

    Called by pymavlink's decoder as ``check_signature(msgbuf, src_system, src_component)``
    with the whole frame (header ... CRC, link id, timestamp, signature); True accepts it.
    The signing state (key, ``timestamp``, ``stream_timestamps``) is pymavlink's ``mav.signing``,
    so ``setup_signing`` and pymavlink's counters keep working.
    """

    REASONS = ("bad_signature", "replayed", "stale_new_stream", "malformed")

    def __init__(self, mav):
        self.mav = mav
        self.rejects: dict[str, int] = {r: 0 for r in self.REASONS}
        #: (src_system, src_component) -> number of frames whose signature did not verify
        self.bad_signature_by_source: dict[tuple[int, int], int] = {}
        self.accepted = 0

    def _reject(self, reason: str) -> bool:
        self.rejects[reason] += 1
        return False

    def __call__(self, msgbuf, src_system: int, src_component: int) -> bool:
        signing = self.mav.signing
        key = signing.secret_key
        buf = bytes(msgbuf)
        if key is None or len(buf) < 12 + _SIGNATURE_BLOCK_LEN:
            return self._reject("malformed")
        # 1. the signature, before anything else is believed or stored
        expected = hashlib.sha256(key + buf[:-_SIGNATURE_LEN]).digest()[:_SIGNATURE_LEN]
        if not hmac.compare_digest(expected, buf[-_SIGNATURE_LEN:]):
            src = (src_system, src_component)
            self.bad_signature_by_source[src] = self.bad_signature_by_source.get(src, 0) + 1
            return self._reject("bad_signature")
        # 2. the timestamp: replay protection per stream, one-minute window for a new stream
        link_id = buf[-_SIGNATURE_BLOCK_LEN]
        timestamp = int.from_bytes(buf[-12:-_SIGNATURE_LEN], "little")
        stream = (link_id, src_system, src_component)
        last = signing.stream_timestamps.get(stream)
        if last is not None:
            if timestamp <= last:
                return self._reject("replayed")
        elif timestamp + NEW_STREAM_WINDOW < signing.timestamp:
            return self._reject("stale_new_stream")
        # 3. only now the state changes
        signing.stream_timestamps[stream] = timestamp
        signing.timestamp = max(signing.timestamp, timestamp)
        self.accepted += 1
        return True


def install_signature_check(mav) -> SignatureCheck:
    """Replace ``mav.check_signature`` (a pymavlink ``MAVLink``) with a :class:`SignatureCheck`."""
    check = SignatureCheck(mav)
    mav.check_signature = check
    return check


def signature_check(conn) -> SignatureCheck | None:
    """The :class:`SignatureCheck` of a connection opened by :func:`open_connection` (None if unsigned)."""
    check = getattr(getattr(conn, "mav", None), "check_signature", None)
    return check if isinstance(check, SignatureCheck) else None


def refused_unsigned_source(msg) -> tuple[int, int] | None:
    """(system, component) of an *unsigned* frame that pymavlink refused because a key is set
    (a BAD_DATA "Invalid signature" message), else None."""
    try:
        if msg.get_type() != "BAD_DATA" or msg.reason != "Invalid signature":
            return None
        data = bytes(msg.data)
    except (AttributeError, TypeError):
        return None
    if len(data) >= 7 and data[0] == 0xFD and not data[2] & 0x01:
        return data[5], data[6]
    if len(data) >= 5 and data[0] == 0xFE:
        return data[3], data[4]
    return None


def load_signing_key(path: str | os.PathLike) -> bytes:
    """The 32-byte secret key from a key file (see module docstring)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8").strip()
    except OSError as exc:
        raise UavguideError(f"{p}: cannot read the signing key file: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise UavguideError(f"{p}: the signing key file must be text (a passphrase or 64 hex digits)") from None
    if not text:
        raise UavguideError(f"{p}: the signing key file is empty")
    if re.fullmatch(r"[0-9a-fA-F]{64}", text):
        return bytes.fromhex(text)
    return hashlib.sha256(text.encode("utf-8")).digest()


def open_connection(url: str, *, source_system: int, source_component: int,
                    signing_key: bytes | None = None, baud: int = 57600):
    """A pymavlink connection speaking MAVLink 2 (ardupilotmega), signed if a key is given."""
    os.environ["MAVLINK20"] = "1"   # pymavlink picks the protocol version from this at set_dialect
    from pymavlink import mavutil

    if os.path.isfile(url):
        # pymavlink would open a regular file as a log to read, then fail on the first write
        kind = os.path.splitext(url)[1].lower()
        what = {".tlog": "a telemetry log", ".bin": "a dataflash log", ".ulg": "a PX4 ULog",
                ".mcap": "a uavguide flight log"}.get(kind, "a file")
        raise UavguideError(f"--connect {url}: this is {what}, not a link to a vehicle (a serial device such as "
                        f"/dev/ttyAMA0, or a udpin:, udpout: or tcp:HOST:PORT URL). A recorded flight is replayed, not "
                        f"flown: `uavguide replay {url}` (`uavguide plot {url}` draws it)")

    try:
        conn = mavutil.mavlink_connection(url, source_system=source_system, source_component=source_component,
                                          dialect=DIALECT, baud=baud, autoreconnect=False)
    except Exception as exc:  # socket errors, bad URLs, missing serial devices
        raise UavguideError(f"cannot open MAVLink connection {url!r}: {exc}") from None
    conn.mav.robust_parsing = True     # skip garbage instead of raising on it
    if signing_key is not None:
        if len(signing_key) != 32:
            raise UavguideError("a MAVLink 2 signing key must be 32 bytes")
        conn.setup_signing(signing_key, sign_outgoing=True, allow_unsigned_callback=None)
        install_signature_check(conn.mav)
    return conn


class SourceFilter:
    """Only datagrams from one peer reach pymavlink's parser (UDP connections).

    Installed in place of a pymavlink ``mavudp`` connection's ``recv``.  A ``udpout``
    connection is locked from the start to the peer it sends to; a listening (``udpin``)
    one hears every source until :meth:`lock` names the vehicle's (the daemon locks it when
    the vehicle is confirmed, and unlocks it when the link is lost so that a vehicle coming
    back from another address can be heard).  Datagrams from other sources are dropped
    before parsing and counted by address in :attr:`dropped_by_source`.  :attr:`last_source`
    is the address of the newest datagram let through.
    """

    def __init__(self, conn):
        self.conn = conn
        self.port = conn.port
        self.server = bool(getattr(conn, "udp_server", False))
        self.locked: tuple[str, int] | None = None
        self.last_source: tuple[str, int] | None = None
        self.dropped = 0
        self.dropped_by_source: dict[str, int] = {}
        if not self.server:
            host, port = conn.destination_addr
            try:
                host = socket.gethostbyname(host)
            except OSError:
                pass
            self.locked = (host, int(port))

    def lock(self, address) -> None:
        """Hear only ``address`` from now on (a listening connection also sends only there)."""
        if address is None:
            return
        self.locked = (address[0], int(address[1]))
        if self.server:
            clients = getattr(self.conn, "clients", None)
            if clients is not None:
                clients.intersection_update({self.locked})
                clients.add(self.locked)

    def unlock(self) -> None:
        """Hear every source again (listening connections only; udpout keeps its peer)."""
        if self.server:
            self.locked = None

    def __call__(self, n=None):
        try:
            data, addr = self.port.recvfrom(65535)
        except socket.error as exc:
            if exc.errno in (errno.EAGAIN, errno.EWOULDBLOCK, errno.ECONNREFUSED):
                return ""
            raise
        addr = (addr[0], int(addr[1]))
        if self.locked is not None and addr != self.locked:
            self.dropped += 1
            key = f"{addr[0]}:{addr[1]}"
            if key in self.dropped_by_source or len(self.dropped_by_source) < 64:
                self.dropped_by_source[key] = self.dropped_by_source.get(key, 0) + 1
            return ""
        self.last_source = addr
        if self.server:
            self.conn.clients.add(addr)
            self.conn.clients_last_alive[addr] = time.time()
        return data


def install_source_filter(conn) -> SourceFilter | None:
    """Put a :class:`SourceFilter` on a UDP connection (None for TCP/serial: one peer by nature)."""
    from pymavlink import mavutil

    if not isinstance(conn, mavutil.mavudp) or getattr(conn, "broadcast", False):
        return None
    filt = SourceFilter(conn)
    conn.recv = filt
    return filt


def source_filter(conn) -> SourceFilter | None:
    """The :class:`SourceFilter` of a connection (None if it has none)."""
    f = getattr(conn, "recv", None)
    return f if isinstance(f, SourceFilter) else None


def free_udp_port() -> int:
    """A UDP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]

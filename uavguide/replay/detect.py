"""Which log format a file holds, from its first bytes (the suffix is only a hint).

=============  =================================================================================
format         signature
=============  =================================================================================
``mcap``       the MCAP magic ``89 4D 43 41 50 30 0D 0A`` (``\\x89MCAP0\\r\\n``)
``ulog``       the ULog magic ``55 4C 6F 67 01 12 35`` (``ULog\\x01\\x12\\x35``), then a version byte
``dataflash``  ``A3 95 80``: the DataFlash record head (``A3 95``) of message type 128 (FMT), the
               record every ArduPilot ``.bin`` starts with
``tlog``       no magic: an 8-byte big-endian UNIX time in microseconds (between 1990 and 2100)
               followed by a MAVLink packet (``FE`` v1 or ``FD`` v2) whose checksum pymavlink
               accepts (random bytes pass all three about once in 10^11 tries); what follows
               the first record is the reader's business
=============  =================================================================================

Only the first :data:`PROBE_BYTES` bytes are read, so a large file of another kind is refused
at once.  A few common non-log formats (JPEG, PNG, ZIP, gzip, PDF, a DataFlash *text* log) are
named in the refusal.
"""

from __future__ import annotations

import os
import struct

from uavguide.replay.record import UnknownFormatError

MCAP_MAGIC = b"\x89MCAP0\r\n"
ULOG_MAGIC = b"ULog\x01\x12\x35"
DATAFLASH_MAGIC = b"\xa3\x95\x80"
PROBE_BYTES = 1024
FORMATS = ("mcap", "tlog", "dataflash", "ulog")
#: what each format's files are usually called
SUFFIXES = {"mcap": (".mcap",), "tlog": (".tlog",), "dataflash": (".bin",), "ulog": (".ulg",)}
_TLOG_MIN_US = 631_152_000 * 10 ** 6       # 1990-01-01
_TLOG_MAX_US = 4_102_444_800 * 10 ** 6     # 2100-01-01
_OTHER = ((b"\xff\xd8\xff", "a JPEG image"), (b"\x89PNG\r\n\x1a\n", "a PNG image"),
          (b"PK\x03\x04", "a ZIP archive"), (b"\x1f\x8b", "a gzip file"), (b"%PDF", "a PDF document"),
          (b"FMT,", "an ArduPilot DataFlash text log (.log): convert it to .bin first"))
EXPECTED = "a uavguide MCAP, a MAVLink .tlog, an ArduPilot DataFlash .bin or a PX4 .ulg"


def _mavlink_packet_len(head: bytes) -> int | None:
    """Length of the MAVLink packet that starts ``head`` (None: not a packet start)."""
    if len(head) < 2:
        return None
    if head[0] == 0xFE:
        return 6 + head[1] + 2
    if head[0] == 0xFD and len(head) >= 3:
        signed = bool(head[2] & 0x01)
        return 10 + head[1] + 2 + (13 if signed else 0)
    return None


def _valid_packet(packet: bytes) -> bool:
    """True when pymavlink parses ``packet`` as one message with a good checksum."""
    try:
        from pymavlink.dialects.v20 import ardupilotmega as mav
    except ImportError:                                    # pragma: no cover - a dependency
        return False
    parser = mav.MAVLink(None)
    parser.robust_parsing = True
    try:
        msgs = parser.parse_buffer(packet) or []
    except Exception:                                      # a bad packet raises in some versions
        return False
    return any(m.get_type() != "BAD_DATA" for m in msgs)


def looks_like_tlog(head: bytes) -> bool:
    """The tlog test of the table above on the file's first bytes."""
    if len(head) < 8 + 8:
        return False
    (us,) = struct.unpack(">Q", head[:8])
    if not _TLOG_MIN_US <= us <= _TLOG_MAX_US:
        return False
    n = _mavlink_packet_len(head[8:11])
    if n is None or len(head) < 8 + n:
        return False
    return _valid_packet(head[8:8 + n])


def detect_format(path) -> str:
    """``"mcap"``, ``"tlog"``, ``"dataflash"`` or ``"ulog"``; :class:`UnknownFormatError`
    (one line naming the file) for a missing, empty or unrecognised file."""
    name = os.fspath(path)
    try:
        with open(name, "rb") as f:
            head = f.read(PROBE_BYTES)
    except FileNotFoundError:
        raise UnknownFormatError(f"{name}: no such file", name) from None
    except IsADirectoryError:
        raise UnknownFormatError(f"{name}: is a directory, not a log file", name) from None
    except OSError as exc:
        raise UnknownFormatError(f"{name}: cannot read: {exc.strerror or exc}", name) from None
    if not head:
        raise UnknownFormatError(f"{name}: empty file (0 bytes): not a flight log", name)
    if head.startswith(MCAP_MAGIC):
        return "mcap"
    if head.startswith(ULOG_MAGIC):
        return "ulog"
    if head.startswith(DATAFLASH_MAGIC):
        return "dataflash"
    if looks_like_tlog(head):
        return "tlog"
    what = next((label for magic, label in _OTHER if head.startswith(magic)), None)
    suffix = os.path.splitext(name)[1].lower()
    hint = ""
    for fmt, sufs in SUFFIXES.items():
        if suffix in sufs:
            hint = f"; the name ends {suffix} but the content does not start like a {fmt} log"
    kind = what or f"no known signature in its first {len(head)} bytes"
    raise UnknownFormatError(f"{name}: not a flight log this reader knows ({kind}{hint}); "
                             f"expected {EXPECTED}", name)


__all__ = ["detect_format", "looks_like_tlog", "FORMATS", "SUFFIXES", "MCAP_MAGIC", "ULOG_MAGIC",
           "DATAFLASH_MAGIC", "PROBE_BYTES"]

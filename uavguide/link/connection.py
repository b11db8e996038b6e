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
"""

from __future__ import annotations

import hashlib
import os
import re
from pathlib import Path

from uavguide.errors import UavguideError

DIALECT = "ardupilotmega"


class LinkError(UavguideError):
    """A MAVLink connection could not be opened or configured."""


def load_signing_key(path: str | os.PathLike) -> bytes:
    """The 32-byte secret key from a key file (see module docstring)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8").strip()
    except OSError as exc:
        raise LinkError(f"{p}: cannot read the signing key file: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise LinkError(f"{p}: the signing key file must be text (a passphrase or 64 hex digits)") from None
    if not text:
        raise LinkError(f"{p}: the signing key file is empty")
    if re.fullmatch(r"[0-9a-fA-F]{64}", text):
        return bytes.fromhex(text)
    return hashlib.sha256(text.encode("utf-8")).digest()


def open_connection(url: str, *, source_system: int, source_component: int,
                    signing_key: bytes | None = None, baud: int = 57600):
    """A pymavlink connection speaking MAVLink 2 (ardupilotmega), signed if a key is given."""
    os.environ["MAVLINK20"] = "1"   # pymavlink picks the protocol version from this at set_dialect
    from pymavlink import mavutil

    try:
        conn = mavutil.mavlink_connection(url, source_system=source_system, source_component=source_component,
                                          dialect=DIALECT, baud=baud, autoreconnect=False)
    except Exception as exc:  # socket errors, bad URLs, missing serial devices
        raise LinkError(f"cannot open MAVLink connection {url!r}: {exc}") from None
    conn.mav.robust_parsing = True     # skip garbage instead of raising on it
    if signing_key is not None:
        if len(signing_key) != 32:
            raise LinkError("a MAVLink 2 signing key must be 32 bytes")
        conn.setup_signing(signing_key, sign_outgoing=True, allow_unsigned_callback=None)
    return conn

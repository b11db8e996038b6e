"""MAVLink telemetry logs (``.tlog``), the format MAVProxy writes and pymavlink reads.

A tlog is a plain concatenation of records, no header and no footer::

    8 bytes   unsigned big-endian integer: microseconds since the UNIX epoch (UTC)
    N bytes   one raw MAVLink packet (v1 or v2, signature included), as on the wire

pymavlink (``mavutil.mavlink_connection("x.tlog")``) reads the 8 bytes as ``>Q``, sets each
message's ``_timestamp`` to that many microseconds times 1e-6 and then parses the packet that
follows; ``mavlogdump.py``, MAVExplorer and Mission Planner's tlog import read the same
layout.  pymavlink also takes the two lowest bits of the stamp as a link number (MAVProxy's
multi-link convention); this writer keeps the exact microsecond, so those bits are noise here.

:class:`TlogWriter` is meant for a live loop (every message in and out, a few hundred a
second): a record costs one ``struct.pack`` and a list append; the records go to the file
every ``flush_interval_s`` of wall time (default 1 s), when ``buffer_bytes`` are pending
(default 64 KiB), on :meth:`TlogWriter.flush` and on :meth:`TlogWriter.close`.  A failing disk
(full, read-only, gone) raises :class:`uavguide.errors.LogError` naming the file, never a bare
OSError; wrap the writer in :class:`uavguide.log.mcap_log.GuardedWriter` to have the failure
reported once and later writes dropped, so guidance goes on.
"""

from __future__ import annotations

import os
import struct
import time
from typing import IO, Union

from uavguide.errors import LogError

_STAMP = struct.Struct(">Q")
#: largest MAVLink packet: v2 header 10 + payload 255 + CRC 2 + signature 13
MAX_PACKET_BYTES = 280
_MAX_STAMP_US = 2 ** 64 - 1


class TlogWriter:
    """Write a ``.tlog``: :meth:`write` one raw MAVLink packet with its UTC receive/send time.

    ``dest`` is a path (created or overwritten; closed by :meth:`close`) or a writable binary
    stream (left open).  Times are UNIX seconds (``time.time()``), written as integer
    microseconds (rounded); :meth:`write_us` takes the microseconds themselves.
    """

    def __init__(self, dest: Union[str, "os.PathLike[str]", IO[bytes]], *,
                 flush_interval_s: float = 1.0, buffer_bytes: int = 64 * 1024):
        if isinstance(dest, (str, os.PathLike)):
            self.name = os.fspath(dest)
            try:
                self._file: IO[bytes] = open(self.name, "wb")
            except OSError as exc:
                raise LogError(f"{self.name}: cannot open the tlog for writing: {exc}") from None
            self._owns = True
        elif hasattr(dest, "write"):
            self.name = str(getattr(dest, "name", "<stream>"))
            self._file = dest
            self._owns = False
        else:
            raise LogError(f"dest must be a path or a writable binary stream, got {dest!r}")
        self.flush_interval_s = float(flush_interval_s)
        self.buffer_bytes = int(buffer_bytes)
        self._parts: list[bytes] = []
        self._pending = 0
        self._next_flush = time.monotonic() + self.flush_interval_s
        self._closed = False
        #: records written so far (accepted by write/write_us)
        self.records = 0

    def write(self, packet: bytes, unix_time_s: float) -> None:
        """One raw MAVLink packet (``msg.get_msgbuf()``), stamped ``unix_time_s`` (UTC s)."""
        try:
            us = round(unix_time_s * 1e6)
        except (TypeError, ValueError, OverflowError):
            raise LogError(f"{self.name}: unix_time_s must be a finite number, got {unix_time_s!r}") from None
        self.write_us(packet, us)

    def write_us(self, packet: bytes, unix_time_us: int) -> None:
        """The same with the stamp in integer microseconds since the UNIX epoch."""
        if self._closed:
            raise LogError(f"{self.name}: tlog writer is closed")
        if not 0 <= unix_time_us <= _MAX_STAMP_US:
            raise LogError(f"{self.name}: tlog time {unix_time_us} us is outside 0 .. 2^64-1")
        n = len(packet)
        if not 0 < n <= MAX_PACKET_BYTES:
            raise LogError(f"{self.name}: a MAVLink packet of {n} bytes (1 .. {MAX_PACKET_BYTES})")
        self._parts.append(_STAMP.pack(unix_time_us))
        self._parts.append(bytes(packet))
        self._pending += 8 + n
        self.records += 1
        if self._pending >= self.buffer_bytes or time.monotonic() >= self._next_flush:
            self.flush()

    def flush(self) -> None:
        """Write the pending records to the file and flush it to the OS (no fsync)."""
        if self._closed:
            return
        self._next_flush = time.monotonic() + self.flush_interval_s
        if not self._parts:
            return
        data = b"".join(self._parts)
        self._parts = []
        self._pending = 0
        try:
            self._file.write(data)
            self._file.flush()
        except (OSError, ValueError) as exc:       # ValueError: a closed stream
            raise LogError(f"{self.name}: tlog write failed: {type(exc).__name__}: {exc}") from None

    def close(self) -> None:
        """Write what is pending and close the file (if this writer opened it).  Idempotent."""
        if self._closed:
            return
        try:
            self.flush()
        finally:
            self._closed = True
            if self._owns:
                try:
                    self._file.close()
                except OSError as exc:
                    raise LogError(f"{self.name}: closing the tlog failed: {exc}") from None

    def __enter__(self) -> "TlogWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close()


__all__ = ["TlogWriter", "MAX_PACKET_BYTES"]

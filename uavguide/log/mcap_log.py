"""MCAP flight logs: JSON messages with JSON schemas, one file per mission.

File layout (every message is UTF-8 compact JSON, message encoding ``"json"``,
schema encoding ``"jsonschema"``):

============================  ==========================  =========================================
topic                         schema name                 payload
============================  ==========================  =========================================
``/uavguide/meta``            ``uavguide.Meta``           the :attr:`FlightLog.meta` dict (once)
``/uavguide/path``            ``uavguide.PathSpec``       the :attr:`FlightLog.path` spec (once)
``/uavguide/<channel>``       ``uavguide.<Channel>``      ``{"run": name, <field>: value, ...}``
``/uavguide/status``          ``uavguide.Status``         ``{"run": name, "t_s": t, "status": s}``
``/uavguide/location``        ``foxglove.LocationFix``    geodetic position of the aircraft
============================  ==========================  =========================================

* Times: a row's ``log_time`` and ``publish_time`` are ``round(t_s * 1e9)``
  integer nanoseconds of the row's own ``t_s`` (simulation/vehicle time, not
  wall-clock time); meta and path are logged at time 0.  ``t_s`` itself is also
  in every payload, so it round-trips exactly.
* Several runs share one file: every row carries ``"run"``.  Runs are read back
  in the order they first appear in the file.
* Floats are written with Python's shortest round-trip ``repr``, so finite
  values read back bit for bit.  JSON has no NaN or infinity, so (documented
  encoding) **NaN is written as ``null``**, **+inf as the number ``1e999``**
  and **-inf as ``-1e999``**.  The latter are valid JSON numbers that every
  IEEE-754 JSON parser (Python, JavaScript/Foxglove) reads as +/-infinity.
  The reader turns ``null`` in a numeric column back into NaN.  Booleans are
  JSON ``true``/``false``.  In meta/path dicts (which should hold no NaN) a NaN
  reads back as ``None``.
* Standard channels (``state``, ``command``, ``diagnostics``) get schemas
  listing their fields (``number``, or ``boolean`` for
  :data:`uavguide.log.record.BOOL_FIELDS`); any other channel gets a generic
  object schema, shared between those channels.
* ``/uavguide/location`` follows Foxglove's ``foxglove.LocationFix`` (fields
  ``timestamp {sec, nsec}``, ``frame_id``, ``latitude``/``longitude`` in
  degrees, ``altitude`` in metres, ``position_covariance`` (9 floats, ENU, m^2,
  all zero here) and ``position_covariance_type`` 0 = UNKNOWN), so Foxglove's
  Map panel plots the flight.  ``frame_id`` holds the run name.  Fixes with a
  non-finite coordinate are not written (a map cannot place them).

The reader returns columns as float64 arrays (bool arrays for boolean fields;
object arrays only for a column holding strings), in the order the fields were
first written.
"""

from __future__ import annotations

import heapq
import io
import json
import math
import os
import re
from dataclasses import asdict, dataclass
from typing import IO, Any, Callable, Iterable, Union

import numpy as np

from uavguide.errors import LogError
from uavguide.log.record import (BOOL_FIELDS, COMMAND_FIELDS, DIAGNOSTIC_FIELDS, STATE_FIELDS,
                                 FlightLog, RunRecord)

PathOrStream = Union[str, "os.PathLike[str]", IO[bytes]]

TOPIC_PREFIX = "/uavguide/"
META_TOPIC = "/uavguide/meta"
PATH_TOPIC = "/uavguide/path"
STATUS_TOPIC = "/uavguide/status"
LOCATION_TOPIC = "/uavguide/location"
MESSAGE_ENCODING = "json"
SCHEMA_ENCODING = "jsonschema"
LOG_FORMAT_VERSION = "1"
LOCATION_SCHEMA_NAME = "foxglove.LocationFix"

STANDARD_CHANNELS: dict[str, tuple[str, ...]] = {
    "state": STATE_FIELDS,
    "command": COMMAND_FIELDS,
    "diagnostics": DIAGNOSTIC_FIELDS,
}
_RESERVED_CHANNELS = frozenset({"meta", "path", "status", "location"})
_CHANNEL_NAME_RE = re.compile(r"^[A-Za-z0-9_]+$")
_MCAP_MAGIC = b"\x89MCAP0\r\n"
_POS_INF_JSON = "1e999"
_NEG_INF_JSON = "-1e999"
_ZERO_COVARIANCE_JSON = "[" + ",".join(["0.0"] * 9) + "]"
_UNITS_NOTE = ("SI units, NED frame (north, east, down), angles in radians, times in s; "
               "NaN is encoded as null, +inf as 1e999, -inf as -1e999.")


# --------------------------------------------------------------------------- JSON encoding

def _encode(v: Any) -> str:
    """One value as compact JSON text (see the module docstring for NaN/inf)."""
    t = type(v)
    if t is float:
        if v - v == 0.0:  # finite
            return float.__repr__(v)
        if v != v:
            return "null"
        return _POS_INF_JSON if v > 0 else _NEG_INF_JSON
    if t is bool:
        return "true" if v else "false"
    if t is int:
        return int.__repr__(v)
    if v is None:
        return "null"
    if t is str:
        return json.dumps(v)
    # Less common types: numpy scalars, subclasses, containers.
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return int.__repr__(int(v))
    if isinstance(v, (float, np.floating)):
        return _encode(float(v))
    if isinstance(v, str):
        return json.dumps(str(v))
    if isinstance(v, dict):
        items = []
        for k, x in v.items():
            if not isinstance(k, str):
                raise LogError(f"cannot log dict key {k!r}: keys must be strings")
            items.append(json.dumps(k) + ":" + _encode(x))
        return "{" + ",".join(items) + "}"
    if isinstance(v, (list, tuple, np.ndarray)):
        seq = v.tolist() if isinstance(v, np.ndarray) else v
        return "[" + ",".join(_encode(x) for x in seq) + "]"
    raise LogError(f"cannot log a value of type {type(v).__name__}: {v!r}")


def _schema_bytes(schema: dict[str, Any]) -> bytes:
    return json.dumps(schema, separators=(",", ":")).encode()


def _channel_schema(channel: str, fields: tuple[str, ...] | None) -> dict[str, Any]:
    """JSON schema of a channel's rows; ``fields=None`` gives the generic schema."""
    run_prop = {"type": "string", "description": "name of the run (one initial state)"}
    if fields is None:
        return {
            "title": "uavguide.Channel",
            "description": "A uavguide channel row: numeric fields keyed by name (unit in "
                           "the name), plus the run name and t_s. " + _UNITS_NOTE,
            "type": "object",
            "properties": {"run": run_prop,
                           "t_s": {"type": "number", "description": "time, s"}},
            "required": ["run", "t_s"],
            "additionalProperties": True,
        }
    props: dict[str, Any] = {"run": run_prop}
    for f in fields:
        if f in BOOL_FIELDS:
            props[f] = {"type": "boolean"}
        else:
            props[f] = {"type": "number"}
    return {
        "title": f"uavguide.{channel.capitalize()}",
        "description": f"One row of the uavguide '{channel}' channel. " + _UNITS_NOTE,
        "type": "object",
        "properties": props,
        "required": ["run", *fields],
    }


def _location_schema() -> dict[str, Any]:
    """JSON schema matching Foxglove's ``foxglove.LocationFix``."""
    return {
        "title": LOCATION_SCHEMA_NAME,
        "description": "A navigation satellite fix for any Global Navigation Satellite System",
        "type": "object",
        "properties": {
            "timestamp": {
                "type": "object", "title": "time",
                "properties": {"sec": {"type": "integer", "minimum": 0},
                               "nsec": {"type": "integer", "minimum": 0,
                                        "maximum": 999999999}},
                "description": "Timestamp of the message",
            },
            "frame_id": {"type": "string",
                         "description": "Frame for the sensor (here: the run name)"},
            "latitude": {"type": "number", "description": "Latitude in degrees"},
            "longitude": {"type": "number", "description": "Longitude in degrees"},
            "altitude": {"type": "number", "description": "Altitude in meters"},
            "position_covariance": {
                "type": "array", "items": {"type": "number"}, "minItems": 9, "maxItems": 9,
                "description": "Position covariance (m^2), ENU, row-major",
            },
            "position_covariance_type": {
                "title": "foxglove.PositionCovarianceType",
                "description": "Type of position covariance",
                "oneOf": [
                    {"title": "UNKNOWN", "const": 0},
                    {"title": "APPROXIMATED", "const": 1},
                    {"title": "DIAGONAL_KNOWN", "const": 2},
                    {"title": "KNOWN", "const": 3},
                ],
            },
        },
    }


_STATUS_SCHEMA = {
    "title": "uavguide.Status",
    "description": "How a run ended (e.g. 'completed'), at time t_s (s).",
    "type": "object",
    "properties": {"run": {"type": "string"}, "t_s": {"type": "number"},
                   "status": {"type": "string"}},
    "required": ["run", "t_s", "status"],
}
_META_SCHEMA = {"title": "uavguide.Meta", "type": "object",
                "description": "Mission metadata (name, law, model, home point, rates). "
                               + _UNITS_NOTE}
_PATH_SCHEMA = {"title": "uavguide.PathSpec", "type": "object",
                "description": "The 2-D path spec (see uavguide.paths.spec)."}


def _time_ns(t_s: float) -> int:
    """Seconds -> integer nanoseconds for MCAP log/publish times (t_s >= 0, finite)."""
    try:
        ns = round(t_s * 1e9)
    except (TypeError, ValueError, OverflowError):
        raise LogError(f"t_s must be a finite number >= 0, got {t_s!r}") from None
    if ns < 0:
        raise LogError(f"t_s must be >= 0 (MCAP times are unsigned), got {t_s!r}")
    return ns


# --------------------------------------------------------------------------- writer

class McapFlightWriter:
    """Incremental MCAP writer for uavguide logs (cheap enough for a 60 Hz loop).

    ``dest`` is a filesystem path (``str`` or :class:`os.PathLike`; the file is
    created/overwritten and closed by :meth:`close`) or a writable binary stream
    (left open by :meth:`close`).  Channels and schemas are registered on first
    use; per row the cost is one JSON text build and one ``add_message``.

    Data reaches ``dest`` a chunk at a time (``chunk_size_bytes``, before
    compression); call :meth:`flush` to force it out, e.g. once a second from a
    live loop.  ``compression`` is ``"zstd"`` (default), ``"lz4"`` or ``"none"``.
    Until :meth:`close` the file has no footer and reads as truncated.
    """

    def __init__(self, dest: PathOrStream, *, chunk_size_bytes: int = 256 * 1024,
                 compression: str = "zstd"):
        from mcap.writer import CompressionType, Writer

        from uavguide import __version__

        comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                "none": CompressionType.NONE}.get(compression)
        if comp is None:
            raise LogError(f"unknown compression {compression!r}; use 'zstd', 'lz4' or 'none'")
        if isinstance(dest, (str, os.PathLike)):
            self.name = os.fspath(dest)
            try:
                self._stream: IO[bytes] = open(dest, "wb")
            except OSError as exc:
                raise LogError(f"{self.name}: cannot open for writing: {exc}") from None
            self._owns_stream = True
        else:
            if not hasattr(dest, "write"):
                raise LogError(f"dest must be a path or a writable binary stream, got {dest!r}")
            self.name = str(getattr(dest, "name", "<stream>"))
            self._stream = dest
            self._owns_stream = False
        try:
            self._writer = Writer(self._stream, chunk_size=int(chunk_size_bytes),
                                  compression=comp)
            self._writer.start(profile="", library=f"uavguide {__version__}")
        except Exception:
            if self._owns_stream:
                self._stream.close()
            raise
        self._schema_ids: dict[str, int] = {}
        self._channel_ids: dict[str, int] = {}      # topic -> channel id
        self._sequence: dict[int, int] = {}          # channel id -> next sequence number
        self._key_fragments: dict[str, dict[str, str]] = {}  # channel -> field -> ',"f":'
        self._run_prefixes: dict[str, str] = {}      # run -> '{"run":"name"'
        self._meta_written = False
        self._closed = False

    # ---- registration (lazy, once per topic)
    def _schema_id(self, name: str, schema: dict[str, Any]) -> int:
        sid = self._schema_ids.get(name)
        if sid is None:
            sid = self._writer.register_schema(name=name, encoding=SCHEMA_ENCODING,
                                               data=_schema_bytes(schema))
            self._schema_ids[name] = sid
        return sid

    def _channel_id(self, topic: str, schema_name: str, schema: dict[str, Any],
                    metadata: dict[str, str] | None = None) -> int:
        cid = self._channel_ids.get(topic)
        if cid is None:
            sid = self._schema_id(schema_name, schema)
            cid = self._writer.register_channel(topic=topic, message_encoding=MESSAGE_ENCODING,
                                                schema_id=sid, metadata=metadata or {})
            self._channel_ids[topic] = cid
            self._sequence[cid] = 0
        return cid

    def _register_row_channel(self, channel: str) -> int:
        if not isinstance(channel, str) or not _CHANNEL_NAME_RE.match(channel):
            raise LogError(f"{self.name}: channel name must be letters, digits or '_', "
                           f"got {channel!r}")
        if channel in _RESERVED_CHANNELS:
            raise LogError(f"{self.name}: channel name {channel!r} is reserved")
        fields = STANDARD_CHANNELS.get(channel)
        if fields is None:
            name, schema = "uavguide.Channel", _channel_schema(channel, None)
        else:
            name, schema = f"uavguide.{channel.capitalize()}", _channel_schema(channel, fields)
        self._key_fragments[channel] = {}
        return self._channel_id(TOPIC_PREFIX + channel, name, schema)

    def _run_prefix(self, run: str) -> str:
        prefix = self._run_prefixes.get(run)
        if prefix is None:
            if not isinstance(run, str):
                raise LogError(f"{self.name}: run name must be a string, got {run!r}")
            prefix = '{"run":' + json.dumps(run)
            self._run_prefixes[run] = prefix
        return prefix

    def _add(self, cid: int, time_ns: int, text: str) -> None:
        if self._closed:
            raise LogError(f"{self.name}: writer is closed")
        seq = self._sequence[cid]
        self._sequence[cid] = seq + 1
        self._writer.add_message(channel_id=cid, log_time=time_ns, data=text.encode(),
                                 publish_time=time_ns, sequence=seq)

    # ---- public API
    def write_meta(self, meta: dict[str, Any], path_spec: dict[str, Any]) -> None:
        """Log the mission metadata and the path spec (once, ideally first), at time 0."""
        if self._meta_written:
            raise LogError(f"{self.name}: write_meta called twice")
        if not isinstance(meta, dict) or not isinstance(path_spec, dict):
            raise LogError(f"{self.name}: meta and path_spec must be dicts")
        cid = self._channel_id(META_TOPIC, "uavguide.Meta", _META_SCHEMA,
                               {"uavguide_log_version": LOG_FORMAT_VERSION})
        self._add(cid, 0, _encode(meta))
        cid = self._channel_id(PATH_TOPIC, "uavguide.PathSpec", _PATH_SCHEMA)
        self._add(cid, 0, _encode(path_spec))
        self._meta_written = True

    def write_row(self, run: str, channel: str, values: dict[str, Any]) -> None:
        """Log one row of ``channel`` for ``run`` on topic ``/uavguide/<channel>``.

        ``values`` maps field name -> scalar (float, int, bool or None = NaN) and
        must include ``t_s`` (s, >= 0), which sets the message time.  The field
        name ``run`` is reserved.
        """
        cid = self._channel_ids.get(TOPIC_PREFIX + channel) if isinstance(channel, str) else None
        if cid is None:
            cid = self._register_row_channel(channel)
        try:
            t_s = values["t_s"]
        except KeyError:
            raise LogError(f"{self.name}: row of channel {channel!r} has no 't_s'") from None
        except TypeError:
            raise LogError(f"{self.name}: values must be a dict, got {values!r}") from None
        if "run" in values:
            raise LogError(f"{self.name}: field name 'run' is reserved (channel {channel!r})")
        frags = self._key_fragments[channel]
        parts = [self._run_prefix(run)]
        for k, v in values.items():
            frag = frags.get(k)
            if frag is None:
                if not isinstance(k, str):
                    raise LogError(f"{self.name}: field names must be strings, got {k!r}")
                frag = frags[k] = "," + json.dumps(k) + ":"
            parts.append(frag)
            parts.append(_encode(v))
        parts.append("}")
        self._add(cid, _time_ns(t_s), "".join(parts))

    def write_location(self, run: str, t_s: float, lat_deg: float, lon_deg: float,
                       alt_m: float) -> None:
        """Log a ``foxglove.LocationFix`` (degrees, metres) on ``/uavguide/location``.

        ``frame_id`` is the run name; the covariance is unknown (zeros, type 0).
        A fix with a non-finite coordinate is skipped.
        """
        lat, lon, alt = float(lat_deg), float(lon_deg), float(alt_m)
        if not (math.isfinite(lat) and math.isfinite(lon) and math.isfinite(alt)):
            return
        cid = self._channel_ids.get(LOCATION_TOPIC)
        if cid is None:
            cid = self._channel_id(LOCATION_TOPIC, LOCATION_SCHEMA_NAME, _location_schema())
        ns = _time_ns(t_s)
        sec, nsec = divmod(ns, 1_000_000_000)
        text = ('{"timestamp":{"sec":%d,"nsec":%d},"frame_id":%s,"latitude":%s,'
                '"longitude":%s,"altitude":%s,"position_covariance":%s,'
                '"position_covariance_type":0}'
                % (sec, nsec, json.dumps(str(run)), float.__repr__(lat), float.__repr__(lon),
                   float.__repr__(alt), _ZERO_COVARIANCE_JSON))
        self._add(cid, ns, text)

    def write_status(self, run: str, status: str, t_s: float) -> None:
        """Log how ``run`` ended (or its state), at time ``t_s`` (s)."""
        cid = self._channel_ids.get(STATUS_TOPIC)
        if cid is None:
            cid = self._channel_id(STATUS_TOPIC, "uavguide.Status", _STATUS_SCHEMA)
        text = (self._run_prefix(run) + ',"t_s":' + _encode(float(t_s)) + ',"status":'
                + json.dumps(str(status)) + "}")
        self._add(cid, _time_ns(t_s), text)

    def flush(self) -> None:
        """Write the chunk in progress to ``dest`` now (no fsync)."""
        if not self._closed:
            self._writer.flush()

    def close(self) -> None:
        """Write indexes and footer; close ``dest`` if this writer opened it. Idempotent."""
        if self._closed:
            return
        self._closed = True
        try:
            self._writer.finish()
            self._stream.flush()
        finally:
            if self._owns_stream:
                self._stream.close()

    def __enter__(self) -> "McapFlightWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close()


# --------------------------------------------------------------------------- whole logs

class GuardedWriter:
    """A :class:`McapFlightWriter` that never stops the caller: the first OSError (disk full,
    permission, a vanished disk) or LogError while writing is reported once through
    ``on_failure(reason)``, and from then on every write is dropped.  For a live loop, where
    guidance matters more than the log; ``failed`` holds the reason (None while healthy)."""

    def __init__(self, writer: McapFlightWriter, on_failure: Callable[[str], None] | None = None):
        self.writer = writer
        self.name = writer.name
        self.on_failure = on_failure
        self.failed: str | None = None

    def _guard(self, method: str, *args, **kwargs) -> None:
        if self.failed is not None:
            return
        try:
            getattr(self.writer, method)(*args, **kwargs)
        except (OSError, LogError) as exc:
            self.failed = f"{self.name}: {method} failed: {type(exc).__name__}: {exc}"
            if self.on_failure is not None:
                self.on_failure(self.failed)

    def write_meta(self, *a, **k) -> None:
        self._guard("write_meta", *a, **k)

    def write_row(self, *a, **k) -> None:
        self._guard("write_row", *a, **k)

    def write_location(self, *a, **k) -> None:
        self._guard("write_location", *a, **k)

    def write_status(self, *a, **k) -> None:
        self._guard("write_status", *a, **k)

    def flush(self) -> None:
        self._guard("flush")

    def close(self) -> None:
        """Close the file; after a failure, close what can be closed and say nothing more."""
        if self.failed is None:
            self._guard("close")
            return
        try:
            self.writer.close()
        except Exception:
            pass


def _row_keys(t_list: list, ci: int):
    """(t_s, channel index, row index) for each row, in the channel's own order."""
    for i, t in enumerate(t_list):
        yield float(t), ci, i


def write_flight_log(flight: FlightLog, dest: PathOrStream, **writer_options: Any) -> None:
    """Write a whole in-memory :class:`FlightLog` to ``dest`` (path or binary stream).

    Writes meta and path, then per run every channel's rows (merged by ``t_s``,
    each channel's own row order kept), a LocationFix per ``state`` row
    (NED around ``meta["home"] = {"lat_deg", "lon_deg", "alt_msl_m"}``; none if
    there is no home point) and finally the run's status at its last time.
    ``writer_options`` go to :class:`McapFlightWriter`.
    """
    from uavguide.geometry.geodesy import ned_to_geodetic

    home = flight.meta.get("home")
    with McapFlightWriter(dest, **writer_options) as w:
        w.write_meta(flight.meta, flight.path)
        for run in flight.runs:
            names = list(run.channels)
            streams = []
            rows_by_channel = []
            for ci, ch in enumerate(names):
                cols = run.channels[ch]
                keys = list(cols)
                if "t_s" not in cols:
                    raise LogError(f"{w.name}: run {run.name!r} channel {ch!r} has no t_s column")
                lists = [np.asarray(cols[k]).tolist() for k in keys]
                n = len(lists[0]) if lists else 0
                if any(len(c) != n for c in lists):
                    raise LogError(f"{w.name}: run {run.name!r} channel {ch!r} has columns "
                                   "of different lengths")
                rows_by_channel.append((keys, lists))
                t_list = lists[keys.index("t_s")]
                streams.append(_row_keys(t_list, ci))
            geo = None
            if home is not None and "state" in run.channels:
                st = run.channels["state"]
                lat, lon, alt = ned_to_geodetic(st["north_m"], st["east_m"], st["down_m"],
                                                float(home["lat_deg"]), float(home["lon_deg"]),
                                                float(home["alt_msl_m"]))
                geo = (np.atleast_1d(lat).tolist(), np.atleast_1d(lon).tolist(),
                       np.atleast_1d(alt).tolist())
            state_ci = names.index("state") if "state" in names else -1
            t_last = 0.0
            for t, ci, i in heapq.merge(*streams):
                keys, lists = rows_by_channel[ci]
                w.write_row(run.name, names[ci], {k: col[i] for k, col in zip(keys, lists)})
                if ci == state_ci and geo is not None:
                    w.write_location(run.name, t, geo[0][i], geo[1][i], geo[2][i])
                if t > t_last:
                    t_last = t
            w.write_status(run.name, run.status, t_last)


def _open_source(src: PathOrStream) -> tuple[IO[bytes], str, bool]:
    """(seekable stream, display name, caller must close)."""
    if isinstance(src, (str, os.PathLike)):
        name = os.fspath(src)
        if not os.path.exists(name):
            raise LogError(f"{name}: no such log file")
        if os.path.isdir(name):
            raise LogError(f"{name}: is a directory, not an MCAP log file")
        try:
            return open(name, "rb"), name, True
        except OSError as exc:
            raise LogError(f"{name}: cannot open: {exc}") from None
    if not hasattr(src, "read"):
        raise LogError(f"src must be a path or a readable binary stream, got {src!r}")
    name = str(getattr(src, "name", "<stream>"))
    seekable = getattr(src, "seekable", None)
    if seekable is not None and seekable():
        return src, name, False
    return io.BytesIO(src.read()), name, False


def _check_framing(stream: IO[bytes], name: str) -> None:
    """Check the leading and trailing MCAP magic: not MCAP vs. truncated."""
    start = stream.tell()
    head = stream.read(len(_MCAP_MAGIC))
    if not isinstance(head, bytes):
        raise LogError(f"{name}: stream must be opened in binary mode")
    if len(head) == 0:
        raise LogError(f"{name}: empty file, not an MCAP log")
    if head != _MCAP_MAGIC[: len(head)] or len(head) < len(_MCAP_MAGIC):
        if head == _MCAP_MAGIC[: len(head)]:
            raise LogError(f"{name}: truncated MCAP file ({len(head)} bytes)")
        raise LogError(f"{name}: not an MCAP file (bad magic {head!r})")
    end = stream.seek(0, io.SEEK_END)
    if end - start < 2 * len(_MCAP_MAGIC):
        raise LogError(f"{name}: truncated MCAP file ({end - start} bytes)")
    stream.seek(end - len(_MCAP_MAGIC))
    if stream.read(len(_MCAP_MAGIC)) != _MCAP_MAGIC:
        raise LogError(f"{name}: truncated MCAP file (no closing magic/footer; the writer "
                       "was not closed or the file was cut)")
    stream.seek(start)


def _column(values: list, field: str, channel: str, name: str) -> np.ndarray:
    """JSON values of one field -> float64 (null -> NaN), bool or object array."""
    if field in BOOL_FIELDS or (values and all(type(v) is bool for v in values)):
        if any(not isinstance(v, (bool, int, float)) for v in values):
            raise LogError(f"{name}: channel {channel!r} field {field!r}: non-boolean value "
                           "in a boolean field")
        return np.array([bool(v) for v in values], dtype=bool)
    try:
        return np.array([math.nan if v is None else v for v in values], dtype=np.float64)
    except (TypeError, ValueError):
        return np.array(values, dtype=object)


#: status of a run whose log was cut before its status record (recovered logs only)
STATUS_LOG_CUT = "log_cut"


@dataclass
class Recovery:
    """What :func:`read_flight_log` recovered from a cut or damaged log (``recover=True``):
    ``messages`` read, ``bytes_used`` of ``file_bytes`` (up to the end of the last complete
    record, chunks included), and why reading stopped."""

    messages: int
    bytes_used: int
    file_bytes: int
    reason: str

    def __str__(self) -> str:
        pct = 100.0 * self.bytes_used / self.file_bytes if self.file_bytes else 0.0
        return (f"recovered {self.messages} messages from the first {self.bytes_used} of "
                f"{self.file_bytes} bytes ({pct:.1f} %): {self.reason}")


def _indexed_messages(stream: IO[bytes]):
    """(topic, message_encoding, data, log_time_ns) of a complete, indexed MCAP file."""
    from mcap.reader import make_reader

    reader = make_reader(stream, validate_crcs=True)
    for _schema, channel, message in reader.iter_messages(log_time_order=False):
        yield channel.topic, channel.message_encoding, message.data, message.log_time


def _streamed_messages(stream: IO[bytes], out: dict):
    """The same from a stream read front to back, stopping cleanly at the first incomplete
    or damaged record (a log cut by kill -9 or a power loss: everything up to the last
    complete chunk). ``out`` receives ``messages``, ``bytes_used`` and ``reason``."""
    from mcap.records import Channel, Message
    from mcap.stream_reader import StreamReader

    channels: dict[int, Channel] = {}
    out.update(messages=0, bytes_used=0, reason="the file ends after its last complete record")
    start = stream.tell()
    try:
        for record in StreamReader(stream, validate_crcs=True).records:
            if isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, Message):
                ch = channels.get(record.channel_id)
                if ch is not None:
                    out["messages"] += 1
                    yield ch.topic, ch.message_encoding, record.data, record.log_time
            out["bytes_used"] = stream.tell() - start
    except Exception as exc:          # the cut: EOF inside a record, a bad CRC, garbage
        out["reason"] = f"reading stopped at a cut or damaged record ({type(exc).__name__})"


def read_flight_log(src: PathOrStream, *, recover: bool = False) -> FlightLog:
    """Read a uavguide MCAP log (path or readable binary stream) back into a FlightLog.

    Raises :class:`LogError` naming the file for a missing file, a file that is
    not MCAP, a truncated file (no footer, cut chunk) and an MCAP file without
    ``/uavguide/meta`` or ``/uavguide/path``.

    ``recover=True`` reads a truncated or damaged log (a flight killed by kill -9 or a
    power loss) front to back and keeps everything up to its last complete record; the
    log's ``meta["recovered"]`` then says how much (:class:`Recovery`, as a dict) and a run
    without its status record gets the status ``log_cut``.  A complete log reads the same
    either way.
    """
    stream, name, owned = _open_source(src)
    try:
        recovery: dict | None = None
        try:
            _check_framing(stream, name)
            messages: Iterable = _indexed_messages(stream)
        except LogError as exc:
            if not recover or "truncated" not in str(exc):
                raise
            stream.seek(0)
            recovery = {}
            messages = _streamed_messages(stream, recovery)
        meta: dict[str, Any] | None = None
        path: dict[str, Any] | None = None
        rows: dict[str, dict[str, list[dict[str, Any]]]] = {}   # run -> channel -> rows
        status: dict[str, str] = {}
        prefix_len = len(TOPIC_PREFIX)
        try:
            for topic, encoding, data, log_time in messages:
                if not topic.startswith(TOPIC_PREFIX):
                    continue
                if encoding != MESSAGE_ENCODING:
                    raise LogError(f"{name}: topic {topic} has message encoding "
                                   f"{encoding!r}, expected 'json'")
                try:
                    payload = json.loads(data)
                except ValueError as exc:
                    raise LogError(f"{name}: message on {topic} at log time "
                                   f"{log_time} ns is not valid JSON: {exc}") from None
                if topic == LOCATION_TOPIC:
                    continue
                if topic == META_TOPIC:
                    meta = payload
                    continue
                if topic == PATH_TOPIC:
                    path = payload
                    continue
                if not isinstance(payload, dict) or not isinstance(payload.get("run"), str):
                    raise LogError(f"{name}: message on {topic} has no 'run' name")
                run = payload.pop("run")
                by_channel = rows.setdefault(run, {})
                if topic == STATUS_TOPIC:
                    status[run] = str(payload.get("status", ""))
                    continue
                by_channel.setdefault(topic[prefix_len:], []).append(payload)
        except LogError:
            raise
        except Exception as exc:
            # The mcap library and its decompressors raise many types on a cut or
            # damaged file (McapError, struct.error, EOFError, zstd errors, ...).
            raise LogError(f"{name}: truncated or corrupt MCAP file "
                           f"({type(exc).__name__}: {exc}); read it with recover=True "
                           "(uavguide plot does) to keep what is complete") from None
        if meta is None:
            raise LogError(f"{name}: not a uavguide log (no {META_TOPIC} message"
                           f"{'; nothing recoverable' if recovery is not None else ''})")
        if path is None:
            raise LogError(f"{name}: not a complete uavguide log (no {PATH_TOPIC} message)")
        if not isinstance(meta, dict) or not isinstance(path, dict):
            raise LogError(f"{name}: {META_TOPIC} and {PATH_TOPIC} must hold JSON objects")
        runs = []
        for run_name, by_channel in rows.items():
            channels: dict[str, dict[str, np.ndarray]] = {}
            for ch, ch_rows in by_channel.items():
                keys: dict[str, None] = {}
                for r in ch_rows:
                    for k in r:
                        keys.setdefault(k)
                channels[ch] = {k: _column([r.get(k) for r in ch_rows], k, ch, name)
                                for k in keys}
            rec = RunRecord(name=run_name, channels=channels)
            if run_name in status:
                rec.status = status[run_name]
            elif recovery is not None:
                rec.status = STATUS_LOG_CUT
            runs.append(rec)
        if recovery is not None:
            size = stream.seek(0, io.SEEK_END)
            if recovery["bytes_used"] >= size:
                recovery["reason"] = "the file ends after its last complete record (no footer: the writer was not closed)"
            meta = dict(meta)
            meta["recovered"] = asdict(Recovery(recovery["messages"], recovery["bytes_used"], size,
                                                recovery["reason"]))
        return FlightLog(meta=meta, path=path, runs=runs)
    finally:
        if owned:
            stream.close()


__all__ = [
    "McapFlightWriter", "GuardedWriter", "write_flight_log", "read_flight_log", "Recovery", "STATUS_LOG_CUT",
    "META_TOPIC", "PATH_TOPIC", "STATUS_TOPIC", "LOCATION_TOPIC", "TOPIC_PREFIX",
]

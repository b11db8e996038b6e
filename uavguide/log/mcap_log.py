"""MCAP flight logs: JSON messages with JSON schemas, one file per mission.

File layout (log format version 2; every message is UTF-8 compact JSON, message encoding
``"json"``, schema encoding ``"jsonschema"``; ``<run>`` is the run name, characters outside
``[A-Za-z0-9_.-]`` %-escaped, :func:`run_topic`):

================================  ==========================  =====================================
topic                             schema name                 payload
================================  ==========================  =====================================
``/uavguide/meta``                ``uavguide.Meta``           the :attr:`FlightLog.meta` dict (see below)
``/uavguide/path``                ``uavguide.PathSpec``       the :attr:`FlightLog.path` spec (once)
``/uavguide/<run>/<channel>``     ``uavguide.<Channel>``      ``{"run": name, <field>: value, ...}``
``/uavguide/<run>/status``        ``uavguide.Status``         ``{"run": name, "t_s": t, "status": s}``
``/uavguide/<run>/location``      ``foxglove.LocationFix``    geodetic position of the aircraft
``/uavguide/<run>/transform``     ``foxglove.FrameTransform`` the aircraft frame in ``map`` (ENU)
``/uavguide/<run>/scene``         ``foxglove.SceneUpdate``    the path and the aircraft model
``/uavguide/<run>/path_geojson``  ``foxglove.GeoJSON``        the planned path on the map (once)
================================  ==========================  =====================================

* Every run of a multi-run log has its own topics, so Foxglove never joins two runs in one
  plot line or track.  The reader also reads logs of layout 1 (before per-run topics:
  ``/uavguide/<channel>``, ``/uavguide/status``, ``/uavguide/location`` shared by the runs).
* Times: a row's ``log_time`` and ``publish_time`` are ``start_unix_ns + round(t_s * 1e9)``
  integer nanoseconds: ``t_s`` is the row's own time (simulation or mission time) and
  ``start_unix_ns`` the UTC start of the flight, which ``meta`` records as
  ``start_unix_ns`` (integer ns since the UNIX epoch) and ``start_utc`` (ISO-8601,
  ``2025-01-31T12:00:00.000000000Z``), so Foxglove shows real dates.  A flight without a
  start (``FlightLog.meta`` without ``start_unix_ns``, no ``start_unix_ns=`` to the writer)
  is logged from 0 (1970-01-01), as layout 1 was.  Meta and path are logged at the start.
  A live log (:class:`LiveFlightLog`, finished in place) logs the meta twice: as it was at the
  start, and the final meta (with what the flight and its summary added: warnings, the runs'
  pitch offsets) at the log's last time, after every row.  **The log's meta is the last
  message on ``/uavguide/meta``** (and its path spec the last on ``/uavguide/path``); a live
  log cut before its end has only the first.
  ``t_s`` itself is in every payload, so it round-trips exactly.
* Several runs share one file: every row also carries ``"run"``.  Runs are read back in the
  order they first appear in the file.
* Floats are written with Python's shortest round-trip ``repr``, so finite
  values read back bit for bit.  JSON has no NaN or infinity, so (documented
  encoding) **NaN is written as ``null``**, **+inf as the number ``1e999``**
  and **-inf as ``-1e999``**.  The latter are valid JSON numbers that every
  IEEE-754 JSON parser (Python, JavaScript/Foxglove) reads as +/-infinity.
  The reader turns ``null`` in a numeric column back into NaN.  Booleans are
  JSON ``true``/``false``.  In meta/path dicts (which should hold no NaN) a NaN
  reads back as ``None``.
* A field may hold a JSON object (nested dicts, lists): the raw MAVLink channels
  ``mavlink_in``/``mavlink_out`` log the message's ``fields`` as one
  (:func:`uavguide.log.mavlink_fields.message_fields`), so each is a plottable
  ``fields.<name>`` in Foxglove; the reader gives such a column back as an object array of
  dicts (NaN inside them reads back as None).
* Standard channels (``state``, ``command``, ``diagnostics``) get schemas
  listing their fields (``number``, or ``boolean`` for
  :data:`uavguide.log.record.BOOL_FIELDS`); ``mavlink_in``/``mavlink_out`` get
  ``uavguide.MavlinkIn``/``uavguide.MavlinkOut``; any other channel gets a generic
  object schema, shared between those channels.
* ``location`` follows Foxglove's ``foxglove.LocationFix`` (fields
  ``timestamp {sec, nsec}``, ``frame_id``, ``latitude``/``longitude`` in
  degrees, ``altitude`` in metres, ``position_covariance`` (9 floats, ENU, m^2,
  all zero here) and ``position_covariance_type`` 0 = UNKNOWN), so Foxglove's
  Map panel plots the flight.  ``frame_id`` holds the run name.  Fixes with a
  non-finite coordinate are not written (a map cannot place them).
* ``transform``, ``scene`` and ``path_geojson`` are described in
  :mod:`uavguide.log.foxglove` (frames: ``map`` is ENU about the home point, the aircraft
  frame ``<run>/aircraft`` is FLU).  :func:`write_flight_log` and :class:`LiveFlightLog`
  write a transform every 1/:data:`POSE_RATE_HZ` s of state rows, the aircraft entity with
  the first, and the path (scene entity and GeoJSON) at the run's first state.

The reader returns columns as float64 arrays (bool arrays for boolean fields;
object arrays only for a column holding strings or objects), in the order the fields were
first written.
"""

from __future__ import annotations

import heapq
import io
import json
import math
import operator
import os
import re
import struct
import time
import zlib
from dataclasses import asdict, dataclass
from itertools import repeat
from typing import IO, TYPE_CHECKING, Any, Callable, Iterable, Union, cast

import numpy as np

from uavguide.errors import LogError
from uavguide.log.record import (BOOL_FIELDS, COMMAND_FIELDS, DIAGNOSTIC_FIELDS, STATE_FIELDS,
                                 FlightLog, RunRecord)

if TYPE_CHECKING:
    import threading

PathOrStream = Union[str, "os.PathLike[str]", IO[bytes]]

TOPIC_PREFIX = "/uavguide/"
META_TOPIC = "/uavguide/meta"
PATH_TOPIC = "/uavguide/path"
#: layout 1 (logs written before per-run topics) only: every run's status and fixes shared
#: these two topics; a log of layout 2 has ``run_topic(run, "status")`` / ``"location"``
STATUS_TOPIC = "/uavguide/status"
LOCATION_TOPIC = "/uavguide/location"
MESSAGE_ENCODING = "json"
SCHEMA_ENCODING = "jsonschema"
LOG_FORMAT_VERSION = "2"
LOCATION_SCHEMA_NAME = "foxglove.LocationFix"
#: the per-run channels of Foxglove messages (not rows: the reader skips them)
STATUS_CHANNEL = "status"
LOCATION_CHANNEL = "location"
TRANSFORM_CHANNEL = "transform"
SCENE_CHANNEL = "scene"
PATH_GEOJSON_CHANNEL = "path_geojson"
FOXGLOVE_CHANNELS = frozenset({LOCATION_CHANNEL, TRANSFORM_CHANNEL, SCENE_CHANNEL, PATH_GEOJSON_CHANNEL})
#: rate of the aircraft transforms that write_flight_log and LiveFlightLog write (Hz of t_s)
POSE_RATE_HZ = 10.0

STANDARD_CHANNELS: dict[str, tuple[str, ...]] = {
    "state": STATE_FIELDS,
    "command": COMMAND_FIELDS,
    "diagnostics": DIAGNOSTIC_FIELDS,
}
_RESERVED_CHANNELS = frozenset({"meta", "path", STATUS_CHANNEL}) | FOXGLOVE_CHANNELS


def run_topic(run: str, channel: str) -> str:
    """The topic of ``channel`` (a row channel such as ``state``, or ``status``,
    ``location``, ``transform``, ``scene``, ``path_geojson``) of ``run``:
    ``/uavguide/<run>/<channel>``, the run name %-escaped outside ``[A-Za-z0-9_.-]``."""
    from uavguide.log.foxglove import run_segment

    return TOPIC_PREFIX + run_segment(run) + "/" + channel


def start_meta(start_unix_ns: int) -> dict[str, Any]:
    """The meta entries of a flight's UTC start: ``start_unix_ns`` and ``start_utc``."""
    import datetime

    ns = _check_start(start_unix_ns)
    sec, nsec = divmod(ns, 1_000_000_000)
    day = datetime.datetime.fromtimestamp(sec, tz=datetime.timezone.utc)
    return {"start_unix_ns": ns, "start_utc": day.strftime("%Y-%m-%dT%H:%M:%S") + f".{nsec:09d}Z"}


def _check_start(start_unix_ns: Any) -> int:
    if isinstance(start_unix_ns, bool) or not isinstance(start_unix_ns, (int, np.integer)) \
            or not 0 <= int(start_unix_ns) < 2 ** 63:
        raise LogError(f"start_unix_ns must be an integer number of ns since the UNIX epoch, "
                       f"got {start_unix_ns!r}")
    return int(start_unix_ns)


def _meta_start_ns(meta: Any) -> int | None:
    """The flight's UTC start recorded in ``meta`` (None: none)."""
    if not isinstance(meta, dict) or meta.get("start_unix_ns") is None:
        return None
    return _check_start(meta["start_unix_ns"])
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
        keys = _KEY_TEXT
        for k, x in v.items():
            kt = keys.get(k) if type(k) is str else None
            if kt is None:
                if not isinstance(k, str):
                    raise LogError(f"cannot log dict key {k!r}: keys must be strings")
                kt = json.dumps(k) + ":"
                if len(keys) < _KEY_TEXT_MAX:      # field names of MAVLink messages, meta keys
                    keys[k] = kt
            items.append(kt + _encode(x))
        return "{" + ",".join(items) + "}"
    if isinstance(v, (list, tuple, np.ndarray)):
        seq = v.tolist() if isinstance(v, np.ndarray) else v
        return "[" + ",".join(_encode(x) for x in seq) + "]"
    raise LogError(f"cannot log a value of type {type(v).__name__}: {v!r}")


_KEY_TEXT: dict[str, str] = {}      # dict key -> its JSON text and ':' (bounded cache)
_KEY_TEXT_MAX = 8192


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


_MAVLINK_SCHEMA_NAMES = {"mavlink_in": "uavguide.MavlinkIn", "mavlink_out": "uavguide.MavlinkOut"}


def _mavlink_schema(channel: str) -> dict[str, Any]:
    """JSON schema of the raw MAVLink rows (``fields``: the message's fields, an object)."""
    return {
        "title": _MAVLINK_SCHEMA_NAMES[channel],
        "description": ("One MAVLink message " + ("received" if channel == "mavlink_in" else "sent")
                        + ": its id, type and fields (an object; a layout-1 log holds its JSON "
                          "text instead), plus the run name and t_s. " + _UNITS_NOTE),
        "type": "object",
        "properties": {"run": {"type": "string", "description": "name of the run"},
                       "t_s": {"type": "number", "description": "mission time, s"},
                       "wall_s": {"type": "number", "description": "wall time since the start, s"},
                       "msg_id": {"type": "integer"}, "type": {"type": "string"},
                       "fields": {"type": "object", "additionalProperties": True,
                                  "description": "the message's fields by name: bytes as hex "
                                                 "text, arrays as lists, NaN as null"}},
        "required": ["run", "t_s"],
        "additionalProperties": True,
    }


def _row_schema(channel: str) -> tuple[str, dict[str, Any]]:
    """(schema name, JSON schema) of a row channel."""
    fields = STANDARD_CHANNELS.get(channel)
    if fields is not None:
        return f"uavguide.{channel.capitalize()}", _channel_schema(channel, fields)
    if channel in _MAVLINK_SCHEMA_NAMES:
        return _MAVLINK_SCHEMA_NAMES[channel], _mavlink_schema(channel)
    return "uavguide.Channel", _channel_schema(channel, None)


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

    ``start_unix_ns`` is the UTC start of the flight (``time.time_ns()`` when it starts):
    every message's log time is ``start_unix_ns + round(t_s * 1e9)``, and :meth:`write_meta`
    records it in meta (``start_unix_ns``, ``start_utc``).  Without it the writer takes the
    meta's ``start_unix_ns`` (before anything else is written), else 0.
    """

    def __init__(self, dest: PathOrStream, *, chunk_size_bytes: int = 256 * 1024,
                 compression: str = "zstd", start_unix_ns: int | None = None):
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
        self._row_cids: dict[tuple[str, str], int] = {}   # (run, channel) -> channel id
        self._frames: dict[str, str] = {}            # run -> its aircraft frame, as JSON text
        self._start_given = start_unix_ns is not None
        self._t0_ns = _check_start(start_unix_ns) if start_unix_ns is not None else 0
        self._messages = 0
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

    def _register_row_channel(self, run: str, channel: str) -> int:
        if not isinstance(channel, str) or not _CHANNEL_NAME_RE.match(channel):
            raise LogError(f"{self.name}: channel name must be letters, digits or '_', "
                           f"got {channel!r}")
        if channel in _RESERVED_CHANNELS:
            raise LogError(f"{self.name}: channel name {channel!r} is reserved")
        if not isinstance(run, str):
            raise LogError(f"{self.name}: run name must be a string, got {run!r}")
        name, schema = _row_schema(channel)
        self._key_fragments.setdefault(channel, {})
        cid = self._channel_id(run_topic(run, channel), name, schema)
        self._row_cids[(run, channel)] = cid
        return cid

    def _run_cid(self, run: str, channel: str, schema_name: str, schema_fn: Callable[[], dict]) -> int:
        """The channel id of one of a run's own topics (status, the Foxglove messages)."""
        cid = self._row_cids.get((run, channel))
        if cid is None:
            if not isinstance(run, str):
                raise LogError(f"{self.name}: run name must be a string, got {run!r}")
            cid = self._channel_id(run_topic(run, channel), schema_name, schema_fn())
            self._row_cids[(run, channel)] = cid
        return cid

    def _run_prefix(self, run: str) -> str:
        prefix = self._run_prefixes.get(run)
        if prefix is None:
            if not isinstance(run, str):
                raise LogError(f"{self.name}: run name must be a string, got {run!r}")
            prefix = '{"run":' + json.dumps(run)
            self._run_prefixes[run] = prefix
        return prefix

    def _add(self, cid: int, time_ns: int, text: str) -> None:
        """A message at ``time_ns`` after the start (ns of t_s)."""
        self._add_bytes(cid, time_ns, text.encode())

    def _add_bytes(self, cid: int, time_ns: int, data: bytes) -> None:
        """A message whose payload is already encoded (the text write_row would build), at
        ``time_ns`` after the start (ns of t_s)."""
        if self._closed:
            raise LogError(f"{self.name}: writer is closed")
        seq = self._sequence[cid]
        self._sequence[cid] = seq + 1
        self._messages += 1
        time_ns += self._t0_ns
        self._writer.add_message(channel_id=cid, log_time=time_ns, data=data,
                                 publish_time=time_ns, sequence=seq)

    # ---- public API
    @property
    def start_unix_ns(self) -> int:
        """The UTC start of the flight (ns since the UNIX epoch; 0: none given)."""
        return self._t0_ns

    def write_meta(self, meta: dict[str, Any], path_spec: dict[str, Any]) -> None:
        """Log the mission metadata and the path spec (once, ideally first), at the start.

        A writer given ``start_unix_ns`` adds ``start_unix_ns`` and ``start_utc`` to the
        logged meta (a meta holding another start is refused); one without takes the
        meta's own ``start_unix_ns`` if nothing was written before."""
        if self._meta_written:
            raise LogError(f"{self.name}: write_meta called twice")
        if not isinstance(meta, dict) or not isinstance(path_spec, dict):
            raise LogError(f"{self.name}: meta and path_spec must be dicts")
        recorded = _meta_start_ns(meta)
        if self._start_given:
            if recorded is None:
                meta = {**meta, **start_meta(self._t0_ns)}
            elif recorded != self._t0_ns:
                raise LogError(f"{self.name}: meta start_unix_ns {recorded} is not the writer's "
                               f"start_unix_ns {self._t0_ns}")
        elif recorded is not None:
            if self._messages:
                raise LogError(f"{self.name}: write_meta with a start_unix_ns after other messages")
            self._t0_ns = recorded
            self._start_given = True
        cid = self._channel_id(META_TOPIC, "uavguide.Meta", _META_SCHEMA,
                               {"uavguide_log_version": LOG_FORMAT_VERSION})
        self._add(cid, 0, _encode(meta))
        cid = self._channel_id(PATH_TOPIC, "uavguide.PathSpec", _PATH_SCHEMA)
        self._add(cid, 0, _encode(path_spec))
        self._meta_written = True

    def write_row(self, run: str, channel: str, values: dict[str, Any]) -> None:
        """Log one row of ``channel`` for ``run`` on topic ``/uavguide/<run>/<channel>``.

        ``values`` maps field name -> value (float, int, bool or None = NaN; a str; or a
        JSON-able dict/list, such as the ``fields`` of a MAVLink message) and must include
        ``t_s`` (s, >= 0), which sets the message time.  The field name ``run`` is reserved.
        """
        try:
            cid = self._row_cids.get((run, channel))
        except TypeError:                     # an unhashable run or channel
            cid = None
        if cid is None:
            cid = self._register_row_channel(run, channel)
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
        """Log a ``foxglove.LocationFix`` (degrees, metres MSL) on ``/uavguide/<run>/location``.

        ``frame_id`` is the run name; the covariance is unknown (zeros, type 0).
        A fix with a non-finite coordinate is skipped.
        """
        lat, lon, alt = float(lat_deg), float(lon_deg), float(alt_m)
        if not (math.isfinite(lat) and math.isfinite(lon) and math.isfinite(alt)):
            return
        cid = self._run_cid(run, LOCATION_CHANNEL, LOCATION_SCHEMA_NAME, _location_schema)
        ns = _time_ns(t_s)
        sec, nsec = divmod(ns + self._t0_ns, 1_000_000_000)
        text = ('{"timestamp":{"sec":%d,"nsec":%d},"frame_id":%s,"latitude":%s,'
                '"longitude":%s,"altitude":%s,"position_covariance":%s,'
                '"position_covariance_type":0}'
                % (sec, nsec, json.dumps(str(run)), float.__repr__(lat), float.__repr__(lon),
                   float.__repr__(alt), _ZERO_COVARIANCE_JSON))
        self._add(cid, ns, text)

    def write_status(self, run: str, status: str, t_s: float) -> None:
        """Log how ``run`` ended (or its state), at time ``t_s`` (s), on ``/uavguide/<run>/status``."""
        cid = self._run_cid(run, STATUS_CHANNEL, "uavguide.Status", lambda: _STATUS_SCHEMA)
        text = (self._run_prefix(run) + ',"t_s":' + _encode(float(t_s)) + ',"status":'
                + json.dumps(str(status)) + "}")
        self._add(cid, _time_ns(t_s), text)

    def write_path_geometry(self, run: str, path_points_ned, home_lat_lon_alt,
                            t_s: float = 0.0) -> None:
        """Log the planned path of ``run`` once: a ``foxglove.GeoJSON`` LineString per polyline
        on ``/uavguide/<run>/path_geojson`` (placed about ``home_lat_lon_alt`` = (lat_deg,
        lon_deg, alt_msl_m), WGS-84) and the scene entity ``path`` (line strips in the ENU
        ``map`` frame) on ``/uavguide/<run>/scene``, at time ``t_s`` (s).

        ``path_points_ned`` is one (N, 3) array of north/east/down points (m) or a list of
        them (:func:`uavguide.log.foxglove.path_polylines_ned` samples a mission's path);
        non-finite points are dropped and the whole is thinned to
        :data:`uavguide.log.foxglove.PATH_MAX_POINTS`.  Nothing is logged without two
        finite points."""
        from uavguide.log import foxglove as fx

        pts = path_points_ned
        if isinstance(pts, np.ndarray) and pts.ndim == 2:
            pts = [pts]
        try:
            polylines = fx.thin_polylines(list(pts))
            home = None if home_lat_lon_alt is None else tuple(float(v) for v in home_lat_lon_alt)
        except (TypeError, ValueError) as exc:
            raise LogError(f"{self.name}: write_path_geometry: {exc}") from None
        if home is not None and (len(home) != 3 or not all(math.isfinite(v) for v in home)):
            raise LogError(f"{self.name}: home_lat_lon_alt must be 3 finite numbers, got {home_lat_lon_alt!r}")
        if not polylines:
            return
        ns = _time_ns(t_s)
        if home is not None:          # no home point (a shape, not a place): the scene only
            cid = self._run_cid(run, PATH_GEOJSON_CHANNEL, fx.GEOJSON_SCHEMA_NAME, fx.geojson_schema)
            self._add(cid, ns, fx.geojson_text(polylines, home, f"planned path ({run})"))
        cid = self._run_cid(run, SCENE_CHANNEL, fx.SCENE_UPDATE_SCHEMA_NAME, fx.scene_update_schema)
        self._add(cid, ns, fx.scene_path_text(ns + self._t0_ns, polylines))

    def write_pose(self, run: str, t_s: float, north_m: float, east_m: float, down_m: float,
                   roll_rad: float, pitch_rad: float, yaw_rad: float) -> None:
        """Log the aircraft's pose at ``t_s`` (s) as a ``foxglove.FrameTransform`` from the
        ENU ``map`` frame to the FLU frame ``<run>/aircraft`` on ``/uavguide/<run>/transform``
        (NED position in m and Z-Y-X Euler angles in rad, as in the state; converted as
        :mod:`uavguide.log.foxglove` says).  The run's first pose also logs the aircraft
        model (scene entity ``aircraft``).  A pose with a non-finite value is skipped."""
        from uavguide.log import foxglove as fx

        frame = self._frames.get(run)
        if frame is None:
            if not isinstance(run, str):
                raise LogError(f"{self.name}: run name must be a string, got {run!r}")
            frame = json.dumps(fx.aircraft_frame(run))
        ns = _time_ns(t_s)
        try:
            text = fx.frame_transform_text(ns + self._t0_ns, frame, float(north_m), float(east_m),
                                           float(down_m), float(roll_rad), float(pitch_rad),
                                           float(yaw_rad))
        except (TypeError, ValueError) as exc:
            raise LogError(f"{self.name}: write_pose: {exc}") from None
        if text is None:
            return
        if run not in self._frames:
            cid = self._run_cid(run, SCENE_CHANNEL, fx.SCENE_UPDATE_SCHEMA_NAME, fx.scene_update_schema)
            self._add(cid, ns, fx.scene_aircraft_text(ns + self._t0_ns, run))
            self._frames[run] = frame
        cid = self._run_cid(run, TRANSFORM_CHANNEL, fx.FRAME_TRANSFORM_SCHEMA_NAME,
                            fx.frame_transform_schema)
        self._add(cid, ns, text)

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

def _guarded(method: str) -> Callable[..., None]:
    """A :class:`GuardedWriter` method that passes its arguments to the writer's ``method``."""

    def call(self: GuardedWriter, *args: Any, **kwargs: Any) -> None:
        self._guard(method, *args, **kwargs)

    call.__name__ = method
    call.__doc__ = f"The writer's ``{method}``, guarded (see :class:`GuardedWriter`)."
    return call


class GuardedWriter:
    """A :class:`McapFlightWriter` (or a :class:`uavguide.log.tlog.TlogWriter`: ``write``,
    ``write_us``) that never stops the caller: the first OSError (disk full,
    permission, a vanished disk) or LogError while writing is reported once through
    ``on_failure(reason)``, and from then on every write is dropped.  For a live loop, where
    guidance matters more than the log; ``failed`` holds the reason (None while healthy)."""

    def __init__(self, writer, on_failure: Callable[[str], None] | None = None):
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

    # the writers' methods, each guarded: McapFlightWriter's, and TlogWriter's write (packet,
    # unix_time_s) and write_us
    write_meta = _guarded("write_meta")
    write_row = _guarded("write_row")
    write_location = _guarded("write_location")
    write_status = _guarded("write_status")
    write_path_geometry = _guarded("write_path_geometry")
    write_pose = _guarded("write_pose")
    write = _guarded("write")
    write_us = _guarded("write_us")
    flush = _guarded("flush")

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

    Writes meta and path, then per run its planned path (GeoJSON and scene entity, at its
    first state: ``meta["geometry_ned_m"][run]`` for a 3-D law, else the path spec's curve),
    every channel's rows (merged by ``t_s``, each channel's own row order kept), a
    LocationFix per ``state`` row (NED around ``meta["home"] = {"lat_deg", "lon_deg",
    "alt_msl_m"}``; none if there is no home point), a transform every 1/:data:`POSE_RATE_HZ`
    s of state rows (the aircraft entity with the first) and finally the run's status at its
    last time.  Times count from ``meta["start_unix_ns"]`` (0 without).
    ``writer_options`` go to :class:`McapFlightWriter`.
    """
    _write_flight_log(flight, dest, None, **writer_options)


def _home_tuple(meta: Any) -> tuple[float, float, float] | None:
    home = meta.get("home") if isinstance(meta, dict) else None
    if home is None:
        return None
    return float(home["lat_deg"]), float(home["lon_deg"]), float(home["alt_msl_m"])


def _half_span_m(meta: Any) -> float:
    """Half side of the square an unbounded 2-D curve is traced in: as far as the flight
    could go (15 m/s for its duration), 300 m .. 5 km."""
    from uavguide.log.foxglove import UNBOUNDED_HALF_SPAN_M

    d = meta.get("duration_s") if isinstance(meta, dict) else None
    if isinstance(d, (int, float)) and not isinstance(d, bool) and math.isfinite(d) and d > 0:
        return min(5000.0, max(300.0, 15.0 * float(d)))
    return UNBOUNDED_HALF_SPAN_M


def _run_path(meta: Any, path_spec: Any, run: str, geometry: list | None,
              first_ne: tuple[float, float]) -> list[np.ndarray]:
    """The run's planned path to draw (NED polylines); [] when it cannot be drawn (the log
    goes on without the drawing)."""
    from uavguide.errors import UavguideError
    from uavguide.log.foxglove import path_polylines_ned

    if geometry is None and isinstance(meta, dict) and isinstance(meta.get("geometry_ned_m"), dict):
        by_run = meta["geometry_ned_m"]
        geometry = by_run.get(run) or next(iter(by_run.values()), None)
    try:
        return path_polylines_ned(path_spec, geometry, center_ne_m=first_ne, half_span_m=_half_span_m(meta))
    except (UavguideError, ValueError, TypeError, KeyError, ArithmeticError):
        return []


def _pose_bin(t_s: float) -> int:
    """Transforms are logged on the first state row of each 1/POSE_RATE_HZ s of t_s."""
    return math.floor(t_s * POSE_RATE_HZ + 1e-6)


_POSE_FIELDS = ("north_m", "east_m", "down_m", "roll_rad", "pitch_rad", "yaw_rad")


def _write_flight_log(flight: FlightLog, dest: PathOrStream, live: "LiveFlightLog | None",
                      **writer_options: Any) -> None:
    """:func:`write_flight_log`, taking a run's row texts from ``live`` (the same bytes,
    encoded while flying) when it kept them all, one per row of every channel."""
    from uavguide.geometry.geodesy import ned_to_geodetic

    home = flight.meta.get("home")
    home3 = _home_tuple(flight.meta)
    with McapFlightWriter(dest, **writer_options) as w:
        w.write_meta(flight.meta, flight.path)
        for run in flight.runs:
            names = list(run.channels)
            streams = []
            rows_by_channel = []
            texts = live.row_texts(run.name) if live is not None else None
            if texts is not None and (list(texts) != names or any(
                    texts[ch][0] != tuple(cols) or any(len(texts[ch][1]) != len(c)
                                                       for c in cols.values())
                    for ch, cols in run.channels.items())):
                texts = None             # not the same rows (an interrupt between two): encode
            for ci, ch in enumerate(names):
                cols = run.channels[ch]
                keys = list(cols)
                if "t_s" not in cols:
                    raise LogError(f"{w.name}: run {run.name!r} channel {ch!r} has no t_s column")
                if texts is not None:    # the rows are encoded already: their times only
                    keys = ["t_s"]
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
            pose = None
            if state_ci >= 0 and all(f in run.channels["state"] for f in _POSE_FIELDS):
                st = run.channels["state"]
                pose = [np.asarray(st[f], float).tolist() for f in _POSE_FIELDS]
                if pose[0]:               # the path, drawn from the run's first state
                    t_first = float(np.asarray(st["t_s"], float)[0])
                    polylines = _run_path(flight.meta, flight.path, run.name, None, (pose[0][0], pose[1][0]))
                    if polylines and math.isfinite(t_first) and t_first >= 0.0:
                        w.write_path_geometry(run.name, polylines, home3, t_first)
            pose_bin = -1
            t_last = 0.0
            if texts is not None:
                by_ci = [texts[ch][1] for ch in names]
                cids: list[int | None] = [w._row_cids.get((run.name, ch)) for ch in names]
            for t, ci, i in heapq.merge(*streams):
                if texts is not None:
                    cid = cids[ci]
                    if cid is None:          # registered in the same order as write_row does
                        cid = cids[ci] = w._register_row_channel(run.name, names[ci])
                    w._add_bytes(cid, _time_ns(t), by_ci[ci][i])
                else:
                    keys, lists = rows_by_channel[ci]
                    w.write_row(run.name, names[ci], {k: col[i] for k, col in zip(keys, lists)})
                if ci == state_ci:
                    if geo is not None:
                        w.write_location(run.name, t, geo[0][i], geo[1][i], geo[2][i])
                    if pose is not None and _pose_bin(t) > pose_bin:
                        pose_bin = _pose_bin(t)
                        w.write_pose(run.name, t, *(col[i] for col in pose))
                if t > t_last:
                    t_last = t
            w.write_status(run.name, run.status, t_last)

# --------------------------------------------------------------------------- live logs

_MESSAGE_HEAD = struct.Struct("<BQHIQQ")     # opcode, record length, channel, sequence, 2 times
_MESSAGE_FIXED_LEN = 2 + 4 + 8 + 8
_MESSAGE_INDEX_HEAD = struct.Struct("<BQHI")  # opcode, record length, channel, entries' byte length
_NO_TIME = 2 ** 64 - 1
_LOCATION_TEMPLATE = ('{"timestamp":{"sec":%d,"nsec":%d},"frame_id":%s,"latitude":%r,'
                      '"longitude":%r,"altitude":%r,"position_covariance":'
                      + _ZERO_COVARIANCE_JSON + ',"position_covariance_type":0}')


def _live_compressor() -> tuple[str, Callable[[bytes], bytes]]:
    """The live log's chunk compression: lz4 (fast) when installed, else zstd level 1."""
    global _LIVE_COMPRESSOR
    if _LIVE_COMPRESSOR is None:
        try:
            import lz4.frame

            _LIVE_COMPRESSOR = ("lz4", lz4.frame.compress)
        except ImportError:
            import zstandard

            _LIVE_COMPRESSOR = ("zstd", zstandard.ZstdCompressor(level=1).compress)
    return _LIVE_COMPRESSOR


_LIVE_COMPRESSOR: tuple[str, Callable[[bytes], bytes]] | None = None


_BOOL_TEXT = {True: "true", False: "false"}


def _float_texts(col: tuple, n: int):
    """JSON texts of one float column of a batch (``n`` values), as :func:`_encode` writes
    each value read back from a float64 array: NaN/None -> null, +/-inf -> +/-1e999, other
    types through ``float()``.

    The cost of a live log is Python's shortest round-trip ``repr`` of each float (about a
    microsecond apiece), so a column is formatted in one C-level ``map`` and a column
    constant over the batch (the wind of a steady-wind flight, a held airspeed command) is
    formatted once.  A constant zero is formatted once only when every value has the same
    sign (``-0.0 == 0.0`` but their texts differ)."""
    if set(map(type, col)) == {float}:
        total = sum(col)
        if total - total == 0.0:                   # all finite (a NaN or inf makes it NaN)
            c0 = col[0]
            if col.count(c0) == n and (c0 != 0.0 or abs(sum(map(math.copysign, repeat(1.0, n), col))) == n):
                return repeat(float.__repr__(c0), n)
            return list(map(float.__repr__, col))
    nan = math.nan
    return [_encode(nan if v is None else float(v)) for v in col]


def _bool_texts(col: tuple, n: int):
    """JSON texts of one boolean column of a batch (``bool(v)`` of each value)."""
    if set(map(type, col)) == {bool}:
        trues = col.count(True)
        if trues == n or trues == 0:
            return repeat("true" if trues else "false", n)
        return list(map(_BOOL_TEXT.__getitem__, col))
    return ["true" if v else "false" for v in col]


class _LiveChannel:
    """One channel of a live run: its MCAP channel id and its row encoder.

    A row's text is exactly what :meth:`McapFlightWriter.write_row` writes for the same row
    read back from the run's arrays (non-boolean fields as float64, None as NaN, boolean
    fields as bool), so the two logs hold the same rows byte for byte.  Rows are encoded a
    batch at a time, a column at a time (:meth:`encode_rows`)."""

    __slots__ = ("cid", "name", "fields", "t_index", "bools", "frags", "texts", "n_rows")

    def __init__(self, cid: int, run: str, name: str, fields: tuple[str, ...]):
        self.cid = cid
        self.name = name
        self.fields = fields
        self.t_index = fields.index("t_s")
        self.bools = tuple(f in BOOL_FIELDS for f in fields)
        # the text before each value: '{"run":"<run>","<first field>":', then ',"<field>":'
        frags = ["," + json.dumps(f) + ":" for f in fields]
        frags[0] = '{"run":' + json.dumps(run) + frags[0]
        self.frags = tuple(frags)
        self.texts: list[bytes] | None = []   # every row's text so far (None: not kept)
        self.n_rows = 0                        # rows encoded so far

    def encode_rows(self, rows: tuple, t_shared: tuple | None = None) -> tuple[list[str], tuple]:
        """(row texts, t_s column) of a batch of rows (tuples in the order of ``fields``).

        ``t_shared`` = (t_s column, its texts) of another channel of the same steps: when
        this channel's t_s values are the very same objects (the runner passes one t_s to
        the state, diagnostics and extra rows of a step), its texts are reused."""
        n = len(rows)
        width = len(self.fields)
        if set(map(len, rows)) != {width}:
            bad = next(len(r) for r in rows if len(r) != width)
            raise LogError(f"channel {self.name!r}: a row of {bad} values for {width} fields")
        cols = list(zip(*rows))
        pieces: list = []
        for fi, (frag, col, is_bool) in enumerate(zip(self.frags, cols, self.bools)):
            pieces.append(repeat(frag, n))
            if fi == self.t_index and t_shared is not None and all(map(operator.is_, col, t_shared[0])):
                pieces.append(t_shared[1])
            elif is_bool:
                pieces.append(_bool_texts(col, n))
            else:
                texts = _float_texts(col, n)
                if fi == self.t_index and not isinstance(texts, list):
                    texts = list(texts)             # a reusable sequence for t_shared
                pieces.append(texts)
        pieces.append(repeat("}", n))
        return list(map("".join, zip(*pieces))), (cols[self.t_index], pieces[2 * self.t_index + 1])


class LiveFlightLog:
    """The log of a flight in progress, streamed to ``path`` so that a flight killed with
    kill -9 (or a power loss) still leaves a log that :func:`read_flight_log` reads with
    ``recover=True`` up to its last complete chunk, and finished in place when the flight
    ends (:meth:`finish`).

    A sink for :func:`uavguide.sim.runner.fly_mission` (``log_sink=``): ``begin(meta,
    path_spec)`` once, then per run ``begin_run(run, channels, geometry_ned_m)`` (channel
    name -> field names, each with ``t_s``; the 3-D law's path polylines, or None),
    ``add_step(rows)`` per guidance step (one row tuple per
    channel, in that order) and ``end_run(status, t_s)``; :meth:`close` at the end.  Every
    ``flush_interval_s`` of wall-clock time (default 0.5 s; sooner when the simulation makes
    steps faster than they are encoded) the steps so far are written as one CRC-checked MCAP
    chunk (lz4, or zstd level 1 without lz4), followed by its message indexes, and the file
    is flushed to the OS; with ``fsync`` (default) a helper thread then fsyncs it, so the
    flight does not wait for the disk.  Messages are those of :func:`write_flight_log` (meta
    and path, each channel's rows, a LocationFix per ``state`` row, the aircraft's transforms
    and scene, the drawn path, the run's status), a chunk holding whole steps (a channel's
    messages in order, the channels one after the other); times count from
    ``meta["start_unix_ns"]`` (0 without).

    The file is created on the first step (nothing flown: no file).  Until :meth:`finish` it
    has no footer: it is a cut log by design.  :meth:`finish` appends the flight's final meta
    (the meta gains keys after ``begin``: the summary's warnings, the runs' pitch offsets),
    the summary section (schemas, channels, statistics, chunk indexes) and the footer, so
    the file becomes a complete, indexed MCAP without being written again.  A failing disk
    is reported once through ``on_failure(reason)`` and logging stops; the flight is never
    stopped by it (the caller then writes the complete log whole: :func:`replace_flight_log`).

    The row texts are kept (up to ``keep_texts_bytes`` in all) so that
    :func:`replace_flight_log` (the fallback when the live log cannot be finished) writes the
    complete log without encoding the rows again.
    """

    def __init__(self, path: Union[str, "os.PathLike[str]"], *, flush_interval_s: float = 0.5,
                 fsync: bool = True, on_failure: Callable[[str], None] | None = None,
                 keep_texts_bytes: int = 512 * 1024 * 1024):
        self.path = os.fspath(path)
        self.keep_texts_bytes = int(keep_texts_bytes)
        self._kept_bytes = 0
        self._runs: dict[str, list[_LiveChannel]] = {}
        self.flush_interval_s = float(flush_interval_s)
        self.fsync = fsync
        self.on_failure = on_failure
        self.failed: str | None = None
        self._file: IO[bytes] | None = None
        self._file_id: tuple[int, int] | None = None   # (st_dev, st_ino) of the file written
        self._pos = 0                          # bytes written to the file so far
        self._head: list[bytes] = []          # records not yet on disk, outside chunks
        self._pending: list[tuple] = []        # steps not yet on disk
        self._meta: tuple[str, str] | None = None
        self._schema_ids: dict[str, int] = {}
        self._schemas: list = []               # the Schema records, for the summary
        self._channel_ids: dict[str, int] = {}
        self._channel_records: list = []       # the Channel records, for the summary
        self._sequence: dict[int, int] = {}    # channel id -> messages so far
        self._chunk_indexes: list = []         # a ChunkIndex record per chunk on disk
        self._statuses: dict[str, str] = {}    # run -> the status logged by end_run
        self._run: str | None = None
        self._channels: list[_LiveChannel] = []
        self._state_index = -1
        self._home: tuple[float, float, float] | None = None
        self._t0_ns = 0                        # the flight's UTC start (meta start_unix_ns)
        self._meta_obj: Any = None
        self._path_spec: Any = None
        self._geometry: list | None = None     # the run's 3-D path polylines, if any
        self._path_done = True                 # the run's path drawn (or not drawable)
        self._pose_bin = -1                    # the last transform's 1/POSE_RATE_HZ bin
        self._aircraft_done = False            # the run's aircraft entity written
        self._extra_chunks: list[bytes] = []   # encoded message records of the chunk to come
        self._next_flush = 0.0
        self._max_pending = 1024               # steps per batch, then measured
        self._unwritten_steps = 0              # steps encoded since the last chunk (encode_ahead's too)
        self._closed = False
        self._torn = False                     # an interrupt landed inside a write
        self._finished = False
        self._t_lo, self._t_hi = _NO_TIME, 0      # log times of the chunk in progress
        self._sync_thread: threading.Thread | None = None
        self._sync_stop = False
        self._sync_error: OSError | None = None

    # ---- records
    def _schema_id(self, name: str, schema: dict[str, Any]) -> int:
        from mcap.data_stream import RecordBuilder
        from mcap.records import Schema

        sid = self._schema_ids.get(name)
        if sid is None:
            sid = self._schema_ids[name] = len(self._schema_ids) + 1
            record = Schema(id=sid, name=name, encoding=SCHEMA_ENCODING, data=_schema_bytes(schema))
            b = RecordBuilder()
            record.write(b)
            self._head.append(b.end())
            self._schemas.append(record)
        return sid

    def _channel_id(self, topic: str, schema_name: str, schema: dict[str, Any],
                    metadata: dict[str, str] | None = None) -> int:
        from mcap.data_stream import RecordBuilder
        from mcap.records import Channel

        cid = self._channel_ids.get(topic)
        if cid is None:
            sid = self._schema_id(schema_name, schema)
            cid = self._channel_ids[topic] = len(self._channel_ids)
            self._sequence[cid] = 0
            record = Channel(id=cid, schema_id=sid, topic=topic, message_encoding=MESSAGE_ENCODING,
                             metadata=metadata or {})
            b = RecordBuilder()
            record.write(b)
            self._head.append(b.end())
            self._channel_records.append(record)
        return cid

    def _message(self, cid: int, time_ns: int, data: bytes) -> bytes:
        """A message record at ``time_ns`` after the start (ns of t_s)."""
        time_ns += self._t0_ns
        if time_ns < self._t_lo:
            self._t_lo = time_ns
        if time_ns > self._t_hi:
            self._t_hi = time_ns
        seq = self._sequence[cid]
        self._sequence[cid] = seq + 1
        return _MESSAGE_HEAD.pack(0x05, _MESSAGE_FIXED_LEN + len(data), cid, seq, time_ns,
                                  time_ns) + data

    # ---- guarded operations
    def _fail(self, what: str, exc: BaseException) -> None:
        self.failed = f"{self.path}: {what} failed: {type(exc).__name__}: {exc}"
        self._drop_texts()
        self._pending.clear()
        self._head.clear()
        self._extra_chunks.clear()
        if self.on_failure is not None:
            self.on_failure(self.failed)

    def begin(self, meta: dict[str, Any], path_spec: dict[str, Any]) -> None:
        """The mission's meta and path spec: the log's first messages."""
        self._meta = (_encode(meta), _encode(path_spec))    # as they are now
        self._meta_obj, self._path_spec = meta, path_spec
        self._home = _home_tuple(meta)
        try:
            self._t0_ns = _meta_start_ns(meta) or 0
        except LogError as exc:        # the log never stops the flight
            self._fail("begin", exc)

    def begin_run(self, run: str, channels: dict[str, tuple[str, ...]],
                  geometry_ned_m: list | None = None) -> None:
        """A run starts; ``channels`` are the row layouts of :meth:`add_step`, in order;
        ``geometry_ned_m`` the polylines of a 3-D law's path (None: the 2-D path spec's curve)."""
        if self.failed is not None:
            return
        try:
            self._flush()
            self._run = run
            self._channels = []
            for ch, fields in channels.items():
                if not _CHANNEL_NAME_RE.match(ch) or ch in _RESERVED_CHANNELS:
                    raise LogError(f"bad channel name {ch!r}")
                name, schema = _row_schema(ch)
                cid = self._channel_id(run_topic(run, ch), name, schema)
                self._channels.append(_LiveChannel(cid, run, ch, tuple(fields)))
            self._runs[run] = self._channels
            self._state_index = list(channels).index("state") if "state" in channels else -1
            self._geometry = geometry_ned_m
            self._path_done = self._state_index < 0
            self._pose_bin = -1
            self._aircraft_done = False
        except Exception as exc:       # the log never stops the flight
            self._fail("begin_run", exc)
        except BaseException:          # Ctrl-C inside: the file may be half-written
            self._torn = True
            raise

    def add_step(self, rows: tuple) -> None:
        """One guidance step: a row tuple per channel of :meth:`begin_run`."""
        if self.failed is None:
            pending = self._pending
            pending.append(rows)
            if len(pending) >= self._max_pending or time.perf_counter() >= self._next_flush:
                self.flush()

    def end_run(self, status: str, t_s: float) -> None:
        """How the run ended, at time ``t_s``; written at once (with the steps before it)."""
        if self.failed is not None or self._run is None:
            return
        try:
            self._encode_pending()
            cid = self._channel_id(run_topic(self._run, STATUS_CHANNEL), "uavguide.Status", _STATUS_SCHEMA)
            text = ('{"run":' + json.dumps(self._run) + ',"t_s":' + _encode(float(t_s))
                    + ',"status":' + json.dumps(str(status)) + "}")
            self._extra_chunks.append(self._message(cid, _time_ns(t_s), text.encode()))
            self._statuses[self._run] = str(status)
            self._run = None
        except Exception as exc:       # the log never stops the flight
            self._fail("end_run", exc)
            return
        except BaseException:
            self._torn = True
            raise
        self.flush()

    def flush(self) -> None:
        """Write the steps so far as a chunk, flush the file (and fsync it)."""
        if self.failed is not None or self._closed:
            return
        # the next flush is due an interval after this one started, or sooner when a fast
        # simulation makes steps faster than they are encoded: a batch is then kept to what
        # encodes in half an interval, so that the disk never lags by much more than one
        start = time.perf_counter()
        self._next_flush = start + self.flush_interval_s
        n = len(self._pending) + self._unwritten_steps      # the steps this chunk writes
        try:
            self._flush()
        except Exception as exc:       # the log never stops the flight
            self._fail("flush", exc)
        except BaseException:          # Ctrl-C (or SIGTERM) inside a write: not finishable
            self._torn = True
            raise
        if n >= 64:
            per_step = (time.perf_counter() - start) / n
            self._max_pending = max(64, int(0.5 * self.flush_interval_s / per_step))

    def encode_ahead(self, min_steps: int = 1) -> None:
        """Encode the steps received so far (when there are at least ``min_steps``) without
        writing them: the next :meth:`flush` writes them in its chunk, as if it had encoded
        them itself.  For a writer with nothing else to do (the forked writer of
        :mod:`uavguide.log.live_process` between batches), so that the encoding keeps up with
        the flight instead of waiting for the flush interval."""
        if self.failed is not None or self._closed or len(self._pending) < min_steps:
            return
        try:
            self._encode_pending()
        except Exception as exc:       # the log never stops the flight
            self._fail("encode", exc)
        except BaseException:
            self._torn = True
            raise

    def close(self) -> None:
        """Write what is pending and close the file (still without a footer: :meth:`finish`
        may follow)."""
        if self._closed:
            return
        self.flush()
        self._closed = True
        self._stop_sync()
        if self._file is not None:
            try:
                if self.fsync and self.failed is None:
                    os.fsync(self._file.fileno())
                self._file.close()
            except OSError as exc:
                if self.failed is None:
                    self._fail("close", exc)

    def _drop_texts(self) -> None:
        for chans in self._runs.values():
            for ch in chans:
                ch.texts = None

    def row_texts(self, run: str) -> dict[str, tuple[tuple[str, ...], list[bytes]]] | None:
        """The encoded rows of ``run`` so far: channel -> (fields, row texts); None if they
        were not all kept (or the log failed)."""
        chans = self._runs.get(run)
        if self.failed is not None or not chans or any(ch.texts is None for ch in chans):
            return None
        return {ch.name: (ch.fields, cast("list[bytes]", ch.texts)) for ch in chans}   # (all kept: checked)

    # ---- the end of the flight
    def finishable(self, flight: FlightLog) -> str | None:
        """Why this live log cannot be finished as the complete log of ``flight`` (None: it
        can): it failed, an interrupt landed inside a write, or it does not hold exactly
        ``flight``'s runs (names, order, statuses), channels, fields and row counts."""
        if self.failed is not None:
            return self.failed
        if self._torn:
            return "an interrupt landed inside a write"
        if self._finished:
            return "already finished"
        if self._file is None:
            return "nothing was written"
        if META_TOPIC not in self._channel_ids:
            return "no meta was logged (begin was not called)"
        if self._pending or self._run is not None:
            return "a run is still open"
        if list(self._runs) != [r.name for r in flight.runs]:
            return f"runs {list(self._runs)} logged, the flight has {[r.name for r in flight.runs]}"
        for run in flight.runs:
            if self._statuses.get(run.name) != run.status:
                return f"run {run.name!r}: status {self._statuses.get(run.name)!r} logged, {run.status!r} flown"
            chans = self._runs[run.name]
            if [ch.name for ch in chans] != list(run.channels):
                return f"run {run.name!r}: channels {[ch.name for ch in chans]} logged, {list(run.channels)} flown"
            for ch in chans:
                cols = run.channels[ch.name]
                if ch.fields != tuple(cols) or any(len(c) != ch.n_rows for c in cols.values()):
                    return f"run {run.name!r} channel {ch.name!r}: not the rows logged"
        return None

    def finish(self, flight: FlightLog) -> bool:
        """Finish the live log in place as the complete log of ``flight`` (the FlightLog the
        flight returned, with its final meta): after :meth:`close` (or instead of it).

        Appends a chunk holding the final meta (and the path spec, if it changed), at the
        log's last time, then the data end, the summary section (schemas, channels,
        statistics, chunk indexes, summary offsets) and the footer, and fsyncs.  The
        messages before stay as they were flushed, so a kill during the finish still leaves a
        log that ``recover=True`` reads.  :func:`read_flight_log` then reads the same
        FlightLog as from ``write_flight_log(flight)``: a reader takes the last meta.

        Returns False, and changes nothing, when the log cannot be finished
        (:meth:`finishable` says why; the caller writes the complete log whole with
        :func:`replace_flight_log`), and on a disk error (reported through ``on_failure``)."""
        if self.finishable(flight) is not None:
            return False
        try:
            meta_text = _encode(flight.meta).encode()
            path_text = _encode(flight.path)
        except LogError:
            return False               # the caller's whole write says what is wrong
        try:
            self.close()               # the rows so far on disk, the fsync thread stopped
            if self.failed is not None:
                return False
            with open(self.path, "r+b") as f:
                st = os.fstat(f.fileno())
                if (st.st_dev, st.st_ino) != self._file_id or st.st_size != self._pos:
                    return False       # not the file this log wrote (replaced, cut, appended to)
                f.seek(self._pos)
                t_end = max((ci.message_end_time for ci in self._chunk_indexes), default=self._t0_ns)
                self._t_lo = self._t_hi = t_end
                t_rel = t_end - self._t0_ns
                self._extra_chunks.append(self._message(self._channel_ids[META_TOPIC], t_rel, meta_text))
                if self._meta is not None and path_text != self._meta[1]:
                    self._extra_chunks.append(self._message(self._channel_ids[PATH_TOPIC], t_rel,
                                                            path_text.encode()))
                data = self._chunk_bytes()
                data += self._summary_bytes(self._pos + len(data))
                f.write(data)
                f.flush()
                if self.fsync:
                    os.fsync(f.fileno())
            self._pos += len(data)
        except Exception as exc:       # a disk error: reported, and the caller writes the log whole
            self._fail("finish", exc)
            return False
        self._finished = True
        return True

    def _summary_bytes(self, start: int) -> bytes:
        """DataEnd, the summary section and the footer (with the closing magic) of a file
        whose data section ends at byte ``start``."""
        from mcap.data_stream import RecordBuilder
        from mcap.opcode import Opcode
        from mcap.records import DataEnd, Footer, Statistics, SummaryOffset

        b = RecordBuilder()
        DataEnd(data_section_crc=0).write(b)          # 0: no data-section CRC (as mcap's Writer)
        head = b.end()
        summary_start = start + len(head)
        b = RecordBuilder()
        offsets = []
        indexes = self._chunk_indexes
        counts = {cid: n for cid, n in self._sequence.items() if n}
        stats = Statistics(
            message_count=sum(counts.values()), schema_count=len(self._schemas),
            channel_count=len(self._channel_records), attachment_count=0, metadata_count=0,
            chunk_count=len(indexes),
            message_start_time=min((ci.message_start_time for ci in indexes), default=0),
            message_end_time=max((ci.message_end_time for ci in indexes), default=0),
            channel_message_counts=counts)
        for opcode, records in ((Opcode.SCHEMA, self._schemas), (Opcode.CHANNEL, self._channel_records),
                                (Opcode.STATISTICS, [stats]), (Opcode.CHUNK_INDEX, indexes)):
            group_start = b.count
            for r in records:
                r.write(b)
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + group_start,
                                         group_length=b.count - group_start))
        summary_offset_start = summary_start + b.count
        for o in offsets:
            o.write(b)
        summary = b.end()
        # the footer's CRC covers the summary and the footer's fields before it
        crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 8 + 8 + 4, summary_start, summary_offset_start),
                         zlib.crc32(summary))
        b = RecordBuilder()
        Footer(summary_start=summary_start, summary_offset_start=summary_offset_start, summary_crc=crc).write(b)
        return head + summary + b.end() + _MCAP_MAGIC

    # ---- the work
    def _open(self) -> None:
        from mcap.data_stream import RecordBuilder
        from mcap.records import Header

        from uavguide import __version__

        try:
            self._file = open(self.path, "wb")
        except OSError as exc:
            raise LogError(f"cannot open for writing: {exc}") from None
        st = os.fstat(self._file.fileno())
        self._file_id = (st.st_dev, st.st_ino)
        b = RecordBuilder()
        Header(profile="", library=f"uavguide {__version__}").write(b)
        first_bytes = _MCAP_MAGIC + b.end()
        self._file.write(first_bytes)
        self._pos = len(first_bytes)
        if self._meta is not None:
            meta_text, path_text = self._meta
            cid = self._channel_id(META_TOPIC, "uavguide.Meta", _META_SCHEMA,
                                   {"uavguide_log_version": LOG_FORMAT_VERSION})
            first = [self._message(cid, 0, meta_text.encode())]
            cid = self._channel_id(PATH_TOPIC, "uavguide.PathSpec", _PATH_SCHEMA)
            first.append(self._message(cid, 0, path_text.encode()))
            self._extra_chunks[:0] = first

    def _encode_pending(self) -> None:
        """Steps -> encoded messages (in ``_extra_chunks``), state rows with their fix and
        (every 1/POSE_RATE_HZ s) their transform; the run's path with its first state.

        The rows are encoded a channel and a column at a time (:meth:`_LiveChannel.encode_rows`),
        and laid out a channel at a time: the batch's state rows, their fixes and transforms,
        then each other channel's rows.  A chunk holds whole steps, each channel's rows in
        order; readers that want log-time order across channels sort (the message indexes)."""
        steps, self._pending = self._pending, []
        if not steps:
            return
        self._unwritten_steps += len(steps)
        if self._file is None:
            self._open()
        chans = self._channels
        si = self._state_index
        n = len(steps)
        pose_idx = None
        if si >= 0:
            fi = chans[si].fields
            if all(f in fi for f in _POSE_FIELDS):
                pose_idx = tuple(fi.index(f) for f in _POSE_FIELDS)
        if pose_idx is not None and not self._path_done:
            self._path_done = True
            self._encode_path(steps[0][si], chans[si].t_index, pose_idx)
        # every channel's rows as texts and its t_s as log times (ns since the start)
        by_channel = list(zip(*steps))
        if len(by_channel) != len(chans):
            raise LogError(f"a step of {len(by_channel)} rows for {len(chans)} channels")
        texts: list[list[str]] = []
        times: list[list[int]] = []
        shared = None                     # (t_s column, its texts, its log times) of channel 0
        t0 = self._t0_ns
        scale = (1e9).__rmul__            # t_s * 1e9, as _time_ns
        for ch, rows in zip(chans, by_channel):
            row_texts, (t_col, t_texts) = ch.encode_rows(rows, shared[:2] if shared else None)
            if shared is not None and t_texts is shared[1]:
                ns = shared[2]
            else:
                ns = list(map(round, map(scale, t_col)))
                if min(ns) < 0:
                    raise LogError(f"t_s must be >= 0, got {t_col[ns.index(min(ns))]!r}")
                if t0:
                    ns = list(map(t0.__add__, ns))
                if shared is None:
                    shared = (t_col, t_texts, ns)
            self._t_lo = min(self._t_lo, min(ns))
            self._t_hi = max(self._t_hi, max(ns))
            texts.append(row_texts)
            times.append(ns)
        keep = self._kept_bytes < self.keep_texts_bytes and all(c.texts is not None for c in chans)
        if not keep:
            self._drop_texts()
        # the records, a channel at a time (a message record per row, as _message builds it);
        # the state rows are followed by their fixes, the aircraft entity and the transforms
        for ci, ch in enumerate(chans):
            data = [t.encode() for t in texts[ci]]
            if keep:
                cast("list[bytes]", ch.texts).extend(data)          # (keep: every channel's texts are kept)
                self._kept_bytes += sum(map(len, data))
            ch.n_rows += n
            self._add_records(ch.cid, times[ci], data)
            if ci == si and pose_idx is not None:
                self._encode_state_extras(by_channel[si], times[si], chans[si].t_index, pose_idx)

    def _add_records(self, cid: int, times_ns: list[int], data: list[bytes]) -> None:
        """Message records of channel ``cid`` (absolute log times in ns, payloads) appended
        to the chunk to come, sequence numbers following on; one C-level ``map`` each."""
        n = len(data)
        seq = self._sequence[cid]
        self._sequence[cid] = seq + n
        heads = map(_MESSAGE_HEAD.pack, repeat(0x05, n), map(_MESSAGE_FIXED_LEN.__add__, map(len, data)),
                    repeat(cid, n), range(seq, seq + n), times_ns, times_ns)
        self._extra_chunks.extend(map(bytes.__add__, heads, data))

    def _encode_state_extras(self, rows: tuple, times_ns: list[int], t_index: int,
                             pose_idx: tuple[int, ...]) -> None:
        """The Foxglove messages of a batch of state rows: a LocationFix per row (with a home
        point and finite coordinates), the aircraft entity with the run's first transform, and
        a transform on the first row of each 1/POSE_RATE_HZ s."""
        from uavguide.log import foxglove as fx

        run = cast(str, self._run)              # (called inside a run)

        i_n, i_e, i_d, i_r, i_p, i_y = pose_idx
        if self._home is not None:
            from uavguide.geometry.geodesy import ned_to_geodetic

            lat, lon, alt = ned_to_geodetic([r[i_n] for r in rows], [r[i_e] for r in rows],
                                            [r[i_d] for r in rows], *self._home)
            cid = self._channel_id(run_topic(run, LOCATION_CHANNEL), LOCATION_SCHEMA_NAME,
                                   _location_schema())
            frame = json.dumps(str(run))
            isfinite = math.isfinite
            fix_ns, fix_data = [], []
            for ns, la, lg, al in zip(times_ns, np.atleast_1d(lat).tolist(), np.atleast_1d(lon).tolist(),
                                      np.atleast_1d(alt).tolist()):
                if isfinite(la) and isfinite(lg) and isfinite(al):
                    sec, nsec = divmod(ns, 1_000_000_000)
                    fix_ns.append(ns)
                    fix_data.append((_LOCATION_TEMPLATE % (sec, nsec, frame, la, lg, al)).encode())
            self._add_records(cid, fix_ns, fix_data)
        tf_cid = self._channel_id(run_topic(run, TRANSFORM_CHANNEL), fx.FRAME_TRANSFORM_SCHEMA_NAME,
                                  fx.frame_transform_schema())
        tf_frame = json.dumps(fx.aircraft_frame(run))
        tf_text = fx.frame_transform_text
        pose_bin = self._pose_bin
        floor, rate = math.floor, POSE_RATE_HZ
        tf_ns, tf_data = [], []
        for row, ns in zip(rows, times_ns):
            b = floor(row[t_index] * rate + 1e-6)
            if b <= pose_bin:
                continue
            pose_bin = b
            text = tf_text(ns, tf_frame, float(row[i_n]), float(row[i_e]), float(row[i_d]),
                           float(row[i_r]), float(row[i_p]), float(row[i_y]))
            if text is None:
                continue
            if not self._aircraft_done:
                self._aircraft_done = True
                sc_cid = self._channel_id(run_topic(run, SCENE_CHANNEL), fx.SCENE_UPDATE_SCHEMA_NAME,
                                          fx.scene_update_schema())
                self._add_records(sc_cid, [ns], [fx.scene_aircraft_text(ns, run).encode()])
            tf_ns.append(ns)
            tf_data.append(text.encode())
        self._add_records(tf_cid, tf_ns, tf_data)
        self._pose_bin = pose_bin

    def _encode_path(self, state_row, t_index: int, pose_idx: tuple[int, ...]) -> None:
        """The run's path (GeoJSON and scene entity), drawn from its first state."""
        from uavguide.log import foxglove as fx

        run = cast(str, self._run)              # (called inside a run)

        t_s = float(state_row[t_index])
        if not (math.isfinite(t_s) and t_s >= 0.0):
            return
        polylines = _run_path(self._meta_obj, self._path_spec, run, self._geometry,
                              (float(state_row[pose_idx[0]]), float(state_row[pose_idx[1]])))
        if not polylines:
            return
        ns = _time_ns(t_s)
        if self._home is not None:
            cid = self._channel_id(run_topic(run, PATH_GEOJSON_CHANNEL), fx.GEOJSON_SCHEMA_NAME,
                                   fx.geojson_schema())
            text = fx.geojson_text(polylines, self._home, f"planned path ({run})")
            self._extra_chunks.append(self._message(cid, ns, text.encode()))
        cid = self._channel_id(run_topic(run, SCENE_CHANNEL), fx.SCENE_UPDATE_SCHEMA_NAME,
                               fx.scene_update_schema())
        text = fx.scene_path_text(ns + self._t0_ns, polylines)
        self._extra_chunks.append(self._message(cid, ns, text.encode()))

    def _chunk_bytes(self) -> bytes:
        """The records not on disk yet, to be written at byte ``self._pos``: schemas and
        channels, then the pending messages as one chunk followed by its message indexes
        (its chunk index is kept for the summary)."""
        from mcap.data_stream import RecordBuilder
        from mcap.records import Chunk, ChunkIndex

        head = b"".join(self._head)
        self._head = []
        records_list, self._extra_chunks = self._extra_chunks, []
        if not records_list:
            return head
        records = b"".join(records_list)
        name, compress = _live_compressor()
        compressed = compress(records)
        b = RecordBuilder()
        Chunk(message_start_time=self._t_lo, message_end_time=self._t_hi,
              uncompressed_size=len(records), uncompressed_crc=zlib.crc32(records),
              compression=name, data=compressed).write(b)
        chunk = b.end()
        chunk_start = self._pos + len(head)
        # a message index per channel: (log time, offset in the chunk's records) per message,
        # which readers that seek (Foxglove) use to find the chunk's messages; the channel and
        # log time are read back from the records' headers (bytes 9-10 and 15-22), vectorised
        count = len(records_list)
        offsets = np.zeros(count, dtype=np.int64)
        np.cumsum(np.fromiter(map(len, records_list[:-1]), dtype=np.int64, count=count - 1), out=offsets[1:])
        raw = np.frombuffer(records, dtype=np.uint8)
        cids = raw[offsets + 9].astype(np.int64) | (raw[offsets + 10].astype(np.int64) << 8)
        log_times = raw[(offsets + 15)[:, None] + np.arange(8)].view("<u8").ravel()
        order = np.argsort(cids, kind="stable")          # by channel, each in record order
        groups = np.split(order, np.flatnonzero(np.diff(cids[order])) + 1)
        index_records = []
        index_offsets = {}
        pos = chunk_start + len(chunk)
        for g in groups:
            entries = np.empty((len(g), 2), dtype="<u8")
            entries[:, 0] = log_times[g]
            entries[:, 1] = offsets[g]
            body = entries.tobytes()
            cid = int(cids[g[0]])
            rec = _MESSAGE_INDEX_HEAD.pack(0x07, 2 + 4 + len(body), cid, len(body)) + body
            index_offsets[cid] = pos
            pos += len(rec)
            index_records.append(rec)
        indexes = b"".join(index_records)
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=self._t_lo, message_end_time=self._t_hi, chunk_start_offset=chunk_start,
            chunk_length=len(chunk), message_index_offsets=index_offsets, message_index_length=len(indexes),
            compression=name, compressed_size=len(compressed), uncompressed_size=len(records)))
        self._t_lo, self._t_hi = _NO_TIME, 0
        return head + chunk + indexes

    def _flush(self) -> None:
        self._encode_pending()
        if self._file is None:
            return
        if self._sync_error is not None:
            raise self._sync_error
        data = self._chunk_bytes()
        self._unwritten_steps = 0
        if data:
            self._file.write(data)
            self._pos += len(data)
            self._file.flush()
            if self.fsync:
                self._request_sync()

    # ---- fsync off the flight's thread (it waits for the disk, not for the interpreter)
    def _request_sync(self) -> None:
        if self._sync_thread is None:
            import threading

            self._sync_wanted = threading.Event()
            self._sync_thread = threading.Thread(target=self._sync_loop, args=(cast(IO[bytes], self._file).fileno(),),
                                                 name="uavguide-live-log-fsync", daemon=True)
            self._sync_thread.start()
        self._sync_wanted.set()

    def _sync_loop(self, fd: int) -> None:
        while True:
            self._sync_wanted.wait()
            self._sync_wanted.clear()
            if self._sync_stop:
                return
            try:
                os.fsync(fd)
            except OSError as exc:
                self._sync_error = exc
                return

    def _stop_sync(self) -> None:
        if self._sync_thread is not None:
            self._sync_stop = True
            self._sync_wanted.set()
            self._sync_thread.join()
            self._sync_thread = None


def replace_flight_log(flight: FlightLog, dest: Union[str, "os.PathLike[str]"],
                       live: LiveFlightLog | None = None, **writer_options: Any) -> None:
    """:func:`write_flight_log` to a temporary file beside ``dest`` (fsynced), then
    :func:`os.replace` it over ``dest``: a live log there is replaced by the complete log
    in one step, so there is never a moment without a log.  The same bytes as
    ``write_flight_log(flight, dest)``; on an error the temporary file is removed.  With
    ``live`` (the flight's :class:`LiveFlightLog`) the rows it encoded are not encoded again.

    ``uavguide sim`` finishes its live log in place (:meth:`LiveFlightLog.finish`, which
    writes nothing twice); this is its fallback for a live log that failed (a full disk) or
    that an interrupt caught inside a write."""
    dest = os.fspath(dest)
    folder, base = os.path.split(os.path.abspath(dest))
    tmp = os.path.join(folder, f".{base}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as f:
            _write_flight_log(flight, f, live, **writer_options)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, dest)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    try:                                  # the rename itself, on disk
        dir_fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(dir_fd)
    except OSError:
        pass
    finally:
        os.close(dir_fd)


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
        out = np.empty(len(values), dtype=object)      # strings, dicts (MAVLink fields), lists
        for i, v in enumerate(values):
            out[i] = v
        return out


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

    Messages are read in file order (not log-time order), and the log's meta and path spec
    are the last messages on their topics: a finished live log holds the meta of the start
    and, after every row, the final one.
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
        channel_of: dict[str, str] = {}       # topic -> channel (the last part of the topic)
        try:
            for topic, encoding, data, log_time in messages:
                if not topic.startswith(TOPIC_PREFIX):
                    continue
                if encoding != MESSAGE_ENCODING:
                    raise LogError(f"{name}: topic {topic} has message encoding "
                                   f"{encoding!r}, expected 'json'")
                # layout 2: /uavguide/<run>/<channel>; layout 1: /uavguide/<channel>
                channel = channel_of.get(topic)
                if channel is None:
                    channel = channel_of[topic] = topic[prefix_len:].rsplit("/", 1)[-1]
                if channel in FOXGLOVE_CHANNELS and topic not in (META_TOPIC, PATH_TOPIC):
                    continue                 # the Foxglove messages: not rows
                try:
                    payload = json.loads(data)
                except ValueError as exc:
                    raise LogError(f"{name}: message on {topic} at log time "
                                   f"{log_time} ns is not valid JSON: {exc}") from None
                if topic == META_TOPIC:
                    meta = payload           # the last one wins: a live log's final meta
                    continue
                if topic == PATH_TOPIC:
                    path = payload           # the last one wins too
                    continue
                if not isinstance(payload, dict) or not isinstance(payload.get("run"), str):
                    raise LogError(f"{name}: message on {topic} has no 'run' name")
                run = payload.pop("run")
                by_channel = rows.setdefault(run, {})
                if channel == STATUS_CHANNEL:
                    status[run] = str(payload.get("status", ""))
                    continue
                by_channel.setdefault(channel, []).append(payload)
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
    "McapFlightWriter", "GuardedWriter", "LiveFlightLog", "write_flight_log", "replace_flight_log",
    "read_flight_log", "Recovery", "STATUS_LOG_CUT", "run_topic", "start_meta",
    "META_TOPIC", "PATH_TOPIC", "STATUS_TOPIC", "LOCATION_TOPIC", "TOPIC_PREFIX", "POSE_RATE_HZ",
    "STATUS_CHANNEL", "LOCATION_CHANNEL", "TRANSFORM_CHANNEL", "SCENE_CHANNEL", "PATH_GEOJSON_CHANNEL",
    "FOXGLOVE_CHANNELS",
]

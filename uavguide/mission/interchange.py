"""Missions from (and to) the files other tools write: QGroundControl ``.plan``, MAVLink
``QGC WPL 110`` waypoint files, GeoJSON and KML.

``import_mission(path)`` reads one file and returns an :class:`ImportResult`: the uavguide
mission as a mapping (``result.mission``, which :func:`uavguide.mission.loader.mission_from_data`
validates), its YAML (``result.to_yaml()``), and two lists of lines, each naming the item of the
source file it is about: ``unsupported`` (what was not imported, never dropped silently) and
``notes`` (what was imported approximately).  ``export_mission(mission, fmt)`` writes a
mission's path as a ``.plan``, GeoJSON or KML text for viewing in QGroundControl or a GIS.
Both are written from the formats' public documentation (QGroundControl's "Plan File
Format", MAVLink's "File Formats" and ``MAV_CMD``/``MAV_FRAME`` definitions, RFC 7946,
OGC KML 2.2).

What a file becomes
-------------------
A uavguide mission flies ONE path, so the file's navigation items, in file order, become the
waypoints of one ``waypoints`` path flown by ``law: hgvf`` (Dubins-airplane joins, turn
radius ``2 R_min`` at the airspeed and the 45 deg roll limit, headings chosen by the
planner):

* ``NAV_WAYPOINT`` (16): a waypoint, written as ``{lat_deg, lon_deg, alt_m}`` (the
  mission's lat/lon point form, :mod:`uavguide.mission.geopoints`).  Hold time, acceptance
  and pass radii and yaw are not flown (a hold time is noted).
* Loiters, ``NAV_LOITER_UNLIM`` (17), ``NAV_LOITER_TURNS`` (18), ``NAV_LOITER_TIME`` (19),
  ``NAV_LOITER_TO_ALT`` (31): a circle about the item's position, radius ``|param3|``
  (``|param2|`` for 31), positive clockwise seen from above, negative counter-clockwise, as
  the MAVLink spec says.  A path has no circles of its own, so the circle is flown as a
  ring of :data:`RING_POINTS` waypoints on it per turn (metres, in the path's order), entered
  at the ring point nearest the point before, and closed on that point: the Dubins joins of
  a ring whose radius is at least the turn radius follow the circle closely.  Turns:
  ``param1`` for 18 (rounded up), ``time x airspeed / circumference`` for 19 (rounded up),
  one for 17 and 31; at most :data:`MAX_LOITER_TURNS`.  A radius of 0 (the autopilot's
  default) is :data:`DEFAULT_LOITER_RADIUS_M`; a radius below the turn radius is flown at
  the turn radius.  Every such choice is noted.  A file whose only navigation item is an
  unlimited loiter becomes a closed ring: the aircraft circles until the flight ends.
* ``DO_CHANGE_SPEED`` (178) with speed type airspeed (0) or ground speed (1, taken as the
  airspeed): ``airframe.airspeed_m_s``.  A mission flies one airspeed: the first speed is
  kept, later different ones are listed as unsupported.
* Everything else (``NAV_TAKEOFF``, ``NAV_LAND``, ``NAV_RETURN_TO_LAUNCH``, ``DO_JUMP``,
  camera and servo commands, QGroundControl complex items such as surveys, the geofence and
  rally points) is listed as unsupported.  uavguide guides an aircraft in the air: the
  imported flight starts airborne over home (``initial_state`` at home, at the first
  point's altitude, heading for it; three turn radii short of the first point along the
  first leg when that point is nearer home than that), take-off and landing stay the
  autopilot's.

Altitudes: frames ``GLOBAL_RELATIVE_ALT`` (3, 6) are heights above home; ``GLOBAL`` (0, 5)
are metres above mean sea level, converted to heights above home by subtracting home's
altitude; terrain frames (10, 11) and local frames are listed as unsupported (uavguide has
no terrain model).  GeoJSON's third coordinate and KML's ``absolute`` altitudes are metres
above sea level (RFC 7946 says above the WGS-84 ellipsoid: the difference, the geoid height,
is not applied); KML ``relativeToGround`` altitudes are heights above home; a GeoJSON
position without altitude and KML ``clampToGround`` (KML's default) get ``altitude_m``
above home (default :data:`DEFAULT_ALTITUDE_M`).

Home: ``home`` if given (lat_deg, lon_deg, alt_msl_m); else the file's: a ``.plan``'s
``mission.plannedHomePosition``, a WPL file's item 0; in GeoJSON a Point feature whose
``properties`` have ``"role": "home"`` or ``"name": "home"``, in KML a Placemark named
``home``; else (GeoJSON, KML) the first point, at 0 m above sea level (noted).

GeoJSON and KML: LineString and Polygon (its outer ring; the repeated closing point is
dropped: the ring is flown once, open) coordinates and Point features become waypoints in
file order; other geometries are listed.

Bad input never crashes or hangs: a file larger than :data:`MAX_IMPORT_BYTES`, a WPL line
longer than :data:`MAX_LINE_CHARS`, text that is not the format, a NaN or out-of-range
coordinate, a KML with a document type declaration (entity expansion, external entities:
KML needs none, so a DTD is refused before parsing) each raise
:class:`~uavguide.errors.MissionError` with one line per problem naming the file, the item
and what is wrong, e.g. ``flight.plan: mission.items[3].params[4]: latitude must be between
-90 and 90 (got 95)``.

Export: a ``waypoints`` path exports its waypoints; any other path is sampled along its
length (a curve on a moving frame where it is at t = 0; an unbounded curve from the point
nearest the initial state as far as the flight goes, at most 5 km).  A closed path repeats
its first point at the end.  Altitudes: ``.plan`` items are ``GLOBAL_RELATIVE_ALT`` (above
the planned home, which is the mission's home), GeoJSON and KML positions metres above sea
level (KML ``absolute``), each file with a home point, so that importing an exported file
gives back the same waypoints.
"""

from __future__ import annotations

import json
import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from uavguide.errors import MissionError, UavguideError
from uavguide.mission.fields import MAX_DURATION_S, MAX_NAME_CHARS, MAX_SPEED_M_S, MAX_WAYPOINTS
from uavguide.mission.geopoints import MAX_GEO_DISTANCE_M
from uavguide.mission.loader import read_bounded_bytes

if TYPE_CHECKING:
    from uavguide.mission.schema import Mission

__all__ = ["FORMATS", "EXPORT_FORMATS", "ImportResult", "import_mission", "import_mission_items", "export_mission",
           "detect_format"]

#: Largest file imported (bytes): a plan of a thousand waypoints is well under 1 MB.
MAX_IMPORT_BYTES = 4 << 20
#: Longest line of a WPL file (characters): an item is about 100.
MAX_LINE_CHARS = 4096
#: Most items (mission items, features, coordinates) read from one file.
MAX_ITEMS = 10_000
RING_POINTS = 8
MAX_LOITER_TURNS = 10
DEFAULT_LOITER_RADIUS_M = 60.0
DEFAULT_ALTITUDE_M = 50.0
#: Turn radius of the imported path, in minimum turn radii at the airspeed (room for the course loop).
TURN_RADIUS_FACTOR = 2.0
#: Consecutive points closer than this (horizontally, m) are one point (the planner needs a distance).
SAME_POINT_M = 0.5
IMPORT_ROLL_LIMIT_DEG = 45.0            # the schema's default airframe.roll_limit_deg
DEFAULT_AIRSPEED_M_S = 11.5             # the schema's default airframe.airspeed_m_s
MAX_EXPORT_POINTS = 500
MAX_EXPORT_REACH_M = 5000.0

FORMATS = ("plan", "wpl", "geojson", "kml")
EXPORT_FORMATS = ("plan", "geojson", "kml")
FORMAT_NAMES = {"vehicle": "the vehicle's own mission (MAVLink mission protocol)", "plan": "QGroundControl plan",
                "wpl": "QGC WPL 110 waypoint file", "geojson": "GeoJSON", "kml": "KML"}

# MAVLink MAV_CMD and MAV_FRAME values used here (the MAVLink common message set)
NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TURNS, NAV_LOITER_TIME = 16, 17, 18, 19
NAV_RETURN_TO_LAUNCH, NAV_LAND, NAV_TAKEOFF, NAV_LOITER_TO_ALT = 20, 21, 22, 31
DO_JUMP, DO_CHANGE_SPEED = 177, 178
LOITERS = (NAV_LOITER_UNLIM, NAV_LOITER_TURNS, NAV_LOITER_TIME, NAV_LOITER_TO_ALT)
FRAME_GLOBAL, FRAME_MISSION, FRAME_RELATIVE, FRAME_GLOBAL_INT, FRAME_RELATIVE_INT = 0, 2, 3, 5, 6
FRAMES_AMSL = (FRAME_GLOBAL, FRAME_GLOBAL_INT)
FRAMES_RELATIVE = (FRAME_RELATIVE, FRAME_RELATIVE_INT)
FRAMES_TERRAIN = (10, 11)
_COMMAND_NAMES = {
    16: "NAV_WAYPOINT", 17: "NAV_LOITER_UNLIM", 18: "NAV_LOITER_TURNS", 19: "NAV_LOITER_TIME",
    20: "NAV_RETURN_TO_LAUNCH", 21: "NAV_LAND", 22: "NAV_TAKEOFF", 31: "NAV_LOITER_TO_ALT",
    82: "NAV_SPLINE_WAYPOINT", 84: "NAV_VTOL_TAKEOFF", 85: "NAV_VTOL_LAND", 93: "NAV_DELAY",
    112: "CONDITION_DELAY", 177: "DO_JUMP", 178: "DO_CHANGE_SPEED", 179: "DO_SET_HOME",
    183: "DO_SET_SERVO", 189: "DO_LAND_START", 201: "DO_SET_ROI", 203: "DO_DIGICAM_CONTROL",
    205: "DO_MOUNT_CONTROL", 206: "DO_SET_CAM_TRIGG_DIST", 2000: "IMAGE_START_CAPTURE",
    2001: "IMAGE_STOP_CAPTURE", 2500: "VIDEO_START_CAPTURE", 2501: "VIDEO_STOP_CAPTURE",
}
_FRAME_NAMES = {0: "GLOBAL", 1: "LOCAL_NED", 2: "MISSION", 3: "GLOBAL_RELATIVE_ALT", 4: "LOCAL_ENU",
                5: "GLOBAL_INT", 6: "GLOBAL_RELATIVE_ALT_INT", 7: "LOCAL_OFFSET_NED", 8: "BODY_NED",
                9: "BODY_OFFSET_NED", 10: "GLOBAL_TERRAIN_ALT", 11: "GLOBAL_TERRAIN_ALT_INT"}
_UNSUPPORTED_WHY = {
    NAV_TAKEOFF: "take-off is the autopilot's; the imported flight starts airborne over home",
    84: "take-off is the autopilot's; the imported flight starts airborne over home",
    NAV_LAND: "landing is the autopilot's; not flown",
    85: "landing is the autopilot's; not flown",
    189: "landing is the autopilot's; not flown",
    NAV_RETURN_TO_LAUNCH: "the return is the autopilot's; not flown (the path ends)",
    DO_JUMP: "jumps are not flown: the items are flown once, in file order",
    82: "spline waypoints are not flown (give plain waypoints)",
}


def command_name(cmd: int) -> str:
    """``MAV_CMD_NAV_TAKEOFF (22)``; a command not in the table: ``command 1234``."""
    return f"MAV_CMD_{_COMMAND_NAMES[cmd]} ({cmd})" if cmd in _COMMAND_NAMES else f"command {cmd}"


def frame_name(frame: int) -> str:
    return f"frame {frame} ({_FRAME_NAMES[frame]})" if frame in _FRAME_NAMES else f"frame {frame}"


# ------------------------------------------------------------------------ the result


@dataclass
class ImportResult:
    """A mission imported from ``source`` (its file name) in format ``fmt``."""

    mission: dict[str, Any]
    source: str
    fmt: str
    unsupported: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    waypoints: int = 0
    loiters: int = 0

    def summary(self) -> str:
        af = self.mission.get("airframe", {})
        va = af.get("airspeed_m_s", DEFAULT_AIRSPEED_M_S)
        return (f"imported {self.source} ({FORMAT_NAMES[self.fmt]}): {self.waypoints} waypoint"
                f"{'' if self.waypoints == 1 else 's'}, {self.loiters} loiter{'' if self.loiters == 1 else 's'}, "
                f"{len(self.mission['path']['waypoints_m'])} path points, airspeed {va:g} m/s; "
                f"{len(self.unsupported)} item{'' if len(self.unsupported) == 1 else 's'} not imported")

    def to_yaml(self) -> str:
        """The mission as YAML, headed by comments listing what was not imported and the notes."""
        import yaml

        head = [f"# Imported by 'uavguide mission import' from {_clean(self.source)} ({FORMAT_NAMES[self.fmt]}).",
                "# Lat/lon points are {lat_deg, lon_deg, alt_m}, alt_m above home; metre points are",
                "# [north, east, altitude] about home (loiter rings).  See the README, 'Missions from other tools'."]
        if self.unsupported:
            head.append("# Not imported:")
            head += [f"#   {_clean(line)}" for line in self.unsupported]
        if self.notes:
            head.append("# Notes:")
            head += [f"#   {_clean(line)}" for line in self.notes]
        body = yaml.safe_dump(self.mission, sort_keys=False, default_flow_style=None, width=100,
                              allow_unicode=False)
        return "\n".join(head) + "\n" + body


def _clean(text: str) -> str:
    """One line of printable text (file content may hold anything)."""
    text = re.sub(r"[\x00-\x1f\x7f]", " ", str(text))
    return text if len(text) <= 300 else text[:297] + "..."


def _show(v: Any) -> str:
    text = f"{v:g}" if isinstance(v, float) else repr(v)
    return text if len(text) <= 60 else text[:57] + "..."


class _Problems(UavguideError):
    """Internal: a problem found while reading (``where``, ``what``)."""

    def __init__(self, where: str, what: str):
        super().__init__(f"{where}: {what}" if where else what)
        self.where, self.what = where, what


# ---------------------------------------------------------------- what the readers give


@dataclass
class _Item:
    """One mission item, in MAVLink's terms: ``where`` names it in the source file."""

    where: str
    command: int
    frame: int
    params: tuple[float, float, float, float, float, float, float]     # param1-4, x (lat), y (lon), z (alt)
    #: how the source names each parameter (``mission.items[3].params[4]``, ``line 5 (item 3) X``)
    labels: tuple[str, ...] = ()

    def label(self, k: int) -> str:
        return self.labels[k] if self.labels else self.where


@dataclass
class _Source:
    home: tuple[float, float, float] | None
    home_from: str
    items: list[_Item]
    unsupported: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


# --------------------------------------------------------------------------- reading


def _read_bytes(path: Path, display: str) -> bytes:
    return read_bounded_bytes(path, display, MAX_IMPORT_BYTES, holder="an imported file", kind="a file")


def _text(raw: bytes, display: str) -> str:
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise MissionError(display, [f"{display}: not UTF-8 text (bad byte at offset {exc.start})"]) from None


def detect_format(path: str | Path, raw: bytes | None = None) -> str | None:
    """The format of a file from its suffix, else from its first characters; None if unknown."""
    suffix = Path(path).suffix.lower()
    by_suffix = {".plan": "plan", ".waypoints": "wpl", ".wpl": "wpl", ".mission": "wpl", ".geojson": "geojson",
                 ".kml": "kml"}
    if suffix in by_suffix:
        return by_suffix[suffix]
    if raw is None:
        return None
    head = raw[:4096].lstrip(b"\xef\xbb\xbf \t\r\n")
    if head.startswith(b"QGC WPL"):
        return "wpl"
    if head.startswith(b"<"):
        return "kml"
    if head.startswith(b"{"):
        return "plan" if re.search(rb'"fileType"\s*:\s*"Plan"', raw[:65536]) else "geojson"
    return None


def _finite(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _param(v: Any, where: str) -> float:
    """A MISSION_ITEM parameter: a number, or null (NaN: 'unused' in QGroundControl's files)."""
    if v is None:
        return math.nan
    what = {"[4]": "latitude ", "[5]": "longitude ", "[6]": "altitude "}.get(where[-3:], "")
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise _Problems(where, f"{what}must be a number or null (got {_show(v)})")
    try:
        f = float(v)
    except OverflowError:
        f = math.inf
    if math.isinf(f):
        raise _Problems(where, f"{what}must be a finite number or null (got an infinity or a huge number)")
    return f


def _int(v: Any, where: str, lo: int = 0, hi: int = 65535) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        if isinstance(v, float) and v.is_integer():
            v = int(v)
        else:
            raise _Problems(where, f"must be an integer (got {_show(v)})")
    if not lo <= v <= hi:
        raise _Problems(where, f"must be between {lo} and {hi} (got {v})")
    return v


def _lat_lon(lat: Any, lon: Any, where_lat: str, where_lon: str) -> tuple[float, float]:
    for v, where, lim, what in ((lat, where_lat, 90.0, "latitude"), (lon, where_lon, 180.0, "longitude")):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise _Problems(where, f"{what} must be a number (got {_show(v)})")
        if isinstance(v, float) and not math.isfinite(v):
            raise _Problems(where, f"{what} must be a finite number (got {_show(v)})")
        if not -lim <= v <= lim:
            raise _Problems(where, f"{what} must be between {-lim:g} and {lim:g} (got {_show(v)})")
    return float(lat), float(lon)


def _alt(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise _Problems(where, f"altitude must be a number (got {_show(v)})")
    if isinstance(v, float) and not math.isfinite(v):
        raise _Problems(where, f"altitude must be a finite number (got {_show(v)})")
    if not -1000.0 <= v <= 50_000.0:
        raise _Problems(where, f"altitude must be between -1000 and 50000 m (got {_show(v)})")
    return float(v)


def _home3(v: Any, where: str) -> tuple[float, float, float]:
    if not isinstance(v, list) or len(v) < 3:
        raise _Problems(where, f"must be [latitude, longitude, altitude] (got {_show(v)})")
    lat, lon = _lat_lon(v[0], v[1], f"{where}[0]", f"{where}[1]")
    return lat, lon, _alt(v[2], f"{where}[2]")


# ---- QGroundControl .plan


def _read_plan(text: str) -> _Source:
    data = _json(text)
    if not isinstance(data, dict):
        raise _Problems("top level", "must be a JSON object (a QGroundControl plan)")
    if data.get("fileType") != "Plan":
        raise _Problems("fileType", f"must be \"Plan\" (got {_show(data.get('fileType'))}): not a "
                                    "QGroundControl plan")
    mission = data.get("mission")
    if not isinstance(mission, dict):
        raise _Problems("mission", "field required (a JSON object with items and plannedHomePosition)")
    version = mission.get("version", 2)
    if version != 2:
        raise _Problems("mission.version", f"mission version {_show(version)} is not supported "
                                           "(QGroundControl writes version 2)")
    items = mission.get("items")
    if not isinstance(items, list):
        raise _Problems("mission.items", "must be a list of mission items")
    if len(items) > MAX_ITEMS:
        raise _Problems("mission.items", f"too many items ({len(items)}; at most {MAX_ITEMS})")
    home = None
    if mission.get("plannedHomePosition") is not None:
        home = _home3(mission["plannedHomePosition"], "mission.plannedHomePosition")
    src = _Source(home, "the file's planned home (mission.plannedHomePosition)", [])
    for i, it in enumerate(items):
        where = f"mission.items[{i}]"
        if not isinstance(it, dict):
            raise _Problems(where, "must be a JSON object (a SimpleItem or a ComplexItem)")
        kind = it.get("type")
        if kind == "ComplexItem":
            what = it.get("complexItemType")
            src.unsupported.append(f"{where}: ComplexItem {_show(what)}: complex items (surveys, corridor and "
                                   "structure scans, landing patterns) are not imported; QGroundControl can "
                                   "export the plan's waypoints as plain items")
            continue
        if kind != "SimpleItem":
            raise _Problems(f"{where}.type", f"must be \"SimpleItem\" or \"ComplexItem\" (got {_show(kind)})")
        cmd = _int(it.get("command"), f"{where}.command")
        frame = _int(it.get("frame", FRAME_MISSION), f"{where}.frame", 0, 255)
        params = it.get("params")
        if not isinstance(params, list) or len(params) != 7:
            raise _Problems(f"{where}.params", f"must be a list of 7 numbers (got {_show(params)})")
        labels = tuple(f"{where}.params[{k}]" for k in range(7))
        vals = tuple(_param(v, labels[k]) for k, v in enumerate(params))
        src.items.append(_Item(where, cmd, frame, vals, labels))   # type: ignore[arg-type]
    fence = data.get("geoFence")
    if isinstance(fence, dict):
        n_poly = len(fence.get("polygons") or []) if isinstance(fence.get("polygons") or [], list) else 1
        n_circ = len(fence.get("circles") or []) if isinstance(fence.get("circles") or [], list) else 1
        if fence.get("polygon"):
            n_poly += 1
        if n_poly or n_circ:
            src.unsupported.append(f"geoFence: {n_poly} polygon(s) and {n_circ} circle(s) not imported: uavguide's "
                                   "geofence is a cylinder about home (geofence.radius_m, set from the path's extent)")
    rally = data.get("rallyPoints")
    if isinstance(rally, dict) and rally.get("points"):
        pts = rally["points"]
        src.unsupported.append(f"rallyPoints: {len(pts) if isinstance(pts, list) else 'the'} rally point(s) "
                               "not imported (returns are the autopilot's)")
    return src


def _json(text: str) -> Any:
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise _Problems(f"line {exc.lineno}, column {exc.colno}", f"not valid JSON: {exc.msg}") from None
    except RecursionError:
        raise _Problems("top level", "the JSON is nested too deeply") from None
    except ValueError as exc:            # e.g. an integer too long to convert
        raise _Problems("top level", f"not valid JSON: {str(exc)[:100]}") from None


# ---- QGC WPL 110


def _read_wpl(text: str) -> _Source:
    lines = text.splitlines()
    if not lines:
        raise _Problems("line 1", "the file is empty (expected the header 'QGC WPL 110')")
    for n, line in enumerate(lines, 1):
        if len(line) > MAX_LINE_CHARS:
            raise _Problems(f"line {n}", f"line too long ({len(line)} characters; a WPL line has at most "
                                         f"{MAX_LINE_CHARS})")
    header = lines[0].strip().split()
    if header[:2] != ["QGC", "WPL"]:
        raise _Problems("line 1", f"expected the header 'QGC WPL 110' (got {_show(lines[0][:40])}): not a "
                                  "MAVLink waypoint file")
    if header[2:] != ["110"]:
        raise _Problems("line 1", f"version {' '.join(header[2:]) or '(none)'} is not supported "
                                  "(expected 'QGC WPL 110')")
    rows = [(n, line) for n, line in enumerate(lines[1:], 2) if line.strip()]
    if len(rows) > MAX_ITEMS:
        raise _Problems(f"line {rows[MAX_ITEMS][0]}", f"too many items (at most {MAX_ITEMS})")
    src = _Source(None, "the file's item 0 (home)", [])
    for k, (n, line) in enumerate(rows):
        fields = line.split("\t") if "\t" in line else line.split()
        fields = [f.strip() for f in fields]
        if len(fields) != 12:
            raise _Problems(f"line {n}", f"expected 12 tab-separated fields (INDEX CURRENT_WP COORD_FRAME COMMAND "
                                         f"PARAM1-4 X Y Z AUTOCONTINUE), got {len(fields)}")
        names = ("INDEX", "CURRENT_WP", "COORD_FRAME", "COMMAND")
        ints = []
        for name, f in zip(names, fields[:4]):
            if not re.fullmatch(r"[0-9]{1,6}", f):
                raise _Problems(f"line {n}", f"{name} must be a whole number (got {_show(f[:40])})")
            ints.append(int(f))
        index, _, frame, cmd = ints
        if index != k:
            raise _Problems(f"line {n}", f"INDEX is {index}, expected {k} (items are numbered from 0, in order)")
        vals = []
        for j, f in enumerate(fields[4:11]):
            label = ("PARAM1", "PARAM2", "PARAM3", "PARAM4", "X (latitude)", "Y (longitude)", "Z (altitude)")[j]
            try:
                if len(f) > 40:
                    raise ValueError
                v = float(f)
            except ValueError:
                raise _Problems(f"line {n}", f"{label} must be a number (got {_show(f[:40])})") from None
            if math.isinf(v):
                raise _Problems(f"line {n}", f"{label} must be finite (got {f})")
            vals.append(v)
        where = f"line {n} (item {index})"
        if index == 0:
            src.home = _item0_home(vals, where, ("X", "Y", "Z"))
            continue
        if frame > 255 or cmd > 65535:
            raise _Problems(f"line {n}", f"COORD_FRAME or COMMAND out of range ({frame}, {cmd})")
        labels = tuple(f"{where} {f}" for f in ("PARAM1", "PARAM2", "PARAM3", "PARAM4", "X", "Y", "Z"))
        src.items.append(_Item(where, cmd, frame, tuple(vals), labels))   # type: ignore[arg-type]
    if src.home is None:
        raise _Problems("line 2", "no item 0 (home)")
    return src


# ---- GeoJSON


def _is_home(props: Any, name: Any = None) -> bool:
    if isinstance(props, dict):
        for key in ("role", "name"):
            if isinstance(props.get(key), str) and props[key].strip().lower() == "home":
                return True
    return isinstance(name, str) and name.strip().lower() == "home"


def _read_geojson(text: str, altitude_m: float) -> _Source:
    data = _json(text)
    if not isinstance(data, dict) or not isinstance(data.get("type"), str):
        raise _Problems("top level", "must be a GeoJSON object (a FeatureCollection, a Feature or a geometry)")
    if data["type"] == "FeatureCollection":
        feats = data.get("features")
        if not isinstance(feats, list):
            raise _Problems("features", "must be a list of features")
        entries = [(f"features[{i}]", f) for i, f in enumerate(feats)]
    elif data["type"] == "Feature":
        entries = [("", data)]
    else:
        entries = [("", {"type": "Feature", "geometry": data, "properties": None})]
    if len(entries) > MAX_ITEMS:
        raise _Problems("features", f"too many features ({len(entries)}; at most {MAX_ITEMS})")
    src = _Source(None, "", [])
    count = [0]

    def position(c: Any, where: str) -> _Item:
        count[0] += 1
        if count[0] > MAX_ITEMS:
            raise _Problems(where, f"too many positions (at most {MAX_ITEMS})")
        if not isinstance(c, list) or len(c) < 2:
            raise _Problems(where, f"a position must be [longitude, latitude(, altitude)] (got {_show(c)})")
        lat, lon = _lat_lon(c[1], c[0], f"{where}[1]", f"{where}[0]")
        if len(c) >= 3:
            return _Item(where, NAV_WAYPOINT, FRAME_GLOBAL, (0, 0, 0, 0, lat, lon, _alt(c[2], f"{where}[2]")))
        return _Item(where, NAV_WAYPOINT, FRAME_RELATIVE, (0, 0, 0, 0, lat, lon, altitude_m))

    for where, feat in entries:
        if not isinstance(feat, dict) or feat.get("type") != "Feature":
            raise _Problems(where, "must be a GeoJSON Feature")
        geom = feat.get("geometry")
        bare = where == "" and geom is data
        gwhere = "top level" if bare else f"{where}.geometry".lstrip(".")
        if geom is None:
            src.unsupported.append(f"{where or 'top level'}: a feature without geometry: nothing to fly")
            continue
        if not isinstance(geom, dict) or not isinstance(geom.get("type"), str):
            raise _Problems(gwhere, "must be a GeoJSON geometry")
        kind, coords = geom["type"], geom.get("coordinates")
        gw = "coordinates" if bare else f"{gwhere}.coordinates"
        where = where or "top level"
        if kind == "Point":
            item = position(coords, gw)
            if _is_home(feat.get("properties")) and src.home is None:
                if item.frame != FRAME_GLOBAL:
                    raise _Problems(gw, "the home point needs an altitude (metres above sea level)")
                src.home, src.home_from = item.params[4:7], f"the home point ({where})"
                continue
            src.items.append(item)
        elif kind == "LineString":
            if not isinstance(coords, list):
                raise _Problems(gw, "must be a list of positions")
            src.items += [position(c, f"{gw}[{i}]") for i, c in enumerate(coords)]
        elif kind == "Polygon":
            if not isinstance(coords, list) or not coords or not isinstance(coords[0], list):
                raise _Problems(gw, "must be a list of linear rings")
            ring = [position(c, f"{gw}[0][{i}]") for i, c in enumerate(coords[0])]
            if len(ring) > 1 and ring[0].params[4:6] == ring[-1].params[4:6]:
                ring.pop()
                src.notes.append(f"{gw}[0]: the polygon's outer ring is flown once around, open")
            src.items += ring
            if len(coords) > 1:
                src.unsupported.append(f"{gw}[1:]: {len(coords) - 1} polygon hole(s) not imported")
        else:
            src.unsupported.append(f"{where}: geometry {_show(kind)} not imported (LineString, Polygon and "
                                   "Point are)")
    return src


# ---- KML


def _local(tag: Any) -> str:
    return tag.rsplit("}", 1)[-1] if isinstance(tag, str) else ""


def _read_kml(raw: bytes, text: str, altitude_m: float) -> _Source:
    low = text[:MAX_IMPORT_BYTES].lower()
    if "<!doctype" in low or "<!entity" in low:
        raise _Problems("top level", "a document type declaration (<!DOCTYPE or <!ENTITY) is refused: KML needs "
                                     "none, and entities can expand without bound or read other files")
    try:
        root = ET.fromstring(raw)
    except ET.ParseError as exc:
        line, col = getattr(exc, "position", (0, 0))
        raise _Problems(f"line {line}, column {col + 1}", f"not well-formed XML: {str(exc).split(':')[0]}") \
            from None
    if _local(root.tag) != "kml":
        raise _Problems("top level", f"the root element is <{_local(root.tag)[:40]}>, not <kml>: not a KML file")
    src = _Source(None, "", [])
    count = [0]
    for p, mark in enumerate(el for el in root.iter() if _local(el.tag) == "Placemark"):
        name_el = next((c for c in mark if _local(c.tag) == "name"), None)
        name = (name_el.text or "").strip() if name_el is not None else ""
        label = f"Placemark {p}" + (f" ({_clean(name[:40])})" if name else "")
        parent = {c: a for a in mark.iter() for c in a}
        geoms = [g for g in mark.iter() if _local(g.tag) in ("Point", "LineString", "LinearRing", "Polygon",
                                                              "Model", "Track", "MultiTrack")]
        for g in geoms:
            kind = _local(g.tag)
            if kind == "Polygon":
                continue                   # its LinearRings are read; inner rings listed below
            if kind in ("Model", "Track", "MultiTrack"):
                src.unsupported.append(f"{label}: <{kind}> not imported (LineString, Polygon and Point are)")
                continue
            if kind == "LinearRing" and _local(getattr(parent.get(g), "tag", "")) == "innerBoundaryIs":
                src.unsupported.append(f"{label}: a polygon hole (innerBoundaryIs) not imported")
                continue
            mode_el = None                 # the altitudeMode of the geometry, or of the Polygon it is in
            up: ET.Element | None = g
            while up is not None and up is not mark and mode_el is None:
                mode_el = next((c for c in up if _local(c.tag) == "altitudeMode"), None)
                up = parent.get(up)
            mode = (mode_el.text or "").strip() if mode_el is not None else "clampToGround"
            coords_el = next((c for c in g if _local(c.tag) == "coordinates"), None)
            if coords_el is None:
                raise _Problems(f"{label} <{kind}>", "has no <coordinates>")
            tuples = (coords_el.text or "").split()
            items = []
            for i, t in enumerate(tuples):
                count[0] += 1
                where = f"{label} <{kind}> coordinate {i}"
                if count[0] > MAX_ITEMS:
                    raise _Problems(where, f"too many coordinates (at most {MAX_ITEMS})")
                parts = t.split(",")
                if not 2 <= len(parts) <= 3:
                    raise _Problems(where, f"must be lon,lat[,alt] (got {_show(t[:40])})")
                try:
                    vals = [float(x) if len(x) <= 40 else float("x") for x in parts]
                except ValueError:
                    raise _Problems(where, f"must be numbers lon,lat[,alt] (got {_show(t[:40])})") from None
                lat, lon = _lat_lon(vals[1], vals[0], where + " latitude", where + " longitude")
                if mode == "absolute" and len(vals) == 3:
                    items.append(_Item(where, NAV_WAYPOINT, FRAME_GLOBAL, (0, 0, 0, 0, lat, lon,
                                                                          _alt(vals[2], where + " altitude"))))
                elif mode == "relativeToGround" and len(vals) == 3:
                    items.append(_Item(where, NAV_WAYPOINT, FRAME_RELATIVE, (0, 0, 0, 0, lat, lon,
                                                                            _alt(vals[2], where + " altitude"))))
                else:
                    items.append(_Item(where, NAV_WAYPOINT, FRAME_RELATIVE, (0, 0, 0, 0, lat, lon, altitude_m)))
            if mode not in ("absolute", "relativeToGround") and items:
                src.notes.append(f"{label} <{kind}>: altitudeMode {mode}: flown at {altitude_m:g} m above home")
            if kind == "Point" and _is_home(None, name) and src.home is None and items:
                it = items[0]
                src.home = (it.params[4], it.params[5], it.params[6] if it.frame == FRAME_GLOBAL else 0.0)
                src.home_from = f"the home placemark ({label})"
                continue
            if kind == "LinearRing" and len(items) > 1 and items[0].params[4:6] == items[-1].params[4:6]:
                items.pop()
                src.notes.append(f"{label}: the polygon's outer ring is flown once around, open")
            src.items += items
    return src


# ------------------------------------------------------------------------ the mapping


def _ned(lat: float, lon: float, alt_above_home_m: float, home) -> tuple[float, float, float]:
    from uavguide.geometry.geodesy import geodetic_to_ned

    n, e, d = geodetic_to_ned(lat, lon, home[2] + alt_above_home_m, *home)
    return float(n), float(e), float(d)


@dataclass
class _Point:
    where: str
    ned: tuple[float, float, float]       # north, east, down about home
    spec: Any                              # what the YAML says: a lat/lon mapping, or [n, e, alt] metres


def _build(src: _Source, display: str, fmt: str, *, home, name: str) -> ImportResult:
    from uavguide.paths import dubins_airplane as dub

    unsupported, notes = list(src.unsupported), list(src.notes)
    if home is not None:
        home_from = "--home"
    elif src.home is not None:
        home, home_from = src.home, src.home_from
    else:
        first_wp = next((it for it in src.items if it.command == NAV_WAYPOINT), None)
        if first_wp is None:
            raise _Problems("", "no home and no point to take it from: give --home LAT,LON,ALT"
                                + (" (not imported: " + "; ".join(unsupported)[:300] + ")" if unsupported else ""))
        home = (first_wp.params[4], first_wp.params[5], 0.0)
        home_from = f"the first point ({first_wp.where}), at 0 m above sea level"
        notes.append(f"home: {home_from}; absolute altitudes are then heights above sea level (give --home "
                     "LAT,LON,ALT for the ground's)")
    home = tuple(float(v) for v in home)

    airspeed = None
    for it in src.items:
        if it.command == DO_CHANGE_SPEED:
            kind, speed = it.params[0], it.params[1]
            if math.isnan(speed) or speed in (-1.0, -2.0):
                notes.append(f"{it.where}: {command_name(it.command)}: speed {_show(speed)} (no change / default) "
                             "ignored")
            elif kind not in (0.0, 1.0):
                unsupported.append(f"{it.where}: {command_name(it.command)}: speed type {_show(kind)} (climb or "
                                   "descent speed) not imported; only the airspeed is")
            elif not 0 < speed <= MAX_SPEED_M_S:
                unsupported.append(f"{it.where}: {command_name(it.command)}: speed {_show(speed)} m/s is outside "
                                   f"(0, {MAX_SPEED_M_S:g}]: not imported")
            elif airspeed is None:
                airspeed = speed
                if kind == 1.0:
                    notes.append(f"{it.where}: ground speed {speed:g} m/s taken as the airspeed")
            elif speed != airspeed:
                unsupported.append(f"{it.where}: {command_name(it.command)}: a second airspeed {speed:g} m/s not "
                                   f"imported: a mission flies one airspeed (kept {airspeed:g} m/s)")
    va = airspeed if airspeed is not None else DEFAULT_AIRSPEED_M_S
    r_min = dub.min_turn_radius_m(va, math.radians(IMPORT_ROLL_LIMIT_DEG))
    turn_r = float(math.ceil(TURN_RADIUS_FACTOR * r_min))

    points: list[_Point] = []
    n_wp = n_loiter = 0
    nav = [it for it in src.items if it.command == NAV_WAYPOINT or it.command in LOITERS]
    closed = False
    for it in src.items:
        cmd = it.command
        if cmd == DO_CHANGE_SPEED:
            continue
        if cmd != NAV_WAYPOINT and cmd not in LOITERS:
            why = _UNSUPPORTED_WHY.get(cmd, "not a command uavguide flies")
            unsupported.append(f"{it.where}: {command_name(cmd)}: {why}")
            continue
        pos = _position(it, home, unsupported)
        if pos is None:
            continue
        lat, lon, alt_m = pos
        ned = _ned(lat, lon, alt_m, home)
        dist = math.hypot(ned[0], ned[1])
        if dist > MAX_GEO_DISTANCE_M:
            raise _Problems(it.where, f"is {dist / 1000.0:.1f} km from home ({home[0]:g}, {home[1]:g}; "
                                      f"{home_from}): at most {MAX_GEO_DISTANCE_M / 1000.0:g} km")
        spec = {"lat_deg": lat, "lon_deg": lon, "alt_m": alt_m}
        if cmd == NAV_WAYPOINT:
            n_wp += 1
            if it.params[0] > 0:
                notes.append(f"{it.where}: hold time {it.params[0]:g} s not flown (a fixed wing flies through)")
            points.append(_Point(it.where, ned, spec))
            continue
        n_loiter += 1
        only_unlim = cmd == NAV_LOITER_UNLIM and len(nav) == 1
        ring, closed_ring = _ring(it, ned, points, va, turn_r, notes, only_unlim)
        points += ring
        closed = closed or closed_ring

    # consecutive points at one place: the planner needs a distance between them
    kept: list[_Point] = []
    for p in points:
        if kept and math.hypot(p.ned[0] - kept[-1].ned[0], p.ned[1] - kept[-1].ned[1]) < SAME_POINT_M:
            notes.append(f"{p.where}: at the place of the point before it ({kept[-1].where}): dropped")
            continue
        kept.append(p)
    if closed and len(kept) > 1 and math.hypot(kept[-1].ned[0] - kept[0].ned[0],
                                               kept[-1].ned[1] - kept[0].ned[1]) < SAME_POINT_M:
        kept.pop()
    if len(kept) < 2:
        raise _Problems("", f"{len(kept)} point(s) to fly after import ({n_wp} waypoint(s), {n_loiter} loiter(s)); "
                            "a path needs at least 2" + (" (not imported: " + "; ".join(unsupported)[:300] + ")"
                                                         if unsupported else ""))
    if len(kept) > MAX_WAYPOINTS:
        raise _Problems("", f"{len(kept)} path points after import; a mission may have at most {MAX_WAYPOINTS} "
                            "(fewer loiter turns or waypoints)")

    # airborne over home, at the first point's altitude, heading for it (or, if it is near home,
    # three turn radii short of it along the first leg)
    first, second = kept[0].ned, kept[1].ned
    alt0 = -first[2]
    if math.hypot(first[0], first[1]) >= 3 * turn_r:
        n0, e0 = 0.0, 0.0
        heading = math.atan2(first[1], first[0])
    else:
        heading = math.atan2(second[1] - first[1], second[0] - first[0])
        n0, e0 = first[0] - 3 * turn_r * math.cos(heading), first[1] - 3 * turn_r * math.sin(heading)
        notes.append(f"initial_state: the first point is near home: the flight starts {3 * turn_r:g} m short of it "
                     "along the first leg")
    length = math.hypot(first[0] - n0, first[1] - e0)
    pts3 = [p.ned for p in kept] + ([kept[0].ned] if closed else [])
    length += sum(math.dist(a, b) for a, b in zip(pts3[:-1], pts3[1:]))
    duration = (length + len(pts3) * math.pi * turn_r) / va * 1.3 + 60.0
    duration = float(min(MAX_DURATION_S, 10.0 * math.ceil(duration / 10.0)))
    if closed:
        duration = max(duration, 300.0)
    max_dist = max(math.hypot(p[0], p[1]) for p in pts3 + [(n0, e0, 0.0)])
    alts = [-p[2] for p in pts3] + [alt0]
    mission: dict[str, Any] = {
        "name": name,
        "description": (f"Imported by 'uavguide mission import' from {_clean(Path(display).name)} "
                        f"({FORMAT_NAMES[fmt]}): {n_wp} waypoint(s) and {n_loiter} loiter(s) as one waypoints path "
                        f"(Dubins-airplane joins, turn radius {turn_r:g} m), flown by the hybrid GVF from "
                        f"airborne over home. Home: {home_from}. "
                        f"{len(unsupported)} item(s) not imported (listed at the top of the file)."),
        "model": "jsbsim",
    }
    if airspeed is not None:
        mission["airframe"] = {"airspeed_m_s": airspeed}
    mission["initial_state"] = {"north_m": round(n0, 3), "east_m": round(e0, 3), "altitude_m": round(alt0, 3),
                                "heading_deg": round(math.degrees(heading), 3)}
    mission["path"] = {"type": "waypoints", "waypoints_m": [p.spec for p in kept], "closed": closed,
                       "turn_radius_m": turn_r, "guidance_path": True}
    mission["guidance"] = {"law": "hgvf"}
    mission["sim"] = {"duration_s": duration}
    mission["home"] = {"lat_deg": home[0], "lon_deg": home[1], "alt_msl_m": home[2]}
    mission["geofence"] = {"radius_m": float(max(1000.0, math.ceil(1.25 * max_dist + 100.0))),
                           "min_altitude_m": float(min(10.0, math.floor(min(alts)) - 10.0)),
                           "max_altitude_m": float(max(300.0, math.ceil(max(alts)) + 50.0))}
    return ImportResult(mission, Path(display).name, fmt, unsupported, notes, n_wp, n_loiter)


def _position(it: _Item, home, unsupported: list[str]) -> tuple[float, float, float] | None:
    """(lat, lon, height above home) of a navigation item, or None (listed) when its frame is not one
    uavguide flies or it has no position."""
    frame = it.frame
    if frame in FRAMES_TERRAIN:
        unsupported.append(f"{it.where}: {command_name(it.command)}: {frame_name(frame)}: terrain-relative "
                           "altitudes are not imported (uavguide has no terrain model)")
        return None
    if frame not in FRAMES_AMSL + FRAMES_RELATIVE:
        unsupported.append(f"{it.where}: {command_name(it.command)}: {frame_name(frame)} is not a global frame "
                           "uavguide imports (GLOBAL, GLOBAL_INT, GLOBAL_RELATIVE_ALT(_INT))")
        return None
    x, y, z = it.params[4:7]
    lat, lon = _lat_lon(x, y, it.label(4), it.label(5))
    if lat == 0.0 and lon == 0.0:
        unsupported.append(f"{it.where}: {command_name(it.command)}: latitude and longitude 0 (MAVLink's "
                           "'the current position'): no place to fly to")
        return None
    alt = _alt(z, it.label(6))
    return lat, lon, (alt - home[2]) if frame in FRAMES_AMSL else alt


def _ring(it: _Item, centre, before: list[_Point], va: float, turn_r: float, notes: list[str],
          only_unlim: bool) -> tuple[list[_Point], bool]:
    """A loiter as waypoints on its circle (see the module docstring); (points, closed)."""
    cmd = it.command
    raw_r = it.params[1] if cmd == NAV_LOITER_TO_ALT else it.params[2]
    label = f"{it.where}: {command_name(cmd)}"
    if math.isnan(raw_r) or raw_r == 0.0:
        radius, direction = DEFAULT_LOITER_RADIUS_M, 1
        notes.append(f"{label}: radius 0 (the autopilot's default): flown at {radius:g} m, clockwise")
    else:
        radius, direction = abs(raw_r), (1 if raw_r > 0 else -1)
    if radius > 10_000.0:
        raise _Problems(it.where, f"loiter radius {radius:g} m is too large (at most 10000 m)")
    if radius < turn_r:
        notes.append(f"{label}: radius {radius:g} m is below the path's turn radius {turn_r:g} m: "
                     f"flown at {turn_r:g} m")
        radius = turn_r
    if cmd == NAV_LOITER_TURNS:
        t = it.params[0]
        turns = 1 if math.isnan(t) or t <= 0 else math.ceil(t - 1e-9)
        if not math.isnan(t) and t > 0 and turns != t:
            notes.append(f"{label}: {t:g} turns flown as {turns}")
    elif cmd == NAV_LOITER_TIME:
        t = it.params[0]
        t_s = 0.0 if math.isnan(t) else min(max(t, 0.0), MAX_DURATION_S)
        turns = max(1, math.ceil(t_s * va / (2 * math.pi * radius) - 1e-9))
        notes.append(f"{label}: {0.0 if math.isnan(t) else t:g} s flown as {turns} turn(s) at {va:g} m/s")
    else:
        turns = 1
        if not only_unlim:
            notes.append(f"{label}: flown as one turn, then the path goes on (or ends)")
    if turns > MAX_LOITER_TURNS:
        notes.append(f"{label}: {turns} turns flown as {MAX_LOITER_TURNS}")
        turns = MAX_LOITER_TURNS
    cn, ce, cd = centre
    if before:
        pn, pe = before[-1].ned[0], before[-1].ned[1]
    else:
        pn, pe = 0.0, 0.0                       # the flight starts over home
    a0 = math.atan2(pe - ce, pn - cn) if math.hypot(pn - cn, pe - ce) > 1e-6 else 0.0
    step = 2 * math.pi / RING_POINTS
    a0 = round(a0 / step) * step                # a ring point nearest the point before
    count = RING_POINTS if only_unlim else RING_POINTS * turns + 1
    out = []
    for k in range(count):
        a = a0 + direction * k * step
        n, e = cn + radius * math.cos(a), ce + radius * math.sin(a)
        out.append(_Point(f"{it.where} (ring point {k})", (n, e, cd), [round(n, 3), round(e, 3), round(-cd, 3)]))
    if only_unlim:
        notes.append(f"{label}: the only navigation item: a closed ring, circled until the flight ends")
    return out, only_unlim


# --------------------------------------------------------------------------- public API


def _mission_name(text: str) -> str:
    name = re.sub(r"[^A-Za-z0-9_.-]", "_", text).lstrip(".")[:MAX_NAME_CHARS]
    return name or "imported"


def import_mission(path: str | Path, *, fmt: str | None = None, home: tuple[float, float, float] | None = None,
                   name: str | None = None, altitude_m: float = DEFAULT_ALTITUDE_M) -> ImportResult:
    """Import ``path`` (format ``fmt``, else from the suffix or the content).  ``home``
    (lat_deg, lon_deg, alt_msl_m) overrides the file's; ``name`` is the mission's name (default
    the file's stem); ``altitude_m`` is the height above home of points without an altitude.
    Raises :class:`~uavguide.errors.MissionError` naming the file, the item and the problem."""
    display = str(path)
    p = Path(path)
    raw = _read_bytes(p, display)
    fmt = fmt or detect_format(p, raw)
    if fmt not in FORMATS:
        raise MissionError(display, [f"{display}: unknown format (the suffix is not .plan, .waypoints, .geojson "
                                     f"or .kml, and the content is none of them); formats: {', '.join(FORMATS)}"])
    if not (math.isfinite(altitude_m) and -1000.0 <= altitude_m <= 50_000.0):
        raise MissionError(display, [f"{display}: the default altitude must be in [-1000, 50000] m "
                                     f"(got {altitude_m:g})"])
    try:
        text = _text(raw, display)
        if fmt == "plan":
            src = _read_plan(text)
        elif fmt == "wpl":
            src = _read_wpl(text)
        elif fmt == "geojson":
            src = _read_geojson(text, altitude_m)
        else:
            src = _read_kml(raw, text, altitude_m)
        result = _build(src, display, fmt, home=home, name=_mission_name(name or p.stem))
    except _Problems as exc:
        raise MissionError(display, [f"{display}: {_clean(str(exc))}"]) from None
    except RecursionError:
        raise MissionError(display, [f"{display}: nested too deeply"]) from None
    _check_flies(result, display)
    return result


def _item0_home(vals, where: str, names: tuple[str, str, str]) -> tuple[float, float, float]:
    """The home an ArduPilot item 0 holds (x lat, y lon, z alt MSL), or a named problem."""
    try:
        lat, lon = _lat_lon(vals[4], vals[5], f"{where} {names[0]}", f"{where} {names[1]}")
        return (lat, lon, _alt(vals[6], f"{where} {names[2]}"))
    except _Problems as exc:
        raise _Problems(exc.where, f"home: {exc.what}") from None


def import_mission_items(items, *, source: str, home: tuple[float, float, float] | None = None,
                         home_in_item0: bool = True, name: str = "vehicle_mission") -> ImportResult:
    """A mission from MAVLink mission items as a vehicle holds them (``uavguide fly
    --vehicle-mission``): each item has ``seq``, ``frame``, ``command``, ``param1``..``param4``,
    ``x``, ``y`` (degE7 in the global frames, as MISSION_ITEM_INT) and ``z`` (m), like
    :class:`uavguide.link.mission_protocol.MissionItem`.  The mapping is the WPL file's (a WPL
    file is these items as text).  ``home_in_item0``: ArduPilot keeps its home in item 0, which
    is then the mission's home unless ``home`` (lat_deg, lon_deg, alt_msl_m: the vehicle's
    HOME_POSITION, say) is given; PX4 has no such item, and ``home`` is needed.  ``source``
    names the vehicle in messages.  Raises :class:`~uavguide.errors.MissionError` as
    :func:`import_mission` does (an empty mission too)."""
    from uavguide.link.mission_protocol import float_xy

    display = source
    try:
        src = _Source(None, "the vehicle's item 0 (home)" if home_in_item0 else "the vehicle's home", [])
        rows = sorted(items, key=lambda it: int(it.seq))
        if len(rows) > MAX_ITEMS:
            raise _Problems(f"item {MAX_ITEMS}", f"too many items (at most {MAX_ITEMS})")
        for k, it in enumerate(rows):
            where = f"item {int(it.seq)}"
            frame, cmd = int(it.frame), int(it.command)
            x, y = float_xy(it)               # degrees in the global frames (MISSION_ITEM_INT: degE7)
            vals = (float(it.param1), float(it.param2), float(it.param3), float(it.param4), x, y, float(it.z))
            if k == 0 and home_in_item0 and int(it.seq) == 0:
                if home is None:
                    src.home = _item0_home(vals, where, ("x", "y", "z"))
                continue
            labels = tuple(f"{where} {f}" for f in ("param1", "param2", "param3", "param4", "x", "y", "z"))
            src.items.append(_Item(where, cmd, frame, vals, labels))
        if not src.items:
            raise _Problems("", "the vehicle holds no mission items (upload one, e.g. from QGroundControl)")
        if home is None and src.home is None:
            raise _Problems("", "no home: the vehicle said neither an item 0 nor a HOME_POSITION")
        src.home_from = src.home_from if home is None else "the vehicle's HOME_POSITION"
        result = _build(src, display, "vehicle", home=home, name=_mission_name(name))
    except _Problems as exc:
        raise MissionError(display, [f"{display}: {_clean(str(exc))}"]) from None
    _check_flies(result, display)
    return result


def _check_flies(result: ImportResult, display: str) -> None:
    """The mission validates and its path can be planned; the load-time warnings become notes."""
    from uavguide.laws.hgvf import primitives_for
    from uavguide.mission.loader import mission_from_data
    from uavguide.paths.dubins_airplane import DubinsPlanError

    mission = mission_from_data(result.mission, f"{display} (imported)")
    try:
        primitives_for(mission, mission.initial_state)
    except DubinsPlanError as exc:
        raise MissionError(display, [f"{display}: the imported waypoints cannot be joined by Dubins-airplane paths: "
                                     f"{_clean(str(exc))}"]) from None
    from uavguide.mission.checks import mission_warnings

    result.notes += [f"warning: {w.code}: {w.text}" for w in mission_warnings(mission)]


# ------------------------------------------------------------------------------ export


def _path_points_ned(mission: Mission) -> tuple[list[tuple[float, float, float]], list[str]]:
    """(north, east, down) points of the mission's path, and notes on how they were taken."""
    import numpy as np

    notes: list[str] = []
    path = mission.path
    if path.type == "waypoints":
        pts = [(float(n), float(e), -float(alt)) for n, e, alt in path.waypoints_m]
        if path.headings_deg is not None:
            notes.append("path.headings_deg not exported (the formats have no headings)")
        if path.closed:
            pts.append(pts[0])
            notes.append("closed path: the first waypoint is repeated at the end (an import flies it once, open)")
        return pts, notes
    from uavguide.laws.npfg import path_query_for

    q = path_query_for(mission)
    if q.length_m is not None:
        s = np.linspace(0.0, float(q.length_m), int(min(MAX_EXPORT_POINTS, max(16, q.length_m / 10.0 + 1))))
    else:
        init = next(iter(mission.initial_states_map().values()))
        s0 = q.nearest(init.north_m, init.east_m, init.down_m).s_m
        reach = min(MAX_EXPORT_REACH_M, mission.sim.duration_s * mission.airframe.airspeed_m_s)
        s = s0 + np.linspace(0.0, reach, int(min(MAX_EXPORT_POINTS, max(16, reach / 10.0 + 1))))
        notes.append(f"unbounded {path.type}: sampled for {reach:.0f} m from the point nearest the initial state")
    pts = []
    for si in s:
        p = q.at(float(si))
        pts.append((p.north_m, p.east_m, p.down_m))
    if q.closed:
        pts[-1] = pts[0]
    frame = getattr(path, "frame", None)
    if frame is not None and tuple(frame.velocity_m_s) != (0.0, 0.0):
        notes.append("the path's frame moves: exported where it is at t = 0")
    notes.append(f"{path.type} path sampled at {len(pts)} points")
    return pts, notes


def export_mission(mission: Mission, fmt: str) -> tuple[str, list[str]]:
    """(text, notes): ``mission``'s path in format ``fmt`` (plan, geojson or kml) with its home."""
    from uavguide.geometry.geodesy import ned_to_geodetic

    if fmt not in EXPORT_FORMATS:
        raise UavguideError(f"export format must be one of {', '.join(EXPORT_FORMATS)} (got {fmt!r})")
    pts, notes = _path_points_ned(mission)
    h = mission.home
    lat, lon, alt = ned_to_geodetic([p[0] for p in pts], [p[1] for p in pts], [p[2] for p in pts],
                                    h.lat_deg, h.lon_deg, h.alt_msl_m)
    geo = [(float(a), float(b), float(c)) for a, b, c in zip(lat, lon, alt)]
    va = mission.airframe.airspeed_m_s
    if fmt == "plan":
        items = [{"autoContinue": True, "command": DO_CHANGE_SPEED, "doJumpId": 1, "frame": FRAME_MISSION,
                  "params": [0, va, -1, 0, 0, 0, 0], "type": "SimpleItem"}]
        for i, (la, lo, al) in enumerate(geo):
            rel = al - h.alt_msl_m
            items.append({"AMSLAltAboveTerrain": None, "Altitude": rel, "AltitudeMode": 0, "autoContinue": True,
                          "command": NAV_WAYPOINT, "doJumpId": i + 2, "frame": FRAME_RELATIVE,
                          "params": [0, 0, 0, None, la, lo, rel], "type": "SimpleItem"})
        plan = {"fileType": "Plan", "version": 1, "groundStation": "uavguide",
                "mission": {"version": 2, "firmwareType": 0, "vehicleType": 1, "cruiseSpeed": va, "hoverSpeed": 5,
                            "globalPlanAltitudeMode": 0, "items": items,
                            "plannedHomePosition": [h.lat_deg, h.lon_deg, h.alt_msl_m]},
                "geoFence": {"circles": [], "polygons": [], "version": 2},
                "rallyPoints": {"points": [], "version": 2}}
        return json.dumps(plan, indent=2) + "\n", notes
    if fmt == "geojson":
        fc = {"type": "FeatureCollection",
              "features": [
                  {"type": "Feature", "properties": {"role": "home", "name": "home"},
                   "geometry": {"type": "Point", "coordinates": [h.lon_deg, h.lat_deg, h.alt_msl_m]}},
                  {"type": "Feature",
                   "properties": {"name": mission.name, "path_type": mission.path.type, "airspeed_m_s": va,
                                  "altitudes": "metres above mean sea level"},
                   "geometry": {"type": "LineString", "coordinates": [[lo, la, al] for la, lo, al in geo]}}]}
        return json.dumps(fc, indent=1) + "\n", notes
    ns = "http://www.opengis.net/kml/2.2"
    ET.register_namespace("", ns)
    kml = ET.Element(f"{{{ns}}}kml")
    doc = ET.SubElement(kml, f"{{{ns}}}Document")
    ET.SubElement(doc, f"{{{ns}}}name").text = mission.name

    def placemark(name: str, kind: str, coords: list[tuple[float, float, float]]) -> None:
        pm = ET.SubElement(doc, f"{{{ns}}}Placemark")
        ET.SubElement(pm, f"{{{ns}}}name").text = name
        g = ET.SubElement(pm, f"{{{ns}}}{kind}")
        ET.SubElement(g, f"{{{ns}}}altitudeMode").text = "absolute"
        ET.SubElement(g, f"{{{ns}}}coordinates").text = " ".join(f"{lo!r},{la!r},{al!r}" for la, lo, al in coords)

    placemark("home", "Point", [(h.lat_deg, h.lon_deg, h.alt_msl_m)])
    placemark(mission.name, "LineString", geo)
    return ET.tostring(kml, encoding="unicode", xml_declaration=True) + "\n", notes

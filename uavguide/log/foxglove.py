"""Foxglove messages of the log: the 3-D scene, the planned path on the map, their frames.

Frames (Foxglove's 3-D panel is right-handed with z up, the ROS REP-103 convention; its
map and LocationFix alignment use an east-north-up frame, ``enuFrameId``):

* ``map`` (:data:`MAP_FRAME`): **ENU** about the mission's home point: x east, y north,
  z up, metres.  A state's NED position (north_m, east_m, down_m) is the point
  (east_m, north_m, -down_m) here.  Shared by every run of a log.
* ``<run>/aircraft`` (:func:`aircraft_frame`): the body frame in **FLU** (x forward, y left,
  z up), the REP-103 body convention; the body frame of uavguide's states is FRD (x forward,
  y right, z down).  Its rotation in ``map`` is
  ``q_map_aircraft = q(NED->ENU) * q_ned_frd(roll, pitch, yaw) * q(FRD->FLU)``, where
  ``q_ned_frd`` is the Z-Y-X Euler rotation of the state, NED->ENU is the half turn about
  (1, 1, 0)/sqrt(2) (swap x and y, negate z) and FRD->FLU the half turn about x.  So a
  yaw of +90 deg (heading east) turns the aircraft's x axis to map +x (east), a positive
  pitch raises the nose (+z), and a positive roll (right wing down) raises the left wing.

Messages (JSON, schema encoding ``jsonschema``, named as Foxglove documents them so its
panels recognise them):

* ``foxglove.FrameTransform``: ``timestamp {sec, nsec}``, ``parent_frame_id`` (``map``),
  ``child_frame_id`` (``<run>/aircraft``), ``translation {x, y, z}`` (m), ``rotation
  {x, y, z, w}`` (a unit quaternion).
* ``foxglove.SceneUpdate``: ``deletions`` (none) and ``entities``: the entity ``path`` in
  ``map`` (one ``LinePrimitive`` line strip per polyline of the path) and the entity
  ``aircraft`` in the aircraft frame, ``frame_locked`` so it moves with the frame (an arrow
  along +x and cubes for fuselage, wing and tail, :data:`AIRCRAFT_SCALE` times the size of
  the 1.2 m span model so it shows at the scale of a path).  Lifetime zero: they stay.
* ``foxglove.GeoJSON``: ``{"geojson": text}``, the text a FeatureCollection with one
  LineString feature per polyline, coordinates ``[longitude_deg, latitude_deg,
  altitude_msl_m]`` (RFC 7946 order), a ``name`` and a ``style`` the Map panel uses.

The path is drawn as it is at the run's start: a path on a moving frame (``frame`` with a
velocity) moves away from it during the flight.
"""

from __future__ import annotations

import json
import math
from typing import Any, Iterable, Sequence
from urllib.parse import quote

import numpy as np

from uavguide.geometry.rotations import euler_to_quaternion, quaternion_multiply

MAP_FRAME = "map"
FRAME_TRANSFORM_SCHEMA_NAME = "foxglove.FrameTransform"
SCENE_UPDATE_SCHEMA_NAME = "foxglove.SceneUpdate"
GEOJSON_SCHEMA_NAME = "foxglove.GeoJSON"
#: the drawn aircraft is this many times the size of the real one (1.2 m span)
AIRCRAFT_SCALE = 4.0
#: the path drawn in the scene and on the map keeps at most this many points in all
PATH_MAX_POINTS = 4000
#: half the side of the square searched for an unbounded 2-D curve (a line, a sinusoid)
UNBOUNDED_HALF_SPAN_M = 1500.0
PATH_COLOR_HEX = "#e040fb"
_PATH_RGBA = {"r": 0.878, "g": 0.251, "b": 0.984, "a": 1.0}
_S = math.sqrt(0.5)


def run_segment(run: str) -> str:
    """A run name as one topic / frame segment: ``[A-Za-z0-9_.-]`` kept, the rest %-escaped
    (so two run names never share a topic)."""
    return quote(str(run), safe="-_.")


def aircraft_frame(run: str) -> str:
    """The FLU body frame of ``run``'s aircraft: ``<run>/aircraft``."""
    return run_segment(run) + "/aircraft"


# --------------------------------------------------------------------------- rotations

_Q_ENU_FROM_NED = (0.0, _S, _S, 0.0)     # half turn about (1, 1, 0)/sqrt(2)
_Q_FRD_FROM_FLU = (0.0, 1.0, 0.0, 0.0)   # half turn about x


def quaternion_map_aircraft(roll_rad: float, pitch_rad: float, yaw_rad: float
                            ) -> tuple[float, float, float, float]:
    """(x, y, z, w) of the FLU aircraft frame in the ENU map frame, from the state's Z-Y-X
    Euler angles (NED/FRD; see the module docstring).  Unit length."""
    q_ned_frd = euler_to_quaternion(roll_rad, pitch_rad, yaw_rad)
    w, x, y, z = quaternion_multiply(quaternion_multiply(_Q_ENU_FROM_NED, q_ned_frd), _Q_FRD_FROM_FLU)
    if w < 0.0:                      # one of the two equal quaternions: w >= 0
        w, x, y, z = -w, -x, -y, -z
    return x, y, z, w


# --------------------------------------------------------------------------- schemas

def _time_schema(description: str) -> dict[str, Any]:
    return {"type": "object", "title": "time", "description": description,
            "properties": {"sec": {"type": "integer", "minimum": 0},
                           "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}}}


def _duration_schema(description: str) -> dict[str, Any]:
    return {"type": "object", "title": "duration", "description": description,
            "properties": {"sec": {"type": "integer"},
                           "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}}}


def _xyz_schema(title: str, description: str) -> dict[str, Any]:
    return {"title": title, "type": "object", "description": description,
            "properties": {k: {"type": "number", "description": f"{k} coordinate (m)"} for k in "xyz"},
            "required": ["x", "y", "z"]}


def _quaternion_schema(description: str) -> dict[str, Any]:
    return {"title": "foxglove.Quaternion", "type": "object", "description": description,
            "properties": {k: {"type": "number", "description": f"{k} value"} for k in "xyzw"},
            "required": ["x", "y", "z", "w"]}


def _pose_schema(description: str) -> dict[str, Any]:
    return {"title": "foxglove.Pose", "type": "object", "description": description,
            "properties": {"position": _xyz_schema("foxglove.Vector3", "Point denoting position in 3D space"),
                           "orientation": _quaternion_schema("Quaternion denoting orientation in 3D space")},
            "required": ["position", "orientation"]}


def _color_schema(description: str) -> dict[str, Any]:
    return {"title": "foxglove.Color", "type": "object", "description": description,
            "properties": {k: {"type": "number", "minimum": 0, "maximum": 1,
                               "description": f"{name} value between 0 and 1"}
                           for k, name in (("r", "Red"), ("g", "Green"), ("b", "Blue"), ("a", "Alpha"))},
            "required": ["r", "g", "b", "a"]}


def frame_transform_schema() -> dict[str, Any]:
    """JSON schema of ``foxglove.FrameTransform`` (Foxglove's documented fields)."""
    return {
        "title": FRAME_TRANSFORM_SCHEMA_NAME,
        "description": "A transform between two reference frames in 3D space (here: the FLU "
                       "aircraft frame in the ENU map frame about the home point)",
        "type": "object",
        "properties": {
            "timestamp": _time_schema("Timestamp of transform"),
            "parent_frame_id": {"type": "string", "description": "Name of the parent frame"},
            "child_frame_id": {"type": "string", "description": "Name of the child frame"},
            "translation": _xyz_schema("foxglove.Vector3", "Translation component of the transform (m)"),
            "rotation": _quaternion_schema("Rotation component of the transform"),
        },
        "required": ["timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"],
    }


def geojson_schema() -> dict[str, Any]:
    """JSON schema of ``foxglove.GeoJSON``."""
    return {"title": GEOJSON_SCHEMA_NAME, "description": "GeoJSON data for annotating maps",
            "type": "object",
            "properties": {"geojson": {"type": "string",
                                       "description": "GeoJSON data encoded as a UTF-8 string"}},
            "required": ["geojson"]}


def scene_update_schema() -> dict[str, Any]:
    """JSON schema of ``foxglove.SceneUpdate`` (the primitives this log uses in detail)."""
    arrow = {"title": "foxglove.ArrowPrimitive", "type": "object",
             "description": "A primitive representing an arrow",
             "properties": {"pose": _pose_schema("Position of the arrow's tail and orientation of the "
                                                 "arrow. Identity orientation means the arrow points "
                                                 "in the +x direction."),
                            "shaft_length": {"type": "number", "description": "Length of the arrow shaft"},
                            "shaft_diameter": {"type": "number", "description": "Diameter of the arrow shaft"},
                            "head_length": {"type": "number", "description": "Length of the arrow head"},
                            "head_diameter": {"type": "number", "description": "Diameter of the arrow head"},
                            "color": _color_schema("Color of the arrow")},
             "required": ["pose", "shaft_length", "shaft_diameter", "head_length", "head_diameter",
                          "color"]}
    cube = {"title": "foxglove.CubePrimitive", "type": "object",
            "description": "A primitive representing a cube or rectangular prism",
            "properties": {"pose": _pose_schema("Position of the center of the cube and orientation of "
                                                "the cube"),
                           "size": _xyz_schema("foxglove.Vector3", "Size of the cube along each axis"),
                           "color": _color_schema("Color of the cube")},
            "required": ["pose", "size", "color"]}
    line = {"title": "foxglove.LinePrimitive", "type": "object",
            "description": "A primitive representing a series of points connected by lines",
            "properties": {
                "type": {"title": "foxglove.LineType", "description": "Drawing primitive to use for lines",
                         "oneOf": [{"title": "LINE_STRIP", "const": 0}, {"title": "LINE_LOOP", "const": 1},
                                   {"title": "LINE_LIST", "const": 2}]},
                "pose": _pose_schema("Origin of lines relative to reference frame"),
                "thickness": {"type": "number", "minimum": 0, "description": "Line thickness"},
                "scale_invariant": {"type": "boolean", "description": "Whether thickness is a fixed size "
                                                                     "in screen pixels (true)"},
                "points": {"type": "array", "items": _xyz_schema("foxglove.Point3", "Point in 3D space"),
                           "description": "Points along the line"},
                "color": _color_schema("Solid color to use for the whole line"),
                "colors": {"type": "array", "items": _color_schema("Per-point color"),
                           "description": "Per-point colors (empty: use color)"},
                "indices": {"type": "array", "items": {"type": "integer", "minimum": 0},
                            "description": "Indices into points and colors (empty: no indexing)"}},
            "required": ["type", "pose", "thickness", "scale_invariant", "points", "color", "colors",
                         "indices"]}
    other = {"type": "object"}
    entity = {
        "title": "foxglove.SceneEntity", "type": "object",
        "description": "A visual element in a 3D scene. An entity may be composed of multiple "
                       "primitives which all share the same frame of reference.",
        "properties": {
            "timestamp": _time_schema("Timestamp of the entity"),
            "frame_id": {"type": "string", "description": "Frame of reference"},
            "id": {"type": "string", "description": "Identifier for the entity; it replaces any prior "
                                                    "entity on the same topic with the same id"},
            "lifetime": _duration_schema("Length of time (relative to timestamp) after which the entity "
                                         "is removed; zero: it stays"),
            "frame_locked": {"type": "boolean", "description": "Whether the entity follows the frame "
                                                               "frame_id as it moves (true)"},
            "metadata": {"type": "array", "items": {
                "title": "foxglove.KeyValuePair", "type": "object",
                "properties": {"key": {"type": "string"}, "value": {"type": "string"}},
                "required": ["key", "value"]}, "description": "Additional user-provided metadata"},
            "arrows": {"type": "array", "items": arrow, "description": "Arrow primitives"},
            "cubes": {"type": "array", "items": cube, "description": "Cube primitives"},
            "spheres": {"type": "array", "items": other, "description": "Sphere primitives"},
            "cylinders": {"type": "array", "items": other, "description": "Cylinder primitives"},
            "lines": {"type": "array", "items": line, "description": "Line primitives"},
            "triangles": {"type": "array", "items": other, "description": "Triangle list primitives"},
            "texts": {"type": "array", "items": other, "description": "Text primitives"},
            "models": {"type": "array", "items": other, "description": "Model primitives"},
        },
        "required": ["timestamp", "frame_id", "id", "lifetime", "frame_locked", "metadata", "arrows",
                     "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models"],
    }
    deletion = {"title": "foxglove.SceneEntityDeletion", "type": "object",
                "description": "Command to remove previously published entities",
                "properties": {"timestamp": _time_schema("Only matching entities earlier than this "
                                                         "timestamp are deleted"),
                               "type": {"title": "foxglove.SceneEntityDeletionType",
                                        "oneOf": [{"title": "MATCHING_ID", "const": 0},
                                                  {"title": "ALL", "const": 1}]},
                               "id": {"type": "string"}},
                "required": ["timestamp", "type", "id"]}
    return {"title": SCENE_UPDATE_SCHEMA_NAME, "description": "An update to the entities displayed in "
                                                              "a 3D scene",
            "type": "object",
            "properties": {"deletions": {"type": "array", "items": deletion,
                                         "description": "Scene entities to delete"},
                           "entities": {"type": "array", "items": entity,
                                        "description": "Scene entities to add or replace"}},
            "required": ["deletions", "entities"]}


# --------------------------------------------------------------------------- payloads

FRAME_TRANSFORM_TEMPLATE = ('{"timestamp":{"sec":%d,"nsec":%d},"parent_frame_id":"' + MAP_FRAME
                            + '","child_frame_id":%s,"translation":{"x":%r,"y":%r,"z":%r},'
                            '"rotation":{"x":%r,"y":%r,"z":%r,"w":%r}}')


def frame_transform_text(time_ns: int, child_frame_json: str, north_m: float, east_m: float,
                         down_m: float, roll_rad: float, pitch_rad: float, yaw_rad: float) -> str | None:
    """The JSON text of a FrameTransform at ``time_ns`` (UNIX ns); None if a value is not
    finite.  ``child_frame_json`` is the frame name already as JSON text (quoted)."""
    vals = (north_m, east_m, down_m, roll_rad, pitch_rad, yaw_rad)
    total = sum(vals)
    if total - total != 0.0:
        return None
    x, y, z, w = quaternion_map_aircraft(roll_rad, pitch_rad, yaw_rad)
    sec, nsec = divmod(time_ns, 1_000_000_000)
    return FRAME_TRANSFORM_TEMPLATE % (sec, nsec, child_frame_json, float(east_m), float(north_m),
                                       -float(down_m) + 0.0, x, y, z, w)


def _pose(x: float = 0.0, y: float = 0.0, z: float = 0.0) -> dict[str, Any]:
    return {"position": {"x": x, "y": y, "z": z}, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}


def _entity(time_ns: int, frame_id: str, entity_id: str, frame_locked: bool, **primitives) -> dict[str, Any]:
    sec, nsec = divmod(time_ns, 1_000_000_000)
    e = {"timestamp": {"sec": sec, "nsec": nsec}, "frame_id": frame_id, "id": entity_id,
         "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": frame_locked, "metadata": []}
    for kind in ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models"):
        e[kind] = primitives.get(kind, [])
    return e


def _cube(x: float, y: float, z: float, sx: float, sy: float, sz: float, rgba) -> dict[str, Any]:
    k = AIRCRAFT_SCALE
    return {"pose": _pose(k * x, k * y, k * z), "size": {"x": k * sx, "y": k * sy, "z": k * sz},
            "color": dict(zip("rgba", rgba))}


def scene_aircraft_text(time_ns: int, run: str) -> str:
    """A SceneUpdate holding the entity ``aircraft`` in ``run``'s aircraft frame (FLU)."""
    k = AIRCRAFT_SCALE
    body, wing, tail = (0.85, 0.85, 0.9, 1.0), (0.2, 0.45, 0.9, 1.0), (0.9, 0.3, 0.2, 1.0)
    cubes = [_cube(0.0, 0.0, 0.0, 0.9, 0.1, 0.1, body),          # fuselage along x (forward)
             _cube(0.05, 0.0, 0.03, 0.2, 1.2, 0.02, wing),       # wing, span along y (left)
             _cube(-0.42, 0.0, 0.0, 0.12, 0.4, 0.015, tail),     # tail plane
             _cube(-0.42, 0.0, 0.08, 0.12, 0.015, 0.16, tail)]   # fin, up (+z)
    arrow = {"pose": _pose(0.45 * k), "shaft_length": 0.6 * k, "shaft_diameter": 0.04 * k,
             "head_length": 0.2 * k, "head_diameter": 0.1 * k, "color": {"r": 1.0, "g": 0.8, "b": 0.1, "a": 1.0}}
    ent = _entity(time_ns, aircraft_frame(run), "aircraft", True, arrows=[arrow], cubes=cubes)
    return json.dumps({"deletions": [], "entities": [ent]}, separators=(",", ":"), allow_nan=False)


def scene_path_text(time_ns: int, polylines_ned: Iterable[np.ndarray]) -> str:
    """A SceneUpdate holding the entity ``path`` in ``map``: a line strip per polyline."""
    lines = []
    for pl in polylines_ned:
        pts = [{"x": round(float(e), 3), "y": round(float(n), 3), "z": round(-float(d), 3) + 0.0}
               for n, e, d in pl]
        lines.append({"type": 0, "pose": _pose(), "thickness": 3.0, "scale_invariant": True,
                      "points": pts, "color": dict(_PATH_RGBA), "colors": [], "indices": []})
    ent = _entity(time_ns, MAP_FRAME, "path", False, lines=lines)
    return json.dumps({"deletions": [], "entities": [ent]}, separators=(",", ":"), allow_nan=False)


def geojson_text(polylines_ned: Iterable[np.ndarray], home_lat_lon_alt: Sequence[float],
                 name: str = "planned path") -> str:
    """A ``foxglove.GeoJSON`` message: the polylines placed about the home point (WGS-84)."""
    from uavguide.geometry.geodesy import ned_to_geodetic

    lat0, lon0, alt0 = (float(v) for v in home_lat_lon_alt)
    features = []
    for pl in polylines_ned:
        lat, lon, alt = ned_to_geodetic(pl[:, 0], pl[:, 1], pl[:, 2], lat0, lon0, alt0)
        coords = [[round(float(lo), 8), round(float(la), 8), round(float(al), 2)]
                  for la, lo, al in zip(np.atleast_1d(lat), np.atleast_1d(lon), np.atleast_1d(alt))]
        features.append({"type": "Feature",
                         "properties": {"name": name, "style": {"color": PATH_COLOR_HEX, "weight": 3,
                                                                "opacity": 0.9}},
                         "geometry": {"type": "LineString", "coordinates": coords}})
    text = json.dumps({"type": "FeatureCollection", "features": features}, separators=(",", ":"),
                      allow_nan=False)
    return json.dumps({"geojson": text}, separators=(",", ":"))


# --------------------------------------------------------------------------- the path, sampled

def _finite_polylines(polylines) -> list[np.ndarray]:
    out = []
    for pl in polylines:
        a = np.asarray(pl, float)
        if a.ndim != 2 or a.shape[1] != 3:
            raise ValueError(f"a path polyline must be (N, 3) north/east/down metres, got shape {a.shape}")
        a = a[np.all(np.isfinite(a), axis=1)]
        if len(a) >= 2:
            out.append(a)
    return out


def thin_polylines(polylines, max_points: int = PATH_MAX_POINTS) -> list[np.ndarray]:
    """Finite (N, 3) polylines with at most ``max_points`` points in all (every k-th point,
    each polyline's ends kept)."""
    pls = _finite_polylines(polylines)
    total = sum(len(p) for p in pls)
    if total <= max_points or total == 0:
        return pls
    step = math.ceil(total / max(max_points - 2 * len(pls), 1))
    out = []
    for p in pls:
        idx = np.unique(np.r_[np.arange(0, len(p), step), len(p) - 1])
        out.append(p[idx])
    return out


def path_polylines_ned(path_spec: dict[str, Any], geometry_ned_m: list | None = None, *,
                       center_ne_m: Sequence[float] = (0.0, 0.0),
                       half_span_m: float = UNBOUNDED_HALF_SPAN_M, t_s: float = 0.0,
                       max_points: int = PATH_MAX_POINTS) -> list[np.ndarray]:
    """The planned path as (N, 3) NED polylines (m), for the map and the 3-D scene.

    ``geometry_ned_m`` (a 3-D law's polylines, :func:`uavguide.guidance.base.law_geometry_ned`,
    or ``meta["geometry_ned_m"][run]``) is taken as it is; otherwise the 2-D curve of
    ``path_spec`` at ``t_s`` is traced (the plots' marching squares, vertices on the curve) at
    the path's altitude: over the curve's own extent when it has one, else over the square of
    half side ``half_span_m`` about ``center_ne_m`` (e.g. the run's start), narrowed to what it
    finds there.  Thinned to ``max_points`` in all."""
    if geometry_ned_m:
        return thin_polylines(geometry_ned_m, max_points)
    from uavguide.metrics import curve_polyline_ne
    from uavguide.paths.spec import path_from_spec

    path = path_from_spec(path_spec)
    down = -float(path.altitude_m)
    hint = path.curve.extent_hint()
    if hint is not None:
        xs = np.array([hint[0], hint[0], hint[1], hint[1]], float)
        ys = np.array([hint[2], hint[3], hint[2], hint[3]], float)
        n, e = path.frame.to_world(xs, ys, t_s)
        pad = max(0.05 * max(float(np.ptp(n)), float(np.ptp(e))), 1.0)
        bounds = (float(n.min()) - pad, float(n.max()) + pad, float(e.min()) - pad, float(e.max()) + pad)
        lines = curve_polyline_ne(path, t_s, bounds)
    else:
        cn, ce = (float(v) for v in center_ne_m)
        h = float(half_span_m)
        bounds = (cn - h, cn + h, ce - h, ce + h)
        lines = curve_polyline_ne(path, t_s, bounds)
        pts = np.concatenate(lines) if lines else np.zeros((0, 2))
        if len(pts):             # a closed curve much smaller than the square: trace it finer
            span = max(float(np.ptp(pts[:, 0])), float(np.ptp(pts[:, 1])))
            if span < 0.25 * h:
                pad = max(0.1 * span, 1.0)
                bounds = (float(pts[:, 0].min()) - pad, float(pts[:, 0].max()) + pad,
                          float(pts[:, 1].min()) - pad, float(pts[:, 1].max()) + pad)
                lines = curve_polyline_ne(path, t_s, bounds)
    return thin_polylines([np.column_stack([pl[:, 0], pl[:, 1], np.full(len(pl), down)]) for pl in lines],
                          max_points)


__all__ = [
    "MAP_FRAME", "aircraft_frame", "run_segment", "quaternion_map_aircraft", "path_polylines_ned",
    "thin_polylines", "frame_transform_schema", "scene_update_schema", "geojson_schema",
    "frame_transform_text", "scene_aircraft_text", "scene_path_text", "geojson_text",
    "FRAME_TRANSFORM_SCHEMA_NAME", "SCENE_UPDATE_SCHEMA_NAME", "GEOJSON_SCHEMA_NAME",
]

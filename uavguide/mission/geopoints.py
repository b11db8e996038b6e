"""Lat/lon points in a mission's path, converted to the mission's local NED frame.

Wherever a mission's ``path`` gives a point in metres, it may give it geodetically instead,
as a mapping in place of the list:

* a 3-D point ``[north, east, altitude]`` (``waypoints_m`` entries, a ``primitives`` line's
  ``start_m``) as ``{lat_deg: 53.2, lon_deg: 6.56, alt_m: 60}``; ``alt_m`` is the height
  above the mission's ``home`` (metres, like every altitude of a mission), required;
* a 2-D point ``[north, east]`` (a ``primitives`` helix's ``center_m``; a 2-D path's
  ``frame.origin_m``, a ``line``'s ``point_m``, a ``circle``'s or ``ellipse``'s ``center_m``)
  as ``{lat_deg: 53.2, lon_deg: 6.56}`` (no ``alt_m``: the path gives the height).

The point is converted about ``home`` (``home.lat_deg``, ``home.lon_deg``, ``home.alt_msl_m``)
on the WGS-84 ellipsoid by pymap3d (:func:`uavguide.geometry.geodesy.geodetic_to_ned`), the
conversion the companion daemon applies to the vehicle's own GPS position, so the aircraft
is guided to the point where its GPS says the point is.  A 3-D point is the NED point of
(lat, lon, home altitude + alt_m), its altitude ``-down``: over the flat local frame this
includes the Earth's curvature (a point 1 km from home at alt_m 60 sits 0.08 m lower in the
frame, at 5 km 2 m lower).  A 2-D point is the north/east of (lat, lon) at home's altitude.
A 2-D path's point (``point_m``, ``center_m``) is in the path frame: a lat/lon point there
is where the point is at t = 0, carried into the frame through ``frame.origin_m`` (itself
metres or lat/lon) and ``frame.rotation_deg``.

A point farther than :data:`MAX_GEO_DISTANCE_M` (50 km) from home is refused: the local
frame is a flat tangent plane, and a point that far is more likely a wrong home than a plan.

The mission keeps the converted metres (``Mission.to_dict()`` and ``path_spec()`` give
metres), so a log, or the SITL child that rebuilds the mission from ``to_dict()``, flies the
same path whatever reads it.  Pure: no I/O.
"""

from __future__ import annotations

import math
from typing import Any

from uavguide.names import PATH_TYPES_2D

#: The farthest a lat/lon point may be from the mission's home (horizontal, metres).
MAX_GEO_DISTANCE_M = 50_000.0
#: Largest |alt_m| of a lat/lon point (metres above home; the schema's bound on any magnitude).
MAX_GEO_ALT_M = 1e6
GEO_KEYS_3D = ("lat_deg", "lon_deg", "alt_m")
GEO_KEYS_2D = ("lat_deg", "lon_deg")
#: 2-D path type -> its point fields given in the path frame
FRAME_POINTS = {"line": ("point_m",), "circle": ("center_m",), "ellipse": ("center_m",)}

Loc = tuple[Any, ...]
Problem = tuple[Loc, str]

__all__ = ["MAX_GEO_DISTANCE_M", "has_geo_points", "path_points_to_metres"]


def _is_geo(v: Any) -> bool:
    return isinstance(v, dict)


def has_geo_points(path: Any) -> bool:
    """Whether a raw ``path`` mapping gives any point as a lat/lon mapping."""
    if not isinstance(path, dict):
        return False
    if any(_is_geo(path.get(k)) for k in ("point_m", "center_m")):
        return True
    frame = path.get("frame")
    if isinstance(frame, dict) and _is_geo(frame.get("origin_m")):
        return True
    wps = path.get("waypoints_m")
    if isinstance(wps, list) and any(_is_geo(w) for w in wps):
        return True
    segs = path.get("segments")
    return isinstance(segs, list) and any(
        isinstance(s, dict) and (_is_geo(s.get("start_m")) or _is_geo(s.get("center_m"))) for s in segs)


def _show(v: Any) -> str:
    text = f"{v:g}" if isinstance(v, float) else repr(v)
    return text if len(text) <= 60 else text[:57] + "..."


def _number(v: Any, loc: Loc, lo: float, hi: float, problems: list[Problem]) -> float | None:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        problems.append((loc, f"must be a number (got {_show(v)})"))
        return None
    if isinstance(v, float) and not math.isfinite(v):      # an int of any size compares exactly below
        problems.append((loc, f"must be a finite number (got {_show(v)})"))
        return None
    if v < lo:
        problems.append((loc, f"must be >= {lo:g} (got {_show(v)})"))
        return None
    if v > hi:
        problems.append((loc, f"must be <= {hi:g} (got {_show(v)})"))
        return None
    return float(v)


def _read_geo(point: dict, loc: Loc, three_d: bool, problems: list[Problem]) -> tuple[float, ...] | None:
    """(lat, lon[, alt]) of a well-formed lat/lon mapping, else None with its problems added."""
    keys = GEO_KEYS_3D if three_d else GEO_KEYS_2D
    n0 = len(problems)
    for key in point:
        if key not in keys:
            what = ("unknown field (allowed: " + ", ".join(keys) + ")") if key != "alt_m" else \
                "a 2-D point takes no alt_m (the path sets the height): give {lat_deg, lon_deg}"
            problems.append((loc + (key,), what))
    values = []
    for key, lo, hi in (("lat_deg", -90.0, 90.0), ("lon_deg", -180.0, 180.0),
                        ("alt_m", -MAX_GEO_ALT_M, MAX_GEO_ALT_M))[:len(keys)]:
        if key not in point:
            hint = "height above home, metres" if key == "alt_m" else "a lat/lon point is {" + ", ".join(keys) + "}"
            problems.append((loc + (key,), f"field required ({hint})"))
            continue
        values.append(_number(point[key], loc + (key,), lo, hi, problems))
    if len(problems) > n0 or None in values:
        return None
    return tuple(values)  # type: ignore[arg-type]


class _Converter:
    def __init__(self, home: tuple[float, float, float] | None):
        self.home = home
        self.problems: list[Problem] = []

    def _ned(self, lat: float, lon: float, alt_above_home_m: float) -> tuple[float, float, float]:
        from uavguide.geometry.geodesy import geodetic_to_ned

        lat0, lon0, h0 = self.home  # type: ignore[misc]
        n, e, d = geodetic_to_ned(lat, lon, h0 + alt_above_home_m, lat0, lon0, h0)
        return float(n), float(e), float(d)

    def _far(self, n: float, e: float, loc: Loc) -> bool:
        dist = math.hypot(n, e)
        if math.isfinite(dist) and dist <= MAX_GEO_DISTANCE_M:
            return False
        lat0, lon0, _ = self.home  # type: ignore[misc]
        self.problems.append((loc, f"is {dist / 1000.0:.1f} km from home ({lat0:g}, {lon0:g}): a lat/lon point "
                                   f"may be at most {MAX_GEO_DISTANCE_M / 1000.0:g} km from home (check the point "
                                   "and home)"))
        return True

    def point3(self, v: Any, loc: Loc) -> Any:
        """[north, east, altitude] of a 3-D lat/lon point; anything else is returned unchanged."""
        if not _is_geo(v):
            return v
        got = _read_geo(v, loc, True, self.problems)
        if got is None or self.home is None:
            return [0.0, 0.0, 0.0]        # a placeholder: the problem (or home's) is reported
        n, e, d = self._ned(*got)
        if self._far(n, e, loc):
            return [0.0, 0.0, 0.0]
        return [n, e, -d]

    def point2(self, v: Any, loc: Loc) -> Any:
        """[north, east] (world) of a 2-D lat/lon point; anything else is returned unchanged."""
        if not _is_geo(v):
            return v
        got = _read_geo(v, loc, False, self.problems)
        if got is None or self.home is None:
            return [0.0, 0.0]
        n, e, _ = self._ned(got[0], got[1], 0.0)
        if self._far(n, e, loc):
            return [0.0, 0.0]
        return [n, e]


def _pair(v: Any) -> tuple[float, float] | None:
    if isinstance(v, (list, tuple)) and len(v) == 2 and all(
            isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v):
        return float(v[0]), float(v[1])
    return None


def path_points_to_metres(path: Any, home: tuple[float, float, float] | None,
                          loc: Loc = ("path",)) -> tuple[Any, list[Problem]]:
    """``(path, problems)``: a copy of the raw ``path`` mapping with every lat/lon point
    replaced by metres (see the module docstring), and the problems of the lat/lon points
    as (location, message) pairs, locations relative to the mission (``loc`` is the path's).

    ``home`` is (lat_deg, lon_deg, alt_msl_m), or None when the mission's home is invalid:
    then the points are only checked, and replaced by placeholders (the home's own problem is
    the one to report).  A point that is not a mapping is left for the schema to check."""
    if not has_geo_points(path):
        return path, []
    conv = _Converter(home)
    out = dict(path)
    kind = path.get("type")
    if kind == "waypoints" and isinstance(path.get("waypoints_m"), list):
        out["waypoints_m"] = [conv.point3(w, loc + ("waypoints_m", i)) for i, w in enumerate(path["waypoints_m"])]
    elif kind == "primitives" and isinstance(path.get("segments"), list):
        segs = []
        for i, seg in enumerate(path["segments"]):
            if isinstance(seg, dict) and (_is_geo(seg.get("start_m")) or _is_geo(seg.get("center_m"))):
                seg = dict(seg)
                if "start_m" in seg:
                    seg["start_m"] = conv.point3(seg["start_m"], loc + ("segments", i, "start_m"))
                if "center_m" in seg:
                    seg["center_m"] = conv.point2(seg["center_m"], loc + ("segments", i, "center_m"))
            segs.append(seg)
        out["segments"] = segs
    elif kind in PATH_TYPES_2D:
        frame = path.get("frame")
        origin: tuple[float, float] | None = (0.0, 0.0)
        rotation = 0.0
        if isinstance(frame, dict):
            frame = dict(frame)
            if "origin_m" in frame:
                frame["origin_m"] = conv.point2(frame["origin_m"], loc + ("frame", "origin_m"))
                origin = _pair(frame["origin_m"])
            r = frame.get("rotation_deg", 0.0)
            ok = isinstance(r, (int, float)) and not isinstance(r, bool) and math.isfinite(r)
            rotation = math.radians(float(r)) if ok else 0.0
            origin = origin if ok else None
            out["frame"] = frame
        elif frame is not None:
            origin = None                 # not a mapping: the schema says so
        for key in FRAME_POINTS.get(kind, ()):
            v = path.get(key)
            if not _is_geo(v):
                continue
            before = len(conv.problems)
            world = conv.point2(v, loc + (key,))
            if origin is None or conv.home is None or len(conv.problems) > before:
                out[key] = [0.0, 0.0]     # a placeholder: the problem is reported elsewhere
                continue
            dn, de = world[0] - origin[0], world[1] - origin[1]
            c, s = math.cos(rotation), math.sin(rotation)
            out[key] = [c * dn + s * de, -s * dn + c * de]      # the path frame at t = 0
    return out, conv.problems

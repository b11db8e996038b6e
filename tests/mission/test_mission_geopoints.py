"""Lat/lon points in a mission's path (``{lat_deg, lon_deg[, alt_m]}``), converted about home.

Checked against pymap3d called directly and against a hand computation of the WGS-84 meridian
arc, not against the loader's own numbers.
"""

from __future__ import annotations

import math

import pymap3d
import pytest
import yaml

from uavguide.errors import MissionError
from uavguide.mission.loader import load_mission_text, mission_from_data

HOME = (53.2194, 6.5665, 10.0)         # the schema's default home (Groningen)
BASE = {
    "name": "t", "model": "reduced",
    "initial_state": {"north_m": 0, "east_m": 0, "altitude_m": 50, "heading_deg": 0},
    "guidance": {"law": "hgvf"}, "sim": {"duration_s": 10},
}


def _mission(path: dict, **extra):
    return load_mission_text(yaml.safe_dump({**BASE, "path": path, **extra}), "m.yaml")


def _problems(path: dict, **extra) -> list[str]:
    with pytest.raises(MissionError) as info:
        _mission(path, **extra)
    return info.value.problems


def _waypoints(*points):
    return {"type": "waypoints", "waypoints_m": list(points)}


def test_a_lat_lon_waypoint_lands_where_pymap3d_puts_it():
    geo = {"lat_deg": 53.2294, "lon_deg": 6.5765, "alt_m": 60.0}
    m = _mission(_waypoints([0, 0, 50], geo))
    n, e, d = pymap3d.geodetic2ned(53.2294, 6.5765, HOME[2] + 60.0, *HOME)
    assert m.path.waypoints_m[1] == pytest.approx((n, e, -d), abs=1e-9)
    assert m.path.waypoints_m[0] == (0.0, 0.0, 50.0)


def test_a_hundredth_of_a_degree_of_latitude_is_the_meridian_arc():
    """0.01 deg north of home: the WGS-84 meridian radius of curvature M = a(1-e^2)/(1-e^2 sin^2 phi)^1.5
    at the middle latitude times the angle (written out here), about 1111.9 m (a sphere of 6371 km)."""
    m = _mission(_waypoints({"lat_deg": HOME[0] + 0.01, "lon_deg": HOME[1], "alt_m": 0.0}, [0, 500, 50]))
    n, e, alt = m.path.waypoints_m[0]
    a, f = 6378137.0, 1 / 298.257223563
    e2 = f * (2 - f)
    phi = math.radians(HOME[0] + 0.005)
    arc = a * (1 - e2) / (1 - e2 * math.sin(phi) ** 2) ** 1.5 * math.radians(0.01)
    assert n == pytest.approx(arc, abs=0.05)                  # 1112.9 m at 53.2 deg
    assert n == pytest.approx(6371000 * math.radians(0.01), rel=2e-3)
    assert abs(e) < 1e-6
    assert alt == pytest.approx(-n ** 2 / (2 * 6371000), abs=0.01)   # the curvature drop: -0.10 m at 1.1 km


def test_mixed_points_in_primitives_and_2d_paths():
    m = _mission({"type": "primitives", "segments": [
        {"kind": "line", "start_m": {"lat_deg": 53.2194, "lon_deg": 6.5665, "alt_m": 60}, "course_deg": 0,
         "length_m": 300},
        {"kind": "helix", "center_m": {"lat_deg": 53.222096, "lon_deg": 6.5674}, "radius_m": 60,
         "start_angle_deg": -90, "start_altitude_m": 60, "turn_deg": 180}]})
    line, helix = m.path.segments
    assert line.start_m == pytest.approx((0.0, 0.0, 60.0), abs=1e-9)
    n, e, _ = pymap3d.geodetic2ned(53.222096, 6.5674, HOME[2], *HOME)
    assert helix.center_m == pytest.approx((n, e), abs=1e-9)
    # a circle centre in a rotated, offset frame: the path-frame point r = R(rot)^T (p - origin), by hand
    rot = math.radians(30.0)
    m = load_mission_text(yaml.safe_dump({**BASE, "guidance": {"law": "gvf"}, "path": {
        "type": "circle", "radius_m": 80, "center_m": {"lat_deg": 53.2204, "lon_deg": 6.5685},
        "frame": {"origin_m": [100.0, -50.0], "rotation_deg": 30.0}}}), "c.yaml")
    n, e, _ = pymap3d.geodetic2ned(53.2204, 6.5685, HOME[2], *HOME)
    dn, de = n - 100.0, e + 50.0
    assert m.path.center_m == pytest.approx((math.cos(rot) * dn + math.sin(rot) * de,
                                             -math.sin(rot) * dn + math.cos(rot) * de), abs=1e-9)
    # and the frame origin itself as lat/lon
    m = load_mission_text(yaml.safe_dump({**BASE, "guidance": {"law": "gvf"}, "path": {
        "type": "line", "frame": {"origin_m": {"lat_deg": 53.2204, "lon_deg": 6.5685}}}}), "l.yaml")
    assert m.path.frame.origin_m == pytest.approx((n, e), abs=1e-9)


def test_the_conversion_is_about_the_missions_home():
    home = {"lat_deg": -33.9, "lon_deg": 151.2, "alt_msl_m": 40.0}
    m = _mission(_waypoints([0, 0, 50], {"lat_deg": -33.89, "lon_deg": 151.21, "alt_m": 70.0}), home=home)
    n, e, d = pymap3d.geodetic2ned(-33.89, 151.21, 110.0, -33.9, 151.2, 40.0)
    assert m.path.waypoints_m[1] == pytest.approx((n, e, -d), abs=1e-9)
    assert n > 1000 and e > 900            # north-east of a southern-hemisphere home


def test_to_dict_keeps_metres_and_round_trips_to_the_same_path():
    m = _mission(_waypoints([0, 0, 50], {"lat_deg": 53.2294, "lon_deg": 6.5765, "alt_m": 60.0}, [-300, 200, 55]))
    data = m.to_dict()
    assert all(isinstance(w, list) and len(w) == 3 for w in data["path"]["waypoints_m"])
    again = mission_from_data(data, "log")
    assert again.path_spec() == m.path_spec()
    assert again.to_dict() == data


@pytest.mark.parametrize("point, where, what", [
    ({"lat_deg": 95, "lon_deg": 6.5, "alt_m": 60}, "lat_deg", "must be <= 90 (got 95)"),
    ({"lat_deg": 53.2, "alt_m": 60}, "lon_deg", "field required"),
    ({"lat_deg": "53.2", "lon_deg": 6.5, "alt_m": 60}, "lat_deg", "must be a number (got '53.2')"),
    ({"lat_deg": 53.2, "lon_deg": True, "alt_m": 60}, "lon_deg", "must be a number (got True)"),
    ({"lat_deg": float("nan"), "lon_deg": 6.5, "alt_m": 60}, "lat_deg", "must be a finite number"),
    ({"lat_deg": 53.2, "lon_deg": -181, "alt_m": 60}, "lon_deg", "must be >= -180 (got -181)"),
    ({"lat_deg": 10 ** 400, "lon_deg": 6.5, "alt_m": 60}, "lat_deg", "must be <= 90 (got 1000"),
    ({"lat_deg": 53.2, "lon_deg": 6.5}, "alt_m", "field required (height above home, metres)"),
    ({"lat_deg": 53.2, "lon_deg": 6.5, "alt_m": 60, "height": 1}, "height", "unknown field"),
])
def test_bad_lat_lon_points_are_named(point, where, what):
    (line,) = _problems(_waypoints([0, 0, 50], point))
    assert line.startswith(f"m.yaml: path.waypoints_m[1].{where}: {what}"), line


def test_every_bad_point_is_reported_at_once_and_a_2d_point_takes_no_altitude():
    lines = _problems({"type": "primitives", "segments": [
        {"kind": "line", "start_m": {"lat_deg": 91, "lon_deg": 6.5, "alt_m": 0}, "course_deg": 0, "length_m": 9},
        {"kind": "helix", "center_m": {"lat_deg": 53.2, "lon_deg": 6.5, "alt_m": 60}, "radius_m": 60,
         "start_altitude_m": 60, "turn_deg": 90}]})
    assert lines == ["m.yaml: path.segments[0].start_m.lat_deg: must be <= 90 (got 91)",
                     "m.yaml: path.segments[1].center_m.alt_m: a 2-D point takes no alt_m (the path sets the "
                     "height): give {lat_deg, lon_deg}"]


def test_a_point_more_than_50_km_from_home_is_refused():
    (line,) = _problems(_waypoints([0, 0, 50], {"lat_deg": 53.7, "lon_deg": 6.5665, "alt_m": 60}))
    assert line.startswith("m.yaml: path.waypoints_m[1]: is 53.") and "at most 50 km from home" in line
    assert _mission(_waypoints([0, 0, 50], {"lat_deg": 53.6, "lon_deg": 6.5665, "alt_m": 60})) is not None


def test_a_bad_home_is_the_one_problem_reported():
    (line,) = _problems(_waypoints([0, 0, 50], {"lat_deg": 53.3, "lon_deg": 6.5, "alt_m": 60}),
                        home={"lat_deg": 100})
    assert line == "m.yaml: home.lat_deg: must be <= 90 (got 100)"


def test_points_in_odd_places_still_get_the_schemas_message():
    (line,) = _problems({"type": "waypoints", "waypoints_m": {"lat_deg": 53.3, "lon_deg": 6.5, "alt_m": 60}})
    assert line.startswith("m.yaml: path.waypoints_m: must be a list")
    lines = _problems({"type": "sinusoid", "amplitude_m": 5, "omega_rad_m": 0.01,
                       "frame": {"origin_m": {"lat_deg": 53.3, "lon_deg": 6.5}, "rotation_deg": "x"}},
                      guidance={"law": "gvf"})
    assert lines == ["m.yaml: path.frame.rotation_deg: must be a number (got 'x')"]

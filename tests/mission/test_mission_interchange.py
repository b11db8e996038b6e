"""``uavguide mission import`` / ``export``: QGroundControl plans, QGC WPL 110, GeoJSON and KML.

The two files under tests/data/ are written by hand from the formats' public documentation:
one mission (home near Zurich, TAKEOFF, DO_CHANGE_SPEED 14 m/s, four waypoints, one of them
in the AMSL frame, LOITER_TURNS 2 counter-clockwise at 80 m).  Positions are checked against
pymap3d directly, and the imported missions are flown on the reduced-order model.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pymap3d
import pytest

from uavguide.errors import MissionError, UavguideError
from uavguide.mission.checks import mission_warnings
from uavguide.mission.interchange import MAX_IMPORT_BYTES, export_mission, import_mission
from uavguide.mission.loader import load_mission, load_mission_text
from uavguide.sim.runner import SimOptions, fly_mission
from repo_paths import TEST_DATA

DATA = TEST_DATA
PLAN = DATA / "interchange_mission.plan"
WPL = DATA / "interchange_mission.waypoints"
HOME = (47.3977419, 8.545594, 488.0)
#: the four waypoints of the test files, (lat, lon, height above home)
WAYPOINTS = [(47.4022, 8.5456, 60.0), (47.4022, 8.5516, 70.0), (47.3977, 8.5516, 70.0), (47.396, 8.548, 60.0)]
LOITER = (47.399, 8.548, 60.0, 80.0)           # centre and radius; -80 in the file: counter-clockwise
CLI = [sys.executable, "-m", "uavguide.cli.main"]


def _ned(lat, lon, alt_above_home):
    n, e, d = pymap3d.geodetic2ned(lat, lon, HOME[2] + alt_above_home, *HOME)
    return np.array([float(n), float(e), float(d)])


def _write_yaml(result, tmp_path, name="imported.yaml") -> Path:
    out = tmp_path / name
    out.write_text(result.to_yaml())
    return out


# ----------------------------------------------------------------------- import, and fly


@pytest.mark.parametrize("src", [PLAN, WPL], ids=["plan", "wpl"])
def test_the_plan_and_the_wpl_file_import_to_a_mission_that_loads_with_no_warnings(src, tmp_path):
    result = import_mission(src)
    assert result.fmt == ("plan" if src == PLAN else "wpl")
    assert (result.waypoints, result.loiters) == (4, 1)
    # the take-off is listed, by item, never dropped silently
    (takeoff,) = [u for u in result.unsupported if "NAV_TAKEOFF" in u]
    assert takeoff.startswith("mission.items[0]" if src == PLAN else "line 3 (item 1)")
    assert len(result.unsupported) == 1, result.unsupported
    mission = load_mission(_write_yaml(result, tmp_path))
    assert mission_warnings(mission) == []
    assert mission.airframe.airspeed_m_s == 14.0                          # DO_CHANGE_SPEED
    assert (mission.home.lat_deg, mission.home.lon_deg, mission.home.alt_msl_m) == HOME
    assert mission.guidance.law == "hgvf" and mission.path.type == "waypoints"
    # airborne over home, at the first waypoint's height, heading for it
    first = _ned(*WAYPOINTS[0])
    init = mission.initial_state
    assert (init.north_m, init.east_m) == (0.0, 0.0)
    assert init.altitude_m == pytest.approx(-first[2], abs=1e-3)
    assert init.heading_deg == pytest.approx(math.degrees(math.atan2(first[1], first[0])), abs=1e-3)
    wps = np.array(mission.path.waypoints_m)
    for k, (lat, lon, alt) in enumerate(WAYPOINTS):
        n, e, d = _ned(lat, lon, alt)      # item 5 is 558 m AMSL in the file: 70 m above the 488 m home
        assert wps[k] == pytest.approx([n, e, -d], abs=1e-6), k
    # the loiter: a ring of 8 points per turn on the 80 m circle, 2 turns, closed on its first point
    ring = wps[4:]
    assert len(ring) == 2 * 8 + 1
    c = _ned(*LOITER[:3])
    assert np.hypot(ring[:, 0] - c[0], ring[:, 1] - c[1]) == pytest.approx(80.0, abs=1e-3)
    assert ring[0] == pytest.approx(ring[-1])
    # entered at the ring point nearest the waypoint before it (due south of the centre)
    bearing_deg = np.degrees(np.arctan2(ring[0, 1] - c[1], ring[0, 0] - c[0])) % 360
    assert bearing_deg == pytest.approx(180.0, abs=0.01)          # ring points are kept to 1 mm


def test_the_plan_and_the_wpl_file_give_the_same_mission():
    a, b = import_mission(PLAN).mission, import_mission(WPL).mission
    for key in ("airframe", "initial_state", "path", "guidance", "sim", "home", "geofence"):
        assert a[key] == b[key], key


def test_the_imported_plan_flies_through_its_waypoints_and_circles_the_loiter(tmp_path):
    mission = load_mission(_write_yaml(import_mission(PLAN), tmp_path))
    run = fly_mission(mission, SimOptions(model="reduced")).log.runs[0]
    assert run.status == "path_complete"
    st = run.channel("state")
    t, pos = st["t_s"], np.c_[st["north_m"], st["east_m"], st["down_m"]]
    # every waypoint is passed close by (3-D distance to pymap3d's point; measured 0.1 to 0.6 m), in order
    times = []
    for lat, lon, alt in WAYPOINTS:
        dist = np.linalg.norm(pos - _ned(lat, lon, alt), axis=1)
        assert dist.min() < 5.0, (lat, lon, dist.min())
        times.append(t[dist.argmin()])
    assert times == sorted(times)
    assert times[0] < 60.0             # 496 m from home at 14 m/s: measured 37 s
    # after the last waypoint: two counter-clockwise turns about the loiter centre at about 80 m
    c = _ned(*LOITER[:3])
    after = t > times[-1]
    r = np.hypot(pos[after, 0] - c[0], pos[after, 1] - c[1])
    on = np.argmax(r < 90.0)           # on the circle from here
    ang = np.unwrap(np.arctan2(pos[after, 1][on:] - c[1], pos[after, 0][on:] - c[0]))
    turned_deg = np.degrees(ang[-1] - ang[0])
    assert -760.0 < turned_deg < -620.0, turned_deg          # clockwise positive; measured -690 to -725
    assert np.median(r[on:]) == pytest.approx(80.0, abs=8.0)


def test_a_short_flight_reaches_the_first_waypoint(tmp_path):
    """The WPL import, flown for 50 s only: the aircraft gets to the first waypoint."""
    mission = load_mission(_write_yaml(import_mission(WPL), tmp_path))
    st = fly_mission(mission, SimOptions(model="reduced", duration_s=50.0)).log.runs[0].channel("state")
    dist = np.linalg.norm(np.c_[st["north_m"], st["east_m"], st["down_m"]] - _ned(*WAYPOINTS[0]), axis=1)
    assert dist.min() < 5.0                     # measured 0.1 m at 37 s


# ---------------------------------------------------------------- mapping details


def _plan(items, home=HOME, **extra) -> str:
    mission = {"version": 2, "firmwareType": 3, "vehicleType": 1, "items": items, "plannedHomePosition": list(home)}
    return json.dumps({"fileType": "Plan", "version": 1, "groundStation": "test", "mission": mission, **extra})


def _item(cmd, lat=0.0, lon=0.0, alt=0.0, p1=0.0, p2=0.0, p3=0.0, frame=3):
    return {"type": "SimpleItem", "autoContinue": True, "command": cmd, "frame": frame,
            "params": [p1, p2, p3, None, lat, lon, alt]}


def test_unsupported_items_frames_and_complex_items_are_listed_by_item(tmp_path):
    items = [_item(16, 47.400, 8.5456, 60), _item(16, 47.401, 8.5480, 60, frame=10),      # terrain frame
             {"type": "ComplexItem", "complexItemType": "survey", "version": 5},
             _item(177, p1=1, p2=-1, frame=2), _item(21, 47.3977, 8.5456, 0),
             _item(178, p1=2, p2=3, frame=2), _item(16, 47.402, 8.5500, 60), _item(20, frame=2)]
    fence = {"geoFence": {"polygons": [{"polygon": [[47.39, 8.54], [47.41, 8.54], [47.41, 8.56]], "inclusion": True,
                                        "version": 1}], "circles": [], "version": 2},
             "rallyPoints": {"points": [[47.398, 8.546, 50]], "version": 2}}
    f = tmp_path / "m.plan"
    f.write_text(_plan(items, **fence))
    result = import_mission(f)
    text = "\n".join(result.unsupported)
    for where, what in (("mission.items[1]", "terrain"), ("mission.items[2]", "survey"),
                        ("mission.items[3]", "DO_JUMP"), ("mission.items[4]", "NAV_LAND"),
                        ("mission.items[5]", "speed type 2"), ("mission.items[7]", "NAV_RETURN_TO_LAUNCH"),
                        ("geoFence", "1 polygon"), ("rallyPoints", "1 rally point")):
        assert any(u.startswith(where) and what in u for u in result.unsupported), (where, what, text)
    assert len(result.unsupported) == 8
    assert result.waypoints == 2 and len(result.mission["path"]["waypoints_m"]) == 2
    load_mission(_write_yaml(result, tmp_path))


def test_a_clockwise_loiter_time_becomes_turns_of_a_clockwise_ring(tmp_path):
    # LOITER_TIME 60 s, radius +100 (clockwise) at 14 m/s: 60 * 14 / (2 pi 100) = 1.34 -> 2 turns
    items = [_item(178, p1=0, p2=14, frame=2), _item(16, 47.402, 8.5456, 60),
             _item(19, 47.404, 8.5456, 80, p1=60, p3=100)]
    f = tmp_path / "t.plan"
    f.write_text(_plan(items))
    result = import_mission(f)
    ring = np.array(result.mission["path"]["waypoints_m"][1:], float)
    assert len(ring) == 2 * 8 + 1
    c = _ned(47.404, 8.5456, 80)
    a = np.unwrap(np.arctan2(ring[:, 1] - c[1], ring[:, 0] - c[0]))
    assert np.degrees(a[-1] - a[0]) == pytest.approx(720.0)      # clockwise from above: angle from North grows
    assert np.hypot(ring[:, 0] - c[0], ring[:, 1] - c[1]) == pytest.approx(100.0, abs=1e-3)
    assert ring[:, 2] == pytest.approx(-c[2], abs=1e-3)
    assert any("60 s flown as 2 turn" in n for n in result.notes)


def test_a_plan_of_one_unlimited_loiter_circles_for_ever(tmp_path):
    f = tmp_path / "loiter.plan"
    f.write_text(_plan([_item(17, 47.401, 8.5456, 70, p3=-120)]))
    result = import_mission(f)
    path = result.mission["path"]
    assert path["closed"] is True and len(path["waypoints_m"]) == 8
    mission = load_mission(_write_yaml(result, tmp_path))
    run = fly_mission(mission, SimOptions(model="reduced", duration_s=200.0)).log.runs[0]
    assert run.status == "completed"                  # a closed path: no path_complete
    st = run.channel("state")
    c = _ned(47.401, 8.5456, 70)
    late = st["t_s"] > 120.0
    r = np.hypot(st["north_m"][late] - c[0], st["east_m"][late] - c[1])
    assert r.min() > 90.0 and r.max() < 150.0, (r.min(), r.max())     # measured: about 105 to 125 m


def test_a_second_airspeed_and_a_small_loiter_radius_are_reported(tmp_path):
    items = [_item(178, p1=0, p2=14, frame=2), _item(16, 47.402, 8.5456, 60), _item(178, p1=0, p2=18, frame=2),
             _item(18, 47.404, 8.5456, 60, p1=1.5, p3=10)]
    f = tmp_path / "s.plan"
    f.write_text(_plan(items))
    result = import_mission(f)
    assert result.mission["airframe"]["airspeed_m_s"] == 14
    assert any(u.startswith("mission.items[2]") and "one airspeed" in u for u in result.unsupported)
    turn_r = result.mission["path"]["turn_radius_m"]
    assert turn_r == math.ceil(2 * 14.0 ** 2 / 9.80665)              # 2 R_min at 14 m/s, 45 deg bank
    assert any("below the path's turn radius" in n for n in result.notes)
    assert any("1.5 turns flown as 2" in n for n in result.notes)
    ring = np.array(result.mission["path"]["waypoints_m"][1:], float)
    c = _ned(47.404, 8.5456, 60)
    assert np.hypot(ring[:, 0] - c[0], ring[:, 1] - c[1]) == pytest.approx(turn_r, abs=1e-3)


GEOJSON = {
    "type": "FeatureCollection",
    "features": [
        {"type": "Feature", "properties": {"role": "home"},
         "geometry": {"type": "Point", "coordinates": [8.545594, 47.3977419, 488.0]}},
        {"type": "Feature", "properties": {"name": "route"},
         "geometry": {"type": "LineString", "coordinates": [[8.5456, 47.4022, 548.0], [8.5516, 47.4022, 558.0]]}},
        {"type": "Feature", "properties": {},
         "geometry": {"type": "Polygon", "coordinates": [[[8.5516, 47.3977], [8.5540, 47.3960], [8.5500, 47.3950],
                                                          [8.5516, 47.3977]]]}},
        {"type": "Feature", "properties": {}, "geometry": {"type": "Point", "coordinates": [8.548, 47.396, 548.0]}},
        {"type": "Feature", "properties": {}, "geometry": {"type": "MultiPoint", "coordinates": [[8.5, 47.4]]}},
    ],
}


def test_geojson_lines_polygons_and_points_become_waypoints_in_order(tmp_path):
    f = tmp_path / "route.geojson"
    f.write_text(json.dumps(GEOJSON))
    result = import_mission(f, altitude_m=65.0)
    assert result.mission["home"] == {"lat_deg": HOME[0], "lon_deg": HOME[1], "alt_msl_m": HOME[2]}
    got = [(w["lat_deg"], w["lon_deg"], w["alt_m"]) for w in result.mission["path"]["waypoints_m"]]
    # [lon, lat, alt MSL] -> (lat, lon, above home); the polygon's closing point is dropped; no altitude: 65 m
    assert got == [(47.4022, 8.5456, 60.0), (47.4022, 8.5516, 70.0), (47.3977, 8.5516, 65.0),
                   (47.396, 8.554, 65.0), (47.395, 8.55, 65.0), (47.396, 8.548, 60.0)]
    assert [u.split(":")[0] for u in result.unsupported] == ["features[4]"]
    assert load_mission(_write_yaml(result, tmp_path)).path.type == "waypoints"


KML = """<?xml version="1.0" encoding="UTF-8"?>
<kml xmlns="http://www.opengis.net/kml/2.2"><Document><Folder>
  <Placemark><name>Home</name><Point><altitudeMode>absolute</altitudeMode>
    <coordinates>8.545594,47.3977419,488</coordinates></Point></Placemark>
  <Placemark><name>route</name><LineString><altitudeMode>relativeToGround</altitudeMode>
    <coordinates>8.5456,47.4022,60 8.5516,47.4022,70
      8.5516,47.3977,70</coordinates></LineString></Placemark>
  <Placemark><name>last</name><Point><coordinates>8.548,47.396,999</coordinates></Point></Placemark>
</Folder></Document></kml>
"""


def test_kml_placemarks_become_waypoints_with_their_altitude_modes(tmp_path):
    f = tmp_path / "route.kml"
    f.write_text(KML)
    result = import_mission(f)
    assert result.mission["home"] == {"lat_deg": HOME[0], "lon_deg": HOME[1], "alt_msl_m": 488.0}
    got = [(w["lat_deg"], w["lon_deg"], w["alt_m"]) for w in result.mission["path"]["waypoints_m"]]
    # clampToGround (KML's default) ignores the 999 and flies at the default 50 m above home
    assert got == [(47.4022, 8.5456, 60.0), (47.4022, 8.5516, 70.0), (47.3977, 8.5516, 70.0), (47.396, 8.548, 50.0)]
    assert any("clampToGround" in n for n in result.notes)
    load_mission(_write_yaml(result, tmp_path))


def test_a_geojson_without_home_takes_the_first_point_or_the_home_option(tmp_path):
    data = {"type": "LineString", "coordinates": [[8.5456, 47.4022, 60.0], [8.5516, 47.4022, 70.0]]}
    f = tmp_path / "bare.geojson"
    f.write_text(json.dumps(data))
    r = import_mission(f)
    assert r.mission["home"] == {"lat_deg": 47.4022, "lon_deg": 8.5456, "alt_msl_m": 0.0}
    assert any(n.startswith("home: the first point") for n in r.notes)
    # the first point is home: the flight starts three turn radii (3 x 27 m at 11.5 m/s) short of it,
    # on the first leg (due east), heading east
    init = r.mission["initial_state"]
    assert init["north_m"] == pytest.approx(0.0, abs=0.01) and init["east_m"] == pytest.approx(-81.0, abs=0.01)
    assert init["heading_deg"] == pytest.approx(90.0, abs=0.01)
    r = import_mission(f, home=(47.4, 8.5456, 10.0))
    assert r.mission["home"] == {"lat_deg": 47.4, "lon_deg": 8.5456, "alt_msl_m": 10.0}
    assert [w["alt_m"] for w in r.mission["path"]["waypoints_m"]] == [50.0, 60.0]


# ------------------------------------------------------------------------------ export


WAYPOINTS_MISSION = """\
name: exported
model: reduced
airframe: {airspeed_m_s: 13}
initial_state: {north_m: -100, east_m: 0, altitude_m: 60, heading_deg: 0}
path:
  type: waypoints
  waypoints_m: [[0, 0, 60], [400, 100.5, 70.25], [600, -300, 65], [-200, -450.75, 80]]
  turn_radius_m: 40
guidance: {law: hgvf}
sim: {duration_s: 200}
home: {lat_deg: 47.3977419, lon_deg: 8.545594, alt_msl_m: 488}
"""


@pytest.mark.parametrize("fmt", ["plan", "geojson", "kml"])
def test_export_then_import_gives_back_the_same_waypoints(fmt, tmp_path):
    mission = load_mission_text(WAYPOINTS_MISSION, "exported.yaml")
    text, _ = export_mission(mission, fmt)
    f = tmp_path / f"exported.{fmt}"
    f.write_text(text)
    result = import_mission(f)
    wps = result.mission["path"]["waypoints_m"]
    assert len(wps) == 4
    for w, (n, e, alt) in zip(wps, mission.path.waypoints_m):
        lat, lon, h = pymap3d.ned2geodetic(n, e, -alt, *HOME)
        assert abs(w["lat_deg"] - lat) < 1e-6 and abs(w["lon_deg"] - lon) < 1e-6
        assert abs(w["alt_m"] - (h - HOME[2])) < 0.01
    back = load_mission(_write_yaml(result, tmp_path))
    assert np.array(back.path.waypoints_m) == pytest.approx(np.array(mission.path.waypoints_m), abs=0.01)
    if fmt == "plan":
        assert back.airframe.airspeed_m_s == 13.0


def test_exported_geojson_has_lon_lat_alt_order_and_the_home():
    mission = load_mission_text(WAYPOINTS_MISSION, "exported.yaml")
    data = json.loads(export_mission(mission, "geojson")[0])
    home, line = data["features"]
    assert home["properties"]["role"] == "home"
    assert home["geometry"]["coordinates"] == [HOME[1], HOME[0], HOME[2]]
    lon, lat, alt = line["geometry"]["coordinates"][1]
    lat_ref, lon_ref, h_ref = pymap3d.ned2geodetic(400.0, 100.5, -70.25, *HOME)
    assert (lon, lat, alt) == pytest.approx((lon_ref, lat_ref, h_ref), abs=1e-9)
    assert 8.5 < lon < 8.6 and 47.3 < lat < 47.5          # not swapped


def test_exported_kml_parses_with_etree():
    mission = load_mission_text(WAYPOINTS_MISSION, "exported.yaml")
    root = ET.fromstring(export_mission(mission, "kml")[0])
    ns = {"k": "http://www.opengis.net/kml/2.2"}
    coords = root.find(".//k:LineString/k:coordinates", ns).text.split()
    assert len(coords) == 4
    lon, lat, alt = map(float, coords[3].split(","))
    lat_ref, lon_ref, h_ref = pymap3d.ned2geodetic(-200.0, -450.75, -80.0, *HOME)
    assert (lat, lon, alt) == pytest.approx((lat_ref, lon_ref, h_ref), abs=1e-9)
    assert root.find(".//k:LineString/k:altitudeMode", ns).text == "absolute"


def test_a_curve_is_exported_sampled_on_the_curve():
    mission = load_mission("circle_wind")
    data = json.loads(export_mission(mission, "geojson")[0])
    pts = np.array(data["features"][1]["geometry"]["coordinates"])
    h = mission.home
    n, e, d = pymap3d.geodetic2ned(pts[:, 1], pts[:, 0], pts[:, 2], h.lat_deg, h.lon_deg, h.alt_msl_m)
    cn, ce = mission.path.center_m
    assert len(pts) > 16
    assert np.hypot(n - cn, e - ce) == pytest.approx(mission.path.radius_m, abs=0.05)
    assert -d == pytest.approx(mission.path.altitude_m, abs=0.05)
    assert pts[0] == pytest.approx(pts[-1])                     # closed


def test_a_closed_waypoints_path_repeats_its_first_point():
    mission = load_mission("hgvf_s2_figure8")
    plan = json.loads(export_mission(mission, "plan")[0])
    wps = [it["params"][4:6] for it in plan["mission"]["items"] if it["command"] == 16]
    assert len(wps) == len(mission.path.waypoints_m) + 1 and wps[0] == wps[-1]
    assert plan["mission"]["plannedHomePosition"] == [mission.home.lat_deg, mission.home.lon_deg,
                                                      mission.home.alt_msl_m]


# ---------------------------------------------------------------------- hostile files


def _refused(tmp_path, name, content, limit_s=3.0, **kw) -> str:
    f = tmp_path / name
    f.write_bytes(content if isinstance(content, bytes) else content.encode())
    t0 = time.perf_counter()
    with pytest.raises(MissionError) as info:
        import_mission(f, **kw)
    assert time.perf_counter() - t0 < limit_s
    assert isinstance(info.value, UavguideError)
    (line,) = info.value.problems
    assert line.startswith(f"{f}: ") and len(line) < 500, line
    return line


def test_a_plan_that_is_not_json(tmp_path):
    assert "not valid JSON" in _refused(tmp_path, "a.plan", "this is not JSON {")


def test_a_plan_of_the_wrong_file_type(tmp_path):
    line = _refused(tmp_path, "a.plan", json.dumps({"fileType": "Fence", "mission": {}}))
    assert "fileType" in line and "Fence" in line


def test_a_ten_megabyte_line_is_refused_before_reading_it(tmp_path):
    line = _refused(tmp_path, "big.waypoints", b"QGC WPL 110\n" + b"0" * (10 << 20) + b"\n")
    assert "too large" in line and str(MAX_IMPORT_BYTES) in line


def test_a_long_wpl_line_under_the_size_limit(tmp_path):
    assert "line 2: line too long" in _refused(tmp_path, "long.waypoints", "QGC WPL 110\n" + "1\t" * 5000 + "\n")


@pytest.mark.parametrize("where, bad", [(4, float("nan")), (4, 95.0), (5, 200.0), (4, "47.4"), (5, 10 ** 400)],
                         ids=["nan", "lat95", "lon200", "string", "huge"])
def test_bad_coordinates_in_a_plan_are_named(tmp_path, where, bad):
    items = [_item(16, 47.402, 8.5456, 60), _item(16, 47.403, 8.5456, 60)]
    items[1]["params"][where] = bad
    line = _refused(tmp_path, "c.plan", _plan(items))
    what = "latitude" if where == 4 else "longitude"
    assert "mission.items[1]" in line and what in line, line


def test_nan_coordinates_in_wpl_and_geojson_are_named(tmp_path):
    text = WPL.read_text().replace("47.4022\t8.5456", "nan\t8.5456")
    assert "line 5 (item 3) X: latitude must be a finite number" in _refused(tmp_path, "n.waypoints", text)
    bad = json.loads(json.dumps(GEOJSON))
    bad["features"][1]["geometry"]["coordinates"][1][0] = float("nan")
    line = _refused(tmp_path, "n.geojson", json.dumps(bad))
    assert "features[1].geometry.coordinates[1][0]" in line and "finite" in line


def test_a_kml_entity_bomb_is_refused_at_once(tmp_path):
    lol = "".join(f'<!ENTITY l{i} "{f"&l{i - 1};" * 10}">' for i in range(1, 10))
    bomb = f'<?xml version="1.0"?><!DOCTYPE kml [<!ENTITY l0 "lol">{lol}]><kml><Document><Placemark>' \
           '<name>&l9;</name><Point><coordinates>8.5,47.4</coordinates></Point></Placemark></Document></kml>'
    assert "document type declaration" in _refused(tmp_path, "bomb.kml", bomb, limit_s=1.0)


def test_broken_and_foreign_xml_is_refused(tmp_path):
    assert "not well-formed XML" in _refused(tmp_path, "b.kml", "<kml><Placemark></kml>")
    assert "not <kml>" in _refused(tmp_path, "g.kml", "<gpx><trk/></gpx>")
    assert "undefined entity" in _refused(tmp_path, "e.kml", "<kml><name>&foo;</name></kml>")


def test_a_point_far_from_home_and_a_file_with_nothing_to_fly(tmp_path):
    line = _refused(tmp_path, "far.plan", _plan([_item(16, 47.402, 8.5456, 60), _item(16, 48.0, 8.5456, 60)]))
    assert "mission.items[1]" in line and "km from home" in line
    line = _refused(tmp_path, "none.plan", _plan([_item(22, 47.402, 8.5456, 60), _item(21, 47.3977, 8.5456, 0)]))
    assert "0 point(s) to fly" in line and "NAV_TAKEOFF" in line


# -------------------------------------------------------------------------------- CLI


def test_cli_import_writes_a_mission_and_lists_the_unsupported(tmp_path):
    out = tmp_path / "from_plan.yaml"
    p = subprocess.run(CLI + ["mission", "import", str(PLAN), "--out", str(out)], capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 0, p.stderr
    assert "not imported: mission.items[0]: MAV_CMD_NAV_TAKEOFF (22)" in p.stdout
    assert f"wrote {out}" in p.stdout
    m = load_mission(out)
    assert m.name == "from_plan" and len(m.path.waypoints_m) == 4 + 17
    header = [line for line in out.read_text().splitlines() if line.startswith("#")]
    assert any("NAV_TAKEOFF" in line for line in header)


def test_cli_import_of_a_bad_file_exits_2_with_one_named_line(tmp_path):
    bad = tmp_path / "bad.plan"
    bad.write_text('{"fileType": "Plan", "mission": {"version": 2, "items": "x"}}')
    p = subprocess.run(CLI + ["mission", "import", str(bad), "--out", str(tmp_path / "o.yaml")],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    assert f"error: {bad}: mission.items: must be a list" in p.stderr
    assert "Traceback" not in p.stderr and not (tmp_path / "o.yaml").exists()


def test_cli_export_writes_geojson(tmp_path):
    out = tmp_path / "s2.geojson"
    p = subprocess.run(CLI + ["mission", "export", "hgvf_s2_figure8", "--format", "geojson", "--out", str(out)],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    data = json.loads(out.read_text())
    assert data["type"] == "FeatureCollection" and len(data["features"][1]["geometry"]["coordinates"]) == 9
    p = subprocess.run(CLI + ["mission", "export", "no_such_mission", "--format", "kml"], capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 2 and "no_such_mission: file not found" in p.stderr and "Traceback" not in p.stderr

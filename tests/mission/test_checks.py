"""Mission checks: paths the airframe cannot fly (loader errors, planner records, warnings)."""

import math
from types import SimpleNamespace

import pytest
import yaml

from uavguide.errors import MissionError
from uavguide.mission.checks import WIND_WARN_FRACTION, MissionWarning, mission_warnings, \
    peak_horizontal_wind_m_s
from uavguide.mission.loader import load_mission, load_mission_text, mission_from_data
from uavguide.mission.schema import WaypointsPath
from uavguide.paths import dubins_airplane as dub

G = 9.80665


def mission(path, wind=None, airframe=None, initial=None, law="gvf", **extra):
    data = {
        "name": "check", "model": "reduced",
        "initial_state": initial or {"north_m": 0, "east_m": 0, "altitude_m": 50, "heading_deg": 0},
        "path": path, "sim": {"duration_s": 60},
        "guidance": {"law": law, "k_n": 0.02, "k_delta": 1.0} if law == "gvf" else {"law": law},
    }
    if "initial_states" in extra:
        del data["initial_state"]
    if wind is not None:
        data["wind"] = wind
    if airframe is not None:
        data["airframe"] = airframe
    data.update(extra)
    return mission_from_data(data, "m.yaml")


def codes(m):
    return [w.code for w in mission_warnings(m)]


# ------------------------------------------------------------------ benign missions
def test_no_warnings_on_a_benign_mission():
    m = mission({"type": "circle", "radius_m": 80, "altitude_m": 50}, wind={"north_m_s": 0, "east_m_s": 4})
    assert mission_warnings(m) == []
    wp = mission({"type": "waypoints", "waypoints_m": [[0, 0, 50], [400, 0, 60], [400, 400, 60]]},
                 law="hgvf", initial={"north_m": -100, "east_m": 0, "altitude_m": 50, "heading_deg": 0})
    assert mission_warnings(wp) == []


@pytest.mark.parametrize("name", ["circle_wind", "ellipse_wind", "hgvf_spath_jsbsim", "hgvf_s2_figure8",
                                  "hgvf_line_jsbsim"])
def test_shipped_missions_have_no_warnings(name):
    assert mission_warnings(load_mission(name)) == []


def test_warning_record():
    w = MissionWarning("wind_near_airspeed", "text")
    assert w.code == "wind_near_airspeed" and w.text == "text"
    with pytest.raises(AttributeError):
        w.code = "other"


# ------------------------------------------------------------------------------ wind
def test_mean_wind_near_the_airspeed():
    line = {"type": "line", "altitude_m": 50}
    assert WIND_WARN_FRACTION == 0.8
    # 0.8 * 11.5 = 9.2 m/s
    assert codes(mission(line, wind={"north_m_s": 6.0, "east_m_s": 6.5})) == []        # 8.85 m/s
    ws = mission_warnings(mission(line, wind={"north_m_s": -6.0, "east_m_s": 8.0}))   # 10 m/s
    assert [w.code for w in ws] == ["wind_near_airspeed"]
    assert "wind.north_m_s/east_m_s" in ws[0].text
    assert "10.0 m/s" in ws[0].text and "airframe.airspeed_m_s = 11.5 m/s" in ws[0].text
    assert "blown back" not in ws[0].text
    ws = mission_warnings(mission(line, wind={"north_m_s": -13.0}))
    assert "blown back" in ws[0].text
    # the fraction is of the mission's airspeed
    assert codes(mission(line, wind={"north_m_s": -10.0}, airframe={"airspeed_m_s": 15.0})) == []


def test_gusts_count_at_their_peak():
    line = {"type": "line", "altitude_m": 50}
    gust = {"start_s": 10.0, "velocity_ned_m_s": [0.0, 6.0, 0.0]}
    ws = mission_warnings(mission(line, wind={"east_m_s": 4.0, "gusts": [gust]}))        # 4 + 6 = 10 m/s
    assert [w.code for w in ws] == ["wind_near_airspeed"]
    assert "wind.gusts[0]" in ws[0].text and "10.0 m/s" in ws[0].text
    # the same gust against the mean wind: |4 - 6| = 2 m/s
    against = {"start_s": 10.0, "velocity_ned_m_s": [0.0, -6.0, 0.0]}
    assert codes(mission(line, wind={"east_m_s": 4.0, "gusts": [against]})) == []


def test_peak_wind_adds_overlapping_gusts():
    def g(start, n, e):
        return SimpleNamespace(start_s=start, velocity_ned_m_s=(n, e, 0.0), rise_s=1.0, steady_s=2.0, fall_s=1.0)

    apart = SimpleNamespace(north_m_s=1.0, east_m_s=0.0, gusts=[g(0.0, 3.0, 0.0), g(10.0, 4.0, 0.0)])
    assert peak_horizontal_wind_m_s(apart) == (pytest.approx(5.0), 1)
    overlapping = SimpleNamespace(north_m_s=1.0, east_m_s=0.0, gusts=[g(0.0, 3.0, 0.0), g(2.0, 4.0, 0.0)])
    assert peak_horizontal_wind_m_s(overlapping)[0] == pytest.approx(8.0)
    single = SimpleNamespace(north_m_s=0.0, east_m_s=2.0, gusts=[g(0.0, 0.0, 8.0)])
    assert peak_horizontal_wind_m_s(single) == (pytest.approx(10.0), 0)
    calm = SimpleNamespace(north_m_s=3.0, east_m_s=4.0, gusts=[])
    assert peak_horizontal_wind_m_s(calm) == (pytest.approx(5.0), None)


# ------------------------------------------------------------------------ turn radii
def test_circle_below_the_min_turn_radius_and_wind_makes_it_worse():
    circle = {"type": "circle", "radius_m": 20, "altitude_m": 50}
    assert dub.min_turn_radius_m(11.5, math.radians(45)) == pytest.approx(11.5 ** 2 / G)   # 13.5 m
    assert codes(mission(circle)) == []
    ws = mission_warnings(mission(circle, wind={"east_m_s": 6.0}))
    assert [w.code for w in ws] == ["circle_below_min_turn_radius"]
    r_min = 17.5 ** 2 / G                                                                  # 31.2 m
    assert ws[0].text.startswith("path.radius_m: circle radius 20.0 m")
    assert f"{r_min:.1f} m" in ws[0].text and "17.5 m/s" in ws[0].text and "13.5 m" in ws[0].text
    # a shallower bank limit raises R_min: 11.5^2 / (g tan 20 deg) = 37 m
    assert codes(mission(circle, airframe={"roll_limit_deg": 20})) == ["circle_below_min_turn_radius"]


def test_circle_on_a_frame_moving_with_the_wind_is_not_worse():
    circle = {"type": "circle", "radius_m": 20, "altitude_m": 50, "frame": {"velocity_m_s": [0, 6]}}
    assert codes(mission(circle, wind={"east_m_s": 6.0})) == []


def test_ellipse_smallest_radius_of_curvature():
    ellipse = {"type": "ellipse", "semi_major_m": 100, "semi_minor_m": 30, "altitude_m": 50}   # b^2/a = 9 m
    ws = mission_warnings(mission(ellipse))
    assert [w.code for w in ws] == ["circle_below_min_turn_radius"]
    assert ws[0].text.startswith("path.semi_minor_m:") and "9.0 m" in ws[0].text
    roomy = dict(ellipse, semi_minor_m=60)                                                  # 36 m
    assert codes(mission(roomy)) == []


def test_helix_segments():
    segs = [{"kind": "line", "start_m": [0, 0, 50], "course_deg": 0, "length_m": 100},
            {"kind": "helix", "center_m": [100, 10], "radius_m": 10, "start_angle_deg": -90,
             "start_altitude_m": 50, "turn_deg": 180},
            {"kind": "helix", "center_m": [100, 60], "radius_m": 60, "start_angle_deg": -90,
             "start_altitude_m": 50, "turn_deg": 180}]
    ws = mission_warnings(mission({"type": "primitives", "segments": segs}, law="hgvf"))
    assert [w.code for w in ws] == ["circle_below_min_turn_radius"]
    assert ws[0].text.startswith("path.segments[1].radius_m: helix radius 10.0 m")


# ---------------------------------------------------------- loader: too steep segments
STEEP = """
name: steep
model: reduced
initial_state: {north_m: 0, east_m: 0, altitude_m: 60, heading_deg: 0}
path:
  type: primitives
  segments:
    - {kind: line, start_m: [0, 0, 60], course_deg: 0, length_m: 100}
    - {kind: line, start_m: [100, 0, 60], course_deg: 0, flight_path_deg: 15, length_m: 100}
    - {kind: helix, center_m: [200, 60], radius_m: 60, start_angle_deg: -90, start_altitude_m: 86,
       flight_path_deg: 20, turn_deg: 90}
    - {kind: line, start_m: [0, 0, 60], course_deg: 0, flight_path_deg: -22.5, length_m: 100}
guidance: {law: hgvf}
sim: {duration_s: 10}
"""


def test_segment_steeper_than_the_flight_path_limit_is_rejected_by_name():
    with pytest.raises(MissionError) as err:
        load_mission_text(STEEP, "m.yaml")
    assert err.value.problems == [
        "m.yaml: path.segments[2].flight_path_deg: 20 deg is steeper than airframe.flight_path_limit_deg (15 deg)",
        "m.yaml: path.segments[3].flight_path_deg: -22.5 deg is steeper than airframe.flight_path_limit_deg "
        "(15 deg)"]
    # at the limit (segment 1, 15 deg) is accepted; a steeper airframe accepts all
    data = yaml.safe_load(STEEP)
    data["airframe"] = {"flight_path_limit_deg": 22.5}
    assert mission_from_data(data, "m.yaml").path.segments[2].flight_path_deg == 20


def test_climb_margin_field():
    base = {"type": "waypoints", "waypoints_m": [[0, 0, 50], [400, 0, 50]]}
    assert WaypointsPath.model_validate(base).climb_margin == dub.DEFAULT_CLIMB_MARGIN == 0.7
    assert WaypointsPath.model_validate(dict(base, climb_margin=1)).climb_margin == 1.0
    for bad in (0, -0.2, 1.01):
        with pytest.raises(MissionError) as err:
            mission(dict(base, climb_margin=bad), law="hgvf")
        assert any(p.startswith("m.yaml: path.climb_margin: must be") for p in err.value.problems)


# --------------------------------------------------------- the planner's lengthening record
R = 50.0
GMAX = math.radians(15.0)


def test_planning_climb_rad():
    assert dub.planning_climb_rad(GMAX) == pytest.approx(0.7 * GMAX)
    assert dub.planning_climb_rad(GMAX, 1.0) == GMAX
    for bad in (0.0, 1.5, float("nan")):
        with pytest.raises(dub.DubinsPlanError):
            dub.planning_climb_rad(GMAX, bad)


def test_low_path_is_not_lengthened():
    p = dub.plan((0, 0, 0), 0.0, (500, 0, -50), 0.0, radius_m=R, max_climb_rad=GMAX)
    assert p.altitude_class == "low" and p.lengthening is None and not p.lengthened


@pytest.mark.parametrize("dh, maneuver", [(400.0, "helix_start"), (-400.0, "helix_end")])
def test_high_path_records_the_helix(dh, maneuver):
    p = dub.plan((0, 0, 0), 0.0, (300, 0, -dh), 0.0, radius_m=R, max_climb_rad=GMAX)
    rec = p.lengthening
    assert p.lengthened and rec.maneuver == maneuver and rec.altitude_class == "high"
    assert rec.car_length_m == pytest.approx(300.0)
    assert rec.altitude_change_m == pytest.approx(dh)
    assert rec.extra_m == pytest.approx(abs(dh) / math.tan(GMAX) - 300.0)
    assert rec.extra_m == pytest.approx(rec.helix_turns * 2 * math.pi * rec.helix_radius_m)
    assert rec.leg is None
    assert ("climbs" if dh > 0 else "descends") in rec.reason and "helix" in rec.reason
    assert ("start" if dh > 0 else "end") in rec.reason


def test_medium_path_records_the_extra_arc():
    L = 300.0
    dh = (L + 0.3 * 2 * math.pi * R) * math.tan(GMAX)
    p = dub.plan((0, 0, 0), 0.0, (L, 0, -dh), 0.0, radius_m=R, max_climb_rad=GMAX)
    rec = p.lengthening
    assert rec.altitude_class == "medium" and rec.maneuver == p.maneuver != "none"
    assert rec.extra_m == pytest.approx(p.horizontal_length_m - L)
    assert rec.extra_m == pytest.approx(0.3 * 2 * math.pi * R, rel=1e-6)


def test_plan_waypoints_records_which_leg():
    wps = [(0, 0, -50), (600, 0, -60), (600, 300, -300), (0, 300, -300)]
    prims, paths = dub.plan_waypoints(wps, radius_m=R, max_climb_rad=GMAX, return_paths=True)
    legs = dub.lengthened_legs(paths)
    assert [(r.leg, r.from_index, r.to_index) for r in legs] == [(1, 1, 2)]
    assert legs[0].maneuver == "helix_start" and legs[0].extra_m > 0.0
    # the primitives-only call is unchanged
    assert len(dub.plan_waypoints(wps, radius_m=R, max_climb_rad=GMAX)) == len(prims)


# ------------------------------------------------------------------ lengthened legs
def _waypoints(dh_m, **extra):
    return {"type": "waypoints", "waypoints_m": [[0, 0, 50], [400, 0, 50 + dh_m], [400, 400, 50 + dh_m]],
            "turn_radius_m": 50, **extra}


def test_leg_lengthened_for_a_steep_climb():
    start = {"north_m": -100, "east_m": 0, "altitude_m": 50, "heading_deg": 0}
    ws = mission_warnings(mission(_waypoints(300), law="hgvf", initial=start))
    assert [w.code for w in ws] == ["leg_lengthened"]
    assert ws[0].text.startswith("path.waypoints_m[0] -> path.waypoints_m[1]: the planner lengthened leg 0")
    assert "climbs 300.0 m" in ws[0].text and "helix" in ws[0].text
    assert "10.5 deg = path.climb_margin 0.7 x airframe.flight_path_limit_deg 15 deg" in ws[0].text


def test_the_climb_margin_decides():
    """80 m over a 400 m leg is 11.3 deg: under the 15 deg limit, over 0.7 x 15 = 10.5 deg."""
    start = {"north_m": -100, "east_m": 0, "altitude_m": 50, "heading_deg": 0}
    assert codes(mission(_waypoints(80), law="hgvf", initial=start)) == ["leg_lengthened"]
    assert codes(mission(_waypoints(80, climb_margin=1.0), law="hgvf", initial=start)) == []
    assert codes(mission(_waypoints(40), law="hgvf", initial=start)) == []


def test_guidance_path_lengthened_names_the_initial_state():
    low = {"north_m": -100, "east_m": 0, "altitude_m": 50, "heading_deg": 0}
    deep = {"north_m": -100, "east_m": 0, "altitude_m": -150, "heading_deg": 0}
    m = mission(_waypoints(0), law="hgvf", initial=None, initial_states={"a": low, "b": deep})
    ws = mission_warnings(m)
    assert [w.code for w in ws] == ["leg_lengthened"]
    assert ws[0].text.startswith("initial_states.b -> path.waypoints_m[0]: the planner lengthened the guidance path")
    no_lead = mission(_waypoints(0, guidance_path=False), law="hgvf", initial=None,
                      initial_states={"a": low, "b": deep})
    assert codes(no_lead) == []

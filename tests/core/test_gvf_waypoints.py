"""The waypoint GVF (``law: gvf_waypoints``, the GVFSG of Zhao et al.): straight 3-D legs
between the waypoints, the HGVF's field and half-plane switching on them."""

from __future__ import annotations

import math

import pytest
import yaml

from uavguide.errors import MissionError
from uavguide.laws import build_law
from uavguide.mission.checks import mission_warnings
from uavguide.mission.loader import mission_from_data
from uavguide.sim.runner import SimOptions, fly_mission
from uavguide.summary import flight_summary
from repo_paths import MISSIONS

SQUARE = [[0, 0, 50], [400, 0, 60], [400, 400, 60], [0, 400, 50]]


def _mission(law="gvf_waypoints", waypoints=SQUARE, closed=True, **extra):
    data = {"name": "gw", "model": "reduced",
            "initial_state": {"north_m": -200, "east_m": -30, "altitude_m": 50, "heading_deg": 0},
            "path": {"type": "waypoints", "waypoints_m": waypoints, "closed": closed},
            "guidance": {"law": law}, "wind": {"north_m_s": 0, "east_m_s": 4},
            "sim": {"duration_s": 300, "physics_rate_hz": 60}}
    data.update(extra)
    return mission_from_data(data, "gw.yaml")


def test_the_legs_are_the_straight_segments_between_the_waypoints():
    law = build_law(_mission())
    assert law.name == "gvf_waypoints" and len(law.primitives) == 4
    for k, prim in enumerate(law.primitives):
        a, b = SQUARE[k], SQUARE[(k + 1) % 4]
        assert prim.start_ned_m == pytest.approx([a[0], a[1], -a[2]], abs=1e-9)
        assert prim.end_ned_m == pytest.approx([b[0], b[1], -b[2]], abs=1e-9)
        assert prim.length_m == pytest.approx(math.dist((a[0], a[1], a[2]), (b[0], b[1], b[2])))


def test_a_leg_steeper_than_the_flight_path_limit_is_refused():
    with pytest.raises(MissionError, match=r"path.waypoints_m\[1\]: the leg from waypoint 0 climbs at 16.7 deg"):
        _mission(waypoints=[[0, 0, 50], [100, 0, 80]], closed=False)


def test_it_flies_the_loop_and_turns_hardest_at_the_corners():
    """Closed 400 m square in 4 m/s of wind, 300 s: measured steady lateral RMS 5.14 m, max 27.0 m,
    roll saturated 6.2 % of the steady half; the HGVF on the Dubins path through the same
    waypoints: 1.92 m, 13.6 m, 4.1 %.  The straight legs change heading at once at each
    waypoint: the larger corner error is the comparison's point (Zhao et al., Fig. 12)."""
    s = flight_summary(fly_mission(_mission(), SimOptions()))
    h = flight_summary(fly_mission(_mission(law="hgvf"), SimOptions()))
    assert s["status"] == "completed" and h["status"] == "completed"
    assert 2.5 < s["steady_lateral_rms_m"] < 12.0 and s["steady_lateral_max_m"] < 60.0
    assert s["steady_vertical_rms_m"] < 0.1                                    # measured 0.028
    assert s["steady_lateral_max_m"] > 1.5 * h["steady_lateral_max_m"]
    assert s["steady_roll_cmd_saturated_fraction"] > h["steady_roll_cmd_saturated_fraction"]


def test_the_planner_warning_is_for_laws_that_fly_the_planned_path():
    steep = [[0, 0, 50], [400, 0, 130], [400, 400, 130]]       # 11.3 deg: lengthened by the planner
    assert "leg_lengthened" in [w.code for w in mission_warnings(_mission(law="hgvf", waypoints=steep, closed=False))]
    for law in ("gvf_waypoints", "l1"):
        assert "leg_lengthened" not in [w.code for w in mission_warnings(_mission(law=law, waypoints=steep,
                                                                                  closed=False))]


def test_the_papers_gains_in_seconds_fly_scenario_1():
    """hgvf_s1_line's waypoints as straight legs at 50 m/s with the paper's k_conv 0.1, k_circ 1:
    measured steady lateral RMS 84.9 m (roll saturated 98 %) in metres, 0.22 m (max 0.91 m, no
    saturation) in seconds, where k_conv is 1/s (docs/hgvf.md "Surface units")."""
    data = yaml.safe_load((MISSIONS / "hgvf_s1_line.yaml").read_text())
    flown = {}
    for units in ("metres", "seconds"):
        data["guidance"] = {"law": "gvf_waypoints", "k_conv": 0.1, "k_circ": 1.0, "rate_hz": 10,
                            "surface_units": units}
        flown[units] = flight_summary(fly_mission(mission_from_data(data, "hgvf_s1_line.yaml"), SimOptions()))
    assert build_law(mission_from_data(data, "hgvf_s1_line.yaml")).length_unit_m == 50.0
    assert flown["metres"]["steady_lateral_rms_m"] > 20.0
    assert flown["seconds"]["status"] == "path_complete"
    assert flown["seconds"]["steady_lateral_rms_m"] < 1.0 and flown["seconds"]["steady_lateral_max_m"] < 3.0

"""The law registry (``uavguide.laws``): every law's gain model, path kinds, defaults, factory,
log metadata, and the one outer-loop tail every law ends with."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavguide.commands import G_M_S2, OuterLoopConfig, attitude_command
from uavguide.guidance.base import GuidanceLaw
from uavguide.guidance.gvf import field_direction_ne
from uavguide.laws import LAW_NAMES, LAWS, build_law, guidance_meta, law_from_meta
from uavguide.laws.gvf import APPROACH_TURN_RADII
from uavguide.mission.loader import load_mission_text, mission_from_data
from uavguide.mission.schema import PATH_TYPE_NAMES, Mission
from uavguide.paths.spec import path_from_spec
from uavguide.sim.runner import SimOptions, fly_mission
from uavguide.types import VehicleState

#: a path of each kind, with a start near it: every law flies the first of these it supports
KINDS = {
    "circle": {"type": "circle", "radius_m": 80, "altitude_m": 50},
    "waypoints": {"type": "waypoints", "waypoints_m": [[0, 0, 50], [300, 0, 60], [300, 300, 60]]},
    "parametric": {"type": "parametric", "curve": {"type": "trefoil3d", "center_ned_m": [0, 0, -80], "scale_m": 100,
                                                   "altitude_amplitude_m": 20}},
}
PATHS = {name: next(spec for kind, spec in KINDS.items() if kind in cfg.path_types) for name, cfg in LAWS.items()}
R_MIN_M = 11.5 ** 2 / (G_M_S2 * math.tan(math.radians(45.0)))       # 13.49 m


def _mission(law: str, path: dict, **extra) -> Mission:
    data = {"name": "law", "model": "reduced",
            "initial_state": {"north_m": -120, "east_m": -30, "altitude_m": 50, "heading_deg": 0},
            "path": path, "guidance": {"law": law}, "sim": {"duration_s": 20, "physics_rate_hz": 60}}
    data.update(extra)
    return mission_from_data(data, "law.yaml")


def test_every_law_of_the_registry_names_its_paths_and_has_a_path_here():
    assert LAW_NAMES == tuple(sorted(LAWS)) and "gvf" in LAWS
    for name, cfg in LAWS.items():
        assert cfg.model_fields["law"].default == name
        assert cfg.path_types and set(cfg.path_types) <= set(PATH_TYPE_NAMES), name
        assert cfg.summary, name
        assert PATHS[name]["type"] in cfg.path_types


@pytest.mark.parametrize("name", LAW_NAMES)
def test_the_law_name_alone_flies_with_working_defaults(name):
    """``guidance: {law: NAME}`` and nothing else: the gains are filled in, the law builds,
    and 20 s on the reduced model give finite commands inside the roll limit."""
    m = _mission(name, PATHS[name])
    assert m.guidance.law == name and type(m.guidance) is LAWS[name]
    meta = guidance_meta(m)
    assert None not in meta.values(), meta                 # every gain resolved, none logged as null
    law = build_law(m, 0.0, next(iter(m.initial_states_map().values())))
    assert isinstance(law, GuidanceLaw) and law.name == name
    result = fly_mission(m, SimOptions())
    cmd = result.log.runs[0].channels["command"]
    assert len(cmd["t_s"]) == 20 * 60 + 1                 # t = 0 to 20 s at 60 Hz
    roll = np.asarray(cmd["roll_rad"], float)
    assert np.all(np.isfinite(roll)) and np.max(np.abs(roll)) <= math.radians(45.0) + 1e-12
    # the log's metadata is the law model's own dump, every gain included
    assert result.log.meta["guidance"] == meta


def test_gvf_k_n_left_out_points_the_field_45_degrees_in_at_four_turn_radii():
    """The default rule (docs/gvf.md), checked on the flown field, not on the formula: at
    d0 = 4 Va^2 / (g tan(roll limit)) = 53.9 m from a line, the unit guiding direction meets the
    line's direction at 45 degrees; for a line k_n is 1 / d0 exactly, for an 80 m circle within
    0.3 % (phi is the signed distance to second order: d0 +- d0^2 / (2 R) on the two sides)."""
    d0 = APPROACH_TURN_RADII * R_MIN_M
    line = _mission("gvf", {"type": "line", "point_m": [0, 0], "angle_deg": 0, "altitude_m": 50})
    assert line.guidance.k_n == pytest.approx(1.0 / d0, rel=1e-9)
    path = path_from_spec(line.path_spec())
    for side in (1.0, -1.0):
        dn, de = field_direction_ne(path, line.guidance.k_n, np.array([100.0]), np.array([side * d0]), 0.0)
        angle = math.degrees(math.acos(float(dn[0])))          # to the line's direction (north)
        assert angle == pytest.approx(45.0, abs=1e-6)
        assert float(de[0]) * side < 0.0                        # towards the line
    circle = _mission("gvf", {"type": "circle", "radius_m": 80, "altitude_m": 50})
    assert circle.guidance.k_n == pytest.approx(1.0 / d0, rel=3e-3)
    given = _mission("gvf", {"type": "circle", "radius_m": 80, "altitude_m": 50},
                     guidance={"law": "gvf", "k_n": 0.05})
    assert given.guidance.k_n == 0.05 and given.guidance.k_delta == 1.0


def test_the_default_scales_with_the_airframe():
    slow = _mission("gvf", {"type": "line", "point_m": [0, 0], "angle_deg": 0},
                    airframe={"airspeed_m_s": 23.0, "roll_limit_deg": 30.0})
    d0 = APPROACH_TURN_RADII * 23.0 ** 2 / (G_M_S2 * math.tan(math.radians(30.0)))
    assert slow.guidance.k_n == pytest.approx(1.0 / d0, rel=1e-9)


def test_a_resolved_mission_round_trips():
    for name in LAW_NAMES:
        m = _mission(name, PATHS[name])
        again = Mission.model_validate(m.to_dict())
        assert again == m and again.guidance == m.guidance


def test_a_mission_without_law_is_gvf_and_old_logs_still_give_the_field():
    m = load_mission_text("name: t\ninitial_state: {north_m: 0, east_m: 0, altitude_m: 50, heading_deg: 0}\n"
                          "path: {type: circle, radius_m: 80}\nguidance: {k_n: 0.02}\nsim: {duration_s: 10}\n",
                          "t.yaml")
    assert m.guidance.law == "gvf" and m.guidance.k_n == 0.02
    # a log written before the registry: gvf gains only, every law's keys present
    old = {"law": "gvf", "k_n": 0.02, "k_delta": 1.0, "psi": "identity", "psi_scale": 1.0}
    assert law_from_meta(old).k_n == 0.02
    assert law_from_meta({"law": "hgvf", "k_n": None, "k_delta": None, "psi": "identity"}) is None
    assert law_from_meta({"law": "nope"}) is None and law_from_meta(None) is None
    assert law_from_meta(guidance_meta(m)) == m.guidance


def test_the_outer_loop_tail_is_the_coordinated_turn():
    """attitude_command: roll = atan(u Va / g) limited, pitch = gamma + trim alpha, thrust from
    the airspeed error; saturation flags as given or as the limit makes them."""
    cfg = OuterLoopConfig(roll_limit_rad=math.radians(45.0), pitch_offset_rad=0.04, thrust_trim=0.5,
                          airspeed_gain=0.05, airspeed_cmd_m_s=11.5)
    st = VehicleState(t_s=3.0, north_m=0.0, east_m=0.0, down_m=-50.0, v_north_m_s=11.5, v_east_m_s=0.0,
                      v_down_m_s=0.0, roll_rad=0.0, pitch_rad=0.0, yaw_rad=0.0, roll_rate_rad_s=0.0,
                      pitch_rate_rad_s=0.0, yaw_rate_rad_s=0.0, airspeed_m_s=11.0)
    c = attitude_command(cfg, st, 0.3, 0.1, False)
    assert c.roll_rad == pytest.approx(math.atan(0.3 * 11.0 / G_M_S2), rel=1e-12) and not c.roll_saturated
    assert c.pitch_rad == pytest.approx(0.14) and c.flight_path_rad == 0.1 and not c.pitch_saturated
    assert c.thrust == pytest.approx(0.5 + 0.05 * 0.5) and c.heading_rate_cmd_rad_s == 0.3 and c.t_s == 3.0
    hard = attitude_command(cfg, st, 3.0, 0.3, True, turn_airspeed_m_s=12.0)
    assert hard.roll_rad == pytest.approx(math.radians(45.0)) and hard.roll_saturated and hard.pitch_saturated
    assert attitude_command(cfg, st, 0.0, 0.0, False, roll_saturated=True).roll_saturated


def test_a_moving_frame_is_refused_by_every_law_that_cannot_fly_it():
    """Only laws that say so (flies_moving_frames: the GVF) take a path on a moving frame; every
    other law flying 2-D paths refuses it at load, naming the field."""
    from uavguide.errors import MissionError

    moving = {"type": "circle", "radius_m": 80, "altitude_m": 50, "frame": {"velocity_m_s": [1, 0]}}
    for name, cfg in LAWS.items():
        if "circle" not in cfg.path_types:
            continue
        if cfg.flies_moving_frames:
            assert _mission(name, moving).path.frame.velocity_m_s == (1.0, 0.0)
        else:
            with pytest.raises(MissionError, match=f"path.frame.velocity_m_s: law '{name}' flies paths on a fixed "
                                                   "frame"):
                _mission(name, moving)
    assert [n for n, c in LAWS.items() if c.flies_moving_frames] == ["gvf"]

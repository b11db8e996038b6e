"""Stall protection in the outer loops every law shares (``uavguide.commands``): the bank
limit from the load factor, the speed priority of the climb limit, and the JSBSim flight it
was made for (carrot on the Dubins loop in 8 m/s of wind, which stalled without it)."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from uavguide.commands import G_M_S2, OuterLoopConfig, altitude_loop, attitude_command, bank_limit_rad
from uavguide.mission.loader import mission_from_data
from uavguide.types import VehicleState
from repo_paths import SCRIPTS

V_MIN, V_CMD = 9.0, 11.5


def _state(airspeed_m_s: float) -> VehicleState:
    return VehicleState(0.0, 0.0, 0.0, -50.0, airspeed_m_s, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                        airspeed_m_s, airspeed_m_s, 0.0, 0.0)


@pytest.mark.parametrize("va", [9.2, 9.5, 10.0, 10.4, 10.7])
def test_bank_limit_keeps_the_turn_above_the_minimum_airspeed(va):
    # closed form: at bank phi the load factor is n = 1 / cos(phi) and the stall speed grows by
    # sqrt(n); the limit is the bank at which V_min sqrt(n) = Va, i.e. cos(phi) = (V_min / Va)^2
    cfg = OuterLoopConfig(min_airspeed_m_s=V_MIN, airspeed_cmd_m_s=V_CMD, roll_limit_rad=math.radians(45))
    lim = bank_limit_rad(cfg, va)
    n = 1.0 / math.cos(lim)
    assert V_MIN * math.sqrt(n) == pytest.approx(va, rel=1e-12)
    # the command of a hard turn is held at that bank and reported saturated
    cmd = attitude_command(cfg, _state(va), 2.0, 0.0, False)
    assert cmd.roll_rad == pytest.approx(lim) and cmd.roll_saturated
    assert attitude_command(cfg, _state(va), -2.0, 0.0, False).roll_rad == pytest.approx(-lim)


def test_bank_limit_is_the_roll_limit_at_cruise_and_wings_level_at_the_minimum():
    cfg = OuterLoopConfig(min_airspeed_m_s=V_MIN, airspeed_cmd_m_s=V_CMD, roll_limit_rad=math.radians(45))
    assert bank_limit_rad(cfg, V_CMD) == cfg.roll_limit_rad                 # acos(0.61) = 52 deg > 45
    assert bank_limit_rad(cfg, V_MIN) == 0.0 and bank_limit_rad(cfg, 5.0) == 0.0
    assert bank_limit_rad(cfg, math.nan) == 0.0                             # never widened by a NaN
    off = OuterLoopConfig(min_airspeed_m_s=0.0, roll_limit_rad=math.radians(45))
    assert bank_limit_rad(off, 3.0) == off.roll_limit_rad
    # 45 deg needs Va >= V_min sqrt(sqrt(2)) = 10.70 m/s
    assert bank_limit_rad(cfg, V_MIN * 2 ** 0.25 - 0.01) < cfg.roll_limit_rad <= bank_limit_rad(cfg, V_MIN * 2 ** 0.25)
    # a small turn is not touched: roll = atan(u Va / g)
    u = 0.2
    assert attitude_command(cfg, _state(9.8), u, 0.0, False).roll_rad == pytest.approx(math.atan(u * 9.8 / G_M_S2))


def test_speed_priority_caps_the_climb_linearly_and_keeps_the_descent():
    cfg = OuterLoopConfig(min_airspeed_m_s=V_MIN, airspeed_cmd_m_s=V_CMD, flight_path_limit_rad=math.radians(15))
    lim = cfg.flight_path_limit_rad
    loop = altitude_loop(cfg)
    v_full = 0.5 * (V_MIN + V_CMD)
    for va, want in ((V_CMD, lim), (v_full, lim), (V_MIN, 0.0), (0.5 * (V_MIN + v_full), 0.5 * lim),
                     (2 * V_MIN - v_full, -lim), (5.0, -lim)):
        assert loop.climb_limit_rad(va) == pytest.approx(want, abs=1e-12), va
    # far below the altitude reference: the climb command is the cap ...
    for va in (11.0, 9.6, 9.1):
        g, sat = altitude_loop(cfg).step(0.0, 100.0, 50.0, 0.0, va)
        assert g == pytest.approx(loop.climb_limit_rad(va)) and sat
    # ... and below V_min a descent, steeper while the aircraft is not yet descending (the
    # climb-rate feedback: 8.6 m/s gives -4.8 deg of cap and -12.1 deg from level flight)
    g, sat = altitude_loop(cfg).step(0.0, 100.0, 50.0, 0.0, 8.6)
    assert g < loop.climb_limit_rad(8.6) < 0.0 and sat
    # far above: the full descent limit, whatever the airspeed
    g, sat = altitude_loop(cfg).step(0.0, 0.0, 50.0, 0.0, 9.2)
    assert g == pytest.approx(-lim) and sat
    # off (the default of a bare OuterLoopConfig): the full limit at any airspeed
    g, _ = altitude_loop(OuterLoopConfig()).step(0.0, 100.0, 50.0, 0.0, 8.0)
    assert g == pytest.approx(OuterLoopConfig().flight_path_limit_rad)


def test_the_integral_does_not_wind_up_against_the_speed_cap():
    cfg = OuterLoopConfig(min_airspeed_m_s=V_MIN, airspeed_cmd_m_s=V_CMD)
    loop = altitude_loop(cfg)
    for k in range(600):                         # 10 s short of speed, 50 m low, not climbing
        loop.step(k / 60.0, 100.0, 50.0, 0.0, 9.0)
    assert loop.integral_m_s == 0.0
    # speed back: the command is the plain loop's, not a stored-up surge
    g, _ = loop.step(10.0, 50.5, 50.0, 0.0, V_CMD)
    assert abs(g) < math.radians(5)


def test_the_minimum_airspeed_is_validated_against_the_cruise(tmp_path):
    from uavguide.errors import MissionError

    base = {"name": "m", "model": "reduced", "path": {"type": "circle", "radius_m": 80},
            "initial_state": {"north_m": 0, "east_m": 0, "altitude_m": 50, "heading_deg": 0},
            "guidance": {"law": "gvf"}, "sim": {"duration_s": 10}}
    with pytest.raises(MissionError) as e:
        mission_from_data({**base, "airframe": {"airspeed_m_s": 8.0, "min_airspeed_m_s": 9.0}}, "slow.yaml")
    assert "slow.yaml" in str(e.value) and "min_airspeed_m_s" in str(e.value) and "below airspeed_m_s" in str(e.value)
    # the default: 8.25 m/s for the shipped airframe; off for a mission flying slower than that
    # (the seed's 1 m/s unicycle) or with 0
    assert mission_from_data(base, "ok.yaml").airframe.min_airspeed_resolved_m_s == 8.25
    for af in ({"airspeed_m_s": 8.0}, {"airspeed_m_s": 8.0, "min_airspeed_m_s": 0}):
        assert mission_from_data({**base, "airframe": af}, "ok.yaml").airframe.min_airspeed_resolved_m_s == 0.0
    from uavguide.laws import outer_loop_config
    assert outer_loop_config(mission_from_data(base, "ok.yaml")).min_airspeed_m_s == 8.25


def _carrot_loop_in_8_m_s(min_airspeed_m_s: float | None, duration_s: float):
    sys.path.insert(0, str(SCRIPTS))
    from law_table import _paths
    from uavguide.sim.runner import SimOptions, fly_mission

    path, start = _paths("carrot")["waypoints"]
    m = mission_from_data({"name": "carrot_loop", "model": "jsbsim", "path": path, "initial_state": start,
                           "airframe": {} if min_airspeed_m_s is None else {"min_airspeed_m_s": min_airspeed_m_s},
                           "guidance": {"law": "carrot"},
                           "wind": {"north_m_s": 0.0, "east_m_s": 8.0}, "sim": {"duration_s": duration_s}},
                          "carrot_loop")
    return fly_mission(m, SimOptions())


@pytest.mark.slow
def test_jsbsim_carrot_loop_in_8_m_s_stalls_without_and_flies_with_the_protection():
    # docs/law_comparison.md: banked at 45 deg in a downwind turn, the airspeed fell to 8.7 m/s,
    # the altitude loop asked for the pitch limit and alpha reached 26 deg (JSBSim's own alpha)
    bare = _carrot_loop_in_8_m_s(0.0, 100.0)
    assert bare.log.runs[0].status == "stall"                                # measured at 71.5 s
    res = _carrot_loop_in_8_m_s(None, 100.0)                                # the default: 8.25 m/s
    run = res.log.runs[0]
    assert run.status == "completed"
    alpha = np.degrees(np.asarray(run.channels["air"]["alpha_rad"], float))
    va = np.asarray(run.channels["state"]["airspeed_m_s"], float)
    assert alpha.max() < 13.0                            # the CL plateau ends near 14 deg; measured 10.7
    assert va.min() > 8.6                                # 1.15 x the 7.5 m/s stall; measured 8.90 m/s

"""PX4's NPFG (``uavguide.guidance.npfg``) against its paper's definitions and the physics of
flying a curved ground track in wind."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavguide.commands import G_M_S2, OuterLoopConfig
from uavguide.guidance.npfg import (FEASIBILITY_BUFFER_M_S, NpfgLaw, air_velocity_reference, bearing_feasibility,
                                    look_ahead_angle_rad, track_error_bound_m)
from uavguide.mission.loader import mission_from_data
from uavguide.paths import query as Q
from uavguide.paths.spec import path_from_spec
from uavguide.sim.runner import SimOptions, fly_mission
from uavguide.types import VehicleState

OUTER = OuterLoopConfig(roll_limit_rad=math.radians(45.0))
V = 11.5


def _state(n=0.0, e=0.0, course_deg=0.0, speed=V, wind=(0.0, 0.0), t=0.0, heading_deg=None):
    """Ground velocity = air velocity (airspeed V along the heading) + wind."""
    h = math.radians(course_deg if heading_deg is None else heading_deg)
    vn, ve = speed * math.cos(h) + wind[0], speed * math.sin(h) + wind[1]
    return VehicleState(t, n, e, -50.0, vn, ve, 0.0, 0.0, 0.0, h, 0.0, 0.0, 0.0, speed, wind[0], wind[1], 0.0)


def _law(spec, **kw):
    return NpfgLaw(Q.query_for_path2d(path_from_spec({"altitude_m": 50.0, **spec})), outer=OUTER, **kw)


def test_the_track_error_bound_and_look_ahead_are_the_papers():
    T_b = 10.0 * 0.7
    assert track_error_bound_m(11.5, T_b) == pytest.approx(11.5 * 7.0)
    # the slow-speed form meets V_g T_b at 1 m/s with the same value and slope (smooth)
    assert track_error_bound_m(1.0 - 1e-9, T_b) == pytest.approx(track_error_bound_m(1.0 + 1e-9, T_b), abs=1e-6)
    assert track_error_bound_m(0.0, T_b) == pytest.approx(0.5 * T_b) and track_error_bound_m(0.0, T_b) > 0
    assert look_ahead_angle_rad(0.0) == pytest.approx(math.pi / 2) and look_ahead_angle_rad(1.0) == 0.0
    assert look_ahead_angle_rad(2.0) == 0.0 and look_ahead_angle_rad(0.5) == pytest.approx(math.pi / 8)


def test_on_a_line_with_its_heading_there_is_no_correction_and_far_off_it_points_straight_in():
    law = _law({"type": "line", "angle_deg": 0})
    assert law.step(_state(e=0.0)).command.roll_rad == pytest.approx(0.0, abs=1e-12)
    # beyond the bound e_b = V T zeta = 80.5 m the bearing is the perpendicular: eta = -90 deg
    out = _law({"type": "line", "angle_deg": 0}).step(_state(e=200.0))
    a = V * (4 * math.pi * 0.7 / 10.0) * (-math.pi / 2)
    assert out.command.roll_rad == pytest.approx(max(-math.radians(45), math.atan(a / G_M_S2)), rel=1e-9)
    # mirror: the other side, the other way
    assert _law({"type": "line", "angle_deg": 0}).step(_state(e=-200.0)).command.roll_rad == \
        pytest.approx(-out.command.roll_rad, rel=1e-12)


def test_on_a_circle_in_still_air_the_command_is_the_centripetal_bank():
    R = 80.0
    law = _law({"type": "circle", "radius_m": R, "direction": -1})     # clockwise: right turns
    roll = law.step(_state(n=R, course_deg=90.0)).command.roll_rad
    assert roll == pytest.approx(math.atan(V ** 2 / (G_M_S2 * R)), rel=1e-6)


@pytest.mark.parametrize("wind", [(0.0, 5.0), (-4.0, 3.0), (6.0, 0.0)])
def test_the_curvature_feed_forward_is_the_turn_the_ground_track_needs_in_wind(wind):
    """On the circle, with the ground velocity along it: the air velocity that keeps the ground
    track on the circle is a(chi) = V_g(chi) t(chi) - w, |a| = V_a.  Its direction psi(chi),
    differentiated numerically here, times chi_dot = V_g / R is the air-relative turn rate; the
    law's command must be V_a times that (its feedback term vanishes on the track)."""
    R, wn, we = 80.0, wind[0], wind[1]

    def air_heading(chi):
        t = np.array([math.cos(chi), math.sin(chi)])
        w = np.array([wn, we])
        w_c = t[0] * w[1] - t[1] * w[0]
        vg = math.sqrt(V * V - w_c * w_c) + float(t @ w)
        a = vg * t - w
        return math.atan2(a[1], a[0]), vg

    for theta in np.linspace(0.0, 2 * math.pi, 7)[:-1]:                # points round the circle
        n, e = R * math.cos(theta), R * math.sin(theta)
        chi = theta + math.pi / 2                                      # clockwise travel
        psi, vg = air_heading(chi)
        h = 1e-6
        dpsi = math.remainder(air_heading(chi + h)[0] - air_heading(chi - h)[0], 2 * math.pi) / (2 * h)
        accel = V * dpsi * vg / R
        law = _law({"type": "circle", "radius_m": R, "direction": -1})
        st = VehicleState(0.0, n, e, -50.0, vg * math.cos(chi), vg * math.sin(chi), 0.0, 0.0, 0.0, psi,
                          0.0, 0.0, 0.0, V, wn, we, 0.0)
        out = law.step(st)
        assert out.command.heading_rate_cmd_rad_s * V == pytest.approx(accel, rel=1e-5, abs=1e-6), theta


def test_the_bearing_feasibility_and_the_air_velocity_reference():
    # still air: feasible, the air velocity is the bearing at airspeed
    assert bearing_feasibility(0.0, 0.0, V) == 1.0
    ax, ay, f = air_velocity_reference(1.0, 0.0, 0.0, 0.0, V)
    assert (ax, ay, f) == pytest.approx((V, 0.0, 1.0))
    # a 5 m/s crosswind from the west: the air velocity crabs into it, the ground velocity is on b
    ax, ay, f = air_velocity_reference(1.0, 0.0, 0.0, 5.0, V)
    assert math.hypot(ax, ay) == pytest.approx(V) and f == 1.0
    assert ay + 5.0 == pytest.approx(0.0, abs=1e-12) and ax + 0.0 > 0
    # a crosswind beyond the airspeed cannot be flown: feasibility 0, least drift (against the wind)
    assert bearing_feasibility(V + 1.0, 0.0, V) == 0.0
    ax, ay, f = air_velocity_reference(1.0, 0.0, 0.0, 15.0, V)
    assert f == 0.0 and math.hypot(ax, ay) == pytest.approx(V) and ay < 0
    # a headwind above the airspeed along b: infeasible; just under it by half the buffer: a ramp
    assert bearing_feasibility(0.0, -(V + 0.5), V) == 0.0
    assert bearing_feasibility(0.0, -(V - 0.5 * FEASIBILITY_BUFFER_M_S), V) == pytest.approx(0.5)


@pytest.mark.parametrize("path, start", [
    ({"type": "line", "angle_deg": 0, "altitude_m": 50}, {"north_m": 0, "east_m": 200, "altitude_m": 50,
                                                           "heading_deg": 180}),
    ({"type": "circle", "radius_m": 80, "altitude_m": 50}, {"north_m": -280, "east_m": 0, "altitude_m": 50,
                                                             "heading_deg": 90}),
])
def test_converges_from_200_m_off_in_4_m_s_of_wind(path, start):
    data = {"name": "npfg", "model": "reduced", "initial_state": start, "path": path,
            "guidance": {"law": "npfg"}, "wind": {"north_m_s": 0, "east_m_s": 4},
            "sim": {"duration_s": 200, "physics_rate_hz": 60}}
    res = fly_mission(mission_from_data(data, "npfg.yaml"), SimOptions())
    st = res.log.runs[0].channels["state"]
    t, n, e = (np.asarray(st[k], float) for k in ("t_s", "north_m", "east_m"))
    err = np.abs(e) if path["type"] == "line" else np.abs(np.hypot(n, e) - 80.0)
    assert err[0] > 190 and np.max(err[t > 100]) < 2.0


def test_a_closed_waypoint_loop_is_flown_as_the_loop_alone():
    """The Dubins-airplane loop through four waypoints in 4 m/s of wind (the planner's lead-in
    from the start does not join the loop's end, so it is not part of a closed path's query):
    measured steady lateral RMS 2.17 m (the HGVF 2.14 m); its maximum, 13.6 m, is in the
    minimum-radius turns, which no law can hold over the ground in wind."""
    data = {"name": "npfgw", "model": "reduced",
            "initial_state": {"north_m": -200, "east_m": -30, "altitude_m": 50, "heading_deg": 0},
            "path": {"type": "waypoints", "waypoints_m": [[0, 0, 50], [400, 0, 60], [400, 400, 60], [0, 400, 50]],
                     "closed": True},
            "guidance": {"law": "npfg"}, "wind": {"north_m_s": 0, "east_m_s": 4},
            "sim": {"duration_s": 300, "physics_rate_hz": 60}}
    from uavguide.summary import flight_summary

    res = fly_mission(mission_from_data(data, "npfgw.yaml"), SimOptions())
    s = flight_summary(res)
    assert s["status"] == "completed"
    assert s["steady_lateral_rms_m"] < 5.0 and s["steady_vertical_rms_m"] < 0.1    # measured 2.17, 0.018

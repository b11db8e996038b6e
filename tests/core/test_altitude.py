"""The TECS-like altitude loop: closed forms and what it must do in flight."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavguide.commands import AltitudeLoop, flight_path_for_altitude
from uavguide.mission.loader import load_mission, load_mission_text
from uavguide.sim.runner import SimOptions, fly_mission
from uavguide.summary import flight_summary


def test_without_feedback_and_integral_it_is_the_first_order_loop():
    loop = AltitudeLoop(0.3, 0.0, 0.0, math.radians(15))
    for err in (-30.0, -2.0, 0.0, 1.5, 40.0):
        assert loop.step(0.0, 100.0, 100.0 - err, 0.0, 11.5) == flight_path_for_altitude(
            100.0, 100.0 - err, 11.5, 0.3, math.radians(15))


def test_climb_rate_feedback_and_feed_forward():
    loop = AltitudeLoop(0.5, 1.5, 0.0, math.radians(15))
    # on the reference, climbing at 1 m/s: demand 0, error -1 m/s -> Va sin(gamma) = -1.5
    gamma, _ = loop.step(0.0, 50.0, 50.0, 1.0, 10.0)
    assert 10.0 * math.sin(gamma) == pytest.approx(-1.5)
    # a path climbing at 0.8 m/s, flown on it at that rate: gamma = asin(0.8 / Va)
    gamma, _ = loop.step(0.1, 50.0, 50.0, 0.8, 10.0, climb_rate_ref_m_s=0.8)
    assert gamma == pytest.approx(math.asin(0.08))


def test_integral_winds_up_only_when_it_helps():
    loop = AltitudeLoop(0.5, 1.0, 1.0, math.radians(10))
    for k in range(200):                     # far below: saturated climbing, error positive
        gamma, sat = loop.step(k * 0.1, 500.0, 0.0, 0.0, 11.5)
        assert sat and gamma == pytest.approx(math.radians(10))
    assert loop.integral_m_s == 0.0


def updraft_mission(climb_gain: float, integral: float) -> str:
    return ("name: updraft\nmodel: reduced\n"
            "initial_state: {north_m: 0, east_m: 0, altitude_m: 60, heading_deg: 0}\n"
            "wind: {north_m_s: 0, east_m_s: 0, down_m_s: -1.0}\n"          # a steady 1 m/s updraft
            "path: {type: line, angle_deg: 0, altitude_m: 60}\n"
            f"guidance: {{k_n: 0.05, k_delta: 1.0, altitude_gain_1_s: 0.5, climb_rate_gain: {climb_gain}, "
            f"climb_rate_integral_1_s: {integral}}}\n"
            "sim: {duration_s: 120, physics_rate_hz: 60}\n")


def test_the_integral_removes_the_steady_altitude_error_in_an_updraft():
    """A P-only loop settles where k_h e = -w_up: 2 m high in a 1 m/s updraft with k_h 0.5;
    with the integral the error goes to zero.  Measured errors from those closed forms:
    1e-13 m (P-only, at the floor) and 1.9e-5 m (with the integral)."""
    for gains, expected, tol in (((0.0, 0.0), 2.0, 1e-6), ((1.5, 0.25), 0.0, 5e-5)):
        res = fly_mission(load_mission_text(updraft_mission(*gains), "u.yaml"), SimOptions())
        st = res.log.runs[0].channels["state"]
        late = st["t_s"] > 100.0
        assert np.mean(-st["down_m"][late] - 60.0) == pytest.approx(expected, abs=tol), gains


def test_seed_sinusoid_altitude_in_light_turbulence_on_jsbsim():
    """Issue target: altitude RMS <= 1.0 m in light turbulence (2.1 m with the old P-only loop;
    measured 0.46 m: the target is kept, it is already within 2.2x)."""
    s = flight_summary(fly_mission(load_mission("seed000_sinusoid"), SimOptions()))
    assert s["status"] == "completed"
    assert s["altitude_rms_m"] <= 1.0                  # target; measured 0.46 m

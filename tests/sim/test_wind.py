"""The wind the aircraft feels, checked against physics, not against the code's own numbers.

* The felt wind is the ground velocity (the state) minus the velocity relative to the air
  (for JSBSim: its body-axis air velocity rotated by the attitude), averaged over a
  steady flight: it must equal the mission's mean wind on every model.
* A crab angle on a straight line in a crosswind equals asin(w / Va).
* A circle flown in wind at constant airspeed swings the ground speed by 2 w.
* The Dryden turbulence has the MIL-F-8785C standard deviations and correlation time.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavguide.mission.loader import load_mission_text
from uavguide.sim.runner import SimOptions, fly_mission
from uavguide.sim.wind import DrydenTurbulence, Gust, Shear, WindEstimator, WindModel
from uavguide.summary import flight_summary

MODELS = ("jsbsim", "reduced", "unicycle")
VA = 11.5


def line_mission(model: str, wind_ne, *, angle_deg: float = 0.0, duration_s: float = 60.0, extra: str = "") -> str:
    return (f"name: line_{model}\nmodel: {model}\n"
            f"initial_state: {{north_m: 0, east_m: 0, altitude_m: 60, heading_deg: {angle_deg}}}\n"
            f"wind: {{north_m_s: {wind_ne[0]}, east_m_s: {wind_ne[1]}{extra}}}\n"
            f"path: {{type: line, point_m: [0, 0], angle_deg: {angle_deg}, altitude_m: 60}}\n"
            "guidance: {k_n: 0.05, k_delta: 1.0, rate_hz: 60}\n"
            f"sim: {{duration_s: {duration_s}, physics_rate_hz: 60}}\n"
            "geofence: {radius_m: 5000}\n")


def fly(text: str, **opts):
    res = fly_mission(load_mission_text(text, "wind_test.yaml"), SimOptions(**opts))
    return res, res.log.runs[0].channels


def felt_wind(ch, t_from_s: float = 0.0) -> np.ndarray:
    st, air = ch["state"], ch["air"]
    k = st["t_s"] >= t_from_s
    return np.array([np.mean((st[f"v_{a}_m_s"] - air[f"air_v_{a}_m_s"])[k]) for a in ("north", "east", "down")])


# ------------------------------------------------------------------ felt wind, every model

@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("wind_ne", [(0.0, 0.0), (0.0, 8.0), (-8.0, 0.0), (4.0, -4.0), (2.0, 5.5)])
def test_felt_wind_equals_the_mission_wind(model, wind_ne):
    """Measured: the kinematic models exactly, JSBSim to 1.7e-9 m/s (mean) and 6e-14 m/s
    (first step); the bounds are absolute floors."""
    res, ch = fly(line_mission(model, wind_ne, duration_s=40.0))
    assert res.log.runs[0].status == "completed"
    felt = felt_wind(ch, 5.0)
    assert np.max(np.abs(felt - [wind_ne[0], wind_ne[1], 0.0])) < 1e-6, felt
    # the aircraft flies in the air mass from the first step: no start-up transient
    st, air = ch["state"], ch["air"]
    first = np.array([st["v_north_m_s"][0] - air["air_v_north_m_s"][0], st["v_east_m_s"][0] - air["air_v_east_m_s"][0]])
    assert np.allclose(first, wind_ne, rtol=0.0, atol=1e-6), first
    assert abs(ch["state"]["airspeed_m_s"][0] - VA) < 1e-6       # measured 9e-15 m/s


def test_felt_wind_is_reported_in_the_summary():
    res, _ = fly(line_mission("jsbsim", (0.0, 6.0), duration_s=30.0))
    s = flight_summary(res)
    assert s["felt_wind_ned_m_s"] == pytest.approx([0.0, 6.0, 0.0], abs=1e-6)   # measured 9e-10 m/s
    assert s["wind_above_airspeed_fraction"] == 0.0


# ------------------------------------------------------------------ crab angle

# worst over w = 4 and 8 m/s of |mean course|, |crab - asin(w/Va)|, |yaw + asin(w/Va)|, deg:
# JSBSim 2.0e-4, 7.0e-4, 8.0e-4; reduced 2.9e-5, 4e-11, 2.9e-5; unicycle 1.0e-5, 6e-12, 1.0e-5
CRAB_TOL_DEG = {"jsbsim": 2e-3, "reduced": 1e-4, "unicycle": 3e-5}


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("w", [4.0, 8.0])
def test_crab_angle_in_a_crosswind_is_asin_w_over_va(model, w):
    """Tracking North with the wind blowing East: the air velocity must point west of North
    by asin(w / Va) so that its east part cancels the wind (bounds: CRAB_TOL_DEG)."""
    tol = CRAB_TOL_DEG[model]
    res, ch = fly(line_mission(model, (0.0, w), duration_s=60.0))
    st = ch["state"]
    k = st["t_s"] >= 30.0
    course = np.arctan2(st["v_east_m_s"][k], st["v_north_m_s"][k])
    air = ch["air"]
    air_dir = np.arctan2(air["air_v_east_m_s"][k], air["air_v_north_m_s"][k])
    crab = np.degrees(np.mean(course - air_dir))
    assert abs(np.degrees(np.mean(course))) < tol          # the track is North
    assert crab == pytest.approx(math.degrees(math.asin(w / VA)), abs=tol)
    # and the heading (yaw) agrees with the air-velocity direction (coordinated flight)
    yaw_deg = np.degrees(np.angle(np.mean(np.exp(1j * st["yaw_rad"][k]))))   # JSBSim's yaw is 0..2 pi
    assert abs(yaw_deg + math.degrees(math.asin(w / VA))) < tol


# ------------------------------------------------------------------ circle in wind

# relative errors of (swing vs 2 w, max vs Va + w, min vs Va - w); measured JSBSim 2.7 %,
# 1.3 %, 0.17 % (its airspeed is held only to ~0.1 m/s in the turn); kinematic models < 1.5e-7
CIRCLE_REL_TOL = {"jsbsim": (0.06, 0.03, 0.005), "reduced": (1e-6,) * 3, "unicycle": (1e-6,) * 3}


@pytest.mark.parametrize("model", MODELS)
def test_circle_in_wind_swings_the_ground_speed_by_twice_the_wind(model):
    w = 4.0
    tol_swing, tol_max, tol_min = CIRCLE_REL_TOL[model]
    text = (f"name: circ\nmodel: {model}\n"
            "initial_state: {north_m: -150, east_m: 0, altitude_m: 60, heading_deg: 90}\n"
            f"wind: {{north_m_s: 0, east_m_s: {w}}}\n"
            "path: {type: circle, radius_m: 150, altitude_m: 60}\n"
            "guidance: {k_n: 0.01, k_delta: 1.0, rate_hz: 60}\n"
            "sim: {duration_s: 240, physics_rate_hz: 60}\n")
    res, ch = fly(text)
    st = ch["state"]
    k = st["t_s"] >= 120.0                               # > one lap (82 s at 11.5 m/s) after converging
    vg = np.hypot(st["v_north_m_s"][k], st["v_east_m_s"][k])
    va = st["airspeed_m_s"][k]
    swing = np.max(vg) - np.min(vg)
    assert swing == pytest.approx(2 * w, rel=tol_swing), (swing, np.ptp(va))
    # tracking downwind Vg = Va + w, upwind Va - w (the airspeed is held)
    assert np.max(vg) == pytest.approx(VA + w, rel=tol_max) and np.min(vg) == pytest.approx(VA - w, rel=tol_min)


# ------------------------------------------------------------------ the wind model's parts

def test_gusts_follow_the_one_minus_cosine_shape_and_add_up():
    g1 = Gust(10.0, (0.0, 0.0, -3.0), rise_s=2.0, steady_s=1.0, fall_s=4.0)
    g2 = Gust(11.0, (2.0, 0.0, 0.0), rise_s=1.0, steady_s=0.0, fall_s=1.0)
    wm = WindModel((1.0, 0.0, 0.0), gusts=[g1, g2])
    assert not wm.is_constant
    assert wm.velocity_ned(9.99, 0, 0, -50) == (1.0, 0.0, 0.0)
    assert wm.velocity_ned(11.0, 0, 0, -50)[2] == pytest.approx(-1.5)           # half way up g1
    assert wm.velocity_ned(12.0, 0, 0, -50) == pytest.approx((3.0, 0.0, -3.0))  # g1 full, g2 at its peak
    assert wm.velocity_ned(15.0, 0, 0, -50)[2] == pytest.approx(-1.5)           # half way down g1
    assert wm.velocity_ned(17.5, 0, 0, -50) == (1.0, 0.0, 0.0)


def test_shear_profiles_match_their_closed_forms():
    p = Shear("power", reference_altitude_m=10.0, exponent=1 / 7)
    wm = WindModel((0.0, 5.0, 0.0), shear=p)
    assert wm.velocity_ned(0, 0, 0, -10.0)[1] == pytest.approx(5.0)
    assert wm.velocity_ned(0, 0, 0, -80.0)[1] == pytest.approx(5.0 * 8 ** (1 / 7))
    assert wm.velocity_ned(0, 0, 0, 5.0) == (0.0, 0.0, 0.0)                  # below the ground
    lg = Shear("log", reference_altitude_m=10.0, roughness_m=0.1)
    wl = WindModel((5.0, 0.0, 0.0), shear=lg)
    assert wl.velocity_ned(0, 0, 0, -100.0)[0] == pytest.approx(5.0 * math.log(1000) / math.log(100))


def test_turning_wind_direction():
    wm = WindModel((4.0, 0.0, 0.0), direction_rate_rad_s=math.radians(1.0))
    n, e, _ = wm.velocity_ned(90.0, 0, 0, -50)
    assert (n, e) == pytest.approx((0.0, 4.0), abs=1e-12)                   # turned 90 deg clockwise


def test_sheared_wind_is_felt_at_flight_altitude_on_jsbsim():
    """Mean 4 m/s at 10 m, power law 1/7: at 60 m the aircraft must feel 4 * 6^(1/7)."""
    extra = ", shear: {profile: power, reference_altitude_m: 10, exponent: 0.142857}"
    res, ch = fly(line_mission("jsbsim", (0.0, 4.0), duration_s=30.0, extra=extra))
    expected = 4.0 * 6.0 ** 0.142857
    assert felt_wind(ch, 5.0)[1] == pytest.approx(expected, abs=1e-5)     # measured 2.5e-6 m/s


@pytest.mark.parametrize("model", ["jsbsim", "reduced"])
def test_discrete_gust_is_felt(model):
    extra = ", gusts: [{start_s: 10, velocity_ned_m_s: [0, 0, -3], rise_s: 1, steady_s: 3, fall_s: 1}]"
    res, ch = fly(line_mission(model, (0.0, 3.0), duration_s=20.0, extra=extra))
    st, air = ch["state"], ch["air"]
    t = st["t_s"]
    felt_d = st["v_down_m_s"] - air["air_v_down_m_s"]
    # measured (both models) 9e-11, 0 and 2e-15 m/s: absolute floors
    assert np.max(np.abs(felt_d[t < 9.9])) < 1e-6
    assert np.mean(felt_d[(t > 11.5) & (t < 13.5)]) == pytest.approx(-3.0, abs=1e-6)   # a 3 m/s updraft
    assert np.max(np.abs(felt_d[t > 15.5])) < 1e-6
    # the default estimate is the steady wind: gusts are not in it
    assert np.max(np.abs(st["wind_down_m_s"])) < 1e-9


def test_dryden_turbulence_has_the_milspec_intensities_and_correlation():
    w20, va, dt, alt = 7.7167, 11.5, 1.0 / 60.0, 10.0         # light, at 10 m
    sig_uv, sig_w, l_uv, l_w = DrydenTurbulence.scales(w20, alt)
    assert sig_w == pytest.approx(0.1 * w20)
    h_ft = alt / 0.3048
    assert l_uv == pytest.approx(h_ft / (0.177 + 0.000823 * h_ft) ** 1.2 * 0.3048)
    turb = DrydenTurbulence(w20, va, dt, seed=5)
    n = 200_000
    x = np.array([turb.at((k + 1) * dt, alt) for k in range(n)])
    std = x.std(axis=0)
    # seeded; measured +1.0 %, -1.8 %, -0.4 % (the sampling spread of 200 000 correlated
    # samples is ~1-2 %)
    assert std[0] == pytest.approx(sig_uv, rel=0.04) and std[1] == pytest.approx(sig_uv, rel=0.04)
    assert std[2] == pytest.approx(sig_w, rel=0.04)
    # u is first order: its autocorrelation at lag T = L/V is 1/e
    lag = int(round(l_uv / va / dt))
    u = x[:, 0] - x[:, 0].mean()
    rho = float(np.dot(u[:-lag], u[lag:]) / np.dot(u, u))
    assert rho == pytest.approx(math.exp(-1.0), abs=0.04)                   # measured +0.019
    # seeded: the same seed gives the same series, another seed another
    again = DrydenTurbulence(w20, va, dt, seed=5)
    other = DrydenTurbulence(w20, va, dt, seed=6)
    assert again.at(dt * 10, alt) == tuple(x[9]) and other.at(dt * 10, alt) != tuple(x[9])


def test_reduced_and_jsbsim_fly_the_same_turbulence_class():
    """Light MIL-F-8785C turbulence at 60 m: the felt wind's spread is alike on both models."""
    extra = ", turbulence: {type: milspec, intensity: light}"
    spreads = {}
    for model in ("jsbsim", "reduced"):
        _, ch = fly(line_mission(model, (0.0, 4.0), duration_s=300.0, extra=extra))
        st, air = ch["state"], ch["air"]
        felt = np.array([st[f"v_{a}_m_s"] - air[f"air_v_{a}_m_s"] for a in ("north", "east", "down")])
        spreads[model] = felt.std(axis=1)
    sig_uv, sig_w, _, _ = DrydenTurbulence.scales(7.7167, 60.0)
    # measured s / sigma: JSBSim 0.76, 1.16, 1.00; reduced 1.07, 1.02, 0.89 (300 s, one seed)
    for model, s in spreads.items():
        assert np.all(np.abs(s[:2] / sig_uv - 1.0) < 0.4), (model, s, sig_uv)
        assert abs(s[2] / sig_w - 1.0) < 0.25, (model, s, sig_w)


def test_wind_estimates_noise_bias_and_lag():
    steady, total = (0.0, 4.0, 0.0), (1.0, 6.0, 0.5)
    assert WindEstimator().estimate(0.0, steady, total) == steady
    assert WindEstimator(bias_ned_m_s=(0.5, -1, 0)).estimate(0.0, steady, total) == (0.5, 3.0, 0.0)
    noisy = WindEstimator(noise_m_s=0.3, seed=1)
    xs = np.array([noisy.estimate(0.0, steady, total) for _ in range(4000)])
    assert xs.std(axis=0) == pytest.approx([0.3, 0.3, 0.3], rel=0.02)       # measured -0.64 %
    lag = WindEstimator(lag_s=2.0)
    assert lag.estimate(0.0, steady, (0.0, 0.0, 0.0)) == (0.0, 0.0, 0.0)
    # a step of the true wind: 1 - 1/e of it after one time constant
    for k in range(1, 121):
        out = lag.estimate(k / 60.0, steady, (0.0, 10.0, 0.0))
    assert out[1] == pytest.approx(10.0 * (1 - math.exp(-1.0)), rel=1e-9)


def test_lagged_estimate_reaches_guidance_in_flight():
    extra = ", estimate: {lag_s: 5.0, bias_ned_m_s: [0.5, 0, 0]}"
    _, ch = fly(line_mission("reduced", (0.0, 4.0), duration_s=20.0, extra=extra))
    est = ch["state"]["wind_east_m_s"]
    assert est[0] == pytest.approx(4.0, abs=1e-9)          # started at the truth
    assert np.all(ch["state"]["wind_north_m_s"] == pytest.approx(0.5))

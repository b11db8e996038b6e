"""The seed's four HGVF scenarios and their JSBSim versions fly to the README's figures.

Bounds are about 2-3x the figures flown today (seeded, deterministic runs), written beside
each bound.  Besides the summary's own cross-track figures, the flown logs are checked
against closed forms computed here: the distance to a 3-D line, the radius and pitch of a
helix or arc, the coordinated-turn bank atan(V^2 / (g R)), the felt wind (ground minus air
velocity) and the crab angle asin(w_perp / V_a)."""

import functools
import math

import numpy as np
import pytest

from uavguide.mission.loader import load_mission
from uavguide.sim.runner import SimOptions, fly_mission
from uavguide.summary import flight_summary

G = 9.80665


@functools.lru_cache(maxsize=None)
def _fly(name):
    """Each mission flown once per session (default options): several tests read one flight."""
    return fly_mission(load_mission(name), SimOptions())


def _channels(res, name):
    return {k: np.asarray(v, float) for k, v in res.log.runs[0].channels[name].items()}


def _positions(st):
    return np.stack([st["north_m"], st["east_m"], st["down_m"]], axis=1)


@pytest.mark.parametrize("name, rms_m", [
    ("hgvf_s1_line", 0.2),        # measured 0.072 m (end overshoot, see the closed-form test)
    ("hgvf_s2_figure8", 3.0),     # measured 1.34 m
    ("hgvf_s3_holding", 1.0),     # measured 0.42 m
    ("hgvf_s4_spath", 2.0)])      # measured 0.80 m
def test_seed_scenarios_complete_on_the_reduced_model(name, rms_m):
    """Steady cross-track RMS (summary) of the seed's scenarios on the reduced model."""
    m = load_mission(name)
    assert (m.model, m.airframe.airspeed_m_s, m.guidance.rate_hz) == ("reduced", 50.0, 10.0)
    s = flight_summary(_fly(name))
    assert s["status"] in ("completed", "path_complete")
    assert s["steady_cross_track_rms_m"] < rms_m


def test_seed_line_distance_from_the_closed_form():
    """hgvf_s1_line: after 80 s the 3-D distance |(p - p0) x t| to the line from (0, 0, 100 m)
    to (4000, 0, 366 m) stays at round-off on the reduced model (measured max 1.5e-9 m).  The
    summary's 0.072 m RMS (max 1.40 m) above is the last sample alone, 1.4 m past the line's
    end: the polyline metric counts the overshoot past the end half-plane as cross-track."""
    st = _channels(_fly("hgvf_s1_line"), "state")
    p0, p1 = np.array([0.0, 0.0, -100.0]), np.array([4000.0, 0.0, -366.0])
    t = (p1 - p0) / np.linalg.norm(p1 - p0)
    steady = st["t_s"] >= 80.0
    assert steady.sum() > 300
    d = np.linalg.norm(np.cross(_positions(st)[steady] - p0, t), axis=1)
    assert np.max(d) < 1e-6                                   # measured 1.5e-9 m


def test_holding_pattern_radius_and_bank_from_closed_forms():
    """hgvf_s3_holding (no wind, Va 50 m/s, right turns of R = 600 m about (3000, 600) and
    legs along east = 0 and east = 1200): after 200 s the distance to the north turn's centre
    stays near R, the legs stay near their lines, and the mean bank on the turn is the
    coordinated-turn bank atan(V^2 / (g R)) = 23.0 deg."""
    res = _fly("hgvf_s3_holding")
    st = _channels(res, "state")
    steady = st["t_s"] >= 200.0
    on_arc = steady & (st["north_m"] > 3100.0)
    assert on_arc.sum() > 100
    r = np.hypot(st["north_m"][on_arc] - 3000.0, st["east_m"][on_arc] - 600.0)
    assert np.sqrt(np.mean((r - 600.0) ** 2)) < 1.0          # measured 0.36 m
    assert np.max(np.abs(r - 600.0)) < 5.0                    # measured 2.4 m (turn entry)
    va = float(np.mean(st["airspeed_m_s"][on_arc]))
    bank = math.degrees(math.atan(va ** 2 / (G * 600.0)))
    assert abs(math.degrees(np.mean(st["roll_rad"][on_arc])) - bank) < 0.5   # measured 0.10 deg
    on_legs = steady & (st["north_m"] > 100.0) & (st["north_m"] < 2900.0)
    lateral = np.minimum(np.abs(st["east_m"][on_legs]), np.abs(st["east_m"][on_legs] - 1200.0))
    assert np.sqrt(np.mean(lateral ** 2)) < 0.6               # measured 0.24 m


@pytest.mark.parametrize("name, rms_m", [
    ("hgvf_line_jsbsim", 0.1),     # measured 0.037 m
    ("hgvf_holding_jsbsim", 0.25),  # measured 0.10 m
    ("hgvf_spath_jsbsim", 0.3),    # measured 0.13 m
    ("hgvf_helix_jsbsim", 1.0)])   # measured 0.38 m
def test_lines_arcs_and_helices_on_jsbsim_in_wind(name, rms_m):
    """Steady 3-D cross-track RMS (summary) in a 4 m/s crosswind, no sustained roll saturation
    on the curve (measured 0.0 for all four), and the felt wind: ground minus air velocity
    equals the mission's wind (0, 4, 0) m/s."""
    m = load_mission(name)
    assert m.model == "jsbsim" and m.wind.east_m_s == 4.0
    res = _fly(name)
    s = flight_summary(res)
    assert s["status"] in ("completed", "path_complete")
    assert s["steady_cross_track_rms_m"] <= rms_m
    assert s["steady_roll_cmd_saturated_fraction"] < 0.01
    st, air = _channels(res, "state"), _channels(res, "air")
    n = min(len(st["t_s"]), len(air["t_s"]))
    felt = np.stack([st["v_north_m_s"][:n] - air["air_v_north_m_s"][:n],
                     st["v_east_m_s"][:n] - air["air_v_east_m_s"][:n],
                     st["v_down_m_s"][:n] - air["air_v_down_m_s"][:n]], axis=1)
    assert np.allclose(felt, [0.0, 4.0, 0.0], atol=1e-6)


def test_jsbsim_line_distance_and_crab_angle_from_closed_forms():
    """hgvf_line_jsbsim: the line from (0, 0, 50 m) to (600, 0, 90 m).  After 45 s the 3-D
    distance |(p - p0) x t| of the flown track to that line stays small, and the aircraft
    crabs into the 4 m/s wind from the west: heading = course - asin(w_perp / V_a,h)
    (V_a,h the horizontal airspeed, course 0 on the line)."""
    res = _fly("hgvf_line_jsbsim")
    st, air = _channels(res, "state"), _channels(res, "air")
    p0, p1 = np.array([0.0, 0.0, -50.0]), np.array([600.0, 0.0, -90.0])
    t = (p1 - p0) / np.linalg.norm(p1 - p0)
    on_line = (st["t_s"] >= 45.0) & (st["north_m"] >= 0.0) & (st["north_m"] <= 600.0)
    assert on_line.sum() > 1000
    d = np.linalg.norm(np.cross(_positions(st)[on_line] - p0, t), axis=1)
    assert np.sqrt(np.mean(d ** 2)) < 0.1                      # measured 0.037 m
    assert np.max(d) < 0.15                                    # measured 0.044 m
    n = min(len(st["t_s"]), len(air["t_s"]))
    sel = on_line[:n]
    va_h = np.hypot(air["air_v_north_m_s"][:n][sel], air["air_v_east_m_s"][:n][sel])
    crab = -np.arcsin(4.0 / va_h)
    heading = np.array([math.remainder(y, 2 * math.pi) for y in st["yaw_rad"][:n][sel]])
    assert np.max(np.abs(heading - crab)) < math.radians(0.1)  # measured 0.031 deg (crab -20.5 deg)


def test_jsbsim_helix_radius_and_pitch_from_closed_forms():
    """hgvf_helix_jsbsim: centre (0, 0), R 60 m, clockwise from the polar angle 180 deg at
    40 m, climbing at 5 deg through 3 turns.  After 40 s: |r - R| small; altitude versus the
    closed form 40 + R tan(5 deg) (theta - pi) of the unwrapped polar angle theta; the flight
    ends after 3 turns near 40 + 6 pi R tan(5 deg) = 138.9 m."""
    res = _fly("hgvf_helix_jsbsim")
    st = _channels(res, "state")
    steady = st["t_s"] >= 40.0
    r = np.hypot(st["north_m"][steady], st["east_m"][steady])
    assert np.sqrt(np.mean((r - 60.0) ** 2)) < 0.1            # measured 0.037 m
    theta = np.unwrap(np.arctan2(st["east_m"], st["north_m"]))
    alt_helix = 40.0 + 60.0 * math.tan(math.radians(5.0)) * (theta - math.pi)
    dz = -st["down_m"][steady] - alt_helix[steady]
    assert np.sqrt(np.mean(dz ** 2)) < 1.0                    # measured 0.38 m
    assert np.max(np.abs(dz)) < 1.5                           # measured 0.71 m
    assert abs((theta[-1] - theta[0]) - 6 * math.pi) < 0.02   # measured 0.0015 rad
    top_m = 40.0 + 6 * math.pi * 60.0 * math.tan(math.radians(5.0))
    assert abs(-st["down_m"][-1] - top_m) < 1.0                # measured 0.39 m


def test_open_paths_end_with_path_complete():
    """The S path ends on its own at the end half-plane, near its end point (280, 0) at 60 m."""
    res = fly_mission(load_mission("hgvf_spath_jsbsim"), SimOptions(duration_s=200))
    run = res.log.runs[0]
    assert run.status == "path_complete"
    assert run.channels["state"]["t_s"][-1] < 70.0     # it ended on its own; measured 46.6 s
    assert run.channels["hgvf"]["active_index"][-1] == 2
    st = _channels(res, "state")
    end = _positions(st)[-1]
    assert np.linalg.norm(end[1:] - [0.0, -60.0]) < 0.3   # measured 0.12 m
    assert 280.0 <= end[0] < 280.5      # the end half-plane north >= 280; measured 280.02 m


def test_cli_writes_3d_outputs_and_replots_from_the_log(tmp_path):
    import json

    from uavguide.cli.main import main

    out = tmp_path / "o"
    assert main(["sim", "hgvf_spath_jsbsim", "--out", str(out), "--no-progress"]) == 0
    for name in ("flight.mcap", "track.png", "track3d.png", "errors.png", "attitude.png", "summary.json"):
        assert (out / name).stat().st_size > 1000, name
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "path_complete"
    for key in ("steady_lateral_rms_m", "steady_vertical_rms_m", "flight_path_cmd_saturated_fraction",
                "roll_rate_rms_rad_s", "pitch_rate_rms_rad_s"):
        assert key in s, key
    (out / "track3d.png").unlink()
    assert main(["plot", str(out / "flight.mcap")]) == 0
    assert (out / "track3d.png").exists()

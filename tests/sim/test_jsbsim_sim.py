"""The JSBSim aircraft in the loop: convergence, determinism with turbulence, run-time safety."""

import json
import math

import numpy as np
import pytest

from uavguide.errors import UavguideError
from uavguide.mission.loader import load_mission, load_mission_text
from uavguide.sim.runner import SimOptions, fly_mission
from uavguide.summary import flight_summary, without_timing

MINI = ("name: mini\nmodel: jsbsim\n"
        "initial_state: {north_m: -100, east_m: 0, altitude_m: 50, heading_deg: 0}\n"
        "wind: {north_m_s: 0, east_m_s: 3}\n"
        "path: {type: circle, radius_m: 80, altitude_m: 50}\n"
        "guidance: {k_n: 0.025, k_delta: 1.0}\nsim: {duration_s: 40}\n")


def test_seed000_sinusoid_on_jsbsim_in_light_turbulence_converges():
    mission = load_mission("seed000_sinusoid")
    assert mission.model == "jsbsim" and mission.wind.turbulence.type == "milspec"
    res = fly_mission(mission, SimOptions())
    s = flight_summary(res)
    assert s["status"] == "completed"
    assert s["steady_cross_track_rms_m"] <= 1.0          # issue 8 target; measured 0.64 m
    assert s["altitude_rms_m"] <= 1.0                    # issue target; measured 0.46 m
    # The felt wind (ground minus air velocity) is JSBSim's total wind, turbulence included.
    # Its 150 s mean is not the 4 m/s mean wind to better than ~+-2 m/s: sigma_u ~ 1.2 m/s is
    # correlated over L_u / V ~ 17 s at 50 m (1200 s means over six seeds: within 0.45 m/s).
    air = res.log.runs[0].channels["air"]
    steady = air["t_s"] >= s["steady_after_s"]
    felt = s["felt_wind_ned_m_s"]
    for i, axis in enumerate(("north", "east", "down")):
        assert felt[i] == pytest.approx(np.mean(air[f"true_wind_{axis}_m_s"][steady]), abs=1e-6)   # measured 1.9e-9 m/s
    assert np.std(air["true_wind_east_m_s"]) > 0.7                # the turbulence is there: measured 1.39 m/s


def test_seed000_sinusoid_on_jsbsim_in_steady_wind():
    s = flight_summary(fly_mission(load_mission("seed000_sinusoid"), SimOptions(turbulence="none")))
    assert s["status"] == "completed"
    assert s["steady_cross_track_rms_m"] <= 0.6          # measured 0.41 m (kept: 1.45x)
    assert s["felt_wind_ned_m_s"] == pytest.approx([0.0, 4.0, 0.0], abs=1e-6)   # measured 1.7e-15 m/s


def test_same_seed_same_turbulence_gives_identical_results():
    mission = load_mission_text(MINI.replace("east_m_s: 3}", "east_m_s: 3, turbulence: {type: milspec, "
                                             "intensity: moderate}}"), "turb.yaml")
    a = fly_mission(mission, SimOptions(seed=3))
    b = fly_mission(mission, SimOptions(seed=3))
    c = fly_mission(mission, SimOptions(seed=4))
    sa, sb, sc = (json.dumps(without_timing(flight_summary(r)), sort_keys=True) for r in (a, b, c))
    assert sa == sb
    assert sa != sc, "the seed must change the turbulence"
    for ch in ("state", "command", "surfaces", "air"):
        for k, v in a.log.runs[0].channels[ch].items():
            assert np.array_equal(v, b.log.runs[0].channels[ch][k], equal_nan=True), (ch, k)
    # the turbulence is really there: the true wind varies, the estimate handed to guidance does not
    air = a.log.runs[0].channels["air"]
    assert np.std(air["true_wind_east_m_s"]) > 0.1
    assert np.std(a.log.runs[0].channels["state"]["wind_east_m_s"]) == 0.0


def test_surfaces_and_air_data_are_logged():
    res = fly_mission(load_mission_text(MINI, "mini.yaml"), SimOptions(duration_s=5))
    ch = res.log.runs[0].channels
    assert set(ch) >= {"state", "command", "diagnostics", "surfaces", "air"}
    srf = ch["surfaces"]
    assert len(srf["t_s"]) == len(ch["state"]["t_s"])
    assert np.all(np.abs(srf["aileron_rad"]) <= 0.349066 + 1e-12)  # the model's range: 20 deg to 6 digits
    assert np.all((srf["throttle"] >= 0) & (srf["throttle"] <= 1))


def test_a_dive_ends_in_a_named_status_not_a_traceback(monkeypatch):
    from uavguide.guidance import gvf

    real = gvf.GvfLaw.step

    def dive(self, st):
        out = real(self, st)
        return out._replace(command=out.command._replace(pitch_rad=math.radians(-40)))

    monkeypatch.setattr(gvf.GvfLaw, "step", dive)
    res = fly_mission(load_mission_text(MINI, "mini.yaml"), SimOptions(duration_s=60))
    assert res.log.runs[0].status == "ground_impact"
    assert res.log.runs[0].channels["state"]["t_s"][-1] < 30


def test_stall_ends_in_a_named_status(monkeypatch):
    from uavguide.guidance import gvf

    real = gvf.GvfLaw.step

    def pull(self, st):
        out = real(self, st)
        return out._replace(command=out.command._replace(pitch_rad=math.radians(35), thrust=0.0))

    monkeypatch.setattr(gvf.GvfLaw, "step", pull)
    res = fly_mission(load_mission_text(MINI, "mini.yaml"), SimOptions(duration_s=60))
    assert res.log.runs[0].status in ("stall", "inverted")


def test_missing_and_malformed_models_are_clear_errors(tmp_path):
    with pytest.raises(UavguideError, match="not shipped"):
        fly_mission(load_mission_text(MINI + "airframe: {jsbsim_model: no_such_plane}\n", "m.yaml"),
                    SimOptions(duration_s=1))
    bad = tmp_path / "bad" / "bad.xml"
    bad.parent.mkdir()
    bad.write_text("<fdm_config><metrics>")
    with pytest.raises(UavguideError, match="bad.xml: malformed aircraft XML"):
        fly_mission(load_mission_text(MINI + f"airframe: {{jsbsim_model: '{bad}'}}\n", "m.yaml"),
                    SimOptions(duration_s=1))
    with pytest.raises(UavguideError, match="not found"):
        fly_mission(load_mission_text(MINI + f"airframe: {{jsbsim_model: '{tmp_path}/x.xml'}}\n", "m.yaml"),
                    SimOptions(duration_s=1))


def test_discrete_gust_and_wind_estimate_noise():
    text = MINI.replace("east_m_s: 3}", "east_m_s: 3, estimate: {noise_m_s: 0.3}, gusts: [{start_s: 5, "
                        "velocity_ned_m_s: [0, 0, -3], rise_s: 1, steady_s: 2, fall_s: 1}]}")
    res = fly_mission(load_mission_text(text, "gust.yaml"), SimOptions(duration_s=15))
    ch = res.log.runs[0].channels
    t, wd = ch["air"]["t_s"], ch["air"]["true_wind_down_m_s"]
    assert np.max(np.abs(wd[t < 4.9])) < 1e-9
    assert np.min(wd[(t > 6.2) & (t < 7.8)]) == pytest.approx(-3.0, abs=1e-6)   # an updraft, 3 m/s: measured 4e-16
    assert np.max(np.abs(wd[t > 9.5])) < 1e-6
    est = ch["state"]["wind_east_m_s"]
    # 900 samples of 0.3 m/s noise: std within ~2.4 % of 0.3, mean within ~0.01 (1 sigma)
    assert abs(np.std(est) - 0.3) < 0.03 and abs(np.mean(est) - 3.0) < 0.05   # measured 0.009, 0.017 m/s

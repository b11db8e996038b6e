"""The JSBSim Paparazzi-class model loads, trims at 11.5 m/s and holds trim in free flight."""

import math

import pytest

jsbsim = pytest.importorskip("jsbsim")

from uavguide.sim.jsbsim_airframe import FT, MODEL, RATE_HZ, aircraft_dir, init_level, load, \
    static_derivatives

V_TRIM = 11.5
ALT = 100.0


@pytest.fixture(scope="module")
def trimmed():
    fdm = load()
    init_level(fdm, V_TRIM, ALT)
    fdm["simulation/do_simple_trim"] = 1  # raises jsbsim.TrimFailureError on failure
    return fdm


def test_model_files_are_where_the_package_data_globs_find_them():
    root = aircraft_dir()
    assert (root / MODEL / f"{MODEL}.xml").is_file()
    assert sorted(p.name for p in (root / MODEL / "Engines").glob("*.xml")) == [
        "electric_150W.xml", "prop_6x4.xml"]


def test_trims_level_at_nominal_airspeed(trimmed):
    fdm = trimmed
    alpha = fdm["aero/alpha-deg"]
    elev = math.degrees(fdm["fcs/elevator-pos-rad"])
    thr = fdm["fcs/throttle-pos-norm"]
    assert abs(fdm["velocities/vt-fps"] * FT - V_TRIM) < 0.01
    assert abs(fdm["flight-path/gamma-deg"]) < 0.05
    assert 0.0 < alpha < 8.0, alpha
    assert -20.0 < elev < 15.0, elev
    assert 0.0 < thr < 1.0, thr
    assert fdm["propulsion/engine/propeller-rpm"] > 1000.0


def test_free_flight_holds_the_trim_for_5_s(trimmed):
    fdm = trimmed
    h0 = fdm["position/h-sl-ft"] * FT
    v0 = fdm["velocities/vt-fps"] * FT
    t0 = fdm["simulation/sim-time-sec"]
    worst_h = worst_v = 0.0
    for _ in range(int(5 * RATE_HZ)):
        fdm.run()
        worst_h = max(worst_h, abs(fdm["position/h-sl-ft"] * FT - h0))
        worst_v = max(worst_v, abs(fdm["velocities/vt-fps"] * FT - v0))
    assert fdm["simulation/sim-time-sec"] - t0 == pytest.approx(5.0, abs=1e-6)
    assert math.isfinite(worst_h) and math.isfinite(worst_v)
    assert worst_h < 3.0, worst_h
    assert worst_v < 1.0, worst_v


def test_static_stability_signs():
    """Cm_alpha < 0 and Cn_beta > 0 on the loaded model (static terms, by finite difference)."""
    d = static_derivatives(load(), 2.0, V_TRIM, ALT)
    cm_alpha, cn_beta = d["Cm_alpha"], d["Cn_beta"]
    assert cm_alpha < 0.0, cm_alpha
    assert cn_beta > 0.0, cn_beta

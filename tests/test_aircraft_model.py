"""The JSBSim Paparazzi-class model loads, trims at 11.5 m/s and holds trim in free flight."""

import math

import pytest

jsbsim = pytest.importorskip("jsbsim")

from uavguide.sim.jsbsim_airframe import FT, MODE_NAMES, MODEL, RATE_HZ, aircraft_dir, \
    bare_airframe, init_level, linear_modes, load, static_derivatives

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


def test_linear_modes_near_trim_are_found_and_plausible():
    """JSBSim's linearisation at the 11.5 m/s trim gives the five rigid-body modes, with
    figures plausible for a ~1 kg aircraft (see FIGURES.md, "Linear modes near trim")."""
    fdm = load()
    bare_airframe(fdm)
    init_level(fdm, V_TRIM, ALT)
    fdm["simulation/do_simple_trim"] = 1
    modes = {m["mode"]: m for m in linear_modes(fdm)}
    assert tuple(modes) == MODE_NAMES

    sp, ph, dr = modes["short period"], modes["phugoid"], modes["dutch roll"]
    roll, spiral = modes["roll subsidence"], modes["spiral"]
    assert sp["stable"] and sp["damping"] > 0.3, sp
    assert 0.2 < sp["natural_period_s"] < 2.0, sp
    assert sp["lon_fraction"] > 0.5, sp
    assert ph["kind"] == "oscillatory" and ph["stable"], ph
    assert 3.0 < ph["period_s"] < 30.0 and 0.0 < ph["damping"] < 0.7, ph
    assert ph["lon_fraction"] > 0.5, ph
    assert dr["kind"] == "oscillatory" and dr["damping"] > 0.05, dr
    assert 0.5 < dr["period_s"] < 5.0, dr
    assert dr["lon_fraction"] < 0.5, dr
    assert roll["kind"] == "real" and roll["stable"] and roll["time_constant_s"] < 0.5, roll
    assert roll["lon_fraction"] < 0.5, roll
    assert spiral["kind"] == "real"
    assert spiral["stable"] or spiral["time_to_double_s"] > 10.0, spiral
    assert abs(spiral["eigenvalues"][0]) < abs(roll["eigenvalues"][0]) / 10

    # The linearisation leaves the model flying: the time step is restored and trim holds.
    t0, v0 = fdm["simulation/sim-time-sec"], fdm["velocities/vt-fps"]
    for _ in range(int(RATE_HZ)):
        fdm.run()
    assert fdm["simulation/sim-time-sec"] - t0 == pytest.approx(1.0, abs=1e-6)
    assert abs(fdm["velocities/vt-fps"] - v0) * FT < 0.05

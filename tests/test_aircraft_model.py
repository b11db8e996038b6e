"""The JSBSim Paparazzi-class model loads, trims at 11.5 m/s and holds trim in free flight."""

import math
from pathlib import Path

import pytest

jsbsim = pytest.importorskip("jsbsim")

MODEL = "paparazzi_class"
FT = 0.3048
RATE_HZ = 120.0
V_TRIM = 11.5
ALT = 100.0


def _aircraft_dir() -> Path:
    try:
        from importlib.resources import files

        p = Path(str(files("uavguide.aircraft_data")))
        if (p / MODEL / f"{MODEL}.xml").is_file():
            return p
    except (ImportError, TypeError):
        pass
    return Path(__file__).resolve().parents[1] / "aircraft"


def _load():
    root = _aircraft_dir()
    fdm = jsbsim.FGFDMExec(root_dir=str(root))
    fdm.set_debug_level(0)
    fdm.set_aircraft_path(str(root))
    fdm.set_engine_path(str(root / MODEL / "Engines"))
    fdm.set_systems_path(str(root / MODEL))
    assert fdm.load_model(MODEL), f"{MODEL} did not load from {root}"
    fdm.set_dt(1.0 / RATE_HZ)
    return fdm


def _level_ic(fdm, throttle):
    fdm["ic/terrain-elevation-ft"] = 0.0
    fdm["ic/h-agl-ft"] = ALT / FT
    fdm["ic/vt-fps"] = V_TRIM / FT
    fdm["ic/gamma-deg"] = 0.0
    fdm["ic/alpha-deg"] = 2.0
    fdm["ic/beta-deg"] = 0.0
    fdm["ic/phi-deg"] = 0.0
    fdm["ic/psi-true-deg"] = 0.0
    fdm["fcs/throttle-cmd-norm"] = throttle
    fdm.run_ic()


def _air_start(fdm):
    # Spin the propeller up with the airframe held: JSBSim's propeller at 0 rpm with power
    # applied gives a huge reaction torque (power / max(omega, 0.01)); see
    # scripts/aircraft_check.py spin_up_motor.
    _level_ic(fdm, 0.0)
    fdm["forces/hold-down"] = 1
    fdm["fcs/throttle-cmd-norm"] = 0.05
    fdm.run()
    fdm["fcs/throttle-cmd-norm"] = 0.3
    for _ in range(int(RATE_HZ)):
        fdm.run()
    fdm["forces/hold-down"] = 0
    _level_ic(fdm, 0.3)


@pytest.fixture(scope="module")
def trimmed():
    fdm = _load()
    _air_start(fdm)
    fdm["simulation/do_simple_trim"] = 1  # raises jsbsim.TrimFailureError on failure
    return fdm


def test_model_files_are_where_the_package_data_globs_find_them():
    root = _aircraft_dir()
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
    fdm = _load()
    _air_start(fdm)

    def coeffs(alpha_deg, beta_deg):
        _level_ic(fdm, 0.3)
        fdm["ic/alpha-deg"] = alpha_deg
        fdm["ic/beta-deg"] = beta_deg
        fdm.run_ic()
        qs = fdm["aero/qbar-area"]
        m = fdm["moments/m-aero-lbsft"] - fdm["aero/moment/pitch_damp"] - fdm["aero/moment/pitch_alphadot"]
        n = fdm["moments/n-aero-lbsft"] - fdm["aero/moment/yaw_damp"]
        return m / (qs * fdm["metrics/cbarw-ft"]), n / (qs * fdm["metrics/bw-ft"])

    cm_alpha = (coeffs(3.0, 0.0)[0] - coeffs(1.0, 0.0)[0]) / math.radians(2.0)
    cn_beta = (coeffs(2.0, 1.0)[1] - coeffs(2.0, -1.0)[1]) / math.radians(2.0)
    assert cm_alpha < 0.0, cm_alpha
    assert cn_beta > 0.0, cn_beta

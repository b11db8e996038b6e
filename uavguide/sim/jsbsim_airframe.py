"""The Paparazzi-class JSBSim airframe: locate, load, air-start and trim it.

Units: JSBSim properties are in feet, and the conversion happens here (``FT``). Everything
this module returns is SI or degrees, as its names say. The inner-loop autopilot and the
``uavguide sim`` bridge (issue 3) build on these functions.
"""

from __future__ import annotations

import math
from pathlib import Path

import jsbsim

MODEL = "paparazzi_class"
FT = 0.3048
RATE_HZ = 120.0  # FDM rate used by the checks (Hz)


def aircraft_dir() -> Path:
    """The folder holding <model>/<model>.xml: the installed package, else the repository."""
    try:
        from importlib.resources import files

        p = Path(str(files("uavguide.aircraft_data")))
        if (p / MODEL / f"{MODEL}.xml").is_file():
            return p
    except (ImportError, ModuleNotFoundError, TypeError):
        pass
    return Path(__file__).resolve().parents[2] / "aircraft"


def load(rate_hz: float = RATE_HZ) -> jsbsim.FGFDMExec:
    root = aircraft_dir()
    fdm = jsbsim.FGFDMExec(root_dir=str(root))
    fdm.set_debug_level(0)
    fdm.set_aircraft_path(str(root))
    fdm.set_engine_path(str(root / MODEL / "Engines"))
    fdm.set_systems_path(str(root / MODEL))
    if not fdm.load_model(MODEL):
        raise RuntimeError(f"JSBSim could not load {MODEL} from {root}")
    fdm.set_dt(1.0 / rate_hz)
    return fdm


def _set_level_ic(fdm, speed_m_s: float, alt_m: float, throttle: float) -> None:
    fdm["ic/terrain-elevation-ft"] = 0.0
    fdm["ic/h-agl-ft"] = alt_m / FT
    fdm["ic/vt-fps"] = speed_m_s / FT
    fdm["ic/gamma-deg"] = 0.0
    fdm["ic/phi-deg"] = 0.0
    fdm["ic/psi-true-deg"] = 0.0
    fdm["ic/alpha-deg"] = 2.0
    fdm["ic/beta-deg"] = 0.0
    fdm["ic/p-rad_sec"] = fdm["ic/q-rad_sec"] = fdm["ic/r-rad_sec"] = 0.0
    fdm["fcs/throttle-cmd-norm"] = throttle
    fdm.run_ic()


def spin_up_motor(fdm, throttle: float = 0.3, seconds: float = 1.0) -> None:
    """Bring the propeller off 0 rpm with the airframe held (forces/hold-down).

    JSBSim's propeller divides the engine power by max(omega, 0.01) for its reaction torque
    and by max(omega, 1) for its spin-up, so a powered motor at 0 rpm gives a huge roll
    torque and rpm jump in the first step (and NaNs). Trim needs a running propeller too:
    its steady-state search steps the propeller with dt = 0.5 s. A run_ic afterwards keeps
    the rpm (JSBSim does not reset the propeller on run_ic).
    """
    fdm["forces/hold-down"] = 1
    fdm["fcs/throttle-cmd-norm"] = 0.05  # gentle first step from 0 rpm
    fdm.run()
    fdm["fcs/throttle-cmd-norm"] = throttle
    for _ in range(int(round(seconds / fdm.get_delta_t()))):
        fdm.run()
    fdm["forces/hold-down"] = 0


def init_level(fdm: jsbsim.FGFDMExec, speed_m_s: float = 11.5, alt_m: float = 100.0,
               throttle: float = 0.3) -> None:
    """Air start: level, wings level, heading north, motor running (see spin_up_motor)."""
    _set_level_ic(fdm, speed_m_s, alt_m, 0.0)
    if fdm["propulsion/engine/propeller-rpm"] < 100.0:
        spin_up_motor(fdm, throttle)
    _set_level_ic(fdm, speed_m_s, alt_m, throttle)


def trim(fdm: jsbsim.FGFDMExec) -> dict:
    """JSBSim's full trim (do_simple_trim = 1); returns the trimmed figures."""
    fdm["simulation/do_simple_trim"] = 1
    return {
        "alpha_deg": fdm["aero/alpha-deg"],
        "elevator_deg": math.degrees(fdm["fcs/elevator-pos-rad"]),
        "throttle": fdm["fcs/throttle-pos-norm"],
        "aileron_deg": math.degrees(fdm["fcs/left-aileron-pos-rad"]),
        "rudder_deg": math.degrees(fdm["fcs/rudder-pos-rad"]),
        "airspeed_m_s": fdm["velocities/vt-fps"] * FT,
        "alt_m": fdm["position/h-sl-ft"] * FT,
        "rpm": fdm["propulsion/engine/propeller-rpm"],
    }


def moment_coeffs(fdm, alpha_deg: float, beta_deg: float, speed_m_s: float, alt_m: float):
    """Pitch and yaw moment coefficients of the loaded model at one alpha/beta (no rates)."""
    init_level(fdm, speed_m_s, alt_m)
    fdm["ic/alpha-deg"] = alpha_deg
    fdm["ic/beta-deg"] = beta_deg
    fdm.run_ic()
    qs = fdm["aero/qbar-area"]
    # Static part only: run_ic sees the alpha step as an alpha rate, so the rate terms
    # (q, alpha-dot, r, p) are taken out by their own function values.
    m = fdm["moments/m-aero-lbsft"] - fdm["aero/moment/pitch_damp"] - fdm["aero/moment/pitch_alphadot"]
    n = fdm["moments/n-aero-lbsft"] - fdm["aero/moment/yaw_damp"]
    cm = m / (qs * fdm["metrics/cbarw-ft"])
    cn = n / (qs * fdm["metrics/bw-ft"])
    return cm, cn


def static_derivatives(fdm, alpha0_deg: float, speed_m_s=11.5, alt_m=100.0) -> dict:
    """Finite-difference Cm_alpha and Cn_beta (per rad) around the trim alpha, controls held."""
    d = 1.0
    cm_p, _ = moment_coeffs(fdm, alpha0_deg + d, 0.0, speed_m_s, alt_m)
    cm_m, _ = moment_coeffs(fdm, alpha0_deg - d, 0.0, speed_m_s, alt_m)
    _, cn_p = moment_coeffs(fdm, alpha0_deg, d, speed_m_s, alt_m)
    _, cn_m = moment_coeffs(fdm, alpha0_deg, -d, speed_m_s, alt_m)
    r = math.radians(2 * d)
    return {"Cm_alpha": (cm_p - cm_m) / r, "Cn_beta": (cn_p - cn_m) / r}



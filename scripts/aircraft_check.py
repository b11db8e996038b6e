#!/usr/bin/env python3
"""Load the Paparazzi-class JSBSim model, trim it in level flight and report.

Usage: python scripts/aircraft_check.py [--speed 11.5] [--alt 100]

Prints the trim (alpha, elevator, throttle), the static-stability signs measured on the
loaded model (Cm_alpha < 0, Cn_beta > 0) and how many steps per second the model runs
from Python (10 s of flight at 120 Hz). Exits non-zero if a check fails.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import jsbsim

MODEL = "paparazzi_class"
FT = 0.3048
RATE_HZ = 120.0


def aircraft_dir() -> Path:
    """The folder holding <model>/<model>.xml: the installed package, else the repository."""
    try:
        from importlib.resources import files

        p = Path(str(files("uavguide.aircraft_data")))
        if (p / MODEL / f"{MODEL}.xml").is_file():
            return p
    except (ImportError, ModuleNotFoundError, TypeError):
        pass
    return Path(__file__).resolve().parents[1] / "aircraft"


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


def _moment_coeffs(fdm, alpha_deg: float, beta_deg: float, speed_m_s: float, alt_m: float):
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
    cm_p, _ = _moment_coeffs(fdm, alpha0_deg + d, 0.0, speed_m_s, alt_m)
    cm_m, _ = _moment_coeffs(fdm, alpha0_deg - d, 0.0, speed_m_s, alt_m)
    _, cn_p = _moment_coeffs(fdm, alpha0_deg, d, speed_m_s, alt_m)
    _, cn_m = _moment_coeffs(fdm, alpha0_deg, -d, speed_m_s, alt_m)
    r = math.radians(2 * d)
    return {"Cm_alpha": (cm_p - cm_m) / r, "Cn_beta": (cn_p - cn_m) / r}


def steps_per_second(fdm, seconds: float = 10.0, rate_hz: float = RATE_HZ) -> float:
    n = int(round(seconds * rate_hz))
    t0 = time.perf_counter()
    for _ in range(n):
        fdm.run()
    return n / (time.perf_counter() - t0)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speed", type=float, default=11.5, help="trim airspeed, m/s")
    ap.add_argument("--alt", type=float, default=100.0, help="altitude, m")
    args = ap.parse_args(argv)

    fdm = load()
    print(f"model: {aircraft_dir() / MODEL / (MODEL + '.xml')}")
    init_level(fdm, args.speed, args.alt)
    try:
        t = trim(fdm)
    except Exception as exc:  # jsbsim.TrimFailureError
        print(f"TRIM FAILED: {exc}")
        return 1
    print(
        f"trim at {t['airspeed_m_s']:.2f} m/s, {t['alt_m']:.1f} m: alpha {t['alpha_deg']:.2f} deg, "
        f"elevator {t['elevator_deg']:.2f} deg, throttle {t['throttle']:.3f} "
        f"(aileron {t['aileron_deg']:.3f} deg, rudder {t['rudder_deg']:.3f} deg, "
        f"prop {t['rpm']:.0f} rpm)"
    )
    # Free flight from trim; 10 s at 120 Hz, also timed.
    h0, v0 = t["alt_m"], t["airspeed_m_s"]
    t_start = fdm["simulation/sim-time-sec"]
    sps = steps_per_second(fdm)
    assert abs(fdm["simulation/sim-time-sec"] - t_start - 10.0) < 1e-6
    h1, v1 = fdm["position/h-sl-ft"] * FT, fdm["velocities/vt-fps"] * FT
    print(f"after 10 s free flight: altitude {h1 - h0:+.3f} m, airspeed {v1 - v0:+.4f} m/s, "
          f"alpha {fdm['aero/alpha-deg']:.3f} deg, roll {fdm['attitude/phi-deg']:+.3f} deg")
    print(f"speed: {sps:,.0f} steps/s from Python ({sps / RATE_HZ:,.0f}x real time at 120 Hz)")

    fdm2 = load()
    d = static_derivatives(fdm2, t["alpha_deg"], args.speed, args.alt)
    ok_cm, ok_cn = d["Cm_alpha"] < 0, d["Cn_beta"] > 0
    print(f"Cm_alpha {d['Cm_alpha']:+.3f}/rad ({'ok, < 0' if ok_cm else 'WRONG SIGN'}), "
          f"Cn_beta {d['Cn_beta']:+.3f}/rad ({'ok, > 0' if ok_cn else 'WRONG SIGN'})")
    return 0 if (ok_cm and ok_cn) else 1


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Load the Paparazzi-class JSBSim model, trim it in level flight and report.

Usage: python scripts/aircraft_check.py [--speed 11.5] [--alt 100]

Prints the propeller + rotor inertia measured on the loaded model, the trim (trim_level:
alpha, elevator, throttle), the static-stability signs measured on the loaded model
(Cm_alpha < 0, Cn_beta > 0), how many steps per second the model runs from Python (10 s of
flight at 120 Hz) and the linear modes near trim (numerical linearisation about the trim; the
plausibility notes are informational). Exits non-zero if a trim or static-stability check
fails.
"""

from __future__ import annotations

import argparse
import sys
import time

from uavguide.sim.jsbsim_airframe import (FT, MODEL, RATE_HZ, aircraft_dir, bare_airframe,
                                         format_modes, level_ic, linear_modes, load,
                                         propeller_inertia_kg_m2, static_derivatives,
                                         trim_level)

# Plausible figures for a ~1 kg fixed-wing (informational, printed next to the table).
PLAUSIBLE = {
    "short period": ("natural period 0.3-1 s, damping > 0.3",
                     lambda m: 0.3 <= m["natural_period_s"] <= 1.0 and m["damping"] > 0.3),
    "phugoid": ("period 5-15 s, lightly damped (0 < zeta < 0.4)",
                lambda m: 5 <= m["period_s"] <= 15 and 0 < m["damping"] < 0.4),
    "dutch roll": ("period 1-3 s, damped", lambda m: 1 <= m["period_s"] <= 3 and m["damping"] > 0),
    "roll subsidence": ("time constant 0.05-0.3 s",
                        lambda m: m["stable"] and 0.05 <= m["time_constant_s"] <= 0.3),
    "spiral": ("slow: stable, or time to double > 10 s",
               lambda m: m["stable"] or m["time_to_double_s"] > 10),
}


def print_modes(speed: float, alt: float) -> None:
    fdm = load()
    bare_airframe(fdm)
    trim_level(fdm, level_ic(fdm, speed, alt))
    modes = linear_modes(fdm)
    print(f"linear modes near trim ({speed:g} m/s, {alt:g} m; numerical linearisation, "
          f"lon = longitudinal share of the eigenvector):")
    print(format_modes(modes))
    found = {m["mode"]: m for m in modes}
    for name, (text, ok) in PLAUSIBLE.items():
        m = found.get(name)
        verdict = "NOT FOUND" if m is None else ("ok" if ok(m) else "CHECK")
        print(f"  {name}: {verdict} (expected {text})")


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
    bare_airframe(fdm)
    print(f"model: {aircraft_dir() / MODEL / (MODEL + '.xml')}")
    try:
        t = trim_level(fdm, level_ic(fdm, args.speed, args.alt))
    except Exception as exc:  # RuntimeError from trim_level
        print(f"TRIM FAILED: {exc}")
        return 1
    print(
        f"trim at {t['airspeed_m_s']:.2f} m/s, {t['alt_m']:.1f} m: alpha {t['alpha_deg']:.2f} deg, "
        f"elevator {t['elevator_deg']:.2f} deg, throttle {t['throttle']:.3f} "
        f"(aileron {t['aileron_deg']:.3f} deg, rudder {t['rudder_deg']:.3f} deg, "
        f"prop {t['rpm']:.0f} rpm)"
    )
    print(f"propeller + rotor inertia (measured on the loaded model): "
          f"{propeller_inertia_kg_m2(fdm):.3g} kg m^2")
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
    print_modes(args.speed, args.alt)
    return 0 if (ok_cm and ok_cn) else 1


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Tuning figures of the JSBSim inner-loop autopilot (Systems/autopilot.xml).

Usage: python scripts/autopilot_check.py [--rate 120]

Every case starts from a trimmed air start at 11.5 m/s and 100 m, wings level, with the
autopilot engaged on the trim. Cases and targets:
  1. roll step 0 -> 30 deg: 90 % within 1.0 s, overshoot below 15 %;
  2. 30 deg bank turn for 60 s, altitude hold on the start altitude, energy throttle:
     altitude within +-3 m, airspeed within +-1.5 m/s (max |beta| reported);
  3. pitch step +5 deg (attitude mode, energy throttle): no oscillation (reported:
     overshoot below 10 %, at most one crossing of the +-2 % band, within 0.25 deg after
     6 s; rise time 10-90 % reported);
  4. wings level, pitch = trim alpha, energy throttle (gamma 0, 11.5 m/s): altitude drift
     over 30 s (reported).
Exits 1 if a target is missed.
"""

from __future__ import annotations

import argparse
import math
import sys

from uavguide.sim import jsbsim_autopilot as ap
from uavguide.sim.jsbsim_airframe import FT, init_level, load, trim

V0 = 11.5
H0 = 100.0


def trimmed(rate_hz: float = 120.0, speed: float = V0, alt: float = H0):
    """Loaded, trimmed, autopilot engaged on the trim (attitude mode, energy throttle)."""
    fdm = load(rate_hz)
    init_level(fdm, speed, alt)
    t = trim(fdm)
    ap.engage(fdm, True)
    ap.set_attitude_target(fdm, 0.0, fdm["attitude/theta-rad"], None, speed, 0.0)
    return fdm, t


def run(fdm, seconds: float, names=("attitude/phi-rad",)):
    """Run ``seconds``; returns the time (from now) and the listed properties per step."""
    n = int(round(seconds / fdm.get_delta_t()))
    t0 = fdm["simulation/sim-time-sec"]
    out = {k: [] for k in names}
    ts = []
    for _ in range(n):
        fdm.run()
        ts.append(fdm["simulation/sim-time-sec"] - t0)
        for k in names:
            out[k].append(fdm[k])
    return ts, out


def step_figures(ts, ys, y0, y1, band=0.02):
    """t10, t90 (s), overshoot (fraction of the step), band crossings.

    Band crossings: how often the response passes from one side of the target to the other
    by more than ``band`` of the step (with hysteresis). 1 = a single overshoot that then
    settles from above; 2 or more = an oscillation about the target.
    """
    d = y1 - y0
    frac = [(y - y0) / d for y in ys]
    t10 = next((t for t, f in zip(ts, frac) if f >= 0.1), math.inf)
    t90 = next((t for t, f in zip(ts, frac) if f >= 0.9), math.inf)
    over = max(0.0, max(frac) - 1.0)
    side, crossings = -1, 0
    for f in frac:
        if side < 0 and f > 1.0 + band:
            side, crossings = 1, crossings + 1
        elif side > 0 and f < 1.0 - band:
            side, crossings = -1, crossings + 1
    return t10, t90, over, crossings


def roll_step(rate_hz=120.0, step_deg=30.0, seconds=4.0):
    fdm, _ = trimmed(rate_hz)
    fdm[ap.ROLL_CMD] = math.radians(step_deg)
    ts, o = run(fdm, seconds, ("attitude/phi-rad",))
    t10, t90, over, _ = step_figures(ts, o["attitude/phi-rad"], 0.0, math.radians(step_deg))
    return {"t90_s": t90, "t10_s": t10, "overshoot": over,
            "final_deg": math.degrees(o["attitude/phi-rad"][-1])}


def turn_hold(rate_hz=120.0, bank_deg=30.0, seconds=60.0):
    fdm, _ = trimmed(rate_hz)
    h0 = fdm["position/h-sl-meters"]
    ap.set_altitude_hold(fdm, h0, V0, roll_rad=math.radians(bank_deg))
    names = ("position/h-sl-meters", "velocities/vt-fps", "aero/beta-rad", "attitude/phi-rad",
             "fcs/throttle-pos-norm", "aero/alpha-rad")
    ts, o = run(fdm, seconds, names)
    dh = [h - h0 for h in o["position/h-sl-meters"]]
    dv = [v * FT - V0 for v in o["velocities/vt-fps"]]
    beta = o["aero/beta-rad"]
    phi_late = o["attitude/phi-rad"][len(ts) // 2:]
    return {"max_dh_m": max(abs(x) for x in dh), "dh_min_m": min(dh), "dh_max_m": max(dh),
            "max_dv_m_s": max(abs(x) for x in dv), "dv_min": min(dv), "dv_max": max(dv),
            "max_beta_deg": math.degrees(max(abs(b) for b in beta)),
            "late_beta_deg": math.degrees(max(abs(b) for b in beta[len(ts) // 2:])),
            "bank_deg_late": math.degrees(sum(phi_late) / len(phi_late)),
            "throttle_end": o["fcs/throttle-pos-norm"][-1],
            "alpha_end_deg": math.degrees(o["aero/alpha-rad"][-1]),
            "final_dh_m": dh[-1]}


def pitch_step(rate_hz=120.0, step_deg=5.0, seconds=8.0):
    fdm, _ = trimmed(rate_hz)
    th0 = fdm["attitude/theta-rad"]
    fdm[ap.PITCH_CMD] = th0 + math.radians(step_deg)
    ts, o = run(fdm, seconds, ("attitude/theta-rad",))
    t10, t90, over, n = step_figures(ts, o["attitude/theta-rad"], th0, th0 + math.radians(step_deg))
    err_late = max(abs(y - th0 - math.radians(step_deg)) for y, t in zip(o["attitude/theta-rad"], ts)
                   if t > seconds - 2.0)
    return {"rise_s": t90 - t10, "t90_s": t90, "overshoot": over, "band_crossings": n,
            "late_err_deg": math.degrees(err_late)}


def level_hold(rate_hz=120.0, seconds=30.0):
    fdm, t = trimmed(rate_hz)
    h0 = fdm["position/h-sl-meters"]
    ap.set_attitude_target(fdm, 0.0, math.radians(t["alpha_deg"]), None, V0, 0.0)
    ts, o = run(fdm, seconds, ("position/h-sl-meters", "velocities/vt-fps"))
    dh = [h - h0 for h in o["position/h-sl-meters"]]
    return {"drift_m": dh[-1], "max_dh_m": max(abs(x) for x in dh),
            "dv_end_m_s": o["velocities/vt-fps"][-1] * FT - V0}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rate", type=float, default=120.0, help="FDM rate, Hz")
    a = p.parse_args(argv)
    ok = True

    r = roll_step(a.rate)
    good = r["t90_s"] <= 1.0 and r["overshoot"] < 0.15
    ok &= good
    print(f"roll step 30 deg: t90 {r['t90_s']:.2f} s (<= 1.0), overshoot {100 * r['overshoot']:.1f} % "
          f"(< 15), final {r['final_deg']:.2f} deg  [{'ok' if good else 'MISSED'}]")

    r = turn_hold(a.rate)
    good = r["max_dh_m"] <= 3.0 and r["max_dv_m_s"] <= 1.5
    ok &= good
    print(f"30 deg turn, 60 s, altitude hold: altitude {r['dh_min_m']:+.2f}..{r['dh_max_m']:+.2f} m "
          f"(+-3), airspeed {r['dv_min']:+.2f}..{r['dv_max']:+.2f} m/s (+-1.5), max |beta| "
          f"{r['max_beta_deg']:.2f} deg (after 30 s {r['late_beta_deg']:.2f}), bank {r['bank_deg_late']:.2f} deg, "
          f"throttle {r['throttle_end']:.3f}  [{'ok' if good else 'MISSED'}]")

    r = pitch_step(a.rate)
    good = r["overshoot"] < 0.10 and r["band_crossings"] <= 1 and r["late_err_deg"] < 0.25
    ok &= good
    print(f"pitch step +5 deg: rise (10-90 %) {r['rise_s']:.2f} s, t90 {r['t90_s']:.2f} s, overshoot "
          f"{100 * r['overshoot']:.1f} %, crossings of the +-2 % band {r['band_crossings']} (<= 1: no "
          f"oscillation), error after 6 s "
          f"{r['late_err_deg']:.2f} deg  [{'ok' if good else 'MISSED'}]")

    r = level_hold(a.rate)
    print(f"wings level, pitch = trim alpha, energy throttle: altitude drift {r['drift_m']:+.2f} m "
          f"in 30 s (max {r['max_dh_m']:.2f} m), airspeed {r['dv_end_m_s']:+.2f} m/s at the end")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

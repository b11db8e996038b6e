#!/usr/bin/env python3
"""Fly every law of the registry on the same paths and winds and print one Markdown table.

Usage: python scripts/law_table.py [--models reduced,jsbsim] [--winds 4,8] [--duration S]
                                   [--laws NAME,...] [--out FILE]

Paths (each law flies those it supports; a 3-D-only law flies its own kin of the line and the
circle): a line through the origin heading north, started 100 m to its west; a circle of
80 m radius, started 200 m outside it; the seed's sinusoid (A 50 m, omega 0.0251 rad/m) from
its start; a closed Dubins-airplane loop through four waypoints (a 400 m square, 50-60 m).
The wind blows from the west at each ``--winds`` speed, every model flies it (the felt wind
is printed: ground minus air velocity).  300 s by default, the second half steady.

Columns: steady cross-track RMS and max (m; 3-D paths: the 3-D distance), roll-command RMS
(rad, whole flight) and its saturated fraction (steady), roll-rate RMS (rad/s, steady), the
time to converge (the first time the cross-track error is within 5 m; "-" if never), the
felt wind.  A progress line per flight goes to stderr.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np

from uavguide.laws import LAWS
from uavguide.metrics import cross_track_3d_by_run, cross_track_by_run, is_3d
from uavguide.mission.loader import mission_from_data
from uavguide.sim.runner import SimOptions, fly_mission
from uavguide.summary import flight_summary

CONVERGED_M = 5.0
ALT = 50.0
SQUARE = [[0, 0, 50], [400, 0, 60], [400, 400, 60], [0, 400, 50]]


def _paths(law: str) -> dict[str, tuple[dict, dict]]:
    """kind -> (path spec, initial state) for the kinds ``law`` flies."""
    kinds = LAWS[law].path_types
    out: dict[str, tuple[dict, dict]] = {}
    west = {"north_m": 0.0, "east_m": -100.0, "altitude_m": ALT, "heading_deg": 0.0}
    outside = {"north_m": -280.0, "east_m": 0.0, "altitude_m": ALT, "heading_deg": 90.0}
    if "line" in kinds:
        out["line"] = ({"type": "line", "angle_deg": 0.0, "altitude_m": ALT}, west)
    elif "primitives" in kinds:
        out["line"] = ({"type": "primitives", "segments": [{"kind": "line", "start_m": [-3000.0, 0.0, ALT],
                                                            "course_deg": 0.0, "length_m": 6000.0}]}, west)
    elif "waypoints" in kinds:
        out["line"] = ({"type": "waypoints", "waypoints_m": [[-3000.0, 0.0, ALT], [3000.0, 0.0, ALT]]}, west)
    if "circle" in kinds:
        out["circle"] = ({"type": "circle", "radius_m": 80.0, "altitude_m": ALT}, outside)
    elif "primitives" in kinds:
        out["circle"] = ({"type": "primitives", "closed": True, "segments": [
            {"kind": "helix", "center_m": [0.0, 0.0], "radius_m": 80.0, "direction": -1, "start_angle_deg": 0.0,
             "start_altitude_m": ALT, "turn_deg": 360.0}]}, outside)
    elif "parametric" in kinds:
        out["circle"] = ({"type": "parametric", "curve": {"type": "lissajous3d", "center_ned_m": [0.0, 0.0, -ALT],
                                                          "amplitudes_m": [80.0, 80.0, 0.0], "frequencies": [1, 1, 0],
                                                          "phases_deg": [0.0, 90.0, 0.0]}}, outside)
    if "sinusoid" in kinds:
        out["sinusoid"] = ({"type": "sinusoid", "amplitude_m": 50.0, "omega_rad_m": 0.0251, "direction": -1,
                            "altitude_m": ALT, "frame": {"origin_m": [37.53, 73.0], "rotation_deg": -90.0}},
                           {"north_m": 0.0, "east_m": 0.0, "altitude_m": ALT, "heading_deg": 0.0})
    if "waypoints" in kinds:
        out["waypoints"] = ({"type": "waypoints", "waypoints_m": SQUARE, "closed": True},
                            {"north_m": -200.0, "east_m": -30.0, "altitude_m": ALT, "heading_deg": 0.0})
    return out


def _row(law: str, kind: str, path: dict, start: dict, model: str, wind_m_s: float, duration_s: float) -> str:
    m = mission_from_data({"name": f"{law}_{kind}", "model": model, "path": path, "initial_state": start,
                           "guidance": {"law": law}, "wind": {"north_m_s": 0.0, "east_m_s": wind_m_s},
                           "sim": {"duration_s": duration_s}}, f"{law}_{kind}")
    res = fly_mission(m, SimOptions())
    s = flight_summary(res)
    log = res.log
    run = log.runs[0]
    st = run.channels["state"]
    t = np.asarray(st["t_s"], float)
    xt = (cross_track_3d_by_run(log)[run.name][0] if is_3d(log.path) else cross_track_by_run(log)[run.name])
    xt = np.asarray(xt, float)
    steady = t >= s["steady_after_s"]
    near = np.nonzero(xt <= CONVERGED_M)[0]
    converge = "-" if near.size == 0 else f"{t[near[0]]:.0f}"
    p = np.asarray(st["roll_rate_rad_s"], float)[steady]
    roll_rate = float(np.sqrt(np.mean(p ** 2))) if p.size else math.nan
    felt = [math.nan if v is None else v for v in (s["runs"][run.name].get("felt_wind_ned_m_s") or [None, None])]

    def f(v, spec=".3f"):
        return "-" if v is None else format(v, spec)
    return (f"| {law} | {kind} | {model} | {wind_m_s:g} | {s['status']} | {f(s['steady_cross_track_rms_m'])} | "
            f"{f(s['steady_cross_track_max_m'])} | {f(s['roll_cmd_rms_rad'])} | "
            f"{f(s['steady_roll_cmd_saturated_fraction'])} | {roll_rate:.3f} | {converge} | "
            f"{felt[0]:.2f}, {felt[1]:.2f} |")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", default="reduced,jsbsim")
    ap.add_argument("--winds", default="4,8", help="wind speeds from the west (m/s)")
    ap.add_argument("--duration", type=float, default=300.0)
    ap.add_argument("--laws", help="comma-separated laws (default: every law of the registry)")
    ap.add_argument("--out", help="also write the table here")
    args = ap.parse_args()
    laws = args.laws.split(",") if args.laws else list(LAWS)
    unknown = [name for name in laws if name not in LAWS]
    if unknown:
        print(f"error: no law {', '.join(unknown)} (laws: {', '.join(LAWS)})", file=sys.stderr)
        return 2
    winds = [float(w) for w in args.winds.split(",")]
    models = args.models.split(",")
    jobs = [(law, kind, p, s0, model, w) for law in laws for kind, (p, s0) in _paths(law).items()
            for model in models for w in winds]
    lines = ["| law | path | model | wind (m/s) | status | steady RMS (m) | steady max (m) | roll cmd RMS (rad) "
             "| roll sat. (steady) | roll rate RMS (rad/s) | converged (s) | felt wind N, E (m/s) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    t0 = time.monotonic()
    for i, job in enumerate(jobs, 1):
        try:
            lines.append(_row(*job, args.duration))
        except Exception as exc:          # a broken flight is a row, never a lost table
            lines.append(f"| {job[0]} | {job[1]} | {job[4]} | {job[5]:g} | error: {type(exc).__name__}: {exc} "
                         "| - | - | - | - | - | - | - |")
        el = time.monotonic() - t0
        print(f"[{i}/{len(jobs)}] {job[0]} {job[1]} {job[4]} {job[5]:g} m/s  ({el:.0f} s, about "
              f"{el / i * (len(jobs) - i):.0f} s left)", file=sys.stderr, flush=True)
    text = "\n".join(lines)
    print(text)
    if args.out:
        with open(args.out, "w") as fh:
            fh.write(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

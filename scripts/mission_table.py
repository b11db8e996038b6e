#!/usr/bin/env python3
"""Fly every shipped mission and print a Markdown table of the summary figures.

Usage: python scripts/mission_table.py [--models jsbsim,reduced] [--duration S] [--only NAME ...]
The README's mission table is this script's output.
"""

from __future__ import annotations

import argparse

from uavguide.mission.loader import list_shipped_missions, load_mission
from uavguide.sim.runner import SimOptions, fly_mission
from uavguide.summary import flight_summary


KINEMATIC = {"unicycle"}   # missions on the kinematic model are not aircraft missions
JSBSIM_MAX_AIRSPEED_M_S = 20.0   # the Paparazzi-class airframe's maximum level speed


def _f(v, spec):
    return "-" if v is None else format(v, spec)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", default="jsbsim,reduced",
                    help="comma-separated aircraft models to fly every aircraft mission on "
                         "(unicycle missions fly on that only; missions faster than the JSBSim "
                         "airframe can fly, such as the HGVF paper's 50 m/s, on their own model only)")
    ap.add_argument("--duration", type=float, help="override every mission's duration (s)")
    ap.add_argument("--only", nargs="+", metavar="NAME", help="these shipped missions only (rows to add or redo)")
    args = ap.parse_args()
    models = [m for m in args.models.split(",") if m]
    print("| mission | law | model | status | steady cross-track RMS (m) | steady max (m) "
          "| steady lateral / vertical RMS (m) | altitude RMS (m) | roll sat. (all / steady) "
          "| mean wind N, E (m/s) | felt wind N, E (m/s) | real-time factor |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name in args.only or list_shipped_missions():
        m = load_mission(name)
        own_only = m.model in KINEMATIC or m.airframe.airspeed_m_s > JSBSIM_MAX_AIRSPEED_M_S
        for model in ([m.model] if own_only else models):
            s = flight_summary(fly_mission(m, SimOptions(model=model, duration_s=args.duration)))
            lat_vert = (f"{_f(s.get('steady_lateral_rms_m'), '.3f')} / {_f(s.get('steady_vertical_rms_m'), '.3f')}"
                        if "steady_lateral_rms_m" in s else "-")
            print(f"| {name} | {s['law']} | {s['model']} | {s['status']} | {_f(s['steady_cross_track_rms_m'], '.3f')} | "
                  f"{_f(s['steady_cross_track_max_m'], '.3f')} | {lat_vert} | {_f(s['altitude_rms_m'], '.3f')} | "
                  f"{_f(s['roll_cmd_saturated_fraction'], '.3f')} / {_f(s['steady_roll_cmd_saturated_fraction'], '.3f')} | "
                  f"{m.wind.north_m_s:g}, {m.wind.east_m_s:g} | {_felt(s)} | "
                  f"{_f(s['realtime_factor'], '.0f')}x |", flush=True)


def _felt(s) -> str:
    """The felt wind (ground minus air velocity, steady window) of a one-run mission; the
    runs' spread of it for several runs."""
    felts = [r.get("felt_wind_ned_m_s") for r in s["runs"].values()]
    felts = [f for f in felts if f and f[0] is not None]
    if not felts:
        return "-"
    n = [f[0] for f in felts]
    e = [f[1] for f in felts]
    if len(felts) == 1:
        return f"{n[0]:.2f}, {e[0]:.2f}"
    return f"{min(n):.2f}..{max(n):.2f}, {min(e):.2f}..{max(e):.2f}"


if __name__ == "__main__":
    main()

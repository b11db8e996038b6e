#!/usr/bin/env python3
"""Fly every shipped mission and print a Markdown table of the summary figures.

Usage: python scripts/mission_table.py [--models jsbsim,reduced] [--duration S]
The README's mission table is this script's output.
"""

from __future__ import annotations

import argparse

from uavguide.mission.loader import list_shipped_missions, load_mission
from uavguide.sim.runner import SimOptions, fly_mission
from uavguide.summary import flight_summary


KINEMATIC = {"unicycle"}   # missions on the kinematic model are not aircraft missions


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", default="jsbsim,reduced",
                    help="comma-separated aircraft models to fly every aircraft mission on "
                         "(a mission on the kinematic unicycle flies on that only)")
    ap.add_argument("--duration", type=float, help="override every mission's duration (s)")
    args = ap.parse_args()
    models = [m for m in args.models.split(",") if m]
    print("| mission | model | status | steady cross-track RMS (m) | steady max (m) | altitude RMS (m) "
          "| roll sat. (all / steady) | real-time factor |")
    print("|---|---|---|---|---|---|---|---|")
    for name in list_shipped_missions():
        m = load_mission(name)
        for model in ([m.model] if m.model in KINEMATIC else models):
            s = flight_summary(fly_mission(m, SimOptions(model=model, duration_s=args.duration)))
            print(f"| {name} | {s['model']} | {s['status']} | {s['steady_cross_track_rms_m']:.3f} | "
                  f"{s['steady_cross_track_max_m']:.3f} | {s['altitude_rms_m']:.3f} | "
                  f"{s['roll_cmd_saturated_fraction']:.3f} / {s['steady_roll_cmd_saturated_fraction']:.3f} | "
                  f"{s['realtime_factor']:.0f}x |", flush=True)


if __name__ == "__main__":
    main()

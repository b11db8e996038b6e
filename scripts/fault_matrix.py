#!/usr/bin/env python3
"""Fly a mission through every fault of the SITL harness and print a Markdown table.

Usage: python scripts/fault_matrix.py [--mission seed000_sinusoid] [--model jsbsim|reduced]
       [--speedup 4] [--duration S] [--only SUBSTRING] [--out DIR]

Each row is one ``uavguide fly`` flight against the built-in SITL vehicle with the row's
``--sitl-fault`` specs (``uavguide/sitl/faults.py``).  Faults start at ``--fault-at`` seconds
of vehicle time (default 170 s: inside the steady window of a 300 s flight, so the steady
cross-track error shows what they cost).  Latencies are given in *vehicle* time: at
``--speedup N`` the SITL holds a datagram 1/N of the wall time, so a "100 ms" row is 100 ms
of flight dynamics at any speedup.

Columns:
- *named reasons*: the failsafes the daemon raised and the counters of what it refused
  (``time_jump``, ``other_component``, ``implausible_*``, signature rejects, datagrams from
  another address, reboots adopted);
- *bad commands sent*: targets sent in a cycle whose state was more than 10 m (3-D) or
  0.3 rad (roll, pitch) away from the vehicle's true state, which the SITL records every tick
  (independent of what it sent); must be 0;
- the steady cross-track RMS of the *true* track (the SITL's truth; the daemon's own figure,
  from the states it believed, is in each flight's ``summary.json``), the lead the daemon
  predicted by at the end (the measured round trip, ``uavguide fly --lead``) and the end
  status, with the status expected for that fault.
The README's fault table is this script's output.  The script exits 1 when a row misses its
status, its reason or has a bad command, or when the loss + latency row's steady error is more
than 1.5 times the clean row's (the goal, on the true track); it says which on stderr.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from pathlib import Path

LOSS_LATENCY_GOAL = 1.5     # steady RMS of "20 % loss + 100 ms latency" over the clean row's


def main() -> int:
    from uavguide.flight import fly
    from uavguide.sitl.fault_check import KEY, bad_commands, matrix_rows, named_reasons, \
        truth_steady_cross_track_rms
    from uavguide.mission.loader import load_mission
    from uavguide.names import SITL_MODEL_NAMES

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mission", default="seed000_sinusoid")
    ap.add_argument("--model", choices=list(SITL_MODEL_NAMES), default="jsbsim", help="the SITL's aircraft model")
    ap.add_argument("--speedup", type=float, default=4.0)
    ap.add_argument("--duration", type=float, help="flight time (default: the mission's)")
    ap.add_argument("--fault-at", type=float, default=170.0, help="vehicle time (s) the faults start")
    ap.add_argument("--only", help="fly only the rows whose name contains this")
    ap.add_argument("--out", help="keep each flight's outputs under this folder")
    ap.add_argument("--lead", default="auto", help="uavguide fly --lead for every row (default auto)")
    args = ap.parse_args()
    mission = load_mission(args.mission)
    out_root = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="fault_matrix_"))
    print(f"{args.mission} on the {args.model} SITL at {args.speedup:g}x, faults from {args.fault_at:g} s; "
          f"outputs in {out_root}", file=sys.stderr)
    print("| fault | `--sitl-fault` | named reasons | bad commands sent | steady cross-track RMS, true (m) "
          "| lead (ms) | status (expected) |")
    print("|---|---|---|---|---|---|---|")
    failures = 0
    rms_by_row: dict[int, float] = {}
    rows = matrix_rows(args.fault_at, args.speedup)
    for i, row in enumerate(rows):
        if args.only and args.only not in row.name:
            continue
        d = out_root / f"{i:02d}"
        d.mkdir(parents=True, exist_ok=True)
        print(f"[{i + 1}/{len(rows)}] {row.name} ...", file=sys.stderr, flush=True)
        summary = fly(mission, log_dir=d, duration_s=args.duration, speedup=args.speedup, sitl_model=args.model,
                      signing_key=KEY if row.signed else None, sitl_faults=row.specs,
                      sitl_truth_path=d / "truth.npy", console=None, lead=args.lead) or {}
        status = summary.get("status", "no outputs")
        bad = bad_commands(d / "flight.mcap", d / "truth.npy") if (d / "flight.mcap").exists() else None
        rms = truth_steady_cross_track_rms(d / "flight.mcap", d / "truth.npy") \
            if (d / "flight.mcap").exists() else None
        lead_ms = (summary.get("link") or {}).get("lead_s")
        reasons = named_reasons(summary)
        if rms is not None and math.isfinite(rms):
            rms_by_row[i] = rms
        seen = row.expected_reason is None or any(row.expected_reason in r for r in reasons)
        failures += not (status == row.expected_status and bad == 0 and seen)
        spec_text = " ".join(f"`{s}`" for s in row.specs) or "-"
        print(f"| {row.name} | {spec_text} | {', '.join(reasons) or '-'} | {'-' if bad is None else bad} | "
              f"{'-' if rms is None or not math.isfinite(rms) else f'{rms:.3f}'} | "
              f"{'-' if lead_ms is None else f'{1e3 * lead_ms:.0f}'} | {status}"
              f"{'' if status == row.expected_status else f' (expected {row.expected_status})'} |", flush=True)
    if 0 in rms_by_row and 1 in rms_by_row:      # the goal: loss + latency within 50 % of clean
        ratio = rms_by_row[1] / rms_by_row[0]
        ok = ratio <= LOSS_LATENCY_GOAL
        failures += not ok
        print(f"{rows[1].name}: steady RMS {rms_by_row[1]:.3f} m = {ratio:.2f} x clean "
              f"({rms_by_row[0]:.3f} m); goal <= {LOSS_LATENCY_GOAL:g} x: {'met' if ok else 'NOT met'}",
              file=sys.stderr)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())

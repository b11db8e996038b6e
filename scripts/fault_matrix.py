#!/usr/bin/env python3
"""Fly a mission through every fault of the SITL harness and print a Markdown table.

Usage: python scripts/fault_matrix.py [--mission seed000_sinusoid] [--model jsbsim|reduced]
       [--speedup 4] [--duration S] [--only SUBSTRING] [--out DIR]

Each row is one ``uavguide fly`` flight against the built-in SITL vehicle with the row's
``--sitl-fault`` specs (``uavguide/link/faults.py``).  Faults start at ``--fault-at`` seconds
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
- the steady cross-track RMS and the end status, with the status expected for that fault.
The README's fault table is this script's output.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from pathlib import Path

import numpy as np

BAD_POS_M = 10.0
BAD_ATT_RAD = 0.3
KEY = bytes(range(32))

REASON_COUNTERS = ("time_jump", "other_component", "other_system", "reordered", "bad_data",
                   "implausible_position_jump", "implausible_position_drift", "implausible_velocity",
                   "implausible_rates", "implausible_attitude_jump", "implausible_attitude_frozen")


def rows(at: float, speedup: float):
    """(name, fault specs, signed link?, expected status)."""
    def lat(ms: float) -> str:
        return f"{ms / speedup:g}ms"

    a = f"@{at:g}"
    return [
        ("clean", [], False, "completed"),
        ("20 % loss + 100 ms latency", ["loss:20", f"latency:{lat(100)}"], False, "completed"),
        ("20 % loss", ["loss:20"], False, "completed"),
        ("100 ms latency, 40 ms jitter", [f"latency:{lat(100)},jitter={lat(40)}"], False, "completed"),
        ("10 % duplicated", ["duplicate:10"], False, "completed"),
        ("10 % reordered", ["reorder:10"], False, "completed"),
        ("telemetry dropout 5 s", [f"dropout{a}+5"], False, "degraded"),
        ("GPS glitch 100 m east, 5 s", [f"gps_glitch:east=100{a}+5"], False, "degraded"),
        ("GPS drift 30 m/s east, 10 s", [f"gps_drift:east=30{a}+10"], False, "degraded"),
        ("frozen attitude 5 s", [f"frozen_attitude{a}+5"], False, "degraded"),
        ("clock stamped a day ahead (3 msgs)", [f"bad_clock:offset=86400,count=3{a}"], False, "completed"),
        ("clock stamped 0 (3 msgs)", [f"bad_clock:zero,count=3{a}"], False, "completed"),
        ("forged heartbeat, component 2, MANUAL", [f"forged_heartbeat{a}+5"], False, "completed"),
        ("forged heartbeat, other address", [f"forged_heartbeat:source=other{a}+5"], False, "completed"),
        ("signing-timestamp poisoning", [f"sign_poison{a}"], True, "completed"),
        # the vehicle comes back in its boot mode (FBWA): it left GUIDED, the daemon stays passive
        ("vehicle reboot", [f"reboot{a}"], False, "mode_changed"),
        ("link down 6 s", [f"link_down{a}+6"], False, "degraded"),
        ("link dies", [f"link_down{a}"], False, "link_lost"),
    ]


def named_reasons(summary: dict) -> list[str]:
    link = summary.get("link", {})
    out = list(link.get("failsafes", {}))
    ignored = link.get("messages_ignored", {})
    out += [f"{k} ({ignored[k]})" for k in REASON_COUNTERS if ignored.get(k)]
    sig = link.get("signing") or {}
    out += [f"signature {k} ({n})" for k, n in (sig.get("rejected_by_reason") or {}).items() if n]
    if link.get("other_source_dropped"):
        out.append(f"other address ({link['other_source_dropped']})")
    if link.get("vehicle_reboots"):
        out.append(f"vehicle_reboot ({link['vehicle_reboots']})")
    if ignored.get("position_reanchored"):
        out.append(f"position_reanchored ({ignored['position_reanchored']})")
    return out


def _segments(t: np.ndarray) -> list[slice]:
    """Index ranges over which a boot clock only moves forward (a reboot starts a new one)."""
    cuts = [0] + [i + 1 for i in np.flatnonzero(np.diff(t) < -1.0)] + [len(t)]
    return [slice(a, b) for a, b in zip(cuts[:-1], cuts[1:])]


def bad_commands(log_path: Path, truth_path: Path) -> int | None:
    """Targets sent on a state far from the truth (see the module docstring); None without truth."""
    from uavguide.log.mcap_log import read_flight_log

    if not truth_path.exists():
        return None
    truth = np.load(truth_path)
    ch = read_flight_log(log_path, recover=True).run("main").channels
    link, state = ch["link"], ch["state"]
    sent = np.asarray(link["sent"]) == 1
    vt = np.asarray(link["vehicle_t_s"], float)[sent]
    lt = np.asarray(link["t_s"], float)[sent]
    st_t = np.asarray(state["t_s"], float)
    idx = np.searchsorted(st_t, lt)
    idx = np.clip(idx, 0, len(st_t) - 1)
    ok = np.abs(st_t[idx] - lt) < 1e-6
    est = np.column_stack([np.asarray(state[k], float)[idx] for k in
                           ("north_m", "east_m", "down_m", "roll_rad", "pitch_rad")])
    bad = 0
    t_segs, v_segs = _segments(truth[:, 0]), _segments(vt)
    for k, vs in enumerate(v_segs):
        ts = t_segs[min(k, len(t_segs) - 1)]
        tb = truth[ts]
        if len(tb) < 2:
            continue
        v = vt[vs]
        true = np.column_stack([np.interp(v, tb[:, 0], tb[:, j]) for j in (2, 3, 4, 5, 6)])
        e = est[vs]
        pos_err = np.linalg.norm(e[:, :3] - true[:, :3], axis=1)
        att_err = np.max(np.abs(e[:, 3:5] - true[:, 3:5]), axis=1)
        bad += int(np.sum(ok[vs] & ((pos_err > BAD_POS_M) | (att_err > BAD_ATT_RAD))))
    return bad


def main() -> int:
    from uavguide.link.daemon import fly
    from uavguide.mission.loader import load_mission

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mission", default="seed000_sinusoid")
    ap.add_argument("--model", choices=["jsbsim", "reduced"], default="jsbsim", help="the SITL's aircraft model")
    ap.add_argument("--speedup", type=float, default=4.0)
    ap.add_argument("--duration", type=float, help="flight time (default: the mission's)")
    ap.add_argument("--fault-at", type=float, default=170.0, help="vehicle time (s) the faults start")
    ap.add_argument("--only", help="fly only the rows whose name contains this")
    ap.add_argument("--out", help="keep each flight's outputs under this folder")
    args = ap.parse_args()
    mission = load_mission(args.mission)
    out_root = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="fault_matrix_"))
    print(f"{args.mission} on the {args.model} SITL at {args.speedup:g}x, faults from {args.fault_at:g} s; "
          f"outputs in {out_root}", file=sys.stderr)
    print("| fault | `--sitl-fault` | named reasons | bad commands sent | steady cross-track RMS (m) "
          "| status (expected) |")
    print("|---|---|---|---|---|---|")
    failures = 0
    for i, (name, specs, signed, expected) in enumerate(rows(args.fault_at, args.speedup)):
        if args.only and args.only not in name:
            continue
        d = out_root / f"{i:02d}"
        d.mkdir(parents=True, exist_ok=True)
        print(f"[{i + 1}/18] {name} ...", file=sys.stderr, flush=True)
        summary = fly(mission, log_dir=d, duration_s=args.duration, speedup=args.speedup, sitl_model=args.model,
                      signing_key=KEY if signed else None, sitl_faults=specs, sitl_truth_path=d / "truth.npy",
                      console=None)
        summary = summary or {}
        status = summary.get("status", "no outputs")
        bad = bad_commands(d / "flight.mcap", d / "truth.npy") if (d / "flight.mcap").exists() else None
        rms = summary.get("steady_cross_track_rms_m")
        reasons = named_reasons(summary)
        good = status == expected and bad == 0 and (name == "clean" or reasons or expected == "completed")
        failures += not good
        spec_text = " ".join(f"`{s}`" for s in specs) or "-"
        print(f"| {name} | {spec_text} | {', '.join(reasons) or '-'} | {'-' if bad is None else bad} | "
              f"{'-' if rms is None or not math.isfinite(rms) else f'{rms:.3f}'} | "
              f"{status}{'' if status == expected else f' (expected {expected})'} |", flush=True)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())

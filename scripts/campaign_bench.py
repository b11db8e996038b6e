#!/usr/bin/env python3
"""Campaign throughput against ``uavguide sim`` in a shell loop, measured in one run.

Usage: python scripts/campaign_bench.py [--models reduced,jsbsim] [--shell-flights N]
                                        [--reduced-flights N] [--jsbsim-flights N]
                                        [--duration S] [--workers N] [--repeats N]

For each model, in one sitting (the machine is shared and noisy, so only the ratio measured
here means much), ``--repeats`` times in turn (shell loop, campaign, shell loop, campaign...,
so that a change in the machine's load falls on both sides of a ratio):

1. ``uavguide sim MISSION --model M --duration S --seed k --out DIR`` is run ``--shell-flights``
   times one after the other, as a user would in a shell loop (each a new process: imports,
   the flight, its MCAP log, summary and plots);
2. ``uavguide campaign`` flies a campaign of the same mission, law and model on ``--workers``
   Dask workers (its cluster's start and stop included), ``--reduced-flights`` or
   ``--jsbsim-flights`` flights, with no per-flight logs or plots (the campaign's default).

It prints the wall time and flights per second of each, and campaign / shell as a ratio, for
every repeat and the median ratio of the repeats.
The issue's targets: at least 8x for JSBSim flights and 50x for reduced-order flights (the
batched kernel), and 1,000 reduced-order flights of a 120 s mission in under 20 s.  The
missions: ``circle_wind`` on the reduced model, ``line_wind`` on JSBSim (both shipped).
Nothing is asserted: the figures are read.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

MISSION = {"reduced": "circle_wind", "jsbsim": "line_wind"}

CAMPAIGN = """\
name: bench_{model}
description: throughput benchmark ({model})
seed: 7
runs: {runs}
missions: [{mission}]
laws:
  - {{law: gvf}}
models: [{model}]
duration_s: {duration}
conditions:
  wind_speed_m_s: {{uniform: [0, 6]}}
  wind_from_deg: {{uniform: [0, 360]}}
"""


def _uavguide(*args: str) -> list[str]:
    return [sys.executable, "-m", "uavguide.cli.main", *args]


def _run(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    done = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise SystemExit(f"failed ({done.returncode}): {' '.join(cmd)}\n{done.stderr[-2000:]}")
    return wall


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", default="reduced,jsbsim")
    ap.add_argument("--shell-flights", type=int, default=4)
    ap.add_argument("--reduced-flights", type=int, default=1000)
    ap.add_argument("--jsbsim-flights", type=int, default=16)
    ap.add_argument("--duration", type=float, default=120.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=1)
    a = ap.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory(prefix="uavguide-bench-") as tmp:
        root = Path(tmp)
        for model in a.models.split(","):
            mission = MISSION[model]
            runs = a.reduced_flights if model == "reduced" else a.jsbsim_flights
            spec = root / f"bench_{model}.yaml"
            spec.write_text(CAMPAIGN.format(model=model, runs=runs, mission=mission, duration=a.duration))
            for rep in range(a.repeats):
                shell_s = 0.0
                for k in range(a.shell_flights):
                    print(f"{model} #{rep + 1}: uavguide sim {mission} #{k + 1}/{a.shell_flights}", file=sys.stderr)
                    shell_s += _run(_uavguide("sim", mission, "--model", model, "--duration", f"{a.duration:g}",
                                              "--seed", str(k), "--out", str(root / f"sim_{model}_{rep}_{k}")))
                print(f"{model} #{rep + 1}: uavguide campaign, {runs} flights on {a.workers} workers",
                      file=sys.stderr)
                camp_s = _run(_uavguide("campaign", str(spec), "--out", str(root / f"camp_{model}_{rep}"),
                                        "--workers", str(a.workers)))
                shell_rate, camp_rate = a.shell_flights / shell_s, runs / camp_s
                rows.append((model, mission, shell_s / a.shell_flights, shell_rate, runs, camp_s, camp_rate,
                             camp_rate / shell_rate))
    print(f"| model | mission ({a.duration:g} s) | shell loop s/flight | shell flights/s | campaign flights "
          f"| campaign wall s | campaign flights/s | ratio |")
    print("|---|---|---|---|---|---|---|---|")
    for model, mission, per, sr, n, cs, cr, ratio in rows:
        print(f"| {model} | {mission} | {per:.2f} | {sr:.3f} | {n} | {cs:.1f} | {cr:.2f} | {ratio:.1f}x |")
    if a.repeats > 1:
        for model in a.models.split(","):
            ratios = [r[-1] for r in rows if r[0] == model]
            print(f"{model}: median ratio {statistics.median(ratios):.1f}x over {len(ratios)} repeats "
                  f"(min {min(ratios):.1f}x, max {max(ratios):.1f}x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Run test files again and again on a machine kept busy, to find timing flakes.

Usage: python scripts/stress_tests.py [--runs 20] [--load 2] [--out FILE] [--keep DIR] [TEST ...]

Starts ``--load`` busy-loop processes (one per core to occupy; default 2, the CI machine's
cores), then runs ``python -m pytest -q -p no:cacheprovider TEST ...`` ``--runs`` times in a
row (default: the daemon, SITL, MAVProxy and link tests), and stops the load.  Each run's
outcome goes to stderr as it finishes; at the end a Markdown table (run, passed, failed,
seconds, failing tests) goes to stdout (and ``--out``).  Exit 1 if any run failed.
docs/testing.md has the figures measured with it.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import re
import subprocess
import sys
import time
from pathlib import Path

DEFAULT_TESTS = ["tests/link/test_daemon.py", "tests/link/test_link_trust.py", "tests/link/test_sitl.py", "tests/link/test_mavproxy.py"]


def _busy(stop, parent: int) -> None:
    """Spin until told to stop, or until the parent is gone (killed: no orphan keeps spinning)."""
    x = 0
    while not stop.is_set() and os.getppid() == parent:
        for _ in range(100_000):
            x = (x * 1103515245 + 12345) & 0xFFFFFFFF


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("tests", nargs="*", default=DEFAULT_TESTS)
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--load", type=int, default=2, help="busy-loop processes (default 2)")
    ap.add_argument("--out", help="also write the table here")
    ap.add_argument("--keep", metavar="DIR", help="write the pytest report of each failed run to DIR")
    args = ap.parse_args()
    stop = mp.Event()
    load = [mp.Process(target=_busy, args=(stop, os.getpid()), daemon=True) for _ in range(args.load)]
    for p in load:
        p.start()
    rows, failed_runs = [], 0
    try:
        for i in range(1, args.runs + 1):
            t0 = time.monotonic()
            p = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *args.tests],
                               capture_output=True, text=True)
            dt = time.monotonic() - t0
            tail = p.stdout.strip().splitlines()[-1] if p.stdout.strip() else p.stderr.strip()[-200:]
            passed = int(m.group(1)) if (m := re.search(r"(\d+) passed", tail)) else 0
            failed = int(m.group(1)) if (m := re.search(r"(\d+) (?:failed|error)", tail)) else 0
            names = sorted(set(re.findall(r"^(?:FAILED|ERROR) (\S+)", p.stdout, re.M)))
            failed_runs += p.returncode != 0
            rows.append((i, passed, failed, dt, names))
            if p.returncode != 0 and args.keep:           # the whole report of a failed run
                Path(args.keep).mkdir(parents=True, exist_ok=True)
                (Path(args.keep) / f"run{i:02d}.txt").write_text(p.stdout + p.stderr)
            print(f"run {i}/{args.runs}: {tail} ({dt:.0f} s){' ' + ', '.join(names) if names else ''}",
                  file=sys.stderr, flush=True)
    finally:
        stop.set()
        for p in load:
            p.join(5)
            if p.is_alive():
                p.terminate()
    lines = [f"{args.runs} runs of {' '.join(args.tests)} with {args.load} busy-loop processes:", "",
             "| run | passed | failed | seconds | failing |", "|---|---|---|---|---|"]
    lines += [f"| {i} | {ok} | {bad} | {dt:.0f} | {', '.join(n) or '-'} |" for i, ok, bad, dt, n in rows]
    lines += ["", f"runs with a failure: {failed_runs} of {args.runs}"]
    text = "\n".join(lines)
    print(text)
    if args.out:
        Path(args.out).write_text(text + "\n")
    return 1 if failed_runs else 0


if __name__ == "__main__":
    sys.exit(main())

"""``uavguide campaign``: Monte-Carlo campaigns of many flights on Dask, Parquet results, a report.

    uavguide campaign CAMPAIGN.yaml [--out DIR] [--scheduler ADDRESS] [--workers N] [--resume]
                      [--keep-logs [sample|failures|all]] [--no-report] [--no-tracks] [--progress]
    uavguide campaign report OUT [--no-tracks]

The campaign file format: :mod:`uavguide.campaign.schema`; how flights are planned and paired:
:mod:`uavguide.campaign.plan`; the engine: :mod:`uavguide.campaign.run`; the report:
:mod:`uavguide.campaign.report`.  On an existing Dask cluster (two commands, on any machines
with uavguide installed)::

    dask scheduler                       # prints tcp://HOST:8786
    dask worker tcp://HOST:8786 --nworkers 4 --nthreads 1
    uavguide campaign my.yaml --scheduler tcp://HOST:8786

Exit status: 0 every flight has a row (whatever its flight status: a stall is a result); 1 some
flights raised (``error``) or killed their worker (``crashed``): their rows say why; 2 bad input
(the campaign file, a mission it names, an option; one line per problem, nothing flown);
130 interrupted (Ctrl-C or SIGTERM): the finished flights are in ``results.parquet``, and
``--resume`` flies the rest.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from uavguide.cli.main import (EXIT_FLIGHT_FAILED, EXIT_INTERRUPTED, EXIT_OK, restore_sigterm, run_cli,
                               sigterm_interrupts, whole_number)
from uavguide.errors import UavguideError


_workers = whole_number("--workers", 1, 4096)


def add_arguments(c: argparse.ArgumentParser) -> None:
    c.add_argument("campaign", help="campaign YAML file (uavguide/campaign/schema.py), or 'report' to rebuild "
                                    "the report of the folder given next")
    c.add_argument("target", nargs="?", help="with 'report': the campaign's output folder")
    c.add_argument("--out", help="output folder (default runs/campaign-<name>): results.parquet, report.md, "
                                 "report.html and its figures")
    c.add_argument("--scheduler", metavar="ADDRESS",
                   help="submit to this Dask scheduler (tcp://HOST:8786) instead of starting a local cluster")
    c.add_argument("--workers", type=_workers, metavar="N",
                   help="local cluster: worker processes (default: one per core)")
    c.add_argument("--resume", action="store_true",
                   help="keep the rows already in --out and fly only the flights without one")
    c.add_argument("--keep-logs", nargs="?", const="sample", choices=["sample", "failures", "all"],
                   help="write flight.mcap, summary.json and plots under OUT/flights/ for the failed flights and "
                        "sample 0 of each law (sample, the default), failures only, or all")
    c.add_argument("--no-report", action="store_true", help="write results.parquet only")
    c.add_argument("--no-tracks", action="store_true",
                   help="report without the track figure (it flies sample 0 of each law again when no log was kept)")
    c.add_argument("--progress", dest="progress", action="store_true", default=None,
                   help="show a progress bar with an ETA (default: when stderr is a terminal)")
    c.add_argument("--no-progress", dest="progress", action="store_false")
    c.set_defaults(func=cmd_campaign)


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``campaign`` to the ``uavguide`` command's subparsers."""
    c = subparsers.add_parser("campaign", help="fly a Monte-Carlo campaign (missions x laws x models x sampled "
                                               "conditions) on Dask; Parquet results and a report",
                              description="Fly every law of CAMPAIGN.yaml on its missions in the same sampled "
                                          "conditions, on a local Dask cluster or on --scheduler; write "
                                          "results.parquet (one row per flight), report.md and report.html.")
    add_arguments(c)
    return c


def _say(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


def _report(out: Path, tracks: bool) -> None:
    from uavguide.campaign.report import format_table, paper_table, write_report
    from uavguide.campaign.run import read_results

    rows = [r for r in read_results(out) if r["status"] not in ("error", "crashed")]
    md, html = write_report(out, refly_tracks=tracks, say=_say)
    if rows:
        print(format_table(paper_table(rows)))
    print(f"wrote {md}, {html}")


def cmd_campaign(args: argparse.Namespace) -> int:
    from uavguide.campaign.plan import load_campaign, plan_campaign
    from uavguide.campaign.run import consolidate, read_results, run_campaign

    if args.campaign == "report":
        if not args.target:
            raise UavguideError("campaign report needs the output folder: uavguide campaign report OUT")
        out = Path(args.target)
        if not (out / "results.parquet").is_file() and not (out / "parts").is_dir():
            raise UavguideError(f"{out}: no results.parquet here (the folder a campaign wrote with --out)")
        consolidate(out)
        _report(out, not args.no_tracks)
        return EXIT_OK
    if args.target:
        raise UavguideError(f"unexpected argument {args.target!r} (one campaign file per command)")
    campaign, missions = load_campaign(args.campaign)
    plan = plan_campaign(campaign, missions, str(args.campaign))
    for line in plan.skipped_lines():
        _say(line)
    if not plan.flights:
        raise UavguideError(f"{args.campaign}: no law of the campaign can fly any of its missions: nothing to fly")
    out = Path(args.out) if args.out else Path("runs") / f"campaign-{campaign.name}"
    if not args.resume and ((out / "results.parquet").is_file() or (out / "parts").is_dir()):
        raise UavguideError(f"{out} already holds a campaign's results: --resume to complete it, or another --out")
    show = args.progress if args.progress is not None else sys.stderr.isatty()

    _say(f"campaign {campaign.name}: {len(plan.flights)} flights ({len(missions)} missions, {len(campaign.laws)} "
         f"laws, {campaign.runs} samples) -> {out}")
    previous = sigterm_interrupts()           # SIGTERM stops it like Ctrl-C: the finished flights are kept
    try:
        res = run_campaign(plan, out, scheduler=args.scheduler, workers=args.workers, resume=args.resume,
                           keep_logs=args.keep_logs, progress=show, say=_say)
    finally:
        restore_sigterm(previous)
    rows = read_results(out)
    if res.interrupted:
        _say(f"interrupted: {len(rows)} of {res.total} flights have rows in {out / 'results.parquet'}; "
             "run again with --resume to fly the rest")
        return EXIT_INTERRUPTED
    if res.already_done:
        _say(f"resumed: {res.already_done} flights were done already, {res.flown} flown now")
    if not args.no_report:
        _report(out, not args.no_tracks)
    else:
        print(f"wrote {out / 'results.parquet'}")
    bad = [r for r in rows if r["status"] in ("error", "crashed")]
    for r in bad[:5]:
        _say(f"error: {r['flight_id']}: {r['status']}: {r.get('error')}")
    if len(bad) > 5:
        _say(f"... and {len(bad) - 5} more flights that did not run (status error or crashed)")
    return EXIT_FLIGHT_FAILED if bad else EXIT_OK


def main(argv: list[str] | None = None) -> int:
    """``uavguide campaign`` on its own (the same exit statuses and error lines as ``uavguide``:
    :func:`uavguide.cli.main.run_cli`)."""
    p = argparse.ArgumentParser(prog="uavguide campaign", description=(__doc__ or "").splitlines()[0])
    add_arguments(p)
    args = p.parse_args(argv)
    func: Callable[[argparse.Namespace], int] = args.func
    return run_cli(lambda: func(args))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

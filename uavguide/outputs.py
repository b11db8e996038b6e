"""What a flight leaves behind beside its log: ``summary.json`` and the plots.

One function for both ways of flying: ``uavguide sim`` (a simulated flight) and ``uavguide
fly`` (a flight over MAVLink, whose log is read back first).  The figures come from the log
alone (:mod:`uavguide.summary`, :mod:`uavguide.metrics`), so a flight and its replay give
the same ones.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Callable, cast

from uavguide.log.record import FlightLog


def write_flight_outputs(result, out_dir: str | Path, *, extra: dict[str, Any] | None = None,
                         before_plots: Callable[[FlightLog, dict[str, Any]], None] | None = None,
                         say: Callable[[str], None] | None = None,
                         pool: Any = None) -> tuple[dict[str, Any], list[Path]]:
    """Write ``summary.json`` and the plots of ``result`` (a :class:`uavguide.sim.runner.FlightResult`)
    to ``out_dir``; returns (summary, paths written).

    ``extra``: keys added to the summary (the daemon's ``link`` block, the mission file).
    ``before_plots(log, summary)``: called once the summary is known, before anything is
    written (``uavguide sim`` puts the summary's warnings into the log there).  ``say``: where a
    disk error goes (the summary is still returned); None raises it.  ``pool``: a
    :class:`uavguide.plot_pool.PlotPool`, whose renderers draw the figures while the summary is
    computed here (None: every figure drawn here, after the summary)."""
    from uavguide.metrics import cross_track_by_run, cross_track_is_closed_form
    from uavguide.plots import start_plots
    from uavguide.summary import flight_summary

    out = Path(out_dir)
    plots = None
    # a closed form (milliseconds), or no pool: measured here; else by the renderer that imported
    # the numeric method's KD-tree while the aircraft flew (uavguide sim pins
    # plots.prepare_cross_track there), while the others draw
    closed = pool is None or cross_track_is_closed_form(result.log.path)
    cross_track = cross_track_by_run(result.log) if closed else None
    ticket = None if closed else pool.submit("cross_track_of", result.log, pin=0)
    if pool is not None:
        try:
            # with the cross-track error known, every figure (the errors too) starts at once
            plots = start_plots(result.log, out, pool, cross_track=cross_track if closed else False)
        except OSError:
            plots = None               # drawn (and the error said) below, like any disk error
    if ticket is not None:
        cross_track = cast("dict[str, Any]", pool.result(ticket))
    summary = flight_summary(result, cross_track)
    if extra:
        summary.update(extra)
    if before_plots is not None:
        before_plots(result.log, summary)
    written: list[Path] = []
    try:
        written += (plots or start_plots(result.log, out))(cross_track)
        (out / "summary.json").write_text(json.dumps(summary, indent=2, default=str) + "\n")
        written.append(out / "summary.json")
    except OSError as exc:             # the disk that failed the log may fail these too
        if say is None:
            raise
        say(f"could not write the plots or summary.json: {exc}")
    return summary, written

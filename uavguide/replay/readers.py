"""Read any supported flight log into :class:`~uavguide.replay.record.RecordedFlight` records.

:func:`read_flights` detects the format from the file's first bytes
(:func:`uavguide.replay.detect.detect_format`, the suffix only a hint) and hands the file to
that format's reader; :func:`read_flight` returns the single flight.  Whatever the file holds,
the result is records or one :class:`~uavguide.errors.LogError` (a
:class:`~uavguide.replay.record.ReplayLogError` subclass for the file's own problems) whose
one-line message names the file: never another exception, never a hang (every read loop is
bounded by the file's size).
"""

from __future__ import annotations

import os

from uavguide.errors import LogError
from uavguide.replay.detect import SUFFIXES, detect_format
from uavguide.replay.record import GAP_THRESHOLD_S, MIN_MOTION_M, CorruptLogError, RecordedFlight

FORMAT_NAMES = {"mcap": "uavguide MCAP", "tlog": "MAVLink tlog", "dataflash": "ArduPilot DataFlash",
                "ulog": "PX4 ULog"}


def read_flights(path, *, run: str | None = None, system_id: int | None = None,
                 min_motion_m: float = MIN_MOTION_M,
                 gap_threshold_s: float = GAP_THRESHOLD_S) -> list[RecordedFlight]:
    """Every flight in the log at ``path``: one per run of a uavguide MCAP (``run`` picks one),
    one for the other formats (``system_id`` picks the vehicle of a tlog; default the first
    autopilot).  ``min_motion_m``: a vehicle that never gets further than this from where it
    started has no flight (:class:`~uavguide.replay.record.NoFlightError`);
    ``gap_threshold_s``: position samples further apart are a gap."""
    name = os.fspath(path)
    fmt = detect_format(name)
    opts = {"min_motion_m": float(min_motion_m), "gap_threshold_s": float(gap_threshold_s)}
    try:
        if fmt == "mcap":
            from uavguide.replay.mcap_reader import read_mcap_flights

            records = read_mcap_flights(name, run=run, **opts)
        elif fmt == "tlog":
            from uavguide.replay.tlog_reader import read_tlog

            records = [read_tlog(name, system_id=system_id, **opts)]
        elif fmt == "dataflash":
            from uavguide.replay.dataflash_reader import read_dataflash

            records = [read_dataflash(name, **opts)]
        else:
            from uavguide.replay.ulog_reader import read_ulog

            records = [read_ulog(name, **opts)]
    except LogError:
        raise
    except Exception as exc:                  # whatever a library raises on a damaged file
        raise CorruptLogError(f"{name}: cannot read this {FORMAT_NAMES[fmt]} log, it is damaged "
                              f"({type(exc).__name__}: {exc})", name) from None
    suffix = os.path.splitext(name)[1].lower()
    known = {s for sufs in SUFFIXES.values() for s in sufs}
    if suffix in known and suffix not in SUFFIXES[fmt]:
        for r in records:
            r.notes = r.notes + (f"the name ends {suffix}, but the content is a {FORMAT_NAMES[fmt]} log",)
    return records


def read_flight(path, *, run: str | None = None, system_id: int | None = None,
                min_motion_m: float = MIN_MOTION_M,
                gap_threshold_s: float = GAP_THRESHOLD_S) -> RecordedFlight:
    """The one flight in the log at ``path`` (:func:`read_flights`); a uavguide MCAP with more
    than one run with a flight needs ``run=`` (:class:`~uavguide.errors.LogError` listing them)."""
    records = read_flights(path, run=run, system_id=system_id, min_motion_m=min_motion_m,
                           gap_threshold_s=gap_threshold_s)
    if len(records) > 1:
        raise LogError(f"{os.fspath(path)}: {len(records)} runs with a flight "
                       f"({', '.join(repr(r.source.run) for r in records)}): pick one with run=")
    return records[0]


__all__ = ["read_flights", "read_flight", "FORMAT_NAMES"]

"""Replay, part 1: flight logs of several formats read into one neutral record.

Modules (one reader per format; docs/replay.md maps every field):

* :mod:`uavguide.replay.record`: :class:`RecordedFlight` (per-sample NED position, ground
  velocity, attitude, rates, airspeed, wind, flight mode; commands with their own times; gaps;
  origin; source), :func:`~uavguide.replay.record.assemble_flight` (what every reader calls)
  and the errors :class:`ReplayLogError` > :class:`UnknownFormatError`,
  :class:`CorruptLogError`, :class:`NoFlightError` (all :class:`uavguide.errors.LogError`).
* :mod:`uavguide.replay.detect`: the format from the file's first bytes.
* :mod:`uavguide.replay.readers`: :func:`read_flights` / :func:`read_flight`, for any format.
* :mod:`uavguide.replay.mcap_reader` (uavguide's MCAP logs, one record per run),
  :mod:`uavguide.replay.tlog_reader` (MAVLink ``.tlog``, pymavlink),
  :mod:`uavguide.replay.dataflash_reader` (ArduPilot ``.bin``, pymavlink's DFReader),
  :mod:`uavguide.replay.ulog_reader` (PX4 ``.ulg``, pyulog).

Example::

    from uavguide.replay import read_flight
    flight = read_flight("flight.tlog")
    state = flight.state_at(12.5)          # a uavguide.types.VehicleState
"""

from __future__ import annotations

from uavguide.replay.detect import detect_format
from uavguide.replay.readers import read_flight, read_flights
from uavguide.replay.record import (GAP_THRESHOLD_S, MIN_MOTION_M, CommandTrack, CorruptLogError, Gap,
                                    GeodeticOrigin, LogSource, NoFlightError, RecordedFlight,
                                    ReplayLogError, UnknownFormatError)

__all__ = [
    "read_flight", "read_flights", "detect_format", "RecordedFlight", "GeodeticOrigin", "Gap",
    "LogSource", "CommandTrack", "ReplayLogError", "UnknownFormatError", "CorruptLogError",
    "NoFlightError", "MIN_MOTION_M", "GAP_THRESHOLD_S",
]

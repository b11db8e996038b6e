"""uavguide's own MCAP flight logs -> one :class:`~uavguide.replay.record.RecordedFlight` per run.

Read with :func:`uavguide.log.mcap_log.read_flight_log` (``recover=True``: a log cut by a crash
reads up to its last complete chunk, and the record's notes say so).  Times are the rows'
``t_s`` (simulation or mission time, s) unchanged: ``clock_offset_s = 0``; ``t0_unix_s`` is
``meta["start_unix_ns"]`` x 1e-9 when the log has it.

Field by field:

* position, velocity, attitude, rates, airspeed, wind: the ``state`` channel's
  :class:`uavguide.types.VehicleState` columns, as they are (NED about ``meta["home"]``).
* origin: ``meta["home"]`` (``lat_deg``, ``lon_deg``, ``alt_msl_m``), the mission home.
* mode: the ``link`` channel's ``custom_mode`` (flights of ``uavguide fly``), named by
  pymavlink's mode maps for ``meta["link"]["profile"]`` (ArduPlane's table for ``ardupilot``,
  PX4's main/sub modes for ``px4``); ``""`` for a simulated flight, which has no modes.
* commands: the ``command`` channel's ``roll_rad``, ``pitch_rad`` at its ``t_s``.
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np

from uavguide.errors import LogError
from uavguide.replay.record import (GAP_THRESHOLD_S, MIN_MOTION_M, ATTITUDE_FIELDS, POSITION_FIELDS,
                                    RATE_FIELDS, VELOCITY_FIELDS, WIND_FIELDS, CommandTrack,
                                    CorruptLogError, GeodeticOrigin, LogSource, NoFlightError,
                                    RecordedFlight, Series, assemble_flight)

_MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
_MAV_TYPE_FIXED_WING = 1


def _origin(meta: dict[str, Any]) -> GeodeticOrigin | None:
    home = meta.get("home")
    if not isinstance(home, dict):
        return None
    try:
        lat, lon, alt = (float(home[k]) for k in ("lat_deg", "lon_deg", "alt_msl_m"))
    except (KeyError, TypeError, ValueError):
        return None
    if not all(math.isfinite(v) for v in (lat, lon, alt)):
        return None
    return GeodeticOrigin(lat, lon, alt, "mission home (meta.home)")


def _mode_names(meta: dict[str, Any], custom_modes: np.ndarray) -> list[str]:
    from pymavlink import mavutil

    link = lk if isinstance(lk := meta.get("link"), dict) else {}
    profile = str(link.get("profile", "ardupilot"))
    plane = mavutil.mode_mapping_bynumber(_MAV_TYPE_FIXED_WING) or {}
    out = []
    for v in custom_modes:
        if not np.isfinite(v):
            out.append("")
            continue
        c = int(v)
        if profile == "px4":
            out.append(mavutil.interpret_px4_mode(_MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, c))
        else:
            out.append(plane.get(c, f"Mode({c})"))
    return out


def _column(ch: dict[str, np.ndarray], key: str, n: int) -> np.ndarray:
    v = ch.get(key)
    if v is None:
        return np.full(n, np.nan)
    try:
        return np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        return np.full(n, np.nan)


def _run_record(name: str, meta: dict[str, Any], run, notes: list[str], min_motion_m: float,
                gap_threshold_s: float) -> RecordedFlight:
    state = run.channels.get("state")
    if not state or "t_s" not in state:
        raise NoFlightError(f"{name}: no flight to replay in run {run.name!r}: it has no state rows",
                            name, 0.0)
    t = _column(state, "t_s", 0)
    n = t.size

    def series(fields: tuple[str, ...]) -> Series:
        return Series(t, {f: _column(state, f, n) for f in fields})

    modes = None
    link = run.channels.get("link")
    if link and "custom_mode" in link and "t_s" in link:
        cm = _column(link, "custom_mode", 0)
        modes = (_column(link, "t_s", cm.size), _mode_names(meta, cm))
    commands = []
    cmd = run.channels.get("command")
    if cmd and "t_s" in cmd:
        ct = _column(cmd, "t_s", 0)
        commands.append(CommandTrack("command.roll_rad/pitch_rad", ct, _column(cmd, "roll_rad", ct.size),
                                     _column(cmd, "pitch_rad", ct.size)))
    start_ns = meta.get("start_unix_ns")
    t0 = float(start_ns) * 1e-9 if isinstance(start_ns, (int, float)) and not isinstance(start_ns, bool) else None
    fields = {"position": "state.north_m/east_m/down_m", "velocity": "state.v_*_m_s",
              "attitude": "state.roll_rad/pitch_rad/yaw_rad", "airspeed_m_s": "state.airspeed_m_s",
              "wind": "state.wind_*_m_s", "commands": "command.roll_rad/pitch_rad"}
    if modes is not None:
        fields["mode"] = "link.custom_mode (pymavlink mode maps)"
    run_notes = list(notes)
    if run.status != "completed":
        run_notes.append(f"the run ended with status {run.status!r}")
    return assemble_flight(
        LogSource(name, "mcap", run.name, fields), log_start_s=0.0, t0_unix_s=t0,
        position=series(POSITION_FIELDS), origin=_origin(meta), velocity=series(VELOCITY_FIELDS),
        attitude=series(ATTITUDE_FIELDS), rates=series(RATE_FIELDS),
        airspeed=series(("airspeed_m_s",)), wind=series(WIND_FIELDS), modes=modes,
        commands=commands, notes=run_notes, no_position_reason="the state rows hold no position",
        min_motion_m=min_motion_m, gap_threshold_s=gap_threshold_s)


def read_mcap_flights(path, *, run: str | None = None, min_motion_m: float = MIN_MOTION_M,
                      gap_threshold_s: float = GAP_THRESHOLD_S) -> list[RecordedFlight]:
    """One record per run of a uavguide MCAP log (only ``run`` when given).  Runs without a
    flight are left out; :class:`NoFlightError` when no run has one (naming each run's
    problem), a :class:`~uavguide.errors.LogError` for an unknown ``run``."""
    from uavguide.log.mcap_log import read_flight_log

    name = os.fspath(path)
    try:
        log = read_flight_log(name, recover=True)
    except LogError as exc:
        raise CorruptLogError(str(exc), name) from None
    meta = log.meta if isinstance(log.meta, dict) else {}
    notes = []
    rec = meta.get("recovered")
    if isinstance(rec, dict):
        notes.append(f"cut log: recovered {rec.get('messages')} messages from the first "
                     f"{rec.get('bytes_used')} of {rec.get('file_bytes')} bytes ({rec.get('reason')})")
    runs = log.runs
    if run is not None:
        runs = [r for r in runs if r.name == run]
        if not runs:
            raise LogError(f"{name}: no run named {run!r}; runs: {[r.name for r in log.runs]}")
    if not runs:
        raise NoFlightError(f"{name}: no flight to replay: the log has no runs", name, 0.0)
    out, problems = [], []
    for r in runs:
        try:
            out.append(_run_record(name, meta, r, notes, min_motion_m, gap_threshold_s))
        except NoFlightError as exc:
            if len(runs) == 1:
                raise
            problems.append(f"run {r.name!r}: {str(exc).split(': no flight to replay', 1)[-1].lstrip(': ')}")
    if not out:
        raise NoFlightError(f"{name}: no flight to replay in any run ({'; '.join(problems)})", name, 0.0)
    return out


__all__ = ["read_mcap_flights"]

"""``summary.json``: the figures a user reads after a flight.

Per run, and for the whole mission (the worst run: max of errors and fractions,
min of the real-time factor).  "Steady" figures use the samples at or after
``steady_after_s`` (the mission's ``metrics.steady_after_s``, default the second
half of the flight).  Cross-track error is the Euclidean distance to the
nearest point of the path (``uavguide.metrics.cross_track_m``), not phi.
``altitude_rms_m`` is the RMS of (altitude - path altitude) over the steady
window.  ``felt_wind_ned_m_s`` is the wind the aircraft felt, averaged over the steady
window: ground velocity (the state) minus the velocity relative to the air (the ``air``
channel), not the model's own wind figure; ``wind_above_airspeed_fraction`` is the
fraction of samples where the true horizontal wind was at least the airspeed.  Timing fields (``realtime_factor``, ``guidance_step_us_*``) are the
only ones that differ between two runs of the same mission and seed.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from uavguide.metrics import cross_track_3d_by_run, cross_track_by_run, is_3d, rms
from uavguide.paths.spec import path_from_spec

TIMING_FIELDS = ("realtime_factor", "guidance_step_us_p50", "guidance_step_us_p99", "wall_s")


def _f(x: float) -> float | None:
    """JSON-safe float (None for NaN/inf), rounded to 9 significant digits for readability."""
    x = float(x)
    if not math.isfinite(x):
        return None
    return float(f"{x:.9g}")


def run_summary(run, path, steady_after_s: float, wall_s: float, xt: np.ndarray,
                components=None) -> dict[str, Any]:
    """Figures of one run; ``xt`` is its cross-track error at each state sample (m);
    ``components`` (3-D paths) = (distance, lateral, vertical) arrays.  A run that ended
    before ``steady_after_s`` has every steady figure None (``steady_window_reached``
    False), never the whole-flight figures under the steady name."""
    st, cmd, dg = run.channels["state"], run.channels["command"], run.channels["diagnostics"]
    t = st["t_s"]
    steady = t >= steady_after_s
    reached = bool(np.any(steady))

    def over_steady(fn, a):
        return _f(fn(a[steady])) if reached else None

    alt_err = components[2] if components is not None else -st["down_m"] - path.altitude_m
    roll = cmd["roll_rad"]
    sat = cmd["roll_saturated"]
    te = dg["tracking_error"]
    step_us = dg["guidance_step_us"][np.isfinite(dg["guidance_step_us"])]
    sim_s = float(t[-1] - t[0])
    extra: dict[str, Any] = {}
    air = run.channels.get("air")
    if air is not None and "air_v_north_m_s" in air:
        felt = [st[f"v_{a}_m_s"] - air[f"air_v_{a}_m_s"] for a in ("north", "east", "down")]
        extra["felt_wind_ned_m_s"] = [over_steady(np.mean, f) for f in felt]
        wind_h = np.hypot(air["true_wind_north_m_s"], air["true_wind_east_m_s"])
        extra["wind_above_airspeed_fraction"] = _f(np.mean(wind_h >= st["airspeed_m_s"]))
    if components is not None:
        _, lat, vert = components
        extra.update({
            "steady_lateral_rms_m": over_steady(rms, lat), "steady_lateral_max_m": over_steady(np.max, lat),
            "steady_vertical_rms_m": over_steady(rms, vert),
            "steady_vertical_max_m": over_steady(lambda a: np.max(np.abs(a)), vert),
            "flight_path_cmd_saturated_fraction": _f(np.mean(cmd["pitch_saturated"])),
            "steady_flight_path_cmd_saturated_fraction": over_steady(np.mean, cmd["pitch_saturated"]),
            "roll_rate_rms_rad_s": _f(rms(st["roll_rate_rad_s"])),
            "pitch_rate_rms_rad_s": _f(rms(st["pitch_rate_rad_s"])),
        })
    return extra | {
        "status": run.status,
        "duration_s": _f(sim_s),
        "steady_window_reached": reached,
        "cross_track_rms_m": _f(rms(xt)),
        "cross_track_max_m": _f(np.max(xt)),
        "steady_cross_track_rms_m": over_steady(rms, xt),
        "steady_cross_track_max_m": over_steady(np.max, xt),
        "steady_tracking_error_max": over_steady(lambda a: np.max(np.abs(a)), te),
        "altitude_rms_m": over_steady(rms, alt_err),
        "roll_cmd_rms_rad": _f(rms(roll)),
        "roll_cmd_saturated_fraction": _f(np.mean(sat)),
        "steady_roll_cmd_saturated_fraction": over_steady(np.mean, sat),
        "singular_steps": int(np.sum(dg["singular"])),
        "realtime_factor": _f(sim_s / wall_s) if wall_s > 0 else None,
        "guidance_step_us_p50": _f(np.percentile(step_us, 50)) if step_us.size else None,
        "guidance_step_us_p99": _f(np.percentile(step_us, 99)) if step_us.size else None,
    }


#: the warning codes a finished run can earn (the load-time ones are in uavguide.mission.checks)
RUN_WARNING_CODES = ("steady_window_not_reached", "wind_above_airspeed")


def run_warnings(name: str, figures: dict[str, Any], steady_after_s: float) -> list[dict[str, str]]:
    """Warnings a finished run earns: {"code", "text"} records (``summary.json`` ``warnings``)."""
    out = []
    if not figures["steady_window_reached"]:
        out.append({"code": "steady_window_not_reached",
                    "text": f"run {name} ended at {figures['duration_s']:g} s ({figures['status']}), before the "
                            f"steady window starting at {steady_after_s:g} s: its steady figures are null"})
    frac = figures.get("wind_above_airspeed_fraction")
    if frac:
        out.append({"code": "wind_above_airspeed",
                    "text": f"run {name}: the true wind was at or above the airspeed in {100 * frac:.1f} % of "
                            "the samples (the path cannot be held against it there)"})
    return out


WORST_MAX = ("wind_above_airspeed_fraction", "steady_lateral_rms_m", "steady_lateral_max_m", "steady_vertical_rms_m", "steady_vertical_max_m",
             "flight_path_cmd_saturated_fraction", "steady_flight_path_cmd_saturated_fraction",
             "roll_rate_rms_rad_s", "pitch_rate_rms_rad_s",
             "cross_track_rms_m", "cross_track_max_m", "steady_cross_track_rms_m",
             "steady_cross_track_max_m", "steady_tracking_error_max", "altitude_rms_m",
             "roll_cmd_rms_rad", "roll_cmd_saturated_fraction", "steady_roll_cmd_saturated_fraction",
             "guidance_step_us_p50", "guidance_step_us_p99")


def flight_summary(result, cross_track: dict[str, np.ndarray] | None = None) -> dict[str, Any]:
    """Summary dict of a :class:`uavguide.sim.runner.FlightResult`.

    ``cross_track`` (from :func:`uavguide.metrics.cross_track_by_run`) may be passed in
    when the caller needs it too (the plots), so it is computed once.
    """
    log = result.log
    steady_after = float(log.meta["steady_after_s"])
    three_d = is_3d(log.path)
    path = None if three_d else path_from_spec(log.path)
    comps = cross_track_3d_by_run(log) if three_d else None
    if cross_track is None:
        cross_track = {n: c[0] for n, c in comps.items()} if comps is not None else cross_track_by_run(log)
    runs = {}
    for r in result.results:
        name = r.record.name
        runs[name] = run_summary(r.record, path, steady_after, r.wall_s, cross_track[name],
                                 None if comps is None else comps[name])
    vals = list(runs.values())
    statuses = sorted({v["status"] for v in vals})
    out: dict[str, Any] = {
        "mission": log.meta["mission"], "law": log.meta["law"], "model": log.meta["model"],
        "duration_s": _f(log.meta["duration_s"]), "seed": log.meta["seed"],
        "status": statuses[0] if len(statuses) == 1 else "mixed:" + ",".join(statuses),
        "steady_after_s": _f(steady_after),
    }
    for k in WORST_MAX:
        if not any(k in v for v in vals):
            continue
        xs = [v[k] for v in vals if v.get(k) is not None]
        out[k] = max(xs) if xs else None
    if len(vals) == 1 and "felt_wind_ned_m_s" in vals[0]:
        out["felt_wind_ned_m_s"] = vals[0]["felt_wind_ned_m_s"]
    total_wall = sum(r.wall_s for r in result.results)
    total_sim = sum(r.sim_s for r in result.results)
    out["realtime_factor"] = _f(total_sim / total_wall) if total_wall > 0 else None
    out["singular_steps"] = sum(v["singular_steps"] for v in vals)
    out["rejected_commands"] = sum(r.rejected_commands for r in result.results)
    warnings = list(log.meta.get("warnings", []))          # the mission's, from load time
    for name, v in runs.items():
        warnings += run_warnings(name, v, steady_after)
    out["warnings"] = warnings
    out["runs"] = runs
    return out


def without_timing(summary: dict[str, Any]) -> dict[str, Any]:
    """The summary minus the timing fields (for determinism checks)."""
    out = {k: v for k, v in summary.items() if k not in TIMING_FIELDS}
    if "runs" in out:
        out["runs"] = {n: {k: v for k, v in r.items() if k not in TIMING_FIELDS} for n, r in out["runs"].items()}
    return out

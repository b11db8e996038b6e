"""Checking a flight flown through injected faults against the SITL's truth.

Used by ``scripts/fault_matrix.py`` (the README's fault table) and by the tests.  The
built-in SITL records its true state every navigation tick (``fly(..., sitl_truth_path=)``);
:func:`bad_commands` counts the attitude targets the daemon sent in a cycle whose state was
more than ``BAD_POS_M`` (3-D) or ``BAD_ATT_RAD`` (roll or pitch) away from that truth, and
:func:`named_reasons` lists what the daemon said and refused.  :func:`matrix_rows` is the list
of faults the matrix flies, each with the end status it should give.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

BAD_POS_M = 10.0
BAD_ATT_RAD = 0.3
KEY = bytes(range(32))          # the signing key of the matrix's signed row (both ends)

REASON_COUNTERS = ("time_jump", "other_component", "other_system", "reordered", "bad_data",
                   "implausible_position_jump", "implausible_position_drift", "implausible_velocity",
                   "implausible_rates", "implausible_attitude_jump", "implausible_attitude_frozen")


class FaultRow(NamedTuple):
    """One row of the fault matrix: the specs, whether the link is signed, the end status the
    flight must have and a reason the daemon must name (a substring of :func:`named_reasons`)."""

    name: str
    specs: tuple[str, ...]
    signed: bool
    expected_status: str
    expected_reason: str | None


def matrix_rows(at: float, speedup: float) -> list[FaultRow]:
    """The faults the matrix flies, starting at vehicle time ``at`` (s).  Latencies are in vehicle
    time: at ``speedup`` N the SITL holds a datagram 1/N of the wall time."""
    def lat(ms: float) -> str:
        return f"{ms / speedup:g}ms"

    a = f"@{at:g}"
    r = FaultRow
    return [
        r("clean", (), False, "completed", None),
        r("20 % loss + 100 ms latency", ("loss:20", f"latency:{lat(100)}"), False, "completed", None),
        r("20 % loss", ("loss:20",), False, "completed", None),
        r("100 ms latency, 40 ms jitter", (f"latency:{lat(100)},jitter={lat(40)}",), False, "completed", None),
        r("10 % duplicated", ("duplicate:10",), False, "completed", None),
        r("10 % reordered", ("reorder:10",), False, "completed", "reordered"),
        r("telemetry dropout 5 s", (f"dropout{a}+5",), False, "degraded", "TELEMETRY_STALE"),
        r("GPS glitch 100 m east, 5 s", (f"gps_glitch:east=100{a}+5",), False, "degraded", "TELEMETRY_IMPLAUSIBLE"),
        r("GPS drift 30 m/s east, 10 s", (f"gps_drift:east=30{a}+10",), False, "degraded",
          "implausible_position_drift"),
        r("frozen attitude 5 s", (f"frozen_attitude{a}+5",), False, "degraded", "implausible_attitude_frozen"),
        r("clock stamped a day ahead (3 msgs)", (f"bad_clock:offset=86400,count=3{a}",), False, "completed",
          "time_jump"),
        r("clock stamped 0 (3 msgs)", (f"bad_clock:zero,count=3{a}",), False, "completed", "time_jump"),
        r("forged heartbeat, component 2, MANUAL", (f"forged_heartbeat{a}+5",), False, "completed",
          "other_component"),
        r("forged heartbeat, other address", (f"forged_heartbeat:source=other{a}+5",), False, "completed",
          "other address"),
        r("signing-timestamp poisoning", (f"sign_poison{a}",), True, "completed", "signature bad_signature"),
        # the vehicle comes back in its boot mode (FBWA): it left GUIDED, the daemon stays passive
        r("vehicle reboot", (f"reboot{a}",), False, "mode_changed", "vehicle_reboot"),
        # the aircraft is lost (as after a stall or an impact): the vehicle says EMERGENCY, the flight ends
        r("aircraft lost", (f"crash{a}",), False, "vehicle_emergency", "VEHICLE_EMERGENCY"),
        r("link down 6 s", (f"link_down{a}+6",), False, "degraded", "LINK_LOST"),
        r("link dies", (f"link_down{a}",), False, "link_lost", "LINK_LOST"),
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
    # the state of a cycle is predicted lead_s ahead of it (logs before the lead: 0)
    lead = np.asarray(link["lead_s"], float)[sent] if "lead_s" in link else 0.0
    vt = np.asarray(link["vehicle_t_s"], float)[sent] + lead
    lt = np.asarray(link["t_s"], float)[sent] + lead
    st_t = np.asarray(state["t_s"], float)
    idx = np.searchsorted(st_t, lt - 1e-6)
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


def truth_steady_cross_track_rms(log_path: Path, truth_path: Path) -> float | None:
    """Steady cross-track RMS (m) of the vehicle's *true* track, from the SITL's truth, over the
    log's steady window (``meta["steady_after_s"]`` to the last guidance cycle); None without
    truth or a steady window.

    The daemon's own figure (``summary.json``) is computed from the states it believed; over a
    lossy or slow link the two differ by its prediction error, and only this one says how
    the aircraft flew.  Mission time of a truth row = its boot-clock time minus the vehicle
    time at which guidance began (from the ``link`` channel); rows after a reboot are left out.
    """
    from uavguide.log.mcap_log import read_flight_log
    from uavguide.metrics import cross_track_3d, cross_track_m, is_3d, rms
    from uavguide.paths.spec import path_from_spec

    if not truth_path.exists():
        return None
    truth = np.load(truth_path)
    if len(truth) < 2:
        return None
    log = read_flight_log(log_path, recover=True)
    link = log.run("main").channels["link"]
    t_s, vt = np.asarray(link["t_s"], float), np.asarray(link["vehicle_t_s"], float)
    started = t_s > 0.0
    if not np.any(started):
        return None
    t0 = float(np.median(vt[started] - t_s[started]))
    tb = truth[_segments(truth[:, 0])[0]]
    mt = tb[:, 0] - t0
    steady = (mt >= float(log.meta.get("steady_after_s", 0.0))) & (mt <= float(t_s[-1]))
    if not np.any(steady):
        return None
    tb, mt = tb[steady], mt[steady]
    if is_3d(log.path):
        segs: list[Any] = next(iter(log.meta.get("geometry_ned_m", {}).values()), [])
        xt = cross_track_3d(segs, tb[:, 2], tb[:, 3], tb[:, 4])[0]
    else:
        xt = cross_track_m(path_from_spec(log.path), mt, tb[:, 2], tb[:, 3])
    return float(rms(xt))

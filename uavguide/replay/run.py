"""Replay, part 2: a recorded flight run again through a law (``uavguide replay``).

Three ways, all against the mission's path placed geodetically at the log's origin:

* **Regression** (a uavguide MCAP log, its own law and gains): the logged ``state`` rows -
  exactly the states the law was stepped with, in order (``uavguide fly`` logs the predicted
  state it used; ``uavguide sim`` the state it flew, the law's input when the mission has no
  sensor noise) - go through a fresh law built as the flight built it (the run's start, the
  pitch offset in the log's meta).  The replayed commands then equal the logged ones bit for
  bit; ``replay.json`` says ``"exact": true`` or where they differ.
* **Open loop** (any log, any law): the law runs at its own rate (``guidance.rate_hz``) on the
  recorded states interpolated to each cycle (:meth:`RecordedFlight.interpolate`: linear, the
  angles unwrapped; cycles in a gap of the log are skipped), and its commands are compared with
  the commands the log holds (the setpoint in force at each cycle).
* **Re-fly** (``--refly``): a simulated aircraft starts in the recorded state at ``--from``, in
  the log's mean estimated wind, and flies the mission closed loop with the chosen law; its
  steady cross-track RMS is set beside the recorded flight's.

Units: times s, angles rad, distances m; frames NED (the mission's, about its home).  The
replay loop itself does no I/O; :func:`write_replay_outputs` writes ``replay.json``,
``replay.mcap`` and the plots.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uavguide.errors import LogError, UavguideError
from uavguide.types import VehicleState

SAMPLE_FIELDS = VehicleState._fields


@dataclass
class ReplayResult:
    """One replay: the cycle times and, per cycle, the recorded and replayed commands (rad)."""

    kind: str                                   # "regression" or "open_loop"
    law: str
    t_s: np.ndarray
    states: np.ndarray                          # (n, len(VehicleState)) the law's inputs
    replayed_roll_rad: np.ndarray
    replayed_pitch_rad: np.ndarray
    replayed_flight_path_rad: np.ndarray
    recorded_roll_rad: np.ndarray
    recorded_pitch_rad: np.ndarray
    recorded_flight_path_rad: np.ndarray        # NaN where the log has none (a tlog has attitude only)
    loop_wall_s: float
    notes: list[str] = field(default_factory=list)

    @property
    def realtime_factor(self) -> float:
        span = float(self.t_s[-1] - self.t_s[0]) if self.t_s.size > 1 else 0.0
        return span / self.loop_wall_s if self.loop_wall_s > 0 else math.inf

    def differences(self) -> dict[str, Any]:
        """RMS and max of replayed minus recorded, and when the max happened (keys of replay.json)."""
        out: dict[str, Any] = {}
        for name, a, b in (("roll", self.replayed_roll_rad, self.recorded_roll_rad),
                           ("pitch", self.replayed_pitch_rad, self.recorded_pitch_rad),
                           ("flight_path", self.replayed_flight_path_rad, self.recorded_flight_path_rad)):
            d = a - b
            ok = np.isfinite(d)
            if not ok.any():
                out[f"{name}_cmd_diff_rms_rad"] = out[f"{name}_cmd_diff_max_rad"] = None
                out[f"{name}_cmd_diff_max_at_s"] = None
                continue
            ad = np.abs(d[ok])
            i = int(np.argmax(ad))
            out[f"{name}_cmd_diff_rms_rad"] = float(np.sqrt(np.mean(ad ** 2)))
            out[f"{name}_cmd_diff_max_rad"] = float(ad[i])
            out[f"{name}_cmd_diff_max_at_s"] = float(self.t_s[ok][i])
            out[f"{name}_cmd_compared"] = int(ok.sum())
        out["exact"] = all(out.get(f"{n}_cmd_diff_max_rad") in (0.0, None) for n in ("roll", "pitch", "flight_path")) \
            and out.get("roll_cmd_diff_max_rad") == 0.0
        return out


def mission_with_law(mission, law: str | None, gains: dict[str, Any] | None, source: str):
    """``mission`` flown by ``law`` with ``gains`` (None: its own law and gains)."""
    if law is None and not gains:
        return mission
    from uavguide.mission.loader import mission_from_data

    data = mission.to_dict()
    guidance = dict(data["guidance"]) if law is None or law == data["guidance"].get("law") else {"law": law}
    guidance.update(gains or {})
    data["guidance"] = guidance
    return mission_from_data(data, source)


def _law(mission, pitch_offset_rad: float, initial):
    from uavguide.laws import build_law

    return build_law(mission, pitch_offset_rad, initial)


def _initial_from_state(st: VehicleState):
    from uavguide.mission.schema import InitialState

    return InitialState(north_m=st.north_m, east_m=st.east_m, altitude_m=-st.down_m,
                        heading_deg=math.degrees(st.yaw_rad) % 360.0,
                        airspeed_m_s=st.airspeed_m_s if math.isfinite(st.airspeed_m_s) and st.airspeed_m_s > 0
                        else None)


def _step_all(law, rows: list[list[float]]):
    """Step ``law`` through ``rows`` (VehicleState field lists); returns the commands and the
    loop's wall time.  Nothing but the law runs inside the timed loop."""
    step = law.step
    states = [VehicleState(*r) for r in rows]
    out = [None] * len(states)
    t0 = time.perf_counter()
    for i, st in enumerate(states):
        try:
            out[i] = step(st).command
        except (UavguideError, ArithmeticError, ValueError):
            out[i] = None
    return out, time.perf_counter() - t0


def _cmd_arrays(cmds) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    roll = np.array([c.roll_rad if c is not None else np.nan for c in cmds], float)
    pitch = np.array([c.pitch_rad if c is not None else np.nan for c in cmds], float)
    fp = np.array([c.flight_path_rad if c is not None else np.nan for c in cmds], float)
    return roll, pitch, fp


def replay_uavguide_log(path: str | Path, *, run: str | None = None, mission=None,
                        law: str | None = None, gains: dict[str, Any] | None = None,
                        t_from_s: float | None = None, t_to_s: float | None = None) -> tuple[ReplayResult, Any]:
    """Regression replay of a uavguide MCAP log (see the module docstring); returns
    (result, mission).  ``law``/``gains`` replace the logged ones (then it is a comparison,
    not a regression).  Raises LogError for a log that cannot be replayed."""
    from uavguide.log.mcap_log import read_flight_log
    from uavguide.mission.loader import mission_from_data

    log = read_flight_log(path, recover=True)
    if not log.runs:
        raise LogError(f"{path}: the log has no run to replay")
    rec = log.run(run) if run is not None else log.runs[0]
    if mission is None:
        spec = log.meta.get("mission_spec")
        if not isinstance(spec, dict):
            raise LogError(f"{path}: the log does not hold its mission (meta.mission_spec): give --mission")
        mission = mission_from_data(spec, f"{path} (its mission)")
    mission = mission_with_law(mission, law, gains, f"{path} (--law)")
    st = rec.channels["state"]
    cmd = rec.channels["command"]
    n = min(len(st["t_s"]), len(cmd["t_s"]))
    if n == 0:
        raise LogError(f"{path}: run {rec.name!r} has no state rows to replay")
    rows = np.column_stack([np.asarray(st[f], float)[:n] for f in SAMPLE_FIELDS])
    # "uavguide fly" logs the state predicted for t_s + lead and the command at the cycle's t_s
    t = np.asarray(cmd["t_s"], float)[:n]
    keep = np.ones(n, bool)
    notes = []
    if rec.status not in ("completed", "path_complete", "degraded") and n > 1:
        keep[-1] = False            # the simulator's last row after an ending (no law step)
        notes.append(f"run ended {rec.status}: its last row (after the end, no law step) is not replayed")
    lo = -math.inf if t_from_s is None else t_from_s
    hi = math.inf if t_to_s is None else t_to_s
    pitch_offset = _pitch_offset(log.meta, rec.name)
    # the law is built as the flight built it: from the run's start (the whole log), then the
    # window is cut out of the replayed sequence (the law's state depends on what came before)
    initial = next(iter(mission.initial_states_map().values())) if rec.name not in \
        mission.initial_states_map() else mission.initial_states_map()[rec.name]
    law_obj = _law(mission, pitch_offset, initial)
    cmds, wall = _step_all(law_obj, rows[keep].tolist())
    r, p, fp = _cmd_arrays(cmds)
    window = (t[keep] >= lo) & (t[keep] <= hi)
    result = ReplayResult(
        "regression" if law is None and not gains else "open_loop", mission.guidance.law, t[keep][window],
        rows[keep][window], r[window], p[window], fp[window],
        np.asarray(cmd["roll_rad"], float)[:n][keep][window], np.asarray(cmd["pitch_rad"], float)[:n][keep][window],
        np.asarray(cmd["flight_path_rad"], float)[:n][keep][window], wall, notes)
    if not math.isfinite(pitch_offset):
        result.notes.append("the log has no pitch offset: the replayed pitch differs by the trim angle")
    return result, mission


def _pitch_offset(meta: dict, run: str) -> float:
    by_run = meta.get("pitch_offset_rad")
    if isinstance(by_run, dict) and isinstance(by_run.get(run), (int, float)):
        return float(by_run[run])
    link = meta.get("link")
    if isinstance(link, dict) and isinstance(link.get("pitch_offset_rad"), (int, float)):
        return float(link["pitch_offset_rad"])
    return 0.0


def _in_mission_frame(flight, mission):
    """The record with its positions in the mission's frame (NED about its home): itself when
    the origins agree, else moved through WGS-84 (pymap3d)."""
    o = flight.origin
    h = mission.home
    if o is None or (abs(o.lat_deg - h.lat_deg) < 1e-9 and abs(o.lon_deg - h.lon_deg) < 1e-9
                     and abs(o.alt_msl_m - h.alt_msl_m) < 1e-6):
        return flight
    from dataclasses import replace

    import pymap3d

    lat, lon, alt = pymap3d.ned2geodetic(flight.north_m, flight.east_m, flight.down_m,
                                         o.lat_deg, o.lon_deg, o.alt_msl_m)
    n, e, d = (np.asarray(v, float) for v in pymap3d.geodetic2ned(lat, lon, alt, h.lat_deg, h.lon_deg,
                                                                   h.alt_msl_m))
    return replace(flight, north_m=n, east_m=e, down_m=d)


def replay_open_loop(flight, mission, *, law: str | None = None, gains: dict[str, Any] | None = None,
                     t_from_s: float | None = None, t_to_s: float | None = None,
                     pitch_offset_rad: float = 0.0, lead_s: float = 0.0) -> tuple[ReplayResult, Any]:
    """Open-loop replay of a :class:`~uavguide.replay.record.RecordedFlight` (any format):
    see the module docstring.  ``lead_s``: each cycle's state is predicted this far ahead with
    the daemon's own propagation (:func:`uavguide.link.telemetry.propagate_state`: a constant
    turn, the climb rate moved by the pitch rate), as ``uavguide fly`` does for its link's
    round trip.  Returns (result, the mission flown)."""
    mission = mission_with_law(mission, law, gains, f"{flight.source.path} (--law)")
    rate = float(mission.guidance.rate_hz)
    lo = float(flight.t_s[0]) if t_from_s is None else max(float(t_from_s), float(flight.t_s[0]))
    hi = float(flight.t_s[-1]) if t_to_s is None else min(float(t_to_s), float(flight.t_s[-1]))
    if not hi > lo:
        raise LogError(f"{flight.source.path}: nothing to replay between {lo:.2f} and {hi:.2f} s "
                       f"(the log covers {flight.t_s[0]:.2f} to {flight.t_s[-1]:.2f} s)")
    t = lo + np.arange(int(math.floor((hi - lo) * rate)) + 1) / rate
    cols = _in_mission_frame(flight, mission).interpolate(t)
    rows = np.column_stack([cols[f] for f in SAMPLE_FIELDS])
    rows[:, 0] = t - lo                                  # the law's clock starts at the replay's start
    need = [SAMPLE_FIELDS.index(f) for f in ("north_m", "east_m", "down_m", "v_north_m_s", "v_east_m_s",
                                                "roll_rad", "pitch_rad", "yaw_rad")]
    ok = np.all(np.isfinite(rows[:, need]), axis=1)
    notes = []
    if (~ok).any():
        notes.append(f"{int((~ok).sum())} cycles in gaps of the log or without attitude were skipped")
    # fields a log may lack: rates 0 (no prediction from them), airspeed from the ground speed
    # and wind when missing, wind 0
    for f in ("roll_rate_rad_s", "pitch_rate_rad_s", "yaw_rate_rad_s", "wind_north_m_s", "wind_east_m_s",
              "wind_down_m_s", "v_down_m_s"):
        j = SAMPLE_FIELDS.index(f)
        rows[:, j] = np.where(np.isfinite(rows[:, j]), rows[:, j], 0.0)
    ja = SAMPLE_FIELDS.index("airspeed_m_s")
    air = np.hypot(rows[:, SAMPLE_FIELDS.index("v_north_m_s")] - rows[:, SAMPLE_FIELDS.index("wind_north_m_s")],
                   rows[:, SAMPLE_FIELDS.index("v_east_m_s")] - rows[:, SAMPLE_FIELDS.index("wind_east_m_s")])
    if not np.isfinite(rows[:, ja]).all():
        notes.append("airspeed not logged everywhere: ground speed minus wind used there")
    rows[:, ja] = np.where(np.isfinite(rows[:, ja]), rows[:, ja], air)
    rows, t = rows[ok], t[ok]
    if not len(t):
        raise LogError(f"{flight.source.path}: no cycle has a complete state to replay")
    if lead_s > 0.0:
        _propagate_rows(rows, float(lead_s))
        notes.append(f"states predicted {lead_s:g} s ahead, as the daemon predicts for its link")
    law_obj = _law(mission, pitch_offset_rad, _initial_from_state(VehicleState(*rows[0])))
    cmds, wall = _step_all(law_obj, rows.tolist())
    r, p, fp = _cmd_arrays(cmds)
    rec_roll, rec_pitch = flight.commands.at(t) if len(flight.commands) else (np.full(t.size, np.nan),) * 2
    result = ReplayResult("open_loop", mission.guidance.law, t, rows, r, p, fp, np.asarray(rec_roll, float),
                          np.asarray(rec_pitch, float), np.full(t.size, np.nan), wall, notes)
    if not len(flight.commands):
        result.notes.append("the log holds no commands to compare with")
    return result, mission


def _propagate_rows(rows: np.ndarray, lead_s: float) -> None:
    """Each row's state moved ``lead_s`` ahead in place (the daemon's propagation); its t_s too."""
    from uavguide.link.telemetry import propagate_state

    ix = {f: SAMPLE_FIELDS.index(f) for f in SAMPLE_FIELDS}
    pos = [ix[f] for f in ("north_m", "east_m", "down_m", "v_north_m_s", "v_east_m_s", "v_down_m_s")]
    att = [ix[f] for f in ("roll_rad", "pitch_rad", "yaw_rad", "roll_rate_rad_s", "pitch_rate_rad_s",
                           "yaw_rate_rad_s")]
    wind = [ix[f] for f in ("wind_north_m_s", "wind_east_m_s", "wind_down_m_s")]
    out = pos + [ix["roll_rad"], ix["pitch_rad"], ix["yaw_rad"]]
    for row in rows:
        row[out] = propagate_state(tuple(row[pos]), tuple(row[att]), tuple(row[wind]), lead_s, lead_s)
        row[0] += lead_s


def recorded_cross_track_m(result: ReplayResult, mission, law_obj=None) -> np.ndarray:
    """Cross-track error (m) of the recorded flight at each replayed cycle: the summary's metric
    (:mod:`uavguide.metrics`) on the law's inputs."""
    from uavguide.metrics import cross_track_3d, cross_track_m, is_3d

    st = result.states
    n, e, d = (st[:, SAMPLE_FIELDS.index(f)] for f in ("north_m", "east_m", "down_m"))
    spec = mission.path_spec()
    if is_3d(spec):
        from uavguide.guidance.base import law_geometry_ned

        if law_obj is None:
            law_obj = _law(mission, 0.0, next(iter(mission.initial_states_map().values())))
        return cross_track_3d(law_geometry_ned(law_obj) or [], n, e, d)[0]
    from uavguide.paths.spec import path_from_spec

    return cross_track_m(path_from_spec(spec), st[:, 0], n, e)


def refly(result: ReplayResult, mission, *, model: str, wind_ned_m_s=None, source: str = "the log"):
    """Fly ``mission`` closed loop in the simulator from the replay's first state, for as long
    as the replay, in ``wind_ned_m_s`` (default: the mean of the states' wind); returns the
    :class:`uavguide.sim.runner.FlightResult`."""
    from uavguide.mission.loader import mission_from_data
    from uavguide.sim.runner import SimOptions, fly_mission

    first = VehicleState(*result.states[0])
    data = mission.to_dict()
    data.pop("initial_states", None)
    init = _initial_from_state(first)
    data["initial_state"] = {k: v for k, v in init.model_dump().items() if v is not None}
    if wind_ned_m_s is None:
        w = result.states[:, [SAMPLE_FIELDS.index(f) for f in ("wind_north_m_s", "wind_east_m_s", "wind_down_m_s")]]
        w = w[np.all(np.isfinite(w), axis=1)]
        wind_ned_m_s = tuple(float(v) for v in np.mean(w, axis=0)) if len(w) else (0.0, 0.0, 0.0)
    duration = float(result.t_s[-1] - result.t_s[0])
    m = mission_from_data(data, f"{source} (re-fly)")
    return fly_mission(m, SimOptions(model=model, duration_s=duration, wind_ned_m_s=tuple(wind_ned_m_s))), \
        tuple(wind_ned_m_s)


def write_replay_outputs(result: ReplayResult, mission, out_dir: str | Path, *, source: dict[str, Any],
                         extra: dict[str, Any] | None = None) -> tuple[dict[str, Any], list[Path]]:
    """``replay.json``, ``replay.mcap`` (the law's inputs and both commands per cycle, run
    ``replay``) and ``replay_commands.png`` (recorded against replayed roll and pitch, and the
    recorded flight's cross-track error) in ``out_dir``; returns (replay.json's dict, paths)."""
    from uavguide.log.mcap_log import McapFlightWriter

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    xt = recorded_cross_track_m(result, mission)
    steady_after = mission.steady_after_for(float(result.t_s[-1] - result.t_s[0]))
    steady = (result.t_s - result.t_s[0]) >= steady_after
    fin = np.isfinite(xt)
    summary: dict[str, Any] = {
        **source, "kind": result.kind, "law": result.law, "mission": mission.name,
        "cycles": int(result.t_s.size), "t_from_s": float(result.t_s[0]), "t_to_s": float(result.t_s[-1]),
        **result.differences(),
        "recorded_cross_track_rms_m": float(np.sqrt(np.mean(xt[fin] ** 2))) if fin.any() else None,
        "recorded_steady_cross_track_rms_m": float(np.sqrt(np.mean(xt[fin & steady] ** 2)))
        if (fin & steady).any() else None,
        "steady_after_s": steady_after,
        "replay_loop_wall_s": result.loop_wall_s, "realtime_factor": result.realtime_factor,
        "notes": list(result.notes),
    }
    if extra:
        summary.update(extra)
    written = []
    with McapFlightWriter(out / "replay.mcap") as w:
        w.write_meta({"mission": mission.name, "law": result.law, "replay": summary,
                      "home": {"lat_deg": mission.home.lat_deg, "lon_deg": mission.home.lon_deg,
                               "alt_msl_m": mission.home.alt_msl_m}}, mission.path_spec())
        for i in range(result.t_s.size):
            t = float(result.t_s[i])
            w.write_row("replay", "state", dict(zip(SAMPLE_FIELDS, (float(v) for v in result.states[i]))))
            w.write_row("replay", "compare", {
                "t_s": t, "replayed_roll_rad": float(result.replayed_roll_rad[i]),
                "recorded_roll_rad": float(result.recorded_roll_rad[i]),
                "replayed_pitch_rad": float(result.replayed_pitch_rad[i]),
                "recorded_pitch_rad": float(result.recorded_pitch_rad[i]),
                "replayed_flight_path_rad": float(result.replayed_flight_path_rad[i]),
                "recorded_flight_path_rad": float(result.recorded_flight_path_rad[i]),
                "recorded_cross_track_m": float(xt[i])})
        w.write_status("replay", result.kind, float(result.t_s[-1]))
    written.append(out / "replay.mcap")
    written.append(_plot(result, xt, out / "replay_commands.png", summary))
    (out / "replay.json").write_text(json.dumps(summary, indent=2, default=str) + "\n")
    written.append(out / "replay.json")
    return summary, written


def _plot(result: ReplayResult, xt: np.ndarray, path: Path, summary: dict[str, Any]) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = result.t_s
    fig, ax = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    ax[0].plot(t, np.degrees(result.recorded_roll_rad), label="recorded", lw=1.6)
    ax[0].plot(t, np.degrees(result.replayed_roll_rad), "--", label=f"replayed ({result.law})", lw=1.0)
    ax[0].set_ylabel("roll command [deg]")
    ax[0].legend(loc="upper right")
    rec_fp = result.recorded_flight_path_rad
    if np.isfinite(rec_fp).any():
        ax[1].plot(t, np.degrees(rec_fp), label="recorded", lw=1.6)
        ax[1].plot(t, np.degrees(result.replayed_flight_path_rad), "--", label="replayed", lw=1.0)
        ax[1].set_ylabel("flight-path command [deg]")
    else:
        ax[1].plot(t, np.degrees(result.recorded_pitch_rad), label="recorded", lw=1.6)
        ax[1].plot(t, np.degrees(result.replayed_pitch_rad), "--", label="replayed", lw=1.0)
        ax[1].set_ylabel("pitch command [deg]")
    ax[1].legend(loc="upper right")
    ax[2].plot(t, xt, color="k", lw=1.0)
    ax[2].set_ylabel("recorded cross-track [m]")
    ax[2].set_xlabel("time [s]")
    d = summary.get("roll_cmd_diff_max_rad")
    fig.suptitle(f"{summary.get('log', '')}: {result.kind} replay, law {result.law}"
                 + (f"; roll difference max {math.degrees(d):.3g} deg" if d is not None else ""))
    for a in ax:
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def flight_log_of(flight, mission, *, rate_hz: float = 20.0):
    """A :class:`uavguide.log.record.FlightLog` of a recorded flight (any format), for the plots
    of ``uavguide plot``: the state resampled at ``rate_hz`` in the mission's frame, the log's
    commands (the setpoint in force; flight path and the rest NaN), diagnostics NaN (the log has
    no law's).  Cycles in a gap of the log are left out."""
    from uavguide.log.record import BOOL_FIELDS, COMMAND_FIELDS, DIAGNOSTIC_FIELDS, FlightLog, RunRecord

    t = float(flight.t_s[0]) + np.arange(int(math.floor(flight.duration_s * rate_hz)) + 1) / rate_hz
    cols = _in_mission_frame(flight, mission).interpolate(t)
    ok = np.isfinite(cols["north_m"]) & np.isfinite(cols["east_m"])
    t = t[ok]
    state = {f: np.asarray(cols[f], float)[ok] for f in SAMPLE_FIELDS}
    state["t_s"] = t - t[0]
    roll, pitch = flight.commands.at(t) if len(flight.commands) else (np.full(t.size, np.nan),) * 2
    command = {f: (np.zeros(t.size, bool) if f in BOOL_FIELDS else np.full(t.size, np.nan)) for f in COMMAND_FIELDS}
    command.update(t_s=state["t_s"], roll_rad=np.asarray(roll, float), pitch_rad=np.asarray(pitch, float))
    diag = {f: (np.zeros(t.size, bool) if f in BOOL_FIELDS else np.full(t.size, np.nan)) for f in DIAGNOSTIC_FIELDS}
    diag["t_s"] = state["t_s"]
    h = mission.home
    meta = {"mission": mission.name, "law": mission.guidance.law, "model": f"log:{flight.source.format}",
            "duration_s": float(state["t_s"][-1]), "steady_after_s": mission.steady_after_for(float(state["t_s"][-1])),
            "home": {"lat_deg": h.lat_deg, "lon_deg": h.lon_deg, "alt_msl_m": h.alt_msl_m},
            "source": str(flight.source.path)}
    log = FlightLog(meta=meta, path=mission.path_spec(),
                    runs=[RunRecord("main", {"state": state, "command": command, "diagnostics": diag})])
    if mission.path.type in ("primitives", "waypoints"):
        from uavguide.guidance.base import law_geometry_ned

        geometry = law_geometry_ned(_law(mission, 0.0, _initial_from_state(VehicleState(
            *(float(state[f][0]) for f in SAMPLE_FIELDS)))))
        if geometry:
            log.meta["geometry_ned_m"] = {"main": geometry}
    return log

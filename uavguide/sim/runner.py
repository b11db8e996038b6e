"""The simulation loop: fly a mission against a simulated aircraft, record every step.

Guidance runs at ``guidance.rate_hz``; the aircraft model is stepped
``physics_rate_hz / rate_hz`` times per guidance step with the command held.
The loop owns the clock: simulated time advances by exact integer steps
(t = k / rate_hz), wall-clock time is read only to measure cost.

Safety: a command that is not finite is never applied.  The previous command
(or wings level at the start) is held instead and the event is counted in
``RunResult.rejected_commands``.
"""

from __future__ import annotations

import gc
import itertools
import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable

import numpy as np

from uavguide.log.record import COMMAND_FIELDS, DIAGNOSTIC_FIELDS, STATE_FIELDS, BOOL_FIELDS, FlightLog, \
    RunRecord
from uavguide.errors import MissionError
from uavguide.guidance.base import law_geometry_ned
from uavguide.mission.checks import mission_warnings
from uavguide.laws import build_law, guidance_meta
from uavguide.sim.build import build_model
from uavguide.sim.model import FlightStatus
from uavguide.types import AttitudeCommand, VehicleState

if TYPE_CHECKING:
    from uavguide.mission.schema import InitialState
    from uavguide.mission.schema import Mission


@dataclass
class RunResult:
    record: RunRecord
    wall_s: float
    sim_s: float
    rejected_commands: int = 0
    geometry: list | None = None      # 3-D laws: per-primitive polylines [[n, e, d], ...]
    pitch_offset_rad: float | None = None   # the aircraft's trim angle of attack the law added

    @property
    def realtime_factor(self) -> float:
        return self.sim_s / self.wall_s if self.wall_s > 0 else float("inf")


@dataclass(frozen=True)
class SimOptions:
    model: str | None = None              # None: the mission's model
    duration_s: float | None = None       # None: the mission's duration
    wind_ned_m_s: tuple[float, float, float] | None = None
    seed: int | None = None
    turbulence: str | None = None          # None: the mission's; else none|light|moderate|severe


def rows_to_columns(rows: list[tuple], names: tuple[str, ...]) -> dict[str, np.ndarray]:
    """The recorded rows as one array per field: bool for BOOL_FIELDS, else float with None
    (a field a step did not have) as NaN.  The rows become one (steps, fields) float array in a
    single pass (``np.fromiter`` over the chained rows: the same doubles, -0.0 and NaN kept, and
    bools as 0.0 / 1.0, cast back); a channel with a None somewhere goes through ``np.array``,
    which makes None NaN itself.  About 2x faster than a transposition and an array per field,
    for a 120 s flight's 7200 rows of the state's 17 fields."""
    k = len(names)
    if not rows:
        return {n: np.zeros(0, dtype=bool if n in BOOL_FIELDS else float) for n in names}
    try:
        table = np.fromiter(itertools.chain.from_iterable(rows), float, count=len(rows) * k).reshape(len(rows), k)
    except TypeError:                      # a None in the rows
        table = np.array(rows, dtype=float).reshape(len(rows), k)
    return {n: table[:, i].astype(bool) if n in BOOL_FIELDS else table[:, i].copy() for i, n in enumerate(names)}


def _noisy(state: VehicleState, rng: np.random.Generator, pos_m: float, vel_m_s: float,
           heading_rad: float) -> VehicleState:
    dp = rng.normal(0.0, pos_m, 3) if pos_m > 0 else (0.0, 0.0, 0.0)
    dv = rng.normal(0.0, vel_m_s, 3) if vel_m_s > 0 else (0.0, 0.0, 0.0)
    dh = float(rng.normal(0.0, heading_rad)) if heading_rad > 0 else 0.0
    return state._replace(
        north_m=state.north_m + float(dp[0]), east_m=state.east_m + float(dp[1]),
        down_m=state.down_m + float(dp[2]), v_north_m_s=state.v_north_m_s + float(dv[0]),
        v_east_m_s=state.v_east_m_s + float(dv[1]), v_down_m_s=state.v_down_m_s + float(dv[2]),
        yaw_rad=state.yaw_rad + dh)


def fly_run(mission: Mission, run_name: str, initial: InitialState, *, model: str, duration_s: float,
            seed: int, run_index: int = 0,
            progress: Callable[[int], None] | None = None, log_sink=None) -> RunResult:
    """Fly one initial state in the mission's wind; returns the record and its cost.

    ``log_sink`` (optional, e.g. :class:`uavguide.log.mcap_log.LiveFlightLog`) receives the
    flight as it is flown: ``begin_run(run_name, {channel: fields}, geometry_ned_m=...)`` (the
    3-D law's path polylines, drawn in the log; None for a 2-D law), ``add_step(rows)`` per
    recorded step (one tuple per channel, in that order) and ``end_run(status, t_s)``.  It
    gets the same immutable row tuples the record keeps; the record does not depend on it."""
    aircraft = build_model(mission, initial, model, seed=(seed * 1009 + run_index) % 2147483647)
    law = build_law(mission, aircraft.pitch_offset_rad, initial)
    rate = mission.guidance.rate_hz
    sub = mission.model_steps_per_guidance(model)
    if abs(sub * rate - (mission.sim.fdm_rate_hz if model == "jsbsim" else mission.sim.physics_rate_hz)) > 1e-6:
        field = "sim.fdm_rate_hz" if model == "jsbsim" else "sim.physics_rate_hz"
        # bad input for this model (the loader checks the mission's own model): exit 2
        raise MissionError(mission.name, [f"mission {mission.name}: {field}: must be an integer multiple of "
                                          f"guidance.rate_hz ({rate:g} Hz) to fly on the {model} model"])
    dt_phys = 1.0 / (rate * sub)
    n_steps = int(round(duration_s * rate))
    nz = mission.noise
    noisy = nz.position_m > 0 or nz.velocity_m_s > 0 or nz.heading_deg > 0
    rng = np.random.default_rng([seed, run_index])
    heading_noise_rad = math.radians(nz.heading_deg)

    states: list[tuple] = []
    commands: list[tuple] = []
    diags: list[tuple] = []
    # extra channels: the aircraft's (surfaces, air data) and the law's (active primitive, w)
    sources = [src for src in (aircraft, law) if src.extra_channels]
    extras: dict[str, list[tuple]] = {name: [] for src in sources for name in src.extra_channels}
    extra_rows = list(extras.values())
    add_step = None
    if log_sink is not None:
        layout = {"state": STATE_FIELDS, "command": COMMAND_FIELDS, "diagnostics": DIAGNOSTIC_FIELDS}
        for src in sources:
            for name, fields_ in src.extra_channels.items():
                layout[name] = ("t_s",) + tuple(fields_)
        # the path the law flies (3-D laws; None: the 2-D spec's curve), drawn in the log
        log_sink.begin_run(run_name, layout, geometry_ned_m=law_geometry_ned(law))
        add_step = log_sink.add_step

    def record(st, cmd, out, step_us):
        states.append(st)
        commands.append(cmd)
        t = st.t_s
        diags.append((t, *out.diagnostics, step_us))
        for src in sources:
            for name, vals in src.extra_values().items():
                extras[name].append((t, *vals))
        if add_step is not None:
            add_step((st, cmd, diags[-1], *[rows[-1] for rows in extra_rows]))

    last_cmd = None
    rejected = 0
    status = FlightStatus.COMPLETED
    perf = time.perf_counter_ns
    step = law.step
    t_start = perf()
    chunk = max(1, n_steps // 100)
    # the loop keeps every row it records (about five tuples a step, no reference cycles), which
    # makes the cyclic garbage collector scan the growing record again and again: it is paused
    # while the aircraft flies (measured: a 120 s JSBSim flight about 8 % faster) and restored after
    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        for k in range(n_steps + 1):
            # exact step clock: t = k / rate (no float drift from repeated additions)
            aircraft.t_s = k / rate
            truth = aircraft.state()
            seen = _noisy(truth, rng, nz.position_m, vel_m_s=nz.velocity_m_s,
                          heading_rad=heading_noise_rad) if noisy else truth
            t0 = perf()
            out = step(seen)
            t1 = perf()
            cmd = out.command
            if not cmd.is_finite():
                rejected += 1
                cmd = last_cmd if last_cmd is not None else AttitudeCommand(
                    truth.t_s, 0.0, 0.0, 0.0, None, truth.airspeed_m_s, 0.0)
            last_cmd = cmd
            record(truth, cmd, out, (t1 - t0) / 1000.0)
            if law.finished:                           # an open 3-D path flown to its end
                status = FlightStatus.PATH_COMPLETE
                break
            if k == n_steps:
                break
            for _ in range(sub):
                aircraft.step(cmd, dt_phys)
            if aircraft.status is not None:
                status = aircraft.status
                aircraft.t_s = (k + 1) / rate
                record(aircraft.state(), cmd, out, float("nan"))
                break
            if progress is not None and k % chunk == 0:
                progress(k)
    except KeyboardInterrupt:              # Ctrl-C or SIGTERM: keep what was flown
        status = FlightStatus.STOPPED
        # the interrupt may land between two appends of one record: keep whole steps only
        n = min([len(states), len(commands), len(diags)] + [len(v) for v in extras.values()])
        for rows in (states, commands, diags, *extras.values()):
            del rows[n:]
        if n == 0:
            raise
    finally:
        if gc_was_enabled:
            gc.enable()
    wall_s = (perf() - t_start) / 1e9
    channels = {
        "state": rows_to_columns(states, STATE_FIELDS),
        "command": rows_to_columns(commands, COMMAND_FIELDS),
        "diagnostics": rows_to_columns(diags, DIAGNOSTIC_FIELDS),
    }
    for src in sources:
        for name, fields_ in src.extra_channels.items():
            channels[name] = rows_to_columns(extras[name], ("t_s",) + tuple(fields_))
    sim_s = float(channels["state"]["t_s"][-1])
    if log_sink is not None:
        log_sink.end_run(status.value, sim_s)
    result = RunResult(RunRecord(run_name, channels, status.value), wall_s, sim_s, rejected)
    result.geometry = law_geometry_ned(law)      # 3-D laws: the flown path, for metrics and plots
    result.pitch_offset_rad = float(aircraft.pitch_offset_rad)
    return result


@dataclass
class FlightResult:
    log: FlightLog
    results: list[RunResult] = field(default_factory=list)


def flight_meta(mission: Mission, model: str, duration_s: float, seed: int) -> dict[str, Any]:
    """The FlightLog meta of a flight of ``mission`` (``fly_mission``'s, and the batch's:
    uavguide/sim/batch.py): the mission, law, model, rates, duration, seed, mean wind, steady
    window, home, limits, the law's gains, the mission itself, its load-time warnings and the
    log's time base (the wall-clock UTC the flight started at)."""
    from uavguide import __version__
    from uavguide.log.mcap_log import start_meta

    return {
        "mission": mission.name, "law": mission.guidance.law, "model": model,
        "uavguide_version": __version__, "guidance_rate_hz": mission.guidance.rate_hz,
        "physics_rate_hz": mission.sim.physics_rate_hz, "duration_s": duration_s, "seed": seed,
        "wind_ned_m_s": list(mission.wind.ned_m_s), "steady_after_s": mission.steady_after_for(duration_s),
        "home": {"lat_deg": mission.home.lat_deg, "lon_deg": mission.home.lon_deg,
                 "alt_msl_m": mission.home.alt_msl_m},
        "limits": {"roll_limit_rad": mission.airframe.roll_limit_rad,
                   "flight_path_limit_rad": mission.airframe.flight_path_limit_rad},
        "guidance": guidance_meta(mission),        # the law's model: every gain, defaults filled in
        "mission_spec": mission.to_dict(),
        # load-time warnings (summary.json adds those the flight earns)
        "warnings": [w._asdict() for w in mission_warnings(mission)],
        # the log's time base: the wall-clock UTC the flight started at (start_unix_ns, start_utc)
        **start_meta(time.time_ns()),
    }


def fly_mission(mission: Mission, opts: SimOptions = SimOptions(), progress_factory=None,
                log_sink=None) -> FlightResult:
    """Fly every initial state of the mission; returns the FlightLog and per-run costs.

    ``log_sink`` (optional) gets ``begin(meta, path_spec)`` before the first run, then the
    runs as :func:`fly_run` feeds it (a live log for a flight that may be killed)."""
    model = opts.model or mission.model
    duration = opts.duration_s if opts.duration_s is not None else mission.sim.duration_s
    if opts.wind_ned_m_s is not None:           # --wind replaces the mission's mean wind
        wn, we, wd = (float(v) for v in opts.wind_ned_m_s)
        mission = mission.model_copy(update={"wind": mission.wind.model_copy(
            update={"north_m_s": wn, "east_m_s": we, "down_m_s": wd})})
    seed = opts.seed if opts.seed is not None else mission.sim.seed
    if opts.turbulence is not None:
        turb = mission.wind.turbulence.model_copy(update=(
            {"type": "none"} if opts.turbulence == "none" else
            {"type": mission.wind.turbulence.type if mission.wind.turbulence.type != "none" else "milspec",
             "intensity": opts.turbulence, "windspeed_at_20ft_m_s": None}))
        mission = mission.model_copy(update={"wind": mission.wind.model_copy(update={"turbulence": turb})})
    meta = flight_meta(mission, model, duration, seed)
    flight = FlightLog(meta=meta, path=mission.path_spec())
    result = FlightResult(flight)
    if log_sink is not None:
        log_sink.begin(meta, flight.path)
    for i, (name, init) in enumerate(mission.initial_states_map().items()):
        cb = progress_factory(name, int(round(duration * mission.guidance.rate_hz))) if progress_factory else None
        r = fly_run(mission, name, init, model=model, duration_s=duration, seed=seed,
                    run_index=i, progress=cb, log_sink=log_sink)
        flight.runs.append(r.record)
        result.results.append(r)
        if r.geometry is not None:
            flight.meta.setdefault("geometry_ned_m", {})[name] = r.geometry
        # how the run's law was built (uavguide replay rebuilds it: uavguide/replay/run.py)
        flight.meta.setdefault("pitch_offset_rad", {})[name] = r.pitch_offset_rad
        if r.record.status == FlightStatus.STOPPED.value:    # interrupted: fly no more runs
            break
    return result

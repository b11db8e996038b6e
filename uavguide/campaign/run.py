"""The campaign engine: flights in chunks on a Dask cluster, one Parquet row per flight.

* Cluster: by default a ``LocalCluster`` of worker processes (one thread each, one per core,
  loopback only, no dashboard) that the command starts and stops; ``scheduler=ADDRESS``
  submits to an existing Dask scheduler instead (``dask scheduler`` and ``dask worker
  tcp://HOST:8786`` on the machines, or dask-jobqueue / Kubernetes), whose workers need
  uavguide installed: they validate and build each flight's mission from its mapping themselves,
  and load the aircraft from package data or the path the mission gives.
* Chunks: consecutive flights of one (mission, law entry, model) group, at most
  :data:`CHUNK_BATCH` flights on the kinematic models and :data:`CHUNK_SINGLE` on JSBSim,
  cut by the plan's order only, never by the number of workers, and every flight's figures
  depend on its own mission mapping only: the same campaign gives the same rows on 1 worker,
  on N workers or on a cluster.  A chunk's reduced-order flights go through the batched kernel
  (``uavguide.sim.batch.fly_batch``) when it supports them, the others one at a time through
  ``fly_mission``.
* Failures: a flight that raises is a row of status ``error`` with the error text; a chunk
  whose worker died is flown again one flight per task, and a flight that still kills its
  worker is a row of status ``crashed``.  The campaign goes on either way.
* Results: rows are written as they arrive to ``OUT/parts/part-NNNNNN.parquet`` (each written
  under a temporary name, then renamed: a part is whole or absent), at least every
  :data:`FLUSH_EVERY_S` seconds, and consolidated into ``OUT/results.parquet`` (again through a
  rename) at the end, on Ctrl-C or SIGTERM too.  ``resume=True`` reads what is there and flies
  only the flights that have no row (a ``crashed`` row is flown again and replaced).
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from uavguide.campaign.plan import CONDITION_COLUMNS, Flight, Plan

if TYPE_CHECKING:
    from uavguide.mission.schema import Mission

__all__ = [
    "CHUNK_BATCH",
    "CHUNK_SINGLE",
    "FINISHED_OK",
    "ID_COLUMNS",
    "CampaignRun",
    "consolidate",
    "read_results",
    "run_campaign",
    "run_chunk",
]

#: flights per task on the kinematic models (the batch kernel flies a chunk at once: its cost per step hardly
#: grows with the number of aircraft, measured 12.1 s for 64 flights and 13.7 s for 256) and on JSBSim
CHUNK_BATCH = 512
CHUNK_SINGLE = 1
#: the driver writes a part file at least this often while rows arrive (s), and every PART_ROWS rows
FLUSH_EVERY_S = 2.0
PART_ROWS = 256
ID_COLUMNS = ("flight_index", "flight_id", "mission", "law", "label", "model", "sample")
#: the statuses of a flight that flew as asked (``summary.json`` ``status``)
FINISHED_OK = ("completed", "path_complete")
#: figure columns that change from run to run of the same flight (left out of determinism checks)
TIMING_COLUMNS = ("realtime_factor", "guidance_step_us_p50", "guidance_step_us_p99", "wall_s")
KEEP_MODES = ("sample", "failures", "all")
#: the driver's wait for any task to end (s), and for a finished task's rows (a lost result is recomputed
#: by Dask; past this the chunk goes down the crash path: flown again one flight per task)
WAIT_S = 1.0
RESULT_TIMEOUT_S = 60.0
#: a cluster with no worker this long (s) while flights wait: started again (local) or given up (--scheduler)
NO_WORKER_S = 20.0


def _worker_count(client) -> int:
    """Workers the scheduler knows now (-1: it could not be asked, which counts as some)."""
    try:
        return len(client.scheduler_info().get("workers", {}))
    except Exception:  # noqa: BLE001 - a scheduler that does not answer now: ask again later
        return -1


# ------------------------------------------------------------------ on the worker


def _flat(figures: dict[str, Any]) -> dict[str, Any]:
    """A run's figures as flat columns: ``felt_wind_ned_m_s`` -> ``felt_wind_{north,east,down}_m_s``."""
    out: dict[str, Any] = {}
    for k, v in figures.items():
        if k in ("runs", "warnings", "status", "duration_s"):
            continue
        if isinstance(v, (list, tuple)):
            if k == "felt_wind_ned_m_s" and len(v) == 3:
                for axis, x in zip(("north", "east", "down"), v):
                    out[f"felt_wind_{axis}_m_s"] = None if x is None else float(x)
            continue
        if isinstance(v, bool) or v is None or isinstance(v, str):
            out[k] = v
        elif isinstance(v, int):
            out[k] = int(v)
        else:
            out[k] = float(v)
    return out


def _row(flight: dict[str, Any], status: str | None, error: str | None, figures: dict[str, Any] | None,
         wall_s: float, warnings: str | None = None) -> dict[str, Any]:
    row = {k: flight[k] for k in ID_COLUMNS}
    row.update(flight["conditions"])
    row["status"] = status
    row["error"] = error
    row["warnings"] = warnings
    if figures is not None:
        row["flown_s"] = figures.get("duration_s")
        row.update(_flat(figures))
    row["wall_s"] = float(wall_s)
    return row


def _error_text(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    text = f"{type(exc).__name__}: {text}"
    return text if len(text) <= 500 else text[:497] + "..."


def _warnings(mission: Mission, figures: dict[str, Any]) -> str:
    from uavguide.mission.checks import mission_warnings
    from uavguide.summary import run_warnings

    codes = [w.code for w in mission_warnings(mission)]
    codes += [w["code"] for w in run_warnings("main", figures, mission.steady_after_for())]
    return ",".join(dict.fromkeys(codes))


def _keep(mode: str | None, flight: dict[str, Any], failed: bool) -> bool:
    if mode is None:
        return False
    if mode == "all" or failed:
        return True
    return mode == "sample" and flight["sample"] == 0


def flight_dir_name(flight_id: str) -> str:
    """A flight id as a folder name (``m-line_wind__law-gvf__model-reduced__i-17``)."""
    return flight_id.replace("|", "__").replace("=", "-")


def _fly_single(mission: Mission):
    """One flight on the single-aircraft loop: (FlightResult, the run's figures)."""
    from uavguide.sim.runner import SimOptions, fly_mission
    from uavguide.summary import flight_summary

    result = fly_mission(mission, SimOptions())
    summary = flight_summary(result)
    figures = dict(next(iter(summary["runs"].values())))
    figures["rejected_commands"] = int(summary["rejected_commands"])
    return result, figures


def _write_kept(result, flight: dict[str, Any], logs_dir: str) -> None:
    """flight.mcap, summary.json and the plots of a kept flight (``--keep-logs``)."""
    from uavguide.log.mcap_log import write_flight_log
    from uavguide.outputs import write_flight_outputs

    out = Path(logs_dir) / flight_dir_name(flight["flight_id"])
    out.mkdir(parents=True, exist_ok=True)
    write_flight_log(result.log, out / "flight.mcap.tmp")
    os.replace(out / "flight.mcap.tmp", out / "flight.mcap")
    write_flight_outputs(result, out, extra={"flight_id": flight["flight_id"]})


#: the folder of OUT that holds the track of every sample-0 flight (for the report's figure)
TRACKS_DIR = "tracks"
#: a row's key for that track on its way from the worker (never a Parquet column)
TRACK_KEY = "_track"


def track_of(log) -> dict[str, Any]:
    """The first run's ground track of a flight's log (``north_m``, ``east_m``, m) with what the
    report draws beside it: the path spec and, for a 3-D law, the flown path's polylines (NED, m)."""
    run = log.runs[0]
    st = run.channels["state"]
    return {"north_m": st["north_m"], "east_m": st["east_m"], "path": log.path,
            "geometry_ned_m": (log.meta.get("geometry_ned_m") or {}).get(run.name)}


def write_track(out: str | Path, flight_id: str, track: dict[str, Any]) -> Path:
    """``OUT/tracks/<flight>.npz`` (written under a temporary name, then renamed)."""
    import numpy as np

    d = Path(out) / TRACKS_DIR
    d.mkdir(exist_ok=True)
    dest = d / f"{flight_dir_name(flight_id)}.npz"
    tmp = dest.with_name(dest.name + ".tmp")
    meta = json.dumps({"path": track["path"], "geometry_ned_m": track["geometry_ned_m"]})
    with open(tmp, "wb") as fh:
        np.savez_compressed(fh, north_m=np.asarray(track["north_m"], float),
                            east_m=np.asarray(track["east_m"], float), meta=np.array(meta))
    os.replace(tmp, dest)
    return dest


def read_track(out: str | Path, flight_id: str) -> dict[str, Any] | None:
    """The track :func:`write_track` wrote for a flight, or None if there is none."""
    import numpy as np

    p = Path(out) / TRACKS_DIR / f"{flight_dir_name(flight_id)}.npz"
    if not p.is_file():
        return None
    with np.load(p) as z:
        meta = json.loads(str(z["meta"]))
        return {"north_m": z["north_m"], "east_m": z["east_m"], **meta}


def _batch_module():
    try:
        from uavguide.sim import batch
    except ImportError:          # the batched kernel is optional: the single loop flies everything
        return None
    if not (hasattr(batch, "fly_batch") and hasattr(batch, "batch_supported")):
        return None
    return batch


#: for the tests only (tests/reports/test_campaign.py): a chunk holding this sample index kills its
#: worker process, as a crash inside a flight would.  The workers inherit it from the
#: environment of the process that starts the local cluster; unset, it does nothing
CRASH_SAMPLE_ENV = "UAVGUIDE_TEST_CRASH_SAMPLE"


def run_chunk(flights: list[dict[str, Any]], keep_mode: str | None = None,
              logs_dir: str | None = None) -> list[dict[str, Any]]:
    """Fly one chunk on a worker; returns one row per flight, in the chunk's order.

    ``flights``: plain mappings (``flight_index``, ``flight_id``, ..., ``mission_data``,
    ``conditions``); the worker validates each mission itself.  Nothing here raises for a
    flight: a flight that fails is a row of status ``error``."""
    crash = os.environ.get(CRASH_SAMPLE_ENV)
    if crash is not None and any(str(f["sample"]) == crash for f in flights):
        os._exit(3)
    from uavguide.mission.loader import mission_from_data

    rows: list[dict[str, Any] | None] = [None] * len(flights)
    missions: list[Any] = [None] * len(flights)
    for k, f in enumerate(flights):
        t0 = time.perf_counter()
        try:
            missions[k] = mission_from_data(f["mission_data"], f["flight_id"])
        except Exception as exc:                    # noqa: BLE001 - a mission that does not validate: this flight only
            rows[k] = _row(f, "error", _error_text(exc), None, time.perf_counter() - t0)
    batch = _batch_module()
    batched: list[int] = []
    if batch is not None:
        for k, m in enumerate(missions):
            if m is None or flights[k]["model"] != "reduced":
                continue
            try:
                if batch.batch_supported(m, "reduced") is None:
                    batched.append(k)
            except Exception:                        # noqa: BLE001,S110 - the single loop flies it
                pass
    if batched:
        keep = {j for j, k in enumerate(batched) if _keep(keep_mode, flights[k], failed=False)} \
            if logs_dir else set()
        track = {j for j, k in enumerate(batched) if flights[k]["sample"] == 0}      # their tracks only
        t0 = time.perf_counter()
        try:
            out = batch.fly_batch([missions[k] for k in batched], model="reduced", keep=keep or None,
                                  track=track or None)
        except Exception:                            # noqa: BLE001 - not the flights' failure: fly them singly
            out = None
        if out is not None:
            wall = (time.perf_counter() - t0) / len(batched)          # amortised over the batch
            for j, k in enumerate(batched):
                figs = dict(out[j].figures)
                failed = figs.get("status") not in FINISHED_OK
                row = rows[k] = _row(flights[k], figs.get("status"), None, figs, wall, _warnings(missions[k], figs))
                if out[j].track is not None:
                    north_m, east_m = out[j].track
                    row[TRACK_KEY] = {"north_m": north_m, "east_m": east_m, "path": missions[k].path_spec(),
                                      "geometry_ned_m": None}            # (the batch flies 2-D paths only)
                if logs_dir and _keep(keep_mode, flights[k], failed):
                    res = out[j].result
                    try:
                        if res is None:                  # a failure the batch flew: fly it again to keep it
                            res, _ = _fly_single(missions[k])
                        _write_kept(res, flights[k], logs_dir)
                    except Exception as exc:  # noqa: BLE001
                        row["error"] = f"keeping the log failed: {_error_text(exc)}"
    for k, f in enumerate(flights):
        if rows[k] is not None:
            continue
        t0 = time.perf_counter()
        try:
            result, figs = _fly_single(missions[k])
        except Exception as exc:  # noqa: BLE001
            rows[k] = _row(f, "error", _error_text(exc), None, time.perf_counter() - t0)
            continue
        wall = time.perf_counter() - t0
        row = rows[k] = _row(f, figs["status"], None, figs, wall, _warnings(missions[k], figs))
        if f["sample"] == 0:
            row[TRACK_KEY] = track_of(result.log)
        if logs_dir and _keep(keep_mode, f, figs["status"] not in FINISHED_OK):
            try:
                _write_kept(result, f, logs_dir)
            except Exception as exc:  # noqa: BLE001
                row["error"] = f"keeping the log failed: {_error_text(exc)}"
    return rows  # type: ignore[return-value]


# ------------------------------------------------------------------- Parquet


def _table(rows: list[dict[str, Any]]):
    """A pyarrow table of rows whose keys may differ (the union of columns, None where absent)."""
    import pyarrow as pa

    cols: dict[str, None] = {}
    for r in rows:
        for k in r:
            cols.setdefault(k, None)
    return pa.table({c: pa.array([r.get(c) for r in rows]) for c in cols})


def _write_atomic(table, dest: Path) -> None:
    import pyarrow.parquet as pq

    tmp = dest.with_name(dest.name + ".tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, dest)


def _parts(out: Path) -> list[Path]:
    return sorted((out / "parts").glob("part-*.parquet")) if (out / "parts").is_dir() else []


def read_results(out: str | Path) -> list[dict[str, Any]]:
    """Every row in ``out`` (results.parquet and the part files not yet consolidated), one per
    flight id: a ``crashed`` row gives way to any other, else the first written wins.  Sorted
    by the plan's order."""
    import pyarrow.parquet as pq

    out = Path(out)
    files = ([out / "results.parquet"] if (out / "results.parquet").is_file() else []) + _parts(out)
    best: dict[str, dict[str, Any]] = {}
    for f in files:
        for r in pq.read_table(f).to_pylist():
            old = best.get(r["flight_id"])
            if old is None or (old["status"] == "crashed" and r["status"] != "crashed"):
                best[r["flight_id"]] = r
    return sorted(best.values(), key=lambda r: r["flight_index"])


def consolidate(out: str | Path) -> int:
    """Merge the part files into ``out/results.parquet`` (written whole, then renamed; the parts
    are removed after).  Returns the number of rows."""
    import pyarrow as pa

    out = Path(out)
    parts = _parts(out)
    rows = read_results(out)
    if parts or not (out / "results.parquet").is_file():
        table = _table(rows) if rows else pa.table({c: pa.array([], pa.string()) for c in ID_COLUMNS})
        _write_atomic(table, out / "results.parquet")
        for p in parts:
            p.unlink(missing_ok=True)
    return len(rows)


class _PartWriter:
    """Rows -> part files, flushed by size or age (and always at the end)."""

    def __init__(self, out: Path):
        self.dir = out / "parts"
        self.dir.mkdir(parents=True, exist_ok=True)
        existing = [int(p.stem.split("-")[1]) for p in _parts(out)]
        self.n = max(existing, default=-1) + 1
        self.rows: list[dict[str, Any]] = []
        self.last = time.monotonic()

    def add(self, rows: Iterable[dict[str, Any]]) -> None:
        self.rows.extend(rows)
        if len(self.rows) >= PART_ROWS or time.monotonic() - self.last >= FLUSH_EVERY_S:
            self.flush()

    def flush(self) -> None:
        if self.rows:
            _write_atomic(_table(self.rows), self.dir / f"part-{self.n:06d}.parquet")
            self.n += 1
            self.rows = []
        self.last = time.monotonic()


# --------------------------------------------------------------------- driver


@dataclass
class CampaignRun:
    """What :func:`run_campaign` did: rows written this time, skipped as done, and whether it was
    interrupted."""

    flown: int
    already_done: int
    interrupted: bool
    total: int


def _flight_payload(f: Flight) -> dict[str, Any]:
    return {"flight_index": f.index, "flight_id": f.flight_id, "mission": f.mission, "law": f.law,
            "label": f.label, "model": f.model, "sample": f.sample, "mission_data": f.mission_data,
            "conditions": f.conditions}


def chunks(flights: list[Flight]) -> list[list[Flight]]:
    """The plan's flights cut into tasks by order only: runs of one (mission, label, model) group,
    at most CHUNK_BATCH (kinematic models) or CHUNK_SINGLE (JSBSim) flights each."""
    out: list[list[Flight]] = []
    for f in flights:
        size = CHUNK_SINGLE if f.model == "jsbsim" else CHUNK_BATCH
        last = out[-1] if out else None
        if last and len(last) < size and (last[0].mission, last[0].label, last[0].model) == \
                (f.mission, f.label, f.model):
            last.append(f)
        else:
            out.append([f])
    return out


def write_plan_info(plan: Plan, out: Path) -> None:
    """``out/plan.json``: what the report needs besides the rows (the campaign's name, seed and
    size, the skipped pairs, and the missions of sample 0, which it may fly again for the tracks)."""
    c = plan.campaign
    info = {"name": c.name, "description": c.description, "seed": c.seed, "runs": c.runs,
            "total": len(plan.flights), "source": plan.source, "skipped": plan.skipped_lines(),
            "labels": [e.name for e in c.laws],
            "sample0_missions": {f.flight_id: f.mission_data for f in plan.flights if f.sample == 0}}
    tmp = out / "plan.json.tmp"
    tmp.write_text(json.dumps(info, indent=1))
    os.replace(tmp, out / "plan.json")


def _task_error(result: Any) -> BaseException:
    """The exception of a failed task from what ``as_completed(raise_errors=False)`` gave:
    an exception, or an ``(type, exception, traceback)`` triple."""
    if isinstance(result, BaseException):
        return result
    if isinstance(result, tuple):
        for item in result:
            if isinstance(item, BaseException):
                return item
    return RuntimeError(f"the task failed ({result!r:.200})")


def _crashed_rows(flights: list[dict[str, Any]], exc: BaseException) -> list[dict[str, Any]]:
    return [_row(f, "crashed", f"the worker flying it died: {_error_text(exc)}", None, 0.0) for f in flights]


#: the Dask settings of a campaign.  Scheduler: one task per single-threaded worker at a time (a
#: worker that dies takes no queued innocent task with it: Dask counts a death against every task
#: the worker held) and a task that killed its worker is not tried again.  Workers (the local
#: cluster's; a --scheduler cluster's workers keep their own settings): no statistical profiler
#: (it samples the flying thread's stack every 10 ms for a dashboard the command never shows:
#: measured 7 % of a JSBSim flight's time) and the event loop's blocked-loop check every 0.5 s
#: instead of every 20 ms
DASK_CONFIG = {"distributed.scheduler.worker-saturation": 1.0,
               "distributed.scheduler.allowed-failures": 1,
               "distributed.worker.profile.enabled": False,
               "distributed.admin.tick.interval": "500ms"}


def _local_cluster(n: int):
    """(cluster, client): a LocalCluster of ``n`` single-threaded worker processes on 127.0.0.1,
    no dashboard, with :data:`DASK_CONFIG` (the nannies hand it to their workers)."""
    import dask
    from dask.distributed import Client, LocalCluster

    with dask.config.set(DASK_CONFIG):
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                               host="127.0.0.1")
        return cluster, Client(cluster)


def run_campaign(plan: Plan, out: str | Path, *, scheduler: str | None = None, workers: int | None = None,
                 resume: bool = False, keep_logs: str | None = None, progress: bool = False,
                 say: Callable[[str], None] | None = None) -> CampaignRun:
    """Fly the plan's flights that ``out`` holds no row for; see the module docstring.

    Ctrl-C (KeyboardInterrupt) stops it: the rows of the finished flights are consolidated,
    the cluster it started is stopped, and the result says ``interrupted``."""
    from dask.distributed import Client, wait

    say = say or (lambda line: print(line, file=sys.stderr))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    done = {r["flight_id"] for r in read_results(out) if r["status"] != "crashed"} if resume else set()
    todo = [f for f in plan.flights if f.flight_id not in done]
    already = len(plan.flights) - len(todo)
    write_plan_info(plan, out)
    writer = _PartWriter(out)
    logs_dir = str((out / "flights").resolve()) if keep_logs else None
    cluster = client = bar = None
    flown = 0
    interrupted = False
    try:
        if todo:
            # (a scheduler's own settings are its processes'; the local cluster takes DASK_CONFIG)
            n = workers or os.cpu_count() or 1
            if scheduler:
                client = Client(scheduler, timeout="30s")
            else:
                cluster, client = _local_cluster(n)
            if progress:
                from tqdm import tqdm

                bar = tqdm(total=len(plan.flights), initial=already, desc=f"campaign {plan.campaign.name}",
                           unit="flight", file=sys.stderr, mininterval=0.5, smoothing=0.1)
            # a plain wait loop rather than as_completed: a worker that dies while it holds a finished
            # task's result makes Dask recompute that task, and a gather that waits for it must not
            # wait for ever (RESULT_TIMEOUT_S), so every failure ends in the crash path below
            pending: dict[Any, list[dict[str, Any]]] = {}

            def submit(payload: list[dict[str, Any]]) -> None:
                assert client is not None           # the cluster's client (a new one if it was started again)
                pending[client.submit(run_chunk, payload, keep_logs, logs_dir, pure=False)] = payload

            def add_rows(rows: list[dict[str, Any]]) -> None:
                """Rows of finished (or crashed) flights: sample 0's track filed apart (OUT/tracks),
                the rows to the part files, the count and the bar."""
                nonlocal flown
                for r in rows:
                    track = r.pop(TRACK_KEY, None)
                    if track is not None:
                        try:
                            write_track(out, r["flight_id"], track)
                        except OSError as err:    # the figure loses a track; the row is kept
                            say(f"warning: track of {r['flight_id']}: {err}")
                writer.add(rows)
                flown += len(rows)
                if bar is not None:
                    bar.update(len(rows))

            for ch in chunks(todo):
                submit([_flight_payload(f) for f in ch])
            next_check, workerless_since = time.monotonic(), None
            while pending:
                # "lost": the worker holding its result died; the scheduler computes it again
                waitable = [f for f in pending if f.status != "lost"]
                if not waitable:
                    time.sleep(WAIT_S)
                    continue
                try:
                    done, _ = wait(waitable, timeout=WAIT_S, return_when="FIRST_COMPLETED")
                except TimeoutError:            # dask's wait raises when nothing ended in time
                    done = set()
                for fut in done:
                    if fut.status == "lost":
                        continue
                    payload = pending.pop(fut)
                    try:
                        if fut.status != "finished":
                            raise _task_error(fut.exception(timeout=RESULT_TIMEOUT_S))
                        rows = fut.result(timeout=RESULT_TIMEOUT_S)
                    except Exception as exc:   # noqa: BLE001 - the worker died (KilledWorker), or a lost result
                        fut.cancel()
                        if len(payload) > 1:    # fly its flights one per task, to lose only the culprit
                            for f in payload:
                                submit([f])
                            continue
                        rows = _crashed_rows(payload, exc)
                    add_rows(rows)
                writer.add(())                  # flushes rows that waited past FLUSH_EVERY_S
                # a cluster left with no worker (every one died and none came back) would leave
                # the pending tasks waiting for ever: after NO_WORKER_S, a local cluster is
                # started again and the pending chunks go down the crash path (flown again one
                # flight per task; a single flight is a crashed row); on --scheduler they are
                # crashed rows, since this command cannot start that cluster's workers
                if pending and time.monotonic() >= next_check:
                    next_check = time.monotonic() + 2.0
                    if _worker_count(client) > 0:
                        workerless_since = None
                    elif workerless_since is None:
                        workerless_since = time.monotonic()
                    elif time.monotonic() - workerless_since > NO_WORKER_S:
                        workerless_since = None
                        stranded = list(pending.values())
                        pending.clear()
                        if cluster is not None:
                            say("warning: every Dask worker died: starting the local cluster again")
                            client.close()
                            cluster.close()
                            cluster, client = _local_cluster(n)
                        lost = RuntimeError("the worker flying it died, and no worker was left")
                        for payload in stranded:
                            if cluster is not None and len(payload) > 1:
                                for f in payload:
                                    submit([f])
                                continue
                            add_rows(_crashed_rows(payload, lost))
    except KeyboardInterrupt:
        interrupted = True
    finally:
        # a Ctrl-C that lands here (the flights done, the cluster stopping) still leaves every row
        # on disk: the parts are written first, and --resume reads parts as well as results.parquet
        try:
            if bar is not None:
                bar.close()
            writer.flush()
            try:
                if client is not None:
                    client.close()
                if cluster is not None:
                    cluster.close()
            except Exception as exc:  # noqa: BLE001 - a cluster already going down
                say(f"warning: stopping the Dask cluster: {exc}")
        except KeyboardInterrupt:
            interrupted = True
        try:
            consolidate(out)
        except KeyboardInterrupt:
            interrupted = True
    return CampaignRun(flown, already, interrupted, len(plan.flights))


def figure_columns(rows: list[dict[str, Any]]) -> list[str]:
    """The columns of the rows that are flight figures (neither ids, conditions nor timing)."""
    skip = set(ID_COLUMNS) | set(CONDITION_COLUMNS) | set(TIMING_COLUMNS) | {"status", "error", "warnings"}
    cols: dict[str, None] = {}
    for r in rows:
        for k in r:
            if k not in skip:
                cols.setdefault(k, None)
    return list(cols)


def is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)



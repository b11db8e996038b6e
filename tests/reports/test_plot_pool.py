"""The plot renderers of ``uavguide sim`` (uavguide/plot_pool.py): the same files as drawn in
the caller, a renderer that dies or hangs costs nothing but time, a disk error reaches the
caller, and no renderer outlives its parent (not even a parent killed with SIGKILL)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from uavguide.mission.loader import load_mission
from uavguide.plot_pool import PlotPool
from uavguide.plots import start_plots
from uavguide.sim.runner import SimOptions, fly_mission

from proctools import alive

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="the renderers are forked (no os.fork here)")

FIGURES = ("track.png", "errors.png", "attitude.png", "wind.png")


@pytest.fixture(scope="module")
def flight():
    return fly_mission(load_mission("circle_wind"), SimOptions(model="reduced", duration_s=20.0)).log


def test_the_pool_draws_the_same_files_as_the_caller(flight, tmp_path):
    here = start_plots(flight, tmp_path / "here")(None)
    with PlotPool(2) as pool:
        assert pool.workers == 2
        there = start_plots(flight, tmp_path / "pool", pool)(None)
    assert [p.name for p in here] == [p.name for p in there] == list(FIGURES)
    for a, b in zip(here, there):
        assert a.read_bytes() == b.read_bytes(), a.name


def test_the_queue_moves_while_the_caller_is_busy_elsewhere(flight, tmp_path):
    """Four figures for two renderers: the two that wait are handed out as the first two end,
    by the pool's own thread, while the caller takes no reply (uavguide sim waits for its log
    writer meanwhile); then finish() has them all."""
    with PlotPool(2) as pool:
        finish = start_plots(flight, tmp_path, pool, cross_track=None)   # every figure at once
        deadline = time.monotonic() + 60.0
        while not all((tmp_path / f).exists() for f in FIGURES) and time.monotonic() < deadline:
            time.sleep(0.02)
        assert all((tmp_path / f).exists() for f in FIGURES), sorted(p.name for p in tmp_path.iterdir())
        written = finish(None)
        assert pool.workers == 2
    assert [p.name for p in written] == list(FIGURES)


def test_a_pinned_job_runs_in_its_own_renderer(tmp_path):
    """pin=k keeps a job for renderer k (where an earlier job imported what it needs), even when
    another renderer is idle."""
    with PlotPool(2) as pool:
        pids = pool.pids()
        assert None not in pids and pids[0] != pids[1]
        tickets = [pool.submit("prepare_cross_track", pin=k) for k in (1, 1, 0, 1)]
        assert [pool.result(t) for t in tickets] == [pids[1], pids[1], pids[0], pids[1]]
        free = [pool.submit("prepare_cross_track") for _ in range(4)]
        assert set(pool.result(t) for t in free) <= set(pids)


def test_a_renderer_that_dies_leaves_its_figures_to_the_caller(flight, tmp_path):
    with PlotPool(2, timeout_s=30.0) as pool:
        victim, other = pool.pids()       # the first renderer forked the second: both running
        assert victim is not None and other is not None
        os.kill(victim, signal.SIGKILL)
        written = start_plots(flight, tmp_path, pool)(None)
        assert pool.workers == 1                      # the dead one was dropped
    assert [p.name for p in written] == list(FIGURES)
    assert all(p.stat().st_size > 10_000 for p in written)
    assert not alive(victim)


def test_a_silent_renderer_is_given_up_after_the_timeout(flight, tmp_path):
    with PlotPool(1, timeout_s=1.0) as pool:
        stuck = pool._renderers[0].pid
        os.kill(stuck, signal.SIGSTOP)                # alive, never answers
        t0 = time.monotonic()
        written = start_plots(flight, tmp_path, pool)(None)
        assert time.monotonic() - t0 < 60.0
        assert pool.workers == 0
    assert [p.name for p in written] == list(FIGURES)
    assert not alive(stuck)                          # killed and reaped, not left stopped


def test_a_disk_error_in_a_renderer_is_raised_in_the_caller(flight, tmp_path):
    out = tmp_path / "out"
    (out / "track.png").mkdir(parents=True)           # a folder where the file should go
    with PlotPool(2) as pool:
        finish = start_plots(flight, out, pool)
        with pytest.raises(OSError):
            finish(None)
        assert pool.workers == 2                      # the renderer said so and lives on


def test_renderers_end_with_a_parent_killed_by_sigkill(tmp_path):
    code = textwrap.dedent("""
        import sys, time
        from uavguide.plot_pool import PlotPool
        pool = PlotPool(2)
        print(" ".join(str(pid) for pid in pool.pids()), flush=True)
        time.sleep(60)
    """)
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        pids = [int(p) for p in proc.stdout.readline().split()]
        assert len(pids) == 2 and all(alive(p) for p in pids)
    finally:
        proc.kill()
        proc.wait(timeout=10)
    deadline = time.monotonic() + 20.0
    while any(alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(alive(p) for p in pids), "a renderer outlived its parent"


def test_sim_with_and_without_renderers_writes_the_same_plots(tmp_path):
    from uavguide.cli.main import main

    for workers in ("2", "0"):
        assert main(["sim", "circle_wind", "--model", "reduced", "--duration", "15", "--no-progress",
                     "--helpers", workers, "--out", str(tmp_path / workers)]) == 0
    for name in FIGURES:
        assert (tmp_path / "2" / name).read_bytes() == (tmp_path / "0" / name).read_bytes(), name


def test_a_large_reply_does_not_deadlock_the_next_jobs(tmp_path):
    # 18,001 samples: the cross-track reply (144 kB) is larger than a pipe's buffer, so the
    # renderer blocks writing it until the caller reads, while the caller writes the next jobs
    long = fly_mission(load_mission("circle_wind"), SimOptions(model="reduced", duration_s=300.0)).log
    t0 = time.monotonic()
    with PlotPool(1, timeout_s=600.0) as pool:
        xt = pool.submit("cross_track_of", long)
        finish = start_plots(long, tmp_path, pool)
        got = pool.result(xt)
        written = finish(got)
        assert pool.workers == 1                      # nothing was given up on
    assert time.monotonic() - t0 < 120.0
    assert [p.name for p in written] == list(FIGURES)
    from uavguide.metrics import cross_track_by_run

    here = cross_track_by_run(long)                   # the same numbers as in the caller
    assert list(got) == list(here) and all((here[k] == got[k]).all() for k in here)

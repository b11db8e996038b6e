"""uavguide campaign: the campaign file, paired sampling, the Dask engine, resume, the report.

Tiny campaigns only (a few samples of 10-15 s flights); every Dask cluster a test starts binds
127.0.0.1 and is closed by it."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from uavguide.campaign.plan import campaign_from_data, load_campaign, plan_campaign, sample_conditions
from uavguide.campaign.report import bootstrap_ci, paired_differences, write_report
from uavguide.campaign.run import TIMING_COLUMNS, TRACK_KEY, _flight_payload, read_results, run_campaign, run_chunk
from uavguide.cli.campaign import main as campaign_main
from repo_paths import ROOT


TINY = """\
name: tiny
seed: 7
runs: {runs}
missions: [circle_wind]
laws:
  - {{law: gvf}}
  - {{law: npfg, label: npfg_8s, gains: {{period_s: 8}}}}
  - {{law: hgvf}}
models: [{model}]
duration_s: {duration}
conditions:
  wind_speed_m_s: {{uniform: [0, 5]}}
  wind_from_deg: {{uniform: [0, 360]}}
  turbulence: {{choice: [none, light]}}
  initial_north_offset_m: {{normal: [0, 10]}}
  heading_offset_deg: {{uniform: [-20, 20]}}
  position_noise_m: {{choice: [0, 0.5]}}
"""


def _write(tmp_path: Path, text: str, name: str = "c.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _plan(tmp_path, runs=3, model="reduced", duration=15):
    path = _write(tmp_path, TINY.format(runs=runs, model=model, duration=duration))
    campaign, missions = load_campaign(path)
    return plan_campaign(campaign, missions, str(path))


def _figures(rows):
    # (run_chunk's rows carry sample 0's track to the driver, which files it apart from the row)
    return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS and k != TRACK_KEY} for r in rows]


# ------------------------------------------------------------------- the file


def test_bad_campaign_file_one_line_per_problem(tmp_path, capsys):
    bad = _write(tmp_path, """\
name: bad
runs: 0
missions: [circle_wind, no_such_mission]
laws:
  - {law: spline_follower}
  - {law: gvf, gains: {k_n: -1, k_zeta: 2}}
  - {law: npfg, label: gvf}
conditions:
  wind_speed_m_s: {uniform: [5, 1]}
  turbulence: gale
  shear: 3
""")
    assert campaign_main([str(bad), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == "nothing was flown."
    lines = err[:-1]
    expected = [f"{bad}: runs: must be >= 1",
                f"{bad}: laws[0].law: unknown law 'spline_follower'",
                f"{bad}: laws[1].gains.k_n: must be > 0",
                f"{bad}: laws[1].gains.k_zeta: law 'gvf' has no gain 'k_zeta'",
                f"{bad}: conditions.wind_speed_m_s: uniform: [lo, hi] needs lo <= hi",
                f"{bad}: conditions.turbulence: must be one of none, light, moderate, severe",
                f"{bad}: conditions.shear: unknown field"]
    for want in expected:
        assert sum(line.startswith(f"error: {want}") for line in lines) == 1, (want, lines)
    assert len(lines) == len(expected), lines
    assert not (tmp_path / "out").exists()

    # the missions are checked once the file is valid; the duplicate label too
    bad2 = _write(tmp_path, "name: b\nruns: 2\nmissions: [circle_wind, nope]\nlaws: [{law: gvf}, {law: gvf}]\n",
                  "b.yaml")
    assert campaign_main([str(bad2)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()[:-1]
    assert lines == [(f"error: {bad2}: laws[1].label: label 'gvf' is already laws[0]'s (give each entry of one "
                     "law a label of its own)")]
    bad3 = _write(tmp_path, "name: b\nruns: 2\nmissions: [circle_wind, nope]\nlaws: [{law: gvf}]\n", "c3.yaml")
    assert campaign_main([str(bad3)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()[:-1]
    assert len(lines) == 1 and lines[0].startswith(f"error: {bad3}: missions[1]: nope: file not found")


def test_gains_that_do_not_suit_a_mission_are_bad_input(tmp_path, capsys):
    # npfg at 7 Hz cannot fly circle_wind's 60 Hz physics: named at load, nothing flown
    p = _write(tmp_path, "name: r\nruns: 1\nmissions: [circle_wind]\nlaws: [{law: npfg, gains: {rate_hz: 7}}]\n")
    assert campaign_main([str(p), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "laws[0] on mission circle_wind (jsbsim): sim.physics_rate_hz: must be an integer multiple" in err


# ----------------------------------------------------------- paired sampling


def test_common_random_numbers_and_the_documented_draws(tmp_path):
    plan = _plan(tmp_path, runs=4)
    # hgvf cannot fly a circle: skipped and said, not an error
    assert plan.skipped and plan.skipped[0][:2] == ("circle_wind", "hgvf")
    by = {}
    for f in plan.flights:
        by.setdefault(f.sample, {})[f.label] = f
    assert set(by) == {0, 1, 2, 3} and all(set(v) == {"gvf", "npfg_8s"} for v in by.values())
    for i, pair in by.items():
        a, b = pair["gvf"], pair["npfg_8s"]
        assert a.conditions == b.conditions
        for key in ("wind", "initial_state", "noise", "sim"):
            assert a.mission_data[key] == b.mission_data[key]
        assert a.mission_data["guidance"]["law"] == "gvf" and b.mission_data["guidance"]["period_s"] == 8
        # gvf is circle_wind's own law and no gains were given: the mission's own gains
        assert a.mission_data["guidance"]["k_n"] == 0.025
        # the draws of sample i, computed here from the documented order: seed, then one
        # uniform per condition field (wind speed, wind from, turbulence, ...)
        rng = np.random.default_rng([7, i])
        seed = int(rng.integers(0, 2**31 - 1))
        u_speed, u_from, u_turb = rng.random(3)
        assert a.conditions["sim_seed"] == seed == a.mission_data["sim"]["seed"]
        assert a.conditions["wind_speed_m_s"] == pytest.approx(5 * u_speed, abs=1e-12)
        frm = 360 * u_from
        assert a.conditions["wind_from_deg"] == pytest.approx(frm, abs=1e-9)
        # a wind FROM frm blows towards frm + 180
        assert a.mission_data["wind"]["north_m_s"] == pytest.approx(-5 * u_speed * math.cos(math.radians(frm)))
        assert a.mission_data["wind"]["east_m_s"] == pytest.approx(-5 * u_speed * math.sin(math.radians(frm)))
        assert a.conditions["turbulence"] == ("none" if u_turb < 0.5 else "light")
        north = a.mission_data["initial_state"]["north_m"]
        assert north == pytest.approx(-200 + a.conditions["initial_north_offset_m"])
    assert len({by[i]["gvf"].conditions["sim_seed"] for i in by}) == 4
    # a sample's conditions depend on (seed, i) only: not on the number of samples
    more = campaign_from_data({**plan.campaign.model_dump(mode="python"), "runs": 9,
                               "laws": [{"law": "gvf"}], "conditions": {
                                   "wind_speed_m_s": {"uniform": [0, 5]}, "wind_from_deg": {"uniform": [0, 360]},
                                   "turbulence": {"choice": ["none", "light"]},
                                   "initial_north_offset_m": {"normal": [0, 10]},
                                   "heading_offset_deg": {"uniform": [-20, 20]},
                                   "position_noise_m": {"choice": [0, 0.5]}}}, "x")
    assert sample_conditions(more, 3) == sample_conditions(plan.campaign, 3)


# ------------------------------------------------------------------ the engine


def test_same_rows_on_1_and_2_workers_and_on_a_cluster_and_an_error_row(tmp_path):
    from dask.distributed import LocalCluster

    plan = _plan(tmp_path, runs=2)
    # one flight whose mission no longer validates: an error row, the campaign goes on
    broken = plan.flights[1]
    broken.mission_data["sim"]["duration_s"] = -1.0
    rows = {}
    rows["w1"] = (run_campaign(plan, tmp_path / "w1", workers=1), read_results(tmp_path / "w1"))
    rows["w2"] = (run_campaign(plan, tmp_path / "w2", workers=2), read_results(tmp_path / "w2"))
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                           host="127.0.0.1")
    try:
        rows["cl"] = (run_campaign(plan, tmp_path / "cl", scheduler=cluster.scheduler_address),
                      read_results(tmp_path / "cl"))
    finally:
        cluster.close()
    for name, (res, got) in rows.items():
        assert not res.interrupted and res.flown == len(plan.flights) == len(got) == 4, name
        assert [r["flight_id"] for r in got] == [f.flight_id for f in plan.flights]
    ref = _figures(rows["w1"][1])
    assert _figures(rows["w2"][1]) == ref
    assert _figures(rows["cl"][1]) == ref
    err = [r for r in rows["w1"][1] if r["flight_id"] == broken.flight_id]
    assert err[0]["status"] == "error" and "duration_s" in err[0]["error"]
    assert all(r["status"] == "completed" for r in rows["w1"][1] if r["flight_id"] != broken.flight_id)
    # a row's figures are the flight's own: fly it here on the single loop, independently
    from uavguide.mission.loader import mission_from_data
    from uavguide.sim.runner import SimOptions, fly_mission
    from uavguide.summary import flight_summary

    f0 = plan.flights[0]
    s = flight_summary(fly_mission(mission_from_data(f0.mission_data, "x"), SimOptions()))
    r0 = rows["w1"][1][0]
    assert r0["steady_cross_track_rms_m"] == pytest.approx(s["steady_cross_track_rms_m"], rel=1e-9)
    assert r0["cross_track_max_m"] == pytest.approx(s["cross_track_max_m"], rel=1e-9)
    assert r0["status"] == s["status"]
    # the worker sent sample 0's track (for the report's figure): it is the flight's own track
    from uavguide.campaign.run import read_track

    sample0 = [r["flight_id"] for r in rows["w1"][1] if r["sample"] == 0 and r["status"] == "completed"]
    assert sample0 and all(read_track(tmp_path / "w1", fid) is not None for fid in sample0)
    res0 = fly_mission(mission_from_data(f0.mission_data, "x"), SimOptions())
    tr = read_track(tmp_path / "w1", f0.flight_id)
    st = res0.log.runs[0].channels["state"]
    assert len(tr["north_m"]) == len(st["north_m"]) > 600
    np.testing.assert_allclose(tr["north_m"], st["north_m"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(tr["east_m"], st["east_m"], rtol=0, atol=1e-9)
    assert tr["path"] == res0.log.path
    # the report, from results.parquet and those tracks (nothing flown again)
    md, html = write_report(tmp_path / "w1", refly_tracks=False)
    text = md.read_text()
    assert "npfg_8s - gvf" in text and "tiny" in text and "skipped" in text.lower()
    for png in ("steady_rms_box.png", "steady_max_cdf.png", "rms_vs_wind.png", "tracks.png", "roll_effort_box.png"):
        assert (tmp_path / "w1" / png).stat().st_size > 1000, png
        assert f"]({png})" in text
    page = html.read_text()
    assert page.count("data:image/png;base64,") >= 7


def test_ctrl_c_then_resume_loses_and_duplicates_nothing(tmp_path):
    # enough flying (20 JSBSim flights of 90 s, about 0.3 s each on a quiet worker) that the first
    # part file (written every FLUSH_EVERY_S = 2 s) appears while most are still to fly (with
    # flights of 20 s, once the campaign got faster, it could all be done by then)
    camp = _write(tmp_path, TINY.format(runs=10, model="jsbsim", duration=90))
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "uavguide.cli.campaign", str(camp), "--out", str(out),
                             "--workers", "1", "--no-report"], cwd=tmp_path, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 90          # some flights finished: a part file is there
        while time.monotonic() < deadline and proc.poll() is None and not list(out.glob("parts/part-*.parquet")):
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "run again with --resume" in err
    first = read_results(out)
    plan = load_and_plan(camp)
    assert 1 <= len(first) < len(plan.flights) == 20, len(first)
    assert (out / "results.parquet").is_file() and not list((out / "parts").glob("*.parquet"))
    # without --resume the folder is refused; with it, the rest is flown
    assert campaign_main([str(camp), "--out", str(out), "--workers", "1", "--no-report"]) == 2
    assert campaign_main([str(camp), "--out", str(out), "--workers", "1", "--no-report", "--resume"]) == 0
    done = read_results(out)
    import pyarrow.parquet as pq

    ids = pq.read_table(out / "results.parquet").column("flight_id").to_pylist()
    assert sorted(ids) == sorted(f.flight_id for f in plan.flights)      # each exactly once
    # the same figures as an uninterrupted run (flown here in-process, without Dask)
    ref = run_chunk([_flight_payload(f) for f in plan.flights])
    assert _figures(done) == _figures(ref)


def load_and_plan(path):
    campaign, missions = load_campaign(path)
    return plan_campaign(campaign, missions, str(path))


# -------------------------------------------------------------------- the report


def test_bootstrap_ci_known_answers():
    rng = np.random.default_rng(3)
    ref = rng.uniform(0, 5, 50)
    lo, hi = bootstrap_ci((ref + 0.7) - ref)            # a constant offset: the CI sits on it
    assert lo == pytest.approx(0.7, abs=1e-12) and hi == pytest.approx(0.7, abs=1e-12)
    d = rng.normal(0.5, 1.0, 400)                       # against the normal-theory interval
    lo, hi = bootstrap_ci(d)
    half = 1.959964 * d.std(ddof=1) / math.sqrt(d.size)
    assert lo < 0.5 < hi
    assert lo == pytest.approx(d.mean() - half, abs=0.25 * half)
    assert hi == pytest.approx(d.mean() + half, abs=0.25 * half)
    assert bootstrap_ci(d) == bootstrap_ci(d)           # seeded


def test_paired_difference_of_a_constant_offset():
    rng = np.random.default_rng(5)
    rows = []
    for i, base in enumerate(rng.uniform(1, 9, 30)):
        for label, v in (("a", base), ("b", base + 0.25)):
            rows.append({"mission": "m", "model": "reduced", "label": label, "sample": i, "status": "completed",
                         "steady_cross_track_rms_m": float(v)})
    rows.append({"mission": "m", "model": "reduced", "label": "b", "sample": 99, "status": "stall",
                 "steady_cross_track_rms_m": None})               # unpaired: left out
    (d,) = paired_differences(rows)
    assert (d["reference"], d["law"], d["pairs"]) == ("a", "b", 30)
    assert d["mean"] == pytest.approx(0.25) and d["median"] == pytest.approx(0.25)
    assert d["ci_lo"] == pytest.approx(0.25) and d["ci_hi"] == pytest.approx(0.25)
    assert d["better_fraction"] == 0.0


def test_shipped_campaigns_load_and_plan():
    for name, flights in (("reduced_quick", 40), ("seed003_comparison", None), ("wind_sweep", None)):
        path = ROOT / "campaigns" / f"{name}.yaml"
        plan = load_and_plan(path)
        if flights is not None:
            assert len(plan.flights) == flights
        assert plan.flights


@pytest.mark.slow          # about 40 s: each death costs a worker restart
def test_a_worker_that_dies_is_a_crashed_row_and_the_campaign_goes_on(tmp_path, monkeypatch):
    import uavguide.campaign.run as run_mod

    plan = _plan(tmp_path, runs=3)
    # a chunk holding sample 1 kills its worker process (os._exit, a segfault's stand-in); the
    # workers of the local cluster inherit this environment (a function of this file pickled to
    # them does not work: installed workers cannot import the tests)
    monkeypatch.setenv(run_mod.CRASH_SAMPLE_ENV, "1")
    res = run_campaign(plan, tmp_path / "out", workers=2)
    rows = read_results(tmp_path / "out")
    assert not res.interrupted and [r["flight_id"] for r in rows] == [f.flight_id for f in plan.flights]
    # each law's 3 samples were one chunk: it was flown again one flight per task, and only
    # sample 1 crashed
    assert {r["sample"]: r["status"] for r in rows if r["label"] == "gvf"} == {0: "completed", 1: "crashed",
                                                                              2: "completed"}
    assert all(r["status"] == "crashed" for r in rows if r["sample"] == 1)
    assert all("the worker flying it died" in r["error"] for r in rows if r["sample"] == 1)
    assert campaign_main(["report", str(tmp_path / "out"), "--no-tracks"]) == 0


def test_the_local_cluster_runs_with_the_campaign_settings():
    """The campaign's Dask settings reach the scheduler and the worker processes (the nannies
    hand the parent's configuration over), for the cluster a campaign starts and for the one it
    starts again after every worker died (both go through _local_cluster)."""
    import dask

    from uavguide.campaign.run import DASK_CONFIG, _local_cluster

    cluster, client = _local_cluster(1)
    try:
        keys = list(DASK_CONFIG)
        got = client.run(lambda: {k: dask.config.get(k) for k in keys})
        assert len(got) == 1
        for values in got.values():
            assert values["distributed.worker.profile.enabled"] is False
            assert values["distributed.admin.tick.interval"] == "500ms"
        sched = client.run_on_scheduler(lambda dask_scheduler: dask_scheduler.WORKER_SATURATION)
        assert sched == 1.0
    finally:
        client.close()
        cluster.close()
    assert dask.config.get("distributed.worker.profile.enabled") is True      # the caller's own is untouched

"""The batched reduced-order kernel (uavguide.sim.batch) against the single loop it replaces.

Every flight of a batch must be the flight ``fly_run`` flies: the same positions at every step
(to 1e-9 m), the same status, and the figures ``run_summary`` gives for ``fly_mission``'s record
(to 1e-9 relative; those rounded to 9 digits are compared as printed).  The single loop is the
independent computation here: it is the reference the kernel was written from, one aircraft at
a time with Python floats.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavguide.metrics import cross_track_closed_form, cross_track_numeric_m, ellipse_distance_m
from uavguide.mission.loader import load_mission
from uavguide.paths.spec import path_from_spec
from uavguide.sim.batch import (
    batch_key,
    batch_supported,
    fly_batch,
)
from uavguide.sim.runner import SimOptions, fly_mission
from uavguide.summary import flight_summary

TIMING = ("realtime_factor", "guidance_step_us_p50", "guidance_step_us_p99")


def _variant(name: str, duration_s: float = 40.0, *, wind=None, noise=None, guidance=None, airframe=None,
             path=None, sim=None, initial=None):
    """A shipped mission, shortened and changed (pydantic model_copy of its blocks)."""
    m = load_mission(name)
    upd = {"sim": m.sim.model_copy(update={"duration_s": duration_s, **(sim or {})})}
    if wind is not None:
        upd["wind"] = m.wind.model_copy(update=wind)
    if noise is not None:
        upd["noise"] = m.noise.model_copy(update=noise)
    if guidance is not None:
        upd["guidance"] = m.guidance.model_copy(update=guidance)
    if airframe is not None:
        upd["airframe"] = m.airframe.model_copy(update=airframe)
    if path is not None:
        upd["path"] = m.path.model_copy(update=path)
    if initial is not None:
        upd["initial_state"] = m.initial_state.model_copy(update=initial)
    return m.model_copy(update=upd)


def _gusts():
    from uavguide.mission.schema import Gust

    return [Gust(start_s=5.0, velocity_ned_m_s=(2.0, -3.0, 0.5)), Gust(start_s=12.0, velocity_ned_m_s=(0.0, 4.0, 0.0),
                                                                    rise_s=0.5, steady_s=1.0, fall_s=2.0)]


def _turbulence(intensity="moderate"):
    from uavguide.mission.schema import Turbulence

    return Turbulence(type="milspec", intensity=intensity)


def _single(m):
    """(positions (N, 3), status, figures of run_summary, the record) of the single loop
    (``fly_mission`` flies each run with ``fly_run``)."""
    flown = fly_mission(m, SimOptions(model="reduced"))
    record = flown.results[0].record
    st = record.channels["state"]
    figs = flight_summary(flown)["runs"][record.name]
    return np.column_stack([st["north_m"], st["east_m"], st["down_m"]]), record.status, figs, record


def _batch(ms, keep=None):
    """fly_batch plus each aircraft's true positions at every recorded sample (the test hook)."""
    tracks = [[] for _ in ms]

    def hook(k, t, index, n, e, d):
        for j, i in enumerate(index):
            tracks[i].append((n[j], e[j], d[j]))

    out = fly_batch(ms, keep=keep, _track_hook=hook)
    return out, [np.array(tr) for tr in tracks]


def _same_figures(batch_figs, single_figs):
    for key, want in single_figs.items():
        if key in TIMING:
            continue
        got = batch_figs[key]
        if isinstance(want, list):
            assert got == pytest.approx(want, rel=1e-9, abs=1e-12) if None not in want else got == want, key
        elif isinstance(want, float):
            assert got == pytest.approx(want, rel=1e-9, abs=1e-12), key
        else:
            assert got == want, key
    assert set(batch_figs) - set(TIMING) == set(single_figs) - set(TIMING)


MISSIONS = {
    "circle_gusts_turbulence_noise": lambda: _variant(
        "circle_wind", wind={"gusts": _gusts(), "turbulence": _turbulence()},
        noise={"position_m": 0.5, "velocity_m_s": 0.2, "heading_deg": 1.0}),
    "line_shear_turning_atan": lambda: _variant(
        "line_wind", wind={"shear": __import__("uavguide.mission.schema", fromlist=["Shear"]).Shear(),
                           "direction_rate_deg_s": 2.0},
        guidance={"psi": "atan", "psi_scale": 20.0, "k_n": 0.03}, noise={"position_m": 0.3}),
    "ellipse_turbulence_estimate": lambda: _variant(
        "ellipse_wind", wind={"turbulence": _turbulence("light"), "estimate": __import__(
            "uavguide.mission.schema", fromlist=["WindEstimate"]).WindEstimate(noise_m_s=0.3, lag_s=2.0)}),
    "sinusoid_thrust_direct": lambda: _variant(
        "seed000_sinusoid", airframe={"thrust_mode": "direct"}, noise={"velocity_m_s": 0.3, "heading_deg": 2.0}),
    "circle_downdraft_ground_impact": lambda: _variant("circle_wind", wind={"down_m_s": 6.0}),
    # 12 m/s over an 11.5 m/s airspeed: every step takes the excess-wind rule (singular)
    "ellipse_excess_wind": lambda: _variant("ellipse_wind", 20.0, wind={"north_m_s": -12.0}),
    "circle_moving_frame_240hz": lambda: _variant(
        "circle_wind", sim={"physics_rate_hz": 240.0},
        path={"frame": __import__("uavguide.mission.schema", fromlist=["Frame"]).Frame(velocity_m_s=(1.0, -0.5))},
        wind={"turbulence": _turbulence("light"), "gusts": _gusts()}),
}


@pytest.mark.parametrize("name", list(MISSIONS))
def test_each_flight_is_the_single_loops_flight(name):
    m = MISSIONS[name]()
    assert batch_supported(m, "reduced") is None
    track, status, figs, record = _single(m)
    (flight,), (btrack,) = _batch([m], keep={0})
    assert flight.status == status
    if name == "circle_downdraft_ground_impact":
        assert status == "ground_impact" and flight.sim_s < m.sim.duration_s
    if name == "ellipse_excess_wind":
        assert figs["singular_steps"] == len(track) and figs["wind_above_airspeed_fraction"] == 1.0
    assert btrack.shape == track.shape
    assert np.max(np.abs(btrack - track)) <= 1e-9
    _same_figures(flight.figures, figs)
    # the kept FlightResult is fly_mission's, channel by channel (the step time is not measured)
    got = flight.result.log.runs[0]
    assert got.status == record.status and set(got.channels) == set(record.channels)
    for ch, cols in record.channels.items():
        for col, want in cols.items():
            if col == "guidance_step_us":
                continue
            have = got.channels[ch][col]
            assert have.dtype == want.dtype and have.shape == want.shape, (ch, col)
            np.testing.assert_allclose(have, want, rtol=1e-9, atol=1e-9, err_msg=f"{ch}.{col}")
    assert flight_summary(flight.result)["runs"][flight.run]["status"] == status


def test_a_mixed_batch_flies_each_flight_as_a_batch_of_one():
    """Different winds, seeds, noise, initial states and gains in one batch: each flight is the
    flight it is alone (no aircraft's turbulence, noise or end leaks into another's)."""
    base = {"duration_s": 30.0}
    ms = [
        _variant("circle_wind", **base, wind={"turbulence": _turbulence(), "gusts": _gusts()}, sim={"seed": 3}),
        _variant("circle_wind", **base, noise={"position_m": 1.0, "heading_deg": 3.0}, sim={"seed": 7}),
        _variant("circle_wind", **base, wind={"down_m_s": 7.0}, initial={"altitude_m": 30.0}),   # ends early
        _variant("circle_wind", **base, guidance={"k_n": 0.05, "k_delta": 2.0}, initial={"heading_deg": -90.0}),
        _variant("circle_wind", **base, wind={"turbulence": _turbulence("severe")}, sim={"seed": 3},
                 airframe={"thrust_mode": "direct"}),
    ]
    # a steady window of its own (10 s; the others' start at half the flight, 15 s)
    ms.append(ms[1].model_copy(update={"metrics": ms[1].metrics.model_copy(update={"steady_after_s": 10.0})}))
    out, tracks = _batch(ms)
    assert out[2].status == "ground_impact" and out[0].status == "completed"
    for i, m in enumerate(ms):
        (alone,), (track,) = _batch([m])
        assert out[i].status == alone.status and out[i].sim_s == alone.sim_s
        assert np.max(np.abs(tracks[i] - track)) <= 1e-9
        _same_figures(out[i].figures, {k: v for k, v in alone.figures.items() if k not in TIMING})


@pytest.mark.parametrize("name", ["circle_wind", "ellipse_wind"])
def test_a_tracked_flight_returns_its_record_s_own_positions(name):
    """``track`` (what a campaign asks for sample 0): the positions of the kept record's state
    rows, bit for bit, at every recorded sample (an aircraft that ends early included), without
    keeping the record; for a stepwise cross-track error (the circle) and a per-flight one (the
    ellipse, whose samples the batch keeps anyway)."""
    ms = [_variant(name, 30.0), _variant(name, 30.0, wind={"down_m_s": 7.0}, initial={"altitude_m": 30.0}),
          _variant(name, 30.0, sim={"seed": 5})]
    kept = fly_batch(ms, keep={0, 1})
    out = fly_batch(ms, track={0, 1})
    assert out[1].status == "ground_impact" and out[1].sim_s < 30.0
    for i in (0, 1):
        st = kept[i].result.log.runs[0].channels["state"]
        assert out[i].result is None and out[i].track is not None
        assert np.array_equal(out[i].track[0], st["north_m"]) and np.array_equal(out[i].track[1], st["east_m"])
        assert all(out[i].figures[k] == kept[i].figures[k] for k in out[i].figures if k not in TIMING)
    assert out[2].track is None
    with pytest.raises(ValueError, match="track"):
        fly_batch(ms, track={3})


def test_numpy_draws_the_same_normals_as_one_block_as_call_by_call():
    """The kernel pre-draws the runner's per-step noise as (steps, k) blocks of standard normals
    scaled by sigma: numpy's Generator must give the same numbers either way."""
    a, b = np.random.default_rng([5, 0]), np.random.default_rng([5, 0])
    block = b.standard_normal((500, 7))
    for row in block:
        want = [*a.normal(0.0, 0.5, 3), *a.normal(0.0, 0.2, 3), float(a.normal(0.0, 0.01))]
        assert want == list(0.0 + np.array([0.5] * 3 + [0.2] * 3 + [0.01]) * row)


@pytest.mark.parametrize("name", ["circle_wind", "line_wind"])
def test_closed_form_cross_track_is_the_metric(name):
    m = load_mission(name)
    path = path_from_spec(m.path_spec())
    rng = np.random.default_rng(1)
    t = np.linspace(0.0, 100.0, 2000)
    n, e = rng.uniform(-300, 300, t.size), rng.uniform(-300, 300, t.size)
    np.testing.assert_allclose(cross_track_closed_form(path, t, n, e), cross_track_numeric_m(path, t, n, e),
                               rtol=0, atol=1e-9)


def test_the_ellipse_distance_is_the_metric():
    """Points all around (the centre, on and near both axes, far out, on the curve) of the shipped
    ellipse (rotated 30 deg, 120 x 60 m) and of a nearly round one, against the exact metric."""
    from uavguide.paths.implicit2d import Ellipse
    from uavguide.paths.spec import Path2D

    rng = np.random.default_rng(3)
    for curve in (path_from_spec(load_mission("ellipse_wind").path_spec()).curve,
                  Ellipse(5.0, -3.0, 50.0, 49.0, 1.0)):
        th = rng.uniform(0, 2 * np.pi, 500)
        pts = [rng.uniform(-300, 300, (2, 3000)), rng.uniform(-2, 2, (2, 300)),
               np.array([[0.0, 1e-12, 1e-9, 150.0], [0.0, 0.0, -1e-9, 0.0]])]
        x, y = np.concatenate([p[0] for p in pts]), np.concatenate([p[1] for p in pts])
        c, s = math.cos(curve.rotation_rad), math.sin(curve.rotation_rad)
        # world points on the ellipse's axes (u, 0) and (0, v), and on the curve itself
        u = np.concatenate([rng.uniform(-200, 200, 200), np.zeros(200), curve.semi_major_m * np.cos(th)])
        v = np.concatenate([np.zeros(200), rng.uniform(-100, 100, 200), curve.semi_minor_m * np.sin(th)])
        x = np.concatenate([x, curve.center_x_m + c * u - s * v])
        y = np.concatenate([y, curve.center_y_m + s * u + c * v])
        path = Path2D(curve, path_from_spec({"type": "line"}).frame, 1, 0.0)
        want = cross_track_numeric_m(path, np.zeros_like(x), x, y)
        np.testing.assert_allclose(ellipse_distance_m(curve, x, y), want, rtol=0, atol=1e-9)


def test_unsupported_missions_say_why_and_mixed_batches_are_refused():
    m = load_mission("circle_wind")
    assert "reduced" in batch_supported(m, "jsbsim")
    three_d = load_mission("hgvf_s1_line")
    why = batch_supported(three_d, "reduced")
    assert why is not None and three_d.guidance.law in why
    assert batch_key(m) == batch_key(_variant("circle_wind", m.sim.duration_s, wind={"east_m_s": 1.0}))
    assert batch_key(m) != batch_key(_variant("circle_wind", 10.0))
    with pytest.raises(ValueError, match="duration_s"):
        fly_batch([m, _variant("circle_wind", 10.0)])
    with pytest.raises(ValueError, match="path"):
        fly_batch([m, m.model_copy(update={"path": m.path.model_copy(update={"radius_m": 90.0})})])
    with pytest.raises(ValueError, match="cannot be flown in a batch"):
        fly_batch([three_d])
    assert math.isfinite(fly_batch([_variant("circle_wind", 2.0)])[0].sim_s)


def test_a_kept_flight_writes_the_outputs_and_log_a_single_flight_does(tmp_path):
    from uavguide.log.mcap_log import read_flight_log, write_flight_log
    from uavguide.outputs import write_flight_outputs

    m = _variant("circle_wind", 10.0, wind={"turbulence": _turbulence("light")})
    (flight,) = fly_batch([m], keep={0})
    summary, written = write_flight_outputs(flight.result, tmp_path)
    assert summary["status"] == "completed" and (tmp_path / "summary.json") in written
    assert summary["runs"]["main"]["cross_track_max_m"] == pytest.approx(flight.figures["cross_track_max_m"],
                                                                         rel=1e-9)
    write_flight_log(flight.result.log, tmp_path / "flight.mcap")
    back = read_flight_log(tmp_path / "flight.mcap")
    np.testing.assert_array_equal(back.runs[0].channels["state"]["north_m"],
                                  flight.result.log.runs[0].channels["state"]["north_m"])

"""Parametric 3-D curves and Yao et al.'s singularity-free parametric GVF (law ``pgvf``)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavguide.commands import OuterLoopConfig
from uavguide.errors import PathError
from uavguide.guidance.pgvf import PAPER_K, ParametricGvfLaw, field4
from uavguide.paths.parametric3d import (PARAMETRIC_TYPES, Ellipse3D, Figure8_3D, Lissajous3D, Trefoil3D,
                                         build_parametric)
from uavguide.sim.reduced import ReducedOrderModel, ReducedParams
from uavguide.types import VehicleState

CURVES = [
    Ellipse3D((10.0, -20.0, -80.0), 150.0, 90.0, math.radians(30), 15.0, 2, 0.3),
    Lissajous3D((0.0, 0.0, -100.0), (120.0, 80.0, 10.0), (1.0, 2.0, 3.0), (0.0, 0.5, 1.0)),
    Trefoil3D((5.0, 5.0, -70.0), 40.0, 12.0, math.radians(-20)),
    Figure8_3D((0.0, 0.0, -60.0), 120.0, 50.0, 6.0),
    Figure8_3D((30.0, 40.0, -60.0), 100.0, 40.0, 5.0, math.radians(45), 8.0),
]
IDS = ["ellipse", "lissajous", "trefoil", "figure8", "figure8_rot_sep"]


def _state(t, pos, vel, va=15.0):
    return VehicleState(t, pos[0], pos[1], pos[2], vel[0], vel[1], vel[2], 0.0, 0.0,
                        math.atan2(vel[1], vel[0]), 0.0, 0.0, 0.0, va)


# ------------------------------------------------------------------ curves

@pytest.mark.parametrize("curve", CURVES, ids=IDS)
def test_derivatives_match_finite_differences(curve):
    h = 1e-5
    for w in np.linspace(-3.0, 9.0, 37):
        fd1 = (curve.f(w + h) - curve.f(w - h)) / (2 * h)
        fd2 = (curve.df(w + h) - curve.df(w - h)) / (2 * h)
        scale = 1.0 + np.max(np.abs(curve.df(w)))
        assert np.allclose(curve.df(w), fd1, atol=1e-5 * scale)
        assert np.allclose(curve.d2f(w), fd2, atol=1e-5 * (1.0 + np.max(np.abs(curve.d2f(w)))))
        # the scalar fast path and the vectorised path agree
        assert np.allclose(curve.sample_derivative(1)[0], curve.df(curve.w_range[0]))


@pytest.mark.parametrize("curve", CURVES, ids=IDS)
def test_period_sample_spec_roundtrip(curve):
    assert curve.period_w is not None
    for w in (0.0, 1.3, -2.1):
        assert np.allclose(curve.f(w + curve.period_w), curve.f(w), atol=1e-9)
    pts = curve.sample(50)
    assert pts.shape == (50, 3)
    assert np.allclose(pts[7], curve.f(curve.sample_w(50)[7]))
    again = build_parametric(curve.to_spec())
    assert type(again) is type(curve)
    for w in (0.0, 0.7, 4.0):
        assert np.allclose(again.f(w), curve.f(w)) and np.allclose(again.df(w), curve.df(w))
    assert curve.kind in PARAMETRIC_TYPES


def test_lissajous_period_and_open():
    assert Lissajous3D((0, 0, 0), (1, 1, 1), (1.0, 2.0, 3.0)).period_w == pytest.approx(2 * math.pi)
    assert Lissajous3D((0, 0, 0), (1, 1, 1), (0.5, 1.5, 0.0)).period_w == pytest.approx(4 * math.pi)
    assert Lissajous3D((0, 0, 0), (1, 1, 1), (1.0, math.sqrt(2), 1.0)).period_w is None


def test_figure8_crossing_is_a_true_self_intersection_by_default():
    c = Figure8_3D((5.0, -5.0, -60.0), 120.0, 50.0, 6.0)
    a, b = c.crossing_ned_m
    assert np.allclose(a, b, atol=1e-9)                   # same point in 3-D ...
    assert not np.allclose(c.df(0.0), c.df(math.pi))      # ... crossed in two directions
    a, b = Figure8_3D((0, 0, -60.0), 120.0, 50.0, 6.0, crossing_separation_m=8.0).crossing_ned_m
    assert np.allclose(a[:2], b[:2]) and abs(a[2] - b[2]) == pytest.approx(8.0)


def test_build_parametric_errors():
    with pytest.raises(PathError):
        build_parametric({"type": "spline"})
    with pytest.raises(PathError):
        build_parametric({"type": "figure8_3d", "half_length_m": 10})
    with pytest.raises(PathError):
        build_parametric({"type": "ellipse3d", "a_m": -1, "b_m": 2})
    c = build_parametric({"type": "figure8_3d", "center_ned_m": [1, 2, -50], "half_length_m": 100,
                          "half_width_m": 40, "rotation_deg": 90})
    assert np.allclose(c.f(math.pi / 2), [1.0, 102.0, -50.0])


# ------------------------------------------------------------------ field

@pytest.mark.parametrize("direction", [1, -1])
@pytest.mark.parametrize("curve", CURVES, ids=IDS)
def test_field_never_vanishes_and_chi4_bound(curve, direction):
    """|chi| >= L^3 sqrt(1 + beta^2 |f'|^2) everywhere (the wedge is orthogonal to the
    convergence term).  chi_4 = L^3 (s + (beta/L) sum k_i e_i f_i'), so
    |chi_4| >= L^3 (1 - (beta/L) sum k_i |e_i f_i'|): it keeps the sign s with
    |chi_4| >= L^3 / 2 wherever that bound is >= 1/2 (the documented tube)."""
    rng = np.random.default_rng(1)
    L, beta = 0.1, 0.01
    for k in (PAPER_K, (0.004, 0.004, 0.002)):
        n_tube = 0
        for _ in range(400):
            w = rng.uniform(-10.0, 10.0)
            x = curve.f(w) + rng.uniform(-400.0, 400.0, 3) * rng.choice([0.01, 0.1, 1.0])
            chi = field4(curve, x, w, L, beta, k, direction)
            d1 = curve.df(w)
            e = x - curve.f(w)
            assert np.linalg.norm(chi) >= L ** 3 * math.sqrt(1 + beta ** 2 * d1 @ d1) * (1 - 1e-12)
            coupling = beta / L * float(np.sum(np.asarray(k) * np.abs(e * d1)))
            assert abs(chi[3]) >= L ** 3 * (1.0 - coupling) - 1e-15
            if coupling <= 0.5:
                n_tube += 1
                assert direction * chi[3] >= 0.5 * L ** 3
        assert n_tube > 50


@pytest.mark.parametrize("direction", [1, -1])
@pytest.mark.parametrize("curve", CURVES, ids=IDS)
def test_field_is_the_papers_wedge_plus_convergence(curve, direction):
    """Independent oracle for field4: Yao et al.'s chi = s wedge(grad phi_1..3) -
    sum k_i phi_i grad phi_i in xi = (x, w / beta), with phi_i = L (x_i - f_i(beta xi_4)),
    grad phi_i = L (e_i - beta f_i' e_4), and the wedge built here from 4x4 determinants
    (u_j = det[grad phi_1; grad phi_2; grad phi_3; e_j]), not from the expanded formula."""
    rng = np.random.default_rng(5)
    L, beta = 0.1, 0.01
    k = np.array([0.004, 0.003, 0.002])
    for _ in range(25):
        w = rng.uniform(-4.0, 8.0)
        x = curve.f(w) + rng.uniform(-200.0, 200.0, 3)
        f, d1 = curve.f(w), curve.df(w)
        grads = np.array([L * (np.eye(4)[i] - beta * d1[i] * np.eye(4)[3]) for i in range(3)])
        wedge = np.array([np.linalg.det(np.vstack([grads, np.eye(4)[j]])) for j in range(4)])
        phi = L * (x - f)
        chi = direction * wedge - np.sum((k * phi)[:, None] * grads, axis=0)
        assert np.all(np.abs(grads @ wedge) < 1e-12 * L ** 4)         # wedge orthogonal to grads
        assert np.allclose(field4(curve, x, w, L, beta, k, direction), chi, rtol=1e-9, atol=1e-15)


def test_chi4_can_vanish_far_behind_the_virtual_point():
    """Documented: chi_4 is not sign-definite outside the tube (w then runs back)."""
    c = Figure8_3D((0.0, 0.0, -60.0), 120.0, 50.0, 0.0)
    L, beta, k = 0.1, 0.01, PAPER_K
    t = c.df(0.0) / np.linalg.norm(c.df(0.0))
    # (beta/L) k |e| |f'| = 1 along -t: |e| = L / (beta k |f'|)
    dist = L / (beta * k[0] * np.linalg.norm(c.df(0.0)))
    chi = field4(c, c.f(0.0) - 1.5 * dist * t, 0.0, L, beta, k, 1)
    assert chi[3] < 0.0 and np.linalg.norm(chi) > 0.0


@pytest.mark.parametrize("direction", [1, -1])
@pytest.mark.parametrize("curve", CURVES, ids=IDS)
def test_on_the_curve_the_field_is_tangent_and_w_keeps_pace(curve, direction):
    L, beta = 0.1, 0.01
    law = ParametricGvfLaw(curve, outer=OuterLoopConfig(airspeed_cmd_m_s=15.0), L=L, beta=beta,
                           direction=direction)
    for w in np.linspace(0.0, 2 * math.pi, 13):
        chi = law.field(curve.f(w), w)
        d1 = curve.df(w)
        assert np.allclose(chi[:3], direction * L ** 3 * beta * d1, rtol=1e-12, atol=1e-18)
        assert chi[3] == pytest.approx(direction * L ** 3)
    # through the law: vehicle on f(w0) flying along the field at V_g; after dt the
    # virtual point has moved by f'(w) dw = the vehicle's horizontal displacement
    w0, vg, dt = 1.0, 15.0, 0.01
    d1 = curve.df(w0)
    vel = direction * vg * d1 / math.hypot(d1[0], d1[1])
    law = ParametricGvfLaw(curve, outer=OuterLoopConfig(airspeed_cmd_m_s=15.0), w0=w0, direction=direction)
    out = law.step(_state(0.0, curve.f(w0), vel))
    assert out.diagnostics.tracking_error == pytest.approx(0.0, abs=1e-9)
    assert abs(out.diagnostics.course_error_rad) < 1e-9
    assert out.diagnostics.singular is False
    climb = -vel[2]
    assert out.command.flight_path_rad == pytest.approx(
        max(-law.outer.flight_path_limit_rad, min(law.outer.flight_path_limit_rad, math.atan2(climb, vg))))
    law.step(_state(dt, curve.f(w0) + vel * dt, vel))
    assert np.allclose(d1 * (law.w - w0), vel * dt, rtol=1e-9, atol=1e-12)
    assert law.extra_values()["pgvf"][0] == law.w
    assert np.allclose(law.extra_values()["pgvf"][1:], curve.f(law.w))


def test_w_initialised_to_nearest_point_and_polyline():
    c = Figure8_3D((0.0, 0.0, -60.0), 120.0, 50.0, 6.0)
    law = ParametricGvfLaw(c, outer=OuterLoopConfig())
    target = c.f(2.0)
    normal = np.cross(c.df(2.0), [0.0, 0.0, 1.0])
    law.step(_state(0.0, target + 5.0 * normal / np.linalg.norm(normal), (10.0, 0.0, 0.0)))
    assert law.w == pytest.approx(2.0, abs=1e-6)
    poly = law.polyline_ned(2.0)
    seg = np.linalg.norm(np.diff(poly, axis=0), axis=1)
    assert np.allclose(poly[0], poly[-1]) and seg.max() < 2.05 and seg.min() > 1.8
    assert law.extra_channels == {"pgvf": ("w", "target_north_m", "target_east_m", "target_down_m")}


# ------------------------------------------------------------------ flight

def _figure8_closed_form(center, half_length, half_width, amplitude, n=8000):
    """Dense points of the figure-8 x = (L sin w, W sin 2w), down = d_c - A cos 2w (the
    curve's definition, written out here independently of Figure8_3D), (n, 3) NED."""
    w = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    return np.stack([center[0] + half_length * np.sin(w), center[1] + half_width * np.sin(2 * w),
                     center[2] - amplitude * np.cos(2 * w)], axis=1)


def _distance_to_curve(points, dense):
    out = np.empty(len(points))
    for i in range(0, len(points), 200):
        p = points[i:i + 200]
        d2 = np.sum((p[:, None, :] - dense[None, :, :]) ** 2, axis=2)
        out[i:i + 200] = np.sqrt(d2.min(axis=1))
    return out


def test_figure8_3d_flown_through_the_self_intersection_on_the_reduced_model():
    """Va 15 m/s, guidance and physics at 60 Hz, no wind, start 100 m off the curve.
    After convergence the 3-D distance to the curve (its closed form sampled ~0.1 m apart,
    not the curve object) stays small for two full laps (four passes through the
    same-altitude crossing); w increases monotonically; no singular step; chi_4 stays
    within 3 % of L^3 (no sign change, no mode switch).  Bounds: ~2-3x the figures flown."""
    va, dt = 15.0, 1.0 / 60.0
    curve = Figure8_3D((0.0, 0.0, -60.0), 120.0, 50.0, 6.0)
    law = ParametricGvfLaw(curve, outer=OuterLoopConfig(airspeed_cmd_m_s=va))
    start = np.array(curve.f(0.8)) + np.array([-100.0 * math.sin(0.6), 100.0 * math.cos(0.6), 0.0])
    start_dist = _distance_to_curve(start[None, :], curve.sample(20000))[0]
    assert start_dist > 60.0
    model = ReducedOrderModel(ReducedParams(airspeed_trim_m_s=va), north_m=start[0], east_m=start[1],
                              altitude_m=-start[2], heading_rad=math.pi, airspeed_m_s=va)
    t_conv = 25.0
    n = int((t_conv + 105.0) / dt)
    pos, ws, chi4 = np.empty((n, 3)), np.empty(n), np.empty(n)
    for i in range(n):
        st = model.state()
        out = law.step(st)
        assert not out.diagnostics.singular
        assert out.command.is_finite()
        model.step(out.command, dt)
        pos[i] = (st.north_m, st.east_m, st.down_m)
        ws[i], chi4[i] = law.w, law.last_chi[3]
    after = slice(int(t_conv / dt), n)
    w_after = ws[after]
    assert w_after[-1] - w_after[0] >= 4 * math.pi              # two full laps
    assert np.all(np.diff(w_after) > 0)                          # monotonic after convergence
    # measured chi4 / L^3 in [0.991, 1.002] after convergence
    assert np.all(chi4[after] > 0.97 * law.L ** 3) and np.all(chi4[after] < 1.03 * law.L ** 3)
    dense = _figure8_closed_form((0.0, 0.0, -60.0), 120.0, 50.0, 6.0)   # samples ~0.1 m apart
    assert np.allclose(curve.sample(8000)[:1], dense[:1], atol=1e-9)
    dist = _distance_to_curve(pos[after][::2], dense)
    assert dist.max() < 2.0                                       # measured 0.91 m
    assert np.sqrt(np.mean(dist ** 2)) < 1.2                      # measured 0.58 m
    print(f"pgvf figure-8: max {dist.max():.2f} m, rms {np.sqrt(np.mean(dist ** 2)):.2f} m, "
          f"min dw/step {np.diff(ws).min():.2e} (approach), chi4/L^3 after in [{chi4[after].min() / law.L ** 3:.3f}, "
          f"{chi4[after].max() / law.L ** 3:.3f}], min chi4/L^3 overall {chi4.min() / law.L ** 3:.3f}")
    # both crossing passes, twice: w passes a multiple of pi at the crossing point
    cross = np.array([0.0, 0.0, -60.0 - 6.0])      # w = 0 and pi: (0, 0), down d_c - A
    assert np.allclose(curve.crossing_ned_m[0], cross)
    passes = [m for m in range(int(w_after[0] // math.pi) + 1, int(w_after[-1] // math.pi) + 1)]
    assert len(passes) >= 4 and {m % 2 for m in passes} == {0, 1}
    for m in passes:
        i = int(np.argmax(w_after >= m * math.pi))
        assert np.linalg.norm(pos[after][i] - cross) < 1.5       # measured 0.53-0.56 m

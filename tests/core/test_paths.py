"""Every implicit path: analytic gradient and Hessian agree with finite differences."""

import math

import numpy as np
import pytest

from uavguide.errors import PathError
from uavguide.paths import Expression, MovingFrame, build_path
from uavguide.paths.spec import path_from_spec

SPECS = {
    "line": {"type": "line", "point_m": [10, -5], "angle_deg": 35},
    "circle": {"type": "circle", "center_m": [3, 4], "radius_m": 80},
    "ellipse": {"type": "ellipse", "center_m": [-10, 20], "semi_major_m": 120, "semi_minor_m": 60,
                "rotation_deg": 30},
    "sinusoid": {"type": "sinusoid", "amplitude_m": 50, "omega_rad_m": 0.0251},
    "cassini": {"type": "cassini", "a_m": 1.1, "c_m": 1.09},
    "figure8": {"type": "figure8", "half_length_m": 150, "half_width_m": 60},
    "expression": {"type": "expression", "expression": "(x/100)**4 + (y/100)**4 - 1 + sin(x/30)*y/500"},
}
SCALE = {"cassini": 1.5}


def _fd(curve, x, y, h):
    """Central differences of phi (gradient) and of the analytic gradient (Hessian)."""
    phi = lambda a, b: curve.eval(a, b)[0]
    grad = lambda a, b: np.array(curve.eval(a, b)[1:3], float)
    gx = (phi(x + h, y) - phi(x - h, y)) / (2 * h)
    gy = (phi(x, y + h) - phi(x, y - h)) / (2 * h)
    dgx = (grad(x + h, y) - grad(x - h, y)) / (2 * h)
    dgy = (grad(x, y + h) - grad(x, y - h)) / (2 * h)
    # also second differences of phi itself, independent of the analytic gradient
    f0 = phi(x, y)
    hxx2 = (phi(x + h, y) - 2 * f0 + phi(x - h, y)) / h ** 2
    hyy2 = (phi(x, y + h) - 2 * f0 + phi(x, y - h)) / h ** 2
    hxy2 = (phi(x + h, y + h) - phi(x + h, y - h) - phi(x - h, y + h) + phi(x - h, y - h)) / (4 * h * h)
    return gx, gy, dgx, dgy, (hxx2, hxy2, hyy2)


@pytest.mark.parametrize("name", sorted(SPECS))
def test_gradient_and_hessian_match_finite_differences(name):
    curve = build_path(SPECS[name])
    s = SCALE.get(name, 200.0)
    rng = np.random.default_rng(1)
    h = 1e-4 * s
    for x, y in rng.uniform(-s, s, (25, 2)):
        x, y = float(x), float(y)
        phi, px, py, hxx, hxy, hyy = curve.eval(x, y)
        gx, gy, dgx, dgy, (hxx2, hxy2, hyy2) = _fd(curve, x, y, h)
        gscale = max(1.0, abs(px), abs(py))
        assert px == pytest.approx(gx, rel=1e-6, abs=1e-7 * gscale)
        assert py == pytest.approx(gy, rel=1e-6, abs=1e-7 * gscale)
        hscale = max(1e-3, abs(hxx), abs(hyy), abs(hxy))
        assert hxx == pytest.approx(dgx[0], rel=1e-5, abs=1e-6 * hscale)
        assert hxy == pytest.approx(dgx[1], rel=1e-5, abs=1e-6 * hscale)
        assert hxy == pytest.approx(dgy[0], rel=1e-5, abs=1e-6 * hscale)
        assert hyy == pytest.approx(dgy[1], rel=1e-5, abs=1e-6 * hscale)
        for a, b in zip((hxx, hxy, hyy), (hxx2, hxy2, hyy2)):
            assert a == pytest.approx(b, rel=1e-3, abs=1e-3 * hscale)


@pytest.mark.parametrize("name", sorted(SPECS))
def test_array_and_scalar_evaluation_agree(name):
    curve = build_path(SPECS[name])
    s = SCALE.get(name, 200.0)
    xy = np.random.default_rng(2).uniform(-s, s, (40, 2))
    arr = curve.eval(xy[:, 0], xy[:, 1])
    for i, (x, y) in enumerate(xy):
        sc = curve.eval(float(x), float(y))
        for a, b in zip(arr, sc):
            assert np.broadcast_to(a, (40,))[i] == pytest.approx(b, rel=1e-12, abs=1e-12)


def test_known_values():
    assert build_path(SPECS["line"]).eval(10.0, -5.0)[0] == pytest.approx(0.0)
    c = build_path({"type": "circle", "radius_m": 80})
    assert c.eval(90.0, 0.0)[0] == pytest.approx((90 ** 2 - 80 ** 2) / 160)
    # Lissajous parametrisation lies on the figure-8
    f8 = build_path(SPECS["figure8"])
    t = np.linspace(0, 2 * np.pi, 50)
    assert np.max(np.abs(f8.eval(150 * np.sin(t), 120 * np.sin(t) * np.cos(t))[0])) < 1e-9
    # Cassini points: seed's a = 1.1, c = 1.09 crosses the x axis at sqrt(a^2 + c^2)
    cas = build_path(SPECS["cassini"])
    assert cas.eval(math.sqrt(1.1 ** 2 + 1.09 ** 2), 0.0)[0] == pytest.approx(0.0, abs=1e-12)


def _param_points(name, t):
    """Points of each curve from its parametrisation, written out here (closed forms
    independent of the implicit functions): x(t), y(t) and the tangent (x'(t), y'(t))."""
    if name == "line":
        a = math.radians(35)
        return (10 + t * math.cos(a), -5 + t * math.sin(a), np.full_like(t, math.cos(a)),
                np.full_like(t, math.sin(a)))
    if name == "circle":
        return 3 + 80 * np.cos(t), 4 + 80 * np.sin(t), -80 * np.sin(t), 80 * np.cos(t)
    if name == "ellipse":
        r = math.radians(30)
        u, v, du, dv = 120 * np.cos(t), 60 * np.sin(t), -120 * np.sin(t), 60 * np.cos(t)
        return (-10 + u * math.cos(r) - v * math.sin(r), 20 + u * math.sin(r) + v * math.cos(r),
                du * math.cos(r) - dv * math.sin(r), du * math.sin(r) + dv * math.cos(r))
    if name == "sinusoid":       # x = A sin(omega y), parametrised by y = t
        return (50 * np.sin(0.0251 * t), t, 50 * 0.0251 * np.cos(0.0251 * t), np.ones_like(t))
    if name == "figure8":        # Lissajous (L sin t, 2 W sin t cos t)
        return (150 * np.sin(t), 120 * np.sin(t) * np.cos(t), 150 * np.cos(t), 120 * np.cos(2 * t))
    raise KeyError(name)


@pytest.mark.parametrize("name", ["line", "circle", "ellipse", "sinusoid", "figure8"])
def test_zero_set_and_normal_match_the_parametrisation(name):
    """Independent oracle: points of the closed-form parametrisation lie on phi = 0 and the
    analytic gradient there is normal to the parametrised tangent (measured: |phi| <= 4e-14,
    |cos(grad, tangent)| <= 6e-16; bounds 1e-9 are absolute floors)."""
    curve = build_path(SPECS[name])
    t = np.linspace(-3.0, 3.0, 61) if name != "line" else np.linspace(-300.0, 300.0, 61)
    if name == "sinusoid":
        t = np.linspace(-400.0, 400.0, 61)
    x, y, dx, dy = _param_points(name, t)
    phi, gx, gy = (np.broadcast_to(v, t.shape) for v in curve.eval(x, y)[:3])
    assert np.max(np.abs(phi)) < 1e-9
    gn = np.hypot(gx, gy)
    keep = gn > 1e-6                     # the figure-8's crossing (0, 0) has grad phi = 0
    cosang = (gx * dx + gy * dy)[keep] / (gn[keep] * np.hypot(dx, dy)[keep])
    assert np.max(np.abs(cosang)) < 1e-9


def test_line_and_circle_phi_are_the_closed_form_distances():
    """Line: phi is the signed distance d x (p - p0) (2-D cross product with the unit
    direction d; positive on the side d rotated by +90 deg).  Circle: on the curve grad phi
    is the unit outward normal, and near it phi ~ r - R with the closed-form defect
    |phi - (r - R)| = (r - R)^2 / (2R)."""
    rng = np.random.default_rng(4)
    line = build_path(SPECS["line"])
    a = math.radians(35)
    d = np.array([math.cos(a), math.sin(a)])
    for x, y in rng.uniform(-300, 300, (30, 2)):
        rel = np.array([x - 10.0, y + 5.0])
        assert line.eval(float(x), float(y))[0] == pytest.approx(d[0] * rel[1] - d[1] * rel[0], abs=1e-9)
    circle = build_path(SPECS["circle"])
    for th in np.linspace(0.0, 2 * math.pi, 13):
        for dr in (-5.0, 0.0, 0.5, 7.0):
            x, y = 3 + (80 + dr) * math.cos(th), 4 + (80 + dr) * math.sin(th)
            phi, gx, gy = circle.eval(x, y)[:3]
            assert abs(phi - dr) <= dr ** 2 / 160.0 + 1e-9
            if dr == 0.0:
                assert np.allclose([gx, gy], [math.cos(th), math.sin(th)], atol=1e-12)


def test_moving_frame_round_trip_and_motion():
    f = MovingFrame(37.53, 73.0, 1.0, -2.0, math.radians(-90))
    n, e = np.array([0.0, 10.0, -5.0]), np.array([1.0, 2.0, 3.0])
    x, y = f.to_path(n, e, 4.0)
    n2, e2 = f.to_world(x, y, 4.0)
    assert np.allclose(n2, n) and np.allclose(e2, e)
    # rotation -90 deg: the frame's x axis points West
    x, y = f.to_path(37.53, 73.0 - 10.0, 0.0)
    assert (x, y) == pytest.approx((10.0, 0.0))


@pytest.mark.parametrize("bad", ["__import__('os').system('true')", "x.__class__", "open('f')",
                                 "lambda: x", "[x, y]", "z + 1", "", "2 + 3"])
def test_expression_rejects_hostile_or_meaningless_text(bad):
    with pytest.raises(PathError):
        Expression(bad)


def test_bad_parameters_raise_path_errors():
    with pytest.raises(PathError, match="radius_m"):
        build_path({"type": "circle", "radius_m": -1})
    with pytest.raises(PathError, match="unknown path type"):
        build_path({"type": "spline"})
    with pytest.raises(PathError, match="direction"):
        path_from_spec({"type": "circle", "radius_m": 5, "direction": 0})

"""The angle helpers (uavguide/geometry/angles.py) against math's own: the array twin of
wrap_pi_exact must give math.remainder's numbers bit for bit (the batched kernel's flights are
the single loop's), and wrap_pi_array must stay within rounding of it."""

from __future__ import annotations

import math

import numpy as np

from uavguide.geometry.angles import wrap_pi, wrap_pi_array, wrap_pi_exact, wrap_pi_exact_array


def _angles() -> np.ndarray:
    rng = np.random.default_rng(4)
    edges = [0.0, -0.0, math.pi, -math.pi, 3 * math.pi, -3 * math.pi, 5 * math.pi, 2 * math.pi,
             math.nextafter(math.pi, 4.0), math.nextafter(-math.pi, -4.0), 1e-300, 7.0, -7.0, 1e6, -1e9]
    return np.concatenate([rng.uniform(-60.0, 60.0, 100_000), rng.uniform(-4.0, 4.0, 10_000), edges])


def test_the_exact_array_wrap_is_math_remainder_bit_for_bit():
    x = _angles()
    want = np.array([math.remainder(v, 2 * math.pi) for v in x])
    got = wrap_pi_exact_array(x)
    assert np.array_equal(got, want)                          # ties at +-3 pi included
    assert np.array_equal(np.signbit(got), np.signbit(want))  # -0.0 stays -0.0
    assert [wrap_pi_exact(v) for v in x[-15:]] == list(want[-15:])
    inside = np.linspace(-math.pi, math.pi, 101)
    assert wrap_pi_exact_array(inside) is inside              # nothing to wrap: the array itself
    assert np.isnan(wrap_pi_exact_array(np.array([1.0, math.nan, 9.0]))[1])


def test_the_array_wrap_is_wrap_pi_to_rounding():
    x = _angles()
    got = wrap_pi_array(x)
    assert np.all((got > -math.pi) & (got <= math.pi))
    assert np.max(np.abs(got - np.array([wrap_pi(v) for v in x]))) < 1e-12
    # the same angle as the exact remainder, to the rounding of x + pi (up to 60 rad here):
    # differences taken on the circle (pi and -pi are one angle)
    small = np.abs(x) <= 60.0
    exact = np.array([math.remainder(v, 2 * math.pi) for v in x[small]])
    on_circle = np.array([math.remainder(d, 2 * math.pi) for d in got[small] - exact])
    assert 0.0 < np.max(np.abs(on_circle)) < 1e-13          # not exact, but within rounding

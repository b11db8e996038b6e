"""uavguide.geometry.rotations: round trips, the array version, and pymavlink's conventions."""

import math

import numpy as np
import pytest

from uavguide.geometry.rotations import (
    euler_to_quaternion,
    quaternion_multiply,
    quaternion_to_euler,
    quaternion_to_euler_arrays,
)


def _attitudes(n=300, seed=3):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-math.pi, math.pi, n),
                            rng.uniform(-0.49 * math.pi, 0.49 * math.pi, n),   # away from gimbal lock
                            rng.uniform(-math.pi, math.pi, n)])


def test_round_trip_scalar_and_arrays():
    att = _attitudes()
    qs = np.array([euler_to_quaternion(*a) for a in att])
    assert np.allclose(np.linalg.norm(qs, axis=1), 1.0, atol=1e-15)
    back = np.array([quaternion_to_euler(q) for q in qs])
    assert np.allclose(back, att, atol=1e-12)
    r, p, y = quaternion_to_euler_arrays(qs[:, 0], qs[:, 1], qs[:, 2], qs[:, 3])
    assert np.allclose(np.column_stack([r, p, y]), back, atol=1e-14)


def test_matches_pymavlink():
    quaternion = pytest.importorskip("pymavlink.quaternion")
    for roll, pitch, yaw in _attitudes():
        ours = np.array(euler_to_quaternion(roll, pitch, yaw))
        theirs = np.asarray(quaternion.Quaternion([roll, pitch, yaw]).q, dtype=float)
        assert np.allclose(ours, theirs, atol=1e-12)
        euler = quaternion.Quaternion(list(ours)).euler
        assert np.allclose(quaternion_to_euler(ours), euler, atol=1e-9)


def test_bad_quaternions():
    with pytest.raises(ValueError):
        quaternion_to_euler((0.0, 0.0, 0.0, 0.0))
    r, p, y = quaternion_to_euler_arrays([0.0, math.nan, 2.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    assert np.isnan(r[:2]).all() and np.isnan(p[:2]).all() and np.isnan(y[:2]).all()
    assert (r[2], p[2], y[2]) == (0.0, 0.0, 0.0)            # normalised first


def test_multiply_composes_rotations():
    a, b = euler_to_quaternion(0.0, 0.0, 0.3), euler_to_quaternion(0.0, 0.0, 0.4)
    assert np.allclose(quaternion_multiply(a, b), euler_to_quaternion(0.0, 0.0, 0.7), atol=1e-15)
    assert quaternion_multiply((1.0, 0.0, 0.0, 0.0), b) == b

"""Attitude quaternions and Z-Y-X Euler angles, one definition each.

Conventions (MAVLink's and PX4's): a quaternion is Hamilton (w, x, y, z), the attitude of the
body frame FRD in NED, i.e. the rotation taking body-frame vectors to NED; the Euler angles are
Z-Y-X (yaw, then pitch, then roll), in radians.  :func:`euler_to_quaternion` and
:func:`quaternion_to_euler` are the scalar pair (the link, the log), and
:func:`quaternion_to_euler_arrays` the array version (replayed logs), with the same formulas.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from uavguide.geometry.arrays import FloatArray

if TYPE_CHECKING:                 # numpy.typing costs about 0.2 s to import: annotations only
    import numpy.typing as npt

__all__ = ["euler_to_quaternion", "quaternion_multiply", "quaternion_to_euler", "quaternion_to_euler_arrays"]


def euler_to_quaternion(roll_rad: float, pitch_rad: float, yaw_rad: float) -> tuple[float, float, float, float]:
    """(w, x, y, z) of the Z-Y-X Euler attitude yaw, pitch, roll (body FRD in NED)."""
    cr, sr = math.cos(0.5 * roll_rad), math.sin(0.5 * roll_rad)
    cp, sp = math.cos(0.5 * pitch_rad), math.sin(0.5 * pitch_rad)
    cy, sy = math.cos(0.5 * yaw_rad), math.sin(0.5 * yaw_rad)
    return (cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy)


def quaternion_to_euler(q: Iterable[float]) -> tuple[float, float, float]:
    """(roll, pitch, yaw) in radians of a (w, x, y, z) quaternion (normalised here; ValueError
    for a zero or non-finite one)."""
    w, x, y, z = (float(v) for v in q)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if not n > 0 or not math.isfinite(n):
        raise ValueError("quaternion has zero or non-finite norm")
    w, x, y, z = w / n, x / n, y / n, z / n
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def quaternion_to_euler_arrays(w: npt.ArrayLike, x: npt.ArrayLike, y: npt.ArrayLike, z: npt.ArrayLike
                               ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """:func:`quaternion_to_euler` for arrays of (w, x, y, z): (roll, pitch, yaw) arrays in rad,
    normalised here, NaN for a zero (norm <= 1e-9) or non-finite quaternion."""
    qw, qx, qy, qz = (np.asarray(v, dtype=float) for v in (w, x, y, z))
    n = np.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    with np.errstate(invalid="ignore", divide="ignore"):
        good = np.isfinite(n) & (n > 1e-9)
        n = np.where(good, n, np.nan)
        qw, qx, qy, qz = qw / n, qx / n, qy / n, qz / n
        roll = np.arctan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
        pitch = np.arcsin(np.clip(2.0 * (qw * qy - qz * qx), -1.0, 1.0))
        yaw = np.arctan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    return roll, pitch, yaw


def quaternion_multiply(a: Sequence[float], b: Sequence[float]) -> tuple[float, float, float, float]:
    """Hamilton product a b of (w, x, y, z) quaternions (b's rotation first, then a's)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)

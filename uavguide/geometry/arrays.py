"""Array type aliases for the numpy seams (typing only, no runtime behaviour)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Union

import numpy as np
import numpy.typing as npt

__all__ = ["FloatArray", "Vec3Like"]

#: a numpy array of float64 (any shape; the shape is stated in the docstrings)
FloatArray = npt.NDArray[np.float64]
#: a 3-vector given as a numpy array or a sequence of three numbers
Vec3Like = Union[FloatArray, Sequence[float]]

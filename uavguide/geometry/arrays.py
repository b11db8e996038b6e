"""Array type aliases for the numpy seams (typing only, no runtime behaviour)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Union

import numpy as np

__all__ = ["FloatArray", "Vec3Like"]

if TYPE_CHECKING:
    import numpy.typing as npt

    #: a numpy array of float64 (any shape; the shape is stated in the docstrings)
    FloatArray = npt.NDArray[np.float64]
else:
    # at run time plain ndarray: numpy.typing costs about 0.2 s to import, and these names only
    # ever stand in annotations and casts
    FloatArray = np.ndarray
#: a 3-vector given as a numpy array or a sequence of three numbers
Vec3Like = Union[FloatArray, Sequence[float]]

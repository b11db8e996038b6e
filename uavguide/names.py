"""The sets of names the package accepts, each listed once (the schemas, the CLI choices, the
builders and the metrics derive theirs from these).

* aircraft models: ``ModelName`` (for type hints and pydantic fields) and ``MODEL_NAMES``;
  the SITL vehicle flies the subset ``SITL_MODEL_NAMES`` (the unicycle has no attitude to
  report), and so does ``uavguide replay --refly`` (a replayed law's attitude commands);
* path types: 2-D implicit curves ``PATH_TYPES_2D`` and 3-D paths ``PATH_TYPES_3D``.
"""

from __future__ import annotations

from typing import Literal, get_args

ModelName = Literal["jsbsim", "reduced", "unicycle"]
MODEL_NAMES: tuple[str, ...] = get_args(ModelName)
SitlModelName = Literal["jsbsim", "reduced"]
SITL_MODEL_NAMES: tuple[str, ...] = get_args(SitlModelName)

PathType2D = Literal["line", "circle", "ellipse", "sinusoid", "cassini", "figure8", "expression"]
PATH_TYPES_2D: tuple[str, ...] = get_args(PathType2D)
PathType3D = Literal["primitives", "waypoints", "parametric"]
PATH_TYPES_3D: tuple[str, ...] = get_args(PathType3D)

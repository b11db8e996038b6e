"""The singularity-free parametric GVF of Yao et al. (``uavguide.guidance.pgvf``;
docs/pgvf.md): its mission gains.

Left out: L and beta are the paper's (0.1, 0.01), the three k scaled to the curve so that the
field turns 45 degrees towards it at 30 m (``guidance.pgvf.scaled_gains``), k_psi 1/s.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Literal

from uavguide.laws.base import LawConfig, path_as, register, resolved
from uavguide.mission.fields import Positive

if TYPE_CHECKING:
    from uavguide.mission.schema import Mission


@register
class PgvfConfig(LawConfig):
    """pgvf (Yao et al.): L, beta, k (three gains), k_psi (left out: the law's defaults)."""

    path_types = ("parametric",)
    summary = "singularity-free GVF on parametric 3-D curves (Yao et al.)"

    law: Literal["pgvf"] = "pgvf"
    L: Positive | None = None
    beta: Positive | None = None
    k: tuple[Positive, Positive, Positive] | None = None
    k_psi: Positive | None = None

    def resolve(self, mission: Mission) -> "PgvfConfig":
        from uavguide.guidance.pgvf import PAPER_BETA, PAPER_L, scaled_gains
        from uavguide.mission.schema import ParametricPath
        from uavguide.paths.parametric3d import build_parametric

        L = self.L if self.L is not None else PAPER_L
        beta = self.beta if self.beta is not None else PAPER_BETA
        k = self.k if self.k is not None else scaled_gains(build_parametric(path_as(mission, ParametricPath).curve),
                                                                L=L, beta=beta)
        return self.model_copy(update={"L": L, "beta": beta, "k": tuple(float(v) for v in k),
                                       "k_psi": self.k_psi if self.k_psi is not None else 1.0})

    def build(self, mission: Mission, outer: Any, initial: Any = None):
        from uavguide.guidance.pgvf import ParametricGvfLaw
        from uavguide.mission.schema import ParametricPath
        from uavguide.paths.parametric3d import build_parametric

        return ParametricGvfLaw(build_parametric(path_as(mission, ParametricPath).curve), outer=outer,
                                L=resolved(self.L), beta=resolved(self.beta), k=self.k, k_psi=resolved(self.k_psi))

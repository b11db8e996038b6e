"""Frenet-Serret virtual-target path following (Satici, Tick, Shen and Gans; the law in
``uavguide.guidance.frenet_serret``; docs/frenet_serret.md): its mission gains, on any path
kind through the path-query interface (``uavguide.paths.query``, built as NPFG builds it).

The paper gives no gains (its Theorem 1 asks lambda2, lambda3 > 0 and lambda3 / lambda2 <= u10).
The defaults are chosen for an 11.5 m/s airframe: length scale L = 60 m, lambda2 = 3.5,
lambda3 = 0.3 1/s, capture angle 60 deg.  Linearised on a line the cross-track error obeys
x2_ddot + lambda2 (v / L) x2_dot + (v / L) x2 = 0 (seconds as the paper's time unit): at
11.5 m/s a natural period 2 pi sqrt(L / v) = 14.4 s (about L1's 17 s) and damping
lambda2 sqrt(v / L) / 2 = 0.77.  lambda3 / lambda2 = 0.086 1/s <= v / L holds down to a
ground speed of 5.1 m/s (11.5 m/s airspeed into 6.4 m/s of head wind).  A mission whose
gains break the condition at the airframe's airspeed is refused.  Paths on a moving frame
are refused (the law has no frame-velocity term).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import Field

from uavguide.laws.base import LawConfig, register
from uavguide.mission.fields import FieldProblems, Num, Positive
from uavguide.names import PATH_TYPES_2D, PATH_TYPES_3D

if TYPE_CHECKING:
    from uavguide.mission.schema import Mission


@register
class FrenetSerretConfig(LawConfig):
    """frenet_serret (Satici et al., Theorem 1): lambda2 (3.5), lambda3_1_s (0.3), length_scale_m
    (60: the paper's law in units of L), capture_angle_deg (60; null: the paper's unclamped law)."""

    path_types = PATH_TYPES_2D + PATH_TYPES_3D
    summary = "Frenet-Serret virtual-target path following with a moving point on the curve (Satici et al.)"

    law: Literal["frenet_serret"] = "frenet_serret"
    lambda2: Positive = 3.5
    lambda3_1_s: Positive = 0.3
    length_scale_m: Positive = 60.0
    capture_angle_deg: Annotated[Num, Field(gt=0, le=90)] | None = 60.0

    def resolve(self, mission: Mission) -> "FrenetSerretConfig":
        problems = []
        va = mission.airframe.airspeed_m_s
        if self.lambda3_1_s / self.lambda2 > va / self.length_scale_m:
            problems.append((("guidance", "lambda3_1_s"),
                             (f"lambda3 / lambda2 = {self.lambda3_1_s / self.lambda2:.4g} 1/s exceeds airspeed / "
                              f"length_scale = {va / self.length_scale_m:.4g} 1/s (the stability condition of "
                              "Satici et al.'s Theorem 1)")))
        if problems:
            raise FieldProblems(problems)
        return self

    def build(self, mission: Mission, outer: Any, initial: Any = None):
        from uavguide.guidance.frenet_serret import FrenetSerretLaw
        from uavguide.laws.npfg import path_query_for

        cap = None if self.capture_angle_deg is None else math.radians(self.capture_angle_deg)
        return FrenetSerretLaw(path_query_for(mission, initial), outer=outer, lambda2=self.lambda2,
                               lambda3_1_s=self.lambda3_1_s, length_scale_m=self.length_scale_m,
                               capture_angle_rad=cap,
                               path_is_3d=mission.path.type in PATH_TYPES_3D)

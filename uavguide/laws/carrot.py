"""Carrot chasing (``uavguide.guidance.carrot``; docs/carrot.md): its mission gains, on any path
kind through the path-query interface (``uavguide.paths.query``, built by
``uavguide.laws.npfg.path_query_for``).

Defaults, scaled to the airframe (Va the airspeed, R_min = Va^2 / (g tan(roll limit)) the
minimum turn radius, 13.5 m at 11.5 m/s and 45 deg):

* ``look_ahead_m`` delta = ``LOOK_AHEAD_TURN_RADII`` R_min = 2 R_min (27.0 m).  With the
  default gain this makes kappa = g tan(roll limit) / Va, the turn rate at the roll limit:
  course errors up to 1 rad are flown without saturating the roll.  A shorter carrot cuts
  curves less (the chord error grows as delta^2) but needs a faster course loop;
* ``gain_1_s`` kappa = 2 Va / delta (0.85 1/s).  Linearised about a line, the cross-track
  error then obeys e'' + kappa e' + (kappa V / delta) e = 0, damping 1/sqrt(2).  In still air
  the carrot on a circle of radius R is seen delta / (2 R) inside the tangent (the inscribed
  angle), and kappa times that is exactly the turn rate Va / R that holds the circle;
* ``ground_speed_scheduled`` (true): kappa is multiplied by V_g / Va (within [0.5, 2]).  This
  keeps both properties over the ground in wind: the damping stays 1/sqrt(2), and on a
  circle the course rate is V_g / R (docs/carrot.md).

Paths on a moving frame are refused (the law has no frame-velocity term).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Literal

from uavguide.geometry.turns import turn_radius_m
from uavguide.laws.base import LawConfig, register, resolved
from uavguide.mission.fields import Positive
from uavguide.names import PATH_TYPES_2D, PATH_TYPES_3D

if TYPE_CHECKING:
    from uavguide.mission.schema import Mission

LOOK_AHEAD_TURN_RADII = 2.0


@register
class CarrotConfig(LawConfig):
    """carrot (Tsourdos, Shanmugavel and White; Sujit, Saripalli and Sousa): look_ahead_m (2 minimum
    turn radii), gain_1_s (2 Va / look_ahead_m), ground_speed_scheduled (true)."""

    path_types = PATH_TYPES_2D + PATH_TYPES_3D
    summary = ("carrot chasing: steer the course at a virtual target a look-ahead ahead along the path "
               "(Tsourdos et al. 2011)")

    law: Literal["carrot"] = "carrot"
    look_ahead_m: Positive | None = None
    gain_1_s: Positive | None = None
    ground_speed_scheduled: bool = True

    def resolve(self, mission: Mission) -> "CarrotConfig":
        from uavguide.guidance.carrot import carrot_gain_1_s

        af = mission.airframe
        delta = self.look_ahead_m
        if delta is None:
            delta = LOOK_AHEAD_TURN_RADII * turn_radius_m(af.airspeed_m_s, af.roll_limit_rad)
        gain = self.gain_1_s if self.gain_1_s is not None else carrot_gain_1_s(af.airspeed_m_s, delta)
        return self.model_copy(update={"look_ahead_m": delta, "gain_1_s": gain})

    def build(self, mission: Mission, outer: Any, initial: Any = None):
        from uavguide.guidance.carrot import CarrotLaw
        from uavguide.laws.npfg import path_query_for

        return CarrotLaw(path_query_for(mission, initial), outer=outer, look_ahead_m=resolved(self.look_ahead_m),
                         gain_1_s=resolved(self.gain_1_s), ground_speed_scheduled=self.ground_speed_scheduled,
                         path_is_3d=mission.path.type in PATH_TYPES_3D)

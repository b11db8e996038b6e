"""Bang-bang path tracking with a landing curve (Koh and Cho, Mechatronics 1994 / J. Intelligent
and Robotic Systems 1999; the law in ``uavguide.guidance.bang_bang``; docs/bang_bang.md): its
mission gains, on any path kind through the path query (built as NPFG builds it,
``uavguide.laws.npfg.path_query_for``).

Every gain left out is filled in for the mission's airframe and wind (``resolve``):

* ``turn_rate_max_rad_s`` (the paper's omega_max): g tan(phi_max) / V_a, the roll-limited turn
  rate (0.853 rad/s at 45 deg and 11.5 m/s);
* ``turn_accel_max_rad_s2`` (alpha_max): ``turn_accel_margin`` x g phi_dot_max / V_a, the turn
  acceleration the roll-rate limit allows at wings level (d(psi_dot)/dt = g (1 + tan^2 phi)
  phi_dot / V_a is smallest there); margin 0.1 (0.268 rad/s^2 at 180 deg/s and 11.5 m/s: the
  bank ramped at 18 deg/s).  The bang-bang law assumes the turn rate follows its command at
  once; the autopilot's roll loop lags it (about 0.3 s on the reduced model), which leaves a
  small limit cycle about the path whose size grows with alpha_max (docs/bang_bang.md:
  0.09 m on a line at 0.1, 0.23 m at 0.25, 1.9 m at 1), while the capture time hardly changes;
* ``design_ground_speed_m_s`` (the paper's v_t for the coefficient): V_a + the mean wind
  speed, the largest ground speed (down-wind);
* ``landing_coefficient_1_m2`` (C_x): the largest value satisfying both of the paper's
  conditions (eqs. 19a, 19b) at that speed, with the course-rate limits there
  (omega_max and alpha_max times V_a / V_g, the down-wind course rate per heading rate).

Paths on a moving frame are refused (the law has no frame-velocity term).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import Field

from uavguide.geometry.constants import G_M_S2
from uavguide.laws.base import LawConfig, register, resolved
from uavguide.mission.fields import Num, Positive
from uavguide.names import PATH_TYPES_2D, PATH_TYPES_3D

if TYPE_CHECKING:
    from uavguide.mission.schema import Mission

DEFAULT_TURN_ACCEL_MARGIN = 0.1


@register
class BangBangConfig(LawConfig):
    """bang_bang (Koh and Cho): landing_coefficient_1_m2 (null: the largest the paper's
    conditions allow), turn_rate_max_rad_s (null: g tan(roll limit) / V_a),
    turn_accel_max_rad_s2 (null: turn_accel_margin (0.1) x g roll-rate limit / V_a),
    design_ground_speed_m_s (null: V_a + the mean wind)."""

    path_types = PATH_TYPES_2D + PATH_TYPES_3D
    summary = ("Bang-bang turn-rate tracking of a cubic landing curve under turn rate and acceleration limits "
               "(Koh and Cho)")

    law: Literal["bang_bang"] = "bang_bang"
    landing_coefficient_1_m2: Positive | None = None
    turn_rate_max_rad_s: Positive | None = None
    turn_accel_max_rad_s2: Positive | None = None
    turn_accel_margin: Annotated[Num, Field(gt=0, le=1)] = DEFAULT_TURN_ACCEL_MARGIN
    design_ground_speed_m_s: Positive | None = None

    def resolve(self, mission: Mission) -> BangBangConfig:
        if None not in (self.landing_coefficient_1_m2, self.turn_rate_max_rad_s, self.turn_accel_max_rad_s2,
                        self.design_ground_speed_m_s):
            return self
        from uavguide.guidance.bang_bang import landing_coefficient

        af = mission.airframe
        va = af.airspeed_m_s
        w_max = self.turn_rate_max_rad_s
        if w_max is None:
            w_max = G_M_S2 * math.tan(af.roll_limit_rad) / va
        a_max = self.turn_accel_max_rad_s2
        if a_max is None:
            a_max = self.turn_accel_margin * G_M_S2 * af.roll_rate_limit_rad_s / va
        vt = self.design_ground_speed_m_s
        if vt is None:
            vt = va + mission.wind.horizontal_speed_m_s
        c_x = self.landing_coefficient_1_m2
        if c_x is None:
            k = min(va / vt, 1.0)              # course rate per heading rate, down-wind
            c_x = landing_coefficient(vt, k * w_max, k * a_max)
        return self.model_copy(update={"landing_coefficient_1_m2": c_x, "turn_rate_max_rad_s": w_max,
                                       "turn_accel_max_rad_s2": a_max, "design_ground_speed_m_s": vt})

    def build(self, mission: Mission, outer: Any, initial: Any = None):
        from uavguide.guidance.bang_bang import BangBangLaw
        from uavguide.laws.npfg import path_query_for

        cfg = self.resolve(mission)           # itself when every gain is filled in
        return BangBangLaw(path_query_for(mission, initial), outer=outer,
                           landing_coefficient_1_m2=resolved(cfg.landing_coefficient_1_m2),
                           turn_rate_max_rad_s=resolved(cfg.turn_rate_max_rad_s),
                           turn_accel_max_rad_s2=resolved(cfg.turn_accel_max_rad_s2),
                           path_is_3d=mission.path.type in PATH_TYPES_3D)

"""Build the aircraft model a mission describes, in the mission's wind (the law: ``uavguide.laws``)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from uavguide.errors import UavguideError
from uavguide.names import MODEL_NAMES
from uavguide.sim.reduced import ReducedOrderModel, ReducedParams
from uavguide.sim.unicycle import UnicycleModel

if TYPE_CHECKING:
    from uavguide.mission.schema import InitialState, Mission
    from uavguide.sim.model import AircraftModel

#: the models build_model builds (the one list: uavguide.names)
MODELS = MODEL_NAMES


def build_wind(mission: Mission, model: str, seed: int = 0):
    """(truth, estimator) of the mission's wind for ``model``: JSBSim flies its own
    turbulence, so its WindModel leaves the turbulence out."""
    from uavguide.sim.wind import wind_from_mission

    dt = 1.0 / (mission.guidance.rate_hz * mission.model_steps_per_guidance(model))
    return wind_from_mission(mission.wind, airspeed_m_s=mission.airframe.airspeed_m_s, dt_s=dt, seed=seed,
                             with_turbulence=model != "jsbsim")


def build_model(mission: Mission, initial: InitialState, model: str, seed: int = 0) -> AircraftModel:
    """The aircraft ``model`` at ``initial``, flying in the mission's wind."""
    af = mission.airframe
    # Mission.initial_states_map fills in the nominal airspeed (an InitialState built otherwise: the airframe's)
    airspeed = initial.airspeed_m_s if initial.airspeed_m_s is not None else af.airspeed_m_s
    if model not in MODELS:
        raise UavguideError(f"model {model!r} is not available here (available: {', '.join(MODELS)})")
    wind, estimator = build_wind(mission, model, seed)
    if model == "reduced":
        params = ReducedParams(
            roll_limit_rad=af.roll_limit_rad, roll_rate_limit_rad_s=math.radians(af.roll_rate_limit_deg_s),
            flight_path_limit_rad=af.flight_path_limit_rad, roll_kp=af.roll_kp, roll_kd=af.roll_kd,
            flight_path_gain_1_s=af.flight_path_gain_1_s, airspeed_gain_1_s=af.airspeed_gain_1_s,
            airspeed_trim_m_s=af.airspeed_m_s, thrust_trim=af.thrust_trim,
            airspeed_per_thrust_m_s=af.airspeed_per_thrust_m_s)
        return ReducedOrderModel(params, north_m=initial.north_m, east_m=initial.east_m,
                                 altitude_m=initial.altitude_m, heading_rad=initial.heading_rad,
                                 airspeed_m_s=airspeed, wind=wind, estimator=estimator)
    if model == "unicycle":
        return UnicycleModel(north_m=initial.north_m, east_m=initial.east_m, altitude_m=initial.altitude_m,
                             heading_rad=initial.heading_rad, speed_m_s=airspeed, wind=wind, estimator=estimator)
    from uavguide.sim.jsbsim_model import JsbsimModel  # imports jsbsim only when used

    h = mission.home
    return JsbsimModel(north_m=initial.north_m, east_m=initial.east_m, altitude_m=initial.altitude_m,
                       heading_rad=initial.heading_rad, airspeed_m_s=airspeed, wind=wind, estimator=estimator,
                       turbulence=mission.wind.turbulence, home=(h.lat_deg, h.lon_deg, h.alt_msl_m),
                       fdm_rate_hz=mission.sim.fdm_rate_hz, seed=seed, model=af.jsbsim_model)

"""Build the blocks a mission describes: path, law, outer loops, aircraft model."""

from __future__ import annotations

import math

from uavguide.commands import OuterLoopConfig
from uavguide.errors import UavguideError
from uavguide.guidance.gvf import GvfGains, GvfLaw
from uavguide.paths.spec import path_from_spec
from uavguide.sim.reduced import ReducedOrderModel, ReducedParams
from uavguide.sim.unicycle import UnicycleModel

MODELS = ("jsbsim", "reduced", "unicycle")


def outer_loop_config(mission, pitch_offset_rad: float = 0.0) -> OuterLoopConfig:
    af, g = mission.airframe, mission.guidance
    return OuterLoopConfig(
        roll_limit_rad=af.roll_limit_rad, flight_path_limit_rad=af.flight_path_limit_rad,
        airspeed_cmd_m_s=af.airspeed_m_s, altitude_gain_1_s=g.altitude_gain_1_s,
        thrust_mode=af.thrust_mode, thrust_trim=af.thrust_trim, airspeed_gain=g.airspeed_gain,
        pitch_offset_rad=pitch_offset_rad)


def build_law(mission, pitch_offset_rad: float = 0.0):
    """The mission's law; ``pitch_offset_rad`` is the aircraft's trim angle of attack."""
    g = mission.guidance
    if g.law != "gvf":
        raise UavguideError(f"guidance law {g.law!r} is not available")
    return GvfLaw(path_from_spec(mission.path_spec()),
                  GvfGains(g.k_n, g.k_delta, g.psi, g.psi_scale),
                  outer_loop_config(mission, pitch_offset_rad))


def build_model(mission, initial, model: str, wind_ned_m_s, seed: int = 0):
    af = mission.airframe
    airspeed = initial.airspeed_m_s  # Mission.initial_states_map fills in the nominal airspeed
    if model == "reduced":
        params = ReducedParams(
            roll_limit_rad=af.roll_limit_rad, roll_rate_limit_rad_s=math.radians(af.roll_rate_limit_deg_s),
            flight_path_limit_rad=af.flight_path_limit_rad, roll_kp=af.roll_kp, roll_kd=af.roll_kd,
            flight_path_gain_1_s=af.flight_path_gain_1_s, airspeed_gain_1_s=af.airspeed_gain_1_s,
            airspeed_trim_m_s=af.airspeed_m_s, thrust_trim=af.thrust_trim,
            airspeed_per_thrust_m_s=af.airspeed_per_thrust_m_s)
        return ReducedOrderModel(params, north_m=initial.north_m, east_m=initial.east_m,
                                 altitude_m=initial.altitude_m, heading_rad=initial.heading_rad,
                                 airspeed_m_s=airspeed, wind_ned_m_s=wind_ned_m_s)
    if model == "unicycle":
        return UnicycleModel(north_m=initial.north_m, east_m=initial.east_m, altitude_m=initial.altitude_m,
                             heading_rad=initial.heading_rad, speed_m_s=airspeed, wind_ned_m_s=wind_ned_m_s)
    if model == "jsbsim":
        from uavguide.sim.jsbsim_model import JsbsimModel  # imports jsbsim only when used

        w, h = mission.wind, mission.home
        return JsbsimModel(north_m=initial.north_m, east_m=initial.east_m, altitude_m=initial.altitude_m,
                           heading_rad=initial.heading_rad, airspeed_m_s=airspeed,
                           wind_ned_m_s=wind_ned_m_s, turbulence=w.turbulence, gust=w.gust,
                           wind_estimate_noise_m_s=w.estimate_noise_m_s,
                           home=(h.lat_deg, h.lon_deg, h.alt_msl_m), fdm_rate_hz=mission.sim.fdm_rate_hz,
                           seed=seed, model=af.jsbsim_model)
    raise UavguideError(f"model {model!r} is not available here (available: {', '.join(MODELS)})")

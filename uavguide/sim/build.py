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
        climb_rate_gain=g.climb_rate_gain, climb_rate_integral_1_s=g.climb_rate_integral_1_s,
        thrust_mode=af.thrust_mode, thrust_trim=af.thrust_trim, airspeed_gain=g.airspeed_gain,
        pitch_offset_rad=pitch_offset_rad)


def build_law(mission, pitch_offset_rad: float = 0.0, initial=None):
    """The mission's law; ``pitch_offset_rad`` is the aircraft's trim angle of attack;
    ``initial`` (the run's initial state) is needed to plan a Dubins-airplane guidance path."""
    g = mission.guidance
    outer = outer_loop_config(mission, pitch_offset_rad)
    if g.law == "gvf":
        return GvfLaw(path_from_spec(mission.path_spec()), GvfGains(g.k_n, g.k_delta, g.psi, g.psi_scale), outer)
    if g.law == "hgvf":
        from uavguide.guidance.hgvf import HgvfLaw

        primitives, closed, loop_start = primitives_for(mission, initial)
        return HgvfLaw(primitives, closed=closed, outer=outer, k_conv=g.k_conv, k_circ=g.k_circ,
                       course_gain=g.course_gain, loop_start=loop_start)
    if g.law == "pgvf":
        from uavguide.guidance.pgvf import ParametricGvfLaw
        from uavguide.paths.parametric3d import build_parametric

        gains = {k: v for k, v in (("L", g.L), ("beta", g.beta), ("k", g.k), ("k_psi", g.k_psi)) if v is not None}
        return ParametricGvfLaw(build_parametric(mission.path.curve), outer=outer, **gains)
    raise UavguideError(f"guidance law {g.law!r} is not available")


def primitives_for(mission, initial=None):
    """(primitives, closed, loop_start) of a 3-D ``primitives`` or ``waypoints`` path;
    a guidance path from the initial pose is flown once, then a closed path loops from
    ``loop_start``.  Altitudes in the
    mission are above home; the primitives work in NED (down = -altitude)."""
    from uavguide.paths.primitives3d import Helix3D, Line3D

    path = mission.path
    if path.type == "primitives":
        prims = []
        for seg in path.segments:
            if seg.kind == "line":
                n, e, alt = seg.start_m
                prims.append(Line3D((n, e, -alt), math.radians(seg.course_deg), math.radians(seg.flight_path_deg),
                                    seg.length_m))
            else:
                prims.append(Helix3D(tuple(seg.center_m), seg.radius_m, seg.direction,
                                     math.radians(seg.start_angle_deg), -seg.start_altitude_m,
                                     math.radians(seg.flight_path_deg), math.radians(seg.turn_deg)))
        return prims, path.closed, 0
    from uavguide.paths import dubins_airplane as dub

    af = mission.airframe
    radius = path.turn_radius_m or dub.min_turn_radius_m(af.airspeed_m_s, af.roll_limit_rad)
    wps = [(n, e, -alt) for n, e, alt in path.waypoints_m]
    headings = None if path.headings_deg is None else [math.radians(h) for h in path.headings_deg]
    prims = list(dub.plan_waypoints(wps, radius_m=radius, max_climb_rad=af.flight_path_limit_rad * path.climb_margin,
                                    headings_rad=headings, closed=path.closed))
    loop_start = 0
    if path.guidance_path and initial is not None:
        first = prims[0]
        lead = dub.plan((initial.north_m, initial.east_m, -initial.altitude_m), initial.heading_rad,
                        tuple(first.start_ned_m), _start_course(first), radius_m=radius,
                        max_climb_rad=af.flight_path_limit_rad * path.climb_margin)
        loop_start = len(lead.primitives)
        prims = list(lead.primitives) + prims
    return prims, path.closed, loop_start


def _start_course(prim) -> float:
    t = prim.tangent_at(0.0)
    return math.atan2(t[1], t[0])


def build_wind(mission, model: str, seed: int = 0):
    """(truth, estimator) of the mission's wind for ``model``: JSBSim flies its own
    turbulence, so its WindModel leaves the turbulence out."""
    from uavguide.sim.wind import wind_from_mission

    dt = 1.0 / (mission.guidance.rate_hz * mission.model_steps_per_guidance(model))
    return wind_from_mission(mission.wind, airspeed_m_s=mission.airframe.airspeed_m_s, dt_s=dt, seed=seed,
                             with_turbulence=model != "jsbsim")


def build_model(mission, initial, model: str, seed: int = 0):
    """The aircraft ``model`` at ``initial``, flying in the mission's wind."""
    af = mission.airframe
    airspeed = initial.airspeed_m_s  # Mission.initial_states_map fills in the nominal airspeed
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

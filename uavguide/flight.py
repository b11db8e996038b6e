"""``uavguide fly``: a mission flown over MAVLink, from the start of the vehicle to the outputs.

:func:`fly` is the one place that puts the pieces together: it starts the built-in SITL when
no ``connect`` URL is given (:mod:`uavguide.sitl.launcher`), runs the companion loop
(:class:`uavguide.link.companion.Companion`), stops the SITL, and writes the flight's
outputs with the same function as ``uavguide sim`` (:func:`uavguide.outputs.write_flight_outputs`).
``uavguide.link`` itself never imports the simulator, the metrics or the plots.
"""

from __future__ import annotations

import json
import signal
import threading
from typing import Any, Callable

from uavguide.errors import LogError, UavguideError
from uavguide.link import protocol as P
from uavguide.link.companion import DEFAULT_PITCH_OFFSET_RAD, RUN_NAME, Companion
from uavguide.link.connection import free_udp_port


def flight_outputs(comp: Companion) -> dict[str, Any] | None:
    """Write ``summary.json`` and the plots of a finished :class:`Companion` run to its log
    folder; returns the summary.  A flight refused before its first cycle (HOME_MISMATCH,
    VEHICLE_EMERGENCY) gets a short summary saying nothing was flown; None when there is no
    log folder or nothing to say (no vehicle)."""
    if comp.log_dir is None:
        return None
    if not comp.flown:
        if comp.passive_reason is None:
            return None
        summary = {"mission": comp.mission.name, "status": comp.status, "flown": False,
                   "reason": comp.passive_reason.value, "link": comp.stats()}
        try:
            (comp.log_dir / "summary.json").write_text(json.dumps(summary, indent=1, default=str) + "\n")
        except OSError as exc:
            comp.say(f"summary.json not written: {exc}")
        return summary
    from uavguide.log.mcap_log import read_flight_log
    from uavguide.outputs import write_flight_outputs
    from uavguide.sim.runner import FlightResult, RunResult

    try:
        # a log cut by LOG_FAILED is read up to its last complete record
        log = read_flight_log(comp.log_dir / "flight.mcap", recover=comp.log_failure is not None)
    except LogError as exc:
        comp.say(f"no outputs: the log cannot be read back ({exc})")
        return {"mission": comp.mission.name, "status": comp.status, "link": comp.stats()}
    rec = log.run(RUN_NAME)
    rec.status = comp.status
    t = rec.channels["state"]["t_s"]
    sim_s = float(t[-1] - t[0]) if len(t) else 0.0
    result = FlightResult(log, [RunResult(rec, comp.wall_s, sim_s, comp.commands_refused_total)])
    extra: dict[str, Any] = {"link": comp.stats()}
    if log.meta.get("recovered"):
        extra["log_recovered"] = log.meta["recovered"]
    summary, _ = write_flight_outputs(result, comp.log_dir, extra=extra, say=comp.say)
    return summary


def mission_from_vehicle(url: str, *, profile: str = "ardupilot", baud: int = 57600,
                         signing_key: bytes | None = None, target_system: int | None = None,
                         target_component: int = P.MAV_COMP_ID_AUTOPILOT1, heartbeat_timeout_s: float = 30.0,
                         console: Callable[[str], None] | None = print):
    """The mission the vehicle on ``url`` holds, as a uavguide mission flown by HGVF
    (``uavguide fly --vehicle-mission``): downloaded with the mission protocol
    (:mod:`uavguide.link.vehicle_mission`) and mapped as ``uavguide mission import`` maps a
    WPL file (:func:`uavguide.mission.interchange.import_mission_items`), about the vehicle's
    HOME_POSITION (ArduPilot without one: its item 0).  Items that are not flown are said on
    ``console``.  Raises VehicleMissionError or MissionError."""
    from uavguide.link.vehicle_mission import fetch_vehicle_mission
    from uavguide.mission.interchange import import_mission_items
    from uavguide.mission.loader import mission_from_data

    def say(line: str) -> None:
        if console is not None:
            console(f"uavguide fly: {line}")

    vm = fetch_vehicle_mission(url, baud=baud, signing_key=signing_key, target_system=target_system,
                               target_component=target_component, heartbeat_timeout_s=heartbeat_timeout_s,
                               console=say)
    source = f"vehicle {vm.system_id} on {url}"
    result = import_mission_items(vm.items, source=source, home=vm.home,
                                  home_in_item0=P.Profile(profile) == P.Profile.ARDUPILOT,
                                  name=f"vehicle{vm.system_id}_mission")
    say(result.summary())
    for line in result.unsupported:
        say(f"not flown: {line}")
    mission = mission_from_data(result.mission, source)
    if vm.position is not None:
        # plan the Dubins-airplane joins from where the aircraft is, not from over home
        from uavguide.geometry.geodesy import geodetic_to_ned
        from uavguide.laws.hgvf import primitives_for
        from uavguide.paths.dubins_airplane import DubinsPlanError

        h = mission.home
        n, e, d = geodetic_to_ned(vm.position[0], vm.position[1], vm.position[2], h.lat_deg, h.lon_deg, h.alt_msl_m)
        data = dict(result.mission)
        data["initial_state"] = {"north_m": round(float(n), 2), "east_m": round(float(e), 2),
                                 "altitude_m": round(-float(d), 2), "heading_deg": round(vm.position[3] % 360.0, 2)}
        try:
            here = mission_from_data(data, source)
            primitives_for(here, here.initial_state)
            mission = here
            say(f"the path is planned from the aircraft's position ({float(n):.0f} m N, {float(e):.0f} m E, "
                f"{-float(d):.0f} m up, heading {vm.position[3]:.0f} deg)")
        except (DubinsPlanError, UavguideError) as exc:
            say(f"the path is planned from over home: no Dubins-airplane join from the aircraft's position ({exc})")
    return mission


def fly(mission, *, connect: str | None = None, profile: str = "ardupilot", log_dir,
        take_control: bool = False, duration_s: float | None = None, signing_key: bytes | None = None,
        speedup: float | None = None, sitl_model: str = "jsbsim",
        pitch_offset_rad: float = DEFAULT_PITCH_OFFSET_RAD, geofence_radius_m: float | None = None,
        geofence_alt_band_m: tuple[float, float] | None = None, wall_timeout_s: float | None = None,
        console: Callable[[str], None] | None = print, sitl_faults=(), sitl_truth_path=None,
        target_system: int | None = None,
        target_component: int = P.MAV_COMP_ID_AUTOPILOT1, lead: str | float = "auto",
        home: str | None = None, home_limit_m: float | None = None,
        sitl_home: tuple[float, float, float] | None = None,
        heartbeat_timeout_s: float | None = None, **companion_options: Any) -> dict[str, Any] | None:
    """Fly ``mission`` over MAVLink; returns the summary dict (also in ``log_dir/summary.json``).

    ``connect`` None: start the built-in SITL vehicle in a separate process on a free loopback
    UDP port, armed, take control of it and fly the mission's duration (or ``duration_s``) at
    ``speedup`` (default 1), then stop it.  SIGINT/SIGTERM stop the flight cleanly (handlers
    installed only when called from the main thread).  ``sitl_faults``: fault specs for the
    built-in SITL (``uavguide sitl --fault``); ``sitl_truth_path``: where the built-in SITL
    saves its true state (see :func:`uavguide.sitl.launcher.start_sitl`).  ``home``:
    ``"mission"`` (the path where the mission's home says; refused with HOME_MISMATCH when the
    vehicle's home is farther than ``home_limit_m``, default the geofence radius),
    ``"vehicle"`` (the path laid around the vehicle's home), or None (the mission's own
    choice: ``home: vehicle`` in the file, else ``"mission"``).  ``sitl_home``: (lat, lon, alt
    MSL) where the built-in SITL's home is (default the mission's).  ``heartbeat_timeout_s``:
    how long to wait for the vehicle (default 30 s; 60 s for the built-in SITL, which must
    start first).  Other keyword arguments go to :class:`Companion`.
    """
    from uavguide.sitl.launcher import start_sitl, stop_sitl

    duration = float(duration_s) if duration_s is not None else float(mission.sim.duration_s)
    stop = threading.Event()
    old_handlers = {}
    if threading.current_thread() is threading.main_thread():
        def _handler(signum, frame):
            stop.set()
        for s in (signal.SIGINT, signal.SIGTERM):
            old_handlers[s] = signal.signal(s, _handler)
    proc = None
    try:
        if connect is None:
            sp = float(speedup) if speedup else 1.0
            port = free_udp_port()
            proc = start_sitl(mission, port=port, profile=profile, speedup=sp, model=sitl_model,
                              signing_key=signing_key, duration_s=duration + 60.0, faults=sitl_faults,
                              truth_path=sitl_truth_path, home=sitl_home)
            connect = f"udpout:127.0.0.1:{port}"
            take_control = True
            if wall_timeout_s is None:
                wall_timeout_s = 60.0 + 3.0 * duration / sp
        comp = Companion(mission, connect=connect, profile=profile, log_dir=log_dir, take_control=take_control,
                         signing_key=signing_key, pitch_offset_rad=pitch_offset_rad,
                         geofence_radius_m=geofence_radius_m, geofence_alt_band_m=geofence_alt_band_m,
                         console=console,
                         connect_timeout_s=heartbeat_timeout_s if heartbeat_timeout_s is not None else
                         60.0 if proc is not None else 30.0,
                         target_system=target_system, target_component=target_component, lead=lead,
                         home=home, home_limit_m=home_limit_m, **companion_options)
        if proc is not None:
            comp.abort_check = lambda: None if proc.poll() is None else \
                f"the SITL vehicle process exited (code {proc.returncode})"
        comp.run(stop, duration_s=duration, wall_timeout_s=wall_timeout_s)
    finally:
        if proc is not None:
            stop_sitl(proc)
        for s, h in old_handlers.items():
            signal.signal(s, h)
    return flight_outputs(comp)

"""``uavguide fly --vehicle-mission``: fetch the mission the vehicle holds (planned in
QGroundControl as usual), with its home, before the companion flies it.

:func:`fetch_vehicle_mission` opens the link on its own, waits for the first autopilot
heartbeat (component ``target_component``, or system ``target_system`` when given), asks for
HOME_POSITION and GLOBAL_POSITION_INT (MAV_CMD_REQUEST_MESSAGE: where the aircraft is, so the
path can be planned from there) and downloads the mission with the MAVLink mission
protocol (:func:`uavguide.link.mission_protocol.download_mission`), then closes the link: the
companion opens it again to fly.  A link that cannot be shared (a serial port, a UDP port) is
thus held by one of them at a time.  Failures are :class:`VehicleMissionError` (one line:
no vehicle, no home, the download step that failed); they happen before anything is sent
to the autopilot but heartbeats and requests.
"""

from __future__ import annotations

import math
import time
from typing import Callable, NamedTuple

from uavguide.errors import LinkError
from uavguide.link import protocol as P
from uavguide.link.connection import open_connection
from uavguide.link.mission_protocol import MissionDownloadError, MissionItem, download_mission

HOME_WAIT_S = 5.0        # after the heartbeat: HOME_POSITION asked for, then given up on (wall s)


class VehicleMissionError(LinkError):
    """The vehicle's mission could not be fetched (no vehicle, no home, the download failed)."""


class VehicleMission(NamedTuple):
    items: list[MissionItem]                      # as downloaded, item 0 first (ArduPilot: home)
    home: tuple[float, float, float] | None       # HOME_POSITION: lat_deg, lon_deg, alt_msl_m
    #: where the aircraft was (GLOBAL_POSITION_INT): lat_deg, lon_deg, alt_msl_m, heading_deg
    #: (its hdg, else the ground course), or None
    position: tuple[float, float, float, float] | None
    system_id: int
    component_id: int
    autopilot: int                                # MAV_AUTOPILOT of its heartbeat


def fetch_vehicle_mission(url: str, *, baud: int = 57600, signing_key: bytes | None = None,
                          target_system: int | None = None, target_component: int = P.MAV_COMP_ID_AUTOPILOT1,
                          source_system: int = 1, heartbeat_timeout_s: float = 30.0,
                          console: Callable[[str], None] | None = None) -> VehicleMission:
    """The mission and home of the vehicle on ``url`` (see the module docstring)."""
    say = console or (lambda _line: None)
    conn = open_connection(url, source_system=source_system, source_component=P.MAV_COMP_ID_ONBOARD_COMPUTER,
                           signing_key=signing_key, baud=baud)
    try:
        say(f"waiting for a heartbeat on {url} to fetch the vehicle's mission (up to {heartbeat_timeout_s:g} s)")
        deadline = time.monotonic() + heartbeat_timeout_s
        next_hb = 0.0
        hb = None
        while hb is None:
            now = time.monotonic()
            if now >= deadline:
                raise VehicleMissionError(f"no vehicle heartbeat within {heartbeat_timeout_s:g} s on {url}: "
                                          f"cannot fetch its mission")
            if now >= next_hb:
                conn.mav.heartbeat_send(P.MAV_TYPE_ONBOARD_CONTROLLER, P.MAV_AUTOPILOT_INVALID, 0, 0,
                                        P.MAV_STATE_ACTIVE)
                next_hb = now + 1.0
            msg = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.2)
            if msg is None or msg.autopilot == P.MAV_AUTOPILOT_INVALID:
                continue
            if msg.get_srcComponent() != target_component:
                continue
            if target_system is not None and msg.get_srcSystem() != target_system:
                continue
            hb = msg
        sysid, comp = hb.get_srcSystem(), hb.get_srcComponent()
        conn.mav.srcSystem = sysid                 # a companion shares its vehicle's system id
        conn.target_system, conn.target_component = sysid, comp
        home = position = None

        def ask() -> None:
            for mid in (P.MSG_HOME_POSITION, P.MSG_GLOBAL_POSITION_INT):
                conn.mav.command_long_send(sysid, comp, P.MAV_CMD_REQUEST_MESSAGE, 0, mid, 0, 0, 0, 0, 0, 0)

        ask()
        home_deadline = time.monotonic() + HOME_WAIT_S
        asked = time.monotonic()
        while (home is None or position is None) and time.monotonic() < home_deadline:
            msg = conn.recv_match(type=["HOME_POSITION", "GLOBAL_POSITION_INT"], blocking=True, timeout=0.2)
            if msg is not None and msg.get_srcSystem() == sysid and msg.get_srcComponent() == comp:
                if abs(msg.lat if msg.get_type() == "GLOBAL_POSITION_INT" else msg.latitude) > 900_000_000:
                    continue
                if msg.get_type() == "HOME_POSITION":
                    if abs(msg.longitude) <= 1_800_000_000:
                        home = (msg.latitude * 1e-7, msg.longitude * 1e-7, msg.altitude / 1000.0)
                elif abs(msg.lon) <= 1_800_000_000:
                    # hdg: cdeg, 65535 = unknown -> the ground course from the velocity (cm/s)
                    heading = msg.hdg / 100.0 if msg.hdg != 65535 else \
                        math.degrees(math.atan2(msg.vy, msg.vx)) % 360.0
                    position = (msg.lat * 1e-7, msg.lon * 1e-7, msg.alt / 1000.0, heading)
            elif time.monotonic() - asked > 1.0:          # asked again, once a second
                asked = time.monotonic()
                ask()
        try:
            items = download_mission(conn, sysid, comp)
        except MissionDownloadError as exc:
            raise VehicleMissionError(f"cannot download the vehicle's mission: {exc}") from None
        say(f"downloaded {len(items)} mission item{'' if len(items) == 1 else 's'} from vehicle system {sysid} "
            f"component {comp}" + (f"; its home {home[0]:.7f}, {home[1]:.7f}, {home[2]:.1f} m" if home else
                                    "; it sent no HOME_POSITION"))
        return VehicleMission(items, home, position, sysid, comp, int(hb.autopilot))
    finally:
        try:
            conn.close()
        except Exception:
            pass

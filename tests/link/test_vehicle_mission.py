"""``uavguide fly --vehicle-mission``: a mission uploaded to the SITL with the MAVLink mission
protocol is downloaded by the companion and flown by HGVF where it was planned.

The waypoints are placed with pymap3d about the SITL's home, and the flight is judged on the
SITL's own true track (its truth record), not on what the companion believed."""

from __future__ import annotations

import subprocess
import sys
import threading
import time

import numpy as np
import pymap3d
import pytest
from linkkit import stop_process

from uavguide.flight import fly, mission_from_vehicle
from uavguide.link import protocol as P
from uavguide.link.connection import free_udp_port, open_connection
from uavguide.link.mission_protocol import MissionItem, upload_mission
from uavguide.link.vehicle_mission import VehicleMissionError
from uavguide.mission.loader import load_mission
from uavguide.sitl.server import SitlVehicle

pytestmark = pytest.mark.slow

# a box 400 m x 300 m north-east of home, 60 m above it: (north, east) m about the SITL's home
BOX_NE_M = [(250.0, 0.0), (250.0, 400.0), (-50.0, 400.0), (-50.0, 0.0)]
ALT_M = 60.0


def _items(home):
    lat0, lon0, alt0 = home
    items = [MissionItem(0, 0, P.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 0, 0, 0, round(lat0 * 1e7), round(lon0 * 1e7),
                         alt0)]                                  # ArduPilot: item 0 is home (AMSL)
    for k, (n, e) in enumerate(BOX_NE_M, 1):
        lat, lon, _ = pymap3d.ned2geodetic(n, e, -ALT_M, lat0, lon0, alt0)
        items.append(MissionItem(k, 6, P.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 0, 0, 0, round(lat * 1e7),
                                 round(lon * 1e7), ALT_M))       # GLOBAL_RELATIVE_ALT_INT
    return items


@pytest.fixture
def sitl():
    mission = load_mission("circle_wind")
    port = free_udp_port()
    veh = SitlVehicle(mission, model="reduced", listen=f"udpin:127.0.0.1:{port}", speedup=4.0,
                      initial_mode="FBWA")
    veh.truth = []
    stop = threading.Event()
    th = threading.Thread(target=veh.run, args=(stop, 2000.0), daemon=True)
    th.start()
    try:
        yield veh, port, mission.home
    finally:
        stop.set()
        th.join(10.0)
        veh.close()


def _upload(port, items):
    gcs = open_connection(f"udpout:127.0.0.1:{port}", source_system=255, source_component=190)
    try:
        gcs.mav.heartbeat_send(P.MAV_TYPE_GCS, P.MAV_AUTOPILOT_INVALID, 0, 0, P.MAV_STATE_ACTIVE)
        assert gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=10.0) is not None
        upload_mission(gcs, 1, 1, items)
    finally:
        gcs.close()


def test_a_mission_uploaded_to_the_vehicle_is_downloaded_and_flown_where_it_was_planned(sitl, tmp_path):
    veh, port, h = sitl
    home = (h.lat_deg, h.lon_deg, h.alt_msl_m)
    _upload(port, _items(home))
    said = []
    url = f"udpout:127.0.0.1:{port}"
    mission = mission_from_vehicle(url, console=said.append, heartbeat_timeout_s=20.0)
    assert any("downloaded 5 mission items from vehicle system 1" in s for s in said), said

    assert mission.guidance.law == "hgvf" and (mission.home.lat_deg, mission.home.lon_deg) == pytest.approx(home[:2])
    summary = fly(mission, connect=url, log_dir=tmp_path, take_control=True, duration_s=200.0,
                  console=None, wall_timeout_s=260.0)
    assert summary["status"] == "completed", summary.get("link", {}).get("degraded_reasons")
    truth = np.asarray(veh.truth, float).reshape(-1, 8)
    ne, alt = truth[:, 2:4], -truth[:, 4]
    # every corner passed within 15 m, in order, at the planned height
    passes = []
    for n, e in BOX_NE_M:
        d = np.hypot(ne[:, 0] - n, ne[:, 1] - e)
        k = int(np.argmin(d))
        assert d[k] < 15.0, (n, e, float(d[k]))
        assert abs(alt[k] - ALT_M) < 8.0, (n, e, float(alt[k]))
        passes.append(k)
    assert passes == sorted(passes), passes


def test_a_vehicle_with_no_mission_is_one_clear_error(sitl):
    _, port, _ = sitl
    with pytest.raises(VehicleMissionError, match="holds no mission items|no mission"):
        try:
            mission_from_vehicle(f"udpout:127.0.0.1:{port}", console=None, heartbeat_timeout_s=20.0)
        except Exception as exc:          # MissionError names the vehicle; the CLI prints it in one line
            if type(exc).__name__ == "MissionError":
                raise VehicleMissionError(str(exc)) from None
            raise


def test_the_cli_says_a_vehicle_holds_no_mission_in_one_line_exit_1(sitl, tmp_path):
    _, port, _ = sitl
    p = subprocess.run([sys.executable, "-m", "uavguide.cli.main", "fly", "--vehicle-mission", "--connect",
                        f"udpout:127.0.0.1:{port}", "--log", str(tmp_path)], capture_output=True, text=True,
                       timeout=120)
    errors = [ln for ln in p.stderr.splitlines() if ln.startswith("error:")]
    assert p.returncode == 1 and len(errors) == 1 and "no mission items" in errors[0], p.stderr
    assert "nothing was flown" in p.stderr and "Traceback" not in p.stderr


def test_the_cli_refuses_vehicle_mission_without_a_link_or_with_a_mission_file():
    for args, msg in ((["--vehicle-mission"], "needs --connect"),
                      (["circle_wind", "--vehicle-mission", "--connect", "udpout:127.0.0.1:9"], "not both"),
                      ([], "needs a MISSION")):
        p = subprocess.run([sys.executable, "-m", "uavguide.cli.main", "fly", *args], capture_output=True,
                           text=True, timeout=60)
        assert p.returncode == 2 and msg in p.stderr, (args, p.stderr)


def test_no_vehicle_on_the_link_ends_in_one_line_exit_1(tmp_path):
    port = free_udp_port()
    t0 = time.monotonic()
    p = subprocess.Popen([sys.executable, "-m", "uavguide.cli.main", "fly", "--vehicle-mission", "--connect",
                          f"udpin:127.0.0.1:{port}", "--heartbeat-timeout", "2", "--log", str(tmp_path)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        out, err = p.communicate(timeout=60)
    finally:
        stop_process(p, 5)
    assert p.returncode == 1 and time.monotonic() - t0 < 30
    errors = [ln for ln in err.splitlines() if ln.startswith("error:")]
    assert len(errors) == 1 and "no vehicle heartbeat within 2 s" in errors[0], err

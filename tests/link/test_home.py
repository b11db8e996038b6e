"""Where the path is, on a vehicle whose home is not the mission's (``uavguide fly --home``).

The built-in SITL is started with its own home (``sitl_home``): its LOCAL_POSITION_NED,
HOME_POSITION and GPS_GLOBAL_ORIGIN are about that home, and its recorded truth is in that
local frame.  The checks are against that truth and against the geodesy of pymap3d, not
against what the daemon believed.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pymap3d
import pytest
from mcap.reader import make_reader

from uavguide.flight import fly
from uavguide.log.mcap_log import run_topic
from uavguide.mission.loader import load_mission

pytestmark = pytest.mark.slow          # SITL flights over MAVLink

ZURICH = (47.3769, 8.5417, 408.0)      # 663.7 km from the shipped missions' home (Groningen)
SPEEDUP = 8.0


@pytest.fixture(scope="module")
def circle():
    return load_mission("circle_wind")


def _fly(mission, tmp_path, duration_s, **kw):
    return fly(mission, log_dir=tmp_path, duration_s=duration_s, speedup=SPEEDUP, sitl_model="reduced",
               sitl_truth_path=tmp_path / "truth.npy", console=None, wall_timeout_s=60.0, **kw)


def _fixes(path):
    with open(path, "rb") as fh:
        return [json.loads(m.data) for _, _, m in make_reader(fh).iter_messages(topics=[run_topic("main", "location")])]


def test_a_vehicle_664_km_away_is_refused_with_home_mismatch(circle, tmp_path):
    s = _fly(circle, tmp_path, 30.0, sitl_home=ZURICH)
    assert s["status"] == "home_mismatch" and s["flown"] is False and s["reason"] == "HOME_MISMATCH"
    assert s["link"]["commands_sent"] == 0 and s["link"]["failsafes"] == {"HOME_MISMATCH": 1}
    assert json.loads((tmp_path / "summary.json").read_text())["status"] == "home_mismatch"


def test_home_vehicle_flies_the_shape_around_the_vehicles_home_and_maps_it_there(circle, tmp_path):
    s = _fly(circle, tmp_path, 100.0, sitl_home=ZURICH, home="vehicle")
    assert s["status"] == "completed", s["link"].get("degraded_reasons")
    assert s["steady_cross_track_rms_m"] < 2.0                       # the circle, flown (measured 0.6 m)
    fixes = _fixes(tmp_path / "flight.mcap")
    assert len(fixes) > 150                                           # 5 Hz, fewer under load
    # every map position is the vehicle's own, at Zurich: within the 80 m circle's reach of its home
    ned = np.array([pymap3d.geodetic2ned(f["latitude"], f["longitude"], f["altitude"], *ZURICH) for f in fixes])
    assert np.max(np.hypot(ned[:, 0], ned[:, 1])) < 300.0             # starts 200 m south; circle r 80
    # ... and they are the truth: the SITL's true track in its local frame, at its home
    truth = np.load(tmp_path / "truth.npy")
    late = ned[len(ned) // 2:]
    r_fix = np.hypot(late[:, 0], late[:, 1])
    r_true = np.hypot(truth[len(truth) // 2:, 2], truth[len(truth) // 2:, 3])
    assert abs(np.median(r_fix) - 80.0) < 3.0 and abs(np.median(r_true) - 80.0) < 3.0


def test_the_mission_home_places_the_path_where_the_mission_says(circle, tmp_path):
    # the vehicle's home 300 m north of the mission's: within the 1000 m limit, so it flies, and
    # the circle centred on the mission's home is 300 m south of the vehicle's home, in the
    # vehicle's own frame (unanchored, it would be flown around the vehicle's home instead)
    h = circle.home
    lat, lon, alt = pymap3d.ned2geodetic(300.0, 0.0, 0.0, h.lat_deg, h.lon_deg, h.alt_msl_m)
    s = _fly(circle, tmp_path, 150.0, sitl_home=(float(lat), float(lon), float(alt)))
    assert s["status"] == "completed", s["link"].get("degraded_reasons")
    truth = np.load(tmp_path / "truth.npy")
    t = truth[:, 1]                                                   # vehicle (physics) s
    from uavguide.log.mcap_log import read_flight_log

    link = read_flight_log(tmp_path / "flight.mcap").runs[0].channels["link"]
    t0 = next(v - tm for v, tm in zip(link["vehicle_t_s"], link["t_s"]) if tm > 0)   # guidance began
    last_lap = truth[(t > t0 + 95.0) & (t < t0 + 145.0)]              # a lap is 44 s
    assert s["link"]["messages_ignored"].get("implausible_position_jump", 0) == 0    # the local frame placed once
    cn = 0.5 * (last_lap[:, 2].min() + last_lap[:, 2].max())
    ce = 0.5 * (last_lap[:, 3].min() + last_lap[:, 3].max())
    assert math.hypot(cn - (-300.0), ce - 0.0) < 6.0, (cn, ce)        # the wind skews the extents a little
    assert 0.5 * (last_lap[:, 2].max() - last_lap[:, 2].min()) == pytest.approx(80.0, abs=4.0)


def test_the_fly_command_says_home_mismatch_and_exits_1(tmp_path):
    import subprocess
    import sys

    cmd = [sys.executable, "-m", "uavguide.cli.main", "fly", "circle_wind", "--sitl-model", "reduced",
           "--speedup", "8", "--duration", "20", "--log", str(tmp_path / "out"),
           "--sitl-home", ",".join(map(str, ZURICH))]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert p.returncode == 1, (p.stdout, p.stderr)
    assert "FAILSAFE HOME_MISMATCH" in p.stdout and "663.7 km" in p.stdout and "--home vehicle" in p.stdout
    assert "status home_mismatch: nothing was flown" in p.stderr and "Traceback" not in p.stderr
    bad = subprocess.run(cmd[:-1] + ["95,0,0"], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "LAT,LON,ALT" not in bad.stdout and "|lat| <= 89" in bad.stderr


def test_lat_lon_waypoints_at_the_sitls_home_are_flown_at_those_coordinates(tmp_path):
    """A mission whose waypoints are given in lat/lon at Zurich, with a home 400 m from the SITL's
    (so the frames differ): every waypoint is passed at its coordinates, judged on the SITL's true
    track turned into lat/lon about the SITL's home with pymap3d."""
    from uavguide.mission.loader import load_mission_text

    lat0, lon0, alt0 = pymap3d.ned2geodetic(-400.0, 0.0, 0.0, *ZURICH)      # the mission's home
    corners_ne = [(300.0, -100.0), (300.0, 300.0), (0.0, 300.0)]          # about the SITL's home
    geo = [pymap3d.ned2geodetic(n, e, -60.0, *ZURICH) for n, e in corners_ne]
    wps = "\n".join(f"    - {{lat_deg: {la:.8f}, lon_deg: {lo:.8f}, alt_m: {al - alt0:.2f}}}" for la, lo, al in geo)
    mission = load_mission_text(f"""
name: zurich_box
model: reduced
home: {{lat_deg: {lat0:.8f}, lon_deg: {lon0:.8f}, alt_msl_m: {alt0:.2f}}}
initial_state: {{north_m: 400.0, east_m: -100.0, altitude_m: 60.0, heading_deg: 0.0}}
path:
  type: waypoints
  waypoints_m:
{wps}
guidance: {{law: hgvf}}
sim: {{duration_s: 120.0}}
""", "zurich_box.yaml")
    # the SITL puts the aircraft at the mission's planned start: (400, -100) about the mission's
    # home is (0, -100) about its own
    import threading

    from uavguide.link.connection import free_udp_port
    from uavguide.mission.loader import mission_from_data
    from uavguide.sitl.server import SitlVehicle

    shifted = mission.to_dict()
    shifted["initial_state"] = {**shifted["initial_state"], "north_m": 0.0}
    port = free_udp_port()
    veh = SitlVehicle(mission_from_data(shifted, "sitl"), model="reduced", listen=f"udpin:127.0.0.1:{port}",
                      speedup=SPEEDUP, initial_mode="FBWA", home=ZURICH)
    veh.truth = []
    stop = threading.Event()
    th = threading.Thread(target=veh.run, args=(stop, 1000.0), daemon=True)
    th.start()
    try:
        s = fly(mission, connect=f"udpout:127.0.0.1:{port}", take_control=True, log_dir=tmp_path, duration_s=110.0,
                console=None, wall_timeout_s=60.0)
    finally:
        stop.set()
        th.join(10.0)
        veh.close()
    assert s["status"] == "completed", s["link"].get("degraded_reasons")
    truth = np.asarray(veh.truth, float).reshape(-1, 8)
    lat, lon, alt = pymap3d.ned2geodetic(truth[:, 2], truth[:, 3], truth[:, 4], *ZURICH)
    for (la, lo, al) in geo:
        n, e, _ = pymap3d.geodetic2ned(lat, lon, alt, la, lo, al)      # the track about the waypoint
        miss = float(np.min(np.hypot(n, e)))
        assert miss < 15.0, (la, lo, miss)


def test_home_vehicle_in_the_mission_file_lays_the_shape_around_the_vehicle(tmp_path):
    from uavguide.mission.loader import mission_from_data

    data = load_mission("circle_wind").to_dict()
    data["home"] = "vehicle"
    mission = mission_from_data(data, "circle_home_vehicle.yaml")
    s = _fly(mission, tmp_path, 30.0, sitl_home=ZURICH)                # no --home: the file says vehicle
    assert s["status"] == "completed" and s["link"]["commands_sent"] > 500, s.get("reason")

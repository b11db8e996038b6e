"""The simulated vehicle over loopback UDP, driven by a plain pymavlink client.

Every test picks a free port, runs the vehicle in a thread with a vehicle-time bound,
and stops the thread and closes both ends in a ``finally``.  Vehicle time runs
``speedup`` times faster than the wall clock, so wall-clock waits are short.
"""

from __future__ import annotations

import contextlib
import math
import time

import numpy as np
import pytest
from linkkit import CALM, Client, vehicle_running

from uavguide.link import protocol as P
from uavguide.link.connection import free_udp_port
from uavguide.sitl.server import SitlVehicle, run_sitl
from uavguide.mission.loader import load_mission, load_mission_text

G = 9.80665


@pytest.fixture(scope="module")
def calm():
    return load_mission_text(CALM, "calm.yaml")


@contextlib.contextmanager
def vehicle_and_client(mission, key: bytes | None = None, client_key: bytes | None = "same", **kw):
    port = free_udp_port()
    kw.setdefault("model", "reduced")
    kw.setdefault("speedup", 10.0)
    vehicle = SitlVehicle(mission, listen=f"udpin:127.0.0.1:{port}", signing_key=key, **kw)
    with vehicle_running(vehicle, 3600.0, "sitl"):
        client = Client(port, key if client_key == "same" else client_key)
        try:
            yield vehicle, client, port
        finally:
            client.close()


def roll_deg(msgs) -> list[float]:
    return [math.degrees(m.roll) for m in msgs]


def loiter_bank_deg(mission) -> float:
    va = mission.airframe.airspeed_m_s
    return math.degrees(math.atan(va * va / (G * 60.0)))


# ---------------------------------------------------------------------------------- tests


def test_heartbeat_identity_arm_and_unknown_command(calm):
    with vehicle_and_client(calm) as (vehicle, c, _):
        hb = c.hello()
        assert hb.get_srcSystem() == 1 and hb.get_srcComponent() == 1
        assert hb.type == P.MAV_TYPE_FIXED_WING and hb.autopilot == P.MAV_AUTOPILOT_ARDUPILOTMEGA
        assert hb.base_mode & P.MAV_MODE_FLAG_SAFETY_ARMED and hb.base_mode & P.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        assert hb.custom_mode == 12 and hb.system_status == P.MAV_STATE_ACTIVE
        # nothing but HEARTBEAT until asked
        assert not c.collect(0.3, types=("ATTITUDE", "GLOBAL_POSITION_INT", "VFR_HUD", "SYS_STATUS"))
        # heartbeats come at 1 Hz of vehicle time (10 Hz wall at speedup 10)
        hbs = c.collect(1.0, types=("HEARTBEAT",))
        assert 6 <= len(hbs) <= 14
        assert c.command(P.MAV_CMD_COMPONENT_ARM_DISARM, 0) == P.MAV_RESULT_ACCEPTED
        hb = c.heartbeat(condition=lambda h: not h.base_mode & P.MAV_MODE_FLAG_SAFETY_ARMED)
        assert hb is not None and hb.system_status == P.MAV_STATE_STANDBY
        assert c.command(P.MAV_CMD_COMPONENT_ARM_DISARM, 1) == P.MAV_RESULT_ACCEPTED
        assert c.heartbeat(condition=lambda h: h.base_mode & P.MAV_MODE_FLAG_SAFETY_ARMED) is not None
        assert c.command(31000, 1, 2, 3) == P.MAV_RESULT_UNSUPPORTED       # an unknown command
        assert c.command(P.MAV_CMD_DO_SET_MODE, 1, 99) == P.MAV_RESULT_FAILED   # no such mode
        assert c.command(P.MAV_CMD_COMPONENT_ARM_DISARM, 0, target=7, timeout_s=0.5) is None   # not for us: no answer
        s = vehicle.stats()
        assert s["commands"] >= 4 and s["commands_unsupported"] == 1 and s["bytes_received"] > 0


def test_set_message_interval_rate_and_request_message(calm):
    with vehicle_and_client(calm, speedup=5.0) as (vehicle, c, _):
        c.hello()
        assert c.command(P.MAV_CMD_SET_MESSAGE_INTERVAL, 30, 100_000) == P.MAV_RESULT_ACCEPTED
        msgs = c.collect(1.2)
        assert len(msgs) >= 30
        span_s = (msgs[-1].time_boot_ms - msgs[0].time_boot_ms) / 1000.0
        rate = (len(msgs) - 1) / span_s
        assert 9.0 <= rate <= 11.0, rate                              # 10 Hz of vehicle time
        assert 4.0 <= span_s / 1.2 <= 6.0                            # vehicle time runs ~5x the wall
        assert c.command(P.MAV_CMD_SET_MESSAGE_INTERVAL, 30, -1) == P.MAV_RESULT_ACCEPTED
        time.sleep(0.1)
        c.drain()
        assert not c.collect(0.3)                                     # stopped
        assert c.command(P.MAV_CMD_SET_MESSAGE_INTERVAL, 4242, 100_000) == P.MAV_RESULT_FAILED
        assert c.command(P.MAV_CMD_REQUEST_MESSAGE, 242) == P.MAV_RESULT_ACCEPTED
        home = c.conn.recv_match(type="HOME_POSITION", blocking=True, timeout=2.0)
        assert home is not None
        assert home.latitude == round(calm.home.lat_deg * 1e7) and home.longitude == round(calm.home.lon_deg * 1e7)
        assert home.altitude == round(calm.home.alt_msl_m * 1000)


def test_request_data_stream_groups_and_wind():
    mission = load_mission("circle_wind")          # 4 m/s from the west
    with vehicle_and_client(mission, speedup=10.0) as (vehicle, c, _):
        c.hello()
        for stream in (6, 11, 12):                 # POSITION, EXTRA2, EXTRA3 at 2 Hz
            c.mav.request_data_stream_send(1, 1, stream, 2, 1)
        got = c.collect(1.0, types=("GLOBAL_POSITION_INT", "LOCAL_POSITION_NED", "VFR_HUD", "WIND", "SYS_STATUS",
                                    "ATTITUDE"))
        kinds = {m.get_type() for m in got}
        assert kinds == {"GLOBAL_POSITION_INT", "LOCAL_POSITION_NED", "VFR_HUD", "WIND", "SYS_STATUS"}
        # a GLOBAL_POSITION_INT and the same tick's LOCAL_POSITION_NED: two encodings of one state
        lpns = {m.time_boot_ms: m for m in got if m.get_type() == "LOCAL_POSITION_NED"}
        gpi, lpn = [(m, lpns[m.time_boot_ms]) for m in got
                    if m.get_type() == "GLOBAL_POSITION_INT" and m.time_boot_ms in lpns][-1]
        assert abs(gpi.relative_alt / 1000.0 - 50.0) < 0.5           # a level circle at 50 m: measured 50.000
        assert abs(gpi.relative_alt / 1000.0 + lpn.z) < 1e-3          # mm resolution of relative_alt
        assert gpi.alt - gpi.relative_alt == round(mission.home.alt_msl_m * 1000)   # home is 10 m MSL
        # lat/lon against the local north/east: WGS84 meridian and prime-vertical radii at home
        # (written out here, not the project's geodesy); 1e-7 deg is 1.1 cm
        lat0, lon0 = mission.home.lat_deg, mission.home.lon_deg
        a, e2 = 6378137.0, 6.69437999014e-3
        w = 1.0 - e2 * math.sin(math.radians(lat0)) ** 2
        r_north, r_east = a * (1.0 - e2) / w ** 1.5, a / math.sqrt(w) * math.cos(math.radians(lat0))
        assert abs(math.radians(gpi.lat / 1e7 - lat0) * r_north - lpn.x) < 0.05
        assert abs(math.radians(gpi.lon / 1e7 - lon0) * r_east - lpn.y) < 0.05
        # cm/s quantisation of GLOBAL_POSITION_INT: 0.005 m/s a component
        assert abs(gpi.vx / 100.0 - lpn.vx) <= 0.006 and abs(gpi.vy / 100.0 - lpn.vy) <= 0.006
        assert abs(gpi.vz / 100.0 - lpn.vz) <= 0.006
        wind = [m for m in got if m.get_type() == "WIND"][-1]
        assert abs(wind.direction - 270.0) < 1e-3 and abs(wind.speed - 4.0) < 1e-3
        hud = [m for m in got if m.get_type() == "VFR_HUD"][-1]
        assert 9.0 < hud.airspeed < 14.0 and 0 <= hud.throttle <= 100
        # stop everything: start_stop = 0 on ALL
        c.mav.request_data_stream_send(1, 1, 0, 0, 0)
        time.sleep(0.1)
        c.drain()
        assert not c.collect(0.3, types=("GLOBAL_POSITION_INT", "WIND", "VFR_HUD"))


def test_guided_target_is_flown_then_times_out_to_a_loiter(calm):
    with vehicle_and_client(calm, speedup=10.0) as (vehicle, c, _):
        c.hello()
        assert c.command(P.MAV_CMD_SET_MESSAGE_INTERVAL, 30, 50_000) == P.MAV_RESULT_ACCEPTED
        assert c.command(P.MAV_CMD_DO_SET_MODE, P.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 15) == P.MAV_RESULT_ACCEPTED
        assert c.heartbeat(condition=lambda h: h.custom_mode == 15) is not None
        seen = c.stream_targets(0.6, hz=50.0, roll_deg=30.0)        # 6 s of vehicle time
        assert abs(roll_deg(seen[-5:])[-1] - 30.0) < 1.5
        t_stop = seen[-1].time_boot_ms
        after = c.collect(3.5)                                        # 35 s of vehicle time
        t = [(m.time_boot_ms - t_stop) / 1000.0 for m in after]
        r = roll_deg(after)
        held = [ri for ti, ri in zip(t, r) if 0.5 < ti < 2.5]
        assert held and min(held) > 28.0, "each axis holds its target for 3 s"
        late = [ri for ti, ri in zip(t, r) if ti > 25.0]
        bank = loiter_bank_deg(calm)
        assert late and abs(sum(late) / len(late) - bank) < 2.0, (sum(late) / len(late), bank)
        assert max(late) - min(late) < 3.0
        hb = c.heartbeat()
        assert hb is not None and hb.custom_mode == 15, "still GUIDED"
        s = vehicle.stats()
        assert s["targets_accepted"] >= 20 and s["targets_dropped"] == 0 and s["guided_timeouts"] == 1


def test_targets_are_dropped_outside_guided_and_for_other_systems(calm):
    with vehicle_and_client(calm, speedup=10.0) as (vehicle, c, _):
        c.hello()
        assert c.command(P.MAV_CMD_SET_MESSAGE_INTERVAL, 30, 50_000) == P.MAV_RESULT_ACCEPTED
        seen = c.stream_targets(0.6, hz=50.0, roll_deg=-30.0)       # LOITER: a right-hand circle
        assert not [r for r in roll_deg(seen) if r < -15.0], "the target must not be flown in LOITER"
        s = vehicle.stats()
        assert s["targets_accepted"] == 0 and s["targets_dropped_not_guided"] >= 20
        # in GUIDED, a target addressed to another system is still dropped; ours is flown
        assert c.command(P.MAV_CMD_DO_SET_MODE, 1, 15) == P.MAV_RESULT_ACCEPTED
        seen = c.stream_targets(0.3, hz=50.0, roll_deg=-30.0, target_system=9)
        assert vehicle.stats()["targets_dropped_other_target"] >= 10
        assert not [r for r in roll_deg(seen) if r < -15.0]
        seen = c.stream_targets(0.5, hz=50.0, roll_deg=-30.0)
        assert abs(roll_deg(seen)[-1] + 30.0) < 1.5


def test_set_mode_message_and_roll_limit(calm):
    with vehicle_and_client(calm, speedup=10.0) as (vehicle, c, _):
        c.hello()
        c.mav.set_mode_send(1, P.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 15)
        ack = c.conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=2.0)
        assert ack is not None and ack.command == 11 and ack.result == P.MAV_RESULT_ACCEPTED
        assert c.command(P.MAV_CMD_SET_MESSAGE_INTERVAL, 30, 50_000) == P.MAV_RESULT_ACCEPTED
        seen = c.stream_targets(0.6, hz=50.0, roll_deg=70.0)        # beyond the 45 deg roll limit
        assert abs(roll_deg(seen)[-1] - math.degrees(calm.airframe.roll_limit_rad)) < 1.5


def test_px4_offboard_entry_and_loss(calm):
    with vehicle_and_client(calm, speedup=4.0, autopilot="px4") as (vehicle, c, _):
        hb = c.hello()
        assert hb.autopilot == P.MAV_AUTOPILOT_PX4 and hb.custom_mode == P.PX4_LOITER
        assert c.command(P.MAV_CMD_SET_MESSAGE_INTERVAL, 0, 100_000) == P.MAV_RESULT_ACCEPTED  # 10 Hz heartbeat
        assert c.command(P.MAV_CMD_SET_MESSAGE_INTERVAL, 30, 50_000) == P.MAV_RESULT_ACCEPTED
        offboard = (P.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, P.PX4_MAIN["OFFBOARD"], 0)
        assert c.command(P.MAV_CMD_DO_SET_MODE, *offboard) == P.MAV_RESULT_DENIED       # no setpoints yet
        c.stream_targets(0.3, hz=50.0, roll_deg=25.0)                  # attitude without thrust
        assert c.command(P.MAV_CMD_DO_SET_MODE, *offboard) == P.MAV_RESULT_DENIED
        thrusty = dict(roll_deg=25.0, mask=P.MASK_IGNORE_RATES, thrust=0.5)
        c.stream_targets(0.2, hz=50.0, **thrusty)
        c.target(**thrusty)
        assert c.command(P.MAV_CMD_DO_SET_MODE, *offboard) == P.MAV_RESULT_ACCEPTED
        seen = c.stream_targets(0.8, hz=50.0, **thrusty)
        assert abs(roll_deg(seen)[-1] - 25.0) < 1.5
        c.drain()
        hb = c.heartbeat()
        assert hb is not None and hb.custom_mode == P.PX4_OFFBOARD
        t_last = seen[-1].time_boot_ms
        # setpoints without thrust do not keep OFFBOARD alive: back to AUTO.LOITER after 1 s
        c.stream_targets(1.0, hz=50.0, roll_deg=25.0)                  # 4 s of vehicle time
        s = vehicle.stats()
        assert s["offboard_lost"] == 1 and s["mode"] == "AUTO.LOITER"
        c.drain()
        hbs = c.collect(0.3, types=("HEARTBEAT",))
        assert hbs and all(h.custom_mode == P.PX4_LOITER for h in hbs)
        # the switch happened about 1 s (vehicle time) after the last thrust setpoint
        lost_after_s = vehicle.offboard_lost_at_s - t_last / 1000.0
        assert 0.9 <= lost_after_s <= 1.8, lost_after_s
        # and OFFBOARD is refused again until setpoints stream
        assert c.command(P.MAV_CMD_DO_SET_MODE, *offboard) == P.MAV_RESULT_DENIED


def test_garbage_and_truncated_frames_do_not_stop_it(calm):
    with vehicle_and_client(calm, speedup=10.0) as (vehicle, c, _):
        c.hello()
        rng = __import__("random").Random(1)
        for _ in range(20):
            c.conn.write(bytes(rng.randrange(256) for _ in range(rng.randrange(1, 300))))
        frame = c.mav.command_long_encode(1, 1, P.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, 0, 0, 0, 0, 0, 0).pack(c.mav)
        c.conn.write(frame[: len(frame) // 2])                                      # truncated
        c.conn.write(b"\xfd\x09\x00\x00\x07\x01\x01\x00\x00")                      # a header with nothing after
        c.mav.param_request_list_send(1, 1)                                          # a message it ignores
        c.conn.write(bytes(rng.randrange(256) for _ in range(64)) + frame)          # garbage then a whole frame
        hbs = c.collect(0.8, types=("HEARTBEAT",))
        assert len(hbs) >= 4, "heartbeats keep coming"
        # a parser waiting for the rest of a garbage "frame" eats what follows until its declared
        # length is reached (as on a serial link); 300 zero bytes complete any such frame
        c.conn.write(bytes(300))
        for _ in range(3):
            result = c.command(P.MAV_CMD_COMPONENT_ARM_DISARM, 1, timeout_s=1.0)
            if result is not None:
                break
        assert result == P.MAV_RESULT_ACCEPTED
        s = vehicle.stats()
        assert s["bad_data"] > 0 and s["handler_errors"] == 0


def test_signing_refuses_unsigned_and_accepts_signed(calm):
    key = bytes(range(32))
    with vehicle_and_client(calm, key=key, client_key=None, speedup=10.0) as (vehicle, c, port):
        hb = c.hello()                             # signed heartbeats are readable without a key
        assert hb.custom_mode == 12
        assert c.command(P.MAV_CMD_COMPONENT_ARM_DISARM, 0, timeout_s=0.5) is None     # unsigned: ignored
        wrong = Client(port, key=bytes(32))
        signed = Client(port, key=key, sysid=254)
        try:
            wrong.mav.heartbeat_send(P.MAV_TYPE_GCS, P.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            assert wrong.heartbeat(timeout_s=0.3) is None          # cannot read the vehicle either
            assert wrong.command(P.MAV_CMD_COMPONENT_ARM_DISARM, 0, timeout_s=0.5) is None
            signed.hello()
            assert signed.command(P.MAV_CMD_COMPONENT_ARM_DISARM, 0) == P.MAV_RESULT_ACCEPTED
            hb = signed.heartbeat(condition=lambda h: not h.base_mode & P.MAV_MODE_FLAG_SAFETY_ARMED)
            assert hb is not None
        finally:
            wrong.close()
            signed.close()
        s = vehicle.stats()
        assert s["commands"] == 1 and s["bad_data"] >= 2


def test_jsbsim_guided_roll_and_rudder_trap(calm):
    mission = calm.model_copy(update={"model": "jsbsim"})
    with vehicle_and_client(mission, model="jsbsim", speedup=5.0) as (vehicle, c, _):
        c.hello()
        assert c.command(P.MAV_CMD_SET_MESSAGE_INTERVAL, 30, 50_000) == P.MAV_RESULT_ACCEPTED
        assert c.command(P.MAV_CMD_DO_SET_MODE, 1, 15) == P.MAV_RESULT_ACCEPTED
        pitch = math.degrees(vehicle.model.pitch_offset_rad) + 2.0
        seen = c.stream_targets(1.0, hz=50.0, roll_deg=30.0, pitch_deg=pitch)   # 5 s of vehicle time
        r = roll_deg(seen)
        assert abs(r[-1] - 30.0) < 3.0, r[-10:]
        assert vehicle.stats()["status"] is None
        trim = vehicle.vehicle._rudder_trim
        assert abs(vehicle.vehicle._rudder_set - trim) < 1e-6        # yaw 0: rudder at its trim
        c.stream_targets(0.1, hz=50.0, roll_deg=30.0, pitch_deg=pitch, yaw_deg=18.0)
        time.sleep(0.05)
        assert abs(vehicle.vehicle._rudder_set - (trim + 0.1)) < 1e-6    # 18 deg = pi / 10: rudder + 0.1


def test_run_sitl_serves_for_a_duration(capsys):
    port = free_udp_port()
    t0 = time.monotonic()
    rc = run_sitl("circle_wind", model="reduced", listen=f"udpin:127.0.0.1:{port}", speedup=20.0,
                  duration_s=4.0)
    assert rc == 0 and time.monotonic() - t0 < 3.0
    line = capsys.readouterr().out.strip()
    assert f"udpin:127.0.0.1:{port}" in line and "ardupilot" in line and "reduced" in line


@pytest.mark.parametrize("model", ["jsbsim", "reduced"])
def test_the_wind_shows_in_the_ground_velocity_over_mavlink(model):
    """GLOBAL_POSITION_INT's ground velocity minus VFR_HUD's airspeed along the heading is the
    mission's wind (4 m/s from the west), as a ground station would measure it."""
    mission = load_mission("circle_wind")
    assert mission.wind.east_m_s == 4.0 and mission.wind.north_m_s == 0.0
    with vehicle_and_client(mission, model=model, speedup=10.0) as (vehicle, c, _):
        c.hello()
        for stream in (6, 11):                     # POSITION, EXTRA2 at 10 Hz
            c.mav.request_data_stream_send(1, 1, stream, 10, 1)
        got = c.collect(6.0, types=("GLOBAL_POSITION_INT", "VFR_HUD"))
    felt, airspeed = [], None
    for m in got:
        if m.get_type() == "VFR_HUD":
            airspeed = m.airspeed
        elif airspeed is not None and m.hdg != 65535:
            hdg = math.radians(m.hdg / 100.0)
            felt.append((m.vx / 100.0 - airspeed * math.cos(hdg), m.vy / 100.0 - airspeed * math.sin(hdg)))
    assert len(felt) > 100
    fn, fe = (sum(f[i] for f in felt) / len(felt) for i in (0, 1))
    assert abs(fn) < 0.4 and abs(fe - 4.0) < 0.4, (fn, fe)


def test_the_wind_message_carries_the_estimate_guidance_is_handed():
    """The SITL's WIND message is the mission's wind *estimate* (here the mean plus a bias),
    not the true wind: the same estimate `uavguide sim` hands guidance."""
    text = CALM.replace("wind: {north_m_s: 0, east_m_s: 0}",
                        "wind: {north_m_s: 0, east_m_s: 4, estimate: {bias_ned_m_s: [1.0, 0, 0]}}")
    mission = load_mission_text(text, "bias.yaml")
    with vehicle_and_client(mission, speedup=10.0) as (vehicle, c, _):
        c.hello()
        c.mav.request_data_stream_send(1, 1, 12, 2, 1)            # EXTRA3: WIND
        got = c.collect(1.0, types=("WIND",))
    assert got
    w = got[-1]
    # (n, e) = (1, 4): 4.12 m/s, coming FROM the south-west quadrant (the wind blows to NE)
    assert abs(w.speed - math.hypot(1.0, 4.0)) < 1e-3
    assert abs(w.direction - (math.degrees(math.atan2(-4.0, -1.0)) % 360.0)) < 1e-2


def _fly_alone(mission, model: str, mode: str, seconds: float, autopilot: str = "ardupilot"):
    """Fly the SITL vehicle by itself (no companion, as fast as it computes) and return its
    true state every tick: (boot s, physics s, N, E, D m, roll, pitch, yaw rad)."""
    vehicle = SitlVehicle(mission, model=model, listen=f"udpin:127.0.0.1:{free_udp_port()}",
                          speedup=math.inf, initial_mode=mode, autopilot=autopilot)
    vehicle.truth = []
    try:
        vehicle.run(duration_s=seconds)
    finally:
        vehicle.close()
    return np.asarray(vehicle.truth, float)


@pytest.mark.parametrize("model, mode, autopilot", [("reduced", "FBWA", "ardupilot"), ("jsbsim", "FBWA", "ardupilot"),
                                                    ("jsbsim", "POSCTL", "px4")])
def test_pilot_modes_fly_wings_level_at_the_entry_altitude(calm, model, mode, autopilot):
    # a pilot with centred sticks: roll 0, the heading kept, the altitude of mode entry held,
    # so a companion that connects late takes over a trimmed aircraft (the SITL used to
    # loiter in FBWA from the circle's centre: ~47 deg of bank at any moment guidance began)
    tr = _fly_alone(calm, model, mode, 30.0, autopilot)
    roll, yaw, alt = tr[:, 5], tr[:, 7], -tr[:, 4]
    assert np.max(np.abs(np.degrees(roll))) < 1.0                  # measured 0.0 (reduced) / 0.008 deg (JSBSim)
    assert np.max(np.abs(np.degrees(yaw - yaw[0]))) < 2.0          # heading 90 deg kept: measured 0.0 / 0.20
    assert np.max(np.abs(alt - 50.0)) < 1.0                        # measured 0.0 / 0.004 m
    east = tr[:, 3]
    assert east[-1] - east[0] == pytest.approx(30.0 * calm.airframe.airspeed_m_s, rel=0.05)   # straight east


def test_loiter_still_circles_by_itself(calm):
    tr = _fly_alone(calm, "reduced", "LOITER", 40.0)
    late = np.degrees(tr[tr[:, 1] > 25.0, 5])
    assert abs(late.mean() - loiter_bank_deg(calm)) < 2.0          # the 60 m circle's bank


def test_a_lost_aircraft_says_emergency_and_freezes(calm):
    # the ``crash`` fault (as when the model ends in a stall): HEARTBEAT system_status
    # EMERGENCY from then on, one STATUSTEXT of severity EMERGENCY, the last state streamed
    with vehicle_and_client(calm, speedup=10.0, faults=("crash@4",)) as (vehicle, c, _):
        c.hello()
        c.command(P.MAV_CMD_SET_MESSAGE_INTERVAL, 30, 100_000)
        got = c.collect(0.8, types=("HEARTBEAT", "STATUSTEXT", "ATTITUDE"))
    texts = [m for m in got if m.get_type() == "STATUSTEXT"]
    assert len(texts) == 1 and texts[0].severity == 0 and "aircraft lost (crash)" in texts[0].text
    hbs = [m for m in got if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1]
    assert hbs and hbs[-1].system_status == 6                       # MAV_STATE_EMERGENCY
    att = [m for m in got if m.get_type() == "ATTITUDE" and m.time_boot_ms > 4500]
    assert len(att) > 5 and len({(m.roll, m.pitch, m.yaw) for m in att}) == 1
    assert vehicle.stats()["status"] == "crash"

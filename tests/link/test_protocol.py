"""MAVLink facts shared by the daemon and the vehicle: quaternions, masks, modes, limits."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavguide.link import protocol as p
from uavguide.errors import UavguideError
from uavguide.link.connection import LinkError, load_signing_key
from uavguide.types import AttitudeCommand


@settings(max_examples=300, deadline=None)
@given(r=st.floats(-3.1, 3.1), pt=st.floats(-1.5, 1.5), y=st.floats(-3.1, 3.1))
def test_quaternion_round_trip(r, pt, y):
    q = p.euler_to_quaternion(r, pt, y)
    assert sum(v * v for v in q) == pytest.approx(1.0)
    r2, p2, y2 = p.quaternion_to_euler(q)
    assert (r2, p2) == pytest.approx((r, pt), abs=1e-9)
    assert math.cos(y2 - y) == pytest.approx(1.0, abs=1e-9)


def test_known_quaternion():
    w, x, y, z = p.euler_to_quaternion(math.radians(30), 0.0, 0.0)
    assert (w, x, y, z) == pytest.approx((math.cos(math.radians(15)), math.sin(math.radians(15)), 0, 0))
    with pytest.raises(ValueError):
        p.quaternion_to_euler((0, 0, 0, 0))


def cmd(roll=0.2, pitch=0.05, thrust=None):
    return AttitudeCommand(0.0, roll, pitch, pitch, thrust, 11.5, 0.1)


def test_ardupilot_target_has_zero_yaw_and_ignores_rates_and_throttle():
    t = p.encode_attitude_target(cmd(), p.Profile.ARDUPILOT, 0.4)
    r, pt, y = p.quaternion_to_euler(t.q)
    assert (r, pt, y) == pytest.approx((0.2, 0.05, 0.0))
    assert t.type_mask == p.MASK_IGNORE_RATES | p.MASK_IGNORE_THROTTLE
    t = p.encode_attitude_target(cmd(thrust=0.6), p.Profile.ARDUPILOT, 0.4)
    assert t.type_mask == p.MASK_IGNORE_RATES and t.thrust == 0.6


def test_px4_target_always_carries_thrust():
    t = p.encode_attitude_target(cmd(), p.Profile.PX4, 0.4)
    assert t.thrust == 0.4 and t.thrust_body[0] == 0.4
    assert not t.type_mask & p.MASK_IGNORE_THROTTLE


def test_command_problems():
    lim = p.CommandLimits()
    assert p.command_problem(cmd(), lim) is None
    assert "non-finite" in p.command_problem(cmd(roll=float("nan")), lim)
    assert "roll" in p.command_problem(cmd(roll=math.radians(50)), lim)
    assert "roll" in p.command_problem(cmd(roll=math.radians(-50)), lim)       # both sides
    assert "pitch" in p.command_problem(cmd(pitch=math.radians(-40)), lim)
    assert "pitch" in p.command_problem(cmd(pitch=math.radians(40)), lim)
    assert "thrust" in p.command_problem(cmd(thrust=1.5), lim)


def test_modes():
    assert p.px4_mode_name(p.PX4_OFFBOARD) == "OFFBOARD"
    assert p.px4_mode_name(p.PX4_RTL) == "AUTO.RTL"
    assert p.PX4_OFFBOARD == 6 << 16
    assert p.mode_name(p.Profile.ARDUPILOT, 15) == "GUIDED"
    # names beyond the SITL's own modes come from pymavlink's maps: QuadPlane, newer PX4 modes
    assert p.mode_name(p.Profile.ARDUPILOT, 19) == "QLOITER" and p.mode_name(p.Profile.ARDUPILOT, 21) == "QRTL"
    assert p.px4_mode_name(8 << 16) == "RATTITUDE" and p.px4_mode_name(4 << 16 | 7 << 24) == "AUTO.RTGS"
    assert p.mode_name(p.Profile.ARDUPILOT, 200) == "MODE200"                     # unknown: its number


def test_signing_keys(tmp_path):
    f = tmp_path / "k"
    f.write_text("correct horse battery staple\n")
    k = load_signing_key(f)
    assert len(k) == 32
    f.write_text("ab" * 32)
    assert load_signing_key(f) == bytes([0xAB]) * 32
    f.write_text("")
    # a key file that cannot be used is bad input (exit 2), not a link failure at run time
    with pytest.raises(UavguideError, match="empty") as err:
        load_signing_key(f)
    assert not isinstance(err.value, LinkError)
    with pytest.raises(UavguideError, match="cannot read"):
        load_signing_key(tmp_path / "missing")

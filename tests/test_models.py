"""The simulated aircraft: reduced-order response, turn geometry, wind, limits, exactness."""

import math

import pytest

from uavguide.commands import G_M_S2
from uavguide.sim.reduced import ReducedOrderModel, ReducedParams
from uavguide.sim.unicycle import UnicycleModel
from uavguide.types import AttitudeCommand


def cmd(roll_deg=0.0, gamma_deg=0.0, thrust=0.5, u=0.0):
    return AttitudeCommand(0.0, math.radians(roll_deg), math.radians(gamma_deg), math.radians(gamma_deg),
                           thrust, 11.5, u)


def reduced(**kw):
    return ReducedOrderModel(ReducedParams(**kw), north_m=0.0, east_m=0.0, altitude_m=100.0,
                             heading_rad=0.0, airspeed_m_s=11.5)


def test_roll_step_response():
    m = reduced()
    peak, t90, t = 0.0, None, 0.0
    for _ in range(600):
        m.step(cmd(30.0), 1 / 240)
        t += 1 / 240
        peak = max(peak, m.x[4])
        if t90 is None and m.x[4] >= 0.9 * math.radians(30):
            t90 = t
    assert 0.3 < t90 < 0.8
    assert peak < math.radians(30) * 1.05
    assert m.state().roll_rad == pytest.approx(math.radians(30), rel=1e-3)


def test_coordinated_turn_radius():
    m = reduced()
    for _ in range(600):            # settle the bank
        m.step(cmd(30.0), 1 / 60)
    s0 = m.state()
    rate = s0.yaw_rate_rad_s
    assert rate == pytest.approx(G_M_S2 * math.tan(math.radians(30)) / 11.5, rel=1e-3)
    # a full circle returns to its start: radius Va^2 / (g tan phi)
    pts = []
    steps = int(round(2 * math.pi / rate * 60))
    for _ in range(steps):
        m.step(cmd(30.0), 1 / 60)
        pts.append((m.x[0], m.x[1]))
    n = [p[0] for p in pts]
    radius = (max(n) - min(n)) / 2
    assert radius == pytest.approx(11.5 ** 2 / (G_M_S2 * math.tan(math.radians(30))), rel=0.01)


def test_wind_adds_to_ground_velocity_and_limits_hold():
    m = ReducedOrderModel(ReducedParams(), north_m=0.0, east_m=0.0, altitude_m=100.0, heading_rad=0.0,
                          airspeed_m_s=11.5, wind_ned_m_s=(0.0, 4.0, 0.0))
    for _ in range(600):
        m.step(cmd(80.0, 40.0), 1 / 60)   # beyond both limits
    s = m.state()
    assert abs(s.roll_rad) <= math.radians(45) + 1e-12
    assert s.pitch_rad == pytest.approx(math.radians(15), abs=1e-6)
    m2 = ReducedOrderModel(ReducedParams(), north_m=0.0, east_m=0.0, altitude_m=100.0, heading_rad=0.0,
                           airspeed_m_s=11.5, wind_ned_m_s=(0.0, 4.0, 0.0))
    m2.step(cmd(0.0), 1 / 60)
    s2 = m2.state()
    assert s2.v_north_m_s == pytest.approx(11.5, rel=1e-6)
    assert s2.v_east_m_s == pytest.approx(4.0, abs=1e-9)


def test_ground_impact_is_a_named_status():
    m = ReducedOrderModel(ReducedParams(), north_m=0.0, east_m=0.0, altitude_m=1.0, heading_rad=0.0,
                          airspeed_m_s=11.5)
    for _ in range(300):
        m.step(cmd(0.0, -15.0), 1 / 60)
        if m.status is not None:
            break
    assert m.status is not None and m.status.value == "ground_impact"


def test_unicycle_is_exact_for_a_held_turn_rate():
    a = UnicycleModel(north_m=0.0, east_m=0.0, altitude_m=0.0, heading_rad=0.3, speed_m_s=1.0,
                      wind_ned_m_s=(0.5, 0.0, 0.0))
    b = UnicycleModel(north_m=0.0, east_m=0.0, altitude_m=0.0, heading_rad=0.3, speed_m_s=1.0,
                      wind_ned_m_s=(0.5, 0.0, 0.0))
    a.step(cmd(u=0.7), 2.0)
    for _ in range(2000):
        b.step(cmd(u=0.7), 0.001)
    assert (a.n, a.e, a.alpha) == pytest.approx((b.n, b.e, b.alpha), abs=1e-9)
    # closed form: circle of radius s/u plus the drift
    r = 1.0 / 0.7
    assert a.n == pytest.approx(r * (math.sin(0.3 + 1.4) - math.sin(0.3)) + 1.0, abs=1e-12)

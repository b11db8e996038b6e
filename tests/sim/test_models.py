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


def _second_order_step(t, wn, zeta):
    """Unit step response of x'' + 2 zeta wn x' + wn^2 x = wn^2 (underdamped, zeta < 1)."""
    wd = wn * math.sqrt(1.0 - zeta ** 2)
    return 1.0 - math.exp(-zeta * wn * t) * (math.cos(wd * t) + zeta * wn / wd * math.sin(wd * t))


def test_roll_step_response():
    """The roll loop p_dot = kp (phi_c - phi) - kd p is the second-order system of
    wn = sqrt(kp), zeta = kd / (2 wn): its 90 % rise time and overshoot are closed forms
    (the 30 deg step stays below the roll-rate limit, so the loop is linear throughout)."""
    m = reduced()
    wn = math.sqrt(m.p.roll_kp)
    zeta = m.p.roll_kd / (2.0 * wn)
    lo, hi = 0.0, 2.0                                  # bisect the closed form for its 90 % time
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _second_order_step(mid, wn, zeta) < 0.9 else (lo, mid)
    t90_exact = hi                                     # 0.5694 s for wn 6, zeta 0.9
    overshoot = math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta ** 2))   # 0.152 %
    peak, t90, t, max_rate = 0.0, None, 0.0, 0.0
    for _ in range(600):
        m.step(cmd(30.0), 1 / 240)
        t += 1 / 240
        peak = max(peak, m.x[4])
        max_rate = max(max_rate, abs(m.x[5]))
        if t90 is None and m.x[4] >= 0.9 * math.radians(30):
            t90 = t
    assert max_rate < m.p.roll_rate_limit_rad_s                      # linear: the closed form applies
    assert t90 == pytest.approx(t90_exact, abs=1 / 240 + 1e-9)       # measured 0.5708 s (one step)
    assert peak == pytest.approx(math.radians(30) * (1 + overshoot), rel=2e-4)   # measured 30.0457 deg
    assert m.state().roll_rad == pytest.approx(math.radians(30), rel=1e-4)


def test_coordinated_turn_radius():
    m = reduced()
    for _ in range(600):            # settle the bank
        m.step(cmd(30.0), 1 / 60)
    s0 = m.state()
    # the Euler yaw rate of the body rates (p, q, r): (q sin(roll) + r cos(roll)) / cos(pitch)
    rate = (s0.pitch_rate_rad_s * math.sin(s0.roll_rad) + s0.yaw_rate_rad_s * math.cos(s0.roll_rad)) \
        / math.cos(s0.pitch_rad)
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


def test_body_rates_carry_the_attitude_change():
    """The model's rates are body rates (MAVLink ATTITUDE): converted to Euler-angle rates
    (Z-Y-X: phi_dot = p + (q sin phi + r cos phi) tan theta, theta_dot = q cos phi - r sin phi,
    psi_dot = (q sin phi + r cos phi) / cos theta) they move the attitude the way the model
    does, in a banked climbing turn and while rolling in."""
    m = reduced()
    dt = 1 / 240
    checked = 0
    for i in range(400):
        m.step(cmd(35.0 if i > 100 else -10.0, 8.0), dt)   # rolling from -10 to 35 deg, climbing
        if i in (120, 160, 399):
            s0 = m.state()
            phi, th = s0.roll_rad, s0.pitch_rad
            p, q, r = s0.roll_rate_rad_s, s0.pitch_rate_rad_s, s0.yaw_rate_rad_s
            rates = (p + (q * math.sin(phi) + r * math.cos(phi)) * math.tan(th),
                     q * math.cos(phi) - r * math.sin(phi),
                     (q * math.sin(phi) + r * math.cos(phi)) / math.cos(th))
            m.step(cmd(35.0, 8.0), dt)
            s1 = m.state()
            for rate, now, before in zip(rates, (s1.roll_rad, s1.pitch_rad, s1.yaw_rad),
                                         (s0.roll_rad, s0.pitch_rad, s0.yaw_rad)):
                change = now - before
                # one step of the rates: the change agrees to first order (error ~ rate change x dt)
                assert abs(before + rate * dt - now) <= 0.05 * abs(change) + 2e-5, (i, rate, change)
            assert abs(s1.yaw_rad - s0.yaw_rad) > 1e-4          # it is turning: the check has teeth
            checked += 1
    assert checked == 3

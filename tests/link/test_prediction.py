"""The daemon's state prediction (``uavguide.link.telemetry.propagate_state``) against JSBSim.

Over a lossy or slow link the daemon predicts each cycle's state one round trip ahead; this
checks that prediction against what the JSBSim aircraft then did, in light turbulence on the
seed sinusoid: the climb rate moved by the pitch rate, and the constant turn, must beat the
naive predictions (constant climb rate, a straight line) by a clear margin.  Measured when
written (90 s flown, 0.2 s ahead): climb-rate error 0.19 against 0.29 m/s (ratio 0.66),
altitude 0.021 against 0.030 m (0.71), horizontal 0.012 against 0.042 m (0.29).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavguide.link.telemetry import propagate_state
from uavguide.mission.loader import load_mission
from uavguide.laws import build_law
from uavguide.sim.build import build_model

AHEAD_STEPS = 12           # 0.2 s at 60 Hz: the round trip of a 100 ms link


@pytest.fixture(scope="module")
def flown():
    m = load_mission("seed000_sinusoid")
    init = next(iter(m.initial_states_map().values()))
    ac = build_model(m, init, "jsbsim", seed=0)
    law = build_law(m, ac.pitch_offset_rad, init)
    rate, sub = m.guidance.rate_hz, m.model_steps_per_guidance("jsbsim")
    states = []
    for k in range(int(90 * rate)):
        ac.t_s = k / rate
        st = ac.state()
        states.append(st)
        cmd = law.step(st).command
        for _ in range(sub):
            ac.step(cmd, 1.0 / (rate * sub))
    return states, rate


def _rms(a) -> float:
    return float(np.sqrt(np.mean(np.square(a))))


def test_the_prediction_beats_holding_the_climb_rate_and_flying_straight(flown):
    states, rate = flown
    tau = AHEAD_STEPS / rate
    err = {k: [] for k in ("vd", "vd_hold", "d", "d_hold", "ne", "ne_straight")}
    for k in range(int(30 * rate), len(states) - AHEAD_STEPS):      # after the capture of the path
        s0, s1 = states[k], states[k + AHEAD_STEPS]
        pos = (s0.north_m, s0.east_m, s0.down_m, s0.v_north_m_s, s0.v_east_m_s, s0.v_down_m_s)
        att = (s0.roll_rad, s0.pitch_rad, s0.yaw_rad, s0.roll_rate_rad_s, s0.pitch_rate_rad_s, s0.yaw_rate_rad_s)
        n, e, d, _, _, vd, *_ = propagate_state(pos, att, (s0.wind_north_m_s, s0.wind_east_m_s,
                                                           s0.wind_down_m_s), tau, tau)
        err["vd"].append(vd - s1.v_down_m_s)
        err["vd_hold"].append(s0.v_down_m_s - s1.v_down_m_s)
        err["d"].append(d - s1.down_m)
        err["d_hold"].append(s0.down_m + s0.v_down_m_s * tau - s1.down_m)
        err["ne"].append(math.hypot(n - s1.north_m, e - s1.east_m))
        err["ne_straight"].append(math.hypot(s0.north_m + s0.v_north_m_s * tau - s1.north_m,
                                             s0.east_m + s0.v_east_m_s * tau - s1.east_m))
    r = {k: _rms(v) for k, v in err.items()}
    assert r["vd_hold"] > 0.1          # the aircraft does change its climb rate: the check has teeth
    assert r["vd"] < 0.8 * r["vd_hold"], r
    assert r["d"] < 0.85 * r["d_hold"], r
    assert r["ne"] < 0.5 * r["ne_straight"], r

"""``uavguide bench-step``: guidance step cost per path type and simulation speed.

Prints figures; asserts nothing (timing goals are read, not tested).
Targets: GVF step p99 <= 50 us and reduced-order simulation >= 1000x real time
(foundation issue); JSBSim with its autopilot and GVF in the loop >= 100x (JSBSim
issue).  seed000_sinusoid flies as shipped (light turbulence, on every model since
issue 8) and, on the reduced model, also in steady wind.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from uavguide.commands import OuterLoopConfig
from uavguide.guidance.base import GuidanceLaw
from uavguide.guidance.gvf import GvfGains, GvfLaw
from uavguide.paths.spec import path_from_spec
from uavguide.types import VehicleState

from uavguide.geometry.arrays import FloatArray

if TYPE_CHECKING:
    from uavguide.mission.schema import Mission

STEP_TARGET_P99_US = 50.0
RTF_TARGET = 1000.0
JSBSIM_RTF_TARGET = 100.0
STEP3D_TARGET_P99_US = 100.0
RTF_REPEATS = 3            # the fastest of this many flights: the machine is shared and noisy

BENCH_PATHS: dict[str, dict[str, Any]] = {
    "line": {"type": "line", "angle_deg": 45},
    "circle": {"type": "circle", "radius_m": 80},
    "ellipse": {"type": "ellipse", "semi_major_m": 120, "semi_minor_m": 60, "rotation_deg": 30},
    "sinusoid": {"type": "sinusoid", "amplitude_m": 50, "omega_rad_m": 0.0251},
    "cassini": {"type": "cassini", "a_m": 110, "c_m": 109},
    "figure8": {"type": "figure8", "half_length_m": 150, "half_width_m": 60},
    "expression": {"type": "expression", "expression": "(x/100)**4 + (y/100)**4 - 1"},
    "moving circle": {"type": "circle", "radius_m": 80,
                      "frame": {"origin_m": [0, 0], "velocity_m_s": [1, 2], "rotation_deg": 20}},
}


def time_law_steps(spec: dict[str, Any], samples: int, seed: int = 0) -> FloatArray:
    """Per-step wall time (us) of GvfLaw.step at random states within 200 m of the origin."""
    law = GvfLaw(path_from_spec(spec), GvfGains(0.01, 1.0), OuterLoopConfig())
    rng = np.random.default_rng(seed)
    pos = rng.uniform(-200, 200, (samples, 2))
    hdg = rng.uniform(-math.pi, math.pi, samples)
    states = [VehicleState(i * 0.0167, float(p[0]), float(p[1]), -50.0,
                           11.5 * math.cos(h), 11.5 * math.sin(h) + 4.0, 0.0, 0.0, 0.0, float(h),
                           0.0, 0.0, 0.0, 11.5, 0.0, 4.0, 0.0)
              for i, (p, h) in enumerate(zip(pos, hdg))]
    for s in states[:200]:       # warm up
        law.step(s)
    return _time_steps(law, states)


def _time_steps(law: GuidanceLaw, states: Sequence[VehicleState]) -> FloatArray:
    """Wall time (us) of each ``law.step`` over ``states``, in order."""
    out = np.empty(len(states))
    perf = time.perf_counter_ns
    step = law.step
    for i, s in enumerate(states):
        t0 = perf()
        step(s)
        out[i] = (perf() - t0) / 1000.0
    return out


def time_mission_law_steps(mission: Mission, samples: int, seed: int = 0) -> FloatArray:
    """Per-step wall time (us) of a mission's law, one fresh law per 500 steps (so that path
    managers and virtual coordinates see realistic, not accumulated, state), at random
    states within 100 m of points of the path."""
    from uavguide.guidance.base import law_geometry_ned
    from uavguide.laws import build_law

    rng = np.random.default_rng(seed)
    law = build_law(mission, 0.04)
    geometry = law_geometry_ned(law)
    if geometry is None:
        raise ValueError(f"{mission.name}: law {mission.guidance.law!r} has no 3-D path to sample states about")
    pts = np.concatenate([np.asarray(s_, float) for s_ in geometry])
    out = np.empty(samples)
    perf = time.perf_counter_ns
    for i in range(samples):
        if i % 500 == 0:
            law = build_law(mission, 0.04)
        p = pts[rng.integers(len(pts))] + rng.uniform(-100, 100, 3) * (1, 1, 0.2)
        h = float(rng.uniform(-math.pi, math.pi))
        st = VehicleState(i / 60.0, float(p[0]), float(p[1]), float(p[2]), 11.5 * math.cos(h),
                          11.5 * math.sin(h) + 4.0, 0.0, 0.0, 0.05, h, 0.0, 0.0, 0.0, 11.5, 0.0, 4.0, 0.0)
        t0 = perf()
        law.step(st)
        out[i] = (perf() - t0) / 1000.0
    return out


#: a path of each kind, for the registry's step times: every law flies those it supports
REGISTRY_PATHS: dict[str, dict[str, Any]] = {
    "line": {"type": "line", "angle_deg": 45, "altitude_m": 50},
    "circle": {"type": "circle", "radius_m": 80, "altitude_m": 50},
    "sinusoid": {"type": "sinusoid", "amplitude_m": 50, "omega_rad_m": 0.0251, "altitude_m": 50},
    "waypoints": {"type": "waypoints", "waypoints_m": [[0, 0, 50], [300, 0, 60], [300, 300, 60], [0, 300, 50]],
                  "closed": True, "guidance_path": False},
    "parametric": {"type": "parametric", "curve": {"type": "figure8_3d", "center_ned_m": [0, 0, -70],
                                                   "half_length_m": 150, "half_width_m": 60}},
}


def time_registry_law_steps(law_name: str, path_spec: dict[str, Any], samples: int, seed: int = 0) -> FloatArray:
    """Per-step wall time (us) of a registry law built with its defaults (``guidance: {law:
    NAME}``) on ``path_spec``, over the states of a flight: the law flies the path on the
    reduced-order model in 4 m/s of wind, then a fresh law is timed on those states in order
    (as in flight: each step near the last, so path queries search from their last answer)."""
    from uavguide.laws import build_law
    from uavguide.mission.loader import mission_from_data
    from uavguide.sim.runner import SimOptions, fly_mission

    mission = mission_from_data({"name": "bench", "model": "reduced", "path": path_spec,
                                 "initial_state": {"north_m": -150, "east_m": -20, "altitude_m": 50,
                                                   "heading_deg": 0},
                                 "guidance": {"law": law_name}, "wind": {"north_m_s": 0, "east_m_s": 4},
                                 "sim": {"duration_s": samples / 60.0, "physics_rate_hz": 60}}, "bench")
    st = fly_mission(mission, SimOptions()).log.runs[0].channels["state"]
    states = [VehicleState(*row) for row in zip(*(np.asarray(st[f], float).tolist() for f in VehicleState._fields))]
    law = build_law(mission, 0.04, next(iter(mission.initial_states_map().values())))
    return _time_steps(law, states)


def bench_registry(samples: int = 5000) -> None:
    """Print p50/p99 step time of every law of the registry on each path kind it flies."""
    from uavguide.laws import LAWS

    print(f"\nevery law of the registry, with its default gains, over {samples} steps of a flight "
          f"(targets p99 <= {STEP_TARGET_P99_US:.0f} us 2-D, {STEP3D_TARGET_P99_US:.0f} us 3-D)")
    print(f"{'law':<17} {'path':<11} {'p50 us':>8} {'p99 us':>8} {'max us':>9}")
    for name, cfg in LAWS.items():
        for kind, spec in REGISTRY_PATHS.items():
            if spec["type"] in cfg.path_types:
                us = time_registry_law_steps(name, spec, samples)
                print(f"{name:<17} {kind:<11} {np.percentile(us, 50):8.2f} {np.percentile(us, 99):8.2f} "
                      f"{us.max():9.1f}")


def bench_steps(samples: int = 20000, sim_seconds: float = 300.0) -> int:
    print(f"GVF step time over {samples} random states (target p99 <= {STEP_TARGET_P99_US:.0f} us)")
    print(f"{'path':<14} {'p50 us':>8} {'p99 us':>8} {'max us':>9}")
    for name, spec in BENCH_PATHS.items():
        us = time_law_steps(spec, samples)
        print(f"{name:<14} {np.percentile(us, 50):8.2f} {np.percentile(us, 99):8.2f} {us.max():9.1f}")

    from uavguide.mission.loader import load_mission
    from uavguide.sim.runner import SimOptions, fly_mission

    print(f"\n3-D laws: step time at random states within 100 m of the path (target p99 <= "
          f"{STEP3D_TARGET_P99_US:.0f} us)")
    print(f"{'law / mission':<34} {'p50 us':>8} {'p99 us':>8} {'max us':>9}")
    for mission_name in ("hgvf_holding_jsbsim", "hgvf_helix_jsbsim", "pgvf_figure8_jsbsim", "pgvf_ellipse3d_jsbsim"):
        us = time_mission_law_steps(load_mission(mission_name), samples)
        print(f"{mission_name:<34} {np.percentile(us, 50):8.2f} {np.percentile(us, 99):8.2f} {us.max():9.1f}")

    bench_registry(max(1000, samples // 4))

    print(f"\nsimulation real-time factor, {sim_seconds:.0f} s simulated, best of {RTF_REPEATS} "
          f"(targets: reduced >= {RTF_TARGET:.0f}x, JSBSim with autopilot and GVF >= "
          f"{JSBSIM_RTF_TARGET:.0f}x; loop and recording only)")
    for mission_name, model, turbulence in (("seed000_sinusoid", "reduced", None),
                                            ("seed000_sinusoid", "reduced", "none"),
                                            ("seed000_sinusoid", "jsbsim", None),
                                            ("seed000_cassini_moving", "unicycle", None)):
        m = load_mission(mission_name)
        walls = []
        for _ in range(RTF_REPEATS):
            res = fly_mission(m, SimOptions(model=model, duration_s=sim_seconds, turbulence=turbulence))
            walls.append(sum(r.wall_s for r in res.results))
        wall = min(walls)
        sim = sum(r.sim_s for r in res.results)
        rate = m.guidance.rate_hz
        steps = sim * rate
        phys = m.sim.fdm_rate_hz if model == "jsbsim" else m.sim.physics_rate_hz
        air = "steady wind" if turbulence == "none" else (
            f"{m.wind.turbulence.intensity} turbulence" if m.wind.turbulence.type != "none" else "steady wind")
        print(f"{mission_name:<24} {model:<9} {air:<18} guidance {rate:g} Hz, physics {phys:g} Hz: "
              f"{sim / wall:6.0f}x real time ({steps / wall:,.0f} guidance steps/s)")
    return 0


LATENCY_TARGET_P99_MS = 2.0
JITTER_TARGET_P99_MS = 2.0


def bench_link(seconds: float = 30.0, model: str = "jsbsim", mission_name: str = "circle_wind") -> int:
    """Fly ``mission_name`` for ``seconds`` against the built-in SITL vehicle (a separate
    process, real time) and print the daemon's latency and loop-jitter figures."""
    import tempfile

    from uavguide.flight import fly
    from uavguide.mission.loader import load_mission

    mission = load_mission(mission_name)
    with tempfile.TemporaryDirectory() as tmp:
        summary = fly(mission, log_dir=tmp, take_control=True, duration_s=seconds, speedup=1.0,
                      sitl_model=model, console=None)
    link = (summary or {}).get("link", {})

    def f(key: str, unit_scale: float = 1.0) -> float:
        v = link.get(key)
        return float("nan") if v is None else float(v) * unit_scale

    print(f"companion daemon vs SITL vehicle ({model}, separate process, UDP loopback, real time), "
          f"{mission_name}, {seconds:.0f} s, status {summary.get('status') if summary else None}")
    print(f"  cycle start -> SET_ATTITUDE_TARGET sent: p50 {f('cycle_to_send_us_p50') / 1000:.3f} ms, "
          f"p99 {f('cycle_to_send_us_p99') / 1000:.3f} ms (target p99 <= {LATENCY_TARGET_P99_MS} ms)")
    print(f"  telemetry arrival -> next target sent (includes the wait for the 60 Hz cycle): "
          f"p50 {f('telemetry_to_send_ms_p50'):.2f} ms, p99 {f('telemetry_to_send_ms_p99'):.2f} ms")
    print(f"  loop period jitter at 60 Hz: p99 {f('cycle_jitter_ms_p99'):.3f} ms "
          f"(target <= {JITTER_TARGET_P99_MS} ms); cycles {link.get('cycles')}, "
          f"targets sent {link.get('commands_sent')}")
    return 0

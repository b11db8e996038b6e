"""Many reduced-order flights at once: the single loop's physics and 2-D GVF law on numpy arrays.

A campaign flies thousands of flights of one mission with different winds, seeds, noise,
initial states and gains.  :func:`uavguide.sim.runner.fly_run` flies one aircraft with Python
floats (about 70,000 steps/s); here every state variable is one numpy array over the aircraft,
so a step costs a few hundred array operations whatever the number of aircraft.  What is
reproduced, per aircraft, is exactly what ``fly_mission(mission, SimOptions(model="reduced"))``
does for the mission's first initial state (run index 0):

* the reduced-order model (:mod:`uavguide.sim.reduced`: the same RK4 stages, limits, wrap of the
  heading and the same ground-impact / non-finite checks after each physics step, the status the
  last physics step of a guidance step set, one extra record after the end);
* the mission's wind (:mod:`uavguide.sim.wind`): mean, shear, turning direction, gusts and
  Dryden turbulence.  The turbulence depends on the position only through the altitude at which
  each block of ``_NOISE_BLOCK`` steps is made (its scales are recomputed when the altitude moved
  by more than ``DRYDEN_RESCALE_M``), so each aircraft keeps its own seeded
  :class:`~uavguide.sim.wind.DrydenTurbulence`, asked for each new block at its own altitude at
  the step the single loop asks at, and the block is read as an array;
* the sensor noise of ``runner._noisy``: the per-aircraft ``np.random.default_rng([seed, 0])``
  drawn in the same order (position 3, velocity 3, heading 1, those whose sigma is > 0), here as
  one (steps, k) block of standard normals at a time scaled by sigma.  numpy's Generator gives
  the same numbers drawn as one array as drawn one call at a time, and ``normal(0, s)`` is
  ``0 + s * standard_normal()`` (checked in tests/sim/test_batch.py);
* the law ``gvf`` (:class:`uavguide.guidance.gvf.GvfLaw`, both psi maps, the singular and
  excess-wind rules, static and moving frames) and the shared outer loops
  (:mod:`uavguide.commands`: course -> roll with the stall protection's bank limit, the altitude
  loop with its integrator and anti-windup, thrust or autopilot airspeed);
* command rejection: a non-finite command is never applied, the previous one (wings level at
  the start) is held and counted.

The wind estimate (``wind.estimate``: lag, bias, noise) is not used by the GVF law (it steers by
the ground velocity), so it changes no trajectory: only the kept flights' records, whose state
rows are made by the aircraft model's own ``state()`` (estimator included), carry it.

Not bit-identical: numpy's vectorised tan, atan, atan2, asin, acos, hypot and power differ from
``math``'s by an ulp in a few percent of the arguments (sin, cos, sqrt agree), so trajectories
agree to rounding (tests: 1e-9 m over whole flights) rather than bit for bit.

Figures (:func:`fly_batch`): those of :func:`uavguide.summary.run_summary`, accumulated step by
step (no per-step arrays kept for the flights not in ``keep``).  Cross-track error: the line's
and the circle's closed forms (:func:`uavguide.metrics.cross_track_closed_form`) every step; the
other curves keep the track (two floats per sample) and measure it per flight at the end with
:func:`uavguide.metrics.cross_track_m` (the ellipse's and the sinusoid's closed forms, about
3 ms and 12 ms per 120 s flight; the numeric method for the rest, about 0.1 s per 120 s flight
on a loaded 2-core machine, far more than the flight itself).  Timing figures: ``realtime_factor`` is amortised (the batch's wall time
shared equally by its flights); ``guidance_step_us_p50`` / ``_p99`` are None (there is no
per-aircraft step time), and so is every kept record's ``guidance_step_us``.

Cost: a step is a few hundred array operations, so the batch pays off from about 10 aircraft; on
a loaded 2-core machine, 120 s circle flights ran at 0.44 million aircraft-steps/s with 1000
aircraft (35x the single loop) and 0.9 million with 10,000 (61x).  Group flights by
:func:`batch_key` to batch them.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from uavguide.errors import SimError
from uavguide.geometry.angles import wrap_pi_exact_array as _wrap_pi
from uavguide.geometry.constants import G_M_S2
from uavguide.guidance.gvf import MIN_DENOMINATOR_M_S, MIN_REL_SPEED_M_S, SINGULAR_V
from uavguide.laws import outer_loop_config
from uavguide.log.record import (
    COMMAND_FIELDS,
    DIAGNOSTIC_FIELDS,
    STATE_FIELDS,
    FlightLog,
    RunRecord,
)
from uavguide.metrics import cross_track_closed_form
from uavguide.names import PATH_TYPES_2D
from uavguide.paths.spec import path_from_spec
from uavguide.sim.build import build_model
from uavguide.sim.model import AIR_FIELDS, FlightStatus
from uavguide.sim.reduced import ReducedOrderModel
from uavguide.sim.runner import FlightResult, RunResult, flight_meta, rows_to_columns

#: the laws the batch flies (``batch_supported`` names the others)
BATCH_LAWS = ("gvf",)
#: cross-track error accumulated step by step in closed form (others: the track is kept and
#: measured per flight at the end with ``uavguide.metrics.cross_track_m``)
STEPWISE_CROSS_TRACK = ("line", "circle")
#: noise standard normals pre-drawn per aircraft and block (bounds the memory: A x steps x 7 floats)
_NOISE_VALUES_PER_BLOCK = 1 << 22

#: one numpy array per aircraft (floats, booleans or integers); plain ndarray at run time
#: (numpy.typing costs about 0.2 s to import)
if TYPE_CHECKING:
    import numpy.typing as npt

    _Arr = npt.NDArray[Any]
else:
    _Arr = np.ndarray
_COMPLETED, _GROUND, _NONFINITE = 0, 1, 2
_STATUS_NAMES = {_COMPLETED: FlightStatus.COMPLETED.value, _GROUND: FlightStatus.GROUND_IMPACT.value,
                 _NONFINITE: FlightStatus.NON_FINITE_STATE.value}


@dataclass
class BatchFlight:
    """One flight of a batch: the figures ``run_summary`` gives for it (see the module docstring
    for the timing figures), its run name, status, simulated time (s), rejected commands, and
    for the flights in ``keep`` the whole :class:`~uavguide.sim.runner.FlightResult` (``result``;
    None for the others), for those in ``track`` the ground track (``track``: north_m, east_m
    arrays at every recorded sample, the state rows' own numbers; None for the others)."""

    mission: str
    run: str
    status: str
    sim_s: float
    rejected_commands: int
    figures: dict[str, Any]
    result: FlightResult | None = None
    track: tuple[np.ndarray, np.ndarray] | None = None


def batch_supported(mission, model: str) -> str | None:
    """None when :func:`fly_batch` flies ``mission`` on ``model`` exactly as ``fly_run`` does,
    else a short reason (the caller flies that mission with the single loop)."""
    if model != "reduced":
        return f"model {model!r}: the batch flies the reduced-order model only"
    law = mission.guidance.law
    if law not in BATCH_LAWS:
        return f"law {law!r}: the batch flies {', '.join(BATCH_LAWS)} only"
    if mission.path.type not in PATH_TYPES_2D:
        return f"path type {mission.path.type!r}: the batch flies 2-D implicit paths only"
    return None


def batch_key(mission) -> tuple:
    """What the missions of one :func:`fly_batch` call must share (law, guidance and physics
    rates, duration, path): group flights by this key to batch them."""
    import json

    return (mission.guidance.law, float(mission.guidance.rate_hz), float(mission.sim.physics_rate_hz),
            float(mission.sim.duration_s), json.dumps(mission.path_spec(), sort_keys=True))


def _check_batch(missions: list, model: str) -> None:
    """ValueError naming the first difference the batch cannot fly together (or a reason)."""
    if not missions:
        raise ValueError("fly_batch needs at least one mission")
    m0 = missions[0]
    spec0 = m0.path_spec()
    for i, m in enumerate(missions):
        why = batch_supported(m, model)
        if why is not None:
            raise ValueError(f"missions[{i}] ({m.name}): cannot be flown in a batch: {why}")
        for what, a, b in (("guidance.law", m.guidance.law, m0.guidance.law),
                           ("guidance.rate_hz", m.guidance.rate_hz, m0.guidance.rate_hz),
                           ("sim.physics_rate_hz", m.sim.physics_rate_hz, m0.sim.physics_rate_hz),
                           ("sim.duration_s", m.sim.duration_s, m0.sim.duration_s)):
            if a != b:
                raise ValueError(f"missions[{i}] ({m.name}): {what} is {a!r}, missions[0] ({m0.name}) has {b!r}: "
                                 "a batch shares the model, rates, duration and path")
        if i and m.path_spec() != spec0:
            raise ValueError(f"missions[{i}] ({m.name}): path {m.path_spec()} differs from missions[0] ({m0.name}) "
                             f"path {spec0}: a batch flies one path")


class _Wind:
    """The wind of every aircraft still flying at one time and their altitudes (NED, m/s), as
    ``WindModel.velocity_ned`` computes it, each aircraft's turbulence read from its block."""

    def __init__(self, models: list):
        winds = [m.wind_model for m in models]
        a = len(winds)
        self.mean = np.array([w.mean_ned_m_s for w in winds]).T.copy()          # (3, A)
        sh = [w.shear for w in winds]
        self.has_shear = np.array([s is not None for s in sh])
        self.any_shear = bool(self.has_shear.any())
        self.power = np.array([s is not None and s.profile == "power" for s in sh])
        self.h_ref = np.array([s.reference_altitude_m if s is not None else 1.0 for s in sh])
        self.expo = np.array([s.exponent if s is not None else 1.0 for s in sh])
        self.z0 = np.array([s.roughness_m if s is not None else 0.5 for s in sh])
        self.log_ref = np.array([math.log(s.reference_altitude_m / s.roughness_m) if s is not None else 1.0
                                 for s in sh])
        self.rate = np.array([w.direction_rate_rad_s for w in winds])
        self.any_rate = bool(np.any(self.rate != 0.0))
        ng = max((len(w.gusts) for w in winds), default=0)
        # gusts padded to the most any aircraft has, (G, A) arrays; a pad gust never starts (factor 0)
        rows = [[w.gusts[g] if g < len(w.gusts) else None for w in winds] for g in range(ng)]
        self.g_start = np.array([[r.start_s if r else math.inf for r in row] for row in rows]).reshape(ng, a)
        self.g_rise = np.array([[r.rise_s if r else 1.0 for r in row] for row in rows]).reshape(ng, a)
        self.g_steady = np.array([[r.steady_s if r else 1.0 for r in row] for row in rows]).reshape(ng, a)
        self.g_fall = np.array([[r.fall_s if r else 1.0 for r in row] for row in rows]).reshape(ng, a)
        self.g_vel = np.array([[r.velocity_ned_m_s if r else (0.0, 0.0, 0.0) for r in row]
                               for row in rows]).reshape(ng, a, 3)
        self.turb = [w.turbulence for w in winds]
        self.has_turb = np.array([tb is not None for tb in self.turb])
        self.mean_plus_turb = np.array([w.mean_plus_turbulence for w in winds])
        self.any_turb = bool(self.has_turb.any())
        self.rate_hz = 0.0                    # (the turbulence's step rate: read only when any_turb)
        self.k0, self.n = 0, 0
        self.block = np.zeros((3, a, 1))
        if self.any_turb:
            first = next(tb for tb in self.turb if tb is not None)
            self.rate_hz = first.rate_hz
            self.k0, self.n = first.block_start, first.block_length
            self.block = np.zeros((3, a, self.n))
            for i in np.flatnonzero(self.has_turb):
                self._load(int(i), self.k0)

    def take(self, idx: np.ndarray) -> None:
        """Keep the aircraft at working positions ``idx`` (the others have ended)."""
        for name in ("has_shear", "power", "h_ref", "expo", "z0", "log_ref", "rate", "has_turb", "mean_plus_turb"):
            setattr(self, name, getattr(self, name)[idx])
        self.mean, self.block = self.mean[:, idx], self.block[:, idx]
        for name in ("g_start", "g_rise", "g_steady", "g_fall", "g_vel"):
            setattr(self, name, getattr(self, name)[:, idx])
        self.turb = [self.turb[i] for i in idx]

    def _load(self, i: int, k0: int) -> None:
        """Copy aircraft ``i``'s current turbulence block (NED, mean included when its model
        folds the mean in) into the batch's (3, A, n) block."""
        tb = self.turb[i]
        if tb.block_start != k0 or tb.block_length != self.block.shape[2]:
            raise SimError("DrydenTurbulence's blocks are not the batch's: its internals changed; "
                           "uavguide.sim.batch must follow them")
        self.block[:, i, :] = np.asarray(tb.block_ned, dtype=float)

    def velocity(self, t_s: float, h: np.ndarray):
        """(north, east, down) arrays of the true wind at ``t_s`` (s) and heights ``h`` (m above
        home); a new turbulence block is made for each aircraft at its own height, at the step
        the single loop makes it."""
        n, e, d = self.mean
        if self.any_shear:
            fp = np.where(h > 0.0, (h / self.h_ref) ** self.expo, 0.0)
            fl = np.where(h > self.z0, np.log(h / self.z0) / self.log_ref, 0.0)
            f = np.where(self.power, fp, fl)
            n, e = np.where(self.has_shear, n * f, n), np.where(self.has_shear, e * f, e)
        if self.any_rate:
            ang = self.rate * t_s
            c, s = np.cos(ang), np.sin(ang)
            n, e = c * n - s * e, s * n + c * e
        for g in range(len(self.g_start)):
            tau = t_s - self.g_start[g]
            if not (tau > 0.0).any():
                continue
            rise, steady, fall = self.g_rise[g], self.g_steady[g], self.g_fall[g]
            t2 = tau - rise
            t3 = t2 - steady
            f = np.where(tau <= 0.0, 0.0, np.where(
                tau < rise, 0.5 * (1.0 - np.cos(math.pi * tau / rise)), np.where(
                    t2 <= steady, 1.0, np.where(t3 < fall, 0.5 * (1.0 + np.cos(math.pi * t3 / fall)), 0.0))))
            vel = self.g_vel[g]
            n, e, d = n + f * vel[:, 0], e + f * vel[:, 1], d + f * vel[:, 2]
        if not self.any_turb:
            return n, e, d
        j = int(t_s * self.rate_hz + 1e-6) - self.k0
        if j >= self.n:                       # a new block for every aircraft, at its height
            new_k0 = self.k0 + self.n
            for i in np.flatnonzero(self.has_turb):
                self.turb[i].ned_at(t_s, float(h[i]))
                self._load(int(i), new_k0)
            self.k0 = new_k0
            j -= self.n
        tn, te, td = self.block[0, :, j], self.block[1, :, j], self.block[2, :, j]
        mpt = self.mean_plus_turb
        return np.where(mpt, tn, n + tn), np.where(mpt, te, e + te), np.where(mpt, td, d + td)


def _f(x: float) -> float | None:
    """As ``uavguide.summary._f``: JSON-safe (None for NaN/inf), 9 significant digits."""
    x = float(x)
    return float(f"{x:.9g}") if math.isfinite(x) else None


class _Set:
    """Per-aircraft arrays of the aircraft still flying (attribute per quantity), compacted
    together when some end (every array is indexed by the same working position)."""

    # every attribute is a per-aircraft numpy array (set in fly_batch; the figures' sums acc_*)
    alt_vfull: _Arr
    alt_vmin: _Arr
    applied_gam: _Arr
    applied_phi: _Arr
    applied_va: _Arr
    cmd_t: _Arr
    cmd_va: _Arr
    d_course: _Arr
    d_delta: _Arr
    d_e: _Arr
    d_u: _Arr
    d_ustar: _Arr
    direct: _Arr
    dva: _Arr
    e: _Arr
    fp: _Arr
    fp_lim: _Arr
    gam: _Arr
    gid: _Arr
    tracked: _Arr
    h: _Arr
    h_dot_sin: _Arr
    have_cmd: _Arr
    integral: _Arr
    is_atan: _Arr
    k_delta: _Arr
    k_h: _Arr
    k_i: _Arr
    k_n: _Arr
    k_p: _Arr
    last_course: _Arr
    n: _Arr
    noise: _Arr
    noisy: _Arr
    o_fp_lim: _Arr
    o_roll_lim: _Arr
    o_thr_gain: _Arr
    o_thr_trim: _Arr
    o_vmin: _Arr
    phi: _Arr
    pitch: _Arr
    pitch_off: _Arr
    pr: _Arr
    psat: _Arr
    psi: _Arr
    psi_s: _Arr
    rejected: _Arr
    roll: _Arr
    roll_lim: _Arr
    rr_lim: _Arr
    rsat: _Arr
    sing: _Arr
    steady_after: _Arr
    thr_trim: _Arr
    thrust: _Arr
    turn_tan: _Arr
    u: _Arr
    va: _Arr
    va_cmd: _Arr
    va_trim: _Arr
    wd: _Arr
    we: _Arr
    wn: _Arr
    acc_n: _Arr
    acc_xt2: _Arr
    acc_xt_max: _Arr
    acc_roll2: _Arr
    acc_rsat: _Arr
    acc_sing: _Arr
    acc_wind_above: _Arr
    acc_s_n: _Arr
    acc_s_xt2: _Arr
    acc_s_xt_max: _Arr
    acc_s_alt2: _Arr
    acc_s_rsat: _Arr
    acc_s_fn: _Arr
    acc_s_fe: _Arr
    acc_s_fd: _Arr
    acc_s_te_max: _Arr
    acc_t_last: _Arr

    def take(self, idx: np.ndarray) -> None:
        for name, v in vars(self).items():
            if isinstance(v, np.ndarray) and v.ndim >= 1:
                setattr(self, name, v[..., idx] if name in _SET_LAST_AXIS else v[idx])


#: _Set arrays whose aircraft axis is the last (noise blocks)
_SET_LAST_AXIS = frozenset({"noise"})
_ACC = ("n", "xt2", "xt_max", "roll2", "rsat", "sing", "wind_above", "s_n", "s_xt2", "s_xt_max", "s_alt2",
        "s_rsat", "s_fn", "s_fe", "s_fd", "s_te_max", "t_last")


def fly_batch(missions: list, *, model: str = "reduced", keep: set[int] | None = None,
              track: set[int] | None = None, _track_hook=None) -> list[BatchFlight]:
    """Fly each mission's first initial state (run index 0, seed ``mission.sim.seed``, its own
    wind, noise and gains) as ``fly_mission(mission, SimOptions(model=model))`` would, all at
    once; one :class:`BatchFlight` per mission, in order.  ``keep``: indices whose whole
    FlightResult is returned too (records cost memory: keep few); ``track``: indices whose ground
    track is returned (two floats a sample, no record kept).  The missions must share the
    model, the guidance and physics rates, the duration, the law and the path (ValueError
    naming the difference); :func:`batch_supported` says which missions qualify.

    ``_track_hook(k, t_s, index, north_m, east_m, down_m)`` (tests): called for every recorded
    sample with the mission indices of the aircraft it holds and their true positions."""
    _check_batch(missions, model)
    keep = set() if keep is None else set(keep)
    track = set() if track is None else set(track)
    wall0 = time.perf_counter()
    m0 = missions[0]
    a = len(missions)
    rate = float(m0.guidance.rate_hz)
    sub = m0.model_steps_per_guidance(model)
    dt_phys = 1.0 / (rate * sub)
    duration = float(m0.sim.duration_s)
    n_steps = round(duration * rate)
    path = path_from_spec(m0.path_spec())
    curve, frame, direction = path.curve, path.frame, float(path.direction)
    alt_ref = path.altitude_m
    rot = frame.rotation_rad
    fc, fs = math.cos(rot), math.sin(rot)
    moving = frame.velocity_north_m_s != 0.0 or frame.velocity_east_m_s != 0.0

    inits = [next(iter(m.initial_states_map().items())) for m in missions]
    # (the batch flies the reduced-order model only: _check_batch)
    models = [cast(ReducedOrderModel, build_model(m, init, model, seed=(m.sim.seed * 1009 + 0) % 2147483647))
              for m, (_, init) in zip(missions, inits)]
    outers = [outer_loop_config(m, mod.pitch_offset_rad) for m, mod in zip(missions, models)]

    def arr(values, dtype=float):
        return np.array(list(values), dtype=dtype)

    # --- per-aircraft constants (model: ReducedParams; outer loops; GVF gains) and state
    c = _Set()
    c.gid = np.arange(a)
    for name, attr in (("roll_lim", "roll_limit_rad"), ("rr_lim", "roll_rate_limit_rad_s"),
                       ("fp_lim", "flight_path_limit_rad"), ("kp", "roll_kp"), ("kd", "roll_kd"),
                       ("kg", "flight_path_gain_1_s"), ("kv", "airspeed_gain_1_s"), ("va_trim", "airspeed_trim_m_s"),
                       ("thr_trim", "thrust_trim"), ("dva", "airspeed_per_thrust_m_s"), ("vmin", "min_airspeed_m_s")):
        setattr(c, name, arr(getattr(mod.p, attr) for mod in models))
    for name, attr in (("o_roll_lim", "roll_limit_rad"), ("o_fp_lim", "flight_path_limit_rad"),
                       ("va_cmd", "airspeed_cmd_m_s"), ("k_h", "altitude_gain_1_s"), ("k_p", "climb_rate_gain"),
                       ("k_i", "climb_rate_integral_1_s"), ("o_thr_trim", "thrust_trim"),
                       ("o_thr_gain", "airspeed_gain"), ("pitch_off", "pitch_offset_rad"),
                       ("o_vmin", "min_airspeed_m_s")):
        setattr(c, name, arr(getattr(o, attr) for o in outers))
    c.direct = arr((o.thrust_mode == "direct" for o in outers), bool)
    any_direct = bool(c.direct.any())
    # AltitudeLoop's speed priority: the full climb limit above v_full, 0 at v_min (-inf: off)
    sp_on = (0.0 < c.o_vmin) & (c.o_vmin < c.va_cmd)
    c.alt_vmin = np.where(sp_on, c.o_vmin, -np.inf)
    c.alt_vfull = np.where(sp_on, 0.5 * (c.o_vmin + c.va_cmd), -np.inf)
    c.h_dot_sin = arr(math.sin(o.flight_path_limit_rad) for o in outers)
    c.turn_tan = arr(math.tan(o.roll_limit_rad) for o in outers)
    any_no_stall_protection = bool(np.any(c.o_vmin <= 0.0))
    g_ = [m.guidance for m in missions]
    c.k_n, c.k_delta, c.psi_s = arr(g.k_n for g in g_), arr(g.k_delta for g in g_), arr(g.psi_scale for g in g_)
    c.is_atan = arr((g.psi == "atan" for g in g_), bool)
    any_atan = bool(c.is_atan.any())
    c.steady_after = arr(m.steady_after_for(duration) for m in missions)
    sa_lo, sa_hi = float(c.steady_after.min()), float(c.steady_after.max())
    X = [np.array([mod.x[j] for mod in models]) for j in range(8)]
    c.n, c.e, c.h, c.psi, c.phi, c.pr, c.gam, c.va = X
    c.wn, c.we, c.wd = (arr(mod.wind[j] for mod in models) for j in range(3))
    c.applied_phi, c.applied_gam, c.applied_va = np.zeros(a), np.zeros(a), c.va.copy()   # the model's _cmd
    wind = _Wind(models)

    # --- sensor noise: per aircraft the runner's Generator, drawn a block of steps at a time
    sig = np.array([[m.noise.position_m] * 3 + [m.noise.velocity_m_s] * 3 + [math.radians(m.noise.heading_deg)]
                    for m in missions])
    c.noisy = np.asarray((sig > 0).any(axis=1))
    any_noise = bool(c.noisy.any())
    rngs = {int(i): np.random.default_rng([missions[i].sim.seed, 0]) for i in np.flatnonzero(c.noisy)}
    noise_block = max(16, min(1024, _NOISE_VALUES_PER_BLOCK // max(1, 7 * len(rngs))))
    if any_noise:
        c.noise = np.zeros((noise_block, 7, a))

    # --- law and outer-loop state; the last command (held when one is rejected) and diagnostics
    c.last_course, c.integral = np.zeros(a), np.zeros(a)
    t_prev = None
    c.cmd_t, c.roll, c.pitch, c.fp, c.u = (np.zeros(a) for _ in range(5))
    c.thrust = np.full(a, np.nan)
    c.cmd_va = c.va_cmd.copy()
    c.rsat, c.psat, c.have_cmd = np.zeros(a, bool), np.zeros(a, bool), np.zeros(a, bool)
    c.d_e, c.d_course, c.d_ustar, c.d_u, c.d_delta = (np.zeros(a) for _ in range(5))
    c.sing = np.zeros(a, bool)
    c.rejected = np.zeros(a, dtype=np.int64)
    nan_thrust = np.full(a, np.nan)

    # --- figures, accumulated per aircraft (flushed to ``res`` as aircraft end)
    kind = curve.kind
    closed = kind in STEPWISE_CROSS_TRACK
    tracks: list[tuple] = []
    for name in _ACC:
        setattr(c, "acc_" + name, np.full(a, -np.inf) if name.endswith("_max") else np.zeros(a))
    res = {name: np.zeros(a) for name in _ACC}
    status_of = np.zeros(a, dtype=np.int8)

    # --- kept flights' rows (the model object computes each state row, estimator included)
    for what, ids in (("keep", keep), ("track", track)):
        if any(not 0 <= i < a for i in ids):
            raise ValueError(f"{what}: indices must be in 0..{a - 1} (the missions' positions), got {sorted(ids)}")
    # the tracked flights' positions: the samples every other curve keeps anyway (``tracks``),
    # and for a stepwise cross-track error only those of the tracked flights
    c.tracked = np.isin(c.gid, sorted(track))          # (compacted with the others as aircraft end)
    any_tracked = closed and bool(track)
    track_samples = tracks if not closed else []
    kept_rows: dict[int, tuple[list[Any], list[Any], list[Any], list[Any]]] = {
        i: ([], [], [], []) for i in sorted(keep)}

    def truth(s, sl):
        """(air_n, air_e, air_d, v_n, v_e, v_d, (cos gamma, sin gamma, cos psi, sin psi)): the air
        and ground velocities of ReducedOrderModel.extra_values / state, and their sines and cosines."""
        va, gam, psi = s.va[sl], s.gam[sl], s.psi[sl]
        trig = np.cos(gam), np.sin(gam), np.cos(psi), np.sin(psi)
        vac = va * trig[0]
        air_n, air_e, air_d = vac * trig[2], vac * trig[3], -va * trig[1]
        return air_n, air_e, air_d, air_n + s.wn[sl], air_e + s.we[sl], air_d + s.wd[sl], trig

    def sample_figures(s, sl, k, t, tv):
        """Add the sample at ``t`` of the aircraft ``sl`` (a slice or indices) to their figures:
        its position and wind part (``tv``: truth()), then its command and diagnostics part."""
        air_n, air_e, air_d, v_n, v_e, v_d = tv[:6]
        if _track_hook is not None:
            _track_hook(k, t, s.gid[sl], s.n[sl], s.e[sl], -s.h[sl])
        s.acc_n[sl] += 1.0
        s.acc_t_last[sl] = t
        if closed:
            xt = cross_track_closed_form(path, t, s.n[sl], s.e[sl])
            s.acc_xt2[sl] += xt * xt
            s.acc_xt_max[sl] = np.maximum(s.acc_xt_max[sl], xt)
        else:
            tracks.append((t, s.gid[sl], s.n[sl].copy(), s.e[sl].copy()))
        if any_tracked:
            m = s.tracked[sl]
            if m.any():
                track_samples.append((t, s.gid[sl][m], s.n[sl][m], s.e[sl][m]))
        s.acc_wind_above[sl] += np.hypot(s.wn[sl], s.we[sl]) >= s.va[sl]
        roll = s.roll[sl]
        s.acc_roll2[sl] += roll * roll
        s.acc_rsat[sl] += s.rsat[sl]
        s.acc_sing[sl] += s.sing[sl]
        if t < sa_lo:
            return
        if t < sa_hi:                                    # some aircraft's steady window has begun
            idx = np.arange(len(s.gid))[sl]
            idx = idx[t >= s.steady_after[idx]]
            tv = tuple(x[t >= s.steady_after[sl]] for x in tv[:6])
            if closed:
                xt = xt[t >= s.steady_after[sl]]
            sl = idx
            air_n, air_e, air_d, v_n, v_e, v_d = tv
        s.acc_s_n[sl] += 1.0
        if closed:
            s.acc_s_xt2[sl] += xt * xt
            s.acc_s_xt_max[sl] = np.maximum(s.acc_s_xt_max[sl], xt)
        alt_err = s.h[sl] - alt_ref
        s.acc_s_alt2[sl] += alt_err * alt_err
        s.acc_s_fn[sl] += v_n - air_n
        s.acc_s_fe[sl] += v_e - air_e
        s.acc_s_fd[sl] += v_d - air_d
        s.acc_s_rsat[sl] += s.rsat[sl]
        s.acc_s_te_max[sl] = np.maximum(s.acc_s_te_max[sl], np.abs(s.d_e[sl]))

    def keep_rows(s, t):
        for j in np.flatnonzero(np.isin(s.gid, list(kept_rows))):
            _keep_row(kept_rows[int(s.gid[j])], models[int(s.gid[j])], s, j, t)

    everyone = slice(None)
    np_err = np.seterr(all="ignore")
    try:
        for k in range(n_steps + 1):
            t = k / rate
            na = len(c.gid)
            tv = truth(c, everyone)
            v_n, v_e, v_d, trig = tv[3:]
            # ---- what guidance sees (runner._noisy): pre-drawn blocks of standard normals
            if any_noise:
                r = k % noise_block
                if r == 0:
                    # One (steps, k) block of standard normals per aircraft: numpy's Generator gives
                    # the same numbers as the single loop's per-step rng.normal(0, sigma, 3) calls,
                    # and normal(0, s) is 0 + s * standard_normal() (checked: tests/sim/test_batch.py).
                    c.noise[...] = 0.0
                    for j in np.flatnonzero(c.noisy):
                        i = int(c.gid[j])
                        cols = np.flatnonzero(sig[i] > 0)
                        c.noise[:, cols, j] = 0.0 + sig[i, cols] * rngs[i].standard_normal((noise_block, cols.size))
                dz = c.noise[r]
                s_n, s_e, s_d = c.n + dz[0], c.e + dz[1], -c.h + dz[2]
                s_vn, s_ve, s_vd = v_n + dz[3], v_e + dz[4], v_d + dz[5]
                s_yaw = c.psi + dz[6]
            else:
                s_n, s_e, s_d, s_vn, s_ve, s_vd, s_yaw = c.n, c.e, -c.h, v_n, v_e, v_d, c.psi
            sa = c.va
            # ---- GvfLaw.field: eqs. (8)-(24) in the path frame
            dn = s_n - (frame.origin_north_m + frame.velocity_north_m_s * t)
            de = s_e - (frame.origin_east_m + frame.velocity_east_m_s * t)
            if moving:
                s_vn, s_ve = s_vn - frame.velocity_north_m_s, s_ve - frame.velocity_east_m_s
            if rot != 0.0:
                rx, ry, rdx, rdy = fc * dn + fs * de, -fs * dn + fc * de, fc * s_vn + fs * s_ve, -fs * s_vn + fc * s_ve
            else:                                   # (cos 0 = 1, sin 0 = 0: the same numbers)
                rx, ry, rdx, rdy = dn, de, s_vn, s_ve
            phi_c, nx, ny, hxx, hxy, hyy = (v if isinstance(v, np.ndarray) and v.shape == (na,)
                                            else np.broadcast_to(np.asarray(v, float), (na,))
                                            for v in curve.eval(rx, ry))
            dpsi: np.ndarray | float
            if any_atan:
                q = phi_c / c.psi_s
                e_err = np.where(c.is_atan, c.psi_s * np.arctan(q), phi_c)
                dpsi = np.where(c.is_atan, 1.0 / (1.0 + q * q), 1.0)
            else:
                e_err, dpsi = phi_c, 1.0
            k_n = c.k_n
            kne = k_n * e_err
            vx, vy = direction * ny - kne * nx, -direction * nx - kne * ny
            vnorm = np.hypot(vx, vy)
            rspeed = np.hypot(rdx, rdy)
            ha = s_yaw - rot
            if ha is c.psi or (rot == 0.0 and s_yaw is c.psi):        # the heading's, computed above
                mx, my = trig[2], trig[3]
            else:
                mx, my = np.cos(ha), np.sin(ha)
            no_terms = (vnorm < SINGULAR_V) | (rspeed < MIN_REL_SPEED_M_S)
            mdx, mdy = vx / vnorm, vy / vnorm
            edot = dpsi * (nx * rdx + ny * rdy)
            hrx, hry = hxx * rdx + hxy * rdy, hxy * rdx + hyy * rdy
            vdx = direction * hry - kne * hrx - k_n * edot * nx
            vdy = -direction * hrx - kne * hry - k_n * edot * ny
            omega_d = (mdx * vdy - mdy * vdx) / vnorm
            mrx, mry = rdx / rspeed, rdy / rspeed
            delta = np.arctan2(-(mrx * mdy - mry * mdx), mrx * mdx + mry * mdy)
            u_star = omega_d - c.k_delta * delta
            denom = sa * (mrx * mx + mry * my)
            desired = np.arctan2(mdy, mdx) + rot
            excess = np.hypot(rdx - sa * mx, rdy - sa * my) >= sa
            ill = no_terms | excess | (denom < MIN_DENOMINATOR_M_S)
            u = u_star * rspeed / denom
            # ---- GvfLaw.step: the singular and excess-wind rules
            if no_terms.any():
                desired = np.where(no_terms, c.last_course, desired)
                u_star = np.where(no_terms, 0.0, u_star)
                delta = np.where(no_terms, 0.0, delta)
            if ill.any():
                u = np.where(ill, _excess_turn_rate(e_err, nx, ny, rdx, rdy, s_yaw, sa, k_n, c.k_delta,
                                                    c.o_roll_lim, direction, rot, c.turn_tan), u)
            c.last_course = desired
            # ---- AltitudeLoop.step (the clamps as min/max: the same values, NaN included)
            dt_alt = 0.0 if t_prev is None or t < t_prev else t - t_prev
            t_prev = t
            va_l = np.maximum(sa, 1e-3) if (sa <= 1e-3).any() else sa
            lim = c.o_fp_lim
            h_dot_max = va_l * c.h_dot_sin
            full = va_l >= c.alt_vfull
            if full.all():
                up, h_dot_up = lim, h_dot_max
            else:
                f_sp = (va_l - c.alt_vmin) / (c.alt_vfull - c.alt_vmin)
                up = np.where(full, lim, lim * np.where(f_sp > -1.0, f_sp, -1.0))
                h_dot_up = va_l * np.sin(up)
            wanted = c.k_h * (alt_ref - (-s_d)) + 0.0
            h_dot_dem = np.maximum(np.minimum(wanted, h_dot_up), -h_dot_max)
            err = h_dot_dem - (-s_vd)
            xg = (h_dot_dem + c.k_p * err + c.integral) / va_l
            raw = np.arcsin(np.minimum(np.maximum(xg, -1.0), 1.0))
            gamma_c = np.maximum(np.minimum(raw, up), -lim)
            gamma_sat = (gamma_c != raw) | (h_dot_dem != wanted)
            ii = c.integral + c.k_i * err * dt_alt
            ii = np.maximum(np.minimum(ii, h_dot_max), -h_dot_max)
            if gamma_sat.any():
                c.integral = np.where(~gamma_sat | ((raw > 0.0) != (err > 0.0)), ii, c.integral)
            else:
                c.integral = ii
            # ---- attitude_command: bank limit (stall protection), roll, pitch, thrust
            bank = np.where(sa > c.o_vmin, np.minimum(np.arccos((c.o_vmin / sa) ** 2), c.o_roll_lim), 0.0)
            if any_no_stall_protection:
                bank = np.where(c.o_vmin <= 0.0, c.o_roll_lim, bank)
            roll_raw = np.arctan(u * sa / G_M_S2)
            roll = np.maximum(np.minimum(roll_raw, bank), -bank)
            roll_sat = roll != roll_raw
            if any_direct:
                thrust = np.where(c.direct, np.maximum(np.minimum(c.o_thr_trim + c.o_thr_gain * (c.va_cmd - sa), 1.0),
                                                       0.0), np.nan)
            else:
                thrust = nan_thrust[:na]
            pitch = gamma_c + c.pitch_off
            # ---- AttitudeCommand.is_finite; a rejected command holds the last (wings level at first)
            total = roll + pitch + gamma_c + c.va_cmd + u
            if any_direct:
                total = np.where(c.direct, total + thrust, total)
            ok = np.isfinite(total) & (np.maximum(np.abs(roll), np.abs(pitch)) < 1e6)
            if ok.all():
                c.cmd_t, c.roll, c.pitch, c.fp, c.thrust, c.u, c.cmd_va = \
                    np.full(na, t), roll, pitch, gamma_c, thrust, u, c.va_cmd
                c.rsat, c.psat = roll_sat, gamma_sat
            else:
                bad = ~ok
                c.rejected += bad
                first = bad & ~c.have_cmd               # nothing to hold yet: wings level at the airspeed
                for name, new, wings_level in (("cmd_t", t, t), ("roll", roll, 0.0), ("pitch", pitch, 0.0),
                                               ("fp", gamma_c, 0.0), ("thrust", thrust, np.nan), ("u", u, 0.0),
                                               ("cmd_va", c.va_cmd, sa), ("rsat", roll_sat, False),
                                               ("psat", gamma_sat, False)):
                    setattr(c, name, np.where(ok, new, np.where(first, wings_level, getattr(c, name))))
            c.have_cmd = np.ones(na, bool)
            c.d_e, c.d_course, c.d_ustar, c.d_u, c.d_delta = e_err, _wrap_pi(desired), u_star, u, delta
            c.sing = no_terms | ill
            sample_figures(c, everyone, k, t, tv)
            if kept_rows:
                keep_rows(c, t)
            if k == n_steps:
                break
            # ---- the model: sub physics steps holding the command (ReducedOrderModel.step)
            c_phi = np.maximum(-c.roll_lim, np.minimum(c.roll_lim, c.roll))
            c_gam = np.maximum(-c.fp_lim, np.minimum(c.fp_lim, c.fp))
            va_eq = np.where(np.isnan(c.thrust), c.cmd_va, c.va_trim + (c.thrust - c.thr_trim) * c.dva) \
                if any_direct else c.cmd_va
            ts = t
            status = np.zeros(na, dtype=np.int8)
            for i_sub in range(sub):
                c.wn, c.we, c.wd = wind.velocity(ts, c.h)
                # the first stage's sines and cosines are the state's, computed above
                Xn = _rk4(c, c_phi, c_gam, va_eq, dt_phys, trig if i_sub == 0 else None)
                # state limits: roll rate, roll, flight-path angle; heading wrapped
                pr_n = np.maximum(-c.rr_lim, np.minimum(c.rr_lim, Xn[5]))
                phi_n = Xn[4]
                over = np.abs(phi_n) > c.roll_lim
                if over.any():
                    phi_n = np.where(over, np.copysign(c.roll_lim, phi_n), phi_n)
                    pr_n = np.where(over & (pr_n * phi_n > 0), 0.0, pr_n)
                c.n, c.e, c.h, c.psi, c.phi, c.pr, c.gam, c.va = (
                    Xn[0], Xn[1], Xn[2], _wrap_pi(Xn[3]), phi_n, pr_n,
                    np.maximum(-c.fp_lim, np.minimum(c.fp_lim, Xn[6])), Xn[7])
                ts += dt_phys
                tot = c.n + c.e + c.h + c.psi + c.phi + c.pr + c.gam + c.va
                end = ~np.isfinite(tot) | (c.h < 0.0)
                if end.any():
                    status = np.where(~np.isfinite(tot), _NONFINITE, np.where(c.h < 0.0, _GROUND, status))
            c.applied_phi, c.applied_gam, c.applied_va = c_phi, c_gam, va_eq
            ended = status != _COMPLETED
            if ended.any():
                # the single loop's last record: the state after the step, the command and
                # diagnostics held; then the aircraft leaves the working set
                t1 = (k + 1) / rate
                idx = np.flatnonzero(ended)
                sample_figures(c, idx, k + 1, t1, truth(c, idx))
                if kept_rows:
                    for j in idx:
                        if int(c.gid[j]) in kept_rows:
                            _keep_row(kept_rows[int(c.gid[j])], models[int(c.gid[j])], c, j, t1)
                for name in _ACC:
                    res[name][c.gid[idx]] = getattr(c, "acc_" + name)[idx]
                res.setdefault("rejected", np.zeros(a))[c.gid[idx]] = c.rejected[idx]
                status_of[c.gid[idx]] = status[idx]
                stay = np.flatnonzero(~ended)
                c.take(stay)
                wind.take(stay)
                if not len(stay):
                    break
        for name in _ACC:
            res[name][c.gid] = getattr(c, "acc_" + name)
        res.setdefault("rejected", np.zeros(a))[c.gid] = c.rejected
    finally:
        np.seterr(**np_err)
    wall_s = time.perf_counter() - wall0
    return _results(missions, inits, models, res, status_of, tracks, closed, path, rate, kept_rows, wall_s,
                    model, duration, track, track_samples)


def _per_flight(samples: list[tuple], a: int) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(t, north, east) per flight, each in time order, of samples (t, flight indices, north,
    east) recorded step by step."""
    if not samples:
        return [(np.zeros(0), np.zeros(0), np.zeros(0))] * a
    gid = np.concatenate([g for _, g, _, _ in samples])
    order = np.argsort(gid, kind="stable")             # by flight, each in time order
    ts = np.concatenate([np.full(len(g), t) for t, g, _, _ in samples])[order]
    ns = np.concatenate([n for _, _, n, _ in samples])[order]
    es = np.concatenate([e for _, _, _, e in samples])[order]
    cuts = np.searchsorted(gid[order], np.arange(a + 1))
    return [(ts[lo:hi], ns[lo:hi], es[lo:hi]) for lo, hi in itertools.pairwise(cuts.tolist())]


def _results(missions, inits, models, res, status_of, tracks, closed, path, rate, kept_rows, wall_s, model,
             duration, track, track_samples) -> list[BatchFlight]:
    """The BatchFlights: each flight's figures from its accumulated sums (run_summary's)."""
    a = len(missions)
    xt_flight = None
    flights = _per_flight(track_samples, a) if track or not closed else None
    if not closed:                  # per flight, on its recorded track (the ellipse's closed form, else numeric)
        from uavguide.metrics import cross_track_m

        xt_flight = [(t, cross_track_m(path, t, n, e)) for t, n, e in cast(list, flights)]
    out = []
    for i, mission in enumerate(missions):
        cnt, scnt = res["n"][i], res["s_n"][i]
        reached = bool(scnt > 0)
        sim_s = float(res["t_last"][i])
        status = _STATUS_NAMES[int(status_of[i])]

        def steady(v, reached=reached):
            return _f(v) if reached else None

        if xt_flight is None:
            xt_rms, xt_max = math.sqrt(res["xt2"][i] / cnt), res["xt_max"][i]
            s_rms = math.sqrt(res["s_xt2"][i] / scnt) if reached else math.nan
            s_max = res["s_xt_max"][i]
        else:
            from uavguide.metrics import rms

            tt, xt_i = xt_flight[i]
            sm = tt >= mission.steady_after_for(duration)
            xt_rms, xt_max = rms(xt_i), np.max(xt_i)
            s_rms = rms(xt_i[sm]) if reached else math.nan
            s_max = np.max(xt_i[sm]) if reached else math.nan
        fig = {
            "felt_wind_ned_m_s": [steady(res[k][i] / scnt) if reached else None for k in ("s_fn", "s_fe", "s_fd")],
            "wind_above_airspeed_fraction": _f(res["wind_above"][i] / cnt),
            "status": status,
            "duration_s": _f(sim_s),
            "steady_window_reached": reached,
            "cross_track_rms_m": _f(xt_rms),
            "cross_track_max_m": _f(xt_max),
            "steady_cross_track_rms_m": steady(s_rms),
            "steady_cross_track_max_m": steady(s_max),
            "steady_tracking_error_max": steady(res["s_te_max"][i]),
            "altitude_rms_m": steady(math.sqrt(res["s_alt2"][i] / scnt) if reached else math.nan),
            "roll_cmd_rms_rad": _f(math.sqrt(res["roll2"][i] / cnt)),
            "roll_cmd_saturated_fraction": _f(res["rsat"][i] / cnt),
            "steady_roll_cmd_saturated_fraction": steady(res["s_rsat"][i] / scnt if reached else math.nan),
            "singular_steps": int(res["sing"][i]),
            "realtime_factor": _f(sim_s / (wall_s / a)) if wall_s > 0 else None,
            "guidance_step_us_p50": None,
            "guidance_step_us_p99": None,
        }
        rejected = int(res["rejected"][i])
        flight = None
        if i in kept_rows:
            flight = _flight_result(mission, inits[i][0], models[i], kept_rows[i], status, wall_s / a, sim_s,
                                    rejected, model, duration)
        flown = None if i not in track else (cast(list, flights)[i][1], cast(list, flights)[i][2])
        out.append(BatchFlight(mission.name, inits[i][0], status, sim_s, rejected, fig, flight, flown))
    return out


def _rk4(s, phi_c, gamma_c, va_eq, dt, trig=None):
    """One classical RK4 step of ReducedOrderModel.step's equations (the same stages, in the
    same order of operations), on the arrays of the working set ``s``; ``trig``: (cos, sin) of
    gamma and (cos, sin) of psi at the start, when already computed (the same numbers)."""
    n, e, h, psi, phi, pr, gamma, va = s.n, s.e, s.h, s.psi, s.phi, s.pr, s.gam, s.va
    wn, we, wd, vmin, kp, kd, kg, kv = s.wn, s.we, s.wd, s.vmin, s.kp, s.kd, s.kg, s.kv
    g = G_M_S2
    h2 = 0.5 * dt
    cos, sin, tan = np.cos, np.sin, np.tan

    def deriv(ps, ph, pq, ga, vv, trig=None):
        cg, sg, cp, sp = (cos(ga), sin(ga), cos(ps), sin(ps)) if trig is None else trig
        vg = vv * cg
        return (vg * cp + wn, vg * sp + we, vv * sg - wd,
                g * tan(ph) / np.maximum(vv, vmin),
                pq, kp * (phi_c - ph) - kd * pq, kg * (gamma_c - ga), kv * (va_eq - vv))

    k1 = deriv(psi, phi, pr, gamma, va, trig)
    s1, f1, p1, g1, v1 = k1[3:]
    k2 = deriv(psi + h2 * s1, phi + h2 * f1, pr + h2 * p1, gamma + h2 * g1, va + h2 * v1)
    s2, f2, p2, g2, v2 = k2[3:]
    k3 = deriv(psi + h2 * s2, phi + h2 * f2, pr + h2 * p2, gamma + h2 * g2, va + h2 * v2)
    s3, f3, p3, g3, v3 = k3[3:]
    k4 = deriv(psi + dt * s3, phi + dt * f3, pr + dt * p3, gamma + dt * g3, va + dt * v3)
    h6 = dt / 6.0
    return [x + h6 * (a1 + 2.0 * a2 + 2.0 * a3 + a4) for x, a1, a2, a3, a4 in
            zip((n, e, h, psi, phi, pr, gamma, va), k1, k2, k3, k4)]


def _excess_turn_rate(e_err, nx, ny, rdx, rdy, yaw, sa, k_n, k_delta, roll_lim, direction, rot, turn_tan):
    """GvfLaw._excess_wind_turn_rate (via excess_wind_heading) for every aircraft (used where
    the field is ill-posed); 0 (hold heading) where the target heading is undefined."""
    kne = k_n * e_err
    vx, vy = direction * ny - kne * nx, -direction * nx - kne * ny
    vnorm = np.hypot(vx, vy)
    nnorm = np.hypot(nx, ny)
    undefined = ~(sa >= MIN_REL_SPEED_M_S) | (vnorm < SINGULAR_V) | ~(nnorm > 0.0)
    ux, uy = nx / nnorm, ny / nnorm
    tx, ty = direction * uy, -direction * ux
    ha = yaw - rot
    wrx, wry = rdx - sa * np.cos(ha), rdy - sa * np.sin(ha)
    m_n = ((vx * ux + vy * uy) / vnorm) - (wrx * ux + wry * uy) / sa
    m_n = np.maximum(-1.0, np.minimum(1.0, m_n))
    m_a = np.sqrt(1.0 - m_n * m_n)
    hx, hy = m_a * tx + m_n * ux, m_a * ty + m_n * uy
    target = np.arctan2(hy, hx) + rot
    u = -k_delta * _wrap_pi(yaw - target)
    u_max = G_M_S2 * turn_tan / sa
    u = np.maximum(-u_max, np.minimum(u_max, u))
    return np.where(undefined, 0.0, u)


def _keep_row(rows, mod, s, j, t) -> None:
    """Append the record of working aircraft ``j`` at ``t``: the state row from the model object
    itself (``state()``: body rates and the wind estimate, its estimator drawing as in the single
    loop), the air channel, the command and the diagnostics (guidance step time NaN: not measured)."""
    states, cmds, diags, airs = rows
    mod.x = [float(v[j]) for v in (s.n, s.e, s.h, s.psi, s.phi, s.pr, s.gam, s.va)]
    mod._wn, mod._we, mod._wd = float(s.wn[j]), float(s.we[j]), float(s.wd[j])
    mod._cmd = (float(s.applied_phi[j]), float(s.applied_gam[j]), float(s.applied_va[j]))
    mod.t_s = t
    states.append(mod.state())
    airs.append((t, *mod.extra_values()["air"]))
    thr = float(s.thrust[j])
    cmds.append((float(s.cmd_t[j]), float(s.roll[j]), float(s.pitch[j]), float(s.fp[j]),
                 None if math.isnan(thr) else thr, float(s.cmd_va[j]), float(s.u[j]), bool(s.rsat[j]),
                 bool(s.psat[j])))
    diags.append((t, float(s.d_e[j]), float(s.d_course[j]), float(s.d_ustar[j]), float(s.d_u[j]),
                  float(s.d_delta[j]), bool(s.sing[j]), math.nan))


def _flight_result(mission, run_name, mod, rows, status, wall_s, sim_s, rejected, model, duration):
    """The FlightResult ``fly_mission`` returns for this flight (one run)."""
    states, cmds, diags, airs = rows
    channels = {"state": rows_to_columns(states, STATE_FIELDS), "command": rows_to_columns(cmds, COMMAND_FIELDS),
                "diagnostics": rows_to_columns(diags, DIAGNOSTIC_FIELDS),
                "air": rows_to_columns(airs, ("t_s",) + AIR_FIELDS)}
    log = FlightLog(meta=flight_meta(mission, model, duration, mission.sim.seed), path=mission.path_spec())
    rec = RunRecord(run_name, channels, status)
    log.runs.append(rec)
    log.meta.setdefault("pitch_offset_rad", {})[run_name] = float(mod.pitch_offset_rad)
    result = RunResult(rec, wall_s, sim_s, rejected)
    result.geometry = None
    result.pitch_offset_rad = float(mod.pitch_offset_rad)
    return FlightResult(log, [result])

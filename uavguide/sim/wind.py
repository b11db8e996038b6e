"""The wind every simulated aircraft flies in, and the wind estimate guidance is handed.

One :class:`WindModel` is built from the mission's ``wind`` block and given to the
aircraft model (reduced-order, unicycle, JSBSim) and so to the SITL vehicle.  Its
velocity at a time and place is (NED, m/s, the velocity of the air over the ground)::

    velocity_ned(t, n, e, d) = R(rate * t) * mean * shear(h)   # steady part
                             + sum of gusts(t)                 # discrete (1 - cos) gusts
                             + turbulence(t, h)                # Dryden, MIL-F-8785C

* ``mean``: the mission's mean wind, given at ``shear.reference_altitude_m`` when a
  shear profile is set (else at every height).  Its vertical part is not sheared.
* ``shear(h)``, h the height above home (the ground): power law (h / h_ref)^p or log
  law ln(h / z0) / ln(h_ref / z0); 0 at and below the ground (and below z0).
* ``R(rate * t)``: the horizontal direction turns at ``direction_rate_deg_s``
  (positive clockwise seen from above, like every angle here).
* gusts: JSBSim's cosine-gust shape, rise 0.5 (1 - cos(pi tau / rise)), steady, fall
  0.5 (1 + cos(pi tau / fall)), any number of them, each with its own NED velocity.
* turbulence: :class:`DrydenTurbulence` for the kinematic models.  JSBSim keeps its own
  MIL-F-8785C turbulence (the same spectra and intensities), so for JSBSim the model is
  built without it and JSBSim is handed :meth:`WindModel.deterministic_ned`.

The estimate (:class:`WindEstimator`) is modelled apart from the truth: by default the
true *steady* wind (what a flight controller's wind estimate converges to), optionally
a first-order lag of the true wind at the aircraft (gusts and turbulence included: how
an EKF wind estimate behaves), plus a constant bias and Gaussian noise.

Pure numpy/math: no clock, no I/O; time is an argument; randomness is seeded.
"""

from __future__ import annotations

import functools
import math
from array import array
from dataclasses import dataclass
from typing import Sequence

import numpy as np

FT = 0.3048                      # metres per foot
#: MIL-F-8785C low-altitude model: valid up to 1000 ft above ground; the kinematic
#: models keep the 1000 ft scales above that (the missions fly far lower).
DRYDEN_MAX_ALTITUDE_FT = 1000.0
DRYDEN_MIN_ALTITUDE_FT = 10.0    # the scale lengths vanish at the ground
DRYDEN_RESCALE_M = 5.0           # recompute the forming filters after this altitude change
_NOISE_BLOCK = 1024              # turbulence steps made at once (17 s at 60 Hz); the scales
                                 # follow the altitude from block to block


@dataclass(frozen=True, slots=True)
class Gust:
    """One discrete (1 - cos) gust: starts at ``start_s``, NED velocity at full strength."""

    start_s: float
    velocity_ned_m_s: tuple[float, float, float]
    rise_s: float = 1.0
    steady_s: float = 2.0
    fall_s: float = 1.0

    def factor(self, t_s: float) -> float:
        """0..1: the fraction of the gust's velocity acting at ``t_s``."""
        tau = t_s - self.start_s
        if tau <= 0.0:
            return 0.0
        if tau < self.rise_s:
            return 0.5 * (1.0 - math.cos(math.pi * tau / self.rise_s))
        tau -= self.rise_s
        if tau <= self.steady_s:
            return 1.0
        tau -= self.steady_s
        if tau < self.fall_s:
            return 0.5 * (1.0 + math.cos(math.pi * tau / self.fall_s))
        return 0.0


@dataclass(frozen=True, slots=True)
class Shear:
    """Mean wind against height above ground: ``profile`` "power" ((h/h_ref)^exponent)
    or "log" (ln(h/z0) / ln(h_ref/z0), z0 = ``roughness_m``)."""

    profile: str = "power"
    reference_altitude_m: float = 10.0
    exponent: float = 1.0 / 7.0
    roughness_m: float = 0.03

    def factor(self, altitude_m: float) -> float:
        h = altitude_m
        if self.profile == "power":
            return (h / self.reference_altitude_m) ** self.exponent if h > 0.0 else 0.0
        z0 = self.roughness_m
        return math.log(h / z0) / math.log(self.reference_altitude_m / z0) if h > z0 else 0.0


def _first_order_block(a: float, b: float, u: np.ndarray, y0: float) -> np.ndarray:
    """y_k = a y_{k-1} + b u_k over a block (y_{-1} = y0), vectorised: within chunks short
    enough that a^-m stays below e^20, y_k = a^k (a y0 + b sum_j<=k a^-j u_j)."""
    n = len(u)
    out = np.empty(n)
    m = n if a >= 1.0 else max(1, min(n, int(20.0 / -math.log(a))))
    for start in range(0, n, m):
        seg = u[start:start + m]
        p = a ** np.arange(len(seg))
        y = p * (a * y0 + b * np.cumsum(seg / p))
        out[start:start + m] = y
        y0 = float(y[-1])
    return out


class DrydenTurbulence:
    """MIL-F-8785C low-altitude Dryden turbulence, as a time series at the aircraft.

    With h the height above ground in feet (clamped to [10, 1000] ft) and W20 the wind
    speed at 20 ft (light 15 kt, moderate 30 kt, severe 45 kt):
    sigma_w = 0.1 W20, sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4,
    L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2, and the forming filters (V the
    airspeed; Taylor's frozen field, the aircraft flies through it at V):
    H_u(s) ~ 1 / (1 + T_u s),  H_v,w(s) ~ (1 + sqrt(3) T s) / (1 + T s)^2,  T = L / V.
    u is discretised exactly (a first-order Gauss-Markov process, a = exp(-dt / T_u)).
    v and w use the partial fractions (1 + sqrt(3) T s) / (1 + T s)^2 =
    sqrt(3) F + (1 - sqrt(3)) F^2 with F = 1 / (1 + T s), each F a first-order step
    x_k = a x_{k-1} + (1 - a) in_k; their spectra match Dryden's well below the Nyquist
    frequency.  Each output is scaled so that the discrete process has the standard
    deviation sigma exactly (from the filter's impulse response), and it starts from its
    stationary distribution (a burn-in of 20 correlation times, discarded).  The series
    is made in blocks of ``_NOISE_BLOCK`` steps with numpy, so a step costs a list
    look-up.  Components: u along the mean wind's direction (North when calm), v 90 deg
    clockwise of it, w down.
    """

    def __init__(self, w20_m_s: float, airspeed_m_s: float, dt_s: float, seed: int = 0):
        if not (w20_m_s >= 0 and airspeed_m_s > 0 and dt_s > 0):
            raise ValueError("Dryden turbulence needs w20 >= 0, airspeed > 0 and dt > 0")
        self.w20_m_s = float(w20_m_s)
        self.airspeed_m_s = float(airspeed_m_s)
        self.dt_s = float(dt_s)
        self._rng = np.random.default_rng([int(seed), 104729])
        self._rate_hz = 1.0 / self.dt_s
        self._coef: tuple = ()
        self._x: list[float] | None = None   # u; v: F, F^2; w: F, F^2 (filter states)
        self._altitude_m = math.nan
        # the current block: step index of its first value, its length, u/v/w columns and
        # the same in NED (rotated by the output frame, plus its offset)
        self._k0 = 0
        self._n = 0
        self._uvw: tuple[array, array, array] = (array("d"), array("d"), array("d"))
        self._ned: tuple[Sequence[float], Sequence[float], Sequence[float]] = (array("d"), array("d"), array("d"))
        self._frame: tuple[float, float, tuple[float, ...]] = (1.0, 0.0, (0.0, 0.0, 0.0))

    @property
    def rate_hz(self) -> float:
        """Steps per second of the series (1 / ``dt_s``)."""
        return self._rate_hz

    @property
    def block_start(self) -> int:
        """Step index of the current block's first value (0 before the first block)."""
        return self._k0

    @property
    def block_length(self) -> int:
        """Number of steps in the current block (0 before the first block)."""
        return self._n

    @property
    def block_ned(self) -> tuple[Sequence[float], Sequence[float], Sequence[float]]:
        """The current block in NED (north, east, down columns; offset included), read-only."""
        return self._ned

    def set_output_frame(self, direction_rad: float, offset_ned_m_s=(0.0, 0.0, 0.0)) -> None:
        """u points along ``direction_rad`` (clockwise from North), v 90 deg clockwise of it;
        :meth:`ned_at` returns offset + the rotated (u, v, w)."""
        self._frame = (math.cos(direction_rad), math.sin(direction_rad), tuple(float(v) for v in offset_ned_m_s))
        if self._n:
            self._ned = self._rotate(self._uvw)

    @staticmethod
    def scales(w20_m_s: float, altitude_m: float) -> tuple[float, float, float, float]:
        """(sigma_uv_m_s, sigma_w_m_s, L_uv_m, L_w_m) at ``altitude_m`` above ground."""
        h = min(max(altitude_m / FT, DRYDEN_MIN_ALTITUDE_FT), DRYDEN_MAX_ALTITUDE_FT)
        k = 0.177 + 0.000823 * h
        sigma_w = 0.1 * w20_m_s
        return sigma_w / k ** 0.4, sigma_w, h / k ** 1.2 * FT, h * FT

    @staticmethod
    @functools.lru_cache(maxsize=256)
    def _second_order_gain(a: float) -> float:
        """1 / std of sqrt(3) F + (1 - sqrt(3)) F^2 driven by unit white noise (a pure function of
        ``a``, cached: a campaign builds this filter for thousands of aircraft alike)."""
        n = int(60.0 / max(1.0 - a, 1e-9)) + 10
        k = np.arange(n, dtype=float)
        h1 = (1.0 - a) * a ** k                                   # impulse response of F
        h2 = (1.0 - a) ** 2 * (k + 1.0) * a ** k                  # ... of F^2 (one step later)
        h = math.sqrt(3.0) * h1 + (1.0 - math.sqrt(3.0)) * np.concatenate(([0.0], h2[:-1]))
        return 1.0 / math.sqrt(float(np.dot(h, h)))

    def _configure(self, altitude_m: float) -> None:
        s_uv, s_w, l_uv, l_w = self.scales(self.w20_m_s, altitude_m)
        v, dt = self.airspeed_m_s, self.dt_s
        a_u = math.exp(-v * dt / l_uv)
        coef = [(a_u, s_uv * math.sqrt(1.0 - a_u * a_u))]
        for sigma, length in ((s_uv, l_uv), (s_w, l_w)):
            a = math.exp(-v * dt / length)
            coef.append((a, sigma * self._second_order_gain(a)))
        self._coef = tuple(coef)
        self._altitude_m = altitude_m
        if self._x is None:                      # burn in to the stationary distribution
            self._x = [0.0] * 5
            n = int(20.0 * max(l_uv, l_w) / v / dt) + 10
            while n > 0:
                self._generate(min(n, 8 * _NOISE_BLOCK))
                n -= 8 * _NOISE_BLOCK

    def _generate(self, n: int) -> tuple[array, array, array]:
        """The next n values (u, v, w columns: compact arrays of floats), advancing the
        filter states."""
        x = self._x
        assert x is not None                     # (_configure made the filter states)
        (a_u, b_u), (a_v, g_v), (a_w, g_w) = self._coef
        noise = self._rng.standard_normal((3, n))
        u = _first_order_block(a_u, b_u, noise[0], x[0])
        cols = [u]
        x[0] = float(u[-1])
        r3 = math.sqrt(3.0)
        for j, (a, g) in ((1, (a_v, g_v)), (3, (a_w, g_w))):
            f1 = _first_order_block(a, 1.0 - a, noise[(j + 1) // 2], x[j])
            f2 = _first_order_block(a, 1.0 - a, np.concatenate(([x[j]], f1[:-1])), x[j + 1])
            x[j], x[j + 1] = float(f1[-1]), float(f2[-1])
            cols.append(g * (r3 * f1 + (1.0 - r3) * f2))
        u_col, v_col, w_col = (array("d", c.tobytes()) for c in cols)
        return u_col, v_col, w_col

    def _rotate(self, uvw):
        """NED columns as lists of floats (indexing a list hands out existing float objects,
        which measured faster in the loop than an array's fresh ones)."""
        c, s, (on, oe, od) = self._frame
        u, v, w = (np.frombuffer(col, dtype=float) for col in uvw)
        return ((on + c * u - s * v).tolist(), (oe + s * u + c * v).tolist(), (od + w).tolist())

    def _seek(self, t_s: float, altitude_m: float) -> int:
        """Index in the current block of the value at ``t_s`` (step k = floor(t / dt)),
        making the blocks up to it; a new block takes the scales at ``altitude_m``."""
        k = int(t_s * self._rate_hz + 1e-6)
        if self._x is None:                         # the process starts at t = 0
            self._configure(altitude_m)
            self._k0, self._n = 0, 0
        j = k - self._k0
        if j < 0:                                   # time never runs backwards: hold the first
            return 0
        while j >= self._n:
            if abs(altitude_m - self._altitude_m) > DRYDEN_RESCALE_M:
                self._configure(altitude_m)         # new scales, the filter state carried over
            self._k0 += self._n
            j -= self._n
            self._uvw = self._generate(_NOISE_BLOCK)
            self._ned = self._rotate(self._uvw)
            self._n = _NOISE_BLOCK
        return j

    def at(self, t_s: float, altitude_m: float) -> tuple[float, float, float]:
        """(u, v, w) turbulence (m/s) at ``t_s`` (held over each step of ``dt_s``)."""
        j = self._seek(t_s, altitude_m)
        u, v, w = self._uvw
        return u[j], v[j], w[j]

    def ned_at(self, t_s: float, altitude_m: float) -> tuple[float, float, float]:
        """The output frame's offset plus the turbulence rotated to NED (m/s) at ``t_s``;
        the hot path of every simulated step (an index into the current block)."""
        j = int(t_s * self._rate_hz + 1e-6) - self._k0
        if not 0 <= j < self._n:
            j = self._seek(t_s, altitude_m)
        n, e, d = self._ned
        return n[j], e[j], d[j]


class WindModel:
    """The true wind of a simulated flight (see the module docstring)."""

    def __init__(self, mean_ned_m_s: Sequence[float] = (0.0, 0.0, 0.0), *, shear: Shear | None = None,
                 direction_rate_rad_s: float = 0.0, gusts: Sequence[Gust] = (),
                 turbulence: DrydenTurbulence | None = None):
        self.mean_ned_m_s = tuple(float(v) for v in mean_ned_m_s)
        self.shear = shear
        self.direction_rate_rad_s = float(direction_rate_rad_s)
        self.gusts = tuple(gusts)
        self.turbulence = turbulence
        #: True when the wind is the same everywhere and always (the models then skip
        #: evaluating it every step)
        #: the steady part (mean, shear, turning) is one constant vector
        self.steady_is_constant = shear is None and self.direction_rate_rad_s == 0.0
        self.is_constant = self.steady_is_constant and not self.gusts and turbulence is None
        mn, me, _ = self.mean_ned_m_s
        self._mean_dir = math.atan2(me, mn) if math.hypot(mn, me) > 1e-9 else 0.0
        # the common turbulent case, constant mean and no gusts: the turbulence's blocks carry
        # the mean too, so a step is one look-up
        self._mean_plus_turbulence = self.steady_is_constant and not self.gusts and turbulence is not None
        if turbulence is not None:
            turbulence.set_output_frame(self._mean_dir, self.mean_ned_m_s if self._mean_plus_turbulence
                                        else (0.0, 0.0, 0.0))

    @property
    def mean_plus_turbulence(self) -> bool:
        """True when the turbulence's blocks carry the mean wind too (constant mean, no gusts)."""
        return self._mean_plus_turbulence

    def steady_ned(self, t_s: float, altitude_m: float) -> tuple[float, float, float]:
        """Mean wind with its shear and turning direction (no gusts, no turbulence)."""
        n, e, d = self.mean_ned_m_s
        if self.shear is not None:
            f = self.shear.factor(altitude_m)
            n, e = n * f, e * f
        if self.direction_rate_rad_s:
            a = self.direction_rate_rad_s * t_s
            c, s = math.cos(a), math.sin(a)
            n, e = c * n - s * e, s * n + c * e
        return n, e, d

    def deterministic_ned(self, t_s: float, altitude_m: float) -> tuple[float, float, float]:
        """Steady wind plus the gusts: what JSBSim is given (it adds its own turbulence)."""
        n, e, d = self.steady_ned(t_s, altitude_m)
        for g in self.gusts:
            f = g.factor(t_s)
            if f:
                gn, ge, gd = g.velocity_ned_m_s
                n, e, d = n + f * gn, e + f * ge, d + f * gd
        return n, e, d

    def velocity_ned(self, t_s: float, north_m: float, east_m: float, down_m: float) -> tuple[float, float, float]:
        """The true wind (m/s, NED) at a time and place: everything included."""
        if self._mean_plus_turbulence:
            assert self.turbulence is not None      # (set only with a turbulence)
            return self.turbulence.ned_at(t_s, -down_m)
        n, e, d = self.deterministic_ned(t_s, -down_m)
        if self.turbulence is not None:
            tn, te, td = self.turbulence.ned_at(t_s, -down_m)
            n, e, d = n + tn, e + te, d + td
        return n, e, d


class WindEstimator:
    """The wind estimate handed to guidance (``VehicleState.wind_*``).

    ``lag_s`` 0: the true steady wind at the aircraft; > 0: a first-order low-pass of the
    true total wind at the aircraft with that time constant, started at the true value.
    Then ``bias_ned_m_s`` is added, and Gaussian noise of ``noise_m_s`` per axis.
    """

    def __init__(self, *, noise_m_s: float = 0.0, bias_ned_m_s: Sequence[float] = (0.0, 0.0, 0.0),
                 lag_s: float = 0.0, seed: int = 0):
        self.noise_m_s = float(noise_m_s)
        self.bias_ned_m_s = tuple(float(v) for v in bias_ned_m_s)
        self.lag_s = float(lag_s)
        self._rng = np.random.default_rng([int(seed), 7919])
        self._lp: tuple[float, float, float] | None = None
        self._t = 0.0
        self.is_truth = self.noise_m_s == 0.0 and self.lag_s == 0.0 and not any(self.bias_ned_m_s)

    def estimate(self, t_s: float, steady_ned, total_ned) -> tuple[float, float, float]:
        """The estimate at ``t_s`` (NED, m/s) from the true steady and total winds there.

        ``total_ned`` is read only with a lag (``lag_s`` > 0): a model may pass None otherwise,
        and skip reading its total wind (the JSBSim model does: three property reads a step)."""
        if self.lag_s > 0.0:
            if self._lp is None:
                self._lp = tuple(total_ned)
            else:
                a = 1.0 - math.exp(-max(t_s - self._t, 0.0) / self.lag_s)
                self._lp = tuple(p + a * (x - p) for p, x in zip(self._lp, total_ned))
            self._t = t_s
            n, e, d = self._lp
        else:
            n, e, d = steady_ned
        bn, be, bd = self.bias_ned_m_s
        n, e, d = n + bn, e + be, d + bd
        if self.noise_m_s > 0.0:
            dn, de, dd = self._rng.normal(0.0, self.noise_m_s, 3)
            n, e, d = n + float(dn), e + float(de), d + float(dd)
        return n, e, d


def wind_from_mission(wind_block, *, airspeed_m_s: float, dt_s: float, seed: int,
                      with_turbulence: bool = True) -> tuple[WindModel, WindEstimator]:
    """The (truth, estimator) pair a mission's ``wind`` block describes.

    ``with_turbulence`` False leaves the turbulence out (JSBSim makes its own);
    ``dt_s`` is the turbulence's time step (the model's physics step)."""
    w = wind_block
    shear = None
    if w.shear is not None:
        s = w.shear
        shear = Shear(s.profile, s.reference_altitude_m, s.exponent, s.roughness_m)
    gusts = [Gust(g.start_s, tuple(g.velocity_ned_m_s), g.rise_s, g.steady_s, g.fall_s) for g in w.gusts]
    turb = None
    if with_turbulence and w.turbulence.type != "none":
        turb = DrydenTurbulence(w.turbulence.w20_m_s, airspeed_m_s, dt_s, seed=seed)
    truth = WindModel(w.ned_m_s, shear=shear, direction_rate_rad_s=math.radians(w.direction_rate_deg_s),
                      gusts=gusts, turbulence=turb)
    est = w.estimate
    return truth, WindEstimator(noise_m_s=est.noise_m_s, bias_ned_m_s=est.bias_ned_m_s, lag_s=est.lag_s,
                                seed=seed)


def air_velocity_ned(airspeed_m_s: float, alpha_rad: float, beta_rad: float, roll_rad: float,
                     pitch_rad: float, yaw_rad: float) -> tuple[float, float, float]:
    """The aircraft's velocity relative to the air, NED (m/s), from the airspeed, angle of
    attack, sideslip and Z-Y-X Euler attitude (body FRD: u = V cos a cos b, v = V sin b,
    w = V sin a cos b, rotated body -> NED)."""
    ca, sa, cb, sb = math.cos(alpha_rad), math.sin(alpha_rad), math.cos(beta_rad), math.sin(beta_rad)
    u, v, w = airspeed_m_s * ca * cb, airspeed_m_s * sb, airspeed_m_s * sa * cb
    cf, sf = math.cos(roll_rad), math.sin(roll_rad)
    ct, st = math.cos(pitch_rad), math.sin(pitch_rad)
    cp, sp = math.cos(yaw_rad), math.sin(yaw_rad)
    n = ct * cp * u + (sf * st * cp - cf * sp) * v + (cf * st * cp + sf * sp) * w
    e = ct * sp * u + (sf * st * sp + cf * cp) * v + (cf * st * sp - sf * cp) * w
    d = -st * u + sf * ct * v + cf * ct * w
    return n, e, d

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

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

FT = 0.3048                      # metres per foot
#: MIL-F-8785C low-altitude model: valid up to 1000 ft above ground; the kinematic
#: models keep the 1000 ft scales above that (the missions fly far lower).
DRYDEN_MAX_ALTITUDE_FT = 1000.0
DRYDEN_MIN_ALTITUDE_FT = 10.0    # the scale lengths vanish at the ground
DRYDEN_RESCALE_M = 5.0           # recompute the forming filters after this altitude change
_NOISE_BLOCK = 4096              # normal deviates drawn at once (cheap per step)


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

    @property
    def end_s(self) -> float:
        return self.start_s + self.rise_s + self.steady_s + self.fall_s

    @property
    def peak_horizontal_m_s(self) -> float:
        return math.hypot(self.velocity_ned_m_s[0], self.velocity_ned_m_s[1])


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


class DrydenTurbulence:
    """MIL-F-8785C low-altitude Dryden turbulence, as a time series at the aircraft.

    With h the height above ground in feet (clamped to [10, 1000] ft) and W20 the wind
    speed at 20 ft (light 15 kt, moderate 30 kt, severe 45 kt):
    sigma_w = 0.1 W20, sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4,
    L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2, and the forming filters (V the
    airspeed; Taylor's frozen field, the aircraft flies through it at V):
    H_u(s) ~ 1 / (1 + T_u s),  H_v,w(s) ~ (1 + sqrt(3) T s) / (1 + T s)^2,  T = L / V.
    Each filter is discretised exactly (zero-order hold of the state, the driving white
    noise integrated exactly: Van Loan), and its output scaled so that the discrete
    process has the standard deviation sigma exactly.  Components: u along the mean
    wind's direction (North when calm), v 90 deg clockwise of it, w down.
    """

    def __init__(self, w20_m_s: float, airspeed_m_s: float, dt_s: float, seed: int = 0):
        if not (w20_m_s >= 0 and airspeed_m_s > 0 and dt_s > 0):
            raise ValueError("Dryden turbulence needs w20 >= 0, airspeed > 0 and dt > 0")
        self.w20_m_s = float(w20_m_s)
        self.airspeed_m_s = float(airspeed_m_s)
        self.dt_s = float(dt_s)
        self._rng = np.random.default_rng([int(seed), 104729])
        self._noise = np.empty(0)
        self._ni = 0
        self._x = [0.0, 0.0, 0.0, 0.0, 0.0]      # u; v1, v2; w1, w2
        self._altitude_m = math.nan
        self._started = False
        self.t_s = 0.0
        self.value_uvw = (0.0, 0.0, 0.0)

    # ------------------------------------------------------------- scales
    @staticmethod
    def scales(w20_m_s: float, altitude_m: float) -> tuple[float, float, float, float]:
        """(sigma_uv_m_s, sigma_w_m_s, L_uv_m, L_w_m) at ``altitude_m`` above ground."""
        h = min(max(altitude_m / FT, DRYDEN_MIN_ALTITUDE_FT), DRYDEN_MAX_ALTITUDE_FT)
        k = 0.177 + 0.000823 * h
        sigma_w = 0.1 * w20_m_s
        return sigma_w / k ** 0.4, sigma_w, h / k ** 1.2 * FT, h * FT

    def _configure(self, altitude_m: float) -> None:
        from scipy.linalg import cholesky, expm, solve_discrete_lyapunov

        s_uv, s_w, l_uv, l_w = self.scales(self.w20_m_s, altitude_m)
        v, dt = self.airspeed_m_s, self.dt_s
        self._a_u = math.exp(-v * dt / l_uv)
        self._b_u = s_uv * math.sqrt(1.0 - self._a_u ** 2)
        self._second = []
        for sigma, length in ((s_uv, l_uv), (s_w, l_w)):
            T = length / v
            A = np.array([[0.0, 1.0], [-1.0 / T ** 2, -2.0 / T]])
            B = np.array([[0.0], [1.0 / T ** 2]])
            # Van Loan: exp([[-A, B B^T], [0, A^T]] dt) gives Ad and the noise covariance Qd
            M = np.zeros((4, 4))
            M[:2, :2], M[:2, 2:], M[2:, 2:] = -A, B @ B.T, A.T
            E = expm(M * dt)
            Ad = E[2:, 2:].T
            Qd = Ad @ E[:2, 2:]
            Qd = 0.5 * (Qd + Qd.T)
            P = solve_discrete_lyapunov(Ad, Qd)
            C = np.array([1.0, math.sqrt(3.0) * T])
            scale = sigma / math.sqrt(float(C @ P @ C)) if sigma > 0 else 0.0
            try:
                Lq = cholesky(Qd + 1e-18 * np.eye(2), lower=True)
            except np.linalg.LinAlgError:
                w, V = np.linalg.eigh(Qd)
                Lq = V @ np.diag(np.sqrt(np.clip(w, 0, None)))
            self._second.append((tuple(Ad.ravel()), tuple(Lq.ravel()), C[0] * scale, C[1] * scale,
                                 P))
        if not self._started:          # start from the stationary distribution (no warm-up)
            self._started = True
            self._x[0] = s_uv * self._gauss()
            for i, (_, _, _, _, P) in enumerate(self._second):
                Lp = np.linalg.cholesky(P + 1e-18 * np.eye(2))
                z = Lp @ np.array([self._gauss(), self._gauss()])
                self._x[1 + 2 * i], self._x[2 + 2 * i] = float(z[0]), float(z[1])
        self._altitude_m = altitude_m
        self.value_uvw = self._output()

    def _gauss(self) -> float:
        if self._ni >= len(self._noise):
            self._noise = self._rng.standard_normal(_NOISE_BLOCK)
            self._ni = 0
        z = self._noise[self._ni]
        self._ni += 1
        return float(z)

    def _output(self) -> tuple[float, float, float]:
        x = self._x
        (_, _, cv1, cv2, _), (_, _, cw1, cw2, _) = self._second
        return (x[0], cv1 * x[1] + cv2 * x[2], cw1 * x[3] + cw2 * x[4])

    def _advance_one(self) -> None:
        x = self._x
        x[0] = self._a_u * x[0] + self._b_u * self._gauss()
        for i, (ad, lq, _, _, _) in enumerate(self._second):
            j = 1 + 2 * i
            x1, x2 = x[j], x[j + 1]
            n1, n2 = self._gauss(), self._gauss()
            x[j] = ad[0] * x1 + ad[1] * x2 + lq[0] * n1 + lq[1] * n2
            x[j + 1] = ad[2] * x1 + ad[3] * x2 + lq[2] * n1 + lq[3] * n2

    def at(self, t_s: float, altitude_m: float) -> tuple[float, float, float]:
        """(u, v, w) turbulence (m/s) at ``t_s``: the process is advanced in steps of
        ``dt_s`` up to ``t_s`` (held between steps; time never runs backwards)."""
        if not self._started or abs(altitude_m - self._altitude_m) > DRYDEN_RESCALE_M:
            self._configure(altitude_m)
        n = int((t_s - self.t_s) / self.dt_s + 1e-9)
        if n > 0:
            for _ in range(n):
                self._advance_one()
            self.t_s += n * self.dt_s
            self.value_uvw = self._output()
        return self.value_uvw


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
        self.is_constant = shear is None and self.direction_rate_rad_s == 0.0 and not self.gusts \
            and turbulence is None
        mn, me, _ = self.mean_ned_m_s
        self._mean_dir = math.atan2(me, mn) if math.hypot(mn, me) > 1e-9 else 0.0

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
        alt = -down_m
        n, e, d = self.deterministic_ned(t_s, alt)
        if self.turbulence is not None:
            u, v, w = self.turbulence.at(t_s, alt)
            c, s = math.cos(self._mean_dir), math.sin(self._mean_dir)
            n, e, d = n + c * u - s * v, e + s * u + c * v, d + w
        return n, e, d

    @property
    def peak_horizontal_m_s(self) -> float:
        """Mean horizontal wind (at the reference height) plus every gust's peak: an upper
        bound of the deterministic wind, for load-time warnings."""
        return math.hypot(self.mean_ned_m_s[0], self.mean_ned_m_s[1]) + sum(
            g.peak_horizontal_m_s for g in self.gusts)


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

"""Outer loops shared by every law: turn rate -> roll, altitude -> flight-path angle,
airspeed -> thrust, with the airframe's limits.  Pure functions of their inputs.

Coordinated turn (level flight): psi_dot = g tan(phi) / Va, so a heading-rate
command u becomes phi_c = atan(u Va / g).  For the GVF law of Kapitanyuk et al.
u = u* |r_dot| / (s m_r^T R^T m) (eq. 24); in a fixed frame |r_dot| = V_g and
m_r^T m = cos(chi - psi), so u Va / g = omega_chi V_g / (g cos(chi - psi)):
the same bank angle as the course-rate / ground-speed form Paparazzi uses.

Stall protection (``min_airspeed_m_s`` = V_min > 0; every law goes through it, since every
law ends in :func:`attitude_command` and :class:`AltitudeLoop`), from the measured airspeed Va:

* bank: a level turn at bank phi needs the load factor n = 1 / cos(phi), which raises the
  stall speed by sqrt(n); keeping Va >= V_min sqrt(n) limits the bank to
  phi_max = acos((V_min / Va)^2) (wings level at Va <= V_min), when that is below the roll
  limit (V_min 8.25 m/s: 45 deg needs Va >= 9.8 m/s);
* speed priority: the climb side of the flight-path limit shrinks linearly from the full
  limit at Va >= (V_min + V_cmd) / 2 to 0 at V_min and -limit at 2 V_min - (V_min + V_cmd)
  / 2 and below: short of energy, the aircraft stops climbing, then gives up height for
  speed (as TECS's speed priority does).  Descents keep the full limit.
Above (V_min + V_cmd) / 2 (9.9 m/s for 8.25 and 11.5) nothing changes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from uavguide.geometry.angles import clamp
from uavguide.geometry.constants import G_M_S2 as G_M_S2  # standard gravity (re-exported)
from uavguide.types import AttitudeCommand, VehicleState


@dataclass(frozen=True, slots=True)
class OuterLoopConfig:
    """Limits and gains of the outer loops (radians, SI)."""

    roll_limit_rad: float = math.radians(45.0)
    flight_path_limit_rad: float = math.radians(15.0)
    airspeed_cmd_m_s: float = 11.5
    altitude_gain_1_s: float = 0.3
    thrust_mode: str = "direct"          # "direct": command thrust; "autopilot": leave it (None)
    thrust_trim: float = 0.5             # throttle at airspeed_cmd_m_s in level flight
    airspeed_gain: float = 0.05          # throttle per m/s of airspeed error
    pitch_offset_rad: float = 0.0        # trim angle of attack added to gamma (0 for kinematic models)
    climb_rate_gain: float = 1.5         # AltitudeLoop k_p (dimensionless): climb-rate error feedback
    climb_rate_integral_1_s: float = 0.25  # AltitudeLoop k_i (1/s): integral of the climb-rate error
    min_airspeed_m_s: float = 0.0        # stall protection (below); 0: off (the kinematic models' default)


def roll_from_heading_rate(heading_rate_rad_s: float, airspeed_m_s: float,
                           roll_limit_rad: float) -> tuple[float, bool]:
    """Bank angle for a coordinated turn at ``heading_rate_rad_s``; (roll_rad, saturated)."""
    raw = math.atan(heading_rate_rad_s * airspeed_m_s / G_M_S2)
    roll = clamp(raw, -roll_limit_rad, roll_limit_rad)
    return roll, roll != raw


def flight_path_for_altitude(altitude_ref_m: float, altitude_m: float, airspeed_m_s: float,
                             gain_1_s: float, limit_rad: float) -> tuple[float, bool]:
    """gamma_c = asin(k (h_ref - h) / Va), limited to +-limit; (gamma_rad, saturated).

    A first-order altitude loop: the climb rate Va sin(gamma) is k times the error.
    """
    va = max(airspeed_m_s, 1e-3)
    s = clamp(gain_1_s * (altitude_ref_m - altitude_m) / va, -1.0, 1.0)
    raw = math.asin(s)
    gamma = clamp(raw, -limit_rad, limit_rad)
    return gamma, gamma != raw


class AltitudeLoop:
    """The height channel of a TECS-like energy controller: altitude -> flight-path angle.

    Sign convention: altitudes and climb rates are positive up (h = -down, h_dot = -v_down).
    Each call, at time ``t_s`` (seconds; the loop keeps its own last time, no clock)::

        h_dot_dem = k_h (h_ref - h) + h_dot_ref      (demanded climb rate, +-Va sin(gamma_max))
        e         = h_dot_dem - h_dot                (climb-rate error, m/s)
        gamma_c   = asin((h_dot_dem + k_p e + I) / Va),   I += k_i e dt

    ``h_dot_ref`` is the path's own climb rate (feed-forward; 0 on a level path), k_p
    feeds the measured climb rate back, so a vertical gust is met at once instead of after
    it has built an altitude error, and the integral removes the steady offset that a
    pitch-attitude autopilot leaves in turns (more lift needed at bank).  Anti-windup: the
    integral only grows while the command is unsaturated or the error drives it back.
    With k_p = k_i = 0 this is the first-order loop ``flight_path_for_altitude``.
    """

    __slots__ = ("k_h", "k_p", "k_i", "limit_rad", "integral_m_s", "_t_s", "_v_min", "_v_full")

    def __init__(self, gain_1_s: float, climb_rate_gain: float, integral_1_s: float, limit_rad: float,
                 min_airspeed_m_s: float = 0.0, airspeed_cmd_m_s: float = 0.0):
        self.k_h, self.k_p, self.k_i, self.limit_rad = gain_1_s, climb_rate_gain, integral_1_s, limit_rad
        self.integral_m_s = 0.0
        self._t_s: float | None = None
        # speed priority (module docstring): the climb limit is full above _v_full, 0 at _v_min
        on = 0.0 < min_airspeed_m_s < airspeed_cmd_m_s
        self._v_min = min_airspeed_m_s if on else -math.inf
        self._v_full = 0.5 * (min_airspeed_m_s + airspeed_cmd_m_s) if on else -math.inf

    def climb_limit_rad(self, airspeed_m_s: float) -> float:
        """The climb side of the flight-path limit at this airspeed (speed priority)."""
        lim = self.limit_rad
        if airspeed_m_s >= self._v_full:
            return lim
        f = (airspeed_m_s - self._v_min) / (self._v_full - self._v_min)
        return lim * (f if f > -1.0 else -1.0)

    def step(self, t_s: float, altitude_ref_m: float, altitude_m: float, climb_rate_m_s: float,
             airspeed_m_s: float, climb_rate_ref_m_s: float = 0.0) -> tuple[float, bool]:
        """(gamma_rad, saturated) for this step."""
        # (the clamps are written out: this runs every guidance step)
        va = airspeed_m_s if airspeed_m_s > 1e-3 else 1e-3
        lim = self.limit_rad
        up = lim if va >= self._v_full else self.climb_limit_rad(va)     # speed priority
        h_dot_max = va * math.sin(lim)
        h_dot_up = va * math.sin(up)
        wanted = self.k_h * (altitude_ref_m - altitude_m) + climb_rate_ref_m_s
        h_dot_dem = h_dot_up if wanted > h_dot_up else -h_dot_max if wanted < -h_dot_max else wanted
        err = h_dot_dem - climb_rate_m_s
        dt = 0.0 if self._t_s is None or t_s < self._t_s else t_s - self._t_s
        self._t_s = t_s
        x = (h_dot_dem + self.k_p * err + self.integral_m_s) / va
        raw = math.asin(1.0 if x > 1.0 else -1.0 if x < -1.0 else x)
        gamma = up if raw > up else -lim if raw < -lim else raw
        saturated = gamma != raw or h_dot_dem != wanted
        if not saturated or (raw > 0.0) != (err > 0.0):
            i = self.integral_m_s + self.k_i * err * dt
            self.integral_m_s = h_dot_max if i > h_dot_max else -h_dot_max if i < -h_dot_max else i
        return gamma, saturated


def altitude_loop(cfg: OuterLoopConfig) -> AltitudeLoop:
    """A fresh :class:`AltitudeLoop` with the gains and limit of ``cfg``."""
    return AltitudeLoop(cfg.altitude_gain_1_s, cfg.climb_rate_gain, cfg.climb_rate_integral_1_s,
                        cfg.flight_path_limit_rad, cfg.min_airspeed_m_s, cfg.airspeed_cmd_m_s)


def thrust_for_airspeed(cfg: OuterLoopConfig, airspeed_m_s: float) -> float | None:
    """Feed-forward plus proportional throttle in [0, 1], or None in autopilot mode."""
    if cfg.thrust_mode != "direct":
        return None
    ff = cfg.thrust_trim
    return clamp(ff + cfg.airspeed_gain * (cfg.airspeed_cmd_m_s - airspeed_m_s), 0.0, 1.0)


def bank_limit_rad(cfg: OuterLoopConfig, airspeed_m_s: float) -> float:
    """The roll limit at this (measured) airspeed: ``cfg.roll_limit_rad``, lowered by the stall
    protection to acos((V_min / Va)^2) (the load factor that keeps Va >= V_min sqrt(n)) when
    that is smaller; 0 (wings level) at Va <= V_min; the roll limit itself when V_min is 0."""
    v_min = cfg.min_airspeed_m_s
    if v_min <= 0.0:
        return cfg.roll_limit_rad
    if not airspeed_m_s > v_min:          # (NaN too: the roll limit is never widened)
        return 0.0
    c = (v_min / airspeed_m_s) ** 2
    lim = math.acos(c)
    return lim if lim < cfg.roll_limit_rad else cfg.roll_limit_rad


def attitude_command(cfg: OuterLoopConfig, state: VehicleState, heading_rate_rad_s: float,
                     flight_path_rad: float, flight_path_saturated: bool, *,
                     turn_airspeed_m_s: float | None = None, roll_saturated: bool = False) -> AttitudeCommand:
    """The command every law ends with: a heading rate (rad/s, positive clockwise seen from
    above: turning right) and a flight-path angle (rad, positive climbing) in, the
    autopilot's attitude target out.

    * roll: the coordinated-turn bank for the heading rate at ``turn_airspeed_m_s`` (None: the
      measured airspeed), limited to the roll limit (``roll_from_heading_rate``), lowered at
      low airspeed by the stall protection (``bank_limit_rad``);
      ``roll_saturated`` is also set when the law limited the rate itself before;
    * pitch: the flight-path angle plus the trim angle of attack ``cfg.pitch_offset_rad``;
    * thrust: ``thrust_for_airspeed`` (None when the autopilot holds the airspeed).
    The heading rate is logged as the law gave it (the kinematic unicycle flies it directly).
    """
    va = state.airspeed_m_s if turn_airspeed_m_s is None else turn_airspeed_m_s
    roll, sat = roll_from_heading_rate(heading_rate_rad_s, va, bank_limit_rad(cfg, state.airspeed_m_s))
    # positional, in field order (t_s, roll, pitch, gamma, thrust, airspeed, u, sat, sat): this runs every step
    return AttitudeCommand(state.t_s, roll, flight_path_rad + cfg.pitch_offset_rad, flight_path_rad,
                           thrust_for_airspeed(cfg, state.airspeed_m_s), cfg.airspeed_cmd_m_s, heading_rate_rad_s,
                           sat or roll_saturated, flight_path_saturated)


#: below these the course-to-heading conversion does not divide (m/s)
COURSE_MIN_SPEED_M_S = 1e-3
COURSE_MIN_DENOMINATOR_M_S = 1e-3


def heading_rate_for_course_rate(course_rate_rad_s: float, ground_speed_m_s: float, airspeed_m_s: float,
                                 course_rad: float, heading_rad: float, roll_limit_rad: float) -> tuple[float, bool]:
    """(heading rate rad/s, limited) that turns the ground track at ``course_rate_rad_s`` in a
    steady wind: chi_dot = psi_dot V_a cos(chi - psi) / V_g, so psi_dot = chi_dot V_g / (V_a
    cos(chi - psi)); the course rate itself where V_g or V_a cos(chi - psi) is below 1e-3 m/s.
    Then limited to the roll-limited turn rate g tan(roll limit) / V_a (``limited`` True when
    that cut it: report it as roll saturation)."""
    # (the clamps are written out: this runs every guidance step)
    va = airspeed_m_s if airspeed_m_s > 0.0 else 0.0
    denom = va * math.cos(course_rad - heading_rad)
    if ground_speed_m_s >= COURSE_MIN_SPEED_M_S and denom >= COURSE_MIN_DENOMINATOR_M_S:
        rate = course_rate_rad_s * ground_speed_m_s / denom
    else:
        rate = course_rate_rad_s
    if va > COURSE_MIN_SPEED_M_S:
        lim = G_M_S2 * math.tan(roll_limit_rad) / va
        limited = lim if rate > lim else -lim if rate < -lim else rate
        return limited, limited != rate
    return rate, False

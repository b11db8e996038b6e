"""Outer loops shared by every law: turn rate -> roll, altitude -> flight-path angle,
airspeed -> thrust, with the airframe's limits.  Pure functions of their inputs.

Coordinated turn (level flight): psi_dot = g tan(phi) / Va, so a heading-rate
command u becomes phi_c = atan(u Va / g).  For the GVF law of Kapitanyuk et al.
u = u* |r_dot| / (s m_r^T R^T m) (eq. 24); in a fixed frame |r_dot| = V_g and
m_r^T m = cos(chi - psi), so u Va / g = omega_chi V_g / (g cos(chi - psi)):
the same bank angle as the course-rate / ground-speed form Paparazzi uses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from uavguide.geometry.angles import clamp

G_M_S2 = 9.80665  # standard gravity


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


def thrust_for_airspeed(cfg: OuterLoopConfig, airspeed_m_s: float) -> float | None:
    """Feed-forward plus proportional throttle in [0, 1], or None in autopilot mode."""
    if cfg.thrust_mode != "direct":
        return None
    ff = cfg.thrust_trim
    return clamp(ff + cfg.airspeed_gain * (cfg.airspeed_cmd_m_s - airspeed_m_s), 0.0, 1.0)

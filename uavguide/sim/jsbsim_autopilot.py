"""Python side of the JSBSim inner-loop autopilot (``aircraft/<model>/Systems/autopilot.xml``).

The loops themselves run inside JSBSim at the FDM rate (120 Hz by default), as a JSBSim
``<system>``: roll attitude PI with roll-rate damping, pitch attitude PI with theta-dot
damping and a turn-compensation feed-forward, a rudder yaw damper (yaw rate minus the
coordinated-turn rate) with sideslip PI and an aileron-rudder interconnect, and a throttle
that is either direct or a total-energy-rate PI. An optional altitude hold replaces the
pitch command by altitude -> flight-path angle -> pitch. Python only sets the few ``ap/``
properties below, once per guidance step.

Units: SI and radians throughout (the property names say which); altitudes are metres
above sea level (JSBSim's ``position/h-sl-meters``).

Typical use::

    fdm = jsbsim_airframe.load(); jsbsim_airframe.init_level(fdm); jsbsim_airframe.trim(fdm)
    engage(fdm, True)
    set_attitude_target(fdm, roll_rad, pitch_rad, None, 11.5, 0.0)   # every guidance step
    fdm.run()                                                        # every FDM step

With ``ap/engage`` = 0 (the default) every output is exactly 0 and the integrators are held
at 0, so the bare airframe can be trimmed and linearised as before.
"""

from __future__ import annotations

import math

# ---- inputs (set from Python) -------------------------------------------------------------
ENGAGE = "ap/engage"                       # 0/1
ROLL_CMD = "ap/roll-cmd-rad"               # rad, clipped to +-60 deg inside
PITCH_CMD = "ap/pitch-cmd-rad"             # rad (attitude mode)
THROTTLE_MODE = "ap/throttle-mode"         # 0: direct (THRUST_CMD), 1: energy controller
THRUST_CMD = "ap/thrust-cmd-norm"          # 0..1 (direct mode)
AIRSPEED_CMD = "ap/airspeed-cmd-mps"       # m/s (energy controller)
FLIGHT_PATH_CMD = "ap/flight-path-cmd-rad" # rad, gamma command (energy controller)
ALTITUDE_HOLD = "ap/altitude-hold"         # 0/1: pitch from the internal altitude loop
ALTITUDE_CMD = "ap/altitude-cmd-m"         # m above sea level (compare position/h-sl-meters)
THROTTLE_TRIM = "ap/throttle-trim-norm"    # 0..1, the energy controller's operating point
PITCH_TRIM = "ap/pitch-trim-rad"           # rad, altitude-hold pitch feed-forward (trim alpha)
RESET_INTEGRATORS = "ap/reset-integrators" # 1: zero all integrators on the next step

# ---- outputs (read only; added to the FCS channels) ---------------------------------------
AILERON_OUT = "ap/aileron-out-norm"        # -1..1, added to fcs/aileron-cmd-norm + trim
ELEVATOR_OUT = "ap/elevator-out-norm"      # -1..1, added to fcs/elevator-cmd-norm + pitch trim
RUDDER_OUT = "ap/rudder-out-norm"          # -1..1, added to fcs/rudder-cmd-norm + trim
THROTTLE_OUT = "ap/throttle-out-norm"      # 0..1, replaces fcs/throttle-cmd-norm when engaged
OUTPUTS = (AILERON_OUT, ELEVATOR_OUT, RUDDER_OUT, THROTTLE_OUT)

# ---- internal signals worth logging -------------------------------------------------------
GAMMA_CMD = "ap/gamma-cmd-rad"             # the flight-path command in use (rad)
PITCH_TARGET = "ap/pitch-target-rad"       # the pitch command in use (rad)
INTEGRATORS = ("ap/roll-integ", "ap/pitch-integ", "ap/gamma-integ", "ap/beta-integ",
               "ap/energy-integ")

# ---- gains (tunable at run time; defaults in autopilot.xml) -------------------------------
GAINS = (
    "ap/gains/roll-kp", "ap/gains/roll-ki", "ap/gains/roll-kd",
    "ap/gains/pitch-kp", "ap/gains/pitch-ki", "ap/gains/pitch-kd", "ap/gains/pitch-turn-ff",
    "ap/gains/yaw-kr", "ap/gains/yaw-kbeta", "ap/gains/yaw-kibeta", "ap/gains/yaw-ari",
    "ap/gains/speed-k", "ap/gains/energy-kp", "ap/gains/energy-ki",
    "ap/gains/alt-k", "ap/gains/gamma-max-rad", "ap/gains/gamma-kp", "ap/gains/gamma-ki",
)

ROLL_LIMIT_RAD = math.radians(60.0)        # the autopilot's own safety clip


def engage(fdm, on: bool) -> None:
    """Engage (``on``) or disengage the autopilot.

    On engaging, the energy controller's operating point ``ap/throttle-trim-norm`` is taken
    from the current throttle (the trim, 0..1), the altitude command from the current altitude
    (m above sea level), the pitch feed-forward from the current angle of attack (rad), and the
    integrators are reset, so the hand-over from a trimmed state is bumpless. Aileron and
    rudder trim stay in ``fcs/aileron-cmd-norm``/``fcs/rudder-cmd-norm`` (JSBSim's trim
    writes them there) and the elevator trim in ``fcs/pitch-trim-cmd-norm``; the autopilot's
    outputs add to them. Disengaged, every output is 0 and the integrators are held at 0.
    """
    if on:
        thr = fdm["fcs/throttle-pos-norm"]
        if 0.0 < thr <= 1.0:
            fdm[THROTTLE_TRIM] = thr
        fdm[ALTITUDE_CMD] = fdm["position/h-sl-meters"]
        fdm[PITCH_TRIM] = fdm["aero/alpha-rad"]
        fdm[RESET_INTEGRATORS] = 1.0
    fdm[ENGAGE] = 1.0 if on else 0.0


def reset_integrators(fdm) -> None:
    """Zero every integrator of the autopilot on the next ``fdm.run()`` (a one-step request)."""
    fdm[RESET_INTEGRATORS] = 1.0


def set_attitude_target(fdm, roll_rad: float, pitch_rad: float, thrust_norm_or_None,
                        airspeed_cmd_m_s: float, flight_path_cmd_rad: float) -> None:
    """Attitude mode: hold ``roll_rad`` and ``pitch_rad`` (rad); leaves the altitude hold.

    ``thrust_norm_or_None``: a throttle 0..1 flown directly, or None for the energy
    controller, which holds ``airspeed_cmd_m_s`` (m/s) and ``flight_path_cmd_rad`` (rad, the
    guidance's gamma command) with the throttle. The roll command is clipped to +-60 deg
    inside the autopilot.
    """
    fdm[ALTITUDE_HOLD] = 0.0
    fdm[ROLL_CMD] = float(roll_rad)
    fdm[PITCH_CMD] = float(pitch_rad)
    fdm[AIRSPEED_CMD] = float(airspeed_cmd_m_s)
    fdm[FLIGHT_PATH_CMD] = float(flight_path_cmd_rad)
    if thrust_norm_or_None is None:
        fdm[THROTTLE_MODE] = 1.0
    else:
        fdm[THROTTLE_MODE] = 0.0
        fdm[THRUST_CMD] = min(max(float(thrust_norm_or_None), 0.0), 1.0)


def attitude_target_writer(fdm):
    """``set_attitude_target`` bound to ``fdm`` through cached property nodes.

    Returns ``write(roll_rad, pitch_rad, thrust_norm_or_None, airspeed_cmd_m_s,
    flight_path_cmd_rad)``, which writes the same values to the same properties as
    :func:`set_attitude_target` (same units and clipping), so a flight is bit for bit the same.
    Why: a node write is about 0.3 us, against about 1.7 us for ``fdm[name] = value``, which
    looks the name up in the property tree on every call; the simulator writes a command
    every guidance step. Raises KeyError naming a property the model's autopilot lacks."""
    pm = fdm.get_property_manager()

    def setter(name):
        node = pm.get_node(name)
        if node is None:
            raise KeyError(f"the JSBSim model has no autopilot property {name!r} (aircraft/<model>/Systems/"
                           "autopilot.xml)")
        return node.set_double_value

    alt_hold, roll, pitch, airspeed, gamma, mode, thrust = (setter(n) for n in (
        ALTITUDE_HOLD, ROLL_CMD, PITCH_CMD, AIRSPEED_CMD, FLIGHT_PATH_CMD, THROTTLE_MODE, THRUST_CMD))

    def write(roll_rad: float, pitch_rad: float, thrust_norm_or_None, airspeed_cmd_m_s: float,
              flight_path_cmd_rad: float) -> None:
        alt_hold(0.0)
        roll(float(roll_rad))
        pitch(float(pitch_rad))
        airspeed(float(airspeed_cmd_m_s))
        gamma(float(flight_path_cmd_rad))
        if thrust_norm_or_None is None:
            mode(1.0)
        else:
            mode(0.0)
            thrust(min(max(float(thrust_norm_or_None), 0.0), 1.0))

    return write


def set_altitude_hold(fdm, altitude_m_or_None, airspeed_cmd_m_s: float,
                      roll_rad: float | None = None) -> None:
    """Altitude hold towards ``altitude_m_or_None`` (m above sea level), or None to leave it.

    Holding, the pitch command comes from the internal altitude -> flight-path -> pitch loop
    and the throttle from the energy controller at ``airspeed_cmd_m_s`` (m/s). The roll
    command keeps its last value unless ``roll_rad`` (rad) is given (e.g. a fallback loiter).
    Leaving (None) returns to the attitude mode with the last ``ap/pitch-cmd-rad``.
    """
    fdm[AIRSPEED_CMD] = float(airspeed_cmd_m_s)
    if roll_rad is not None:
        fdm[ROLL_CMD] = float(roll_rad)
    if altitude_m_or_None is None:
        fdm[ALTITUDE_HOLD] = 0.0
        return
    fdm[ALTITUDE_CMD] = float(altitude_m_or_None)
    fdm[THROTTLE_MODE] = 1.0
    fdm[ALTITUDE_HOLD] = 1.0


def outputs(fdm) -> dict[str, float]:
    """The four autopilot outputs (norm units), by property name."""
    return {p: fdm[p] for p in OUTPUTS}

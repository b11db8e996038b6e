"""MAVLink facts both ends of uavguide's link share: message ids, modes, masks, quaternions, limits,
the enums of the mission and parameter protocols.

Pure (math only, no pymavlink import): the daemon and the simulated vehicle turn these
into messages.  Sources: the MAVLink common message set (SET_ATTITUDE_TARGET, id 82;
HEARTBEAT base_mode flags), ArduPlane's documented custom modes and GUIDED attitude
semantics, PX4's custom_mode layout (main mode in bits 16-23, sub mode in bits 24-31).

Conventions: attitude quaternions are (w, x, y, z), the rotation from LOCAL_NED to
BODY_FRD, built from Z-Y-X Euler angles (yaw, pitch, roll) in radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

from uavguide.geometry.rotations import euler_to_quaternion as euler_to_quaternion
from uavguide.geometry.rotations import quaternion_to_euler as quaternion_to_euler
from uavguide.types import AttitudeCommand

# --- identity -----------------------------------------------------------------------------
MAV_TYPE_FIXED_WING = 1
MAV_TYPE_GCS = 6
MAV_TYPE_ONBOARD_CONTROLLER = 18
MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_AUTOPILOT_INVALID = 8
MAV_AUTOPILOT_PX4 = 12
MAV_COMP_ID_AUTOPILOT1 = 1
MAV_COMP_ID_ONBOARD_COMPUTER = 191
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MAV_MODE_FLAG_SAFETY_ARMED = 128
MAV_STATE_STANDBY = 3
MAV_STATE_ACTIVE = 4
MAV_STATE_CRITICAL = 5           # "failsafe ... can however still navigate" (MAVLink MAV_STATE)
MAV_STATE_EMERGENCY = 6          # "lost control over parts or over the whole airframe ... mayday"
MAV_STATE_POWEROFF = 7
MAV_STATE_FLIGHT_TERMINATION = 8
#: HEARTBEAT system_status values after which the vehicle is lost to guidance
VEHICLE_LOST_STATES = {MAV_STATE_EMERGENCY: "EMERGENCY", MAV_STATE_POWEROFF: "POWEROFF",
                       MAV_STATE_FLIGHT_TERMINATION: "FLIGHT_TERMINATION"}
MAV_SEVERITY_WARNING = 4         # STATUSTEXT severities 0 (EMERGENCY) .. 4 (WARNING) reach the console
MAV_SEVERITY_NAMES = ("EMERGENCY", "ALERT", "CRITICAL", "ERROR", "WARNING", "NOTICE", "INFO", "DEBUG")

# --- message ids (MAVLink common and ardupilotmega message definitions) -----------------------
MSG_HEARTBEAT = 0
MSG_SYS_STATUS = 1
MSG_SYSTEM_TIME = 2
MSG_SET_MODE = 11
MSG_PARAM_REQUEST_READ = 20
MSG_PARAM_REQUEST_LIST = 21
MSG_PARAM_VALUE = 22
MSG_PARAM_SET = 23
MSG_ATTITUDE = 30
MSG_LOCAL_POSITION_NED = 32
MSG_GLOBAL_POSITION_INT = 33
MSG_MISSION_ITEM = 39
MSG_MISSION_REQUEST = 40
MSG_MISSION_SET_CURRENT = 41
MSG_MISSION_CURRENT = 42
MSG_MISSION_REQUEST_LIST = 43
MSG_MISSION_COUNT = 44
MSG_MISSION_CLEAR_ALL = 45
MSG_MISSION_ITEM_REACHED = 46
MSG_MISSION_ACK = 47
MSG_GPS_GLOBAL_ORIGIN = 49
MSG_MISSION_REQUEST_INT = 51
MSG_NAV_CONTROLLER_OUTPUT = 62
MSG_REQUEST_DATA_STREAM = 66
MSG_MISSION_ITEM_INT = 73
MSG_VFR_HUD = 74
MSG_COMMAND_INT = 75
MSG_COMMAND_LONG = 76
MSG_COMMAND_ACK = 77
MSG_SET_ATTITUDE_TARGET = 82
MSG_TIMESYNC = 111
MSG_AUTOPILOT_VERSION = 148
MSG_WIND = 168
MSG_STATUSTEXT = 253
MSG_HOME_POSITION = 242
MSG_MESSAGE_INTERVAL = 244

# --- legacy stream groups (MAV_DATA_STREAM, for REQUEST_DATA_STREAM) ------------------------
MAV_DATA_STREAM_ALL = 0
MAV_DATA_STREAM_EXTENDED_STATUS = 2
MAV_DATA_STREAM_POSITION = 6
MAV_DATA_STREAM_EXTRA1 = 10      # ArduPilot: ATTITUDE
MAV_DATA_STREAM_EXTRA2 = 11      # ArduPilot: VFR_HUD
MAV_DATA_STREAM_EXTRA3 = 12      # ArduPilot: WIND, SYS_STATUS ...

# --- commands -----------------------------------------------------------------------------
MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_DO_SET_MODE = 176
MAV_CMD_DO_SET_MISSION_CURRENT = 224
MAV_CMD_COMPONENT_ARM_DISARM = 400
MAV_CMD_GET_MESSAGE_INTERVAL = 510
MAV_CMD_SET_MESSAGE_INTERVAL = 511
MAV_CMD_REQUEST_MESSAGE = 512
MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES = 520
MAV_RESULT_ACCEPTED = 0
MAV_RESULT_DENIED = 2
MAV_RESULT_UNSUPPORTED = 3
MAV_RESULT_FAILED = 4
MAV_SEVERITY_EMERGENCY = 0

# --- AUTOPILOT_VERSION capabilities (MAV_PROTOCOL_CAPABILITY) -----------------------------------
MAV_PROTOCOL_CAPABILITY_MISSION_INT = 4
MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE = 16       # PX4: integer parameters byte-wise in the float
MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET = 128
MAV_PROTOCOL_CAPABILITY_COMMAND_INT = 256
MAV_PROTOCOL_CAPABILITY_MAVLINK2 = 8192
MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST = 131072     # ArduPilot: every value cast to the float

# --- the mission protocol (https://mavlink.io/en/services/mission.html) ---------------------------
MAV_MISSION_TYPE_MISSION = 0
MAV_MISSION_TYPE_FENCE = 1
MAV_MISSION_TYPE_RALLY = 2
MAV_MISSION_TYPE_ALL = 255
MAV_MISSION_ACCEPTED = 0
MAV_MISSION_ERROR = 1
MAV_MISSION_UNSUPPORTED_FRAME = 2
MAV_MISSION_UNSUPPORTED = 3
MAV_MISSION_NO_SPACE = 4
MAV_MISSION_INVALID = 5
MAV_MISSION_INVALID_PARAM1 = 6
MAV_MISSION_INVALID_PARAM2 = 7
MAV_MISSION_INVALID_PARAM3 = 8
MAV_MISSION_INVALID_PARAM4 = 9
MAV_MISSION_INVALID_PARAM5_X = 10
MAV_MISSION_INVALID_PARAM6_Y = 11
MAV_MISSION_INVALID_PARAM7 = 12
MAV_MISSION_INVALID_SEQUENCE = 13
MAV_MISSION_DENIED = 14
MAV_MISSION_OPERATION_CANCELLED = 15
MAV_MISSION_RESULT_NAMES = {
    0: "ACCEPTED", 1: "ERROR", 2: "UNSUPPORTED_FRAME", 3: "UNSUPPORTED", 4: "NO_SPACE", 5: "INVALID",
    6: "INVALID_PARAM1", 7: "INVALID_PARAM2", 8: "INVALID_PARAM3", 9: "INVALID_PARAM4", 10: "INVALID_PARAM5_X",
    11: "INVALID_PARAM6_Y", 12: "INVALID_PARAM7", 13: "INVALID_SEQUENCE", 14: "DENIED", 15: "OPERATION_CANCELLED",
}
#: MAV_FRAME values whose x, y are latitude, longitude (degE7 in the _INT messages, degrees in MISSION_ITEM)
MAV_FRAME_GLOBAL_FRAMES = frozenset((0, 3, 5, 6, 10, 11))
#: MAV_FRAME values whose x, y are metres (x 1e4 in the int32 fields of MISSION_ITEM_INT)
MAV_FRAME_LOCAL_FRAMES = frozenset((1, 4, 7, 8, 9, 12, 20, 21))
MAV_FRAME_MISSION = 2                    # x, y are plain parameters 5 and 6
MAV_FRAME_MAX = 21                       # MAV_FRAME_LOCAL_FLU, the highest frame of the common set
MISSION_STATE_NO_MISSION = 1
MISSION_STATE_NOT_STARTED = 2

# --- the parameter protocol (https://mavlink.io/en/services/parameter.html) -----------------------
MAV_PARAM_TYPE_UINT8 = 1
MAV_PARAM_TYPE_INT8 = 2
MAV_PARAM_TYPE_UINT16 = 3
MAV_PARAM_TYPE_INT16 = 4
MAV_PARAM_TYPE_UINT32 = 5
MAV_PARAM_TYPE_INT32 = 6
MAV_PARAM_TYPE_REAL32 = 9

# --- SET_ATTITUDE_TARGET type_mask: each bit means "ignore" ------------------------------
MASK_IGNORE_ROLL_RATE = 1
MASK_IGNORE_PITCH_RATE = 2
MASK_IGNORE_YAW_RATE = 4
MASK_USE_THRUST_BODY = 32
MASK_IGNORE_THROTTLE = 64
MASK_IGNORE_ATTITUDE = 128
MASK_IGNORE_RATES = MASK_IGNORE_ROLL_RATE | MASK_IGNORE_PITCH_RATE | MASK_IGNORE_YAW_RATE

# --- ArduPlane custom modes ------------------------------------------------------------------
ARDUPLANE_MODES = {
    "MANUAL": 0, "CIRCLE": 1, "STABILIZE": 2, "TRAINING": 3, "ACRO": 4, "FBWA": 5, "FBWB": 6,
    "CRUISE": 7, "AUTOTUNE": 8, "AUTO": 10, "RTL": 11, "LOITER": 12, "TAKEOFF": 13, "GUIDED": 15,
}
ARDUPLANE_MODE_NAMES = {v: k for k, v in ARDUPLANE_MODES.items()}
ARDUPLANE_GUIDED = ARDUPLANE_MODES["GUIDED"]
ARDUPLANE_ATTITUDE_TIMEOUT_S = 3.0        # each axis of a GUIDED attitude target (GUIDED_TIMEOUT)

# --- PX4 custom modes: custom_mode = main << 16 | sub << 24 ---------------------------------
PX4_MAIN = {"MANUAL": 1, "ALTCTL": 2, "POSCTL": 3, "AUTO": 4, "ACRO": 5, "OFFBOARD": 6, "STABILIZED": 7}
PX4_AUTO_SUB = {"READY": 1, "TAKEOFF": 2, "LOITER": 3, "MISSION": 4, "RTL": 5, "LAND": 6}
PX4_OFFBOARD_LOSS_TIMEOUT_S = 1.0         # COM_OF_LOSS_T default


def px4_custom_mode(main: str, sub: str | None = None) -> int:
    return (PX4_MAIN[main] << 16) | ((PX4_AUTO_SUB[sub] if sub else 0) << 24)


def _pymavlink_mode_names():
    """(ArduPlane number -> name, PX4 main -> name, PX4 AUTO sub -> name) from pymavlink's own
    maps (QuadPlane's QLOITER, PX4's RATTITUDE, AUTO.RTGS, ...), ours where it has none."""
    try:
        from pymavlink import mavutil
    except ImportError:                     # pragma: no cover - pymavlink is a dependency
        return {}, {}, {}
    plane = dict(getattr(mavutil, "mode_mapping_apm", {}))
    main = {v: k[len("PX4_CUSTOM_MAIN_MODE_"):] for k, v in vars(mavutil).items()
            if k.startswith("PX4_CUSTOM_MAIN_MODE_") and isinstance(v, int)}
    sub = {v: k[len("PX4_CUSTOM_SUB_MODE_AUTO_"):] for k, v in vars(mavutil).items()
           if k.startswith("PX4_CUSTOM_SUB_MODE_AUTO_") and isinstance(v, int)}
    return plane, main, sub


_PLANE_NAMES, _PX4_MAIN_NAMES, _PX4_SUB_NAMES = _pymavlink_mode_names()


def px4_mode_name(custom_mode: int) -> str:
    main = (custom_mode >> 16) & 0xFF
    sub = (custom_mode >> 24) & 0xFF
    names = {**_PX4_MAIN_NAMES, **{v: k for k, v in PX4_MAIN.items()}}
    name = names.get(main, f"MAIN{main}")
    if name == "AUTO":
        subs = {**_PX4_SUB_NAMES, **{v: k for k, v in PX4_AUTO_SUB.items()}}
        return f"AUTO.{subs.get(sub, sub)}"
    return name


PX4_OFFBOARD = px4_custom_mode("OFFBOARD")
PX4_LOITER = px4_custom_mode("AUTO", "LOITER")
PX4_RTL = px4_custom_mode("AUTO", "RTL")


class Profile(str, Enum):
    """Which flight controller the daemon talks to (``--profile``)."""

    ARDUPILOT = "ardupilot"
    PX4 = "px4"


@dataclass(frozen=True)
class ProfileFacts:
    guided_custom_mode: int          # the mode in which attitude targets are accepted
    return_custom_mode: int          # what the geofence failsafe asks for
    loiter_custom_mode: int
    thrust_required: bool            # PX4: a target without thrust does not keep OFFBOARD alive
    vehicle_autopilot: int


PROFILES = {
    Profile.ARDUPILOT: ProfileFacts(ARDUPLANE_GUIDED, ARDUPLANE_MODES["RTL"], ARDUPLANE_MODES["LOITER"],
                                    False, MAV_AUTOPILOT_ARDUPILOTMEGA),
    Profile.PX4: ProfileFacts(PX4_OFFBOARD, PX4_RTL, PX4_LOITER, True, MAV_AUTOPILOT_PX4),
}


def mode_name(profile: Profile, custom_mode: int | None) -> str:
    """The mode's name (``MODE<n>`` for an unknown one; ``MODENone`` before any heartbeat)."""
    if custom_mode is None:
        return f"MODE{custom_mode}"
    if profile == Profile.PX4:
        return px4_mode_name(custom_mode)
    return ARDUPLANE_MODE_NAMES.get(custom_mode) or _PLANE_NAMES.get(custom_mode, f"MODE{custom_mode}")


def enum_name(enum: str, value: int) -> str:
    """The MAVLink name of ``value`` in ``enum`` without its prefix (``enum_name("MAV_TYPE", 1)``
    is ``FIXED_WING``), from pymavlink's dialect tables; the number when it has none."""
    from pymavlink.dialects.v20 import ardupilotmega as mav

    entry = mav.enums.get(enum, {}).get(value)
    if entry is None or not entry.name:
        return str(value)
    prefix = enum + "_"
    return entry.name[len(prefix):] if entry.name.startswith(prefix) else entry.name


# --- quaternions ------------------------------------------------------------------------------
# (w, x, y, z), Z-Y-X Euler: uavguide.geometry.rotations (re-exported here)

# --- the attitude target ----------------------------------------------------------------------

@dataclass(frozen=True)
class CommandLimits:
    """What may be sent: anything else is refused before it reaches the aircraft."""

    roll_limit_rad: float = math.radians(45.0)
    pitch_min_rad: float = math.radians(-25.0)
    pitch_max_rad: float = math.radians(25.0)


def command_problem(cmd: AttitudeCommand, limits: CommandLimits) -> str | None:
    """None if ``cmd`` may be sent, else why not (NaN, out of limit)."""
    if not cmd.is_finite():
        return "non-finite command"
    if abs(cmd.roll_rad) > limits.roll_limit_rad + 1e-9:
        return f"roll {math.degrees(cmd.roll_rad):.1f} deg beyond the {math.degrees(limits.roll_limit_rad):.0f} deg limit"
    if not (limits.pitch_min_rad - 1e-9 <= cmd.pitch_rad <= limits.pitch_max_rad + 1e-9):
        return f"pitch {math.degrees(cmd.pitch_rad):.1f} deg outside the pitch limits"
    if cmd.thrust is not None and not (0.0 <= cmd.thrust <= 1.0):
        return f"thrust {cmd.thrust} outside [0, 1]"
    return None


@dataclass(frozen=True)
class AttitudeTarget:
    """The fields of SET_ATTITUDE_TARGET (id 82), in MAVLink's own units."""

    type_mask: int
    q: tuple[float, float, float, float]
    body_roll_rate: float
    body_pitch_rate: float
    body_yaw_rate: float
    thrust: float
    thrust_body: tuple[float, float, float]


def encode_attitude_target(cmd: AttitudeCommand, profile: Profile, fallback_thrust: float) -> AttitudeTarget:
    """The target for ``cmd`` under ``profile``.

    * ardupilot: roll and pitch in the quaternion with yaw = 0 (ArduPlane uses the
      yaw angle as a raw rudder command in GUIDED); rates ignored; throttle ignored
      (TECS keeps it) when the command leaves thrust to the autopilot.
    * px4: thrust is always set (a target without it does not keep OFFBOARD alive):
      the command's thrust, else ``fallback_thrust``; also copied to thrust_body[0].
    """
    q = euler_to_quaternion(cmd.roll_rad, cmd.pitch_rad, 0.0)
    mask = MASK_IGNORE_RATES
    if profile == Profile.PX4:
        thrust = cmd.thrust if cmd.thrust is not None else fallback_thrust
        return AttitudeTarget(mask, q, 0.0, 0.0, 0.0, thrust, (thrust, 0.0, 0.0))
    if cmd.thrust is None:
        return AttitudeTarget(mask | MASK_IGNORE_THROTTLE, q, 0.0, 0.0, 0.0, 0.0, (0.0, 0.0, 0.0))
    return AttitudeTarget(mask, q, 0.0, 0.0, 0.0, cmd.thrust, (0.0, 0.0, 0.0))

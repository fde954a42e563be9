"""What the station and the virtual vehicle agree on about ArduSub, written down once.

* Flight modes: ArduSub's custom mode numbers, from pymavlink's own table.
* Frames: ArduSub's ``FRAME_CONFIG`` values; the vehicle file says which one it is
  (``[ardusub]`` in ``sim/vehicles/bluerov2.toml``).
* MANUAL_CONTROL: the station's wrench normalised by the vehicle file's axis maxima
  (:attr:`gcs.control.allocation.Allocator.axis_max`), on ArduSub's scales: x surge, y sway and
  r yaw in [-1000, 1000], z heave in [0, 1000] with 500 neutral and 1000 full *up* (ArduSub's
  throttle; the station's heave is positive down, Fossen's convention). In MANUAL mode ArduSub
  passes these normalised inputs to its motor mixer without a controller of its own, so the
  vehicle applies the same fraction of each axis' authority that the station computed.
* The streams the station asks for, and the REQUEST_DATA_STREAM groups that carry them on
  firmware that ignores MAV_CMD_SET_MESSAGE_INTERVAL.
"""

from __future__ import annotations

import os
from typing import Any, TypeAlias

os.environ.setdefault("MAVLINK20", "1")  # MAVLink 2 framing, before pymavlink is imported

import numpy as np  # noqa: E402
from numpy.typing import ArrayLike, NDArray  # noqa: E402
from pymavlink import mavutil as mavutil  # noqa: E402  (the link's modules import it from here)
from pymavlink.dialects.v20 import ardupilotmega  # noqa: E402

#: the dialect's module: its messages, enums and constants (the link's modules import it from here)
mav = ardupilotmega
#: a message of the dialect, and a pymavlink connection (``mavutil.mavfile``): pymavlink has no types
MavMessage: TypeAlias = Any
MavConnection: TypeAlias = Any

#: ArduSub's custom modes (number -> name), pymavlink's table plus MANUAL where it lacks it
MODES: dict[int, str] = {**mavutil.mode_mapping_sub, 19: "MANUAL"}
MODE_NUMBERS: dict[str, int] = {name: num for num, name in MODES.items()}
#: the modes the station offers: its own laws fly in MANUAL; ALT_HOLD is the vehicle's own
#: depth hold; STABILIZE levels roll and pitch onboard
OFFERED_MODES = ("MANUAL", "ALT_HOLD", "STABILIZE")

#: ArduSub's FRAME_CONFIG parameter
FRAMES: dict[int, str] = {0: "BlueROV1", 1: "Vectored", 2: "Vectored 6DOF", 3: "Vectored 6DOF 90deg",
                          4: "SimpleROV-3", 5: "SimpleROV-4", 6: "SimpleROV-5", 7: "Custom"}

#: MANUAL_CONTROL axes in the wrench vector (surge, sway, heave, yaw)
AXES = (0, 1, 2, 5)
#: the station's system and component ids: a ground station's usual ones
GCS_SYSTEM, GCS_COMPONENT = 255, mav.MAV_COMP_ID_MISSIONPLANNER
ARMING_DISARM_CODE = 0


def normalised(tau: ArrayLike, axis_max: ArrayLike) -> NDArray[np.float64]:
    """(surge, sway, heave down, yaw) of the wrench ``tau`` (6, N and N m) as fractions of
    each axis' maximum, in [-1, 1]."""
    t = np.asarray(tau, dtype=float)[list(AXES)]
    m = np.asarray(axis_max, dtype=float)[list(AXES)]
    n: NDArray[np.float64] = np.clip(np.divide(t, m, out=np.zeros(4), where=m > 0.0), -1.0, 1.0)
    return n


def manual_control(tau: ArrayLike, axis_max: ArrayLike) -> tuple[int, int, int, int]:
    """(x, y, z, r) of MANUAL_CONTROL for the wrench ``tau`` at pilot gain 1 (the vehicle's gain
    in force is :class:`gcs.link.mavlink.authority.Authority`'s)."""
    n = normalised(tau, axis_max)
    return (int(round(1000.0 * n[0])), int(round(1000.0 * n[1])), int(round(500.0 - 500.0 * n[2])),
            int(round(1000.0 * n[3])))


NEUTRAL = (0, 0, 500, 0)


def axis_inputs(x: int, y: int, z: int, r: int) -> NDArray[np.float64]:
    """The inverse: normalised (surge, sway, heave down, yaw) in [-1, 1] of one MANUAL_CONTROL."""
    n: NDArray[np.float64] = np.clip(np.array([x / 1000.0, y / 1000.0, (500.0 - z) / 500.0, r / 1000.0]), -1.0, 1.0)
    return n


def streams(rate_hz: float, pressure: int = mav.MAVLINK_MSG_ID_SCALED_PRESSURE2) -> dict[int, float]:
    """Message id -> rate (Hz) the station needs: ATTITUDE and the water barometer's pressure
    message (``pressure``) at the control rate (one fresh sample per tick), the rest for the status
    and what other ground stations show."""
    return {mav.MAVLINK_MSG_ID_ATTITUDE: rate_hz, pressure: rate_hz,
            mav.MAVLINK_MSG_ID_SYS_STATUS: 2.0, mav.MAVLINK_MSG_ID_VFR_HUD: 5.0,
            mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 5.0}


def data_streams(rate_hz: float) -> dict[int, float]:
    """The REQUEST_DATA_STREAM groups carrying the same messages on ArduPilot firmware."""
    return {mav.MAV_DATA_STREAM_EXTRA1: rate_hz,  # ATTITUDE
            mav.MAV_DATA_STREAM_RAW_SENSORS: rate_hz,  # SCALED_PRESSURE2
            mav.MAV_DATA_STREAM_EXTENDED_STATUS: 2.0,  # SYS_STATUS
            mav.MAV_DATA_STREAM_EXTRA2: 5.0,  # VFR_HUD
            mav.MAV_DATA_STREAM_POSITION: 5.0}  # GLOBAL_POSITION_INT


#: which messages each REQUEST_DATA_STREAM group carries on ArduSub, as ArduPilot's stream tables
#: list them (``STREAM_*_msgs[]`` in ``GCS_MAVLink_Parameters.cpp``, 4.7-dev, with Sub's ``#if``
#: guards resolved), as MAVLink message ids, in the tables' order.
#: Left out: optional entries (AIRSPEED, MCU_STATUS, RPM, GENERATOR/WINCH/EFI), SITL's SIMSTATE and
#: WIND (Sub's sender for it does nothing). RAW_CONTROLLER is empty on Sub. The one definition the
#: station (its REQUEST_DATA_STREAM fallback) and the virtual vehicle (:mod:`gcs.devices.ardusub.channel`)
#: share; the wire order inside a due group is :data:`gcs.devices.ardusub.channel.AP_MESSAGE_ORDER`'s.
STREAM_GROUPS: dict[int, tuple[int, ...]] = {
    mav.MAV_DATA_STREAM_RAW_SENSORS: (
        mav.MAVLINK_MSG_ID_RAW_IMU, mav.MAVLINK_MSG_ID_SCALED_IMU2, mav.MAVLINK_MSG_ID_SCALED_IMU3,
        mav.MAVLINK_MSG_ID_SCALED_PRESSURE, mav.MAVLINK_MSG_ID_SCALED_PRESSURE2,
        mav.MAVLINK_MSG_ID_SCALED_PRESSURE3),
    mav.MAV_DATA_STREAM_EXTENDED_STATUS: (
        mav.MAVLINK_MSG_ID_SYS_STATUS, mav.MAVLINK_MSG_ID_POWER_STATUS, mav.MAVLINK_MSG_ID_MEMINFO,
        mav.MAVLINK_MSG_ID_MISSION_CURRENT, mav.MAVLINK_MSG_ID_GPS_RAW_INT, mav.MAVLINK_MSG_ID_GPS_RTK,
        mav.MAVLINK_MSG_ID_GPS2_RAW, mav.MAVLINK_MSG_ID_GPS2_RTK, mav.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT,
        mav.MAVLINK_MSG_ID_FENCE_STATUS, mav.MAVLINK_MSG_ID_POSITION_TARGET_GLOBAL_INT,
        mav.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT),  # Sub only: a burst of NAMED_VALUE_FLOATs
    mav.MAV_DATA_STREAM_POSITION: (mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED),
    mav.MAV_DATA_STREAM_RAW_CONTROLLER: (),
    mav.MAV_DATA_STREAM_RC_CHANNELS: (
        mav.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW, mav.MAVLINK_MSG_ID_RC_CHANNELS,
        mav.MAVLINK_MSG_ID_RC_CHANNELS_RAW),  # RC_CHANNELS_RAW only on a MAVLink 1 link
    mav.MAV_DATA_STREAM_EXTRA1: (
        mav.MAVLINK_MSG_ID_ATTITUDE, mav.MAVLINK_MSG_ID_AHRS2, mav.MAVLINK_MSG_ID_PID_TUNING,
        mav.MAVLINK_MSG_ID_ESC_TELEMETRY_1_TO_4),
    mav.MAV_DATA_STREAM_EXTRA2: (mav.MAVLINK_MSG_ID_VFR_HUD,),
    mav.MAV_DATA_STREAM_EXTRA3: (
        mav.MAVLINK_MSG_ID_AHRS, mav.MAVLINK_MSG_ID_DISTANCE_SENSOR, mav.MAVLINK_MSG_ID_SYSTEM_TIME,
        mav.MAVLINK_MSG_ID_TERRAIN_REPORT, mav.MAVLINK_MSG_ID_TERRAIN_REQUEST, mav.MAVLINK_MSG_ID_BATTERY_STATUS,
        mav.MAVLINK_MSG_ID_GIMBAL_DEVICE_ATTITUDE_STATUS, mav.MAVLINK_MSG_ID_OPTICAL_FLOW,
        mav.MAVLINK_MSG_ID_MAG_CAL_REPORT, mav.MAVLINK_MSG_ID_MAG_CAL_PROGRESS,
        mav.MAVLINK_MSG_ID_EKF_STATUS_REPORT, mav.MAVLINK_MSG_ID_VIBRATION),
}
#: the PARAMS group (SRn_PARAMS): no MAV_DATA_STREAM id reaches it, so it is not in STREAM_GROUPS
#: (ArduPilot's table also lists AVAILABLE_MODES, which this pymavlink dialect lacks)
PARAMS_GROUP: tuple[int, ...] = (mav.MAVLINK_MSG_ID_PARAM_VALUE,)
#: the rate parameters' names (SRn_<name>, MAVn_<name> from 4.7) of each group
STREAM_PARAM_NAMES: dict[int, str] = {
    mav.MAV_DATA_STREAM_RAW_SENSORS: "RAW_SENS", mav.MAV_DATA_STREAM_EXTENDED_STATUS: "EXT_STAT",
    mav.MAV_DATA_STREAM_RC_CHANNELS: "RC_CHAN", mav.MAV_DATA_STREAM_RAW_CONTROLLER: "RAW_CTRL",
    mav.MAV_DATA_STREAM_POSITION: "POSITION", mav.MAV_DATA_STREAM_EXTRA1: "EXTRA1",
    mav.MAV_DATA_STREAM_EXTRA2: "EXTRA2", mav.MAV_DATA_STREAM_EXTRA3: "EXTRA3"}


def severity_of(mav_severity: int) -> str:
    """The station's event severity of a STATUSTEXT severity (MAV_SEVERITY_*)."""
    if mav_severity <= mav.MAV_SEVERITY_ERROR:
        return "critical"
    if mav_severity <= mav.MAV_SEVERITY_WARNING:
        return "warning"
    return "info"


def firmware_version(flight_sw_version: int) -> str:
    """AUTOPILOT_VERSION.flight_sw_version (major, minor, patch, type bytes) as text."""
    v = flight_sw_version
    kind = {0: "dev", 64: "alpha", 128: "beta", 192: "rc", 255: "official"}.get(v & 0xFF, str(v & 0xFF))
    return f"{(v >> 24) & 0xFF}.{(v >> 16) & 0xFF}.{(v >> 8) & 0xFF}-{kind}"


def encode_version(major: int, minor: int, patch: int, kind: int = 255) -> int:
    return (major << 24) | (minor << 16) | (patch << 8) | kind

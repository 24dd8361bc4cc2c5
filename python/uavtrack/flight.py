"""The flight-stack interface: what a companion computer sends to PX4 or ArduPilot, and the
timestamps it needs to do so honestly (docs/flight.md; docs/model.md section 12).

Set-point adapters (compiled core, no dependency):

- :func:`attitude_setpoint` turns the outer loop's command (thrust in N, ZYX Euler angles of
  the FRD body in NED) into the fields of MAVLink ``SET_ATTITUDE_TARGET``: a unit quaternion
  ``(w, x, y, z)`` and a normalised thrust ``clamp(u1 / (m_bar g) * hover_throttle, 0, 1)``;
- :func:`landing_target` turns the vision measurement (``SupervisedStep.rho_V``, the target
  relative to the UAV in the virtual frame) into the fields of ``LANDING_TARGET`` as PX4 reads
  them (``MAV_FRAME_LOCAL_NED``, target position, ``position_valid = 1``) or as ArduPilot does
  (``MAV_FRAME_BODY_FRD``, ``angle_x``, ``angle_y``, ``distance``).

Timestamps: :class:`ImuBuffer` pairs a camera frame with the attitude and gyro sample of its
exposure time (slerp between bracketing samples, linear on the rates) and reports the latency;
:class:`RangeBuffer` does the same for a downward rangefinder and turns its slant range into
the height above the ground plane; :class:`ClockOffset` maps a local clock onto the vehicle's.

The supervised step: :class:`SupervisedController` runs the measurement gates, the outer loop
and the target-loss logic on each camera frame, as flight software does in C++, and returns a
:class:`SupervisedStep`; a NaN feature or altimeter reading is gated, not an error.

Flight modes: :func:`decode_mode` names a vehicle's mode from its HEARTBEAT and says whether it
accepts attitude set-points from a companion (PX4 OFFBOARD, ArduPilot GUIDED_NOGPS / GUIDED).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from uavtrack import _core

attitude_setpoint = _core.attitude_setpoint
quaternion_from_euler = _core.quaternion_from_euler
euler_from_quaternion = _core.euler_from_quaternion
thrust_from_normalized = _core.thrust_from_normalized
landing_target = _core.landing_target
LandingTarget = _core.LandingTarget
ImuBuffer = _core.ImuBuffer
FramePairing = _core.FramePairing
SupervisedController = _core.SupervisedController
SupervisedStep = _core.SupervisedStep

# MAVLink constants (common.xml), so that this module needs no pymavlink.
MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_AUTOPILOT_INVALID = 8
MAV_AUTOPILOT_PX4 = 12
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MAV_MODE_FLAG_SAFETY_ARMED = 128
MAV_FRAME_LOCAL_NED = 1
MAV_FRAME_BODY_FRD = 12
MAV_SENSOR_ROTATION_PITCH_270 = 25
"""DISTANCE_SENSOR orientation of a downward-facing sensor."""
ATTITUDE_TARGET_TYPEMASK_BODY_RATES_IGNORE = 0b111
"""SET_ATTITUDE_TARGET type_mask: bits 0-2, ignore the body roll, pitch and yaw rates."""

PX4_MAIN_MODES = {1: "MANUAL", 2: "ALTCTL", 3: "POSCTL", 4: "AUTO", 5: "ACRO", 6: "OFFBOARD", 7: "STABILIZED"}
"""PX4 main modes (px4_custom_mode.h): custom_mode = main << 16 | sub << 24."""
PX4_OFFBOARD = 6
ARDUCOPTER_MODES = {
    0: "STABILIZE",
    2: "ALT_HOLD",
    3: "AUTO",
    4: "GUIDED",
    5: "LOITER",
    6: "RTL",
    9: "LAND",
    16: "POSHOLD",
    20: "GUIDED_NOGPS",
}
"""ArduCopter flight modes (custom_mode) a companion is likely to meet."""
ARDUCOPTER_ATTITUDE_MODES = (20, 4)
"""GUIDED_NOGPS and GUIDED: the ArduCopter modes that fly SET_ATTITUDE_TARGET."""


@dataclass(frozen=True)
class Frame:
    """One camera frame of target features.

    Attributes:
        exposure_time_s: mid-exposure time (s), on the vehicle clock (ATTITUDE.time_boot_ms / 1000)
            unless the companion is told the frames use a local clock.
        features_px: (N, 2) target features (u along X_b, n along Y_b, origin at the image corner,
            principal point (u0, n0)); NaN rows are features not found this frame.
        flow_px: (N, 2) their optic flow (px/s), same rows.
        arrival_time_s: when the frame reached the companion (s, same clock), or None.
    """

    exposure_time_s: float
    features_px: np.ndarray
    flow_px: np.ndarray
    arrival_time_s: float | None = None


@dataclass(frozen=True)
class ImageFrame:
    """One camera image, for a front end with ``process(image, t) -> (features_px, flow_px)``."""

    exposure_time_s: float
    image: Any
    arrival_time_s: float | None = None


class VehicleMode(NamedTuple):
    """A vehicle's flight mode as its HEARTBEAT says."""

    name: str
    armed: bool
    accepts_attitude: bool
    """the mode flies SET_ATTITUDE_TARGET from a companion (and the vehicle is armed)"""


def decode_mode(autopilot: int, base_mode: int, custom_mode: int) -> VehicleMode:
    """The mode of a HEARTBEAT (autopilot, base_mode, custom_mode fields). PX4: main mode in bits
    16-23 of custom_mode, OFFBOARD = 6. ArduCopter: custom_mode is the mode number, GUIDED_NOGPS =
    20, GUIDED = 4. Anything else (or custom modes off) never accepts attitude set-points."""
    armed = bool(base_mode & MAV_MODE_FLAG_SAFETY_ARMED)
    if not base_mode & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        return VehicleMode(f"BASE_MODE_{base_mode}", armed, False)
    if autopilot == MAV_AUTOPILOT_PX4:
        main = (custom_mode >> 16) & 0xFF
        return VehicleMode(
            PX4_MAIN_MODES.get(main, f"PX4_MAIN_{main}"), armed, armed and main == PX4_OFFBOARD
        )
    if autopilot == MAV_AUTOPILOT_ARDUPILOTMEGA:
        name = ARDUCOPTER_MODES.get(custom_mode, f"MODE_{custom_mode}")
        return VehicleMode(name, armed, armed and custom_mode in ARDUCOPTER_ATTITUDE_MODES)
    return VehicleMode(f"AUTOPILOT_{autopilot}_MODE_{custom_mode}", armed, False)


def px4_custom_mode(main: int, sub: int = 0) -> int:
    """custom_mode of a PX4 HEARTBEAT for a main mode and sub mode."""
    return (main & 0xFF) << 16 | (sub & 0xFF) << 24


class RangeBuffer:
    """The last readings of a downward rangefinder (DISTANCE_SENSOR), paired by time.

    ``height_at(t, rpy)`` returns the height above a flat ground of the reading nearest ``t``
    (within ``max_offset_s``): the slant range along the sensor axis (body z) times
    cos(roll) cos(pitch). NaN when no reading is near enough or the reading is out of the
    sensor's range (the supervisor then predicts the height).
    """

    def __init__(self, capacity: int = 64, max_offset_s: float = 0.02) -> None:
        if capacity < 1:
            raise ValueError(f"capacity must be >= 1, got {capacity}")
        if not math.isfinite(max_offset_s) or max_offset_s < 0:
            raise ValueError(f"max_offset_s must be finite and >= 0, got {max_offset_s}")
        self._samples: deque[tuple[float, float]] = deque(maxlen=capacity)
        self.max_offset_s = max_offset_s

    def push(self, t: float, distance_m: float) -> bool:
        """Store a reading (s, m; NaN for an invalid one). False if not newer than the last."""
        if self._samples and not t > self._samples[-1][0]:
            return False
        self._samples.append((float(t), float(distance_m)))
        return True

    def __len__(self) -> int:
        return len(self._samples)

    def height_at(self, t: float, rpy: Any) -> float:
        if not self._samples:
            return math.nan
        best = min(self._samples, key=lambda s: abs(s[0] - t))
        if abs(best[0] - t) > self.max_offset_s:
            return math.nan
        roll, pitch = float(rpy[0]), float(rpy[1])
        return best[1] * math.cos(roll) * math.cos(pitch)


class ClockOffset:
    """Maps a local clock onto the vehicle's: ``vehicle_t = local_t - offset``.

    Each vehicle message stamped ``t_vehicle`` and received at ``t_local`` bounds the offset
    from above (the transport delay is >= 0); the estimate is the smallest ``t_local -
    t_vehicle`` of the last ``window`` messages, so it follows a slow drift and is never
    biased by a late message.
    """

    def __init__(self, window: int = 200) -> None:
        self._diffs: deque[float] = deque(maxlen=window)

    def update(self, t_vehicle: float, t_local: float) -> None:
        self._diffs.append(t_local - t_vehicle)

    @property
    def valid(self) -> bool:
        return bool(self._diffs)

    @property
    def offset(self) -> float:
        return min(self._diffs) if self._diffs else math.nan

    def to_vehicle(self, t_local: float) -> float:
        return t_local - self.offset


__all__ = [
    "ARDUCOPTER_ATTITUDE_MODES",
    "ARDUCOPTER_MODES",
    "ATTITUDE_TARGET_TYPEMASK_BODY_RATES_IGNORE",
    "MAV_AUTOPILOT_ARDUPILOTMEGA",
    "MAV_AUTOPILOT_INVALID",
    "MAV_AUTOPILOT_PX4",
    "MAV_FRAME_BODY_FRD",
    "MAV_FRAME_LOCAL_NED",
    "MAV_MODE_FLAG_CUSTOM_MODE_ENABLED",
    "MAV_MODE_FLAG_SAFETY_ARMED",
    "MAV_SENSOR_ROTATION_PITCH_270",
    "PX4_MAIN_MODES",
    "PX4_OFFBOARD",
    "ClockOffset",
    "Frame",
    "FramePairing",
    "ImageFrame",
    "ImuBuffer",
    "LandingTarget",
    "RangeBuffer",
    "SupervisedController",
    "SupervisedStep",
    "VehicleMode",
    "attitude_setpoint",
    "decode_mode",
    "euler_from_quaternion",
    "landing_target",
    "px4_custom_mode",
    "quaternion_from_euler",
    "thrust_from_normalized",
]

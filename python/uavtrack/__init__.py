"""uavtrack: vision-based control of a rotorcraft UAV tracking an uncooperative ground target.

Implements Zhang, Zhao and Zhou, "Robust Vision-Based Control of a Rotorcraft UAV for
Uncooperative Target Tracking", Sensors 2020, with the corrections of docs/model.md.
The numerics run in the compiled core (``uavtrack._core``); this package re-exports it.

Conventions: NED inertial frame, forward-right-down body frame, the camera frame equal to the
body frame, ZYX Euler angles ``rpy = (roll, pitch, yaw)`` in rad, SI units, pixels ``(u, n)``.
"""

from __future__ import annotations

from uavtrack import _core, analysis, presets
from uavtrack._args import friendly as _friendly
from uavtrack._core import (
    GRAVITY,
    MAX_FEATURES,
    STATUS_CODES,
    Camera,
    ImageMeasurement,
    Metrology,
    MetrologyParams,
    RankDeficientError,
    StatusError,
    VelocityEstimate,
    VelocityEstimatorParams,
    __version__,
    body_rates_from_euler_rates,
    estimate_relative_velocity,
    estimate_relative_velocity_from_image,
    euler_from_rotation,
    euler_rate_matrix,
    euler_rates,
    interaction_matrix,
    measure,
    measure_virtual,
    observe,
    pixel_velocity,
    project,
    reproject_to_virtual,
    reprojection_jacobians,
    rotation_from_euler,
    tilt_rotation,
    virtual_feature_velocities,
    wrap_angle,
    yaw_rotation,
)
from uavtrack.analysis import steady_state
from uavtrack.runner import simulate
from uavtrack.scenario import FIELDS, IRREGULAR, RECTANGLE, Scenario
from uavtrack.simulation import OUTPUTS, SimulationResult, Simulator, load, simulate_batch

# One-line errors (naming the argument) instead of pybind11's list of signatures.
for _name in (
    "body_rates_from_euler_rates",
    "estimate_relative_velocity",
    "estimate_relative_velocity_from_image",
    "euler_from_rotation",
    "euler_rate_matrix",
    "euler_rates",
    "interaction_matrix",
    "measure",
    "measure_virtual",
    "observe",
    "pixel_velocity",
    "project",
    "reproject_to_virtual",
    "reprojection_jacobians",
    "rotation_from_euler",
    "tilt_rotation",
    "virtual_feature_velocities",
    "wrap_angle",
    "yaw_rotation",
):
    globals()[_name] = _friendly(getattr(_core, _name))
del _name

from uavtrack.controller import AttitudeStep, Controller, OuterStep, PositionStep  # noqa: E402


class GainConditionWarning(UserWarning):
    """The gains violate some of the paper's conditions (26)-(27), (48)-(49): Theorems 1-2 do
    not cover them for the given uncertainty bounds."""


def check_gains(config: dict, bounds: dict | None = None, *, warn: bool = True) -> dict:
    """Check conditions (26)-(27), (48)-(49) of a scenario config (``Scenario.to_config()``)
    for its own uncertainty (mass mismatch, disturbance bounds) or the given ``bounds``.
    Returns ``{"conditions": [...], "all_satisfied", "bounds"}``; with ``warn``, issues a
    :class:`GainConditionWarning` naming the violated conditions."""
    import warnings

    report = _core.check_gains(config, {} if bounds is None else bounds)
    failed = [c["equation"] for c in report["conditions"] if not c["satisfied"]]
    if warn and failed:
        warnings.warn(
            f"the gains violate conditions {', '.join(failed)}: the paper's theorems do not cover them "
            "for these uncertainty bounds",
            GainConditionWarning,
            stacklevel=2,
        )
    return report


gains_from_convergence_rate = _core.gains_from_convergence_rate
lyapunov_value = _core.lyapunov_value

# The flight-stack interface (docs/flight.md): set-point adapters, timestamps, supervised step.
from uavtrack import flight  # noqa: E402
from uavtrack.flight import (  # noqa: E402
    FramePairing,
    ImuBuffer,
    LandingTarget,
    SupervisedController,
    SupervisedStep,
    attitude_setpoint,
    euler_from_quaternion,
    landing_target,
    quaternion_from_euler,
    thrust_from_normalized,
)

__all__ = [
    "FIELDS",
    "GRAVITY",
    "IRREGULAR",
    "MAX_FEATURES",
    "OUTPUTS",
    "RECTANGLE",
    "STATUS_CODES",
    "AttitudeStep",
    "Camera",
    "Controller",
    "GainConditionWarning",
    "ImageMeasurement",
    "Metrology",
    "MetrologyParams",
    "OuterStep",
    "PositionStep",
    "RankDeficientError",
    "Scenario",
    "SimulationResult",
    "Simulator",
    "StatusError",
    "VelocityEstimate",
    "VelocityEstimatorParams",
    "__version__",
    "analysis",
    "body_rates_from_euler_rates",
    "check_gains",
    "estimate_relative_velocity",
    "estimate_relative_velocity_from_image",
    "euler_from_rotation",
    "euler_rate_matrix",
    "euler_rates",
    "gains_from_convergence_rate",
    "interaction_matrix",
    "load",
    "lyapunov_value",
    "measure",
    "measure_virtual",
    "observe",
    "pixel_velocity",
    "presets",
    "project",
    "reproject_to_virtual",
    "reprojection_jacobians",
    "rotation_from_euler",
    "simulate",
    "simulate_batch",
    "steady_state",
    "tilt_rotation",
    "virtual_feature_velocities",
    "wrap_angle",
    "yaw_rotation",
]
__all__ += [  # the flight-stack interface
    "FramePairing",
    "ImuBuffer",
    "LandingTarget",
    "SupervisedController",
    "SupervisedStep",
    "attitude_setpoint",
    "euler_from_quaternion",
    "flight",
    "landing_target",
    "quaternion_from_euler",
    "thrust_from_normalized",
]

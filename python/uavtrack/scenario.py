"""Scenario: the complete, flat description of one closed-loop run.

A scenario is plain data: a frozen dataclass whose defaults are the paper's Scenario 1
(SPEC section 7) with the gain-switching PD controller. Presets (``uavtrack.presets``) are
functions returning scenarios; any field can be overridden by keyword
(``dataclasses.replace`` or the preset's keyword arguments). Units are SI and in the names.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uavtrack import _core

Vector3 = tuple[float, float, float]

RECTANGLE: tuple[Vector3, ...] = (
    (0.2, 0.25, 0.0),
    (-0.2, 0.25, 0.0),
    (-0.2, -0.25, 0.0),
    (0.2, -0.25, 0.0),
)
"""The paper's rectangular target (SPEC section 7), corners in metres (NED, on z = 0)."""

IRREGULAR: tuple[Vector3, ...] = (
    (0.25, -0.05, 0.0),
    (0.10, 0.20, 0.0),
    (-0.20, 0.15, 0.0),
    (-0.25, -0.10, 0.0),
    (-0.10, -0.20, 0.0),
    (0.15, -0.15, 0.0),
)
"""The paper's irregular six-point target (Fig. 11), metres."""

CONTROLLERS = ("gs-pd", "pd")
ROBUST_LOOPS = ("both", "position", "attitude")

PAPER_PIXEL_STD_PX = 0.5**0.5
"""Paper section 5.2: pixel noise variance 0.5 px^2."""
PAPER_FLOW_STD_PX_S = 0.5**0.5
"""Paper section 5.2: optic-flow noise variance 0.5 (px/s)^2."""
PAPER_GYRO_STD_RAD_S = 1e-2
"""Paper section 5.2: gyro noise variance 1e-4 (rad/s)^2."""


@dataclass(frozen=True)
class Scenario:
    """One closed-loop run. Defaults: paper Scenario 1 (hover), GS-PD, noise-free.

    Controller selection: ``controller`` is ``"gs-pd"`` (gain-switching PD) or ``"pd"``
    (traditional PD: no robust term); for GS-PD, ``robust_loops`` says which loops carry the
    robust term (``"both"``, the paper's, ``"position"`` or ``"attitude"``) and ``switching``
    the switching function (``"vector"``, the paper's (22), or ``"axis"``).
    """

    name: str = "hover"
    controller: str = "gs-pd"
    robust_loops: str = "both"
    switching: str = "vector"
    # timing
    duration_s: float = 20.0
    plant_rate_hz: float = 1000.0
    attitude_rate_hz: float = 1000.0
    camera_rate_hz: float = 100.0
    record_rate_hz: float = 100.0
    # initial state (NED, rad)
    initial_position: Vector3 = (1.0, 0.8, -4.0)
    initial_velocity: Vector3 = (0.0, 0.0, 0.0)
    initial_attitude: Vector3 = (0.0, 0.0, 0.2)
    initial_body_rates: Vector3 = (0.0, 0.0, 0.0)
    # true vehicle (SPEC section 9 item 5: m = 2.245 kg reproduces Table 2's PD offset)
    mass_kg: float = 2.245
    inertia_kgm2: Vector3 = (0.0096, 0.0098, 0.016)
    # disturbance: "paper" (sinusoids of section 5), "constant" or "none"
    disturbance: str = "paper"
    disturbance_force_scale: float = 1.0
    disturbance_torque_scale: float = 1.0
    disturbance_force_N: Vector3 = (0.0, 0.0, 0.0)
    disturbance_torque_Nm: Vector3 = (0.0, 0.0, 0.0)
    # actuator: "ideal" (paper) or "rotors" (eq. 4 with mixer, saturation, motor lag)
    actuator: str = "ideal"
    rotor_thrust_coeff: float = 1.0e-5
    rotor_drag_coeff: float = 1.6e-7
    rotor_arm_length_m: float = 0.25
    rotor_max_speed_rad_s: float = 1200.0
    rotor_time_constant_s: float = 0.02
    # camera
    focal_px: float = 213.0
    width_px: float = 160.0
    height_px: float = 120.0
    u0_px: float = 80.0
    n0_px: float = 60.0
    enforce_fov: bool = False
    # metrology and estimator
    r_opt_px: float = 40.0
    sigma: float = 1.0
    height_mode: str = "circle"
    height_setpoint_m: float = 2.0
    collinearity_tol: float = 1e-6
    rank_tol: float = 1e-9
    # position loop (Table 1)
    k_P: float = 1.0
    k_D: float = 1.44
    epsilon: float = 0.1
    k_eps: float = 0.3
    K_P: Vector3 = (1.2, 1.2, 1.3)
    K_D: Vector3 = (1.5, 1.5, 1.6)
    K_eps_N: Vector3 = (0.63, 0.63, 1.05)
    nominal_mass_kg: float = 2.1
    yaw_setpoint_rad: float = 0.2
    max_thrust_N: float = float("inf")
    max_tilt_rad: float = 1.4
    min_vertical_N: float = 0.1 * 2.1 * 9.81
    # attitude loop (Table 1)
    k_P_att: float = 8.0
    k_D_att: float = 4.0
    epsilon_att: float = 0.3
    k_eps_att: float = 1.0
    K_P_att: Vector3 = (10.0, 10.0, 10.0)
    K_D_att: Vector3 = (5.0, 5.0, 5.0)
    K_eps_att_Nm: Vector3 = (0.0081, 0.0081, 0.0142)
    nominal_inertia_kgm2: Vector3 = (0.0081, 0.0081, 0.0142)
    max_torque_Nm: float = float("inf")
    # target
    target_points: tuple[Vector3, ...] = RECTANGLE
    target_path: str = "static"
    target_speed_mps: float = 0.4
    target_radius_m: float = 2.0
    target_amplitude_m: float = 1.5
    target_angular_rate_rad_s: float = 0.2
    target_turn_time_s: float = 20.0
    target_velocity_mps: Vector3 = (0.0, 0.0, 0.0)
    escape_start_s: float = 5.0
    escape_accel_mps2: float = 1.0
    escape_time_s: float = 3.0
    escape_heading_rad: float = 0.0
    # supervisor: measurement gates and the behaviour when the target is lost (supervisor.hpp)
    loss_hold_time_s: float = 0.5
    loss_climb_rate_mps: float = 0.5
    loss_max_height_m: float = 15.0
    loss_climb_gain: float = 2.0
    loss_climb_gain_i: float = 2.0
    gate_margin_px: float = 20.0
    gate_max_flow_px_s: float = 2000.0
    gate_max_feature_jump_px: float = 20.0
    gate_max_height_rate_mps: float = 5.0
    climb_rate_filter_s: float = 0.1
    reacquire_all_features: bool = True
    reacquire_margin_px: float = 25.0
    # sensor faults (probabilities per camera frame; off by default)
    frame_drop_probability: float = 0.0
    camera_latency_s: float = 0.0
    feature_nan_probability: float = 0.0
    feature_outlier_probability: float = 0.0
    feature_outlier_px: float = 50.0
    altimeter_spike_probability: float = 0.0
    altimeter_spike_m: float = 3.0
    altimeter_dropout_probability: float = 0.0
    gyro_bias_rad_s: Vector3 = (0.0, 0.0, 0.0)
    # sensor noise (standard deviations) and the seed of every random draw
    pixel_std_px: float = 0.0
    flow_std_px_s: float = 0.0
    gyro_std_rad_s: float = 0.0
    attitude_std_rad: float = 0.0
    altimeter_std_m: float = 0.0
    seed: int = 0
    # free-form provenance
    notes: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name == "target_points":
                object.__setattr__(self, f.name, _as_points(value))
            elif isinstance(f.default, tuple) and not isinstance(value, str):
                object.__setattr__(self, f.name, _as_vector(value, f.name))
        if self.controller not in CONTROLLERS:
            raise ValueError(
                f"controller must be one of {', '.join(map(repr, CONTROLLERS))}, got {self.controller!r}"
            )
        if self.robust_loops not in ROBUST_LOOPS:
            raise ValueError(
                f"robust_loops must be one of {', '.join(map(repr, ROBUST_LOOPS))}, got {self.robust_loops!r}"
            )
        _core.validate_config(self.to_config())

    def to_config(self) -> dict[str, Any]:
        """The flat dict the compiled core takes (every physical field, plus the loop flags)."""
        config = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        for key in ("name", "controller", "robust_loops", "notes"):
            del config[key]
        gs = self.controller == "gs-pd"
        config["robust_position"] = gs and self.robust_loops in ("both", "position")
        config["robust_attitude"] = gs and self.robust_loops in ("both", "attitude")
        return config

    def replace(self, **changes: Any) -> Scenario:
        """A copy with some fields changed (validated)."""
        unknown = set(changes) - {f.name for f in dataclasses.fields(self)}
        if unknown:
            raise TypeError(f"unknown Scenario field(s): {', '.join(sorted(unknown))}")
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """All fields as JSON-friendly values."""
        return {f.name: _jsonable(getattr(self, f.name)) for f in dataclasses.fields(self)}


def _is_complex(value: Any) -> bool:
    try:
        return bool(np.iscomplexobj(value))
    except ValueError:  # ragged: the shape checks below report it
        return any(_is_complex(v) for v in value) if isinstance(value, (list, tuple)) else False


def _as_vector(value: Any, name: str) -> tuple[float, ...]:
    if _is_complex(value):
        raise TypeError(f"{name} must be real, got {value!r}")
    try:
        items = tuple(float(v) for v in value)
    except TypeError:
        raise TypeError(f"{name} must be a sequence of 3 numbers, got {value!r}") from None
    if len(items) != 3:
        raise ValueError(f"{name} must have 3 components, got {len(items)}: {value!r}")
    return items


def _as_points(value: Any) -> tuple[tuple[float, ...], ...]:
    if _is_complex(value):
        raise TypeError(f"target_points must be real, got {value!r}")
    try:
        points = tuple(tuple(float(c) for c in row) for row in value)
    except TypeError:
        raise TypeError(f"target_points must be an (N, 3) sequence of points, got {value!r}") from None
    if any(len(p) != 3 for p in points):
        raise ValueError(
            f"target_points must have shape (N, 3), got rows of lengths {[len(p) for p in points]}"
        )
    return points


def _jsonable(value: Any) -> Any:
    if isinstance(value, tuple):
        return [_jsonable(v) for v in value]
    return value

"""The columns of a campaign's table: per-run metrics, sampled parameters, derived bounds."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from uavtrack._core import check_gains
from uavtrack.analysis import (
    AXES,
    centroid_max_px,
    settling_time,
    steady_state,
    tracking_rms,
    velocity_estimate_rms,
)
from uavtrack.campaign.distributions import FIELD_KINDS, plain
from uavtrack.scenario import Scenario
from uavtrack.simulation import SimulationResult

METRICS: tuple[str, ...] = (
    "status",
    "duration_s",
    *(f"{axis}_{stat}" for axis in AXES for stat in ("mean", "amplitude", "accuracy")),
    "settling_time_s",
    "peak_tilt_rad",
    "min_height_m",
    "visible_fraction",
    "targets_lost",
    "final_horizontal_error_m",
    "velocity_estimate_rms_mps",
    "tracking_rms_m",
    "centroid_max_px",
)
"""Per-run metrics (columns of the table). ``{x,y,z}_{mean,amplitude,accuracy}`` are Table 2's
steady-state statistics (m; :func:`uavtrack.analysis.steady_state`), and with
``velocity_estimate_rms_mps``, ``tracking_rms_m`` and ``centroid_max_px`` NaN unless the run
completed (``status == "ok"``): a run that stopped early has no steady state.
``settling_time_s`` is NaN when the horizontal error never settles below 0.05 m;
``peak_tilt_rad`` (the largest angle between the body z axis and the vertical) and
``min_height_m`` (the lowest height above the target plane) cover the whole flight;
``visible_fraction`` is the fraction of the scheduled samples (the full duration at
``record_rate_hz``) in which every target feature was visible; ``targets_lost`` counts the
``target_lost`` events and ``final_horizontal_error_m`` is the true horizontal distance from
the target at the last sample; ``duration_s`` is the time flown."""

DERIVED: tuple[str, ...] = ("mass_mismatch", "disturbance_force_max_N", "disturbance_torque_max_Nm")
"""Columns computed from each run's scenario: the relative mass error (m - m_bar) / m_bar and
the largest disturbance force (N) and torque (N m) over time, whatever the disturbance kind
(the bounds of :func:`uavtrack.check_gains`)."""


def param_columns(sample: Mapping[str, Any]) -> dict[str, Any]:
    """``param.<field>`` columns of one run's sampled fields (vectors: ``param.<field>[i]``)."""
    out: dict[str, Any] = {}
    for name, value in sample.items():
        kind = FIELD_KINDS[name]
        if kind == "vector":
            for i, v in enumerate(value):
                out[f"param.{name}[{i}]"] = v
        elif kind == "points":
            out[f"param.{name}"] = json.dumps(plain(value))
        else:
            out[f"param.{name}"] = value
    return out


def derived_columns(scenario: Scenario) -> dict[str, float]:
    """The :data:`DERIVED` columns of one scenario."""
    bounds = check_gains(scenario.to_config())["bounds"]
    return {
        "mass_mismatch": (scenario.mass_kg - scenario.nominal_mass_kg) / scenario.nominal_mass_kg,
        "disturbance_force_max_N": float(bounds["max_force_N"]),
        "disturbance_torque_max_Nm": float(bounds["max_torque_Nm"]),
    }


def _steady_state_columns(result: SimulationResult, start_s: float | None) -> dict[str, float]:
    """Table 2's statistics per axis and the windowed RMS metrics; NaN unless the run
    completed and the window holds samples."""
    nan = float("nan")
    stats = None
    if result.ok:
        try:
            stats = steady_state(result, start_s)
        except ValueError:  # the window starts after the end of the run
            stats = None
    out: dict[str, float] = {}
    for axis in AXES:
        s = stats[axis] if stats else None
        out[f"{axis}_mean"] = s.mean if s else nan
        out[f"{axis}_amplitude"] = s.amplitude if s else nan
        out[f"{axis}_accuracy"] = s.accuracy if s else nan
    out["velocity_estimate_rms_mps"] = velocity_estimate_rms(result, start_s) if stats else nan
    out["tracking_rms_m"] = tracking_rms(result, start_s) if stats else nan
    out["centroid_max_px"] = centroid_max_px(result, start_s) if stats else nan
    return out


def _flight_columns(result: SimulationResult) -> dict[str, float]:
    """Settling time, peak tilt, minimum height and visible fraction over the whole flight."""
    nan = float("nan")
    recorded = len(result.t) > 0
    settle = settling_time(result) if recorded else None
    roll, pitch = result.attitude[:, 0], result.attitude[:, 1]
    tilt = np.arccos(np.clip(np.cos(roll) * np.cos(pitch), -1.0, 1.0))
    scenario = result.scenario
    scheduled = math.floor(scenario.duration_s * scenario.record_rate_hz + 1e-9) + 1
    visible = np.isfinite(result.features_px).all(axis=(1, 2))
    return {
        "settling_time_s": nan if settle is None else settle,
        "peak_tilt_rad": float(np.max(tilt)) if recorded else nan,
        "min_height_m": float(np.min(-result.position[:, 2])) if recorded else nan,
        "visible_fraction": float(np.count_nonzero(visible)) / scheduled,
        "targets_lost": sum(e["kind"] == "target_lost" for e in result.events),
        "final_horizontal_error_m": float(np.hypot(*result.rel_position_true[-1, :2])) if recorded else nan,
    }


def run_metrics(result: SimulationResult, start_s: float | None = None) -> dict[str, Any]:
    """The :data:`METRICS` of one run (steady-state window from ``start_s``; None: the second
    half of the run), in the order of :data:`METRICS`."""
    columns: dict[str, Any] = {"status": result.status, "duration_s": result.duration}
    columns.update(_steady_state_columns(result, start_s))
    columns.update(_flight_columns(result))
    return {name: columns[name] for name in METRICS}

"""Export of simulation results: NPZ round trip, flat CSV time series, JSON-ready dicts."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from uavtrack.simulation import SimulationResult

FORMAT_VERSION = 1

# field -> (unit, component names); features are expanded per feature index.
CSV_COLUMNS: dict[str, tuple[str, tuple[str, ...]]] = {
    "t": ("s", ("",)),
    "position": ("m", ("x", "y", "z")),
    "velocity": ("m/s", ("x", "y", "z")),
    "attitude": ("rad", ("roll", "pitch", "yaw")),
    "body_rates": ("rad/s", ("p", "q", "r")),
    "target_position": ("m", ("x", "y", "z")),
    "target_velocity": ("m/s", ("x", "y", "z")),
    "features_px": ("px", ("u", "n")),
    "virtual_features_px": ("px", ("u", "n")),
    "centroid_px": ("px", ("u", "n")),
    "radius_px": ("px", ("",)),
    "rel_position_est": ("m", ("x", "y", "z")),
    "rel_position_true": ("m", ("x", "y", "z")),
    "rel_velocity_est": ("m/s", ("x", "y", "z")),
    "rel_velocity_true": ("m/s", ("x", "y", "z")),
    "height_error": ("m", ("",)),
    "thrust": ("N", ("",)),
    "torque": ("N m", ("x", "y", "z")),
    "attitude_cmd": ("rad", ("roll", "pitch", "yaw")),
    "rotor_speeds": ("rad/s", ("1", "2", "3", "4")),
    "switching_outer": ("bool", ("",)),
    "switching_inner": ("bool", ("",)),
    "tracking_mode": ("0=tracking 1=hold 2=search", ("",)),
    "features_rejected": ("count", ("",)),
    "height_rejected": ("bool", ("",)),
    "frame_dropped": ("bool", ("",)),
}
"""Units and component names of every time-series field, in CSV column order."""


def save(result: SimulationResult, path: str | Path) -> Path:
    """Write ``result`` to a compressed NPZ file (every array, the scalars and the scenario)."""
    from uavtrack.simulation import ARRAY_FIELDS

    path = Path(path)
    arrays = {name: getattr(result, name) for name in ARRAY_FIELDS}
    meta = {
        "format_version": FORMAT_VERSION,
        "desired_height": result.desired_height,
        "status": result.status,
        "message": result.message,
        "scenario": result.scenario.to_dict(),
        "events": result.events,
    }
    with path.open("wb") as f:
        np.savez_compressed(f, **arrays, meta=np.array(json.dumps(meta)))
    return path


def load(path: str | Path) -> SimulationResult:
    """Read a result written by :func:`save` (or ``SimulationResult.save``)."""
    from uavtrack.scenario import Scenario
    from uavtrack.simulation import ARRAY_FIELDS, SimulationResult

    with np.load(Path(path), allow_pickle=False) as data:
        if "meta" not in data.files:
            raise ValueError(f"{path} is not a uavtrack result file (no 'meta' entry)")
        meta = json.loads(str(data["meta"]))
        if meta.get("format_version") != FORMAT_VERSION:
            raise ValueError(f"{path}: unsupported format_version {meta.get('format_version')!r}")
        missing = [name for name in ARRAY_FIELDS if name not in data.files]
        if missing:
            raise ValueError(f"{path}: missing fields {', '.join(missing)}")
        arrays = {name: data[name] for name in ARRAY_FIELDS}
    for a in arrays.values():
        a.setflags(write=False)
    return SimulationResult(
        **arrays,
        desired_height=float(meta["desired_height"]),
        status=str(meta["status"]),
        message=str(meta["message"]),
        events=list(meta["events"]),
        scenario=Scenario(**meta["scenario"]),
    )


def csv_header(result: SimulationResult) -> list[str]:
    """Column names "field_component [unit]" of :func:`to_csv`."""
    n = result.features_px.shape[1]
    names = []
    for field, (unit, components) in CSV_COLUMNS.items():
        prefixes = [f"{field}_{k}" for k in range(n)] if field.endswith("features_px") else [field]
        for prefix in prefixes:
            for c in components:
                names.append(f"{prefix}{'_' + c if c else ''} [{unit}]")
    return names


def to_csv(result: SimulationResult, path: str | Path) -> Path:
    """Write a flat time-series table: one row per sample, one column per component, with a
    header naming each column and its unit. NaN (features not visible) is written as ``nan``."""
    path = Path(path)
    T = len(result.t)
    columns = [np.asarray(getattr(result, field), dtype=float).reshape(T, -1) for field in CSV_COLUMNS]
    table = np.hstack(columns)
    header = csv_header(result)
    assert table.shape[1] == len(header)
    np.savetxt(path, table, delimiter=",", header=",".join(header), comments="", fmt="%.17g")
    return path


def to_dict(result: SimulationResult) -> dict[str, Any]:
    """Plain Python types (lists, floats, str), ready for ``json.dumps``. Non-finite numbers
    (NaN for invisible features) become None so that the JSON is strict."""
    from uavtrack.simulation import ARRAY_FIELDS

    def clean(x: Any) -> Any:
        if isinstance(x, float):
            return x if math.isfinite(x) else None
        if isinstance(x, list):
            return [clean(v) for v in x]
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        return x

    out: dict[str, Any] = {name: getattr(result, name).tolist() for name in ARRAY_FIELDS}
    out.update(
        events=result.events,
        desired_height=result.desired_height,
        status=result.status,
        message=result.message,
        scenario=result.scenario.to_dict(),
    )
    return clean(out)

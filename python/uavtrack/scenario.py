"""Scenario: the complete, flat description of one closed-loop run.

A scenario is plain data: a frozen dataclass whose defaults are the paper's Scenario 1
(docs/model.md §7) with the gain-switching PD controller. Presets (``uavtrack.presets``) are
functions returning scenarios; any field can be overridden by keyword
(``dataclasses.replace`` or the preset's keyword arguments). Units are SI and in the names.

The physical fields, their types, units, defaults and descriptions are not written here: they
come from the compiled core's scenario schema (``cpp/src/scenario_schema.cpp``), the one place
each parameter is defined (:data:`FIELDS`; the table in ``docs/scenario.md`` is generated from
it). This module adds only the controller selection (``controller``, ``robust_loops``), which
sets the core's ``robust_position`` / ``robust_attitude`` flags, and the provenance fields
``name`` and ``notes``.
"""

from __future__ import annotations

import dataclasses
import numbers
from dataclasses import field
from typing import Any, NamedTuple

import numpy as np

from uavtrack import _core

Vector3 = tuple[float, float, float]

RECTANGLE: tuple[Vector3, ...] = (
    (0.2, 0.25, 0.0),
    (-0.2, 0.25, 0.0),
    (-0.2, -0.25, 0.0),
    (0.2, -0.25, 0.0),
)
"""The paper's rectangular target (docs/model.md §7), corners in metres (NED, on z = 0)."""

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
CAMERA_MODELS = ("ideal", "rendered")
ROBUST_LOOPS = ("both", "position", "attitude")

PAPER_PIXEL_STD_PX = 0.5**0.5
"""Paper section 5.2: pixel noise variance 0.5 px^2."""
PAPER_FLOW_STD_PX_S = 0.5**0.5
"""Paper section 5.2: optic-flow noise variance 0.5 (px/s)^2."""
PAPER_GYRO_STD_RAD_S = 1e-2
"""Paper section 5.2: gyro noise variance 1e-4 (rad/s)^2."""


class FieldInfo(NamedTuple):
    """One scenario parameter as the core's schema defines it."""

    key: str
    type: str  # "float", "vec3", "bool", "choice", "points", "seed", "count"
    unit: str
    group: str
    description: str
    default: Any
    choices: tuple[str, ...]


FIELDS: dict[str, FieldInfo] = {row["key"]: FieldInfo(**row) for row in _core.scenario_schema()}
"""Every physical scenario parameter, from the compiled core's schema, in documentation order."""

_DERIVED = ("robust_position", "robust_attitude")  # set from controller / robust_loops
_SELECTION: tuple[tuple[str, Any, str], ...] = (
    ("name", "hover", "a label for the run (presets set it)"),
    ("controller", "gs-pd", "'gs-pd' (gain-switching PD) or 'pd' (traditional PD: no robust term)"),
    (
        "robust_loops",
        "both",
        "GS-PD only: which loops carry the robust term: 'both', 'position' or 'attitude'",
    ),
    (
        "camera_model",
        "ideal",
        "'ideal' (exact projections with the noise model, in the core) or 'rendered' (rendered frames "
        "through the marker-free front end, uavtrack.vision; needs the vision extra)",
    ),
)


def _python_type(info: FieldInfo) -> Any:
    return {
        "float": float,
        "vec3": tuple[float, float, float],
        "bool": bool,
        "choice": str,
        "points": tuple[tuple[float, float, float], ...],
        "seed": int,
        "count": int,
    }[info.type]


def _scenario_fields() -> list[tuple[str, Any, Any]]:
    out: list[tuple[str, Any, Any]] = [(key, str, field(default=default)) for key, default, _ in _SELECTION]
    for info in FIELDS.values():
        if info.key not in _DERIVED:
            out.append((info.key, _python_type(info), field(default=info.default)))
    out.append(("notes", str, field(default="", compare=False)))
    return out


def _docstring() -> str:
    lines = [
        "One closed-loop run. Defaults: paper Scenario 1 (hover), GS-PD, noise-free.",
        "",
        "Fields (from the core's scenario schema; units in brackets):",
    ]
    for key, _, doc in _SELECTION:
        lines.append(f"    {key}: {doc}.")
    for info in FIELDS.values():
        if info.key in _DERIVED:
            continue
        unit = f" [{info.unit}]" if info.unit else ""
        lines.append(f"    {info.key}{unit}: {info.description}.")
    lines.append("    notes: free-form provenance (not compared).")
    return "\n".join(lines)


class _ScenarioMethods:
    """Methods of :class:`Scenario` (its fields come from the schema)."""

    def __post_init__(self) -> None:
        for key, _, _ in _SELECTION:
            _require_str(getattr(self, key), key)
        _require_str(self.notes, "notes")
        for info in FIELDS.values():
            if info.key in _DERIVED:
                continue
            object.__setattr__(self, info.key, _coerce(info, getattr(self, info.key)))
        if self.controller not in CONTROLLERS:  # type: ignore[attr-defined]
            raise ValueError(
                f"controller must be one of {', '.join(map(repr, CONTROLLERS))}, got {self.controller!r}"  # type: ignore[attr-defined]
            )
        if self.camera_model not in CAMERA_MODELS:  # type: ignore[attr-defined]
            raise ValueError(
                f"camera_model must be one of {', '.join(map(repr, CAMERA_MODELS))}, got {self.camera_model!r}"  # type: ignore[attr-defined]
            )
        if self.robust_loops not in ROBUST_LOOPS:  # type: ignore[attr-defined]
            raise ValueError(
                f"robust_loops must be one of {', '.join(map(repr, ROBUST_LOOPS))}, got {self.robust_loops!r}"  # type: ignore[attr-defined]
            )
        _core.validate_config(self.to_config())

    def to_config(self) -> dict[str, Any]:
        """The flat dict the compiled core takes (every physical field, plus the loop flags)."""
        config = {key: getattr(self, key) for key in FIELDS if key not in _DERIVED}
        gs = self.controller == "gs-pd"  # type: ignore[attr-defined]
        config["robust_position"] = gs and self.robust_loops in ("both", "position")  # type: ignore[attr-defined]
        config["robust_attitude"] = gs and self.robust_loops in ("both", "attitude")  # type: ignore[attr-defined]
        return config

    def replace(self, **changes: Any) -> Scenario:
        """A copy with some fields changed (validated)."""
        unknown = set(changes) - {f.name for f in dataclasses.fields(self)}  # type: ignore[arg-type]
        if unknown:
            raise TypeError(f"unknown Scenario field(s): {', '.join(sorted(unknown))}")
        return dataclasses.replace(self, **changes)  # type: ignore[type-var]

    def to_dict(self) -> dict[str, Any]:
        """All fields as JSON-friendly values."""
        return {f.name: _jsonable(getattr(self, f.name)) for f in dataclasses.fields(self)}  # type: ignore[arg-type]

    def camera(self) -> _core.Camera:
        """The scenario's camera (intrinsics and field-of-view switch) as a uavtrack.Camera."""
        return _core.Camera(
            focal_px=self.focal_px,  # type: ignore[attr-defined]
            width_px=self.width_px,  # type: ignore[attr-defined]
            height_px=self.height_px,  # type: ignore[attr-defined]
            u0_px=self.u0_px,  # type: ignore[attr-defined]
            n0_px=self.n0_px,  # type: ignore[attr-defined]
            enforce_fov=self.enforce_fov,  # type: ignore[attr-defined]
        )

    def estimated_memory_bytes(self) -> float:
        """Bytes the recording of this run takes (every output): see ``record_memory_limit_mb``."""
        return float(_core.estimated_record_bytes(self.to_config()))


Scenario = dataclasses.make_dataclass("Scenario", _scenario_fields(), bases=(_ScenarioMethods,), frozen=True)
Scenario.__module__ = __name__
Scenario.__doc__ = _docstring()


def _require_str(value: Any, name: str) -> None:
    if not isinstance(value, str):
        raise TypeError(f"{name} must be a str, got {type(value).__name__} {value!r}")


def _is_real_number(value: Any) -> bool:
    return (
        isinstance(value, numbers.Real)
        and not isinstance(value, (bool, np.bool_))
        and not np.iscomplexobj(value)
    )


def _real(value: Any, name: str) -> float:
    if not _is_real_number(value):
        raise TypeError(f"{name} must be a real number, got {type(value).__name__} {value!r}")
    try:
        return float(value)
    except OverflowError:
        raise ValueError(f"{name} = {value!r} does not fit a double") from None


def _sequence(value: Any, name: str, what: str) -> list[Any]:
    if isinstance(value, (str, bytes, set, frozenset, dict)) or np.ma.isMaskedArray(value):
        raise TypeError(f"{name} must be {what}, got {type(value).__name__} {value!r}")
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in "iuf":
            raise TypeError(f"{name} must be {what} of real numbers, got an array of dtype {value.dtype}")
        return list(value)
    try:
        return list(value)
    except TypeError:
        raise TypeError(f"{name} must be {what}, got {type(value).__name__} {value!r}") from None


def _as_vector(value: Any, name: str) -> tuple[float, ...]:
    items = _sequence(value, name, "a sequence of 3 numbers")
    if len(items) != 3:
        raise ValueError(f"{name} must have 3 components, got {len(items)}: {value!r}")
    return tuple(_real(v, f"{name}[{i}]") for i, v in enumerate(items))


def _as_points(value: Any, name: str = "target_points") -> tuple[tuple[float, ...], ...]:
    rows = _sequence(value, name, "an (N, 3) sequence of points")
    points = []
    for i, row in enumerate(rows):
        items = _sequence(row, f"{name}[{i}]", "a point (x, y, z)")
        if len(items) != 3:
            raise ValueError(f"{name} must have shape (N, 3), got a row {i} of length {len(items)}")
        points.append(tuple(_real(v, f"{name}[{i}][{j}]") for j, v in enumerate(items)))
    return tuple(points)


def _coerce(info: FieldInfo, value: Any) -> Any:
    """The value of a schema field in its canonical Python type; TypeError naming the field."""
    if info.type == "float":
        return _real(value, info.key)
    if info.type == "vec3":
        return _as_vector(value, info.key)
    if info.type == "points":
        return _as_points(value, info.key)
    if info.type == "bool":
        if not isinstance(value, (bool, np.bool_)):
            raise TypeError(f"{info.key} must be a bool, got {type(value).__name__} {value!r}")
        return bool(value)
    if info.type == "choice":
        _require_str(value, info.key)
        return value
    # seed, count: integers (not bools, not floats)
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{info.key} must be an integer, got {type(value).__name__} {value!r}")
    return int(value)


def _jsonable(value: Any) -> Any:
    if isinstance(value, tuple):
        return [_jsonable(v) for v in value]
    return value


def markdown_table() -> str:
    """The reference of every scenario parameter and recorded output as markdown: the text of
    ``docs/scenario.md``, generated from the core's schema and output registry (a test keeps
    the committed file equal to it; regenerate with ``python -m uavtrack.scenario``)."""
    lines = [
        "# Scenario parameters and recorded outputs",
        "",
        "Generated from the compiled core's scenario schema (`cpp/src/scenario_schema.cpp`) and",
        "output registry (`cpp/src/recorder.cpp`) by `python -m uavtrack.scenario > docs/scenario.md`;",
        "do not edit by hand. Defaults are the paper's Scenario 1 with the GS-PD controller",
        "(docs/model.md §7). `robust_position` and `robust_attitude` are set by the Python",
        "`Scenario`'s `controller` and `robust_loops`.",
        "",
        "## Parameters",
        "",
        "| key | type | unit | default | description |",
        "| --- | --- | --- | --- | --- |",
    ]
    group = None
    for info in FIELDS.values():
        if info.group != group:
            group = info.group
            lines.append(f"| **{group}** | | | | |")
        kind = info.type + (f" ({', '.join(info.choices)})" if info.choices else "")
        default = _jsonable(info.default)
        lines.append(f"| `{info.key}` | {kind} | {info.unit} | `{default}` | {info.description} |")
    lines += [
        "",
        "## Recorded outputs",
        "",
        "T samples, N target features; width 0 means one (u, n) pair per feature.",
        "",
        "| name | shape | dtype | unit | frame | description |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for row in _core.output_schema():
        shape = (
            "(T, N, 2)" if row["width"] == 0 else ("(T,)" if row["width"] == 1 else f"(T, {row['width']})")
        )
        lines.append(
            f"| `{row['name']}` | {shape} | {row['dtype']} | {row['unit']} | {row['frame']} | {row['description']} |"
        )
    return "\n".join(lines) + "\n"


if __name__ == "__main__":  # pragma: no cover
    print(markdown_table(), end="")

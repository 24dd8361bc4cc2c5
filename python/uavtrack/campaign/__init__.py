"""Monte Carlo campaigns: one preset, many sampled scenarios, the controllers side by side.

A campaign is plain data, a TOML file or the equivalent :class:`Campaign`::

    name = "hover-demo"
    preset = "hover"                  # a key of uavtrack.presets.PRESETS
    controllers = ["pd", "gs-pd"]
    runs = 40
    seed = 2020                       # the master seed
    record_rate_hz = 20.0             # low: the summary needs little, memory stays small
    chunk_size = 10                   # runs per simulate_batch call / Dask task / chunk file

    [scenario]                        # fixed changes to the preset (plain Scenario fields)
    duration_s = 20.0

    [params]                          # sampled Scenario fields
    mass_kg = { uniform = [0.9, 1.1], relative = true }   # 0.9-1.1 times the base value
    disturbance_force_scale = { uniform = [0.0, 2.0] }
    initial_position = { uniform = [[0.0, 0.0, -4.5], [1.5, 2.0, -2.5]] }   # per component
    inertia_kgm2 = { normal = [1.0, 0.05], relative = true }   # a scalar: every component
    camera_rate_hz = { choice = [50, 100, 200] }
    disturbance = "paper"             # a bare value is a constant

Distributions (:func:`uniform`, :func:`normal`, :func:`choice`, :func:`constant`) draw from
``numpy.random.default_rng([seed, i])`` for run ``i``, field by field in the order of the
:class:`~uavtrack.Scenario` fields (so the order of the TOML keys does not matter), one draw
per component for vector fields. ``relative = true`` multiplies the base value (the preset
with the ``[scenario]`` changes) by the draw. Every controller of run ``i`` flies the same
sampled scenario with ``Scenario.seed = seed`` and noise stream ``i`` of
:func:`~uavtrack.simulate_batch`: the same sensor noise too. A run therefore replays alone
(:meth:`Campaign.scenarios`, ``streams=[i]``) and no result depends on how the runs are split
into chunks, threads or Dask workers.

:func:`run_campaign` runs the chunks locally (``simulate_batch`` on C++ threads) or as Dask
tasks on a ``dask.distributed`` cluster, writes each finished chunk to
``DIR/chunks/chunk-00012.parquet`` (so an interrupted campaign resumes where it stopped) and
returns the table of per-run metrics (:data:`METRICS`) beside the sampled parameters
(``param.<field>``, vectors as ``param.<field>[0]`` ...), one row per (run, controller).
Reports: :mod:`uavtrack.campaign_report`. Needs the ``campaign`` extra (pandas, pyarrow,
dask[distributed]); this module itself imports them only when it runs a campaign.
"""

from __future__ import annotations

import argparse
import dataclasses
import difflib
import json
import math
import os
import sys
import uuid
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

import numpy as np

from uavtrack import _core, presets
from uavtrack.analysis import (
    AXES,
    centroid_max_px,
    settling_time,
    steady_state,
    tracking_rms,
    velocity_estimate_rms,
)
from uavtrack.scenario import CONTROLLERS, Scenario
from uavtrack.simulation import SimulationResult, simulate_batch

if TYPE_CHECKING:
    import pandas as pd

DISTRIBUTIONS = ("uniform", "normal", "choice", "constant")
"""Names of the distributions (the keys of a TOML distribution table)."""

FORMATS = ("parquet", "csv")
"""Formats of the final table (``DIR/results.parquet``, ``DIR/results.csv``)."""

METRICS: tuple[str, ...] = (
    "status",
    "duration_s",
    *(f"{axis}_{stat}" for axis in AXES for stat in ("mean", "amplitude", "accuracy")),
    "settling_time_s",
    "peak_tilt_rad",
    "min_height_m",
    "visible_fraction",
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
``record_rate_hz``) in which every target feature was visible; ``duration_s`` is the time
flown."""

DERIVED: tuple[str, ...] = ("mass_mismatch", "disturbance_force_max_N", "disturbance_torque_max_Nm")
"""Columns computed from each run's scenario: the relative mass error (m - m_bar) / m_bar and
the largest disturbance force (N) and torque (N m) over time, whatever the disturbance kind
(the bounds of :func:`uavtrack.check_gains`)."""

_CAMPAIGN_ONLY = {
    "name": "the run names are the campaign's",
    "notes": "notes are not a physical parameter",
    "controller": "list the controllers in the top-level key 'controllers'",
    "seed": "the noise seed is the top-level master 'seed'",
    "record_rate_hz": "set the top-level key 'record_rate_hz'",
}
_TOP_LEVEL = (
    "name",
    "preset",
    "controllers",
    "runs",
    "seed",
    "record_rate_hz",
    "chunk_size",
    "window_start_s",
    "formats",
    "scenario",
    "params",
)


class CampaignError(ValueError):
    """An invalid campaign description; the message names the offending key."""


# --- distributions -------------------------------------------------------------------------


@dataclass(frozen=True)
class Distribution:
    """A distribution over one Scenario field: ``kind`` is one of :data:`DISTRIBUTIONS`.

    ``args`` holds (low, high) for ``uniform``, (mean, std) for ``normal``, (values,) for
    ``choice`` and (value,) for ``constant``. For a vector field each number may be a scalar
    (every component) or 3 numbers (per component); the components are drawn independently.
    With ``relative``, the sample is the base value times the draw (numeric fields only).
    """

    kind: str
    args: tuple[Any, ...]
    relative: bool = False

    def to_spec(self) -> Any:
        """The TOML form: ``{"uniform": [low, high], "relative": true}``, ... (a bare value
        for a non-relative constant)."""
        if self.kind == "constant" and not self.relative:
            return _plain(self.args[0])
        value = _plain(self.args[0] if self.kind in ("choice", "constant") else list(self.args))
        spec: dict[str, Any] = {self.kind: value}
        if self.relative:
            spec["relative"] = True
        return spec

    def __str__(self) -> str:
        text = f"{self.kind}({', '.join(repr(_plain(a)) for a in self.args)})"
        return text + " x base value" if self.relative else text

    @classmethod
    def from_spec(cls, spec: Any, key: str = "value") -> Distribution:
        """Parse the TOML form (see :meth:`to_spec`); ``key`` names it in error messages."""
        if isinstance(spec, Distribution):
            return spec
        if not isinstance(spec, Mapping):
            return cls("constant", (spec,))
        kinds = [k for k in spec if k in DISTRIBUTIONS]
        extra = [k for k in spec if k not in DISTRIBUTIONS and k != "relative"]
        if extra:
            raise CampaignError(
                f"{key}: unknown distribution key {extra[0]!r}{_suggest(extra[0], (*DISTRIBUTIONS, 'relative'))}; "
                f"a distribution is one of {', '.join(DISTRIBUTIONS)} (plus 'relative')"
            )
        if len(kinds) != 1:
            raise CampaignError(
                f"{key}: a distribution needs exactly one of {', '.join(DISTRIBUTIONS)}, got {dict(spec)!r}"
            )
        kind = kinds[0]
        relative = spec.get("relative", False)
        if not isinstance(relative, bool):
            raise CampaignError(f"{key}: relative must be true or false, got {relative!r}")
        value = spec[kind]
        if kind in ("uniform", "normal"):
            if not isinstance(value, (list, tuple)) or len(value) != 2:
                names = "[low, high]" if kind == "uniform" else "[mean, std]"
                raise CampaignError(f"{key}: {kind} takes {names}, got {value!r}")
            return cls(kind, tuple(value), relative)
        return cls(kind, (value,), relative)


def uniform(low: Any, high: Any, relative: bool = False) -> Distribution:
    """Uniform on [low, high] (per component for vector fields)."""
    return Distribution("uniform", (low, high), relative)


def normal(mean: Any, std: Any, relative: bool = False) -> Distribution:
    """Gaussian with the given mean and standard deviation (per component for vectors)."""
    return Distribution("normal", (mean, std), relative)


def choice(values: Sequence[Any], relative: bool = False) -> Distribution:
    """One of ``values``, with equal probability (a whole value, also for vector fields)."""
    return Distribution("choice", (list(values),), relative)


def constant(value: Any, relative: bool = False) -> Distribution:
    """Always ``value`` (no random draw)."""
    return Distribution("constant", (value,), relative)


def _field_kinds() -> dict[str, str]:
    """Scenario field -> "float", "vector", "str", "bool", "points" or "int"."""
    kinds = {}
    for f in dataclasses.fields(Scenario):
        if f.name == "target_points":
            kinds[f.name] = "points"
        elif isinstance(f.default, tuple):
            kinds[f.name] = "vector"
        elif isinstance(f.default, bool):
            kinds[f.name] = "bool"
        elif isinstance(f.default, int):
            kinds[f.name] = "int"
        elif isinstance(f.default, float):
            kinds[f.name] = "float"
        else:
            kinds[f.name] = "str"
    return kinds


_KINDS = _field_kinds()


def _suggest(name: str, valid: Sequence[str]) -> str:
    close = difflib.get_close_matches(name, list(valid), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _plain(value: Any) -> Any:
    """Tuples and NumPy scalars as JSON/TOML-friendly lists and Python numbers."""
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, (bool, np.bool_))


def _number(x: Any, key: str, what: str) -> float:
    if not _is_number(x) or not math.isfinite(float(x)):
        raise CampaignError(f"{key}: {what} must be a finite number, got {x!r}")
    return float(x)


def _numeric(value: Any, kind: str, key: str, what: str) -> float | tuple[float, float, float]:
    """A float for a float field; a scalar or 3 floats for a vector field."""
    if kind == "vector" and isinstance(value, (list, tuple)):
        if len(value) != 3:
            raise CampaignError(f"{key}: {what} must be a number or 3 numbers, got {value!r}")
        return tuple(_number(v, key, what) for v in value)  # type: ignore[return-value]
    return _number(value, key, what)


def _typed_value(value: Any, kind: str, key: str) -> Any:
    """A constant or choice value, checked against the field's type."""
    if kind in ("float", "vector"):
        return _numeric(value, kind, key, "the value")
    if kind == "bool":
        if not isinstance(value, bool):
            raise CampaignError(f"{key}: the value must be true or false, got {value!r}")
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise CampaignError(f"{key}: the value must be a string, got {value!r}")
        return value
    try:  # points
        points = tuple(tuple(_number(c, key, "a point coordinate") for c in p) for p in value)
    except TypeError:
        raise CampaignError(f"{key}: the value must be a list of [x, y, z] points, got {value!r}") from None
    if not points or any(len(p) != 3 for p in points):
        raise CampaignError(f"{key}: the value must be a list of [x, y, z] points, got {value!r}")
    return points


def _bind(dist: Distribution, name: str, base: Any) -> Distribution:
    """Check ``dist`` against Scenario field ``name`` (base value ``base``); normalised args."""
    key = f"params.{name}"
    if dist.kind not in DISTRIBUTIONS:
        raise CampaignError(f"{key}: unknown distribution {dist.kind!r}; valid: {', '.join(DISTRIBUTIONS)}")
    kind = _KINDS[name]
    numeric = kind in ("float", "vector")
    if not numeric and dist.kind not in ("choice", "constant"):
        raise CampaignError(f"{key}: a {kind} field takes only choice or constant, got {dist.kind}")
    if dist.relative:
        if not numeric:
            raise CampaignError(f"{key}: relative applies to numeric fields only")
        if not np.any(np.asarray(base, dtype=float)):
            raise CampaignError(
                f"{key}: relative multiplies the base value, which is {_plain(base)!r}: every sample "
                "would be 0; give absolute values"
            )
    if dist.kind in ("uniform", "normal"):
        if len(dist.args) != 2:
            raise CampaignError(f"{key}: {dist.kind} takes two arguments, got {len(dist.args)}")
        first, second = (_numeric(a, kind, key, f"{dist.kind} argument") for a in dist.args)
        lo, hi = np.broadcast_arrays(np.asarray(first), np.asarray(second))
        if dist.kind == "uniform" and np.any(lo > hi):
            raise CampaignError(
                f"{key}: uniform needs low <= high, got low {_plain(first)}, high {_plain(second)}"
            )
        if dist.kind == "normal" and np.any(hi < 0):
            raise CampaignError(f"{key}: normal needs std >= 0, got {_plain(second)}")
        return Distribution(dist.kind, (first, second), dist.relative)
    (value,) = dist.args
    if dist.kind == "choice":
        if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)) or not value:
            raise CampaignError(f"{key}: choice takes a non-empty list of values, got {value!r}")
        return Distribution("choice", (tuple(_typed_value(v, kind, key) for v in value),), dist.relative)
    return Distribution("constant", (_typed_value(value, kind, key),), dist.relative)


def _draw(dist: Distribution, rng: np.random.Generator, kind: str, base: Any) -> Any:
    """One sample of a bound distribution (see :func:`_bind`)."""
    shape = (3,) if kind == "vector" else None
    if dist.kind == "uniform":
        lo, hi = (np.broadcast_to(np.asarray(a, dtype=float), shape or ()) for a in dist.args)
        value: Any = rng.uniform(lo, hi, size=shape)
    elif dist.kind == "normal":
        mean, std = (np.broadcast_to(np.asarray(a, dtype=float), shape or ()) for a in dist.args)
        value = rng.normal(mean, std, size=shape)
    elif dist.kind == "choice":
        values = dist.args[0]
        value = values[int(rng.integers(len(values)))]
    else:
        value = dist.args[0]
    if kind == "vector":
        value = np.broadcast_to(np.asarray(value, dtype=float), (3,))
    if dist.relative:
        value = np.asarray(base, dtype=float) * value
    if kind == "vector":
        return tuple(float(v) for v in value)
    if kind == "float":
        return float(value)
    return value


# --- the campaign --------------------------------------------------------------------------


@dataclass(frozen=True)
class Campaign:
    """A Monte Carlo campaign (the Python form of the TOML file; see the module docstring).

    Attributes:
        name: label of the campaign (reports, file names).
        preset: the base scenario, a key of :data:`uavtrack.presets.PRESETS`.
        controllers: the controllers compared on every run (``"pd"``, ``"gs-pd"``).
        runs: number of sampled runs (each flown once per controller).
        seed: master seed: run ``i`` samples from ``default_rng([seed, i])`` and draws its
            sensor noise from (``seed``, stream ``i``).
        scenario: fixed changes to the preset, Scenario field -> value.
        params: sampled Scenario fields, field -> :class:`Distribution` (or its TOML form, or
            a bare value: a constant).
        record_rate_hz: recording rate of every run (Hz); low keeps memory small.
        chunk_size: runs per ``simulate_batch`` call, Dask task and chunk file.
        window_start_s: start of the steady-state window (s); None: half the duration.
        formats: formats of the final table, a subset of :data:`FORMATS`.
    Invalid values raise :class:`CampaignError` naming the key, before anything runs.
    """

    name: str = "campaign"
    preset: str = "hover"
    controllers: tuple[str, ...] = ("pd", "gs-pd")
    runs: int = 100
    seed: int = 0
    scenario: Mapping[str, Any] = field(default_factory=dict)
    params: Mapping[str, Any] = field(default_factory=dict)
    record_rate_hz: float = 20.0
    chunk_size: int = 25
    window_start_s: float | None = None
    formats: tuple[str, ...] = FORMATS

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise CampaignError(f"name must be a non-empty string, got {self.name!r}")
        if self.preset not in presets.PRESETS:
            raise CampaignError(
                f"preset: unknown preset {self.preset!r}{_suggest(str(self.preset), list(presets.PRESETS))}; "
                f"valid: {', '.join(presets.PRESETS)}"
            )
        controllers = (self.controllers,) if isinstance(self.controllers, str) else tuple(self.controllers)
        for c in controllers:
            if c not in CONTROLLERS:
                raise CampaignError(
                    f"controllers: unknown controller {c!r}{_suggest(str(c), CONTROLLERS)}; valid: {', '.join(CONTROLLERS)}"
                )
        if not controllers or len(set(controllers)) != len(controllers):
            raise CampaignError(
                f"controllers must be a non-empty list without repeats, got {list(controllers)}"
            )
        object.__setattr__(self, "controllers", controllers)
        for key in ("runs", "chunk_size"):
            value = getattr(self, key)
            if not isinstance(value, (int, np.integer)) or isinstance(value, bool) or value < 1:
                raise CampaignError(f"{key} must be a positive integer, got {value!r}")
            object.__setattr__(self, key, int(value))
        if not isinstance(self.seed, (int, np.integer)) or isinstance(self.seed, bool) or self.seed < 0:
            raise CampaignError(f"seed must be an integer >= 0, got {self.seed!r}")
        object.__setattr__(self, "seed", int(self.seed))
        rate = _number(self.record_rate_hz, "record_rate_hz", "record_rate_hz")
        if rate <= 0:
            raise CampaignError(f"record_rate_hz must be > 0, got {rate!r}")
        object.__setattr__(self, "record_rate_hz", rate)
        if self.window_start_s is not None:
            start = _number(self.window_start_s, "window_start_s", "window_start_s")
            if start < 0:
                raise CampaignError(f"window_start_s must be >= 0, got {start!r}")
            object.__setattr__(self, "window_start_s", start)
        formats = (self.formats,) if isinstance(self.formats, str) else tuple(self.formats)
        bad = [f for f in formats if f not in FORMATS]
        if bad or len(set(formats)) != len(formats):
            raise CampaignError(
                f"formats must be a list of distinct {', '.join(FORMATS)}, got {list(formats)}"
            )
        object.__setattr__(self, "formats", formats)
        object.__setattr__(self, "scenario", self._checked_fields(self.scenario, "scenario"))
        try:
            base = presets.get(self.preset, **self.scenario, record_rate_hz=self.record_rate_hz)
        except (ValueError, TypeError) as exc:
            raise CampaignError(f"scenario: {exc}") from None
        raw = self._checked_fields(self.params, "params")
        params = {}
        for name in _KINDS:  # Scenario field order: the order of the draws
            if name in raw:
                params[name] = _bind(
                    Distribution.from_spec(raw[name], f"params.{name}"), name, getattr(base, name)
                )
        object.__setattr__(self, "params", params)

    @staticmethod
    def _checked_fields(mapping: Any, table: str) -> dict[str, Any]:
        if not isinstance(mapping, Mapping):
            raise CampaignError(f"{table} must be a table of Scenario fields, got {mapping!r}")
        for name in mapping:
            if name in _CAMPAIGN_ONLY:
                raise CampaignError(f"{table}.{name}: not a campaign parameter ({_CAMPAIGN_ONLY[name]})")
            if name not in _KINDS:
                raise CampaignError(f"{table}.{name}: unknown Scenario field{_suggest(name, list(_KINDS))}")
        return dict(mapping)

    # construction and export

    @classmethod
    def from_dict(cls, config: Mapping[str, Any]) -> Campaign:
        """From the parsed TOML (unknown keys raise :class:`CampaignError`)."""
        if not isinstance(config, Mapping):
            raise CampaignError(f"a campaign is a table of keys, got {config!r}")
        for key in config:
            if key not in _TOP_LEVEL:
                raise CampaignError(
                    f"{key}: unknown campaign key{_suggest(key, _TOP_LEVEL)}; valid: {', '.join(_TOP_LEVEL)}"
                )
        return cls(**config)

    @classmethod
    def from_toml(cls, path: str | Path) -> Campaign:
        """Read a campaign file; its file name (without .toml) is the default ``name``."""
        if sys.version_info >= (3, 11):
            import tomllib
        else:  # pragma: no cover - Python < 3.11
            import tomli as tomllib
        path = Path(path)
        with path.open("rb") as f:
            try:
                config = tomllib.load(f)
            except tomllib.TOMLDecodeError as exc:
                raise CampaignError(f"{path}: invalid TOML: {exc}") from None
        config.setdefault("name", path.stem)
        return cls.from_dict(config)

    def to_dict(self) -> dict[str, Any]:
        """The TOML form (``Campaign.from_dict(c.to_dict()) == c``)."""
        out: dict[str, Any] = {
            "name": self.name,
            "preset": self.preset,
            "controllers": list(self.controllers),
            "runs": self.runs,
            "seed": self.seed,
            "record_rate_hz": self.record_rate_hz,
            "chunk_size": self.chunk_size,
            "formats": list(self.formats),
            "scenario": {k: _plain(v) for k, v in self.scenario.items()},
            "params": {k: d.to_spec() for k, d in self.params.items()},
        }
        if self.window_start_s is not None:
            out["window_start_s"] = self.window_start_s
        return out

    # sampling

    @property
    def base(self) -> Scenario:
        """The preset with the fixed ``scenario`` changes and ``record_rate_hz``."""
        return presets.get(self.preset, **self.scenario, record_rate_hz=self.record_rate_hz, seed=self.seed)

    @property
    def chunks(self) -> list[range]:
        """The run indices of each chunk."""
        return [range(i, min(i + self.chunk_size, self.runs)) for i in range(0, self.runs, self.chunk_size)]

    def sample(self, run: int, base: Scenario | None = None) -> dict[str, Any]:
        """The sampled fields of run ``run``: Scenario field -> value."""
        if not 0 <= run < self.runs:
            raise IndexError(f"run must be in [0, {self.runs}), got {run}")
        base = self.base if base is None else base
        rng = np.random.default_rng([self.seed, run])
        return {name: _draw(d, rng, _KINDS[name], getattr(base, name)) for name, d in self.params.items()}

    def scenarios(self, run: int, base: Scenario | None = None) -> list[Scenario]:
        """Run ``run`` once per controller (same sampled fields, same seed). Replay one alone
        with ``simulate_batch([s], streams=[run])``."""
        base = self.base if base is None else base
        sample = self.sample(run, base)
        try:
            return [base.replace(**sample, controller=c, name=f"{self.name}-{run}") for c in self.controllers]
        except (ValueError, TypeError) as exc:
            drawn = ", ".join(f"{k} = {_plain(v)}" for k, v in sample.items())
            raise CampaignError(f"run {run} ({drawn}): {exc}") from None

    def check(self) -> None:
        """Sample and validate every run (raises :class:`CampaignError` naming the run and the
        field); a campaign that passes cannot fail on its inputs once started."""
        base = self.base
        for run in range(self.runs):
            self.scenarios(run, base)


# --- one chunk -----------------------------------------------------------------------------


def param_columns(sample: Mapping[str, Any]) -> dict[str, Any]:
    """``param.<field>`` columns of one run's sampled fields (vectors: ``param.<field>[i]``)."""
    out: dict[str, Any] = {}
    for name, value in sample.items():
        kind = _KINDS[name]
        if kind == "vector":
            for i, v in enumerate(value):
                out[f"param.{name}[{i}]"] = v
        elif kind == "points":
            out[f"param.{name}"] = json.dumps(_plain(value))
        else:
            out[f"param.{name}"] = value
    return out


def derived_columns(scenario: Scenario) -> dict[str, float]:
    """The :data:`DERIVED` columns of one scenario."""
    bounds = _core.check_gains(scenario.to_config())["bounds"]
    return {
        "mass_mismatch": (scenario.mass_kg - scenario.nominal_mass_kg) / scenario.nominal_mass_kg,
        "disturbance_force_max_N": float(bounds["max_force_N"]),
        "disturbance_torque_max_Nm": float(bounds["max_torque_Nm"]),
    }


def run_metrics(result: SimulationResult, start_s: float | None = None) -> dict[str, Any]:
    """The :data:`METRICS` of one run (steady-state window from ``start_s``; None: the second
    half of the run)."""
    nan = float("nan")
    out: dict[str, Any] = {"status": result.status, "duration_s": result.duration}
    stats = None
    if result.ok:
        try:
            stats = steady_state(result, start_s)
        except ValueError:  # the window starts after the end of the run
            stats = None
    for axis in AXES:
        s = stats[axis] if stats else None
        out[f"{axis}_mean"] = s.mean if s else nan
        out[f"{axis}_amplitude"] = s.amplitude if s else nan
        out[f"{axis}_accuracy"] = s.accuracy if s else nan
    settle = settling_time(result) if len(result.t) else None
    out["settling_time_s"] = nan if settle is None else settle
    roll, pitch = result.attitude[:, 0], result.attitude[:, 1]
    tilt = np.arccos(np.clip(np.cos(roll) * np.cos(pitch), -1.0, 1.0))
    out["peak_tilt_rad"] = float(np.max(tilt)) if len(tilt) else nan
    out["min_height_m"] = float(np.min(-result.position[:, 2])) if len(result.t) else nan
    scenario = result.scenario
    scheduled = math.floor(scenario.duration_s * scenario.record_rate_hz + 1e-9) + 1
    visible = np.isfinite(result.features_px).all(axis=(1, 2))
    out["visible_fraction"] = float(np.count_nonzero(visible)) / scheduled
    out["velocity_estimate_rms_mps"] = velocity_estimate_rms(result, start_s) if stats else nan
    out["tracking_rms_m"] = tracking_rms(result, start_s) if stats else nan
    out["centroid_max_px"] = centroid_max_px(result, start_s) if stats else nan
    return out


def run_chunk(campaign: Campaign, runs: Sequence[int], threads: int = 0) -> pd.DataFrame:
    """Fly ``runs`` (indices) with every controller in one ``simulate_batch`` call on
    ``threads`` C++ threads (0: every core); the table rows, sorted by (run, controller).
    This is the Dask task: it needs only the campaign and the indices."""
    import pandas as pd

    base = campaign.base
    runs = [int(r) for r in runs]
    scenarios: list[Scenario] = []
    streams: list[int] = []
    samples = {}
    for run in runs:
        samples[run] = campaign.sample(run, base)
        batch = campaign.scenarios(run, base)
        scenarios += batch
        streams += [run] * len(batch)
    results = simulate_batch(scenarios, threads=threads, streams=streams)
    rows = []
    for run, scenario, result in zip(streams, scenarios, results):
        row: dict[str, Any] = {"run": run, "controller": scenario.controller}
        row.update(param_columns(samples[run]))
        row.update(derived_columns(scenario))
        row.update(run_metrics(result, campaign.window_start_s))
        rows.append(row)
    table = pd.DataFrame(rows)
    table["run"] = table["run"].astype("int64")
    return _sorted(table)


def _sorted(table: pd.DataFrame) -> pd.DataFrame:
    return table.sort_values(["run", "controller"], kind="stable").reset_index(drop=True)


# --- the campaign run ----------------------------------------------------------------------

MANIFEST = "campaign.json"
"""File in the output directory recording the campaign (checked on resume)."""


def chunk_path(directory: str | Path, index: int) -> Path:
    """Where chunk ``index`` is stored: ``DIR/chunks/chunk-00012.parquet``."""
    return Path(directory) / "chunks" / f"chunk-{index:05d}.parquet"


def _write_atomic(table: pd.DataFrame, path: Path) -> None:
    tmp = path.with_name(path.name + ".tmp")
    table.to_parquet(tmp, index=False)
    os.replace(tmp, path)


def _prepare_directory(campaign: Campaign, out: Path, resume: bool) -> set[int]:
    """Create or check ``out``; the indices of the chunks already done."""
    manifest = out / MANIFEST
    chunks = out / "chunks"
    existing = sorted(chunks.glob("chunk-*.parquet")) if chunks.is_dir() else []
    if manifest.exists() or existing:
        if not resume:
            raise CampaignError(
                f"{out} already holds a campaign; resume it (--resume, resume=True) or choose another directory"
            )
        if not manifest.exists():
            raise CampaignError(f"{out}: chunk files without {MANIFEST}: cannot check what they belong to")
        stored = json.loads(manifest.read_text())
        wanted = json.loads(json.dumps(campaign.to_dict()))
        if stored != wanted:
            keys = sorted(k for k in set(stored) | set(wanted) if stored.get(k) != wanted.get(k))
            raise CampaignError(
                f"{out} holds a different campaign (differs in: {', '.join(keys)}); "
                "resume with the same description or choose another directory"
            )
    chunks.mkdir(parents=True, exist_ok=True)
    if not manifest.exists():
        manifest.write_text(json.dumps(campaign.to_dict(), indent=2) + "\n")
    done = set()
    for path in existing:
        try:
            index = int(path.stem.split("-")[1])
        except (IndexError, ValueError):
            continue
        if index < len(campaign.chunks):
            done.add(index)
    return done


def _local(campaign: Campaign, todo: Sequence[int], threads: int) -> Iterator[tuple[int, pd.DataFrame]]:
    chunks = campaign.chunks
    for index in todo:
        yield index, run_chunk(campaign, chunks[index], threads)


def _dask(
    campaign: Campaign, todo: Sequence[int], threads: int, client: Any
) -> Iterator[tuple[int, pd.DataFrame]]:
    from distributed import as_completed

    chunks = campaign.chunks
    token = uuid.uuid4().hex[:12]
    futures = {
        client.submit(
            run_chunk, campaign, list(chunks[i]), threads, key=f"uavtrack-chunk-{i:05d}-{token}", pure=False
        ): i
        for i in todo
    }
    try:
        for future in as_completed(futures):
            yield futures[future], future.result()
    finally:
        client.cancel(list(futures))


def run_campaign(
    campaign: Campaign,
    out: str | Path | None = None,
    *,
    threads: int | None = None,
    client: Any = None,
    resume: bool = False,
    progress: bool = False,
    on_chunk: Callable[[int], None] | None = None,
) -> pd.DataFrame:
    """Run ``campaign``; the table of every (run, controller), sorted by (run, controller).

    Args:
        campaign: what to run (checked in full, every run sampled, before anything runs).
        out: directory for the chunk files (``chunks/chunk-00012.parquet``), the manifest
            (``campaign.json``) and the final table (``results.parquet`` / ``.csv``, as
            ``campaign.formats`` says); None: nothing is written (and nothing resumes).
        threads: C++ threads per ``simulate_batch`` call; None: every core locally, 1 per Dask
            task (a worker runs as many tasks at once as it has threads).
        client: a ``dask.distributed.Client`` or a scheduler address: the chunks become Dask
            tasks; None: run locally, chunk after chunk.
        resume: continue the campaign already in ``out`` (the same description), running only
            the chunks without a file; without it a non-empty ``out`` is an error.
        progress: show a tqdm progress bar (runs).
        on_chunk: called with the chunk index after each chunk is written.
    """
    try:
        import pandas as pd
    except ImportError:  # pragma: no cover - depends on the installation
        raise ImportError("campaigns need pandas and pyarrow: pip install 'uavtrack[campaign]'") from None
    from tqdm.auto import tqdm

    if not isinstance(campaign, Campaign):
        raise TypeError(f"campaign must be a uavtrack.campaign.Campaign, got {type(campaign).__name__}")
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int) or threads < 0):
        raise ValueError(f"threads must be an integer >= 0 (0: every core), got {threads!r}")
    if resume and out is None:
        raise ValueError("resume needs the output directory (out) of the interrupted campaign")
    campaign.check()
    chunks = campaign.chunks
    done: set[int] = set()
    if out is not None:
        out = Path(out)
        done = _prepare_directory(campaign, out, resume)
    todo = [i for i in range(len(chunks)) if i not in done]
    tables: dict[int, pd.DataFrame] = {}

    own_client = isinstance(client, str)
    if own_client:
        try:
            from distributed import Client
        except ImportError:  # pragma: no cover - depends on the installation
            raise ImportError(
                "a Dask scheduler needs dask.distributed: pip install 'uavtrack[campaign]'"
            ) from None
        client = Client(client)
    if client is None:
        produced = _local(campaign, todo, 0 if threads is None else threads)
    else:
        produced = _dask(campaign, todo, 1 if threads is None else threads, client)
    try:
        with tqdm(
            total=campaign.runs,
            initial=sum(len(chunks[i]) for i in done),
            unit="run",
            desc=campaign.name,
            disable=not progress,
        ) as bar:
            for index, table in produced:
                if out is not None:
                    _write_atomic(table, chunk_path(out, index))
                else:
                    tables[index] = table
                bar.update(len(chunks[index]))
                if on_chunk is not None:
                    on_chunk(index)
    finally:
        produced.close()  # now, not at garbage collection: cancels the Dask tasks left
        if own_client:
            client.close()

    if out is not None:
        tables = {i: pd.read_parquet(chunk_path(out, i)) for i in range(len(chunks))}
    table = _sorted(pd.concat([tables[i] for i in range(len(chunks))], ignore_index=True))
    if out is not None:
        if "parquet" in campaign.formats:
            table.to_parquet(out / "results.parquet", index=False)
        if "csv" in campaign.formats:
            table.to_csv(out / "results.csv", index=False)
    return table


# --- command line --------------------------------------------------------------------------


def add_cli_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``campaign`` subcommand to an argparse ``subparsers`` object; its handler is
    :func:`run_cli`."""
    p = subparsers.add_parser(
        "campaign",
        help="run a Monte Carlo campaign (controllers compared under sampled uncertainty) and its report",
        description="Run the campaign described in CONFIG.toml; write the per-run table, the figures "
        "and DIR/report.md to DIR.",
    )
    p.add_argument("config", metavar="CONFIG.toml", help="campaign description (see uavtrack.campaign)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="C++ threads per chunk (default: every core locally, 1 per Dask task)",
    )
    p.add_argument(
        "--scheduler", default=None, metavar="ADDRESS", help="run the chunks on this Dask scheduler"
    )
    p.add_argument("--resume", action="store_true", help="continue the interrupted campaign in DIR")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def run_cli(args: argparse.Namespace) -> int:
    """Handler of ``uavtrack campaign``: run, write the table and the report; 0 on success,
    2 on an invalid campaign."""
    try:
        campaign = Campaign.from_toml(args.config)
        if args.workers is not None and args.workers < 0:
            raise CampaignError(f"--workers must be >= 0, got {args.workers}")
        table = run_campaign(
            campaign,
            args.out,
            threads=args.workers,
            client=args.scheduler,
            resume=args.resume,
            progress=not args.no_progress,
        )
    except (CampaignError, OSError) as exc:
        print(f"uavtrack: error: {exc}", file=sys.stderr)
        return 2
    from uavtrack.campaign_report import headline, write_report

    written = write_report(table, args.out, campaign)
    print(headline(table))
    out = Path(args.out)
    for name in (f"results.{f}" for f in campaign.formats):
        print(f"wrote {out / name}")
    for path in written:
        print(f"wrote {path}")
    return 0

"""The distribution language of a campaign: what a ``[params]`` entry may say, and its draws.

A sampled Scenario field is one of :data:`DISTRIBUTIONS`: ``{ uniform = [low, high] }``,
``{ normal = [mean, std] }``, ``{ choice = [values] }``, ``{ constant = value }`` or a bare
value (a constant), optionally with ``relative = true`` (the draw multiplies the base value).
For a 3-vector field each number is a scalar (every component) or 3 numbers (per component),
and the components are drawn independently. :func:`bind` checks a distribution against the
field it samples, :func:`draw` takes one sample and :func:`extremes` gives the values at the
edges of its support (what :meth:`uavtrack.campaign.Campaign.check` validates).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from uavtrack.scenario import FIELDS, Scenario

DISTRIBUTIONS = ("uniform", "normal", "choice", "constant")
"""Names of the distributions (the keys of a TOML distribution table)."""

NORMAL_CHECK_STD = 6.0
"""A ``normal`` distribution is validated over mean +/- this many standard deviations (a draw
beyond it has a probability of 2e-9)."""


class CampaignError(ValueError):
    """An invalid campaign description; the message names the offending key."""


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
            return plain(self.args[0])
        value = plain(self.args[0] if self.kind in ("choice", "constant") else list(self.args))
        spec: dict[str, Any] = {self.kind: value}
        if self.relative:
            spec["relative"] = True
        return spec

    def __str__(self) -> str:
        text = f"{self.kind}({', '.join(repr(plain(a)) for a in self.args)})"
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
                f"{key}: unknown distribution key {extra[0]!r}{suggest(extra[0], (*DISTRIBUTIONS, 'relative'))}; "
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


# --- the Scenario fields a distribution may sample ------------------------------------------


_KIND_OF_SCHEMA_TYPE = {
    "float": "float",
    "vec3": "vector",
    "bool": "bool",
    "choice": "str",
    "points": "points",
    "seed": "int",
    "count": "int",
}


def _field_kinds() -> dict[str, str]:
    """Scenario field -> "float", "vector", "str", "bool", "points" or "int", from the core's
    scenario schema (uavtrack.scenario.FIELDS); the Python-only fields (name, controller,
    robust_loops, notes) are "str"."""
    return {
        f.name: _KIND_OF_SCHEMA_TYPE[FIELDS[f.name].type] if f.name in FIELDS else "str"
        for f in dataclasses.fields(Scenario)
    }


FIELD_KINDS: dict[str, str] = _field_kinds()
"""Scenario field -> its kind, in the order of the Scenario fields (the order of the draws)."""


def suggest(name: str, valid: Sequence[str]) -> str:
    """`` (did you mean 'x'?)`` for the closest of ``valid``, or nothing."""
    close = difflib.get_close_matches(name, list(valid), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def plain(value: Any) -> Any:
    """Tuples and NumPy scalars as JSON/TOML-friendly lists and Python numbers."""
    if isinstance(value, (list, tuple, np.ndarray)):
        return [plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def shown(value: Any) -> str:
    """A sampled value for a message: floats to 6 significant digits, vectors as [a, b, c]."""
    if isinstance(value, (list, tuple, np.ndarray)):
        return "[" + ", ".join(shown(v) for v in value) + "]"
    if isinstance(value, (float, np.floating)):
        return f"{float(value):.6g}"
    return str(value)


def is_number(x: Any) -> bool:
    """A real number that is not a bool."""
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, (bool, np.bool_))


def number(x: Any, key: str, what: str) -> float:
    """``x`` as a finite float, or a :class:`CampaignError` naming ``key``."""
    if not is_number(x) or not math.isfinite(float(x)):
        raise CampaignError(f"{key}: {what} must be a finite number, got {x!r}")
    return float(x)


def _numeric(value: Any, kind: str, key: str, what: str) -> float | tuple[float, float, float]:
    """A float for a float field; a scalar or 3 floats for a vector field."""
    if kind == "vector" and isinstance(value, (list, tuple)):
        if len(value) != 3:
            raise CampaignError(f"{key}: {what} must be a number or 3 numbers, got {value!r}")
        return tuple(number(v, key, what) for v in value)  # type: ignore[return-value]
    return number(value, key, what)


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
        points = tuple(tuple(number(c, key, "a point coordinate") for c in p) for p in value)
    except TypeError:
        raise CampaignError(f"{key}: the value must be a list of [x, y, z] points, got {value!r}") from None
    if not points or any(len(p) != 3 for p in points):
        raise CampaignError(f"{key}: the value must be a list of [x, y, z] points, got {value!r}")
    return points


def _check_relative(dist: Distribution, kind: str, key: str, base: Any) -> None:
    if not dist.relative:
        return
    if kind not in ("float", "vector"):
        raise CampaignError(f"{key}: relative applies to numeric fields only")
    if not np.any(np.asarray(base, dtype=float)):
        raise CampaignError(
            f"{key}: relative multiplies the base value, which is {plain(base)!r}: every sample "
            "would be 0; give absolute values"
        )


def _bind_continuous(dist: Distribution, kind: str, key: str) -> Distribution:
    if len(dist.args) != 2:
        raise CampaignError(f"{key}: {dist.kind} takes two arguments, got {len(dist.args)}")
    first, second = (_numeric(a, kind, key, f"{dist.kind} argument") for a in dist.args)
    lo, hi = np.broadcast_arrays(np.asarray(first), np.asarray(second))
    if dist.kind == "uniform" and np.any(lo > hi):
        raise CampaignError(f"{key}: uniform needs low <= high, got low {plain(first)}, high {plain(second)}")
    if dist.kind == "normal" and np.any(hi < 0):
        raise CampaignError(f"{key}: normal needs std >= 0, got {plain(second)}")
    return Distribution(dist.kind, (first, second), dist.relative)


def bind(dist: Distribution, name: str, base: Any) -> Distribution:
    """Check ``dist`` against Scenario field ``name`` (base value ``base``); normalised args."""
    key = f"params.{name}"
    if dist.kind not in DISTRIBUTIONS:
        raise CampaignError(f"{key}: unknown distribution {dist.kind!r}; valid: {', '.join(DISTRIBUTIONS)}")
    kind = FIELD_KINDS[name]
    if kind not in ("float", "vector") and dist.kind not in ("choice", "constant"):
        raise CampaignError(f"{key}: a {kind} field takes only choice or constant, got {dist.kind}")
    _check_relative(dist, kind, key, base)
    if dist.kind in ("uniform", "normal"):
        return _bind_continuous(dist, kind, key)
    (value,) = dist.args
    if dist.kind == "choice":
        if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)) or not value:
            raise CampaignError(f"{key}: choice takes a non-empty list of values, got {value!r}")
        return Distribution("choice", (tuple(_typed_value(v, kind, key) for v in value),), dist.relative)
    return Distribution("constant", (_typed_value(value, kind, key),), dist.relative)


# --- samples ---------------------------------------------------------------------------------


def _finish(value: Any, dist: Distribution, kind: str, base: Any) -> Any:
    """A raw draw as the field's value: broadcast to 3 components, times the base if relative."""
    if kind == "vector":
        value = np.broadcast_to(np.asarray(value, dtype=float), (3,))
    if dist.relative:
        value = np.asarray(base, dtype=float) * value
    if kind == "vector":
        return tuple(float(v) for v in value)
    if kind == "float":
        return float(value)
    return value


def _pair(dist: Distribution, kind: str) -> tuple[np.ndarray, np.ndarray]:
    shape = (3,) if kind == "vector" else ()
    first, second = (np.broadcast_to(np.asarray(a, dtype=float), shape) for a in dist.args)
    return first, second


def draw(dist: Distribution, rng: np.random.Generator, kind: str, base: Any) -> Any:
    """One sample of a bound distribution (see :func:`bind`)."""
    size = (3,) if kind == "vector" else None
    if dist.kind == "uniform":
        lo, hi = _pair(dist, kind)
        value: Any = rng.uniform(lo, hi, size=size)
    elif dist.kind == "normal":
        mean, std = _pair(dist, kind)
        value = rng.normal(mean, std, size=size)
    elif dist.kind == "choice":
        values = dist.args[0]
        value = values[int(rng.integers(len(values)))]
    else:
        value = dist.args[0]
    return _finish(value, dist, kind, base)


def extremes(dist: Distribution, kind: str, base: Any) -> list[tuple[str, Any]]:
    """The values at the edges of a bound distribution's support, each with a label: low and
    high of ``uniform`` (every component at once), mean -/+ :data:`NORMAL_CHECK_STD` std of
    ``normal``, every value of ``choice``, the value of ``constant``."""
    if dist.kind == "uniform":
        lo, hi = _pair(dist, kind)
        raw = [("low", lo), ("high", hi)]
    elif dist.kind == "normal":
        mean, std = _pair(dist, kind)
        k = NORMAL_CHECK_STD
        raw = [(f"mean - {k:g} std", mean - k * std), (f"mean + {k:g} std", mean + k * std)]
    elif dist.kind == "choice":
        raw = [(f"choice {i}", v) for i, v in enumerate(dist.args[0])]
    else:
        raw = [("constant", dist.args[0])]
    return [(label, _finish(value, dist, kind, base)) for label, value in raw]

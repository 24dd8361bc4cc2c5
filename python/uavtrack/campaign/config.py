"""A campaign's description: :class:`Campaign`, its TOML file, its samples and its check.

The TOML form and the Python form are the same data (:meth:`Campaign.from_toml`,
:meth:`Campaign.from_dict`, :meth:`Campaign.to_dict`). Every value is checked when the
campaign is made (a :class:`CampaignError` naming the key); :meth:`Campaign.check` then
validates what the runs will fly, in bounded time whatever ``runs`` is.
"""

from __future__ import annotations

import hashlib
import json
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from uavtrack import presets
from uavtrack.campaign.distributions import (
    FIELD_KINDS,
    CampaignError,
    Distribution,
    bind,
    draw,
    extremes,
    number,
    plain,
    shown,
    suggest,
)
from uavtrack.scenario import CONTROLLERS, Scenario

FORMATS = ("parquet", "csv")
"""Formats of the final table (``DIR/results.parquet``, ``DIR/results.csv``)."""

MAX_RUNS = 1_000_000
"""Most runs one campaign may have (a million: about 12 h for the 60 s hover on two cores).
Larger studies are several campaigns with different seeds."""

MAX_CHUNKS = 10_000
"""Most chunks (``ceil(runs / chunk_size)``) one campaign may have: the manifest lists each and
is rewritten after each (about 12 ms at 10 000 entries)."""

CHECK_RUNS = 1000
""":meth:`Campaign.check` samples and validates the first this many runs in full."""

MAX_FILE_BYTES = 1 << 20
"""Largest campaign file read (1 MiB); a campaign file is a few lines."""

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
    "require",
    "scenario",
    "params",
)


def _positive_int(value: Any, key: str) -> int:
    if not isinstance(value, (int, np.integer)) or isinstance(value, bool) or value < 1:
        raise CampaignError(f"{key} must be a positive integer, got {value!r}")
    return int(value)


def _checked_fields(mapping: Any, table: str) -> dict[str, Any]:
    if not isinstance(mapping, Mapping):
        raise CampaignError(f"{table} must be a table of Scenario fields, got {mapping!r}")
    for name in mapping:
        if name in _CAMPAIGN_ONLY:
            raise CampaignError(f"{table}.{name}: not a campaign parameter ({_CAMPAIGN_ONLY[name]})")
        if name not in FIELD_KINDS:
            raise CampaignError(f"{table}.{name}: unknown Scenario field{suggest(name, list(FIELD_KINDS))}")
    return dict(mapping)


def _read_toml(path: Path) -> dict[str, Any]:
    """The parsed campaign file; :class:`CampaignError` naming the file for anything that is
    not a small UTF-8 TOML file (``OSError`` if it cannot be read at all)."""
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover - Python < 3.11
        import tomli as tomllib
    with path.open("rb") as f:
        data = f.read(MAX_FILE_BYTES + 1)
    if len(data) > MAX_FILE_BYTES:
        raise CampaignError(f"{path}: larger than {MAX_FILE_BYTES >> 20} MiB, not a campaign file")
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise CampaignError(f"{path}: UTF-16 text; save the campaign file as UTF-8")
    if b"\0" in data:
        raise CampaignError(f"{path}: a binary file (it holds NUL bytes), not a TOML campaign file")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise CampaignError(
            f"{path}: not UTF-8 text (byte {exc.start} is 0x{data[exc.start]:02x}); a campaign is a TOML file"
        ) from None
    try:
        return tomllib.loads(text.removeprefix("\ufeff"))
    except tomllib.TOMLDecodeError as exc:
        raise CampaignError(f"{path}: invalid TOML: {exc}") from None


def _target_in_view(base: Scenario, sample: Mapping[str, Any]) -> bool:
    """The whole target inside the image at t = 0 (the camera of the scenario, its field of
    view enforced, every point at least 10 px inside)."""
    from uavtrack import _core

    try:
        s = base.replace(**sample)
    except (ValueError, TypeError):
        return True  # an invalid draw is reported by the run itself, naming the field
    points = np.asarray(s.target_points)
    m = _core.observe(points, s.initial_position, s.initial_attitude, camera=s.camera())
    px = np.asarray(m.px)
    margin = 10.0
    return bool(
        np.isfinite(px).all()
        and (px[:, 0] >= margin).all()
        and (px[:, 0] <= s.width_px - margin).all()
        and (px[:, 1] >= margin).all()
        and (px[:, 1] <= s.height_px - margin).all()
    )


REQUIREMENTS: dict[str, Callable[[Scenario, Mapping[str, Any]], bool]] = {
    "target_in_view": _target_in_view,
}
"""Conditions a campaign may put on each run's draw (the ``require`` key)."""

MAX_REDRAWS = 1000
"""Draws tried per run before a campaign with ``require`` gives up on it."""


@dataclass(frozen=True)
class Campaign:
    """A Monte Carlo campaign (the Python form of the TOML file; see :mod:`uavtrack.campaign`).

    Attributes:
        name: label of the campaign (reports, file names).
        preset: the base scenario, a key of :data:`uavtrack.presets.PRESETS`.
        controllers: the controllers compared on every run (``"pd"``, ``"gs-pd"``).
        runs: number of sampled runs (each flown once per controller), 1 to :data:`MAX_RUNS`;
            required.
        seed: master seed: run ``i`` samples from ``default_rng([seed, i])`` and draws its
            sensor noise from (``seed``, stream ``i``).
        scenario: fixed changes to the preset, Scenario field -> value.
        params: sampled Scenario fields, field -> :class:`Distribution` (or its TOML form, or
            a bare value: a constant); at least one is required.
        record_rate_hz: recording rate of every run (Hz); low keeps memory small.
        chunk_size: runs per ``simulate_batch`` call, Dask task and chunk file (at most
            :data:`MAX_CHUNKS` chunks).
        window_start_s: start of the steady-state window (s); None: half the duration.
        formats: formats of the final table, a subset of :data:`FORMATS`.
        require: conditions every run's draw must meet, from :data:`REQUIREMENTS`; a draw that
            fails is drawn again from the same generator (at most :data:`MAX_REDRAWS` times),
            so the runs stay reproducible one by one.
    Invalid values raise :class:`CampaignError` naming the key, before anything runs.
    """

    name: str = "campaign"
    preset: str = "hover"
    controllers: tuple[str, ...] = ("pd", "gs-pd")
    runs: int | None = None
    seed: int = 0
    scenario: Mapping[str, Any] = field(default_factory=dict)
    params: Mapping[str, Any] = field(default_factory=dict)
    record_rate_hz: float = 20.0
    chunk_size: int = 25
    window_start_s: float | None = None
    formats: tuple[str, ...] = FORMATS
    require: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        self._check_complete()
        self._check_identity()
        self._check_counts()
        self._check_recording()
        object.__setattr__(self, "scenario", _checked_fields(self.scenario, "scenario"))
        try:
            base = presets.get(self.preset, **self.scenario, record_rate_hz=self.record_rate_hz)
        except (ValueError, TypeError) as exc:
            raise CampaignError(f"scenario: {exc}") from None
        if (
            self.window_start_s is not None
            and self.window_start_s >= base.duration_s
            and "duration_s" not in self.params
        ):
            raise CampaignError(
                f"window_start_s = {self.window_start_s:g} s is not before the end of the runs "
                f"(duration_s = {base.duration_s:g} s): every steady-state statistic would be NaN"
            )
        raw = _checked_fields(self.params, "params")
        params = {}
        for name in FIELD_KINDS:  # Scenario field order: the order of the draws
            if name in raw:
                spec = Distribution.from_spec(raw[name], f"params.{name}")
                params[name] = bind(spec, name, getattr(base, name))
        object.__setattr__(self, "params", params)
        require = (self.require,) if isinstance(self.require, str) else tuple(self.require)
        for r in require:
            if r not in REQUIREMENTS:
                raise CampaignError(f"require: unknown requirement {r!r}; valid: {', '.join(REQUIREMENTS)}")
        object.__setattr__(self, "require", require)

    def _check_complete(self) -> None:
        missing = []
        if self.runs is None:
            missing.append("how many runs (runs = N)")
        if isinstance(self.params, Mapping) and not self.params:
            missing.append("what varies (a [params] table of sampled Scenario fields)")
        if missing:
            raise CampaignError(
                f"a campaign must say {' and '.join(missing)}; without them every run would fly "
                "the same default scenario"
            )

    def _check_identity(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise CampaignError(f"name must be a non-empty string, got {self.name!r}")
        if self.preset not in presets.PRESETS:
            raise CampaignError(
                f"preset: unknown preset {self.preset!r}{suggest(str(self.preset), list(presets.PRESETS))}; "
                f"valid: {', '.join(presets.PRESETS)}"
            )
        controllers = (self.controllers,) if isinstance(self.controllers, str) else tuple(self.controllers)
        for c in controllers:
            if c not in CONTROLLERS:
                raise CampaignError(
                    f"controllers: unknown controller {c!r}{suggest(str(c), CONTROLLERS)}; valid: {', '.join(CONTROLLERS)}"
                )
        if not controllers or len(set(controllers)) != len(controllers):
            raise CampaignError(
                f"controllers must be a non-empty list without repeats, got {list(controllers)}"
            )
        object.__setattr__(self, "controllers", controllers)

    def _check_counts(self) -> None:
        runs = _positive_int(self.runs, "runs")
        if runs > MAX_RUNS:
            raise CampaignError(
                f"runs must be at most {MAX_RUNS} (uavtrack.campaign.MAX_RUNS), got {runs}; "
                "split a larger study into campaigns with different seeds"
            )
        chunk_size = _positive_int(self.chunk_size, "chunk_size")
        chunks = -(-runs // chunk_size)
        if chunks > MAX_CHUNKS:
            raise CampaignError(
                f"chunk_size: {runs} runs in chunks of {chunk_size} make {chunks} chunks, more than "
                f"{MAX_CHUNKS} (MAX_CHUNKS); use chunk_size >= {-(-runs // MAX_CHUNKS)}"
            )
        object.__setattr__(self, "runs", runs)
        object.__setattr__(self, "chunk_size", chunk_size)
        if not isinstance(self.seed, (int, np.integer)) or isinstance(self.seed, bool) or self.seed < 0:
            raise CampaignError(f"seed must be an integer >= 0, got {self.seed!r}")
        object.__setattr__(self, "seed", int(self.seed))

    def _check_recording(self) -> None:
        rate = number(self.record_rate_hz, "record_rate_hz", "record_rate_hz")
        if rate <= 0:
            raise CampaignError(f"record_rate_hz must be > 0, got {rate!r}")
        object.__setattr__(self, "record_rate_hz", rate)
        if self.window_start_s is not None:
            start = number(self.window_start_s, "window_start_s", "window_start_s")
            if start < 0:
                raise CampaignError(f"window_start_s must be >= 0, got {start!r}")
            object.__setattr__(self, "window_start_s", start)
        formats = (self.formats,) if isinstance(self.formats, str) else tuple(self.formats)
        bad = [f for f in formats if f not in FORMATS]
        if bad or not formats or len(set(formats)) != len(formats):
            raise CampaignError(
                f"formats must be a list of distinct {', '.join(FORMATS)}, got {list(formats)}"
            )
        object.__setattr__(self, "formats", formats)

    # construction and export

    @classmethod
    def from_dict(cls, config: Mapping[str, Any]) -> Campaign:
        """From the parsed TOML (unknown keys raise :class:`CampaignError`)."""
        if not isinstance(config, Mapping):
            raise CampaignError(f"a campaign is a table of keys, got {config!r}")
        for key in config:
            if key not in _TOP_LEVEL:
                raise CampaignError(
                    f"{key}: unknown campaign key{suggest(key, _TOP_LEVEL)}; valid: {', '.join(_TOP_LEVEL)}"
                )
        return cls(**config)

    @classmethod
    def from_toml(cls, path: str | Path) -> Campaign:
        """Read a campaign file; its file name (without .toml) is the default ``name``.

        A file that is not UTF-8 TOML (binary, another encoding, a syntax error: the message
        gives the line) or not a valid campaign raises :class:`CampaignError` naming the file;
        a file that cannot be read raises ``OSError``.
        """
        path = Path(path)
        config = _read_toml(path)
        config.setdefault("name", path.stem)
        try:
            return cls.from_dict(config)
        except CampaignError as exc:
            raise CampaignError(f"{path}: {exc}") from None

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
            "scenario": {k: plain(v) for k, v in self.scenario.items()},
            "params": {k: d.to_spec() for k, d in self.params.items()},
        }
        if self.window_start_s is not None:
            out["window_start_s"] = self.window_start_s
        if self.require:
            out["require"] = list(self.require)
        return out

    def config_hash(self) -> str:
        """SHA-256 of the canonical JSON of :meth:`to_dict` (what the manifest compares on
        resume)."""
        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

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
        for _ in range(MAX_REDRAWS):
            sample = {
                name: draw(d, rng, FIELD_KINDS[name], getattr(base, name)) for name, d in self.params.items()
            }
            if all(REQUIREMENTS[r](base, sample) for r in self.require):
                return sample
        raise CampaignError(
            f"run {run}: no draw in {MAX_REDRAWS} met the requirements {', '.join(self.require)}; "
            "widen the distributions"
        )

    def scenarios(self, run: int, base: Scenario | None = None) -> list[Scenario]:
        """Run ``run`` once per controller (same sampled fields, same seed). Replay one alone
        with ``simulate_batch([s], streams=[run])``."""
        base = self.base if base is None else base
        sample = self.sample(run, base)
        try:
            return [base.replace(**sample, controller=c, name=f"{self.name}-{run}") for c in self.controllers]
        except (ValueError, TypeError) as exc:
            drawn = ", ".join(f"{k} = {shown(v)}" for k, v in sample.items())
            raise CampaignError(f"run {run} ({drawn}): {exc}") from None

    def check(self, sample_runs: int = CHECK_RUNS) -> None:
        """Validate what the runs will fly, in bounded time (raises :class:`CampaignError`
        naming the run or the field).

        The first ``sample_runs`` runs are sampled and validated in full; then each sampled
        field is validated at the edges of its distribution (low and high of ``uniform``,
        mean -/+ 6 std of ``normal``, every ``choice``), alone and with every field at its
        first or its last edge together. A campaign that passes cannot fail on one field out
        of range; a later run could still fail on a combination of fields no edge covers, and
        then stops the campaign with the same message (the chunks done are kept).
        """
        base = self.base
        for run in range(min(self.runs, sample_runs)):
            self.scenarios(run, base)
        firsts: dict[str, Any] = {}
        lasts: dict[str, Any] = {}
        for name, dist in self.params.items():
            edges = extremes(dist, FIELD_KINDS[name], getattr(base, name))
            for label, value in edges:
                self._try(
                    base, {name: value}, f"params.{name}: {dist} at its {label} ({name} = {shown(value)})"
                )
            firsts[name], lasts[name] = edges[0][1], edges[-1][1]
        self._try(
            base, firsts, "params: every sampled field at its first edge (low, mean - 6 std, first choice)"
        )
        self._try(
            base, lasts, "params: every sampled field at its last edge (high, mean + 6 std, last choice)"
        )

    def _try(self, base: Scenario, changes: Mapping[str, Any], what: str) -> None:
        try:
            for c in self.controllers:
                base.replace(**changes, controller=c)
        except (ValueError, TypeError) as exc:
            raise CampaignError(f"{what}: {exc}") from None

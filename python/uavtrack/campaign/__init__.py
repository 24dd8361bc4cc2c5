"""Monte Carlo campaigns: one preset, many sampled scenarios, the controllers side by side.

A campaign is plain data, a TOML file or the equivalent :class:`Campaign`::

    name = "hover-demo"
    preset = "hover"                  # a key of uavtrack.presets.PRESETS
    controllers = ["pd", "gs-pd"]
    runs = 40                         # required, at most MAX_RUNS
    seed = 2020                       # the master seed
    record_rate_hz = 20.0             # low: the summary needs little, memory stays small
    chunk_size = 10                   # runs per simulate_batch call / Dask task / chunk file

    [scenario]                        # fixed changes to the preset (plain Scenario fields)
    duration_s = 20.0

    [params]                          # sampled Scenario fields (required: what varies)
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
``DIR/chunks/chunk-00012.parquet`` and records it in ``DIR/manifest.json`` (so an interrupted
campaign resumes where it stopped, after checking every chunk), holds ``DIR/campaign.lock``
while it runs, and returns the table of per-run metrics (:data:`METRICS`) beside the sampled
parameters (``param.<field>``, vectors as ``param.<field>[0]`` ...), one row per
(run, controller).

One module per job: :mod:`~uavtrack.campaign.distributions` (the distribution language),
:mod:`~uavtrack.campaign.config` (:class:`Campaign`, its file and its check),
:mod:`~uavtrack.campaign.metrics` (the table's columns), :mod:`~uavtrack.campaign.lock` (the
directory lock), :mod:`~uavtrack.campaign.manifest` (chunks, manifest, verification),
:mod:`~uavtrack.campaign.run` (execution and resume), :mod:`~uavtrack.campaign.report` (figures
and ``report.md``; it imports matplotlib, so it is not imported here) and
:mod:`~uavtrack.campaign.cli` (``uavtrack campaign``). Needs the ``campaign`` extra (pandas,
pyarrow, dask[distributed]); these modules import them only when a campaign runs.
"""

from __future__ import annotations

from uavtrack.campaign.cli import add_cli_parser, run_cli
from uavtrack.campaign.config import (
    CHECK_RUNS,
    FORMATS,
    MAX_CHUNKS,
    MAX_RUNS,
    Campaign,
)
from uavtrack.campaign.distributions import (
    DISTRIBUTIONS,
    CampaignError,
    Distribution,
    choice,
    constant,
    normal,
    uniform,
)
from uavtrack.campaign.lock import LOCK_NAME, DirectoryLockedError
from uavtrack.campaign.manifest import MANIFEST, build_identity, chunk_path
from uavtrack.campaign.metrics import DERIVED, METRICS, derived_columns, param_columns, run_metrics
from uavtrack.campaign.run import CampaignInterrupted, run_campaign, run_chunk

__all__ = [
    "CHECK_RUNS",
    "DERIVED",
    "DISTRIBUTIONS",
    "FORMATS",
    "LOCK_NAME",
    "MANIFEST",
    "MAX_CHUNKS",
    "MAX_RUNS",
    "METRICS",
    "Campaign",
    "CampaignError",
    "CampaignInterrupted",
    "DirectoryLockedError",
    "Distribution",
    "add_cli_parser",
    "build_identity",
    "choice",
    "chunk_path",
    "constant",
    "derived_columns",
    "normal",
    "param_columns",
    "run_campaign",
    "run_chunk",
    "run_cli",
    "run_metrics",
    "uniform",
]

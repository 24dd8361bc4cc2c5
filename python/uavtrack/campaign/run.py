"""Running a campaign: chunks of runs on ``simulate_batch`` threads or as Dask tasks, each
finished chunk written under the directory's lock, and resume after an interruption."""

from __future__ import annotations

import uuid
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

from uavtrack._io import OutputPathError, atomic_path
from uavtrack.campaign.config import Campaign
from uavtrack.campaign.distributions import CampaignError
from uavtrack.campaign.lock import DirectoryLock, DirectoryLockedError, acquire
from uavtrack.campaign.manifest import Store
from uavtrack.campaign.metrics import derived_columns, param_columns, run_metrics
from uavtrack.scenario import Scenario
from uavtrack.simulation import simulate_batch

if TYPE_CHECKING:
    import pandas as pd

Log = Callable[[str], None]


class CampaignInterrupted(KeyboardInterrupt):
    """Ctrl-C stopped a campaign; the chunks finished so far are kept in ``directory``."""

    def __init__(self, kept: int, total: int, directory: Path | None) -> None:
        super().__init__(f"{kept} of {total} chunks kept" + (f" in {directory}" if directory else ""))
        self.kept = kept
        self.total = total
        self.directory = directory


def require_pandas() -> Any:
    """The pandas module, once pandas and pyarrow are known to be installed (ImportError naming
    the extra otherwise)."""
    try:
        import pandas as pd
        import pyarrow  # noqa: F401
    except ImportError as exc:
        raise ImportError(
            f'campaigns need pandas and pyarrow ({exc.name} is missing): pip install "uavtrack[campaign]"'
        ) from None
    return pd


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


# --- producers of finished chunks ----------------------------------------------------------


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


def _connect(client: Any) -> tuple[Any, bool]:
    """A Dask client for ``client`` (a client or a scheduler address) and whether it is ours."""
    if not isinstance(client, str):
        return client, False
    try:
        from distributed import Client
    except ImportError:  # pragma: no cover - depends on the installation
        raise ImportError(
            'a Dask scheduler needs dask.distributed: pip install "uavtrack[campaign]"'
        ) from None
    return Client(client), True


def _produce(
    campaign: Campaign,
    todo: Sequence[int],
    threads: int | None,
    client: Any,
    store: Store | None,
    progress: bool,
    on_chunk: Callable[[int], None] | None,
    held: DirectoryLock | None,
) -> dict[int, pd.DataFrame]:
    """Run the chunks ``todo``; written to ``store`` (the tables returned: none) or kept."""
    from tqdm.auto import tqdm

    chunks = campaign.chunks
    client, own = _connect(client)
    if client is None:
        produced = _local(campaign, todo, 0 if threads is None else threads)
    else:
        produced = _dask(campaign, todo, 1 if threads is None else threads, client)
    tables: dict[int, pd.DataFrame] = {}
    pending = set(todo)
    done = sum(len(chunks[i]) for i in range(len(chunks)) if i not in pending)
    try:
        with tqdm(
            total=campaign.runs, initial=done, unit="run", desc=campaign.name, disable=not progress
        ) as bar:
            for index, table in produced:
                if store is None:
                    tables[index] = table
                else:
                    if held is not None and not held.held():
                        raise DirectoryLockedError(
                            f"{store.directory}: another process took the lock of this directory; stopping"
                        )
                    store.write_chunk(index, table)
                bar.update(len(chunks[index]))
                if on_chunk is not None:
                    on_chunk(index)
    finally:
        produced.close()  # now, not at garbage collection: cancels the Dask tasks left
        if own:
            client.close()
    return tables


# --- the campaign --------------------------------------------------------------------------


def _check_arguments(campaign: Any, out: Any, threads: Any, resume: bool) -> None:
    if not isinstance(campaign, Campaign):
        raise TypeError(f"campaign must be a uavtrack.campaign.Campaign, got {type(campaign).__name__}")
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int) or threads < 0):
        raise ValueError(f"threads must be an integer >= 0 (0: every core), got {threads!r}")
    if resume and out is None:
        raise ValueError("resume needs the output directory (out) of the interrupted campaign")


def _make_directory(out: Path) -> None:
    """Create ``out`` and ``out/chunks``; :class:`OutputPathError` naming the path otherwise."""
    for path in (out, out / "chunks"):
        try:
            path.mkdir(parents=True, exist_ok=True)
        except FileExistsError:
            raise OutputPathError(f"{path}: exists and is not a directory") from None
        except OSError as exc:
            raise OutputPathError(
                f"{path}: cannot create the output directory: {exc.strerror or exc}"
            ) from None


def _assemble(campaign: Campaign, tables: Sequence[pd.DataFrame]) -> pd.DataFrame:
    """The sorted table, checked to hold every (run, controller) pair exactly once."""
    import pandas as pd

    table = _sorted(pd.concat(list(tables), ignore_index=True))
    expected = [(run, c) for run in range(campaign.runs) for c in sorted(campaign.controllers)]
    if list(table[["run", "controller"]].itertuples(index=False, name=None)) != expected:
        raise CampaignError(
            f"the chunks hold {len(table)} rows, not the {len(expected)} (run, controller) pairs of the "
            "campaign, each once"
        )
    return table


def _write_tables(campaign: Campaign, table: pd.DataFrame, out: Path) -> None:
    for fmt in campaign.formats:
        path = out / f"results.{fmt}"
        try:
            with atomic_path(path) as tmp:
                if fmt == "parquet":
                    table.to_parquet(tmp, index=False)
                else:
                    table.to_csv(tmp, index=False)
        except OSError as exc:
            raise OutputPathError(f"{path}: cannot write the table: {exc.strerror or exc}") from None


def _quiet(message: str) -> None:
    import logging

    logging.getLogger("uavtrack.campaign").warning(message)


def run_campaign(
    campaign: Campaign,
    out: str | Path | None = None,
    *,
    threads: int | None = None,
    client: Any = None,
    resume: bool = False,
    progress: bool = False,
    on_chunk: Callable[[int], None] | None = None,
    log: Log | None = None,
    finish: Callable[[pd.DataFrame], Any] | None = None,
) -> pd.DataFrame:
    """Run ``campaign``; the table of every (run, controller), sorted by (run, controller).

    Args:
        campaign: what to run (checked by :meth:`Campaign.check` before anything runs or is
            created).
        out: directory for the chunk files (``chunks/chunk-00012.parquet``), the manifest
            (``manifest.json``), the lock (``campaign.lock``) and the final table
            (``results.parquet`` / ``.csv``, as ``campaign.formats`` says); None: nothing is
            written (and nothing resumes).
        threads: C++ threads per ``simulate_batch`` call; None: every core locally, 1 per Dask
            task (a worker runs as many tasks at once as it has threads).
        client: a ``dask.distributed.Client`` or a scheduler address: the chunks become Dask
            tasks; None: run locally, chunk after chunk.
        resume: continue the campaign already in ``out`` (the same description): every chunk
            is checked against the manifest, and only the missing and failed ones run; without
            it a directory holding a campaign is an error.
        progress: show a tqdm progress bar (runs).
        on_chunk: called with the chunk index after each chunk is written.
        log: called with each one-line message (a chunk run again and why, a stale lock taken
            over); None: the ``uavtrack.campaign`` logger.
        finish: called with the final table while ``out`` is still locked (the command line
            writes the report there).

    Raises:
        CampaignError: an invalid campaign, or ``out`` holds another one.
        uavtrack._io.OutputPathError: ``out`` cannot be created or written
            (:class:`~uavtrack.campaign.lock.DirectoryLockedError`: another campaign holds it).
        CampaignInterrupted: Ctrl-C; the chunks written so far are kept (resume them).
    """
    require_pandas()
    _check_arguments(campaign, out, threads, resume)
    log = log or _quiet
    campaign.check()
    total = len(campaign.chunks)
    if out is None:
        tables = _produce(campaign, range(total), threads, client, None, progress, on_chunk, None)
        table = _assemble(campaign, [tables[i] for i in range(total)])
        if finish is not None:
            finish(table)
        return table
    out = Path(out)
    _make_directory(out)
    with acquire(out, log) as held:
        store = Store.open(out, campaign, resume, log)
        todo = [i for i in range(total) if i not in store.done]
        try:
            _produce(campaign, todo, threads, client, store, progress, on_chunk, held)
        except KeyboardInterrupt:
            raise CampaignInterrupted(len(store.done), total, out) from None
        table = _assemble(campaign, store.read_chunks(range(total)))
        _write_tables(campaign, table, out)
        if finish is not None:
            finish(table)
    return table

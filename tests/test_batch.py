"""simulate_batch: parallel runs in C++, identical whatever the thread count, replayable alone."""

from __future__ import annotations

import threading

import numpy as np
import pytest

import uavtrack as ut
from uavtrack.simulation import ARRAY_FIELDS

NOISY = ut.presets.track_circle(duration_s=3.0, seed=11)


def _same(a: ut.SimulationResult, b: ut.SimulationResult) -> bool:
    return all(np.array_equal(getattr(a, f), getattr(b, f), equal_nan=True) for f in ARRAY_FIELDS)


def test_results_do_not_depend_on_the_thread_count():
    runs = [NOISY] * 5
    one = ut.simulate_batch(runs, threads=1)
    two = ut.simulate_batch(runs, threads=2)
    every = ut.simulate_batch(runs, threads=0)
    for a, b, c in zip(one, two, every):
        assert _same(a, b)
        assert _same(a, c)
    # Each run has its own noise stream (seed, i): the runs differ from each other.
    assert not np.array_equal(one[0].position, one[1].position)


def test_a_run_replays_alone_from_its_stream():
    runs = [NOISY.replace(seed=s) for s in (1, 2, 3)]
    batch = ut.simulate_batch(runs, threads=2)
    alone = ut.simulate_batch([runs[2]], streams=[2])[0]
    assert _same(batch[2], alone)
    # Stream 0 is what simulate() uses.
    assert _same(ut.simulate_batch([runs[0]])[0], ut.simulate(runs[0]))


def test_mixed_scenarios_keep_their_order_and_metadata():
    runs = [
        ut.presets.hover(duration_s=2.0),
        ut.presets.track_line(duration_s=1.0),
        ut.presets.hover_irregular(duration_s=1.5),
    ]
    out = ut.simulate_batch(runs, threads=2)
    assert [r.scenario.name for r in out] == ["hover", "track-line", "hover-irregular"]
    assert [len(r.t) for r in out] == [201, 101, 151]
    assert all(r.ok for r in out)


def test_concurrent_python_threads_equal_sequential_runs():
    # The GIL is released inside the core: Python threads run simulations side by side.
    runs = [NOISY.replace(seed=s) for s in range(4)]
    sequential = [ut.simulate(r) for r in runs]
    results: list[ut.SimulationResult | None] = [None] * len(runs)

    def work(i: int) -> None:
        results[i] = ut.simulate(runs[i])

    threads = [threading.Thread(target=work, args=(i,)) for i in range(len(runs))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for a, b in zip(sequential, results):
        assert b is not None
        assert _same(a, b)


def test_bad_arguments_are_named():
    with pytest.raises(TypeError, match=r"scenarios\[1\] must be a uavtrack.Scenario"):
        ut.simulate_batch([NOISY, {"duration_s": 1}])
    with pytest.raises(ValueError, match="threads must be an integer >= 0"):
        ut.simulate_batch([NOISY], threads=-1)
    with pytest.raises(ValueError, match=r"streams must have one entry per scenario \(1\), got 2"):
        ut.simulate_batch([NOISY], streams=[0, 1])
    with pytest.raises(ValueError, match=r"streams\[0\] must be an integer in \[0, 2\*\*60\)"):
        ut.simulate_batch([NOISY], streams=[-3])
    assert ut.simulate_batch([]) == []

"""uavtrack benchmarks: every speed target measured side by side in one run, as a table.

    python bench/run_benchmarks.py [--cpp-build DIR] [--repeat N] [--quick] [--json FILE]

Figures (targets of issue 5; medians of interleaved repetitions):

* controller update (outer + attitude loop, N = 4), ns: C++ micro-benchmark (needs a CMake
  build with -DUAVTRACK_BUILD_BENCHMARKS=ON, given by --cpp-build; skipped otherwise);
* closed-loop step of Scenario 1 (RK4 1 kHz, attitude 1 kHz, camera 100 Hz, recording 100 Hz),
  ns per 1 ms step: C++ micro-benchmark, and the same through uavtrack.simulate();
* the float build beside the double one (C++ micro-benchmarks);
* speed-up over the plain NumPy implementation in bench/numpy_baseline.py of the same closed
  loop, each timed on the same scenario in alternation, with their agreement;
* simulate() of a 30 s hover, results included, ms;
* batch parallel efficiency on 2 threads: t(1 thread) / (2 t(2 threads)), in alternation, and
  whether the results are identical whatever the thread count.

Timing on a shared machine is noisy: each figure alternates the two sides it compares and
reports the median with the min and max. Nothing here asserts; --quick is the CI smoke run.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

import uavtrack as ut

HERE = Path(__file__).resolve().parent


def _numpy_baseline() -> Any:
    spec = importlib.util.spec_from_file_location("numpy_baseline", HERE / "numpy_baseline.py")
    assert spec is not None
    assert spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _timed(fn: Callable[[], Any]) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def _alternate(a: Callable[[], Any], b: Callable[[], Any], repeat: int) -> tuple[list[float], list[float]]:
    """Times a and b in alternation (after one warm-up each)."""
    a()
    b()
    ta, tb = [], []
    for _ in range(repeat):
        ta.append(_timed(a))
        tb.append(_timed(b))
    return ta, tb


class Table:
    def __init__(self) -> None:
        self.rows: list[dict[str, Any]] = []

    def add(
        self,
        figure: str,
        values: list[float] | float,
        unit: str,
        target: str = "",
        met: bool | None = None,
        note: str = "",
    ) -> None:
        vals = [values] if isinstance(values, (int, float)) else list(values)
        self.rows.append(
            {
                "figure": figure,
                "median": statistics.median(vals),
                "min": min(vals),
                "max": max(vals),
                "unit": unit,
                "target": target,
                "met": met,
                "note": note,
            }
        )

    def print(self) -> None:
        head = f"{'figure':<50} {'median':>10} {'min':>10} {'max':>10}  {'unit':<8} {'target':<12} met"
        print(head)
        print("-" * len(head))
        for r in self.rows:
            met = "" if r["met"] is None else ("yes" if r["met"] else "NO")
            print(
                f"{r['figure']:<50} {r['median']:>10.4g} {r['min']:>10.4g} {r['max']:>10.4g}  "
                f"{r['unit']:<8} {r['target']:<12} {met}"
            )
            if r["note"]:
                print(f"    {r['note']}")


def cpp_benchmarks(build: Path, table: Table, repeat: int, quick: bool) -> None:
    for name, label in (("uavtrack_bench", "double"), ("uavtrack_bench_float", "float")):
        exe = build / "bench" / name
        if not exe.exists():
            print(f"(no {exe}: configure with -DUAVTRACK_BUILD_BENCHMARKS=ON to measure the C++ figures)")
            continue
        args = [str(exe), "--benchmark_format=json", f"--benchmark_repetitions={repeat}"]
        if quick:
            args.append("--benchmark_min_time=0.01")  # seconds (Google Benchmark 1.7 syntax)
        out = json.loads(subprocess.run(args, check=True, capture_output=True, text=True).stdout)
        runs: dict[str, list[dict[str, Any]]] = {}
        for b in out["benchmarks"]:
            if b.get("run_type") == "iteration":
                runs.setdefault(b["run_name"], []).append(b)

        def values(
            run: str, key: str = "real_time", runs: dict[str, list[dict[str, Any]]] = runs
        ) -> list[float]:
            return [float(b[key]) for b in runs.get(run, [])]

        ctl = values("controller_update")
        table.add(
            f"C++ controller update, N = 4 ({label}) [ns]", ctl, "ns", "<= 150", statistics.median(ctl) <= 150
        )
        kiv = values("controller_update_keep_in_view")
        if kiv and ctl:
            extra = [a - b for a, b in zip(kiv, ctl)]
            table.add(
                f"C++ controller update, keep_in_view on, minus off ({label}) [ns]",
                extra,
                "ns",
                "<= 60",
                statistics.median(extra) <= 60,
            )
        table.add(f"C++ outer loop alone ({label}) [ns]", values("outer_loop"), "ns")
        table.add(f"C++ attitude loop alone ({label}) [ns]", values("attitude_loop"), "ns")
        step = values("simulation_step", "ns_per_step")
        table.add(
            f"C++ closed-loop step, Scenario 1 ({label}) [ns]",
            step,
            "ns",
            "<= 400",
            statistics.median(step) <= 400,
        )
        t1, t2 = values("batch/threads:1/real_time"), values("batch/threads:2/real_time")
        if t1 and t2:
            eff = [a / (2 * b) for a, b in zip(t1, t2)]
            table.add(
                f"C++ batch efficiency, 2 threads ({label})",
                eff,
                "ratio",
                ">= 0.85",
                statistics.median(eff) >= 0.85,
            )


def python_benchmarks(table: Table, repeat: int, quick: bool) -> None:
    nb = _numpy_baseline()

    # Side by side: the same hover (5 s: 5000 plant steps) in NumPy and in the compiled core.
    steps_seconds = 0.5 if quick else 5.0
    scenario = ut.presets.hover(duration_s=steps_seconds)
    steps = round(steps_seconds * scenario.plant_rate_hz)
    t_np, t_cpp = _alternate(
        lambda: nb.simulate_numpy(scenario), lambda: ut.simulate(scenario), max(3, repeat // 2)
    )
    ratio = [a / b for a, b in zip(t_np, t_cpp)]
    ours, theirs = ut.simulate(scenario), nb.simulate_numpy(scenario)
    agreement = float(np.max(np.abs(ours.position - theirs["position"])))
    table.add("NumPy baseline step [us]", [t / steps * 1e6 for t in t_np], "us")
    table.add("simulate() step, same run [us]", [t / steps * 1e6 for t in t_cpp], "us")
    table.add(
        "speed-up over the NumPy baseline",
        ratio,
        "x",
        ">= 500",
        statistics.median(ratio) >= 500,
        note=f"same {steps_seconds:g} s hover; trajectories agree to {agreement:.1e} m",
    )

    # simulate() of a 30 s hover, results included.
    hover30 = ut.presets.hover(duration_s=30.0)
    ut.simulate(hover30)
    t30 = [_timed(lambda: ut.simulate(hover30)) * 1e3 for _ in range(repeat)]
    table.add(
        "simulate(), 30 s hover, results included [ms]", t30, "ms", "<= 30", statistics.median(t30) <= 30
    )
    per_step = [t * 1e6 / 30000 for t in t30]
    table.add("  ... per 1 ms step, through Python [ns]", per_step, "ns")

    # Batch: 1 against 2 threads in alternation; identical results.
    n_runs = 4 if quick else 16
    batch = [ut.presets.hover(duration_s=5.0 if quick else 10.0, gyro_std_rad_s=0.01, seed=3)] * n_runs
    t1, t2 = _alternate(
        lambda: ut.simulate_batch(batch, threads=1),
        lambda: ut.simulate_batch(batch, threads=2),
        max(3, repeat // 2),
    )
    eff = [a / (2 * b) for a, b in zip(t1, t2)]
    one, two = ut.simulate_batch(batch, threads=1), ut.simulate_batch(batch, threads=2)
    same = all(np.array_equal(a.position, b.position) for a, b in zip(one, two))
    table.add(
        "simulate_batch() efficiency, 2 threads",
        eff,
        "ratio",
        ">= 0.85",
        statistics.median(eff) >= 0.85,
        note=f"{n_runs} runs; results identical for 1 and 2 threads: {same}",
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--cpp-build", type=Path, default=None, help="CMake build dir with the C++ benchmarks"
    )
    parser.add_argument("--repeat", type=int, default=9, help="repetitions per figure (default 9)")
    parser.add_argument("--quick", action="store_true", help="short CI smoke run")
    parser.add_argument("--json", type=Path, default=None, help="also write the table as JSON")
    args = parser.parse_args(argv)
    repeat = 3 if args.quick else args.repeat
    table = Table()
    print(
        f"uavtrack {ut.__version__}, {time.strftime('%Y-%m-%d')}, {ut._core.hardware_threads()} hardware threads"
    )
    if args.cpp_build is not None:
        cpp_benchmarks(args.cpp_build, table, repeat, args.quick)
    python_benchmarks(table, repeat, args.quick)
    table.print()
    if args.json is not None:
        args.json.write_text(json.dumps(table.rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())

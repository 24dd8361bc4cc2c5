"""The ``uavtrack`` command line: run presets, reproduce Table 2, check the gains."""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from typing import Any

from uavtrack import __version__, _core, presets
from uavtrack.analysis import summary
from uavtrack.simulation import simulate


def _jsonable(obj: Any) -> Any:
    """Non-finite floats become null so that the output is strict JSON."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    return obj


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="uavtrack",
        description="Vision-based UAV target tracking (Zhang, Zhao, Zhou, Sensors 2020).",
    )
    parser.add_argument("--version", action="version", version=f"uavtrack {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    run = sub.add_parser("run", help="run a preset scenario and print its metrics")
    run.add_argument("scenario", metavar="SCENARIO", help=f"one of: {', '.join(presets.PRESETS)}")
    run.add_argument("--controller", choices=("gs-pd", "pd"), default=None, help="default: gs-pd")
    run.add_argument("--switching", choices=("vector", "axis"), default=None, help="default: vector")
    run.add_argument("--duration", type=float, default=None, metavar="S", help="simulated seconds")
    run.add_argument("--seed", type=int, default=None, metavar="N", help="noise seed")
    run.add_argument("--json", action="store_true", help="print one JSON object")
    run.add_argument("--plot", metavar="DIR", default=None, help="write the scenario's figures as PNG to DIR")
    run.add_argument("--animate", metavar="FILE", default=None, help="write the camera view as .gif or .mp4")
    run.add_argument("--csv", metavar="FILE", default=None, help="write the time series as CSV")
    run.add_argument("--save", metavar="FILE", default=None, help="write the result as NPZ (uavtrack.load)")

    figs = sub.add_parser("figures", help="regenerate the paper's figures (Figs. 5-17) as PNG")
    figs.add_argument("directory", metavar="DIR")
    figs.add_argument("--dpi", type=int, default=100)

    t2 = sub.add_parser("table2", help="reproduce the paper's Table 2 beside the paper's values")
    t2.add_argument("--duration", type=float, default=60.0, metavar="S", help="seconds per run (default 60)")
    t2.add_argument("--json", action="store_true", help='print {"rows": [...]}')

    from uavtrack import campaign

    campaign.add_cli_parser(sub)

    gains = sub.add_parser("gains", help="check the gain conditions (26)-(27), (48)-(49) of a preset")
    gains.add_argument("scenario", metavar="SCENARIO", nargs="?", default="hover")
    gains.add_argument("--json", action="store_true")
    return parser


def _overrides(args: argparse.Namespace) -> dict[str, Any]:
    out: dict[str, Any] = {}
    if args.controller is not None:
        out["controller"] = args.controller
    if args.switching is not None:
        out["switching"] = args.switching
    if args.duration is not None:
        out["duration_s"] = args.duration
    if args.seed is not None:
        out["seed"] = args.seed
    return out


def _cmd_run(args: argparse.Namespace) -> int:
    scenario = presets.get(args.scenario, **_overrides(args))
    result = simulate(scenario)
    info = summary(result)
    written = _write_plots(result, args.plot) if args.plot is not None else []
    if args.animate is not None:
        from uavtrack.plotting import animate_camera

        written.append(animate_camera(result, args.animate))
    if args.csv is not None:
        written.append(str(result.to_csv(args.csv)))
    if args.save is not None:
        written.append(str(result.save(args.save)))
    if args.json:
        print(json.dumps(_jsonable(info)))
    else:
        print(f"{scenario.name} ({scenario.controller}): {result.message}")
        print(f"desired height {info['desired_height_m']:.4f} m")
        steady = info["steady_state"]
        if steady:
            lo, hi = info["steady_state_window_s"]
            print(f"steady state over t = {lo:g}-{hi:g} s (m):      mean  amplitude  accuracy(3 sigma)")
            for axis, st in steady.items():
                label = "z (e_h)" if axis == "z" else axis
                print(f"  {label:<8} {st['mean']:+10.4f} {st['amplitude']:10.4f} {st['accuracy']:10.4f}")
            settle = info["settling_time_s"]
            print(
                f"settling time (|horizontal error| < 0.05 m): {'never' if settle is None else f'{settle:.2f} s'}"
            )
            print(f"centroid max distance from image centre: {info['centroid_max_px']:.2f} px")
            print(f"velocity estimate RMS error: {info['velocity_estimate_rms_mps']:.2e} m/s")
        for path in written:
            print(f"wrote {path}")
    return 0 if result.ok else 1


def _write_plots(result: Any, directory: str) -> list[str]:
    from pathlib import Path

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from uavtrack.plotting import scenario_figures

    other = "pd" if result.scenario.controller == "gs-pd" else "gs-pd"
    baseline = simulate(result.scenario.replace(controller=other))
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, fig in scenario_figures(result, baseline).items():
        path = out / f"{result.scenario.name}_{result.scenario.controller}_{name}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(str(path))
    return written


def _cmd_table2(args: argparse.Namespace) -> int:
    from uavtrack.table2 import format_table, table2

    rows = table2(duration_s=args.duration)
    if args.json:
        print(json.dumps(_jsonable({"rows": rows})))
    else:
        print(format_table(rows))
    return 0


def _cmd_gains(args: argparse.Namespace) -> int:
    scenario = presets.get(args.scenario)
    report = _core.check_gains(scenario.to_config())
    if args.json:
        print(json.dumps(_jsonable(report)))
        return 0
    b = report["bounds"]
    print(
        f"uncertainty: |m - m_bar| = {b['mass_error_kg']:.3f} kg, max|F_d| = {b['max_force_N']:.3f} N, "
        f"max|tau_d| = {b['max_torque_Nm']:.4f} N m"
    )
    for c in report["conditions"]:
        mark = "ok  " if c["satisfied"] else "FAIL"
        print(f"  {mark} {c['equation']:<6} {c['description']:<42} {c['lhs']:.4f} >= {c['rhs']:.4f}")
    verdict = "all conditions hold" if report["all_satisfied"] else "the theorems do not cover these gains"
    print(verdict)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        if args.command == "run":
            return _cmd_run(args)
        if args.command == "table2":
            return _cmd_table2(args)
        if args.command == "campaign":
            from uavtrack import campaign

            return campaign.run_cli(args)
        if args.command == "figures":
            from uavtrack.figures import generate

            for path in generate(args.directory, dpi=args.dpi):
                print(f"wrote {path}")
            return 0
        return _cmd_gains(args)
    except (ValueError, TypeError) as exc:
        print(f"uavtrack: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

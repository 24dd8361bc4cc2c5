"""The ``uavtrack`` command line: run presets, reproduce Table 2, check the gains.

Every output path is checked before any simulation runs, and every error is one line on
stderr with an exit code from :mod:`uavtrack._io` (listed in ``uavtrack --help``).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import difflib
import json
import math
import os
import re
import stat
import sys
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from uavtrack import __version__, _core, presets, runner, simulation
from uavtrack._io import (
    EXIT_INTERRUPTED,
    EXIT_IO,
    EXIT_MISSING_EXTRA,
    EXIT_OK,
    EXIT_RUN_NOT_OK,
    EXIT_USAGE,
    OutputPathError,
)
from uavtrack.analysis import RunNotOkError, noise_free, settling, summary
from uavtrack.scenario import Scenario

EXTRAS = {
    "imageio_ffmpeg": "anim",
    "pandas": "campaign",
    "pyarrow": "campaign",
    "dask": "campaign",
    "distributed": "campaign",
    "tomli": "campaign",
    "cv2": "vision",
    "pymavlink": "mavlink",
}
"""Optional modules -> the extra of ``pip install 'uavtrack[extra]'`` that brings them."""

FLAG_FIELDS = {
    "duration_s": "--duration",
    "seed": "--seed",
    "controller": "--controller",
    "switching": "--switching",
    "camera_model": "--camera",
}
"""Scenario fields that ``uavtrack run`` sets through a flag of their own."""

ANIMATION_FPS = 15.0
ANIMATION_SPEEDUP = 2.0

EPILOG = f"""\
exit codes:
  {EXIT_OK}    done, and every simulated run ended ok
  {EXIT_RUN_NOT_OK}    a simulated run did not end ok, or `gains --strict` found a condition that fails
  {EXIT_USAGE}    bad command line or invalid input (the message names the flag); nothing was run
  {EXIT_IO}    an output path cannot be written (checked before anything runs), or a write failed
  {EXIT_MISSING_EXTRA}    an optional extra is missing (the message says which: pip install 'uavtrack[EXTRA]')
  {EXIT_INTERRUPTED}  interrupted by Ctrl-C (finished campaign chunks are kept on disk)
errors are one line on stderr: "uavtrack: error: ..."
"""


class CommandError(Exception):
    """A failure to report as one line on stderr, with its exit code."""

    def __init__(self, message: str, code: int) -> None:
        super().__init__(message)
        self.code = code


def _jsonable(obj: Any) -> Any:
    """Non-finite floats become null so that the output is strict JSON."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    return obj


# ---------------------------------------------------------------------------------------------
# Output paths, checked before anything runs
# ---------------------------------------------------------------------------------------------


def _probe(directory: Path, what: str) -> None:
    """Create and remove a file in ``directory``: the only reliable test of writability (root
    passes os.access everywhere, and /proc refuses new files whatever its mode says)."""
    try:
        fd, name = tempfile.mkstemp(prefix=".uavtrack-probe-", dir=directory)
    except OSError as exc:
        raise OutputPathError(
            f"{what}: cannot create a file in {directory} ({exc.strerror or exc})"
        ) from None
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(name)


def _existing_ancestor(path: Path) -> Path:
    """The nearest of ``path``'s parents that exists (as anything)."""
    for parent in path.parents:
        if os.path.lexists(parent):
            return parent
    return Path(".")


def check_output_file(path: str, flag: str) -> Path:
    """Check that the file ``path`` given to ``flag`` can be written, without writing it.

    Its directory must exist and be writable; an existing ``path`` must not be a directory.
    An existing device or pipe (``/dev/null``) is written in place, so its failures
    (``/dev/full``) show at write time. Raises OutputPathError naming the flag, the path and
    the reason."""
    what = f"{flag} {path}"
    if not path:
        raise OutputPathError(f"{flag}: the file name is empty")
    target = Path(path)
    if target.is_dir():
        raise OutputPathError(f"{what}: is a directory, a file name is needed")
    parent = target.parent
    if not parent.is_dir():
        ancestor = parent if os.path.lexists(parent) else _existing_ancestor(parent)
        if os.path.lexists(ancestor) and not ancestor.is_dir():
            raise OutputPathError(f"{what}: {ancestor} is not a directory")
        raise OutputPathError(f"{what}: directory {parent} does not exist")
    if target.exists() and not stat.S_ISREG(target.stat().st_mode):
        if not os.access(target, os.W_OK):
            raise OutputPathError(f"{what}: not writable")
        return target
    _probe(parent, what)
    return target


def check_output_dir(path: str, flag: str) -> Path:
    """Check that ``path`` given to ``flag`` is a writable directory or can be created as one
    (its missing parents too), without creating it. Raises OutputPathError naming the flag,
    the path and the reason."""
    what = f"{flag} {path}"
    if not path:
        raise OutputPathError(f"{flag}: the directory name is empty")
    target = Path(path)
    if os.path.lexists(target):
        if not target.is_dir():
            raise OutputPathError(f"{what}: exists and is not a directory")
        _probe(target, what)
        return target
    ancestor = _existing_ancestor(target)
    if not ancestor.is_dir():
        raise OutputPathError(f"{what}: {ancestor} is not a directory")
    _probe(ancestor, what)
    return target


@contextlib.contextmanager
def _writing(what: str) -> Iterator[None]:
    """Turn an OSError while writing (a full disk, /dev/full) into one line and EXIT_IO."""
    try:
        yield
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise CommandError(f"{what}: write failed: {reason}", EXIT_IO) from None


def _require_module(module: str, what: str) -> None:
    """Import ``module`` now, before anything runs; EXIT_MISSING_EXTRA if it is absent."""
    try:
        __import__(module)
    except ImportError:
        extra = EXTRAS.get(module, "all")
        raise CommandError(
            f"{what}: needs {module}, which is not installed: pip install 'uavtrack[{extra}]'",
            EXIT_MISSING_EXTRA,
        ) from None


# ---------------------------------------------------------------------------------------------
# --set FIELD=VALUE
# ---------------------------------------------------------------------------------------------

_TRUE = ("true", "yes", "on", "1")
_FALSE = ("false", "no", "off", "0")


def _number(text: str, field: str, integer: bool) -> float | int:
    try:
        return int(text, 0) if integer else float(text)
    except ValueError:
        kind = "an integer" if integer else "a number"
        raise ValueError(f"{field} must be {kind}, got {text!r}") from None


def parse_value(field: str, text: str) -> Any:
    """The value of Scenario field ``field`` written as ``text`` on the command line: numbers
    (``inf`` too), booleans (true/false, yes/no, on/off, 1/0), strings, vectors as ``1,2,-3``
    and point lists (``target_points``) as ``x,y,z;x,y,z;...``. Validation is left to
    ``Scenario.replace``, so that the messages are the Python API's."""
    default = {f.name: f.default for f in dataclasses.fields(Scenario)}[field]
    text = text.strip()
    if isinstance(default, bool):
        if text.lower() in _TRUE:
            return True
        if text.lower() in _FALSE:
            return False
        raise ValueError(f"{field} must be true or false, got {text!r}")
    if isinstance(default, int):
        return _number(text, field, integer=True)
    if isinstance(default, float):
        return _number(text, field, integer=False)
    if isinstance(default, tuple) and default and isinstance(default[0], tuple):
        return tuple(
            tuple(_number(c, field, False) for c in row.split(",")) for row in text.split(";") if row
        )
    if isinstance(default, tuple):
        return tuple(_number(c, field, False) for c in text.split(","))
    return text


def parse_sets(items: Sequence[str]) -> dict[str, Any]:
    """``["FIELD=VALUE", ...]`` of ``--set`` as Scenario overrides; ValueError on a bad item."""
    names = [f.name for f in dataclasses.fields(Scenario)]
    out: dict[str, Any] = {}
    for item in items:
        field, sep, text = item.partition("=")
        field = field.strip()
        if not sep or not field:
            raise ValueError(f"--set expects FIELD=VALUE, got {item!r}")
        if field not in names:
            close = difflib.get_close_matches(field, names, n=1)
            hint = f" (did you mean {close[0]}?)" if close else ""
            raise ValueError(f"--set {item}: {field!r} is not a Scenario field{hint}")
        if field in out:
            raise ValueError(f"--set {field} is given twice")
        try:
            out[field] = parse_value(field, text)
        except ValueError as exc:
            raise ValueError(f"--set {item}: {exc}") from None
    return out


def _scenario(args: argparse.Namespace) -> Scenario:
    """The preset with the flags and --set applied; errors name the flag the user typed."""
    flags: dict[str, Any] = {}
    for field, flag in FLAG_FIELDS.items():
        value = getattr(args, flag[2:])
        if value is not None:
            flags[field] = value
    sets = parse_sets(args.set or [])
    for field in flags.keys() & sets.keys():
        raise ValueError(f"{FLAG_FIELDS[field]} and --set {field} both given")
    try:
        return presets.get(args.scenario, **flags, **sets)
    except (ValueError, TypeError) as exc:
        message = str(exc)
        for field in flags:
            message = re.sub(rf"\b{field}\b", FLAG_FIELDS[field], message)
        if sets and not any(re.search(rf"\b{f}\b", message) for f in (*flags, *sets)):
            message = f"--set {', '.join(sets)}: {message}"
        raise type(exc)(message) from None


# ---------------------------------------------------------------------------------------------
# The parser
# ---------------------------------------------------------------------------------------------


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="uavtrack",
        description="Vision-based UAV target tracking (Zhang, Zhao, Zhou, Sensors 2020).",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"uavtrack {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    run = sub.add_parser(
        "run",
        help="run a preset scenario and print its metrics",
        description="Simulate a preset (see `uavtrack presets`) and print its metrics; optionally "
        "write figures, an animation, CSV and NPZ. Output paths are checked before the run.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    run.add_argument("scenario", metavar="SCENARIO", help=f"one of: {', '.join(presets.PRESETS)}")
    run.add_argument("--controller", choices=("gs-pd", "pd"), default=None, help="default: gs-pd")
    run.add_argument(
        "--camera",
        choices=("ideal", "rendered"),
        default=None,
        help="ideal: exact projections with noise (default); rendered: rendered frames through the "
        "marker-free front end (needs uavtrack[vision])",
    )
    run.add_argument("--switching", choices=("vector", "axis"), default=None, help="default: vector")
    run.add_argument("--duration", type=float, default=None, metavar="S", help="simulated seconds")
    run.add_argument("--seed", type=int, default=None, metavar="N", help="noise seed")
    run.add_argument(
        "--set",
        action="append",
        metavar="FIELD=VALUE",
        help="set any Scenario field (repeatable): numbers, true/false, text, vectors as 1,2,-3, "
        "target_points as x,y,z;x,y,z;...; e.g. --set mass_kg=2.3 --set initial_position=1,2,-3",
    )
    run.add_argument("--json", action="store_true", help="print one JSON object")
    run.add_argument(
        "--plot",
        metavar="DIR",
        default=None,
        help="write PNG figures of the run and of the other controller's run (for comparison) to DIR",
    )
    run.add_argument(
        "--animate",
        metavar="FILE",
        default=None,
        help=f"write the camera view (real and virtual image) as .gif or .mp4 (MP4 needs uavtrack[anim]); "
        f"{ANIMATION_FPS:g} frames per second at {ANIMATION_SPEEDUP:g}x real time",
    )
    run.add_argument("--csv", metavar="FILE", default=None, help="write the time series as CSV")
    run.add_argument("--save", metavar="FILE", default=None, help="write the result as NPZ (uavtrack.load)")

    sub.add_parser(
        "presets",
        help="list the presets: what each is and which fields it changes from hover",
        description="List every preset with a one-line description and the Scenario fields in which "
        "it differs from `hover` (found by comparing the scenarios).",
    ).add_argument("--json", action="store_true", help="print one JSON object")

    figs = sub.add_parser(
        "figures",
        help="regenerate the paper's figures (Figs. 5-17) as PNG",
        description="Simulate every scenario the paper's Figs. 5-17 need (both controllers) and write "
        "one PNG per figure to DIR (created if missing). About 7 s.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    figs.add_argument("directory", metavar="DIR", help="output directory (created with its parents)")
    figs.add_argument("--dpi", type=int, default=100, help="resolution of the PNG files (default 100)")
    figs.add_argument(
        "--no-progress",
        action="store_true",
        help="no progress bar (there is none anyway when stderr is not a terminal)",
    )

    t2 = sub.add_parser("table2", help="reproduce the paper's Table 2 beside the paper's values")
    t2.add_argument("--duration", type=float, default=60.0, metavar="S", help="seconds per run (default 60)")
    t2.add_argument("--json", action="store_true", help='print {"rows": [...]}')

    from uavtrack import campaign
    from uavtrack.mavlink import cli as mavlink_cli

    campaign.add_cli_parser(sub)
    mavlink_cli.add_cli_parser(sub)

    gains = sub.add_parser("gains", help="check the gain conditions (26)-(27), (48)-(49) of a preset")
    gains.add_argument("scenario", metavar="SCENARIO", nargs="?", default="hover")
    gains.add_argument("--json", action="store_true")
    gains.add_argument(
        "--strict", action="store_true", help=f"exit with {EXIT_RUN_NOT_OK} when a condition fails"
    )
    return parser


# ---------------------------------------------------------------------------------------------
# Commands
# ---------------------------------------------------------------------------------------------


def _cmd_run(args: argparse.Namespace) -> int:
    scenario = _scenario(args)
    # Everything that can be checked is checked before the simulation.
    if scenario.camera_model == "rendered":
        _require_module("cv2", "--camera rendered")
    if args.animate is not None:
        check_output_file(args.animate, "--animate")
        if Path(args.animate).suffix.lower() not in (".gif", ".mp4"):
            raise ValueError(f"--animate {args.animate}: the file must end in .gif or .mp4")
        if Path(args.animate).suffix.lower() == ".mp4":
            _require_module("imageio_ffmpeg", f"--animate {args.animate}: MP4 output")
    for flag, path in (("--csv", args.csv), ("--save", args.save)):
        if path is not None:
            check_output_file(path, flag)
    if args.plot is not None:
        check_output_dir(args.plot, "--plot")

    result = runner.simulate(scenario)
    info = summary(result)
    written: list[str] = []
    if args.plot is not None:
        written += _write_plots(result, args.plot)
    if args.animate is not None:
        from uavtrack.plotting import animate_camera

        with _writing(f"--animate {args.animate}"):
            animate_camera(result, args.animate, fps=ANIMATION_FPS, speedup=ANIMATION_SPEEDUP)
        seconds = result.duration / ANIMATION_SPEEDUP
        written.append(
            f"{args.animate} (plays at {ANIMATION_SPEEDUP:g}x real time: {result.duration:g} s of flight "
            f"in {seconds:g} s)"
        )
    if args.csv is not None:
        with _writing(f"--csv {args.csv}"):
            written.append(str(result.to_csv(args.csv)))
    if args.save is not None:
        with _writing(f"--save {args.save}"):
            written.append(str(result.save(args.save)))
    if args.json:
        print(json.dumps(_jsonable(info)))
    else:
        _print_run(result, info)
        for path in written:
            print(f"wrote {path}")
    return EXIT_OK if result.ok else EXIT_RUN_NOT_OK


def _print_run(result: simulation.SimulationResult, info: dict[str, Any]) -> None:
    scenario = result.scenario
    print(f"{scenario.name} ({scenario.controller}): {result.message}")
    print(f"desired height {info['desired_height_m']:.4f} m")
    steady = info["steady_state"]
    if not steady:
        return
    lo, hi = info["steady_state_window_s"]
    print(f"steady state over t = {lo:g}-{hi:g} s (m):      mean  amplitude  accuracy(3 sigma)")
    for axis, st in steady.items():
        label = "z (e_h)" if axis == "z" else axis
        print(f"  {label:<8} {st['mean']:+10.4f} {st['amplitude']:10.4f} {st['accuracy']:10.4f}")
    print(settling(result).describe())
    print(f"centroid max distance from image centre: {info['centroid_max_px']:.2f} px")
    rms = info["velocity_estimate_rms_mps"]
    note = (
        " (sensor noise is off in this preset: the estimate is exact up to rounding)"
        if noise_free(scenario)
        else ""
    )
    print(f"velocity estimate RMS error: {rms:.2e} m/s{note}")


def _save_figure(fig: Any, path: Path, dpi: int) -> None:
    from uavtrack.plotting import save_figure

    with _writing(str(path)):
        save_figure(fig, path, dpi=dpi)


def _write_plots(result: simulation.SimulationResult, directory: str) -> list[str]:
    """The run's figures, the other controller's (its baseline) and the two compared."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from uavtrack.plotting import scenario_figures

    other = "pd" if result.scenario.controller == "gs-pd" else "gs-pd"
    baseline = runner.simulate(result.scenario.replace(controller=other))
    out = Path(directory)
    with _writing(f"--plot {directory}"):
        out.mkdir(parents=True, exist_ok=True)
    name = result.scenario.name
    figures = {}
    for run in (result, baseline):
        compared = baseline if run is result else None
        for key, fig in scenario_figures(run, compared).items():
            joint = key in ("errors", "comparison")  # both controllers in one figure
            figures[f"{name}_{key}" if joint else f"{name}_{run.scenario.controller}_{key}"] = fig
    written = []
    for stem, fig in figures.items():
        path = out / f"{stem}.png"
        _save_figure(fig, path, dpi=110)
        plt.close(fig)
        written.append(str(path))
    return written


def _cmd_presets(args: argparse.Namespace) -> int:
    rows = []
    for name in presets.PRESETS:
        changes = presets.changes_from_hover(name)
        rows.append({"name": name, "description": presets.describe(name), "changes_from_hover": changes})
    if args.json:
        doc = {
            r["name"]: {
                "description": r["description"],
                "changes_from_hover": {k: list(v) for k, v in r["changes_from_hover"].items()},
            }
            for r in rows
        }
        print(json.dumps(_jsonable(doc)))
        return EXIT_OK
    width = max(len(r["name"]) for r in rows)
    for r in rows:
        print(f"{r['name']:<{width}}  {r['description']}")
        changes = r["changes_from_hover"]
        text = ", ".join(f"{k}={_show(v[1])}" for k, v in changes.items()) if changes else "(the reference)"
        print(f"{'':<{width}}  changes from hover: {text}")
    print("run one with `uavtrack run NAME`; change any field with --set FIELD=VALUE")
    return EXIT_OK


def _show(value: Any) -> str:
    """A value as --set takes it."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, tuple) and value and isinstance(value[0], tuple):
        return f"<{len(value)} points>"
    if isinstance(value, tuple):
        return ",".join(f"{v:g}" for v in value)
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def _cmd_figures(args: argparse.Namespace) -> int:
    if args.dpi <= 0:
        raise ValueError(f"--dpi must be > 0, got {args.dpi}")
    check_output_dir(args.directory, "figures")
    from uavtrack.figures import generate

    progress = not args.no_progress and sys.stderr.isatty()
    with _writing(f"figures {args.directory}"):
        paths = generate(args.directory, dpi=args.dpi, progress=progress)
    for path in paths:
        print(f"wrote {path}")
    return EXIT_OK


def _cmd_table2(args: argparse.Namespace) -> int:
    from uavtrack.table2 import format_table, table2

    if not (math.isfinite(args.duration) and args.duration > 0):
        raise ValueError(f"--duration must be finite and > 0, got {args.duration:g}")
    rows = table2(duration_s=args.duration)
    if args.json:
        print(json.dumps(_jsonable({"rows": rows})))
    else:
        print(format_table(rows))
    return EXIT_OK


def _cmd_gains(args: argparse.Namespace) -> int:
    scenario = presets.get(args.scenario)
    report = _core.check_gains(scenario.to_config())
    code = EXIT_RUN_NOT_OK if args.strict and not report["all_satisfied"] else EXIT_OK
    if args.json:
        print(json.dumps(_jsonable(report)))
        return code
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
    return code


def _dispatch(args: argparse.Namespace) -> int:
    if args.command == "run":
        return _cmd_run(args)
    if args.command == "presets":
        return _cmd_presets(args)
    if args.command == "table2":
        return _cmd_table2(args)
    if args.command == "campaign":
        from uavtrack import campaign

        return campaign.run_cli(args)
    if args.command == "figures":
        return _cmd_figures(args)
    if args.command in ("companion", "loopback"):
        return int(args.handler(args))
    return _cmd_gains(args)


def _error(message: object) -> None:
    text = " ".join(str(message).split())  # one line, whatever the message
    print(f"uavtrack: error: {text}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code (see ``EPILOG``)."""
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        return _dispatch(args)
    except CommandError as exc:
        _error(exc)
        return exc.code
    except OutputPathError as exc:
        _error(exc)
        return EXIT_IO
    except RunNotOkError as exc:
        _error(exc)
        return EXIT_RUN_NOT_OK
    except ImportError as exc:  # an optional extra that is not installed
        if exc.name in EXTRAS:
            extra = EXTRAS[exc.name]
            _error(
                f"{args.command} needs {exc.name}, which is not installed: pip install 'uavtrack[{extra}]'"
            )
        elif "pip install 'uavtrack[" in str(exc):  # the module's own message names the extra
            _error(exc)
        else:
            raise
        return EXIT_MISSING_EXTRA
    except (ValueError, TypeError) as exc:
        _error(exc)
        return EXIT_USAGE
    except KeyboardInterrupt:
        _error("interrupted")
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())

"""Command line of uavtrack.mavlink: ``uavtrack companion`` and ``uavtrack loopback``.

``add_cli_parser(subparsers)`` adds both subcommands; each sets ``args.handler`` (the function
to call with the parsed arguments, returning the exit code). Importing this module needs no
pymavlink: the handlers say in one line which extra to install.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import queue
import sys
import threading
import time
from pathlib import Path
from typing import Any

from uavtrack._io import EXIT_IO, EXIT_MISSING_EXTRA, EXIT_OK, EXIT_RUN_NOT_OK, EXIT_USAGE, atomic_open


def add_cli_parser(subparsers: Any) -> None:
    """Add ``companion`` and ``loopback`` to an argparse ``subparsers`` object."""
    comp = subparsers.add_parser(
        "companion",
        help="fly the vision controller on PX4 / ArduPilot over MAVLink (needs uavtrack[mavlink])",
        description="Connect to a vehicle, pair camera frames with its ATTITUDE, run the supervised "
        "controller and stream SET_ATTITUDE_TARGET (or LANDING_TARGET) at the camera rate. Stops "
        "commanding, logs why and exits when the vehicle's messages stop, the target stays lost "
        "beyond the hold time or the vehicle leaves OFFBOARD / GUIDED_NOGPS. See docs/flight.md. "
        "Exit status: 0 normal end, 1 stopped by a failsafe, 2 usage, 3 I/O, 4 missing extra.",
    )
    comp.add_argument(
        "--connect",
        required=True,
        metavar="URL",
        help="pymavlink connection string, e.g. udpin:127.0.0.1:14540",
    )
    comp.add_argument(
        "--video",
        metavar="SOURCE",
        default=None,
        help="camera for cv2.VideoCapture (device index, file or URL); features by uavtrack.vision.FrontEnd",
    )
    comp.add_argument(
        "--features",
        metavar="FILE",
        default="-",
        help='without --video: JSON lines {"t": exposure s (vehicle clock), "features_px": [[u, n], ...], '
        '"flow_px": [[du, dn], ...]} from FILE ("-": stdin, the default)',
    )
    comp.add_argument(
        "--landing-target", choices=("px4", "ardupilot"), default=None, help="send LANDING_TARGET instead"
    )
    comp.add_argument(
        "--scenario", default="hover", metavar="PRESET", help="camera, gains and supervisor of this preset"
    )
    comp.add_argument(
        "--hover-throttle", type=float, default=0.5, metavar="T", help="MPC_THR_HOVER / MOT_THST_HOVER (0.5)"
    )
    comp.add_argument("--duration", type=float, default=600.0, metavar="S", help="stop after S seconds (600)")
    comp.add_argument(
        "--connect-timeout",
        type=float,
        default=5.0,
        metavar="S",
        help="wait S seconds for the vehicle's HEARTBEAT (5)",
    )
    comp.add_argument("--log", metavar="FILE", default=None, help="write the event log and counters as JSON")
    comp.add_argument("--json", action="store_true", help="print the final report as one JSON object")
    comp.set_defaults(handler=run_companion_cli)

    loop = subparsers.add_parser(
        "loopback",
        help="fly a preset through the companion and a vehicle double over UDP on 127.0.0.1",
        description="A test double of a flight controller (uavtrack's own plant and attitude loop, "
        "not PX4) speaks MAVLink on 127.0.0.1 with the companion, in lockstep. Reports the message "
        "rates seen on the wire, the command latency, the final status and the steady state.",
    )
    loop.add_argument("scenario", metavar="SCENARIO", help="a preset name (uavtrack presets)")
    loop.add_argument(
        "--camera",
        choices=("ideal", "noisy"),
        default="ideal",
        help="ideal features, or with the preset's pixel noise",
    )
    loop.add_argument(
        "--landing-target", choices=("px4", "ardupilot"), default=None, help="send LANDING_TARGET instead"
    )
    loop.add_argument(
        "--autopilot", choices=("px4", "ardupilot"), default="px4", help="HEARTBEAT flavour of the double"
    )
    loop.add_argument(
        "--duration", type=float, default=None, metavar="S", help="simulated seconds (default: the preset's)"
    )
    loop.add_argument(
        "--compare", action="store_true", help="also run the preset in-process and report the differences"
    )
    loop.add_argument("--json", action="store_true", help="print one JSON object")
    loop.set_defaults(handler=run_loopback_cli)


def _error(message: str) -> None:
    print(f"uavtrack: error: {message}", file=sys.stderr)


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    return obj


def _check_output(path: str) -> str | None:
    """Why ``path`` cannot be written, or None."""
    p = Path(path)
    if p.is_dir():
        return f"{path}: is a directory"
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        return f"{path}: no such directory {parent}"
    if not os.access(parent, os.W_OK):
        return f"{path}: directory {parent} is not writable"
    return None


class _QueuedFrames:
    """A frame source fed by a reader thread through ``self._queue`` (None: the end)."""

    _queue: queue.Queue[Any]

    def poll(self, timeout: float) -> Any:
        try:
            frame = self._queue.get(timeout=timeout)
        except queue.Empty:
            return None
        if frame is None:
            raise StopIteration
        return frame


class _JsonLineFrames(_QueuedFrames):
    """Frames read as JSON lines from a file or stdin, on a thread (poll never blocks long)."""

    def __init__(self, stream: Any, frame_type: Any) -> None:
        self._queue: queue.Queue[Any] = queue.Queue(maxsize=64)
        self._frame_type = frame_type
        self.error: str | None = None
        threading.Thread(target=self._read, args=(stream,), daemon=True).start()

    def _read(self, stream: Any) -> None:
        import numpy as np

        try:
            for number, line in enumerate(stream, 1):
                if not line.strip():
                    continue
                try:
                    d = json.loads(line)
                    frame = self._frame_type(
                        float(d["t"]),
                        np.asarray(d["features_px"], dtype=float).reshape(-1, 2),
                        np.asarray(d["flow_px"], dtype=float).reshape(-1, 2),
                        None if d.get("arrival_t") is None else float(d["arrival_t"]),
                    )
                except (ValueError, KeyError, TypeError) as exc:
                    self.error = f"features line {number}: {exc}"
                    break
                self._queue.put(frame)
        except ValueError:  # the stream was closed under us: the run is over
            pass
        finally:
            self._queue.put(None)


class _VideoFrames(_QueuedFrames):
    """Frames grabbed from cv2.VideoCapture on a thread, stamped with time.monotonic()."""

    def __init__(self, source: str, image_frame: Any) -> None:
        import cv2

        self._cv2 = cv2
        self._capture = cv2.VideoCapture(int(source) if source.isdigit() else source)
        if not self._capture.isOpened():
            raise OSError(f"--video {source}: cannot open the video source")
        self._queue: queue.Queue[Any] = queue.Queue(maxsize=4)
        self._image_frame = image_frame
        threading.Thread(target=self._grab, daemon=True).start()

    def _grab(self) -> None:
        try:
            while True:
                ok, image = self._capture.read()
                t = time.monotonic()
                if not ok:
                    break
                if image.ndim == 3:  # the front end works on grey levels
                    image = self._cv2.cvtColor(image, self._cv2.COLOR_BGR2GRAY)
                if self._queue.full():  # keep the newest: a late frame is worth less
                    self._queue.get_nowait()
                self._queue.put(self._image_frame(t, image, t))
        finally:
            self._queue.put(None)


def run_companion_cli(args: argparse.Namespace) -> int:
    """Handler of ``uavtrack companion``."""
    from uavtrack import presets

    if args.log is not None and (why := _check_output(args.log)):
        _error(why)
        return EXIT_IO
    try:
        scenario = presets.get(args.scenario)
    except ValueError as exc:
        _error(str(exc))
        return EXIT_USAGE
    try:
        from uavtrack.mavlink.companion import Companion, CompanionConfig
    except ImportError as exc:
        _error(str(exc))
        return EXIT_MISSING_EXTRA
    opened = _companion_input(args, scenario)
    if isinstance(opened, int):
        return opened
    frames, front_end, clock, stream = opened
    try:
        config = CompanionConfig(
            connect=args.connect,
            output="attitude" if args.landing_target is None else args.landing_target,
            hover_throttle=args.hover_throttle,
            duration_s=args.duration,
            connect_timeout_s=args.connect_timeout,
            frame_clock=clock,
        )
    except ValueError as exc:
        _error(str(exc))
        return EXIT_USAGE

    def show(event: Any) -> None:
        if not args.json:
            t_v = "-" if math.isnan(event.t_vehicle) else f"{event.t_vehicle:.3f}"
            print(f"[{event.t_wall:8.3f} s | vehicle {t_v} s] {event.kind}: {event.detail}", flush=True)

    try:
        companion = Companion(config, scenario, on_event=show)
    except (OSError, ValueError) as exc:
        _error(f"--connect {args.connect}: {exc}")
        return EXIT_IO
    try:
        report = companion.run(frames, front_end=front_end)
    except KeyboardInterrupt:
        _error("interrupted; no more commands are sent")
        return 130
    finally:
        companion.conn.close()
        if stream is not None and stream is not sys.stdin:
            stream.close()
    return _companion_summary(args, report, frames)


def _companion_input(args: argparse.Namespace, scenario: Any) -> int | tuple[Any, Any, str, Any]:
    """The frames of ``uavtrack companion`` (a video through the front end, or JSON lines of
    features): (frames, front end or None, frame clock, the JSON stream or None), or an exit
    code after an error message."""
    from uavtrack import flight

    if args.video is None:
        try:
            stream = sys.stdin if args.features == "-" else open(args.features, encoding="utf-8")  # noqa: SIM115
        except OSError as exc:
            _error(f"--features {args.features}: {exc.strerror or exc}")
            return EXIT_IO
        return _JsonLineFrames(stream, flight.Frame), None, "vehicle", stream
    try:
        import cv2  # noqa: F401

        from uavtrack.vision import FrontEnd  # type: ignore[attr-defined]
    except ImportError as exc:
        _error(f"--video needs OpenCV and uavtrack.vision ({exc})")
        return EXIT_MISSING_EXTRA
    try:
        frames: Any = _VideoFrames(args.video, flight.ImageFrame)
    except OSError as exc:
        _error(str(exc))
        return EXIT_IO
    from uavtrack.mavlink.vehicle import camera_of

    front_end = FrontEnd(camera=camera_of(scenario), expected_corners=len(scenario.target_points))
    return frames, front_end, "local", None


def _companion_summary(args: argparse.Namespace, report: Any, frames: Any) -> int:
    """Write the report of ``uavtrack companion`` (--log, stdout) and return the exit code."""
    info = report.to_dict()
    if getattr(frames, "error", None):
        info["input_error"] = frames.error
    if args.log is not None:
        with atomic_open(args.log) as f:
            json.dump(_jsonable(info), f, indent=1)
    if args.json:
        print(json.dumps(_jsonable(info)))
    else:
        print(
            f"stopped: {report.stop_reason}; {report.frames} frames, {len(report.command_wall_s)} commands sent"
        )
    if getattr(frames, "error", None):
        _error(frames.error)
        return EXIT_USAGE
    return EXIT_OK if report.ok else EXIT_RUN_NOT_OK


def run_loopback_cli(args: argparse.Namespace) -> int:
    """Handler of ``uavtrack loopback``."""
    from uavtrack import presets

    try:
        scenario = presets.get(args.scenario)
        if args.duration is not None:
            scenario = scenario.replace(duration_s=args.duration)
    except (ValueError, TypeError) as exc:
        _error(str(exc))
        return EXIT_USAGE
    try:
        from uavtrack.mavlink.loopback import run_loopback
    except ImportError as exc:
        _error(str(exc))
        return EXIT_MISSING_EXTRA
    output = "attitude" if args.landing_target is None else args.landing_target
    lb = run_loopback(scenario, camera=args.camera, output=output, autopilot=args.autopilot)
    info = lb.summary()
    if args.compare:
        info["in_process"] = compare_in_process(lb, args.camera)
    if args.json:
        print(json.dumps(_jsonable(info)))
    else:
        _print_loopback(info)
    return EXIT_OK if lb.status == "ok" else EXIT_RUN_NOT_OK


def compare_in_process(lb: Any, camera: str = "ideal") -> dict[str, Any]:
    """The same scenario, with the sensors the loopback camera measures
    (:func:`~uavtrack.mavlink.loopback.in_process_equivalent`), run by uavtrack.simulate, and how
    far the loopback is from it."""
    import numpy as np

    from uavtrack.analysis import steady_state
    from uavtrack.mavlink.loopback import in_process_equivalent
    from uavtrack.simulation import simulate

    scenario = in_process_equivalent(lb.result.scenario, camera)
    ref = simulate(scenario)
    changed = {k: v for k, v in scenario.to_dict().items() if lb.result.scenario.to_dict()[k] != v}
    out: dict[str, Any] = {"status": ref.status, "sensors_as_the_loopback_camera": changed}
    n = min(len(ref.t), len(lb.result.t))
    out["max_position_difference_m"] = (
        float(np.max(np.abs(ref.position[:n] - lb.result.position[:n]))) if n else None
    )
    try:
        a, b = steady_state(lb.result), steady_state(ref)
    except ValueError:
        return out
    out["steady_state"] = {axis: s.to_dict() for axis, s in b.items()}
    out["steady_state_difference"] = {
        axis: {k: a[axis].to_dict()[k] - b[axis].to_dict()[k] for k in ("mean", "amplitude", "accuracy")}
        for axis in b
    }
    return out


def _print_loopback(info: dict[str, Any]) -> None:
    print(
        f"{info['scenario']} over MAVLink loopback: {info['status']} "
        f"({info['sim_time_s']:g} s simulated in {info['wall_time_s']:.2f} s)"
    )
    print(
        f"frames {info['frames']}, commands sent {info['commands_sent']}, received {info['commands_received']}"
    )
    for side, table in info["wire"].items():
        rates = ", ".join(f"{k} {v['per_sim_s']:.1f}/s" for k, v in table.items())
        print(f"  {side.replace('_', ' ')}: {rates}")
    lat = info["latency_ms"]["command"]
    if lat:
        print(
            f"command latency (frame -> command at the vehicle): mean {lat['mean']:.2f} ms, "
            f"p95 {lat['p95']:.2f} ms, max {lat['max']:.2f} ms"
        )
    steady = info["steady_state"]
    if steady:
        lo, hi = info["steady_state_window_s"]
        print(f"steady state over t = {lo:g}-{hi:g} s (m):      mean  amplitude  accuracy(3 sigma)")
        for axis, st in steady.items():
            print(f"  {axis:<8} {st['mean']:+10.4f} {st['amplitude']:10.4f} {st['accuracy']:10.4f}")
    ref = info.get("in_process")
    if ref and "steady_state_difference" in ref:
        print(
            f"in-process run: {ref['status']}; max |position difference| {ref['max_position_difference_m']:.2e} m"
        )
    for e in info["events"]:
        if e["kind"] not in ("connected", "mode", "engaged"):
            print(f"  event {e['kind']} at vehicle t = {e['t_vehicle']} s: {e['detail']}")

"""Running a scenario in the compiled core, and the result it returns."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from uavtrack import _core, export
from uavtrack.scenario import Scenario

TRACKING_MODES = ("tracking", "hold", "search")
"""Names of the supervisor modes, indexed by SimulationResult.tracking_mode."""


class OutputInfo(NamedTuple):
    """One recorded output as the core's registry defines it (``cpp/src/recorder.cpp``)."""

    name: str
    unit: str
    width: int  # components per sample; 0: per feature, shape (T, N, 2)
    components: str  # comma-separated component names, "" for a scalar
    frame: str
    dtype: str  # "float64", "uint8" or "bool"
    description: str


OUTPUTS: dict[str, OutputInfo] = {row["name"]: OutputInfo(**row) for row in _core.output_schema()}
"""Every recorded output, from the compiled core's registry, in recording order."""

ARRAY_FIELDS: tuple[str, ...] = tuple(OUTPUTS)
"""Names of the time-series fields of :class:`SimulationResult` (first axis time)."""


def _shape(info: OutputInfo) -> str:
    if info.width == 0:
        return "(T, N, 2)"
    return "(T,)" if info.width == 1 else f"(T, {info.width})"


def _result_docstring() -> str:
    lines = [
        "A recorded closed-loop run. NED frame, SI units; T samples, N target features.",
        "",
        "Time series (from the core's output registry; None when not recorded, see ``outputs``):",
    ]
    for info in OUTPUTS.values():
        frame = f", {info.frame}" if info.frame else ""
        lines.append(f"    {info.name}: {_shape(info)} {info.dtype} [{info.unit}{frame}] {info.description}.")
    lines += [
        "Run information:",
        '    events: list of {"t": s, "kind": "target_lost" | "target_reacquired" | "target_acquired"}.',
        "    desired_height: true z_d from the target geometry (m).",
        '    status: "ok" or how the run ended ("target_lost", "ground_contact", "diverged", ...).',
        "    message: a human-readable status with the time it happened.",
        "    scenario: the scenario that produced it.",
        "    extra: what a run outside the core adds (a rendered run: the true corner pixels and the",
        "        front end's corner and flow errors, see uavtrack.vision.closed_loop).",
        "Measured quantities are held between camera frames (sample-and-hold at the camera rate).",
    ]
    return "\n".join(lines)


class _ResultMethods:
    """Methods of :class:`SimulationResult` (its array fields come from the output registry)."""

    @property
    def ok(self) -> bool:
        """Whether the run completed its full duration."""
        return self.status == "ok"

    @property
    def nan_in_commands(self) -> bool:
        """Whether any commanded thrust, torque or attitude is not finite (never, by design)."""
        arrays = (self.thrust, self.torque, self.attitude_cmd)  # type: ignore[attr-defined]
        return not all(np.isfinite(a).all() for a in arrays if a is not None)

    @property
    def duration(self) -> float:
        """Last recorded time (s)."""
        return float(self.t[-1]) if len(self.t) else 0.0  # type: ignore[attr-defined]

    def __repr__(self) -> str:
        return (
            f"SimulationResult(scenario={self.scenario.name!r}, controller={self.scenario.controller!r}, "  # type: ignore[attr-defined]
            f"samples={len(self.t)}, status={self.status!r})"  # type: ignore[attr-defined]
        )

    def save(self, path: str | Path) -> Path:
        """Write to a compressed NPZ file; :func:`uavtrack.load` reads it back exactly."""
        return export.save(self, path)

    def to_csv(self, path: str | Path) -> Path:
        """Write a flat CSV time-series table with a "name [unit]" header."""
        return export.to_csv(self, path)

    def to_dict(self) -> dict[str, Any]:
        """Plain Python types for JSON (NaN and inf become None)."""
        return export.to_dict(self)

    @classmethod
    def _from_core(cls, raw: dict[str, Any], scenario: Scenario) -> SimulationResult:
        for name in ARRAY_FIELDS:
            if name in raw:
                raw[name].setflags(write=False)
        names = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
        return cls(**{k: v for k, v in raw.items() if k in names}, scenario=scenario)


SimulationResult = dataclasses.make_dataclass(
    "SimulationResult",
    [(name, Any, dataclasses.field(default=None)) for name in ARRAY_FIELDS]
    + [
        ("events", list, dataclasses.field(default_factory=list)),
        ("desired_height", float, dataclasses.field(default=float("nan"))),
        ("status", str, dataclasses.field(default="ok")),
        ("message", str, dataclasses.field(default="ok")),
        ("scenario", Any, dataclasses.field(default=None)),
        ("extra", dict, dataclasses.field(default_factory=dict)),
    ],
    bases=(_ResultMethods,),
    frozen=True,
    eq=False,
)
SimulationResult.__module__ = __name__
SimulationResult.__doc__ = _result_docstring()


def simulate_batch(
    scenarios: Sequence[Scenario],
    threads: int = 0,
    streams: Sequence[int] | None = None,
    outputs: Sequence[str] | None = None,
) -> list[SimulationResult]:
    """Run independent scenarios in parallel on ``threads`` C++ threads (0: every core), with
    the GIL released. Run ``i`` draws its sensor noise from ``(scenario.seed, streams[i])``
    (default ``streams[i] = i``), so the results do not depend on the thread count and any run
    can be replayed alone with :func:`simulate_batch` ``([scenario], streams=[i])``. Streams are
    integers in ``[0, 2**60)`` (each run uses a block of 16 generators). ``outputs`` names the
    time series to record (default: all; time is always recorded). Ctrl-C cancels the batch."""
    scenarios = list(scenarios)
    for i, s in enumerate(scenarios):
        if not isinstance(s, Scenario):
            raise TypeError(f"scenarios[{i}] must be a uavtrack.Scenario, got {type(s).__name__}")
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 0:
        raise ValueError(f"threads must be an integer >= 0 (0: all cores), got {threads!r}")
    if streams is not None:
        streams = [_stream(x, f"streams[{i}]") for i, x in enumerate(streams)]
        if len(streams) != len(scenarios):
            raise ValueError(
                f"streams must have one entry per scenario ({len(scenarios)}), got {len(streams)}"
            )
    outputs = None if outputs is None else list(outputs)
    raws = _core.simulate_batch([s.to_config() for s in scenarios], threads, streams, outputs)
    return [SimulationResult._from_core(raw, s) for raw, s in zip(raws, scenarios)]


def _stream(value: Any, name: str) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an integer in [0, 2**60), got {type(value).__name__} {value!r}")
    if not 0 <= int(value) < 2**60:
        raise ValueError(f"{name} must be an integer in [0, 2**60), got {value!r}")
    return int(value)


def simulate(scenario: Scenario, outputs: Sequence[str] | None = None) -> SimulationResult:
    """Run ``scenario`` entirely in the compiled core (the GIL is released while it runs; Ctrl-C
    stops it within about 20 ms). ``outputs`` names the time series to record (default: all)."""
    if not isinstance(scenario, Scenario):
        raise TypeError(f"scenario must be a uavtrack.Scenario, got {type(scenario).__name__}")
    if scenario.camera_model == "rendered":
        raise ValueError(
            "camera_model 'rendered' runs frame by frame through uavtrack.vision: use "
            "uavtrack.simulate (uavtrack.runner.simulate), not uavtrack.simulation.simulate"
        )
    raw = _core.simulate(scenario.to_config(), 0, None if outputs is None else list(outputs))
    return SimulationResult._from_core(raw, scenario)


class Simulator:
    """The closed loop frame by frame, for sensor models written outside the core.

    ``advance()`` runs the plant (and the attitude loop) in C++ up to the next camera instant
    and returns True while a frame is awaited; read the truth (``state``, ``target``), then hand
    in the frame with ``submit(features_px, flow_px, rpy, body_rates, height)`` (real-image
    pixels, origin at the image's top-left corner, u along body x, n along body y; one row per
    target feature, NaN where not seen), or ``submit_sensor_frame()`` for the built-in ideal
    sensor model, or ``skip_frame()`` for a lost frame. ``result()`` gives the
    :class:`SimulationResult` once ``advance()`` returned False. Fed the built-in sensor
    model's frames, it reproduces :func:`simulate` bit for bit::

        sim = uavtrack.Simulator(scenario)
        while sim.advance():
            f = sim.sensor_frame()
            sim.submit(f["features_px"], f["flow_px"], f["rpy"], f["body_rates"], f["height"])
        result = sim.result()
    """

    def __init__(self, scenario: Scenario, stream: int = 0, outputs: Sequence[str] | None = None) -> None:
        if not isinstance(scenario, Scenario):
            raise TypeError(f"scenario must be a uavtrack.Scenario, got {type(scenario).__name__}")
        self.scenario = scenario
        self._sim = _core.Simulator(
            scenario.to_config(), _stream(stream, "stream"), None if outputs is None else list(outputs)
        )
        self.advance = self._sim.advance
        self.sensor_frame = self._sim.sensor_frame
        self.submit = self._sim.submit
        self.submit_sensor_frame = self._sim.submit_sensor_frame
        self.skip_frame = self._sim.skip_frame

    @property
    def time(self) -> float:
        """Current simulated time (s)."""
        return float(self._sim.time)

    @property
    def state(self) -> dict[str, np.ndarray]:
        """True state: position, velocity (NED), attitude (rpy), body_rates."""
        return self._sim.state

    @property
    def target(self) -> dict[str, np.ndarray]:
        """Target motion: ``offset`` of its points from ``scenario.target_points``, ``velocity``."""
        return self._sim.target

    @property
    def mode(self) -> str:
        """Supervisor mode: tracking, hold or search."""
        return str(self._sim.mode)

    @property
    def finished(self) -> bool:
        return bool(self._sim.finished)

    def result(self) -> SimulationResult:
        """The recorded run, once finished."""
        return SimulationResult._from_core(self._sim.result(), self.scenario)


def load(path: str | Path, *, max_bytes: int = export.MAX_LOAD_BYTES) -> SimulationResult:
    """Read a result written by :meth:`SimulationResult.save`. The file is checked before
    any array is read (:func:`uavtrack.export.read`): a malformed or hostile file raises
    ValueError naming the file and what is wrong, and one whose arrays would need more than
    ``max_bytes`` bytes is refused without allocating them."""
    arrays, meta, scenario = export.read(path, ARRAY_FIELDS, max_bytes=max_bytes)
    return SimulationResult(
        **arrays,
        desired_height=float(meta["desired_height"]),
        status=meta["status"],
        message=meta["message"],
        events=[{"t": float(e["t"]), "kind": e["kind"]} for e in meta["events"]],
        scenario=scenario,
    )

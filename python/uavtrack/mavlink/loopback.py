"""The loopback rig: the companion flying the vehicle double over real UDP MAVLink on 127.0.0.1.

``run_loopback(scenario)`` binds the companion to an ephemeral port on 127.0.0.1, starts the
double (a thread) sending to it, runs the companion in the calling thread until the double has
flown the scenario (or a failsafe stops it), and returns a :class:`LoopbackResult`: the
recorded truth as a :class:`uavtrack.SimulationResult` (so every analysis applies), the
companion's and the double's reports, the message rates seen on the wire and the measured
command latency. Lockstep, so deterministic; bounded in wall time; it stops by itself.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from typing import Any

import numpy as np

from uavtrack import export
from uavtrack.analysis import steady_state
from uavtrack.mavlink._link import connect, local_port
from uavtrack.mavlink.companion import Companion, CompanionConfig, CompanionReport
from uavtrack.mavlink.vehicle import LoopbackCamera, QueueFrames, VehicleDoubleLink, VehicleReport
from uavtrack.scenario import Scenario
from uavtrack.simulation import ARRAY_FIELDS, SimulationResult

CAMERAS = ("ideal", "noisy")


def in_process_equivalent(scenario: Scenario, camera: str = "ideal") -> Scenario:
    """The scenario as the loopback's built-in camera measures it, for comparing a loopback run
    with ``uavtrack.simulate``: the loopback camera images the target points only (no ground
    features) and without latency; "ideal" gives exact features (no pixel or flow noise),
    "noisy" keeps the scenario's noise (from other random draws, so only statistics compare)."""
    changes: dict[str, Any] = {"camera_latency_s": 0.0, "ground_features": 0}
    if camera == "ideal":
        changes.update(pixel_std_px=0.0, flow_std_px_s=0.0)
    return scenario.replace(**changes)


@dataclass
class LoopbackResult:
    """One loopback run.

    Attributes:
        result: the double's recorded truth as a SimulationResult (estimates from the
            companion's log where it processed a frame; NaN elsewhere).
        companion: the companion's report (events, commands, drops).
        vehicle: the double's report (messages, latencies, landing targets, events).
        status: "ok" when the companion ran to the end of the frames and the plant flew the
            whole scenario; otherwise the companion's stop reason or the plant's status.
    """

    result: SimulationResult
    companion: CompanionReport
    vehicle: VehicleReport
    status: str

    def wire_rates(self) -> dict[str, dict[str, dict[str, float]]]:
        """Messages per simulated second and per wall second, as each side received them, over
        the time the companion was running (its first to its last frame, plus one period)."""
        period = 1.0 / self.result.scenario.camera_rate_hz
        exposures = self.companion.exposure_s
        sim = (exposures[-1] - exposures[0] + period) if exposures else self.vehicle.sim_time_s
        sim = max(sim, 1e-9)
        wall = max(self.companion.wall_duration_s, 1e-9)

        def table(counts: Any) -> dict[str, dict[str, float]]:
            return {
                kind: {"count": int(n), "per_sim_s": n / sim, "per_wall_s": n / wall}
                for kind, n in sorted(counts.items())
            }

        return {
            "vehicle_received": table(self.vehicle.messages_received),
            "companion_received": table(self.companion.messages_received),
        }

    def latency_ms(self) -> dict[str, dict[str, float] | None]:
        """Command latency (the double publishes a frame -> receives its command) and the
        companion's step time (frame taken -> command sent), in ms."""
        return {
            "command": _stats_ms(self.vehicle.command_latency_s),
            "companion_step": _stats_ms(self.companion.step_time_s),
        }

    def summary(self) -> dict[str, Any]:
        """The JSON of ``uavtrack loopback --json``."""
        r = self.result
        try:
            stats = {a: s.to_dict() for a, s in steady_state(r).items()}
        except ValueError:
            stats = None
        return {
            "scenario": r.scenario.name,
            "status": self.status,
            "companion_stop_reason": self.companion.stop_reason,
            "plant_status": self.vehicle.plant_status,
            "sim_time_s": self.vehicle.sim_time_s,
            "wall_time_s": self.vehicle.wall_time_s,
            "real_time_factor": self.vehicle.sim_time_s / max(self.vehicle.wall_time_s, 1e-9),
            "frames": self.companion.frames,
            "commands_sent": len(self.companion.command_wall_s),
            "commands_received": len(self.vehicle.commands_t_s),
            "frames_dropped": dict(self.companion.frames_dropped),
            "wire": self.wire_rates(),
            "latency_ms": self.latency_ms(),
            "steady_state": stats,
            "steady_state_window_s": [0.5 * r.scenario.duration_s, r.duration],
            "final_position": [float(x) for x in r.position[-1]] if len(r.t) else None,
            "events": [e.to_dict() for e in self.companion.events],
            "vehicle_events": [{"t": t, "kind": k, "detail": d} for t, k, d in self.vehicle.events],
        }


def _stats_ms(values: list[float]) -> dict[str, float] | None:
    if not values:
        return None
    a = 1e3 * np.asarray(values)
    return {
        "mean": float(a.mean()),
        "p50": float(np.percentile(a, 50)),
        "p95": float(np.percentile(a, 95)),
        "max": float(a.max()),
        "count": int(a.size),
    }


def run_loopback(
    scenario: Scenario,
    *,
    camera: Any = "ideal",
    output: str = "attitude",
    autopilot: str = "px4",
    duration_s: float | None = None,
    hover_throttle: float = 0.5,
    seed: int = 0,
    wall_timeout_s: float = 120.0,
    companion: dict[str, Any] | None = None,
    vehicle: dict[str, Any] | None = None,
    front_end: Any = None,
) -> LoopbackResult:
    """Fly ``scenario`` through the companion and the vehicle double over UDP on 127.0.0.1.

    ``camera``: "ideal" (exact features), "noisy" (the scenario's pixel and flow noise, seeded
    by ``seed``), or any object with ``frame(double, t, hidden)`` returning a
    :class:`uavtrack.flight.Frame` or :class:`uavtrack.flight.ImageFrame` (a rendered camera;
    images then go through ``front_end``, an object with ``process(image, t)``). ``output``: "attitude" (SET_ATTITUDE_TARGET; the double flies it) or "px4" /
    "ardupilot" (LANDING_TARGET; the double holds level and records the reports against the
    truth). ``companion`` / ``vehicle``: extra CompanionConfig fields / VehicleDoubleLink
    keyword arguments (fault injections: kill_stream_at_s, mode_change_at_s, hide_target_at_s).
    """
    if not isinstance(scenario, Scenario):
        raise TypeError(f"scenario must be a uavtrack.Scenario, got {type(scenario).__name__}")
    if isinstance(camera, str):
        if camera not in CAMERAS:
            raise ValueError(f"camera must be one of {', '.join(map(repr, CAMERAS))}, got {camera!r}")
        camera = LoopbackCamera(scenario, noise=camera == "noisy", seed=seed)
    elif not callable(getattr(camera, "frame", None)):
        raise TypeError(
            f"camera must be 'ideal', 'noisy' or have frame(double, t, hidden), got {type(camera).__name__}"
        )
    if duration_s is not None:
        scenario = scenario.replace(duration_s=float(duration_s))
    options = dict(companion or {})
    options.setdefault("duration_s", wall_timeout_s)
    config = CompanionConfig(
        connect="udpin:127.0.0.1:0", output=output, hover_throttle=hover_throttle, **options
    )
    conn = connect(config.connect, config.source_system, config.source_component)
    port = local_port(conn)
    frames = QueueFrames()
    double = VehicleDoubleLink(
        scenario,
        f"udpout:127.0.0.1:{port}",
        frames,
        camera,
        autopilot=autopilot,
        expect="attitude" if output == "attitude" else "landing_target",
        hover_throttle=hover_throttle,
        wall_timeout_s=wall_timeout_s,
        **(vehicle or {}),
    )
    pilot = Companion(config, scenario, connection=conn)
    thread = threading.Thread(target=double.run, name="uavtrack-vehicle-double", daemon=True)
    thread.start()
    try:
        report = pilot.run(frames, front_end=front_end)
    finally:
        double.companion_done.set()
        thread.join(timeout=wall_timeout_s)
        conn.close()
    if thread.is_alive():  # pragma: no cover - the double is bounded by wall_timeout_s
        raise RuntimeError("the vehicle double did not stop")
    result = _result(scenario, double, report)
    status = "ok"
    if double.report.error:
        status = f"vehicle_error: {double.report.error}"
    elif double.report.plant_status != "ok":
        status = double.report.plant_status
    elif report.stop_reason != "frames_ended":
        status = report.stop_reason
    return LoopbackResult(result=result, companion=report, vehicle=double.report, status=status)


def _result(scenario: Scenario, double: VehicleDoubleLink, report: CompanionReport) -> SimulationResult:
    """The double's truth as a SimulationResult; estimates and modes from the companion's log."""
    raw = double.double.trajectory()
    t = raw["t"]
    T, N = len(t), len(scenario.target_points)
    nan = math.nan
    fill: dict[str, Any] = {
        "features_px": np.full((T, N, 2), nan),
        "virtual_features_px": np.full((T, N, 2), nan),
        "centroid_px": np.full((T, 2), nan),
        "radius_px": np.full(T, nan),
        "rel_position_est": np.full((T, 3), nan),
        "rel_velocity_est": np.full((T, 3), nan),
        "switching_outer": np.zeros(T, bool),
        "switching_inner": np.zeros(T, bool),
        "tracking_mode": np.zeros(T, np.uint8),
        "features_rejected": np.zeros(T, np.uint8),
        "height_rejected": np.zeros(T, bool),
        "frame_dropped": np.ones(T, bool),
    }
    # Sample-and-hold of the companion's per-frame log onto the record instants.
    codes = {"tracking": 0, "hold": 1, "search": 2}
    times = np.round(np.asarray(report.exposure_s) * 1000.0).astype(np.int64)
    record_ms = np.round(t * 1000.0).astype(np.int64)
    idx = np.searchsorted(times, record_ms, side="right") - 1
    for i, j in enumerate(idx):
        if j < 0:
            continue
        fill["tracking_mode"][i] = codes.get(report.modes[j], 2)
        fill["rel_position_est"][i], fill["rel_velocity_est"][i] = report.estimates[j]
        fill["frame_dropped"][i] = times[j] != record_ms[i]
    fields = {k: raw[k] for k in ARRAY_FIELDS if k in raw}
    fields.update(fill)
    for name in ARRAY_FIELDS:
        if name not in fields:  # an output the loopback does not measure: NaN (or 0) in its layout
            dtype, shape = export.field_layout(name, T, len(scenario.target_points))
            fields[name] = np.full(shape, np.nan) if dtype.kind == "f" else np.zeros(shape, dtype)
        fields[name] = np.asarray(fields[name])
        fields[name].setflags(write=False)
    events = [
        {"t": e.t_vehicle, "kind": e.kind}
        for e in report.events
        if e.kind in ("target_lost", "target_reacquired", "target_acquired")
    ]
    status = (
        raw["status"]
        if raw["status"] != "ok"
        else ("ok" if report.stop_reason == "frames_ended" else report.stop_reason)
    )
    return SimulationResult(
        **fields,
        events=events,
        desired_height=float(raw["desired_height"]),
        status=status,
        message=status if status != "ok" else "ok",
        scenario=scenario,
    )

"""The closed loop on rendered frames (docs/model.md §11): ``camera_model = "rendered"``.

Per camera frame the plant and the attitude loop run in C++ up to the camera instant
(:class:`uavtrack.Simulator`); the :class:`~uavtrack.vision.Renderer` draws the frame the camera
sees at the true state, the :class:`~uavtrack.vision.FrontEnd` finds and tracks the target's
corners and the ground features in it, and only what the front end measured goes to the
supervised controller, with the IMU attitude, gyro and altimeter of the simulation's own sensor
model. The truth is recorded beside it (``result.extra``): the true corner pixels, the
per-frame corner error (px RMS) and corner-flow error (px/s RMS) against the exact projection.

The rendered frame shows the state at the camera instant (no latency: ``camera_latency_s``
delays only the IMU and altimeter samples paired with it). The occlusion fault
(``occlusion_start_s``, ``occlusion_duration_s``) renders the ground without the target.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from uavtrack import _core
from uavtrack.scenario import Scenario
from uavtrack.simulation import SimulationResult, Simulator
from uavtrack.vision.frontend import FrontEnd
from uavtrack.vision.render import Renderer

MAX_GROUND = int(_core.MAX_FEATURES)


def _exact_flow(
    camera: _core.Camera, points: np.ndarray, point_velocity: np.ndarray, x: dict[str, Any]
) -> np.ndarray:
    m = _core.observe(
        points,
        x["position"],
        x["attitude"],
        velocity=x["velocity"],
        body_rates=x["body_rates"],
        point_velocities=point_velocity,
        camera=camera,
    )
    return np.asarray(m.px), np.asarray(m.px_rate)


def simulate_rendered(
    scenario: Scenario, renderer: Renderer | None = None, front_end: FrontEnd | None = None, stream: int = 0
) -> SimulationResult:
    """Fly ``scenario`` with rendered frames and the marker-free front end (see the module)."""
    if not isinstance(scenario, Scenario):
        raise TypeError(f"scenario must be a uavtrack.Scenario, got {type(scenario).__name__}")
    camera = scenario.camera()
    points = np.asarray(scenario.target_points, dtype=float)
    n = len(points)
    renderer = (
        Renderer(camera=camera, target_points=points, seed=scenario.seed) if renderer is None else renderer
    )
    front_end = FrontEnd(camera=camera, expected_corners=n) if front_end is None else front_end
    sim = Simulator(scenario, stream=stream)
    nan_rows = np.full((n, 2), np.nan)
    true_px, true_flow, meas_px, meas_flow, frame_t = [], [], [], [], []
    while sim.advance():
        t, x, target = sim.time, sim.state, sim.target
        start, length = scenario.occlusion_start_s, scenario.occlusion_duration_s
        image = renderer.render(
            x["position"],
            x["attitude"],
            target["offset"],
            t,
            velocity=x["velocity"],
            body_rates=x["body_rates"],
            target_velocity=target["velocity"],
            hide_target=length > 0 and start <= t < start + length,  # the occlusion fault
        )
        d = front_end.process(image, t + 1e-9 if t == 0 else t)
        px = d.features_px if len(d.features_px) == n else nan_rows
        flow = d.flow_px if len(d.flow_px) == n else nan_rows
        imu = sim.sensor_frame()  # the simulation's own IMU and altimeter for this frame
        ground, ground_flow = d.ground_features_px[:MAX_GROUND], d.ground_flow_px[:MAX_GROUND]
        ok = np.isfinite(ground).all(axis=1) & np.isfinite(ground_flow).all(axis=1)
        sim.submit(px, flow, imu["rpy"], imu["body_rates"], imu["height"], ground[ok], ground_flow[ok])
        tp, tf = _exact_flow(camera, points + target["offset"], np.tile(target["velocity"], (n, 1)), x)
        true_px.append(tp)
        true_flow.append(tf)
        meas_px.append(px)
        meas_flow.append(flow)
        frame_t.append(t)
    result = sim.result()
    true_px_a, meas_px_a = np.array(true_px), np.array(meas_px)
    true_flow_a, meas_flow_a = np.array(true_flow), np.array(meas_flow)
    extra = {
        "camera_model": "rendered",
        "frame_t": np.array(frame_t),
        "features_true_px": true_px_a,
        "features_measured_px": meas_px_a,
        "feature_error_px": _rms_rows(meas_px_a - true_px_a),
        "flow_error_px_s": _rms_rows(meas_flow_a - true_flow_a),
    }
    return _with_extra(result, extra)


def _rms_rows(err: np.ndarray) -> np.ndarray:
    """Per frame: RMS over the measured corners of the pixel error (NaN when none measured)."""
    sq = np.sum(err**2, axis=2)  # (F, N)
    out = np.full(len(sq), np.nan)
    for i, row in enumerate(sq):
        ok = np.isfinite(row)
        if ok.any():
            out[i] = float(np.sqrt(np.mean(row[ok])))
    return out


def _with_extra(result: SimulationResult, extra: dict[str, Any]) -> SimulationResult:
    import dataclasses

    return dataclasses.replace(result, extra={**result.extra, **extra})


def rendered_summary(result: SimulationResult) -> dict[str, float]:
    """Per-run figures of a rendered run: corner error (px RMS over the run), corner-flow error
    (px/s RMS), the fraction of frames with every corner measured, and the velocity-estimate
    error (m/s RMS while tracking)."""
    e = result.extra
    fe, ff = e["feature_error_px"], e["flow_error_px_s"]
    all_measured = np.isfinite(e["features_measured_px"]).all(axis=(1, 2))
    tracking = result.tracking_mode == 0
    dv = result.rel_velocity_est[tracking] - result.rel_velocity_true[tracking]
    return {
        "feature_error_px_rms": float(np.sqrt(np.nanmean(fe**2))),
        "flow_error_px_s_rms": float(np.sqrt(np.nanmean(ff**2))),
        "frames_all_corners_measured": float(np.mean(all_measured)),
        "velocity_estimate_error_mps_rms": float(np.sqrt(np.mean(np.sum(dv**2, axis=1))))
        if len(dv)
        else float("nan"),
    }

"""Cost of a rendered camera frame: render + front end per 160 x 120 frame, and each alone.

    python bench/bench_vision.py [--frames N] [--quick] [--json FILE]

A hover above the paper's rectangle at 1.7 m (the height the observation circle asks for)
with a slow drift and rocking, 100 Hz frames: each frame is rendered (textured ground and
target, anti-aliasing, sensor noise) and processed by the front end (LK tracking of the 4
corners and 16 ground features, sub-pixel edge fits, flow). A second scene does the same at
6 m with the irregular target. The figures are medians over the frames after the first (the
first frame runs the full detection; its cost is printed separately), in wall-clock time and
in this thread's CPU time (the latter is less disturbed by other work on a shared machine).
Target (issue 13): render + front end <= 1 ms per frame. Nothing here asserts on time.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import time
from typing import Any

import numpy as np

import uavtrack as ut

TARGET_US = 1000.0


def _scene(frames: int, h: float, pts: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, float]]:
    poses = []
    for k in range(frames):
        t = 0.01 * k
        position = np.array([0.05 + 0.1 * math.sin(0.7 * t), -0.04 + 0.08 * math.cos(0.5 * t), -h])
        rpy = np.array([0.05 * math.sin(1.3 * t), -0.04 * math.cos(1.1 * t), 0.2 + 0.1 * t])
        poses.append((position, rpy, t))
    return poses


def _measure(vision: Any, name: str, frames: int, h: float, pts: np.ndarray) -> dict[str, Any]:
    renderer = vision.Renderer(target_points=pts)
    fe = vision.FrontEnd(expected_corners=len(pts))
    poses = _scene(frames, h, pts)
    renderer.render(*poses[0][:2], t=poses[0][2])  # build the noise bank outside the timing
    wall_r, wall_f, cpu_r, cpu_f = [], [], [], []
    statuses: dict[str, int] = {}
    first_us = math.nan
    for k, (position, rpy, t) in enumerate(poses):
        c0, w0 = time.thread_time(), time.perf_counter()
        img = renderer.render(position, rpy, t=t)
        c1, w1 = time.thread_time(), time.perf_counter()
        d = fe.process(img, t)
        c2, w2 = time.thread_time(), time.perf_counter()
        statuses[d.status.value] = statuses.get(d.status.value, 0) + 1
        if k == 0:
            first_us = (w2 - w1) * 1e6
            continue
        wall_r.append((w1 - w0) * 1e6)
        wall_f.append((w2 - w1) * 1e6)
        cpu_r.append((c1 - c0) * 1e6)
        cpu_f.append((c2 - c1) * 1e6)
    both_wall = [a + b for a, b in zip(wall_r, wall_f)]
    both_cpu = [a + b for a, b in zip(cpu_r, cpu_f)]

    def stats(x: list[float]) -> dict[str, float]:
        return {"median": statistics.median(x), "p90": float(np.percentile(x, 90)), "max": max(x)}

    return {
        "scene": name,
        "frames": frames,
        "render_plus_front_end_us": {"wall": stats(both_wall), "cpu": stats(both_cpu)},
        "render_us": {"wall": stats(wall_r), "cpu": stats(cpu_r)},
        "front_end_us": {"wall": stats(wall_f), "cpu": stats(cpu_f)},
        "first_frame_detection_us": first_us,
        "statuses": statuses,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=1000, help="frames per scene (default 1000)")
    parser.add_argument("--quick", action="store_true", help="100 frames per scene (CI smoke run)")
    parser.add_argument("--json", help="also write the figures to this JSON file")
    args = parser.parse_args(argv)
    try:
        from uavtrack import vision
    except ImportError as exc:
        print(f"bench_vision: {exc}")
        return 0
    import cv2

    frames = 100 if args.quick else max(10, args.frames)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else math.nan
    print(
        f"uavtrack.vision frame cost, 160 x 120, {frames} frames per scene "
        f"(OpenCV {cv2.__version__}, {cv2.getNumThreads()} threads; load average {load:.1f} on {os.cpu_count()} CPUs)"
    )
    results = [
        _measure(vision, "rectangle at 1.7 m", frames, 1.7, np.array(ut.RECTANGLE)),
        _measure(vision, "irregular at 6 m", frames, 6.0, np.array(ut.IRREGULAR)),
    ]
    header = f"{'scene':20s} {'figure':22s} {'wall median':>12s} {'wall p90':>9s} {'cpu median':>11s}  target"
    print(header)
    print("-" * len(header))
    for r in results:
        for key, label, target in (
            ("render_plus_front_end_us", "render + front end", f"<= {TARGET_US:.0f} us"),
            ("render_us", "render alone", ""),
            ("front_end_us", "front end alone", ""),
        ):
            w, c = r[key]["wall"], r[key]["cpu"]
            verdict = ""
            if target:
                verdict = f"{target}: {'met' if w['median'] <= TARGET_US else 'NOT met'}"
            print(
                f"{r['scene']:20s} {label:22s} {w['median']:9.0f} us {w['p90']:6.0f} us {c['median']:8.0f} us  {verdict}"
            )
        print(
            f"{r['scene']:20s} {'first frame (detect)':22s} {r['first_frame_detection_us']:9.0f} us"
            f"   statuses {r['statuses']}"
        )
    # The rendered closed loop: a whole run through Simulator + renderer + front end.
    import time

    duration = 10.0 if args.quick else 60.0
    scenario = ut.presets.hover_real(duration_s=duration, camera_model="rendered")
    start = time.perf_counter()
    run = ut.simulate(scenario)
    wall = time.perf_counter() - start
    limit = 10.0 * duration / 60.0
    print(
        f"{'hover-real rendered':20s} {f'{duration:.0f} s closed loop':22s} {wall:9.2f} s"
        f"   target <= {limit:.1f} s: {'met' if wall <= limit else 'NOT met'} (status {run.status})"
    )
    if args.json:
        from uavtrack._io import atomic_open

        with atomic_open(args.json, "w") as fh:
            json.dump({"load_average": load, "results": results}, fh, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

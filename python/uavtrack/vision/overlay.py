"""Frames with the front end's detections drawn on them (for animations and reports)."""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np

from uavtrack.vision.frontend import Detection

__all__ = ["draw_detection"]

_STATUS_COLOURS = {  # BGR
    "ok": (80, 200, 80),
    "acquired": (80, 200, 80),
    "reacquired": (80, 200, 200),
    "partial": (0, 180, 255),
    "lost": (60, 60, 230),
    "searching": (60, 60, 230),
}


def draw_detection(
    image: np.ndarray,
    detection: Detection,
    truth_px: Any = None,
    scale: int = 3,
    flow_scale_s: float = 0.05,
    label: bool = True,
) -> np.ndarray:
    """A BGR uint8 copy of ``image`` enlarged ``scale`` times (nearest neighbour, so pixels stay
    visible) with the detection drawn on it: measured corners (filled, numbered by row, with
    their flow as a line of ``flow_scale_s`` seconds of motion), predicted positions of lost
    corners (hollow), ground features (small dots with their flow), the true corners
    ``truth_px`` (N x 2, white crosses) if given, and the status in the corner."""
    if not isinstance(image, np.ndarray) or image.dtype != np.uint8 or image.ndim not in (2, 3):
        raise ValueError("image must be a uint8 array (H, W) or (H, W, 3)")
    if not isinstance(scale, (int, np.integer)) or not 1 <= scale <= 16:
        raise ValueError(f"scale must be an integer in [1, 16], got {scale!r}")
    bgr = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR) if image.ndim == 2 else image.copy()
    out = cv2.resize(bgr, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
    shift = 4  # fixed-point bits for sub-pixel drawing

    def pt(u: float, n: float) -> tuple[int, int]:
        # pixel (u, n) -> the enlarged image's OpenCV coordinates (pixel centres on integers)
        return round((u * scale - 0.5) * (1 << shift)), round((n * scale - 0.5) * (1 << shift))

    colour = _STATUS_COLOURS.get(detection.status.value, (255, 255, 255))
    for (u, n), (fu, fn) in zip(detection.ground_features_px, detection.ground_flow_px):
        cv2.circle(out, pt(u, n), 2 << shift, (255, 160, 0), -1, cv2.LINE_AA, shift)
        cv2.line(
            out,
            pt(u, n),
            pt(u + fu * flow_scale_s, n + fn * flow_scale_s),
            (255, 160, 0),
            1,
            cv2.LINE_AA,
            shift,
        )
    if truth_px is not None:
        for u, n in np.asarray(truth_px, dtype=float).reshape(-1, 2):
            if np.isfinite(u) and np.isfinite(n):
                cv2.drawMarker(
                    out,
                    (round(u * scale - 0.5), round(n * scale - 0.5)),
                    (255, 255, 255),
                    cv2.MARKER_CROSS,
                    4 * scale,
                    1,
                )
    measured = detection.measured
    for k, ((u, n), (pu, pn)) in enumerate(zip(detection.features_px, detection.predicted_px)):
        if measured[k]:
            cv2.circle(out, pt(u, n), 3 << shift, colour, -1, cv2.LINE_AA, shift)
            fu, fn = detection.flow_px[k]
            if np.isfinite(fu) and np.isfinite(fn):
                cv2.line(
                    out,
                    pt(u, n),
                    pt(u + fu * flow_scale_s, n + fn * flow_scale_s),
                    colour,
                    2,
                    cv2.LINE_AA,
                    shift,
                )
            cv2.putText(
                out,
                str(k),
                (int(u * scale) + 6, int(n * scale) - 6),
                cv2.FONT_HERSHEY_SIMPLEX,
                0.45,
                colour,
                1,
                cv2.LINE_AA,
            )
        elif np.isfinite(pu) and np.isfinite(pn):
            cv2.circle(out, pt(pu, pn), 4 << shift, colour, 1, cv2.LINE_AA, shift)
    if label:
        text = detection.status.value
        if detection.events:
            text += " " + ",".join(detection.events)
        cv2.putText(out, text, (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, colour, 1, cv2.LINE_AA)
    return out

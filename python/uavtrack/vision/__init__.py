"""Pixels in the loop: a rendered camera and a marker-free front end (docs/vision.md).

``Renderer`` draws grey frames of the target on textured ground through the pinhole camera;
``FrontEnd`` finds the target in any grey frame, tracks its corners and ground features with
pyramidal Lucas-Kanade and measures their optic flow, for the controller. Needs OpenCV
(``pip install "uavtrack[vision]"``).
"""

from __future__ import annotations

try:
    import cv2  # noqa: F401
except ImportError as exc:  # the core package works without OpenCV; only this subpackage needs it
    raise ImportError('uavtrack.vision needs OpenCV: pip install "uavtrack[vision]"') from exc

from uavtrack.vision.frontend import Detection, FrontEnd, FrontEndParams, TrackStatus, nearest_rows
from uavtrack.vision.overlay import draw_detection
from uavtrack.vision.render import Renderer, RenderParams, render

__all__ = [
    "Detection",
    "FrontEnd",
    "FrontEndParams",
    "RenderParams",
    "Renderer",
    "TrackStatus",
    "draw_detection",
    "nearest_rows",
    "render",
]

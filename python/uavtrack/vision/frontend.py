"""The marker-free front end: target corners, ground features and their optic flow from frames.

Per frame (docs/vision.md has the full description and the state table):

1. Track: pyramidal Lucas-Kanade (``cv2.calcOpticalFlowPyrLK``) moves the last corners and
   ground features from the previous frame to this one; its status output is checked, and
   points that fail or leave the image are dropped.
2. Corners: each edge of the predicted polygon is located to sub-pixel accuracy from the grey
   levels across it and the corners are the intersections of the fitted edge lines. Corners
   that cannot be measured (outside the image, covered, washed out) keep a prediction (from the
   motion of the measured corners, or of the ground) so that they keep their row.
3. Detection, when there is no target yet or when tracking has degraded: threshold the frame
   at a few levels (Otsu's and levels between the median and the brightest), take the outer
   contours, keep convex blobs with the expected corner count (``cv2.approxPolyDP``) whose
   edges all have contrast, and pick the one with the strongest edges. A re-detection takes
   the rows of the prediction (the same corner keeps its row).
4. Ground: ``cv2.goodFeaturesToTrack`` outside the target, tracked by LK; tracks that
   disagree with the ground's common motion (an affine fit) are dropped.
5. Flow: displacement over the frame interval: the corners' from their measured positions in
   both frames, the ground's from LK (px/s; it is the mean rate over the interval, i.e. the
   rate half a frame earlier).

Pixels are uavtrack's (u, n): ``image[row, col]`` has its centre at (u, n) = (col + 0.5,
row + 0.5) (see :mod:`uavtrack.vision.render`).
"""

from __future__ import annotations

import dataclasses
import enum
import math
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np

from uavtrack import _core
from uavtrack.vision._corners import EdgeFit, refine_polygon, signed_area

__all__ = ["Detection", "FrontEnd", "FrontEndParams", "TrackStatus", "nearest_rows"]


class TrackStatus(str, enum.Enum):
    """What the front end knows about the target after a frame (compares equal to its value)."""

    SEARCHING = "searching"
    """No target has been found yet (or its identity was given up after a long loss)."""
    ACQUIRED = "acquired"
    """The target was found for the first time, all corners measured."""
    OK = "ok"
    """All corners measured."""
    PARTIAL = "partial"
    """Some corners measured; the others are outside the image or not found (covered,
    washed out), and keep a predicted position (NaN in ``features_px``)."""
    LOST = "lost"
    """No corner measured; the rows are predicted for up to ``max_lost_frames`` frames."""
    REACQUIRED = "reacquired"
    """All corners measured again for the first time after a lost frame."""


@dataclass(frozen=True)
class FrontEndParams:
    """Options of :class:`FrontEnd` (pixels in px, grey levels 0-255)."""

    expected_corners: int | None = None
    """Corners of the target polygon (4 for the rectangle, 6 for the irregular target); None:
    as many as ``approx_epsilon`` gives at the first detection."""
    polarity: str = "auto"
    """"bright" (target brighter than the ground), "dark", or "auto" (either; fixed at detection)."""
    roi_px: tuple[float, float, float, float] | None = None
    """(u_min, n_min, u_max, n_max): where to look for the first detection (None: everywhere)."""
    min_area_px: float = 12.0
    """Smallest target blob (px²)."""
    min_solidity: float = 0.9
    """Smallest area / convex-hull area of a target blob (the targets are convex)."""
    approx_epsilon: float = 0.025
    """Polygon fit tolerance as a fraction of the perimeter (only without ``expected_corners``)."""
    min_edge_step: float = 15.0
    """Smallest grey-level step across an edge for it to count while tracking."""
    min_detect_step: float = 40.0
    """Smallest mean grey-level step across every edge of a new detection (the default ground
    texture's own blobs reach about 38)."""
    max_edge_residual_px: float = 0.5
    """Largest RMS distance of a new detection's edge points from their straight lines (px)."""
    edge_step_ratio: float = 0.4
    """... and at least this fraction of the target's recent edge step."""
    edge_search_px: float = 3.0
    """How far across a predicted edge the edge is looked for (px)."""
    edge_samples: int = 12
    """Profiles read across each edge."""
    max_corner_jump_px: float = 3.0
    """A refined corner further than this from its prediction is not measured (px)."""
    border_margin_px: float = 1.0
    """Corners closer than this to the image border count as outside (px)."""
    lk_window_px: int = 11
    """Lucas-Kanade window side (px, odd)."""
    lk_levels: int = 1
    """Lucas-Kanade pyramid levels above the image (1: ground tracks survive image motion up to
    about 10 px per frame; each further level doubles it, at about 30 % more LK time)."""
    lk_max_error: float = 12.0
    """Largest LK patch error (mean absolute grey-level difference) of a kept track, or 4 times
    the frame's median error if that is larger (an illumination change raises them all)."""
    ground_max_features: int = 16
    """Ground features tracked at most (the velocity estimator takes at most uavtrack.MAX_FEATURES)."""
    ground_min_features: int = 10
    """Below this many ground tracks, new features are detected."""
    ground_quality: float = 0.01
    """``qualityLevel`` of ``cv2.goodFeaturesToTrack``."""
    ground_min_distance_px: float = 10.0
    """Least distance between ground features (px)."""
    ground_target_margin_px: float = 6.0
    """Ground features stay this far outside the target (px)."""
    ground_outlier_px: float = 1.0
    """Ground tracks further than this from the ground's common (affine) motion are dropped (px)."""
    max_lost_frames: int = 50
    """Frames without a measured corner during which the rows are still predicted."""
    redetect_after_frames: int = 3
    """Frames with corners not found inside the image before a full detection is tried."""
    illumination_change: float = 0.15
    """Relative change of the mean grey level from the last frame reported as an event."""
    blur_width_px: float = 1.3
    """Median edge width (RMS of the gradient across edges, px) above which motion blur is reported."""
    corner_flow: str = "difference"
    """Corner optic flow from "difference" (of the measured corners in the last two frames) or
    "lk" (the Lucas-Kanade displacement from the last measured corner)."""
    channel_order: str = "bgr"
    """Channel order of colour frames: "bgr" (OpenCV) or "rgb"."""

    def validate(self) -> None:
        """Raise ValueError naming the first invalid field and its value."""

        def pos(name: str) -> tuple[str, bool, str]:
            v = getattr(self, name)
            return name, _finite(v) and v > 0, "> 0"

        def nonneg(name: str) -> tuple[str, bool, str]:
            v = getattr(self, name)
            return name, _finite(v) and v >= 0, ">= 0"

        def integer(name: str, lo: int, hi: int) -> tuple[str, bool, str]:
            v = getattr(self, name)
            ok = isinstance(v, (int, np.integer)) and not isinstance(v, bool) and lo <= v <= hi
            return name, ok, f"an integer in [{lo}, {hi}]"

        ec = self.expected_corners
        checks = [
            (
                "expected_corners",
                ec is None
                or (
                    isinstance(ec, (int, np.integer))
                    and not isinstance(ec, bool)
                    and 3 <= ec <= _core.MAX_FEATURES
                ),
                f"None or an integer in [3, {_core.MAX_FEATURES}]",
            ),
            ("polarity", self.polarity in ("bright", "dark", "auto"), '"bright", "dark" or "auto"'),
            (
                "roi_px",
                self.roi_px is None or _roi_ok(self.roi_px),
                "None or (u_min, n_min, u_max, n_max) with min < max",
            ),
            pos("min_area_px"),
            ("min_solidity", _finite(self.min_solidity) and 0 < self.min_solidity <= 1, "in (0, 1]"),
            ("approx_epsilon", _finite(self.approx_epsilon) and 0 < self.approx_epsilon < 0.5, "in (0, 0.5)"),
            nonneg("min_edge_step"),
            nonneg("min_detect_step"),
            pos("max_edge_residual_px"),
            ("edge_step_ratio", _finite(self.edge_step_ratio) and 0 <= self.edge_step_ratio < 1, "in [0, 1)"),
            ("edge_search_px", _finite(self.edge_search_px) and 1 <= self.edge_search_px <= 10, "in [1, 10]"),
            integer("edge_samples", 3, 64),
            pos("max_corner_jump_px"),
            nonneg("border_margin_px"),
            (
                "lk_window_px",
                isinstance(self.lk_window_px, (int, np.integer))
                and 5 <= self.lk_window_px <= 63
                and self.lk_window_px % 2 == 1,
                "an odd integer in [5, 63]",
            ),
            integer("lk_levels", 0, 6),
            pos("lk_max_error"),
            integer("ground_max_features", 0, 1000),
            integer("ground_min_features", 0, 1000),
            ("ground_quality", _finite(self.ground_quality) and 0 < self.ground_quality < 1, "in (0, 1)"),
            pos("ground_min_distance_px"),
            nonneg("ground_target_margin_px"),
            pos("ground_outlier_px"),
            integer("max_lost_frames", 0, 1_000_000),
            integer("redetect_after_frames", 0, 1_000_000),
            pos("illumination_change"),
            pos("blur_width_px"),
            ("corner_flow", self.corner_flow in ("difference", "lk"), '"difference" or "lk"'),
            ("channel_order", self.channel_order in ("bgr", "rgb"), '"bgr" or "rgb"'),
        ]
        for name, ok, requirement in checks:
            if not ok:
                raise ValueError(f"FrontEndParams.{name} must be {requirement}, got {getattr(self, name)!r}")
        if self.ground_min_features > self.ground_max_features:
            raise ValueError(
                f"FrontEndParams.ground_min_features must be <= ground_max_features ({self.ground_max_features}), "
                f"got {self.ground_min_features}"
            )


def _finite(x: Any) -> bool:
    try:
        return bool(np.isfinite(float(x)))
    except (TypeError, ValueError):
        return False


def _roi_ok(roi: Any) -> bool:
    try:
        r = [float(v) for v in roi]
    except (TypeError, ValueError):
        return False
    return len(r) == 4 and all(math.isfinite(v) for v in r) and r[0] < r[2] and r[1] < r[3]


@dataclass(frozen=True)
class Detection:
    """What one frame gave. Pixels (u, n) in px, flow in px/s; N = the target's corner count
    (0 before the first detection), rows in a stable order from frame to frame."""

    t: float
    """Frame time (s)."""
    status: TrackStatus
    """See :class:`TrackStatus`."""
    features_px: np.ndarray
    """(N, 2) measured corners; NaN rows for corners not measured this frame."""
    flow_px: np.ndarray
    """(N, 2) corner optic flow (displacement between the last two frames over their interval);
    NaN where the corner was not measured in both frames."""
    predicted_px: np.ndarray
    """(N, 2) where each corner was expected this frame (measured or not; NaN if unknown)."""
    lost: tuple[str, ...]
    """Per corner: "" (measured), "left_frame" (predicted outside the image, or closer to its
    border than ``border_margin_px + edge_search_px``) or "not_found" (inside the image but its
    edges were not found: covered, washed out, blurred)."""
    ground_features_px: np.ndarray
    """(M, 2) ground features tracked into this frame."""
    ground_flow_px: np.ndarray
    """(M, 2) their optic flow (px/s)."""
    ground_lost: int
    """Ground tracks dropped this frame (LK failure, left the image, inconsistent motion, on the target)."""
    ground_added: int
    """Ground features detected this frame (tracked from the next frame on)."""
    events: tuple[str, ...]
    """Conditions seen this frame: "illumination_change", "motion_blur", "detection" (a full
    detection ran), "identity_reset" (a re-detection could not be matched to the old rows)."""
    brightness: float
    """Mean grey level of the frame."""
    edge_step: float
    """Median grey-level step across the target's measured edges (NaN if none)."""
    edge_width_px: float
    """Median width of the target's measured edges (px, NaN if none)."""

    @property
    def measured(self) -> np.ndarray:
        """(N,) whether each corner was measured this frame."""
        return np.isfinite(self.features_px[:, 0])

    @property
    def corners_lost(self) -> int:
        """Corners not measured this frame."""
        return sum(1 for r in self.lost if r)

    @property
    def corners_left_frame(self) -> int:
        """Corners predicted outside the image."""
        return self.lost.count("left_frame")

    @property
    def corners_not_found(self) -> int:
        """Corners inside the image whose edges were not found."""
        return self.lost.count("not_found")

    def controller_inputs(self) -> tuple[np.ndarray, np.ndarray]:
        """(features_px, flow_px) of the rows with both measured, compacted in row order: what
        ``uavtrack.Controller.outer_step`` / C++ ``outer_loop_step`` takes (it needs >= 3)."""
        ok = np.isfinite(self.features_px).all(axis=1) & np.isfinite(self.flow_px).all(axis=1)
        return self.features_px[ok], self.flow_px[ok]

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly copy (lists for arrays, None for NaN)."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, np.ndarray):
                out[f.name] = [[None if not np.isfinite(x) else float(x) for x in row] for row in v]
            elif isinstance(v, TrackStatus):
                out[f.name] = v.value
            elif isinstance(v, float):
                out[f.name] = v if math.isfinite(v) else None
            else:
                out[f.name] = list(v) if isinstance(v, tuple) else v
        return out


@dataclass
class _Candidate:
    corners: np.ndarray  # OpenCV pixels, positive signed area
    polarity: float
    fit: EdgeFit = field(repr=False)
    score: float


@dataclass
class _LkTracks:
    """Lucas-Kanade from the last frame: the corners' (OpenCV pixels, NaN when not tracked) and
    the ground features' (``ground_prev`` -> ``ground_next``)."""

    corners: np.ndarray
    corners_ok: np.ndarray
    ground_prev: np.ndarray
    ground_next: np.ndarray
    ground_ok: np.ndarray


@dataclass
class _CornerStep:
    """The corners of this frame (OpenCV pixels, in their rows): the edge fit (None when no
    target), the estimate, which are measured, and the prediction (NaN when none)."""

    fit: EdgeFit | None
    corners: np.ndarray
    measured: np.ndarray
    predicted: np.ndarray


class FrontEnd:
    """Finds the target in grey frames, tracks its corners and ground features, measures optic flow.

    ``FrontEnd(camera=uavtrack.Camera(), **options)`` with the fields of :class:`FrontEndParams`
    as options; ``process(image, t)`` once per frame, in time order, returns a
    :class:`Detection`. ``reset()`` forgets the target and the tracks.
    """

    def __init__(
        self, camera: _core.Camera | None = None, params: FrontEndParams | None = None, **options: Any
    ) -> None:
        self.camera = _core.Camera() if camera is None else camera
        if not isinstance(self.camera, _core.Camera):
            raise TypeError(f"camera must be a uavtrack.Camera, got {type(self.camera).__name__}")
        self.camera.validate()
        unknown = set(options) - {f.name for f in dataclasses.fields(FrontEndParams)}
        if unknown:
            raise TypeError(f"unknown FrontEnd option(s): {', '.join(sorted(unknown))}")
        self.params = dataclasses.replace(FrontEndParams() if params is None else params, **options)
        self.params.validate()
        w, h = float(self.camera.width_px), float(self.camera.height_px)
        if w != round(w) or h != round(h):
            raise ValueError(f"camera width_px and height_px must be whole pixels, got {w} x {h}")
        self.width, self.height = int(w), int(h)
        self._criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 20, 0.01)
        self.reset()

    def reset(self) -> None:
        """Forget the target, the tracks and the last frame."""
        self._prev: np.ndarray | None = None
        self._prev_t = -math.inf
        self._prev_brightness = math.nan
        self._corners = np.zeros((0, 2))  # last estimate per row (OpenCV pixels)
        self._measured = np.zeros(0, bool)
        self._polarity = 0.0
        self._edge_step = math.nan
        self._ever = False
        self._was_lost = False
        self._lost_frames = 0
        self._not_found_frames = 0
        self._ground = np.zeros((0, 2), np.float32)

    # -- public ---------------------------------------------------------------------------------
    def process(self, image: Any, t: float) -> Detection:
        """One frame: ``image`` a uint8 array (H, W) grey, or (H, W, 3|4) colour (converted),
        with H, W = camera.height_px, width_px; ``t`` its time (s), increasing."""
        gray = self._gray(image)
        t = self._check_time(t)
        p = self.params
        dt = t - self._prev_t
        brightness = float(cv2.mean(gray)[0])
        events: list[str] = []
        if (
            math.isfinite(self._prev_brightness)
            and self._prev_brightness > 0
            and abs(brightness / self._prev_brightness - 1.0) > p.illumination_change
        ):
            events.append("illumination_change")
        prev_corners = self._corners.copy()
        lk = self._track_lk(gray, prev_corners)
        if len(prev_corners):
            step = self._track_corners(gray, prev_corners, lk, events)
        else:
            step = self._search(gray, events)
        n = len(step.corners)
        status, lost, n_meas = self._update_status(step.corners, step.measured)
        edge_step, edge_width = self._edge_statistics(step.fit, n_meas, events)
        features = np.where(step.measured[:, None], step.corners, np.nan) if n else np.zeros((0, 2))
        flow = self._corner_flow(step, prev_corners, lk, dt)
        # 4. ground features
        g_px, g_flow, g_lost, keep = self._ground_tracks(
            lk.ground_prev, lk.ground_next, lk.ground_ok, step.corners, dt
        )
        g_added = self._replenish(gray, keep, step.corners if n else None)
        self._remember(step, gray, t, brightness)
        predicted = step.predicted
        return Detection(
            t=t,
            status=status,
            features_px=features + 0.5,
            flow_px=flow,
            predicted_px=predicted + 0.5 if len(predicted) else np.zeros((0, 2)),
            lost=lost,
            ground_features_px=g_px + 0.5,
            ground_flow_px=g_flow,
            ground_lost=g_lost,
            ground_added=g_added,
            events=tuple(events),
            brightness=brightness,
            edge_step=edge_step,
            edge_width_px=edge_width,
        )

    # -- the steps of process() -----------------------------------------------------------------
    def _check_time(self, t: Any) -> float:
        """``t`` as a float: a finite number later than the last frame's."""
        try:
            t = float(t)
        except (TypeError, ValueError):
            raise TypeError(f"t must be a number, got {t!r}") from None
        if not math.isfinite(t):
            raise ValueError(f"t must be finite, got {t!r}")
        if t <= self._prev_t:
            raise ValueError(f"t must increase from frame to frame: got t = {t!r} after {self._prev_t!r}")
        return t

    def _track_lk(self, gray: np.ndarray, prev_corners: np.ndarray) -> _LkTracks:
        """Step 1: Lucas-Kanade on the last corners and the ground features together."""
        p = self.params
        n_c = len(prev_corners)
        lk = _LkTracks(
            corners=np.full((n_c, 2), np.nan),
            corners_ok=np.zeros(n_c, bool),
            ground_prev=self._ground,
            ground_next=np.zeros((0, 2), np.float32),
            ground_ok=np.zeros(0, bool),
        )
        if self._prev is None or not (n_c or len(lk.ground_prev)):
            return lk
        pts = np.vstack([prev_corners.astype(np.float32), lk.ground_prev]).reshape(-1, 1, 2)
        nxt, st, err = cv2.calcOpticalFlowPyrLK(
            self._prev,
            gray,
            pts,
            None,
            winSize=(p.lk_window_px, p.lk_window_px),
            maxLevel=p.lk_levels,
            criteria=self._criteria,
        )
        nxt = nxt.reshape(-1, 2).astype(np.float64)
        err = err.ravel()
        found = st.ravel() == 1
        # the patch error rises for every point at an illumination change: compare each with the
        # frame's median too
        limit = max(p.lk_max_error, 4.0 * _median(err[found].tolist())) if found.any() else p.lk_max_error
        ok = found & (err <= limit) & self._inside(nxt, 0.0)
        lk.corners, lk.corners_ok = nxt[:n_c], ok[:n_c]
        lk.ground_next, lk.ground_ok = nxt[n_c:], ok[n_c:]
        return lk

    def _track_corners(
        self, gray: np.ndarray, prev_corners: np.ndarray, lk: _LkTracks, events: list[str]
    ) -> _CornerStep:
        """Step 2 with rows: refine the predicted corners, retry the missing ones from the
        measured ones' motion, and re-detect when tracking has degraded."""
        predicted = self._predict(
            prev_corners, lk.corners, lk.corners_ok, lk.ground_prev, lk.ground_next, lk.ground_ok
        )
        fit = self._refine(gray, predicted, passes=1)
        measured = fit.corner_ok & ~_outliers(prev_corners, fit.corners, fit.corner_ok, _RIGID_TOL_PX)
        if measured.any() and not measured.all():
            # second attempt: the missing corners where the measured ones' motion puts them
            motion = _fit_motion(prev_corners[measured], fit.corners[measured])
            retry = np.where(measured[:, None], fit.corners, motion(prev_corners))
            fit2 = self._refine(gray, retry, passes=2)
            ok2 = fit2.corner_ok & ~_outliers(prev_corners, fit2.corners, fit2.corner_ok, _RIGID_TOL_PX)
            if ok2.sum() > measured.sum():
                fit, predicted, measured = fit2, retry, ok2
        step = _CornerStep(fit, np.where(measured[:, None], fit.corners, predicted), measured, predicted)
        if measured.all():
            self._not_found_frames = 0
            return step
        # corners seen in the image but not found: after a few such frames (or none measured
        # at all), try a full detection that keeps the rows (only while the whole polygon is in
        # view: a detection needs all its corners)
        p = self.params
        measurable = self._inside(step.corners, p.border_margin_px + p.edge_search_px)
        hidden = np.any(~measured) and bool(measurable.all())
        self._not_found_frames = self._not_found_frames + 1 if hidden else 0
        if not measured.any() or self._not_found_frames > p.redetect_after_frames:
            self._redetect_rows(gray, step, events)
        return step

    def _redetect_rows(self, gray: np.ndarray, step: _CornerStep, events: list[str]) -> None:
        """A full detection that takes the rows of ``step`` (updated in place when found); a
        target elsewhere gets a new identity."""
        events.append("detection")
        cand = self._detect(gray, gray, None)
        if cand is None:
            return
        order = self._match_rows(cand.corners, step.corners)
        if order is None:  # not where the rows were: a new identity
            events.append("identity_reset")
            step.corners = _canonical(cand.corners)
            order = _order_of(cand.corners, step.corners)
            step.predicted = np.full_like(step.corners, np.nan)
            self._measured = np.zeros(len(step.corners), bool)  # no flow this frame
        step.fit = _reorder(cand.fit, order)
        step.corners = step.fit.corners
        step.measured = np.ones(len(step.corners), bool)
        self._not_found_frames = 0

    def _search(self, gray: np.ndarray, events: list[str]) -> _CornerStep:
        """Step 2 without rows: a full detection (in the ROI until a target has been seen)."""
        events.append("detection")
        cand = self._detect(gray, gray, None if self._ever else self.params.roi_px)
        if cand is None:
            corners = np.zeros((0, 2))
            return _CornerStep(None, corners, np.zeros(0, bool), corners)
        if self._ever:
            events.append("identity_reset")  # the rows were given up: they start anew
        corners = _canonical(cand.corners)
        order = _order_of(cand.corners, corners)
        self._polarity = cand.polarity
        return _CornerStep(
            _reorder(cand.fit, order), corners, np.ones(len(corners), bool), np.full_like(corners, np.nan)
        )

    def _update_status(
        self, corners: np.ndarray, measured: np.ndarray
    ) -> tuple[TrackStatus, tuple[str, ...], int]:
        """Step 3: the status, the per-corner reasons and the measured count; updates the
        acquired / lost bookkeeping."""
        p = self.params
        n = len(corners)
        # a corner whose edge profiles would cross the border cannot be measured: "left_frame"
        measurable = self._inside(corners, p.border_margin_px + p.edge_search_px) if n else np.zeros(0, bool)
        lost = tuple(
            "" if measured[k] else ("not_found" if measurable[k] else "left_frame") for k in range(n)
        )
        n_meas = int(measured.sum())
        if n == 0:
            status = TrackStatus.LOST if self._ever else TrackStatus.SEARCHING
        elif n_meas == n:
            if not self._ever:
                status = TrackStatus.ACQUIRED
            elif self._was_lost:
                status = TrackStatus.REACQUIRED
            else:
                status = TrackStatus.OK
            self._was_lost = False
        elif n_meas > 0:
            status = TrackStatus.PARTIAL
        else:
            status = TrackStatus.LOST
        if n and n_meas:
            self._ever = True
        if status is TrackStatus.LOST:
            self._was_lost = True
            self._lost_frames += 1
        else:
            self._lost_frames = 0
        return status, lost, n_meas

    def _edge_statistics(self, fit: EdgeFit | None, n_meas: int, events: list[str]) -> tuple[float, float]:
        """The median edge step and width (NaN without measured edges); tracks the step and
        reports motion blur."""
        edge_step = edge_width = math.nan
        if fit is None or not n_meas:
            return edge_step, edge_width
        good = fit.edge_ok & np.isfinite(fit.edge_contrast)
        if good.any():
            edge_step = _median(fit.edge_contrast[good].tolist())
            edge_width = _median(fit.edge_width[good].tolist())
            self._edge_step = (
                edge_step if not math.isfinite(self._edge_step) else (0.7 * self._edge_step + 0.3 * edge_step)
            )
            if edge_width > self.params.blur_width_px:
                events.append("motion_blur")
        return edge_step, edge_width

    def _corner_flow(
        self, step: _CornerStep, prev_corners: np.ndarray, lk: _LkTracks, dt: float
    ) -> np.ndarray:
        """Step 5: flow (px/s) of the corners measured in both frames, NaN for the others."""
        n = len(step.corners)
        flow = np.full((n, 2), np.nan)
        if n and n == len(prev_corners) and self._prev is not None:
            both = step.measured & self._measured
            if self.params.corner_flow == "lk":
                both &= lk.corners_ok
                flow[both] = (lk.corners[both] - prev_corners[both]) / dt
            else:
                flow[both] = (step.corners[both] - prev_corners[both]) / dt
        return flow

    def _remember(self, step: _CornerStep, gray: np.ndarray, t: float, brightness: float) -> None:
        """Keep this frame's rows and frame for the next one (the rows are given up after
        ``max_lost_frames`` lost frames)."""
        corners, measured = step.corners, step.measured
        if len(corners) and self._lost_frames > self.params.max_lost_frames:
            corners, measured = np.zeros((0, 2)), np.zeros(0, bool)  # give up the rows: search again
        self._corners = corners
        self._measured = measured
        self._prev = gray
        self._prev_t = t
        self._prev_brightness = brightness

    # -- pieces ---------------------------------------------------------------------------------
    def _gray(self, image: Any) -> np.ndarray:
        if not isinstance(image, np.ndarray):
            raise TypeError(
                f"image must be a NumPy array (H, W) or (H, W, 3|4) of uint8, got {type(image).__name__}"
            )
        if image.dtype != np.uint8:
            raise ValueError(f"image must be uint8 (grey levels 0-255), got dtype {image.dtype}")
        if image.ndim == 3 and image.shape[2] in (3, 4):
            bgr = self.params.channel_order == "bgr"
            code = {
                3: cv2.COLOR_BGR2GRAY if bgr else cv2.COLOR_RGB2GRAY,
                4: cv2.COLOR_BGRA2GRAY if bgr else cv2.COLOR_RGBA2GRAY,
            }[image.shape[2]]
            image = cv2.cvtColor(image, code)
        elif image.ndim == 3 and image.shape[2] == 1:
            image = image[:, :, 0]
        elif image.ndim != 2:
            raise ValueError(f"image must have shape (H, W) or (H, W, 3|4), got {image.shape}")
        if image.shape != (self.height, self.width):
            raise ValueError(
                f"image must be {self.height} x {self.width} (camera.height_px x width_px), got {image.shape[0]} x {image.shape[1]}"
            )
        return np.ascontiguousarray(image)

    def _inside(self, pts: np.ndarray, margin: float) -> np.ndarray:
        """Points (OpenCV pixels) at least ``margin`` inside the image [0, W] x [0, H] (in u, n)."""
        u, n = pts[:, 0] + 0.5, pts[:, 1] + 0.5
        return (u >= margin) & (u <= self.width - margin) & (n >= margin) & (n <= self.height - margin)

    def _refine(
        self, imgf: np.ndarray, corners: np.ndarray, passes: int, max_shift_px: float | None = None
    ) -> EdgeFit:
        """``passes`` rounds of edge fits from ``corners``; a corner may move ``max_shift_px``
        (default ``max_corner_jump_px``) per round."""
        p = self.params
        shift = p.max_corner_jump_px if max_shift_px is None else max_shift_px
        min_step = p.min_edge_step
        if math.isfinite(self._edge_step):
            min_step = max(min_step, p.edge_step_ratio * self._edge_step)
        fit = None
        for _ in range(passes):
            fit = refine_polygon(
                imgf,
                corners,
                self._polarity,
                search_px=p.edge_search_px,
                samples=p.edge_samples,
                min_step=min_step,
                max_shift_px=shift,
                border_px=p.border_margin_px,
            )
            corners = fit.corners
        assert fit is not None
        return fit

    def _predict(
        self,
        prev: np.ndarray,
        lk: np.ndarray,
        lk_ok: np.ndarray,
        g_prev: np.ndarray,
        g_next: np.ndarray,
        g_ok: np.ndarray,
    ) -> np.ndarray:
        """This frame's corners: LK where it tracked them, the motion of those elsewhere (or of
        the ground, or none)."""
        lk_ok = lk_ok & ~_outliers(prev, lk, lk_ok, _RIGID_TOL_PX)  # the corners move together
        out = np.where(lk_ok[:, None], lk, np.nan)
        missing = ~lk_ok
        if missing.any():
            if lk_ok.sum() >= 1:
                motion = _fit_motion(prev[lk_ok], lk[lk_ok])
            elif g_ok.sum() >= 3:
                motion = _fit_motion(g_prev[g_ok].astype(np.float64), g_next[g_ok])
            else:
                motion = None
            out[missing] = prev[missing] if motion is None else motion(prev[missing])
        return out

    def _detect(self, gray: np.ndarray, imgf: np.ndarray, roi: tuple[float, ...] | None) -> _Candidate | None:
        """Full detection (section 3 of the module docs); None when no target is found."""
        p = self.params
        H, W = gray.shape
        if roi is None:
            x0, y0, x1, y1 = 0, 0, W, H
        else:
            x0, y0 = max(0, math.floor(roi[0])), max(0, math.floor(roi[1]))
            x1, y1 = min(W, math.ceil(roi[2])), min(H, math.ceil(roi[3]))
            if x1 - x0 < 4 or y1 - y0 < 4:
                return None
        sub = gray[y0:y1, x0:x1]
        polarities = {"bright": (1.0,), "dark": (-1.0,), "auto": (1.0, -1.0)}[p.polarity]
        if self._polarity and p.polarity == "auto" and self._ever:
            polarities = (self._polarity,)
        tried = 0
        best: _Candidate | None = None
        for pol in polarities:
            work = sub if pol > 0 else cv2.bitwise_not(sub)
            for level in _threshold_levels(work):
                _, bw = cv2.threshold(work, level, 255, cv2.THRESH_BINARY)
                contours, _ = cv2.findContours(bw, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
                for c in contours:
                    poly = self._polygon(c, x0, y0, W, H)
                    if poly is None:
                        continue
                    tried += 1
                    if tried > _MAX_CANDIDATES:
                        return best
                    old = self._polarity
                    self._polarity = pol
                    try:
                        # a polygon vertex of an obtuse corner can sit several px along the
                        # edge from the true corner: let the first rounds move it further
                        fit = self._refine(imgf, poly, passes=3, max_shift_px=3 * p.edge_search_px)
                    finally:
                        self._polarity = old
                    if not fit.corner_ok.all():
                        continue
                    score = float(np.min(fit.edge_contrast))
                    if score < p.min_detect_step or float(np.max(fit.edge_residual)) > p.max_edge_residual_px:
                        continue
                    if best is None or score > best.score:
                        best = _Candidate(fit.corners, pol, fit, score)
        return best

    def _polygon(self, contour: np.ndarray, x0: int, y0: int, W: int, H: int) -> np.ndarray | None:
        """The contour's polygon (OpenCV pixels, positive signed area), or None if it is not a
        target candidate (small, touching the border, not convex, wrong corner count)."""
        p = self.params
        area = cv2.contourArea(contour)
        if area < p.min_area_px:
            return None
        bx, by, bw, bh = cv2.boundingRect(contour)
        if bx + x0 <= 0 or by + y0 <= 0 or bx + x0 + bw >= W or by + y0 + bh >= H:
            return None  # touches the image border: corners may be cut off
        hull = cv2.convexHull(contour)
        hull_area = cv2.contourArea(hull)
        if hull_area <= 0 or area / hull_area < p.min_solidity:
            return None
        perimeter = cv2.arcLength(hull, True)
        if p.expected_corners is None:
            poly = cv2.approxPolyDP(hull, p.approx_epsilon * perimeter, True)
        else:
            poly = _approx_exact(hull, p.expected_corners, perimeter)
        if poly is None or len(poly) < 3:
            return None
        poly = poly.reshape(-1, 2).astype(np.float64) + np.array([x0, y0], dtype=np.float64)
        # contour pixels lie on the inside of the blob's edge: move the vertices half a pixel out
        centre = poly.mean(axis=0)
        radial = poly - centre
        poly = poly + 0.5 * radial / np.maximum(np.hypot(radial[:, 0], radial[:, 1]), 1e-9)[:, None]
        if signed_area(poly) < 0:
            poly = poly[::-1].copy()
        return poly

    def _match_rows(self, found: np.ndarray, rows: np.ndarray) -> np.ndarray | None:
        """The order of ``found`` that puts each corner on the row of the nearest prediction:
        the cyclic shift with the smallest mean distance, if that is within a few px per corner."""
        if len(found) != len(rows):
            return None
        ok = np.isfinite(rows).all(axis=1)
        reliable = ok & self._measured if len(self._measured) == len(rows) else ok
        if reliable.sum() >= 2:  # rows measured in the last frame are where their corners were
            ok = reliable
        if not ok.any():
            return None
        n = len(found)
        best, best_d = None, math.inf
        for shift in range(n):
            order = np.roll(np.arange(n), -shift)
            d = float(np.mean(np.hypot(*(found[order][ok] - rows[ok]).T)))
            if d < best_d:
                best, best_d = order, d
        limit = max(8.0, 0.25 * math.sqrt(max(abs(signed_area(found)), 1.0)))
        return best if best_d <= limit else None

    def _ground_tracks(
        self, g_prev: np.ndarray, g_next: np.ndarray, g_ok: np.ndarray, corners: np.ndarray, dt: float
    ) -> tuple[np.ndarray, np.ndarray, int, np.ndarray]:
        """Ground tracks kept this frame: positions, flow, how many were dropped, and the kept
        positions (float32) for the next frame."""
        p = self.params
        if len(g_prev) == 0 or len(g_next) == 0:
            return np.zeros((0, 2)), np.zeros((0, 2)), 0, np.zeros((0, 2), np.float32)
        ok = g_ok & self._inside(g_next, 0.5 * p.lk_window_px)
        if len(corners) >= 3 and np.isfinite(corners).all():
            ok &= ~_near_polygon(g_next, corners, p.ground_target_margin_px)
        src_l, dst_l = g_prev.tolist(), g_next.tolist()
        idx = [i for i, k in enumerate(ok.tolist()) if k]
        if len(idx) >= 4:
            # gross failures first (a coarse pyramid level can send a track far off), then the
            # tracks that disagree with the others' affine motion
            du = sorted(dst_l[i][0] - src_l[i][0] for i in idx)[len(idx) // 2]
            dv = sorted(dst_l[i][1] - src_l[i][1] for i in idx)[len(idx) // 2]
            spread = {
                i: math.hypot(dst_l[i][0] - src_l[i][0] - du, dst_l[i][1] - src_l[i][1] - dv) for i in idx
            }
            limit = max(3.0, 4.0 * sorted(spread.values())[len(idx) // 2])
            idx = [i for i in idx if spread[i] <= limit]
            if len(idx) >= 4:
                a, b, c, d, e, f, _ = _affine_fit([src_l[i] for i in idx], [dst_l[i] for i in idx])
                tol2 = p.ground_outlier_px**2
                idx = [
                    i
                    for i in idx
                    if (dst_l[i][0] - a * src_l[i][0] - b * src_l[i][1] - c) ** 2
                    + (dst_l[i][1] - d * src_l[i][0] - e * src_l[i][1] - f) ** 2
                    <= tol2
                ]
        px = g_next[idx]
        flow = (px - g_prev[idx]) / dt
        return px, flow, len(g_prev) - len(idx), px.astype(np.float32)

    def _replenish(self, gray: np.ndarray, keep: np.ndarray, corners: np.ndarray | None) -> int:
        p = self.params
        self._ground = keep
        if len(keep) >= p.ground_min_features or p.ground_max_features == 0:
            return 0
        H, W = gray.shape
        margin = math.ceil(0.5 * p.lk_window_px)
        mask = np.zeros((H, W), np.uint8)
        mask[margin : H - margin, margin : W - margin] = 255
        if corners is not None and len(corners) >= 3 and np.isfinite(corners).all():
            poly = np.round(corners * 16).astype(np.int32)
            cv2.fillPoly(mask, [poly], 0, shift=4)
            thickness = max(1, round(2 * p.ground_target_margin_px))
            cv2.polylines(mask, [poly], True, 0, thickness=thickness, shift=4)
        r = math.ceil(p.ground_min_distance_px)
        for x, y in keep:
            cv2.circle(mask, (round(x), round(y)), r, 0, -1)
        want = p.ground_max_features - len(keep)
        new = cv2.goodFeaturesToTrack(gray, want, p.ground_quality, p.ground_min_distance_px, mask=mask)
        if new is None:
            return 0
        new = new.reshape(-1, 2).astype(np.float32)
        self._ground = np.vstack([keep, new]) if len(keep) else new
        return len(new)


_MAX_CANDIDATES = 24  # blobs refined per detection at most (bounds its time)
_RIGID_TOL_PX = 1.5  # a corner further than this from where the others' motion puts it is an outlier


def _outliers(src: np.ndarray, dst: np.ndarray, ok: np.ndarray, tol: float) -> np.ndarray:
    """Rows of ``ok`` whose motion src -> dst disagrees with the others': the residual of each
    row against the least-squares affine map of the other rows (needs 3 others), from one fit
    through the leverages (r_i / (1 - h_ii)); the worst is dropped and the rest re-checked.
    (Plain Python: for a handful of points it is several times faster than NumPy.)"""
    bad = [False] * len(src)
    okl = ok.tolist()
    S, D = src.tolist(), dst.tolist()
    while True:
        idx = [i for i in range(len(S)) if okl[i] and not bad[i]]
        n = len(idx)
        if n < 4:
            return np.array(bad, bool)
        fit = _affine_fit([S[i] for i in idx], [D[i] for i in idx])
        if fit is None or fit[6] is None:
            return np.array(bad, bool)
        (a, b, c, d, e, f, (mx, my, sxx, sxy, syy, det)) = fit
        over = []
        for i in idx:
            (x, y), (u, v) = S[i], D[i]
            ru, rv = u - (a * x + b * y + c), v - (d * x + e * y + f)
            xc, yc = x - mx, y - my
            h = (syy * xc * xc - 2 * sxy * xc * yc + sxx * yc * yc) / det + 1.0 / n
            if math.sqrt(ru * ru + rv * rv) / max(1.0 - h, 1e-9) > tol:
                over.append(i)
        if not over:
            return np.array(bad, bool)
        # one bad row makes every leave-one-out residual large (for 4 rows, all equal): drop the
        # row whose displacement is furthest from the median displacement
        du = sorted(D[i][0] - S[i][0] for i in idx)[n // 2]
        dv = sorted(D[i][1] - S[i][1] for i in idx)[n // 2]
        bad[max(over, key=lambda i: math.hypot(D[i][0] - S[i][0] - du, D[i][1] - S[i][1] - dv))] = True


def _median(values: list) -> float:
    """Median of a short list (NumPy's costs 20 us)."""
    v = sorted(values)
    n = len(v)
    return float(v[n // 2]) if n % 2 else 0.5 * (v[n // 2 - 1] + v[n // 2])


def _affine_fit(src: list, dst: list):
    """Least-squares affine map of point pairs (lists of [x, y]): (a, b, c, d, e, f, stats) with
    u = a x + b y + c, v = d x + e y + f and stats = (mx, my, sxx, sxy, syy, det) of the
    centred sources; stats is None (and the map a translation) when the sources are collinear."""
    n = len(src)
    mx = sum(p[0] for p in src) / n
    my = sum(p[1] for p in src) / n
    mu = sum(q[0] for q in dst) / n
    mv = sum(q[1] for q in dst) / n
    sxx = sxy = syy = sxu = syu = sxv = syv = 0.0
    for (x, y), (u, v) in zip(src, dst):
        x, y, u, v = x - mx, y - my, u - mu, v - mv
        sxx += x * x
        sxy += x * y
        syy += y * y
        sxu += x * u
        syu += y * u
        sxv += x * v
        syv += y * v
    det = sxx * syy - sxy * sxy
    if n < 3 or not det > 1e-9 * (sxx + syy) ** 2:
        return 1.0, 0.0, mu - mx, 0.0, 1.0, mv - my, None
    a = (syy * sxu - sxy * syu) / det
    b = (sxx * syu - sxy * sxu) / det
    d = (syy * sxv - sxy * syv) / det
    e = (sxx * syv - sxy * sxv) / det
    return a, b, mu - a * mx - b * my, d, e, mv - d * mx - e * my, (mx, my, sxx, sxy, syy, det)


def nearest_rows(features_px: Any, truth_px: Any, max_px: float = math.inf) -> np.ndarray:
    """For each row of ``features_px`` (N x 2, NaN rows allowed) the index of the nearest row of
    ``truth_px`` (M x 2, e.g. ``uavtrack.observe(points, ...).px``), or -1 for NaN rows and
    rows further than ``max_px``: to record the true pixels beside the measured ones in the
    front end's row order (``truth_px[idx]``)."""
    f = np.asarray(features_px, dtype=float).reshape(-1, 2)
    tr = np.asarray(truth_px, dtype=float).reshape(-1, 2)
    out = np.full(len(f), -1)
    if len(tr) == 0:
        return out
    d = np.hypot(f[:, None, 0] - tr[None, :, 0], f[:, None, 1] - tr[None, :, 1])
    d = np.where(np.isfinite(d), d, np.inf)
    best = np.argmin(d, axis=1)
    dmin = d[np.arange(len(f)), best]
    ok = np.isfinite(dmin) & (dmin <= max_px)
    out[ok] = best[ok]
    return out


def _threshold_levels(work: np.ndarray) -> list[float]:
    """Otsu's level and three levels between the median and the 99.9th percentile."""
    hist = cv2.calcHist([work], [0], None, [256], [0, 256]).ravel()
    cdf = np.cumsum(hist) / max(hist.sum(), 1.0)
    med = float(np.searchsorted(cdf, 0.5))
    top = float(np.searchsorted(cdf, 0.999))
    otsu, _ = cv2.threshold(work, 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
    levels = [float(otsu)] + [med + f * (top - med) for f in (0.35, 0.55, 0.75)]
    return sorted({round(v) for v in levels if v < 255})


def _approx_exact(hull: np.ndarray, k: int, perimeter: float) -> np.ndarray | None:
    """approxPolyDP of a convex hull with exactly k vertices (bisection on the tolerance)."""
    if len(hull) < k:
        return None
    if len(hull) == k:
        return hull
    lo, hi = 0.0, 0.5 * perimeter
    for _ in range(16):
        eps = 0.5 * (lo + hi)
        poly = cv2.approxPolyDP(hull, eps, True)
        if len(poly) == k:
            return poly
        if len(poly) > k:
            lo = eps
        else:
            hi = eps
    return None


def _canonical(corners: np.ndarray) -> np.ndarray:
    """Rows starting at the first corner counter-clockwise from +u (toward +n) around the centroid."""
    c = corners - corners.mean(axis=0)
    angles = np.mod(np.arctan2(c[:, 1], c[:, 0]), 2 * np.pi)
    return np.roll(corners, -int(np.argmin(angles)), axis=0)


def _order_of(original: np.ndarray, reordered: np.ndarray) -> np.ndarray:
    """Indices such that original[order] == reordered (for a cyclic shift)."""
    for shift in range(len(original)):
        order = np.roll(np.arange(len(original)), -shift)
        if np.array_equal(original[order], reordered):
            return order
    return np.arange(len(original))


def _reorder(fit: EdgeFit, order: np.ndarray) -> EdgeFit:
    """The fit with its corners in ``order`` (edge k starts at corner k)."""
    return EdgeFit(
        fit.corners[order],
        fit.corner_ok[order],
        fit.edge_ok[order],
        fit.edge_contrast[order],
        fit.edge_width[order],
        fit.edge_samples[order],
        fit.edge_residual[order],
    )


def _fit_motion(src: np.ndarray, dst: np.ndarray):
    """A map fitted to point pairs, applied to (K, 2) arrays: affine (>= 3 non-collinear pairs,
    least squares), similarity (2), translation (1 or collinear)."""
    n = len(src)
    if n == 2:
        (x0, y0), (x1, y1) = src.tolist()
        (u0, v0), (u1, v1) = dst.tolist()
        za, zb = complex(x1 - x0, y1 - y0), complex(u1 - u0, v1 - v0)
        if abs(za) > 1e-9:
            z = zb / za  # rotation and scale
            M = np.array([[z.real, -z.imag], [z.imag, z.real]])
            t = np.array([u0, v0]) - M @ [x0, y0]
            return lambda x: x @ M.T + t
    a, b, c, d, e, f, _ = _affine_fit(src.tolist(), dst.tolist())
    M = np.array([[a, b], [d, e]])
    t = np.array([c, f])
    return lambda x: x @ M.T + t


def _near_polygon(pts: np.ndarray, poly: np.ndarray, margin: float) -> np.ndarray:
    """Points inside the convex polygon (positive signed area) or within ``margin`` of it."""
    P = poly.tolist()
    edges = []
    for k in range(len(P)):
        (x0, y0), (x1, y1) = P[k], P[(k + 1) % len(P)]
        dx, dy = x1 - x0, y1 - y0
        length = math.hypot(dx, dy) or 1e-9
        edges.append((x0, y0, dy / length, -dx / length))  # a point and the outward normal
    return np.array(
        [all((x - x0) * nx + (y - y0) * ny <= margin for x0, y0, nx, ny in edges) for x, y in pts.tolist()],
        bool,
    )

"""uavtrack.vision front end under trouble: illumination change, motion blur, the target partly
leaving the frame, occlusion, no target, bad input. Each is reported, nothing crashes, and
tracking resumes with the same rows."""

from __future__ import annotations

import math

import numpy as np
import pytest

import uavtrack as ut

cv2 = pytest.importorskip("cv2", reason='uavtrack.vision needs OpenCV (pip install "uavtrack[vision]")')
vision = pytest.importorskip("uavtrack.vision")

RECT = np.array(ut.RECTANGLE)


def nearest_rows(features, truth):
    out = np.full(len(features), -1)
    for k, f in enumerate(features):
        if np.all(np.isfinite(f)):
            out[k] = int(np.argmin(np.hypot(*(truth - f).T)))
    return out


def corner_error(d, truth):
    ok = d.measured
    j = nearest_rows(d.features_px, truth)
    return np.hypot(*(d.features_px[ok] - truth[j[ok]]).T)


def run(frames, fe=None, renderer=None, pts=RECT, **render_kw):
    """frames: list of dicts with position, rpy and optional render keywords; returns
    (detections, truths)."""
    renderer = renderer or vision.Renderer(target_points=pts, **render_kw)
    fe = fe or vision.FrontEnd(expected_corners=len(pts))
    dets, truths = [], []
    for k, f in enumerate(frames):
        t = 0.01 * k
        extra = {key: f[key] for key in ("exposure", "hide_target", "velocity", "body_rates") if key in f}
        img = renderer.render(f["position"], f["rpy"], f.get("target", (0, 0, 0)), t, **extra)
        if "paint" in f:
            img = f["paint"](img.copy())
        dets.append(fe.process(img, t))
        truths.append(ut.observe(pts + np.asarray(f.get("target", (0, 0, 0))), f["position"], f["rpy"]).px)
    return dets, truths


def hover_frames(n, position=(0.05, -0.03, -2.0), rpy=(0.02, -0.03, 0.3), drift=(0.1, 0.05, 0.0)):
    return [
        {"position": np.asarray(position) + np.asarray(drift) * 0.01 * k, "rpy": np.asarray(rpy)}
        for k in range(n)
    ]


def test_illumination_change_is_reported_and_tracking_continues():
    frames = hover_frames(20)
    for k, f in enumerate(frames):
        f["exposure"] = 1.0 if k < 8 else 0.6  # a 40 % drop at frame 8 (a cloud, an auto-exposure step)
    dets, truths = run(frames)
    assert "illumination_change" in dets[8].events
    assert all("illumination_change" not in d.events for i, d in enumerate(dets) if i not in (8,))
    assert all(d.status in ("acquired", "ok") for d in dets), [d.status for d in dets]
    for d, truth in zip(dets[8:], truths[8:]):
        assert corner_error(d, truth).max() < 1.0
    rows = [tuple(nearest_rows(d.features_px, tr)) for d, tr in zip(dets, truths)]
    assert len(set(rows)) == 1


def test_motion_blur_is_reported_and_tracking_continues():
    renderer = vision.Renderer(exposure_time_s=0.02)
    frames = hover_frames(24)
    for k, f in enumerate(frames):
        if 8 <= k < 14:  # a fast roll: 3 rad/s -> 13 px of image motion over 20 ms
            f["body_rates"] = (3.0, 0.0, 0.0)
    dets, truths = run(frames, renderer=renderer)
    blurred = [i for i, d in enumerate(dets) if "motion_blur" in d.events]
    assert blurred and set(blurred) <= set(range(8, 14)), blurred
    assert all(d.status in ("acquired", "ok", "partial") for d in dets), [d.status for d in dets]
    assert all(d.status == "ok" for d in dets[1:8])
    # 13 px of blur hides edges (partial) and leaves the predictions off: a re-detection puts
    # the rows back within a few frames of the end of the blur
    assert all(d.status == "ok" for d in dets[18:]), [d.status.value for d in dets]
    for d, truth in zip(dets[18:], truths[18:]):
        assert corner_error(d, truth).max() < 1.0
    rows = {tuple(nearest_rows(d.features_px, tr)) for d, tr in zip(dets[18:], truths[18:])}
    assert rows == {tuple(nearest_rows(dets[0].features_px, truths[0]))}


def test_target_partly_leaving_the_frame_is_reported_and_rows_are_kept():
    # the camera slides north and back: the target leaves through the top of the image (-u side
    # at yaw 0) and comes back
    path = np.concatenate([np.linspace(0, 0.75, 20), np.linspace(0.75, 0, 20)])
    frames = [{"position": np.array([x, 0.0, -1.8]), "rpy": np.array([0.0, 0.0, 0.0])} for x in path]
    dets, truths = run(frames)
    partial = [d for d in dets if d.status == "partial"]
    assert partial, [d.status for d in dets]
    assert all(d.corners_left_frame >= 1 for d in partial)
    assert all(set(d.lost) <= {"", "left_frame"} for d in partial)
    for d, truth in zip(dets, truths):
        inside = (truth[:, 0] > 3) & (truth[:, 0] < 157) & (truth[:, 1] > 3) & (truth[:, 1] < 117)
        visible_rows = np.flatnonzero(d.measured)
        if d.status in ("ok", "partial"):
            assert len(visible_rows) >= inside.sum() - 1
            assert corner_error(d, truth).max() < 1.0
        # a corner outside the image is never reported as measured
        j = nearest_rows(d.features_px, truth)
        assert np.all(
            inside[j[d.measured]] | ((truth[j[d.measured], 0] > 0) & (truth[j[d.measured], 0] < 160))
        )
    assert dets[-1].status == "ok"
    first = nearest_rows(dets[0].features_px, truths[0])
    assert np.array_equal(nearest_rows(dets[-1].features_px, truths[-1]), first)


def test_brief_occlusion_is_reported_and_the_target_is_reacquired_with_its_rows():
    frames = hover_frames(30)
    for k in range(10, 16):  # 60 ms: something passes between the camera and the target
        frames[k]["hide_target"] = True
    dets, truths = run(frames)
    statuses = [d.status.value for d in dets]
    assert statuses[0] == "acquired"
    assert all(s == "ok" for s in statuses[1:10])
    assert all(s == "lost" for s in statuses[10:16]), statuses
    assert all(d.corners_not_found == 4 for d in dets[10:16])
    assert all(np.isnan(d.features_px).all() and np.isfinite(d.predicted_px).all() for d in dets[10:16])
    assert statuses[16] == "reacquired"
    assert all(s == "ok" for s in statuses[17:])
    first = nearest_rows(dets[0].features_px, truths[0])
    for d, truth in zip(dets[16:], truths[16:]):
        assert np.array_equal(nearest_rows(d.features_px, truth), first)
        assert corner_error(d, truth).max() < 1.0
    # the ground was seen all along
    assert all(len(d.ground_features_px) >= 6 for d in dets[1:])


@pytest.mark.parametrize("radius", [12, 30])
def test_partial_occlusion_of_a_corner(radius):
    """A dark blob over one corner: a small one leaves enough of both edges to place the corner
    (measured, correctly); a large one hides it (reported not found, its row predicted)."""
    frames = hover_frames(20)
    truth0 = ut.observe(RECT, frames[0]["position"], frames[0]["rpy"]).px
    centre = (int(truth0[0, 0]), int(truth0[0, 1]))

    def cover(img):
        cv2.circle(img, centre, radius, 60, -1)
        return img

    for k in range(8, 12):
        frames[k]["paint"] = cover
    dets, truths = run(frames)
    row = int(nearest_rows(truth0[:1], dets[0].features_px)[0])
    for d, truth in zip(dets[8:12], truths[8:12]):
        if d.measured[row]:
            assert corner_error(d, truth).max() < 1.0
        else:
            assert d.status in ("partial", "lost") and d.lost[row] == "not_found"
            assert np.hypot(*(d.predicted_px[row] - truth[0])) < 3.0
    hidden = sum(not d.measured[row] for d in dets[8:12])
    assert hidden == 0 if radius == 12 else hidden >= 3
    assert all(d.status == "ok" for d in dets[13:])
    for d, truth in zip(dets[13:], truths[13:]):
        assert corner_error(d, truth).max() < 1.0
        assert d.measured[row] and np.hypot(*(d.features_px[row] - truth[0])) < 1.0


def test_no_target_searches_and_tracks_the_ground():
    frames = hover_frames(6)
    for f in frames:
        f["hide_target"] = True
    dets, _ = run(frames)
    assert all(d.status == "searching" for d in dets)
    assert all(d.features_px.shape == (0, 2) for d in dets)
    assert all(len(d.ground_features_px) >= 6 for d in dets[1:])


def test_roi_limits_the_first_detection():
    frames = hover_frames(2)
    truth = ut.observe(RECT, frames[0]["position"], frames[0]["rpy"]).px
    lo, hi = truth.min(axis=0) - 8, truth.max(axis=0) + 8
    dets, _ = run(frames, fe=vision.FrontEnd(expected_corners=4, roi_px=(0, 0, 30, 30)))
    assert [d.status.value for d in dets] == ["searching", "searching"]
    dets, _ = run(frames, fe=vision.FrontEnd(expected_corners=4, roi_px=(*lo, *hi)))
    assert dets[0].status == "acquired"


@pytest.mark.parametrize(("ground_mean", "contrast"), [(90.0, 110.0), (150.0, -110.0)])
def test_bright_or_dark_targets_and_unknown_corner_count(ground_mean, contrast):
    frames = hover_frames(3)
    for pts in (RECT, np.array(ut.IRREGULAR)):
        dets, truths = run(
            frames, fe=vision.FrontEnd(), pts=pts, ground_mean=ground_mean, target_contrast=contrast
        )
        assert dets[0].status == "acquired"
        assert len(dets[0].features_px) == len(pts)
        assert corner_error(dets[-1], truths[-1]).max() < 1.0


def test_colour_frames_are_converted():
    renderer = vision.Renderer()
    f = hover_frames(1)[0]
    grey = renderer.render(f["position"], f["rpy"])
    colour = np.dstack([grey, grey, grey])
    a = vision.FrontEnd(expected_corners=4).process(grey, 0.0)
    b = vision.FrontEnd(expected_corners=4).process(colour, 0.0)
    c = vision.FrontEnd(expected_corners=4, channel_order="rgb").process(
        np.dstack([colour, colour[..., :1]]), 0.0
    )
    np.testing.assert_allclose(a.features_px, b.features_px, atol=1e-9)
    np.testing.assert_allclose(a.features_px, c.features_px, atol=1e-9)


def test_front_end_rejects_bad_input():
    fe = vision.FrontEnd()
    img = np.zeros((120, 160), np.uint8)
    with pytest.raises(ValueError, match="uint8"):
        fe.process(img.astype(np.float32), 0.0)
    with pytest.raises(ValueError, match="120 x 160"):
        fe.process(np.zeros((100, 160), np.uint8), 0.0)
    with pytest.raises(TypeError, match="image"):
        fe.process([[0]], 0.0)
    with pytest.raises(ValueError, match="finite"):
        fe.process(img, math.nan)
    fe.process(img, 1.0)
    with pytest.raises(ValueError, match="increase"):
        fe.process(img, 1.0)
    with pytest.raises(ValueError, match="expected_corners"):
        vision.FrontEnd(expected_corners=2)
    with pytest.raises(ValueError, match="polarity"):
        vision.FrontEnd(polarity="grey")
    with pytest.raises(ValueError, match="lk_window_px"):
        vision.FrontEnd(lk_window_px=10)
    with pytest.raises(ValueError, match="roi_px"):
        vision.FrontEnd(roi_px=(10, 10, 5, 20))
    with pytest.raises(TypeError, match="unknown FrontEnd option"):
        vision.FrontEnd(expected_corner=4)


def test_detection_to_dict_is_json_friendly():
    import json

    f = hover_frames(1)[0]
    d = vision.FrontEnd(expected_corners=4).process(vision.Renderer().render(f["position"], f["rpy"]), 0.0)
    text = json.dumps(d.to_dict())
    assert '"status": "acquired"' in text


def test_draw_detection_marks_corners_and_status():
    f = hover_frames(1)[0]
    img = vision.Renderer().render(f["position"], f["rpy"])
    d = vision.FrontEnd(expected_corners=4).process(img, 0.0)
    truth = ut.observe(RECT, f["position"], f["rpy"]).px
    out = vision.draw_detection(img, d, truth, scale=3)
    assert out.shape == (360, 480, 3) and out.dtype == np.uint8
    u, n = (d.features_px[0] * 3).astype(int)
    assert tuple(out[n, u]) == (80, 200, 80)  # a filled green dot on the first measured corner
    with pytest.raises(ValueError, match="scale"):
        vision.draw_detection(img, d, scale=0)


def test_a_long_loss_gives_up_the_rows_and_reports_the_new_identity():
    frames = hover_frames(12)
    for k in range(2, 9):
        frames[k]["hide_target"] = True
    dets, _ = run(frames, fe=vision.FrontEnd(expected_corners=4, max_lost_frames=3))
    statuses = [d.status.value for d in dets]
    assert statuses[:2] == ["acquired", "ok"]
    assert all(s == "lost" for s in statuses[2:9])
    assert all(d.features_px.shape == (0, 2) for d in dets[6:9])  # rows given up after 3 frames
    assert statuses[9] == "reacquired" and "identity_reset" in dets[9].events
    assert statuses[10:] == ["ok", "ok"]


def test_following_a_moving_target_keeps_the_rows_and_never_degrades_in_view():
    """3 s of a vehicle following a target on a circle with a lag and some wobble: while the
    whole target is in view the status is ok, the rows never change corners, and corners stay
    accurate; near the border it goes partial and comes back."""
    pts = np.array(ut.IRREGULAR)
    renderer = vision.Renderer(target_points=pts)
    fe = vision.FrontEnd(expected_corners=len(pts))
    shift0, statuses, worst = None, set(), 0.0
    for k in range(300):
        t = 0.01 * k
        w = 0.2  # 0.4 m/s on a 2 m circle
        target = np.array([2 * math.sin(w * t), 2 * (1 - math.cos(w * t)), 0.0])
        lag = np.array([2 * math.sin(w * (t - 0.5)), 2 * (1 - math.cos(w * (t - 0.5))), 0.0])
        position = lag + [0.08 * math.sin(1.7 * t), 0.06 * math.cos(1.3 * t), -1.7 - 0.1 * math.sin(0.4 * t)]
        rpy = np.array([0.08 * math.sin(2.1 * t), 0.07 * math.cos(1.9 * t), 0.2 + 0.3 * math.sin(0.1 * t)])
        d = fe.process(renderer.render(position, rpy, target, t), t)
        truth = ut.observe(pts + target, position, rpy).px
        statuses.add(d.status.value)
        if np.all((truth > 5) & (truth < [155, 115])) and k > 0:
            assert d.status == "ok", (k, d.status, d.lost)
        rows = nearest_rows(d.features_px, truth)
        shift = (rows - np.arange(len(pts)))[d.measured] % len(pts)
        shift0 = shift[0] if shift0 is None and len(shift) else shift0
        assert np.all(shift == shift0)
        if d.measured.any():
            worst = max(worst, corner_error(d, truth).max())
    assert worst < 1.0
    assert "ok" in statuses

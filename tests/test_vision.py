"""uavtrack.vision: the renderer against the camera model, and the front end's accuracy.

Truth comes from uavtrack's own projection (``uavtrack.observe``: eqs. (5)-(6) and their exact
derivative), which the renderer does not call: it draws through its own plane homography.
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

import uavtrack as ut

cv2 = pytest.importorskip("cv2", reason='uavtrack.vision needs OpenCV (pip install "uavtrack[vision]")')
vision = pytest.importorskip("uavtrack.vision")

TARGETS = {"rectangle": np.array(ut.RECTANGLE), "irregular": np.array(ut.IRREGULAR)}


def pose_above(h, tilt_deg, azimuth, yaw, offset=(0.0, 0.0)):
    """A camera at height h whose optical axis (tilted by tilt_deg toward azimuth) meets the
    ground at ``offset`` (m) from the target's centre."""
    tilt = math.radians(tilt_deg)
    rpy = np.array([tilt * math.cos(azimuth), tilt * math.sin(azimuth), yaw])
    axis = ut.rotation_from_euler(rpy) @ [0.0, 0.0, 1.0]
    position = np.array([offset[0] - h * axis[0] / axis[2], offset[1] - h * axis[1] / axis[2], -h])
    return position, rpy


def inside_image(px, margin=2.0, w=160, h=120):
    return bool(
        np.all(px[:, 0] > margin)
        and np.all(px[:, 0] < w - margin)
        and np.all(px[:, 1] > margin)
        and np.all(px[:, 1] < h - margin)
    )


def match_rows(measured, truth):
    """Index of the nearest truth row for each measured row (NaN rows: -1)."""
    out = np.full(len(measured), -1)
    for k, m in enumerate(measured):
        if np.all(np.isfinite(m)):
            out[k] = int(np.argmin(np.hypot(*(truth - m).T)))
    assert np.array_equal(out, vision.nearest_rows(measured, truth))
    return out


# --- missing OpenCV ---------------------------------------------------------------------------
def test_without_opencv_the_core_imports_and_vision_names_the_extra():
    code = (
        "import sys; sys.modules['cv2'] = None\n"
        "import uavtrack\n"
        "try:\n"
        "    import uavtrack.vision\n"
        "except ImportError as e:\n"
        "    print('ERR', e)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True)
    line = out.stdout.strip()
    assert line.startswith("ERR"), out.stdout + out.stderr
    assert 'pip install "uavtrack[vision]"' in line
    assert "\n" not in line


# --- renderer ---------------------------------------------------------------------------------
@pytest.mark.parametrize("name", list(TARGETS))
def test_rendered_corners_are_uavtracks_projection(name):
    pts = TARGETS[name]
    rng = np.random.default_rng(3)
    cam = ut.Camera(focal_px=400.0, width_px=320.0, height_px=200.0, u0_px=161.0, n0_px=99.5)
    renderer = vision.Renderer(cam, pts)
    for _ in range(20):
        position = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), -rng.uniform(0.5, 10)])
        rpy = rng.uniform([-0.6, -0.6, -math.pi], [0.6, 0.6, math.pi])
        offset = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), 0.0])
        truth = ut.observe(pts + offset, position, rpy, camera=cam).px
        np.testing.assert_allclose(renderer.target_corners_px(position, rpy, offset), truth, atol=1e-9)
        hom = (
            np.column_stack([pts[:, :2] + offset[:2], np.ones(len(pts))])
            @ renderer.ground_to_pixel(position, rpy).T
        )
        np.testing.assert_allclose(hom[:, :2] / hom[:, 2:], truth, atol=1e-9)


def polygon_area_centroid(p):
    x, y = p[:, 0], p[:, 1]
    x1, y1 = np.roll(x, -1), np.roll(y, -1)
    c = x * y1 - x1 * y
    area = c.sum() / 2
    return area, np.array([((x + x1) * c).sum(), ((y + y1) * c).sum()]) / (6 * area)


@pytest.mark.parametrize("name", list(TARGETS))
def test_rendered_target_covers_the_projected_polygon(name):
    """Pixel (row, col) is centred on (u, n) = (col + 0.5, row + 0.5): the rendered coverage
    has the area and centroid of the projected polygon (uniform textures, no noise)."""
    pts = TARGETS[name]
    renderer = vision.Renderer(
        target_points=pts, ground_std=0, target_texture_std=0, noise_std=0, supersample=8
    )
    rng = np.random.default_rng(5)
    done = 0
    while done < 8:
        position, rpy = pose_above(
            rng.uniform(1.5, 5),
            rng.uniform(0, 25),
            rng.uniform(0, 6.3),
            rng.uniform(-3, 3),
            rng.uniform(-0.1, 0.1, 2),
        )
        truth = ut.observe(pts, position, rpy).px
        if not inside_image(truth):
            continue
        done += 1
        cover = (renderer.render(position, rpy).astype(float) - 90.0) / 110.0
        n, u = np.mgrid[0:120, 0:160] + 0.5
        area, centroid = polygon_area_centroid(truth)
        assert abs(cover.sum() - area) < 0.01 * area
        np.testing.assert_allclose(
            [(cover * u).sum() / cover.sum(), (cover * n).sum() / cover.sum()], centroid, atol=0.06
        )


def test_ground_texture_moves_with_the_ground():
    """Two frames at different poses are related by the ground homography between them."""
    renderer = vision.Renderer(noise_std=0)
    p0, r0 = np.array([0.3, -0.2, -2.5]), np.array([0.1, -0.05, 0.4])
    p1, r1 = np.array([0.45, -0.1, -2.3]), np.array([0.02, 0.08, 0.5])
    a = renderer.render(p0, r0, hide_target=True).astype(np.float32)
    b = renderer.render(p1, r1, hide_target=True).astype(np.float32)
    shift = np.array([[1, 0, 0.5], [0, 1, 0.5], [0, 0, 1.0]])  # OpenCV pixel -> (u, n)
    G = (
        np.linalg.inv(shift)
        @ renderer.ground_to_pixel(p1, r1)
        @ np.linalg.inv(renderer.ground_to_pixel(p0, r0))
        @ shift
    )
    warped = cv2.warpPerspective(a, G, (160, 120), flags=cv2.INTER_LINEAR, borderValue=-1)
    ok = warped >= 0
    ok[:4], ok[-4:], ok[:, :4], ok[:, -4:] = False, False, False, False
    assert ok.sum() > 5000
    diff = np.abs(warped[ok] - b[ok])
    assert np.median(diff) < 1.0  # the ground texture has a standard deviation of 22 grey levels
    assert np.mean(diff) < 2.0


def test_frames_are_deterministic_with_sensor_noise_of_the_given_size():
    renderer = vision.Renderer(noise_std=3.0)
    pose = (np.array([0.0, 0.0, -2.0]), np.zeros(3))
    a = renderer.render(*pose, t=0.5).astype(float)
    assert np.array_equal(a, vision.Renderer(noise_std=3.0).render(*pose, t=0.5))
    b = renderer.render(*pose, t=0.51).astype(float)
    assert abs(np.std(a - b) / math.sqrt(2) - 3.0) < 0.2
    clean = vision.Renderer(noise_std=0).render(*pose).astype(float)
    assert abs(np.mean(a - clean)) < 0.1


def test_exposure_scales_grey_levels_and_saturates():
    renderer = vision.Renderer(noise_std=0)
    pose = (np.array([0.0, 0.0, -2.0]), np.zeros(3))
    a = renderer.render(*pose).astype(float)
    b = renderer.render(*pose, exposure=0.5).astype(float)
    assert np.max(np.abs(b - 0.5 * a)) <= 1.0
    c = renderer.render(*pose, exposure=3.0)
    assert c.max() == 255 and c.dtype == np.uint8


def test_motion_blur_spreads_edges_about_the_mid_exposure_pose():
    pts = TARGETS["rectangle"]
    kw = {"ground_std": 0, "target_texture_std": 0, "noise_std": 0, "supersample": 8}
    sharp = vision.Renderer(target_points=pts, **kw)
    blurred = vision.Renderer(target_points=pts, exposure_time_s=0.02, **kw)
    position, rpy, v = np.array([0.05, 0.0, -2.0]), np.array([0.0, 0.0, 0.3]), np.array([1.0, 0.5, 0.0])
    a = (sharp.render(position, rpy).astype(float) - 90) / 110
    b = (blurred.render(position, rpy, velocity=v).astype(float) - 90) / 110
    n, u = np.mgrid[0:120, 0:160] + 0.5
    ca = np.array([(a * u).sum(), (a * n).sum()]) / a.sum()
    cb = np.array([(b * u).sum(), (b * n).sum()]) / b.sum()
    np.testing.assert_allclose(cb, ca, atol=0.1)
    assert abs(b.sum() - a.sum()) < 0.01 * a.sum()
    # partly covered pixels: many more along the blur (2 cm/s -> 2.4 px of image motion)
    assert ((b > 0.05) & (b < 0.95)).sum() > 1.5 * ((a > 0.05) & (a < 0.95)).sum()


def test_horizon_in_view_renders_sky():
    renderer = vision.Renderer(sky=250.0, noise_std=0)
    img = renderer.render([0.0, 0.0, -2.0], [0.0, math.radians(75), 0.0])
    assert img.shape == (120, 160)
    assert (img == 250).sum() > 100


def test_renderer_rejects_bad_input():
    renderer = vision.Renderer()
    with pytest.raises(ValueError, match="position"):
        renderer.render([0, 0, 1.0], [0, 0, 0])
    with pytest.raises(ValueError, match="rpy"):
        renderer.render([0, 0, -1.0], [0, math.nan, 0])
    with pytest.raises(ValueError, match="exposure"):
        renderer.render([0, 0, -1.0], [0, 0, 0], exposure=0.0)
    with pytest.raises(ValueError, match="noise_std"):
        vision.Renderer(noise_std=-1)
    with pytest.raises(ValueError, match="supersample"):
        vision.Renderer(supersample=0)
    with pytest.raises(TypeError, match="unknown Renderer option"):
        vision.Renderer(nois_std=1)
    with pytest.raises(ValueError, match="target_points"):
        vision.Renderer(target_points=[[0, 0, 0], [1, 0, 0]])
    with pytest.raises(ValueError, match="whole pixels"):
        vision.Renderer(ut.Camera(width_px=160.5))


# --- front end: corner accuracy ---------------------------------------------------------------
HEIGHTS = (1.0, 2.0, 4.0, 8.0)
TILTS = (0.0, 12.0, 25.0)


def corner_errors(name, h, tilt, frames=3, seed=0):
    """Corner errors (px) over a few frames of a slowly moving camera, and the row matches."""
    pts = TARGETS[name]
    rng = np.random.default_rng([seed, int(h * 10), int(tilt)])
    renderer = vision.Renderer(target_points=pts, seed=seed)
    for _ in range(100):
        azimuth, yaw = rng.uniform(0, 2 * math.pi), rng.uniform(-math.pi, math.pi)
        offset = rng.uniform(-0.08, 0.08, 2) * h
        position, rpy = pose_above(h, tilt, azimuth, yaw, offset)
        v = rng.uniform(-0.2, 0.2, 3)
        if all(inside_image(ut.observe(pts, position + v * k * 0.01, rpy).px, 3.0) for k in range(frames)):
            break
    fe = vision.FrontEnd(expected_corners=len(pts))
    errors, rows = [], []
    for k in range(frames):
        pos = position + v * k * 0.01
        d = fe.process(renderer.render(pos, rpy, t=k * 0.01), k * 0.01)
        truth = ut.observe(pts, pos, rpy).px
        assert d.status in ("acquired", "ok"), (name, h, tilt, k, d.status, d.lost)
        j = match_rows(d.features_px, truth)
        rows.append(j)
        errors.append(d.features_px - truth[j])
    return np.array(errors), np.array(rows)


@pytest.mark.parametrize("name", list(TARGETS))
def test_corner_error_below_half_a_pixel_rms(name):
    """Noise of 2 grey levels, heights 1-8 m, tilts up to 25 degrees: RMS < 0.5 px in every cell,
    and the rows keep their corners (a cyclic order of the target's points, same orientation)."""
    n = len(TARGETS[name])
    table = {}
    for h in HEIGHTS:
        for tilt in TILTS:
            e, rows = corner_errors(name, h, tilt)
            rms = float(np.sqrt(np.mean(np.sum(e**2, axis=2))))
            table[(h, tilt)] = rms
            assert np.all(rows == rows[0]), "rows changed corners between frames"
            shift = (rows[0] - np.arange(n)) % n
            assert np.all(shift == shift[0]), f"rows {rows[0]} are not a cyclic order of the target's points"
    print(f"\n{name} corner RMS (px) by height (m) and tilt (deg):")
    for (h, tilt), rms in table.items():
        print(f"  h {h:3.0f}  tilt {tilt:4.0f}  {rms:.3f}")
    assert max(table.values()) < 0.5, table


# --- front end: optic flow and velocity over ground -------------------------------------------
def flight(
    pts,
    frames,
    velocity,
    euler_rates,
    position0,
    rpy0,
    target_velocity=(0.0, 0.0, 0.0),
    dt=0.01,
    fe_options=None,
    **render_options,
):
    """A constant-velocity, constant-Euler-rate flight: yields (detection, truth dict) per frame."""
    renderer = vision.Renderer(target_points=pts, **render_options)
    fe = vision.FrontEnd(expected_corners=len(pts), **(fe_options or {}))
    v, w, vt = np.asarray(velocity, float), np.asarray(euler_rates, float), np.asarray(target_velocity, float)
    for k in range(frames):
        t = k * dt
        pos, rpy, off = position0 + v * t, rpy0 + w * t, vt * t
        omega = ut.body_rates_from_euler_rates(rpy, w)
        d = fe.process(renderer.render(pos, rpy, off, t), t)
        tm = t - dt / 2  # the flow is the mean rate over the interval: compare at its middle
        pm, rm = position0 + v * tm, rpy0 + w * tm
        mid = ut.observe(
            pts + vt * tm, pm, rm, v, ut.body_rates_from_euler_rates(rm, w), np.tile(vt, (len(pts), 1))
        )
        now = ut.observe(pts + off, pos, rpy, v, omega, np.tile(vt, (len(pts), 1)))
        yield (
            d,
            {
                "t": t,
                "pos": pos,
                "rpy": rpy,
                "omega": omega,
                "mid": mid,
                "now": now,
                "renderer": renderer,
                "pm": pm,
                "rm": rm,
                "w": w,
                "v": v,
            },
        )


@pytest.mark.parametrize("corner_flow", ["difference", "lk"])
def test_flow_error_is_bounded(corner_flow):
    pts = TARGETS["rectangle"]
    p0, r0 = pose_above(2.0, 8.0, 0.5, 0.2)
    corner_err, ground_err = [], []
    for d, truth in flight(
        pts, 30, (0.3, -0.2, 0.05), (0.1, -0.1, 0.2), p0, r0, fe_options={"corner_flow": corner_flow}
    ):
        if truth["t"] == 0:
            continue
        j = match_rows(d.features_px, truth["now"].px)
        ok = np.isfinite(d.flow_px).all(axis=1)
        corner_err.append(d.flow_px[ok] - truth["mid"].px_rate[j[ok]])
        # ground features: their ground points (exact homography at t), their rates mid-interval
        gpx = d.ground_features_px
        if len(gpx):
            hom = (
                np.column_stack([gpx, np.ones(len(gpx))])
                @ np.linalg.inv(truth["renderer"].ground_to_pixel(truth["pos"], truth["rpy"])).T
            )
            P = np.column_stack([hom[:, :2] / hom[:, 2:], np.zeros(len(gpx))])
            rate = ut.observe(
                P,
                truth["pm"],
                truth["rm"],
                truth["v"],
                ut.body_rates_from_euler_rates(truth["rm"], truth["w"]),
            ).px_rate
            ground_err.append(d.ground_flow_px - rate)
    c, g = np.vstack(corner_err), np.vstack(ground_err)
    assert len(c) > 80 and len(g) > 300
    c_rms, g_rms = np.sqrt(np.mean(np.sum(c**2, axis=1))), np.sqrt(np.mean(np.sum(g**2, axis=1)))
    print(
        f"\nflow RMS error at 100 Hz, 2 m, noise 2 grey levels: corners ({corner_flow}) {c_rms:.1f} px/s, "
        f"ground {g_rms:.1f} px/s"
    )
    assert c_rms < 25.0
    assert g_rms < 12.0


@pytest.mark.parametrize("h", [1.5, 3.0, 6.0])
def test_ground_features_give_the_velocity_over_ground(h):
    """Ground flow through uavtrack's least-squares estimator (target velocity zero) gives the
    vehicle's own velocity."""
    pts = TARGETS["rectangle"]
    p0, r0 = pose_above(h, 10.0, 2.0, -0.4)
    v = np.array([0.4, -0.3, 0.1])
    errors = []
    for d, truth in flight(pts, 25, v, (0.05, -0.08, 0.15), p0, r0):
        if len(d.ground_features_px) < 6:
            continue
        assert len(d.ground_features_px) <= ut.MAX_FEATURES
        est = ut.estimate_relative_velocity_from_image(
            d.ground_features_px, d.ground_flow_px, truth["rpy"], truth["omega"], -truth["pos"][2]
        )
        errors.append(est.delta_v - v)
    e = np.array(errors)
    assert len(e) >= 20
    rms = np.sqrt(np.mean(e**2, axis=0))
    print(f"\nvelocity over ground at {h} m: RMS error (x, y, z) = {np.round(rms, 4)} m/s for |v| = 0.51 m/s")
    assert np.all(rms[:2] < 0.03 * h) and rms[2] < 0.05 * h


def test_moving_target_flow_is_the_targets():
    """A target driving over the ground: its corners' flow follows the target, not the ground."""
    pts = TARGETS["rectangle"]
    p0, r0 = pose_above(2.0, 0.0, 0.0, 0.0)
    errs = []
    for d, truth in flight(pts, 20, (0, 0, 0), (0, 0, 0), p0, r0, target_velocity=(0.5, 0.3, 0.0)):
        if truth["t"] > 0:
            j = match_rows(d.features_px, truth["now"].px)
            errs.append(d.flow_px - truth["mid"].px_rate[j])
    e = np.vstack(errs)
    assert np.isfinite(e).all()
    assert np.sqrt(np.mean(np.sum(e**2, axis=1))) < 25.0  # the target's rate is 62 px/s


def test_detection_feeds_the_controller():
    pts = TARGETS["rectangle"]
    p0, r0 = pose_above(1.7, 5.0, 1.0, 0.2)
    controller = ut.Controller(ut.presets.hover().to_config())
    out = None
    for d, truth in flight(pts, 3, (0.1, 0, 0), (0, 0, 0), p0, r0):
        features, flow = d.controller_inputs()
        if truth["t"] > 0:
            assert len(features) == 4
            out = controller.outer_step(features, flow, truth["rpy"], truth["omega"], -truth["pos"][2])
            # the error state: UAV minus target centroid (NED), and the relative velocity
            np.testing.assert_allclose(out["delta_xi"][:2], truth["pos"][:2], atol=0.01)
            np.testing.assert_allclose(out["delta_v"][:2], [0.1, 0.0], atol=0.25)
    assert out is not None


def test_render_function_is_a_one_shot_renderer():
    pose = (np.array([0.1, 0.0, -2.0]), np.array([0.02, 0.03, 0.1]))
    a = vision.render(
        *pose, (0.05, 0.0, 0.0), 0.3, target_points=TARGETS["irregular"], noise_std=1.0, exposure=0.8
    )
    b = vision.Renderer(target_points=TARGETS["irregular"], noise_std=1.0).render(
        *pose, (0.05, 0.0, 0.0), 0.3, exposure=0.8
    )
    assert np.array_equal(a, b)
    assert vision.render(*pose, camera=ut.Camera(width_px=64, height_px=48, u0_px=32, n0_px=24)).shape == (
        48,
        64,
    )


@pytest.mark.parametrize("antialias", ["exact", "supersample"])
def test_non_convex_and_supersampled_targets_cover_their_area(antialias):
    """A non-convex target falls back to supersampling; either way the rendered coverage has
    the projected polygon's area."""
    l_shape = np.array(
        [[0.3, 0.3, 0], [-0.3, 0.3, 0], [-0.3, 0.1, 0], [0.1, 0.1, 0], [0.1, -0.3, 0], [0.3, -0.3, 0]]
    )
    for pts in (l_shape, TARGETS["irregular"]):
        renderer = vision.Renderer(
            target_points=pts,
            ground_std=0,
            target_texture_std=0,
            noise_std=0,
            antialias=antialias,
            supersample=8,
        )
        position, rpy = pose_above(2.0, 10.0, 0.7, 0.4)
        truth = ut.observe(pts, position, rpy).px
        assert inside_image(truth)
        cover = (renderer.render(position, rpy).astype(float) - 90.0) / 110.0
        area, _ = polygon_area_centroid(truth)
        assert abs(cover.sum() - abs(area)) < 0.01 * abs(area)


def test_nearest_rows():
    truth = np.array([[10.0, 10.0], [50.0, 10.0], [50.0, 40.0]])
    features = np.array([[50.2, 39.9], [np.nan, np.nan], [10.1, 9.8], [90.0, 90.0]])
    np.testing.assert_array_equal(vision.nearest_rows(features, truth), [2, -1, 0, 2])
    np.testing.assert_array_equal(vision.nearest_rows(features, truth, max_px=2.0), [2, -1, 0, -1])

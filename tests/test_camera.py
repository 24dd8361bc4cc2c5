"""Pinhole camera, optic flow and visibility (docs/model.md §3, eqs. (5)-(6))."""

from __future__ import annotations

import numpy as np
import pytest

import uavtrack as ut


def test_default_camera_is_the_papers():
    cam = ut.Camera()
    assert cam.focal_px == 213.0
    assert (cam.width_px, cam.height_px) == (160.0, 120.0)
    assert (cam.u0_px, cam.n0_px) == (80.0, 60.0)
    assert cam.enforce_fov is False


def test_project_matches_pinhole(rng, ref):
    p_C = np.column_stack((rng.uniform(-2, 2, 12), rng.uniform(-2, 2, 12), rng.uniform(0.5, 10, 12)))
    np.testing.assert_allclose(ut.project(p_C), ref.pinhole(p_C), rtol=1e-14, atol=1e-12)


def test_project_custom_intrinsics(rng, ref):
    cam = ut.Camera(focal_px=500.0, width_px=640.0, height_px=480.0, u0_px=320.5, n0_px=240.25)
    p_C = np.column_stack((rng.normal(size=5), rng.normal(size=5), rng.uniform(1, 3, 5)))
    np.testing.assert_allclose(
        ut.project(p_C, cam), ref.pinhole(p_C, 500.0, 320.5, 240.25), rtol=1e-14, atol=1e-12
    )


def test_principal_point_on_optical_axis():
    np.testing.assert_allclose(ut.project([[0.0, 0.0, 3.0]]), [[80.0, 60.0]])
    # u grows along +X_b, n along +Y_b
    px = ut.project([[0.1, 0.0, 1.0], [0.0, 0.1, 1.0]])
    np.testing.assert_allclose(px, [[80.0 + 21.3, 60.0], [80.0, 60.0 + 21.3]])


def test_project_empty():
    assert ut.project(np.zeros((0, 3))).shape == (0, 2)


def test_observe_pixels_match_independent_model(rng, ref):
    for _ in range(20):
        target = ref.random_flat_target(rng, 5)
        xi = ref.random_position_above(rng, target)
        rpy = ref.random_rpy(rng, 0.4)
        m = ut.observe(target, xi, rpy)
        assert m.visible_count == 5
        assert m.visible.dtype == bool
        assert np.all(m.visible)
        np.testing.assert_allclose(m.px, ref.image_of(target, xi, rpy), rtol=1e-12, atol=1e-10)
        # A camera at rest sees a static scene with zero flow.
        np.testing.assert_array_equal(m.px_rate, np.zeros((5, 2)))


def test_nadir_view_of_point_below():
    # Level UAV at 2 m straight above a point: the point is at the principal point.
    m = ut.observe([[1.0, -2.0, 0.0]], [1.0, -2.0, -2.0], [0.0, 0.0, 0.7])
    np.testing.assert_allclose(m.px, [[80.0, 60.0]], atol=1e-12)
    # A point 0.2 m North of it, UAV facing North: u = 80 + 213 * 0.2 / 2.
    m = ut.observe([[1.2, -2.0, 0.0]], [1.0, -2.0, -2.0], [0.0, 0.0, 0.0])
    np.testing.assert_allclose(m.px, [[80.0 + 21.3, 60.0]], atol=1e-12)


def _fd_pixels(ref, points, point_velocities, xi, velocity, rpy, omega, dt):
    """Central difference of pixels along the true motion (independent model)."""
    R0 = ref.euler_to_r(rpy)
    out = []
    for t in (dt, -dt):
        R = ref.attitude_at(R0, omega, t)
        P = points + point_velocities * t
        out.append(ref.pinhole(ref.camera_points(P, xi + velocity * t, R)))
    return (out[0] - out[1]) / (2 * dt)


@pytest.mark.parametrize("motion", ["translation", "rotation", "moving_target", "combined"])
def test_observe_flow_matches_finite_difference(motion, rng, ref):
    dt = 1e-6
    for _ in range(15):
        n = int(rng.integers(3, 9))
        target = ref.random_flat_target(rng, n)
        xi = ref.random_position_above(rng, target)
        rpy = ref.random_rpy(rng, 0.4)
        v = rng.uniform(-2, 2, 3) if motion in ("translation", "combined") else np.zeros(3)
        omega = rng.uniform(-1.5, 1.5, 3) if motion in ("rotation", "combined") else np.zeros(3)
        pdot = rng.uniform(-1, 1, (n, 3)) if motion in ("moving_target", "combined") else np.zeros((n, 3))
        m = ut.observe(target, xi, rpy, velocity=v, body_rates=omega, point_velocities=pdot)
        assert m.visible_count == n
        fd = _fd_pixels(ref, target, pdot, xi, v, rpy, omega, dt)
        scale = max(1.0, float(np.max(np.abs(fd))))
        np.testing.assert_allclose(m.px_rate, fd, rtol=1e-6, atol=1e-6 * scale)


def test_flow_of_pure_yaw_rate_is_rotation_about_principal_point():
    # Level camera yawing at r rad/s: the image rotates about (u0, n0) at -r.
    r = 0.3
    pts = np.array([[0.5, 0.0, 0.0], [0.0, 0.5, 0.0], [-0.3, 0.2, 0.0]])
    m = ut.observe(pts, [0.0, 0.0, -2.0], [0.0, 0.0, 0.0], body_rates=[0.0, 0.0, r])
    du = m.px - [80.0, 60.0]
    expected = r * np.column_stack((du[:, 1], -du[:, 0]))
    np.testing.assert_allclose(m.px_rate, expected, atol=1e-12)


def test_pixel_velocity_matches_finite_difference(rng, ref):
    p = np.column_stack((rng.uniform(-1, 1, 6), rng.uniform(-1, 1, 6), rng.uniform(1, 4, 6)))
    pdot = rng.normal(size=(6, 3))
    dt = 1e-6
    fd = (ref.pinhole(p + pdot * dt) - ref.pinhole(p - pdot * dt)) / (2 * dt)
    np.testing.assert_allclose(ut.pixel_velocity(p, pdot), fd, rtol=1e-6, atol=1e-5)


def test_points_behind_camera_are_not_visible():
    pts = np.array(
        [
            [0.0, 0.0, 0.0],  # below a level UAV at 2 m: visible
            [0.0, 0.0, -5.0],  # above it: behind the camera
            [0.0, 0.0, -2.0],  # at the camera centre, z = 0: not in front
            [0.1, 0.1, 0.0],
        ]
    )
    m = ut.observe(pts, [0.0, 0.0, -2.0], [0.0, 0.0, 0.0], velocity=[1.0, 0.0, 0.0])
    np.testing.assert_array_equal(m.visible, [True, False, False, True])
    assert m.visible_count == 2
    assert np.all(np.isnan(m.px[1:3]))
    assert np.all(np.isnan(m.px_rate[1:3]))
    assert np.all(np.isfinite(m.px[[0, 3]]))
    assert np.all(np.isfinite(m.px_rate[[0, 3]]))


def test_tilted_camera_loses_points_behind_it():
    # Pitched up by 100 deg: the ground is behind the image plane.
    m = ut.observe([[0.0, 0.0, 0.0]], [0.0, 0.0, -2.0], [0.0, np.deg2rad(100.0), 0.0])
    assert not m.visible[0]
    assert m.visible_count == 0


def _fov_scene():
    # Level camera at 1 m: pixels u = 80 + 213 x, n = 60 + 213 y.
    pts = np.array(
        [
            [0.0, 0.0, 0.0],  # centre
            [0.3, 0.0, 0.0],  # u = 143.9: inside
            [0.5, 0.0, 0.0],  # u = 186.5: right of the image
            [-0.5, 0.0, 0.0],  # u = -26.5: left of it
            [0.0, 0.3, 0.0],  # n = 123.9: below it
            [0.0, -0.3, 0.0],  # n = -3.9: above it
            [0.0, 0.25, 0.0],  # n = 113.25: inside
        ]
    )
    return pts, [0.0, 0.0, -1.0], [0.0, 0.0, 0.0]


def test_fov_enforced_drops_points_outside_image():
    pts, xi, rpy = _fov_scene()
    m = ut.observe(pts, xi, rpy, camera=ut.Camera(enforce_fov=True))
    expected = np.array([True, True, False, False, False, False, True])
    np.testing.assert_array_equal(m.visible, expected)
    assert m.visible_count == 3
    assert np.all(np.isnan(m.px[~expected]))
    assert np.all(np.isnan(m.px_rate[~expected]))
    inside = m.px[expected]
    assert np.all((inside >= 0) & (inside <= [160.0, 120.0]))


def test_fov_not_enforced_keeps_points_outside_image(ref):
    pts, xi, rpy = _fov_scene()
    m = ut.observe(pts, xi, rpy, camera=ut.Camera(enforce_fov=False))
    assert np.all(m.visible)
    assert m.visible_count == len(pts)
    np.testing.assert_allclose(m.px, ref.image_of(pts, xi, rpy), atol=1e-12)
    assert np.any(m.px[:, 0] > 160.0)
    assert np.any(m.px[:, 0] < 0.0)


def test_paper_initial_position_target_outside_image():
    # docs/model.md §3: from [1, 2, -3] the paper's target is outside the 160 x 120 image.
    rect = np.array([[0.2, 0.25, 0.0], [-0.2, 0.25, 0.0], [-0.2, -0.25, 0.0], [0.2, -0.25, 0.0]])
    rpy = [0.0, 0.0, 0.2]
    seen = ut.observe(rect, [1.0, 2.0, -3.0], rpy, camera=ut.Camera(enforce_fov=True))
    assert seen.visible_count == 0
    assert ut.observe(rect, [1.0, 2.0, -3.0], rpy).visible_count == 4


def test_camera_repr_and_validate():
    cam = ut.Camera(focal_px=100.0, enforce_fov=True)
    assert "focal_px=100" in repr(cam)
    assert "enforce_fov=True" in repr(cam)
    cam.validate()

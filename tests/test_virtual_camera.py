"""Virtual-camera reprojection (docs/model.md §4.1, eq. (7)) and its exact derivative."""

from __future__ import annotations

import numpy as np
import pytest

import uavtrack as ut


def _scene(rng, ref, n=None):
    n = int(rng.integers(3, 9)) if n is None else n
    target = ref.random_flat_target(rng, n)
    xi = ref.random_position_above(rng, target)
    return target, xi


def test_reproject_matches_eq7(rng, ref):
    px = rng.uniform(-40, 200, size=(10, 2))
    for _ in range(10):
        roll, pitch = rng.uniform(-0.4, 0.4, 2)
        np.testing.assert_allclose(
            ut.reproject_to_virtual(px, (roll, pitch, 0.0)),
            ref.virtual_from_pixels(px, roll, pitch),
            rtol=1e-12,
            atol=1e-10,
        )


def test_reproject_level_is_centring():
    px = np.array([[80.0, 60.0], [0.0, 0.0], [160.0, 120.0], [12.5, 99.0]])
    np.testing.assert_allclose(ut.reproject_to_virtual(px, (0.0, 0.0, 1.3)), px - [80.0, 60.0], atol=1e-12)


def test_reproject_ignores_yaw(rng):
    px = rng.uniform(0, 160, size=(5, 2))
    a = ut.reproject_to_virtual(px, (0.2, -0.1, 0.0))
    b = ut.reproject_to_virtual(px, (0.2, -0.1, 2.9))
    np.testing.assert_array_equal(a, b)


def test_virtual_features_invariant_to_roll_and_pitch(rng, ref):
    """The paper's key property: only the yaw and position fix the virtual image."""
    for _ in range(25):
        target, xi = _scene(rng, ref)
        yaw = rng.uniform(-np.pi, np.pi)
        views = []
        for _ in range(4):
            roll, pitch = rng.uniform(-0.4, 0.4, 2)
            m = ut.observe(target, xi, (roll, pitch, yaw))
            assert m.visible_count == len(target)
            views.append(ut.reproject_to_virtual(m.px, (roll, pitch, yaw)))
        # the real images differ ...
        assert (
            np.max(
                np.abs(
                    ut.observe(target, xi, (0.3, 0.0, yaw)).px - ut.observe(target, xi, (0.0, 0.0, yaw)).px
                )
            )
            > 1.0
        )
        # ... the virtual ones do not
        for v in views[1:]:
            np.testing.assert_allclose(v, views[0], rtol=1e-11, atol=1e-9)


def test_virtual_features_equal_level_yawed_camera(rng, ref):
    for _ in range(25):
        target, xi = _scene(rng, ref)
        rpy = ref.random_rpy(rng, 0.4)
        m = ut.observe(target, xi, rpy)
        v = ut.reproject_to_virtual(m.px, rpy)
        np.testing.assert_allclose(v, ref.level_camera_image(target, xi, rpy[2]), rtol=1e-11, atol=1e-9)


def test_virtual_features_of_independent_pixels(rng, ref):
    # Pixels from the independent model, reprojected by the library (no observe in the loop).
    for _ in range(10):
        target, xi = _scene(rng, ref)
        rpy = ref.random_rpy(rng, 0.4)
        px = ref.image_of(target, xi, rpy)
        np.testing.assert_allclose(
            ut.reproject_to_virtual(px, rpy),
            ref.level_camera_image(target, xi, rpy[2]),
            rtol=1e-11,
            atol=1e-9,
        )


def _rel_err(a, b):
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-300))


def test_reprojection_jacobians_vs_finite_difference(rng):
    h_px, h_rad = 1e-3, 1e-6
    for _ in range(30):
        pixel = rng.uniform(0, 160, 2) * [1.0, 0.75]
        roll, pitch = rng.uniform(-0.4, 0.4, 2)
        rpy = np.array([roll, pitch, rng.uniform(-3, 3)])
        v, J_px, J_rp = ut.reprojection_jacobians(pixel, rpy)
        assert J_px.shape == (2, 2)
        assert J_rp.shape == (2, 2)
        np.testing.assert_allclose(v, ut.reproject_to_virtual(pixel[None, :], rpy)[0], atol=1e-12)

        def f(p, r, pt):
            return ut.reproject_to_virtual(np.asarray(p)[None, :], (r, pt, 0.0))[0]

        fd_px = np.column_stack(
            [
                (f(pixel + e * h_px, roll, pitch) - f(pixel - e * h_px, roll, pitch)) / (2 * h_px)
                for e in np.eye(2)
            ]
        )
        fd_rp = np.column_stack(
            (
                (f(pixel, roll + h_rad, pitch) - f(pixel, roll - h_rad, pitch)) / (2 * h_rad),
                (f(pixel, roll, pitch + h_rad) - f(pixel, roll, pitch - h_rad)) / (2 * h_rad),
            )
        )
        assert _rel_err(J_px, fd_px) < 1e-6
        assert _rel_err(J_rp, fd_rp) < 1e-6


def test_reprojection_jacobians_at_level():
    # At zero tilt the reprojection is a shift: J_px = I; a small roll about X_b moves the
    # virtual point of the image centre by -f in n (ray tilts towards -Y).
    v, J_px, J_rp = ut.reprojection_jacobians([80.0, 60.0], (0.0, 0.0, 0.0))
    np.testing.assert_allclose(v, [0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(J_px, np.eye(2), atol=1e-12)
    np.testing.assert_allclose(J_rp, [[0.0, 213.0], [-213.0, 0.0]], atol=1e-12)


@pytest.mark.parametrize("motion", ["translation", "rotation", "moving_target", "combined"])
def test_virtual_feature_velocities_vs_finite_difference(motion, rng, ref):
    """d(vp)/dt from exact optic flow and gyro rates == FD of virtual features along the motion."""
    dt = 1e-6
    for _ in range(12):
        target, xi = _scene(rng, ref)
        n = len(target)
        rpy = ref.random_rpy(rng, 0.4)
        v = rng.uniform(-2, 2, 3) if motion in ("translation", "combined") else np.zeros(3)
        omega = rng.uniform(-1.5, 1.5, 3) if motion in ("rotation", "combined") else np.zeros(3)
        pdot = np.zeros((n, 3))
        if motion in ("moving_target", "combined"):
            pdot[:, :2] = rng.uniform(-1, 1, 2)  # a translating ground target
        m = ut.observe(target, xi, rpy, velocity=v, body_rates=omega, point_velocities=pdot)
        vp, vp_rate = ut.virtual_feature_velocities(m.px, m.px_rate, rpy, omega)
        np.testing.assert_allclose(vp, ut.reproject_to_virtual(m.px, rpy), atol=1e-12)

        R0 = ref.euler_to_r(rpy)
        virt = []
        for t in (dt, -dt):
            R = ref.attitude_at(R0, omega, t)
            rpy_t = ref.r_to_euler(R)
            P = target + pdot * t
            px_t = ut.observe(P, xi + v * t, rpy_t).px
            virt.append(ut.reproject_to_virtual(px_t, rpy_t))
        fd = (virt[0] - virt[1]) / (2 * dt)
        scale = max(1.0, float(np.max(np.abs(fd))))
        np.testing.assert_allclose(vp_rate, fd, rtol=1e-6, atol=1e-6 * scale)

        # And against the independent level camera turned by the yaw only.
        lv = []
        for t in (dt, -dt):
            yaw_t = ref.r_to_euler(ref.attitude_at(R0, omega, t))[2]
            yaw_t = ref.unwrap_close(np.array([yaw_t]), np.array([rpy[2]]))[0]
            lv.append(ref.level_camera_image(target + pdot * t, xi + v * t, yaw_t))
        fd_level = (lv[0] - lv[1]) / (2 * dt)
        np.testing.assert_allclose(vp_rate, fd_level, rtol=1e-6, atol=1e-6 * scale)


def test_virtual_feature_velocities_static_scene_pure_tilt_rates(rng, ref):
    # A hovering UAV that only rolls and pitches: the virtual features stay still.
    for _ in range(10):
        target, xi = _scene(rng, ref)
        rpy = ref.random_rpy(rng, 0.4)
        # body rates whose yaw Euler rate is zero
        rpy_rate = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), 0.0])
        omega = ut.body_rates_from_euler_rates(rpy, rpy_rate)
        m = ut.observe(target, xi, rpy, body_rates=omega)
        assert np.max(np.abs(m.px_rate)) > 1.0  # the real image moves ...
        _, vp_rate = ut.virtual_feature_velocities(m.px, m.px_rate, rpy, omega)
        np.testing.assert_allclose(vp_rate, 0.0, atol=1e-9)  # ... the virtual one does not


def test_custom_camera_virtual_features(rng, ref):
    """Nothing is hard-wired to the paper camera: f and the principal point enter eq. (7)."""
    f, u0, n0 = 480.0, 301.5, 222.25
    cam = ut.Camera(focal_px=f, width_px=640.0, height_px=480.0, u0_px=u0, n0_px=n0)
    for _ in range(10):
        target, xi = _scene(rng, ref)
        rpy = ref.random_rpy(rng, 0.4)
        m = ut.observe(target, xi, rpy, camera=cam)
        np.testing.assert_allclose(m.px, ref.image_of(target, xi, rpy, f, u0, n0), rtol=1e-12, atol=1e-9)
        v = ut.reproject_to_virtual(m.px, rpy, cam)
        np.testing.assert_allclose(v, ref.level_camera_image(target, xi, rpy[2], f), rtol=1e-11, atol=1e-8)

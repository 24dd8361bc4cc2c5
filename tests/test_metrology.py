"""Vision metrology: centroid, relative position, observation circle (docs/model.md §4.2-§4.4)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import uavtrack as ut


def _max_radius_3d(points):
    c = points[:, :2].mean(axis=0)
    return float(np.max(np.linalg.norm(points[:, :2] - c, axis=1)))


def _random_pose_above(rng, ref, target, max_tilt=0.3):
    return ref.random_position_above(rng, target), ref.random_rpy(rng, max_tilt)


def _measure_scene(target, xi, rpy, params=None):
    m = ut.observe(target, xi, rpy)
    assert m.visible_count == len(target)
    kwargs = {} if params is None else {"params": params}
    return ut.measure(m.px, rpy, -xi[2], **kwargs)


def test_paper_desired_height_constant(ref):
    assert pytest.approx(1.7048, abs=1e-4) == ref.PAPER_Z_D


@pytest.mark.parametrize(
    ("xi", "rpy"),
    [
        ((1.0, 0.8, -4.0), (0.0, 0.0, 0.2)),  # Scenario 1 start
        ((1.0, 2.0, -3.0), (0.0, 0.0, 0.2)),  # Table 2
        ((0.0, 0.8, -1.5), (0.0, 0.0, 0.2)),  # Table 2
        ((0.0, 0.0, -1.7048), (0.0, 0.0, 0.0)),  # at the set point
        ((-0.4, 0.3, -2.5), (0.25, -0.2, -2.0)),  # tilted
        ((0.3, -0.2, -6.0), (-0.3, 0.3, 3.0)),
    ],
)
def test_paper_desired_height(xi, rpy, ref):
    xi = np.asarray(xi)
    r = _measure_scene(ref.RECTANGLE, xi, rpy)
    assert r.desired_height_m == pytest.approx(1.7048, abs=1e-4)
    assert r.desired_height_m == pytest.approx(ref.PAPER_Z_D, rel=1e-10)
    h = -xi[2]
    assert r.height_error_m == pytest.approx(h - ref.PAPER_Z_D, abs=1e-9)
    # the circle radius is the projected corner distance: f R / h
    assert r.radius_px == pytest.approx(213.0 * math.hypot(0.2, 0.25) / h, rel=1e-10)


def test_desired_height_independent_of_height_for_flat_target(rng, ref):
    for _ in range(30):
        target = ref.random_flat_target(rng, int(rng.integers(3, 9)))
        xi, rpy = _random_pose_above(rng, ref, target)
        r = _measure_scene(target, xi, rpy)
        expected = 213.0 * _max_radius_3d(target) / 40.0
        assert r.desired_height_m == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize("sigma", [1.0, 0.8, 0.5, 0.1])
def test_sigma_scales_desired_height(sigma, ref):
    params = ut.MetrologyParams(r_opt_px=40.0, sigma=sigma)
    r = _measure_scene(ref.RECTANGLE, np.array([0.3, -0.2, -3.0]), (0.1, -0.05, 0.4), params)
    assert r.desired_height_m == pytest.approx(ref.PAPER_Z_D / sigma, rel=1e-10)
    if sigma == 0.8:
        assert r.desired_height_m == pytest.approx(1.7048 / 0.8, abs=2e-4)


def test_r_opt_scales_desired_height(ref):
    params = ut.MetrologyParams(r_opt_px=80.0)
    r = _measure_scene(ref.RECTANGLE, np.array([0.0, 0.0, -2.0]), (0.0, 0.0, 0.0), params)
    assert r.desired_height_m == pytest.approx(ref.PAPER_Z_D / 2, rel=1e-10)


@pytest.mark.parametrize("setpoint", [0.5, 2.0, 3.7])
def test_constant_height_mode(setpoint, rng, ref):
    params = ut.MetrologyParams(height_mode="constant", height_setpoint_m=setpoint)
    assert params.height_mode == "constant"
    for _ in range(5):
        xi, rpy = _random_pose_above(rng, ref, ref.RECTANGLE)
        r = _measure_scene(ref.RECTANGLE, xi, rpy, params)
        h = -xi[2]
        assert r.desired_height_m == pytest.approx(setpoint, abs=1e-12)
        assert r.height_error_m == pytest.approx(h - setpoint, abs=1e-12)
        assert r.delta_xi[2] == pytest.approx(setpoint - h, abs=1e-12)


def test_height_error_sign_positive_when_too_high(ref):
    high = _measure_scene(ref.RECTANGLE, np.array([0.0, 0.0, -4.0]), (0.0, 0.0, 0.0))
    low = _measure_scene(ref.RECTANGLE, np.array([0.0, 0.0, -1.0]), (0.0, 0.0, 0.0))
    assert high.height_error_m > 0
    assert low.height_error_m < 0
    # NED: too high means the UAV's z is below (more negative than) the desired z
    assert high.delta_xi[2] < 0
    assert low.delta_xi[2] > 0


@pytest.mark.parametrize("target_name", ["RECTANGLE", "IRREGULAR", "random"])
def test_horizontal_error_is_true_offset(target_name, rng, ref):
    for _ in range(30):
        if target_name == "random":
            target = ref.random_flat_target(rng, int(rng.integers(3, 9)), centre_radius=3.0)
        else:
            target = getattr(ref, target_name).copy()
            target[:, :2] += rng.uniform(-3, 3, 2)  # anywhere on the ground
        xi = ref.random_position_above(rng, target, h_range=(1.0, 6.0))
        rpy = ref.random_rpy(rng, 0.3)
        r = _measure_scene(target, xi, rpy)
        true_offset = xi[:2] - target[:, :2].mean(axis=0)  # UAV minus 3-D centroid
        np.testing.assert_allclose(r.delta_xi[:2], true_offset, atol=1e-10)
        assert r.delta_xi[2] == -r.height_error_m
        # rho_V: target centroid relative to the UAV, expressed in the yawed frame V
        rho_true = ref.rz(rpy[2]).T @ (target.mean(axis=0) - xi)
        np.testing.assert_allclose(r.rho_V, rho_true, atol=1e-10)


@pytest.mark.parametrize("target_name", ["RECTANGLE", "IRREGULAR", "random"])
def test_radius_and_centroid(target_name, rng, ref):
    for _ in range(20):
        target = (
            ref.random_flat_target(rng, int(rng.integers(3, 9)))
            if target_name == "random"
            else getattr(ref, target_name)
        )
        xi, rpy = _random_pose_above(rng, ref, target)
        r = _measure_scene(target, xi, rpy)
        vp = ref.level_camera_image(target, xi, rpy[2])
        np.testing.assert_allclose(r.virtual_px, vp, rtol=1e-11, atol=1e-9)
        centroid = vp.mean(axis=0)
        np.testing.assert_allclose(r.centroid_px, centroid, rtol=1e-11, atol=1e-9)
        radius = np.max(np.linalg.norm(vp - centroid, axis=1))
        assert r.radius_px == pytest.approx(radius, rel=1e-11)
        h = -xi[2]
        assert r.radius_px == pytest.approx(213.0 * _max_radius_3d(target) / h, rel=1e-10)


def test_irregular_target_desired_height(ref):
    # docs/model.md §7 irregular target: its centroid is not the origin (-1/120, -1/40) m.
    np.testing.assert_allclose(ref.IRREGULAR[:, :2].mean(axis=0), [-0.05 / 6, -0.15 / 6])
    r = _measure_scene(ref.IRREGULAR, np.array([0.5, 0.4, -3.0]), (0.1, 0.2, -1.0))
    expected = 213.0 * _max_radius_3d(ref.IRREGULAR) / 40.0
    assert r.desired_height_m == pytest.approx(expected, rel=1e-10)
    np.testing.assert_allclose(r.delta_xi[:2], [0.5 + 0.05 / 6, 0.4 + 0.15 / 6], atol=1e-10)


def test_measure_virtual_matches_measure(rng, ref):
    for _ in range(10):
        target = ref.random_flat_target(rng, 5)
        xi, rpy = _random_pose_above(rng, ref, target)
        h = -xi[2]
        vp = ref.level_camera_image(target, xi, rpy[2])
        rv = ut.measure_virtual(vp, h, rpy[2])
        r = _measure_scene(target, xi, rpy)
        np.testing.assert_allclose(rv.delta_xi, r.delta_xi, atol=1e-10)
        assert rv.desired_height_m == pytest.approx(r.desired_height_m, rel=1e-11)
        np.testing.assert_allclose(rv.delta_xi[:2], xi[:2] - target[:, :2].mean(axis=0), atol=1e-10)


def test_measure_virtual_hand_computed():
    # Virtual square, half-size 10 px, centred at (20, -10) px; h = 2 m, yaw = 90 deg.
    vp = np.array([[30.0, 0.0], [10.0, 0.0], [10.0, -20.0], [30.0, -20.0]])
    r = ut.measure_virtual(vp, 2.0, math.pi / 2)
    np.testing.assert_allclose(r.centroid_px, [20.0, -10.0])
    assert r.radius_px == pytest.approx(math.sqrt(200.0))
    np.testing.assert_allclose(r.rho_V, [2.0 * 20.0 / 213.0, 2.0 * -10.0 / 213.0, 2.0])
    # R_psi(90 deg) rho_xy = (-rho_y, rho_x); delta = minus that
    np.testing.assert_allclose(r.delta_xi[:2], [-2.0 * 10.0 / 213.0, -2.0 * 20.0 / 213.0], atol=1e-15)
    assert r.desired_height_m == pytest.approx(2.0 * math.sqrt(200.0) / 40.0)
    assert r.delta_xi[2] == pytest.approx(-(2.0 - 2.0 * math.sqrt(200.0) / 40.0))


def test_metrology_params_defaults():
    p = ut.MetrologyParams()
    assert p.r_opt_px == 40.0
    assert p.sigma == 1.0
    assert p.height_mode == "circle"
    p.validate()


def test_custom_camera_desired_height(rng, ref):
    f = 500.0
    cam = ut.Camera(focal_px=f, width_px=640.0, height_px=480.0, u0_px=320.0, n0_px=240.0)
    params = ut.MetrologyParams(r_opt_px=60.0, sigma=0.9)
    for _ in range(5):
        xi, rpy = _random_pose_above(rng, ref, ref.IRREGULAR)
        m = ut.observe(ref.IRREGULAR, xi, rpy, camera=cam)
        r = ut.measure(m.px, rpy, -xi[2], camera=cam, params=params)
        expected = f * _max_radius_3d(ref.IRREGULAR) / (0.9 * 60.0)
        assert r.desired_height_m == pytest.approx(expected, rel=1e-10)
        np.testing.assert_allclose(r.delta_xi[:2], xi[:2] - ref.IRREGULAR[:, :2].mean(axis=0), atol=1e-10)

"""Relative velocity by partial velocity evaluation (docs/model.md §4.5, eqs. (14)-(16))."""

from __future__ import annotations

import math

import numpy as np
import pytest

import uavtrack as ut

MOTIONS = ["translation", "yaw_rate", "roll_pitch_rates", "moving_target", "combined"]


def _motion(kind, rng, ref, n):
    """A random scene and a true motion of the given kind."""
    target = ref.random_flat_target(rng, n)
    xi = ref.random_position_above(rng, target, h_range=(1.2, 4.0))
    rpy = (
        ref.random_rpy(rng, 0.4)
        if kind in ("combined", "roll_pitch_rates")
        else (
            np.array([0.0, 0.0, rng.uniform(-np.pi, np.pi)])
            if kind != "translation"
            else ref.random_rpy(rng, 0.3)
        )
    )
    v = np.zeros(3)
    omega = np.zeros(3)
    v_target = np.zeros(3)
    if kind in ("translation", "combined"):
        v = rng.uniform(-2.0, 2.0, 3)
    if kind == "yaw_rate":
        omega = np.array([0.0, 0.0, rng.uniform(-1.5, 1.5)])
    if kind == "roll_pitch_rates":
        omega = np.array([rng.uniform(-1.5, 1.5), rng.uniform(-1.5, 1.5), 0.0])
    if kind == "combined":
        omega = rng.uniform(-1.5, 1.5, 3)
    if kind in ("moving_target", "combined"):
        v_target[:2] = rng.uniform(-1.0, 1.0, 2)  # a ground target translating on z = 0
    return target, xi, rpy, v, omega, v_target


def _observe(target, xi, rpy, v, omega, v_target):
    pdot = np.tile(v_target, (len(target), 1))
    m = ut.observe(target, xi, rpy, velocity=v, body_rates=omega, point_velocities=pdot)
    assert m.visible_count == len(target)
    return m


@pytest.mark.parametrize("kind", MOTIONS)
def test_exact_recovery_from_image(kind, rng, ref):
    for _ in range(20):
        n = int(rng.integers(2, 9))
        target, xi, rpy, v, omega, v_t = _motion(kind, rng, ref, n)
        m = _observe(target, xi, rpy, v, omega, v_t)
        est = ut.estimate_relative_velocity_from_image(m.px, m.px_rate, rpy, omega, -xi[2])
        np.testing.assert_allclose(est.delta_v, v - v_t, rtol=0, atol=1e-9)
        np.testing.assert_allclose(est.delta_v_V, ref.rz(rpy[2]).T @ (v - v_t), rtol=0, atol=1e-9)
        assert est.rank == 3
        assert math.isfinite(est.condition_number)
        assert est.condition_number >= 1.0


@pytest.mark.parametrize("kind", MOTIONS)
def test_exact_recovery_from_virtual_features(kind, rng, ref):
    """Feed estimate_relative_velocity with the independent level-camera image and its rate."""
    dt = 1e-6
    for _ in range(10):
        n = int(rng.integers(2, 9))
        target, xi, rpy, v, omega, v_t = _motion(kind, rng, ref, n)
        h = -xi[2]
        yaw_rate = float(ref.w_matrix(rpy)[2] @ omega)
        # Analytic virtual-feature velocity of the level camera turned by yaw only:
        # p_V = Rz(yaw)^T (P - xi), dp_V/dt = -yaw_rate e3 x p_V + Rz(yaw)^T (v_t - v).
        p_V = ref.camera_points(target, xi, ref.rz(rpy[2]))
        dp_V = -np.cross([0.0, 0.0, yaw_rate], p_V) + ref.rz(rpy[2]).T @ (v_t - v)
        vp = 213.0 * p_V[:, :2] / p_V[:, 2:3]
        vp_rate = 213.0 * (dp_V[:, :2] * p_V[:, 2:3] - p_V[:, :2] * dp_V[:, 2:3]) / p_V[:, 2:3] ** 2
        # sanity-check the analytic rate against a finite difference of the level image
        fd = (
            ref.level_camera_image(target + v_t * dt, xi + v * dt, rpy[2] + yaw_rate * dt)
            - ref.level_camera_image(target - v_t * dt, xi - v * dt, rpy[2] - yaw_rate * dt)
        ) / (2 * dt)
        np.testing.assert_allclose(vp_rate, fd, rtol=1e-6, atol=1e-5)
        est = ut.estimate_relative_velocity(vp, vp_rate, h, rpy[2], yaw_rate)
        np.testing.assert_allclose(est.delta_v, v - v_t, rtol=0, atol=1e-9)


def test_two_features_are_enough(rng, ref):
    for kind in MOTIONS:
        target, xi, rpy, v, omega, v_t = _motion(kind, rng, ref, 2)
        m = _observe(target, xi, rpy, v, omega, v_t)
        est = ut.estimate_relative_velocity_from_image(m.px, m.px_rate, rpy, omega, -xi[2])
        np.testing.assert_allclose(est.delta_v, v - v_t, atol=1e-9)
        assert est.rank == 3


def test_paper_hover_is_zero_velocity(ref):
    m = ut.observe(ref.RECTANGLE, [1.0, 0.8, -4.0], [0.0, 0.0, 0.2])
    est = ut.estimate_relative_velocity_from_image(m.px, m.px_rate, [0.0, 0.0, 0.2], [0.0, 0.0, 0.0], 4.0)
    np.testing.assert_allclose(est.delta_v, 0.0, atol=1e-12)


def test_interaction_matrix_layout(rng):
    vp = rng.uniform(-60, 60, size=(5, 2))
    h = 2.3
    L_v, L_psi = ut.interaction_matrix(vp, h)
    assert L_v.shape == (10, 3)
    assert L_psi.shape == (10,)
    for k, (vu, vn) in enumerate(vp):
        np.testing.assert_allclose(
            L_v[2 * k : 2 * k + 2], [[-213.0 / h, 0.0, vu / h], [0.0, -213.0 / h, vn / h]]
        )
        np.testing.assert_allclose(L_psi[2 * k : 2 * k + 2], [vn, -vu])


def _stacked_lstsq(vp, vp_rate, h, yaw, yaw_rate, ref):
    L_v, L_psi = ut.interaction_matrix(vp, h)
    b = vp_rate.reshape(-1) - L_psi * yaw_rate
    x, *_ = np.linalg.lstsq(L_v, b, rcond=None)
    return ref.rz(yaw) @ x, x, np.linalg.svd(L_v, compute_uv=False)


def test_matches_numpy_lstsq_with_noisy_rates(rng, ref):
    for _ in range(40):
        n = int(rng.integers(2, 17))
        vp = rng.uniform(-80, 80, size=(n, 2))
        vp_rate = rng.normal(scale=20.0, size=(n, 2))
        h = rng.uniform(0.5, 8.0)
        yaw = rng.uniform(-np.pi, np.pi)
        yaw_rate = rng.uniform(-2, 2)
        est = ut.estimate_relative_velocity(vp, vp_rate, h, yaw, yaw_rate)
        dv_I, dv_V, sv = _stacked_lstsq(vp, vp_rate, h, yaw, yaw_rate, ref)
        np.testing.assert_allclose(est.delta_v_V, dv_V, rtol=1e-9, atol=1e-10)
        np.testing.assert_allclose(est.delta_v, dv_I, rtol=1e-9, atol=1e-10)
        np.testing.assert_allclose(est.singular_values, sv, rtol=1e-9)
        assert np.all(np.diff(est.singular_values) <= 0)  # descending
        assert est.condition_number == pytest.approx(sv[0] / sv[-1], rel=1e-9)


def test_matches_numpy_lstsq_from_image(rng, ref):
    for _ in range(10):
        target, xi, rpy, v, omega, v_t = _motion("combined", rng, ref, 6)
        m = _observe(target, xi, rpy, v, omega, v_t)
        flow = m.px_rate + rng.normal(scale=3.0, size=m.px_rate.shape)
        h = -xi[2]
        est = ut.estimate_relative_velocity_from_image(m.px, flow, rpy, omega, h)
        vp, vp_rate = ut.virtual_feature_velocities(m.px, flow, rpy, omega)
        yaw_rate = float(ref.w_matrix(rpy)[2] @ omega)
        dv_I, _, sv = _stacked_lstsq(vp, vp_rate, h, rpy[2], yaw_rate, ref)
        np.testing.assert_allclose(est.delta_v, dv_I, rtol=1e-9, atol=1e-10)
        np.testing.assert_allclose(est.singular_values, sv, rtol=1e-9)


def test_ill_conditioned_but_full_rank(ref):
    # Features almost on top of each other far from the image centre: sound LS, still exact.
    vp = np.array([[70.0, 50.0], [70.0 + 1e-3, 50.0], [70.0, 50.0 + 1e-3]])
    h, yaw, yaw_rate = 2.0, 0.3, 0.0
    true_dv_V = np.array([0.2, -0.1, 0.3])
    L_v, _ = ut.interaction_matrix(vp, h)
    rate = (L_v @ true_dv_V).reshape(-1, 2)
    est = ut.estimate_relative_velocity(vp, rate, h, yaw, yaw_rate)
    assert est.rank == 3
    assert est.condition_number > 1e4
    np.testing.assert_allclose(est.delta_v_V, true_dv_V, rtol=1e-6, atol=1e-7)


def _noise_rms(rng, ref, noise_std, trials):
    errs = []
    for _ in range(trials):
        target = ref.RECTANGLE.copy()
        target[:, :2] += rng.uniform(-0.3, 0.3, 2)
        h = rng.uniform(1.7, 3.0)
        xi = np.array([*rng.uniform(-0.4, 0.4, 2), -h])
        rpy = ref.random_rpy(rng, 0.2)
        v = rng.uniform(-0.5, 0.5, 3)
        omega = rng.uniform(-0.5, 0.5, 3)
        v_t = np.array([*rng.uniform(-0.4, 0.4, 2), 0.0])
        m = _observe(target, xi, rpy, v, omega, v_t)
        flow = m.px_rate + rng.normal(scale=noise_std, size=m.px_rate.shape)
        est = ut.estimate_relative_velocity_from_image(m.px, flow, rpy, omega, h)
        errs.append(est.delta_v - (v - v_t))
    errs = np.array(errs)
    return np.sqrt(np.mean(errs**2, axis=0))


def test_noise_graceful_degradation(rng, ref):
    """Paper noise: 0.5 (px/s)^2 on the flow. The error is a few cm/s and scales linearly."""
    std = math.sqrt(0.5)
    rms1 = _noise_rms(rng, ref, std, 600)
    rms2 = _noise_rms(rng, ref, 2 * std, 600)
    # Horizontal ~ (h/f) std / sqrt(N) ~ 5 mm/s; vertical ~ h std / sqrt(S) ~ 2-5 cm/s.
    assert np.all(rms1[:2] < 0.02)
    assert rms1[2] < 0.08
    assert np.linalg.norm(rms1) < 0.1
    assert np.all(rms1 > 1e-4)  # the noise does reach the estimate
    ratio = rms2 / rms1
    assert np.all((ratio > 1.75) & (ratio < 2.25)), ratio


def test_noise_matches_linear_error_propagation(rng, ref):
    """Empirical covariance of the estimate == sigma^2 L_v^+ M M^T L_v^+T (M = d vp / d px)."""
    std = math.sqrt(0.5)
    target = ref.RECTANGLE
    xi = np.array([0.2, -0.1, -2.5])
    rpy = np.array([0.15, -0.1, 0.7])
    h = 2.5
    m = _observe(target, xi, rpy, np.zeros(3), np.zeros(3), np.zeros(3))
    vp = ref.virtual_from_pixels(m.px, rpy[0], rpy[1])
    # independent d(vp)/d(px) by central differences of the reference eq. (7)
    M = np.zeros((8, 8))
    eps = 1e-4
    for k in range(4):
        for j in range(2):
            d = np.zeros(2)
            d[j] = eps
            jac = (
                ref.virtual_from_pixels(m.px[k] + d, rpy[0], rpy[1])
                - ref.virtual_from_pixels(m.px[k] - d, rpy[0], rpy[1])
            ) / (2 * eps)
            M[2 * k : 2 * k + 2, 2 * k + j] = jac[0]
    L_v, _ = ut.interaction_matrix(vp, h)
    P = np.linalg.pinv(L_v)
    cov_V = std**2 * P @ M @ M.T @ P.T
    Rpsi = ref.rz(rpy[2])
    predicted = np.sqrt(np.diag(Rpsi @ cov_V @ Rpsi.T))
    errs = np.array(
        [
            ut.estimate_relative_velocity_from_image(
                m.px, m.px_rate + rng.normal(scale=std, size=(4, 2)), rpy, np.zeros(3), h
            ).delta_v
            for _ in range(3000)
        ]
    )
    rms = np.sqrt(np.mean(errs**2, axis=0))
    np.testing.assert_allclose(rms, predicted, rtol=0.08)
    assert np.all(np.abs(errs.mean(axis=0)) < 4 * predicted / math.sqrt(3000))  # unbiased


def test_rank_deficient_all_features_coincide():
    px = np.tile([[90.0, 70.0]], (4, 1))
    flow = np.tile([[1.0, -2.0]], (4, 1))
    with pytest.raises(ut.RankDeficientError, match="features_px") as info:
        ut.estimate_relative_velocity_from_image(px, flow, [0.1, 0.0, 0.3], [0.0, 0.0, 0.0], 2.0)
    err = info.value
    assert isinstance(err, ValueError)
    assert err.rank == 2
    assert err.condition_number == math.inf
    assert err.singular_values.shape == (3,)
    assert err.singular_values[-1] == 0.0
    assert err.singular_values[0] > 0.0


@pytest.mark.parametrize("n", [2, 3, 5, 7])
@pytest.mark.parametrize("pixel", [(90.0, 70.0), (97.3, 41.9), (80.1, 60.7)])
def test_rank_deficient_coincident_features_report_infinite_condition(n, pixel):
    """Features that all sit on one pixel: L_v has rank 2 and an infinite condition number,
    whatever N and whatever the (tilted) reprojection makes of the pixel values."""
    px = np.tile([pixel], (n, 1))
    flow = np.tile([[0.5, 1.5]], (n, 1))
    rpy = (0.13, -0.21, 0.4)
    with pytest.raises(ut.RankDeficientError, match=r"rank 2 .*condition number inf") as info:
        ut.estimate_relative_velocity_from_image(px, flow, rpy, (0.1, 0.0, -0.2), 2.0)
    assert info.value.rank == 2
    assert info.value.condition_number == math.inf
    assert info.value.singular_values[-1] == 0.0


def test_rank_deficient_virtual():
    vp = np.tile([[5.0, -3.0]], (3, 1))
    with pytest.raises(ut.RankDeficientError, match="virtual_px") as info:
        ut.estimate_relative_velocity(vp, np.zeros((3, 2)), 2.0, 0.0, 0.0)
    assert info.value.rank == 2
    assert info.value.condition_number == math.inf
    assert issubclass(ut.RankDeficientError, ValueError)


def test_rank_tol_controls_rank():
    vp = np.array([[0.0, 0.0], [1e-3, 0.0], [0.0, 1e-3]])
    rate = np.zeros((3, 2))
    est = ut.estimate_relative_velocity(vp, rate, 2.0, 0.0, 0.0)
    assert est.rank == 3
    loose = ut.VelocityEstimatorParams(rank_tol=0.5)
    with pytest.raises(ut.RankDeficientError) as info:
        ut.estimate_relative_velocity(vp, rate, 2.0, 0.0, 0.0, params=loose)
    assert info.value.rank == 2


def test_custom_camera_exact_recovery(rng, ref):
    cam = ut.Camera(focal_px=350.0, width_px=320.0, height_px=240.0, u0_px=150.0, n0_px=130.0)
    for _ in range(10):
        target, xi, rpy, v, omega, v_t = _motion("combined", rng, ref, 5)
        pdot = np.tile(v_t, (5, 1))
        m = ut.observe(target, xi, rpy, velocity=v, body_rates=omega, point_velocities=pdot, camera=cam)
        est = ut.estimate_relative_velocity_from_image(m.px, m.px_rate, rpy, omega, -xi[2], camera=cam)
        np.testing.assert_allclose(est.delta_v, v - v_t, atol=1e-9)
        L_v, _ = ut.interaction_matrix(ut.reproject_to_virtual(m.px, rpy, cam), -xi[2], cam)
        assert L_v[0, 0] == pytest.approx(-350.0 / -xi[2])

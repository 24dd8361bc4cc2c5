"""Frames and rotations (docs/model.md §1): ZYX Euler angles, R = Rz Ry Rx, W(Phi), wrap_angle."""

from __future__ import annotations

import math

import numpy as np
import pytest

import uavtrack as ut

N_RANDOM = 50


def _random_angles(rng, n=N_RANDOM, pitch_margin=1e-3):
    roll = rng.uniform(-np.pi, np.pi, n)
    pitch = rng.uniform(-np.pi / 2 + pitch_margin, np.pi / 2 - pitch_margin, n)
    yaw = rng.uniform(-np.pi, np.pi, n)
    return np.column_stack((roll, pitch, yaw))


def test_rotation_is_proper_orthonormal(rng):
    for rpy in _random_angles(rng):
        R = ut.rotation_from_euler(rpy)
        assert R.shape == (3, 3)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-14)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)


def test_rotation_matches_independent_zyx(rng, ref):
    for rpy in _random_angles(rng):
        np.testing.assert_allclose(ut.rotation_from_euler(rpy), ref.euler_to_r(rpy), atol=1e-14)


@pytest.mark.parametrize(
    ("rpy", "body_vec", "ned_vec"),
    [
        # Yaw 90 deg: body forward points East.
        ((0.0, 0.0, math.pi / 2), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
        # Pitch up 90 deg: body forward points Up (= -Down).
        ((0.0, math.pi / 2 - 1e-12, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, -1.0)),
        # Roll right 90 deg: body right points Down.
        ((math.pi / 2, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)),
        # Level: the camera axis (+Z_b) points Down.
        ((0.0, 0.0, 1.234), (0.0, 0.0, 1.0), (0.0, 0.0, 1.0)),
    ],
)
def test_rotation_maps_body_to_ned(rpy, body_vec, ned_vec):
    np.testing.assert_allclose(ut.rotation_from_euler(rpy) @ body_vec, ned_vec, atol=1e-11)


def test_euler_round_trip(rng):
    for rpy in _random_angles(rng):
        back = ut.euler_from_rotation(ut.rotation_from_euler(rpy))
        np.testing.assert_allclose(back, rpy, atol=1e-12)


def test_euler_from_independent_rotation(rng, ref):
    for rpy in _random_angles(rng):
        np.testing.assert_allclose(ut.euler_from_rotation(ref.euler_to_r(rpy)), rpy, atol=1e-12)


def test_euler_from_rotation_ranges(rng):
    # Angles outside the principal ranges come back wrapped but describe the same rotation.
    for rpy in rng.uniform(-10, 10, size=(N_RANDOM, 3)):
        R = ut.rotation_from_euler(rpy)
        back = ut.euler_from_rotation(R)
        assert -np.pi < back[0] <= np.pi
        assert -np.pi / 2 <= back[1] <= np.pi / 2
        assert -np.pi < back[2] <= np.pi
        np.testing.assert_allclose(ut.rotation_from_euler(back), R, atol=1e-12)


@pytest.mark.parametrize(
    ("R", "expected"),
    [
        # half turns with negative zeros where atan2 would give -pi
        (np.array([[-1.0, 0.0, 0.0], [-0.0, -1.0, 0.0], [0.0, 0.0, 1.0]]), (0.0, 0.0, math.pi)),
        (np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, -0.0, -1.0]]), (math.pi, 0.0, 0.0)),
        (np.array([[-1.0, 0.0, 0.0], [-0.0, 1.0, 0.0], [0.0, -0.0, -1.0]]), (math.pi, 0.0, math.pi)),
    ],
)
def test_euler_from_rotation_half_turns_are_plus_pi(R, expected):
    back = ut.euler_from_rotation(R)
    np.testing.assert_allclose(back, expected, atol=1e-15)
    np.testing.assert_allclose(ut.rotation_from_euler(back), R, atol=1e-15)


@pytest.mark.parametrize("pitch", [math.pi / 2, -math.pi / 2])
def test_euler_from_rotation_at_gimbal_lock(pitch, ref):
    R = ref.euler_to_r((0.7, pitch, -0.4))
    back = ut.euler_from_rotation(R)
    assert back[1] == pytest.approx(pitch, abs=1e-7)
    assert back[0] == 0.0  # documented convention at the singularity
    np.testing.assert_allclose(ref.euler_to_r(back), R, atol=1e-9)


def test_yaw_times_tilt_is_full_rotation(rng, ref):
    for roll, pitch, yaw in _random_angles(rng):
        Rpsi = ut.yaw_rotation(yaw)
        Rtp = ut.tilt_rotation(roll, pitch)
        np.testing.assert_allclose(Rpsi, ref.rz(yaw), atol=1e-15)
        np.testing.assert_allclose(Rtp, ref.ry(pitch) @ ref.rx(roll), atol=1e-15)
        np.testing.assert_allclose(Rpsi @ Rtp, ut.rotation_from_euler((roll, pitch, yaw)), atol=1e-14)


def test_euler_rate_matrix_matches_eq3(rng, ref):
    for rpy in _random_angles(rng, pitch_margin=0.1):
        np.testing.assert_allclose(ut.euler_rate_matrix(rpy), ref.w_matrix(rpy), rtol=1e-13, atol=1e-13)


def test_euler_rates_match_finite_difference_of_integrated_attitude(rng, ref):
    """Phi_dot = W(Phi) omega: integrate R(t) = R0 expm(skew(omega) t) and difference its angles."""
    dt = 1e-5
    for rpy in _random_angles(rng, n=30, pitch_margin=0.2):
        omega = rng.uniform(-2.0, 2.0, 3)
        R0 = ref.euler_to_r(rpy)
        plus = ref.r_to_euler(ref.attitude_at(R0, omega, dt))
        minus = ref.r_to_euler(ref.attitude_at(R0, omega, -dt))
        plus = ref.unwrap_close(plus, rpy)
        minus = ref.unwrap_close(minus, rpy)
        fd = (plus - minus) / (2 * dt)
        rates = ut.euler_rates(rpy, omega)
        np.testing.assert_allclose(rates, fd, rtol=1e-6, atol=1e-7)
        np.testing.assert_allclose(rates, ut.euler_rate_matrix(rpy) @ omega, atol=1e-13)


def test_body_rates_invert_euler_rates(rng):
    for rpy in _random_angles(rng, pitch_margin=0.05):
        omega = rng.normal(size=3)
        rates = ut.euler_rates(rpy, omega)
        np.testing.assert_allclose(ut.body_rates_from_euler_rates(rpy, rates), omega, rtol=1e-10, atol=1e-10)
        # and the other way round
        rpy_rate = rng.normal(size=3)
        body = ut.body_rates_from_euler_rates(rpy, rpy_rate)
        np.testing.assert_allclose(ut.euler_rates(rpy, body), rpy_rate, rtol=1e-10, atol=1e-10)


def test_body_rates_from_euler_rates_defined_at_singularity():
    # W^-1 exists everywhere: at pitch = pi/2 a pure yaw rate is a body rate about -x/z mix.
    body = ut.body_rates_from_euler_rates((0.0, math.pi / 2, 0.0), (0.0, 0.0, 1.0))
    np.testing.assert_allclose(body, (-1.0, 0.0, 0.0), atol=1e-12)
    assert np.all(np.isfinite(body))


@pytest.mark.parametrize(
    ("angle", "expected"),
    [
        (0.0, 0.0),
        (math.pi, math.pi),
        (-math.pi, math.pi),
        (3 * math.pi, math.pi),
        (-3 * math.pi, math.pi),
        (2 * math.pi, 0.0),
        (-2 * math.pi, 0.0),
        (math.pi + 0.1, -math.pi + 0.1),
        (-math.pi - 0.1, math.pi - 0.1),
        (1.0 + 2 * math.pi * 1000, 1.0),
        (-1.0 - 2 * math.pi * 12345, -1.0),
        (0.5 + 2 * math.pi * 1e6, 0.5),
    ],
)
def test_wrap_angle_values(angle, expected):
    w = ut.wrap_angle(angle)
    assert -math.pi < w <= math.pi
    # Large multiples lose bits in the input itself; allow for that.
    tol = 1e-12 + 4 * np.spacing(abs(angle))
    if abs(expected) == math.pi:
        assert abs(w) == pytest.approx(math.pi, abs=tol)
    else:
        assert w == pytest.approx(expected, abs=tol)


def test_wrap_angle_exact_pi_is_positive():
    assert ut.wrap_angle(math.pi) == math.pi
    assert ut.wrap_angle(-math.pi) == math.pi


def test_wrap_angle_random_range_and_congruence(rng):
    for a in rng.uniform(-1e3, 1e3, 200):
        w = ut.wrap_angle(a)
        assert -math.pi < w <= math.pi
        k = (a - w) / (2 * math.pi)
        assert k == pytest.approx(round(k), abs=1e-9)


@pytest.mark.parametrize("pitch", [math.pi / 2, -math.pi / 2, 3 * math.pi / 2])
def test_euler_singularity_raises(pitch):
    with pytest.raises(ValueError, match=r"rpy pitch"):
        ut.euler_rates((0.1, pitch, 0.2), (0.1, 0.2, 0.3))
    with pytest.raises(ValueError, match=r"rpy pitch"):
        ut.euler_rate_matrix((0.1, pitch, 0.2))


def test_euler_rates_just_off_singularity_is_finite():
    rates = ut.euler_rates((0.0, math.pi / 2 - 1e-3, 0.0), (0.0, 0.0, 1e-3))
    assert np.all(np.isfinite(rates))

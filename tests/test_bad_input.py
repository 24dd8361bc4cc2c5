"""Every error path raises ValueError (TypeError for non-numeric input) naming the argument and
showing the offending value."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

import uavtrack as ut

RECT_PX = np.array([[101.3, 81.3], [58.7, 81.3], [58.7, 38.7], [101.3, 38.7]])
LEVEL = (0.0, 0.0, 0.0)
POINTS_I = np.array([[0.2, 0.25, 0.0], [-0.2, 0.25, 0.0], [-0.2, -0.25, 0.0]])


# --- shapes ---------------------------------------------------------------------------------

BAD_SHAPES_2 = [
    (np.zeros((4, 3)), r"\(4, 3\)"),
    (np.zeros(4), r"\(4,\)"),
    (np.zeros((2, 2, 2)), r"\(2, 2, 2\)"),
    (np.float64(3.0), r"\(\)"),
]


@pytest.mark.parametrize(("bad", "shape"), BAD_SHAPES_2)
@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda a: ut.measure(a, LEVEL, 2.0), "features_px"),
        (lambda a: ut.measure_virtual(a, 2.0, 0.0), "virtual_px"),
        (lambda a: ut.reproject_to_virtual(a, LEVEL), "features_px"),
        (lambda a: ut.virtual_feature_velocities(a, np.zeros((4, 2)), LEVEL, LEVEL), "features_px"),
        (lambda a: ut.virtual_feature_velocities(RECT_PX, a, LEVEL, LEVEL), "flow_px"),
        (lambda a: ut.estimate_relative_velocity(a, np.zeros((4, 2)), 2.0, 0.0, 0.0), "virtual_px"),
        (lambda a: ut.estimate_relative_velocity(RECT_PX, a, 2.0, 0.0, 0.0), "virtual_rate"),
        (lambda a: ut.estimate_relative_velocity_from_image(a, RECT_PX, LEVEL, LEVEL, 2.0), "features_px"),
        (lambda a: ut.estimate_relative_velocity_from_image(RECT_PX, a, LEVEL, LEVEL, 2.0), "flow_px"),
        (lambda a: ut.interaction_matrix(a, 2.0), "virtual_px"),
    ],
)
def test_pixel_arrays_must_be_n_by_2(call, name, bad, shape):
    with pytest.raises(ValueError, match=rf"{name} must have shape \(N, 2\), got {shape}"):
        call(bad)


@pytest.mark.parametrize(
    ("bad", "shape"),
    [(np.zeros((3, 2)), r"\(3, 2\)"), (np.zeros(3), r"\(3,\)"), (np.zeros((3, 4)), r"\(3, 4\)")],
)
@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda a: ut.project(a), "points_C"),
        (lambda a: ut.pixel_velocity(a, np.zeros((3, 3))), "points_C"),
        (lambda a: ut.pixel_velocity(POINTS_I + [0, 0, 1], a), "velocities_C"),
        (lambda a: ut.observe(a, (0.0, 0.0, -2.0), LEVEL), "points_I"),
        (lambda a: ut.observe(POINTS_I, (0, 0, -2.0), LEVEL, point_velocities=a), "point_velocities"),
    ],
)
def test_point_arrays_must_be_n_by_3(call, name, bad, shape):
    with pytest.raises(ValueError, match=rf"{name} must have shape \(N, 3\), got {shape}"):
        call(bad)


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda a: ut.rotation_from_euler(a), "rpy"),
        (lambda a: ut.euler_rates(a, LEVEL), "rpy"),
        (lambda a: ut.euler_rates(LEVEL, a), "body_rates"),
        (lambda a: ut.body_rates_from_euler_rates(LEVEL, a), "rpy_rate"),
        (lambda a: ut.observe(POINTS_I, a, LEVEL), "position"),
        (lambda a: ut.observe(POINTS_I, (0, 0, -2.0), a), "rpy"),
        (lambda a: ut.observe(POINTS_I, (0, 0, -2.0), LEVEL, velocity=a), "velocity"),
        (lambda a: ut.observe(POINTS_I, (0, 0, -2.0), LEVEL, body_rates=a), "body_rates"),
        (lambda a: ut.measure(RECT_PX, a, 2.0), "rpy"),
        (lambda a: ut.reproject_to_virtual(RECT_PX, a), "rpy"),
        (lambda a: ut.estimate_relative_velocity_from_image(RECT_PX, RECT_PX, LEVEL, a, 2.0), "body_rates"),
    ],
)
@pytest.mark.parametrize(("bad", "shape"), [((0.0, 0.0), r"\(2,\)"), (np.zeros((3, 1)), r"\(3, 1\)")])
def test_vectors_must_have_three_entries(call, name, bad, shape):
    with pytest.raises(ValueError, match=rf"{name} must have shape \(3,\), got {shape}"):
        call(bad)


def test_rotation_must_be_3_by_3():
    with pytest.raises(ValueError, match=r"R_IB must have shape \(3, 3\), got \(2, 2\)"):
        ut.euler_from_rotation(np.eye(2))
    with pytest.raises(ValueError, match=r"R_IB is not finite"):
        ut.euler_from_rotation(np.full((3, 3), np.nan))


def test_pixel_must_have_two_entries():
    with pytest.raises(ValueError, match=r"pixel must have shape \(2,\), got \(3,\)"):
        ut.reprojection_jacobians((1.0, 2.0, 3.0), LEVEL)


# --- non-finite values ----------------------------------------------------------------------


@pytest.mark.parametrize("bad_value", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda a: ut.measure(a, LEVEL, 2.0), "features_px"),
        (lambda a: ut.measure_virtual(a, 2.0, 0.0), "virtual_px"),
        (lambda a: ut.reproject_to_virtual(a, LEVEL), "features_px"),
        (lambda a: ut.estimate_relative_velocity(a, np.zeros((4, 2)), 2.0, 0.0, 0.0), "virtual_px"),
        (lambda a: ut.estimate_relative_velocity(RECT_PX, a, 2.0, 0.0, 0.0), "virtual_rate"),
        (lambda a: ut.estimate_relative_velocity_from_image(a, RECT_PX, LEVEL, LEVEL, 2.0), "features_px"),
        (lambda a: ut.estimate_relative_velocity_from_image(RECT_PX, a, LEVEL, LEVEL, 2.0), "flow_px"),
        (lambda a: ut.virtual_feature_velocities(RECT_PX, a, LEVEL, LEVEL), "flow_px"),
    ],
)
def test_non_finite_features(call, name, bad_value):
    arr = RECT_PX.copy()
    arr[2, 1] = bad_value
    value = re.escape(f"{bad_value:g}")
    with pytest.raises(ValueError, match=rf"{name}\[2\] = \(.*{value}.*\) is not finite"):
        call(arr)


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda a: ut.observe(a, (0, 0, -2.0), LEVEL), "points_I"),
        (lambda a: ut.project(a), "points_C"),
    ],
)
def test_non_finite_points(call, name):
    arr = POINTS_I + [0.0, 0.0, 1.0]
    arr[1, 0] = math.nan
    with pytest.raises(ValueError, match=rf"{name}\[1\] = \(nan, .*\) is not finite"):
        call(arr)


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda a: ut.rotation_from_euler(a), "rpy"),
        (lambda a: ut.observe(POINTS_I, a, LEVEL), "position"),
        (lambda a: ut.observe(POINTS_I, (0, 0, -2.0), LEVEL, velocity=a), "velocity"),
        (lambda a: ut.measure(RECT_PX, a, 2.0), "rpy"),
        (lambda a: ut.euler_rates(LEVEL, a), "body_rates"),
    ],
)
def test_non_finite_vectors(call, name):
    with pytest.raises(ValueError, match=rf"{name} = \(0, nan, 0\) is not finite"):
        call((0.0, math.nan, 0.0))


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda x: ut.wrap_angle(x), "angle"),
        (lambda x: ut.yaw_rotation(x), "yaw"),
        (lambda x: ut.tilt_rotation(x, 0.0), "roll"),
        (lambda x: ut.tilt_rotation(0.0, x), "pitch"),
        (lambda x: ut.measure_virtual(RECT_PX - 80.0, 2.0, x), "yaw"),
        (lambda x: ut.estimate_relative_velocity(RECT_PX, RECT_PX, 2.0, x, 0.0), "yaw"),
        (lambda x: ut.estimate_relative_velocity(RECT_PX, RECT_PX, 2.0, 0.0, x), "yaw_rate"),
    ],
)
@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_scalars(call, name, bad):
    with pytest.raises(ValueError, match=rf"{name} must be finite, got {bad:g}"):
        call(bad)


# --- non-numeric ----------------------------------------------------------------------------


@pytest.mark.parametrize("bad", ["abc", None, [["a", "b"]], {"x": 1}])
@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda a: ut.measure(a, LEVEL, 2.0), "features_px"),
        (lambda a: ut.observe(a, (0.0, 0.0, -2.0), LEVEL), "points_I"),
        (lambda a: ut.rotation_from_euler(a), "rpy"),
        (lambda a: ut.estimate_relative_velocity(a, RECT_PX, 2.0, 0.0, 0.0), "virtual_px"),
    ],
)
def test_non_numeric_is_type_error(call, name, bad):
    with pytest.raises(TypeError, match=rf"{name} must be a numeric array, got"):
        call(bad)


def test_non_numeric_scalar_is_type_error():
    with pytest.raises(TypeError, match="height"):
        ut.measure(RECT_PX, LEVEL, "high")


# --- feature counts -------------------------------------------------------------------------


@pytest.mark.parametrize("n", [0, 1, 2])
def test_measure_needs_three_features(n):
    with pytest.raises(ValueError, match=rf"features_px needs at least 3 features.*got {n}"):
        ut.measure(RECT_PX[:n], LEVEL, 2.0)
    with pytest.raises(ValueError, match=rf"virtual_px needs at least 3 features.*got {n}"):
        ut.measure_virtual(RECT_PX[:n] - 80.0, 2.0, 0.0)


@pytest.mark.parametrize("n", [0, 1])
def test_velocity_needs_two_features(n):
    with pytest.raises(ValueError, match=rf"virtual_px needs at least 2 features, got {n}"):
        ut.estimate_relative_velocity(RECT_PX[:n], RECT_PX[:n], 2.0, 0.0, 0.0)
    with pytest.raises(ValueError, match=rf"features_px needs at least 2 features, got {n}"):
        ut.estimate_relative_velocity_from_image(RECT_PX[:n], RECT_PX[:n], LEVEL, LEVEL, 2.0)


def test_too_many_features():
    n = ut.MAX_FEATURES + 1
    assert ut.MAX_FEATURES >= 3
    pts2 = np.tile(RECT_PX[:1], (n, 1))
    pts3 = np.tile(POINTS_I[:1], (n, 1))
    msg = rf"has {n} rows; at most {ut.MAX_FEATURES}"
    with pytest.raises(ValueError, match=rf"features_px {msg}"):
        ut.measure(pts2, LEVEL, 2.0)
    with pytest.raises(ValueError, match=rf"virtual_px {msg}"):
        ut.estimate_relative_velocity(pts2, pts2, 2.0, 0.0, 0.0)
    with pytest.raises(ValueError, match=rf"points_I {msg}"):
        ut.observe(pts3, (0.0, 0.0, -2.0), LEVEL)
    with pytest.raises(ValueError, match=rf"features_px {msg}"):
        ut.reproject_to_virtual(pts2, LEVEL)
    # exactly MAX_FEATURES is fine
    ut.reproject_to_virtual(pts2[:-1], LEVEL)


@pytest.mark.parametrize(
    ("call", "name", "ref_name"),
    [
        (
            lambda: ut.estimate_relative_velocity(RECT_PX, RECT_PX[:3], 2.0, 0.0, 0.0),
            "virtual_rate",
            "virtual_px",
        ),
        (
            lambda: ut.estimate_relative_velocity_from_image(RECT_PX, RECT_PX[:3], LEVEL, LEVEL, 2.0),
            "flow_px",
            "features_px",
        ),
        (lambda: ut.virtual_feature_velocities(RECT_PX, RECT_PX[:3], LEVEL, LEVEL), "flow_px", "features_px"),
        (
            lambda: ut.observe(POINTS_I, (0, 0, -2.0), LEVEL, point_velocities=np.zeros((2, 3))),
            "point_velocities",
            "points_I",
        ),
        (lambda: ut.pixel_velocity(POINTS_I + [0, 0, 1], np.zeros((4, 3))), "velocities_C", "points_C"),
    ],
)
def test_mismatched_row_counts(call, name, ref_name):
    with pytest.raises(ValueError, match=rf"{name} must have as many rows as {ref_name}"):
        call()


# --- parameters -----------------------------------------------------------------------------


@pytest.mark.parametrize("field", ["focal_px", "width_px", "height_px"])
@pytest.mark.parametrize("bad", [-1.0, 0.0, math.nan, math.inf])
def test_camera_positive_fields(field, bad):
    with pytest.raises(ValueError, match=rf"camera\.{field} must be finite and > 0, got {bad:g}"):
        ut.Camera(**{field: bad})


def test_camera_focal_minus_one():
    with pytest.raises(ValueError, match=r"camera\.focal_px .*got -1"):
        ut.Camera(focal_px=-1)


@pytest.mark.parametrize("field", ["u0_px", "n0_px"])
def test_camera_principal_point_finite(field):
    with pytest.raises(ValueError, match=rf"camera\.{field} must be finite, got nan"):
        ut.Camera(**{field: math.nan})


def test_camera_mutated_invalid_is_rejected_on_use():
    cam = ut.Camera()
    cam.focal_px = -5.0
    with pytest.raises(ValueError, match=r"camera\.focal_px .*got -5"):
        cam.validate()
    with pytest.raises(ValueError, match=r"camera\.focal_px .*got -5"):
        ut.project([[0.0, 0.0, 1.0]], cam)
    with pytest.raises(ValueError, match=r"camera\.focal_px .*got -5"):
        ut.measure(RECT_PX, LEVEL, 2.0, camera=cam)


def test_camera_is_keyword_only():
    with pytest.raises(TypeError):
        ut.Camera(213.0)  # type: ignore[misc]


@pytest.mark.parametrize("bad", [0.0, -1.5, math.nan, math.inf, -math.inf])
@pytest.mark.parametrize(
    "call",
    [
        lambda h: ut.measure(RECT_PX, LEVEL, h),
        lambda h: ut.measure_virtual(RECT_PX - 80.0, h, 0.0),
        lambda h: ut.estimate_relative_velocity(RECT_PX, RECT_PX, h, 0.0, 0.0),
        lambda h: ut.estimate_relative_velocity_from_image(RECT_PX, RECT_PX, LEVEL, LEVEL, h),
        lambda h: ut.interaction_matrix(RECT_PX, h),
    ],
)
def test_height_must_be_positive(call, bad):
    with pytest.raises(ValueError, match=rf"height must be finite and > 0, got {bad:g}"):
        call(bad)


@pytest.mark.parametrize("bad", [0.0, -0.1, 1.0 + 1e-9, 1.5, math.nan])
def test_sigma_in_unit_interval(bad):
    with pytest.raises(ValueError, match=rf"params\.sigma must be in \(0, 1\], got {bad:g}"):
        ut.MetrologyParams(sigma=bad)


@pytest.mark.parametrize("bad", [0.0, -40.0, math.nan])
def test_r_opt_positive(bad):
    with pytest.raises(ValueError, match=rf"params\.r_opt_px must be finite and > 0, got {bad:g}"):
        ut.MetrologyParams(r_opt_px=bad)


@pytest.mark.parametrize("bad", [0.0, -2.0, math.inf])
def test_height_setpoint_positive(bad):
    with pytest.raises(ValueError, match=r"params\.height_setpoint_m must be finite and > 0"):
        ut.MetrologyParams(height_mode="constant", height_setpoint_m=bad)


@pytest.mark.parametrize("bad", ["Circle", "const", "", "height"])
def test_bad_height_mode(bad):
    msg = rf"height_mode must be 'circle' or 'constant', got '{bad}'"
    with pytest.raises(ValueError, match=msg):
        ut.MetrologyParams(height_mode=bad)
    p = ut.MetrologyParams()
    with pytest.raises(ValueError, match=rf"height_mode .*got '{bad}'"):
        p.height_mode = bad


@pytest.mark.parametrize("bad", [-1e-12, -1.0, 1.0, 2.0, math.nan, math.inf])
def test_rank_tol_range(bad):
    with pytest.raises(ValueError, match=rf"params\.rank_tol must be in \[0, 1\), got {bad:g}"):
        ut.VelocityEstimatorParams(rank_tol=bad)


def test_rank_tol_bounds_accepted():
    assert ut.VelocityEstimatorParams(rank_tol=0.0).rank_tol == 0.0
    ut.VelocityEstimatorParams(rank_tol=0.999)


def test_mutated_params_are_rejected_on_use():
    p = ut.MetrologyParams()
    p.sigma = 2.0
    with pytest.raises(ValueError, match=r"params\.sigma .*got 2"):
        ut.measure(RECT_PX, LEVEL, 2.0, params=p)
    q = ut.VelocityEstimatorParams()
    q.rank_tol = -1.0
    with pytest.raises(ValueError, match=r"params\.rank_tol .*got -1"):
        ut.estimate_relative_velocity(RECT_PX, RECT_PX, 2.0, 0.0, 0.0, params=q)


# --- geometry -------------------------------------------------------------------------------


def test_project_behind_camera():
    pts = np.array([[0.0, 0.0, 1.0], [0.5, -0.25, -2.0]])
    with pytest.raises(ValueError, match=r"points_C\[1\] = \(0\.5, -0\.25, -2\) lies behind"):
        ut.project(pts)
    with pytest.raises(ValueError, match=r"points_C\[0\] = \(0, 0, 0\) lies behind"):
        ut.project([[0.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match=r"points_C\[1\] = .* lies behind"):
        ut.pixel_velocity(pts, np.zeros((2, 3)))


# At pitch = 1.4 rad, q3 = f cos(pitch) - (u - u0) sin(pitch) < 0 for u - u0 > 36.7 px.
ABOVE_HORIZON = np.array([[80.0, 60.0], [150.0, 60.0], [60.0, 60.0]])
STEEP = (0.0, 1.4, 0.0)


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: ut.reproject_to_virtual(ABOVE_HORIZON, STEEP), "features_px"),
        (lambda: ut.measure(ABOVE_HORIZON, STEEP, 2.0), "features_px"),
        (lambda: ut.virtual_feature_velocities(ABOVE_HORIZON, np.zeros((3, 2)), STEEP, LEVEL), "features_px"),
        (
            lambda: ut.estimate_relative_velocity_from_image(
                ABOVE_HORIZON, np.zeros((3, 2)), STEEP, LEVEL, 2.0
            ),
            "features_px",
        ),
    ],
)
def test_reproject_above_horizon(call, name):
    with pytest.raises(
        ValueError,
        match=rf"{name}\[1\] = \(150, 60\) reprojects behind the virtual camera at roll = 0, "
        r"pitch = 1\.4",
    ):
        call()


def test_reprojection_jacobians_above_horizon():
    with pytest.raises(ValueError, match=r"\(150, 60\) reprojects behind the virtual camera"):
        ut.reprojection_jacobians((150.0, 60.0), STEEP)


def test_reproject_above_horizon_roll():
    # Rolling by -1.4 rad: rays with n - n0 > 36.7 px point above the horizon.
    with pytest.raises(ValueError, match=r"features_px\[0\] = \(80, 100\) .*roll = -1\.4"):
        ut.reproject_to_virtual([[80.0, 100.0]], (-1.4, 0.0, 0.0))


@pytest.mark.parametrize(
    "call",
    [
        lambda: ut.virtual_feature_velocities(RECT_PX, RECT_PX, (0.0, math.pi / 2, 0.0), LEVEL),
        lambda: ut.estimate_relative_velocity_from_image(
            RECT_PX, RECT_PX, (0.0, math.pi / 2, 0.0), LEVEL, 2.0
        ),
        lambda: ut.euler_rates((0.0, math.pi / 2, 0.0), LEVEL),
    ],
)
def test_singular_attitude(call):
    with pytest.raises(ValueError, match=r"rpy pitch = 1\.570796\d* rad is at the Euler singularity"):
        call()


@pytest.mark.parametrize(
    "features",
    [
        np.array([[10.0, 10.0], [20.0, 20.0], [30.0, 30.0]]),
        np.array([[10.0, 10.0], [20.0, 20.0], [30.0, 30.0], [-5.0, -5.0]]),
        np.array([[0.0, 5.0], [1.0, 5.0], [2.0, 5.0], [7.0, 5.0]]),
        np.tile([[42.0, 17.0]], (3, 1)),
    ],
)
def test_collinear_features(features):
    n = len(features)
    with pytest.raises(ValueError, match=rf"features_px \(N = {n}\): .*collinear"):
        ut.measure(features + [80.0, 60.0], LEVEL, 2.0)
    with pytest.raises(ValueError, match=rf"virtual_px \(N = {n}\): .*collinear"):
        ut.measure_virtual(features, 2.0, 0.0)


def test_collinear_tilted_measure():
    # Three ground points on a line seen by a tilted camera: still collinear in V.
    pts = np.array([[0.0, 0.0, 0.0], [0.1, 0.2, 0.0], [0.3, 0.6, 0.0]])
    rpy = (0.2, -0.15, 0.9)
    m = ut.observe(pts, (0.3, 0.1, -2.0), rpy)
    with pytest.raises(ValueError, match=r"features_px \(N = 3\): .*collinear"):
        ut.measure(m.px, rpy, 2.0)


def test_collinearity_tol_param():
    tri = np.array([[0.0, 0.0], [10.0, 0.0], [5.0, 0.5]])  # thin but not collinear
    ut.measure_virtual(tri, 2.0, 0.0)
    strict = ut.MetrologyParams(collinearity_tol=0.1)
    with pytest.raises(ValueError, match=r"collinear"):
        ut.measure_virtual(tri, 2.0, 0.0, params=strict)
    with pytest.raises(ValueError, match=r"params\.collinearity_tol must be finite and >= 0"):
        ut.MetrologyParams(collinearity_tol=-1.0)

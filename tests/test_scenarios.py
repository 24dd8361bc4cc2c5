"""Scenarios and presets: the paper's parameters (docs/model.md §7), tracking runs, determinism,
multi-rate timing and input validation."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import uavtrack as ut
from uavtrack import analysis, presets
from uavtrack.simulation import ARRAY_FIELDS

G = 9.81
EXACT = {"mass_kg": 2.1, "inertia_kgm2": (0.0081, 0.0081, 0.0142), "disturbance": "none"}
TRACKING = {
    "track-circle": presets.track_circle,
    "track-s": presets.track_s,
    "track-line": presets.track_line,
}


# --- presets carry docs/model.md §7 / Table 1 -----------------------------------------------------------


def test_hover_preset_is_table1():
    sc = presets.hover()
    assert (sc.k_P, sc.k_D, sc.k_eps, sc.epsilon) == pytest.approx((1.0, 1.44, 0.3, 0.1))
    assert pytest.approx((1.2, 1.2, 1.3)) == sc.K_P
    assert pytest.approx((1.5, 1.5, 1.6)) == sc.K_D
    assert sc.K_eps_N == pytest.approx(tuple(2.1 * k for k in (0.3, 0.3, 0.5)))  # counted once (9.4)
    assert (sc.k_P_att, sc.k_D_att, sc.k_eps_att, sc.epsilon_att) == pytest.approx((8, 4, 1, 0.3))
    assert sc.K_P_att == pytest.approx((10, 10, 10))
    assert sc.K_D_att == pytest.approx((5, 5, 5))
    assert sc.K_eps_att_Nm == pytest.approx(tuple(1.0 * j for j in sc.nominal_inertia_kgm2))
    assert sc.nominal_inertia_kgm2 == pytest.approx((0.0081, 0.0081, 0.0142))
    assert sc.inertia_kgm2 == pytest.approx((0.0096, 0.0098, 0.016))
    assert sc.initial_position == pytest.approx((1.0, 0.8, -4.0))
    assert sc.initial_attitude == pytest.approx((0.0, 0.0, 0.2))
    assert sc.yaw_setpoint_rad == pytest.approx(0.2)
    assert (sc.focal_px, sc.width_px, sc.height_px, sc.u0_px, sc.n0_px) == (213, 160, 120, 80, 60)
    assert (sc.r_opt_px, sc.sigma) == (40, 1)
    assert not sc.enforce_fov
    assert sc.disturbance == "paper"
    assert sc.pixel_std_px == sc.flow_std_px_s == sc.gyro_std_rad_s == 0
    assert sorted(map(tuple, sc.target_points)) == sorted(
        [(0.2, 0.25, 0.0), (-0.2, 0.25, 0.0), (-0.2, -0.25, 0.0), (0.2, -0.25, 0.0)]
    )


@pytest.mark.parametrize("name", list(TRACKING))
def test_tracking_presets_are_scenario2(name):
    sc = presets.get(name)
    assert sc.initial_position == pytest.approx((1.0, 1.5, -3.0))
    assert sc.duration_s == pytest.approx(40.0)
    # docs/model.md §3 noise: variances 0.5 px^2, 0.5 (px/s)^2, 1e-4 (rad/s)^2
    assert sc.pixel_std_px**2 == pytest.approx(0.5)
    assert sc.flow_std_px_s**2 == pytest.approx(0.5)
    assert sc.gyro_std_rad_s**2 == pytest.approx(1e-4)
    assert sc.mass_kg == pytest.approx(2.245)
    assert sc.disturbance == "paper"


def test_every_preset_builds_and_accepts_overrides():
    for name in presets.PRESETS:
        sc = presets.get(name, controller="pd", seed=3)
        assert isinstance(sc, ut.Scenario)
        assert sc.controller == "pd"
        assert sc.seed == 3
    with pytest.raises(ValueError, match="track-circle"):
        presets.get("no-such-preset")


def test_scenario_is_frozen_and_replace_validates():
    sc = ut.Scenario()
    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.mass_kg = 3.0  # type: ignore[misc]
    assert sc.replace(mass_kg=3.0).mass_kg == 3.0
    assert sc.mass_kg == 2.245
    with pytest.raises(TypeError, match="not_a_field"):
        sc.replace(not_a_field=1)


# --- target motion (docs/model.md §7, Scenario 2) ------------------------------------------------------


def test_target_paths_follow_spec():
    for name, factory in TRACKING.items():
        result = ut.simulate(
            factory(duration_s=30.0, **EXACT, pixel_std_px=0.0, flow_std_px_s=0.0, gyro_std_rad_s=0.0)
        )
        assert result.ok, (name, result.message)
        t = result.t
        if name == "track-circle":
            xy = np.column_stack([2 * np.sin(0.2 * t), 2 * (1 - np.cos(0.2 * t))])
        elif name == "track-s":
            xy = np.column_stack([0.4 * t, 1.5 * np.sin(0.2 * t)])
        else:
            xy = np.column_stack([0.4 * np.minimum(t, 20.0), 0.4 * np.maximum(t - 20.0, 0.0)])
        np.testing.assert_allclose(result.target_position[:, :2], xy, atol=1e-9, err_msg=name)
        np.testing.assert_allclose(result.target_position[:, 2], 0.0, atol=1e-12)
        # the recorded velocity is the derivative of the recorded position
        dt = t[1] - t[0]
        fd = (result.target_position[2:] - result.target_position[:-2]) / (2 * dt)
        smooth = np.abs(t[1:-1] - 20.0) > 0.02  # the line path turns at t = 20 s
        np.testing.assert_allclose(fd[smooth], result.target_velocity[1:-1][smooth], atol=2e-4)
        if name in ("track-circle", "track-line"):
            speed = np.linalg.norm(result.target_velocity[:, :2], axis=1)
            np.testing.assert_allclose(speed, 0.4, atol=1e-12)


# --- 6. tracking with the paper's noise, disturbance and mass error --------------------------


@pytest.fixture(scope="module")
def tracking_runs():
    runs = {}
    for name, factory in TRACKING.items():
        for controller in ("gs-pd", "pd"):
            result = ut.simulate(factory(controller=controller))
            runs[name, controller] = result
    return runs


@pytest.mark.parametrize("name", list(TRACKING))
@pytest.mark.parametrize("controller", ["gs-pd", "pd"])
def test_tracking_error_bounded(tracking_runs, name, controller):
    result = tracking_runs[name, controller]
    assert result.status == "ok", result.message
    horizontal = np.linalg.norm(result.position[:, :2] - result.target_position[:, :2], axis=1)
    after = result.t >= 10.0
    # The line path's 90 deg turn at t = 20 s is a 0.57 m/s step in target velocity.
    bound = 0.6 if name == "track-line" else 0.3
    assert horizontal[after].max() < bound
    # The height stays near z_d (PD's mass-mismatch offset is about -0.52 m).
    assert np.abs(result.height_error[after]).max() < 0.7
    assert np.all(-result.position[:, 2] > 0.5)


@pytest.mark.parametrize("name", list(TRACKING))
def test_gs_pd_tracks_better_than_pd(tracking_runs, name):
    gs, pd = tracking_runs[name, "gs-pd"], tracking_runs[name, "pd"]
    assert analysis.tracking_rms(gs) < analysis.tracking_rms(pd)
    assert analysis.tracking_rms(gs, 10.0) < analysis.tracking_rms(pd, 10.0)

    def horizontal_rms(r):
        w = r.t >= 10.0
        return np.sqrt(np.mean(np.sum(r.rel_position_true[w, :2] ** 2, axis=1)))

    assert horizontal_rms(gs) < horizontal_rms(pd)


# --- 7. determinism ---------------------------------------------------------------------------


def assert_identical(a, b):
    for field in ARRAY_FIELDS:
        x, y = getattr(a, field), getattr(b, field)
        assert x.dtype == y.dtype, field
        assert x.shape == y.shape, field
        assert np.array_equal(x, y, equal_nan=True), field
    assert a.status == b.status
    assert a.desired_height == b.desired_height


def test_same_seed_is_bit_identical():
    sc = presets.track_circle(seed=7, duration_s=20.0)
    assert_identical(ut.simulate(sc), ut.simulate(sc))
    gs = presets.hover(controller="gs-pd", duration_s=20.0, **presets.PAPER_NOISE, seed=11)
    assert_identical(ut.simulate(gs), ut.simulate(gs))


def test_different_seed_changes_noisy_runs():
    a = ut.simulate(presets.track_circle(seed=1, duration_s=20.0))
    b = ut.simulate(presets.track_circle(seed=2, duration_s=20.0))
    assert not np.array_equal(a.features_px, b.features_px)
    assert not np.array_equal(a.position, b.position)
    assert not np.array_equal(a.rel_velocity_est, b.rel_velocity_est)
    # the truth of the first sample does not depend on the noise
    np.testing.assert_array_equal(a.position[0], b.position[0])


def test_noise_free_runs_do_not_depend_on_seed():
    sc = presets.hover(duration_s=20.0)
    assert sc.pixel_std_px == 0
    assert_identical(ut.simulate(sc.replace(seed=0)), ut.simulate(sc.replace(seed=12345)))


def test_each_noise_source_is_seeded():
    base = presets.hover(duration_s=5.0)
    for field, value in [
        ("pixel_std_px", 0.7),
        ("flow_std_px_s", 0.7),
        ("gyro_std_rad_s", 0.01),
        ("attitude_std_rad", 0.002),
        ("altimeter_std_m", 0.01),
    ]:
        sc = base.replace(**{field: value})
        a, b, c = ut.simulate(sc), ut.simulate(sc), ut.simulate(sc.replace(seed=99))
        assert_identical(a, b)
        assert not np.array_equal(a.position, c.position), field


# --- 10. multi-rate ------------------------------------------------------------------------


@pytest.mark.parametrize("camera_rate", [50.0, 100.0, 200.0, 500.0])
@pytest.mark.parametrize("controller", ["gs-pd", "pd"])
def test_camera_rate_exact_model_converges(camera_rate, controller):
    result = ut.simulate(
        presets.hover(controller=controller, camera_rate_hz=camera_rate, duration_s=40.0, **EXACT)
    )
    assert result.ok
    assert np.linalg.norm(result.rel_position_true[-1, :2]) < 1e-3
    assert abs(result.height_error[-1]) < 1e-3


def test_commands_are_held_between_camera_frames():
    # Position loop at 50 Hz, recorded at 1 kHz: u1 and Phi_d change only every 20 ms.
    result = ut.simulate(presets.hover(camera_rate_hz=50.0, record_rate_hz=1000.0, duration_s=2.0))
    assert result.ok
    changes = (
        np.flatnonzero(
            np.any(np.diff(result.attitude_cmd, axis=0) != 0, axis=1) | (np.diff(result.thrust) != 0)
        )
        + 1
    )
    assert len(changes) > 50
    assert np.all(changes % 20 == 0)
    # the attitude loop runs at 1 kHz: the torque changes every step
    assert np.mean(np.any(np.diff(result.torque, axis=0) != 0, axis=1)) > 0.9


@pytest.mark.parametrize(
    ("duration", "rate"), [(3.0, 1.0), (3.0, 10.0), (2.5, 100.0), (1.0, 1000.0), (4.0, 250.0)]
)
def test_record_rate_sets_sample_count(duration, rate):
    result = ut.simulate(presets.hover(duration_s=duration, record_rate_hz=rate))
    T = round(duration * rate) + 1
    assert len(result.t) == T
    np.testing.assert_allclose(result.t, np.arange(T) / rate, atol=1e-9)
    for field in ARRAY_FIELDS:
        assert getattr(result, field).shape[0] == T, field
    assert result.features_px.shape == (T, 4, 2)
    assert result.duration == pytest.approx(duration)


@pytest.mark.parametrize("field", ["camera_rate_hz", "record_rate_hz", "attitude_rate_hz"])
@pytest.mark.parametrize("value", [300.0, 2000.0, 0.0, -100.0, math.nan])
def test_rates_must_divide_plant_rate(field, value):
    with pytest.raises(ValueError, match=field):
        presets.hover(**{field: value})


def test_other_plant_rates():
    # A 2 kHz plant with the camera at 100 Hz converges the same way.
    result = ut.simulate(
        presets.hover(plant_rate_hz=2000.0, attitude_rate_hz=2000.0, duration_s=30.0, **EXACT)
    )
    assert result.ok
    assert np.linalg.norm(result.rel_position_true[-1]) < 1e-3


# --- 8. invalid input ---------------------------------------------------------------------


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("mass_kg", -1.0),
        ("mass_kg", 0.0),
        ("mass_kg", math.nan),
        ("mass_kg", math.inf),
        ("nominal_mass_kg", -2.1),
        ("duration_s", 0.0),
        ("duration_s", math.inf),
        ("plant_rate_hz", 0.0),
        ("plant_rate_hz", -1000.0),
        ("camera_rate_hz", 300.0),
        ("sigma", 1.5),
        ("sigma", 0.0),
        ("r_opt_px", 0.0),
        ("focal_px", math.inf),
        ("epsilon", 0.0),
        ("epsilon_att", -0.3),
        ("k_P", math.nan),
        ("K_P", (1.2, 1.2, -1.3)),
        ("K_D", (1.5, math.nan, 1.6)),
        ("K_eps_N", (0.6, 0.6, -1.0)),
        ("inertia_kgm2", (0.01, 0.0, 0.01)),
        ("nominal_inertia_kgm2", (0.01, 0.01, -0.01)),
        ("initial_position", (0.0, 0.0, math.nan)),
        ("initial_velocity", (math.inf, 0.0, 0.0)),
        ("pixel_std_px", -0.5),
        ("gyro_std_rad_s", math.nan),
        ("max_tilt_rad", 2.0),
        ("seed", -1),
        ("controller", "lqr"),
        ("robust_loops", "neither"),
        ("switching", "diagonal"),
        ("disturbance", "wind"),
        ("actuator", "jet"),
        ("height_mode", "moon"),
        ("target_path", "zigzag"),
    ],
)
def test_invalid_field_raises_naming_it(field, value):
    with pytest.raises(ValueError, match=field):
        presets.hover(**{field: value})


def test_too_few_target_points():
    with pytest.raises(ValueError, match="target_points"):
        presets.hover(target_points=((0.2, 0.25, 0.0), (-0.2, 0.25, 0.0)))
    with pytest.raises(ValueError, match="target_points"):
        presets.hover(target_points=((0.2, 0.25, 0.0), (-0.2, 0.25), (0.0, 0.0, 0.0)))
    with pytest.raises(ValueError, match="target_points"):
        presets.hover(target_points=((0.2, 0.25, 0.0), (-0.2, 0.25, 0.0), (0.0, 0.0, -1.0)))


def test_collinear_target_is_never_tracked_and_ends_with_status():
    # A collinear target gives no observation circle: the supervisor never tracks it, searches
    # (levels and climbs) instead, and the run ends with a readable status and finite commands.
    result = ut.simulate(presets.hover(target_points=((0, 0, 0), (0.2, 0, 0), (0.4, 0, 0)), duration_s=2.0))
    assert result.status == "target_lost"
    assert "collinear" in result.message
    assert (result.tracking_mode == 2).all()
    assert not result.nan_in_commands


def test_rotor_parameters_validated_for_rotor_actuator():
    for field, value in [
        ("rotor_thrust_coeff", -1.0),
        ("rotor_max_speed_rad_s", 0.0),
        ("rotor_time_constant_s", -0.01),
        ("rotor_arm_length_m", 0.0),
    ]:
        with pytest.raises(ValueError, match=field):
            presets.hover(actuator="rotors", **{field: value})


def test_wrong_types_raise():
    with pytest.raises(TypeError, match="unknown Scenario field"):
        presets.hover().replace(mass=2.0)
    with pytest.raises(TypeError, match="initial_position"):
        presets.hover(initial_position=3.0)
    with pytest.raises(ValueError, match="initial_position"):
        presets.hover(initial_position=(1.0, 2.0))
    with pytest.raises(TypeError, match="enforce_fov"):
        presets.hover(enforce_fov=1)
    with pytest.raises(TypeError, match="mass_kg"):
        presets.hover(mass_kg="heavy")
    with pytest.raises(TypeError, match="scenario"):
        ut.simulate(presets.hover().to_config())  # type: ignore[arg-type]


def test_invalid_field_error_message_names_the_python_key():
    # The message should start with the Scenario field name, as for every other field.
    with pytest.raises(ValueError, match=r"^inertia_kgm2"):
        presets.hover(inertia_kgm2=(0.01, 0.0, 0.01))

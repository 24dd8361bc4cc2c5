"""The steppable Simulator, the one-definition schemas, and the hostile-input fixes of the core."""

from __future__ import annotations

import _thread
import threading
import time

import numpy as np
import pytest

import uavtrack as ut
from uavtrack import presets


def _run_frame_by_frame(scenario, stream=0):
    sim = ut.Simulator(scenario, stream=stream)
    frames = 0
    while sim.advance():
        f = sim.sensor_frame()
        sim.submit(f["features_px"], f["flow_px"], f["rpy"], f["body_rates"], f["height"])
        frames += 1
    return sim.result(), frames


@pytest.mark.parametrize(
    "scenario",
    [
        presets.hover(duration_s=5),
        presets.track_circle(duration_s=5),  # the paper's noise
        presets.escape(duration_s=8),  # field of view, target loss and reacquisition
        presets.hover(duration_s=3, camera_latency_s=0.023, pixel_std_px=0.7, seed=5),
    ],
    ids=["hover", "circle-noise", "escape", "latency"],
)
def test_frame_by_frame_from_python_reproduces_simulate_bit_for_bit(scenario):
    whole = ut.simulate(scenario)
    stepped, frames = _run_frame_by_frame(scenario)
    assert frames == round(scenario.duration_s * scenario.camera_rate_hz) + 1
    for name in ut.simulation.ARRAY_FIELDS:
        np.testing.assert_array_equal(getattr(stepped, name), getattr(whole, name), err_msg=name)
    assert stepped.events == whole.events
    assert stepped.status == whole.status


def test_frames_from_outside_drive_the_controller():
    # A sensor model written in Python: the exact projection of the true state, no noise.
    scenario = presets.hover(duration_s=10)
    sim = ut.Simulator(scenario)
    points = np.asarray(scenario.target_points)
    while sim.advance():
        x = sim.state
        m = ut.observe(
            points + sim.target["offset"],
            x["position"],
            x["attitude"],
            velocity=x["velocity"],
            body_rates=x["body_rates"],
        )
        sim.submit(m.px, m.px_rate, x["attitude"], x["body_rates"], -x["position"][2])
    r = sim.result()
    assert r.status == "ok"
    # the exact-measurement loop converges above the target at the desired height (noise-free)
    assert abs(r.height_error[-1] - (-0.25)) < 0.1
    assert np.hypot(*r.rel_position_true[-1, :2]) < 0.1


def test_simulator_refuses_calls_out_of_order():
    sim = ut.Simulator(presets.hover(duration_s=0.05))
    with pytest.raises(ValueError, match=r"no camera frame is awaited"):
        sim.submit_sensor_frame()
    assert sim.advance()
    with pytest.raises(ValueError, match=r"features_px must have shape \(4, 2\)"):
        sim.submit(np.zeros((3, 2)), np.zeros((3, 2)), np.zeros(3), np.zeros(3), 2.0)
    with pytest.raises(ValueError, match="not finished"):
        sim.result()
    with pytest.raises(ValueError, match=r"advance\(\): the frame at t = 0 s is still awaited"):
        sim.advance()  # a loop that never submits fails at once instead of spinning
    sim.skip_frame()
    while sim.advance():
        sim.skip_frame()
    r = sim.result()
    assert r.frame_dropped[1:].all()
    with pytest.raises(ValueError, match="already taken"):
        sim.result()


def test_python_defaults_are_the_cores_and_the_papers():
    # The Scenario's defaults come from the C++ schema; check them against the paper's Table 1
    # and Scenario 1 (docs/model.md §7), an independent statement of what they must be.
    s = ut.Scenario()
    for key, info in ut.FIELDS.items():
        if key not in ("robust_position", "robust_attitude"):
            assert getattr(s, key) == info.default, key
    paper = {
        "k_P": 1.0,
        "k_D": 1.44,
        "k_eps": 0.3,
        "epsilon": 0.1,
        "K_P": (1.2, 1.2, 1.3),
        "K_D": (1.5, 1.5, 1.6),
        "K_eps_N": (0.63, 0.63, 1.05),
        "k_P_att": 8.0,
        "k_D_att": 4.0,
        "k_eps_att": 1.0,
        "epsilon_att": 0.3,
        "K_P_att": (10.0, 10.0, 10.0),
        "K_D_att": (5.0, 5.0, 5.0),
        "nominal_mass_kg": 2.1,
        "nominal_inertia_kgm2": (0.0081, 0.0081, 0.0142),
        "inertia_kgm2": (0.0096, 0.0098, 0.016),
        "focal_px": 213.0,
        "width_px": 160.0,
        "height_px": 120.0,
        "u0_px": 80.0,
        "n0_px": 60.0,
        "initial_position": (1.0, 0.8, -4.0),
        "initial_attitude": (0.0, 0.0, 0.2),
        "yaw_setpoint_rad": 0.2,
        "r_opt_px": 40.0,
        "sigma": 1.0,
        "mass_kg": 2.245,
    }
    assert s.target_points == ((0.2, 0.25, 0.0), (-0.2, 0.25, 0.0), (-0.2, -0.25, 0.0), (0.2, -0.25, 0.0))
    for key, value in paper.items():
        assert getattr(s, key) == pytest.approx(value, rel=1e-12), key
    config = s.to_config()
    assert config["robust_position"] and config["robust_attitude"]
    assert set(config) == set(ut.FIELDS)


def test_outputs_are_defined_once_and_can_be_selected():
    assert tuple(ut.OUTPUTS) == ut.simulation.ARRAY_FIELDS
    r = ut.simulate(presets.hover(duration_s=1), outputs=["position", "thrust"])
    assert r.position.shape == (101, 3) and r.thrust.shape == (101,)
    assert r.t.shape == (101,)  # time always
    assert r.torque is None
    full = ut.simulate(presets.hover(duration_s=1))
    np.testing.assert_array_equal(r.position, full.position)
    with pytest.raises(ValueError, match="unknown output 'speed'"):
        ut.simulate(presets.hover(duration_s=1), outputs=["speed"])


# --- hostile inputs (the issue "Nothing lost, nothing hangs, nothing silently wrong") --------


def test_altimeter_gate_follows_a_fast_descent():
    r = ut.simulate(presets.hover(duration_s=10, initial_position=(1, 0.8, -6), initial_velocity=(0, 0, 6.0)))
    assert r.status == "ok"
    assert r.height_rejected.mean() < 0.05  # was 99.9 % rejected, for good
    assert abs(r.height_error[-1] - (-0.25)) < 0.1


def test_a_flip_is_a_measurement_problem_not_a_configuration_error():
    r = ut.simulate(presets.hover(duration_s=3, initial_attitude=(3.1, 0, 0)))
    assert r.status != "invalid_argument"
    assert not r.nan_in_commands


def test_first_frame_altimeter_dropout_does_not_end_the_run():
    r = ut.simulate(presets.hover(duration_s=2, altimeter_dropout_probability=0.5, seed=1))
    assert r.status == "ok" and len(r.t) == 201


def test_streams_beyond_2_60_are_refused_not_aliased():
    with pytest.raises(ValueError, match=r"streams\[1\] must be an integer in \[0, 2\*\*60\)"):
        ut.simulate_batch([presets.hover(duration_s=0.1)] * 2, streams=[0, 2**60])


def test_memory_a_run_needs_is_checked_before_it_starts():
    with pytest.raises(
        ValueError, match=r"duration_s must be such that the recording .* record_memory_limit_mb"
    ):
        presets.hover(duration_s=5e5)
    s = presets.hover(duration_s=60)
    assert 2e6 < s.estimated_memory_bytes() < 5e6  # about 3.7 MB per simulated minute at 100 Hz


def test_a_run_shorter_than_one_camera_period_is_refused():
    with pytest.raises(ValueError, match=r"duration_s must be at least one camera period"):
        presets.hover(duration_s=1e-9)


@pytest.mark.parametrize(
    ("field", "value", "error"),
    [
        ("initial_position", {1.0, 0.8, -4.0}, TypeError),  # a set has no order
        ("initial_position", "1,2,3", TypeError),
        ("initial_position", (1, True, -3), TypeError),
        ("initial_position", np.ma.masked_array([1, 0.8, -4], mask=[0, 1, 0]), TypeError),
        ("mass_kg", True, TypeError),  # height=True was taken as 1
        ("mass_kg", "2.2", TypeError),
        ("mass_kg", 2.2 + 0j, TypeError),
        ("mass_kg", 10**400, ValueError),
        ("seed", 1.0, TypeError),
        ("gate_height_reset_frames", 2.5, TypeError),
        ("notes", object(), TypeError),  # could not be saved
        ("name", 3, TypeError),
    ],
)
def test_values_that_would_be_coerced_silently_are_refused(field, value, error):
    with pytest.raises(error, match=field):
        presets.hover(**{field: value})


def test_velocity_estimator_names_the_height_when_it_over_or_underflows():
    px = np.array([[70.0, 50.0], [90.0, 50.0], [90.0, 70.0], [70.0, 70.0]])
    for h in (1e-300, 1e300):
        with pytest.raises(ut.RankDeficientError, match=r"features are distinct, but height"):
            ut.estimate_relative_velocity_from_image(px, np.zeros((4, 2)), (0, 0, 0), (0, 0, 0), h)


def test_threads_out_of_range_named():
    with pytest.raises(ValueError, match=r"threads must be an integer in \[0, 4096\]"):
        ut._core.simulate_batch([presets.hover(duration_s=0.1).to_config()], 2**31)


def test_status_errors_carry_their_code():
    with pytest.raises(ut.StatusError) as info:
        ut.measure(np.array([[70.0, 50.0], [80.0, 50.0], [90.0, 50.0]]), (0, 0, 0), 2.0)
    assert info.value.status == "collinear_features"
    assert info.value.code == ut.STATUS_CODES["collinear_features"][0]
    assert issubclass(ut.RankDeficientError, ut.StatusError) and issubclass(ut.StatusError, ValueError)
    assert len({code for code, _ in ut.STATUS_CODES.values()}) == len(ut.STATUS_CODES)


def test_ctrl_c_stops_a_long_run_quickly():
    scenario = presets.hover(duration_s=3600, record_rate_hz=1)  # about 1.5 s of CPU
    timer = threading.Timer(0.2, _thread.interrupt_main)
    start = time.perf_counter()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        ut.simulate(scenario)
    elapsed = time.perf_counter() - start
    timer.cancel()
    assert elapsed < 0.2 + 0.3


def test_docs_scenario_table_is_generated_from_the_schema():
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "docs" / "scenario.md"
    assert path.read_text(encoding="utf-8") == ut.scenario.markdown_table(), (
        "docs/scenario.md is out of date: python -m uavtrack.scenario > docs/scenario.md"
    )


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"height": "2"}, TypeError, r"^height must be a real number, got str '2'$"),
        ({"height": True}, TypeError, r"^height must be a real number, got bool True$"),
        ({"height": 10**400}, ValueError, r"^height = 1000.* does not fit a double$"),
        ({"camera": None}, TypeError, r"^camera must be a uavtrack.Camera, got NoneType None$"),
    ],
)
def test_wrong_argument_types_give_one_line_naming_the_argument(kwargs, error, message):
    px = np.array([[70.0, 50], [90, 50], [90, 70], [70, 70]])
    args = {"rpy": (0, 0, 0), "height": 2.0, **kwargs}
    with pytest.raises(error, match=message):
        ut.measure(px, **args)


def test_target_points_far_away_are_refused():
    with pytest.raises(ValueError, match=r"target_points must be within 1e6 m of the origin"):
        presets.hover(target_points=((1e300, 0, 0), (1e300, 1, 0), (1e300, 0, 1e-9 * 0)))


def test_controller_steps_return_typed_results_like_measure():
    ctl = ut.Controller(presets.hover().to_config())
    m = ut.observe(np.asarray(ut.RECTANGLE), (0.1, 0.0, -1.8), (0.0, 0.0, 0.2))
    cmd = ctl.outer_step(m.px, m.px_rate, (0.0, 0.0, 0.2), (0.0, 0.0, 0.0), 1.8)
    assert isinstance(cmd, ut.OuterStep)
    assert cmd.thrust > 0 and cmd.attitude_cmd.shape == (3,) and cmd["thrust"] == cmd.thrust
    # the estimate is the truth (noise-free): UAV 0.1 m north of the target, at 1.8 m
    np.testing.assert_allclose(cmd.delta_xi[:2], (0.1, 0.0), atol=1e-9)
    tau = ctl.attitude_step((0.0, 0.0, 0.2), (0.0, 0.0, 0.0), cmd.attitude_cmd)
    assert isinstance(tau, ut.AttitudeStep) and tau.torque.shape == (3,)
    with pytest.raises(KeyError):
        cmd["speed"]


def test_a_steady_state_window_after_the_end_is_refused_not_all_nan():
    r = ut.simulate(presets.hover(duration_s=2))
    with pytest.raises(ValueError, match=r"before the steady-state window starts \(start_s = 100 s\)"):
        ut.steady_state(r, start_s=100)

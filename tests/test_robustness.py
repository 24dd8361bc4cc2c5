"""Long and extreme closed-loop runs through uavtrack.simulate and the presets.

* one simulated hour of the hover preset (and of the tracking presets) with the paper's noise:
  no failure, no non-finite sample, no drift;
* a yaw set-point across +-pi: the vehicle turns the short way and converges;
* recovery from a 60 degree initial tilt (exact model, no disturbance, field of view off);
* simulate() called from several Python threads at once gives bit-identical results to
  sequential calls (the core releases the GIL and keeps no shared mutable state).
"""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest

import uavtrack as ut
from uavtrack import presets
from uavtrack.simulation import ARRAY_FIELDS

PAPER_NOISE = {"pixel_std_px": 0.7071, "flow_std_px_s": 0.7071, "gyro_std_rad_s": 0.01}
HOUR_S = 3600.0


def horizontal_error(result) -> np.ndarray:
    """|UAV minus target| in the horizontal plane (m), true values."""
    return np.linalg.norm(result.rel_position_true[:, :2], axis=1)


def wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


FEATURE_FIELDS = ("features_px", "virtual_features_px", "ground_velocity_est")
ESTIMATE_FIELDS = ("centroid_px", "radius_px", "rel_position_est", "rel_velocity_est")


def assert_all_finite(result, *, always_tracking: bool = False) -> None:
    """Every recorded float array is finite, except where the documentation allows NaN:
    features where not visible, estimates (and virtual features) where the supervisor is not
    tracking. always_tracking: the target must be tracked in every sample (then no NaN at all)."""
    T = len(result.t)
    mode = getattr(result, "tracking_mode", np.zeros(T, dtype=np.uint8))
    if always_tracking:
        assert np.all(mode == 0), f"target not tracked at t = {result.t[mode != 0][:5]}"
    for name in ARRAY_FIELDS:
        a = getattr(result, name)
        if not np.issubdtype(a.dtype, np.floating):
            continue
        assert not np.isinf(a).any(), f"{name} has inf"
        if name == "ground_velocity_est" and result.scenario.ground_features == 0:
            assert np.isnan(a).all(), "a velocity over ground without ground features"
            continue
        bad = np.isnan(a).reshape(T, -1).any(axis=1)
        if not always_tracking:
            if name in FEATURE_FIELDS:
                continue
            if name in ESTIMATE_FIELDS:
                bad &= mode == 0
        assert not bad.any(), f"{name} has NaN, first at t = {result.t[bad][0]} (mode {mode[bad][0]})"


# --- one simulated hour -----------------------------------------------------------------


@pytest.fixture(scope="module")
def hover_hour():
    scenario = presets.hover(duration_s=HOUR_S, record_rate_hz=1.0, **PAPER_NOISE)
    t0 = time.perf_counter()
    result = ut.simulate(scenario)
    elapsed = time.perf_counter() - t0
    print(f"\none simulated hour of hover (3.6e6 plant steps): {elapsed:.2f} s wall")
    return result, elapsed


def test_hover_hour_completes_with_finite_records(hover_hour):
    result, elapsed = hover_hour
    assert result.status == "ok", result.message
    assert len(result.t) == 3601
    assert result.t[-1] == pytest.approx(HOUR_S)
    # the field of view is off: every feature visible and tracked all the time, no NaN at all
    assert_all_finite(result, always_tracking=True)
    assert not getattr(result, "events", [])[1:], result.events  # at most the initial acquisition
    # 3.6e6 RK4 steps in the compiled core: a few seconds (generous bound for loaded CI)
    assert elapsed < 60.0, f"one simulated hour took {elapsed:.1f} s"


def test_hover_hour_steady_error_bounded_in_last_ten_minutes(hover_hour):
    result, _ = hover_hour
    last = result.t >= HOUR_S - 600.0
    hor = horizontal_error(result)[last]
    e_h = result.height_error[last]
    assert hor.max() < 0.3, f"horizontal error up to {hor.max():.3f} m in the last 10 min"
    assert e_h.min() >= -0.5 and e_h.max() <= 0.2, f"e_h in [{e_h.min():.3f}, {e_h.max():.3f}] m"
    # the estimate the controller flies on stays close to the truth
    est_err = np.abs(result.rel_position_est[last] - result.rel_position_true[last])
    assert est_err[:, :2].max() < 0.1


def test_hover_hour_does_not_drift(hover_hour):
    """The steady state after 10 minutes equals the one after 50: no slow drift of the mean
    height error, the mean horizontal offset, or the position itself."""
    result, _ = hover_hour
    early = (result.t >= 600.0) & (result.t < 1200.0)
    late = result.t >= HOUR_S - 600.0
    hor = horizontal_error(result)
    assert abs(result.height_error[late].mean() - result.height_error[early].mean()) < 0.01
    assert abs(hor[late].mean() - hor[early].mean()) < 0.01
    drift = np.abs(result.position[late].mean(axis=0) - result.position[early].mean(axis=0))
    assert drift.max() < 0.02, f"mean position moved by {drift} m"
    # velocity stays bounded, the vehicle does not wander off
    assert np.abs(result.rel_velocity_true[late]).max() < 0.5


@pytest.mark.parametrize("preset", ["track-circle", "track-s", "track-line"])
def test_tracking_hour_bounded(preset):
    """One hour behind a moving target (the S path and the line take it 1.4 km away)."""
    result = ut.simulate(presets.get(preset, duration_s=HOUR_S, record_rate_hz=1.0, **PAPER_NOISE))
    assert result.status == "ok", result.message
    assert_all_finite(result)
    last = result.t >= HOUR_S - 600.0
    early = (result.t >= 600.0) & (result.t < 1200.0)
    hor = horizontal_error(result)
    assert hor[last].max() < 0.3
    assert result.height_error[last].min() >= -0.5 and result.height_error[last].max() <= 0.2
    assert abs(result.height_error[last].mean() - result.height_error[early].mean()) < 0.01
    assert abs(hor[last].mean() - hor[early].mean()) < 0.01


# --- yaw across +-pi --------------------------------------------------------------------

YAW_CASES = [(-3.1, 3.1), (3.1, -3.1), (-math.pi, math.pi), (math.pi, -3.0), (-3.05, 3.1)]


@pytest.mark.parametrize(("initial_yaw", "setpoint"), YAW_CASES)
@pytest.mark.parametrize("model", ["exact", "paper"])
def test_yaw_setpoint_across_pi_turns_the_short_way(initial_yaw, setpoint, model):
    """Initial yaw and set-point on opposite sides of +-pi: the yaw error is wrapped, so the
    vehicle turns through +-pi by the short way (|wrap(setpoint - initial)| < 0.3 rad) instead of
    swinging ~2 pi round, and converges to the set-point."""
    extra = presets.EXACT_MODEL if model == "exact" else PAPER_NOISE
    scenario = presets.hover(
        duration_s=20.0, initial_attitude=(0.0, 0.0, initial_yaw), yaw_setpoint_rad=setpoint, **extra
    )
    result = ut.simulate(scenario)
    assert result.status == "ok", result.message
    assert_all_finite(result)
    short_way = float(wrap(setpoint - initial_yaw))
    assert abs(short_way) < 0.3
    yaw = np.unwrap(result.attitude[:, 2])
    change = yaw - yaw[0]
    assert np.abs(change).max() < 0.2, f"yaw swung by {np.abs(change).max():.3f} rad"
    # it went the short way: the final change has the sign and size of the wrapped error
    assert change[-1] == pytest.approx(short_way, abs=0.03)
    # the recorded attitude stays wrapped to (-pi, pi]
    assert np.all(np.abs(result.attitude[:, 2]) <= math.pi + 1e-12)
    err = np.abs(wrap(result.attitude[:, 2] - setpoint))[result.t >= 10.0]
    tol = 1e-3 if model == "exact" else 0.03  # the paper's torque disturbance rocks the yaw
    assert err.max() < tol, f"yaw error {err.max():.4f} rad after 10 s"
    assert np.all(result.attitude_cmd[:, 2] == setpoint)
    # the horizontal loop is not upset by the virtual frame turning through +-pi
    assert horizontal_error(result)[result.t >= 15.0].max() < 0.15


# --- recovery from a 60 degree tilt -----------------------------------------------------

TILT = 1.047  # 60 degrees


@pytest.mark.parametrize(
    "attitude",
    [
        (TILT, 0.0, 0.2),
        (0.0, TILT, 0.2),
        (-TILT, 0.0, 0.2),
        (0.0, -TILT, 0.2),
        (TILT, TILT, 0.2),
        (-TILT, -TILT, 0.2),
    ],
    ids=["roll+60", "pitch+60", "roll-60", "pitch-60", "roll+60,pitch+60", "roll-60,pitch-60"],
)
def test_recovers_from_60_degree_initial_tilt(attitude):
    """Exact model, no disturbance, field of view off: back above the target at the desired
    height within 1 cm after 30 s. (Roll and pitch both 60 degrees is a 75.5 degree tilt of the
    thrust axis: cos(tilt) = cos(roll) cos(pitch) = 0.25.)"""
    scenario = presets.hover(
        duration_s=40.0, initial_attitude=attitude, enforce_fov=False, **presets.EXACT_MODEL
    )
    assert scenario.disturbance == "none"
    result = ut.simulate(scenario)
    assert result.status == "ok", f"{result.status}: {result.message}"
    assert_all_finite(result)
    late = result.t >= 30.0
    assert horizontal_error(result)[late].max() < 0.01
    assert np.abs(result.height_error[late]).max() < 0.01


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_recovers_from_60_degree_tilt_about_a_diagonal(sign):
    """A 60 degree tilt of the thrust axis about the body diagonal (roll = pitch = 45 deg:
    cos(roll) cos(pitch) = 0.5), the combined-axes counterpart of the single-axis cases."""
    a = sign * math.acos(math.sqrt(0.5))
    scenario = presets.hover(duration_s=40.0, initial_attitude=(a, a, 0.2), **presets.EXACT_MODEL)
    result = ut.simulate(scenario)
    assert result.status == "ok", result.message
    late = result.t >= 30.0
    assert horizontal_error(result)[late].max() < 0.01
    assert np.abs(result.height_error[late]).max() < 0.01


# --- concurrency ------------------------------------------------------------------------


def noisy_scenarios():
    return [
        presets.track_circle(duration_s=8.0, seed=11),
        presets.track_s(duration_s=8.0, seed=12, actuator="rotors"),
        presets.hover(duration_s=8.0, seed=13, **PAPER_NOISE, attitude_std_rad=0.002, altimeter_std_m=0.01),
        presets.track_line(duration_s=8.0, seed=14, switching="axis"),
        presets.hover(
            duration_s=8.0, seed=15, **PAPER_NOISE, enforce_fov=True, initial_position=(0.2, 0.1, -2.0)
        ),
    ]


def assert_bit_identical(a, b, label):
    assert a.status == b.status and a.message == b.message, label
    assert a.desired_height == b.desired_height, label
    for name in ARRAY_FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and x.shape == y.shape, f"{label}: {name}"
        assert x.tobytes() == y.tobytes(), f"{label}: {name} differs"


def test_concurrent_simulate_from_python_threads_is_bit_identical():
    scenarios = noisy_scenarios()
    sequential = [ut.simulate(s) for s in scenarios]
    for s, r in zip(scenarios, sequential):
        assert r.status == "ok", (s.name, r.message)
    # each of 4 threads runs every scenario once, in a different order, all starting together
    n_threads = 4
    barrier = threading.Barrier(n_threads)
    results: dict[tuple[int, int], ut.SimulationResult] = {}
    errors: list[BaseException] = []
    lock = threading.Lock()

    def worker(tid: int) -> None:
        try:
            barrier.wait(timeout=30)
            for j in range(len(scenarios)):
                k = (tid + j) % len(scenarios)
                r = ut.simulate(scenarios[k])
                with lock:
                    results[(tid, k)] = r
        except BaseException as exc:  # re-raised in the main thread
            with lock:
                errors.append(exc)

    threads = [threading.Thread(target=worker, args=(i,)) for i in range(n_threads)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=300)
        assert not t.is_alive(), "a simulate() thread hung"
    assert not errors, errors
    assert len(results) == n_threads * len(scenarios)
    for (tid, k), r in sorted(results.items()):
        assert_bit_identical(r, sequential[k], f"thread {tid}, scenario {scenarios[k].name}")

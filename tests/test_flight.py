"""The flight-stack interface (uavtrack.flight), against independent computations.

- attitude_setpoint: the quaternion against a product of elementary quaternions built here
  (and against the rotation matrix of conftest's reference), the thrust against its formula;
- landing_target: PX4's target position and ArduPilot's line of sight against the camera
  geometry (conftest), as the autopilots read them;
- ImuBuffer: interpolation against analytic motion at constant body rate, yaw across +-pi;
- SupervisedController: NaN features are gated (not errors), loss -> hold -> search;
- RangeBuffer, ClockOffset, decode_mode; the vehicle double against free fall with thrust.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import uavtrack as ut
from uavtrack import flight, presets

G = 9.81


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product (w, x, y, z)."""
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


def axis_quat(axis: int, angle: float) -> np.ndarray:
    q = np.zeros(4)
    q[0] = math.cos(angle / 2)
    q[1 + axis] = math.sin(angle / 2)
    return q


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def reference_quaternion(rpy) -> np.ndarray:
    """q_z(yaw) q_y(pitch) q_x(roll), on the w >= 0 hemisphere."""
    q = quat_mul(quat_mul(axis_quat(2, rpy[2]), axis_quat(1, rpy[1])), axis_quat(0, rpy[0]))
    return q if q[0] >= 0 else -q


def random_attitudes(rng: np.random.Generator, n: int) -> np.ndarray:
    rpy = np.column_stack(
        [rng.uniform(-1.0, 1.0, n), rng.uniform(-1.4, 1.4, n), rng.uniform(-np.pi, np.pi, n)]
    )
    rpy[::7, 2] = np.pi - 1e-9  # yaw just either side of +-pi
    rpy[3::7, 2] = -np.pi + 1e-9
    return rpy


# --- attitude set-point --------------------------------------------------------------------


def test_quaternion_matches_independent_quaternion_maths(ref, rng):
    for rpy in random_attitudes(rng, 300):
        q, _ = ut.attitude_setpoint(rpy, 20.0)
        assert q.shape == (4,) and q.dtype == np.float64
        np.testing.assert_allclose(q, reference_quaternion(rpy), atol=1e-14)
        np.testing.assert_allclose(quat_to_matrix(q), ref.euler_to_r(rpy), atol=1e-14)
        back = ut.euler_from_quaternion(q)
        np.testing.assert_allclose(back[:2], rpy[:2], atol=1e-12)
        assert abs(math.remainder(back[2] - rpy[2], 2 * math.pi)) < 1e-12


def test_yaw_across_pi_gives_neighbouring_quaternions():
    # +pi - e and -pi + e are 2e apart as rotations: their quaternions (w >= 0) are +-close.
    qa, _ = ut.attitude_setpoint([0.1, 0.2, np.pi - 1e-6], 10.0)
    qb, _ = ut.attitude_setpoint([0.1, 0.2, -np.pi + 1e-6], 10.0)
    assert min(np.linalg.norm(qa - qb), np.linalg.norm(qa + qb)) < 2e-6


@pytest.mark.parametrize(
    ("thrust_N", "mass", "hover", "expected"),
    [
        (2.1 * G, 2.1, 0.5, 0.5),  # hover of the nominal mass -> the hover throttle
        (1.5 * 2.1 * G, 2.1, 0.5, 0.75),
        (2.245 * G, 2.1, 0.42, 2.245 / 2.1 * 0.42),
        (5 * 2.1 * G, 2.1, 0.5, 1.0),  # clamped
        (0.0, 2.1, 0.5, 0.0),
    ],
)
def test_thrust_is_normalised_by_the_hover_throttle(thrust_N, mass, hover, expected):
    _, thrust = ut.attitude_setpoint([0, 0, 0], thrust_N, nominal_mass_kg=mass, hover_throttle=hover)
    assert thrust == pytest.approx(expected, abs=1e-15)
    if expected < 1:
        assert ut.thrust_from_normalized(thrust, mass, hover) == pytest.approx(thrust_N, rel=1e-14)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"attitude_rad": [0, np.nan, 0], "thrust_N": 20}, r"attitude_rad = \(0, nan, 0\) is not finite"),
        ({"attitude_rad": [0, 0], "thrust_N": 20}, r"attitude_rad must have shape \(3,\), got \(2,\)"),
        ({"attitude_rad": [0, 0, 0], "thrust_N": -1.0}, r"thrust_N must be finite and >= 0, got -1"),
        ({"attitude_rad": [0, 0, 0], "thrust_N": np.inf}, r"thrust_N must be finite and >= 0, got inf"),
        (
            {"attitude_rad": [0, 0, 0], "thrust_N": 20, "hover_throttle": 1.5},
            r"hover_throttle must be in \(0, 1\], got 1.5",
        ),
        (
            {"attitude_rad": [0, 0, 0], "thrust_N": 20, "nominal_mass_kg": 0},
            r"nominal_mass_kg must be finite and > 0, got 0",
        ),
    ],
)
def test_bad_setpoint_input_names_the_argument(kwargs, message):
    with pytest.raises(ValueError, match=message):
        ut.attitude_setpoint(**kwargs)


def test_euler_from_quaternion_rejects_a_zero_quaternion():
    with pytest.raises(ValueError, match="q_wxyz"):
        ut.euler_from_quaternion([0, 0, 0, 0])
    np.testing.assert_allclose(
        ut.euler_from_quaternion(3 * reference_quaternion([0.1, -0.2, 3.0])), [0.1, -0.2, 3.0]
    )


# --- landing target -------------------------------------------------------------------------


def scene(rng):
    xi = np.array([rng.uniform(-3, 3), rng.uniform(-3, 3), -rng.uniform(1, 8)])
    rpy = np.array([rng.uniform(-0.4, 0.4), rng.uniform(-0.4, 0.4), rng.uniform(-np.pi, np.pi)])
    target = np.array([xi[0] + rng.uniform(-1, 1), xi[1] + rng.uniform(-1, 1), 0.0])
    return xi, rpy, target


def test_px4_landing_target_is_the_target_position_in_local_ned(ref, rng):
    for _ in range(100):
        xi, rpy, target = scene(rng)
        rho_V = ref.rz(rpy[2]).T @ (target - xi)  # the target in V, as the metrology measures it
        lt = ut.landing_target(rho_V, rpy, "px4", xi)
        assert lt.frame == flight.MAV_FRAME_LOCAL_NED and lt.position_valid
        np.testing.assert_allclose(lt.position, target, atol=1e-12)
        assert lt.distance == pytest.approx(np.linalg.norm(target - xi), rel=1e-13)


def test_ardupilot_landing_target_gives_the_body_line_of_sight(ref, rng):
    for _ in range(100):
        xi, rpy, target = scene(rng)
        rho_V = ref.rz(rpy[2]).T @ (target - xi)
        lt = ut.landing_target(rho_V, rpy, "ardupilot")
        assert lt.frame == flight.MAV_FRAME_BODY_FRD and not lt.position_valid
        # AC_PrecLand_MAVLink: unit vector (-tan(angle_y), tan(angle_x), 1) / norm, body FRD.
        los = np.array([-math.tan(lt.angle_y), math.tan(lt.angle_x), 1.0])
        c_p = ref.camera_points(target, xi, ref.euler_to_r(rpy))[0]
        np.testing.assert_allclose(los / np.linalg.norm(los), c_p / np.linalg.norm(c_p), atol=1e-12)
        assert lt.distance == pytest.approx(np.linalg.norm(c_p), rel=1e-13)


def test_landing_target_bad_input():
    with pytest.raises(ValueError, match="autopilot must be 'px4' or 'ardupilot', got 'apm'"):
        ut.landing_target([0, 0, 2], [0, 0, 0], "apm")
    with pytest.raises(ValueError, match=r"rho_V\[2\]"):
        ut.landing_target([0, 0, -1], [0, 0, 0])


# --- timestamps -----------------------------------------------------------------------------


def test_imu_pairing_is_exact_for_constant_body_rates_across_the_yaw_wrap(ref, rng):
    R0 = ref.euler_to_r([0.1, -0.15, np.pi - 0.1])
    omega = np.array([0.4, -0.3, 2.5])
    buf = ut.ImuBuffer()
    for k in range(31):
        t = 0.01 * k
        assert buf.push(t, ref.r_to_euler(ref.attitude_at(R0, omega, t)), omega + 0.5 * t) == "ok"
    wrapped = False
    t = 0.0
    while t < 0.3:
        p = buf.pair(t, t + 0.02)
        assert p.status == "interpolated" and p.ok
        np.testing.assert_allclose(ref.euler_to_r(p.rpy), ref.attitude_at(R0, omega, t), atol=1e-12)
        np.testing.assert_allclose(p.body_rates, omega + 0.5 * t, atol=1e-12)
        assert p.latency == pytest.approx(0.02) and p.offset == 0
        wrapped = wrapped or p.rpy[2] < 0
        t += rng.uniform(0.001, 0.013)
    assert wrapped


def test_imu_pairing_statuses():
    buf = ut.ImuBuffer(max_gap_s=0.05, max_offset_s=0.004, max_latency_s=0.5)
    assert buf.pair(1.0).status == "no_samples"
    for k in range(5):
        buf.push(1.0 + 0.01 * k, [0, 0, 0.1 * k], [0, 0, 10])
    assert buf.peek(1.043).status == "nearest" and buf.peek(1.043).offset == pytest.approx(-0.003)
    assert buf.pair(1.06).status == "too_new"
    assert buf.pair(0.9).status == "too_old"
    assert buf.pair(1.02, arrival_t=1.6).status == "too_old"  # arrived 0.58 s late
    assert buf.pair(1.02, arrival_t=1.0).status == "invalid_argument"  # arrived before exposure
    assert buf.pair(1.02, arrival_t=1.03).status == "interpolated"
    assert buf.pair(1.01).status == "out_of_order"
    assert buf.push(1.03, [0, 0, 0], [0, 0, 0]) == "out_of_order"
    assert len(buf) == 5 and ut.ImuBuffer.capacity == 256
    with pytest.raises(ValueError, match="rpy = "):
        buf.push(1.5, [0, np.nan, 0], [0, 0, 0])
    with pytest.raises(ValueError, match="max_gap_s must be finite and > 0, got 0"):
        ut.ImuBuffer(max_gap_s=0)


def test_range_buffer_turns_slant_range_into_height():
    rb = flight.RangeBuffer(max_offset_s=0.02)
    rpy = (0.2, -0.3, 1.0)
    h = 2.5
    rb.push(1.00, h / (math.cos(0.2) * math.cos(-0.3)))
    assert rb.height_at(1.01, rpy) == pytest.approx(h, rel=1e-14)
    assert math.isnan(rb.height_at(1.05, rpy))
    assert not rb.push(0.99, 1.0)


def test_clock_offset_takes_the_least_delayed_message():
    c = flight.ClockOffset()
    for t_vehicle, delay in [(1.0, 0.004), (1.01, 0.001), (1.02, 0.009)]:
        c.update(t_vehicle, 100.0 + t_vehicle + delay)
    assert c.offset == pytest.approx(100.001)
    assert c.to_vehicle(101.5) == pytest.approx(1.499)


def test_decode_mode():
    armed = flight.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | flight.MAV_MODE_FLAG_SAFETY_ARMED
    assert flight.decode_mode(12, armed, flight.px4_custom_mode(6)) == ("OFFBOARD", True, True)
    assert flight.decode_mode(12, armed, flight.px4_custom_mode(3)) == ("POSCTL", True, False)
    assert flight.decode_mode(12, 1, flight.px4_custom_mode(6)) == ("OFFBOARD", False, False)  # disarmed
    assert flight.decode_mode(3, armed, 20) == ("GUIDED_NOGPS", True, True)
    assert flight.decode_mode(3, armed, 5) == ("LOITER", True, False)
    assert not flight.decode_mode(12, flight.MAV_MODE_FLAG_SAFETY_ARMED, 6 << 16).accepts_attitude


# --- the supervised step --------------------------------------------------------------------


def frame_of(ref, xi, rpy):
    px = ref.image_of(ref.RECTANGLE, xi, rpy)
    return px, np.zeros_like(px)


def test_supervised_step_gates_a_nan_feature(ref):
    config = presets.hover().to_config()
    xi, rpy = np.array([0.3, -0.2, -2.0]), np.array([0.02, -0.03, 0.2])
    px, flow = frame_of(ref, xi, rpy)
    clean = ut.SupervisedController(config).step(px, flow, rpy, [0, 0, 0], 2.0, 0.01)
    assert clean.mode == "tracking" and clean.features_used == 4 and clean.has_command
    plain = ut.Controller(config).outer_step(px, flow, rpy, [0, 0, 0], 2.0)  # the unsupervised step
    assert clean.thrust == pytest.approx(plain["thrust"], rel=1e-14)
    np.testing.assert_allclose(clean.attitude_cmd, plain["attitude_cmd"], atol=1e-14)
    np.testing.assert_allclose(clean.delta_xi, plain["delta_xi"], atol=1e-14)
    # The horizontal error is the UAV minus the target centroid (at the origin).
    np.testing.assert_allclose(clean.delta_xi[:2], xi[:2], atol=1e-12)
    np.testing.assert_allclose(clean.rho_V, ref.rz(rpy[2]).T @ (-xi), atol=1e-12)

    sc = ut.SupervisedController(config)
    sc.step(px, flow, rpy, [0, 0, 0], 2.0, 0.01)
    bad = px.copy()
    bad[1] = np.nan
    step = sc.step(bad, flow, rpy, [0, 0, 0], np.nan, 0.01)  # a NaN feature and a NaN altimeter
    assert step.features_used == 3 and step.features_rejected == 1 and step.height_rejected
    assert step.mode == "tracking" and step.has_command and np.isfinite(step.thrust)


def test_supervised_step_loses_holds_and_searches(ref):
    config = presets.hover(loss_hold_time_s=0.05).to_config()
    xi, rpy = np.array([0.1, 0.1, -2.0]), np.array([0.0, 0.0, 0.2])
    px, flow = frame_of(ref, xi, rpy)
    sc = ut.SupervisedController(config)
    assert sc.step(px, flow, rpy, [0, 0, 0], 2.0, 0.01).mode == "tracking"
    nan = np.full_like(px, np.nan)
    lost = sc.step(nan, nan, rpy, [0, 0, 0], 2.0, 0.01)
    assert lost.target_lost and lost.mode == "hold" and not lost.estimates_valid
    assert np.isnan(lost.delta_xi).all() and lost.has_command
    modes = [sc.step(nan, nan, rpy, [0, 0, 0], 2.0, 0.01).mode for _ in range(6)]
    assert modes[-1] == "search" and sc.time_lost_s >= 0.05
    back = sc.step(px, flow, rpy, [0, 0, 0], 2.0, 0.01)
    assert back.target_reacquired and back.mode == "tracking"


def test_supervised_step_bad_input_raises_naming_it():
    sc = ut.SupervisedController(presets.hover().to_config())
    px = np.full((4, 2), 50.0)
    with pytest.raises(ValueError, match="dt must be finite and > 0, got 0"):
        sc.step(px, px, [0, 0, 0], [0, 0, 0], 2.0, 0.0)
    with pytest.raises(ValueError, match=r"flow_px must have as many rows as features_px \(4\), got 3"):
        sc.step(px, px[:3], [0, 0, 0], [0, 0, 0], 2.0, 0.01)
    with pytest.raises(ValueError, match=r"features_px must have shape \(N, 2\)"):
        sc.step(np.zeros((4, 3)), px, [0, 0, 0], [0, 0, 0], 2.0, 0.01)
    with pytest.raises(ValueError, match="rpy = "):
        sc.step(px, px, [0, np.inf, 0], [0, 0, 0], 2.0, 0.01)
    with pytest.raises(ValueError, match="unknown scenario field 'wings'"):
        ut.SupervisedController({"wings": 2})
    # No valid altimeter reading yet: nothing to fly on, reported (not raised).
    first = sc.step(px, px, [0, 0, 0], [0, 0, 0], np.nan, 0.01)
    assert first.status == "no_altimeter" and not first.has_command


# --- the vehicle double --------------------------------------------------------------------


def test_vehicle_double_follows_newtons_law_with_a_held_command():
    # No disturbance; level attitude command; thrust t maps back to u1 = t / t_hover m_bar g.
    scenario = presets.hover(
        disturbance="none", initial_position=(0.0, 0.0, -5.0), initial_attitude=(0, 0, 0)
    )
    d = ut._core.VehicleDouble(scenario.to_config(), 0.4)
    d.set_command([1, 0, 0, 0], 0.4 * 1.2)  # 1.2 m_bar g up
    assert d.thrust_N == pytest.approx(1.2 * 2.1 * G)
    assert d.advance(500) == "ok"
    a = G - 1.2 * 2.1 * G / 2.245  # NED: down positive
    assert d.t == pytest.approx(0.5)
    np.testing.assert_allclose(d.position, [0, 0, -5.0 + 0.5 * a * 0.25], atol=1e-9)
    np.testing.assert_allclose(d.velocity, [0, 0, a * 0.5], atol=1e-9)
    traj = d.trajectory()
    assert traj["t"].shape == (50,) and traj["position"].shape == (50, 3)  # 100 Hz record
    with pytest.raises(ValueError, match="steps must be >= 0"):
        d.advance(-1)
    with pytest.raises(ValueError, match="advance"):
        ut._core.VehicleDouble(scenario.to_config()).advance(1)

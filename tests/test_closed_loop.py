"""Closed-loop physics of whole simulations (docs/model.md §2, §3, §5, §6, §9).

Every expectation here is derived from the equations of motion or from docs/model.md, not from a
previous output of the library: convergence above the target at the height fixed by the
observation circle, the Lyapunov decay rate of Theorem 1, the steady vertical offset caused by
a mass mismatch (docs/model.md §9 item 5), exact velocity estimation, and plant trim.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import uavtrack as ut
from uavtrack import analysis, presets

G = 9.81  # docs/model.md §1
M_BAR = 2.1  # nominal mass, Table 1
# docs/model.md §4.4: z_d = f * R_max / (sigma * r_opt) for the paper's rectangle.
PAPER_Z_D = 213.0 * math.hypot(0.2, 0.25) / 40.0
CONTROLLERS = ("gs-pd", "pd")


def exact(**overrides):
    """Hover preset with the exact model (m = m_bar, J = J_bar) and no disturbance."""
    return presets.hover(mass_kg=M_BAR, inertia_kgm2=(0.0081, 0.0081, 0.0142), disturbance="none").replace(
        **overrides
    )


def horizontal_error(result) -> np.ndarray:
    """|UAV minus target centroid| in the horizontal plane, from the recorded true states."""
    return np.linalg.norm(result.position[:, :2] - result.target_position[:, :2], axis=1)


# --- 1. exact model: convergence above the target at the desired height ----------------------


@pytest.mark.parametrize("controller", CONTROLLERS)
@pytest.mark.parametrize("initial", presets.TABLE2_INITIAL_POSITIONS)
def test_exact_model_converges_above_target_at_desired_height(controller, initial):
    result = ut.simulate(exact(controller=controller, initial_position=initial, duration_s=40.0))
    assert result.status == "ok", result.message
    assert result.desired_height == pytest.approx(PAPER_Z_D, abs=1e-6)
    assert pytest.approx(1.7048, abs=1e-4) == PAPER_Z_D
    # From the raw states (not the recorded error fields): above the centroid, at z_d.
    assert horizontal_error(result)[-1] < 1e-3
    height = -result.position[-1, 2]
    assert abs(height - PAPER_Z_D) < 1e-3
    assert abs(result.height_error[-1]) < 1e-3
    assert np.linalg.norm(result.velocity[-1]) < 1e-3
    # Hovering: the commanded thrust carries the weight, the vehicle is level at psi_d.
    assert result.thrust[-1] == pytest.approx(M_BAR * G, rel=1e-4)
    np.testing.assert_allclose(result.attitude[-1], [0.0, 0.0, 0.2], atol=1e-4)
    # The recorded error state agrees with the raw states.
    np.testing.assert_allclose(
        result.rel_position_true[:, :2],
        result.position[:, :2] - result.target_position[:, :2],
        atol=1e-12,
    )
    np.testing.assert_allclose(result.rel_position_true[:, 2], -result.height_error, atol=1e-12)
    np.testing.assert_allclose(
        result.height_error, -result.position[:, 2] - result.desired_height, atol=1e-12
    )


def test_desired_height_scales_with_sigma_and_target_size():
    # z_d = f R_max / (sigma r_opt): sigma = 0.8 raises it by 1/0.8; the irregular target's
    # R_max is its largest centroid distance.
    r08 = ut.simulate(exact(sigma=0.8, duration_s=30.0))
    assert r08.ok
    assert r08.desired_height == pytest.approx(PAPER_Z_D / 0.8, rel=1e-9)
    assert abs(-r08.position[-1, 2] - PAPER_Z_D / 0.8) < 1e-3
    pts = np.array(ut.IRREGULAR)
    r_max = np.max(np.linalg.norm(pts[:, :2] - pts[:, :2].mean(axis=0), axis=1))
    rir = ut.simulate(exact(target_points=ut.IRREGULAR, duration_s=30.0))
    assert rir.ok
    assert rir.desired_height == pytest.approx(213.0 * r_max / 40.0, rel=1e-9)
    assert horizontal_error(rir)[-1] < 1e-3


def test_constant_height_mode_holds_the_setpoint():
    result = ut.simulate(exact(height_mode="constant", height_setpoint_m=3.0, duration_s=30.0))
    assert result.ok
    assert abs(-result.position[-1, 2] - 3.0) < 1e-3
    assert horizontal_error(result)[-1] < 1e-3


# --- 2. Theorem 1: V decays at rate 2 alpha ----------------------------------------------------
#
# With K_P = k_P I, K_D = k_D I, m = m_bar, no disturbance and an ideal outer loop (attitude
# tracked exactly, continuous time), the error dynamics (24) are
#     d(dxi)/dt = dv,   d(dv)/dt = -k_P dxi - k_D dv          (PD; GS-PD adds -K_eps n / m).
# With V = 1/2 e^T A e, A = [[k_L I, k_P I], [k_P I, k_D I]]:
#     dV/dt = k_L dxi.dv + k_P dv.dv + (k_P dxi + k_D dv).(d dv/dt)
#           = -k_P^2 |dxi|^2 + (k_L - 2 k_P k_D) dxi.dv + (k_P - k_D^2) |dv|^2.
# With k_P = 2a^2, k_D = 2a, k_L = 4a^3 this is -4a^4 |dxi|^2 - 4a^3 dxi.dv - 2a^2 |dv|^2,
# and -2a V = -a (4a^3 |dxi|^2 + 4a^2 dxi.dv + 2a |dv|^2) is the same: dV/dt = -2 a V exactly.
# GS-PD adds -(1/m) s^T K_eps n(eps, s) <= 0 (n is parallel to s, K_eps diagonal >= 0), so V
# decays at least as fast; with no uncertainty h = 0 and the ball V* of (42) is 0, the floor
# is numerical. The real loop adds the attitude-loop lag (K'_P = 10, K'_D = 5: ~3 rad/s) and
# the 100 Hz sample-and-hold, hence a slack, and alpha well below the inner bandwidth.


def theorem1_run(alpha, controller, initial, scale=1.0, duration_s=40.0):
    g = ut.gains_from_convergence_rate(alpha)
    scenario = exact(
        controller=controller,
        initial_position=initial,
        duration_s=duration_s,
        k_P=g["k_P"],
        k_D=g["k_D"],
        K_P=(scale * g["k_P"],) * 3,
        K_D=(scale * g["k_D"],) * 3,
    )
    result = ut.simulate(scenario)
    assert result.ok, result.message
    V = ut.lyapunov_value(alpha, result.rel_position_true, result.rel_velocity_true)
    above_floor = 1e-12 * V[0] < V
    excess = np.log(V[above_floor]) - np.log(V[0]) + 2 * alpha * result.t[above_floor]
    return result, V, excess


def test_theorem1_gains_from_rate():
    g = ut.gains_from_convergence_rate(0.3)
    assert g["k_P"] == pytest.approx(2 * 0.3**2)
    assert g["k_D"] == pytest.approx(2 * 0.3)
    assert g["k_L"] == pytest.approx(4 * 0.3**3)


@pytest.mark.parametrize("controller", CONTROLLERS)
@pytest.mark.parametrize("initial", presets.TABLE2_INITIAL_POSITIONS)
def test_theorem1_lyapunov_decays_at_rate_2alpha(controller, initial):
    alpha = 0.3
    _result, V, excess = theorem1_run(alpha, controller, initial, duration_s=60.0)
    assert V[0] > 0
    # The decay reaches the numerical floor well before the end of the run ...
    assert V[-1] < 1e-12 * V[0]
    # ... and log V(t) - log V(0) <= -2 alpha t + slack all the way (the slack covers the
    # attitude-loop lag at the start, when the vehicle must first tilt).
    assert excess.max() <= 0.35, f"max excess {excess.max():.3f}"


@pytest.mark.parametrize("alpha", [0.3, 0.5, 1.0])
@pytest.mark.parametrize("controller", CONTROLLERS)
def test_theorem1_vertical_only_decay_is_exact(alpha, controller):
    # Starting straight above the target the vehicle never tilts: no attitude lag, the outer
    # loop is ideal up to the 100 Hz hold, and for PD dV/dt = -2 alpha V holds with equality.
    result, _V, excess = theorem1_run(alpha, controller, (0.0, 0.0, -4.0), duration_s=20.0)
    assert np.abs(result.rel_position_true[:, :2]).max() < 1e-9
    assert excess.max() <= 0.01
    if controller == "pd":
        assert excess.min() >= -0.2, "PD decays at exactly 2 alpha, not faster"


def test_theorem1_rate_is_lost_when_27_is_violated():
    # Negative control: K_P, K_D at half of k_P, k_D violate (27); V then decays at about
    # alpha instead of 2 alpha and the bound above fails by far.
    _, _, excess = theorem1_run(0.5, "pd", (1.0, 0.8, -4.0), scale=0.5)
    assert excess.max() > 5.0


# --- 3. mass mismatch: steady vertical offset (docs/model.md §9 item 5) ---------------------------------------
#
# In a steady hover with zero horizontal error, u1 = m g; the law gives
# u_z = m_bar g + m_bar K_Pz dxi_z (+ K_eps,z n_z for GS-PD), so
#     PD:    e_h = -dxi_z = -(m - m_bar) g / (m_bar K_Pz),
#     GS-PD: inside the boundary layer (n_z = k_P dxi_z / eps):
#                e_h = -(m - m_bar) g / (m_bar K_Pz + K_eps,z k_P / eps),
#            saturated (|n_z| = 1): e_h = -((m - m_bar) g - K_eps,z) / (m_bar K_Pz).


def pd_offset(sc) -> float:
    return -(sc.mass_kg - sc.nominal_mass_kg) * G / (sc.K_P[2] * sc.nominal_mass_kg)


def gs_offset(sc) -> float:
    dm_g = (sc.mass_kg - sc.nominal_mass_kg) * G
    m_bar, kpz, keps = sc.nominal_mass_kg, sc.K_P[2], sc.K_eps_N[2]
    inside = dm_g / (m_bar * kpz + keps * sc.k_P / sc.epsilon)  # = dxi_z
    if abs(sc.k_P * inside) < sc.epsilon:
        return -inside
    return -(dm_g - math.copysign(keps, dm_g)) / (m_bar * kpz)


@pytest.fixture(scope="module")
def paper_hover_runs():
    runs = {}
    for key, kw in {
        "pd": {"controller": "pd"},
        "vector": {"controller": "gs-pd", "switching": "vector"},
        "axis": {"controller": "gs-pd", "switching": "axis"},
    }.items():
        result = ut.simulate(presets.hover(**kw))
        assert result.ok, result.message
        runs[key] = result
    return runs


def test_paper_preset_mass_is_the_spec_one():
    sc = presets.hover()
    assert sc.mass_kg == pytest.approx(2.245)
    assert sc.nominal_mass_kg == pytest.approx(2.1)
    assert pd_offset(sc) == pytest.approx(-0.5211, abs=5e-4)  # Table 2's PD mean


def test_pd_vertical_offset_paper_preset(paper_hover_runs):
    result = paper_hover_runs["pd"]
    expected = pd_offset(result.scenario)
    mean = analysis.steady_state(result)["z"].mean
    assert mean == pytest.approx(expected, rel=0.05)
    assert mean < 0, "heavier than nominal: the vehicle hangs too low"


@pytest.mark.parametrize("mass", [2.0, 2.2, 2.3])
def test_pd_vertical_offset_formula_holds_and_scales(mass):
    sc = presets.hover(controller="pd", mass_kg=mass, disturbance="none", duration_s=40.0)
    result = ut.simulate(sc)
    assert result.ok
    stats = analysis.steady_state(result)
    assert stats["z"].mean == pytest.approx(pd_offset(sc), rel=0.01)
    assert np.sign(stats["z"].mean) == np.sign(sc.nominal_mass_kg - mass)
    assert stats["z"].std < 1e-4  # a steady offset, not an oscillation
    assert abs(stats["x"].mean) < 1e-3
    assert abs(stats["y"].mean) < 1e-3


def test_pd_vertical_offset_inversely_proportional_to_KPz():
    base = presets.hover(controller="pd", disturbance="none", duration_s=40.0)
    stiff = base.replace(K_P=(1.2, 1.2, 2.6))
    e1 = analysis.steady_state(ut.simulate(base))["z"].mean
    e2 = analysis.steady_state(ut.simulate(stiff))["z"].mean
    assert e2 / e1 == pytest.approx(0.5, rel=0.01)


@pytest.mark.parametrize("switching", ["vector", "axis"])
@pytest.mark.parametrize("mass", [2.0, 2.2, 2.3])
def test_gs_pd_vertical_offset_formula_without_disturbance(switching, mass):
    sc = presets.hover(
        controller="gs-pd", switching=switching, mass_kg=mass, disturbance="none", duration_s=40.0
    )
    result = ut.simulate(sc)
    assert result.ok
    mean = analysis.steady_state(result)["z"].mean
    assert mean == pytest.approx(gs_offset(sc), rel=0.01)
    assert abs(mean) < abs(pd_offset(sc))


def test_gs_pd_reduces_vertical_offset_paper_preset(paper_hover_runs):
    pd = analysis.steady_state(paper_hover_runs["pd"])["z"].mean
    vector = analysis.steady_state(paper_hover_runs["vector"])["z"].mean
    axis = analysis.steady_state(paper_hover_runs["axis"])["z"].mean
    assert abs(vector) < abs(pd)
    assert abs(axis) < abs(vector)
    sc = paper_hover_runs["axis"].scenario
    saturated = -((sc.mass_kg - sc.nominal_mass_kg) * G - sc.K_eps_N[2]) / (sc.nominal_mass_kg * sc.K_P[2])
    assert saturated == pytest.approx(-0.136, abs=1e-3)  # docs/model.md §9 item 5
    assert axis == pytest.approx(saturated, abs=0.01)
    # "vector" switching: the horizontal part of s steals the unit vector from z.
    assert vector == pytest.approx(-0.25, abs=0.03)


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_steady_state_does_not_depend_on_initial_position(controller):
    means = []
    for initial in presets.TABLE2_INITIAL_POSITIONS:
        result = ut.simulate(presets.hover(controller=controller, initial_position=initial))
        assert result.ok
        means.append([s.mean for s in analysis.steady_state(result).values()])
    np.testing.assert_allclose(means, np.broadcast_to(means[0], (3, 3)), atol=2e-3)


# --- 5. velocity estimation ---------------------------------------------------------------


@pytest.mark.parametrize(
    "factory", [presets.hover, presets.track_circle, presets.track_s, presets.track_line]
)
def test_noise_free_velocity_estimate_is_exact(factory):
    sc = factory(pixel_std_px=0.0, flow_std_px_s=0.0, gyro_std_rad_s=0.0, duration_s=20.0)
    result = ut.simulate(sc)
    assert result.ok
    assert np.abs(result.rel_velocity_est - result.rel_velocity_true).max() < 1e-9
    assert np.abs(result.rel_position_est - result.rel_position_true).max() < 1e-9
    # the truth is really moving: the test is not comparing zeros
    assert np.abs(result.rel_velocity_true).max() > 0.1


@pytest.mark.parametrize("factory", [presets.track_circle, presets.track_s, presets.track_line])
def test_velocity_estimate_rms_with_paper_noise(factory):
    result = ut.simulate(factory())
    assert result.ok
    assert result.scenario.flow_std_px_s == pytest.approx(math.sqrt(0.5))
    err = result.rel_velocity_est - result.rel_velocity_true
    rms = float(np.sqrt(np.mean(np.sum(err**2, axis=1))))
    assert 0.005 < rms < 0.05
    assert 0.005 < analysis.velocity_estimate_rms(result) < 0.05


# --- 11. plant physics ---------------------------------------------------------------------


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_trimmed_hover_stays_put(controller):
    start = (0.0, 0.0, -PAPER_Z_D)
    result = ut.simulate(exact(controller=controller, initial_position=start, duration_s=20.0))
    assert result.ok
    assert np.abs(result.position - np.array(start)).max() < 1e-9
    assert np.abs(result.velocity).max() < 1e-9
    assert np.abs(result.attitude - np.array([0.0, 0.0, 0.2])).max() < 1e-9
    np.testing.assert_allclose(result.thrust, M_BAR * G, rtol=1e-12)


def test_translational_dynamics_match_eq1(ref):
    # (1): m dv/dt = -u1 R e3 + m g e3 (no disturbance, ideal actuator, m = m_bar), checked
    # on the recorded states with an independent R(Phi) (conftest reference).
    result = ut.simulate(
        exact(controller="pd", record_rate_hz=1000.0, duration_s=5.0, initial_position=(0.5, -0.3, -3.0))
    )
    assert result.ok
    t, v = result.t, result.velocity
    dt = t[1] - t[0]
    a = (v[2:] - v[:-2]) / (2 * dt)
    k = np.arange(1, len(t) - 1)
    keep = k % 10 != 0  # u1 changes at camera instants; the central difference straddles them
    R_e3 = np.array([ref.euler_to_r(rpy)[:, 2] for rpy in result.attitude[1:-1]])
    a_model = -result.thrust[1:-1, None] * R_e3 / M_BAR + np.array([0.0, 0.0, G])
    assert np.abs(a[keep] - a_model[keep]).max() < 1e-3
    assert np.abs(a[keep, :2]).max() > 0.1  # the vehicle does accelerate sideways


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_rotor_actuator_converges(controller):
    sc = exact(controller=controller, actuator="rotors", duration_s=40.0)
    result = ut.simulate(sc)
    assert result.ok, result.message
    assert horizontal_error(result)[-1] < 1e-3
    assert abs(result.height_error[-1]) < 1e-3
    hover_speed = math.sqrt(M_BAR * G / (4 * sc.rotor_thrust_coeff))
    np.testing.assert_allclose(result.rotor_speeds[-1], hover_speed, rtol=1e-3)
    assert np.all(result.rotor_speeds <= sc.rotor_max_speed_rad_s)
    assert np.all(result.rotor_speeds >= 0)


def test_ideal_actuator_reports_zero_rotor_speeds():
    result = ut.simulate(exact(duration_s=2.0))
    assert np.all(result.rotor_speeds == 0)


def test_rotor_actuator_trimmed_hover_stays_put():
    # A vehicle that starts hovering (airborne, zero velocity, thrust = weight) must not sag:
    # its rotors should start at the trim speed, not at rest. With the 20 ms motor lag a
    # zero initial rotor speed makes it drop several centimetres at t = 0.
    start = (0.0, 0.0, -PAPER_Z_D)
    sc = exact(initial_position=start, actuator="rotors", duration_s=5.0)
    result = ut.simulate(sc)
    assert result.ok
    hover_speed = math.sqrt(M_BAR * G / (4 * sc.rotor_thrust_coeff))
    sag = np.abs(result.position - np.array(start)).max()
    assert sag < 1e-6, f"the vehicle moves {sag:.3g} m from a trimmed hover"
    np.testing.assert_allclose(result.rotor_speeds[0], hover_speed, rtol=1e-6)

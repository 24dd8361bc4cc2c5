"""The step-by-step controller (uavtrack.Controller) and the gain tools, against docs/model.md §5-§6.

The position loop is checked by physics: the thrust -u1 R(Phi_d) e3 that the commanded thrust
and attitude produce (R from the independent reference in conftest) must equal the desired
force F of (20) and point back toward the target. The switching function n(eps, s) is
re-implemented here from eq. (22) of docs/model.md §5 (sign fixed) and its per-axis variant.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import uavtrack as ut
from uavtrack import presets

G = 9.81
E3 = np.array([0.0, 0.0, 1.0])


def controller(**overrides) -> ut.Controller:
    return ut.Controller(presets.hover(**overrides).to_config())


def n_switch(kind: str, eps: float, s: np.ndarray) -> np.ndarray:
    """Eq. (22) of docs/model.md §5 with the sign fixed (vector) and the per-axis clamp (axis)."""
    s = np.asarray(s, dtype=float)
    if kind == "axis":
        return np.clip(s / eps, -1.0, 1.0)
    norm = np.linalg.norm(s)
    return s / eps if norm < eps else s / norm


def thrust_vector(ref, cmd) -> np.ndarray:
    """Force on the vehicle from the commanded thrust and attitude: -u1 R(Phi_d) e3."""
    return -cmd["thrust"] * ref.euler_to_r(cmd["attitude_cmd"]) @ E3


def pd_force(sc, dxi, dv) -> np.ndarray:
    """(20) without the robust term: -m g e3 - m K_P dxi - m K_D dv."""
    m = sc.nominal_mass_kg
    return -m * G * E3 - m * np.array(sc.K_P) * dxi - m * np.array(sc.K_D) * dv


# --- position loop ----------------------------------------------------------------------


@pytest.mark.parametrize("ctrl", ["gs-pd", "pd"])
@pytest.mark.parametrize(("yaw", "mass"), [(0.2, 2.1), (-1.3, 1.5), (3.0, 3.2)])
def test_zero_error_gives_hover_thrust_and_level_attitude(ctrl, yaw, mass):
    c = controller(controller=ctrl, yaw_setpoint_rad=yaw, nominal_mass_kg=mass)
    cmd = c.position_step((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert cmd["thrust"] == pytest.approx(mass * G, rel=1e-12)
    np.testing.assert_allclose(cmd["attitude_cmd"], [0.0, 0.0, yaw], atol=1e-12)
    np.testing.assert_allclose(cmd["force"], [0.0, 0.0, -mass * G], atol=1e-12)
    assert not cmd["limited"]


def test_north_error_commands_nose_up_pitch(ref):
    # UAV 0.2 m north of the target (dxi_x > 0), psi_d = 0. The thrust -u1 R e3 must point
    # south (back toward the target). In FRD, a positive pitch (nose up) tilts the thrust axis
    # -Z_b backwards, i.e. toward -X_I: theta_d > 0 (and no roll).
    c = controller(controller="pd", yaw_setpoint_rad=0.0)
    cmd = c.position_step((0.2, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert cmd["attitude_cmd"][1] > 0
    assert cmd["attitude_cmd"][0] == pytest.approx(0.0, abs=1e-12)
    f = thrust_vector(ref, cmd)
    assert f[0] < 0
    assert f[1] == pytest.approx(0.0, abs=1e-12)
    # East error (dxi_y > 0): thrust toward west, a negative roll (left side down).
    cmd = c.position_step((0.0, 0.2, 0.0), (0.0, 0.0, 0.0))
    assert cmd["attitude_cmd"][0] < 0
    assert thrust_vector(ref, cmd)[1] < 0
    # Too low (dxi_z > 0 in NED): more thrust than the weight.
    cmd = c.position_step((0.0, 0.0, 0.3), (0.0, 0.0, 0.0))
    assert cmd["thrust"] > 2.1 * G
    assert thrust_vector(ref, cmd)[2] < -2.1 * G


@pytest.mark.parametrize("ctrl", ["gs-pd", "pd"])
@pytest.mark.parametrize("yaw", [0.2, -2.0, 2.9])
def test_thrust_direction_realises_desired_force(ref, rng, ctrl, yaw):
    sc = presets.hover(controller=ctrl, yaw_setpoint_rad=yaw)
    c = ut.Controller(sc.to_config())
    for _ in range(20):
        dxi = rng.uniform(-1.0, 1.0, 3)
        dv = rng.uniform(-0.5, 0.5, 3)
        cmd = c.position_step(dxi, dv)
        assert not cmd["limited"]
        assert cmd["attitude_cmd"][2] == pytest.approx(yaw)
        # the attitude and thrust realise F exactly (43)
        np.testing.assert_allclose(thrust_vector(ref, cmd), cmd["force"], atol=1e-9)
        np.testing.assert_allclose(cmd["s"], sc.k_P * dxi + sc.k_D * dv, atol=1e-12)
        if ctrl == "pd":
            np.testing.assert_allclose(cmd["force"], pd_force(sc, dxi, dv), atol=1e-9)
        # the horizontal thrust opposes the horizontal PD feedback (it points back)
        feedback = np.array(sc.K_P[:2]) * dxi[:2] + np.array(sc.K_D[:2]) * dv[:2]
        assert np.dot(thrust_vector(ref, cmd)[:2], feedback) < 0


@pytest.mark.parametrize("switching", ["vector", "axis"])
def test_robust_term_is_minus_K_eps_n(rng, switching):
    sc_gs = presets.hover(controller="gs-pd", switching=switching)
    sc_pd = presets.hover(controller="pd", switching=switching)
    gs, pd = ut.Controller(sc_gs.to_config()), ut.Controller(sc_pd.to_config())
    eps = sc_gs.epsilon
    K_eps = np.array(sc_gs.K_eps_N)
    seen_inside = seen_outside = False
    for scale in (0.01, 0.03, 0.2, 1.0):
        for _ in range(10):
            dxi = rng.uniform(-1.0, 1.0, 3) * scale
            dv = rng.uniform(-1.0, 1.0, 3) * scale
            a, b = gs.position_step(dxi, dv), pd.position_step(dxi, dv)
            s = sc_gs.k_P * dxi + sc_gs.k_D * dv
            n = n_switch(switching, eps, s)
            np.testing.assert_allclose(a["force"], b["force"] - K_eps * n, atol=1e-12)
            inside = np.linalg.norm(s) < eps if switching == "vector" else np.abs(s).max() < eps
            assert a["inside_boundary"] == inside
            seen_inside |= inside
            seen_outside |= not inside
            # The robust term never pushes away: s . (F_gs - F_pd) <= 0.
            assert np.dot(s, a["force"] - b["force"]) <= 1e-15
    assert seen_inside
    assert seen_outside


def test_vector_and_axis_switching_differ():
    # A large horizontal s and a small vertical one: "vector" gives z almost nothing,
    # "axis" saturates z on its own.
    dxi = np.array([1.0, 0.0, 0.05])
    f = {}
    for sw in ("vector", "axis"):
        gs = controller(controller="gs-pd", switching=sw)
        pd = controller(controller="pd", switching=sw)
        f[sw] = gs.position_step(dxi, (0, 0, 0))["force"] - pd.position_step(dxi, (0, 0, 0))["force"]
    sc = presets.hover()
    s = sc.k_P * dxi
    np.testing.assert_allclose(f["vector"], -np.array(sc.K_eps_N) * s / np.linalg.norm(s), atol=1e-12)
    np.testing.assert_allclose(f["axis"], -np.array(sc.K_eps_N) * np.clip(s / sc.epsilon, -1, 1), atol=1e-12)
    assert abs(f["axis"][2]) > 5 * abs(f["vector"][2])


def test_steep_climb_is_clamped_not_flipped(ref):
    # 12 m too high: the PD law asks for u_z < 0; (43) would then command +-180 deg.
    # docs/model.md §5: clamp u_z >= u_z,min > 0 first.
    sc = presets.hover(controller="pd")
    c = ut.Controller(sc.to_config())
    cmd = c.position_step((0.3, -0.2, -12.0), (0.0, 0.0, 0.0))
    assert cmd["limited"]
    att = cmd["attitude_cmd"]
    assert np.all(np.isfinite(att))
    assert abs(att[0]) <= sc.max_tilt_rad + 1e-9
    assert abs(att[1]) <= sc.max_tilt_rad + 1e-9
    f = thrust_vector(ref, cmd)
    assert -f[2] == pytest.approx(sc.min_vertical_N, rel=1e-9)  # the thrust still points up
    assert f[0] < 0
    assert f[1] > 0


def test_tilt_and_thrust_limits(ref):
    sc = presets.hover(controller="pd", max_tilt_rad=0.5, max_thrust_N=30.0)
    c = ut.Controller(sc.to_config())
    cmd = c.position_step((100.0, 40.0, 0.0), (0.0, 0.0, 0.0))
    assert cmd["limited"]
    f = thrust_vector(ref, cmd)
    tilt = math.atan2(np.linalg.norm(f[:2]), -f[2])
    assert tilt == pytest.approx(0.5, abs=1e-9)
    assert cmd["thrust"] <= 30.0 + 1e-12
    cmd = c.position_step((0.0, 0.0, 100.0), (0.0, 0.0, 0.0))  # far too low: full thrust
    assert cmd["thrust"] == pytest.approx(30.0)


# --- attitude loop ------------------------------------------------------------------------


@pytest.mark.parametrize("ctrl", ["gs-pd", "pd"])
def test_attitude_zero_error_zero_torque(ctrl):
    c = controller(controller=ctrl)
    out = c.attitude_step((0.1, -0.2, 0.7), (0.0, 0.0, 0.0), (0.1, -0.2, 0.7))
    np.testing.assert_allclose(out["torque"], 0.0, atol=1e-15)


@pytest.mark.parametrize("ctrl", ["gs-pd", "pd"])
@pytest.mark.parametrize("axis", [0, 1, 2])
def test_torque_opposes_attitude_error_and_rate(ctrl, axis):
    c = controller(controller=ctrl)
    rpy = np.array([0.0, 0.0, 0.2])
    err = np.zeros(3)
    err[axis] = 0.1
    out = c.attitude_step(rpy + err, (0.0, 0.0, 0.0), rpy)
    assert out["torque"][axis] < 0
    assert np.abs(np.delete(out["torque"], axis)).max() < 1e-15
    out = c.attitude_step(rpy - err, (0.0, 0.0, 0.0), rpy)
    assert out["torque"][axis] > 0
    w = np.zeros(3)
    w[axis] = 0.5
    out = c.attitude_step(rpy, w, rpy)  # damping
    assert out["torque"][axis] < 0


def test_attitude_law_44_pd(rng):
    sc = presets.hover(controller="pd")
    c = ut.Controller(sc.to_config())
    J = np.array(sc.nominal_inertia_kgm2)
    for _ in range(20):
        rpy = rng.uniform(-0.4, 0.4, 3)
        cmd = rng.uniform(-0.4, 0.4, 3)
        w = rng.uniform(-2.0, 2.0, 3)
        out = c.attitude_step(rpy, w, cmd)
        d = rpy - cmd
        expected = np.cross(w, J * w) - np.array(sc.K_P_att) * J * d - np.array(sc.K_D_att) * J * w
        np.testing.assert_allclose(out["torque"], expected, atol=1e-14)
        np.testing.assert_allclose(out["s"], sc.k_P_att * d + sc.k_D_att * w, atol=1e-14)


@pytest.mark.parametrize("switching", ["vector", "axis"])
def test_attitude_robust_term(rng, switching):
    sc = presets.hover(controller="gs-pd", switching=switching)
    gs = ut.Controller(sc.to_config())
    pd = controller(controller="pd", switching=switching)
    K = np.array(sc.K_eps_att_Nm)
    for scale in (0.005, 0.3):
        for _ in range(10):
            rpy = rng.uniform(-1, 1, 3) * scale
            w = rng.uniform(-1, 1, 3) * scale
            s = sc.k_P_att * rpy + sc.k_D_att * w
            a = gs.attitude_step(rpy, w, (0, 0, 0))["torque"]
            b = pd.attitude_step(rpy, w, (0, 0, 0))["torque"]
            np.testing.assert_allclose(a, b - K * n_switch(switching, sc.epsilon_att, s), atol=1e-15)


@pytest.mark.parametrize("ctrl", ["gs-pd", "pd"])
def test_yaw_error_wraps(ctrl):
    c = controller(controller=ctrl)
    wrapped = c.attitude_step((0.0, 0.0, 2 * math.pi - 0.1), (0, 0, 0), (0.0, 0.0, 0.0))["torque"]
    direct = c.attitude_step((0.0, 0.0, -0.1), (0, 0, 0), (0.0, 0.0, 0.0))["torque"]
    np.testing.assert_allclose(wrapped, direct, atol=1e-15)
    assert wrapped[2] > 0  # turn the short way (error -0.1 rad)
    # Across the +-pi seam: yaw pi - 0.05 with a command of -pi + 0.05 is an error of -0.1.
    seam = c.attitude_step((0.0, 0.0, math.pi - 0.05), (0, 0, 0), (0.0, 0.0, -math.pi + 0.05))["torque"]
    np.testing.assert_allclose(seam, direct, atol=1e-12)


# --- outer step on generated pixels -------------------------------------------------------


@pytest.mark.parametrize("ctrl", ["gs-pd", "pd"])
def test_outer_step_recovers_true_error_state(ref, rng, ctrl):
    sc = presets.hover(controller=ctrl)
    c = ut.Controller(sc.to_config())
    shape = np.array(ut.RECTANGLE)
    z_d = 213.0 * math.hypot(0.2, 0.25) / 40.0
    for _ in range(10):
        offset = np.r_[rng.uniform(-1, 1, 2), 0.0]
        points = shape + offset
        h = rng.uniform(1.5, 4.0)
        pos = np.r_[offset[:2] + rng.uniform(-0.4, 0.4, 2) * h, -h]
        rpy = np.r_[rng.uniform(-0.2, 0.2, 2), rng.uniform(-math.pi, math.pi)]
        vel = rng.uniform(-1, 1, 3)
        rates = rng.uniform(-0.5, 0.5, 3)
        v_target = np.r_[rng.uniform(-0.5, 0.5, 2), 0.0]
        image = ut.observe(points, pos, rpy, vel, rates, np.tile(v_target, (4, 1)))
        out = c.outer_step(image.px, image.px_rate, rpy, rates, h)
        true_dxi = pos - np.r_[points[:, :2].mean(axis=0), -z_d]
        np.testing.assert_allclose(out["delta_xi"], true_dxi, atol=1e-9)
        np.testing.assert_allclose(out["delta_v"], vel - v_target, atol=1e-9)
        assert out["desired_height_m"] == pytest.approx(z_d, rel=1e-12)
        direct = c.position_step(true_dxi, vel - v_target)
        assert out["thrust"] == pytest.approx(direct["thrust"], rel=1e-9)
        np.testing.assert_allclose(out["attitude_cmd"], direct["attitude_cmd"], atol=1e-9)
        # And the thrust it asks for pulls back toward the target horizontally.
        fb = np.array(sc.K_P[:2]) * true_dxi[:2] + np.array(sc.K_D[:2]) * (vel - v_target)[:2]
        assert np.dot(thrust_vector(ref, out)[:2], fb) < 0


def test_outer_step_rejects_too_few_features():
    c = controller()
    px = np.array([[80.0, 60.0], [90.0, 60.0]])
    with pytest.raises(ValueError, match="outer loop"):
        c.outer_step(px, np.zeros((2, 2)), (0, 0, 0), (0, 0, 0), 2.0)
    with pytest.raises(ValueError, match="height"):
        c.outer_step(np.zeros((4, 2)) + 80, np.zeros((4, 2)), (0, 0, 0), (0, 0, 0), -1.0)


# --- gain design and check (docs/model.md §5) --------------------------------------------------------


def test_lyapunov_value_is_the_quadratic_form(rng):
    for alpha in (0.3, 1.0, 2.5):
        kP, kD, kL = 2 * alpha**2, 2 * alpha, 4 * alpha**3
        A = np.block([[kL * np.eye(3), kP * np.eye(3)], [kP * np.eye(3), kD * np.eye(3)]])
        assert np.all(np.linalg.eigvalsh(A) > 0)  # positive definite (33)
        xi = rng.normal(size=(50, 3))
        v = rng.normal(size=(50, 3))
        e = np.hstack([xi, v])
        expected = 0.5 * np.einsum("ti,ij,tj->t", e, A, e)
        np.testing.assert_allclose(ut.lyapunov_value(alpha, xi, v), expected, rtol=1e-12)
        assert ut.lyapunov_value(alpha, xi[0], v[0])[0] == pytest.approx(expected[0])
    with pytest.raises(ValueError, match="alpha"):
        ut.gains_from_convergence_rate(0.0)
    with pytest.raises(ValueError, match="alpha"):
        ut.lyapunov_value(-1.0, [0, 0, 0], [0, 0, 0])
    with pytest.raises(ValueError, match="same length"):
        ut.lyapunov_value(1.0, np.zeros((3, 3)), np.zeros((2, 3)))


def conditions(report) -> dict:
    return {c["equation"]: c for c in report["conditions"]}


def test_check_gains_paper_preset():
    sc = presets.hover()
    with pytest.warns(
        ut.GainConditionWarning, match=r"\(26a\), \(26b\), \(27b\), \(48a\), \(48b\), \(49a\), \(49b\)"
    ):
        report = ut.check_gains(sc.to_config())
    conds = conditions(report)
    assert set(conds) == {"(26a)", "(26b)", "(27a)", "(27b)", "(48a)", "(48b)", "(49a)", "(49b)"}
    failing = {eq for eq, c in conds.items() if not c["satisfied"]}
    assert failing == {"(26a)", "(26b)", "(27b)", "(48a)", "(48b)", "(49a)", "(49b)"}
    assert conds["(27a)"]["satisfied"]
    assert not report["all_satisfied"]
    for c in conds.values():
        assert c["satisfied"] == (c["lhs"] >= c["rhs"])

    # Independent numbers. Uncertainty: |dm| = 0.145 kg, max|F_d| from docs/model.md §2's sinusoids.
    t = np.linspace(0.0, 2.0, 200001)
    fd = 0.5 * np.stack([np.sin(2 * np.pi * t), np.cos(np.pi * t), -np.sin(2 * np.pi * t)])
    max_fd = np.linalg.norm(fd, axis=0).max()
    dm = sc.mass_kg - sc.nominal_mass_kg
    m_up = sc.nominal_mass_kg + dm  # m_bar + c_m
    assert report["bounds"]["mass_error_kg"] == pytest.approx(dm)
    assert report["bounds"]["max_force_N"] == pytest.approx(max_fd, rel=1e-6)
    h_star = (dm * G + max_fd) / m_up
    assert conds["(26b)"]["rhs"] == pytest.approx(h_star, rel=1e-6)
    assert conds["(26b)"]["rhs"] == pytest.approx(0.99, abs=0.01)  # docs/model.md §5
    assert conds["(26b)"]["lhs"] == pytest.approx(0.3)
    assert conds["(26a)"]["lhs"] == pytest.approx(min(sc.K_eps_N) / m_up)
    assert conds["(27a)"]["lhs"] == pytest.approx(min(sc.K_P) * sc.nominal_mass_kg / m_up)
    assert conds["(27b)"]["lhs"] == pytest.approx(min(sc.K_D) * sc.nominal_mass_kg / m_up)
    J, Jb = np.array(sc.inertia_kgm2), np.array(sc.nominal_inertia_kgm2)
    assert conds["(48a)"]["lhs"] == pytest.approx(min(np.array(sc.K_P_att) * Jb) / J.max())
    assert conds["(48b)"]["lhs"] == pytest.approx(min(np.array(sc.K_D_att) * Jb) / J.max())
    # (49a) by about a factor of 2 (docs/model.md §5)
    assert conds["(49a)"]["lhs"] / conds["(49a)"]["rhs"] == pytest.approx(0.5, abs=0.05)


def test_check_gains_all_satisfied_for_designed_gains():
    # Exact model, no disturbance: h = h' = 0. The attitude gains must make up for the
    # anisotropic inertia: min_i K'_i J_i / max(J) >= k'.
    sc = presets.hover(
        mass_kg=2.1,
        inertia_kgm2=(0.0081, 0.0081, 0.0142),
        disturbance="none",
        K_P_att=(15.0, 15.0, 9.0),
        K_D_att=(8.0, 8.0, 5.0),
        K_eps_att_Nm=(0.015, 0.015, 0.015),
    )
    report = ut.check_gains(sc.to_config())
    assert report["all_satisfied"], [c for c in report["conditions"] if not c["satisfied"]]
    # ... and with the paper's uncertainty, once k_eps >= h* and the robust gains follow it.
    robust = presets.hover(
        k_eps=1.0,
        K_D=(1.6, 1.6, 1.6),
        K_eps_N=(2.3, 2.3, 2.3),
        K_P_att=(16.0, 16.0, 9.1),
        K_D_att=(8.0, 8.0, 4.6),
        k_eps_att=1.7,
        K_eps_att_Nm=(0.028, 0.028, 0.028),
    )
    report = ut.check_gains(robust.to_config())
    assert report["all_satisfied"], [c for c in report["conditions"] if not c["satisfied"]]
    # The same gains fail (26b) for a larger force bound passed explicitly.
    with pytest.warns(ut.GainConditionWarning, match=r"\(26b\)"):
        report = ut.check_gains(robust.to_config(), {"max_force_N": 2.0})
    assert not conditions(report)["(26b)"]["satisfied"]
    assert not ut.check_gains(robust.to_config(), {"max_force_N": 2.0}, warn=False)["all_satisfied"]
    with pytest.raises(ValueError, match="bogus"):
        ut.check_gains(robust.to_config(), {"bogus": 1.0})

"""A plain NumPy implementation of the uavtrack closed loop (docs/model.md §1-§6, errata of §9).

Two purposes:

* the speed baseline of the benchmarks: the same closed loop as the compiled core, written the
  way an engineer would write it in NumPy (one Python iteration per plant step, NumPy small-array
  maths, vectorised over the target features; no numba, no deliberate slowness);
* an independent cross-check of the C++ core: it is derived from the model document (now docs/model.md) and the paper only (not
  from cpp/src), so agreement to rounding means both follow the specification.

Scope (anything else raises ``ValueError``): noise-free sensors, the ideal actuator, the
observation-circle height mode, "vector" switching, no field-of-view enforcement, a static
target or one moving on the circle path, disturbance "paper", "none" or "constant"; controller
"gs-pd" (robust term in the loops named by robust_loops) or "pd". A point is visible when it is
in front of the camera (cP_z > 0); the visible subset is used while at least 3 points are
visible, else the run stops with status "target_not_visible". The altimeter reads the height of
the camera above the target plane (mean z of the target points, 0 for the paper's targets).

Step order within plant step k (t_k = k dt), docs/model.md §3 and simulation.hpp:

1. sample the gyro (noise-free: the true body rates);
2. at camera instants (k % (plant/camera) == 0): project the target points (5)-(6), their exact
   pixel velocities from cP' = -w x cP + R^T (P' - v), reproject onto the virtual plane (7)
   with the exact derivative of (7) for the virtual feature velocities, metrology (8)-(13),
   least-squares velocity (14)-(16), position loop (20)-(23) and extraction (43); hold
   (u1, phi_d, theta_d) until the next camera instant;
3. at attitude instants (k % (plant/attitude) == 0): attitude loop (44)-(45); hold tau;
4. at recording instants (k % (plant/record) == 0): record;
5. one RK4 step (k < N only) with the inputs held and F_d, tau_d at the stage times; then wrap
   roll and yaw to (-pi, pi].

Usage::

    from uavtrack import presets
    out = simulate_numpy(presets.hover(duration_s=5))
    out["position"]  # (T, 3)
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

G = 9.81
E3 = np.array([0.0, 0.0, 1.0])
TWO_PI = 2.0 * math.pi
MIN_COS_PITCH = 1e-6


# --- small helpers ------------------------------------------------------------------------


def wrap_pi(a: float) -> float:
    """Angle wrapped to (-pi, pi]; exact (returns a unchanged) for |a| < pi."""
    w = math.remainder(a, TWO_PI)
    return math.pi if w <= -math.pi else w


def rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def d_rot_x(a: float) -> np.ndarray:
    """d Rx / d a."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[0.0, 0.0, 0.0], [0.0, -s, -c], [0.0, c, -s]])


def d_rot_y(a: float) -> np.ndarray:
    """d Ry / d a."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[-s, 0.0, c], [0.0, 0.0, 0.0], [-c, 0.0, -s]])


def rotation(rpy: np.ndarray) -> np.ndarray:
    """R = Rz(psi) Ry(theta) Rx(phi): body -> inertial (docs/model.md §1)."""
    return rot_z(rpy[2]) @ rot_y(rpy[1]) @ rot_x(rpy[0])


def euler_rate_matrix(rpy: np.ndarray) -> np.ndarray:
    """W(Phi) of eq. (3): Phi_dot = W omega."""
    sp, cp = math.sin(rpy[0]), math.cos(rpy[0])
    ct, tt = math.cos(rpy[1]), math.tan(rpy[1])
    return np.array([[1.0, sp * tt, cp * tt], [0.0, cp, -sp], [0.0, sp / ct, cp / ct]])


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for two 3-vectors (np.cross carries ~20 us of axis handling per call)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def thrust_axis(rpy: np.ndarray) -> np.ndarray:
    """R e3, the body z axis in I (the bracket of eq. (17))."""
    sp, cp = math.sin(rpy[0]), math.cos(rpy[0])
    st, ct = math.sin(rpy[1]), math.cos(rpy[1])
    ss, cs = math.sin(rpy[2]), math.cos(rpy[2])
    return np.array([cp * st * cs + sp * ss, cp * st * ss - sp * cs, cp * ct])


def switching(s: np.ndarray, eps: float) -> tuple[np.ndarray, bool]:
    """Vector switching function n(eps, s) of (22), sign fixed (docs/model.md §9 item 1)."""
    norm = float(np.linalg.norm(s))
    if norm < eps:
        return s / eps, True
    return s / norm, False


def _scatter(rows: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """(N, 2) array with `rows` where mask is true and NaN elsewhere."""
    full = np.full((len(mask), rows.shape[1]), np.nan)
    full[mask] = rows
    return full


class SimulationStopped(Exception):
    def __init__(self, status: str, message: str) -> None:
        super().__init__(message)
        self.status = status


# --- scenario pieces ----------------------------------------------------------------------


def _check_supported(sc: Any) -> None:
    noisy = {
        name: getattr(sc, name)
        for name in ("pixel_std_px", "flow_std_px_s", "gyro_std_rad_s", "attitude_std_rad", "altimeter_std_m")
        if getattr(sc, name) > 0
    }
    if noisy:
        raise ValueError(f"numpy baseline is noise-free only; got {noisy}")
    if sc.actuator != "ideal":
        raise ValueError(f"numpy baseline supports actuator='ideal' only, got {sc.actuator!r}")
    if sc.height_mode != "circle":
        raise ValueError(f"numpy baseline supports height_mode='circle' only, got {sc.height_mode!r}")
    if sc.switching != "vector":
        raise ValueError(f"numpy baseline supports switching='vector' only, got {sc.switching!r}")
    if sc.enforce_fov:
        raise ValueError("numpy baseline does not enforce the field of view")
    if sc.target_path not in ("static", "circle"):
        raise ValueError(f"numpy baseline supports target_path 'static' or 'circle', got {sc.target_path!r}")
    if sc.disturbance not in ("paper", "none", "constant"):
        raise ValueError(f"unknown disturbance {sc.disturbance!r}")
    if sc.controller not in ("gs-pd", "pd"):
        raise ValueError(f"unknown controller {sc.controller!r}")


def _ratio(plant_hz: float, rate_hz: float, what: str) -> int:
    r = round(plant_hz / rate_hz)
    if r < 1 or abs(r * rate_hz - plant_hz) > 1e-9 * plant_hz:
        raise ValueError(f"{what} rate {rate_hz} Hz must divide the plant rate {plant_hz} Hz")
    return r


def _make_target(sc: Any):
    """Returns target(t) -> (offset (3,), velocity (3,)) of the rigid translation of the points."""
    if sc.target_path == "static":
        zero = np.zeros(3)

        def static(t: float):
            return zero, zero

        return static
    R = sc.target_radius_m
    w = sc.target_speed_mps / R

    def circle(t: float):
        s, c = math.sin(w * t), math.cos(w * t)
        return np.array([R * s, R * (1.0 - c), 0.0]), np.array([R * w * c, R * w * s, 0.0])

    return circle


def _make_disturbance(sc: Any):
    """Returns dist(t) -> (F_d (3,) inertial N, tau_d (3,) body N m)."""
    if sc.disturbance == "none":
        zero = np.zeros(3)
        return lambda t: (zero, zero)
    if sc.disturbance == "constant":
        f = np.array(sc.disturbance_force_N, dtype=float)
        tq = np.array(sc.disturbance_torque_Nm, dtype=float)
        return lambda t: (f, tq)
    af = 0.5 * sc.disturbance_force_scale
    at = 0.01 * sc.disturbance_torque_scale

    def paper(t: float):
        s2, c1 = math.sin(TWO_PI * t), math.cos(math.pi * t)
        return (
            np.array([af * s2, af * c1, -af * s2]),
            np.array([-at * s2, -at * c1, at * s2]),
        )

    return paper


# --- the closed loop ----------------------------------------------------------------------


def simulate_numpy(scenario: Any) -> dict[str, Any]:
    """Run ``scenario`` (a ``uavtrack.Scenario``) in NumPy; returns a dict of arrays.

    Keys (T samples, N features): t (T,), position, velocity, attitude, body_rates (T, 3),
    target_position, target_velocity (T, 3), features_px, virtual_features_px (T, N, 2),
    centroid_px (T, 2), radius_px (T,), rel_position_est, rel_position_true, rel_velocity_est,
    rel_velocity_true (T, 3), height_error (T,), thrust (T,), torque (T, 3), attitude_cmd (T, 3),
    switching_outer, switching_inner (T,) bool; plus desired_height (float), status (str),
    message (str), steps (int: plant steps integrated) and elapsed_s (wall time of the loop).
    """
    sc = scenario
    _check_supported(sc)

    # ---- parameters
    dt = 1.0 / sc.plant_rate_hz
    n_steps = round(sc.duration_s * sc.plant_rate_hz)
    cam_every = _ratio(sc.plant_rate_hz, sc.camera_rate_hz, "camera")
    att_every = _ratio(sc.plant_rate_hz, sc.attitude_rate_hz, "attitude")
    rec_every = _ratio(sc.plant_rate_hz, sc.record_rate_hz, "record")

    m = sc.mass_kg
    J = np.array(sc.inertia_kgm2, dtype=float)
    f = sc.focal_px
    u0, n0 = sc.u0_px, sc.n0_px

    robust_pos = sc.controller == "gs-pd" and sc.robust_loops in ("both", "position")
    robust_att = sc.controller == "gs-pd" and sc.robust_loops in ("both", "attitude")
    m_bar = sc.nominal_mass_kg
    kP, kD, eps = sc.k_P, sc.k_D, sc.epsilon
    KP, KD = np.array(sc.K_P, dtype=float), np.array(sc.K_D, dtype=float)
    Keps = np.array(sc.K_eps_N, dtype=float)
    psi_d = sc.yaw_setpoint_rad
    tan_tilt = math.tan(sc.max_tilt_rad)
    kP_a, kD_a, eps_a = sc.k_P_att, sc.k_D_att, sc.epsilon_att
    KP_a, KD_a = np.array(sc.K_P_att, dtype=float), np.array(sc.K_D_att, dtype=float)
    Keps_a = np.array(sc.K_eps_att_Nm, dtype=float)
    J_bar = np.array(sc.nominal_inertia_kgm2, dtype=float)

    P0 = np.array(sc.target_points, dtype=float)  # (N, 3) at t = 0
    n_feat = len(P0)
    centroid0 = P0.mean(axis=0)
    r_max = float(np.max(np.linalg.norm(P0 - centroid0, axis=1)))
    z_d_true = f * r_max / (sc.sigma * sc.r_opt_px)
    target = _make_target(sc)
    dist = _make_disturbance(sc)

    # ---- plant: x = (xi, v, Phi, omega) as a (12,) array
    def deriv(x: np.ndarray, t: float, u1: float, tau: np.ndarray) -> np.ndarray:
        v, rpy, w = x[3:6], x[6:9], x[9:12]
        if abs(math.cos(rpy[1])) < MIN_COS_PITCH:
            raise SimulationStopped("singular_attitude", f"|cos pitch| ~ 0 at t = {t:.6f} s")
        F_d, tau_d = dist(t)
        dx = np.empty(12)
        dx[0:3] = v
        dx[3:6] = (-u1 * thrust_axis(rpy) + m * G * E3 + F_d) / m
        dx[6:9] = euler_rate_matrix(rpy) @ w
        dx[9:12] = (-cross3(w, J * w) + tau + tau_d) / J
        return dx

    def rk4(x: np.ndarray, t: float, u1: float, tau: np.ndarray) -> np.ndarray:
        h2 = 0.5 * dt
        k1 = deriv(x, t, u1, tau)
        k2 = deriv(x + h2 * k1, t + h2, u1, tau)
        k3 = deriv(x + h2 * k2, t + h2, u1, tau)
        k4 = deriv(x + dt * k3, t + dt, u1, tau)
        return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)

    # ---- outer loop: camera, metrology, velocity estimate, position loop
    def outer_loop(x: np.ndarray, gyro: np.ndarray, t: float):
        xi, v, rpy = x[0:3], x[3:6], x[6:9]
        offset, v_t = target(t)
        P = P0 + offset
        R = rotation(rpy)
        # (5) camera coordinates and their rate, row-wise: cP = R^T (P - xi)
        cP = (P - xi) @ R
        cP_dot = -np.cross(gyro, cP) + (v_t - v) @ R
        # a point is visible when cP_z > 0 (no field of view here); the visible subset is used
        # while at least 3 points are visible (docs/model.md §3 and §4.4)
        visible = cP[:, 2] > 0.0
        n_vis = int(np.count_nonzero(visible))
        if n_vis < 3:
            raise SimulationStopped("target_not_visible", f"{n_vis} < 3 features visible at t = {t:.6f} s")
        cP, cP_dot = cP[visible], cP_dot[visible]
        # (6) pixels and their exact derivative
        z = cP[:, 2]
        px = np.column_stack((f * cP[:, 0] / z + u0, f * cP[:, 1] / z + n0))
        px_dot = f * (cP_dot[:, :2] * z[:, None] - cP[:, :2] * cP_dot[:, 2:3]) / (z * z)[:, None]
        # (7) virtual plane: q = R_thetaphi p~, vp = f q_xy / q_z
        phi, theta, psi = rpy
        Rx, Ry = rot_x(phi), rot_y(theta)
        R_tp = Ry @ Rx
        p_t = np.column_stack((px[:, 0] - u0, px[:, 1] - n0, np.full(n_vis, f)))
        q = p_t @ R_tp.T
        if np.any(q[:, 2] <= 0.0):
            raise SimulationStopped("behind_camera", f"a feature ray is above the horizon at t = {t:.6f} s")
        vp = f * q[:, :2] / q[:, 2:3]
        # derivative of (7): q' = (dR/dphi phi' + dR/dtheta theta') p~ + R_thetaphi p~'
        euler_rates = euler_rate_matrix(rpy) @ gyro
        dR_tp = Ry @ d_rot_x(phi) * euler_rates[0] + d_rot_y(theta) @ Rx * euler_rates[1]
        p_t_dot = np.column_stack((px_dot, np.zeros(n_vis)))
        q_dot = p_t @ dR_tp.T + p_t_dot @ R_tp.T
        vp_dot = f * (q_dot[:, :2] * q[:, 2:3] - q[:, :2] * q_dot[:, 2:3]) / (q[:, 2:3] ** 2)
        # altimeter: height of the camera above the target plane
        h = float(P[:, 2].mean() - xi[2])
        if not h > 0.0:
            raise SimulationStopped("ground_contact", f"height {h} <= 0 at t = {t:.6f} s")
        # (8)-(13) metrology
        vp_g = vp.mean(axis=0)
        radius = float(np.max(np.linalg.norm(vp - vp_g, axis=1)))
        rho = np.array([h * vp_g[0] / f, h * vp_g[1] / f, h])
        c_psi, s_psi = math.cos(psi), math.sin(psi)
        z_d = h * radius / (sc.sigma * sc.r_opt_px)
        e_h = h - z_d
        d_xi = np.array([-(c_psi * rho[0] - s_psi * rho[1]), -(s_psi * rho[0] + c_psi * rho[1]), -e_h])
        # (14)-(16) least-squares relative velocity, in V then rotated to I
        L_v = np.zeros((2 * n_vis, 3))
        L_v[0::2, 0] = -f / h
        L_v[1::2, 1] = -f / h
        L_v[0::2, 2] = vp[:, 0] / h
        L_v[1::2, 2] = vp[:, 1] / h
        L_psi = np.column_stack((vp[:, 1], -vp[:, 0])).reshape(-1)
        b = vp_dot.reshape(-1) - L_psi * euler_rates[2]
        dv_V, _, rank, sv = np.linalg.lstsq(L_v, b, rcond=sc.rank_tol)
        if rank < 3:
            raise SimulationStopped("rank_deficient", f"L_v rank {rank} at t = {t:.6f} s (sv {sv})")
        d_v = rot_z(psi) @ dv_V
        # (20)-(23) position loop, u = -F
        s = kP * d_xi + kD * d_v
        n_vec, inside = switching(s, eps)
        F = -m_bar * G * E3 - m_bar * KP * d_xi - m_bar * KD * d_v
        if robust_pos:
            F = F - Keps * n_vec
        u = -F
        # limits before (43): u_z >= min_vertical, tilt on the horizontal part, |u| <= max thrust
        u[2] = max(u[2], sc.min_vertical_N)
        h_norm = math.hypot(u[0], u[1])
        h_max = u[2] * tan_tilt
        if h_norm > h_max:
            u[0:2] *= h_max / h_norm
        u_norm = float(np.linalg.norm(u))
        if u_norm > sc.max_thrust_N:
            u *= sc.max_thrust_N / u_norm
            u_norm = sc.max_thrust_N
        # (43) thrust and attitude set-point
        u1 = u_norm
        phi_d = math.asin((u[0] * math.sin(psi_d) - u[1] * math.cos(psi_d)) / u1)
        theta_d = math.atan2(u[0] * math.cos(psi_d) + u[1] * math.sin(psi_d), u[2])
        return {
            "thrust": u1,
            "attitude_cmd": np.array([phi_d, theta_d, psi_d]),
            "rel_position_est": d_xi,
            "rel_velocity_est": d_v,
            "features_px": _scatter(px, visible),
            "virtual_features_px": _scatter(vp, visible),
            "centroid_px": vp_g,
            "radius_px": radius,
            "switching_outer": inside,
        }

    # ---- inner loop (44)-(45)
    def attitude_loop(rpy: np.ndarray, gyro: np.ndarray, cmd: np.ndarray):
        d_phi = rpy - cmd
        d_phi[2] = wrap_pi(d_phi[2])
        d_w = gyro  # omega_d = 0
        s = kP_a * d_phi + kD_a * d_w
        n_vec, inside = switching(s, eps_a)
        tau = cross3(gyro, J_bar * gyro) - KP_a * (J_bar * d_phi) - KD_a * (J_bar * d_w)
        if robust_att:
            tau = tau - Keps_a * n_vec
        tau = np.clip(tau, -sc.max_torque_Nm, sc.max_torque_Nm)
        return tau, inside

    # ---- record buffers
    n_rec = n_steps // rec_every + 1
    vec_keys = (
        "position",
        "velocity",
        "attitude",
        "body_rates",
        "target_position",
        "target_velocity",
        "rel_position_est",
        "rel_position_true",
        "rel_velocity_est",
        "rel_velocity_true",
        "torque",
        "attitude_cmd",
    )
    rec: dict[str, Any] = {key: np.full((n_rec, 3), np.nan) for key in vec_keys}
    rec["t"] = np.full(n_rec, np.nan)
    rec["thrust"] = np.full(n_rec, np.nan)
    rec["radius_px"] = np.full(n_rec, np.nan)
    rec["height_error"] = np.full(n_rec, np.nan)
    rec["centroid_px"] = np.full((n_rec, 2), np.nan)
    rec["features_px"] = np.full((n_rec, n_feat, 2), np.nan)
    rec["virtual_features_px"] = np.full((n_rec, n_feat, 2), np.nan)
    rec["switching_outer"] = np.zeros(n_rec, dtype=bool)
    rec["switching_inner"] = np.zeros(n_rec, dtype=bool)

    # ---- initial state
    x = np.concatenate(
        [
            np.array(sc.initial_position, dtype=float),
            np.array(sc.initial_velocity, dtype=float),
            np.array(sc.initial_attitude, dtype=float),
            np.array(sc.initial_body_rates, dtype=float),
        ]
    )
    x[6] = wrap_pi(x[6])
    x[8] = wrap_pi(x[8])

    outer: dict[str, Any] | None = None
    tau = np.zeros(3)
    inner_inside = False
    status, message = "ok", "completed"
    i_rec = 0
    k = 0
    t0 = time.perf_counter()
    try:
        for k in range(n_steps + 1):
            t = k * dt
            gyro = x[9:12].copy()  # (1) gyro, noise-free
            if k % cam_every == 0:  # (2) camera, estimator, position loop
                outer = outer_loop(x, gyro, t)
            if k % att_every == 0:  # (3) attitude loop
                tau, inner_inside = attitude_loop(x[6:9].copy(), gyro, outer["attitude_cmd"])
            if k % rec_every == 0:  # (4) record
                offset, v_t = target(t)
                tgt = centroid0 + offset
                desired = tgt - z_d_true * E3
                rec["t"][i_rec] = t
                rec["position"][i_rec] = x[0:3]
                rec["velocity"][i_rec] = x[3:6]
                rec["attitude"][i_rec] = x[6:9]
                rec["body_rates"][i_rec] = x[9:12]
                rec["target_position"][i_rec] = tgt
                rec["target_velocity"][i_rec] = v_t
                rec["rel_position_true"][i_rec] = x[0:3] - desired
                rec["rel_velocity_true"][i_rec] = x[3:6] - v_t
                rec["height_error"][i_rec] = (tgt[2] - x[2]) - z_d_true
                rec["torque"][i_rec] = tau
                rec["switching_inner"][i_rec] = inner_inside
                for key in (
                    "thrust",
                    "attitude_cmd",
                    "rel_position_est",
                    "rel_velocity_est",
                    "features_px",
                    "virtual_features_px",
                    "centroid_px",
                    "radius_px",
                    "switching_outer",
                ):
                    rec[key][i_rec] = outer[key]
                i_rec += 1
            if k == n_steps:
                break
            x = rk4(x, t, outer["thrust"], tau)  # (5) plant
            if not np.all(np.isfinite(x)):
                raise SimulationStopped("diverged", f"non-finite state at t = {(k + 1) * dt:.6f} s")
            x[6] = wrap_pi(x[6])
            x[8] = wrap_pi(x[8])
    except SimulationStopped as stop:
        status, message = stop.status, str(stop)
    elapsed = time.perf_counter() - t0

    out = {key: value[:i_rec] for key, value in rec.items()}
    out.update(desired_height=z_d_true, status=status, message=message, steps=k, elapsed_s=elapsed)
    return out


if __name__ == "__main__":
    from uavtrack import presets

    res = simulate_numpy(presets.hover(duration_s=5.0))
    print(
        f"{res['steps']} plant steps in {res['elapsed_s']:.3f} s: {res['steps'] / res['elapsed_s']:.0f} steps/s"
    )

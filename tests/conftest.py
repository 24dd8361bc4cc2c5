"""Shared fixtures and an independent NumPy reference for the uavtrack test suite.

Nothing in the reference below calls uavtrack: it re-derives docs/model.md (§1, §3, §4) from
scratch so that the tests compare the library against physics, not against itself.

The reference lives in the session fixture ``ref`` (tests are imported with
``--import-mode=importlib``, so they cannot import this module by name).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

# Paper camera (docs/model.md §3 / Table 1).
F_PX = 213.0
WIDTH_PX = 160.0
HEIGHT_PX = 120.0
U0_PX = 80.0
N0_PX = 60.0

# Paper targets (docs/model.md §7).
RECTANGLE = np.array([[0.2, 0.25, 0.0], [-0.2, 0.25, 0.0], [-0.2, -0.25, 0.0], [0.2, -0.25, 0.0]])
IRREGULAR = np.array(
    [
        [0.25, -0.05, 0.0],
        [0.10, 0.20, 0.0],
        [-0.20, 0.15, 0.0],
        [-0.25, -0.10, 0.0],
        [-0.10, -0.20, 0.0],
        [0.15, -0.15, 0.0],
    ]
)
# The paper's desired height for the rectangle, r_opt = 40 px, sigma = 1 (docs/model.md §4.4).
PAPER_Z_D = 213.0 * math.hypot(0.2, 0.25) / 40.0  # 1.70483... m


# --- rotations -----------------------------------------------------------------------------


def rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def euler_to_r(rpy) -> np.ndarray:
    """R_IB = Rz(yaw) Ry(pitch) Rx(roll): body -> NED."""
    roll, pitch, yaw = (float(a) for a in rpy)
    return rz(yaw) @ ry(pitch) @ rx(roll)


def r_to_euler(R: np.ndarray) -> np.ndarray:
    """ZYX Euler angles of R (away from the singularity)."""
    pitch = math.asin(max(-1.0, min(1.0, -R[2, 0])))
    roll = math.atan2(R[2, 1], R[2, 2])
    yaw = math.atan2(R[1, 0], R[0, 0])
    return np.array([roll, pitch, yaw])


def skew(w) -> np.ndarray:
    x, y, z = (float(a) for a in w)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def expm_so3(w, t: float) -> np.ndarray:
    """Rodrigues: expm(skew(w) t)."""
    w = np.asarray(w, dtype=float)
    phi = w * t
    angle = float(np.linalg.norm(phi))
    K = skew(phi)
    if angle < 1e-12:
        return np.eye(3) + K + 0.5 * K @ K
    return np.eye(3) + math.sin(angle) / angle * K + (1.0 - math.cos(angle)) / angle**2 * (K @ K)


def attitude_at(R0: np.ndarray, omega_b, t: float) -> np.ndarray:
    """Attitude after rotating with constant body rates for t seconds: R0 expm(skew(w) t)."""
    return R0 @ expm_so3(omega_b, t)


def unwrap_close(a: np.ndarray, ref_angles: np.ndarray) -> np.ndarray:
    """Shift angles by multiples of 2 pi to lie near ref_angles (for finite differences)."""
    return ref_angles + (a - ref_angles + np.pi) % (2 * np.pi) - np.pi


# --- cameras ------------------------------------------------------------------------------


def camera_points(P_I: np.ndarray, xi: np.ndarray, R: np.ndarray) -> np.ndarray:
    """cP = R^T (P - xi), row-wise."""
    return (np.atleast_2d(P_I) - np.asarray(xi, dtype=float)) @ R


def pinhole(p_C: np.ndarray, f=F_PX, u0=U0_PX, n0=N0_PX) -> np.ndarray:
    """Pixels (u, n) = (f x/z + u0, f y/z + n0), row-wise."""
    p_C = np.atleast_2d(p_C)
    return np.column_stack((f * p_C[:, 0] / p_C[:, 2] + u0, f * p_C[:, 1] / p_C[:, 2] + n0))


def image_of(P_I, xi, rpy, f=F_PX, u0=U0_PX, n0=N0_PX) -> np.ndarray:
    return pinhole(camera_points(P_I, xi, euler_to_r(rpy)), f, u0, n0)


def level_camera_image(P_I, xi, yaw, f=F_PX) -> np.ndarray:
    """Centred image of an independent level camera turned by yaw only (the virtual camera)."""
    p_V = camera_points(P_I, xi, rz(yaw))
    return np.column_stack((f * p_V[:, 0] / p_V[:, 2], f * p_V[:, 1] / p_V[:, 2]))


def virtual_from_pixels(px, roll, pitch, f=F_PX, u0=U0_PX, n0=N0_PX) -> np.ndarray:
    """Eq. (7): q = Ry(pitch) Rx(roll) [u - u0, n - n0, f]; v = f q_xy / q_z."""
    px = np.atleast_2d(px)
    p_t = np.column_stack((px[:, 0] - u0, px[:, 1] - n0, np.full(len(px), f)))
    q = p_t @ (ry(pitch) @ rx(roll)).T
    return f * q[:, :2] / q[:, 2:3]


def w_matrix(rpy) -> np.ndarray:
    """W(Phi) of eq. (3), written out from docs/model.md."""
    phi, theta = float(rpy[0]), float(rpy[1])
    sp, cp, ct, tt = math.sin(phi), math.cos(phi), math.cos(theta), math.tan(theta)
    return np.array([[1.0, sp * tt, cp * tt], [0.0, cp, -sp], [0.0, sp / ct, cp / ct]])


# --- random scenes ------------------------------------------------------------------------


def random_rpy(rng: np.random.Generator, max_tilt: float) -> np.ndarray:
    return np.array(
        [
            rng.uniform(-max_tilt, max_tilt),
            rng.uniform(-max_tilt, max_tilt),
            rng.uniform(-np.pi, np.pi),
        ]
    )


def random_flat_target(rng: np.random.Generator, n: int, centre_radius: float = 0.5):
    """n points on the ground (z = 0) scattered around a random centre."""
    centre = rng.uniform(-centre_radius, centre_radius, size=2)
    pts = np.zeros((n, 3))
    pts[:, :2] = centre + rng.uniform(-0.4, 0.4, size=(n, 2))
    return pts


def random_position_above(rng: np.random.Generator, target: np.ndarray, h_range=(1.2, 4.0)):
    """A UAV position above the target plane whose rays to the target stay well below the
    horizon for tilts up to ~0.4 rad (horizontal offset <= 0.5 h)."""
    h = rng.uniform(*h_range)
    centroid = target[:, :2].mean(axis=0)
    offset = rng.uniform(-0.35 * h, 0.35 * h, size=2)
    return np.array([centroid[0] + offset[0], centroid[1] + offset[1], -h])


@pytest.fixture(scope="session")
def ref() -> SimpleNamespace:
    """The independent NumPy reference (see module docstring)."""
    return SimpleNamespace(
        F_PX=F_PX,
        WIDTH_PX=WIDTH_PX,
        HEIGHT_PX=HEIGHT_PX,
        U0_PX=U0_PX,
        N0_PX=N0_PX,
        RECTANGLE=RECTANGLE,
        IRREGULAR=IRREGULAR,
        PAPER_Z_D=PAPER_Z_D,
        rx=rx,
        ry=ry,
        rz=rz,
        euler_to_r=euler_to_r,
        r_to_euler=r_to_euler,
        skew=skew,
        expm_so3=expm_so3,
        attitude_at=attitude_at,
        unwrap_close=unwrap_close,
        camera_points=camera_points,
        pinhole=pinhole,
        image_of=image_of,
        level_camera_image=level_camera_image,
        virtual_from_pixels=virtual_from_pixels,
        w_matrix=w_matrix,
        random_rpy=random_rpy,
        random_flat_target=random_flat_target,
        random_position_above=random_position_above,
    )


@pytest.fixture
def rng(request) -> np.random.Generator:
    """A seeded generator, distinct per test (stable across runs)."""
    seed = sum(ord(c) * (i + 1) for i, c in enumerate(request.node.nodeid)) % (2**32)
    return np.random.default_rng(seed)

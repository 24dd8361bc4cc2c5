"""Rendered camera frames: a textured ground plane and a planar target through the pinhole camera.

The scene (docs/model.md §11): the ground plane z = 0 (NED) carries a seeded, periodic,
multi-scale grey texture; the target is a polygon on the same plane (any N x 3 points with
z = 0, e.g. :data:`uavtrack.RECTANGLE`), translated by the target's position, with its own
texture and a contrast against the ground. The camera is the one of docs/model.md §3: frame
C = body frame B (forward-right-down), image axis u along X_b, n along Y_b, pixels
u = f x/z + u0, n = f y/z + n0. A pixel (u, n) sees the ground point of the ray
c = [(u-u0)/f, (n-n0)/f, 1], d = R c, P = xi + (h/d_z) d: an exact plane homography.

Pixel convention. ``image[row, col]`` covers u in [col, col + 1) and n in [row, row + 1): its
centre is (u, n) = (col + 0.5, row + 0.5), and the image spans [0, W] x [0, H], which is the
region ``uavtrack.observe`` calls inside the image. Row = n, column = u, as in ``features_px``
(u, n). (OpenCV puts pixel centres on integers: x_cv = u - 0.5, y_cv = n - 0.5. A camera
calibrated with OpenCV, principal point (cx, cy), has u0 = cx + 0.5, n0 = cy + 0.5.)

Anti-aliasing: the textures are sampled from a mip level matched to the ground footprint of a
pixel at the image centre; each pixel gets the area of its square covered by the target
(exactly, from its distance to the edges, for a convex target; by ``supersample`` x
``supersample`` sub-pixels otherwise). Frame effects, in this order: motion blur (the clean
image averaged over poses spread over ``exposure_time_s`` centred on t), exposure (a gain on
every grey level), Gaussian sensor noise (``noise_std`` grey levels, a window of a seeded bank
of normal samples chosen by (seed, t): the same seed and time give the same frame), rounding and
saturation to uint8.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from uavtrack import _core
from uavtrack.scenario import RECTANGLE
from uavtrack.vision._texture import band_noise, cached_mipmap

__all__ = ["RenderParams", "Renderer", "render"]


@dataclass(frozen=True)
class RenderParams:
    """How the scene looks and how the sensor degrades it. Grey levels are 0-255."""

    seed: int = 0
    """Seed of the textures and of the sensor noise (non-negative)."""
    ground_mean: float = 90.0
    """Mean grey level of the ground."""
    ground_std: float = 22.0
    """Standard deviation of the ground texture (grey levels)."""
    ground_scales_m: tuple[float, ...] = (0.02, 0.06, 0.2, 0.6)
    """Feature sizes of the ground noise octaves (m), equal weights."""
    ground_patch_weight: float = 0.5
    """Weight (0-1) of sharp-edged patches (corners for the ground tracker) in the texture."""
    ground_patch_scale_m: float = 0.05
    """Size of the sharp-edged patches (m)."""
    ground_texel_m: float = 0.008
    """Ground texture resolution (m per texel)."""
    ground_tile_texels: int = 1024
    """Side of the periodic ground tile (texels, a power of two); it repeats every tile*texel m."""
    target_contrast: float = 110.0
    """Target mean grey level minus the ground's (negative: a dark target)."""
    target_texture_std: float = 8.0
    """Standard deviation of the target's own texture (grey levels)."""
    target_texture_scale_m: float = 0.02
    """Feature size of the target texture (m)."""
    target_texel_m: float = 0.004
    """Target texture resolution (m per texel)."""
    noise_std: float = 2.0
    """Sensor noise, standard deviation per pixel and frame (grey levels), >= 0."""
    exposure: float = 1.0
    """Gain on every grey level (illumination or exposure), > 0; ``render(exposure=...)``
    overrides it per frame."""
    exposure_time_s: float = 0.0
    """Motion blur: the frame integrates the scene over this time centred on t (s), >= 0."""
    max_blur_samples: int = 16
    """Most sub-frames averaged for motion blur (one per half pixel of image motion)."""
    antialias: str = "exact"
    """Anti-aliasing of the target outline: "exact" (each pixel's covered area, from its distance
    to the edges; convex targets, else "supersample") or "supersample"."""
    supersample: int = 4
    """Sub-pixels per pixel side of ``antialias="supersample"`` (1 = none), 1-16."""
    mipmap: bool = True
    """Anti-aliasing of the textures by mip levels (False: always the finest level)."""
    sky: float = 200.0
    """Grey level of pixels at or above the horizon."""

    def validate(self) -> None:
        """Raise ValueError naming the first invalid field and its value."""
        # every check is evaluated before the first failure is reported
        results = [(name, check(getattr(self, name)), requirement) for name, check, requirement in _CHECKS]
        for name, ok, requirement in results:
            if not ok:
                raise ValueError(f"RenderParams.{name} must be {requirement}, got {getattr(self, name)!r}")


def _finite(x: Any) -> bool:
    try:
        return bool(np.isfinite(float(x)))
    except (TypeError, ValueError):
        return False


def _is_int(x: Any) -> bool:
    return isinstance(x, (int, np.integer))


def _int_in(lo: int, hi: int) -> Any:
    return lambda x: _is_int(x) and lo <= x <= hi


def _nonneg(x: Any) -> bool:
    return _finite(x) and x >= 0


def _positive(x: Any) -> bool:
    return _finite(x) and x > 0


def _power_of_two_tile(x: Any) -> bool:
    return _is_int(x) and 16 <= x <= 8192 and (x & (x - 1)) == 0


# RenderParams.validate: (field, check, requirement), in the order they are reported
_CHECKS: tuple[tuple[str, Any, str], ...] = (
    ("seed", lambda x: _is_int(x) and not isinstance(x, bool) and x >= 0, "a non-negative integer"),
    ("ground_std", _nonneg, ">= 0"),
    ("ground_patch_weight", lambda x: _finite(x) and 0 <= x <= 1, "in [0, 1]"),
    ("ground_patch_scale_m", _positive, "> 0"),
    ("ground_texel_m", _positive, "> 0"),
    ("ground_tile_texels", _power_of_two_tile, "a power of two in [16, 8192]"),
    ("ground_scales_m", lambda x: all(_finite(s) and s > 0 for s in x), "positive lengths"),
    ("target_texture_std", _nonneg, ">= 0"),
    ("target_texture_scale_m", _positive, "> 0"),
    ("target_texel_m", _positive, "> 0"),
    ("noise_std", _nonneg, ">= 0"),
    ("exposure", _positive, "> 0"),
    ("exposure_time_s", _nonneg, ">= 0"),
    ("max_blur_samples", _int_in(2, 256), "an integer in [2, 256]"),
    ("supersample", _int_in(1, 16), "an integer in [1, 16]"),
    ("antialias", lambda x: x in ("exact", "supersample"), '"exact" or "supersample"'),
    ("ground_mean", _finite, "finite"),
    ("target_contrast", _finite, "finite"),
    ("sky", _finite, "finite"),
)


def _vector(value: Any, name: str, size: int = 3) -> np.ndarray:
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be {size} real numbers, got {value!r}") from None
    if v.shape != (size,):
        raise ValueError(f"{name} must have shape ({size},), got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{name} must be finite, got {v.tolist()}")
    return v


def _rotation_step(omega_B: np.ndarray, dt: float) -> np.ndarray:
    """exp([omega]x dt): the body rotation over dt at constant body rates (Rodrigues)."""
    w = omega_B * dt
    angle = float(np.linalg.norm(w))
    if angle < 1e-12:
        return np.eye(3)
    k = w / angle
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * kx + (1.0 - math.cos(angle)) * (kx @ kx)


class Renderer:
    """Renders grey frames of the target on textured ground.

    ``Renderer(camera=uavtrack.Camera(), target_points=uavtrack.RECTANGLE, **options)`` where
    the options are the fields of :class:`RenderParams`. The textures are built once per seed
    and parameter set (a fraction of a second, cached); each :meth:`render` then takes well
    under a millisecond at 160 x 120.
    """

    def __init__(
        self,
        camera: _core.Camera | None = None,
        target_points: Any = RECTANGLE,
        params: RenderParams | None = None,
        **options: Any,
    ) -> None:
        self.camera = _core.Camera() if camera is None else camera
        if not isinstance(self.camera, _core.Camera):
            raise TypeError(f"camera must be a uavtrack.Camera, got {type(self.camera).__name__}")
        self.camera.validate()
        base = RenderParams() if params is None else params
        unknown = set(options) - {f.name for f in dataclasses.fields(RenderParams)}
        if unknown:
            raise TypeError(f"unknown Renderer option(s): {', '.join(sorted(unknown))}")
        self.params = dataclasses.replace(base, **options)
        self.params.validate()
        self.width, self.height = _image_size(self.camera)
        pts = np.asarray(target_points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3 or pts.shape[0] < 3:
            raise ValueError(f"target_points must be an (N, 3) array with N >= 3, got shape {pts.shape}")
        if not np.all(np.isfinite(pts)) or np.any(np.abs(pts[:, 2]) > 1e-9):
            raise ValueError("target_points must be finite points on the ground plane z = 0")
        self.target_points = pts
        self._convex = _is_convex(pts[:, :2])
        p = self.params
        f = float(self.camera.focal_px)
        self._K = np.array([[f, 0.0, self.camera.u0_px], [0.0, f, self.camera.n0_px], [0.0, 0.0, 1.0]])
        self._Kinv = np.linalg.inv(self._K)
        # OpenCV pixel (x, y) -> (u, n) = (x + 0.5, y + 0.5)
        self._A = np.array([[1.0, 0.0, 0.5], [0.0, 1.0, 0.5], [0.0, 0.0, 1.0]])
        # The ground mip levels, each padded periodically by the image's largest extent in texels
        # at its level (the level is chosen for 1-2 texels per pixel): with the image centre
        # moved into the tile, warpPerspective then never needs its slow wrapped border.
        self._pad = 2 * max(self.width, self.height) + 8
        self._ground = cached_mipmap(
            int(p.seed),
            int(p.ground_tile_texels),
            float(p.ground_texel_m),
            tuple(float(s) for s in p.ground_scales_m),
            float(p.ground_mean),
            float(p.ground_std),
            float(p.ground_patch_weight),
            float(p.ground_patch_scale_m),
            8 if p.mipmap else 0,
            self._pad,
        )
        self._target_tex, self._target_origin = self._target_texture()
        self._grid: tuple[np.ndarray, np.ndarray] | None = None
        self._noise_bank: np.ndarray | None = None

    # -- geometry ------------------------------------------------------------------------------
    def ground_to_pixel(self, position: Any, rpy: Any) -> np.ndarray:
        """The 3 x 3 homography from a ground point (x, y, 1) (NED, z = 0) to pixel
        (u, n, 1) (homogeneous), K Rᵀ [e1, e2, -xi]: docs/model.md §3 eqs. (5)-(6) on z = 0."""
        xi = _vector(position, "position")
        R = _core.rotation_from_euler(_vector(rpy, "rpy"))
        return self._ground_to_pixel(xi, R)

    def _ground_to_pixel(self, xi: np.ndarray, R: np.ndarray) -> np.ndarray:
        N = np.array([[1.0, 0.0, -xi[0]], [0.0, 1.0, -xi[1]], [0.0, 0.0, -xi[2]]])
        return self._K @ R.T @ N

    def _pixel_to_ground(self, xi: np.ndarray, R: np.ndarray) -> np.ndarray:
        """(u, n, 1) -> ground (x, y, w) with w = d_z > 0 below the horizon (N^-1 R K^-1)."""
        h = -xi[2]
        Ninv = np.array([[1.0, 0.0, xi[0] / h], [0.0, 1.0, xi[1] / h], [0.0, 0.0, 1.0 / h]])
        return Ninv @ R @ self._Kinv

    def target_corners_px(
        self, position: Any, rpy: Any, target_position: Any = (0.0, 0.0, 0.0)
    ) -> np.ndarray:
        """Pixels (u, n) of the target's points (N x 2) through the renderer's homography; NaN rows
        for points at or above the horizon."""
        xi = _vector(position, "position")
        R = _core.rotation_from_euler(_vector(rpy, "rpy"))
        return self._corners(self._ground_to_pixel(xi, R), _vector(target_position, "target_position"))

    def _corners(self, G2P: np.ndarray, offset: np.ndarray) -> np.ndarray:
        hom = (self.target_points[:, :2] + offset[:2]) @ G2P[:, :2].T + G2P[:, 2]
        out = hom[:, :2] / hom[:, 2:3]
        out[hom[:, 2] <= 1e-12] = np.nan
        return out

    # -- rendering -----------------------------------------------------------------------------
    def render(
        self,
        position: Any,
        rpy: Any,
        target_position: Any = (0.0, 0.0, 0.0),
        t: float = 0.0,
        *,
        velocity: Any = (0.0, 0.0, 0.0),
        body_rates: Any = (0.0, 0.0, 0.0),
        target_velocity: Any = (0.0, 0.0, 0.0),
        exposure: float | None = None,
        hide_target: bool = False,
    ) -> np.ndarray:
        """One grey frame, uint8 (H, W) with H = camera.height_px, W = camera.width_px.

        :param position: camera (= body) position xi, NED (m); position[2] < 0 (above ground)
        :param rpy: attitude, ZYX Euler (roll, pitch, yaw) (rad)
        :param target_position: translation of the target's points, NED (m); z ignored
        :param t: frame time (s), the middle of the exposure; seeds the sensor noise with the seed
        :param velocity: camera velocity, NED (m/s) (motion blur only)
        :param body_rates: body rates, FRD (rad/s) (motion blur only)
        :param target_velocity: target velocity, NED (m/s) (motion blur only)
        :param exposure: gain for this frame (default ``params.exposure``), > 0
        :param hide_target: render the ground only (an occluded or absent target)
        """
        p = self.params
        xi = _vector(position, "position")
        if xi[2] >= 0:
            raise ValueError(
                f"position[2] must be < 0 (the camera above the ground plane z = 0), got {xi[2]!r}"
            )
        rpy_v = _vector(rpy, "rpy")
        offset = _vector(target_position, "target_position")
        if not _finite(t):
            raise ValueError(f"t must be finite, got {t!r}")
        gain = p.exposure if exposure is None else exposure
        if not (_finite(gain) and float(gain) > 0):
            raise ValueError(f"exposure must be > 0, got {exposure!r}")
        R = _core.rotation_from_euler(rpy_v)
        if p.exposure_time_s > 0:
            v = _vector(velocity, "velocity")
            w = _vector(body_rates, "body_rates")
            vt = _vector(target_velocity, "target_velocity")
            img = self._blurred(xi, R, offset, v, w, vt, hide_target)
        else:
            img = self._radiance(xi, R, offset, hide_target)
        # exposure gain, noise, rounding and saturation to uint8 in one pass
        noise = self._noise(float(t)) if p.noise_std > 0 else np.zeros_like(img)
        return cv2.addWeighted(img, float(gain), noise, float(p.noise_std), 0.0, dtype=cv2.CV_8U)

    __call__ = render

    def _noise(self, t: float) -> np.ndarray:
        """The frame's unit noise: a window of a seeded bank of standard normal samples, at an offset
        hashed from (seed, t) (the same frame time gives the same noise in any call order;
        drawing 19 200 fresh normals would cost more than the rest of the frame)."""
        n = self.width * self.height
        if self._noise_bank is None:
            rng = np.random.default_rng([int(self.params.seed), 0x5EED])
            self._noise_bank = rng.standard_normal(max(16 * n, 1 << 20), dtype=np.float32)
        t_key = round(t * 1e9) & _MASK64
        offset = _splitmix64(_splitmix64(int(self.params.seed)) ^ t_key) % (len(self._noise_bank) - n)
        return self._noise_bank[offset : offset + n].reshape(self.height, self.width)

    def _blurred(self, xi, R, offset, v, w, vt, hide_target) -> np.ndarray:
        p = self.params
        half = 0.5 * p.exposure_time_s
        poses = []
        for tau in (-half, half):
            Rt = R @ _rotation_step(w, tau)
            poses.append((xi + v * tau, Rt, offset + vt * tau))
        # image motion over the exposure: of the target's corners and of the ground points seen
        # at the image corners at mid-exposure
        G0, G1 = (self._ground_to_pixel(x, Rt) for x, Rt, _ in poses)
        c0, c1 = self._corners(G0, poses[0][2]), self._corners(G1, poses[1][2])
        g = np.array([[0, 0, 1], [self.width, 0, 1], [0, self.height, 1], [self.width, self.height, 1.0]])
        g = g @ self._pixel_to_ground(xi, R).T
        g = g[g[:, 2] > 1e-9]
        a, b = g @ G0.T, g @ G1.T
        with np.errstate(divide="ignore", invalid="ignore"):
            moves = np.concatenate(
                [
                    np.linalg.norm(c1 - c0, axis=1),
                    np.linalg.norm(a[:, :2] / a[:, 2:3] - b[:, :2] / b[:, 2:3], axis=1),
                ]
            )
        motion = float(np.max(moves[np.isfinite(moves)], initial=0.0))
        n = int(min(p.max_blur_samples, max(2, math.ceil(motion / 0.5) + 1)))
        acc = np.zeros((self.height, self.width), np.float32)
        for k in range(n):
            tau = -half + p.exposure_time_s * (k + 0.5) / n
            acc += self._radiance(xi + v * tau, R @ _rotation_step(w, tau), offset + vt * tau, hide_target)
        acc *= np.float32(1.0 / n)
        return acc

    def _radiance(self, xi: np.ndarray, R: np.ndarray, offset: np.ndarray, hide_target: bool) -> np.ndarray:
        """The clean image (float32 grey levels) before exposure and noise."""
        p = self.params
        W, H = self.width, self.height
        P2G = self._pixel_to_ground(xi, R) @ self._A  # OpenCV pixel -> ground (x, y, w)
        level, scale = self._mip_level(self._ground, p.ground_texel_m, P2G)
        tile, size = self._ground[level], self._ground[level].shape[0] - 2 * self._pad
        M = P2G.copy()
        M[:2] *= 1.0 / (p.ground_texel_m * scale)
        c = M @ [(W - 1) / 2, (H - 1) / 2, 1.0]
        if c[2] > 1e-9:  # shift by whole periods: the image centre into the tile, past the padding
            M[:2] += np.outer(self._pad - size * np.floor(c[:2] / c[2] / size), M[2])
        else:
            M[:2] += self._pad * M[2]
        img = cv2.warpPerspective(
            tile, M, (W, H), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP, borderMode=cv2.BORDER_WRAP
        )
        g, h, i = P2G[2].tolist()
        if min(i, g * (W - 1) + i, h * (H - 1) + i, g * (W - 1) + h * (H - 1) + i) <= 1e-9:  # horizon in view
            if self._grid is None:
                self._grid = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))
            gx, gy = self._grid
            img[P2G[2, 0] * gx + P2G[2, 1] * gy + P2G[2, 2] <= 1e-9] = p.sky
        if not hide_target:
            self._draw_target(img, xi, R, offset, P2G)
        return img

    def _mip_level(
        self,
        mips: tuple[np.ndarray, ...],
        texel_m: float,
        P2G: np.ndarray,
        at: tuple[float, float] | None = None,
    ) -> tuple[int, float]:
        """The mip level whose texels match the ground footprint of a pixel at ``at`` (OpenCV
        pixel; default the image centre), and its scale 2**level."""
        if len(mips) == 1:
            return 0, 1.0
        x, y = ((self.width - 1) / 2, (self.height - 1) / 2) if at is None else at
        (a, b, c), (d, e, f), (g, h, i) = P2G.tolist()
        pts = []
        for px, py in ((x, y), (x + 1, y), (x, y + 1)):
            w = g * px + h * py + i
            if w <= 1e-12:
                return len(mips) - 1, float(2 ** (len(mips) - 1))
            pts.append(((a * px + b * py + c) / w, (d * px + e * py + f) / w))
        (u0, v0), (u1, v1), (u2, v2) = pts
        footprint = (
            math.sqrt(abs((u1 - u0) * (v2 - v0) - (v1 - v0) * (u2 - u0))) / texel_m
        )  # texels per pixel
        level = min(len(mips) - 1, math.floor(math.log2(footprint))) if footprint > 1 else 0
        return level, float(2**level)

    def _target_texture(self) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
        p = self.params
        lo = self.target_points[:, :2].min(axis=0) - 0.05
        hi = self.target_points[:, :2].max(axis=0) + 0.05
        size = 1 << max(4, math.ceil(math.log2(max(hi - lo) / p.target_texel_m)))
        rng = np.random.default_rng([int(p.seed), 0x7A6E7])
        field = band_noise(rng, size, p.target_texture_scale_m / p.target_texel_m)
        tile = (p.ground_mean + p.target_contrast + p.target_texture_std * field).astype(np.float32)
        mips = [tile]
        if p.mipmap:
            while mips[-1].shape[0] >= 16 and len(mips) < 8:
                mips.append(cv2.pyrDown(mips[-1], borderType=cv2.BORDER_REFLECT))
        return tuple(mips), lo

    def _draw_target(
        self, img: np.ndarray, xi: np.ndarray, R: np.ndarray, offset: np.ndarray, P2G: np.ndarray
    ) -> None:
        p = self.params
        W, H = self.width, self.height
        uv = self._corners(self._ground_to_pixel(xi, R), offset)
        if not np.all(np.isfinite(uv)):
            return  # part of the target at or above the horizon: not drawn
        us, ns = uv[:, 0].tolist(), uv[:, 1].tolist()
        x0, y0 = max(0, math.floor(min(us)) - 1), max(0, math.floor(min(ns)) - 1)
        x1, y1 = min(W, math.ceil(max(us)) + 1), min(H, math.ceil(max(ns)) + 1)
        if x1 <= x0 or y1 <= y0:
            return
        w, h = x1 - x0, y1 - y0
        if self._convex and p.antialias == "exact":
            cover = _convex_coverage([(u - x0, n - y0) for u, n in zip(us, ns)], w, h)
        else:
            cover = _supersampled_coverage(
                [(u - x0, n - y0) for u, n in zip(us, ns)], w, h, int(p.supersample)
            )
        # ROI pixel -> target-local ground point (x - x_t, y - y_t) -> texel
        local = P2G.copy()
        local[:, 2] += x0 * local[:, 0] + y0 * local[:, 1]
        local[:2] -= np.outer(offset[:2] + self._target_origin, local[2])
        mips = self._target_tex
        level, scale = self._mip_level(mips, p.target_texel_m, local, at=((w - 1) / 2, (h - 1) / 2))
        # level-L texel j is centred on level-0 coordinate 2**L j (pyrDown), i.e. on origin + step j
        local[:2] *= 1.0 / (p.target_texel_m * scale)
        tex = cv2.warpPerspective(
            mips[level],
            local,
            (w, h),
            flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
            borderMode=cv2.BORDER_REFLECT,
        )
        roi = img[y0:y1, x0:x1]
        roi += cover * (tex - roi)


_MASK64 = (1 << 64) - 1


def _is_convex(poly: np.ndarray) -> bool:
    """Whether the polygon's vertices turn one way only (a convex polygon, either orientation)."""
    d = np.roll(poly, -1, axis=0) - poly
    cross = d[:, 0] * np.roll(d[:, 1], -1) - d[:, 1] * np.roll(d[:, 0], -1)
    return bool(np.all(cross > 0) or np.all(cross < 0))


def _convex_coverage(poly: list, w: int, h: int) -> np.ndarray:
    """Covered fraction of each pixel of a w x h region by a convex polygon (list of (u, n) in
    the region's pixel coordinates: pixel (row, col) is the square [col, col+1) x [row, row+1)).

    A pixel cut by one edge gets the exact area of the unit square on the inner side of the edge's
    line: with d the signed distance of its centre from the line (inside positive) and
    (a, b) = (|cos|, |sin|) of the line's normal sorted a >= b, the square projects onto the
    normal as the convolution of two boxes of widths a and b, so the covered area is
    [Q(d + h1) - Q(d + h0) - Q(d - h0) + Q(d - h1)] / (a b), Q(x) = max(x, 0)^2 / 2,
    h1 = (a + b)/2, h0 = (a - b)/2 (1/2 + d/a clamped to [0, 1] when b = 0). It is computed only
    in the band |d| < h1; the polygon's coverage is the product over its edges (exact away from
    the corners; within a pixel of a corner, the product of the two edges' coverages).
    """
    n_pts = len(poly)
    area2 = sum(
        poly[k][0] * poly[(k + 1) % n_pts][1] - poly[(k + 1) % n_pts][0] * poly[k][1] for k in range(n_pts)
    )
    sign = 1.0 if area2 > 0 else -1.0
    cu = np.arange(w, dtype=np.float32) + np.float32(0.5)
    cn = np.arange(h, dtype=np.float32) + np.float32(0.5)
    cover = np.ones((h, w), np.float32)
    for k in range(n_pts):
        (x0, y0), (x1, y1) = poly[k], poly[(k + 1) % n_pts]
        dx, dy = x1 - x0, y1 - y0
        length = math.hypot(dx, dy)
        if length < 1e-9:
            continue
        nu, nn = -sign * dy / length, sign * dx / length  # inward unit normal
        # signed distance of each pixel centre, positive inside: separable in u and n
        dist = ((cn - np.float32(y0)) * np.float32(nn))[:, None] + ((cu - np.float32(x0)) * np.float32(nu))[
            None, :
        ]
        a, b = max(abs(nu), abs(nn)), min(abs(nu), abs(nn))
        h0, h1 = 0.5 * (a - b), 0.5 * (a + b)
        c = (dist > 0).astype(np.float32)  # outside the band: wholly in or out
        flat = dist.ravel()
        idx = np.flatnonzero(np.abs(flat) < h1)
        dd = flat[idx].astype(np.float64)
        if b > 1e-6:

            def q(x: np.ndarray) -> np.ndarray:
                return np.square(np.maximum(x, 0.0))

            vals = (q(dd + h1) - q(dd + h0) - q(dd - h0) + q(dd - h1)) / (2.0 * a * b)
        else:
            vals = np.clip(0.5 + dd / a, 0.0, 1.0)
        c.ravel()[idx] = vals
        cover *= c
    return cover


def _supersampled_coverage(poly: list, w: int, h: int, s: int) -> np.ndarray:
    """Covered fraction of each pixel of a w x h region by any polygon: ``cv2.fillPoly`` at
    s x s sub-pixels per pixel (corrected for the outline it adds), area-averaged."""
    sub = _inset_for_fill([(u * s - 0.5, n * s - 0.5) for u, n in poly])
    canvas = np.zeros((h * s, w * s), np.uint8)
    cv2.fillPoly(
        canvas,
        [np.array([(round(x * 256), round(y * 256)) for x, y in sub], np.int32)],
        255,
        lineType=cv2.LINE_8,
        shift=8,
    )
    if s > 1:  # the mean of s x s sub-pixels (uint8: exact to 1/255 of a pixel's coverage)
        canvas = cv2.resize(canvas, (w, h), interpolation=cv2.INTER_AREA)
    cover = canvas.astype(np.float32)
    cover *= np.float32(1.0 / 255.0)
    return cover


def _inset_for_fill(poly: list) -> list:
    """The polygon (list of (x, y)) moved inward so that ``cv2.fillPoly`` covers the original area.

    fillPoly also sets the pixels of the outline it rasterises (one per row or column along
    each edge, the nearest to the line), which widens the filled region by
    0.5 * max(|cos a|, |sin a|) pixel on average for an edge at angle a; each edge's line is
    moved inward by that amount and the vertices are the intersections of adjacent lines.
    """
    n = len(poly)
    area2 = sum(poly[k][0] * poly[(k + 1) % n][1] - poly[(k + 1) % n][0] * poly[k][1] for k in range(n))
    sign = 1.0 if area2 > 0 else -1.0
    lines = []  # (point on the moved line, unit direction) per edge
    for k in range(n):
        (x0, y0), (x1, y1) = poly[k], poly[(k + 1) % n]
        dx, dy = x1 - x0, y1 - y0
        length = math.hypot(dx, dy)
        if length < 1e-9:
            return poly
        dx, dy = dx / length, dy / length
        shift = 0.5 * max(abs(dx), abs(dy))
        lines.append((x0 - sign * dy * shift, y0 + sign * dx * shift, dx, dy))
    out = []
    for k in range(n):
        bx, by, ex, ey = lines[k - 1]  # edge k-1 ends at vertex k
        ax, ay, dx, dy = lines[k]
        cross = ex * dy - ey * dx
        if abs(cross) < 1e-6:
            return poly
        t = ((ax - bx) * dy - (ay - by) * dx) / cross
        out.append((bx + t * ex, by + t * ey))
    return out


def _splitmix64(x: int) -> int:
    """SplitMix64 finaliser: a well-mixed 64-bit hash of x."""
    x = (x + 0x9E3779B97F4A7C15) & _MASK64
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & _MASK64
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & _MASK64
    return x ^ (x >> 31)


def _image_size(camera: _core.Camera) -> tuple[int, int]:
    w, h = float(camera.width_px), float(camera.height_px)
    if w != round(w) or h != round(h):
        raise ValueError(f"camera width_px and height_px must be whole pixels to render, got {w} x {h}")
    return int(w), int(h)


def render(
    position: Any,
    rpy: Any,
    target_position: Any = (0.0, 0.0, 0.0),
    t: float = 0.0,
    *,
    camera: _core.Camera | None = None,
    target_points: Any = RECTANGLE,
    **options: Any,
) -> np.ndarray:
    """One frame with a fresh :class:`Renderer` (textures cached): ``render(position, rpy,
    target_position, t, camera=..., target_points=..., **options)``. Options are the
    :class:`RenderParams` fields and the keywords of :meth:`Renderer.render` (velocity,
    body_rates, target_velocity, exposure, hide_target)."""
    frame_keys = {"velocity", "body_rates", "target_velocity", "exposure", "hide_target"}
    frame = {k: options.pop(k) for k in list(options) if k in frame_keys}
    return Renderer(camera, target_points, **options).render(position, rpy, target_position, t, **frame)

"""Sub-pixel polygon corners from the grey levels along its edges.

Given approximate corners (within ``search_px`` of the truth), each edge is sampled at
``samples`` points between its ends (keeping ``margin_px`` away from the corners); at each
point the grey-level profile across the edge is read (bilinear, every 0.5 px over
+-search_px along the outward normal), the edge is located at the centroid of the profile's
gradient peak (for a symmetric blur, the middle of the step), a line is fitted to those
points (weighted least squares with one pass of outlier rejection), and each corner is the
intersection of its two edges' lines. Coordinates are OpenCV's (pixel centres on integers).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import cv2
import numpy as np

_PEAK_WINDOW = 3  # gradient samples (0.5 px each) either side of the peak in the centroid


@dataclass
class EdgeFit:
    """The refined polygon: corners (N x 2, OpenCV pixels) with per-corner and per-edge checks."""

    corners: np.ndarray
    corner_ok: np.ndarray  # (N,) both edges fitted, lines not parallel, within max_shift_px
    edge_ok: np.ndarray  # (N,) edge k (corner k -> k + 1) has enough valid profiles
    edge_contrast: np.ndarray  # (N,) mean grey-level step across edge k (inside minus outside, in the
    # target's polarity), NaN if none
    edge_width: np.ndarray  # (N,) mean RMS width of the gradient across edge k (px), NaN if none
    edge_samples: np.ndarray  # (N,) valid profiles of edge k
    edge_residual: np.ndarray  # (N,) RMS distance of edge k's points from its line (px), NaN if none


def signed_area(poly: np.ndarray) -> float:
    """Shoelace area; positive for the orientation of uavtrack's targets seen by the camera."""
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


@functools.lru_cache(maxsize=32)
def _grid(search_px: float, samples: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Offsets across an edge (J,), gradient mid-points (J-1,), fractions along it (m,), and
    the gradient sample indices (J-1,)."""
    offsets = np.arange(-search_px, search_px + 1e-9, 0.5)
    mid = 0.5 * (offsets[1:] + offsets[:-1])
    frac = (np.arange(samples) + 0.5) / samples
    for a in (offsets, mid, frac):
        a.setflags(write=False)
    j = np.arange(len(offsets) - 1)
    j.setflags(write=False)
    return offsets, mid, frac, j


def refine_polygon(
    image: np.ndarray,
    corners: np.ndarray,
    polarity: float,
    *,
    search_px: float = 3.0,
    samples: int = 12,
    margin_px: float = 1.5,
    min_step: float = 15.0,
    min_samples: int = 6,
    max_shift_px: float = 3.0,
    border_px: float = 0.5,
) -> EdgeFit:
    """Refine the corners of a polygon (N x 2, positive signed area) in a grey image (uint8 or
    float32; OpenCV interpolates at 1/32 px).

    ``polarity`` is +1 for a target brighter than its surroundings, -1 for a darker one. A
    profile counts when it lies wholly inside the image and its step (inside minus outside,
    times polarity) is at least ``min_step`` grey levels; an edge needs ``min_samples`` of them.
    """
    H, W = image.shape
    P = np.asarray(corners, dtype=np.float64)
    N = len(P)
    prv = np.arange(-1, N - 1) % N
    offsets, mid, frac, j = _grid(float(search_px), int(samples))
    d = P[np.arange(1, N + 1) % N] - P
    L = np.sqrt((d * d).sum(axis=1))
    d /= np.maximum(L, 1e-9)[:, None]
    normal = np.stack([d[:, 1], -d[:, 0]], axis=1)  # outward for a positive signed area
    s, span = _edge_positions(P, d, normal, L, frac, (W, H), search_px, margin_px)
    prof, valid = _profiles(image, P, d, normal, s, span, offsets, polarity)
    step, e, width, valid = _edge_points(prof, valid, mid, j, min_step)
    # line fit e = alpha + beta * s per edge (equal weights: weighting by the step would favour
    # profiles whose outside is darker, which correlates with the texture gradient there and
    # biases the edge outward), then one pass of outlier rejection
    w = valid.astype(np.float64)
    alpha, beta, resid = _line_fit(s, e, w)
    keep = valid
    if np.abs(resid[valid]).max(initial=0.0) > 0.5:  # outliers: drop them and fit again
        sigma = np.sqrt((w * resid**2).sum(axis=1) / np.maximum(w.sum(axis=1), 1e-12))
        keep = valid & (np.abs(resid) <= np.maximum(0.5, 2.5 * sigma)[:, None])
        w = keep.astype(np.float64)
        alpha, beta, resid = _line_fit(s, e, w)
    n_ok = w.sum(axis=1)
    edge_ok = (n_ok >= min_samples) & (L > 2.0)
    # line k: A_k + t D_k; corner k = edge k-1 x edge k
    refined, corner_ok = _intersect(P + alpha[:, None] * normal, d + beta[:, None] * normal, edge_ok, prv)
    shift2 = ((refined - P) ** 2).sum(axis=1)
    lo, hi = border_px - 0.5, np.array([W - 0.5 - border_px, H - 0.5 - border_px])
    corner_ok &= (shift2 <= max_shift_px**2) & ((refined >= lo) & (refined <= hi)).all(axis=1)
    refined = np.where(corner_ok[:, None], refined, P)
    n_safe = np.where(n_ok > 0, n_ok, np.nan)
    contrast = (keep * step).sum(axis=1) / n_safe
    widths = (keep * width).sum(axis=1) / n_safe
    residual = np.sqrt((w * resid**2).sum(axis=1) / n_safe)
    return EdgeFit(refined, corner_ok, edge_ok, contrast, widths, n_ok.astype(int), residual)


def _edge_positions(
    P: np.ndarray,
    d: np.ndarray,
    normal: np.ndarray,
    L: np.ndarray,
    frac: np.ndarray,
    size_wh: tuple[int, int],
    search_px: float,
    margin_px: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Positions along each edge (N, m), from corner k along unit ``d``: ``margin_px`` from the
    corners, and only where the whole profile is inside the image (an edge running out of the
    frame is sampled on its visible part); and the sampled length of each edge (N,), 0 when
    too little of it is visible."""
    a = np.minimum(margin_px, 0.25 * L)
    s_lo, s_hi = a.copy(), L - a
    for axis, size in enumerate(size_wh):
        reach = search_px * np.abs(normal[:, axis])
        lo, hi = reach - P[:, axis], size - 1 - reach - P[:, axis]  # bounds on s * d[axis]
        da = d[:, axis]
        with np.errstate(divide="ignore", invalid="ignore"):
            t1, t2 = lo / da, hi / da
        flat = np.abs(da) < 1e-12
        s_lo = np.maximum(s_lo, np.where(flat, np.where(lo <= 0, -np.inf, np.inf), np.minimum(t1, t2)))
        s_hi = np.minimum(s_hi, np.where(flat, np.where(hi >= 0, np.inf, -np.inf), np.maximum(t1, t2)))
    seen = s_hi - s_lo  # visible length: all of a short edge, else at least 3 px
    span = np.where((seen > 0) & (seen >= np.minimum(3.0, L - 2 * a - 1e-9)), seen, 0.0)
    s = np.where(span > 0, s_lo, 0.0)[:, None] + frac[None, :] * span[:, None]
    return s, span


def _profiles(
    image: np.ndarray,
    P: np.ndarray,
    d: np.ndarray,
    normal: np.ndarray,
    s: np.ndarray,
    span: np.ndarray,
    offsets: np.ndarray,
    polarity: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The grey-level profiles across the edges (N, m, J) at ``offsets`` along the outward
    normal, signed so that the target's side is the brighter one, and which lie wholly inside
    the image (N, m)."""
    H, W = image.shape
    N, samples = s.shape
    base = P[:, None, :] + s[..., None] * d[:, None, :]  # (N, m, 2)
    pts = base[:, :, None, :] + offsets[None, None, :, None] * normal[:, None, None, :]  # (N, m, J, 2)
    ends = pts[:, :, [0, -1], :]  # a profile is a segment: inside the image iff both ends are
    valid = ((ends >= 0) & (ends <= np.array([W - 1, H - 1]))).all(axis=(2, 3)) & (span > 0)[:, None]
    prof = cv2.remap(
        image,
        pts.reshape(1, -1, 2).astype(np.float32),
        None,
        cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_REPLICATE,
    )
    prof = prof.reshape(N, samples, len(offsets)).astype(np.float64)
    if polarity < 0:
        prof = -prof  # bright inside: decreasing outward
    return prof, valid


def _edge_points(
    prof: np.ndarray, valid: np.ndarray, mid: np.ndarray, j: np.ndarray, min_step: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per profile (N, m): the step (inside minus outside), the edge's offset (the centroid of
    the gradient peak; 0 where invalid), the RMS width of the gradient, and the validity
    (``valid`` and a step of at least ``min_step`` with a peak inside the profile)."""
    J = prof.shape[2]
    k = max(1, J // 4)
    step = (prof[..., :k].sum(axis=2) - prof[..., -k:].sum(axis=2)) / k
    g = prof[..., :-1] - prof[..., 1:]  # (N, m, J-1), positive across the edge
    peak = np.argmax(g, axis=2)
    gw = np.where((np.abs(j - peak[..., None]) <= _PEAK_WINDOW) & (g > 0), g, 0.0)
    gsum = gw.sum(axis=2)
    valid = valid & (step >= min_step) & (gsum > 0) & (peak > 0) & (peak < J - 2)
    gsum = np.where(valid, gsum, 1.0)
    e = np.where(valid, (gw * mid).sum(axis=2) / gsum, 0.0)
    gpos = np.maximum(g, 0.0)  # the whole profile: a blurred edge is wider than the centroid window
    width = np.sqrt((gpos * (mid - e[..., None]) ** 2).sum(axis=2) / np.where(valid, gpos.sum(axis=2), 1.0))
    return step, e, width, valid


def _intersect(
    A: np.ndarray, D: np.ndarray, edge_ok: np.ndarray, prv: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Corner k = line k-1 x line k, lines A_k + t D_k; ok where both edges are and the lines
    are more than about 10 degrees apart (else the corner is meaningless)."""
    Ap, Dp = A[prv], D[prv]
    cross = Dp[:, 0] * D[:, 1] - Dp[:, 1] * D[:, 0]
    norms = np.sqrt((Dp * Dp).sum(axis=1) * (D * D).sum(axis=1))
    corner_ok = edge_ok & edge_ok[prv] & (np.abs(cross) > 0.17 * norms)  # lines > ~10 degrees apart
    diff = A - Ap
    tpar = (diff[:, 0] * D[:, 1] - diff[:, 1] * D[:, 0]) / np.where(corner_ok, cross, 1.0)
    return Ap + tpar[:, None] * Dp, corner_ok


def _line_fit(s: np.ndarray, e: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per row, the weighted least-squares line e = alpha + beta s; residuals."""
    sw = w.sum(axis=1)
    sw_safe = np.maximum(sw, 1e-12)
    ms = (w * s).sum(axis=1) / sw_safe
    me = (w * e).sum(axis=1) / sw_safe
    ds = s - ms[:, None]
    var = (w * ds**2).sum(axis=1)
    beta = np.where(var > 1e-12, (w * ds * (e - me[:, None])).sum(axis=1) / np.maximum(var, 1e-12), 0.0)
    alpha = me - beta * ms
    resid = e - (alpha[:, None] + beta[:, None] * s)
    return alpha, beta, resid

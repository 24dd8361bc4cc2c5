"""Seeded procedural textures for the renderer: periodic, multi-scale, with their mip levels.

A texture is a float32 tile of grey levels whose texel (row i, column j) is centred on the
plane point (x, y) = (j, i) * texel_m (x north, y east). The tile is periodic (its noise is
white noise filtered in the Fourier domain), so it repeats without seams (the renderer samples
it with ``cv2.BORDER_WRAP``). Mip level L halves the resolution L times (``cv2.pyrDown`` with a
wrapped border): its texel j is centred on level-0 coordinate 2**L * j.
"""

from __future__ import annotations

import functools

import cv2
import numpy as np


def _gaussian_filters(size: int, scales_texels: tuple[float, ...]) -> list[np.ndarray]:
    """Fourier-domain Gaussian low-pass filters (rfft2 layout), each scaled so that it turns unit
    white noise into a unit-variance field."""
    ky = np.fft.fftfreq(size)[:, None] ** 2
    kx = np.fft.rfftfreq(size)[None, :] ** 2
    k2 = ky + kx
    weight = np.full(k2.shape, 2.0)  # rfft: the columns 1 .. size/2 - 1 stand for two frequencies
    weight[:, 0] = 1.0
    if size % 2 == 0:
        weight[:, -1] = 1.0
    out = []
    for s in scales_texels:
        g = np.exp(-2.0 * (np.pi * s) ** 2 * k2)
        g[0, 0] = 0.0  # zero mean
        power = float(np.sum(weight * g**2)) / (size * size)
        out.append(g / np.sqrt(power) if power > 0 else g)
    return out


def band_noise(rng: np.random.Generator, size: int, scale_texels: float) -> np.ndarray:
    """Periodic white noise low-passed with a Gaussian of standard deviation ``scale_texels``
    (texels): zero mean, unit variance, float64 (size, size)."""
    spectrum = np.fft.rfft2(rng.standard_normal((size, size)))
    return np.fft.irfft2(spectrum * _gaussian_filters(size, (scale_texels,))[0], s=(size, size))


def multiscale_texture(
    seed: int,
    size: int,
    texel_m: float,
    scales_m: tuple[float, ...],
    mean: float,
    std: float,
    patch_weight: float,
    patch_scale_m: float,
) -> np.ndarray:
    """A seeded periodic grey-level tile (float32, size x size): band-passed noise with equal
    variance at each of ``scales_m`` plus, with weight ``patch_weight``, sharp-edged patches
    (noise at ``patch_scale_m`` thresholded at zero, softened over about one texel), scaled to
    the given mean and standard deviation (grey levels)."""
    rng = np.random.default_rng([seed, 0x6E0D])
    filters = _gaussian_filters(size, (*tuple(s / texel_m for s in scales_m), patch_scale_m / texel_m, 0.7))
    field = np.zeros((size, size))
    if scales_m:
        # independent noise per octave, all filtered in one inverse transform
        spectrum = sum(np.fft.rfft2(rng.standard_normal((size, size))) * g for g in filters[: len(scales_m)])
        field = np.fft.irfft2(spectrum, s=(size, size))
    if patch_weight > 0:
        sharp = np.sign(
            np.fft.irfft2(np.fft.rfft2(rng.standard_normal((size, size))) * filters[-2], s=(size, size))
        )
        patches = np.fft.irfft2(np.fft.rfft2(sharp) * filters[-1], s=(size, size))
        patches /= max(float(patches.std()), 1e-12)
        field = field / max(float(field.std()), 1e-12) * (1.0 - patch_weight) + patch_weight * patches
    field -= field.mean()
    s = float(field.std())
    if s > 0:
        field *= std / s
    return (field + mean).astype(np.float32)


def mip_levels(tile: np.ndarray, levels: int) -> tuple[np.ndarray, ...]:
    """The tile and up to ``levels`` successive ``cv2.pyrDown`` halvings with a periodic border
    (level L texel j is centred on level-0 coordinate 2**L * j); stops at 8 texels."""
    out = [tile]
    pad = 4
    for _ in range(levels):
        prev = out[-1]
        if prev.shape[0] < 16 or prev.shape[0] % 2 or prev.shape[1] % 2:
            break
        down = cv2.pyrDown(np.pad(prev, pad, mode="wrap"))
        half = pad // 2
        out.append(
            np.ascontiguousarray(down[half : half + prev.shape[0] // 2, half : half + prev.shape[1] // 2])
        )
    return tuple(out)


@functools.lru_cache(maxsize=8)
def cached_mipmap(
    seed: int,
    size: int,
    texel_m: float,
    scales_m: tuple[float, ...],
    mean: float,
    std: float,
    patch_weight: float,
    patch_scale_m: float,
    levels: int,
    pad: int = 0,
) -> tuple[np.ndarray, ...]:
    """:func:`multiscale_texture` and its mip levels, each padded periodically by ``pad``
    texels on every side (level L's texel j then sits at index j + pad), cached and read-only."""
    tile = multiscale_texture(seed, size, texel_m, scales_m, mean, std, patch_weight, patch_scale_m)
    mips = tuple(np.pad(m, pad, mode="wrap") if pad else m for m in mip_levels(tile, levels))
    for m in mips:
        m.setflags(write=False)
    return mips

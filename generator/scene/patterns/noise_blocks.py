"""Random block noise of a chosen grain, optionally blurred: generator ``noise``."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from generator.scene.patterns.base import DEFAULT_RESOLUTION, check_resolution, parse_params
from generator.scene.patterns.frames import FrameSpec, Generator
from generator.scene.schema import to_plain


def gaussian_blur(image: np.ndarray, sigma_px: float) -> np.ndarray:
    """Circular (wrap-around) Gaussian blur of standard deviation ``sigma_px`` projector pixels.

    Exact in the Fourier domain (transfer function ``exp(−2π²σ²f²)``, f in cycles/pixel), so the
    result stays tileable like the noise it blurs. ``image``: (H, W) or (H, W, C) float;
    returns float32 of the same shape.
    """
    img = np.asarray(image, dtype=np.float64)
    if sigma_px <= 0:
        return img.astype(np.float32)
    gy = np.exp(-2 * math.pi**2 * sigma_px**2 * np.fft.fftfreq(img.shape[0]) ** 2)
    gx = np.exp(-2 * math.pi**2 * sigma_px**2 * np.fft.fftfreq(img.shape[1]) ** 2)
    transfer = gy[:, None] * gx[None, :]
    if img.ndim == 3:
        transfer = transfer[..., None]
    out = np.fft.ifft2(np.fft.fft2(img, axes=(0, 1)) * transfer, axes=(0, 1)).real
    return out.astype(np.float32)


@dataclass(frozen=True, kw_only=True)
class NoiseParams:
    """Independent random values on square blocks of ``grain_px`` projector pixels."""

    # Block size in projector pixels (1 = per-pixel noise). Blocks start at pixel (0, 0).
    grain_px: int = 1
    # "uniform": values uniform in [0, 1]; "binary": 0 or 1 with equal probability.
    distribution: Literal["uniform", "binary"] = "uniform"
    # Standard deviation of a Gaussian blur in projector pixels (0 = none), wrap-around.
    blur_px: float = 0.0
    # Stretch the result linearly to [0, 1] (min → 0, max → 1): restores contrast after a blur.
    stretch: bool = False
    # 1: grey; 3: independent R, G, B.
    channels: Literal[1, 3] = 1

    def _check(self, fail) -> None:
        if self.grain_px < 1:
            fail("grain_px", f"must be >= 1, got {self.grain_px}")
        if self.blur_px < 0:
            fail("blur_px", f"must be >= 0, got {self.blur_px}")


def noise(resolution: tuple[int, int] = DEFAULT_RESOLUTION, seed: int = 0, **params) -> np.ndarray:
    """Block noise, (H, W) or (H, W, 3) float32 in [0, 1]. Parameters: :class:`NoiseParams`.

    Block (i, j) covers pixels ``[j·g, (j+1)·g) × [i·g, (i+1)·g)``; its value is drawn from
    the seeded generator in row-major block order (channels last).
    """
    p = parse_params(NoiseParams, params)
    width, height = check_resolution(resolution)
    g = p.grain_px
    rng = np.random.default_rng(seed)
    shape = (-(-height // g), -(-width // g), p.channels)
    if p.distribution == "binary":
        blocks = rng.integers(0, 2, shape).astype(np.float64)
    else:
        blocks = rng.random(shape)
    img = np.repeat(np.repeat(blocks, g, axis=0), g, axis=1)[:height, :width]
    if p.blur_px > 0:
        img = gaussian_blur(img, p.blur_px).astype(np.float64)
    if p.stretch:
        lo, hi = img.min(), img.max()
        img = (img - lo) / (hi - lo) if hi > lo else np.zeros_like(img)
    img = np.clip(img, 0.0, 1.0).astype(np.float32)
    return img[..., 0] if p.channels == 1 else img




def _build_noise(p: NoiseParams, resolution, seed) -> list[FrameSpec]:
    kw = to_plain(p)
    return [FrameSpec(None, "texture", lambda: noise(resolution, seed, **kw))]


# The registry entry (:data:`generator.scene.patterns.registry.GENERATORS`).
GENERATOR = Generator(NoiseParams, _build_noise, True, "random blocks of a grain, optional blur")

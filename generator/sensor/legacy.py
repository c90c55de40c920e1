"""From rendered radiance to what a camera delivers (for now: the ideal sensor).

The delivered PNG is 16-bit sRGB, exposed so that the 99.9th percentile of the brightest
channel maps to full scale (so at most 0.1 % of pixels clip), encoded with colour-science's
sRGB transfer function. The linear radiance stays in the EXR beside it. Later issues add
noise, quantisation choices, vignetting, Bayer and distortion here.
"""

from __future__ import annotations

import warnings

import numpy as np

EXPOSURE_PERCENTILE = 99.9


def exposure_scale(rgb: np.ndarray, percentile: float = EXPOSURE_PERCENTILE) -> float:
    """Scale that maps the ``percentile`` of the per-pixel maximum channel of ``rgb`` to 1.

    rgb : (H, W, 3) float32 linear radiance. Returns 1.0 for an all-black image.
    """
    level = float(np.percentile(rgb.max(axis=-1), percentile))
    return 1.0 / level if level > 0 and np.isfinite(level) else 1.0


def srgb_encode(linear: np.ndarray) -> np.ndarray:
    """Linear values in [0, 1] → sRGB-encoded values in [0, 1] (IEC 61966-2-1, via colour-science)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # colour warns about optional matplotlib on import
        import colour
    return np.asarray(colour.cctf_encoding(linear, function="sRGB"))


def deliver_png16(rgb: np.ndarray, scale: float | None = None) -> tuple[np.ndarray, float]:
    """(H, W, 3) float32 linear radiance → ((H, W, 3) uint16 sRGB image, exposure scale used).

    ``scale`` None: the image's own exposure (:func:`exposure_scale`).
    """
    if scale is None:
        scale = exposure_scale(rgb)
    exposed = np.clip(rgb.astype(np.float64) * scale, 0.0, 1.0)
    encoded = srgb_encode(exposed)
    return np.round(encoded * 65535.0).astype(np.uint16), scale

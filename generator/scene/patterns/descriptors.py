"""Texture descriptors for a texture study: mean, contrast, dark fraction, autocorrelation width."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

LUMA_WEIGHTS = (0.2126, 0.7152, 0.0722)
"""Rec. 709 luma weights: colour images are described by Y = 0.2126 R + 0.7152 G + 0.0722 B."""

DARK_FRACTION_OF_MAX = 0.5
"""A pixel is dark when its value is below this fraction of the image's maximum."""


@dataclass(frozen=True)
class Descriptors:
    """Texture statistics of one image (values in the image's units, widths in projector pixels)."""

    mean: float  # mean value
    std: float  # contrast: population standard deviation
    dark_fraction: float  # share of pixels < dark_threshold
    dark_threshold: float  # DARK_FRACTION_OF_MAX × the image's maximum
    acf_width_px: float  # mean of the x and y widths (inf if either has no half-maximum crossing; NaN if std 0)
    acf_width_x_px: float  # FWHM of the normalised autocorrelation along x (at dy = 0)
    acf_width_y_px: float  # FWHM along y (at dx = 0)

    def as_dict(self) -> dict[str, float]:
        return dataclasses.asdict(self)


def _half_max_width(profile: np.ndarray) -> float:
    """2·(the first lag where ``profile`` (profile[0] = 1) falls below ½), linearly interpolated."""
    below = np.nonzero(profile < 0.5)[0]
    if below.size == 0:
        return math.inf
    k = int(below[0])
    lag = (k - 1) + (profile[k - 1] - 0.5) / (profile[k - 1] - profile[k])
    return 2.0 * float(lag)


def autocorrelation(image: np.ndarray) -> np.ndarray:
    """Normalised circular autocorrelation of an (H, W) image, (H, W) float64, 1 at lag (0, 0).

    ρ(dx, dy) = Σ (I − μ)(x, y)·(I − μ)(x + dx, y + dy) / Σ (I − μ)², indices wrapping around
    (the image taken as periodic), computed by FFT (Wiener–Khinchin). All zeros where std = 0.
    """
    img = np.asarray(image, dtype=np.float64)
    centred = img - img.mean()
    power = np.abs(np.fft.rfft2(centred)) ** 2
    acf = np.fft.irfft2(power, s=img.shape)
    zero = acf[0, 0]
    if not zero > 1e-12 * img.size:
        return np.zeros_like(acf)
    return acf / zero


def describe(image: np.ndarray) -> Descriptors:
    """Descriptors of a projector image (H, W) or (H, W, 3) in [0, 1] (colour: Rec. 709 luma).

    - ``mean``, ``std``: mean and population standard deviation (contrast);
    - ``dark_fraction``: share of pixels below ``dark_threshold`` = 0.5 × the image's maximum;
    - ``acf_width_px``: the full width at half maximum of the central peak of the normalised
      circular autocorrelation (:func:`autocorrelation`), along x (ρ(dx, 0)) and y (ρ(0, dy)),
      each the first half-maximum crossing (linear interpolation between integer lags) times
      two, searched up to half the image size (inf if none: e.g. stripes along their length);
      ``acf_width_px`` is their mean. NaN for a constant image (no autocorrelation). Examples:
      a 1-px checkerboard gives 0.5 px, noise of grain g gives ≈ g px.
    """
    img = np.asarray(image, dtype=np.float64)
    if img.ndim == 3:
        if img.shape[2] != 3:
            raise ValueError(f"describe: expected (H, W) or (H, W, 3), got {img.shape}")
        img = img @ np.asarray(LUMA_WEIGHTS)
    mean, std = float(img.mean()), float(img.std())
    threshold = DARK_FRACTION_OF_MAX * float(img.max())
    dark = float(np.mean(img < threshold))
    if not std > 1e-9:
        nan = math.nan
        return Descriptors(mean, std, dark, threshold, nan, nan, nan)
    acf = autocorrelation(img)
    height, width = img.shape
    wx = _half_max_width(acf[0, : width // 2 + 1])
    wy = _half_max_width(acf[: height // 2 + 1, 0])
    return Descriptors(mean, std, dark, threshold, 0.5 * (wx + wy), wx, wy)

"""Masks computed from ground truth and images (numpy only): depth discontinuities, weak texture.

One definition each, used by the dataset writer and by the evaluator."""

from __future__ import annotations

import cv2
import numpy as np
from scipy.ndimage import uniform_filter

# The discontinuity band the dataset ships (truth/<camera>/discontinuity.png) uses these.
DISCONTINUITY_THRESHOLD = 0.01  # relative
DISCONTINUITY_WIDTH = 2  # dilation radius, pixels


def grey8(image: np.ndarray) -> np.ndarray:
    """(H, W) float64 grey levels on an 8-bit scale (0..255) of a delivered image: the mean of
    its channels ((H, W, 3)) or the one channel ((H, W)), integer full scale → 255."""
    raw = np.asarray(image)
    full = float(np.iinfo(raw.dtype).max) if np.issubdtype(raw.dtype, np.integer) else 1.0
    grey = raw.astype(np.float64)
    return (grey.mean(axis=-1) if grey.ndim == 3 else grey) * 255.0 / full


def textureless(grey8: np.ndarray, window: int, threshold: float) -> np.ndarray:
    """(H, W) bool: the squared horizontal forward difference of the grey image (8-bit levels),
    averaged over a window × window box, is below threshold (Scharstein & Szeliski 2002)."""
    g = np.asarray(grey8, dtype=np.float64)
    dx = np.zeros_like(g)
    dx[:, :-1] = g[:, 1:] - g[:, :-1]
    return uniform_filter(dx**2, size=window, mode="nearest") < threshold


def discontinuity_mask(depth: np.ndarray, threshold: float = DISCONTINUITY_THRESHOLD,
                       width: int = DISCONTINUITY_WIDTH) -> np.ndarray:
    """Depth-discontinuity band.

    Two 4-neighbours a, b jump when exactly one of them has a surface, or when the step between
    them is larger than ``threshold`` (relative) AND the local slope on neither side explains
    it: inverse depth w = 1/Z is affine in the pixel coordinates on a plane, so the surface
    continued linearly (in w) from the pixel before a predicts b, and from the pixel after b
    predicts a; a real jump misses both predictions by more than ``threshold``·w. So a steep,
    smooth surface (a slanted table seen at low resolution) is not marked, at any resolution.
    Where a side has no further pixel, the raw step decides. Both pixels of every jump are
    marked, then dilated by a (2·width + 1)² square (as the Middlebury 2001 masks, Scharstein &
    Szeliski 2002).

    Parameters
    ----------
    depth : (H, W) float, metres, camera z; +inf/NaN/≤ 0 where no surface
    threshold : float, relative (default 0.01, i.e. 1 %)
    width : int, dilation radius, pixels (default 2; 0: only the pixels at the jump)

    Returns
    -------
    (H, W) bool
    """
    if width < 0:
        raise ValueError(f"width must be ≥ 0 pixels, got {width}")
    Z = np.asarray(depth, dtype=np.float64)
    ok = np.isfinite(Z) & (Z > 0)
    w = np.where(ok, 1.0 / np.where(ok, Z, 1.0), np.nan)
    mark = np.zeros(Z.shape, dtype=bool)
    for axis in (0, 1):
        wt = np.moveaxis(w, axis, 0)
        okt = np.moveaxis(ok, axis, 0)
        m = np.moveaxis(mark, axis, 0)
        a, b = wt[:-1], wt[1:]
        step = np.abs(a - b) / np.minimum(a, b)
        big = okt[:-1] & okt[1:] & (step > threshold)
        # predictions of b from a's side and of a from b's side (NaN where unavailable)
        pred_b = np.full_like(a, np.nan)
        pred_b[1:] = 2 * wt[1:-1] - wt[:-2]
        pred_a = np.full_like(a, np.nan)
        pred_a[:-1] = 2 * wt[1:-1] - wt[2:]
        with np.errstate(invalid="ignore"):
            miss_b = ~(np.abs(b - pred_b) <= threshold * b)  # NaN prediction: no slope to explain it
            miss_a = ~(np.abs(a - pred_a) <= threshold * a)
        jump = (big & miss_a & miss_b) | (okt[:-1] != okt[1:])
        m[:-1] |= jump
        m[1:] |= jump
    if width > 0:
        kernel = np.ones((2 * width + 1, 2 * width + 1), np.uint8)
        mark = cv2.dilate(mark.astype(np.uint8), kernel) > 0
    return mark

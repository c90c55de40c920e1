"""Masks computed from ground truth and images (numpy only): depth discontinuities, weak texture.

One definition each, used by the dataset writer and by the evaluator."""

from __future__ import annotations

import numpy as np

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
    from scipy.ndimage import uniform_filter  # lazy: scipy.ndimage is ~25 MB; only this mask needs it

    g = np.asarray(grey8, dtype=np.float64)
    dx = np.zeros_like(g)
    dx[:, :-1] = g[:, 1:] - g[:, :-1]
    return uniform_filter(dx**2, size=window, mode="nearest") < threshold


#: Pixels per block of rows of :func:`discontinuity_mask`: its float64 temporaries are then
#: about 0.5 MB each instead of the whole image's (10 MB at 1360×904, a dozen at once). The rule
#: is per pixel pair, and each block's pairs see the rows before and after them, so the mask does
#: not depend on it (tests/test_render_memory.py checks that with tiny blocks).
BLOCK_PIXELS = 1 << 16


def _inverse_depth(Z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(w = 1/Z, NaN where no surface; ok) of a block of depth rows, float64."""
    Z = np.asarray(Z, dtype=np.float64)
    ok = np.isfinite(Z) & (Z > 0)
    return np.where(ok, 1.0 / np.where(ok, Z, 1.0), np.nan), ok


def _jumps(wt: np.ndarray, okt: np.ndarray, threshold: float) -> np.ndarray:
    """(n − 1, m) bool: the jumps (:func:`discontinuity_mask`'s rule) between consecutive rows
    of the (n, m) inverse depth ``wt``; the rows beyond the first and last predict nothing."""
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
    return (big & miss_a & miss_b) | (okt[:-1] != okt[1:])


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
    Z = np.asarray(depth)
    if Z.ndim != 2:
        raise ValueError(f"depth must be (H, W), got shape {Z.shape}")
    h, w = Z.shape
    mark = np.zeros(Z.shape, dtype=bool)
    n = max(1, BLOCK_PIXELS // max(w, 1))  # rows per block
    for r0 in range(0, h, n):  # left-right neighbours: within each row
        inv, ok = _inverse_depth(Z[r0 : r0 + n])
        jump = _jumps(inv.T, ok.T, threshold).T
        mark[r0 : r0 + n, :-1] |= jump
        mark[r0 : r0 + n, 1:] |= jump
    for r0 in range(0, h - 1, n):  # up-down neighbours: the pairs (i, i + 1), r0 ≤ i < r1 ...
        r1 = min(r0 + n, h - 1)
        first, last = max(r0 - 1, 0), min(r1 + 2, h)  # ... predicted from rows i − 1 and i + 2
        inv, ok = _inverse_depth(Z[first:last])
        jump = _jumps(inv, ok, threshold)[r0 - first : r1 - first]
        mark[r0:r1] |= jump
        mark[r0 + 1 : r1 + 1] |= jump
    return dilate_square(mark, width) if width > 0 else mark


def dilate_square(mask: np.ndarray, radius: int) -> np.ndarray:
    """(H, W) bool: ``mask`` dilated by a (2·radius + 1)² square, nothing beyond the image — the
    pixels of ``cv2.dilate(mask.astype(np.uint8), np.ones((2r + 1, 2r + 1))) > 0`` (its default
    border adds nothing; tests/test_truth.py compares them), as an OR of shifted rows, then of
    shifted columns, in numpy: a render need not load OpenCV for it."""
    out = np.asarray(mask, dtype=bool)
    for axis in (1, 0):
        grown = out.copy()
        n = out.shape[axis]
        for shift in range(1, min(radius, n - 1) + 1):
            ahead = [slice(None)] * 2
            behind = [slice(None)] * 2
            ahead[axis], behind[axis] = slice(shift, None), slice(None, n - shift)
            grown[tuple(behind)] |= out[tuple(ahead)]
            grown[tuple(ahead)] |= out[tuple(behind)]
        out = grown
    return out

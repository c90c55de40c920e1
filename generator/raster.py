"""Sampling raster images at sub-pixel positions (numpy only), in the OpenCV pixel convention
(pixel centres at integers). One bilinear rule for every stage:

- :func:`bilinear_cell` — the four neighbouring pixel centres of each position and its
  fractions within their cell (positions held at the outer centres);
- :func:`cell_corners`, :func:`lerp_cell` — the four corner values and their bilinear blend;
- :func:`sample_bilinear` — plain bilinear sampling (the sensor's resampling of a render);
- :func:`sample_image` — bilinear where all four corners are finite, else the nearest pixel
  (ground-truth maps with holes);
- :func:`sample_depth` — bilinear on a depth map where the four corners are one surface
  (within a relative jump), else the nearest pixel (occlusion and visibility tests).
"""

from __future__ import annotations

import numpy as np

#: Sampling modes of :func:`sample_image`.
SAMPLE_MODES = ("bilinear", "nearest")


def bilinear_cell(u: np.ndarray, v: np.ndarray, width: int, height: int
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The bilinear cell of OpenCV pixel positions (u, v) (any shape, float) in a W × H image.

    Returns ``(u0, u1, v0, v1, fu, fv)``: int64 column and row indices of the four
    neighbouring pixel centres (``u1 = u0 + 1`` and ``v1 = v0 + 1`` except in one-pixel-wide
    images) and float64 fractions ``fu = u − u0``, ``fv = v − v0`` in [0, 1]. Positions
    beyond the outer centres are held at them (so the edge value is held there).
    """
    uc, vc = np.clip(u, 0, width - 1), np.clip(v, 0, height - 1)
    u0 = np.clip(np.floor(uc).astype(np.int64), 0, max(width - 2, 0))
    v0 = np.clip(np.floor(vc).astype(np.int64), 0, max(height - 2, 0))
    u1, v1 = np.minimum(u0 + 1, width - 1), np.minimum(v0 + 1, height - 1)
    return u0, u1, v0, v1, uc - u0, vc - v0


def lerp_cell(q00, q01, q10, q11, fu, fv):
    """Bilinear blend of the corner values ``q_rc`` (row r ∈ {v0, v1}, column c ∈ {u0, u1}):
    ``(1 − fv)·((1 − fu)·q00 + fu·q01) + fv·((1 − fu)·q10 + fu·q11)`` (shapes broadcast)."""
    return (1 - fv) * ((1 - fu) * q00 + fu * q01) + fv * ((1 - fu) * q10 + fu * q11)


def cell_corners(image: np.ndarray, cell) -> tuple[np.ndarray, ...]:
    """``(q00, q01, q10, q11)``: ``image`` at the four corners of a :func:`bilinear_cell`."""
    u0, u1, v0, v1 = cell[:4]
    return image[v0, u0], image[v0, u1], image[v1, u0], image[v1, u1]


def _fractions(image: np.ndarray, cell) -> tuple[np.ndarray, np.ndarray]:
    """The cell's fractions, with a trailing axis for the channels of an (H, W, C) image."""
    fu, fv = cell[4], cell[5]
    return (fu[..., None], fv[..., None]) if image.ndim == 3 else (fu, fv)


def sample_nearest(image: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``image`` (H, W[, C]) at the pixel nearest each position (u, v) (any shape; halves
    round to even), held at the border: shape ``u.shape[ + (C,)]``, the image's dtype."""
    Hh, W = image.shape[:2]
    un = np.clip(np.rint(u).astype(np.int64), 0, W - 1)
    vn = np.clip(np.rint(v).astype(np.int64), 0, Hh - 1)
    return image[vn, un]


def sample_bilinear(image: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``image`` (H, W[, C]) interpolated bilinearly at OpenCV pixel positions (u, v) (any
    shape): shape ``u.shape[ + (C,)]``. Non-finite corners propagate; beyond the outer pixel
    centres the edge value is held."""
    cell = bilinear_cell(u, v, image.shape[1], image.shape[0])
    return lerp_cell(*cell_corners(image, cell), *_fractions(image, cell))


def sample_image(image: np.ndarray, u: np.ndarray, v: np.ndarray, mode: str) -> np.ndarray:
    """Sample ``image`` (H, W[, C]) at OpenCV pixel positions (u, v) (N,) — bilinear where all four
    neighbouring centres are finite, else the nearest pixel (``mode="bilinear"``), or always the
    nearest pixel (``mode="nearest"``). Positions must be inside ``[−0.5, W − 0.5] × [−0.5, H − 0.5]``;
    beyond the outer centres the edge value is held."""
    if mode not in SAMPLE_MODES:
        raise ValueError(f"mode must be one of {list(SAMPLE_MODES)}, got {mode!r}")
    nearest = sample_nearest(image, u, v)
    if mode == "nearest":
        return nearest
    cell = bilinear_cell(u, v, image.shape[1], image.shape[0])
    q = cell_corners(image, cell)
    with np.errstate(invalid="ignore"):
        bil = lerp_cell(*q, *_fractions(image, cell))
    finite = np.isfinite(q[0]) & np.isfinite(q[1]) & np.isfinite(q[2]) & np.isfinite(q[3])
    return np.where(finite, bil, nearest)


def sample_depth(depth: np.ndarray, u: np.ndarray, v: np.ndarray, jump: float) -> np.ndarray:
    """(N,) depth at OpenCV pixel positions (u, v) (N,) of a depth map (H, W) (metres, +inf, NaN
    or ≤ 0 where no surface): bilinear where the four neighbouring centres all have a surface
    within ``jump`` (relative) of each other, ``max ≤ min·(1 + jump)`` — one surface, so the
    blend is exact on planes — else the nearest pixel's depth (interpolating across a depth
    discontinuity would invent a surface between the two)."""
    cell = bilinear_cell(u, v, depth.shape[1], depth.shape[0])
    q = np.stack(cell_corners(depth, cell), axis=1)
    q = np.where(np.isfinite(q) & (q > 0), q, np.inf)
    lo, hi = q.min(axis=1), q.max(axis=1)
    with np.errstate(invalid="ignore"):
        bil = lerp_cell(q[:, 0], q[:, 1], q[:, 2], q[:, 3], cell[4], cell[5])
        smooth = np.isfinite(hi) & (hi <= lo * (1 + jump))
    return np.where(smooth, bil, sample_nearest(depth, u, v))

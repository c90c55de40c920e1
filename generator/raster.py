"""Sampling raster images at sub-pixel positions (numpy only), in the OpenCV pixel convention
(pixel centres at integers). One sampler for every stage."""

from __future__ import annotations

import numpy as np


def sample_image(image: np.ndarray, u: np.ndarray, v: np.ndarray, mode: str) -> np.ndarray:
    """Sample ``image`` (H, W[, C]) at OpenCV pixel positions (u, v) (N,) — bilinear where all four
    neighbouring centres are finite, else the nearest pixel. Positions must be inside
    ``[−0.5, W − 0.5] × [−0.5, H − 0.5]``; beyond the outer centres the edge value is held."""
    Hh, W = image.shape[:2]
    un = np.clip(np.rint(u).astype(np.int64), 0, W - 1)
    vn = np.clip(np.rint(v).astype(np.int64), 0, Hh - 1)
    nearest = image[vn, un]
    if mode == "nearest":
        return nearest
    uc, vc = np.clip(u, 0, W - 1), np.clip(v, 0, Hh - 1)
    u0 = np.clip(np.floor(uc).astype(np.int64), 0, max(W - 2, 0))
    v0 = np.clip(np.floor(vc).astype(np.int64), 0, max(Hh - 2, 0))
    u1, v1 = np.minimum(u0 + 1, W - 1), np.minimum(v0 + 1, Hh - 1)
    fu, fv = uc - u0, vc - v0
    if image.ndim == 3:
        fu, fv = fu[:, None], fv[:, None]
    q00, q01, q10, q11 = image[v0, u0], image[v0, u1], image[v1, u0], image[v1, u1]
    with np.errstate(invalid="ignore"):
        bil = (1 - fv) * ((1 - fu) * q00 + fu * q01) + fv * ((1 - fu) * q10 + fu * q11)
    finite = np.isfinite(q00) & np.isfinite(q01) & np.isfinite(q10) & np.isfinite(q11)
    return np.where(finite, bil, nearest)

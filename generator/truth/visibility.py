"""Which cameras see a ground-truth point (numpy only): one rule for exports, coverage and occlusion.

A camera sees a world point X when X projects inside its image (within the outer pixel edges,
``[−0.5, W − 0.5] × [−0.5, H − 0.5]``), lies in front of it (camera z > 0), and the camera's own
ground-truth depth sampled at that projection agrees with X's depth ``z`` in the camera:

- ``test="same_surface"``: the sampled depth is finite and ``|depth − z| ≤ tolerance · z`` — the
  camera's surface there is X's (COLMAP tracks, MVSNet view selection, network coverage);
- ``test="not_hidden"``: nothing lies in front of X, ``depth ≥ z · (1 − tolerance)``; no surface
  (+inf) or a farther one counts as seen (stereo occlusion masks, where the question is only
  whether X is occluded).

The depth is sampled as :func:`generator.raster.sample_depth` does: bilinear between the four surrounding pixel
centres where they all have a surface within ``jump`` (relative) of each other — exact on planes,
so ``tolerance`` only covers float32 round-off and curvature — else (across a discontinuity,
where interpolating would invent a surface between the two) the nearest pixel's depth.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from generator.cameras.camera import PinholeCamera
from generator.raster import SAMPLE_MODES, sample_depth, sample_nearest

TESTS = ("same_surface", "not_hidden")
SAMPLINGS = (*SAMPLE_MODES, "bilinear_legacy")


def _sample_depth_legacy(depth: np.ndarray, u: np.ndarray, v: np.ndarray, jump: float) -> np.ndarray:
    """The exports' depth sampler before issue 11, kept so that their files stay byte-identical.

    It differs from :func:`generator.raster.sample_depth` only beyond the last pixel centre
    (u > W − 1 or v > H − 1): there its bilinear cell is that last centre alone, so a depth jump
    to the neighbouring column or row does not make it fall back to the nearest pixel (and its
    blend rounds differently in the last bit). Retiring it means switching the exports to
    "bilinear" and re-pinning tests/data/golden_renders.json: MVSNet pair.txt scores and COLMAP
    tracks change for points within half a pixel of the right or bottom image edge.
    """
    h, w = depth.shape
    u0 = np.clip(np.floor(u).astype(int), 0, w - 1)
    v0 = np.clip(np.floor(v).astype(int), 0, h - 1)
    u1, v1 = np.minimum(u0 + 1, w - 1), np.minimum(v0 + 1, h - 1)
    fu, fv = np.clip(u - u0, 0, 1), np.clip(v - v0, 0, 1)
    d = np.stack([depth[v0, u0], depth[v0, u1], depth[v1, u0], depth[v1, u1]])
    lo, hi = d.min(axis=0), d.max(axis=0)
    with np.errstate(invalid="ignore"):  # inf − inf where no surface: not smooth
        smooth = np.isfinite(hi) & (hi - lo <= jump * lo)
    d_safe = np.where(smooth, d, 0.0)
    bil = (d_safe[0] * (1 - fu) * (1 - fv) + d_safe[1] * fu * (1 - fv) + d_safe[2] * (1 - fu) * fv
           + d_safe[3] * fu * fv)
    return np.where(smooth, bil, sample_nearest(depth, u, v))


def seen_by(camera: PinholeCamera, points_world: np.ndarray, depth: np.ndarray, tolerance: float = 1e-3,
            sampling: Literal["bilinear", "nearest", "bilinear_legacy"] = "bilinear", jump: float = 0.05,
            test: Literal["same_surface", "not_hidden"] = "same_surface") -> np.ndarray:
    """Which of ``points_world`` ``camera`` sees (the rule of the module docstring).

    Parameters
    ----------
    camera : PinholeCamera (distortion applied when it projects)
    points_world : (N, 3) float, metres, world frame; rows with NaN are never seen
    depth : (H, W) float, metres, camera z of ``camera``'s ground truth; +inf where no surface
    tolerance : float, relative depth tolerance (1e-3: 1 mm at 1 m)
    sampling : "bilinear" | "nearest" | "bilinear_legacy"
        "bilinear": :func:`generator.raster.sample_depth`; "nearest": always the nearest pixel;
        "bilinear_legacy": the exports' sampler (:func:`_sample_depth_legacy`, to be retired)
    jump : float, relative depth spread of the four neighbours above which bilinear sampling
        gives way to the nearest pixel (0.05: a 45° surface at f = 150 px already changes depth
        by 1 % a pixel; mixing two surfaces closer than that only matters within a pixel of
        their contour)
    test : "same_surface" | "not_hidden"

    Returns
    -------
    (N,) bool
    """
    if sampling not in SAMPLINGS:
        raise ValueError(f"sampling must be one of {list(SAMPLINGS)}, got {sampling!r}")
    if test not in TESTS:
        raise ValueError(f"test must be one of {list(TESTS)}, got {test!r}")
    D = np.asarray(depth, dtype=np.float64)
    if D.shape != (camera.height, camera.width):
        raise ValueError(f"depth must be ({camera.height}, {camera.width}) for camera {camera.id!r}, got {D.shape}")
    X = np.asarray(points_world, dtype=np.float64).reshape(-1, 3)
    seen = np.zeros(len(X), dtype=bool)
    if not len(X):
        return seen
    z = camera.world_to_camera(X)[:, 2]  # X's own depth in the camera
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = camera.project(X)
    u, v = uv[:, 0], uv[:, 1]
    with np.errstate(invalid="ignore"):  # NaN rows compare False: not inside
        inside = (z > 0) & (u >= -0.5) & (u <= camera.width - 0.5) & (v >= -0.5) & (v <= camera.height - 0.5)
    ui, vi = u[inside], v[inside]
    if sampling == "nearest":
        sampled = sample_nearest(D, ui, vi)
    elif sampling == "bilinear_legacy":
        sampled = _sample_depth_legacy(D, ui, vi, jump)
    else:
        sampled = sample_depth(D, ui, vi, jump)
    zi = z[inside]
    with np.errstate(invalid="ignore"):
        if test == "same_surface":
            seen[inside] = np.isfinite(sampled) & (np.abs(sampled - zi) <= tolerance * zi)
        else:
            seen[inside] = ~(sampled < zi * (1 - tolerance))
    return seen


__all__ = ["SAMPLINGS", "TESTS", "seen_by"]

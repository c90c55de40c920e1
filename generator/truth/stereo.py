"""Stereo ground truth of a rectified pair (numpy only): disparity, occlusion, non-occlusion."""

from __future__ import annotations

import numpy as np

from generator.cameras.camera import PinholeCamera
from generator.truth.visibility import seen_by


def occlusion_mask(position: np.ndarray, camera: PinholeCamera, other: PinholeCamera, depth_other: np.ndarray,
                   tol: float = 1e-3, sampling: str = "bilinear", jump: float = 0.05) -> np.ndarray:
    """Pixels of ``camera`` whose ground-truth 3D point ``other`` does not see.

    A point X is not seen when it projects outside ``other``'s image area (beyond the outer
    pixel edges, or behind the camera), or when it is hidden: ``other``'s ground-truth depth
    sampled at X's projection is smaller than X's own depth in ``other`` by more than
    ``tol`` relative, ``depth_other(x) < z·(1 − tol)``. With ``sampling="bilinear"`` the depth
    is interpolated between the four surrounding pixel centres where they all have a surface
    and lie within ``jump`` (relative) of each other — exact on planes, so ``tol`` only covers
    float32 round-off and curvature; across a discontinuity of ``other``'s depth (where
    interpolating would invent a surface between the two) it is the nearest pixel's depth.
    ``sampling="nearest"`` always takes the nearest pixel. A sampled +inf (no surface) counts
    as seen. So the mask is exact except where the point lands within about a pixel of an
    occluding contour of ``other`` (or of the occlusion boundary in ``camera``), and on
    surfaces seen at grazing incidence by ``other`` (depth changing by more than ``jump`` per
    pixel), where the nearest pixel's depth may call a seen point hidden.

    Works for any two cameras (typically the rectified cam0/cam1 of a pair, either way round).

    Parameters
    ----------
    position : (H, W, 3) float, metres, world frame; NaN where ``camera`` sees no surface
    camera : PinholeCamera the ``position`` map belongs to (its size must match)
    other : PinholeCamera
    depth_other : (H', W') float, metres, camera z of ``other``; +inf where none
    tol : float, relative depth tolerance (default 1e-3: 1 mm at 1 m)
    sampling : "bilinear" | "nearest"
    jump : float, relative depth spread of the four neighbours above which bilinear sampling
        gives way to the nearest pixel (default 0.05: a 45° surface at f = 150 px already
        changes depth by 1 % a pixel; mixing two surfaces closer than that only matters within
        a pixel of their contour)

    Returns
    -------
    (H, W) bool, True where the point exists and is not seen by ``other``; False where
    ``camera`` sees no surface (no ground truth there, see :func:`nonocc_mask`).
    """
    P = np.asarray(position, dtype=np.float64)
    if P.shape != (camera.height, camera.width, 3):
        raise ValueError(f"position must be ({camera.height}, {camera.width}, 3) for camera {camera.id!r}, "
                         f"got {P.shape}")
    X = P.reshape(-1, 3)
    has = np.isfinite(X).all(axis=1)
    out = np.zeros(len(X), dtype=bool)
    # hidden = not seen by `other` under the "nothing in front of it" test (generator.truth.visibility)
    out[has] = ~seen_by(other, X[has], depth_other, tolerance=tol, sampling=sampling, jump=jump, test="not_hidden")
    return out.reshape(camera.height, camera.width)


def nonocc_mask(disparity: np.ndarray, occluded: np.ndarray) -> np.ndarray:
    """(H, W) uint8 Middlebury ``mask0nocc.png``: 255 non-occluded (evaluated), 128 occluded, 0 no
    ground truth (non-finite disparity)."""
    d = np.asarray(disparity)
    out = np.zeros(d.shape, dtype=np.uint8)
    has = np.isfinite(d)
    out[has] = 255
    out[has & np.asarray(occluded, dtype=bool)] = 128
    return out

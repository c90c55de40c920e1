"""The LCD projector's geometry and texture (numpy only): any K on Mitsuba's projector emitter.

Mitsuba's ``projector`` emitter has a square-pixel, centred projection only: a texel
(u_n, v_n) ∈ [0, 1]² of a texture of Wt×Ht texels is hit by the direction
``a = x/z = (u_n − 0.5)·Wt/fp``, ``b = y/z = (v_n − 0.5)·Ht/fp`` with ``fp = Wt/(2·tan(fov/2))``
(../shared/MITSUBA.md, measured to 5e-5 px). To honour a full projector K (fx ≠ fy, skew, any
principal point) we give the emitter a native fov wide enough to contain the whole wanted
frustum, and a bitmap ``to_uv`` affine that sends each native uv to the texel that K says
lies in that direction. The pattern gets a 1-texel black border and ``wrap_mode: clamp``,
so directions outside the pattern stay dark. Verified: a u/v ramp rendered at 1024 spp lands
within 0.0015 px of ``K·R·(X − C)`` (tests/test_projector.py checks it at test sizes).

A projector with a thin ``lens`` (defocus) is not Mitsuba's emitter but the renderer's own
(generator.render.scene, ``plasterbench_thinlens_projector``): each emitter sample picks a point
a of the aperture disk and looks the texture up where the line from a through the lit point
crosses the sharp plane, ``pixel_to_texture_uv · K · q``; in focus it maps as the pinhole.

An optional LCD fill factor (the dark raster between LCD pixels) supersamples the pattern
``s`` times and darkens the border sub-texels of each LCD pixel so that the emitting area is
the fill factor (per axis √fill_factor, rounded to the sub-texel grid).
"""

from __future__ import annotations

import math

import numpy as np

from generator.cameras.camera import PinholeCamera

FILL_SUPERSAMPLE = 8


def supersample_factor(fill_factor: float) -> int:
    return 1 if fill_factor >= 1.0 else FILL_SUPERSAMPLE


def lit_subtexels(fill_factor: float, s: int = FILL_SUPERSAMPLE) -> int:
    """Sub-texels per axis that emit, of ``s``, for a fill factor (area fraction)."""
    return max(1, min(s, round(s * math.sqrt(fill_factor))))


def native_projection(proj: PinholeCamera, supersample: int = 1, margin: float = 1.02) -> tuple[float, np.ndarray]:
    """(fov_x in degrees, to_uv (3, 3) float64) for Mitsuba's projector emitter showing ``proj``.

    The texture is the pattern supersampled ``supersample`` times plus a 1-texel border.
    """
    W, H = proj.width, proj.height
    Wt, Ht = W * supersample + 2, H * supersample + 2
    corners = np.array([[-0.5, -0.5, 1], [W - 0.5, -0.5, 1], [-0.5, H - 0.5, 1], [W - 0.5, H - 0.5, 1]])
    ab = corners @ np.linalg.inv(proj.K).T
    tan_half = margin * max(np.abs(ab[:, 0]).max(), np.abs(ab[:, 1]).max() * Wt / Ht)
    fp = Wt / (2 * tan_half)
    native_to_ab = np.array([[Wt / fp, 0, -0.5 * Wt / fp], [0, Ht / fp, -0.5 * Ht / fp], [0, 0, 1]])
    return math.degrees(2 * math.atan(tan_half)), pixel_to_texture_uv(proj, supersample) @ proj.K @ native_to_ab


def pixel_to_texture_uv(proj: PinholeCamera, supersample: int = 1) -> np.ndarray:
    """(3, 3) float64: OpenCV projector pixel p (homogeneous) → uv of the bordered texture,
    ((p + 0.5)·s + 1) / Wt (texel centres of the pattern; the border texel lies outside)."""
    Wt, Ht = proj.width * supersample + 2, proj.height * supersample + 2
    return np.array([[supersample / Wt, 0, (0.5 * supersample + 1) / Wt],
                     [0, supersample / Ht, (0.5 * supersample + 1) / Ht], [0, 0, 1]])


def projector_coc(proj: PinholeCamera, X_world: np.ndarray) -> np.ndarray:
    """Signed blur diameter, in projector pixels, of the projector's thin lens at each world point
    (c = A·fx·(1/s − 1/z), z the point's projector depth: + behind the sharp plane, − in front;
    generator.cameras.camera.ThinLens.coc_px). (..., 3) float → (...) float64; NaN where the
    point is NaN or behind the projector. ``proj.lens`` must be set."""
    X = np.asarray(X_world, dtype=np.float64)
    z = (X - proj.C) @ proj.R[2]
    with np.errstate(invalid="ignore"):
        return np.where(z > 0, proj.lens.coc_px(z, proj.K[0, 0]), np.nan)


def projector_texture(image: np.ndarray, fill_factor: float = 1.0) -> np.ndarray:
    """A pattern (H, W) or (H, W, 3) in [0, 1] → the emitter's texture (Ht, Wt, 3) float32.

    Supersampled with the LCD raster when ``fill_factor`` < 1, and framed by a 1-texel black
    border (see the module docstring).
    """
    img = np.asarray(image, dtype=np.float32)
    if img.ndim == 2:
        img = np.repeat(img[..., None], 3, axis=-1)
    s = supersample_factor(fill_factor)
    if s > 1:
        img = np.repeat(np.repeat(img, s, axis=0), s, axis=1)
        lit = lit_subtexels(fill_factor, s)
        lo = (s - lit) // 2
        cell = np.zeros(s, dtype=np.float32)
        cell[lo : lo + lit] = 1
        H, W = image.shape[:2]
        raster = np.outer(np.tile(cell, H), np.tile(cell, W))
        img = img * raster[..., None]
    out = np.zeros((img.shape[0] + 2, img.shape[1] + 2, 3), dtype=np.float32)
    out[1:-1, 1:-1] = img
    return out


def projector_pixels(proj: PinholeCamera, X_world: np.ndarray) -> np.ndarray:
    """Projector pixel (u, v) in OpenCV pixels of each world point; NaN outside the image.

    X_world : (..., 3) float, metres (NaN rows stay NaN). Returns (..., 2) float64.
    Outside means behind the projector or beyond the pixel edges [-0.5, W - 0.5].
    """
    X = np.asarray(X_world, dtype=np.float64)
    Xp = (X - proj.C) @ np.ascontiguousarray(proj.R.T)
    with np.errstate(invalid="ignore", divide="ignore"):
        q = Xp @ np.ascontiguousarray(proj.K.T)
        uv = q[..., :2] / q[..., 2:3]
    inside = (Xp[..., 2] > 0) & (uv[..., 0] >= -0.5) & (uv[..., 0] <= proj.width - 0.5) \
        & (uv[..., 1] >= -0.5) & (uv[..., 1] <= proj.height - 0.5)
    return np.where(inside[..., None], uv, np.nan)

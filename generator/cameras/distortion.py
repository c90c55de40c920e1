"""Lens distortion: OpenCV radial-tangential ``k1 k2 p1 p2 k3`` (camera geometry; numpy only).

Normalised camera coordinates ``(x, y) = (X/Z, Y/Z)`` map to distorted ``(xd, yd)``::

    r² = x² + y²,  radial = 1 + k1 r² + k2 r⁴ + k3 r⁶
    xd = x · radial + 2 p1 x y + p2 (r² + 2 x²)
    yd = y · radial + p1 (r² + 2 y²) + 2 p2 x y
    (u, v, 1) = K · (xd, yd, 1)

The renderer is a pinhole, so a distorted image is made from an oversampled pinhole render
(:func:`oversampled_camera`, :func:`resample_to_distorted`) and the ground truth is cast
through :func:`distorted_pixel_rays`. The sensor (:mod:`generator.sensor.model`) takes
radiance already in the delivered image's pixels; it uses the distortion only for the
vignetting's field angle (:func:`field_rays`).

Pixels are OpenCV's: (0, 0) is the centre of the top-left pixel (docs/conventions.md).
"""

from __future__ import annotations

import math

import numpy as np

from generator.errors import UserError
from generator.raster import sample_bilinear
from generator.scene.sensor import Distortion


def _matrix_t(M: np.ndarray) -> np.ndarray:
    """Mᵀ as a C-contiguous array (same result bits). With BLAS on several threads under load a
    transposed view was measured far slower (16 ms against 0.9 ms for (65536, 3) @ (3, 3)); on the
    one BLAS thread the render uses, the two are alike (bench/bench_truth.py, item 1)."""
    return np.ascontiguousarray(M.T)


def pinhole_pixel_rays(K: np.ndarray, width: int, height: int) -> np.ndarray:
    """(H, W, 3) float64 camera-frame rays (z = 1) through each pixel centre: K⁻¹·(u, v, 1)."""
    return pinhole_pixel_rays_flat(K, width, 0, width * height).reshape(height, width, 3)


def pinhole_pixel_rays_flat(K: np.ndarray, width: int, start: int, stop: int) -> np.ndarray:
    """(stop − start, 3) float64: the rays of pixels ``start:stop`` in row-major order (pixel
    i at u = i mod width, v = i // width) — a chunk of :func:`pinhole_pixel_rays` without the
    whole image's rays in memory (a 1360×904 camera's are 28 MB)."""
    index = np.arange(start, stop)
    v, u = np.divmod(index, width)
    uv1 = np.stack([u.astype(np.float64), v.astype(np.float64), np.ones(len(index))], axis=-1)
    return uv1 @ _matrix_t(np.linalg.inv(K))


def field_rays(K: np.ndarray, width: int, height: int, coeffs: Distortion | None) -> np.ndarray:
    """(H, W, 3) float64 camera-frame rays (z = 1) through each pixel centre, distorted or not.

    All-zero coefficients take the pinhole path here (K⁻¹ directly), whereas
    ``PinholeCamera.pixel_rays_camera`` undistorts whenever coefficients are given; the two
    agree to rounding, and each keeps its own rule so that their outputs stay bit-identical."""
    if coeffs is not None and any(coeffs):
        return distorted_pixel_rays(K, coeffs, width, height)
    return pinhole_pixel_rays(K, width, height)


def _coeffs(coeffs) -> tuple[float, float, float, float, float]:
    """(k1, k2, p1, p2, k3) floats from 4 or 5 numbers; None is no distortion (zeros)."""
    c = (0.0,) * 5 if coeffs is None else tuple(float(v) for v in coeffs)
    if len(c) == 4:
        c = (*c, 0.0)
    if len(c) != 5:
        raise ValueError(f"distortion needs (k1, k2, p1, p2[, k3]), got {len(c)} coefficients")
    return c


def distort_points(xy: np.ndarray, coeffs) -> np.ndarray:
    """(..., 2) float normalised camera coordinates (x/z, y/z) → (..., 2) float64 distorted ones."""
    k1, k2, p1, p2, k3 = _coeffs(coeffs)
    xy = np.asarray(xy, dtype=np.float64)
    x, y = xy[..., 0], xy[..., 1]
    r2 = x * x + y * y
    radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
    yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
    return np.stack([xd, yd], axis=-1)


def undistort_points(xy_distorted: np.ndarray, coeffs, iterations: int = 50, tol: float = 1e-12) -> np.ndarray:
    """(..., 2) distorted normalised coordinates → (..., 2) float64 undistorted ones.

    Newton's method on distort(x) = xd with the analytic Jacobian, from x = xd, until every
    residual |distort(x) − xd| is below ``tol`` (normalised units; 1e-12 is ~1e-9 px at
    f = 1000 px) or ``iterations`` steps (realistic lenses need 3 or 4). NaN where it did not
    converge, or where it reached a solution beyond the distortion's fold (a Jacobian that is
    not positive definite): there the model is not invertible.
    """
    c = _coeffs(coeffs)
    target = np.asarray(xy_distorted, dtype=np.float64)
    flat = target.reshape(-1, 2)
    out = np.empty_like(flat)
    chunk = 1 << 16  # cache-sized blocks: several times faster than whole-image temporaries
    for s in range(0, len(flat), chunk):
        out[s : s + chunk] = _undistort_block(flat[s : s + chunk], c, iterations, tol)
    return out.reshape(target.shape)


def _undistort_block(target: np.ndarray, c, iterations: int, tol: float) -> np.ndarray:
    k1, k2, p1, p2, k3 = c
    xt, yt = target[:, 0], target[:, 1]
    x, y = xt.copy(), yt.copy()
    ok = np.zeros(len(xt), dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for step in range(iterations + 1):
            xx, yy, xy = x * x, y * y, x * y
            r2 = xx + yy
            radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
            fx = x * radial + 2.0 * p1 * xy + p2 * (r2 + 2.0 * xx) - xt
            fy = y * radial + p1 * (r2 + 2.0 * yy) + 2.0 * p2 * xy - yt
            dradial = 2.0 * (k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2))  # 2 · d radial / d r²
            a = radial + xx * dradial + 2.0 * p1 * y + 6.0 * p2 * x  # Jacobian [[a, b], [b, d]]
            b = xy * dradial + 2.0 * p1 * x + 2.0 * p2 * y
            d = radial + yy * dradial + 6.0 * p1 * y + 2.0 * p2 * x
            det = a * d - b * b
            ok = (np.abs(fx) < tol) & (np.abs(fy) < tol)
            if step == iterations or ok.all():
                break
            x = x - (d * fx - b * fy) / det
            y = y - (a * fy - b * fx) / det
    ok &= (det > 0) & (a > 0)
    return np.where(ok[:, None], np.stack([x, y], axis=-1), np.nan)


def pixels_to_normalised(uv: np.ndarray, K: np.ndarray) -> np.ndarray:
    """(..., 2) pixels (u, v) → (..., 2) float64 (x, y) with (x, y, 1) = K⁻¹ (u, v, 1) (skew included)."""
    K = np.asarray(K, dtype=np.float64)
    fx, s, cx, fy, cy = K[0, 0], K[0, 1], K[0, 2], K[1, 1], K[1, 2]
    y = (uv[..., 1] - cy) / fy
    x = (uv[..., 0] - cx - s * y) / fx
    return np.stack([x, y], axis=-1)


def normalised_to_pixels(xy: np.ndarray, K: np.ndarray) -> np.ndarray:
    """(..., 2) normalised (x, y) → (..., 2) float64 pixels: (u, v, 1) = K (x, y, 1)."""
    K = np.asarray(K, dtype=np.float64)
    u = K[0, 0] * xy[..., 0] + K[0, 1] * xy[..., 1] + K[0, 2]
    v = K[1, 1] * xy[..., 1] + K[1, 2]
    return np.stack([u, v], axis=-1)


def _undistort_or_fail(xy_distorted: np.ndarray, coeffs, what: str) -> np.ndarray:
    xy = undistort_points(xy_distorted, coeffs)
    if not np.isfinite(xy).all():
        raise UserError(f"distortion {list(_coeffs(coeffs))} is not invertible over {what}: the radial-"
                        "tangential model folds back inside the image (check the signs and sizes of k1, k2, k3)")
    return xy


def distorted_pixel_rays(K: np.ndarray, coeffs, width: int, height: int) -> np.ndarray:
    """(H, W, 3) float64 camera-frame rays (x, y, 1) whose projection through K and the
    distortion is each pixel centre (u, v) = (i, j): the rays to cast for ground truth in the
    distorted image's pixels (as PinholeCamera.pixel_rays_camera without distortion).
    Raises UserError where the distortion cannot be inverted inside the image."""
    v, u = np.mgrid[0:height, 0:width].astype(np.float64)
    xy = _undistort_or_fail(pixels_to_normalised(np.stack([u, v], axis=-1), K), coeffs, "the image")
    return np.concatenate([xy, np.ones((height, width, 1))], axis=-1)


def oversampled_camera(K: np.ndarray, width: int, height: int, coeffs,
                       factor: int) -> tuple[np.ndarray, tuple[int, int]]:
    """(K_over (3, 3) float64, (width_over, height_over)): the pinhole render that covers the
    whole distorted image (pixel edges [−½, W − ½] × [−½, H − ½]) at ``factor`` times the
    resolution, with a margin of at least one render pixel for bilinear sampling.

    K_over = [[f·fx, f·s, f·(cx + ½) − ½ + mx], [0, f·fy, f·(cy + ½) − ½ + my], [0, 0, 1]] with
    integer margins mx, my: without distortion the render's pixel edges align with the output's
    (as PinholeCamera.scaled), so :func:`resample_to_distorted` is then an exact box average.
    Same R and C as the camera.
    """
    K = np.asarray(K, dtype=np.float64)
    f = float(factor)
    if not f >= 1:
        raise ValueError(f"factor must be >= 1, got {factor}")
    # Boundary of the distorted image at quarter-pixel steps: the undistortion maps it to the
    # boundary of the region the render must cover (the map is one-to-one inside the image).
    us = np.arange(-0.5, width - 0.5 + 1e-9, 0.25)
    vs = np.arange(-0.5, height - 0.5 + 1e-9, 0.25)
    edge = np.concatenate([
        np.stack([us, np.full_like(us, -0.5)], -1), np.stack([us, np.full_like(us, height - 0.5)], -1),
        np.stack([np.full_like(vs, -0.5), vs], -1), np.stack([np.full_like(vs, width - 0.5), vs], -1),
    ])
    xy = _undistort_or_fail(pixels_to_normalised(edge, K), coeffs, "the image's border")
    K0 = np.array([[f * K[0, 0], f * K[0, 1], f * (K[0, 2] + 0.5) - 0.5],
                   [0.0, f * K[1, 1], f * (K[1, 2] + 0.5) - 0.5], [0.0, 0.0, 1.0]])
    uv = normalised_to_pixels(xy, K0)
    # +0.25 output px of slack covers the border curve bulging between its samples.
    slack = 1.0 + 0.25 * f
    mx = max(0, math.ceil(slack - uv[:, 0].min()))
    my = max(0, math.ceil(slack - uv[:, 1].min()))
    w_over = math.floor(uv[:, 0].max() + mx + slack) + 2
    h_over = math.floor(uv[:, 1].max() + my + slack) + 2
    K_over = K0.copy()
    K_over[0, 2] += mx
    K_over[1, 2] += my
    return K_over, (int(w_over), int(h_over))


def distorted_sample_positions(K_over: np.ndarray, K: np.ndarray, coeffs, size: tuple[int, int],
                               factor: int) -> np.ndarray:
    """(H, W, factor², 2) float64: where the sub-positions of each distorted output pixel fall
    in the oversampled pinhole render's pixels (u, v). Sub-positions are the centres of a
    factor × factor grid over the pixel [u − ½, u + ½] × [v − ½, v + ½]. Reusable for every
    shot of a camera (the geometry does not change); 16·factor² bytes per output pixel
    (177 MB for 1360 × 904 at factor 3), ~3 s there."""
    return _sample_positions(K_over, K, coeffs, size, factor, 0, size[1])


def _sample_positions(K_over, K, coeffs, size, factor, row0: int, row1: int) -> np.ndarray:
    width = size[0]
    n = int(factor)
    if n < 1 or n != factor:
        raise ValueError(f"factor must be an integer >= 1, got {factor}")
    offsets = (np.arange(n) + 0.5) / n - 0.5
    oy, ox = np.meshgrid(offsets, offsets, indexing="ij")
    sub = np.stack([ox.ravel(), oy.ravel()], axis=-1)  # (n², 2)
    v, u = np.mgrid[row0:row1, 0:width].astype(np.float64)
    uv = np.stack([u, v], axis=-1)[:, :, None, :] + sub[None, None]
    xy = _undistort_or_fail(pixels_to_normalised(uv, K), coeffs, "the image")
    return normalised_to_pixels(xy, K_over)


def _sample_render(image: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """(h, w, C) float64 ``image`` interpolated bilinearly at (..., 2) pixel positions (OpenCV
    centres) → (..., C) float64. Positions must lie within [0, w − 1] × [0, h − 1] (ValueError
    otherwise: the render does not cover the distorted image)."""
    h, w = image.shape[:2]
    u, v = uv[..., 0], uv[..., 1]
    if not (np.all(u >= 0) and np.all(u <= w - 1) and np.all(v >= 0) and np.all(v <= h - 1)):
        raise ValueError("sample positions fall outside the oversampled image (is K_over from oversampled_camera?)")
    return sample_bilinear(image, u, v)


def resample_to_distorted(oversampled_image: np.ndarray, K_over: np.ndarray, K: np.ndarray, coeffs,
                          size: tuple[int, int], factor: int, positions: np.ndarray | None = None) -> np.ndarray:
    """The distorted image, by area averaging of an oversampled pinhole render.

    Each output pixel (the optics' image on the sensor, distorted) is the mean of
    factor × factor sub-positions spread evenly over its footprint; each sub-position is
    undistorted exactly (:func:`undistort_points`) and the render is sampled there bilinearly.

    Accuracy: sub-positions are undistorted exactly (Newton, 1e-12), so nothing is displaced;
    the only approximation is the filter. The effective pixel filter is the output pixel's box
    (a factor²-point quadrature of it) convolved with the bilinear tent (variance 1/6 render
    px²) and the render's own pixel box (1/12 render px² when rendered with a box filter): an
    extra blur of at most 0.5/factor output px rms. Measured (tests/test_sensor_model.py, 1.2 px
    Gaussian spots, k1 = −0.2, factor 3): spot centroids within 0.005 px of those of an exact
    16×16-point area integral, and within 0.011 px of distort_points (the rest is the spot's
    own lens-induced asymmetry); pixel values within 1 % of the spot peak. Without distortion
    and with an integer factor the tent vanishes: an exact box average of the render's pixels.

    Parameters
    ----------
    oversampled_image : (h, w, C) or (h, w) float, linear radiance rendered with K_over
    K_over : (3, 3) from :func:`oversampled_camera`; K : (3, 3) the distorted camera's
    coeffs : (k1, k2, p1, p2, k3); size : (W, H) of the output; factor : sub-positions per side
    positions : optional, :func:`distorted_sample_positions` of the same arguments (reuse per
        camera); without it they are computed row block by row block (bounded memory).

    Returns (H, W, C) or (H, W) float32.
    """
    width, height = size
    img = np.asarray(oversampled_image)
    if positions is not None and positions.shape[:3] != (height, width, int(factor) ** 2):
        raise ValueError(f"positions have shape {positions.shape}, expected ({height}, {width}, {int(factor) ** 2}, 2)")
    img64 = np.asarray(img, dtype=np.float64)
    if img64.ndim == 2:
        img64 = img64[..., None]
    out = np.empty((height, width, img64.shape[2]), dtype=np.float32)
    rows = max(1, 1_000_000 // max(1, width * int(factor) ** 2))  # bound memory per chunk
    for r in range(0, height, rows):
        r1 = min(height, r + rows)
        pos = positions[r:r1] if positions is not None else _sample_positions(K_over, K, coeffs, size, factor, r, r1)
        out[r:r1] = _sample_render(img64, pos).mean(axis=2)
    return out[..., 0] if img.ndim == 2 else out


def distortion_json(coeffs) -> dict:
    """The camera file's "distortion" entry: OpenCV order, normalised-coordinate convention."""
    if coeffs is None:
        return {"model": "none", "coefficients": []}
    return {"model": "opencv", "coefficients": [float(c) + 0.0 for c in _coeffs(coeffs)],
            "order": "k1 k2 p1 p2 k3",
            "convention": "applied to normalised camera coordinates (x/z, y/z) before K, as cv2.projectPoints"}

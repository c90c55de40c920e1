"""Resampling an image through a homography (OpenCV), e.g. into a rectified camera's frame.

OpenCV pixels: (0, 0) is the centre of the top-left pixel (docs/conventions.md); OpenCV's
``warpPerspective`` uses the same convention, so a homography from
:func:`generator.cameras.rectify.rectify_pair` goes to it unchanged.
"""

from __future__ import annotations

import numpy as np

#: Interpolation names → the names of OpenCV's flags (OpenCV is imported by :func:`warp_image`
#: only: a render without rectified images does not load it, about 17 MB).
INTERPOLATIONS: dict[str, str] = {
    "nearest": "INTER_NEAREST",
    "linear": "INTER_LINEAR",
    "cubic": "INTER_CUBIC",
    "lanczos4": "INTER_LANCZOS4",
}
_CV_DTYPES = (np.uint8, np.uint16, np.int16, np.float32, np.float64)


def warp_image(image: np.ndarray, H: np.ndarray, size: tuple[int, int], interpolation: str = "linear",
               border_value: float = 0.0) -> np.ndarray:
    """Resample an original image into the rectified frame: ``out(x) = image(H^-1·x)``.

    OpenCV's integer coordinates are pixel centres, as ours are, so ``H`` (original →
    rectified OpenCV pixels, from :func:`generator.cameras.rectify.rectify_pair`) goes to
    ``cv2.warpPerspective`` unchanged. Note that OpenCV's bilinear/bicubic resampling quantises the source position to
    1/32 px (``INTER_BITS = 5``): values land within 1/64 px of where H says. Its "cubic" is
    Keys' kernel with a = −0.75, which does not reproduce a linear ramp (shifts of up to about
    0.04 of the ramp's step at fractional positions): prefer "linear" where sub-pixel geometry
    matters.

    Parameters
    ----------
    image : (h, w) or (h, w, C) array
        uint8, uint16, int16, float32, float64 natively; bool and other integer types go
        through float64 and come back in their own type (use "nearest" for labels and masks).
    H : (3, 3) float64
        Homography original → rectified pixels.
    size : (width, height)
        Size of the rectified image, pixels.
    interpolation : "nearest" | "linear" | "cubic" | "lanczos4"
    border_value : float
        Value of rectified pixels whose source point ``H^-1·x`` lies outside the original image
        area ``[−0.5, w − 0.5] × [−0.5, h − 0.5]`` (e.g. ``np.nan`` for float images); inside
        it, within half a pixel of the outer pixel centres, the edge pixels are held.

    Returns
    -------
    (height, width[, C]) array, the input's dtype.
    """
    import cv2  # lazy: see INTERPOLATIONS

    if interpolation not in INTERPOLATIONS:
        raise ValueError(f"interpolation must be one of {list(INTERPOLATIONS)}, got {interpolation!r}")
    img = np.asarray(image)
    if img.ndim not in (2, 3):
        raise ValueError(f"image must be (h, w) or (h, w, C), got shape {img.shape}")
    dtype = img.dtype
    work = img if dtype.type in _CV_DTYPES else img.astype(np.float64)
    w, h = int(size[0]), int(size[1])
    flags = getattr(cv2, INTERPOLATIONS[interpolation])
    H = np.asarray(H, dtype=np.float64)

    def warp(channels: np.ndarray) -> np.ndarray:
        n = 1 if channels.ndim == 2 else channels.shape[2]
        # Edge pixels replicated, so that a NaN border value cannot leak into valid pixels
        # through zero interpolation weights; the outside is set afterwards, geometrically.
        out = cv2.warpPerspective(np.ascontiguousarray(channels), H, (w, h), flags=flags,
                                  borderMode=cv2.BORDER_REPLICATE)
        return out.reshape(h, w, n) if channels.ndim == 3 else out

    if work.ndim == 3:
        # cv2 warps at most 4 channels at a time; (h, w, 1) must keep its channel axis.
        out = np.concatenate([warp(work[:, :, i : i + 4]) for i in range(0, work.shape[2], 4)], axis=2)
    else:
        out = warp(work)
    outside = ~valid_region(H, (img.shape[1], img.shape[0]), (w, h))
    out[outside] = border_value
    if out.dtype != dtype:
        if dtype == np.bool_:
            out = out >= 0.5
        elif np.issubdtype(dtype, np.integer):
            info = np.iinfo(dtype)
            out = np.clip(np.rint(out), info.min, info.max).astype(dtype)
        else:
            out = out.astype(dtype)
    return out


def valid_region(H: np.ndarray, source_size: tuple[int, int], size: tuple[int, int]) -> np.ndarray:
    """(height, width) bool: rectified pixels whose centre maps (by ``H^-1``) inside the original
    image area ``[−0.5, w − 0.5] × [−0.5, h − 0.5]`` (``source_size = (w, h)``)."""
    w, h = int(size[0]), int(size[1])
    v, u = np.mgrid[0:h, 0:w].astype(np.float64)
    x = np.stack([u, v, np.ones_like(u)], axis=-1) @ np.ascontiguousarray(np.linalg.inv(np.asarray(H, float)).T)
    with np.errstate(divide="ignore", invalid="ignore"):
        us, vs = x[..., 0] / x[..., 2], x[..., 1] / x[..., 2]
    sw, sh = source_size
    return (x[..., 2] > 0) & (us >= -0.5) & (us <= sw - 0.5) & (vs >= -0.5) & (vs <= sh - 0.5)

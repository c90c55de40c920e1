"""The report's images of a dataset: 8-bit thumbnails, ground-truth maps for the eye, colour scale bars.

Depth and disparity are colour-mapped over each map's own range, normals shown as RGB = (n + 1)/2,
object labels in light colours, masks as they are; every map is sampled at pixel centres (nearest,
every k-th pixel for large images). Each builder writes one PNG and returns its meta (size, range).
"""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np

from generator import io

THUMB_WIDTH = 160  # px, gallery thumbnails


SMALL_THUMB_WIDTH = 96  # px, thumbnails of a block with more than HUGE_BLOCK shots


HUGE_BLOCK = 60


TRUTH_WIDTH = 180  # px, ground-truth maps


BACKGROUND = (150, 150, 150)  # colour of "no surface" pixels in float maps (not a unit normal's colour)

# scalar layers: (unit, colormap)
_SCALAR = {"depth": ("m", "viridis"), "range": ("m", "viridis"), "disparity": ("px", "plasma")}


def _write_png(path: Path, image: np.ndarray) -> None:
    """8-bit PNG without the fsync: the report is derived data, rebuilt from the dataset whenever
    its cache entry is missing."""
    io.write_png(path, image, durable=False)


def thumbnail(image: np.ndarray, dst: Path, width: int) -> dict:
    """8-bit RGB thumbnail of a delivered PNG's pixels (area average), at most ``width`` px wide."""
    h, w = image.shape[:2]
    tw = min(width, w)
    th = max(1, round(h * tw / w))
    if (tw, th) != (w, h):
        image = cv2.resize(image, (tw, th), interpolation=cv2.INTER_AREA)
    if image.dtype == np.uint16:
        image = ((image.astype(np.uint32) + 128) // 257).astype(np.uint8)
    _write_png(dst, image)
    return {"width": tw, "height": th}


def stride(w: int) -> int:
    return max(1, math.ceil(w / TRUTH_WIDTH))


def _sample(a: np.ndarray) -> np.ndarray:
    """Nearest-neighbour subsampling: the truth at every k-th pixel centre (k from the width)."""
    k = stride(a.shape[1])
    return a[::k, ::k]


_LUTS: dict[str, np.ndarray] = {}


def _lut(name: str) -> np.ndarray:
    if name not in _LUTS:
        import matplotlib  # lazy: matplotlib takes ~0.1 s to import; only the report's pictures use it

        _LUTS[name] = np.round(matplotlib.colormaps[name](np.linspace(0, 1, 256))[:, :3] * 255).astype(np.uint8)
    return _LUTS[name]


def scalar_map(layer: np.ndarray, dst: Path, cmap: str) -> dict:
    """A scalar truth layer as Dataset.truth gives it, colour-mapped over its own range; of a
    (H, W, 2) layer (coc: diameter, signed diameter) the first channel."""
    a = _sample(layer[..., 0] if layer.ndim == 3 else layer)
    finite = np.isfinite(a)
    out = np.empty(a.shape + (3,), np.uint8)
    out[:] = BACKGROUND
    lo = hi = None
    if finite.any():
        lo, hi = float(a[finite].min()), float(a[finite].max())
        span = hi - lo if hi > lo else 1.0
        idx = np.clip(np.round((a[finite] - lo) / span * 255), 0, 255).astype(np.intp)
        out[finite] = _lut(cmap)[idx]
    _write_png(dst, out)
    return {"width": out.shape[1], "height": out.shape[0], "min": lo, "max": hi,
            "valid": float(finite.mean())}


def vector_map(layer: np.ndarray, dst: Path, scale: tuple[float, ...], offset: tuple[float, ...]) -> dict:
    """A (H, W, k) truth layer (k ≤ 3: normals X, Y, Z or projector u, v) as RGB = channel · scale +
    offset (clipped to [0, 1]); NaN → background."""
    a = _sample(layer)
    finite = np.isfinite(a).all(axis=-1)
    rgb = np.zeros(a.shape[:2] + (3,), np.float32)
    for i in range(a.shape[2]):
        rgb[..., i] = a[..., i] * scale[i] + offset[i]
    out = np.empty(a.shape[:2] + (3,), np.uint8)
    out[:] = BACKGROUND
    out[finite] = np.round(np.clip(rgb[finite], 0, 1) * 255).astype(np.uint8)
    _write_png(dst, out)
    return {"width": out.shape[1], "height": out.shape[0], "valid": float(finite.mean())}


def label_colours(n: int) -> np.ndarray:
    """(n + 1, 3) uint8: 0 black (background), then light colours by object index (tab20's light
    half, Pastel1, Set3, repeating), distinct from the saturated tab10 of the camera blocks."""
    import matplotlib  # lazy: as in _lut

    tab20, pastel, set3 = (matplotlib.colormaps[k] for k in ("tab20", "Pastel1", "Set3"))
    palette = [tab20(2 * i + 1) for i in range(10)] + [pastel(i) for i in range(9)] + [set3(i) for i in range(12)]
    colours = [(0, 0, 0)] + [tuple(int(round(c * 255)) for c in palette[i % len(palette)][:3]) for i in range(n)]
    return np.array(colours, np.uint8)


def labels_map(labels: np.ndarray, dst: Path, n_objects: int) -> dict:
    a = _sample(labels).astype(np.intp)
    colours = label_colours(n_objects)
    out = colours[np.clip(a, 0, n_objects)]
    _write_png(dst, out)
    return {"width": out.shape[1], "height": out.shape[0], "present": sorted(int(v) for v in np.unique(a) if v)}


def mask_map(mask: np.ndarray, dst: Path) -> dict:
    a = _sample(mask)
    if a.dtype == np.uint16:
        a = (a >> 8).astype(np.uint8)
    a = np.ascontiguousarray(a)
    _write_png(dst, a)
    return {"width": a.shape[1], "height": a.shape[0], "share": float((a > 0).mean())}


def scale_bar(dst: Path, cmap: str) -> dict:
    bar = np.repeat(_lut(cmap)[None], 10, axis=0)
    _write_png(dst, bar)
    return {"width": 256, "height": 10}


def scalar_unit(name: str) -> tuple[str, str]:
    if name in _SCALAR:
        return _SCALAR[name]
    if "coc" in name or "defocus" in name or "blur" in name:
        return ("m" if name.endswith("_m") else "px", "inferno")
    return ("", "cividis")


__all__ = ["THUMB_WIDTH", "SMALL_THUMB_WIDTH", "HUGE_BLOCK", "TRUTH_WIDTH", "BACKGROUND", "thumbnail", "stride",
           "scalar_map", "vector_map", "label_colours", "labels_map", "mask_map", "scale_bar", "scalar_unit"]

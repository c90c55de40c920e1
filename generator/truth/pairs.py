"""Stereo truth of a rectified pair, from its cameras' ray-cast truth read back from disk (numpy only).

Both rectified cameras get a disparity map (Middlebury sign), an occlusion mask (seen here,
hidden from the other camera) and a non-occlusion mask (generator.truth.stereo).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from generator import io
from generator.cameras.camera import PinholeCamera
from generator.cameras.rectify import disparity_from_depth
from generator.truth.layers import Output, read_depth, read_vectors
from generator.truth.stereo import nonocc_mask, occlusion_mask


def pair_layers(cam: PinholeCamera) -> dict[str, str]:
    """Layer name → path relative to the dataset of the stereo truth of a rectified camera."""
    base = f"truth/{cam.id}"
    return {"disparity": f"{base}/disparity.exr", "occlusion": f"{base}/occlusion.png",
            "nonocc": f"{base}/nonocc.png"}


def _write_disparity(path: Path, disparity: np.ndarray) -> None:
    io.write_exr(path, {"D": disparity})


def pair_outputs(root: Path, pair, truth: dict[str, dict[str, str]]) -> list[Output]:
    """The stereo truth files of both cameras of ``pair`` (a cameras.rectify.RectifiedPair).

    ``truth``: camera id → layer name → path relative to ``root``, where the rectified cameras'
    depth and position are already written. Disparity: (H, W) float32 pixels,
    d = x0 − x1 (horizontal) or y0 − y1 (vertical), +inf where no surface; masks (H, W) uint8.
    """
    out: list[Output] = []
    depth = {c.id: read_depth(root / truth[c.id]["depth"]) for c in (pair.cam0, pair.cam1)}
    for cam, other in ((pair.cam0, pair.cam1), (pair.cam1, pair.cam0)):
        d = disparity_from_depth(depth[cam.id], cam.K, pair.baseline, pair.doffs, pair.axis)
        position = read_vectors(root / truth[cam.id]["position"])
        occluded = occlusion_mask(position, cam, other, depth[other.id])
        layers = pair_layers(cam)
        out.append((layers["disparity"], _write_disparity, d))
        out.append((layers["occlusion"], io.write_png, np.where(occluded & np.isfinite(d), 255, 0).astype(np.uint8)))
        out.append((layers["nonocc"], io.write_png, nonocc_mask(d, occluded)))
    return out

"""The benchmark's uniformity mask: where an image's texture is too weak to match (numpy only)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from generator import io
from generator.truth.masks import grey8, textureless

UNIFORM_WINDOW, UNIFORM_THRESHOLD = 3, 4.0


def uniformity_path(camera_id: str) -> str:
    """The mask's path relative to the dataset."""
    return f"truth/{camera_id}/uniformity.png"


def uniformity_mask(png: Path) -> np.ndarray:
    """(H, W) uint8, 255 where the texture is too weak to match: the mean squared horizontal
    grey-level difference (8-bit) over a 3×3 window is below 4 (Scharstein & Szeliski 2002's
    textureless rule; plasterbench evaluate scores its uniform mask with this layer, see
    generator.evaluate.masks). ``png``: a delivered 8/16-bit image."""
    grey = grey8(io.read_png(png))
    return np.where(textureless(grey, UNIFORM_WINDOW, UNIFORM_THRESHOLD), 255, 0).astype(np.uint8)

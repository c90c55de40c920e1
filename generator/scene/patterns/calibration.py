"""Chessboards for projector calibration (seed 000): generator ``chessboard``."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from generator.scene.patterns.base import DEFAULT_RESOLUTION, check_resolution, parse_params, pixel_coordinates
from generator.scene.patterns.frames import FrameSpec, Generator
from generator.scene.schema import to_plain


@dataclass(frozen=True, kw_only=True)
class ChessboardParams:
    """Squares of ``square_px`` projector pixels; the square whose top-left pixel is
    ``offset_px`` = (x, y) is ``high`` (white), its neighbours ``low``."""

    square_px: int = 64
    offset_px: tuple[int, int] = (0, 0)
    low: float = 0.0
    high: float = 1.0

    def _check(self, fail) -> None:
        if self.square_px < 1:
            fail("square_px", f"must be >= 1, got {self.square_px}")
        for key in ("low", "high"):
            if not 0 <= getattr(self, key) <= 1:
                fail(key, f"must be within [0, 1], got {getattr(self, key)}")


def chessboard(resolution: tuple[int, int] = DEFAULT_RESOLUTION, **params) -> np.ndarray:
    """Chessboard, (H, W) float32: ``high`` where ⌊(x − ox)/s⌋ + ⌊(y − oy)/s⌋ is even, else ``low``."""
    p = parse_params(ChessboardParams, params)
    width, height = check_resolution(resolution)
    cx = (pixel_coordinates(width) - p.offset_px[0]) // p.square_px
    cy = (pixel_coordinates(height) - p.offset_px[1]) // p.square_px
    even = ((cy[:, None] + cx[None, :]) % 2) == 0
    return np.where(even, p.high, p.low).astype(np.float32)


def chessboard_corners(resolution: tuple[int, int] = DEFAULT_RESOLUTION, **params) -> np.ndarray:
    """Inner corners of :func:`chessboard` in OpenCV projector pixels, (N, 2) float64 (u, v).

    Square edges lie between pixels, at ``offset + k·square_px − ½``; the corners strictly
    inside the image ``(−½, W − ½) × (−½, H − ½)``, row-major (v outer, u inner).
    """
    p = parse_params(ChessboardParams, params)
    width, height = check_resolution(resolution)

    def edges(n: int, o: int) -> np.ndarray:
        s = p.square_px
        k = np.arange(math.floor(-o / s) - 1, math.ceil((n - o) / s) + 2)
        e = o + k * s - 0.5
        return e[(e > -0.5) & (e < n - 0.5)]

    u, v = edges(width, p.offset_px[0]), edges(height, p.offset_px[1])
    uu, vv = np.meshgrid(u, v)
    return np.stack([uu.ravel(), vv.ravel()], axis=1)




def _build_chessboard(p: ChessboardParams, resolution, seed) -> list[FrameSpec]:
    kw = to_plain(p)
    return [FrameSpec(None, "texture", lambda: chessboard(resolution, **kw))]


# The registry entry (:data:`generator.scene.patterns.registry.GENERATORS`).
GENERATOR = Generator(ChessboardParams, _build_chessboard, False, "chessboard (projector calibration)")

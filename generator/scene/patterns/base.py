"""Shared vocabulary of the pattern generators: resolution, coded axes, pixel coordinates, parameters.

OpenCV pixels: the centre of the top-left pixel is (0, 0), x (column, u) right, y (row, v) down.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Literal

import numpy as np

from generator.errors import UserError
from generator.scene.schema import parse_dataclass

DEFAULT_RESOLUTION: tuple[int, int] = (1024, 768)
"""(width, height) in projector pixels: the benchmark's LCD projector (seed 000)."""

MAX_PIXELS = 8192 * 8192

Axis = Literal["col", "row"]
AxisChoice = Literal["both", "col", "row"]


def check_resolution(resolution: tuple[int, int], path: str | None = None) -> tuple[int, int]:
    try:
        width, height = (int(v) for v in resolution)
    except (TypeError, ValueError):
        raise UserError(f"expected a resolution (width, height), got {resolution!r}", path=path) from None
    if width < 1 or height < 1 or width * height > MAX_PIXELS:
        raise UserError(f"resolution must be at least 1×1 and at most {MAX_PIXELS} pixels, got {width}×{height}",
                        path=path)
    return width, height


def axes_of(choice: str) -> tuple[Axis, ...]:
    return ("col", "row") if choice == "both" else (choice,)  # type: ignore[return-value]


def check_range(fail, key: str, pair: tuple[float, float], low: float | None = None, positive: bool = False) -> None:
    lo, hi = pair
    if lo > hi:
        fail(key, f"expected [min, max] with min <= max, got [{lo}, {hi}]")
    if positive and not lo > 0:
        fail(key, f"must be > 0, got [{lo}, {hi}]")
    if low is not None and lo < low:
        fail(key, f"must be >= {low}, got [{lo}, {hi}]")


def pixel_coordinates(n: int) -> np.ndarray:
    """Pixel-centre coordinates 0 … n−1 (OpenCV) as (n,) int64."""
    return np.arange(n, dtype=np.int64)


def on_axis(resolution: tuple[int, int], axis: Axis, profile: np.ndarray) -> np.ndarray:
    """Broadcast a 1-D profile (W,) for 'col' or (H,) for 'row' to (H, W) (or (H, W, C))."""
    width, height = resolution
    if axis == "col":
        out = np.broadcast_to(profile[None, ...], (height, *profile.shape))
    else:
        out = np.broadcast_to(profile[:, None, ...], (profile.shape[0], width, *profile.shape[1:]))
    return np.ascontiguousarray(out, dtype=np.float32)


def parse_params(cls: type, params: Mapping[str, Any]) -> Any:
    """Parse keyword parameters (plain data or tuples) into ``cls``, raising UserError at params.KEY."""
    plain = {k: (list(v) if isinstance(v, tuple) else v) for k, v in params.items()}
    return parse_dataclass(cls, plain, "params")

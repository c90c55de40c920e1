"""One level everywhere, grey or RGB (the blank flood image): generator ``uniform``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from generator.scene.patterns.base import DEFAULT_RESOLUTION, check_resolution, parse_params
from generator.scene.patterns.frames import FrameSpec, Generator
from generator.scene.schema import to_plain


@dataclass(frozen=True, kw_only=True)
class UniformParams:
    """One level everywhere: a grey value or an RGB triple, in [0, 1]."""

    level: float | tuple[float, float, float] = 1.0

    def _check(self, fail) -> None:
        values = self.level if isinstance(self.level, tuple) else (self.level,)
        if any(not 0 <= v <= 1 for v in values):
            fail("level", f"must be within [0, 1], got {self.level}")


def uniform(resolution: tuple[int, int] = DEFAULT_RESOLUTION, **params) -> np.ndarray:
    """(H, W) float32 for a grey level, (H, W, 3) for an RGB level."""
    p = parse_params(UniformParams, params)
    width, height = check_resolution(resolution)
    if isinstance(p.level, tuple):
        return np.broadcast_to(np.asarray(p.level, dtype=np.float32), (height, width, 3)).copy()
    return np.full((height, width), p.level, dtype=np.float32)




def _build_uniform(p: UniformParams, resolution, seed) -> list[FrameSpec]:
    kw = to_plain(p)
    return [FrameSpec(None, "texture", lambda: uniform(resolution, **kw))]


# The registry entry (:data:`generator.scene.patterns.registry.GENERATORS`).
GENERATOR = Generator(UniformParams, _build_uniform, False, "one level everywhere (blank)")

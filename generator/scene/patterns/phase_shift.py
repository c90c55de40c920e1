"""N-step sinusoidal phase shift (FORMATS.md: I_n = A + B cos(φ + 2πn/N)): generator ``phase_shift``."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from generator.scene.patterns.base import Axis, AxisChoice, axes_of, on_axis, pixel_coordinates
from generator.scene.patterns.frames import FrameSpec, Generator


@dataclass(frozen=True, kw_only=True)
class PhaseShiftParams:
    """N-step sinusoidal phase shift; φ = 2π·x / period_px + phase (x: the pixel column or row)."""

    steps: int = 4
    period_px: float = 32.0
    axis: AxisChoice = "col"
    # A and B of I_n = A + B cos(φ + 2πn/N); A − B >= 0 and A + B <= 1.
    offset: float = 0.5
    amplitude: float = 0.5
    # Phase at pixel 0, degrees.
    phase_deg: float = 0.0

    def _check(self, fail) -> None:
        if self.steps < 1:
            fail("steps", f"must be >= 1 (>= 3 to decode), got {self.steps}")
        if not self.period_px > 0:
            fail("period_px", f"must be > 0, got {self.period_px}")
        if self.amplitude < 0:
            fail("amplitude", f"must be >= 0, got {self.amplitude}")
        if self.offset - self.amplitude < -1e-12 or self.offset + self.amplitude > 1 + 1e-12:
            fail("amplitude", f"offset ± amplitude must stay within [0, 1], got {self.offset} ± {self.amplitude}")


def phase_shift_phase(n_pixels: int, period_px: float, phase_deg: float = 0.0) -> np.ndarray:
    """φ(x) = 2π·x / period_px + phase, radians, (n_pixels,) float64 (x: pixel-centre coordinate)."""
    return 2 * np.pi * pixel_coordinates(n_pixels) / period_px + math.radians(phase_deg)


def phase_shift_image(resolution: tuple[int, int], step: int, steps: int, period_px: float, axis: Axis = "col",
                      offset: float = 0.5, amplitude: float = 0.5, phase_deg: float = 0.0) -> np.ndarray:
    """Frame n = ``step`` of N = ``steps``: I_n = A + B cos(φ + 2πn/N) (FORMATS.md), (H, W) float32."""
    width, height = resolution
    phi = phase_shift_phase(width if axis == "col" else height, period_px, phase_deg)
    return on_axis(resolution, axis, offset + amplitude * np.cos(phi + 2 * np.pi * step / steps))


def phase_shift_decode(images: list[np.ndarray] | np.ndarray) -> np.ndarray:
    """Wrapped phase from N ≥ 3 frames: φ = atan2(−Σ I_n sin(2πn/N), Σ I_n cos(2πn/N)) (FORMATS.md).

    ``images``: N arrays (H, W) in sequence order; returns (H, W) float64 radians in (−π, π].
    """
    stack = np.asarray(images, dtype=np.float64)
    n = np.arange(stack.shape[0]).reshape(-1, *([1] * (stack.ndim - 1)))
    delta = 2 * np.pi * n / stack.shape[0]
    return np.arctan2(-(stack * np.sin(delta)).sum(0), (stack * np.cos(delta)).sum(0))




def _build_phase_shift(p: PhaseShiftParams, resolution, seed) -> list[FrameSpec]:
    specs = []
    for axis in axes_of(p.axis):
        for step in range(p.steps):
            tag = f"{axis}_{step:02d}" if (p.steps > 1 or p.axis == "both") else None
            specs.append(FrameSpec(tag, "phase", functools.partial(
                phase_shift_image, resolution, step, p.steps, p.period_px, axis, p.offset, p.amplitude, p.phase_deg),
                axis=axis, info={"step": step, "steps": p.steps, "period_px": p.period_px}))
    return specs


# The registry entry (:data:`generator.scene.patterns.registry.GENERATORS`).
GENERATOR = Generator(PhaseShiftParams, _build_phase_shift, False, "N-step sinusoidal phase shift")

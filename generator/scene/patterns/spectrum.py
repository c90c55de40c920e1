"""The benchmark's colour-spectrum stripes (seed 000, "Structured Light": S_R, S_G, S_B): generator
``color_spectrum``."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from generator.errors import UserError
from generator.scene.patterns.base import (
    DEFAULT_RESOLUTION,
    Axis,
    AxisChoice,
    axes_of,
    check_resolution,
    on_axis,
    pixel_coordinates,
)
from generator.scene.patterns.frames import FrameSpec, Generator


@dataclass(frozen=True, kw_only=True)
class ColorSpectrumParams:
    """Colour-spectrum stripes, one stripe index i ∈ {0 … n} per stripe (seed 000).

    ``n`` set: one image per axis with n + 1 equal stripes. ``n`` null: the benchmark's
    sequence ("Color spectrum textures (10+9 images)"): per axis levels k = 1 … K with
    n = 2^k − 1, K = ``col_levels``/``row_levels``, default ⌊log2 W⌋ / ⌊log2 H⌋ (the finest
    stripes at least 1 px wide: 10 + 9 at 1024×768).
    """

    axis: AxisChoice = "both"
    n: int | None = None
    col_levels: int | None = None
    row_levels: int | None = None
    # G_MAX of the formulas: the number of grey levels (256 for the 8-bit LCD); S ∈ [1, G_MAX − 1].
    g_max: int = 256
    # Round S to whole grey levels, as the LCD shows them.
    quantize: bool = True

    def _check(self, fail) -> None:
        if self.n is not None and self.n < 1:
            fail("n", f"must be >= 1, got {self.n}")
        if self.n is not None and (self.col_levels is not None or self.row_levels is not None):
            fail("n", "give n (one image per axis) or col_levels/row_levels (a sequence), not both")
        for key in ("col_levels", "row_levels"):
            if getattr(self, key) is not None and getattr(self, key) < 1:
                fail(key, f"must be >= 1, got {getattr(self, key)}")
        if self.g_max < 4:
            fail("g_max", f"must be >= 4, got {self.g_max}")


COLOR_SPECTRUM_PHASES = (0.0, 2.0 / 3.0, 4.0 / 3.0)
"""Phase offsets of R, G, B in units of π (seed 000: sin(i/n·π), sin((2/3 + i/n)·π), sin((4/3 + i/n)·π))."""


def color_spectrum_values(i: np.ndarray, n: int, g_max: int = 256, quantize: bool = True) -> np.ndarray:
    """Grey levels S_R, S_G, S_B of stripe indices ``i`` (seed 000), (len(i), 3) float64.

    S_c = sin((φ_c + i/n)·π) · (G_MAX/2 − 1) + G_MAX/2 with φ = 0, 2/3, 4/3; rounded to
    integers when ``quantize``. Divide by G_MAX − 1 for the [0, 1] projector value.
    """
    i = np.asarray(i, dtype=np.float64)
    phases = np.asarray(COLOR_SPECTRUM_PHASES)
    s = np.sin((phases[None, :] + i[:, None] / n) * np.pi) * (g_max / 2 - 1) + g_max / 2
    return np.round(s) if quantize else s


def color_spectrum_index(n_pixels: int, n: int) -> np.ndarray:
    """Stripe index i of each pixel centre along an axis, (n_pixels,) int64.

    n + 1 equal stripes span the axis' extent [−½, n_pixels − ½]: i = ⌊(x + ½)(n + 1)/n_pixels⌋.
    """
    x = pixel_coordinates(n_pixels)
    return ((2 * x + 1) * (n + 1)) // (2 * n_pixels)


def color_spectrum(resolution: tuple[int, int] = DEFAULT_RESOLUTION, n: int = 63, axis: Axis = "col",
                   g_max: int = 256, quantize: bool = True) -> np.ndarray:
    """One colour-spectrum image, (H, W, 3) float32 in [0, 1]: S_c(i) / (G_MAX − 1) (seed 000)."""
    width, height = check_resolution(resolution)
    size = width if axis == "col" else height
    if not 1 <= n < size:
        raise UserError(f"n must be within 1 … {size - 1} for {size} projector pixels (n + 1 stripes), got {n}",
                        path="params.n")
    levels = color_spectrum_values(color_spectrum_index(size, n), n, g_max, quantize) / (g_max - 1)
    return on_axis((width, height), axis, np.clip(levels, 0.0, 1.0))




def _build_color_spectrum(p: ColorSpectrumParams, resolution, seed) -> list[FrameSpec]:
    specs = []
    for axis in axes_of(p.axis):
        size = resolution[0] if axis == "col" else resolution[1]
        if p.n is not None:
            if p.n >= size:
                raise UserError(f"n must be < {size} for {size} projector pixels (n + 1 stripes), got {p.n}",
                                path="params.n")
            tag = axis if p.axis == "both" else None
            make = functools.partial(color_spectrum, resolution, p.n, axis, p.g_max, p.quantize)
            specs.append(FrameSpec(tag, "spectrum", make, axis=axis, info={"n": p.n}))
            continue
        most = int(math.floor(math.log2(size))) if size > 1 else 0
        levels = getattr(p, f"{axis}_levels")
        levels = most if levels is None else levels
        if not 1 <= levels <= most:
            raise UserError(f"at most {most} levels for {size} projector pixels (2^levels stripes), got {levels}",
                            path=f"params.{axis}_levels")
        for level in range(levels):
            n = 2 ** (level + 1) - 1
            make = functools.partial(color_spectrum, resolution, n, axis, p.g_max, p.quantize)
            specs.append(FrameSpec(f"{axis}_{level:02d}", "spectrum", make, axis=axis, bit=level, info={"n": n}))
    return specs


# The registry entry (:data:`generator.scene.patterns.registry.GENERATORS`).
GENERATOR = Generator(ColorSpectrumParams, _build_color_spectrum, False, "colour-spectrum stripes")

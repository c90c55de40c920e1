"""The LCD projector's texture-pattern library (numpy only): generators, recipes, descriptors.

Every generator is deterministic from its parameters and a seed and works at the projector's
resolution (default 1024×768, the benchmark's LCD projector — seed 000, "Projector
Calibration"). Images are float32 in [0, 1]: ``(H, W)`` for monochrome, ``(H, W, 3)`` for
colour (linear RGB; the projector shows 1.0 as its brightest texel). Pixel coordinates are
OpenCV's: the centre of the top-left pixel is (0, 0), ``x`` (column, ``u``) to the right,
``y`` (row, ``v``) down; pixel ``x`` covers ``[x − ½, x + ½]``.

Generators (the registry :data:`GENERATORS`):

``speckle``
    Random elliptical speckle of Jennings & Black (seed 003, §III.D "Speckle Pattern").
``noise``
    Random blocks of a chosen grain (block size in projector pixels), optional Gaussian blur.
``graycode``
    Binary Gray-code stripes in OpenCV ``structured_light`` order (FORMATS.md), columns then
    rows, MSB first, optional inverse patterns and white/black references.
``color_spectrum``
    The benchmark's colour-spectrum stripes: three phase-shifted sines (seed 000,
    "Structured Light", S_R/S_G/S_B).
``phase_shift``
    N-step sinusoidal phase shift, ``I_n = A + B cos(φ + 2πn/N)`` (FORMATS.md).
``chessboard``
    Squares of a given size and offset, for projector calibration (seed 000).
``uniform``
    One level (grey or RGB) everywhere: the blank flood image.

A *pattern* is a named recipe ``patterns/NAME.yaml`` (generator + parameters + seed) or a
user image (PNG 8/16-bit or EXR). :func:`load_pattern` turns either into a
:class:`PatternSequence` of :class:`Frame` objects; a single texture is a sequence of one.
Each frame carries an id suffix for shot ids (``graycode_col_03``, ``graycode_col_03_inv``,
``graycode_white``; a single texture's id is its name) and the metadata the manifest's
``shots[].projector`` entry takes (``pattern``, ``index``, ``bit``, ``axis``, ``inverse``).

:func:`describe` measures a texture for a texture study: mean, contrast (standard deviation),
fraction dark and autocorrelation width (definitions in its docstring).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import re
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml

from generator.errors import UserError, did_you_mean
from generator.scene.schema import parse_dataclass, to_plain

DEFAULT_RESOLUTION: tuple[int, int] = (1024, 768)
"""(width, height) in projector pixels: the benchmark's LCD projector (seed 000)."""

PATTERNS_DIR = Path(__file__).resolve().parent.parent.parent / "patterns"
"""The shipped recipes (``patterns/NAME.yaml``)."""

ALGORITHM_VERSION = 1
"""Bumped whenever a generator's output for the same recipe changes (part of the fingerprint)."""

IMAGE_SUFFIXES = (".png", ".exr")
RECIPE_SUFFIXES = (".yaml", ".yml")
MAX_PIXELS = 8192 * 8192
MAX_SPECKLES = 5_000_000

Axis = Literal["col", "row"]
AxisChoice = Literal["both", "col", "row"]

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


# --------------------------------------------------------------------------------------------
# Small helpers


def _check_resolution(resolution: tuple[int, int], path: str | None = None) -> tuple[int, int]:
    try:
        width, height = (int(v) for v in resolution)
    except (TypeError, ValueError):
        raise UserError(f"expected a resolution (width, height), got {resolution!r}", path=path) from None
    if width < 1 or height < 1 or width * height > MAX_PIXELS:
        raise UserError(f"resolution must be at least 1×1 and at most {MAX_PIXELS} pixels, got {width}×{height}",
                        path=path)
    return width, height


def _axes(choice: str) -> tuple[Axis, ...]:
    return ("col", "row") if choice == "both" else (choice,)  # type: ignore[return-value]


def _range_check(fail, key: str, pair: tuple[float, float], low: float | None = None, positive: bool = False) -> None:
    lo, hi = pair
    if lo > hi:
        fail(key, f"expected [min, max] with min <= max, got [{lo}, {hi}]")
    if positive and not lo > 0:
        fail(key, f"must be > 0, got [{lo}, {hi}]")
    if low is not None and lo < low:
        fail(key, f"must be >= {low}, got [{lo}, {hi}]")


def _coordinates(n: int) -> np.ndarray:
    """Pixel-centre coordinates 0 … n−1 (OpenCV) as (n,) int64."""
    return np.arange(n, dtype=np.int64)


def _on_axis(resolution: tuple[int, int], axis: Axis, profile: np.ndarray) -> np.ndarray:
    """Broadcast a 1-D profile (W,) for 'col' or (H,) for 'row' to (H, W) (or (H, W, C))."""
    width, height = resolution
    if axis == "col":
        out = np.broadcast_to(profile[None, ...], (height, *profile.shape))
    else:
        out = np.broadcast_to(profile[:, None, ...], (profile.shape[0], width, *profile.shape[1:]))
    return np.ascontiguousarray(out, dtype=np.float32)


def gaussian_blur(image: np.ndarray, sigma_px: float) -> np.ndarray:
    """Circular (wrap-around) Gaussian blur of standard deviation ``sigma_px`` projector pixels.

    Exact in the Fourier domain (transfer function ``exp(−2π²σ²f²)``, f in cycles/pixel), so the
    result stays tileable like the noise it blurs. ``image``: (H, W) or (H, W, C) float;
    returns float32 of the same shape.
    """
    img = np.asarray(image, dtype=np.float64)
    if sigma_px <= 0:
        return img.astype(np.float32)
    gy = np.exp(-2 * math.pi**2 * sigma_px**2 * np.fft.fftfreq(img.shape[0]) ** 2)
    gx = np.exp(-2 * math.pi**2 * sigma_px**2 * np.fft.fftfreq(img.shape[1]) ** 2)
    transfer = gy[:, None] * gx[None, :]
    if img.ndim == 3:
        transfer = transfer[..., None]
    out = np.fft.ifft2(np.fft.fft2(img, axes=(0, 1)) * transfer, axes=(0, 1)).real
    return out.astype(np.float32)


# --------------------------------------------------------------------------------------------
# Speckle (seed 003, Jennings & Black, §III.D "Speckle Pattern")


@dataclass(frozen=True, kw_only=True)
class SpeckleParams:
    """The study's elliptical speckle; lengths in units of the baseline length L.

    Seed 003: "Each dot had six parameters: x and y locations, local x and y radii, local
    rotation, and intensity values. [...] The square root of the average background area per
    speckle (√(total area / number of speckles)) was used as the baseline length. [...] local x
    radius across [0.25, 0.80], local y radius across [0.51, 1.13] [...] rotated by an angle of
    range [0, π] and given an intensity of [0.3, 0.5]. All random variables were uniformly
    distributed across their range, except for radii, which were distributed uniformly in the
    square [...] the image was inverted (negated) to give a white background and raised [...]
    Values of 1 or greater were displayed as white, values of 0 or less were black."
    """

    # L in projector pixels: √(area per speckle) at density 1. The study gives no pixel value;
    # 8 px makes 12 288 speckles on the 1024×768 LCD.
    baseline_px: float = 8.0
    # Speckles per L² (1 = the study): count = round(density · W · H / baseline_px²).
    density: float = 1.0
    # Multiplier of both radius ranges (1 = the study): the speckle size at fixed spacing.
    size: float = 1.0
    # Local x and y radius ranges, in units of L (the study's values).
    radius_x: tuple[float, float] = (0.25, 0.80)
    radius_y: tuple[float, float] = (0.51, 1.13)
    # "square": r² uniform in [r_min², r_max²] (the study: "uniformly in the square, giving a
    # slight preference to larger speckles"); "uniform": r uniform in [r_min, r_max].
    radius_distribution: Literal["square", "uniform"] = "square"
    # Rotation range in degrees (the study: [0, π]); from +x towards +y (image down).
    rotation_deg: tuple[float, float] = (0.0, 180.0)
    # Intensity range of one speckle (the study: [0.3, 0.5]); overlapping speckles add.
    intensity: tuple[float, float] = (0.3, 0.5)
    # true: the study's negated image, white background (value = offset − S); false: S − offset + 1.
    invert: bool = True
    # What the negated sum is raised by before clipping to [0, 1] (see patterns/README.md:
    # the paper says "two units"; 1 reproduces its figure's even grey distribution).
    offset: float = 1.0
    # n×n samples per projector pixel (1 = pixel-centre sampling, hard edges).
    supersample: int = 1

    def _check(self, fail) -> None:
        for key in ("baseline_px", "density", "size"):
            if not getattr(self, key) > 0:
                fail(key, f"must be > 0, got {getattr(self, key)}")
        _range_check(fail, "radius_x", self.radius_x, positive=True)
        _range_check(fail, "radius_y", self.radius_y, positive=True)
        _range_check(fail, "rotation_deg", self.rotation_deg)
        _range_check(fail, "intensity", self.intensity, low=0.0)
        if not 1 <= self.supersample <= 16:
            fail("supersample", f"must be within 1 … 16, got {self.supersample}")


def speckle_count(resolution: tuple[int, int], params: SpeckleParams) -> int:
    """Number of speckles: round(density · W · H / L²) (seed 003: L = √(area / count))."""
    width, height = resolution
    return int(round(params.density * width * height / params.baseline_px**2))


def _sample_radius(rng: np.random.Generator, lo: float, hi: float, n: int, distribution: str) -> np.ndarray:
    if distribution == "square":  # uniform in r² (seed 003: "distributed uniformly in the square")
        return np.sqrt(rng.uniform(lo * lo, hi * hi, n))
    return rng.uniform(lo, hi, n)


def speckle_dots(resolution: tuple[int, int] = DEFAULT_RESOLUTION, seed: int = 0, **params) -> dict[str, np.ndarray]:
    """The sampled parameters of every speckle (seed 003's six per dot), in projector pixels.

    Returns ``{"x", "y", "radius_x", "radius_y", "rotation", "intensity"}``, each (count,)
    float64: centre (OpenCV pixel coordinates, uniform over the image, which wraps around like
    a torus), radii in pixels (= range × size × baseline_px), rotation in radians, intensity.
    ``count`` is :func:`speckle_count`. Parameters: :class:`SpeckleParams`.
    """
    return _speckle_dots(_check_resolution(resolution), seed, _params(SpeckleParams, params))


def _speckle_dots(resolution: tuple[int, int], seed: int, p: SpeckleParams) -> dict[str, np.ndarray]:
    width, height = resolution
    count = _checked_speckle_count(resolution, p)
    rng = np.random.default_rng(seed)
    unit = p.baseline_px * p.size
    # One draw per parameter, always in this order, so a recipe's texture never changes.
    x = rng.uniform(-0.5, width - 0.5, count)
    y = rng.uniform(-0.5, height - 0.5, count)
    rx = unit * _sample_radius(rng, *p.radius_x, count, p.radius_distribution)
    ry = unit * _sample_radius(rng, *p.radius_y, count, p.radius_distribution)
    rotation = np.radians(rng.uniform(*p.rotation_deg, count))
    intensity = rng.uniform(*p.intensity, count)
    return {"x": x, "y": y, "radius_x": rx, "radius_y": ry, "rotation": rotation, "intensity": intensity}


def _checked_speckle_count(resolution: tuple[int, int], p: SpeckleParams) -> int:
    count = speckle_count(resolution, p)
    if count > MAX_SPECKLES:
        raise UserError(f"{count} speckles at {resolution[0]}×{resolution[1]} px is more than {MAX_SPECKLES}: "
                        f"raise baseline_px or lower density", path="params.density")
    return count


def speckle_sum(resolution: tuple[int, int], dots: Mapping[str, np.ndarray], supersample: int = 1) -> np.ndarray:
    """S(x, y) = Σ_k intensity_k · [pixel inside ellipse k] (sample-averaged), (H, W) float64.

    Ellipse k: ``(u/rx)² + (v/ry)² ≤ 1`` with ``u = cos θ·dx + sin θ·dy``,
    ``v = −sin θ·dx + cos θ·dy`` and (dx, dy) the offset from its centre, wrapped around the
    image borders. With ``supersample`` n each pixel averages n×n sub-pixel samples.
    """
    width, height = resolution
    acc = np.zeros(width * height, dtype=np.float64)
    count = len(dots["x"])
    if count == 0:
        return acc.reshape(height, width)
    half = int(math.ceil(max(dots["radius_x"].max(), dots["radius_y"].max()))) + 1
    offsets = np.arange(-half, half + 1)
    side = offsets.size
    chunk = max(1, 2_000_000 // (side * side))
    subs = (np.arange(supersample) + 0.5) / supersample - 0.5
    for start in range(0, count, chunk):
        sl = slice(start, start + chunk)
        x, y = dots["x"][sl], dots["y"][sl]
        cos, sin = np.cos(dots["rotation"][sl]), np.sin(dots["rotation"][sl])
        inv_rx2, inv_ry2 = 1.0 / dots["radius_x"][sl] ** 2, 1.0 / dots["radius_y"][sl] ** 2
        weight = dots["intensity"][sl] / supersample**2
        ix = np.floor(x + 0.5).astype(np.int64)[:, None] + offsets[None, :]  # (m, side) pixel columns
        iy = np.floor(y + 0.5).astype(np.int64)[:, None] + offsets[None, :]  # (m, side) pixel rows
        flat = ((iy % height) * width)[:, :, None] + (ix % width)[:, None, :]  # (m, side, side)
        inside = np.zeros(flat.shape, dtype=np.float64)
        for sy in subs:
            dy = (iy + sy - y[:, None])[:, :, None]
            for sx in subs:
                dx = (ix + sx - x[:, None])[:, None, :]
                u = cos[:, None, None] * dx + sin[:, None, None] * dy
                v = -sin[:, None, None] * dx + cos[:, None, None] * dy
                inside += (u * u * inv_rx2[:, None, None] + v * v * inv_ry2[:, None, None]) <= 1.0
        acc += np.bincount(flat.ravel(), weights=(inside * weight[:, None, None]).ravel(), minlength=acc.size)
    return acc.reshape(height, width)


def speckle_expected_dark_fraction(dots: Mapping[str, np.ndarray], resolution: tuple[int, int]) -> float:
    """Expected share of pixels darker than 0.5 for the study's speckle (invert, offset 1).

    With intensities in [0.3, 0.5] one speckle alone never passes 0.5 and two always do, so a
    pixel is dark where ≥ 2 speckles cover it. Speckle centres being uniform (Poisson), the
    number covering a pixel is Poisson with mean λ = Σ π·rx·ry / (W·H):
    P(dark) = 1 − e^(−λ)·(1 + λ). Valid for intensity ranges within (0.25, 0.5].
    """
    width, height = resolution
    lam = float(np.sum(np.pi * dots["radius_x"] * dots["radius_y"])) / (width * height)
    return 1.0 - math.exp(-lam) * (1.0 + lam)


def speckle(resolution: tuple[int, int] = DEFAULT_RESOLUTION, seed: int = 0, **params) -> np.ndarray:
    """The study's elliptical speckle (seed 003, §III.D), (H, W) float32 in [0, 1].

    S = Σ intensity_k over the speckles covering a pixel; shown value
    ``clip(offset − S, 0, 1)`` when ``invert`` (the study: white background, darker where
    speckles overlap), else ``clip(S − offset + 1, 0, 1)`` (= 1 − the inverted image).
    Parameters: :class:`SpeckleParams`.
    """
    p = _params(SpeckleParams, params)
    resolution = _check_resolution(resolution)
    dots = _speckle_dots(resolution, seed, p)
    total = speckle_sum(resolution, dots, p.supersample)
    plain = np.clip(total + 1.0 - p.offset, 0.0, 1.0)
    return (1.0 - plain if p.invert else plain).astype(np.float32)


# --------------------------------------------------------------------------------------------
# Random noise


@dataclass(frozen=True, kw_only=True)
class NoiseParams:
    """Independent random values on square blocks of ``grain_px`` projector pixels."""

    # Block size in projector pixels (1 = per-pixel noise). Blocks start at pixel (0, 0).
    grain_px: int = 1
    # "uniform": values uniform in [0, 1]; "binary": 0 or 1 with equal probability.
    distribution: Literal["uniform", "binary"] = "uniform"
    # Standard deviation of a Gaussian blur in projector pixels (0 = none), wrap-around.
    blur_px: float = 0.0
    # Stretch the result linearly to [0, 1] (min → 0, max → 1): restores contrast after a blur.
    stretch: bool = False
    # 1: grey; 3: independent R, G, B.
    channels: Literal[1, 3] = 1

    def _check(self, fail) -> None:
        if self.grain_px < 1:
            fail("grain_px", f"must be >= 1, got {self.grain_px}")
        if self.blur_px < 0:
            fail("blur_px", f"must be >= 0, got {self.blur_px}")


def noise(resolution: tuple[int, int] = DEFAULT_RESOLUTION, seed: int = 0, **params) -> np.ndarray:
    """Block noise, (H, W) or (H, W, 3) float32 in [0, 1]. Parameters: :class:`NoiseParams`.

    Block (i, j) covers pixels ``[j·g, (j+1)·g) × [i·g, (i+1)·g)``; its value is drawn from
    the seeded generator in row-major block order (channels last).
    """
    p = _params(NoiseParams, params)
    width, height = _check_resolution(resolution)
    g = p.grain_px
    rng = np.random.default_rng(seed)
    shape = (-(-height // g), -(-width // g), p.channels)
    if p.distribution == "binary":
        blocks = rng.integers(0, 2, shape).astype(np.float64)
    else:
        blocks = rng.random(shape)
    img = np.repeat(np.repeat(blocks, g, axis=0), g, axis=1)[:height, :width]
    if p.blur_px > 0:
        img = gaussian_blur(img, p.blur_px).astype(np.float64)
    if p.stretch:
        lo, hi = img.min(), img.max()
        img = (img - lo) / (hi - lo) if hi > lo else np.zeros_like(img)
    img = np.clip(img, 0.0, 1.0).astype(np.float32)
    return img[..., 0] if p.channels == 1 else img


# --------------------------------------------------------------------------------------------
# Binary Gray code (FORMATS.md, OpenCV structured_light GrayCodePattern; seed 000 "10+9 images")


@dataclass(frozen=True, kw_only=True)
class GrayCodeParams:
    """Gray-code stripe sequence: columns then rows, MSB first (OpenCV's order).

    Per axis give either ``*_bits`` (the number of bit images) or ``*_stripe_px`` (the width of
    the finest stripe); neither: OpenCV's ⌈log2 W⌉ / ⌈log2 H⌉ bits with 1-px stripes.
    The benchmark's "10+9 images" at 1024×768 are ``col_bits: 10, row_bits: 9`` — the same
    as ``row_stripe_px: 2`` (``patterns/graycode.yaml``).
    """

    axis: AxisChoice = "both"
    col_bits: int | None = None
    row_bits: int | None = None
    col_stripe_px: int | None = None
    row_stripe_px: int | None = None
    # Each bit image followed by its inverse (1 − image), as OpenCV generates them.
    inverse: bool = False
    # An all-white and an all-black image at the end (shadow masks, decoding thresholds).
    references: bool = True

    def _check(self, fail) -> None:
        for ax in ("col", "row"):
            bits, stripe = getattr(self, f"{ax}_bits"), getattr(self, f"{ax}_stripe_px")
            if bits is not None and stripe is not None:
                fail(f"{ax}_stripe_px", f"give {ax}_bits or {ax}_stripe_px, not both")
            if bits is not None and bits < 1:
                fail(f"{ax}_bits", f"must be >= 1, got {bits}")
            if stripe is not None and stripe < 1:
                fail(f"{ax}_stripe_px", f"must be >= 1, got {stripe}")


def gray_encode(code: np.ndarray | int) -> np.ndarray | int:
    """Binary → reflected Gray code: g = b XOR (b >> 1), i.e. g_i = b_i XOR b_(i+1) (FORMATS.md)."""
    return code ^ (code >> 1)


def gray_decode(gray: np.ndarray | int) -> np.ndarray | int:
    """Reflected Gray code → binary: b = g XOR (g >> 1) XOR (g >> 2) XOR …"""
    binary = gray
    shift = gray >> 1
    while np.any(shift):
        binary = binary ^ shift
        shift = shift >> 1
    return binary


def graycode_layout(n_pixels: int, bits: int | None = None, stripe_px: int | None = None,
                    key: str = "bits") -> tuple[int, int]:
    """(bits, stripe_px) of one axis of ``n_pixels`` projector pixels.

    The code of pixel x is ``x // stripe_px``; ``bits`` Gray bits cover all codes. Given
    ``bits``: stripe_px = 2^(⌈log2 n⌉ − bits) (dropping least significant bits). Given
    ``stripe_px``: bits = ⌈log2 ⌈n / stripe_px⌉⌉ (at least 1). Neither: stripe_px 1 (OpenCV).
    """
    if n_pixels < 2:
        raise UserError(f"a Gray code needs at least 2 pixels along the axis, got {n_pixels}", path=key)
    full = math.ceil(math.log2(n_pixels))
    if bits is not None:
        if bits > full:
            raise UserError(f"at most {full} bits for {n_pixels} projector pixels, got {bits}", path=key)
        return bits, 2 ** (full - bits)
    stripe = 1 if stripe_px is None else stripe_px
    codes = -(-n_pixels // stripe)
    return max(1, math.ceil(math.log2(codes))), stripe


def graycode_image(resolution: tuple[int, int], axis: Axis, bit: int, bits: int, stripe_px: int = 1,
                   inverse: bool = False) -> np.ndarray:
    """One Gray-code bit image, (H, W) float32 of 0 and 1.

    ``bit`` counts from the most significant (0 = the coarsest stripes); the image is 1 where
    bit ``bits − 1 − bit`` of ``gray_encode(coordinate // stripe_px)`` is set (0 where
    ``inverse``). ``coordinate`` is the pixel column (``axis='col'``) or row (``'row'``).
    """
    width, height = resolution
    coordinate = _coordinates(width if axis == "col" else height)
    gray = gray_encode(coordinate // stripe_px)
    value = ((gray >> (bits - 1 - bit)) & 1).astype(np.float32)
    if inverse:
        value = 1.0 - value
    return _on_axis((width, height), axis, value)


# --------------------------------------------------------------------------------------------
# Colour-spectrum stripes (seed 000, "Structured Light": S_R, S_G, S_B)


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
    x = _coordinates(n_pixels)
    return ((2 * x + 1) * (n + 1)) // (2 * n_pixels)


def color_spectrum(resolution: tuple[int, int] = DEFAULT_RESOLUTION, n: int = 63, axis: Axis = "col",
                   g_max: int = 256, quantize: bool = True) -> np.ndarray:
    """One colour-spectrum image, (H, W, 3) float32 in [0, 1]: S_c(i) / (G_MAX − 1) (seed 000)."""
    width, height = _check_resolution(resolution)
    size = width if axis == "col" else height
    if not 1 <= n < size:
        raise UserError(f"n must be within 1 … {size - 1} for {size} projector pixels (n + 1 stripes), got {n}",
                        path="params.n")
    levels = color_spectrum_values(color_spectrum_index(size, n), n, g_max, quantize) / (g_max - 1)
    return _on_axis((width, height), axis, np.clip(levels, 0.0, 1.0))


# --------------------------------------------------------------------------------------------
# Phase shift (FORMATS.md: I_n = A + B cos(φ + 2πn/N))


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
    return 2 * np.pi * _coordinates(n_pixels) / period_px + math.radians(phase_deg)


def phase_shift_image(resolution: tuple[int, int], step: int, steps: int, period_px: float, axis: Axis = "col",
                      offset: float = 0.5, amplitude: float = 0.5, phase_deg: float = 0.0) -> np.ndarray:
    """Frame n = ``step`` of N = ``steps``: I_n = A + B cos(φ + 2πn/N) (FORMATS.md), (H, W) float32."""
    width, height = resolution
    phi = phase_shift_phase(width if axis == "col" else height, period_px, phase_deg)
    return _on_axis(resolution, axis, offset + amplitude * np.cos(phi + 2 * np.pi * step / steps))


def phase_shift_decode(images: list[np.ndarray] | np.ndarray) -> np.ndarray:
    """Wrapped phase from N ≥ 3 frames: φ = atan2(−Σ I_n sin(2πn/N), Σ I_n cos(2πn/N)) (FORMATS.md).

    ``images``: N arrays (H, W) in sequence order; returns (H, W) float64 radians in (−π, π].
    """
    stack = np.asarray(images, dtype=np.float64)
    n = np.arange(stack.shape[0]).reshape(-1, *([1] * (stack.ndim - 1)))
    delta = 2 * np.pi * n / stack.shape[0]
    return np.arctan2(-(stack * np.sin(delta)).sum(0), (stack * np.cos(delta)).sum(0))


# --------------------------------------------------------------------------------------------
# Chessboard and uniform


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
    p = _params(ChessboardParams, params)
    width, height = _check_resolution(resolution)
    cx = (_coordinates(width) - p.offset_px[0]) // p.square_px
    cy = (_coordinates(height) - p.offset_px[1]) // p.square_px
    even = ((cy[:, None] + cx[None, :]) % 2) == 0
    return np.where(even, p.high, p.low).astype(np.float32)


def chessboard_corners(resolution: tuple[int, int] = DEFAULT_RESOLUTION, **params) -> np.ndarray:
    """Inner corners of :func:`chessboard` in OpenCV projector pixels, (N, 2) float64 (u, v).

    Square edges lie between pixels, at ``offset + k·square_px − ½``; the corners strictly
    inside the image ``(−½, W − ½) × (−½, H − ½)``, row-major (v outer, u inner).
    """
    p = _params(ChessboardParams, params)
    width, height = _check_resolution(resolution)

    def edges(n: int, o: int) -> np.ndarray:
        s = p.square_px
        k = np.arange(math.floor(-o / s) - 1, math.ceil((n - o) / s) + 2)
        e = o + k * s - 0.5
        return e[(e > -0.5) & (e < n - 0.5)]

    u, v = edges(width, p.offset_px[0]), edges(height, p.offset_px[1])
    uu, vv = np.meshgrid(u, v)
    return np.stack([uu.ravel(), vv.ravel()], axis=1)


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
    p = _params(UniformParams, params)
    width, height = _check_resolution(resolution)
    if isinstance(p.level, tuple):
        return np.broadcast_to(np.asarray(p.level, dtype=np.float32), (height, width, 3)).copy()
    return np.full((height, width), p.level, dtype=np.float32)


# --------------------------------------------------------------------------------------------
# Frames, sequences and the generator registry


@dataclass(frozen=True)
class Frame:
    """One projector image of a pattern, with what a shot needs to know about it.

    ``image`` is computed on first access and cached: (H, W) or (H, W, 3) float32 in [0, 1].
    """

    name: str  # the pattern's name (recipe or image file stem)
    index: int  # position in the sequence, 0-based
    id_suffix: str  # for shot ids: "speckle_jennings", "graycode_col_03", "graycode_col_03_inv", "graycode_white"
    kind: str  # "texture", "gray", "white", "black", "spectrum", "phase"
    axis: Axis | None = None  # the coded image axis: "col" (stripes vary along x) or "row"
    bit: int | None = None  # Gray bit (0 = MSB, coarsest) or colour-spectrum level (0 = n = 1)
    inverse: bool = False  # the inverse (1 − image) of the previous frame
    info: Mapping[str, Any] = field(default_factory=dict, hash=False)  # extras: bits, stripe_px, step, n, ...
    make: Callable[[], np.ndarray] = field(default=None, repr=False, compare=False)  # type: ignore[assignment]

    @property
    def image(self) -> np.ndarray:
        return self.make()

    def metadata(self) -> dict[str, Any]:
        """The manifest's ``shots[].projector`` fields (less the projector id): plain data."""
        return {"pattern": self.name, "index": self.index, "bit": self.bit, "axis": self.axis,
                "inverse": self.inverse, "frame": self.id_suffix, "kind": self.kind, **dict(self.info)}


@dataclass(frozen=True)
class PatternSequence:
    """A pattern: its frames (one for a texture) and where it came from."""

    name: str
    source: str  # the recipe file, the image file, or "<generator>" for a direct call
    generator: str  # a GENERATORS key, or "image"
    params: Mapping[str, Any] = field(hash=False)  # the full parameter set (defaults filled), plain data
    seed: int | None
    resolution: tuple[int, int]  # (width, height) in projector pixels
    frames: tuple[Frame, ...]
    description: str = ""
    group: str | None = None
    sha256: str = ""  # fingerprint of the inputs (recipe + version, or image bytes)

    def __len__(self) -> int:
        return len(self.frames)

    def __iter__(self) -> Iterator[Frame]:
        return iter(self.frames)

    def __getitem__(self, key: int | str) -> Frame:
        """A frame by index or by id suffix (with or without the ``name_`` prefix)."""
        if isinstance(key, int):
            if -len(self.frames) <= key < len(self.frames):
                return self.frames[key]
            raise UserError(f"pattern {self.name!r} has {len(self.frames)} frame(s) (0 … {len(self.frames) - 1}), "
                            f"got frame {key}")
        ids = {f.id_suffix: f for f in self.frames}
        for candidate in (key, f"{self.name}_{key}"):
            if candidate in ids:
                return ids[candidate]
        raise UserError(f"pattern {self.name!r} has no frame {key!r}{did_you_mean(key, ids)}; "
                        f"frames: {', '.join(list(ids)[:6])}{' …' if len(ids) > 6 else ''}")

    @property
    def is_sequence(self) -> bool:
        return len(self.frames) > 1


@dataclass(frozen=True)
class _Spec:
    """A frame before it has a name: tag None → the id is the pattern name."""

    tag: str | None
    kind: str
    make: Callable[[], np.ndarray]
    axis: Axis | None = None
    bit: int | None = None
    inverse: bool = False
    info: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Generator:
    """A registry entry: its parameter dataclass and a builder of frame specs."""

    params: type
    build: Callable[[Any, tuple[int, int], int], list[_Spec]]
    random: bool  # uses the seed
    summary: str


def _build_speckle(p: SpeckleParams, resolution, seed) -> list[_Spec]:
    _checked_speckle_count(resolution, p)  # fail at load time, not at first render
    kw = to_plain(p)
    return [_Spec(None, "texture", lambda: speckle(resolution, seed, **kw))]


def _build_noise(p: NoiseParams, resolution, seed) -> list[_Spec]:
    kw = to_plain(p)
    return [_Spec(None, "texture", lambda: noise(resolution, seed, **kw))]


def _build_graycode(p: GrayCodeParams, resolution, seed) -> list[_Spec]:
    specs = []
    for axis in _axes(p.axis):
        n_pixels = resolution[0] if axis == "col" else resolution[1]
        bits, stripe = graycode_layout(n_pixels, getattr(p, f"{axis}_bits"), getattr(p, f"{axis}_stripe_px"),
                                       key=f"params.{axis}_bits")
        info = {"bits": bits, "stripe_px": stripe}
        for bit in range(bits):
            for inverse in (False, True) if p.inverse else (False,):
                tag = f"{axis}_{bit:02d}" + ("_inv" if inverse else "")
                specs.append(_Spec(tag, "gray", functools.partial(graycode_image, resolution, axis, bit, bits, stripe,
                                                                  inverse), axis=axis, bit=bit, inverse=inverse,
                                   info=info))
    if p.references:
        specs.append(_Spec("white", "white", functools.partial(uniform, resolution, level=1.0)))
        specs.append(_Spec("black", "black", functools.partial(uniform, resolution, level=0.0)))
    return specs


def _build_color_spectrum(p: ColorSpectrumParams, resolution, seed) -> list[_Spec]:
    specs = []
    for axis in _axes(p.axis):
        size = resolution[0] if axis == "col" else resolution[1]
        if p.n is not None:
            if p.n >= size:
                raise UserError(f"n must be < {size} for {size} projector pixels (n + 1 stripes), got {p.n}",
                                path="params.n")
            tag = axis if p.axis == "both" else None
            specs.append(_Spec(tag, "spectrum", functools.partial(color_spectrum, resolution, p.n, axis, p.g_max,
                                                                  p.quantize), axis=axis, info={"n": p.n}))
            continue
        most = int(math.floor(math.log2(size))) if size > 1 else 0
        levels = getattr(p, f"{axis}_levels")
        levels = most if levels is None else levels
        if not 1 <= levels <= most:
            raise UserError(f"at most {most} levels for {size} projector pixels (2^levels stripes), got {levels}",
                            path=f"params.{axis}_levels")
        for level in range(levels):
            n = 2 ** (level + 1) - 1
            specs.append(_Spec(f"{axis}_{level:02d}", "spectrum",
                               functools.partial(color_spectrum, resolution, n, axis, p.g_max, p.quantize),
                               axis=axis, bit=level, info={"n": n}))
    return specs


def _build_phase_shift(p: PhaseShiftParams, resolution, seed) -> list[_Spec]:
    specs = []
    for axis in _axes(p.axis):
        for step in range(p.steps):
            tag = f"{axis}_{step:02d}" if (p.steps > 1 or p.axis == "both") else None
            specs.append(_Spec(tag, "phase", functools.partial(
                phase_shift_image, resolution, step, p.steps, p.period_px, axis, p.offset, p.amplitude, p.phase_deg),
                axis=axis, info={"step": step, "steps": p.steps, "period_px": p.period_px}))
    return specs


def _build_chessboard(p: ChessboardParams, resolution, seed) -> list[_Spec]:
    kw = to_plain(p)
    return [_Spec(None, "texture", lambda: chessboard(resolution, **kw))]


def _build_uniform(p: UniformParams, resolution, seed) -> list[_Spec]:
    kw = to_plain(p)
    return [_Spec(None, "texture", lambda: uniform(resolution, **kw))]


GENERATORS: dict[str, Generator] = {
    "speckle": Generator(SpeckleParams, _build_speckle, True, "elliptical speckle (Jennings & Black)"),
    "noise": Generator(NoiseParams, _build_noise, True, "random blocks of a grain, optional blur"),
    "graycode": Generator(GrayCodeParams, _build_graycode, False, "binary Gray-code stripes (OpenCV order)"),
    "color_spectrum": Generator(ColorSpectrumParams, _build_color_spectrum, False, "colour-spectrum stripes"),
    "phase_shift": Generator(PhaseShiftParams, _build_phase_shift, False, "N-step sinusoidal phase shift"),
    "chessboard": Generator(ChessboardParams, _build_chessboard, False, "chessboard (projector calibration)"),
    "uniform": Generator(UniformParams, _build_uniform, False, "one level everywhere (blank)"),
}


def _params(cls: type, params: Mapping[str, Any]) -> Any:
    """Parse keyword parameters (plain data or tuples) into ``cls``, raising UserError at params.KEY."""
    plain = {k: (list(v) if isinstance(v, tuple) else v) for k, v in params.items()}
    return parse_dataclass(cls, plain, "params")


def _fingerprint(data: Any) -> str:
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def generate(generator: str, resolution: tuple[int, int] | None = None, seed: int = 0, name: str | None = None,
             params: Mapping[str, Any] | None = None, *, source: str | None = None, description: str = "",
             group: str | None = None) -> PatternSequence:
    """Build a pattern from a generator name and parameters (what a recipe holds).

    ``params`` are validated against the generator's dataclass (UserError at ``params.KEY``);
    ``name`` defaults to the generator name and prefixes the frame ids.
    """
    if generator not in GENERATORS:
        raise UserError(f"unknown generator {generator!r}{did_you_mean(generator, GENERATORS)}; "
                        f"generators: {', '.join(GENERATORS)}", path="generator")
    if not isinstance(params, (Mapping, type(None))):
        raise UserError(f"expected a mapping of parameters, got {type(params).__name__}", path="params")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise UserError(f"expected an integer >= 0, got {seed!r}", path="seed")
    gen = GENERATORS[generator]
    parsed = _params(gen.params, dict(params or {}))
    resolution = _check_resolution(resolution or DEFAULT_RESOLUTION, path="resolution")
    name = name or generator
    specs = gen.build(parsed, resolution, seed)
    frames = tuple(
        Frame(name=name, index=i, id_suffix=name if s.tag is None else f"{name}_{s.tag}", kind=s.kind, axis=s.axis,
              bit=s.bit, inverse=s.inverse, info=dict(s.info), make=functools.cache(s.make))
        for i, s in enumerate(specs)
    )
    plain = to_plain(parsed)
    digest = _fingerprint({"version": ALGORITHM_VERSION, "generator": generator, "params": plain,
                           "seed": seed if gen.random else None, "resolution": list(resolution)})
    return PatternSequence(name=name, source=source or f"<{generator}>", generator=generator, params=plain,
                           seed=seed if gen.random else None, resolution=resolution, frames=frames,
                           description=description, group=group, sha256=digest)


# --------------------------------------------------------------------------------------------
# Recipes and user images


@dataclass(frozen=True, kw_only=True)
class Recipe:
    """A named pattern: ``patterns/NAME.yaml``."""

    # A GENERATORS key: speckle, noise, graycode, color_spectrum, phase_shift, chessboard, uniform.
    generator: str
    # The generator's parameters (see its *Params dataclass); omitted: all defaults.
    params: Any = None
    # Seed of the random generators (ignored by the others).
    seed: int = 0
    # One line for `plasterbench patterns list` and the README.
    description: str = ""
    # A set the pattern belongs to, e.g. "texture" (the 23 stereo textures).
    group: str | None = None
    # Pin a resolution (width, height); omitted: the projector's.
    resolution: tuple[int, int] | None = None

    def _check(self, fail) -> None:
        if self.generator not in GENERATORS:
            fail("generator", f"unknown generator {self.generator!r}{did_you_mean(self.generator, GENERATORS)}; "
                              f"generators: {', '.join(GENERATORS)}")
        if self.params is not None and not isinstance(self.params, dict):
            fail("params", f"expected a mapping of parameters, got {type(self.params).__name__}")
        if self.seed < 0:
            fail("seed", f"must be >= 0, got {self.seed}")


def load_recipe(path: str | Path, resolution: tuple[int, int] | None = None) -> PatternSequence:
    """A recipe file → its PatternSequence; errors carry the file and key path."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise UserError(f"cannot read recipe: {exc.strerror or exc}", file=str(path)) from None
    except yaml.YAMLError as exc:
        raise UserError(f"not valid YAML: {exc}", file=str(path)) from None
    try:
        recipe = parse_dataclass(Recipe, data if data is not None else {}, "")
        return generate(recipe.generator, resolution or recipe.resolution, recipe.seed, name=path.stem,
                        params=recipe.params, source=str(path), description=recipe.description, group=recipe.group)
    except UserError as exc:
        raise exc.located(file=str(path)) from None


def read_image(path: str | Path) -> np.ndarray:
    """A user image → (H, W) or (H, W, 3) float32 in [0, 1].

    PNG: 8-bit / 255, 16-bit / 65535 (grey, RGB, or RGBA with an opaque alpha, which is
    dropped). EXR: channels R, G, B (colour) or a single channel (Y or any one name); values
    must already lie in [0, 1].
    """
    path = Path(path)
    if not path.is_file():
        raise UserError("no such image file", file=str(path))
    suffix = path.suffix.lower()
    try:
        if suffix == ".png":
            from generator.io import read_png

            raw = read_png(path)
            scale = {np.dtype(np.uint8): 255.0, np.dtype(np.uint16): 65535.0}.get(raw.dtype)
            if scale is None:
                raise UserError(f"expected an 8- or 16-bit PNG, got {raw.dtype}", file=str(path))
            img = raw.astype(np.float32) / np.float32(scale)
            if img.ndim == 3 and img.shape[2] == 4:
                if not np.all(img[..., 3] == 1.0):
                    raise UserError("the PNG has transparent pixels; a projector image has no alpha", file=str(path))
                img = img[..., :3]
        elif suffix == ".exr":
            from generator.io import read_exr

            channels = read_exr(path)
            if all(c in channels for c in "RGB"):
                img = np.stack([channels[c] for c in "RGB"], axis=-1).astype(np.float32)
            elif len(channels) == 1:
                img = next(iter(channels.values())).astype(np.float32)
            elif "Y" in channels:
                img = channels["Y"].astype(np.float32)
            else:
                raise UserError(f"expected EXR channels R, G, B or one channel, got {', '.join(sorted(channels))}",
                                file=str(path))
        else:
            raise UserError(f"expected a .png or .exr image, got {path.suffix or 'no suffix'}", file=str(path))
    except OSError as exc:
        raise UserError(f"cannot read image: {exc}", file=str(path)) from None
    if img.ndim == 3 and img.shape[2] not in (1, 3):
        raise UserError(f"expected 1 or 3 channels, got {img.shape[2]}", file=str(path))
    if img.ndim == 3 and img.shape[2] == 1:
        img = img[..., 0]
    if not np.all(np.isfinite(img)):
        raise UserError("the image has NaN or infinite values", file=str(path))
    lo, hi = float(img.min()), float(img.max())
    if lo < 0 or hi > 1:
        raise UserError(f"values must lie in [0, 1] (the projector's range), got [{lo:g}, {hi:g}]; scale the image",
                        file=str(path))
    return np.ascontiguousarray(img, dtype=np.float32)


def load_image_pattern(path: str | Path, resolution: tuple[int, int] | None = None) -> PatternSequence:
    """A user image → a sequence of one frame named after the file stem.

    The projector shows image pixels 1:1: with ``resolution`` given, the image must have it.
    """
    path = Path(path)
    img = read_image(path)
    size = (img.shape[1], img.shape[0])
    if resolution is not None and tuple(resolution) != size:
        raise UserError(f"the image is {size[0]}×{size[1]} px but the projector has {resolution[0]}×{resolution[1]}; "
                        f"resize the image or set the projector's resolution", file=str(path))
    from generator.io import sha256_file

    name = path.stem
    frame = Frame(name=name, index=0, id_suffix=name, kind="texture", info={}, make=lambda: img)
    return PatternSequence(name=name, source=str(path), generator="image", params={"file": str(path)}, seed=None,
                           resolution=size, frames=(frame,), sha256=sha256_file(path))


def list_patterns(search_dir: str | Path | None = None, group: str | None = None) -> list[str]:
    """Names of the recipes (and images) in ``search_dir`` (default: the shipped patterns/), sorted.

    With ``group``, only recipes whose ``group`` key equals it (e.g. "texture").
    """
    folder = Path(search_dir) if search_dir is not None else PATTERNS_DIR
    if not folder.is_dir():
        return []
    names = set()
    for f in folder.iterdir():
        if not f.is_file() or not _NAME.match(f.stem):
            continue
        if f.suffix.lower() in RECIPE_SUFFIXES:
            if group is not None:
                try:
                    data = yaml.safe_load(f.read_text(encoding="utf-8"))
                except (OSError, yaml.YAMLError):
                    continue
                if not isinstance(data, dict) or data.get("group") != group:
                    continue
            names.add(f.stem)
        elif f.suffix.lower() in IMAGE_SUFFIXES and group is None:
            names.add(f.stem)
    return sorted(names)


def load_pattern(name_or_path: str | Path, resolution: tuple[int, int] | None = None,
                 search_dir: str | Path | None = None, *, base_dir: str | Path | None = None) -> PatternSequence:
    """A pattern NAME or file path → its PatternSequence.

    - A path ending in ``.png`` / ``.exr`` is a user image; ``.yaml`` / ``.yml`` a recipe file.
      Relative paths are relative to ``base_dir`` (e.g. the scene file's folder), default the
      current directory.
    - Otherwise it is a NAME looked up in ``search_dir`` (default: the shipped ``patterns/``) as
      ``NAME.yaml``, then ``NAME.png``, ``NAME.exr``.

    ``resolution`` (width, height) is the projector's; None: the recipe's pinned resolution,
    else :data:`DEFAULT_RESOLUTION` (an image keeps its own size).
    """
    text = str(name_or_path)
    if not text:
        raise UserError("expected a pattern name or an image path, got an empty string")
    if resolution is not None:
        resolution = _check_resolution(resolution, path="resolution")
    path = Path(text)
    suffix = path.suffix.lower()
    if suffix in IMAGE_SUFFIXES or suffix in RECIPE_SUFFIXES or "/" in text or "\\" in text:
        if not path.is_absolute() and base_dir is not None:
            path = Path(base_dir) / path
        if suffix in IMAGE_SUFFIXES:
            return load_image_pattern(path, resolution)
        if suffix in RECIPE_SUFFIXES:
            if not path.is_file():
                raise UserError("no such recipe file", file=str(path))
            return load_recipe(path, resolution)
        raise UserError(f"expected a pattern name, a .yaml recipe or a .png/.exr image, got {text!r}")
    folder = Path(search_dir) if search_dir is not None else PATTERNS_DIR
    for suffix in (*RECIPE_SUFFIXES, *IMAGE_SUFFIXES):
        candidate = folder / f"{text}{suffix}"
        if candidate.is_file():
            if suffix in RECIPE_SUFFIXES:
                return load_recipe(candidate, resolution)
            return load_image_pattern(candidate, resolution)
    known = list_patterns(folder)
    raise UserError(f"unknown pattern {text!r}{did_you_mean(text, known)}; patterns in {folder}: "
                    f"{', '.join(known) if known else 'none'}")


# --------------------------------------------------------------------------------------------
# Descriptors for a texture study

LUMA_WEIGHTS = (0.2126, 0.7152, 0.0722)
"""Rec. 709 luma weights: colour images are described by Y = 0.2126 R + 0.7152 G + 0.0722 B."""

DARK_FRACTION_OF_MAX = 0.5
"""A pixel is dark when its value is below this fraction of the image's maximum."""


@dataclass(frozen=True)
class Descriptors:
    """Texture statistics of one image (values in the image's units, widths in projector pixels)."""

    mean: float  # mean value
    std: float  # contrast: population standard deviation
    dark_fraction: float  # share of pixels < dark_threshold
    dark_threshold: float  # DARK_FRACTION_OF_MAX × the image's maximum
    acf_width_px: float  # mean of the x and y widths (inf if either has no half-maximum crossing; NaN if std 0)
    acf_width_x_px: float  # FWHM of the normalised autocorrelation along x (at dy = 0)
    acf_width_y_px: float  # FWHM along y (at dx = 0)

    def as_dict(self) -> dict[str, float]:
        return dataclasses.asdict(self)


def _half_max_width(profile: np.ndarray) -> float:
    """2·(the first lag where ``profile`` (profile[0] = 1) falls below ½), linearly interpolated."""
    below = np.nonzero(profile < 0.5)[0]
    if below.size == 0:
        return math.inf
    k = int(below[0])
    lag = (k - 1) + (profile[k - 1] - 0.5) / (profile[k - 1] - profile[k])
    return 2.0 * float(lag)


def autocorrelation(image: np.ndarray) -> np.ndarray:
    """Normalised circular autocorrelation of an (H, W) image, (H, W) float64, 1 at lag (0, 0).

    ρ(dx, dy) = Σ (I − μ)(x, y)·(I − μ)(x + dx, y + dy) / Σ (I − μ)², indices wrapping around
    (the image taken as periodic), computed by FFT (Wiener–Khinchin). All zeros where std = 0.
    """
    img = np.asarray(image, dtype=np.float64)
    centred = img - img.mean()
    power = np.abs(np.fft.rfft2(centred)) ** 2
    acf = np.fft.irfft2(power, s=img.shape)
    zero = acf[0, 0]
    if not zero > 1e-12 * img.size:
        return np.zeros_like(acf)
    return acf / zero


def describe(image: np.ndarray) -> Descriptors:
    """Descriptors of a projector image (H, W) or (H, W, 3) in [0, 1] (colour: Rec. 709 luma).

    - ``mean``, ``std``: mean and population standard deviation (contrast);
    - ``dark_fraction``: share of pixels below ``dark_threshold`` = 0.5 × the image's maximum;
    - ``acf_width_px``: the full width at half maximum of the central peak of the normalised
      circular autocorrelation (:func:`autocorrelation`), along x (ρ(dx, 0)) and y (ρ(0, dy)),
      each the first half-maximum crossing (linear interpolation between integer lags) times
      two, searched up to half the image size (inf if none: e.g. stripes along their length);
      ``acf_width_px`` is their mean. NaN for a constant image (no autocorrelation). Examples:
      a 1-px checkerboard gives 0.5 px, noise of grain g gives ≈ g px.
    """
    img = np.asarray(image, dtype=np.float64)
    if img.ndim == 3:
        if img.shape[2] != 3:
            raise ValueError(f"describe: expected (H, W) or (H, W, 3), got {img.shape}")
        img = img @ np.asarray(LUMA_WEIGHTS)
    mean, std = float(img.mean()), float(img.std())
    threshold = DARK_FRACTION_OF_MAX * float(img.max())
    dark = float(np.mean(img < threshold))
    if not std > 1e-9:
        nan = math.nan
        return Descriptors(mean, std, dark, threshold, nan, nan, nan)
    acf = autocorrelation(img)
    height, width = img.shape
    wx = _half_max_width(acf[0, : width // 2 + 1])
    wy = _half_max_width(acf[: height // 2 + 1, 0])
    return Descriptors(mean, std, dark, threshold, 0.5 * (wx + wy), wx, wy)

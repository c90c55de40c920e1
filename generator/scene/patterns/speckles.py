"""The elliptical speckle of Jennings & Black (seed 003, §III.D "Speckle Pattern"): generator ``speckle``."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

import numpy as np

from generator.errors import UserError
from generator.scene.patterns.base import DEFAULT_RESOLUTION, check_range, check_resolution, parse_params
from generator.scene.patterns.frames import FrameSpec, Generator
from generator.scene.schema import to_plain

MAX_SPECKLES = 5_000_000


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
        check_range(fail, "radius_x", self.radius_x, positive=True)
        check_range(fail, "radius_y", self.radius_y, positive=True)
        check_range(fail, "rotation_deg", self.rotation_deg)
        check_range(fail, "intensity", self.intensity, low=0.0)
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
    return _speckle_dots(check_resolution(resolution), seed, parse_params(SpeckleParams, params))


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
    p = parse_params(SpeckleParams, params)
    resolution = check_resolution(resolution)
    dots = _speckle_dots(resolution, seed, p)
    total = speckle_sum(resolution, dots, p.supersample)
    plain = np.clip(total + 1.0 - p.offset, 0.0, 1.0)
    return (1.0 - plain if p.invert else plain).astype(np.float32)




def _build_speckle(p: SpeckleParams, resolution, seed) -> list[FrameSpec]:
    _checked_speckle_count(resolution, p)  # fail at load time, not at first render
    kw = to_plain(p)
    return [FrameSpec(None, "texture", lambda: speckle(resolution, seed, **kw))]


# The registry entry (:data:`generator.scene.patterns.registry.GENERATORS`).
GENERATOR = Generator(SpeckleParams, _build_speckle, True, "elliptical speckle (Jennings & Black)")

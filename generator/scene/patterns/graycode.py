"""Binary Gray-code stripes (FORMATS.md; OpenCV structured_light GrayCodePattern order; seed 000
"10+9 images"): generator ``graycode``."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from generator.errors import UserError
from generator.scene.patterns.base import Axis, AxisChoice, axes_of, on_axis, pixel_coordinates
from generator.scene.patterns.flat import uniform
from generator.scene.patterns.frames import FrameSpec, Generator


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
    coordinate = pixel_coordinates(width if axis == "col" else height)
    gray = gray_encode(coordinate // stripe_px)
    value = ((gray >> (bits - 1 - bit)) & 1).astype(np.float32)
    if inverse:
        value = 1.0 - value
    return on_axis((width, height), axis, value)




def _build_graycode(p: GrayCodeParams, resolution, seed) -> list[FrameSpec]:
    specs = []
    for axis in axes_of(p.axis):
        n_pixels = resolution[0] if axis == "col" else resolution[1]
        bits, stripe = graycode_layout(n_pixels, getattr(p, f"{axis}_bits"), getattr(p, f"{axis}_stripe_px"),
                                       key=f"params.{axis}_bits")
        info = {"bits": bits, "stripe_px": stripe}
        for bit in range(bits):
            for inverse in (False, True) if p.inverse else (False,):
                tag = f"{axis}_{bit:02d}" + ("_inv" if inverse else "")
                make = functools.partial(graycode_image, resolution, axis, bit, bits, stripe, inverse)
                specs.append(FrameSpec(tag, "gray", make, axis=axis, bit=bit, inverse=inverse, info=info))
    if p.references:
        specs.append(FrameSpec("white", "white", functools.partial(uniform, resolution, level=1.0)))
        specs.append(FrameSpec("black", "black", functools.partial(uniform, resolution, level=0.0)))
    return specs


# The registry entry (:data:`generator.scene.patterns.registry.GENERATORS`).
GENERATOR = Generator(GrayCodeParams, _build_graycode, False, "binary Gray-code stripes (OpenCV order)")

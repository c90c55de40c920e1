"""The LCD projector's texture-pattern library (numpy only): generators, recipes, descriptors.

Every generator is deterministic from its parameters and a seed and works at the projector's
resolution (default 1024×768, the benchmark's LCD projector — seed 000, "Projector
Calibration"). Images are float32 in [0, 1]: ``(H, W)`` for monochrome, ``(H, W, 3)`` for
colour (linear RGB; the projector shows 1.0 as its brightest texel). Pixel coordinates are
OpenCV's: the centre of the top-left pixel is (0, 0), ``x`` (column, ``u``) to the right,
``y`` (row, ``v``) down; pixel ``x`` covers ``[x − ½, x + ½]``.

Generators (the registry :data:`GENERATORS`, one module per family):

``speckle`` (:mod:`.speckles`)
    Random elliptical speckle of Jennings & Black (seed 003, §III.D "Speckle Pattern").
``noise`` (:mod:`.noise_blocks`)
    Random blocks of a chosen grain (block size in projector pixels), optional Gaussian blur.
``graycode`` (:mod:`.graycode`)
    Binary Gray-code stripes in OpenCV ``structured_light`` order (FORMATS.md), columns then
    rows, MSB first, optional inverse patterns and white/black references.
``color_spectrum`` (:mod:`.spectrum`)
    The benchmark's colour-spectrum stripes: three phase-shifted sines (seed 000,
    "Structured Light", S_R/S_G/S_B).
``phase_shift`` (:mod:`.phase_shift`)
    N-step sinusoidal phase shift, ``I_n = A + B cos(φ + 2πn/N)`` (FORMATS.md).
``chessboard`` (:mod:`.calibration`)
    Squares of a given size and offset, for projector calibration (seed 000).
``uniform`` (:mod:`.flat`)
    One level (grey or RGB) everywhere: the blank flood image.

A *pattern* is a named recipe ``patterns/NAME.yaml`` (generator + parameters + seed) or a
user image (PNG 8/16-bit or EXR). :func:`load_pattern` turns either into a
:class:`PatternSequence` of :class:`Frame` objects; a single texture is a sequence of one.
Each frame carries an id suffix for shot ids (``graycode_col_03``, ``graycode_col_03_inv``,
``graycode_white``; a single texture's id is its name) and the metadata the manifest's
``shots[].projector`` entry takes (``pattern``, ``index``, ``bit``, ``axis``, ``inverse``).

This package face gathers the library; :mod:`.registry` holds the registry and
:func:`generate`, :mod:`.load` the recipes and images, :mod:`.frames` the sequence types.

:func:`describe` (:mod:`.descriptors`) measures a texture for a texture study: mean, contrast (standard deviation),
fraction dark and autocorrelation width (definitions in its docstring).
"""

from __future__ import annotations

from generator.scene.patterns.base import DEFAULT_RESOLUTION, MAX_PIXELS, Axis, AxisChoice
from generator.scene.patterns.calibration import ChessboardParams, chessboard, chessboard_corners
from generator.scene.patterns.descriptors import (
    DARK_FRACTION_OF_MAX,
    LUMA_WEIGHTS,
    Descriptors,
    autocorrelation,
    describe,
)
from generator.scene.patterns.flat import UniformParams, uniform
from generator.scene.patterns.frames import Frame, FrameSpec, Generator, PatternSequence
from generator.scene.patterns.graycode import GrayCodeParams, gray_decode, gray_encode, graycode_image, graycode_layout
from generator.scene.patterns.load import (
    IMAGE_SUFFIXES,
    PATTERNS_DIR,
    RECIPE_SUFFIXES,
    Recipe,
    is_file_reference,
    list_patterns,
    load_image_pattern,
    load_pattern,
    load_recipe,
    read_image,
)
from generator.scene.patterns.noise_blocks import NoiseParams, gaussian_blur, noise
from generator.scene.patterns.phase_shift import (
    PhaseShiftParams,
    phase_shift_decode,
    phase_shift_image,
    phase_shift_phase,
)
from generator.scene.patterns.registry import ALGORITHM_VERSION, GENERATORS, generate
from generator.scene.patterns.speckles import (
    MAX_SPECKLES,
    SpeckleParams,
    speckle,
    speckle_count,
    speckle_dots,
    speckle_expected_dark_fraction,
    speckle_sum,
)
from generator.scene.patterns.spectrum import (
    COLOR_SPECTRUM_PHASES,
    ColorSpectrumParams,
    color_spectrum,
    color_spectrum_index,
    color_spectrum_values,
)

__all__ = [
    "ALGORITHM_VERSION", "COLOR_SPECTRUM_PHASES", "DARK_FRACTION_OF_MAX", "DEFAULT_RESOLUTION", "GENERATORS",
    "IMAGE_SUFFIXES", "LUMA_WEIGHTS", "MAX_PIXELS", "MAX_SPECKLES", "PATTERNS_DIR", "RECIPE_SUFFIXES",
    "Axis", "AxisChoice", "ChessboardParams", "ColorSpectrumParams", "Descriptors", "Frame", "FrameSpec", "Generator",
    "GrayCodeParams", "NoiseParams", "PatternSequence", "PhaseShiftParams", "Recipe", "SpeckleParams",
    "UniformParams",
    "autocorrelation", "chessboard", "chessboard_corners", "color_spectrum", "color_spectrum_index",
    "color_spectrum_values", "describe", "gaussian_blur", "generate", "gray_decode", "gray_encode", "graycode_image",
    "graycode_layout", "is_file_reference", "list_patterns", "load_image_pattern", "load_pattern", "load_recipe",
    "noise", "phase_shift_decode", "phase_shift_image", "phase_shift_phase", "read_image", "speckle",
    "speckle_count", "speckle_dots", "speckle_expected_dark_fraction", "speckle_sum", "uniform",
]

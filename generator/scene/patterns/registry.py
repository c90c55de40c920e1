"""The generator registry and :func:`generate`, which builds a pattern from a generator name and
parameters (what a recipe holds)."""

from __future__ import annotations

import functools
import hashlib
import json
from collections.abc import Mapping
from typing import Any

from generator.errors import UserError, did_you_mean
from generator.scene.patterns import calibration, flat, graycode, noise_blocks, phase_shift, speckles, spectrum
from generator.scene.patterns.base import DEFAULT_RESOLUTION, check_resolution, parse_params
from generator.scene.patterns.frames import Frame, Generator, PatternSequence
from generator.scene.schema import to_plain

ALGORITHM_VERSION = 1
"""Bumped whenever a generator's output for the same recipe changes (part of the fingerprint)."""


# One entry per family module, in the order `plasterbench patterns list` shows them.
GENERATORS: dict[str, Generator] = {
    "speckle": speckles.GENERATOR,
    "noise": noise_blocks.GENERATOR,
    "graycode": graycode.GENERATOR,
    "color_spectrum": spectrum.GENERATOR,
    "phase_shift": phase_shift.GENERATOR,
    "chessboard": calibration.GENERATOR,
    "uniform": flat.GENERATOR,
}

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
    parsed = parse_params(gen.params, dict(params or {}))
    resolution = check_resolution(resolution or DEFAULT_RESOLUTION, path="resolution")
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

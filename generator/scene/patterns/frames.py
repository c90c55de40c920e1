"""What a pattern is: a :class:`PatternSequence` of :class:`Frame` images, and the registry entry
(:class:`Generator`) whose builder lists a pattern's frames, each a :class:`FrameSpec`."""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from generator.errors import UserError, did_you_mean
from generator.scene.patterns.base import Axis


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
class FrameSpec:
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
    build: Callable[[Any, tuple[int, int], int], list[FrameSpec]]
    random: bool  # uses the seed
    summary: str

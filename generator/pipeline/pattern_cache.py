"""The projector patterns of a scene, each loaded once, and what the plan asks of their images."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from generator.cameras.acquisition import Frame, Shot
from generator.errors import UserError
from generator.scene import config as cfg
from generator.scene.patterns import load_pattern


def _plain(value):
    """JSON-safe plain data (numpy scalars and tuples from pattern metadata)."""
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value.item() if type(value).__module__ == "numpy" else value


def is_mono(image: np.ndarray) -> bool:
    """True if a pattern image (H, W) or (H, W, 3) has equal channels (it can share a packed render)."""
    return image.ndim == 2 or bool(np.all(image == image[..., :1]))


def mono(image: np.ndarray) -> np.ndarray:
    """(H, W): the first channel of a monochrome pattern image."""
    return image if image.ndim == 2 else image[..., 0]


def _where(scene: cfg.Scene, i: int, pattern: str) -> str:
    """The key path of the first place that names ``pattern`` for projector ``i``."""
    pid = scene.projectors[i].id
    if scene.projectors[i].pattern == pattern:
        return f"projectors[{i}].pattern"
    groups = [(f"shots[{j}]", g) for j, g in enumerate(scene.shots or ())]
    groups += [(f"acquisition[{b}].shots[{j}]", g) for b, block in enumerate(scene.acquisition)
               for j, g in enumerate(block.shots or ())]
    for where, g in groups:
        if g.projector == pid and g.pattern == pattern:
            return f"{where}.pattern"
        if g.projector == pid and pattern in (g.patterns or ()):
            return f"{where}.patterns[{g.patterns.index(pattern)}]"
    return f"projectors[{i}].pattern"


class PatternCache:
    """Loads each (projector, pattern) once; maps its frames to acquisition Frames.

    ``scene_file``: where relative pattern files resolve and what errors name; None: the
    scene's paths are absolute already (a resolved scene) or relative to the working folder.
    """

    def __init__(self, scene: cfg.Scene, scene_file: str | Path | None):
        self.scene = scene
        self.scene_file = str(scene_file) if scene_file is not None else None
        self.base_dir = Path(scene_file).resolve().parent if scene_file is not None else None
        self.sequences: dict[tuple[str, str], object] = {}

    def sequence(self, pid: str, pattern: str):
        """The PatternSequence of projector ``pid`` showing ``pattern`` (loaded at its resolution)."""
        key = (pid, pattern)
        if key not in self.sequences:
            intr = next(p for p in self.scene.projectors if p.id == pid).intrinsics
            i = [p.id for p in self.scene.projectors].index(pid)
            try:
                self.sequences[key] = load_pattern(pattern, resolution=(intr.width, intr.height),
                                                   base_dir=self.base_dir)
            except UserError as exc:
                raise UserError(exc.message, file=exc.file or self.scene_file,
                                path=exc.path or _where(self.scene, i, pattern)) from None
        return self.sequences[key]

    def frames(self, pid: str, pattern: str) -> list[Frame]:
        seq = self.sequence(pid, pattern)
        return [Frame(id=f.id_suffix, name=f.name, index=f.index, bit=f.bit, axis=f.axis, inverse=f.inverse,
                      kind=f.kind, info=tuple(sorted((str(k), _plain(v)) for k, v in dict(f.info).items())),
                      sequence_length=len(seq)) for f in seq.frames]

    def image(self, shot: Shot) -> np.ndarray:
        """The pattern image a shot's projector shows: (H, W) or (H, W, 3), projector pixels."""
        return self.sequence(shot.projector, shot.pattern).frames[shot.frame.index].image

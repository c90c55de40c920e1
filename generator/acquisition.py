"""Acquisition: expand a scene's cameras (and later rigs, trajectories, sweeps) into shots.

A Shot is one image: a camera × a lighting condition (× pattern × focus, in later issues).
For now every camera gives one shot under all the scene's lights, with the camera's id as
the shot id. Numpy only; no renderer.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass

from . import config as cfg
from .camera import PinholeCamera


@dataclass(frozen=True)
class Shot:
    """One image to render."""

    id: str
    camera: str
    block: str
    lights: tuple[str, ...]

    def seed(self, base_seed: int) -> int:
        """The sampler seed of this shot: decorrelated across shots, stable across runs."""
        return zlib.crc32(f"{base_seed}:{self.id}".encode()) & 0x7FFFFFFF


def expand(scene: cfg.Scene) -> tuple[dict[str, PinholeCamera], list[Shot]]:
    """Cameras by id and the shots of ``scene``, in a stable order."""
    cameras = {c.id: PinholeCamera.from_config(c) for c in scene.cameras}
    lights = tuple(light.id for light in scene.lights)
    shots = [Shot(id=c.id, camera=c.id, block="cameras", lights=lights) for c in scene.cameras]
    return cameras, shots

"""Command-line changes to a scene's render settings, applied like scene values."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from generator.cameras.camera import PinholeCamera
from generator.errors import UserError
from generator.scene import config as cfg
from generator.scene.schema import parse_dataclass


@dataclass(frozen=True)
class Overrides:
    """Command-line changes to a scene's render settings (None: keep the scene's)."""

    # Samples per pixel of every render.
    spp: int | None = None
    # Factor on every camera's resolution (K scaled with it), within (0, 8].
    resolution_scale: float | None = None
    # The render seed every shot's seed derives from.
    seed: int | None = None


def apply_overrides(scene: cfg.Scene, overrides: Overrides) -> cfg.Scene:
    """A new scene with the overrides applied and validated like scene values."""
    render = cfg.scene_to_data(scene)["render"]
    for key in ("spp", "seed"):
        value = getattr(overrides, key)
        if value is not None:
            render[key] = value
    try:
        settings = parse_dataclass(cfg.RenderSettings, render, "render")
    except UserError as exc:
        raise UserError(exc.message, path=f"--{exc.path.split('.')[-1]}") from None
    scene = replace(scene, render=settings)
    s = overrides.resolution_scale
    if s is None:
        return scene
    if not 0 < s <= 8:
        raise UserError(f"must be within (0, 8], got {s}", path="--resolution-scale")
    return replace(scene, cameras=tuple(replace(c, intrinsics=_scaled(c.intrinsics, s),
                                                sensor=_scaled_sensor(c.sensor, s)) for c in scene.cameras),
                   acquisition=tuple(replace(b, intrinsics=_scaled(b.intrinsics, s), sensor=_scaled_sensor(b.sensor, s))
                                     if b.intrinsics is not None else _scaled_resolution(b, s)
                                     for b in scene.acquisition))


def _scaled_sensor(sensor, s: float):
    """The sensor of the resampled image: s times as many pixels per side, each 1/s as large, so the
    lens's diffraction blur (fixed in micrometres) covers s times as many pixels."""
    if sensor.diffraction is None:
        return sensor
    return replace(sensor, diffraction=replace(sensor.diffraction,
                                               pixel_pitch_um=sensor.diffraction.pixel_pitch_um / s))


def _scaled(intrinsics: cfg.Intrinsics, s: float) -> cfg.Intrinsics:
    """Explicit intrinsics of the image resampled by ``s`` (PinholeCamera.scaled's convention)."""
    e = intrinsics.explicit()
    cam = PinholeCamera("scaled", e.width, e.height, e.matrix, np.eye(3), np.zeros(3)).scaled(s)
    K = cam.K
    return cfg.Intrinsics(width=cam.width, height=cam.height, fx=float(K[0, 0]), fy=float(K[1, 1]),
                          cx=float(K[0, 2]), cy=float(K[1, 2]), skew=float(K[0, 1]))


def _scaled_resolution(block, s: float):
    """A block that derives K from a sensor (resolution, pitch): its stations stay as planned
    for the full sensor; only the images are resampled."""
    return replace(block, preview_scale=block.preview_scale * s, sensor=_scaled_sensor(block.sensor, s))

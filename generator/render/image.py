"""Radiance for one shot: ``mi.render`` with an explicit spp and seed. Touches Mitsuba."""

from __future__ import annotations

import numpy as np


def render_image(mi, mi_scene, sensor, spp: int, seed: int) -> np.ndarray:
    """(H, W, 3) float32 linear RGB radiance of ``mi_scene`` seen by ``sensor``.

    ``spp`` is passed on every call: ``mi.render`` otherwise keeps the sample count of the
    previous call in the sensor's sampler (../shared/MITSUBA.md).
    """
    image = mi.render(mi_scene, sensor=sensor, spp=spp, seed=seed)
    return np.array(image, dtype=np.float32)[..., :3]

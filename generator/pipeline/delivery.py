"""Writing a job's files: ray-cast and derived outputs as they are, renders through the sensor.

These run on the writer thread (writer.py) and return ``({relative path: sha256}, {shot id:
exposure scale})`` for the books; the sequence exposure is chosen on the job loop's thread.
"""

from __future__ import annotations

import zlib
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from generator import io
from generator.cameras.warp import warp_image
from generator.scene.sensor import IDEAL_SENSOR
from generator.sensor.model import deliver, metered_scale

if TYPE_CHECKING:
    from generator.pipeline.plan import Plan, Warps


def write_outputs(root: Path, outputs: list[tuple]) -> tuple[dict[str, str], dict]:
    """Write [(relative path, writer, data)]; return ({path: sha256}, {}).

    Each entry's data is dropped from ``outputs`` once written (the entry becomes (path, writer,
    None)), so a camera's truth layers (about 60 MB at 1360×904) are freed one by one while the
    job loop computes the next camera's, instead of all at the end; the largest go first (the
    three-channel layers: 15 MB each), so the overlap with the next camera's is short. The
    files and their bytes do not depend on the order.
    """
    for i in sorted(range(len(outputs)), key=lambda i: -_nbytes(outputs[i][2])):
        rel, write, data = outputs[i]
        write(root / rel, data)
        outputs[i] = (rel, write, None)
        del data
    return {rel: io.sha256_file(root / rel) for rel, _, _ in outputs}, {}


def _nbytes(data) -> int:
    """Bytes of an output's data: an array, or a dict of channel arrays."""
    if isinstance(data, dict):
        return sum(_nbytes(v) for v in data.values())
    return int(getattr(data, "nbytes", 0))


def write_unit(root: Path, unit, rgb: np.ndarray, scale: float | None, warps: Warps | None = None, sensor=None,
               seed: int = 0, K: np.ndarray | None = None) -> tuple[dict[str, str], dict[str, float]]:
    """Write a render unit's images (one shot per channel when packed); (hashes, exposures).

    ``rgb``: (H, W, 3) float32 linear radiance. ``scale``: the exposure to use (a sequence keeps
    one); None: expose each image on its own. ``warps``: shot id → [(rectified shot id,
    homography, size)]: the rectified images, warped from the linear radiance (bilinear) and
    delivered with the original's exposure. ``seed``: the scene's render seed (noise is seeded
    per shot from it); ``K``: the camera's (3, 3) intrinsics (vignetting, distortion).
    """
    hashes, exposure = {}, {}
    sensor = sensor or IDEAL_SENSOR

    def write(sid: str, image: np.ndarray, s: float | None) -> float:
        exr, png_path = f"images/{sid}.exr", f"images/{sid}.png"
        io.write_exr_rgb(root / exr, image)
        # the simulated sensor: exposure, noise (seeded per shot), ADC, mosaic, encoding
        delivered = deliver(image, sensor, zlib.crc32(f"{seed}:{sid}".encode()) & 0x7FFFFFFF, K=K, scale=s)
        png, used = delivered.image, delivered.scale
        io.write_png(root / png_path, png, significant_bits=delivered.bit_depth)  # sBIT for 12, 14 bit
        hashes[exr], hashes[png_path] = io.sha256_file(root / exr), io.sha256_file(root / png_path)
        return used

    for k, shot in enumerate(unit):
        image = rgb if len(unit) == 1 else np.repeat(rgb[..., k : k + 1], 3, axis=-1)
        exposure[shot.id] = used = write(shot.id, image, scale)
        for rid, H, size in (warps or {}).get(shot.id, ()):
            exposure[rid] = write(rid, warp_image(image, H, size).astype(np.float32), used)
    return hashes, exposure


def sequence_exposure(plan: Plan, exposure: dict[str, float], unit, rgb: np.ndarray) -> float | None:
    """One exposure per camera and projector sequence, as a real capture keeps (so a frame
    and its inverse compare in the PNGs too): set by the sequence's first rendered unit.

    ``exposure``: the books' shot id → scale, read and (for a sequence's first unit) written
    here, so the next unit sees it even before this one is written. None: not in a sequence.
    """
    key = plan.sequence_of.get(unit[0].id)
    if key is None:
        return None
    for sid, other in plan.sequence_of.items():
        if other == key and sid in exposure:
            return exposure[sid]
    # the first frame alone (packing changes nothing), metered as that camera's sensor meters
    first = rgb if len(unit) == 1 else np.repeat(rgb[..., :1], 3, axis=-1)
    config = plan.sensors[unit[0].camera]
    scale = metered_scale(first, config)  # exposure_scale(sensor_channels(first)), in blocks of rows
    exposure[unit[0].id] = scale
    return scale

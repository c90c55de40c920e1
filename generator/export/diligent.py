"""DiLiGenT photometric stereo: ``<block>PNG/{001.png…, filenames.txt, light_directions.txt,
light_intensities.txt, mask.png, Normal_gt.png, Normal_gt.npy}`` for every photometric set."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from generator import io
from generator.dataset.reader import Dataset
from generator.export.common import ExportOptions, NothingToExport, check_blocks
from generator.numbers import format_number


def opencv_to_diligent(v: np.ndarray) -> np.ndarray:
    """Camera-frame vectors from OpenCV axes (x right, y down, z forward) to DiLiGenT's (x right,
    y up, z toward the viewer): (x, −y, −z)."""
    v = np.asarray(v, dtype=np.float64)
    return v * np.array([1.0, -1.0, -1.0])


def _write_images(folder: Path, linear: list[np.ndarray], scale: float) -> list[str]:
    """001.png …: 16-bit linear radiance × scale, clipped at 1; their names."""
    names = []
    for k, rgb in enumerate(linear):
        name = f"{k + 1:03d}.png"
        io.write_png(folder / name, np.round(np.clip(rgb * scale, 0.0, 1.0) * 65535.0).astype(np.uint16))
        names.append(name)
    return names


def _write_lights(folder: Path, table: dict, R: np.ndarray, scale: float) -> None:
    """light_directions.txt and light_intensities.txt, one row per image."""
    target = np.asarray(table["target"], dtype=float)
    dirs, intens = [], []
    for row in table["images"]:
        to_light = np.asarray(row["position"], dtype=float) - target
        dist = float(np.linalg.norm(to_light))
        dirs.append(opencv_to_diligent(R @ (to_light / dist)))
        # the irradiance factor at the target, in the 16-bit image's units (value / 65535):
        # value/65535 / intensity = albedo · cos θ there (L = albedo/π · I · cos θ / r²)
        intens.append(np.asarray(row["intensity"], dtype=float) * scale / (math.pi * dist**2))
    io.atomic_write_text(folder / "light_directions.txt",
                         "\n".join(" ".join(format_number(x) for x in d) for d in dirs) + "\n")
    io.atomic_write_text(folder / "light_intensities.txt",
                         "\n".join(" ".join(format_number(x) for x in e) for e in intens) + "\n")


def _write_truth(ds: Dataset, folder: Path, cam_id: str) -> None:
    """mask.png, Normal_gt.npy and Normal_gt.png of the set's camera."""
    mask = ds.truth(cam_id, "mask")
    io.write_png(folder / "mask.png", np.where(mask > 0, 255, 0).astype(np.uint8))
    n = opencv_to_diligent(ds.truth(cam_id, "normal_camera"))
    hit = (mask > 0) & np.isfinite(n).all(axis=-1)
    n = np.where(hit[..., None], n, 0.0).astype(np.float32)
    np.save(folder / "Normal_gt.npy", n, allow_pickle=False)
    vis = np.where(hit[..., None], np.round((n + 1.0) / 2.0 * 65535.0), 0).astype(np.uint16)
    io.write_png(folder / "Normal_gt.png", vis)


def export_diligent(ds: Dataset, out: Path, opts: ExportOptions) -> dict:
    check_blocks(ds, opts)
    tables = sorted(rel for rel in ds.manifest.files if rel.startswith("photometric/") and rel.endswith(".json"))
    sets = []
    for rel in tables:
        block = Path(rel).stem
        if opts.blocks is not None and block not in opts.blocks:
            continue
        table = ds.read_json(rel)
        cam_id = table["camera"]
        rows = table["images"]
        linear = [ds.image(row["shot"], "exr").astype(np.float64) for row in rows]
        peak = max(float(np.percentile(rgb.max(axis=-1), 99.9)) for rgb in linear)
        scale = 1.0 / peak if peak > 0 else 1.0
        folder = out / f"{block}PNG"
        names = _write_images(folder, linear, scale)
        io.atomic_write_text(folder / "filenames.txt", "\n".join(names) + "\n")
        _write_lights(folder, table, ds.cameras[cam_id].R, scale)
        _write_truth(ds, folder, cam_id)
        sets.append({"block": block, "folder": folder.name, "camera": cam_id, "shots": [r["shot"] for r in rows],
                     "lights": [r["light"] for r in rows], "scale": scale})
    if not sets:
        raise NothingToExport("the dataset has no photometric set (a photometric block makes one)",
                              file=str(ds.root))
    return {"sets": sets, "conventions": {
        "axes": "camera frame in DiLiGenT axes: x right, y up, z toward the viewer = (x, -y, -z) of OpenCV's",
        "images": "001.png ...: 16-bit RGB, LINEAR radiance (from images/<shot>.exr, not the sRGB PNG) times one "
                  "scale per set (plasterbench_export.json: sets[].scale), clipped at 1 = 65535",
        "light_directions": "unit vectors from the block's target point toward each light, camera frame, DiLiGenT "
                            "axes; the lights are NEAR point lights: per-pixel directions differ (positions in "
                            "the dataset's photometric/<block>.json)",
        "light_intensities": "per RGB channel, scale * I / (pi * d^2) with I in W/sr and d the light's distance "
                             "from the target: value/65535 divided by it is albedo * cos(theta) at the target",
        "normals": "Normal_gt.npy: (H, W, 3) float32 unit normals, DiLiGenT axes, facing the camera (z > 0), 0 "
                   "outside the mask; Normal_gt.png: 16-bit RGB (n + 1) / 2 * 65535, 0 outside the mask",
        "mask": "mask.png: 255 where a surface is seen (the whole visible scene has ground truth)",
        "shot_filter": "not used: a photometric set is all of its images"}}


EXPORTERS = {"diligent": export_diligent}

__all__ = ["EXPORTERS", "export_diligent", "opencv_to_diligent"]

"""Read a rendered dataset: ``generator.dataset.reader.load(DIR)`` (numpy only, no renderer).

Tools read the manifest instead of parsing file names::

    ds = load("renders/sphere")
    cam = ds.cameras["cam0"]                 # PinholeCamera: K, R, C, t, P
    depth = ds.truth("cam0", "depth")        # (H, W) float32, metres, camera z, +inf = none
    rgb = ds.image("cam0")                   # (H, W, 3) float32 linear radiance
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from generator import io
from generator.cameras.camera import PinholeCamera
from generator.errors import UserError

_VECTOR_LAYERS = ("normal_camera", "normal_world", "position")


@dataclass(frozen=True, eq=False)
class Dataset:
    """A dataset folder and its manifest."""

    root: Path
    manifest: dict
    cameras: dict[str, PinholeCamera]

    @property
    def shots(self) -> list[dict]:
        return self.manifest["shots"]

    def shot(self, shot_id: str) -> dict:
        for s in self.shots:
            if s["id"] == shot_id:
                return s
        raise UserError(f"no shot {shot_id!r}; shots: {', '.join(s['id'] for s in self.shots)}", file=str(self.root))

    def image(self, shot_id: str, kind: str = "exr") -> np.ndarray:
        """``exr``: (H, W, 3) float32 linear radiance; ``png``: (H, W, 3) uint16 delivered image."""
        rel = self.shot(shot_id)["images"][kind]
        if kind == "png":
            return io.read_png(self.root / rel)
        ch = io.read_exr(self.root / rel)
        return np.stack([ch["R"], ch["G"], ch["B"]], axis=-1)

    def truth(self, camera_id: str, layer: str) -> np.ndarray:
        """One ground-truth layer of a camera (shapes and units: generator.truth.cast)."""
        layers = self.manifest["truth"].get(camera_id)
        if layers is None:
            raise UserError(f"no ground truth for camera {camera_id!r}", file=str(self.root))
        if layer not in layers:
            raise UserError(f"no layer {layer!r}; layers: {', '.join(layers)}", file=str(self.root))
        path = self.root / layers[layer]
        if path.suffix == ".png":
            return io.read_png(path)
        ch = io.read_exr(path)
        if layer in _VECTOR_LAYERS:
            return np.stack([ch["X"], ch["Y"], ch["Z"]], axis=-1)
        if set(ch) == {"u", "v"}:  # projector_<id>_uv: (H, W, 2) projector pixels, NaN = not lit
            return np.stack([ch["u"], ch["v"]], axis=-1)
        if set(ch) == {"coc", "coc_signed"}:  # (H, W, 2): diameter, signed diameter (pixels)
            return np.stack([ch["coc"], ch["coc_signed"]], axis=-1)
        (only,) = ch.values()
        return only

    def verify(self) -> list[str]:
        """Relative paths whose file is missing or whose sha256 differs from the manifest."""
        bad = []
        for rel, digest in self.manifest["files"].items():
            path = self.root / rel
            if not path.exists() or io.sha256_file(path) != digest:
                bad.append(rel)
        return bad


def load(root: str | Path) -> Dataset:
    """Open the dataset in folder ``root``; UserError if it is not one."""
    root = Path(root)
    path = root / "manifest.json"
    if not path.exists():
        raise UserError("not a plasterbench dataset (no manifest.json)", file=str(root))
    try:
        manifest = io.read_json(path)
    except ValueError as exc:
        raise UserError(f"manifest.json is not valid JSON: {exc}", file=str(root)) from None
    if manifest.get("schema") != 1:
        raise UserError(f"manifest schema {manifest.get('schema')!r} is not supported (expected 1)", file=str(path))
    cameras = {cid: PinholeCamera.from_json(io.read_json(root / entry["file"]))
               for cid, entry in manifest["cameras"].items()}
    return Dataset(root, manifest, cameras)

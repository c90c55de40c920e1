"""Read a rendered dataset: ``generator.dataset.reader.load(DIR)`` (numpy only, no renderer).

Tools read the typed manifest (generator.dataset.manifest) instead of parsing file names::

    ds = load("renders/sphere")
    cam = ds.cameras["cam0"]                 # PinholeCamera: K, R, C, t, P
    depth = ds.truth("cam0", "depth")        # (H, W) float32, metres, camera z, +inf = none
    rgb = ds.image("cam0")                   # (H, W, 3) float32 linear radiance
    ds.manifest.shot("cam0").images.png      # the typed manifest; ds.manifest.to_json(): plain data
    scene = ds.scene()                       # the resolved scene, generator.scene.config.Scene
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from generator import io
from generator.cameras.camera import PinholeCamera
from generator.dataset.manifest import MANIFEST_FILE, Manifest, ShotEntry
from generator.errors import UserError, did_you_mean

_VECTOR_LAYERS = ("normal_camera", "normal_world", "position")


@dataclass(frozen=True, eq=False)
class Dataset:
    """A dataset folder, its typed manifest and its cameras."""

    root: Path
    manifest: Manifest
    cameras: dict[str, PinholeCamera]

    @property
    def shots(self) -> tuple[ShotEntry, ...]:
        return self.manifest.shots

    def shot(self, shot_id: str) -> ShotEntry:
        """The shot ``shot_id``; UserError (naming the dataset and the shots) if there is none."""
        try:
            return self.manifest.shot(shot_id)
        except UserError as exc:
            raise UserError(exc.message, file=str(self.root)) from None

    def image(self, shot_id: str, kind: str = "exr") -> np.ndarray:
        """``exr``: (H, W, 3) float32 linear radiance; ``png``: (H, W, 3) uint16 delivered image
        (8/16-bit and (H, W) for a one-channel sensor: see docs/dataset.md)."""
        images = self.shot(shot_id).images
        if kind == "png":
            return io.read_png(self.root / images.png)
        if kind != "exr":
            raise ValueError(f"kind must be 'exr' or 'png', got {kind!r}")
        ch = io.read_exr(self.root / images.exr)
        return np.stack([ch["R"], ch["G"], ch["B"]], axis=-1)

    def has_truth(self, camera_id: str, layer: str) -> bool:
        """Whether the manifest lists ``layer`` for ``camera_id``."""
        return layer in self.manifest.layers(camera_id)

    def truth(self, camera_id: str, layer: str) -> np.ndarray:
        """One ground-truth layer of a camera (shapes and units: docs/dataset.md, generator.truth)."""
        layers = self.manifest.truth.get(camera_id)
        if layers is None:
            raise UserError(f"no ground truth for camera {camera_id!r}{did_you_mean(camera_id, self.manifest.truth)}",
                            file=str(self.root))
        if layer not in layers:
            raise UserError(f"no layer {layer!r}{did_you_mean(layer, layers)}; layers: {', '.join(layers)}",
                            file=str(self.root))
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
        for rel, digest in self.manifest.files.items():
            path = self.root / rel
            if not path.exists() or io.sha256_file(path) != digest:
                bad.append(rel)
        return bad

    # -- the resolved scene (the one reader of scene.resolved.yaml) ----------------------------
    @property
    def scene_file(self) -> Path:
        """The resolved scene's path, ``DIR/scene.resolved.yaml``."""
        return self.root / self.manifest.scene.file

    def scene_data(self) -> dict:
        """The resolved scene as plain data (the parsed YAML mapping, not validated); UserError
        naming the file (and line) if it is missing, unreadable or not a mapping."""
        from generator.scene.config import read_yaml

        data = read_yaml(self.scene_file)
        if not isinstance(data, dict):
            raise UserError("the resolved scene is not a YAML mapping", file=str(self.scene_file))
        return data

    def scene(self):
        """The resolved scene as the typed ``generator.scene.config.Scene``, validated as a scene
        file is (UserError naming the file and key path if it is not one)."""
        from generator.scene.config import load_scene

        return load_scene(self.scene_file)

    def geometry(self) -> list:
        """The exact geometry of every scene object, in scene order
        (``generator.scene.geometry.scene_geometry`` of :meth:`scene`)."""
        from generator.scene.geometry import scene_geometry

        return scene_geometry(self.scene(), self.scene_file)


def load(root: str | Path) -> Dataset:
    """Open the dataset in folder ``root``; UserError if it is not one (no or a wrong manifest)."""
    root = Path(root)
    path = root / MANIFEST_FILE
    if not path.exists():
        raise UserError(f"not a plasterbench dataset (no {MANIFEST_FILE})", file=str(root))
    try:
        data = io.read_json(path)
    except ValueError as exc:
        raise UserError(f"{MANIFEST_FILE} is not valid JSON: {exc}", file=str(root)) from None
    manifest = Manifest.from_json(data, str(path))
    cameras = {cid: PinholeCamera.from_json(io.read_json(root / entry.file)) for cid, entry in manifest.cameras.items()}
    return Dataset(root, manifest, cameras)

"""Reading and writing scene files: YAML → validated :class:`~generator.scene.model.Scene` → YAML.

Loading fills every default and makes every intrinsics explicit; the resolved scene (written
into a dataset) loads back to itself from anywhere, file paths made absolute.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

from generator.errors import UserError
from generator.scene.blocks import ShotConfig
from generator.scene.model import Scene
from generator.scene.objects import MeshFile
from generator.scene.patterns.load import is_file_reference
from generator.scene.realism import apply_realism
from generator.scene.schema import parse_dataclass, to_plain
from generator.scene.yaml_io import dump_yaml, read_yaml

# A scene file's variant grid (generator.pipeline.variants reads it for --variants); not the scene's.
VARIANTS_SECTION = "variants"


def scene_from_data(data: Any, file: str | None = None) -> Scene:
    """Validate plain data (a parsed YAML document) into a Scene with explicit intrinsics.
    A top-level ``variants:`` section (a variant grid, read by ``--variants``) is left aside; a
    ``realism:`` key is expanded into the values it stands for (generator.scene.realism)."""
    if isinstance(data, dict) and VARIANTS_SECTION in data:
        data = {k: v for k, v in data.items() if k != VARIANTS_SECTION}
    data = apply_realism(data, file)
    try:
        scene = parse_dataclass(Scene, data, "")
    except UserError as exc:
        raise UserError(exc.message, file=file, path=exc.path or None) from None
    cameras = tuple(replace(c, intrinsics=c.intrinsics.explicit()) for c in scene.cameras)
    projectors = tuple(replace(p, intrinsics=p.intrinsics.explicit()) for p in scene.projectors)
    blocks = tuple(replace(b, intrinsics=b.intrinsics.explicit()) if b.intrinsics is not None else b
                   for b in scene.acquisition)
    scene = replace(scene, cameras=cameras, acquisition=blocks, projectors=projectors)
    if file is not None:
        # Mesh files resolve against the scene file; the resolved scene (written into the
        # dataset folder) holds absolute paths so that it loads from anywhere.
        base = Path(file).resolve().parent
        objects = tuple(replace(o, file=str((base / o.file).resolve())) if isinstance(o, MeshFile) else o
                        for o in scene.objects)

        def pattern_path(p: str | None) -> str | None:
            # a file (not a pattern name): absolute, like mesh files
            if p is not None and is_file_reference(p):
                return str((base / p).resolve())
            return p

        def group(g: ShotConfig) -> ShotConfig:
            return replace(g, pattern=pattern_path(g.pattern),
                           patterns=tuple(map(pattern_path, g.patterns)) if g.patterns else g.patterns)

        scene = replace(scene, objects=objects,
                        projectors=tuple(replace(p, pattern=pattern_path(p.pattern)) for p in scene.projectors),
                        shots=tuple(map(group, scene.shots)) if scene.shots is not None else None,
                        acquisition=tuple(replace(b, shots=tuple(map(group, b.shots)) if b.shots else b.shots)
                                          for b in scene.acquisition))
    return scene


def load_scene(path: str | Path) -> Scene:
    """Load and validate a scene file; raise UserError (file, key path, message) if it is wrong."""
    return scene_from_data(read_yaml(path), file=str(path))


def scene_to_data(scene: Scene) -> dict:
    """The plain-data form of a scene (every default filled in), which loads back to itself."""
    return to_plain(scene)


def dump_scene_yaml(scene: Scene) -> str:
    """The resolved scene as YAML text: every default filled in, intrinsics explicit."""
    return dump_yaml(scene_to_data(scene))

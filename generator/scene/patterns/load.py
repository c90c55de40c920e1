"""Patterns by name or file: shipped and user recipes (``patterns/NAME.yaml``) and user images (PNG, EXR)."""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from generator.errors import UserError, did_you_mean
from generator.io import read_exr, read_png, sha256_file
from generator.scene.fields import file_reference_problem
from generator.scene.patterns.base import check_resolution
from generator.scene.patterns.frames import Frame, PatternSequence
from generator.scene.patterns.registry import GENERATORS, generate
from generator.scene.schema import parse_dataclass
from generator.scene.yaml_io import read_yaml

PATTERNS_DIR = Path(__file__).resolve().parents[3] / "patterns"
"""The shipped recipes (``patterns/NAME.yaml``)."""

RECIPE_SUFFIXES = (".yaml", ".yml")

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


def is_file_reference(text: str) -> bool:
    """Whether a pattern string names a file (an image or recipe suffix, or a path separator)
    rather than a NAME looked up among the recipes."""
    suffix = Path(text).suffix.lower()
    return suffix in IMAGE_SUFFIXES or suffix in RECIPE_SUFFIXES or "/" in text or "\\" in text


def pattern_reference_problem(text: str) -> str | None:
    """What makes ``text`` unusable as a pattern NAME or file (a NUL, a name or path longer
    than the file system takes), or None. A NAME counts the ``.yaml`` it is looked up with."""
    return file_reference_problem(text, "" if is_file_reference(text) else RECIPE_SUFFIXES[0])


def check_pattern_reference(fail, key: str, text: str) -> None:
    """For a scene model ``_check``: ``text`` can name a pattern (see :func:`pattern_reference_problem`)."""
    problem = pattern_reference_problem(text)
    if problem is not None:
        fail(key, f"a pattern name or file {problem}")


def _is_file(path: Path) -> bool:
    """``path.is_file()``, False where the file system refuses the path (too long, say)."""
    try:
        return path.is_file()
    except OSError:
        return False


@dataclass(frozen=True, kw_only=True)
class Recipe:
    """A named pattern: ``patterns/NAME.yaml``."""

    # A GENERATORS key: speckle, noise, graycode, color_spectrum, phase_shift, chessboard, uniform.
    generator: str
    # The generator's parameters (see its *Params dataclass); omitted: all defaults.
    params: Any = None
    # Seed of the random generators (ignored by the others).
    seed: int = 0
    # One line for `plasterbench patterns list` and the README.
    description: str = ""
    # A set the pattern belongs to, e.g. "texture" (the 23 stereo textures).
    group: str | None = None
    # Pin a resolution (width, height); omitted: the projector's.
    resolution: tuple[int, int] | None = None

    def _check(self, fail) -> None:
        if self.generator not in GENERATORS:
            fail("generator", f"unknown generator {self.generator!r}{did_you_mean(self.generator, GENERATORS)}; "
                              f"generators: {', '.join(GENERATORS)}")
        if self.params is not None and not isinstance(self.params, dict):
            fail("params", f"expected a mapping of parameters, got {type(self.params).__name__}")
        if self.seed < 0:
            fail("seed", f"must be >= 0, got {self.seed}")


def load_recipe(path: str | Path, resolution: tuple[int, int] | None = None) -> PatternSequence:
    """A recipe file → its PatternSequence; errors carry the file and key path."""
    path = Path(path)
    data = read_yaml(path)
    try:
        recipe = parse_dataclass(Recipe, data if data is not None else {}, "")
        return generate(recipe.generator, resolution or recipe.resolution, recipe.seed, name=path.stem,
                        params=recipe.params, source=str(path), description=recipe.description, group=recipe.group)
    except UserError as exc:
        raise exc.located(file=str(path)) from None


def _read_png(path: Path) -> np.ndarray:
    """8-bit / 255, 16-bit / 65535; grey, RGB, or RGBA with an opaque alpha (dropped)."""
    raw = read_png(path)
    scale = {np.dtype(np.uint8): 255.0, np.dtype(np.uint16): 65535.0}.get(raw.dtype)
    if scale is None:
        raise UserError(f"expected an 8- or 16-bit PNG, got {raw.dtype}", file=str(path))
    img = raw.astype(np.float32) / np.float32(scale)
    if img.ndim == 3 and img.shape[2] == 4:
        if not np.all(img[..., 3] == 1.0):
            raise UserError("the PNG has transparent pixels; a projector image has no alpha", file=str(path))
        img = img[..., :3]
    return img


def _read_exr(path: Path) -> np.ndarray:
    """Channels R, G, B (colour), or a single channel (Y or any one name)."""
    channels = read_exr(path)
    if all(c in channels for c in "RGB"):
        return np.stack([channels[c] for c in "RGB"], axis=-1).astype(np.float32)
    if len(channels) == 1:
        return next(iter(channels.values())).astype(np.float32)
    if "Y" in channels:
        return channels["Y"].astype(np.float32)
    raise UserError(f"expected EXR channels R, G, B or one channel, got {', '.join(sorted(channels))}",
                    file=str(path))


# User image readers by file suffix: (H, W) or (H, W, C) float32, values as stored.
_IMAGE_READERS: dict[str, Callable[[Path], np.ndarray]] = {".png": _read_png, ".exr": _read_exr}
IMAGE_SUFFIXES = tuple(_IMAGE_READERS)


def read_image(path: str | Path) -> np.ndarray:
    """A user image → (H, W) or (H, W, 3) float32 in [0, 1].

    PNG: 8-bit / 255, 16-bit / 65535 (grey, RGB, or RGBA with an opaque alpha, which is
    dropped). EXR: channels R, G, B (colour) or a single channel (Y or any one name); values
    must already lie in [0, 1].
    """
    path = Path(path)
    if not _is_file(path):
        raise UserError("no such image file", file=str(path))
    reader = _IMAGE_READERS.get(path.suffix.lower())
    if reader is None:
        raise UserError(f"expected a .png or .exr image, got {path.suffix or 'no suffix'}", file=str(path))
    try:
        img = reader(path)
    except (OSError, RuntimeError, ValueError) as exc:  # RuntimeError: OpenEXR's "Unable to open ..."
        raise UserError(f"cannot read image: {exc}", file=str(path)) from None
    if img.ndim == 3 and img.shape[2] not in (1, 3):
        raise UserError(f"expected 1 or 3 channels, got {img.shape[2]}", file=str(path))
    if img.ndim == 3 and img.shape[2] == 1:
        img = img[..., 0]
    if not np.all(np.isfinite(img)):
        raise UserError("the image has NaN or infinite values", file=str(path))
    lo, hi = float(img.min()), float(img.max())
    if lo < 0 or hi > 1:
        raise UserError(f"values must lie in [0, 1] (the projector's range), got [{lo:g}, {hi:g}]; scale the image",
                        file=str(path))
    return np.ascontiguousarray(img, dtype=np.float32)


def load_image_pattern(path: str | Path, resolution: tuple[int, int] | None = None) -> PatternSequence:
    """A user image → a sequence of one frame named after the file stem.

    The projector shows image pixels 1:1: with ``resolution`` given, the image must have it.
    """
    path = Path(path)
    img = read_image(path)
    size = (img.shape[1], img.shape[0])
    if resolution is not None and tuple(resolution) != size:
        raise UserError(f"the image is {size[0]}×{size[1]} px but the projector has {resolution[0]}×{resolution[1]}; "
                        f"resize the image or set the projector's resolution", file=str(path))

    name = path.stem
    frame = Frame(name=name, index=0, id_suffix=name, kind="texture", info={}, make=lambda: img)
    return PatternSequence(name=name, source=str(path), generator="image", params={"file": str(path)}, seed=None,
                           resolution=size, frames=(frame,), sha256=sha256_file(path))


def list_patterns(search_dir: str | Path | None = None, group: str | None = None) -> list[str]:
    """Names of the recipes (and images) in ``search_dir`` (default: the shipped patterns/), sorted.

    With ``group``, only recipes whose ``group`` key equals it (e.g. "texture").
    """
    folder = Path(search_dir) if search_dir is not None else PATTERNS_DIR
    if not folder.is_dir():
        return []
    names = set()
    for f in folder.iterdir():
        if not f.is_file() or not _NAME.match(f.stem):
            continue
        if f.suffix.lower() in RECIPE_SUFFIXES:
            if group is not None:
                try:
                    data = read_yaml(f)
                except UserError:
                    continue
                if not isinstance(data, dict) or data.get("group") != group:
                    continue
            names.add(f.stem)
        elif f.suffix.lower() in IMAGE_SUFFIXES and group is None:
            names.add(f.stem)
    return sorted(names)


def load_pattern(name_or_path: str | Path, resolution: tuple[int, int] | None = None,
                 search_dir: str | Path | None = None, *, base_dir: str | Path | None = None) -> PatternSequence:
    """A pattern NAME or file path → its PatternSequence.

    - A path ending in ``.png`` / ``.exr`` is a user image; ``.yaml`` / ``.yml`` a recipe file.
      Relative paths are relative to ``base_dir`` (e.g. the scene file's folder), default the
      current directory.
    - Otherwise it is a NAME looked up in ``search_dir`` (default: the shipped ``patterns/``) as
      ``NAME.yaml``, then ``NAME.png``, ``NAME.exr``.

    ``resolution`` (width, height) is the projector's; None: the recipe's pinned resolution,
    else :data:`DEFAULT_RESOLUTION` (an image keeps its own size).
    """
    text = str(name_or_path)
    if not text:
        raise UserError("expected a pattern name or an image path, got an empty string")
    problem = pattern_reference_problem(text)
    if problem is not None:
        raise UserError(f"a pattern name or file {problem}")
    if resolution is not None:
        resolution = check_resolution(resolution, path="resolution")
    path = Path(text)
    suffix = path.suffix.lower()
    if is_file_reference(text):
        if not path.is_absolute() and base_dir is not None:
            path = Path(base_dir) / path
        if suffix in IMAGE_SUFFIXES:
            return load_image_pattern(path, resolution)
        if suffix in RECIPE_SUFFIXES:
            if not _is_file(path):
                raise UserError("no such recipe file", file=str(path))
            return load_recipe(path, resolution)
        raise UserError(f"expected a pattern name, a .yaml recipe or a .png/.exr image, got {text!r}")
    folder = Path(search_dir) if search_dir is not None else PATTERNS_DIR
    for suffix in (*RECIPE_SUFFIXES, *IMAGE_SUFFIXES):
        candidate = folder / f"{text}{suffix}"
        if _is_file(candidate):
            if suffix in RECIPE_SUFFIXES:
                return load_recipe(candidate, resolution)
            return load_image_pattern(candidate, resolution)
    known = list_patterns(folder)
    shown = text if len(text) <= 60 else text[:57] + "..."
    raise UserError(f"unknown pattern {shown!r}{did_you_mean(text, known)}; patterns in {folder}: "
                    f"{', '.join(known) if known else 'none'}")

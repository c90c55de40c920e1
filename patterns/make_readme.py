"""Regenerate patterns/thumbs/NAME.png and the generated tables of patterns/README.md.

Run from anywhere: ``python patterns/make_readme.py``. The hand-written parts of the README
stay as they are; only the text between ``<!-- BEGIN GENERATED: x -->`` and
``<!-- END GENERATED: x -->`` is replaced. Thumbnails are 128×96 8-bit PNGs:

- textures (``group: texture``): the central 128×96 projector pixels at 1:1, so the grain
  is visible as the projector shows it;
- everything else: the whole frame reduced 8× (area average); a sequence shows four of
  its frames (indices 0, n/4, n/2, 3n/4) as a 2×2 mosaic, each the central half of the
  frame (512×384 of 1024×768) reduced 8×.

Descriptors are computed at the projector's default 1024×768 (generator.scene.patterns.describe).
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import cv2
import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from generator.io import write_png  # noqa: E402
from generator.scene.patterns import GENERATORS, describe, list_patterns, load_pattern  # noqa: E402

THUMB_W, THUMB_H = 128, 96


def _to_rgb8(image: np.ndarray) -> np.ndarray:
    img = np.clip(image, 0, 1)
    if img.ndim == 2:
        img = np.repeat(img[..., None], 3, axis=-1)
    return np.round(img * 255).astype(np.uint8)


def _reduce(image: np.ndarray, width: int, height: int) -> np.ndarray:
    return cv2.resize(np.asarray(image, dtype=np.float32), (width, height), interpolation=cv2.INTER_AREA)


def _crop(image: np.ndarray) -> np.ndarray:
    h, w = image.shape[:2]
    y0, x0 = max(0, (h - THUMB_H) // 2), max(0, (w - THUMB_W) // 2)
    return image[y0:y0 + THUMB_H, x0:x0 + THUMB_W]


def _central_half(image: np.ndarray) -> np.ndarray:
    h, w = image.shape[:2]
    return image[h // 4: h // 4 + h // 2, w // 4: w // 4 + w // 2]


def _study_order(names: list[str]) -> list[str]:
    """The study's speckle first, then by generator (registry order), then by name."""
    order = {g: i for i, g in enumerate(GENERATORS)}

    def key(name: str):
        seq = load_pattern(name)
        natural = [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", name)]  # noise_2px before noise_16px
        return (name != "speckle_jennings", order.get(seq.generator, len(order)), natural)

    return sorted(names, key=key)


def thumbnail(seq) -> np.ndarray:
    """(96, 128, 3) uint8 thumbnail of a PatternSequence (see the module docstring)."""
    if seq.group == "texture" and not seq.is_sequence:
        return _to_rgb8(_crop(seq.frames[0].image))
    if not seq.is_sequence:
        return _to_rgb8(_reduce(seq.frames[0].image, THUMB_W, THUMB_H))
    n = len(seq)
    tiles = [_to_rgb8(_reduce(_central_half(seq.frames[k].image), THUMB_W // 2, THUMB_H // 2))
             for k in (0, n // 4, n // 2, 3 * n // 4)]
    top, bottom = np.concatenate(tiles[:2], axis=1), np.concatenate(tiles[2:], axis=1)
    mosaic = np.concatenate([top, bottom], axis=0)
    mosaic[THUMB_H // 2 - 1: THUMB_H // 2 + 1, :] = (255, 0, 255)  # magenta seams between the tiles
    mosaic[:, THUMB_W // 2 - 1: THUMB_W // 2 + 1] = (255, 0, 255)
    return mosaic


def _num(value: float, digits: int = 3) -> str:
    if np.isnan(value):
        return "—"
    if np.isinf(value):
        return "∞"
    return f"{value:.{digits}f}"


def texture_table(names: list[str]) -> str:
    header = ["#", "name", "thumbnail (1:1 crop)", "generator", "mean", "std", "dark (< 0.5·max)",
              "ACF width px (x, y)", "description"]
    rows = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for i, name in enumerate(names, 1):
        seq = load_pattern(name)
        d = describe(seq.frames[0].image)
        width = f"{_num(d.acf_width_px, 2)} ({_num(d.acf_width_x_px, 2)}, {_num(d.acf_width_y_px, 2)})"
        rows.append(f"| {i} | `{name}` | ![{name}](thumbs/{name}.png) | {seq.generator} | {_num(d.mean)} | "
                    f"{_num(d.std)} | {_num(d.dark_fraction)} | {width} | {seq.description} |")
    return "\n".join(rows)


def _frame_ids(seq) -> str:
    ids = [f.id_suffix for f in seq]
    if len(ids) <= 4:
        return ", ".join(f"`{i}`" for i in ids)
    return f"`{ids[0]}`, `{ids[1]}`, … `{ids[-2]}`, `{ids[-1]}`"


def other_table(names: list[str]) -> str:
    rows = ["| name | thumbnail | generator | frames | frame ids | description |", "|---|---|---|---|---|---|"]
    for name in names:
        seq = load_pattern(name)
        rows.append(f"| `{name}` | ![{name}](thumbs/{name}.png) | {seq.generator} | {len(seq)} | {_frame_ids(seq)} | "
                    f"{seq.description} |")
    return "\n".join(rows)


def replace_block(text: str, key: str, body: str) -> str:
    pattern = re.compile(rf"(<!-- BEGIN GENERATED: {key} -->).*?(<!-- END GENERATED: {key} -->)", re.S)
    if not pattern.search(text):
        raise SystemExit(f"README.md has no '<!-- BEGIN GENERATED: {key} -->' block")
    return pattern.sub(lambda m: f"{m.group(1)}\n{body}\n{m.group(2)}", text)


def main() -> int:
    textures = _study_order(list_patterns(HERE, group="texture"))
    others = [n for n in list_patterns(HERE) if n not in textures]
    thumbs = HERE / "thumbs"
    thumbs.mkdir(exist_ok=True)
    wanted = set(textures) | set(others)
    for stale in thumbs.glob("*.png"):
        if stale.stem not in wanted:
            stale.unlink()
    for name in textures + others:
        write_png(thumbs / f"{name}.png", thumbnail(load_pattern(name)))
    readme = HERE / "README.md"
    text = readme.read_text(encoding="utf-8")
    text = replace_block(text, "textures", texture_table(textures))
    text = replace_block(text, "others", other_table(others))
    readme.write_text(text, encoding="utf-8")
    total = sum(f.stat().st_size for f in thumbs.glob("*.png"))
    sys.stdout.write(f"{len(textures)} textures, {len(others)} other patterns; thumbnails {total / 1024:.0f} KiB\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""``plasterbench patterns``: list, render and describe the projector's texture patterns.

Two entry points for the main CLI: :func:`add_parser` adds the ``patterns`` subcommand to its
subparsers, :func:`run` executes it (exit 0; a user mistake raises
:class:`~generator.errors.UserError`, which the main CLI prints as ``error: ...``, exit 2).
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from pathlib import Path

import numpy as np

from generator.errors import UserError
from generator.io import write_exr, write_png
from generator.numbers import format_number
from generator.scene.patterns import describe, list_patterns, load_pattern

_RESOLUTION = re.compile(r"^\s*(\d+)\s*[xX×]\s*(\d+)\s*$")


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``patterns`` (with ``render``, ``describe``, ``list``) to an argparse subparsers object."""
    p = subparsers.add_parser("patterns", help="the projector's texture patterns: list, render, describe",
                              description="The LCD projector's texture-pattern library (patterns/*.yaml).")
    sub = p.add_subparsers(dest="patterns_command", metavar="ACTION")

    def common(q: argparse.ArgumentParser) -> None:
        q.add_argument("--resolution", metavar="WxH", help="projector resolution (default: the recipe's or 1024x768)")
        q.add_argument("--patterns-dir", metavar="DIR", help="folder of recipes (default: the shipped patterns/)")

    r = sub.add_parser("render", help="write a pattern (one frame, or every frame of a sequence) as PNG or EXR")
    r.add_argument("name", help="pattern name (patterns/NAME.yaml), recipe file or image file")
    r.add_argument("--out", required=True,
                   help="output file (.png or .exr); for a whole sequence a folder (one <frame id>.png per frame)")
    r.add_argument("--frame", metavar="K", help="one frame of a sequence: its index or id (e.g. 3, col_03)")
    r.add_argument("--bit-depth", type=int, choices=(8, 16), default=8, help="PNG bit depth (default 8)")
    common(r)

    d = sub.add_parser("describe", help="print mean, contrast, dark fraction and autocorrelation width")
    d.add_argument("name", help="pattern name, recipe file or image file")
    d.add_argument("--frame", metavar="K", help="only this frame of a sequence (index or id)")
    d.add_argument("--json", action="store_true", help="one JSON object per line")
    common(d)

    li = sub.add_parser("list", help="list the named patterns")
    li.add_argument("--group", help="only patterns of this group (e.g. texture)")
    common(li)
    return p


def parse_resolution(text: str | None) -> tuple[int, int] | None:
    """``"1024x768"`` → (1024, 768); None → None. UserError for anything else."""
    if text is None:
        return None
    m = _RESOLUTION.match(text)
    if not m or int(m.group(1)) < 1 or int(m.group(2)) < 1:
        raise UserError(f"expected WIDTHxHEIGHT (e.g. 1024x768), got {text!r}", path="--resolution")
    return int(m.group(1)), int(m.group(2))


def _frame_key(text: str) -> int | str:
    return int(text) if re.fullmatch(r"-?\d+", text.strip()) else text.strip()


def _load(args):
    return load_pattern(args.name, parse_resolution(args.resolution), args.patterns_dir)


def _write(path: Path, image: np.ndarray, bit_depth: int) -> None:
    suffix = path.suffix.lower()
    if suffix == ".exr":
        if image.ndim == 3:
            write_exr(path, {"R": image[..., 0], "G": image[..., 1], "B": image[..., 2]})
        else:
            write_exr(path, {"Y": image})
        return
    if suffix != ".png":
        raise UserError(f"expected an output ending in .png or .exr, got {path.name!r}", path="--out")
    full = 255 if bit_depth == 8 else 65535
    dtype = np.uint8 if bit_depth == 8 else np.uint16
    write_png(path, np.round(np.clip(image, 0, 1) * full).astype(dtype))


def _render(args) -> int:
    seq = _load(args)
    out = Path(args.out)
    if args.frame is not None:
        frames = [seq[_frame_key(args.frame)]]
    else:
        frames = list(seq)
    if len(frames) == 1 and (args.frame is not None or not seq.is_sequence):
        if out.suffix.lower() not in (".png", ".exr"):
            raise UserError(f"expected an output file ending in .png or .exr, got {args.out!r}", path="--out")
        _write(out, frames[0].image, args.bit_depth)
        sys.stdout.write(f"{frames[0].id_suffix}: {out}\n")
        return 0
    if out.suffix.lower() in (".png", ".exr"):
        raise UserError(f"{seq.name} has {len(seq)} frames: give --frame K for one, or a folder as --out "
                        f"for all of them, got {args.out!r}", path="--out")
    for frame in frames:
        _write(out / f"{frame.id_suffix}.png", frame.image, args.bit_depth)
    sys.stdout.write(f"{seq.name}: {len(frames)} frames in {out}/\n")
    return 0


def _describe(args) -> int:
    seq = _load(args)
    frames = [seq[_frame_key(args.frame)]] if args.frame is not None else list(seq)
    width = max(len(f.id_suffix) for f in frames)
    lines = []
    for frame in frames:
        d = describe(frame.image)
        if args.json:
            values = {k: (None if not math.isfinite(v) else v) for k, v in d.as_dict().items()}
            lines.append(json.dumps({"frame": frame.id_suffix, "index": frame.index, **values}, sort_keys=True))
        else:
            mean, std, dark, below = (format_number(v, 3, fixed=True)
                                      for v in (d.mean, d.std, d.dark_fraction, d.dark_threshold))
            acf, acf_x, acf_y = (format_number(v, 2, fixed=True)
                                 for v in (d.acf_width_px, d.acf_width_x_px, d.acf_width_y_px))
            lines.append(f"{frame.id_suffix:<{width}}  mean {mean}  std {std}  dark {dark} (< {below})  "
                         f"acf width {acf} px (x {acf_x}, y {acf_y})")
    sys.stdout.write("\n".join(lines) + "\n")
    return 0


def _list(args) -> int:
    resolution = parse_resolution(args.resolution)
    names = list_patterns(args.patterns_dir, group=args.group)
    if not names:
        sys.stdout.write("no patterns\n")
        return 0
    width = max(len(n) for n in names)
    lines = []
    for name in names:
        seq = load_pattern(name, resolution, args.patterns_dir)
        frames = f"{len(seq)} frames" if seq.is_sequence else "1 frame"
        w, h = seq.resolution
        lines.append(f"{name:<{width}}  {seq.generator:<14}  {frames:>9}  {w}x{h}  {seq.description}")
    sys.stdout.write("\n".join(lines) + "\n")
    return 0


ACTIONS = {"render": _render, "describe": _describe, "list": _list}


def run(args) -> int:
    """Execute ``plasterbench patterns ACTION``; returns the exit status (0)."""
    action = getattr(args, "patterns_command", None)
    if action is None:
        raise UserError("patterns: give an action: list, render NAME --out F.png, or describe NAME")
    return ACTIONS[action](args)

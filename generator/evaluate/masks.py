"""Masks of the reference view (no renderer): name → (build, complement, rule) in ``MASKS``.

The evaluator scores with the masks the dataset ships — truth ``noshadow.png``,
``uniformity.png`` and ``discontinuity.png`` of the reference camera, read through the typed
manifest — and computes one only where the dataset has none for what is asked (another image,
other parameters, an older dataset), with the single definition the dataset was made with
(generator.truth.masks).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from generator.errors import UserError
from generator.evaluate.reference import Reference
from generator.evaluate.settings import Settings
from generator.truth.masks import (
    DISCONTINUITY_THRESHOLD,
    DISCONTINUITY_WIDTH,
    discontinuity_mask,
    grey8,
    textureless,
)
from generator.truth.uniformity import UNIFORM_THRESHOLD, UNIFORM_WINDOW

# build(reference, settings) → ((H, W) bool, or None when unavailable; the rule, or why not)
MaskBuild = Callable[[Reference, Settings], tuple[np.ndarray | None, str]]


@dataclass(frozen=True)
class MaskSpec:
    """A mask of the reference view, its complement's name and its rule in one line."""

    build: MaskBuild
    complement: str | None
    rule: str


def _mask_noshadow(ref: Reference, s: Settings):
    if "noshadow" not in ref.layers():
        return None, "the dataset has no noshadow layer (no point light or projector)"
    return ref.truth("noshadow") > 0, "truth noshadow.png: lit by every point light and projector"


def _mask_uniform(ref: Reference, s: Settings):
    shot = ref.image_shot(s.shot)
    if shot is None:
        return None, f"camera {ref.camera_id} has no image"
    if s.uniform_window < 1:
        raise UserError(f"must be >= 1, got {s.uniform_window}", path="--uniform-window")
    rule = (f"mean squared horizontal gradient over {s.uniform_window}×{s.uniform_window} px "
            f"< {s.uniform_threshold:g} (8-bit grey levels²)")
    # the dataset's layer is made from the camera's first shot under the projector, with the
    # default window and threshold (generator.truth.uniformity)
    shipped = ("uniformity" in ref.layers() and shot.projector is not None and ref.image_shot(None).id == shot.id
               and (s.uniform_window, s.uniform_threshold) == (UNIFORM_WINDOW, UNIFORM_THRESHOLD))
    if shipped:
        return ref.truth("uniformity") > 0, f"truth uniformity.png (image {shot.id}): {rule}"
    grey = grey8(ref.ds.image(shot.id, "png"))
    if grey.shape != (ref.camera.height, ref.camera.width):
        return None, f"image {shot.id} is {grey.shape[1]}×{grey.shape[0]}, not the camera's size"
    return textureless(grey, s.uniform_window, s.uniform_threshold), f"image {shot.id}: {rule}"


def _mask_discontinuity(ref: Reference, s: Settings):
    gap, width = s.discontinuity_gap, s.discontinuity_width
    if width < 0:
        raise UserError(f"must be >= 0 pixels, got {width}", path="--discontinuity-width")
    if not gap > 0:
        raise UserError(f"must be > 0, got {gap}", path="--discontinuity-gap")
    rule = (f"4-neighbours whose relative depth step > {gap:g} the slope on neither side explains, or a "
            f"surface next to none, dilated to {2 * width + 1}×{2 * width + 1} px")
    if "discontinuity" in ref.layers() and (gap, width) == (DISCONTINUITY_THRESHOLD, DISCONTINUITY_WIDTH):
        return ref.truth("discontinuity") > 0, f"truth discontinuity.png: {rule}"
    return discontinuity_mask(ref.depth(), gap, width), f"truth depth: {rule}"


MASKS: dict[str, MaskSpec] = {
    "noshadow": MaskSpec(_mask_noshadow, "shadow", "lit by every point light and projector (truth noshadow.png)"),
    "uniform": MaskSpec(_mask_uniform, "textured", "low texture contrast in the camera's image"),
    "discontinuity": MaskSpec(_mask_discontinuity, "continuous", "near a depth discontinuity of the truth"),
}


def reference_masks(ref: Reference, s: Settings) -> tuple[dict[str, np.ndarray], dict[str, str], dict[str, str]]:
    """Masks within the pixels that have ground truth: ``all``, ``object:<id>`` per object that
    is seen, then each MASKS entry and its complement.

    Returns (masks: name → (H, W) bool, rules: name → rule, unavailable: name → why not).
    """
    possible = np.isfinite(ref.depth())
    masks = {"all": possible}
    rules = {"all": "every pixel with ground truth (the m possible pixels)"}
    unavailable: dict[str, str] = {}
    if "objects" in ref.layers():
        objects = ref.truth("objects")
        for i, oid in enumerate(ref.object_ids):
            m = possible & (objects == i + 1)
            if m.any():
                masks[f"object:{oid}"] = m
                rules[f"object:{oid}"] = f"pixels of object {oid} (truth objects.png = {i + 1})"
    for name, spec in MASKS.items():
        mask, why = spec.build(ref, s)
        if mask is None:
            unavailable[name] = why
            continue
        masks[name] = possible & mask
        rules[name] = why
        if spec.complement:
            masks[spec.complement] = possible & ~mask
            rules[spec.complement] = f"the complement of {name}"
    return masks, rules, unavailable

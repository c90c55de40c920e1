"""The rules every family of figures shares (no renderer): the tolerance g, the 3D threshold,
the scale length L, robust norms with a unit, and seeded subsets (docs/metrics.md)."""

from __future__ import annotations

import math

import numpy as np

from generator.errors import UserError
from generator.evaluate import metrics as em
from generator.evaluate.reference import Reference
from generator.evaluate.settings import Settings


def subsample(n: int, limit: int, seed: int) -> np.ndarray:
    """Sorted indices of at most ``limit`` of ``n`` items: all, or a seeded random subset."""
    if n <= limit:
        return np.arange(n)
    return np.sort(np.random.default_rng(seed).choice(n, size=limit, replace=False))


def tolerance(ref: Reference, s: Settings) -> tuple[float, str]:
    """(g of the reference view in metres, its rule): given, or relative × median truth depth."""
    if s.tolerance is not None:
        if not s.tolerance > 0:
            raise UserError(f"must be > 0 metres, got {s.tolerance}", path="--tolerance")
        return float(s.tolerance), "given"
    if not s.tolerance_relative > 0:
        raise UserError(f"must be > 0, got {s.tolerance_relative}", path="--tolerance-relative")
    return s.tolerance_relative * ref.median_depth, (
        f"{s.tolerance_relative:g} × median truth depth {ref.median_depth:.4g} m of camera {ref.camera_id}")


def threshold(s: Settings, g: float) -> tuple[float, str]:
    """(the 3D distance threshold in metres, its rule): given, or g · δ."""
    if s.threshold is not None:
        if not s.threshold > 0:
            raise UserError(f"must be > 0 metres, got {s.threshold}", path="--threshold")
        return float(s.threshold), "given"
    return g * s.delta, "g · delta of the reference view"


def scale_length(ref: Reference, s: Settings) -> dict:
    """{"value": L in metres, "rule"}: given, or the image diagonal in the plane at the median
    truth depth, Z·sqrt((W/fx)² + (H/fy)²)."""
    if s.scale_length is not None:
        if not s.scale_length > 0:
            raise UserError(f"must be > 0 metres, got {s.scale_length}", path="--scale-length")
        return {"value": float(s.scale_length), "rule": "given"}
    cam = ref.camera
    z = ref.median_depth
    L = z * math.hypot(cam.width / cam.K[0, 0], cam.height / cam.K[1, 1])
    return {"value": L, "rule": f"image diagonal of camera {cam.id} in the plane at its median truth depth "
                                f"{z:.4g} m: Z·sqrt((W/fx)² + (H/fy)²)"}


def robust(errors: np.ndarray, unit: str, scale_length: float | None) -> dict:
    """Robust norms of ``errors`` (in ``unit``); accuracy 1:N against L only for metres."""
    out = em.robust_norms(errors, scale_length if unit == "m" else None)
    out["unit"] = unit
    out.pop("scale_length", None)
    return out

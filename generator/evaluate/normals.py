"""Normal maps of the reference camera (no renderer): angular errors per mask against the truth
normals, the reference-view figures with g in degrees, and the pictures."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from generator.errors import UserError
from generator.evaluate import metrics as em
from generator.evaluate.depth import read_reconstruction_map
from generator.evaluate.figures import robust
from generator.evaluate.masks import reference_masks
from generator.evaluate.reference import Reference
from generator.evaluate.results import Evaluation
from generator.evaluate.settings import Reconstruction, Settings

# DiLiGenT's axes (x right, y up, z toward the viewer) → ours (x right, y down, z forward)
_DILIGENT_TO_OPENCV = np.array([1.0, -1.0, -1.0])


def _read_normals(ref: Reference, recon: Reconstruction) -> np.ndarray:
    """(H, W, 3) float64 normals in our axes, any length; NaN where none (zero vectors too)."""
    normals = read_reconstruction_map(recon, "vector")
    ref.check_size(Path(recon.path), normals)
    if recon.convention == "diligent":
        normals = normals * _DILIGENT_TO_OPENCV
    norm = np.linalg.norm(normals, axis=-1)
    return np.where((norm > 0)[..., None], normals, np.nan)


def evaluate_normals(ref: Reference, recon: Reconstruction, s: Settings) -> Evaluation:
    """A normal map in the reference camera's pixels, camera or world frame."""
    normals = _read_normals(ref, recon)
    truth = ref.truth("normal_camera" if recon.frame == "camera" else "normal_world").astype(np.float64)
    angle = em.angular_error_deg(normals, truth)
    possible = np.isfinite(truth).all(axis=-1)
    masks, rules, unavailable = reference_masks(ref, s)
    g = s.angle_tolerance_deg
    if not g > 0:
        raise UserError(f"must be > 0 degrees, got {g}", path="--angle-tolerance")
    zero = np.where(possible, 0.0, np.nan)
    rv = {"unit": "deg", "g": g, "g_rule": "given (--angle-tolerance)", "delta": s.delta, "masks": {},
          "rules": rules, "unavailable": unavailable}
    nm = {"frame": recon.frame, "convention": recon.convention, "masks": {}}
    for name, mask in masks.items():
        mask = mask & possible
        rv["masks"][name] = em.accuracy_completeness(angle, zero, mask, g, s.delta)
        nm["masks"][name] = em.normal_metrics(angle, mask)
    est = np.isfinite(angle)
    figures = {"normals": nm, "reference_view": rv,
               "robust_norms": {"angle": robust(angle[est & possible], "deg", None)}}
    pictures = {
        "difference": dict(values=angle, possible=possible, estimated=est, limit=2 * g, unit="deg", signed=False,
                           title="angular error"),
        "histogram": dict(values=angle[est & possible], lo=0.0, hi=3 * g, unit="deg", title="angular error"),
    }
    return Evaluation({"input": {"shape": list(normals.shape)}, "figures": figures}, pictures)

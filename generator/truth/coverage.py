"""How many cameras of a network see each surface point, from their ray-cast truth (numpy only)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from generator.cameras import networks
from generator.cameras.camera import PinholeCamera
from generator.truth.layers import read_depth, read_vectors
from generator.truth.visibility import seen_by


def _sample_points(root: Path, cams: list[PinholeCamera], truth: dict[str, dict[str, str]],
                   points_per_camera: int, rng: np.random.Generator) -> np.ndarray:
    """(N, 3) float64 world points, metres: up to ``points_per_camera`` surface positions of each camera."""
    samples = []
    for c in cams:
        P = read_vectors(root / truth[c.id]["position"]).reshape(-1, 3)
        P = P[np.isfinite(P).all(axis=1)]
        if len(P):
            samples.append(P[rng.choice(len(P), min(points_per_camera, len(P)), replace=False)])
    return np.concatenate(samples) if samples else np.zeros((0, 3))


def coverage(root: Path, cams: list[PinholeCamera], truth: dict[str, dict[str, str]],
             points_per_camera: int = 4000, tolerance: float = 1e-3) -> dict:
    """How many of ``cams`` see each surface point: points sampled from every camera's ground-
    truth positions; a camera sees a point when it projects inside its image and its own truth
    depth at that pixel (nearest) equals the point's depth within ``tolerance`` (relative).

    ``truth``: camera id → layer name → path relative to ``root`` (depth and position written).
    Returns the JSON report: point count, share seen by ≥ 3 cameras, histogram of counts, rule.
    """
    rng = np.random.default_rng(0)
    depth = {c.id: read_depth(root / truth[c.id]["depth"]) for c in cams}
    X = _sample_points(root, cams, truth, points_per_camera, rng)
    counts = np.zeros(len(X), dtype=int)
    for c in cams:
        counts += seen_by(c, X, depth[c.id], tolerance=tolerance, sampling="nearest", test="same_surface")
    return {"points": int(len(X)), "share_seen_by_3": networks.coverage(counts, 3),
            "histogram": {str(k): int((counts == k).sum()) for k in range(int(counts.max(initial=0)) + 1)},
            "rule": f"points sampled from each camera's truth positions ({points_per_camera} per camera, seed 0); "
                    f"seen: inside the image and the camera's own truth depth there within {tolerance} relative"}

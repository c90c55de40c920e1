"""Rotations and vectors in 3-D (numpy only): the one look-at and the one axis-angle rotation.

A base module, importable from every stage: the scene model's poses (``scene.config.Pose``)
and the camera networks (``cameras.acquisition``, ``cameras.networks``) build their rotations
here, so a camera placed by a scene and one placed by a planner agree bit for bit.

Frames follow docs/conventions.md: world right-handed, z up, metres; camera frame x right,
y down, z forward; ``R`` rotates world into camera.
"""

from __future__ import annotations

import math

import numpy as np

from generator.errors import UserError

#: The default image-up reference of a look-at: world z.
WORLD_UP: tuple[float, float, float] = (0.0, 0.0, 1.0)


def unit_vector(v, what: str = "vector") -> np.ndarray:
    """(3,) float64 ``v / |v|``; UserError naming ``what`` for a zero or non-finite vector."""
    v = np.asarray(v, dtype=float).reshape(3)
    n = float(np.linalg.norm(v))
    if not np.isfinite(n) or n == 0.0:
        raise UserError(f"{what} must be a non-zero finite 3-vector, got {v.tolist()}")
    return v / n


def row_norms(x: np.ndarray) -> np.ndarray:
    """(N,) Euclidean norms of the rows of an (N, 3) array: the bits of
    ``np.linalg.norm(x, axis=1)`` (its squares summed left to right, (x² + y²) + z²), column by
    column instead of row by row, 4–6× faster on a 65,536-row chunk (tests/test_truth.py checks
    the equality)."""
    sq = x * x
    return np.sqrt(sq[:, 0] + sq[:, 1] + sq[:, 2])


def row_dots(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N,) dot products of the rows of two (N, 3) arrays: the bits of ``np.sum(a * b, axis=1)``,
    column by column (as :func:`row_norms`)."""
    p = a * b
    return p[:, 0] + p[:, 1] + p[:, 2]


def reject(v: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """(3,) the component of ``v`` perpendicular to the unit ``direction``."""
    return v - float(np.dot(v, direction)) * direction


def angle_deg(u: np.ndarray, v: np.ndarray) -> float:
    """Angle between two 3-vectors in degrees (atan2 form: accurate near 0° and 180°)."""
    return math.degrees(math.atan2(float(np.linalg.norm(np.cross(u, v))), float(np.dot(u, v))))


def axis_angle_rotation(axis, angle_rad: float) -> np.ndarray:
    """(3, 3) float64 rotation by ``angle_rad`` about ``axis`` (right-hand rule), Rodrigues' formula.

    ``R = I + sin θ·[k]× + (1 − cos θ)·[k]×²`` with ``k = axis/|axis|`` (any non-zero length;
    UserError for a zero axis).
    """
    k = unit_vector(axis, "rotation axis")
    Kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle_rad) * Kx + (1.0 - math.cos(angle_rad)) * Kx @ Kx


def look_at(C, target, up=WORLD_UP) -> np.ndarray:
    """World→camera rotation of a camera at ``C`` looking at ``target``.

    Parameters
    ----------
    C, target : (3,) float, metres, world frame
    up : (3,) float, world frame (any non-zero length)
        Image "up" (camera −y) is the component of ``up`` perpendicular to the view.

    Returns
    -------
    R : (3, 3) float64
        Rows: camera x (right) = z × up normalised, y (down) = z × x, z (forward) = the unit
        view direction, in world coordinates.

    Raises UserError when ``target`` equals ``C`` or the view is parallel to ``up``
    (|z × up| < 1e-12).
    """
    z = unit_vector(np.subtract(target, C), "viewing direction (target - centre)")
    x = np.cross(z, np.asarray(up, dtype=float))
    if np.linalg.norm(x) < 1e-12:
        raise UserError(f"the viewing direction {z.tolist()} is parallel to up {list(up)}; give another up")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return np.stack([x, y, z])

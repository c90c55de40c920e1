"""Placing meshes: the local→world matrix T·R·S (Euler angles in degrees) and transformed copies."""

from __future__ import annotations

import math
from typing import Union

import numpy as np
import trimesh

from generator.scene.shapes.arguments import ArrayLike, require_vector3


def _rotation_xyz_degrees(rotation: np.ndarray) -> np.ndarray:
    """R = Rz(rz)·Ry(ry)·Rx(rx) for Euler angles in degrees (extrinsic x, y, z).

    Returns
    -------
    numpy.ndarray, shape (3, 3)
    """
    rx, ry, rz = np.deg2rad(rotation)
    cx, sx = math.cos(rx), math.sin(rx)
    cy, sy = math.cos(ry), math.sin(ry)
    cz, sz = math.cos(rz), math.sin(rz)
    r_x = np.array([[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]])
    r_y = np.array([[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]])
    r_z = np.array([[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]])
    return r_z @ r_y @ r_x


def _snap_unit(values: np.ndarray) -> np.ndarray:
    """Snap entries within 1e-15 of 0 or ±1 to those values.

    cos(90°) evaluates to 6e-17 rather than 0; snapping makes quarter-turn
    rotations exact so axis-aligned placements stay axis-aligned bit for bit.
    """
    out = values.copy()
    for target in (0.0, 1.0, -1.0):
        out[np.abs(out - target) < 1e-15] = target
    return out


def transform_matrix(position: ArrayLike = (0.0, 0.0, 0.0),
                     rotation: ArrayLike = (0.0, 0.0, 0.0),
                     scale: Union[float, ArrayLike] = 1.0) -> np.ndarray:
    """Homogeneous local→world matrix ``T·R·S``.

    ``X_world = T·R·S·X_local``: scale first, then rotate, then translate.

    Parameters
    ----------
    position : array_like of float, shape (3,), optional
        Translation in metres, world frame.
    rotation : array_like of float, shape (3,), optional
        Euler angles (rx, ry, rz) in degrees, extrinsic about the fixed world
        x, then y, then z axes: ``R = Rz(rz)·Ry(ry)·Rx(rx)``.
    scale : float or array_like of float, shape (3,), optional
        Uniform factor or per-axis factors along the local axes; non-zero
        (negative values mirror).

    Returns
    -------
    numpy.ndarray of float64, shape (4, 4)
        Last row is (0, 0, 0, 1).
    """
    position = require_vector3("position", position)
    rotation = require_vector3("rotation", rotation)
    scale_arr = np.asarray(scale, dtype=np.float64) \
        if not isinstance(scale, bool) else np.asarray(np.nan)
    if scale_arr.shape == ():
        scale_arr = np.full(3, float(scale_arr))
    if scale_arr.shape != (3,) or not np.all(np.isfinite(scale_arr)):
        raise ValueError(
            f"scale must be a finite number or 3 finite numbers, got {scale!r}")
    if np.any(scale_arr == 0.0):
        raise ValueError(f"scale must be non-zero on every axis, got {scale!r}")
    matrix = np.eye(4, dtype=np.float64)
    matrix[:3, :3] = _snap_unit(_rotation_xyz_degrees(rotation)) \
        @ np.diag(scale_arr)
    matrix[:3, 3] = position
    return matrix


def transformed(mesh: trimesh.Trimesh, matrix: ArrayLike) -> trimesh.Trimesh:
    """Return a transformed copy of ``mesh``; the input is left untouched.

    A mirroring matrix (negative determinant) would turn outward normals
    inward; the copy's triangle winding is reversed in that case so normals
    stay outward and the signed volume stays positive.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Mesh in its source frame.
    matrix : array_like of float, shape (4, 4)
        Affine homogeneous transform (last row (0, 0, 0, 1)), non-singular.

    Returns
    -------
    trimesh.Trimesh
        New mesh with vertices ``matrix · v``, metres in the target frame.
    """
    if not isinstance(mesh, trimesh.Trimesh):
        raise ValueError(
            f"mesh must be a trimesh.Trimesh, got {type(mesh).__name__}")
    try:
        matrix = np.asarray(matrix, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(
            f"matrix must be a 4x4 array of numbers, got {matrix!r}") from None
    if matrix.shape != (4, 4) or not np.all(np.isfinite(matrix)):
        raise ValueError(
            f"matrix must be a finite 4x4 array, got shape {matrix.shape}")
    if not np.allclose(matrix[3], (0.0, 0.0, 0.0, 1.0), rtol=0.0, atol=1e-12):
        raise ValueError(
            f"matrix must be affine with last row (0, 0, 0, 1), got "
            f"{matrix[3].tolist()}")
    det = float(np.linalg.det(matrix[:3, :3]))
    if det == 0.0 or not math.isfinite(det):
        raise ValueError(f"matrix must be non-singular, got determinant {det!r}")
    out = mesh.copy()
    original_faces = np.array(out.faces, copy=True)
    out.apply_transform(matrix)
    # recent trimesh flips the winding itself for mirroring matrices; older
    # releases did not, so flip only if it has not already happened
    if det < 0.0 and len(original_faces) and np.array_equal(
            np.asarray(out.faces), original_faces):
        out.faces = np.ascontiguousarray(np.fliplr(original_faces))
    return out

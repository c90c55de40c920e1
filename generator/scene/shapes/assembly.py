"""Mesh assembly shared by the builders: quads to triangles, the unprocessed Trimesh, polygon rings."""

from __future__ import annotations

import numpy as np
import trimesh


def quads_to_triangles(a, b, c, d) -> np.ndarray:
    """Split quads (a, b, c, d), given counter-clockwise seen from outside,
    into triangles (a, b, c) and (a, c, d).

    Parameters
    ----------
    a, b, c, d : array_like of int, shape (N,)
        Vertex indices of the quad corners in outward counter-clockwise order.

    Returns
    -------
    numpy.ndarray of int64, shape (2N, 3)
        Triangle vertex indices, same winding as the quads.
    """
    a, b, c, d = (np.asarray(v, dtype=np.int64).ravel() for v in (a, b, c, d))
    return np.concatenate(
        [np.stack([a, b, c], axis=1), np.stack([a, c, d], axis=1)], axis=0)


def make_mesh(vertices: np.ndarray, faces: np.ndarray) -> trimesh.Trimesh:
    """Wrap hand-built arrays into a Trimesh without trimesh's processing.

    ``process=False`` keeps the vertex order and exact coordinates we chose
    (tests and evaluators index into them).  The builders never create
    duplicate vertices, so no merging is needed for watertightness.

    Parameters
    ----------
    vertices : numpy.ndarray, shape (V, 3)
        Vertex positions in metres, local frame.
    faces : numpy.ndarray, shape (F, 3)
        Triangle vertex indices, outward counter-clockwise winding.

    Returns
    -------
    trimesh.Trimesh
    """
    return trimesh.Trimesh(
        vertices=np.ascontiguousarray(vertices, dtype=np.float64),
        faces=np.ascontiguousarray(faces, dtype=np.int64),
        process=False,
    )


def ring(radius: float, sections: int, z: float) -> np.ndarray:
    """Vertices of a regular polygon of ``sections`` corners in the plane z.

    Returns
    -------
    numpy.ndarray, shape (sections, 3)
        Corners counter-clockwise seen from +z, the first one at (radius, 0, z).
    """
    theta = 2.0 * np.pi * np.arange(sections) / sections
    return np.column_stack([
        radius * np.cos(theta),
        radius * np.sin(theta),
        np.full(sections, z, dtype=np.float64),
    ])

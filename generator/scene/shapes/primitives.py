"""Primitive solids in their local frame (right-handed, z up, metres): box, cylinder, cone, torus."""

from __future__ import annotations

import numpy as np
import trimesh

from generator.scene.shapes.arguments import ArrayLike, require_count, require_positive, require_vector3
from generator.scene.shapes.assembly import make_mesh, quads_to_triangles, ring


def box_mesh(size: ArrayLike) -> trimesh.Trimesh:
    """Axis-aligned box centred at the origin.

    Parameters
    ----------
    size : array_like of float, shape (3,)
        Edge lengths (sx, sy, sz) in metres along the local x, y, z axes;
        each must be > 0.

    Returns
    -------
    trimesh.Trimesh
        8 vertices, 12 triangles, spanning [-s/2, s/2] on each axis.
    """
    size = require_vector3("size", size)
    for axis, s in zip("xyz", size):
        require_positive(f"size[{axis}]", float(s))
    hx, hy, hz = 0.5 * size
    vertices = np.array([
        [-hx, -hy, -hz], [hx, -hy, -hz], [hx, hy, -hz], [-hx, hy, -hz],
        [-hx, -hy, hz], [hx, -hy, hz], [hx, hy, hz], [-hx, hy, hz],
    ], dtype=np.float64)
    # each row: outward counter-clockwise quad of one face
    quads = np.array([
        [0, 3, 2, 1],  # bottom, -z
        [4, 5, 6, 7],  # top, +z
        [0, 1, 5, 4],  # front, -y
        [2, 3, 7, 6],  # back, +y
        [0, 4, 7, 3],  # left, -x
        [1, 2, 6, 5],  # right, +x
    ])
    faces = quads_to_triangles(*quads.T)
    return make_mesh(vertices, faces)


def cylinder_mesh(radius: float, height: float,
                  sections: int = 128) -> trimesh.Trimesh:
    """Capped right circular cylinder along the local z axis.

    The side is the inscribed regular ``sections``-gon prism, so the mesh
    volume is ``(sections/2)·r²·sin(2π/sections)·h``; its relative deficit to
    ``π·r²·h`` is ``1 − sections·sin(2π/sections)/(2π)`` (≈ 4.0e-4 at 128).

    Parameters
    ----------
    radius : float
        Radius in metres, > 0.
    height : float
        Height in metres, > 0; the cylinder spans z in [-height/2, height/2].
    sections : int, optional
        Number of polygon corners around the axis, >= 3.

    Returns
    -------
    trimesh.Trimesh
        ``2·sections + 2`` vertices (two rings, then the bottom and top cap
        centres) and ``4·sections`` triangles.
    """
    radius = require_positive("radius", radius)
    height = require_positive("height", height)
    n = require_count("sections", sections, 3)
    k = np.arange(n)
    k1 = (k + 1) % n
    bottom, top = k, n + k
    bottom_next, top_next = k1, n + k1
    c_bottom, c_top = 2 * n, 2 * n + 1
    vertices = np.vstack([
        ring(radius, n, -0.5 * height),
        ring(radius, n, 0.5 * height),
        [[0.0, 0.0, -0.5 * height], [0.0, 0.0, 0.5 * height]],
    ])
    side = quads_to_triangles(bottom, bottom_next, top_next, top)
    cap_top = np.column_stack([np.full(n, c_top), top, top_next])
    cap_bottom = np.column_stack([np.full(n, c_bottom), bottom_next, bottom])
    return make_mesh(vertices, np.vstack([side, cap_top, cap_bottom]))


def cone_mesh(radius: float, height: float,
              sections: int = 128) -> trimesh.Trimesh:
    """Right circular cone with its base disc at z = 0 and apex on +z.

    The base is the inscribed regular ``sections``-gon, so the mesh volume is
    ``(1/3)·(sections/2)·r²·sin(2π/sections)·h`` (relative deficit to
    ``π·r²·h/3`` as for :func:`cylinder_mesh`).

    Parameters
    ----------
    radius : float
        Base radius in metres, > 0; base centred at the origin.
    height : float
        Apex height in metres, > 0; apex at (0, 0, height).
    sections : int, optional
        Number of base polygon corners, >= 3.

    Returns
    -------
    trimesh.Trimesh
        ``sections + 2`` vertices (base ring, base centre, apex) and
        ``2·sections`` triangles.
    """
    radius = require_positive("radius", radius)
    height = require_positive("height", height)
    n = require_count("sections", sections, 3)
    k = np.arange(n)
    k1 = (k + 1) % n
    centre, apex = n, n + 1
    vertices = np.vstack([
        ring(radius, n, 0.0),
        [[0.0, 0.0, 0.0], [0.0, 0.0, height]],
    ])
    side = np.column_stack([k, k1, np.full(n, apex)])
    base = np.column_stack([np.full(n, centre), k1, k])
    return make_mesh(vertices, np.vstack([side, base]))


def torus_mesh(major_radius: float, minor_radius: float,
               major_sections: int = 128,
               minor_sections: int = 64) -> trimesh.Trimesh:
    """Ring torus centred at the origin, lying in the xy-plane (axis z).

    Vertices lie exactly on the torus
    ``((R + r·cos v)·cos u, (R + r·cos v)·sin u, r·sin v)``.  The volume
    falls short of ``2π²·R·r²`` by about ``(2π/m)²/6 + (2π/n)²/6``
    (n = major, m = minor sections; ≈ 2.0e-3 at the defaults).

    Parameters
    ----------
    major_radius : float
        Distance R from the z axis to the tube centre line, metres, > 0.
    minor_radius : float
        Tube radius r in metres, 0 < r < R (r >= R would self-intersect).
    major_sections : int, optional
        Number of segments around the z axis, >= 3.
    minor_sections : int, optional
        Number of segments around the tube, >= 3.

    Returns
    -------
    trimesh.Trimesh
        ``major_sections·minor_sections`` vertices and twice as many
        triangles.
    """
    major = require_positive("major_radius", major_radius)
    minor = require_positive("minor_radius", minor_radius)
    if minor >= major:
        raise ValueError(
            "minor_radius must be < major_radius "
            f"(got minor_radius={minor!r}, major_radius={major!r})")
    n = require_count("major_sections", major_sections, 3)
    m = require_count("minor_sections", minor_sections, 3)
    u = 2.0 * np.pi * np.arange(n) / n
    v = 2.0 * np.pi * np.arange(m) / m
    uu, vv = np.meshgrid(u, v, indexing="ij")  # shape (n, m)
    rho = major + minor * np.cos(vv)
    vertices = np.column_stack([
        (rho * np.cos(uu)).ravel(),
        (rho * np.sin(uu)).ravel(),
        (minor * np.sin(vv)).ravel(),
    ])
    i, j = np.meshgrid(np.arange(n), np.arange(m), indexing="ij")
    i1, j1 = (i + 1) % n, (j + 1) % m
    # d/du x d/dv points away from the tube centre line, so (u, v) order
    # gives outward counter-clockwise quads
    faces = quads_to_triangles(i * m + j, i1 * m + j, i1 * m + j1, i * m + j1)
    return make_mesh(vertices, faces)

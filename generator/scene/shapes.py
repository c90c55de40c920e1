"""Closed triangle meshes for the synthetic photogrammetry benchmark.

Every builder returns a :class:`trimesh.Trimesh` in the object's *local*
frame: right-handed, z up, metres.  Meshes are watertight, consistently
wound with outward normals (positive signed volume), have float64
vertices, integer faces and no degenerate triangles.  The meshes are built
by hand rather than with ``trimesh.creation`` so that vertex placement
(knots, extrema, rings) is exactly known and stable across trimesh
versions; tests and evaluators rely on that.

Contents
--------
* Primitives: :func:`box_mesh`, :func:`cylinder_mesh`, :func:`cone_mesh`,
  :func:`torus_mesh`.
* The three test articles of "Texture-Based Photogrammetry Accuracy on
  Curved Surfaces" (3-D printed blocks, nominally 114 mm x 38 mm, height
  about 25-50 mm, top profile a function of x only):
  :func:`gentle_sine_mesh`, :func:`protruding_sine_mesh`,
  :func:`angular_planes_mesh`, with their exact analytic top heights
  :func:`gentle_sine_height`, :func:`protruding_sine_height`,
  :func:`angular_planes_height`.
* :func:`load_mesh_file` for OBJ / PLY / STL input.
* :func:`transform_matrix` and :func:`transformed` for placing meshes.
* Registries :data:`PRIMITIVES` and :data:`HEIGHT_FUNCTIONS`.
"""

from __future__ import annotations

import math
import numbers
import os
from typing import Callable, Dict, Sequence, Tuple, Union

import numpy as np
import trimesh

__all__ = [
    "box_mesh",
    "cylinder_mesh",
    "cone_mesh",
    "torus_mesh",
    "gentle_sine_mesh",
    "protruding_sine_mesh",
    "angular_planes_mesh",
    "gentle_sine_height",
    "protruding_sine_height",
    "angular_planes_height",
    "load_mesh_file",
    "transform_matrix",
    "transformed",
    "PRIMITIVES",
    "HEIGHT_FUNCTIONS",
    "DEFAULT_ANGULAR_PROFILE",
]

#: Default knots of the angular-planes article: (fraction of length, height
#: in metres).  One significant peak (50 mm at 45 % of the length) with
#: lower shoulders on either side, as in the paper's third article.
DEFAULT_ANGULAR_PROFILE: Tuple[Tuple[float, float], ...] = (
    (0.0, 0.030),
    (0.25, 0.038),
    (0.45, 0.050),
    (0.6, 0.034),
    (0.8, 0.040),
    (1.0, 0.030),
)

#: File suffixes accepted by :func:`load_mesh_file`.
SUPPORTED_MESH_SUFFIXES = (".obj", ".ply", ".stl")

ArrayLike = Union[float, Sequence[float], np.ndarray]


# ---------------------------------------------------------------------------
# argument validation
# ---------------------------------------------------------------------------


def _positive(name: str, value) -> float:
    """Return ``value`` as float, raising ``ValueError`` unless finite and > 0."""
    # bool is an int subclass; True as a size is always a caller mistake
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a real number > 0, got {value!r}")
    value = float(value)
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f"{name} must be > 0, got {value!r}")
    return value


def _non_negative(name: str, value) -> float:
    """Return ``value`` as float, raising ``ValueError`` unless finite and >= 0."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a real number >= 0, got {value!r}")
    value = float(value)
    if not math.isfinite(value) or value < 0.0:
        raise ValueError(f"{name} must be >= 0, got {value!r}")
    return value


def _count(name: str, value, minimum: int) -> int:
    """Return ``value`` as int, raising ``ValueError`` unless integral and >= minimum."""
    # accept integral floats such as 128.0 (YAML/JSON configs); reject bool,
    # fractional and non-finite values
    integral = isinstance(value, numbers.Integral) or (
        isinstance(value, numbers.Real) and math.isfinite(float(value))
        and float(value).is_integer())
    if isinstance(value, bool) or not integral:
        raise ValueError(
            f"{name} must be an integer >= {minimum}, got {value!r}")
    if int(value) < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value!r}")
    return int(value)


def _vector3(name: str, value) -> np.ndarray:
    """Return ``value`` as a finite float64 array of shape (3,)."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(
            f"{name} must be 3 finite numbers, got {value!r}") from None
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be 3 finite numbers, got {value!r}")
    return arr


# ---------------------------------------------------------------------------
# mesh assembly helpers
# ---------------------------------------------------------------------------


def _quads_to_triangles(a, b, c, d) -> np.ndarray:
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


def _make_mesh(vertices: np.ndarray, faces: np.ndarray) -> trimesh.Trimesh:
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


def _ring(radius: float, sections: int, z: float) -> np.ndarray:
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


# ---------------------------------------------------------------------------
# primitives
# ---------------------------------------------------------------------------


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
    size = _vector3("size", size)
    for axis, s in zip("xyz", size):
        _positive(f"size[{axis}]", float(s))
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
    faces = _quads_to_triangles(*quads.T)
    return _make_mesh(vertices, faces)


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
    radius = _positive("radius", radius)
    height = _positive("height", height)
    n = _count("sections", sections, 3)
    k = np.arange(n)
    k1 = (k + 1) % n
    bottom, top = k, n + k
    bottom_next, top_next = k1, n + k1
    c_bottom, c_top = 2 * n, 2 * n + 1
    vertices = np.vstack([
        _ring(radius, n, -0.5 * height),
        _ring(radius, n, 0.5 * height),
        [[0.0, 0.0, -0.5 * height], [0.0, 0.0, 0.5 * height]],
    ])
    side = _quads_to_triangles(bottom, bottom_next, top_next, top)
    cap_top = np.column_stack([np.full(n, c_top), top, top_next])
    cap_bottom = np.column_stack([np.full(n, c_bottom), bottom_next, bottom])
    return _make_mesh(vertices, np.vstack([side, cap_top, cap_bottom]))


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
    radius = _positive("radius", radius)
    height = _positive("height", height)
    n = _count("sections", sections, 3)
    k = np.arange(n)
    k1 = (k + 1) % n
    centre, apex = n, n + 1
    vertices = np.vstack([
        _ring(radius, n, 0.0),
        [[0.0, 0.0, 0.0], [0.0, 0.0, height]],
    ])
    side = np.column_stack([k, k1, np.full(n, apex)])
    base = np.column_stack([np.full(n, centre), k1, k])
    return _make_mesh(vertices, np.vstack([side, base]))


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
    major = _positive("major_radius", major_radius)
    minor = _positive("minor_radius", minor_radius)
    if minor >= major:
        raise ValueError(
            "minor_radius must be < major_radius "
            f"(got minor_radius={minor!r}, major_radius={major!r})")
    n = _count("major_sections", major_sections, 3)
    m = _count("minor_sections", minor_sections, 3)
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
    faces = _quads_to_triangles(i * m + j, i1 * m + j, i1 * m + j1, i * m + j1)
    return _make_mesh(vertices, faces)


# ---------------------------------------------------------------------------
# test articles (height-field blocks)
# ---------------------------------------------------------------------------


def _heightfield_block(xs: np.ndarray, top: np.ndarray, width: float,
                       width_samples: int) -> trimesh.Trimesh:
    """Closed block whose top is z = top(x), extruded across the width.

    The solid is bounded by the top surface, a flat bottom at z = 0 and four
    vertical walls.  Vertex columns sit at ``xs``; each top quad has two
    corners at ``xs[i]`` and two at ``xs[i+1]`` with equal heights per
    column, so every top quad is exactly planar and the top surface is the
    piecewise-linear interpolant of ``(xs, top)`` in x.

    Parameters
    ----------
    xs : numpy.ndarray, shape (N,)
        Strictly increasing x positions of the vertex columns, metres, N >= 2.
    top : numpy.ndarray, shape (N,)
        Top heights at ``xs``, metres, all > 0.
    width : float
        Extent across y in metres; y spans [-width/2, width/2].
    width_samples : int
        Number of vertex rows across the width, >= 2.

    Returns
    -------
    trimesh.Trimesh
        Vertices ordered as the top grid (index ``i·M + j``) followed by the
        bottom grid (``N·M + i·M + j``), M = width_samples.
    """
    n, m = xs.size, width_samples
    ys = np.linspace(-0.5 * width, 0.5 * width, m)
    xx, yy = np.meshgrid(xs, ys, indexing="ij")  # shape (n, m)
    zz = np.broadcast_to(top[:, None], (n, m))
    top_v = np.column_stack([xx.ravel(), yy.ravel(), zz.ravel()])
    bottom_v = np.column_stack([xx.ravel(), yy.ravel(), np.zeros(n * m)])
    vertices = np.vstack([top_v, bottom_v])

    def t(i, j):
        return i * m + j

    def b(i, j):
        return n * m + i * m + j

    i, j = np.meshgrid(np.arange(n - 1), np.arange(m - 1), indexing="ij")
    i, j = i.ravel(), j.ravel()
    ii = np.arange(n - 1)
    jj = np.arange(m - 1)
    faces = np.vstack([
        # top: (+x, +y) corner order is counter-clockwise seen from +z
        _quads_to_triangles(t(i, j), t(i + 1, j), t(i + 1, j + 1), t(i, j + 1)),
        # bottom: reversed so normals point to -z
        _quads_to_triangles(b(i, j), b(i, j + 1), b(i + 1, j + 1), b(i + 1, j)),
        # front wall y = -W/2, outward -y
        _quads_to_triangles(b(ii, 0), b(ii + 1, 0), t(ii + 1, 0), t(ii, 0)),
        # back wall y = +W/2, outward +y
        _quads_to_triangles(b(ii + 1, m - 1), b(ii, m - 1), t(ii, m - 1),
                            t(ii + 1, m - 1)),
        # end wall x = +L/2, outward +x
        _quads_to_triangles(b(n - 1, jj), b(n - 1, jj + 1), t(n - 1, jj + 1),
                            t(n - 1, jj)),
        # end wall x = -L/2, outward -x
        _quads_to_triangles(b(0, jj + 1), b(0, jj), t(0, jj), t(0, jj + 1)),
    ])
    return _make_mesh(vertices, faces)


def _sample_with_extrema(length: float, samples: int,
                         extrema: np.ndarray) -> np.ndarray:
    """Uniform x samples over [-L/2, L/2] with the profile extrema inserted.

    Inserting the analytic extrema makes the mesh reach the true peaks and
    troughs (otherwise the chordal sampling would shave them).  Uniform
    samples closer than a quarter spacing to an extremum are dropped, and
    extrema within 1e-3 spacing of an end are dropped (the end column
    represents them to ~1e-11 m), so no sliver strips arise.

    Parameters
    ----------
    length : float
        Block length L in metres.
    samples : int
        Number of uniform samples including both ends, >= 2.
    extrema : numpy.ndarray, shape (K,)
        Candidate x positions of extrema, metres; those outside the open
        interval are ignored.

    Returns
    -------
    numpy.ndarray, shape (N,)
        Strictly increasing x positions, first -L/2 and last L/2 exactly.
    """
    half = 0.5 * length
    xs = np.linspace(-half, half, samples)
    dx = length / (samples - 1)
    ext = extrema[(extrema > -half + 1e-3 * dx) & (extrema < half - 1e-3 * dx)]
    if ext.size:
        dist = np.min(np.abs(xs[:, None] - ext[None, :]), axis=1)
        keep = dist >= 0.25 * dx
        keep[0] = keep[-1] = True
        xs = np.sort(np.concatenate([xs[keep], ext]))
        xs = xs[np.concatenate([[True], np.diff(xs) > 1e-9 * dx])]
    return xs


def _check_block(length, width, width_samples):
    """Validate the common block parameters; return (L, W, width_samples)."""
    return (_positive("length", length), _positive("width", width),
            _count("width_samples", width_samples, 2))


def _outside_to_nan(x: np.ndarray, z: np.ndarray, length: float) -> np.ndarray:
    """Set heights outside the footprint x in [-L/2, L/2] to NaN.

    There is no top surface beyond the block ends; NaN makes a comparison
    against points there fail loudly instead of silently extrapolating.
    """
    half = 0.5 * length
    return np.where((x >= -half) & (x <= half), z, np.nan)


def gentle_sine_height(x: ArrayLike, length: float = 0.114,
                       width: float = 0.038, base_height: float = 0.030,
                       amplitude: float = 0.010, periods: float = 1.0,
                       samples: int = 256,
                       width_samples: int = 8) -> np.ndarray:
    """Exact top height of the gentle-sine article.

    ``z(x) = base_height + (amplitude/2)·(1 − cos(2π·periods·(x + L/2)/L))``.

    Parameters
    ----------
    x : array_like of float
        x positions in metres, article local frame (footprint centred at the
        origin, x in [-L/2, L/2]).
    length, width, base_height, amplitude, periods, samples, width_samples
        As for :func:`gentle_sine_mesh`; ``width``, ``samples`` and
        ``width_samples`` are accepted (and ignored) so the same parameter
        dict can be passed to the mesh builder and to this function.

    Returns
    -------
    numpy.ndarray of float64, same shape as ``x``
        Height above the bottom face (z = 0) in metres; NaN where x lies
        outside [-L/2, L/2].
    """
    length = _positive("length", length)
    base_height = _positive("base_height", base_height)
    amplitude = _non_negative("amplitude", amplitude)
    periods = _positive("periods", periods)
    x = np.asarray(x, dtype=np.float64)
    phase = 2.0 * np.pi * periods * (x + 0.5 * length) / length
    z = base_height + 0.5 * amplitude * (1.0 - np.cos(phase))
    return _outside_to_nan(x, z, length)


def gentle_sine_mesh(length: float = 0.114, width: float = 0.038,
                     base_height: float = 0.030, amplitude: float = 0.010,
                     periods: float = 1.0, samples: int = 256,
                     width_samples: int = 8) -> trimesh.Trimesh:
    """Gentle-sine test article: a block with a low-curvature sinusoidal top.

    Top surface ``z(x)`` per :func:`gentle_sine_height`; with the defaults it
    rises from 30 mm at both ends to 40 mm in the middle (one full period).

    Parameters
    ----------
    length : float, optional
        Extent L along local x in metres, > 0; x in [-L/2, L/2].
    width : float, optional
        Extent W along local y in metres, > 0; y in [-W/2, W/2].
    base_height : float, optional
        Height of the sine troughs above the bottom face, metres, > 0.
    amplitude : float, optional
        Peak-to-peak amplitude of the top profile, metres, >= 0.
    periods : float, optional
        Number of sine periods over the length, > 0.
    samples : int, optional
        Number of uniformly spaced vertex columns along x (both ends
        included), >= 2; the analytic extrema are added as extra columns.
        Chordal error is about ``(amplitude/2)·(2π·periods/L)²·dx²/8``
        (≈ 0.4 µm at the defaults).
    width_samples : int, optional
        Number of vertex rows across the width, >= 2.

    Returns
    -------
    trimesh.Trimesh
        Closed block, bottom face at z = 0, every top vertex exactly on the
        analytic height.
    """
    length, width, width_samples = _check_block(length, width, width_samples)
    samples = _count("samples", samples, 2)
    params = dict(length=length,
                  base_height=_positive("base_height", base_height),
                  amplitude=_non_negative("amplitude", amplitude),
                  periods=_positive("periods", periods))
    # extrema where cos(phase) = ±1, i.e. every half period
    k = np.arange(0, math.floor(2.0 * params["periods"]) + 2)
    extrema = -0.5 * length + k * length / (2.0 * params["periods"])
    xs = _sample_with_extrema(length, samples, extrema)
    return _heightfield_block(xs, gentle_sine_height(xs, **params), width,
                              width_samples)


def _protruding_amplitude(period: float, amplitude) -> float:
    """Resolve the default amplitude (half the period, as in the paper)."""
    period = _positive("period", period)
    if amplitude is None:
        return 0.5 * period
    return _non_negative("amplitude", amplitude)


def protruding_sine_height(x: ArrayLike, length: float = 0.114,
                           width: float = 0.038, base_height: float = 0.025,
                           period: float = 0.050, amplitude=None,
                           samples: int = 512,
                           width_samples: int = 8) -> np.ndarray:
    """Exact top height of the protruding-sine article.

    ``z(x) = base_height + (amplitude/2)·(1 − cos(2π·(x + L/2)/period))``.

    Parameters
    ----------
    x : array_like of float
        x positions in metres, article local frame (x in [-L/2, L/2]).
    length, width, base_height, period, amplitude, samples, width_samples
        As for :func:`protruding_sine_mesh`; ``width``, ``samples`` and
        ``width_samples`` are accepted and ignored.

    Returns
    -------
    numpy.ndarray of float64, same shape as ``x``
        Height above the bottom face in metres; NaN outside [-L/2, L/2].
    """
    length = _positive("length", length)
    base_height = _positive("base_height", base_height)
    amplitude = _protruding_amplitude(period, amplitude)
    period = float(period)
    x = np.asarray(x, dtype=np.float64)
    phase = 2.0 * np.pi * (x + 0.5 * length) / period
    z = base_height + 0.5 * amplitude * (1.0 - np.cos(phase))
    return _outside_to_nan(x, z, length)


def protruding_sine_mesh(length: float = 0.114, width: float = 0.038,
                         base_height: float = 0.025, period: float = 0.050,
                         amplitude=None, samples: int = 512,
                         width_samples: int = 8) -> trimesh.Trimesh:
    """Protruding-sine test article: a block with a high-curvature sine top.

    Top surface per :func:`protruding_sine_height`.  The paper specifies a
    peak-to-peak amplitude of half the period, so by default the profile
    runs from 25 mm to 50 mm with a 50 mm period (2.28 periods over 114 mm).

    Parameters
    ----------
    length : float, optional
        Extent L along local x in metres, > 0; x in [-L/2, L/2].
    width : float, optional
        Extent W along local y in metres, > 0; y in [-W/2, W/2].
    base_height : float, optional
        Height of the troughs above the bottom face, metres, > 0.
    period : float, optional
        Spatial period of the sine along x, metres, > 0.
    amplitude : float or None, optional
        Peak-to-peak amplitude in metres, >= 0; None means ``period / 2``.
    samples : int, optional
        Number of uniformly spaced vertex columns along x (both ends
        included), >= 2; the analytic extrema are added as extra columns.
        Chordal error ≈ ``(amplitude/2)·(2π/period)²·dx²/8`` (≈ 1.2 µm at
        the defaults).
    width_samples : int, optional
        Number of vertex rows across the width, >= 2.

    Returns
    -------
    trimesh.Trimesh
        Closed block, bottom face at z = 0, every top vertex exactly on the
        analytic height.
    """
    length, width, width_samples = _check_block(length, width, width_samples)
    samples = _count("samples", samples, 2)
    amplitude = _protruding_amplitude(period, amplitude)
    period = float(period)
    params = dict(length=length,
                  base_height=_positive("base_height", base_height),
                  period=period, amplitude=amplitude)
    k = np.arange(0, math.floor(2.0 * length / period) + 2)
    extrema = -0.5 * length + 0.5 * period * k
    xs = _sample_with_extrema(length, samples, extrema)
    return _heightfield_block(xs, protruding_sine_height(xs, **params), width,
                              width_samples)


def _check_profile(profile) -> Tuple[np.ndarray, np.ndarray]:
    """Validate an angular-planes profile; return (fractions, heights).

    Raises
    ------
    ValueError
        Unless ``profile`` is at least two finite (fraction, height) pairs,
        fractions strictly increasing from exactly 0 to exactly 1 and every
        height > 0.
    """
    try:
        arr = np.asarray(profile, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(
            "profile must be a sequence of (fraction, height) pairs, "
            f"got {profile!r}") from None
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < 2:
        raise ValueError(
            "profile must be a sequence of at least 2 (fraction, height) "
            f"pairs, got array of shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"profile values must be finite, got {arr.tolist()}")
    fractions, heights = arr[:, 0], arr[:, 1]
    if fractions[0] != 0.0 or fractions[-1] != 1.0:
        raise ValueError(
            "profile fractions must start at 0 and end at 1, got "
            f"{fractions[0]!r} ... {fractions[-1]!r}")
    if np.any(np.diff(fractions) <= 0.0):
        raise ValueError(
            "profile fractions must be strictly increasing, got "
            f"{fractions.tolist()}")
    if np.any(heights <= 0.0):
        raise ValueError(
            f"profile heights must all be > 0, got {heights.tolist()}")
    return fractions, heights


def angular_planes_height(x: ArrayLike, length: float = 0.114,
                          width: float = 0.038,
                          profile=DEFAULT_ANGULAR_PROFILE,
                          width_samples: int = 2) -> np.ndarray:
    """Exact top height of the angular-planes article.

    Piecewise-linear interpolation of the profile knots, the knot at
    fraction ``f`` sitting at ``x = L·(f − 1/2)``.

    Parameters
    ----------
    x : array_like of float
        x positions in metres, article local frame (x in [-L/2, L/2]).
    length, width, profile, width_samples
        As for :func:`angular_planes_mesh`; ``width`` and ``width_samples``
        are accepted and ignored.

    Returns
    -------
    numpy.ndarray of float64, same shape as ``x``
        Height above the bottom face in metres; NaN outside [-L/2, L/2].
    """
    length = _positive("length", length)
    fractions, heights = _check_profile(profile)
    x = np.asarray(x, dtype=np.float64)
    z = np.interp(x, length * (fractions - 0.5), heights)
    return _outside_to_nan(x, z, length)


def angular_planes_mesh(length: float = 0.114, width: float = 0.038,
                        profile=DEFAULT_ANGULAR_PROFILE,
                        width_samples: int = 2) -> trimesh.Trimesh:
    """Angular-planes test article: a block with a piecewise-planar top.

    One planar facet strip per profile segment; vertex columns sit exactly at
    the knots, so every facet is exactly planar and the mesh top equals
    :func:`angular_planes_height` everywhere.  The default profile has one
    significant peak (50 mm at 45 % of the length) between lower facets
    (30-40 mm), as in the paper.

    Parameters
    ----------
    length : float, optional
        Extent L along local x in metres, > 0; x in [-L/2, L/2].
    width : float, optional
        Extent W along local y in metres, > 0; y in [-W/2, W/2].
    profile : sequence of (float, float), optional
        Knots ``(fraction of length in [0, 1], height in metres)``; fractions
        strictly increasing from exactly 0 to exactly 1, heights > 0.
    width_samples : int, optional
        Number of vertex rows across the width, >= 2.

    Returns
    -------
    trimesh.Trimesh
        Closed block, bottom face at z = 0.
    """
    length, width, width_samples = _check_block(length, width, width_samples)
    fractions, heights = _check_profile(profile)
    # L·(f − 1/2) maps f = 0 and f = 1 to exactly ∓L/2 (no rounding past the
    # footprint), and the knot heights are used verbatim
    xs = length * (fractions - 0.5)
    return _heightfield_block(xs, heights.copy(), width, width_samples)


# ---------------------------------------------------------------------------
# file input
# ---------------------------------------------------------------------------


def _scene_to_mesh(scene: "trimesh.Scene") -> trimesh.Trimesh:
    """Concatenate a scene's triangle geometry, each under its graph transform.

    Returns
    -------
    trimesh.Trimesh
        All Trimesh instances of the scene in the scene's base frame; an empty
        Trimesh when the scene holds none (the caller reports that).
    """
    # dump() applies each node's world transform and yields one geometry per
    # instance; non-triangle geometry (paths, point clouds) is skipped
    meshes = [g for g in scene.dump() if isinstance(g, trimesh.Trimesh)
              and len(g.faces) > 0]
    if not meshes:
        return trimesh.Trimesh()
    if len(meshes) == 1:
        return meshes[0]
    return trimesh.util.concatenate(meshes)


def load_mesh_file(path: Union[str, os.PathLike]) -> trimesh.Trimesh:
    """Load a triangle mesh from an OBJ, PLY or STL file.

    A file that trimesh loads as a :class:`trimesh.Scene` (several objects)
    is flattened into one mesh with each part under its scene-graph
    transform.  Coordinates are returned as stored (assumed metres, the
    object's local frame).

    Parameters
    ----------
    path : str or os.PathLike
        Path to a ``.obj``, ``.ply`` or ``.stl`` file.

    Returns
    -------
    trimesh.Trimesh
        Vertices float64, shape (V, 3); faces int, shape (F, 3), F > 0.

    Raises
    ------
    ValueError
        If the file is missing, has an unsupported suffix, cannot be parsed
        or contains no faces; the message names the path.
    """
    path_str = os.fspath(path)
    if not os.path.isfile(path_str):
        raise ValueError(f"mesh file not found: {path_str!r}")
    suffix = os.path.splitext(path_str)[1].lower()
    if suffix not in SUPPORTED_MESH_SUFFIXES:
        raise ValueError(
            f"unsupported mesh file type {suffix!r} for {path_str!r}; "
            f"expected one of {', '.join(SUPPORTED_MESH_SUFFIXES)}")
    try:
        loaded = trimesh.load(path_str, file_type=suffix[1:])
    except Exception as exc:  # trimesh raises many types for corrupt files
        raise ValueError(
            f"could not read mesh file {path_str!r}: "
            f"{type(exc).__name__}: {exc}") from exc
    if isinstance(loaded, trimesh.Scene):
        mesh = _scene_to_mesh(loaded)
    elif isinstance(loaded, trimesh.Trimesh):
        mesh = loaded
    else:
        raise ValueError(
            f"mesh file {path_str!r} contains no triangle mesh "
            f"(loaded a {type(loaded).__name__})")
    if mesh.faces is None or len(mesh.faces) == 0:
        raise ValueError(f"mesh file {path_str!r} contains no faces")
    return mesh


# ---------------------------------------------------------------------------
# placement
# ---------------------------------------------------------------------------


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
    position = _vector3("position", position)
    rotation = _vector3("rotation", rotation)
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


# ---------------------------------------------------------------------------
# registries
# ---------------------------------------------------------------------------

#: Mesh builders by scene-description name.
PRIMITIVES: Dict[str, Callable[..., trimesh.Trimesh]] = {
    "box": box_mesh,
    "cylinder": cylinder_mesh,
    "cone": cone_mesh,
    "torus": torus_mesh,
    "gentle_sine": gentle_sine_mesh,
    "protruding_sine": protruding_sine_mesh,
    "angular_planes": angular_planes_mesh,
}

#: Analytic top-surface height functions of the test articles, keyed like
#: :data:`PRIMITIVES`; each accepts the same keyword parameters as the mesh
#: builder of the same name.
HEIGHT_FUNCTIONS: Dict[str, Callable[..., np.ndarray]] = {
    "gentle_sine": gentle_sine_height,
    "protruding_sine": protruding_sine_height,
    "angular_planes": angular_planes_height,
}

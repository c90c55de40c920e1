"""Triangle meshes from OBJ, PLY and STL files."""

from __future__ import annotations

import os
from typing import Union

import trimesh

from generator.scene.objects import SUPPORTED_MESH_SUFFIXES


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

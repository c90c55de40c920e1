"""Readers of the evaluator (writers: generator.io): maps (PFM, EXR, PNG, NPY) and surfaces (PLY, OBJ, STL, XYZ).

Every reader raises :class:`~generator.errors.UserError` naming the file and what was expected;
none imports the renderer. Formats are tables (``MAP_READERS``, ``SURFACE_READERS``): adding one
is one entry, and an unknown suffix's error lists the known ones.

Conventions (../shared/FORMATS.md):

- PFM: ``Pf`` (1 channel) or ``PF`` (3), ``W H``, then a scale whose sign gives the byte order
  (negative: little-endian); float32 rows stored bottom-to-top. Read arrays are top-to-bottom.
- A missing value is NaN after reading: +inf/−inf/NaN in float files, 0 in PNGs (the common
  convention of 16-bit depth PNGs), and the optional ``invalid`` sentinel of the caller.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from generator.errors import UserError
from generator.io import read_bytes, read_exr, read_pfm, read_png

# --------------------------------------------------------------------------------------------
# Maps: one reader per suffix, each returning float64 arrays with NaN where no value is given


@dataclass(frozen=True)
class MapRequest:
    """What the caller wants from a map file.

    Attributes
    ----------
    kind : 'scalar' or 'vector'
        A depth or disparity map (H, W) or a normal map (H, W, 3).
    scale : float or None
        PNG only: stored integer × scale = value (metres or pixels); required for scalar PNGs.
    channel : str or None
        EXR only: the channel (scalar maps) or the first of three (vector maps) to read.
    invalid : float or None
        A sentinel value that means "no value" (e.g. 0 or -1 of a disparity matcher).
    """

    kind: str = "scalar"
    scale: float | None = None
    channel: str | None = None
    invalid: float | None = None


def _exists(path: Path) -> None:
    if not path.exists():
        raise UserError("file not found", file=str(path))
    if path.is_dir():
        raise UserError("expected a file, got a folder", file=str(path))


def _shape_check(path: Path, array: np.ndarray, req: MapRequest) -> np.ndarray:
    if req.kind == "scalar":
        if array.ndim == 3 and array.shape[2] == 1:
            array = array[..., 0]
        if array.ndim != 2:
            raise UserError(f"expected a one-channel map (H, W), got shape {tuple(array.shape)}", file=str(path))
    else:
        if array.ndim != 3 or array.shape[2] not in (3, 4):
            raise UserError(f"expected a three-channel map (H, W, 3), got shape {tuple(array.shape)}",
                            file=str(path))
        array = array[..., :3]
    return array


def _read_pfm_map(path: Path, req: MapRequest) -> np.ndarray:
    return _shape_check(path, read_pfm(path).astype(np.float64), req)


def _read_npy_map(path: Path, req: MapRequest) -> np.ndarray:
    _exists(path)
    try:
        array = np.load(path, allow_pickle=False)
    except (ValueError, OSError) as exc:
        raise UserError(f"not a NumPy .npy array: {exc}", file=str(path)) from None
    if not isinstance(array, np.ndarray) or not (np.issubdtype(array.dtype, np.number)
                                                  or array.dtype == np.bool_):
        raise UserError(f"expected a numeric array, got dtype {getattr(array, 'dtype', type(array))}", file=str(path))
    return _shape_check(path, array.astype(np.float64), req)


_VECTOR_GROUPS = (("X", "Y", "Z"), ("R", "G", "B"), ("x", "y", "z"))


def _read_exr_map(path: Path, req: MapRequest) -> np.ndarray:
    _exists(path)
    try:
        channels = read_exr(path)
    except Exception as exc:  # OpenEXR raises plain Exceptions for unreadable files
        raise UserError(f"not a readable OpenEXR file: {exc}", file=str(path)) from None
    names = sorted(channels)
    if req.kind == "scalar":
        if req.channel is not None:
            if req.channel not in channels:
                raise UserError(f"no channel {req.channel!r}; channels: {', '.join(names)}", file=str(path))
            name = req.channel
        elif len(channels) == 1:
            (name,) = channels
        elif "Z" in channels:  # OpenEXR's name for camera-space depth
            name = "Z"
        else:
            raise UserError(f"{len(channels)} channels ({', '.join(names)}): choose one with --channel",
                            file=str(path))
        return channels[name].astype(np.float64)
    if req.channel is not None:
        group = None
        for g in _VECTOR_GROUPS:
            if g[0] == req.channel:
                group = g
        if group is None or not all(c in channels for c in group):
            raise UserError(f"no channel triple starting at {req.channel!r}; channels: {', '.join(names)}",
                            file=str(path))
    else:
        group = next((g for g in _VECTOR_GROUPS if all(c in channels for c in g)), None)
        if group is None:
            raise UserError(f"expected channels X, Y, Z (or R, G, B), got {', '.join(names)}", file=str(path))
    return np.stack([channels[c] for c in group], axis=-1).astype(np.float64)


def _read_png_map(path: Path, req: MapRequest) -> np.ndarray:
    _exists(path)
    try:
        image = read_png(path)
    except OSError:
        raise UserError("not a readable PNG file", file=str(path)) from None
    if image.dtype not in (np.uint8, np.uint16):
        raise UserError(f"expected an 8- or 16-bit PNG, got {image.dtype}", file=str(path))
    full = float(np.iinfo(image.dtype).max)
    if req.kind == "scalar":
        if image.ndim == 3:
            if not (np.all(image[..., 0] == image[..., 1]) and np.all(image[..., 0] == image[..., 2])):
                raise UserError("expected a grey (one-channel) PNG for a depth or disparity map, got colour",
                                file=str(path))
            image = image[..., 0]
        if req.scale is None:
            raise UserError("a PNG holds integers: give --scale (stored value × scale = metres for depth, "
                            "pixels for disparity; e.g. 0.001 for millimetres)", file=str(path))
        out = image.astype(np.float64) * req.scale
        out[image == 0] = np.nan  # 0 = no value, the convention of 16-bit depth PNGs
        return out
    if image.ndim != 3:
        raise UserError("expected an RGB PNG for a normal map (n = 2·value/max − 1)", file=str(path))
    out = 2.0 * image[..., :3].astype(np.float64) / full - 1.0
    out[np.all(image[..., :3] == 0, axis=-1)] = np.nan  # black = no value
    return out


# suffix → reader(path, MapRequest) → float64 array, NaN = no value (before the sentinel check)
MAP_READERS = {
    ".pfm": _read_pfm_map,
    ".exr": _read_exr_map,
    ".png": _read_png_map,
    ".npy": _read_npy_map,
}


def read_map(path: str | Path, request: MapRequest = MapRequest()) -> np.ndarray:
    """Read a depth/disparity (``kind='scalar'``) or normal map (``'vector'``).

    Returns
    -------
    (H, W) or (H, W, 3) float64; NaN where the file gives no value (non-finite values, the
    ``invalid`` sentinel, 0 in PNGs). UserError for a missing file, an unknown format, a wrong
    number of channels, or a map without a single finite value.
    """
    path = Path(path)
    reader = MAP_READERS.get(path.suffix.lower())
    if reader is None:
        raise UserError(f"unknown map format {path.suffix or '(no suffix)'!r}; known: "
                        f"{', '.join(MAP_READERS)}", file=str(path))
    array = reader(path, request)
    array = np.where(np.isfinite(array), array, np.nan)
    if request.invalid is not None:
        if array.ndim == 2:
            array[array == request.invalid] = np.nan
        else:
            array[np.all(array == request.invalid, axis=-1)] = np.nan
    if not np.isfinite(array).any():
        raise UserError("the map holds no finite value (all NaN/inf or invalid)", file=str(path))
    return array


# --------------------------------------------------------------------------------------------
# Surfaces: point clouds and meshes


@dataclass(frozen=True, eq=False)
class SurfaceData:
    """A reconstruction in 3D.

    points : (N, 3) float64, world frame, metres — the cloud's points or the mesh's vertices.
    faces : (F, 3) int64 vertex indices, or None for a point cloud.
    """

    points: np.ndarray
    faces: np.ndarray | None = None


def _read_trimesh(path: Path) -> SurfaceData:
    _exists(path)
    try:
        loaded = trimesh.load(str(path), process=False)
    except Exception as exc:  # trimesh raises many types for malformed files
        raise UserError(f"cannot read {path.suffix[1:].upper()}: {exc}", file=str(path)) from None
    if isinstance(loaded, trimesh.Scene):
        parts = [g for g in loaded.dump() if hasattr(g, "vertices")] if loaded.geometry else []
        meshes = [g for g in parts if isinstance(g, trimesh.Trimesh)]
        if meshes:
            loaded = trimesh.util.concatenate(meshes)
        elif parts:
            loaded = trimesh.PointCloud(np.vstack([np.asarray(g.vertices) for g in parts]))
        else:
            raise UserError("the file holds no points", file=str(path))
    vertices = np.asarray(loaded.vertices, dtype=np.float64).reshape(-1, 3)
    faces = None
    if isinstance(loaded, trimesh.Trimesh) and len(loaded.faces):
        faces = np.asarray(loaded.faces, dtype=np.int64)
    return SurfaceData(vertices, faces)


def _read_xyz(path: Path) -> SurfaceData:
    text = read_bytes(path).decode("utf-8", errors="replace")
    rows = []
    for i, line in enumerate(text.splitlines()):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        fields = re.split(r"[,;\s]+", line)
        try:
            values = [float(f) for f in fields[:3]]
        except ValueError:
            if not rows:  # a header line
                continue
            raise UserError(f"line {i + 1}: expected 'x y z ...' numbers, got {line[:60]!r}", file=str(path)) from None
        if len(values) < 3:
            raise UserError(f"line {i + 1}: expected at least 3 columns x y z, got {len(values)}", file=str(path))
        rows.append(values)
    return SurfaceData(np.array(rows, dtype=np.float64).reshape(-1, 3), None)


# suffix → reader(path) → SurfaceData
SURFACE_READERS = {
    ".ply": _read_trimesh,
    ".obj": _read_trimesh,
    ".stl": _read_trimesh,
    ".xyz": _read_xyz,
    ".txt": _read_xyz,
}


def read_surface(path: str | Path, need_faces: bool = False) -> SurfaceData:
    """Read a point cloud or mesh; finite points only (a mesh keeps every vertex and needs them finite)."""
    path = Path(path)
    reader = SURFACE_READERS.get(path.suffix.lower())
    if reader is None:
        raise UserError(f"unknown point-cloud/mesh format {path.suffix or '(no suffix)'!r}; known: "
                        f"{', '.join(SURFACE_READERS)}", file=str(path))
    data = reader(path)
    if need_faces and data.faces is None:
        raise UserError("expected a mesh (faces), got a point cloud: use --cloud for points", file=str(path))
    finite = np.isfinite(data.points).all(axis=1)
    if not finite.any():
        raise UserError("the file holds no finite point", file=str(path))
    if data.faces is not None:
        if not finite.all():
            raise UserError(f"{int((~finite).sum())} mesh vertices are not finite", file=str(path))
        if data.faces.min() < 0 or data.faces.max() >= len(data.points):
            raise UserError("face indices out of range", file=str(path))
        return data
    return SurfaceData(data.points[finite], None)


__all__ = ["MapRequest", "MAP_READERS", "read_map", "SurfaceData", "SURFACE_READERS", "read_surface"]

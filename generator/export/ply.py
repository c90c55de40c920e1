"""PLY: ``clouds/<camera>.ply`` (ground-truth points with normals and colours), ``fused.ply`` (all
clouds on a voxel grid), ``meshes/<object>.ply`` and ``meshes/scene.ply`` (the scene's triangles)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from generator import io
from generator.dataset.reader import Dataset
from generator.export.common import (
    ExportOptions,
    NothingToExport,
    check_blocks,
    image8,
    in_blocks,
    is_rectified,
    pick_shot,
)


def _write_cloud(path: Path, points: np.ndarray, normals: np.ndarray, colors: np.ndarray, comment: str) -> None:
    """Binary little-endian PLY: double x y z, float nx ny nz, uchar red green blue."""
    io.write_ply(path, {"x y z": np.asarray(points, np.float64), "nx ny nz": np.asarray(normals, np.float32),
                        "red green blue": np.asarray(colors, np.uint8)}, comment=comment)


def _write_mesh(path: Path, vertices: np.ndarray, faces: np.ndarray, comment: str) -> None:
    """Binary little-endian PLY: double x y z vertices (trimesh's own writer stores float32), int faces."""
    io.write_ply(path, {"x y z": np.asarray(vertices, np.float64).reshape(-1, 3)}, np.asarray(faces).reshape(-1, 3),
                 comment=comment)


def voxel_subsample(points: np.ndarray, spacing: float) -> np.ndarray:
    """Indices of one point per voxel of edge ``spacing`` (grid at the origin): the point nearest
    its voxel's centre (ties: the first). Applying it to the union of subsampled parts equals
    applying it to the union of the parts."""
    if not len(points):
        return np.zeros(0, dtype=int)
    cell = np.floor(points / spacing)
    dist = np.sum((points - (cell + 0.5) * spacing) ** 2, axis=1)
    _, inverse = np.unique(cell.astype(np.int64), axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    order = np.lexsort((np.arange(len(points)), dist, inverse))
    first = np.ones(len(order), dtype=bool)
    first[1:] = inverse[order[1:]] != inverse[order[:-1]]
    return np.sort(order[first])


SPHERE_SUBDIVISIONS = 5


def scene_meshes(ds: Dataset) -> list[tuple[str, object]]:
    """(object id, trimesh.Trimesh) of every scene object, world frame, metres; spheres as icospheres."""
    # lazy, as in export_ply
    import trimesh

    from generator.scene.geometry import MeshGeometry, RectangleGeometry, SphereGeometry

    out = []
    for obj, geom in zip(ds.scene().objects, ds.geometry()):
        if isinstance(geom, SphereGeometry):
            mesh = trimesh.creation.icosphere(subdivisions=SPHERE_SUBDIVISIONS, radius=geom.radius)
            mesh.apply_translation(geom.center)
        elif isinstance(geom, RectangleGeometry):
            mesh = geom.mesh()
        elif isinstance(geom, MeshGeometry):
            mesh = geom.mesh
        else:  # pragma: no cover - every geometry kind has a branch
            raise TypeError(type(geom).__name__)
        out.append((obj.id, mesh))
    return out


def _clouds(ds: Dataset, out: Path, cams: list[str], opts: ExportOptions) -> tuple[list[dict], tuple]:
    """clouds/<camera>.ply of every camera; the summary rows and the voxel-subsampled (points,
    normals, colours) of each, to fuse."""
    fused_p, fused_n, fused_c = [], [], []
    clouds = []
    for cid in cams:
        P = ds.truth(cid, "position").astype(np.float64)
        N = ds.truth(cid, "normal_world").astype(np.float64)
        hit = np.isfinite(P).all(axis=-1) & np.isfinite(N).all(axis=-1)
        shot = pick_shot(ds, cid, opts.shot_filter)
        rgb = image8(ds, shot) if shot is not None else np.full(P.shape, 200, dtype=np.uint8)
        if rgb.ndim == 2:  # a raw mosaic: one value per pixel, shown grey
            rgb = np.repeat(rgb[..., None], 3, axis=-1)
        p, n, c = P[hit], N[hit], rgb[hit]
        _write_cloud(out / "clouds" / f"{cid}.ply", p, n, c, comment=f"plasterbench ground truth of {cid}")
        clouds.append({"camera": cid, "points": int(len(p)), "colour_from": shot.id if shot else None})
        keep = voxel_subsample(p, opts.spacing)
        fused_p.append(p[keep])
        fused_n.append(n[keep])
        fused_c.append(c[keep])
    return clouds, (np.concatenate(fused_p), np.concatenate(fused_n), np.concatenate(fused_c))


def _meshes(ds: Dataset, out: Path) -> list[dict]:
    """meshes/<object>.ply and meshes/scene.ply; the summary rows."""
    import trimesh  # lazy, as in export_ply

    meshes = []
    objects = scene_meshes(ds)
    for oid, mesh in objects:
        _write_mesh(out / "meshes" / f"{oid}.ply", mesh.vertices, mesh.faces, comment=f"plasterbench object {oid}")
        meshes.append({"object": oid, "vertices": int(len(mesh.vertices)), "faces": int(len(mesh.faces))})
    whole = trimesh.util.concatenate([m for _, m in objects])
    _write_mesh(out / "meshes" / "scene.ply", whole.vertices, whole.faces, comment="plasterbench scene")
    return meshes


def export_ply(ds: Dataset, out: Path, opts: ExportOptions) -> dict:
    # lazy: trimesh (+ scipy) takes ~0.35 s to import and generator.export loads with `plasterbench --help`
    import trimesh

    check_blocks(ds, opts)
    cams = [cid for cid in ds.cameras if in_blocks(ds, cid, opts) and not is_rectified(ds, cid)]
    if not cams:
        raise NothingToExport("no camera selected", path="--block")
    clouds, (P, N, C) = _clouds(ds, out, cams, opts)
    keep = voxel_subsample(P, opts.spacing)
    _write_cloud(out / "fused.ply", P[keep], N[keep], C[keep],
                 comment=f"plasterbench ground truth fused, voxel {opts.spacing} m")
    meshes = _meshes(ds, out)
    # icosphere: vertices on the sphere, faces inside it by at most the sagitta of the largest face
    ico = trimesh.creation.icosphere(subdivisions=SPHERE_SUBDIVISIONS, radius=1.0)
    normals = ico.face_normals
    sagitta = float(1.0 - np.min(np.sum(normals * ico.triangles[:, 0], axis=1)))
    return {"clouds": clouds, "fused_points": int(len(keep)), "meshes": meshes, "conventions": {
        "clouds": "clouds/<camera>.ply: every pixel centre's ground-truth point (truth position.exr), world "
                  "frame, metres, with the unit normal facing that camera (normal_world.exr) and the colour of "
                  "the camera's exported shot (8-bit); binary little-endian, double x y z, float nx ny nz",
        "fused": f"fused.ply: all clouds together, one point per {opts.spacing} m voxel (grid at the world "
                 "origin): the point nearest the voxel centre",
        "meshes": "meshes/<object>.ply and meshes/scene.ply: the scene's triangles as rendered (flat-shaded, "
                  "outward winding), planes as two triangles; spheres (analytic in the renderer) as "
                  f"icospheres of {SPHERE_SUBDIVISIONS} subdivisions: vertices on the sphere, faces at most "
                  f"{sagitta:.2e} x radius inside it",
        "rectified": "rectified cameras are left out (resampled copies of the originals)"}}


EXPORTERS = {"ply": export_ply}

__all__ = ["EXPORTERS", "export_ply", "voxel_subsample", "scene_meshes", "SPHERE_SUBDIVISIONS"]

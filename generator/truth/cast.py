"""Exact per-pixel ground truth by casting one ray through each exact pixel centre.

Not the AOV integrator: its depth is range offset by the near clip and filtered over pixels
(../shared/MITSUBA.md). Here the ray of pixel (u, v) is ``R^T·K^-1·(u, v, 1)`` from C, with
OpenCV pixel centres at integers, and the first hit gives:

========================  ====================================================================
depth                     (H, W) float32, metres, camera z (along the optical axis); +inf: none
range                     (H, W) float32, metres, distance along the pixel's ray; +inf: none
normal_camera             (H, W, 3) float32, unit, camera frame, facing the camera; NaN: none
normal_world              (H, W, 3) float32, unit, world frame, facing the camera; NaN: none
position                  (H, W, 3) float32, metres, world frame; NaN: none
mask                      (H, W) uint8, 255 where a surface is hit, 0 elsewhere
objects                   (H, W) uint8/uint16, 1 + index of the object in scene.objects; 0: none
========================  ====================================================================

Normals are the geometric normals of the hit surface (analytic for spheres, the triangle's
for meshes, which are flat-shaded, so shading and truth agree).
"""

from __future__ import annotations

import numpy as np

from generator.cameras.camera import PinholeCamera
from generator.cameras.distortion import pinhole_pixel_rays_flat
from generator.geometry3d import row_dots, row_norms
from generator.scene.geometry import shape_key


def _intersect_jit(mi, dr, mi_scene, origin: np.ndarray, dirs: np.ndarray, shape_index: dict[str, int]):
    ray = mi.Ray3f(o=mi.Point3f(*[float(c) for c in origin]),
                   d=mi.Vector3f(np.ascontiguousarray(dirs.T, dtype=np.float32)))
    si = mi_scene.ray_intersect(ray, ray_flags=mi.RayFlags.All, coherent=True)
    is_valid, shape = si.is_valid(), dr.reinterpret_array(mi.UInt32, si.shape)
    # one kernel for every output: read one by one, each would trace the rays again (3-4x slower)
    dr.eval(is_valid, si.t, si.p, si.n, shape)
    valid = np.array(is_valid, dtype=bool)
    t = np.array(si.t, dtype=np.float64)
    p = np.array(si.p, dtype=np.float64).reshape(3, -1).T
    n = np.array(si.n, dtype=np.float64).reshape(3, -1).T
    ids = np.array(shape, dtype=np.int64)
    table = np.zeros(int(ids.max(initial=0)) + 1, dtype=np.int64)
    for shape in mi_scene.shapes():
        index = shape_index.get(shape.id())
        if index is not None:
            reg = int(np.array(dr.reinterpret_array(mi.UInt32, mi.ShapePtr(shape)))[0])
            if reg < len(table):
                table[reg] = index + 1
    objects = np.where(valid, table[np.clip(ids, 0, len(table) - 1)], 0)
    return valid, t, p, n, objects


def _intersect_scalar(mi, mi_scene, origin: np.ndarray, dirs: np.ndarray, shape_index: dict[str, int]):
    # scalar_rgb traces one ray per call: slow (about 10 µs a ray), used only without LLVM/CUDA.
    N = len(dirs)
    valid = np.zeros(N, bool)
    t = np.full(N, np.inf)
    p = np.full((N, 3), np.nan)
    n = np.full((N, 3), np.nan)
    objects = np.zeros(N, np.int64)
    o = mi.Point3f(*[float(c) for c in origin])
    for i, d in enumerate(dirs.astype(np.float32)):
        si = mi_scene.ray_intersect(mi.Ray3f(o, mi.Vector3f(*[float(c) for c in d])), ray_flags=mi.RayFlags.All,
                                    coherent=True)
        if si.is_valid():
            valid[i] = True
            t[i] = si.t
            p[i] = list(si.p)
            n[i] = list(si.n)
            objects[i] = shape_index.get(si.shape.id(), -1) + 1
    return valid, t, p, n, objects


# Rays per chunk of a camera's truth (and of its shadow rays): every step is per ray, so chunks
# give the same values as one pass, while the float64 temporaries and Mitsuba's interaction
# records of a 1360×904 camera (about 300 MB at once) stay near 20 MB (bench/bench_overhead.py).
CHUNK_RAYS = 1 << 16


def cast_truth(mi, dr, mi_scene, camera: PinholeCamera, n_objects: int) -> dict[str, np.ndarray]:
    """Ground-truth layers of ``camera`` in ``mi_scene`` (see the module docstring for each)."""
    H, W = camera.height, camera.width
    # without distortion the rays are made per chunk (pinhole_pixel_rays_flat: the same numbers)
    rays_cam = camera.pixel_rays_camera().reshape(-1, 3) if camera.distortion is not None else None
    shape_index = {shape_key(i): i for i in range(n_objects)}
    N = H * W
    out = {k: np.empty((N, 3) if k.startswith(("normal", "position")) else N, np.float32)
           for k in ("depth", "range", "normal_world", "normal_camera", "position")}
    mask = np.empty(N, np.uint8)
    labels = np.empty(N, np.uint8 if n_objects < 255 else np.uint16)
    inf, nan = np.float32(np.inf), np.float32(np.nan)
    # C-contiguous copies (same bits; see generator.cameras.distortion._matrix_t)
    R, Rt = np.ascontiguousarray(camera.R), np.ascontiguousarray(camera.R.T)
    for start in range(0, N, CHUNK_RAYS):
        sl = slice(start, min(start + CHUNK_RAYS, N))
        rays = rays_cam[sl] if rays_cam is not None else pinhole_pixel_rays_flat(camera.K, W, sl.start, sl.stop)
        dirs = rays @ R  # camera → world: R^T·d, row-vector form
        dirs /= row_norms(dirs)[:, None]  # row_norms: np.linalg.norm's bits, faster (geometry3d)
        if mi.variant().startswith("scalar"):
            valid, t, p, n, objects = _intersect_scalar(mi, mi_scene, camera.C, dirs, shape_index)
        else:
            valid, t, p, n, objects = _intersect_jit(mi, dr, mi_scene, camera.C, dirs, shape_index)
        n = n / row_norms(n).clip(1e-300)[:, None]
        facing = row_dots(n, dirs) > 0  # a normal facing away from the camera is flipped
        np.negative(n, out=n, where=facing[:, None])
        depth = (p - camera.C) @ camera.R[2]
        # each layer: the value cast to float32, then the no-surface value where no hit
        # (the bits of np.where(valid, value, inf/nan), without its float64 temporaries)
        miss = ~valid
        for name, value, none in (("depth", depth, inf), ("range", t, inf), ("normal_world", n, nan),
                                  ("normal_camera", n @ Rt, nan), ("position", p, nan)):
            layer = out[name][sl]
            layer[...] = value
            layer[miss] = none
        mask[sl] = valid
        mask[sl] *= 255
        labels[sl] = objects
    out = {k: v.reshape(H, W, *v.shape[1:]) for k, v in out.items()}
    out["mask"] = mask.reshape(H, W)
    out["objects"] = labels.reshape(H, W)
    return out


# Offset of a shadow ray's origin along the surface normal, metres: far above float32
# round-off at laboratory distances (~1e-7 m at 1 m) and far below any feature size.
SHADOW_EPSILON = 2e-5


def visibility(mi, dr, mi_scene, position: np.ndarray, normal_world: np.ndarray, source: np.ndarray) -> np.ndarray:
    """(H, W) bool: the surface point sees ``source`` (a point, world) unoccluded and faces it.

    position, normal_world : (H, W, 3) float32 ground-truth layers (NaN where no surface).
    Cast in chunks of CHUNK_RAYS pixels (the same values as one pass).
    """
    H, W = position.shape[:2]
    positions, normals = position.reshape(-1, 3), normal_world.reshape(-1, 3)
    lit = np.zeros(len(positions), dtype=bool)
    for start in range(0, len(positions), CHUNK_RAYS):
        sl = slice(start, start + CHUNK_RAYS)
        lit[sl] = _visible(mi, mi_scene, positions[sl], normals[sl], source)
    return lit.reshape(H, W)


def _visible(mi, mi_scene, position: np.ndarray, normal_world: np.ndarray, source: np.ndarray) -> np.ndarray:
    """(N,) bool of :func:`visibility` for (N, 3) float32 points and normals."""
    p = position.astype(np.float64)
    n = normal_world.astype(np.float64)
    valid = np.isfinite(p[:, 0]) & np.isfinite(p[:, 1]) & np.isfinite(p[:, 2])
    to_source = np.asarray(source, dtype=np.float64) - p
    dist = row_norms(to_source)  # np.linalg.norm's bits, faster (geometry3d)
    with np.errstate(invalid="ignore", divide="ignore"):
        d = to_source / dist[:, None]
        facing = row_dots(d, n) > 0
    todo = valid & facing
    lit = np.zeros(len(p), dtype=bool)
    if todo.any():
        o = p[todo] + SHADOW_EPSILON * n[todo]
        dd = np.asarray(source, dtype=np.float64) - o
        maxt = row_norms(dd)
        dd /= maxt[:, None]
        if mi.variant().startswith("scalar"):
            occluded = np.array([mi_scene.ray_test(mi.Ray3f(mi.Point3f(*oo), mi.Vector3f(*ddd), float(t) * (1 - 1e-6)))
                                 for oo, ddd, t in zip(o.astype(np.float32).tolist(), dd.astype(np.float32).tolist(),
                                                       maxt)], dtype=bool)
        else:
            ray = mi.Ray3f(mi.Point3f(np.ascontiguousarray(o.T, dtype=np.float32)),
                           mi.Vector3f(np.ascontiguousarray(dd.T, dtype=np.float32)),
                           mi.Float(np.ascontiguousarray(maxt * (1 - 1e-6), dtype=np.float32)),
                           mi.Float(0.0), mi.Color0f())
            occluded = np.array(mi_scene.ray_test(ray), dtype=bool)
        lit[np.flatnonzero(todo)] = ~occluded
    return lit

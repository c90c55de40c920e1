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

The float64 arithmetic around Mitsuba's intersection (rays, normalisation, the depth, the
camera-frame normals, the shadow rays' origins) runs in numpy on scalar_rgb and, on the JIT
variants, inside the intersection's Dr.Jit kernel: the same operations in the same order, sums
and products unfused, matrix products as numpy's matmul computes them, so both give the same
bits (tests/test_truth.py) and the fused one takes about a quarter of the time
(bench/bench_truth.py, item 5).
"""

from __future__ import annotations

import numpy as np

from generator.cameras.camera import PinholeCamera
from generator.cameras.distortion import pinhole_pixel_rays_flat
from generator.geometry3d import row_dots, row_norms
from generator.scene.geometry import shape_key


def _label_table(mi, dr, mi_scene, shape_index: dict[str, int]) -> np.ndarray:
    """(n,) int64: 1 + object index by Mitsuba's shape registry id (0: a shape of no object)."""
    regs = {}
    for shape in mi_scene.shapes():
        index = shape_index.get(shape.id())
        if index is not None:
            regs[int(np.array(dr.reinterpret_array(mi.UInt32, mi.ShapePtr(shape)))[0])] = index + 1
    table = np.zeros(max(regs, default=0) + 1, dtype=np.int64)
    for reg, label in regs.items():
        table[reg] = label
    return table


def _labels(table: np.ndarray, ids: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """(N,) int64 labels of hit shape ids through :func:`_label_table`'s table; 0 where nothing
    was hit or the shape is none of the objects (an id beyond the table included)."""
    ids = np.asarray(ids, dtype=np.int64)
    known = valid & (ids >= 0) & (ids < len(table))
    return np.where(known, table[np.clip(ids, 0, len(table) - 1)], 0)


def _opaque(mi, dr, values) -> list:
    """Float64 values the kernel reads rather than bakes in (``dr.opaque``): one kernel serves
    every camera, chunk and light, compiled once, instead of one per set of constants."""
    return [dr.opaque(mi.Float64, float(v)) for v in np.asarray(values, dtype=np.float64).ravel()]


def _fma_rows(mi, dr, a, M: np.ndarray) -> list:
    """``a @ M`` for three float64 columns ``a`` and a (3, 3) matrix: column j is
    fma(a₂, M₂ⱼ, fma(a₁, M₁ⱼ, a₀·M₀ⱼ)), the bits numpy's matmul gives for (N, 3) @ (3, 3) here
    (OpenBLAS: tests/test_truth.py compares the layers with the numpy cast)."""
    m = _opaque(mi, dr, M)  # row-major: M[k, j] = m[3k + j]
    return [dr.fma(a[2], m[6 + j], dr.fma(a[1], m[3 + j], a[0] * m[j])) for j in range(3)]


def _norm(dr, v):
    """sqrt((x·x + y·y) + z·z): geometry3d.row_norms's operations (FastMath off: no FMA)."""
    return dr.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])


def _cast_chunk_jit(mi, dr, mi_scene, camera: PinholeCamera, rays_cam: np.ndarray | None, sl: slice,
                    table: np.ndarray, out: dict, mask: np.ndarray, labels: np.ndarray) -> None:
    """The numpy cast of one chunk (cast_truth's scalar branch) as one Dr.Jit kernel with the
    intersection: the same float64 operations in the same order — matrix products as numpy's
    matmul computes them (:func:`_fma_rows`), the depth as its matrix-vector product does
    ((a₀·b₀ + a₁·b₁) + a₂·b₂), sums and products unfused (FastMath off) — so the layers keep
    their bits, written into ``out``/``mask``/``labels`` at ``sl``. Mitsuba's own part (the
    intersection, its normals) is traced with the FastMath flag as everywhere else: turned off
    there it changed 0.26 % of the normals by an ulp (a one-off check)."""
    F64 = mi.Float64
    W = camera.width
    with dr.scoped_set_flag(dr.JitFlag.FastMath, False):
        if rays_cam is None:  # pinhole_pixel_rays_flat: (u, v, 1) @ K⁻¹ᵀ
            index = dr.arange(mi.UInt32, sl.stop - sl.start) + dr.opaque(mi.UInt32, sl.start)
            width = dr.opaque(mi.UInt32, W)
            row = index // width
            uv1 = [F64(index - row * width), F64(row), dr.opaque(F64, 1.0)]
            rays = _fma_rows(mi, dr, uv1, np.ascontiguousarray(np.linalg.inv(camera.K).T))
        else:
            rays = [F64(np.ascontiguousarray(rays_cam[:, k])) for k in range(3)]
        d = _fma_rows(mi, dr, rays, np.ascontiguousarray(camera.R))  # camera → world: R^T·d
        length = _norm(dr, d)
        d = [c / length for c in d]
        origin = mi.Point3f(*[dr.opaque(mi.Float, float(c)) for c in camera.C])
        ray = mi.Ray3f(o=origin, d=mi.Vector3f(*[mi.Float(c) for c in d]))
    # Mitsuba's own intersection and normals as it computes them everywhere (FastMath as set)
    si = mi_scene.ray_intersect(ray, ray_flags=mi.RayFlags.All, coherent=True)
    with dr.scoped_set_flag(dr.JitFlag.FastMath, False):
        valid = si.is_valid()
        shape = dr.reinterpret_array(mi.UInt32, si.shape)
        p = [F64(si.p[k]) for k in range(3)]
        n = [F64(si.n[k]) for k in range(3)]
        length = dr.maximum(_norm(dr, n), 1e-300)
        n = [c / length for c in n]
        facing = (n[0] * d[0] + n[1] * d[1]) + n[2] * d[2] > 0  # a normal facing away is flipped
        n = [dr.select(facing, -c, c) for c in n]
        C, z = _opaque(mi, dr, camera.C), _opaque(mi, dr, camera.R[2])
        depth = ((p[0] - C[0]) * z[0] + (p[1] - C[1]) * z[1]) + (p[2] - C[2]) * z[2]
        n_cam = _fma_rows(mi, dr, n, np.ascontiguousarray(camera.R.T))
        inf, nan = float("inf"), float("nan")
        f32 = mi.Float
        layers = {"depth": [dr.select(valid, f32(depth), inf)], "range": [dr.select(valid, si.t, inf)],
                  "normal_world": [dr.select(valid, f32(c), nan) for c in n],
                  "normal_camera": [dr.select(valid, f32(c), nan) for c in n_cam],
                  "position": [dr.select(valid, si.p[k], nan) for k in range(3)]}
        shape = dr.select(valid, shape, 0)
        every = [c for cs in layers.values() for c in cs]
        dr.eval(valid, shape, *every)  # one kernel for all: read one by one, each would trace again
    for name, columns in layers.items():
        target = out[name][sl]
        if target.ndim == 1:
            target[...] = np.asarray(columns[0])
        else:
            for k, c in enumerate(columns):
                target[:, k] = np.asarray(c)
    hit = np.asarray(valid, dtype=bool)
    mask[sl] = hit
    mask[sl] *= 255
    labels[sl] = _labels(table, np.asarray(shape), hit)


def _intersect_jit(mi, dr, mi_scene, origin: np.ndarray, dirs: np.ndarray, table: np.ndarray):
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
    return valid, t, p, n, _labels(table, np.array(shape), valid)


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


def cast_truth(mi, dr, mi_scene, camera: PinholeCamera, n_objects: int, fused: bool | None = None
               ) -> dict[str, np.ndarray]:
    """Ground-truth layers of ``camera`` in ``mi_scene`` (see the module docstring for each).

    ``fused``: the arithmetic in one Dr.Jit kernel with the intersection (:func:`_cast_chunk_jit`;
    None: wherever the variant is a JIT one) or in numpy around it (False; scalar_rgb always):
    the same bits either way (tests/test_truth.py)."""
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
    scalar = mi.variant().startswith("scalar")
    jit = not scalar and fused is not False
    table = None if scalar else _label_table(mi, dr, mi_scene, shape_index)
    for start in range(0, N, CHUNK_RAYS):
        sl = slice(start, min(start + CHUNK_RAYS, N))
        if jit:  # the same arithmetic in one kernel with the intersection (_cast_chunk_jit)
            _cast_chunk_jit(mi, dr, mi_scene, camera, rays_cam[sl] if rays_cam is not None else None, sl, table,
                            out, mask, labels)
            continue
        rays = rays_cam[sl] if rays_cam is not None else pinhole_pixel_rays_flat(camera.K, W, sl.start, sl.stop)
        dirs = rays @ R  # camera → world: R^T·d, row-vector form
        dirs /= row_norms(dirs)[:, None]  # row_norms: np.linalg.norm's bits, faster (geometry3d)
        if scalar:
            valid, t, p, n, objects = _intersect_scalar(mi, mi_scene, camera.C, dirs, shape_index)
        else:
            valid, t, p, n, objects = _intersect_jit(mi, dr, mi_scene, camera.C, dirs, table)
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


def visibility(mi, dr, mi_scene, position: np.ndarray, normal_world: np.ndarray, source: np.ndarray,
               fused: bool | None = None) -> np.ndarray:
    """(H, W) bool: the surface point sees ``source`` (a point, world) unoccluded and faces it.

    position, normal_world : (H, W, 3) float32 ground-truth layers (NaN where no surface).
    Cast in chunks of CHUNK_RAYS pixels (the same values as one pass); ``fused`` as in
    :func:`cast_truth` (:func:`_visible_jit` or :func:`_visible`).
    """
    H, W = position.shape[:2]
    positions, normals = position.reshape(-1, 3), normal_world.reshape(-1, 3)
    lit = np.zeros(len(positions), dtype=bool)
    visible = _visible if mi.variant().startswith("scalar") or fused is False else _visible_jit
    for start in range(0, len(positions), CHUNK_RAYS):
        sl = slice(start, start + CHUNK_RAYS)
        lit[sl] = visible(mi, mi_scene, positions[sl], normals[sl], source)
    return lit.reshape(H, W)


def _visible_jit(mi, mi_scene, position: np.ndarray, normal_world: np.ndarray, source: np.ndarray) -> np.ndarray:
    """:func:`_visible` as one Dr.Jit kernel with the shadow rays: its float64 operations in its
    order, unfused (FastMath off), so the masks keep their bits; every point is traced, the
    shadow ray disabled (``active``) where :func:`_visible` casts none."""
    import drjit as dr  # the variant's: mi is set

    F64 = mi.Float64
    src = _opaque(mi, dr, source)
    with dr.scoped_set_flag(dr.JitFlag.FastMath, False):
        p = [F64(np.ascontiguousarray(position[:, k])) for k in range(3)]
        n = [F64(np.ascontiguousarray(normal_world[:, k])) for k in range(3)]
        valid = dr.isfinite(p[0]) & dr.isfinite(p[1]) & dr.isfinite(p[2])
        to_source = [src[k] - p[k] for k in range(3)]
        dist = _norm(dr, to_source)
        d = [c / dist for c in to_source]
        todo = valid & ((d[0] * n[0] + d[1] * n[1]) + d[2] * n[2] > 0)
        o = [p[k] + SHADOW_EPSILON * n[k] for k in range(3)]
        dd = [src[k] - o[k] for k in range(3)]
        maxt = _norm(dr, dd)
        dd = [c / maxt for c in dd]
        ray = mi.Ray3f(mi.Point3f(*[mi.Float(c) for c in o]), mi.Vector3f(*[mi.Float(c) for c in dd]),
                       mi.Float(maxt * (1 - 1e-6)), mi.Float(0.0), mi.Color0f())
    lit = todo & ~mi_scene.ray_test(ray, active=todo)  # Mitsuba's test as it computes it everywhere
    dr.eval(lit)
    return np.asarray(lit, dtype=bool)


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

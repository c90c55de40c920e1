"""Where a camera's truth cast spent its time, and what each of this session's fixes bought.

Run by hand, never in CI (about half a minute on 2 cores):

    .venv/bin/python bench/bench_truth.py

Side by side in one run, on the pieces of generator/truth/cast.py (one 65,536-ray chunk, the
chunk size of the cast; medians of repeats):

1. ``X @ M.T`` (a transposed 3×3 view: numpy multiplies it without BLAS) against
   ``X @ np.ascontiguousarray(M.T)``, on (65,536, 3) float64 rows, with one BLAS thread.
2. The same contiguous product on two BLAS threads against one (generator/threads.py), first on
   an idle machine, then while a second process keeps both cores busy, as Mitsuba does while
   the pipeline's job loop and writer run.
3. Mitsuba's ``ray_intersect`` on a chunk of a 1360×904 camera's rays in the overhead scene,
   its outputs read one by one (each read traces the rays again) against all evaluated in one
   kernel (``dr.eval``) and then read; the outputs are checked equal bit for bit.
4. The whole truth of a 1360×904 camera (``camera_truth``: the cast, shadows, masks), median of
   5, with BLAS's own threads against one (what the render uses).
5. The cast and one shadow mask of that camera with their arithmetic fused into the Dr.Jit
   kernels (``cast_truth``'s default on LLVM) against numpy around the intersection
   (``fused=False``), medians of 5, the outputs checked equal bit for bit.
"""

from __future__ import annotations

import multiprocessing
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

CHUNK = 1 << 16


def timed(fn, repeats: int = 25) -> float:
    """Median seconds of ``fn()``."""
    fn()
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def _spin(stop) -> None:
    while not stop.is_set():
        pass


def matmul_figures() -> None:
    from threadpoolctl import threadpool_limits

    rng = np.random.default_rng(0)
    x = rng.standard_normal((CHUNK, 3))
    m = np.linalg.qr(rng.standard_normal((3, 3)))[0]
    mt = np.ascontiguousarray(m.T)
    assert np.array_equal(x @ m.T, x @ mt)
    with threadpool_limits(1, "blas"):
        slow, fast = timed(lambda: x @ m.T), timed(lambda: x @ mt)
    print(f"1. X @ M.T {slow * 1e3:7.3f} ms, X @ contiguous(M.T) {fast * 1e3:7.3f} ms: {slow / fast:5.1f}x "
          "(same bits)")
    for label, busy in (("idle machine", 0), ("both cores busy", 2)):
        stop = multiprocessing.Event()
        spinners = [multiprocessing.Process(target=_spin, args=(stop,)) for _ in range(busy)]
        for p in spinners:
            p.start()
        try:
            with threadpool_limits(2, "blas"):
                two = timed(lambda: x @ mt, 15)
            with threadpool_limits(1, "blas"):
                one = timed(lambda: x @ mt, 15)
        finally:
            stop.set()
            for p in spinners:
                p.join()
        print(f"2. {label:16s} two BLAS threads {two * 1e3:7.3f} ms, one {one * 1e3:7.3f} ms: {two / one:6.1f}x")


def intersect_figures() -> None:
    import bench_overhead as b

    from generator import api
    from generator.pipeline.mitsuba_scenes import MitsubaScenes, camera_truth
    from generator.render import backend
    from generator.threads import one_blas_thread

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "scene.yaml"
        b.write_scene(path, b._scene_data(2, 4, b.WIDTH, b.HEIGHT))
        plan = api.plan(path)
    mi, dr, _ = backend.mitsuba("auto")
    scenes = MitsubaScenes(plan, mi, dr)
    cam = plan.cameras["cam0"]
    mi_scene = scenes.get(None, plan.objects_in_view("cam0"), None)
    rays = cam.pixel_rays_camera().reshape(-1, 3)[:CHUNK] @ np.ascontiguousarray(cam.R)
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)

    def cast(together: bool) -> list[np.ndarray]:
        ray = mi.Ray3f(o=mi.Point3f(*[float(c) for c in cam.C]),
                       d=mi.Vector3f(np.ascontiguousarray(rays.T, dtype=np.float32)))
        si = mi_scene.ray_intersect(ray, ray_flags=mi.RayFlags.All, coherent=True)
        valid, shape = si.is_valid(), dr.reinterpret_array(mi.UInt32, si.shape)
        if together:
            dr.eval(valid, si.t, si.p, si.n, shape)
        return [np.array(valid), np.array(si.t), np.array(si.p), np.array(si.n), np.array(shape)]

    with one_blas_thread():
        apart, together = timed(lambda: cast(False), 15), timed(lambda: cast(True), 15)
        same = all(np.array_equal(p, q) for p, q in zip(cast(False), cast(True)))
        print(f"3. ray_intersect of {CHUNK:,} rays, outputs read one by one {apart * 1e3:6.2f} ms, "
              f"in one kernel {together * 1e3:6.2f} ms: {apart / together:4.1f}x (same bits: {same})")
    layers = plan.truth_layers["cam0"]
    free = timed(lambda: camera_truth(plan, scenes, "cam0", layers), 5)  # BLAS with its own threads
    with one_blas_thread():
        one = timed(lambda: camera_truth(plan, scenes, "cam0", layers), 5)
    print(f"4. the whole truth of a {cam.width}×{cam.height} camera (cast, shadows, masks): BLAS's own threads "
          f"{free:5.2f} s, one BLAS thread (the pipeline) {one:5.2f} s: {free / one:4.1f}x")

    from generator.truth.cast import cast_truth, visibility

    light = next(iter(plan.point_lights.values()))

    def truth(fused: bool) -> list[np.ndarray]:
        maps = cast_truth(mi, dr, mi_scene, cam, len(plan.scene.objects), fused=fused)
        return [*maps.values(), visibility(mi, dr, mi_scene, maps["position"], maps["normal_world"], light,
                                           fused=fused)]

    with one_blas_thread():
        numpy_side, fused = timed(lambda: truth(False), 5), timed(lambda: truth(True), 5)
        same = all(a.tobytes() == b.tobytes() for a, b in zip(truth(False), truth(True)))
    print(f"5. cast + one shadow mask of a {cam.width}×{cam.height} camera: numpy around the intersection "
          f"{numpy_side:5.3f} s, fused into the Dr.Jit kernels {fused:5.3f} s: {numpy_side / fused:4.1f}x "
          f"(same bits: {same})")


def main() -> int:
    matmul_figures()
    intersect_figures()
    return 0


if __name__ == "__main__":
    sys.exit(main())

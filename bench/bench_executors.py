"""Jobs per minute for a 40-view turntable at preview quality: local vs a Dask LocalCluster with
1 and 2 worker processes (same machine), and the share of time spent on planning, hashing and
the manifest. Ratios are measured side by side in one run.

    .venv/bin/python bench/bench_executors.py
"""

from __future__ import annotations

import cProfile
import pstats
import tempfile
import time
from pathlib import Path

import yaml

SCENE = {
    "name": "bench-turntable",
    "objects": [{"id": "dome", "shape": "sphere", "center": [0.05, 0.0, 0.06], "radius": 0.06},
                {"id": "block", "shape": "box", "center": [-0.08, 0.03, 0.05], "size": [0.1, 0.08, 0.1]},
                {"id": "wave", "shape": "protruding_sine", "position": [0.0, -0.08, 0.0]}],
    "lights": [{"id": "room", "type": "ambient", "radiance": 1.0, "visible": False}],
    "acquisition": [{"id": "tt", "type": "turntable", "steps": 40, "step_deg": 9.0,
                     "intrinsics": {"preset": "isprs_benchmark"},
                     "camera": {"position": [0.0, -1.0, 0.5], "look_at": [0.0, 0.0, 0.05]}}],
    "render": {"spp": 16, "max_depth": 3, "seed": 0},
}


def main() -> None:
    from distributed import LocalCluster

    from generator.pipeline import Overrides, render_dataset

    over = Overrides(resolution_scale=0.25)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        path = tmp / "scene.yaml"
        path.write_text(yaml.safe_dump(SCENE))
        render_dataset(path, tmp / "warm", overrides=over)  # kernels compiled, caches warm
        times = {}
        prof = cProfile.Profile()
        t0 = time.perf_counter()
        prof.enable()
        render_dataset(path, tmp / "local", overrides=over)
        prof.disable()
        times["local"] = time.perf_counter() - t0
        stats = pstats.Stats(prof)
        # cumulative times of the bookkeeping functions (none of them calls another of the list)
        own = sum(v[3] for k, v in stats.stats.items()
                  if k[2] in ("make_plan", "write_manifest", "done", "job_hash", "keep_only"))
        for n in (1, 2):
            with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None) as c:
                render_dataset(path, tmp / f"warm{n}", overrides=over, executor="dask", scheduler=c.scheduler_address)
                t0 = time.perf_counter()
                render_dataset(path, tmp / f"dask{n}", overrides=over, executor="dask", scheduler=c.scheduler_address)
                times[f"dask, {n} worker(s)"] = time.perf_counter() - t0
    jobs = 80  # 40 truth + 40 shots
    print(f"40-view turntable, 340×226, 16 spp, {jobs} jobs")
    for name, t in times.items():
        print(f"  {name:18s} {t:6.1f} s  {60 * jobs / t:6.0f} jobs/min  ({times['local'] / t:.2f}× local)")
    print(f"  plan, hashes and manifest: {own:.2f} s = {100 * own / times['local']:.1f} % of the local run "
          "(goal < 2 %)")


if __name__ == "__main__":
    main()

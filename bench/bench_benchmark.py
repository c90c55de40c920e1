"""Render time of the full benchmark set (scenes/benchmark.yaml), per acquisition block.

Default (about 2–3 minutes): renders, at the scene's full settings (1360×904, 64 spp), the
first render unit of every block plus one ground-truth cast, times them, and extrapolates to
the whole set by counting each block's render units (packed Gray-code frames count once) and
cameras. `--full` renders everything with `plasterbench render` and reports the measured
wall time (40.4 min on 2 cores when last run, peak RSS 0.95 GB).

    .venv/bin/python bench/bench_benchmark.py            # sample and extrapolate
    .venv/bin/python bench/bench_benchmark.py --full     # the real thing
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SCENE = ROOT / "scenes" / "benchmark.yaml"
sys.path.insert(0, str(ROOT / "bench"))


def sample(scene_file: Path) -> None:
    from bench_render import load_model, scene_for

    from generator.render import backend
    from generator.cameras.acquisition import render_units
    from generator.render.scene import build_scene, load_sensor
    from generator.pipeline.pattern_cache import is_mono
    from generator.pipeline.plan import grey_scene
    from generator.render.image import render_image
    from generator.scene.sensor import IDEAL_SENSOR
    from generator.sensor.model import deliver
    from generator.truth.cast import cast_truth
    from generator import io
    import bench_render

    scene, geometry, cameras, shots = load_model(scene_file, 1.0, None)
    patterns = bench_render._MODEL["patterns"]
    grey = grey_scene(scene)
    units = render_units(shots, lambda s: grey and s.projector is not None and is_mono(patterns.image(s)),
                         pack=scene.render.pack_channels)
    by_block: dict[str, list] = defaultdict(list)
    for u in units:
        by_block[u[0].block].append(u)
    mi, dr, variant = backend.mitsuba("auto")
    cache: dict = {}
    per_unit: dict[str, float] = {}
    for block, us in by_block.items():
        unit = us[0]
        mi_scene = scene_for(mi, dr, scene, geometry, unit[0], cache)
        sensor = load_sensor(mi, dr, cameras[unit[0].camera], scene.render.spp, scene.render.sampler)
        render_image(mi, mi_scene, sensor, 4, 0)  # compile the kernel once, outside the timing
        t0 = time.perf_counter()
        rgb = render_image(mi, mi_scene, sensor, scene.render.spp, 0)
        per_unit[block] = time.perf_counter() - t0
        print(f"  {block:12s} one render unit {per_unit[block]:6.2f} s", flush=True)
    cam = next(iter(cameras.values()))
    truth_scene = build_scene(mi, dr, scene, geometry, lights=[])
    cast_truth(mi, dr, truth_scene, cam, len(scene.objects))
    t0 = time.perf_counter()
    cast_truth(mi, dr, truth_scene, cam, len(scene.objects))
    t_truth = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        io.write_exr_rgb(Path(tmp) / "x.exr", rgb)
        io.write_png(Path(tmp) / "x.png", deliver(rgb, IDEAL_SENSOR, seed=0).image)
        t_write = time.perf_counter() - t0
    n_images = len(shots)
    total_render = sum(len(by_block[b]) * per_unit[b] for b in by_block)
    print(f"\n{'block':12s} {'units':>6s} {'shots':>6s} {'render s':>9s}")
    for b, us in by_block.items():
        print(f"{b:12s} {len(us):6d} {sum(len(u) for u in us):6d} {len(us) * per_unit[b]:9.0f}")
    total = total_render + len(cameras) * t_truth * 3 + n_images * t_write  # ×3: shadows, uv, masks
    print(f"\nfull set: {len(cameras)} cameras, {n_images} shots in {len(units)} render units "
          f"(variant {variant}, {scene.render.spp} spp, 1360×904)")
    print(f"  renders {total_render / 60:.1f} min + truth ≈ {len(cameras) * t_truth * 3 / 60:.1f} min "
          f"+ writing ≈ {n_images * t_write / 60:.1f} min (overlapped with rendering by the writer thread)")
    print(f"  estimate: {total / 60:.0f} min on this machine "
          f"({np.mean(list(per_unit.values())):.1f} s per render unit)")


def full(scene_file: Path) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "generator", "render", str(scene_file), "--out", f"{tmp}/full",
                        "--quiet"], check=True)
        print(f"full set rendered in {(time.perf_counter() - t0) / 60:.1f} min")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", type=Path, default=SCENE)
    ap.add_argument("--full", action="store_true")
    args = ap.parse_args()
    (full if args.full else sample)(args.scene)


if __name__ == "__main__":
    main()

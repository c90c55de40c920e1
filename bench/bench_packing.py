"""Speed-up of packing three monochrome projector frames into one RGB render.

Renders the same structured-light sequence (the shipped `graycode` recipe, 10 + 9 bits with
white and black references, on a 1024×768 projector) twice per repeat, once with
`render.pack_channels: true` and once with `false`, alternating, into fresh folders, and
prints the time ratio and checks that the images are identical.

    .venv/bin/python bench/bench_packing.py            # 680×452 camera, 16 spp
    .venv/bin/python bench/bench_packing.py --quick    # 340×226, 4 spp
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from generator.dataset import reader as dataset
from generator.pipeline import render_dataset


def scene(pack: bool, width: int, height: int, spp: int) -> dict:
    f = 1.4 * width
    return {
        "name": "bench-packing",
        "objects": [{"id": "table", "shape": "plane", "center": [0, 0, 0], "size": [1.2, 1.0]},
                    {"id": "dome", "shape": "sphere", "center": [0.0, 0.02, 0.08], "radius": 0.08},
                    {"id": "wave", "shape": "protruding_sine", "position": [0.15, -0.1, 0], "rotation": [0, 0, 20]}],
        "lights": [],
        "projectors": [{"id": "lcd", "pattern": "graycode",
                        "intrinsics": {"width": 1024, "height": 768, "fx": 2000.0, "fy": 2000.0, "cx": 511.5,
                                       "cy": 383.5},
                        "pose": {"position": [-0.3, -1.1, 1.0], "look_at": [0, 0, 0.03]}}],
        "cameras": [{"id": "cam", "intrinsics": {"width": width, "height": height, "fx": f, "fy": f,
                                                 "cx": width / 2 - 0.5, "cy": height / 2 - 0.5},
                     "pose": {"position": [0.2, -1.1, 0.9], "look_at": [0, 0, 0.03]}}],
        "shots": [{"id": "sl", "projector": "lcd"}],
        "render": {"spp": spp, "max_depth": 3, "seed": 0, "pack_channels": pack},
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--repeats", type=int, default=2)
    args = ap.parse_args()
    width, height, spp = (340, 226, 4) if args.quick else (680, 452, 16)
    times: dict[bool, list[float]] = {True: [], False: []}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        roots = {}
        for r in range(args.repeats + 1):  # the first round warms kernels and pattern caches
            for pack in (True, False):
                path = tmp / f"scene_{pack}.yaml"
                path.write_text(yaml.safe_dump(scene(pack, width, height, spp)))
                t0 = time.perf_counter()
                roots[pack] = render_dataset(path, tmp / f"out_{pack}_{r}", force=True)
                if r:
                    times[pack].append(time.perf_counter() - t0)
        a, b = dataset.load(roots[True]), dataset.load(roots[False])
        same = all(np.array_equal(a.image(s.id), b.image(s.id)) for s in a.shots)
        n = len(a.shots)
    packed, separate = statistics.median(times[True]), statistics.median(times[False])
    print(f"structured light: {n} frames, camera {width}×{height}, {spp} spp, projector 1024×768, "
          f"medians of {args.repeats}")
    print(f"  separate renders  {separate:7.2f} s  ({separate / n:.3f} s a frame)")
    print(f"  packed RGB        {packed:7.2f} s  ({packed / n:.3f} s a frame)")
    print(f"  speed-up separate / packed = {separate / packed:.2f}×   images identical: {same}")


if __name__ == "__main__":
    main()

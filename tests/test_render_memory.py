"""What keeps a render's memory near the bare Mitsuba script's (issue 15, item 2; bench/bench_overhead.py
measures the whole process): the depth-discontinuity band in blocks of rows, and a render of spheres
and planes that imports neither colour-science nor trimesh nor scipy (about 110 MB between them)."""

from __future__ import annotations

import json
import subprocess
import sys
import tracemalloc

import numpy as np
import pytest

from generator.truth import masks

from .conftest import SCENES


def _depth(h: int, w: int, seed: int) -> np.ndarray:
    """A slanted plane (1/Z affine, as a plane's is), a step, sky (+inf), NaN and ≤ 0 holes."""
    rng = np.random.default_rng(seed)
    v, u = np.mgrid[0:h, 0:w]
    Z = 1.0 / (0.5 + 0.01 * u + 0.02 * v)
    Z[:, w // 2 :] += 0.3  # a real jump
    Z[rng.random((h, w)) < 0.08] = np.inf
    Z[rng.random((h, w)) < 0.03] = np.nan
    Z[rng.random((h, w)) < 0.03] = -1.0
    return Z


@pytest.mark.parametrize("shape", [(1, 9), (9, 1), (2, 2), (31, 17), (40, 3)])
def test_discontinuity_mask_does_not_depend_on_its_block_size(shape, monkeypatch):
    """Blocks of one row, of a few rows and the whole image: the same band (the up-down pairs at
    a block's edge see the rows before and after it), for float64 and float32 depth, widths 0–2."""
    for dtype in (np.float64, np.float32):
        Z = _depth(*shape, seed=shape[0]).astype(dtype)
        monkeypatch.setattr(masks, "BLOCK_PIXELS", 10**9)
        whole = {(width, t): masks.discontinuity_mask(Z, t, width) for width in (0, 1, 2) for t in (0.01, 0.2)}
        assert any(m.any() for m in whole.values()) or min(shape) == 1
        for pixels in (1, 2 * shape[1] + 1):
            monkeypatch.setattr(masks, "BLOCK_PIXELS", pixels)
            for (width, t), expected in whole.items():
                assert np.array_equal(masks.discontinuity_mask(Z, t, width), expected), (pixels, width, t)


def test_discontinuity_mask_marks_the_step_and_only_it():
    """The slanted plane's smooth slope is explained; the step at column w/2 is marked on both sides."""
    v, u = np.mgrid[0:30, 0:40]
    Z = 1.0 / (0.5 + 0.01 * u + 0.02 * v)
    Z[:, 20:] += 0.3
    band = masks.discontinuity_mask(Z, width=0)
    assert np.array_equal(np.flatnonzero(band.any(axis=0)), [19, 20]) and band[:, 19:21].all()


def test_discontinuity_mask_memory_is_a_few_blocks():
    """tracemalloc peak for a 904×1360 float32 depth map: the (H, W) bool band and its uint8
    dilation copy (1.2 MB each) plus blocks of 0.5 MB temporaries: 4.6 MiB measured, under 8 MiB
    asserted. The whole-image version of earlier versions peaked at 74 MiB on this map (float64 copies)."""
    Z = _depth(904, 1360, seed=3).astype(np.float32)
    masks.discontinuity_mask(Z[:4])
    tracemalloc.start()
    try:
        band = masks.discontinuity_mask(Z)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert band.shape == Z.shape and band.any()
    assert peak < 8 * 2**20, f"{peak / 2**20:.1f} MiB"


RENDER_IMPORTS = """
import json, sys
from generator.cli.app import main
assert main(["render", sys.argv[1], "--out", sys.argv[2], "--resolution-scale", "0.1", "--spp", "4", "--quiet",
             "--no-report"]) == 0
print(json.dumps(sorted({m.split(".")[0] for m in sys.modules} & {"colour", "trimesh", "scipy", "matplotlib", "cv2"})))
"""


def test_a_render_of_spheres_and_planes_imports_no_colour_trimesh_scipy_or_opencv(tmp_path, mitsuba):
    """``plasterbench render --no-report`` of sphere_on_plane (truth, images, PNGs) imports
    neither colour-science (the sRGB encoding is numpy's), trimesh or scipy (geometry.py and
    masks.py import them when a mesh or a uniformity mask needs them, the API its evaluator when
    it evaluates), matplotlib (the report's plots) nor OpenCV (the PNG encoder and the
    discontinuity band's dilation are numpy's; rectified images warp with it): about 110 MB less
    resident memory than with colour-science, trimesh and scipy, and 73 MB less again without
    the evaluator and OpenCV (one-off, a 1360×904 render: 250 against 323 MB)."""
    out = subprocess.run([sys.executable, "-c", RENDER_IMPORTS, str(SCENES / "sphere_on_plane.yaml"),
                          str(tmp_path / "out")], capture_output=True, text=True, timeout=600, check=True)
    assert json.loads(out.stdout.strip().splitlines()[-1]) == []
    assert (tmp_path / "out" / "images" / "cam0.png").is_file()


FREED = """
import numpy as np
from generator.pipeline.writer import return_large_arrays_to_the_os
def rss():
    line = next(s for s in open("/proc/self/status").read().splitlines() if s.startswith("VmRSS"))
    return int(line.split()[1]) / 1024
assert return_large_arrays_to_the_os()
before, after = rss(), []
for _ in range(3):
    a = np.ones((904, 1360, 3))  # 30 MB, as the float64 radiance of one image
    assert rss() > before + 25
    del a
    after.append(rss() - before)
print(max(after))
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt")
def test_freed_whole_image_arrays_leave_the_process():
    """With the writer's fixed mmap threshold (2 MB), an image-sized array freed goes back to the
    system at once, the second and third time too: under 4 MiB stays resident (a fresh process;
    without the setting glibc's dynamic threshold serves the second one from the heap, where its
    28 MiB stay resident after the free)."""
    out = subprocess.run([sys.executable, "-c", FREED], capture_output=True, text=True, timeout=120, check=True)
    assert float(out.stdout.strip()) < 4.0


CHUNKS = """
import resource
import numpy as np
from generator.pipeline.writer import return_large_arrays_to_the_os
assert return_large_arrays_to_the_os()
faults = []
for _ in range(40):
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    a = [np.ones((65536, 3)) for _ in range(8)]  # a truth chunk's float64 temporaries, 1.5 MB each
    del a
    faults.append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
print(max(faults[10:]))
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt")
def test_chunk_temporaries_are_reused_not_faulted_in_again():
    """With the writer's trim threshold (32 MB) next to its mmap threshold, the heap keeps the
    freed temporaries of a truth chunk (eight 1.5 MB arrays) for the next chunk: after the first
    iterations no chunk faults in new pages (fewer than 50 page faults; with glibc's 128 kB
    trim threshold, which a fixed mmap threshold leaves in place, each chunk trimmed the heap
    and faulted its 12 MB in again, about 3,000 faults)."""
    out = subprocess.run([sys.executable, "-c", CHUNKS], capture_output=True, text=True, timeout=120, check=True)
    assert int(out.stdout.strip()) < 50

"""The studies under studies/ run at a reduced size and reproduce the papers' trends.

Each test renders a study's scene small, matches it with StereoSGBM, scores it with the batch
evaluation and prints its table beside the paper's figures (``pytest -s`` shows them). The
default runs use a few rows of each table; the ``slow`` ones run every row at the studies'
own reduced size (``--run-slow``).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "studies"))
import acquisition_baseline  # noqa: E402  (studies/ is a folder of scripts)
import acquisition_distance  # noqa: E402
import texture_accuracy  # noqa: E402


def _show(capsys, text: str) -> None:
    with capsys.disabled():
        sys.stdout.write("\n" + text)


def test_distance_sweep_table_1(tmp_path, capsys, mitsuba):
    """Three of the paper's seven rig positions at 1/10 of its 2448×2048 px."""
    result = acquisition_distance.run(tmp_path, scale=0.1, distances=[0.70, 0.99, 1.39])
    _show(capsys, result["text"])
    paper = acquisition_distance.PAPER
    for o, rows in result["rows"].items():
        assert len(rows) == 3
        for r in rows:
            # eq. (3) with the measured σ_d predicts the measured σ_Z (Z varies over the object)
            assert r["sigma_z_eq3"] == pytest.approx(r["sigma_z"], rel=0.15), (o, r)
            assert 0.01 < r["sigma_d"] < 0.5  # SGBM's subpixel precision
            # GSD P = Z/f: at scale 0.1 a pixel is 10 × the paper's
            assert r["P"] == pytest.approx(r["D"] * 3.45e-6 / 8e-3 / 0.1, rel=0.01)
    ball, wall = result["rows"]["ball"], result["rows"]["wall"]
    # the wall stands where the paper's plane was: its distances and angles are the paper's
    for r, D, alpha in zip(wall, [paper["wall"]["D"][i] for i in (0, 3, 6)], [paper["wall"]["alpha"][i]
                                                                            for i in (0, 3, 6)]):
        assert r["D"] == pytest.approx(D, abs=0.011) and r["alpha"] == pytest.approx(alpha, abs=0.05)
    # σ_Z grows with the distance (Z² / (f B)), as in the paper
    assert ball[-1]["sigma_z"] > ball[0]["sigma_z"] and wall[-1]["sigma_z"] > wall[0]["sigma_z"]


def test_baseline_sweep_table_2(tmp_path, capsys, mitsuba):
    """Four of the paper's nine stereo models at 0.15 × 1360×904 px."""
    angles = [3.43, 15.62, 30.80, 45.18]
    result = acquisition_baseline.run(tmp_path, scale=0.15, angles=angles)
    _show(capsys, result["text"])
    rows = result["rows"]
    assert len(rows) == 4
    for r, a in zip(rows, angles):
        # the angle at the target is the sweep's; the baseline its chord on the 0.85 m circle
        assert r["alpha"] == a and r["B"] == pytest.approx(2 * 0.85 * math.sin(math.radians(a) / 2), rel=1e-6)
        # at the median truth point of the base view (a little behind the target) it is smaller
        assert a - 5 < r["alpha_median_point"] < a
    sigma = [r["sigma"] for r in rows]
    # σ_δ falls with the baseline (eq. 3) up to 31°, the paper's 0.45 → 0.27 mm
    assert sigma[1] < sigma[0] and sigma[2] < sigma[1]
    # the share of outliers rises with the angle (the paper: 1.6 % → 17 %), the overlap falls
    assert rows[-1]["outliers"] > rows[0]["outliers"]
    cov = [r["coverage"] for r in rows]
    assert cov[0] > 0.8 and all(b < a for a, b in zip(cov, cov[1:]))


def test_texture_accuracy_table(tmp_path, capsys, mitsuba):
    """Two base-to-height ratios per article at 0.12 × 2560×1920 px."""
    result = texture_accuracy.run(tmp_path, scale=0.12, angles=(11.5, 23.1))
    _show(capsys, result["text"])
    rows = result["rows"]
    assert not result["missing"] and len(rows) == 6
    assert {r["article"] for r in rows} == set(texture_accuracy.ARTICLES)
    for r in rows:
        angle = 11.5 if r["pair"].endswith("b0") else 23.1
        assert r["bh"] == pytest.approx(2 * math.sin(math.radians(angle) / 2), abs=0.03)  # B/H on the circle
        # of the paper's order (1:1000 to 1:5000 at 900 px across the surface) at this size
        assert 200 < r["N"] < 20000, r
    # the protruding sine is the hardest article (the paper's Table 3 against Table 2)
    mean_n = {a: sum(r["N"] for r in rows if r["article"] == a) / 2 for a in texture_accuracy.ARTICLES}
    assert mean_n["protruding_sine"] < mean_n["gentle_sine"]


@pytest.mark.slow
@pytest.mark.parametrize("study", ["distance", "baseline", "texture"])
def test_studies_at_their_reduced_size(tmp_path, capsys, study, mitsuba):
    """Every row of each table at the studies' default reduced size (minutes)."""
    module = {"distance": acquisition_distance, "baseline": acquisition_baseline, "texture": texture_accuracy}[study]
    result = module.run(tmp_path)
    _show(capsys, result["text"])
    assert result["rows"]


@pytest.fixture(scope="module")
def sweep_pair(tmp_path_factory, mitsuba):
    """The baseline study's scene at 0.08 × 1360×904 with one partner at 12°: exact, and with the
    realistic preset's calibration error on its block."""
    import yaml

    from generator import api

    out = {}
    for name in ("exact", "delivered"):
        data = acquisition_baseline.scene(0.08, [12.0])
        if name == "delivered":
            from generator.scene.realism import CAMERA_CALIBRATION

            data["acquisition"][0]["calibration"] = dict(CAMERA_CALIBRATION, seed=4)
        root = tmp_path_factory.mktemp(name)
        (root / "scene.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
        out[name] = api.render(root / "scene.yaml", root / "dataset", resolution_scale=0.08, spp=4, report=False)
    return out


def test_triangulation_with_the_delivered_calibration(sweep_pair):
    """studies/common.triangulate_delivered: with an exact calibration, the truth disparity
    triangulates to the truth points (to rounding); with the preset's calibration error, to
    points off by about what that error moves a ray at 0.85 m; equivalent_disparity inverts it."""
    import numpy as np
    from common import equivalent_disparity, triangulate_delivered

    for name, ds in sweep_pair.items():
        pair = next(iter(ds.manifest.pairs))
        cam0 = ds.manifest.pairs[pair].cam0
        d_true = ds.truth(cam0, "disparity")
        points = triangulate_delivered(ds, pair, d_true)
        cam = ds.true_camera(cam0)
        depth = ds.truth(cam0, "depth")
        ok = np.isfinite(d_true) & np.isfinite(depth)
        truth = (depth[ok][:, None] * cam.pixel_rays_camera()[ok]) @ cam.R + cam.C
        off = np.linalg.norm(points[ok] - truth, axis=1)
        back = equivalent_disparity(ds, pair, points)
        if name == "exact":
            assert ok.sum() > 500 and off.max() < 1e-7  # the truth disparity is float32 (about 1e-8 m here)
            assert np.nanmax(np.abs(back[ok] - d_true[ok])) < 1e-6
        else:
            # σ_C = 0.05 mm, σ_ω = 0.003° (0.045 mm at 0.85 m), σ_f, σ_c of 0.2–0.3 px of ~230 px focal
            # length (about 1 mm at 0.85 m): a shift of tenths of a millimetre to a few millimetres
            assert 1e-5 < np.median(off) < 5e-3, np.median(off)


def test_jpeg_round_trip_loses_what_its_quality_says():
    """common.jpeg_round_trip (texture_accuracy.py --jpeg): an 8-bit JPEG of a 16-bit speckle-like
    image, decoded back: the error grows as the quality falls, and quality 100 keeps it near one
    grey level; the 16-bit image is first rounded to 8 bits (what an 8-bit JPEG holds)."""
    import numpy as np
    from common import jpeg_round_trip

    rng = np.random.default_rng(0)
    grey = np.kron(rng.random((48, 64)), np.ones((4, 4)))  # 4-px blobs, 192 × 256 px
    image = np.repeat((grey * 60000)[..., None], 3, axis=-1).astype(np.uint16)
    eight = np.round(image / 65535 * 255)
    errors = {q: float(np.sqrt(np.mean((jpeg_round_trip(image, q).astype(float) - eight) ** 2)))
              for q in (100, 95, 75)}
    assert jpeg_round_trip(image, 95).dtype == np.uint8 and jpeg_round_trip(image, 95).shape == image.shape
    assert errors[100] < 1.0 < errors[95] < errors[75], errors
    assert jpeg_round_trip(image[..., 0], 90).shape == image.shape[:2]  # one channel stays one

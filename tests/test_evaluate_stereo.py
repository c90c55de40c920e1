"""End to end: OpenCV StereoSGBM on a rendered rectified pair under the projector's speckle,
converted to depth in the left (reference) view, scored by plasterbench evaluate.

The pair is in the stereo normal case — the same R and K, the right centre 0.12 m along the
left camera's x axis — so no rectification is needed. The scene: a plaster ball and block on
a table, lit only by the LCD projector's ``speckle_jennings`` pattern (the texture study's
speckle, 8 projector pixels per speckle; a 256×192 projector so that a speckle covers about
three camera pixels) and a weak room light. 160×120 px, f = 200 px: disparities of 15–29 px.

The figures are printed (``pytest -s``) next to the benchmark's own SGM example (a = 0.895,
c = 0.934): we do not tune to it, we report it.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import pytest
import yaml

from generator.cameras.rectify import depth_from_disparity, disparity_from_depth
from generator.dataset import reader as dataset
from generator.errors import UserError
from generator.evaluate.core import evaluate
from generator.evaluate.disparity import rectified_pair
from generator.evaluate.report import format_table
from generator.evaluate.settings import Reconstruction, Settings
from generator.io import write_pfm
from generator.pipeline import render_dataset
from generator.scene.config import Pose
from generator.truth.masks import grey8, textureless

W, H, F, BASELINE = 160, 120, 200.0, 0.12
NUM_DISPARITIES, BLOCK = 32, 5


def _scene() -> dict:
    C_left = np.array([-BASELINE / 2, -0.75, 0.75])
    R, _ = Pose(position=tuple(C_left), look_at=(0.0, 0.0, 0.05)).world_to_camera()
    C_right = C_left + BASELINE * R[0]  # along the left camera's x axis: the stereo normal case

    def camera(cid, R_, C):
        return {"id": cid, "intrinsics": {"width": W, "height": H, "fx": F, "fy": F, "cx": W / 2 - 0.5,
                                          "cy": H / 2 - 0.5},
                "pose": {"R": np.asarray(R_).tolist(), "position": np.asarray(C).tolist()}}

    C_top = C_left - BASELINE * R[1]  # above the left camera (y is down): a vertical pair
    R_toed, _ = Pose(position=tuple(C_right), look_at=(0.05, 0.0, 0.05)).world_to_camera()
    return {
        "name": "stereo-pair-test",
        "objects": [
            {"id": "ball", "shape": "sphere", "center": [0.0, 0.0, 0.1], "radius": 0.1},
            {"id": "block", "shape": "box", "center": [-0.2, 0.1, 0.05], "size": [0.1, 0.1, 0.1],
             "rotation": [0, 0, 30]},
            {"id": "ground", "shape": "plane", "center": [0, 0, 0], "normal": [0, 0, 1], "size": [1.5, 1.5]},
        ],
        "lights": [{"id": "room", "type": "ambient", "radiance": 0.02}],
        "projectors": [{"id": "lcd", "pattern": "speckle_jennings", "brightness": 1.0,
                        "intrinsics": {"width": 256, "height": 192, "fx": 300.0, "fy": 300.0, "cx": 127.5, "cy": 95.5},
                        "pose": {"position": [0.0, -0.8, 0.85], "look_at": [0.0, 0.0, 0.05]}}],
        "cameras": [camera("left", R, C_left), camera("right", R, C_right), camera("top", R, C_top),
                    camera("toed", R_toed, C_right)],
        "shots": [{"id": "speckle", "projector": "lcd", "lights": ["room"], "cameras": ["left", "right"]}],
        "render": {"spp": 16, "max_depth": 2, "seed": 0},
    }


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    base = tmp_path_factory.mktemp("stereo")
    (base / "pair.yaml").write_text(yaml.safe_dump(_scene(), sort_keys=False))
    root = render_dataset(base / "pair.yaml", base / "pair")
    return root, dataset.load(root), base


def _sgbm(ds) -> np.ndarray:
    """Left disparity (px, float, NaN = none) of OpenCV's StereoSGBM on the 8-bit grey images."""
    import cv2

    shots = {s.camera: s.id for s in ds.shots}
    left, right = (ds.image(shots[c], "exr").mean(axis=-1) for c in ("left", "right"))
    scale = 255.0 / np.percentile(left, 99.5)  # one exposure for both images
    l8, r8 = (np.clip(np.round(x * scale), 0, 255).astype(np.uint8) for x in (left, right))
    # Hirschmüller's full 8-path SGM (MODE_HH) with OpenCV's documented parameter recipe
    sgbm = cv2.StereoSGBM_create(minDisparity=0, numDisparities=NUM_DISPARITIES, blockSize=BLOCK,
                                 P1=8 * BLOCK**2, P2=32 * BLOCK**2, disp12MaxDiff=1, uniquenessRatio=10,
                                 speckleWindowSize=100, speckleRange=2, mode=cv2.STEREO_SGBM_MODE_HH)
    d = sgbm.compute(l8, r8).astype(np.float64) / 16.0  # fixed point, 4 fractional bits
    d[d < 0] = np.nan  # (minDisparity − 1) marks no match
    return d


@pytest.fixture(scope="module")
def matched(pair):
    """SGBM's disparity as disp0.pfm and its depth in the left view as sgbm_depth.npy."""
    root, ds, base = pair
    d = _sgbm(ds)
    write_pfm(base / "disp0.pfm", np.where(np.isfinite(d), d, np.inf))  # Middlebury: inf = unknown
    p = rectified_pair(ds.cameras["left"], ds.cameras["right"])
    np.save(base / "sgbm_depth.npy", depth_from_disparity(d, p.cam0.K, p.baseline, p.doffs))  # Z = f B / (d + doffs)
    return base / "disp0.pfm", base / "sgbm_depth.npy"


def test_sgbm_on_a_rendered_pair(pair, matched, capsys):
    root, ds, base = pair
    pair_ = rectified_pair(ds.cameras["left"], ds.cameras["right"])
    assert pair_.baseline == pytest.approx(BASELINE, rel=1e-9) and pair_.doffs == 0.0
    assert (pair_.axis, pair_.cam0.id, pair_.cam1.id) == ("horizontal", "left", "right")
    result = evaluate(root, Reconstruction("disparity", matched[0], right="right"), camera="left")
    f = result.report["figures"]
    by_depth = evaluate(root, Reconstruction("depth", base / "sgbm_depth.npy"), camera="left").report["figures"]
    rv, rv_depth = f["reference_view"]["masks"], by_depth["reference_view"]["masks"]
    mb = f["middlebury"]["masks"]
    # the benchmark's tolerance in disparity terms: its 1 % of 1.45 m is 2 px at f B = 291 px·m;
    # the same 2 px here is g = 2 Z² / (f B) at the median depth
    z = float(np.nanmedian(ds.truth("left", "depth")[np.isfinite(ds.truth("left", "depth"))]))
    g2 = 2.0 * z**2 / (F * BASELINE)
    wide = evaluate(root, Reconstruction("depth", base / "sgbm_depth.npy"), camera="left",
                    settings=Settings(tolerance=g2)).report["figures"]["reference_view"]["masks"]["all"]
    with capsys.disabled():  # the note's figures, shown even while pytest captures output
        sys.stdout.write("\n" + format_table(result.report))
        sys.stdout.write(f"benchmark SGM example (slides): a = 0.895, c = 0.934; here (g = 1 % of depth): "
                         f"a = {rv['all']['accuracy']:.3f}, c = {rv['all']['completeness']:.3f}; "
                         f"with g = {g2 * 1000:.1f} mm (2 px of disparity, the benchmark's g in disparity "
                         f"terms): a = {wide['accuracy']:.3f}, c = {wide['completeness']:.3f}\n")
    # the same depths whether given as disparity or converted first
    assert rv_depth["all"] == pytest.approx(rv["all"], rel=1e-9)
    # sensible figures for a matcher on a well-textured scene
    assert rv["all"]["completeness"] > 0.5
    assert rv["object:ball"]["completeness"] > 0.6
    assert mb["nonocc"]["bad2"] < 0.15 and mb["nonocc"]["A50"] < 0.25
    assert mb["nonocc"]["bad2"] < mb["all"]["bad2"]  # occluded pixels are harder
    s = f["surface"]
    assert abs(s["accuracy"]["median"]) < s["threshold"] and s["f_score"] > 0.6
    assert rv["continuous"]["accuracy"] > rv["discontinuity"]["accuracy"]
    assert wide["completeness"] > rv["all"]["completeness"]
    # the table of docs/metrics.md ("End-to-end check"), within a stated margin: shares ± 0.03
    # (3 points), bad-t ± 1.5 points, a ± 0.1 where it is the RMS-dominated figure near 1
    documented = [
        (rv["all"]["completeness"], 0.638, 0.03), (rv["continuous"]["completeness"], 0.673, 0.03),
        (rv["object:ball"]["completeness"], 0.816, 0.03), (wide["accuracy"], 0.765, 0.1),
        (wide["completeness"], 0.793, 0.03), (rv["continuous"]["accuracy"], 0.217, 0.1),
        (mb["nonocc"]["bad1"], 0.077, 0.015), (mb["nonocc"]["bad2"], 0.075, 0.015),
        (mb["nonocc"]["invalid"], 0.072, 0.015), (s["completeness"]["value"], 0.720, 0.03), (s["f_score"], 0.81, 0.03),
    ]
    for got, doc, margin in documented:
        assert got == pytest.approx(doc, abs=margin), (got, doc)


@pytest.mark.parametrize("reference, other, axis, role", [
    ("left", "right", "horizontal", "cam0"),  # Middlebury disp0: x_right = x_left − d
    ("right", "left", "horizontal", "cam1"),  # Middlebury disp1: x_left = x_right + d
    ("left", "top", "vertical", "cam1"),      # the benchmark's vertical pairs: y_top = y_left + d
])
def test_truth_disparity_of_any_rectified_pair_scores_perfectly(pair, reference, other, axis, role):
    root, ds, base = pair
    p = rectified_pair(ds.cameras[reference], ds.cameras[other])
    cam0 = reference if role == "cam0" else other
    assert (p.axis, p.cam0.id, p.baseline) == (axis, cam0, pytest.approx(BASELINE, rel=1e-9))
    # float64 (not the float32 of a stored disparity.exr), so that its depth is the truth's exactly
    gt = disparity_from_depth(ds.truth(reference, "depth"), p.cam0.K, p.baseline, p.doffs, p.axis, dtype=np.float64)
    np.save(base / "gt_disp.npy", gt)
    f = evaluate(root, Reconstruction("disparity", base / "gt_disp.npy", right=other), camera=reference).report
    mb = f["figures"]["middlebury"]["masks"]
    for mask in ("nonocc", "all"):
        assert all(mb[mask][k] == 0.0 for k in ("bad0.5", "bad1", "bad2", "bad4", "invalid")), mask
    share = mb["nonocc"]["n"] / mb["all"]["n"]
    assert 0.6 < share < 0.98  # the strip the other camera does not see, and occlusions
    assert f["figures"]["reference_view"]["masks"]["all"]["accuracy"] == pytest.approx(1.0, abs=1e-9)


def test_uniformity_is_the_datasets(pair, matched):
    """The scored image is the one the dataset's truth uniformity.png was made from: that layer
    is the mask (and is the rule of generator.truth.masks on that image); another window
    computes the rule anew."""
    root, ds, base = pair
    (shot,) = ds.manifest.shots_of("left")
    grey = grey8(ds.image(shot.id, "png"))
    layer = ds.truth("left", "uniformity") > 0
    assert np.array_equal(layer, textureless(grey, 3, 4.0))
    possible = np.isfinite(ds.truth("left", "depth"))
    rv = evaluate(root, Reconstruction("depth", matched[1]), camera="left").report["figures"]["reference_view"]
    assert rv["rules"]["uniform"].startswith(f"truth uniformity.png (image {shot.id}):")
    assert rv["masks"]["uniform"]["m"] == (layer & possible).sum() > 0
    wide = evaluate(root, Reconstruction("depth", matched[1]), camera="left",
                    settings=Settings(uniform_window=7)).report["figures"]["reference_view"]
    assert wide["rules"]["uniform"].startswith(f"image {shot.id}: mean squared horizontal gradient over 7×7 px")
    assert wide["masks"]["uniform"]["m"] == (textureless(grey, 7, 4.0) & possible).sum()


def test_pairs_that_are_not_rectified(pair):
    root, ds, base = pair
    np.save(base / "zeros.npy", np.full((H, W), 10.0))
    with pytest.raises(UserError, match="cameras left and toed are not a rectified pair: their rotations differ"):
        evaluate(root, Reconstruction("disparity", base / "zeros.npy", right="toed"), camera="left")
    with pytest.raises(UserError, match="a disparity map needs the pair: --right CAM"):
        evaluate(root, Reconstruction("disparity", base / "zeros.npy"), camera="left")
    left, right = ds.cameras["left"], ds.cameras["right"]
    moved = type(left)("moved", W, H, left.K, left.R, right.C + 0.01 * left.R[2])
    with pytest.raises(UserError, match="not along its x axis .* or y axis"):
        rectified_pair(left, moved)
    K2 = right.K.copy()
    K2[1, 2] += 1.0
    with pytest.raises(UserError, match="cy differs"):
        rectified_pair(left, type(left)("shifted", W, H, K2, right.R, right.C))


def test_cli_on_the_pair(pair, matched, capsys):
    from generator.cli import evaluate as evaluate_cli

    root, ds, base = pair
    p = argparse.ArgumentParser(prog="plasterbench")
    evaluate_cli.add_parser(p.add_subparsers(dest="command"))
    with pytest.raises(UserError, match="the dataset has 4 cameras: choose the reference view with --camera"):
        evaluate_cli.run(p.parse_args(["evaluate", str(root), "--depth", str(base / "sgbm_depth.npy")]))
    args = p.parse_args(["evaluate", str(root), "--camera", "left", "--disparity", str(base / "disp0.pfm"),
                         "--right", "right", "--out", str(base / "ev")])
    assert evaluate_cli.run(args) == 0
    assert "nonocc" in capsys.readouterr().out
    assert sorted(x.name for x in (base / "ev").iterdir()) == ["difference.png", "evaluation.json", "histogram.png"]

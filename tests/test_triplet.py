"""A rendered stereo triplet: rectified pairs, disparity truth, and a real matcher agreeing with it."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
import yaml

from generator.dataset import reader as dataset
from generator.pipeline import render_dataset
from generator.cameras.rectify import correspondence_errors, rectify_pair


def _scene(pattern: str) -> dict:
    return {
        "name": f"triplet-{pattern}",
        "objects": [{"id": "table", "shape": "plane", "center": [0, 0, 0], "size": [1.6, 1.6]},
                    {"id": "dome", "shape": "sphere", "center": [0.04, 0.03, 0.07], "radius": 0.07},
                    {"id": "block", "shape": "box", "center": [-0.12, -0.02, 0.04], "size": [0.08, 0.1, 0.08],
                     "rotation": [0, 0, 30]}],
        "lights": [{"id": "room", "type": "ambient", "radiance": 0.01}],
        "projectors": [{"id": "lcd", "pattern": pattern, "brightness": 2.0,
                        "intrinsics": {"width": 256, "height": 192, "fx": 300.0, "fy": 300.0, "cx": 127.5,
                                       "cy": 95.5},
                        "pose": {"position": [0.25, -0.85, 0.95], "look_at": [0, 0, 0.03]}}],
        "acquisition": [{"id": "narrow", "type": "triplet", "baselines": [0.1, 0.1],
                         "intrinsics": {"width": 320, "height": 240, "fx": 420.0, "fy": 420.0, "cx": 161.3,
                                        "cy": 118.2},
                         "center": {"position": [0.0, -0.9, 0.75], "look_at": [0, 0, 0.04]}}],
        "render": {"spp": 16, "max_depth": 2, "seed": 0},
    }


def _render(tmp, pattern):
    path = tmp / f"{pattern}.yaml"
    path.write_text(yaml.safe_dump(_scene(pattern)))
    return dataset.load(render_dataset(path, tmp / pattern))


@pytest.fixture(scope="module")
def speckle(tmp_path_factory, mitsuba):
    return _render(tmp_path_factory.mktemp("triplet"), "speckle_jennings")


def _pair(ds, name):
    entry = ds.manifest.pairs[name]
    return entry, ds.cameras[entry.cam0], ds.cameras[entry.cam1]


def test_rectified_pairs_are_written(speckle):
    assert set(speckle.manifest.pairs) == {"narrow_lc", "narrow_ct"}
    lc, left, right = _pair(speckle, "narrow_lc")
    assert lc.axis == "horizontal" and lc.sources == ("narrow_left", "narrow_center")
    assert left.id == "narrow_left_rect_narrow_lc" and abs(lc.baseline - 0.1) < 1e-12
    info = json.loads((speckle.root / "cameras" / f"{left.id}.json").read_text())["rectified"]
    assert info["from"] == "narrow_left" and np.array(info["H"]).shape == (3, 3)
    rect = [s for s in speckle.shots if s.rectified_from == "narrow_left"]
    assert [s.id for s in rect] == ["narrow_left_rect_narrow_lc"]
    assert rect[0].pair == "narrow_lc" and rect[0].camera == left.id
    for layer in ("disparity", "occlusion", "nonocc", "discontinuity", "depth"):
        assert layer in speckle.manifest.layers(left.id)


@pytest.mark.parametrize("name", ["narrow_lc", "narrow_ct"])
def test_rectification_and_disparity_truth(speckle, name):
    entry, cam0, cam1 = _pair(speckle, name)
    first, second = (speckle.cameras[i] for i in entry.sources)
    pair = rectify_pair(first, second, entry.axis, name=name, max_depth=2.5 * np.linalg.norm([0, 0.9, 0.71]))
    assert np.allclose(pair.cam0.K, cam0.K) and np.allclose(pair.cam0.R, cam0.R)
    P0 = speckle.truth(cam0.id, "position")
    d0 = speckle.truth(cam0.id, "disparity")
    nonocc = speckle.truth(cam0.id, "nonocc") == 255
    assert nonocc.mean() > 0.5
    err = correspondence_errors(pair, P0, d0, speckle.truth(cam1.id, "position"), valid=nonocc)
    across = np.abs(err["across"][nonocc])
    assert np.nanmax(across) <= 0.01  # equal rows (columns for the vertical pair)
    point = err["point"][nonocc]
    assert np.isfinite(point).mean() > 0.9
    assert np.nanmax(point) <= 0.05  # the left pixel's partner sees the same 3D point
    assert (d0[np.isfinite(d0)] > 0).all()  # Middlebury: positive disparities


def _sgbm_share(ds, name):
    entry, cam0, cam1 = _pair(ds, name)
    shot0 = next(s for s in ds.shots if s.camera == cam0.id)
    shot1 = next(s for s in ds.shots if s.camera == cam1.id)
    im0, im1 = (cv2.cvtColor((ds.image(s.id, "png") >> 8).astype(np.uint8), cv2.COLOR_RGB2GRAY)
                for s in (shot0, shot1))
    d_true = ds.truth(cam0.id, "disparity")
    finite = d_true[np.isfinite(d_true)]
    lo = int(np.floor(finite.min())) - 2
    n = int(np.ceil((finite.max() - lo + 2) / 16) * 16)
    # SGBM searches x1 = x0 − d for d in [minDisparity, minDisparity + numDisparities)
    sgbm = cv2.StereoSGBM_create(minDisparity=lo, numDisparities=n, blockSize=7, P1=8 * 49, P2=32 * 49,
                                 uniquenessRatio=5, mode=cv2.STEREO_SGBM_MODE_HH)
    d = sgbm.compute(im0, im1).astype(np.float32) / 16
    objects = ds.truth(cam0.id, "objects") > 0  # the object mask: every surface in view
    evaluated = objects & (ds.truth(cam0.id, "nonocc") == 255) & (ds.truth(cam0.id, "discontinuity") == 0)
    evaluated[:, : lo + n] = False  # SGBM computes nothing left of its search range: its border, not ours
    good = np.abs(d - d_true) <= 1.0
    return float(good[evaluated].mean()), int(evaluated.sum())


def test_sgbm_agrees_under_speckle_and_fails_without_texture(speckle, tmp_path_factory):
    share, n = _sgbm_share(speckle, "narrow_lc")
    blank = _render(tmp_path_factory.mktemp("blank"), "blank")
    share_blank, _ = _sgbm_share(blank, "narrow_lc")
    print(f"SGBM narrow pair: within 1 px {share:.4f} of {n} non-occluded object pixels under speckle, "
          f"{share_blank:.3f} with the blank pattern")
    assert n > 2000
    # docs/conventions.md: 97.5 % within 1 px under speckle (measured 0.9748), 9.5 % without texture
    assert share >= 0.97
    assert share_blank <= 0.15
    # the benchmark's uniformity mask: the speckle leaves little untextured, the blank pattern much
    for ds, lo, hi in ((speckle, 0.0, 0.3), (blank, 0.6, 1.0)):
        cam = "narrow_center"
        surface = ds.truth(cam, "mask") > 0
        uniform = (ds.truth(cam, "uniformity") == 255)[surface].mean()
        assert lo <= uniform <= hi, (ds.root, uniform)

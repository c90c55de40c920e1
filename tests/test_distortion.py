"""Lens distortion in a dataset: the rendered image and the ground truth are in the distorted
image's pixels, and a point lands where the camera file's K and coefficients project it."""

from __future__ import annotations

import json

import numpy as np
import yaml

from generator.dataset import reader as dataset
from generator.pipeline import render_dataset

COEFFS = [-0.25, 0.08, 0.001, -0.0005, 0.0]


def _scene() -> dict:
    balls = [[0.0, 0.0, 0.05], [0.22, 0.12, 0.05], [-0.2, -0.1, 0.05]]  # centre and near the corners
    return {
        "name": "distortion",
        "objects": [{"id": f"ball{i}", "shape": "sphere", "center": c, "radius": 0.012} for i, c in enumerate(balls)],
        "lights": [{"id": "room", "type": "ambient", "radiance": 1.0, "visible": False}],
        "cameras": [{"id": "cam", "intrinsics": {"width": 160, "height": 120, "fx": 170.0, "fy": 170.0,
                                                 "cx": 81.3, "cy": 58.6},
                     "pose": {"position": [0.0, 0.0, 0.8], "look_at": [0, 0, 0], "up": [0, 1, 0]},
                     "sensor": {"distortion": COEFFS, "oversample": 3}}],
        "render": {"spp": 64, "max_depth": 2, "seed": 0},
    }


def test_distorted_render_and_truth(tmp_path, mitsuba):
    path = tmp_path / "scene.yaml"
    path.write_text(yaml.safe_dump(_scene()))
    ds = dataset.load(render_dataset(path, tmp_path / "out"))
    cam_json = json.loads((ds.root / "cameras/cam.json").read_text())
    assert cam_json["distortion"]["model"] == "opencv"
    assert cam_json["distortion"]["coefficients"] == COEFFS
    cam = ds.cameras["cam"]
    img = ds.image("cam")[..., 0].astype(np.float64)
    objects = ds.truth("cam", "objects")
    v, u = np.mgrid[0 : cam.height, 0 : cam.width]
    for i, centre in enumerate(_scene()["objects"]):
        expected = cam.project(np.array([centre["center"]]))[0]
        near = np.hypot(u - expected[0], v - expected[1]) < 8
        w = img * near
        got = np.array([(w * u).sum() / w.sum(), (w * v).sum() / w.sum()])
        assert np.linalg.norm(got - expected) < 0.1, (i, got, expected)
        # the truth sees the same ball at the same place (its mask centroid, in distorted pixels)
        m = (objects == i + 1).astype(float)
        mask_c = np.array([(m * u).sum() / m.sum(), (m * v).sum() / m.sum()])
        assert np.linalg.norm(mask_c - expected) < 0.15, (i, mask_c, expected)
    # back-projected truth depth along the distorted pixel rays lands on the spheres
    depth = ds.truth("cam", "depth")
    hit = objects > 0
    X = cam.C + (cam.pixel_rays_camera() * np.where(hit, depth, 0)[..., None]) @ cam.R
    centres = np.array([o["center"] for o in _scene()["objects"]])
    for i, c in enumerate(centres):
        r = np.linalg.norm(X[objects == i + 1] - c, axis=1)
        assert np.abs(r - 0.012).max() < 1e-6

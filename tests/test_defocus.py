"""Thin-lens defocus: the full K still holds, the CoC ground truth predicts the rendered blur,
and the focus sequence (with and without breathing) is written as specified."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from generator.dataset import reader as dataset
from generator.cameras.camera import PinholeCamera, ThinLens
from generator.pipeline import render_dataset

from .test_projection import POINTS, _camera, _centroids


def test_thin_lens_keeps_the_projection(mitsuba):
    """Defocused or not, a point images as a disk centred on its pinhole projection P·X."""
    base = _camera(fx=180.0, fy=215.0, cx=86.6, cy=52.2)
    depth = base.world_to_camera(np.array(POINTS[:1]))[0, 2]
    lens = ThinLens(focal_mm=8.0, f_number=8.0, focus_distance=float(depth), pixel_pitch_um=5.0)
    cam = PinholeCamera(base.id, base.width, base.height, base.K, base.R, base.C, lens)
    err = np.linalg.norm(_centroids(mitsuba, cam) - cam.project(np.array(POINTS)), axis=1)
    assert err.max() < 0.1, err


def _edge_scene(focus: float, f_number: float) -> dict:
    return {
        "name": "edge",
        # a step edge on the table: white for x < 0, black for x > 0, seen obliquely
        "objects": [{"id": "white", "shape": "plane", "center": [-0.3, 0.4, 0], "size": [0.6, 1.6],
                     "material": {"type": "diffuse", "albedo": 0.9}},
                    {"id": "black", "shape": "plane", "center": [0.3, 0.4, 0], "size": [0.6, 1.6],
                     "material": {"type": "diffuse", "albedo": 0.05}}],
        "lights": [{"id": "room", "type": "ambient", "radiance": 1.0}],
        "cameras": [{"id": "cam", "intrinsics": {"width": 96, "height": 160, "fx": 320.0, "fy": 320.0,
                                                 "cx": 47.5, "cy": 79.5},
                     "pose": {"position": [0.0, -0.35, 0.3], "look_at": [0.0, 0.3, 0.0]},
                     "lens": {"focal_mm": 35.0, "f_number": f_number, "focus_distance": focus,
                              "pixel_pitch_um": 50.0}}],
        "render": {"spp": 256, "max_depth": 2, "seed": 0},
    }


def _disk_esf_width(diameter: float) -> float:
    """10–90 % width of the edge spread function of a uniform disk (pixels)."""
    r = diameter / 2
    x = np.linspace(-r, r, 20001)
    area = np.cumsum(2 * np.sqrt(np.maximum(r * r - x * x, 0)))
    area /= area[-1]
    return float(np.interp(0.9, area, x) - np.interp(0.1, area, x))


def test_edge_blur_follows_the_coc_truth(tmp_path, mitsuba):
    path = tmp_path / "edge.yaml"
    path.write_text(yaml.safe_dump(_edge_scene(focus=0.55, f_number=1.4)))
    ds = dataset.load(render_dataset(path, tmp_path / "edge"))
    img = ds.image("cam")[..., 0].astype(np.float64)
    coc = ds.truth("cam", "coc")  # (H, W, 2): diameter, signed diameter
    ch = {"coc": coc[..., 0], "coc_signed": coc[..., 1]}
    objects = ds.truth("cam", "objects")
    measured, predicted = [], []
    for row in range(10, img.shape[0] - 10, 6):
        labels = objects[row]
        if not ((labels == 1).any() and (labels == 2).any()):
            continue
        edge = int(np.argmax(labels == 2))  # first black column
        c = float(ch["coc"][row, edge])
        lo, hi = img[row, : edge - 12].mean(), img[row, edge + 12 :].mean()
        profile = (img[row] - hi) / (lo - hi)  # 1 on white, 0 on black
        x = np.arange(len(profile)) - edge
        keep = np.abs(x) <= 12
        p, xx = profile[keep], x[keep]
        # a falling profile: first crossings of 0.9 and 0.1
        x90 = np.interp(0.9, p[::-1], xx[::-1])
        x10 = np.interp(0.1, p[::-1], xx[::-1])
        measured.append(x10 - x90)
        predicted.append(_disk_esf_width(c))
    measured, predicted = np.array(measured), np.array(predicted)
    assert len(measured) > 10 and predicted.max() > 4 and predicted.min() < 2
    # pixel integration adds in quadrature about the width of a box pixel (10–90 %: 0.8 px)
    slope, intercept = np.polyfit(predicted, np.sqrt(np.maximum(measured**2 - 0.8**2, 0)), 1)
    corr = np.corrcoef(predicted, measured)[0, 1]
    print(f"edge spread vs CoC: slope {slope:.3f}, intercept {intercept:.3f} px, correlation {corr:.4f}, "
          f"CoC {predicted.min():.2f}–{predicted.max():.2f} px over {len(measured)} rows")
    assert corr > 0.98
    assert abs(slope - 1) < 0.1
    sign = ch["coc_signed"][objects > 0]
    assert (sign < 0).any() and (sign > 0).any()  # in front of and behind the sharp plane


@pytest.mark.parametrize("breathing", [False, True])
def test_focus_sequence(tmp_path, mitsuba, breathing):
    data = _edge_scene(0.5, 2.0)
    data.pop("cameras")
    data["acquisition"] = [{"id": "focus", "type": "focus_sequence", "focal_mm": 16.0, "f_number": 2.0,
                            "pixel_pitch_um": 50.0, "near": 0.4, "far": 0.8, "count": 5, "spacing": "diopters",
                            "breathing": breathing,
                            "intrinsics": {"width": 48, "height": 80, "fx": 320.0, "fy": 320.0, "cx": 23.5,
                                           "cy": 39.5},
                            "pose": {"position": [0.0, -0.35, 0.3], "look_at": [0.0, 0.3, 0.0]}}]
    data["render"]["spp"] = 16
    path = tmp_path / "focus.yaml"
    path.write_text(yaml.safe_dump(data))
    ds = dataset.load(render_dataset(path, tmp_path / "focus"))
    shots = [s for s in ds.shots if s.camera != "focus_aif"]
    focus = [s.focus_distance for s in shots]
    assert np.allclose(1 / np.array(focus), np.linspace(1 / 0.4, 1 / 0.8, 5))  # even in diopters
    assert "focus_aif" in ds.cameras and ds.shot("focus_aif").focus_distance is None
    fx = [ds.cameras[s.camera].K[0, 0] for s in shots]
    if breathing:
        v = [16e-3 * s / (s - 16e-3) for s in focus]
        assert np.allclose(fx, 320.0 * np.array(v) / 16e-3)  # the principal distance follows v = f·s/(s − f)
        assert len(set(np.round(fx, 6))) == 5
    else:
        assert np.allclose(fx, 320.0)
    cam = json.loads((ds.root / "cameras/focus_00.json").read_text())
    assert cam["lens"]["focus_distance_m"] == pytest.approx(0.4) and cam["K"][0][0] == pytest.approx(fx[0])
    coc = ds.truth("focus_00", "coc")
    assert coc.shape[-1] == 2

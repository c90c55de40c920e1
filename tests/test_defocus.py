"""Thin-lens defocus: the full K still holds, the CoC ground truth predicts the rendered blur,
and the focus sequence (with and without breathing) is written as specified."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from generator.cameras.camera import PinholeCamera, ThinLens
from generator.dataset import reader as dataset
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


EDGE_U = 47.5  # the edge x = 0 lies in the camera's x = 0 plane (camera at x = 0): image column cx
_X = np.arange(EDGE_U - 12.5, EDGE_U + 13)  # the 26 pixel centres within 13 px of the edge
_GRID = np.arange(0.0, 12.0, 0.01)  # candidate blur-disk diameters (px)


def _edge_model(diameters: np.ndarray) -> np.ndarray:
    """(len(diameters), len(_X)): the white share of each pixel of _X when the edge at EDGE_U is
    blurred by a uniform disk of each diameter and integrated over the box pixel (the film's
    ``rfilter: box``) — exactly, with no quadrature rule for the pixel's own width."""
    s = np.linspace(-0.5, 0.5, 41)[None, None, :]  # points across one pixel
    r = np.maximum(diameters, 1e-6)[:, None, None] / 2
    t = np.clip((_X[None, :, None] + s - EDGE_U) / r, -1.0, 1.0)
    # the share of a disk left of a chord at distance t·r from its centre
    return (0.5 - (t * np.sqrt(1 - t * t) + np.arcsin(t)) / np.pi).mean(axis=-1)


_MODEL = _edge_model(_GRID)


def _measured_blur(img: np.ndarray) -> np.ndarray:
    """(H,) the blur-disk diameter (px) of each row's edge profile: the least-squares fit of _MODEL."""
    cols = _X.astype(int)
    out = np.full(img.shape[0], np.nan)
    for row in range(4, img.shape[0] - 4):
        lo, hi = img[row, :20].mean(), img[row, -20:].mean()  # white and black far from the edge
        profile = (img[row, cols] - hi) / (lo - hi)
        out[row] = _GRID[np.argmin(((_MODEL - profile) ** 2).sum(axis=1))]
    return out


def _edge(tmp_path, focus: float):
    path = tmp_path / f"edge_{focus}.yaml"
    path.write_text(yaml.safe_dump(_edge_scene(focus=focus, f_number=1.4)))
    ds = dataset.load(render_dataset(path, tmp_path / f"edge_{focus}"))
    assert ds.cameras["cam"].lens.focus_distance == focus
    return ds, _measured_blur(ds.image("cam")[..., 0].astype(np.float64)), ds.truth("cam", "coc")


def test_edge_blur_follows_the_coc_truth(tmp_path, mitsuba):
    """The CoC truth in value and sign against the blur measured on rendered edges.

    Value: each row's edge profile is fitted with the exact model of a uniform disk convolved
    with the box pixel; the fitted diameters are the truth |c| with slope 1.00 (measured 0.999
    at focus 0.7 m and 0.8 m). An earlier version of this test compared 10–90 % widths after
    removing the pixel's width in quadrature (√(w² − 0.8²)) and read a slope of 0.93: that 7 %
    was the quadrature rule and the linear interpolation between pixel centres, not the truth.
    Sign: c = A·f_px·(1/s − 1/z) falls by A·f_px·(1/s1 − 1/s2) when the sharp plane moves back
    from s1 to s2, so the measured blur shrinks where the truth says + (behind the sharp plane)
    and grows where it says − (in front).
    """
    s1, s2 = 0.7, 0.8
    ds, blur1, coc1 = _edge(tmp_path, s1)
    _, blur2, coc2 = _edge(tmp_path, s2)
    lens, fx = ds.cameras["cam"].lens, ds.cameras["cam"].K[0, 0]
    depth = ds.truth("cam", "depth")
    hit = np.isfinite(depth)
    # the truth layer is the thin-lens formula at the exact depth, |c| and c, + behind the sharp plane
    A = 35e-3 / 1.4
    assert np.allclose(coc1[..., 1][hit], A * 320.0 * (1 / s1 - 1 / depth[hit]), rtol=1e-5, atol=1e-5)
    assert np.array_equal(coc1[..., 0][hit], np.abs(coc1[..., 1][hit]))
    assert np.array_equal(coc1[..., 1][hit] > 0, depth[hit] > s1) and fx == 320.0 and lens.f_number == 1.4
    c1, c2 = coc1[:, int(EDGE_U) + 1, 1], coc2[:, int(EDGE_U) + 1, 1]  # the first black column
    rows = np.isfinite(blur1)
    assert (c1[rows] > 4).sum() >= 20 and (c1[rows] < -4).sum() >= 20  # well blurred on both sides
    slopes, ratios = [], []
    for blur, c in ((blur1, c1), (blur2, c2)):
        big = rows & (np.abs(c) > 1.5)  # below ~1 px the box pixel dominates the profile
        slopes.append(float((blur[big] * np.abs(c[big])).sum() / (c[big] ** 2).sum()))  # through the origin
        ratios.append(float(np.median(blur[big] / np.abs(c[big]))))
    shift = A * fx * (1 / s1 - 1 / s2)  # 1.43 px
    both = rows & (np.abs(c1) > 1.5) & (np.abs(c2) > 1.5) & (np.sign(c1) == np.sign(c2))
    change = blur2 - blur1
    behind, front = float(change[both & (c1 > 0)].mean()), float(change[both & (c1 < 0)].mean())
    print(f"edge blur vs CoC truth: slopes {slopes[0]:.4f}, {slopes[1]:.4f}; median ratios {ratios[0]:.4f}, "
          f"{ratios[1]:.4f}; moving focus {s1}→{s2} m changes the blur by {behind:+.3f} px where c > 0, "
          f"{front:+.3f} px where c < 0 (truth ∓{shift:.3f})")
    for slope, ratio in zip(slopes, ratios):
        assert abs(slope - 1) < 0.03 and abs(ratio - 1) < 0.03  # a CoC truth 5 % off fails
    assert behind == pytest.approx(-shift, abs=0.25) and front == pytest.approx(shift, abs=0.25)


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

"""Ground truth against closed forms: sphere and plane depth/normals within 1e-5 relative."""

from __future__ import annotations

import numpy as np
import pytest

from generator.scene import config as cfg
from generator.cameras.acquisition import expand
from generator.scene.geometry import scene_geometry
from generator.render.scene import build_scene
from generator.truth.cast import cast_truth

from .conftest import SCENES


@pytest.fixture(scope="module")
def sphere_truth(mitsuba):
    mi, dr, _ = mitsuba
    scene = cfg.load_scene(SCENES / "sphere_on_plane.yaml")
    cameras, _, _ = expand(scene)
    cam = cameras["cam0"].scaled(0.5)  # 160×120, principal point stays off-centre
    mi_scene = build_scene(mi, dr, scene, scene_geometry(scene, SCENES / "sphere_on_plane.yaml"))
    return cam, cast_truth(mi, dr, mi_scene, cam, len(scene.objects))


def _rays(cam):
    d = cam.pixel_rays_camera() @ cam.R  # world directions, not unit
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def test_layers_shapes_and_background(sphere_truth):
    cam, t = sphere_truth
    assert t["depth"].shape == (120, 160) and t["depth"].dtype == np.float32
    assert t["normal_world"].shape == (120, 160, 3)
    bg = t["objects"] == 0
    assert bg.any() and (t["objects"] == 1).any() and (t["objects"] == 2).any()
    assert np.all(np.isinf(t["depth"][bg])) and np.all(np.isinf(t["range"][bg]))
    assert np.all(np.isnan(t["normal_camera"][bg])) and np.all(np.isnan(t["position"][bg]))
    assert np.array_equal(t["mask"] == 255, ~bg) and set(np.unique(t["mask"])) == {0, 255}


def test_plane_depth_and_normal_closed_form(sphere_truth):
    cam, t = sphere_truth
    d = _rays(cam)
    on_plane = t["objects"] == 2
    range_exact = -cam.C[2] / d[..., 2]  # ray meets z = 0
    depth_exact = range_exact * (d @ cam.R[2])
    rel = np.abs(t["depth"][on_plane] - depth_exact[on_plane]) / depth_exact[on_plane]
    assert rel.max() < 1e-5, rel.max()
    rel = np.abs(t["range"][on_plane] - range_exact[on_plane]) / range_exact[on_plane]
    assert rel.max() < 1e-5
    assert np.abs(t["normal_world"][on_plane] - [0, 0, 1]).max() < 1e-6
    assert np.abs(t["normal_camera"][on_plane] - cam.R @ [0, 0, 1]).max() < 1e-6


def test_sphere_depth_and_normal_closed_form(sphere_truth):
    cam, t = sphere_truth
    d = _rays(cam)
    centre, radius = np.array([0.0, 0.0, 0.1]), 0.1
    oc = cam.C - centre
    b = d @ oc
    disc = b**2 - (oc @ oc - radius**2)
    hit = disc > 0
    range_exact = np.where(hit, -b - np.sqrt(np.where(hit, disc, 0)), np.inf)
    on_sphere = t["objects"] == 1
    inner = on_sphere & (disc > 1e-4 * radius**2)  # away from the grazing silhouette
    assert inner.sum() > 500
    rel = np.abs(t["range"][inner] - range_exact[inner]) / range_exact[inner]
    assert rel.max() < 1e-5, rel.max()
    depth_exact = range_exact * (d @ cam.R[2])
    rel = np.abs(t["depth"][inner] - depth_exact[inner]) / depth_exact[inner]
    assert rel.max() < 1e-5, rel.max()
    normal_exact = (cam.C + range_exact[..., None] * d - centre) / radius
    assert np.abs(t["normal_world"][inner] - normal_exact[inner]).max() < 1e-5
    # every hit pixel of the sphere is a pixel whose ray meets the analytic sphere
    assert np.all(hit[on_sphere])


def test_back_projected_depth_lands_on_the_surface(sphere_truth):
    cam, t = sphere_truth
    depth = np.where(t["mask"] > 0, t["depth"], 0).astype(np.float64)
    X = cam.C + (cam.pixel_rays_camera() * depth[..., None]) @ cam.R
    on_sphere, on_plane = t["objects"] == 1, t["objects"] == 2
    dist = np.abs(np.linalg.norm(X[on_sphere] - [0, 0, 0.1], axis=1) - 0.1)
    assert dist.max() < 1e-5 * t["range"][on_sphere].max()
    assert np.abs(X[on_plane][:, 2]).max() < 1e-5 * t["range"][on_plane].max()
    assert np.abs(X[on_plane] - t["position"][on_plane]).max() < 1e-5
    # normals face the camera
    view = X - cam.C
    assert np.all(np.sum(t["normal_world"][t["mask"] > 0] * view[t["mask"] > 0], axis=1) < 0)


def test_mesh_truth_box_top_face(mitsuba, sphere_scene, write_scene):
    mi, dr, _ = mitsuba
    sphere_scene["objects"] = [
        {"id": "block", "shape": "box", "center": [0, 0, 0.05], "size": [0.4, 0.4, 0.1], "rotation": [0, 0, 30]},
    ]
    sphere_scene["cameras"][0]["pose"] = {"position": [0.05, -0.02, 1.2], "look_at": [0, 0, 0], "up": [0, 1, 0]}
    path = write_scene(sphere_scene)
    scene = cfg.load_scene(path)
    cameras, _, _ = expand(scene)
    cam = cameras["cam0"].scaled(0.25)
    t = cast_truth(mi, dr, build_scene(mi, dr, scene, scene_geometry(scene, path)), cam, 1)
    top = t["objects"] == 1
    assert top.sum() > 1000
    d = _rays(cam)
    range_exact = (0.1 - cam.C[2]) / d[..., 2]
    rel = np.abs(t["range"][top] - range_exact[top]) / range_exact[top]
    assert rel.max() < 1e-5
    assert np.abs(t["normal_world"][top] - [0, 0, 1]).max() < 1e-6


def test_row_norms_and_dots_are_numpys_bits():
    """The truth cast's row helpers (generator.geometry3d) give exactly the bits of
    ``np.linalg.norm(x, axis=1)`` and ``np.sum(a * b, axis=1)`` — over magnitudes from 1e-6 to
    1e6, subnormal-free and with zeros, infinities and NaN rows — so the layers they feed did not
    change when they replaced those calls."""
    from generator.geometry3d import row_dots, row_norms

    rng = np.random.default_rng(7)
    x = rng.standard_normal((200_000, 3)) * 10.0 ** rng.uniform(-6, 6, (200_000, 1))
    y = rng.standard_normal((200_000, 3))
    x[:10] = 0.0
    x[10:20, 1] = np.inf
    x[20:30, 2] = np.nan
    assert np.array_equal(row_norms(x), np.linalg.norm(x, axis=1), equal_nan=True)
    assert np.array_equal(row_dots(x, y), np.sum(x * y, axis=1), equal_nan=True)
    xt = np.ascontiguousarray(x.T).T  # the column-major (N, 3) view Mitsuba's arrays come as
    assert np.array_equal(row_norms(xt), np.linalg.norm(xt, axis=1), equal_nan=True)


@pytest.mark.parametrize("shape, radius", [((37, 53), 2), ((5, 4), 3), ((1, 9), 2), ((8, 8), 0), ((3, 3), 9)])
def test_dilate_square_is_opencvs_dilation(shape, radius):
    """generator.truth.masks.dilate_square (the discontinuity band's dilation, numpy) gives the
    pixels of OpenCV's dilation by a square of ones, at the borders too."""
    import cv2

    from generator.truth.masks import dilate_square

    rng = np.random.default_rng(sum(shape) + radius)
    mask = rng.random(shape) < 0.08
    mask[0, 0] = mask[-1, -1] = True
    expected = cv2.dilate(mask.astype(np.uint8), np.ones((2 * radius + 1, 2 * radius + 1), np.uint8)) > 0
    assert np.array_equal(dilate_square(mask, radius), expected)


@pytest.mark.parametrize("scene_name", ["sphere_on_plane.yaml", "benchmark.yaml"])
def test_fused_cast_keeps_the_numpy_casts_bits(mitsuba, scene_name):
    """The truth cast as one Dr.Jit kernel (cast_truth's default on LLVM/CUDA) and in numpy
    around the intersection (fused=False, scalar_rgb's arithmetic) give the same bits: every
    layer and every shadow mask, for spheres, planes and meshes, a pinhole camera and one with
    lens distortion (its rays come from numpy)."""
    from dataclasses import replace

    from generator.pipeline.mitsuba_scenes import MitsubaScenes
    from generator.pipeline.overrides import Overrides
    from generator.pipeline.planner import make_plan
    from generator.truth.cast import visibility

    mi, dr, variant = mitsuba
    if variant.startswith("scalar"):
        pytest.skip("scalar_rgb has the numpy cast only")
    plan = make_plan(SCENES / scene_name, Overrides(resolution_scale=0.15))
    scenes = MitsubaScenes(plan, mi, dr)
    cid = next(iter(plan.cameras))
    mi_scene = scenes.get(None, plan.objects_in_view(cid), scenes.rooms.get(cid))
    cam = plan.cameras[cid]
    sources = [np.asarray(p) for p in plan.point_lights.values()] + [p.C for p in plan.projectors.values()]
    assert sources
    for camera in (cam, replace(cam, distortion=(-0.2, 0.05, 0.001, -0.0005, 0.0))):
        numpy_cast = cast_truth(mi, dr, mi_scene, camera, len(plan.scene.objects), fused=False)
        fused_cast = cast_truth(mi, dr, mi_scene, camera, len(plan.scene.objects))
        assert fused_cast.keys() == numpy_cast.keys()
        for name, layer in numpy_cast.items():
            assert fused_cast[name].dtype == layer.dtype and fused_cast[name].tobytes() == layer.tobytes(), name
        assert (numpy_cast["mask"] > 0).mean() > 0.3
        for source in sources:
            args = (mi, dr, mi_scene, numpy_cast["position"], numpy_cast["normal_world"], source)
            lit = visibility(*args, fused=False)
            assert np.array_equal(visibility(*args), lit) and 0 < lit.mean() < 1

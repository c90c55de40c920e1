"""Camera maths (numpy only): P = K R [I | -C], OpenCV pixels, presets, resampling."""

from __future__ import annotations

import subprocess
import sys

import numpy as np

from generator.scene import config as cfg
from generator.cameras.camera import PinholeCamera
from generator.scene.intrinsics import CAMERA_PRESETS


def _camera(K=None):
    pose = cfg.Pose(position=(0.3, -1.0, 0.8), look_at=(0.0, 0.0, 0.1))
    R, C = pose.world_to_camera()
    K = np.array([[400.0, 0.0, 150.3], [0.0, 420.0, 110.7], [0, 0, 1]]) if K is None else K
    return PinholeCamera("cam", 320, 240, K, R, C)


def test_projection_matrix_and_principal_point():
    cam = _camera()
    assert np.allclose(cam.P, cam.K @ cam.R @ np.hstack([np.eye(3), -cam.C[:, None]]))
    on_axis = cam.C + 2.0 * cam.R[2]  # 2 m along the optical axis
    assert np.allclose(cam.project(on_axis), [[150.3, 110.7]], atol=1e-9)
    right = on_axis + 0.1 * cam.R[0]  # 10 cm to the camera's right → +fx·0.05 px in u
    assert np.allclose(cam.project(right), [[150.3 + 400 * 0.05, 110.7]], atol=1e-9)
    down = on_axis + 0.1 * cam.R[1]
    assert np.allclose(cam.project(down), [[150.3, 110.7 + 420 * 0.05]], atol=1e-9)


def test_pixel_rays_project_back_to_their_pixels():
    cam = _camera()
    rays = cam.pixel_rays_camera()
    X = cam.C + (rays.reshape(-1, 3) * 1.7) @ cam.R  # camera → world
    uv = cam.project(X).reshape(cam.height, cam.width, 2)
    v, u = np.mgrid[0 : cam.height, 0 : cam.width]
    assert np.abs(uv[..., 0] - u).max() < 1e-9 and np.abs(uv[..., 1] - v).max() < 1e-9


def test_look_at_frame_is_opencv():
    R, C = cfg.Pose(position=(0, -2, 0), look_at=(0, 0, 0)).world_to_camera()
    assert np.allclose(R, [[1, 0, 0], [0, 0, -1], [0, 1, 0]])  # x right, y down (−z world), z forward (+y)


def test_scaled_keeps_pixel_edges_aligned():
    cam = _camera()
    half = cam.scaled(0.5)
    assert (half.width, half.height) == (160, 120)
    # The outer edge of the image (u = W − 0.5 in OpenCV pixels) stays the outer edge.
    X = cam.C + np.array([cam.width - 0.5, cam.height - 0.5, 1.0]) @ np.linalg.inv(cam.K).T @ cam.R
    assert np.allclose(half.project(X), [[half.width - 0.5, half.height - 0.5]], atol=1e-9)


def test_benchmark_presets():
    p = CAMERA_PRESETS["isprs_benchmark"]
    assert (p.width, p.height, p.fx, p.cx, p.cy) == (1360, 904, 2909.1, 748.4, 408.7)
    full = CAMERA_PRESETS["isprs_benchmark_full"]
    assert (full.width, full.height) == (3504, 2336)
    assert abs(full.fx - 50.0 / (28.7 / 3504)) < 1e-9  # 50 mm lens on 8.19 µm pixels: 6104.5 px
    # Scaling the full-resolution K by the delivered/original ratio and cropping gives back the slide's K.
    s = 2909.1 / full.fx
    crop_x, crop_y = (3504 - 1360 / s) / 2, (2336 - 904 / s) / 2
    assert abs((full.cx + 0.5 - crop_x) * s - 0.5 - 748.4) < 1e-9
    assert abs((full.cy + 0.5 - crop_y) * s - 0.5 - 408.7) < 1e-9


def test_camera_json_round_trip():
    cam = _camera()
    data = cam.to_json()
    assert {"K", "R", "t", "C", "P", "width", "height", "distortion"} <= set(data)
    back = PinholeCamera.from_json(data)
    assert np.allclose(back.P, cam.P) and np.allclose(back.t, data["t"])


def test_model_modules_do_not_import_mitsuba():
    code = ("import sys, generator.scene.config, generator.cameras.camera, generator.scene.geometry, generator.dataset.reader, "
            "generator.cameras.acquisition; print('mitsuba' in sys.modules, 'drjit' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "False"]

"""The rendered image agrees with P: a small bright sphere at X appears at P·X (centroid ≤ 0.1 px).

Both camera paths are checked: the built-in perspective sensor (fx = fy, off-centre principal
point) and the full-K Python sensor (fx ≠ fy, skew-free and skewed).
"""

from __future__ import annotations

import numpy as np
import pytest

from generator.scene import config as cfg
from generator.cameras.camera import PinholeCamera
from generator.render.scene import load_sensor
from generator.render.image import render_image

W, H = 160, 120
POINTS = [(0.0, 0.0, 0.05), (0.12, 0.06, 0.0), (-0.1, -0.05, 0.12)]


def _camera(fx, fy, cx, cy, skew=0.0):
    R, C = cfg.Pose(position=(0.15, -1.0, 0.5), look_at=(0.0, 0.0, 0.05)).world_to_camera()
    K = np.array([[fx, skew, cx], [0, fy, cy], [0, 0, 1]])
    return PinholeCamera("cam", W, H, K, R, C)


def _centroids(mitsuba, camera, use_builtin=None):
    mi, dr, _ = mitsuba
    out = []
    for X in POINTS:
        scene = mi.load_dict({"type": "scene", "integrator": {"type": "path", "max_depth": 2},
                              "ball": {"type": "sphere", "center": list(X), "radius": 0.012,
                                       "emitter": {"type": "area", "radiance": {"type": "rgb", "value": 1.0}}}})
        sensor = load_sensor(mi, dr, camera, 64, "independent", use_builtin=use_builtin)
        img = render_image(mi, scene, sensor, 64, seed=1)[..., 0].astype(np.float64)
        v, u = np.mgrid[0:H, 0:W]
        assert img.sum() > 10, "the sphere must be in view"
        out.append(((img * u).sum() / img.sum(), (img * v).sum() / img.sum()))
    return np.array(out)


CASES = {
    "perspective, off-centre principal point": (dict(fx=180.0, fy=180.0, cx=70.3, cy=66.8), None),
    "full-K sensor, fx != fy": (dict(fx=180.0, fy=215.0, cx=86.6, cy=52.2), None),
    "full-K sensor, skew": (dict(fx=190.0, fy=175.0, cx=75.0, cy=58.0, skew=12.0), None),
    "full-K sensor forced for fx = fy": (dict(fx=180.0, fy=180.0, cx=70.3, cy=66.8), False),
}


@pytest.mark.parametrize("case", list(CASES))
def test_sphere_lands_on_projection(case, mitsuba):
    params, use_builtin = CASES[case]
    cam = _camera(**params)
    expected = cam.project(np.array(POINTS))
    got = _centroids(mitsuba, cam, use_builtin)
    err = np.linalg.norm(got - expected, axis=1)
    assert err.max() < 0.1, f"{case}: centroid errors {err} px"

"""The one visibility rule (generator.truth.visibility.seen_by) on analytic scenes: a camera looking
straight down at a plane, with and without a box in front, where every depth is known exactly."""

from __future__ import annotations

import numpy as np
import pytest

from generator.cameras.camera import PinholeCamera
from generator.truth.visibility import seen_by

W, H, F, Z_PLANE = 40, 30, 50.0, 2.0


def _camera() -> PinholeCamera:
    """At the origin, looking along world +z (R = I): camera z = world z."""
    K = np.array([[F, 0, (W - 1) / 2], [0, F, (H - 1) / 2], [0, 0, 1.0]])
    return PinholeCamera("cam", W, H, K, np.eye(3), np.zeros(3))


def _pixel_point(u, v, z):
    """World point at depth z on the ray of pixel (u, v)."""
    return np.array([(u - (W - 1) / 2) / F * z, (v - (H - 1) / 2) / F * z, z])


@pytest.fixture
def plane():
    return _camera(), np.full((H, W), Z_PLANE)


def test_points_on_the_surface_are_seen(plane):
    cam, depth = plane
    rng = np.random.default_rng(0)
    uv = rng.uniform([-0.5, -0.5], [W - 0.5, H - 0.5], size=(200, 2))
    X = np.array([_pixel_point(u, v, Z_PLANE) for u, v in uv])
    for sampling in ("bilinear", "nearest", "bilinear_legacy"):
        for test in ("same_surface", "not_hidden"):
            assert seen_by(cam, X, depth, sampling=sampling, test=test).all(), (sampling, test)


def test_outside_behind_and_nan_are_not_seen(plane):
    cam, depth = plane
    X = np.array([_pixel_point(-0.6, 10, Z_PLANE), _pixel_point(10, H - 0.4, Z_PLANE), [0.0, 0.0, -1.0],
                  [np.nan, 0.0, 1.0], _pixel_point(-0.49, -0.49, Z_PLANE), _pixel_point(W - 0.51, H - 0.51, Z_PLANE)])
    for test in ("same_surface", "not_hidden"):
        assert seen_by(cam, X, depth, test=test).tolist() == [False, False, False, False, True, True]
    assert seen_by(cam, np.zeros((0, 3)), depth).shape == (0,)


def test_tolerance_is_relative_to_the_point_depth(plane):
    cam, depth = plane
    near = _pixel_point(12, 7, Z_PLANE * (1 - 0.9e-3))  # 0.9 per mille in front of the plane
    far = _pixel_point(12, 7, Z_PLANE * (1 + 1.5e-3))  # 1.5 per mille behind it
    X = np.array([near, far])
    assert seen_by(cam, X, depth, tolerance=1e-3).tolist() == [True, False]
    assert seen_by(cam, X, depth, tolerance=2e-3).tolist() == [True, True]
    # not_hidden: only what lies in front of the point hides it; a farther surface does not
    assert seen_by(cam, X, depth, tolerance=1e-3, test="not_hidden").tolist() == [True, False]
    assert seen_by(cam, X, np.full((H, W), Z_PLANE * 1.5), test="not_hidden").tolist() == [True, True]
    assert seen_by(cam, X, np.full((H, W), np.inf), test="not_hidden").all()
    assert not seen_by(cam, X, np.full((H, W), np.inf)).any()


def test_an_occluder_hides_what_is_behind_it(plane):
    cam, depth = plane
    depth = depth.copy()
    depth[10:20, 10:20] = 1.0  # a box face at 1 m in front of the plane
    X = np.array([_pixel_point(15, 15, Z_PLANE), _pixel_point(15, 15, 1.0), _pixel_point(30, 5, Z_PLANE)])
    for test in ("same_surface", "not_hidden"):
        assert seen_by(cam, X, depth, test=test).tolist() == [False, True, True]


def test_bilinear_falls_back_to_the_nearest_pixel_across_a_jump():
    """Between two surfaces 50 % apart the blend would invent a depth in between: the nearest
    pixel's depth is taken instead, so a point on either surface next to the edge is seen."""
    cam = _camera()
    depth = np.full((H, W), 2.0)
    depth[:, 20:] = 3.0
    X = np.array([_pixel_point(19.3, 10, 2.0), _pixel_point(19.7, 10, 3.0)])
    assert seen_by(cam, X, depth, jump=0.05).tolist() == [True, True]
    # with a jump threshold above the step the blend is used, and neither point matches it
    assert seen_by(cam, X, depth, jump=1.0).tolist() == [False, False]


def test_legacy_sampling_differs_only_beyond_the_last_pixel_centre():
    """The exports' old sampler ignores the neighbouring column beyond the last pixel centre."""
    cam = _camera()
    depth = np.linspace(2.0, 2.3, H)[:, None] * np.ones((1, W))  # a tilted plane: depth changes along v
    depth[:, W - 2] = 5.0  # a jump just inside the right edge
    X = np.array([_pixel_point(W - 0.7, 10.5, 0.5 * (depth[10, W - 1] + depth[11, W - 1]))])
    assert seen_by(cam, X, depth, tolerance=1e-4, sampling="bilinear_legacy").tolist() == [True]
    assert seen_by(cam, X, depth, tolerance=1e-4, sampling="bilinear").tolist() == [False]  # nearest row


def test_bad_arguments_are_refused(plane):
    cam, depth = plane
    with pytest.raises(ValueError, match="sampling must be one of"):
        seen_by(cam, np.zeros((1, 3)), depth, sampling="cubic")
    with pytest.raises(ValueError, match="test must be one of"):
        seen_by(cam, np.zeros((1, 3)), depth, test="visible")
    with pytest.raises(ValueError, match=r"depth must be \(30, 40\)"):
        seen_by(cam, np.zeros((1, 3)), depth[:-1])

"""Rectification (numpy/OpenCV only): equal rows, homographies, Middlebury disparity, occlusion and
discontinuity masks, image warping — against analytic scenes (a sphere in front of a wall)."""

from __future__ import annotations

import subprocess
import sys

import cv2
import numpy as np
import pytest

from generator.cameras.camera import PinholeCamera
from generator.cameras.rectify import (
    correspondence_errors,
    depth_from_disparity,
    disparity_from_depth,
    rectify_pair,
)
from generator.cameras.warp import valid_region, warp_image
from generator.truth.masks import discontinuity_mask
from generator.truth.stereo import nonocc_mask, occlusion_mask

# The analytic scene (world z up, metres): a wall y = WALL_Y facing the cameras, which stand near
# y = -1.2, and a sphere in front of it at the point all cameras look at.
WALL_Y = 0.25
SPHERE_C = np.array([0.0, 0.0, 0.0])
SPHERE_R = 0.08
TARGET = np.array([0.0, 0.0, 0.0])
W, H = 160, 120
# Different intrinsics: fx ≠ fy, off-centre principal points.
K_A = np.array([[150.0, 0.0, 86.3], [0.0, 155.0, 55.2], [0.0, 0.0, 1.0]])
K_B = np.array([[162.0, 0.0, 74.1], [0.0, 158.0, 66.7], [0.0, 0.0, 1.0]])
K_C = np.array([[156.0, 0.0, 81.0], [0.0, 151.0, 58.0], [0.0, 0.0, 1.0]])


def look_at(cid: str, C, K, target=TARGET, roll_deg: float = 0.0) -> PinholeCamera:
    """OpenCV camera at C looking at target (x right, y down, z forward; world z up), rolled."""
    C = np.asarray(C, float)
    z = target - C
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    r = np.radians(roll_deg)
    roll = np.array([[np.cos(r), -np.sin(r), 0], [np.sin(r), np.cos(r), 0], [0, 0, 1]])
    return PinholeCamera(cid, W, H, np.array(K, float), roll @ np.stack([x, y, z]), C)


# Convergent triplets: left and centre on a horizontal line, top above centre (issue 4, part 3).
TRIPLETS = {
    "narrow": {"baseline": 0.10, "left": (-0.05, -1.2, 0.01), "centre": (0.05, -1.2, 0.0), "top": (0.05, -1.2, 0.10)},
    "wide": {"baseline": 1.0, "left": (-0.5, -1.2, 0.02), "centre": (0.5, -1.2, 0.0), "top": (0.5, -1.18, 0.5)},
}


def triplet(kind: str) -> dict[str, PinholeCamera]:
    t = TRIPLETS[kind]
    return {"left": look_at("left", t["left"], K_A, roll_deg=2.0),
            "centre": look_at("centre", t["centre"], K_B, roll_deg=-1.5),
            "top": look_at("top", t["top"], K_C, roll_deg=1.0)}


def rays_world(cam: PinholeCamera, uv: np.ndarray | None = None) -> np.ndarray:
    """(N, 3) world directions of pixels (u, v) (all pixels, row-major, if None), scaled so that
    their camera z is 1 (so the ray parameter t is the depth)."""
    if uv is None:
        r = cam.pixel_rays_camera().reshape(-1, 3)
    else:
        r = np.hstack([uv, np.ones((len(uv), 1))]) @ np.linalg.inv(cam.K).T
    return r @ cam.R  # camera → world: R^T·r


def sphere_first_root(origin: np.ndarray, d: np.ndarray) -> np.ndarray:
    """(N,) smallest root t of |origin + t·d − S| = r (NaN if the line misses)."""
    oc = origin - SPHERE_C
    a = np.sum(d * d, axis=-1)
    b = np.sum(oc * d, axis=-1)
    c = np.sum(oc * oc, axis=-1) - SPHERE_R**2
    disc = b * b - a * c
    with np.errstate(invalid="ignore"):
        return np.where(disc >= 0, (-b - np.sqrt(disc)) / a, np.nan)


def cast(cam: PinholeCamera, uv: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Exact ground truth of the analytic scene: depth (N,) camera z and position (N, 3), world."""
    d = rays_world(cam, uv)
    t_wall = (WALL_Y - cam.C[1]) / d[:, 1]
    t_sph = sphere_first_root(np.broadcast_to(cam.C, d.shape), d)
    t = np.where(np.isfinite(t_sph) & (t_sph > 0), np.fmin(t_sph, t_wall), t_wall)
    return t, cam.C + t[:, None] * d


def truth(cam: PinholeCamera) -> tuple[np.ndarray, np.ndarray]:
    """(H, W) float32 depth and (H, W, 3) float32 position, as generator.truth.cast delivers them."""
    depth, pos = cast(cam)
    return depth.reshape(cam.height, cam.width).astype(np.float32), pos.reshape(cam.height, cam.width, 3).astype(
        np.float32)


def analytic_occluded(position: np.ndarray, other: PinholeCamera) -> np.ndarray:
    """(H, W) bool: the segment other.C → X meets the sphere before X, or X is outside other's image."""
    X = position.reshape(-1, 3).astype(np.float64)
    t1 = sphere_first_root(np.broadcast_to(other.C, X.shape), X - other.C)
    hidden = np.isfinite(t1) & (t1 > 1e-9) & (t1 < 1 - 1e-6)
    uv = other.project(X)
    outside = ((uv[:, 0] < -0.5) | (uv[:, 0] > other.width - 0.5) | (uv[:, 1] < -0.5)
               | (uv[:, 1] > other.height - 0.5))
    return (hidden | outside).reshape(position.shape[:2])


def random_points(n: int = 2000, seed: int = 0) -> np.ndarray:
    """(n, 3) world points around the object, in front of every camera."""
    rng = np.random.default_rng(seed)
    return rng.uniform([-0.4, -0.6, -0.3], [0.4, WALL_Y, 0.3], size=(n, 3))


def far_depth(pair) -> float:
    """Largest depth of the scene (the wall's corners) in the rectified cameras, metres."""
    return max(float(np.max(cast(cam)[0])) for cam in (pair.cam0, pair.cam1))


# ---------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("kind", ["narrow", "wide"])
@pytest.mark.parametrize("swap", [False, True])
def test_horizontal_pair_has_equal_rows_and_consistent_homographies(kind, swap):
    cams = triplet(kind)
    first, second = (cams["centre"], cams["left"]) if swap else (cams["left"], cams["centre"])
    pair = rectify_pair(first, second, "horizontal", name=kind)
    assert pair.first_is_cam0 is (not swap)
    assert pair.left.id == f"left_rect_{kind}" and pair.right.id == f"centre_rect_{kind}"
    assert abs(pair.baseline - np.linalg.norm(cams["centre"].C - cams["left"].C)) < 1e-12
    # Same R (a rotation), centres unchanged, same K except cx; the right centre is at +B along x.
    R = pair.R
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-12) and abs(np.linalg.det(R) - 1) < 1e-12
    assert np.array_equal(pair.left.R, pair.right.R)
    assert np.array_equal(pair.left.C, cams["left"].C) and np.array_equal(pair.right.C, cams["centre"].C)
    dK = pair.right.K - pair.left.K
    assert dK[0, 2] == pair.doffs and np.count_nonzero(dK) == (1 if pair.doffs else 0)
    assert pair.left.K[0, 0] == pair.left.K[1, 1] and pair.left.K[0, 1] == 0
    assert np.allclose(R @ (pair.right.C - pair.left.C), [pair.baseline, 0, 0], atol=1e-12)
    # The new z is the mean optical axis made orthogonal to the baseline (Fusiello).
    z = cams["left"].R[2] + cams["centre"].R[2]
    z -= (z @ R[0]) * R[0]
    assert np.allclose(R[2], z / np.linalg.norm(z), atol=1e-12)
    # No mirroring: the rectified x axis agrees with both original image x axes.
    assert R[0] @ cams["left"].R[0] > 0.5 and R[1] @ cams["left"].R[1] > 0.5

    X = random_points()
    x0, x1 = pair.left.project(X), pair.right.project(X)
    assert np.abs(x0[:, 1] - x1[:, 1]).max() < 1e-9  # equal rows (issue: ≤ 0.01 px)
    # Homographies: H·project_original(X) == project_rectified(X).
    for orig, rect, Hm in ((first, pair.first, pair.H1), (second, pair.second, pair.H2)):
        xo = np.hstack([orig.project(X), np.ones((len(X), 1))]) @ Hm.T
        assert np.abs(xo[:, :2] / xo[:, 2:] - rect.project(X)).max() < 1e-9
        assert Hm[2, 2] == 1.0
    # Middlebury: d = x_left − x_right = f·B/Z − doffs.
    Z = pair.left.world_to_camera(X)[:, 2]
    assert np.allclose(x0[:, 0] - x1[:, 0], pair.focal * pair.baseline / Z - pair.doffs, atol=1e-9)
    # With max_depth, every point closer has a positive disparity.
    zmax = float(Z.max())
    capped = rectify_pair(first, second, "horizontal", max_depth=zmax)
    d = capped.left.project(X)[:, 0] - capped.right.project(X)[:, 0]
    assert d.min() > -1e-9
    limit = pair.focal * pair.baseline / zmax  # doffs at which d = 0 at zmax
    assert abs(capped.doffs - min(pair.doffs, limit)) < 1e-9
    if pair.doffs > limit:  # the windows moved: d = 0 exactly at zmax
        assert abs(d[np.argmax(Z)]) < 1e-9 and abs(capped.zero_disparity_depth - zmax) < 1e-9
    else:
        assert np.array_equal(capped.left.K, pair.left.K)


def test_default_keeps_mean_focal_and_centres_on_the_warped_images():
    cams = triplet("wide")
    pair = rectify_pair(cams["left"], cams["centre"])
    f_mean = np.mean([150.0, 155.0, 162.0, 158.0])
    assert pair.focal == f_mean and pair.size == (W, H)
    # The centre of each image's warped bounding box lands on the rectified image centre.
    for orig, Hm in ((cams["left"], pair.H1), (cams["centre"], pair.H2)):
        q = cv2.perspectiveTransform(np.array([[[-0.5, -0.5], [W - 0.5, -0.5], [W - 0.5, H - 0.5], [-0.5, H - 0.5]]]),
                                     Hm)[0]
        assert abs((q[:, 0].min() + q[:, 0].max()) / 2 - (W - 1) / 2) < 1e-9
    # Wide convergent pair: the windows follow the images, so doffs ≈ f·B/Z at convergence.
    # Wide convergent pair: the windows follow the images, so doffs is of the order of f·B/Z at
    # the convergence point (d ≈ 0 there).
    f_b_over_z = pair.focal * pair.baseline / np.linalg.norm(TARGET - (cams["left"].C + cams["centre"].C) / 2)
    assert 0.7 < pair.doffs / f_b_over_z < 1.3


@pytest.mark.parametrize("kind", ["narrow", "wide"])
def test_alpha_zero_fills_and_alpha_one_contains(kind):
    cams = triplet(kind)
    corners = np.array([[[-0.5, -0.5], [W - 0.5, -0.5], [W - 0.5, H - 0.5], [-0.5, H - 0.5]]])
    fill = rectify_pair(cams["left"], cams["centre"], alpha=0.0)
    for Hm in (fill.H1, fill.H2):
        assert valid_region(Hm, (W, H), fill.size).all()  # every rectified pixel shows its image
    fit = rectify_pair(cams["left"], cams["centre"], alpha=1.0)
    touches = []
    for Hm in (fit.H1, fit.H2):
        q = cv2.perspectiveTransform(corners, Hm)[0]
        assert q[:, 0].min() >= -0.5 - 1e-9 and q[:, 0].max() <= W - 0.5 + 1e-9
        assert q[:, 1].min() >= -0.5 - 1e-9 and q[:, 1].max() <= H - 0.5 + 1e-9
        touches.append(min(q[:, 0].min() + 0.5, W - 0.5 - q[:, 0].max(), q[:, 1].min() + 0.5,
                           H - 0.5 - q[:, 1].max()))
    assert min(touches) < 1e-9  # tight: the window is no larger than needed
    assert fit.focal < fill.focal
    half = rectify_pair(cams["left"], cams["centre"], alpha=0.5)
    assert abs(half.focal - (fit.focal + fill.focal) / 2) < 1e-9


@pytest.mark.parametrize("kind", ["narrow", "wide"])
def test_disparity_truth_maps_left_pixels_to_the_same_point(kind):
    cams = triplet(kind)
    probe = rectify_pair(cams["left"], cams["centre"])
    pair = rectify_pair(cams["left"], cams["centre"], max_depth=far_depth(probe) * 1.01)
    depth0, pos0 = truth(pair.left)
    depth1, pos1 = truth(pair.right)
    disp0 = pair.depth_to_disparity(depth0)
    assert disp0.dtype == np.float32 and np.isfinite(disp0).all() and disp0.min() > 0  # positive, Middlebury
    occ = analytic_occluded(pos0, pair.right)
    nonocc = ~occ
    assert nonocc.mean() > 0.5
    # Cast the right camera exactly at (u − d, v): it hits the left pixel's point.
    v, u = np.mgrid[0:H, 0:W].astype(np.float64)
    uv1 = np.stack([u - disp0, v], axis=-1)[nonocc]
    _, X1 = cast(pair.right, uv1)
    back = pair.left.project(X1)
    err = np.linalg.norm(back - np.stack([u, v], axis=-1)[nonocc], axis=1)
    assert err.max() < 0.05  # issue: ≤ 0.05 px
    # The same check from the discrete truth maps (what the pipeline will run on rendered truth).
    errs = correspondence_errors(pair, pos0, disp0, pos1, valid=nonocc)
    assert np.nanmax(np.abs(errs["across"])) < 0.01  # equal rows, ≤ 0.01 px
    assert np.nanmax(np.abs(errs["along"])) < 0.05
    point = errs["point"][nonocc & ~discontinuity_mask(depth0)]
    assert np.isfinite(point).mean() > 0.97 and np.nanmax(point) < 0.05
    # Depth back from disparity (Middlebury Z = f·B/(d + doffs)).
    Z = depth_from_disparity(disp0, pair.left.K, pair.baseline, pair.doffs)
    assert np.abs(Z / depth0 - 1).max() < 1e-6
    # disp1 from the right camera's depth: right pixel (u, v) ↔ left (u + d, v).
    disp1 = pair.depth_to_disparity(depth1)
    occ1 = analytic_occluded(pos1, pair.left)
    x0 = pair.left.project(pos1.reshape(-1, 3)).reshape(H, W, 2)
    assert np.abs((x0[..., 0] - u - disp1)[~occ1]).max() < 0.05


@pytest.mark.parametrize("kind", ["narrow", "wide"])
def test_vertical_pair_has_equal_columns_and_positive_disparity(kind):
    cams = triplet(kind)
    pair = rectify_pair(cams["centre"], cams["top"], "vertical", name="v")
    assert pair.first_is_cam0 is False and pair.top.id == "top_rect_v" and pair.bottom.id == "centre_rect_v"
    with pytest.raises(AttributeError):
        pair.left
    assert np.allclose(pair.R @ (pair.bottom.C - pair.top.C), [0, pair.baseline, 0], atol=1e-12)
    dK = pair.bottom.K - pair.top.K
    assert dK[1, 2] == pair.doffs and np.count_nonzero(dK) <= 1
    X = random_points(seed=1)
    x0, x1 = pair.top.project(X), pair.bottom.project(X)
    assert np.abs(x0[:, 0] - x1[:, 0]).max() < 1e-9  # equal columns
    Z = pair.top.world_to_camera(X)[:, 2]
    assert np.allclose(x0[:, 1] - x1[:, 1], pair.focal * pair.baseline / Z - pair.doffs, atol=1e-9)
    for orig, rect, Hm in ((cams["centre"], pair.first, pair.H1), (cams["top"], pair.second, pair.H2)):
        xo = np.hstack([orig.project(X), np.ones((len(X), 1))]) @ Hm.T
        assert np.abs(xo[:, :2] / xo[:, 2:] - rect.project(X)).max() < 1e-9
    # Ground truth: d = y_top − y_bottom > 0, top pixel (u, v) ↔ bottom pixel (u, v − d).
    capped = rectify_pair(cams["centre"], cams["top"], "vertical", max_depth=far_depth(pair) * 1.01)
    depth0, pos0 = truth(capped.top)
    disp0 = capped.depth_to_disparity(depth0)
    assert disp0.min() > 0
    nonocc = ~analytic_occluded(pos0, capped.bottom)
    v, u = np.mgrid[0:H, 0:W].astype(np.float64)
    _, X1 = cast(capped.bottom, np.stack([u, v - disp0], axis=-1)[nonocc])
    err = np.linalg.norm(capped.top.project(X1) - np.stack([u, v], axis=-1)[nonocc], axis=1)
    assert err.max() < 0.05
    errs = correspondence_errors(capped, pos0, disp0, valid=nonocc)
    assert np.nanmax(np.abs(errs["across"])) < 0.01 and np.nanmax(np.abs(errs["along"])) < 0.05


def test_occlusion_mask_matches_an_analytic_ray_test():
    cams = triplet("wide")
    pair = rectify_pair(cams["left"], cams["centre"])
    depth0, pos0 = truth(pair.left)
    depth1, pos1 = truth(pair.right)
    expected = analytic_occluded(pos0, pair.right)
    got = occlusion_mask(pos0, pair.left, pair.right, depth1)
    # Occluded: the wall behind the sphere's right-hand side, the sphere's own far side, and what
    # the right image does not cover.
    assert 300 < expected.sum() < 0.5 * expected.size
    uv = pair.right.project(pos0.reshape(-1, 3)).reshape(H, W, 2)
    inside = (uv[..., 0] >= -0.5) & (uv[..., 0] <= W - 0.5) & (uv[..., 1] >= -0.5) & (uv[..., 1] <= H - 0.5)
    assert (expected & inside).sum() > 100 and (expected & ~inside).sum() > 100
    # Agreement except within one pixel of an occluding contour: of the analytic occlusion
    # boundary in the left image, or of a depth discontinuity where the point lands in the right.
    e8 = expected.astype(np.uint8)
    kernel = np.ones((3, 3), np.uint8)
    boundary = cv2.dilate(e8, kernel) != cv2.erode(e8, kernel)
    edge1 = discontinuity_mask(depth1, width=1)
    iu = np.clip(np.rint(uv[..., 0]).astype(int), 0, W - 1)
    iv = np.clip(np.rint(uv[..., 1]).astype(int), 0, H - 1)
    near_contour = boundary | (inside & edge1[iv, iu])
    wrong = got != expected
    assert not (wrong & ~near_contour).any()
    assert wrong.sum() <= 0.2 * boundary.sum()
    # Nearest sampling misses no occlusion away from contours, but calls some sloping sphere
    # points hidden (the nearest pixel's depth is off by up to half a pixel's slope).
    near = occlusion_mask(pos0, pair.left, pair.right, depth1, sampling="nearest")
    assert not (expected & ~near & ~near_contour).any() and (near & ~expected & ~near_contour).any()
    # Background has no occlusion.
    pos_bg = pos0.copy()
    pos_bg[:10] = np.nan
    assert not occlusion_mask(pos_bg, pair.left, pair.right, depth1)[:10].any()
    # Middlebury mask0nocc: 255 non-occluded, 128 occluded, 0 no ground truth.
    disp = pair.depth_to_disparity(np.where(np.isfinite(pos_bg).all(-1), depth0, np.inf))
    m = nonocc_mask(disp, got)
    assert set(np.unique(m)) == {0, 128, 255} and (m[:10] == 0).all() and ((m == 128) == (got & (m > 0))).all()


def test_disparity_from_depth_exact_values():
    K = np.array([[500.0, 0, 10], [0, 400.0, 20], [0, 0, 1]])
    depth = np.array([[2.0, 1.0], [np.inf, np.nan]], np.float32)
    d = disparity_from_depth(depth, K, 0.1, 5.0)
    assert d.dtype == np.float32 and d[0, 0] == 20.0 and d[0, 1] == 45.0 and np.isinf(d[1]).all()
    dv = disparity_from_depth(depth, K, 0.1, 5.0, axis="vertical")  # uses fy
    assert dv[0, 0] == 15.0 and dv[0, 1] == 35.0
    assert disparity_from_depth(depth, 500.0, 0.1, 0.0)[0, 0] == 25.0
    Z = depth_from_disparity(d, K, 0.1, 5.0)
    assert Z[0, 0] == 2.0 and np.isinf(Z[1]).all()
    with pytest.raises(ValueError, match="axis"):
        disparity_from_depth(depth, K, 0.1, 5.0, axis="diagonal")


def test_discontinuity_mask_band():
    depth = np.ones((6, 10))
    depth[:, 5:] = 2.0  # a 100 % jump between columns 4 and 5
    assert np.array_equal(np.flatnonzero(discontinuity_mask(depth, width=0)[0]), [4, 5])
    assert np.array_equal(np.flatnonzero(discontinuity_mask(depth, width=2)[0]), [2, 3, 4, 5, 6, 7])
    depth[:, 5:] = 1.005  # 0.5 %: under the default 1 %
    assert not discontinuity_mask(depth).any()
    assert discontinuity_mask(depth, threshold=0.004, width=0)[:, 4:6].all()
    depth[:, 5:] = np.inf  # object / background edge
    assert np.array_equal(np.flatnonzero(discontinuity_mask(depth, width=1)[3]), [3, 4, 5, 6])
    # A slanted plane (1.0 … 1.09 m, 1 % steps of under 1 %) has none.
    assert not discontinuity_mask(np.tile(1.0 + 0.0099 * np.arange(10), (4, 1))).any()
    # Nor a steep one, seen at low resolution: 10 % steps, all explained by the slope (1/Z affine).
    steep = 1.0 / (1.0 - 0.05 * np.arange(12))
    assert not discontinuity_mask(np.tile(steep, (4, 1))).any()
    steep[6:] *= 1.2  # and a real 20 % jump on it is still found
    assert np.flatnonzero(discontinuity_mask(np.tile(steep, (4, 1)), width=0)[0]).tolist() == [5, 6]


def _dots_image(centres: np.ndarray, sigma: float = 0.9) -> np.ndarray:
    """(H, W) float64: Gaussian dots integrated over each pixel (a rendered-like image)."""
    from math import erf, sqrt

    verf = np.vectorize(erf)
    img = np.zeros((H, W))
    edges_u, edges_v = np.arange(W + 1) - 0.5, np.arange(H + 1) - 0.5
    for cu, cv in centres:
        gu = np.diff(0.5 * verf((edges_u - cu) / (sqrt(2) * sigma)))
        gv = np.diff(0.5 * verf((edges_v - cv) / (sqrt(2) * sigma)))
        img += np.outer(gv, gu)
    return img


def _dot_positions(Hm: np.ndarray, n: int, seed: int, margin: int = 9, spacing: float = 18) -> np.ndarray:
    """(n, 2) sub-pixel dot centres in the original image, apart and landing inside after Hm."""
    rng = np.random.default_rng(seed)
    pts: list[np.ndarray] = []
    while len(pts) < n:
        p = rng.uniform([margin, margin], [W - margin, H - margin])
        q = cv2.perspectiveTransform(p[None, None], Hm)[0, 0]
        if (margin < q[0] < W - margin and margin < q[1] < H - margin
                and all(np.linalg.norm(p - o) > spacing for o in pts)):
            pts.append(p)
    return np.array(pts)


@pytest.mark.parametrize("kind,which", [("narrow", "H1"), ("narrow", "H2"), ("wide", "H1")])
def test_warp_image_moves_dots_where_the_homography_says(kind, which):
    cams = triplet(kind)
    pair = rectify_pair(cams["left"], cams["centre"])
    Hm = getattr(pair, which)
    pts = _dot_positions(Hm, 10, seed=0)
    img = _dots_image(pts, sigma=1.2)
    out = warp_image(img.astype(np.float32), Hm, pair.size)
    assert out.shape == (H, W) and out.dtype == np.float32
    r = 7
    for q in cv2.perspectiveTransform(pts[None], Hm)[0]:
        u0, v0 = np.rint(q).astype(int)
        win = out[v0 - r : v0 + r + 1, u0 - r : u0 + r + 1].astype(np.float64)
        vv, uu = np.mgrid[v0 - r : v0 + r + 1, u0 - r : u0 + r + 1]
        centroid = np.array([(win * uu).sum(), (win * vv).sum()]) / win.sum()
        # 0.05 px: bilinear resampling (OpenCV quantises positions to 1/32 px) and the centroid's
        # own sampling bias; a half-pixel convention error would show as ≥ 0.4 px.
        assert np.linalg.norm(centroid - q) < 0.05


@pytest.mark.parametrize("kind", ["narrow", "wide"])
def test_warp_image_reproduces_a_ramp_exactly(kind):
    # A ramp image (value = u, or v): bilinear warping gives back H^-1's coordinates, up to
    # OpenCV's 1/32 px position quantisation — the pixel-centre convention, exactly.
    cams = triplet(kind)
    pair = rectify_pair(cams["left"], cams["centre"])
    v, u = np.mgrid[0:H, 0:W].astype(np.float64)
    for Hm in (pair.H1, pair.H2):
        src = cv2.perspectiveTransform(np.stack([u, v], -1).reshape(1, -1, 2), np.linalg.inv(Hm))[0].reshape(H, W, 2)
        inner = (src[..., 0] > 0) & (src[..., 0] < W - 1) & (src[..., 1] > 0) & (src[..., 1] < H - 1)
        assert inner.mean() > 0.6
        for i, ramp in enumerate((u, v)):
            warped = warp_image(ramp, Hm, pair.size, border_value=np.nan)
            assert np.abs(warped - src[..., i])[inner].max() <= 1 / 64 + 1e-6
            assert np.isnan(warped[~valid_region(Hm, (W, H), pair.size)]).all()


def test_warp_image_dtypes_and_channels():
    cams = triplet("narrow")
    pair = rectify_pair(cams["left"], cams["centre"])
    rng = np.random.default_rng(4)
    rgb = rng.integers(0, 256, (H, W, 3), dtype=np.uint8)
    assert warp_image(rgb, pair.H1, pair.size).shape == (H, W, 3)
    five = rng.random((H, W, 5)).astype(np.float32)
    out5 = warp_image(five, pair.H1, pair.size)
    assert out5.shape == (H, W, 5)
    assert np.array_equal(out5[..., 4], warp_image(five[..., 4], pair.H1, pair.size))
    assert warp_image(five[..., :1], pair.H1, pair.size).shape == (H, W, 1)
    labels = rng.integers(0, 70000, (H, W)).astype(np.uint32)
    lab = warp_image(labels, pair.H1, pair.size, interpolation="nearest")
    assert lab.dtype == np.uint32 and set(np.unique(lab)) <= set(np.unique(labels)) | {0}
    mask = np.zeros((H, W), bool)
    mask[40:80, 50:110] = True
    wm = warp_image(mask, pair.H1, pair.size, interpolation="nearest")
    assert wm.dtype == np.bool_ and 0.8 < wm.sum() / mask.sum() < 1.25
    with pytest.raises(ValueError, match="interpolation"):
        warp_image(rgb, pair.H1, pair.size, interpolation="area")


def test_opencv_matrices():
    cams = triplet("wide")
    pair = rectify_pair(cams["centre"], cams["left"])  # swapped: cam0 is still the left one
    cv = pair.opencv()
    X = random_points(200, seed=5)
    Xr = pair.cam0.world_to_camera(X)  # points in cam0's rectified frame
    for P, cam in ((cv["P1"], pair.cam0), (cv["P2"], pair.cam1)):
        x = np.hstack([Xr, np.ones((len(X), 1))]) @ P.T
        assert np.abs(x[:, :2] / x[:, 2:] - cam.project(X)).max() < 1e-9
    assert abs(cv["P2"][0, 3] / pair.focal + pair.baseline) < 1e-12  # Tx = −B
    # R1/R2 (original camera frame → rectified): H = K_rect·R_k·K^-1.
    Hk = pair.cam0.K @ cv["R1"] @ np.linalg.inv(cams["left"].K)
    assert np.allclose(Hk / Hk[2, 2], pair.H_cam0, atol=1e-12)
    # Q: (x0, y, d, 1) → the point in cam0's rectified frame.
    x0, x1 = pair.cam0.project(X), pair.cam1.project(X)
    h = np.column_stack([x0, x0[:, 0] - x1[:, 0], np.ones(len(X))]) @ cv["Q"].T
    assert np.abs(h[:, :3] / h[:, 3:] - Xr).max() < 1e-9
    # OpenCV's own stereoRectify puts its x axis along the same baseline.
    left, right = cams["left"], cams["centre"]
    Rrel = right.R @ left.R.T
    T = right.t - Rrel @ left.t
    R1, *_ = cv2.stereoRectify(left.K, np.zeros((5, 1)), right.K, np.zeros((5, 1)), (W, H), Rrel, T.reshape(3, 1))
    assert np.allclose((R1 @ left.R)[0], pair.R[0], atol=1e-9)
    info = pair.to_json()
    assert info["cam0"] == "left_rect_centre_left" and info["doffs"] == pair.doffs


def test_invalid_pairs():
    cams = triplet("narrow")
    with pytest.raises(ValueError, match="centre"):
        rectify_pair(cams["left"], cams["left"])
    with pytest.raises(ValueError, match="vertical pair"):
        rectify_pair(cams["centre"], cams["top"], "horizontal")
    with pytest.raises(ValueError, match="alpha"):
        rectify_pair(cams["left"], cams["centre"], alpha=1.5)
    with pytest.raises(ValueError, match="axis"):
        rectify_pair(cams["left"], cams["centre"], "diagonal")


def test_rectify_does_not_import_mitsuba():
    code = "import sys, generator.cameras.rectify; print('mitsuba' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False"]

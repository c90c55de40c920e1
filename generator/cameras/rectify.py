"""Rectification of a camera pair to the stereo normal case, and its ground truth (numpy/OpenCV only).

Conventions (docs/conventions.md): camera frame x right, y down, z forward; OpenCV pixels,
(0, 0) the centre of the top-left pixel; ``x ~ K R [I | -C] X`` with ``R`` world→camera.

Construction (Fusiello, Trucco & Verri 2000, "A compact algorithm for rectification of stereo
pairs", MVA 12:16–22): both rectified cameras keep their centres and share one rotation
``R_rect`` and one focal length ``f``:

- horizontal pair: the new x axis is the baseline, from the left centre to the right one; the
  new z axis is the mean of the two old optical axes made orthogonal to x; y = z × x;
- vertical pair: the new y axis is the baseline, from the top centre to the bottom one (image y
  points down); z as above, orthogonal to y; x = y × z.

The baseline is oriented along the mean of the old image x (or y) axes, so the rectified
images are neither mirrored nor turned upside down. That fixes which camera is **cam0** — the
*left* (horizontal) or *top* (vertical) one — and **cam1** — the *right* or *bottom* one — and
with it the sign of the disparity (Middlebury 2014):

- horizontal: ``d = x0 − x1`` (columns, pixels), rows equal;
- vertical:   ``d = y0 − y1`` (rows, pixels), columns equal.

A point at depth ``Z`` (camera z, the same in both rectified cameras since they share R) then
has ``d = f·B/Z − doffs`` with ``doffs = c1 − c0`` the difference of the principal points
along the baseline (cx for horizontal, cy for vertical), i.e. ``Z = f·B/(d + doffs)`` as in
Middlebury's calib.txt. Proof (horizontal; vertical with x → y): in the common rectified frame
cam1's centre is cam0's plus ``B·e_x``, so ``x0 = f·X/Z + cx0`` and ``x1 = f·(X − B)/Z + cx1``,
``x0 − x1 = f·B/Z + cx0 − cx1``.

The homography of camera i maps its original OpenCV pixel coordinates to rectified ones,
``x_rect ~ H_i·x_orig`` with ``H_i = K_rect_i·R_rect·R_i^T·K_i^-1`` (a pure rotation about the
centre, so no parallax; Hartley & Zisserman, 2nd ed., eq. 8.8 / result 8.13). OpenCV's
``warpPerspective`` uses the same pixel-centre convention (integers are pixel centres), so H
is given to it unchanged (:func:`generator.cameras.warp.warp_image`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from generator.cameras.camera import PinholeCamera
from generator.raster import bilinear_cell, cell_corners, sample_image

Axis = Literal["horizontal", "vertical"]
AXES: tuple[str, ...] = ("horizontal", "vertical")

# Largest angle, degrees, between the baseline and the mean image axis that `axis` names:
# beyond it the pair is much closer to the other kind (say, a "horizontal" pair stacked
# vertically) and the rectified images would be turned by more than this.
MAX_AXIS_ANGLE_DEG = 60.0


def _axis_index(axis: str) -> int:
    if axis not in AXES:
        raise ValueError(f"axis must be one of {list(AXES)}, got {axis!r}")
    return AXES.index(axis)


@dataclass(frozen=True, eq=False)
class RectifiedPair:
    """Two rectified cameras and how they relate to the originals.

    Attributes
    ----------
    axis : "horizontal" | "vertical"
        Along which image axis the baseline runs (disparity along x or along y).
    name : str
        The pair's name, used in the rectified cameras' ids ``<original id>_rect_<name>``.
    first, second : PinholeCamera
        The rectified versions of the ``first`` and ``second`` cameras given to
        :func:`rectify_pair`: same centres C, common rotation ``R`` (world→camera), the same
        focal length; their K differ only in the principal point coordinate along the baseline
        (cx for horizontal, cy for vertical).
    H1, H2 : (3, 3) float64
        Homographies original pixels → rectified pixels (OpenCV pixels, homogeneous,
        normalised so that ``H[2, 2] == 1``) of ``first`` and ``second``.
    baseline : float
        |C2 − C1|, metres.
    first_is_cam0 : bool
        True when ``first`` is the left (horizontal) or top (vertical) camera, cam0.
    rotation1, rotation2 : (3, 3) float64
        ``R_rect·R_i^T``: original camera frame → rectified camera frame of ``first`` and
        ``second`` (OpenCV's R1/R2; ``H_i = K_rect_i·rotation_i·K_i^-1``).
    """

    axis: Axis
    name: str
    first: PinholeCamera
    second: PinholeCamera
    H1: np.ndarray
    H2: np.ndarray
    baseline: float
    first_is_cam0: bool
    rotation1: np.ndarray
    rotation2: np.ndarray

    @classmethod
    def of_rectified(cls, first: PinholeCamera, second: PinholeCamera, axis: Axis, name: str) -> RectifiedPair:
        """Two cameras already in the stereo normal case along ``axis`` (same R and focal lengths,
        ``second``'s centre on ``first``'s x or y axis; the caller checks): the pair with identity
        homographies and rotations, cam0 the one on the − side of the baseline axis."""
        a = _axis_index(axis)
        along = float((first.R @ (second.C - first.C))[a])  # second's centre in first's frame
        eye = np.eye(3)
        return cls(axis, name, first, second, eye, eye.copy(), float(np.linalg.norm(second.C - first.C)),
                   along > 0, eye.copy(), eye.copy())

    # -- which one is which ------------------------------------------------------------------
    @property
    def cam0(self) -> PinholeCamera:
        """The left (horizontal) or top (vertical) rectified camera; Middlebury's cam0/im0."""
        return self.first if self.first_is_cam0 else self.second

    @property
    def cam1(self) -> PinholeCamera:
        """The right (horizontal) or bottom (vertical) rectified camera; Middlebury's cam1/im1."""
        return self.second if self.first_is_cam0 else self.first

    @property
    def H_cam0(self) -> np.ndarray:
        """(3, 3) float64 homography original → rectified pixels of cam0."""
        return self.H1 if self.first_is_cam0 else self.H2

    @property
    def H_cam1(self) -> np.ndarray:
        """(3, 3) float64 homography original → rectified pixels of cam1."""
        return self.H2 if self.first_is_cam0 else self.H1

    def _named(self, axis: str, cam: PinholeCamera, role: str) -> PinholeCamera:
        if self.axis != axis:
            raise AttributeError(f"a {self.axis} pair has no {role} camera; use cam0/cam1")
        return cam

    @property
    def left(self) -> PinholeCamera:
        return self._named("horizontal", self.cam0, "left")

    @property
    def right(self) -> PinholeCamera:
        return self._named("horizontal", self.cam1, "right")

    @property
    def top(self) -> PinholeCamera:
        return self._named("vertical", self.cam0, "top")

    @property
    def bottom(self) -> PinholeCamera:
        return self._named("vertical", self.cam1, "bottom")

    # -- geometry ------------------------------------------------------------------------------
    @property
    def R(self) -> np.ndarray:
        """(3, 3) float64 world→camera rotation shared by both rectified cameras."""
        return self.first.R

    @property
    def focal(self) -> float:
        """Common focal length f of the rectified cameras, pixels."""
        return float(self.first.K[0, 0])

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) of both rectified images, pixels."""
        return self.first.width, self.first.height

    @property
    def doffs(self) -> float:
        """Middlebury doffs, pixels: ``cx1 − cx0`` (horizontal) or ``cy1 − cy0`` (vertical)."""
        i = _axis_index(self.axis)  # K[0, 2] for horizontal, K[1, 2] for vertical
        return float(self.cam1.K[i, 2] - self.cam0.K[i, 2])

    @property
    def zero_disparity_depth(self) -> float:
        """Depth Z (metres) at which d = 0, ``f·B/doffs``; +inf when doffs ≤ 0 (d > 0 for every Z)."""
        return self.focal * self.baseline / self.doffs if self.doffs > 0 else float("inf")

    def depth_to_disparity(self, depth: np.ndarray) -> np.ndarray:
        """:func:`disparity_from_depth` for this pair: (H, W) float32 disparity of either camera's depth."""
        return disparity_from_depth(depth, self.cam0.K, self.baseline, self.doffs, axis=self.axis)

    def opencv(self) -> dict[str, np.ndarray]:
        """The pair in ``cv2.stereoRectify``'s terms, cam0 as OpenCV's camera 1.

        Returns
        -------
        dict
            ``R1``, ``R2`` : (3, 3) rotations original camera frame → rectified camera frame;
            ``P1``, ``P2`` : (3, 4) projections of points given in cam0's rectified frame
            (metres), ``P2 = K1_rect [I | −B·e]`` with e the baseline axis, so for a
            horizontal pair ``P2[0, 3] = Tx·f`` with ``Tx = −B``;
            ``Q`` : (4, 4) horizontal pairs only: ``[x0, y, d, 1] → [X, Y, Z, W]`` with the
            point ``(X, Y, Z)/W`` in cam0's rectified frame (OpenCV's Q with
            ``cx1 − cx2 = −doffs``).
        """
        a = _axis_index(self.axis)
        out = {}
        rotations = (self.rotation1, self.rotation2) if self.first_is_cam0 else (self.rotation2, self.rotation1)
        for k, (rect, rot) in enumerate(((self.cam0, rotations[0]), (self.cam1, rotations[1])), start=1):
            out[f"R{k}"] = rot
            t = np.zeros(3)
            if k == 2:
                t[a] = -self.baseline
            out[f"P{k}"] = rect.K @ np.hstack([np.eye(3), t[:, None]])
        if self.axis == "horizontal":
            f, cx0, cy = self.focal, float(self.cam0.K[0, 2]), float(self.cam0.K[1, 2])
            Tx = -self.baseline
            # OpenCV calib3d docs: Q = [[1,0,0,-cx1],[0,1,0,-cy],[0,0,0,f],[0,0,-1/Tx,(cx1-cx2)/Tx]].
            out["Q"] = np.array([[1.0, 0, 0, -cx0], [0, 1, 0, -cy], [0, 0, 0, f],
                                 [0, 0, -1.0 / Tx, -self.doffs / Tx]])
        return out

    def to_json(self) -> dict:
        """Plain data describing the pair (for ``rectified/<name>.json`` next to the camera files)."""
        return {
            "name": self.name,
            "axis": self.axis,
            "cam0": self.cam0.id,
            "cam1": self.cam1.id,
            "first": self.first.id,
            "second": self.second.id,
            "H": {self.first.id: (self.H1 + 0.0).tolist(), self.second.id: (self.H2 + 0.0).tolist()},
            "baseline": self.baseline,
            "focal": self.focal,
            "doffs": self.doffs,
            "width": self.size[0],
            "height": self.size[1],
            "conventions": {
                "cam0": "left (horizontal) or top (vertical)",
                "disparity": ("d = x0 - x1 (columns, rows equal)" if self.axis == "horizontal"
                              else "d = y0 - y1 (rows, columns equal)") + ", pixels, positive in front",
                "depth": "Z = focal * baseline / (d + doffs), metres",
                "doffs": "cx1 - cx0" if self.axis == "horizontal" else "cy1 - cy0",
                "H": "x_rect ~ H x_original, OpenCV pixels ((0, 0) = centre of the top-left pixel)",
            },
        }


def _normalised_corners(cam: PinholeCamera, R_rect: np.ndarray) -> np.ndarray:
    """(4, 2) float64: the original image's outer corners (TL, TR, BR, BL, at ±0.5 px beyond the
    corner pixel centres) seen through the rectified rotation, as ``(X/Z, Y/Z)`` (f = 1, no offset)."""
    W, H = cam.width, cam.height
    px = np.array([[-0.5, -0.5, 1.0], [W - 0.5, -0.5, 1.0], [W - 0.5, H - 0.5, 1.0], [-0.5, H - 0.5, 1.0]])
    # pixel → original camera ray (K^-1) → world (R^T) → rectified camera (R_rect); row-vector form.
    rays = px @ np.ascontiguousarray(np.linalg.inv(cam.K).T) @ cam.R @ np.ascontiguousarray(R_rect.T)
    if np.any(rays[:, 2] <= 1e-9):
        raise ValueError(f"camera {cam.id!r}: its image reaches behind the rectified image plane "
                         "(the cameras look too far apart to rectify)")
    return rays[:, :2] / rays[:, 2:3]


def _boxes(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Outer and inner axis-aligned boxes ``[[xmin, xmax], [ymin, ymax]]`` of a warped image.

    ``q`` (4, 2): corners TL, TR, BR, BL of a convex quadrilateral (a homography keeps lines
    straight, so the corners bound it). The outer box is its bounding box; the inner one
    ``[max(TL.x, BL.x), min(TR.x, BR.x)] × [max(TL.y, TR.y), min(BL.y, BR.y)]`` lies inside it
    (every edge's coordinate across the edge stays between its end points' values).
    """
    TL, TR, BR, BL = q
    outer = np.array([[q[:, 0].min(), q[:, 0].max()], [q[:, 1].min(), q[:, 1].max()]])
    inner = np.array([[max(TL[0], BL[0]), min(TR[0], BR[0])], [max(TL[1], TR[1]), min(BL[1], BR[1])]])
    return outer, inner


def rectify_pair(first: PinholeCamera, second: PinholeCamera, axis: Axis = "horizontal",
                 alpha: float | None = None, *, name: str | None = None, max_depth: float | None = None,
                 size: tuple[int, int] | None = None) -> RectifiedPair:
    """Rectify two pinhole cameras to the stereo normal case (Fusiello et al. 2000).

    Parameters
    ----------
    first, second : PinholeCamera
        The original cameras (any K, including off-centre principal points and fx ≠ fy; no
        distortion). Their order does not matter: the result says which one is left/top.
    axis : "horizontal" | "vertical"
        "horizontal": equal rows, disparity along x, cam0 the left camera;
        "vertical": equal columns, disparity along y, cam0 the top camera. The baseline must
        lie within 60° of the cameras' mean image x (resp. y) axis.
    alpha : float in [0, 1] or None
        What the rectified images, which keep the originals' size, show. Every original image
        warps to a quadrilateral; its "outer" box is the bounding box, its "inner" box an
        axis-aligned rectangle inside it. Along the baseline each camera uses its own boxes;
        across it (rows for horizontal) both share one: the union of the outer boxes and the
        intersection of the inner boxes. As in ``cv2.stereoRectify``:

        - ``alpha = 0``: f is chosen so that the window fits inside the inner boxes — every
          rectified pixel shows its own original image (no invalid border);
        - ``alpha = 1``: f is chosen so that the window contains the outer boxes — every
          original pixel is kept (invalid borders);
        - between: f and the window centres are interpolated linearly.
        - ``None`` (default): the focal length is the mean of fx and fy of both originals (the
          pixel scale is kept) and each window is centred on its outer box (the union).
    name : str, optional
        The pair's name; rectified ids are ``<original id>_rect_<name>``. Default
        ``<first id>_<second id>``.
    max_depth : float, optional
        Largest depth of interest, metres. Without it each window is centred on its own warped
        image, so d = 0 near where the optical axes converge and d < 0 behind. With it, when
        needed, both principal points along the baseline move (by half the amount each, in
        opposite directions) until ``doffs = f·B/max_depth``, so that ``d = f·B/Z − doffs > 0``
        for every ``Z < max_depth``.
    size : (width, height), optional
        Size of both rectified images, pixels; default the first camera's.

    Returns
    -------
    RectifiedPair
        Rectified cameras (centres unchanged, common R and f, K differing only in the
        principal point along the baseline), homographies H1/H2 (original → rectified OpenCV
        pixels), the baseline (metres) and which camera is cam0 (left/top). Two cameras already
        in the normal case (same R, same K with fx = fy, baseline along ``axis``; e.g. a
        distance sweep's rig) keep R and K exactly and get H = I, with ``alpha=None``.
    """
    a = _axis_index(axis)  # 0: baseline along x, 1: along y
    B, R_rect, first_is_cam0 = _common_rotation(first, second, a)
    width, height = size if size is not None else (first.width, first.height)
    extent = (float(width), float(height))
    f, p_first, p_second, p_across = _rectified_intrinsics(first, second, R_rect, a, alpha, extent)
    if max_depth is not None:
        p_first, p_second = _cap_doffs(p_first, p_second, first_is_cam0, f * B, max_depth)
    # Already rectified (a parallel rig): the construction gives R, f and the principal points back
    # up to round-off, and doffs = 0 is below any cap; take them exactly, so that H = I.
    identity = alpha is None and (width, height) == (first.width, first.height) and _normal_case(first, second, a)
    if identity:
        R_rect, f = first.R.copy(), float(first.K[0, 0])
        p_first = p_second = float(first.K[a, 2])
        p_across = float(first.K[1 - a, 2])

    pair_name = name if name is not None else f"{first.id}_{second.id}"
    cams, Hs, rots = [], [], []
    for cam, p in ((first, p_first), (second, p_second)):
        K = np.array([[f, 0.0, 0.0], [0.0, f, 0.0], [0.0, 0.0, 1.0]])
        K[a, 2], K[1 - a, 2] = p, p_across
        R_orig_to_rect = np.eye(3) if identity else R_rect @ cam.R.T
        H = np.eye(3) if identity else K @ R_orig_to_rect @ np.linalg.inv(cam.K)  # x_rect ~ K_rect·R_rect·R^T·K^-1·x
        if abs(H[2, 2]) > 1e-12:
            H = H / H[2, 2]
        cams.append(PinholeCamera(f"{cam.id}_rect_{pair_name}", int(width), int(height), K, R_rect.copy(),
                                  np.asarray(cam.C, float).copy()))
        Hs.append(H)
        rots.append(R_orig_to_rect)
    return RectifiedPair(axis, pair_name, cams[0], cams[1], Hs[0], Hs[1], B, bool(first_is_cam0), rots[0], rots[1])


def _normal_case(first: PinholeCamera, second: PinholeCamera, a: int) -> bool:
    """The two cameras are already in the stereo normal case along image axis ``a``: the same R,
    the same K with fx = fy and no skew, the same size, and the baseline along ``a`` (to 1e-12)."""
    K = np.asarray(first.K)
    if not (np.array_equal(first.R, second.R) and np.array_equal(K, second.K) and K[0, 0] == K[1, 1]
            and K[0, 1] == 0 and (first.width, first.height) == (second.width, second.height)):
        return False
    b = first.R @ (np.asarray(second.C, float) - np.asarray(first.C, float))
    return bool(np.abs(np.delete(b, a)).max() <= 1e-12 * np.linalg.norm(b))


def _common_rotation(first: PinholeCamera, second: PinholeCamera, a: int) -> tuple[float, np.ndarray, bool]:
    """(baseline B (metres), R_rect (3, 3) world→rectified camera, whether ``first`` is cam0) of
    the Fusiello construction; ``a`` is the baseline's image axis (0 x, 1 y)."""
    C1, C2 = np.asarray(first.C, float), np.asarray(second.C, float)
    B = float(np.linalg.norm(C2 - C1))
    if not B > 0:
        raise ValueError(f"cameras {first.id!r} and {second.id!r} share their centre: no baseline to rectify")
    e = (C2 - C1) / B
    # Orient the baseline along the mean of the old image x (y) axes: cam0 is then on the
    # negative side (left, or top since image y points down), so d = x0 − x1 > 0 in front.
    mean_axis = first.R[a] + second.R[a]
    cos = float(e @ mean_axis) / max(float(np.linalg.norm(mean_axis)), 1e-300)
    if abs(cos) < np.cos(np.radians(MAX_AXIS_ANGLE_DEG)):
        raise ValueError(f"cameras {first.id!r}, {second.id!r}: the baseline is "
                         f"{np.degrees(np.arccos(min(abs(cos), 1.0))):.1f}° from the image's "
                         f"{'xy'[a]} axis; is this a {AXES[1 - a]} pair?")
    first_is_cam0 = cos > 0
    if not first_is_cam0:
        e = -e
    # New z: the mean old optical axis, orthogonalised against the baseline. Fusiello et al.
    # take y = k × x with k the first camera's old z, then z = x × y = k − (k·x)·x; k = the
    # mean of both old axes treats the two cameras alike.
    z = first.R[2] + second.R[2]
    z = z - (z @ e) * e
    if np.linalg.norm(z) < 1e-6:
        raise ValueError(f"cameras {first.id!r}, {second.id!r}: the baseline runs along the viewing direction")
    z /= np.linalg.norm(z)
    if a == 0:
        x_axis = e
        y_axis = np.cross(z, x_axis)  # right-handed: x × y = z
    else:
        y_axis = e
        x_axis = np.cross(y_axis, z)
    return B, np.stack([x_axis, y_axis, z]), bool(first_is_cam0)


def _rectified_intrinsics(first: PinholeCamera, second: PinholeCamera, R_rect: np.ndarray, a: int,
                          alpha: float | None, extent: tuple[float, float]) -> tuple[float, float, float, float]:
    """(f, principal point along the baseline of ``first``, of ``second``, the shared one across
    it), pixels: the windows of :func:`rectify_pair`'s ``alpha`` over images of ``extent`` =
    (width, height) pixels (edges at −0.5 and W − 0.5)."""
    c = 1 - a  # the other image axis, shared by both rectified cameras
    outer1, inner1 = _boxes(_normalised_corners(first, R_rect))
    outer2, inner2 = _boxes(_normalised_corners(second, R_rect))
    # Along the baseline: each camera's own boxes; across: union of outers, intersection of inners.
    along_out = [outer1[a], outer2[a]]
    along_in = [inner1[a], inner2[a]]
    across_out = np.array([min(outer1[c, 0], outer2[c, 0]), max(outer1[c, 1], outer2[c, 1])])
    across_in = np.array([max(inner1[c, 0], inner2[c, 0]), min(inner1[c, 1], inner2[c, 1])])

    def centre(box):
        return 0.5 * (box[0] + box[1])

    if alpha is None:
        f = float(np.mean([first.K[0, 0], first.K[1, 1], second.K[0, 0], second.K[1, 1]]))
        m_along = [centre(b) for b in along_out]
        m_across = centre(across_out)
    else:
        alpha = float(alpha)
        if not 0.0 <= alpha <= 1.0:
            raise ValueError(f"alpha must be in [0, 1] or None, got {alpha}")
        widths_in = [b[1] - b[0] for b in along_in] + [across_in[1] - across_in[0]]
        if min(widths_in) <= 0:
            raise ValueError(f"cameras {first.id!r}, {second.id!r}: the warped images have no common "
                             f"{'rows' if a == 0 else 'columns'}; nothing to rectify")
        widths_out = [b[1] - b[0] for b in along_out] + [across_out[1] - across_out[0]]
        extents = [extent[a], extent[a], extent[c]]
        f_fill = max(n / w for n, w in zip(extents, widths_in))  # window inside every inner box
        f_fit = min(n / w for n, w in zip(extents, widths_out))  # window around every outer box
        f = (1 - alpha) * f_fill + alpha * f_fit
        m_along = [(1 - alpha) * centre(bi) + alpha * centre(bo) for bi, bo in zip(along_in, along_out)]
        m_across = (1 - alpha) * centre(across_in) + alpha * centre(across_out)
    # Principal point: the box centre (normalised m) lands on the window centre (n − 1)/2, since
    # pixel = f·m + p for a rectified camera.
    p_first, p_second = ((extent[a] - 1) / 2 - f * m for m in m_along)
    return f, p_first, p_second, (extent[c] - 1) / 2 - f * m_across


def _cap_doffs(p_first: float, p_second: float, first_is_cam0: bool, fB: float,
               max_depth: float) -> tuple[float, float]:
    """The principal points along the baseline (first, second), pixels, moved apart by half the
    excess each so that ``doffs = p1 − p0 ≤ f·B/max_depth`` (``fB`` = f·B, pixel·metres)."""
    if not max_depth > 0:
        raise ValueError(f"max_depth must be > 0 metres, got {max_depth}")
    p0, p1 = (p_first, p_second) if first_is_cam0 else (p_second, p_first)
    limit = fB / max_depth  # d = f·B/Z − doffs ≥ 0 for Z ≤ max_depth iff doffs ≤ f·B/max_depth
    excess = (p1 - p0) - limit
    if excess > 0:
        p0, p1 = p0 + excess / 2, p1 - excess / 2
    return (p0, p1) if first_is_cam0 else (p1, p0)


# -- ground truth on the rectified cameras --------------------------------------------------------


def correspondence_errors(pair: RectifiedPair, position0: np.ndarray, disparity0: np.ndarray,
                          position1: np.ndarray | None = None, valid: np.ndarray | None = None,
                          jump: float = 0.05) -> dict[str, np.ndarray]:
    """How well cam0's disparity ground truth agrees with the geometry (the issue's checks).

    For each valid cam0 pixel x0 with 3D point X (``position0``) and disparity d, the partner is
    x1 = x0 − d·e (e the baseline axis: (1, 0) horizontal, (0, 1) vertical).

    Parameters
    ----------
    pair : RectifiedPair
    position0 : (H, W, 3) float, metres, world; cam0's ground-truth points (NaN where none)
    disparity0 : (H, W) float, pixels; cam0's disparity (+inf where none)
    position1 : (H, W, 3) float, optional; cam1's ground-truth points
    valid : (H, W) bool, optional; pixels to check (e.g. non-occluded, off discontinuities);
        default where both position0 and disparity0 are finite

    Returns
    -------
    dict of (H, W) float64 arrays, pixels, NaN where not checked:
        ``across``: cam1 projection of X minus x0, across the baseline (rows for horizontal;
        equal rows means 0);
        ``along``: cam1 projection of X minus x1, along the baseline;
        ``point`` (with ``position1``): distance in cam1 pixels between the projection of X and
        that of cam1's ground-truth point interpolated bilinearly at x1 — NaN where x1 lies
        outside the outer pixel centres, or the four cam1 pixels around it do not all have a
        surface or straddle a depth discontinuity (cam1 depths more than ``jump`` apart,
        relative), since interpolating there would mix two surfaces.
    """
    a = _axis_index(pair.axis)
    c = 1 - a
    cam1 = pair.cam1
    P0 = np.asarray(position0, dtype=np.float64)
    d = np.asarray(disparity0, dtype=np.float64)
    Hh, W = d.shape
    ok = np.isfinite(P0).all(axis=-1) & np.isfinite(d)
    if valid is not None:
        ok &= np.asarray(valid, dtype=bool)
    v, u = np.mgrid[0:Hh, 0:W].astype(np.float64)
    x0 = np.stack([u, v], axis=-1)[ok]  # (N, 2)
    x1 = x0.copy()
    x1[:, a] -= d[ok]
    proj = cam1.project(P0[ok])
    out = {}
    for key, val in (("across", proj[:, c] - x0[:, c]), ("along", proj[:, a] - x1[:, a])):
        m = np.full((Hh, W), np.nan)
        m[ok] = val
        out[key] = m
    if position1 is not None:
        P1 = np.asarray(position1, dtype=np.float64)
        # between the outer pixel centres only: beyond them bilinear sampling would hold the edge value
        inside = (x1[:, 0] >= 0) & (x1[:, 0] <= cam1.width - 1) & (x1[:, 1] >= 0) & (x1[:, 1] <= cam1.height - 1)
        dist = np.full(len(x1), np.nan)
        if inside.any():
            uu, vv = x1[inside, 0], x1[inside, 1]
            # bilinear only: the nearest-pixel fallback of _sample would hide a wrong partner
            X1 = sample_image(P1, uu, vv, "bilinear")
            corners = np.stack(cell_corners(P1, bilinear_cell(uu, vv, cam1.width, cam1.height)), axis=1)  # (n, 4, 3)
            with np.errstate(invalid="ignore"):
                z = (corners - cam1.C) @ cam1.R[2]  # their depths in cam1
                smooth = np.isfinite(z).all(axis=1) & (z.max(axis=1) <= z.min(axis=1) * (1 + jump))
                dd = np.linalg.norm(cam1.project(X1) - proj[inside], axis=1)
            dist[np.flatnonzero(inside)] = np.where(smooth, dd, np.nan)
        m = np.full((Hh, W), np.nan)
        m[ok] = dist
        out["point"] = m
    return out


def disparity_from_depth(depth: np.ndarray, K_rect: np.ndarray | float, baseline: float, doffs: float,
                         axis: Axis = "horizontal", dtype: type = np.float32) -> np.ndarray:
    """Middlebury disparity of a rectified camera's ground-truth depth.

    With both rectified cameras sharing R and f, a point at depth Z lies at
    ``x0 − x1 = f·B/Z + (c0 − c1)`` (module docstring), so we store
    ``d = f·B/Z − doffs`` with ``doffs = c1 − c0``, i.e. ``Z = f·B/(d + doffs)`` as
    Middlebury's calib.txt says. The depth is the same in both rectified cameras, so this gives
    cam0's map (disp0: pixel (u, v) of cam0 ↔ (u − d, v) of cam1, horizontal; (u, v − d)
    vertical) from cam0's depth and cam1's (disp1: cam1 pixel (u, v) ↔ cam0 (u + d, v), or
    (u, v + d)) from cam1's.

    Parameters
    ----------
    depth : (H, W) float, metres, camera z of a rectified camera; +inf (or NaN, ≤ 0) where none
    K_rect : (3, 3) float64 or float
        The rectified camera's K (fx used for horizontal, fy for vertical), or f itself, pixels.
    baseline : float, metres
    doffs : float, pixels: ``cx1 − cx0`` (horizontal) or ``cy1 − cy0`` (vertical)
    axis : "horizontal" | "vertical"
    dtype : float32 (the stored disparity.exr) or float64 (scoring against float64 input)

    Returns
    -------
    (H, W) ``dtype``, pixels, d = x0 − x1 (horizontal) or y0 − y1 (vertical); +inf where no
    surface (Middlebury PFM's "unknown").
    """
    a = _axis_index(axis)
    f = float(K_rect) if np.ndim(K_rect) == 0 else float(np.asarray(K_rect)[a, a])
    Z = np.asarray(depth, dtype=np.float64)
    ok = np.isfinite(Z) & (Z > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        d = np.where(ok, f * baseline / Z - doffs, np.inf)
    return d.astype(dtype)


def depth_from_disparity(disparity: np.ndarray, K_rect: np.ndarray | float, baseline: float, doffs: float,
                         axis: Axis = "horizontal") -> np.ndarray:
    """(H, W) float64 depth, metres: ``Z = f·B/(d + doffs)`` (Middlebury); +inf where d is not
    finite or ``d + doffs ≤ 0``. Arguments as :func:`disparity_from_depth`."""
    a = _axis_index(axis)
    f = float(K_rect) if np.ndim(K_rect) == 0 else float(np.asarray(K_rect)[a, a])
    dd = np.asarray(disparity, dtype=np.float64) + doffs
    ok = np.isfinite(dd) & (dd > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(ok, f * baseline / dd, np.inf)

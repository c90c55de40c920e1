"""Pair geometry: baseline, distances, angles, base-to-height ratios, GSD and σ_Z of camera pairs.

numpy only (no renderer). Frames and units follow docs/conventions.md: world right-handed,
z up, metres; camera frame x right, y down, z forward; ``R`` rotates world into camera.

Two seed papers define the quantities (the planners that reproduce their acquisitions are in
:mod:`generator.cameras.networks`, the binned tables and their files in
:mod:`generator.cameras.pair_tables`):

- [W] the acquisition-guideline paper ("Image acquisition and model selection for multi-view
  stereo", ../shared/seeds/001_...): eq. (3) ``σ_Z = p·Z²/(f·B)·σ_d`` (stereo normal case)
  and Table 1's ground sampling distance ``P = p·D/f``.
- [J] the texture-photogrammetry accuracy study (Jennings & Black, ../shared/seeds/003_...):
  Section IV's camera angle and three base-to-height ratios (Fig. 6).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass

import numpy as np

from generator.cameras.camera import PinholeCamera
from generator.errors import UserError
from generator.geometry3d import angle_deg, reject, unit_vector

SIGMA_D_PX_DEFAULT = 1.0 / 3.0  # [W] Section 3.1: "approximate the measurement precision ... to 1/3 pixels"


def _focal_px(cam: PinholeCamera) -> float:
    return 0.5 * (float(cam.K[0, 0]) + float(cam.K[1, 1]))


def nominal_focal_px(focal_mm: float | None, pixel_pitch_um: float | None) -> float | None:
    """f / p as a dimensionless pixel count (focal length in mm, pitch in µm), or None."""
    if focal_mm is None and pixel_pitch_um is None:
        return None
    if focal_mm is None or pixel_pitch_um is None:
        raise UserError("give both focal_mm and pixel_pitch_um, or neither (then f_px comes from K)")
    if not (focal_mm > 0 and pixel_pitch_um > 0):
        raise UserError(f"focal_mm and pixel_pitch_um must be > 0, got {focal_mm} and {pixel_pitch_um}")
    return (focal_mm * 1e-3) / (pixel_pitch_um * 1e-6)



def depth_precision(depth_m, baseline_m, focal_px, sigma_d_px=SIGMA_D_PX_DEFAULT):
    """Expected depth precision of a stereo pair, [W] eq. (3): ``σ_Z = p·Z²/(f·B)·σ_d``.

    With ``f_px = f/p`` (focal length in pixels) this is ``σ_Z = Z²/(f_px·B)·σ_d``, which is
    the form used here: lengths in metres, σ_d in pixels.

    Parameters
    ----------
    depth_m : float or array, metres
        Z, the depth of the point (stereo normal case: the same in both cameras).
    baseline_m : float or array, metres
    focal_px : float or array, pixels
    sigma_d_px : float or array, pixels
        Precision of the disparity (image) measurement; [W] Section 3.1 uses 1/3 px.

    Returns
    -------
    sigma_z : float or array, metres
    """
    return np.asarray(depth_m, float) ** 2 / (np.asarray(focal_px, float) * np.asarray(baseline_m, float)) \
        * np.asarray(sigma_d_px, float)



@dataclass(frozen=True)
class PairGeometry:
    """The geometry of one camera pair looking at one target point.

    Lengths in metres, angles in degrees, ratios dimensionless. ``a``/``b`` are the two cameras.
    """

    camera_a: str
    camera_b: str
    baseline_m: float
    """B = |C_b − C_a|."""
    distance_a_m: float
    """|C_a − T|: range from camera a to the target."""
    distance_b_m: float
    distance_m: float
    """Mean of the two ranges — [J]'s "height" of the simple ratio."""
    depth_a_m: float
    """Target depth in camera a (camera z)."""
    depth_b_m: float
    depth_m: float
    """Mean target depth: the Z of eq. (3) and of the GSD."""
    intersection_angle_deg: float
    """Angle at the target between the rays to the two camera centres."""
    camera_angle_deg: float
    """Angle between the two optical (principal) axes — [J]'s software definition."""
    bh_simple: float
    bh_surface: float
    bh_camera: float
    focal_px: float
    """f_px used for GSD and σ_Z: focal_mm/pixel_pitch if given, else the mean of K's fx, fy."""
    gsd_a_m: float
    """Ground sampling distance at the target in camera a: depth_a/f_px (m per pixel)."""
    gsd_b_m: float
    gsd_m: float
    """depth_m / f_px (m per pixel) — [W] Table 1's P = p·D/f."""
    sigma_d_px: float
    sigma_z_m: float
    """[W] eq. (3): depth_m² / (f_px·B) · σ_d."""
    in_view_a: bool
    """The target is in front of camera a and projects inside its image."""
    in_view_b: bool
    normal_source: str
    """"given" or "bisector" (the surface normal used by ``bh_surface``)."""

    def as_dict(self) -> dict:
        return asdict(self)


#: Units of the table columns, written next to the JSON rows.
PAIR_UNITS: dict[str, str] = {
    "baseline_m": "m", "distance_a_m": "m", "distance_b_m": "m", "distance_m": "m",
    "depth_a_m": "m (camera z)", "depth_b_m": "m (camera z)", "depth_m": "m (camera z)",
    "intersection_angle_deg": "deg", "camera_angle_deg": "deg",
    "bh_simple": "1", "bh_surface": "1", "bh_camera": "1", "focal_px": "px",
    "gsd_a_m": "m/px", "gsd_b_m": "m/px", "gsd_m": "m/px", "sigma_d_px": "px", "sigma_z_m": "m",
}


def _in_view(cam: PinholeCamera, X: np.ndarray) -> bool:
    if cam.world_to_camera(X[None])[0, 2] <= 0:
        return False
    u, v = cam.project(X[None])[0]
    return bool(-0.5 <= u <= cam.width - 0.5 and -0.5 <= v <= cam.height - 0.5)


def base_to_height_ratios(C_a, C_b, target, surface_normal=None) -> tuple[float, float, float, str]:
    """The three base-to-height ratios of [J] Section IV and Fig. 6.

    Let ``b = C_b − C_a`` (the base), ``h_i = C_i − T`` (target to camera ``i``), ``n`` the
    unit surface normal at the target T.

    - **simple** — [J]: "the simplest approach uses the distance between camera stations as
      the base and the average distance from the surface center to the camera stations as the
      height": ``|b| / mean(|h_a|, |h_b|)``.
    - **surface** — [J]: "considers only the height component perpendicular to the base and
      only the base component parallel to the surface": base ``b_s = b − (b·n) n``;
      height ``mean_i |h_i − (h_i·ĝ) ĝ|`` with ``ĝ = b_s/|b_s|``; ratio ``|b_s| / height``
      (0 when the base is along the normal). When the cameras and the normal lie in one
      plane (the 2-D drawing of Fig. 6) the height is the component of ``h_i`` along ``n``.
    - **camera** — [J]: "considers only the height component perpendicular to the line
      between cameras": ``|b| / mean_i |h_i − (h_i·b̂) b̂|``. Both terms equal the distance
      from T to the line through the cameras. A staggered pair (T on that line) gives +inf.

    Parameters
    ----------
    C_a, C_b, target : (3,) float, metres, world frame
    surface_normal : (3,) float, world frame, optional
        Not given: the unit bisector of the directions from T to the two cameras (a surface
        facing the pair), reported as ``"bisector"``; NaN surface ratio for cameras exactly
        opposite each other (no bisector).

    Returns
    -------
    (simple, surface, camera, normal_source) : (float, float, float, str)
    """
    C_a, C_b, T = (np.asarray(v, dtype=float).reshape(3) for v in (C_a, C_b, target))
    b = C_b - C_a
    h_a, h_b = C_a - T, C_b - T
    B = float(np.linalg.norm(b))
    simple = B / (0.5 * (np.linalg.norm(h_a) + np.linalg.norm(h_b)))

    if surface_normal is None:
        bisector = unit_vector(h_a, "camera a - target") + unit_vector(h_b, "camera b - target")
        source = "bisector"
        # Cameras on opposite sides of the target have no bisector: the ratio is undefined.
        n = bisector / np.linalg.norm(bisector) if np.linalg.norm(bisector) > 1e-12 else None
    else:
        n = unit_vector(surface_normal, "surface_normal")
        source = "given"
    b_s = reject(b, n) if n is not None else None
    B_s = float(np.linalg.norm(b_s)) if b_s is not None else math.nan
    if b_s is None:
        surface = math.nan
    elif B_s <= 1e-15 * max(B, 1.0):
        surface = 0.0
    else:
        g = b_s / B_s
        H_s = 0.5 * (np.linalg.norm(reject(h_a, g)) + np.linalg.norm(reject(h_b, g)))
        surface = B_s / H_s if H_s > 0 else math.inf

    if B == 0.0:
        camera = 0.0
    else:
        bh = b / B
        H_c = 0.5 * (np.linalg.norm(reject(h_a, bh)) + np.linalg.norm(reject(h_b, bh)))
        camera = B / H_c if H_c > 1e-15 * B else math.inf
    return float(simple), float(surface), float(camera), source


def pair_geometry(cam_a: PinholeCamera, cam_b: PinholeCamera, target, surface_normal=None,
                  pixel_pitch_um: float | None = None, focal_mm: float | None = None,
                  sigma_d_px: float = SIGMA_D_PX_DEFAULT) -> PairGeometry:
    """Baseline, distances, angles, base-to-height ratios, GSD and σ_Z of a camera pair.

    Definitions (T = target, C = camera centre, z = optical axis = third row of R):

    - baseline ``B = |C_b − C_a|``; distances ``|C_i − T|`` and their mean; depths
      ``z_i · (T − C_i)`` (camera z) and their mean ``Z``;
    - intersection angle: angle at T between ``C_a − T`` and ``C_b − T`` ([W]'s α; [J]'s
      "included angle between the two rays from the surface center", which [J] calls more
      appropriate);
    - camera angle: angle between the optical axes ``z_a`` and ``z_b`` — [J]: "The software
      used here measures camera angle by the angle between the two principle axes of the
      images used" (the definition behind [J]'s Tables 2 and 3);
    - base-to-height ratios: see :func:`base_to_height_ratios`;
    - GSD: ``Z_i / f_px`` metres per pixel at the target ([W] Table 1: ``P = p·D/f``);
    - σ_Z: [W] eq. (3), ``σ_Z = p·Z²/(f·B)·σ_d = Z²/(f_px·B)·σ_d`` with the mean depth Z.
      Exact for the stereo normal case; an approximation for convergent pairs.

    Parameters
    ----------
    cam_a, cam_b : PinholeCamera
    target : (3,) float, metres, world frame
        The surface point (or the object's centre) the pair is evaluated at.
    surface_normal : (3,) float, world frame, optional
        For the surface base-to-height ratio; default the bisector of the two rays.
    pixel_pitch_um : float, micrometres, optional
    focal_mm : float, millimetres, optional
        Both given: ``f_px = focal/pitch``; neither: ``f_px`` is the mean of the two cameras'
        ``(fx + fy)/2`` from K.
    sigma_d_px : float, pixels
        Disparity precision for σ_Z; default 1/3 px ([W] Section 3.1).

    Returns
    -------
    PairGeometry
    """
    T = np.asarray(target, dtype=float).reshape(3)
    h_a, h_b = cam_a.C - T, cam_b.C - T
    B = float(np.linalg.norm(cam_b.C - cam_a.C))
    dist_a, dist_b = float(np.linalg.norm(h_a)), float(np.linalg.norm(h_b))
    depth_a = float(cam_a.world_to_camera(T[None])[0, 2])
    depth_b = float(cam_b.world_to_camera(T[None])[0, 2])
    depth = 0.5 * (depth_a + depth_b)
    simple, surface, camera, source = base_to_height_ratios(cam_a.C, cam_b.C, T, surface_normal)
    f_px = nominal_focal_px(focal_mm, pixel_pitch_um)
    if f_px is None:
        f_px = 0.5 * (_focal_px(cam_a) + _focal_px(cam_b))
    sigma_z = float(depth_precision(depth, B, f_px, sigma_d_px)) if B > 0 else math.inf
    return PairGeometry(
        camera_a=cam_a.id, camera_b=cam_b.id, baseline_m=B,
        distance_a_m=dist_a, distance_b_m=dist_b, distance_m=0.5 * (dist_a + dist_b),
        depth_a_m=depth_a, depth_b_m=depth_b, depth_m=depth,
        intersection_angle_deg=angle_deg(h_a, h_b),
        camera_angle_deg=angle_deg(cam_a.R[2], cam_b.R[2]),
        bh_simple=simple, bh_surface=surface, bh_camera=camera,
        focal_px=float(f_px), gsd_a_m=depth_a / f_px, gsd_b_m=depth_b / f_px, gsd_m=depth / f_px,
        sigma_d_px=float(sigma_d_px), sigma_z_m=sigma_z,
        in_view_a=_in_view(cam_a, T), in_view_b=_in_view(cam_b, T), normal_source=source,
    )




def pair_table(cameras: Mapping[str, PinholeCamera] | Sequence[PinholeCamera], target, surface_normal=None,
               pixel_pitch_um: float | None = None, focal_mm: float | None = None,
               sigma_d_px: float = SIGMA_D_PX_DEFAULT) -> list[PairGeometry]:
    """:func:`pair_geometry` for every unordered pair of ``cameras``, in their order (a before b).

    Parameters
    ----------
    cameras : dict id → PinholeCamera, or a sequence of PinholeCamera
    target, surface_normal, pixel_pitch_um, focal_mm, sigma_d_px
        As in :func:`pair_geometry`.

    Returns
    -------
    rows : list of PairGeometry, ``n·(n−1)/2`` of them
    """
    cams = list(cameras.values()) if isinstance(cameras, Mapping) else list(cameras)
    return [pair_geometry(a, b, target, surface_normal, pixel_pitch_um, focal_mm, sigma_d_px)
            for a, b in itertools.combinations(cams, 2)]

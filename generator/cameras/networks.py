"""Camera-network geometry: pair tables, baseline and distance sweeps, "one panorama each step".

numpy only (no renderer). Frames and units follow docs/conventions.md: world right-handed,
z up, metres; camera frame x right, y down, z forward; ``R`` rotates world into camera.

Two seed papers define the quantities:

- [W] the acquisition-guideline paper ("Image acquisition and model selection for multi-view
  stereo", ../shared/seeds/001_...): eq. (3) ``σ_Z = p·Z²/(f·B)·σ_d`` (stereo normal case),
  Table 1 (a 7.5 cm rig, 8 mm lens, 3.45 µm pixels, IDS 2280 5 MP, at 0.70–1.39 m), Table 2
  (9 stereo models at baselines 48.65–671.62 mm from one base image, cameras on a circle
  around the object) and Section 3 / Table 3, "One panorama each step",
  ``Z = sqrt(3·f·B·σ_Z/p)`` with "B … base line (step size)".
- [J] the texture-photogrammetry accuracy study (Jennings & Black, ../shared/seeds/003_...):
  Section IV's camera angle and three base-to-height ratios (Fig. 6) and the bins of its
  Tables 2 and 3 (camera angle 0–15–30–45–>45°, base-to-height 0–0.1–0.3–0.5–1.0–>1.0).

Note on the seed's table numbers: in [W] the *distance* sweep is Table 1 and the *baseline*
sweep is Table 2.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Literal

import numpy as np

from generator.cameras.camera import PinholeCamera
from generator.errors import UserError
from generator.io import atomic_write_text

# ---------------------------------------------------------------------------------------------
# The seed's tables, as published (decimal commas turned into points).

#: [W] Table 1, "Best fitting sphere": distance D (m), intersection angle α (deg), ground
#: sampling distance P (mm), measured σ_Z (mm) and the σ_d (px) the paper derives from it with
#: eq. (3). Rig: B = 7.5 cm, f = 8 mm, p = 3.45 µm (IDS 2280, 5 MP).
SEED_TABLE1_SPHERE: dict[str, tuple[float, ...]] = {
    "distance_m": (0.70, 0.80, 0.89, 0.99, 1.11, 1.25, 1.39),
    "alpha_deg": (6.13, 5.39, 4.79, 4.33, 3.88, 3.44, 3.09),
    "gsd_mm": (0.30, 0.34, 0.39, 0.43, 0.48, 0.54, 0.60),
    "sigma_z_mm": (0.39, 0.46, 0.51, 0.62, 0.76, 1.06, 1.35),
    "sigma_d_px": (0.14, 0.13, 0.11, 0.11, 0.11, 0.12, 0.12),
}
#: [W] Table 1, "Best fitting plane" (same columns and rig).
SEED_TABLE1_PLANE: dict[str, tuple[float, ...]] = {
    "distance_m": (0.76, 0.86, 0.96, 1.05, 1.18, 1.32, 1.46),
    "alpha_deg": (5.62, 4.99, 4.46, 4.08, 3.65, 3.25, 2.93),
    "gsd_mm": (0.33, 0.37, 0.41, 0.45, 0.51, 0.57, 0.63),
    "sigma_z_mm": (0.45, 0.52, 0.66, 0.76, 1.00, 1.26, 1.58),
    "sigma_d_px": (0.13, 0.12, 0.12, 0.12, 0.13, 0.13, 0.13),
}
#: [W] Table 2: baseline B (mm) and intersection angle α (deg) of the 9 stereo models of the
#: "Testy" circle (46 images, Nikon D7000). α follows 2·atan(B / (2·0.81 m)) to within 0.2°,
#: the symmetric-pair relation at a constant distance of about 0.81 m.
SEED_TABLE2: dict[str, tuple[float, ...]] = {
    "baseline_mm": (48.65, 128.90, 221.87, 292.32, 394.71, 446.50, 543.75, 609.87, 671.62),
    "alpha_deg": (3.43, 9.09, 15.62, 20.49, 27.38, 30.80, 37.18, 41.31, 45.18),
}

#: [W] Section 2.1: the rig of Table 1.
RIG_BASELINE_M = 0.075
RIG_FOCAL_MM = 8.0
RIG_PIXEL_PITCH_UM = 3.45
RIG_RESOLUTION = (2448, 2048)  # IDS UI-2280, 5 MP (width, height)

#: [J] Tables 2 and 3: bin edges (lower edge inclusive; the last bin is open).
CAMERA_ANGLE_EDGES_DEG: tuple[float, ...] = (0.0, 15.0, 30.0, 45.0, math.inf)
BASE_TO_HEIGHT_EDGES: tuple[float, ...] = (0.0, 0.1, 0.3, 0.5, 1.0, math.inf)

SIGMA_D_PX_DEFAULT = 1.0 / 3.0  # [W] Section 3.1: "approximate the measurement precision ... to 1/3 pixels"


# ---------------------------------------------------------------------------------------------
# Small vector helpers.


def _unit(v, what: str = "vector") -> np.ndarray:
    v = np.asarray(v, dtype=float).reshape(3)
    n = float(np.linalg.norm(v))
    if not np.isfinite(n) or n == 0.0:
        raise UserError(f"{what} must be a non-zero finite 3-vector, got {v.tolist()}")
    return v / n


def _angle_deg(u: np.ndarray, v: np.ndarray) -> float:
    """Angle between two 3-vectors in degrees (atan2 form: accurate near 0° and 180°)."""
    return math.degrees(math.atan2(float(np.linalg.norm(np.cross(u, v))), float(np.dot(u, v))))


def _reject(v: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """The component of ``v`` perpendicular to the unit ``direction``."""
    return v - float(np.dot(v, direction)) * direction


def _rotation(axis: np.ndarray, angle_rad: float) -> np.ndarray:
    """(3, 3) rotation by ``angle_rad`` about unit ``axis`` (right-hand rule), Rodrigues' formula."""
    k = _unit(axis, "rotation axis")
    Kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle_rad) * Kx + (1.0 - math.cos(angle_rad)) * Kx @ Kx


def look_at(C, target, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """World→camera rotation of a camera at ``C`` looking at ``target``.

    Parameters
    ----------
    C, target : (3,) float, metres, world frame
    up : (3,) float, world frame
        Image "up" (camera −y) is the component of ``up`` perpendicular to the view.

    Returns
    -------
    R : (3, 3) float64
        Rows: camera x (right), y (down), z (forward) in world coordinates — the same
        construction as ``config.Pose.world_to_camera``.
    """
    z = _unit(np.subtract(target, C), "viewing direction (target - centre)")
    x = np.cross(z, np.asarray(up, dtype=float))
    if np.linalg.norm(x) < 1e-12:
        raise UserError(f"the viewing direction {z.tolist()} is parallel to up {list(up)}; give another up")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return np.stack([x, y, z])


def _digits(n: int) -> int:
    return len(str(max(n - 1, 0)))


def _ids(prefix: str, n: int) -> list[str]:
    """``prefix`` + index, zero-padded to the width of the largest index (so ids sort)."""
    w = _digits(n)
    return [f"{prefix}{i:0{w}d}" for i in range(n)]


def _focal_px(cam: PinholeCamera) -> float:
    return 0.5 * (float(cam.K[0, 0]) + float(cam.K[1, 1]))


def _nominal_focal_px(focal_mm: float | None, pixel_pitch_um: float | None) -> float | None:
    """f / p as a dimensionless pixel count (focal length in mm, pitch in µm), or None."""
    if focal_mm is None and pixel_pitch_um is None:
        return None
    if focal_mm is None or pixel_pitch_um is None:
        raise UserError("give both focal_mm and pixel_pitch_um, or neither (then f_px comes from K)")
    if not (focal_mm > 0 and pixel_pitch_um > 0):
        raise UserError(f"focal_mm and pixel_pitch_um must be > 0, got {focal_mm} and {pixel_pitch_um}")
    return (focal_mm * 1e-3) / (pixel_pitch_um * 1e-6)


def _intrinsics(focal_mm: float, pixel_pitch_um: float, resolution: tuple[int, int]) -> np.ndarray:
    """K of an ideal camera: f_px = f/p, principal point at the image centre (OpenCV centres)."""
    f_px = _nominal_focal_px(focal_mm, pixel_pitch_um)
    width, height = int(resolution[0]), int(resolution[1])
    return np.array([[f_px, 0.0, (width - 1) / 2.0], [0.0, f_px, (height - 1) / 2.0], [0.0, 0.0, 1.0]])


# ---------------------------------------------------------------------------------------------
# 1. Pair geometry.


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


def panorama_distance(sigma_z_m: float, focal_mm: float, pixel_pitch_um: float, step_m: float,
                      sigma_d_px: float = SIGMA_D_PX_DEFAULT) -> float:
    """Acquisition distance of [W] Section 3.1 / Table 3: ``Z = sqrt(f·B·σ_Z/σ_I)``.

    [W] writes ``Z = sqrt(f·B·σ_Z/σ_I)`` with σ_I the image-space precision (a length,
    σ_I = σ_d·p) and, for σ_d = 1/3 px, ``Z = sqrt(3·f·B·σ_Z/p)`` with "B … base line (step
    size)". It is eq. (3) solved for Z. The seed's units are all mm; here f/p is a ratio, so
    metres in (σ_Z, B) give metres out.

    Parameters
    ----------
    sigma_z_m : float, metres
        Desired precision on the object σ_Z.
    focal_mm : float, millimetres
    pixel_pitch_um : float, micrometres
    step_m : float, metres
        B, the base line = the step between consecutive stations.
    sigma_d_px : float, pixels
        Image-space precision; 1/3 px gives the seed's ``sqrt(3·f·B·σ_Z/p)``.

    Returns
    -------
    Z : float, metres
    """
    for name, v in (("sigma_z", sigma_z_m), ("step", step_m), ("sigma_d_px", sigma_d_px)):
        if not v > 0:
            raise UserError(f"{name} must be > 0, got {v}")
    f_px = _nominal_focal_px(focal_mm, pixel_pitch_um)
    return math.sqrt(f_px * step_m * sigma_z_m / sigma_d_px)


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
        bisector = _unit(h_a, "camera a - target") + _unit(h_b, "camera b - target")
        source = "bisector"
        # Cameras on opposite sides of the target have no bisector: the ratio is undefined.
        n = bisector / np.linalg.norm(bisector) if np.linalg.norm(bisector) > 1e-12 else None
    else:
        n = _unit(surface_normal, "surface_normal")
        source = "given"
    b_s = _reject(b, n) if n is not None else None
    B_s = float(np.linalg.norm(b_s)) if b_s is not None else math.nan
    if b_s is None:
        surface = math.nan
    elif B_s <= 1e-15 * max(B, 1.0):
        surface = 0.0
    else:
        g = b_s / B_s
        H_s = 0.5 * (np.linalg.norm(_reject(h_a, g)) + np.linalg.norm(_reject(h_b, g)))
        surface = B_s / H_s if H_s > 0 else math.inf

    if B == 0.0:
        camera = 0.0
    else:
        bh = b / B
        H_c = 0.5 * (np.linalg.norm(_reject(h_a, bh)) + np.linalg.norm(_reject(h_b, bh)))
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
    f_px = _nominal_focal_px(focal_mm, pixel_pitch_um)
    if f_px is None:
        f_px = 0.5 * (_focal_px(cam_a) + _focal_px(cam_b))
    sigma_z = float(depth_precision(depth, B, f_px, sigma_d_px)) if B > 0 else math.inf
    return PairGeometry(
        camera_a=cam_a.id, camera_b=cam_b.id, baseline_m=B,
        distance_a_m=dist_a, distance_b_m=dist_b, distance_m=0.5 * (dist_a + dist_b),
        depth_a_m=depth_a, depth_b_m=depth_b, depth_m=depth,
        intersection_angle_deg=_angle_deg(h_a, h_b),
        camera_angle_deg=_angle_deg(cam_a.R[2], cam_b.R[2]),
        bh_simple=simple, bh_surface=surface, bh_camera=camera,
        focal_px=float(f_px), gsd_a_m=depth_a / f_px, gsd_b_m=depth_b / f_px, gsd_m=depth / f_px,
        sigma_d_px=float(sigma_d_px), sigma_z_m=sigma_z,
        in_view_a=_in_view(cam_a, T), in_view_b=_in_view(cam_b, T), normal_source=source,
    )


# ---------------------------------------------------------------------------------------------
# 2. Pair tables, bins, writers.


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


def _bin_labels(edges: Sequence[float], unit: str = "") -> list[str]:
    """``["0-15 deg", ..., ">45 deg"]`` from the edges."""
    return [f"{lo:g}-{hi:g}{unit}" if math.isfinite(hi) else f">{lo:g}{unit}" for lo, hi in zip(edges[:-1], edges[1:])]


_ANGLE_KEYS = {"camera": "camera_angle_deg", "intersection": "intersection_angle_deg"}
_RATIO_KEYS = {"simple": "bh_simple", "surface": "bh_surface", "camera": "bh_camera"}


@dataclass(frozen=True)
class PairBins:
    """Pair counts per (camera-angle bin × base-to-height bin), laid out like [J] Tables 2–3."""

    angle: str
    """Which angle was binned: "camera" (optical axes) or "intersection" (rays at the target)."""
    ratio: str
    """Which base-to-height ratio was binned: "simple", "surface" or "camera"."""
    angle_edges_deg: tuple[float, ...]
    ratio_edges: tuple[float, ...]
    counts: np.ndarray = field(compare=False)
    """(n_angle_bins, n_ratio_bins) int64: number of pairs in each cell."""
    unbinned: int = 0
    """Pairs with a NaN angle or ratio (not counted in any cell)."""

    @property
    def angle_labels(self) -> list[str]:
        return _bin_labels(self.angle_edges_deg, " deg")

    @property
    def ratio_labels(self) -> list[str]:
        return _bin_labels(self.ratio_edges)

    def as_dict(self) -> dict:
        return {
            "angle": self.angle, "ratio": self.ratio,
            "angle_bins_deg": self.angle_labels, "ratio_bins": self.ratio_labels,
            "counts": self.counts.astype(int).tolist(), "unbinned": int(self.unbinned),
        }

    def to_text(self) -> str:
        """A plain-text table: rows camera-angle bins, columns base-to-height bins."""
        head = [f"{self.angle} angle \\ {self.ratio} B/H", *self.ratio_labels]
        body = [[lab, *(str(int(c)) for c in row)] for lab, row in zip(self.angle_labels, self.counts)]
        widths = [max(len(r[i]) for r in [head, *body]) for i in range(len(head))]
        lines = ["  ".join(c.rjust(w) for c, w in zip(r, widths)) for r in [head, *body]]
        if self.unbinned:
            lines.append(f"unbinned (NaN): {self.unbinned}")
        return "\n".join(lines) + "\n"


def _value(row, key: str) -> float:
    return float(row[key] if isinstance(row, Mapping) else getattr(row, key))


def _bin_index(x: float, edges: Sequence[float]) -> int:
    """Index of the bin [edges[i], edges[i+1]) holding x (values below edges[0] go to bin 0)."""
    i = int(np.searchsorted(np.asarray(edges[1:-1]), x, side="right"))
    return i


def bin_pairs(rows: Iterable[PairGeometry | Mapping], angle: Literal["camera", "intersection"] = "camera",
              ratio: Literal["simple", "surface", "camera"] = "simple",
              angle_edges_deg: Sequence[float] = CAMERA_ANGLE_EDGES_DEG,
              ratio_edges: Sequence[float] = BASE_TO_HEIGHT_EDGES) -> PairBins:
    """Count pairs per camera-angle × base-to-height cell, with [J]'s bins.

    [J] Tables 2 and 3 bin "Camera angle" at 0 → 15 → 30 → 45 → >45 deg and "Base-to-height
    ratio" at 0.0 → 0.1 → 0.3 → 0.5 → 1.0 → >1.0. [J] does not say which side of an edge is
    closed; here each bin is ``[lower, upper)`` (a value on an edge goes to the upper bin) and
    the last bin is open (+inf included).

    Parameters
    ----------
    rows : iterable of PairGeometry or dicts with the same keys
    angle : "camera" (optical axes, [J]'s software definition; default) or "intersection"
    ratio : "simple" (default), "surface" or "camera"
    angle_edges_deg, ratio_edges : increasing edges; default [J]'s

    Returns
    -------
    PairBins
    """
    if angle not in _ANGLE_KEYS:
        raise UserError(f"angle must be one of {sorted(_ANGLE_KEYS)}, got {angle!r}")
    if ratio not in _RATIO_KEYS:
        raise UserError(f"ratio must be one of {sorted(_RATIO_KEYS)}, got {ratio!r}")
    a_edges, r_edges = tuple(float(e) for e in angle_edges_deg), tuple(float(e) for e in ratio_edges)
    counts = np.zeros((len(a_edges) - 1, len(r_edges) - 1), dtype=np.int64)
    unbinned = 0
    for row in rows:
        a, r = _value(row, _ANGLE_KEYS[angle]), _value(row, _RATIO_KEYS[ratio])
        if math.isnan(a) or math.isnan(r):
            unbinned += 1
            continue
        counts[_bin_index(a, a_edges), _bin_index(r, r_edges)] += 1
    return PairBins(angle, ratio, a_edges, r_edges, counts, unbinned)


def _as_row(row) -> dict:
    return dict(row) if isinstance(row, Mapping) else row.as_dict()


def _columns(rows: list[dict]) -> list[str]:
    cols = [f.name for f in fields(PairGeometry)]
    extra = [k for r in rows for k in r if k not in cols]
    return [c for c in cols if any(c in r for r in rows)] + list(dict.fromkeys(extra))


def write_table_csv(path: str | Path, rows: Iterable[PairGeometry | Mapping]) -> None:
    """Write pair rows as CSV (header = the PairGeometry field names; units in the names).

    Floats are written with ``repr`` precision; +inf as ``inf``. Atomic (temp file + rename).
    """
    rows = [_as_row(r) for r in rows]
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=_columns(rows), lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(path, buf.getvalue())


def _json_safe(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None  # JSON has no inf/NaN; a staggered pair's camera ratio (+inf) becomes null
    if isinstance(v, (np.floating, np.integer, np.bool_)):
        return _json_safe(v.item())
    return v


def write_table_json(path: str | Path, rows: Iterable[PairGeometry | Mapping],
                     bins: PairBins | Sequence[PairBins] | None = None) -> None:
    """Write pair rows as JSON ``{"units": {...}, "rows": [...], "bins": [...]}``.

    Non-finite numbers (e.g. the +inf camera base-to-height ratio of a staggered pair) are
    written as ``null``. Atomic (temp file + rename).
    """
    data: dict = {"units": PAIR_UNITS, "rows": [{k: _json_safe(v) for k, v in _as_row(r).items()} for r in rows]}
    if bins is not None:
        data["bins"] = [b.as_dict() for b in ([bins] if isinstance(bins, PairBins) else bins)]
    atomic_write_text(path, json.dumps(data, indent=2, allow_nan=False) + "\n")


# ---------------------------------------------------------------------------------------------
# 3. Station generators.


def baseline_sweep(base: PinholeCamera, target, baselines: Sequence[float] | None = None,
                   angles_deg: Sequence[float] | None = None,
                   axis: Literal["horizontal", "vertical"] = "horizontal",
                   path: Literal["circle", "line"] = "circle", prefix: str | None = None,
                   up=None) -> list[PinholeCamera]:
    """Partner stations for a base station at given baselines or intersection angles.

    [W] Table 2 evaluates "9 stereo models with different baselines to a particular base
    image" taken from 46 images "in a circular shape around the object"; so the default
    ``path="circle"`` keeps the base station's distance R = |C_base − T| and rotates the base
    centre about an axis through the target. A baseline B is the chord, ``θ = 2·asin(B/(2R))``,
    and the intersection angle at T equals θ exactly. ``path="line"`` instead moves the partner
    along the base camera's x axis (or its −y axis) by the baseline; an intersection angle α
    then gives the offset ``s`` solving angle(C_base − T, C_base + s·e − T) = α.

    (Table 2's α column follows the symmetric-pair relation ``2·atan(B/(2·0.81 m))`` within
    0.2°, neither fixed-base construction exactly; its values are not reproduced here.)

    Every partner has the base camera's K and size and looks at the target; its roll keeps the
    base camera's image-up (−y axis) as the up reference.

    Parameters
    ----------
    base : PinholeCamera
    target : (3,) float, metres, world frame
    baselines : sequence of float, metres, optional
        Signed: positive toward the base camera's +x (horizontal) or image-up, −y (vertical).
    angles_deg : sequence of float, degrees, optional
        Intersection angles at the target (signed as ``baselines``). Exactly one of
        ``baselines`` / ``angles_deg`` must be given.
    axis : "horizontal" (along camera x) or "vertical" (along camera −y)
    path : "circle" (default) or "line"
    prefix : str, optional
        Partner ids are ``prefix`` + index (zero-padded); default ``f"{base.id}_b"``.
    up : (3,) float, world frame, optional
        Up reference for the partners' roll; default the base camera's −y axis.

    Returns
    -------
    partners : list of PinholeCamera, one per baseline/angle, in order
    """
    if (baselines is None) == (angles_deg is None):
        raise UserError("give exactly one of baselines or angles_deg")
    if axis not in ("horizontal", "vertical"):
        raise UserError(f"axis must be 'horizontal' or 'vertical', got {axis!r}")
    if path not in ("circle", "line"):
        raise UserError(f"path must be 'circle' or 'line', got {path!r}")
    T = np.asarray(target, dtype=float).reshape(3)
    h = base.C - T
    R_dist = float(np.linalg.norm(h))
    if R_dist == 0.0:
        raise UserError("the base station sits on the target")
    e = base.R[0] if axis == "horizontal" else -base.R[1]  # camera x (right) or −y (image up)
    up_ref = -base.R[1] if up is None else np.asarray(up, dtype=float)
    values = list(baselines if baselines is not None else angles_deg)
    ids = _ids(f"{base.id}_b" if prefix is None else prefix, len(values))
    out: list[PinholeCamera] = []
    for cid, value in zip(ids, values):
        value = float(value)
        if path == "circle":
            e_perp = _reject(e, h / R_dist)
            # (h × e⊥) × h = |h|² e⊥: rotating h about this axis moves the centre toward +e.
            k = _unit(np.cross(h, e_perp), "sweep direction (the target lies on the base camera's sweep axis)")
            if baselines is not None:
                if abs(value) > 2 * R_dist:
                    raise UserError(f"baseline {value} m exceeds the circle's diameter {2 * R_dist:.6g} m")
                theta = 2.0 * math.asin(value / (2.0 * R_dist))
            else:
                theta = math.radians(value)
            C = T + _rotation(k, theta) @ h
        else:
            if baselines is not None:
                s = value
            else:
                a = float(np.dot(h, e))
                hp = float(np.linalg.norm(_reject(h, e)))
                phi0 = math.atan2(hp, a)  # angle of h seen from the line direction
                phi = phi0 - math.radians(value)
                if not 0.0 < phi < math.pi:
                    raise UserError(f"intersection angle {value} deg is not reachable along the line")
                s = hp / math.tan(phi) - a  # (a + s, hp) makes the angle phi with e
            C = base.C + s * e
        out.append(PinholeCamera(cid, base.width, base.height, base.K.copy(), look_at(C, T, up_ref), C))
    return out


def distance_sweep(target, direction, distances: Sequence[float] = SEED_TABLE1_SPHERE["distance_m"],
                   rig_baseline: float = RIG_BASELINE_M, focal_mm: float = RIG_FOCAL_MM,
                   pixel_pitch_um: float = RIG_PIXEL_PITCH_UM, resolution: tuple[int, int] = RIG_RESOLUTION,
                   up=(0.0, 0.0, 1.0), converge: bool = False,
                   prefix: str = "dist") -> list[tuple[PinholeCamera, PinholeCamera]]:
    """A fixed stereo rig placed at each distance from the target — [W] Section 2.1 / Table 1.

    [W]: "A calibrated rig of two industrial cameras (IDS 2280 with 5MP) at a baseline of
    7.5cm ... the acquisition was performed at several distances between 70cm and 140cm";
    "the baseline B amounted to 7.5cm, focal length f to 8mm and the pixel pitch p to
    3.45µm". The default distances are Table 1's sphere column (0.70, 0.80, 0.89, 0.99, 1.11,
    1.25, 1.39 m); its plane column is :data:`SEED_TABLE1_PLANE`.

    The rig's centre sits at ``T − D·d̂`` (d̂ = ``direction``), the two cameras at ∓B/2 along
    the rig's x axis. With ``converge=False`` (default) both optical axes are d̂: the stereo
    normal case of eq. (3), where D is the target's depth in both cameras and the intersection
    angle is ``2·atan(B/(2D))`` (Table 1's α). ``converge=True`` turns each camera to look at T.

    Parameters
    ----------
    target : (3,) float, metres, world frame
    direction : (3,) float, world frame
        Viewing direction of the rig (from the rig toward the target).
    distances : sequence of float, metres
    rig_baseline : float, metres
    focal_mm : float, millimetres
    pixel_pitch_um : float, micrometres
    resolution : (width, height), pixels
        Default 2448 × 2048 (5 MP, IDS UI-2280).
    up : (3,) float, world frame
    converge : bool
    prefix : str
        Camera ids ``f"{prefix}{i}_left"`` / ``f"{prefix}{i}_right"`` (i zero-padded).

    Returns
    -------
    rigs : list of (left, right) PinholeCamera, one per distance
    """
    T = np.asarray(target, dtype=float).reshape(3)
    d = _unit(direction, "direction")
    K = _intrinsics(focal_mm, pixel_pitch_um, resolution)
    width, height = int(resolution[0]), int(resolution[1])
    R = look_at(np.zeros(3), d, up)
    rigs = []
    for cid, D in zip(_ids(prefix, len(distances)), distances):
        if not D > 0:
            raise UserError(f"distances must be > 0, got {D}")
        centre = T - float(D) * d
        pair = []
        for side, sign in (("left", -1.0), ("right", 1.0)):
            C = centre + sign * 0.5 * rig_baseline * R[0]
            Ri = look_at(C, T, up) if converge else R
            pair.append(PinholeCamera(f"{cid}_{side}", width, height, K.copy(), Ri.copy(), C))
        rigs.append(tuple(pair))
    return rigs


# ---------------------------------------------------------------------------------------------
# 4. "One panorama each step".


@dataclass(frozen=True)
class PanoramaPlan:
    """A "one panorama each step" plan ([W] Section 3.1, Table 3) for a roughly round object.

    Lengths in metres, angles in degrees.
    """

    sigma_z_m: float
    focal_mm: float
    pixel_pitch_um: float
    sigma_d_px: float
    step_requested_m: float
    """B of the distance formula (the user's step)."""
    distance_m: float
    """Z = sqrt(f·B·σ_Z/(σ_d·p)) (= sqrt(3·f·B·σ_Z/p) for σ_d = 1/3 px)."""
    footprint_width_m: float
    """Width of a fronto-parallel plane imaged at depth Z: Z·width_px/f_px."""
    imaged_width_m: float
    """Width of surface seen in one image: min(footprint, object width)."""
    max_step_m: float
    """[W] Table 3: "Maximum step size: 20% width of the surface in the previous image"."""
    step_m: float
    """Step used: the chord between neighbouring stations on a ring, ≤ min(requested, max)."""
    overlap: float
    """1 − step/imaged width: the overlap of consecutive images (≥ 0.8 when step ≤ max)."""
    pair_gap_for_sigma_z: int
    """k such that stations k steps apart have a baseline ≥ B (they reach σ_Z)."""
    stations_per_ring: int
    ring_heights_m: tuple[float, ...]
    """Station heights relative to the object centre (world z)."""
    images_per_panorama: tuple[int, ...]
    """Per ring: images at each station (columns × rows) to cover the object."""
    cameras: tuple[PinholeCamera, ...] = field(repr=False)
    notes: tuple[str, ...] = ()

    @property
    def n_stations(self) -> int:
        return self.stations_per_ring * len(self.ring_heights_m)

    def to_text(self) -> str:
        """The printable plan (the library never prints; the CLI does)."""
        mm = 1e3
        lines = [
            '"One panorama each step" plan ([W] Section 3.1, Table 3)',
            f"1) image scale: sigma_Z = {self.sigma_z_m * mm:.4g} mm, f = {self.focal_mm:g} mm, "
            f"p = {self.pixel_pitch_um:g} um, sigma_d = {self.sigma_d_px:.4g} px, B = step = "
            f"{self.step_requested_m * mm:.4g} mm",
            f"   Z = sqrt(f*B*sigma_Z/(sigma_d*p)) = {self.distance_m:.4f} m (station to object axis)",
            f"2) step size: imaged surface width {self.imaged_width_m * mm:.4g} mm "
            f"(footprint {self.footprint_width_m * mm:.4g} mm) -> max step (20 %) {self.max_step_m * mm:.4g} mm",
            f"   step used {self.step_m * mm:.4g} mm, overlap {self.overlap * 100:.1f} %; stations "
            f"{self.pair_gap_for_sigma_z} step(s) apart give B >= {self.step_requested_m * mm:.4g} mm",
            f"3) one panorama each step: {len(self.ring_heights_m)} ring(s) x {self.stations_per_ring} stations "
            f"= {self.n_stations} stations, {len(self.cameras)} images",
        ]
        for k, (hgt, n_img) in enumerate(zip(self.ring_heights_m, self.images_per_panorama)):
            lines.append(f"   ring {k}: height {hgt * mm:+.4g} mm, {n_img} image(s) per panorama")
        lines += [f"note: {n}" for n in self.notes]
        lines.append("check: every surface point must be seen by >= 3 cameras (coverage() on ground-truth counts)")
        return "\n".join(lines) + "\n"


def _grid_offsets(extent: float, fov: float, overlap: float) -> list[float]:
    """Centred angular offsets (rad) of images covering ``extent`` with field of view ``fov``."""
    if extent <= fov:
        return [0.0]
    n = math.ceil((extent - fov) / (fov * (1.0 - overlap))) + 1
    spacing = (extent - fov) / (n - 1)
    return [(i - (n - 1) / 2.0) * spacing for i in range(n)]


def panorama_steps(sigma_z: float, focal_mm: float, pixel_pitch_um: float, step: float, object_width: float,
                   rings: int = 3, *, center=(0.0, 0.0, 0.0), object_height: float | None = None,
                   ring_heights: Sequence[float] | None = None, resolution: tuple[int, int] = RIG_RESOLUTION,
                   sigma_d_px: float = SIGMA_D_PX_DEFAULT, max_step_fraction: float = 0.2,
                   panorama_overlap: float = 0.05, start_azimuth_deg: float = 0.0, stagger: bool = True,
                   prefix: str = "pano") -> PanoramaPlan:
    """Plan camera stations around an object with [W]'s "One panorama each step".

    [W] Table 3: "1) Select image scale ... Determine distance to object using approximation
    formula Z = sqrt(3fB σ_Z/p) ... B … base line (step size)"; "2) Select step size ...
    Maximum step size: 20% width of the surface in the previous image"; "3) Acquire one
    panorama each step ... Panorama can contain multiple images (no overlap required within
    panorama) ... Ensure ~80% overlap to previous panorama ... Ensure, that potentially
    occluded parts are visible in at least 3 images ... Acquire at different heights at each
    station ... E.g. multiple rings for surrounding acquisition".

    How it is realised here:

    - **distance**: ``Z = sqrt(f·B·σ_Z/(σ_d·p))`` with B = ``step`` (the requested step); the
      stations stand at horizontal distance Z from the object's vertical axis through
      ``center``. [W]: "the distance to the object should always be applied to the surface with
      the most depth" — every visible surface point is nearer than Z, so meets σ_Z.
    - **step**: the imaged surface width is ``min(Z·width_px/f_px, object_width)``; the step is
      at most ``max_step_fraction`` (20 %) of it. For a translation the ~80 % overlap rule is the
      same bound (overlap = 1 − step/width). A requested step above the bound is reduced (the
      seed: "Smaller step size if necessary") while Z stays: then stations ``k`` steps apart
      have baseline ≥ B (reported as ``pair_gap_for_sigma_z``).
    - **rings**: ``rings`` rings at ``ring_heights`` (relative to the centre; default evenly
      from −h/2 to +h/2 of ``object_height``); ``n = ceil(2π·Z/step)`` stations per ring, so the
      chord between neighbours is ≤ the step; every other ring is staggered by half a step.
    - **panorama**: at each station, images on a yaw × pitch grid (``panorama_overlap`` between
      neighbouring images, "very slight overlap") cover the object's angular extent: horizontal
      ±asin(r/Z) with r = object_width/2, vertical from the object's bottom to its top seen at
      distance Z − r.

    Parameters
    ----------
    sigma_z : float, metres
        Desired precision on the object.
    focal_mm : float, millimetres
    pixel_pitch_um : float, micrometres
    step : float, metres
        The step between stations = the base line B of the distance formula.
    object_width : float, metres
        Diameter of the object (its extent across the view).
    rings : int
        Number of station rings.
    center : (3,) float, metres, world frame
        Object centre (on its vertical axis, world z up).
    object_height : float, metres, optional
        Default ``object_width``.
    ring_heights : sequence of float, metres, optional
        Ring heights relative to ``center`` (overrides the default spread; len must be ``rings``).
    resolution : (width, height), pixels
    sigma_d_px : float, pixels
        Image precision; 1/3 px gives [W]'s formula.
    max_step_fraction : float
        Share of the imaged surface width allowed per step (20 %).
    panorama_overlap : float
        Overlap between images of one panorama (when the object needs several).
    start_azimuth_deg : float, degrees
        Azimuth (about world z, from +x) of the first station of ring 0.
    stagger : bool
        Offset every other ring by half a step in azimuth.
    prefix : str
        Camera ids are ``prefix`` + running index (zero-padded), ring by ring, station by station.

    Returns
    -------
    PanoramaPlan
        With ``.cameras`` (PinholeCamera, K from f/p with the principal point at the image
        centre) and ``.to_text()``.
    """
    if not rings >= 1:
        raise UserError(f"rings must be >= 1, got {rings}")
    if not object_width > 0:
        raise UserError(f"object_width must be > 0, got {object_width}")
    if not 0 < max_step_fraction <= 1:
        raise UserError(f"max_step_fraction must be in (0, 1], got {max_step_fraction}")
    Z = panorama_distance(sigma_z, focal_mm, pixel_pitch_um, step, sigma_d_px)
    r = 0.5 * object_width
    h_obj = object_width if object_height is None else float(object_height)
    if Z <= r:
        raise UserError(f"the distance Z = {Z:.4g} m from the formula puts the stations inside the object "
                        f"(radius {r:.4g} m); ask for a larger step or sigma_z, or a longer focal length")
    if ring_heights is None:
        heights = tuple(np.linspace(-0.5, 0.5, rings) * h_obj) if rings > 1 else (0.0,)
    else:
        heights = tuple(float(x) for x in ring_heights)
        if len(heights) != rings:
            raise UserError(f"ring_heights has {len(heights)} entries, rings is {rings}")
    K = _intrinsics(focal_mm, pixel_pitch_um, resolution)
    width, height = int(resolution[0]), int(resolution[1])
    f_px = float(K[0, 0])
    footprint = Z * width / f_px
    imaged = min(footprint, object_width)
    max_step = max_step_fraction * imaged
    notes = []
    target_step = min(step, max_step)
    if step > max_step:
        notes.append(f"requested step {step * 1e3:.4g} mm exceeds 20 % of the imaged width; reduced to "
                     f"{max_step * 1e3:.4g} mm (Z kept from the requested step)")
    n_ring = max(3, math.ceil(2.0 * math.pi * Z / target_step))
    dtheta = 2.0 * math.pi / n_ring
    chord = 2.0 * Z * math.sin(dtheta / 2.0)
    # The chord between stations k apart is 2·Z·sin(k·dθ/2): the smallest k reaching B.
    gap = next((k for k in range(1, n_ring // 2 + 1)
                if 2.0 * Z * math.sin(k * dtheta / 2.0) >= step * (1 - 1e-12)), n_ring // 2)
    if 2.0 * Z * math.sin(gap * dtheta / 2.0) < step * (1 - 1e-12):
        notes.append(f"no two stations of a ring are B = {step * 1e3:.4g} mm apart (ring diameter "
                     f"{2e3 * Z:.4g} mm)")

    hfov = 2.0 * math.atan(width / (2.0 * f_px))
    vfov = 2.0 * math.atan(height / (2.0 * f_px))
    c = np.asarray(center, dtype=float).reshape(3)
    cams: list[PinholeCamera] = []
    per_ring: list[int] = []
    poses: list[tuple[np.ndarray, np.ndarray]] = []
    for k, hk in enumerate(heights):
        half_w = math.asin(min(1.0, r / Z))
        near = Z - r
        lo = math.atan2(-0.5 * h_obj - hk, near)
        hi = math.atan2(0.5 * h_obj - hk, near)
        yaws = _grid_offsets(2.0 * half_w, hfov, panorama_overlap)
        pitches = [0.5 * (lo + hi) + o for o in _grid_offsets(hi - lo, vfov, panorama_overlap)]
        per_ring.append(len(yaws) * len(pitches))
        if len(yaws) * len(pitches) > 1:
            notes.append(f"ring {k}: the object needs {len(yaws)} x {len(pitches)} images per panorama")
        for j in range(n_ring):
            az = math.radians(start_azimuth_deg) + (j + (0.5 * (k % 2) if stagger else 0.0)) * dtheta
            radial = np.array([math.cos(az), math.sin(az), 0.0])
            C = c + Z * radial + np.array([0.0, 0.0, hk])
            inward = math.atan2(-radial[1], -radial[0])  # azimuth of the view toward the axis
            for p in pitches:
                for y in yaws:
                    psi = inward + y
                    d = np.array([math.cos(p) * math.cos(psi), math.cos(p) * math.sin(psi), math.sin(p)])
                    poses.append((look_at(C, C + d, (0.0, 0.0, 1.0)), C))
    for cid, (R, C) in zip(_ids(prefix, len(poses)), poses):
        cams.append(PinholeCamera(cid, width, height, K.copy(), R, C))
    return PanoramaPlan(
        sigma_z_m=float(sigma_z), focal_mm=float(focal_mm), pixel_pitch_um=float(pixel_pitch_um),
        sigma_d_px=float(sigma_d_px), step_requested_m=float(step), distance_m=Z,
        footprint_width_m=footprint, imaged_width_m=imaged, max_step_m=max_step, step_m=chord,
        overlap=1.0 - chord / imaged, pair_gap_for_sigma_z=gap, stations_per_ring=n_ring,
        ring_heights_m=heights, images_per_panorama=tuple(per_ring), cameras=tuple(cams), notes=tuple(notes),
    )


def coverage(counts, min_views: int = 3) -> float:
    """Share of surface points seen by at least ``min_views`` cameras ([W] Table 3: "visible in
    at least 3 images").

    Parameters
    ----------
    counts : (N,) or any-shape array of int or float
        Per surface point, the number of cameras that see it (the caller computes it from the
        ground truth). NaN entries (points not evaluated) are left out.
    min_views : int

    Returns
    -------
    share : float in [0, 1]; NaN when no point is given
    """
    c = np.asarray(counts, dtype=float).ravel()
    c = c[~np.isnan(c)]
    if c.size == 0:
        return math.nan
    return float(np.count_nonzero(c >= min_views) / c.size)

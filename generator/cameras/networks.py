"""Camera networks: baseline and distance sweeps, and "one panorama each step" (station planners).

numpy only (no renderer). Frames and units follow docs/conventions.md: world right-handed,
z up, metres; camera frame x right, y down, z forward; ``R`` rotates world into camera.
The geometry of the pairs these stations form is in :mod:`generator.cameras.pairs`, the
binned tables in :mod:`generator.cameras.pair_tables`.

The seed paper is [W], the acquisition-guideline paper ("Image acquisition and model
selection for multi-view stereo", ../shared/seeds/001_...): eq. (3) ``σ_Z = p·Z²/(f·B)·σ_d``
(stereo normal case), Table 1 (a 7.5 cm rig, 8 mm lens, 3.45 µm pixels, IDS 2280 5 MP, at
0.70–1.39 m), Table 2 (9 stereo models at baselines 48.65–671.62 mm from one base image,
cameras on a circle around the object) and Section 3 / Table 3, "One panorama each step",
``Z = sqrt(3·f·B·σ_Z/p)`` with "B … base line (step size)".

Note on the seed's table numbers: in [W] the *distance* sweep is Table 1 and the *baseline*
sweep is Table 2.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from generator.cameras.camera import PinholeCamera
from generator.cameras.pairs import SIGMA_D_PX_DEFAULT, nominal_focal_px
from generator.errors import UserError
from generator.geometry3d import WORLD_UP, axis_angle_rotation, look_at, reject, unit_vector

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


def _digits(n: int) -> int:
    return len(str(max(n - 1, 0)))


def _ids(prefix: str, n: int) -> list[str]:
    """``prefix`` + index, zero-padded to the width of the largest index (so ids sort)."""
    w = _digits(n)
    return [f"{prefix}{i:0{w}d}" for i in range(n)]


def _intrinsics(focal_mm: float, pixel_pitch_um: float, resolution: tuple[int, int]) -> np.ndarray:
    """K of an ideal camera: f_px = f/p, principal point at the image centre (OpenCV centres)."""
    f_px = nominal_focal_px(focal_mm, pixel_pitch_um)
    width, height = int(resolution[0]), int(resolution[1])
    return np.array([[f_px, 0.0, (width - 1) / 2.0], [0.0, f_px, (height - 1) / 2.0], [0.0, 0.0, 1.0]])


# ---------------------------------------------------------------------------------------------
# 1. Station generators.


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
    f_px = nominal_focal_px(focal_mm, pixel_pitch_um)
    return math.sqrt(f_px * step_m * sigma_z_m / sigma_d_px)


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
    by_baseline = baselines is not None
    out: list[PinholeCamera] = []
    for cid, value in zip(ids, values):
        if path == "circle":
            C = T + _circle_offset(h, e, float(value), by_baseline)
        else:
            C = base.C + _line_offset(h, e, float(value), by_baseline) * e
        out.append(PinholeCamera(cid, base.width, base.height, base.K.copy(), look_at(C, T, up_ref), C))
    return out


def _circle_offset(h: np.ndarray, e: np.ndarray, value: float, by_baseline: bool) -> np.ndarray:
    """(3,) partner centre − target on the circle through the base: ``h`` (base centre − target)
    turned toward ``+e`` by the chord ``value`` (metres) or the angle ``value`` (degrees)."""
    R_dist = float(np.linalg.norm(h))
    e_perp = reject(e, h / R_dist)
    # (h × e⊥) × h = |h|² e⊥: rotating h about this axis moves the centre toward +e.
    k = unit_vector(np.cross(h, e_perp), "sweep direction (the target lies on the base camera's sweep axis)")
    if by_baseline:
        if abs(value) > 2 * R_dist:
            raise UserError(f"baseline {value} m exceeds the circle's diameter {2 * R_dist:.6g} m")
        theta = 2.0 * math.asin(value / (2.0 * R_dist))
    else:
        theta = math.radians(value)
    return axis_angle_rotation(k, theta) @ h


def _line_offset(h: np.ndarray, e: np.ndarray, value: float, by_baseline: bool) -> float:
    """Metres along ``e`` from the base centre: the baseline ``value`` itself, or the offset at
    which the rays to the target make the intersection angle ``value`` (degrees)."""
    if by_baseline:
        return value
    a = float(np.dot(h, e))
    hp = float(np.linalg.norm(reject(h, e)))
    phi0 = math.atan2(hp, a)  # angle of h seen from the line direction
    phi = phi0 - math.radians(value)
    if not 0.0 < phi < math.pi:
        raise UserError(f"intersection angle {value} deg is not reachable along the line")
    return hp / math.tan(phi) - a  # (a + s, hp) makes the angle phi with e


def distance_sweep(target, direction, distances: Sequence[float] = SEED_TABLE1_SPHERE["distance_m"],
                   rig_baseline: float = RIG_BASELINE_M, focal_mm: float = RIG_FOCAL_MM,
                   pixel_pitch_um: float = RIG_PIXEL_PITCH_UM, resolution: tuple[int, int] = RIG_RESOLUTION,
                   up=WORLD_UP, converge: bool = False,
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
    d = unit_vector(direction, "direction")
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
# 2. "One panorama each step".


@dataclass(frozen=True)
class PanoramaPlan:
    """A "one panorama each step" plan ([W] Section 3.1, Table 3) for a roughly round object,
    made by :func:`panorama_steps`.

    Lengths in metres, angles in degrees.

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

    How each rule is realised: :class:`PanoramaPlan`.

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
    _check_panorama(rings, object_width, max_step_fraction)
    Z = panorama_distance(sigma_z, focal_mm, pixel_pitch_um, step, sigma_d_px)
    r = 0.5 * object_width
    h_obj = object_width if object_height is None else float(object_height)
    if Z <= r:
        raise UserError(f"the distance Z = {Z:.4g} m from the formula puts the stations inside the object "
                        f"(radius {r:.4g} m); ask for a larger step or sigma_z, or a longer focal length")
    heights = _ring_heights(rings, h_obj, ring_heights)
    K = _intrinsics(focal_mm, pixel_pitch_um, resolution)
    footprint, imaged, max_step, notes = _step_bound(Z, K, int(resolution[0]), object_width, step, max_step_fraction)
    n_ring, chord, gap = _ring_spacing(Z, step, min(step, max_step), notes)
    cams, per_ring = _panorama_cameras(K, resolution, center, heights, Z, r, h_obj, n_ring, panorama_overlap,
                                       start_azimuth_deg, stagger, prefix, notes)
    return PanoramaPlan(
        sigma_z_m=float(sigma_z), focal_mm=float(focal_mm), pixel_pitch_um=float(pixel_pitch_um),
        sigma_d_px=float(sigma_d_px), step_requested_m=float(step), distance_m=Z,
        footprint_width_m=footprint, imaged_width_m=imaged, max_step_m=max_step, step_m=chord,
        overlap=1.0 - chord / imaged, pair_gap_for_sigma_z=gap, stations_per_ring=n_ring,
        ring_heights_m=heights, images_per_panorama=tuple(per_ring), cameras=tuple(cams), notes=tuple(notes),
    )


def _check_panorama(rings: int, object_width: float, max_step_fraction: float) -> None:
    if not rings >= 1:
        raise UserError(f"rings must be >= 1, got {rings}")
    if not object_width > 0:
        raise UserError(f"object_width must be > 0, got {object_width}")
    if not 0 < max_step_fraction <= 1:
        raise UserError(f"max_step_fraction must be in (0, 1], got {max_step_fraction}")


def _step_bound(Z: float, K: np.ndarray, width: int, object_width: float, step: float,
                max_step_fraction: float) -> tuple[float, float, float, list[str]]:
    """[W]'s step rule: (footprint width, imaged width, largest step (metres), notes)."""
    footprint = Z * width / float(K[0, 0])
    imaged = min(footprint, object_width)
    max_step = max_step_fraction * imaged
    notes = []
    if step > max_step:
        notes.append(f"requested step {step * 1e3:.4g} mm exceeds 20 % of the imaged width; reduced to "
                     f"{max_step * 1e3:.4g} mm (Z kept from the requested step)")
    return footprint, imaged, max_step, notes


def _panorama_cameras(K, resolution, center, heights, Z, r, h_obj, n_ring, panorama_overlap, start_azimuth_deg,
                      stagger, prefix, notes) -> tuple[list[PinholeCamera], list[int]]:
    """The cameras of every ring's panoramas (ring by ring, station by station) and the images
    per panorama of each ring; appends a note for each ring that needs several images."""
    width, height = int(resolution[0]), int(resolution[1])
    f_px = float(K[0, 0])
    fov = (2.0 * math.atan(width / (2.0 * f_px)), 2.0 * math.atan(height / (2.0 * f_px)))
    c = np.asarray(center, dtype=float).reshape(3)
    per_ring: list[int] = []
    poses: list[tuple[np.ndarray, np.ndarray]] = []
    for k, hk in enumerate(heights):
        yaws, pitches = _panorama_grid(Z, r, h_obj, hk, fov, panorama_overlap)
        per_ring.append(len(yaws) * len(pitches))
        if len(yaws) * len(pitches) > 1:
            notes.append(f"ring {k}: the object needs {len(yaws)} x {len(pitches)} images per panorama")
        stagger_k = 0.5 * (k % 2) if stagger else 0.0
        poses += _ring_poses(c, hk, Z, n_ring, math.radians(start_azimuth_deg), stagger_k, yaws, pitches)
    cams = [PinholeCamera(cid, width, height, K.copy(), R, C) for cid, (R, C) in zip(_ids(prefix, len(poses)), poses)]
    return cams, per_ring


def _ring_heights(rings: int, object_height: float, ring_heights: Sequence[float] | None) -> tuple[float, ...]:
    """Ring heights (metres, relative to the centre): the given ones, or evenly over the object."""
    if ring_heights is None:
        return tuple(np.linspace(-0.5, 0.5, rings) * object_height) if rings > 1 else (0.0,)
    heights = tuple(float(x) for x in ring_heights)
    if len(heights) != rings:
        raise UserError(f"ring_heights has {len(heights)} entries, rings is {rings}")
    return heights


def _ring_spacing(Z: float, step: float, target_step: float, notes: list[str]) -> tuple[int, float, int]:
    """(stations per ring, chord between neighbours (m), gap k of stations ≥ ``step`` apart)
    for a ring of radius ``Z`` whose neighbours are at most ``target_step`` apart; appends a
    note to ``notes`` when no two stations are ``step`` apart."""
    n_ring = max(3, math.ceil(2.0 * math.pi * Z / target_step))
    dtheta = 2.0 * math.pi / n_ring
    chord = 2.0 * Z * math.sin(dtheta / 2.0)
    # The chord between stations k apart is 2·Z·sin(k·dθ/2): the smallest k reaching B.
    gap = next((k for k in range(1, n_ring // 2 + 1)
                if 2.0 * Z * math.sin(k * dtheta / 2.0) >= step * (1 - 1e-12)), n_ring // 2)
    if 2.0 * Z * math.sin(gap * dtheta / 2.0) < step * (1 - 1e-12):
        notes.append(f"no two stations of a ring are B = {step * 1e3:.4g} mm apart (ring diameter "
                     f"{2e3 * Z:.4g} mm)")
    return n_ring, chord, gap


def _panorama_grid(Z: float, r: float, object_height: float, ring_height: float, fov: tuple[float, float],
                   overlap: float) -> tuple[list[float], list[float]]:
    """(yaws, pitches), radians: the image grid of one station's panorama. Horizontally
    ±asin(r/Z) about the view toward the axis; vertically from the object's bottom to its top
    seen at the nearest distance Z − r. ``fov`` is (horizontal, vertical), radians."""
    half_w = math.asin(min(1.0, r / Z))
    near = Z - r
    lo = math.atan2(-0.5 * object_height - ring_height, near)
    hi = math.atan2(0.5 * object_height - ring_height, near)
    yaws = _grid_offsets(2.0 * half_w, fov[0], overlap)
    pitches = [0.5 * (lo + hi) + o for o in _grid_offsets(hi - lo, fov[1], overlap)]
    return yaws, pitches


def _ring_poses(center: np.ndarray, ring_height: float, Z: float, n_ring: int, start_azimuth: float,
                stagger: float, yaws: list[float], pitches: list[float]) -> list[tuple[np.ndarray, np.ndarray]]:
    """(R, C) of every image of one ring: ``n_ring`` stations at distance Z around the vertical
    axis through ``center`` (world, metres), ``ring_height`` above it, at azimuths (about world
    z from +x) ``start_azimuth + (j + stagger)·2π/n_ring`` (rad), each with its panorama (pitch
    rows × yaw columns about the view toward the axis)."""
    dtheta = 2.0 * math.pi / n_ring
    poses = []
    for j in range(n_ring):
        az = start_azimuth + (j + stagger) * dtheta
        radial = np.array([math.cos(az), math.sin(az), 0.0])
        C = center + Z * radial + np.array([0.0, 0.0, ring_height])
        inward = math.atan2(-radial[1], -radial[0])  # azimuth of the view toward the axis
        for p in pitches:
            for y in yaws:
                psi = inward + y
                d = np.array([math.cos(p) * math.cos(psi), math.cos(p) * math.sin(psi), math.sin(p)])
                poses.append((look_at(C, C + d, WORLD_UP), C))
    return poses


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

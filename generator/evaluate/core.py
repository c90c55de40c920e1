"""Score a reconstruction against a dataset's ground truth: ``plasterbench evaluate`` (no renderer).

Three families of figures (docs/metrics.md gives every formula and default):

1. reference view (seed 000): accuracy a and completeness c of a depth, disparity or normal
   map in one camera's pixels, over the masks of ``MASKS`` (object, no shadows, uniformity,
   discontinuity and their complements); Middlebury/ETH3D figures of a disparity map;
   angular errors of a normal map;
2. 3D (seed 002): signed distances of a cloud or mesh (or a back-projected map) to the exact
   scene surface, completeness, F-score, roughness, self-intersecting faces;
3. robust norms (seed 003): E_n for n = 1/5, 1/2, 1, 2 and the median, the optional
   7-parameter registration that minimises E_1/2, accuracy as 1:N of a scale length.

Inputs are tables too: ``KINDS`` maps what the reconstruction is (depth, disparity, normals,
cloud, mesh) to its evaluation; readers by file suffix live in generator.evaluate.inputs.

    from generator.evaluate.core import Reconstruction, Settings, evaluate, write_evaluation
    result = evaluate("renders/sphere", Reconstruction("depth", "R.pfm"), camera="cam0")
    result.report["figures"]["reference_view"]["masks"]["all"]["accuracy"]
    write_evaluation(result, "renders/sphere/evaluations/R")
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import Literal

import numpy as np

from generator import __version__
from generator.evaluate import metrics as em
from generator.truth.masks import textureless
from generator.errors import UserError, did_you_mean
from generator.evaluate.inputs import MapRequest, read_map, read_surface

# --------------------------------------------------------------------------------------------
# What is evaluated, and how


@dataclass(frozen=True)
class Reconstruction:
    """The reconstruction to score: what it is and where it is."""

    # depth (camera z, metres), disparity (pixels), normals, cloud (points) or mesh (faces)
    kind: Literal["depth", "disparity", "normals", "cloud", "mesh"]
    # The file: PFM, EXR, PNG or NPY for maps; PLY, OBJ, STL or XYZ for clouds and meshes.
    path: str | Path
    # PNG maps: stored integer × scale = metres (depth) or pixels (disparity); 0 = no value.
    scale: float | None = None
    # EXR maps: the channel to read (default: the only one, or Z for depth; X/R for normals).
    channel: str | None = None
    # A value that means "no estimate" (e.g. 0, or -1 of a matcher), besides NaN and ±inf.
    invalid: float | None = None
    # Disparity: the right camera of a rectified pair (baseline, focal length, doffs from it).
    right: str | None = None
    # Disparity without a right camera: baseline in metres and doffs = cx_right − cx_left (px).
    baseline: float | None = None
    doffs: float | None = None
    # Normals: the frame they are given in, and the axes convention.
    frame: Literal["camera", "world"] = "camera"
    # opencv: x right, y down, z forward (ours); diligent: x right, y up, z toward the viewer.
    convention: Literal["opencv", "diligent"] = "opencv"


@dataclass(frozen=True)
class Settings:
    """Every parameter of the figures; None means "the documented default rule"."""

    # g of the reference view, metres. Default: tolerance_relative × the median ground-truth
    # depth of the reference camera (1 % ≈ 14.5 mm at the benchmark's 1.45 m).
    tolerance: float | None = None
    tolerance_relative: float = 0.01
    # Completeness bound δ: a pixel is reconstructed when |R − G| / g ≤ δ.
    delta: float = 1.0
    # g of a normal map's reference-view figures, degrees.
    angle_tolerance_deg: float = 10.0
    # Uniformity mask (Scharstein & Szeliski 2002 "textureless"): the squared horizontal
    # gradient of the 8-bit grey image averaged over a window × window box is below threshold.
    uniform_window: int = 3
    uniform_threshold: float = 4.0
    # The image of the reference camera for the uniformity mask (default: its first shot with
    # a projector on, else its first shot).
    shot: str | None = None
    # Discontinuity mask: neighbours whose depths contradict each other's tangent planes by
    # more than gap × depth, or a surface next to no surface, dilated to a width × width box.
    discontinuity_gap: float = 0.01
    discontinuity_width: int = 9
    # 3D: the distance threshold of outliers, completeness and the F-score, metres
    # (default g · δ of the reference camera).
    threshold: float | None = None
    # 3D: the roughness kernel radius, metres (default 5 × the median point spacing).
    roughness_radius: float | None = None
    # 3D completeness reference: visible (the truth positions of the dataset's cameras; only the
    # reference camera's for a map) or area (uniform over the exact surfaces, hidden parts too).
    reference: Literal["visible", "area"] = "visible"
    reference_samples: int = 200_000
    # 3D: at most this many data points enter the distance figures (a seeded random subset).
    max_points: int = 500_000
    max_roughness_points: int = 100_000
    # Robust norms: register (7-parameter similarity, E_1/2) after removing a border of
    # `border` pixels (maps: erosion of the estimated region) or metres (clouds; default the
    # study's 2.5 mm).
    register: bool = False
    border: float | None = None
    # Accuracy 1:N = L / E; L in metres (default: the image diagonal in the object plane).
    scale_length: float | None = None
    seed: int = 0


MAP_BORDER_PX = 3
CLOUD_BORDER_M = 0.0025  # "a 2.5 mm border was removed" (seed 003, §V)
ROUGHNESS_SPACINGS = 5.0


# --------------------------------------------------------------------------------------------
# The dataset side


class _Reference:
    """A dataset, its reference camera and the exact scene surface (loaded on first use)."""

    def __init__(self, root: str | Path, camera: str | None, need_camera: bool):
        from generator.dataset.reader import load

        self.root = Path(root)
        if not self.root.exists():
            raise UserError("dataset folder not found", file=str(self.root))
        self.ds = load(self.root)
        cams = list(self.ds.cameras)
        if camera is None:
            if need_camera and len(cams) > 1:
                raise UserError(f"the dataset has {len(cams)} cameras: choose the reference view with --camera "
                                f"({', '.join(cams)})", path="--camera")
            camera = cams[0]
        if camera not in self.ds.cameras:
            raise UserError(f"no camera {camera!r}{did_you_mean(camera, cams)}; cameras: {', '.join(cams)}",
                            path="--camera")
        self.camera_id = camera
        self.camera = self.ds.cameras[camera]
        self._truth: dict[tuple[str, str], np.ndarray] = {}

    def layers(self, camera: str | None = None) -> dict:
        return self.ds.manifest["truth"].get(camera or self.camera_id, {})

    def truth(self, layer: str, camera: str | None = None) -> np.ndarray:
        key = (camera or self.camera_id, layer)
        if key not in self._truth:
            self._truth[key] = self.ds.truth(key[0], layer)
        return self._truth[key]

    def depth(self, camera: str | None = None) -> np.ndarray:
        """(H, W) float64 truth depth, metres; NaN where no surface."""
        z = self.truth("depth", camera).astype(np.float64)
        return np.where(np.isfinite(z), z, np.nan)

    @cached_property
    def median_depth(self) -> float:
        z = self.depth()
        if not np.isfinite(z).any():
            raise UserError(f"camera {self.camera_id} sees no surface: no ground truth to compare with",
                            file=str(self.root))
        return float(np.nanmedian(z))

    @cached_property
    def surface(self):
        from generator.scene.config import load_scene
        from generator.evaluate.surface import ExactSurface
        from generator.scene.geometry import scene_geometry

        path = self.root / self.ds.manifest["scene"]["file"]
        scene = load_scene(path)
        return ExactSurface(scene_geometry(scene, path))

    @property
    def object_ids(self) -> list[str]:
        return list(self.ds.manifest.get("objects", []))

    def visible_positions(self, cameras: list[str]) -> np.ndarray:
        parts = []
        for cid in cameras:
            p = self.truth("position", cid).reshape(-1, 3).astype(np.float64)
            parts.append(p[np.isfinite(p).all(axis=1)])
        return np.vstack(parts) if parts else np.zeros((0, 3))

    def image_grey8(self, shot_id: str | None) -> tuple[np.ndarray | None, str]:
        """The reference camera's delivered image as grey levels on an 8-bit scale (0..255)."""
        shots = [s for s in self.ds.shots if s["camera"] == self.camera_id]
        if shot_id is not None:
            shot = next((s for s in shots if s["id"] == shot_id), None)
            if shot is None:
                raise UserError(f"no shot {shot_id!r} of camera {self.camera_id}; shots: "
                                f"{', '.join(s['id'] for s in shots) or 'none'}", path="--shot")
        else:
            shot = next((s for s in shots if s.get("projector")), shots[0] if shots else None)
        if shot is None:
            return None, f"camera {self.camera_id} has no image"
        image = self.ds.image(shot["id"], "png")
        full = float(np.iinfo(image.dtype).max) if np.issubdtype(image.dtype, np.integer) else 1.0
        grey = image.astype(np.float64)
        grey = grey.mean(axis=-1) if grey.ndim == 3 else grey
        return grey * (255.0 / full), shot["id"]


# --------------------------------------------------------------------------------------------
# Masks of the reference view: name → (build, complement name, rule)


@dataclass(frozen=True)
class MaskSpec:
    """build(reference, settings) → ((H, W) bool or None, why/what); complement named too."""

    build: Callable
    complement: str | None
    rule: str


def _mask_noshadow(ref: _Reference, s: Settings):
    if "noshadow" not in ref.layers():
        return None, "the dataset has no noshadow layer (no point light or projector)"
    return ref.truth("noshadow") > 0, "truth noshadow.png: lit by every point light and projector"


def _mask_uniform(ref: _Reference, s: Settings):
    grey, shot = ref.image_grey8(s.shot)
    if grey is None:
        return None, shot
    if grey.shape != (ref.camera.height, ref.camera.width):
        return None, f"image {shot} is {grey.shape[1]}×{grey.shape[0]}, not the camera's size"
    return textureless(grey, s.uniform_window, s.uniform_threshold), (
        f"image {shot}: mean squared horizontal gradient over {s.uniform_window}×{s.uniform_window} px "
        f"< {s.uniform_threshold:g} (8-bit grey levels²)")


def depth_discontinuities(depth: np.ndarray, normal_camera: np.ndarray, K: np.ndarray, gap: float,
                          width: int) -> np.ndarray:
    """(H, W) bool: pixels within a width × width box of a depth discontinuity.

    depth : (H, W) metres, NaN/inf where no surface; normal_camera : (H, W, 3) unit normals;
    K : (3, 3). Neighbours p, q (4-connected) are discontinuous when each one's depth misses
    the depth the other's tangent plane predicts along its ray by more than gap × depth
    (a slanted plane predicts its neighbour exactly, a curved surface nearly so), or when
    one has a surface and the other none.
    """
    from scipy.ndimage import binary_dilation

    H, W = depth.shape
    z = np.where(np.isfinite(depth), depth, np.nan).astype(np.float64)
    n = np.asarray(normal_camera, dtype=np.float64)
    v, u = np.mgrid[0:H, 0:W].astype(np.float64)
    rays = np.stack([u, v, np.ones_like(u)], axis=-1) @ np.linalg.inv(K).T
    X = z[..., None] * rays
    offset = np.einsum("ijk,ijk->ij", n, X)  # n·X of the tangent plane
    edge = np.zeros((H, W), dtype=bool)
    for sl_p, sl_q in (((slice(None), slice(0, -1)), (slice(None), slice(1, None))),
                       ((slice(0, -1), slice(None)), (slice(1, None), slice(None)))):
        zp, zq = z[sl_p], z[sl_q]
        has_p, has_q = np.isfinite(zp), np.isfinite(zq)
        with np.errstate(invalid="ignore", divide="ignore"):
            pred_q = offset[sl_p] / np.einsum("ijk,ijk->ij", n[sl_p], rays[sl_q])
            pred_p = offset[sl_q] / np.einsum("ijk,ijk->ij", n[sl_q], rays[sl_p])
            miss_q = ~(np.abs(zq - pred_q) <= gap * zq)  # NaN (grazing) counts as a miss
            miss_p = ~(np.abs(zp - pred_p) <= gap * zp)
        jump = has_p & has_q & miss_q & miss_p
        border = has_p != has_q
        edge[sl_p] |= jump | (border & has_p)
        edge[sl_q] |= jump | (border & has_q)
    if width > 1:
        edge = binary_dilation(edge, structure=np.ones((width, width), dtype=bool))
    return edge


def _mask_discontinuity(ref: _Reference, s: Settings):
    mask = depth_discontinuities(ref.depth(), ref.truth("normal_camera"), ref.camera.K, s.discontinuity_gap,
                                 s.discontinuity_width)
    return mask, (f"truth depth: 4-neighbours contradicting each other's tangent plane by > "
                  f"{s.discontinuity_gap:g} × depth, or surface next to none, dilated to "
                  f"{s.discontinuity_width}×{s.discontinuity_width} px")


MASKS: dict[str, MaskSpec] = {
    "noshadow": MaskSpec(_mask_noshadow, "shadow", "lit by every point light and projector (truth noshadow.png)"),
    "uniform": MaskSpec(_mask_uniform, "textured", "low texture contrast in the camera's image"),
    "discontinuity": MaskSpec(_mask_discontinuity, "continuous", "near a depth discontinuity of the truth"),
}


def reference_masks(ref: _Reference, s: Settings) -> tuple[dict[str, np.ndarray], dict[str, str], dict[str, str]]:
    """Masks within the pixels that have ground truth: ``all``, ``object:<id>`` per object that
    is seen, then each MASKS entry and its complement. Returns (masks, rules, unavailable)."""
    possible = np.isfinite(ref.depth())
    masks = {"all": possible}
    rules = {"all": "every pixel with ground truth (the m possible pixels)"}
    unavailable: dict[str, str] = {}
    if "objects" in ref.layers():
        objects = ref.truth("objects")
        for i, oid in enumerate(ref.object_ids):
            m = possible & (objects == i + 1)
            if m.any():
                masks[f"object:{oid}"] = m
                rules[f"object:{oid}"] = f"pixels of object {oid} (truth objects.png = {i + 1})"
    for name, spec in MASKS.items():
        mask, why = spec.build(ref, s)
        if mask is None:
            unavailable[name] = why
            continue
        masks[name] = possible & mask
        rules[name] = why
        if spec.complement:
            masks[spec.complement] = possible & ~mask
            rules[spec.complement] = f"the complement of {name}"
    return masks, rules, unavailable


# --------------------------------------------------------------------------------------------
# Results


@dataclass
class Evaluation:
    """The report (plain data, what evaluation.json holds) and the arrays for the pictures."""

    report: dict
    pictures: dict = field(default_factory=dict)


def _clean(value):
    """Plain JSON data: numpy scalars to Python, NaN/±inf to None."""
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, np.ndarray):
        return _clean(value.tolist())
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return v if math.isfinite(v) else None
    if isinstance(value, Path):
        return str(value)
    return value


def _check_size(path: Path, array: np.ndarray, ref: _Reference) -> None:
    cam = ref.camera
    h, w = array.shape[:2]
    if (h, w) == (cam.height, cam.width):
        return
    others = [cid for cid, c in ref.ds.cameras.items() if (c.height, c.width) == (h, w) and cid != cam.id]
    hint = f" (the size of camera {others[0]}: is --camera right?)" if others else ""
    if (w, h) == (cam.height, cam.width):
        hint = " (transposed?)"
    raise UserError(f"expected {cam.width}×{cam.height} px (width×height) for camera {cam.id}, got {w}×{h}{hint}",
                    file=str(path))


def _subsample(n: int, limit: int, seed: int) -> np.ndarray:
    if n <= limit:
        return np.arange(n)
    return np.sort(np.random.default_rng(seed).choice(n, size=limit, replace=False))


def _tolerance(ref: _Reference, s: Settings) -> tuple[float, str]:
    if s.tolerance is not None:
        if not s.tolerance > 0:
            raise UserError(f"must be > 0 metres, got {s.tolerance}", path="--tolerance")
        return float(s.tolerance), "given"
    if not s.tolerance_relative > 0:
        raise UserError(f"must be > 0, got {s.tolerance_relative}", path="--tolerance-relative")
    return s.tolerance_relative * ref.median_depth, (
        f"{s.tolerance_relative:g} × median truth depth {ref.median_depth:.4g} m of camera {ref.camera_id}")


def _scale_length(ref: _Reference, s: Settings) -> dict:
    if s.scale_length is not None:
        if not s.scale_length > 0:
            raise UserError(f"must be > 0 metres, got {s.scale_length}", path="--scale-length")
        return {"value": float(s.scale_length), "rule": "given"}
    cam = ref.camera
    z = ref.median_depth
    L = z * math.hypot(cam.width / cam.K[0, 0], cam.height / cam.K[1, 1])
    return {"value": L, "rule": f"image diagonal of camera {cam.id} in the plane at its median truth depth "
                                f"{z:.4g} m: Z·sqrt((W/fx)² + (H/fy)²)"}


def _robust(errors: np.ndarray, unit: str, scale_length: float | None) -> dict:
    out = em.robust_norms(errors, scale_length if unit == "m" else None)
    out["unit"] = unit
    out.pop("scale_length", None)
    return out


# --------------------------------------------------------------------------------------------
# The 3D family (clouds, meshes, back-projected maps)


def _surface_family(ref: _Reference, points: np.ndarray, faces: np.ndarray | None, s: Settings,
                    threshold: float, threshold_rule: str, reference_cameras: list[str]) -> tuple[dict, np.ndarray]:
    from generator.evaluate.surface import median_spacing, nearest_distance, roughness, self_intersecting_faces

    keep = _subsample(len(points), s.max_points, s.seed)
    used = points[keep]
    signed, _, _ = ref.surface.signed_distance(used)
    acc = em.distance_statistics(signed, threshold)
    if s.reference == "visible":
        samples = ref.visible_positions(reference_cameras)
        rule = f"visible surface: truth positions of camera(s) {', '.join(reference_cameras)}"
    else:
        samples = ref.surface.sample(s.reference_samples, seed=s.seed)
        rule = f"{s.reference_samples} area-uniform samples of the exact surfaces (hidden parts included)"
    samples = samples[_subsample(len(samples), s.reference_samples, s.seed)]
    to_data = nearest_distance(samples, points, faces)
    recall = float(np.count_nonzero(to_data <= threshold) / len(to_data)) if len(to_data) else math.nan
    if s.roughness_radius is not None:
        if not s.roughness_radius > 0:
            raise UserError(f"must be > 0 metres, got {s.roughness_radius}", path="--roughness-radius")
        radius, radius_rule = float(s.roughness_radius), "given"
    else:
        spacing = median_spacing(used)
        radius = ROUGHNESS_SPACINGS * spacing if math.isfinite(spacing) else math.nan
        radius_rule = f"{ROUGHNESS_SPACINGS:g} × median point spacing {spacing:.4g} m"
    rough = {"n": 0, "mean": math.nan, "rms": math.nan}
    if math.isfinite(radius) and radius > 0:
        q = _subsample(len(used), s.max_roughness_points, s.seed + 1)
        rough = em.roughness_statistics(roughness(used, radius, q))
    out = {
        "threshold": threshold, "threshold_rule": threshold_rule,
        "points": int(len(points)), "points_used": int(len(used)),
        "accuracy": acc, "precision": acc["precision"],
        "completeness": {"value": recall, "n": int(len(samples))},
        "reference": {"rule": rule, "n": int(len(samples))},
        "f_score": em.f_score(acc["precision"], recall),
        "roughness": {**rough, "radius": radius, "radius_rule": radius_rule},
    }
    if faces is not None:
        hit = self_intersecting_faces(points, faces)
        out["self_intersections"] = {"faces": int(hit.sum()), "total": int(len(faces)),
                                     "share": float(hit.mean()) if len(faces) else math.nan}
    full = np.full(len(points), np.nan)
    full[keep] = signed
    return out, full


def _registration(ref: _Reference, points: np.ndarray, border_mask: np.ndarray, border_rule: str, s: Settings,
                  scale_length: float | None) -> dict:
    from generator.evaluate.register import register_similarity

    inner = points[~border_mask]
    inner = inner[_subsample(len(inner), s.max_points, s.seed)]
    if len(inner) < 7:
        raise UserError(f"only {len(inner)} points are left after removing the border ({border_rule}): "
                        "too few for the 7-parameter registration; lower --border", path="--border")

    def distance(X):
        d, q, _ = ref.surface.signed_distance(X)
        return d, q

    T, info = register_similarity(inner, distance, seed=s.seed)
    before = ref.surface.signed_distance(inner)[0]
    after = ref.surface.signed_distance(T.apply(inner))[0]
    return {"border_rule": border_rule, "points": int(len(inner)), "transform": T.to_json(), "search": info,
            "before": _robust(before, "m", scale_length), "after": _robust(after, "m", scale_length)}


# --------------------------------------------------------------------------------------------
# Maps


def _read(recon: Reconstruction, kind: str) -> np.ndarray:
    if recon.scale is not None and not recon.scale > 0:
        raise UserError(f"must be > 0, got {recon.scale}", path="--scale")
    return read_map(recon.path, MapRequest(kind=kind, scale=recon.scale, channel=recon.channel,
                                           invalid=recon.invalid))


def _backproject(ref: _Reference, depth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Valid pixels (H, W) bool and their world points (n, 3) of a depth map of the camera."""
    cam = ref.camera
    valid = np.isfinite(depth) & (depth > 0)
    rays = cam.pixel_rays_camera()[valid]
    X_cam = depth[valid][:, None] * rays
    return valid, X_cam @ cam.R + cam.C  # X_world = Rᵀ X_cam + C


def _depth_figures(ref: _Reference, depth: np.ndarray, s: Settings, figures: dict, pictures: dict,
                   scale_length: dict) -> None:
    """Reference-view, 3D and robust-norm figures of a depth map (metres) of the reference camera."""
    G = ref.depth()
    g, g_rule = _tolerance(ref, s)
    masks, rules, unavailable = reference_masks(ref, s)
    rv = {"unit": "m", "g": g, "g_rule": g_rule, "delta": s.delta, "masks": {}, "rules": rules,
          "unavailable": unavailable}
    for name, mask in masks.items():
        rv["masks"][name] = em.accuracy_completeness(depth, G, mask, g, s.delta)
    background = ~np.isfinite(G)
    claimed = background & np.isfinite(depth)
    rv["masks"]["background"] = {"m": int(background.sum()), "n_claimed": int(claimed.sum()),
                                 "claimed": claimed.sum() / background.sum() if background.any() else math.nan}
    rv["rules"]["background"] = "pixels without ground truth; claimed = share with an estimate (false surface)"
    figures["reference_view"] = rv

    valid, world = _backproject(ref, depth)
    threshold, t_rule = _threshold(s, g)
    L = scale_length["value"]
    both = np.isfinite(depth) & np.isfinite(G)
    norms = figures.setdefault("robust_norms", {"scale_length": scale_length})
    norms["depth"] = _robust(depth[both] - G[both], "m", L)
    if len(world):
        surface, signed = _surface_family(ref, world, None, s, threshold, t_rule, [ref.camera_id])
        figures["surface"] = surface
        norms["surface"] = _robust(signed[np.isfinite(signed)], "m", L)
        if s.register:
            from scipy.ndimage import binary_erosion

            b = MAP_BORDER_PX if s.border is None else s.border
            if b < 0:
                raise UserError(f"must be >= 0, got {b}", path="--border")
            width = int(round(b))
            inner = binary_erosion(valid, structure=np.ones((2 * width + 1,) * 2, bool), border_value=0) \
                if width > 0 else valid
            border_mask = ~inner[valid]
            norms["surface"]["registration"] = _registration(
                ref, world, border_mask, f"{width} px eroded from the estimated region", s, L)
    diff = depth - G
    pictures["difference"] = dict(values=diff, possible=np.isfinite(G), estimated=np.isfinite(depth),
                                  limit=g * s.delta, unit="mm", unit_factor=1000.0, signed=True,
                                  title="depth R - G")
    pictures["histogram"] = dict(values=diff[both], lo=-3 * g * s.delta, hi=3 * g * s.delta, unit="mm",
                                 unit_factor=1000.0, title="depth error R - G")


def _threshold(s: Settings, g: float) -> tuple[float, str]:
    if s.threshold is not None:
        if not s.threshold > 0:
            raise UserError(f"must be > 0 metres, got {s.threshold}", path="--threshold")
        return float(s.threshold), "given"
    return g * s.delta, "g · delta of the reference view"


def _evaluate_depth(ref: _Reference, recon: Reconstruction, s: Settings) -> Evaluation:
    path = Path(recon.path)
    depth = _read(recon, "scalar")
    _check_size(path, depth, ref)
    depth = np.where(depth > 0, depth, np.nan)
    if not np.isfinite(depth).any():
        raise UserError("the depth map holds no positive value", file=str(path))
    figures, pictures = {}, {}
    scale_length = _scale_length(ref, s)
    _depth_figures(ref, depth, s, figures, pictures, scale_length)
    return Evaluation({"input": {"shape": list(depth.shape)}, "figures": figures}, pictures)


@dataclass(frozen=True)
class StereoPair:
    """A rectified pair in Middlebury's terms: Z = f·B / (d + doffs), d ≥ 0 for points in front.

    Along the baseline axis (u for a horizontal pair, v for a vertical one) a point at pixel w
    of the reference camera is at w − sign·d in the other: sign = +1 when the other camera
    lies on the reference camera's +axis side (Middlebury's im0 → im1: x_right = x_left − d),
    −1 on the − side (Middlebury's disp1: x_left = x_right + d). doffs = sign·(c_other − c_ref)
    with c the principal-point coordinate along the axis.
    """

    focal_px: float
    baseline_m: float
    doffs_px: float
    right: str | None = None
    axis: Literal["x", "y"] = "x"
    sign: int = 1

    def depth_to_disparity(self, depth: np.ndarray) -> np.ndarray:
        with np.errstate(divide="ignore", invalid="ignore"):
            return self.focal_px * self.baseline_m / depth - self.doffs_px

    def disparity_to_depth(self, disparity: np.ndarray) -> np.ndarray:
        with np.errstate(divide="ignore", invalid="ignore"):
            s = disparity + self.doffs_px
            return np.where(s > 0, self.focal_px * self.baseline_m / s, np.nan)

    def to_json(self) -> dict:
        return {"focal_px": self.focal_px, "baseline_m": self.baseline_m, "doffs_px": self.doffs_px,
                "other_camera": self.right, "axis": self.axis, "sign": self.sign,
                "convention": f"Z = f B / (d + doffs); {'u' if self.axis == 'x' else 'v'}_other = "
                              f"{'u' if self.axis == 'x' else 'v'} {'-' if self.sign > 0 else '+'} d"}


def rectified_pair(reference, other, tol: float = 1e-6) -> StereoPair:
    """The pair of PinholeCameras if it is in the stereo normal case, horizontal or vertical:
    the same rotation, the same focal lengths and skew, the same principal-point coordinate
    across the baseline, and the other centre on the reference camera's x axis (or y axis).
    UserError naming the first condition that fails."""
    name = f"cameras {reference.id} and {other.id} are not a rectified pair"
    if not np.allclose(reference.R, other.R, atol=tol):
        angle = math.degrees(math.acos(np.clip((np.trace(reference.R @ other.R.T) - 1) / 2, -1, 1)))
        raise UserError(f"{name}: their rotations differ by {angle:.4g}° (rectify them first)", path="--right")
    if (reference.width, reference.height) != (other.width, other.height):
        raise UserError(f"{name}: image sizes differ", path="--right")
    b = reference.R @ (other.C - reference.C)  # the other centre in the reference camera frame
    B = float(np.linalg.norm(b))
    if B == 0:
        raise UserError(f"{name}: they have the same centre (no baseline)", path="--right")
    k = int(np.argmax(np.abs(b)))
    if k == 2 or np.abs(np.delete(b, k)).max() > 1e-6 * B:
        raise UserError(f"{name}: the baseline in the {reference.id} frame is {np.round(b, 6).tolist()} m, not "
                        "along its x axis (horizontal pair) or y axis (vertical pair)", path="--right")
    Kr, Ko = reference.K, other.K
    across = (1, 2) if k == 0 else (0, 2)  # the principal-point coordinate that must agree
    for (i, j), what in (((0, 0), "fx"), ((1, 1), "fy"), ((0, 1), "skew"), (across, "cy" if k == 0 else "cx")):
        if abs(Kr[i, j] - Ko[i, j]) > tol * max(1.0, abs(Kr[i, j])):
            raise UserError(f"{name}: {what} differs ({Kr[i, j]:.6g} vs {Ko[i, j]:.6g})", path="--right")
    sign = 1 if b[k] > 0 else -1
    c = (0, 2) if k == 0 else (1, 2)
    return StereoPair(float(Kr[k, k]), B, float(sign * (Ko[c] - Kr[c])), other.id, "x" if k == 0 else "y", sign)


def non_occluded(ref: _Reference, pair: StereoPair, disparity_gt: np.ndarray, tolerance: float = 1.0) -> np.ndarray:
    """(H, W) bool: reference pixels the other camera sees — the left-right check of the truth
    disparities: w' = round(w − sign·d) inside the image and |d_other(w') − d| ≤ tolerance."""
    d_other = pair.depth_to_disparity(ref.depth(pair.right))
    H, W = disparity_gt.shape
    v, u = np.mgrid[0:H, 0:W]
    w, size = (u, W) if pair.axis == "x" else (v, H)
    with np.errstate(invalid="ignore"):
        w2 = np.round(w - pair.sign * disparity_gt)
    inside = np.isfinite(w2) & (w2 >= 0) & (w2 <= size - 1)
    w2 = np.where(inside, w2, 0).astype(np.int64)
    d2 = d_other[v, w2] if pair.axis == "x" else d_other[w2, u]
    with np.errstate(invalid="ignore"):
        return inside & np.isfinite(d2) & (np.abs(d2 - disparity_gt) <= tolerance)


def _evaluate_disparity(ref: _Reference, recon: Reconstruction, s: Settings) -> Evaluation:
    path = Path(recon.path)
    if recon.right is not None:
        if recon.right not in ref.ds.cameras:
            raise UserError(f"no camera {recon.right!r}{did_you_mean(recon.right, ref.ds.cameras)}; cameras: "
                            f"{', '.join(ref.ds.cameras)}", path="--right")
        if recon.baseline is not None or recon.doffs is not None:
            raise UserError("give either --right CAM (baseline and doffs from the cameras) or --baseline "
                            "[--doffs], not both", path="--right")
        pair = rectified_pair(ref.camera, ref.ds.cameras[recon.right])
    else:
        if recon.baseline is None:
            raise UserError("a disparity map needs the pair: --right CAM (a rectified camera of the dataset) "
                            "or --baseline B (metres) [--doffs D]", path="--disparity")
        if not recon.baseline > 0:
            raise UserError(f"must be > 0 metres, got {recon.baseline}", path="--baseline")
        pair = StereoPair(float(ref.camera.K[0, 0]), float(recon.baseline), float(recon.doffs or 0.0), None)
    disparity = _read(recon, "scalar")
    _check_size(path, disparity, ref)
    G = ref.depth()
    d_gt = pair.depth_to_disparity(G)
    mb_masks = {"all": np.isfinite(d_gt)}
    note = "all = pixels with ground truth"
    if pair.right is not None:
        mb_masks = {"nonocc": non_occluded(ref, pair, d_gt) & np.isfinite(d_gt), **mb_masks}
        note += f"; nonocc = also seen by {pair.right} (left-right check of the truth, 1 px)"
    else:
        note += "; nonocc needs --right (no occlusion mask without the right camera)"
    mb = {k: em.disparity_metrics(disparity, d_gt, m) for k, m in mb_masks.items()}
    figures: dict = {"middlebury": {"note": note, "pair": pair.to_json(), "masks": mb}}
    pictures: dict = {}
    depth = pair.disparity_to_depth(disparity)
    scale_length = _scale_length(ref, s)
    if np.isfinite(depth).any():
        _depth_figures(ref, depth, s, figures, pictures, scale_length)
    both = np.isfinite(disparity) & np.isfinite(d_gt)
    figures.setdefault("robust_norms", {"scale_length": scale_length})["disparity"] = \
        _robust(disparity[both] - d_gt[both], "px", None)
    diff = disparity - d_gt
    pictures["difference"] = dict(values=diff, possible=np.isfinite(d_gt), estimated=np.isfinite(disparity),
                                  limit=2.0, unit="px", signed=True, title="disparity d - gt")
    pictures["histogram"] = dict(values=diff[both], lo=-4.0, hi=4.0, unit="px", title="disparity error d - gt")
    return Evaluation({"input": {"shape": list(disparity.shape)}, "figures": figures}, pictures)


def _evaluate_normals(ref: _Reference, recon: Reconstruction, s: Settings) -> Evaluation:
    path = Path(recon.path)
    normals = _read(recon, "vector")
    _check_size(path, normals, ref)
    if recon.convention == "diligent":  # x right, y up, z toward the viewer → x right, y down, z forward
        normals = normals * np.array([1.0, -1.0, -1.0])
    norm = np.linalg.norm(normals, axis=-1)
    normals = np.where((norm > 0)[..., None], normals, np.nan)
    truth = ref.truth("normal_camera" if recon.frame == "camera" else "normal_world").astype(np.float64)
    angle = em.angular_error_deg(normals, truth)
    possible = np.isfinite(truth).all(axis=-1)
    masks, rules, unavailable = reference_masks(ref, s)
    g = s.angle_tolerance_deg
    if not g > 0:
        raise UserError(f"must be > 0 degrees, got {g}", path="--angle-tolerance")
    zero = np.where(possible, 0.0, np.nan)
    rv = {"unit": "deg", "g": g, "g_rule": "given (--angle-tolerance)", "delta": s.delta, "masks": {},
          "rules": rules, "unavailable": unavailable}
    nm = {"frame": recon.frame, "convention": recon.convention, "masks": {}}
    for name, mask in masks.items():
        mask = mask & possible
        rv["masks"][name] = em.accuracy_completeness(angle, zero, mask, g, s.delta)
        nm["masks"][name] = em.normal_metrics(angle, mask)
    est = np.isfinite(angle)
    figures = {"normals": nm, "reference_view": rv,
               "robust_norms": {"angle": _robust(angle[est & possible], "deg", None)}}
    pictures = {
        "difference": dict(values=angle, possible=possible, estimated=est, limit=2 * g, unit="deg", signed=False,
                           title="angular error"),
        "histogram": dict(values=angle[est & possible], lo=0.0, hi=3 * g, unit="deg", title="angular error"),
    }
    return Evaluation({"input": {"shape": list(normals.shape)}, "figures": figures}, pictures)


def _evaluate_surface_file(ref: _Reference, recon: Reconstruction, s: Settings) -> Evaluation:
    data = read_surface(recon.path, need_faces=recon.kind == "mesh")
    points, faces = data.points, None
    if data.faces is not None:
        # one point per position: STL files repeat every vertex for each of its faces
        points, inverse = np.unique(points, axis=0, return_inverse=True)
        if recon.kind == "mesh":
            faces = inverse.reshape(-1)[data.faces]
    g, g_rule = _tolerance(ref, s)
    threshold, t_rule = _threshold(s, g)
    if s.threshold is None:
        t_rule = f"g · delta, g = {g_rule}"
    cameras = list(ref.ds.cameras)
    surface, signed = _surface_family(ref, points, faces, s, threshold, t_rule, cameras)
    scale_length = _scale_length(ref, s)
    L = scale_length["value"]
    norms = {"scale_length": scale_length, "surface": _robust(signed, "m", L)}
    if s.register:
        from generator.evaluate.surface import border_points

        b = CLOUD_BORDER_M if s.border is None else float(s.border)
        if b < 0:
            raise UserError(f"must be >= 0 metres, got {b}", path="--border")
        norms["surface"]["registration"] = _registration(
            ref, points, border_points(points, b), f"points within {b:g} m of the cloud's border", s, L)
    figures = {"surface": surface, "robust_norms": norms}
    finite = np.isfinite(signed)
    pictures = {
        "ply": dict(points=points, values=signed, limit=threshold, faces=faces),
        "histogram": dict(values=signed[finite], lo=-3 * threshold, hi=3 * threshold, unit="mm", unit_factor=1000.0,
                          title="signed distance to the true surface"),
    }
    return Evaluation({"input": {"points": int(len(points)), "faces": int(len(faces)) if faces is not None else 0},
                       "figures": figures}, pictures)


# kind → (evaluation, needs a reference camera)
KINDS: dict[str, tuple[Callable[[_Reference, Reconstruction, Settings], Evaluation], bool]] = {
    "depth": (_evaluate_depth, True),
    "disparity": (_evaluate_disparity, True),
    "normals": (_evaluate_normals, True),
    "cloud": (_evaluate_surface_file, False),
    "mesh": (_evaluate_surface_file, False),
}


def evaluate(dataset_dir: str | Path, reconstruction: Reconstruction, camera: str | None = None,
             settings: Settings = Settings()) -> Evaluation:
    """Score ``reconstruction`` against the dataset in ``dataset_dir``; see the module docstring."""
    if reconstruction.kind not in KINDS:
        raise UserError(f"unknown reconstruction kind {reconstruction.kind!r}; known: {', '.join(KINDS)}")
    run, need_camera = KINDS[reconstruction.kind]
    if not settings.delta > 0:
        raise UserError(f"must be > 0, got {settings.delta}", path="--delta")
    ref = _Reference(dataset_dir, camera, need_camera)
    result = run(ref, reconstruction, settings)
    path = Path(reconstruction.path)
    report = {
        "schema": 1,
        "tool": f"plasterbench evaluate {__version__}",
        "dataset": str(ref.root),
        "scene": ref.ds.manifest["scene"]["name"],
        "camera": ref.camera_id,
        "input": {"kind": reconstruction.kind, "file": str(path), "format": path.suffix.lower().lstrip("."),
                  **{k: v for k, v in asdict(reconstruction).items() if k not in ("kind", "path") and v is not None
                     and (reconstruction.kind == "normals" or k not in ("frame", "convention"))},
                  **result.report["input"]},
        "parameters": asdict(settings),
        "figures": result.report["figures"],
    }
    return replace(result, report=_clean(report))


def default_output(dataset_dir: str | Path, reconstruction: Reconstruction, name: str | None = None) -> Path:
    """DATASET/evaluations/<name>/, name = the input file's stem by default."""
    return Path(dataset_dir) / "evaluations" / (name or Path(reconstruction.path).stem)


def write_evaluation(result: Evaluation, out_dir: str | Path, pictures: bool = True) -> list[str]:
    """Write evaluation.json and the pictures into ``out_dir``; return the written file names."""
    from generator import io
    from generator.evaluate.inputs import write_colored_ply
    from generator.evaluate.report import difference_picture, error_colors, histogram_picture

    out = Path(out_dir)
    written = []
    if pictures:
        p = result.pictures
        if "difference" in p:
            io.write_png(out / "difference.png", difference_picture(**p["difference"]))
            written.append("difference.png")
        if "histogram" in p:
            io.write_png(out / "histogram.png", histogram_picture(**p["histogram"]))
            written.append("histogram.png")
        if "ply" in p:
            q = p["ply"]
            colours = error_colors(q["values"], q["limit"], signed=True)
            colours[~np.isfinite(q["values"])] = (128, 128, 128)
            write_colored_ply(out / "errors.ply", q["points"], colours, q["values"].astype(np.float32), q["faces"])
            written.append("errors.ply")
    report = dict(result.report, files=sorted(["evaluation.json", *written]))
    io.write_json(out / "evaluation.json", report)
    result.report["files"] = report["files"]
    return report["files"]

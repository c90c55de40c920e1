"""Exports of a rendered dataset to the formats reconstruction tools read (numpy/OpenCV/trimesh, no renderer).

``export(DIR, "colmap")`` writes ``DIR/exports/colmap/``; :data:`EXPORTERS` maps each format name to
its writer ``writer(ds, out, options) -> dict`` (the summary that also goes to
``plasterbench_export.json`` in the export folder). Conventions of each format follow its own
documentation (``../shared/FORMATS.md``); where that is silent the choice is written into the
export's ``plasterbench_export.json`` under ``conventions``.

Which images: for every camera, its first shot in manifest order (``ExportOptions.shot_filter``:
the first shot whose id contains that substring; cameras without one are left out). The
rectified cameras of stereo pairs are resampled copies of the originals (same centres), so the
multi-view formats (colmap, mvsnet, ply) leave them out; middlebury and the opencv stereo files
are made of them.

Formats and layout under ``DIR/exports/<format>/``:

- ``colmap``: ``sparse/0/{cameras,images,points3D}.txt`` and ``images/<shot>.png`` (8-bit).
- ``mvsnet``: ``images/%08d.jpg``, ``cams/%08d_cam.txt``, ``pair.txt``, ``depths/%08d.pfm``.
- ``middlebury``: ``<pair>/{im0.png, im1.png, calib.txt, disp0.pfm, disp1.pfm, mask0nocc.png, mask1nocc.png}``.
- ``diligent``: ``<block>PNG/{001.png…, filenames.txt, light_directions.txt, light_intensities.txt,
  mask.png, Normal_gt.png, Normal_gt.npy}``.
- ``ply``: ``clouds/<camera>.ply``, ``fused.ply``, ``meshes/<object>.ply``, ``meshes/scene.ply``.
- ``opencv``: ``cameras/<camera>.yml``, ``projectors/<projector>.yml``, ``stereo/<pair>.yml``.
"""

from __future__ import annotations

import json
import math
import os
import shutil
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from generator import io
from generator.cameras.camera import PinholeCamera
from generator.dataset.reader import Dataset, load
from generator.errors import UserError, did_you_mean
from generator.evaluate.inputs import write_pfm

EXPORT_INFO = "plasterbench_export.json"


class NothingToExport(UserError):
    """The dataset has nothing this format holds (no stereo pair, no photometric set, no matching
    shot). ``--format all`` skips the format; asking for it by name is an error."""


@dataclass(frozen=True)
class ExportOptions:
    """What to export and how.

    Attributes
    ----------
    shot_filter : str or None
        Per camera, export the first shot whose id contains this substring (default: the first shot).
    blocks : tuple of str or None
        Only cameras (pairs, photometric sets) of these acquisition blocks (default: all).
    points : int
        colmap: number of ground-truth points sampled into points3D.txt (0: an empty file).
    spacing : float
        ply: voxel size of the fused cloud, metres.
    jpeg_quality : int
        mvsnet: JPEG quality of images/%08d.jpg.
    depth_num : int
        mvsnet: DEPTH_NUM, the number of depth hypotheses written into the cam files.
    pair_points : int
        mvsnet: ground-truth points sampled per view for the pair.txt view-selection score.
    """

    shot_filter: str | None = None
    blocks: tuple[str, ...] | None = None
    points: int = 0
    spacing: float = 0.002
    jpeg_quality: int = 95
    depth_num: int = 192
    pair_points: int = 3000

    def check(self) -> None:
        if self.points < 0:
            raise UserError(f"must be >= 0, got {self.points}", path="--points")
        if not (self.spacing > 0 and math.isfinite(self.spacing)):
            raise UserError(f"must be a positive number of metres, got {self.spacing}", path="--spacing")
        if not 1 <= self.jpeg_quality <= 100:
            raise UserError(f"must be within 1..100, got {self.jpeg_quality}", path="--jpeg-quality")
        if self.depth_num < 2:
            raise UserError(f"must be >= 2, got {self.depth_num}", path="--depth-num")
        if self.pair_points < 1:
            raise UserError(f"must be >= 1, got {self.pair_points}", path="pair_points")


# --------------------------------------------------------------------------------------------
# Selection: which cameras and shots


@dataclass(frozen=True, eq=False)
class View:
    """One exported image: a camera and the shot that gives its picture."""

    camera: PinholeCamera
    shot: dict

    @property
    def id(self) -> str:
        return self.camera.id


def camera_file(ds: Dataset, camera_id: str) -> dict:
    """The camera's JSON file (cameras/<id>.json) as a dict."""
    return io.read_json(ds.root / ds.manifest["cameras"][camera_id]["file"])


def is_rectified(ds: Dataset, camera_id: str) -> bool:
    return "rectified" in camera_file(ds, camera_id)


def _check_blocks(ds: Dataset, opts: ExportOptions) -> None:
    if opts.blocks is None:
        return
    known = {entry.get("block") for entry in ds.manifest["cameras"].values()}
    known |= {rel.split("/", 1)[1].rsplit(".", 1)[0] for rel in ds.manifest["files"] if rel.startswith("photometric/")}
    for b in opts.blocks:
        if b not in known:
            raise UserError(f"no acquisition block {b!r}{did_you_mean(b, known)}; blocks: {', '.join(sorted(known))}",
                            path="--block")


def _in_blocks(ds: Dataset, camera_id: str, opts: ExportOptions) -> bool:
    return opts.blocks is None or ds.manifest["cameras"][camera_id].get("block") in opts.blocks


def pick_shot(ds: Dataset, camera_id: str, shot_filter: str | None) -> dict | None:
    """The camera's first shot (manifest order) whose id contains ``shot_filter``; None if none."""
    for s in ds.shots:
        if s["camera"] == camera_id and (shot_filter is None or shot_filter in s["id"]):
            return s
    return None


def select_views(ds: Dataset, opts: ExportOptions, rectified: bool = False) -> list[View]:
    """Cameras in manifest order (originals, or with ``rectified`` also the rectified ones), each
    with its chosen shot; UserError when no camera has a shot matching the filter."""
    _check_blocks(ds, opts)
    views = []
    for cid, cam in ds.cameras.items():
        if not _in_blocks(ds, cid, opts) or (not rectified and is_rectified(ds, cid)):
            continue
        shot = pick_shot(ds, cid, opts.shot_filter)
        if shot is not None:
            views.append(View(cam, shot))
    if not views:
        ids = [s["id"] for s in ds.shots]
        what = f"no shot id contains {opts.shot_filter!r}" if opts.shot_filter else "no camera has a shot"
        raise NothingToExport(f"{what} (shots: {', '.join(ids[:8])}{', …' if len(ids) > 8 else ''})",
                        file=str(ds.root), path="--shot-filter" if opts.shot_filter else None)
    return views


# --------------------------------------------------------------------------------------------
# Small helpers


def image8(ds: Dataset, shot: dict) -> np.ndarray:
    """(H, W, 3) uint8 RGB: the delivered 16-bit sRGB PNG reduced to 8 bits, round(v / 257)."""
    png = ds.image(shot["id"], "png")
    if png.dtype == np.uint8:
        return png
    return np.round(png.astype(np.float64) / 257.0).astype(np.uint8)


def _fmt(x: float) -> str:
    """A float in the shortest text that reads back to the same float64."""
    x = float(x)
    if x == 0.0:
        return "0"
    return repr(x)


def distortion(ds: Dataset, camera_id: str) -> list[float]:
    """The camera's distortion coefficients (OpenCV order k1 k2 p1 p2 [k3 [k4 k5 k6]]), [] for none."""
    coeffs = camera_file(ds, camera_id).get("distortion", {}).get("coefficients", []) or []
    return [float(c) for c in coeffs]


def rotation_to_quaternion(R: np.ndarray) -> np.ndarray:
    """(4,) Hamilton unit quaternion (w, x, y, z), w >= 0, of the rotation matrix R (Shepperd's method)."""
    R = np.asarray(R, dtype=float)
    tr = np.trace(R)
    if tr > 0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = [(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s]
    q = np.array(q)
    q /= np.linalg.norm(q)
    return -q if q[0] < 0 else q


def sample_truth_points(ds: Dataset, views: list[View], per_view: int | None = None, total: int | None = None,
                        seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ground-truth surface points drawn from the views' ``position`` maps (pixel centres).

    Either ``per_view`` points from every view, or ``total`` points drawn uniformly from all
    their surface pixels together. Returns (N, 3) world points, (N,) source view index and
    (N, 2) integer pixel (column, row) in that view.
    """
    rng = np.random.default_rng(seed)
    maps = []
    counts = []
    for view in views:
        P = ds.truth(view.id, "position")
        hit = np.isfinite(P).all(axis=-1)
        rows, cols = np.nonzero(hit)
        maps.append((P, rows, cols))
        counts.append(len(rows))
    if total is not None:
        n_all = int(sum(counts))
        pick = np.sort(rng.choice(n_all, min(total, n_all), replace=False)) if n_all else np.zeros(0, int)
        offsets = np.cumsum([0, *counts])
    X, src, px = [], [], []
    for i, (P, rows, cols) in enumerate(maps):
        if total is not None:
            k = pick[(pick >= offsets[i]) & (pick < offsets[i + 1])] - offsets[i]
        else:
            k = rng.choice(len(rows), min(per_view, len(rows)), replace=False) if len(rows) else np.zeros(0, int)
        X.append(P[rows[k], cols[k]].astype(np.float64))
        src.append(np.full(len(k), i))
        px.append(np.stack([cols[k], rows[k]], axis=-1))
    if not X:
        return np.zeros((0, 3)), np.zeros(0, int), np.zeros((0, 2), int)
    return np.concatenate(X), np.concatenate(src), np.concatenate(px)


def _sample_depth(depth: np.ndarray, u: np.ndarray, v: np.ndarray, jump: float = 0.05) -> np.ndarray:
    """Depth at (u, v): bilinear between the four pixel centres where all four have a surface
    within ``jump`` (relative) of each other, else the nearest pixel's value."""
    h, w = depth.shape
    u0 = np.clip(np.floor(u).astype(int), 0, w - 1)
    v0 = np.clip(np.floor(v).astype(int), 0, h - 1)
    u1, v1 = np.minimum(u0 + 1, w - 1), np.minimum(v0 + 1, h - 1)
    fu, fv = np.clip(u - u0, 0, 1), np.clip(v - v0, 0, 1)
    d = np.stack([depth[v0, u0], depth[v0, u1], depth[v1, u0], depth[v1, u1]])
    lo, hi = d.min(axis=0), d.max(axis=0)
    with np.errstate(invalid="ignore"):  # inf − inf where no surface: not smooth
        smooth = np.isfinite(hi) & (hi - lo <= jump * lo)
    d_safe = np.where(smooth, d, 0.0)
    bil = (d_safe[0] * (1 - fu) * (1 - fv) + d_safe[1] * fu * (1 - fv) + d_safe[2] * (1 - fu) * fv
           + d_safe[3] * fu * fv)
    un = np.clip(np.round(u).astype(int), 0, w - 1)
    vn = np.clip(np.round(v).astype(int), 0, h - 1)
    return np.where(smooth, bil, depth[vn, un])


def visibility(ds: Dataset, views: list[View], X: np.ndarray, tol: float = 2e-3) -> tuple[np.ndarray, np.ndarray]:
    """Which views see which points, and where.

    A view sees X when X projects inside its image (within the outer pixel edges), in front of
    it, and its ground-truth depth sampled there equals X's depth within ``tol`` (relative).

    Returns (V, N) bool and (V, N, 2) float64 OpenCV pixels.
    """
    seen = np.zeros((len(views), len(X)), dtype=bool)
    uv = np.zeros((len(views), len(X), 2))
    for i, view in enumerate(views):
        cam = view.camera
        z = cam.world_to_camera(X)[:, 2]
        p = cam.project(X) if len(X) else np.zeros((0, 2))
        uv[i] = p
        inside = (z > 0) & (p[:, 0] >= -0.5) & (p[:, 0] <= cam.width - 0.5) & (p[:, 1] >= -0.5) \
            & (p[:, 1] <= cam.height - 0.5)
        depth = ds.truth(view.id, "depth").astype(np.float64)
        zd = _sample_depth(depth, p[inside, 0], p[inside, 1])
        ok = np.zeros(len(X), dtype=bool)
        ok[inside] = np.isfinite(zd) & (np.abs(zd - z[inside]) <= tol * z[inside])
        seen[i] = ok
    return seen, uv


def _summary_header(ds: Dataset, fmt: str, opts: ExportOptions) -> dict:
    m = ds.manifest
    return {"format": fmt, "dataset": str(ds.root.resolve()), "scene": m["scene"]["name"],
            "scene_sha256": m["scene"]["sha256"], "generator": m["generator"].get("version"),
            "options": {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(opts).items()}}


def _write_info(out: Path, info: dict) -> None:
    io.write_json(out / EXPORT_INFO, info)


# --------------------------------------------------------------------------------------------
# COLMAP


def colmap_camera(cam: PinholeCamera, coeffs: list[float]) -> tuple[str, list[float]]:
    """COLMAP model name and PARAMS of a camera: PINHOLE (no distortion), OPENCV (k1 k2 p1 p2) or
    FULL_OPENCV (k1 k2 p1 p2 k3 k4 k5 k6); cx, cy shifted by +0.5 (COLMAP's pixel centres)."""
    K = cam.K
    if K[0, 1] != 0.0:
        raise UserError(f"camera {cam.id!r} has skew {K[0, 1]}: COLMAP's camera models have no skew "
                        "(export mvsnet or opencv instead, whose K keeps it)")
    base = [K[0, 0], K[1, 1], K[0, 2] + 0.5, K[1, 2] + 0.5]
    if not any(coeffs):
        return "PINHOLE", base
    if len(coeffs) <= 4 or (len(coeffs) == 5 and coeffs[4] == 0.0):
        return "OPENCV", base + (coeffs + [0.0] * 4)[:4]
    if len(coeffs) <= 8:
        return "FULL_OPENCV", base + (coeffs + [0.0] * 8)[:8]
    raise UserError(f"camera {cam.id!r}: {len(coeffs)} distortion coefficients; COLMAP's OpenCV models take "
                    "at most 8 (k1 k2 p1 p2 k3 k4 k5 k6)")


def export_colmap(ds: Dataset, out: Path, opts: ExportOptions) -> dict:
    views = select_views(ds, opts)
    cams_key: dict[tuple, int] = {}
    camera_lines, image_rows = [], []
    for view in views:
        model, params = colmap_camera(view.camera, distortion(ds, view.id))
        key = (model, view.camera.width, view.camera.height, tuple(params))
        if key not in cams_key:
            cams_key[key] = len(cams_key) + 1
            camera_lines.append(f"{cams_key[key]} {model} {view.camera.width} {view.camera.height} "
                                + " ".join(_fmt(p) for p in params))
        image_rows.append(cams_key[key])

    observations: list[list[str]] = [[] for _ in views]
    point_lines = []
    if opts.points:
        X, src, px = sample_truth_points(ds, views, total=opts.points)
        seen, uv = visibility(ds, views, X)
        colours = {}
        for i in np.unique(src):
            colours[int(i)] = image8(ds, views[int(i)].shot)
        for k in range(len(X)):
            if not seen[:, k].any():  # only at a silhouette, where even its own view's depth disagrees
                continue
            track = []
            for i in np.nonzero(seen[:, k])[0]:
                idx = len(observations[i])
                observations[i].append(f"{_fmt(uv[i, k, 0] + 0.5)} {_fmt(uv[i, k, 1] + 0.5)} {k + 1}")
                track.append(f"{i + 1} {idx}")
            rgb = colours[int(src[k])][px[k, 1], px[k, 0]]
            point_lines.append(f"{k + 1} {_fmt(X[k, 0])} {_fmt(X[k, 1])} {_fmt(X[k, 2])} "
                               f"{int(rgb[0])} {int(rgb[1])} {int(rgb[2])} 0 " + " ".join(track))

    sparse = out / "sparse" / "0"
    io.atomic_write_text(sparse / "cameras.txt", "\n".join([
        "# Camera list with one line of data per camera:",
        "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]",
        f"# Number of cameras: {len(camera_lines)}",
        "# plasterbench: cx, cy are COLMAP's (centre of the top-left pixel at (0.5, 0.5)) = OpenCV's + 0.5",
        *camera_lines]) + "\n")
    lines = ["# Image list with two lines of data per image:",
             "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME",
             "#   POINTS2D[] as (X, Y, POINT3D_ID)",
             f"# Number of images: {len(views)}, mean observations per image: "
             f"{sum(map(len, observations)) / max(1, len(views)):.1f}"]
    images = []
    for i, view in enumerate(views):
        q = rotation_to_quaternion(view.camera.R)
        t = view.camera.t
        name = f"{view.shot['id']}.png"
        lines.append(f"{i + 1} " + " ".join(_fmt(v) for v in (*q, *t)) + f" {image_rows[i]} {name}")
        lines.append(" ".join(observations[i]))
        io.write_png(out / "images" / name, image8(ds, view.shot))
        images.append({"image_id": i + 1, "camera_id": image_rows[i], "name": name, "camera": view.id,
                       "shot": view.shot["id"]})
    io.atomic_write_text(sparse / "images.txt", "\n".join(lines) + "\n")
    io.atomic_write_text(sparse / "points3D.txt", "\n".join([
        "# 3D point list with one line of data per point:",
        "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)",
        f"# Number of points: {len(point_lines)}",
        "# plasterbench: ground-truth surface points (exact, ERROR 0)" if point_lines else
        "# plasterbench: empty (export with --points N for ground-truth points)",
        *point_lines]) + "\n")
    io.atomic_write_text(out / "README.txt", "\n".join([
        "COLMAP text model of a plasterbench dataset, with the ground-truth poses (no SfM needed).",
        "",
        "  colmap image_undistorter --image_path images --input_path sparse/0 --output_path dense",
        "  colmap patch_match_stereo --workspace_path dense",
        "  colmap stereo_fusion --workspace_path dense --output_path dense/fused.ply",
        "",
        "patch_match_stereo takes each image's depth range from the sparse points: export with",
        "--points N (e.g. 20000) to give it ground-truth points.",
        "Images: the delivered 16-bit sRGB PNGs reduced to 8 bits (round(v / 257)).", ""]))
    return {"images": images, "cameras": len(camera_lines), "points": len(point_lines),
            "conventions": {
                "pixels": "COLMAP: centre of the top-left pixel at (0.5, 0.5); cx_colmap = cx_opencv + 0.5, "
                          "points2D likewise",
                "pose": "images.txt QW QX QY QZ: Hamilton quaternion of R (world to camera), TX TY TZ = t = -R C",
                "images": "images/<shot>.png, 8-bit RGB, converted from the 16-bit sRGB PNG as round(v / 257)",
                "points3D": "ground-truth surface points drawn uniformly from the views' position maps (seed 0); "
                            "track: the views whose truth depth at the projection agrees within 0.2 %"}}


# --------------------------------------------------------------------------------------------
# MVSNet


def _angle_score(theta_deg: np.ndarray, theta0: float = 5.0, sigma_low: float = 1.0,
                 sigma_high: float = 10.0) -> np.ndarray:
    """MVSNet's G(θ) = exp(−(θ − θ0)²/(2σ²)), σ = 1 below θ0 and 10 above."""
    sigma = np.where(theta_deg <= theta0, sigma_low, sigma_high)
    return np.exp(-((theta_deg - theta0) ** 2) / (2 * sigma**2))


def view_selection_scores(views: list[View], X: np.ndarray, seen: np.ndarray) -> np.ndarray:
    """(V, V) MVSNet scores: s(i, j) = Σ over points seen by both of G(θ_ij(p)), θ the angle at
    p between the rays to the two camera centres; the diagonal is 0."""
    V = len(views)
    scores = np.zeros((V, V))
    rays = []
    for view in views:
        d = view.camera.C[None, :] - X
        rays.append(d / np.linalg.norm(d, axis=1, keepdims=True))
    for i in range(V):
        for j in range(i + 1, V):
            both = seen[i] & seen[j]
            if not both.any():
                continue
            cos = np.clip(np.sum(rays[i][both] * rays[j][both], axis=1), -1.0, 1.0)
            s = float(_angle_score(np.degrees(np.arccos(cos))).sum())
            scores[i, j] = scores[j, i] = s
    return scores


def export_mvsnet(ds: Dataset, out: Path, opts: ExportOptions) -> dict:
    import cv2

    views, skipped = [], []
    depths = {}
    for view in select_views(ds, opts):
        d = ds.truth(view.id, "depth")
        if not np.isfinite(d).any():
            skipped.append(view.id)
            continue
        views.append(view)
        depths[view.id] = d
    if not views:
        raise NothingToExport("no selected camera sees a surface", file=str(ds.root))
    X, _, _ = sample_truth_points(ds, views, per_view=opts.pair_points)
    seen, _ = visibility(ds, views, X)
    scores = view_selection_scores(views, X, seen)
    index = []
    for i, view in enumerate(views):
        cam, d = view.camera, depths[view.id]
        finite = d[np.isfinite(d)]
        dmin, dmax = float(finite.min()), float(finite.max())
        interval = (dmax - dmin) / (opts.depth_num - 1)
        E = np.eye(4)
        E[:3, :3], E[:3, 3] = cam.R, cam.t
        text = ["extrinsic", *(" ".join(_fmt(v) for v in row) for row in E), "", "intrinsic",
                *(" ".join(_fmt(v) for v in row) for row in cam.K), "",
                f"{_fmt(dmin)} {_fmt(interval)} {opts.depth_num} {_fmt(dmax)}"]
        io.atomic_write_text(out / "cams" / f"{i:08d}_cam.txt", "\n".join(text) + "\n")
        rgb = image8(ds, view.shot)
        ok, buf = cv2.imencode(".jpg", np.ascontiguousarray(rgb[..., ::-1]),
                               [cv2.IMWRITE_JPEG_QUALITY, int(opts.jpeg_quality)])
        if not ok:  # pragma: no cover - OpenCV refuses only invalid arrays
            raise OSError("JPEG encoding failed")
        io.atomic_write_bytes(out / "images" / f"{i:08d}.jpg", buf.tobytes())
        write_pfm(out / "depths" / f"{i:08d}.pfm", np.where(np.isfinite(d), d, 0.0).astype(np.float32))
        index.append({"index": i, "camera": view.id, "shot": view.shot["id"], "depth_min": dmin, "depth_max": dmax})
    lines = [str(len(views))]
    for i in range(len(views)):
        order = [j for j in np.argsort(-scores[i], kind="stable") if j != i and scores[i, j] > 0][:10]
        lines.append(str(i))
        lines.append(" ".join([str(len(order)), *(f"{j} {scores[i, j]:.6f}" for j in order)]))
    io.atomic_write_text(out / "pair.txt", "\n".join(lines) + "\n")
    return {"views": index, "skipped_no_surface": skipped, "pair_points": int(len(X)),
            "conventions": {
                "cams": "extrinsic: 4x4 world-to-camera [R t; 0 0 0 1] (OpenCV axes); intrinsic: K in OpenCV pixels "
                        "(the centre of the top-left pixel at (0, 0)); metres",
                "depth_range": "DEPTH_MIN, DEPTH_MAX: the smallest and largest ground-truth depth of the view; "
                               "DEPTH_INTERVAL = (DEPTH_MAX - DEPTH_MIN) / (DEPTH_NUM - 1)",
                "depths": "depths/%08d.pfm: ground-truth camera-z depth, metres, float32; 0 where there is no surface "
                          "(MVSNet's loaders mask depth > 0)",
                "images": "images/%08d.jpg from the 16-bit sRGB PNG reduced to 8 bits, JPEG quality "
                          f"{opts.jpeg_quality}",
                "pair": "pair.txt: up to 10 views per reference, best first, by the MVSNet score summed over "
                        f"shared ground-truth points ({opts.pair_points} per view, seed 0): "
                        "exp(-(theta - 5)^2 / (2 sigma^2)), sigma 1 below 5 degrees and 10 above; views with "
                        "score 0 are left out"}}


# --------------------------------------------------------------------------------------------
# Middlebury 2014


def _rot90_camera_K(K: np.ndarray, width: int) -> np.ndarray:
    """K of the image turned 90° counter-clockwise (``np.rot90``): u' = v, v' = W − 1 − u."""
    A = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, width - 1.0], [0.0, 0.0, 1.0]])  # old pixel → new pixel
    M = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # old camera frame → new: x' = y, y' = −x
    return A @ K @ M.T  # [[f, 0, cy], [0, f, W − 1 − cx], [0, 0, 1]] for a K without skew


def _shot_like(ds: Dataset, camera_id: str, suffix: str, shot_filter: str | None) -> dict | None:
    """The camera's shot showing the same frame (same id after the camera id), else its chosen one."""
    for s in ds.shots:
        if s["camera"] == camera_id and s["id"][len(camera_id):] == suffix:
            return s
    return pick_shot(ds, camera_id, shot_filter)


def export_middlebury(ds: Dataset, out: Path, opts: ExportOptions) -> dict:
    _check_blocks(ds, opts)
    pairs = {name: p for name, p in ds.manifest.get("pairs", {}).items()
             if opts.blocks is None or p.get("block") in opts.blocks}
    if not pairs:
        raise NothingToExport("the dataset has no rectified stereo pairs (a triplet block makes them)",
                              file=str(ds.root))
    written = []
    for name, entry in pairs.items():
        c0, c1 = entry["cam0"], entry["cam1"]
        shot0 = pick_shot(ds, c0, opts.shot_filter)
        if shot0 is None:
            continue
        shot1 = _shot_like(ds, c1, shot0["id"][len(c0):], opts.shot_filter)
        if shot1 is None:
            continue
        cam0, cam1 = ds.cameras[c0], ds.cameras[c1]
        vertical = entry["axis"] == "vertical"
        turn = (lambda a: np.ascontiguousarray(np.rot90(a))) if vertical else (lambda a: a)
        K0, K1 = cam0.K, cam1.K
        width, height = cam0.width, cam0.height
        if vertical:
            K0, K1 = _rot90_camera_K(K0, cam0.width), _rot90_camera_K(K1, cam1.width)
            width, height = height, width
        folder = out / name
        d0 = turn(ds.truth(c0, "disparity")).astype(np.float32)
        d1 = turn(ds.truth(c1, "disparity")).astype(np.float32)
        d0 = np.where(np.isfinite(d0), d0, np.inf).astype(np.float32)
        d1 = np.where(np.isfinite(d1), d1, np.inf).astype(np.float32)
        write_pfm(folder / "disp0.pfm", d0)
        write_pfm(folder / "disp1.pfm", d1)
        io.write_png(folder / "mask0nocc.png", turn(ds.truth(c0, "nonocc")).astype(np.uint8))
        io.write_png(folder / "mask1nocc.png", turn(ds.truth(c1, "nonocc")).astype(np.uint8))
        io.write_png(folder / "im0.png", turn(image8(ds, shot0)))
        io.write_png(folder / "im1.png", turn(image8(ds, shot1)))
        finite = np.concatenate([d0[np.isfinite(d0)], d1[np.isfinite(d1)]])
        dmin = float(finite.min()) if len(finite) else 0.0
        dmax = float(finite.max()) if len(finite) else 0.0
        doffs = float(K1[0, 2] - K0[0, 2])

        def kmat(K):
            return f"[{_fmt(K[0, 0])} 0 {_fmt(K[0, 2])}; 0 {_fmt(K[1, 1])} {_fmt(K[1, 2])}; 0 0 1]"

        calib = [f"cam0={kmat(K0)}", f"cam1={kmat(K1)}", f"doffs={_fmt(doffs)}",
                 f"baseline={_fmt(entry['baseline'] * 1000.0)}", f"width={width}", f"height={height}",
                 f"ndisp={int(math.ceil(max(dmax, 0.0))) + 1}", "isint=0",
                 f"vmin={int(math.floor(dmin))}", f"vmax={int(math.ceil(dmax))}", "dyavg=0", "dymax=0"]
        io.atomic_write_text(folder / "calib.txt", "\n".join(calib) + "\n")
        written.append({"pair": name, "axis": entry["axis"], "turned_90_ccw": vertical, "cam0": c0, "cam1": c1,
                        "im0": shot0["id"], "im1": shot1["id"], "disparity_range": [dmin, dmax],
                        "negative_disparities": bool(dmin < 0)})
    if not written:
        raise NothingToExport(f"no rectified camera has a shot containing {opts.shot_filter!r}", path="--shot-filter")
    return {"pairs": written, "conventions": {
        "calib": "cam0/cam1 in OpenCV pixels (the centre of the top-left pixel at (0, 0)); baseline in mm; "
                 "Z[mm] = baseline * f / (d + doffs); doffs = cx1 - cx0",
        "disparity": "disp0.pfm, disp1.pfm: d = x0 - x1 > 0, float32 PFM little-endian, +inf = unknown "
                     "(no surface)",
        "masks": "mask0nocc.png / mask1nocc.png: 255 non-occluded (evaluated), 128 occluded in the other view, "
                 "0 no ground truth",
        "images": "im0.png / im1.png: 8-bit RGB, from the 16-bit sRGB PNG as round(v / 257)",
        "vertical_pairs": "Middlebury pairs are horizontal: a vertical pair (top = cam0, bottom = cam1) is turned "
                          "90 degrees counter-clockwise (numpy.rot90: u' = v, v' = W - 1 - u), so the top camera "
                          "becomes the left one; every file and calib.txt describe the turned images",
        "ndisp": "ceil(largest disparity of disp0/disp1) + 1; vmin/vmax: floor/ceil of the disparity range"}}


# --------------------------------------------------------------------------------------------
# DiLiGenT


def opencv_to_diligent(v: np.ndarray) -> np.ndarray:
    """Camera-frame vectors from OpenCV axes (x right, y down, z forward) to DiLiGenT's (x right,
    y up, z toward the viewer): (x, −y, −z)."""
    v = np.asarray(v, dtype=np.float64)
    return v * np.array([1.0, -1.0, -1.0])


def export_diligent(ds: Dataset, out: Path, opts: ExportOptions) -> dict:
    _check_blocks(ds, opts)
    tables = sorted(rel for rel in ds.manifest["files"] if rel.startswith("photometric/") and rel.endswith(".json"))
    sets = []
    for rel in tables:
        block = Path(rel).stem
        if opts.blocks is not None and block not in opts.blocks:
            continue
        table = io.read_json(ds.root / rel)
        cam_id = table["camera"]
        cam = ds.cameras[cam_id]
        rows = table["images"]
        linear = [ds.image(row["shot"], "exr").astype(np.float64) for row in rows]
        peak = max(float(np.percentile(rgb.max(axis=-1), 99.9)) for rgb in linear)
        scale = 1.0 / peak if peak > 0 else 1.0
        folder = out / f"{block}PNG"
        names = []
        for k, rgb in enumerate(linear):
            name = f"{k + 1:03d}.png"
            io.write_png(folder / name, np.round(np.clip(rgb * scale, 0.0, 1.0) * 65535.0).astype(np.uint16))
            names.append(name)
        target = np.asarray(table["target"], dtype=float)
        dirs, intens = [], []
        for row in rows:
            to_light = np.asarray(row["position"], dtype=float) - target
            dist = float(np.linalg.norm(to_light))
            dirs.append(opencv_to_diligent(cam.R @ (to_light / dist)))
            # the irradiance factor at the target, in the 16-bit image's units (value / 65535):
            # value/65535 / intensity = albedo · cos θ there (L = albedo/π · I · cos θ / r²)
            intens.append(np.asarray(row["intensity"], dtype=float) * scale / (math.pi * dist**2))
        io.atomic_write_text(folder / "filenames.txt", "\n".join(names) + "\n")
        io.atomic_write_text(folder / "light_directions.txt",
                             "\n".join(" ".join(_fmt(x) for x in d) for d in dirs) + "\n")
        io.atomic_write_text(folder / "light_intensities.txt",
                             "\n".join(" ".join(_fmt(x) for x in e) for e in intens) + "\n")
        mask = ds.truth(cam_id, "mask")
        io.write_png(folder / "mask.png", np.where(mask > 0, 255, 0).astype(np.uint8))
        n = opencv_to_diligent(ds.truth(cam_id, "normal_camera"))
        hit = (mask > 0) & np.isfinite(n).all(axis=-1)
        n = np.where(hit[..., None], n, 0.0).astype(np.float32)
        np.save(folder / "Normal_gt.npy", n, allow_pickle=False)
        vis = np.where(hit[..., None], np.round((n + 1.0) / 2.0 * 65535.0), 0).astype(np.uint16)
        io.write_png(folder / "Normal_gt.png", vis)
        sets.append({"block": block, "folder": folder.name, "camera": cam_id, "shots": [r["shot"] for r in rows],
                     "lights": [r["light"] for r in rows], "scale": scale})
    if not sets:
        raise NothingToExport("the dataset has no photometric set (a photometric block makes one)",
                              file=str(ds.root))
    return {"sets": sets, "conventions": {
        "axes": "camera frame in DiLiGenT axes: x right, y up, z toward the viewer = (x, -y, -z) of OpenCV's",
        "images": "001.png ...: 16-bit RGB, LINEAR radiance (from images/<shot>.exr, not the sRGB PNG) times one "
                  "scale per set (plasterbench_export.json: sets[].scale), clipped at 1 = 65535",
        "light_directions": "unit vectors from the block's target point toward each light, camera frame, DiLiGenT "
                            "axes; the lights are NEAR point lights: per-pixel directions differ (positions in "
                            "the dataset's photometric/<block>.json)",
        "light_intensities": "per RGB channel, scale * I / (pi * d^2) with I in W/sr and d the light's distance "
                             "from the target: value/65535 divided by it is albedo * cos(theta) at the target",
        "normals": "Normal_gt.npy: (H, W, 3) float32 unit normals, DiLiGenT axes, facing the camera (z > 0), 0 "
                   "outside the mask; Normal_gt.png: 16-bit RGB (n + 1) / 2 * 65535, 0 outside the mask",
        "mask": "mask.png: 255 where a surface is seen (the whole visible scene has ground truth)",
        "shot_filter": "not used: a photometric set is all of its images"}}


# --------------------------------------------------------------------------------------------
# PLY


def write_point_ply(path: Path, points: np.ndarray, normals: np.ndarray, colors: np.ndarray,
                    comment: str = "plasterbench ground truth") -> None:
    """Binary little-endian PLY: double x y z, float nx ny nz, uchar red green blue."""
    n = len(points)
    header = ["ply", "format binary_little_endian 1.0", f"comment {comment}", f"element vertex {n}",
              "property double x", "property double y", "property double z",
              "property float nx", "property float ny", "property float nz",
              "property uchar red", "property uchar green", "property uchar blue", "end_header"]
    v = np.zeros(n, dtype=[("x", "<f8"), ("y", "<f8"), ("z", "<f8"), ("nx", "<f4"), ("ny", "<f4"), ("nz", "<f4"),
                           ("r", "u1"), ("g", "u1"), ("b", "u1")])
    for k, name in enumerate("xyz"):
        v[name] = points[:, k]
        v["n" + name] = normals[:, k]
    if colors.ndim == 1 or colors.shape[-1] == 1:  # a raw mosaic: one value per pixel, shown grey
        colors = np.repeat(colors.reshape(-1, 1), 3, axis=1)
    v["r"], v["g"], v["b"] = colors[:, 0], colors[:, 1], colors[:, 2]
    io.atomic_write_bytes(path, ("\n".join(header) + "\n").encode("ascii") + v.tobytes())


def write_mesh_ply(path: Path, vertices: np.ndarray, faces: np.ndarray, comment: str = "plasterbench mesh") -> None:
    """Binary little-endian PLY: double x y z vertices (trimesh's own writer stores float32), int faces."""
    vertices = np.asarray(vertices, dtype="<f8").reshape(-1, 3)
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    header = ["ply", "format binary_little_endian 1.0", f"comment {comment}", f"element vertex {len(vertices)}",
              "property double x", "property double y", "property double z", f"element face {len(faces)}",
              "property list uchar int vertex_indices", "end_header"]
    f = np.zeros(len(faces), dtype=[("n", "u1"), ("i", "<i4", 3)])
    f["n"] = 3
    f["i"] = faces
    io.atomic_write_bytes(path, ("\n".join(header) + "\n").encode("ascii") + np.ascontiguousarray(vertices).tobytes()
                          + f.tobytes())


def voxel_subsample(points: np.ndarray, spacing: float) -> np.ndarray:
    """Indices of one point per voxel of edge ``spacing`` (grid at the origin): the point nearest
    its voxel's centre (ties: the first). Applying it to the union of subsampled parts equals
    applying it to the union of the parts."""
    if not len(points):
        return np.zeros(0, dtype=int)
    cell = np.floor(points / spacing)
    dist = np.sum((points - (cell + 0.5) * spacing) ** 2, axis=1)
    _, inverse = np.unique(cell.astype(np.int64), axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    order = np.lexsort((np.arange(len(points)), dist, inverse))
    first = np.ones(len(order), dtype=bool)
    first[1:] = inverse[order[1:]] != inverse[order[:-1]]
    return np.sort(order[first])


SPHERE_SUBDIVISIONS = 5


def scene_meshes(ds: Dataset) -> list[tuple[str, object]]:
    """(object id, trimesh.Trimesh) of every scene object, world frame, metres; spheres as icospheres."""
    import trimesh

    from generator.scene import config as cfg
    from generator.scene.geometry import MeshGeometry, RectangleGeometry, SphereGeometry, scene_geometry

    scene_file = ds.root / ds.manifest["scene"].get("file", "scene.resolved.yaml")
    scene = cfg.load_scene(scene_file)
    out = []
    for obj, geom in zip(scene.objects, scene_geometry(scene, scene_file)):
        if isinstance(geom, SphereGeometry):
            mesh = trimesh.creation.icosphere(subdivisions=SPHERE_SUBDIVISIONS, radius=geom.radius)
            mesh.apply_translation(geom.center)
        elif isinstance(geom, RectangleGeometry):
            mesh = geom.mesh()
        elif isinstance(geom, MeshGeometry):
            mesh = geom.mesh
        else:  # pragma: no cover - every geometry kind has a branch
            raise TypeError(type(geom).__name__)
        out.append((obj.id, mesh))
    return out


def export_ply(ds: Dataset, out: Path, opts: ExportOptions) -> dict:
    import trimesh

    _check_blocks(ds, opts)
    cams = [cid for cid in ds.cameras if _in_blocks(ds, cid, opts) and not is_rectified(ds, cid)]
    if not cams:
        raise NothingToExport("no camera selected", path="--block")
    fused_p, fused_n, fused_c = [], [], []
    clouds = []
    for cid in cams:
        P = ds.truth(cid, "position").astype(np.float64)
        N = ds.truth(cid, "normal_world").astype(np.float64)
        hit = np.isfinite(P).all(axis=-1) & np.isfinite(N).all(axis=-1)
        shot = pick_shot(ds, cid, opts.shot_filter)
        rgb = image8(ds, shot) if shot is not None else np.full(P.shape, 200, dtype=np.uint8)
        if rgb.ndim == 2:  # a raw mosaic: one value per pixel, shown grey
            rgb = np.repeat(rgb[..., None], 3, axis=-1)
        p, n, c = P[hit], N[hit], rgb[hit]
        write_point_ply(out / "clouds" / f"{cid}.ply", p, n, c, comment=f"plasterbench ground truth of {cid}")
        clouds.append({"camera": cid, "points": int(len(p)), "colour_from": shot["id"] if shot else None})
        keep = voxel_subsample(p, opts.spacing)
        fused_p.append(p[keep])
        fused_n.append(n[keep])
        fused_c.append(c[keep])
    P, N, C = np.concatenate(fused_p), np.concatenate(fused_n), np.concatenate(fused_c)
    keep = voxel_subsample(P, opts.spacing)
    write_point_ply(out / "fused.ply", P[keep], N[keep], C[keep],
                    comment=f"plasterbench ground truth fused, voxel {opts.spacing} m")
    meshes = []
    objects = scene_meshes(ds)
    for oid, mesh in objects:
        write_mesh_ply(out / "meshes" / f"{oid}.ply", mesh.vertices, mesh.faces, comment=f"plasterbench object {oid}")
        meshes.append({"object": oid, "vertices": int(len(mesh.vertices)), "faces": int(len(mesh.faces))})
    whole = trimesh.util.concatenate([m for _, m in objects])
    write_mesh_ply(out / "meshes" / "scene.ply", whole.vertices, whole.faces, comment="plasterbench scene")
    # icosphere: vertices on the sphere, faces inside it by at most the sagitta of the largest face
    ico = trimesh.creation.icosphere(subdivisions=SPHERE_SUBDIVISIONS, radius=1.0)
    normals = ico.face_normals
    sagitta = float(1.0 - np.min(np.sum(normals * ico.triangles[:, 0], axis=1)))
    return {"clouds": clouds, "fused_points": int(len(keep)), "meshes": meshes, "conventions": {
        "clouds": "clouds/<camera>.ply: every pixel centre's ground-truth point (truth position.exr), world "
                  "frame, metres, with the unit normal facing that camera (normal_world.exr) and the colour of "
                  "the camera's exported shot (8-bit); binary little-endian, double x y z, float nx ny nz",
        "fused": f"fused.ply: all clouds together, one point per {opts.spacing} m voxel (grid at the world "
                 "origin): the point nearest the voxel centre",
        "meshes": "meshes/<object>.ply and meshes/scene.ply: the scene's triangles as rendered (flat-shaded, "
                  "outward winding), planes as two triangles; spheres (analytic in the renderer) as "
                  f"icospheres of {SPHERE_SUBDIVISIONS} subdivisions: vertices on the sphere, faces at most "
                  f"{sagitta:.2e} x radius inside it",
        "rectified": "rectified cameras are left out (resampled copies of the originals)"}}


# --------------------------------------------------------------------------------------------
# OpenCV YAML


def _yaml_matrix(name: str, a: np.ndarray) -> str:
    a = np.atleast_2d(np.asarray(a, dtype=np.float64))
    data = ", ".join(_fmt(v) if v != 0 else "0." for v in a.ravel())
    return f"{name}: !!opencv-matrix\n   rows: {a.shape[0]}\n   cols: {a.shape[1]}\n   dt: d\n   data: [ {data} ]"


def opencv_yaml(entries: list[tuple[str, object]], comments: list[str] = ()) -> str:
    """OpenCV FileStorage YAML (``%YAML:1.0``, ``!!opencv-matrix``, as OpenCV 2–4 write it): numbers,
    strings and float64 matrices."""
    lines = ["%YAML:1.0", "---", *(f"# {c}" for c in comments)]
    for key, value in entries:
        if isinstance(value, np.ndarray):
            lines.append(_yaml_matrix(key, value))
        elif isinstance(value, (bool, np.bool_)):
            lines.append(f"{key}: {int(value)}")
        elif isinstance(value, (int, np.integer)):
            lines.append(f"{key}: {int(value)}")
        elif isinstance(value, (float, np.floating)):
            lines.append(f"{key}: {_fmt(value) if value != 0 else '0.'}")
        else:
            lines.append(f"{key}: {json.dumps(str(value))}")
    return "\n".join(lines) + "\n"


def _dist_vector(coeffs: list[float]) -> np.ndarray:
    """1×N OpenCV distortion vector: 5 zeros for none, else padded to 4, 5, 8, 12 or 14."""
    for n in (5, 8, 12, 14):
        if len(coeffs) <= n:
            return np.array([(coeffs + [0.0] * n)[:n]])
    raise UserError(f"{len(coeffs)} distortion coefficients: OpenCV takes at most 14")


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def stereo_calibration(cam0: PinholeCamera, cam1: PinholeCamera, orig0: PinholeCamera, orig1: PinholeCamera,
                       axis: str) -> dict[str, np.ndarray]:
    """OpenCV stereoCalibrate/stereoRectify terms of a rectified pair, cam0 as OpenCV's first camera.

    R, T: X_orig1 = R·X_orig0 + T; E = [T]×R, F = K2⁻ᵀ E K1⁻¹; R1, R2: original → rectified
    camera frames; P1, P2: projections of points in the first rectified frame; Q: (x, y, d, 1) →
    homogeneous point in that frame, d along the pair's axis.
    """
    R = orig1.R @ orig0.R.T
    T = orig1.t - R @ orig0.t
    E = _skew(T) @ R
    F = np.linalg.inv(orig1.K).T @ E @ np.linalg.inv(orig0.K)
    R1 = cam0.R @ orig0.R.T
    R2 = cam1.R @ orig1.R.T
    shift = cam1.R @ (cam1.C - cam0.C)  # cam1's centre in the first rectified frame: B·e_axis
    P1 = cam0.K @ np.hstack([np.eye(3), np.zeros((3, 1))])
    P2 = cam1.K @ np.hstack([np.eye(3), -shift[:, None]])
    f = float(cam0.K[0, 0])
    a = 0 if axis == "horizontal" else 1
    Tb = -float(np.linalg.norm(cam1.C - cam0.C))  # OpenCV's Tx (or Ty): negative
    c1, c2 = float(cam0.K[a, 2]), float(cam1.K[a, 2])
    Q = np.array([[1.0, 0, 0, -cam0.K[0, 2]], [0, 1.0, 0, -cam0.K[1, 2]], [0, 0, 0, f],
                  [0, 0, -1.0 / Tb, (c1 - c2) / Tb]])
    return {"R": R, "T": T[:, None], "E": E, "F": F / F[2, 2] if F[2, 2] != 0 else F,
            "R1": R1, "R2": R2, "P1": P1, "P2": P2, "Q": Q}


def export_opencv(ds: Dataset, out: Path, opts: ExportOptions) -> dict:
    _check_blocks(ds, opts)
    cams = [cid for cid in ds.cameras if _in_blocks(ds, cid, opts)]
    for cid in cams:
        cam = ds.cameras[cid]
        info = camera_file(ds, cid)
        entries = [("camera_id", cid), ("image_width", cam.width), ("image_height", cam.height),
                   ("K", cam.K), ("dist", _dist_vector(distortion(ds, cid))), ("R", cam.R), ("T", cam.t[:, None]),
                   ("C", cam.C[:, None])]
        if "rectified" in info:
            entries += [("rectified_from", info["rectified"]["from"]), ("H", np.array(info["rectified"]["H"]))]
        io.atomic_write_text(out / "cameras" / f"{cid}.yml", opencv_yaml(entries, [
            f"plasterbench camera {cid}: s [u v 1]^T = K (R X + T), R world to camera, T = -R C, metres;",
            "OpenCV pixels (integers are pixel centres); dist: (k1, k2, p1, p2[, k3[, k4, k5, k6]])"]))
    projectors = []
    for pid, entry in ds.manifest.get("projectors", {}).items():
        proj = PinholeCamera.from_json(io.read_json(ds.root / entry["file"]))
        io.atomic_write_text(out / "projectors" / f"{pid}.yml", opencv_yaml(
            [("projector_id", pid), ("image_width", proj.width), ("image_height", proj.height), ("K", proj.K),
             ("dist", _dist_vector([])), ("R", proj.R), ("T", proj.t[:, None]), ("C", proj.C[:, None])],
            [f"plasterbench projector {pid}: (u, v) ~ K (R X + T) is the projector pixel lighting X"]))
        projectors.append(pid)
    stereo = []
    for name, entry in ds.manifest.get("pairs", {}).items():
        if opts.blocks is not None and entry.get("block") not in opts.blocks:
            continue
        c0, c1 = entry["cam0"], entry["cam1"]
        o0, o1 = camera_file(ds, c0)["rectified"]["from"], camera_file(ds, c1)["rectified"]["from"]
        cam0, cam1, orig0, orig1 = ds.cameras[c0], ds.cameras[c1], ds.cameras[o0], ds.cameras[o1]
        terms = stereo_calibration(cam0, cam1, orig0, orig1, entry["axis"])
        entries = [("pair", name), ("axis", entry["axis"]), ("camera1", o0), ("camera2", o1),
                   ("rectified1", c0), ("rectified2", c1),
                   ("image_width", orig0.width), ("image_height", orig0.height),
                   ("rectified_width", cam0.width), ("rectified_height", cam0.height),
                   ("K1", orig0.K), ("D1", _dist_vector(distortion(ds, o0))),
                   ("K2", orig1.K), ("D2", _dist_vector(distortion(ds, o1))),
                   *((k, terms[k]) for k in ("R", "T", "E", "F", "R1", "R2", "P1", "P2", "Q")),
                   ("baseline", float(entry["baseline"])), ("doffs", float(entry["doffs"]))]
        io.atomic_write_text(out / "stereo" / f"{name}.yml", opencv_yaml(entries, [
            f"plasterbench stereo pair {name} ({entry['axis']}): camera1 = {o0} (rectified {c0}, cam0), "
            f"camera2 = {o1} (rectified {c1}, cam1)",
            "stereoCalibrate terms: X2 = R X1 + T; stereoRectify terms: R1, R2, P1, P2, Q "
            "(P1, P2 and Q in the first rectified camera's frame, metres)",
            "rectify with initUndistortRectifyMap(K1, D1, R1, P1, (rectified_width, rectified_height), ...)"]))
        stereo.append({"pair": name, "camera1": o0, "camera2": o1, "rectified1": c0, "rectified2": c1})
    return {"cameras": cams, "projectors": projectors, "stereo": stereo, "conventions": {
        "yaml": "OpenCV FileStorage YAML (%YAML:1.0, !!opencv-matrix, float64): cv2.FileStorage reads it",
        "cameras": "cameras/<id>.yml: K, dist, R (world to camera), T = -R C (3x1), C; rectified cameras add "
                   "rectified_from and H (x_rect ~ H x_original)",
        "stereo": "stereo/<pair>.yml: camera1 is the pair's cam0 (left or top), camera2 its cam1; Q maps "
                  "(x, y, d, 1) with d = x0 - x1 (horizontal) or y0 - y1 (vertical) to the first rectified "
                  "camera's frame, as cv2.reprojectImageTo3D uses it"}}


# --------------------------------------------------------------------------------------------
# The registry and the driver

EXPORTERS = {
    "colmap": export_colmap,
    "mvsnet": export_mvsnet,
    "middlebury": export_middlebury,
    "diligent": export_diligent,
    "ply": export_ply,
    "opencv": export_opencv,
}


def check_format(fmt: str) -> str:
    if fmt not in EXPORTERS:
        raise UserError(f"unknown export format {fmt!r}{did_you_mean(fmt, EXPORTERS)}; formats: "
                        f"{', '.join(EXPORTERS)} (or all)", path="--format")
    return fmt


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # pragma: no cover - another user's process
        return True
    return True


def _remove_stale(final: Path) -> None:
    """Folders a killed export of this format left beside it (``.<name>.tmp-<pid>``, ``.<name>.old-<pid>``)."""
    for path in final.parent.glob(f".{final.name}.*-*"):
        mark, _, pid = path.name[len(final.name) + 2:].partition("-")
        if path.is_dir() and mark in ("tmp", "old") and pid.isdigit() and not _pid_alive(int(pid)):
            shutil.rmtree(path, ignore_errors=True)


def _replace_folder(tmp: Path, final: Path) -> None:
    old = None
    if final.exists():
        old = final.with_name(f".{final.name}.old-{os.getpid()}")
        if old.exists():
            shutil.rmtree(old)
        os.replace(final, old)
    os.replace(tmp, final)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def export(dataset: str | Path | Dataset, fmt: str, options: ExportOptions = ExportOptions(),
           out: str | Path | None = None) -> Path:
    """Write one format of a dataset into ``out`` (default ``DIR/exports/<fmt>``); return that folder.

    The folder is built under a temporary name and then replaces any earlier export of the format.
    """
    check_format(fmt)
    options.check()
    ds = dataset if isinstance(dataset, Dataset) else load(dataset)
    if ds.manifest.get("complete") is False:
        raise UserError("the dataset is incomplete: run render again to finish it", file=str(ds.root))
    final = Path(out) if out is not None else ds.root / "exports" / fmt
    final.parent.mkdir(parents=True, exist_ok=True)
    _remove_stale(final)
    tmp = final.with_name(f".{final.name}{io.TMP_MARK}{os.getpid()}")
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir()
    try:
        summary = EXPORTERS[fmt](ds, tmp, options)
        _write_info(tmp, {**_summary_header(ds, fmt, options), **summary})
        _replace_folder(tmp, final)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return final


def export_dataset(dataset: str | Path, formats: list[str], options: ExportOptions = ExportOptions(),
                   skipped: dict[str, str] | None = None) -> dict[str, Path]:
    """Write several formats; {format: folder}. For ``render --export`` and ``plasterbench export``.

    A format that came from ``"all"`` and has nothing to export (:class:`NothingToExport`) is
    skipped, its reason put into ``skipped``; a format named explicitly raises instead.
    """
    names = expand_formats(formats)
    explicit = {n.strip() for item in formats for n in str(item).split(",") if n.strip() and n.strip() != "all"}
    options.check()
    ds = load(dataset)
    written = {}
    for fmt in names:
        try:
            written[fmt] = export(ds, fmt, options)
        except NothingToExport as exc:
            if fmt in explicit:
                raise
            if skipped is not None:
                skipped[fmt] = str(exc)
    return written


def expand_formats(formats: list[str]) -> list[str]:
    """Format names from ``--format`` values (repeated and/or comma-separated, ``all``), in registry order."""
    wanted = []
    for item in formats:
        for name in (s.strip() for s in str(item).split(",")):
            if not name:
                continue
            if name == "all":
                wanted.extend(EXPORTERS)
            else:
                wanted.append(check_format(name))
    if not wanted:
        raise UserError(f"give a format: {', '.join(EXPORTERS)} or all", path="--format")
    return [f for f in EXPORTERS if f in wanted]


__all__ = ["EXPORTERS", "ExportOptions", "NothingToExport", "View", "export", "export_dataset", "expand_formats",
           "select_views", "pick_shot", "rotation_to_quaternion", "colmap_camera", "view_selection_scores",
           "opencv_to_diligent", "voxel_subsample", "write_point_ply", "write_mesh_ply", "opencv_yaml",
           "stereo_calibration", "scene_meshes"]

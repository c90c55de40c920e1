"""COLMAP text model: ``sparse/0/{cameras,images,points3D}.txt`` and ``images/<shot>.png`` (8-bit).

The poses are the ground truth (no SfM needed); ``--points N`` adds N ground-truth surface
points with their tracks, so that ``patch_match_stereo`` gets its depth ranges.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from generator import io
from generator.cameras.camera import PinholeCamera
from generator.dataset.reader import Dataset
from generator.errors import UserError
from generator.export.common import (
    ExportOptions,
    View,
    distortion,
    image8,
    sample_truth_points,
    select_views,
    visibility,
)
from generator.numbers import format_number

README = """COLMAP text model of a plasterbench dataset, with the ground-truth poses (no SfM needed).

  colmap image_undistorter --image_path images --input_path sparse/0 --output_path dense
  colmap patch_match_stereo --workspace_path dense
  colmap stereo_fusion --workspace_path dense --output_path dense/fused.ply

patch_match_stereo takes each image's depth range from the sparse points: export with
--points N (e.g. 20000) to give it ground-truth points.
Images: the delivered 16-bit sRGB PNGs reduced to 8 bits (round(v / 257)).
"""

CONVENTIONS = {
    "pixels": "COLMAP: centre of the top-left pixel at (0.5, 0.5); cx_colmap = cx_opencv + 0.5, points2D likewise",
    "pose": "images.txt QW QX QY QZ: Hamilton quaternion of R (world to camera), TX TY TZ = t = -R C",
    "images": "images/<shot>.png, 8-bit RGB, converted from the 16-bit sRGB PNG as round(v / 257)",
    "points3D": "ground-truth surface points drawn uniformly from the views' position maps (seed 0); "
                "track: the views whose truth depth at the projection agrees within 0.2 %",
}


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


def _camera_lines(ds: Dataset, views: list[View]) -> tuple[list[str], list[int]]:
    """cameras.txt rows (one per distinct model, size and PARAMS) and each view's CAMERA_ID."""
    ids: dict[tuple, int] = {}
    lines, image_cameras = [], []
    for view in views:
        model, params = colmap_camera(view.camera, distortion(ds, view.id))
        key = (model, view.camera.width, view.camera.height, tuple(params))
        if key not in ids:
            ids[key] = len(ids) + 1
            lines.append(f"{ids[key]} {model} {view.camera.width} {view.camera.height} "
                         + " ".join(format_number(p) for p in params))
        image_cameras.append(ids[key])
    return lines, image_cameras


def _points(ds: Dataset, views: list[View], n_points: int) -> tuple[list[str], list[list[str]]]:
    """points3D.txt rows of ``n_points`` ground-truth points and every view's POINTS2D entries."""
    observations: list[list[str]] = [[] for _ in views]
    lines: list[str] = []
    if not n_points:
        return lines, observations
    X, src, px = sample_truth_points(ds, views, total=n_points)
    seen, uv = visibility(ds, views, X)
    colours = {int(i): image8(ds, views[int(i)].shot) for i in np.unique(src)}
    for k in range(len(X)):
        if not seen[:, k].any():  # only at a silhouette, where even its own view's depth disagrees
            continue
        track = []
        for i in np.nonzero(seen[:, k])[0]:
            idx = len(observations[i])
            observations[i].append(f"{format_number(uv[i, k, 0] + 0.5)} {format_number(uv[i, k, 1] + 0.5)} {k + 1}")
            track.append(f"{i + 1} {idx}")
        rgb = colours[int(src[k])][px[k, 1], px[k, 0]]
        lines.append(f"{k + 1} {format_number(X[k, 0])} {format_number(X[k, 1])} {format_number(X[k, 2])} "
                     f"{int(rgb[0])} {int(rgb[1])} {int(rgb[2])} 0 " + " ".join(track))
    return lines, observations


def _images_text(views: list[View], image_cameras: list[int], observations: list[list[str]]) -> str:
    lines = ["# Image list with two lines of data per image:",
             "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME",
             "#   POINTS2D[] as (X, Y, POINT3D_ID)",
             f"# Number of images: {len(views)}, mean observations per image: "
             f"{sum(map(len, observations)) / max(1, len(views)):.1f}"]
    for i, view in enumerate(views):
        q = rotation_to_quaternion(view.camera.R)
        pose = " ".join(format_number(v) for v in (*q, *view.camera.t))
        lines.append(f"{i + 1} {pose} {image_cameras[i]} {view.shot.id}.png")
        lines.append(" ".join(observations[i]))
    return "\n".join(lines) + "\n"


def export_colmap(ds: Dataset, out: Path, opts: ExportOptions) -> dict:
    views = select_views(ds, opts)
    camera_lines, image_cameras = _camera_lines(ds, views)
    point_lines, observations = _points(ds, views, opts.points)
    sparse = out / "sparse" / "0"
    io.atomic_write_text(sparse / "cameras.txt", "\n".join([
        "# Camera list with one line of data per camera:",
        "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]",
        f"# Number of cameras: {len(camera_lines)}",
        "# plasterbench: cx, cy are COLMAP's (centre of the top-left pixel at (0.5, 0.5)) = OpenCV's + 0.5",
        *camera_lines]) + "\n")
    images = []
    for i, view in enumerate(views):
        name = f"{view.shot.id}.png"
        io.write_png(out / "images" / name, image8(ds, view.shot))
        images.append({"image_id": i + 1, "camera_id": image_cameras[i], "name": name, "camera": view.id,
                       "shot": view.shot.id})
    io.atomic_write_text(sparse / "images.txt", _images_text(views, image_cameras, observations))
    io.atomic_write_text(sparse / "points3D.txt", "\n".join([
        "# 3D point list with one line of data per point:",
        "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)",
        f"# Number of points: {len(point_lines)}",
        "# plasterbench: ground-truth surface points (exact, ERROR 0)" if point_lines else
        "# plasterbench: empty (export with --points N for ground-truth points)",
        *point_lines]) + "\n")
    io.atomic_write_text(out / "README.txt", README)
    return {"images": images, "cameras": len(camera_lines), "points": len(point_lines),
            "conventions": dict(CONVENTIONS)}


EXPORTERS = {"colmap": export_colmap}

__all__ = ["EXPORTERS", "export_colmap", "colmap_camera", "rotation_to_quaternion"]

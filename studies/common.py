"""What the studies share: the reference matcher (OpenCV StereoSGBM) on a dataset's rectified
pairs, the results folder that ``plasterbench evaluate --results`` reads, and table printing.

The matcher, as tests/test_evaluate_stereo.py uses it: Hirschmüller's full 8-path SGM
(``MODE_HH``) with OpenCV's documented penalty recipe (P1 = 8·b², P2 = 32·b²), uniqueness 10,
speckle filter 100 px / range 2, on the 8-bit grey images (``generator.truth.masks.grey8`` of
the delivered PNGs). The search range comes from the pair's truth disparity (its minimum and
maximum, 2 px margin, rounded to 16): what a user who knows the depth range of the objects
gives SGBM. For a vertical pair (disparity along y, cam0 the top camera) both images are
transposed, so that SGBM's x is the pair's y.

Run from the repository root (``.venv/bin/python studies/<study>.py``); each study adds the
repository to ``sys.path`` itself.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from generator import io  # noqa: E402  (after the path set-up above)
from generator.dataset.reader import Dataset  # noqa: E402
from generator.truth.masks import grey8  # noqa: E402

BLOCK = 5  # SGBM window (px)
MARGIN_PX = 2  # added to the truth's disparity range on either side


def search_range(d_true: np.ndarray, objects: np.ndarray | None = None) -> tuple[int, int]:
    """(minDisparity, numDisparities) that cover the truth disparities (of ``objects`` pixels
    if given) with MARGIN_PX on either side; numDisparities a multiple of 16 (SGBM's rule)."""
    d = d_true[np.isfinite(d_true) & (objects if objects is not None else True)]
    lo = int(math.floor(float(d.min()))) - MARGIN_PX
    n = int(math.ceil((float(d.max()) + MARGIN_PX - lo + 1) / 16.0)) * 16
    return lo, n


def sgbm(im0: np.ndarray, im1: np.ndarray, lo: int, n: int, block: int = BLOCK) -> np.ndarray:
    """SGBM disparity of the 8-bit images im0 (left) and im1 (right), float px with NaN where
    none: x1 = x0 − d (Middlebury's disp0)."""
    import cv2  # lazy: only the matcher needs OpenCV's stereo module

    matcher = cv2.StereoSGBM_create(minDisparity=lo, numDisparities=n, blockSize=block, P1=8 * block**2,
                                    P2=32 * block**2, disp12MaxDiff=1, uniquenessRatio=10, speckleWindowSize=100,
                                    speckleRange=2, mode=cv2.STEREO_SGBM_MODE_HH)
    d = matcher.compute(im0, im1).astype(np.float64) / 16.0  # fixed point, 4 fractional bits
    d[d < lo] = np.nan  # minDisparity − 1 marks no match
    return d


def pair_shots(ds: Dataset, pair: str, index: int = 0) -> tuple[str, str]:
    """The ``index``-th shot of each rectified camera of ``pair`` (the same texture in both)."""
    entry = ds.manifest.pairs[pair]
    s0, s1 = ds.manifest.shots_of(entry.cam0), ds.manifest.shots_of(entry.cam1)
    return s0[index].id, s1[index].id


def jpeg_round_trip(image: np.ndarray, quality: int) -> np.ndarray:
    """A delivered PNG (uint8 or uint16, grey or RGB) as an 8-bit JPEG of ``quality`` would
    deliver it (OpenCV's encoder: baseline, 4:2:0 chroma), decoded back to uint8."""
    import cv2  # lazy, as in sgbm

    scale = 255.0 / (65535.0 if image.dtype == np.uint16 else 255.0)
    im8 = np.clip(np.round(image.astype(np.float64) * scale), 0, 255).astype(np.uint8)
    bgr = im8[..., ::-1] if im8.ndim == 3 else im8
    ok, buf = cv2.imencode(".jpg", np.ascontiguousarray(bgr), [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise RuntimeError("OpenCV could not encode a JPEG")
    out = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)
    return out[..., ::-1] if out.ndim == 3 else out


def match_pair(ds: Dataset, pair: str, index: int = 0, block: int = BLOCK, jpeg: int | None = None) -> np.ndarray:
    """SGBM's disparity of a dataset's rectified pair in its cam0's pixels (the pair's
    convention, d = x0 − x1 or y0 − y1), NaN where none. ``jpeg``: match the images as JPEGs of
    that quality would deliver them (jpeg_round_trip; None: the PNGs as they are)."""
    entry = ds.manifest.pairs[pair]
    shot0, shot1 = pair_shots(ds, pair, index)

    def grey(shot: str) -> np.ndarray:
        image = ds.image(shot, "png")
        return grey8(image if jpeg is None else jpeg_round_trip(image, jpeg))

    im0, im1 = (np.clip(np.round(grey(s)), 0, 255).astype(np.uint8) for s in (shot0, shot1))
    d_true = ds.truth(entry.cam0, "disparity")
    lo, n = search_range(d_true)
    if entry.axis == "vertical":
        return sgbm(np.ascontiguousarray(im0.T), np.ascontiguousarray(im1.T), lo, n, block).T
    return sgbm(im0, im1, lo, n, block)


def _source_of(ds: Dataset, rectified: str, sources) -> str:
    """The original camera a rectified camera was made from: the one at its (exact) centre."""
    C = ds.true_camera(rectified).C
    return min(sources, key=lambda s: float(np.linalg.norm(ds.true_camera(s).C - C)))


def triangulate_delivered(ds: Dataset, pair: str, disparity: np.ndarray) -> np.ndarray:
    """(H, W, 3) world points of a rectified pair's matches, triangulated as a laboratory does:
    with the calibration it was delivered (``cameras/<id>.json``), not the exact one; NaN where
    no match.

    The matcher's correspondence (x0 in cam0, x0 − d along the pair's axis in cam1) is a
    correspondence of the original images, which the rectified images were made from with the
    exact cameras: each rectified pixel is carried to its original camera's pixel along the exact
    ray, undistorted with the delivered distortion, turned into a ray of the delivered camera, and
    the two rays are intersected (the midpoint of their closest approach). With an exact
    calibration these are the rectified pair's depth-from-disparity points (to rounding)."""
    entry = ds.manifest.pairs[pair]
    h, w = disparity.shape
    v, u = np.mgrid[0:h, 0:w].astype(np.float64)
    ok = np.isfinite(disparity)
    x0 = np.stack([u[ok], v[ok]], axis=1)
    x1 = x0.copy()
    x1[:, 0 if entry.axis == "horizontal" else 1] -= disparity[ok]
    rays = []
    for cam, x in ((entry.cam0, x0), (entry.cam1, x1)):
        rect = ds.true_camera(cam)
        source = _source_of(ds, cam, entry.sources)
        exact, delivered = ds.true_camera(source), ds.camera(source)
        d_world = np.hstack([x, np.ones((len(x), 1))]) @ np.linalg.inv(rect.K).T @ rect.R  # R_rᵀ K_r⁻¹ x
        pixels = exact.project(rect.C + d_world)  # the original image's pixel (same centre, any depth)
        rays.append((delivered.C, _delivered_rays(delivered, pixels)))
    (c0, r0), (c1, r1) = rays
    # closest approach of c0 + s·r0 and c1 + t·r1
    b = c1 - c0
    a00, a01, a11 = (r0 * r0).sum(1), (r0 * r1).sum(1), (r1 * r1).sum(1)
    b0, b1 = r0 @ b, r1 @ b
    det = a00 * a11 - a01 ** 2
    s_ = (b0 * a11 - b1 * a01) / det
    t_ = (b0 * a01 - b1 * a00) / det
    X = 0.5 * ((c0 + s_[:, None] * r0) + (c1 + t_[:, None] * r1))
    out = np.full((h, w, 3), np.nan)
    out[ok] = X
    return out


def _delivered_rays(cam, pixels: np.ndarray) -> np.ndarray:
    """World directions of the delivered camera's rays through ``pixels`` (its distortion removed)."""
    from generator.cameras.distortion import pixels_to_normalised, undistort_points

    xy = pixels_to_normalised(pixels, cam.K)
    if cam.distortion is not None and any(cam.distortion):
        xy = undistort_points(xy, cam.distortion)
    return np.hstack([xy, np.ones((len(xy), 1))]) @ cam.R


def equivalent_disparity(ds: Dataset, pair: str, points: np.ndarray) -> np.ndarray:
    """The disparity in the rectified pair's exact convention whose depth along cam0's exact ray is
    the depth of ``points`` (H, W, 3) in the exact rectified cam0 (NaN where none): how a result
    triangulated with the delivered calibration is scored as a disparity map."""
    entry = ds.manifest.pairs[pair]
    cam = ds.true_camera(entry.cam0)
    z = (points - cam.C) @ cam.R[2]
    a = 0 if entry.axis == "horizontal" else 1
    with np.errstate(invalid="ignore", divide="ignore"):
        d = cam.K[a, a] * entry.baseline / z - entry.doffs
    return np.where(np.isfinite(d) & (z > 0), d, np.nan)


def write_disparity(results: str | Path, name: str, disparity: np.ndarray) -> Path:
    """``results/disparity/<name>.pfm``, Middlebury's convention (inf = no value)."""
    path = Path(results) / "disparity" / f"{name}.pfm"
    path.parent.mkdir(parents=True, exist_ok=True)
    io.write_pfm(path, np.where(np.isfinite(disparity), disparity, np.inf).astype(np.float32))
    return path


def text_table(header: list[str], rows: list[list], digits: int = 3) -> str:
    """A plain aligned text table (numbers with ``digits`` decimals; None as '—')."""
    def cell(v):
        if v is None or (isinstance(v, float) and not math.isfinite(v)):
            return "—"
        return f"{v:.{digits}f}" if isinstance(v, float) else str(v)

    cells = [header] + [[cell(v) for v in r] for r in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(header))]
    return "\n".join("  ".join(c.rjust(w) for c, w in zip(r, widths)) for r in cells) + "\n"


def study_parser(doc: str, scale: float, cameras: str, name: str) -> argparse.ArgumentParser:
    """The options every study takes: --scale (of ``cameras``, e.g. "2448×2048"), --spp, --out,
    --realistic."""
    ap = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scale", type=float, default=scale, help=f"image scale of the {cameras} cameras ({scale})")
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--realistic", action="store_true",
                    help="render the study's scene with realism: realistic (delivered calibration, sensor, "
                         "diffraction, subsurface plaster, print finish, projector defocus; docs/conventions.md)")
    ap.add_argument("--out", default=None, help=f"output folder (renders/study-{name}[-realistic])")
    return ap


def out_folder(args, name: str) -> Path:
    """The study's output folder: --out, else renders/study-<name> (-realistic with --realistic)."""
    return Path(args.out) if args.out else ROOT / "renders" / (f"study-{name}" + ("-realistic" if args.realistic
                                                                                  else ""))


def with_realism(scene: dict, realistic: bool) -> dict:
    """The study's scene with ``realism: realistic`` when asked (generator.scene.realism)."""
    return {**scene, "realism": "realistic"} if realistic else scene


def print_result(result: dict) -> int:
    """Print a study's table and where its scores are; the exit status 0."""
    sys.stdout.write(result["text"])
    sys.stdout.write(f"table and plots: {result['scores'].out}\n")
    return 0

"""Study: the texture paper's accuracy table — E_1/2 accuracy 1:N by base-to-height ratio for its
three test articles (seed 003, Jennings & Black 2012, Tables 2 and 3).

The paper: 3-D-printed articles (gentle sine, angular planes, protruding sine; 114 mm long)
under a projected elliptical speckle, 2560×1920 px images in which the surface spans about
900 px, every pair of 20–40 photos matched by a commercial texture-photogrammetry tool into a
point cloud, a 2.5 mm border removed, a 7-parameter similarity minimising E_1/2 to the truth
surface, accuracy 1:N with N = L / E_1/2 and L = 450 mm, the image diagonal in the plane of
the surface; percentiles of the meshes' accuracy per camera angle and base-to-height ratio.

Here: the three articles side by side on a table under the study's speckle
(``speckle_jennings``), one ``baseline_sweep`` block per article whose base camera frames it as
the paper did (the image diagonal is 450 mm at the article; the article spans about a third of
the image width) and whose partners stand on its circle at intersection angles that give
base-to-height ratios in the paper's bins (simple ratio B/H = 2·sin(θ/2) on a circle). Each
rectified pair is matched by StereoSGBM (studies/common.py); the matched pixels of the article
(its truth object mask in the base view: the paper marks the surface's extents by hand) are
back-projected into a cloud, ``clouds/<pair>.ply``, and ``plasterbench evaluate``'s batch with
``--register`` and ``--scale-length 0.45`` gives E_1/2 and 1:N after registration.

    .venv/bin/python studies/texture_accuracy.py                  # reduced: 0.15 × 2560×1920, 4 ratios
    .venv/bin/python studies/texture_accuracy.py --scale 1 --full # 2560×1920 px, 11 angles per article
"""

from __future__ import annotations

import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import match_pair, out_folder, print_result, study_parser, text_table, triangulate_delivered, with_realism  # noqa: E402

from generator import api, io  # noqa: E402
from generator.cameras.pairs import pair_geometry  # noqa: E402
from generator.evaluate.settings import Settings  # noqa: E402

SEED = "../shared/seeds/003_3652eebd62fafd59.txt, Tables 2 and 3 (50th percentiles)"
ARTICLES = ("gentle_sine", "angular_planes", "protruding_sine")
BINS = (0.0, 0.1, 0.3, 0.5, 1.0, math.inf)  # the paper's base-to-height columns
BIN_LABELS = ("0.0-0.1", "0.1-0.3", "0.3-0.5", "0.5-1.0", ">1.0")
ANGLE_ROWS = (0.0, 15.0, 30.0, 45.0, math.inf)  # the paper's camera-angle rows
# 50th percentiles (the N of 1:N), quoted: [camera-angle row][B/H column]; None where the paper has no cell.
PAPER_MEDIAN = {
    "gentle_sine + angular_planes": [[2300, 2700, 3000, 3800, None], [3000, 2900, 3000, 3400, None],
                                     [None, None, 4200, 3800, 5300], [None, None, None, 4600, 5100]],
    "protruding_sine": [[1100, 600, 1100, None, None], [1200, 1400, 1000, 1100, None],
                        [None, None, 1700, 1300, 1300], [None, None, None, 1400, 1300]],
}
SCALE_LENGTH = 0.45  # "the distance across the image diagonal in the plane of the surface (450 mm)"
REDUCED_ANGLES = (2.9, 11.5, 23.1, 44.0)  # B/H = 0.05, 0.2, 0.4, 0.75
FULL_ANGLES = (2.0, 4.0, 8.0, 14.0, 19.0, 26.0, 32.0, 45.0, 55.0, 65.0, 75.0)
SPACING = 0.2  # between the articles, metres


def _paper_group(article: str) -> str:
    return "protruding_sine" if article == "protruding_sine" else "gentle_sine + angular_planes"


def _bin(x: float, edges) -> int:
    return next(i for i in range(len(edges) - 1) if edges[i] <= x < edges[i + 1])


def target_of(article: str) -> list[float]:
    """The article's centre on its top surface (mid-height of its profile): the sweep's target."""
    x = (ARTICLES.index(article) - 1) * SPACING
    return [x, 0.0, 0.0375 if article == "protruding_sine" else 0.04]


def scene(scale: float, angles) -> dict:
    """Three articles, a projector and one baseline_sweep per article (base at 0.45 m)."""
    w, h = 2560, 1920
    fx = 3200.0  # W/fx = 0.8, H/fy = 0.6: the diagonal at distance Z is Z, so 0.45 m at 0.45 m
    proj_w = 4 * round(min(4096, 8600 * scale) / 4)
    proj_h = 3 * proj_w // 4
    blocks = []
    objects = [{"id": "table", "shape": "plane", "center": [0, 0, 0], "size": [1.0, 0.6]}]
    for article in ARTICLES:
        target = target_of(article)
        objects.append({"id": article, "shape": article, "position": [target[0], 0.0, 0.0], "rotation": [0, 0, 0]})
        x, top = target[0], target[2]
        base = [x, -0.45 * math.cos(math.radians(40)), top + 0.45 * math.sin(math.radians(40))]
        blocks.append({"id": f"{article}", "type": "baseline_sweep",
                       "intrinsics": {"width": w, "height": h, "fx": fx, "fy": fx, "cx": w / 2 - 0.5,
                                      "cy": h / 2 - 0.5},
                       "base": {"position": base, "look_at": target}, "angles_deg": list(angles), "path": "circle",
                       "shots": [{"id": "speckle", "projector": "lcd", "lights": ["room"]}],
                       "sensor": {"exposure": {"mode": "percentile", "percentile": 99.5}, "full_well": 20000,
                                  "read_noise": 6.0, "bit_depth": 12}})
    pfx = proj_w * 0.75 / 0.7  # covers about 0.7 m at 0.75 m
    return {
        "name": "study-texture-accuracy",
        "description": "seed 003: E_1/2 accuracy 1:N of the three test articles by base-to-height ratio",
        "objects": objects,
        "lights": [{"id": "room", "type": "ambient", "radiance": 0.02}],
        "projectors": [{"id": "lcd", "pattern": "speckle_jennings", "brightness": 2.0,
                        "intrinsics": {"width": proj_w, "height": proj_h, "fx": pfx, "fy": pfx,
                                       "cx": proj_w / 2 - 0.5, "cy": proj_h / 2 - 0.5},
                        "pose": {"position": [0.0, -0.5, 0.6], "look_at": [0.0, 0.0, 0.03]}}],
        "acquisition": blocks,
        "render": {"spp": 16, "max_depth": 2, "seed": 3},
    }


def article_cloud(ds, pair: str, article: str, disparity: np.ndarray) -> np.ndarray:
    """(N, 3) world points of the matched pixels of ``article`` in the pair's cam0, triangulated
    with the delivered calibration (the exact one unless the scene gives a calibration error)."""
    entry = ds.manifest.pairs[pair]
    points = triangulate_delivered(ds, pair, disparity)
    roi = ds.truth(entry.cam0, "objects") == ds.manifest.objects.index(article) + 1
    ok = roi & np.isfinite(points[..., 0])
    return points[ok]


def minor_registration(transform: dict, centre: np.ndarray) -> bool:
    """The paper's "adjustments were minor, typically less than 2 deg, 1 mm, or 2% scaling"
    (rotation, the shift of the cloud's centre, scale): a registration beyond that (with exact
    cameras there is nothing to correct) is the optimiser fitting the matching noise — at the
    extreme shrinking the cloud onto the surface (scale → 0, E_1/2 → 0) — and the unregistered
    figure is reported instead."""
    R, t = np.asarray(transform["rotation_matrix"]), np.asarray(transform["translation_m"])
    shift = float(np.linalg.norm(transform["scale"] * R @ centre + t - centre))
    return abs(transform["scale"] - 1.0) <= 0.02 and transform["rotation_deg"] <= 2.0 and shift <= 0.001


def run(out: str | Path, scale: float = 0.15, angles=REDUCED_ANGLES, spp: int = 16, realistic: bool = False,
        jpeg: int | None = None) -> dict:
    """Render, match, back-project, score; returns {"rows": [row per pair], "text": the table}.
    ``jpeg``: match JPEG round trips of that quality (common.jpeg_round_trip), not the PNGs."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "scene.yaml"
    path.write_text(yaml.safe_dump(with_realism(scene(scale, angles), realistic), sort_keys=False))
    ds = api.render(path, out / "dataset", resolution_scale=scale, spp=spp, report=False)
    results = ds.root / "results"
    of_pair, centres = {}, {}
    for pair, entry in ds.manifest.pairs.items():
        points = article_cloud(ds, pair, entry.block, match_pair(ds, pair, jpeg=jpeg))
        if len(points) < 50:
            continue  # SGBM matched (almost) nothing of the article: no mesh, as the paper's failures
        (results / "clouds").mkdir(parents=True, exist_ok=True)
        io.write_ply(results / "clouds" / f"{pair}.ply", {"x y z": points})
        of_pair[pair] = entry.block
        centres[pair] = points.mean(axis=0)
    settings = Settings(register=True, scale_length=SCALE_LENGTH, reference_samples=20000, max_points=20000)
    scores = api.evaluate_batch(ds.root, settings=settings, plots=["accuracy_N_registered:bh"], report=False)
    rows = []
    for r in scores.table.rows:
        # the pair's geometry at the article's centre (the paper's "surface center"), not at the
        # batch's median truth point of the whole view (the table behind it)
        article = of_pair[r["pair"]]
        a, b = ds.manifest.pairs[r["pair"]].sources
        g = pair_geometry(ds.cameras[a], ds.cameras[b], target_of(article))
        transform = io.read_json(r["evaluation"])["figures"]["robust_norms"]["surface"]["registration"]["transform"]
        minor = minor_registration(transform, centres[r["pair"]])
        rows.append({"pair": r["pair"], "article": article, "bh": g.bh_simple, "angle": g.camera_angle_deg,
                     "registered": "yes" if minor else "no (*)",
                     "E_half": r["E_half_registered"] if minor else r["E_half"],
                     "N": r["accuracy_N_registered"] if minor else r["accuracy_N"], "transform": transform})
    # a cloud too sparse to keep points off its 2.5 mm border cannot be registered (the batch
    # lists it as failed): its unregistered figures, from the single evaluation
    for pair in sorted(set(of_pair) - {r["pair"] for r in scores.table.rows}):
        article = of_pair[pair]
        a, b = ds.manifest.pairs[pair].sources
        g = pair_geometry(ds.cameras[a], ds.cameras[b], target_of(article))
        single = api.evaluate(ds.root, ds.manifest.pairs[pair].cam0, cloud=results / "clouds" / f"{pair}.ply",
                              settings=replace(settings, register=False), write=False)
        norms = single.report["figures"]["robust_norms"]["surface"]
        rows.append({"pair": pair, "article": article, "bh": g.bh_simple, "angle": g.camera_angle_deg,
                     "registered": "no (†)", "E_half": norms["norms"]["E_1/2"], "N": norms["ratio"]["E_1/2"],
                     "transform": None})
    missing = [p for p in ds.manifest.pairs if p not in of_pair]
    text = report(rows, scale, missing, realistic, jpeg)
    (out / "table.txt").write_text(text)
    return {"rows": rows, "text": text, "scores": scores, "dataset": ds.root, "missing": missing}


def report(rows: list[dict], scale: float, missing: list[str], realistic: bool = False, jpeg: int | None = None) -> str:
    header = ["article", "pair", "B/H", "camera angle [°]", "E_1/2 [mm]", "accuracy 1:N", "registered", "|",
              "paper 1:N (median)"]
    body = []
    for r in sorted(rows, key=lambda r: (ARTICLES.index(r["article"]), r["bh"])):
        paper = PAPER_MEDIAN[_paper_group(r["article"])][_bin(r["angle"], ANGLE_ROWS)][_bin(r["bh"], BINS)]
        body.append([r["article"], r["pair"], r["bh"], r["angle"], r["E_half"] * 1e3,
                     f"1:{r['N']:,.0f}" if r["N"] else "—", r["registered"], "|",
                     f"1:{paper:,}" if paper else "— (no cell)"])
    summary_header = ["article", *BIN_LABELS]
    summary = []
    for a in ARTICLES:
        cells = []
        for k in range(len(BIN_LABELS)):
            ns = [r["N"] for r in rows if r["article"] == a and _bin(r["bh"], BINS) == k and r["N"]]
            cells.append(f"1:{np.median(ns):,.0f} ({len(ns)})" if ns else "—")
        summary.append([a, *cells])
    lines = [f"Texture paper accuracy (seed 003): E_1/2 after the 7-parameter registration, L = {SCALE_LENGTH} m, "
             f"images {round(2560 * scale)}×{round(1920 * scale)} px (scale {scale:g} of 2560×1920); StereoSGBM; "
             f"{'realism: realistic' if realistic else 'the ideal laboratory'}"
             f"{f'; matched as JPEGs of quality {jpeg}' if jpeg is not None else ''}.\n",
             f"paper column: the 50th percentile of its cell (camera angle row, B/H column), quoted from {SEED}\n",
             text_table(header, body, digits=3), "\nmedian accuracy per B/H bin (number of pairs):\n",
             text_table(summary_header, summary)]
    lines.append("(*) the registration moved the cloud more than the paper's 'typically less than 2 deg, 1 mm, "
                 "or 2% scaling' (its centre, here" + ("" if realistic else "; the cameras are exact")
                 + "): its E_1/2 is the unregistered one\n")
    if any(r["registered"] == "no (†)" for r in rows):
        lines.append("(†) too sparse to keep points off its 2.5 mm border: not registered (the batch lists it as "
                     "failed), its E_1/2 is the unregistered one\n")
    if missing:
        lines.append(f"pairs without a cloud (SGBM matched < 50 article pixels): {', '.join(missing)}\n")
    lines.append("\n" + WHY.format(scale=scale, px=round(900 * scale),
                                    lab=REALISTIC_LAB if realistic else IDEAL_LAB))
    return "".join(lines)


IDEAL_LAB = """the truth here is exact and the cameras are known exactly (the paper
  oriented them with coded targets), so what remains is the matching error alone."""
REALISTIC_LAB = """with realism: realistic the clouds are triangulated with the delivered
  calibration (a bundle adjustment's error), the images have the sensor's noise, mosaic and
  diffraction, the plaster scatters below its surface, the prints have layers and roughness,
  and the projector's lens defocuses the speckle (docs/conventions.md, "The realistic
  laboratory"); the truth is still exact. After the registration these leave 1:N close to the
  ideal laboratory's: what the paper has and this laboratory lacks is an error that does not
  shrink with the baseline (its medians grow 1.65× from B/H 0.05 to 0.75); docs/conventions.md,
  "What the texture study still lacks"."""


WHY = """Where and why the figures differ:
- Resolution: the paper's surface spans about 900 px; at scale {scale:g} ours spans about {px} px,
  and the accuracy of a matcher scales with the pixel, so 1:N is smaller by about that factor.
  Compare at --scale 1.
- One pair per cell here, against the paper's tens to hundreds of meshes per cell (Tables 2
  and 3 give 25th/50th/75th percentiles); the paper's camera angle is between the optical
  axes, which for our circle is close to the intersection angle.
- The matcher: SGBM with a fixed window on rectified pairs, the paper a commercial area matcher
  on idealised photos; {lab}
- The paper's accuracy grows slightly with the ratio up to >1.0; ours grows from B/H 0.05 to
  0.4 (eq. 3: the depth error falls as 1/B) and then drops: at 44° SGBM's fixed window on the
  strongly rectified images matches few pixels of the article, and noisily, where the
  paper's tool still improves.
- The paper's protruding sine scores about half the other two (occlusions, steep flanks). Ours
  loses points there and is worse at small image sizes; with the article's exact mask as the
  region and SGBM's left-right check dropping occluded pixels, what remains scores close to
  the others at larger sizes.
"""


def main(argv=None) -> int:
    ap = study_parser(__doc__, 0.15, "2560×1920", "texture-accuracy")
    ap.add_argument("--full", action="store_true", help=f"{len(FULL_ANGLES)} angles per article, not "
                                                        f"{len(REDUCED_ANGLES)}")
    ap.add_argument("--angles", type=lambda s: [float(x) for x in s.split(",")], default=None,
                    help="intersection angles in degrees, comma-separated (instead of the reduced or --full set)")
    ap.add_argument("--jpeg", type=int, default=None, metavar="QUALITY",
                    help="match the images as 8-bit JPEGs of this quality would deliver them (seed 003 saved "
                         "JPEGs of about 3.5 MB; OpenCV's quality 98 gives 2.4 MB of these images)")
    args = ap.parse_args(argv)
    angles = args.angles or (FULL_ANGLES if args.full else REDUCED_ANGLES)
    return print_result(run(out_folder(args, "texture-accuracy"), args.scale, angles, spp=args.spp,
                            realistic=args.realistic, jpeg=args.jpeg))


if __name__ == "__main__":
    sys.exit(main())

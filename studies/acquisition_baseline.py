"""Study: the acquisition paper's Table 2 — nine stereo models of one base image (seed 001, §2.3).

The paper: the white test object "Testy" (about 35 cm high) under three video projectors' texture,
46 images on a circle; 9 stereo models with baselines of 49–672 mm (3.4–45° intersection
angles) to one base image, SURE's point clouds compared "between the ranges for each pixel in
direction of the viewing ray" with a structured-light reference: σ_δ, mean(δ), outliers.

Here: a plaster test object of primitives on a plinth (a column, a ball, a cone and a block), a
``baseline_sweep`` block whose partners stand on the base camera's circle at the paper's nine
angles (its path ``circle``: the angle at the target is exact), a projector's speckle from
beside the base camera. Each (base, partner) pair is rectified by the dataset (large angles
get a doffs that keeps the objects' disparities compact), matched by StereoSGBM
(studies/common.py), and scored by ``plasterbench evaluate``'s batch: σ of the range error
after 3σ rejection (``sigma_range``), its mean, and the share rejected (``outliers``), over the
base view's object pixels (``--mask`` of each object, pooled here by pixel count).

    .venv/bin/python studies/acquisition_baseline.py               # reduced: 0.15 × 1360×904 (~1 min)
    .venv/bin/python studies/acquisition_baseline.py --scale 1     # 1360×904 px
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import (  # noqa: E402
    equivalent_disparity,
    match_pair,
    out_folder,
    print_result,
    study_parser,
    text_table,
    triangulate_delivered,
    with_realism,
    write_disparity,
)

from generator import api  # noqa: E402

SEED = "../shared/seeds/001_c98bd6aaa1d9d755.txt, Table 2"
# Table 2 of seed 001 (quoted): B [mm], α [°], σ_δ [mm], Mean(δ) [mm], Outl. [%]
PAPER = [(48.65, 3.43, 0.45, -0.18, 1.59), (128.90, 9.09, 0.37, -0.02, 1.41), (221.87, 15.62, 0.32, 0.00, 2.98),
         (292.32, 20.49, 0.30, 0.00, 3.89), (394.71, 27.38, 0.28, 0.03, 6.64), (446.50, 30.80, 0.27, 0.01, 6.64),
         (543.75, 37.18, 0.28, 0.02, 10.64), (609.87, 41.31, 0.30, 0.00, 15.44), (671.62, 45.18, 0.32, -0.02, 16.91)]
TARGET = (0.0, 0.0, 0.16)
RADIUS = 0.85  # the base camera's distance to the target: the paper's B and α give 0.81–0.87 m
ELEVATION = 20.0  # degrees: the base camera looks down at the target
OBJECTS = ("plinth", "column", "ball", "cone", "block")


def scene(scale: float, angles: list[float]) -> dict:
    """The test object, the sweep and a projector (speckle ~4 camera pixels at every scale)."""
    proj_w = 4 * round(1024 * min(1.0, 1.6 * scale) / 4)
    proj_h = 3 * proj_w // 4
    fx = proj_w * 1.0 / 0.55  # covers about 0.55 m at 1 m
    return {
        "name": "study-acquisition-baseline",
        "description": "seed 001 Table 2: nine stereo models of one base image, 3.4-45 degrees",
        "objects": [
            {"id": "table", "shape": "plane", "center": [0, 0, 0], "size": [0.7, 0.7]},
            {"id": "plinth", "shape": "box", "center": [0.0, 0.02, 0.03], "size": [0.24, 0.16, 0.06]},
            {"id": "column", "shape": "cylinder", "center": [-0.06, 0.05, 0.20], "radius": 0.035, "height": 0.28},
            {"id": "ball", "shape": "sphere", "center": [0.05, 0.0, 0.13], "radius": 0.06},
            {"id": "cone", "shape": "cone", "center": [0.07, 0.07, 0.06], "radius": 0.04, "height": 0.12},
            {"id": "block", "shape": "box", "center": [-0.06, -0.04, 0.09], "size": [0.07, 0.05, 0.06],
             "rotation": [0, 0, 25]},
        ],
        "lights": [{"id": "room", "type": "ambient", "radiance": 0.02}],
        "projectors": [{"id": "lcd", "pattern": "speckle_jennings", "brightness": 3.0,
                        "intrinsics": {"width": proj_w, "height": proj_h, "fx": fx, "fy": fx,
                                       "cx": proj_w / 2 - 0.5, "cy": proj_h / 2 - 0.5},
                        "pose": {"position": [0.12, -0.95, 0.45], "look_at": list(TARGET)}}],
        "acquisition": [{"id": "sweep", "type": "baseline_sweep", "intrinsics": {"preset": "isprs_benchmark"},
                         "base": {"position": [0.0, -RADIUS * math.cos(math.radians(ELEVATION)),
                                               TARGET[2] + RADIUS * math.sin(math.radians(ELEVATION))],
                                  "look_at": list(TARGET)},
                         "angles_deg": angles, "path": "circle",
                         "shots": [{"id": "speckle", "projector": "lcd", "lights": ["room"]}],
                         "sensor": {"exposure": {"mode": "percentile", "percentile": 99.5}, "full_well": 20000,
                                    "read_noise": 6.0, "bit_depth": 12}}],
        "render": {"spp": 16, "max_depth": 2, "seed": 2},
    }


def run(out: str | Path, scale: float = 0.15, angles: list[float] | None = None, spp: int = 16,
        realistic: bool = False) -> dict:
    """Render, match, score; returns {"rows": [row per partner], "text": the table}."""
    out = Path(out)
    angles = angles or [p[1] for p in PAPER]
    out.mkdir(parents=True, exist_ok=True)
    path = out / "scene.yaml"
    path.write_text(yaml.safe_dump(with_realism(scene(scale, angles), realistic), sort_keys=False))
    ds = api.render(path, out / "dataset", resolution_scale=scale, spp=spp, report=False)
    pairs = list(ds.manifest.pairs)
    for pair in pairs:
        # triangulated with the delivered calibration, scored in the pair's exact disparity convention
        points = triangulate_delivered(ds, pair, match_pair(ds, pair))
        write_disparity(ds.root / "results", pair, equivalent_disparity(ds, pair, points))
    keys = ("range.std", "range.mean", "range.outliers", "range.n")
    metrics = [f"precision.masks.object:{o}.{k}" for o in OBJECTS for k in keys]
    scores = api.evaluate_batch(ds.root, metrics=metrics, plots=["sigma_range:angle_deg", "outliers:angle_deg"],
                                report=False)
    rows = []
    nominal = dict(zip(pairs, angles))  # the sweep's partners in order: the intersection angle at the target
    for r in sorted(scores.table.rows, key=lambda r: nominal[r["pair"]]):
        # the objects' pixels pooled: σ² and means weighted by the pixels each object has
        parts = [(r[f"precision.masks.object:{o}.range.n"] or 0, r[f"precision.masks.object:{o}.range.std"],
                  r[f"precision.masks.object:{o}.range.mean"], r[f"precision.masks.object:{o}.range.outliers"])
                 for o in OBJECTS]
        parts = [p for p in parts if p[0] and p[1] is not None]
        n = sum(p[0] for p in parts)
        mean = sum(p[0] * p[2] for p in parts) / n
        var = sum(p[0] * (p[1] ** 2 + (p[2] - mean) ** 2) for p in parts) / n
        rows.append({"pair": r["pair"], "B": r["baseline_m"], "alpha": nominal[r["pair"]],
                     "alpha_median_point": r["angle_deg"], "sigma": var ** 0.5,
                     "mean": mean, "outliers": sum(p[0] * p[3] for p in parts) / n, "n": n,
                     "coverage": r["coverage"], "bad1": r["bad1"]})
    cam = ds.cameras[ds.manifest.pairs[pairs[0]].cam0]
    text = report(rows, scale, cam, realistic)
    (out / "table.txt").write_text(text)
    return {"rows": rows, "text": text, "scores": scores, "dataset": ds.root}


def report(rows: list[dict], scale: float, cam, realistic: bool = False) -> str:
    header = ["B [mm]", "α [°]", "σ_δ [mm]", "mean(δ) [mm]", "outl. [%]", "coverage", "|", "paper B", "α", "σ_δ",
              "mean(δ)", "outl."]
    body = []
    for i, r in enumerate(rows):
        p = PAPER[i] if len(rows) == len(PAPER) else min(PAPER, key=lambda q: abs(q[1] - r["alpha"]))
        body.append([r["B"] * 1e3, r["alpha"], r["sigma"] * 1e3, r["mean"] * 1e3, r["outliers"] * 100,
                     r["coverage"], "|", *p])
    return (f"Acquisition paper Table 2 (seed 001): baseline sweep on a circle of {RADIUS} m, {cam.width}×{cam.height} "
            f"px (scale {scale:g} of 1360×904), f = {cam.K[0, 0]:.0f} px; StereoSGBM; range error δ along the base "
            f"camera's rays, σ after 3σ rejection, over the test object's pixels.\n"
            f"paper columns quoted from {SEED}\n" + text_table(header, body, digits=2) + "\n"
            + WHY.format(scale=scale, inv=1 / scale) + (REALISTIC if realistic else ""))


REALISTIC = """- realism: realistic: the matches are triangulated with the delivered calibration (a bundle
  adjustment's error, docs/conventions.md), so mean(δ) is no longer zero: a principal point off
  by σ_c along the baseline shifts every disparity alike, and the range by Z²/(f·B) times that,
  most at the short baselines. The paper's mean(δ) is close to zero after its ICP to the
  reference scan, which removes such a bias; σ_δ is the spread about the mean in both.
"""


WHY = """Where and why the figures differ:
- The paper's σ_δ falls from 0.45 to 0.27 mm up to 31° and rises again; eq. (3) alone would
  fall as 1/B. Ours falls faster at small angles, because the truth is exact (the paper's
  varying mean(δ) is its exterior orientation, which we do not have), and rises where SGBM's
  image similarity breaks down: a window matcher without slanted support loses the surfaces
  tilted towards one camera first, and at the widest angles matches few pixels (coverage).
- Outliers: the paper's rise with the angle (1.6 % to 17 %), ours too; ours are the share
  beyond 3σ of the range errors (the paper does not define its rule), over the pixels SGBM
  matched, and coverage (the share of the object's pixels matched) falls with the overlap.
- Scale: at scale {scale:g} a pixel is {inv:.3g} × larger than at 1360×904, so σ_δ in mm is
  larger by about that factor; the paper's camera (a 16 MP Nikon D7000) is finer still.
"""


def main(argv=None) -> int:
    args = study_parser(__doc__, 0.15, "1360×904", "acquisition-baseline").parse_args(argv)
    return print_result(run(out_folder(args, "acquisition-baseline"), args.scale, spp=args.spp,
                            realistic=args.realistic))


if __name__ == "__main__":
    sys.exit(main())

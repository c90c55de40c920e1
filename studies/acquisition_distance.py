"""Study: the acquisition paper's Table 1 — a fixed stereo rig at seven distances (seed 001, §2.1).

The paper: two 5 MP industrial cameras (IDS 2280, 2448×2048 px, 3.45 µm pixels, 8 mm lenses)
on a 7.5 cm rig, a sphere and a plane under projected texture, at 0.70–1.39 m; SURE's point
clouds fitted by a sphere and a plane, residuals beyond 3σ dropped; σ_Z is the residuals'
std, σ_d follows from eq. (3), σ_Z = p·Z²/(f·B)·σ_d.

Here: the same rig as a ``distance_sweep`` block (its defaults are the paper's camera), a
plaster ball (r = 7.5 cm, Figure 7's sphere) with a wall 6 cm behind its centre (so that the
wall's distances are the paper's plane column, D + 0.06 m), lit by a fixed projector's
speckle. Each rig position's rectified pair is matched by OpenCV StereoSGBM (studies/common.py);
``plasterbench evaluate``'s batch scoring gives, per object, σ_d (the disparity error's std
after 3σ rejection) and σ_Z (the depth error's), and eq. (3) gives σ_Z from the measured σ_d.

    .venv/bin/python studies/acquisition_distance.py                 # reduced: 1/10 size (~1 min)
    .venv/bin/python studies/acquisition_distance.py --scale 1       # the paper's 2448×2048 px (long)
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import match_pair, out_folder, print_result, study_parser, text_table, with_realism, write_disparity  # noqa: E402

from generator import api  # noqa: E402

SEED = "../shared/seeds/001_c98bd6aaa1d9d755.txt, Table 1"
# Table 1 of seed 001 (quoted): distance D [m], intersection angle α [°], GSD P [mm], σ_Z [mm], σ_d [px]
PAPER = {
    "ball": {"D": [0.70, 0.80, 0.89, 0.99, 1.11, 1.25, 1.39], "alpha": [6.13, 5.39, 4.79, 4.33, 3.88, 3.44, 3.09],
             "P": [0.30, 0.34, 0.39, 0.43, 0.48, 0.54, 0.60], "sigma_z": [0.39, 0.46, 0.51, 0.62, 0.76, 1.06, 1.35],
             "sigma_d": [0.14, 0.13, 0.11, 0.11, 0.11, 0.12, 0.12]},
    "wall": {"D": [0.76, 0.86, 0.96, 1.05, 1.18, 1.32, 1.46], "alpha": [5.62, 4.99, 4.46, 4.08, 3.65, 3.25, 2.93],
             "P": [0.33, 0.37, 0.41, 0.45, 0.51, 0.57, 0.63], "sigma_z": [0.45, 0.52, 0.66, 0.76, 1.00, 1.26, 1.58],
             "sigma_d": [0.13, 0.12, 0.12, 0.12, 0.13, 0.13, 0.13]},
}
NAMES = {"ball": "best fitting sphere", "wall": "best fitting plane"}
TARGET = (0.0, 0.0, 0.30)
WALL_BEHIND = 0.06


def scene(scale: float, distances: list[float]) -> dict:
    """The scene: the rig (distance_sweep), the ball, the wall and a projector whose speckle is
    about 6 camera pixels at 0.7 m at every ``scale`` (its resolution scales with the cameras)."""
    proj_w = 4 * round(2048 * min(1.0, 1.25 * scale) / 4)
    proj_h = 3 * proj_w // 4
    proj_pos = (0.0, -1.75, TARGET[2] + 0.30)
    dist = math.dist(proj_pos, (0.0, WALL_BEHIND, TARGET[2]))
    fx = proj_w * dist / 1.3  # the projector's image covers about 1.3 m at the wall
    return {
        "name": "study-acquisition-distance",
        "description": "seed 001 Table 1: a 7.5 cm rig at seven distances from a ball and a wall",
        "objects": [
            {"id": "ball", "shape": "sphere", "center": list(TARGET), "radius": 0.075},
            {"id": "wall", "shape": "plane", "center": [0.0, WALL_BEHIND, TARGET[2]], "normal": [0, -1, 0],
             "size": [1.6, 1.2]},
        ],
        "lights": [{"id": "room", "type": "ambient", "radiance": 0.02}],
        "projectors": [{"id": "lcd", "pattern": "speckle_fine", "brightness": 3.0,
                        "intrinsics": {"width": proj_w, "height": proj_h, "fx": fx, "fy": fx,
                                       "cx": proj_w / 2 - 0.5, "cy": proj_h / 2 - 0.5},
                        "pose": {"position": list(proj_pos), "look_at": [0.0, WALL_BEHIND, TARGET[2]]}}],
        "acquisition": [{"id": "rig", "type": "distance_sweep", "target": list(TARGET), "direction": [0, 1, 0],
                         "distances": distances, "rig_baseline": 0.075, "focal_mm": 8.0, "pixel_pitch_um": 3.45,
                         "resolution": [2448, 2048],
                         "shots": [{"id": "speckle", "projector": "lcd", "lights": ["room"]}],
                         # shot and read noise of a CCD like the paper's (Sony ICX625: ~15 ke-), 12 bit
                         "sensor": {"exposure": {"mode": "percentile", "percentile": 99.5}, "full_well": 15000,
                                    "read_noise": 8.0, "bit_depth": 12}}],
        "render": {"spp": 16, "max_depth": 2, "seed": 1},
    }


def run(out: str | Path, scale: float = 0.1, distances: list[float] | None = None, spp: int = 16,
        realistic: bool = False) -> dict:
    """Render, match, score; returns {"rows": {object: [row per distance]}, "text": the tables}."""
    out = Path(out)
    distances = distances or PAPER["ball"]["D"]
    out.mkdir(parents=True, exist_ok=True)
    path = out / "scene.yaml"
    path.write_text(yaml.safe_dump(with_realism(scene(scale, distances), realistic), sort_keys=False))
    ds = api.render(path, out / "dataset", resolution_scale=scale, spp=spp, report=False)
    pairs = list(ds.manifest.pairs)
    for pair in pairs:
        write_disparity(ds.root / "results", pair, match_pair(ds, pair))
    metrics = [f"precision.masks.object:{o}.{k}.std" for o in PAPER for k in ("disparity", "depth")]
    scores = api.evaluate_batch(ds.root, metrics=metrics, plots=["sigma_disparity:depth_m", "sigma_depth:depth_m"],
                                report=False)
    by_pair = {r["pair"]: r for r in scores.table.rows}
    rows: dict[str, list[dict]] = {o: [] for o in PAPER}
    for i, pair in enumerate(pairs):
        entry = ds.manifest.pairs[pair]
        cam0 = ds.cameras[entry.cam0]
        f_px = float(cam0.K[0, 0])
        depth = ds.truth(entry.cam0, "depth")
        labels = ds.truth(entry.cam0, "objects")
        r = by_pair[pair]
        for k, o in enumerate(PAPER):
            z = float(np.median(depth[(labels == ds.manifest.objects.index(o) + 1) & np.isfinite(depth)]))
            sd = r[f"precision.masks.object:{o}.disparity.std"]
            sz = r[f"precision.masks.object:{o}.depth.std"]
            rows[o].append({"pair": pair, "D": z, "alpha": math.degrees(2 * math.atan(entry.baseline / 2 / z)),
                            "P": z / f_px, "sigma_z": sz, "sigma_z_eq3": z**2 / (f_px * entry.baseline) * sd,
                            "sigma_d": sd, "f_px": f_px})
    text = report(rows, scale, ds.cameras[ds.manifest.pairs[pairs[0]].cam0])
    (out / "table.txt").write_text(text)
    return {"rows": rows, "text": text, "scores": scores, "dataset": ds.root}


def report(rows: dict, scale: float, cam) -> str:
    """The tables, ours beside the paper's, and why they differ."""
    lines = [f"Acquisition paper Table 1 (seed 001): distance sweep, {cam.width}×{cam.height} px "
             f"(scale {scale:g} of 2448×2048), f = {cam.K[0, 0]:.1f} px, B = 75 mm; "
             f"StereoSGBM, σ after 3σ rejection.\n"]
    for o, rs in rows.items():
        p = PAPER[o]
        header = ["D [m]", "α [°]", "P [mm]", "σ_Z [mm]", "σ_Z eq.3 [mm]", "σ_d [px]", "|", "paper D", "α", "P",
                  "σ_Z", "σ_d"]
        body = []
        for i, r in enumerate(rs):
            # the paper's row of the same rig position (else its nearest distance)
            j = i if len(rs) == len(p["D"]) else min(range(len(p["D"])), key=lambda k: abs(p["D"][k] - r["D"]))
            body.append([r["D"], r["alpha"], r["P"] * 1e3, r["sigma_z"] * 1e3, r["sigma_z_eq3"] * 1e3, r["sigma_d"],
                         "|", p["D"][j], p["alpha"][j], p["P"][j], p["sigma_z"][j], p["sigma_d"][j]])
        lines.append(f"{o} (the paper's {NAMES[o]}; its columns quoted from {SEED})\n")
        lines.append(text_table(header, body, digits=2))
        lines.append("\n")
    lines.append(WHY.format(scale=scale, inv=1 / scale))
    return "".join(lines)


WHY = """Where and why the figures differ:
- σ_d: the paper's is derived from σ_Z through eq. (3) (SURE, real images); ours is measured
  (SGBM against the exact truth). Like the paper's, it stays roughly constant over the
  distances, and eq. (3) with it predicts our σ_Z (the σ_Z eq.3 column).
- σ_Z scales with Z²/(f·B): at scale {scale:g} the focal length in pixels is {scale:g} × the
  paper's, so the same σ_d gives {inv:g} × the paper's σ_Z; compare σ_Z only at --scale 1.
- The paper fits a sphere and a plane and keeps the residuals within 3σ; we compare with the
  exact truth per pixel and apply the same 3σ rule (one pass), so exterior-orientation and
  fitting errors are absent here; the images have a simulated 12-bit CCD's shot and read noise.
- D: ours is the median truth depth of the object's pixels (the ball's visible cap is ~6 cm
  nearer than its centre, which the rig's distance and the paper's D refer to); rows are
  matched by rig position.
- SGBM's subpixel interpolation is coarser than SURE's (its fixed point has 1/16 px steps and
  its parabola fit biases towards integers): at small disparity ranges this discretisation is
  what the paper's Figure 6 shows too. The wall faces the rig, so its true disparity is one
  value at each distance and its σ_d is SGBM's subpixel error at that one fraction: it jumps
  between distances, where the paper's plane (a fit over a real, slightly slanted surface)
  stays at 0.12–0.13 px. The ball's disparities span many fractions and its σ_d is steady.
"""


def main(argv=None) -> int:
    args = study_parser(__doc__, 0.1, "2448×2048", "acquisition-distance").parse_args(argv)
    return print_result(run(out_folder(args, "acquisition-distance"), args.scale, spp=args.spp,
                            realistic=args.realistic))


if __name__ == "__main__":
    sys.exit(main())

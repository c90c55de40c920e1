"""Monte-Carlo noise of the realistic laboratory, source by source, against the sensor's noise.

Run by hand, never in CI (about a minute on 2 cores at the default scale):

    .venv/bin/python bench/bench_mc_noise.py                 # scale 0.25 of the 2448×2048 rig
    .venv/bin/python bench/bench_mc_noise.py --scale 0.5

Why: a real photograph has shot and read noise but no Monte-Carlo noise; a render has both, and
where the second is not far below the first, a study measures the renderer, not the laboratory.
The scene is the distance study's (studies/acquisition_distance.py: a plaster ball 6 cm before
a wall, lit by the projector's speckle and a dim room) at one rig distance, 0.7 m, in four
versions: ideal; with only the projector's lens of ``realism: realistic`` (defocus); with only
its subsurface plaster (ℓ' = 0.1 mm, albedo 0.8), rendered ``volumetric`` (volpath, with the
``sampler: independent`` its random walks need) and ``diffusion`` (the dipole's kernel over
the Lambertian render, generator.render.subsurface); and fully realistic (diffusion). Each renders at 16 and 64 spp with the same
seed; the left camera's linear radiance (the EXR, before the sensor) gives, per object, the
robust relative noise of the 16-spp image: NMAD(I₁₆ − I₆₄) / √(1 + 16/64) / median(I₆₄) (the
two renders' noises are independent, and the 64-spp one has a quarter of the variance).
Beside it: the relative shot and read noise that the study's sensor (full well 15,000 e⁻, read
noise 8 e⁻, exposed at the 99.5th percentile) adds at the same pixels, median over the object.

Measured (scale 0.25, 2 cores): relative MC noise at 16 spp, ball / wall: ideal 0.007 / 0.003,
defocus 0.014 / 0.003, volumetric subsurface 0.432 / 0.188 (the realistic preset rendered
volumetric, as it was before the diffusion model, gave 0.432 / 0.189); the sensor's noise is
about 0.01–0.02. The subsurface random walks (and the independent sampler they need, which no
longer stratifies the pixel's area over the speckle) are the whole of it; the projector's
lens adds little. Noise falls as 1/√spp, so the ball would need about (0.43 / 0.01)² × 16 ≈
30,000 spp to come under the sensor's. The diffusion model adds none: diffusion
0.008 / 0.003 and realistic (with it) 0.014 / 0.003, at or below the sensor's 0.014 / 0.012.
"""

from __future__ import annotations

import argparse
import copy
import sys
import tempfile
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "studies"))

import acquisition_distance as study  # noqa: E402  (studies/ is a folder of scripts)

from generator import api, io  # noqa: E402
from generator.scene.realism import apply_realism  # noqa: E402

SPP = (16, 64)


def cases(scale: float) -> dict[str, dict]:
    """The five scenes: ideal, its projector lens only, its subsurface plaster only (volumetric,
    with the independent sampler it needs; and diffusion), realistic (with diffusion)."""
    base = study.scene(scale, [0.7])
    real = apply_realism({**copy.deepcopy(base), "realism": "realistic"})
    defocus, volumetric, diffusion = copy.deepcopy(base), copy.deepcopy(base), copy.deepcopy(base)
    for p, rp in zip(defocus["projectors"], real["projectors"]):
        p["lens"] = rp["lens"]
    for o, vo, ro in zip(diffusion["objects"], volumetric["objects"], real["objects"]):
        if "material" in ro and "material" not in o:
            o["material"] = dict(ro["material"], subsurface_model="diffusion")
            vo["material"] = dict(ro["material"], subsurface_model="volumetric")
    volumetric["render"]["sampler"] = "independent"
    return {"ideal": base, "defocus": defocus, "volumetric": volumetric, "diffusion": diffusion, "realistic": real}


def linear_image(ds, camera: str) -> np.ndarray:
    (path,) = sorted((ds.root / "images").glob(f"{camera}__*.exr"))
    channels = io.read_exr(path)
    return np.stack([channels["R"], channels["G"], channels["B"]], -1).mean(-1)


def sensor_noise(image: np.ndarray, mask: np.ndarray, full_well: float, read_noise: float) -> float:
    """Median relative shot and read noise over ``mask`` at the study's exposure (99.5th percentile
    of the image at the full well)."""
    electrons = full_well * image / np.percentile(image[np.isfinite(image)], 99.5)
    e = electrons[mask]
    return float(np.median(np.sqrt(e + read_noise**2) / e))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scale", type=float, default=0.25, help="of the 2448×2048 cameras (0.25)")
    args = ap.parse_args()
    sensor = study.scene(args.scale, [0.7])["acquisition"][0]["sensor"]
    print(f"relative noise of the linear image, robust (NMAD), at {SPP[0]} spp, scale {args.scale:g}; "
          f"beside it the sensor's shot + read noise ({sensor['full_well']} e-, {sensor['read_noise']} e-)")
    print(f"{'scene':12s} {'ball MC':>8s} {'wall MC':>8s} {'ball sensor':>12s} {'wall sensor':>12s}")
    with tempfile.TemporaryDirectory() as tmp:
        for name, scene in cases(args.scale).items():
            path = Path(tmp) / f"{name}.yaml"
            path.write_text(yaml.safe_dump(scene, sort_keys=False))
            images = {}
            for spp in SPP:
                ds = api.render(path, Path(tmp) / f"{name}_{spp}", resolution_scale=args.scale, spp=spp,
                                report=False, force=True)
                camera = sorted(ds.cameras)[0]
                images[spp] = linear_image(ds, camera)
            labels, objects = ds.truth(camera, "objects"), ds.manifest.objects
            row = []
            for obj in ("ball", "wall"):
                m = labels == objects.index(obj) + 1
                d = (images[SPP[0]] - images[SPP[1]])[m]
                nmad = 1.4826 * np.median(np.abs(d - np.median(d)))
                row.append(nmad / np.sqrt(1 + SPP[0] / SPP[1]) / np.median(images[SPP[1]][m]))
            noise = [sensor_noise(images[SPP[1]], labels == objects.index(o) + 1, sensor["full_well"],
                                  sensor["read_noise"]) for o in ("ball", "wall")]
            print(f"{name:12s} {row[0]:8.3f} {row[1]:8.3f} {noise[0]:12.3f} {noise[1]:12.3f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Evaluate benchmark: ``plasterbench evaluate --cloud/--mesh --register`` on 1,000,000 points of
the benchmark scene (issue 15, item 4: at most 60 s and 2 GB peak RSS on 2 cores).

Run by hand, never in CI (the first run renders a small dataset, about a minute; then each
evaluation is a subprocess of well under a minute):

    .venv/bin/python bench/bench_evaluate.py                 # 1,000,000 points, cloud and mesh, + old/new
    .venv/bin/python bench/bench_evaluate.py --points 200000 --no-old

1. The dataset: scenes/benchmark.yaml's 14 objects, lit by its room light only, seen by the
   benchmark camera from the reference station and three robot stations, rendered at
   ``--resolution-scale`` 1 (1360×904 px) and 1 spp into ``--workdir``/dataset (kept between
   runs). The evaluator scores against the dataset's exact geometry, so the image size only
   sets how many truth positions there are.
2. The reconstruction: the truth ``position`` pixels of the four cameras, camera by camera
   (the reference station alone has about 1.1 million), the first ``--points`` of them,
   moved by a known similarity (scale 1 + 4e-4, 0.03° about a tilted axis,
   (0.4, −0.3, 0.5) mm), with Gaussian noise (σ = 0.15 mm per axis) and 1 % gross outliers
   (±10 mm). The cloud is a binary PLY of these points; the mesh is the same points with each
   camera's pixel grid triangulated (two triangles per 2×2 block of valid pixels whose depths
   differ by under 2 %), less the faces with an edge over 4 × the median longest edge (a
   mesher's edge limit: the outliers stay in as loose vertices rather than as spikes of 10 mm
   faces, which the self-intersection test would have to pair with thousands of faces each).
3. Each evaluation is ``plasterbench evaluate DATASET --cloud|--mesh FILE --register`` in a
   fresh subprocess; printed: wall time, CPU time (user + system, both cores: on a machine
   shared with other work the wall time grows, the CPU time much less), peak RSS
   (``os.wait4``'s ru_maxrss of that child), and the registration's scale against the
   expected 1 / (1 + 4e-4).
4. Old against new: the code of ``--old-commit`` (the evaluator before the compiled candidate
   search) is extracted with ``git archive`` into a temporary folder and run the same way on a
   ``--old-points`` subset (50,000 by default: the old code needs minutes and gigabytes for
   more); the new code runs on the same subset; the ratio of their wall times is printed.

Goals: ≤ 60 s and ≤ 2 GB (2048 MiB) for each evaluation of 1,000,000 points.

Measured on 2 cores (quiet machine, 2026-12-24): --cloud --register 19.0 s wall, 22.9 s CPU,
586 MiB; --mesh --register (1,925,286 faces) 47.5 s wall, 51.4 s CPU, 1721 MiB: item 4 PASS.
The cloud took 54 s and 1571 MiB before prisms (the benchmark's three test articles) were searched
only for the points nearer their bounding box than the distances already found; the evaluation
is the same to the last digit. Old (1bb60ec) against new on 50,000 points: 60.3 s against
6.6 s (9.1x). Earlier (before the box-slab broad phase, c99cffe, paired on a loaded machine): mesh
57.1 / 78.1 s wall; the same 24,434 self-intersecting faces and completeness 0.799595 throughout.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SCENE = ROOT / "scenes" / "benchmark.yaml"
OLD_COMMIT = "1bb60ec"  # the evaluator with the numpy candidate search and Powell on the exact E_1/2

TIME_GOAL_S = 60.0
RSS_GOAL_MIB = 2048.0
STATIONS = [  # the reference station and three of the robot's (scenes/benchmark.yaml)
    {"position": [0.0, -1.2, 0.85], "look_at": [0.0, 0.02, 0.05]},
    {"position": [-0.790, -0.922, 0.818], "look_at": [0.0, 0.02, 0.05]},
    {"position": [0.421, -1.136, 0.818], "look_at": [0.0, 0.02, 0.05]},
    {"position": [0.851, -0.694, 0.982], "look_at": [0.0, 0.02, 0.05]},
]
SCALE = 1 + 4e-4
ROTATION = (0.03, [0.3, -0.5, 0.8])  # degrees, axis
TRANSLATION = [0.4e-3, -0.3e-3, 0.5e-3]
NOISE_M = 0.15e-3
OUTLIER_SHARE = 0.01
OUTLIER_M = 0.010
DEPTH_JUMP = 0.02
EDGE_LIMIT = 4.0


def say(line: str = "") -> None:
    sys.stdout.write(line + "\n")
    sys.stdout.flush()


def pass_miss(ok: bool) -> str:
    return "PASS" if ok else "MISS"


def make_dataset(out: Path, resolution_scale: float) -> Path:
    """The benchmark scene's objects seen by four stations (rendered once, then reused)."""
    if (out / "manifest.json").exists():
        return out
    from generator.pipeline import Overrides, render_dataset
    from generator.scene import config as cfg

    data = cfg.read_yaml(SCENE)
    data["name"] = "benchmark_evaluate"
    data["lights"] = [light for light in data["lights"] if light["id"] == "room"]
    data["projectors"] = []
    data["acquisition"] = [{"id": "stations", "type": "stations", "intrinsics": {"preset": "isprs_benchmark"},
                            "poses": STATIONS, "shots": [{"id": "room", "lights": ["room"]}]}]
    data["render"] = {"spp": 1, "max_depth": 2, "seed": 0, "sampler": "independent"}
    scene = cfg.scene_from_data(data, SCENE)
    t = time.perf_counter()
    render_dataset(scene, out, overrides=Overrides(resolution_scale=resolution_scale, spp=1), scene_file=SCENE)
    say(f"dataset rendered in {time.perf_counter() - t:.0f} s: {out}")
    return out


def _rotation_matrix(deg: float, axis) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    axis = np.asarray(axis, dtype=np.float64)
    return Rotation.from_rotvec(np.radians(deg) * axis / np.linalg.norm(axis)).as_matrix()


def make_points(dataset: Path, n_points: int, out: Path, seed: int = 0) -> dict:
    """The cloud and the mesh of step 2 of the module docstring; returns their paths and sizes."""
    from generator.dataset.reader import load
    from generator.io import write_ply

    ds = load(dataset)
    rng = np.random.default_rng(seed)
    parts, faces, offset = [], [], 0
    for cid in ds.cameras:
        pos = ds.truth(cid, "position").astype(np.float64)
        depth = ds.truth(cid, "depth").astype(np.float64)
        h, w = depth.shape
        valid = np.isfinite(pos).all(axis=2) & np.isfinite(depth)
        index = np.full((h, w), -1, dtype=np.int64)
        index[valid] = offset + np.arange(int(valid.sum()))
        parts.append(pos[valid])
        # two triangles per 2×2 block of valid pixels without a depth jump
        i00, i01, i10, i11 = index[:-1, :-1], index[:-1, 1:], index[1:, :-1], index[1:, 1:]
        z = np.stack([depth[:-1, :-1], depth[:-1, 1:], depth[1:, :-1], depth[1:, 1:]])
        with np.errstate(invalid="ignore"):
            smooth = (np.nanmax(z, axis=0) - np.nanmin(z, axis=0)) < DEPTH_JUMP * np.nanmin(z, axis=0)
        ok = (i00 >= 0) & (i01 >= 0) & (i10 >= 0) & (i11 >= 0) & smooth
        faces.append(np.column_stack([i00[ok], i10[ok], i01[ok]]))
        faces.append(np.column_stack([i01[ok], i10[ok], i11[ok]]))
        offset += int(valid.sum())
    points = np.vstack(parts)
    if len(points) < n_points:
        raise SystemExit(f"the dataset has only {len(points)} truth positions; raise --resolution-scale")
    points = points[:n_points]
    faces = np.vstack(faces)
    faces = faces[(faces < n_points).all(axis=1)]
    R = _rotation_matrix(*ROTATION)
    moved = SCALE * points @ R.T + np.asarray(TRANSLATION)
    moved += rng.normal(0.0, NOISE_M, moved.shape)
    outliers = rng.choice(n_points, size=int(OUTLIER_SHARE * n_points), replace=False)
    moved[outliers] += rng.uniform(-OUTLIER_M, OUTLIER_M, (len(outliers), 3))
    # a mesher's edge limit: no face with an edge over EDGE_LIMIT × the median longest edge
    tri = moved[faces]
    longest = np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2).max(axis=1)
    faces = faces[longest <= EDGE_LIMIT * np.median(longest)]
    out.mkdir(parents=True, exist_ok=True)
    cloud, mesh = out / f"cloud_{n_points}.ply", out / f"mesh_{n_points}.ply"
    vertex = {"x": moved[:, 0], "y": moved[:, 1], "z": moved[:, 2]}
    write_ply(cloud, vertex)
    write_ply(mesh, vertex, faces.astype(np.int32))
    return {"cloud": cloud, "mesh": mesh, "points": n_points, "faces": len(faces)}


def run_evaluate(dataset: Path, kind: str, path: Path, out: Path, code: Path = ROOT) -> dict:
    """``plasterbench evaluate DATASET --KIND PATH --register`` in a fresh subprocess running the
    package under ``code``: wall time, the peak RSS of that child (os.wait4), the evaluation."""
    env = dict(os.environ, PYTHONPATH=str(code))
    argv = [sys.executable, "-m", "generator", "evaluate", str(dataset), f"--{kind}", str(path), "--register",
            "--out", str(out)]
    with tempfile.TemporaryFile() as log:
        t = time.perf_counter()
        proc = subprocess.Popen(argv, env=env, cwd=code, stdout=log, stderr=subprocess.STDOUT)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t
        proc.returncode = os.waitstatus_to_exitcode(status)
        if proc.returncode != 0:
            log.seek(0)
            raise SystemExit(f"evaluate failed ({proc.returncode}): {log.read().decode()[-2000:]}")
    result = json.loads((out / "evaluation.json").read_text())
    return {"wall_s": wall, "cpu_s": usage.ru_utime + usage.ru_stime, "rss_mib": usage.ru_maxrss / 1024.0,
            "result": result}  # ru_maxrss: KiB on Linux


def old_code(commit: str, into: Path) -> Path:
    """The package as it was at ``commit`` (git archive), for the old/new ratio."""
    into.mkdir(parents=True, exist_ok=True)
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", commit, "generator"], check=True,
                             stdout=subprocess.PIPE).stdout
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive, check=True)
    return into


def subset(src: Path, n: int, out: Path) -> Path:
    """The first n points of a cloud PLY, as a PLY."""
    from generator.evaluate.inputs import read_surface
    from generator.io import write_ply

    p = read_surface(src).points[:n]
    path = out / f"cloud_{n}.ply"
    write_ply(path, {"x": p[:, 0], "y": p[:, 1], "z": p[:, 2]})
    return path


def report(label: str, run: dict, n: int) -> bool:
    reg = run["result"]["figures"]["robust_norms"]["surface"]["registration"]
    scale = reg["transform"]["scale"]
    ok = run["wall_s"] <= TIME_GOAL_S and run["rss_mib"] <= RSS_GOAL_MIB
    say(f"  {label:<28} {n:>9,} points  {run['wall_s']:6.1f} s (cpu {run['cpu_s']:5.1f} s)  {run['rss_mib']:7.0f} MiB  "
        f"E_1/2 {reg['before']['norms']['E_1/2'] * 1e3:.4f} -> {reg['after']['norms']['E_1/2'] * 1e3:.4f} mm  "
        f"scale {scale:.6f} (expected {1 / SCALE:.6f})  distance calls {reg['search'].get('distance_calls', 'n/a')}")
    surface = run["result"]["figures"]["surface"]
    extra = f"completeness {surface['completeness']['value']:.6f} of {surface['completeness']['n']:,} samples"
    if "self_intersections" in surface:
        extra += f", self-intersecting faces {surface['self_intersections']['faces']:,}"
    say(f"  {'':<28} {extra}")
    return ok


def prepare(work: Path, n_points: int, resolution_scale: float) -> dict:
    """Steps 1 and 2 in a child process, so that this one stays small: a child's ru_maxrss
    counts the pages it shared with its parent before exec."""
    out = subprocess.run([sys.executable, __file__, "--prepare", "--workdir", str(work), "--points", str(n_points),
                          "--resolution-scale", str(resolution_scale)], check=True, stdout=subprocess.PIPE,
                         text=True, cwd=ROOT).stdout.strip().splitlines()
    for line in out[:-1]:
        say(line)
    return json.loads(out[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--workdir", type=Path, default=ROOT / "renders" / "bench-evaluate")
    ap.add_argument("--points", type=int, default=1_000_000)
    ap.add_argument("--resolution-scale", type=float, default=1.0)
    ap.add_argument("--old-points", type=int, default=50_000)
    ap.add_argument("--old-commit", default=OLD_COMMIT)
    ap.add_argument("--no-old", action="store_true", help="skip the old/new ratio")
    ap.add_argument("--no-mesh", action="store_true", help="skip the mesh")
    ap.add_argument("--prepare", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    work = args.workdir
    if args.prepare:  # the child of prepare(): render and write the inputs, report their sizes
        dataset = make_dataset(work / "dataset", args.resolution_scale)
        files = make_points(dataset, args.points, work / "input")
        say(json.dumps({"dataset": str(dataset), **{k: str(v) for k, v in files.items()}}))
        return 0
    files = prepare(work, args.points, args.resolution_scale)
    dataset = Path(files["dataset"])
    files = {"cloud": Path(files["cloud"]), "mesh": Path(files["mesh"]), "points": int(files["points"]),
             "faces": int(files["faces"])}
    say(f"input: {files['points']:,} points; mesh of the same points with {files['faces']:,} faces; "
        f"machine: {os.cpu_count()} cores")
    say(f"goal: <= {TIME_GOAL_S:.0f} s and <= {RSS_GOAL_MIB:.0f} MiB peak RSS per evaluation")
    ok = report("evaluate --cloud --register", run_evaluate(dataset, "cloud", files["cloud"], work / "out_cloud"),
                files["points"])
    if not args.no_mesh:
        ok &= report("evaluate --mesh --register", run_evaluate(dataset, "mesh", files["mesh"], work / "out_mesh"),
                     files["points"])
    say(f"item 4 (1,000,000 points, 60 s, 2 GB): {pass_miss(ok and args.points >= 1_000_000)}")
    if not args.no_old:
        small = subset(files["cloud"], args.old_points, work / "input")
        with tempfile.TemporaryDirectory() as tmp:
            old = old_code(args.old_commit, Path(tmp) / "old")
            r_old = run_evaluate(dataset, "cloud", small, work / "out_old", code=old)
            r_new = run_evaluate(dataset, "cloud", small, work / "out_new")
        say(f"old ({args.old_commit}) against new on the first {args.old_points:,} points of the cloud:")
        report(f"old {args.old_commit}", r_old, args.old_points)
        report("new", r_new, args.old_points)
        say(f"  old/new wall time {r_old['wall_s'] / r_new['wall_s']:.1f}x, "
            f"peak RSS {r_old['rss_mib'] / r_new['rss_mib']:.1f}x")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

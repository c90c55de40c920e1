"""Pipeline overhead against a bare Mitsuba script, whole processes, wall time and peak memory.

Run by hand, never in CI (a full run, 1360×904 at 64 spp with 3 repeats and the 200-image
memory run, takes about 10 minutes on 2 cores; ``--quick`` about one):

    .venv/bin/python bench/bench_overhead.py                  # issue 15 items 1 and 2
    .venv/bin/python bench/bench_overhead.py --quick          # resolution scale 0.25, 16 spp, 1 repeat

What it compares (issue 15, item 1). The bench writes a sphere-on-plane scene to a temporary
YAML file: four 1360×904 views at 64 spp, ``max_depth: 3``, one point light and an ambient
light. Then, alternating (which goes first alternates too), ``--repeats`` times:

- ``plasterbench render SCENE --out TMP --force --quiet --no-report``, and
- a ~25-line bare script (written to a temporary file by this bench, printed by ``--show-bare``)
  that builds the same scene with ``mi.load_dict``, renders the four views with ``mi.render`` and
  writes their EXRs with ``mi.Bitmap``: the images only, no truth, no PNG, no manifest.

Each runs as a subprocess; its wall time and peak RSS come from ``os.wait4``'s rusage. The
ratios are of the medians (goals: time ≤ 1.10, memory ≤ 2.0). The bare script renders with the
pipeline's seeds and sensors, so its EXRs equal the pipeline's pixel for pixel (checked: the
comparison is of the same images).

Where the extra time goes. A child process (this file with ``--breakdown-child``) runs the
pipeline's own pieces one by one, single-threaded between renders, on the same scene: importing
plasterbench, planning, building the Mitsuba scenes, each camera's truth casts, the renders,
EXR writing of the images and the truth layers under each lossless compression of OpenEXR's
writer and with the dataset's own ZIP writer (generator.io.encode_exr, marked), the sensor model
and PNG encoding (the dataset's encoder beside OpenCV's), sha256 of what was written, the
manifest. The writer thread's competition with the renderer shows as the pipeline's renders
being slower than the child's solo ones (the residual). The report is off (``--no-report``).

Memory over a long run (item 2): ``plasterbench render`` of ``--rss-images`` images (default
200; one camera, stations of the same scene) at the same resolution and ``--rss-spp`` (default
4: memory does not depend on spp), its RSS sampled from /proc while it runs, with the images
finished at each sample: the first and last tenth's medians are printed (flat: their ratio near
1), and the peak.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
TIME_GOAL = 1.10
RSS_GOAL = 2.0
WIDTH, HEIGHT, FOCAL = 1360, 904, 1500.0


def say(line: str = "") -> None:
    sys.stdout.write(line + "\n")
    sys.stdout.flush()


def pass_miss(ok: bool) -> str:
    return "PASS" if ok else "MISS"


def _scene_data(n_views: int, spp: int, width: int, height: int, stations: int | None = None) -> dict:
    """The sphere-on-plane scene: ``n_views`` cameras around it (or, with ``stations``, one
    camera block of that many robot stations: the long memory run)."""
    def camera(k: int, n: int) -> dict:
        a = 2 * math.pi * k / n
        return {"id": f"cam{k}",
                "intrinsics": {"width": width, "height": height, "fx": FOCAL * width / WIDTH,
                               "fy": FOCAL * width / WIDTH, "cx": (width - 1) / 2, "cy": (height - 1) / 2},
                "pose": {"position": [round(1.2 * math.sin(a), 6), round(-1.2 * math.cos(a), 6), 0.9],
                         "look_at": [0.0, 0.0, 0.05], "up": [0.0, 0.0, 1.0]}}
    data = {
        "name": "overhead",
        "objects": [{"id": "ball", "shape": "sphere", "center": [0.0, 0.0, 0.1], "radius": 0.1,
                     "material": "plaster"},
                    {"id": "ground", "shape": "plane", "center": [0.0, 0.0, 0.0], "normal": [0.0, 0.0, 1.0],
                     "size": [1.0, 1.0], "material": "plaster"}],
        "lights": [{"id": "key", "type": "point", "position": [0.5, -0.5, 1.5], "intensity": 50.0},
                   {"id": "fill", "type": "ambient", "radiance": 0.05}],
        "render": {"spp": spp, "max_depth": 3, "seed": 0},
    }
    data["cameras"] = [camera(k, stations or n_views) for k in range(stations or n_views)]
    return data


def write_scene(path: Path, data: dict) -> None:
    import yaml

    path.write_text(yaml.safe_dump(data, sort_keys=False))


# ---------------------------------------------------------------------------------------------
# The bare script: written out with the scene's numbers in it, run as its own process.
# ---------------------------------------------------------------------------------------------

BARE_TEMPLATE = '''\
import sys
import mitsuba as mi
mi.set_variant({variant!r})
out = sys.argv[1]
plaster = {{"type": "twosided", "material": {{"type": "diffuse", "reflectance": {{"type": "rgb", "value": {albedo}}}}}}}
scene = mi.load_dict({{
    "type": "scene", "integrator": {{"type": "path", "max_depth": {max_depth}, "hide_emitters": False}},
    "ball": {{"type": "sphere", "center": {center}, "radius": {radius}, "bsdf": plaster}},
    "ground": {{"type": "rectangle", "to_world": mi.ScalarTransform4f({plane}), "bsdf": plaster}},
    "key": {{"type": "point", "position": {light}, "intensity": {{"type": "rgb", "value": {intensity}}}}},
    "fill": {{"type": "constant", "radiance": {{"type": "rgb", "value": {ambient}}}}},
}})
views = {views}
for name, fov, px, py, to_world, seed in views:
    sensor = mi.load_dict({{
        "type": "perspective", "fov": fov, "fov_axis": "x", "near_clip": 1e-5, "far_clip": 1e4,
        "principal_point_offset_x": px, "principal_point_offset_y": py,
        "to_world": mi.ScalarTransform4f(to_world),
        "film": {{"type": "hdrfilm", "width": {width}, "height": {height}, "rfilter": {{"type": "box"}},
                 "pixel_format": "rgb", "component_format": "float32"}},
        "sampler": {{"type": {sampler!r}, "sample_count": {spp}}},
    }})
    image = mi.render(scene, sensor=sensor, spp={spp}, seed=seed)
    mi.Bitmap(image).write(f"{{out}}/{{name}}.exr")
'''


def bare_script(scene_file: Path, variant: str) -> str:
    """The bare script of ``scene_file`` with the pipeline's numbers: its sensors (the built-in
    perspective camera, as generator.render.scene.sensor_dict makes it), seeds and geometry."""
    from generator import api
    from generator.render.scene import sensor_dict
    from generator.scene import config as cfg
    from generator.scene.geometry import scene_geometry

    plan = api.plan(scene_file)
    scene = plan.scene
    ball, ground = scene.objects
    _, plane = scene_geometry(scene, scene_file)
    light = next(x for x in scene.lights if isinstance(x, cfg.PointLight))
    ambient = next(x for x in scene.lights if isinstance(x, cfg.AmbientLight))
    views = []
    for shot in plan.shots:
        d = sensor_dict(plan.cameras[shot.camera], scene.render.spp, scene.render.sampler, use_builtin=True)
        views.append((shot.id, float(d["fov"]), float(d["principal_point_offset_x"]),
                      float(d["principal_point_offset_y"]), np.asarray(d["to_world"].matrix).tolist(),
                      plan.seeds[shot.id]))
    cam = next(iter(plan.cameras.values()))
    return BARE_TEMPLATE.format(
        variant=variant, albedo=[float(c) for c in np.broadcast_to(ball.material.rgb, 3)],
        max_depth=scene.render.max_depth, center=list(ball.center), radius=ball.radius,
        plane=np.asarray(plane.to_world).tolist(), light=list(light.position),
        intensity=[float(light.intensity)] * 3, ambient=[float(ambient.radiance)] * 3, views=views,
        width=cam.width, height=cam.height, sampler=scene.render.sampler, spp=scene.render.spp)


# ---------------------------------------------------------------------------------------------
# Whole processes: wall time and peak RSS from os.wait4
# ---------------------------------------------------------------------------------------------


def run_process(cmd: list[str], sample_rss: Path | None = None) -> dict:
    """Run ``cmd``; {wall s, peak RSS MiB, stderr, samples}. With ``sample_rss`` (a dataset
    folder), RSS is also sampled every 0.25 s with the number of images written so far."""
    err = tempfile.TemporaryFile()
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=err)
    samples: list[tuple[float, int, float]] = []
    stop = threading.Event()

    def sample() -> None:
        status = Path(f"/proc/{proc.pid}/status")
        while not stop.wait(0.25):
            try:
                rss = next(int(x.split()[1]) for x in status.read_text().splitlines() if x.startswith("VmRSS"))
            except (OSError, StopIteration):
                continue
            images = sample_rss / "images"
            n = sum(1 for p in images.iterdir() if p.suffix == ".png") if images.is_dir() else 0
            samples.append((time.perf_counter() - t0, n, rss / 1024))

    thread = threading.Thread(target=sample, daemon=True) if sample_rss is not None else None
    if thread:
        thread.start()
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    stop.set()
    if thread:
        thread.join()
    proc.returncode = os.waitstatus_to_exitcode(status)
    err.seek(0)
    stderr = err.read().decode(errors="replace")
    if proc.returncode != 0:
        sys.stderr.write(f"command failed ({proc.returncode}): {' '.join(cmd)}\n{stderr}")
        raise SystemExit(1)
    return {"wall": wall, "rss": usage.ru_maxrss / 1024, "stderr": stderr, "samples": samples,
            "cpu": usage.ru_utime + usage.ru_stime}


def plasterbench_cmd(scene_file: Path, out: Path, variant: str, quiet: bool = True) -> list[str]:
    exe = Path(sys.executable).with_name("plasterbench")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "generator"]
    return cmd + ["render", str(scene_file), "--out", str(out), "--force", "--no-report", "--variant", variant] + (
        ["--quiet"] if quiet else [])


def same_images(bare_dir: Path, dataset: Path) -> float:
    """The largest |difference| between the bare script's EXRs and the dataset's (0: the same images)."""
    from generator import io

    worst = 0.0
    for path in sorted(bare_dir.glob("*.exr")):
        a = io.read_exr(path)
        b = io.read_exr(dataset / "images" / path.name)
        worst = max(worst, max(float(np.nanmax(np.abs(a[c] - b[c]))) for c in "RGB"))
    return worst


def compare(args, tmp: Path, scene_file: Path, variant: str) -> dict:
    script = tmp / "bare.py"
    script.write_text(bare_script(scene_file, variant))
    pipe, bare = [], []
    for i in range(args.repeats):
        for which in (("pipeline", "bare") if i % 2 == 0 else ("bare", "pipeline")):
            if which == "pipeline":
                r = run_process(plasterbench_cmd(scene_file, tmp / f"dataset{i}", variant))
                pipe.append(r)
                say(f"  repeat {i + 1}/{args.repeats}: plasterbench render  {r['wall']:7.2f} s  {r['rss']:6.0f} MiB "
                    f"(cpu {r['cpu']:.1f} s)")
            else:
                out = tmp / f"bare{i}"
                out.mkdir()
                r = run_process([sys.executable, str(script), str(out)])
                bare.append(r)
                say(f"  repeat {i + 1}/{args.repeats}: bare script          {r['wall']:7.2f} s  {r['rss']:6.0f} MiB "
                    f"(cpu {r['cpu']:.1f} s)")
    diff = same_images(tmp / "bare0", tmp / "dataset0")
    med = {k: (statistics.median(r[k] for r in pipe), statistics.median(r[k] for r in bare))
           for k in ("wall", "rss", "cpu")}
    return {"pipe_cpu": med["cpu"][0], "bare_cpu": med["cpu"][1],
            "pipe_wall": med["wall"][0], "bare_wall": med["wall"][1], "pipe_rss": med["rss"][0],
            "bare_rss": med["rss"][1], "image_diff": diff, "pipe_runs": pipe, "bare_runs": bare}


# ---------------------------------------------------------------------------------------------
# The breakdown child: the pipeline's pieces, one at a time
# ---------------------------------------------------------------------------------------------

EXR_COMPRESSIONS = ("NO", "RLE", "ZIPS", "ZIP", "PIZ")  # lossless for float32 and readable by OpenCV's OpenEXR 2
DATASET_EXR = "ZIP*"  # the dataset's: ZIP written by generator.io.encode_exr (zlib-ng's deflate), not OpenEXR


def breakdown_child(args) -> int:
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    import generator.api  # noqa: F401  what `plasterbench render` imports to render (its command runs api.render)
    import generator.cli.app  # noqa: F401  what `plasterbench` imports before it parses
    from generator.pipeline.planner import make_plan
    timings["import plasterbench (less Mitsuba)"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    from generator.render import backend
    mi, dr, variant = backend.mitsuba(args.variant)
    timings["import Mitsuba, set variant"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    from generator.sensor.model import deliver  # numpy only: colour-science is no longer imported to render
    timings["import the sensor model"] = time.perf_counter() - t0

    from generator import io
    from generator.pipeline.mitsuba_scenes import MitsubaScenes, camera_truth, render_unit
    from generator.scene.sensor import IDEAL_SENSOR
    from generator.threads import one_blas_thread

    one_blas_thread().__enter__()  # as the pipeline runs (generator/threads.py), until the child exits

    scene_file = Path(args.scene)
    t0 = time.perf_counter()
    plan = make_plan(scene_file)
    timings["plan (load, validate, expand, hash jobs)"] = time.perf_counter() - t0
    scenes = MitsubaScenes(plan, mi, dr)
    t0 = time.perf_counter()
    for unit in plan.units:
        scenes.get(unit)
    timings["build the Mitsuba scenes"] = time.perf_counter() - t0
    out = Path(args.child_dir)
    t0 = time.perf_counter()
    truth = {cid: camera_truth(plan, scenes, cid, plan.truth_layers[cid]) for cid in plan.cameras}
    timings["truth casts, all cameras"] = time.perf_counter() - t0
    renders, images = [], []
    for unit in plan.units:
        t0 = time.perf_counter()
        images.append(render_unit(plan, scenes, unit))
        renders.append(time.perf_counter() - t0)
    timings["renders (solo)"] = sum(renders)

    exr_outputs = [(rel, data) for outs in truth.values() for rel, write, data in outs if rel.endswith(".exr")]
    png_outputs = [(rel, write, data) for outs in truth.values() for rel, write, data in outs if rel.endswith(".png")]
    exr: dict[str, dict] = {}
    import OpenEXR
    for name in (*EXR_COMPRESSIONS, DATASET_EXR):
        comp = None if name == DATASET_EXR else getattr(OpenEXR, f"{name}_COMPRESSION")  # None: io.encode_exr
        sizes, t_img, t_truth = 0, 0.0, 0.0
        for k, rgb in enumerate(images):
            path = out / f"{name}_img{k}.exr"
            t0 = time.perf_counter()
            io.write_exr_rgb(path, rgb, compression=comp)
            t_img += time.perf_counter() - t0
            sizes += path.stat().st_size
        for k, (rel, data) in enumerate(exr_outputs):
            path = out / f"{name}_truth{k}.exr"
            channels = data if isinstance(data, dict) else (
                {"Z": data} if data.ndim == 2 else {"X": data[..., 0], "Y": data[..., 1], "Z": data[..., 2]})
            t0 = time.perf_counter()
            io.write_exr(path, channels, compression=comp)
            t_truth += time.perf_counter() - t0
            sizes += path.stat().st_size
        exr[name] = {"images": t_img, "truth": t_truth, "bytes": sizes}
    t0 = time.perf_counter()
    delivered = [deliver(rgb, IDEAL_SENSOR, seed=0) for rgb in images]
    timings["sensor model (exposure, sRGB, 16 bit)"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    encoded = [io.encode_png(d.image, significant_bits=d.bit_depth) for d in delivered]
    t_png_images = time.perf_counter() - t0
    encoded += [io.encode_png(data) for _, _, data in png_outputs]
    timings["PNG encoding (images + truth masks)"] = time.perf_counter() - t0
    png = {"dataset": {"images": t_png_images, "truth": timings["PNG encoding (images + truth masks)"] - t_png_images,
                       "bytes": sum(len(b) for b in encoded)}}
    import cv2  # OpenCV's encoder (libpng, zlib level 1), the dataset's before: the same pixels
    t0 = time.perf_counter()
    by_cv = [cv2.imencode(".png", np.ascontiguousarray(d.image[..., ::-1]), [cv2.IMWRITE_PNG_COMPRESSION, 1])[1]
             for d in delivered]
    t_cv_images = time.perf_counter() - t0
    by_cv += [cv2.imencode(".png", data, [cv2.IMWRITE_PNG_COMPRESSION, 1])[1] for _, _, data in png_outputs]
    png["OpenCV"] = {"images": t_cv_images, "truth": time.perf_counter() - t0 - t_cv_images,
                     "bytes": sum(len(b) for b in by_cv)}
    t0 = time.perf_counter()
    for k, data in enumerate(encoded):
        io.atomic_write_bytes(out / f"png{k}.png", data)
    timings["PNG writing (atomic, fsync)"] = time.perf_counter() - t0
    written = sorted(out.iterdir())
    t0 = time.perf_counter()
    for path in written:
        io.sha256_file(path)
    hashing_files = time.perf_counter() - t0
    t0 = time.perf_counter()
    for data in encoded:
        io.sha256_bytes(data) if hasattr(io, "sha256_bytes") else __import__("hashlib").sha256(data).hexdigest()
    hashing_bytes = time.perf_counter() - t0
    n_files = sum(len(outs) for outs in truth.values()) + 2 * len(images)
    per_file = hashing_files / len(written)
    timings["sha256 of the dataset's files (re-read)"] = per_file * n_files

    result = {"variant": variant, "timings": timings, "renders": renders, "exr": exr, "png": png,
              "exr_files": len(images) + len(exr_outputs), "png_files": len(encoded),
              "hash_bytes_png": hashing_bytes, "n_files": n_files,
              "dataset_compression": DATASET_EXR}
    Path(args.child_out).write_text(json.dumps(result))
    return 0


def breakdown(args, tmp: Path, scene_file: Path, variant: str, cmp: dict) -> dict:
    work = tmp / "breakdown"
    work.mkdir()
    out = work / "result.json"
    run_process([sys.executable, str(Path(__file__).resolve()), "--breakdown-child", "--scene", str(scene_file),
                 "--variant", variant, "--child-dir", str(work), "--child-out", str(out)])
    r = json.loads(out.read_text())
    # the pipeline's own log (one more run, not quiet): its per-shot render times with the writer beside them
    log = run_process(plasterbench_cmd(scene_file, tmp / "dataset-log", variant, quiet=False))
    shot_times = [float(x.rsplit(" in ", 1)[1].split(" s")[0]) for x in log["stderr"].splitlines()
                  if x.startswith("shot ") or "] shot " in x]
    write_times = [float(x.rsplit("(+ ", 1)[1].split(" s")[0]) for x in log["stderr"].splitlines()
                   if "(+ " in x and "shot " in x]
    t = r["timings"]
    bare = cmp["bare_wall"]
    say()
    say(f"   where plasterbench's time goes (one child, pieces run one at a time; × the bare script's "
        f"{bare:.2f} s):")
    for label, seconds in t.items():
        say(f"     {label:<44} {seconds:7.2f} s  {seconds / bare:6.3f}")
    ds = r["dataset_compression"]
    say(f"     EXR writing, {r['exr_files']} files (4 images + truth layers), by compression "
        f"(OpenEXR's writer; {ds}: the dataset's, ZIP by generator.io.encode_exr):")
    for name, e in r["exr"].items():
        total = e["images"] + e["truth"]
        say(f"       {name:<5} images {e['images']:6.2f} s  truth {e['truth']:6.2f} s  = {total:6.2f} s "
            f"{total / bare:6.3f}   {e['bytes'] / 2**20:7.1f} MiB{'   ← dataset' if name == ds else ''}")
    if "ZIP" in r["exr"] and ds in r["exr"]:
        a, b = r["exr"][ds], r["exr"]["ZIP"]
        say(f"       {ds} against OpenEXR's ZIP: {(a['images'] + a['truth']) / (b['images'] + b['truth']):.2f}× the "
            f"time, {a['bytes'] / b['bytes']:.3f}× the bytes")
    if "png" in r:
        say(f"     PNG encoding, {r['png_files']} files (4 images + truth masks), by encoder:")
        for name, e in r["png"].items():
            total = e["images"] + e["truth"]
            say(f"       {name:<8} images {e['images']:6.2f} s  masks {e['truth']:6.2f} s  = {total:6.2f} s "
                f"{total / bare:6.3f}   {e['bytes'] / 2**20:7.1f} MiB{'   ← dataset' if name == 'dataset' else ''}")
    say(f"     sha256 from the bytes in memory instead (PNGs only): {r['hash_bytes_png']:.3f} s")
    if shot_times:
        solo = sum(r["renders"])
        say(f"     renders in the pipeline (its log, writer beside them): {sum(shot_times):.2f} s against "
            f"{solo:.2f} s solo ({sum(shot_times) / solo:.3f}×); writer {sum(write_times):.2f} s in all")
    say("     the report: off (--no-report)")
    return r


# ---------------------------------------------------------------------------------------------
# Memory over a long run
# ---------------------------------------------------------------------------------------------


def rss_run(args, tmp: Path, variant: str) -> dict:
    n = args.rss_images
    width, height = round(WIDTH * args.resolution_scale), round(HEIGHT * args.resolution_scale)
    scene_file = tmp / "rss.yaml"
    write_scene(scene_file, _scene_data(n, args.rss_spp, width, height, stations=n))
    dataset = tmp / "dataset-rss"
    r = run_process(plasterbench_cmd(scene_file, dataset, variant), sample_rss=dataset)
    samples = [s for s in r["samples"] if s[1] > 0]
    tenth = max(1, n // 10)
    first = [s[2] for s in samples if s[1] <= tenth]
    last = [s[2] for s in samples if s[1] >= n - tenth]
    out = {"n": n, "wall": r["wall"], "peak": r["rss"],
           "first": statistics.median(first) if first else float("nan"),
           "last": statistics.median(last) if last else float("nan")}
    say()
    say(f"2. memory over {n} images ({width}×{height}, {args.rss_spp} spp, one camera each; RSS sampled "
        f"{len(samples)} times, {r['wall']:.0f} s)")
    say(f"   RSS while the first {tenth} images are written {out['first']:7.0f} MiB (median)")
    say(f"   RSS while the last {tenth} images are written  {out['last']:7.0f} MiB (median)   last/first "
        f"{out['last'] / out['first']:.3f}")
    say(f"   peak RSS {out['peak']:.0f} MiB")
    return out


# ---------------------------------------------------------------------------------------------


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--resolution-scale", type=float, default=1.0, help="camera scale (default 1.0: 1360×904)")
    p.add_argument("--spp", type=int, default=64, help="samples per pixel (default 64; ldsampler: a power of 4)")
    p.add_argument("--repeats", type=int, default=3, help="alternating plasterbench/bare pairs (default 3)")
    p.add_argument("--variant", default="llvm_ad_rgb", help="Mitsuba variant of both (default llvm_ad_rgb)")
    p.add_argument("--rss-images", type=int, default=200, help="images of the memory run (0: skip it)")
    p.add_argument("--rss-spp", type=int, default=4, help="spp of the memory run (default 4)")
    p.add_argument("--no-breakdown", action="store_true", help="skip the breakdown")
    p.add_argument("--quick", action="store_true", help="--resolution-scale 0.25 --spp 16 --repeats 1 "
                   "--rss-images 40")
    p.add_argument("--show-bare", action="store_true", help="print the bare script and exit")
    p.add_argument("--breakdown-child", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--scene", help=argparse.SUPPRESS)
    p.add_argument("--child-dir", help=argparse.SUPPRESS)
    p.add_argument("--child-out", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.quick:
        args.resolution_scale, args.spp, args.repeats, args.rss_images = 0.25, 16, 1, 40
    if args.repeats < 1:
        p.error("--repeats must be at least 1")
    return args


def main(argv=None) -> int:
    args = parse_args(argv)
    if args.breakdown_child:
        return breakdown_child(args)
    with tempfile.TemporaryDirectory(prefix="plasterbench-overhead-") as name:
        tmp = Path(name)
        width, height = round(WIDTH * args.resolution_scale), round(HEIGHT * args.resolution_scale)
        scene_file = tmp / "overhead.yaml"
        write_scene(scene_file, _scene_data(4, args.spp, width, height))
        if args.show_bare:
            say(bare_script(scene_file, args.variant))
            return 0
        say(f"bench_overhead: sphere on plane, 4 views {width}×{height}, {args.spp} spp, max_depth 3, "
            f"{args.variant}, {args.repeats} repeat(s), {os.cpu_count()} CPUs, load {os.getloadavg()[0]:.2f}")
        t_start = time.perf_counter()
        cmp = compare(args, tmp, scene_file, args.variant)
        ratio, rss_ratio = cmp["pipe_wall"] / cmp["bare_wall"], cmp["pipe_rss"] / cmp["bare_rss"]
        say()
        say(f"1. plasterbench render --quiet --no-report against the bare script (medians of {args.repeats}; "
            f"images equal: largest |Δ| {cmp['image_diff']:.3g})")
        say(f"   wall  {cmp['pipe_wall']:7.2f} s / {cmp['bare_wall']:7.2f} s = {ratio:.3f}   "
            f"(goal ≤ {TIME_GOAL:.2f}: {pass_miss(ratio <= TIME_GOAL)})")
        say(f"   CPU   {cmp['pipe_cpu']:7.2f} s / {cmp['bare_cpu']:7.2f} s = {cmp['pipe_cpu'] / cmp['bare_cpu']:.3f}   "
            "(user + system: what the wall ratio is on a machine shared with other work)")
        say(f"   peak RSS {cmp['pipe_rss']:5.0f} MiB / {cmp['bare_rss']:5.0f} MiB = {rss_ratio:.3f}   "
            f"(goal ≤ {RSS_GOAL:.1f}: {pass_miss(rss_ratio <= RSS_GOAL)})")
        if not args.no_breakdown:
            breakdown(args, tmp, scene_file, args.variant, cmp)
        rss = rss_run(args, tmp, args.variant) if args.rss_images > 0 else None
        say()
        say(f"== summary ({time.perf_counter() - t_start:.0f} s) ==")
        cpu = cmp["pipe_cpu"] / cmp["bare_cpu"]
        say(f"time    {ratio:.3f} × the bare script's wall time, CPU {cpu:.3f} × "
            f"(goal ≤ {TIME_GOAL:.2f}: {pass_miss(ratio <= TIME_GOAL)})")
        say(f"memory  {rss_ratio:.3f} × the bare script's peak RSS, {cmp['pipe_rss']:.0f} vs {cmp['bare_rss']:.0f} MiB "
            f"(goal ≤ {RSS_GOAL:.1f}: {pass_miss(rss_ratio <= RSS_GOAL)})")
        if rss is not None:
            say(f"long run  {rss['n']} images: RSS first {rss['first']:.0f} MiB, last {rss['last']:.0f} MiB "
                f"(×{rss['last'] / rss['first']:.3f}), peak {rss['peak']:.0f} MiB")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Render benchmark: what the pipeline costs on top of Mitsuba, what ground truth costs, which sampler.

Run by hand, never in CI. A run renders the whole scene twice a repeat (scenes/benchmark.yaml:
382 jobs, about 40 minutes at 1360×904 and 64 spp on 2 cores); ``--blocks`` times a subset:

    .venv/bin/python bench/bench_render.py --blocks reference --no-sampler   # one station, packed graycode
    .venv/bin/python bench/bench_render.py            # 1360×904, 64 spp, all of scenes/benchmark.yaml
    .venv/bin/python bench/bench_render.py --quick    # resolution scale 0.25, 16 spp

Machines are noisy, so every headline is a RATIO of two timings taken side by side in this run.

1. Overhead. The wall time of the whole ``plasterbench render SCENE --out TMP --force --spp N
   [--resolution-scale S] --quiet`` subprocess, divided by the bare ``mi.render`` time of the same
   shots: a fresh subprocess (this file with ``--bare-child``) builds the same Mitsuba scene and
   sensors the way the pipeline does and times only the ``mi.render`` calls (with the conversion to
   numpy, so the work is really done). Also printed: the ratio to that subprocess's whole wall time
   (start-up, imports, scene building and renders). After its timed part, the bare subprocess also
   times the pipeline's other work (ground truth of every camera with its shadow rays, EXR/PNG
   writing, sha256) so the difference can be broken down; whatever is left is "residual". The two
   subprocesses alternate ``--repeats`` times (which one goes first alternates too); medians are
   reported. Goal: ≤ 1.10.
   ``--pipeline-log`` runs plasterbench without ``--quiet`` and adds its own per-job times.
   The first run on a machine also pays drjit's kernel compilation (cached in ~/.drjit afterwards).
2. Ground-truth share. ``generator.truth.cast.cast_truth`` of one camera, warm (a second call), divided
   by one N-spp render of that camera, both in the bare subprocess. Goal: < 10 %.
3. Sampler at equal time. One camera at half the resolution, ``ldsampler`` and ``independent`` at
   several spp, each warmed up once and timed on SAMPLER_RUNS seeds (median time). Noise is the
   relative RMS difference of the luminance from a reference (REFERENCE_SPP ``independent`` spp in two
   halves, whose own noise, estimated from the halves, is subtracted) on lit object pixels (truth
   mask and at least LIT_FRACTION of the 99th percentile). Least-squares lines in log-log give how
   many spp and seconds ``independent`` needs to match ldsampler's noise at 16 spp.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_SCENE = ROOT / "scenes" / "benchmark.yaml"

OVERHEAD_GOAL = 1.10
TRUTH_SHARE_GOAL = 0.10
SAMPLER_SPP = (4, 8, 16, 32, 64, 128)
SAMPLER_SCALE = 0.5  # the sampler study's resolution, relative to --resolution-scale
SAMPLER_RUNS = 3  # timed renders (seeds) per sampler and spp, after one warm-up
HEADLINE_SPP = 16  # the ldsampler spp the equal-time comparison is made at
REFERENCE_SPP = 1024
LIT_FRACTION = 0.1


def say(line: str = "") -> None:
    sys.stdout.write(line + "\n")
    sys.stdout.flush()


def pass_miss(ok: bool) -> str:
    return "PASS" if ok else "MISS"


def overrides_for(resolution_scale: float, spp: int | None):
    from generator.pipeline import Overrides

    return Overrides(spp=spp, resolution_scale=None if resolution_scale == 1.0 else resolution_scale)


def load_model(scene_file: Path, resolution_scale: float, spp: int | None):
    """(scene, geometry, cameras, shots) exactly as ``pipeline.render_dataset`` prepares them."""
    from generator.scene import config as cfg
    from generator.cameras.acquisition import expand
    from generator.scene.geometry import scene_geometry
    from generator.pipeline.overrides import apply_overrides

    from generator.pipeline.pattern_cache import PatternCache

    scene = apply_overrides(cfg.load_scene(scene_file), overrides_for(resolution_scale, spp))
    geometry = scene_geometry(scene, scene_file)
    patterns = PatternCache(scene, scene_file)
    cameras, projectors, shots = expand(scene, patterns.frames)
    _MODEL.update(patterns=patterns, projectors=projectors)
    return scene, geometry, cameras, shots


_MODEL: dict = {}


def scene_for(mi, dr, scene, geometry, shot, cache: dict):
    """The Mitsuba scene of a shot's condition with its projector frame set, as the pipeline builds it."""
    from generator.render.scene import build_scene, set_projector_texture
    from generator.cameras.projector import projector_texture

    texture = None
    if shot.projector is not None:
        p = next(p for p in scene.projectors if p.id == shot.projector)
        texture = projector_texture(_MODEL["patterns"].image(shot), p.fill_factor)
    if shot.condition not in cache:
        proj = (shot.projector, _MODEL["projectors"][shot.projector], texture) if texture is not None else None
        cache[shot.condition] = build_scene(mi, dr, scene, geometry, lights=list(shot.lights), projector=proj)
    elif texture is not None:
        set_projector_texture(mi, cache[shot.condition], shot.projector, texture)
    return cache[shot.condition]


# ---------------------------------------------------------------------------------------------
# The bare subprocess (``--bare-child``): bare mi.render, then the pipeline's other work.
# ---------------------------------------------------------------------------------------------


def bare_child(args) -> int:
    t_begin = time.time()  # after interpreter start-up and this file's imports (numpy)
    scene, geometry, cameras, shots = load_model(Path(args.scene), args.resolution_scale, args.spp)
    t_model = time.time()
    from generator.render import backend

    mi, dr, variant = backend.mitsuba("auto")
    t_import = time.time()
    from generator.render.scene import build_scene, load_sensor

    # As the pipeline does: one Mitsuba scene per lighting condition, one sensor per shot.
    mi_scenes: dict = {}
    for shot in shots:
        scene_for(mi, dr, scene, geometry, shot, mi_scenes)
    sensors = [load_sensor(mi, dr, cameras[s.camera], scene.render.spp, scene.render.sampler) for s in shots]
    t_build = time.time()

    renders: list[float] = []
    images: list[np.ndarray] = []
    for shot, sensor in zip(shots, sensors):
        mi_scene = scene_for(mi, dr, scene, geometry, shot, mi_scenes)  # sets the frame; not timed
        t0 = time.perf_counter()
        image = mi.render(mi_scene, sensor=sensor, spp=scene.render.spp,
                          seed=shot.seed(scene.render.seed))
        rgb = np.array(image, dtype=np.float32)[..., :3]
        renders.append(time.perf_counter() - t0)
        images.append(rgb)
    t_rendered = time.time()

    # Not part of the bare time: the pipeline's other work, for the breakdown and the truth share.
    from generator.scene import config as cfg
    from generator import io
    from generator.truth import cast as gt
    from generator.truth.layers import TRUTH_LAYERS
    from generator.scene.sensor import IDEAL_SENSOR
    from generator.sensor.model import deliver

    out = Path(args.bare_child_dir)
    written: list[Path] = []
    t0 = time.perf_counter()
    truth_scene = build_scene(mi, dr, scene, geometry, lights=[])  # the pipeline casts truth without lights
    truth_build = time.perf_counter() - t0
    point_lights = [np.array(light.position) for light in scene.lights if isinstance(light, cfg.PointLight)]
    truth_cold, truth_warm, shadows, truth_write = {}, {}, 0.0, 0.0
    for cam in cameras.values():
        t0 = time.perf_counter()
        maps = gt.cast_truth(mi, dr, truth_scene, cam, len(scene.objects))
        truth_cold[cam.id] = time.perf_counter() - t0
        t0 = time.perf_counter()
        if hasattr(gt, "visibility"):  # shadow masks, one per point light (newer pipelines)
            for k, position in enumerate(point_lights):
                lit = gt.visibility(mi, dr, truth_scene, maps["position"], maps["normal_world"], position)
                path = out / f"truth_{cam.id}_shadow{k}.png"
                io.write_png(path, np.where(lit, 255, 0).astype(np.uint8))
                written.append(path)
        shadows += time.perf_counter() - t0
        t0 = time.perf_counter()
        for name, (fname, writer) in TRUTH_LAYERS.items():
            path = out / f"truth_{cam.id}_{fname}"
            writer(path, maps[name])
            written.append(path)
        truth_write += time.perf_counter() - t0
    for cam in cameras.values():
        t0 = time.perf_counter()
        gt.cast_truth(mi, dr, truth_scene, cam, len(scene.objects))
        truth_warm[cam.id] = time.perf_counter() - t0
    t0 = time.perf_counter()
    for shot, rgb in zip(shots, images):
        io.write_exr_rgb(out / f"{shot.id}.exr", rgb)
        io.write_png(out / f"{shot.id}.png", deliver(rgb, IDEAL_SENSOR, seed=0).image)
        written += [out / f"{shot.id}.exr", out / f"{shot.id}.png"]
    image_write = time.perf_counter() - t0
    t0 = time.perf_counter()
    for path in written:
        io.sha256_file(path)
    hashing = time.perf_counter() - t0

    result = {
        "variant": variant,
        "size": [[c.width, c.height] for c in cameras.values()][0],
        "spp": scene.render.spp,
        "sampler": scene.render.sampler,
        "shot_cameras": [s.camera for s in shots],
        "t_begin": t_begin, "t_model": t_model, "t_import": t_import, "t_build": t_build,
        "t_rendered": t_rendered,
        "renders": renders,
        "truth_build": truth_build, "truth_cold": truth_cold, "truth_warm": truth_warm, "shadows": shadows,
        "truth_write": truth_write,
        "image_write": image_write, "hashing": hashing,
        "t_done": time.time(),
    }
    Path(args.bare_child_out).write_text(json.dumps(result))
    return 0


# ---------------------------------------------------------------------------------------------
# 1 + 2: overhead and ground-truth share (subprocesses)
# ---------------------------------------------------------------------------------------------

_LOG_TRUTH = re.compile(r"^truth \S+: .* in ([\d.]+) s$")
_LOG_SHOT = re.compile(r"^shot \S+: .* in ([\d.]+) s$")
_LOG_TOTAL = re.compile(r"^dataset .*: \d+ jobs in ([\d.]+) s")


def plasterbench_command(args, out: Path) -> list[str]:
    script = Path(sys.executable).with_name("plasterbench")
    cmd = [str(script)] if script.exists() else [sys.executable, "-m", "generator"]
    cmd += ["render", str(args.scene), "--out", str(out), "--force", "--spp", str(args.spp)]
    if args.resolution_scale != 1.0:
        cmd += ["--resolution-scale", str(args.resolution_scale)]
    if not args.pipeline_log:
        cmd.append("--quiet")
    return cmd


def run_checked(cmd: list[str]) -> tuple[float, float, str]:
    """Run ``cmd``; return (launch time.time(), wall seconds, stderr). Exit on failure."""
    t_launch = time.time()
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        sys.stderr.write(f"command failed ({proc.returncode}): {' '.join(cmd)}\n{proc.stdout}{proc.stderr}")
        raise SystemExit(1)
    return t_launch, wall, proc.stderr


def run_pipeline(args, tmp: Path, repeat: int) -> dict:
    _, wall, stderr = run_checked(plasterbench_command(args, tmp / f"dataset{repeat}"))
    result = {"wall": wall}
    if args.pipeline_log:
        lines = stderr.splitlines()
        result["log_truth"] = sum(float(m.group(1)) for m in map(_LOG_TRUTH.match, lines) if m)
        result["log_shots"] = sum(float(m.group(1)) for m in map(_LOG_SHOT.match, lines) if m)
        totals = [float(m.group(1)) for m in map(_LOG_TOTAL.match, lines) if m]
        result["log_total"] = totals[-1] if totals else float("nan")
    return result


def run_bare(args, tmp: Path, repeat: int) -> dict:
    work = tmp / f"bare{repeat}"
    work.mkdir()
    out = work / "result.json"
    cmd = [sys.executable, str(Path(__file__).resolve()), "--bare-child", "--bare-child-dir", str(work),
           "--bare-child-out", str(out), "--scene", str(args.scene), "--spp", str(args.spp),
           "--resolution-scale", str(args.resolution_scale)]
    t_launch, wall, _ = run_checked(cmd)
    r = json.loads(out.read_text())
    r["render"] = sum(r["renders"])
    r["wall_bare"] = r["t_rendered"] - t_launch  # start-up + imports + build + renders
    r["startup_python"] = r["t_begin"] - t_launch
    r["startup_model"] = r["t_model"] - r["t_begin"]
    r["startup_mitsuba"] = r["t_import"] - r["t_model"]
    r["startup_build"] = r["t_build"] - r["t_import"]
    r["truth_cold_sum"] = r["truth_build"] + sum(r["truth_cold"].values()) + r["shadows"]
    r["exit"] = (t_launch + wall) - r["t_done"]
    return r


def overhead_and_truth(args) -> dict:
    pipe_runs, bare_runs = [], []
    with tempfile.TemporaryDirectory(prefix="plasterbench-bench-") as tmp_name:
        tmp = Path(tmp_name)
        for i in range(args.repeats):
            order = ("pipeline", "bare") if i % 2 == 0 else ("bare", "pipeline")
            for which in order:
                if which == "pipeline":
                    pipe_runs.append(run_pipeline(args, tmp, i))
                    say(f"  repeat {i + 1}/{args.repeats}: plasterbench render   {pipe_runs[-1]['wall']:7.2f} s wall")
                else:
                    bare_runs.append(run_bare(args, tmp, i))
                    b = bare_runs[-1]
                    say(f"  repeat {i + 1}/{args.repeats}: bare subprocess       {b['wall_bare']:7.2f} s wall to last "
                        f"render, mi.render {b['render']:.2f} s ({', '.join(f'{t:.2f}' for t in b['renders'])})")

    def med(runs, key):
        return statistics.median(r[key] for r in runs)

    pipe, bare = med(pipe_runs, "wall"), med(bare_runs, "render")
    ratio_render = statistics.median(p["wall"] / b["render"] for p, b in zip(pipe_runs, bare_runs))
    ratio_wall = statistics.median(p["wall"] / b["wall_bare"] for p, b in zip(pipe_runs, bare_runs))
    b0 = bare_runs[0]
    say()
    say(f"1. overhead  ({b0['size'][0]}×{b0['size'][1]}, {b0['spp']} spp {b0['sampler']}, "
        f"{len(b0['renders'])} shots, variant {b0['variant']}; medians of {args.repeats})")
    parts = [
        ("bare mi.render, all shots", med(bare_runs, "render")),
        ("+ python start-up and numpy import", med(bare_runs, "startup_python")),
        ("+ scene load, geometry, expand", med(bare_runs, "startup_model")),
        ("+ Mitsuba import and variant", med(bare_runs, "startup_mitsuba")),
        ("+ build_scene and sensors", med(bare_runs, "startup_build")),
        ("= bare subprocess to its last render", med(bare_runs, "wall_bare")),
        ("+ ground truth, all cameras (cold, + shadows)", med(bare_runs, "truth_cold_sum")),
        ("+ write truth layers (EXR, PNG)", med(bare_runs, "truth_write")),
        ("+ write images (EXR, sRGB 16-bit PNG)", med(bare_runs, "image_write")),
        ("+ sha256 of the files written", med(bare_runs, "hashing")),
        ("+ process exit", med(bare_runs, "exit")),
    ]
    accounted = sum(med(bare_runs, k) for k in ("wall_bare", "truth_cold_sum", "truth_write", "image_write",
                                                 "hashing", "exit"))
    parts.append(("+ residual (manifest, slower renders, noise)", pipe - accounted))
    parts.append(("= plasterbench render subprocess", pipe))
    for label, seconds in parts:
        say(f"   {label:<46} {seconds:8.2f} s  {seconds / bare:6.3f} × bare render")
    if args.pipeline_log:
        say("   the pipeline's own log lines (medians):")
        say(f"     truth jobs {med(pipe_runs, 'log_truth'):.2f} s, shot jobs {med(pipe_runs, 'log_shots'):.2f} s "
            f"(render + sensor + write + record; {med(pipe_runs, 'log_shots') / bare:.3f} × bare render), "
            f"render_dataset {med(pipe_runs, 'log_total'):.2f} s, "
            f"outside it {pipe - med(pipe_runs, 'log_total'):.2f} s")
    say(f"   ratio plasterbench / bare mi.render   {ratio_render:.3f}   (goal ≤ {OVERHEAD_GOAL:.2f}: "
        f"{pass_miss(ratio_render <= OVERHEAD_GOAL)})")
    say(f"   ratio plasterbench / bare subprocess  {ratio_wall:.3f}")

    # 2: truth share, per camera, from the bare subprocesses (same process as the renders).
    say()
    say(f"2. ground truth share  (cast_truth warm ÷ one {b0['spp']}-spp render of the same camera; "
        f"medians of {args.repeats})")
    shares = []
    for j, cam_id in enumerate(b0["shot_cameras"]):
        warm = statistics.median(r["truth_warm"][cam_id] for r in bare_runs)
        cold = statistics.median(r["truth_cold"][cam_id] for r in bare_runs)
        render = statistics.median(r["renders"][j] for r in bare_runs)
        share = statistics.median(r["truth_warm"][cam_id] / r["renders"][j] for r in bare_runs)
        shares.append(share)
        say(f"   {cam_id:<16} truth warm {warm:6.3f} s  cold {cold:6.3f} s  render {render:7.2f} s  "
            f"share {100 * share:5.2f} % (cold {100 * cold / render:5.2f} %)")
    share = statistics.median(shares)
    say(f"   median share {100 * share:.2f} %   (goal < {100 * TRUTH_SHARE_GOAL:.0f} %: "
        f"{pass_miss(share < TRUTH_SHARE_GOAL)})")
    return {"ratio_render": ratio_render, "ratio_wall": ratio_wall, "truth_share": share, "pipe": pipe,
            "bare": bare}


# ---------------------------------------------------------------------------------------------
# 3: sampler at equal time (in this process)
# ---------------------------------------------------------------------------------------------


def loglog_fit(x, y) -> tuple[float, float]:
    """(a, b) of the least-squares line log y = a + b log x."""
    b, a = np.polyfit(np.log(x), np.log(y), 1)
    return float(a), float(b)


def sampler_study(args) -> dict:
    from generator.render import backend
    from generator.render.scene import load_sensor
    from generator.render.image import render_image
    from generator.truth.cast import cast_truth

    scale = SAMPLER_SCALE * args.resolution_scale
    scene, geometry, cameras, shots = load_model(Path(args.scene), scale, None)
    mi, dr, _ = backend.mitsuba("auto")
    shot = shots[len(shots) // 2]
    mi_scene = scene_for(mi, dr, scene, geometry, shot, {})
    cam = cameras[shot.camera]

    def sensor(spp: int, sampler: str):
        """A sensor and the sample count Mitsuba really uses (ldsampler rounds; its warning is muted)."""
        level = mi.log_level()
        mi.set_log_level(mi.LogLevel.Error)
        try:
            s = load_sensor(mi, dr, cam, spp, sampler)
        finally:
            mi.set_log_level(level)
        return s, int(s.sampler().sample_count())

    def luminance(rgb: np.ndarray) -> np.ndarray:
        return rgb.astype(np.float64).mean(axis=-1)

    half = REFERENCE_SPP // 2
    ref_sensor, _ = sensor(half, "independent")
    t0 = time.perf_counter()
    ref_a = luminance(render_image(mi, mi_scene, ref_sensor, half, 1_000_001))
    ref_b = luminance(render_image(mi, mi_scene, ref_sensor, half, 1_000_002))
    t_ref = time.perf_counter() - t0
    ref = 0.5 * (ref_a + ref_b)
    mask = cast_truth(mi, dr, mi_scene, cam, len(scene.objects))["mask"] > 0
    lit = mask & (ref >= LIT_FRACTION * np.percentile(ref[mask], 99))
    ref_var = float(np.mean(((ref_a - ref_b)[lit] / (2 * ref[lit])) ** 2))  # var of the mean of 2 halves

    def excess_mse(rgb: np.ndarray) -> float:
        """Relative MSE of the luminance on lit pixels, less the reference's own."""
        mse = float(np.mean(((luminance(rgb)[lit] - ref[lit]) / ref[lit]) ** 2))
        return mse - ref_var

    say()
    say(f"3. sampler at equal time  (camera {cam.id}, {cam.width}×{cam.height}, max_depth {scene.render.max_depth}; "
        f"reference {REFERENCE_SPP} spp independent in {t_ref:.1f} s, its noise {100 * math.sqrt(ref_var):.3f} % "
        f"subtracted; {lit.sum()} lit pixels = {100 * lit.mean():.0f} %)")
    say(f"   {'sampler':<12} {'spp':>5} {'time s':>8} {'noise %':>8} {'noise·√t':>9}")
    rows: dict[str, list[tuple[int, float, float]]] = {"ldsampler": [], "independent": []}
    rounded: list[str] = []
    for spp in SAMPLER_SPP:
        for sampler in rows:
            s, eff = sensor(spp, sampler)
            if eff != spp:
                rounded.append(f"{spp}→{eff}")
            if eff > max(SAMPLER_SPP) or any(r[0] == eff for r in rows[sampler]):
                continue
            render_image(mi, mi_scene, s, eff, 999)  # warm-up: kernel compilation, first touch
            times, mses = [], []
            for seed in range(SAMPLER_RUNS):
                t0 = time.perf_counter()
                rgb = render_image(mi, mi_scene, s, eff, seed)
                times.append(time.perf_counter() - t0)
                mses.append(excess_mse(rgb))
            t, n = statistics.median(times), math.sqrt(max(float(np.mean(mses)), 1e-30))
            rows[sampler].append((eff, t, n))
    for sampler, entries in rows.items():
        for eff, t, n in entries:
            say(f"   {sampler:<12} {eff:>5} {t:8.3f} {100 * n:8.3f} {100 * n * math.sqrt(t):9.4f}")
    if rounded:
        say(f"   note: Mitsuba's ldsampler rounds the spp up to a power of 4 ({', '.join(rounded)}): "
            "duplicates not repeated")

    ld = {r[0]: r for r in rows["ldsampler"]}
    _, t_ld, n_ld = ld[HEADLINE_SPP]
    spp_i, t_i, n_i = (np.array(c, dtype=float) for c in zip(*rows["independent"]))
    a_n, b_n = loglog_fit(spp_i, n_i)  # noise = e^a · spp^b, b ≈ -0.5
    a_t, b_t = loglog_fit(spp_i, t_i)  # time  = e^a · spp^b
    a_tn, b_tn = loglog_fit(t_i, n_i)  # noise as a function of time
    spp_needed = math.exp((math.log(n_ld) - a_n) / b_n)
    t_needed = math.exp(a_t + b_t * math.log(spp_needed))
    n_equal_time = math.exp(a_tn + b_tn * math.log(t_ld))
    a_l, b_l = loglog_fit(*zip(*[(r[0], r[2]) for r in rows["ldsampler"]]))
    say(f"   log-log slopes of noise vs spp: independent {b_n:.3f}, ldsampler {b_l:.3f} (Monte Carlo: -0.5)")
    say(f"   ldsampler {HEADLINE_SPP} spp: noise {100 * n_ld:.3f} % in {t_ld:.3f} s; independent reaches it at "
        f"{spp_needed:.1f} spp in {t_needed:.3f} s ({t_needed / t_ld:.2f} × the time); at {t_ld:.3f} s its noise "
        f"is {100 * n_equal_time:.3f} % ({n_equal_time / n_ld:.2f} × ldsampler's)")
    return {"n_ld": n_ld, "t_ld": t_ld, "spp_needed": spp_needed, "t_needed": t_needed,
            "noise_ratio": n_equal_time / n_ld}


# ---------------------------------------------------------------------------------------------


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scene", type=Path, default=DEFAULT_SCENE, help="scene YAML (default: scenes/benchmark.yaml)")
    p.add_argument("--resolution-scale", type=float, default=1.0, help="camera scale (default 1.0: 1360×904)")
    p.add_argument("--spp", type=int, default=64, help="samples per pixel of the timed renders (default 64)")
    p.add_argument("--repeats", type=int, default=1, help="alternating pipeline/bare pairs (default 1)")
    p.add_argument("--quick", action="store_true", help="smoke test: --resolution-scale 0.25 --spp 16")
    p.add_argument("--pipeline-log", action="store_true",
                   help="run plasterbench without --quiet and add its own per-job times to the breakdown")
    p.add_argument("--blocks", help="comma-separated acquisition block ids: time a copy of the scene with only "
                   "those (e.g. reference: scenes/benchmark.yaml's station with its packed graycode sequence)")
    p.add_argument("--no-sampler", action="store_true", help="skip item 3, the sampler study")
    p.add_argument("--bare-child", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--bare-child-dir", help=argparse.SUPPRESS)
    p.add_argument("--bare-child-out", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.quick:
        args.resolution_scale, args.spp = 0.25, 16
    args.scene = args.scene.resolve()
    if args.repeats < 1:
        p.error("--repeats must be at least 1")
    if args.blocks and not args.bare_child:
        args.scene = scene_subset(p, args.scene, [b.strip() for b in args.blocks.split(",") if b.strip()])
    return args


def scene_subset(p: argparse.ArgumentParser, scene: Path, blocks: list[str]) -> Path:
    """A copy of ``scene`` with only the acquisition blocks ``blocks``, written next to it (so its
    relative files still resolve) as ``.bench-<name>-<pid>.yaml``, removed when the bench exits."""
    import atexit

    import yaml

    data = yaml.safe_load(scene.read_text())
    known = [b.get("id") for b in data.get("acquisition", [])]
    missing = [b for b in blocks if b not in known]
    if missing:
        p.error(f"--blocks: {scene.name} has no block {', '.join(missing)}; its blocks: {', '.join(map(str, known))}")
    data["acquisition"] = [b for b in data["acquisition"] if b.get("id") in blocks]
    data.pop("variants", None)
    out = scene.with_name(f".bench-{scene.stem}-{os.getpid()}.yaml")
    out.write_text(yaml.safe_dump(data, sort_keys=False))
    atexit.register(lambda: out.unlink(missing_ok=True))
    return out


def main(argv=None) -> int:
    args = parse_args(argv)
    if args.bare_child:
        return bare_child(args)
    say(f"bench_render: {args.scene.relative_to(ROOT) if args.scene.is_relative_to(ROOT) else args.scene}, "
        f"resolution scale {args.resolution_scale}, {args.spp} spp, {args.repeats} repeat(s), "
        f"{os.cpu_count()} CPUs, load {os.getloadavg()[0]:.2f}")
    t0 = time.perf_counter()
    if args.blocks:
        say(f"  blocks {args.blocks} only (a copy of the scene: {args.scene.name})")
    head = overhead_and_truth(args)
    samp = None if args.no_sampler else sampler_study(args)
    say()
    say(f"== summary ({time.perf_counter() - t0:.0f} s) ==")
    say(f"overhead  plasterbench render / bare mi.render  {head['ratio_render']:.3f}  "
        f"({head['pipe']:.1f} s / {head['bare']:.1f} s; goal ≤ {OVERHEAD_GOAL:.2f}: "
        f"{pass_miss(head['ratio_render'] <= OVERHEAD_GOAL)}); / bare subprocess {head['ratio_wall']:.3f}")
    say(f"truth     cast_truth (warm) / one render        {100 * head['truth_share']:.2f} %  "
        f"(goal < {100 * TRUTH_SHARE_GOAL:.0f} %: {pass_miss(head['truth_share'] < TRUTH_SHARE_GOAL)})")
    if samp is None:
        return 0
    say(f"sampler   ldsampler {HEADLINE_SPP} spp noise {100 * samp['n_ld']:.3f} % in {samp['t_ld']:.2f} s; "
        f"independent needs {samp['spp_needed']:.0f} spp / {samp['t_needed']:.2f} s "
        f"({samp['t_needed'] / samp['t_ld']:.2f} × the time); equal-time noise ratio independent/ldsampler "
        f"{samp['noise_ratio']:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

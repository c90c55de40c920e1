"""The one orchestrator: load → expand → build → truth → render → write. The CLI only calls it.

Every file is written atomically; the manifest is rewritten (atomically) at most once a second, with
the jobs done so far and their input hashes, so an interrupted run resumes where it stopped:
a job whose hash matches and whose files exist with their recorded sha256 is skipped.
"""

from __future__ import annotations

import hashlib
import json
import zlib
import os
import logging
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from generator import __version__
from generator.render import backend
from generator import io
from generator.scene import config as cfg
from generator.cameras.acquisition import Frame, Shot, block_cameras, expand, render_units, unit_seeds
from generator.cameras.camera import PinholeCamera
from generator.errors import UserError
from generator.scene.geometry import scene_geometry
from generator.scene.schema import parse_dataclass, to_plain

log = logging.getLogger(__name__)

DEFAULT_SCENE = Path(__file__).resolve().parent.parent.parent / "scenes" / "benchmark.yaml"
MANIFEST = "manifest.json"
MANIFEST_INTERVAL = 1.0  # seconds between manifest rewrites during a run

def _write_depth(p, a):
    io.write_exr(p, {"Z": a})


def _write_range(p, a):
    io.write_exr(p, {"range": a})


# Ground-truth layers: name → (file name, writer). Adding a layer is one entry.
TRUTH_LAYERS = {
    "depth": ("depth.exr", _write_depth),
    "range": ("range.exr", _write_range),
    "normal_camera": ("normal_camera.exr", io.write_exr_xyz),
    "normal_world": ("normal_world.exr", io.write_exr_xyz),
    "position": ("position.exr", io.write_exr_xyz),
    "mask": ("mask.png", io.write_png),
    "objects": ("objects.png", io.write_png),
}


@dataclass(frozen=True)
class Overrides:
    """Command-line changes to a scene's render settings (None: keep the scene's)."""

    spp: int | None = None
    resolution_scale: float | None = None
    seed: int | None = None


def apply_overrides(scene: cfg.Scene, overrides: Overrides) -> cfg.Scene:
    """A new scene with the overrides applied and validated like scene values."""
    render = cfg.scene_to_data(scene)["render"]
    for key in ("spp", "seed"):
        value = getattr(overrides, key)
        if value is not None:
            render[key] = value
    try:
        settings = parse_dataclass(cfg.RenderSettings, render, "render")
    except UserError as exc:
        raise UserError(exc.message, path=f"--{exc.path.split('.')[-1]}") from None
    scene = replace(scene, render=settings)
    s = overrides.resolution_scale
    if s is not None:
        if not 0 < s <= 8:
            raise UserError(f"must be within (0, 8], got {s}", path="--resolution-scale")
        def scaled(intrinsics: cfg.Intrinsics) -> cfg.Intrinsics:
            e = intrinsics.explicit()
            cam = PinholeCamera("scaled", e.width, e.height, e.matrix, np.eye(3), np.zeros(3)).scaled(s)
            K = cam.K
            return cfg.Intrinsics(width=cam.width, height=cam.height, fx=float(K[0, 0]), fy=float(K[1, 1]),
                                  cx=float(K[0, 2]), cy=float(K[1, 2]), skew=float(K[0, 1]))

        scene = replace(scene, cameras=tuple(replace(c, intrinsics=scaled(c.intrinsics)) for c in scene.cameras),
                        acquisition=tuple(replace(b, intrinsics=scaled(b.intrinsics)) if b.intrinsics is not None
                                          else _scaled_resolution(b, s) for b in scene.acquisition))
    return scene


def _scaled_resolution(block, s: float):
    """A block that derives K from a sensor (resolution, pitch): its stations stay as planned
    for the full sensor; only the images are resampled."""
    return replace(block, preview_scale=block.preview_scale * s)


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


class _Dataset:
    """The output folder while it is being written: files with hashes, jobs done, manifest."""

    def __init__(self, root: Path, scene: cfg.Scene, scene_sha: str, variant: str, versions: dict, force: bool,
                 inputs_sha: dict[str, str]):
        self.root = root
        self.scene = scene
        self.scene_sha = scene_sha
        self.inputs_sha = inputs_sha  # job scope → sha256 of the inputs that scope depends on
        self.variant = variant
        self.versions = versions
        self.files: dict[str, str] = {}
        self.camera_blocks: dict[str, str] = {}
        self._last_manifest = float("-inf")
        self.job_inputs: dict[str, str] = {}
        self.pairs: dict[str, dict] = {}
        self.jobs: dict[str, dict] = {}
        self.shots: list[dict] = []
        self.truth: dict[str, dict[str, str]] = {}
        self.exposure: dict[str, float] = {}
        previous = root / MANIFEST
        if previous.exists():
            try:
                old = io.read_json(previous)
            except (OSError, ValueError):
                old = None
            old_name = (old or {}).get("scene", {}).get("name")
            if old is not None and old_name != scene.name and not force:
                raise UserError(f"holds a dataset of scene {old_name!r}, not {scene.name!r}; "
                                "choose another --out or pass --force to overwrite", path=str(root))
            if old is not None and not force:
                self.jobs = old.get("jobs", {})
                self.files = old.get("files", {})
                self.exposure = old.get("exposure", {})

    def job_hash(self, job_id: str) -> str:
        """sha256 of the job's own inputs (make_plan), the variant and the generator version."""
        inputs = self.job_inputs.get(job_id) or self.inputs_sha[job_id.split("/", 1)[0]]
        key = {"job": job_id, "inputs": inputs, "variant": self.variant, "generator": __version__}
        return _sha256(json.dumps(key, sort_keys=True).encode())

    def done(self, job_id: str) -> bool:
        """True if the job ran with the same inputs and its files are intact."""
        job = self.jobs.get(job_id)
        if not job or job.get("hash") != self.job_hash(job_id):
            return False
        for rel in job["files"]:
            path = self.root / rel
            if not path.exists() or self.files.get(rel) != io.sha256_file(path):
                return False
        return True

    def record(self, job_id: str, rels: list[str], hashes: dict[str, str] | None = None, **extra) -> None:
        for rel in rels:
            self.files[rel] = hashes[rel] if hashes else io.sha256_file(self.root / rel)
        self.jobs[job_id] = {"hash": self.job_hash(job_id), "inputs": self.job_inputs.get(job_id, ""),
                             "files": sorted(rels), **extra}
        # The manifest is rewritten (atomically) at most every MANIFEST_INTERVAL seconds, and at
        # the end, on Ctrl-C and on errors: a crash loses at most that much bookkeeping — those
        # jobs are redone on resume, to the same bytes — and a many-job run is not dominated by
        # JSON (measured: 20 % of a 40-view preview when written after every job).
        now = time.perf_counter()
        if now - self._last_manifest >= MANIFEST_INTERVAL:
            self.write_manifest(complete=False)
            self._last_manifest = now

    def keep_only(self, job_ids: set[str], static: set[str]) -> None:
        """Forget jobs (and their files) that the current plan no longer has."""
        self.jobs = {k: v for k, v in self.jobs.items() if k in job_ids}
        wanted = set(static) | {rel for job in self.jobs.values() for rel in job["files"]}
        self.files = {k: v for k, v in self.files.items() if k in wanted}

    def write_manifest(self, complete: bool) -> dict:
        manifest = {
            "schema": 1,
            "complete": complete,
            "generator": {"version": __version__, **self.versions, "variant": self.variant},
            "scene": {"name": self.scene.name, "sha256": self.scene_sha, "file": "scene.resolved.yaml"},
            "objects": [o.id for o in self.scene.objects],
            "cameras": {cid: {"file": f"cameras/{cid}.json", "block": block} for cid, block in self.camera_blocks.items()},
            "lights": {light.id: cfg.scene_to_data(light) for light in self.scene.lights},
            "projectors": {p.id: {"file": f"projectors/{p.id}.json"} for p in self.scene.projectors},
            "shots": self.shots,
            "pairs": self.pairs,
            "truth": self.truth,
            "exposure": self.exposure,
            "jobs": self.jobs,
            "files": dict(sorted(self.files.items())),
        }
        io.write_json(self.root / MANIFEST, manifest)
        return manifest


def _truth_outputs(mi, dr, mi_scene, cam, n_objects, projectors, point_lights, layers) -> list[tuple]:
    """Ray-cast the truth of one camera: [(relative path, writer, array)] (Mitsuba, main thread)."""
    from generator.cameras.projector import projector_pixels
    from generator.truth.cast import cast_truth, visibility

    from generator.truth.masks import discontinuity_mask

    maps = cast_truth(mi, dr, mi_scene, cam, n_objects)
    out = [(layers[name], writer, maps[name]) for name, (_, writer) in TRUTH_LAYERS.items()]
    out.append((layers["discontinuity"], io.write_png,
                np.where(discontinuity_mask(maps["depth"]), 255, 0).astype(np.uint8)))
    if cam.lens is not None:  # circle of confusion: diameter and signed (+ behind the sharp plane)
        signed = cam.lens.coc_px(maps["depth"], cam.K[0, 0]).astype(np.float32)
        signed[~np.isfinite(maps["depth"])] = np.nan
        out.append((layers["coc"], io.write_exr, {"coc": np.abs(signed), "coc_signed": signed}))
    lit_all = maps["mask"] > 0
    for pid, proj in projectors.items():
        uv = projector_pixels(proj, maps["position"])
        seen = visibility(mi, dr, mi_scene, maps["position"], maps["normal_world"], proj.C)
        lit = seen & np.isfinite(uv[..., 0])
        uv[~lit] = np.nan
        out.append((layers[f"projector_{pid}_uv"], io.write_exr, {"u": uv[..., 0], "v": uv[..., 1]}))
        out.append((layers[f"shadow_{pid}"], io.write_png, np.where(lit, 255, 0).astype(np.uint8)))
        lit_all &= lit
    for lid, position in point_lights.items():
        lit = visibility(mi, dr, mi_scene, maps["position"], maps["normal_world"], position)
        out.append((layers[f"shadow_{lid}"], io.write_png, np.where(lit, 255, 0).astype(np.uint8)))
        lit_all &= lit
    if "noshadow" in layers:
        out.append((layers["noshadow"], io.write_png, np.where(lit_all, 255, 0).astype(np.uint8)))
    return out


def _write_outputs(root: Path, outputs: list[tuple]) -> tuple[dict[str, str], dict]:
    """Write [(relative path, writer, data)]; return ({path: sha256}, {}) (writer thread)."""
    for rel, write, data in outputs:
        write(root / rel, data)
    return {rel: io.sha256_file(root / rel) for rel, _, _ in outputs}, {}


def _write_unit(root: Path, unit, rgb: np.ndarray, scale: float | None,
                warps: dict[str, list] | None = None, sensor=None, seed: int = 0,
                K: np.ndarray | None = None) -> tuple[dict[str, str], dict]:
    """Write a render unit's images (one shot per channel when packed); (hashes, exposures).

    ``scale``: the exposure to use (a sequence keeps one); None: expose each image on its own.
    ``warps``: shot id → [(rectified shot id, homography, size)]: the rectified images, warped
    from the linear radiance (bilinear) and delivered with the original's exposure.
    """
    from generator.cameras.rectify import warp_image
    from generator.sensor.model import IDEAL_SENSOR, deliver

    hashes, exposure = {}, {}
    sensor = sensor or IDEAL_SENSOR

    def write(sid: str, image: np.ndarray, s: float | None) -> float:
        exr, png_path = f"images/{sid}.exr", f"images/{sid}.png"
        io.write_exr_rgb(root / exr, image)
        # the simulated sensor: exposure, noise (seeded per shot), ADC, mosaic, encoding
        delivered = deliver(image, sensor, zlib.crc32(f"{seed}:{sid}".encode()) & 0x7FFFFFFF, K=K, scale=s)
        png, used = delivered.image, delivered.scale
        io.write_png(root / png_path, png)
        hashes[exr], hashes[png_path] = io.sha256_file(root / exr), io.sha256_file(root / png_path)
        return used

    for k, shot in enumerate(unit):
        image = rgb if len(unit) == 1 else np.repeat(rgb[..., k : k + 1], 3, axis=-1)
        exposure[shot.id] = used = write(shot.id, image, scale)
        for rid, H, size in (warps or {}).get(shot.id, ()):
            exposure[rid] = write(rid, warp_image(image, H, size).astype(np.float32), used)
    return hashes, exposure


class _Scenes:
    """The Mitsuba scenes of a plan, one per lighting condition (built once), with the projector
    texture of the unit being rendered set in place."""

    def __init__(self, plan: Plan, mi, dr):
        self.plan, self.mi, self.dr = plan, mi, dr
        self.scenes: dict[tuple, object] = {}
        self.current: dict[tuple, tuple] = {}
        self.traversals: dict = {}  # lives as long as `scenes`, so the ids it is keyed by stay unique

    def get(self, unit=None, objects: tuple[str, ...] | None = None):
        from generator.render.scene import build_scene, set_projector_texture
        from generator.cameras.projector import projector_texture

        plan, mi, dr = self.plan, self.mi, self.dr
        shot = unit[0] if unit else None
        condition = shot.condition if shot is not None else ((), None, objects)
        texture, key = None, None
        if shot is not None and shot.projector is not None:
            p = next(p for p in plan.scene.projectors if p.id == shot.projector)
            if len(unit) == 1:
                image = plan.patterns.image(shot)
            else:  # one monochrome frame per channel
                frames = [_mono(plan.patterns.image(s)) for s in unit]
                frames += [np.zeros_like(frames[0])] * (3 - len(frames))
                image = np.stack(frames, axis=-1)
            texture = projector_texture(image, p.fill_factor)
            key = tuple((s.pattern, s.frame.index) for s in unit)
        if condition not in self.scenes:
            proj = (shot.projector, plan.projectors[shot.projector], texture) if texture is not None else None
            self.scenes[condition] = build_scene(mi, dr, plan.scene, plan.geometry, lights=list(condition[0]),
                                                 projector=proj, objects=condition[2])
        elif texture is not None and self.current.get(condition) != key:
            set_projector_texture(mi, self.scenes[condition], shot.projector, texture, self.traversals)
        if texture is not None:
            self.current[condition] = key
        return self.scenes[condition]


def _render_unit(plan: Plan, scenes: _Scenes, unit) -> np.ndarray:
    """(H, W, 3) float32 linear radiance of one render unit.

    A camera with lens distortion is rendered as an oversampled pinhole image covering the whole
    distorted frame, then resampled exactly into the distorted pixels (area average of
    oversample² sub-positions per pixel, each undistorted exactly: generator.sensor.model).
    """
    from dataclasses import replace as _replace

    from generator.render.scene import load_sensor
    from generator.render.image import render_image
    from generator.sensor.model import distorted_sample_positions, oversampled_camera, resample_to_distorted

    first = unit[0]
    s = plan.scene.render
    cam = plan.cameras[first.camera]
    if cam.distortion is None:
        sensor = load_sensor(scenes.mi, scenes.dr, cam, s.spp, s.sampler)
        return render_image(scenes.mi, scenes.get(unit), sensor, s.spp, plan.seeds[first.id])
    factor = plan.sensors[cam.id].oversample
    K_over, (w, h) = oversampled_camera(cam.K, cam.width, cam.height, cam.distortion, factor)
    pinhole = _replace(cam, width=w, height=h, K=K_over, distortion=None)
    sensor = load_sensor(scenes.mi, scenes.dr, pinhole, s.spp, s.sampler)
    over = render_image(scenes.mi, scenes.get(unit), sensor, s.spp, plan.seeds[first.id])
    key = ("positions", cam.id)
    if key not in scenes.scenes:
        scenes.scenes[key] = distorted_sample_positions(K_over, cam.K, cam.distortion, (cam.width, cam.height),
                                                        factor)
    return resample_to_distorted(over, K_over, cam.K, cam.distortion, (cam.width, cam.height), factor,
                                 positions=scenes.scenes[key]).astype(np.float32)


# A worker process keeps the plan and the Mitsuba scenes of the scenes it has seen: it loads a
# scene once and renders many of its jobs (keyed by scene file, overrides and variant).
_WORKER_CACHE: dict[tuple, tuple] = {}


def _worker_context(scene_file: str, overrides: Overrides, variant: str):
    key = (scene_file, overrides, variant)
    if key not in _WORKER_CACHE:
        mi, dr, _ = backend.mitsuba(variant)
        plan = make_plan(scene_file, overrides)
        _WORKER_CACHE.clear()  # one scene at a time per worker
        _WORKER_CACHE[key] = (plan, _Scenes(plan, mi, dr))
    return _WORKER_CACHE[key]


def _worker_truth(scene_file: str, overrides: Overrides, variant: str, camera_id: str, layers: dict):
    plan, scenes = _worker_context(scene_file, overrides, variant)
    objects_of = {s.camera: s.objects for s in plan.shots}
    rectified_from = {p.first.id: p.first_source for _, p in plan.pairs}
    rectified_from.update({p.second.id: p.second_source for _, p in plan.pairs})
    point_lights = {light.id: np.array(light.position) for light in plan.scene.lights
                    if isinstance(light, cfg.PointLight)}
    cam = plan.cameras[camera_id]
    out = _truth_outputs(scenes.mi, scenes.dr, scenes.get(None, objects_of.get(rectified_from.get(camera_id,
                                                                                                    camera_id))),
                         cam, len(plan.scene.objects), plan.projectors, point_lights, layers)
    return out  # writers are module-level functions: they pickle by reference


def _worker_unit(scene_file: str, overrides: Overrides, variant: str, job_id: str) -> np.ndarray:
    plan, scenes = _worker_context(scene_file, overrides, variant)
    unit = next(item for kind, jid, item in plan.jobs if jid == job_id)
    return _render_unit(plan, scenes, unit)


class _DaskCompute:
    """Sends truth and render jobs to an existing Dask distributed cluster; writing, exposure
    and the manifest stay here, in job order, so the dataset equals a local run's byte for byte.
    Workers need the project installed and the scene file (and its meshes/patterns) at the same
    path (a shared file system)."""

    def __init__(self, scheduler: str | None, scene_file, overrides: Overrides, variant: str, plan: Plan):
        try:
            from distributed import Client
        except ImportError:
            raise UserError("--executor dask needs the 'distributed' package: pip install distributed",
                            path="--executor") from None
        if not scheduler:
            raise UserError("--executor dask needs --scheduler tcp://HOST:PORT", path="--scheduler")
        try:
            self.client = scheduler if not isinstance(scheduler, str) else Client(scheduler, timeout=30)
        except (OSError, TimeoutError) as exc:
            raise UserError(f"cannot reach the Dask scheduler {scheduler}: {exc}", path="--scheduler") from None
        self.args = (str(Path(scene_file).resolve()), overrides, variant)
        # submit everything now: workers stay busy while results come back in order
        self.futures = {}
        for kind, job_id, item in plan.jobs:
            if kind == "shot":
                self.futures[job_id] = self.client.submit(_worker_unit, *self.args, job_id, key=f"pb-{job_id}",
                                                          pure=False)

    def truth(self, camera_id: str, layers: dict):
        return self.client.submit(_worker_truth, *self.args, camera_id, layers, pure=False).result()

    def unit(self, job_id: str) -> np.ndarray:
        return self.futures.pop(job_id).result()

    def close(self) -> None:
        for future in self.futures.values():
            future.cancel()
        self.client.close()


class _ProgressBar:
    """On a terminal, one redrawn line: a bar, done/total, overall ETA and the last job's times;
    elsewhere (logs, CI) nothing here — plain log lines instead. --quiet turns both off."""

    def enabled(self) -> bool:
        import sys

        return sys.stderr.isatty() and log.isEnabledFor(logging.INFO)

    def show(self, line: str) -> None:
        import re
        import shutil
        import sys

        m = re.match(r"\[(\d+)/(\d+)", line)
        done, total = (int(m.group(1)), int(m.group(2))) if m else (0, 1)
        width = 24
        filled = int(width * done / max(total, 1))
        cols = shutil.get_terminal_size((100, 20)).columns
        text = f"\r[{'#' * filled}{'.' * (width - filled)}] {line}"
        sys.stderr.write(text[: cols - 1].ljust(cols - 1))
        if done >= total:
            sys.stderr.write("\n")
        sys.stderr.flush()


_BAR = _ProgressBar()


class _Writer:
    """Writes, encodes and hashes job outputs on one background thread while the next job
    renders (``mi.render`` releases the GIL), and records finished jobs in the manifest in
    submission order, so the manifest never lists a file before it is complete on disk."""

    MAX_PENDING = 2  # bounds the memory held by images waiting to be written

    def __init__(self, ds: _Dataset):
        from concurrent.futures import ThreadPoolExecutor

        self.ds = ds
        self.pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="plasterbench-writer")
        self.pending: list[tuple] = []

    progress = ""  # "[k/N] … ETA m:ss", set by the job loop

    def submit(self, job_id: str, fn, message: str, t0: float) -> None:
        """``message`` % the job's compute time (until now; writing is logged apart)."""
        self.pending.append((job_id, self.pool.submit(self._timed, fn),
                             f"{self.progress}{message % (time.perf_counter() - t0)}", time.perf_counter()))
        while len(self.pending) > self.MAX_PENDING:
            self._record_first()

    @staticmethod
    def _timed(fn):
        t0 = time.perf_counter()
        return fn(), time.perf_counter() - t0

    def _record_first(self) -> None:
        job_id, future, message, _ = self.pending.pop(0)
        try:
            (hashes, exposure), t_write = future.result()
        except OSError as exc:  # a full disk, a read-only folder: the manifest stays consistent
            raise UserError(f"cannot write {job_id} ({exc.strerror or exc}); the dataset keeps every job done so "
                            "far — free space or fix the folder and run again to resume",
                            path=str(self.ds.root)) from None
        self.ds.exposure.update(exposure)
        self.ds.record(job_id, sorted(hashes), hashes)
        line = f"{message} (+ {t_write:.2f} s writing)"
        if _BAR.enabled():
            _BAR.show(line)
        else:
            log.info("%s", line)

    def drain(self, block: bool = False) -> None:
        while self.pending and (block or self.pending[0][1].done()):
            self._record_first()

    def close(self) -> None:
        try:
            self.drain(block=True)
        finally:
            self.pool.shutdown(wait=True)


def _warm_imports() -> None:
    # colour-science takes ~0.5 s to import; do it on a spare core while Mitsuba starts.
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import colour  # noqa: F401


def _rectified_pairs(scene: cfg.Scene, cameras: dict[str, PinholeCamera]) -> list[tuple[str, object]]:
    """(block id, RectifiedPair) for every triplet: (left, center) horizontal, (center, top)
    vertical. Disparities are kept positive up to 2.5 × the distance to the look-at point."""
    from generator.cameras.rectify import rectify_pair

    out = []
    for block in scene.acquisition:
        if not isinstance(block, cfg.TripletBlock):
            continue
        R, C = block.center.world_to_camera()
        target = np.array(block.center.look_at) if block.center.look_at is not None else C + R[2]  # else 1 m
        far = 2.5 * float(np.linalg.norm(target - C))
        for name, a, b, axis in (("lc", "left", "center", "horizontal"), ("ct", "center", "top", "vertical")):
            first, second = cameras[f"{block.id}_{a}"], cameras[f"{block.id}_{b}"]
            pair = rectify_pair(first, second, axis, name=f"{block.id}_{name}", max_depth=far)
            object.__setattr__(pair, "first_source", first.id)  # a frozen dataclass: record the origins
            object.__setattr__(pair, "second_source", second.id)
            out.append((block.id, pair))
    return out


def _rectified_shot_id(shot: Shot, rect_cam: PinholeCamera) -> str:
    """``<camera>__<frame>`` of the original shot with the rectified camera's id."""
    return rect_cam.id + shot.id[len(shot.camera):]


def _pair_entry(block_id: str, pair) -> dict:
    return {"block": block_id, "axis": pair.axis, "cam0": pair.cam0.id, "cam1": pair.cam1.id,
            "from": [pair.first_source, pair.second_source], "baseline": pair.baseline, "doffs": _doffs(pair),
            "disparity": "d = x0 - x1 (horizontal) or y0 - y1 (vertical), pixels; Z = f*B/(d + doffs)"}


def _doffs(pair) -> float:
    i = 0 if pair.axis == "horizontal" else 1
    return float(pair.cam1.K[i, 2] - pair.cam0.K[i, 2])


def _rectified_info(pair, cam: PinholeCamera) -> dict:
    first = cam is pair.first
    return {"rectified": {"pair": pair.name, "axis": pair.axis, "role": "cam0" if cam is pair.cam0 else "cam1",
                          "from": pair.first_source if first else pair.second_source,
                          "H": (pair.H1 if first else pair.H2).tolist(),
                          "H_convention": "x_rect ~ H x_original, OpenCV pixels (centres at integers)",
                          "baseline": pair.baseline, "doffs": _doffs(pair)}}


def _pair_layers(pair, cam: PinholeCamera) -> dict[str, str]:
    base = f"truth/{cam.id}"
    return {"disparity": f"{base}/disparity.exr", "occlusion": f"{base}/occlusion.png",
            "nonocc": f"{base}/nonocc.png"}


def _pair_outputs(root: Path, pair, truth: dict[str, dict[str, str]]) -> list[tuple]:
    """Disparity (Middlebury sign), occlusion, non-occlusion and discontinuity maps of both
    rectified cameras, from their ray-cast truth (read back from disk)."""
    from generator.cameras.rectify import disparity_from_depth
    from generator.truth.stereo import nonocc_mask, occlusion_mask

    def layer(cam, name, vector=False):
        ch = io.read_exr(root / truth[cam.id][name])
        return np.stack([ch["X"], ch["Y"], ch["Z"]], -1) if vector else ch["Z"]

    out = []
    doffs = _doffs(pair)
    depth = {c.id: layer(c, "depth") for c in (pair.cam0, pair.cam1)}
    for cam, other in ((pair.cam0, pair.cam1), (pair.cam1, pair.cam0)):
        d = disparity_from_depth(depth[cam.id], cam.K, pair.baseline, doffs, pair.axis)
        occluded = occlusion_mask(layer(cam, "position", vector=True), cam, other, depth[other.id])
        layers = _pair_layers(pair, cam)
        out.append((layers["disparity"], lambda p, a: io.write_exr(p, {"D": a}), d))
        out.append((layers["occlusion"], io.write_png, np.where(occluded & np.isfinite(d), 255, 0).astype(np.uint8)))
        out.append((layers["nonocc"], io.write_png, nonocc_mask(d, occluded)))
    return out


UNIFORM_WINDOW, UNIFORM_THRESHOLD = 3, 4.0


def _uniformity(png: Path) -> np.ndarray:
    """(H, W) uint8, 255 where the texture is too weak to match: the mean squared horizontal
    grey-level difference (8-bit) over a 3×3 window is below 4 (Scharstein & Szeliski 2002's
    textureless rule, as generator.evaluate.core uses it)."""
    from generator.truth.masks import textureless

    raw = io.read_png(png)
    image = raw.astype(np.float64)
    grey = (image.mean(axis=-1) if image.ndim == 3 else image) * 255.0 / float(np.iinfo(raw.dtype).max)
    return np.where(textureless(grey, UNIFORM_WINDOW, UNIFORM_THRESHOLD), 255, 0).astype(np.uint8)


def _coverage(root: Path, cams: list[PinholeCamera], truth: dict[str, dict[str, str]],
              points_per_camera: int = 4000, tolerance: float = 1e-3) -> dict:
    """How many of ``cams`` see each surface point: points sampled from every camera's ground-
    truth positions; a camera sees a point when it projects inside its image and its own truth
    depth at that pixel (nearest) equals the point's depth within ``tolerance`` (relative)."""
    from generator.cameras import networks

    rng = np.random.default_rng(0)
    depth = {c.id: io.read_exr(root / truth[c.id]["depth"])["Z"] for c in cams}
    samples = []
    for c in cams:
        ch = io.read_exr(root / truth[c.id]["position"])
        P = np.stack([ch["X"], ch["Y"], ch["Z"]], -1).reshape(-1, 3)
        P = P[np.isfinite(P).all(axis=1)]
        if len(P):
            samples.append(P[rng.choice(len(P), min(points_per_camera, len(P)), replace=False)])
    X = np.concatenate(samples) if samples else np.zeros((0, 3))
    counts = np.zeros(len(X), dtype=int)
    for c in cams:
        uv = c.project(X)
        z = c.world_to_camera(X)[:, 2]
        u, v = np.round(uv[:, 0]).astype(int), np.round(uv[:, 1]).astype(int)
        inside = (z > 0) & (u >= 0) & (u < c.width) & (v >= 0) & (v < c.height)
        seen = np.zeros(len(X), dtype=bool)
        zd = depth[c.id][v[inside], u[inside]]
        seen[inside] = np.abs(zd - z[inside]) <= tolerance * z[inside]
        counts += seen
    return {"points": int(len(X)), "share_seen_by_3": networks.coverage(counts, 3),
            "histogram": {str(k): int((counts == k).sum()) for k in range(int(counts.max(initial=0)) + 1)},
            "rule": f"points sampled from each camera's truth positions ({points_per_camera} per camera, seed 0); "
                    f"seen: inside the image and the camera's own truth depth there within {tolerance} relative"}


def _write_block_tables(root: Path, block, cameras: dict[str, PinholeCamera]) -> list[str]:
    """Sweep tables, the panorama plan and the pair table of one block; their relative paths."""
    from generator.cameras import networks
    from generator.cameras.acquisition import block_cameras, panorama_plan, sweep_target

    ids = list(block_cameras(block))
    written: list[str] = []

    def table(name: str, rows) -> None:
        rows = list(rows)
        bins = [networks.bin_pairs(rows, ratio=r) for r in ("simple", "surface", "camera")]
        networks.write_table_csv(root / f"tables/{block.id}_{name}.csv", rows)
        networks.write_table_json(root / f"tables/{block.id}_{name}.json", rows, bins)
        written.extend([f"tables/{block.id}_{name}.csv", f"tables/{block.id}_{name}.json"])

    if isinstance(block, cfg.BaselineSweepBlock):
        base, *partners = (cameras[i] for i in ids)
        table("sweep", (networks.pair_geometry(base, p, sweep_target(block), sigma_d_px=block.sigma_d_px)
                        for p in partners))
    elif isinstance(block, cfg.DistanceSweepBlock):
        cams = [cameras[i] for i in ids]
        table("sweep", (networks.pair_geometry(a, b, block.target, pixel_pitch_um=block.pixel_pitch_um,
                                               focal_mm=block.focal_mm, sigma_d_px=block.sigma_d_px)
                        for a, b in zip(cams[::2], cams[1::2])))
    elif isinstance(block, cfg.PanoramaBlock):
        rel = f"tables/{block.id}_plan.txt"
        io.atomic_write_text(root / rel, panorama_plan(block).to_text() + "\n")
        written.append(rel)
    if block.pairs:
        target = _block_target(block, [cameras[i] for i in ids])
        table("pairs", networks.pair_table({i: cameras[i] for i in ids}, target))
    return written


def _block_target(block, cams: list[PinholeCamera]) -> np.ndarray:
    """The point a block's pair table refers to: its target or look-at, else the point nearest
    to all optical axes (least squares)."""
    for key in ("target", "center", "axis_point"):
        value = getattr(block, key, None)
        if value is not None and not hasattr(value, "look_at"):
            return np.asarray(value, dtype=float)
    for key in ("center", "start", "base", "camera", "pose"):
        pose = getattr(block, key, None)
        if pose is not None and getattr(pose, "look_at", None) is not None:
            return np.asarray(pose.look_at, dtype=float)
    A, b = np.zeros((3, 3)), np.zeros(3)
    for c in cams:
        P = np.eye(3) - np.outer(c.R[2], c.R[2])
        A += P
        b += P @ c.C
    return np.linalg.lstsq(A, b, rcond=None)[0]


def _photometric_table(scene: cfg.Scene, block: cfg.PhotometricBlock, shots: list[Shot]) -> dict:
    """Light position, direction and intensity of every image of a photometric set."""
    lights = {light.id: light for light in scene.lights}
    R, C = block.pose.world_to_camera()
    target = np.array(block.pose.look_at if block.pose.look_at is not None else C + R[2], dtype=float)
    rows = []
    for shot in (s for s in shots if s.block == block.id):
        light = lights[shot.lights[0]]
        position = np.array(light.position, dtype=float)
        to_light = position - target
        intensity = light.intensity if isinstance(light.intensity, tuple) else (light.intensity,) * 3
        rows.append({"shot": shot.id, "light": light.id, "position": position.tolist(),
                     "direction": (to_light / np.linalg.norm(to_light)).tolist(),
                     "direction_camera": (R @ to_light / np.linalg.norm(to_light)).tolist(),
                     "distance": float(np.linalg.norm(to_light)), "intensity": list(intensity)})
    return {"camera": shots and next(s.camera for s in shots if s.block == block.id), "target": target.tolist(),
            "ambient": list(block.ambient), "images": rows,
            "conventions": {"direction": "unit vector from the target point toward the light, world frame",
                            "direction_camera": "the same in the camera frame (x right, y down, z forward)",
                            "intensity": "W/sr per RGB channel; a diffuse surface gets L = albedo/pi * I * cos / r^2",
                            "near_lights": "the lights are near: per-pixel directions and 1/r^2 falloff follow from "
                                           "the position and truth/<camera>/position.exr"}}


def _plain(value):
    """JSON-safe plain data (numpy scalars and tuples from pattern metadata)."""
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value.item() if type(value).__module__ == "numpy" else value


# Peak bytes per pixel of one camera's ground-truth pass (float64 rays, positions and normals
# in numpy, Mitsuba's ray and hit records) and of a render (film, sample weights, the image in
# numpy and the writer's copies); measured peaks stay below these on the benchmark camera.
TRUTH_BYTES_PER_PIXEL = 400
RENDER_BYTES_PER_PIXEL = 160


def _available_memory() -> int:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except OSError:
        pass
    return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")


def _check_memory(plan: Plan) -> None:
    """Refuse up front a render that would not fit in memory (not spp: Mitsuba streams samples)."""
    cam = max(plan.cameras.values(), key=lambda c: c.width * c.height)
    pixels = cam.width * cam.height
    need = pixels * (TRUTH_BYTES_PER_PIXEL + RENDER_BYTES_PER_PIXEL)
    have = _available_memory()
    if need > 0.8 * have:
        raise UserError(f"camera {cam.id!r} ({cam.width}×{cam.height} px) needs about {need / 2**30:.1f} GiB, "
                        f"{have / 2**30:.1f} GiB is available; lower its resolution (or --resolution-scale)",
                        file=str(plan.scene_file))


def _remove_orphans(root: Path) -> None:
    """Delete temporary files a killed run left behind (io's `.<name>.tmp-<pid>` names only)."""
    for path in root.rglob(f".*{io.TMP_MARK}*"):
        if path.is_file():
            path.unlink()


def _unit_job(unit) -> str:
    return "shot/" + "+".join(s.id for s in unit)


def _is_mono(image: np.ndarray) -> bool:
    return image.ndim == 2 or bool(np.all(image == image[..., :1]))


def _mono(image: np.ndarray) -> np.ndarray:
    return image if image.ndim == 2 else image[..., 0]


def _grey(value) -> bool:
    return not isinstance(value, tuple) or value[0] == value[1] == value[2]


def _grey_scene(scene: cfg.Scene) -> bool:
    """Every material and light is grey, so that colour channels carry independent copies."""
    return (all(o.material.is_grey for o in scene.objects)
            and all(_grey(getattr(light, "intensity", getattr(light, "radiance", 0.0))) for light in scene.lights))


def _inputs_sha(scene: cfg.Scene) -> dict[str, str]:
    """sha256 of what each job scope depends on: truth on geometry, cameras, light positions and
    projectors (shadow and projector maps) but not on render settings (so a new spp or seed does
    not redo the ray casts); shots on the whole scene. Mesh files enter by their content."""
    meshes = {o.file: io.sha256_file(o.file) for o in scene.objects if isinstance(o, cfg.MeshFile)}
    data = cfg.scene_to_data(scene)
    geometry = {k: data.get(k) for k in ("objects", "cameras", "acquisition", "lights", "projectors")}
    geometry["meshes"] = meshes
    whole = {"scene": data, "meshes": meshes}
    truth = _sha256(json.dumps(geometry, sort_keys=True).encode())
    return {"truth": truth, "pair": truth, "coverage": truth, "uniformity": truth,
            "shot": _sha256(json.dumps(whole, sort_keys=True).encode())}


def _write_static(ds: _Dataset, cameras: dict[str, PinholeCamera], resolved_yaml: str,
                  extra: dict[str, dict] | None = None) -> None:
    io.atomic_write_text(ds.root / "scene.resolved.yaml", resolved_yaml)
    ds.files["scene.resolved.yaml"] = io.sha256_file(ds.root / "scene.resolved.yaml")
    for cam in cameras.values():
        rel = f"cameras/{cam.id}.json"
        io.write_json(ds.root / rel, {**cam.to_json(), **(extra or {}).get(cam.id, {})})
        ds.files[rel] = io.sha256_file(ds.root / rel)


def default_output(scene: cfg.Scene, suffix: str = "") -> Path:
    return Path("renders") / f"{scene.name}{suffix}"


class _Patterns:
    """Loads each (projector, pattern) once; maps its frames to acquisition Frames."""

    def __init__(self, scene: cfg.Scene, scene_file: Path):
        self.scene = scene
        self.scene_file = str(scene_file)
        self.base_dir = Path(scene_file).resolve().parent
        self.sequences: dict[tuple[str, str], object] = {}

    def sequence(self, pid: str, pattern: str):
        from generator.scene.patterns import load_pattern

        key = (pid, pattern)
        if key not in self.sequences:
            intr = next(p for p in self.scene.projectors if p.id == pid).intrinsics
            i = [p.id for p in self.scene.projectors].index(pid)
            try:
                self.sequences[key] = load_pattern(pattern, resolution=(intr.width, intr.height),
                                                   base_dir=self.base_dir)
            except UserError as exc:
                raise UserError(exc.message, file=exc.file or self.scene_file,
                                path=exc.path or f"projectors[{i}].pattern") from None
        return self.sequences[key]

    def frames(self, pid: str, pattern: str) -> list[Frame]:
        seq = self.sequence(pid, pattern)
        return [Frame(id=f.id_suffix, name=f.name, index=f.index, bit=f.bit, axis=f.axis, inverse=f.inverse,
                      kind=f.kind, info=tuple(sorted((str(k), _plain(v)) for k, v in dict(f.info).items())),
                      sequence_length=len(seq)) for f in seq.frames]

    def image(self, shot: Shot) -> np.ndarray:
        return self.sequence(shot.projector, shot.pattern).frames[shot.frame.index].image

    def sha(self) -> str:
        return _sha256(json.dumps(sorted((k[0], k[1], getattr(v, "sha256", "")) for k, v in self.sequences.items())
                                  ).encode())


@dataclass
class Plan:
    """Everything a render will do, computed without a renderer: the jobs with their inputs' hashes."""

    scene: cfg.Scene
    scene_file: Path
    geometry: list
    patterns: _Patterns
    cameras: dict[str, PinholeCamera]
    projectors: dict[str, PinholeCamera]
    shots: list[Shot]
    pairs: list
    units: list
    seeds: dict[str, int]
    camera_blocks: dict[str, str]
    resolved_yaml: str
    inputs_sha: dict[str, str]
    jobs: list[tuple[str, str, object]]  # (kind, job id, item)
    job_inputs: dict[str, str]  # job id → sha256 of exactly what it depends on
    sensors: dict  # camera id → SensorConfig


def make_plan(scene_file: str | Path | None = None, overrides: Overrides = Overrides()) -> Plan:
    """Load, expand and plan a scene: cameras, shots, render units, jobs and their input hashes.

    A shot unit's hash covers its camera, the objects in view with their materials, the lights
    that are on, the projector and its pattern frames, the render settings and its seed; a truth
    job's covers its camera, the objects in view, the point lights and projectors (shadows) —
    so changing one light re-renders only the shots where it is on (and the truth shadows).
    """
    scene_file = Path(scene_file) if scene_file else DEFAULT_SCENE
    scene = apply_overrides(cfg.load_scene(scene_file), overrides)
    geometry = scene_geometry(scene, scene_file)
    patterns = _Patterns(scene, scene_file)
    cameras, projectors, shots = _expand(scene, scene_file, patterns)
    camera_blocks = {c.id: "cameras" for c in scene.cameras}
    for block in scene.acquisition:
        camera_blocks.update({cid: block.id for cid in block_cameras(block)})
    pairs = _rectified_pairs(scene, cameras)
    for block_id, pair in pairs:
        for cam in (pair.cam0, pair.cam1):
            cameras[cam.id] = cam
            camera_blocks[cam.id] = block_id
    grey = _grey_scene(scene)

    def packable(shot: Shot) -> bool:
        return grey and shot.projector is not None and _is_mono(patterns.image(shot))

    units = render_units(shots, packable, pack=scene.render.pack_channels)
    seeds = unit_seeds(shots, packable, scene.render.seed)
    sensors = {c.id: c.sensor for c in scene.cameras}
    for block in scene.acquisition:
        sensors.update({cid: block.sensor for cid in block_cameras(block)})
    for _, pair in pairs:
        sensors[pair.first.id], sensors[pair.second.id] = sensors[pair.first_source], sensors[pair.second_source]
    inputs_sha = _inputs_sha(scene)
    inputs_sha["shot"] = _sha256((inputs_sha["shot"] + patterns.sha()).encode())
    panoramas = [b for b in scene.acquisition if isinstance(b, cfg.PanoramaBlock)]
    # the benchmark's uniformity mask, from each camera's first shot under the projector
    textured = {}
    for s in shots:
        if s.projector is not None and s.camera not in textured:
            textured[s.camera] = s
    jobs = ([("truth", f"truth/{c}", c) for c in cameras] + [("pair", f"pair/{p.name}", p) for _, p in pairs]
            + [("coverage", f"coverage/{b.id}", b) for b in panoramas] + [("shot", _unit_job(u), u) for u in units]
            + [("uniformity", f"uniformity/{c}", s) for c, s in textured.items()])
    data = cfg.scene_to_data(scene)
    objects = {o["id"]: o for o in data["objects"]}
    meshes = {o.id: io.sha256_file(o.file) for o in scene.objects if isinstance(o, cfg.MeshFile)}
    lights = {light["id"]: light for light in data["lights"]}
    projector_data = {p["id"]: p for p in data["projectors"]}
    # shadows and projector maps depend on where the sources are, not on how bright they are
    shadows = {"point_lights": {k: v["position"] for k, v in lights.items() if v["type"] == "point"},
               "projectors": {k: {"intrinsics": v["intrinsics"], "pose": v["pose"]} for k, v in projector_data.items()}}
    objects_of = {s.camera: s.objects for s in shots}
    rectified_from = {pair.first.id: pair.first_source for _, pair in pairs}
    rectified_from.update({pair.second.id: pair.second_source for _, pair in pairs})

    def in_view(cid: str) -> dict:
        subset = objects_of.get(rectified_from.get(cid, cid))
        return {k: v for k, v in objects.items() if subset is None or k in subset}

    def digest(value) -> str:
        return _sha256(json.dumps(value, sort_keys=True, default=str).encode())

    def truth_inputs(cid: str) -> dict:
        return {"camera": cameras[cid].to_json(), "objects": in_view(cid), "meshes": meshes, **shadows}

    job_inputs: dict[str, str] = {}
    for kind, job_id, item in jobs:
        if kind == "truth":
            job_inputs[job_id] = digest(truth_inputs(item))
        elif kind == "pair":
            job_inputs[job_id] = digest([truth_inputs(item.cam0.id), truth_inputs(item.cam1.id)])
        elif kind == "coverage":
            job_inputs[job_id] = digest([truth_inputs(c) for c in block_cameras(item)])
        elif kind == "uniformity":
            unit_job = next(_unit_job(u) for u in units if item in u)
            job_inputs[job_id] = digest([job_inputs[unit_job], item.id])
        else:
            first = item[0]
            frames = []
            if first.projector is not None:
                for s in item:
                    seq = patterns.sequence(s.projector, s.pattern)
                    frames.append([s.pattern, s.frame.index, getattr(seq, "sha256", "")])
            job_inputs[job_id] = digest({
                "camera": cameras[first.camera].to_json(), "objects": in_view(first.camera), "meshes": meshes,
                "lights": [lights[lid] for lid in first.lights],
                "projector": projector_data.get(first.projector), "frames": frames,
                "render": data["render"], "seed": seeds[first.id], "shots": [s.id for s in item],
                "sensor": to_plain(sensors[first.camera]),
                "rectified": [p.name for _, p in pairs if first.camera in (p.first_source, p.second_source)]})
    return Plan(scene, scene_file, geometry, patterns, cameras, projectors, shots, pairs, units, seeds,
                camera_blocks, cfg.dump_scene_yaml(scene), inputs_sha, jobs, job_inputs, sensors)


def plan_table(scene_file=None, overrides: Overrides = Overrides(), out: str | Path | None = None) -> str:
    """The plan as text: one line per job — kind, id, input hash, what it makes (and, with
    ``out``, whether that dataset already has it with the same hash)."""
    plan = make_plan(scene_file, overrides)
    done: dict[str, str] = {}
    if out is not None and (Path(out) / MANIFEST).exists():
        done = {k: v.get("inputs", "") for k, v in io.read_json(Path(out) / MANIFEST).get("jobs", {}).items()}
    lines = [f"{plan.scene.name}: {len(plan.jobs)} jobs, {len(plan.cameras)} cameras, {len(plan.shots)} shots "
             f"in {len(plan.units)} render units"]
    for kind, job_id, item in plan.jobs:
        what = f"{len(item)} shot(s)" if kind == "shot" else ""
        status = ""
        if out is not None:
            status = "  done" if done.get(job_id) == plan.job_inputs[job_id] else "  todo"
        lines.append(f"{kind:8s} {plan.job_inputs[job_id][:16]}  {job_id}  {what}{status}")
    return "\n".join(lines) + "\n"


def render_dataset(scene_file: str | Path | None = None, out: str | Path | None = None, variant: str = "auto",
                   overrides: Overrides = Overrides(), force: bool = False, suffix: str = "",
                   executor: str = "local", scheduler: str | None = None) -> Path:
    """Render ``scene_file`` (default: scenes/benchmark.yaml) into a dataset folder; return it.

    ``suffix`` is appended to the default folder name (renders/<scene name><suffix>)."""
    t_start = time.perf_counter()
    import threading

    threading.Thread(target=_warm_imports, daemon=True).start()
    plan = make_plan(scene_file, overrides)
    scene, scene_file, geometry, patterns = plan.scene, plan.scene_file, plan.geometry, plan.patterns
    cameras, projectors, shots, pairs = plan.cameras, plan.projectors, plan.shots, plan.pairs
    units, seeds = plan.units, plan.seeds
    root = Path(out) if out else default_output(scene, suffix)
    resolved_yaml = plan.resolved_yaml
    scene_sha = _sha256(resolved_yaml.encode())
    inputs_sha = plan.inputs_sha

    _check_memory(plan)
    mi, dr, chosen = backend.mitsuba(variant)
    ds = _Dataset(root, scene, scene_sha, chosen, backend.versions(), force, inputs_sha)
    root.mkdir(parents=True, exist_ok=True)
    _remove_orphans(root)
    ds.camera_blocks = plan.camera_blocks
    ds.job_inputs = plan.job_inputs
    ds.pairs = {pair.name: _pair_entry(block_id, pair) for block_id, pair in pairs}
    # original camera id → [(pair, rectified camera, homography)]
    rectified_of: dict[str, list] = {}
    for _, pair in pairs:
        rectified_of.setdefault(pair.first_source, []).append((pair, pair.first, pair.H1))
        rectified_of.setdefault(pair.second_source, []).append((pair, pair.second, pair.H2))
    extra = {cid: {"sensor": to_plain(sensor)} for cid, sensor in plan.sensors.items()}
    for _, pair in pairs:
        for cam in (pair.cam0, pair.cam1):
            extra[cam.id].update(_rectified_info(pair, cam))
    _write_static(ds, cameras, resolved_yaml, extra)
    static = {"scene.resolved.yaml", *(f"cameras/{c}.json" for c in cameras)}
    for block in scene.acquisition:
        if isinstance(block, cfg.PhotometricBlock):
            rel = f"photometric/{block.id}.json"
            io.write_json(root / rel, _photometric_table(scene, block, shots))
            ds.files[rel] = io.sha256_file(root / rel)
            static.add(rel)
        for rel in _write_block_tables(root, block, cameras):
            ds.files[rel] = io.sha256_file(root / rel)
            static.add(rel)
    for pid, proj in projectors.items():
        rel = f"projectors/{pid}.json"
        io.write_json(root / rel, {**proj.to_json(), "model": "pinhole projector"})
        ds.files[rel] = io.sha256_file(root / rel)
        static.add(rel)


    scenes = _Scenes(plan, mi, dr)
    mitsuba_scene_for = scenes.get
    compute = _DaskCompute(scheduler, scene_file, overrides, chosen, plan) if executor == "dask" else None

    point_lights = {light.id: np.array(light.position) for light in scene.lights if isinstance(light, cfg.PointLight)}
    jobs = [(kind, item) for kind, _, item in plan.jobs]
    ds.keep_only({job_id for _, job_id, _ in plan.jobs}, static)
    packed = {s.id: [t.id for t in u] for u in units if len(u) > 1 for s in u}
    def focus_of(cid: str) -> float | None:
        lens = cameras[cid].lens
        return None if lens is None else float(lens.focus_distance)

    ds.shots = [dict(s.manifest_entry(focus_of(s.camera)), seed=seeds[s.id],
                     **({"packed_with": packed[s.id]} if s.id in packed else {})) for s in shots]
    warps_of: dict[str, list] = {}  # shot id → [(rectified shot id, homography, (width, height))]
    for s in shots:
        for pair, rect_cam, H in rectified_of.get(s.camera, ()):
            rid = _rectified_shot_id(s, rect_cam)
            warps_of.setdefault(s.id, []).append((rid, H, (rect_cam.width, rect_cam.height)))
            entry = dict(s.manifest_entry(), id=rid, camera=rect_cam.id, rectified_from=s.id, pair=pair.name,
                         seed=seeds[s.id], images={"exr": f"images/{rid}.exr", "png": f"images/{rid}.png"})
            ds.shots.append(entry)
    sequence_of = {s.id: (s.camera, s.block, s.projector, s.pattern) for s in shots
                   if s.projector is not None and len(patterns.sequence(s.projector, s.pattern)) > 1}

    def sequence_exposure(unit, rgb) -> float | None:
        """One exposure per camera and projector sequence, as a real capture keeps (so a frame
        and its inverse compare in the PNGs too): set by the sequence's first rendered unit."""
        from generator.sensor.model import exposure_scale, sensor_channels

        key = sequence_of.get(unit[0].id)
        if key is None:
            return None
        for sid, other in sequence_of.items():
            if other == key and sid in ds.exposure:
                return ds.exposure[sid]
        # the first frame alone (packing changes nothing), metered as that camera's sensor meters
        first = rgb if len(unit) == 1 else np.repeat(rgb[..., :1], 3, axis=-1)
        config = plan.sensors[unit[0].camera]
        scale = exposure_scale(sensor_channels(first, config), config.exposure)
        ds.exposure[unit[0].id] = scale  # seen by the next unit even before this one is written
        return scale

    job_of = {s.id: _unit_job(u) for u in units for s in u}
    job_of.update({rid: job_of[sid] for sid, warps in warps_of.items() for rid, _, _ in warps})
    objects_of = {s.camera: s.objects for s in shots}  # a turntable's cameras see its objects only
    ds.exposure = {sid: v for sid, v in ds.exposure.items() if sid in job_of and ds.done(job_of[sid])}
    writer = _Writer(ds)
    n_done = 0
    t_jobs = time.perf_counter()
    todo = sum(1 for _, job_id, _ in plan.jobs if not ds.done(job_id))
    n_run = 0
    try:
        for (kind, item), (_, plan_job_id, _) in zip(jobs, plan.jobs):
            t0 = time.perf_counter()
            if not ds.done(plan_job_id):
                # per-job time in the message, overall ETA from the jobs run so far in this run
                n_run += 1
                elapsed = t0 - t_jobs
                eta = elapsed / (n_run - 1) * (todo - n_run + 1) if n_run > 1 else float("nan")
                eta_text = "?" if eta != eta else f"{int(eta // 60)}:{int(eta % 60):02d}"
                writer.progress = f"[{n_run}/{todo}, ETA {eta_text}] "
            if kind == "truth":
                cam = cameras[item]
                job_id = f"truth/{cam.id}"
                layers = {name: f"truth/{cam.id}/{fname}" for name, (fname, _) in TRUTH_LAYERS.items()}
                layers["discontinuity"] = f"truth/{cam.id}/discontinuity.png"
                if cam.lens is not None:
                    layers["coc"] = f"truth/{cam.id}/coc.exr"
                for pid in projectors:
                    layers[f"projector_{pid}_uv"] = f"truth/{cam.id}/projector_{pid}_uv.exr"
                for source in [*point_lights, *projectors]:
                    layers[f"shadow_{source}"] = f"truth/{cam.id}/shadow_{source}.png"
                if point_lights or projectors:
                    layers["noshadow"] = f"truth/{cam.id}/noshadow.png"
                ds.truth[cam.id] = layers
                if not ds.done(job_id):
                    if compute is not None:
                        outputs = compute.truth(cam.id, layers)
                    else:
                        outputs = _truth_outputs(mi, dr, mitsuba_scene_for(None, objects_of.get(cam.id)), cam,
                                                 len(scene.objects), projectors, point_lights, layers)
                    writer.submit(job_id, lambda outputs=outputs: _write_outputs(root, outputs),
                                  f"truth {cam.id}: {cam.width}×{cam.height} px in %.2f s", t0)
            elif kind == "uniformity":
                shot = item
                job_id = f"uniformity/{shot.camera}"
                rel = f"truth/{shot.camera}/uniformity.png"
                ds.truth[shot.camera]["uniformity"] = rel
                if not ds.done(job_id):
                    writer.drain(block=True)  # the shot's PNG is on disk
                    mask = _uniformity(root / f"images/{shot.id}.png")
                    writer.submit(job_id, lambda rel=rel, mask=mask: _write_outputs(root, [(rel, io.write_png, mask)]),
                                  f"uniformity {shot.camera} (from {shot.id}): %.2f s", t0)
            elif kind == "coverage":
                block = item
                job_id = f"coverage/{block.id}"
                if not ds.done(job_id):
                    writer.drain(block=True)  # the block's truth is on disk
                    rel = f"tables/{block.id}_coverage.json"
                    report = _coverage(root, [cameras[c] for c in block_cameras(block)], ds.truth)
                    writer.submit(job_id, lambda rel=rel, report=report: _write_outputs(
                        root, [(rel, io.write_json, report)]), f"coverage {block.id}: %.2f s", t0)
                    log.info("coverage %s: %.1f %% of the surface seen by >= 3 cameras", block.id,
                             100 * report["share_seen_by_3"])
            elif kind == "pair":
                pair = item
                job_id = f"pair/{pair.name}"
                if not ds.done(job_id):
                    writer.drain(block=True)  # the rectified cameras' truth is on disk
                    outputs = _pair_outputs(root, pair, ds.truth)
                    writer.submit(job_id, lambda outputs=outputs: _write_outputs(root, outputs),
                                  f"pair {pair.name}: disparity, occlusion, discontinuity in %.2f s", t0)
                ds.truth[pair.cam0.id].update(_pair_layers(pair, pair.cam0))
                ds.truth[pair.cam1.id].update(_pair_layers(pair, pair.cam1))
            else:
                unit: tuple[Shot, ...] = item
                job_id = _unit_job(unit)
                if not ds.done(job_id):
                    first = unit[0]
                    if compute is not None:
                        rgb = compute.unit(job_id)
                    else:
                        rgb = _render_unit(plan, scenes, unit)
                    scale = sequence_exposure(unit, rgb)
                    warps = {s.id: warps_of.get(s.id, []) for s in unit}
                    sensor, K = plan.sensors[first.camera], cameras[first.camera].K
                    writer.submit(job_id, lambda unit=unit, rgb=rgb, scale=scale, warps=warps, sensor=sensor, K=K:
                                  _write_unit(root, unit, rgb, scale, warps, sensor, scene.render.seed, K),
                                  f"shot {'+'.join(s.id for s in unit)}: {scene.render.spp} spp in %.2f s", t0)
            writer.drain()
            n_done += 1
        writer.close()
        if compute is not None:
            compute.close()
    except KeyboardInterrupt:
        writer.close()
        if compute is not None:
            compute.close()
        ds.write_manifest(complete=False)
        raise Interrupted(n_done, len(jobs), root) from None
    except BaseException:
        try:
            writer.close()
        finally:
            if compute is not None:
                compute.close()
            ds.write_manifest(complete=False)
        raise
    ds.write_manifest(complete=True)
    log.info("dataset %s: %d jobs in %.1f s (variant %s)", root, len(jobs), time.perf_counter() - t_start, chosen)
    return root


class Interrupted(Exception):
    """Ctrl-C during a render: what was done is kept; a re-run resumes."""

    def __init__(self, done: int, total: int, root: Path):
        super().__init__(f"interrupted after {done} of {total} jobs; {root} keeps them — run again to resume")


def validate(scene_file: str | Path) -> cfg.Scene:
    """Load, validate and build the geometry of a scene (no rendering); return the model."""
    scene = cfg.load_scene(scene_file)
    scene_geometry(scene, scene_file)
    patterns = _Patterns(scene, Path(scene_file))
    _expand(scene, scene_file, patterns)  # the patterns in use exist, shot ids are safe
    for p in scene.projectors:
        patterns.sequence(p.id, p.pattern)  # a projector's own pattern too
    return scene


def _expand(scene: cfg.Scene, scene_file, patterns: _Patterns):
    """acquisition.expand with errors located in the scene file."""
    try:
        return expand(scene, patterns.frames)
    except UserError as exc:
        raise UserError(exc.message, file=exc.file or str(scene_file), path=exc.path) from None


def summary(scene: cfg.Scene, scene_file: str | Path | None = None) -> str:
    """One line: objects, lights, projectors, cameras (with blocks), shots, quality."""
    patterns = _Patterns(scene, Path(scene_file) if scene_file else DEFAULT_SCENE)
    cameras, _, shots = expand(scene, patterns.frames)
    blocks = ", ".join(f"{b.id} ({b.type})" for b in scene.acquisition)
    sizes = sorted({f"{c.width}×{c.height}" for c in cameras.values()})
    return (f"{scene.name}: {len(scene.objects)} objects, {len(scene.lights)} lights, "
            f"{len(scene.projectors)} projectors, {len(cameras)} cameras ({', '.join(sizes)})"
            + (f" in blocks {blocks}" if blocks else "")
            + f", {len(shots)} shots; {scene.render.spp} spp, max_depth {scene.render.max_depth}")


__all__ = ["render_dataset", "validate", "Overrides", "Interrupted", "TRUTH_LAYERS", "to_plain", "np"]

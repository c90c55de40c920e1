"""The dataset report: ``DIR/report/index.html``, a static page to look at a rendered dataset.

``write_report(DIR)`` reads the manifest and writes, under ``DIR/report/``:

- ``index.html``      one self-contained page (inline CSS, no JavaScript, relative links only)
- ``network.png``     the camera network: cameras as frustums coloured by block, projector,
                      point lights and ground-truth surface points (matplotlib, Agg)
- ``thumbs/<shot>.png``          an 8-bit thumbnail of every shot's delivered 16-bit PNG
- ``truth/<camera>/<layer>.png`` ground-truth maps for the eye: depth and disparity colour-
                      mapped (scale bar and units on the page), normals as RGB, masks, labels
- ``scale_<colormap>.png``       the colour scale bars
- ``cache.json``      what each image was made from, so that a re-run skips unchanged ones

Only images under ``DIR/report/`` appear on the page; the gallery links to the full images.
Every derived image is keyed by the sha256 (from ``manifest["files"]``) of its sources and
by the report's version, and is rebuilt only when that key changes.
"""

from __future__ import annotations

import csv
import hashlib
import html
import json
import logging
import math
import os
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from generator import io
from generator.errors import UserError

log = logging.getLogger(__name__)

REPORT_VERSION = 1  # bump when an image's look changes: every cached image is rebuilt
REPORT_DIR = "report"
CACHE_FILE = "cache.json"

THUMB_WIDTH = 160  # px, gallery thumbnails
SMALL_THUMB_WIDTH = 96  # px, thumbnails of a block with more than HUGE_BLOCK shots
HUGE_BLOCK = 60
TRUTH_WIDTH = 180  # px, ground-truth maps
BACKGROUND = (150, 150, 150)  # colour of "no surface" pixels in float maps (not a unit normal's colour)

# scalar layers: (unit, colormap)
_SCALAR = {"depth": ("m", "viridis"), "range": ("m", "viridis"), "disparity": ("px", "plasma")}
_SKIPPED = {"position", "range"}  # the same surface as depth; not shown
_ORDER = ["depth", "disparity", "coc", "normal_camera", "normal_world", "objects", "mask", "projector",
          "shadow", "noshadow", "occlusion", "nonocc", "discontinuity"]
_CAPTIONS = {
    "depth": "depth (camera z)", "disparity": "disparity", "normal_camera": "normal, camera frame",
    "normal_world": "normal, world frame", "objects": "object labels", "mask": "mask (surface hit)",
    "noshadow": "lit by every source", "occlusion": "occluded in the other view",
    "nonocc": "non-occluded (Middlebury)", "discontinuity": "depth discontinuities",
}


# --------------------------------------------------------------------------------------------
# Cache of derived images


class _Cache:
    """``report/cache.json``: output path → {"key": sha256 of its inputs, "meta": {...}}."""

    def __init__(self, root: Path, force: bool):
        self.path = root / CACHE_FILE
        self.old: dict[str, dict] = {}
        if not force and self.path.exists():
            try:
                data = io.read_json(self.path)
                if data.get("version") == REPORT_VERSION:
                    self.old = data.get("entries", {})
            except (OSError, ValueError):
                self.old = {}
        self.new: dict[str, dict] = {}

    def fresh(self, root: Path, rel: str, key: str) -> dict | None:
        """The cached meta of ``rel`` if it was made from ``key`` and is still on disk."""
        entry = self.old.get(rel)
        if entry and entry.get("key") == key and (root / rel).exists():
            self.new[rel] = entry
            return entry.get("meta", {})
        return None

    def put(self, rel: str, key: str, meta: dict) -> None:
        self.new[rel] = {"key": key, "meta": meta}

    def save(self, root: Path) -> None:
        for rel in set(self.old) - set(self.new):  # images of shots or cameras the dataset no longer has
            path = root / rel
            if path.is_file():
                path.unlink()
        io.write_json(self.path, {"version": REPORT_VERSION, "entries": dict(sorted(self.new.items()))})


def _key(*parts) -> str:
    return hashlib.sha256(json.dumps([REPORT_VERSION, *parts], sort_keys=True).encode()).hexdigest()


class _Work:
    """Derived images to (re)build: each a function returning its meta, run on a thread pool."""

    def __init__(self, dataset_root: Path, report_root: Path, cache: _Cache):
        self.ds_root = dataset_root
        self.root = report_root
        self.cache = cache
        self.pending: list[tuple[str, str, Callable[[], dict]]] = []
        self.meta: dict[str, dict] = {}
        self.cached = 0

    def source_sha(self, rel: str, files: dict[str, str]) -> str | None:
        """sha256 of a dataset file as the manifest records it; None if the file is missing."""
        path = self.ds_root / rel
        if not path.exists():
            return None
        return files.get(rel) or io.sha256_file(path)

    def add(self, rel: str, key: str, fn: Callable[[], dict]) -> None:
        meta = self.cache.fresh(self.root, rel, key)
        if meta is not None:
            self.meta[rel] = meta
            self.cached += 1
        else:
            self.pending.append((rel, key, fn))

    def run(self) -> int:
        if not self.pending:
            return 0
        workers = max(1, min(8, os.cpu_count() or 1))
        with ThreadPoolExecutor(max_workers=workers) as pool:
            results = list(pool.map(lambda item: item[2](), self.pending))
        for (rel, key, _), meta in zip(self.pending, results):
            self.cache.put(rel, key, meta)
            self.meta[rel] = meta
        return len(self.pending)


# --------------------------------------------------------------------------------------------
# Images


def _write_png(path: Path, image: np.ndarray) -> None:
    """8-bit PNG, written to a temporary name and renamed (no fsync: the report is derived data,
    rebuilt from the dataset whenever its cache entry is missing)."""
    import cv2

    if image.ndim == 3:
        image = image[..., ::-1]  # OpenCV stores BGR
    ok, buf = cv2.imencode(".png", np.ascontiguousarray(image))  # OpenCV's default level: fastest here
    if not ok:  # pragma: no cover - OpenCV refuses only invalid arrays
        raise OSError(f"PNG encoding failed for {path}")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}{io.TMP_MARK}{os.getpid()}-{threading.get_ident()}.png")
    tmp.write_bytes(buf.tobytes())
    os.replace(tmp, path)


def _thumbnail(src: Path, dst: Path, width: int) -> dict:
    """8-bit RGB thumbnail of a delivered PNG (area average), at most ``width`` px wide."""
    import cv2

    image = io.read_png(src)
    h, w = image.shape[:2]
    tw = min(width, w)
    th = max(1, round(h * tw / w))
    if (tw, th) != (w, h):
        image = cv2.resize(image, (tw, th), interpolation=cv2.INTER_AREA)
    if image.dtype == np.uint16:
        image = ((image.astype(np.uint32) + 128) // 257).astype(np.uint8)
    _write_png(dst, image)
    return {"width": tw, "height": th}


def _stride(w: int) -> int:
    return max(1, math.ceil(w / TRUTH_WIDTH))


def _sample(a: np.ndarray) -> np.ndarray:
    """Nearest-neighbour subsampling: the truth at every k-th pixel centre (k from the width)."""
    k = _stride(a.shape[1])
    return a[::k, ::k]


_LUTS: dict[str, np.ndarray] = {}


def _lut(name: str) -> np.ndarray:
    if name not in _LUTS:
        import matplotlib

        _LUTS[name] = np.round(matplotlib.colormaps[name](np.linspace(0, 1, 256))[:, :3] * 255).astype(np.uint8)
    return _LUTS[name]


def _exr_scalar(path: Path) -> np.ndarray:
    ch = io.read_exr(path)
    if "coc" in ch:  # coc.exr: diameter and signed diameter; show the diameter
        return ch["coc"]
    if len(ch) != 1:
        raise ValueError(f"{path}: expected one channel, got {sorted(ch)}")
    (only,) = ch.values()
    return only


def _scalar_map(src: Path, dst: Path, cmap: str) -> dict:
    a = _sample(_exr_scalar(src))
    finite = np.isfinite(a)
    out = np.empty(a.shape + (3,), np.uint8)
    out[:] = BACKGROUND
    lo = hi = None
    if finite.any():
        lo, hi = float(a[finite].min()), float(a[finite].max())
        span = hi - lo if hi > lo else 1.0
        idx = np.clip(np.round((a[finite] - lo) / span * 255), 0, 255).astype(np.intp)
        out[finite] = _lut(cmap)[idx]
    _write_png(dst, out)
    return {"width": out.shape[1], "height": out.shape[0], "min": lo, "max": hi,
            "valid": float(finite.mean())}


def _vector_map(src: Path, dst: Path, names: tuple[str, ...], scale: tuple[float, ...],
                offset: tuple[float, ...]) -> dict:
    """RGB = channel · scale + offset (clipped to [0, 1]); NaN → background."""
    ch = io.read_exr(src)
    a = np.stack([_sample(ch[n]) for n in names], axis=-1)
    finite = np.isfinite(a).all(axis=-1)
    rgb = np.zeros(a.shape[:2] + (3,), np.float32)
    for i in range(len(names)):
        rgb[..., i] = a[..., i] * scale[i] + offset[i]
    out = np.empty(a.shape[:2] + (3,), np.uint8)
    out[:] = BACKGROUND
    out[finite] = np.round(np.clip(rgb[finite], 0, 1) * 255).astype(np.uint8)
    _write_png(dst, out)
    return {"width": out.shape[1], "height": out.shape[0], "valid": float(finite.mean())}


def _label_colours(n: int) -> np.ndarray:
    """(n + 1, 3) uint8: 0 black (background), then light colours by object index (tab20's light
    half, Pastel1, Set3, repeating), distinct from the saturated tab10 of the camera blocks."""
    import matplotlib

    tab20, pastel, set3 = (matplotlib.colormaps[k] for k in ("tab20", "Pastel1", "Set3"))
    palette = [tab20(2 * i + 1) for i in range(10)] + [pastel(i) for i in range(9)] + [set3(i) for i in range(12)]
    colours = [(0, 0, 0)] + [tuple(int(round(c * 255)) for c in palette[i % len(palette)][:3]) for i in range(n)]
    return np.array(colours, np.uint8)


def _labels_map(src: Path, dst: Path, n_objects: int) -> dict:
    a = _sample(io.read_png(src)).astype(np.intp)
    colours = _label_colours(n_objects)
    out = colours[np.clip(a, 0, n_objects)]
    _write_png(dst, out)
    return {"width": out.shape[1], "height": out.shape[0], "present": sorted(int(v) for v in np.unique(a) if v)}


def _mask_map(src: Path, dst: Path) -> dict:
    a = _sample(io.read_png(src))
    if a.dtype == np.uint16:
        a = (a >> 8).astype(np.uint8)
    a = np.ascontiguousarray(a)
    _write_png(dst, a)
    return {"width": a.shape[1], "height": a.shape[0], "share": float((a > 0).mean())}


def _scale_bar(dst: Path, cmap: str) -> dict:
    bar = np.repeat(_lut(cmap)[None], 10, axis=0)
    _write_png(dst, bar)
    return {"width": 256, "height": 10}


# --------------------------------------------------------------------------------------------
# The camera network plot


def _frustum_lines(cam: dict, depth: float) -> list[np.ndarray]:
    K = np.array(cam["K"], float)
    R = np.array(cam["R"], float)
    C = np.array(cam["C"], float)
    w, h = cam["width"], cam["height"]
    corners = np.array([[-0.5, -0.5, 1], [w - 0.5, -0.5, 1], [w - 0.5, h - 0.5, 1], [-0.5, h - 0.5, 1]])
    rays = (np.linalg.inv(K) @ corners.T).T
    pts = C + (depth * rays / rays[:, 2:3]) @ R  # camera → world: R^T x
    lines = [np.array([C, p]) for p in pts]
    lines += [np.array([pts[i], pts[(i + 1) % 4]]) for i in range(4)]
    return lines


def _surface_points(ds_root: Path, manifest: dict, cam_ids: list[str], per_camera: int = 1500) -> tuple:
    """(N, 3) world points and (N,) object labels sampled from a few cameras' truth."""
    rng = np.random.default_rng(0)
    pts, labels = [], []
    for cid in cam_ids:
        layers = manifest["truth"].get(cid, {})
        if "position" not in layers or not (ds_root / layers["position"]).exists():
            continue
        ch = io.read_exr(ds_root / layers["position"])
        P = np.stack([ch["X"], ch["Y"], ch["Z"]], -1).reshape(-1, 3)
        lab = np.zeros(len(P), np.intp)
        if "objects" in layers and (ds_root / layers["objects"]).exists():
            lab = io.read_png(ds_root / layers["objects"]).reshape(-1).astype(np.intp)
        ok = np.isfinite(P).all(axis=1)
        P, lab = P[ok], lab[ok]
        if len(P):
            pick = rng.choice(len(P), min(per_camera, len(P)), replace=False)
            pts.append(P[pick])
            labels.append(lab[pick])
    if not pts:
        return np.zeros((0, 3)), np.zeros(0, np.intp)
    return np.concatenate(pts), np.concatenate(labels)


def _network_plot(dst: Path, ctx: dict) -> dict:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.collections import LineCollection
    from matplotlib.figure import Figure
    from mpl_toolkits.mplot3d.art3d import Line3DCollection  # also registers the "3d" projection

    cams, blocks, projectors, lights = ctx["cameras"], ctx["blocks"], ctx["projectors"], ctx["lights"]
    points, labels, n_objects, plane_labels = ctx["points"], ctx["labels"], ctx["n_objects"], ctx["plane_labels"]
    centre = points.mean(axis=0) if len(points) else np.mean([c["C"] for c in cams.values()], axis=0)
    dist = np.median([np.linalg.norm(np.array(c["C"]) - centre) for c in cams.values()]) if cams else 1.0
    fdepth = 0.12 * dist

    fig = Figure(figsize=(14, 6.4), dpi=100)
    FigureCanvasAgg(fig)
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    ax2 = fig.add_subplot(1, 2, 2)
    import matplotlib

    tab = matplotlib.colormaps["tab10"]
    colours = _label_colours(n_objects) / 255.0
    if len(points):
        c = colours[np.clip(labels, 0, n_objects)]
        c[np.isin(labels, plane_labels)] = (0.82, 0.82, 0.82)
        order = np.argsort(~np.isin(labels, plane_labels))  # planes first, objects drawn over them
        ax3.scatter(*points[order].T, c=c[order], s=1.5, depthshade=False, linewidths=0)
        ax2.scatter(points[order, 0], points[order, 1], c=c[order], s=1.5, linewidths=0)
    everything = [points] if len(points) else []
    handles = []
    for i, block in enumerate(blocks):
        colour = tab(i % 10)
        ids = [cid for cid in block["cameras"] if cid in cams and not cams[cid].get("rectified")]
        if not ids:
            continue
        segs = [seg for cid in ids for seg in _frustum_lines(cams[cid], fdepth)]
        ax3.add_collection3d(Line3DCollection(segs, colors=[colour], linewidths=0.7))
        ax2.add_collection(LineCollection([s[:, :2] for s in segs], colors=[colour], linewidths=0.7))
        Cs = np.array([cams[cid]["C"] for cid in ids])
        everything.append(np.concatenate(segs))
        h = ax3.scatter(*Cs.T, color=colour, s=8, depthshade=False, label=f"{block['id']} ({len(ids)})")
        handles.append(h)
    for pid, proj in projectors.items():
        segs = _frustum_lines(proj, fdepth * 1.5)
        ax3.add_collection3d(Line3DCollection(segs, colors="k", linewidths=1.2))
        ax2.add_collection(LineCollection([s[:, :2] for s in segs], colors="k", linewidths=1.2))
        C = np.array(proj["C"])
        everything.append(np.concatenate(segs))
        handles.append(ax3.scatter(*C, color="k", marker="s", s=20, depthshade=False, label=f"projector {pid}"))
        ax3.text(*C, f" {pid}", fontsize=8)
        ax2.annotate(pid, C[:2], fontsize=8, xytext=(4, 4), textcoords="offset points")
    point_lights = {lid: np.array(li["position"], float) for lid, li in lights.items() if "position" in li}
    if point_lights:
        L = np.array(list(point_lights.values()))
        everything.append(L)
        handles.append(ax3.scatter(*L.T, color="orange", marker="*", s=90, edgecolors="k", linewidths=0.4,
                                   depthshade=False, label="point lights"))
        ax2.scatter(L[:, 0], L[:, 1], color="orange", marker="*", s=90, edgecolors="k", linewidths=0.4)
        for lid, p in point_lights.items():
            ax3.text(*p, f" {lid}", fontsize=8)
            ax2.annotate(lid, p[:2], fontsize=8, xytext=(5, -8), textcoords="offset points")
    allp = np.concatenate(everything) if everything else np.zeros((1, 3))
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    span = np.maximum(hi - lo, 1e-3 * max(float((hi - lo).max()), 1e-3))
    lo, hi = lo - 0.03 * span, hi + 0.03 * span
    ax3.set_xlim(lo[0], hi[0])
    ax3.set_ylim(lo[1], hi[1])
    ax3.set_zlim(lo[2], hi[2])
    ax3.set_box_aspect(tuple(hi - lo))  # one scale on all three axes
    ax3.view_init(elev=28, azim=-68)
    ax3.set_xlabel("x [m]")
    ax3.set_ylabel("y [m]")
    ax3.set_zlabel("z [m]")
    ax3.set_title("camera network (world frame, z up, metres)", fontsize=10)
    ax2.set_xlim(lo[0], hi[0])
    ax2.set_ylim(lo[1], hi[1])
    ax2.set_aspect("equal")
    ax2.grid(alpha=0.3)
    ax2.set_xlabel("x [m]")
    ax2.set_ylabel("y [m]")
    ax2.set_title("top view", fontsize=10)
    ax2.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, borderaxespad=0)
    fig.tight_layout()
    dst.parent.mkdir(parents=True, exist_ok=True)
    tmp = dst.with_name(f".{dst.name}{io.TMP_MARK}{os.getpid()}.png")
    fig.savefig(tmp, format="png")
    os.replace(tmp, dst)
    w, h = fig.canvas.get_width_height()
    return {"width": int(w), "height": int(h)}


# --------------------------------------------------------------------------------------------
# HTML helpers

_CSS = """
body{font:14px/1.4 system-ui,-apple-system,Segoe UI,Helvetica,Arial,sans-serif;margin:0;color:#222;background:#fafafa}
header{background:#263238;color:#fff;padding:12px 20px}
header h1{margin:0;font-size:22px} header p{margin:4px 0 0;color:#cfd8dc}
nav{position:sticky;top:0;background:#37474f;padding:6px 20px;z-index:2}
nav a{color:#fff;margin-right:16px;text-decoration:none;font-weight:600}
main{padding:0 20px 40px}
section{margin-top:24px} h2{border-bottom:2px solid #90a4ae;padding-bottom:2px}
h3{margin:18px 0 6px} h4{margin:10px 0 4px;font-size:13px;color:#455a64}
table{border-collapse:collapse;margin:6px 0 12px;font-size:12px;background:#fff}
th,td{border:1px solid #cfd8dc;padding:2px 6px;text-align:left;vertical-align:top}
th{background:#eceff1} td.n{text-align:right;font-variant-numeric:tabular-nums}
.scroll{max-height:480px;overflow:auto;display:inline-block;max-width:100%}
.grid{display:flex;flex-wrap:wrap;gap:6px}
figure{margin:0;background:#fff;border:1px solid #cfd8dc;padding:3px;width:min-content}
figure img{display:block}
figcaption{font-size:10px;color:#455a64;overflow-wrap:anywhere;margin-top:2px}
.small figcaption{font-size:9px}
.bar{display:block;height:10px;margin-top:2px}
.ticks{display:flex;justify-content:space-between;font-size:9px;color:#222;gap:2px}
.cam{border-top:1px solid #cfd8dc;padding-top:6px;margin-top:8px}
.swatch{display:inline-block;width:10px;height:10px;margin:0 3px 0 10px;border:1px solid #888;vertical-align:middle}
.warn{background:#ffe0b2;border:1px solid #fb8c00;padding:6px 10px}
.muted{color:#607d8b;font-size:12px}
"""


def _e(value) -> str:
    return html.escape(str(value), quote=True)


def _num(value, digits: int = 4) -> str:
    if isinstance(value, bool) or value is None:
        return str(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            return str(value)
        return f"{value:.{digits}g}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_num(v, digits) for v in value) + "]"
    return str(value)


def _cell(text: str) -> str:
    """A CSV cell: numbers right-aligned with 4 significant digits."""
    try:
        v = float(text)
    except ValueError:
        return f"<td>{_e(text)}</td>"
    if text.strip().lstrip("-").isdigit():
        return f'<td class="n">{_e(text)}</td>'
    return f'<td class="n">{_e(_num(v))}</td>'


def _table(header: list[str], rows: list[list[str]], raw: bool = False, cls: str = "") -> str:
    """rows are cell texts (escaped here) or, with ``raw``, ready HTML cells."""
    head = "".join(f"<th>{_e(h)}</th>" for h in header)
    body = "".join("<tr>" + ("".join(r) if raw else "".join(f"<td>{_e(c)}</td>" for c in r)) + "</tr>"
                   for r in rows)
    table = f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"
    return f'<div class="{cls}">{table}</div>' if cls else table


def _img(src: str, meta: dict, alt: str, title: str | None = None) -> str:
    t = f' title="{_e(title)}"' if title else ""
    return f'<img src="{_e(src)}" width="{meta["width"]}" height="{meta["height"]}" alt="{_e(alt)}"{t}>'


def _rel_link(rel: str) -> str:
    return "../" + rel


def _params(obj: dict) -> str:
    skip = {"id", "shape", "material"}
    parts = [f"{k} {_num(v, 3)}" for k, v in obj.items() if k not in skip and v is not None]
    mat = obj.get("material")
    if isinstance(mat, dict):
        parts.append("material " + " ".join(f"{_num(v, 3)}" for v in mat.values()))
    return "; ".join(parts)


def _layer_sort(name: str) -> tuple:
    for i, prefix in enumerate(_ORDER):
        if name == prefix or name.startswith(prefix + "_") or (prefix == "coc" and "coc" in name):
            return (i, name)
    return (len(_ORDER), name)


# --------------------------------------------------------------------------------------------
# The page


def write_report(dataset_dir: str | Path, force: bool = False) -> Path:
    """Write ``dataset_dir/report/index.html`` and its images; return the page's path.

    Images whose sources (by sha256 in the manifest) are unchanged since the last report are
    kept; ``force`` rebuilds every image. Raises UserError if ``dataset_dir`` is no dataset.
    """
    t0 = time.perf_counter()
    from generator.dataset.reader import load

    ds = load(dataset_dir)
    root = ds.root
    manifest = ds.manifest
    files: dict[str, str] = manifest.get("files", {})
    out = root / REPORT_DIR
    out.mkdir(parents=True, exist_ok=True)
    cache = _Cache(out, force)
    work = _Work(root, out, cache)

    scene = _read_scene(root, manifest)
    cam_json = {cid: io.read_json(root / entry["file"]) for cid, entry in manifest["cameras"].items()}
    proj_json = {pid: io.read_json(root / entry["file"]) for pid, entry in manifest.get("projectors", {}).items()
                 if (root / entry["file"]).exists()}
    objects: list[str] = manifest.get("objects", [])
    blocks = _blocks(manifest, scene)

    # --- gallery thumbnails
    for block in blocks:
        width = SMALL_THUMB_WIDTH if len(block["shots"]) > HUGE_BLOCK else THUMB_WIDTH
        for s in block["shots"]:
            src_rel = s["images"]["png"]
            sha = work.source_sha(src_rel, files)
            if sha is None:
                continue
            rel = f"thumbs/{s['id']}.png"
            work.add(rel, _key("thumb", width, sha),
                     lambda src=root / src_rel, dst=out / rel, w=width: _thumbnail(src, dst, w))

    # --- ground-truth maps
    used_cmaps: set[str] = set()
    proj_size = {pid: (p["width"], p["height"]) for pid, p in proj_json.items()}
    for cid, layers in manifest.get("truth", {}).items():
        for name, src_rel in layers.items():
            if name in _SKIPPED:
                continue
            sha = work.source_sha(src_rel, files)
            if sha is None:
                continue
            src, rel = root / src_rel, f"truth/{cid}/{name}.png"
            dst = out / rel
            if name in ("normal_camera", "normal_world"):
                work.add(rel, _key("normal", sha), lambda src=src, dst=dst: _vector_map(
                    src, dst, ("X", "Y", "Z"), (0.5, 0.5, 0.5), (0.5, 0.5, 0.5)))
            elif name.startswith("projector_") and name.endswith("_uv"):
                w, h = proj_size.get(name[len("projector_"):-len("_uv")], (1, 1))
                work.add(rel, _key("uv", w, h, sha), lambda src=src, dst=dst, w=w, h=h: _vector_map(
                    src, dst, ("u", "v"), (1 / w, 1 / h), (0.5 / w, 0.5 / h)))
            elif name == "objects":
                work.add(rel, _key("labels", len(objects), sha),
                         lambda src=src, dst=dst: _labels_map(src, dst, len(objects)))
            elif src_rel.endswith(".png"):
                work.add(rel, _key("mask", sha), lambda src=src, dst=dst: _mask_map(src, dst))
            elif src_rel.endswith(".exr"):
                unit, cmap = _scalar_unit(name)
                used_cmaps.add(cmap)
                work.add(rel, _key("scalar", cmap, sha), lambda src=src, dst=dst, cmap=cmap: _scalar_map(
                    src, dst, cmap))
    for cmap in sorted(used_cmaps):
        rel = f"scale_{cmap}.png"
        work.add(rel, _key("bar", cmap), lambda dst=out / rel, cmap=cmap: _scale_bar(dst, cmap))

    # --- network plot (its sources: cameras, projectors, lights, sampled truth)
    rectified = {cid for cid, c in cam_json.items() if c.get("rectified")}
    plot_cams = []
    for block in blocks:
        first = next((c for c in block["cameras"] if c not in rectified), None)
        if first is not None and first not in plot_cams:
            plot_cams.append(first)
    plot_cams = plot_cams[:6]
    plot_sources = sorted({*(e["file"] for e in manifest["cameras"].values()),
                           *(e["file"] for e in manifest.get("projectors", {}).values()),
                           *(manifest["truth"][c][k] for c in plot_cams for k in ("position", "objects")
                             if k in manifest["truth"].get(c, {}))})
    plane_labels = [i + 1 for i, o in enumerate(scene.get("objects", []) or [])
                    if isinstance(o, dict) and o.get("shape") == "plane"]
    net_key = _key("network", [(r, work.source_sha(r, files)) for r in plot_sources], manifest.get("lights", {}),
                   [(b["id"], b["cameras"]) for b in blocks], plane_labels)

    def plot() -> dict:
        points, labels = _surface_points(root, manifest, plot_cams)
        return _network_plot(out / "network.png", {
            "cameras": cam_json, "blocks": blocks, "projectors": proj_json, "lights": manifest.get("lights", {}),
            "points": points, "labels": labels, "n_objects": len(objects), "plane_labels": plane_labels})

    work.add("network.png", net_key, plot)

    built = work.run()
    cache.save(out)
    page = _page(root, manifest, scene, blocks, cam_json, proj_json, work.meta, files)
    index = out / "index.html"
    io.atomic_write_text(index, page)
    log.info("report %s: %d images made, %d unchanged, in %.2f s", index, built, work.cached,
             time.perf_counter() - t0)
    return index


def _scalar_unit(name: str) -> tuple[str, str]:
    if name in _SCALAR:
        return _SCALAR[name]
    if "coc" in name or "defocus" in name or "blur" in name:
        return ("m" if name.endswith("_m") else "px", "inferno")
    return ("", "cividis")


def _read_scene(root: Path, manifest: dict) -> dict:
    import yaml

    path = root / manifest.get("scene", {}).get("file", "scene.resolved.yaml")
    if not path.exists():
        return {}
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise UserError(f"cannot read the resolved scene: {exc}", file=str(path)) from None
    return data if isinstance(data, dict) else {}


def _blocks(manifest: dict, scene: dict) -> list[dict]:
    """Acquisition blocks in scene order: id, type, cameras (incl. rectified), shots."""
    types = {"cameras": "cameras"}
    order = []
    if scene.get("cameras"):
        order.append("cameras")
    for b in scene.get("acquisition", []) or []:
        if isinstance(b, dict) and "id" in b:
            types[b["id"]] = b.get("type", "?")
            order.append(b["id"])
    by_id: dict[str, dict] = {}

    def get(bid: str) -> dict:
        if bid not in by_id:
            by_id[bid] = {"id": bid, "type": types.get(bid, "?"), "cameras": [], "shots": []}
        return by_id[bid]

    for bid in order:
        get(bid)
    for cid, entry in manifest["cameras"].items():
        get(entry.get("block", "cameras"))["cameras"].append(cid)
    for s in manifest["shots"]:
        b = get(s.get("block", "cameras"))
        b["shots"].append(s)
        if s["camera"] not in b["cameras"]:
            b["cameras"].append(s["camera"])
    return [b for b in by_id.values() if b["cameras"] or b["shots"]]


def _suffix(shot: dict) -> str:
    sid, cam = shot["id"], shot["camera"]
    if sid.startswith(cam + "__"):
        return sid[len(cam) + 2:]
    return "" if sid == cam else sid


def _page(root: Path, manifest: dict, scene: dict, blocks: list[dict], cams: dict, projs: dict,
          meta: dict[str, dict], files: dict[str, str]) -> str:
    name = manifest.get("scene", {}).get("name", root.name)
    parts: list[str] = []
    add = parts.append
    add("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">")
    add(f"<title>{_e(name)} — plasterbench dataset report</title><style>{_CSS}</style></head><body>")
    add(f"<header><h1>{_e(name)}</h1><p>{_e(scene.get('description') or '')}</p></header>")
    sections = [("summary", "Summary"), ("network", "Camera network"), ("gallery", "Shots"),
                ("truth", "Ground truth"), ("tables", "Tables")]
    add("<nav>" + "".join(f'<a href="#{a}">{t}</a>' for a, t in sections) + "</nav><main>")
    if not manifest.get("complete", False):
        add('<p class="warn">This dataset is incomplete (the render was interrupted or is still running); '
            "run the render again to resume.</p>")
    add(_summary(manifest, scene, blocks, cams, projs))
    add('<section id="network"><h2>Camera network</h2>')
    if "network.png" in meta:
        add(_img("network.png", meta["network.png"], "camera network"))
        add('<p class="muted">Cameras as frustums coloured by acquisition block, the projector in black, '
            "point lights as stars, and ground-truth surface "
            "points sampled from the first camera of each block, coloured by object. Rectified cameras "
            "share their original camera's centre and are not drawn.</p>")
    add("</section>")
    add(_gallery(blocks, meta))
    add(_truth_section(manifest, blocks, cams, meta))
    add(_tables(root, manifest, files))
    g = manifest.get("generator", {})
    add(f'<p class="muted">plasterbench {_e(g.get("version", "?"))}, Mitsuba {_e(g.get("mitsuba", "?"))}, '
        f'variant {_e(g.get("variant", "?"))}; scene sha256 {_e(manifest.get("scene", {}).get("sha256", "")[:12])}.'
        "</p></main></body></html>\n")
    return "".join(parts)


def _summary(manifest: dict, scene: dict, blocks: list[dict], cams: dict, projs: dict) -> str:
    g = manifest.get("generator", {})
    shots = manifest["shots"]
    rect = sum(1 for s in shots if s.get("rectified_from"))
    layers = sorted({n for t in manifest.get("truth", {}).values() for n in t})
    render = scene.get("render", {}) or {}
    sc = manifest.get("scene", {})
    rows = [
        ("scene", f"{sc.get('name', '')} (sha256 {sc.get('sha256', '')[:12]})"),
        ("status", "complete" if manifest.get("complete") else "incomplete"),
        ("generator", f"plasterbench {g.get('version', '?')}, Mitsuba {g.get('mitsuba', '?')}, "
                      f"drjit {g.get('drjit', '?')}, variant {g.get('variant', '?')}"),
        ("render", ", ".join(f"{k} {_num(v)}" for k, v in render.items() if not isinstance(v, (dict, list)))),
        ("counts", f"{len(manifest.get('objects', []))} objects, {len(manifest.get('lights', {}))} lights, "
                   f"{len(manifest.get('projectors', {}))} projectors, {len(cams)} cameras, {len(shots)} shots "
                   f"({rect} rectified), {len(manifest.get('pairs', {}) or {})} rectified pairs, "
                   f"{len(manifest.get('files', {}))} files"),
        ("truth layers", ", ".join(layers)),
    ]
    out = ['<section id="summary"><h2>Summary</h2><table><tbody>'
           + "".join(f"<tr><th>{_e(k)}</th><td>{_e(v)}</td></tr>" for k, v in rows) + "</tbody></table>"]
    obj_rows = []
    by_id = {o.get("id"): o for o in scene.get("objects", []) or [] if isinstance(o, dict)}
    for i, oid in enumerate(manifest.get("objects", [])):
        o = by_id.get(oid, {})
        obj_rows.append([str(i + 1), oid, str(o.get("shape", "")), _params(o)])
    out.append("<h3>Objects</h3>" + _table(["label", "id", "shape", "parameters"], obj_rows))
    light_rows = [[lid, li.get("type", ""), _num(li.get("position", "")),
                   _num(li.get("intensity", li.get("radiance", "")))]
                  for lid, li in manifest.get("lights", {}).items()]
    out.append("<h3>Lights</h3>" + _table(["id", "type", "position [m]", "intensity [W/sr] / radiance"], light_rows))
    if projs:
        sproj = {p.get("id"): p for p in scene.get("projectors", []) or [] if isinstance(p, dict)}
        rows = []
        for pid, p in projs.items():
            s = sproj.get(pid, {})
            K = p["K"]
            rows.append([pid, f"{p['width']}×{p['height']}", _num(K[0][0]), _num(p["C"]), str(s.get("pattern", "")),
                         _num(s.get("brightness", ""))])
        out.append("<h3>Projectors</h3>" + _table(["id", "LCD px", "f [px]", "centre C [m]", "pattern",
                                                    "brightness"], rows))
    rows = []
    for b in blocks:
        n_rect = sum(1 for c in b["cameras"] if cams.get(c, {}).get("rectified"))
        rows.append([f'<td><a href="#block-{_e(b["id"])}">{_e(b["id"])}</a></td>', f"<td>{_e(b['type'])}</td>",
                     f'<td class="n">{len(b["cameras"]) - n_rect}' + (f" + {n_rect} rectified" if n_rect else "")
                     + "</td>", f'<td class="n">{len(b["shots"])}</td>'])
    out.append("<h3>Acquisition blocks</h3>" + _table(["block", "type", "cameras", "shots"], rows, raw=True))
    rows = []
    for b in blocks:
        for cid in b["cameras"]:
            c = cams.get(cid)
            if c is None:
                continue
            K = c["K"]
            lens = c.get("lens")
            extra = ""
            if c.get("rectified"):
                r = c["rectified"]
                extra = f"rectified {r.get('role', '')} of pair {r.get('pair', '')} from {r.get('from', '')}"
            if lens:
                extra += (" " if extra else "") + f"thin lens f/{_num(lens.get('f_number'))}, focus " \
                                                  f"{_num(lens.get('focus_distance_m'))} m"
            rows.append([f'<td><a href="#cam-{_e(cid)}">{_e(cid)}</a></td>', f"<td>{_e(b['id'])}</td>",
                         f"<td>{c['width']}×{c['height']}</td>", f'<td class="n">{_num(K[0][0])}</td>',
                         f'<td class="n">{_num(K[0][2])}</td>', f'<td class="n">{_num(K[1][2])}</td>',
                         f"<td>{_e(_num(c['C']))}</td>", f"<td>{_e(extra)}</td>"])
    out.append("<h3>Cameras by block</h3>" + _table(["camera", "block", "size", "fx [px]", "cx", "cy",
                                                     "centre C [m]", ""], rows, raw=True, cls="scroll"))
    out.append("</section>")
    return "".join(out)


def _shot_title(s: dict) -> str:
    p = s.get("projector")
    bits = [s["id"], f"camera {s['camera']}", "lights " + (", ".join(s.get("lights") or []) or "none")]
    if p:
        bits.append(f"projector {p.get('id')} {p.get('pattern')} frame {p.get('frame', p.get('index'))}")
    if s.get("focus_distance") is not None:
        bits.append(f"focus {s['focus_distance']} m")
    if s.get("rectified_from"):
        bits.append(f"rectified from {s['rectified_from']} (pair {s.get('pair')})")
    return "; ".join(str(b) for b in bits)


def _gallery(blocks: list[dict], meta: dict[str, dict]) -> str:
    out = ['<section id="gallery"><h2>Shots by acquisition block</h2>',
           '<p class="muted">Thumbnails of the delivered PNGs (8-bit, area-averaged); each links to the '
           "full 16-bit image. Hover for the lights and projector frame.</p>"]
    for b in blocks:
        shots = b["shots"]
        out.append(f'<h3 id="block-{_e(b["id"])}">{_e(b["id"])} <span class="muted">({_e(b["type"])}, '
                   f'{len(shots)} shots, {len(b["cameras"])} cameras)</span></h3>')
        if not shots:
            continue
        cams = list(dict.fromkeys(s["camera"] for s in shots))
        suffixes = list(dict.fromkeys(_suffix(s) for s in shots))
        # rows by camera, or by frame when there are fewer frames than cameras (a turntable)
        by_frame = len(suffixes) < len(cams)
        groups: dict[str, list[dict]] = {}
        for s in shots:
            groups.setdefault(_suffix(s) if by_frame else s["camera"], []).append(s)
        small = " small" if len(shots) > HUGE_BLOCK else ""
        for label, group in groups.items():
            if len(groups) > 1:
                out.append(f"<h4>{'frame' if by_frame else 'camera'} {_e(label or '(none)')}</h4>")
            out.append(f'<div class="grid{small}">')
            for s in group:
                rel = f"thumbs/{s['id']}.png"
                if rel in meta:
                    inner = (f'<a href="{_e(_rel_link(s["images"]["png"]))}">'
                             f'{_img(rel, meta[rel], s["id"], _shot_title(s))}</a>')
                else:
                    inner = '<span class="muted">image missing</span>'
                out.append(f'<figure id="shot-{_e(s["id"])}">{inner}<figcaption>{_e(s["id"])}</figcaption></figure>')
            out.append("</div>")
    out.append("</section>")
    return "".join(out)


def _caption(name: str) -> str:
    if name in _CAPTIONS:
        return _CAPTIONS[name]
    if name.startswith("shadow_"):
        return f"lit by {name[len('shadow_'):]}"
    if name.startswith("projector_") and name.endswith("_uv"):
        return f"projector {name[len('projector_'):-3]} pixel: R = u/W, G = v/H"
    return name.replace("_", " ")


def _truth_section(manifest: dict, blocks: list[dict], cams: dict, meta: dict[str, dict]) -> str:
    truth = manifest.get("truth", {})
    objects = manifest.get("objects", [])
    out = ['<section id="truth"><h2>Ground truth per camera</h2>',
           '<p class="muted">Sampled at pixel centres (nearest, every k-th pixel for large images). Grey in '
           "the colour maps and normal maps: no surface (or, for projector pixels, not lit). Normals: "
           "RGB = (n + 1)/2. Masks: white = 255. Scale bars give each map's own range.</p>"]
    if objects:
        colours = _label_colours(len(objects))
        out.append('<p class="muted">object labels:' + "".join(
            f'<span class="swatch" style="background:rgb({c[0]},{c[1]},{c[2]})"></span>{_e(o)}'
            for o, c in zip(objects, colours[1:])) + "</p>")
    listed = set()
    for b in blocks:
        ids = [c for c in b["cameras"] if c in truth]
        if not ids:
            continue
        out.append(f"<h3>{_e(b['id'])} <span class=\"muted\">({len(ids)} cameras)</span></h3>")
        for cid in ids:
            listed.add(cid)
            out.append(_camera_truth(cid, cams.get(cid, {}), truth[cid], meta))
    for cid in truth:
        if cid not in listed:
            out.append(_camera_truth(cid, cams.get(cid, {}), truth[cid], meta))
    out.append("</section>")
    return "".join(out)


def _camera_truth(cid: str, cam: dict, layers: dict[str, str], meta: dict[str, dict]) -> str:
    size = f"{cam.get('width', '?')}×{cam.get('height', '?')} px"
    k = _stride(int(cam.get("width", 1)))
    shown = f", shown every {k} px" if k > 1 else ""
    out = [f'<div class="cam" id="cam-{_e(cid)}"><h4>{_e(cid)} <span class="muted">{size}{shown}</span></h4>',
           '<div class="grid">']
    for name in sorted(layers, key=_layer_sort):
        rel = f"truth/{cid}/{name}.png"
        m = meta.get(rel)
        if m is None:
            continue
        cap = _caption(name)
        bar = ""
        if "min" in m:
            unit, cmap = _scalar_unit(name)
            u = f" {unit}" if unit else ""
            bm = meta.get(f"scale_{cmap}.png")
            if m["min"] is None:
                cap += " (no surface)"
            elif bm:
                ticks = [m["min"], (m["min"] + m["max"]) / 2, m["max"]] if m["width"] >= 150 else [m["min"], m["max"]]
                bar = (f'<img class="bar" src="scale_{cmap}.png" width="{m["width"]}" height="10" '
                       f'alt="{cmap} scale, {_num(m["min"])} to {_num(m["max"])}{_e(u)}">'
                       '<div class="ticks">' + "".join(f"<span>{_num(t)}</span>" for t in ticks) + "</div>")
            cap += f" [{unit}]" if unit else ""
        out.append(f'<figure><a href="{_e(_rel_link(layers[name]))}">{_img(rel, m, f"{cid} {name}")}</a>{bar}'
                   f'<figcaption style="max-width:{m["width"]}px">{_e(cap)}</figcaption></figure>')
    out.append("</div></div>")
    return "".join(out)


def _tables(root: Path, manifest: dict, files: dict[str, str]) -> str:
    out = ['<section id="tables"><h2>Tables</h2>']
    pairs = manifest.get("pairs") or {}
    if pairs:
        rows = [[n, p.get("block", ""), p.get("axis", ""), p.get("cam0", ""), p.get("cam1", ""),
                 " → ".join(p.get("from", [])), _num(p.get("baseline")), _num(p.get("doffs"))]
                for n, p in pairs.items()]
        out.append("<h3>Rectified pairs</h3>" + _table(
            ["pair", "block", "axis", "cam0", "cam1", "from", "baseline [m]", "doffs [px]"], rows))
        first = next(iter(pairs.values()))
        if first.get("disparity"):
            out.append(f'<p class="muted">{_e(first["disparity"])}</p>')
    rels = sorted(rel for rel in files if rel.startswith("tables/"))
    for rel in rels:
        path = root / rel
        if not path.exists():
            continue
        if rel.endswith(".csv"):
            out.append(_csv_table(path, rel))
        elif rel.endswith(".txt"):
            out.append(f"<h3>{_e(rel)}</h3><pre>{_e(path.read_text(encoding='utf-8'))}</pre>")
        elif rel.endswith(".json") and not (root / (rel[:-5] + ".csv")).exists():
            out.append(_json_summary(path, rel))
    phot = sorted(rel for rel in files if rel.startswith("photometric/") and rel.endswith(".json"))
    if phot:
        out.append('<h3 id="photometric">Photometric sets</h3>')
    for rel in phot:
        path = root / rel
        if path.exists():
            out.append(_photometric(path, rel))
    if not pairs and not rels and not phot:
        out.append('<p class="muted">This dataset has no pair, sweep or photometric tables.</p>')
    out.append("</section>")
    return "".join(out)


def _csv_table(path: Path, rel: str) -> str:
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    if not rows:
        return f"<h3>{_e(rel)}</h3><p class='muted'>empty</p>"
    header, body = rows[0], rows[1:]
    units, bins = {}, []
    js = path.with_suffix(".json")
    if js.exists():
        try:
            data = io.read_json(js)
            units, bins = data.get("units", {}), data.get("bins", [])
        except (OSError, ValueError):
            pass
    head = [_with_unit(h, units.get(h)) for h in header]
    cells = [[_cell(c) for c in r] for r in body]
    out = [f'<h3>{_e(rel)} <span class="muted">({len(body)} rows; <a href="../{_e(rel)}">CSV</a>)</span></h3>',
           _table(head, cells, raw=True, cls="scroll")]
    for b in bins:
        try:
            header = [f"{b['angle']} angle \\ {b['ratio']} B/H", *b["ratio_bins"]]
            rows = [[lab, *(str(c) for c in row)] for lab, row in zip(b["angle_bins_deg"], b["counts"])]
        except (KeyError, TypeError):
            continue
        note = f" ({b['unbinned']} unbinned)" if b.get("unbinned") else ""
        out.append(f'<div style="display:inline-block;margin-right:16px;vertical-align:top">'
                   f'<span class="muted">pairs per bin{_e(note)}</span>{_table(header, rows)}</div>')
    return "".join(out)


def _with_unit(name: str, unit: str | None) -> str:
    """``sigma_z_m`` stays as it is (the unit is in the name), ``gsd_m`` with m/px gets ``[m/px]``."""
    if not unit or unit == "1":
        return name
    if name.endswith("_" + unit.split()[0]):
        return name
    return f"{name} [{unit}]"


def _json_summary(path: Path, rel: str) -> str:
    try:
        data = io.read_json(path)
    except (OSError, ValueError):
        return ""
    if isinstance(data, dict):
        rows = [[k, json.dumps(v) if isinstance(v, (dict, list)) else _num(v)] for k, v in data.items()]
        return f"<h3>{_e(rel)}</h3>" + _table(["key", "value"], rows)
    return f"<h3>{_e(rel)}</h3><pre>{_e(json.dumps(data, indent=1)[:4000])}</pre>"


def _photometric(path: Path, rel: str) -> str:
    try:
        data = io.read_json(path)
    except (OSError, ValueError):
        return ""
    rows = [[r.get("shot", ""), r.get("light", ""), _num(r.get("position")), _num(r.get("direction")),
             _num(r.get("direction_camera")), _num(r.get("distance")), _num(r.get("intensity"))]
            for r in data.get("images", [])]
    out = [f'<h4>{_e(rel)}: camera {_e(data.get("camera", ""))}, target {_e(_num(data.get("target")))}, '
           f'ambient {_e(", ".join(data.get("ambient", [])) or "none")}</h4>',
           _table(["shot", "light", "position [m]", "direction (world)", "direction (camera)", "distance [m]",
                   "intensity [W/sr]"], rows)]
    conv = data.get("conventions") or {}
    if conv:
        out.append("<ul class=\"muted\">" + "".join(f"<li>{_e(k)}: {_e(v)}</li>" for k, v in conv.items()) + "</ul>")
    return "".join(out)


__all__ = ["write_report", "REPORT_DIR"]

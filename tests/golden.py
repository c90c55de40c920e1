"""Golden renders: exact pins on the machine that took them, file summaries on any other.

``tests/data/golden_renders.json`` holds, per shipped scene, the sha256 of every file of its
small render (and the benchmark's exports) *and* a summary of each file's content, with the
fingerprint of the machine and libraries that took them.

- Same fingerprint (the pins' machine: same CPU model and ISA flags, same numpy, OpenCV,
  OpenEXR, Mitsuba, drjit): every file must equal its sha256 — a code move or refactor must not
  change a byte.
- Another fingerprint: bytes are not comparable (measured: a fresh clone on an AMD EPYC with
  numpy 2.4.6 / OpenCV 5.1 / OpenEXR 3.5.3 differed from the Intel machine's pins in 2,153 of
  3,144 files — float last bits of the LLVM JIT for the CPU and of numpy's SIMD sin/cos, and
  the deflate bytes of EXR/PNG). Then the file names must be the same and every file whose
  bytes differ must match its summary within the tolerances below: that catches a wrong image,
  a missing object, a moved principal point by pixels, an export written in another layout —
  not a last-bit change.

Summaries (``summarise``):

- images and arrays (EXR, PNG, JPEG, PFM, NPY, PLY vertex properties): per channel the shape,
  the fraction of finite values, the mean and 3×3 tile means of the finite values;
- text (JSON, YAML, CSV, TXT, YML): line count, count/mean/mean-abs of the numbers in it, and
  the sha256 of its vocabulary (the set of its words with numbers and hex digests removed).

Tolerances (``compare``): tile and global means within 1e-2 × (1 + |value|) of the file's scale,
finite fractions within 0.01, line and number counts within 1 % (a silhouette pixel may flip
between hit and miss on another CPU), number means within 1e-3 relative.
"""

from __future__ import annotations

import hashlib
import json
import platform
import re
from pathlib import Path

import numpy as np

from generator import io

TILES = 3
# An image/array file: tile and global means agree within REL × (1 + |v|) × the file's scale.
REL = 1e-2
FINITE_ABS = 0.01
COUNT_REL = 0.01
MEAN_REL = 1e-3

_NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")
_HEX = re.compile(r"\b[0-9a-f]{16,}\b")
_TEXT = {".json", ".yaml", ".yml", ".csv", ".txt"}


def fingerprint(variant: str) -> dict:
    """What the bytes of a render depend on beyond the code: renderer variant, CPU, libraries."""
    import cv2
    import drjit
    import mitsuba
    import OpenEXR
    from zlib_ng import zlib_ng

    cpu = platform.machine()
    flags: list[str] = []
    try:
        info = Path("/proc/cpuinfo").read_text()
        model = re.search(r"model name\s*:\s*(.*)", info)
        cpu += " " + (model.group(1).strip() if model else "")
        found = re.search(r"flags\s*:\s*(.*)", info)
        wanted = ("avx512f", "avx512vl", "avx2", "fma", "sse4_2")
        flags = [f for f in wanted if found and f in found.group(1).split()]
    except OSError:
        pass
    return {"variant": variant, "cpu": cpu, "isa": flags, "numpy": np.__version__, "opencv": cv2.__version__,
            "openexr": getattr(OpenEXR, "__version__", "?"), "zlib-ng": zlib_ng.ZLIBNG_VERSION,
            "mitsuba": mitsuba.__version__,
            "drjit": drjit.__version__}


def _channels(path: Path) -> dict[str, np.ndarray]:
    suffix = path.suffix.lower()
    if suffix == ".exr":
        return io.read_exr(path)
    if suffix in (".png", ".jpg", ".jpeg"):
        import cv2

        a = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if a is None:
            raise ValueError(f"{path}: not an image OpenCV reads")
    elif suffix == ".pfm":
        a = io.read_pfm(path)
    elif suffix == ".npy":
        a = np.load(path)
    elif suffix == ".ply":
        return _ply_vertices(path)
    else:
        return {"bytes": np.frombuffer(path.read_bytes(), np.uint8)}
    a = np.asarray(a)
    if a.ndim == 3:
        return {f"c{i}": a[..., i] for i in range(a.shape[2])}
    return {"c0": a}


def _ply_vertices(path: Path) -> dict[str, np.ndarray]:
    """The vertex properties of a binary or ASCII PLY (a small reader: the project writes them)."""
    import trimesh

    mesh = trimesh.load(str(path), process=False)
    out = {"xyz": np.asarray(mesh.vertices, float)}
    faces = getattr(mesh, "faces", None)
    if faces is not None and len(faces):
        out["faces"] = np.asarray(faces, float)
    return out


def _array_summary(a: np.ndarray) -> dict:
    a = np.asarray(a, dtype=np.float64)
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim > 2:
        a = a.reshape(a.shape[0], -1)
    finite = np.isfinite(a)
    rows = np.array_split(np.arange(a.shape[0]), min(TILES, max(a.shape[0], 1)))
    cols = np.array_split(np.arange(a.shape[1]), min(TILES, max(a.shape[1], 1)))
    tiles = []
    for r in rows:
        for c in cols:
            block, ok = a[np.ix_(r, c)], finite[np.ix_(r, c)]
            tiles.append(float(block[ok].mean()) if ok.any() else None)
    return {"shape": list(a.shape), "finite": float(finite.mean()) if a.size else 1.0,
            "mean": float(a[finite].mean()) if finite.any() else None, "tiles": tiles}


def _text_summary(text: str) -> dict:
    numbers = np.array([float(m) for m in _NUMBER.findall(_HEX.sub(" ", text))], dtype=np.float64)
    words = sorted(set(_NUMBER.sub(" ", _HEX.sub(" ", text)).split()))
    return {"lines": text.count("\n"), "numbers": int(numbers.size),
            "mean": float(numbers.mean()) if numbers.size else 0.0,
            "absmean": float(np.abs(numbers).mean()) if numbers.size else 0.0,
            "vocabulary": hashlib.sha256("\n".join(words).encode()).hexdigest()}


def summarise(path: Path) -> dict:
    """A machine-independent summary of one file's content (module docstring)."""
    if path.name == "plasterbench_export.json":  # without its absolute dataset path (as its pin)
        info = json.loads(path.read_text())
        info.pop("dataset", None)
        return {"text": _text_summary(json.dumps(info, sort_keys=True, indent=1))}
    if path.suffix.lower() in _TEXT:
        return {"text": _text_summary(path.read_text(errors="replace"))}
    return {"arrays": {name: _array_summary(a) for name, a in _channels(path).items()}}


def _close(a, b, scale: float, rel: float) -> bool:
    if a is None or b is None:
        return a is b
    return abs(a - b) <= rel * (1.0 + abs(b)) * scale


def _count_close(a: int, b: int) -> bool:
    return abs(a - b) <= max(2, COUNT_REL * abs(b))


def compare(got: dict, expected: dict) -> str | None:
    """None when ``got`` matches ``expected`` within the tolerances; else what differs."""
    if set(got) != set(expected):
        return f"kind {sorted(got)} != {sorted(expected)}"
    if "text" in got:
        g, e = got["text"], expected["text"]
        if g["vocabulary"] != e["vocabulary"]:
            return "its words differ"
        for key in ("lines", "numbers"):
            if not _count_close(g[key], e[key]):
                return f"{key} {g[key]} != {e[key]}"
        scale = max(abs(e["absmean"]), 1e-12)
        for key in ("mean", "absmean"):
            if abs(g[key] - e[key]) > MEAN_REL * scale:
                return f"mean of its numbers {g[key]:.9g} != {e[key]:.9g}"
        return None
    g_arrays, e_arrays = _resolved(got["arrays"]), _resolved(expected["arrays"])
    if set(g_arrays) != set(e_arrays):
        return f"channels {sorted(g_arrays)} != {sorted(e_arrays)}"
    for name, e in e_arrays.items():
        g = g_arrays[name]
        if g["shape"] != e["shape"] and not (name in ("xyz", "faces", "bytes")
                                             and _count_close(g["shape"][0], e["shape"][0])):
            return f"{name}: shape {g['shape']} != {e['shape']}"
        if abs(g["finite"] - e["finite"]) > FINITE_ABS:
            return f"{name}: finite fraction {g['finite']:.4f} != {e['finite']:.4f}"
        values = [v for v in (e["mean"], *e["tiles"]) if v is not None]
        scale = max([abs(v) for v in values] + [1e-12])
        pairs = [("mean", g["mean"], e["mean"])] + [(f"tile {i}", a, b)
                                                      for i, (a, b) in enumerate(zip(g["tiles"], e["tiles"]))]
        for what, a, b in pairs:
            if name == "bytes":
                break  # an unknown binary: its length only
            if not _close(a, b, scale, REL):
                return f"{name}: {what} {a} != {b} (scale {scale:.3g})"
    return None


def summaries(root: Path) -> dict[str, dict]:
    return {p.relative_to(root).as_posix(): summarise(p) for p in sorted(root.rglob("*")) if p.is_file()}


def round_summary(summary: dict, digits: int = 4) -> dict:
    """The summary with floats to ``digits`` significant digits (the tolerances are 1e-2 and 1e-3
    relative) and a channel equal to an earlier one written as ``"=<name>"`` (grey renders have
    R = G = B): a pin file under 2 MB."""
    def r(v):
        if isinstance(v, float):
            return float(f"{v:.{digits}g}")
        if isinstance(v, dict):
            return {k: r(x) for k, x in v.items()}
        if isinstance(v, list):
            return [r(x) for x in v]
        return v
    out = r(summary)
    arrays = out.get("arrays")
    if arrays:
        seen: dict[str, str] = {}
        for name in list(arrays):
            key = json.dumps(arrays[name], sort_keys=True)
            if key in seen:
                arrays[name] = "=" + seen[key]
            else:
                seen[key] = name
    return out


def _resolved(arrays: dict) -> dict:
    return {k: arrays[v[1:]] if isinstance(v, str) else v for k, v in arrays.items()}


def dumps(pins: dict) -> str:
    """The pin file's text: one line per file (diffs stay readable; the file stays small)."""
    lines = ["{"]
    for i, (name, entry) in enumerate(sorted(pins.items())):
        lines.append(f"  {json.dumps(name)}: {{")
        lines.append(f'    "variant": {json.dumps(entry["variant"])},')
        lines.append(f'    "machine": {json.dumps(entry.get("machine"), sort_keys=True)},')
        for key in ("files", "summaries"):
            items = sorted(entry.get(key, {}).items())
            lines.append(f'    "{key}": {{')
            lines += [f"      {json.dumps(k)}: {json.dumps(v, sort_keys=True, separators=(',', ':'))}"
                      + ("," if j < len(items) - 1 else "") for j, (k, v) in enumerate(items)]
            lines.append("    }" + ("," if key == "files" else ""))
        lines.append("  }" + ("," if i < len(pins) - 1 else ""))
    lines.append("}")
    return "\n".join(lines) + "\n"

"""File writers and readers: EXR, PNG, JSON, YAML — every write atomic (temp file + rename).

A file is first written under a temporary name in the same folder (``.<name>.tmp-<pid>``),
flushed to disk, then renamed over the target, so that a crash leaves either the old file or
the new one, never half of one.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np

TMP_MARK = ".tmp-"


def _tmp_path(path: Path) -> Path:
    return path.with_name(f".{path.name}{TMP_MARK}{os.getpid()}{path.suffix}")


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically; a file that already holds exactly ``data`` is left
    untouched (so a re-run that changes nothing rewrites nothing)."""
    path = Path(path)
    try:
        if path.stat().st_size == len(data) and path.read_bytes() == data:
            return
    except OSError:
        pass
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = _tmp_path(path)
    try:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def atomic_write_text(path: str | Path, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))


def write_json(path: str | Path, data) -> None:
    """JSON with sorted keys and a final newline (byte-stable for equal content)."""
    atomic_write_text(path, json.dumps(data, indent=2, sort_keys=True, allow_nan=False) + "\n")


def read_json(path: str | Path):
    return json.loads(Path(path).read_text(encoding="utf-8"))


def sha256_file(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


# --------------------------------------------------------------------------------------------
# OpenEXR


def write_exr(path: str | Path, channels: dict[str, np.ndarray]) -> None:
    """Write float32 channels to an OpenEXR file (ZIP, lossless), atomically.

    Parameters
    ----------
    channels : {name: (H, W) array}
        One 2-D array per channel, e.g. ``{"Z": depth}`` or ``{"R": r, "G": g, "B": b}``.
    """
    import OpenEXR

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = {name: np.ascontiguousarray(a, dtype=np.float32) for name, a in channels.items()}
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    tmp = _tmp_path(path)
    try:
        with OpenEXR.File(header, data) as f:
            f.write(str(tmp))
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_exr_rgb(path: str | Path, rgb: np.ndarray) -> None:
    """(H, W, 3) float32 linear RGB → channels R, G, B."""
    write_exr(path, {"R": rgb[..., 0], "G": rgb[..., 1], "B": rgb[..., 2]})


def write_exr_xyz(path: str | Path, xyz: np.ndarray) -> None:
    """(H, W, 3) float32 vectors → channels X, Y, Z."""
    write_exr(path, {"X": xyz[..., 0], "Y": xyz[..., 1], "Z": xyz[..., 2]})


def read_exr(path: str | Path) -> dict[str, np.ndarray]:
    """All channels of an EXR file as {name: (H, W) float32} (multi-channel groups split)."""
    import OpenEXR

    out = {}
    with OpenEXR.File(str(path), separate_channels=True) as f:
        for name, channel in f.channels().items():
            out[name] = np.array(channel.pixels)
    return out


# --------------------------------------------------------------------------------------------
# PNG (OpenCV: the common readers/writers with 16-bit RGB support)


def encode_png(image: np.ndarray) -> bytes:
    """(H, W) or (H, W, 3) uint8/uint16 RGB → PNG bytes (deterministic for equal input)."""
    import cv2

    if image.dtype not in (np.uint8, np.uint16):
        raise TypeError(f"PNG needs uint8 or uint16, got {image.dtype}")
    if image.ndim == 3:
        image = image[..., ::-1]  # OpenCV stores BGR
    ok, buf = cv2.imencode(".png", np.ascontiguousarray(image), [cv2.IMWRITE_PNG_COMPRESSION, 1])
    if not ok:  # pragma: no cover - OpenCV refuses only invalid arrays
        raise OSError("PNG encoding failed")
    return buf.tobytes()


def write_png(path: str | Path, image: np.ndarray) -> None:
    atomic_write_bytes(path, encode_png(image))


def read_png(path: str | Path) -> np.ndarray:
    """PNG → (H, W) or (H, W, 3) RGB array in its stored bit depth."""
    import cv2

    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise OSError(f"cannot read PNG {path}")
    if image.ndim == 3:
        image = image[..., ::-1].copy()
    return image

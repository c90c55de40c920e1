"""File writers and readers: EXR, PNG, PFM, PLY, JSON — every write atomic (temp file + rename).

A file is first written under a temporary name in the same folder (``.<name>.tmp-<pid>``),
flushed to disk, then renamed over the target, so that a crash leaves either the old file or
the new one, never half of one. One writer per format: the dataset, the exports, the report
and the evaluator all write through these.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import zlib
from pathlib import Path

import numpy as np
import OpenEXR

from generator.errors import UserError

TMP_MARK = ".tmp-"


def _tmp_path(path: Path) -> Path:
    return path.with_name(f".{path.name}{TMP_MARK}{os.getpid()}{path.suffix}")


def atomic_write_bytes(path: str | Path, data: bytes, durable: bool = True) -> None:
    """Write ``data`` to ``path`` atomically; a file that already holds exactly ``data`` is left
    untouched (so a re-run that changes nothing rewrites nothing).

    ``durable=False`` skips the fsync before the rename: for derived files (the report) that are
    rebuilt from the dataset whenever they are missing, a crash may lose them but never leaves
    half of one under the final name."""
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
            if durable:
                f.flush()
                os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def link_or_copy(src: str | Path, dst: str | Path) -> None:
    """Make ``dst`` hold the file ``src`` atomically: a hard link (the same bytes, no space
    taken), or a copy where the file system cannot link (another device, no hard links).
    Sharing one inode is safe because every writer here replaces files, never edits them."""
    src, dst = Path(src), Path(dst)
    dst.parent.mkdir(parents=True, exist_ok=True)
    tmp = _tmp_path(dst)
    try:
        try:
            os.link(src, tmp)
        except OSError:
            shutil.copyfile(src, tmp)
        os.replace(tmp, dst)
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


def read_bytes(path: str | Path) -> bytes:
    """The file's bytes; a missing or unreadable file is a UserError naming it."""
    path = Path(path)
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise UserError("file not found", file=str(path)) from None
    except IsADirectoryError:
        raise UserError("expected a file, got a folder", file=str(path)) from None
    except OSError as exc:
        raise UserError(f"cannot read the file: {exc.strerror or exc}", file=str(path)) from None


def sha256_file(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


# --------------------------------------------------------------------------------------------
# OpenEXR

# The compression of every EXR the project writes: lossless for float32 and readable by every
# OpenEXR (OpenCV's bundled 2.x included).
EXR_COMPRESSION_NAME = "ZIP"
EXR_COMPRESSION = getattr(OpenEXR, f"{EXR_COMPRESSION_NAME}_COMPRESSION")

# ZIP compresses blocks of 16 scan lines (ZIPS: one). The deflate streams of the EXRs and PNGs
# come from zlib-ng: standard zlib streams (RFC 1950), which every reader inflates, the same
# bytes for the same input with one zlib-ng version on one CPU (the golden test's fingerprint).
# Its levels, chosen by measurement on one 1360×904 camera's files (a one-off comparison;
# bench/bench_overhead.py prints both writers beside OpenEXR's and OpenCV's): level 1 for the
# EXRs' float blocks (level 2 took 1.7× the time for 11 % fewer bytes), level 2 for the PNGs'
# rows (level 1 wrote half as many bytes again).
EXR_ZIP_LINES = 16
EXR_DEFLATE_LEVEL = 1
PNG_DEFLATE_LEVEL = 2


def _deflate(data, level: int) -> bytes:
    """A zlib stream of ``data`` from zlib-ng at ``level``: a third to a half of zlib level 1's
    time on this project's EXR blocks and PNG rows. Not ISA-L's deflate, which was faster still
    but not deterministic: the same block of a benchmark image came out 6,264 or 6,266 bytes long
    from one run to the next (inflating to the same bytes)."""
    from zlib_ng import zlib_ng  # lazy: only the writers need it

    return zlib_ng.compress(data, level)


def _exr_attribute(name: str, kind: str, value: bytes) -> bytes:
    return name.encode() + b"\0" + kind.encode() + b"\0" + len(value).to_bytes(4, "little") + value


def _exr_header(names: list[str], width: int, height: int) -> bytes:
    """The header OpenEXR's Python binding writes for a scanline ZIP image of float32 channels
    (the same attributes in the same order; OpenEXR File Layout, "Header")."""
    chlist = b"".join(n.encode() + b"\0" + (2).to_bytes(4, "little") + bytes(4) + (1).to_bytes(4, "little") * 2
                      for n in names) + b"\0"  # FLOAT, pLinear 0 + 3 reserved bytes, x/y sampling 1
    box = np.array([0, 0, width - 1, height - 1], "<i4").tobytes()
    return (b"v/1\x01" + (2).to_bytes(4, "little")  # magic, version 2, single-part scanline
            + _exr_attribute("channels", "chlist", chlist)
            + _exr_attribute("compression", "compression", bytes([3]))  # ZIP_COMPRESSION
            + _exr_attribute("dataWindow", "box2i", box) + _exr_attribute("displayWindow", "box2i", box)
            + _exr_attribute("lineOrder", "lineOrder", bytes([0]))  # INCREASING_Y
            + _exr_attribute("pixelAspectRatio", "float", np.float32(1.0).tobytes())
            + _exr_attribute("screenWindowCenter", "v2f", np.zeros(2, "<f4").tobytes())
            + _exr_attribute("screenWindowWidth", "float", np.float32(1.0).tobytes())
            + _exr_attribute("type", "string", b"scanlineimage") + b"\0")


def encode_exr(channels: dict[str, np.ndarray]) -> bytes:
    """The bytes of a scanline, ZIP-compressed OpenEXR file of float32 channels (lossless).

    Written here rather than by OpenEXR's Python binding, which cannot set ZIP's deflate level
    (bench/bench_overhead.py): each block of EXR_ZIP_LINES scan lines holds, line by line, each
    channel's pixels in name order (little-endian float32), its bytes split into the even and the
    odd ones, delta-coded (+128, mod 256), then deflated (:func:`_deflate`); a block that would
    not shrink is stored raw — OpenEXR's ZIP compressor step by step (ImfZip.cpp), so readers
    take the files as any ZIP EXR: tests/test_io.py reads them back with OpenEXR bit for bit
    (tests/test_overhead.py with OpenCV where its build has OpenEXR; OpenCV 4.14's OpenEXR 2.3 and
    imageio 2.39 through it gave the same bits, a one-off check).
    """
    names = sorted(channels)  # OpenEXR keeps channels in name order
    arrays = [np.asarray(channels[n], dtype="<f4") for n in names]
    height, width = arrays[0].shape
    if any(a.shape != (height, width) for a in arrays):
        raise ValueError(f"EXR channels must share one (H, W) shape, got {[a.shape for a in arrays]}")
    header = _exr_header(names, width, height)
    blocks = []
    for y in range(0, height, EXR_ZIP_LINES):
        raw = np.stack([a[y : y + EXR_ZIP_LINES] for a in arrays], axis=1).view(np.uint8).reshape(-1)
        half = len(raw) // 2  # float32 blocks: always an even count
        split = np.empty_like(raw)
        split[:half], split[half:] = raw[0::2], raw[1::2]
        coded = np.empty_like(split)
        coded[0] = split[0]
        np.subtract(split[1:], split[:-1], out=coded[1:])  # uint8: mod 256
        coded[1:] += 128
        packed = _deflate(coded, EXR_DEFLATE_LEVEL)
        data = packed if len(packed) < len(raw) else raw.tobytes()
        blocks.append(np.array([y, len(data)], "<i4").tobytes() + data)
    start = len(header) + 8 * len(blocks)
    offsets = start + np.concatenate([[0], np.cumsum([len(b) for b in blocks[:-1]], dtype=np.int64)])
    return header + offsets.astype("<u8").tobytes() + b"".join(blocks)


def write_exr(path: str | Path, channels: dict[str, np.ndarray], compression=None) -> None:
    """Write float32 channels to an OpenEXR file (lossless), atomically.

    Parameters
    ----------
    channels : {name: (H, W) array}
        One 2-D array per channel, e.g. ``{"Z": depth}`` or ``{"R": r, "G": g, "B": b}``.
    compression : None (the dataset's: :func:`encode_exr`, ZIP), or an ``OpenEXR.*_COMPRESSION``
        written by OpenEXR's own writer (bench/bench_overhead.py times them against each other).
    """
    path = Path(path)
    if compression is None:
        atomic_write_bytes(path, encode_exr(channels))
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    data = {name: np.ascontiguousarray(a, dtype=np.float32) for name, a in channels.items()}
    header = {"compression": compression, "type": OpenEXR.scanlineimage}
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


def write_exr_rgb(path: str | Path, rgb: np.ndarray, compression=None) -> None:
    """(H, W, 3) float32 linear RGB → channels R, G, B."""
    write_exr(path, {"R": rgb[..., 0], "G": rgb[..., 1], "B": rgb[..., 2]}, compression)


def write_exr_xyz(path: str | Path, xyz: np.ndarray) -> None:
    """(H, W, 3) float32 vectors → channels X, Y, Z."""
    write_exr(path, {"X": xyz[..., 0], "Y": xyz[..., 1], "Z": xyz[..., 2]})


def read_exr(path: str | Path) -> dict[str, np.ndarray]:
    """All channels of an EXR file as {name: (H, W) float32} (multi-channel groups split)."""
    out = {}
    with OpenEXR.File(str(path), separate_channels=True) as f:
        for name, channel in f.channels().items():
            out[name] = np.array(channel.pixels)
    return out


# --------------------------------------------------------------------------------------------
# PNG (written here, read with OpenCV: the common reader with 16-bit RGB support)


def _png_rows(image: np.ndarray) -> tuple[np.ndarray, int]:
    """((H, W·C·bytes) uint8 rows, bytes per pixel): the samples big-endian, as PNG stores them."""
    rows = np.ascontiguousarray(image, dtype=">u2" if image.dtype == np.uint16 else np.uint8)
    bpp = rows.itemsize * (1 if rows.ndim == 2 else rows.shape[2])
    return rows.reshape(rows.shape[0], -1).view(np.uint8), bpp


def _png_filtered(rows: np.ndarray, bpp: int, kind: int) -> np.ndarray:
    """(H, 1 + row bytes) uint8: each row's filter type byte, then the row under filter ``kind``
    (PNG 1.2, section 6: 0 None, 1 Sub — each byte less the one ``bpp`` bytes before, mod 256)."""
    out = np.empty((rows.shape[0], rows.shape[1] + 1), np.uint8)
    out[:, 0] = kind
    if kind == 0:
        out[:, 1:] = rows
    else:
        out[:, 1 : 1 + bpp] = rows[:, :bpp]
        np.subtract(rows[:, bpp:], rows[:, :-bpp], out=out[:, 1 + bpp :])
    return out


def encode_png(image: np.ndarray, significant_bits: int | None = None) -> bytes:
    """(H, W) or (H, W, 3) uint8/uint16 grey or RGB → PNG bytes (deterministic for equal input).

    Encoded here (PNG 1.2; tests/test_io.py reads the files back with OpenCV and Pillow): every
    row under the Sub filter — an 8-bit grey image (masks, labels) also under None, keeping the
    shorter stream — then one IDAT deflated by zlib-ng (:func:`_deflate`). The same pixels as
    OpenCV's encoder (libpng, zlib level 1) in less of its time and bytes (bench/bench_overhead.py
    prints both).
    ``significant_bits``: the bits per sample that carry the value when fewer than the container's
    (a 12- or 14-bit code left-aligned in 16 bits): an ``sBIT`` chunk saying so follows IHDR (PNG
    1.2, section 4.2.6); the pixels are unchanged. None, or the container's depth: no chunk.
    """
    if image.dtype not in (np.uint8, np.uint16):
        raise TypeError(f"PNG needs uint8 or uint16, got {image.dtype}")
    if not (image.ndim == 2 or (image.ndim == 3 and image.shape[2] == 3)) or 0 in image.shape[:2]:
        raise ValueError(f"PNG needs a non-empty (H, W) or (H, W, 3) image, got shape {image.shape}")
    depth = 8 * image.dtype.itemsize
    if significant_bits is not None and not 1 <= significant_bits <= depth:
        raise ValueError(f"significant_bits must be within 1..{depth} for {image.dtype}, got {significant_bits}")
    channels = 1 if image.ndim == 2 else 3
    rows, bpp = _png_rows(image)
    idat = _deflate(_png_filtered(rows, bpp, 1), PNG_DEFLATE_LEVEL)
    if channels == 1 and depth == 8:
        plain = _deflate(_png_filtered(rows, bpp, 0), PNG_DEFLATE_LEVEL)
        idat = plain if len(plain) < len(idat) else idat
    height, width = image.shape[:2]
    ihdr = width.to_bytes(4, "big") + height.to_bytes(4, "big") + bytes([depth, 0 if channels == 1 else 2, 0, 0, 0])
    sbit = b"" if significant_bits is None or significant_bits == depth else png_chunk(
        b"sBIT", bytes([significant_bits] * channels))
    return b"\x89PNG\r\n\x1a\n" + png_chunk(b"IHDR", ihdr) + sbit + png_chunk(b"IDAT", idat) + png_chunk(b"IEND", b"")


def png_chunk(kind: bytes, payload: bytes) -> bytes:
    """One PNG chunk: length (4 bytes, big-endian), type, data, CRC-32 of type and data."""
    return len(payload).to_bytes(4, "big") + kind + payload + zlib.crc32(kind + payload).to_bytes(4, "big")


def write_png(path: str | Path, image: np.ndarray, durable: bool = True, significant_bits: int | None = None) -> None:
    """:func:`encode_png` written with :func:`atomic_write_bytes`."""
    atomic_write_bytes(path, encode_png(image, significant_bits), durable)


def read_png(path: str | Path) -> np.ndarray:
    """PNG → (H, W) or (H, W, 3) RGB array in its stored bit depth."""
    import cv2  # lazy: OpenCV takes ~16 ms to import; `plasterbench --help` loads io (export) but no PNG

    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise OSError(f"cannot read PNG {path}")
    if image.ndim == 3:
        image = image[..., ::-1].copy()
    return image


# --------------------------------------------------------------------------------------------
# PFM (../shared/FORMATS.md): "Pf" (1 channel) or "PF" (3), "W H", then a scale whose sign gives
# the byte order (negative: little-endian); float32 rows stored bottom-to-top

_PFM_HEADER = re.compile(rb"^(PF|Pf)\s+(\d+)\s+(\d+)\s+([-+]?[0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)(\s)")


def read_pfm(path: str | Path) -> np.ndarray:
    """Read a PFM file; a malformed one is a UserError naming it.

    Returns
    -------
    (H, W) float32 for ``Pf``, (H, W, 3) float32 for ``PF``; row 0 is the top of the image.
    """
    path = Path(path)
    data = read_bytes(path)
    m = _PFM_HEADER.match(data)
    if not m:
        raise UserError("not a PFM file: expected a header 'Pf' or 'PF', 'WIDTH HEIGHT', 'SCALE'", file=str(path))
    channels = 3 if m.group(1) == b"PF" else 1
    width, height = int(m.group(2)), int(m.group(3))
    scale = float(m.group(4))
    if scale == 0.0 or width < 1 or height < 1:
        raise UserError(f"invalid PFM header: size {width}×{height}, scale {scale} (scale must be non-zero)",
                        file=str(path))
    offset = m.end()
    if m.group(5) == b"\r" and data[offset : offset + 1] == b"\n":  # a header written with CRLF line ends
        offset += 1
    need = width * height * channels * 4
    raster = data[offset:]
    if len(raster) != need:
        raise UserError(f"PFM raster has {len(raster)} bytes, expected {need} ({width}×{height}×{channels} "
                        "float32)", file=str(path))
    dtype = "<f4" if scale < 0 else ">f4"
    array = np.frombuffer(raster, dtype=dtype).astype(np.float32).reshape(height, width, channels)
    array = np.ascontiguousarray(array[::-1])  # stored bottom-to-top
    return array[..., 0] if channels == 1 else array


def write_pfm(path: str | Path, array: np.ndarray, little_endian: bool = True) -> None:
    """Write (H, W) or (H, W, 3) values as float32 PFM (rows bottom-to-top, scale ±1), atomically."""
    a = np.asarray(array, dtype=np.float32)
    if a.ndim == 2:
        magic, a3 = "Pf", a[..., None]
    elif a.ndim == 3 and a.shape[2] == 3:
        magic, a3 = "PF", a
    else:
        raise ValueError(f"PFM holds (H, W) or (H, W, 3) arrays, got shape {a.shape}")
    h, w = a.shape[:2]
    header = f"{magic}\n{w} {h}\n{-1.0 if little_endian else 1.0}\n".encode("ascii")
    body = np.ascontiguousarray(a3[::-1]).astype("<f4" if little_endian else ">f4").tobytes()
    atomic_write_bytes(path, header + body)


# --------------------------------------------------------------------------------------------
# PLY: binary little-endian, as CloudCompare, MeshLab, Open3D and trimesh read it

_PLY_TYPES = {("f", 8): "double", ("f", 4): "float", ("u", 1): "uchar", ("i", 4): "int", ("u", 4): "uint",
              ("i", 2): "short", ("u", 2): "ushort"}


def encode_ply(vertex: dict[str, np.ndarray], faces: np.ndarray | None = None, comment: str = "plasterbench") -> bytes:
    """Binary little-endian PLY bytes of vertex properties and optional triangles.

    Parameters
    ----------
    vertex : {names: array}, in file order
        A key names one property per column of its array, space-separated: ``{"x y z": (N, 3)
        float64, "nx ny nz": (N, 3) float32, "red green blue": (N, 3) uint8, "distance": (N,)
        float32}``. The array's dtype gives the PLY type (float64 double, float32 float, uint8
        uchar, int32 int, ...); every array has the same N.
    faces : (F, 3) int or None
        Triangles as vertex indices, written as ``property list uchar int vertex_indices``.
    comment : str
        The header's comment line.
    """
    fields, columns = [], []
    for key, array in vertex.items():
        a = np.asarray(array)
        names = key.split()
        a2 = a.reshape(len(a), -1) if a.ndim > 1 else a[:, None]
        if a2.shape[1] != len(names):
            raise ValueError(f"PLY properties {key!r}: {len(names)} names for an array of shape {a.shape}")
        kind = _PLY_TYPES.get((a.dtype.kind, a.dtype.itemsize))
        if kind is None:
            raise TypeError(f"PLY properties {key!r}: no PLY type for dtype {a.dtype}")
        for k, name in enumerate(names):
            fields.append((name, kind, a.dtype.newbyteorder("<")))
            columns.append(a2[:, k])
    n = len(columns[0]) if columns else 0
    header = ["ply", "format binary_little_endian 1.0", f"comment {comment}", f"element vertex {n}",
              *(f"property {kind} {name}" for name, kind, _ in fields)]
    records = np.zeros(n, dtype=[(f"f{k}", dt) for k, (_, _, dt) in enumerate(fields)])
    for k, column in enumerate(columns):
        records[f"f{k}"] = column
    body = records.tobytes()
    if faces is not None:
        tri = np.asarray(faces).reshape(-1, 3)
        header += [f"element face {len(tri)}", "property list uchar int vertex_indices"]
        f = np.zeros(len(tri), dtype=[("n", "u1"), ("i", "<i4", 3)])
        f["n"] = 3
        f["i"] = tri
        body += f.tobytes()
    header.append("end_header")
    return ("\n".join(header) + "\n").encode("ascii") + body


def write_ply(path: str | Path, vertex: dict[str, np.ndarray], faces: np.ndarray | None = None,
              comment: str = "plasterbench") -> None:
    """:func:`encode_ply` written with :func:`atomic_write_bytes`."""
    atomic_write_bytes(path, encode_ply(vertex, faces, comment))

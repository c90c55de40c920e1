"""The one writer per format (generator.io: PLY, PNG, EXR) and the one number formatter
(generator.numbers), each against what its callers wrote before they shared it."""

from __future__ import annotations

import math
import zlib

import numpy as np
import pytest
import trimesh
from PIL import Image

from generator import io
from generator.numbers import format_number


def test_ply_bytes_follow_the_properties_given():
    pts = np.array([[0.0, 1.0, 2.0], [3.0, 4.0, 5.0]])
    normals = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]], np.float32)
    colors = np.array([[1, 2, 3], [4, 5, 6]], np.uint8)
    data = io.encode_ply({"x y z": pts, "nx ny nz": normals, "red green blue": colors}, comment="test")
    header, body = data.split(b"end_header\n")
    assert header.decode().splitlines() == [
        "ply", "format binary_little_endian 1.0", "comment test", "element vertex 2",
        "property double x", "property double y", "property double z",
        "property float nx", "property float ny", "property float nz",
        "property uchar red", "property uchar green", "property uchar blue"]
    rows = np.frombuffer(body, dtype=[("p", "<f8", 3), ("n", "<f4", 3), ("c", "u1", 3)])
    assert np.array_equal(rows["p"], pts) and np.array_equal(rows["n"], normals) and np.array_equal(rows["c"], colors)


def test_ply_faces_and_a_scalar_read_back(tmp_path):
    box = trimesh.creation.box()
    distance = np.linspace(-1, 1, len(box.vertices)).astype(np.float32)
    io.write_ply(tmp_path / "m.ply", {"x y z": box.vertices, "distance": distance}, box.faces)
    text = (tmp_path / "m.ply").read_bytes().split(b"end_header\n")[0].decode()
    assert "property float distance\nelement face 12\nproperty list uchar int vertex_indices" in text
    mesh = trimesh.load(tmp_path / "m.ply", process=False)
    assert np.array_equal(mesh.faces, box.faces) and np.allclose(mesh.vertices, box.vertices)


def test_ply_refuses_a_mismatch():
    with pytest.raises(ValueError, match="3 names for an array of shape"):
        io.encode_ply({"x y z": np.zeros((4, 2))})
    with pytest.raises(TypeError, match="no PLY type for dtype"):
        io.encode_ply({"x": np.zeros(4, np.complex64)})


@pytest.mark.parametrize("dtype, shape", [(np.uint8, (20, 30)), (np.uint8, (20, 30, 3)), (np.uint16, (20, 30)),
                                          (np.uint16, (20, 30, 3)), (np.uint8, (1, 1))])
def test_png_pixels_read_back_with_opencv_and_pillow(tmp_path, dtype, shape):
    """The project's PNG encoder (numpy filters + zlib-ng deflate) against the readers users have:
    OpenCV and Pillow give back every sample, and zlib inflates the IDAT (a standard stream)."""
    rng = np.random.default_rng(1)
    image = rng.integers(0, np.iinfo(dtype).max + 1, size=shape, dtype=dtype)
    image[: shape[0] // 2] = image[0]  # some runs too, for the None filter of grey 8-bit
    data = io.encode_png(image)
    io.atomic_write_bytes(tmp_path / "a.png", data, durable=False)
    back = io.read_png(tmp_path / "a.png")
    assert back.dtype == dtype and np.array_equal(back, image)
    with Image.open(tmp_path / "a.png") as pil:  # 16-bit RGB: Pillow has 8-bit RGB only
        rgb16 = dtype == np.uint16 and len(shape) == 3
        assert np.array_equal(np.array(pil), (image >> 8).astype(np.uint8) if rgb16 else image)
    (kind, idat), = [c for c in _png_chunks(data) if c[0] == b"IDAT"]
    rows = zlib.decompress(idat)
    row_bytes = image.itemsize * (shape[2] if len(shape) == 3 else 1) * shape[1]
    assert len(rows) == shape[0] * (row_bytes + 1)
    filters = set(rows[:: row_bytes + 1])
    assert filters == {1} or (dtype == np.uint8 and len(shape) == 2 and filters == {0})  # Sub; None: 8-bit grey
    assert io.encode_png(image) == data  # deterministic


def test_png_refuses_what_it_cannot_store():
    with pytest.raises(TypeError, match="PNG needs uint8 or uint16, got float32"):
        io.encode_png(np.zeros((2, 2), np.float32))
    with pytest.raises(ValueError, match=r"PNG needs a non-empty \(H, W\) or \(H, W, 3\) image, got shape \(2, 2, 4\)"):
        io.encode_png(np.zeros((2, 2, 4), np.uint8))


def test_exr_encoder_matches_openexrs_zip_files(tmp_path):
    """generator.io.encode_exr writes what OpenEXR's ZIP writer writes, but for the deflate
    stream's bytes: the same header, read back by OpenEXR bit for bit (NaN, ±inf, a height that
    is not a multiple of the 16-line block, a block of noise stored raw), and OpenEXR's own
    file of the same channels decodes to the same values."""
    import OpenEXR

    rng = np.random.default_rng(2)
    smooth = np.cumsum(rng.random((37, 53)), axis=1).astype(np.float32)
    noise = rng.random((37, 53), dtype=np.float32).view(np.uint32) | np.uint32(0x3F800000)  # incompressible
    channels = {"Z": smooth, "A": noise.view(np.float32), "m": np.full((37, 53), np.nan, np.float32)}
    channels["Z"][0, :3] = [np.inf, -np.inf, 0.0]
    ours, theirs = tmp_path / "ours.exr", tmp_path / "theirs.exr"
    io.write_exr(ours, channels)
    io.write_exr(theirs, channels, compression=OpenEXR.ZIP_COMPRESSION)
    def header(path):  # through the last attribute's value and the header's closing null byte
        data = path.read_bytes()
        return data[: data.index(b"scanlineimage") + len(b"scanlineimage") + 1]

    assert header(ours) == header(theirs) and header(ours).endswith(b"scanlineimage\x00")
    for path in (ours, theirs):
        back = io.read_exr(path)
        assert sorted(back) == sorted(channels)
        assert all(back[k].tobytes() == channels[k].tobytes() for k in channels)
        with OpenEXR.File(str(path)) as f:
            assert f.header()["compression"] == OpenEXR.ZIP_COMPRESSION
    with pytest.raises(ValueError, match="EXR channels must share one"):
        io.encode_exr({"a": np.zeros((2, 3), np.float32), "b": np.zeros((3, 2), np.float32)})


def _png_chunks(data: bytes) -> list[tuple[bytes, bytes]]:
    """(type, data) of every chunk, each CRC checked: a PNG parser written from the PNG spec (5.3)."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    chunks, pos = [], 8
    while pos < len(data):
        n = int.from_bytes(data[pos:pos + 4], "big")
        kind, payload = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + n]
        assert int.from_bytes(data[pos + 8 + n:pos + 12 + n], "big") == zlib.crc32(kind + payload)
        chunks.append((kind, payload))
        pos += 12 + n
    return chunks


@pytest.mark.parametrize("bits, shape", [(12, (9, 11, 3)), (14, (9, 11, 3)), (12, (9, 11)), (14, (9, 11))])
def test_png_sbit_chunk_for_12_and_14_bit(tmp_path, bits, shape):
    rng = np.random.default_rng(bits)
    codes = rng.integers(0, 2**bits, size=shape, dtype=np.uint16)
    image = (codes << (16 - bits)).astype(np.uint16)  # left-aligned, as the sensor model stores them
    io.write_png(tmp_path / "a.png", image, significant_bits=bits)
    chunks = _png_chunks((tmp_path / "a.png").read_bytes())
    channels = 1 if len(shape) == 2 else 3
    assert [k for k, _ in chunks[:2]] == [b"IHDR", b"sBIT"] and chunks[-1][0] == b"IEND"
    assert chunks[1][1] == bytes([bits] * channels)  # significant bits per channel (grey: one byte)
    assert chunks[0][1][8] == 16 and chunks[0][1][9] == (2 if channels == 3 else 0)  # depth 16, RGB or grey
    # OpenCV and Pillow read the same values (sBIT only describes them)
    assert np.array_equal(io.read_png(tmp_path / "a.png"), image)
    with Image.open(tmp_path / "a.png") as pil:  # 16-bit grey as I;16; RGB as 8-bit (it has no 16-bit RGB mode)
        assert np.array_equal(np.array(pil), image if channels == 1 else (image >> 8).astype(np.uint8))
    # the same pixels without the chunk for a full-depth image, and only sBIT added otherwise
    plain = io.encode_png(image)
    assert [k for k, _ in _png_chunks(plain)] == [k for k, _ in chunks if k != b"sBIT"]
    assert io.encode_png(image, significant_bits=16) == plain
    with pytest.raises(ValueError, match="significant_bits must be within 1..8"):
        io.encode_png(np.zeros((2, 2), np.uint8), significant_bits=12)


@pytest.mark.parametrize("value, args, expected", [
    # exports: the shortest text that reads back to the same float64, zero as 0
    (0.1, {}, "0.1"), (-0.0, {}, "0"), (1 / 3, {}, repr(1 / 3)), (np.float32(0.5), {}, "0.5"), (1e-20, {}, "1e-20"),
    # the report page: significant digits, lists, None kept
    (math.pi, {"digits": 4}, "3.142"), ([1.0, 2.5, None], {"digits": 4}, "[1, 2.5, None]"),
    (None, {"digits": 4}, "None"),
    (float("inf"), {"digits": 4}, "inf"), (float("-inf"), {"digits": 4}, "-inf"), (float("nan"), {"digits": 4}, "nan"),
    (True, {"digits": 4}, "True"), (7, {"digits": 4}, "7"), (np.int64(7), {}, "7"), ("text", {"digits": 4}, "text"),
    # evaluation tables: "-" where there is no value
    (None, {"digits": 4, "missing": "-"}, "-"), (float("nan"), {"digits": 4, "missing": "-"}, "-"),
    (0.00012345, {"digits": 4, "missing": "-"}, "0.0001234"),
    # the pattern CLI: fixed decimals
    (0.5, {"digits": 3, "fixed": True}, "0.500"), (2.345, {"digits": 2, "fixed": True}, "2.35"),
    (float("nan"), {"digits": 3, "fixed": True}, "nan"),
])
def test_format_number(value, args, expected):
    assert format_number(value, **args) == expected


def test_exact_numbers_read_back():
    rng = np.random.default_rng(2)
    for x in rng.normal(size=100) * 10.0 ** rng.integers(-12, 12, size=100):
        assert float(format_number(x)) == x

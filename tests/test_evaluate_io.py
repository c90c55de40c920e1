"""Readers and writers of the evaluator: PFM (against an independent writer), EXR, PNG, NPY,
point clouds and meshes, the error-coloured PLY; every bad input is a UserError naming the file."""

from __future__ import annotations

import struct

import numpy as np
import pytest
import trimesh

from generator import io
from generator.errors import UserError
from generator.evaluate.inputs import MapRequest, read_map, read_surface
from generator.io import read_pfm, write_pfm


def _independent_pfm(path, rows_top_to_bottom, little_endian: bool, header_sep: bytes = b"\n") -> None:
    """A PFM writer that shares nothing with the reader: struct packing, rows written last-first."""
    a = np.asarray(rows_top_to_bottom, dtype=float)
    channels = 3 if a.ndim == 3 else 1
    h, w = a.shape[:2]
    magic = b"PF" if channels == 3 else b"Pf"
    scale = b"-1.0" if little_endian else b"1.0"
    fmt = "<f" if little_endian else ">f"
    body = b""
    for row in range(h - 1, -1, -1):  # bottom row first
        for col in range(w):
            values = a[row, col] if channels == 3 else [a[row, col]]
            for v in values:
                body += struct.pack(fmt, float(v))
    path.write_bytes(magic + header_sep + f"{w} {h}".encode() + header_sep + scale + header_sep + body)


@pytest.mark.parametrize("little_endian", [True, False])
def test_pfm_reader_against_independent_writer(tmp_path, little_endian):
    grey = np.arange(12, dtype=np.float32).reshape(3, 4) * 0.5 - 1.0
    grey[0, 0] = np.inf  # Middlebury: +inf = unknown
    _independent_pfm(tmp_path / "g.pfm", grey, little_endian)
    back = read_pfm(tmp_path / "g.pfm")
    assert back.shape == (3, 4) and back.dtype == np.float32
    assert np.array_equal(back, grey)  # row 0 is the top row

    rgb = np.random.default_rng(0).normal(size=(2, 5, 3)).astype(np.float32)
    _independent_pfm(tmp_path / "c.pfm", rgb, little_endian)
    assert np.array_equal(read_pfm(tmp_path / "c.pfm"), rgb)


def test_pfm_round_trip_and_crlf_header(tmp_path):
    a = np.random.default_rng(1).uniform(0, 100, (7, 9)).astype(np.float32)
    for little in (True, False):
        write_pfm(tmp_path / "a.pfm", a, little_endian=little)
        assert np.array_equal(read_pfm(tmp_path / "a.pfm"), a)
    # the writer agrees with the independent layout byte for byte
    _independent_pfm(tmp_path / "b.pfm", a, True)
    write_pfm(tmp_path / "c.pfm", a, little_endian=True)
    assert (tmp_path / "b.pfm").read_bytes() == (tmp_path / "c.pfm").read_bytes()
    _independent_pfm(tmp_path / "d.pfm", a, True, header_sep=b"\r\n")
    assert np.array_equal(read_pfm(tmp_path / "d.pfm"), a)


def test_pfm_errors_name_the_file(tmp_path):
    bad = tmp_path / "bad.pfm"
    bad.write_bytes(b"P6\n2 2\n255\n" + bytes(12))
    with pytest.raises(UserError, match="bad.pfm: not a PFM file"):
        read_pfm(bad)
    short = tmp_path / "short.pfm"
    short.write_bytes(b"Pf\n4 3\n-1.0\n" + bytes(40))
    with pytest.raises(UserError, match="short.pfm: PFM raster has 40 bytes, expected 48"):
        read_pfm(short)
    zero = tmp_path / "zero.pfm"
    zero.write_bytes(b"Pf\n1 1\n0.0\n" + bytes(4))
    with pytest.raises(UserError, match="scale must be non-zero"):
        read_pfm(zero)


def test_read_map_formats(tmp_path):
    depth = np.random.default_rng(2).uniform(0.5, 2.0, (6, 8))
    depth[1, 2] = np.inf
    np.save(tmp_path / "d.npy", depth)
    write_pfm(tmp_path / "d.pfm", depth)
    io.write_exr(tmp_path / "d.exr", {"Z": depth, "other": np.zeros_like(depth)})
    for name in ("d.npy", "d.pfm", "d.exr"):
        m = read_map(tmp_path / name)
        assert m.shape == (6, 8) and np.isnan(m[1, 2])
        assert np.allclose(m[np.isfinite(m)], depth[np.isfinite(depth)], rtol=1e-7)
    # 16-bit PNG in millimetres: value × scale; 0 = no value
    mm = np.round(depth * 1000)
    mm[~np.isfinite(mm)] = 0
    io.write_png(tmp_path / "d.png", mm.astype(np.uint16))
    m = read_map(tmp_path / "d.png", MapRequest(scale=0.001))
    assert np.isnan(m[1, 2]) and np.allclose(m[np.isfinite(m)], mm[mm > 0] * 0.001)
    # a sentinel for "no estimate"
    d2 = depth.copy()
    d2[0, 0] = -1
    np.save(tmp_path / "s.npy", d2)
    assert np.isnan(read_map(tmp_path / "s.npy", MapRequest(invalid=-1))[0, 0])
    # a chosen EXR channel
    assert np.all(read_map(tmp_path / "d.exr", MapRequest(channel="other")) == 0)


def test_read_normal_maps(tmp_path):
    n = np.zeros((2, 3, 3))
    n[..., 2] = -1.0
    io.write_exr(tmp_path / "n.exr", {"X": n[..., 0], "Y": n[..., 1], "Z": n[..., 2]})
    assert np.array_equal(read_map(tmp_path / "n.exr", MapRequest(kind="vector")), n)
    png = np.round((n + 1) / 2 * 65535).astype(np.uint16)
    png[0, 0] = 0  # black: no value
    io.write_png(tmp_path / "n.png", png)
    back = read_map(tmp_path / "n.png", MapRequest(kind="vector"))
    assert np.isnan(back[0, 0]).all() and np.allclose(back[1, 1], [0, 0, -1], atol=2e-5)


def test_read_map_errors(tmp_path):
    with pytest.raises(UserError, match=r"nope.pfm: file not found"):
        read_map(tmp_path / "nope.pfm")
    (tmp_path / "x.tiff").write_bytes(b"II*\0")
    with pytest.raises(UserError, match=r"x.tiff: unknown map format '.tiff'; known: .pfm, .exr, .png, .npy"):
        read_map(tmp_path / "x.tiff")
    np.save(tmp_path / "nan.npy", np.full((4, 4), np.nan))
    with pytest.raises(UserError, match="nan.npy: the map holds no finite value"):
        read_map(tmp_path / "nan.npy")
    np.save(tmp_path / "rgb.npy", np.zeros((4, 4, 3)))
    with pytest.raises(UserError, match=r"rgb.npy: expected a one-channel map \(H, W\), got shape \(4, 4, 3\)"):
        read_map(tmp_path / "rgb.npy")
    with pytest.raises(UserError, match="expected a three-channel map"):
        read_map(tmp_path / "nan.npy", MapRequest(kind="vector"))
    io.write_png(tmp_path / "p.png", np.ones((3, 3), np.uint16))
    with pytest.raises(UserError, match="p.png: a PNG holds integers: give --scale"):
        read_map(tmp_path / "p.png")
    io.write_exr(tmp_path / "two.exr", {"A": np.ones((2, 2)), "B": np.ones((2, 2))})
    with pytest.raises(UserError, match="two.exr: 2 channels \\(A, B\\): choose one with --channel"):
        read_map(tmp_path / "two.exr")
    with pytest.raises(UserError, match="no channel 'Q'; channels: A, B"):
        read_map(tmp_path / "two.exr", MapRequest(channel="Q"))
    (tmp_path / "broken.exr").write_bytes(b"not an exr")
    with pytest.raises(UserError, match="broken.exr: not a readable OpenEXR file"):
        read_map(tmp_path / "broken.exr")


def test_read_surfaces(tmp_path):
    box = trimesh.creation.box(extents=(1, 2, 3))
    box.export(tmp_path / "box.ply")
    box.export(tmp_path / "box.obj")
    box.export(tmp_path / "box.stl")
    for name in ("box.ply", "box.obj", "box.stl"):
        s = read_surface(tmp_path / name, need_faces=True)
        assert s.faces is not None and len(s.faces) == 12
        assert np.allclose(np.sort(np.unique(np.round(s.points, 9), axis=0), axis=0),
                           np.sort(np.unique(np.round(box.vertices, 9), axis=0), axis=0))
    trimesh.PointCloud(box.vertices).export(tmp_path / "cloud.ply")
    assert read_surface(tmp_path / "cloud.ply").faces is None
    with pytest.raises(UserError, match="cloud.ply: expected a mesh"):
        read_surface(tmp_path / "cloud.ply", need_faces=True)
    (tmp_path / "c.xyz").write_text("# x y z r g b\n0 0 0 255 0 0\n1,2,3\n\n4 5 6 nan\n")
    assert np.array_equal(read_surface(tmp_path / "c.xyz").points, [[0, 0, 0], [1, 2, 3], [4, 5, 6]])
    (tmp_path / "bad.xyz").write_text("1 2\n")
    with pytest.raises(UserError, match="bad.xyz: line 1: expected at least 3 columns"):
        read_surface(tmp_path / "bad.xyz")
    (tmp_path / "nan.xyz").write_text("nan 1 2\n")
    with pytest.raises(UserError, match="nan.xyz: the file holds no finite point"):
        read_surface(tmp_path / "nan.xyz")
    with pytest.raises(UserError, match="unknown point-cloud/mesh format '.las'"):
        read_surface(tmp_path / "x.las")
    with pytest.raises(UserError, match="missing.ply: file not found"):
        read_surface(tmp_path / "missing.ply")


def test_colored_ply_reads_back(tmp_path):
    pts = np.random.default_rng(3).normal(size=(10, 3))
    colours = np.arange(30, dtype=np.uint8).reshape(10, 3)
    io.write_ply(tmp_path / "e.ply", {"x y z": pts, "red green blue": colours,
                                      "distance": np.linspace(-1, 1, 10).astype(np.float32)})
    cloud = trimesh.load(tmp_path / "e.ply")
    assert np.allclose(cloud.vertices, pts)
    assert np.array_equal(np.asarray(cloud.colors)[:, :3], colours)
    box = trimesh.creation.box()
    io.write_ply(tmp_path / "m.ply", {"x y z": box.vertices, "red green blue": np.zeros((8, 3), np.uint8),
                                      "distance": np.zeros(8, np.float32)}, faces=box.faces)
    mesh = trimesh.load(tmp_path / "m.ply", process=False)
    assert np.array_equal(mesh.faces, box.faces)

"""Structured light: rendered Gray-code and colour-spectrum sequences agree with the projector truth.

The decoder here is deliberately plain and independent of generator.scene.patterns: it reads the
manifest's ``shots[].projector`` entries (pattern, frame, bit, axis, inverse), decides each bit
as regular > inverse (FORMATS.md, OpenCV's GrayCodePattern), turns Gray into binary with its
own XOR loop, and compares the code with ``round(projector_<id>_uv)`` over the pixels that the
truth says the projector lights (finite uv and ``shadow_<id> == 255``). No pixel is excluded
for straddling a projector-pixel boundary: a camera pixel integrates its footprint, so a pixel
whose centre lies within a few hundredths of a pixel of a stripe edge decodes to either side
at 16 spp; with one projector pixel over about 5×5 camera pixels that is well under 1 % of
the pixels (measured over seeds 0–5: 0.4–0.5 % of columns and 0.3 % of rows on the plane).

The test scenes use a 32×24-pixel projector and the shipped ``graycode_inverse`` recipe, which
load_pattern sizes to the projector's intrinsics: 5 column bits of 1-px stripes and 4 row bits
of 2-px stripes (the recipe's ``row_stripe_px: 2``), each with its inverse, then white and black.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from generator.cli import app as cli
from generator.dataset import reader as dataset
from generator.dataset.manifest import ShotEntry
from generator import io
from generator.pipeline import render_dataset

from .conftest import ROOT, SCENES

PW, PH = 32, 24  # projector pixels: each covers about 5×5 camera pixels on the plane
GRAYCODE = "graycode_inverse"
SPECTRUM = "color_spectrum"
MIN_CORRECT = 0.99  # the requirement, per axis


def _scene(objects: list[dict], patterns: list[str]) -> dict:
    """A 160×120 camera and a 32×24 projector beside it, looking at the origin; lights off."""
    return {
        "name": "structured-light-test",
        "objects": objects,
        "lights": [{"id": "key", "type": "point", "position": [0.6, -0.6, 1.4], "intensity": 5.0}],
        "projectors": [{"id": "lcd", "pattern": GRAYCODE, "brightness": 2.0, "filter": "nearest",
                        "intrinsics": {"width": PW, "height": PH, "fx": 37.0, "fy": 37.0,
                                       "cx": PW / 2 - 0.5, "cy": PH / 2 - 0.5},
                        "pose": {"position": [0.3, -0.8, 1.0], "look_at": [0.0, 0.0, 0.05]}}],
        "cameras": [{"id": "cam", "intrinsics": {"width": 160, "height": 120, "fx": 280.0, "fy": 280.0,
                                                 "cx": 79.5, "cy": 59.5},
                     "pose": {"position": [-0.1, -0.9, 1.1], "look_at": [0.0, 0.0, 0.05]}}],
        # the point light is off in the coding shots (lights: [])
        "shots": [{"id": p, "projector": "lcd", "pattern": p, "lights": []} for p in patterns],
        # max_depth 2: direct light only, so a dark stripe stays dark (no interreflection)
        "render": {"spp": 16, "max_depth": 2, "seed": 0},
    }


PLANE = {"id": "ground", "shape": "plane", "center": [0, 0, 0], "size": [2.0, 2.0]}
BALL = {"id": "ball", "shape": "sphere", "center": [0.0, 0.0, 0.12], "radius": 0.12}


def _render(tmp_path_factory, name: str, objects: list[dict], patterns: list[str]) -> dataset.Dataset:
    tmp = tmp_path_factory.mktemp(name)
    path = tmp / "scene.yaml"
    path.write_text(yaml.safe_dump(_scene(objects, patterns), sort_keys=False))
    return dataset.load(render_dataset(path, tmp / "out"))


@pytest.fixture(scope="module")
def plane(tmp_path_factory, mitsuba):
    return _render(tmp_path_factory, "plane", [PLANE], [GRAYCODE, SPECTRUM])


@pytest.fixture(scope="module")
def sphere_on_plane(tmp_path_factory, mitsuba):
    return _render(tmp_path_factory, "sphere", [PLANE, BALL], [GRAYCODE])


# --------------------------------------------------------------------------------------------
# A plain decoder


def _projector_uv(ds: dataset.Dataset, cam: str, pid: str = "lcd") -> np.ndarray:
    """(H, W, 2) float64 truth projector pixel (u, v); NaN where the projector does not light."""
    ch = io.read_exr(ds.root / ds.manifest.layers(cam)[f"projector_{pid}_uv"])
    return np.stack([ch["u"], ch["v"]], axis=-1).astype(np.float64)


def _lit(ds: dataset.Dataset, cam: str, pid: str = "lcd") -> np.ndarray:
    """(H, W) bool: lit by the projector and unshadowed, by the ground truth."""
    uv = _projector_uv(ds, cam, pid)
    return np.isfinite(uv).all(axis=-1) & (ds.truth(cam, f"shadow_{pid}") == 255)


def _stripe_px(axis: str) -> int:
    """The finest stripe width of the shipped recipe along ``axis``, read from the YAML itself."""
    params = yaml.safe_load((ROOT / "patterns" / f"{GRAYCODE}.yaml").read_text())["params"]
    return int(params.get(f"{axis}_stripe_px") or 1)


def _coding_shots(ds: dataset.Dataset, cam: str, pattern: str) -> list[ShotEntry]:
    return [s for s in ds.shots if s.camera == cam and s.projector and s.projector.pattern == pattern]


def decode_graycode(ds: dataset.Dataset, cam: str, axis: str) -> tuple[np.ndarray, int]:
    """(code (H, W) int64, number of bits) of one axis: bit = regular > inverse, Gray → binary."""
    shots = [s for s in _coding_shots(ds, cam, GRAYCODE) if s.projector.axis == axis]
    regular = {s.projector.bit: s for s in shots if not s.projector.inverse}
    inverse = {s.projector.bit: s for s in shots if s.projector.inverse}
    bits = len(regular)
    assert bits > 0 and sorted(regular) == sorted(inverse) == list(range(bits))
    gray = None
    for b in range(bits):  # bit 0 is the most significant
        reg = ds.image(regular[b].id).astype(np.float64).sum(axis=-1)
        inv = ds.image(inverse[b].id).astype(np.float64).sum(axis=-1)
        bit = (reg > inv).astype(np.int64)
        gray = bit if gray is None else (gray << 1) | bit
    binary = gray.copy()  # b_i = g_i XOR b_(i+1), from the most significant bit down
    shift = gray >> 1
    while shift.any():
        binary ^= shift
        shift >>= 1
    return binary, bits


def _correct_fractions(ds: dataset.Dataset, cam: str = "cam") -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """axis → (correct (H, W) bool, evaluated (H, W) bool)."""
    uv = _projector_uv(ds, cam)
    lit = _lit(ds, cam)
    out = {}
    for k, (axis, size) in enumerate((("col", PW), ("row", PH))):
        code, bits = decode_graycode(ds, cam, axis)
        stripe = _stripe_px(axis)
        assert bits == math.ceil(math.log2(math.ceil(size / stripe)))  # OpenCV's ⌈log2⌉ bits per axis
        truth = np.floor(np.where(lit, uv[..., k], 0.0) + 0.5).astype(np.int64)  # round(u), round(v)
        out[axis] = ((code == truth // stripe) & lit, lit)
    return out


def _report(name: str, fractions: dict) -> str:
    return ", ".join(f"{name} {axis}: {c.sum()}/{m.sum()} = {c.sum() / m.sum():.4f}" for axis, (c, m) in
                     fractions.items())


# --------------------------------------------------------------------------------------------
# Gray code


def test_graycode_decodes_to_projector_uv_on_a_plane(plane):
    fractions = _correct_fractions(plane)
    lit = fractions["col"][1]
    assert lit.sum() > 0.9 * lit.size  # the projector lights nearly the whole view
    uv = _projector_uv(plane, "cam")
    # the view spans most of the projector's columns and rows: the code is not trivially constant
    assert len(np.unique(np.round(uv[lit, 0]))) >= 20 and len(np.unique(np.round(uv[lit, 1]) // 2)) >= 8
    for axis, (correct, evaluated) in fractions.items():
        assert correct.sum() / evaluated.sum() >= MIN_CORRECT, _report("plane", fractions)


def test_graycode_decodes_to_projector_uv_on_sphere_on_plane(sphere_on_plane):
    ds = sphere_on_plane
    fractions = _correct_fractions(ds)
    objects = ds.truth("cam", "objects")
    lit = fractions["col"][1]
    ball = lit & (objects == 2)
    assert ball.sum() > 1000  # the ball is well inside the coded area
    # the ball casts a projector shadow on the plane; those pixels are not evaluated
    shadowed = (objects == 1) & (ds.truth("cam", "shadow_lcd") == 0)
    assert shadowed.sum() > 300
    for axis, (correct, evaluated) in fractions.items():
        assert correct.sum() / evaluated.sum() >= MIN_CORRECT, _report("sphere-on-plane", fractions)
        # on the ball alone (curved, foreshortened: fewer camera pixels per projector pixel)
        assert (correct & ball).sum() / ball.sum() >= 0.97, _report("ball", {a: (c & ball, ball) for a, (c, _) in
                                                                             fractions.items()})


def _erode(mask: np.ndarray) -> np.ndarray:
    """(H, W) bool: pixels of ``mask`` whose four neighbours are in it too."""
    return mask & np.all([np.roll(mask, o, axis=(0, 1)) for o in ((0, 1), (1, 0), (0, -1), (-1, 0))], axis=0)


def test_graycode_references_give_the_shadow_mask(sphere_on_plane):
    """The white reference is bright where the truth says lit and dark in the projector's shadow."""
    ds = sphere_on_plane
    prefix = f"cam__{GRAYCODE}"
    white = ds.image(f"{prefix}_white").astype(np.float64).sum(axis=-1)
    black = ds.image(f"{prefix}_black").astype(np.float64).sum(axis=-1)
    lit = _lit(ds, "cam")
    # erode both masks by one pixel: a camera pixel integrates its footprint
    inside, shadow = _erode(lit), _erode(~lit & (ds.truth("cam", "mask") > 0))
    assert (black == 0).all()  # lights off, projector black, direct light only
    assert (white[inside] > 0.1 * np.median(white[inside])).all()
    assert (white[shadow] == 0).all()


# --------------------------------------------------------------------------------------------
# Colour spectrum (seed 000: S_c = sin((φ_c + i/n)·π)·(G_MAX/2 − 1) + G_MAX/2, φ = 0, 2/3, 4/3)


def _spectrum_levels(i: np.ndarray, n: int, g_max: int = 256) -> np.ndarray:
    """S_R, S_G, S_B grey levels (..., 3) of stripe index i, whole levels as the LCD shows them."""
    phases = np.array([0.0, 2.0 / 3.0, 4.0 / 3.0])
    return np.round(np.sin((phases + i[..., None] / n) * np.pi) * (g_max / 2 - 1) + g_max / 2)


@pytest.mark.parametrize("frame", [f"{SPECTRUM}_col_02", f"{SPECTRUM}_row_01"])
def test_color_spectrum_colours_match_the_pattern_on_a_plane(plane, frame):
    shot = plane.shot(f"cam__{frame}")
    meta = shot.projector
    assert meta.pattern == SPECTRUM and meta.frame == frame and shot.lights == ()
    axis, level = meta.axis, meta.bit
    n = 2 ** (level + 1) - 1  # level k → n = 2^(k+1) − 1, i = 0 … n: n + 1 equal stripes
    size, k = (PW, 0) if axis == "col" else (PH, 1)
    uv = _projector_uv(plane, "cam")
    lit = _lit(plane, "cam")
    pixel = np.floor(np.where(lit, uv[..., k], 0.0) + 0.5)  # nearest filter: the projector pixel
    stripe = np.floor((pixel + 0.5) * (n + 1) / size)  # stripe i of that pixel's centre
    # interior: the 3×3 neighbourhood is lit and in the same stripe
    interior = lit.copy()
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            interior &= np.roll(lit, (dy, dx), axis=(0, 1)) & (np.roll(stripe, (dy, dx), axis=(0, 1)) == stripe)
    interior[[0, -1], :] = interior[:, [0, -1]] = False
    assert interior.sum() > 0.5 * lit.sum() and len(np.unique(stripe[interior])) == n + 1
    S = _spectrum_levels(stripe[interior], n)
    rgb = plane.image(shot.id).astype(np.float64)[interior]
    white = plane.image(f"cam__{GRAYCODE}_white").astype(np.float64)[interior]
    # the ratios S_R : S_G : S_B, each channel relative to the pixel's largest
    ratio_err = np.abs(rgb / rgb.max(axis=-1, keepdims=True) - S / S.max(axis=-1, keepdims=True))
    # (measured: 3e-7 — every channel shares the pixel's samples and geometry)
    assert ratio_err.max() < 0.01 and np.median(ratio_err) < 0.002, (ratio_err.max(), np.median(ratio_err))
    # and the levels themselves: rendered / white = S / (G_MAX − 1)
    level_err = np.abs(rgb / white - S / 255.0)  # (measured: max 8e-4, the two shots' sampling noise)
    assert level_err.max() < 0.01 and np.median(level_err) < 0.005, (level_err.max(), np.median(level_err))


# --------------------------------------------------------------------------------------------
# The shipped scene


@pytest.fixture(scope="module")
def shipped(tmp_path_factory, mitsuba):
    out = tmp_path_factory.mktemp("shipped") / "out"
    argv = ["render", str(SCENES / "structured_light.yaml"), "--out", str(out), "--resolution-scale", "0.05",
            "--spp", "4", "--quiet"]
    assert cli.main(argv) == 0
    return dataset.load(out)


def test_shipped_scene_renders_and_lists_every_coding_shot(shipped):
    ds = shipped
    assert ds.manifest.complete and ds.verify() == []
    assert set(ds.cameras) == {"left", "right"}
    shots = {s.id: s for s in ds.shots}
    per_camera = 40 + 19 + 1  # graycode_inverse 2·(10 + 9) + white + black; colour spectrum 10 + 9; lit
    assert len(shots) == 2 * per_camera
    for s in ds.shots:
        p = s.projector
        if p is None:
            assert s.id == f"{s.camera}__lit" and s.lights == ("key", "room")
            continue
        assert set(p.to_json()) >= {"id", "pattern", "frame", "index", "bit", "axis", "inverse"}
        assert p.id == "lcd" and s.lights == () and s.id == f"{s.camera}__{p.frame}"
    for cam in ("left", "right"):
        gray = _coding_shots(ds, cam, GRAYCODE)
        assert [s.projector.index for s in gray] == list(range(40))
        assert sum(s.projector.axis == "col" for s in gray) == 20  # 10 bits and their inverses
        assert sum(s.projector.axis == "row" for s in gray) == 18  # 9 bits (2-px rows) and inverses
        assert len(_coding_shots(ds, cam, SPECTRUM)) == 19
    G, C = GRAYCODE, SPECTRUM
    expect = {  # shot id → (pattern, index, bit, axis, inverse)
        "left__graycode_inverse_col_00": (G, 0, 0, "col", False),
        "left__graycode_inverse_col_03": (G, 6, 3, "col", False),
        "left__graycode_inverse_col_03_inv": (G, 7, 3, "col", True),
        "right__graycode_inverse_col_09": (G, 18, 9, "col", False),
        "left__graycode_inverse_row_00": (G, 20, 0, "row", False),
        "right__graycode_inverse_row_08_inv": (G, 37, 8, "row", True),
        "left__graycode_inverse_white": (G, 38, None, None, False),
        "right__graycode_inverse_black": (G, 39, None, None, False),
        "left__color_spectrum_col_09": (C, 9, 9, "col", False),
        "right__color_spectrum_row_00": (C, 10, 0, "row", False),
    }
    for sid, (pattern, index, bit, axis, inverse) in expect.items():
        want = {"id": "lcd", "pattern": pattern, "frame": sid.split("__")[1], "index": index, "bit": bit,
                "axis": axis, "inverse": inverse}
        assert {k: getattr(shots[sid].projector, k) for k in want} == want, sid
    # tiny images, with the projector truth beside the usual layers
    left = ds.image("left__graycode_inverse_white")
    assert left.shape == (45, 68, 3) and np.isfinite(left).all() and left.max() > 0
    for cam in ("left", "right"):
        assert {"projector_lcd_uv", "shadow_lcd", "shadow_key", "noshadow"} <= set(ds.manifest.layers(cam))
        assert _lit(ds, cam).mean() > 0.5  # the projector covers most of each view

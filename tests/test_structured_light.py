"""Structured light: rendered Gray-code and colour-spectrum sequences agree with the projector truth.

The decoder here is deliberately plain and independent of generator.scene.patterns: it reads the
manifest's ``shots[].projector`` entries (pattern, frame, bit, axis, inverse), decides each bit
as regular > inverse (FORMATS.md, OpenCV's GrayCodePattern), turns Gray into binary with its
own XOR loop, and compares the code with ``round(projector_<id>_uv)`` over the pixels that the
truth says the projector lights (finite uv and ``shadow_<id> == 255``). No pixel is excluded
for straddling a projector-pixel boundary: a camera pixel integrates its footprint, so a pixel
whose centre lies within a few hundredths of a pixel of a stripe edge decodes to either side
with the samples that land on each side.

The Gray-code scenes use the benchmark's 1024×768 projector and a tiny 160×120 telephoto camera
that sees about 55 × 40 projector pixels around the projector's centre, about 4.3 camera pixels
per projector pixel; the view crosses u = 511.5 and v = 383.5, where every binary bit flips. A
recipe with 1-px stripes on both axes (10 + 10 bits, each with its inverse) must decode to
exactly round(u) and round(v); the shipped ``graycode_inverse`` recipe (10 + 9 bits: its rows
are 2 px, ``row_stripe_px: 2``) to exactly round(u) and round(v) // 2. Required: 99 % of the lit
pixels per axis (98 % on the ball). Measured at 64 spp: 99.5 % (99.7 % on the plane, 98.8 % and
99.0 % on the ball); the shipped recipe 99.4 % and 99.8 %. The misses are camera pixels that
straddle a stripe edge, one projector pixel off.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from generator import io
from generator.cli import app as cli
from generator.dataset import reader as dataset
from generator.dataset.manifest import ShotEntry
from generator.pipeline import render_dataset

from .conftest import ROOT, SCENES

PW, PH = 1024, 768  # the benchmark's LCD projector
FULL = "graycode_1px"  # a recipe file of the test: 1-px stripes on both axes, inverses, white and black
GRAYCODE = "graycode_inverse"  # the shipped recipe: 2-px rows
SPECTRUM = "color_spectrum"
MIN_CORRECT = 0.99  # the requirement, per axis
CAMERA = {"id": "cam", "intrinsics": {"width": 160, "height": 120, "fx": 5000.0, "fy": 5000.0, "cx": 79.5, "cy": 59.5},
          "pose": {"position": [-0.1, -0.9, 1.1], "look_at": [0.0, 0.0, 0.0]}}


def _scene(objects: list[dict], patterns: list[str], size=(PW, PH), fx=1200.0, camera=CAMERA, spp=64) -> dict:
    """A camera and a projector beside it, looking at the origin; lights off in the coding shots."""
    pw, ph = size
    return {
        "name": "structured-light-test",
        "objects": objects,
        "lights": [{"id": "key", "type": "point", "position": [0.6, -0.6, 1.4], "intensity": 5.0}],
        "projectors": [{"id": "lcd", "pattern": GRAYCODE, "brightness": 2.0, "filter": "nearest",
                        "intrinsics": {"width": pw, "height": ph, "fx": fx, "fy": fx,
                                       "cx": pw / 2 - 0.5, "cy": ph / 2 - 0.5},
                        "pose": {"position": [0.3, -0.8, 1.0], "look_at": [0.0, 0.0, 0.0]}}],
        "cameras": [camera],
        # the point light is off in the coding shots (lights: [])
        "shots": [{"id": p.removesuffix(".yaml"), "projector": "lcd", "pattern": p, "lights": []} for p in patterns],
        # max_depth 2: direct light only, so a dark stripe stays dark (no interreflection); 64 spp:
        # a camera pixel straddling a stripe edge decides its bit from enough samples
        "render": {"spp": spp, "max_depth": 2, "seed": 0},
    }


PLANE = {"id": "ground", "shape": "plane", "center": [0, 0, 0], "size": [2.0, 2.0]}
BALL = {"id": "ball", "shape": "sphere", "center": [0.0, 0.0, 0.01], "radius": 0.01}  # 2 cm: half the view


def _render(tmp_path_factory, name: str, data: dict) -> dataset.Dataset:
    tmp = tmp_path_factory.mktemp(name)
    (tmp / f"{FULL}.yaml").write_text(yaml.safe_dump({
        "generator": "graycode", "description": "1-px Gray-code stripes on both axes",
        "params": {"col_stripe_px": 1, "row_stripe_px": 1, "inverse": True, "references": True}}))
    path = tmp / "scene.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return dataset.load(render_dataset(path, tmp / "out"))


@pytest.fixture(scope="module")
def sphere_on_plane(tmp_path_factory, mitsuba):
    return _render(tmp_path_factory, "sphere", _scene([PLANE, BALL], [f"{FULL}.yaml", GRAYCODE]))


@pytest.fixture(scope="module")
def spectrum_plane(tmp_path_factory, mitsuba):
    """The colour spectrum on a 32×24 projector (each stripe many camera pixels wide), with the
    blank (white) pattern as the reference, seen by a 160×120 camera."""
    camera = {**CAMERA, "intrinsics": {**CAMERA["intrinsics"], "fx": 280.0, "fy": 280.0}}
    return _render(tmp_path_factory, "spectrum", _scene([PLANE], [SPECTRUM, "blank"], (32, 24), 37.0, camera, 16))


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


def _stripe_px(pattern: str, axis: str) -> int:
    """The finest stripe width of the recipe along ``axis``: 1 for the test's own, the shipped
    recipe's read from its YAML."""
    if pattern == FULL:
        return 1
    params = yaml.safe_load((ROOT / "patterns" / f"{pattern}.yaml").read_text())["params"]
    return int(params.get(f"{axis}_stripe_px") or 1)


def _coding_shots(ds: dataset.Dataset, cam: str, pattern: str) -> list[ShotEntry]:
    return [s for s in ds.shots if s.camera == cam and s.projector and s.projector.pattern == pattern]


def decode_graycode(ds: dataset.Dataset, cam: str, axis: str, pattern: str = FULL) -> tuple[np.ndarray, int]:
    """(code (H, W) int64, number of bits) of one axis: bit = regular > inverse, Gray → binary."""
    shots = [s for s in _coding_shots(ds, cam, pattern) if s.projector.axis == axis]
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


def _correct_fractions(ds: dataset.Dataset, pattern: str = FULL,
                       cam: str = "cam") -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """axis → (correct (H, W) bool, evaluated (H, W) bool): code == round(u) // stripe (round(v) // stripe)."""
    uv = _projector_uv(ds, cam)
    lit = _lit(ds, cam)
    out = {}
    for k, (axis, size) in enumerate((("col", PW), ("row", PH))):
        code, bits = decode_graycode(ds, cam, axis, pattern)
        stripe = _stripe_px(pattern, axis)
        assert bits == math.ceil(math.log2(math.ceil(size / stripe)))  # OpenCV's ⌈log2⌉ bits per axis
        truth = np.floor(np.where(lit, uv[..., k], 0.0) + 0.5).astype(np.int64)  # round(u), round(v)
        out[axis] = ((code == truth // stripe) & lit, lit)
    return out


def _report(name: str, fractions: dict) -> str:
    return ", ".join(f"{name} {axis}: {c.sum()}/{m.sum()} = {c.sum() / m.sum():.4f}" for axis, (c, m) in
                     fractions.items())


# --------------------------------------------------------------------------------------------
# Gray code


def test_graycode_decodes_to_the_exact_projector_pixel(sphere_on_plane):
    """The 1-px recipe gives every lit camera pixel its projector pixel: code == round(u), round(v)."""
    ds = sphere_on_plane
    fractions = _correct_fractions(ds)
    objects = ds.truth("cam", "objects")
    lit = fractions["col"][1]
    ball, ground = lit & (objects == 2), lit & (objects == 1)
    assert ball.sum() > 3000 and ground.sum() > 10000  # the ball is well inside the coded area
    # the ball casts a projector shadow on the plane; those pixels are not evaluated
    shadowed = (objects == 1) & (ds.truth("cam", "shadow_lcd") == 0)
    assert shadowed.sum() > 500 and (ds.truth("cam", "mask") > 0).all()
    # the view spans ~55 columns and ~40 rows of the projector across its centre, where the
    # binary code of u (v) flips every bit: 511 → 512 (383 → 384)
    uv = np.floor(_projector_uv(ds, "cam")[lit] + 0.5)
    assert len(np.unique(uv[:, 0])) >= 50 and len(np.unique(uv[:, 1])) >= 35
    assert {511, 512} <= set(uv[:, 0].tolist()) and {383, 384} <= set(uv[:, 1].tolist())
    on = {"all": lit, "plane": ground, "ball": ball}
    report = " | ".join(_report(name, {a: (c & m, m) for a, (c, _) in fractions.items()}) for name, m in on.items())
    print(report)
    for axis, (correct, evaluated) in fractions.items():
        assert correct.sum() / evaluated.sum() >= MIN_CORRECT, report
        assert (correct & ground).sum() / ground.sum() >= MIN_CORRECT, report
        # on the ball alone (curved, foreshortened: fewer camera pixels per projector pixel)
        assert (correct & ball).sum() / ball.sum() >= 0.98, report


def test_shipped_graycode_decodes_to_its_stripes(sphere_on_plane):
    """The shipped recipe: exact round(u) (1-px columns, 10 bits), exact round(v) // 2 (9 bits)."""
    fractions = _correct_fractions(sphere_on_plane, GRAYCODE)
    print(_report("shipped", fractions))
    for axis, (correct, evaluated) in fractions.items():
        assert correct.sum() / evaluated.sum() >= MIN_CORRECT, _report("shipped", fractions)


def _erode(mask: np.ndarray) -> np.ndarray:
    """(H, W) bool: pixels of ``mask`` whose four neighbours are in it too."""
    return mask & np.all([np.roll(mask, o, axis=(0, 1)) for o in ((0, 1), (1, 0), (0, -1), (-1, 0))], axis=0)


def test_graycode_references_give_the_shadow_mask(sphere_on_plane):
    """The white reference is bright where the truth says lit and dark in the projector's shadow."""
    ds = sphere_on_plane
    prefix = f"cam__{FULL}"
    white = ds.image(f"{prefix}_white").astype(np.float64).sum(axis=-1)
    black = ds.image(f"{prefix}_black").astype(np.float64).sum(axis=-1)
    lit = _lit(ds, "cam")
    # erode both masks by one pixel: a camera pixel integrates its footprint
    inside, shadow = _erode(lit), _erode(~lit & (ds.truth("cam", "mask") > 0))
    assert (black == 0).all()  # lights off, projector black, direct light only
    # (measured: at least 0.079 of the median, on the ball where the projector grazes it)
    assert (white[inside] > 0.05 * np.median(white[inside])).all()
    assert (white[shadow] == 0).all()


# --------------------------------------------------------------------------------------------
# Colour spectrum (seed 000: S_c = sin((φ_c + i/n)·π)·(G_MAX/2 − 1) + G_MAX/2, φ = 0, 2/3, 4/3)


def _spectrum_levels(i: np.ndarray, n: int, g_max: int = 256) -> np.ndarray:
    """S_R, S_G, S_B grey levels (..., 3) of stripe index i, whole levels as the LCD shows them."""
    phases = np.array([0.0, 2.0 / 3.0, 4.0 / 3.0])
    return np.round(np.sin((phases + i[..., None] / n) * np.pi) * (g_max / 2 - 1) + g_max / 2)


@pytest.mark.parametrize("frame", [f"{SPECTRUM}_col_02", f"{SPECTRUM}_row_01"])
def test_color_spectrum_colours_match_the_pattern_on_a_plane(spectrum_plane, frame):
    plane = spectrum_plane
    shot = plane.shot(f"cam__{frame}")
    meta = shot.projector
    assert meta.pattern == SPECTRUM and meta.frame == frame and shot.lights == ()
    axis, level = meta.axis, meta.bit
    n = 2 ** (level + 1) - 1  # level k → n = 2^(k+1) − 1, i = 0 … n: n + 1 equal stripes
    size, k = (32, 0) if axis == "col" else (24, 1)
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
    white = plane.image("cam__blank").astype(np.float64)[interior]  # the white flood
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

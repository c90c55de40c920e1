"""The projector's texture-pattern library: generators, recipes, descriptors, CLI.

Exact answers where they exist (Gray-code decoding, colour-spectrum formulas, phase
recovery, chessboard squares, descriptors of hand-made images), statistical ones with
tolerances sized from the sampling spread (speckle statistics and coverage).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
import yaml

from generator.cli import patterns as patterns_cli
from generator.errors import UserError
from generator.scene import patterns as P

SMALL = (160, 120)


def _cli(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="plasterbench")
    patterns_cli.add_parser(parser.add_subparsers(dest="command"))
    return patterns_cli.run(parser.parse_args(argv))


def _recipe(tmp_path, data, name="mine.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


# --------------------------------------------------------------------------------------------
# determinism


@pytest.mark.parametrize("gen, params", [("speckle", {}), ("noise", {"grain_px": 2}),
                                         ("noise", {"channels": 3, "blur_px": 1.0})])
def test_random_generators_are_deterministic_from_the_seed(gen, params):
    a = P.generate(gen, SMALL, seed=5, params=params)[0].image
    b = P.generate(gen, SMALL, seed=5, params=params)[0].image
    c = P.generate(gen, SMALL, seed=6, params=params)[0].image
    assert a.dtype == np.float32 and a.min() >= 0 and a.max() <= 1
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
    assert P.generate(gen, SMALL, 5, params=params).sha256 == P.generate(gen, SMALL, 5, params=params).sha256
    assert P.generate(gen, SMALL, 5, params=params).sha256 != P.generate(gen, SMALL, 6, params=params).sha256


GOLDEN_PATTERNS = Path(__file__).resolve().parent / "data" / "golden_patterns.json"
GOLDEN_RESOLUTION = (1024, 768)  # the benchmark's LCD projector, the library's default


def _frame_sha256(image: np.ndarray) -> str:
    """sha256 of a frame's float32 values, with its shape (what the projector is given)."""
    img = np.ascontiguousarray(image, dtype=np.float32)
    return hashlib.sha256(repr(img.shape).encode() + img.tobytes()).hexdigest()


def test_shipped_patterns_are_stable():
    """Every frame of every shipped pattern at 1024×768 has the sha256 pinned in
    tests/data/golden_patterns.json: a recipe's texture must not drift between versions
    (ALGORITHM_VERSION guards it). After an intended change, rewrite the pins with
    PLASTERBENCH_UPDATE_GOLDEN=1 (and bump ALGORITHM_VERSION)."""
    got = {name: {f.id_suffix: _frame_sha256(f.image) for f in P.load_pattern(name, resolution=GOLDEN_RESOLUTION)}
           for name in P.list_patterns()}
    if os.environ.get("PLASTERBENCH_UPDATE_GOLDEN"):
        GOLDEN_PATTERNS.write_text(json.dumps({"resolution": list(GOLDEN_RESOLUTION), "patterns": got},
                                              indent=1, sort_keys=True) + "\n")
    golden = json.loads(GOLDEN_PATTERNS.read_text())
    assert golden["resolution"] == list(GOLDEN_RESOLUTION)
    expected = golden["patterns"]
    assert sorted(got) == sorted(expected), "shipped patterns added or removed: PLASTERBENCH_UPDATE_GOLDEN=1"
    changed = sorted(f"{n}/{f}" for n in got for f in set(got[n]) | set(expected[n])
                     if got[n].get(f) != expected[n].get(f))
    assert not changed, f"{len(changed)} frames differ from the golden patterns: {changed[:10]}"
    assert sum(len(v) for v in got.values()) >= 100  # the Gray codes' 2·(10 + 9) + 2 frames, … all counted
    # a recipe is its generator with the recipe's seed and parameters
    img = P.load_pattern("speckle_jennings", resolution=(64, 48)).frames[0].image
    assert np.array_equal(img, P.speckle((64, 48), seed=3652))


# --------------------------------------------------------------------------------------------
# speckle (seed 003, section III.D)


def test_speckle_dot_parameters_match_the_recipe():
    res, L = (400, 300), 5.0
    dots = P.speckle_dots(res, seed=1, baseline_px=L)
    n = len(dots["x"])
    assert n == round(400 * 300 / L**2) == 4800  # L = sqrt(area / number of speckles)
    assert set(dots) == {"x", "y", "radius_x", "radius_y", "rotation", "intensity"}
    for key, (lo, hi) in {"radius_x": (0.25 * L, 0.80 * L), "radius_y": (0.51 * L, 1.13 * L),
                          "rotation": (0.0, math.pi), "intensity": (0.3, 0.5)}.items():
        v = dots[key]
        assert v.min() >= lo and v.max() <= hi, key
        assert v.min() < lo + 0.01 * (hi - lo) and v.max() > hi - 0.01 * (hi - lo), key  # the whole range is used
    assert -0.5 <= dots["x"].min() and dots["x"].max() < 399.5 and -0.5 <= dots["y"].min() and dots["y"].max() < 299.5
    # "distributed uniformly in the square": r² uniform → E[r²] = (a² + b²)/2,
    # E[r] = 2/3 (b³ − a³)/(b² − a²)
    for key, (a, b) in {"radius_x": (0.25, 0.80), "radius_y": (0.51, 1.13)}.items():
        r = dots[key] / L
        assert np.mean(r**2) == pytest.approx((a * a + b * b) / 2, rel=0.02)
        assert np.mean(r) == pytest.approx(2 / 3 * (b**3 - a**3) / (b * b - a * a), rel=0.02)
    # rotation and intensity uniform: mean at the centre, std = width / sqrt(12)
    assert np.mean(dots["rotation"]) == pytest.approx(math.pi / 2, rel=0.03)
    assert np.std(dots["intensity"]) == pytest.approx(0.2 / math.sqrt(12), rel=0.05)
    # density and size
    assert len(P.speckle_dots(res, seed=1, baseline_px=L, density=2.0)["x"]) == 9600
    big = P.speckle_dots(res, seed=1, baseline_px=L, size=1.5)
    assert big["radius_y"].max() <= 1.13 * 1.5 * L and big["radius_y"].max() > 1.12 * 1.5 * L


def test_speckle_fraction_dark_matches_the_expected_coverage():
    """One speckle (I ≤ 0.5) never darkens a pixel below 0.5, two always do: with Poisson
    coverage λ = Σ π rx ry / (W H) the dark fraction is 1 − e^(−λ)(1 + λ) (≈ 0.458)."""
    res = (512, 384)
    for seed, params in [(1, {"baseline_px": 4.0}), (2, {"baseline_px": 4.0, "density": 0.5}),
                         (3, {"baseline_px": 4.0, "size": 1.3})]:
        dots = P.speckle_dots(res, seed, **params)
        expected = P.speckle_expected_dark_fraction(dots, res)
        img = P.speckle(res, seed, **params)
        d = P.describe(img)
        assert d.dark_threshold == 0.5  # the background is white (max 1)
        assert d.dark_fraction == pytest.approx(expected, abs=0.012), params
    # the study's value, analytically: λ = π E[rx] E[ry] = 1.546
    mean_rx = 2 / 3 * (0.8**3 - 0.25**3) / (0.8**2 - 0.25**2)
    mean_ry = 2 / 3 * (1.13**3 - 0.51**3) / (1.13**2 - 0.51**2)
    lam = math.pi * mean_rx * mean_ry
    assert lam == pytest.approx(1.5465, abs=1e-4)
    assert 1 - math.exp(-lam) * (1 + lam) == pytest.approx(0.4576, abs=1e-4)


def test_speckle_values_inversion_and_offset():
    res = (128, 96)
    dots = P.speckle_dots(res, 4, baseline_px=6.0)
    total = P.speckle_sum(res, dots)
    img = P.speckle(res, 4, baseline_px=6.0)
    assert np.allclose(img, np.clip(1 - total, 0, 1), atol=1e-6)  # negated, raised, clipped (offset 1)
    positive = P.speckle(res, 4, baseline_px=6.0, invert=False)
    assert np.allclose(positive, 1 - img, atol=1e-6)
    literal = P.speckle(res, 4, baseline_px=6.0, offset=2.0)
    assert np.allclose(literal, np.clip(2 - total, 0, 1), atol=1e-6)
    # where exactly one speckle covers a pixel, its value is 1 − I ∈ [0.5, 0.7]
    assert np.all((img[(total > 0) & (total <= 0.5)] >= 0.5 - 1e-6) & (img[(total > 0) & (total <= 0.5)] <= 0.7 + 1e-6))
    assert np.all(img[total == 0] == 1.0)


def test_speckle_ellipse_geometry():
    """One speckle at a known place: rotation 90° swaps the ellipse's extent along x and y."""
    dots = {"x": np.array([40.0]), "y": np.array([30.0]), "radius_x": np.array([10.0]), "radius_y": np.array([4.0]),
            "rotation": np.array([0.0]), "intensity": np.array([1.0])}
    s = P.speckle_sum((80, 60), dots)
    ys, xs = np.nonzero(s)
    assert (xs.min(), xs.max(), ys.min(), ys.max()) == (30, 50, 26, 34)
    yy, xx = np.mgrid[0:60, 0:80]
    assert s.sum() == np.sum(((xx - 40) / 10.0) ** 2 + ((yy - 30) / 4.0) ** 2 <= 1)  # pixel centres inside
    s90 = P.speckle_sum((80, 60), {**dots, "rotation": np.array([math.pi / 2])})
    ys, xs = np.nonzero(s90)
    assert (xs.min(), xs.max(), ys.min(), ys.max()) == (36, 44, 20, 40)
    # wraps around the border
    s_edge = P.speckle_sum((80, 60), {**dots, "x": np.array([0.0])})
    assert s_edge[30, 79] == 1 and s_edge[30, 70] == 1 and s_edge[30, 69] == 0


# --------------------------------------------------------------------------------------------
# Gray code (FORMATS.md)


def _decode(frames, axis: str) -> np.ndarray:
    """A plain decoder: bits MSB first, bit = regular > inverse (or > 0.5), Gray → binary."""
    bits = [f for f in frames if f.kind == "gray" and f.axis == axis and not f.inverse]
    inverse = {f.bit: f.image for f in frames if f.kind == "gray" and f.axis == axis and f.inverse}
    gray = np.zeros(bits[0].image.shape, dtype=np.int64)
    for f in bits:
        on = f.image > inverse[f.bit] if f.bit in inverse else f.image > 0.5
        gray = (gray << 1) | on.astype(np.int64)
    binary = gray.copy()
    shift = gray >> 1
    while shift.any():
        binary ^= shift
        shift >>= 1
    return binary


def test_graycode_decodes_every_projector_pixel_exactly():
    W, H = 1024, 768
    seq = P.generate("graycode", (W, H), params={"inverse": True})  # OpenCV's defaults: 10 + 10, 1-px stripes
    cols, rows = np.meshgrid(np.arange(W), np.arange(H))
    assert np.array_equal(_decode(seq, "col"), cols)
    assert np.array_equal(_decode(seq, "row"), rows)
    assert len(seq) == 2 * (10 + 10) + 2


def test_graycode_benchmark_10_plus_9():
    seq = P.load_pattern("graycode")
    assert seq.resolution == (1024, 768)
    gray = [f for f in seq if f.kind == "gray"]
    assert sum(f.axis == "col" for f in gray) == 10 and sum(f.axis == "row" for f in gray) == 9
    assert [f.id_suffix for f in seq][:2] == ["graycode_col_00", "graycode_col_01"]
    assert [f.id_suffix for f in seq][-3:] == ["graycode_row_08", "graycode_white", "graycode_black"]
    assert np.all(seq["white"].image == 1) and np.all(seq["black"].image == 0)
    cols, rows = np.meshgrid(np.arange(1024), np.arange(768))
    assert np.array_equal(_decode(seq, "col"), cols)
    assert np.array_equal(_decode(seq, "row"), rows // 2)  # the 9th row bit is dropped: 2-px rows
    # the same by bit counts
    by_bits = P.generate("graycode", (1024, 768), params={"col_bits": 10, "row_bits": 9})
    assert [f.id_suffix for f in by_bits] == [f.id_suffix for f in seq]
    assert all(np.array_equal(a.image, b.image) for a, b in zip(by_bits, seq))
    f3 = seq[3]
    meta = f3.metadata()
    assert {k: meta[k] for k in ("pattern", "index", "bit", "axis", "inverse")} == {
        "pattern": "graycode", "index": 3, "bit": 3, "axis": "col", "inverse": False}
    assert f3.info == {"bits": 10, "stripe_px": 1}


def test_graycode_inverse_patterns_and_order():
    seq = P.load_pattern("graycode_inverse", resolution=SMALL)
    ids = [f.id_suffix for f in seq]
    assert ids[:4] == ["graycode_inverse_col_00", "graycode_inverse_col_00_inv", "graycode_inverse_col_01",
                       "graycode_inverse_col_01_inv"]
    for regular, inverse in zip(seq.frames[0:-2:2], seq.frames[1:-2:2]):
        assert not regular.inverse and inverse.inverse and regular.bit == inverse.bit
        assert np.array_equal(inverse.image, 1 - regular.image)
    assert [f.index for f in seq] == list(range(len(seq)))
    # 160 × 120 with 1-px columns, 2-px rows: 8 + 6 bits
    assert sum(f.axis == "col" for f in seq) == 2 * 8 and sum(f.axis == "row" for f in seq) == 2 * 6


def test_gray_code_neighbours_differ_in_one_bit():
    c = np.arange(1023)
    diff = P.gray_encode(c) ^ P.gray_encode(c + 1)
    assert np.all((diff & (diff - 1)) == 0) and np.all(diff > 0)
    assert np.array_equal(P.gray_decode(P.gray_encode(np.arange(4096))), np.arange(4096))


# --------------------------------------------------------------------------------------------
# colour spectrum (seed 000) and phase shift (FORMATS.md)


def test_color_spectrum_channels_match_the_formulas():
    n, g_max, W = 63, 256, 1024
    img = P.color_spectrum((W, 8), n=n, axis="col", g_max=g_max)
    assert img.shape == (8, W, 3) and img.dtype == np.float32
    i = np.arange(W) // (W // (n + 1))  # 64 stripes of 16 px
    for c, phase in enumerate((0.0, 2 / 3, 4 / 3)):
        s = np.sin((phase + i / n) * np.pi) * (g_max / 2 - 1) + g_max / 2
        assert np.allclose(img[0, :, c] * 255, np.round(s), atol=1e-3)
        assert np.all(img[:, :, c] == img[0, :, c])  # vertical stripes
    assert img.max() * 255 == pytest.approx(255, abs=1e-3) and img.min() * 255 == pytest.approx(1, abs=1e-3)
    unquantized = P.color_spectrum((W, 4), n=n, g_max=g_max, quantize=False)
    assert np.allclose(unquantized[0, :, 0] * 255, np.sin(i / n * np.pi) * 127 + 128, atol=1e-3)
    # every stripe index 0 … n appears, and its colour is unique
    colors = {tuple(v) for v in np.round(img[0] * 255).astype(int)}
    assert len(colors) == n + 1
    rows = P.color_spectrum((8, 96), n=11, axis="row")
    assert np.all(rows[:, 0] == rows[:, 7]) and len({tuple(v) for v in rows[:, 0]}) == 12


def test_color_spectrum_benchmark_sequence_is_10_plus_9():
    seq = P.load_pattern("color_spectrum")
    assert [f.axis for f in seq].count("col") == 10 and [f.axis for f in seq].count("row") == 9
    assert [f.info["n"] for f in seq if f.axis == "col"] == [2**k - 1 for k in range(1, 11)]
    finest = seq["col_09"].image
    assert np.array_equal(finest, P.color_spectrum((1024, 768), n=1023, axis="col"))
    # 1-px stripes: 1024 distinct colours before quantisation, only 562 at G_MAX = 256
    exact = P.color_spectrum((1024, 1), n=1023, quantize=False)[0]
    assert len({tuple(v) for v in exact}) == 1024
    assert len({tuple(v) for v in np.round(finest[0] * 255).astype(int)}) == 562
    assert seq["row_08"].image.shape == (768, 1024, 3)


def test_phase_shift_recovers_the_phase():
    period, steps = 24.0, 5
    seq = P.generate("phase_shift", (240, 6), params={"steps": steps, "period_px": period, "axis": "both"})
    cols = [f.image for f in seq if f.axis == "col"]
    rows = [f.image for f in seq if f.axis == "row"]
    assert len(cols) == steps and len(rows) == steps
    x = np.arange(240)
    truth = np.angle(np.exp(2j * np.pi * x / period))
    phi = P.phase_shift_decode(cols)
    err = np.angle(np.exp(1j * (phi - truth[None, :])))
    assert np.abs(err).max() < 1e-5
    phi_rows = P.phase_shift_decode(rows)
    assert np.abs(np.angle(np.exp(1j * (phi_rows[:, 0] - truth[:6])))).max() < 1e-5
    # I_n = A + B cos(φ + 2πn/N) at one pixel
    assert cols[2][0, 7] == pytest.approx(0.5 + 0.5 * math.cos(2 * math.pi * 7 / period + 2 * math.pi * 2 / steps),
                                          abs=1e-6)


# --------------------------------------------------------------------------------------------
# chessboard and uniform


def test_chessboard_squares_and_corners():
    img = P.chessboard((64, 48), square_px=8, offset_px=(3, 2))
    assert img[2, 3] == 1 and img[2 + 7, 3 + 7] == 1  # the square at the offset is white
    assert img[2, 3 + 8] == 0 and img[2 + 8, 3] == 0 and img[2 + 8, 3 + 8] == 1
    assert img[1, 3] == 0 and img[2, 2] == 0  # the neighbours across the offset edge
    corners = P.chessboard_corners((64, 48), square_px=8, offset_px=(3, 2))
    u, v = np.unique(corners[:, 0]), np.unique(corners[:, 1])
    assert np.array_equal(u, 2.5 + 8 * np.arange(8)) and np.array_equal(v, 1.5 + 8 * np.arange(6))
    full = P.load_pattern("chessboard")[0].image
    assert full.shape == (768, 1024) and full.mean() == 0.5
    assert P.chessboard_corners((1024, 768), square_px=64).shape == (15 * 11, 2)


def test_uniform_levels():
    assert np.all(P.uniform(SMALL, level=0.25) == np.float32(0.25))
    rgb = P.uniform(SMALL, level=[1.0, 0.5, 0.0])
    assert rgb.shape == (120, 160, 3) and np.all(rgb[5, 7] == [1.0, 0.5, 0.0])
    assert np.all(P.load_pattern("blank", resolution=SMALL)[0].image == 1)


# --------------------------------------------------------------------------------------------
# descriptors


def test_describe_hand_made_images():
    const = np.full((48, 64), 0.3, dtype=np.float32)
    d = P.describe(const)
    assert d.mean == pytest.approx(0.3) and d.std == 0 and d.dark_fraction == 0
    assert math.isnan(d.acf_width_px)
    checker1 = (np.indices((64, 64)).sum(0) % 2).astype(np.float32)  # 1-px squares: ρ(1) = −1
    d = P.describe(checker1)
    assert (d.mean, d.std, d.dark_fraction) == (0.5, 0.5, 0.5)
    assert d.acf_width_x_px == pytest.approx(0.5) and d.acf_width_y_px == pytest.approx(0.5)
    checker2 = P.chessboard((64, 64), square_px=2)  # ρ(1) = 0, ρ(2) = −1: half maximum at lag ½
    assert P.describe(checker2).acf_width_px == pytest.approx(1.0)
    stripes = P.graycode_image((64, 32), "col", 2, 6)  # period 16: ρ(dx) = 1 − dx/4 near 0
    d = P.describe(stripes)
    assert d.acf_width_x_px == pytest.approx(8.0) and math.isinf(d.acf_width_y_px) and math.isinf(d.acf_width_px)
    half = np.zeros((10, 10))
    half[:, 5:] = 0.8
    assert P.describe(half).dark_fraction == 0.5 and P.describe(half).dark_threshold == pytest.approx(0.4)


@pytest.mark.parametrize("grain", [1, 3, 8])
def test_noise_grain_is_its_autocorrelation_width(grain):
    img = P.noise((384, 384), seed=grain, grain_px=grain)
    d = P.describe(img)
    assert d.acf_width_px == pytest.approx(grain, rel=0.06)
    assert d.mean == pytest.approx(0.5, abs=0.03) and d.std == pytest.approx(1 / math.sqrt(12), rel=0.05)
    blurred = P.noise((384, 384), seed=grain, grain_px=grain, blur_px=2.0)
    assert P.describe(blurred).acf_width_px > d.acf_width_px


# --------------------------------------------------------------------------------------------
# recipes, names, user images


def test_all_named_textures_load():
    textures = P.list_patterns(group="texture")
    assert len(textures) >= 23
    assert "speckle_jennings" in textures
    for name in P.list_patterns():
        seq = P.load_pattern(name, resolution=(128, 96))
        assert len(seq) >= 1 and seq.name == name
        for frame in seq.frames[:3]:
            img = frame.image
            assert img.dtype == np.float32 and img.shape[:2] == (96, 128) and img.ndim in (2, 3)
            assert img.min() >= 0 and img.max() <= 1
            assert frame.id_suffix.startswith(name)
        if name in textures:
            assert not seq.is_sequence and seq.frames[0].id_suffix == name
            assert np.std(seq.frames[0].image) > 0.05, name
    for name in ("graycode", "graycode_inverse", "color_spectrum", "phase_shift", "chessboard", "blank"):
        assert name in P.list_patterns()


@pytest.mark.parametrize("data, path, words", [
    ({"generator": "speckel"}, "generator", "did you mean 'speckle'"),
    ({"generator": "speckle", "params": {"radius_x": "big"}}, "params.radius_x", "expected a list of 2 numbers"),
    ({"generator": "speckle", "params": {"radius_x": [0.8, 0.25]}}, "params.radius_x", "min <= max"),
    ({"generator": "speckle", "params": {"densty": 2}}, "params", "did you mean 'density'"),
    ({"generator": "noise", "params": {"grain_px": 0}}, "params.grain_px", "must be >= 1, got 0"),
    ({"generator": "noise", "params": {"distribution": "gauss"}}, "params.distribution", "one of 'uniform'"),
    ({"generator": "graycode", "params": {"col_bits": 12}}, "params.col_bits", "at most 10 bits"),
    ({"generator": "graycode", "params": {"row_bits": 9, "row_stripe_px": 2}}, "params.row_stripe_px", "not both"),
    ({"generator": "color_spectrum", "params": {"n": 5000}}, "params.n", "n must be"),
    ({"generator": "phase_shift", "params": {"amplitude": 0.8}}, "params.amplitude", "within [0, 1]"),
    ({"generator": "uniform", "params": {"level": 2}}, "params.level", "within [0, 1]"),
    ({"generator": "uniform", "seed": -1}, "seed", "must be >= 0"),
    ({"generator": "uniform", "colour": 1}, "", "unknown key 'colour'"),
    ({"params": {}}, "", "missing required key 'generator'"),
])
def test_bad_recipes_raise_user_errors_with_the_key_path(tmp_path, data, path, words):
    file = _recipe(tmp_path, data)
    with pytest.raises(UserError) as exc:
        P.load_pattern(str(file))
    err = exc.value
    assert err.file == str(file)
    assert (err.path or "") == path
    assert words in str(err)
    assert str(err).startswith(f"{file}: {path + ': ' if path else ''}")


def test_unknown_name_and_bad_yaml(tmp_path):
    with pytest.raises(UserError, match="did you mean 'speckle_jennings'"):
        P.load_pattern("speckle_jenings")
    (tmp_path / "broken.yaml").write_text("generator: [speckle\n")
    with pytest.raises(UserError, match="line 2, column 1: YAML syntax error"):
        P.load_pattern("broken", search_dir=tmp_path)
    (tmp_path / "mine.yaml").write_text("generator: noise\nseed: 3\nresolution: [32, 16]\nparams: {grain_px: 4}\n")
    seq = P.load_pattern("mine", search_dir=tmp_path)
    assert seq.resolution == (32, 16) and seq[0].id_suffix == "mine"
    assert np.array_equal(seq[0].image, P.noise((32, 16), 3, grain_px=4))
    assert P.load_pattern("mine", resolution=(20, 10), search_dir=tmp_path).resolution == (20, 10)


def test_user_images(tmp_path):
    from generator.io import write_exr, write_png

    grey = (np.arange(48 * 64).reshape(48, 64) % 256).astype(np.uint8)
    write_png(tmp_path / "grey.png", grey)
    seq = P.load_pattern(str(tmp_path / "grey.png"))
    assert seq.generator == "image" and seq.resolution == (64, 48) and seq[0].id_suffix == "grey"
    assert np.allclose(seq[0].image, grey / 255.0)
    red = grey.astype(np.uint16) * 257
    rgb16 = np.stack([red, np.zeros_like(red), np.full_like(red, 65535)], axis=-1)
    write_png(tmp_path / "rgb16.png", rgb16)
    img = P.load_pattern("rgb16.png", base_dir=tmp_path)[0].image
    assert img.shape == (48, 64, 3) and np.allclose(img[..., 0], grey / 255.0) and np.all(img[..., 2] == 1)
    write_exr(tmp_path / "ramp.exr", {"Y": np.linspace(0, 1, 64 * 48, dtype=np.float32).reshape(48, 64)})
    assert P.load_pattern(str(tmp_path / "ramp.exr"), resolution=(64, 48))[0].image[-1, -1] == 1
    with pytest.raises(UserError, match="the projector has 1024×768"):
        P.load_pattern(str(tmp_path / "grey.png"), resolution=(1024, 768))
    write_exr(tmp_path / "hot.exr", {"Y": np.full((4, 4), 3.0, np.float32)})
    with pytest.raises(UserError, match=r"must lie in \[0, 1\]"):
        P.load_pattern(str(tmp_path / "hot.exr"))
    with pytest.raises(UserError, match="no such image"):
        P.load_pattern(str(tmp_path / "missing.png"))
    (tmp_path / "named.png").write_bytes((tmp_path / "grey.png").read_bytes())
    assert P.load_pattern("named", search_dir=tmp_path).sha256 == seq.sha256


# --------------------------------------------------------------------------------------------
# CLI


def test_cli_render_describe_list(tmp_path, capsys):
    from generator.io import read_png

    out = tmp_path / "s.png"
    assert _cli(["patterns", "render", "speckle_jennings", "--out", str(out), "--resolution", "64x48"]) == 0
    png = read_png(out)
    assert png.shape == (48, 64) and png.dtype == np.uint8
    assert np.array_equal(png, np.round(P.speckle((64, 48), 3652) * 255).astype(np.uint8))
    assert _cli(["patterns", "render", "graycode", "--out", str(tmp_path / "gc"), "--resolution", "32x16"]) == 0
    assert sorted(p.name for p in (tmp_path / "gc").iterdir())[:2] == ["graycode_black.png", "graycode_col_00.png"]
    assert len(list((tmp_path / "gc").iterdir())) == 5 + 3 + 2  # 32 columns: 5 bits; 16 rows at 2 px: 3 bits
    assert _cli(["patterns", "render", "graycode", "--frame", "col_03", "--out", str(tmp_path / "c3.png"),
                 "--resolution", "32x16", "--bit-depth", "16"]) == 0
    assert read_png(tmp_path / "c3.png").max() == 65535
    capsys.readouterr()
    assert _cli(["patterns", "describe", "graycode", "--resolution", "32x16"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 10 and lines[0].startswith("graycode_col_00") and "acf width" in lines[0]
    assert _cli(["patterns", "list", "--group", "texture"]) == 0
    listed = capsys.readouterr().out.strip().splitlines()
    assert len(listed) == len(P.list_patterns(group="texture")) >= 23
    with pytest.raises(UserError, match="give --frame K"):
        _cli(["patterns", "render", "graycode", "--out", str(tmp_path / "x.png")])
    with pytest.raises(UserError, match="WIDTHxHEIGHT"):
        _cli(["patterns", "describe", "blank", "--resolution", "big"])
    with pytest.raises(UserError, match="no frame 'col_99'"):
        _cli(["patterns", "describe", "graycode", "--frame", "col_99"])


def test_library_imports_no_renderer():
    """generator.scene.patterns is numpy-only (PNG/EXR readers are imported lazily from generator.io)."""
    import ast
    import importlib
    import inspect
    import pkgutil

    # The package face and every module of the package (one per generator family, loading, ...).
    modules = [P] + [importlib.import_module(f"{P.__name__}.{m.name}") for m in pkgutil.iter_modules(P.__path__)]
    assert len(modules) > 1
    for module in modules:
        tree = ast.parse(inspect.getsource(module))
        nodes = list(ast.walk(tree))
        imported = {a.name.split(".")[0] for node in nodes if isinstance(node, (ast.Import, ast.ImportFrom))
                    for a in node.names} | {(node.module or "").split(".")[0] for node in nodes
                                            if isinstance(node, ast.ImportFrom)}
        assert "mitsuba" not in imported and "drjit" not in imported and "cv2" not in imported, module.__name__

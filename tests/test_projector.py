"""The projector honours its full K; projector-correspondence and shadow ground truth are right."""

from __future__ import annotations

import numpy as np
import pytest

from generator.dataset import reader as dataset
from generator import io
from generator.pipeline import render_dataset

PW, PH = 40, 30  # projector pixels


def _scene(patterns: dict[str, str], lights=()):
    return {
        "name": "projector-test",
        "objects": [{"id": "ground", "shape": "plane", "center": [0, 0, 0], "size": [2.0, 2.0]},
                    {"id": "ball", "shape": "sphere", "center": [0.05, 0.02, 0.06], "radius": 0.06}],
        "lights": [{"id": "key", "type": "point", "position": [0.9, 0.1, 0.45], "intensity": 5.0}],
        "projectors": [{"id": "lcd", "pattern": next(iter(patterns.values())), "filter": "bilinear",
                        "intrinsics": {"width": PW, "height": PH, "fx": 60.0, "fy": 68.0, "cx": 17.3, "cy": 16.1},
                        "pose": {"position": [-0.25, -0.9, 1.0], "look_at": [0, 0, 0]}}],
        "cameras": [{"id": "cam", "intrinsics": {"width": 96, "height": 72, "fx": 110.0, "fy": 110.0,
                                                 "cx": 47.5, "cy": 35.5},
                     "pose": {"position": [0.2, -1.0, 1.1], "look_at": [0, 0, 0]}}],
        "shots": [{"id": gid, "projector": "lcd", "pattern": pat, "lights": list(lights)} for gid, pat in
                  patterns.items()] + [{"id": "keyonly", "lights": ["key"]}],
        "render": {"spp": 256, "max_depth": 2, "seed": 0},
    }


@pytest.fixture(scope="module")
def projected(tmp_path_factory, mitsuba):
    tmp = tmp_path_factory.mktemp("proj")
    u, v = np.meshgrid(np.arange(PW), np.arange(PH))
    io.write_exr_rgb(tmp / "white.exr", np.ones((PH, PW, 3), np.float32))
    ramp_u = ((u + 0.5) / PW * 0.9 + 0.05).astype(np.float32)
    ramp_v = ((v + 0.5) / PH * 0.9 + 0.05).astype(np.float32)
    io.write_exr_rgb(tmp / "ramp_u.exr", np.repeat(ramp_u[..., None], 3, -1))
    io.write_exr_rgb(tmp / "ramp_v.exr", np.repeat(ramp_v[..., None], 3, -1))
    import yaml

    path = tmp / "scene.yaml"
    path.write_text(yaml.safe_dump(_scene({"white": "white.exr", "ramp_u": "ramp_u.exr", "ramp_v": "ramp_v.exr"})))
    return dataset.load(render_dataset(path, tmp / "out"))


def test_manifest_lists_projector_and_pattern(projected):
    shots = {s.id: s for s in projected.manifest.shots}
    assert set(shots) == {"cam__white", "cam__ramp_u", "cam__ramp_v", "cam__keyonly"}
    assert shots["cam__ramp_u"].projector.id == "lcd" and shots["cam__ramp_u"].lights == ()
    assert shots["cam__keyonly"].projector is None and shots["cam__keyonly"].lights == ("key",)
    proj = io.read_json(projected.root / projected.manifest.projectors["lcd"].file)
    assert proj["K"] == [[60.0, 0.0, 17.3], [0.0, 68.0, 16.1], [0.0, 0.0, 1.0]]


def test_rendered_texture_lands_where_projector_uv_says(projected):
    """u/v ramps divided by a white render give the projector pixel each camera pixel sees."""
    white = projected.image("cam__white")[..., 0].astype(np.float64)
    uv = np.stack([io.read_exr(projected.root / "truth/cam/projector_lcd_uv.exr")[c] for c in "uv"], -1)
    lit = np.isfinite(uv[..., 0]) & (white > 1e-6)
    # stay one projector pixel inside the pattern: the border texels are black
    inner = lit & (uv[..., 0] > 0.5) & (uv[..., 0] < PW - 1.5) & (uv[..., 1] > 0.5) & (uv[..., 1] < PH - 1.5)
    assert inner.sum() > 1000
    # a camera pixel integrates its footprint; keep pixels not split by the ball's silhouette
    objects = projected.truth("cam", "objects").astype(int)
    same = np.ones_like(inner)
    for dy, dx in ((0, 1), (1, 0), (0, -1), (-1, 0)):
        same &= np.roll(objects, (dy, dx), axis=(0, 1)) == objects
        inner &= np.roll(lit, (dy, dx), axis=(0, 1))  # and not split by the ball's projector shadow
    inner &= same
    white = np.where(white > 0, white, np.nan)
    u_meas = (projected.image("cam__ramp_u")[..., 0] / white - 0.05) / 0.9 * PW - 0.5
    v_meas = (projected.image("cam__ramp_v")[..., 0] / white - 0.05) / 0.9 * PH - 0.5
    err = np.hypot(u_meas - uv[..., 0], v_meas - uv[..., 1])[inner]
    assert np.median(err) < 0.01 and err.max() < 0.05, (np.median(err), err.max())
    # outside the projector's reach the white render is dark
    unlit = ~np.isfinite(uv[..., 0]) & same & (projected.truth("cam", "mask") > 0)
    for dy in range(-2, 3):
        for dx in range(-2, 3):  # two pixels away from any lit pixel
            unlit &= ~np.roll(np.isfinite(uv[..., 0]), (dy, dx), axis=(0, 1))
    white = np.nan_to_num(white)
    assert unlit.sum() > 100 and np.percentile(white[unlit], 99) < 1e-3 * white[inner].mean()


def test_shadow_truth_agrees_with_the_key_light_render(projected):
    key = projected.image("cam__keyonly")[..., 0].astype(np.float64)
    shadow = projected.truth("cam", "shadow_key")
    plane = projected.truth("cam", "objects") == 1
    P = projected.truth("cam", "position").astype(np.float64)
    L = np.array([0.9, 0.1, 0.45])
    d2 = np.sum((L - P) ** 2, axis=-1)
    direct = 0.8 / np.pi * 5.0 * (L[2] - P[..., 2]) / np.sqrt(d2) / d2  # ρ/π · I · cos / r² on z = 0
    shadowed, lit = plane & (shadow == 0), plane & (shadow == 255)
    # erode: keep pixels whose 4 neighbours agree (pixels integrate their footprint)
    shadowed, lit = (m & np.all([np.roll(m, o, axis=(0, 1)) for o in ((0, 1), (1, 0), (0, -1), (-1, 0))], axis=0)
                     for m in (shadowed, lit))
    assert shadowed.sum() > 50 and lit.sum() > 1000
    ratio = np.abs(key[lit] / direct[lit] - 1)  # lit: the direct term (max_depth 2: nothing else)
    assert np.median(ratio) < 1e-3 and np.percentile(ratio, 99) < 0.05
    assert (key[shadowed] < 0.2 * direct[shadowed]).all()  # shadowed: only light bounced off the ball
    noshadow = projected.truth("cam", "noshadow")
    assert ((noshadow == 255) <= ((shadow == 255) & (projected.truth("cam", "shadow_lcd") == 255))).all()


def test_lcd_fill_factor_darkens_by_the_emitting_area(tmp_path, mitsuba):
    """fill_factor 0.5 → 6 of 8 sub-texels per axis emit (36/64 of the area): the plane gets that
    share of the light, and a camera finer than the LCD raster sees the dark grid."""
    import yaml

    from generator.cameras.projector import lit_subtexels

    io.write_exr_rgb(tmp_path / "white.exr", np.ones((PH, PW, 3), np.float32))
    means = {}
    for fill in (1.0, 0.5):
        data = _scene({"white": "white.exr"})
        data["objects"] = data["objects"][:1]
        data["projectors"][0]["fill_factor"] = fill
        data["projectors"][0]["pose"] = {"position": [0.0, 0.0, 1.0], "look_at": [0, 0, 0], "up": [0, 1, 0]}
        data["cameras"][0]["pose"] = {"position": [0.0, 0.0, 1.0], "look_at": [0, 0, 0], "up": [0, 1, 0]}
        data["cameras"][0]["intrinsics"] = {"width": 160, "height": 120, "fx": 960.0, "fy": 960.0,
                                            "cx": 79.5, "cy": 59.5}  # ~14 camera px per LCD pixel
        data["shots"] = data["shots"][:1]
        data["render"] = {"spp": 16, "max_depth": 2, "seed": 0}
        path = tmp_path / f"fill{fill}.yaml"
        path.write_text(yaml.safe_dump(data))
        ds = dataset.load(render_dataset(path, tmp_path / f"out{fill}"))
        img = ds.image("cam__white")[..., 0].astype(np.float64)
        means[fill] = img.mean()
        if fill < 1:
            assert img.std() / img.mean() > 0.3  # the raster is resolved: dark lines between pixels
        else:
            assert img.std() / img.mean() < 0.05
    expected = (lit_subtexels(0.5) / 8) ** 2
    assert expected == 36 / 64
    # the view holds about 10 × 7 LCD cells; its cut edge cells move the mean by up to ~2 %
    assert abs(means[0.5] / means[1.0] - expected) < 0.03 * expected


def test_unsafe_shot_ids_and_unknown_patterns_are_user_errors(tmp_path, capsys):
    import yaml

    from generator.cli import app as cli

    io.write_exr_rgb(tmp_path / "my pattern.exr", np.ones((PH, PW, 3), np.float32))
    path = tmp_path / "scene.yaml"
    path.write_text(yaml.safe_dump(_scene({"odd": "my pattern.exr"})))
    assert cli.main(["render", str(path), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert f"{path}: shots: shot id 'cam__my pattern'" in capsys.readouterr().err
    path.write_text(yaml.safe_dump(_scene({"typo": "speckle_jenings"})))
    assert cli.main(["render", str(path), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert f"{path}: projectors[0].pattern: unknown pattern 'speckle_jenings' (did you mean 'speckle_jennings'?)" \
        in err and "Traceback" not in err
    assert cli.main(["validate", str(path)]) == 2  # validate loads the patterns too

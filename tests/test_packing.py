"""Three monochrome frames packed into one RGB render equal three separate renders, bit for bit."""

from __future__ import annotations

import json

import numpy as np
import yaml

from generator.dataset import reader as dataset
from generator import io
from generator.pipeline import render_dataset


def _scene(pack: bool, albedo=0.8) -> dict:
    return {
        "name": "packing",
        "objects": [{"id": "ground", "shape": "plane", "center": [0, 0, 0], "size": [2.0, 2.0],
                     "material": {"type": "diffuse", "albedo": albedo}},
                    {"id": "ball", "shape": "sphere", "center": [0.0, 0.0, 0.08], "radius": 0.08}],
        "lights": [{"id": "fill", "type": "ambient", "radiance": 0.02}],
        "projectors": [{"id": "lcd", "pattern": "graycode",
                        "intrinsics": {"width": 64, "height": 48, "fx": 90.0, "fy": 90.0, "cx": 31.5, "cy": 23.5},
                        "pose": {"position": [-0.2, -0.9, 1.0], "look_at": [0, 0, 0]}}],
        "cameras": [{"id": "cam", "intrinsics": {"width": 80, "height": 60, "fx": 90.0, "fy": 90.0,
                                                 "cx": 39.5, "cy": 29.5},
                     "pose": {"position": [0.15, -1.0, 1.0], "look_at": [0, 0, 0]}}],
        "shots": [{"id": "sl", "projector": "lcd"}],
        "render": {"spp": 16, "max_depth": 3, "seed": 3, "pack_channels": pack},
    }


def _render(tmp_path, name, data):
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data))
    return dataset.load(render_dataset(path, tmp_path / name))


def test_packed_equals_separate(tmp_path, mitsuba):
    packed = _render(tmp_path, "packed", _scene(True))
    separate = _render(tmp_path, "separate", _scene(False))
    shots = [s.id for s in packed.shots]
    # the benchmark's 10 + 9 recipe at 64×48: 6 column bits, 5 row bits (2-px rows), white, black
    assert len(shots) == 6 + 5 + 2
    jobs = [j for j in packed.manifest.jobs if j.startswith("shot/")]
    assert len(jobs) == 5  # 13 frames in units of at most 3
    assert packed.shot(shots[0]).packed_with == tuple(shots[:3])
    assert separate.shot(shots[0]).packed_with is None
    for sid in shots:
        a, b = packed.image(sid), separate.image(sid)
        assert np.array_equal(a, b), sid  # bit for bit
        assert np.array_equal(packed.image(sid, "png"), separate.image(sid, "png")), sid  # same exposure too
        assert packed.shot(sid).seed == separate.shot(sid).seed
    exposures = {packed.manifest.exposure[sid] for sid in shots}
    assert len(exposures) == 1  # one exposure for the whole sequence, as a real capture
    assert packed.shot(shots[3]).projector.kind == "gray"
    white = packed.image(shots[-2])
    assert white.mean() > 10 * packed.image(shots[-1]).mean()  # the white reference is lit, black is not


def test_colour_scene_is_not_packed(tmp_path, mitsuba):
    ds = _render(tmp_path, "colour", _scene(True, albedo=[0.8, 0.7, 0.6]))
    assert all(s.packed_with is None for s in ds.shots)
    jobs = json.loads((ds.root / "manifest.json").read_text())["jobs"]
    assert len([j for j in jobs if j.startswith("shot/")]) == 13
    img = io.read_exr(ds.root / ds.shots[-2].images.exr)
    assert img["R"].mean() > img["B"].mean()  # the colour is really rendered

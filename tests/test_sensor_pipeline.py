"""The sensor section of a camera shapes the delivered PNG; the linear EXR stays noiseless."""

from __future__ import annotations

import numpy as np
import yaml

from generator.dataset import reader as dataset
from generator.pipeline import render_dataset


def _scene(sensor: dict) -> dict:
    # a plane 1 m under a white projector looking straight down: L = albedo · brightness / z² =
    # 0.8 · 0.625 = 0.5 everywhere, without Monte-Carlo noise (direct light from a point source)
    return {"name": "flat", "objects": [{"id": "ground", "shape": "plane", "center": [0, 0, 0], "size": [4, 4]}],
            "projectors": [{"id": "lcd", "pattern": "blank", "brightness": 0.625,
                            "intrinsics": {"width": 64, "height": 48, "fx": 40.0, "fy": 40.0, "cx": 31.5,
                                           "cy": 23.5},
                            "pose": {"position": [0, 0, 1], "look_at": [0, 0, 0], "up": [0, 1, 0]}}],
            "cameras": [{"id": "cam", "intrinsics": {"width": 32, "height": 24, "fx": 30.0, "fy": 30.0,
                                                     "cx": 15.5, "cy": 11.5},
                         "pose": {"position": [0, 0, 1], "look_at": [0, 0, 0], "up": [0, 1, 0]},
                         "sensor": sensor}],
            "render": {"spp": 16, "max_depth": 2, "seed": 0}}


def _render(tmp_path, name, sensor):
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(_scene(sensor)))
    return dataset.load(render_dataset(path, tmp_path / name))


def test_flat_patch_8bit_code_value(tmp_path, mitsuba):
    """EV 0: radiance 1 fills the full well, so radiance 0.5 is 50 % → sRGB 0.7354 → code 188."""
    ds = _render(tmp_path, "ideal8", {"exposure": {"mode": "ev", "ev": 0.0}, "bit_depth": 8})
    png = ds.image("cam", "png")
    assert png.dtype == np.uint8
    assert np.abs(ds.image("cam")[..., 0] - 0.5).max() < 1e-5  # the linear EXR: exactly 0.5
    assert (png == round(255 * (1.055 * 0.5 ** (1 / 2.4) - 0.055))).all()  # 188 everywhere


def test_noisy_sensor_is_seeded_and_has_the_model_variance(tmp_path, mitsuba):
    sensor = {"exposure": {"mode": "ev", "ev": 0.0}, "full_well": 4000, "read_noise": 5.0, "bit_depth": 16,
              "encoding": "linear"}
    a = _render(tmp_path, "a", sensor)
    b = _render(tmp_path, "b", sensor)
    assert np.array_equal(a.image("cam", "png"), b.image("cam", "png"))  # seeded: reproducible
    dn = a.image("cam", "png").astype(np.float64)
    # gain (auto) = (2^16 − 1)/4000 DN/e−; mean 2000 e−: var = g²·(2000 + 5²) DN²
    g = 65535 / 4000
    assert abs(dn.mean() / (g * 2000) - 1) < 0.01
    assert abs(dn.var() / (g * g * (2000 + 25)) - 1) < 0.15  # 768 pixels: ±5 % sampling error
    assert np.abs(a.image("cam")[..., 0] - 0.5).max() < 1e-5  # the EXR stays noiseless


def test_a_sequence_keeps_the_sensors_exposure_rule(tmp_path, mitsuba):
    """A Gray-code sequence shares one exposure, chosen by the camera's own rule (here EV 0 → 1)."""
    data = _scene({"exposure": {"mode": "ev", "ev": 0.0}, "bit_depth": 8})
    data["projectors"][0]["pattern"] = "graycode"
    data["shots"] = [{"id": "sl", "projector": "lcd"}]
    path = tmp_path / "seq.yaml"
    path.write_text(yaml.safe_dump(data))
    ds = dataset.load(render_dataset(path, tmp_path / "seq"))
    assert len(ds.shots) > 10
    assert set(ds.manifest.exposure.values()) == {1.0}

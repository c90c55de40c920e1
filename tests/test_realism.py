"""``realism: realistic`` (generator.scene.realism): every error source of the imperfect
laboratory, filled in where the scene leaves it out, and nothing else changed.

Known answers: the values the preset documents, key by key; the scene's own keys win; the
pitch rule; a render of a tiny sphere scene with the preset keeps every ray-cast truth layer of
the ideal render bit for bit (calibration, sensor, diffraction, subsurface and projector defocus
change the images and the delivered files, never the geometry), and its delivered cameras are
the exact ones perturbed by the preset's σ.
"""

from __future__ import annotations

import copy
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from generator import api, dataset
from generator.errors import UserError
from generator.pipeline.overrides import Overrides, apply_overrides
from generator.pipeline.run import render_dataset
from generator.scene import realism
from generator.scene.load import scene_from_data

ROOT = Path(__file__).resolve().parent.parent
SCENES = ROOT / "scenes"


def _tiny(level: str | None) -> dict:
    data = yaml.safe_load((SCENES / "sphere_on_plane.yaml").read_text())
    data["cameras"][0]["intrinsics"] = {"width": 40, "height": 30, "fx": 50.0, "fy": 50.0, "cx": 19.3, "cy": 14.6}
    data["projectors"] = [{"id": "lcd", "intrinsics": {"width": 64, "height": 48, "fx": 90.0, "fy": 90.0,
                                                       "cx": 31.5, "cy": 23.5},
                           "pose": {"position": [0.1, -1.1, 1.0], "look_at": [0.0, 0.0, 0.05]},
                           "pattern": "noise_4px", "brightness": 1.0}]
    data["render"]["spp"] = 4
    if level is not None:
        data["realism"] = level
    return data


def test_realistic_fills_the_documented_values():
    data = _tiny("realistic")
    data["objects"].append({"id": "art", "shape": "gentle_sine", "position": [0.3, 0.0, 0.0]})
    out = realism.apply_realism(data)
    assert "realism" not in out and data["realism"] == "realistic"  # a copy; the key is consumed
    cam = out["cameras"][0]
    assert cam["calibration"] == realism.CAMERA_CALIBRATION
    sensor = cam["sensor"]
    for key, value in realism.SENSOR.items():
        assert sensor[key] == value
    assert sensor["diffraction"] == {"f_number": 5.6, "pixel_pitch_um": realism.DEFAULT_PIXEL_PITCH_UM}
    proj = out["projectors"][0]
    assert proj["calibration"]["sigma_focal_px"] == 2 * realism.CAMERA_CALIBRATION["sigma_focal_px"]
    assert proj["calibration"]["sigma_distortion"] == [2 * s for s in realism.CAMERA_CALIBRATION["sigma_distortion"]]
    assert proj["lens"]["focus_distance"] == pytest.approx(np.linalg.norm(np.subtract([0.1, -1.1, 1.0],
                                                                                     [0.0, 0.0, 0.05])), abs=1e-6)
    assert proj["lens"]["focal_mm"] == 20.0 and proj["lens"]["f_number"] == 1.6
    ball, ground, art = out["objects"]
    assert ball["material"] == {"type": "plaster", "albedo": 0.8, "mean_free_path_mm": 0.1}
    assert ground.get("material", "plaster") == "plaster"  # a plane has no inside
    assert art["layers"] == {"height_mm": 0.016} and art["roughness"]["rms_um"] == 2.5
    assert "sampler" not in out["render"]  # the diffusion model needs no independent sampler
    scene = scene_from_data(data)  # and it validates
    assert scene.cameras[0].sensor.diffraction.f_number == 5.6
    assert scene.objects[0].material.subsurface_model == "diffusion"
    # a volumetric plaster's random walks get the independent sampler
    data["objects"][0]["material"] = {"type": "plaster", "subsurface_model": "volumetric"}
    out = realism.apply_realism(data)
    assert out["objects"][0]["material"]["mean_free_path_mm"] == 0.1
    assert out["render"]["sampler"] == "independent"


def test_the_scene_s_own_keys_win():
    data = _tiny("realistic")
    data["cameras"][0]["calibration"] = {"sigma_focal_px": 1.0}
    data["cameras"][0]["sensor"] = {"bit_depth": 16, "diffraction": {"f_number": 11, "pixel_pitch_um": 4.0}}
    data["objects"][0]["material"] = {"type": "plaster", "mean_free_path_mm": 0.3}
    data["projectors"][0]["lens"] = {"focal_mm": 30.0, "f_number": 4.0, "focus_distance": 2.0}
    data["render"]["sampler"] = "stratified"
    out = realism.apply_realism(data)
    cam = out["cameras"][0]
    assert cam["calibration"] == {"sigma_focal_px": 1.0}
    assert cam["sensor"]["bit_depth"] == 16 and cam["sensor"]["diffraction"]["f_number"] == 11
    assert cam["sensor"]["bayer"] == "RGGB"  # the keys it leaves out are filled
    assert out["objects"][0]["material"] == {"type": "plaster", "mean_free_path_mm": 0.3, "albedo": 0.8}
    assert out["projectors"][0]["lens"]["focal_mm"] == 30.0
    assert out["render"]["sampler"] == "stratified"
    # a diffuse (not plaster) object keeps its material
    data["objects"][0]["material"] = {"type": "diffuse", "albedo": 0.5}
    assert realism.apply_realism(data)["objects"][0]["material"] == {"type": "diffuse", "albedo": 0.5}


def test_subsurface_off_by_a_null_keeps_the_rest_on():
    """``mean_free_path_mm: null`` in the scene is the scene's own key: no subsurface, so no
    independent sampler either; every other source stays on."""
    data = _tiny("realistic")
    data["objects"][0]["material"] = {"type": "plaster", "mean_free_path_mm": None}
    out = realism.apply_realism(data)
    assert out["objects"][0]["material"] == {"type": "plaster", "mean_free_path_mm": None, "albedo": 0.8}
    assert "sampler" not in out["render"]
    assert out["projectors"][0]["lens"]["f_number"] == 1.6 and out["cameras"][0]["sensor"]["bayer"] == "RGGB"
    scene = scene_from_data(copy.deepcopy(data), "tiny.yaml")
    assert not scene.objects[0].material.subsurface


def test_ideal_and_no_key_change_nothing():
    base = _tiny(None)
    assert realism.apply_realism(base) is base
    assert realism.apply_realism(_tiny("ideal")) == base
    assert scene_from_data(_tiny("ideal")) == scene_from_data(base)


def test_pixel_pitch_rule():
    assert realism.pixel_pitch_um({"pixel_pitch_um": 3.45}) == 3.45  # a distance sweep's own sensor
    assert realism.pixel_pitch_um({"lens": {"pixel_pitch_um": 9.0}}) == 9.0
    # the benchmark's delivered pixel: 28.7 mm / 3504 px scaled by 2909.1 / 6104.5
    assert realism.pixel_pitch_um({"intrinsics": {"preset": "isprs_benchmark"}}) == pytest.approx(17.187, abs=1e-3)
    assert realism.pixel_pitch_um({"intrinsics": {"width": 10}}) == realism.DEFAULT_PIXEL_PITCH_UM


def test_a_resolution_scale_keeps_the_blur_on_the_sensor():
    scene = scene_from_data(_tiny("realistic"))
    half = apply_overrides(scene, Overrides(resolution_scale=0.5))
    assert half.cameras[0].sensor.diffraction.pixel_pitch_um == pytest.approx(2 * realism.DEFAULT_PIXEL_PITCH_UM)


def test_every_shipped_scene_takes_it():
    for path in sorted(SCENES.glob("*.yaml")):
        data = yaml.safe_load(path.read_text())
        data["realism"] = "realistic"
        scene = scene_from_data(data, file=str(path))
        assert all(b.calibration is not None for b in scene.acquisition), path


@pytest.mark.parametrize("value, message", [
    ("realstic", "realism: expected one of ideal, realistic, got 'realstic' (did you mean 'realistic'?)"),
    (3, "realism: expected one of ideal, realistic, got 3"),
])
def test_a_bad_level_is_one_clean_error(value, message):
    data = _tiny(None)
    data["realism"] = value
    with pytest.raises(UserError) as exc:
        scene_from_data(data, file="s.yaml")
    assert str(exc.value) == f"s.yaml: {message}"


def test_a_projector_without_look_at_needs_a_lens():
    data = _tiny("realistic")
    data["projectors"][0]["pose"] = {"R": np.eye(3).tolist(), "t": [0.0, 0.0, 1.0]}
    with pytest.raises(UserError) as exc:
        scene_from_data(data, file="s.yaml")
    assert str(exc.value).startswith("s.yaml: projectors[0]: realism: realistic focuses the projector's lens")


def test_the_command_line_takes_it_as_a_setting(tmp_path):
    cmd = [sys.executable, "-m", "generator", "validate", str(SCENES / "sphere_on_plane.yaml")]
    ok = subprocess.run(cmd + ["--set", "realism=realistic"], capture_output=True, text=True)
    assert ok.returncode == 0, ok.stderr
    bad = subprocess.run(cmd + ["--set", "realism=real"], capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "Traceback" not in bad.stderr
    assert "expected one of ideal, realistic, got 'real'" in bad.stderr


@pytest.fixture(scope="module")
def pair_of_renders(tmp_path_factory, mitsuba):
    root = tmp_path_factory.mktemp("realism")
    out = {}
    for level in ("ideal", "realistic"):
        scene = api.load_scene(_tiny(level), SCENES, name=f"{level}.yaml")
        render_dataset(scene, root / level, overrides=Overrides(spp=4))
        out[level] = dataset.load(root / level)
    return out["ideal"], out["realistic"]


def test_the_geometry_is_the_ideal_one_and_the_images_are_not(pair_of_renders):
    ideal, real = pair_of_renders
    truth = [rel for rel in ideal.manifest.files if rel.startswith("truth/") and "uniformity" not in rel]
    assert truth
    for rel in truth:  # depth, normals, objects, projector uv, shadows: bit for bit
        assert real.manifest.files[rel] == ideal.manifest.files[rel], rel
    assert any(rel.endswith("projector_lcd_coc.exr") for rel in real.manifest.files)
    images = [rel for rel in ideal.manifest.files if rel.startswith("images/")]
    assert images and all(real.manifest.files[rel] != ideal.manifest.files[rel] for rel in images)


def test_the_delivered_cameras_carry_the_preset_s_error(pair_of_renders):
    _, real = pair_of_renders
    delivered, exact = real.camera("cam0"), real.true_camera("cam0")
    sigma = realism.CAMERA_CALIBRATION
    df = delivered.K[0, 0] - exact.K[0, 0]
    dc = np.hypot(*(delivered.K[:2, 2] - exact.K[:2, 2]))
    dC = np.linalg.norm(delivered.C - exact.C) * 1e3
    assert 0 < abs(df) < 5 * sigma["sigma_focal_px"]
    assert 0 < dc < 5 * sigma["sigma_principal_px"] * np.sqrt(2)
    assert 0 < dC < 5 * sigma["sigma_position_mm"] * np.sqrt(3)
    assert delivered.distortion is not None and exact.distortion is None
    assert copy.deepcopy(real.manifest.cameras["cam0"].truth_file) == "truth/cam0/camera.json"

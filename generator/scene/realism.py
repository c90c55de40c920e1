"""``realism: realistic``: a laboratory as imperfect as a real one, in one scene key.

A scene (or ``--set realism=realistic``, or a variant) that says ``realism: realistic`` gets every
error source of issue 16 switched on with the values below, wherever the scene does not set
that key itself (the scene's own value always wins, key by key):

- every camera and acquisition block: the ``calibration`` a bundle adjustment delivers
  (:data:`CAMERA_CALIBRATION`), the benchmark camera's ``sensor`` model (:data:`SENSOR`: shot
  and read noise, 12 bit, cos⁴ vignetting, an RGGB mosaic) and the lens's ``diffraction`` at
  f/:data:`F_NUMBER` with the camera's pixel pitch (:func:`pixel_pitch_um`);
- every projector: its ``calibration`` (twice the cameras' σ: a projector is calibrated as an
  inverse camera from fewer, less precise observations) and a ``lens`` (:data:`PROJECTOR_LENS`)
  focused at the distance of its ``look_at``;
- every plaster object that has an inside (not a ``plane``): subsurface scattering with the
  reduced mean free path :data:`MEAN_FREE_PATH_MM` (the noise-free ``diffusion`` model unless the
  scene says ``subsurface_model: volumetric``, which also gets ``render.sampler: independent``,
  the sampler its random walks need);
- every test article (gentle sine, angular planes, protruding sine): the print's ``layers`` and
  ``roughness`` (:data:`LAYERS`, :data:`ROUGHNESS`).

The key is applied to the plain data before validation (:func:`apply_realism`), so every value
it fills is checked as the scene's own would be, and ``scene.resolved.yaml`` holds the values
filled in, not the key (as for intrinsics presets). ``realism: ideal`` (or no key) changes
nothing. The values and their sources are in docs/conventions.md, "The realistic laboratory".
"""

from __future__ import annotations

import copy
import math
from typing import Any

from generator.errors import UserError, did_you_mean

KEY = "realism"
LEVELS = ("ideal", "realistic")

# σ of a target-based bundle adjustment at σ₀ ≈ 0.05–0.1 px (docs/conventions.md, "Calibration as delivered").
CAMERA_CALIBRATION = {"sigma_focal_px": 0.3, "sigma_principal_px": 0.2,
                      "sigma_distortion": [2e-4, 1e-3, 1e-5, 1e-5, 0.0], "sigma_rotation_deg": 0.003,
                      "sigma_position_mm": 0.05}
PROJECTOR_CALIBRATION = {k: ([2 * x for x in v] if isinstance(v, list) else 2 * v)
                         for k, v in CAMERA_CALIBRATION.items()}
# The sensor of scenes/sensor_model.yaml (a 12-bit DSLR-class sensor), exposed as the studies expose.
SENSOR = {"exposure": {"mode": "percentile", "percentile": 99.5}, "full_well": 20000, "read_noise": 6.0,
          "bit_depth": 12, "vignetting": {"model": "cos4", "strength": 1.0}, "bayer": "RGGB"}
# "Sufficient depth of field by small aperture (large F-Stop, e.g. >4.8)" (seed 001): the next full stop.
F_NUMBER = 5.6
# A camera's pixel pitch where the scene does not give one: a 5 MP Four Thirds SLR (17.3 mm / 2560 px),
# the class of the texture paper's 2560×1920 camera (seed 003).
DEFAULT_PIXEL_PITCH_UM = 6.76
# Pitch of the delivered pixel of the intrinsics presets (8.19 µm originals scaled by 0.4766 for the benchmark).
PRESET_PIXEL_PITCH_UM = {"isprs_benchmark": 28.7 / 3504 * 1e3 / (2909.1 / (50.0 / (28.7 / 3504))),
                         "isprs_benchmark_full": 28.7 / 3504 * 1e3}
# An LCD data projector's zoom lens at its wide end (office 3LCD class: f ≈ 17–22 mm, F 1.5–1.7).
PROJECTOR_LENS = {"focal_mm": 20.0, "f_number": 1.6, "pixel_pitch_um": 14.0}
# Gypsum plaster's reduced mean free path (docs/conventions.md, "Subsurface scattering": 0.05–0.1 mm).
MEAN_FREE_PATH_MM = 0.1
PLASTER_ALBEDO = 0.8
# PolyJet prints (docs/conventions.md, "Surfaces as made"): 16 µm layers, Ra ≈ 2 µm.
LAYERS = {"height_mm": 0.016}
ROUGHNESS = {"rms_um": 2.5, "correlation_mm": 0.05, "seed": 0}
ARTICLES = ("gentle_sine", "angular_planes", "protruding_sine")
NO_INSIDE = ("plane",)


def apply_realism(data: Any, file: str | None = None) -> Any:
    """Scene ``data`` without its ``realism`` key, with that level's values filled in where the
    scene leaves them out (a deep copy; the data itself if it has no such key)."""
    if not isinstance(data, dict) or KEY not in data:
        return data
    level = data[KEY]
    if level not in LEVELS:
        raise UserError(f"expected one of {', '.join(LEVELS)}, got {level!r}{did_you_mean(str(level), LEVELS)}",
                        file=file, path=KEY)
    data = copy.deepcopy({k: v for k, v in data.items() if k != KEY})
    if level == "ideal":
        return data
    for i, camera in enumerate(_items(data, "cameras", file)):
        _device(camera, f"cameras[{i}]", file)
    for i, block in enumerate(_items(data, "acquisition", file)):
        _device(block, f"acquisition[{i}]", file)
    for i, projector in enumerate(_items(data, "projectors", file)):
        projector.setdefault("calibration", dict(PROJECTOR_CALIBRATION))
        if "lens" not in projector:
            projector["lens"] = dict(PROJECTOR_LENS, focus_distance=_focus_distance(projector, i, file))
    volumetric = False
    for obj in _items(data, "objects", file):
        if obj.get("shape") in ARTICLES:
            obj.setdefault("layers", dict(LAYERS))
            obj.setdefault("roughness", dict(ROUGHNESS))
        material = obj.get("material", "plaster")
        if obj.get("shape") in NO_INSIDE or not _plaster(material):
            continue
        material = {"type": "plaster"} if material == "plaster" else dict(material)
        material.setdefault("albedo", PLASTER_ALBEDO)
        material.setdefault("mean_free_path_mm", MEAN_FREE_PATH_MM)  # null in the scene: stays off
        obj["material"] = material
        # the random walks of a volumetric material need the independent sampler; diffusion does not
        volumetric |= material["mean_free_path_mm"] is not None and material.get("subsurface_model") == "volumetric"
    if volumetric:
        render = data.setdefault("render", {})
        if isinstance(render, dict):
            render.setdefault("sampler", "independent")
    return data


def _items(data: dict, key: str, file: str | None) -> list[dict]:
    """The mappings of a scene list (others are left to validation to report)."""
    items = data.get(key) or []
    return [x for x in items if isinstance(x, dict)] if isinstance(items, list) else []


def _plaster(material: Any) -> bool:
    return material == "plaster" or (isinstance(material, dict) and material.get("type", "plaster") == "plaster")


def _device(device: dict, where: str, file: str | None) -> None:
    """A camera's or a block's calibration, sensor and diffraction."""
    device.setdefault("calibration", dict(CAMERA_CALIBRATION))
    sensor = device.setdefault("sensor", {})
    if not isinstance(sensor, dict):
        return  # validation reports it
    for key, value in SENSOR.items():
        sensor.setdefault(key, copy.deepcopy(value))
    if "diffraction" not in sensor:
        lens = device.get("lens") if isinstance(device.get("lens"), dict) else {}
        sensor["diffraction"] = {"f_number": device.get("f_number", lens.get("f_number", F_NUMBER)),
                                 "pixel_pitch_um": pixel_pitch_um(device)}


def pixel_pitch_um(device: dict) -> float:
    """The pitch of a camera's (block's) delivered pixel: its own ``pixel_pitch_um`` (blocks that
    derive K from a sensor), its lens's, its intrinsics preset's, else :data:`DEFAULT_PIXEL_PITCH_UM`."""
    if isinstance(device.get("pixel_pitch_um"), (int, float)):
        return float(device["pixel_pitch_um"])
    lens = device.get("lens")
    if isinstance(lens, dict) and isinstance(lens.get("pixel_pitch_um"), (int, float)):
        return float(lens["pixel_pitch_um"])
    intrinsics = device.get("intrinsics")
    if isinstance(intrinsics, dict) and intrinsics.get("preset") in PRESET_PIXEL_PITCH_UM:
        return round(PRESET_PIXEL_PITCH_UM[intrinsics["preset"]], 3)
    return DEFAULT_PIXEL_PITCH_UM


def _focus_distance(projector: dict, index: int, file: str | None) -> float:
    """The distance from the projector to its ``look_at``: where its lens is focused."""
    pose = projector.get("pose")
    if isinstance(pose, dict) and isinstance(pose.get("position"), list) and isinstance(pose.get("look_at"), list):
        try:
            return round(math.dist(pose["position"], pose["look_at"]), 6)
        except (TypeError, ValueError):
            pass  # validation reports the pose
    raise UserError("realism: realistic focuses the projector's lens at its pose's look_at; this pose has none: "
                    "give the projector a lens ({focal_mm, f_number, focus_distance}) or a pose with look_at",
                    file=file, path=f"projectors[{index}]")

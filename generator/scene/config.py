"""The scene model in one import: ``from generator.scene import config as cfg``, then ``cfg.Scene``,
``cfg.TripletBlock``, ``cfg.load_scene`` ...

Scene description, schema version 1: YAML is loaded, defaults filled in and validated into a
tree of frozen dataclasses that knows nothing of the renderer (reference with examples:
``docs/scene-schema.md``). The definitions live in one module per part of the model:

- :mod:`generator.scene.fields`: field types (Vec3, Mat3, Color) and shared value checks;
- :mod:`generator.scene.objects`: materials and objects; :mod:`generator.scene.lights`: lights;
- :mod:`generator.scene.intrinsics`: pinhole intrinsics and camera presets;
- :mod:`generator.scene.optics`: pose, lens, camera and projector configs;
- :mod:`generator.scene.sensor`: a camera's sensor configuration;
- :mod:`generator.scene.blocks`: shot groups and acquisition blocks;
- :mod:`generator.scene.model`: the Scene and its render settings;
- :mod:`generator.scene.load`: reading and writing scene files.

Units: metres, degrees for rotations, pixels for intrinsics. Frames: world right-handed, z up;
camera x right, y down, z forward (OpenCV).
"""

from __future__ import annotations

from generator.scene.blocks import (
    BaselineSweepBlock,
    Block,
    DistanceSweepBlock,
    FocusSequenceBlock,
    LinearBlock,
    PanoramaBlock,
    PhotometricBlock,
    ShotConfig,
    StationsBlock,
    TripletBlock,
    TurntableBlock,
)
from generator.scene.fields import Color, Mat3, Mat4, Vec2, Vec3
from generator.scene.intrinsics import CAMERA_PRESETS, Intrinsics
from generator.scene.lights import AmbientLight, Light, PointLight
from generator.scene.load import dump_scene_yaml, load_scene, scene_from_data, scene_to_data
from generator.scene.model import SCHEMA_VERSION, RenderSettings, Scene
from generator.scene.objects import (
    PLASTER,
    PLASTER_ALBEDO,
    AngularPlanes,
    Box,
    Cone,
    Cylinder,
    GentleSine,
    Material,
    MeshFile,
    Object,
    Plane,
    ProtrudingSine,
    Sphere,
    Torus,
)
from generator.scene.optics import CameraConfig, LensConfig, Pose, ProjectorConfig
from generator.scene.sensor import IDEAL_SENSOR, SensorConfig
from generator.scene.yaml_io import read_yaml

__all__ = [
    "SCHEMA_VERSION", "CAMERA_PRESETS", "IDEAL_SENSOR", "PLASTER", "PLASTER_ALBEDO",
    "Color", "Mat3", "Mat4", "Vec2", "Vec3",
    "Material", "Object", "Sphere", "Plane", "Box", "Cylinder", "Cone", "Torus", "MeshFile", "GentleSine",
    "ProtrudingSine", "AngularPlanes",
    "Light", "PointLight", "AmbientLight",
    "Intrinsics", "Pose", "LensConfig", "SensorConfig", "CameraConfig", "ProjectorConfig", "ShotConfig",
    "Block", "StationsBlock", "LinearBlock", "TripletBlock", "TurntableBlock", "PhotometricBlock",
    "BaselineSweepBlock", "DistanceSweepBlock", "PanoramaBlock", "FocusSequenceBlock",
    "RenderSettings", "Scene",
    "read_yaml", "scene_from_data", "load_scene", "scene_to_data", "dump_scene_yaml",
]

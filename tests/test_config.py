"""Scene schema: valid forms load to the same model; bad input gives a located, clear error."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from generator.cli import app as cli
from generator.scene import config as cfg
from generator.errors import UserError

from .conftest import SCENES


def test_sphere_on_plane_loads_as_written():
    scene = cfg.load_scene(SCENES / "sphere_on_plane.yaml")
    assert scene.name == "sphere-on-plane"
    ball, ground = scene.objects
    assert isinstance(ball, cfg.Sphere) and ball.radius == 0.1 and ball.material.rgb == (0.8, 0.8, 0.8)
    assert isinstance(ground, cfg.Plane) and ground.size == (1.0, 1.0)
    assert [type(light).__name__ for light in scene.lights] == ["PointLight", "AmbientLight"]
    intr = scene.cameras[0].intrinsics
    assert (intr.width, intr.height, intr.fx, intr.cx, intr.cy, intr.skew) == (320, 240, 400.0, 150.3, 110.7, 0.0)
    assert (scene.render.spp, scene.render.max_depth, scene.render.seed) == (16, 3, 0)


@pytest.mark.parametrize("name", sorted(p.name for p in SCENES.glob("*.yaml")))
def test_resolved_scene_round_trips(name, write_scene):
    scene = cfg.load_scene(SCENES / name)
    again = cfg.load_scene(write_scene(cfg.dump_scene_yaml(scene)))
    assert again == scene


def test_resolved_scene_fills_defaults(sphere_scene, write_scene):
    sphere_scene["objects"].append({"id": "wave", "shape": "protruding_sine", "period": 0.04})
    data = cfg.scene_to_data(cfg.load_scene(write_scene(sphere_scene)))
    assert data["objects"][0]["material"] == {"type": "plaster", "albedo": 0.8}
    assert data["objects"][2]["amplitude"] == 0.02  # half the period, as the study's article
    assert data["render"] == {"spp": 16, "max_depth": 3, "seed": 0, "sampler": "ldsampler", "pack_channels": True}


def test_intrinsics_forms_agree(sphere_scene, write_scene):
    explicit = cfg.load_scene(write_scene(sphere_scene)).cameras[0]
    sphere_scene["cameras"][0]["intrinsics"] = {"width": 320, "height": 240,
                                                 "K": [[400.0, 0, 150.3], [0, 400.0, 110.7], [0, 0, 1]]}
    from_k = cfg.load_scene(write_scene(sphere_scene)).cameras[0]
    assert np.array_equal(explicit.intrinsics.matrix, from_k.intrinsics.matrix)
    sphere_scene["cameras"][0]["intrinsics"] = {"preset": "isprs_benchmark"}
    preset = cfg.load_scene(write_scene(sphere_scene)).cameras[0].intrinsics
    assert (preset.width, preset.height, preset.fx, preset.fy, preset.cx, preset.cy) == (1360, 904, 2909.1, 2909.1,
                                                                                          748.4, 408.7)


def test_pose_forms_agree(sphere_scene, write_scene):
    R0, C0 = cfg.load_scene(write_scene(sphere_scene)).cameras[0].pose.world_to_camera()
    # x right, y down, z toward the look-at point
    assert np.allclose(R0 @ R0.T, np.eye(3)) and np.isclose(np.linalg.det(R0), 1.0)
    assert R0[0] @ [1, 0, 0] > 0.99 and R0[1][2] < 0
    t0 = -R0 @ C0
    forms = [{"R": R0.tolist(), "t": t0.tolist()}, {"R": R0.tolist(), "position": C0.tolist()},
             {"matrix": np.vstack([np.hstack([R0, t0[:, None]]), [0, 0, 0, 1]]).tolist()}]
    for pose in forms:
        sphere_scene["cameras"][0]["pose"] = pose
        R, C = cfg.load_scene(write_scene(sphere_scene)).cameras[0].pose.world_to_camera()
        assert np.allclose(R, R0, atol=1e-12) and np.allclose(C, C0, atol=1e-12), pose


def _set(data, path, value):
    keys = path.split(".")
    for k in keys[:-1]:
        data = data[int(k)] if k.isdigit() else data[k]
    last = keys[-1]
    if value is _DELETE:
        del data[int(last) if last.isdigit() else last]
    else:
        data[int(last) if last.isdigit() else last] = value


_DELETE = object()

# (change: key path → new value, expected key path in the message, expected words in the message)
BAD_INPUTS = [
    ("cameras.0.intrinsics.fx", -400.0, "cameras[0].intrinsics.fx", "must be > 0, got -400.0"),
    ("cameras.0.intrinsics.fx", "400mm", "cameras[0].intrinsics.fx", "expected a number, got '400mm'"),
    ("cameras.0.intrinsics.width", 320.5, "cameras[0].intrinsics.width", "expected an integer, got 320.5"),
    ("objects.0.radius", _DELETE, "objects[0]", "missing required key 'radius'"),
    ("objects.0.radius", float("nan"), "objects[0].radius", "expected a finite number, got nan"),
    ("objects.0.radius", 0.0, "objects[0].radius", "must be > 0, got 0.0"),
    ("objects.0.shape", "sphre", "objects[0].shape", "did you mean 'sphere'?"),
    ("objects.0.centre", [0, 0, 0], "objects[0]", "unknown key 'centre' (did you mean 'center'?)"),
    ("objects.0.center", [0, 0], "objects[0].center", "expected a list of 3 numbers, got a list of 2"),
    ("objects.1.id", "ball", "objects[1].id", "duplicate id 'ball'"),
    ("objects.0.material", "plastr", "objects[0].material", "did you mean 'plaster'?"),
    ("objects.0.material", {"type": "diffuse", "albedo": 1.5}, "objects[0].material.albedo",
     "must be within [0, 1], got 1.5"),
    ("lights.0.type", "spot", "lights[0].type", "expected one of 'point', 'ambient', got 'spot'"),
    ("lights.0.intensity", -1.0, "lights[0].intensity", "must be >= 0"),
    ("cameras.0.pose.look_at", [0.0, -1.2, 0.9], "cameras[0].pose.look_at", "must differ from position"),
    ("cameras.0.pose.up", [0.0, 1.2, -0.85], "cameras[0].pose.up", "must not be parallel"),
    ("cameras.0.pose", {"R": [[1, 0, 0], [0, 1, 0], [0, 0.5, 1]], "t": [0, 0, 1]}, "cameras[0].pose.R",
     "orthonormal"),
    ("cameras.0.intrinsics", {"preset": "isprs"}, "cameras[0].intrinsics.preset",
     "did you mean 'isprs_benchmark'?"),
    ("cameras.0.intrinsics.K", [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "cameras[0].intrinsics", "give exactly one of"),
    ("render.spp", 10, "render.spp", "ldsampler needs a power of 4 (4, 16, 64, 256, ...), got 10"),
    ("render.spp", 32, "render.spp", "ldsampler needs a power of 4"),
    ("objects.0.material", {"type": "diffuse"}, "objects[0].material", "a diffuse material needs an albedo"),
    ("render.sampler", "sobol", "render.sampler", "expected one of 'ldsampler'"),
    ("camras", [], "", "unknown key 'camras' (did you mean 'cameras'?)"),
    ("shots", [{"id": "none", "cameras": []}], "shots[0].cameras", "expected at least one camera id"),
    ("projectors", [{"id": "key", "intrinsics": {"width": 8, "height": 6, "fx": 8.0, "fy": 8.0, "cx": 3.5, "cy": 2.5},
                     "pose": {"position": [0, 0, 1], "look_at": [0, 0, 0], "up": [0, 1, 0]}}],
     "projectors[0].id", "'key' is also a light's id"),
    ("schema", 2, "schema", "this generator reads schema 1, got 2"),
    ("name", "../../etc", "name", "expected letters, digits"),
    ("cameras.0.id", "a/b", "cameras[0].id", "expected letters, digits"),
]


@pytest.mark.parametrize("change,value,where,words", BAD_INPUTS, ids=[f"{b[0]}={b[1]!r}"[:40] for b in BAD_INPUTS])
def test_bad_input_gives_located_error(change, value, where, words, sphere_scene, write_scene, capsys):
    _set(sphere_scene, change, value)
    path = write_scene(sphere_scene)
    assert cli.main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {path}: ")
    assert f": {where}: " in err if where else f"{path}: unknown" in err
    assert words in err
    assert "Traceback" not in err


@pytest.mark.parametrize("text,words", [
    ("name: x\nobjects: [\n", "YAML syntax error"),
    ("- just\n- a list\n", "expected a mapping, got a list of 2"),
    ("name: a\nname: b\nobjects: []\ncameras: []\n", "line 2: duplicate key 'name'"),
    ("", "expected a mapping, got nothing (null)"),
])
def test_bad_yaml_documents(text, words, write_scene, capsys):
    path = write_scene(text)
    assert cli.main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {path}: ") and words in err


def test_missing_file_and_missing_mesh(sphere_scene, write_scene, tmp_path, capsys):
    assert cli.main(["validate", str(tmp_path / "nope.yaml")]) == 2
    assert "nope.yaml: file not found" in capsys.readouterr().err
    sphere_scene["objects"].append({"id": "bunny", "shape": "mesh", "file": "meshes/bunny.ply"})
    path = write_scene(sphere_scene)
    assert cli.main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"{path}: objects[2].file: " in err and "bunny.ply" in err


def test_mesh_path_is_relative_to_the_scene_file(sphere_scene, write_scene, tmp_path):
    import trimesh

    (tmp_path / "meshes").mkdir()
    trimesh.creation.box((0.1, 0.1, 0.1)).export(tmp_path / "meshes" / "cube.stl")
    sphere_scene["objects"].append({"id": "cube", "shape": "mesh", "file": "meshes/cube.stl",
                                    "position": [0.3, 0, 0.05], "scale": 0.5})
    from generator.scene.geometry import scene_geometry

    scene = cfg.load_scene(write_scene(sphere_scene))
    assert scene.objects[2].file == str(tmp_path / "meshes" / "cube.stl")  # absolute in the resolved scene
    geoms = scene_geometry(scene, tmp_path / "scene.yaml")
    bounds = geoms[2].mesh.bounds
    assert np.allclose(bounds, [[0.275, -0.025, 0.025], [0.325, 0.025, 0.075]])


def test_user_error_never_shows_a_traceback(sphere_scene, write_scene):
    sphere_scene["objects"][0]["radius"] = "big"
    path = write_scene(sphere_scene)
    proc = subprocess.run([sys.executable, "-m", "generator", "validate", str(path)], capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip() == f"error: {path}: objects[0].radius: expected a number, got 'big'"


def test_user_error_formats():
    e = UserError("must be > 0, got -1", file="s.yaml", path="objects[0].radius")
    assert str(e) == "s.yaml: objects[0].radius: must be > 0, got -1"

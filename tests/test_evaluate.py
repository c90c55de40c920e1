"""plasterbench evaluate on a tiny rendered dataset: the truth scored against itself gives
a = 1, c = 1 and zero distances; known offsets give known figures; masks; outputs; the CLI;
every bad input is a clear UserError; importing the evaluator loads no renderer."""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys

import numpy as np
import pytest
import trimesh

from generator import io
from generator.dataset import reader as dataset
from generator.errors import UserError
from generator.evaluate.core import evaluate
from generator.evaluate.results import default_output, write_evaluation
from generator.evaluate.settings import Reconstruction, Settings
from generator.io import write_pfm
from generator.pipeline import Overrides, render_dataset
from generator.truth.masks import discontinuity_mask, grey8, textureless

from .conftest import ROOT, SCENES

EXACT = 1e-12


@pytest.fixture(scope="module")
def sphere(tmp_path_factory):
    """scenes/sphere_on_plane.yaml at 80×60 px, 4 spp: (root, Dataset)."""
    root = tmp_path_factory.mktemp("evaluate") / "sphere"
    render_dataset(SCENES / "sphere_on_plane.yaml", root, overrides=Overrides(resolution_scale=0.25, spp=4))
    return root, dataset.load(root)


@pytest.fixture
def gt_depth(sphere, tmp_path):
    root, ds = sphere
    depth = ds.truth("cam0", "depth").astype(np.float64)
    return depth, tmp_path


def _masks(result):
    return result.report["figures"]["reference_view"]["masks"]


def test_import_loads_no_renderer():
    code = ("import sys, generator.evaluate.core, generator.cli.evaluate, generator.evaluate.inputs, "
            "generator.evaluate.metrics, generator.evaluate.surface, generator.evaluate.register, "
            "generator.evaluate.report, generator.evaluate.neighbourhoods, generator.evaluate.intersections, "
            "generator.dataset.manifest; "
            "bad = [m for m in sys.modules if m.split('.')[0] in ('mitsuba', 'drjit')]; "
            "print(bad); sys.exit(1 if bad else 0)")
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr


# --------------------------------------------------------------------------------------------
# the truth against itself


def test_truth_depth_scores_perfectly(sphere, gt_depth):
    root, ds = sphere
    depth, tmp = gt_depth
    write_pfm(tmp / "gt.pfm", depth)
    result = evaluate(root, Reconstruction("depth", tmp / "gt.pfm"))
    masks = _masks(result)
    assert {"all", "object:ball", "object:ground", "noshadow", "shadow", "uniform", "textured", "discontinuity",
            "continuous", "background"} <= set(masks)
    for name, m in masks.items():
        if name == "background":
            assert m["claimed"] == 0.0
            continue
        assert m["m"] > 0 and m["n"] == m["m"], name
        assert m["accuracy"] == 1.0 and m["completeness"] == 1.0 and m["rms"] == 0.0, name
    assert masks["object:ball"]["m"] + masks["object:ground"]["m"] == masks["all"]["m"]
    assert masks["shadow"]["m"] + masks["noshadow"]["m"] == masks["all"]["m"]
    f = result.report["figures"]
    assert all(v == 0.0 for v in f["robust_norms"]["depth"]["norms"].values())
    assert f["robust_norms"]["depth"]["ratio"]["E_1/2"] is None  # 1:∞
    surface = f["surface"]
    # back-projected float32 depths lie on the exact surface to float32 round-off
    assert abs(surface["accuracy"]["mean"]) < 1e-6 and surface["accuracy"]["rms"] < 1e-6
    assert surface["accuracy"]["outliers"] == 0.0
    assert surface["completeness"]["value"] == 1.0 and surface["f_score"] == 1.0
    # the dataset's own EXR reads the same (channel Z)
    same = evaluate(root, Reconstruction("depth", root / "truth" / "cam0" / "depth.exr"))
    assert _masks(same)["all"] == masks["all"]


def test_known_offsets_give_known_accuracy_and_completeness(sphere, gt_depth):
    root, ds = sphere
    depth, tmp = gt_depth
    g = 0.01
    settings = Settings(tolerance=g)
    np.save(tmp / "half.npy", depth + 0.5 * g)
    m = _masks(evaluate(root, Reconstruction("depth", tmp / "half.npy"), settings=settings))["all"]
    assert m["accuracy"] == pytest.approx(0.5, abs=1e-6) and m["completeness"] == 1.0
    np.save(tmp / "far.npy", depth - 2 * g)
    m = _masks(evaluate(root, Reconstruction("depth", tmp / "far.npy"), settings=settings))["all"]
    assert m["accuracy"] == pytest.approx(-1.0, abs=1e-6) and m["completeness"] == 0.0
    # no estimate in the left half: c counts all m possible pixels, a only the given ones
    half = depth + 0.5 * g
    half[:, :40] = np.nan
    np.save(tmp / "left.npy", half)
    r = _masks(evaluate(root, Reconstruction("depth", tmp / "left.npy"), settings=settings))["all"]
    possible = np.isfinite(depth)
    assert r["m"] == possible.sum() and r["n"] == possible[:, 40:].sum()
    assert r["completeness"] == pytest.approx(possible[:, 40:].sum() / possible.sum(), abs=EXACT)
    assert r["accuracy"] == pytest.approx(0.5, abs=1e-6)


def test_default_tolerance_and_scale_length(sphere, gt_depth):
    root, ds = sphere
    depth, tmp = gt_depth
    np.save(tmp / "gt.npy", depth)
    f = evaluate(root, Reconstruction("depth", tmp / "gt.npy")).report["figures"]
    z = float(np.median(depth[np.isfinite(depth)]))
    assert f["reference_view"]["g"] == pytest.approx(0.01 * z, rel=1e-12)
    cam = ds.cameras["cam0"]
    L = z * math.hypot(cam.width / cam.K[0, 0], cam.height / cam.K[1, 1])
    assert f["robust_norms"]["scale_length"]["value"] == pytest.approx(L, rel=1e-12)
    assert f["surface"]["threshold"] == pytest.approx(0.01 * z, rel=1e-12)


def test_png_depth_in_millimetres(sphere, gt_depth):
    root, ds = sphere
    depth, tmp = gt_depth
    mm = np.where(np.isfinite(depth), np.round(depth * 1000), 0).astype(np.uint16)
    io.write_png(tmp / "mm.png", mm)
    m = _masks(evaluate(root, Reconstruction("depth", tmp / "mm.png", scale=0.001)))["all"]
    assert m["completeness"] == 1.0 and m["rms"] <= 0.0005 and m["accuracy"] > 0.97


def test_disparity_from_truth_with_a_baseline(sphere, gt_depth):
    root, ds = sphere
    depth, tmp = gt_depth
    f = ds.cameras["cam0"].K[0, 0]
    d = 0.1 * f / depth - 2.0
    np.save(tmp / "d.npy", d)
    r = evaluate(root, Reconstruction("disparity", tmp / "d.npy", baseline=0.1, doffs=2.0)).report["figures"]
    mb = r["middlebury"]
    assert set(mb["masks"]) == {"all"} and "nonocc needs --right" in mb["note"]
    assert all(mb["masks"]["all"][k] == 0.0 for k in ("bad0.5", "bad1", "bad2", "bad4", "invalid"))
    assert mb["masks"]["all"]["avgerr"] < 1e-12
    assert r["reference_view"]["masks"]["all"]["accuracy"] == pytest.approx(1.0, abs=1e-9)
    assert r["reference_view"]["masks"]["all"]["completeness"] == 1.0


def test_truth_normals_score_perfectly_in_every_convention(sphere, tmp_path):
    root, ds = sphere
    n_cam = ds.truth("cam0", "normal_camera").astype(np.float64)
    np.save(tmp_path / "n.npy", n_cam)
    r = evaluate(root, Reconstruction("normals", tmp_path / "n.npy")).report["figures"]
    a = r["normals"]["masks"]["all"]
    assert a["mean_deg"] < 1e-5 and a["within_5deg"] == 1.0 and a["n"] == a["m"]
    assert r["reference_view"]["masks"]["all"]["completeness"] == 1.0
    assert r["reference_view"]["masks"]["all"]["accuracy"] == pytest.approx(1.0, abs=1e-6)
    np.save(tmp_path / "dl.npy", n_cam * [1.0, -1.0, -1.0])  # DiLiGenT axes: y up, z toward the viewer
    dl = evaluate(root, Reconstruction("normals", tmp_path / "dl.npy", convention="diligent")).report
    assert dl["figures"]["normals"]["masks"]["all"]["mean_deg"] < 1e-5
    np.save(tmp_path / "w.npy", ds.truth("cam0", "normal_world"))
    w = evaluate(root, Reconstruction("normals", tmp_path / "w.npy", frame="world")).report
    assert w["figures"]["normals"]["masks"]["all"]["mean_deg"] < 1e-5
    # a tilt of 3° everywhere: every pixel is 3° off, within 5°
    a3 = math.radians(3.0)
    side = np.cross(n_cam, [1.0, 0.0, 0.0])
    side /= np.linalg.norm(side, axis=-1, keepdims=True)  # a unit vector perpendicular to each normal
    np.save(tmp_path / "t.npy", math.cos(a3) * n_cam + math.sin(a3) * side)
    t = evaluate(root, Reconstruction("normals", tmp_path / "t.npy")).report["figures"]["normals"]["masks"]["all"]
    assert t["mean_deg"] == pytest.approx(3.0, abs=1e-4) and t["within_5deg"] == 1.0


def test_truth_cloud_scores_perfectly(sphere, tmp_path):
    root, ds = sphere
    p = ds.truth("cam0", "position").reshape(-1, 3).astype(np.float64)
    p = p[np.isfinite(p).all(axis=1)]
    io.write_ply(tmp_path / "gt.ply", {"x y z": p})
    result = evaluate(root, Reconstruction("cloud", tmp_path / "gt.ply"))
    s = result.report["figures"]["surface"]
    assert s["accuracy"]["n"] == len(p) and s["accuracy"]["rms"] < 1e-6 and s["accuracy"]["outliers"] == 0.0
    assert s["completeness"]["value"] == 1.0 and s["precision"] == 1.0 and s["f_score"] == 1.0
    assert "self_intersections" not in s
    out = tmp_path / "out"
    files = write_evaluation(result, out)
    assert files == ["errors.ply", "evaluation.json", "histogram.png"]
    cloud = trimesh.load(out / "errors.ply")
    assert len(cloud.vertices) == len(p)
    # area-uniform truth samples include what no camera sees: completeness drops below 1
    area = evaluate(root, Reconstruction("cloud", tmp_path / "gt.ply"), settings=Settings(reference="area"))
    assert 0.0 < area.report["figures"]["surface"]["completeness"]["value"] < 1.0


def test_tables_of_every_kind(sphere, tmp_path):
    from generator.evaluate.report import format_table

    root, ds = sphere
    np.save(tmp_path / "n.npy", ds.truth("cam0", "normal_camera"))
    np.save(tmp_path / "d.npy", 0.1 * ds.cameras["cam0"].K[0, 0] / ds.truth("cam0", "depth"))
    trimesh.creation.icosphere(subdivisions=2, radius=0.1).apply_translation([0, 0, 0.1]).export(tmp_path / "s.stl")
    cases = {"normals": ("n.npy", {}, "Normal map"), "disparity": ("d.npy", {"baseline": 0.1}, "Middlebury"),
             "mesh": ("s.stl", {}, "self-intersecting faces: 0 of 320")}
    for kind, (name, extra, expected) in cases.items():
        table = format_table(evaluate(root, Reconstruction(kind, tmp_path / name, **extra)).report)
        assert expected in table and "Robust norms" in table, kind


def test_exact_mesh_of_the_ground(sphere, tmp_path):
    root, ds = sphere
    # the ground rectangle as a mesh: its vertices lie exactly on the true surface
    corners = np.array([[-0.5, -0.5, 0], [0.5, -0.5, 0], [0.5, 0.5, 0], [-0.5, 0.5, 0]], float)
    trimesh.Trimesh(corners, [[0, 1, 2], [0, 2, 3]], process=False).export(tmp_path / "ground.obj")
    s = evaluate(root, Reconstruction("mesh", tmp_path / "ground.obj")).report["figures"]["surface"]
    assert s["accuracy"]["rms"] == 0.0
    assert s["self_intersections"] == {"faces": 0, "total": 2, "share": 0.0}
    # a mesh that folds onto itself
    folded = np.array([[-0.5, -0.5, 0], [0.5, -0.5, 0], [0.5, 0.5, 0], [0.25, 0.25, 0]], float)
    trimesh.Trimesh(folded, [[0, 1, 2], [0, 1, 3]], process=False).export(tmp_path / "fold.ply")
    s = evaluate(root, Reconstruction("mesh", tmp_path / "fold.ply")).report["figures"]["surface"]
    assert s["self_intersections"]["faces"] == 2 and s["self_intersections"]["share"] == 1.0


def test_registration_undoes_a_scaled_depth_map(sphere, gt_depth):
    root, ds = sphere
    depth, tmp = gt_depth
    np.save(tmp / "scaled.npy", depth * 1.01)  # all points scaled by 1.01 about the camera centre
    r = evaluate(root, Reconstruction("depth", tmp / "scaled.npy"), settings=Settings(register=True))
    reg = r.report["figures"]["robust_norms"]["surface"]["registration"]
    assert reg["transform"]["scale"] == pytest.approx(1 / 1.01, rel=1e-5)
    assert reg["before"]["norms"]["E_1/2"] > 1e-3
    assert reg["after"]["norms"]["E_1/2"] < 1e-6
    assert reg["points"] < np.isfinite(depth).sum()  # the 3 px border is out


# --------------------------------------------------------------------------------------------
# masks on hand-made maps


def test_textureless_rule():
    grey = np.zeros((5, 8))
    grey[:, ::2] = 10.0  # columns alternate 0, 10: squared gradient 100 everywhere
    assert not textureless(grey, 3, 4.0).any()
    assert textureless(np.full((5, 8), 7.0), 3, 4.0).all()
    ramp = np.tile(np.arange(8) * 1.5, (5, 1))  # gradient 1.5: 2.25 < 4 (last column 0)
    assert textureless(ramp, 3, 4.0).all()


def test_discontinuity_rule():
    """The evaluator's band is generator.truth.masks.discontinuity_mask (radius 1 here: 3×3)."""
    depth = np.full((10, 20), 2.0)
    depth[:, 10:] = 3.0  # a step between columns 9 and 10
    band = discontinuity_mask(depth, 0.01, 1)
    assert np.array_equal(np.flatnonzero(band.any(axis=0)), [8, 9, 10, 11]) and band[:, 8:12].all()
    # a slanted plane is continuous however steep (1/Z is affine in the pixels on a plane)
    K = np.array([[50.0, 0, 9.5], [0, 50.0, 4.5], [0, 0, 1]])
    v, u = np.mgrid[0:10, 0:20].astype(float)
    rays = np.stack([u, v, np.ones_like(u)], -1) @ np.linalg.inv(K).T
    n = np.array([0.0, 0.96, -0.28])  # 74° from the view axis
    plane_depth = 1.0 / (rays @ n) * (n @ [0, 0.5, 2.0]) * 1.0
    assert not discontinuity_mask(plane_depth, 0.01, 1).any()
    # a surface next to none is a discontinuity; within the pixels with truth, its surface side
    hole = np.full((10, 20), 2.0)
    hole[:, :5] = np.inf
    edge = discontinuity_mask(hole, 0.01, 0) & np.isfinite(hole)
    assert np.flatnonzero(edge.any(axis=0)).tolist() == [5]


def test_masks_are_the_datasets(sphere, gt_depth):
    """With the default parameters the evaluator scores with the dataset's own truth
    discontinuity.png; other parameters compute the same rule (generator.truth.masks) anew. The
    sphere scene has no projector, so no uniformity.png: that mask comes from its image."""
    root, ds = sphere
    depth, tmp = gt_depth
    np.save(tmp / "gt.npy", depth)
    possible = np.isfinite(depth)
    rv = evaluate(root, Reconstruction("depth", tmp / "gt.npy")).report["figures"]["reference_view"]
    shipped = ds.truth("cam0", "discontinuity") > 0
    assert np.array_equal(shipped, discontinuity_mask(depth))  # the layer is the rule on the truth depth
    assert rv["rules"]["discontinuity"].startswith("truth discontinuity.png:")
    assert rv["masks"]["discontinuity"]["m"] == (shipped & possible).sum() > 0
    assert rv["masks"]["continuous"]["m"] == (~shipped & possible).sum() > 0
    wide = evaluate(root, Reconstruction("depth", tmp / "gt.npy"),
                    settings=Settings(discontinuity_width=4)).report["figures"]["reference_view"]
    band = discontinuity_mask(depth, 0.01, 4) & possible
    assert wide["rules"]["discontinuity"].startswith("truth depth:") and "9×9 px" in wide["rules"]["discontinuity"]
    assert wide["masks"]["discontinuity"]["m"] == band.sum() > rv["masks"]["discontinuity"]["m"]
    assert "uniformity" not in ds.manifest.layers("cam0")
    uniform = textureless(grey8(ds.image("cam0", "png")), 3, 4.0) & possible
    assert rv["rules"]["uniform"].startswith("image cam0:")
    assert rv["masks"]["uniform"]["m"] == uniform.sum()
    assert rv["masks"]["textured"]["m"] == possible.sum() - uniform.sum()


# --------------------------------------------------------------------------------------------
# outputs and the command line


def _parser():
    from generator.cli import evaluate as evaluate_cli

    p = argparse.ArgumentParser(prog="plasterbench")
    evaluate_cli.add_parser(p.add_subparsers(dest="command"))
    return p


def test_cli_writes_json_pictures_and_table(sphere, gt_depth, capsys):
    from generator.cli import evaluate as evaluate_cli

    root, ds = sphere
    depth, tmp = gt_depth
    noisy = depth + np.random.default_rng(0).normal(0, 0.002, depth.shape)
    write_pfm(tmp / "noisy.pfm", noisy)
    args = _parser().parse_args(["evaluate", str(root), "--depth", str(tmp / "noisy.pfm")])
    assert evaluate_cli.run(args) == 0
    table = capsys.readouterr().out
    assert "Reference view" in table and "object:ball" in table and "Robust norms" in table and "3D" in table
    out = root / "evaluations" / "noisy"
    assert out == default_output(root, Reconstruction("depth", tmp / "noisy.pfm"))
    report = json.loads((out / "evaluation.json").read_text())  # strict JSON: no NaN
    assert report["input"]["kind"] == "depth" and report["camera"] == "cam0"
    assert 0 < report["figures"]["reference_view"]["masks"]["all"]["completeness"] <= 1
    for name in ("difference.png", "histogram.png"):
        image = io.read_png(out / name)
        assert image.ndim == 3 and image.shape[1] >= 480
    args = _parser().parse_args(["evaluate", str(root), "--depth", str(tmp / "noisy.pfm"), "--json",
                                 "--out", str(tmp / "o"), "--no-pictures"])
    evaluate_cli.run(args)
    assert json.loads(capsys.readouterr().out)["figures"]["reference_view"]["g"] > 0
    assert sorted(p.name for p in (tmp / "o").iterdir()) == ["evaluation.json"]


def test_cli_help_explains_everything(capsys):
    with pytest.raises(SystemExit):
        _parser().parse_args(["evaluate", "--help"])
    text = capsys.readouterr().out
    for word in ("--depth", "--disparity", "--normals", "--cloud", "--mesh", "--right", "--baseline", "--scale",
                 "accuracy a", "completeness c", "bad-0.5", "NMAD", "F-score", "roughness", "self-intersecting",
                 "E_1/2", "--register", "1:N", "evaluation.json", "difference.png", "defaults"):
        assert word in text, word


@pytest.mark.parametrize("argv, message", [
    (["--depth", "{tmp}/nope.pfm"], "nope.pfm: file not found"),
    (["--depth", "{tmp}/x.tif"], "x.tif: unknown map format '.tif'"),
    (["--depth", "{tmp}/small.npy"], "small.npy: expected 80×60 px (width×height) for camera cam0, got 40×30"),
    (["--depth", "{tmp}/nan.npy"], "nan.npy: the map holds no finite value"),
    (["--depth", "{tmp}/gt.npy", "--camera", "cam1"], "--camera: no camera 'cam1' (did you mean 'cam0'?)"),
    (["--disparity", "{tmp}/gt.npy"], "--disparity: a disparity map needs the pair"),
    (["--disparity", "{tmp}/gt.npy", "--right", "cam9"], "--right: no camera 'cam9'"),
    (["--depth", "{tmp}/gt.npy", "--baseline", "0.1"], "--baseline applies to --disparity only"),
    (["--depth", "{tmp}/gt.npy", "--normals", "{tmp}/gt.npy"], "give exactly one reconstruction"),
    ([], "give exactly one reconstruction"),
    (["--normals", "{tmp}/gt.npy"], "gt.npy: expected a three-channel map"),
    (["--mesh", "{tmp}/cloud.xyz"], "cloud.xyz: expected a mesh (faces), got a point cloud"),
    (["--depth", "{tmp}/gt.npy", "--tolerance", "-1"], "--tolerance: must be > 0 metres"),
])
def test_cli_errors_are_clear(sphere, gt_depth, argv, message):
    from generator.cli import evaluate as evaluate_cli

    root, ds = sphere
    depth, tmp = gt_depth
    np.save(tmp / "gt.npy", depth)
    np.save(tmp / "small.npy", depth[::2, ::2])
    np.save(tmp / "nan.npy", np.full_like(depth, np.nan))
    (tmp / "x.tif").write_bytes(b"II*\0")
    (tmp / "cloud.xyz").write_text("0 0 0\n1 0 0\n")
    args = _parser().parse_args(["evaluate", str(root)] + [a.format(tmp=tmp) for a in argv])
    with pytest.raises(UserError) as info:
        evaluate_cli.run(args)
    assert message in str(info.value)


def test_not_a_dataset(tmp_path):
    with pytest.raises(UserError, match="not a plasterbench dataset"):
        evaluate(tmp_path, Reconstruction("cloud", tmp_path / "x.ply"))
    with pytest.raises(UserError, match="dataset folder not found"):
        evaluate(tmp_path / "missing", Reconstruction("cloud", tmp_path / "x.ply"))

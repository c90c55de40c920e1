"""Variant grids: a variants file's axes and named sets, `plan --variants`, and a 2×2 pattern ×
baseline grid of a rail whose truth is cast once per distinct camera, each variant's dataset equal
byte for byte to the variant rendered alone; resume after Ctrl-C; Dask."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest
import yaml

from generator import api
from generator.cli import app as cli
from generator.dataset.reader import load
from generator.pipeline import executors

# A 3-station rail under a small projector: per camera a textured and a key-lit image.
RAIL = {
    "name": "rail-grid",
    "objects": [{"id": "ground", "shape": "plane", "center": [0, 0, 0], "size": [1.0, 1.0]},
                {"id": "ball", "shape": "sphere", "center": [0, 0, 0.08], "radius": 0.08}],
    "lights": [{"id": "key", "type": "point", "position": [0.5, -0.5, 1.2], "intensity": 5.0},
               {"id": "room", "type": "ambient", "radiance": 0.05}],
    "projectors": [{"id": "lcd", "pattern": "speckle_jennings",
                    "intrinsics": {"width": 64, "height": 48, "fx": 60.0, "fy": 60.0, "cx": 31.5, "cy": 23.5},
                    "pose": {"position": [0.3, -0.8, 0.9], "look_at": [0, 0, 0]}}],
    "acquisition": [{"id": "rail", "type": "linear",
                     "intrinsics": {"width": 40, "height": 30, "fx": 45.0, "fy": 45.0, "cx": 19.5, "cy": 14.5},
                     "start": {"position": [-0.1, -0.9, 0.7], "look_at": [-0.1, 0.0, 0.05]},
                     "step": 0.05, "count": 3,
                     "shots": [{"id": "texture", "projector": "lcd", "lights": ["room"]},
                               {"id": "lit", "lights": ["key", "room"]}]}],
    "render": {"spp": 4, "max_depth": 2, "seed": 0},
}

GRID = {"axes": {"pattern": {"path": "projectors[lcd].pattern", "values": ["speckle_jennings", "noise_4px"]},
                 "baseline": {"path": "acquisition[rail].step", "values": [0.05, 0.10]}}}

NAMES = ["pattern=speckle_jennings,baseline=0.05", "pattern=speckle_jennings,baseline=0.1",
         "pattern=noise_4px,baseline=0.05", "pattern=noise_4px,baseline=0.1"]


@pytest.fixture
def rail(tmp_path) -> tuple[Path, Path]:
    """(scene file, variants file) of the 2×2 grid."""
    scene, grid = tmp_path / "rail.yaml", tmp_path / "grid.yaml"
    scene.write_text(yaml.safe_dump(RAIL, sort_keys=False))
    grid.write_text(yaml.safe_dump(GRID, sort_keys=False))
    return scene, grid


def _error(capsys, argv) -> str:
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err  # one line
    return err.strip()


def _tree(root: Path) -> dict[str, bytes]:
    """Every file of a dataset but its report (which links the page's own images), by path."""
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file() and "report" not in p.relative_to(root).parts}


class TruthSpy:
    """Counts the truth casts (generator.pipeline.executors.camera_truth, which still runs), per
    camera; ``stop_after``: raise KeyboardInterrupt (as Ctrl-C would) at that cast."""

    def __init__(self, monkeypatch, stop_after: int | None = None):
        self.cameras: list[str] = []
        real = executors.camera_truth

        def cast(plan, scenes, camera_id, layers):
            if stop_after is not None and len(self.cameras) == stop_after:
                raise KeyboardInterrupt
            self.cameras.append(camera_id)
            return real(plan, scenes, camera_id, layers)

        monkeypatch.setattr(executors, "camera_truth", cast)


def test_plan_variants_counts_the_shared_jobs(rail, capsys):
    scene, grid = rail
    assert cli.main(["plan", str(scene), "--variants", str(grid)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == f"rail-grid: 4 variants from {grid}, axes pattern, baseline"
    rows = {line.split()[0]: line.split()[1:] for line in lines[2:6]}
    # 3 truth, 6 shot, 3 uniformity jobs per variant. Baseline 0.1 keeps rail_00 where it is:
    # its truth, its 2 images and its uniformity mask are the first variant's. A new pattern
    # keeps every camera: its truth and its key-lit images are shared.
    assert rows[NAMES[0]] == ["12", "0", "12", "-"]
    assert rows[NAMES[1]] == ["12", "4", "8", "shot", "2,", "truth", "1,", "uniformity", "1"]
    assert rows[NAMES[2]] == ["12", "6", "6", "shot", "3,", "truth", "3"]
    assert rows[NAMES[3]] == ["12", "8", "4", "shot", "4,", "truth", "3,", "uniformity", "1"]
    assert lines[6] == "total: 30 jobs to run, 48 without sharing (18 shared: shot 9, truth 7, uniformity 2)"


SHIPPED_GRIDS = [("scenes/variants/rail.yaml", "scenes/variants/rail_pattern_baseline.yaml", 4),
                 ("scenes/benchmark.yaml", "scenes/variants/realism.yaml", 2)]


@pytest.mark.parametrize("scene,grid,count", SHIPPED_GRIDS, ids=[g[1] for g in SHIPPED_GRIDS])
def test_shipped_variants_files_plan_with_their_scenes(scene, grid, count, capsys):
    """Every variants file under scenes/variants/ plans with the scene its comment names."""
    root = Path(__file__).resolve().parents[1]
    grids = {f"scenes/variants/{p.name}" for p in (root / "scenes/variants").glob("*.yaml")
             if "axes" in yaml.safe_load(p.read_text())}
    assert grids == {g[1] for g in SHIPPED_GRIDS}
    assert f"{scene} --variants {grid}" in (root / grid).read_text()  # its usage comment
    assert cli.main(["plan", str(root / scene), "--variants", str(root / grid)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert f": {count} variants from " in out[0]
    assert len(out) == count + 3


def test_grid_casts_each_cameras_truth_once_and_equals_single_renders(rail, tmp_path, monkeypatch, capsys):
    scene, grid_file = rail
    spy = TruthSpy(monkeypatch)
    out = tmp_path / "grid"
    assert cli.main(["render", str(scene), "--variants", str(grid_file), "--out", str(out), "--quiet"]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == f"4 variants, 30 jobs run, 18 shared; grid written to {out}"
    # 3 cameras at 5 cm steps, 2 more at 10 cm (rail_00 is the same): 5 truth casts for 12 truth jobs
    assert sorted(spy.cameras) == ["rail_00", "rail_01", "rail_01", "rail_02", "rail_02"]
    index = json.loads((out / "variants.json").read_text())
    assert index["format"] == "plasterbench-variants" and index["version"] == 1
    assert index["scene"] == str(scene) and index["variants_file"] == str(grid_file)
    assert index["axes"] == {"pattern": "projectors[lcd].pattern", "baseline": "acquisition[rail].step"}
    assert index["axis_order"] == ["pattern", "baseline"]
    assert [v["name"] for v in index["variants"]] == NAMES and [v["dataset"] for v in index["variants"]] == NAMES
    assert index["variants"][3]["overrides"] == {"projectors[lcd].pattern": "noise_4px", "acquisition[rail].step": 0.1}
    assert [v["jobs"] for v in index["variants"]] == [{"total": 12, "computed": c, "shared": 12 - c}
                                                      for c in (12, 8, 6, 4)]
    assert all(v["complete"] for v in index["variants"])
    page = (out / "index.html").read_text()
    for name in NAMES:
        assert f'href="{name}/report/index.html"' in page and (out / "thumbs" / f"{name}.png").is_file()
    for k, name in enumerate(NAMES):
        ds = load(out / name)
        assert ds.verify() == [] and ds.manifest.complete
        v = index["variants"][k]
        alone = api.render(scene, tmp_path / f"alone{k}", sets=v["overrides"], report=False)
        assert _tree(out / name) == _tree(alone.root), name
    # shared files are one file: the store's, linked into each dataset that has it
    depth = "truth/rail_00/depth.exr"
    assert len({(out / n / depth).stat().st_ino for n in NAMES}) == 1


def test_grid_resumes_after_ctrl_c(rail, tmp_path, monkeypatch):
    scene, grid_file = rail
    out = tmp_path / "grid"
    spy = TruthSpy(monkeypatch, stop_after=4)  # Ctrl-C at the fifth cast: the second variant's rail_02
    with pytest.raises(api.Interrupted, match=r"interrupted after 1 of 4 variants; .* keeps every finished job"):
        api.render_variants(scene, grid_file, out, report=False)
    assert [v["complete"] for v in json.loads((out / "variants.json").read_text())["variants"]] == [True] + [False] * 3
    monkeypatch.undo()
    spy = TruthSpy(monkeypatch)
    grid = api.render_variants(scene, grid_file, out, report=False)
    assert spy.cameras == ["rail_02"]  # only the cast that was interrupted
    # the first variant was done, and of the second its shared rail_00 truth and its cast of rail_01
    assert sum(grid.computed.values()) == 30 - 12 - 1
    fresh = api.render_variants(scene, grid_file, tmp_path / "fresh", report=False)
    for name in NAMES:
        assert grid.datasets[name].verify() == []
        assert _tree(out / name) == _tree(fresh.root / name)


def test_grid_named_sets_scene_section_and_errors(rail, tmp_path, capsys):
    scene, _ = rail
    data = copy.deepcopy(RAIL)
    data["variants"] = {"set": {"render.seed": 3},
                        "variants": [{"name": "dim key", "set": {"lights[key].intensity": 1.0}}],
                        "axes": {"light": {"values": [{"name": "a", "set": {"lights[room].radiance": 0.1}},
                                                      {"name": "b", "set": {"lights[room].radiance": 0.2}}]}}}
    own = tmp_path / "own.yaml"
    own.write_text(yaml.safe_dump(data, sort_keys=False))
    plans = api.plan_variants(own)  # the scene file's own section
    assert [p.variant.spec.name for p in plans] == ["dim key", "light=a", "light=b"]
    assert [p.variant.spec.dataset for p in plans] == ["dim_key", "light=a", "light=b"]
    assert plans[0].variant.overrides == {"render.seed": 3, "lights[key].intensity": 1.0}
    assert all(p.plan.scene.render.seed == 3 for p in plans)
    assert cli.main(["validate", str(own)]) == 0  # a plain load leaves the section aside
    capsys.readouterr()

    def bad(grid, expected):
        path = tmp_path / "bad.yaml"
        path.write_text(yaml.safe_dump(grid, sort_keys=False))
        assert _error(capsys, ["plan", str(scene), "--variants", str(path)]) == f"error: {path}: {expected}"

    bad({"axis": {}}, "unknown key 'axis' (did you mean 'axes'?); allowed keys: set, variants, axes")
    bad({"axes": {"pattern": {"path": "projectors[lcx].pattern", "values": ["noise_4px"]}}},
        "axes.pattern.values[0] (projectors[lcx].pattern): no item with id 'lcx' in projectors "
        "(did you mean 'lcd'?); ids: lcd")
    bad({"axes": {"baseline": {"path": "acquisition[rail].step", "values": [0.05, -0.1]}}},
        "axes.baseline.values[1] (acquisition[rail].step): must be > 0, got -0.1")
    bad({"axes": {"baseline": {"path": "acquisition[rail].step", "value": [0.05]}}},
        "axes.baseline: unknown key 'value' (did you mean 'values'?); allowed keys: path, values")
    bad({"axes": {"light": {"values": [1.0]}}},
        "axes.light.values[0]: an axis without a path takes named override sets {name, set}, got 1.0 "
        "(or give the axis a path: the key path its values set)")
    bad({"variants": [{"name": "a", "set": {"objects[0].radus": 1}}]},
        "variants[0].set.objects[0].radus: unknown key 'radus'; allowed keys: id, material, shape, center, normal, "
        "size, rotation")
    bad({"variants": [{"name": "a/b"}, {"name": "a_b"}]},
        "variants 'a/b' and 'a_b' would share the folder 'a_b'; give them distinct names")
    bad({"set": {"render.spp": 4}}, "no variants: give named override sets (variants: [...]) or axes (axes: {...})")
    assert _error(capsys, ["plan", str(scene), "--variants"]) == \
        f"error: {scene}: has no 'variants:' section; give a variants file: --variants FILE"


def test_truth_hash_leaves_out_materials_and_patterns(rail):
    scene, _ = rail
    base = api.plan(scene)
    other = api.plan(scene, sets={"projectors[lcd].pattern": "noise_4px", "lights[key].intensity": 1.0,
                                  "objects[ball].material": {"type": "diffuse", "albedo": 0.3}})
    truth = [job.id for job in base.jobs if job.kind == "truth"]
    assert len(truth) == 3 and all(base.job_inputs[j] == other.job_inputs[j] for j in truth)  # no camera's truth
    images = [job.id for job in base.jobs if job.kind != "truth"]  # every image and what reads it changes
    assert len(images) == 9 and not any(base.job_inputs[j] == other.job_inputs.get(j) for j in images)


def test_dask_renders_a_grid_as_local_does(rail, tmp_path):
    distributed = pytest.importorskip("distributed")
    scene, _ = rail
    grid = {"axes": {"pattern": GRID["axes"]["pattern"]}}
    local = api.render_variants(scene, grid, tmp_path / "local", report=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        remote = api.render_variants(scene, grid, tmp_path / "dask", executor="dask",
                                     scheduler=cluster.scheduler_address, report=False)
    assert remote.computed == local.computed == {"truth": 3, "shot": 9, "uniformity": 6}
    assert remote.shared == local.shared == {"truth": 3, "shot": 3}
    for name in local.datasets:
        assert _tree(local.root / name) == _tree(remote.root / name)

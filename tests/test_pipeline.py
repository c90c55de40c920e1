"""The pipeline takes a scene file or an already-loaded Scene: same plan, same dataset bytes
(locally and on a Dask cluster, whose workers rebuild the Scene from its resolved YAML)."""

from __future__ import annotations

import json

import pytest
import yaml

from generator.pipeline import Overrides, make_plan, render_dataset
from generator.pipeline.jobs import JOB_KINDS
from generator.scene import config as cfg

from .conftest import SCENES
from .test_resume import SCENE


def _jobs(plan) -> list[tuple[str, str, str]]:
    return [(job.kind, job.id, job.inputs) for job in plan.jobs]


@pytest.mark.parametrize("name", ["benchmark.yaml", "structured_light.yaml"])
def test_a_loaded_scene_plans_as_its_file(name):
    path = SCENES / name
    overrides = Overrides(resolution_scale=0.25, spp=4)
    from_file = make_plan(path, overrides)
    scene = cfg.load_scene(path)
    assert _jobs(make_plan(scene, overrides, scene_file=path)) == _jobs(from_file)
    assert _jobs(make_plan(scene, overrides)) == _jobs(from_file)  # a loaded scene's paths are absolute
    # what a Dask worker does with a Scene: rebuild it from its resolved YAML
    rebuilt = cfg.scene_from_data(yaml.safe_load(cfg.dump_scene_yaml(scene)))
    assert _jobs(make_plan(rebuilt, overrides)) == _jobs(from_file)
    assert {job.kind for job in from_file.jobs} <= set(JOB_KINDS)
    assert from_file.job_inputs == {job.id: job.inputs for job in from_file.jobs}


def test_the_plan_records_where_each_rectified_camera_comes_from():
    plan = make_plan(SCENES / "benchmark.yaml", Overrides(resolution_scale=0.1))
    assert plan.pairs
    for p in plan.pairs:
        assert plan.rectified_from[p.pair.first.id] == p.first_source
        assert plan.rectified_from[p.pair.second.id] == p.second_source
        assert plan.camera_blocks[p.pair.cam0.id] == p.block
        assert {r.camera.id for r in plan.rectified_of[p.first_source]} >= {p.pair.first.id}
    for sid, warps in plan.warps_of.items():
        assert all(plan.job_of[rid] == plan.job_of[sid] for rid, _, _ in warps)


def test_a_loaded_scene_renders_the_same_bytes(tmp_path, mitsuba):
    path = tmp_path / "scene.yaml"
    data = json.loads(json.dumps(SCENE))
    data["render"]["spp"] = 4
    path.write_text(yaml.safe_dump(data))
    a = render_dataset(path, tmp_path / "file")
    b = render_dataset(cfg.load_scene(path), tmp_path / "scene")
    assert (a / "manifest.json").read_bytes() == (b / "manifest.json").read_bytes()


def test_a_loaded_scene_on_dask_equals_a_local_run(tmp_path, mitsuba):
    distributed = pytest.importorskip("distributed")
    path = tmp_path / "scene.yaml"
    data = json.loads(json.dumps(SCENE))
    data["render"]["spp"] = 4
    path.write_text(yaml.safe_dump(data))
    local = render_dataset(path, tmp_path / "local", overrides=Overrides(seed=7))
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        remote = render_dataset(cfg.load_scene(path), tmp_path / "dask", overrides=Overrides(seed=7),
                                executor="dask", scheduler=cluster.scheduler_address)
    assert (local / "manifest.json").read_bytes() == (remote / "manifest.json").read_bytes()

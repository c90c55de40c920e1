"""Distributed: a Dask LocalCluster of 2 worker processes gives the local run's dataset, byte for byte."""

from __future__ import annotations

import json

import pytest
import yaml

from generator.pipeline import render_dataset

from .test_resume import SCENE

distributed = pytest.importorskip("distributed")


def test_dask_cluster_equals_local_run(tmp_path, mitsuba):
    data = json.loads(json.dumps(SCENE))
    data["render"]["spp"] = 16
    data["projectors"] = [{"id": "lcd", "pattern": "graycode",
                           "intrinsics": {"width": 32, "height": 24, "fx": 30.0, "fy": 30.0, "cx": 15.5, "cy": 11.5},
                           "pose": {"position": [0.3, -0.8, 0.9], "look_at": [0, 0, 0]}}]
    data["acquisition"][0]["shots"].append({"id": "sl", "projector": "lcd", "lights": []})
    path = tmp_path / "scene.yaml"
    path.write_text(yaml.safe_dump(data))
    local = render_dataset(path, tmp_path / "local")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        remote = render_dataset(path, tmp_path / "dask", executor="dask", scheduler=cluster.scheduler_address)
    a = json.loads((local / "manifest.json").read_text())
    b = json.loads((remote / "manifest.json").read_text())
    assert a["files"] == b["files"] and len(a["files"]) > 30
    assert (local / "manifest.json").read_bytes() == (remote / "manifest.json").read_bytes()


def test_dask_needs_a_scheduler(tmp_path, capsys):
    from generator.cli import app as cli

    path = tmp_path / "scene.yaml"
    path.write_text(yaml.safe_dump(SCENE))
    assert cli.main(["render", str(path), "--out", str(tmp_path / "o"), "--executor", "dask", "--quiet"]) == 2
    assert "--scheduler: --executor dask needs --scheduler tcp://HOST:PORT" in capsys.readouterr().err

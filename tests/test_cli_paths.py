"""Command-line paths a user hits that the other tests do not: Ctrl-C, --preview, --force,
--no-report, render --export, an unreachable --scheduler, a bad mesh file, presets, and
exporting an incomplete dataset. Each checks the exit status, the one ``error:`` line (never a
traceback) and what is on disk."""

from __future__ import annotations

import json
import logging
import signal
import socket
import sys

import pytest
import yaml

from generator.cli import app as cli
from generator.scene.intrinsics import CAMERA_PRESETS

from .test_resume import KILL_SCENE, kill_mid_run

TINY = {
    "name": "cli-paths",
    "objects": [{"id": "ground", "shape": "plane", "center": [0, 0, 0], "size": [1.0, 1.0]},
                {"id": "ball", "shape": "sphere", "center": [0, 0, 0.08], "radius": 0.08}],
    "lights": [{"id": "key", "type": "point", "position": [0.5, -0.5, 1.2], "intensity": 5.0},
               {"id": "room", "type": "ambient", "radiance": 0.05}],
    "cameras": [{"id": "cam0", "intrinsics": {"width": 64, "height": 48, "fx": 70.0, "fy": 70.0, "cx": 31.5,
                                              "cy": 23.5},
                 "pose": {"position": [0.0, -0.9, 0.7], "look_at": [0, 0, 0.05]}}],
    "render": {"spp": 64, "max_depth": 3, "seed": 0},
}


def _write(path, data):
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _one_error(err: str) -> str:
    """The single ``error:`` line of stderr (and nothing that looks like a traceback)."""
    lines = [line for line in err.splitlines() if line.strip()]
    assert "Traceback" not in err and len([x for x in lines if x.startswith("error: ")]) == 1, err
    return next(x for x in lines if x.startswith("error: "))


def _camera(root, cid="cam0") -> dict:
    return json.loads((root / "cameras" / f"{cid}.json").read_text())


def _resolved_render(root) -> dict:
    return yaml.safe_load((root / "scene.resolved.yaml").read_text())["render"]


# --------------------------------------------------------------------------------------------
# Ctrl-C, and exporting the incomplete dataset it leaves


@pytest.fixture(scope="module")
def interrupted(tmp_path_factory, mitsuba):
    """A render of 72 tiny jobs sent SIGINT (Ctrl-C) once it has recorded a job."""
    tmp = tmp_path_factory.mktemp("ctrl_c")
    path = _write(tmp / "scene.yaml", KILL_SCENE)
    out = tmp / "out"
    cmd = [sys.executable, "-m", "generator", "render", str(path), "--out", str(out), "--no-report"]
    with open(tmp / "stderr.txt", "w") as stderr:
        n0, n1, manifest, rc = kill_mid_run(cmd, out, signal.SIGINT, stderr=stderr)
    return path, out, n1, manifest, rc, (tmp / "stderr.txt").read_text()


def test_ctrl_c_exits_130_and_keeps_an_incomplete_dataset(interrupted):
    path, out, done, manifest, rc, err = interrupted
    assert rc == 130
    assert manifest["complete"] is False and 0 < done < 72
    last = [line for line in err.splitlines() if line.strip()][-1]
    assert last.startswith("interrupted after ") and last.endswith(" of 72 jobs; "
                                                                   f"{out} keeps them — run again to resume")
    assert "Traceback" not in err
    assert not [p for p in out.rglob("*") if ".tmp-" in p.name]  # no half-written file left behind


def test_exporting_an_incomplete_dataset_is_refused(interrupted, capsys):
    path, out, *_ = interrupted
    for fmt in ("colmap", "all"):
        assert cli.main(["export", str(out), "--format", fmt]) == 2
        line = _one_error(capsys.readouterr().err)
        assert line == f"error: {out}: the dataset is incomplete: run render again to finish it"
    assert not (out / "exports").exists() or not any((out / "exports").iterdir())
    assert cli.main(["info", str(out)]) == 0  # the files it lists are intact
    assert "status   INCOMPLETE (run render again to resume)" in capsys.readouterr().out


# --------------------------------------------------------------------------------------------
# render options


def test_preview_applies_its_defaults(tmp_path, mitsuba, monkeypatch, capsys):
    """--preview: spp 16 and resolution scale 0.25 unless given, output renders/<name>-preview/."""
    path = _write(tmp_path / "tiny.yaml", TINY)
    monkeypatch.chdir(tmp_path)
    assert cli.main(["render", "tiny.yaml", "--preview", "--quiet", "--no-report"]) == 0
    out = capsys.readouterr().out
    root = tmp_path / "renders" / "cli-paths-preview"
    assert "this was a preview; the full set: plasterbench render tiny.yaml" in out
    cam = _camera(root)
    assert (cam["width"], cam["height"]) == (16, 12)  # 64×48 × 0.25
    assert cam["K"] == [[17.5, 0.0, 7.5], [0.0, 17.5, 5.5], [0.0, 0.0, 1.0]]  # fx × 0.25, (c + ½)·0.25 − ½
    assert _resolved_render(root)["spp"] == 16
    assert json.loads((root / "manifest.json").read_text())["complete"] is True
    # given values win over the preview's
    assert cli.main(["render", str(path), "--preview", "--spp", "4", "--resolution-scale", "0.5",
                     "--out", str(tmp_path / "given"), "--quiet", "--no-report"]) == 0
    cam = _camera(tmp_path / "given")
    assert (cam["width"], cam["height"], cam["K"][0][0]) == (32, 24, 35.0)
    assert _resolved_render(tmp_path / "given")["spp"] == 4
    assert not (tmp_path / "renders" / "cli-paths").exists()


def test_no_report_then_report(tmp_path, mitsuba, capsys):
    path = _write(tmp_path / "tiny.yaml", TINY)
    out = tmp_path / "out"
    args = ["render", str(path), "--out", str(out), "--spp", "4", "--resolution-scale", "0.5", "--quiet"]
    assert cli.main([*args, "--no-report"]) == 0
    assert "report:" not in capsys.readouterr().out and not (out / "report").exists()
    assert cli.main(args) == 0  # nothing left to render: the report alone is written
    assert f"report: {out / 'report' / 'index.html'}" in capsys.readouterr().out
    assert (out / "report" / "index.html").stat().st_size > 1000


def test_force_rerenders_and_overwrites_another_scene(tmp_path, mitsuba, capsys, caplog):
    path = _write(tmp_path / "tiny.yaml", TINY)
    out = tmp_path / "out"
    args = ["--out", str(out), "--spp", "4", "--resolution-scale", "0.5", "--quiet", "--no-report"]
    assert cli.main(["render", str(path), *args]) == 0
    files = json.loads((out / "manifest.json").read_text())["files"]
    mtimes = {rel: (out / rel).stat().st_mtime_ns for rel in files}
    jobs = json.loads((out / "manifest.json").read_text())["jobs"]
    assert set(jobs) == {"truth/cam0", "shot/cam0"}
    # the same scene again: resumed, nothing rewritten; with --force: every job runs again (its
    # progress line says so) to the same bytes, and a file that would get exactly its bytes again
    # is left untouched (io.atomic_write_bytes), so every file keeps its time
    assert cli.main(["render", str(path), *args]) == 0
    assert all((out / rel).stat().st_mtime_ns == mtimes[rel] for rel in files)
    caplog.clear()
    with caplog.at_level(logging.INFO):
        assert cli.main(["render", str(path), *[a for a in args if a != "--quiet"], "--force"]) == 0
    assert {job for job in ("truth cam0: 32×24 px in", "shot cam0: 4 spp in") if job in caplog.text} == {
        "truth cam0: 32×24 px in", "shot cam0: 4 spp in"}
    assert json.loads((out / "manifest.json").read_text())["files"] == files
    assert all((out / rel).stat().st_mtime_ns == mtimes[rel] for rel in files)
    # another scene into that folder: refused, then overwritten with --force
    other = _write(tmp_path / "other.yaml", {**TINY, "name": "another"})
    capsys.readouterr()
    assert cli.main(["render", str(other), *args]) == 2
    assert _one_error(capsys.readouterr().err) == (f"error: {out}: holds a dataset of scene 'cli-paths', not "
                                                   "'another'; choose another --out or pass --force to overwrite")
    assert json.loads((out / "manifest.json").read_text())["scene"]["name"] == "cli-paths"
    assert cli.main(["render", str(other), *args, "--force"]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["scene"]["name"] == "another" and manifest["complete"] is True


def test_render_export(tmp_path, mitsuba, capsys):
    path = _write(tmp_path / "tiny.yaml", TINY)
    out = tmp_path / "out"
    args = ["render", str(path), "--spp", "4", "--resolution-scale", "0.5", "--quiet", "--no-report"]
    # an unknown format is refused before anything renders
    assert cli.main([*args, "--out", str(out), "--export", "colmap", "--export", "nope"]) == 2
    assert _one_error(capsys.readouterr().err).startswith(
        "error: --format: unknown export format 'nope' (did you mean 'opencv'?)")
    assert not out.exists()
    assert cli.main([*args, "--out", str(out), "--export", "colmap", "--export", "ply,opencv"]) == 0
    assert sorted(p.name for p in (out / "exports").iterdir()) == ["colmap", "opencv", "ply"]
    cameras = (out / "exports/colmap/sparse/0/cameras.txt").read_text()
    # COLMAP pixel centres: cx, cy + 0.5 (32×24 at scale 0.5: fx 35, cx 15.5 → 16)
    assert "1 PINHOLE 32 24 35.0 35.0 16.0 12.0" in cameras
    assert (out / "exports/opencv/cameras/cam0.yml").is_file() and (out / "exports/ply/clouds/cam0.ply").is_file()


def test_unreachable_scheduler_is_one_error_line(tmp_path, mitsuba, capsys):
    path = _write(tmp_path / "tiny.yaml", TINY)
    with socket.socket() as s:  # a port that nothing listens on (just released)
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    args = ["render", str(path), "--out", str(tmp_path / "out"), "--spp", "4", "--executor", "dask", "--quiet"]
    assert cli.main([*args, "--scheduler", f"tcp://127.0.0.1:{port}"]) == 2
    line = _one_error(capsys.readouterr().err)
    assert line.startswith(f"error: --scheduler: cannot reach the Dask scheduler tcp://127.0.0.1:{port}: ")
    assert "refused" in line
    for bad, words in (("nonsense://", "unknown address scheme 'nonsense'"),
                       ("tcp://127.0.0.1:99999", "Port out of range")):
        assert cli.main([*args, "--scheduler", bad]) == 2
        line = _one_error(capsys.readouterr().err)
        assert line.startswith(f"error: --scheduler: cannot reach the Dask scheduler {bad}: ") and words in line


@pytest.mark.parametrize("name, content, words", [
    ("bad.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1 2\n", "could not read mesh"),
    ("bad.obj", "v 0 0 0\nf 1 2 3\n", "could not read mesh"),
    ("empty.stl", "solid nothing\nendsolid nothing\n", "contains no faces"),
    ("missing.obj", None, "mesh file not found"),
])
def test_bad_mesh_file_is_one_error_line(tmp_path, capsys, name, content, words):
    if content is not None:
        (tmp_path / name).write_text(content)
    data = {**TINY, "objects": [*TINY["objects"], {"id": "thing", "shape": "mesh", "file": name}]}
    path = _write(tmp_path / "scene.yaml", data)
    for command in (["validate", str(path)], ["render", str(path), "--out", str(tmp_path / "out"), "--quiet"]):
        assert cli.main(command) == 2
        line = _one_error(capsys.readouterr().err)
        assert line.startswith(f"error: {path}: objects[2].file: ") and words in line and name in line
    assert not (tmp_path / "out").exists()


def test_presets(capsys):
    assert cli.main(["presets"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == len(CAMERA_PRESETS) >= 2
    assert "isprs_benchmark: 1360×904 px, fx 2909.10 fy 2909.10 cx 748.40 cy 408.70" in lines
    assert [line.split(":")[0] for line in lines] == list(CAMERA_PRESETS)

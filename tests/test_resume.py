"""Resumable, content-addressed rendering: kill -9 at random moments and resume to the same bytes;
a changed light re-renders only the shots it touches."""

from __future__ import annotations

import json
import math
import os
import random
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

from generator import io
from generator.cli import app as cli
from generator.pipeline import render_dataset

POSE = {"look_at": [0.0, 0.0, 0.05]}
SCENE = {
    "name": "resume",
    "objects": [{"id": "ground", "shape": "plane", "center": [0, 0, 0], "size": [1.0, 1.0]},
                {"id": "ball", "shape": "sphere", "center": [0, 0, 0.08], "radius": 0.08}],
    "lights": [{"id": "key", "type": "point", "position": [0.5, -0.5, 1.2], "intensity": 5.0},
               {"id": "fill", "type": "point", "position": [-0.5, -0.4, 1.0], "intensity": 2.0},
               {"id": "room", "type": "ambient", "radiance": 0.05}],
    "acquisition": [{"id": "st", "type": "stations",
                     "intrinsics": {"width": 64, "height": 48, "fx": 70.0, "fy": 70.0, "cx": 31.5, "cy": 23.5},
                     "poses": [{"position": [x, -0.9, 0.7], **POSE} for x in (-0.2, 0.0, 0.2)],
                     "shots": [{"id": "keylit", "lights": ["key", "room"]}, {"id": "filllit", "lights": ["fill"]}]}],
    "render": {"spp": 256, "max_depth": 3, "seed": 0},
}


def _files(root):
    return json.loads((root / "manifest.json").read_text())["files"]


def _no_temp_files(root):
    return not [p for p in root.rglob("*") if io.TMP_MARK in p.name]


# many tiny jobs (24 truth and 48 shot jobs of a 32×24 camera, a few tens of ms each), so that
# a kill lands between two of them — or inside one — whatever the machine's speed; 256 spp, so
# that the job loop outlasts the manifest's once-a-second rewrite that shows it is running
KILL_SCENE = {**SCENE, "name": "resume-kills", "render": {"spp": 256, "max_depth": 3, "seed": 0},
              "acquisition": [{**SCENE["acquisition"][0],
                               "intrinsics": {"width": 32, "height": 24, "fx": 35.0, "fy": 35.0, "cx": 15.5,
                                              "cy": 11.5},
                               "poses": [{"position": [0.9 * math.cos(a), 0.9 * math.sin(a), 0.7], **POSE}
                                         for a in np.linspace(0, 2 * math.pi, 24, endpoint=False).tolist()]}]}


def _manifest(root):
    """The manifest as plain data, or None before the first one is written."""
    try:
        return json.loads((root / "manifest.json").read_text())
    except FileNotFoundError:
        return None


def kill_mid_run(cmd, out, sig, wait_for=(), timeout=60.0, stderr=subprocess.DEVNULL):
    """Start ``cmd`` (a render into ``out``) and send it ``sig`` once it is provably inside its
    job loop: its manifest records a job more than it had at the start, and it has itself
    written every file in ``wait_for`` (newer than its start). Returns (jobs recorded before the
    run, jobs recorded after it, the manifest after it, the return code); ``stderr``: where its
    stderr goes."""
    before = _manifest(out)
    n0 = len(before["jobs"]) if before else 0
    t_start = time.time_ns()
    # SIGINT as a terminal gives it, also where this process ignores it (started in the background
    # by a shell without job control, which ignores SIGINT in what it starts with &)
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=stderr,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))

    def written(rel):
        try:
            return (out / rel).stat().st_mtime_ns >= t_start
        except FileNotFoundError:
            return False

    t0 = time.perf_counter()
    while True:
        m = _manifest(out)
        # an incomplete manifest: a complete one is written after the job loop, when a kill is too late
        if m is not None and len(m["jobs"]) > n0 and m["complete"] is False and all(written(rel) for rel in wait_for):
            break
        assert proc.poll() is None, "the render ended before the kill"
        assert time.perf_counter() - t0 < timeout
        time.sleep(0.002)
    os.kill(proc.pid, sig)
    rc = proc.wait()
    after = _manifest(out)
    return n0, len(after["jobs"]), after, rc


def test_kill_and_resume_is_byte_identical(tmp_path, mitsuba):
    """10 SIGKILLs that provably land mid-run, each right after a chosen job (10 of the 72, in
    truth and shot jobs) has written its files: before each kill, the manifest records jobs that
    run did; after it, the manifest says incomplete and jobs are left. The resumed dataset equals
    an uninterrupted render byte for byte."""
    from generator import api

    path = tmp_path / "scene.yaml"
    path.write_text(yaml.safe_dump(KILL_SCENE))
    reference = render_dataset(path, tmp_path / "reference")
    jobs = json.loads((reference / "manifest.json").read_text())["jobs"]
    order = [job.id for job in api.plan(path).jobs]
    assert len(order) == len(jobs) == 72 and order[0].startswith("truth/") and order[-1].startswith("shot/")
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "generator", "render", str(path), "--out", str(out), "--quiet", "--no-report"]
    targets = sorted(random.Random(1).sample(range(1, 70), 10))
    assert any(order[t].startswith("truth/") for t in targets) and any(order[t].startswith("shot/") for t in targets)
    kills = []
    for target in targets:
        n0, n1, manifest, rc = kill_mid_run(cmd, out, signal.SIGKILL, wait_for=jobs[order[target]]["files"])
        assert rc == -signal.SIGKILL
        assert manifest["complete"] is False and n0 < n1 < len(order), (n0, n1)  # jobs done before, jobs left after
        kills.append((order[target], n0, n1))
    print(f"{len(kills)} kills (after job, manifest jobs before → after): {kills}")
    subprocess.run(cmd, check=True, capture_output=True)  # resume to the end
    assert _manifest(out)["complete"] is True
    assert _files(out) == _files(reference)  # every file, byte for byte (sha256)
    for rel in _files(reference):
        assert (out / rel).read_bytes() == (reference / rel).read_bytes()
    assert (out / "manifest.json").read_bytes() == (reference / "manifest.json").read_bytes()
    assert _no_temp_files(out)


def test_changed_light_rerenders_only_its_shots(tmp_path, mitsuba, capsys):
    path = tmp_path / "scene.yaml"
    data = json.loads(json.dumps(SCENE))
    data["render"]["spp"] = 4
    path.write_text(yaml.safe_dump(data))
    out = render_dataset(path, tmp_path / "out")
    before = {rel: (out / rel).stat().st_mtime_ns for rel in _files(out)}
    data["lights"][0]["intensity"] = 7.0  # brighter key: its shots change, shadows do not
    path.write_text(yaml.safe_dump(data))
    assert cli.main(["plan", str(path), "--out", str(out)]) == 0
    plan = capsys.readouterr().out
    assert plan.count("todo") == 3 and "shot/st_00__keylit  1 shot(s)  todo" in plan
    render_dataset(path, out)
    after = {rel: (out / rel).stat().st_mtime_ns for rel in _files(out)}
    changed = {rel for rel in before if before[rel] != after[rel]}
    assert changed - {"scene.resolved.yaml"} == {f"images/st_{i:02d}__keylit.{ext}" for i in range(3)
                                                 for ext in ("exr", "png")}
    data["lights"][0]["position"] = [0.4, -0.5, 1.2]  # a moved key: its shots and the truth shadows
    path.write_text(yaml.safe_dump(data))
    render_dataset(path, out)
    moved = {rel for rel in after if after[rel] != (out / rel).stat().st_mtime_ns}
    assert "truth/st_00/shadow_key.png" in moved and "images/st_00__filllit.exr" not in moved


def test_write_failure_is_a_clear_error(tmp_path, mitsuba, monkeypatch, capsys):
    import errno

    from generator.pipeline import delivery

    path = tmp_path / "scene.yaml"
    data = json.loads(json.dumps(SCENE))
    data["render"]["spp"] = 4
    path.write_text(yaml.safe_dump(data))

    def full_disk(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(delivery, "write_unit", full_disk)
    assert cli.main(["render", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "No space left on device" in err and "run again to resume" in err and "Traceback" not in err
    manifest = json.loads((tmp_path / "out/manifest.json").read_text())
    assert manifest["complete"] is False and all(j.startswith("truth/") for j in manifest["jobs"])
    monkeypatch.undo()
    render_dataset(path, tmp_path / "out")  # resumes once the disk has room
    assert json.loads((tmp_path / "out/manifest.json").read_text())["complete"] is True


def test_ctrl_c_is_noted_and_raised_between_jobs():
    """CtrlC (generator.pipeline.run): a first SIGINT only notes (it raises at check, between
    jobs: Mitsuba's render can hang when interrupted inside it), a second raises at once, and
    the previous handler comes back."""
    from generator.pipeline.run import CtrlC

    outer = signal.signal(signal.SIGINT, signal.default_int_handler)  # as in a terminal (see kill_mid_run)
    before = signal.getsignal(signal.SIGINT)
    try:
        _ctrl_c_twice(CtrlC)
    finally:
        signal.signal(signal.SIGINT, outer)
    assert before is signal.default_int_handler


def _ctrl_c_twice(CtrlC) -> None:
    before = signal.getsignal(signal.SIGINT)
    with CtrlC() as ctrl_c:
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.05)  # the handler runs at the next bytecode boundary: no exception here
        assert ctrl_c.pressed
        with pytest.raises(KeyboardInterrupt):
            ctrl_c.check()
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)
    assert signal.getsignal(signal.SIGINT) is before

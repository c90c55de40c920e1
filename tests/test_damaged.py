"""A damaged dataset: every reading command and the Dataset accessors answer with one line.

One small dataset (sphere_on_plane at resolution scale 0.1: 32×24 px, 4 spp) is rendered once
per module; every case damages one file of a copy of it. The matrix is issue 12's: 4 commands
(info, evaluate, export --format all, report) × 11 damages. A command that reads the damaged
file, or one whose file the manifest lists and is missing, fails with exactly one
``error: DIR/relative/path: …`` line saying what is wrong and how to repair it (status 2; info:
status 1 with the listing of the bad files, 2 when there is no manifest to list); never a
traceback. The sha256 of a file is checked when it is read, and evaluate and export also check
every truth layer of the cameras they use, so each of the 44 cases fails cleanly (NOT_READ, the
cases allowed to succeed, is empty).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from generator import api, io
from generator.cli.app import main
from generator.dataset import load
from generator.errors import UserError

SCENE = Path(__file__).resolve().parent.parent / "scenes" / "sphere_on_plane.yaml"
SETTINGS = {"spp": 4, "resolution_scale": 0.1}


def _truncate(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _empty(path: Path) -> None:
    path.write_bytes(b"")


def _delete(path: Path) -> None:
    path.unlink()


def _garbage(path: Path) -> None:
    path.write_text("{ not: [json, or yaml\n")


# id → (relative path, damage, what the error says is wrong)
DAMAGES = {
    "truth_exr_truncated": ("truth/cam0/depth.exr", _truncate, "damaged"),
    "normal_exr_truncated": ("truth/cam0/normal_camera.exr", _truncate, "damaged"),
    "image_png_truncated": ("images/cam0.png", _truncate, "damaged"),
    "mask_emptied": ("truth/cam0/mask.png", _empty, "damaged"),
    "objects_emptied": ("truth/cam0/objects.png", _empty, "damaged"),
    "camera_json_deleted": ("cameras/cam0.json", _delete, "missing"),
    "truth_exr_deleted": ("truth/cam0/depth.exr", _delete, "missing"),
    "image_exr_deleted": ("images/cam0.exr", _delete, "missing"),
    "manifest_garbage": ("manifest.json", _garbage, "not valid JSON"),
    "scene_garbage": ("scene.resolved.yaml", _garbage, "damaged"),
    "camera_json_garbage": ("cameras/cam0.json", _garbage, "damaged"),
}

# (command, damage) where the command never reads the damaged file and rightly succeeds:
# evaluate --depth reads neither the normals nor mask.png; no export format of a dataset without
# a photometric block reads normal_camera.exr, mask.png or objects.png.
NOT_READ: set[tuple[str, str]] = set()  # evaluate and export check every truth layer of what they use

REPAIR = "render it again"


@pytest.fixture(scope="module")
def base(tmp_path_factory) -> tuple[Path, Path]:
    """(dataset folder, a depth PFM made from its truth) — never modified by the tests."""
    tmp = tmp_path_factory.mktemp("damaged")
    ds = api.render(SCENE, tmp / "base", report=False, **SETTINGS)
    depth = ds.truth("cam0", "depth")
    pfm = tmp / "depth.pfm"
    io.write_pfm(pfm, np.where(np.isfinite(depth), depth, np.nan))
    return ds.root, pfm


def _copy(base: tuple[Path, Path], tmp_path: Path, damage: str | None = None) -> Path:
    root = tmp_path / "ds"
    shutil.copytree(base[0], root)
    if damage is not None:
        rel, action, _ = DAMAGES[damage]
        action(root / rel)
    return root


def _argv(command: str, root: Path, pfm: Path) -> list[str]:
    return {"info": ["info", str(root)], "evaluate": ["evaluate", str(root), "--depth", str(pfm), "--no-pictures"],
            "export": ["export", str(root), "--format", "all"], "report": ["report", str(root)]}[command]


@pytest.mark.parametrize("damage", list(DAMAGES))
@pytest.mark.parametrize("command", ["info", "evaluate", "export", "report"])
def test_damaged_dataset(base, tmp_path, capsys, command, damage):
    root = _copy(base, tmp_path, damage)
    rel, _, what = DAMAGES[damage]
    rc = main(_argv(command, root, base[1]))
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    errors = [line for line in err.splitlines() if line.startswith("error:")]
    if (command, damage) in NOT_READ:
        assert rc == 0 and errors == []
        return
    assert rc == (1 if command == "info" and damage != "manifest_garbage" else 2)
    assert len(errors) == 1, err
    assert errors[0].startswith(f"error: {root / rel}: {what}"), errors[0]
    assert REPAIR in errors[0] and f"--out {root}" in errors[0]
    if command == "info" and rc == 1:  # the listing, then the error
        assert "files    14, 1 missing or damaged:" in out
        state = "missing" if what == "missing" else "damaged (sha256 differs)"
        assert f"\n  {rel}: {state}\n" in out
        if rel == "cameras/cam0.json":
            assert "  cam0: cameras/cam0.json cannot be read (see below)" in out
        else:
            assert "  cam0: 32×24 px" in out


def test_info_lists_every_bad_file(base, tmp_path, capsys):
    root = _copy(base, tmp_path, "truth_exr_truncated")
    DAMAGES["image_exr_deleted"][1](root / "images/cam0.exr")
    assert main(["info", str(root)]) == 1
    out, err = capsys.readouterr()
    assert "files    14, 2 missing or damaged:\n  images/cam0.exr: missing\n" \
           "  truth/cam0/depth.exr: damaged (sha256 differs)\n" in out
    (line,) = err.splitlines()
    assert line.startswith(f"error: {root}/images/cam0.exr: missing (and 1 more files, listed above); {REPAIR}")


def test_intact_copy_reads_clean(base, tmp_path, capsys):
    """The undamaged copy: every command succeeds, info exits 0 (the matrix's control)."""
    root = _copy(base, tmp_path)
    for command in ("info", "evaluate", "export", "report"):
        assert main(_argv(command, root, base[1])) == 0, command
    out, err = capsys.readouterr()
    assert "all sha256 match" in out and "error:" not in err


def test_accessors_name_the_file(base, tmp_path):
    """generator.dataset.load and the Dataset accessors: UserError with file = DIR/relative/path."""
    root = _copy(base, tmp_path, "truth_exr_truncated")
    (root / "cameras/cam0.json").unlink()
    _empty(root / "images/cam0.png")
    _garbage(root / "scene.resolved.yaml")
    ds = load(root)  # the manifest only: files are read, and checked, on use
    assert len(ds.cameras) == 1 and "cam0" in ds.cameras and list(ds.cameras) == ["cam0"]
    cases = [(lambda: ds.truth("cam0", "depth"), "truth/cam0/depth.exr", "damaged: its sha256 is not the one"),
             (lambda: ds.cameras["cam0"], "cameras/cam0.json", "missing"),
             (lambda: ds.image("cam0", "png"), "images/cam0.png", "damaged"),
             (ds.scene, "scene.resolved.yaml", "damaged"),
             (ds.check_files, "cameras/cam0.json", "missing")]
    for read, rel, what in cases:
        with pytest.raises(UserError) as info:
            read()
        assert info.value.file == str(root / rel) and info.value.message.startswith(what), info.value
        assert REPAIR in info.value.message
    assert ds.truth("cam0", "normal_camera").shape == (24, 32, 3)  # intact files still read
    assert sorted(ds.verify()) == ["cameras/cam0.json", "images/cam0.png", "scene.resolved.yaml",
                                   "truth/cam0/depth.exr"]
    assert ds.missing() == ["cameras/cam0.json"]

    _garbage(root / "manifest.json")
    with pytest.raises(UserError) as info:
        load(root)
    assert info.value.file == str(root / "manifest.json") and info.value.message.startswith("not valid JSON")


def test_undecodable_file_of_an_incomplete_dataset(base, tmp_path):
    """A file the manifest does not record yet (an interrupted render) has no sha256 to check:
    its decoder's failure is caught and named; a missing one says the dataset is incomplete."""
    root = _copy(base, tmp_path, "truth_exr_truncated")
    manifest = json.loads((root / "manifest.json").read_text())
    manifest["complete"] = False
    for rel in ("truth/cam0/depth.exr", "images/cam0.png"):
        del manifest["files"][rel]
    io.write_json(root / "manifest.json", manifest)
    _garbage(root / "images/cam0.png")
    ds = load(root)
    with pytest.raises(UserError) as info:
        ds.truth("cam0", "depth")
    assert info.value.file == str(root / "truth/cam0/depth.exr")
    assert info.value.message.startswith("cannot be read as the EXR file of truth layer depth (")
    with pytest.raises(UserError) as info:
        ds.image("cam0", "png")
    assert info.value.message.startswith("cannot be read as a PNG file (")
    (root / "truth/cam0/depth.exr").unlink()
    with pytest.raises(UserError) as info:
        ds.truth("cam0", "depth")
    assert info.value.message.startswith("not written yet; the dataset is incomplete")
    ds.check_files()  # only recorded files must be there


@pytest.mark.parametrize("damages", [("truth_exr_truncated", "camera_json_deleted", "scene_garbage"),
                                     ("manifest_garbage",)])
def test_render_again_repairs(base, tmp_path, damages):
    """What the error says: rendering again (it resumes) gives back the same files."""
    root = _copy(base, tmp_path)
    for d in damages:
        DAMAGES[d][1](root / DAMAGES[d][0])
    image = root / "images/cam0.exr"
    stamp = image.stat().st_mtime_ns
    ds = api.render(SCENE, root, report=False, **SETTINGS)
    assert ds.verify() == []
    assert ds.manifest.files == load(base[0]).manifest.files  # every file byte for byte as before
    if "manifest_garbage" not in damages:
        assert image.stat().st_mtime_ns == stamp  # the shot was intact: not redone
    assert main(["info", str(root)]) == 0

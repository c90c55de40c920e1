"""Batch scoring: `plasterbench evaluate` over a results folder, a CSV list and a variant grid.

Two tiny renders of one triplet scene that differ only in the projector's pattern form a grid
(``OUT/variants.json`` with the axis ``pattern``). OpenCV StereoSGBM matches the two rectified
pairs of each (studies/common.py, the studies' reference matcher); its disparities are the
results, named by pair. The table must have one row per result with the override column, and
its figures must be those of the single ``evaluate`` of the same file.
"""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from generator import api, io
from generator.cli import main
from generator.errors import UserError
from generator.evaluate.batch import lookup
from generator.evaluate.settings import Settings

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "studies"))
from common import match_pair, write_disparity  # noqa: E402  (studies/ is a folder of scripts)

PATTERNS = ("speckle_jennings", "blank")


def _scene(pattern: str) -> dict:
    return {
        "name": "batch-triplet",
        "objects": [{"id": "table", "shape": "plane", "center": [0, 0, 0], "size": [1.6, 1.6]},
                    {"id": "dome", "shape": "sphere", "center": [0.04, 0.03, 0.07], "radius": 0.07},
                    {"id": "block", "shape": "box", "center": [-0.12, -0.02, 0.04], "size": [0.08, 0.1, 0.08],
                     "rotation": [0, 0, 30]}],
        "lights": [{"id": "room", "type": "ambient", "radiance": 0.01}],
        "projectors": [{"id": "lcd", "pattern": pattern, "brightness": 2.0,
                        "intrinsics": {"width": 256, "height": 192, "fx": 300.0, "fy": 300.0, "cx": 127.5,
                                       "cy": 95.5},
                        "pose": {"position": [0.25, -0.85, 0.95], "look_at": [0, 0, 0.03]}}],
        "acquisition": [{"id": "narrow", "type": "triplet", "baselines": [0.1, 0.1],
                         "intrinsics": {"width": 200, "height": 150, "fx": 260.0, "fy": 260.0, "cx": 100.3,
                                        "cy": 74.2},
                         "center": {"position": [0.0, -0.9, 0.75], "look_at": [0, 0, 0.04]}}],
        "render": {"spp": 16, "max_depth": 2, "seed": 0},
    }


@pytest.fixture(scope="module")
def grid(tmp_path_factory, mitsuba):
    """A pattern grid rendered by `render --variants` (OUT/pattern=<p>/ datasets and
    OUT/variants.json), each dataset with results/disparity/<pair>.pfm from SGBM."""
    out = tmp_path_factory.mktemp("grid")
    path = out / "scene.yaml"
    path.write_text(yaml.safe_dump(_scene(PATTERNS[0])))
    result = api.render_variants(path, {"axes": {"pattern": {"path": "projectors[lcd].pattern",
                                                             "values": list(PATTERNS)}}}, out / "grid")
    for variant in json.loads((result.root / "variants.json").read_text())["variants"]:
        ds = api.open_dataset(result.root / variant["dataset"])
        for pair in ds.manifest.pairs:
            write_disparity(ds.root / "results", pair, match_pair(ds, pair))
    return result.root


def _dataset(grid, pattern: str) -> Path:
    return grid / f"pattern={pattern}"


def test_grid_table_rows_overrides_and_single_evaluate(grid):
    scores = api.evaluate_batch(grid, plots=["bad1:pattern", "sigma_disparity:pair"])
    t = scores.table
    assert scores.out == grid / "scores" and not scores.errors
    # one row per result: 2 variants × 2 pairs
    assert len(t.rows) == 4
    assert t.columns[:2] == ["variant", "pattern"]
    assert {(r["variant"], r["pattern"], r["pair"]) for r in t.rows} == {
        (f"pattern={p}", p, pair) for p in PATTERNS for pair in ("narrow_lc", "narrow_ct")}
    for r in t.rows:
        assert r["kind"] == "disparity" and r["camera"] == f"narrow_{'left' if r['pair'] == 'narrow_lc' else 'top'}" \
            "_rect_" + r["pair"]
        # the pair geometry at the median truth point: B = 0.1 m, about 6° at about 1.2 m
        assert r["baseline_m"] == pytest.approx(0.1, abs=1e-9)
        assert 4.0 < r["angle_deg"] < 8.0 and 0.08 < r["bh"] < 0.12
    # each figure equals the single evaluate of the same file
    for r in t.rows:
        single = api.evaluate(r["dataset"], r["camera"], disparity=r["file"], right=r["right"], write=False)
        f = single.report["figures"]
        assert r["bad1"] == lookup(f, "middlebury.masks.nonocc.bad1")
        assert r["a"] == f["reference_view"]["masks"]["all"]["accuracy"]
        assert r["sigma_disparity"] == f["precision"]["masks"]["all"]["disparity"]["std"]
        stored = json.loads(Path(r["evaluation"]).read_text())["figures"]
        assert stored["middlebury"]["masks"]["nonocc"]["bad1"] == r["bad1"]
    by = {(r["pattern"], r["pair"]): r for r in t.rows}
    # the speckle gives SGBM texture, the blank pattern none
    for pair in ("narrow_lc", "narrow_ct"):
        assert by[("speckle_jennings", pair)]["bad1"] < 0.25 < by[("blank", pair)]["bad1"]
        assert by[("speckle_jennings", pair)]["sigma_disparity"] < 0.5
    # the CSV holds the same rows and columns
    with open(scores.csv, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [list(rows[0])] == [t.columns] and len(rows) == 4
    for r, table_row in zip(rows, t.rows):
        assert r["pattern"] == table_row["pattern"] and float(r["bad1"]) == table_row["bad1"]
    data = json.loads(scores.json.read_text())
    assert data["format"] == "plasterbench-scores" and len(data["rows"]) == 4
    # the plots: a bar chart (pattern is categorical) and another, valid PNG files
    assert [p["style"] for p in data["plots"]] == ["bars", "bars"]
    assert [p["series"] for p in data["plots"]] == [2, 2]  # bad1 vs pattern: one series per pair
    for path in scores.plots:
        head = path.read_bytes()[:8]
        assert head == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 5000
    page = (grid / "scores" / "index.html").read_text()
    assert "bad1_vs_pattern.png" in page and "<table>" in page
    assert 'href="scores/index.html"' in (grid / "index.html").read_text()  # the grid's page links it


def test_dataset_results_folder_svg_plot_and_report(grid, tmp_path):
    root = _dataset(grid, PATTERNS[0])
    scores = api.evaluate_batch(root, plots=["sigma_range:angle_deg"], plot_format="svg", mask="object:dome")
    t = scores.table
    assert len(t.rows) == 2 and "variant" not in t.columns and "pattern" not in t.columns
    assert t.mask == "object:dome"
    single = api.evaluate(root, t.rows[0]["camera"], disparity=t.rows[0]["file"], right=t.rows[0]["right"],
                          write=False).report["figures"]
    assert t.rows[0]["sigma_range"] == single["precision"]["masks"]["object:dome"]["range"]["std"]
    assert t.rows[0]["c"] == single["reference_view"]["masks"]["object:dome"]["completeness"]
    (plot,) = scores.plots
    svg = plot.read_text()
    assert plot.suffix == ".svg" and svg.lstrip().startswith("<?xml") and "<svg" in svg
    assert t.plots[0]["style"] == "lines"  # angle is numeric
    # the dataset's report page shows the scores section
    report = (root / "report" / "index.html").read_text()
    assert 'id="scores"' in report and "../scores/sigma_range_vs_angle_deg.svg" in report


def test_csv_list_with_labels_and_the_command_line(grid, tmp_path, capsys):
    root = _dataset(grid, PATTERNS[0])
    d = root / "results" / "disparity"
    listing = tmp_path / "list.csv"
    listing.write_text("kind,file,pair,matcher\n"
                       f"disparity,{d / 'narrow_lc.pfm'},narrow_lc,sgbm5\n"
                       f"disparity,{d / 'narrow_ct.pfm'},,sgbm5\n")  # no pair column: the file's stem names it
    status = main(["evaluate", str(root), "--list", str(listing), "--out", str(tmp_path / "s"),
                   "--plot", "bad2:matcher"])
    out = capsys.readouterr().out
    assert status == 0 and "2 results scored" in out
    data = json.loads((tmp_path / "s" / "scores.json").read_text())
    assert [r["matcher"] for r in data["rows"]] == ["sgbm5", "sgbm5"]
    assert [r["pair"] for r in data["rows"]] == ["narrow_lc", "narrow_ct"]
    folder = api.evaluate_batch(root, report=False).table
    assert {r["pair"]: r["bad2"] for r in data["rows"]} == {r["pair"]: r["bad2"] for r in folder.rows}


def test_bad_entries_are_one_line_each(grid, tmp_path, capsys):
    root = _dataset(grid, PATTERNS[0])
    bad = tmp_path / "bad"
    (bad / "disparity").mkdir(parents=True)
    (bad / "disparity" / "narrow_lx.pfm").write_bytes((root / "results/disparity/narrow_lc.pfm").read_bytes())
    (bad / "disparity" / "narrow_center.pfm").write_bytes(b"x")  # a camera in no rectified pair
    (bad / "disparities").mkdir()
    status = main(["evaluate", str(root), "--results", str(bad)])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 3
    assert err[0] == f"error: {bad / 'disparities'}: unknown results folder 'disparities' (did you mean " \
                     "'disparity'?); known: disparity, depth, normals, clouds, meshes"
    assert err[1].startswith(f"error: {bad / 'disparity' / 'narrow_center.pfm'}: camera narrow_center is in no "
                             "rectified pair")
    assert err[2].startswith(f"error: {bad / 'disparity' / 'narrow_lx.pfm'}: 'narrow_lx' is no pair, camera or "
                             "shot of dataset") and "(did you mean 'narrow_lc'?)" in err[2]
    listing = tmp_path / "bad.csv"
    listing.write_text("kind,file,camera\n"
                       "disparity,missing.pfm,narrow_left_rect_narrow_lc\n"
                       f"dispraity,{root / 'results/disparity/narrow_lc.pfm'},narrow_left_rect_narrow_lc\n"
                       f"disparity,{root / 'results/disparity/narrow_lc.pfm'},nope\n"
                       "depth,a.npy\n")
    with pytest.raises(UserError) as exc:
        api.evaluate_batch(root, listing=listing)
    lines = str(exc.value).split("\nerror: ")
    assert lines == [
        f"{listing}: row 2: file: {tmp_path / 'missing.pfm'} not found",
        f"{listing}: row 3: kind: unknown kind 'dispraity' (did you mean 'disparity'?); kinds: depth, disparity, "
        "normals, cloud, mesh",
        f"{listing}: row 4: camera: no camera 'nope'",
        f"{listing}: row 5: expected 3 fields, got 2",
    ]
    listing.write_text("kind,fiel\n")
    with pytest.raises(UserError, match=r"bad.csv: row 1: unknown column 'fiel' \(did you mean 'file'\?\)"):
        api.evaluate_batch(root, listing=listing)
    with pytest.raises(UserError, match="--plot: expected METRIC:COLUMN"):
        api.evaluate_batch(root, plots=["bad1"])
    with pytest.raises(UserError, match=r"--plot: no column 'patern' in the table \(did you mean 'pair'\?\)"):
        api.evaluate_batch(root, plots=["bad1:patern"], out=tmp_path / "x")
    # a map of the wrong size fails when scored: the other rows are kept, the status is 2
    odd = tmp_path / "odd"
    (odd / "disparity").mkdir(parents=True)
    np.save(odd / "disparity" / "narrow_lc.npy", np.zeros((10, 10)))
    (odd / "disparity" / "narrow_ct.pfm").write_bytes((root / "results/disparity/narrow_ct.pfm").read_bytes())
    status = main(["evaluate", str(root), "--results", str(odd), "--out", str(tmp_path / "odd_scores")])
    captured = capsys.readouterr()
    assert status == 2 and "1 results scored" in captured.out
    assert captured.err.strip() == f"error: {odd / 'disparity' / 'narrow_lc.npy'}: expected 200×150 px " \
        "(width×height) for camera narrow_left_rect_narrow_lc, got 10×10"


def test_grid_results_tree_mirrors_the_variant_names(grid, tmp_path):
    """--results RESULTS: RESULTS/<variant name>/ per variant, here one pair each, as depth maps."""
    tree = tmp_path / "runs"
    for p in PATTERNS:
        ds = api.open_dataset(_dataset(grid, p))
        folder = tree / f"pattern={p}" / "depth"
        folder.mkdir(parents=True)
        np.save(folder / "narrow_lc.npy", ds.truth(ds.manifest.pairs["narrow_lc"].cam0, "depth") + 0.002)
    scores = api.evaluate_batch(grid, results=tree, out=tmp_path / "scores")
    rows = {r["pattern"]: r for r in scores.table.rows}
    assert set(rows) == set(PATTERNS) and all(r["kind"] == "depth" for r in rows.values())
    for r in rows.values():
        # a depth map 2 mm too far: its bias is 2 mm, its σ (after the 3σ rule) nothing
        assert r["bias"] == pytest.approx(0.002, abs=1e-6) and r["sigma_depth"] == pytest.approx(0.0, abs=1e-6)
        assert r["camera"] == "narrow_left_rect_narrow_lc" and r["right"] is None and r["baseline_m"] > 0
    (tree / "pattern=blank" / "depth" / "narrow_lc.npy").unlink()
    (tree / "pattern=blank" / "depth").rmdir()
    with pytest.raises(UserError, match=r"runs/pattern=blank: no results in the folder"):
        api.evaluate_batch(grid, results=tree, out=tmp_path / "scores")


def test_grid_index_errors(grid, tmp_path):
    bad = tmp_path / "g"
    bad.mkdir()
    (bad / "variants.json").write_text(json.dumps({"format": "plasterbench-variants", "version": 1,
                                                   "variants": [{"name": "a"}]}))
    with pytest.raises(UserError, match=r"variants.json: variants\[0\].dataset: expected a string, got None"):
        api.evaluate_batch(bad)
    (bad / "variants.json").write_text(json.dumps({"format": "plasterbench-variants", "version": 1, "axes": {},
                                                   "variants": [{"name": "a", "dataset": "a"}]}))
    with pytest.raises(UserError, match=r"g/a/results: results folder not found"):
        api.evaluate_batch(bad)


def test_a_plot_when_every_result_failed_names_the_failure(grid, tmp_path):
    """Nothing scored: the error is why (the first failure), not "no metric ... in the table"."""
    root = _dataset(grid, PATTERNS[0])
    cloud = tmp_path / "few.ply"
    io.write_ply(cloud, {"x y z": np.array([[0.0, 0.0, 0.0], [0.01, 0.0, 0.0], [0.0, 0.01, 0.0]])})
    listing = tmp_path / "list.csv"
    listing.write_text(f"kind,file,pair\ncloud,{cloud},narrow_lc\n")
    with pytest.raises(UserError) as err:
        api.evaluate_batch(root, listing=listing, settings=Settings(register=True), plots=["E_half:bh"],
                           out=tmp_path / "s", report=False)
    text = str(err.value)
    assert "every one of the 1 results failed" in text and "list.csv: row 2" in text and "no metric" not in text
    assert "too few for the 7-parameter registration" in text

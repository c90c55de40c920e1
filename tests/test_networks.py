"""Camera-network geometry against hand-computed values and the seed papers' tables.

[W] = the acquisition-guideline paper (seeds/001), [J] = the texture-photogrammetry accuracy
study (seeds/003). Numpy only; no renderer.
"""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from generator.cameras import networks as nw
from generator.cameras import pair_tables, pairs
from generator.cameras.camera import PinholeCamera
from generator.errors import UserError
from generator.geometry3d import look_at

TOL = 1e-9
ORIGIN = (0.0, 0.0, 0.0)


def cam(cid: str, C, target=ORIGIN, f_px: float = 1000.0, size=(640, 480), R=None) -> PinholeCamera:
    C = np.asarray(C, dtype=float)
    K = np.array([[f_px, 0.0, (size[0] - 1) / 2], [0.0, f_px, (size[1] - 1) / 2], [0.0, 0.0, 1.0]])
    return PinholeCamera(cid, size[0], size[1], K, look_at(C, target) if R is None else R, C)


# --- pair geometry -----------------------------------------------------------------------------


def test_symmetric_pair_intersection_angle():
    # B = 0.2 m at Z = 1 m, both looking at the target: 2·atan(B/2/Z) = 2·atan(0.1) = 11.421186°.
    a, b = cam("a", (-0.1, -1.0, 0.0)), cam("b", (0.1, -1.0, 0.0))
    g = pairs.pair_geometry(a, b, ORIGIN)
    assert g.baseline_m == pytest.approx(0.2, abs=TOL)
    assert g.intersection_angle_deg == pytest.approx(11.421186275, abs=1e-8)
    assert g.intersection_angle_deg == pytest.approx(2 * math.degrees(math.atan(0.1 / 1.0)), abs=TOL)
    assert g.camera_angle_deg == pytest.approx(g.intersection_angle_deg, abs=1e-9)  # convergent on T
    assert g.distance_a_m == g.distance_b_m == pytest.approx(math.sqrt(1.01), abs=TOL)
    assert g.in_view_a and g.in_view_b


def test_parallel_rig_camera_angle_is_zero_intersection_angle_is_not():
    R = look_at(ORIGIN, (0.0, 1.0, 0.0))
    a, b = cam("a", (-0.1, -1.0, 0.0), R=R), cam("b", (0.1, -1.0, 0.0), R=R)
    g = pairs.pair_geometry(a, b, ORIGIN)
    assert g.camera_angle_deg == pytest.approx(0.0, abs=1e-12)
    assert g.intersection_angle_deg == pytest.approx(11.421186275, abs=1e-8)
    assert g.depth_a_m == g.depth_b_m == pytest.approx(1.0, abs=TOL)  # stereo normal case: Z = D


def test_sigma_z_worked_example():
    # [W] eq. (3): p = 3.45 µm, f = 8 mm, Z = 1 m, B = 0.075 m, σ_d = 1/3 px:
    # σ_Z = 3.45e-6 · 1² / (8e-3 · 0.075) / 3 = 0.00575 / 3 = 1.916667 mm.
    expected = 1.9166666666666667e-3
    assert pairs.depth_precision(1.0, 0.075, 8e-3 / 3.45e-6, 1 / 3) == pytest.approx(expected, rel=1e-12)
    (left, right), = nw.distance_sweep(ORIGIN, (0.0, 1.0, 0.0), distances=[1.0])
    g = pairs.pair_geometry(left, right, ORIGIN, pixel_pitch_um=3.45, focal_mm=8.0)
    assert g.sigma_z_m == pytest.approx(expected, rel=1e-12)
    # The rig's K is built from the same f/p, so leaving them out gives the same number.
    assert pairs.pair_geometry(left, right, ORIGIN).sigma_z_m == pytest.approx(expected, rel=1e-12)


def test_gsd():
    # P = p·Z/f = 3.45e-6 · 1 / 8e-3 = 0.43125 mm per pixel ([W] Table 1's P).
    (left, right), = nw.distance_sweep(ORIGIN, (0.0, 1.0, 0.0), distances=[1.0])
    g = pairs.pair_geometry(left, right, ORIGIN, pixel_pitch_um=3.45, focal_mm=8.0)
    assert g.gsd_m == g.gsd_a_m == pytest.approx(4.3125e-4, rel=1e-12)
    # From K: depth / f_px; a convergent camera at 2 m with f = 1000 px gives 2 mm per pixel.
    g = pairs.pair_geometry(cam("a", (-0.1, -2.0, 0.0)), cam("b", (0.1, -2.0, 0.0)), ORIGIN)
    assert g.gsd_a_m == pytest.approx(math.sqrt(4.01) / 1000, rel=1e-12)
    with pytest.raises(UserError):
        pairs.pair_geometry(left, right, ORIGIN, focal_mm=8.0)  # pitch missing


def test_base_to_height_three_definitions():
    # T = 0, n = z; C_a = (−0.1, 0, 1), C_b = (0.3, 0, 1.2); b = (0.4, 0, 0.2), |b| = √0.2.
    C_a, C_b = (-0.1, 0.0, 1.0), (0.3, 0.0, 1.2)
    simple, surface, camera, source = pairs.base_to_height_ratios(C_a, C_b, ORIGIN, (0.0, 0.0, 1.0))
    # simple: |b| / mean(|h_a|, |h_b|) = √0.2 / ((√1.01 + √1.53)/2) = 0.398956
    assert simple == pytest.approx(math.sqrt(0.2) / ((math.sqrt(1.01) + math.sqrt(1.53)) / 2), rel=1e-12)
    assert simple == pytest.approx(0.398956, abs=1e-6)
    # surface: base along the surface (0.4, 0, 0); heights ⟂ that base: 1.0 and 1.2 → 0.4/1.1
    assert surface == pytest.approx(4 / 11, rel=1e-12)
    # camera: heights ⟂ the camera line: both √(1.01 − 0.8²/5) = √0.882 → √0.2/√0.882 = 10/21
    assert camera == pytest.approx(10 / 21, rel=1e-12)
    assert source == "given"


def test_base_to_height_staggered_pair():
    # [J]: staggered pairs "have a good base-to-height ratio but offer poor geometry".
    simple, surface, camera, _ = pairs.base_to_height_ratios((0, 0, 1.0), (0, 0, 2.0), ORIGIN, (0, 0, 1.0))
    assert simple == pytest.approx(1 / 1.5, rel=1e-12)
    assert surface == 0.0  # no base component along the surface
    assert camera == math.inf  # the target lies on the line between the cameras


def test_base_to_height_default_normal_is_the_bisector():
    # Symmetric pair at Z = 1 m, B = 0.2 m: the bisector is −y; surface ratio B/Z, camera ratio B/Z.
    a, b = cam("a", (-0.1, -1.0, 0.0)), cam("b", (0.1, -1.0, 0.0))
    g = pairs.pair_geometry(a, b, ORIGIN)
    assert g.normal_source == "bisector"
    assert g.bh_surface == pytest.approx(0.2, rel=1e-12)
    assert g.bh_camera == pytest.approx(0.2, rel=1e-12)
    assert g.bh_simple == pytest.approx(0.2 / math.sqrt(1.01), rel=1e-12)
    # A tilted surface (normal 45° in the base plane) shortens the surface base by cos 45°.
    tilted = pairs.pair_geometry(a, b, ORIGIN, surface_normal=(1.0, -1.0, 0.0))
    # Explicitly: ĝ = (1, 1, 0)/√2; h_a = (−0.1, −1, 0): h·ĝ = −1.1/√2, |h⟂|² = 1.01 − 0.605 = 0.405;
    # h_b = (0.1, −1, 0): h·ĝ = −0.9/√2, |h⟂|² = 1.01 − 0.405 = 0.605. |b_s| = 0.2/√2.
    expected = (0.2 / math.sqrt(2)) / ((math.sqrt(0.405) + math.sqrt(0.605)) / 2)
    assert tilted.bh_surface == pytest.approx(expected, rel=1e-12)


# --- bins, table, writers ---------------------------------------------------------------------


def test_bins_on_hand_made_pairs():
    rows = [
        {"camera_angle_deg": 5.0, "intersection_angle_deg": 5.0, "bh_simple": 0.05},   # [0–15, 0–0.1]
        {"camera_angle_deg": 15.0, "intersection_angle_deg": 5.0, "bh_simple": 0.1},   # edge → [15–30, 0.1–0.3]
        {"camera_angle_deg": 44.9, "intersection_angle_deg": 50.0, "bh_simple": 0.99},  # [30–45, 0.5–1.0]
        {"camera_angle_deg": 60.0, "intersection_angle_deg": 50.0, "bh_simple": 1.2},  # [>45, >1.0]
        {"camera_angle_deg": 20.0, "intersection_angle_deg": 20.0, "bh_simple": math.inf},  # [15–30, >1.0]
        {"camera_angle_deg": math.nan, "intersection_angle_deg": 1.0, "bh_simple": 0.2},
    ]
    bins = pair_tables.bin_pairs(rows)
    expected = np.zeros((4, 5), int)
    expected[0, 0] = expected[1, 1] = expected[2, 3] = expected[3, 4] = expected[1, 4] = 1
    np.testing.assert_array_equal(bins.counts, expected)
    assert bins.unbinned == 1
    assert bins.angle_labels == ["0-15 deg", "15-30 deg", "30-45 deg", ">45 deg"]
    assert bins.ratio_labels == ["0-0.1", "0.1-0.3", "0.3-0.5", "0.5-1", ">1"]
    by_intersection = pair_tables.bin_pairs(rows, angle="intersection")
    assert by_intersection.counts[3].sum() == 2 and by_intersection.unbinned == 0
    assert "15-30 deg" in bins.to_text()
    with pytest.raises(UserError, match="ratio must be one of"):
        pair_tables.bin_pairs(rows, ratio="nope")


def test_pair_table_and_writers(tmp_path):
    cams = {c.id: c for c in (cam("a", (-0.1, -1.0, 0.0)), cam("b", (0.1, -1.0, 0.0)), cam("c", (0.0, -1.0, 0.0)),
                              cam("d", (0.0, -2.0, 0.0)))}
    rows = pairs.pair_table(cams, ORIGIN)
    assert [(r.camera_a, r.camera_b) for r in rows] == [("a", "b"), ("a", "c"), ("a", "d"), ("b", "c"),
                                                         ("b", "d"), ("c", "d")]
    staggered = rows[-1]  # c and d on one line through the target
    assert staggered.bh_camera == math.inf and staggered.intersection_angle_deg == pytest.approx(0.0, abs=1e-12)
    bins = pair_tables.bin_pairs(rows)
    assert bins.counts.sum() == 6

    pair_tables.write_table_csv(tmp_path / "pairs.csv", rows)
    read = list(csv.DictReader((tmp_path / "pairs.csv").open()))
    assert len(read) == 6 and float(read[0]["intersection_angle_deg"]) == pytest.approx(11.421186275, abs=1e-8)
    assert read[-1]["bh_camera"] == "inf"

    pair_tables.write_table_json(tmp_path / "pairs.json", rows, bins=bins)
    data = json.loads((tmp_path / "pairs.json").read_text())
    assert data["rows"][-1]["bh_camera"] is None  # +inf has no JSON form
    assert data["units"]["sigma_z_m"] == "m" and data["bins"][0]["counts"] == bins.counts.tolist()
    assert not list(tmp_path.glob(".*tmp*"))  # atomic writes leave no temp files


# --- sweeps -------------------------------------------------------------------------------------


@pytest.mark.parametrize("table", [nw.SEED_TABLE1_SPHERE, nw.SEED_TABLE1_PLANE], ids=["sphere", "plane"])
def test_distance_sweep_reproduces_seed_table1(table):
    # [W] Table 1 (the distance sweep; B = 7.5 cm, f = 8 mm, p = 3.45 µm). Its D are rounded to
    # cm, so α agrees to 0.04° and P to 0.007 mm; σ_d is derived by the paper from the measured
    # σ_Z with eq. (3) and comes back to its 2-decimal rounding.
    rigs = nw.distance_sweep(ORIGIN, (0.0, 1.0, 0.0), distances=table["distance_m"])
    assert len(rigs) == 7
    for (left, right), D, alpha, gsd_mm, sz_mm, sd in zip(rigs, *(table[k] for k in (
            "distance_m", "alpha_deg", "gsd_mm", "sigma_z_mm", "sigma_d_px"))):
        assert (left.width, left.height) == (2448, 2048)
        g = pairs.pair_geometry(left, right, ORIGIN, pixel_pitch_um=3.45, focal_mm=8.0, sigma_d_px=1.0)
        assert g.baseline_m == pytest.approx(0.075, abs=TOL) and g.depth_m == pytest.approx(D, abs=TOL)
        assert g.intersection_angle_deg == pytest.approx(alpha, abs=0.05)
        assert g.gsd_m * 1e3 == pytest.approx(gsd_mm, abs=0.007)
        assert sz_mm / (g.sigma_z_m * 1e3) == pytest.approx(sd, abs=0.006)  # σ_d = σ_Z·f·B/(p·Z²)


def test_distance_sweep_converge_and_ids():
    rigs = nw.distance_sweep((0.0, 0.0, 0.5), (1.0, 0.0, 0.0), distances=[0.7, 1.0], converge=True, prefix="d")
    assert [c.id for pair in rigs for c in pair] == ["d0_left", "d0_right", "d1_left", "d1_right"]
    g = pairs.pair_geometry(*rigs[0], (0.0, 0.0, 0.5))
    assert g.camera_angle_deg == pytest.approx(g.intersection_angle_deg, abs=1e-9)
    assert g.intersection_angle_deg == pytest.approx(2 * math.degrees(math.atan(0.0375 / 0.7)), abs=1e-9)
    # left is left: the left camera's centre projects left of the principal point in the right camera
    left, right = rigs[1]
    assert right.world_to_camera(left.C[None])[0, 0] < 0


def test_baseline_sweep_circle_keeps_distance():
    base = cam("base", (0.0, -0.81, 0.0))
    angles = nw.SEED_TABLE2["alpha_deg"]
    partners = nw.baseline_sweep(base, ORIGIN, angles_deg=angles, prefix="s")
    assert [p.id for p in partners] == [f"s{i}" for i in range(9)]
    for p, alpha in zip(partners, angles):
        g = pairs.pair_geometry(base, p, ORIGIN)
        assert g.intersection_angle_deg == pytest.approx(alpha, abs=1e-9)
        assert g.distance_b_m == pytest.approx(0.81, abs=1e-12)
        assert g.baseline_m == pytest.approx(2 * 0.81 * math.sin(math.radians(alpha) / 2), abs=1e-12)
        assert p.world_to_camera(np.zeros((1, 3)))[0, :2] == pytest.approx([0, 0], abs=1e-12)  # looks at T
        assert base.world_to_camera(p.C[None])[0, 0] > 0  # positive: toward the base camera's +x
    by_baseline = nw.baseline_sweep(base, ORIGIN, baselines=[0.1, -0.3])
    baselines = [pairs.pair_geometry(base, p, ORIGIN).baseline_m for p in by_baseline]
    assert baselines == pytest.approx([0.1, 0.3], abs=1e-12)
    assert base.world_to_camera(by_baseline[1].C[None])[0, 0] < 0
    with pytest.raises(UserError, match="diameter"):
        nw.baseline_sweep(base, ORIGIN, baselines=[2.0])


def test_baseline_sweep_line():
    base = cam("base", (0.0, -0.81, 0.0))
    partners = nw.baseline_sweep(base, ORIGIN, baselines=[0.04865, 0.1], path="line")
    np.testing.assert_allclose(partners[0].C, [0.04865, -0.81, 0.0], atol=1e-12)  # along base x = world x
    # An intersection angle along the line: offset s = Z·tan(α) for a target on the base's axis.
    p, = nw.baseline_sweep(base, ORIGIN, angles_deg=[20.0], path="line")
    np.testing.assert_allclose(p.C, [0.81 * math.tan(math.radians(20.0)), -0.81, 0.0], atol=1e-12)
    assert pairs.pair_geometry(base, p, ORIGIN).intersection_angle_deg == pytest.approx(20.0, abs=1e-9)
    up, = nw.baseline_sweep(base, ORIGIN, baselines=[0.1], path="line", axis="vertical")
    np.testing.assert_allclose(up.C, [0.0, -0.81, 0.1], atol=1e-12)  # vertical: image-up = world +z


def test_seed_table2_alpha_is_the_symmetric_relation_at_081m():
    # Documenting the seed: [W] Table 2's α follows 2·atan(B/(2·0.81 m)) within 0.2°.
    for B_mm, alpha in zip(nw.SEED_TABLE2["baseline_mm"], nw.SEED_TABLE2["alpha_deg"]):
        B = B_mm * 1e-3
        g = pairs.pair_geometry(cam("a", (-B / 2, -0.81, 0.0)), cam("b", (B / 2, -0.81, 0.0)), ORIGIN)
        assert g.intersection_angle_deg == pytest.approx(alpha, abs=0.2)


# --- one panorama each step --------------------------------------------------------------------


def test_panorama_distance_formula():
    # [W] Table 3: Z = sqrt(3·f·B·σ_Z/p), all in mm: σ_Z = 0.1, f = 8, B = 20, p = 0.00345
    # → sqrt(48/0.00345) = 117.9536 mm.
    Z = nw.panorama_distance(1e-4, 8.0, 3.45, 0.020)
    assert Z == pytest.approx(math.sqrt(3 * 8 * 20 * 0.1 / 0.00345) * 1e-3, rel=1e-12)
    assert Z == pytest.approx(0.1179536, abs=1e-7)
    # It is eq. (3) solved for Z: putting Z back gives σ_Z.
    assert pairs.depth_precision(Z, 0.020, 8e-3 / 3.45e-6, 1 / 3) == pytest.approx(1e-4, rel=1e-12)
    Z_half_px = nw.panorama_distance(1e-4, 8.0, 3.45, 0.020, sigma_d_px=0.5)
    assert Z_half_px == pytest.approx(Z * math.sqrt(2 / 3), rel=1e-12)


def test_panorama_plan():
    plan = nw.panorama_steps(1e-4, 8.0, 3.45, 0.010, 0.05, rings=3, center=(0.0, 0.0, 0.1), prefix="p")
    Z = math.sqrt(3 * 8 * 10 * 0.1 / 0.00345) * 1e-3  # 83.40 mm
    assert plan.distance_m == pytest.approx(Z, rel=1e-12)
    assert plan.imaged_width_m == pytest.approx(0.05)  # the object (50 mm) is narrower than the footprint
    assert plan.max_step_m == pytest.approx(0.2 * 0.05)
    assert plan.step_m <= plan.max_step_m + 1e-12 and plan.overlap >= 0.8
    assert plan.stations_per_ring == math.ceil(2 * math.pi * Z / 0.010)
    assert plan.images_per_panorama == (1, 1, 1)
    assert len(plan.cameras) == 3 * plan.stations_per_ring
    assert plan.cameras[0].id == "p000" and plan.cameras[-1].id == f"p{len(plan.cameras) - 1:03d}"
    heights = sorted({round(float(c.C[2]), 9) for c in plan.cameras})
    assert heights == pytest.approx([0.075, 0.1, 0.125])
    for c in plan.cameras:
        assert math.hypot(c.C[0], c.C[1]) == pytest.approx(Z, rel=1e-12)  # distance to the object axis
        for corner in ((0.025, 0, 0.075), (-0.025, 0, 0.125), (0, 0.025, 0.125), (0, -0.025, 0.075), (0, 0, 0.1)):
            X = np.array(corner)
            # points on the object's bounding cylinder facing the camera project into the image
            if np.dot(X[:2], c.C[:2]) >= 0:
                u, v = c.project(X[None])[0]
                assert -0.5 <= u <= c.width - 0.5 and -0.5 <= v <= c.height - 0.5
    text = plan.to_text()
    assert "83.40" in text or "0.0834" in text
    assert ">= 3 cameras" in text


def test_panorama_step_reduced_when_too_large():
    plan = nw.panorama_steps(1e-4, 8.0, 3.45, 0.030, 0.05, rings=1)
    assert plan.step_m <= 0.2 * 0.05 + 1e-12
    assert plan.pair_gap_for_sigma_z >= 3  # 3 steps of ≤ 10 mm reach B = 30 mm
    assert any("reduced" in n for n in plan.notes)
    with pytest.raises(UserError, match="inside the object"):
        nw.panorama_steps(1e-5, 8.0, 3.45, 0.001, 0.5)


def test_coverage():
    assert nw.coverage([0, 1, 3, 4, np.nan]) == pytest.approx(0.5)
    assert nw.coverage(np.full((4, 4), 3)) == 1.0
    assert nw.coverage([2, 2], min_views=2) == 1.0
    assert math.isnan(nw.coverage([]))


def test_import_does_not_load_mitsuba():
    code = "import sys, generator.cameras.networks, generator.cameras.pair_tables; print('mitsuba' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


def test_opposite_cameras_have_no_bisector_surface_ratio():
    g = pairs.pair_geometry(cam("a", (0.0, -1.0, 0.0)), cam("b", (0.0, 1.0, 0.0)), ORIGIN)
    assert math.isnan(g.bh_surface) and g.intersection_angle_deg == pytest.approx(180.0)
    assert g.bh_camera == math.inf and g.bh_simple == pytest.approx(2.0)
    assert pair_tables.bin_pairs([g], ratio="surface").unbinned == 1

"""Every figure of generator.evaluate.metrics on hand-made inputs with known answers.

One shared tolerance (colour-science style): the answers below are exact up to float64
round-off of a few operations.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from generator.evaluate import metrics as em

TOL = 1e-12
nan, inf = math.nan, math.inf


def approx(x):
    return pytest.approx(x, abs=TOL, rel=TOL)


# --------------------------------------------------------------------------------------------
# accuracy and completeness (seed 000)


def test_accuracy_completeness_known_values():
    # differences 0, +g, −g/2 and one missing estimate; exact binary fractions
    R = np.array([[1.0, 1.25], [0.875, nan]])
    G = np.ones((2, 2))
    out = em.accuracy_completeness(R, G, np.ones((2, 2), bool), g=0.25, delta=1.0)
    assert out["m"] == 4 and out["n"] == 3
    assert out["coverage"] == approx(0.75)
    assert out["accuracy"] == approx(1.0 - math.sqrt((0 + 1 + 0.25) / 3))
    assert out["completeness"] == approx(3 / 4)  # |e| = δ counts as reconstructed
    assert out["rms"] == approx(math.sqrt((0.25**2 + 0.125**2) / 3))
    assert out["mean"] == approx(0.125 / 3)
    assert out["median"] == approx(0.0)
    tighter = em.accuracy_completeness(R, G, np.ones((2, 2), bool), g=0.25, delta=0.75)
    assert tighter["completeness"] == approx(2 / 4)


def test_accuracy_completeness_mask_and_missing_truth():
    R = np.array([1.0, 2.0, 3.0, 4.0])
    G = np.array([1.0, 2.5, inf, 4.0])  # pixel 2 has no ground truth: not one of the m
    mask = np.array([True, True, True, False])
    out = em.accuracy_completeness(R, G, mask, g=1.0)
    assert out["m"] == 2 and out["n"] == 2
    assert out["accuracy"] == approx(1 - math.sqrt(0.25 / 2))
    assert out["completeness"] == approx(1.0)


def test_accuracy_completeness_truth_against_itself_and_empty():
    G = np.random.default_rng(0).uniform(1, 2, (5, 7))
    out = em.accuracy_completeness(G, G, np.ones_like(G, bool), g=0.01)
    assert out["accuracy"] == 1.0 and out["completeness"] == 1.0 and out["rms"] == 0.0
    empty = em.accuracy_completeness(G, G, np.zeros_like(G, bool), g=0.01)
    assert empty["m"] == 0 and math.isnan(empty["accuracy"]) and math.isnan(empty["completeness"])
    none_given = em.accuracy_completeness(np.full_like(G, nan), G, np.ones_like(G, bool), g=0.01)
    assert none_given["completeness"] == 0.0 and math.isnan(none_given["accuracy"])


def test_accuracy_can_be_negative():
    G = np.ones(4)
    out = em.accuracy_completeness(G + 2.0, G, np.ones(4, bool), g=1.0)
    assert out["accuracy"] == approx(-1.0) and out["completeness"] == 0.0


# --------------------------------------------------------------------------------------------
# disparity (Middlebury, ETH3D)


def test_disparity_metrics_known_values():
    gt = np.array([10.0, 10, 10, 10, 10, nan])
    d = np.array([10.25, 11.0, 12.5, 6.0, nan, 3.0])
    out = em.disparity_metrics(d, gt, np.ones(6, bool))
    assert out["n"] == 5 and out["estimated"] == 4
    assert out["invalid"] == approx(0.2)
    # err = 0.25, 1, 2.5, 4 and one missing estimate, counted as bad
    assert out["bad0.5"] == approx(4 / 5)
    assert out["bad1"] == approx(3 / 5)  # err > t, strictly: 1.0 is not bad-1
    assert out["bad2"] == approx(3 / 5)
    assert out["bad4"] == approx(1 / 5)
    assert out["avgerr"] == approx(7.75 / 4)
    assert out["rms"] == approx(math.sqrt((0.0625 + 1 + 6.25 + 16) / 4))
    # ETH3D A_q = sorted[floor(n q)], n = 4 estimated
    assert out["A50"] == 2.5 and out["A90"] == 4.0 and out["A95"] == 4.0 and out["A99"] == 4.0


def test_disparity_metrics_against_itself_and_masked():
    gt = np.arange(12, dtype=float).reshape(3, 4)
    out = em.disparity_metrics(gt, gt, np.ones((3, 4), bool))
    assert all(out[k] == 0.0 for k in ("bad0.5", "bad1", "bad2", "bad4", "avgerr", "rms", "A50", "A99", "invalid"))
    mask = np.zeros((3, 4), bool)
    mask[0] = True
    d = gt.copy()
    d[1:] += 10  # bad outside the mask only
    assert em.disparity_metrics(d, gt, mask)["bad0.5"] == 0.0


# --------------------------------------------------------------------------------------------
# normals


def _tilted(deg: float) -> np.ndarray:
    a = math.radians(deg)
    return np.array([math.sin(a), 0.0, -math.cos(a)])


def test_normal_metrics_known_angles():
    truth = np.tile([0.0, 0.0, -1.0], (5, 1))
    est = np.stack([_tilted(3), 2.0 * _tilted(7), _tilted(15), _tilted(30), [nan, nan, nan]])
    angle = em.angular_error_deg(est, truth)
    assert angle[:4] == pytest.approx([3, 7, 15, 30], abs=1e-12)
    assert math.isnan(angle[4])
    out = em.normal_metrics(angle, np.ones(5, bool))
    assert out["m"] == 5 and out["n"] == 4
    assert out["mean_deg"] == pytest.approx(13.75, abs=1e-12)
    assert out["median_deg"] == pytest.approx(11.0, abs=1e-12)
    assert out["rms_deg"] == pytest.approx(math.sqrt((9 + 49 + 225 + 900) / 4), abs=1e-12)
    # shares over all m possible pixels (the missing one is not within)
    assert out["within_5deg"] == approx(1 / 5)
    assert out["within_10deg"] == approx(2 / 5)
    assert out["within_20deg"] == approx(3 / 5)


def test_angular_error_is_exact_for_identical_and_opposite():
    n = np.random.default_rng(1).normal(size=(100, 3))
    assert np.all(em.angular_error_deg(n, n) == 0.0)
    assert em.angular_error_deg(n, -n) == pytest.approx(np.full(100, 180.0), abs=1e-12)


# --------------------------------------------------------------------------------------------
# 3D statistics (seed 002)


def test_distance_statistics_known_values():
    e = np.array([-2.0, -1.0, 0.0, 1.0, 5.0, nan])  # NaN (no distance) is ignored
    out = em.distance_statistics(e, threshold=1.5)
    assert out["n"] == 5
    assert out["mean"] == approx(0.6)
    assert out["std"] == approx(math.sqrt(29.2 / 5))
    assert out["median"] == 0.0
    assert out["nmad"] == approx(1.4826)  # median |e − 0| = 1
    assert out["rms"] == approx(math.sqrt(31 / 5))
    assert out["outliers"] == approx(0.4) and out["precision"] == approx(0.6)


def test_nmad_is_robust():
    e = np.r_[np.zeros(10), 1.0, -1.0, 100.0]
    assert em.nmad(e) == 0.0
    assert em.nmad(np.array([1.0, 2.0, 3.0, 4.0, 5.0])) == approx(1.4826 * 1.0)


def test_f_score():
    assert em.f_score(0.6, 0.8) == approx(2 * 0.48 / 1.4)
    assert em.f_score(1.0, 1.0) == 1.0
    assert em.f_score(0.0, 0.0) == 0.0
    assert math.isnan(em.f_score(nan, 0.5))


def test_roughness_statistics():
    out = em.roughness_statistics(np.array([1.0, 3.0, nan]))
    assert out == {"n": 2, "mean": 2.0, "rms": approx(math.sqrt(5.0))}


# --------------------------------------------------------------------------------------------
# n-mean-norms (seed 003)


def test_n_mean_norms_known_values():
    e = np.array([1.0, -4.0, 9.0, -16.0])
    assert em.half_norm(e) == approx(6.25)  # ((1 + 2 + 3 + 4)/4)²
    # Eq. 1 as printed: (1/N^(1/n)) (Σ|e|^n)^(1/n)
    for n in (0.2, 0.5, 1.0, 2.0):
        printed = (1 / len(e) ** (1 / n)) * np.sum(np.abs(e) ** n) ** (1 / n)
        assert em.n_mean_norm(e, n) == pytest.approx(printed, rel=1e-12)
    assert em.n_mean_norm(e, 1.0) == approx(7.5)
    assert em.n_mean_norm(e, 2.0) == approx(math.sqrt(88.5))
    out = em.robust_norms(e, scale_length=100.0)
    assert out["n"] == 4
    assert out["norms"]["median"] == approx(6.5)
    assert out["norms"]["E_1/2"] == approx(6.25)
    assert out["ratio"]["E_1/2"] == approx(16.0)  # accuracy 1:16
    # the norms are ordered: E_1/5 ≤ E_1/2 ≤ E_1 ≤ E_2 (power means)
    v = [out["norms"][k] for k in ("E_1/5", "E_1/2", "E_1", "E_2")]
    assert v == sorted(v)


def test_robust_norms_of_zero_errors_and_nan():
    out = em.robust_norms(np.zeros(5), scale_length=2.0)
    assert all(v == 0.0 for v in out["norms"].values())
    assert out["ratio"]["E_1/2"] is None  # 1:∞, an exact result
    empty = em.robust_norms(np.array([nan, inf]))
    assert empty["n"] == 0 and all(math.isnan(v) for v in empty["norms"].values())

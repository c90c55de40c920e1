"""The evaluator's figures as plain functions of arrays (numpy only), grouped in tables.

Every function takes error arrays or maps and returns plain floats; NaN marks "no value"
(e.g. no pixel to average over). docs/metrics.md gives each formula and its source:

- reference view (seed 000, "Evaluation Criteria"): accuracy a and completeness c;
- Middlebury / ETH3D two-view figures of a disparity map (../shared/FORMATS.md);
- angular errors of a normal map;
- signed-distance statistics, completeness and F-score of a 3D surface (seed 002, §5.2;
  ETH3D / Tanks and Temples);
- the n-mean-norms E_n of the texture-photogrammetry study (seed 003, Eq. 1 and 2).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

NMAD_FACTOR = 1.4826  # makes the MAD a consistent estimator of σ for normal errors (Höhle & Höhle 2009)


def _f(x) -> float:
    return float(x)


# --------------------------------------------------------------------------------------------
# Reference view: accuracy and completeness (seed 000)


def accuracy_completeness(reconstruction: np.ndarray, truth: np.ndarray, possible: np.ndarray, g: float,
                          delta: float = 1.0) -> dict[str, float]:
    """Accuracy and completeness of a 2.5D reconstruction over a mask.

    ``a = 1 − sqrt((1/n) Σ ((R − G)/g)²)`` over the n pixels of the mask where both R and G are
    given; ``c = (1/m) Σ [|R − G|/g ≤ δ]`` over all m pixels of the mask where G is given
    (a missing R counts as not reconstructed). Seed 000, "Evaluation Criteria".

    Parameters
    ----------
    reconstruction, truth : (H, W) float, same unit as g; NaN or ±inf where not given.
    possible : (H, W) bool, the mask (pixels without truth are dropped from it).
    g : float > 0, the tolerance that normalises the differences; delta : float, the completeness bound.

    Returns
    -------
    {"m", "n", "coverage" (n/m), "accuracy", "completeness", "rms", "mean", "median"}; the last
    three in the unit of the inputs (signed R − G); NaN where m or n is 0.
    """
    R = np.asarray(reconstruction, dtype=np.float64)
    G = np.asarray(truth, dtype=np.float64)
    possible = np.asarray(possible, dtype=bool) & np.isfinite(G)
    given = possible & np.isfinite(R)
    m, n = int(possible.sum()), int(given.sum())
    diff = R[given] - G[given]
    e = diff / g
    out = {"m": m, "n": n, "coverage": n / m if m else math.nan}
    out["accuracy"] = _f(1.0 - np.sqrt(np.mean(e**2))) if n else math.nan
    out["completeness"] = _f(np.count_nonzero(np.abs(e) <= delta) / m) if m else math.nan
    out["rms"] = _f(np.sqrt(np.mean(diff**2))) if n else math.nan
    out["mean"] = _f(np.mean(diff)) if n else math.nan
    out["median"] = _f(np.median(diff)) if n else math.nan
    return out


# --------------------------------------------------------------------------------------------
# Disparity: Middlebury SDK (evaldisp) and ETH3D two-view conventions (FORMATS.md)

BAD_THRESHOLDS = (0.5, 1.0, 2.0, 4.0)
QUANTILES = (0.5, 0.9, 0.95, 0.99)


def _quantile_eth3d(sorted_err: np.ndarray, q: float) -> float:
    """ETH3D: A_q = sorted_err[floor(n q)] (clamped to the last element)."""
    n = len(sorted_err)
    if n == 0:
        return math.nan
    return _f(sorted_err[min(int(math.floor(n * q)), n - 1)])


def disparity_metrics(disparity: np.ndarray, truth: np.ndarray, mask: np.ndarray,
                      thresholds=BAD_THRESHOLDS, quantiles=QUANTILES) -> dict[str, float]:
    """Middlebury/ETH3D figures of a disparity map over ``mask``.

    err = |d − gt| over the mask's pixels with finite gt (n_gt of them). ``bad-t`` = share of
    those with err > t, a missing estimate counted as bad (Middlebury evaldisp); ``avgerr``,
    ``rms`` = sqrt(mean(err²)) and ``A50 … A99`` over estimated pixels only (ETH3D);
    ``invalid`` = share of pixels without an estimate. Values in pixels, shares in [0, 1].
    """
    d = np.asarray(disparity, dtype=np.float64)
    gt = np.asarray(truth, dtype=np.float64)
    valid_gt = np.asarray(mask, dtype=bool) & np.isfinite(gt)
    est = valid_gt & np.isfinite(d)
    n_gt, n_est = int(valid_gt.sum()), int(est.sum())
    err = np.abs(d[est] - gt[est])
    out: dict[str, float] = {"n": n_gt, "estimated": n_est,
                             "invalid": (n_gt - n_est) / n_gt if n_gt else math.nan}
    for t in thresholds:
        out[f"bad{t:g}"] = (np.count_nonzero(err > t) + (n_gt - n_est)) / n_gt if n_gt else math.nan
    out["avgerr"] = _f(err.mean()) if n_est else math.nan
    out["rms"] = _f(np.sqrt(np.mean(err**2))) if n_est else math.nan
    s = np.sort(err)
    for q in quantiles:
        out[f"A{round(q * 100)}"] = _quantile_eth3d(s, q)
    return out


# --------------------------------------------------------------------------------------------
# Normal maps

ANGLE_THRESHOLDS_DEG = (5.0, 10.0, 20.0)


def angular_error_deg(normals: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """(H, W) float64 angle between two normal maps, degrees; NaN where either is missing.

    normals, truth : (H, W, 3), any length (normalised here); atan2(|a × b|, a · b) stays
    exact for small angles, where arccos loses half the digits.
    """
    a = np.asarray(normals, dtype=np.float64)
    b = np.asarray(truth, dtype=np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        a = a / np.linalg.norm(a, axis=-1, keepdims=True)
        b = b / np.linalg.norm(b, axis=-1, keepdims=True)
        angle = np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1)))
    return np.where(np.isfinite(angle), angle, np.nan)


def normal_metrics(angle_deg: np.ndarray, possible: np.ndarray, thresholds=ANGLE_THRESHOLDS_DEG) -> dict:
    """Mean, median and RMS angular error over estimated pixels; ``within_t`` = share of all
    possible pixels with an angle < t degrees (a missing estimate counts as not within)."""
    angle = np.asarray(angle_deg, dtype=np.float64)
    possible = np.asarray(possible, dtype=bool)
    est = possible & np.isfinite(angle)
    m, n = int(possible.sum()), int(est.sum())
    e = angle[est]
    out = {"m": m, "n": n, "coverage": n / m if m else math.nan,
           "mean_deg": _f(e.mean()) if n else math.nan,
           "median_deg": _f(np.median(e)) if n else math.nan,
           "rms_deg": _f(np.sqrt(np.mean(e**2))) if n else math.nan}
    for t in thresholds:
        out[f"within_{t:g}deg"] = np.count_nonzero(e < t) / m if m else math.nan
    return out


# --------------------------------------------------------------------------------------------
# 3D: signed-distance statistics (seed 002, §5.2), completeness, F-score


def _mean(e):
    return _f(np.mean(e))


def _std(e):
    return _f(np.std(e))  # population σ (ddof 0), as CloudCompare reports it


def _median(e):
    return _f(np.median(e))


def nmad(e: np.ndarray) -> float:
    """NMAD = 1.4826 · median(|e − median(e)|) (Höhle & Höhle 2009)."""
    e = np.asarray(e, dtype=np.float64)
    return _f(NMAD_FACTOR * np.median(np.abs(e - np.median(e))))


def _rms(e):
    return _f(np.sqrt(np.mean(np.square(e))))


# name → f(signed distances (N,)) → float; the table of seed 002 "Accuracy" columns
DISTANCE_STATS: dict[str, Callable[[np.ndarray], float]] = {
    "mean": _mean,
    "std": _std,
    "median": _median,
    "nmad": nmad,
    "rms": _rms,
}


def distance_statistics(signed: np.ndarray, threshold: float) -> dict[str, float]:
    """Accuracy figures of signed distances data→reference (metres).

    Every entry of DISTANCE_STATS, plus ``outliers`` = share with |d| > threshold and
    ``precision`` = share with |d| ≤ threshold (ETH3D / Tanks and Temples).
    """
    e = np.asarray(signed, dtype=np.float64)
    e = e[np.isfinite(e)]
    out: dict[str, float] = {"n": int(len(e))}
    for name, fn in DISTANCE_STATS.items():
        out[name] = fn(e) if len(e) else math.nan
    inside = np.count_nonzero(np.abs(e) <= threshold)
    out["outliers"] = (len(e) - inside) / len(e) if len(e) else math.nan
    out["precision"] = inside / len(e) if len(e) else math.nan
    return out


def f_score(precision: float, recall: float) -> float:
    """F = 2PR/(P + R); 0 when both are 0, NaN when either is unknown."""
    if not (math.isfinite(precision) and math.isfinite(recall)):
        return math.nan
    if precision + recall == 0:
        return 0.0
    return 2.0 * precision * recall / (precision + recall)


def roughness_statistics(roughness: np.ndarray) -> dict[str, float]:
    """Mean and RMS of per-point roughness (metres), over points with a plane (≥ 3 neighbours)."""
    r = np.asarray(roughness, dtype=np.float64)
    r = r[np.isfinite(r)]
    return {"n": int(len(r)), "mean": _f(r.mean()) if len(r) else math.nan,
            "rms": _rms(r) if len(r) else math.nan}


# --------------------------------------------------------------------------------------------
# n-mean-norms (seed 003, Eq. 1): E_n = (1/N^(1/n)) (Σ |e_i|^n)^(1/n) = (mean |e|^n)^(1/n)


def n_mean_norm(errors: np.ndarray, n: float) -> float:
    """E_n of the errors (Eq. 1 of seed 003); n = 2 is the RMS, n = 1 the mean |e|, n = 1/2 Eq. 2."""
    e = np.abs(np.asarray(errors, dtype=np.float64))
    e = e[np.isfinite(e)]
    if not len(e):
        return math.nan
    # mean first, then the root: the same as N^(-1/n)·(Σ|e|^n)^(1/n) without overflow for large N
    return _f(np.mean(e**n) ** (1.0 / n))


def half_norm(errors: np.ndarray) -> float:
    """E_1/2 = (1/N²)(Σ sqrt|e_i|)² (Eq. 2 of seed 003): the registration objective."""
    return n_mean_norm(errors, 0.5)


# name → f(errors) → float
ROBUST_NORMS: dict[str, Callable[[np.ndarray], float]] = {
    "E_1/5": lambda e: n_mean_norm(e, 0.2),
    "E_1/2": half_norm,
    "E_1": lambda e: n_mean_norm(e, 1.0),
    "E_2": lambda e: n_mean_norm(e, 2.0),
    "median": lambda e: _f(np.median(np.abs(e[np.isfinite(e)]))) if np.isfinite(e).any() else math.nan,
}


def robust_norms(errors: np.ndarray, scale_length: float | None = None) -> dict:
    """Every ROBUST_NORMS entry and, with a scale length L, the accuracy ``1:N`` with N = L / E
    for each of them (``ratio``; None where E = 0, an exact result)."""
    e = np.asarray(errors, dtype=np.float64).ravel()
    e = e[np.isfinite(e)]
    out = {"n": int(len(e)), "norms": {name: fn(e) for name, fn in ROBUST_NORMS.items()}}
    if scale_length is not None:
        out["scale_length"] = float(scale_length)
        out["ratio"] = {name: (scale_length / v if v > 0 else None) if math.isfinite(v) else math.nan
                        for name, v in out["norms"].items()}
    return out

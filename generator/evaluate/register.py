"""The 7-parameter similarity registration of seed 003 (numpy, scipy).

"A simple registration was used by minimizing the 1/2 norm error to the truth surface by
nonlinear programming over parameters for translation, rotation, and a scale factor"; "a
2.5 mm border was removed from the point cloud before registration" (Jennings & Black 2012,
§V). Here:

1. start: Umeyama's closed-form similarity (1991) to the closest surface points;
2. iterate: Gauss-Newton steps on the point-to-surface distances (a point-to-plane ICP),
   weighted by Tukey's biweight with a scale fixed at the start, while its loss decreases;
3. polish: Powell's derivative-free search over the 7 parameters (rotation vector,
   translation, log scale, about the points' centroid) on E_1/2 (Eq. 2) of the point-to-plane
   model of the distances, re-linearised at the closest points after every step: one exact
   distance evaluation per step instead of one per Powell evaluation.

Every stage is kept only where it lowers E_1/2: never worse than no registration.

The search is bounded (:class:`Bounds`): a registration corrects a reconstruction's small
datum error, it does not fit it anew. Unbounded, minimising distances to a surface has a
degenerate optimum — shrink the cloud to a point on the surface (scale → 0, E_1/2 → 0), which
a sparse or far-off cloud reaches (seen: scale 9.5e-17 on a texture-study cloud). A candidate
outside the bounds is refused at every stage; Powell's model is a wall outside them. The
defaults (scale within ±5 %, rotation ≤ 5°, the centroid moved ≤ 5 % of the cloud's RMS
radius) are a few times the registrations the study reports (within 2°, 1 mm, 2 %).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize
from scipy.spatial.transform import Rotation

from generator.evaluate.metrics import half_norm

DistanceFn = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]  # points → (signed d, closest q)


@dataclass(frozen=True, eq=False)
class Similarity:
    """X' = scale · R · X + t.

    scale : float; R : (3, 3) float64 rotation; t : (3,) float64, metres.
    """

    scale: float
    R: np.ndarray
    t: np.ndarray

    @classmethod
    def identity(cls) -> Similarity:
        return cls(1.0, np.eye(3), np.zeros(3))

    def apply(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) → (N, 3) transformed points."""
        return self.scale * np.asarray(points, dtype=np.float64) @ np.ascontiguousarray(self.R.T) + self.t

    def then(self, other: Similarity) -> Similarity:
        """The similarity ``other ∘ self`` (self first)."""
        return Similarity(other.scale * self.scale, other.R @ self.R, other.scale * other.R @ self.t + other.t)

    def to_json(self) -> dict:
        rotvec = Rotation.from_matrix(self.R).as_rotvec()
        angle = float(np.linalg.norm(rotvec))
        return {"scale": float(self.scale), "rotation_matrix": self.R.tolist(),
                "rotation_deg": math.degrees(angle),
                "rotation_axis": (rotvec / angle).tolist() if angle > 0 else [0.0, 0.0, 1.0],
                "translation_m": self.t.tolist()}


def umeyama(source: np.ndarray, target: np.ndarray, weights: np.ndarray | None = None,
            with_scale: bool = True) -> Similarity:
    """Least-squares similarity mapping source onto target (Umeyama 1991), optionally weighted.

    source, target : (N, 3) float64 corresponding points; weights : (N,) ≥ 0.
    Minimises Σ w_i |target_i − (s R source_i + t)|².
    """
    X = np.asarray(source, dtype=np.float64)
    Y = np.asarray(target, dtype=np.float64)
    w = np.ones(len(X)) if weights is None else np.asarray(weights, dtype=np.float64)
    w = w / w.sum()
    mx, my = w @ X, w @ Y
    Xc, Yc = X - mx, Y - my
    cov = (Yc * w[:, None]).T @ Xc  # Σ w (y − my)(x − mx)ᵀ
    U, D, Vt = np.linalg.svd(cov)
    S = np.eye(3)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0:
        S[2, 2] = -1.0
    R = U @ S @ Vt
    var_x = float(w @ np.sum(Xc**2, axis=1))
    scale = float(np.trace(np.diag(D) @ S) / var_x) if with_scale and var_x > 0 else 1.0
    return Similarity(scale, R, my - scale * R @ mx)


# Powell's model outside the bounds: far above any E_1/2 (metres), finite for its line searches.
_OUTSIDE = 1e10


@dataclass(frozen=True)
class Bounds:
    """How far a registration may move the cloud (module docstring)."""

    # |log scale| ≤ log(1 + scale).
    scale: float = 0.05
    # The rotation angle, degrees.
    rotation_deg: float = 5.0
    # How far the cloud's centroid may move, as a fraction of its RMS radius about the centroid.
    shift: float = 0.05

    def admit(self, T: Similarity, centroid: np.ndarray, radius: float) -> bool:
        if not (T.scale > 0 and abs(math.log(T.scale)) <= math.log1p(self.scale)):
            return False
        angle = math.degrees(float(np.linalg.norm(Rotation.from_matrix(T.R).as_rotvec())))
        return angle <= self.rotation_deg and float(np.linalg.norm(T.apply(centroid) - centroid)) <= self.shift * radius

    def to_json(self) -> dict:
        return {"scale": self.scale, "rotation_deg": self.rotation_deg, "shift": self.shift}


def _delta(x: np.ndarray, centre: np.ndarray, length: float) -> Similarity:
    """The similarity of the 7 search parameters: rotation vector (rad), translation / length,
    log scale; rotation and scale act about ``centre``."""
    R = Rotation.from_rotvec(x[:3]).as_matrix()
    s = math.exp(float(x[6]))
    return Similarity(s, R, centre + x[3:6] * length - s * R @ centre)


def _robust_start(P: np.ndarray, distance: DistanceFn, d: np.ndarray, q: np.ndarray, info: dict
                  ) -> tuple[Similarity, float, float, tuple[np.ndarray, np.ndarray]]:
    """Umeyama's similarity to the closest surface points q (of P, at signed distances d), with
    Tukey's biweight: gross outliers (beyond c, fixed from the starting residuals) get no
    weight, the rest nearly all. Returns (the better of it and the identity, its Tukey loss, c,
    its (d, q))."""
    c = _tukey_scale(d)
    current, f_current, dq = Similarity.identity(), _tukey_loss(d, c), (d, q)
    candidate = umeyama(P, q, _tukey_weights(d, c) + 1e-300)
    if not info["admit"](candidate):
        return current, f_current, c, dq
    dq_candidate = distance(candidate.apply(P))
    info["distance_calls"] += 1
    f_candidate = _tukey_loss(dq_candidate[0], c)
    if f_candidate < f_current and info["admit"](candidate):
        current, f_current, dq = candidate, f_candidate, dq_candidate
    return current, f_current, c, dq


def _robust_icp(P: np.ndarray, distance: DistanceFn, current: Similarity, f_current: float, c: float,
                dq: tuple[np.ndarray, np.ndarray], icp_iterations: int, rounds: int, info: dict
                ) -> tuple[Similarity, tuple[np.ndarray, np.ndarray]]:
    """Weighted Gauss-Newton point-to-surface steps (a robust point-to-plane ICP) from ``current``
    (whose signed distances and closest points are ``dq``).

    Least squares with positive weights converges where the 1/2-norm's own reweighting stalls
    (it pins some residuals at zero and stops), and no inlier is left out, as trimming would.
    Each round fixes c from the residuals it starts with; a later round, with the inliers
    closer, has a smaller c and drops outliers that the first one still weighed. One distance
    evaluation per step: the one that judges it also linearises the next.
    Returns the similarity and its (d, q).
    """
    for _ in range(rounds):
        for _it in range(icp_iterations):
            moved = current.apply(P)
            d, q = dq
            step = _gauss_newton_step(moved, d, q, _tukey_weights(d, c))
            info["icp_iterations"] += 1
            if step is None:
                break
            centre, x = step
            candidate = current.then(_delta(x, centre, 1.0))
            if not info["admit"](candidate):
                break
            dq_candidate = distance(candidate.apply(P))
            info["distance_calls"] += 1
            f_candidate = _tukey_loss(dq_candidate[0], c)
            if not f_candidate < f_current:
                break
            gain = f_current - f_candidate
            current, f_current, dq = candidate, f_candidate, dq_candidate
            if gain <= 1e-12 * f_candidate or f_candidate == 0.0:
                break
        c_next = _tukey_scale(dq[0])
        if not c_next < 0.5 * c:
            break
        c = c_next
        f_current = _tukey_loss(dq[0], c)
    return current, dq


def _polish(P: np.ndarray, distance: DistanceFn, best: Similarity, f_best: float, dq: tuple[np.ndarray, np.ndarray],
            info: dict, steps: int = 12) -> tuple[Similarity, float]:
    """Powell's derivative-free search on E_1/2 of the point-to-plane model, re-linearised after
    every step it takes.

    At the current fit each point X_i has its signed distance d_i, closest point q_i and unit
    normal n_i = (X_i − q_i)/d_i; a move of the 7 parameters (about the centroid) takes X_i to
    X_i' and the model residual is d_i + n_i·(X_i' − X_i) — the exact signed distance to first
    order, so a fit that no step of the model improves is a stationary point of the exact E_1/2.
    Powell minimises the model (no distance evaluation: dot products on the points); the exact
    E_1/2 of its result is evaluated once (one distance evaluation per step), and the step is
    kept only where that falls. ``dq`` are (d, q) of ``best``.
    """
    d, q = dq
    for _ in range(steps):
        moved = best.apply(P)
        centre = moved.mean(axis=0)
        length = float(np.sqrt(np.mean(np.sum((moved - centre) ** 2, axis=1)))) or 1.0
        with np.errstate(invalid="ignore", divide="ignore"):
            n = np.where((np.abs(d) > 1e-15)[:, None], (moved - q) / d[:, None], 0.0)

        def model(x, best=best, centre=centre, length=length, moved=moved, n=n, d=d):
            delta = _delta(x, centre, length)
            if not info["admit"](best.then(delta)):
                return _OUTSIDE
            X = delta.apply(moved)
            return half_norm(d + np.einsum("ij,ij->i", n, X - moved))

        result = minimize(model, np.zeros(7), method="Powell",
                          options={"direc": np.eye(7) * 1e-4, "xtol": 1e-9, "ftol": 1e-10, "maxfev": 400})
        info["model_evaluations"] += int(result.nfev)
        candidate = best.then(_delta(result.x, centre, length))
        if not info["admit"](candidate):
            break
        d_c, q_c = distance(candidate.apply(P))
        info["distance_calls"] += 1
        info["polish_steps"] += 1
        f_candidate = half_norm(d_c)
        if not f_candidate < f_best:
            break
        gain = f_best - f_candidate
        best, f_best, d, q = candidate, f_candidate, d_c, q_c
        if gain <= 1e-9 * f_best:
            break
    return best, f_best


def register_similarity(points: np.ndarray, distance: DistanceFn, max_points: int = 2000, seed: int = 0,
                        icp_iterations: int = 30, rounds: int = 4, bounds: Bounds = Bounds()
                        ) -> tuple[Similarity, dict]:
    """The similarity that minimises E_1/2 of the signed distances of ``points`` to a surface.

    points : (N, 3) float64, metres (border already removed); distance : points → (signed
    distance (N,), closest surface point (N, 3)). At most ``max_points`` points (a seeded
    random subset) drive the search: 7 parameters against thousands of points, as in the study.
    Three stages: a robust Umeyama start, a robust ICP, Powell on the point-to-plane model of
    E_1/2, re-linearised at each step.

    Returns the similarity and {"points_used", "objective_before", "objective_after" (metres,
    on the points used), "icp_iterations", "polish_steps", "model_evaluations",
    "distance_calls" (evaluations of ``distance`` on the points used), "bounds"}. The
    similarity stays within ``bounds`` (about the centroid of all ``points``).
    """
    P = np.asarray(points, dtype=np.float64)
    if len(P) > max_points:
        P = P[np.sort(np.random.default_rng(seed).choice(len(P), size=max_points, replace=False))]

    best = Similarity.identity()
    d0, q0 = distance(P)
    f_start = f_best = half_norm(d0)
    centroid = np.asarray(points, dtype=np.float64).mean(axis=0)
    radius = float(np.sqrt(np.mean(np.sum((np.asarray(points, dtype=np.float64) - centroid) ** 2, axis=1))))
    info = {"points_used": int(len(P)), "objective_before": f_start, "icp_iterations": 0, "polish_steps": 0,
            "model_evaluations": 0, "distance_calls": 1,
            "admit": lambda T: bounds.admit(T, centroid, radius)}
    if len(P) < 3 or not math.isfinite(f_start) or f_start == 0.0:
        info["objective_after"] = f_start
        del info["admit"]
        info["bounds"] = bounds.to_json()
        return best, info
    current, f_current, c, dq = _robust_start(P, distance, d0, q0, info)
    current, dq = _robust_icp(P, distance, current, f_current, c, dq, icp_iterations, rounds, info)
    f = half_norm(dq[0])
    best_dq = (d0, q0)
    if f < f_best:
        best, f_best, best_dq = current, f, dq
    best, f_best = _polish(P, distance, best, f_best, best_dq, info)
    info["objective_after"] = f_best
    del info["admit"]
    info["bounds"] = bounds.to_json()
    return best, info


TUKEY = 4.685  # Tukey's biweight constant (95 % efficiency for normal errors)


def _tukey_scale(d: np.ndarray) -> float:
    """c = 4.685 σ, σ = NMAD of the residuals, but at least their 90th percentile of |d| (so
    that a fit exact on half of the points still weighs the others)."""
    a = np.abs(d[np.isfinite(d)])
    sigma = 1.4826 * float(np.median(np.abs(d - np.median(d))))
    return max(TUKEY * sigma, float(np.quantile(a, 0.9)) if len(a) else 0.0, 1e-300)


def _tukey_weights(d: np.ndarray, c: float) -> np.ndarray:
    u = np.clip(np.abs(d) / c, 0.0, 1.0)
    return (1.0 - u**2) ** 2


def _tukey_loss(d: np.ndarray, c: float) -> float:
    u = np.clip(np.abs(d) / c, 0.0, 1.0)
    return float(np.sum(c**2 / 6.0 * (1.0 - (1.0 - u**2) ** 3)))


def _gauss_newton_step(X: np.ndarray, d: np.ndarray, q: np.ndarray, w: np.ndarray):
    """One weighted Gauss-Newton step for the signed distances d of points X (closest points q).

    Linearised about the centroid c: e_i + n_i·(ω × (X_i − c) + τ + σ (X_i − c)), n_i the unit
    normal (X_i − q_i)/d_i; weighted least squares. Returns (c, x) with x = (ω, τ, log(1 + σ)) as
    _delta takes it (length 1), or None when too few points have a usable normal.
    """
    ok = (np.abs(d) > 1e-15) & (w > 0)
    if ok.sum() < 7:
        return None
    Xo, do, wo = X[ok], d[ok], w[ok]
    n = (Xo - q[ok]) / do[:, None]
    c = Xo.mean(axis=0)
    r = Xo - c
    J = np.hstack([np.cross(r, n), n, np.einsum("ij,ij->i", n, r)[:, None]])
    A = J.T @ (J * wo[:, None])
    b = -J.T @ (wo * do)
    try:
        x = np.linalg.lstsq(A, b, rcond=1e-12)[0]
    except np.linalg.LinAlgError:
        return None
    return c, np.r_[x[:3], x[3:6], math.log1p(x[6]) if x[6] > -1 else 0.0]

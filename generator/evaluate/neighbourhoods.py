"""Neighbourhoods of a point cloud (numpy, scipy; no renderer): spacing, roughness, borders.

- :func:`roughness`: distance of each point to the least-squares plane of its neighbours within
  a kernel radius, the point itself excluded (CloudCompare's definition, seed 002 §5.2).
- :func:`boundary_points`, :func:`border_points`: the boundary of a point cloud and the band
  within a width of it (removed before the registration of seed 003).

Points are (N, 3) float64 arrays, world frame, metres, throughout.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree


def median_spacing(points: np.ndarray) -> float:
    """Median distance of a point to its nearest other point (metres); NaN for < 2 points."""
    if len(points) < 2:
        return math.nan
    d, _ = cKDTree(points).query(points, k=2, workers=-1)
    positive = d[:, 1][d[:, 1] > 0]
    return float(np.median(positive)) if len(positive) else math.nan


def _neighbourhoods(points: np.ndarray, radius: float, query: np.ndarray):
    """(owner, neighbour) index pairs of the points within ``radius`` of each query point, the
    query point itself excluded (by index)."""
    tree = cKDTree(points)
    lists = tree.query_ball_point(points[query], r=radius, workers=-1)
    counts = np.fromiter((len(x) for x in lists), dtype=np.int64, count=len(lists))
    owner = np.repeat(np.arange(len(query)), counts)
    neighbour = np.fromiter((j for x in lists for j in x), dtype=np.int64, count=int(counts.sum()))
    keep = neighbour != query[owner]
    return owner[keep], neighbour[keep]


def _local_frames(offsets: np.ndarray, owner: np.ndarray, n_query: int):
    """Per query point: neighbour count, mean offset and the eigenvectors (ascending) of the
    neighbours' covariance, computed on offsets from the query point (no cancellation)."""
    count = np.bincount(owner, minlength=n_query).astype(np.float64)
    safe = np.maximum(count, 1.0)
    mean = np.stack([np.bincount(owner, offsets[:, k], minlength=n_query) for k in range(3)], axis=1) / safe[:, None]
    second = np.empty((n_query, 3, 3))
    for i in range(3):
        for j in range(i, 3):
            s = np.bincount(owner, offsets[:, i] * offsets[:, j], minlength=n_query) / safe
            second[:, i, j] = second[:, j, i] = s
    cov = second - mean[:, :, None] * mean[:, None, :]
    _, vectors = np.linalg.eigh(cov)
    return count, mean, vectors


def roughness(points: np.ndarray, radius: float, query: np.ndarray | None = None) -> np.ndarray:
    """Distance of each (query) point to the least-squares plane of its neighbours within
    ``radius``, the point itself excluded (CloudCompare "Roughness"); NaN with < 3 neighbours.

    points : (N, 3) float64; query : indices of the points to compute (default: all).
    Returns (len(query),) float64, metres.
    """
    points = np.asarray(points, dtype=np.float64)
    query = np.arange(len(points)) if query is None else np.asarray(query, dtype=np.int64)
    owner, neighbour = _neighbourhoods(points, radius, query)
    offsets = points[neighbour] - points[query[owner]]
    count, mean, vectors = _local_frames(offsets, owner, len(query))
    normal = vectors[:, :, 0]  # smallest eigenvalue
    out = np.abs(np.einsum("ij,ij->i", mean, normal))  # the plane passes through the mean
    out[count < 3] = np.nan
    return out


def boundary_points(points: np.ndarray, radius: float) -> np.ndarray:
    """(N,) bool: the points on the boundary of a sampled surface — their neighbours within
    ``radius``, projected onto their best plane, leave an angular gap wider than 90° around
    them (PCL's boundary estimation), or they have fewer than 3 neighbours."""
    points = np.asarray(points, dtype=np.float64)
    n = len(points)
    query = np.arange(n)
    owner, neighbour = _neighbourhoods(points, radius, query)
    offsets = points[neighbour] - points[owner]
    count, _, vectors = _local_frames(offsets, owner, n)
    e1, e2 = vectors[owner, :, 2], vectors[owner, :, 1]
    angle = np.arctan2(np.einsum("ij,ij->i", offsets, e2), np.einsum("ij,ij->i", offsets, e1))
    order = np.lexsort((angle, owner))
    owner_s, angle_s = owner[order], angle[order]
    gap = np.zeros(n)
    if len(owner_s):
        same = owner_s[1:] == owner_s[:-1]
        np.maximum.at(gap, owner_s[1:], np.where(same, np.diff(angle_s), 0.0))
        first, last = np.r_[True, ~same], np.r_[~same, True]
        np.maximum.at(gap, owner_s[last], 2.0 * math.pi - (angle_s[last] - angle_s[first]))
    return (count < 3) | (gap > math.pi / 2)


BOUNDARY_SPACINGS = 3.0


def border_points(points: np.ndarray, width: float, boundary_radius: float | None = None) -> np.ndarray:
    """(N,) bool: the points within ``width`` of the cloud's boundary (seed 003 removes "a
    2.5 mm border" before registering).

    The boundary points are found by :func:`boundary_points` with a radius of 3 × the median
    point spacing (or ``boundary_radius``); the border is every point at most ``width`` from
    one of them.
    """
    points = np.asarray(points, dtype=np.float64)
    n = len(points)
    if width <= 0 or n == 0:
        return np.zeros(n, dtype=bool)
    if boundary_radius is None:
        spacing = median_spacing(points)
        if not math.isfinite(spacing):
            return np.ones(n, dtype=bool)
        boundary_radius = BOUNDARY_SPACINGS * spacing
    edge = boundary_points(points, boundary_radius)
    if not edge.any():
        return edge
    d, _ = cKDTree(points[edge]).query(points, k=1, workers=-1)
    return d <= width * (1 + 1e-12)



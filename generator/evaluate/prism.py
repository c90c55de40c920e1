"""Exact distance to a prism: a closed polygon in the local x-z plane extruded along local y.

The test articles are such prisms (their top z = h(x) extruded across the width, a flat bottom,
four walls: ``generator.scene.shapes.articles._heightfield_block``), and with a print finish
their profile has tens of thousands of columns, so their triangles are slivers a few µm wide
and the article's width long. A triangle search degenerates on them (every point has hundreds
of slivers within a cover radius); the prism's distance is instead the 2-D distance to its
profile combined with the distance to its two end caps, exactly, in float64.

For a point p in the prism's frame, d₂ the signed 2-D distance from (x, z) to the profile
polygon (negative inside) with closest point q₂, and ŷ = |y| − W/2 (W the width):

- |y| ≤ W/2, outside the polygon: d = d₂, closest (q₂x, y, q₂z);
- |y| ≤ W/2, inside: d = −min(|d₂|, −ŷ), closest on the profile wall or on the nearer cap;
- |y| > W/2, inside the polygon's outline: d = ŷ, closest (x, ±W/2, z) on the cap;
- |y| > W/2, outside it: d = √(d₂² + ŷ²), closest (q₂x, ±W/2, q₂z), the cap's rim.

The 2-D search is that of generator.evaluate.surface.TriangleMeshDistance in one dimension
less: a k-d tree over pieces of the segments, each segment split into pieces at most 2h long
so that every point of a segment lies within h of one of its pieces' centres; the segments of
the k nearest centres are refined exactly, and k grows (× 4) until s_k − h exceeds the best
distance found. The sign is that of (p − q)·n with n the segment's outward normal, or at a
vertex the sum of its two segments' normals (the 2-D pseudo-normal).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


class PolygonDistance:
    """Signed distance (negative inside) from 2-D points to a closed simple polygon.

    polygon : (K, 3 ≤ K) float64 vertices in order (either orientation); the last joins the first.
    """

    K0 = 8

    def __init__(self, polygon: np.ndarray):
        a = np.asarray(polygon, dtype=np.float64).reshape(-1, 2)
        area2 = float(np.sum(a[:, 0] * np.roll(a[:, 1], -1) - np.roll(a[:, 0], -1) * a[:, 1]))
        if area2 < 0:  # counter-clockwise, so that (dy, −dx) points out
            a = a[::-1].copy()
        b = np.roll(a, -1, axis=0)
        e = b - a
        length = np.hypot(e[:, 0], e[:, 1])
        keep = length > 0
        self.a, self.e, self.length = a[keep], e[keep], length[keep]
        self.normal = np.stack([self.e[:, 1], -self.e[:, 0]], axis=1) / self.length[:, None]
        n = len(self.a)
        # the normal at each segment's start vertex: its own plus the previous segment's
        self.vertex_normal = self.normal + np.roll(self.normal, 1, axis=0)
        h0 = max(float(np.median(self.length)), float(self.length.max()) / 4096)
        pieces = np.maximum(1, np.ceil(self.length / (2 * h0))).astype(np.int64)
        parent = np.repeat(np.arange(n), pieces)
        first = np.cumsum(pieces) - pieces
        u = (np.arange(len(parent)) - first[parent] + 0.5) / pieces[parent]
        centres = self.a[parent] + u[:, None] * self.e[parent]
        self.cover = float((self.length / (2 * pieces)).max()) * (1 + 1e-9) + 1e-15
        self._parent = parent
        self._tree = cKDTree(centres)
        self.n_pieces = len(centres)

    def query(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(signed distance (N,), closest point (N, 2)) of 2-D ``points``."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        best = np.full(len(p), np.inf)
        seg = np.zeros(len(p), dtype=np.int64)
        tpar = np.zeros(len(p))
        k, seen = min(self.K0, self.n_pieces), 0
        todo = np.arange(len(p))
        while len(todo):
            dist, nn = self._tree.query(p[todo], k=k, workers=-1)
            dist, nn = dist.reshape(len(todo), k), nn.reshape(len(todo), k)
            cand = self._parent[nn[:, seen:]]
            rows = np.repeat(np.arange(len(todo)), cand.shape[1])
            s = cand.ravel()
            pp = p[todo[rows]]
            t = np.clip(((pp - self.a[s]) * self.e[s]).sum(1) / self.length[s] ** 2, 0.0, 1.0)
            q = self.a[s] + t[:, None] * self.e[s]
            d2 = ((pp - q) ** 2).sum(1)
            order = np.lexsort((d2, rows))  # per row, the smallest first
            first = order[np.r_[True, rows[order][1:] != rows[order][:-1]]]
            r, dmin = rows[first], d2[first]
            better = dmin < best[todo[r]]
            best[todo[r[better]]] = dmin[better]
            seg[todo[r[better]]] = s[first[better]]
            tpar[todo[r[better]]] = t[first[better]]
            if k == self.n_pieces:
                break
            going = np.maximum(dist[:, -1] - self.cover, 0.0) ** 2 < best[todo]
            todo = todo[going]
            seen, k = k, min(4 * k, self.n_pieces)
        q = self.a[seg] + tpar[:, None] * self.e[seg]
        n = np.where((tpar <= 0.0)[:, None], self.vertex_normal[seg],
                     np.where((tpar >= 1.0)[:, None], self.vertex_normal[(seg + 1) % len(self.a)], self.normal[seg]))
        side = ((p - q) * n).sum(1)
        d = np.sqrt(best)
        return np.where(side < 0, -d, d), q


def prism_distance(polygon: PolygonDistance, half_width: float, local: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """(signed distance (N,), closest point (N, 3)) of points in the prism's frame (module docstring)."""
    x, y, z = local[:, 0], local[:, 1], local[:, 2]
    d2, q2 = polygon.query(np.stack([x, z], axis=1))
    over = np.abs(y) - half_width  # ŷ
    cap_y = np.where(y < 0, -half_width, half_width)
    d = np.empty(len(local))
    q = np.empty((len(local), 3))
    within, inside = over <= 0, d2 < 0
    # within the slab, outside the outline
    m = within & ~inside
    d[m], q[m] = d2[m], np.stack([q2[m, 0], y[m], q2[m, 1]], axis=1)
    # within the slab, inside: the wall or the nearer cap, whichever is closer
    m = within & inside
    wall = m & (-d2 <= -over)
    cap = m & ~wall
    d[wall], q[wall] = d2[wall], np.stack([q2[wall, 0], y[wall], q2[wall, 1]], axis=1)
    d[cap], q[cap] = over[cap], np.stack([x[cap], cap_y[cap], z[cap]], axis=1)
    # beyond a cap
    m = ~within & inside
    d[m], q[m] = over[m], np.stack([x[m], cap_y[m], z[m]], axis=1)
    m = ~within & ~inside
    d[m], q[m] = np.hypot(d2[m], over[m]), np.stack([q2[m, 0], cap_y[m], q2[m, 1]], axis=1)
    return d, q

"""Exact distances to the scene's surfaces (numpy, scipy; no renderer).

- :class:`ExactSurface`: signed distance of points to the union of a scene's objects, from the
  exact geometry (generator.scene.geometry): closed form for an analytic sphere and a rectangle,
  exact point–triangle distances for meshes (:class:`TriangleMeshDistance`, not a sampled
  cloud). Positive outside (on the side the normal points to), negative inside.
- :func:`nearest_distance`: from reference points to a reconstruction (its points or faces).

Points are (N, 3) float64 arrays, world frame, metres, throughout. The other 3D checks:
generator.evaluate.neighbourhoods (roughness, borders), generator.evaluate.intersections
(self-intersecting faces).
"""

from __future__ import annotations

import math
from functools import cached_property

import numpy as np
from scipy.spatial import cKDTree

from generator.evaluate.prism import PolygonDistance, prism_distance
from generator.scene.geometry import MeshGeometry, PrismGeometry, RectangleGeometry, SphereGeometry

# --------------------------------------------------------------------------------------------
# Closest point on triangles (Ericson, Real-Time Collision Detection, §5.1.5), vectorised

FACE, VERTEX_A, VERTEX_B, VERTEX_C, EDGE_AB, EDGE_BC, EDGE_CA = range(7)


def dot_rows(x, y):
    """Row-wise dot product of (..., 3) arrays."""
    return np.einsum("...i,...i->...", x, y)


def closest_point_on_triangles(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray
                               ) -> tuple[np.ndarray, np.ndarray]:
    """Closest point of triangle (a, b, c) to p, row by row.

    p, a, b, c : (M, 3) float64.

    Returns
    -------
    q : (M, 3) float64, the closest point.
    region : (M,) int8 — FACE, VERTEX_A/B/C or EDGE_AB/BC/CA: where on the triangle q lies.
    """
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = dot_rows(ab, ap), dot_rows(ac, ap)
    bp = p - b
    d3, d4 = dot_rows(ab, bp), dot_rows(ac, bp)
    cp = p - c
    d5, d6 = dot_rows(ab, cp), dot_rows(ac, cp)
    vc = d1 * d4 - d3 * d2
    vb = d5 * d2 - d1 * d6
    va = d3 * d6 - d5 * d4

    q = np.empty_like(p)
    region = np.full(len(p), -1, dtype=np.int8)
    todo = np.ones(len(p), dtype=bool)

    def take(cond, value, code):
        sel = todo & cond
        if sel.any():
            q[sel] = value(sel)
            region[sel] = code
            todo[sel] = False

    with np.errstate(invalid="ignore", divide="ignore"):
        take((d1 <= 0) & (d2 <= 0), lambda s: a[s], VERTEX_A)
        take((d3 >= 0) & (d4 <= d3), lambda s: b[s], VERTEX_B)
        take((d6 >= 0) & (d5 <= d6), lambda s: c[s], VERTEX_C)
        take((vc <= 0) & (d1 >= 0) & (d3 <= 0),
             lambda s: a[s] + (d1[s] / (d1[s] - d3[s]))[:, None] * ab[s], EDGE_AB)
        take((vb <= 0) & (d2 >= 0) & (d6 <= 0),
             lambda s: a[s] + (d2[s] / (d2[s] - d6[s]))[:, None] * ac[s], EDGE_CA)
        take((va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0),
             lambda s: b[s] + ((d4[s] - d3[s]) / ((d4[s] - d3[s]) + (d5[s] - d6[s])))[:, None] * (c[s] - b[s]),
             EDGE_BC)
        if todo.any():
            s = todo
            denom = 1.0 / (va[s] + vb[s] + vc[s])
            q[s] = a[s] + ab[s] * (vb[s] * denom)[:, None] + ac[s] * (vc[s] * denom)[:, None]
            region[s] = FACE
    return q, region


def merge_vertices(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vertices with identical coordinates become one (STL files repeat them per face)."""
    unique, inverse = np.unique(vertices, axis=0, return_inverse=True)
    return unique, inverse.reshape(-1)[faces]


def bounding_spheres(tri: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centres (M, 3) and radii (M,) of spheres around triangles (M, 3, 3): centroid and the
    farthest corner."""
    centre = tri.mean(axis=1)
    radius = np.sqrt(np.max(np.stack([dot_rows(tri[:, k] - centre, tri[:, k] - centre) for k in range(3)]), axis=0))
    return centre, radius


def _local_frames(tri: np.ndarray):
    """Each triangle in a frame of its plane: corner a at the origin, b = (L, 0) on the longest
    edge, c = (cx, H) with H > 0. Returns (a, u, v, L, cx, H), u and v unit vectors of the plane.
    The angles at a and b are below 90° (the largest is opposite the longest edge), so
    0 ≤ cx ≤ L and the triangle lies in [0, L] × [0, H]."""
    edge2 = np.stack([dot_rows(tri[:, (k + 1) % 3] - tri[:, k], tri[:, (k + 1) % 3] - tri[:, k]) for k in range(3)],
                     axis=1)
    k = np.argmax(edge2, axis=1)
    rows = np.arange(len(tri))
    a, b, c = tri[rows, k], tri[rows, (k + 1) % 3], tri[rows, (k + 2) % 3]
    L = np.sqrt(edge2[rows, k])
    u = (b - a) / L[:, None]
    w = c - a
    cx = dot_rows(w, u)
    vv = w - cx[:, None] * u
    H = np.linalg.norm(vv, axis=1)
    return a, u, vv / H[:, None], L, np.clip(cx, 0.0, L), H


def _grid_counts(L: np.ndarray, H: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Cells per triangle along L and H for cells whose half-diagonal is at most h (side ≤ h√2)."""
    side = h * math.sqrt(2.0)
    return np.maximum(np.ceil(L / side), 1).astype(np.int64), np.maximum(np.ceil(H / side), 1).astype(np.int64)


def cover_samples(tri: np.ndarray, budget: int) -> tuple[np.ndarray, np.ndarray, float]:
    """Points that cover the triangles: every point of triangle t lies within ``cover`` of a
    sample labelled t.

    Each triangle's bounding rectangle in its own plane ([0, L] × [0, H], see
    :func:`_local_frames`) is cut into an ni × nj grid of cells whose half-diagonal r is at most
    h; a cell that holds a point x of the triangle has its centre z within r of x, so z lies at
    most r outside each edge's line — the cells kept are those whose centres pass that test,
    a superset of the cells that meet the triangle, and their centres are the samples. h is
    the smallest that gives at most ``budget`` samples by the grid count (bisection on h), so
    a sliver gets one row of cells and a small triangle one cell.

    Returns samples (M, 3), the triangle of each (M,) int64, and the largest cell half-diagonal.
    """
    a, u, v, L, cx, H = _local_frames(tri)
    lo, hi = 1e-9 * float(L.max()), float(np.sqrt(L.max() ** 2 + H.max() ** 2))
    for _ in range(60):  # bisection on h in log scale: count(h) is non-increasing
        h = math.sqrt(lo * hi)
        ni, nj = _grid_counts(L, H, h)
        if int((ni * nj).sum()) > budget:
            lo = h
        else:
            hi = h
        if hi / lo < 1.01:
            break
    ni, nj = _grid_counts(L, H, hi)
    per = ni * nj
    parent = np.repeat(np.arange(len(tri)), per)
    cell = np.arange(len(parent)) - np.repeat(np.cumsum(per) - per, per)
    i, j = cell % ni[parent], cell // ni[parent]
    sx, sy = L[parent] / ni[parent], H[parent] / nj[parent]
    x, y = (i + 0.5) * sx, (j + 0.5) * sy
    r = 0.5 * np.hypot(sx, sy)
    # signed distances to the lines of b→c and c→a, positive inside (the triangle is
    # counter-clockwise in this frame; a→b is y = 0 and every centre has y > 0)
    Lp, cxp, Hp = L[parent], cx[parent], H[parent]
    d_bc = ((cxp - Lp) * y - Hp * (x - Lp)) / np.hypot(cxp - Lp, Hp)
    d_ca = (-cxp * (y - Hp) + Hp * (x - cxp)) / np.hypot(cxp, Hp)
    keep = (d_bc >= -r) & (d_ca >= -r)
    parent, x, y, r = parent[keep], x[keep], y[keep], r[keep]
    samples = a[parent] + x[:, None] * u[parent] + y[:, None] * v[parent]
    return samples, parent, float(r.max())


class TriangleMeshDistance:
    """Exact (signed) distance from points to a triangle mesh.

    The sign is that of (p − q)·N with N the angle-weighted pseudo-normal of the feature
    (face, edge, vertex) that holds the closest point q (Bærentzen & Aanæs 2005): correct
    inside/outside for a closed, consistently wound mesh; for an open one, the side of the
    closest face's normal. Exact duplicate vertices are merged; zero-area faces are skipped.

    The search: a compiled k-d tree (scipy's cKDTree) finds candidate triangles, and the
    distance is then computed exactly in float64 (Ericson's closest point) on every candidate's
    whole triangle. The tree holds samples labelled with their triangle, dense enough that
    every point of a triangle lies within h of one of its own samples (:func:`cover_samples`:
    cells of a grid in the triangle's plane, so a sliver gets one row of them and a small
    triangle one).

    Why the candidates hold the closest triangle (for each query point p): let s_k be the
    distance to the k-th nearest sample, and d the smallest exact distance over the triangles
    of the k nearest samples. Take any triangle T none of whose samples is among those k; its
    closest point x to p lies within h of one of its samples c, which is at least s_k from p,
    so |p − x| ≥ |p − c| − |c − x| ≥ s_k − h. Hence once s_k − h ≥ d no unseen triangle is
    closer than d, and d is the distance to the mesh; until then k grows (× 4). The h used
    carries a margin for the rounding of the cell centres (relative 1e-6 plus 1e-12 of the
    mesh's extent). Near the surface about a dozen samples settle a point; a point at height z
    above a flat part needs the samples within sqrt(2 z h + h²) of its foot, so outliers cost
    more, but only they do.

    h is the smallest cover whose grid has at most ``pieces_per_mesh`` + 2 × (faces) samples:
    about 0.3 mm on the test articles, about a triangle's size on a reconstructed mesh.
    Any h gives the same distances; it only sets how many rounds a point needs.

    vertices : (V, 3) float64; faces : (F, 3) int, counter-clockwise seen from outside;
    merged : the vertices are unique already (merge_vertices has run), so it is skipped.
    """

    PIECES = 150_000  # samples per mesh beyond 2 per face: ~10 MB of tree; see docs/metrics.md
    K0 = 8  # the first k of the search
    CHUNK = 8192  # query points per batch (bounds the memory of the refinement)
    MAX_PAIRS = 1 << 20  # point–candidate pairs per round at most (about 400 MB of temporaries)

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, pieces_per_mesh: int = PIECES,
                 merged: bool = False):
        vertices, faces = np.asarray(vertices, dtype=np.float64), np.asarray(faces, dtype=np.int64)
        if not merged:
            vertices, faces = merge_vertices(vertices, faces)
        tri = vertices[faces]
        cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        area2 = np.linalg.norm(cross, axis=1)
        edge = np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2).max(axis=1)
        keep = area2 > 1e-12 * np.maximum(edge, 1e-300) ** 2
        if not keep.any():
            raise ValueError("the mesh has no face of non-zero area")
        self._vertices = vertices
        self.faces = faces[keep]
        tri = tri[keep]
        self.a, self.b, self.c = (np.ascontiguousarray(tri[:, k]) for k in range(3))
        self.face_normals = cross[keep] / area2[keep, None]
        self.lower, self.upper = vertices.min(axis=0), vertices.max(axis=0)
        samples, parent, cover = cover_samples(tri, pieces_per_mesh + 2 * len(tri))
        extent = float(np.linalg.norm(self.upper - self.lower))
        self.cover = cover * (1 + 1e-6) + 1e-12 * extent
        self._parent = parent.astype(np.int32 if len(tri) < 2**31 else np.int64)
        self._tree = cKDTree(samples, balanced_tree=False, compact_nodes=False)
        self.n_pieces = len(samples)

    def box_distance(self, points: np.ndarray) -> np.ndarray:
        """(N,) distance from each point to the mesh's bounding box: a lower bound, 0 inside."""
        gap = np.maximum(np.maximum(self.lower - points, points - self.upper), 0.0)
        return np.linalg.norm(gap, axis=1)

    @cached_property
    def _feature_normals(self) -> tuple[np.ndarray, np.ndarray]:
        """(vertex normals (V, 3), edge normals (F, 3, 3)): the pseudo-normals of the sign,
        computed on the first signed query."""
        f, vertices, normals = self.faces, self._vertices, self.face_normals
        # vertex: Σ over incident faces of (angle at the vertex) × face normal
        vn = np.zeros((len(vertices), 3))
        for k in range(3):
            p0 = vertices[f[:, k]]
            e1 = vertices[f[:, (k + 1) % 3]] - p0
            e2 = vertices[f[:, (k + 2) % 3]] - p0
            cos = dot_rows(e1, e2) / (np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1))
            angle = np.arccos(np.clip(cos, -1.0, 1.0))
            np.add.at(vn, f[:, k], angle[:, None] * normals)
        # edge: the sum of the (one or two) adjacent face normals; edges ab, bc, ca of each face
        pairs = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
        key = np.sort(pairs, axis=1)
        _, inverse = np.unique(key, axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        en = np.zeros((inverse.max() + 1, 3))
        np.add.at(en, inverse, np.concatenate([normals, normals, normals]))
        n_f = len(f)
        edge = np.stack([en[inverse[:n_f]], en[inverse[n_f : 2 * n_f]], en[inverse[2 * n_f :]]], axis=1)
        return vn, edge

    @property
    def vertex_normals(self) -> np.ndarray:
        return self._feature_normals[0]

    @property
    def edge_normals(self) -> np.ndarray:
        return self._feature_normals[1]

    def _normal_at(self, face: np.ndarray, region: np.ndarray) -> np.ndarray:
        out = self.face_normals[face].copy()
        for code, k in ((VERTEX_A, 0), (VERTEX_B, 1), (VERTEX_C, 2)):
            s = region == code
            out[s] = self.vertex_normals[self.faces[face[s], k]]
        for code, k in ((EDGE_AB, 0), (EDGE_BC, 1), (EDGE_CA, 2)):
            s = region == code
            out[s] = self.edge_normals[face[s], k]
        return out

    def query(self, points: np.ndarray, signed: bool = True, upper: np.ndarray | None = None, chunk: int = CHUNK
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Distance, closest point and face of each point.

        upper : (N,) float, optional — only distances below it are wanted (a closer surface is
        known); points with none get distance +inf, face −1.

        Returns
        -------
        distance : (N,) float64, metres; signed (see the class) or |p − q|.
        closest : (N, 3) float64, the closest surface point.
        face : (N,) int64, index into the kept faces.
        """
        points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        n = len(points)
        best_d2 = np.full(n, np.inf) if upper is None else np.square(np.asarray(upper, dtype=np.float64))
        best_q = np.full((n, 3), np.nan)
        face = np.full(n, -1, dtype=np.int64)
        for start in range(0, n, chunk):
            sl = slice(start, min(n, start + chunk))
            self._query_chunk(points[sl], best_d2[sl], best_q[sl], face[sl])
        found = face >= 0
        dist = np.where(found, np.sqrt(best_d2), np.inf)
        if signed and found.any():
            f, p = face[found], points[found]
            _, region = closest_point_on_triangles(p, self.a[f], self.b[f], self.c[f])
            side = dot_rows(p - best_q[found], self._normal_at(f, region))
            dist[found] = np.where(side < 0, -dist[found], dist[found])
        return dist, best_q, face

    def within(self, points: np.ndarray, radius: float, chunk: int = CHUNK) -> np.ndarray:
        """(N,) bool: the points at most ``radius`` from the mesh, decided exactly: the same
        test as ``query(points)[0] <= radius`` (on the same float64 distances), but a point is
        settled by the first triangle found within the radius, and a point farther than it
        once the search's bound (the class docstring) rules out every unseen triangle."""
        points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        n = len(points)
        if not radius >= 0:  # negative or NaN: no distance is at most it
            return np.zeros(n, dtype=bool)
        # above every squared distance whose root is at most the radius
        best_d2 = np.full(n, max((radius * (1 + 1e-9)) ** 2, np.nextafter(0.0, 1.0)))
        best_q = np.full((n, 3), np.nan)
        face = np.full(n, -1, dtype=np.int64)
        for start in range(0, n, chunk):
            sl = slice(start, min(n, start + chunk))
            self._query_chunk(points[sl], best_d2[sl], best_q[sl], face[sl], stop=radius)
        return (face >= 0) & (np.sqrt(best_d2) <= radius)

    def _query_chunk(self, p, best_d2, best_q, best_face, stop: float | None = None) -> None:
        """The search of the class docstring on one batch; updates the three outputs in place.
        ``stop``: a point is done once a triangle within that distance is found. A round whose
        point–candidate pairs exceed MAX_PAIRS runs in slices of its points, so that memory stays
        bounded when k grows (a mesh of long slivers has a large cover h, and needs large k)."""
        n_pieces = self.n_pieces
        k = min(self.K0, n_pieces)
        seen = 0  # pieces 0 .. seen-1 of each point's list are refined already
        todo = np.arange(len(p))
        while len(todo):
            step = max(1, self.MAX_PAIRS // k)
            todo = np.concatenate([sub[self._round(p, sub, k, seen, best_d2, best_q, best_face, stop)]
                                   for sub in (todo[i:i + step] for i in range(0, len(todo), step))])
            if k == n_pieces:
                break
            seen, k = k, min(4 * k, n_pieces)

    def _round(self, p, todo, k: int, seen: int, best_d2, best_q, best_face, stop: float | None) -> np.ndarray:
        """One round of the search for the points ``todo``: the exact distances to the triangles
        of their k nearest samples (beyond the ``seen`` refined before); (len(todo),) bool, the
        points that need another round."""
        dist, nn = self._tree.query(p[todo], k=k, workers=-1)
        dist, nn = dist.reshape(len(todo), k), nn.reshape(len(todo), k)
        tri = np.sort(self._parent[nn[:, seen:]], axis=1)
        del nn
        fresh = np.ones(tri.shape, dtype=bool)
        fresh[:, 1:] = tri[:, 1:] != tri[:, :-1]  # each triangle once per point and round
        rows, cols = np.nonzero(fresh)
        f = tri[rows, cols].astype(np.int64)
        del tri, fresh, cols
        pp = p[todo[rows]]
        q, _ = closest_point_on_triangles(pp, self.a[f], self.b[f], self.c[f])
        d2 = dot_rows(pp - q, pp - q)
        del pp
        row_min = np.full(len(todo), np.inf)
        np.minimum.at(row_min, rows, d2)
        better = row_min < best_d2[todo]
        if better.any():
            win = np.flatnonzero((d2 == row_min[rows]) & better[rows])
            win = win[np.r_[True, rows[win][1:] != rows[win][:-1]]]  # the first pair of a row
            target = todo[rows[win]]
            best_d2[target] = d2[win]
            best_q[target] = q[win]
            best_face[target] = f[win]
        # no triangle without a piece among the k nearest lies closer than s_k − h
        bound = np.maximum(dist[:, -1] - self.cover, 0.0) ** 2
        going = bound < best_d2[todo]
        if stop is not None:
            going &= ~(np.sqrt(best_d2[todo]) <= stop)
        return going


# --------------------------------------------------------------------------------------------
# The union of a scene's exact surfaces


def _prism(geom: PrismGeometry, profile: PolygonDistance, p: np.ndarray,
           upper: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance and closest point (world) of a prism (generator.evaluate.prism).

    ``upper``: (N,) distances already found elsewhere; a point whose distance to the prism's
    bounding box is not below its bound gets +inf (and a zero closest point) without a search:
    the prism lies in its box, so it cannot be nearer.
    """
    A, t = geom.to_world[:3, :3], geom.to_world[:3, 3]
    scale = float(np.cbrt(abs(np.linalg.det(A))))
    R = A / scale  # a rotation: the articles are scaled uniformly, if at all
    local = ((p - t) @ R) / scale
    if upper is None:
        sel = np.arange(len(p))
    else:
        lo = np.array([profile.a[:, 0].min(), -geom.half_width, profile.a[:, 1].min()])
        hi = np.array([profile.a[:, 0].max(), geom.half_width, profile.a[:, 1].max()])
        box = np.linalg.norm(np.maximum(np.maximum(lo - local, local - hi), 0.0), axis=1) * scale
        sel = np.flatnonzero(box < upper)
    d, q = np.full(len(p), np.inf), np.zeros((len(p), 3))
    if len(sel):
        ds, qs = prism_distance(profile, geom.half_width, local[sel])
        d[sel], q[sel] = ds * scale, (qs * scale) @ np.ascontiguousarray(R.T) + t
    return d, q


def _sphere_distance(geom, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    v = p - geom.center
    r = np.linalg.norm(v, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        direction = np.where(r[:, None] > 0, v / r[:, None], np.array([0.0, 0.0, 1.0]))
    return r - geom.radius, geom.center + geom.radius * direction


def _rectangle_distance(geom, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    M = geom.to_world
    ex, ey, centre = M[:3, 0], M[:3, 1], M[:3, 3]
    n = geom.normal
    rel = p - centre
    s = np.clip(rel @ ex / (ex @ ex), -1.0, 1.0)
    t = np.clip(rel @ ey / (ey @ ey), -1.0, 1.0)
    q = centre + s[:, None] * ex + t[:, None] * ey
    d = np.linalg.norm(p - q, axis=1)
    return np.where(rel @ n < 0, -d, d), q  # the side of the plane (an open surface)


def _sphere_area(geom) -> float:
    return 4.0 * math.pi * geom.radius**2


def _rectangle_area(geom) -> float:
    return 4.0 * float(np.linalg.norm(np.cross(geom.to_world[:3, 0], geom.to_world[:3, 1])))


def _sample_sphere(geom, n: int, rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=(n, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    return geom.center + geom.radius * v


def _sample_rectangle(geom, n: int, rng: np.random.Generator) -> np.ndarray:
    st = rng.uniform(-1.0, 1.0, size=(n, 2))
    M = geom.to_world
    return M[:3, 3] + st[:, :1] * M[:3, 0] + st[:, 1:] * M[:3, 1]


def _mesh_triangles(mesh) -> np.ndarray:
    return np.asarray(mesh.vertices, dtype=np.float64)[np.asarray(mesh.faces)]


def _sample_triangles(tri: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    face = rng.choice(len(tri), size=n, p=area / area.sum())
    r1, r2 = rng.uniform(size=n), rng.uniform(size=n)
    s = np.sqrt(r1)  # uniform over the triangle (Osada et al. 2002)
    t = tri[face]
    return (1 - s)[:, None] * t[:, 0] + (s * (1 - r2))[:, None] * t[:, 1] + (s * r2)[:, None] * t[:, 2]


def _mesh_area(geom) -> float:
    tri = _mesh_triangles(geom.mesh)
    return float(0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum())


class ExactSurface:
    """The union of a scene's objects (``generator.scene.geometry.scene_geometry`` output).

    Each geometry type has a row in ``KINDS``: (distance, area, sampler), so a new kind of
    exact surface is one entry.
    """

    def __init__(self, geometries):
        self.geometries = list(geometries)
        if not self.geometries:
            raise ValueError("no geometry")
        self._mesh = {i: TriangleMeshDistance(g.mesh.vertices, g.mesh.faces)
                      for i, g in enumerate(self.geometries)
                      if isinstance(g, MeshGeometry) and not isinstance(g, PrismGeometry)}
        self._profiles = {i: PolygonDistance(g.profile) for i, g in enumerate(self.geometries)
                          if isinstance(g, PrismGeometry)}

    def _kind(self, geom):
        for cls, row in self.kinds().items():
            if isinstance(geom, cls):
                return row
        raise TypeError(f"no exact distance for {type(geom).__name__}")  # a bug: every kind has a row

    @staticmethod
    def kinds() -> dict:
        return {
            PrismGeometry: (None, _mesh_area, lambda g, n, rng: _sample_triangles(_mesh_triangles(g.mesh), n, rng)),
            SphereGeometry: (_sphere_distance, _sphere_area, _sample_sphere),
            RectangleGeometry: (_rectangle_distance, _rectangle_area, _sample_rectangle),
            MeshGeometry: (None, _mesh_area, lambda g, n, rng: _sample_triangles(_mesh_triangles(g.mesh), n, rng)),
        }

    def signed_distance(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Signed distance to the nearest object.

        Returns
        -------
        distance : (N,) float64, metres (+ outside / on the normal's side, − inside);
        closest : (N, 3) float64, the closest surface point; object : (N,) int64, its index.
        """
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        best = np.full(len(p), np.inf)
        signed = np.zeros(len(p))
        closest = np.zeros((len(p), 3))
        obj = np.zeros(len(p), dtype=np.int64)
        # closed forms first, then prisms, then meshes: the distances found so far let most
        # points skip a prism or a mesh by its bounding box
        order = sorted(range(len(self.geometries)), key=lambda i: (i in self._mesh, i in self._profiles))
        for i in order:
            geom = self.geometries[i]
            if i in self._mesh:
                mesh = self._mesh[i]
                sel = np.flatnonzero(mesh.box_distance(p) < best)
                d = np.full(len(p), np.inf)
                q = np.zeros((len(p), 3))
                if len(sel):
                    d[sel], q[sel], _ = mesh.query(p[sel], upper=best[sel])
            elif i in self._profiles:
                d, q = _prism(geom, self._profiles[i], p, upper=best)
            else:
                d, q = self._kind(geom)[0](geom, p)
            better = np.abs(d) < best
            best[better] = np.abs(d[better])
            signed[better] = d[better]
            closest[better] = q[better]
            obj[better] = i
        return signed, closest, obj

    def area(self) -> float:
        return float(sum(self._kind(g)[1](g) for g in self.geometries))

    def sample(self, n: int, seed: int = 0) -> np.ndarray:
        """(n, 3) points uniformly distributed over the total area (hidden parts included)."""
        rng = np.random.default_rng(seed)
        areas = np.array([self._kind(g)[1](g) for g in self.geometries])
        counts = rng.multinomial(n, areas / areas.sum())
        parts = [self._kind(g)[2](g, int(k), rng) for g, k in zip(self.geometries, counts) if k]
        return np.vstack(parts) if parts else np.zeros((0, 3))


def within_distance(reference: np.ndarray, data_points: np.ndarray, data_faces: np.ndarray | None,
                    radius: float) -> np.ndarray:
    """(N,) bool: the reference points at most ``radius`` from the data, exactly
    ``nearest_distance(reference, data_points, data_faces) <= radius`` (completeness asks
    only this), but for a mesh a point is settled by the first triangle found within the radius
    (:meth:`TriangleMeshDistance.within`); the mesh's vertices must be merged already."""
    reference = np.asarray(reference, dtype=np.float64).reshape(-1, 3)
    if data_faces is not None:
        try:
            return TriangleMeshDistance(data_points, data_faces, merged=True).within(reference, radius)
        except ValueError:  # every face degenerate: fall back to the vertices
            pass
    d, _ = cKDTree(data_points).query(reference, k=1, workers=-1)
    return np.asarray(d, dtype=np.float64) <= radius


def nearest_distance(reference: np.ndarray, data_points: np.ndarray, data_faces: np.ndarray | None = None
                     ) -> np.ndarray:
    """Unsigned distance from each reference point to the data: the nearest data point for a
    cloud, the nearest point of the data's triangles for a mesh. (N,) float64, metres."""
    reference = np.asarray(reference, dtype=np.float64).reshape(-1, 3)
    if data_faces is not None:
        try:
            d, _, _ = TriangleMeshDistance(data_points, data_faces).query(reference, signed=False)
            return d
        except ValueError:  # every face degenerate: fall back to the vertices
            pass
    d, _ = cKDTree(data_points).query(reference, k=1, workers=-1)
    return np.asarray(d, dtype=np.float64)



"""Exact distances to the scene's surfaces, and the 3D checks of a reconstruction (numpy, scipy).

- :class:`ExactSurface`: signed distance of points to the union of a scene's objects, from the
  exact geometry (generator.scene.geometry): closed form for an analytic sphere and a rectangle,
  exact point–triangle distances for meshes (:class:`TriangleMeshDistance`, not a sampled
  cloud). Positive outside (on the side the normal points to), negative inside.
- :func:`roughness`: distance of each point to the least-squares plane of its neighbours within
  a kernel radius, the point itself excluded (CloudCompare's definition, seed 002 §5.2).
- :func:`self_intersecting_faces`: which triangles of a mesh intersect another one of it.
- :func:`boundary_points`, :func:`border_points`: the boundary of a point cloud and the band
  within a width of it (removed before the registration of seed 003).

Points are (N, 3) float64 arrays, world frame, metres, throughout.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

# --------------------------------------------------------------------------------------------
# Closest point on triangles (Ericson, Real-Time Collision Detection, §5.1.5), vectorised

FACE, VERTEX_A, VERTEX_B, VERTEX_C, EDGE_AB, EDGE_BC, EDGE_CA = range(7)


def _dot(x, y):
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
    d1, d2 = _dot(ab, ap), _dot(ac, ap)
    bp = p - b
    d3, d4 = _dot(ab, bp), _dot(ac, bp)
    cp = p - c
    d5, d6 = _dot(ab, cp), _dot(ac, cp)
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


def _merge_vertices(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vertices with identical coordinates become one (STL files repeat them per face)."""
    unique, inverse = np.unique(vertices, axis=0, return_inverse=True)
    return unique, inverse.reshape(-1)[faces]


def _size_classes(radius: np.ndarray) -> list[np.ndarray]:
    """Indices grouped by bounding radius, a factor 2 per group: a k-d tree over the centres of
    one group bounds the distance to every unseen triangle by (k-th centre distance − r_max)."""
    r = np.maximum(radius, 1e-300)
    level = np.floor(np.log2(r / r.max())).astype(np.int64)
    level = np.maximum(level, -40)
    return [np.flatnonzero(level == v) for v in np.unique(level)]


def _bounding(tri: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centres (M, 3) and radii (M,) of spheres around triangles (M, 3, 3): centroid and the
    farthest corner."""
    centre = tri.mean(axis=1)
    radius = np.sqrt(np.max(np.stack([_dot(tri[:, k] - centre, tri[:, k] - centre) for k in range(3)]), axis=0))
    return centre, radius


def _split_long(tri: np.ndarray, target: float, max_rounds: int = 40) -> tuple[np.ndarray, np.ndarray]:
    """Pieces of the triangles, none with a bounding radius above ``target``: each large piece
    is cut in two at the midpoint of its longest edge, so slivers become short slivers.

    Returns pieces (M, 3, 3) and the index of the triangle each piece belongs to (M,).
    """
    pieces, parent = tri, np.arange(len(tri))
    for _ in range(max_rounds):
        _, radius = _bounding(pieces)
        big = radius > target
        if not big.any():
            break
        t = pieces[big]
        edge = np.stack([_dot(t[:, (k + 1) % 3] - t[:, k], t[:, (k + 1) % 3] - t[:, k]) for k in range(3)], axis=1)
        k = np.argmax(edge, axis=1)  # the longest edge runs from corner k to corner k+1
        rows = np.arange(len(t))
        a, b, c = t[rows, k], t[rows, (k + 1) % 3], t[rows, (k + 2) % 3]
        m = 0.5 * (a + b)
        halves = np.concatenate([np.stack([a, m, c], axis=1), np.stack([m, b, c], axis=1)])
        pieces = np.concatenate([pieces[~big], halves])
        parent = np.concatenate([parent[~big], parent[big], parent[big]])
    return pieces, parent


class TriangleMeshDistance:
    """Exact (signed) distance from points to a triangle mesh.

    The sign is that of (p − q)·N with N the angle-weighted pseudo-normal of the feature
    (face, edge, vertex) that holds the closest point q (Bærentzen & Aanæs 2005): correct
    inside/outside for a closed, consistently wound mesh; for an open one, the side of the
    closest face's normal. Exact duplicate vertices are merged; zero-area faces are skipped.

    The search: triangles larger than twice the median are cut into pieces (exact parts of
    them) so that every piece fits a sphere of radius r; a k-d tree over the piece centres
    gives the k nearest, and every piece not yet examined lies at least (k-th centre distance
    − r) away, so k grows until that bound exceeds the best distance found: exact, with about
    a dozen point–triangle tests per point near the surface.

    vertices : (V, 3) float64; faces : (F, 3) int, counter-clockwise seen from outside.
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray):
        vertices, faces = _merge_vertices(np.asarray(vertices, dtype=np.float64), np.asarray(faces, dtype=np.int64))
        tri = vertices[faces]
        cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        area2 = np.linalg.norm(cross, axis=1)
        edge = np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2).max(axis=1)
        keep = area2 > 1e-12 * np.maximum(edge, 1e-300) ** 2
        if not keep.any():
            raise ValueError("the mesh has no face of non-zero area")
        self.faces = faces[keep]
        tri = tri[keep]
        self.a, self.b, self.c = (np.ascontiguousarray(tri[:, k]) for k in range(3))
        normals = cross[keep] / area2[keep, None]
        self.face_normals = normals
        self._pseudo_normals(vertices, normals)
        _, radius = _bounding(tri)
        # pieces about twice a typical triangle, and for slivers (heightfield rows) about twice
        # the square root of a typical area: measured fastest on the shipped articles
        target = 2.0 * min(float(np.median(radius)), float(np.sqrt(np.median(0.5 * area2[keep]))))
        pieces, self._parent = _split_long(tri, target)
        self._pa, self._pb, self._pc = (np.ascontiguousarray(pieces[:, k]) for k in range(3))
        centre, radius = _bounding(pieces)
        self.piece_radius = float(radius.max())
        self._tree = cKDTree(centre)
        self.lower, self.upper = vertices.min(axis=0), vertices.max(axis=0)

    def box_distance(self, points: np.ndarray) -> np.ndarray:
        """(N,) distance from each point to the mesh's bounding box: a lower bound, 0 inside."""
        gap = np.maximum(np.maximum(self.lower - points, points - self.upper), 0.0)
        return np.linalg.norm(gap, axis=1)

    def _pseudo_normals(self, vertices: np.ndarray, normals: np.ndarray) -> None:
        f = self.faces
        # vertex: Σ over incident faces of (angle at the vertex) × face normal
        vn = np.zeros((len(vertices), 3))
        for k in range(3):
            p0 = vertices[f[:, k]]
            e1 = vertices[f[:, (k + 1) % 3]] - p0
            e2 = vertices[f[:, (k + 2) % 3]] - p0
            cos = _dot(e1, e2) / (np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1))
            angle = np.arccos(np.clip(cos, -1.0, 1.0))
            np.add.at(vn, f[:, k], angle[:, None] * normals)
        self.vertex_normals = vn
        # edge: the sum of the (one or two) adjacent face normals; edges ab, bc, ca of each face
        pairs = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
        key = np.sort(pairs, axis=1)
        _, inverse = np.unique(key, axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        en = np.zeros((inverse.max() + 1, 3))
        np.add.at(en, inverse, np.concatenate([normals, normals, normals]))
        n_f = len(f)
        self.edge_normals = np.stack([en[inverse[:n_f]], en[inverse[n_f : 2 * n_f]], en[inverse[2 * n_f :]]], axis=1)

    def _normal_at(self, face: np.ndarray, region: np.ndarray) -> np.ndarray:
        out = self.face_normals[face].copy()
        for code, k in ((VERTEX_A, 0), (VERTEX_B, 1), (VERTEX_C, 2)):
            s = region == code
            out[s] = self.vertex_normals[self.faces[face[s], k]]
        for code, k in ((EDGE_AB, 0), (EDGE_BC, 1), (EDGE_CA, 2)):
            s = region == code
            out[s] = self.edge_normals[face[s], k]
        return out

    def query(self, points: np.ndarray, signed: bool = True, upper: np.ndarray | None = None, chunk: int = 20000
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
        best_piece = np.full(n, -1, dtype=np.int64)
        for start in range(0, n, chunk):
            sl = slice(start, min(n, start + chunk))
            self._query_chunk(points[sl], best_d2[sl], best_q[sl], best_piece[sl])
        found = best_piece >= 0
        face = np.where(found, self._parent[np.maximum(best_piece, 0)], -1)
        dist = np.where(found, np.sqrt(best_d2), np.inf)
        if signed and found.any():
            # the feature of the whole face that holds q (a piece's edge may be inside the face)
            f, p = face[found], points[found]
            _, region = closest_point_on_triangles(p, self.a[f], self.b[f], self.c[f])
            side = _dot(p - best_q[found], self._normal_at(f, region))
            dist[found] = np.where(side < 0, -dist[found], dist[found])
        return dist, best_q, face

    def _query_chunk(self, p, best_d2, best_q, best_piece) -> None:
        n_pieces = len(self._pa)
        k = min(16, n_pieces)
        todo = np.arange(len(p))
        while len(todo):
            dist, nn = self._tree.query(p[todo], k=k, workers=-1)
            dist = dist.reshape(len(todo), k)
            nn = nn.reshape(len(todo), k)  # all k again: ties may reorder the first ones
            width = k
            pp = np.repeat(p[todo], width, axis=0)
            ff = nn.ravel()
            q, _ = closest_point_on_triangles(pp, self._pa[ff], self._pb[ff], self._pc[ff])
            d2 = _dot(pp - q, pp - q).reshape(len(todo), width)
            j = np.argmin(d2, axis=1)
            d2min = d2[np.arange(len(todo)), j]
            better = d2min < best_d2[todo]
            if better.any():
                rows = todo[better]
                flat = np.flatnonzero(better) * width + j[better]
                best_d2[rows] = d2min[better]
                best_q[rows] = q[flat]
                best_piece[rows] = ff[flat]
            if k == n_pieces:
                break
            # every piece not yet examined lies at least (k-th centre distance − r) away
            bound = np.maximum(dist[:, -1] - self.piece_radius, 0.0) ** 2
            todo = todo[bound < best_d2[todo]]
            k = min(k * 2, n_pieces)


# --------------------------------------------------------------------------------------------
# The union of a scene's exact surfaces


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
        from generator.scene.geometry import MeshGeometry

        self.geometries = list(geometries)
        if not self.geometries:
            raise ValueError("no geometry")
        self._mesh = {i: TriangleMeshDistance(g.mesh.vertices, g.mesh.faces)
                      for i, g in enumerate(self.geometries) if isinstance(g, MeshGeometry)}

    def _kind(self, geom):
        for cls, row in self.kinds().items():
            if isinstance(geom, cls):
                return row
        raise TypeError(f"no exact distance for {type(geom).__name__}")  # a bug: every kind has a row

    @staticmethod
    def kinds() -> dict:
        from generator.scene.geometry import MeshGeometry, RectangleGeometry, SphereGeometry

        return {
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
        # closed forms first: their distances let most points skip a mesh by its bounding box
        order = sorted(range(len(self.geometries)), key=lambda i: i in self._mesh)
        for i in order:
            geom = self.geometries[i]
            if i in self._mesh:
                mesh = self._mesh[i]
                sel = np.flatnonzero(mesh.box_distance(p) < best)
                d = np.full(len(p), np.inf)
                q = np.zeros((len(p), 3))
                if len(sel):
                    d[sel], q[sel], _ = mesh.query(p[sel], upper=best[sel])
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


def median_spacing(points: np.ndarray) -> float:
    """Median distance of a point to its nearest other point (metres); NaN for < 2 points."""
    if len(points) < 2:
        return math.nan
    d, _ = cKDTree(points).query(points, k=2, workers=-1)
    positive = d[:, 1][d[:, 1] > 0]
    return float(np.median(positive)) if len(positive) else math.nan


# --------------------------------------------------------------------------------------------
# Neighbourhoods: roughness and border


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


# --------------------------------------------------------------------------------------------
# Self-intersections

_KEEP_2D = np.array([[1, 2], [0, 2], [0, 1]])


def _orient3(a, b, c, d):
    """6 × the signed volume of tetrahedron (a, b, c, d), row by row."""
    return _dot(b - a, np.cross(c - a, d - a))


def _snap(x, eps):
    return np.where(np.abs(x) <= eps, 0.0, np.sign(x))


def _orient2(a, b, c):
    return (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])


def _project(x, axis):
    return x[np.arange(len(x))[:, None], _KEEP_2D[axis]]


def _seg_seg_2d(p1, q1, p2, q2, eps):
    o1, o2 = _snap(_orient2(p1, q1, p2), eps), _snap(_orient2(p1, q1, q2), eps)
    o3, o4 = _snap(_orient2(p2, q2, p1), eps), _snap(_orient2(p2, q2, q1), eps)
    collinear = (o1 == 0) & (o2 == 0) & (o3 == 0) & (o4 == 0)
    general = (o1 * o2 <= 0) & (o3 * o4 <= 0) & ~collinear
    lo = np.maximum(np.minimum(p1, q1), np.minimum(p2, q2))
    hi = np.minimum(np.maximum(p1, q1), np.maximum(p2, q2))
    overlap = np.all(lo <= hi, axis=1)
    return general | (collinear & overlap)


def _point_in_tri_2d(x, a, b, c, eps):
    o = np.stack([_snap(_orient2(a, b, x), eps), _snap(_orient2(b, c, x), eps), _snap(_orient2(c, a, x), eps)])
    return np.all(o >= 0, axis=0) | np.all(o <= 0, axis=0)


def _coplanar_2d(A, B, axis, eps2):
    """Coplanar triangles (P, 3, 3) overlap or touch, tested in the plane that drops ``axis``."""
    a = [_project(A[:, k], axis) for k in range(3)]
    b = [_project(B[:, k], axis) for k in range(3)]
    hit = np.zeros(len(A), dtype=bool)
    for i in range(3):
        for j in range(3):
            hit |= _seg_seg_2d(a[i], a[(i + 1) % 3], b[j], b[(j + 1) % 3], eps2)
        hit |= _point_in_tri_2d(a[i], b[0], b[1], b[2], eps2)
        hit |= _point_in_tri_2d(b[i], a[0], a[1], a[2], eps2)
    return hit


def _seg_tri(p, q, sp, sq, a, b, c, axis, eps3, eps2):
    """Segment pq meets triangle abc (inclusive); sp, sq: snapped sides of p, q to its plane."""
    crossing = (sp * sq <= 0) & ~((sp == 0) & (sq == 0))
    o1, o2, o3 = (_snap(_orient3(p, q, u, v), eps3) for u, v in ((a, b), (b, c), (c, a)))
    through = ((o1 >= 0) & (o2 >= 0) & (o3 >= 0)) | ((o1 <= 0) & (o2 <= 0) & (o3 <= 0))
    hit = crossing & through
    flat = (sp == 0) & (sq == 0)  # the segment lies in the triangle's plane
    if flat.any():
        P, Q = _project(p[flat], axis[flat]), _project(q[flat], axis[flat])
        A2, B2, C2 = (_project(x[flat], axis[flat]) for x in (a, b, c))
        e = eps2[flat]
        inside = (_seg_seg_2d(P, Q, A2, B2, e) | _seg_seg_2d(P, Q, B2, C2, e) | _seg_seg_2d(P, Q, C2, A2, e)
                  | _point_in_tri_2d(P, A2, B2, C2, e))
        hit[flat] = inside
    return hit


def _tri_tri(A, B, eps3, eps2):
    """Triangles A, B (P, 3, 3) without shared vertices intersect or touch."""
    nA = np.cross(A[:, 1] - A[:, 0], A[:, 2] - A[:, 0])
    nB = np.cross(B[:, 1] - B[:, 0], B[:, 2] - B[:, 0])
    axA, axB = np.argmax(np.abs(nA), axis=1), np.argmax(np.abs(nB), axis=1)
    sB = np.stack([_snap(_orient3(A[:, 0], A[:, 1], A[:, 2], B[:, k]), eps3) for k in range(3)], axis=1)
    sA = np.stack([_snap(_orient3(B[:, 0], B[:, 1], B[:, 2], A[:, k]), eps3) for k in range(3)], axis=1)
    separated = np.all(sB > 0, 1) | np.all(sB < 0, 1) | np.all(sA > 0, 1) | np.all(sA < 0, 1)
    coplanar = np.all(sB == 0, 1)
    hit = np.zeros(len(A), dtype=bool)
    cop = coplanar & ~separated
    if cop.any():
        hit[cop] = _coplanar_2d(A[cop], B[cop], axA[cop], eps2[cop])
    gen = ~coplanar & ~separated
    if gen.any():
        a, b = A[gen], B[gen]
        e3, e2 = eps3[gen], eps2[gen]
        h = np.zeros(len(a), dtype=bool)
        for k in range(3):
            k1 = (k + 1) % 3
            h |= _seg_tri(a[:, k], a[:, k1], sA[gen, k], sA[gen, k1], b[:, 0], b[:, 1], b[:, 2], axB[gen], e3, e2)
            h |= _seg_tri(b[:, k], b[:, k1], sB[gen, k], sB[gen, k1], a[:, 0], a[:, 1], a[:, 2], axA[gen], e3, e2)
        hit[gen] = h
    return hit


def _shared_vertex(A, B, eps3, eps2):
    """Triangles A = (v, a1, a2), B = (v, b1, b2) sharing only v meet elsewhere than in v.

    Not coplanar: the planes meet in a line through v, and the triangles overlap on it beyond
    v iff an edge opposite v (a1a2 or b1b2) meets the other triangle. Coplanar: iff their
    corners at v overlap (an edge direction strictly inside the other corner, or equal corners).
    """
    v = A[:, 0]
    nA = np.cross(A[:, 1] - v, A[:, 2] - v)
    nB = np.cross(B[:, 1] - v, B[:, 2] - v)
    axA, axB = np.argmax(np.abs(nA), axis=1), np.argmax(np.abs(nB), axis=1)
    sB = np.stack([_snap(_orient3(A[:, 0], A[:, 1], A[:, 2], B[:, k]), eps3) for k in (1, 2)], axis=1)
    sA = np.stack([_snap(_orient3(B[:, 0], B[:, 1], B[:, 2], A[:, k]), eps3) for k in (1, 2)], axis=1)
    coplanar = np.all(sB == 0, axis=1)
    hit = np.zeros(len(A), dtype=bool)
    g = ~coplanar
    if g.any():
        hit[g] = (_seg_tri(A[g, 1], A[g, 2], sA[g, 0], sA[g, 1], B[g, 0], B[g, 1], B[g, 2], axB[g], eps3[g], eps2[g])
                  | _seg_tri(B[g, 1], B[g, 2], sB[g, 0], sB[g, 1], A[g, 0], A[g, 1], A[g, 2], axA[g], eps3[g],
                             eps2[g]))
    if coplanar.any():
        c = coplanar
        ax = axA[c]
        o = _project(v[c], ax)
        a1, a2 = _project(A[c, 1], ax) - o, _project(A[c, 2], ax) - o
        b1, b2 = _project(B[c, 1], ax) - o, _project(B[c, 2], ax) - o
        e = eps2[c]

        def cross2(x, y):
            return x[:, 0] * y[:, 1] - x[:, 1] * y[:, 0]

        def inside(x, s1, s2):
            turn = np.sign(cross2(s1, s2))
            return (_snap(cross2(s1, x), e) * turn > 0) & (_snap(cross2(x, s2), e) * turn > 0)

        def same_direction(x, y):
            return (_snap(cross2(x, y), e) == 0) & (np.einsum("ij,ij->i", x, y) > 0)

        equal = ((same_direction(a1, b1) & same_direction(a2, b2)) | (same_direction(a1, b2) & same_direction(a2, b1)))
        hit[c] = inside(b1, a1, a2) | inside(b2, a1, a2) | inside(a1, b1, b2) | inside(a2, b1, b2) | equal
    return hit


def _shared_edge(u, w, a, b, eps3):
    """Triangles (u, w, a) and (u, w, b) sharing edge uw overlap iff coplanar and folded onto
    the same side of the edge (not coplanar: they meet in the edge only)."""
    coplanar = _snap(_orient3(u, w, a, b), eps3) == 0
    same_side = _dot(np.cross(w - u, a - u), np.cross(w - u, b - u)) > 0
    return coplanar & same_side


def _candidate_pairs(centre: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """(P, 2) pairs i < j whose bounding spheres overlap or touch."""
    classes = _size_classes(radius)
    trees = [(cKDTree(centre[idx]), idx, float(radius[idx].max())) for idx in classes]
    out = []
    slack = 1.0 + 1e-9
    for ia, (ta, idx_a, ra) in enumerate(trees):
        for tb, idx_b, rb in trees[ia:]:
            if tb is ta:
                pairs = ta.query_pairs((ra + rb) * slack, output_type="ndarray")
                if len(pairs):
                    out.append(np.stack([idx_a[pairs[:, 0]], idx_a[pairs[:, 1]]], axis=1))
            else:
                sdm = ta.sparse_distance_matrix(tb, (ra + rb) * slack, output_type="ndarray")
                if len(sdm):
                    out.append(np.stack([idx_a[sdm["i"]], idx_b[sdm["j"]]], axis=1))
    if not out:
        return np.zeros((0, 2), dtype=np.int64)
    pairs = np.sort(np.concatenate(out), axis=1)
    pairs = pairs[pairs[:, 0] != pairs[:, 1]]
    d = np.linalg.norm(centre[pairs[:, 0]] - centre[pairs[:, 1]], axis=1)
    return pairs[d <= (radius[pairs[:, 0]] + radius[pairs[:, 1]]) * slack]


def self_intersecting_faces(vertices: np.ndarray, faces: np.ndarray, rel_eps: float = 1e-12) -> np.ndarray:
    """(F,) bool: faces that intersect (or touch) another face of the same mesh.

    Broad phase: bounding spheres (k-d trees per size class), then bounding boxes. Narrow
    phase by the number of shared vertices (after merging identical coordinates):
    none — a triangle–triangle test (an edge of one meets the other; coplanar pairs in 2D);
    one — they meet beyond the shared vertex (see _shared_vertex); two — coplanar and folded
    onto each other; three — a duplicate face. Touching counts as intersecting. Zero-area
    faces are never counted. ``rel_eps`` × (longest edge of the pair)³ is the zero of the
    orientation determinants.
    """
    vertices, faces = _merge_vertices(np.asarray(vertices, dtype=np.float64), np.asarray(faces, dtype=np.int64))
    n_faces = len(faces)
    hit = np.zeros(n_faces, dtype=bool)
    if n_faces < 2:
        return hit
    tri = vertices[faces]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    edge = np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2).max(axis=1)
    good = np.linalg.norm(cross, axis=1) > 1e-12 * np.maximum(edge, 1e-300) ** 2
    centre = tri.mean(axis=1)
    radius = np.sqrt(np.max(np.stack([_dot(tri[:, k] - centre, tri[:, k] - centre) for k in range(3)]), axis=0))
    pairs = _candidate_pairs(centre, radius)
    pairs = pairs[good[pairs[:, 0]] & good[pairs[:, 1]]]
    lo, hi = tri.min(axis=1), tri.max(axis=1)
    i, j = pairs[:, 0], pairs[:, 1]
    box = np.all((lo[i] <= hi[j]) & (lo[j] <= hi[i]), axis=1)
    i, j = i[box], j[box]
    if not len(i):
        return hit
    fi, fj = faces[i], faces[j]
    same = fi[:, :, None] == fj[:, None, :]  # (P, 3, 3): vertex k of i equals vertex l of j
    shared = same.sum(axis=(1, 2))
    L = np.maximum(edge[i], edge[j])
    eps3, eps2 = rel_eps * L**3, rel_eps * L**2
    result = np.zeros(len(i), dtype=bool)

    s0 = shared == 0
    if s0.any():
        result[s0] = _tri_tri(tri[i[s0]], tri[j[s0]], eps3[s0], eps2[s0])

    s1 = np.flatnonzero(shared == 1)
    if len(s1):
        k = np.argmax(same[s1].any(axis=2), axis=1)  # the shared corner in i
        m = np.argmax(same[s1].any(axis=1), axis=1)  # ... and in j
        order = np.array([[0, 1, 2], [1, 2, 0], [2, 0, 1]])
        A = tri[i[s1][:, None], order[k]]
        B = tri[j[s1][:, None], order[m]]
        result[s1] = _shared_vertex(A, B, eps3[s1], eps2[s1])

    s2 = np.flatnonzero(shared == 2)
    if len(s2):
        in_i = same[s2].any(axis=2)  # which corners of i are shared
        in_j = same[s2].any(axis=1)
        rows = np.arange(len(s2))
        a = tri[i[s2], np.argmin(in_i, axis=1)]  # the corner of i that is not shared
        b = tri[j[s2], np.argmin(in_j, axis=1)]
        corners = np.argsort(~in_i, axis=1, kind="stable")[:, :2]
        u = tri[i[s2], corners[rows, 0]]
        w = tri[i[s2], corners[rows, 1]]
        result[s2] = _shared_edge(u, w, a, b, eps3[s2])

    result[shared >= 3] = True
    hit[i[result]] = True
    hit[j[result]] = True
    return hit

"""Exact distances to spheres, rectangles and meshes; self-intersections of hand-made meshes;
roughness, borders; Umeyama and the E_1/2 similarity registration."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from generator.evaluate.intersections import self_intersecting_faces
from generator.evaluate.metrics import half_norm
from generator.evaluate.neighbourhoods import border_points, boundary_points, roughness
from generator.evaluate.register import Similarity, register_similarity, umeyama
from generator.evaluate.surface import ExactSurface, TriangleMeshDistance, closest_point_on_triangles, nearest_distance
from generator.scene import shapes
from generator.scene.geometry import MeshGeometry, RectangleGeometry, SphereGeometry

TOL = 1e-14


def _rectangle(centre, half_x, half_y) -> RectangleGeometry:
    M = np.eye(4)
    M[0, 0], M[1, 1] = half_x, half_y
    M[:3, 3] = centre
    return RectangleGeometry(M)


# --------------------------------------------------------------------------------------------
# exact distances


def test_sphere_distances_are_exact():
    s = ExactSurface([SphereGeometry(np.array([0.0, 0.0, 0.1]), 0.1)])
    p = np.array([[0, 0, 0.5], [0, 0, 0.1], [0.3, 0.4, 0.1], [0, 0.05, 0.1]])
    d, q, obj = s.signed_distance(p)
    assert d == pytest.approx([0.3, -0.1, 0.4, -0.05], abs=TOL)
    assert q[0] == pytest.approx([0, 0, 0.2], abs=TOL) and np.all(obj == 0)


def test_rectangle_distances_are_exact():
    s = ExactSurface([_rectangle([1.0, 2.0, 3.0], 0.5, 0.25)])
    p = np.array([[1, 2, 3.25], [1, 2, 2.875], [2, 2, 3], [2, 2.5, 3.375], [0.25, 1.5, 2.0]])
    d, q, _ = s.signed_distance(p)
    # above, below, beside in the plane, beyond a corner above, beyond a corner below
    expected = [0.25, -0.125, 0.5, math.sqrt(0.5**2 + 0.25**2 + 0.375**2), -math.sqrt(0.25**2 + 0.25**2 + 1.0)]
    assert d == pytest.approx(expected, abs=TOL)
    assert q[3] == pytest.approx([1.5, 2.25, 3.0], abs=TOL)


def test_box_distances_are_exact_with_signs_at_faces_edges_corners():
    box = shapes.box_mesh([0.25, 0.5, 0.75])  # half sizes 0.125, 0.25, 0.375
    s = ExactSurface([MeshGeometry(box)])
    p = np.array([
        [0.375, 0.0, 0.0],      # outside a face
        [0.0625, 0.0, 0.0],     # inside, nearest face x = 0.125
        [0.25, 0.375, 0.0],     # outside an edge
        [0.25, 0.375, 0.5],     # outside a corner
        [0.0625, 0.1875, 0.3125],  # inside, three faces equally near (a tie)
        [0.125, 0.25, 0.375],   # on a corner
    ])
    d, q, _ = s.signed_distance(p)
    expected = [0.25, -0.0625, math.hypot(0.125, 0.125), math.sqrt(3) * 0.125, -0.0625, 0.0]
    assert d == pytest.approx(expected, abs=TOL)


def _winding_number(tri: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Generalised winding number (Jacobson et al. 2013): ~1 inside a closed mesh, ~0 outside."""
    a, b, c = (tri[None, :, k] - p[:, None] for k in range(3))
    la, lb, lc = (np.linalg.norm(x, axis=2) for x in (a, b, c))
    det = np.einsum("ijk,ijk->ij", a, np.cross(b, c))
    den = (la * lb * lc + np.einsum("ijk,ijk->ij", a, b) * lc + np.einsum("ijk,ijk->ij", b, c) * la
           + np.einsum("ijk,ijk->ij", c, a) * lb)
    return (2 * np.arctan2(det, den)).sum(axis=1) / (4 * np.pi)


@pytest.mark.parametrize("mesh", [
    shapes.torus_mesh(0.05, 0.018, major_sections=24, minor_sections=12),
    shapes.angular_planes_mesh(),
    shapes.cone_mesh(0.04, 0.1, sections=16),
], ids=["torus", "angular_planes", "cone"])
def test_mesh_distance_matches_brute_force(mesh):
    rng = np.random.default_rng(4)
    lo, hi = mesh.bounds
    p = rng.uniform(lo - 0.03, hi + 0.03, size=(400, 3))
    d, q, face = TriangleMeshDistance(mesh.vertices, mesh.faces).query(p)
    tri = mesh.triangles
    best = np.full(len(p), np.inf)
    for k in range(len(tri)):  # every triangle, trimesh's own closest-point routine
        qq = trimesh.triangles.closest_point(np.repeat(tri[k : k + 1], len(p), axis=0), p)
        best = np.minimum(best, np.linalg.norm(p - qq, axis=1))
    assert np.abs(np.abs(d) - best).max() < 1e-15
    assert np.array_equal(d < 0, _winding_number(tri, p) > 0.5)
    assert np.abs(np.linalg.norm(p - q, axis=1) - np.abs(d)).max() < 1e-15


def test_union_takes_the_nearest_object_and_skips_far_meshes():
    box = shapes.box_mesh([0.1, 0.1, 0.1])
    box.vertices[:] += [1.0, 0.0, 0.05]
    s = ExactSurface([_rectangle([0, 0, 0], 2.0, 2.0), SphereGeometry(np.array([0.0, 0.0, 0.1]), 0.1),
                      MeshGeometry(box)])
    d, _, obj = s.signed_distance(np.array([[0, 0, 0.3], [1.0, 0.0, 0.25], [-1.0, 0.0, 0.02]]))
    assert d == pytest.approx([0.1, 0.15, 0.02], abs=TOL)
    assert obj.tolist() == [1, 2, 0]
    samples = s.sample(2000, seed=0)
    assert np.abs(s.signed_distance(samples)[0]).max() < 1e-15
    assert s.area() == pytest.approx(16 + 4 * math.pi * 0.01 + 0.06, rel=1e-12)


def test_closest_point_regions():
    a, b, c = np.array([[0.0, 0, 0]]), np.array([[1.0, 0, 0]]), np.array([[0.0, 1, 0]])
    cases = {(-1, -1, 1): (0, 0, 0), (2, -1, 0): (1, 0, 0), (0.5, -1, 0): (0.5, 0, 0),
             (0.25, 0.25, 2): (0.25, 0.25, 0), (1, 1, 0): (0.5, 0.5, 0), (-1, 0.5, 0): (0, 0.5, 0)}
    for p, expected in cases.items():
        q, _ = closest_point_on_triangles(np.array([p], float), a, b, c)
        assert q[0] == pytest.approx(expected, abs=TOL)


def test_nearest_distance_cloud_and_mesh():
    ref = np.array([[0.0, 0, 1], [0.5, 0.5, 0]])
    cloud = np.array([[0.0, 0, 0], [1.0, 0, 0], [0.0, 1, 0]])
    assert nearest_distance(ref, cloud) == pytest.approx([1.0, math.sqrt(0.5)], abs=TOL)
    assert nearest_distance(ref, cloud, np.array([[0, 1, 2]])) == pytest.approx([1.0, 0.0], abs=TOL)


# --------------------------------------------------------------------------------------------
# self-intersections


def _count(vertices, faces) -> int:
    return int(self_intersecting_faces(np.asarray(vertices, float), np.asarray(faces)).sum())


def test_closed_meshes_do_not_self_intersect():
    for mesh in (shapes.box_mesh([1, 2, 3]), shapes.torus_mesh(0.05, 0.018, major_sections=32, minor_sections=16),
                 shapes.gentle_sine_mesh(samples=64), trimesh.creation.icosphere(subdivisions=3)):
        assert _count(mesh.vertices, mesh.faces) == 0
    # an STL-like box: every face with its own three vertices (merged by position)
    box = shapes.box_mesh([1, 1, 1])
    tri = box.vertices[box.faces].reshape(-1, 3)
    assert _count(tri, np.arange(len(tri)).reshape(-1, 3)) == 0


def test_crossing_triangles():
    v = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.25, 0.25, -1], [0.25, 0.25, 1], [2, 2, 0.5]]
    assert _count(v, [[0, 1, 2], [3, 4, 5]]) == 2
    far = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [5, 5, -1], [5, 5, 1], [6, 6, 0.5]]
    assert _count(far, [[0, 1, 2], [3, 4, 5]]) == 0


def test_a_triangle_piercing_one_face_of_a_tetrahedron():
    v = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1],                 # tetrahedron
         [0.15, 0.2, -0.1], [0.25, 0.2, -0.1], [0.2, 0.2, 0.05]]     # a small upright triangle
    tetra = [[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]]
    assert _count(v, tetra) == 0
    assert _count(v, tetra + [[4, 5, 6]]) == 2  # it crosses the bottom face only: 2 of 5


def test_faces_sharing_a_vertex():
    # B shares vertex 0 with A and its opposite edge passes through A's interior
    v = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.3, 0.3, 1], [0.3, 0.3, -1]]
    assert _count(v, [[0, 1, 2], [0, 3, 4]]) == 2
    # a fan (pyramid without its base): neighbours only touch in the shared vertex and edges
    apex = [[0, 0, 1], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]]
    assert _count(apex, [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1]]) == 0
    # coplanar, sharing a vertex: overlapping corners vs. corners side by side
    flat = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [-1, 1, 0]]
    assert _count(flat, [[0, 1, 2], [0, 1, 3]]) == 2   # shares an edge too: coplanar fold
    assert _count(flat, [[0, 1, 3], [0, 3, 2]]) == 0   # side by side (share the edge 0-3)
    v2 = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 0.5, 0], [0.5, 1, 0], [-1, 1, 0], [-1, 0.1, 0]]
    assert _count(v2, [[0, 1, 2], [0, 3, 4]]) == 2     # B's corner lies inside A's corner
    assert _count(v2, [[0, 1, 2], [0, 5, 6]]) == 0     # B's corner is beside A's


def test_faces_sharing_an_edge():
    v = [[0, 0, 0], [1, 0, 0], [0.5, 1, 0], [0.5, 0.5, 0], [0.5, -1, 0], [0.5, 0.5, 1]]
    assert _count(v, [[0, 1, 2], [0, 1, 3]]) == 2  # coplanar, folded onto the same side
    assert _count(v, [[0, 1, 2], [1, 0, 4]]) == 0  # coplanar, opposite sides: a flat strip
    assert _count(v, [[0, 1, 2], [0, 1, 5]]) == 0  # a hinge: they meet in the edge only


def test_coplanar_overlap_duplicates_and_two_boxes():
    v = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.2, 0.2, 0], [1.2, 0.2, 0], [0.2, 1.2, 0]]
    assert _count(v, [[0, 1, 2], [3, 4, 5]]) == 2
    assert _count(v, [[0, 1, 2], [0, 1, 2], [3, 4, 5]]) == 3  # a duplicate face counts too
    # two unit cubes overlapping by half in x, as one mesh: every face of each cube but its
    # outer end cap (x = −0.5 of the first, x = 1 of the second) meets the other cube — the
    # inner caps touch its sides, the four sides overlap its coplanar sides: 20 of 24
    a = trimesh.creation.box(extents=(1, 1, 1))
    b = trimesh.creation.box(extents=(1, 1, 1))
    b.apply_translation([0.5, 0.0, 0.0])
    union = trimesh.util.concatenate([a, b])
    hit = self_intersecting_faces(union.vertices, union.faces)
    outer_caps = np.isclose(union.triangles_center[:, 0], -0.5) | np.isclose(union.triangles_center[:, 0], 1.0)
    assert hit.sum() == 20 and np.array_equal(hit, ~outer_caps)


# --------------------------------------------------------------------------------------------
# roughness and border


def _grid(n: int, spacing: float) -> np.ndarray:
    x, y = np.meshgrid(np.arange(n) * spacing, np.arange(n) * spacing)
    return np.column_stack([x.ravel(), y.ravel(), np.zeros(n * n)])


def test_roughness_known_values():
    p = _grid(11, 0.01)
    centre = 5 * 11 + 5
    p[centre, 2] = 0.003
    p = np.vstack([p, [[1.0, 1.0, 1.0]]])  # an isolated point
    r = roughness(p, radius=0.015)
    assert r[centre] == pytest.approx(0.003, abs=1e-15)  # its neighbours all lie in z = 0
    assert r[0] == pytest.approx(0.0, abs=1e-15)        # a corner far from the bump
    assert math.isnan(r[-1])                             # no neighbours, no plane
    tilted = Rotation.from_rotvec([0.3, -0.2, 0.1]).apply(p[:-1]) + [1, 2, 3]
    assert roughness(tilted, radius=0.015)[centre] == pytest.approx(0.003, abs=1e-12)


def test_border_points_of_a_square():
    p = _grid(41, 0.001)  # a 40 mm square, 1 mm spacing
    edge = np.min(np.stack([p[:, 0], p[:, 1], 0.04 - p[:, 0], 0.04 - p[:, 1]]), axis=0)
    assert np.array_equal(boundary_points(p, 0.003), edge < 1e-12)
    border = border_points(p, width=0.004)
    assert np.array_equal(border, edge <= 0.004 + 1e-12)
    tilted = Rotation.from_rotvec([0.3, -0.2, 0.1]).apply(p) + [1, 2, 3]
    assert np.array_equal(border_points(tilted, width=0.004), border)
    assert border_points(np.array([[0.0, 0, 0], [1.0, 0, 0]]), 0.01).all()  # isolated points
    assert not border_points(p, 0.0).any()


# --------------------------------------------------------------------------------------------
# registration


def test_umeyama_recovers_a_similarity():
    rng = np.random.default_rng(5)
    X = rng.normal(size=(50, 3))
    T = Similarity(1.7, Rotation.from_rotvec([0.4, -0.3, 0.9]).as_matrix(), np.array([1.0, -2.0, 0.5]))
    fit = umeyama(X, T.apply(X))
    assert fit.scale == pytest.approx(1.7, rel=1e-12)
    assert np.allclose(fit.R, T.R, atol=1e-12) and np.allclose(fit.t, T.t, atol=1e-12)
    composed = T.then(fit)
    assert np.allclose(composed.apply(X), fit.apply(T.apply(X)), atol=1e-12)


def _scene_surface() -> ExactSurface:
    box = shapes.box_mesh([0.1, 0.08, 0.06])
    box.vertices[:] += [-0.12, 0.05, 0.03]
    return ExactSurface([SphereGeometry(np.array([0.05, 0.0, 0.05]), 0.05), _rectangle([0, 0, 0], 0.3, 0.3),
                         MeshGeometry(box)])


def test_registration_recovers_a_known_similarity():
    surface = _scene_surface()
    P = surface.sample(2000, seed=1)
    true = Similarity(1.02, Rotation.from_rotvec([0.01, -0.02, 0.015]).as_matrix(), np.array([1e-3, -2e-3, 1.5e-3]))
    moved = true.apply(P)

    def distance(X):
        d, q, _ = surface.signed_distance(X)
        return d, q

    T, info = register_similarity(moved, distance)
    assert info["objective_before"] > 1e-3
    assert info["objective_after"] < 1e-12
    assert T.scale == pytest.approx(1 / 1.02, rel=1e-9)
    assert np.abs(distance(T.apply(moved))[0]).max() < 1e-9


def test_registration_with_outliers_reaches_the_optimum():
    surface = _scene_surface()
    P = surface.sample(1500, seed=2)
    true = Similarity(0.99, Rotation.from_rotvec([0.0, 0.01, -0.01]).as_matrix(), np.array([-1e-3, 0.0, 2e-3]))
    moved = true.apply(P)
    moved[:60] += np.random.default_rng(0).normal(0, 0.02, (60, 3))  # 4 % gross outliers

    def distance(X):
        d, q, _ = surface.signed_distance(X)
        return d, q

    T, info = register_similarity(moved, distance, max_points=1500)
    inverse = Similarity(1 / true.scale, true.R.T, -(true.R.T @ true.t) / true.scale)
    at_truth = half_norm(distance(inverse.apply(moved))[0])
    assert info["objective_after"] <= at_truth * (1 + 1e-4)
    assert np.median(np.abs(distance(T.apply(moved[60:]))[0])) < 1e-9
    # never worse than no registration, even on points it cannot improve
    exact = surface.sample(500, seed=3)
    T0, info0 = register_similarity(exact, distance)
    assert info0["objective_after"] == info0["objective_before"] == pytest.approx(0.0, abs=1e-15)

"""The test articles' exact distance from their profile (generator.evaluate.prism) equals the
triangle search's on their meshes, sign included, and stays fast when a print finish gives the
profile tens of thousands of columns (triangles a few µm wide and the article's width long)."""

from __future__ import annotations

import time

import numpy as np
import pytest

from generator.evaluate.prism import PolygonDistance
from generator.evaluate.surface import ExactSurface, TriangleMeshDistance
from generator.scene.geometry import PrismGeometry, object_geometry
from generator.scene.objects import AngularPlanes, GentleSine, ProtrudingSine
from generator.scene.schema import parse_dataclass

ARTICLES = {"gentle_sine": GentleSine, "angular_planes": AngularPlanes, "protruding_sine": ProtrudingSine}


def _article(shape: str, **extra):
    data = {"id": "a", "shape": shape, "position": [0.05, -0.02, 0.01], "rotation": [0, 0, 30], **extra}
    return object_geometry(parse_dataclass(ARTICLES[shape], data, "objects[0]"))


def _points(geom, n: int, seed: int) -> np.ndarray:
    """Points near the surface (on both sides), around it and far away."""
    rng = np.random.default_rng(seed)
    tri = np.asarray(geom.mesh.vertices)[np.asarray(geom.mesh.faces)]
    area = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    f = rng.choice(len(tri), n, p=area / area.sum())
    w = rng.dirichlet([1, 1, 1], n)
    near = (tri[f] * w[:, :, None]).sum(1) + rng.normal(0, 3e-4, (n, 3))
    lo, hi = geom.mesh.bounds
    box = rng.uniform(lo - 0.02, hi + 0.02, (n, 3))
    return np.vstack([near, box, box[:50] * 10])


@pytest.mark.parametrize("shape", sorted(ARTICLES))
def test_the_profile_distance_is_the_mesh_distance(shape):
    geom = _article(shape)
    assert isinstance(geom, PrismGeometry)
    p = _points(geom, 3000, 1)
    d_mesh, q_mesh, _ = TriangleMeshDistance(geom.mesh.vertices, geom.mesh.faces).query(p)
    d, q, _ = ExactSurface([geom]).signed_distance(p)
    assert np.max(np.abs(d - d_mesh)) < 1e-12  # metres, sign included
    assert np.max(np.abs(np.linalg.norm(p - q, axis=1) - np.abs(d))) < 1e-12  # q is a point at that distance
    on_mesh, _, _ = TriangleMeshDistance(geom.mesh.vertices, geom.mesh.faces).query(q, signed=False)
    assert np.max(on_mesh) < 1e-12  # and it lies on the surface
    assert (d < 0).sum() > 100 and (d > 0).sum() > 100  # both sides were tested


def test_a_finished_article_is_fast_and_exact():
    geom = _article("protruding_sine", layers={"height_mm": 0.016}, roughness={"rms_um": 2.5, "correlation_mm": 0.05})
    assert len(geom.mesh.faces) > 500_000  # slivers: 6 µm by the article's width
    p = _points(geom, 20000, 2)
    surface = ExactSurface([geom])
    t0 = time.perf_counter()
    d, _, _ = surface.signed_distance(p)
    took = time.perf_counter() - t0
    sub = np.random.default_rng(3).choice(len(p), 300, replace=False)
    d_mesh, _, _ = TriangleMeshDistance(geom.mesh.vertices, geom.mesh.faces).query(p[sub])
    assert np.max(np.abs(d[sub] - d_mesh)) < 1e-12
    print(f"20,050 points against {len(geom.mesh.faces):,} triangles: {took:.2f} s")
    assert took < 30  # the triangle search needed minutes and gigabytes here


def test_polygon_distance_of_a_square():
    sq = PolygonDistance(np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)[::-1])  # clockwise given
    d, q = sq.query(np.array([[0.5, 0.5], [2.0, 0.5], [2.0, 2.0], [0.5, -0.25], [0.1, 0.5]]))
    assert np.allclose(d, [-0.5, 1.0, np.sqrt(2), 0.25, -0.1])
    assert np.allclose(q[2], [1, 1]) and np.allclose(q[3], [0.5, 0])

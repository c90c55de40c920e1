"""Tests for generator.scene.shapes: closed meshes, analytic articles, placement, I/O."""

import math

import numpy as np
import pytest
import trimesh

from generator.scene import shapes
from generator.scene.shapes import (
    PRIMITIVES,
    HEIGHT_FUNCTIONS,
    angular_planes_height,
    angular_planes_mesh,
    box_mesh,
    cone_mesh,
    cylinder_mesh,
    gentle_sine_height,
    gentle_sine_mesh,
    load_mesh_file,
    protruding_sine_height,
    protruding_sine_mesh,
    torus_mesh,
    transform_matrix,
    transformed,
)

L, W = 0.114, 0.038  # nominal article footprint, metres

# one representative (non-default-dimension) call per registry entry
PRIMITIVE_ARGS = {
    "box": ((0.1, 0.2, 0.3),),
    "cylinder": (0.05, 0.1),
    "cone": (0.05, 0.1),
    "torus": (0.1, 0.03),
    "gentle_sine": (),
    "protruding_sine": (),
    "angular_planes": (),
}


def polygon_area_ratio(n):
    """Area of the inscribed regular n-gon divided by the circle's area."""
    return n * math.sin(2.0 * math.pi / n) / (2.0 * math.pi)


def top_vertices(mesh):
    """Vertices of an article's top surface (everything above the bottom)."""
    v = mesh.vertices
    return v[v[:, 2] > 0.0]


def top_faces_mask(mesh):
    """Faces whose three vertices are all on the top surface."""
    return np.all(mesh.vertices[mesh.faces][:, :, 2] > 0.0, axis=1)


# ---------------------------------------------------------------------------
# closedness and orientation of every registered shape
# ---------------------------------------------------------------------------


def test_registry_names():
    assert set(PRIMITIVES) == {
        "box", "cylinder", "cone", "torus",
        "gentle_sine", "protruding_sine", "angular_planes"}
    assert set(HEIGHT_FUNCTIONS) == {
        "gentle_sine", "protruding_sine", "angular_planes"}


@pytest.mark.parametrize("name", sorted(PRIMITIVE_ARGS))
def test_mesh_is_closed_outward_and_clean(name):
    mesh = PRIMITIVES[name](*PRIMITIVE_ARGS[name])
    assert isinstance(mesh, trimesh.Trimesh)
    assert mesh.vertices.dtype == np.float64
    assert np.issubdtype(mesh.faces.dtype, np.integer)
    assert mesh.is_watertight
    assert mesh.is_winding_consistent
    assert mesh.is_volume
    assert mesh.volume > 0.0
    # no degenerate triangles (smallest legitimate face here is ~4.6e-7 m²)
    assert mesh.area_faces.min() > 1e-9
    # no duplicated vertices (process=False must not hide seams)
    assert len(np.unique(mesh.vertices, axis=0)) == len(mesh.vertices)
    # outward: the area-weighted mean of normal·(centroid - centre) is > 0
    centre = mesh.vertices.mean(axis=0)
    outward = np.einsum("ij,ij->i", mesh.face_normals,
                        mesh.triangles_center - centre)
    assert np.sum(outward * mesh.area_faces) > 0.0


# ---------------------------------------------------------------------------
# primitives against closed forms
# ---------------------------------------------------------------------------


def test_box_volume_and_bounds_exact():
    mesh = box_mesh((0.1, 0.2, 0.3))
    assert mesh.volume == pytest.approx(0.006, rel=1e-14)
    np.testing.assert_array_equal(
        mesh.bounds, [[-0.05, -0.1, -0.15], [0.05, 0.1, 0.15]])
    assert len(mesh.faces) == 12


def test_cylinder_volume_and_bounds():
    r, h, n = 0.05, 0.1, 128
    mesh = cylinder_mesh(r, h)
    exact_polygonal = polygon_area_ratio(n) * math.pi * r * r * h
    assert mesh.volume == pytest.approx(exact_polygonal, rel=1e-12)
    tess = 1.0 - polygon_area_ratio(n)  # 4.0e-4 at 128 sections
    assert tess < 1e-3
    rel = 1.0 - mesh.volume / (math.pi * r * r * h)
    assert 0.0 < rel <= tess * (1 + 1e-9)
    np.testing.assert_allclose(mesh.bounds, [[-r, -r, -h / 2], [r, r, h / 2]],
                               rtol=0, atol=1e-15)
    radial = np.hypot(mesh.vertices[:, 0], mesh.vertices[:, 1])
    rim = radial > 0
    np.testing.assert_allclose(radial[rim], r, rtol=1e-15)


def test_cone_volume_apex_and_base():
    r, h, n = 0.05, 0.1, 128
    mesh = cone_mesh(r, h)
    closed = math.pi * r * r * h / 3.0
    assert mesh.volume == pytest.approx(polygon_area_ratio(n) * closed,
                                        rel=1e-12)
    assert abs(1.0 - mesh.volume / closed) < 1e-3
    assert mesh.bounds[0, 2] == 0.0 and mesh.bounds[1, 2] == h
    apex = mesh.vertices[mesh.vertices[:, 2] == h]
    np.testing.assert_array_equal(apex, [[0.0, 0.0, h]])
    # the base centre sits at the origin
    assert np.any(np.all(mesh.vertices == 0.0, axis=1))


def test_cone_coarse_sections_volume():
    mesh = cone_mesh(1.0, 3.0, sections=4)
    # inscribed square of the unit circle has area 2 -> V = 2·3/3
    assert mesh.volume == pytest.approx(2.0, rel=1e-12)


def test_torus_volume_within_tessellation_error():
    big, small, n, m = 0.1, 0.03, 128, 64
    mesh = torus_mesh(big, small)
    closed = 2.0 * math.pi ** 2 * big * small ** 2
    # leading-order chordal deficits of the tube and ring polygons
    bound = (2 * math.pi / m) ** 2 / 6 + (2 * math.pi / n) ** 2 / 6  # 2.0e-3
    rel = 1.0 - mesh.volume / closed
    assert 0.0 < rel < 1.05 * bound
    # every vertex exactly on the torus surface
    rho = np.hypot(mesh.vertices[:, 0], mesh.vertices[:, 1])
    dist = np.hypot(rho - big, mesh.vertices[:, 2])
    np.testing.assert_allclose(dist, small, rtol=0, atol=1e-15)
    np.testing.assert_allclose(mesh.bounds, [[-0.13, -0.13, -0.03],
                                             [0.13, 0.13, 0.03]], rtol=0, atol=1e-15)


def test_torus_convergence_with_sections():
    closed = 2.0 * math.pi ** 2 * 1.0 * 0.25 ** 2
    coarse = 1.0 - torus_mesh(1.0, 0.25, 32, 16).volume / closed
    fine = 1.0 - torus_mesh(1.0, 0.25, 64, 32).volume / closed
    # second-order convergence: halving the step quarters the error
    assert fine / coarse == pytest.approx(0.25, rel=0.02)


# ---------------------------------------------------------------------------
# argument validation
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("call, message", [
    (lambda: cylinder_mesh(-0.1, 1.0), "radius must be > 0, got -0.1"),
    (lambda: cylinder_mesh(1.0, 0.0), "height must be > 0, got 0.0"),
    (lambda: cylinder_mesh(1.0, 1.0, sections=2), "sections must be >= 3"),
    (lambda: cone_mesh(1.0, 1.0, sections=3.5), "sections must be an integer"),
    (lambda: cone_mesh(float("nan"), 1.0), "radius must be > 0"),
    (lambda: box_mesh((1.0, -2.0, 1.0)), "size[y] must be > 0, got -2.0"),
    (lambda: box_mesh((1.0, 2.0)), "size must be 3 finite numbers"),
    (lambda: torus_mesh(0.1, 0.1), "minor_radius must be < major_radius"),
    (lambda: torus_mesh(0.1, 0.02, minor_sections=2),
     "minor_sections must be >= 3"),
    (lambda: gentle_sine_mesh(width=0), "width must be > 0, got 0.0"),
    (lambda: gentle_sine_mesh(samples=1), "samples must be >= 2"),
    (lambda: protruding_sine_mesh(period=-1.0), "period must be > 0"),
    (lambda: protruding_sine_mesh(width_samples=1),
     "width_samples must be >= 2"),
    (lambda: angular_planes_mesh(profile=((0.0, 0.03), (0.5, 0.04))),
     "must start at 0 and end at 1"),
    (lambda: angular_planes_mesh(
        profile=((0.0, 0.03), (0.6, 0.04), (0.4, 0.04), (1.0, 0.03))),
     "strictly increasing"),
    (lambda: angular_planes_mesh(profile=((0.0, 0.03), (1.0, -0.01))),
     "heights must all be > 0"),
    (lambda: angular_planes_mesh(profile=((0.0, 0.03),)),
     "at least 2"),
])
def test_invalid_arguments_raise_clear_value_error(call, message):
    with pytest.raises(ValueError) as info:
        call()
    assert message in str(info.value)


def test_integral_float_sections_accepted():
    assert len(cylinder_mesh(1.0, 1.0, sections=8.0).faces) == 32


# ---------------------------------------------------------------------------
# test articles
# ---------------------------------------------------------------------------

ARTICLES = [
    (gentle_sine_mesh, gentle_sine_height, 0.030, 0.040),
    (protruding_sine_mesh, protruding_sine_height, 0.025, 0.050),
    (angular_planes_mesh, angular_planes_height, 0.030, 0.050),
]


@pytest.mark.parametrize("build, height, z_min, z_max", ARTICLES)
def test_article_bounds_and_top_heights(build, height, z_min, z_max):
    mesh = build()
    lo, hi = mesh.bounds
    np.testing.assert_array_equal(lo[:2], [-L / 2, -W / 2])
    np.testing.assert_array_equal(hi[:2], [L / 2, W / 2])
    assert lo[2] == 0.0
    top = top_vertices(mesh)
    assert 0.025 <= top[:, 2].min() and top[:, 2].max() <= 0.050
    assert top[:, 2].min() == pytest.approx(z_min, abs=1e-15)
    assert hi[2] == pytest.approx(z_max, abs=1e-15)
    # every top vertex lies on the analytic surface
    assert np.max(np.abs(top[:, 2] - height(top[:, 0]))) <= 1e-12
    # the bottom is a full flat face: half the vertices at z = 0
    assert np.count_nonzero(mesh.vertices[:, 2] == 0.0) == len(top)


@pytest.mark.parametrize("build", [a[0] for a in ARTICLES])
def test_article_volume_equals_piecewise_linear_integral(build):
    mesh = build()
    top = top_vertices(mesh)
    xs, idx = np.unique(top[:, 0], return_index=True)
    zs = top[idx, 2]
    trapezoid = np.sum(0.5 * (zs[1:] + zs[:-1]) * np.diff(xs)) * W
    assert mesh.volume == pytest.approx(trapezoid, rel=1e-12)


def test_gentle_sine_volume_close_to_analytic():
    mesh = gentle_sine_mesh()
    # one whole period: the cosine integrates to zero
    analytic = L * W * (0.030 + 0.010 / 2)
    assert mesh.volume == pytest.approx(analytic, rel=1e-5)


def test_gentle_sine_profile_values():
    z = gentle_sine_height(np.array([-L / 2, 0.0, L / 2, -L / 4]))
    np.testing.assert_allclose(z, [0.030, 0.040, 0.030, 0.035], rtol=0, atol=1e-15)
    two = gentle_sine_height(np.array([-L / 4, 0.0]), periods=2.0)
    np.testing.assert_allclose(two, [0.040, 0.030], rtol=0, atol=1e-15)


def test_protruding_sine_peak_to_peak_is_half_period():
    for period in (0.050, 0.030):
        x = np.linspace(-L / 2, L / 2, 200001)
        z = protruding_sine_height(x, period=period)
        assert z.max() - z.min() == pytest.approx(period / 2, abs=1e-9)
        mesh = protruding_sine_mesh(period=period)
        top = top_vertices(mesh)[:, 2]
        # analytic extrema are mesh vertices, so the mesh reaches them
        assert top.max() - top.min() == pytest.approx(period / 2, abs=1e-15)
    # an explicit amplitude overrides the default
    z = protruding_sine_height(np.array([-L / 2, -L / 2 + 0.025]),
                               amplitude=0.01)
    np.testing.assert_allclose(z, [0.025, 0.035], rtol=0, atol=1e-15)


def test_protruding_sine_peaks_at_expected_x():
    mesh = protruding_sine_mesh()
    top = top_vertices(mesh)
    peaks = np.unique(top[top[:, 2] == top[:, 2].max(), 0])
    np.testing.assert_allclose(peaks, [-L / 2 + 0.025, -L / 2 + 0.075],
                               rtol=0, atol=1e-15)


def test_angular_planes_facets_are_planar():
    mesh = angular_planes_mesh()
    knots = np.array(shapes.DEFAULT_ANGULAR_PROFILE)
    knot_x = L * (knots[:, 0] - 0.5)
    np.testing.assert_array_equal(np.unique(mesh.vertices[:, 0]), knot_x)
    mask = top_faces_mask(mesh)
    normals = mesh.face_normals[mask]
    cx = mesh.triangles_center[mask, 0]
    segment = np.searchsorted(knot_x, cx) - 1
    for s in range(len(knot_x) - 1):
        seg_normals = normals[segment == s]
        assert len(seg_normals) == 2
        np.testing.assert_allclose(
            seg_normals, np.broadcast_to(seg_normals[0], seg_normals.shape),
            rtol=0, atol=1e-12)
        dz = knots[s + 1, 1] - knots[s, 1]
        dx = knot_x[s + 1] - knot_x[s]
        expected = np.array([-dz, 0.0, dx]) / math.hypot(dz, dx)
        np.testing.assert_allclose(seg_normals[0], expected, rtol=0, atol=1e-12)
    # one significant peak: a single interior knot is a local maximum
    z = knots[:, 1]
    peaks = [i for i in range(1, len(z) - 1) if z[i] > z[i - 1] and z[i] > z[i + 1]]
    assert z.argmax() in peaks and z.max() - np.sort(z)[-2] >= 0.01


def test_angular_planes_more_width_rows_still_planar():
    mesh = angular_planes_mesh(width_samples=5)
    assert mesh.is_watertight and mesh.volume > 0
    assert mesh.volume == pytest.approx(angular_planes_mesh().volume,
                                        rel=1e-12)


def test_height_functions_nan_outside_footprint_and_accept_mesh_params():
    x = np.array([-L / 2 - 1e-6, L / 2 + 1e-6])
    for name, func in HEIGHT_FUNCTIONS.items():
        assert np.all(np.isnan(func(x)))
        # the same dict of keyword parameters drives mesh and height function
        params = {"length": 0.1, "width": 0.05}
        mesh = PRIMITIVES[name](**params)
        top = top_vertices(mesh)
        assert np.max(np.abs(top[:, 2] - func(top[:, 0], **params))) <= 1e-12
    assert gentle_sine_height(np.zeros((2, 3))).shape == (2, 3)


# ---------------------------------------------------------------------------
# transforms
# ---------------------------------------------------------------------------


def apply(matrix, point):
    return (matrix @ np.append(point, 1.0))[:3]


def test_transform_matrix_rotation_z90_maps_x_to_y():
    m = transform_matrix(rotation=(0, 0, 90))
    assert m.dtype == np.float64 and m.shape == (4, 4)
    np.testing.assert_allclose(apply(m, [1, 0, 0]), [0, 1, 0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(apply(m, [0, 1, 0]), [-1, 0, 0], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(m[3], [0, 0, 0, 1])


def test_transform_matrix_order_trs_and_extrinsic_xyz():
    # S then Rx(90) then T: (0,1,0) -> (0,2,0) -> (0,0,2) -> (1,2,5)
    m = transform_matrix(position=(1, 2, 3), rotation=(90, 0, 0), scale=2.0)
    np.testing.assert_allclose(apply(m, [0, 1, 0]), [1, 2, 5], rtol=0, atol=1e-15)
    # R = Ry(90)·Rx(90): x is untouched by Rx, then Ry(90) sends x to -z
    # (the intrinsic/opposite order Rx·Ry would give +y instead)
    m = transform_matrix(rotation=(90, 90, 0))
    np.testing.assert_allclose(apply(m, [1, 0, 0]), [0, 0, -1], rtol=0, atol=1e-15)
    # per-axis scale acts along the local axes before rotation
    m = transform_matrix(rotation=(0, 0, 90), scale=(2.0, 3.0, 4.0))
    np.testing.assert_allclose(m[:3, :3], [[0, -3, 0], [2, 0, 0], [0, 0, 4]],
                               rtol=0, atol=1e-15)


def test_transform_matrix_general_rotation_is_orthonormal():
    m = transform_matrix(rotation=(10.0, -35.0, 123.0))
    r = m[:3, :3]
    np.testing.assert_allclose(r @ r.T, np.eye(3), rtol=0, atol=1e-15)
    assert np.linalg.det(r) == pytest.approx(1.0, abs=1e-15)


@pytest.mark.parametrize("kwargs, message", [
    ({"scale": 0.0}, "scale must be non-zero"),
    ({"scale": (1.0, 2.0)}, "scale must be a finite number or 3"),
    ({"position": (1.0, 2.0)}, "position must be 3 finite numbers"),
    ({"rotation": (0.0, float("inf"), 0.0)}, "rotation must be 3 finite"),
])
def test_transform_matrix_rejects_bad_input(kwargs, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(")):
        transform_matrix(**kwargs)


def test_transformed_copies_and_places():
    mesh = box_mesh((1.0, 2.0, 3.0))
    before = mesh.vertices.copy()
    m = transform_matrix(position=(10, 0, 0), rotation=(0, 0, 90), scale=2.0)
    out = transformed(mesh, m)
    np.testing.assert_array_equal(mesh.vertices, before)
    assert out is not mesh
    assert out.volume == pytest.approx(6.0 * 8.0, rel=1e-12)
    np.testing.assert_allclose(out.bounds, [[8, -1, -3], [12, 1, 3]],
                               rtol=0, atol=1e-12)


@pytest.mark.parametrize("scale", [-1.0, (-1.0, 1.0, 1.0), (1.0, -2.0, -3.0)])
def test_transformed_negative_scale_keeps_outward_normals(scale):
    mesh = cone_mesh(0.05, 0.1, sections=32)
    m = transform_matrix(scale=scale)
    out = transformed(mesh, m)
    det = abs(float(np.linalg.det(m[:3, :3])))
    assert out.is_winding_consistent and out.is_watertight
    assert out.volume == pytest.approx(mesh.volume * det, rel=1e-12)
    assert mesh.volume > 0  # input untouched


def test_transformed_rejects_bad_matrix():
    mesh = box_mesh((1, 1, 1))
    with pytest.raises(ValueError, match="4x4"):
        transformed(mesh, np.eye(3))
    with pytest.raises(ValueError, match="non-singular"):
        transformed(mesh, np.diag([1.0, 0.0, 1.0, 1.0]))
    bad = np.eye(4)
    bad[3, 0] = 1.0
    with pytest.raises(ValueError, match="affine"):
        transformed(mesh, bad)


# ---------------------------------------------------------------------------
# file loading
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("suffix", ["ply", "obj", "stl"])
def test_load_mesh_file_round_trip(tmp_path, suffix):
    mesh = transformed(torus_mesh(0.1, 0.03, 32, 16),
                       transform_matrix(position=(0.2, -0.1, 0.05),
                                        rotation=(20, 30, 40)))
    path = tmp_path / f"part.{suffix}"
    mesh.export(path)
    loaded = load_mesh_file(path)
    assert isinstance(loaded, trimesh.Trimesh)
    assert loaded.vertices.dtype == np.float64
    assert len(loaded.faces) == len(mesh.faces)
    assert loaded.is_watertight
    # STL stores float32, OBJ ~8 significant digits
    assert loaded.volume == pytest.approx(mesh.volume, rel=1e-5)
    np.testing.assert_allclose(loaded.bounds, mesh.bounds, atol=1e-6)
    # the string form of the path works too
    assert len(load_mesh_file(str(path)).faces) == len(mesh.faces)


def test_load_mesh_file_missing(tmp_path):
    path = tmp_path / "nope.ply"
    with pytest.raises(ValueError) as info:
        load_mesh_file(path)
    assert "not found" in str(info.value) and str(path) in str(info.value)


def test_load_mesh_file_unsupported_and_garbage(tmp_path):
    other = tmp_path / "part.xyz"
    other.write_text("1 2 3\n")
    with pytest.raises(ValueError, match="unsupported mesh file type"):
        load_mesh_file(other)
    garbage = tmp_path / "broken.ply"
    garbage.write_bytes(b"this is not a ply file\x00\x01")
    with pytest.raises(ValueError) as info:
        load_mesh_file(garbage)
    assert str(garbage) in str(info.value)


def test_load_mesh_file_without_faces(tmp_path):
    path = tmp_path / "points.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\n")
    with pytest.raises(ValueError) as info:
        load_mesh_file(path)
    assert str(path) in str(info.value)
    assert "no faces" in str(info.value) or "no triangle mesh" in str(info.value)


def test_load_mesh_file_concatenates_scene_with_transforms(tmp_path, monkeypatch):
    scene = trimesh.Scene()
    scene.add_geometry(box_mesh((1, 1, 1)), node_name="a",
                       transform=transform_matrix(position=(5, 0, 0)))
    scene.add_geometry(box_mesh((1, 1, 1)), node_name="b",
                       transform=transform_matrix(position=(-5, 0, 0),
                                                  scale=2.0))
    path = tmp_path / "scene.obj"
    path.write_text("# placeholder, loading is stubbed\n")
    monkeypatch.setattr(shapes.trimesh, "load", lambda *a, **k: scene)
    mesh = load_mesh_file(path)
    assert len(mesh.faces) == 24
    assert mesh.volume == pytest.approx(1.0 + 8.0, rel=1e-12)
    np.testing.assert_allclose(mesh.bounds, [[-6, -1, -1], [5.5, 1, 1]],
                               rtol=0, atol=1e-12)

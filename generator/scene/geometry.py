"""Scene objects → exact world-frame geometry (numpy and trimesh only, no renderer).

Spheres stay analytic (the renderer intersects them exactly); planes are exact rectangles;
everything else is a triangle mesh, and those triangles *are* the object: the renderer and
the ground truth see the same surface.

trimesh (and the scipy it loads, about 60 MB of memory and 0.3 s together) is imported only
when a mesh is built: a scene of spheres and planes renders without it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from generator.errors import UserError
from generator.scene.model import Scene
from generator.scene.objects import (
    AngularPlanes,
    Box,
    Cone,
    Cylinder,
    GentleSine,
    MeshFile,
    Object,
    Plane,
    ProtrudingSine,
    Sphere,
    Torus,
)

if TYPE_CHECKING:
    import trimesh


@dataclass(frozen=True, eq=False)
class SphereGeometry:
    """center : (3,) float64 world, metres; radius : float, metres."""

    center: np.ndarray
    radius: float


@dataclass(frozen=True, eq=False)
class RectangleGeometry:
    """to_world : (4, 4) float64 mapping the square [-1, 1]² (z = 0, normal +z) into the world."""

    to_world: np.ndarray

    @property
    def normal(self) -> np.ndarray:
        n = self.to_world[:3, 2]
        return n / np.linalg.norm(n)

    def mesh(self) -> trimesh.Trimesh:
        import trimesh  # lazy: see the module docstring

        corners = np.array([[-1, -1, 0, 1], [1, -1, 0, 1], [1, 1, 0, 1], [-1, 1, 0, 1]], dtype=float)
        vertices = (corners @ self.to_world.T)[:, :3]
        return trimesh.Trimesh(vertices, [[0, 1, 2], [0, 2, 3]], process=False)


@dataclass(frozen=True, eq=False)
class MeshGeometry:
    """mesh : trimesh.Trimesh in world coordinates, metres, outward-facing winding."""

    mesh: trimesh.Trimesh


@dataclass(frozen=True, eq=False)
class PrismGeometry(MeshGeometry):
    """A mesh that is a prism: the closed polygon ``profile`` ((K, 2) local x, z) extruded over
    local y in [−half_width, half_width], placed by ``to_world`` (4×4, a rotation times a uniform
    scale, then a translation). The test articles are prisms; the evaluator measures distances
    to them from the profile (generator.evaluate.prism), exactly, however many columns it has."""

    profile: np.ndarray
    half_width: float
    to_world: np.ndarray


Geometry = SphereGeometry | RectangleGeometry | MeshGeometry


def plane_axes(normal: tuple[float, float, float], rotation_deg: float = 0.0) -> np.ndarray:
    """(3, 3) rows x, y, n: the rectangle's in-plane axes and unit normal (right-handed).

    x is world x projected into the plane (world y when the normal is along x), then turned
    by ``rotation_deg`` about the normal.
    """
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    ref = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = ref - n * (ref @ n)
    x /= np.linalg.norm(x)
    y = np.cross(n, x)
    a = np.radians(rotation_deg)
    x, y = np.cos(a) * x + np.sin(a) * y, -np.sin(a) * x + np.cos(a) * y
    return np.stack([x, y, n])


def _shapes():
    from generator.scene import shapes  # lazy: it imports trimesh (the module docstring)

    return shapes


def _placed(obj, local: trimesh.Trimesh, position) -> MeshGeometry:
    shapes = _shapes()
    M = shapes.transform_matrix(position=position, rotation=obj.rotation, scale=getattr(obj, "scale", 1.0))
    return MeshGeometry(shapes.transformed(local, M))


def _sphere(obj: Sphere, scene_dir: Path | None) -> Geometry:
    return SphereGeometry(np.array(obj.center, dtype=float), float(obj.radius))


def _plane(obj: Plane, scene_dir: Path | None) -> Geometry:
    x, y, n = plane_axes(obj.normal, obj.rotation)
    M = np.eye(4)
    M[:3, 0] = x * obj.size[0] / 2
    M[:3, 1] = y * obj.size[1] / 2
    M[:3, 2] = n
    M[:3, 3] = obj.center
    return RectangleGeometry(M)


def _box(obj: Box, scene_dir: Path | None) -> Geometry:
    return _placed(obj, _shapes().box_mesh(obj.size), obj.center)


def _cylinder(obj: Cylinder, scene_dir: Path | None) -> Geometry:
    return _placed(obj, _shapes().cylinder_mesh(obj.radius, obj.height, sections=obj.sections), obj.center)


def _cone(obj: Cone, scene_dir: Path | None) -> Geometry:
    return _placed(obj, _shapes().cone_mesh(obj.radius, obj.height, sections=obj.sections), obj.center)


def _torus(obj: Torus, scene_dir: Path | None) -> Geometry:
    local = _shapes().torus_mesh(obj.major_radius, obj.minor_radius, major_sections=obj.sections,
                                 minor_sections=max(3, obj.sections // 2))
    return _placed(obj, local, obj.center)


def _article(obj, local: trimesh.Trimesh) -> Geometry:
    """A test article's mesh as a prism: its profile is the outline of its front wall (y = −W/2),
    the top's columns left to right, then the bottom's two corners."""
    placed = _placed(obj, local, obj.position)
    v = np.asarray(local.vertices)
    front = v[v[:, 1] == v[:, 1].min()]
    top = front[front[:, 2] > 0]
    top = top[np.argsort(top[:, 0], kind="stable")]
    x0, x1 = float(front[:, 0].min()), float(front[:, 0].max())
    profile = np.vstack([top[:, [0, 2]], [[x1, 0.0], [x0, 0.0]]])
    M = _shapes().transform_matrix(position=obj.position, rotation=obj.rotation, scale=getattr(obj, "scale", 1.0))
    return PrismGeometry(placed.mesh, profile, float(-v[:, 1].min()), M)


def _gentle_sine(obj: GentleSine, scene_dir: Path | None) -> Geometry:
    return _article(obj, _shapes().gentle_sine_mesh(length=obj.length, width=obj.width, base_height=obj.base_height,
                                                    amplitude=obj.amplitude, periods=obj.periods,
                                                    samples=obj.samples, **obj.finish))


def _protruding_sine(obj: ProtrudingSine, scene_dir: Path | None) -> Geometry:
    return _article(obj, _shapes().protruding_sine_mesh(length=obj.length, width=obj.width,
                                                        base_height=obj.base_height, period=obj.period,
                                                        amplitude=obj.amplitude, samples=obj.samples, **obj.finish))


def _angular_planes(obj: AngularPlanes, scene_dir: Path | None) -> Geometry:
    return _article(obj, _shapes().angular_planes_mesh(length=obj.length, width=obj.width, profile=obj.profile,
                                                       **obj.finish))


def _mesh_file(obj: MeshFile, scene_dir: Path | None) -> Geometry:
    path = Path(obj.file)
    if not path.is_absolute() and scene_dir is not None:
        path = scene_dir / path
    try:
        local = _shapes().load_mesh_file(path)
    except ValueError as exc:
        raise UserError(str(exc), path="file") from None
    return _placed(obj, local, obj.position)


# The geometry of each object type of the scene model (generator.scene.objects).
GEOMETRY_BUILDERS: dict[type, Callable[[Any, Path | None], Geometry]] = {
    Sphere: _sphere,
    Plane: _plane,
    Box: _box,
    Cylinder: _cylinder,
    Cone: _cone,
    Torus: _torus,
    GentleSine: _gentle_sine,
    ProtrudingSine: _protruding_sine,
    AngularPlanes: _angular_planes,
    MeshFile: _mesh_file,
}


def object_geometry(obj: Object, scene_dir: Path | None = None) -> Geometry:
    """The world-frame geometry of one scene object. Mesh files resolve against ``scene_dir``."""
    build = GEOMETRY_BUILDERS.get(type(obj))
    if build is None:
        raise TypeError(f"no geometry for {type(obj).__name__}")  # a bug: every shape has an entry
    return build(obj, scene_dir)


def scene_geometry(scene: Scene, scene_file: str | Path | None = None) -> list[Geometry]:
    """Geometry of every object, in scene order; errors carry the object's key path."""
    scene_dir = Path(scene_file).resolve().parent if scene_file else None
    out = []
    for i, obj in enumerate(scene.objects):
        try:
            out.append(object_geometry(obj, scene_dir))
        except UserError as exc:
            raise UserError(exc.message, file=str(scene_file) if scene_file else None,
                            path=f"objects[{i}].{exc.path}" if exc.path else f"objects[{i}]") from None
        except ValueError as exc:
            raise UserError(str(exc), file=str(scene_file) if scene_file else None, path=f"objects[{i}]") from None
    return out


def shape_key(index: int) -> str:
    """Mitsuba dictionary key of object ``index`` (0-based); maps ray hits back to objects."""
    return f"object_{index:04d}"

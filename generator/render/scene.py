"""Scene model → Mitsuba scene and sensors. One of the three modules that touch Mitsuba.

Camera recipe (../shared/MITSUBA.md, verified by tests/test_projection.py):
- fx = fy and no skew: the built-in ``perspective`` sensor with ``to_world = [R^T·diag(-1,-1,1) | C]``,
  ``fov`` along x from fx, and the principal point as ``principal_point_offset_x/y`` — Mitsuba's
  pixel centres sit at i + 0.5, OpenCV's at i, hence the +0.5.
- otherwise: a Python sensor (``plasterbench_pinhole``) that casts the ray through
  ``R^T·K^-1·(u, v, 1)`` for the film sample (u, v) − 0.5, i.e. any K including fx ≠ fy and skew.
A box reconstruction filter everywhere: it is what makes renders bit-identical.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from generator.cameras.acquisition import RoomTurn
from generator.cameras.camera import PinholeCamera
from generator.cameras.projector import native_projection, pixel_to_texture_uv, supersample_factor
from generator.scene import config as cfg
from generator.scene.geometry import Geometry, MeshGeometry, RectangleGeometry, SphereGeometry, shape_key
from generator.scene.subsurface import single_scattering_albedo

_registered: set[str] = set()
_registered_emitters: set[str] = set()  # variants with the thin-lens projector registered


def _rgb(value) -> dict:
    rgb = value if isinstance(value, tuple) else (value, value, value)
    return {"type": "rgb", "value": [float(c) for c in rgb]}


def register_pinhole_sensor(mi, dr) -> None:
    """Register the full-K pinhole sensor for the active variant (once per variant)."""
    if mi.variant() in _registered:
        return

    class FullKPinhole(mi.Sensor):
        """Pinhole sensor for an arbitrary OpenCV K (fx ≠ fy, skew, any principal point).

        Properties ``m0..m8`` hold M = R^T·K^-1 (row-major), ``c0..c2`` the centre C.
        The arrays live as numpy on the instance: drjit's traversal of Python objects during
        ``mi.render`` resets drjit-typed attributes to None (measured with drjit 1.5), and
        ``make_opaque`` keeps a change of K from recompiling the kernel.
        """

        def __init__(self, props):
            super().__init__(props)
            self._kinv = np.array([props[f"k{i}"] for i in range(9)], dtype=np.float64).reshape(3, 3)
            self._rt = np.array([props[f"r{i}"] for i in range(9)], dtype=np.float64).reshape(3, 3)
            self._c = np.array([props[f"c{i}"] for i in range(3)], dtype=np.float64)
            # Thin lens (../shared/MITSUBA.md, as Mitsuba's thinlens): aperture disk of this radius
            # in the camera z = 0 plane, sharp plane at camera z = focus; radius 0 is a pinhole.
            self._lens_radius = float(props.get("lens_radius", 0.0))
            self._focus = float(props.get("focus_distance", 1.0))

        def sample_ray(self, time, wavelength_sample, position_sample, aperture_sample, active=True):
            size = self.film().crop_size()
            offset = self.film().crop_offset()
            # Film sample in [0, 1]² of the crop window → OpenCV pixel coordinates (centres at i).
            u = position_sample.x * size[0] + offset[0] - 0.5
            v = position_sample.y * size[1] + offset[1] - 0.5
            Kinv = mi.Matrix3f(self._kinv.astype(np.float32))
            Rt = mi.Matrix3f(self._rt.astype(np.float32))
            C = mi.Point3f(*[float(c) for c in self._c])
            dr.make_opaque(Kinv, Rt, C)
            d_cam = Kinv @ mi.Vector3f(u, v, 1.0)  # camera frame, z = 1
            if self._lens_radius > 0:
                radius, focus = mi.Float(self._lens_radius), mi.Float(self._focus)
                dr.make_opaque(radius, focus)
                disk = mi.warp.square_to_uniform_disk_concentric(aperture_sample) * radius
                a = mi.Vector3f(disk.x, disk.y, 0.0)
                d_cam = d_cam * focus - a  # through the pixel's point on the sharp plane
                o = C + Rt @ a
            else:
                o = C
            ray = mi.Ray3f(o=mi.Point3f(o), d=dr.normalize(Rt @ d_cam), time=time, wavelengths=mi.Color0f())
            return ray, mi.Spectrum(1.0)

        def bbox(self):
            return mi.ScalarBoundingBox3f(mi.ScalarPoint3f(*self._c))

        def to_string(self):
            return f"FullKPinhole[C={self._c.tolist()}]"

    mi.register_sensor("plasterbench_pinhole", lambda props: FullKPinhole(props))
    _registered.add(mi.variant())


def _thinlens_sample(mi, dr, emitter, it, sample, active):
    """ThinLensProjector.sample_direction (register_thinlens_projector's docstring has the model):
    an aperture point a from the 2D sample, the texel where a → X crosses the sharp plane, the
    built-in projector's radiometry from a."""
    # from Python floats: a matrix from a numpy array is a gather, which a symbolic
    # emitter call cannot hold (drjit 1.5: "use of undefined value %mask")
    M = mi.Matrix3f(emitter._m.tolist())
    R, Rt = mi.Matrix3f(emitter._r.tolist()), mi.Matrix3f(emitter._r.T.tolist())
    C = mi.Point3f(*[float(c) for c in emitter._c])
    radius, focus, scale = mi.Float(emitter._radius), mi.Float(emitter._focus), mi.Float(emitter._scale)
    dr.make_opaque(M, R, Rt, C, radius, focus, scale)
    disk = mi.warp.square_to_uniform_disk_concentric(sample) * radius
    a = mi.Vector3f(disk.x, disk.y, 0.0)  # the aperture point, projector frame
    rel = R @ mi.Vector3f(it.p - C) - a  # the lit point seen from a
    q = a + rel * (focus / rel.z)  # where a → X crosses the sharp plane
    h = M @ q
    uv = mi.Point2f(h.x / h.z, h.y / h.z)
    active = active & (rel.z > 0) & (uv.x >= 0) & (uv.x <= 1) & (uv.y >= 0) & (uv.y <= 1)
    query = dr.zeros(mi.SurfaceInteraction3f)
    query.wavelengths = it.wavelengths
    query.uv = uv
    spec = emitter.irradiance.eval(query, active)
    ds = dr.zeros(mi.DirectionSample3f)
    ds.p = C + Rt @ a
    ds.n = Rt @ mi.Vector3f(0.0, 0.0, 1.0)
    ds.uv = uv
    ds.time = it.time
    ds.pdf = 1.0
    ds.delta = True
    ds.emitter = mi.EmitterPtr(emitter)
    d = ds.p - it.p
    ds.dist = dr.norm(d)
    ds.d = d / ds.dist
    # as the built-in projector: π·scale·tex / (z² · cos θ), here from the aperture point
    weight = dr.pi * scale / (dr.square(rel.z) * (rel.z / ds.dist))
    return ds, dr.select(active, mi.Spectrum(spec * weight), 0.0)


def register_thinlens_projector(mi, dr) -> None:
    """Register the thin-lens projector emitter for the active variant (once per variant).

    A projector with a thin lens: the LCD is imaged sharp on its plane z = s (projector frame)
    through an aperture disk of radius r in the z = 0 plane. Each emitter sample takes a point a
    of the disk (uniform, from the integrator's 2D light sample) and treats it as a pinhole: the
    lit point X gets the texel where the line a → X crosses z = s, q = a + (X − a)·s/(X − a)_z,
    texture uv = M·q with M = pixel_to_texture_uv·K (generator.cameras.projector), with the
    built-in projector's radiometry from a: π·scale·tex / ((X − a)_z²·cos θ_a). The average over
    the disk is the thin lens: a point at depth z gets the pattern blurred by a uniform disk of
    diameter |c| = 2r·fx·|1/s − 1/z| projector pixels; at z = s it is the pinhole's mapping.
    Shadows are cast toward a, so they get the aperture's penumbra too. Properties: ``m0..m8``
    M, ``r0..r8`` R (world → projector), ``c0..c2`` C, ``lens_radius``, ``focus_distance``,
    ``scale``, ``irradiance`` (the bordered texture, its own ``to_uv`` the identity). Values
    live as numpy and become opaque drjit values at trace time, as in FullKPinhole.
    """
    name = "plasterbench_thinlens_projector"
    if mi.variant() in _registered_emitters:
        return

    class ThinLensProjector(mi.Emitter):
        def __init__(self, props):
            super().__init__(props)
            self.irradiance = props["irradiance"]
            self._m = np.array([props[f"m{i}"] for i in range(9)], dtype=np.float64).reshape(3, 3)
            self._r = np.array([props[f"r{i}"] for i in range(9)], dtype=np.float64).reshape(3, 3)
            self._c = np.array([props[f"c{i}"] for i in range(3)], dtype=np.float64)
            self._radius = float(props["lens_radius"])
            self._focus = float(props["focus_distance"])
            self._scale = float(props.get("scale", 1.0))
            self.m_flags = mi.EmitterFlags.DeltaPosition

        def sample_direction(self, it, sample, active=True):
            return _thinlens_sample(mi, dr, self, it, sample, active)

        def pdf_direction(self, it, ds, active=True):
            return mi.Float(0.0)

        def eval(self, si, active=True):
            return mi.Spectrum(0.0)

        def bbox(self):
            return mi.ScalarBoundingBox3f()  # occupies no region of space, as the built-in projector

        def traverse(self, callback):
            callback.put("irradiance", self.irradiance, mi.ParamFlags.NonDifferentiable)

        def to_string(self):
            return f"ThinLensProjector[C={self._c.tolist()}, lens_radius={self._radius}, focus={self._focus}]"

    mi.register_emitter(name, lambda props: ThinLensProjector(props))
    _registered_emitters.add(mi.variant())


def sensor_dict(camera: PinholeCamera, spp: int, sampler: str, use_builtin: bool | None = None) -> dict:
    """Mitsuba sensor dictionary for ``camera`` (see the module docstring for the recipe)."""
    W, H = camera.width, camera.height
    film = {"type": "hdrfilm", "width": W, "height": H, "rfilter": {"type": "box"},
            "pixel_format": "rgb", "component_format": "float32"}
    sampler_dict = {"type": sampler, "sample_count": spp}
    lens = getattr(camera, "lens", None)
    if use_builtin is None:
        use_builtin = camera.fx_equals_fy and lens is None
    if use_builtin:
        K, R, C = camera.K, camera.R, camera.C
        to_world = np.eye(4)
        to_world[:3, :3] = R.T @ np.diag([-1.0, -1.0, 1.0])  # Mitsuba camera: x left, y up
        to_world[:3, 3] = C
        return {
            "type": "perspective",
            "fov": math.degrees(2 * math.atan(W / (2 * K[0, 0]))),
            "fov_axis": "x",
            "principal_point_offset_x": 0.5 - (K[0, 2] + 0.5) / W,
            "principal_point_offset_y": 0.5 - (K[1, 2] + 0.5) / H,
            "near_clip": 1e-5,  # the truth rays and the Python sensor do not clip at all
            "far_clip": 1e4,
            "to_world": _transform(to_world),
            "film": film,
            "sampler": sampler_dict,
        }
    out = {"type": "plasterbench_pinhole", "film": film, "sampler": sampler_dict}
    out.update({f"k{i}": float(v) for i, v in enumerate(np.linalg.inv(camera.K).ravel())})
    out.update({f"r{i}": float(v) for i, v in enumerate(camera.R.T.ravel())})
    out.update({f"c{i}": float(v) for i, v in enumerate(camera.C)})
    if lens is not None:
        out["lens_radius"] = float(lens.aperture_radius)
        out["focus_distance"] = float(lens.focus_distance)
    return out


def _transform(matrix: np.ndarray):
    """A ScalarTransform4f for a (4, 4) float64 matrix (the Mitsuba module is set later)."""
    return _TransformPlaceholder(matrix)


@dataclass(frozen=True, eq=False)
class _TransformPlaceholder:
    matrix: np.ndarray


def _materialise(mi, value):
    """Replace transform placeholders by Mitsuba transforms, recursively (dicts stay plain data
    until a Mitsuba variant is active, so the dict builders can be used and tested without it)."""
    if isinstance(value, _TransformPlaceholder):
        return mi.ScalarTransform4f(value.matrix.tolist())
    if isinstance(value, dict):
        return {k: _materialise(mi, v) for k, v in value.items()}
    return value


# Path length (surface and medium events) of a scene with a subsurface material, when
# render.max_depth asks for less: a dense medium needs many scattering events. At ϖ = 0.994
# (albedo 0.8, ℓ' = 0.3 mm) a slab lit from above is 48 % as bright at depth 8 as at 256, 83 % at
# 32, 99.1 % at 128; depth 1024 gives the image of 256 (measured, docs/conventions.md).
SUBSURFACE_MAX_DEPTH = 256


def bsdf_dict(material: cfg.Material) -> dict:
    """The surface's BSDF: two-sided Lambertian (also under a ``diffusion`` subsurface material,
    whose kernel is applied to the render: generator.render.subsurface), or an index-matched
    boundary (``null``) for a ``volumetric`` one, whose light transport is its interior medium
    (medium_dict)."""
    if material.volumetric:
        return {"type": "null"}
    # Two-sided so that a plane given with its normal away from a camera is still lit;
    # for closed solids it changes nothing.
    return {"type": "twosided", "material": {"type": "diffuse", "reflectance": _rgb(material.rgb)}}


def medium_dict(material: cfg.Material) -> dict | None:
    """The interior medium of a volumetric subsurface material (None for others): homogeneous,
    isotropic, σt = 1/ℓ' per metre, and per channel the single-scattering albedo ϖ that reflects
    the material's albedo (generator.scene.subsurface.single_scattering_albedo)."""
    if not material.volumetric:
        return None
    albedo = tuple(single_scattering_albedo(c) for c in material.rgb)
    return {"type": "homogeneous", "sigma_t": 1e3 / material.mean_free_path_mm, "albedo": _rgb(albedo),
            "phase": {"type": "isotropic"}}


def integrator_dict(scene: cfg.Scene, objects: tuple[str, ...] | None = None) -> dict:
    """``path`` with render.max_depth; ``volpath`` with at least SUBSURFACE_MAX_DEPTH when an
    object shown (``objects``, all if None) has a volumetric subsurface material."""
    shown = [o for o in scene.objects if objects is None or o.id in objects]
    if any(o.material.volumetric for o in shown):
        return {"type": "volpath", "max_depth": max(scene.render.max_depth, SUBSURFACE_MAX_DEPTH),
                "hide_emitters": False}
    return {"type": "path", "max_depth": scene.render.max_depth, "hide_emitters": False}


def _mesh_object(mi, dr, name: str, geom: MeshGeometry, bsdf, vertices: np.ndarray | None = None,
                 interior=None) -> object:
    """A flat-shaded Mitsuba mesh of ``geom`` (with ``vertices`` (N, 3) instead of its own, if
    given; with the loaded medium ``interior`` inside it, if given)."""
    mesh = geom.mesh
    vertices = mesh.vertices if vertices is None else vertices
    props = mi.Properties()
    props["bsdf"] = bsdf
    if interior is not None:
        props["interior"] = interior
    # Flat shading: the shading normal is the geometric normal, so the normals the ground
    # truth reports are the ones the renderer shaded with.
    props["face_normals"] = True
    m = mi.Mesh(name, len(mesh.vertices), len(mesh.faces), has_vertex_normals=False,
                has_vertex_texcoords=False, props=props)
    params = mi.traverse(m)
    params["vertex_positions"] = dr.ravel(mi.Point3f(np.ascontiguousarray(vertices.T, dtype=np.float32)))
    params["faces"] = dr.ravel(mi.Vector3u(np.ascontiguousarray(mesh.faces.T, dtype=np.uint32)))
    params.update()
    return m


def projector_key(projector_id: str) -> str:
    return f"projector_{projector_id}"


def projector_emitter(mi, proj: PinholeCamera, texture: np.ndarray, brightness: float, supersample: int,
                      filter_type: str) -> dict:
    """Mitsuba ``projector`` emitter showing ``texture`` (see generator.cameras.projector for the K recipe);
    for a projector with a thin lens (``proj.lens``), the thin-lens projector
    (:func:`register_thinlens_projector`).

    texture : (Ht, Wt, 3) float32, the bordered (and possibly supersampled) pattern.
    """
    if proj.lens is not None:
        M = pixel_to_texture_uv(proj, supersample) @ proj.K
        return {
            "type": "plasterbench_thinlens_projector",
            **{f"m{i}": float(v) for i, v in enumerate(M.ravel())},
            **{f"r{i}": float(v) for i, v in enumerate(proj.R.ravel())},
            **{f"c{i}": float(v) for i, v in enumerate(proj.C)},
            "lens_radius": float(proj.lens.aperture_radius),
            "focus_distance": float(proj.lens.focus_distance),
            "scale": float(brightness),
            "irradiance": {"type": "bitmap", "bitmap": mi.Bitmap(np.ascontiguousarray(texture, dtype=np.float32)),
                           "raw": True, "wrap_mode": "clamp", "filter_type": filter_type},
        }
    fov, to_uv = native_projection(proj, supersample)
    to_world = np.eye(4)
    to_world[:3, :3] = proj.R.T @ np.diag([-1.0, -1.0, 1.0])
    to_world[:3, 3] = proj.C
    return {
        "type": "projector",
        "fov": fov,
        "fov_axis": "x",
        "scale": float(brightness),
        "to_world": mi.ScalarTransform4f(to_world.tolist()),
        "irradiance": {"type": "bitmap", "bitmap": mi.Bitmap(np.ascontiguousarray(texture, dtype=np.float32)),
                       "raw": True, "wrap_mode": "clamp", "filter_type": filter_type,
                       "to_uv": mi.ScalarTransform3f(to_uv.tolist())},
    }


def set_projector_texture(mi, mi_scene, projector_id: str, texture: np.ndarray, cache: dict | None = None) -> None:
    """Replace the projector's texture in place (same size): no scene rebuild, no recompile.

    ``cache`` (owned by the caller, keyed by the scene) keeps ``mi.traverse``'s result, which
    costs about as much as the update itself.
    """
    if cache is None:
        params = mi.traverse(mi_scene)
    else:
        params = cache.get(id(mi_scene))
        if params is None:
            params = cache[id(mi_scene)] = mi.traverse(mi_scene)
    key = f"{projector_key(projector_id)}.irradiance.data"
    params[key] = mi.TensorXf(np.ascontiguousarray(texture, dtype=np.float32))
    params.update()


def build_scene(mi, dr, scene: cfg.Scene, geometry: list[Geometry], lights: list[str] | None = None,
                projector: tuple[str, PinholeCamera, np.ndarray] | None = None,
                objects: tuple[str, ...] | None = None, room: RoomTurn | None = None):
    """The Mitsuba scene of ``scene`` with the lights whose ids are in ``lights`` (all if None),
    ``projector`` = (id, calibrated projector, bordered texture) on, if given, and only the
    objects whose ids are in ``objects`` (all if None; keys keep the scene's object index).

    ``room``: a turntable step lit from the room (generator.cameras.acquisition.RoomTurn): the
    point lights, the static objects and (unless it follows the objects) the projector are
    placed where the orbit frame sees them at that step, X ↦ a + Q_kᵀ(X − a)."""
    register_pinhole_sensor(mi, dr)
    register_thinlens_projector(mi, dr)
    d: dict = {"type": "scene", "integrator": integrator_dict(scene, objects)}
    on = [light for light in scene.lights if lights is None or light.id in lights]
    if any(isinstance(light, cfg.AmbientLight) and not light.visible for light in on):
        d["integrator"]["hide_emitters"] = True  # only environment light is ever seen directly
    for i, (obj, geom) in enumerate(zip(scene.objects, geometry)):
        if objects is not None and obj.id not in objects:
            continue
        key = shape_key(i)
        bsdf = bsdf_dict(obj.material)
        medium = medium_dict(obj.material)
        turn = room if room is not None and obj.id in room.static else None
        if isinstance(geom, SphereGeometry):
            center = geom.center if turn is None else turn.point(geom.center)
            d[key] = {"type": "sphere", "center": center.tolist(), "radius": geom.radius, "bsdf": bsdf}
            if medium is not None:
                d[key]["interior"] = medium
        elif isinstance(geom, RectangleGeometry):
            to_world = geom.to_world if turn is None else turn.matrix() @ geom.to_world
            d[key] = {"type": "rectangle", "to_world": mi.ScalarTransform4f(to_world.tolist()), "bsdf": bsdf}
        else:
            vertices = None if turn is None else turn.point(np.asarray(geom.mesh.vertices, float))
            d[key] = _mesh_object(mi, dr, key, geom, mi.load_dict(bsdf), vertices,
                                  None if medium is None else mi.load_dict(medium))
    for light in scene.lights:
        if lights is not None and light.id not in lights:
            continue
        key = f"light_{light.id}"
        if isinstance(light, cfg.PointLight):
            position = light.position if room is None else room.point(light.position).tolist()
            d[key] = {"type": "point", "position": list(position), "intensity": _rgb(light.intensity)}
        elif isinstance(light, cfg.AmbientLight):
            d[key] = {"type": "constant", "radiance": _rgb(light.radiance)}
    if projector is not None:
        pid, proj, texture = projector
        if room is not None and room.projector:
            proj = room.pose(proj)
        p = next(p for p in scene.projectors if p.id == pid)
        d[projector_key(pid)] = projector_emitter(mi, proj, texture, p.brightness, supersample_factor(p.fill_factor),
                                                  p.filter)
    return mi.load_dict(d)


def load_sensor(mi, dr, camera: PinholeCamera, spp: int, sampler: str, use_builtin: bool | None = None):
    register_pinhole_sensor(mi, dr)
    return mi.load_dict(_materialise(mi, sensor_dict(camera, spp, sampler, use_builtin)))

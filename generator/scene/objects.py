"""The laboratory's objects and their (matte) materials: analytic shapes, tessellated solids,
mesh files and the texture-photogrammetry test articles.

Frozen dataclasses of the scene model; each shape is told apart by its ``shape`` field. Metres;
rotations are Euler angles in degrees. The meshes themselves are built by
:mod:`generator.scene.geometry` from :mod:`generator.scene.shapes`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from generator.errors import UserError, did_you_mean
from generator.scene.fields import (
    Color,
    Vec2,
    Vec3,
    check_file_reference,
    check_id,
    check_nonzero,
    check_positive,
    check_sections,
    check_unit_colour,
)

# Default knots of the angular-planes article: (fraction of the length, height in metres). One
# significant peak (50 mm at 45 % of the length) with lower shoulders on either side, as in the
# paper's third article (also the default of generator.scene.shapes.angular_planes_mesh).
DEFAULT_ANGULAR_PROFILE: tuple[Vec2, ...] = (
    (0.0, 0.030),
    (0.25, 0.038),
    (0.45, 0.050),
    (0.6, 0.034),
    (0.8, 0.040),
    (1.0, 0.030),
)

# Mesh file suffixes a MeshFile may name (generator.scene.shapes.load_mesh_file reads them).
SUPPORTED_MESH_SUFFIXES = (".obj", ".ply", ".stl")


# --------------------------------------------------------------------------------------------
# Materials


PLASTER_ALBEDO = 0.8


@dataclass(frozen=True)
class Material:
    """A matte material. ``plaster`` is white plaster, albedo 0.8 unless set.

    Lambertian by default. With ``mean_free_path_mm`` it scatters below the surface, as gypsum
    does: a homogeneous isotropic medium behind an index-matched boundary, whose single-
    scattering albedo is chosen so that the surface reflects ``albedo`` of normally incident
    light (generator.scene.subsurface; docs/conventions.md, Subsurface scattering).
    """

    type: Literal["plaster", "diffuse"] = "plaster"
    # Diffuse reflectance: one number (grey) or [r, g, b], each within [0, 1] (below 1 with
    # subsurface scattering: a medium that absorbs nothing would need infinitely many bounces).
    albedo: Color | None = PLASTER_ALBEDO
    # Reduced mean free path ℓ' = 1/σt' of subsurface scattering in millimetres; omitted: none
    # (a Lambertian surface). The object must be closed (not a plane).
    mean_free_path_mm: float | None = None
    # How the subsurface light is rendered (with mean_free_path_mm; filled in as diffusion):
    # "diffusion", the dipole's kernel over a Lambertian render (no Monte-Carlo noise; a grey
    # albedo), or "volumetric", random walks in a medium (exact transport, noisy: needs many spp).
    subsurface_model: Literal["diffusion", "volumetric"] | None = None

    @classmethod
    def _coerce(cls, value: Any) -> Any:
        # `material: plaster` is shorthand for `material: {type: plaster}`.
        if isinstance(value, str):
            if value not in ("plaster", "diffuse"):
                raise UserError(
                    f"expected 'plaster' or a mapping {{type: diffuse, albedo: ...}}, got {value!r}"
                    + did_you_mean(value, ["plaster", "diffuse"])
                )
            value = {"type": value}
        if isinstance(value, dict) and value.get("type") == "diffuse" and "albedo" not in value:
            raise UserError("a diffuse material needs an albedo (a number or [r, g, b] in [0, 1])")
        if isinstance(value, dict) and value.get("type", "plaster") == "plaster" and "albedo" not in value:
            value = {**value, "albedo": PLASTER_ALBEDO}  # filled in, so the resolved scene shows it
        if isinstance(value, dict) and value.get("mean_free_path_mm") is not None and "subsurface_model" not in value:
            value = {**value, "subsurface_model": "diffusion"}
        return value

    def _check(self, fail) -> None:
        if self.albedo is not None:
            check_unit_colour(fail, "albedo", self.albedo)
        check_positive(fail, "mean_free_path_mm", self.mean_free_path_mm)
        if self.mean_free_path_mm is not None and max(self.rgb) >= 1:
            fail("albedo", f"a subsurface material needs an albedo below 1 (some absorption), got {self.albedo}")
        if self.subsurface_model is not None and self.mean_free_path_mm is None:
            fail("subsurface_model", f"{self.subsurface_model!r} needs mean_free_path_mm (how far light travels "
                 "below the surface); without it the surface is Lambertian")
        if self.subsurface_model == "diffusion" and self.mean_free_path_mm is not None and not self.is_grey:
            fail("subsurface_model", f"diffusion blurs with one kernel per object and needs a grey albedo, got "
                 f"{list(self.rgb)}: give one number, or subsurface_model: volumetric for a coloured material")

    @property
    def subsurface(self) -> bool:
        """Whether light scatters below the surface (``mean_free_path_mm`` is set)."""
        return self.mean_free_path_mm is not None

    @property
    def volumetric(self) -> bool:
        """Subsurface light rendered as random walks in an interior medium (volpath)."""
        return self.subsurface and self.subsurface_model == "volumetric"

    @property
    def diffusion(self) -> bool:
        """Subsurface light as the dipole's kernel over a Lambertian render (generator.render.subsurface)."""
        return self.subsurface and self.subsurface_model != "volumetric"

    @property
    def rgb(self) -> Vec3:
        """Diffuse reflectance as (r, g, b)."""
        a = PLASTER_ALBEDO if self.albedo is None else self.albedo
        return a if isinstance(a, tuple) else (a, a, a)

    @property
    def is_grey(self) -> bool:
        r, g, b = self.rgb
        return r == g == b


PLASTER = Material()


# --------------------------------------------------------------------------------------------
# Objects


@dataclass(frozen=True, kw_only=True)
class _Object:
    # Unique object id (letters, digits, '_', '-', '.').
    id: str
    material: Material = PLASTER

    def _check(self, fail) -> None:
        check_id(fail, self.id)


@dataclass(frozen=True, kw_only=True)
class Sphere(_Object):
    """An exact (analytic) sphere."""

    shape: Literal["sphere"]
    center: Vec3
    radius: float

    def _check(self, fail) -> None:
        super()._check(fail)
        check_positive(fail, "radius", self.radius)


@dataclass(frozen=True, kw_only=True)
class Plane(_Object):
    """A rectangle of ``size`` (along its local x, y) centred at ``center``, facing ``normal``.

    Its local x axis is world x projected into the plane (world y if the normal is along x),
    turned by ``rotation`` degrees about the normal.
    """

    shape: Literal["plane"]
    center: Vec3
    normal: Vec3 = (0.0, 0.0, 1.0)
    size: Vec2 = (1.0, 1.0)
    rotation: float = 0.0

    def _check(self, fail) -> None:
        super()._check(fail)
        if self.material.subsurface:
            fail("material.mean_free_path_mm", "a plane has no inside for light to scatter in: give the object "
                 "a thickness (shape: box) or leave mean_free_path_mm out")
        check_nonzero(fail, "normal", self.normal)
        if any(not s > 0 for s in self.size):
            fail("size", f"both sides must be > 0, got {list(self.size)}")


@dataclass(frozen=True, kw_only=True)
class _Placed(_Object):
    # Euler angles in degrees, extrinsic x then y then z: R = Rz·Ry·Rx.
    rotation: Vec3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True, kw_only=True)
class Box(_Placed):
    """An axis-aligned box of ``size`` centred at ``center`` (then rotated)."""

    shape: Literal["box"]
    center: Vec3
    size: Vec3

    def _check(self, fail) -> None:
        super()._check(fail)
        if any(not s > 0 for s in self.size):
            fail("size", f"all sides must be > 0, got {list(self.size)}")


@dataclass(frozen=True, kw_only=True)
class Cylinder(_Placed):
    """A capped cylinder, axis along local z, ``center`` at the middle of the axis."""

    shape: Literal["cylinder"]
    center: Vec3
    radius: float
    height: float
    sections: int = 128

    def _check(self, fail) -> None:
        super()._check(fail)
        check_positive(fail, "radius", self.radius)
        check_positive(fail, "height", self.height)
        check_sections(fail, self.sections)


@dataclass(frozen=True, kw_only=True)
class Cone(_Placed):
    """A cone with its base disc at ``center`` and its apex ``height`` above along local z."""

    shape: Literal["cone"]
    center: Vec3
    radius: float
    height: float
    sections: int = 128

    def _check(self, fail) -> None:
        super()._check(fail)
        check_positive(fail, "radius", self.radius)
        check_positive(fail, "height", self.height)
        check_sections(fail, self.sections)


@dataclass(frozen=True, kw_only=True)
class Torus(_Placed):
    """A torus centred at ``center`` lying in the local xy-plane."""

    shape: Literal["torus"]
    center: Vec3
    major_radius: float
    minor_radius: float
    sections: int = 128

    def _check(self, fail) -> None:
        super()._check(fail)
        check_positive(fail, "major_radius", self.major_radius)
        check_positive(fail, "minor_radius", self.minor_radius)
        if not self.minor_radius < self.major_radius:
            fail("minor_radius", f"must be < major_radius ({self.major_radius}), got {self.minor_radius}")
        check_sections(fail, self.sections)


@dataclass(frozen=True, kw_only=True)
class MeshFile(_Placed):
    """A mesh file (OBJ, PLY, STL) placed by ``position``, ``rotation``, ``scale``.

    ``file`` is relative to the scene file. The triangles are the ground truth.
    """

    shape: Literal["mesh"]
    file: str
    position: Vec3 = (0.0, 0.0, 0.0)
    scale: float | Vec3 = 1.0

    def _check(self, fail) -> None:
        super()._check(fail)
        scales = self.scale if isinstance(self.scale, tuple) else (self.scale,)
        if any(s == 0 for s in scales):
            fail("scale", f"must be non-zero, got {self.scale}")
        check_file_reference(fail, "file", self.file)
        if Path(self.file).suffix.lower() not in SUPPORTED_MESH_SUFFIXES:
            fail("file", f"expected an .obj, .ply or .stl file, got {self.file!r}")


@dataclass(frozen=True)
class Layers:
    """3-D-print layer lines on an article's top: horizontal layers of ``height_mm`` from the
    bottom face, each riser spread over ``edge_mm`` horizontally (default half the layer height).
    The model is in :mod:`generator.scene.shapes.finish` and docs/conventions.md."""

    height_mm: float
    edge_mm: float | None = None

    @classmethod
    def _coerce(cls, value: Any) -> Any:
        # Fill the default edge (half the layer height) in, so the resolved scene shows it.
        if isinstance(value, dict) and value.get("edge_mm") is None:
            t = value.get("height_mm")
            if isinstance(t, (int, float)) and not isinstance(t, bool):
                value = {**value, "edge_mm": t / 2}
        return value

    def _check(self, fail) -> None:
        check_positive(fail, "height_mm", self.height_mm)
        check_positive(fail, "edge_mm", self.edge_mm)


@dataclass(frozen=True)
class Roughness:
    """Micro-roughness of an article's top: a seeded Gaussian random height profile along x, RMS
    ``rms_um`` micrometres, Gaussian autocorrelation of length ``correlation_mm``."""

    rms_um: float
    correlation_mm: float
    seed: int = 0

    def _check(self, fail) -> None:
        if not self.rms_um >= 0:
            fail("rms_um", f"must be >= 0, got {self.rms_um}")
        check_positive(fail, "correlation_mm", self.correlation_mm)
        if self.seed < 0:
            fail("seed", f"must be >= 0, got {self.seed}")


@dataclass(frozen=True, kw_only=True)
class _Article(_Placed):
    # The footprint centre of the block's bottom face, in world coordinates.
    position: Vec3 = (0.0, 0.0, 0.0)
    # Block length (along local x) and width (along local y), metres.
    length: float = 0.114
    width: float = 0.038
    # The surface as made (off unless given): print layer lines and micro-roughness of the top.
    layers: Layers | None = None
    roughness: Roughness | None = None

    def _check(self, fail) -> None:
        super()._check(fail)
        check_positive(fail, "length", self.length)
        check_positive(fail, "width", self.width)

    @property
    def finish(self) -> dict[str, Any]:
        """``layers`` and ``roughness`` as the mesh builders take them (metres; None when off)."""
        lay, rough = self.layers, self.roughness
        return {
            "layers": None if lay is None else {"height": lay.height_mm * 1e-3,
                                                "edge": (lay.edge_mm or lay.height_mm / 2) * 1e-3},
            "roughness": None if rough is None else {"rms": rough.rms_um * 1e-6,
                                                     "correlation": rough.correlation_mm * 1e-3,
                                                     "seed": rough.seed},
        }


@dataclass(frozen=True, kw_only=True)
class GentleSine(_Article):
    """Test article (a) of the texture-photogrammetry accuracy study: a gentle sine block."""

    shape: Literal["gentle_sine"]
    base_height: float = 0.030
    # Peak-to-peak amplitude of the top surface, metres.
    amplitude: float = 0.010
    # Number of sine periods along the length.
    periods: float = 1.0
    samples: int = 256

    def _check(self, fail) -> None:
        super()._check(fail)
        check_positive(fail, "base_height", self.base_height)
        check_positive(fail, "amplitude", self.amplitude)
        check_positive(fail, "periods", self.periods)
        if self.samples < 8:
            fail("samples", f"must be >= 8, got {self.samples}")


@dataclass(frozen=True, kw_only=True)
class ProtrudingSine(_Article):
    """Test article (c): a protruding sine, peak-to-peak amplitude half the period by default."""

    shape: Literal["protruding_sine"]
    base_height: float = 0.025
    period: float = 0.050
    # Peak-to-peak amplitude; default period / 2 as in the study.
    amplitude: float | None = None
    samples: int = 512

    @classmethod
    def _coerce(cls, value: Any) -> Any:
        # Fill the default amplitude (half the period) in, so the resolved scene shows it.
        if isinstance(value, dict) and value.get("amplitude") is None:
            period = value.get("period", 0.050)
            if isinstance(period, (int, float)) and not isinstance(period, bool):
                value = {**value, "amplitude": period / 2}
        return value

    def _check(self, fail) -> None:
        super()._check(fail)
        check_positive(fail, "base_height", self.base_height)
        check_positive(fail, "period", self.period)
        check_positive(fail, "amplitude", self.amplitude)
        if self.samples < 8:
            fail("samples", f"must be >= 8, got {self.samples}")


@dataclass(frozen=True, kw_only=True)
class AngularPlanes(_Article):
    """Test article (b): a block of angular planes with one significant peak."""

    shape: Literal["angular_planes"]
    # Knots of the piecewise-planar top: (fraction of the length 0..1, height in metres).
    profile: tuple[Vec2, ...] = DEFAULT_ANGULAR_PROFILE

    def _check(self, fail) -> None:
        super()._check(fail)
        xs = [p[0] for p in self.profile]
        if len(xs) < 2 or xs[0] != 0.0 or xs[-1] != 1.0 or any(b <= a for a, b in zip(xs, xs[1:])):
            fail("profile", f"fractions must increase strictly from 0 to 1, got {xs}")
        if any(not p[1] > 0 for p in self.profile):
            fail("profile", f"heights must be > 0, got {[p[1] for p in self.profile]}")


Object = Sphere | Plane | Box | Cylinder | Cone | Torus | MeshFile | GentleSine | ProtrudingSine | AngularPlanes

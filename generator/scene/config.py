"""Scene description, schema version 1: load YAML, fill defaults, validate → typed Scene model.

The model is a tree of frozen dataclasses; it knows nothing of the renderer. Every field has
a docstring-like comment; the reference with examples is ``docs/scene-schema.md``.

Units: metres, degrees for rotations, pixels for intrinsics. Frames: world right-handed, z up;
camera x right, y down, z forward (OpenCV).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml

from generator.errors import UserError, did_you_mean
from generator.scene.schema import parse_dataclass, to_plain
from generator.sensor.model import IDEAL_SENSOR, SensorConfig

SCHEMA_VERSION = 1

Vec3 = tuple[float, float, float]
Vec2 = tuple[float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]
Mat4 = tuple[
    tuple[float, float, float, float],
    tuple[float, float, float, float],
    tuple[float, float, float, float],
    tuple[float, float, float, float],
]
Color = float | Vec3

_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")


def _check_id(fail, value: str) -> None:
    # Ids become file names (cameras/<id>.json): keep them to a safe alphabet.
    if not _ID.match(value) or value in (".", ".."):
        fail("id", f"expected letters, digits, '_', '-', '.' (max 64, not starting with a symbol), got {value!r}")


def _positive(fail, key: str, value: float | int | None) -> None:
    if value is not None and not value > 0:
        fail(key, f"must be > 0, got {value}")


def _unit_colour(fail, key: str, value: Color) -> None:
    values = value if isinstance(value, tuple) else (value,)
    if any(v < 0 or v > 1 for v in values):
        fail(key, f"must be within [0, 1], got {value}")


def _nonnegative_colour(fail, key: str, value: Color) -> None:
    values = value if isinstance(value, tuple) else (value,)
    if any(v < 0 for v in values):
        fail(key, f"must be >= 0, got {value}")


def _nonzero(fail, key: str, vector: tuple[float, ...]) -> None:
    if math.sqrt(sum(v * v for v in vector)) < 1e-12:
        fail(key, f"must be a non-zero vector, got {list(vector)}")


def _check_sensor(fail, sensor) -> None:
    """Cross-checks of a sensor section (the sensor's own checks run when it is parsed)."""


# --------------------------------------------------------------------------------------------
# Materials


PLASTER_ALBEDO = 0.8


@dataclass(frozen=True)
class Material:
    """A matte (Lambertian) material. ``plaster`` is white plaster, albedo 0.8 unless set."""

    type: Literal["plaster", "diffuse"] = "plaster"
    # Diffuse reflectance: one number (grey) or [r, g, b], each within [0, 1].
    albedo: Color | None = PLASTER_ALBEDO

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
        return value

    def _check(self, fail) -> None:
        if self.albedo is not None:
            _unit_colour(fail, "albedo", self.albedo)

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
        _check_id(fail, self.id)


@dataclass(frozen=True, kw_only=True)
class Sphere(_Object):
    """An exact (analytic) sphere."""

    shape: Literal["sphere"]
    center: Vec3
    radius: float

    def _check(self, fail) -> None:
        super()._check(fail)
        _positive(fail, "radius", self.radius)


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
        _nonzero(fail, "normal", self.normal)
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
        _positive(fail, "radius", self.radius)
        _positive(fail, "height", self.height)
        if self.sections < 3:
            fail("sections", f"must be >= 3, got {self.sections}")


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
        _positive(fail, "radius", self.radius)
        _positive(fail, "height", self.height)
        if self.sections < 3:
            fail("sections", f"must be >= 3, got {self.sections}")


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
        _positive(fail, "major_radius", self.major_radius)
        _positive(fail, "minor_radius", self.minor_radius)
        if not self.minor_radius < self.major_radius:
            fail("minor_radius", f"must be < major_radius ({self.major_radius}), got {self.minor_radius}")
        if self.sections < 3:
            fail("sections", f"must be >= 3, got {self.sections}")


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
        if Path(self.file).suffix.lower() not in (".obj", ".ply", ".stl"):
            fail("file", f"expected an .obj, .ply or .stl file, got {self.file!r}")


@dataclass(frozen=True, kw_only=True)
class _Article(_Placed):
    # The footprint centre of the block's bottom face, in world coordinates.
    position: Vec3 = (0.0, 0.0, 0.0)
    # Block length (along local x) and width (along local y), metres.
    length: float = 0.114
    width: float = 0.038

    def _check(self, fail) -> None:
        super()._check(fail)
        _positive(fail, "length", self.length)
        _positive(fail, "width", self.width)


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
        _positive(fail, "base_height", self.base_height)
        _positive(fail, "amplitude", self.amplitude)
        _positive(fail, "periods", self.periods)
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
        _positive(fail, "base_height", self.base_height)
        _positive(fail, "period", self.period)
        _positive(fail, "amplitude", self.amplitude)
        if self.samples < 8:
            fail("samples", f"must be >= 8, got {self.samples}")


@dataclass(frozen=True, kw_only=True)
class AngularPlanes(_Article):
    """Test article (b): a block of angular planes with one significant peak."""

    shape: Literal["angular_planes"]
    # Knots of the piecewise-planar top: (fraction of the length 0..1, height in metres).
    profile: tuple[Vec2, ...] = ((0.0, 0.030), (0.25, 0.038), (0.45, 0.050), (0.6, 0.034), (0.8, 0.040), (1.0, 0.030))

    def _check(self, fail) -> None:
        super()._check(fail)
        xs = [p[0] for p in self.profile]
        if len(xs) < 2 or xs[0] != 0.0 or xs[-1] != 1.0 or any(b <= a for a, b in zip(xs, xs[1:])):
            fail("profile", f"fractions must increase strictly from 0 to 1, got {xs}")
        if any(not p[1] > 0 for p in self.profile):
            fail("profile", f"heights must be > 0, got {[p[1] for p in self.profile]}")


Object = Sphere | Plane | Box | Cylinder | Cone | Torus | MeshFile | GentleSine | ProtrudingSine | AngularPlanes


# --------------------------------------------------------------------------------------------
# Lights


@dataclass(frozen=True, kw_only=True)
class PointLight:
    """An isotropic point light; ``intensity`` in W/sr (one number or [r, g, b])."""

    id: str
    type: Literal["point"]
    position: Vec3
    intensity: Color

    def _check(self, fail) -> None:
        _check_id(fail, self.id)
        _nonnegative_colour(fail, "intensity", self.intensity)


@dataclass(frozen=True, kw_only=True)
class AmbientLight:
    """Uniform light from every direction; ``radiance`` in W/(m²·sr).

    ``visible``: the background (where no object is) shows the light's radiance; false gives a
    black background (a dark laboratory) while the light still lights the objects.
    """

    id: str
    type: Literal["ambient"]
    radiance: Color
    visible: bool = True

    def _check(self, fail) -> None:
        _check_id(fail, self.id)
        _nonnegative_colour(fail, "radiance", self.radiance)


Light = PointLight | AmbientLight


# --------------------------------------------------------------------------------------------
# Cameras


@dataclass(frozen=True, kw_only=True)
class Intrinsics:
    """Pinhole intrinsics in OpenCV pixels ((0, 0) = centre of the top-left pixel).

    Give exactly one form: ``fx, fy, cx, cy`` (+ ``skew``) with ``width, height``; or a 3×3
    ``K`` with ``width, height``; or a named ``preset`` (see ``plasterbench presets``).
    After loading, every camera holds the explicit form.
    """

    preset: str | None = None
    width: int | None = None
    height: int | None = None
    fx: float | None = None
    fy: float | None = None
    cx: float | None = None
    cy: float | None = None
    skew: float | None = None
    K: Mat3 | None = None

    def _check(self, fail) -> None:
        from generator.cameras.camera import CAMERA_PRESETS

        explicit = [k for k in ("fx", "fy", "cx", "cy") if getattr(self, k) is not None]
        forms = sum([self.preset is not None, self.K is not None, bool(explicit)])
        if forms != 1:
            fail(None, "give exactly one of: preset; K (with width, height); fx, fy, cx, cy (with width, height)")
        if self.preset is not None:
            if self.preset not in CAMERA_PRESETS:
                fail("preset", f"unknown camera preset {self.preset!r}{did_you_mean(self.preset, CAMERA_PRESETS)};"
                     f" known: {', '.join(CAMERA_PRESETS)}")
            extra = [k for k in ("width", "height", "skew") if getattr(self, k) is not None]
            if extra:
                fail(extra[0], "a preset fixes the whole K and size; leave this out or give explicit intrinsics")
            return
        for key in ("width", "height"):
            value = getattr(self, key)
            if value is None:
                fail(None, f"missing required key '{key}' (an integer number of pixels)")
            if not 1 <= value <= 65536:
                fail(key, f"must be within 1..65536 pixels, got {value}")
        if self.K is not None:
            K = np.array(self.K, dtype=float)
            if self.skew is not None:
                fail("skew", "with K, give the skew as K[0][1]")
            if not (K[2] == [0, 0, 1]).all() or K[1, 0] != 0:
                fail("K", f"expected an upper-triangular K with last row [0, 0, 1], got {K.tolist()}")
            if not (K[0, 0] > 0 and K[1, 1] > 0):
                fail("K", f"focal lengths K[0][0], K[1][1] must be > 0, got {K[0, 0]}, {K[1, 1]}")
            return
        missing = [k for k in ("fx", "fy", "cx", "cy") if getattr(self, k) is None]
        if missing:
            fail(None, f"missing required key '{missing[0]}' (pixels)")
        _positive(fail, "fx", self.fx)
        _positive(fail, "fy", self.fy)

    def explicit(self) -> Intrinsics:
        """The same intrinsics in the explicit form (width, height, fx, fy, cx, cy, skew)."""
        from generator.cameras.camera import CAMERA_PRESETS

        if self.preset is not None:
            return CAMERA_PRESETS[self.preset]
        if self.K is not None:
            K = self.K
            return Intrinsics(width=self.width, height=self.height, fx=K[0][0], fy=K[1][1],
                              cx=K[0][2], cy=K[1][2], skew=K[0][1])
        return replace(self, skew=self.skew or 0.0)

    @property
    def matrix(self) -> np.ndarray:
        """K : (3, 3) float64, OpenCV pixels."""
        e = self.explicit()
        return np.array([[e.fx, e.skew, e.cx], [0.0, e.fy, e.cy], [0.0, 0.0, 1.0]])


@dataclass(frozen=True, kw_only=True)
class Pose:
    """Where a camera is and where it looks. Give exactly one form:

    - ``position`` + ``look_at`` (+ ``up``, default world z);
    - ``R`` (world→camera rotation) + ``t`` (so that X_cam = R·X_world + t);
    - ``R`` + ``position`` (the centre C; t = −R·C);
    - ``matrix``: the 4×4 world→camera transform [[R, t], [0, 0, 0, 1]].
    """

    position: Vec3 | None = None
    look_at: Vec3 | None = None
    up: Vec3 | None = None
    R: Mat3 | None = None
    t: Vec3 | None = None
    matrix: Mat4 | None = None

    def _check(self, fail) -> None:
        if self.look_at is not None:
            if self.position is None:
                fail(None, "look_at needs a position")
            if self.R is not None or self.t is not None or self.matrix is not None:
                fail(None, "give either position + look_at (+ up), or R + t, or R + position, or matrix")
            view = np.subtract(self.look_at, self.position)
            if np.linalg.norm(view) < 1e-9:
                fail("look_at", f"must differ from position, got {list(self.look_at)} for both")
            up = np.array(self.up if self.up is not None else (0.0, 0.0, 1.0))
            if np.linalg.norm(up) < 1e-12:
                fail("up", f"must be a non-zero vector, got {up.tolist()}")
            sin = np.linalg.norm(np.cross(view / np.linalg.norm(view), up / np.linalg.norm(up)))
            if sin < 1e-6:
                fail("up", f"must not be parallel to the viewing direction {np.round(view, 6).tolist()}")
            return
        if self.up is not None:
            fail("up", "up is only used with look_at")
        if self.matrix is not None:
            if self.R is not None or self.t is not None or self.position is not None:
                fail("matrix", "give either matrix alone, or R + t, or R + position, or position + look_at")
            M = np.array(self.matrix)
            if not np.allclose(M[3], [0, 0, 0, 1], atol=1e-12):
                fail("matrix", f"last row must be [0, 0, 0, 1], got {M[3].tolist()}")
            _check_rotation(fail, "matrix", M[:3, :3])
            return
        if self.R is None:
            fail(None, "give position + look_at (+ up), or R + t, or R + position, or matrix")
        if (self.t is None) == (self.position is None):
            fail("R", "give R with exactly one of t or position")
        _check_rotation(fail, "R", np.array(self.R))

    def world_to_camera(self) -> tuple[np.ndarray, np.ndarray]:
        """(R, C): R (3, 3) float64 world→camera rotation, C (3,) float64 camera centre, world."""
        if self.look_at is not None:
            C = np.array(self.position, dtype=float)
            z = np.subtract(self.look_at, C)
            z /= np.linalg.norm(z)
            up = np.array(self.up if self.up is not None else (0.0, 0.0, 1.0), dtype=float)
            x = np.cross(z, up)  # image right
            x /= np.linalg.norm(x)
            y = np.cross(z, x)  # image down
            return np.stack([x, y, z]), C
        if self.matrix is not None:
            M = np.array(self.matrix, dtype=float)
            R, t = M[:3, :3], M[:3, 3]
            return R, -R.T @ t
        R = np.array(self.R, dtype=float)
        if self.t is not None:
            return R, -R.T @ np.array(self.t, dtype=float)
        return R, np.array(self.position, dtype=float)


def _check_rotation(fail, key: str, R: np.ndarray) -> None:
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
        fail(key, f"the rotation must be orthonormal with determinant +1 (tolerance 1e-6), got {R.tolist()}")


@dataclass(frozen=True, kw_only=True)
class LensConfig:
    """A thin lens: defocus blur around the pinhole model the intrinsics define.

    Give the aperture as ``f_number`` or ``aperture_mm`` (diameter). ``focus_distance`` is the
    sharp plane's camera z (metres), as in Mitsuba's thinlens.
    """

    focal_mm: float
    focus_distance: float
    pixel_pitch_um: float
    f_number: float | None = None
    aperture_mm: float | None = None

    def _check(self, fail) -> None:
        _positive(fail, "focal_mm", self.focal_mm)
        _positive(fail, "pixel_pitch_um", self.pixel_pitch_um)
        if (self.f_number is None) == (self.aperture_mm is None):
            fail(None, "give exactly one of f_number or aperture_mm")
        _positive(fail, "f_number", self.f_number)
        _positive(fail, "aperture_mm", self.aperture_mm)
        if not self.focus_distance > self.focal_mm * 1e-3:
            fail("focus_distance", f"must exceed the focal length ({self.focal_mm} mm), got {self.focus_distance} m")

    @property
    def resolved_f_number(self) -> float:
        return self.f_number if self.f_number is not None else self.focal_mm / self.aperture_mm


@dataclass(frozen=True, kw_only=True)
class CameraConfig:
    """A camera: id, intrinsics and pose, an optional thin lens (defocus) and its sensor
    (exposure, noise, bit depth, mosaic, encoding; default: the ideal sensor)."""

    id: str
    intrinsics: Intrinsics
    pose: Pose
    lens: LensConfig | None = None
    sensor: SensorConfig = IDEAL_SENSOR

    def _check(self, fail) -> None:
        _check_id(fail, self.id)
        _check_sensor(fail, self.sensor)


@dataclass(frozen=True, kw_only=True)
class ProjectorConfig:
    """An LCD texture projector: intrinsics and pose like a camera, a pattern and a brightness.

    ``brightness`` is Mitsuba's projector ``scale``: a white texel gives irradiance
    π·brightness W/m² on a surface 1 m away, perpendicular to the projector's axis, falling
    off as 1/z² along the axis (../shared/MITSUBA.md).
    """

    id: str
    intrinsics: Intrinsics
    pose: Pose
    # A named pattern (patterns/NAME.yaml) or an image file (PNG/EXR) relative to the scene file.
    pattern: str = "blank"
    brightness: float = 1.0
    # Fraction of each LCD pixel's area that emits (the dark raster between pixels); 1 = none.
    fill_factor: float = 1.0
    # Texel lookup: nearest is an LCD's square pixels; bilinear smooths them.
    filter: Literal["nearest", "bilinear"] = "nearest"

    def _check(self, fail) -> None:
        _check_id(fail, self.id)
        if not self.brightness >= 0:
            fail("brightness", f"must be >= 0, got {self.brightness}")
        if not 0 < self.fill_factor <= 1:
            fail("fill_factor", f"must be within (0, 1], got {self.fill_factor}")
        if not self.pattern:
            fail("pattern", "expected a pattern name or an image path, got an empty string")


@dataclass(frozen=True, kw_only=True)
class ShotConfig:
    """A group of shots: every camera (or those listed) under one lighting condition.

    With a projector whose pattern is a sequence (Gray code, phase shift), the group expands
    to one shot per pattern frame; shot ids are ``<camera>__<frame id>``.
    """

    id: str
    # Light ids that are on; omitted: every light of the scene; []: none.
    lights: tuple[str, ...] | None = None
    # The projector that is on (its id); omitted or null: projector off.
    projector: str | None = None
    # Overrides the projector's pattern for this group.
    pattern: str | None = None
    # Several patterns one after the other (e.g. the 23 textures of a stereo sequence).
    patterns: tuple[str, ...] | None = None
    # Camera ids; omitted: every camera (of the scene's `cameras`, or of the block).
    cameras: tuple[str, ...] | None = None

    def _check(self, fail) -> None:
        _check_id(fail, self.id)
        if (self.pattern is not None or self.patterns is not None) and self.projector is None:
            fail("pattern" if self.pattern is not None else "patterns",
                 "a pattern needs a projector: add projector: <id>")
        if self.pattern is not None and self.patterns is not None:
            fail("patterns", "give pattern or patterns, not both")
        if self.patterns is not None and not self.patterns:
            fail("patterns", "expected at least one pattern name")
        if self.cameras is not None and not self.cameras:
            fail("cameras", "expected at least one camera id (leave cameras out for every camera)")


# --------------------------------------------------------------------------------------------
# Acquisition blocks: camera networks that expand into cameras and shots


@dataclass(frozen=True, kw_only=True)
class _Block:
    # Block id; its cameras are named <id>_<nn> (or <id>_left / _center / _top for a triplet).
    id: str
    # Intrinsics of the block's cameras (distance_sweep and panorama_steps derive them from
    # focal_mm, pixel_pitch_um and resolution instead).
    intrinsics: Intrinsics | None = None
    # Lighting conditions of the block's shots (ids <camera>__<frame or group id>); omitted:
    # every light and the first projector on, as for the scene's own cameras.
    shots: tuple[ShotConfig, ...] | None = None
    # Write the table of all camera pairs (camera angle, base-to-height ratios) of the block.
    pairs: bool = False
    # The sensor of the block's cameras (default: the ideal sensor).
    sensor: SensorConfig = IDEAL_SENSOR

    def _check(self, fail) -> None:
        _check_id(fail, self.id)
        _check_sensor(fail, self.sensor)
        for i, shot in enumerate(self.shots or ()):
            if shot.cameras is not None:
                fail(f"shots[{i}].cameras", "a block's shots apply to all its cameras; leave cameras out")
        derives = isinstance(self, (DistanceSweepBlock, PanoramaBlock))
        if self.intrinsics is None and not derives:
            fail(None, "missing required key 'intrinsics' (a mapping)")
        if self.intrinsics is not None and derives:
            fail("intrinsics", "this block derives K from focal_mm, pixel_pitch_um and resolution; leave it out")


@dataclass(frozen=True, kw_only=True)
class StationsBlock(_Block):
    """An explicit list of poses: the robot arm's stations."""

    type: Literal["stations"]
    poses: tuple[Pose, ...]

    def _check(self, fail) -> None:
        super()._check(fail)
        if not self.poses:
            fail("poses", "expected at least one pose")


@dataclass(frozen=True, kw_only=True)
class LinearBlock(_Block):
    """``count`` stations on a line, ``step`` metres apart, all with the orientation of ``start``."""

    type: Literal["linear"]
    start: Pose
    step: float
    count: int = 11
    # Direction of travel (world); omitted: the first camera's x axis (image right).
    direction: Vec3 | None = None

    def _check(self, fail) -> None:
        super()._check(fail)
        _positive(fail, "step", self.step)
        if not 1 <= self.count <= 10000:
            fail("count", f"must be within 1..10000, got {self.count}")
        if self.direction is not None:
            _nonzero(fail, "direction", self.direction)


@dataclass(frozen=True, kw_only=True)
class TripletBlock(_Block):
    """A stereo triplet: left, center and top cameras; ``baselines`` = (left–center, center–top).

    The left camera stands ``baselines[0]`` along −x of the center camera, the top camera
    ``baselines[1]`` along −y (image up). Convergent: all three look at ``center.look_at``.
    Rectified pairs (left, center) and (center, top) are written with disparity truth.
    """

    type: Literal["triplet"]
    center: Pose
    baselines: Vec2 = (0.10, 0.10)
    convergent: bool = True

    def _check(self, fail) -> None:
        super()._check(fail)
        if self.sensor.distortion is not None:
            fail("sensor.distortion", "rectification needs pinhole images: a triplet takes no lens distortion")
        if any(not b > 0 for b in self.baselines):
            fail("baselines", f"both baselines must be > 0, got {list(self.baselines)}")
        if self.convergent and self.center.look_at is None:
            fail("center", "a convergent triplet needs center given as position + look_at")


@dataclass(frozen=True, kw_only=True)
class TurntableBlock(_Block):
    """The objects turn on a turntable in ``steps`` steps of ``step_deg`` before a fixed camera.

    Rendered as the equivalent camera orbit (exact when all light turns with the objects or
    is ambient): camera k has R_k = R·Q_k, C_k = a + Q_kᵀ(C − a), Q_k the rotation by k·step
    about ``axis`` through ``axis_point``.
    """

    type: Literal["turntable"]
    camera: Pose
    axis_point: Vec3 = (0.0, 0.0, 0.0)
    axis: Vec3 = (0.0, 0.0, 1.0)
    steps: int = 40
    step_deg: float = 9.0
    # Object ids on the turntable; only they are in the turntable's images. Omitted: all.
    objects: tuple[str, ...] | None = None
    # The projector turns with the objects (texture on the turntable, as the benchmark wished).
    projector_follows: bool = False

    def _check(self, fail) -> None:
        super()._check(fail)
        _nonzero(fail, "axis", self.axis)
        if not 1 <= self.steps <= 3600:
            fail("steps", f"must be within 1..3600, got {self.steps}")


@dataclass(frozen=True, kw_only=True)
class PhotometricBlock(_Block):
    """One image per point light from one camera, projector off (photometric stereo)."""

    type: Literal["photometric"]
    pose: Pose
    # Point-light ids, one image each; omitted: every point light of the scene.
    lights: tuple[str, ...] | None = None
    # Ambient light ids kept on in every image (default none: pure point-light images).
    ambient: tuple[str, ...] = ()

    def _check(self, fail) -> None:
        super()._check(fail)
        if self.shots is not None:
            fail("shots", "a photometric block makes one shot per light; leave shots out")


@dataclass(frozen=True, kw_only=True)
class BaselineSweepBlock(_Block):
    """A base station and partners at a list of baselines (or intersection angles at ``target``).

    ``path: circle`` keeps the base's distance to the target (the chord is the baseline; the
    acquisition-guideline paper's images were taken "in a circular shape around the object");
    ``line`` moves the partner along the base camera's x (or image-up) axis.
    """

    type: Literal["baseline_sweep"]
    base: Pose
    # The point the pair geometry refers to; omitted: base.look_at.
    target: Vec3 | None = None
    baselines: tuple[float, ...] | None = None
    angles_deg: tuple[float, ...] | None = None
    axis: Literal["horizontal", "vertical"] = "horizontal"
    path: Literal["circle", "line"] = "circle"
    # Expected disparity precision for the sigma_Z column, pixels.
    sigma_d_px: float = 1 / 3

    def _check(self, fail) -> None:
        super()._check(fail)
        if (self.baselines is None) == (self.angles_deg is None):
            fail(None, "give exactly one of baselines (metres) or angles_deg")
        values = self.baselines or self.angles_deg or ()
        if not values or any(v == 0 for v in values):
            fail("baselines" if self.baselines is not None else "angles_deg", f"expected non-zero values, got {list(values)}")
        if self.target is None and self.base.look_at is None:
            fail("target", "give a target, or the base pose as position + look_at")
        _positive(fail, "sigma_d_px", self.sigma_d_px)


@dataclass(frozen=True, kw_only=True)
class DistanceSweepBlock(_Block):
    """A fixed stereo rig at a list of distances from ``target`` (the paper's Table 1)."""

    type: Literal["distance_sweep"]
    target: Vec3
    # Viewing direction of the rig (from the rig toward the target), world frame.
    direction: Vec3 = (0.0, 1.0, 0.0)
    distances: tuple[float, ...] = (0.70, 0.80, 0.89, 0.99, 1.11, 1.25, 1.39)
    rig_baseline: float = 0.075
    focal_mm: float = 8.0
    pixel_pitch_um: float = 3.45
    resolution: tuple[int, int] = (2448, 2048)
    converge: bool = False
    sigma_d_px: float = 1 / 3
    # Set by --resolution-scale: the rig stays as planned, its images are resampled.
    preview_scale: float = 1.0

    def _check(self, fail) -> None:
        super()._check(fail)
        _nonzero(fail, "direction", self.direction)
        if not self.distances or any(not d > 0 for d in self.distances):
            fail("distances", f"expected positive distances, got {list(self.distances)}")
        for key in ("rig_baseline", "focal_mm", "pixel_pitch_um", "sigma_d_px"):
            _positive(fail, key, getattr(self, key))
        if any(not 1 <= r <= 65536 for r in self.resolution):
            fail("resolution", f"expected [width, height] in pixels, got {list(self.resolution)}")


@dataclass(frozen=True, kw_only=True)
class PanoramaBlock(_Block):
    """The acquisition-guideline paper's "one panorama each step" planner around an object."""

    type: Literal["panorama_steps"]
    # Target depth precision, metres.
    sigma_z: float
    focal_mm: float
    pixel_pitch_um: float
    # Step between stations (the baseline B of Z = sqrt(3·f·B·σ_Z/p)), metres.
    step: float
    object_width: float
    center: Vec3 = (0.0, 0.0, 0.0)
    object_height: float | None = None
    rings: int = 3
    resolution: tuple[int, int] = (2448, 2048)
    sigma_d_px: float = 1 / 3
    # Set by --resolution-scale: the plan stays as for the full sensor, its images are resampled.
    preview_scale: float = 1.0

    def _check(self, fail) -> None:
        super()._check(fail)
        for key in ("sigma_z", "focal_mm", "pixel_pitch_um", "step", "object_width", "sigma_d_px"):
            _positive(fail, key, getattr(self, key))
        _positive(fail, "object_height", self.object_height)
        if any(not 1 <= r <= 65536 for r in self.resolution):
            fail("resolution", f"expected [width, height] in pixels, got {list(self.resolution)}")
        if not 1 <= self.rings <= 20:
            fail("rings", f"must be within 1..20, got {self.rings}")


@dataclass(frozen=True, kw_only=True)
class FocusSequenceBlock(_Block):
    """``count`` images from one pose focused from ``near`` to ``far`` (camera z, metres), evenly
    in depth or in diopters (1/z), plus an all-in-focus pinhole reference ``<id>_aif``.

    ``breathing``: the principal distance follows the focus as a real lens does, f_px = v/p with
    v = f·s/(s − f); then every image has its own K. Otherwise every image keeps ``intrinsics``.
    """

    type: Literal["focus_sequence"]
    pose: Pose
    focal_mm: float
    f_number: float
    pixel_pitch_um: float
    near: float
    far: float
    count: int = 20
    spacing: Literal["depth", "diopters"] = "depth"
    breathing: bool = False
    all_in_focus: bool = True

    def _check(self, fail) -> None:
        super()._check(fail)
        for key in ("focal_mm", "f_number", "pixel_pitch_um", "near", "far"):
            _positive(fail, key, getattr(self, key))
        if not self.far > self.near > self.focal_mm * 1e-3:
            fail("far", f"expected far > near > the focal length, got near {self.near}, far {self.far}")
        if not 2 <= self.count <= 1000:
            fail("count", f"must be within 2..1000, got {self.count}")


Block = (StationsBlock | LinearBlock | TripletBlock | TurntableBlock | PhotometricBlock | BaselineSweepBlock
         | DistanceSweepBlock | PanoramaBlock | FocusSequenceBlock)


# --------------------------------------------------------------------------------------------
# Render settings and the scene


@dataclass(frozen=True, kw_only=True)
class RenderSettings:
    """Monte-Carlo quality. ``ldsampler`` is the default: at equal time it reaches lower noise
    than ``independent`` (measured in bench/bench_render.py)."""

    spp: int = 64
    max_depth: int = 3
    seed: int = 0
    sampler: Literal["ldsampler", "independent", "stratified", "multijitter"] = "ldsampler"
    # Render three monochrome projector frames as the R, G, B of one render when every
    # material and light is grey (exactly the same pixels, about a third of the time).
    pack_channels: bool = True

    def _check(self, fail) -> None:
        if not 1 <= self.spp <= 1 << 16:
            fail("spp", f"must be within 1..65536, got {self.spp}")
        # Mitsuba 3.9.1's ldsampler silently rounds up to a power of 4 (min 4): 8 renders 16.
        if self.sampler == "ldsampler" and not (self.spp >= 4 and self.spp & (self.spp - 1) == 0
                                                and (self.spp.bit_length() - 1) % 2 == 0):
            lower = max(4, 4 ** ((self.spp.bit_length() - 1) // 2))
            fail("spp", f"ldsampler needs a power of 4 (4, 16, 64, 256, ...), got {self.spp} (use {lower} or "
                 f"{lower * 4}, or sampler: multijitter / independent, which take any count)")
        if self.sampler in ("stratified", "multijitter") and math.isqrt(self.spp) ** 2 != self.spp:
            fail("spp", f"{self.sampler} needs a perfect square, got {self.spp}")
        if not 1 <= self.max_depth <= 64:
            fail("max_depth", f"must be within 1..64 (1 = emitters only, 2 = direct light), got {self.max_depth}")
        if not 0 <= self.seed < 2**31:
            fail("seed", f"must be within 0..2147483647, got {self.seed}")


@dataclass(frozen=True, kw_only=True)
class Scene:
    """A laboratory scene: objects, lights, cameras and render settings."""

    name: str
    schema: int = SCHEMA_VERSION
    description: str = ""
    objects: tuple[Object, ...]
    lights: tuple[Light, ...] = ()
    projectors: tuple[ProjectorConfig, ...] = ()
    cameras: tuple[CameraConfig, ...] = ()
    # Camera networks (robot stations, rail, triplets, turntable, photometric set ...).
    acquisition: tuple[Block, ...] = ()
    # Lighting conditions to render; omitted: one shot per camera with every light and
    # projector on (shot id = camera id).
    shots: tuple[ShotConfig, ...] | None = None
    render: RenderSettings = field(default_factory=RenderSettings)

    def _check(self, fail) -> None:
        if self.schema != SCHEMA_VERSION:
            fail("schema", f"this generator reads schema {SCHEMA_VERSION}, got {self.schema}")
        if not _ID.match(self.name):
            fail("name", f"expected letters, digits, '_', '-', '.' (max 64), got {self.name!r}")
        if not self.objects:
            fail("objects", "a scene needs at least one object")
        if not self.cameras and not self.acquisition:
            fail("cameras", "a scene needs at least one camera (in cameras or an acquisition block)")
        for key in ("objects", "lights", "projectors", "cameras", "shots", "acquisition"):
            seen: dict[str, int] = {}
            for i, item in enumerate(getattr(self, key) or ()):
                if item.id in seen:
                    fail(f"{key}[{i}].id", f"duplicate id {item.id!r} (items {seen[item.id]} and {i})")
                seen[item.id] = i
        lights = {light.id for light in self.lights}
        projectors = {p.id for p in self.projectors}
        for i, p in enumerate(self.projectors):
            if p.id in lights:  # both name a shadow_<id>.png
                fail(f"projectors[{i}].id", f"{p.id!r} is also a light's id; lights and projectors need distinct ids")
        cameras = {c.id for c in self.cameras}
        groups = [(f"shots[{i}]", shot) for i, shot in enumerate(self.shots or ())]
        groups += [(f"acquisition[{b}].shots[{i}]", shot) for b, block in enumerate(self.acquisition)
                   for i, shot in enumerate(block.shots or ())]
        for where, shot in groups:
            for j, lid in enumerate(shot.lights or ()):
                if lid not in lights:
                    fail(f"{where}.lights[{j}]", f"no light {lid!r}{did_you_mean(lid, lights)}; lights: "
                         f"{', '.join(sorted(lights)) or 'none'}")
            if shot.projector is not None and shot.projector not in projectors:
                fail(f"{where}.projector", f"no projector {shot.projector!r}{did_you_mean(shot.projector, projectors)}"
                     f"; projectors: {', '.join(sorted(projectors)) or 'none'}")
            for j, cid in enumerate(shot.cameras or ()):
                if cid not in cameras:
                    fail(f"{where}.cameras[{j}]", f"no camera {cid!r}{did_you_mean(cid, cameras)}")
        objects = {o.id: o for o in self.objects}
        point_lights = {light.id for light in self.lights if isinstance(light, PointLight)}
        ambient = {light.id for light in self.lights if isinstance(light, AmbientLight)}
        for b, block in enumerate(self.acquisition):
            where = f"acquisition[{b}]"
            if isinstance(block, TurntableBlock):
                for j, oid in enumerate(block.objects or ()):
                    if oid not in objects:
                        fail(f"{where}.objects[{j}]", f"no object {oid!r}{did_you_mean(oid, objects)}")
                for i, shot in enumerate(block.shots or ()):
                    # omitted lights: a turntable takes the ambient lights only (acquisition.expand)
                    moving = [lid for lid in (shot.lights or ()) if lid in point_lights]
                    if moving:
                        fail(f"{where}.shots[{i}].lights", f"point lights {moving} do not turn with the objects: "
                             "a turntable takes ambient light only (and a projector with projector_follows: true)")
                    if shot.projector is not None and not block.projector_follows:
                        fail(f"{where}.shots[{i}].projector", "a projector on the turntable needs "
                             "projector_follows: true (it turns with the objects)")
            if isinstance(block, PhotometricBlock):
                for j, lid in enumerate(block.lights or ()):
                    if lid not in point_lights:
                        fail(f"{where}.lights[{j}]", f"no point light {lid!r}{did_you_mean(lid, point_lights)}")
                for j, lid in enumerate(block.ambient):
                    if lid not in ambient:
                        fail(f"{where}.ambient[{j}]", f"no ambient light {lid!r}{did_you_mean(lid, ambient)}")
                if not (block.lights or point_lights):
                    fail(where, "a photometric block needs point lights in the scene")


# --------------------------------------------------------------------------------------------
# Loading


class _UniqueKeyLoader(yaml.SafeLoader):
    """A YAML loader that refuses duplicate keys (PyYAML silently keeps the last one)."""


def _construct_mapping(loader: _UniqueKeyLoader, node: yaml.MappingNode, deep: bool = False) -> dict:
    own = set()
    for key_node, _ in node.value:
        if key_node.tag == "tag:yaml.org,2002:merge":
            continue  # `<<: *anchor` merges keys in; the mapping's own keys may override them
        key = loader.construct_object(key_node, deep=deep)
        if key in own:
            mark = key_node.start_mark
            raise UserError(f"line {mark.line + 1}: duplicate key {key!r}")
        own.add(key)
    loader.flatten_mapping(node)  # merged pairs first, own pairs after: the last one wins
    mapping = {}
    for key_node, value_node in node.value:
        mapping[loader.construct_object(key_node, deep=deep)] = loader.construct_object(value_node, deep=deep)
    return mapping


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def read_yaml(path: str | Path) -> Any:
    """Plain data of a YAML file; UserError naming the file and line on any problem."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise UserError("file not found", file=str(path)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise UserError(f"cannot read the file: {exc}", file=str(path)) from None
    try:
        return yaml.load(text, Loader=_UniqueKeyLoader)
    except UserError as exc:
        raise UserError(exc.message, file=str(path)) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise UserError(f"{where}YAML syntax error: {problem}", file=str(path)) from None


def scene_from_data(data: Any, file: str | None = None) -> Scene:
    """Validate plain data (a parsed YAML document) into a Scene with explicit intrinsics."""
    try:
        scene = parse_dataclass(Scene, data, "")
    except UserError as exc:
        raise UserError(exc.message, file=file, path=exc.path or None) from None
    cameras = tuple(replace(c, intrinsics=c.intrinsics.explicit()) for c in scene.cameras)
    projectors = tuple(replace(p, intrinsics=p.intrinsics.explicit()) for p in scene.projectors)
    blocks = tuple(replace(b, intrinsics=b.intrinsics.explicit()) if b.intrinsics is not None else b
                   for b in scene.acquisition)
    scene = replace(scene, cameras=cameras, acquisition=blocks, projectors=projectors)
    if file is not None:
        # Mesh files resolve against the scene file; the resolved scene (written into the
        # dataset folder) holds absolute paths so that it loads from anywhere.
        base = Path(file).resolve().parent
        objects = tuple(replace(o, file=str((base / o.file).resolve())) if isinstance(o, MeshFile) else o
                        for o in scene.objects)

        def pattern_path(p: str | None) -> str | None:
            # a file (not a pattern name): absolute, like mesh files
            if p is not None and (Path(p).suffix.lower() in (".png", ".exr", ".yaml", ".yml") or "/" in p):
                return str((base / p).resolve())
            return p

        def group(g: ShotConfig) -> ShotConfig:
            return replace(g, pattern=pattern_path(g.pattern),
                           patterns=tuple(map(pattern_path, g.patterns)) if g.patterns else g.patterns)

        scene = replace(scene, objects=objects,
                        projectors=tuple(replace(p, pattern=pattern_path(p.pattern)) for p in scene.projectors),
                        shots=tuple(map(group, scene.shots)) if scene.shots is not None else None,
                        acquisition=tuple(replace(b, shots=tuple(map(group, b.shots)) if b.shots else b.shots)
                                          for b in scene.acquisition))
    return scene


def load_scene(path: str | Path) -> Scene:
    """Load and validate a scene file; raise UserError (file, key path, message) if it is wrong."""
    return scene_from_data(read_yaml(path), file=str(path))


def scene_to_data(scene: Scene) -> dict:
    """The plain-data form of a scene (every default filled in), which loads back to itself."""
    return to_plain(scene)


def dump_scene_yaml(scene: Scene) -> str:
    """The resolved scene as YAML text: every default filled in, intrinsics explicit."""
    return yaml.safe_dump(scene_to_data(scene), sort_keys=False, default_flow_style=None, width=100)

"""The camera model: K, R, t, C, P in the conventions of docs/conventions.md (numpy only).

- Camera frame: x right, y down, z forward (OpenCV / photogrammetric).
- Pixels: (0, 0) is the centre of the top-left pixel; u right, v down.
- ``x ~ P X`` with ``P = K R [I | -C]``; ``R`` rotates world into camera; ``t = -R C``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from generator.cameras.distortion import distort_points, distorted_pixel_rays, distortion_json, pinhole_pixel_rays
from generator.scene.optics import CameraConfig


@dataclass(frozen=True)
class ThinLens:
    """A thin lens in front of the pinhole model: aperture disk in the camera z = 0 plane, sharp
    plane at camera z = ``focus_distance`` (Mitsuba's thinlens definitions, ../shared/MITSUBA.md).

    focal_mm, pixel_pitch_um : the physical lens and pixel; f_number = focal / aperture diameter.
    """

    focal_mm: float
    f_number: float
    focus_distance: float
    pixel_pitch_um: float

    @property
    def aperture_diameter(self) -> float:
        """Metres."""
        return self.focal_mm * 1e-3 / self.f_number

    @property
    def aperture_radius(self) -> float:
        return self.aperture_diameter / 2

    @property
    def image_distance(self) -> float:
        """v = f·s/(s − f), metres: where the sharp image of the focus plane forms."""
        f = self.focal_mm * 1e-3
        return f * self.focus_distance / (self.focus_distance - f)

    def coc_px(self, depth: np.ndarray, f_px: float) -> np.ndarray:
        """Signed circle-of-confusion diameter in pixels at camera depth ``depth`` (metres):
        c = A·f_px·(1/s − 1/z) — positive behind the sharp plane (z > s), negative in front.

        A point at depth z images as a uniform disk of this diameter around its pinhole
        projection (measured: MITSUBA.md). With f_px = v/p it equals the textbook
        c = A·|z − s|/z · f/(s − f) / p (FORMATS.md).
        """
        z = np.asarray(depth, dtype=np.float64)
        with np.errstate(divide="ignore", invalid="ignore"):
            return self.aperture_diameter * f_px * (1.0 / self.focus_distance - 1.0 / z)

    def to_json(self) -> dict:
        return {"model": "thin lens", "focal_mm": self.focal_mm, "f_number": self.f_number,
                "aperture_diameter_m": self.aperture_diameter, "focus_distance_m": self.focus_distance,
                "focus_convention": "the sharp plane is camera z = focus_distance",
                "pixel_pitch_um": self.pixel_pitch_um, "image_distance_m": self.image_distance}


@dataclass(frozen=True, eq=False)
class PinholeCamera:
    """A calibrated pinhole camera.

    Attributes
    ----------
    id : str
    width, height : int
        Image size in pixels.
    K : (3, 3) float64
        Intrinsics in OpenCV pixels.
    R : (3, 3) float64
        World→camera rotation.
    C : (3,) float64
        Camera centre, world frame, metres.
    """

    id: str
    width: int
    height: int
    K: np.ndarray
    R: np.ndarray
    C: np.ndarray
    # A thin lens (defocus); None: a pinhole.
    lens: ThinLens | None = None
    # OpenCV radial-tangential distortion (k1, k2, p1, p2, k3) of normalised coordinates; None: none.
    distortion: tuple | None = None

    @classmethod
    def from_config(cls, cfg: CameraConfig) -> PinholeCamera:
        intr = cfg.intrinsics.explicit()
        R, C = cfg.pose.world_to_camera()
        lens = getattr(cfg, "lens", None)
        thin = None
        if lens is not None:
            thin = ThinLens(lens.focal_mm, lens.resolved_f_number, lens.focus_distance, lens.pixel_pitch_um)
        sensor = getattr(cfg, "sensor", None)
        dist = tuple(sensor.distortion) if sensor is not None and sensor.distortion is not None else None
        return cls(cfg.id, intr.width, intr.height, intr.matrix, R, C, thin, dist)

    @property
    def t(self) -> np.ndarray:
        """(3,) float64: X_cam = R·X_world + t."""
        return -self.R @ self.C

    @property
    def P(self) -> np.ndarray:
        """(3, 4) float64 projection matrix K·R·[I | −C]."""
        return self.K @ np.hstack([self.R, self.t[:, None]])

    @property
    def fx_equals_fy(self) -> bool:
        return bool(self.K[0, 0] == self.K[1, 1] and self.K[0, 1] == 0.0)

    def world_to_camera(self, X_world: np.ndarray) -> np.ndarray:
        """(N, 3) world points → (N, 3) camera-frame points, metres."""
        return (np.asarray(X_world, dtype=float) - self.C) @ np.ascontiguousarray(self.R.T)

    def project(self, X_world: np.ndarray) -> np.ndarray:
        """(N, 3) world points → (N, 2) OpenCV pixel coordinates (u, v), distortion applied."""
        X = np.asarray(X_world, dtype=float).reshape(-1, 3)
        if self.distortion is not None:
            Xc = self.world_to_camera(X)
            xy = distort_points(Xc[:, :2] / Xc[:, 2:3], self.distortion)
            return np.hstack([xy, np.ones((len(xy), 1))]) @ np.ascontiguousarray(self.K[:2].T)
        x = np.hstack([X, np.ones((len(X), 1))]) @ np.ascontiguousarray(self.P.T)
        return x[:, :2] / x[:, 2:3]

    def pixel_rays_camera(self) -> np.ndarray:
        """(H, W, 3) float64: the ray through every pixel centre — camera frame, z = 1.

        K⁻¹·(u, v, 1) for a pinhole; with distortion, the undistorted direction whose distorted
        projection is the pixel centre (ground truth is then in the distorted image's pixels).
        """
        if self.distortion is not None:
            return distorted_pixel_rays(self.K, self.distortion, self.width, self.height)
        return pinhole_pixel_rays(self.K, self.width, self.height)

    def scaled(self, factor: float) -> PinholeCamera:
        """The same camera with the image resampled by ``factor`` (pixel edges kept aligned)."""
        width = max(1, round(self.width * factor))
        height = max(1, round(self.height * factor))
        sx, sy = width / self.width, height / self.height
        S = np.array([[sx, 0, 0.5 * sx - 0.5], [0, sy, 0.5 * sy - 0.5], [0, 0, 1]])
        lens = self.lens
        if lens is not None:  # the same sensor area with fewer, larger pixels
            lens = ThinLens(lens.focal_mm, lens.f_number, lens.focus_distance, lens.pixel_pitch_um / sx)
        return PinholeCamera(self.id, width, height, S @ self.K, self.R, self.C, lens, self.distortion)

    def to_json(self) -> dict:
        """The camera file's content (cameras/<id>.json)."""
        return {
            "id": self.id,
            "model": "pinhole",
            "width": self.width,
            "height": self.height,
            "K": (self.K + 0.0).tolist(),  # + 0.0 turns -0.0 into 0.0
            "R": (self.R + 0.0).tolist(),
            "t": (self.t + 0.0).tolist(),
            "C": (self.C + 0.0).tolist(),
            "P": (self.P + 0.0).tolist(),
            "distortion": self._distortion_json(),
            **({"lens": self.lens.to_json()} if self.lens is not None else {}),
            "conventions": {
                "camera_frame": "x right, y down, z forward (OpenCV)",
                "pixel_origin": "(0, 0) is the centre of the top-left pixel",
                "projection": "x ~ K R [I | -C] X = K (R X + t)",
                "R": "world to camera",
                "units": "metres, pixels",
            },
        }

    def _distortion_json(self) -> dict:
        return distortion_json(self.distortion)

    @classmethod
    def from_json(cls, data: dict) -> PinholeCamera:
        lens = data.get("lens")
        thin = None if lens is None else ThinLens(lens["focal_mm"], lens["f_number"], lens["focus_distance_m"],
                                                  lens["pixel_pitch_um"])
        coeffs = (data.get("distortion") or {}).get("coefficients") or None
        return cls(data["id"], int(data["width"]), int(data["height"]), np.array(data["K"], dtype=float),
                   np.array(data["R"], dtype=float), np.array(data["C"], dtype=float), thin,
                   tuple(coeffs) if coeffs else None)

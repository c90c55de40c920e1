"""Pinhole intrinsics of the scene model and the named presets a scene can ask for.

OpenCV pixels: (0, 0) is the centre of the top-left pixel, u right, v down. The presets live
here, beside the class that resolves them, so that resolving a preset imports nothing above the
scene stage (and nothing of the camera model).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from generator.errors import did_you_mean
from generator.scene.fields import Mat3, check_positive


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
        check_positive(fail, "fx", self.fx)
        check_positive(fail, "fy", self.fy)

    def explicit(self) -> Intrinsics:
        """The same intrinsics in the explicit form (width, height, fx, fy, cx, cy, skew)."""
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


# --------------------------------------------------------------------------------------------
# Presets


def _benchmark_full() -> Intrinsics:
    """The ISPRS benchmark camera at its original resolution (Canon EOS-1D Mark II).

    The slides give 3504×2336 px on a 28.7×19.1 mm sensor with a 50 mm lens, "scaled and
    cropped to 1360×904" with principal distance 2909.1 px and principal point
    (748.4, 408.7). The 50 mm lens at 28.7/3504 mm per pixel gives f = 6104.5 px, so the
    delivered images are the originals scaled by s = 2909.1/6104.5 and cropped. The crop
    offset is not published: we assume a centred crop and map the principal point back.
    """
    pitch_mm = 28.7 / 3504
    f_full = 50.0 / pitch_mm
    s = 2909.1 / f_full
    crop_x = (3504 - 1360 / s) / 2  # left edge of the crop in full-resolution pixels
    crop_y = (2336 - 904 / s) / 2
    cx = crop_x + (748.4 + 0.5) / s - 0.5  # OpenCV centres: edges sit at -0.5
    cy = crop_y + (408.7 + 0.5) / s - 0.5
    return Intrinsics(width=3504, height=2336, fx=f_full, fy=f_full, cx=cx, cy=cy, skew=0.0)


# Named intrinsics a scene can ask for with `intrinsics: {preset: NAME}`.
CAMERA_PRESETS: dict[str, Intrinsics] = {
    # The ISPRS WG III/2 benchmark's delivered images (slides: K with 2909.1 px, (748.4, 408.7)).
    "isprs_benchmark": Intrinsics(width=1360, height=904, fx=2909.1, fy=2909.1, cx=748.4, cy=408.7, skew=0.0),
    # Its full-resolution original, K scaled to match (see _benchmark_full).
    "isprs_benchmark_full": _benchmark_full(),
}

"""A camera sensor's configuration: the typed ``sensor:`` section of a camera or acquisition block.

Frozen dataclasses parsed by :func:`generator.scene.schema.parse_dataclass`; the defaults
(:data:`IDEAL_SENSOR`) are the ideal sensor. They belong to the scene stage so that the scene
model needs nothing of the delivery stage; the model that uses them (equations, units,
conventions) is :mod:`generator.sensor.model`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

BitDepth = Literal[8, 12, 14, 16]
Encoding = Literal["srgb", "linear", "raw"]
BayerPattern = Literal["RGGB", "BGGR", "GRBG", "GBRG"]
# Cameras of colour-science's MSDS_CAMERA_SENSITIVITIES (NPL measurements) usable as raw_camera.
RawCamera = Literal["Nikon 5100 (NPL)", "Sigma SDMerill (NPL)"]
Distortion = tuple[float, float, float, float, float]


@dataclass(frozen=True, kw_only=True)
class PercentileExposure:
    """Auto exposure: the ``percentile`` of the per-pixel maximum channel lands at ``level``."""

    mode: Literal["percentile"] = "percentile"
    # Percentile (0, 100] over all pixels of max(R, G, B) of the linear radiance.
    percentile: float = 99.9
    # Fraction of the full well (of full scale for the ideal sensor) it lands at, (0, 1].
    level: float = 1.0

    def _check(self, fail) -> None:
        if not 0 < self.percentile <= 100:
            fail("percentile", f"must be within (0, 100], got {self.percentile}")
        if not 0 < self.level <= 1:
            fail("level", f"must be within (0, 1] (a fraction of the full well), got {self.level}")


@dataclass(frozen=True, kw_only=True)
class EVExposure:
    """Fixed exposure in stops: a radiance of 2**-ev (W/(m²·sr)) fills the full well."""

    mode: Literal["ev"]
    # log2 of the exposure scale; 0: radiance 1.0 fills the well, +1: twice the light.
    ev: float

    def _check(self, fail) -> None:
        if not -64 <= self.ev <= 64:
            fail("ev", f"must be within -64..64, got {self.ev}")


Exposure = PercentileExposure | EVExposure


@dataclass(frozen=True, kw_only=True)
class Cos4Vignetting:
    """Natural vignetting: V = 1 − strength · (1 − cos⁴θ), θ the pixel ray's field angle."""

    model: Literal["cos4"]
    # 1: the full cos⁴ law of a thin lens; 0: none. Within [0, 1].
    strength: float = 1.0

    def _check(self, fail) -> None:
        if not 0 <= self.strength <= 1:
            fail("strength", f"must be within [0, 1], got {self.strength}")


@dataclass(frozen=True, kw_only=True)
class RadialVignetting:
    """Polynomial vignetting V = 1 + a1 r² + a2 r⁴ + a3 r⁶ (clipped at 0), r = tan θ
    (the radius of the pixel ray in normalised camera coordinates, as for distortion)."""

    model: Literal["radial"]
    # (a1, a2, a3); e.g. (-0.3, 0.05, 0.0) darkens the corners.
    coefficients: tuple[float, float, float]


Vignetting = Cos4Vignetting | RadialVignetting


@dataclass(frozen=True, kw_only=True)
class Diffraction:
    """The lens's diffraction blur at its f-number: the Airy OTF (generator.sensor.optics)."""

    # The working f-number N (the aperture the image is taken at), within [0.7, 64].
    f_number: float
    # The sensor's pixel pitch in micrometres, within (0, 1000]: the OTF's cut-off is p / (λ N) cycles per
    # pixel. A --resolution-scale s renders pixels of p / s (the same lens on fewer, larger pixels).
    pixel_pitch_um: float
    # Effective wavelength of each channel (R, G, B), nanometres, within [350, 1100].
    wavelengths_nm: tuple[float, float, float] = (610.0, 540.0, 465.0)

    def _check(self, fail) -> None:
        if not 0.7 <= self.f_number <= 64:
            fail("f_number", f"must be within [0.7, 64], got {self.f_number}")
        if not 0 < self.pixel_pitch_um <= 1000:
            fail("pixel_pitch_um", f"must be within (0, 1000] micrometres, got {self.pixel_pitch_um}")
        for i, lam in enumerate(self.wavelengths_nm):
            if not 350 <= lam <= 1100:
                fail(f"wavelengths_nm[{i}]", f"must be within [350, 1100] nm, got {lam}")


@dataclass(frozen=True, kw_only=True)
class SensorConfig:
    """A camera's sensor: exposure, photon-transfer noise, ADC, mosaic, encoding, distortion.

    The defaults are the ideal sensor (see the module docstring for the equations).
    """

    # How the exposure scale is set: {mode: percentile, percentile: 99.9, level: 1.0} or {mode: ev, ev: 0}.
    exposure: Exposure = PercentileExposure()
    # Full-well capacity, electrons. null: the ideal, noise-free sensor (no shot or read noise).
    full_well: float | None = None
    # System gain, DN per electron (EMVA 1288 K). null: the full well spans the ADC above dark_offset.
    gain: float | None = None
    # Read noise, electrons rms (Gaussian, added after shot noise). Needs full_well.
    read_noise: float = 0.0
    # Dark offset (black level), DN, added before the ADC.
    dark_offset: float = 0.0
    # ADC / delivered code depth in bits: 8 (uint8 PNG) or 12, 14, 16 (uint16 PNG, left-aligned).
    bit_depth: BitDepth = 16
    # Delivered encoding: srgb (display-referred), linear (scene-RGB DN), raw (sensor DN, mosaic if bayer).
    encoding: Encoding = "srgb"
    # Optional vignetting: {model: cos4, strength: 1} or {model: radial, coefficients: [a1, a2, a3]}.
    vignetting: Vignetting | None = None
    # Optional colour filter array; pixel (0, 0) has the first letter's colour. null: three channels per pixel.
    bayer: BayerPattern | None = None
    # raw only: the camera whose native RGB the sensor records (colour-science). null: scene RGB.
    raw_camera: RawCamera | None = None
    # Mixed into the shot's seed for the noise; change it for another noise realisation.
    noise_seed: int = 0
    # OpenCV radial-tangential distortion [k1, k2, p1, p2, k3]. null: none (a pinhole image).
    distortion: Distortion | None = None
    # With distortion: pinhole render oversampling and sub-positions per output pixel side, 1..8.
    oversample: int = 3
    # Optional diffraction blur of the lens: {f_number: 8, pixel_pitch_um: 5.5}. null: none.
    diffraction: Diffraction | None = None

    def _check(self, fail) -> None:
        if self.full_well is not None and not self.full_well > 0:
            fail("full_well", f"must be > 0 electrons, got {self.full_well}")
        if self.full_well is None:
            if self.read_noise != 0:
                fail("read_noise", "needs full_well (electrons): set full_well, or read_noise: 0 for the ideal sensor")
            if self.gain is not None:
                fail("gain", "needs full_well (electrons): set full_well, or leave gain out")
        if self.gain is not None and not self.gain > 0:
            fail("gain", f"must be > 0 DN per electron, got {self.gain}")
        if not self.read_noise >= 0:
            fail("read_noise", f"must be >= 0 electrons, got {self.read_noise}")
        top = 2**self.bit_depth - 1
        if not 0 <= self.dark_offset < top:
            fail("dark_offset", f"must be within [0, {top}) DN for {self.bit_depth} bit, got {self.dark_offset}")
        if self.raw_camera is not None and self.encoding != "raw":
            fail("raw_camera", f"applies to encoding: raw only, got encoding: {self.encoding}")
        if not 0 <= self.noise_seed < 2**31:
            fail("noise_seed", f"must be within 0..2147483647, got {self.noise_seed}")
        if not 1 <= self.oversample <= 8:
            fail("oversample", f"must be within 1..8, got {self.oversample}")

    @property
    def noise_free(self) -> bool:
        """True for the ideal sensor (no full well: no shot or read noise)."""
        return self.full_well is None

    @property
    def max_code(self) -> int:
        """The largest code value, 2**bit_depth − 1."""
        return 2**self.bit_depth - 1

    @property
    def full_well_electrons(self) -> float:
        """FW of the model: full_well, or a nominal 1 for the ideal sensor."""
        return 1.0 if self.full_well is None else float(self.full_well)

    @property
    def gain_dn_per_electron(self) -> float:
        """The gain the model uses, DN/e− (for the ideal sensor: DN per full-scale unit)."""
        if self.gain is not None:
            return float(self.gain)
        return (self.max_code - self.dark_offset) / self.full_well_electrons

    @property
    def white_level(self) -> float:
        """Saturation above the dark offset, DN: min(gain · FW, 2**n − 1 − dark_offset)."""
        return min(self.gain_dn_per_electron * self.full_well_electrons, self.max_code - self.dark_offset)


IDEAL_SENSOR = SensorConfig()

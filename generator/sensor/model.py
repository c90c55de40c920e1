"""A calibrated sensor model: from rendered radiance to the code values a camera delivers.

numpy, colour-science and nothing else (no Mitsuba): the renderer's linear radiance comes in,
the delivered image goes out. The defaults (``SensorConfig()``) are the ideal sensor of
:mod:`generator.sensor.legacy` — 16-bit sRGB, exposed so that the 99.9th percentile of the brightest
channel reaches full scale, no noise, no vignetting, no mosaic, no distortion — and give
bit-identical PNGs to :func:`generator.sensor.legacy.deliver_png16`.

Photon-transfer model (EMVA 1288 notation; ``c`` is a channel, ``(u, v)`` a pixel)
-----------------------------------------------------------------------------------

1. **Channel signal.** ``L_c`` is the linear radiance in the scene's RGB (linear sRGB / Rec. 709
   primaries, the renderer's colour space). For ``encoding: raw`` with a ``raw_camera`` the
   channels are that camera's native RGB instead: ``L_cam = M · L`` (:func:`camera_rgb_matrix`).
2. **Exposure.** ``x = s · V(u, v) · L_c`` is the fraction of the full well. ``s`` is the
   exposure scale: ``level / P`` for ``mode: percentile`` (``P`` the percentile over all pixels
   of the per-pixel maximum channel of ``L``; 1 for a black image), ``2**ev`` for ``mode: ev``.
   EV reference: at ``ev: 0`` a radiance of 1.0 (the renderer's unit, W/(m²·sr)) fills the full
   well; each +1 EV doubles the light, so radiance ``2**-ev`` fills it. ``V`` is the vignetting
   factor (1 without vignetting). Vignetting is optical, so it acts before the well fills.
3. **Expected photo-electrons.** ``mu = FW · x`` with ``FW = full_well`` [e−]. The noiseless
   reference (:attr:`Delivered.electrons`) is ``min(mu, FW)``.
4. **Shot noise.** ``e = min(Poisson(mu), FW)`` — a well holds at most ``FW`` electrons.
5. **Read noise.** ``e' = e + N(0, read_noise²)`` [e−].
6. **Gain and dark offset.** ``y = dark_offset + gain · e'`` [DN]; ``gain`` in DN per electron
   (EMVA 1288's overall system gain K). ``gain: null`` lets the full well span the ADC range
   above the dark offset: ``gain = (2**n − 1 − dark_offset) / FW``.
7. **ADC.** ``DN = clip(rint(y), 0, 2**n − 1)`` with ``n = bit_depth`` (numpy rounds half to even).
8. **Bayer.** With a ``bayer`` pattern only the pattern's channel is kept at each pixel
   (``RGGB``: pixel (0, 0) is red, (1, 0) and (0, 1) green, (1, 1) blue; u right, v down).
9. **Encoding.**

   - ``raw``: the DN of the sensor's channels, as they are (a (H, W) mosaic with ``bayer``,
     else (H, W, 3)). Dark offset included; saturation at :attr:`Delivered.white_level`.
   - ``linear``: the DN in scene RGB; with ``bayer`` the mosaic is demosaiced (bilinear) and
     rounded again, so each pixel has three channels.
   - ``srgb``: what an ISP makes for display: the dark offset is subtracted and the signal
     normalised by the white level, ``w = clip(gain · e' / W, 0, 1)`` with
     ``W = min(gain · FW, 2**n − 1 − dark_offset)``; (demosaiced if ``bayer``); sRGB transfer
     function (IEC 61966-2-1, colour-science's ``cctf_encoding``); ``code = rint(w' · (2**n − 1))``.
     The ISP works on the unrounded signal, so step 7 is skipped: one rounding, at the output.

   Noise-free reference: with ``full_well: null`` (the default, ideal sensor) steps 3–5 vanish:
   ``FW`` is a nominal 1 and ``e' = x`` exactly, and ``read_noise`` / ``gain`` cannot be set.

10. **Container.** 8 bit → uint8. 12, 14 and 16 bit → uint16 PNG, **left-aligned** (MSB-aligned):
    stored = code · 2**(16 − n), so that viewers and readers that divide by 65535 see the
    right brightness; the code is ``stored >> (16 − n)`` (:attr:`Delivered.code_values`).
    This is PNG's own convention for reduced precision (the sBIT chunk describes it).

Photon-transfer line: for a flat patch well below saturation,
``var(DN) = gain · (mean(DN) − dark_offset) + gain² · read_noise² + 1/12``
(the last term is the rounding of step 7), which :func:`photon_transfer_model` returns and
``tests/test_sensor_model.py`` measures.

Noise is drawn from ``numpy.random.default_rng(SeedSequence([seed, noise_seed, salt]))``
(first all Poisson samples, then all Gaussian ones), with ``seed`` the shot's seed: equal
seeds give equal images; a fixed ``salt`` keeps the noise independent of other uses of the seed.

Distortion (OpenCV radial-tangential, ``k1 k2 p1 p2 k3``)
---------------------------------------------------------

Normalised camera coordinates ``(x, y) = (X/Z, Y/Z)`` map to distorted ``(xd, yd)``::

    r² = x² + y²,  radial = 1 + k1 r² + k2 r⁴ + k3 r⁶
    xd = x · radial + 2 p1 x y + p2 (r² + 2 x²)
    yd = y · radial + p1 (r² + 2 y²) + 2 p2 x y
    (u, v, 1) = K · (xd, yd, 1)

The renderer is a pinhole, so a distorted image is made from an oversampled pinhole render
(:func:`oversampled_camera`, :func:`resample_to_distorted`) and the ground truth is cast
through :func:`distorted_pixel_rays`. ``deliver`` takes radiance already in the delivered
image's pixels; it uses the distortion only for the vignetting's field angle.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from functools import lru_cache
from typing import Literal

import numpy as np

from generator.errors import UserError

BitDepth = Literal[8, 12, 14, 16]
Encoding = Literal["srgb", "linear", "raw"]
BayerPattern = Literal["RGGB", "BGGR", "GRBG", "GBRG"]
# Cameras of colour-science's MSDS_CAMERA_SENSITIVITIES (NPL measurements) usable as raw_camera.
RawCamera = Literal["Nikon 5100 (NPL)", "Sigma SDMerill (NPL)"]
Distortion = tuple[float, float, float, float, float]

# Mixed into the noise seed so that the sensor noise is independent of other streams drawn
# from the shot's seed (the renderer's sampler uses the same number).
_NOISE_SALT = 0x5E45_0A11

# Channel index (0 R, 1 G, 2 B) at the 2×2 sites [[(0, 0), (0, 1)], [(1, 0), (1, 1)]] = [[row 0], [row 1]].
BAYER_SITES: dict[str, tuple[tuple[int, int], tuple[int, int]]] = {
    "RGGB": ((0, 1), (1, 2)),
    "BGGR": ((2, 1), (1, 0)),
    "GRBG": ((1, 0), (2, 1)),
    "GBRG": ((1, 2), (0, 1)),
}


# --------------------------------------------------------------------------------------------
# Configuration (parsed by generator.scene.schema.parse_dataclass from a camera's `sensor:` section)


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


def photon_transfer_model(config: SensorConfig) -> tuple[float, float]:
    """(slope, intercept) of var(DN) against mean(DN) − dark_offset for a flat patch below saturation.

    slope = gain [DN/e−]; intercept = (gain · read_noise)² + 1/12 [DN²] (1/12: ADC rounding).
    The ideal sensor has no noise; its rounding alone gives (0, 1/12).
    """
    if config.noise_free:
        return 0.0, 1.0 / 12.0
    g = config.gain_dn_per_electron
    return g, (g * config.read_noise) ** 2 + 1.0 / 12.0


# --------------------------------------------------------------------------------------------
# Colour


def _colour():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # colour warns about optional matplotlib on import
        import colour
    return colour


def srgb_encode(linear: np.ndarray) -> np.ndarray:
    """Linear values in [0, 1] → sRGB-encoded values in [0, 1] (IEC 61966-2-1, via colour-science)."""
    return np.asarray(_colour().cctf_encoding(linear, function="sRGB"))


@lru_cache(maxsize=None)
def _camera_rgb_matrix(camera: str) -> tuple[tuple[float, ...], ...]:
    colour = _colour()
    from colour.recovery import MSDS_BASIS_FUNCTIONS_sRGB_MALLETT2019 as basis

    sens = colour.MSDS_CAMERA_SENSITIVITIES[camera]
    shape = colour.SpectralShape(max(sens.shape.start, basis.shape.start), min(sens.shape.end, basis.shape.end), 5)
    s = sens.copy().align(shape).values  # (n, 3) camera R, G, B sensitivities
    b = basis.copy().align(shape).values  # (n, 3) reflectance basis of the sRGB primaries
    d65 = colour.SDS_ILLUMINANTS["D65"].copy().align(shape).values
    M = (s * d65[:, None]).T @ b
    M = M / (M @ np.ones(3)).max()
    return tuple(map(tuple, M))


def camera_rgb_matrix(camera: str | None) -> np.ndarray:
    """(3, 3) float64 M with camera RGB = M · linear scene RGB; the identity for None.

    Defined by the spectra: scene RGB (r, g, b) is taken as the reflectance
    r·B_r + g·B_g + b·B_b of Mallett & Yuksel's (2019) sRGB basis (which reproduces (r, g, b)
    under D65), lit by D65 and integrated against the camera's measured sensitivities
    (colour-science ``MSDS_CAMERA_SENSITIVITIES``). Scaled so that white (1, 1, 1) gives 1 in
    the camera's strongest channel; not white-balanced, as raw data is.
    """
    if camera is None:
        return np.eye(3)
    return np.array(_camera_rgb_matrix(camera))


# --------------------------------------------------------------------------------------------
# Exposure and vignetting


def exposure_scale(channels: np.ndarray, exposure: Exposure) -> float:
    """Exposure scale s (full-well fraction per unit radiance) of an image.

    channels : (H, W, C) float linear signal in the sensor's channels (scene RGB, or camera
        RGB for raw with a raw_camera: :func:`sensor_channels`).
    """
    if isinstance(exposure, EVExposure):
        return float(2.0**exposure.ev)
    level = float(np.percentile(channels.max(axis=-1), exposure.percentile))
    return exposure.level / level if level > 0 and np.isfinite(level) else 1.0


def sensor_channels(rgb_linear: np.ndarray, config: SensorConfig) -> np.ndarray:
    """(H, W, 3) float64 signal in the sensor's channels: scene RGB, or M · RGB for a raw_camera.

    Non-finite radiance is made safe: NaN → 0, +inf → a huge value (it saturates); negatives → 0.
    """
    rgb = np.nan_to_num(np.asarray(rgb_linear, dtype=np.float64), nan=0.0, posinf=1e30, neginf=0.0)
    rgb = np.maximum(rgb, 0.0)
    if config.encoding == "raw" and config.raw_camera is not None:
        rgb = np.maximum(rgb @ camera_rgb_matrix(config.raw_camera).T, 0.0)
    return rgb


def field_rays(K: np.ndarray, width: int, height: int, coeffs: Distortion | None) -> np.ndarray:
    """(H, W, 3) float64 camera-frame rays (z = 1) through each pixel centre, distorted or not."""
    if coeffs is not None and any(coeffs):
        return distorted_pixel_rays(K, coeffs, width, height)
    v, u = np.mgrid[0:height, 0:width].astype(np.float64)
    return np.stack([u, v, np.ones_like(u)], axis=-1) @ np.linalg.inv(K).T


def vignetting_factor(vignetting: Vignetting, K: np.ndarray, width: int, height: int,
                      coeffs: Distortion | None = None) -> np.ndarray:
    """(H, W) float64 V ≥ 0: the fraction of the on-axis irradiance each pixel receives.

    θ is the angle between the pixel centre's ray (through the distortion, if any) and the
    optical axis: cos θ = 1/‖(x, y, 1)‖, r² = tan²θ = x² + y².
    """
    rays = field_rays(np.asarray(K, dtype=np.float64), width, height, coeffs)
    r2 = rays[..., 0] ** 2 + rays[..., 1] ** 2
    if isinstance(vignetting, Cos4Vignetting):
        cos4 = 1.0 / (1.0 + r2) ** 2
        return 1.0 - vignetting.strength * (1.0 - cos4)
    a1, a2, a3 = vignetting.coefficients
    return np.maximum(1.0 + r2 * (a1 + r2 * (a2 + r2 * a3)), 0.0)


# --------------------------------------------------------------------------------------------
# Delivery


@dataclass(frozen=True, eq=False)
class Delivered:
    """What the sensor delivers, and the noiseless linear reference.

    Attributes
    ----------
    image : (H, W, 3) or, for a raw Bayer mosaic, (H, W); uint8 for 8 bit, else uint16
        The PNG's content; 12/14-bit codes left-aligned in 16 bit (code · 2**(16 − n)).
    bit_depth : int
    encoding : str
    bayer : str or None
    scale : float
        The exposure used: full-well fraction per unit radiance (the ``x = s · V · L`` of the model).
    signal_dn : (H, W, 3) float32, DN
        Noiseless expected ADC input dark_offset + gain · min(mu, FW), unrounded, clipped to
        [0, 2**n − 1], in the sensor's channels, all three channels at every pixel.
    electrons : (H, W, 3) float32, electrons, or None
        Noiseless expected photo-electrons min(mu, FW); None for the ideal sensor.
    black_level, white_level : float, DN
        Dark offset; saturation above it (for raw and linear: DN − black_level ∈ [0, white_level]).
    """

    image: np.ndarray
    bit_depth: int
    encoding: str
    bayer: str | None
    scale: float
    signal_dn: np.ndarray
    electrons: np.ndarray | None
    black_level: float
    white_level: float

    @property
    def shift(self) -> int:
        """Left shift of the codes in the container: 0 for 8 and 16 bit, 4 for 12, 2 for 14."""
        return 0 if self.bit_depth == 8 else 16 - self.bit_depth

    @property
    def code_values(self) -> np.ndarray:
        """The codes (DN for raw/linear, sRGB codes for srgb), right-aligned, uint16."""
        return (self.image.astype(np.uint16) >> self.shift).astype(np.uint16)


def bayer_channel_map(pattern: str, height: int, width: int) -> np.ndarray:
    """(H, W) int: the channel (0 R, 1 G, 2 B) that ``pattern`` keeps at each pixel."""
    sites = np.array(BAYER_SITES[pattern])
    v, u = np.mgrid[0:height, 0:width]
    return sites[v % 2, u % 2]


def mosaic(image: np.ndarray, pattern: str) -> np.ndarray:
    """(H, W, 3) → (H, W): keep the pattern's channel at each pixel (same dtype)."""
    h, w = image.shape[:2]
    channel = bayer_channel_map(pattern, h, w)
    return np.take_along_axis(image, channel[..., None], axis=-1)[..., 0]


def demosaic_bilinear(raw: np.ndarray, pattern: str) -> np.ndarray:
    """(H, W) mosaic → (H, W, 3) float64, bilinear: each missing value is the mean of the
    nearest sites of its colour (normalised convolution with [[1,2,1],[2,4,2],[1,2,1]]; exact at
    the image border, where absent neighbours are left out). Sampled sites keep their value."""
    h, w = raw.shape
    channel = bayer_channel_map(pattern, h, w)
    kernel = np.array([[1.0, 2.0, 1.0], [2.0, 4.0, 2.0], [1.0, 2.0, 1.0]])
    out = np.empty((h, w, 3))
    for c in range(3):
        mask = (channel == c).astype(np.float64)
        num = np.pad(mask * raw, 1)
        den = np.pad(mask, 1)
        acc_num = np.zeros((h, w))
        acc_den = np.zeros((h, w))
        for dy in range(3):
            for dx in range(3):
                acc_num += kernel[dy, dx] * num[dy : dy + h, dx : dx + w]
                acc_den += kernel[dy, dx] * den[dy : dy + h, dx : dx + w]
        out[..., c] = acc_num / acc_den
    return out


def noise_rng(seed: int, config: SensorConfig) -> np.random.Generator:
    """The seeded generator of a shot's sensor noise (shot seed, config.noise_seed, salt)."""
    if not (isinstance(seed, (int, np.integer)) and seed >= 0):
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    return np.random.default_rng(np.random.SeedSequence([int(seed), config.noise_seed, _NOISE_SALT]))


def deliver(rgb_linear: np.ndarray, config: SensorConfig, seed: int, K: np.ndarray | None = None,
            scale: float | None = None) -> Delivered:
    """Linear radiance → the delivered image, by the photon-transfer model of the module docstring.

    Parameters
    ----------
    rgb_linear : (H, W, 3) float32, linear radiance (W/(m²·sr)), scene RGB
        In the delivered image's pixels (already resampled through the distortion, if any).
    config : SensorConfig
    seed : int >= 0
        The shot's seed; equal seeds (and configs) give identical images.
    K : (3, 3) float, OpenCV pixels; needed only for vignetting (the pixel rays' field angles).
    scale : float, optional
        Exposure scale to use instead of the config's (a sequence keeps one exposure): the
        ``scale`` of an earlier :class:`Delivered`, or :func:`exposure_scale`.
    """
    rgb_linear = np.asarray(rgb_linear)
    if rgb_linear.ndim != 3 or rgb_linear.shape[2] != 3:
        raise ValueError(f"rgb_linear must be (H, W, 3), got shape {rgb_linear.shape}")
    h, w = rgb_linear.shape[:2]
    channels = sensor_channels(rgb_linear, config)
    if scale is None:
        # Metered in the input's precision, as generator.sensor.legacy.exposure_scale does (bit-identical PNGs).
        meter = channels.astype(rgb_linear.dtype) if np.issubdtype(rgb_linear.dtype, np.floating) else channels
        scale = exposure_scale(meter, config.exposure)
    x = channels * float(scale)
    if config.vignetting is not None:
        if K is None:
            raise ValueError("vignetting needs the camera's K")
        x = x * vignetting_factor(config.vignetting, K, w, h, config.distortion)[..., None]

    fw = config.full_well_electrons
    gain = config.gain_dn_per_electron
    offset = float(config.dark_offset)
    top = config.max_code
    white = config.white_level
    mu = fw * x  # expected photo-electrons (ideal sensor: fraction of full scale)
    expected = np.minimum(mu, fw)
    if config.noise_free:
        electrons = expected
    else:
        rng = noise_rng(seed, config)
        # Cap only keeps Poisson's argument finite: above FW + 10 sigma the well is full anyway.
        cap = 2.0 * fw + 100.0
        electrons = np.minimum(rng.poisson(np.minimum(mu, cap)).astype(np.float64), fw)
        if config.read_noise > 0:
            electrons = electrons + rng.normal(0.0, config.read_noise, size=electrons.shape)

    signal_dn = np.clip(offset + gain * expected, 0.0, top).astype(np.float32)
    reference_e = None if config.noise_free else expected.astype(np.float32)

    if config.encoding == "srgb":
        # Normalised to the white level above the black level; the ratio is exactly 1.0 for
        # gain: null, so the ideal sensor reproduces generator.sensor.legacy.deliver_png16 bit for bit.
        value = np.clip((electrons / fw) * (gain * fw / white), 0.0, 1.0)
        if config.bayer is not None:
            value = demosaic_bilinear(mosaic(value, config.bayer), config.bayer)
        codes = np.rint(srgb_encode(value) * top)
    else:
        codes = np.clip(np.rint(offset + gain * electrons), 0, top)
        if config.bayer is not None:
            codes = mosaic(codes, config.bayer)
            if config.encoding == "linear":
                codes = np.clip(np.rint(demosaic_bilinear(codes, config.bayer)), 0, top)

    if config.bit_depth == 8:
        image = codes.astype(np.uint8)
    else:
        image = (codes.astype(np.uint16) << (16 - config.bit_depth)).astype(np.uint16)
    return Delivered(image=image, bit_depth=config.bit_depth, encoding=config.encoding, bayer=config.bayer,
                     scale=float(scale), signal_dn=signal_dn, electrons=reference_e, black_level=offset,
                     white_level=float(white))


# --------------------------------------------------------------------------------------------
# Distortion (OpenCV radial-tangential k1 k2 p1 p2 k3)


def _coeffs(coeffs) -> tuple[float, float, float, float, float]:
    """(k1, k2, p1, p2, k3) floats from 4 or 5 numbers; None is no distortion (zeros)."""
    c = (0.0,) * 5 if coeffs is None else tuple(float(v) for v in coeffs)
    if len(c) == 4:
        c = (*c, 0.0)
    if len(c) != 5:
        raise ValueError(f"distortion needs (k1, k2, p1, p2[, k3]), got {len(c)} coefficients")
    return c


def distort_points(xy: np.ndarray, coeffs) -> np.ndarray:
    """(..., 2) float normalised camera coordinates (x/z, y/z) → (..., 2) float64 distorted ones."""
    k1, k2, p1, p2, k3 = _coeffs(coeffs)
    xy = np.asarray(xy, dtype=np.float64)
    x, y = xy[..., 0], xy[..., 1]
    r2 = x * x + y * y
    radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
    yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
    return np.stack([xd, yd], axis=-1)


def undistort_points(xy_distorted: np.ndarray, coeffs, iterations: int = 50, tol: float = 1e-12) -> np.ndarray:
    """(..., 2) distorted normalised coordinates → (..., 2) float64 undistorted ones.

    Newton's method on distort(x) = xd with the analytic Jacobian, from x = xd, until every
    residual |distort(x) − xd| is below ``tol`` (normalised units; 1e-12 is ~1e-9 px at
    f = 1000 px) or ``iterations`` steps (realistic lenses need 3 or 4). NaN where it did not
    converge, or where it reached a solution beyond the distortion's fold (a Jacobian that is
    not positive definite): there the model is not invertible.
    """
    c = _coeffs(coeffs)
    target = np.asarray(xy_distorted, dtype=np.float64)
    flat = target.reshape(-1, 2)
    out = np.empty_like(flat)
    chunk = 1 << 16  # cache-sized blocks: several times faster than whole-image temporaries
    for s in range(0, len(flat), chunk):
        out[s : s + chunk] = _undistort_block(flat[s : s + chunk], c, iterations, tol)
    return out.reshape(target.shape)


def _undistort_block(target: np.ndarray, c, iterations: int, tol: float) -> np.ndarray:
    k1, k2, p1, p2, k3 = c
    xt, yt = target[:, 0], target[:, 1]
    x, y = xt.copy(), yt.copy()
    ok = np.zeros(len(xt), dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for step in range(iterations + 1):
            xx, yy, xy = x * x, y * y, x * y
            r2 = xx + yy
            radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
            fx = x * radial + 2.0 * p1 * xy + p2 * (r2 + 2.0 * xx) - xt
            fy = y * radial + p1 * (r2 + 2.0 * yy) + 2.0 * p2 * xy - yt
            dradial = 2.0 * (k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2))  # 2 · d radial / d r²
            a = radial + xx * dradial + 2.0 * p1 * y + 6.0 * p2 * x  # Jacobian [[a, b], [b, d]]
            b = xy * dradial + 2.0 * p1 * x + 2.0 * p2 * y
            d = radial + yy * dradial + 6.0 * p1 * y + 2.0 * p2 * x
            det = a * d - b * b
            ok = (np.abs(fx) < tol) & (np.abs(fy) < tol)
            if step == iterations or ok.all():
                break
            x = x - (d * fx - b * fy) / det
            y = y - (a * fy - b * fx) / det
    ok &= (det > 0) & (a > 0)
    return np.where(ok[:, None], np.stack([x, y], axis=-1), np.nan)


def pixels_to_normalised(uv: np.ndarray, K: np.ndarray) -> np.ndarray:
    """(..., 2) pixels (u, v) → (..., 2) float64 (x, y) with (x, y, 1) = K⁻¹ (u, v, 1) (skew included)."""
    K = np.asarray(K, dtype=np.float64)
    fx, s, cx, fy, cy = K[0, 0], K[0, 1], K[0, 2], K[1, 1], K[1, 2]
    y = (uv[..., 1] - cy) / fy
    x = (uv[..., 0] - cx - s * y) / fx
    return np.stack([x, y], axis=-1)


def normalised_to_pixels(xy: np.ndarray, K: np.ndarray) -> np.ndarray:
    """(..., 2) normalised (x, y) → (..., 2) float64 pixels: (u, v, 1) = K (x, y, 1)."""
    K = np.asarray(K, dtype=np.float64)
    u = K[0, 0] * xy[..., 0] + K[0, 1] * xy[..., 1] + K[0, 2]
    v = K[1, 1] * xy[..., 1] + K[1, 2]
    return np.stack([u, v], axis=-1)


def _undistort_or_fail(xy_distorted: np.ndarray, coeffs, what: str) -> np.ndarray:
    xy = undistort_points(xy_distorted, coeffs)
    if not np.isfinite(xy).all():
        raise UserError(f"distortion {list(_coeffs(coeffs))} is not invertible over {what}: the radial-"
                        "tangential model folds back inside the image (check the signs and sizes of k1, k2, k3)")
    return xy


def distorted_pixel_rays(K: np.ndarray, coeffs, width: int, height: int) -> np.ndarray:
    """(H, W, 3) float64 camera-frame rays (x, y, 1) whose projection through K and the
    distortion is each pixel centre (u, v) = (i, j): the rays to cast for ground truth in the
    distorted image's pixels (as PinholeCamera.pixel_rays_camera without distortion).
    Raises UserError where the distortion cannot be inverted inside the image."""
    v, u = np.mgrid[0:height, 0:width].astype(np.float64)
    xy = _undistort_or_fail(pixels_to_normalised(np.stack([u, v], axis=-1), K), coeffs, "the image")
    return np.concatenate([xy, np.ones((height, width, 1))], axis=-1)


def oversampled_camera(K: np.ndarray, width: int, height: int, coeffs,
                       factor: int) -> tuple[np.ndarray, tuple[int, int]]:
    """(K_over (3, 3) float64, (width_over, height_over)): the pinhole render that covers the
    whole distorted image (pixel edges [−½, W − ½] × [−½, H − ½]) at ``factor`` times the
    resolution, with a margin of at least one render pixel for bilinear sampling.

    K_over = [[f·fx, f·s, f·(cx + ½) − ½ + mx], [0, f·fy, f·(cy + ½) − ½ + my], [0, 0, 1]] with
    integer margins mx, my: without distortion the render's pixel edges align with the output's
    (as PinholeCamera.scaled), so :func:`resample_to_distorted` is then an exact box average.
    Same R and C as the camera.
    """
    K = np.asarray(K, dtype=np.float64)
    f = float(factor)
    if not f >= 1:
        raise ValueError(f"factor must be >= 1, got {factor}")
    # Boundary of the distorted image at quarter-pixel steps: the undistortion maps it to the
    # boundary of the region the render must cover (the map is one-to-one inside the image).
    us = np.arange(-0.5, width - 0.5 + 1e-9, 0.25)
    vs = np.arange(-0.5, height - 0.5 + 1e-9, 0.25)
    edge = np.concatenate([
        np.stack([us, np.full_like(us, -0.5)], -1), np.stack([us, np.full_like(us, height - 0.5)], -1),
        np.stack([np.full_like(vs, -0.5), vs], -1), np.stack([np.full_like(vs, width - 0.5), vs], -1),
    ])
    xy = _undistort_or_fail(pixels_to_normalised(edge, K), coeffs, "the image's border")
    K0 = np.array([[f * K[0, 0], f * K[0, 1], f * (K[0, 2] + 0.5) - 0.5],
                   [0.0, f * K[1, 1], f * (K[1, 2] + 0.5) - 0.5], [0.0, 0.0, 1.0]])
    uv = normalised_to_pixels(xy, K0)
    # +0.25 output px of slack covers the border curve bulging between its samples.
    slack = 1.0 + 0.25 * f
    mx = max(0, math.ceil(slack - uv[:, 0].min()))
    my = max(0, math.ceil(slack - uv[:, 1].min()))
    w_over = math.floor(uv[:, 0].max() + mx + slack) + 2
    h_over = math.floor(uv[:, 1].max() + my + slack) + 2
    K_over = K0.copy()
    K_over[0, 2] += mx
    K_over[1, 2] += my
    return K_over, (int(w_over), int(h_over))


def distorted_sample_positions(K_over: np.ndarray, K: np.ndarray, coeffs, size: tuple[int, int],
                               factor: int) -> np.ndarray:
    """(H, W, factor², 2) float64: where the sub-positions of each distorted output pixel fall
    in the oversampled pinhole render's pixels (u, v). Sub-positions are the centres of a
    factor × factor grid over the pixel [u − ½, u + ½] × [v − ½, v + ½]. Reusable for every
    shot of a camera (the geometry does not change); 16·factor² bytes per output pixel
    (177 MB for 1360 × 904 at factor 3), ~3 s there."""
    return _sample_positions(K_over, K, coeffs, size, factor, 0, size[1])


def _sample_positions(K_over, K, coeffs, size, factor, row0: int, row1: int) -> np.ndarray:
    width = size[0]
    n = int(factor)
    if n < 1 or n != factor:
        raise ValueError(f"factor must be an integer >= 1, got {factor}")
    offsets = (np.arange(n) + 0.5) / n - 0.5
    oy, ox = np.meshgrid(offsets, offsets, indexing="ij")
    sub = np.stack([ox.ravel(), oy.ravel()], axis=-1)  # (n², 2)
    v, u = np.mgrid[row0:row1, 0:width].astype(np.float64)
    uv = np.stack([u, v], axis=-1)[:, :, None, :] + sub[None, None]
    xy = _undistort_or_fail(pixels_to_normalised(uv, K), coeffs, "the image")
    return normalised_to_pixels(xy, K_over)


def bilinear_sample(image: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Sample (h, w, C) ``image`` at (..., 2) pixel positions (OpenCV centres) → (..., C) float64.

    Positions must lie within [0, w − 1] × [0, h − 1] (ValueError otherwise)."""
    img = np.asarray(image, dtype=np.float64)
    if img.ndim == 2:
        img = img[..., None]
    h, w = img.shape[:2]
    u, v = uv[..., 0], uv[..., 1]
    if not (np.all(u >= 0) and np.all(u <= w - 1) and np.all(v >= 0) and np.all(v <= h - 1)):
        raise ValueError("sample positions fall outside the oversampled image (is K_over from oversampled_camera?)")
    u0 = np.minimum(np.floor(u).astype(np.intp), w - 2)
    v0 = np.minimum(np.floor(v).astype(np.intp), h - 2)
    a, b = (u - u0)[..., None], (v - v0)[..., None]
    flat = img.reshape(h * w, -1)
    i = v0 * w + u0
    return ((1 - a) * (1 - b) * flat[i] + a * (1 - b) * flat[i + 1]
            + (1 - a) * b * flat[i + w] + a * b * flat[i + w + 1])


def resample_to_distorted(oversampled_image: np.ndarray, K_over: np.ndarray, K: np.ndarray, coeffs,
                          size: tuple[int, int], factor: int, positions: np.ndarray | None = None) -> np.ndarray:
    """The distorted image, by area averaging of an oversampled pinhole render.

    Each output pixel (the optics' image on the sensor, distorted) is the mean of
    factor × factor sub-positions spread evenly over its footprint; each sub-position is
    undistorted exactly (:func:`undistort_points`) and the render is sampled there bilinearly.

    Accuracy: sub-positions are undistorted exactly (Newton, 1e-12), so nothing is displaced;
    the only approximation is the filter. The effective pixel filter is the output pixel's box
    (a factor²-point quadrature of it) convolved with the bilinear tent (variance 1/6 render
    px²) and the render's own pixel box (1/12 render px² when rendered with a box filter): an
    extra blur of at most 0.5/factor output px rms. Measured (tests/test_sensor_model.py, 1.2 px
    Gaussian spots, k1 = −0.2, factor 3): spot centroids within 0.005 px of those of an exact
    16×16-point area integral, and within 0.011 px of distort_points (the rest is the spot's
    own lens-induced asymmetry); pixel values within 1 % of the spot peak. Without distortion
    and with an integer factor the tent vanishes: an exact box average of the render's pixels.

    Parameters
    ----------
    oversampled_image : (h, w, C) or (h, w) float, linear radiance rendered with K_over
    K_over : (3, 3) from :func:`oversampled_camera`; K : (3, 3) the distorted camera's
    coeffs : (k1, k2, p1, p2, k3); size : (W, H) of the output; factor : sub-positions per side
    positions : optional, :func:`distorted_sample_positions` of the same arguments (reuse per
        camera); without it they are computed row block by row block (bounded memory).

    Returns (H, W, C) or (H, W) float32.
    """
    width, height = size
    img = np.asarray(oversampled_image)
    if positions is not None and positions.shape[:3] != (height, width, int(factor) ** 2):
        raise ValueError(f"positions have shape {positions.shape}, expected ({height}, {width}, {int(factor) ** 2}, 2)")
    out = np.empty((height, width, 1 if img.ndim == 2 else img.shape[2]), dtype=np.float32)
    rows = max(1, 1_000_000 // max(1, width * int(factor) ** 2))  # bound memory per chunk
    for r in range(0, height, rows):
        r1 = min(height, r + rows)
        pos = positions[r:r1] if positions is not None else _sample_positions(K_over, K, coeffs, size, factor, r, r1)
        out[r:r1] = bilinear_sample(img, pos).mean(axis=2)
    return out[..., 0] if img.ndim == 2 else out


def distortion_json(coeffs) -> dict:
    """The camera file's "distortion" entry: OpenCV order, normalised-coordinate convention."""
    if coeffs is None:
        return {"model": "none", "coefficients": []}
    return {"model": "opencv", "coefficients": [float(c) + 0.0 for c in _coeffs(coeffs)],
            "order": "k1 k2 p1 p2 k3",
            "convention": "applied to normalised camera coordinates (x/z, y/z) before K, as cv2.projectPoints"}

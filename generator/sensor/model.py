"""A calibrated sensor model: from rendered radiance to the code values a camera delivers.

numpy and nothing else (no Mitsuba; colour-science only for a ``raw_camera``'s spectral
sensitivities, imported then): the renderer's linear radiance comes in,
the delivered image goes out. The defaults (``SensorConfig()``) are the ideal sensor of
earlier versions — 16-bit sRGB, exposed so that the 99.9th percentile of the brightest channel
reaches full scale, no noise, no vignetting, no mosaic, no distortion — and give bit-identical
PNGs to them (``tests/test_sensor_model.py`` keeps that formula as its reference).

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
     function (IEC 61966-2-1, :func:`srgb_encode`: colour-science's ``cctf_encoding`` to the bit);
     ``code = rint(w' · (2**n − 1))``.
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

Diffraction (optional, ``diffraction: {f_number, pixel_pitch_um}``): before step 2 the radiance
is blurred by the lens's Airy OTF at that f-number, per channel at its effective wavelength
(:mod:`generator.sensor.optics`); the exposure meters the blurred image, as a camera does.

Distortion: the radiance comes in already in the delivered image's pixels (resampled through
the lens distortion by :mod:`generator.cameras.distortion`); the distortion is used here only
for the vignetting's field angle.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from generator.cameras.distortion import field_rays
from generator.scene.sensor import Cos4Vignetting, Distortion, EVExposure, Exposure, SensorConfig, Vignetting
from generator.sensor.optics import diffract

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
        import colour  # lazy: ~0.5 s and ~50 MB to import; only a raw_camera's matrix needs it
    return colour


def srgb_encode(linear: np.ndarray) -> np.ndarray:
    """Linear values in [0, 1] → sRGB-encoded values in [0, 1] (IEC 61966-2-1), float64.

    ``V = 12.92 · L`` for ``L ≤ 0.0031308``, else ``1.055 · L^(1/2.4) − 0.055``: the same float64
    operations as colour-science's ``cctf_encoding(L, function="sRGB")`` (``eotf_inverse_sRGB``,
    whose ``spow`` multiplies ``|L|^(1/2.4)`` by ``sign(L)``, 1 on that branch), so the results are
    bit-identical (``tests/test_sensor_model.py`` compares every 16-bit code and random floats),
    without importing colour-science (about 50 MB and 0.5 s) to render.
    """
    L = np.asarray(linear, dtype=np.float64)
    return np.asarray(np.where(L <= 0.0031308, L * 12.92, 1.055 * np.abs(L) ** (1 / 2.4) - 0.055))


@lru_cache(maxsize=None)
def _camera_rgb_matrix(camera: str) -> tuple[tuple[float, ...], ...]:
    colour = _colour()
    from colour.recovery import MSDS_BASIS_FUNCTIONS_sRGB_MALLETT2019 as basis  # lazy: as in _colour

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
    return _percentile_scale(_channel_max(channels), exposure)


def _channel_max(channels: np.ndarray) -> np.ndarray:
    """(H, W) the largest of the three channels of (H, W, 3): the values of
    ``channels.max(axis=-1)``, one channel at a time instead of along the short last axis
    (20× faster on a block of rows; max is exact, and both propagate NaN)."""
    if channels.shape[-1] != 3:
        return channels.max(axis=-1)
    return np.maximum(np.maximum(channels[..., 0], channels[..., 1]), channels[..., 2])


def _percentile_scale(peak: np.ndarray, exposure: Exposure) -> float:
    """``level / P``, P the percentile of the per-pixel maximum channel ``peak`` (1 for a black image)."""
    level = float(np.percentile(peak, exposure.percentile))
    return exposure.level / level if level > 0 and np.isfinite(level) else 1.0


def metered_scale(rgb_linear: np.ndarray, config: SensorConfig, precision: type | None = None) -> float:
    """:func:`exposure_scale` of :func:`sensor_channels` of ``rgb_linear``, a block of rows at a
    time (the float64 channels of the whole image are never held; the same number).

    ``precision``: the dtype the channels are metered in (None: float64, as
    ``exposure_scale(sensor_channels(rgb_linear, config), config.exposure)``).
    """
    if isinstance(config.exposure, EVExposure):
        return float(2.0**config.exposure.ev)
    rgb_linear = np.asarray(rgb_linear)
    h, w = rgb_linear.shape[:2]
    peak = None
    for rows in row_blocks(h, w):
        channels = sensor_channels(rgb_linear[rows], config)
        block = _channel_max(channels if precision is None else channels.astype(precision))
        if peak is None:
            peak = np.empty((h, w), dtype=block.dtype)
        peak[rows] = block
    return _percentile_scale(peak if peak is not None else np.zeros((h, w)), config.exposure)


def sensor_channels(rgb_linear: np.ndarray, config: SensorConfig) -> np.ndarray:
    """(H, W, 3) float64 signal in the sensor's channels: scene RGB, or M · RGB for a raw_camera.

    Non-finite radiance is made safe: NaN → 0, +inf → a huge value (it saturates); negatives → 0.
    """
    # the values of np.maximum(np.nan_to_num(x, nan=0, posinf=1e30, neginf=0), 0) in fewer passes
    rgb = np.maximum(np.asarray(rgb_linear, dtype=np.float64), 0.0)  # a new array; −inf → 0, NaN stays
    if not np.isfinite(rgb).all():
        rgb[np.isnan(rgb)] = 0.0
        rgb[rgb == np.inf] = 1e30
    if config.encoding == "raw" and config.raw_camera is not None:
        rgb = np.maximum(rgb @ np.ascontiguousarray(camera_rgb_matrix(config.raw_camera).T), 0.0)
    return rgb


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


#: Pixels per block of the pixel-wise steps of :func:`deliver` (exposure, well, noise, ADC,
#: encoding): each float64 temporary is then 1.5 MB instead of the whole image's (30 MB for
#: 1360×904×3, and the sRGB encoding alone holds several at once). Every step is element-wise
#: (or draws its random numbers in row order, as one draw over the image does), so the result does
#: not depend on it; ``tests/test_sensor_model.py`` checks that with tiny blocks.
BLOCK_PIXELS = 1 << 16


def row_blocks(height: int, width: int) -> list[slice]:
    """Row slices of at most :data:`BLOCK_PIXELS` pixels each (at least one row) covering the image."""
    rows = max(1, BLOCK_PIXELS // max(width, 1))
    return [slice(r, min(r + rows, height)) for r in range(0, height, rows)] or [slice(0, 0)]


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

    Memory: the steps after the diffraction (which needs the whole image) run on blocks of rows
    (:func:`row_blocks`), so besides the input and the outputs only a few MB of float64
    temporaries are held; a noisy or Bayer sensor also holds the (H, W, 3) float64 electrons.
    """
    rgb_linear = np.asarray(rgb_linear)
    if rgb_linear.ndim != 3 or rgb_linear.shape[2] != 3:
        raise ValueError(f"rgb_linear must be (H, W, 3), got shape {rgb_linear.shape}")
    if config.diffraction is not None:  # optical: it blurs the light before the well
        d = config.diffraction
        rgb_linear = diffract(rgb_linear, d.f_number, d.pixel_pitch_um, d.wavelengths_nm)
    h, w = rgb_linear.shape[:2]
    if scale is None:
        # Metered in the input's precision, as the ideal sensor always did (bit-identical PNGs).
        scale = metered_scale(rgb_linear, config, rgb_linear.dtype if np.issubdtype(rgb_linear.dtype, np.floating)
                              else None)
    vignetting = None
    if config.vignetting is not None:
        if K is None:
            raise ValueError("vignetting needs the camera's K")
        vignetting = vignetting_factor(config.vignetting, K, w, h, config.distortion)
    fw = config.full_well_electrons
    offset = float(config.dark_offset)
    encode = _ENCODINGS[config.encoding]
    blocks = row_blocks(h, w)
    whole = config.bayer is not None  # the mosaic and the demosaicking need each pixel's neighbours
    signal_dn = np.empty((h, w, 3), dtype=np.float32)
    expected_out = None if config.noise_free else np.empty((h, w, 3), dtype=np.float32)
    electrons = None if config.noise_free and not whole else np.empty((h, w, 3))
    container = np.uint8 if config.bit_depth == 8 else np.uint16
    image = None if whole else np.empty((h, w, 3), dtype=container)
    rng = None if config.noise_free else noise_rng(seed, config)
    for rows in blocks:
        x = sensor_channels(rgb_linear[rows], config) * float(scale)
        if vignetting is not None:
            x = x * vignetting[rows, :, None]
        mu = fw * x  # expected photo-electrons (ideal sensor: fraction of full scale)
        expected = np.minimum(mu, fw)
        signal_dn[rows] = np.clip(offset + config.gain_dn_per_electron * expected, 0.0, config.max_code)
        if config.noise_free:
            if whole:
                electrons[rows] = expected
            else:
                image[rows] = _container(encode(expected, config), config.bit_depth)
        else:  # all Poisson samples first (row order, as one draw), the Gaussian ones below
            expected_out[rows] = expected
            electrons[rows] = _shot_noise(rng, mu, config)
    if not config.noise_free or whole:
        for rows in blocks:
            e = electrons[rows]
            if not config.noise_free and config.read_noise > 0:
                e = e + rng.normal(0.0, config.read_noise, size=e.shape)
                if whole:
                    electrons[rows] = e
            if not whole:
                image[rows] = _container(encode(e, config), config.bit_depth)
        if whole:
            image = _container(encode(electrons, config), config.bit_depth)
    return Delivered(image=image, bit_depth=config.bit_depth, encoding=config.encoding, bayer=config.bayer,
                     scale=float(scale), signal_dn=signal_dn, electrons=expected_out, black_level=offset,
                     white_level=float(config.white_level))


def _container(codes: np.ndarray, bit_depth: int) -> np.ndarray:
    """Codes (float, right-aligned) → the PNG's container: uint8, or uint16 left-aligned (PNG's sBIT convention)."""
    if bit_depth == 8:
        return codes.astype(np.uint8)
    return (codes.astype(np.uint16) << (16 - bit_depth)).astype(np.uint16)


def _shot_noise(rng: np.random.Generator, mu: np.ndarray, config: SensorConfig) -> np.ndarray:
    """Shot noise capped at the full well [e−] (step 4), float64."""
    fw = config.full_well_electrons
    # Cap only keeps Poisson's argument finite: above FW + 10 sigma the well is full anyway.
    cap = 2.0 * fw + 100.0
    return np.minimum(rng.poisson(np.minimum(mu, cap)).astype(np.float64), fw)


def _encode_srgb(electrons: np.ndarray, config: SensorConfig) -> np.ndarray:
    """Codes of the ISP's sRGB output (step 9, srgb): one rounding, at the output."""
    fw, gain = config.full_well_electrons, config.gain_dn_per_electron
    # Normalised to the white level above the black level; the ratio is exactly 1.0 for
    # gain: null, so the ideal sensor reproduces the 16-bit sRGB PNGs of earlier versions bit for bit.
    value = np.clip((electrons / fw) * (gain * fw / config.white_level), 0.0, 1.0)
    if config.bayer is not None:
        value = demosaic_bilinear(mosaic(value, config.bayer), config.bayer)
    return np.rint(srgb_encode(value) * config.max_code)


def _encode_dn(electrons: np.ndarray, config: SensorConfig) -> np.ndarray:
    """Codes of raw and linear output (steps 6–9): the ADC's DN, mosaicked with a Bayer pattern
    (raw), demosaicked and rounded again (linear)."""
    top = config.max_code
    codes = np.clip(np.rint(float(config.dark_offset) + config.gain_dn_per_electron * electrons), 0, top)
    if config.bayer is not None:
        codes = mosaic(codes, config.bayer)
        if config.encoding == "linear":
            codes = np.clip(np.rint(demosaic_bilinear(codes, config.bayer)), 0, top)
    return codes


#: Encoding → codes (float, right-aligned) from the electrons.
_ENCODINGS = {"srgb": _encode_srgb, "linear": _encode_dn, "raw": _encode_dn}

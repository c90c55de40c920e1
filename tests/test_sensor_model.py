"""The sensor model (numpy + colour-science + OpenCV only): photon transfer, code values, Bayer,
determinism, configuration, and the OpenCV radial-tangential distortion with its resampling."""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
import pytest

from generator.cameras import distortion as dist
from generator.errors import UserError
from generator.scene import sensor as sc
from generator.scene.schema import parse_dataclass, to_plain
from generator.sensor import model as sm

# Realistic lens (the example): barrel, slight decentring.
COEFFS = (-0.2, 0.05, 1e-3, -5e-4, 0.0)


def _flat(level: float, shape=(64, 64)) -> np.ndarray:
    return np.full((*shape, 3), level, dtype=np.float32)


# --------------------------------------------------------------------------------------------
# Photon transfer


@pytest.mark.parametrize("params, gain, intercept", [
    # gain: null → (2^12 − 1 − 64) / 10000 = 0.4031 DN/e−; (0.4031 · 10)² + 1/12 = 16.3323 DN²
    (dict(full_well=10000.0, read_noise=10.0, dark_offset=64.0, bit_depth=12), 0.4031, 16.3323),
    # explicit gain, read noise of ~1 DN: the ADC's 1/12 DN² matters: (0.25 · 4)² + 1/12 = 1.0833 DN²
    (dict(full_well=20000.0, gain=0.25, read_noise=4.0, dark_offset=256.0, bit_depth=14), 0.25, 1.0833),
])
def test_photon_transfer_line_matches_the_model(params, gain, intercept):
    """Flat patches at 10 levels: var(DN) against mean(DN) − offset is a line whose slope is the
    gain (DN/e−) and whose intercept is (gain · read noise)² + 1/12 DN², within 5 % (EMVA 1288's
    photon transfer, σ²_y = K·μ_y' + K²·σ²_d + 1/12). The expected gain and intercept are worked
    out by hand from the configuration's numbers above, not taken from the code under test."""
    config = sc.SensorConfig(exposure=sc.EVExposure(mode="ev", ev=0.0), encoding="raw", **params)
    levels = np.array([0.0, 0.01, 0.02, 0.05, 0.1, 0.2, 0.35, 0.5, 0.65, 0.8])  # fractions of full well
    rows = 96
    rgb = np.repeat(levels, rows)[:, None, None] * np.ones((1, 128, 3), dtype=np.float32)
    out = sm.deliver(rgb, config, seed=7)
    dn = out.code_values.astype(np.float64)
    means = np.array([dn[i * rows : (i + 1) * rows].mean() for i in range(len(levels))])
    variances = np.array([dn[i * rows : (i + 1) * rows].var(ddof=1) for i in range(len(levels))])
    # the model's own line is the hand-worked one (4 decimals) ...
    assert sm.photon_transfer_model(config) == pytest.approx((gain, intercept), abs=1e-4)
    assert config.gain_dn_per_electron == pytest.approx(gain, abs=1e-4)
    signal = means - params["dark_offset"]
    # Weighted fit: a sample variance's spread is proportional to the variance itself.
    w = 1.0 / (gain * signal + intercept)
    A = np.stack([signal, np.ones_like(signal)], axis=-1) * w[:, None]
    slope, fitted_intercept = np.linalg.lstsq(A, variances * w, rcond=None)[0]
    # ... and the delivered code values follow it
    assert slope == pytest.approx(gain, rel=0.05)
    assert fitted_intercept == pytest.approx(intercept, rel=0.05)
    # The means follow the gain too (the photon-transfer "signal" axis): gain · level · full well.
    assert np.allclose(signal, gain * levels * params["full_well"], rtol=2e-3, atol=0.05)


def test_saturation_holds_at_the_full_well():
    config = sc.SensorConfig(exposure=sc.EVExposure(mode="ev", ev=0.0), encoding="raw", full_well=5000.0,
                             read_noise=0.0, bit_depth=12)
    out = sm.deliver(_flat(3.0), config, seed=1)
    assert np.all(out.code_values == 4095)  # 3× the full well: every pixel saturated, no noise left
    assert np.all(out.electrons == 5000.0)


# --------------------------------------------------------------------------------------------
# Code values


def _png16_reference(rgb: np.ndarray) -> tuple[np.ndarray, float]:
    """The PNG of earlier versions, by its definition: (H, W, 3) float32 radiance scaled so that
    the 99.9th percentile of the per-pixel maximum channel is 1, clipped to [0, 1], sRGB-encoded
    (IEC 61966-2-1), rounded to 16 bit → (uint16 image, scale)."""
    level = float(np.percentile(rgb.max(axis=-1), 99.9))
    scale = 1.0 / level if level > 0 and np.isfinite(level) else 1.0
    encoded = _colour_srgb(np.clip(rgb.astype(np.float64) * scale, 0.0, 1.0))
    return np.round(encoded * 65535.0).astype(np.uint16), scale


def _colour_srgb(linear: np.ndarray) -> np.ndarray:
    """colour-science's sRGB encoding (IEC 61966-2-1), the reference of sm.srgb_encode."""
    import colour

    return np.asarray(colour.cctf_encoding(linear, function="sRGB"))


def test_srgb_encode_is_colour_sciences_to_the_bit():
    """sm.srgb_encode (no colour-science at render time) equals colour.cctf_encoding(..., "sRGB")
    bit for bit: on every 16-bit code value's linear level, 10^6 uniform floats in [0, 1], the
    values around the 0.0031308 breakpoint, and out-of-range, tiny and float32 inputs."""
    rng = np.random.default_rng(0)
    codes = np.arange(2**16, dtype=np.float64) / 65535.0
    knee = 0.0031308 + np.arange(-50, 51) * np.spacing(0.0031308)  # the 50 floats each side of the breakpoint
    odd = np.array([0.0, -0.0, 1.0, 1e-300, 5e-324, 2.0, 1e30, np.inf, -1e-3, -2.0, np.nan])
    for values in (codes, rng.random(10**6), knee, odd, rng.random((7, 9, 3)), codes.astype(np.float32)):
        ours, theirs = sm.srgb_encode(values), _colour_srgb(values)
        assert ours.dtype == theirs.dtype == np.float64 and ours.shape == theirs.shape
        assert np.array_equal(ours, theirs, equal_nan=True)
    assert sm.srgb_encode(0.5) == _colour_srgb(0.5) and np.ndim(sm.srgb_encode(0.5)) == 0
    # and the 16-bit PNG codes they give, one per input level: equal (checked above), and monotone
    assert np.all(np.diff(np.rint(sm.srgb_encode(codes) * 65535.0)) >= 0)


# Sensors covering every branch of deliver(): ideal, noisy, Bayer (raw and demosaiced), raw
# camera, vignetting, 8/12/14 bit, percentile and EV exposure.
BLOCK_SENSORS = [
    sc.SensorConfig(),
    sc.SensorConfig(full_well=20000.0, read_noise=6.0, dark_offset=64.0, bit_depth=12),
    sc.SensorConfig(full_well=5000.0, bit_depth=8, exposure=sc.EVExposure(mode="ev", ev=-1.0)),
    sc.SensorConfig(full_well=20000.0, read_noise=6.0, dark_offset=64.0, bit_depth=14, encoding="raw", bayer="RGGB"),
    sc.SensorConfig(full_well=20000.0, read_noise=3.0, bit_depth=12, encoding="linear", bayer="GBRG",
                    vignetting=sc.Cos4Vignetting(model="cos4", strength=0.8)),
    sc.SensorConfig(encoding="srgb", bayer="BGGR", bit_depth=8),
    sc.SensorConfig(full_well=10000.0, read_noise=2.0, encoding="raw", raw_camera="Nikon 5100 (NPL)",
                    exposure=sc.PercentileExposure(percentile=50.0, level=0.8)),
]


@pytest.mark.parametrize("config", BLOCK_SENSORS, ids=range(len(BLOCK_SENSORS)))
def test_deliver_does_not_depend_on_its_block_size(config, monkeypatch):
    """deliver() runs in blocks of rows (sm.BLOCK_PIXELS) to bound its memory: blocks of one
    pixel (one row), of 2.5 rows and the whole image give bit-identical images, references,
    exposure, and the same noise (drawn in row order: all Poisson samples, then all Gaussian ones)."""
    rgb = (np.random.default_rng(9).random((23, 17, 3)) ** 2 * 1.5).astype(np.float32)
    rgb[4, 5] = np.nan
    K = np.array([[30.0, 0.0, 8.0], [0.0, 30.0, 11.0], [0.0, 0.0, 1.0]])
    monkeypatch.setattr(sm, "BLOCK_PIXELS", 10**9)
    whole = sm.deliver(rgb, config, seed=5, K=K)
    assert len(sm.row_blocks(23, 17)) == 1
    for pixels in (1, 42):
        monkeypatch.setattr(sm, "BLOCK_PIXELS", pixels)
        assert len(sm.row_blocks(23, 17)) == (23 if pixels == 1 else 12)
        blocked = sm.deliver(rgb, config, seed=5, K=K)
        assert blocked.image.dtype == whole.image.dtype and np.array_equal(blocked.image, whole.image)
        assert np.array_equal(blocked.signal_dn, whole.signal_dn) and blocked.scale == whole.scale
        assert (blocked.electrons is None) == config.noise_free
        if blocked.electrons is not None:
            assert np.array_equal(blocked.electrons, whole.electrons)
        assert sm.metered_scale(rgb, config) == sm.exposure_scale(sm.sensor_channels(rgb, config), config.exposure)


def test_ideal_delivery_holds_a_few_blocks_not_the_image():
    """The ideal sensor's peak numpy memory (tracemalloc) for a 768×1024 image: its outputs (the
    uint16 PNG, 6 B/px, and the float32 signal_dn, 12 B/px: 14 MiB together) plus blocks of
    1.5 MB temporaries: 24 MiB measured, under 30 MiB asserted. The whole-image float64 chain of
    earlier versions peaked at about 230 B/px (173 MiB here)."""
    import tracemalloc

    rgb = (np.random.default_rng(1).random((768, 1024, 3)) ** 3).astype(np.float32)
    sm.deliver(rgb[:4], sc.SensorConfig(), seed=0)  # first-call allocations (caches) outside the trace
    tracemalloc.start()
    try:
        out = sm.deliver(rgb, sc.SensorConfig(), seed=0)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert out.image.shape == (768, 1024, 3)
    assert peak < 30 * 2**20, f"{peak / 2**20:.1f} MiB"



def test_ideal_sensor_is_todays_png16():
    rng = np.random.default_rng(3)
    rgb = (rng.random((40, 50, 3)) ** 3 * 2.0).astype(np.float32)
    expected, scale = _png16_reference(rgb)
    out = sm.deliver(rgb, sc.SensorConfig(), seed=0)
    assert out.image.dtype == np.uint16
    assert np.array_equal(out.image, expected) and out.scale == scale


def test_8bit_srgb_code_of_half_full_well():
    """Radiance 1.0 at ev −1 is exactly 50 % of the full well → round(255 · sRGB(0.5)).

    sRGB(0.5) = 1.055 · 0.5^(1/2.4) − 0.055 = 0.735357; × 255 = 187.52 → 188."""
    by_hand = round(255 * (1.055 * 0.5 ** (1 / 2.4) - 0.055))
    assert by_hand == 188
    ideal = sc.SensorConfig(exposure=sc.EVExposure(mode="ev", ev=-1.0), bit_depth=8)
    out = sm.deliver(_flat(1.0), ideal, seed=0)
    assert out.image.dtype == np.uint8 and np.all(out.image == 188)
    # With noise and a dark offset: the ISP subtracts the black level; the median stays at 188.
    noisy = sc.SensorConfig(exposure=sc.EVExposure(mode="ev", ev=-1.0), bit_depth=8, full_well=20000.0,
                            read_noise=5.0, dark_offset=16.0)
    out = sm.deliver(_flat(1.0, (128, 128)), noisy, seed=0)
    assert np.median(out.image) == 188 and 0.5 < out.image.astype(float).std() < 1.5


def test_linear_12bit_code_is_left_aligned():
    # ideal, offset 64: DN = 64 + 0.25 · (4095 − 64) = 1071.75 → 1072, stored 1072 · 16
    config = sc.SensorConfig(exposure=sc.EVExposure(mode="ev", ev=-2.0), encoding="linear", bit_depth=12,
                             dark_offset=64.0)
    out = sm.deliver(_flat(1.0), config, seed=0)
    assert out.image.dtype == np.uint16 and out.shift == 4
    assert np.all(out.code_values == 1072) and np.all(out.image == 1072 * 16)
    assert np.allclose(out.signal_dn, 1071.75) and out.electrons is None
    # with a real sensor: gain 1 DN/e−, 1000 e− → mean 1064 DN; noiseless reference exact
    real = sc.SensorConfig(exposure=sc.EVExposure(mode="ev", ev=-2.0), encoding="raw", bit_depth=12,
                           dark_offset=64.0, full_well=4000.0, gain=1.0, read_noise=2.0)
    out = sm.deliver(_flat(1.0, (128, 128)), real, seed=0)
    assert np.allclose(out.signal_dn, 1064.0) and np.allclose(out.electrons, 1000.0)
    assert out.code_values.mean() == pytest.approx(1064.0, abs=0.3)
    assert out.white_level == 4000.0 and out.black_level == 64.0


def test_percentile_exposure_level():
    rgb = np.linspace(0, 1, 1000, dtype=np.float32).reshape(10, 100, 1).repeat(3, axis=-1)
    config = sc.SensorConfig(exposure=sc.PercentileExposure(percentile=50.0, level=0.25), encoding="linear")
    out = sm.deliver(rgb, config, seed=0)
    assert out.scale == pytest.approx(0.25 / 0.5, rel=1e-6)


def test_vignetting_cos4():
    K = np.array([[100.0, 0.0, 50.0], [0.0, 100.0, 20.0], [0, 0, 1]])
    V = sm.vignetting_factor(sc.Cos4Vignetting(model="cos4"), K, 151, 41)
    assert V[20, 50] == 1.0 and V[20, 150] == pytest.approx(0.25)  # tan θ = 1: cos⁴ = 1/4
    half = sm.vignetting_factor(sc.Cos4Vignetting(model="cos4", strength=0.5), K, 151, 41)
    assert half[20, 150] == pytest.approx(0.625)
    config = sc.SensorConfig(exposure=sc.EVExposure(mode="ev", ev=-1.0), encoding="linear",
                             vignetting=sc.Cos4Vignetting(model="cos4"))
    out = sm.deliver(_flat(1.0, (41, 151)), config, seed=0, K=K)
    assert out.signal_dn[20, 150, 1] / out.signal_dn[20, 50, 1] == pytest.approx(0.25)
    radial = sm.vignetting_factor(sc.RadialVignetting(model="radial", coefficients=(-0.3, 0.05, 0.0)), K, 151, 41)
    assert radial[20, 150] == pytest.approx(0.75)
    with pytest.raises(ValueError):
        sm.deliver(_flat(1.0), config, seed=0)  # vignetting needs K


# --------------------------------------------------------------------------------------------
# Bayer


@pytest.mark.parametrize("pattern", ["RGGB", "BGGR", "GRBG", "GBRG"])
def test_bayer_keeps_the_right_channel(pattern):
    rng = np.random.default_rng(5)
    rgb = rng.random((12, 10, 3)).astype(np.float32)
    config = sc.SensorConfig(exposure=sc.EVExposure(mode="ev", ev=0.0), encoding="raw", full_well=10000.0,
                             read_noise=3.0, bit_depth=14)
    full = sm.deliver(rgb, config, seed=11).code_values
    mosaic = sm.deliver(rgb, replace(config, bayer=pattern), seed=11).code_values
    assert mosaic.shape == (12, 10)
    letters = {"R": 0, "G": 1, "B": 2}
    for v in range(12):
        for u in range(10):
            channel = letters[pattern[2 * (v % 2) + (u % 2)]]  # pattern letters: row 0 then row 1
            assert mosaic[v, u] == full[v, u, channel]


def test_demosaiced_outputs_of_a_flat_patch_stay_flat():
    for encoding in ("linear", "srgb"):
        config = sc.SensorConfig(exposure=sc.EVExposure(mode="ev", ev=0.0), encoding=encoding, bayer="RGGB")
        out = sm.deliver(np.broadcast_to(np.float32([0.2, 0.5, 0.8]), (9, 11, 3)).copy(), config, seed=0)
        plain = sm.deliver(np.broadcast_to(np.float32([0.2, 0.5, 0.8]), (9, 11, 3)).copy(),
                           sc.SensorConfig(exposure=config.exposure, encoding=encoding), seed=0)
        assert out.image.shape == (9, 11, 3) and np.array_equal(out.image, plain.image)


# --------------------------------------------------------------------------------------------
# Determinism and configuration


def test_noise_is_deterministic_from_the_seed():
    config = sc.SensorConfig(full_well=8000.0, read_noise=6.0, dark_offset=32.0, bit_depth=12, encoding="raw")
    rgb = np.random.default_rng(0).random((32, 32, 3)).astype(np.float32)
    a, b = sm.deliver(rgb, config, seed=42), sm.deliver(rgb, config, seed=42)
    assert np.array_equal(a.image, b.image)
    assert not np.array_equal(a.image, sm.deliver(rgb, config, seed=43).image)
    other = replace(config, noise_seed=1)
    assert not np.array_equal(a.image, sm.deliver(rgb, other, seed=42).image)
    assert np.array_equal(a.signal_dn, sm.deliver(rgb, config, seed=43).signal_dn)  # the reference is noiseless


def test_config_parses_and_round_trips():
    data = {"exposure": {"mode": "ev", "ev": -1.5}, "full_well": 20000, "read_noise": 3, "dark_offset": 64,
            "bit_depth": 12, "encoding": "raw", "bayer": "RGGB", "raw_camera": "Nikon 5100 (NPL)",
            "vignetting": {"model": "cos4", "strength": 0.7}, "distortion": list(COEFFS), "oversample": 2}
    config = parse_dataclass(sc.SensorConfig, data, "sensor")
    assert config.exposure == sc.EVExposure(mode="ev", ev=-1.5) and config.distortion == COEFFS
    assert parse_dataclass(sc.SensorConfig, to_plain(config), "sensor") == config
    assert parse_dataclass(sc.SensorConfig, {}, "sensor") == sc.IDEAL_SENSOR
    assert to_plain(sc.IDEAL_SENSOR)["exposure"] == {"mode": "percentile", "percentile": 99.9, "level": 1.0}
    bad = [({"read_noise": 2.0}, "sensor.read_noise"), ({"bit_depth": 10}, "sensor.bit_depth"),
           ({"exposure": {"mode": "ev"}}, "sensor.exposure"), ({"bayer": "RGBG"}, "sensor.bayer"),
           ({"dark_offset": 300, "bit_depth": 8}, "sensor.dark_offset"), ({"gian": 1}, "sensor"),
           ({"raw_camera": "Nikon 5100 (NPL)"}, "sensor.raw_camera"), ({"distortion": [0.1, 0.0]}, "sensor.distortion")]
    for value, path in bad:
        with pytest.raises(UserError) as err:
            parse_dataclass(sc.SensorConfig, value, "sensor")
        assert err.value.path == path, (value, err.value)


def test_raw_camera_matrix():
    import colour

    for name in ("Nikon 5100 (NPL)", "Sigma SDMerill (NPL)"):
        assert name in colour.MSDS_CAMERA_SENSITIVITIES
        M = sm.camera_rgb_matrix(name)
        assert (M @ np.ones(3)).max() == pytest.approx(1.0) and np.linalg.cond(M) < 50
    M = sm.camera_rgb_matrix("Nikon 5100 (NPL)")
    config = sc.SensorConfig(exposure=sc.EVExposure(mode="ev", ev=0.0), encoding="raw",
                             raw_camera="Nikon 5100 (NPL)")
    out = sm.deliver(_flat(0.5, (4, 4)), config, seed=0)
    assert np.allclose(out.signal_dn[0, 0], 65535 * 0.5 * M.sum(axis=1), rtol=1e-6)


# --------------------------------------------------------------------------------------------
# Distortion


def _K(width=640, height=480, f=500.0):
    return np.array([[f, 0.0, (width - 1) / 2 + 3.2], [0.0, f * 1.01, (height - 1) / 2 - 2.1], [0, 0, 1]])


def test_distort_points_is_opencv():
    K = _K()
    rng = np.random.default_rng(1)
    xy = rng.uniform(-0.7, 0.7, (500, 2))
    uv = dist.normalised_to_pixels(dist.distort_points(xy, COEFFS), K)
    points = np.concatenate([xy, np.ones((500, 1))], axis=-1)
    ref, _ = cv2.projectPoints(points, np.zeros(3), np.zeros(3), K, np.array(COEFFS))
    assert np.abs(uv - ref[:, 0]).max() < 1e-9


def test_distortion_round_trips_over_the_whole_image():
    width, height = 640, 480
    K = _K(width, height)
    f = K[0, 0]
    rays = dist.distorted_pixel_rays(K, COEFFS, width, height)  # undistort every pixel centre
    v, u = np.mgrid[0:height, 0:width].astype(np.float64)
    back = dist.normalised_to_pixels(dist.distort_points(rays[..., :2], COEFFS), K)
    err_ud = np.hypot(back[..., 0] - u, back[..., 1] - v).max()  # undistort → distort, px
    # distort → undistort: a regular grid of undistorted points over the whole image's field
    lo, hi = rays[..., :2].reshape(-1, 2).min(axis=0), rays[..., :2].reshape(-1, 2).max(axis=0)
    xy = np.stack(np.meshgrid(np.linspace(lo[0], hi[0], 641), np.linspace(lo[1], hi[1], 481)), axis=-1)
    again = dist.undistort_points(dist.distort_points(xy, COEFFS), COEFFS)
    err_du = (np.hypot(*(again - xy).reshape(-1, 2).T) * f).max()
    assert err_ud < 0.01 and err_du < 0.01
    assert err_ud < 1e-8 and err_du < 1e-8  # Newton converges to 1e-12 in normalised units
    # cv2 agrees that these rays land on the pixel centres
    ref, _ = cv2.projectPoints(rays.reshape(-1, 3), np.zeros(3), np.zeros(3), K, np.array(COEFFS))
    assert np.abs(ref[:, 0] - np.stack([u, v], -1).reshape(-1, 2)).max() < 1e-8


def test_folding_distortion_is_refused():
    with pytest.raises(UserError, match="not invertible"):
        dist.distorted_pixel_rays(_K(), (-1.0, 0.0, 0.0, 0.0, 0.0), 640, 480)  # folds at r = 0.577 < 0.8


def test_oversampled_camera_without_distortion_aligns_pixel_edges():
    K = np.array([[150.0, 0.0, 79.5], [0.0, 150.0, 59.5], [0, 0, 1]])
    K_over, (w, h) = dist.oversampled_camera(K, 160, 120, (0.0, 0.0, 0.0, 0.0, 0.0), 3)
    mx, my = K_over[0, 2] - (3 * 80 - 0.5), K_over[1, 2] - (3 * 60 - 0.5)
    assert mx == int(mx) and my == int(my) and mx >= 1 and my >= 1
    assert w >= 480 + 2 * mx and h >= 360 + 2 * my
    rng = np.random.default_rng(2)
    over = rng.random((h, w, 2))
    out = dist.resample_to_distorted(over, K_over, K, (0.0, 0.0, 0.0, 0.0, 0.0), (160, 120), 3)
    mx, my = int(mx), int(my)
    box = over[my : my + 360, mx : mx + 480].reshape(120, 3, 160, 3, 2).mean(axis=(1, 3))
    assert np.abs(out - box).max() < 1e-6  # an exact box average


def test_resample_lands_features_where_distort_points_says():
    """Gaussian spots at known undistorted positions, rendered analytically in the oversampled
    pinhole image, resampled through the distortion: centroids within 0.05 px of distort_points."""
    width, height, factor = 160, 120, 3
    K = np.array([[150.0, 0.0, 82.3], [0.0, 148.0, 57.6], [0, 0, 1]])  # off-centre, fx ≠ fy
    K_over, (w_over, h_over) = dist.oversampled_camera(K, width, height, COEFFS, factor)
    # spot centres: a grid over the image, given as distorted pixels → their undistorted rays
    gu, gv = np.meshgrid(np.linspace(12, width - 13, 6), np.linspace(12, height - 13, 5))
    xy_spots = dist.undistort_points(dist.pixels_to_normalised(np.stack([gu.ravel(), gv.ravel()], -1), K), COEFFS)
    sigma = 1.2 / 150.0  # 1.2 output px, normalised
    vo, uo = np.mgrid[0:h_over, 0:w_over].astype(np.float64)
    xy_over = dist.pixels_to_normalised(np.stack([uo, vo], -1), K_over)
    over = np.zeros((h_over, w_over))
    for x, y in xy_spots:
        over += np.exp(-((xy_over[..., 0] - x) ** 2 + (xy_over[..., 1] - y) ** 2) / (2 * sigma**2))
    image = dist.resample_to_distorted(over, K_over, K, COEFFS, (width, height), factor)
    predicted = dist.normalised_to_pixels(dist.distort_points(xy_spots, COEFFS), K)
    errors = []
    v, u = np.mgrid[0:height, 0:width].astype(np.float64)
    for pu, pv in predicted:
        win = (np.abs(u - pu) <= 6) & (np.abs(v - pv) <= 6)
        weight = image[win]
        centroid = np.array([(u[win] * weight).sum(), (v[win] * weight).sum()]) / weight.sum()
        errors.append(np.hypot(*(centroid - (pu, pv))))
    assert max(errors) < 0.05, max(errors)


def test_distortion_json():
    entry = dist.distortion_json(COEFFS)
    assert entry["model"] == "opencv" and entry["coefficients"] == list(COEFFS)
    assert dist.distortion_json(None) == {"model": "none", "coefficients": []}


def test_sensor_channels_and_channel_max_keep_their_values():
    """The faster forms in the sensor model give the values of the ones they replaced:
    ``sensor_channels`` = max(nan_to_num(x, nan=0, posinf=1e30, neginf=0), 0) on every kind of
    value (NaN, ±inf, negatives, −0, huge), and the per-pixel channel maximum = max(axis=-1)."""
    from generator.scene.sensor import IDEAL_SENSOR
    from generator.sensor.model import _channel_max, sensor_channels

    rng = np.random.default_rng(5)
    x = rng.gamma(2.0, 0.3, (40, 50, 3)).astype(np.float32)
    x.flat[:8] = [np.nan, np.inf, -np.inf, -1.0, -0.0, 3e38, 0.0, 1e-45]
    expected = np.maximum(np.nan_to_num(x.astype(np.float64), nan=0.0, posinf=1e30, neginf=0.0), 0.0)
    got = sensor_channels(x, IDEAL_SENSOR)
    assert got.dtype == np.float64 and got.tobytes() == expected.tobytes()
    finite = rng.gamma(2.0, 0.3, (40, 50, 3)).astype(np.float32)  # no special values: the other branch
    assert sensor_channels(finite, IDEAL_SENSOR).tobytes() == np.maximum(finite.astype(np.float64), 0.0).tobytes()
    assert _channel_max(got).tobytes() == got.max(axis=-1).tobytes()
    with_nan = got.copy()
    with_nan[3, 4, 1] = np.nan
    assert np.array_equal(_channel_max(with_nan), with_nan.max(axis=-1), equal_nan=True)
    assert np.isnan(_channel_max(with_nan)[3, 4])

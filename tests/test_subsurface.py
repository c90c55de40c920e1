"""Subsurface scattering of plaster (material.mean_free_path_mm): a flat slab under projected
sinusoidal stripes keeps the modulation that Jensen et al. 2001's model predicts (dipole
diffusion plus single scattering), in both models — ``volumetric`` (random walks in a medium;
as bright as the exact transport theory says) and ``diffusion`` (the dipole's kernel over a
Lambertian render; as bright as the Lambertian slab, and as noise-free) — and its truth layers
are those of the same slab with a Lambertian surface."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from generator import io
from generator.dataset import reader as dataset
from generator.errors import UserError
from generator.pipeline import render_dataset
from generator.render import subsurface as diffusion
from generator.render.scene import SUBSURFACE_MAX_DEPTH, bsdf_dict, integrator_dict, medium_dict
from generator.scene import subsurface
from generator.scene.load import scene_from_data

MFP_MM = 0.3  # reduced mean free path of the test material
ALBEDO = 0.8
PERIODS_MM = (0.5, 1.0, 2.0, 4.0)
DIST = 0.3  # projector and camera height above the slab, metres
PW = 512  # projector pixels (square), covering 50 mm of the slab
PF = DIST * PW / 0.050
CW, CH = 128, 16  # camera pixels, covering 8 mm x 1 mm
CF = DIST * CW / 0.008


def _pattern(period_mm: float | None) -> np.ndarray:
    """The projector frame: cos stripes of ``period_mm`` on the slab along world x (None: white)."""
    x = (np.arange(PW) - (PW - 1) / 2) * DIST / PF  # metres on the slab at each pixel centre
    row = np.ones(PW) if period_mm is None else 0.5 + 0.5 * np.cos(2 * np.pi * x / (period_mm * 1e-3))
    return np.repeat(np.repeat(row[None, :, None], PW, 0), 3, 2).astype(np.float32)


def _scene(material: dict, patterns: dict[str, str]) -> dict:
    return {
        "name": "subsurface-slab",
        "objects": [{"id": "slab", "shape": "box", "center": [0, 0, -0.01], "size": [0.06, 0.06, 0.02],
                     "material": material}],
        "projectors": [{"id": "lcd", "pattern": "white.exr", "filter": "bilinear", "brightness": DIST ** 2,
                        "intrinsics": {"width": PW, "height": PW, "fx": PF, "fy": PF,
                                       "cx": (PW - 1) / 2, "cy": (PW - 1) / 2},
                        "pose": {"position": [0, 0, DIST], "look_at": [0, 0, 0], "up": [0, 1, 0]}}],
        # straight down, 1 mm beside the projector: stripes of one period all across the image
        "cameras": [{"id": "cam", "intrinsics": {"width": CW, "height": CH, "fx": CF, "fy": CF,
                                                 "cx": (CW - 1) / 2, "cy": (CH - 1) / 2},
                     "pose": {"position": [0, 0.001, DIST], "look_at": [0, 0.001, 0], "up": [0, 1, 0]}}],
        "shots": [{"id": name, "projector": "lcd", "pattern": file, "lights": []} for name, file in patterns.items()],
        # independent: ldsampler's samples are correlated across the pixels of a long random walk
        # (this slab read 6 % too bright with it at 64 spp, 1-2 % with independent, docs/conventions.md)
        "render": {"spp": 256, "seed": 0, "sampler": "independent", "pack_channels": False},
    }


@pytest.fixture(scope="module")
def slabs(tmp_path_factory, mitsuba):
    """The slab rendered twice: Lambertian plaster and subsurface plaster, same light."""
    tmp = tmp_path_factory.mktemp("subsurface")
    patterns = _patterns(tmp)
    out = {}
    for kind, material in (("lambert", {"type": "plaster", "albedo": ALBEDO}),
                           ("subsurface", {"type": "plaster", "albedo": ALBEDO, "mean_free_path_mm": MFP_MM,
                                           "subsurface_model": "volumetric"})):
        path = tmp / f"{kind}.yaml"
        path.write_text(yaml.safe_dump(_scene(material, patterns)))
        out[kind] = dataset.load(render_dataset(path, tmp / kind))
    return out


def _patterns(tmp) -> dict[str, str]:
    """The white frame and one stripe frame per period, written to ``tmp``: shot name → file."""
    patterns = {"white": "white.exr"}
    io.write_exr_rgb(tmp / "white.exr", _pattern(None))
    for p in PERIODS_MM:
        name = f"p{p:g}".replace(".", "_")
        io.write_exr_rgb(tmp / f"{name}.exr", _pattern(p))
        patterns[name] = f"{name}.exr"
    return patterns


# The diffusion model's slab is seen 16 mm square (0.125 mm pixels): its kernel reaches 5.4 mm
# (99 % of the light at ℓ' = 0.3 mm), which the 1 mm tall strip above would cut.
WIDE_PX, WIDE_MM = 128, 16.0
FINE_MFP_MM = 0.05  # pixels 2.5 times ℓ': the kernel's core lies within one pixel


TILT_DEG = 60  # the tilted view: pixels see patches twice as long along x


def _wide(material: dict, patterns: dict[str, str], tilt_deg: float = 0) -> dict:
    scene = _scene(material, patterns)
    if tilt_deg:  # the camera turned about y, looking at the slab's centre
        t = np.radians(tilt_deg)
        scene["cameras"][0]["pose"] = {"position": [DIST * float(np.sin(t)), 0.0, DIST * float(np.cos(t))],
                                       "look_at": [0, 0, 0], "up": [0, 1, 0]}
    f = DIST * WIDE_PX / (WIDE_MM * 1e-3)
    c = (WIDE_PX - 1) / 2
    scene["cameras"][0]["intrinsics"] = {"width": WIDE_PX, "height": WIDE_PX, "fx": f, "fy": f, "cx": c, "cy": c}
    scene["render"] = {"spp": 64, "seed": 0, "pack_channels": False}  # ldsampler: Lambertian renders
    return scene


@pytest.fixture(scope="module")
def wide(tmp_path_factory, mitsuba):
    """The wide slab: Lambertian, and with the diffusion model at ℓ' = 0.3 mm and 0.05 mm; and
    seen TILT_DEG off its normal, Lambertian and at ℓ' = 0.3 mm."""
    tmp = tmp_path_factory.mktemp("diffusion")
    patterns = _patterns(tmp)
    out = {}
    for kind, mfp, tilt in (("lambert", None, 0), ("coarse", MFP_MM, 0), ("fine", FINE_MFP_MM, 0),
                            ("tilted_lambert", None, TILT_DEG), ("tilted", MFP_MM, TILT_DEG)):
        material = {"type": "plaster", "albedo": ALBEDO, **({"mean_free_path_mm": mfp} if mfp else {})}
        path = tmp / f"{kind}.yaml"
        path.write_text(yaml.safe_dump(_wide(material, patterns, tilt)))
        out[kind] = dataset.load(render_dataset(path, tmp / kind))
    return out


def _wide_modulation(data, image: np.ndarray, period_mm: float) -> float:
    """Amplitude / mean of the least-squares sinusoid of the known period against the slab's x
    (the truth's position) over the central 64 rows and 96 columns of the wide view."""
    x = data.truth("cam", "position")[32:96, 16:112, 0].astype(np.float64).ravel() * 1e3 / period_mm
    design = np.stack([np.ones_like(x), np.cos(2 * np.pi * x), np.sin(2 * np.pi * x)], axis=1)
    c = np.linalg.lstsq(design, image[32:96, 16:112, 0].astype(np.float64).ravel(), rcond=None)[0]
    return float(np.hypot(c[1], c[2]) / c[0])


@pytest.mark.parametrize("kind, mfp, tolerance", [("coarse", MFP_MM, 0.012), ("fine", FINE_MFP_MM, 0.02),
                                                  ("tilted", MFP_MM, 0.015)])
def test_diffusion_model_keeps_jensen_s_modulation(wide, kind, mfp, tolerance):
    """Measured (64 spp): ℓ' = 0.3 mm 0.146, 0.221, 0.402, 0.645 at periods 0.5, 1, 2, 4 mm against
    the model's 0.147, 0.223, 0.402, 0.638; ℓ' = 0.05 mm (pixels 2.5 ℓ') 0.530, 0.754, 0.910, 0.975
    against 0.539, 0.761, 0.906, 0.971; seen 60° off the normal (the Lambertian keeps only 0.56 at
    0.5 mm) 0.156, 0.220, 0.399, 0.640: the kernel is the model, and its distances are the
    surface's, so only the pixels' discretisation (each pixel's patch weighted by R_d's mean over
    an annulus) parts them."""
    albedo = subsurface.single_scattering_albedo(ALBEDO)
    base = "tilted_lambert" if kind == "tilted" else "lambert"
    for p in PERIODS_MM:
        shot = "cam__" + f"p{p:g}".replace(".", "_")
        lambert = _wide_modulation(wide[base], wide[base].image(shot), p)
        measured = _wide_modulation(wide[kind], wide[kind].image(shot), p) / lambert
        theory = float(subsurface.jensen_modulation(albedo, mfp, p))
        assert measured == pytest.approx(theory, abs=tolerance), (p, measured, theory)


def test_diffusion_keeps_uniform_light_and_adds_no_noise(wide):
    """Under white light the diffused slab is the Lambertian one (normalised kernel; measured
    1.00001) and as flat: float32 round-off (≈1e-6) where the random walks of the volumetric
    model leave about 1e-2 at these spp."""
    lam = wide["lambert"].image("cam__white")[16:112, 16:112, 0].astype(np.float64)
    for kind in ("coarse", "fine"):
        sub = wide[kind].image("cam__white")[16:112, 16:112, 0].astype(np.float64)
        assert sub.mean() / lam.mean() == pytest.approx(1.0, abs=1e-4)
        assert sub.std() / sub.mean() < 1e-5 and lam.std() / lam.mean() < 1e-5
    # the truth is the surface's, whatever the model
    for layer in ("depth", "position", "normal_world", "projector_lcd_uv"):
        np.testing.assert_array_equal(wide["coarse"].truth("cam", layer), wide["lambert"].truth("cam", layer))


def test_numpy_and_drjit_sums_agree(wide, mitsuba):
    """The kernel's numpy path (scalar_rgb) and its drjit path give the same image."""
    mi, dr, _ = mitsuba
    data = wide["lambert"]
    image = data.image("cam__p0_5")[40:72, 40:72]
    depth = data.truth("cam", "depth")[40:72, 40:72]
    f, c = DIST * WIDE_PX / (WIDE_MM * 1e-3), (WIDE_PX - 1) / 2 - 40  # the crop's principal point
    K = np.array([[f, 0, c], [0, f, c], [0, 0, 1]])
    areas = diffusion.pixel_areas(depth, data.truth("cam", "normal_camera")[40:72, 40:72], K)
    labels = data.truth("cam", "objects")[40:72, 40:72].copy()
    labels[:, :5] = 0  # a band without the object: the drjit path skips it, numpy masks it
    position = data.truth("cam", "position")[40:72, 40:72]
    kernel, radius_m = diffusion.scene_kernels(scene_from_data(_wide(
        {"type": "plaster", "albedo": ALBEDO, "mean_free_path_mm": FINE_MFP_MM}, {"w": "w.exr"})))[1]
    radius = diffusion.window({1: radius_m}, areas, labels)
    # a face-on slab's pixels all see 0.125 mm squares: the 99 % radius (0.90 mm) in those
    np.testing.assert_allclose(np.sqrt(areas), WIDE_MM / WIDE_PX * 1e-3, rtol=1e-5)
    assert radius == np.ceil(radius_m / (WIDE_MM / WIDE_PX * 1e-3)) == 8
    offs = diffusion.offsets(radius)
    table = np.zeros((3, 5), np.float32)
    table[1] = (1.0, kernel.z_r, kernel.z_v, kernel.sigma, kernel.total)
    args = (image, np.nan_to_num(position).astype(np.float32), labels.astype(np.uint32),
            np.nan_to_num(areas).astype(np.float32), table, offs)
    jit = diffusion._sum_jit(mi, dr, *args)
    ref = diffusion._sum_numpy(*args)
    for a, b in zip(jit, ref):
        np.testing.assert_allclose(a, b, rtol=2e-5, atol=1e-9)
    assert np.all(jit[0][:, :5] == 0) and np.all(jit[2][:, :5] == 1) and np.all(jit[0][:, 5:] > 0)


def _modulation(image: np.ndarray, period_mm: float) -> float:
    """Amplitude / mean of the least-squares sinusoid of the known period along the image rows."""
    profile = image[..., 0].astype(np.float64).mean(axis=0)
    x = (np.arange(CW) - (CW - 1) / 2) * DIST / CF / (period_mm * 1e-3)
    design = np.stack([np.ones(CW), np.cos(2 * np.pi * x), np.sin(2 * np.pi * x)], axis=1)
    c = np.linalg.lstsq(design, profile, rcond=None)[0]
    return float(np.hypot(c[1], c[2]) / c[0])


def test_stripe_modulation_follows_jensen_dipole_plus_single_scattering(slabs):
    """Measured (256 spp, independent, llvm): 0.155, 0.226, 0.354, 0.573 at periods 0.5, 1, 2, 4 mm
    with ℓ' = 0.3 mm; the model says 0.147, 0.223, 0.402, 0.638; the dipole term alone 0.014 at 0.5 mm.
    The Lambertian slab keeps 0.86–1.0 (texels and pixels), which the ratio divides out."""
    albedo = subsurface.single_scattering_albedo(ALBEDO)
    measured, theory = [], []
    for p in PERIODS_MM:
        shot = "cam__" + f"p{p:g}".replace(".", "_")
        lambert = _modulation(slabs["lambert"].image(shot), p)
        assert lambert > 0.8  # the projector's bilinear texels and the camera's pixels blur a little
        measured.append(_modulation(slabs["subsurface"].image(shot), p) / lambert)
        theory.append(float(subsurface.jensen_modulation(albedo, MFP_MM, p)))
    measured, theory = np.array(measured), np.array(theory)
    # the diffusion model's own error: its uniform reflectance (0.92) exceeds the exact 0.81
    assert np.all(np.abs(measured - theory) < 0.08), (measured, theory)
    assert np.all(np.diff(measured) > 0.05)  # coarser stripes keep more
    # the dipole term alone misses what single scattering keeps at fine periods
    dipole = np.array([float(subsurface.jensen_reflectance(albedo, MFP_MM, 1 / p) - albedo / 8) for p in PERIODS_MM])
    dipole /= float(subsurface.jensen_reflectance(albedo, MFP_MM, 0.0) - albedo / 8)
    assert measured[0] - dipole[0] > 0.1


def test_subsurface_slab_is_as_bright_as_transport_theory_says(slabs):
    """Seen along the normal under white light, π·L/E of the medium is ϖ·H(1)²/8 = 0.817 for the ϖ
    that reflects 0.8 of the light (Chandrasekhar): 1.015 times the Lambertian's; measured 1.025."""
    albedo = subsurface.single_scattering_albedo(ALBEDO)
    assert subsurface.plane_albedo(albedo) == pytest.approx(ALBEDO, abs=1e-9)
    expected = subsurface.radiance_factor(albedo) / ALBEDO
    ratio = slabs["subsurface"].image("cam__white").mean() / slabs["lambert"].image("cam__white").mean()
    assert ratio == pytest.approx(expected, rel=0.02), (ratio, expected)


def test_truth_is_the_surface_not_the_medium(slabs):
    lam, sub = slabs["lambert"], slabs["subsurface"]
    layers = sub.manifest.layers("cam")
    assert set(layers) == set(lam.manifest.layers("cam"))
    assert {"depth", "normal_world", "mask", "projector_lcd_uv"} <= set(layers)
    for layer in set(layers) - {"uniformity"}:  # uniformity is computed from the image (textureless areas)
        np.testing.assert_array_equal(sub.truth("cam", layer), lam.truth("cam", layer), err_msg=layer)
    assert np.all(np.isfinite(sub.truth("cam", "depth"))) and sub.truth("cam", "depth").max() < DIST + 1e-4


def test_dipole_tail_closed_form():
    """dipole_tail integrates R_d: against a numerical quadrature of Jensen's R_d(r), and its
    radius of 99 % (5.38 mm at ℓ' = 0.3 mm, ϖ = 0.9939) scales with ℓ'."""
    w = subsurface.single_scattering_albedo(ALBEDO)
    z_r, z_v, sigma = subsurface.dipole(w, MFP_MM)
    r = np.linspace(0, 60, 600001)

    def rd(s):
        return sum(z * (1 + sigma * np.hypot(s, z)) * np.exp(-sigma * np.hypot(s, z)) / np.hypot(s, z) ** 3
                   for z in (z_r, z_v))

    f = rd(r) * r
    cumulative = np.concatenate([[0], np.cumsum((f[1:] + f[:-1]) / 2 * np.diff(r))])
    for x in (0.1, 0.3, 1.0, 3.0):
        inside = np.interp(x, r, cumulative) / cumulative[-1]
        assert 1 - subsurface.dipole_tail(w, MFP_MM, x) == pytest.approx(inside, abs=2e-4)
    radius = subsurface.diffusion_radius(w, MFP_MM)
    assert subsurface.dipole_tail(w, MFP_MM, radius) == pytest.approx(0.01, abs=1e-9)
    assert radius == pytest.approx(5.38, abs=0.01)
    assert subsurface.diffusion_radius(w, 0.1) == pytest.approx(radius / 3, rel=1e-9)
    # single scattering's share: ϖ/8 of Jensen's total
    assert subsurface.single_scattering_share(w, MFP_MM) == pytest.approx(
        w / 8 / float(subsurface.jensen_reflectance(w, MFP_MM, 0.0)), rel=1e-12)


def test_h_function_and_albedo_inversion():
    # Chandrasekhar's tabulated H(1) = 2.9078 for conservative isotropic scattering
    assert float(subsurface.chandrasekhar_h(1.0, 1.0)) == pytest.approx(2.9078, abs=1e-3)
    assert subsurface.plane_albedo(1.0) == pytest.approx(1.0, abs=1e-12)
    # single scattering alone at low albedo: r(1) -> (ϖ/2)·∫₀¹ μ/(1 + μ) dμ = ϖ·(1 − ln 2)/2
    assert subsurface.plane_albedo(1e-4) == pytest.approx(1e-4 * (1 - np.log(2)) / 2, rel=1e-3)
    w = subsurface.single_scattering_albedo(0.8)
    assert 0.9935 < w < 0.9945 and subsurface.plane_albedo(w) == pytest.approx(0.8, abs=1e-9)
    # the dipole's total diffuse reflectance is close to the exact one here (Jensen 2001, eq. 5 at η = 1)
    s = np.sqrt(3 * (1 - w))
    assert w / 2 * (1 + np.exp(-4 / 3 * s)) * np.exp(-s) == pytest.approx(0.8, abs=0.01)


def _load(material):
    return scene_from_data({"name": "s", "objects": [{"id": "b", "shape": "box", "center": [0, 0, 0],
                                                     "size": [1, 1, 1], "material": material}],
                           "cameras": [{"id": "c", "intrinsics": {"preset": "isprs_benchmark"},
                                        "pose": {"position": [3, 0, 0], "look_at": [0, 0, 0]}}]})


def test_scene_option_and_its_errors():
    scene = _load({"type": "plaster", "mean_free_path_mm": 0.3})
    m = scene.objects[0].material
    assert m.subsurface and m.albedo == 0.8 and m.mean_free_path_mm == 0.3
    # diffusion unless said: a Lambertian render (path, no medium) that the kernel then blurs
    assert m.subsurface_model == "diffusion" and m.diffusion and not m.volumetric
    assert medium_dict(m) is None and integrator_dict(scene)["type"] == "path"
    assert bsdf_dict(m)["material"]["type"] == "diffuse"
    scene = _load({"type": "plaster", "mean_free_path_mm": 0.3, "subsurface_model": "volumetric"})
    m = scene.objects[0].material
    assert m.volumetric and not m.diffusion and bsdf_dict(m) == {"type": "null"}
    medium = medium_dict(m)
    assert medium["sigma_t"] == pytest.approx(1e3 / 0.3)
    assert medium["albedo"]["value"] == [pytest.approx(subsurface.single_scattering_albedo(0.8))] * 3
    assert integrator_dict(scene) == {"type": "volpath", "max_depth": SUBSURFACE_MAX_DEPTH, "hide_emitters": False}
    plain = _load("plaster")
    assert not plain.objects[0].material.subsurface and medium_dict(plain.objects[0].material) is None
    assert integrator_dict(plain)["type"] == "path"
    with pytest.raises(UserError, match="mean_free_path_mm: must be > 0"):
        _load({"type": "plaster", "mean_free_path_mm": 0})
    with pytest.raises(UserError, match="needs mean_free_path_mm") as err:
        _load({"type": "plaster", "subsurface_model": "diffusion"})
    assert "objects[0].material.subsurface_model" in str(err.value)
    with pytest.raises(UserError, match="needs a grey albedo"):
        _load({"type": "diffuse", "albedo": [0.8, 0.5, 0.5], "mean_free_path_mm": 0.3})
    assert _load({"type": "diffuse", "albedo": [0.8, 0.5, 0.5], "mean_free_path_mm": 0.3,
                  "subsurface_model": "volumetric"}).objects[0].material.volumetric
    with pytest.raises(UserError, match="subsurface_model"):
        _load({"type": "plaster", "mean_free_path_mm": 0.3, "subsurface_model": "dipole"})
    with pytest.raises(UserError, match="albedo below 1"):
        _load({"type": "diffuse", "albedo": [1.0, 0.5, 0.5], "mean_free_path_mm": 0.3})
    with pytest.raises(UserError, match="a plane has no inside") as err:
        scene_from_data({"name": "s", "objects": [{"id": "p", "shape": "plane", "center": [0, 0, 0],
                                                  "material": {"type": "plaster", "mean_free_path_mm": 0.3}}],
                        "cameras": [{"id": "c", "intrinsics": {"preset": "isprs_benchmark"},
                                     "pose": {"position": [3, 0, 1], "look_at": [0, 0, 0]}}]})
    assert "objects[0].material.mean_free_path_mm" in str(err.value)


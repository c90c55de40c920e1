"""Subsurface scattering of plaster: the transport theory behind ``material.mean_free_path_mm``.

A subsurface material is rendered as a homogeneous, isotropically scattering medium behind an
index-matched (``null``) boundary (generator.render.scene). Its parameters come from two
numbers of the scene: the reduced mean free path ℓ' = 1/σt' and the albedo the surface should
show. This module holds the theory that links them, in numpy only:

- the single-scattering albedo ϖ that gives a semi-infinite slab a wanted directional-
  hemispherical reflectance at normal incidence, exact for isotropic scattering without a
  refractive boundary (Chandrasekhar 1960, *Radiative Transfer*, ch. IV: r(μ0) = 1 − H(μ0)·√(1−ϖ));
- the modulation that a sinusoidal irradiance keeps after the subsurface transport, after
  Jensen, Marschner, Levoy & Hanrahan 2001 (*A practical model for subsurface light transport*,
  SIGGRAPH): the dipole diffusion term R_d(r), whose 2-D Fourier (Hankel) transform is closed
  form, plus the single-scattering term for light that enters and leaves along the normal.

docs/conventions.md (Subsurface scattering) has the equations and the measured figures.
"""

from __future__ import annotations

import functools
import math

import numpy as np

# Gauss–Legendre nodes on [0, 1] for the H-function's integral (double precision to 1e-12).
_NODES = 96


def chandrasekhar_h(albedo: float, mu: float | np.ndarray) -> np.ndarray:
    """Chandrasekhar's H-function of isotropic scattering with single-scattering ``albedo`` ϖ.

    Solves 1/H(μ) = √(1−ϖ) + (ϖ/2)·∫₀¹ μ'·H(μ')/(μ + μ') dμ' by fixed-point iteration on
    Gauss–Legendre nodes, then evaluates it at ``mu`` (H(1) = 2.9078 at ϖ = 1).
    """
    if not 0 <= albedo <= 1:
        raise ValueError(f"albedo must be within [0, 1], got {albedo}")
    x, w = np.polynomial.legendre.leggauss(_NODES)
    nodes, weights = (x + 1) / 2, w / 2
    root = math.sqrt(1 - albedo)
    h = np.ones(_NODES)
    for _ in range(10000):
        new = 1 / (root + albedo / 2 * np.sum(weights * nodes * h / (nodes[:, None] + nodes), axis=1))
        # The plain iteration h ← new alternates between c·H and H/c (forever at ϖ = 1); the
        # geometric mean of the two cancels c.
        new = np.sqrt(h * new)
        done = np.max(np.abs(new - h)) < 1e-15
        h = new
        if done:
            break
    mu = np.asarray(mu, dtype=np.float64)
    return 1 / (root + albedo / 2 * np.sum(weights * nodes * h / (mu[..., None] + nodes), axis=-1))


def plane_albedo(albedo: float, mu0: float = 1.0) -> float:
    """Directional-hemispherical reflectance of a semi-infinite isotropic medium lit at cos θ = ``mu0``."""
    return float(1 - chandrasekhar_h(albedo, mu0) * math.sqrt(1 - albedo))


def radiance_factor(albedo: float, mu: float = 1.0, mu0: float = 1.0) -> float:
    """π·L/E of a semi-infinite isotropic medium: lit at cos θ0 = ``mu0``, seen at cos θ = ``mu``.

    The exact reflection function ϖ·H(μ)·H(μ0)/(4·(μ + μ0)) (Chandrasekhar 1960, eq. IV.34); a
    Lambertian surface of albedo ρ has π·L/E = ρ at every angle.
    """
    return float(albedo * chandrasekhar_h(albedo, mu) * chandrasekhar_h(albedo, mu0) / (4 * (mu + mu0)))


@functools.lru_cache(maxsize=64)
def single_scattering_albedo(reflectance: float) -> float:
    """The ϖ whose semi-infinite isotropic medium reflects ``reflectance`` of a normally incident
    beam (plane_albedo(ϖ) = reflectance), by bisection. ``reflectance`` must be within [0, 1)."""
    if not 0 <= reflectance < 1:
        raise ValueError(f"a subsurface material needs a reflectance within [0, 1), got {reflectance}")
    if reflectance == 0:
        return 0.0
    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = (lo + hi) / 2
        if plane_albedo(mid) < reflectance:
            lo = mid
        else:
            hi = mid
    return (lo + hi) / 2


def jensen_reflectance(albedo: float, mean_free_path: float, frequency: float | np.ndarray) -> np.ndarray:
    """Jensen et al. 2001's reflectance (as π·L/E, lit and seen along the normal, index-matched
    boundary) of a sinusoidal irradiance of spatial ``frequency`` (cycles per unit of
    ``mean_free_path``, the reduced mean free path ℓ' = 1/σt'); frequency 0 is uniform light.

    Dipole term: the Fourier transform of R_d(r) is (ϖ/2)·(e^{−z_r·s} + e^{−z_v·s}) with
    s = √(σtr² + (2πf)²), σtr = √(3·σa·σt'), z_r = ℓ', z_v = z_r·(1 + 4A/3), A = 1 (η = 1).
    Single scattering along the normal moves no light sideways: ϖ/8 at every frequency.
    """
    sigma_t = 1 / mean_free_path
    sigma_tr = math.sqrt(3 * (1 - albedo)) * sigma_t
    z_r = mean_free_path
    z_v = z_r * (1 + 4 / 3)
    s = np.sqrt(sigma_tr ** 2 + (2 * np.pi * np.asarray(frequency, dtype=np.float64)) ** 2)
    return albedo / 2 * (np.exp(-z_r * s) + np.exp(-z_v * s)) + albedo / 8


def jensen_modulation(albedo: float, mean_free_path: float, period: float | np.ndarray) -> np.ndarray:
    """The modulation a sinusoidal irradiance of ``period`` keeps, relative to a Lambertian
    surface's (which keeps all of it): jensen_reflectance at 1/period over that at 0."""
    period = np.asarray(period, dtype=np.float64)
    return jensen_reflectance(albedo, mean_free_path, 1 / period) / jensen_reflectance(albedo, mean_free_path, 0.0)


# -- the diffusion model as a kernel over the surface (material.subsurface_model: diffusion) ---------

def dipole(albedo: float, mean_free_path: float) -> tuple[float, float, float]:
    """(z_r, z_v, σtr) of Jensen et al.'s dipole at an index-matched boundary: the depths of the
    real and virtual sources and the effective transport coefficient, in the unit of
    ``mean_free_path`` (ℓ') and its inverse; ``albedo`` is the single-scattering albedo ϖ."""
    z_r = mean_free_path
    return z_r, z_r * (1 + 4 / 3), math.sqrt(3 * (1 - albedo)) / mean_free_path


def single_scattering_share(albedo: float, mean_free_path: float) -> float:
    """The share of the reflected light that single scattering returns where it entered (ϖ/8
    of Jensen's total reflectance at uniform light); the rest is the dipole's diffusion."""
    return float(albedo / 8 / jensen_reflectance(albedo, mean_free_path, 0.0))


def dipole_tail(albedo: float, mean_free_path: float, r: float | np.ndarray) -> np.ndarray:
    """The share of the dipole's diffuse reflectance R_d that leaves the surface farther than
    ``r`` from where the light entered (1 at r = 0, → 0 far away).

    Closed form: ∫ R_d 2πs ds from r to ∞ is (ϖ/2)·Σ z·e^{−σtr·d}/d over both poles, with
    d = √(r² + z²) (the antiderivative of z(1 + σtr·d)·e^{−σtr·d}/d³ · s ds is −z·e^{−σtr·d}/d),
    and the total at r = 0 is (ϖ/2)·Σ e^{−σtr·z}.
    """
    z_r, z_v, sigma = dipole(albedo, mean_free_path)
    r = np.asarray(r, dtype=np.float64)
    g = sum(z * np.exp(-sigma * np.hypot(r, z)) / np.hypot(r, z) for z in (z_r, z_v))
    return g / (math.exp(-sigma * z_r) + math.exp(-sigma * z_v))


def diffusion_radius(albedo: float, mean_free_path: float, share: float = 0.99) -> float:
    """The radius within which ``share`` of the dipole's diffuse reflectance leaves the surface
    (same unit as ``mean_free_path``), by bisection on :func:`dipole_tail`."""
    lo, hi = 0.0, mean_free_path
    while dipole_tail(albedo, mean_free_path, hi) > 1 - share:
        hi *= 2
    for _ in range(60):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if dipole_tail(albedo, mean_free_path, mid) > 1 - share else (lo, mid)
    return hi

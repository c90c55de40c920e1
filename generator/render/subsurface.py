"""Subsurface scattering as the dipole's diffusion kernel over the surface (``subsurface_model:
diffusion``): deterministic, so it adds no Monte-Carlo noise to a render.

The scene is rendered with Lambertian plaster; then each pixel's radiance becomes

    L'(x) = s·L(x) + (1 − s)·Σ_y w(x, y)·L(y) / Σ_y w(x, y)

over the pixels y of the same object within the kernel's window, where s is the share of single
scattering (Jensen et al. 2001's ϖ/8 of the total reflectance, which leaves where it entered) and
w(x, y) is the dipole's diffuse reflectance R_d integrated over the surface patch pixel y sees
(generator.scene.subsurface.dipole_tail, in closed form): its area A_y times R_d's mean over the
annulus ``|P_x − P_y| ± √A_y / 2`` around x, and for y = x the share within the disc of the
pixel's own area. Distances are 3-D distances between the pixels' exact surface points (the truth
layer ``position``), so light diffuses along a slanted or curved surface by its true length and
not across a depth jump. Normalising by Σ w keeps uniform light unchanged: the surface keeps the
material's albedo, as the Lambertian one does; a sinusoidal irradiance keeps Jensen's modulation
(tests/test_subsurface.py). docs/conventions.md ("Subsurface scattering") has what it leaves out.

The sum runs as a drjit kernel in the render's own variant (llvm or cuda), a few offsets at a
time, over the diffusing objects' pixels only; ``scalar_rgb`` runs it in numpy (slow: for tests
and machines without LLVM).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from generator.scene.subsurface import diffusion_radius, dipole, single_scattering_albedo, single_scattering_share

# Offsets whose neighbours one kernel launch sums (the same compiled kernel for every group:
# the offsets are opaque parameters, so a render compiles it once).
GROUP = 16
# The window's largest radius in pixels: beyond it the kernel's tail is dropped (and the rest
# renormalised); the 99 % radius is 17.9 ℓ' (albedo 0.8), so pixels finer than ℓ'/3.6 reach it.
MAX_RADIUS_PX = 64


@dataclass(frozen=True)
class Kernel:
    """One object's dipole: source depths ``z_r``, ``z_v`` and ``sigma`` (σtr) in metres and
    per metre, and the single-scattering ``share``."""

    z_r: float
    z_v: float
    sigma: float
    share: float

    @property
    def total(self) -> float:
        return math.exp(-self.sigma * self.z_r) + math.exp(-self.sigma * self.z_v)


def pixel_areas(depth: np.ndarray, normal_camera: np.ndarray, K: np.ndarray) -> np.ndarray:
    """(H, W) float64 area in m² of the surface patch each pixel sees: z²/(fx·fy·|n·d|) with d =
    K⁻¹·(u, v, 1) the pixel's ray at unit depth and n the camera-frame normal (the ray's solid
    angle times range², over the cosine of incidence; grazing patches are capped at 20× their
    face-on size). NaN where no surface."""
    H, W = depth.shape
    Kinv = np.linalg.inv(K)
    u, v = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))
    d = np.stack([u, v, np.ones_like(u)], -1) @ Kinv.T
    n = normal_camera.astype(np.float64)
    cos = np.abs(np.sum(n * d, -1))
    cos = np.maximum(cos, 0.05 * np.linalg.norm(d, axis=-1))
    with np.errstate(invalid="ignore"):
        area = depth.astype(np.float64) ** 2 * abs(np.linalg.det(Kinv[:2, :2])) / cos
    return np.where(np.isfinite(depth), area, np.nan)


def window(radii: dict[int, float], areas: np.ndarray, labels: np.ndarray) -> int:
    """The window's radius in pixels: the largest kernel radius (``radii``: label → metres) over
    the finest pixels of its object (the 5th percentile of √area), at most MAX_RADIUS_PX."""
    radius = 0
    for label, r in radii.items():
        side = np.sqrt(areas[labels == label])
        side = side[np.isfinite(side)]
        if len(side):
            radius = max(radius, math.ceil(r / float(np.percentile(side, 5))))
    return min(radius, MAX_RADIUS_PX)


def offsets(radius: int) -> list[tuple[int, int]]:
    """The (dx, dy) ≠ (0, 0) within ``radius`` pixels (a disc), nearest first."""
    r = np.arange(-radius, radius + 1)
    dx, dy = np.meshgrid(r, r)
    keep = (dx ** 2 + dy ** 2 <= radius ** 2) & ((dx != 0) | (dy != 0))
    order = np.argsort(dx[keep] ** 2 + dy[keep] ** 2, kind="stable")
    return list(zip(dx[keep][order].tolist(), dy[keep][order].tolist()))


def diffuse(mi, dr, image: np.ndarray, position: np.ndarray, labels: np.ndarray, areas: np.ndarray,
            kernels: dict[int, Kernel], radius: int) -> np.ndarray:
    """(H, W, 3) float32: ``image`` with each object of ``kernels`` (label → Kernel, labels as in
    the truth layer ``objects``) diffused over the pixels within ``radius`` (module docstring).

    position: (H, W, 3) surface points, metres (NaN: none); labels: (H, W) ints; areas: (H, W)
    from :func:`pixel_areas`.
    """
    H, W = labels.shape
    table = np.zeros((int(labels.max(initial=0)) + 2, 5), np.float32)  # per label: on, z_r, z_v, σ, total
    for label, k in kernels.items():
        if label < len(table):
            table[label] = (1.0, k.z_r, k.z_v, k.sigma, k.total)
    lab = np.where(np.isfinite(areas), labels, 0).astype(np.uint32)
    area = np.nan_to_num(areas, nan=0.0).astype(np.float32)
    pos = np.nan_to_num(position, nan=0.0).astype(np.float32)
    img = np.ascontiguousarray(image, dtype=np.float32)
    if mi.variant().startswith("scalar"):
        acc_w, acc, self_w = _sum_numpy(img, pos, lab, area, table, offsets(radius))
    else:
        acc_w, acc, self_w = _sum_jit(mi, dr, img, pos, lab, area, table, offsets(radius))
    share = np.zeros(len(table), np.float32)
    for label, k in kernels.items():
        if label < len(table):
            share[label] = k.share
    s = share[lab][..., None]
    on = table[lab, 0][..., None] > 0
    diffused = (self_w[..., None] * img + acc) / (self_w + acc_w)[..., None]
    return np.where(on, s * img + (1 - s) * diffused, img).astype(np.float32)


def _g(xp, rho, z_r, z_v, sigma):
    """Σ z·e^{−σ·d}/d over both poles at distance ``rho`` (the dipole's tail, unnormalised)."""
    d_r = xp.sqrt(rho * rho + z_r * z_r)
    d_v = xp.sqrt(rho * rho + z_v * z_v)
    return z_r * xp.exp(-sigma * d_r) / d_r + z_v * xp.exp(-sigma * d_v) / d_v


def _self_weight(xp, area, z_r, z_v, sigma, total):
    """The diffusion share that leaves within the disc of the pixel's own area."""
    return 1 - _g(xp, xp.sqrt(area / math.pi), z_r, z_v, sigma) / total


def _pair_weight(xp, r, area_j, z_r, z_v, sigma, total):
    """Pixel y's weight at distance r: its area times R_d's mean over the annulus r ± √A/2."""
    h = 0.5 * xp.sqrt(area_j)
    lo = xp.maximum(r - h, 0.0)
    hi = r + h
    return area_j * (_g(xp, lo, z_r, z_v, sigma) - _g(xp, hi, z_r, z_v, sigma)) / (
        math.pi * (hi * hi - lo * lo) * total)


def _sum_numpy(img, pos, lab, area, table, offs):
    """Σ w and Σ w·L over ``offs``, and the self weight: numpy, for ``scalar_rgb``."""
    H, W = lab.shape
    t = table[lab]
    on, z_r, z_v, sigma, total = (t[..., i] for i in range(5))
    with np.errstate(invalid="ignore", divide="ignore"):
        self_w = np.where(on > 0, _self_weight(np, area, z_r, z_v, sigma, np.maximum(total, 1e-30)), 1.0)
    acc_w = np.zeros((H, W), np.float32)
    acc = np.zeros((H, W, 3), np.float32)
    for dx, dy in offs:
        # target rows/columns [y0, y1) × [x0, x1) and their neighbours shifted by (dx, dy)
        y0, y1, x0, x1 = max(0, -dy), min(H, H - dy), max(0, -dx), min(W, W - dx)
        if y0 >= y1 or x0 >= x1:
            continue
        tgt = (slice(y0, y1), slice(x0, x1))
        src = (slice(y0 + dy, y1 + dy), slice(x0 + dx, x1 + dx))
        ok = (lab[tgt] == lab[src]) & (on[tgt] > 0)
        r = np.linalg.norm(pos[src] - pos[tgt], axis=-1)
        with np.errstate(invalid="ignore", divide="ignore"):
            w = _pair_weight(np, r, area[src], z_r[tgt], z_v[tgt], sigma[tgt], np.maximum(total[tgt], 1e-30))
        w = np.where(ok, w, 0).astype(np.float32)
        acc_w[tgt] += w
        acc[tgt] += w[..., None] * img[src]
    return acc_w, acc, self_w.astype(np.float32)


def _sum_jit(mi, dr, img, pos, lab, area, table, offs):
    """Σ w and Σ w·L over ``offs``, and the self weight: drjit kernels of GROUP offsets each, over
    the pixels of diffusing objects only (the rest of the image keeps Σ w = 0, self weight 1)."""
    H, W = lab.shape
    N = H * W
    flat = lab.ravel()
    act = np.flatnonzero(table[flat, 0] > 0).astype(np.uint32)
    acc_w_out, acc_out, self_out = np.zeros(N, np.float32), np.zeros((N, 3), np.float32), np.ones(N, np.float32)
    if len(act):
        acc_w, acc, self_w = _sum_jit_lanes(mi, dr, img, pos, flat, area, table, offs, act, W, H)
        acc_w_out[act], acc_out[act], self_out[act] = acc_w, acc, self_w
    return acc_w_out.reshape(H, W), acc_out.reshape(H, W, 3), self_out.reshape(H, W)


def _sum_jit_lanes(mi, dr, img, pos, flat, area, table, offs, act, W, H):
    """:func:`_sum_jit` for the pixels ``act`` (flat indices, all of diffusing objects)."""
    Float, UInt, Int = mi.Float, mi.UInt32, mi.Int32
    idx = UInt(act)
    x, y = Int(idx % W), Int(idx // W)
    labels = UInt(flat)
    areas = Float(area.ravel())
    P = [Float(np.ascontiguousarray(pos[..., c].ravel())) for c in range(3)]
    L = [Float(np.ascontiguousarray(img[..., c].ravel())) for c in range(3)]
    T = [Float(np.ascontiguousarray(table[:, c])) for c in range(5)]
    lab_i = dr.gather(UInt, labels, idx)
    P_i = [dr.gather(Float, P[c], idx) for c in range(3)]
    _, z_r, z_v, sigma, total = (dr.gather(Float, t, lab_i) for t in T)
    total = dr.maximum(total, 1e-30)
    self_w = _self_weight(dr, dr.gather(Float, areas, idx), z_r, z_v, sigma, total)
    n = len(act)
    acc_w = dr.zeros(Float, n)
    acc = [dr.zeros(Float, n) for _ in range(3)]
    dr.eval(x, y, lab_i, *P_i, self_w, acc_w, *acc, z_r, z_v, sigma, total)
    far = (W + 1, 0)  # pads the last group: never inside the image
    for start in range(0, len(offs), GROUP):
        group = offs[start:start + GROUP]
        group += [far] * (GROUP - len(group))
        for dx, dy in group:
            ox, oy = dr.opaque(Int, dx), dr.opaque(Int, dy)
            xn, yn = x + ox, y + oy
            ok = (xn >= 0) & (xn < W) & (yn >= 0) & (yn < H)
            j = dr.select(ok, UInt(yn * W + xn), idx)
            ok &= dr.gather(UInt, labels, j, ok) == lab_i
            d = [dr.gather(Float, P[c], j, ok) - P_i[c] for c in range(3)]
            r = dr.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
            w = dr.select(ok, _pair_weight(dr, r, dr.gather(Float, areas, j, ok), z_r, z_v, sigma, total), 0.0)
            acc_w += w
            for c in range(3):
                acc[c] += w * dr.gather(Float, L[c], j, ok)
        dr.eval(acc_w, *acc)
    return np.array(acc_w), np.stack([np.array(a) for a in acc], -1), np.array(self_w)


def scene_kernels(scene) -> dict[int, tuple[Kernel, float]]:
    """Label (1 + index in ``scene.objects``) → (Kernel, its radius in metres holding 99 % of the
    diffusion) of every object whose material has ``subsurface_model: diffusion``."""
    out = {}
    for i, obj in enumerate(scene.objects):
        m = obj.material
        if m.diffusion:
            albedo, mfp = single_scattering_albedo(m.rgb[0]), m.mean_free_path_mm * 1e-3
            z_r, z_v, sigma = dipole(albedo, mfp)
            out[i + 1] = (Kernel(z_r, z_v, sigma, single_scattering_share(albedo, mfp)), diffusion_radius(albedo, mfp))
    return out

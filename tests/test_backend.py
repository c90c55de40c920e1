"""libLLVM discovery and variant choice; the scalar fallback gives the same ground truth."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from generator.dataset import reader as dataset
from generator.errors import UserError
from generator.render import backend

from .conftest import SCENES


def test_libllvm_candidates_are_newest_first():
    found = backend.find_libllvm()
    versions = [v for v, _ in found]
    assert versions == sorted(versions, reverse=True)
    assert all(os.path.isfile(p) for _, p in found)
    assert backend._llvm_version("/usr/lib/x86_64-linux-gnu/libLLVM-19.so") == 19
    assert backend._llvm_version("/usr/lib/libLLVM.so.18.1") == 18


def _env_after_import(env_value):
    code = "import os, generator.render.backend as b; b.configure_llvm(); print(os.environ['DRJIT_LIBLLVM_PATH'])"
    env = {k: v for k, v in os.environ.items() if k != "DRJIT_LIBLLVM_PATH"}
    if env_value is not None:
        env["DRJIT_LIBLLVM_PATH"] = env_value
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          check=True).stdout.strip()


def test_user_setting_is_kept_and_default_is_the_newest_usable():
    assert _env_after_import("/opt/my/libLLVM-20.so") == "/opt/my/libLLVM-20.so"
    chosen = _env_after_import(None)
    usable = [p for v, p in backend.find_libllvm() if v >= backend._KNOWN_GOOD_FROM]
    if usable:
        assert chosen == usable[0]
    else:
        assert "unusable" in chosen or backend._llvm_version(chosen) >= 17


def test_unknown_and_unavailable_variants_are_user_errors(mitsuba):
    with pytest.raises(UserError, match="unknown variant 'llvm'"):
        backend.choose_variant("llvm")
    mi, dr, variant = mitsuba
    if not dr.has_backend(dr.JitBackend.CUDA):
        with pytest.raises(UserError, match="cuda_ad_rgb needs a working CUDA GPU"):
            backend.choose_variant("cuda_ad_rgb")


def test_scalar_variant_matches_llvm_truth(tmp_path, mitsuba):
    """scalar_rgb (the fallback) renders the same geometry: same ground truth, similar image."""
    if mitsuba[2] == "scalar_rgb":
        pytest.skip("only scalar_rgb here: nothing to compare with")
    args = [str(SCENES / "sphere_on_plane.yaml"), "--resolution-scale", "0.1", "--spp", "64", "--quiet", "--no-report"]
    for variant in ("scalar_rgb", mitsuba[2]):
        subprocess.run([sys.executable, "-m", "generator", "render", *args, "--variant", variant,
                        "--out", str(tmp_path / variant)], check=True, capture_output=True)
    a, b = dataset.load(tmp_path / "scalar_rgb"), dataset.load(tmp_path / mitsuba[2])
    assert a.manifest.generator.variant == "scalar_rgb"
    assert np.array_equal(a.truth("cam0", "objects"), b.truth("cam0", "objects"))
    hit = a.truth("cam0", "mask") > 0
    da, db = a.truth("cam0", "depth")[hit], b.truth("cam0", "depth")[hit]
    assert np.abs(da - db).max() < 1e-5 * db.max()
    ia, ib = (x.image("cam0").astype(np.float64) for x in (a, b))
    assert ia.shape == ib.shape == (24, 32, 3)

    def same_picture(x, y):
        """Same light transport, different noise, pixel for pixel: |Δ| (largest channel, relative
        to the image's 99th percentile) has mean < 0.02 and 99th percentile < 0.2 (measured at
        64 spp: 0.0085 and 0.10; the image shifted by one pixel: 0.043 and 0.57)."""
        err = np.abs(x - y).max(axis=-1) / np.percentile(y, 99)
        return err.mean() < 0.02 and np.percentile(err, 99) < 0.2

    assert same_picture(ia, ib)
    assert not same_picture(np.roll(ia, 1, axis=1), ib) and not same_picture(ia[:, ::-1], ib)  # the test can fail

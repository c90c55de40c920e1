"""BLAS runs on one thread inside the render and the evaluation (generator/threads.py), and the
process's setting comes back afterwards."""

from __future__ import annotations

import numpy as np
from threadpoolctl import threadpool_info

from generator.pipeline import run
from generator.threads import one_blas_thread


def _blas_threads() -> list[int]:
    return [lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"]


def test_one_blas_thread_inside_and_restored_after():
    before = _blas_threads()
    assert before, "numpy's BLAS is visible to threadpoolctl"
    a, m = np.arange(30.0).reshape(10, 3), np.arange(9.0).reshape(3, 3)
    outside = a @ np.ascontiguousarray(m.T)
    with one_blas_thread():
        assert _blas_threads() == [1] * len(before)
        inside = a @ np.ascontiguousarray(m.T)
    assert _blas_threads() == before
    assert np.array_equal(inside, outside)


def test_render_dataset_runs_its_jobs_on_one_blas_thread(monkeypatch, tmp_path):
    seen = []
    monkeypatch.setattr(run, "_render_dataset", lambda *args: seen.append(_blas_threads()) or tmp_path)
    assert run.render_dataset(None, tmp_path) == tmp_path
    assert seen and set(seen[0]) == {1}

"""One BLAS thread for the library's numpy work.

The per-pixel and per-point arrays here are (N, 3) @ (3, 3) products and the like: too small in
their inner dimension for a second BLAS thread to help, while that thread has to be woken for
every product and, while Mitsuba renders on every core, waits for one. bench/bench_truth.py
prints it (2 cores): a (65536, 3) @ (3, 3) product on an idle machine takes 0.19 ms on two
OpenBLAS threads and 0.26 ms on one; with both cores busy 24 ms on two and 0.28 ms on one; a
1360×904 camera's whole truth 0.38 s with BLAS's own threads, 0.33 s with one. The results are
the same bits (each element is one thread's dot product either way).

``one_blas_thread()`` is a context manager (threadpoolctl) that limits every BLAS library the
process has loaded to one thread and restores the setting on exit; the render and the
evaluation run inside it. Mitsuba's and SciPy's own thread pools are not BLAS and keep theirs.
"""

from __future__ import annotations

from threadpoolctl import threadpool_limits


def one_blas_thread() -> threadpool_limits:
    """``with one_blas_thread(): ...``: BLAS on one thread inside the block (module docstring)."""
    return threadpool_limits(limits=1, user_api="blas")

"""One BLAS thread for the library's numpy work.

The per-pixel and per-point arrays here are (N, 3) @ (3, 3) products and the like: too small in
their inner dimension for a second BLAS thread to help, while that thread has to be woken for
every product and, while Mitsuba renders on every core, waits for one. Measured on 2 cores with a
render beside it: a (65536, 3) @ (3, 3) product takes 0.24 ms on one OpenBLAS thread and 33 ms
on two (on an idle machine 0.9 ms on two). The results are the same bits (each element is one
thread's dot product either way).

``one_blas_thread()`` is a context manager (threadpoolctl) that limits every BLAS library the
process has loaded to one thread and restores the setting on exit; the render and the
evaluation run inside it. Mitsuba's and SciPy's own thread pools are not BLAS and keep theirs.
"""

from __future__ import annotations

from threadpoolctl import threadpool_limits


def one_blas_thread() -> threadpool_limits:
    """``with one_blas_thread(): ...``: BLAS on one thread inside the block (module docstring)."""
    return threadpool_limits(limits=1, user_api="blas")

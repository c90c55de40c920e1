"""The writer thread: encodes, writes and hashes job outputs while the next job renders."""

from __future__ import annotations

import ctypes
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from typing import TYPE_CHECKING, Callable

from generator.errors import UserError
from generator.pipeline.progress import BAR

if TYPE_CHECKING:
    from generator.pipeline.bookkeeping import Bookkeeping


# glibc's mallopt parameters M_MMAP_THRESHOLD and M_TRIM_THRESHOLD (malloc.h) and the values
# the render sets.
_M_MMAP_THRESHOLD = -3
_M_TRIM_THRESHOLD = -1
MMAP_THRESHOLD = 2 << 20
TRIM_THRESHOLD = 32 << 20


def return_large_arrays_to_the_os(threshold: int = MMAP_THRESHOLD, trim: int = TRIM_THRESHOLD) -> bool:
    """Fix glibc's mmap threshold at ``threshold`` bytes (``mallopt(M_MMAP_THRESHOLD)``): every
    allocation that large gets its own mapping, which ``free`` returns to the system at once; and
    its trim threshold at ``trim`` bytes (``M_TRIM_THRESHOLD``).

    Why the mmap threshold: glibc raises it to the size of each large block freed (up to 32 MB), so
    after the first image the job loop's whole-image arrays (truth layers, radiance, the sensor's
    outputs: 5–30 MB each) come from the heap instead, and what the writer thread frees there stays
    resident — about 80 MB of the peak at 1360×904 (bench/bench_overhead.py). Blocks under 2 MB
    (the truth's 65,536-ray chunks, the sensor model's and the discontinuity band's row blocks)
    stay in the heap, where reuse is cheap.

    Why the trim threshold: fixing the mmap threshold also stops glibc from raising the trim
    threshold with it, which then stays at 128 kB, so every free at the top of the heap gave the
    memory back and the next chunk's temporaries faulted it in again (zeroed pages): a 1360×904
    camera's truth cast took 0.50 s instead of 0.32 s (a one-off profile). 32 MB holds a chunk's
    temporaries; what is free beyond it is trimmed, and ``malloc_trim`` after each job
    (pipeline.mitsuba_scenes.release_memory) returns the rest.

    Memory layout only: no value changes. Elsewhere than glibc (macOS, Windows, musl) a no-op;
    returns whether both were set.
    """
    if not sys.platform.startswith("linux"):
        return False
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    return mallopt(_M_MMAP_THRESHOLD, int(threshold)) == 1 and mallopt(_M_TRIM_THRESHOLD, int(trim)) == 1


class Writer:
    """Writes, encodes and hashes job outputs on one background thread while the next job
    renders (``mi.render`` releases the GIL), and records finished jobs in the books in
    submission order, so the manifest never lists a file before it is complete on disk."""

    # Jobs handed over and not yet recorded: 1 lets the write of one job overlap the compute of the
    # next (all the overlap a job loop can use) and bounds the memory of outputs waiting to be
    # written to one job's (a 1360×904 camera's truth: about 60 MB; bench/bench_overhead.py).
    MAX_PENDING = 1

    def __init__(self, books: Bookkeeping):
        return_large_arrays_to_the_os()  # before the jobs allocate: see the function
        self.books = books
        self.pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="plasterbench-writer")
        self.pending: list[tuple] = []
        self.progress = ""  # "[k/N, ETA m:ss] ", set by the job loop

    def submit(self, job_id: str, fn: Callable[[], tuple[dict, dict]], message: str, t0: float) -> None:
        """Run ``fn`` → (hashes, exposures) on the thread; ``message`` % the job's compute time
        (from ``t0`` until now; writing is logged apart)."""
        self.pending.append((job_id, self.pool.submit(self._timed, fn),
                             f"{self.progress}{message % (time.perf_counter() - t0)}", time.perf_counter()))
        while len(self.pending) > self.MAX_PENDING:
            self._record_first()

    @staticmethod
    def _timed(fn):
        t0 = time.perf_counter()
        return fn(), time.perf_counter() - t0

    def _record_first(self) -> None:
        job_id, future, message, _ = self.pending.pop(0)
        try:
            (hashes, exposure), t_write = future.result()
        except OSError as exc:  # a full disk, a read-only folder: the manifest stays consistent
            raise UserError(f"cannot write {job_id} ({exc.strerror or exc}); the dataset keeps every job done so "
                            "far — free space or fix the folder and run again to resume",
                            path=str(self.books.root)) from None
        self.books.exposure.update(exposure)
        self.books.record(job_id, sorted(hashes), hashes)
        BAR.report(f"{message} (+ {t_write:.2f} s writing)")

    def drain(self, block: bool = False) -> None:
        """Record the finished jobs at the head of the queue (all of them, waiting, if ``block``)."""
        while self.pending and (block or self.pending[0][1].done()):
            self._record_first()

    def close(self) -> None:
        try:
            self.drain(block=True)
        finally:
            self.pool.shutdown(wait=True)

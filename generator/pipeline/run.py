"""The one orchestrator: plan → static files → jobs (truth, pairs, coverage, renders, masks) → manifest.

The CLI and the public API only call it. What the run needs is in the plan (plan.py); each job
kind knows its inputs and how to run (jobs.py), so the loop below is short. Resume, hashes and
the manifest are the books' (bookkeeping.py); writing happens on the writer thread (writer.py).
"""

from __future__ import annotations

import logging
import signal
import threading
import time
from pathlib import Path

from generator.pipeline.bookkeeping import Bookkeeping, remove_orphans
from generator.pipeline.executors import make_compute
from generator.pipeline.jobs import JOB_KINDS, RunContext
from generator.pipeline.memory import check_memory
from generator.pipeline.overrides import Overrides
from generator.pipeline.plan import SceneInput
from generator.pipeline.planner import make_plan
from generator.pipeline.progress import Progress
from generator.pipeline.store import JobStore, StoreSession, preset_exposure
from generator.pipeline.tables import write_static_files
from generator.pipeline.writer import Writer
from generator.render import backend
from generator.scene import config as cfg
from generator.threads import one_blas_thread

log = logging.getLogger(__name__)


class Interrupted(Exception):
    """Ctrl-C during a render: what was done is kept; a re-run resumes."""

    def __init__(self, done: int, total: int, root: Path, what: str = "jobs"):
        kept = "them" if what == "jobs" else "every finished job"
        super().__init__(f"interrupted after {done} of {total} {what}; {root} keeps {kept} — run again to resume")


def default_output(scene: cfg.Scene, suffix: str = "") -> Path:
    """renders/<scene name><suffix>."""
    return Path("renders") / f"{scene.name}{suffix}"


def render_dataset(scene: SceneInput = None, out: str | Path | None = None, variant: str = "auto",
                   overrides: Overrides = Overrides(), force: bool = False, suffix: str = "",
                   executor: str = "local", scheduler=None, scene_file: str | Path | None = None,
                   store: JobStore | None = None) -> Path:
    """Render a scene into a dataset folder; return the folder.

    ``scene``: a scene file, a loaded ``generator.scene.config.Scene`` (``scene_file`` then only
    names it in errors and resolves relative files) or None (scenes/benchmark.yaml). ``out``:
    the folder (default renders/<scene name><suffix>). ``executor``: "local" or "dask" (with
    ``scheduler``: an address tcp://HOST:PORT or a distributed.Client). ``store``: a variant
    grid's job store (store.py): jobs it holds are linked in instead of run, and the jobs run
    here are put into it. BLAS runs on one thread meanwhile (generator.threads).
    """
    with one_blas_thread(), CtrlC() as ctrl_c:
        return _render_dataset(scene, out, variant, overrides, force, suffix, executor, scheduler, scene_file, store,
                               ctrl_c)


def _render_dataset(scene, out, variant, overrides, force, suffix, executor, scheduler, scene_file, store,
                    ctrl_c: CtrlC) -> Path:
    t_start = time.perf_counter()
    plan = make_plan(scene, overrides, scene_file)
    root = Path(out) if out else default_output(plan.scene, suffix)
    check_memory(plan)
    mi, dr, chosen = backend.mitsuba(variant)  # a Ctrl-C while Mitsuba loads is noted, not raised inside it
    ctrl_c.check()
    books = Bookkeeping(root, plan, chosen, backend.versions(), force)
    root.mkdir(parents=True, exist_ok=True)
    remove_orphans(root)
    static = write_static_files(books)
    books.keep_only(static)
    skip = set()
    if executor == "dask":  # renders that need no cluster time: done here, or in the grid's store
        skip = {job.id for job in plan.jobs if job.kind == "shot" and (
            books.done(job.id) or (store is not None and store.holds(books.job_hash(job.id))))}
    compute = make_compute(executor, plan, mi, dr, scene=scene, overrides=overrides, variant=chosen,
                           scheduler=scheduler, skip=skip)
    ctx = RunContext(plan, root, books, Writer(books), compute)
    sharing = store.session(ctx) if store is not None else None
    try:
        _run_jobs(ctx, sharing, ctrl_c)
        ctx.writer.close()
        compute.close()
        if sharing is not None:
            sharing.flush()
    except KeyboardInterrupt:
        ctx.writer.close()
        compute.close()
        if sharing is not None:
            sharing.flush()
        books.write_manifest(complete=False)
        raise Interrupted(ctx.jobs_through, len(plan.jobs), root) from None
    except BaseException:
        try:
            ctx.writer.close()
        finally:
            compute.close()
            books.write_manifest(complete=False)
        raise
    books.write_manifest(complete=True)
    log.info("dataset %s: %d jobs in %.1f s (variant %s)", root, len(plan.jobs), time.perf_counter() - t_start,
             chosen)
    return root


class CtrlC:
    """Ctrl-C (SIGINT) during the job loop stops it at the end of the job it is in: the handler
    only notes it, and :meth:`check` raises KeyboardInterrupt between jobs; a second Ctrl-C
    raises at once. Why: Mitsuba's llvm render, interrupted inside ``mi.render``, can hang for
    good or swallow the interrupt and render on (measured: a SIGINT in a render's kernel left the
    process idle in ``_RenderOp.eval``). Installed only from the main thread and over Python's
    default handler (an application's own handler is left alone); the previous one is restored."""

    def __init__(self) -> None:
        self.pressed = False
        self.previous = None

    def __enter__(self) -> CtrlC:
        if (threading.current_thread() is threading.main_thread()
                and signal.getsignal(signal.SIGINT) is signal.default_int_handler):
            self.previous = signal.signal(signal.SIGINT, self._note)
        return self

    def _note(self, signum, frame) -> None:
        if self.pressed:
            raise KeyboardInterrupt
        self.pressed = True

    def check(self) -> None:
        if self.pressed:
            raise KeyboardInterrupt

    def __exit__(self, *exc) -> None:
        if self.previous is not None:
            signal.signal(signal.SIGINT, self.previous)


def _run_jobs(ctx: RunContext, sharing: StoreSession | None, ctrl_c: CtrlC) -> None:
    """Run the plan's jobs that are not done, in order (counting them in ``ctx.jobs_through``);
    with a grid's store (``sharing``), take the jobs it holds from it and store the others.
    Ctrl-C stops the loop between jobs (:class:`CtrlC`)."""
    progress = Progress(sum(1 for job in ctx.plan.jobs if not ctx.books.done(job.id)))
    for job in ctx.plan.jobs:
        ctrl_c.check()
        kind = JOB_KINDS[job.kind]
        ctx.books.add_truth(kind.truth(ctx.plan, job.item))  # the manifest lists them, done or not
        t0 = time.perf_counter()
        if not ctx.books.done(job.id):
            ctx.writer.progress = progress.next_job(t0)
            if sharing is None:
                kind.run(ctx, job, t0)
            elif not sharing.fetch(job, t0):
                preset = preset_exposure(ctx.plan, ctx.books.exposure, job)
                kind.run(ctx, job, t0)
                sharing.computed(job, preset)
        ctx.writer.drain()
        if sharing is not None:
            sharing.flush()
        ctx.jobs_through += 1

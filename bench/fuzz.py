"""Fuzz the scene schema: thousands of documents through `validate`, hundreds through `render`.

The documents come from the hypothesis strategies of tests/fuzz_strategies.py (every section of
the schema and every acquisition block type, mutations of every shipped scene: deleted,
replaced and inserted keys, wrong types, long and odd strings, huge and tiny numbers, NaN/inf),
derandomized, so that a run is repeatable. Every document goes through
`generator.cli.app.main(["validate", FILE])` in this process; the valid ones among the render
candidates (small scenes, shrunk shipped scenes) through `render` at resolution scale 0.05 and
4 spp. A document must give exit 0, or exit 2 with exactly one `error:` line on stderr; any
exception is a traceback a user would see. Prints the counts and the first line of each
traceback (the failing documents are kept under --keep); exits 1 on any traceback or malformed
error.

    .venv/bin/python bench/fuzz.py                       # 5000 validate, 200 render (a few minutes)
    .venv/bin/python bench/fuzz.py --validate 500 --render 20
"""

from __future__ import annotations

import argparse
import collections
import hashlib
import logging
import os
import shutil
import sys
import tempfile
import time
import traceback
from pathlib import Path

from hypothesis import HealthCheck, Phase, given, settings

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
os.environ.setdefault("OPENCV_LOG_LEVEL", "OFF")  # OpenCV's own stderr lines on garbage PNGs

from tests import fuzz_strategies as fs  # noqa: E402

RENDER_ARGS = ["--spp", "4", "--resolution-scale", "0.05", "--quiet"]
MAX_RENDER_SHOTS = 8


class Tally:
    """Counts per outcome, and the failing documents by the first line of their traceback."""

    def __init__(self, keep: Path):
        self.counts: collections.Counter = collections.Counter()
        self.tracebacks: dict[str, list[str]] = collections.defaultdict(list)
        self.keep = keep
        self.rendered: set[str] = set()

    def traceback(self, stage: str, exc: BaseException, folder: Path) -> None:
        self.counts[f"{stage} tracebacks"] += 1
        frames = traceback.extract_tb(exc.__traceback__)
        where = next((f"{Path(f.filename).relative_to(ROOT)}:{f.lineno}" for f in reversed(frames)
                      if f.filename.startswith(str(ROOT / "generator"))), "?")
        first = traceback.format_exception_only(type(exc), exc)[-1].strip().replace(str(folder), "DIR")
        key = f"{stage}: {first[:200]} (at {where})"
        dest = self.keep / f"{stage}_{self.counts[f'{stage} tracebacks']:04d}"
        shutil.copytree(folder, dest, dirs_exist_ok=True, ignore=shutil.ignore_patterns("out"))
        self.tracebacks[key].append(str(dest / "scene.yaml"))

    def malformed(self, stage: str, err: str, folder: Path) -> None:
        self.counts[f"{stage} malformed errors"] += 1
        dest = self.keep / f"{stage}_malformed_{self.counts[f'{stage} malformed errors']:04d}"
        shutil.copytree(folder, dest, dirs_exist_ok=True, ignore=shutil.ignore_patterns("out"))
        self.tracebacks[f"{stage}: malformed error output {err[-200:]!r}"].append(str(dest / "scene.yaml"))


def run_validate(case, work: Path, tally: Tally) -> int | None:
    tally.counts["validate documents"] += 1
    folder = work / f"v{tally.counts['validate documents']}"
    path = fs.write_case(case, folder)
    try:
        code, _, err = fs.run_cli(["validate", str(path)])
    except Exception as exc:  # a traceback: what the bench is looking for
        tally.traceback("validate", exc, folder)
        return None
    tally.counts[f"validate exit {code}"] += 1
    if code == 2 and not fs.one_error_line(err):
        tally.malformed("validate", err, folder)
    if code not in (0, 2):
        tally.counts["validate other exit"] += 1
    shutil.rmtree(folder, ignore_errors=True)
    return code


def run_render(case, work: Path, tally: Tally, target: int) -> None:
    from generator import api
    from generator.errors import UserError

    if tally.counts["render documents"] >= target:
        return
    tally.counts["render candidates"] += 1
    folder = work / f"r{tally.counts['render candidates']}"
    path = fs.write_case(case, folder)
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    if digest in tally.rendered:  # hypothesis repeats itself: render each document once
        tally.counts["render candidates repeated"] += 1
        shutil.rmtree(folder, ignore_errors=True)
        return
    try:
        api.validate(path)
        n_shots = len(api.plan(path, spp=4, resolution_scale=0.05).shots)
    except UserError:
        tally.counts["render candidates invalid"] += 1
        shutil.rmtree(folder, ignore_errors=True)
        return
    except Exception as exc:
        tally.traceback("validate", exc, folder)
        return
    if n_shots > MAX_RENDER_SHOTS:
        tally.counts["render candidates too many shots"] += 1
        shutil.rmtree(folder, ignore_errors=True)
        return
    tally.counts["render documents"] += 1
    tally.rendered.add(digest)
    out = folder / "out"
    try:
        code, _, err = fs.run_cli(["render", str(path), "--out", str(out), *RENDER_ARGS])
        if code == 0:
            ds = api.open_dataset(out)
            bad = ds.verify()
            if bad or not ds.manifest.complete or len(ds.shots) < n_shots:
                tally.counts["render incomplete datasets"] += 1
                tally.malformed("render", f"verify {bad[:3]}, complete {ds.manifest.complete}", folder)
    except Exception as exc:
        tally.traceback("render", exc, folder)
        return
    tally.counts[f"render exit {code}"] += 1
    if code == 2 and not fs.one_error_line(err):
        tally.malformed("render", err, folder)
    shutil.rmtree(folder, ignore_errors=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--validate", type=int, default=5000, help="documents through validate (default 5000)")
    ap.add_argument("--render", type=int, default=200, help="valid documents through render (default 200)")
    ap.add_argument("--keep", default="fuzz-failures", help="where the failing documents go (default ./fuzz-failures)")
    args = ap.parse_args()
    logging.getLogger().addHandler(logging.NullHandler())  # the CLI's log lines: not this bench's output
    keep = Path(args.keep).resolve()
    tally = Tally(keep)
    common = dict(derandomize=True, database=None, deadline=None, phases=[Phase.generate],
                  suppress_health_check=list(HealthCheck))
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="plasterbench-fuzz-") as tmp:
        work = Path(tmp)

        @settings(max_examples=args.validate, **common)
        @given(case=fs.validate_cases())
        def validate_all(case):
            run_validate(case, work, tally)

        @settings(max_examples=max(args.render * 20, 1), **common)
        @given(case=fs.render_cases())
        def render_all(case):
            run_render(case, work, tally, args.render)

        validate_all()
        t1 = time.perf_counter()
        if args.render:
            render_all()
        t2 = time.perf_counter()
    c = tally.counts
    print(f"validate: {c['validate documents']} documents, exit 0: {c['validate exit 0']}, "
          f"exit 2: {c['validate exit 2']}, tracebacks: {c['validate tracebacks']}, "
          f"malformed errors: {c['validate malformed errors']} ({t1 - t0:.0f} s)")
    print(f"render:   {c['render documents']} documents (of {c['render candidates']} candidates: "
          f"{c['render candidates invalid']} invalid, "
          f"{c['render candidates too many shots']} > {MAX_RENDER_SHOTS} shots, "
          f"{c['render candidates repeated']} repeated)"
          f", exit 0: {c['render exit 0']}, exit 2: {c['render exit 2']}, tracebacks: {c['render tracebacks']}, "
          f"malformed errors: {c['render malformed errors']} ({t2 - t1:.0f} s)")
    for key, paths in sorted(tally.tracebacks.items()):
        print(f"  {len(paths)}× {key}\n      e.g. {paths[0]}")
    failed = sum(len(p) for p in tally.tracebacks.values())
    if args.render and c["render documents"] < args.render:
        print(f"only {c['render documents']} of {args.render} render documents were valid and small enough")
        return 1
    return 1 if failed or c["validate other exit"] else 0


if __name__ == "__main__":
    sys.exit(main())

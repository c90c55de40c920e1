"""``plasterbench report DIR``: write the dataset's report page, ``DIR/report/index.html``.

Two entry points for the main CLI: :func:`add_parser` adds the ``report`` subcommand to its
subparsers, :func:`run` executes it (exit 0; a folder that is not a dataset raises
:class:`~generator.errors.UserError`, which the main CLI prints as ``error: ...``, exit 2).
"""

from __future__ import annotations

import argparse
import sys


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``report`` to an argparse subparsers object."""
    p = subparsers.add_parser(
        "report", help="write DIR/report/index.html: a static page to look at a rendered dataset",
        description="Write DIR/report/index.html, a static page (no server, no JavaScript) with the scene "
                    "summary, a plot of the camera network, thumbnails of every shot by acquisition block, "
                    "the ground-truth maps of every camera and the pair, sweep and photometric tables. "
                    "Images whose sources are unchanged since the last report are kept.")
    p.add_argument("dataset", help="dataset folder (holds manifest.json)")
    p.add_argument("--force", action="store_true", help="rebuild every image, not only those whose sources changed")
    return p


def run(args) -> int:
    """Execute ``plasterbench report DIR``; returns the exit status (0)."""
    from generator import api  # lazy: generator.api imports the whole pipeline (~1 s); --help needs none of it

    index = api.write_report(args.dataset, force=args.force)
    sys.stdout.write(f"report written to {index}\n")
    return 0

"""Progress of a run: a redrawn bar on a terminal, plain log lines elsewhere."""

from __future__ import annotations

import logging
import re
import shutil
import sys
import time

log = logging.getLogger(__name__)


class ProgressBar:
    """On a terminal, one redrawn line: a bar, done/total, overall ETA and the last job's times;
    elsewhere (logs, CI) nothing here — plain log lines instead. --quiet turns both off."""

    WIDTH = 24  # characters of the bar

    def enabled(self) -> bool:
        return sys.stderr.isatty() and log.isEnabledFor(logging.INFO)

    def show(self, line: str) -> None:
        m = re.match(r"\[(\d+)/(\d+)", line)
        done, total = (int(m.group(1)), int(m.group(2))) if m else (0, 1)
        filled = int(self.WIDTH * done / max(total, 1))
        cols = shutil.get_terminal_size((100, 20)).columns
        text = f"\r[{'#' * filled}{'.' * (self.WIDTH - filled)}] {line}"
        sys.stderr.write(text[: cols - 1].ljust(cols - 1))
        if done >= total:
            sys.stderr.write("\n")
        sys.stderr.flush()

    def report(self, line: str) -> None:
        """A finished job's line: onto the bar, or into the log."""
        if self.enabled():
            self.show(line)
        else:
            log.info("%s", line)


BAR = ProgressBar()


class Progress:
    """``[k/N, ETA m:ss] `` of the jobs this run does (not those a resume skips); the overall
    ETA comes from the jobs run so far in this run."""

    def __init__(self, todo: int):
        self.todo = todo
        self.started = 0
        self.t0 = time.perf_counter()

    def next_job(self, now: float) -> str:
        """The prefix of the job starting at ``now`` (time.perf_counter())."""
        self.started += 1
        n = self.started
        eta = (now - self.t0) / (n - 1) * (self.todo - n + 1) if n > 1 else float("nan")
        eta_text = "?" if eta != eta else f"{int(eta // 60)}:{int(eta % 60):02d}"
        return f"[{n}/{self.todo}, ETA {eta_text}] "

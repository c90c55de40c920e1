"""The one error type for user input.

Every mistake a user can make — in a scene file, on the command line, in a dataset folder —
is raised as :class:`UserError`, which carries where the mistake is (file and key path) and
what was expected. The CLI prints its message and exits with status 2; it never shows a
traceback for it.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable


class UserError(Exception):
    """A mistake in user input: a scene file, a command-line option, a dataset folder.

    Parameters
    ----------
    message : str
        What is wrong and what is expected, e.g. ``"must be > 0, got -0.1"``.
    file : str, optional
        The file the mistake is in.
    path : str, optional
        The key path inside that file, e.g. ``"cameras[0].intrinsics.fx"``.
    """

    def __init__(self, message: str, file: str | None = None, path: str | None = None):
        super().__init__(message)
        self.message = message
        self.file = file
        self.path = path

    def __str__(self) -> str:
        parts = [p for p in (self.file, self.path) if p]
        return ": ".join([*parts, self.message])

    def located(self, file: str | None = None, prefix: str | None = None) -> UserError:
        """Return a copy with the file set (if not already) and the key path prefixed."""
        path = self.path
        if prefix:
            path = _join(prefix, path) if path else prefix
        return UserError(self.message, file=self.file or file, path=path)


def _join(prefix: str, path: str) -> str:
    if path.startswith("["):
        return prefix + path
    return f"{prefix}.{path}"


# A scene error is a user error; the alias keeps call sites readable.
SceneError = UserError


def did_you_mean(word: str, choices: Iterable[str]) -> str:
    """Return ``" (did you mean 'x'?)"`` for the closest choice, or ``""`` when none is close."""
    choices = [str(c) for c in choices]
    close = difflib.get_close_matches(str(word), choices, n=1, cutoff=0.6)
    if not close and len(str(word)) >= 3:  # a prefix of a longer name: 'isprs' → 'isprs_benchmark'
        close = [c for c in choices if c.startswith(str(word))][:1]
    return f" (did you mean '{close[0]}'?)" if close else ""

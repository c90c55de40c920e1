"""The text of numbers: one formatter for export files, the report page, evaluation tables and CLI lines."""

from __future__ import annotations

import math

import numpy as np


def format_number(value, digits: int | None = None, fixed: bool = False, missing: str | None = None) -> str:
    """The text of a number, or of a list of numbers as ``[a, b, c]``.

    Parameters
    ----------
    value : float, int, bool, None, list/tuple of those, or anything else (``str(value)``)
    digits : int or None
        None: the shortest text that reads back to the same float64 (``repr``), zero as ``0`` —
        what export files write, so that no digit of a ground-truth value is lost. An int:
        that many significant digits (``{:.{digits}g}``), or with ``fixed`` that many decimals
        (``{:.{digits}f}``), for text a person reads.
    fixed : bool
        ``digits`` counts decimals instead of significant digits.
    missing : str or None
        The text of None and of NaN (evaluation tables write ``-``); None: ``None`` and ``nan``.

    Returns
    -------
    str ; ints (numpy's too) as they are, bools as ``True``/``False``, ±inf as ``inf``/``-inf``.
    """
    if value is None:
        return "None" if missing is None else missing
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value))
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        x = float(value)
        if math.isnan(x):
            return "nan" if missing is None else missing
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        if digits is None:
            return "0" if x == 0.0 else repr(x)
        return f"{x:.{digits}f}" if fixed else f"{x:.{digits}g}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(format_number(v, digits, fixed, missing) for v in value) + "]"
    return str(value)


__all__ = ["format_number"]

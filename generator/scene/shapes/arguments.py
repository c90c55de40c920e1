"""Argument checks of the mesh builders: numbers and vectors, ``ValueError`` naming the argument.

The builders are a library called from code (and from the scene's geometry, whose values the
scene model has already validated), so they raise ``ValueError`` rather than UserError.
"""

from __future__ import annotations

import math
import numbers
from typing import Sequence, Union

import numpy as np

ArrayLike = Union[float, Sequence[float], np.ndarray]


def require_positive(name: str, value) -> float:
    """Return ``value`` as float, raising ``ValueError`` unless finite and > 0."""
    # bool is an int subclass; True as a size is always a caller mistake
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a real number > 0, got {value!r}")
    value = float(value)
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f"{name} must be > 0, got {value!r}")
    return value


def require_non_negative(name: str, value) -> float:
    """Return ``value`` as float, raising ``ValueError`` unless finite and >= 0."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a real number >= 0, got {value!r}")
    value = float(value)
    if not math.isfinite(value) or value < 0.0:
        raise ValueError(f"{name} must be >= 0, got {value!r}")
    return value


def require_count(name: str, value, minimum: int) -> int:
    """Return ``value`` as int, raising ``ValueError`` unless integral and >= minimum."""
    # accept integral floats such as 128.0 (YAML/JSON configs); reject bool,
    # fractional and non-finite values
    integral = isinstance(value, numbers.Integral) or (
        isinstance(value, numbers.Real) and math.isfinite(float(value))
        and float(value).is_integer())
    if isinstance(value, bool) or not integral:
        raise ValueError(
            f"{name} must be an integer >= {minimum}, got {value!r}")
    if int(value) < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value!r}")
    return int(value)


def require_vector3(name: str, value) -> np.ndarray:
    """Return ``value`` as a finite float64 array of shape (3,)."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(
            f"{name} must be 3 finite numbers, got {value!r}") from None
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be 3 finite numbers, got {value!r}")
    return arr

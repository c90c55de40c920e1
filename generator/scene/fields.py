"""The scene model's field types and the value checks its ``_check`` methods share.

Units: metres, degrees for rotations, pixels for intrinsics. Each check takes the ``fail(key,
message)`` of :func:`generator.scene.schema.parse_dataclass`, which raises a UserError at the
field's key path.
"""

from __future__ import annotations

import math
import re

import numpy as np

Vec3 = tuple[float, float, float]
Vec2 = tuple[float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]
Mat4 = tuple[
    tuple[float, float, float, float],
    tuple[float, float, float, float],
    tuple[float, float, float, float],
    tuple[float, float, float, float],
]
Color = float | Vec3

# Ids become file names (cameras/<id>.json): keep them to a safe alphabet.
ID_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")


def check_id(fail, value: str) -> None:
    if not ID_PATTERN.match(value) or value in (".", ".."):
        fail("id", f"expected letters, digits, '_', '-', '.' (max 64, not starting with a symbol), got {value!r}")


def check_positive(fail, key: str, value: float | int | None) -> None:
    """None passes: an optional field left out."""
    if value is not None and not value > 0:
        fail(key, f"must be > 0, got {value}")


def check_sections(fail, sections: int) -> None:
    """Polygon corners around a tessellated round shape's axis."""
    if sections < 3:
        fail("sections", f"must be >= 3, got {sections}")


def check_unit_colour(fail, key: str, value: Color) -> None:
    values = value if isinstance(value, tuple) else (value,)
    if any(v < 0 or v > 1 for v in values):
        fail(key, f"must be within [0, 1], got {value}")


def check_nonnegative_colour(fail, key: str, value: Color) -> None:
    values = value if isinstance(value, tuple) else (value,)
    if any(v < 0 for v in values):
        fail(key, f"must be >= 0, got {value}")


def check_nonzero(fail, key: str, vector: tuple[float, ...]) -> None:
    if math.sqrt(sum(v * v for v in vector)) < 1e-12:
        fail(key, f"must be a non-zero vector, got {list(vector)}")


def check_rotation(fail, key: str, R: np.ndarray) -> None:
    """R : (3, 3) float, a proper rotation (orthonormal, det +1) within 1e-6."""
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
        fail(key, f"the rotation must be orthonormal with determinant +1 (tolerance 1e-6), got {R.tolist()}")


def check_resolution(fail, resolution: tuple[int, int]) -> None:
    """(width, height) of a sensor, pixels."""
    if any(not 1 <= r <= 65536 for r in resolution):
        fail("resolution", f"expected [width, height] in pixels, got {list(resolution)}")


# File-system limits a file reference must keep (POSIX NAME_MAX and PATH_MAX on Linux).
MAX_NAME_BYTES = 255
MAX_PATH_BYTES = 4096


def file_reference_problem(text: str, lookup_suffix: str = "") -> str | None:
    """What makes ``text`` unusable as a file name, or None.

    A NUL cannot be in a file name, and the file system refuses a name component over 255
    bytes or a path over 4096 (``OSError: File name too long``). ``lookup_suffix``: what a
    lookup appends (a pattern NAME is looked up as ``NAME.yaml``), counted in the limits.
    """
    if "\x00" in text:
        return "must not contain a NUL character"
    encoded = text.encode("utf-8", "surrogatepass")
    extra = len(lookup_suffix.encode())
    if len(encoded) + extra > MAX_PATH_BYTES:
        return f"is too long for the file system: {len(encoded)} bytes, at most {MAX_PATH_BYTES - extra}"
    longest = max(encoded.replace(b"\\", b"/").split(b"/"), key=len)
    if len(longest) + extra > MAX_NAME_BYTES:
        start = longest[:20].decode("utf-8", "ignore")
        return (f"is too long for the file system: a name of {len(longest)} bytes ({start!r}...), "
                f"at most {MAX_NAME_BYTES - extra}" + (f" (it is looked up as NAME{lookup_suffix})" if extra else ""))
    return None


def check_file_reference(fail, key: str, text: str) -> None:
    """A file name the file system can open (see :func:`file_reference_problem`)."""
    problem = file_reference_problem(text)
    if problem is not None:
        fail(key, f"a file name {problem}")

"""Pair tables: [J]'s camera-angle × base-to-height bins, and the CSV/JSON files of pair rows.

The rows are :class:`generator.cameras.pairs.PairGeometry` (or dicts with its keys). [J] is
the texture-photogrammetry accuracy study (Jennings & Black, ../shared/seeds/003_...), whose
Tables 2 and 3 bin the camera angle at 0–15–30–45–>45° and the base-to-height ratio at
0–0.1–0.3–0.5–1.0–>1.0.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Literal

import numpy as np

from generator.cameras.pairs import PAIR_UNITS, PairGeometry
from generator.errors import UserError
from generator.io import atomic_write_text

#: [J] Tables 2 and 3: bin edges (lower edge inclusive; the last bin is open).
CAMERA_ANGLE_EDGES_DEG: tuple[float, ...] = (0.0, 15.0, 30.0, 45.0, math.inf)
BASE_TO_HEIGHT_EDGES: tuple[float, ...] = (0.0, 0.1, 0.3, 0.5, 1.0, math.inf)


def _bin_labels(edges: Sequence[float], unit: str = "") -> list[str]:
    """``["0-15 deg", ..., ">45 deg"]`` from the edges."""
    return [f"{lo:g}-{hi:g}{unit}" if math.isfinite(hi) else f">{lo:g}{unit}" for lo, hi in zip(edges[:-1], edges[1:])]


_ANGLE_KEYS = {"camera": "camera_angle_deg", "intersection": "intersection_angle_deg"}
_RATIO_KEYS = {"simple": "bh_simple", "surface": "bh_surface", "camera": "bh_camera"}


@dataclass(frozen=True)
class PairBins:
    """Pair counts per (camera-angle bin × base-to-height bin), laid out like [J] Tables 2–3."""

    angle: str
    """Which angle was binned: "camera" (optical axes) or "intersection" (rays at the target)."""
    ratio: str
    """Which base-to-height ratio was binned: "simple", "surface" or "camera"."""
    angle_edges_deg: tuple[float, ...]
    ratio_edges: tuple[float, ...]
    counts: np.ndarray = field(compare=False)
    """(n_angle_bins, n_ratio_bins) int64: number of pairs in each cell."""
    unbinned: int = 0
    """Pairs with a NaN angle or ratio (not counted in any cell)."""

    @property
    def angle_labels(self) -> list[str]:
        return _bin_labels(self.angle_edges_deg, " deg")

    @property
    def ratio_labels(self) -> list[str]:
        return _bin_labels(self.ratio_edges)

    def as_dict(self) -> dict:
        return {
            "angle": self.angle, "ratio": self.ratio,
            "angle_bins_deg": self.angle_labels, "ratio_bins": self.ratio_labels,
            "counts": self.counts.astype(int).tolist(), "unbinned": int(self.unbinned),
        }

    def to_text(self) -> str:
        """A plain-text table: rows camera-angle bins, columns base-to-height bins."""
        head = [f"{self.angle} angle \\ {self.ratio} B/H", *self.ratio_labels]
        body = [[lab, *(str(int(c)) for c in row)] for lab, row in zip(self.angle_labels, self.counts)]
        widths = [max(len(r[i]) for r in [head, *body]) for i in range(len(head))]
        lines = ["  ".join(c.rjust(w) for c, w in zip(r, widths)) for r in [head, *body]]
        if self.unbinned:
            lines.append(f"unbinned (NaN): {self.unbinned}")
        return "\n".join(lines) + "\n"


def _value(row, key: str) -> float:
    return float(row[key] if isinstance(row, Mapping) else getattr(row, key))


def _bin_index(x: float, edges: Sequence[float]) -> int:
    """Index of the bin [edges[i], edges[i+1]) holding x (values below edges[0] go to bin 0)."""
    i = int(np.searchsorted(np.asarray(edges[1:-1]), x, side="right"))
    return i


def bin_pairs(rows: Iterable[PairGeometry | Mapping], angle: Literal["camera", "intersection"] = "camera",
              ratio: Literal["simple", "surface", "camera"] = "simple",
              angle_edges_deg: Sequence[float] = CAMERA_ANGLE_EDGES_DEG,
              ratio_edges: Sequence[float] = BASE_TO_HEIGHT_EDGES) -> PairBins:
    """Count pairs per camera-angle × base-to-height cell, with [J]'s bins.

    [J] Tables 2 and 3 bin "Camera angle" at 0 → 15 → 30 → 45 → >45 deg and "Base-to-height
    ratio" at 0.0 → 0.1 → 0.3 → 0.5 → 1.0 → >1.0. [J] does not say which side of an edge is
    closed; here each bin is ``[lower, upper)`` (a value on an edge goes to the upper bin) and
    the last bin is open (+inf included).

    Parameters
    ----------
    rows : iterable of PairGeometry or dicts with the same keys
    angle : "camera" (optical axes, [J]'s software definition; default) or "intersection"
    ratio : "simple" (default), "surface" or "camera"
    angle_edges_deg, ratio_edges : increasing edges; default [J]'s

    Returns
    -------
    PairBins
    """
    if angle not in _ANGLE_KEYS:
        raise UserError(f"angle must be one of {sorted(_ANGLE_KEYS)}, got {angle!r}")
    if ratio not in _RATIO_KEYS:
        raise UserError(f"ratio must be one of {sorted(_RATIO_KEYS)}, got {ratio!r}")
    a_edges, r_edges = tuple(float(e) for e in angle_edges_deg), tuple(float(e) for e in ratio_edges)
    counts = np.zeros((len(a_edges) - 1, len(r_edges) - 1), dtype=np.int64)
    unbinned = 0
    for row in rows:
        a, r = _value(row, _ANGLE_KEYS[angle]), _value(row, _RATIO_KEYS[ratio])
        if math.isnan(a) or math.isnan(r):
            unbinned += 1
            continue
        counts[_bin_index(a, a_edges), _bin_index(r, r_edges)] += 1
    return PairBins(angle, ratio, a_edges, r_edges, counts, unbinned)


def _as_row(row) -> dict:
    return dict(row) if isinstance(row, Mapping) else row.as_dict()


def _columns(rows: list[dict]) -> list[str]:
    cols = [f.name for f in fields(PairGeometry)]
    extra = [k for r in rows for k in r if k not in cols]
    return [c for c in cols if any(c in r for r in rows)] + list(dict.fromkeys(extra))


def write_table_csv(path: str | Path, rows: Iterable[PairGeometry | Mapping]) -> None:
    """Write pair rows as CSV (header = the PairGeometry field names; units in the names).

    Floats are written with ``repr`` precision; +inf as ``inf``. Atomic (temp file + rename).
    """
    rows = [_as_row(r) for r in rows]
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=_columns(rows), lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(path, buf.getvalue())


def _json_safe(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None  # JSON has no inf/NaN; a staggered pair's camera ratio (+inf) becomes null
    if isinstance(v, (np.floating, np.integer, np.bool_)):
        return _json_safe(v.item())
    return v


def write_table_json(path: str | Path, rows: Iterable[PairGeometry | Mapping],
                     bins: PairBins | Sequence[PairBins] | None = None) -> None:
    """Write pair rows as JSON ``{"units": {...}, "rows": [...], "bins": [...]}``.

    Non-finite numbers (e.g. the +inf camera base-to-height ratio of a staggered pair) are
    written as ``null``. Atomic (temp file + rename).
    """
    data: dict = {"units": PAIR_UNITS, "rows": [{k: _json_safe(v) for k, v in _as_row(r).items()} for r in rows]}
    if bins is not None:
        data["bins"] = [b.as_dict() for b in ([bins] if isinstance(bins, PairBins) else bins)]
    atomic_write_text(path, json.dumps(data, indent=2, allow_nan=False) + "\n")


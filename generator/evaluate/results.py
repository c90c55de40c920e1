"""An evaluation's result and its files (no renderer): evaluation.json and the pictures."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from generator import io
from generator.evaluate.report import difference_picture, error_colors, histogram_picture
from generator.evaluate.settings import Reconstruction


@dataclass
class Evaluation:
    """The report (plain data, what evaluation.json holds) and the arrays for the pictures
    (picture name → keyword arguments of its writer, see ``PICTURES``)."""

    report: dict
    pictures: dict = field(default_factory=dict)


def clean(value):
    """Plain JSON data: numpy scalars to Python, NaN/±inf to None."""
    if isinstance(value, dict):
        return {str(k): clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [clean(v) for v in value]
    if isinstance(value, np.ndarray):
        return clean(value.tolist())
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return v if math.isfinite(v) else None
    if isinstance(value, Path):
        return str(value)
    return value


def _write_difference(path: Path, spec: dict) -> None:
    io.write_png(path, difference_picture(**spec))


def _write_histogram(path: Path, spec: dict) -> None:
    io.write_png(path, histogram_picture(**spec))


def _write_errors_ply(path: Path, spec: dict) -> None:
    colours = error_colors(spec["values"], spec["limit"], signed=True)
    colours[~np.isfinite(spec["values"])] = (128, 128, 128)
    # CloudCompare and MeshLab read the extra vertex property as a scalar field
    io.write_ply(path, {"x y z": np.asarray(spec["points"], np.float64), "red green blue": colours,
                        "distance": spec["values"].astype(np.float32)}, spec["faces"],
                 comment="plasterbench evaluate")


# picture name (a key of Evaluation.pictures) → (file name, writer(path, spec))
PICTURES: dict[str, tuple[str, Callable[[Path, dict], None]]] = {
    "difference": ("difference.png", _write_difference),
    "histogram": ("histogram.png", _write_histogram),
    "ply": ("errors.ply", _write_errors_ply),
}


def default_output(dataset_dir: str | Path, reconstruction: Reconstruction, name: str | None = None) -> Path:
    """DATASET/evaluations/<name>/, name = the input file's stem by default."""
    return Path(dataset_dir) / "evaluations" / (name or Path(reconstruction.path).stem)


def write_evaluation(result: Evaluation, out_dir: str | Path, pictures: bool = True) -> list[str]:
    """Write evaluation.json and the pictures into ``out_dir``; return the written file names."""
    out = Path(out_dir)
    written = []
    if pictures:
        for key, (name, write) in PICTURES.items():
            if key in result.pictures:
                write(out / name, result.pictures[key])
                written.append(name)
    report = dict(result.report, files=sorted(["evaluation.json", *written]))
    io.write_json(out / "evaluation.json", report)
    result.report["files"] = report["files"]
    return report["files"]

"""Score a reconstruction against a dataset's ground truth: ``plasterbench evaluate`` (no renderer).

Three families of figures (docs/metrics.md gives every formula and default):

1. reference view (seed 000): accuracy a and completeness c of a depth, disparity or normal
   map in one camera's pixels, over the masks of ``generator.evaluate.masks.MASKS`` (object,
   no shadows, uniformity, discontinuity and their complements, as the dataset ships them);
   Middlebury/ETH3D figures of a disparity map; angular errors of a normal map;
2. 3D (seed 002): signed distances of a cloud or mesh (or a back-projected map) to the exact
   scene surface, completeness, F-score, roughness, self-intersecting faces;
3. robust norms (seed 003): E_n for n = 1/5, 1/2, 1, 2 and the median, the optional
   7-parameter registration that minimises E_1/2, accuracy as 1:N of a scale length.

Inputs are tables too: ``KINDS`` maps what the reconstruction is (depth, disparity, normals,
cloud, mesh) to its evaluation (one module each); readers by file suffix live in
generator.evaluate.inputs. The modules, in reading order: settings (what is scored, with which
parameters), reference (the dataset side), masks, figures (shared rules), depth, disparity,
normals, cloud (the 3D family), results (evaluation.json and the pictures).

    from generator.evaluate.core import evaluate
    from generator.evaluate.results import write_evaluation
    from generator.evaluate.settings import Reconstruction
    result = evaluate("renders/sphere", Reconstruction("depth", "R.pfm"), camera="cam0")
    result.report["figures"]["reference_view"]["masks"]["all"]["accuracy"]
    write_evaluation(result, "renders/sphere/evaluations/R")
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path

from generator import __version__
from generator.errors import UserError
from generator.evaluate.cloud import evaluate_surface_file
from generator.evaluate.depth import evaluate_depth
from generator.evaluate.disparity import evaluate_disparity
from generator.evaluate.normals import evaluate_normals
from generator.evaluate.reference import Reference
from generator.evaluate.results import Evaluation, clean
from generator.evaluate.settings import Reconstruction, Settings
from generator.threads import one_blas_thread


@dataclass(frozen=True)
class Kind:
    """How one kind of reconstruction is evaluated."""

    run: Callable[[Reference, Reconstruction, Settings], Evaluation]
    # a map is in one camera's pixels: with several cameras, --camera must say which
    needs_camera: bool


KINDS: dict[str, Kind] = {
    "depth": Kind(evaluate_depth, True),
    "disparity": Kind(evaluate_disparity, True),
    "normals": Kind(evaluate_normals, True),
    "cloud": Kind(evaluate_surface_file, False),
    "mesh": Kind(evaluate_surface_file, False),
}


def _input_report(recon: Reconstruction, result: Evaluation) -> dict:
    """The report's "input": the kind, the file, the options given, and what was read."""
    path = Path(recon.path)
    options = {k: v for k, v in asdict(recon).items() if k not in ("kind", "path") and v is not None
               and (recon.kind == "normals" or k not in ("frame", "convention"))}
    return {"kind": recon.kind, "file": str(path), "format": path.suffix.lower().lstrip("."), **options,
            **result.report["input"]}


def evaluate(dataset_dir: str | Path, reconstruction: Reconstruction, camera: str | None = None,
             settings: Settings = Settings()) -> Evaluation:
    """Score ``reconstruction`` against the dataset in ``dataset_dir``; see the module docstring."""
    if reconstruction.kind not in KINDS:
        raise UserError(f"unknown reconstruction kind {reconstruction.kind!r}; known: {', '.join(KINDS)}")
    kind = KINDS[reconstruction.kind]
    if not settings.delta > 0:
        raise UserError(f"must be > 0, got {settings.delta}", path="--delta")
    with one_blas_thread():  # generator.threads: small products, faster on one thread
        ref = Reference(dataset_dir, camera, kind.needs_camera)
        result = kind.run(ref, reconstruction, settings)
    report = {
        "schema": 1,
        "tool": f"plasterbench evaluate {__version__}",
        "dataset": str(ref.root),
        "scene": ref.ds.manifest.scene.name,
        "camera": ref.camera_id,
        "input": _input_report(reconstruction, result),
        "parameters": asdict(settings),
        "figures": result.report["figures"],
    }
    return replace(result, report=clean(report))

"""The public Python API: what ``plasterbench`` does, as functions that return typed objects.

    from generator import api

    scene = api.load_scene("scenes/sphere_on_plane.yaml")       # or a dict, validated alike
    ds = api.render(scene, "renders/sphere", resolution_scale=0.5, spp=4)   # → Dataset
    depth = ds.truth("cam0", "depth")                            # (H, W) float32, metres, camera z
    result = api.evaluate(ds, "cam0", depth="my_depth.pfm")      # → Evaluation (written to DIR/evaluations/)
    folder = api.export(ds, "colmap")                            # → Path of DIR/exports/colmap
    mi_scene, sensor = api.mitsuba_scene(scene, "cam0")          # the Mitsuba objects of that camera

The command line (generator.cli) is a thin layer over these functions: the same defaults, the
same checks, the same :class:`~generator.errors.UserError` messages (file, key path, what is
wrong). A scene may be given as a YAML path, as plain data (a dict as the YAML would parse to)
or as a loaded :class:`~generator.scene.config.Scene`; ``None`` is the default benchmark scene.
A path goes to the pipeline as it is, so its later errors (a mesh that does not load, a pattern
not found) name the file; a loaded Scene's name no file.

Importing this module loads no renderer: Mitsuba is imported by :func:`render` and
:func:`mitsuba_scene` only, through generator.render.backend.
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Union

from generator import pipeline
from generator.dataset.reader import Dataset, load
from generator.errors import UserError, did_you_mean
from generator.pipeline import Interrupted, Overrides, Plan, make_plan, render_dataset
from generator.pipeline import variants as grids
from generator.pipeline.mitsuba_scenes import MitsubaScenes, rendered_camera
from generator.render import backend
from generator.render.scene import load_sensor
from generator.scene.config import Scene, scene_to_data
from generator.scene.overrides import Setting, plain_data, scene_with_settings, settings_of

if TYPE_CHECKING:
    from generator.evaluate import batch
    from generator.evaluate.results import Evaluation
    from generator.evaluate.settings import Reconstruction, Settings
    from generator.export import ExportOptions

# The evaluator (scipy, trimesh), the exporters and the report load when first used, not with
# this module: `plasterbench render --no-report` needs none of them, and importing them took
# 0.7 s and tens of MB of a render's memory (bench/bench_overhead.py; tests/test_render_memory.py
# checks what a render imports). Their public types stay attributes of this module (__getattr__).
_LAZY_NAMES = {"Reconstruction": "generator.evaluate.settings", "Settings": "generator.evaluate.settings",
               "Evaluation": "generator.evaluate.results", "ExportOptions": "generator.export"}


def __getattr__(name: str):
    module = _LAZY_NAMES.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value

# What a scene argument may be: a YAML file, plain data, a loaded Scene (None: the default scene).
SceneSource = Union[str, os.PathLike, Mapping, Scene, None]
# What a dataset argument may be: its folder or an opened Dataset.
DatasetSource = Union[str, os.PathLike, Dataset]
# Overrides of a scene's values (``--set``): {PATH: value} or ["PATH=VALUE", ...] (VALUE as YAML).
Sets = Union[Mapping[str, Any], Sequence[str], str, None]
# What a variants argument may be: a variants file, its plain data, or None (the scene file's own
# ``variants:`` section).
VariantsSource = Union[str, os.PathLike, Mapping, None]

DICT_NAME = "<dict>"  # how errors name a scene given as plain data (unless a name is given)

PREVIEW_SPP = 16  # `--preview`: these unless spp / resolution_scale are given
PREVIEW_SCALE = 0.25
PREVIEW_SUFFIX = "-preview"  # appended to the default output folder's name


# --------------------------------------------------------------------------------------------
# Scenes


def _scene_base(source: SceneSource, base_dir, name: str | None = None) -> tuple[grids.SceneBase, str | None]:
    """(the scene's plain data with the file it resolves against, the name its errors give
    when that is not the file): a YAML file, plain data, a loaded Scene or None."""
    if source is None or isinstance(source, (str, os.PathLike)):
        return grids.SceneBase.of_file(source), None
    if isinstance(source, Scene):  # its resolved data loads back to itself; its files are absolute
        return grids.SceneBase(scene_to_data(source), None, None), None
    label = name or DICT_NAME
    # scene_from_data resolves relative paths against the folder of the file it is told of
    anchor = Path(base_dir if base_dir is not None else ".").resolve() / "scene.yaml"
    return grids.SceneBase(plain_data(source), str(anchor), Path(label)), label


def _relabel(exc: UserError, base: grids.SceneBase, label: str | None) -> UserError:
    """A scene error of plain data names ``label``, not the file its paths resolve against."""
    if label is not None and exc.file == base.file:
        return UserError(exc.message, file=label, path=exc.path)
    return exc


def _settings(sets: Sets, base: grids.SceneBase, label: str | None) -> tuple[Setting, ...]:
    return settings_of(sets, label or base.file)


def load_scene(source: str | os.PathLike | Mapping | Scene, base_dir: str | os.PathLike | None = None, *,
               name: str | None = None, sets: Sets = None) -> Scene:
    """A validated :class:`~generator.scene.config.Scene` from a YAML file or from plain data.

    Plain data (a dict as ``yaml.safe_load`` of a scene file gives) is validated exactly like a
    file: an error is a :class:`~generator.errors.UserError` naming ``name`` (default
    ``"<dict>"``) and the key path, e.g. ``<dict>: objects[0].radius: must be > 0, got -0.1``.
    Its relative mesh and pattern paths resolve against ``base_dir`` (default: the working
    directory), as a file's resolve against its folder (``base_dir`` is ignored for a file).
    A Scene is returned as it is (or, with ``sets``, its resolved data with them).

    ``sets``: overrides applied to the plain data before validation, as ``--set`` does
    (docs/scene-schema.md, "Overrides"): ``{"projectors[lcd].pattern": "speckle"}`` (values as
    they are) or ``["render.spp=16", "objects[dome].center=[0, 0, 0.1]"]`` (values as YAML).
    A wrong path or value raises UserError naming the scene and ``--set PATH``.
    """
    if isinstance(source, Scene) and not sets:
        return source
    base, label = _scene_base(source, base_dir, name)
    try:
        return scene_with_settings(base.data, _settings(sets, base, label), base.file)
    except UserError as exc:
        raise _relabel(exc, base, label) from None


def _pipeline_scene(source: SceneSource, base_dir, name: str | None = None, sets: Sets = None
                    ) -> tuple[object, Path | None]:
    """(what the pipeline takes as its scene, the file errors name): a path without ``sets``
    goes through as it is (so the pipeline's messages are the command line's); plain data, or a
    file with ``sets``, is loaded here first (later errors still name the file)."""
    if (source is None or isinstance(source, (str, os.PathLike))) and not sets:
        return source, None
    if isinstance(source, Scene) and not sets:
        return source, None
    scene = load_scene(source, base_dir, name=name, sets=sets)
    if source is None or isinstance(source, (str, os.PathLike)):
        return scene, Path(source) if source is not None else pipeline.DEFAULT_SCENE
    return scene, Path(name or DICT_NAME) if isinstance(source, Mapping) else None


def overrides(spp: int | None = None, seed: int | None = None, resolution_scale: float | None = None,
              preview: bool = False) -> Overrides:
    """The render-setting overrides of the ``render`` options (``preview``: spp 16 and scale 0.25
    unless given). Checked when applied, like scene values (``--spp: ... got 12``)."""
    if preview:
        spp = PREVIEW_SPP if spp is None else spp
        resolution_scale = PREVIEW_SCALE if resolution_scale is None else resolution_scale
    return Overrides(spp=spp, resolution_scale=resolution_scale, seed=seed)


def validate(source: SceneSource, base_dir: str | os.PathLike | None = None, *, name: str | None = None,
             sets: Sets = None) -> Scene:
    """Load a scene (with ``sets`` applied, as :func:`load_scene`) and check everything a render
    would need short of rendering: the geometry builds, the acquisition expands, every pattern
    in use loads. Returns the Scene."""
    if (source is None or isinstance(source, (str, os.PathLike))) and not sets:
        return pipeline.validate(source)
    return pipeline.validate(*_pipeline_scene(source, base_dir, name, sets))


def summary(scene: Scene) -> str:
    """One line: objects, lights, projectors, cameras (with blocks), shots, quality."""
    return pipeline.summary(scene)


def plan(scene: SceneSource = None, *, spp: int | None = None, seed: int | None = None,
         resolution_scale: float | None = None, preview: bool = False,
         base_dir: str | os.PathLike | None = None, sets: Sets = None) -> Plan:
    """Everything a :func:`render` with these options would do, computed without a renderer:
    cameras, shots, render units and the jobs with the hash of each job's inputs."""
    scene_arg, scene_file = _pipeline_scene(scene, base_dir, sets=sets)
    return make_plan(scene_arg, overrides(spp, seed, resolution_scale, preview), scene_file=scene_file)


def plan_table(scene: SceneSource = None, out: str | os.PathLike | None = None, *, spp: int | None = None,
               seed: int | None = None, resolution_scale: float | None = None, preview: bool = False,
               base_dir: str | os.PathLike | None = None, sets: Sets = None) -> str:
    """The plan as text, one line per job: kind, input hash, id, what it makes; with ``out``,
    whether that dataset folder already has the job done with the same inputs."""
    scene_arg, scene_file = _pipeline_scene(scene, base_dir, sets=sets)
    return pipeline.plan_table(scene_arg, overrides(spp, seed, resolution_scale, preview), out, scene_file=scene_file)


# --------------------------------------------------------------------------------------------
# Rendering


@dataclass(frozen=True)
class Exports:
    """What an export of several formats wrote."""

    # format → its folder, DIR/exports/<format>/
    written: dict[str, Path] = field(default_factory=dict)
    # format → why nothing was written (a format that "all" named but the dataset has nothing for)
    skipped: dict[str, str] = field(default_factory=dict)


def render(scene: SceneSource = None, out: str | os.PathLike | None = None, *, variant: str = "auto",
           spp: int | None = None, seed: int | None = None, resolution_scale: float | None = None,
           preview: bool = False, force: bool = False, executor: str = "local", scheduler: str | None = None,
           export: str | Sequence[str] = (), report: bool = True, base_dir: str | os.PathLike | None = None,
           sets: Sets = None) -> Dataset:
    """Render ``scene`` into a dataset folder, as ``plasterbench render`` does; return it opened.

    ``out``: default ``renders/<scene name>/`` (``renders/<scene name>-preview/`` with
    ``preview``). ``variant``: auto | cuda_ad_rgb | llvm_ad_rgb | scalar_rgb. ``spp``, ``seed``,
    ``resolution_scale`` override the scene's render settings and are checked like them;
    ``preview`` is spp 16 and scale 0.25 unless given. ``force`` re-renders everything and may
    overwrite another scene's dataset. ``executor``: local, or dask with ``scheduler`` the
    cluster's address. ``export``: formats to write afterwards (as :func:`export_formats`);
    ``report``: write ``DIR/report/index.html``. ``sets``: overrides of the scene's values
    (as :func:`load_scene`; ``scene.resolved.yaml`` records them). A re-run into the same
    folder resumes. Ctrl-C raises :class:`~generator.pipeline.run.Interrupted` after keeping
    every finished job.
    """
    scene_arg, scene_file = _pipeline_scene(scene, base_dir, sets=sets)
    formats = [export] if isinstance(export, str) else list(export)
    if formats:
        from generator.export import expand_formats  # lazy: see _LAZY_NAMES

        expand_formats(formats)  # an unknown format is refused before the render, not after it
    root = render_dataset(scene_arg, out, variant=variant, overrides=overrides(spp, seed, resolution_scale, preview),
                          force=force, suffix=PREVIEW_SUFFIX if preview else "", executor=executor,
                          scheduler=scheduler, scene_file=scene_file)
    if formats:
        export_formats(root, formats)
    if report:
        write_report(root)
    return load(root)


@dataclass(frozen=True)
class Grid:
    """A rendered variant grid (``OUT/``): its index files and every variant's dataset."""

    root: Path
    # OUT/variants.json (format plasterbench-variants) and OUT/index.html (None with report=False).
    index: Path
    page: Path | None
    # variant name → its dataset (OUT/<dataset>/), in grid order.
    datasets: dict[str, Dataset]
    # jobs run and jobs taken from the grid's job store (OUT/.jobs/) in this call, by kind
    computed: dict[str, int]
    shared: dict[str, int]


def _grid(scene: SceneSource, variants: VariantsSource, base_dir, sets: Sets
          ) -> tuple[grids.SceneBase, str | None, grids.GridSpec, tuple[Setting, ...]]:
    """The scene's data, its error name, the grid and the command line's settings."""
    base, label = _scene_base(scene, base_dir)
    if isinstance(variants, grids.GridSpec):
        spec = variants
    elif isinstance(variants, Mapping):
        spec = grids.grid_spec(plain_data(variants), DICT_NAME)
    elif variants is None or variants == "":
        spec = grids.scene_section(base.data, label or base.file or DICT_NAME)
    else:
        spec = grids.read_grid(variants)
    return base, label, spec, _settings(sets, base, label)


def plan_variants(scene: SceneSource = None, variants: VariantsSource = None, *, sets: Sets = None,
                  spp: int | None = None, seed: int | None = None, resolution_scale: float | None = None,
                  preview: bool = False, base_dir: str | os.PathLike | None = None) -> list[grids.VariantPlan]:
    """The plan of every variant of a grid (docs/dataset.md, "Variant grids"), each with the
    jobs an earlier variant has with the same inputs (computed once by :func:`render_variants`).

    ``variants``: a variants file, its plain data, or None for the scene file's own
    ``variants:`` section. ``sets`` apply to every variant, before the variant's own."""
    base, label, spec, settings = _grid(scene, variants, base_dir, sets)
    try:
        return grids.plan_grid(base, spec, overrides(spp, seed, resolution_scale, preview), settings)
    except UserError as exc:
        raise _relabel(exc, base, label) from None


def variants_table(scene: SceneSource = None, variants: VariantsSource = None, out: str | os.PathLike | None = None,
                   *, sets: Sets = None, spp: int | None = None, seed: int | None = None,
                   resolution_scale: float | None = None, base_dir: str | os.PathLike | None = None) -> str:
    """What ``plasterbench plan --variants`` prints: per variant its jobs, the jobs it shares
    with earlier variants and the jobs it adds; the totals with and without sharing; with
    ``out``, how many each variant's dataset there has done already."""
    base, label, spec, settings = _grid(scene, variants, base_dir, sets)
    try:
        plans = grids.plan_grid(base, spec, overrides(spp, seed, resolution_scale), settings)
    except UserError as exc:
        raise _relabel(exc, base, label) from None
    return grids.grid_table(plans, spec, out)


def render_variants(scene: SceneSource = None, variants: VariantsSource = None, out: str | os.PathLike | None = None,
                    *, sets: Sets = None, variant: str = "auto", spp: int | None = None, seed: int | None = None,
                    resolution_scale: float | None = None, preview: bool = False, force: bool = False,
                    executor: str = "local", scheduler: str | None = None, export: str | Sequence[str] = (),
                    report: bool = True, base_dir: str | os.PathLike | None = None) -> Grid:
    """Render every variant of a grid into ``out/<variant>/`` (a normal dataset each), doing the
    jobs whose inputs are identical across variants once; write ``out/variants.json`` and, with
    ``report``, each dataset's report and the grid's page ``out/index.html``.

    ``out``: default ``renders/<scene name>-variants/``. The other options are :func:`render`'s
    and apply to every variant (``sets`` before each variant's own overrides). A re-run resumes;
    Ctrl-C raises :class:`~generator.pipeline.run.Interrupted` keeping every finished job.
    """
    base, label, spec, settings = _grid(scene, variants, base_dir, sets)
    formats = [export] if isinstance(export, str) else list(export)
    if formats:
        from generator.export import expand_formats  # lazy: see _LAZY_NAMES

        expand_formats(formats)
    try:
        result = grids.render_grid(base, spec, out, variant=variant,
                                   overrides=overrides(spp, seed, resolution_scale, preview), sets=settings,
                                   force=force, suffix=PREVIEW_SUFFIX if preview else "", executor=executor,
                                   scheduler=scheduler)
    except UserError as exc:
        raise _relabel(exc, base, label) from None
    for _, folder in result.datasets:
        if formats:
            export_formats(folder, formats)
        if report:
            write_report(folder)
    if report:
        from generator.report.variants import write_grid_index  # lazy: see _LAZY_NAMES
    page = write_grid_index(result.root) if report else None
    return Grid(result.root, result.root / grids.VARIANTS_FILE, page,
                {v.spec.name: load(folder) for v, folder in result.datasets},
                dict(result.computed), dict(result.shared))


def mitsuba_scene(scene: SceneSource, camera_id: str, *, shot: str | None = None, variant: str = "auto",
                  spp: int | None = None, seed: int | None = None, resolution_scale: float | None = None,
                  base_dir: str | os.PathLike | None = None) -> tuple[Any, Any]:
    """(mitsuba.Scene, mitsuba.Sensor) with which the pipeline renders ``shot`` (default: the
    camera's first shot) of camera ``camera_id``: the lights, projector frame and objects of that
    shot, and the camera as a Mitsuba sensor with the plan's spp and sampler.

    ``mi.render(mi_scene, sensor=sensor, spp=spp, seed=seed)`` with the shot's seed (the
    manifest's ``shots[i].seed``) gives the dataset's linear radiance (``images/<shot>.exr``).
    Exceptions: a camera with lens distortion gets the oversampled pinhole sensor the pipeline
    renders before resampling into the distorted pixels; a shot packed with others
    (``render.pack_channels``) shows its own frame alone, so it matches only up to noise; an
    object with ``subsurface_model: diffusion`` renders Lambertian here, and the pipeline then
    applies its kernel (generator.pipeline.mitsuba_scenes.diffuse_subsurface).
    Rectified cameras have no sensor: their images are resampled from the original camera's.
    """
    the_plan = plan(scene, spp=spp, seed=seed, resolution_scale=resolution_scale, base_dir=base_dir)
    the_shot = _shot_of(the_plan, camera_id, shot)
    mi, dr, _ = backend.mitsuba(variant)
    mi_scene = MitsubaScenes(the_plan, mi, dr).get((the_shot,))
    settings = the_plan.scene.render
    sensor = load_sensor(mi, dr, rendered_camera(the_plan, camera_id), settings.spp, settings.sampler)
    return mi_scene, sensor


def _shot_of(the_plan: Plan, camera_id: str, shot_id: str | None):
    """The plan's shot ``shot_id`` of camera ``camera_id`` (default its first); UserError if none."""
    if camera_id not in the_plan.cameras:
        raise UserError(f"no camera {camera_id!r}{did_you_mean(camera_id, the_plan.cameras)}", path="camera")
    shots = [s for s in the_plan.shots if s.camera == camera_id]
    if not shots:
        raise UserError(f"camera {camera_id!r} has no shots of its own (a rectified camera's images are "
                        "resampled from its original's)", path="camera")
    if shot_id is None:
        return shots[0]
    for s in shots:
        if s.id == shot_id:
            return s
    raise UserError(f"camera {camera_id!r} has no shot {shot_id!r}{did_you_mean(shot_id, [s.id for s in shots])}",
                    path="shot")


# --------------------------------------------------------------------------------------------
# Datasets


def open_dataset(path: str | os.PathLike) -> Dataset:
    """The rendered dataset in folder ``path`` (numpy only, no renderer); UserError if it is none."""
    return load(path)


def _dataset(dataset: DatasetSource) -> Dataset:
    return dataset if isinstance(dataset, Dataset) else load(dataset)


_RECONSTRUCTIONS = ("depth", "disparity", "normals", "cloud", "mesh")


def evaluate(dataset: DatasetSource, camera: str | None = None, *, depth: str | os.PathLike | None = None,
             disparity: str | os.PathLike | None = None, normals: str | os.PathLike | None = None,
             cloud: str | os.PathLike | None = None, mesh: str | os.PathLike | None = None,
             reconstruction: Reconstruction | None = None, settings: Settings | None = None,
             out: str | os.PathLike | None = None, name: str | None = None, pictures: bool = True,
             write: bool = True, **reading: Any) -> Evaluation:
    """Score one reconstruction against the dataset's exact ground truth (docs/metrics.md).

    Give exactly one of ``depth``, ``disparity``, ``normals`` (maps in the pixels of ``camera``)
    or ``cloud``, ``mesh`` (world frame, metres) — or a whole ``reconstruction``. ``reading``:
    the other fields of :class:`~generator.evaluate.settings.Reconstruction` (scale, channel,
    invalid, right, baseline, doffs, frame, convention). ``settings``: every parameter of the
    figures (default: the documented defaults). With ``write`` the evaluation is written to ``out`` (default
    ``DIR/evaluations/<name or input stem>/``) and ``report["files"]`` lists its files' paths.
    """
    from generator.evaluate.core import evaluate as score  # lazy: see _LAZY_NAMES
    from generator.evaluate.results import default_output, write_evaluation
    from generator.evaluate.settings import Reconstruction, Settings

    given = {k: v for k, v in zip(_RECONSTRUCTIONS, (depth, disparity, normals, cloud, mesh)) if v is not None}
    if reconstruction is None:
        if len(given) != 1:
            raise UserError("give exactly one reconstruction: depth, disparity, normals, cloud or mesh"
                            + (f" (got {', '.join(given)})" if given else ""))
        ((kind, path),) = given.items()
        reconstruction = Reconstruction(kind=kind, path=path, **reading)
    elif given or reading:
        raise UserError("give a reconstruction or its file and reading options, not both")
    root = _dataset(dataset).root
    result = score(root, reconstruction, camera=camera, settings=settings or Settings())
    if write:
        folder = Path(out) if out is not None else default_output(root, reconstruction, name)
        try:
            written = write_evaluation(result, folder, pictures=pictures)
        except OSError as exc:
            raise UserError(f"cannot write the evaluation: {exc.strerror or exc}", file=str(folder)) from None
        result.report["files"] = [str(folder / f) for f in written]
    return result


@dataclass(frozen=True)
class BatchScores:
    """What a batch evaluation wrote: the table and its files under ``DIR/scores/``."""

    table: batch.BatchTable
    out: Path
    csv: Path
    json: Path
    plots: list[Path]
    page: Path

    @property
    def errors(self) -> list[str]:
        """The results that could not be scored, one line each (file, row, message)."""
        return self.table.errors


def _plot_specs(plots: Sequence[str]) -> list[tuple[str, str]]:
    out = []
    for spec in plots:
        metric, sep, column = str(spec).rpartition(":")
        if not sep or not metric or not column:
            raise UserError(f"expected METRIC:COLUMN (e.g. bad1:pattern), got {spec!r}", path="--plot")
        out.append((metric, column))
    return out


def evaluate_batch(source: DatasetSource, *, results: str | os.PathLike | None = None,
                   listing: str | os.PathLike | None = None, settings: Settings | None = None,
                   out: str | os.PathLike | None = None, mask: str = "all", metrics: Sequence[str] = (),
                   plots: Sequence[str] = (), plot_format: str = "png", pictures: bool = False,
                   report: bool = True, progress=None, **reading: Any) -> BatchScores:
    """Score many reconstructions at once (docs/metrics.md, "Batch scoring"); one table row each.

    ``source``: a dataset, or a variant grid's folder (``OUT/variants.json``). What is scored:
    ``listing``, a CSV (generator.evaluate.batch.CSV_COLUMNS); else ``results``, a folder named
    by the naming rule (``disparity/<pair>.pfm``, ``depth/<camera>.npy`` ...; for a grid
    ``results/<variant>/``); else each dataset's own ``results/`` folder. ``reading``: reading
    options for every entry (scale, invalid, channel, frame, convention). ``mask``: the mask of
    the headline figures; ``metrics``: more columns (dotted paths into the figures);
    ``plots``: ``METRIC:COLUMN`` specs, drawn as ``<metric>_vs_<column>.png`` (or svg).
    Writes ``out`` (default ``DIR/scores/``): scores.csv, scores.json, the plots, index.html,
    and each result's evaluation.json under results/; with ``report`` the dataset's report page
    shows the scores. Bad entries raise UserError (one line each) before anything is scored.
    """
    from generator.evaluate import batch  # lazy: see _LAZY_NAMES
    from generator.evaluate.settings import Settings
    from generator.report.scores import PLOT_FORMATS, plot_metric, write_scores_page
    from generator.report.variants import write_grid_index

    root = _dataset(source).root if isinstance(source, Dataset) else Path(source)
    if plot_format not in PLOT_FORMATS:
        raise UserError(f"expected one of {', '.join(PLOT_FORMATS)}, got {plot_format!r}", path="--plot-format")
    specs = _plot_specs(plots)
    cache: dict = {}
    grid = batch.read_grid(root) if batch.is_grid(root) else None
    if listing is not None:
        entries, errors = batch.csv_entries(listing, None if grid else root, grid, reading, cache)
    elif grid is not None:
        entries, errors = batch.grid_entries(grid, results, reading, cache)
    else:
        entries, errors = batch.folder_entries(root, results if results is not None else root / batch.VARIANT_RESULTS,
                                               reading, cache=cache)
    batch.check_all(errors)
    folder = Path(out) if out is not None else root / batch.SCORES_DIR
    table = batch.score(entries, settings or Settings(), folder, mask=mask, metrics=tuple(metrics),
                        pictures=pictures, cache=cache, progress=progress)
    series = [c for c in table.columns if c not in batch.METRICS and c not in batch.GEOMETRY
              and c not in batch.IDENTITY and c not in metrics]  # the overrides and labels
    drawn = []
    if specs and not table.rows and table.errors:  # nothing to draw: say why, not "no such column"
        raise UserError(f"every one of the {len(table.errors)} results failed, nothing to plot; the first: "
                        f"{table.errors[0]}", path="--plot")
    for metric, column in specs:
        for name, what in ((metric, "metric"), (column, "column")):
            if name not in table.columns:
                raise UserError(f"no {what} {name!r} in the table{did_you_mean(name, table.columns)}; columns: "
                                f"{', '.join(table.columns)}", path="--plot")
        file = folder / f"{batch.safe_name(metric)}_vs_{batch.safe_name(column)}.{plot_format}"
        table.plots.append(plot_metric(table.rows, metric, column, file, unit=table.units.get(metric),
                                       series_from=series))
        drawn.append(file)
    batch.remove_stale_plots(folder, drawn)
    csv_path, json_path = batch.write_table(table, folder)
    page = write_scores_page(folder, grid.scene or root.name if grid else load(root).manifest.scene.name)
    if report and grid is None and out is None:
        write_report(root)
    if report and grid is not None and out is None and (root / "index.html").exists():
        write_grid_index(root)  # the grid's page links scores/index.html
    return BatchScores(table, folder, csv_path, json_path, drawn, page)


def _export_options(options: ExportOptions | None, option_fields: dict) -> ExportOptions:
    from generator.export import ExportOptions  # lazy: see _LAZY_NAMES

    known = {f.name for f in fields(ExportOptions)}
    for key in option_fields:
        if key not in known:
            raise TypeError(f"unknown export option {key!r}; options: {', '.join(sorted(known))}")
    return replace(options or ExportOptions(), **option_fields)


def export(dataset: DatasetSource, fmt: str, *, out: str | os.PathLike | None = None,
           options: ExportOptions | None = None, **option_fields: Any) -> Path:
    """Write the dataset in format ``fmt`` (colmap, mvsnet, middlebury, diligent, ply, opencv)
    into ``out`` (default ``DIR/exports/<fmt>/``, replacing an earlier export); return the folder.
    ``option_fields``: fields of :class:`~generator.export.ExportOptions` (shot_filter,
    blocks, points, spacing, jpeg_quality, depth_num)."""
    from generator.export import export as export_one  # lazy: see _LAZY_NAMES

    return export_one(_dataset(dataset), fmt, _export_options(options, option_fields), out=out)


def export_formats(dataset: DatasetSource, formats: Sequence[str], *, options: ExportOptions | None = None,
                   **option_fields: Any) -> Exports:
    """Write several formats (names, comma lists or ``all``) as ``plasterbench export`` does; a
    format that only ``all`` named and the dataset has nothing for is skipped, with the reason."""
    from generator.export import export_dataset  # lazy: see _LAZY_NAMES

    skipped: dict[str, str] = {}
    root = _dataset(dataset).root
    written = export_dataset(root, list(formats), _export_options(options, option_fields), skipped=skipped)
    return Exports(written=written, skipped=skipped)


def write_report(dataset: DatasetSource, *, force: bool = False) -> Path:
    """Write ``DIR/report/index.html`` (images whose sources are unchanged are kept; ``force``
    rebuilds them); return the page's path."""
    from generator.report.page import write_report as write_page  # lazy: see _LAZY_NAMES

    return write_page(_dataset(dataset).root, force=force)


__all__ = [
    # functions
    "load_scene", "validate", "summary", "overrides", "plan", "render", "plan_variants", "variants_table",
    "render_variants", "mitsuba_scene", "open_dataset",
    "evaluate", "evaluate_batch", "export", "export_formats", "write_report",
    # the typed objects they take and return
    "Scene", "Plan", "Overrides", "Dataset", "Reconstruction", "Settings", "Evaluation", "BatchScores",
    "ExportOptions", "Exports",
    "Grid", "UserError", "Interrupted", "SceneSource", "DatasetSource", "Sets", "VariantsSource",
]

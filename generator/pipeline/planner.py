"""``make_plan``: a scene → its Plan (plan.py) with every job and the hash of its inputs (jobs.py)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from generator.pipeline.jobs import plan_jobs
from generator.pipeline.overrides import Overrides, apply_overrides
from generator.pipeline.plan import Plan, SceneInput, load, scene_plan


def make_plan(scene: SceneInput = None, overrides: Overrides = Overrides(), scene_file: str | Path | None = None
              ) -> Plan:
    """Load, expand and plan a scene: cameras, shots, render units, jobs and their input hashes.

    ``scene``: a scene file, a loaded Scene (``scene_file`` then only names it in errors and
    resolves relative pattern and mesh files) or None (scenes/benchmark.yaml).

    A shot unit's hash covers its camera, the objects in view with their materials, the lights
    that are on, the projector and its pattern frames, the render settings and its seed; a truth
    job's covers its camera, the objects in view, the point lights and projectors (shadows) —
    so changing one light re-renders only the shots where it is on (and the truth shadows).
    """
    scene, scene_file = load(scene, scene_file)
    plan = scene_plan(apply_overrides(scene, overrides), scene_file)
    jobs = plan_jobs(plan)
    return replace(plan, jobs=jobs, job_inputs={job.id: job.inputs for job in jobs})

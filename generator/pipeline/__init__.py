"""The pipeline: plan a scene, run its jobs, write the dataset (see run.render_dataset)."""

from generator.pipeline.describe import plan_table, summary, validate
from generator.pipeline.overrides import Overrides
from generator.pipeline.plan import DEFAULT_SCENE, Plan
from generator.pipeline.planner import make_plan
from generator.pipeline.run import Interrupted, default_output, render_dataset

__all__ = ["DEFAULT_SCENE", "Interrupted", "Overrides", "Plan", "default_output", "make_plan", "plan_table",
           "render_dataset", "summary", "validate"]

"""plasterbench: a synthetic benchmark generator for shape-from-X with Mitsuba 3.

The public Python API is :mod:`generator.api`::

    from generator import api

    ds = api.render("scenes/sphere_on_plane.yaml", "renders/sphere", resolution_scale=0.5, spp=4)
    depth = ds.truth("cam0", "depth")

``import generator`` itself stays light and loads no renderer: ``generator.api`` is imported on
first use (PEP 562). The API's functions are not re-exported here one by one: ``render``,
``evaluate`` and ``export`` are also the names of stage packages (generator.render ...), and
importing one of those rebinds the package attribute. docs/architecture.md shows where
everything else lives.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

__all__ = ["__version__", "api"]


def __getattr__(name: str):
    if name != "api":
        raise AttributeError(f"module 'generator' has no attribute {name!r}")
    # importlib rather than an import statement: the import graph that the architecture
    # contracts check (pyproject.toml) would otherwise make every `from generator import
    # __version__` depend on the whole API, which it does only when `generator.api` is used.
    return importlib.import_module("generator.api")

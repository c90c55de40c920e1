"""Read a rendered dataset (numpy only, no renderer): ``load(DIR)`` → :class:`Dataset`, whose
``manifest`` is the typed :class:`~generator.dataset.manifest.Manifest`."""

from generator.dataset.manifest import Manifest
from generator.dataset.reader import Dataset, load

__all__ = ["Dataset", "Manifest", "load"]

"""Read a rendered dataset (numpy only, no renderer): ``load(DIR)`` → :class:`Dataset`."""

from generator.dataset.reader import Dataset, load

__all__ = ["Dataset", "load"]

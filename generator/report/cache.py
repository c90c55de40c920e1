"""The report's cache of derived images: ``report/cache.json`` and the thread pool that (re)builds them.

Every derived image is keyed by the sha256 (from ``manifest.files``) of its sources and by the
report's version, and is rebuilt only when that key changes.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from generator import io

REPORT_VERSION = 1  # bump when an image's look changes: every cached image is rebuilt


CACHE_FILE = "cache.json"


class ImageCache:
    """``report/cache.json``: output path → {"key": sha256 of its inputs, "meta": {...}}."""

    def __init__(self, root: Path, force: bool):
        self.path = root / CACHE_FILE
        self.old: dict[str, dict] = {}
        if not force and self.path.exists():
            try:
                data = io.read_json(self.path)
                if data.get("version") == REPORT_VERSION:
                    self.old = data.get("entries", {})
            except (OSError, ValueError):
                self.old = {}
        self.new: dict[str, dict] = {}

    def fresh(self, root: Path, rel: str, key: str) -> dict | None:
        """The cached meta of ``rel`` if it was made from ``key`` and is still on disk."""
        entry = self.old.get(rel)
        if entry and entry.get("key") == key and (root / rel).exists():
            self.new[rel] = entry
            return entry.get("meta", {})
        return None

    def put(self, rel: str, key: str, meta: dict) -> None:
        self.new[rel] = {"key": key, "meta": meta}

    def save(self, root: Path) -> None:
        for rel in set(self.old) - set(self.new):  # images of shots or cameras the dataset no longer has
            path = root / rel
            if path.is_file():
                path.unlink()
        io.write_json(self.path, {"version": REPORT_VERSION, "entries": dict(sorted(self.new.items()))})


def cache_key(*parts) -> str:
    return hashlib.sha256(json.dumps([REPORT_VERSION, *parts], sort_keys=True).encode()).hexdigest()


class ImageWork:
    """Derived images to (re)build: each a function returning its meta, run on a thread pool."""

    def __init__(self, dataset_root: Path, report_root: Path, cache: ImageCache):
        self.ds_root = dataset_root
        self.root = report_root
        self.cache = cache
        self.pending: list[tuple[str, str, Callable[[], dict]]] = []
        self.meta: dict[str, dict] = {}
        self.cached = 0

    def source_sha(self, rel: str, files: dict[str, str]) -> str | None:
        """sha256 of a dataset file as the manifest records it; None if the file is missing."""
        path = self.ds_root / rel
        if not path.exists():
            return None
        return files.get(rel) or io.sha256_file(path)

    def add(self, rel: str, key: str, fn: Callable[[], dict]) -> None:
        meta = self.cache.fresh(self.root, rel, key)
        if meta is not None:
            self.meta[rel] = meta
            self.cached += 1
        else:
            self.pending.append((rel, key, fn))

    def run(self) -> int:
        if not self.pending:
            return 0
        workers = max(1, min(8, os.cpu_count() or 1))
        with ThreadPoolExecutor(max_workers=workers) as pool:
            results = list(pool.map(lambda item: item[2](), self.pending))
        for (rel, key, _), meta in zip(self.pending, results):
            self.cache.put(rel, key, meta)
            self.meta[rel] = meta
        return len(self.pending)


__all__ = ["REPORT_VERSION", "CACHE_FILE", "ImageCache", "ImageWork", "cache_key"]

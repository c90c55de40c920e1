"""Shared fixtures: tiny scenes written to temporary files, and the renderer (one variant per run)."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parent.parent
SCENES = ROOT / "scenes"


def pytest_addoption(parser):
    parser.addoption("--run-slow", action="store_true", help="also run tests marked slow")


def pytest_collection_modifyitems(config, items):
    if config.getoption("--run-slow"):
        return
    skip = pytest.mark.skip(reason="slow: run with --run-slow (a faster test covers the same behaviour)")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


@pytest.fixture
def sphere_scene() -> dict:
    """The sphere-on-plane scene of the foundation issue as plain data (a fresh copy)."""
    return copy.deepcopy(yaml.safe_load((SCENES / "sphere_on_plane.yaml").read_text()))


@pytest.fixture
def write_scene(tmp_path):
    """write_scene(data, name='scene.yaml') → path of a YAML file holding ``data``."""

    def write(data, name: str = "scene.yaml") -> Path:
        path = tmp_path / name
        path.write_text(data if isinstance(data, str) else yaml.safe_dump(data, sort_keys=False))
        return path

    return write


@pytest.fixture(scope="session")
def mitsuba():
    """(mi, dr, variant) with the variant `auto` picks on this machine."""
    from generator.render import backend

    return backend.mitsuba("auto")

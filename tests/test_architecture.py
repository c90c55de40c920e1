"""The architecture holds: the import contracts of pyproject.toml, and no renderer where none belongs.

docs/architecture.md explains the layers; `lint-imports` (import-linter) checks them statically,
imports inside functions included. What the static check cannot see, whether a module pulls
Mitsuba into a process when it is imported, is checked here in fresh interpreters.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

try:
    import tomllib
except ImportError:  # Python 3.10: import-linter brings tomli
    import tomli as tomllib

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "generator"


def _contracts() -> dict[str, dict]:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    return {c["id"]: c for c in config["contracts"]}


def _lint_imports() -> str:
    found = shutil.which("lint-imports", path=str(Path(sys.executable).parent)) or shutil.which("lint-imports")
    if found is None:
        pytest.fail("lint-imports not found: install the test extras (pip install -e '.[test]', or make test)")
    return found


def test_import_contracts_hold():
    """Layers, Mitsuba only in render/truth, no renderer under the dataset tools, no cycles."""
    run = subprocess.run([_lint_imports(), "--no-cache", "--no-logo"], cwd=ROOT, capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 0, f"lint-imports failed:\n{run.stdout}\n{run.stderr}"
    assert "0 broken" in run.stdout, run.stdout
    assert len(_contracts()) == run.stdout.count(" KEPT")  # every contract of pyproject.toml was checked


def test_every_stage_package_is_in_a_layer():
    """A new package of generator/ joins the layers contract (modules at the top are base
    modules — errors, io, raster ... — free for everyone to import)."""
    layers = _contracts()["layers"]["layers"]
    in_layers = {name.strip() for layer in layers for name in layer.split("|")}
    packages = {f"generator.{p.name}" for p in PACKAGE.iterdir() if (p / "__init__.py").exists()}
    assert packages == in_layers - {"generator.api"}  # the API is the one module among them
    assert (PACKAGE / "api.py").is_file()


@pytest.mark.parametrize("module", ["generator", "generator.evaluate", "generator.dataset", "generator.export",
                                    "generator.report", "generator.api"])
def test_importing_loads_no_renderer(module):
    """These import no mitsuba or drjit (the API loads them when it renders, not before)."""
    code = ("import sys, importlib; importlib.import_module(sys.argv[1]); "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('mitsuba', 'drjit')))")
    run = subprocess.run([sys.executable, "-c", code, module], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "[]", f"import {module} loaded {run.stdout.strip()}"


def test_the_root_package_is_light_and_lends_the_api():
    code = ("import sys, generator; before = set(sys.modules); "
            "assert 'generator.api' not in before and 'numpy' not in before, sorted(before); "
            "assert generator.api.render and 'generator.api' in sys.modules")
    run = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr

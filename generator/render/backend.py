"""The one import point of Mitsuba: libLLVM discovery and variant choice.

drjit's LLVM backend loads whatever ``libLLVM`` it finds; Debian 12's default libLLVM-15
(and 16, measured) aborts the process while compiling a kernel ("LLVM ERROR: Cannot select
... fminimum"), which no ``try`` can catch. So before Mitsuba is imported we point
``DRJIT_LIBLLVM_PATH`` at the newest libLLVM on the system unless the user already set it,
and we use the llvm variants only with a version known to work (≥ 19) or one that passed a
probe in a child process (17, 18), whose result is cached in ``~/.cache/plasterbench``.
"""

from __future__ import annotations

import glob
import json
import logging
import os
import re
import subprocess
import sys
from pathlib import Path

from generator.errors import UserError

log = logging.getLogger(__name__)

VARIANTS = ("auto", "cuda_ad_rgb", "llvm_ad_rgb", "scalar_rgb")
_KNOWN_BAD_BELOW = 17  # 15 and 16 measured to abort in drjit 1.5
_KNOWN_GOOD_FROM = 19  # 19 measured to work

_LIB_DIRS = ("/usr/lib/x86_64-linux-gnu", "/usr/lib/aarch64-linux-gnu", "/usr/lib64", "/usr/lib",
             "/usr/local/lib", "/opt/homebrew/opt/llvm/lib", "/usr/local/opt/llvm/lib")

_state: dict[str, object] = {}


def _llvm_version(path: str) -> int | None:
    m = re.search(r"libLLVM[-.]?(\d+)", os.path.basename(path))
    if m:
        return int(m.group(1))
    m = re.search(r"libLLVM\.so\.(\d+)", os.path.basename(path))
    return int(m.group(1)) if m else None


def find_libllvm() -> list[tuple[int, str]]:
    """Candidate libLLVM shared libraries on this system, newest first: [(major, path)]."""
    found: dict[int, str] = {}
    for d in _LIB_DIRS:
        for p in sorted(glob.glob(os.path.join(d, "libLLVM*.so*")) + glob.glob(os.path.join(d, "libLLVM*.dylib"))):
            version = _llvm_version(p)
            if version is not None and os.path.isfile(p):
                found.setdefault(version, p)
    return sorted(found.items(), reverse=True)


def _probe_cache() -> Path:
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "plasterbench" / "llvm-probe.json"


def _probe(path: str) -> bool:
    """Render a tiny scene in a child process with this libLLVM: an abort there is harmless."""
    cache = _probe_cache()
    try:
        table = json.loads(cache.read_text())
    except (OSError, ValueError):
        table = {}
    key = f"{path}:{os.path.getmtime(path):.0f}"
    if key in table:
        return bool(table[key])
    code = ("import mitsuba as mi; mi.set_variant('llvm_ad_rgb'); import drjit as dr;"
            "s = mi.load_dict(mi.cornell_box()); print(float(dr.mean(mi.render(s, spp=1), axis=None)))")
    env = dict(os.environ, DRJIT_LIBLLVM_PATH=path)
    try:
        ok = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, timeout=120).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        ok = False
    try:
        cache.parent.mkdir(parents=True, exist_ok=True)
        table[key] = ok
        tmp = cache.with_suffix(f".tmp{os.getpid()}")
        tmp.write_text(json.dumps(table))
        os.replace(tmp, cache)
    except OSError:
        pass
    return ok


def configure_llvm() -> str | None:
    """Set DRJIT_LIBLLVM_PATH (unless the user has) to a usable libLLVM; return it or None.

    Must run before ``import mitsuba``/``drjit``. A path the user set is trusted as given.
    """
    if "llvm" in _state:
        return _state["llvm"]  # type: ignore[return-value]
    user = os.environ.get("DRJIT_LIBLLVM_PATH")
    chosen = None
    if user:
        chosen = user
    else:
        for version, path in find_libllvm():
            if version < _KNOWN_BAD_BELOW:
                break
            if version >= _KNOWN_GOOD_FROM or _probe(path):
                chosen = path
                break
        if chosen:
            os.environ["DRJIT_LIBLLVM_PATH"] = chosen
        else:
            # Keep drjit away from an unusable default libLLVM: it would abort the process.
            os.environ["DRJIT_LIBLLVM_PATH"] = "/nonexistent/libLLVM-unusable.so"
    _state["llvm"] = chosen
    return chosen


def _import_mitsuba():
    configure_llvm()
    try:  # lazy: Mitsuba is imported here only, after configure_llvm() has set DRJIT_LIBLLVM_PATH
        import drjit as dr
        import mitsuba as mi
    except ImportError as exc:  # pragma: no cover - installation problem
        raise UserError(f"cannot import Mitsuba ({exc}); run `make test` or `pip install -e .` first") from None
    return mi, dr


def choose_variant(requested: str = "auto") -> str:
    """Resolve ``auto`` (cuda if a GPU works, else llvm, else scalar with a warning)."""
    if requested not in VARIANTS:
        raise UserError(f"unknown variant {requested!r}; expected one of {', '.join(VARIANTS)}", path="--variant")
    mi, dr = _import_mitsuba()
    available = set(mi.variants())
    cuda_ok = "cuda_ad_rgb" in available and dr.has_backend(dr.JitBackend.CUDA)
    llvm_ok = "llvm_ad_rgb" in available and _state.get("llvm") is not None and dr.has_backend(dr.JitBackend.LLVM)
    if requested == "auto":
        if cuda_ok:
            return "cuda_ad_rgb"
        if llvm_ok:
            return "llvm_ad_rgb"
        log.warning("no usable GPU or libLLVM (>= 17) found: rendering with scalar_rgb, which is several times "
                    "slower; install libLLVM (apt-get install libllvm19) or set DRJIT_LIBLLVM_PATH")
        return "scalar_rgb"
    if requested == "cuda_ad_rgb" and not cuda_ok:
        raise UserError("cuda_ad_rgb needs a working CUDA GPU and driver; none was found", path="--variant")
    if requested == "llvm_ad_rgb" and not llvm_ok:
        raise UserError("llvm_ad_rgb needs libLLVM >= 17 (apt-get install libllvm19, or set DRJIT_LIBLLVM_PATH);"
                        " none usable was found", path="--variant")
    return requested


def mitsuba(variant: str = "auto"):
    """Import Mitsuba with the chosen variant set; return (mi, dr, variant)."""
    chosen = choose_variant(variant)
    mi, dr = _import_mitsuba()
    if mi.variant() != chosen:
        mi.set_variant(chosen)
    return mi, dr, chosen


def versions() -> dict[str, str]:
    mi, dr = _import_mitsuba()
    return {"mitsuba": mi.__version__, "drjit": dr.__version__}

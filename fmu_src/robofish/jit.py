"""Compilation of the physics hot path: ahead of time, just in time, or none.

`kernel` marks a function of floats, tuples and float arrays that numba can compile;
`entry(signature)` marks a kernel that Python code calls (the FMUs' steps, the
monolithic reference's right-hand side) with its numba signature. Three modes, the
first available wins (`MODE` tells which):

- "aot": `python build.py` compiles every entry ahead of time into the extension
  module `robofish/_aot` (numba.pycc; `robofish.aot`), stamped with the hash of this
  package's sources. When it is there and its stamp matches, the entries are its
  functions and numba is not even imported: loading costs milliseconds, where numba's
  own start (import and first dispatch) costs about one second and 90 MB. The kernels
  that are not entries then run as plain Python (tests and helpers only).
- "jit": numba compiles each kernel on its first call (nopython mode, no fastmath:
  IEEE arithmetic as in Python) and caches the machine code on disk, keyed on the
  content of the sources, not on their path (an FMU host extracts the FMU into a new
  temporary folder every time). Cache folder: ROBOFISH_CACHE_DIR, else
  $XDG_CACHE_HOME/robofish or ~/.cache/robofish; uncached if it cannot be written.
- "python": without numba, or with ROBOFISH_JIT=0, every kernel runs as plain Python,
  with the same results to rounding. ROBOFISH_AOT=0 skips the compiled module.
"""
from __future__ import annotations

import functools
import hashlib
import importlib
import os
from pathlib import Path
from typing import Callable, TypeVar

import numpy as np

F = TypeVar("F", bound=Callable)
PACKAGE = Path(__file__).parent
ENTRIES: dict[str, tuple[Callable, str]] = {}   # name -> (Python function, numba signature)


def _switched_off(variable: str) -> bool:
    return os.environ.get(variable, "1").strip().lower() in ("0", "false", "no", "off")


@functools.lru_cache(maxsize=None)
def source_tag() -> int:
    """A 60-bit integer from the sha256 of every source file of this package, in name order:
    the stamp of a compiled module built from exactly these sources."""
    digest = hashlib.sha256()
    for path in sorted(PACKAGE.glob("*.py")):
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return int(digest.hexdigest()[:15], 16)


def _load_aot():
    """The compiled module `robofish._aot` if present, wanted and built from these sources."""
    if _switched_off("ROBOFISH_AOT") or _switched_off("ROBOFISH_JIT"):
        return None
    try:
        module = importlib.import_module(f"{__package__}._aot")
    except ImportError:             # not built, or built for another Python or platform
        return None
    return module if module.source_tag() == source_tag() else None


def _load_numba():
    """(numba, numba.core.caching), or None if numba is missing or switched off."""
    if _switched_off("ROBOFISH_JIT"):
        return None
    try:
        import numba
        from numba.core import caching
    except ImportError:
        return None
    return numba, caching


AOT = _load_aot()
_NUMBA = None if AOT is not None else _load_numba()
MODE = "aot" if AOT is not None else "jit" if _NUMBA is not None else "python"


def cache_dir() -> Path:
    """Folder of the just-in-time compiled code (see the module docstring)."""
    if os.environ.get("ROBOFISH_CACHE_DIR"):
        return Path(os.environ["ROBOFISH_CACHE_DIR"])
    root = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(root) / "robofish"


if _NUMBA is not None:
    numba, caching = _NUMBA

    class ContentLocator(caching._SourceFileBackedLocatorMixin, caching._CacheLocator):
        """Cache path <cache_dir>/<module>-<hash of the source, of this package and of the
        module's import name>: the same files in any folder. The package is in the key
        because a compiled kernel contains the kernels it calls, and numba does not notice
        when those change; the import name because a cached kernel's environment names the
        module it was compiled in, and an FMU's copy of the package is imported under a name
        of its own (robofish_<hash>): seen, controller.path_guidance cached by an FMU failed
        to load in the package ("No module named 'robofish_422d411118ab'")."""

        def __init__(self, py_func, py_file):
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno
            digest = hashlib.sha256(Path(py_file).read_bytes() + str(source_tag()).encode()
                                    + py_func.__module__.encode()).hexdigest()[:24]
            self._cache_path = str(cache_dir() / f"{Path(py_file).stem}-{digest}")

        def get_cache_path(self):
            return self._cache_path

    class ContentCacheImpl(caching.CompileResultCacheImpl):
        """numba's compile-result cache with the content locator only."""
        _locator_classes = [ContentLocator]

    class ContentCache(caching.FunctionCache):
        """numba's function cache, located by `ContentLocator`."""
        _impl_class = ContentCacheImpl


def kernel(fn: F) -> F:
    """`fn` compiled by numba (mode "jit"), else `fn` itself."""
    if _NUMBA is None:
        return fn
    compiled = numba.njit(fn)
    try:
        compiled._cache = ContentCache(fn)
    except (OSError, RuntimeError):       # no writable cache folder: compile at every load
        pass
    return compiled


def entry(signature: str) -> Callable[[F], F]:
    """Mark a kernel that Python calls, with its numba signature (e.g.
    "f8[::1](f8[::1], f8)"): the compiled module's function in mode "aot", else `kernel`.
    Arrays passed to it must be contiguous float64 (the signature's f8[::1]): the
    compiled module does not check, and reads a strided view wrongly. Callers outside
    the FMUs' hot path pass their arrays through `array`."""
    def mark(fn: F) -> F:
        ENTRIES[fn.__name__] = (fn, signature)
        return getattr(AOT, fn.__name__) if AOT is not None else kernel(fn)
    return mark


def array(values) -> np.ndarray:
    """`values` as a contiguous float64 array, as the entries take them (no copy if it is one)."""
    return np.ascontiguousarray(values, dtype=np.float64)

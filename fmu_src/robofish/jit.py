"""Optional compilation of the physics hot path with numba, cached on disk by content.

`kernel` marks a function of floats, tuples and float arrays that numba can compile.
With numba installed the function is compiled on its first call (nopython mode, no
fastmath: IEEE arithmetic as in Python) and the machine code is cached; without numba,
or with ROBOFISH_JIT=0 in the environment, the same function runs as plain Python,
with the same results to rounding. `ENABLED` tells which.

The cache is keyed on each source file's content, not on its path: an FMU host
extracts the FMU into a new temporary folder every time, so numba's own locators
(keyed on the folder, or writing beside the source) would compile again at every
load. Cache folder: ROBOFISH_CACHE_DIR, else $XDG_CACHE_HOME/robofish or
~/.cache/robofish; if it cannot be written the functions are compiled uncached.
Numba keeps the CPU and numba version in its index, so one folder serves several
machines and versions.
"""
from __future__ import annotations

import functools
import hashlib
import os
from pathlib import Path
from typing import Callable, TypeVar

import numpy as np

F = TypeVar("F", bound=Callable)


def cache_dir() -> Path:
    """Folder of the compiled-code cache (see the module docstring)."""
    if os.environ.get("ROBOFISH_CACHE_DIR"):
        return Path(os.environ["ROBOFISH_CACHE_DIR"])
    root = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(root) / "robofish"


def _load_numba():
    """The numba module, or None if it is missing or switched off by ROBOFISH_JIT=0."""
    if os.environ.get("ROBOFISH_JIT", "1").strip() in ("0", "false", "no", "off"):
        return None
    try:
        import numba
        from numba.core import caching
    except ImportError:
        return None
    return numba, caching


_NUMBA = _load_numba()
ENABLED = _NUMBA is not None

if ENABLED:
    numba, caching = _NUMBA

    class ContentLocator(caching._SourceFileBackedLocatorMixin, caching._CacheLocator):
        """Cache path <cache_dir>/<module>-<sha256 of the source and of this package>: the
        same files in any folder. The package is in the key because a compiled kernel
        contains the kernels it calls, and numba does not notice when those change."""

        def __init__(self, py_func, py_file):
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno
            digest = hashlib.sha256(Path(py_file).read_bytes() + _package_digest()).hexdigest()[:24]
            self._cache_path = str(cache_dir() / f"{Path(py_file).stem}-{digest}")

        def get_cache_path(self):
            return self._cache_path

    class ContentCacheImpl(caching.CompileResultCacheImpl):
        """numba's compile-result cache with the content locator only."""
        _locator_classes = [ContentLocator]

    class ContentCache(caching.FunctionCache):
        """numba's function cache, located by `ContentLocator`."""
        _impl_class = ContentCacheImpl


@functools.lru_cache(maxsize=None)
def _package_digest() -> bytes:
    """sha256 of every source file of this package, in name order."""
    digest = hashlib.sha256()
    for path in sorted(Path(__file__).parent.glob("*.py")):
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return digest.digest()


def kernel(fn: F) -> F:
    """`fn` compiled by numba with the content-keyed cache, or `fn` itself without numba."""
    if not ENABLED:
        return fn
    compiled = numba.njit(fn)
    try:
        compiled._cache = ContentCache(fn)
    except (OSError, RuntimeError):       # no writable cache folder: compile at every load
        pass
    return compiled


def vector(values) -> object:
    """A float vector as kernels take it fastest: a contiguous array when compiled, a
    tuple of floats in plain Python (indexing a numpy array from Python is slow)."""
    if ENABLED:
        return np.ascontiguousarray(values, dtype=float)
    return tuple(float(v) for v in values)

"""The physics hot path, compiled ahead of time or run as plain Python.

`kernel` marks a function of floats, tuples, float arrays and structured records that
numba can compile; `entry(signature)` marks a kernel that Python code calls (the FMUs'
steps, the monolithic reference's right-hand side) with its numba signature. Two modes
(`mode()` tells which):

- "compiled": `python build.py` compiles every entry ahead of time into the extension
  module `robofish/_aot` (numba.pycc, robofish.aot), stamped with the hash of this
  package's sources, and ships it in every FMU. When it is there and its stamp matches,
  the entries are its functions and numba is not even imported: an FMU loads in
  milliseconds, where numba's own start costs about one second and 90 MB. Kernels that
  are not entries run as plain Python (tests and helpers only).
- "python": without a current compiled module (another platform, sources changed since
  the build), or with ROBOFISH_KERNELS=python, every kernel runs as plain Python: the
  reference, with the same results to rounding, about ten times slower.

An entry takes the compiled module found at import, or, if there was none, the one
found at its first call: a process that imports the package and then builds the FMUs
(the first `orchestrator run`, the tests) runs compiled. The build's compiler runs with
ROBOFISH_KERNELS=numba: there every kernel is a numba dispatcher, which numba.pycc
compiles into the entries that call it.
"""
from __future__ import annotations

import functools
import hashlib
import importlib.machinery
import importlib.util
import os
import warnings
from pathlib import Path
from typing import Callable, TypeVar

import numpy as np

F = TypeVar("F", bound=Callable)
PACKAGE = Path(__file__).parent
ENTRIES: dict[str, tuple[Callable, str]] = {}   # name -> (Python function, numba signature)
RECORD_TYPES: dict[str, np.dtype] = {}          # name -> dtype of a record the signatures name (`record_type`)
REQUESTED = os.environ.get("ROBOFISH_KERNELS", "compiled").strip().lower()
if REQUESTED not in ("compiled", "python", "numba"):      # a warning, not an error: an FMU imports this too
    warnings.warn(f"ROBOFISH_KERNELS={REQUESTED!r} is neither compiled nor python: compiled is used", stacklevel=2)
    REQUESTED = "compiled"


@functools.lru_cache(maxsize=None)
def source_tag() -> int:
    """A 60-bit integer from the sha256 of every source file of this package, in name order:
    the stamp of a compiled module built from exactly these sources."""
    digest = hashlib.sha256()
    for path in sorted(PACKAGE.glob("*.py")):
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return int(digest.hexdigest()[:15], 16)


def _load():
    """The module `robofish._aot` if it is wanted, present in this folder and built from
    these sources, else None."""
    if REQUESTED != "compiled":
        return None
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:     # this interpreter's, from this folder only
        path = PACKAGE / f"_aot{suffix}"
        if path.exists():
            spec = importlib.util.spec_from_file_location(f"{__package__}._aot", path)
            try:
                module = importlib.util.module_from_spec(spec)
                spec.loader.exec_module(module)
            except ImportError:      # built for another Python or platform
                return None
            return module if module.source_tag() == source_tag() else None
    return None


# Looked up at import: a host may delete an FMU's unpacked folder after loading it, and a
# build imports each FMU's copy of the package from a folder it then removes.
_COMPILED = {"module": _load(), "looked again": False}


def compiled_module():
    """The compiled module (`_load`) found at import, else looked for once more (at the first
    call of an entry): a build may have made it since."""
    if _COMPILED["module"] is None and not _COMPILED["looked again"]:
        _COMPILED["module"], _COMPILED["looked again"] = _load(), True
    return _COMPILED["module"]


def mode() -> str:
    """"compiled" or "python": how the entries run (the module docstring)."""
    return "compiled" if compiled_module() is not None else "python"


def kernel(fn: F) -> F:
    """`fn` itself; a numba dispatcher while the build compiles the entries (not cached: an
    entry built from cached kernels came out differently optimised, one output differing in
    its last bit from a build without the cache, so builds would depend on the cache's state)."""
    if REQUESTED == "numba":
        import numba
        return numba.njit(fn)
    return fn


def entry(signature: str) -> Callable[[F], F]:
    """Mark a kernel that Python calls, with its numba signature (e.g.
    "f8[::1](f8[::1], f8)"): at its first call it becomes the compiled module's function,
    or stays plain Python (`mode`). Arrays passed to it must be contiguous and of the
    signature's type (float64, or the record's dtype): the compiled module does not check,
    and reads another array wrongly. Callers outside the FMUs' hot path pass their float
    arrays through `array`."""
    def mark(fn: F) -> F:
        name = fn.__name__
        ENTRIES[name] = (fn, signature)
        if REQUESTED == "numba":
            return kernel(fn)
        chosen: list[Callable] = []

        @functools.wraps(fn)
        def call(*args):
            if not chosen:
                chosen.append(getattr(compiled_module(), name, fn))
            return chosen[0](*args)
        return call
    return mark


def record_type(name: str, fields: list[tuple]) -> np.dtype:
    """The numpy structured dtype of `fields` ((name, type) or (name, type, shape) each),
    registered under `name` for the entries' signatures ("BodyConstants[::1]"): constants
    that numba reads by field name. A field of a shape holds up to that many numbers, its
    count in a field of its own."""
    dtype = np.dtype(fields, align=True)
    RECORD_TYPES[name] = dtype
    return dtype


def record(dtype: np.dtype, **values) -> np.recarray:
    """One record of `dtype` from `values` by field name (an array of one, as the entries
    take it; its fields read as attributes); a shorter sequence fills the front of its
    field, the rest stays 0. ValueError naming a field too small for its values."""
    out = np.zeros(1, dtype).view(np.recarray)
    for name, value in values.items():
        column = out[name]
        if column.ndim == 1:
            column[0] = value
            continue
        flat = np.ravel(value)
        if flat.size > column[0].size:
            raise ValueError(f"{name}: {flat.size} values, room for {column[0].size}")
        column[0].reshape(-1)[:flat.size] = flat
    return out


def record_view(dtype: np.dtype) -> tuple[np.ndarray, np.recarray]:
    """(a float64 array of zeros, the same memory viewed as one record of `dtype`, whose
    fields are all float64): fill the array, pass the record. Make it once, not per step:
    a recarray view costs about 7 us."""
    values = np.zeros(dtype.itemsize // 8)
    return values, values.view(dtype, np.recarray)


def array(values) -> np.ndarray:
    """`values` as a contiguous float64 array, as the entries take them (no copy if it is one)."""
    return np.ascontiguousarray(values, dtype=np.float64)

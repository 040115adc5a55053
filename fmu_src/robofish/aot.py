"""Ahead-of-time compilation of the entries (kernels.entry) into `robofish/_aot`.

`python build.py` runs `ensure_compiled`, which runs this module as a script in a child
process with ROBOFISH_KERNELS=numba: there every kernel is a numba dispatcher that
numba.pycc compiles into the entries. The module is stamped with `kernels.source_tag()`
(exported as `source_tag`, and written beside it in `_aot.tag`), so that a module built
from other sources is never used. It is built for this machine's Python and platform
(linux x86_64 here); elsewhere, build the FMUs there, or they run as plain Python.

Why numba.pycc, pending deprecation since numba 0.57: numba has no replacement yet (0.68:
"Replacement technology is being developed"), and its just-in-time compilation is no
substitute inside an FMU. A host unpacks each FMU into a new folder, and numba's on-disk
cache is keyed by the source's path, so every load would compile again (seconds per
FMU), or the cache would need numba's private locator classes; and numba's start alone
costs a second and 90 MB a process. The compiled module needs numba only here, at build
time; the warning is silenced for this one import. If pycc goes, the build says so and
the FMUs run as plain Python until the replacement is adopted.
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import warnings

from .kernels import ENTRIES, PACKAGE, RECORD_TYPES, source_tag

MODULE = "_aot"
TAG_FILE = PACKAGE / f"{MODULE}.tag"
_TAG = 0          # frozen into the compiled `source_tag` at compile time


def is_current() -> bool:
    """True if the compiled module exists and was built from the current sources."""
    built = list(PACKAGE.glob(f"{MODULE}.*.so")) + list(PACKAGE.glob(f"{MODULE}.*.pyd"))
    return bool(built) and TAG_FILE.exists() and TAG_FILE.read_text().strip() == str(source_tag())


def ensure_compiled() -> bool:
    """Compile the module unless it is current; True if it was compiled. RuntimeError with
    the compiler's last lines if compilation fails."""
    if is_current():
        return False
    # numba.pycc's probe of the compiler leaves two folders in the temporary directory a
    # compilation (its cleanup removes a file object, not the file): the child's is ours
    with tempfile.TemporaryDirectory(prefix="robofish_aot_") as scratch:
        env = {**os.environ, "ROBOFISH_KERNELS": "numba", "TMPDIR": scratch}
        done = subprocess.run([sys.executable, "-m", f"{__package__}.aot"], cwd=PACKAGE.parent, env=env,
                              capture_output=True, text=True)
    if done.returncode != 0:
        tail = " ".join((done.stderr or done.stdout).strip().splitlines()[-3:])
        raise RuntimeError(f"ahead-of-time compilation of the kernels failed: {tail}")
    return True


def stamp() -> int:
    """The source tag this module was compiled from."""
    return _TAG


def compile_entries() -> None:
    """Compile every entry and `source_tag` into PACKAGE/_aot (needs numba and a C compiler)."""
    global _TAG
    from numba.core.errors import NumbaPendingDeprecationWarning
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NumbaPendingDeprecationWarning)
        from numba.pycc import CC

    import numba

    from . import body, controller, kinematics, propulsor  # noqa: F401  (register the entries)
    _TAG = source_tag()
    cc = CC(MODULE)
    cc.output_dir = str(PACKAGE)
    names = {**vars(numba.types), **{name: numba.from_dtype(dtype) for name, dtype in RECORD_TYPES.items()}}
    for name, (fn, signature) in ENTRIES.items():
        cc.export(name, eval(signature, {}, names))(fn)      # a signature string, as numba reads it
    cc.export("source_tag", "i8()")(stamp)
    cc.compile()
    TAG_FILE.write_text(f"{_TAG}\n")


if __name__ == "__main__":
    compile_entries()

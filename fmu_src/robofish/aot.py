"""Ahead-of-time compilation of the kernels Python calls (jit.entry) into `robofish/_aot`.

`python build.py` runs `ensure_compiled`, which runs this module as a script in a child
process with ROBOFISH_AOT=0 and ROBOFISH_JIT=1: there every kernel is a numba dispatcher
that numba.pycc can compile into the entries. The module is stamped with
`jit.source_tag()` (exported as `source_tag`, and written beside it in `_aot.tag`), so
that a module built from other sources is never used. It is built for this machine's
Python and platform (linux x86_64 here); elsewhere the kernels fall back to numba's
just-in-time compilation or plain Python (jit.py).
"""
from __future__ import annotations

import os
import subprocess
import sys

from .jit import ENTRIES, PACKAGE, source_tag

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
    env = {**os.environ, "ROBOFISH_AOT": "0", "ROBOFISH_JIT": "1"}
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
    from numba.pycc import CC

    from . import body, controller, interface, kinematics, propulsor  # noqa: F401  (register the entries)
    _TAG = source_tag()
    cc = CC(MODULE)
    cc.output_dir = str(PACKAGE)
    for name, (fn, signature) in ENTRIES.items():
        cc.export(name, signature)(fn)
    cc.export("source_tag", "i8()")(stamp)
    cc.compile()
    TAG_FILE.write_text(f"{_TAG}\n")


if __name__ == "__main__":
    compile_entries()

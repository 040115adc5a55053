"""The FMI guard in front of pythonfmu's binary (fmu_src/guard/fmi2_guard.c): compiled
for one FMU's GUID and put into its archive at build time.

In the FMU, `binaries/linux64/<id>.so` is the guard and pythonfmu's library is renamed
`<id>_pythonfmu.so` beside it (its path in `resources/fmi_guard.txt`); the guard loads
it and forwards every call. Without a C
compiler (or on a platform without dlopen) the FMU keeps pythonfmu's binary alone, with
pythonfmu's statuses (every Python exception fmi2Fatal), and the build says so.
"""
from __future__ import annotations

import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

SOURCE = Path(__file__).resolve().parents[2] / "fmu_src" / "guard" / "fmi2_guard.c"
PLATFORM = "linux64"
MARKER = "resources/fmi_guard.txt"     # in a guarded FMU: the path of pythonfmu's library


def inner_name(identifier: str) -> str:
    """File name of pythonfmu's library inside a guarded FMU."""
    return f"{identifier}_pythonfmu.so"


def compiler() -> str | None:
    """The C compiler to build the guard with, None if there is none (or not Linux)."""
    if not sys.platform.startswith("linux"):
        return None
    configured = (sysconfig.get_config_var("CC") or "").split()
    for candidate in configured[:1] + ["cc", "gcc", "clang"]:
        if shutil.which(candidate):
            return candidate
    return None


def compile_guard(guid: str, identifier: str) -> bytes:
    """The guard's shared library for an FMU of `guid` and model identifier `identifier`;
    RuntimeError with the compiler's message if it cannot be built."""
    cc = compiler()
    if cc is None:
        raise RuntimeError("no C compiler found (cc, gcc or clang)")
    with tempfile.TemporaryDirectory(prefix="robofish_guard_") as tmp:
        library = Path(tmp) / f"{identifier}.so"
        command = [cc, "-shared", "-fPIC", "-O2", "-fvisibility=hidden", f'-DGUARD_GUID="{guid}"',
                   f'-DGUARD_INNER="{inner_name(identifier)}"', str(SOURCE), "-o", str(library),
                   "-ldl", "-lpthread", "-lm"]
        done = subprocess.run(command, capture_output=True, text=True)
        if done.returncode != 0:
            tail = " ".join(done.stderr.strip().splitlines()[-3:])
            raise RuntimeError(f"compiling {SOURCE.name} failed: {tail}")
        return library.read_bytes()


def guard_members(members: dict[str, bytes], guid: str, identifier: str) -> dict[str, bytes]:
    """The archive members of an FMU with the guard in front of pythonfmu's Linux binary;
    `members` unchanged (and a warning) if the guard cannot be compiled here."""
    binary = f"binaries/{PLATFORM}/{identifier}.so"
    if binary not in members:
        return members
    try:
        guard = compile_guard(guid, identifier)
    except RuntimeError as error:
        print(f"warning: {identifier}.fmu keeps pythonfmu's binary without the FMI guard "
              f"(errors are fmi2Fatal): {error}", file=sys.stderr)
        return members
    guarded = dict(members)
    guarded[f"binaries/{PLATFORM}/{inner_name(identifier)}"] = members[binary]
    guarded[binary] = guard
    guarded[MARKER] = f"binaries/{PLATFORM}/{inner_name(identifier)}\n".encode()
    return guarded

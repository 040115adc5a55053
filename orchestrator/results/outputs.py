"""The outputs of the commands that compute first and write afterwards (plot, animate,
render-video, analyze-video, sweep, verify): each output folder is checked before the
work (`writable`), each file written whole or not at all (`write_file`), and a write
that fails anyway (the disk filled meanwhile) is one line naming the file, exit 1, with
what was written before it kept (`failed_writes`)."""
from __future__ import annotations

import os
from contextlib import contextmanager
from pathlib import Path

from ..errors import UserError
from .folder import atomic_write, remove_dead_temporaries, shown

PROBE_BYTES = 65536     # written by `writable`: an empty probe fits on a full disk, this does not


class WriteError(UserError):
    """An output that could not be written once the work was done. Exit code 1."""
    exit_code = 1


def writable(folder: Path, what: str) -> Path:
    """Check, before any work, that `folder` can be created and takes a probe of
    PROBE_BYTES; UserError naming `what` (the option, e.g. '--out x') when it cannot: a
    read-only or full disk, a path under /proc, a name too long. The folders made for the
    check are removed again (a command refused later leaves none): the writer makes them.
    In a folder that was there, the temporaries of processes that no longer run go."""
    folder = Path(folder)
    made = [p for p in (folder, *folder.parents) if not p.exists()]
    probe = folder / f".write_test.{os.getpid()}"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with open(probe, "wb") as out:
            out.write(bytes(PROBE_BYTES))
            out.flush()
            os.fsync(out.fileno())
    except OSError as error:
        raise UserError(f"{what}: {shown(folder)} cannot be written ({error.strerror or error})") from None
    finally:
        _remove(probe, made)
    if not made:
        remove_dead_temporaries(folder)          # what a command killed by SIGKILL left there
    return folder


def _remove(probe: Path, made: list[Path]) -> None:
    """The probe and then the folders `made` for it, deepest first, as far as they go."""
    try:
        probe.unlink(missing_ok=True)
        for path in made:
            path.rmdir()
    except OSError:
        pass


def write_file(path: Path, write) -> Path:
    """`atomic_write(path, write)`, its OSError naming `path` rather than the temporary."""
    try:
        atomic_write(path, write)
    except OSError as error:
        raise OSError(error.errno, error.strerror or str(error), str(path)) from None
    return Path(path)


@contextmanager
def failed_writes():
    """An OSError inside as a WriteError: one line naming its file and what is wrong."""
    try:
        yield
    except OSError as error:
        where = f"{error.filename}: " if error.filename else ""
        raise WriteError(f"{where}{error.strerror or error}") from None

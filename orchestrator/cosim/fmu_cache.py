"""FMUs unpacked once, into a cache keyed by the archive's content hash.

A run loads its FMUs from `<cache>/fmus/<name>-<sha256 prefix>/` instead of a temporary
folder of its own, so that a run killed by SIGKILL (or a host crash) leaves nothing
behind, and the next run of the same FMUs skips the unzipping. An entry is unpacked into
a hidden temporary folder beside it and renamed into place when complete, so two
processes that unpack at once both end with one whole entry. Entries not used for
MAX_AGE_S and temporary folders older than an hour are removed when an FMU is unpacked.
A sweep's workers keep the FMU archives they receive there too (`stored_archives`).
Cache folder: ROBOFISH_CACHE_DIR, else $XDG_CACHE_HOME/robofish or ~/.cache/robofish
(as numba's cache of the build), else the system's temporary folder when that cannot be written.
"""
from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
import time
from pathlib import Path
from typing import Callable

from fmpy import extract

MAX_AGE_S = 7 * 24 * 3600.0
STALE_TEMP_S = 3600.0
COMPLETE = ".complete"


def cache_root() -> Path:
    """The folder holding the unpacked FMUs (created)."""
    if os.environ.get("ROBOFISH_CACHE_DIR"):
        base = Path(os.environ["ROBOFISH_CACHE_DIR"])
    else:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "robofish"
    for root in (base / "fmus", Path(tempfile.gettempdir()) / "robofish-cache" / "fmus"):
        try:
            root.mkdir(parents=True, exist_ok=True)
            if os.access(root, os.W_OK):
                return root
        except OSError:
            continue
    raise OSError("no writable folder for the FMU cache (set ROBOFISH_CACHE_DIR)")


def file_hash(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def unpacked(fmu: Path) -> Path:
    """The folder holding `fmu` unpacked (unpacked now if not cached yet)."""
    root = cache_root()
    return _entry(root / f"{Path(fmu).stem}-{file_hash(fmu)[:20]}", lambda folder: extract(str(fmu), str(folder)))


def stored_archives(fmus: dict[str, bytes]) -> Path:
    """A cache folder holding the FMU archives `fmus` (file name -> bytes), written once
    for their content (a sweep's workers receive the FMUs as bytes)."""
    digest = hashlib.sha256(b"".join(name.encode() + fmus[name] for name in sorted(fmus))).hexdigest()[:20]

    def write(folder: Path) -> None:
        for name, data in fmus.items():
            (folder / name).write_bytes(data)
    return _entry(cache_root() / f"archives-{digest}", write)


def _entry(target: Path, fill: Callable[[Path], None]) -> Path:
    """`target`, filled by `fill(folder)` in a temporary folder beside it and renamed into
    place unless complete already (another process's rename wins a race)."""
    if not (target / COMPLETE).exists():
        _prune(target.parent)
        staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
        try:
            fill(staging)
            (staging / COMPLETE).write_text("")
            staging.rename(target)
        except OSError:
            if not (target / COMPLETE).exists():     # not another process's entry: a real failure
                raise
        finally:
            shutil.rmtree(staging, ignore_errors=True)
    os.utime(target)
    return target


def _prune(root: Path) -> None:
    """Remove entries unused for MAX_AGE_S and stale temporary folders."""
    now = time.time()
    for entry in root.iterdir():
        try:
            age = now - entry.stat().st_mtime
        except OSError:
            continue
        if age > (STALE_TEMP_S if entry.name.startswith(".") else MAX_AGE_S):
            shutil.rmtree(entry, ignore_errors=True)

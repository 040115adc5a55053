"""Setups: what a case's folder holds before its command runs, each a function
(lab, outcome) made by a factory here.

A copy of the baseline run, files of given text, short scenarios, symlinks, sparse
files, tmpfs disks (full or read-only), spoiled run files, folders and changed saved
states. The setups of a single kind of case stay beside its cases.
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
from pathlib import Path
from typing import Callable

from .lab import Lab, Outcome

RUN_FILES = ("results.csv", "summary.json")


def copy_run(name: str = "run", into: str = "") -> Callable:
    """A finished run's results and summary in `into`/`name` (its bytes kept to compare)."""
    def setup(lab: Lab, o: Outcome) -> None:
        folder = o.folder / into / name
        folder.mkdir(parents=True, exist_ok=True)
        for file in RUN_FILES:
            shutil.copy(lab.root / "base" / file, folder / file)
        (folder / ".lock").touch()          # what a run leaves: the folder is an earlier run's
        o.extra.setdefault("before", {})[str(folder)] = _digest(folder)
    return setup


def _digest(folder: Path) -> dict:
    return {f: hashlib.sha256((folder / f).read_bytes()).hexdigest() for f in RUN_FILES if (folder / f).is_file()}


def write(relative: str, text: str | bytes) -> Callable:
    """A file of this content (text with the Lab's {placeholders} filled in)."""
    def setup(lab: Lab, o: Outcome) -> None:
        path = o.folder / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(text, bytes):
            path.write_bytes(text)
        else:
            path.write_text(text.format(**lab.places, d=str(o.folder)))
    return setup


def scenario_text(*settings: str, mode: int = 3) -> str:
    """A short forward scenario with these extra `# key = value` lines (1 s unless one sets stop_time)."""
    lines = ["# description = faults", f"# controller.mode = {mode}", "# metrics = forward", *settings]
    if not any(s.lstrip("# ").startswith("stop_time") for s in settings):
        lines.append("# stop_time = 1")
    return "\n".join(lines + ["time [s],controller.frequency [Hz],controller.undulation_angle [deg]", "0,1.0,42", ""])


def scenario(relative: str, *settings: str, mode: int = 3) -> Callable:
    return write(relative, scenario_text(*settings, mode=mode))


def symlink(relative: str, target: str) -> Callable:
    def setup(lab: Lab, o: Outcome) -> None:
        (o.folder / relative).parent.mkdir(parents=True, exist_ok=True)
        os.symlink(target.format(**lab.places, d=str(o.folder)), o.folder / relative)
    return setup


def sparse(relative: str, size: int = 20 << 30) -> Callable:
    """A sparse file of `size` bytes (zeros): big to read, nothing on disk."""
    def setup(lab: Lab, o: Outcome) -> None:
        with open(o.folder / relative, "wb") as file:
            file.truncate(size)
    return setup


def disk(relative: str, size: str = "1m", run: bool = False, full: bool = False, readonly: bool = False) -> Callable:
    """A tmpfs at `relative`, with a copy of the baseline run in it (run/), filled to the
    last byte, or remounted read-only."""
    def setup(lab: Lab, o: Outcome) -> None:
        folder = lab.mount(o.folder / relative, size)
        if run:
            copy_run("run", relative)(lab, o)
        if full:
            fill(folder)
        if readonly:
            subprocess.run(["mount", "-o", "remount,ro", str(folder)], check=True, capture_output=True)
    return setup


def fill(folder: Path) -> None:
    """Write zeros into `folder` until its disk is full (then also its last inodes' bytes)."""
    try:
        with open(folder / "filler", "wb") as file:
            while True:
                file.write(b"\0" * 65536)
                file.flush()
    except OSError:
        pass
    for n in range(64):
        try:
            with open(folder / f"filler{n}", "wb") as file:
                file.write(b"\0" * 512)
        except OSError:
            break


def damage(relative: str, content: str | bytes | Callable) -> Callable:
    """Replace a run file with this content, or with what `content(old bytes)` gives."""
    def setup(lab: Lab, o: Outcome) -> None:
        path = o.folder / relative
        data = content(path.read_bytes()) if callable(content) else content
        path.write_bytes(data.encode() if isinstance(data, str) else data)
    return setup


def folder(relative: str) -> Callable:
    def setup(lab: Lab, o: Outcome) -> None:
        (o.folder / relative).mkdir(parents=True, exist_ok=True)
    return setup


def state(relative: str, change: Callable[[dict], object]) -> Callable:
    """The baseline's saved state (t = 1 s of a 2 s forward run) changed by `change`,
    which edits the document in place or returns the bytes to write."""
    def setup(lab: Lab, o: Outcome) -> None:
        document = json.loads(Path(lab.places["state"]).read_text())
        data = change(document)
        data = json.dumps(document) if data is None else data
        (o.folder / relative).write_bytes(data.encode() if isinstance(data, str) else data)
    return setup

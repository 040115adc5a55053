"""The `orchestrator` command as a real child process, for the tests of faults: start it,
wait for what it writes, and list what it left behind."""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path


COMMAND = (sys.executable, "-m", "orchestrator.cli")


def start(*args, env=None):
    return subprocess.Popen([*COMMAND, *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env={**os.environ, **(env or {})})


def run(*args, env=None):
    done = start(*args, env=env)
    out, err = done.communicate(timeout=600)
    return done.returncode, err


def wait_for(path: Path, timeout: float = 60.0) -> None:
    """Until `path` exists (the first process has claimed its folder)."""
    end = time.monotonic() + timeout
    while not path.exists():
        assert time.monotonic() < end, f"{path} never appeared"
        time.sleep(0.05)


def leftovers(folder: Path) -> list[str]:
    """Temporary or empty files a run left in `folder`."""
    return [p.name for p in folder.iterdir() if ".tmp" in p.name or (p.is_file() and p.stat().st_size == 0)]

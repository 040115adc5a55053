"""Drivers: how a case's command is run when running it once (lab.plain) is not enough.

Signals sent at a moment (seconds into the imports, a file appearing, a lock claimed),
a SIGKILL followed by a rerun, and two processes on one folder at once.
"""
from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path
from typing import Callable

from .lab import Lab, Outcome, finish, start


def wait_until(o: Outcome, process: subprocess.Popen, moment: tuple, timeout: float) -> bool:
    """Until the moment ('after', seconds), ('into_imports', seconds after the command's
    first line installed its SIGTERM handler: before it Python's own start runs, which
    no command can guard), ('appears', glob under the case folder) or ('claimed', a
    .lock the process has written its pid into) has come; False when the process ended
    (or the time ran out) first."""
    began, (what, value) = time.monotonic(), moment
    guarded = None                  # when the process was first seen catching SIGTERM
    while time.monotonic() - began < timeout:
        if what == "after" and time.monotonic() - began >= value:
            return True
        if what == "into_imports" and guarded is None and _catches(process.pid, signal.SIGTERM):
            guarded = time.monotonic()
        if what == "into_imports" and guarded is not None and time.monotonic() - guarded >= value:
            return True
        if what == "appears" and any(True for _ in o.folder.glob(value)):
            return True
        if what == "claimed" and _text(o.folder / value) == str(process.pid):
            return True
        if process.poll() is not None:
            return False
        time.sleep(0.002)
    return False


def _catches(pid: int, signum: int) -> bool:
    """Whether process `pid` has a handler of its own for `signum` (/proc's SigCgt mask)."""
    status = _text(Path(f"/proc/{pid}/status"))
    mask = next((line.split()[1] for line in status.splitlines() if line.startswith("SigCgt:")), "0")
    return bool(int(mask, 16) >> (signum - 1) & 1)


def _text(path: Path) -> str:
    """The text of `path`, or '' while it is missing."""
    try:
        return path.read_text().strip()
    except OSError:
        return ""


def signals(moment: tuple, *sent: tuple[int, float]) -> Callable:
    """A driver: start the command, wait for `moment`, send each (signal, delay after the
    previous one), then wait for the end."""
    def driver(lab: Lab, o: Outcome) -> None:
        began = time.monotonic()
        process = start(lab, o, o.case.argv)
        if not wait_until(o, process, moment, o.case.timeout):
            finish(process, o, o.case.timeout)
            o.note = f"skipped: the moment {moment} never came (exit {o.code})"
            return
        for number, delay in sent:
            time.sleep(delay)
            if process.poll() is None:
                process.send_signal(number)
        finish(process, o, o.case.timeout)
        o.seconds = time.monotonic() - began
    return driver


def killed_then(moment: tuple, rerun: list[str]) -> Callable:
    """A driver: SIGKILL the command at `moment`, then run `rerun` to the end (its outcome is the case's)."""
    def driver(lab: Lab, o: Outcome) -> None:
        process = start(lab, o, o.case.argv)
        if not wait_until(o, process, moment, o.case.timeout):
            finish(process, o, o.case.timeout)
            o.note = f"skipped: the moment {moment} never came (exit {o.code})"
            return
        process.kill()
        process.communicate()
        finish(start(lab, o, rerun), o, o.case.timeout)
    return driver


def together(second: list[str]) -> Callable:
    """A driver: the command and `second` at once; the outcome is the worse of the two."""
    def driver(lab: Lab, o: Outcome) -> None:
        first_process, second_process = start(lab, o, o.case.argv), start(lab, o, second)
        outcomes = [Outcome(o.case, o.folder, lab), Outcome(o.case, o.folder, lab)]
        for process, each in zip((first_process, second_process), outcomes):
            finish(process, each, o.case.timeout)
        worst = next((e for e in outcomes if e.code not in (0,)), outcomes[0])
        o.code, o.out, o.err = worst.code, worst.out, worst.err
    return driver

"""Ctrl-C (SIGINT) and SIGTERM as a request a run honours where it is safe to stop: the
stepping loops look between steps, and the writing of results.csv and summary.json
finishes first. A KeyboardInterrupt raised inside an FMU's Python code would make
pythonfmu report fmi2Fatal and leave the FMU unusable; one raised while results.csv is
written would lose what was simulated.

Outside a run, for every command, `exceptions_for_signals` makes SIGTERM an exception
(Terminated) as SIGINT is one (KeyboardInterrupt): every `atomic_write` then removes its
temporary, and the command ends in one line with 128 + the signal's number. Before that
(the command's imports), `exit_at_once` ends the process in one line."""
from __future__ import annotations

import os
import signal
import sys
import threading
from contextlib import contextmanager

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised as SIGINT raises KeyboardInterrupt (not an Exception: `except
    Exception` does not swallow it); `signum` is the signal's number."""
    signum = signal.SIGTERM


def signal_name(signum: int | None) -> str:
    """What stopped the process, for its messages and summaries."""
    if signum == signal.SIGTERM:
        return "terminated by SIGTERM"
    return "interrupted by the user (Ctrl-C)"


def exit_at_once(signum, frame) -> None:
    """A signal handler that ends the process in one line, 128 + the signal's number, for
    the time before a command has begun (its imports): nothing is written yet."""
    os.write(2, f"orchestrator: {signal_name(signum)}\n".encode())
    os._exit(128 + signum)


RECEIVED: list[int] = []     # the signals exceptions_for_signals has turned into exceptions


def _raise_for(signum, frame) -> None:
    """SIGINT as KeyboardInterrupt, SIGTERM as Terminated, noted in RECEIVED: an exception
    raised inside a finalizer is printed and dropped by Python, the signal must not be."""
    RECEIVED.append(signum)
    raise Terminated if signum == signal.SIGTERM else KeyboardInterrupt


def _unraisable(report) -> None:
    """sys.unraisablehook that drops a signal's exception (noted in RECEIVED) raised where
    Python cannot propagate it (a finalizer, a weakref callback) instead of printing a
    traceback; every other one goes to Python's own hook."""
    if not isinstance(report.exc_value, KeyboardInterrupt):
        sys.__unraisablehook__(report)


@contextmanager
def exceptions_for_signals():
    """While entered (in the main thread), SIGINT and SIGTERM raise exceptions (_raise_for),
    and one raised in a finalizer is dropped silently (_unraisable: RECEIVED has it); the
    handlers before are restored after."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.signal(s, _raise_for) for s in SIGNALS}
    hook, sys.unraisablehook = sys.unraisablehook, _unraisable
    try:
        yield
    finally:
        sys.unraisablehook = hook
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def exit_code(interrupt: KeyboardInterrupt) -> int:
    """128 + the number of the signal behind `interrupt` (130 for Ctrl-C, 143 for SIGTERM)."""
    return 128 + int(getattr(interrupt, "signum", signal.SIGINT))


class StopRequests:
    """While entered, SIGINT and SIGTERM set `requested` (the first signal's number)
    instead of raising. A second one raises KeyboardInterrupt at once only while `hurry`
    is set (FMUs that load, a step: calls that may hang, the user insists); elsewhere
    (closing the FMUs, storing the rows, writing results.csv and summary.json) it is only
    noted (`insisted`), and what was simulated is written all the same. Nested, the
    innermost hears the signals. Installed only in the main thread (signals are delivered
    there)."""

    def __init__(self) -> None:
        self.requested: int | None = None
        self.insisted = False
        self.hurry = False
        self.previous: dict = {}

    def __enter__(self) -> "StopRequests":
        if threading.current_thread() is threading.main_thread():
            self.previous = {s: signal.signal(s, self._handle) for s in SIGNALS}
        return self

    def __exit__(self, *exc) -> None:
        for signum, handler in self.previous.items():
            signal.signal(signum, handler)
        self.previous = {}

    def _handle(self, signum, frame) -> None:
        if self.requested is None:
            self.requested = signum
            return
        self.insisted = True
        if self.hurry:
            self.hurry = False
            raise KeyboardInterrupt

    def reason(self) -> str:
        """Why the run stopped, for its summary."""
        return signal_name(self.requested)


def exit_at_once_while_starting(module_name: str) -> None:
    """Install exit_at_once for SIGINT and SIGTERM when this process is the `orchestrator`
    command: `python -m orchestrator.cli` (`module_name` is then "__main__") or its console
    script. cli.py calls it before its imports; its main() installs its own handlers."""
    command = module_name == "__main__" or os.path.basename(sys.argv[0]) == "orchestrator"
    if command and threading.current_thread() is threading.main_thread():
        for signum in SIGNALS:
            signal.signal(signum, exit_at_once)

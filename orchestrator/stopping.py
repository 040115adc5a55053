"""Ctrl-C (SIGINT) and SIGTERM as a request a run honours where it is safe to stop: the
stepping loops look between steps, and the writing of results.csv and summary.json
finishes first. A KeyboardInterrupt raised inside an FMU's Python code would make
pythonfmu report fmi2Fatal and leave the FMU unusable; one raised while results.csv is
written would lose what was simulated."""
from __future__ import annotations

import signal
import threading


class StopRequests:
    """While entered, SIGINT and SIGTERM set `requested` (the signal's number) instead of
    raising; a second one raises KeyboardInterrupt at once (for FMUs that load or a call
    that hangs: the user insists). Nested, the innermost hears the signals.
    Installed only in the main thread (signals are delivered there)."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.requested: int | None = None
        self.previous: dict = {}

    def __enter__(self) -> "StopRequests":
        if threading.current_thread() is threading.main_thread():
            self.previous = {s: signal.signal(s, self._handle) for s in self.SIGNALS}
        return self

    def __exit__(self, *exc) -> None:
        for signum, handler in self.previous.items():
            signal.signal(signum, handler)
        self.previous = {}

    def _handle(self, signum, frame) -> None:
        if self.requested is not None:
            raise KeyboardInterrupt
        self.requested = signum

    def reason(self) -> str:
        """Why the run stopped, for its summary."""
        if self.requested == signal.SIGTERM:
            return "terminated by SIGTERM"
        return "interrupted by the user (Ctrl-C)"

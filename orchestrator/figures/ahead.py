"""A process that gets ready to draw a run's figures while the run simulates: forked
before the FMUs load, it imports matplotlib and the figure code (about 0.5 s of one
core) while the simulation keeps another, then waits for the run folder. Given it, it
draws the figures there (plots.all_figures, in its own forked workers) and answers with
their paths or the error. Not given one (a refused, failed or stopped run), it is ended
unheard. Why: the imports were the first half second of the figures' wait.

It starts with SIGINT and SIGTERM blocked and installs its own handler before it takes
them again: the first stops it silently at any point, at once before it draws, else
once the figures its workers are drawing are written (they ignore both: a worker
stopped inside a figure would leave its temporary PNG). The run's process sends it
SIGTERM when the run is stopped while the figures are drawn, and kills it if it has not
ended STOP_WAIT_S later. It is killed when the run's process ends
(workers.die_with_parent); the run's process reaps it (`close`). It closes its copy of
the run's end of the pipe, so that the run's closing it is an end of input here."""
from __future__ import annotations

import gc
import multiprocessing
import os
import signal
from contextlib import nullcontext
from pathlib import Path

from .workers import die_with_parent

SIGNALS = {signal.SIGINT, signal.SIGTERM}
STOP_WAIT_S = 60.0      # [s] for the figures being drawn to end after a stop (a loaded machine: seconds)


_drawing = False        # the drawing process has been given its run folder


def _stop(signum, frame) -> None:
    """The drawing process's first SIGINT or SIGTERM: before it draws, its end at once
    (no file of its own to leave; a KeyboardInterrupt raised inside an import could be
    swallowed by a finalizer); while it draws, a KeyboardInterrupt, deaf to the next
    ones while the figures being drawn end."""
    if not _drawing:
        os._exit(0)
    for other in SIGNALS:
        signal.signal(other, signal.SIG_IGN)
    raise KeyboardInterrupt


def _serve(connection, progress: bool, parent: int, runs_end) -> None:
    """The drawing process: imports, then one run folder's figures (or none); a stop
    ends it silently, once the figures being drawn are written (workers.run_jobs)."""
    global _drawing
    runs_end.close()                             # else the run's close of it never ends recv here
    for signum in SIGNALS:
        signal.signal(signum, _stop)
    try:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, SIGNALS)    # a stop sent while blocked arrives here
        die_with_parent(parent)
        from .plots import all_figures           # the half second this process is for
        gc.freeze()                              # what is here now is never garbage: a collection skips it
        try:
            run_dir = connection.recv()
        except EOFError:                         # the run ended without figures
            return
        _drawing = True
        try:
            answer = (True, all_figures(Path(run_dir), progress))
        except Exception as error:               # a UserError for a damaged folder, a full disk: the run's to tell
            answer = (False, error)
        connection.send(answer)
    except KeyboardInterrupt:                    # stopped: the run says so
        return


class FiguresAhead:
    """The drawing process of one run (module docstring): `draw(run_dir)` once, or
    `close()` without; a context manager that closes."""

    def __init__(self, progress: bool = False) -> None:
        context = multiprocessing.get_context("fork")
        self.connection, theirs = context.Pipe()
        self.process = context.Process(target=_serve, args=(theirs, progress, os.getpid(), self.connection),
                                       name="figures")
        blocked = signal.pthread_sigmask(signal.SIG_BLOCK, SIGNALS)
        try:
            self.process.start()
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
        theirs.close()
        self.asked = False

    def draw(self, run_dir: Path) -> list[Path]:
        """The figures of `run_dir`, drawn by the process; its error raised here.
        EOFError if the process died (killed, or a crash in matplotlib)."""
        self.asked = True
        self.connection.send(str(run_dir))
        try:
            drawn, value = self.connection.recv()
        except BaseException:                       # a stop: the figures being drawn end, no other starts
            self._end()
            raise
        if not drawn:
            raise value
        return value

    def close(self) -> None:
        """End the process (at once unless it was asked to draw: then it has answered and
        ends on the closed pipe) and reap it."""
        self.connection.close()
        if self.asked:
            self.process.join(timeout=STOP_WAIT_S)
        if self.process.is_alive():
            self._end()

    def _end(self) -> None:
        """Stop the process (SIGTERM), kill it if it has not ended STOP_WAIT_S later, and
        reap it: a run never waits for its drawing process for ever."""
        self.process.terminate()
        self.process.join(timeout=STOP_WAIT_S)
        if self.process.is_alive():
            self.process.kill()
            self.process.join()

    def __enter__(self) -> FiguresAhead:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def figures_ahead(progress: bool):
    """A FiguresAhead, or where processes cannot be forked (Windows) a context that gives
    None: there the figures are drawn in the run's own process."""
    if "fork" not in multiprocessing.get_all_start_methods() or not hasattr(signal, "pthread_sigmask"):
        return nullcontext()
    return FiguresAhead(progress)

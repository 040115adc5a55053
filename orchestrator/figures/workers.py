"""Jobs (the figures of a run) done side by side in worker processes forked from this
one, so that each starts with what this process has set up once: matplotlib imported,
the results read. Why: a figure costs 0.1-0.3 s of matplotlib's Python (layout, ticks,
text, PNG encoding), one core each; a run's dozen figures on two cores take half as
long. Forked, a worker needs no import and no copy of the results (they are shared
until written); a worker's objects from before the fork are frozen out of the garbage
collector, so the collection after each figure (plots._save) walks only that figure.

With one core, one job, or no fork (Windows, macOS's default), the jobs run here in
turn. A worker ends by os._exit (multiprocessing's way with a forked child), never
through the interpreter's finalizers: the FMU libraries a run leaves loaded are not
unloaded there either (cli.exit_without_finalizers)."""
from __future__ import annotations

import gc
import multiprocessing
import os
import signal
import sys
from pathlib import Path
from typing import Callable

PROGRESS_AFTER_S = 1.0      # [s] figures done sooner pass without a bar

_JOBS: list[Callable[[], Path]] = []     # the jobs of the pool being run, inherited by its forked workers


def cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:                      # no affinity on this platform
        return os.cpu_count() or 1


def die_with_parent(parent: int) -> None:
    """On Linux, have this forked process killed when `parent` (the pid that forked it)
    ends (prctl PR_SET_PDEATHSIG), and end now if it has already: no drawing outlives
    the run it is for, and no worker waits for work that cannot come."""
    if sys.platform.startswith("linux"):
        import ctypes
        ctypes.CDLL(None).prctl(1, signal.SIGKILL)          # 1: PR_SET_PDEATHSIG
    if os.getppid() != parent:
        os._exit(0)


def _start_worker(parent: int) -> None:
    """A worker's set-up: Ctrl-C and SIGTERM are its parent's to handle (a worker stopped
    in a figure would leave its temporary PNG; the parent stops handing out figures and
    waits for those being drawn), it dies with its parent, and the objects inherited from
    the parent are no work for its garbage collector."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    die_with_parent(parent)
    gc.freeze()


def _run(index: int) -> Path:
    return _JOBS[index]()


def run_jobs(jobs: list[Callable[[], Path]], what: str, progress: bool = False) -> list[Path]:
    """Each job's result, in the order of `jobs`, the jobs run in up to `cores()` forked
    workers. A job's exception is raised here (a UserError as it is): that of the first
    job in order that fails, as one worker would raise it, whichever fails first in time
    (those before a failed one finish, those after it still waiting are cancelled). With
    `progress` and stderr a terminal, a bar counts the jobs done once they take over
    PROGRESS_AFTER_S."""
    global _JOBS
    bar = _bar(len(jobs), what) if progress else None
    workers = min(len(jobs), cores())
    try:
        if workers <= 1 or "fork" not in multiprocessing.get_all_start_methods():
            results = []
            for job in jobs:
                results.append(job())
                if bar is not None:
                    bar.update()
            return results
        from concurrent.futures import ProcessPoolExecutor, as_completed
        _JOBS = jobs
        results = [None] * len(jobs)
        with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork"),
                                 initializer=_start_worker, initargs=(os.getpid(),)) as pool:
            futures = {pool.submit(_run, k): k for k in range(len(jobs))}
            failed: dict[int, BaseException] = {}
            try:
                for future in as_completed(futures):
                    k = futures[future]
                    if future.cancelled():
                        continue
                    error = future.exception()
                    if error is not None:
                        failed[k] = error
                        for later, j in futures.items():
                            if j > min(failed):
                                later.cancel()
                        continue
                    results[k] = future.result()
                    if bar is not None:
                        bar.update()
            except BaseException:               # a stop: no more jobs start; those running end
                for future in futures:          # (leaving the pool waits for them)
                    future.cancel()
                raise
            if failed:
                raise failed[min(failed)]
        return results
    finally:
        _JOBS = []
        if bar is not None:
            bar.close()


def _bar(total: int, what: str):
    """A tqdm bar on a terminal's stderr, shown after PROGRESS_AFTER_S; None elsewhere."""
    if not sys.stderr.isatty():
        return None
    from tqdm import tqdm
    return tqdm(total=total, desc=what, delay=PROGRESS_AFTER_S, leave=False)

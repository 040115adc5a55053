"""Word on a terminal for a wait the user would otherwise sit through in silence:
building the FMUs, drawing a long run's figures, reading a long clip."""
from __future__ import annotations

import os
import sys
import threading
import time
from contextlib import contextmanager

AFTER_S = float(os.environ.get("ROBOFISH_WAIT_NOTICE_S", 2.0))   # [s] a shorter wait passes without a word


@contextmanager
def announced(message: str, enabled: bool = True, stream=None, after: float = AFTER_S):
    """Run the block; if it is still running after `after` s and `stream` (stderr) is a
    terminal, print `message ...`, and when it ends, how long it took."""
    stream = stream or sys.stderr
    if not enabled or not stream.isatty():
        yield
        return
    start, shown = time.perf_counter(), threading.Event()

    def show() -> None:
        print(f"{message} ...", file=stream, flush=True)
        shown.set()

    timer = threading.Timer(after, show)
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()
        timer.join()
        if shown.is_set():
            print(f"{message}: done in {time.perf_counter() - start:.1f} s", file=stream, flush=True)

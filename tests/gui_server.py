"""The designer's server in a thread on a free port, for the GUI tests."""
from __future__ import annotations

import contextlib
import socket
import threading
import time
from pathlib import Path

import uvicorn

from orchestrator.gui.app import create_app

REPO = Path(__file__).resolve().parents[1]


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@contextlib.contextmanager
def serving(fmu_dir: Path, runs: Path, **options):
    """(base URL, app) of a server on 127.0.0.1 until the block ends; `options` go to create_app."""
    port = free_port()
    app = create_app(REPO / "scenarios", fmu_dir, runs, host="127.0.0.1", port=port, **options)
    instance = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=instance.run, daemon=True)
    thread.start()
    for _ in range(100):
        if instance.started:
            break
        time.sleep(0.1)
    try:
        yield f"http://127.0.0.1:{port}", app
    finally:
        instance.should_exit = True
        thread.join(timeout=10)

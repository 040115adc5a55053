"""The designer's runs: each a `python -m orchestrator.gui.runner` process with its own
folder under the server's runs folder, so that several tabs never share a run; a run's
state is read from the files its process writes (progress.json, summary.json,
animation.json); cancelling ends the process. At most `max_running` processes run at
once (one per processor by default) and `max_queued` more wait their turn; beyond that
a run is refused (`Busy`). A watcher thread reaps ended processes (no zombies) and
starts the queued runs."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import uuid
from dataclasses import dataclass
from pathlib import Path


@dataclass
class Job:
    id: str
    folder: Path
    process: subprocess.Popen | None = None          # None while queued
    cancelled: bool = False
    log: Path | None = None

    def state(self) -> dict:
        """status ('queued', 'running', 'ok', 'failed', 'interrupted', 'cancelled'),
        progress [0-1], the error if any, the metrics and the files when done."""
        if self.cancelled and (self.process is None or self.process.poll() is not None):
            return {"id": self.id, "status": "cancelled", "progress": 0.0}
        if self.process is None:
            return {"id": self.id, "status": "queued", "progress": 0.0}
        if self.process.poll() is None:
            progress = (_read(self.folder / "progress.json") or {}).get("fraction", 0.0)
            return {"id": self.id, "status": "running", "progress": progress}
        summary = _read(self.folder / "summary.json")
        if summary is None:
            tail = self.log.read_text()[-400:] if self.log and self.log.exists() else ""
            return {"id": self.id, "status": "failed", "error": f"the run ended without a summary: {tail}"}
        status = summary.get("status", "failed")
        if status == "ok" and not (self.folder / "animation.json").exists():
            return {"id": self.id, "status": "running", "progress": 1.0}
        metrics = {k: v for k, v in summary.get("metrics", {}).items() if not isinstance(v, dict)}
        files = sorted(p.name for p in self.folder.iterdir() if p.suffix in (".png", ".csv", ".html", ".json"))
        return {"id": self.id, "status": status, "progress": 1.0, "error": summary.get("error"),
                "metrics": metrics, "files": files}


def _read(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None


class Busy(Exception):
    """Too many runs running and queued."""


class Jobs:
    """Every run the server started, by id; see the module docstring for the limits."""

    def __init__(self, root: Path, max_running: int | None = None, max_queued: int = 16,
                 poll_s: float = 0.2) -> None:
        self.root = Path(root)
        self.root.mkdir(parents=True, exist_ok=True)
        self.jobs: dict[str, Job] = {}
        self.queue: list[Job] = []
        self.max_running = max_running or os.cpu_count() or 1
        self.max_queued = max_queued
        self.lock = threading.Lock()
        self.stopped = threading.Event()
        self.watcher = threading.Thread(target=self._watch, args=(poll_s,), daemon=True)
        self.watcher.start()

    def start(self, job: dict) -> Job:
        """A new run of `job` (started now or queued); Busy when the queue is full."""
        with self.lock:
            if self._running() >= self.max_running and len(self.queue) >= self.max_queued:
                raise Busy(f"{self.max_running} runs running and {len(self.queue)} waiting: "
                           "wait for one to end or cancel one")
            run_id = uuid.uuid4().hex[:12]
            folder = self.root / run_id
            folder.mkdir()
            (folder / "job.json").write_text(json.dumps(job))
            self.jobs[run_id] = Job(run_id, folder, log=folder / "runner.log")
            self.queue.append(self.jobs[run_id])
            self._launch_queued()
            return self.jobs[run_id]

    def get(self, run_id: str) -> Job | None:
        with self.lock:
            return self.jobs.get(run_id)

    def cancel(self, run_id: str) -> bool:
        with self.lock:
            job = self.jobs.get(run_id)
            if job is None or job.cancelled or (job.process is not None and job.process.poll() is not None):
                return False
            job.cancelled = True
            if job.process is None:
                self.queue.remove(job)
            else:
                job.process.terminate()
            return True

    def shutdown(self) -> None:
        self.stopped.set()
        with self.lock:
            self.queue.clear()
            for job in self.jobs.values():
                if job.process is not None and job.process.poll() is None:
                    job.process.terminate()

    def _running(self) -> int:
        return sum(1 for j in self.jobs.values() if j.process is not None and j.process.poll() is None)

    def _launch_queued(self) -> None:
        """Start queued runs while there is room (the lock held)."""
        while self.queue and self._running() < self.max_running:
            job = self.queue.pop(0)
            with job.log.open("w") as out:
                job.process = subprocess.Popen([sys.executable, "-m", "orchestrator.gui.runner", str(job.folder)],
                                               stdout=out, stderr=subprocess.STDOUT)

    def _watch(self, poll_s: float) -> None:
        """Reap ended processes and start queued runs, every `poll_s` until shutdown."""
        while not self.stopped.wait(poll_s):
            with self.lock:
                self._running()          # polls every process: an ended one is reaped, queue or not
                self._launch_queued()

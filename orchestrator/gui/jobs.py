"""The designer's runs: each a `python -m orchestrator.gui.runner` process with its own
folder under the server's runs folder, so that several tabs never share a run; a run's
state is read from the files its process writes (progress.json, summary.json,
animation.json); cancelling ends the process."""
from __future__ import annotations

import json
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
    process: subprocess.Popen
    cancelled: bool = False
    log: Path | None = None

    def state(self) -> dict:
        """status ('running', 'ok', 'failed', 'interrupted', 'cancelled'), progress [0-1],
        the error if any, the metrics and the files when done."""
        if self.process.poll() is None:
            progress = (_read(self.folder / "progress.json") or {}).get("fraction", 0.0)
            return {"id": self.id, "status": "running", "progress": progress}
        if self.cancelled:
            return {"id": self.id, "status": "cancelled", "progress": 0.0}
        summary = _read(self.folder / "summary.json")
        if summary is None:
            tail = self.log.read_text()[-400:] if self.log and self.log.exists() else ""
            return {"id": self.id, "status": "failed", "error": f"the run ended without a summary: {tail}"}
        status = summary.get("status", "failed")
        if status == "ok" and not (self.folder / "animation.json").exists():
            return {"id": self.id, "status": "running", "progress": 1.0}
        metrics = {k: v for k, v in summary.items() if k not in NOT_METRICS and not isinstance(v, dict)}
        files = sorted(p.name for p in self.folder.iterdir() if p.suffix in (".png", ".csv", ".html", ".json"))
        return {"id": self.id, "status": status, "progress": 1.0, "error": summary.get("error"),
                "metrics": metrics, "files": files}


NOT_METRICS = {"status", "error", "stop_time_s", "load_time_s", "simulation_time_s", "do_step_calls",
               "master_time_s", "coupling", "base_step_s", "gm_seed", "scenario", "versions", "parameters",
               "fish", "steps_s", "time_per_instance_s"}


def _read(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None


class Jobs:
    """Every run the server started, by id."""

    def __init__(self, root: Path):
        self.root = Path(root)
        self.root.mkdir(parents=True, exist_ok=True)
        self.jobs: dict[str, Job] = {}
        self.lock = threading.Lock()

    def start(self, job: dict) -> Job:
        run_id = uuid.uuid4().hex[:12]
        folder = self.root / run_id
        folder.mkdir()
        (folder / "job.json").write_text(json.dumps(job))
        log = folder / "runner.log"
        with log.open("w") as out:
            process = subprocess.Popen([sys.executable, "-m", "orchestrator.gui.runner", str(folder)],
                                       stdout=out, stderr=subprocess.STDOUT)
        with self.lock:
            self.jobs[run_id] = Job(run_id, folder, process, log=log)
            return self.jobs[run_id]

    def get(self, run_id: str) -> Job | None:
        with self.lock:
            return self.jobs.get(run_id)

    def cancel(self, run_id: str) -> bool:
        job = self.get(run_id)
        if job is None or job.process.poll() is not None:
            return False
        job.cancelled = True
        job.process.terminate()
        return True

    def shutdown(self) -> None:
        for job in list(self.jobs.values()):
            if job.process.poll() is None:
                job.process.terminate()

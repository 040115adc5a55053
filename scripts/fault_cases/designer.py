"""The designer (`orchestrator gui`) as a real server on 127.0.0.1 for the GUI cases.

`Designer` starts one and asks it things; `designer` is the server the GUI cases share
(they run one after another, after the pooled cases). The drivers here send it a
request, start and cancel runs, or stop a server of their own; the checks read what
they recorded (the answer, its TMPDIR, zombies, orphans).
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable

from .lab import Lab, Outcome, kill_session, limit_memory


class Designer:
    """`orchestrator gui` as a subprocess on 127.0.0.1 (one run at once), started on first use."""

    def __init__(self, lab: Lab, max_runs: int = 1) -> None:
        import socket
        with socket.socket() as probe:
            probe.bind(("127.0.0.1", 0))
            self.port = probe.getsockname()[1]
        self.lab, self.tmp = lab, lab.root / f"gui_tmp_{self.port}"
        self.tmp.mkdir()
        argv = [sys.executable, "-m", "orchestrator.cli", "gui", "--port", str(self.port), "--host", "127.0.0.1",
                "--runs", str(lab.root / f"gui_runs_{self.port}"), "--fmu-dir", str(lab.fmu),
                "--max-runs", str(max_runs)]
        self.process = subprocess.Popen(argv, cwd=lab.root, env=lab.env(self.tmp), stdout=subprocess.PIPE,
                                        stderr=subprocess.DEVNULL, text=True, preexec_fn=limit_memory,
                                        start_new_session=True)
        line = self.process.stdout.readline()
        if "designer on" not in line:
            raise RuntimeError(f"the designer did not start: {line!r}")

    def request(self, method: str, path: str, body: dict | None = None, timeout: float = 15.0):
        """(status, text, seconds) of one request with this server's Host; status None on a timeout."""
        import http.client
        began = time.monotonic()
        connection = http.client.HTTPConnection("127.0.0.1", self.port, timeout=timeout)
        data = json.dumps(body).encode() if body is not None else b""
        try:
            connection.request(method, path, data, {"Host": f"127.0.0.1:{self.port}",
                                                    "Content-Type": "application/json"})
            response = connection.getresponse()
            return response.status, response.read().decode(errors="replace"), time.monotonic() - began
        except (TimeoutError, OSError):
            return None, "", time.monotonic() - began
        finally:
            connection.close()

    def children(self) -> dict[int, str]:
        """pid -> state letter of the server's child processes (Z: a zombie)."""
        found = {}
        for stat in Path("/proc").glob("[0-9]*/stat"):
            try:
                fields = stat.read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == self.process.pid:
                found[int(stat.parent.name)] = fields[0]
        return found

    def stop(self) -> None:
        kill_session(self.process)
        self.process.communicate()


_DESIGNER: dict = {}


def designer(lab: Lab) -> Designer:
    """The shared server (GUI cases run one after another, after the pooled ones)."""
    if _DESIGNER.get("lab") is not lab:
        _DESIGNER.update(lab=lab, server=Designer(lab))
        lab.closers.append(_DESIGNER["server"].stop)
    server = _DESIGNER["server"]
    if server.process.poll() is not None:
        raise RuntimeError("the designer has died")
    return server


def gui_request(method: str, path: str, body: dict | None = None) -> Callable:
    """A driver: one request to the shared designer; exit code 0 when it answered, None when not."""
    def driver(lab: Lab, o: Outcome) -> None:
        server = designer(lab)
        before = {p.name for p in server.tmp.iterdir()}
        status, text, seconds = server.request(method, path.format(**lab.places), _filled(body, lab))
        o.code, o.seconds, o.extra["body"], o.extra["status"] = (None if status is None else 0), seconds, text, status
        time.sleep(0.2)
        o.extra["server_tmp"] = sorted(p.name for p in server.tmp.iterdir() if p.name not in before)
    driver.serial = True
    return driver


def _filled(body, lab: Lab):
    if isinstance(body, dict):
        return {k: _filled(v, lab) for k, v in body.items()}
    return body.format(**lab.places) if isinstance(body, str) else body


def refused_by_the_gui(o: Outcome) -> str | None:
    status = o.extra.get("status")
    if status is None:
        return None
    if not 400 <= status < 500:
        return f"answered {status}: {o.extra['body'][:120]!r}"
    return None


def gui_tmp_clean(o: Outcome) -> str | None:
    left = o.extra.get("server_tmp")
    return f"the designer left in its TMPDIR: {', '.join(left[:3])}" if left else None


DESIGN = {"values": {"stop_time": 3000}, "scenario": "forward"}


def gui_cancel(runs: int = 1, wait_running: bool = True, delay: float = 0.0, stop_time: float = 3000,
               cancel: bool = True) -> Callable:
    """A driver: start `runs` runs, (wait until the first runs,) cancel them, then look for
    zombies among the server's children 3 s later without asking it anything."""
    def driver(lab: Lab, o: Outcome) -> None:
        server = designer(lab)
        ids = []
        for _ in range(runs):
            status, text, _ = server.request("POST", "/api/runs", {**DESIGN, "values": {"stop_time": stop_time}})
            if status != 200:
                o.code, o.err = 1, f"orchestrator: the designer refused a run: {status} {text[:100]}"
                return
            ids.append(json.loads(text)["id"])
        if wait_running:
            _wait_for_child(server, 30)
        time.sleep(delay)
        if cancel:
            for run_id in ids:
                server.request("POST", f"/api/runs/{run_id}/cancel")
        time.sleep(3.0 if cancel else stop_time + 6.0)
        o.extra["zombies"] = [pid for pid, letter in server.children().items() if letter == "Z"]
        o.code = 0
        for run_id in ids:                 # leave the server idle for the next case
            server.request("POST", f"/api/runs/{run_id}/cancel")
        time.sleep(0.5)
        server.request("GET", f"/api/runs/{ids[0]}")
    driver.serial = True
    return driver


def _wait_for_child(server: Designer, timeout: float) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end and not server.children():
        time.sleep(0.05)


def no_zombies(o: Outcome) -> str | None:
    zombies = o.extra.get("zombies")
    return f"{len(zombies)} run process(es) left <defunct> (pids {zombies})" if zombies else None


def gui_shutdown(number: int) -> Callable:
    """A driver: a designer of its own with a run going, stopped by `number`; its runs must go too."""
    def driver(lab: Lab, o: Outcome) -> None:
        server = Designer(lab)
        try:
            server.request("POST", "/api/runs", DESIGN)
            _wait_for_child(server, 30)
            children = list(server.children())
            server.process.send_signal(number)
            try:
                server.process.wait(timeout=15)
                o.code = 0
            except subprocess.TimeoutExpired:
                o.code = None
            time.sleep(2.0)
            o.extra["orphans"] = [pid for pid in children if Path(f"/proc/{pid}").exists()
                                  and _state(pid) not in ("Z", None)]
            for pid in o.extra["orphans"]:
                os.kill(pid, signal.SIGKILL)
        finally:
            server.stop()
    driver.serial = True
    return driver


def _state(pid: int) -> str | None:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return None


def no_orphans(o: Outcome) -> str | None:
    orphans = o.extra.get("orphans")
    return f"run process(es) {orphans} still running after the designer stopped" if orphans else None

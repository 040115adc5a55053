"""The processes that draw figures: forked workers (figures.workers) and the process
forked before a run's FMUs load (figures.ahead)."""
from __future__ import annotations

import io
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from orchestrator.errors import UserError
from orchestrator.figures import workers
from orchestrator.figures.ahead import FiguresAhead


def _pid_after(seconds: float) -> int:
    time.sleep(seconds)
    return os.getpid()


def test_jobs_in_workers_come_back_in_order_from_other_processes(monkeypatch):
    monkeypatch.setattr(workers, "cores", lambda: 2)
    pids = workers.run_jobs([lambda: _pid_after(0.3), lambda: _pid_after(0.0), lambda: _pid_after(0.1)], "jobs")
    assert os.getpid() not in pids and len(set(pids)) == 2
    monkeypatch.setattr(workers, "cores", lambda: 1)
    assert workers.run_jobs([os.getpid, os.getpid], "jobs") == [os.getpid()] * 2


def test_a_job_error_in_a_worker_is_raised_as_it_is(monkeypatch):
    monkeypatch.setattr(workers, "cores", lambda: 2)

    def refused():
        raise UserError("results.csv: no column 'x'")
    with pytest.raises(UserError, match="no column 'x'"):
        workers.run_jobs([os.getpid, refused, os.getpid], "jobs")



def _refused_after(seconds: float, column: str):
    time.sleep(seconds)
    raise UserError(f"results.csv: no column '{column}'")


def test_the_error_raised_is_the_first_job_s_in_order_not_the_first_in_time(monkeypatch):
    # as one worker would: the second job fails after the third has (a damaged run folder names
    # the same missing column, whichever figure's worker gets there first)
    monkeypatch.setattr(workers, "cores", lambda: 2)
    jobs = [lambda: _pid_after(0.05), lambda: _refused_after(0.4, "body.x"), lambda: _refused_after(0.0, "tip_y")]
    with pytest.raises(UserError, match="no column 'body.x'"):
        workers.run_jobs(jobs, "jobs")

def test_the_drawing_process_answers_a_folder_that_is_no_run_with_the_users_error(tmp_path):
    with FiguresAhead() as drawing:
        with pytest.raises(UserError, match="results.csv: no such results file"):
            drawing.draw(tmp_path)
    assert drawing.process.exitcode == 0


def test_a_drawing_process_never_asked_is_ended_and_reaped():
    drawing = FiguresAhead()
    drawing.close()
    assert not drawing.process.is_alive() and drawing.process.exitcode is not None


def test_a_drawing_process_never_asked_ends_on_its_own_when_the_run_closes_the_pipe():
    """Its end of input is the run's closing the pipe, with no signal: a drawing process
    that kept its copy of the run's end waited in recv for ever, and a run whose stop it
    had not heard (a KeyboardInterrupt swallowed while it imported) waited with it."""
    drawing = FiguresAhead()
    drawing.connection.close()
    drawing.process.join(timeout=60.0)
    ended = not drawing.process.is_alive()
    drawing.close()
    assert ended and drawing.process.exitcode == 0


def test_the_drawing_process_dies_with_its_run(tmp_path):
    """A run killed (SIGKILL) leaves no process drawing into its folder."""
    code = ("from orchestrator.figures.ahead import FiguresAhead; import time; "
            "print(FiguresAhead().process.pid, flush=True); time.sleep(60)")
    run = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    drawing = int(run.stdout.readline())
    run.kill()
    run.wait()
    deadline = time.monotonic() + 30.0
    while _running(drawing) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _running(drawing)


def _running(pid: int) -> bool:
    """Whether `pid` is a process that is not a zombie."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(") ")[1][0] != "Z"
    except (FileNotFoundError, IndexError):
        return False


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.mark.parametrize("cores", [1, 2])
def test_a_bar_counts_the_jobs_once_they_take_longer_than_the_delay(monkeypatch, cores):
    monkeypatch.setattr(workers, "cores", lambda: cores)
    monkeypatch.setattr(workers, "PROGRESS_AFTER_S", 0.2)
    terminal = _Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    workers.run_jobs([os.getpid] * 3, "figures", progress=True)
    assert terminal.getvalue() == ""                                  # done before the delay: no word
    workers.run_jobs([lambda: _pid_after(0.3)] * 4, "figures", progress=True)
    assert "figures:" in terminal.getvalue() and "/4" in terminal.getvalue()


def test_a_zombie_s_temporary_is_removed(tmp_path):
    """A killed command's workers wait as zombies until init reaps them (seconds in a
    container): their temporaries are a dead process's, removed by the next command."""
    from orchestrator.results.folder import remove_dead_temporaries
    child = os.fork()
    if child == 0:
        os._exit(0)
    try:
        deadline = time.monotonic() + 10.0
        while _running(child) and time.monotonic() < deadline:    # ended, not reaped: a zombie
            time.sleep(0.01)
        assert Path(f"/proc/{child}").exists() and not _running(child)
        temporary = tmp_path / f".track.{child}.tmp.png"
        temporary.write_bytes(b"half a figure")
        remove_dead_temporaries(tmp_path)
        assert not temporary.exists()
    finally:
        os.waitpid(child, 0)

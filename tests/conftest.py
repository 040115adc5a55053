"""Shared fixtures: the FMUs built once per test session into a temporary folder."""
from __future__ import annotations

import json
import os
import subprocess
import tempfile
from pathlib import Path

import pytest
from fmpy.fmi2 import FMU2Slave

from orchestrator.hosts.fmu_builder import build_all, compile_kernels
from orchestrator.cli import main


@pytest.fixture(scope="session", autouse=True)
def scratch_folders(tmp_path_factory):
    """The system's temporary folder inside pytest's own (hosts such as ecospy leave their
    unpacked SSPs behind), for this process and its children."""
    saved = os.environ.get("TMPDIR")
    os.environ["TMPDIR"] = str(tmp_path_factory.mktemp("tmp"))
    tempfile.tempdir = None
    yield
    if saved is None:
        os.environ.pop("TMPDIR")
    else:
        os.environ["TMPDIR"] = saved
    tempfile.tempdir = None


@pytest.fixture(scope="session", autouse=True)
def compiled_kernels():
    """The physics kernels compiled before the first test calls one: an entry keeps the mode
    of its first call (robofish.kernels), and the build would compile them later."""
    compile_kernels()


@pytest.fixture(scope="session", autouse=True)
def keep_fmu_libraries_loaded():
    """fmpy's freeInstance also unloads the FMU's library, which for pythonfmu 0.7.0
    binaries corrupts the heap of a process that goes on (PythonFMU issue #228): the
    tests run many FMUs in one process, so they free instances without unloading, as
    the master does (orchestrator/cosim/master.py, _shutdown)."""
    original = FMU2Slave.freeInstance
    FMU2Slave.freeInstance = lambda self: self.fmi2FreeInstance(self.component)
    yield
    FMU2Slave.freeInstance = original


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("build")
    build_all(out)
    return out


@pytest.fixture(scope="session")
def run_scenario(fmu_dir, tmp_path_factory):
    """run_scenario(name, *options) -> (exit code, run dir, summary) through the CLI, cached."""
    cache = {}

    def run(name, *options):
        key = (name, options)
        if key not in cache:
            out = tmp_path_factory.mktemp(name)
            code = main(["run", name, "--out", str(out), "--fmu-dir", str(fmu_dir), "--quiet", *options])
            summary = json.loads((out / "summary.json").read_text()) if (out / "summary.json").exists() else None
            cache[key] = (code, out, summary)
        return cache[key]
    return run


_EXIT = {}


def pytest_sessionfinish(session, exitstatus):
    _EXIT["status"] = int(exitstatus)


def pytest_unconfigure(config):
    """After pytest has printed its summary, end with its exit status and skip interpreter
    finalization, for the reason in orchestrator.cli.exit_without_finalizers: the FMU
    libraries this session kept loaded can abort the process in their destructors."""
    if "status" in _EXIT:
        from orchestrator.cli import exit_without_finalizers
        exit_without_finalizers(_EXIT["status"])


@pytest.fixture
def small_disk(tmp_path):
    """mount(size) -> a tmpfs of that size (root, as here and in CI), unmounted after."""
    mounted = []

    def mount(size: str) -> Path:
        folder = tmp_path / f"disk{len(mounted)}"
        folder.mkdir()
        subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)], check=True)
        mounted.append(folder)
        return folder
    yield mount
    for folder in mounted:
        subprocess.run(["umount", str(folder)], check=False)

"""Shared fixtures: the FMUs built once per test session into a temporary folder."""
from __future__ import annotations

import json

import pytest

from orchestrator.building import build_all
from orchestrator.cli import main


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

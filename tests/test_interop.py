"""The fish in other co-simulation tools: the SSP, fmpy.ssp, ecospy, libcosimpy and the
`ecos` program (a C++ host, through `orchestrator env`). No test here is skipped: a
host that cannot run makes its test fail with the host's error."""
from __future__ import annotations

import math
import subprocess
import sys
import zipfile

import numpy as np
import pandas as pd
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.ssp.ssd import read_ssd

from orchestrator.hosts import programs as hosts
from orchestrator.hosts.fmu_builder import SSP_NAME
from orchestrator.studies.interop import CASE, TRAJECTORY, crosscheck, orchestrator_run
from orchestrator.hosts.ssp import read_wiring, write_ssp
from orchestrator.cosim.system import fish_system
from robofish_interface import COMMUNICATION_STEPS, COMPONENTS

pytestmark = [pytest.mark.interop, pytest.mark.slow]

AGREEMENT = 1e-6
STOP, STEP = 10.0, 0.01


@pytest.fixture(scope="session")
def crosscheck_runs(fmu_dir, tmp_path_factory):
    runs = crosscheck(fish_system(), fmu_dir, STOP, STEP, workdir=tmp_path_factory.mktemp("interop"))
    return {(r.host, r.reference): r for r in runs}


def test_build_writes_a_valid_ssp_with_the_orchestrators_wiring(fmu_dir):
    ssp = fmu_dir / SSP_NAME
    ssd = read_ssd(str(ssp), validate=True)          # raises on any schema message
    kinds, connections = read_wiring(ssp)
    system = fish_system()
    assert kinds == system.kinds()
    assert connections == system.connections
    with zipfile.ZipFile(ssp) as archive:
        assert sorted(archive.namelist()) == sorted(["SystemStructure.ssd"] +
                                                    [f"resources/{k}.fmu" for k in kinds.values()])
        text = archive.read("SystemStructure.ssd").decode()
    for component in ssd.system.elements:
        kind = kinds[component.name]
        assert f'<osp:StepSizeHint value="{COMMUNICATION_STEPS[kind]!r}"' in text.split(
            f'name="{component.name}"', 1)[1].split("</ssd:Component>", 1)[0]
        typed = lambda value, kind: value or "" if kind == "String" else float(value)  # noqa: E731
        starts = {v.name: typed(v.start, v.type) for v in COMPONENTS[kind].of("parameter")}    # exact: the spec's
        (values,) = component.parameterBindings[0].parameterValues
        assert {p.name: typed(p.value, p.type) for p in values.parameters} == starts


def test_ssp_parameter_overrides_and_unknown_names(fmu_dir, tmp_path):
    ssp = write_ssp(fish_system(), fmu_dir, tmp_path / "case.ssp", parameters=CASE)
    values = {p.name: p.value for p in hosts.fmpy_parameter_set(ssp).parameters}
    assert values["controller.mode"] == "3"
    assert float(values["current.current_direction"]) == math.pi / 2
    with pytest.raises(ValueError, match="body.no_such_parameter"):
        write_ssp(fish_system(), fmu_dir, tmp_path / "bad.ssp", parameters={"body.no_such_parameter": 1.0})


@pytest.mark.parametrize("host", ["ecospy", "libcosimpy"])
def test_host_gives_the_orchestrators_jacobi_trajectory(crosscheck_runs, host):
    run = crosscheck_runs[(host, "Jacobi")]
    assert run.max_error <= AGREEMENT, run


def test_fmpy_ssp_gives_the_orchestrators_trajectory_started_as_it_starts(crosscheck_runs):
    """fmpy.ssp starts connectors at 0; with that start the orchestrator agrees, and the
    convention visibly matters in this case (a current acts from t = 0)."""
    assert crosscheck_runs[("fmpy.ssp", "Jacobi, inputs 0 at start")].max_error <= AGREEMENT
    assert crosscheck_runs[("fmpy.ssp", "Jacobi")].max_error > 1e-4


def test_libcosim_multirate_matches_the_orchestrators_multirate_jacobi(crosscheck_runs):
    """The shipped SSP's step-size hints: libcosim runs current 0.1 s, controller 0.02 s,
    propulsion and body 0.01 s, as the orchestrator does."""
    run = crosscheck_runs[("libcosimpy multi-rate", "Jacobi")]
    assert "current 0.1" in run.steps and run.max_error <= AGREEMENT


def test_ecos_program_runs_the_ssp_with_the_env_lines(fmu_dir, tmp_path):
    """The C++ `ecos` program, set up only by `orchestrator env`'s export lines, in a shell
    whose LD_LIBRARY_PATH and PYTHONPATH already name other folders (they are kept)."""
    write_ssp(fish_system(), fmu_dir, tmp_path / "fish.ssp",
                    steps={c.name: STEP for c in fish_system().components}, stop_time=2.0, parameters=CASE)
    env_lines = subprocess.run([sys.executable, "-m", "orchestrator.cli", "env"], capture_output=True,
                               text=True, check=True).stdout
    assert "export LD_PRELOAD=" in env_lines and "export PYTHONPATH=" in env_lines
    # the wheel's copy of ecos has no run bit
    script = (f'{env_lines}\ncp "${{LD_LIBRARY_PATH%%:*}}/ecos" ./ecos && chmod +x ./ecos\n'
              f'case ":$LD_LIBRARY_PATH:" in *":{tmp_path}:"*) ;; *) exit 9 ;; esac\n'      # kept, behind ours
              f'case ":$PYTHONPATH:" in *":{tmp_path}:"*) ;; *) exit 9 ;; esac\n'
              f'./ecos simulate --path fish.ssp --stepSize {STEP} --stopTime 2 --parameterSet default -l err\n')
    done = subprocess.run(["bash", "-c", script], cwd=tmp_path, capture_output=True, text=True, timeout=300,
                          env={"PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "LD_LIBRARY_PATH": str(tmp_path),
                               "PYTHONPATH": str(tmp_path), "TMPDIR": str(tmp_path)})
    assert done.returncode == 0, done.stderr + done.stdout
    table = pd.read_csv(tmp_path / "fish.csv", skipinitialspace=True)
    table.columns = [c.split("[")[0].replace("::", ".", 1) for c in table.columns]
    reference = orchestrator_run(fish_system(), fmu_dir, 2.0, {c.name: STEP for c in fish_system().components}, STEP)
    assert len(table) >= 200           # ecos adds up its time and may stop a step short of 2 s
    reference = reference.iloc[:len(table)]
    assert np.abs(table["time"].to_numpy() - reference["time"].to_numpy()).max() < 1e-9
    for name in TRAJECTORY:     # ecos writes 6 decimals
        assert np.abs(table[name].to_numpy() - reference[name].to_numpy()).max() <= 5.01e-7, name
    assert np.abs(reference["body.x"]).max() > 0.05          # the fish moved


@pytest.mark.parametrize("kind", sorted(COMMUNICATION_STEPS))
def test_each_fmu_alone_in_fmpy_keeps_finite_outputs(fmu_dir, kind):
    result = simulate_fmu(str(fmu_dir / f"{kind}.fmu"), stop_time=10.0)
    outputs = [n for n in result.dtype.names if n != "time"]
    assert result["time"][-1] == pytest.approx(10.0)
    assert outputs and all(np.isfinite(result[n]).all() for n in outputs)


@pytest.mark.parametrize("kind", sorted(COMMUNICATION_STEPS))
def test_each_fmu_alone_in_ecos_keeps_finite_outputs(fmu_dir, kind):
    from ecospy import EcosSimulation, EcosSimulationStructure

    outputs = [v.name for v in read_model_description(str(fmu_dir / f"{kind}.fmu")).modelVariables
               if v.causality == "output"]
    step = COMMUNICATION_STEPS[kind]
    with EcosSimulationStructure() as structure:
        structure.add_model("alone", str(fmu_dir / f"{kind}.fmu"))
        sim = EcosSimulation(structure=structure, step_size=step)
        try:
            assert sim.init()
            sim.step(int(round(10.0 / step)))
            assert sim.get_time() == pytest.approx(10.0)
            values = [sim.get_real(f"alone::{n}") for n in outputs]
            sim.terminate()
        finally:
            sim.free()
    assert all(math.isfinite(v) for v in values)


def test_the_interop_table_keys_its_two_fmpy_rows():
    from orchestrator.studies.interop import FMPY_KEY, HostRun, table
    errors = {n: 1e-3 for n in TRAJECTORY}
    runs = [HostRun("fmpy.ssp", "all 0.01", "Jacobi, inputs 0 at start", 1.0, errors),
            HostRun("fmpy.ssp", "all 0.01", "Jacobi", 0.0, errors),
            HostRun("ecospy", "all 0.01", "Jacobi", 1.0, errors)]
    assert table(runs).splitlines()[-1] == FMPY_KEY and "inputs start at 0" in FMPY_KEY
    assert FMPY_KEY not in table(runs[2:])

"""FishRobot.fmu, the whole fish as one FMU (orchestrator/hosts/container.py), against the
orchestrator at the container's steps: the same numbers; and what it exposes."""
from __future__ import annotations

import math

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description

from orchestrator.hosts.container import CONTAINER_STEP
from orchestrator.cosim.master import simulate
from orchestrator.cosim.plan import RunOptions
from orchestrator.scenario.files import Value, load_scenario
from orchestrator.cosim.system import fish_system

pytestmark = [pytest.mark.interop, pytest.mark.slow]


def test_the_container_exposes_the_scenario_inputs_parameters_and_the_fish(fmu_dir):
    md = read_model_description(str(fmu_dir / "FishRobot.fmu"))
    by_name = {v.name: v for v in md.modelVariables}
    assert {"frequency", "undulation_angle", "bias", "x_ref", "psi_ref"} <= {
        n for n, v in by_name.items() if v.causality == "input"}
    assert {"x", "psi", "u", "u_r", "tail_X", "tail_N", "control_heading"} <= {
        n for n, v in by_name.items() if v.causality == "output"}
    assert by_name["fishcontroller.mode"].causality == "parameter"
    assert by_name["fishcurrent.current_speed"].causality == "parameter"
    assert fmpy.validation.validate_fmu(str(fmu_dir / "FishRobot.fmu")) == []
    units = {n: v.unit for n, v in by_name.items() if v.type == "Real" and n != "time"}
    assert all(units.values()) and (units["fishbody.density"], units["undulation_angle"], units["tail_N"],
                                    units["control_path_target"]) == ("kg/m3", "rad", "N m", "1")


@pytest.mark.parametrize("mode, current", [(0, 0.0), (3, 0.2)])
def test_the_container_gives_the_orchestrators_numbers_at_its_steps(fmu_dir, tmp_path, mode, current):
    """Open loop in still water, and heading hold in a 0.2 m/s current: every FMU at
    0.01 s, the orchestrator's Gauss-Seidel order, 20 s. In still water the numbers are
    the same; in the current the container hands the current's initial value to the body
    during initialisation (the orchestrator sets connected inputs from the first step on),
    so the first propulsion step sees the body's relative velocity one step earlier: 2 mm
    after 20 s."""
    robot = fmpy.simulate_fmu(str(fmu_dir / "FishRobot.fmu"), stop_time=20.0, step_size=CONTAINER_STEP,
                              output_interval=0.1, start_values={
                                  "frequency": 1.0, "undulation_angle": math.radians(42.0),
                                  "fishcontroller.mode": mode, "fishcurrent.current_speed": current})
    path = tmp_path / "s.csv"
    path.write_text("# stop_time = 20\n# output_interval = 0.1\ntime [s],controller.frequency [Hz],"
                    "controller.undulation_angle [deg]\n0,1.0,42\n")
    steps = {c.name: CONTAINER_STEP for c in fish_system().components}
    options = RunOptions(steps=steps, parameters={"controller.mode": Value(mode, None, "test"),
                                                  "current.current_speed": Value(current, None, "test")})
    reference = simulate(fish_system(), load_scenario(path), fmu_dir, options).columns
    assert np.allclose(robot["time"], reference["time"], rtol=0.0, atol=1e-9)
    for name in ("x", "y", "z", "psi", "u", "v", "r"):
        difference = np.abs(robot[name] - reference[f"body.{name}"]).max()
        print(f"{name}: largest difference {difference:.3g}")
        assert difference <= (1e-12 if current == 0.0 else 5e-3), name
    assert robot["x"][-1] > 4.0                              # the fish swam


SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription version="1.0" name="robot"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription">
  <ssd:System name="root"><ssd:Elements>
    <ssd:Component name="fish" source="resources/FishRobot.fmu" type="application/x-fmu-sharedlibrary">
      <ssd:Connectors>{}</ssd:Connectors></ssd:Component>
  </ssd:Elements></ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="10"/>
</ssd:SystemStructureDescription>
"""


def test_the_container_runs_in_the_ecos_program_as_in_fmpy(fmu_dir, tmp_path):
    """The C++ host `ecos` (set up by `orchestrator env`) runs FishRobot.fmu alone; its
    track agrees with fmpy's to the 6 decimals ecos writes."""
    import subprocess
    import sys
    import zipfile

    import pandas as pd
    names = ("x", "u", "psi")
    with zipfile.ZipFile(tmp_path / "robot.ssp", "w") as ssp:
        ssp.writestr("SystemStructure.ssd", SSD.format("".join(
            f'<ssd:Connector name="{n}" kind="output"><ssc:Real/></ssd:Connector>' for n in names)))
        ssp.write(fmu_dir / "FishRobot.fmu", "resources/FishRobot.fmu")
    env_lines = subprocess.run([sys.executable, "-m", "orchestrator.cli", "env"], capture_output=True, text=True,
                               check=True).stdout
    script = (f'{env_lines}\ncp "${{LD_LIBRARY_PATH%%:*}}/ecos" ./ecos && chmod +x ./ecos\n'
              f'./ecos simulate --path robot.ssp --stepSize {CONTAINER_STEP} --stopTime 10 -l err\n')
    done = subprocess.run(["bash", "-c", script], cwd=tmp_path, capture_output=True, text=True, timeout=300,
                          env={"PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "TMPDIR": str(tmp_path)})
    assert done.returncode == 0, done.stderr + done.stdout
    table = pd.read_csv(tmp_path / "robot.csv", skipinitialspace=True)
    alone = fmpy.simulate_fmu(str(fmu_dir / "FishRobot.fmu"), stop_time=10.0, step_size=CONTAINER_STEP,
                              output_interval=CONTAINER_STEP)
    time = table[[c for c in table.columns if c.lower().startswith("time")][0]].to_numpy()
    for name in names:
        ecos = np.interp(alone["time"], time, table[f"fish::{name}[REAL]"].to_numpy())
        assert np.abs(ecos - alone[name]).max() <= 5.01e-7, name
    assert alone["x"][-1] > 1.0

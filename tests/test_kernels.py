"""The compiled physics kernels (robofish.jit): ahead of time, just in time and plain
Python give the same steps, and the build ships a current ahead-of-time module."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import zipfile

import numpy as np
import pytest

from orchestrator.hosts.fmu_builder import FMU_SRC, SCRIPTS

# One step of every FMU kernel from fixed, non-trivial inputs, printed as JSON.
PROBE = r"""
import json, math, sys
import numpy as np
from robofish import jit
from robofish.body import body_model, initial_state
from robofish.controller import Controller, ControllerSettings
from robofish.interface import body_step, propulsion_step
from robofish.parameters import Fish, Gait, Servo, Thrust, Water
from robofish.propulsor import propulsor

fish, water = Fish(), Water()
body = body_model(fish, water)
x = initial_state(np.array([1.0, -2.0, 0.5, 0.1, -0.2, 0.7]), np.array([0.3, 0.05, -0.02, 0.1, -0.05, 0.2]))
inputs = np.array([0.05, 0.01, 0.0, 0.0, 0.0, 0.002, 0.3, -0.2, 0.1, 0.01, 0.02, -0.03, 0.1, 0.3, 0.0,
                   0.02, -0.01, 0.003, 0.01, -0.002, 0.0004])
x1, body_out = x.copy(), np.empty(19)
body_step(x1, inputs, 0.02, 4, body.constants, body_out)
tail = propulsor(fish, water, Servo(), Gait(), Thrust())
z = np.array([0.4, 0.1, -0.05, 0.2, 0.1, 0.5, -0.3, 0.2, 0.1, 0.3, 0.2, 0.05, -0.1])
p_inputs = np.array([1.0, math.radians(42.0), 0.1, 0.35, 0.02, 0.0, 0.0, 0.0, 0.1])
z1, prop_out = z.copy(), np.empty(31)
propulsion_step(z1, p_inputs, p_inputs[3:] * 0.9, 0.01, 0.01, 5, tail.shape.scale_for(p_inputs[1]), tail.constants,
                prop_out)
law = Controller(4, ControllerSettings(), body)
out = law.step(1.0, 0.02, np.array([0.1, 0.2, 1.1, 0.05, -0.1, 0.3, 0.1, 0.0, 0.0, 0.01, 0.0, 0.02,
                                    0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.2, 0.0, -3.0]))
print(json.dumps({"mode": jit.MODE, "body": [*x1, *body_out], "propulsion": [*z1, *prop_out],
                  "controller": [*out, *law.integral]}))
"""


def probe(**env: str) -> dict:
    """The kernels' results in a fresh interpreter with `env` added."""
    done = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, check=True,
                          env={**os.environ, **env}, cwd=FMU_SRC)
    return json.loads(done.stdout)


@pytest.fixture(scope="module")
def results(fmu_dir) -> dict:
    """{mode: results}; the fmu_dir fixture has run the build, which compiles the module."""
    runs = [probe(), probe(ROBOFISH_AOT="0"), probe(ROBOFISH_JIT="0")]
    return {run["mode"]: run for run in runs}


def test_the_build_compiles_the_kernels_ahead_of_time_and_ships_them(fmu_dir, results):
    assert set(results) == {"aot", "jit", "python"}
    for fmu in (fmu_dir / f"{name}.fmu" for name in SCRIPTS):
        names = zipfile.ZipFile(fmu).namelist()
        package = next(n.split("/")[1] for n in names if n.startswith("resources/robofish_") and n.count("/") == 2)
        assert any(n.startswith(f"resources/{package}/_aot.") and n.endswith((".so", ".pyd")) for n in names), fmu
        assert f"resources/{package}/_aot.tag" in names


@pytest.mark.parametrize("part", ["body", "propulsion", "controller"])
@pytest.mark.parametrize("mode", ["jit", "python"])
def test_every_mode_computes_the_same_step(results, mode, part):
    reference = np.array(results["aot"][part])
    assert np.all(np.isfinite(reference)) and np.any(reference != 0.0)
    np.testing.assert_allclose(results[mode][part], reference, rtol=1e-12, atol=1e-15)


def test_a_module_built_from_other_sources_is_not_used(tmp_path):
    """A stale stamp makes the package fall back to just-in-time compilation."""
    package = tmp_path / "robofish"
    package.mkdir()
    for path in (FMU_SRC / "robofish").iterdir():
        if path.suffix in (".py", ".so", ".pyd", ".tag"):
            (package / path.name).write_bytes(path.read_bytes())
    (package / "body.py").write_text((package / "body.py").read_text() + "\n# changed\n")
    done = subprocess.run([sys.executable, "-c", "from robofish import jit; print(jit.MODE)"], cwd=tmp_path,
                          capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "jit"


def test_the_public_functions_take_strided_views():
    """A column of a 2-D array (as solve_ivp returns states) gives the same outputs as a copy:
    the compiled entries read only contiguous arrays, so the Python API converts."""
    sys.path.insert(0, str(FMU_SRC))
    from robofish.body import body_model, initial_state
    from robofish.interface import body_outputs
    from robofish.parameters import Fish, Water
    x = initial_state(np.array([1.0, 2.0, 0.5, 0.1, -0.2, 0.7]), np.array([0.3, 0.05, -0.02, 0.1, -0.05, 0.2]))
    states = np.column_stack((x, 2.0 * x))
    current = np.array([[0.1, 0.0], [0.3, 0.0], [0.0, 0.0]])
    assert body_outputs(states[:, 0], current[:, 0]) == body_outputs(x.copy(), np.array([0.1, 0.3, 0.0]))
    model = body_model(Fish(), Water())
    np.testing.assert_array_equal(model.derivative(states[:, 0], np.zeros(6), current[:, 0]),
                                  model.derivative(x.copy(), np.zeros(6), np.array([0.1, 0.3, 0.0])))

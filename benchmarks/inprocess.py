"""The co-simulation without FMI, for the benchmark only: the same FMU classes
(fmu_src/fish_*.py, plain Python objects) stepped in the same multi-rate Gauss-Seidel
order with the same wiring, values passed by attribute instead of fmi2SetReal,
fmi2DoStep and fmi2GetReal. Its time against `orchestrator run` is the FMI overhead."""
from __future__ import annotations

import importlib
import sys
import time

from orchestrator.hosts.fmu_builder import SCRIPTS
from orchestrator.paths import FMU_SRC
from orchestrator.cosim.plan import RunOptions, resolve_steps
from orchestrator.cosim.specs import resolve_without_fmus
from orchestrator.scenario.files import Scenario
from orchestrator.cosim.system import System
from orchestrator.scenario.units import convert


def run_in_process(system: System, scenario: Scenario, stop_time: float, steps: dict[str, float] | None = None,
                   parameters: dict | None = None) -> float:
    """Seconds to simulate `stop_time` of `scenario` in process at the scenario's steps (or
    `steps`); parameters (the scenario's, then `parameters`) are resolved as the master
    does, time series are held at their first row (the cost is the same)."""
    if str(FMU_SRC) not in sys.path:
        sys.path.insert(0, str(FMU_SRC))
    steps, base = resolve_steps(system, scenario, RunOptions(steps=steps or {}))
    instances, values = resolve_without_fmus(system, {**scenario.parameters, **(parameters or {})})
    for series in scenario.series:
        inst, _, var = series.target.partition(".")
        values[inst][var] = convert(series.origin, float(series.values[0]), series.unit,
                                    instances[inst].variables[var].unit)
    slaves = {}
    for comp in system.components:
        module = importlib.import_module(SCRIPTS[comp.fmu][:-3])
        slave = getattr(module, comp.fmu)(instance_name=comp.name, resources=str(FMU_SRC))
        for var, value in values[comp.name].items():
            setattr(slave, var, value)
        slave.exit_initialization_mode()
        slaves[comp.name] = slave
    links = {c.name: [] for c in system.components}
    for conn in system.connections:
        src_inst, _, src_var = conn.source.partition(".")
        dst_inst, _, dst_var = conn.target.partition(".")
        links[dst_inst].append((dst_var, slaves[src_inst], slaves[src_inst].vr_of[src_var]))
    plan = [(slaves[c.name], links[c.name], round(steps[c.name] / base), steps[c.name]) for c in system.components]
    n_ticks = round(stop_time / base)
    start = time.perf_counter()
    for k in range(n_ticks):
        for slave, inputs, ratio, h in plan:
            if k % ratio == 0:
                for dst, src, vr in inputs:
                    setattr(slave, dst, src.table.values[vr])
                slave.do_step(k * base, h)
    return time.perf_counter() - start

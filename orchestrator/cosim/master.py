"""The multi-rate co-simulation master: runs the system's FMUs with fmpy.

Algorithm (documented coupling):
- Every FMU has its own communication step h_i, an integer multiple R_i of the base
  step h (the smallest); anything else is refused at start-up. Time is t_k = k h from
  the integer tick k, never accumulated.
- At tick k the FMUs with k mod R_i = 0 step from t_k to t_k + h_i, in the system's
  order. Before stepping, an FMU's connected inputs are set from the outputs:
  Gauss-Seidel reads the latest outputs (those of FMUs already stepped at this tick
  included, a slow FMU's as soon as it has stepped); Jacobi reads the outputs
  published by the start of the tick, an FMU's outputs being published when its step
  ends (at t + h_i), as libcosim's fixed-step algorithm transfers them for nested
  rates. Between its steps a slow FMU's outputs are held (zero-order hold).
- Scenario inputs are sampled at each of the FMU's step starts: held between
  breakpoints, or linearly interpolated for `linear` columns.
- The last step of an FMU whose h_i does not divide the stop time is shortened.
- Outputs are recorded every output interval into a preallocated array.
The FMI lifecycle (instantiate, setup, initialise, step, terminate, free) is run in
one place and always ends with terminate and freeInstance, also on an error.
"""
from __future__ import annotations

import functools
import math
import re
import signal
import threading
import time
from time import perf_counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Callable

import numpy as np
from fmpy import read_model_description
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Error)
from fmpy.fmi1 import FMICallException, calloc, free

from . import saved_state
from .checks import check_range
from ..errors import RunError, UserError, suggest
from .fmi_calls import FmiCalls
from .fmu_cache import unpacked
from .result_rows import ResultRows
from ..hosts.guard import MARKER as GUARD_MARKER
from ..scenario.files import COUPLINGS, Scenario, Series, Value
from .system import System
from ..scenario.units import convert

if TYPE_CHECKING:
    import pandas as pd

STEP_TOLERANCE = 1e-9
FMI_WARNING = 1          # fmi2Status: 0 ok, 1 warning, 2 discard, 3 error, 4 fatal


@dataclass
class RunOptions:
    """Command-line choices applied on top of a scenario."""
    stop_time: float | None = None
    steps: dict[str, float] = field(default_factory=dict)
    parameters: dict[str, Value] = field(default_factory=dict)
    coupling: str | None = None
    output_interval: float | None = None
    zero_start: bool = False     # Jacobi: inputs read 0 until their source's first step ends (fmpy.ssp's start)
    save_state: tuple[float, Path] | None = None   # (t [s], file): write the run's state at t (saved_state.py)
    resume: Path | None = None   # a saved state to continue from
    spool: Path | None = None    # a folder for the result rows while the run runs (result_rows); None: memory


@dataclass
class RunResult:
    """What a run produced: the results (up to the last good step) as `columns`, name ->
    array, time first, and as the pandas table `frame` (built when first asked: the CLI's
    run path never imports pandas, 0.5 s), its status ('ok', 'failed' or 'interrupted'),
    the error if any, and timings. With RunOptions.spool the columns are memory maps of
    files there, gone after `discard()`."""
    columns: dict[str, np.ndarray]
    units: dict[str, str]
    status: str
    error: str | None
    steps: dict[str, float]
    base_step: float
    coupling: str
    stop_time: float
    load_time_s: float
    simulation_time_s: float
    do_steps: int
    parameters: dict[str, float]
    instance_time_s: dict[str, float] = field(default_factory=dict)   # set + doStep + get per FMU
    rows: ResultRows | None = None        # where the columns live (the master's runs)

    def discard(self) -> None:
        """Free the columns' spool files (RunOptions.spool), if any, and their memory maps."""
        if self.rows is not None:
            self.rows.discard()
            self.columns = {}

    @functools.cached_property
    def frame(self) -> pd.DataFrame:
        """The results as a pandas DataFrame (same columns)."""
        import pandas as pd
        return pd.DataFrame(self.columns)


def result_columns(times: np.ndarray, data: np.ndarray, names: list[str]) -> dict[str, np.ndarray]:
    """RunResult.columns: "time" [s] first, then column i of the rows `data` as `names[i]`."""
    return {"time": times, **{name: data[:, i] for i, name in enumerate(names)}}


def flat_parameters(values: dict[str, dict[str, float]]) -> dict[str, float]:
    """instance -> {variable: value} as {"instance.variable": value} (RunResult.parameters)."""
    return {f"{inst}.{name}": v for inst, vs in values.items() for name, v in vs.items()}


@dataclass
class _Instance:
    """One loaded FMU with its precomputed value references and buffers."""
    name: str
    md: object
    variables: dict
    step: float
    ratio: int
    slave: FMU2Slave | None = None
    messages: list[str] = field(default_factory=list)
    out_names: list[str] = field(default_factory=list)
    out_slice: slice = field(default_factory=lambda: slice(0, 0))
    in_vrs: list[int] = field(default_factory=list)
    in_sources: list[int] = field(default_factory=list)      # signal index of each connected input
    scheduled: list = field(default_factory=list)      # (series, variable) of each scheduled input
    schedule: Schedule | None = None                   # their values at each step
    initialized: bool = False
    busy: float = 0.0                                          # wall time in set + doStep + get [s]


def resolve_steps(system: System, scenario: Scenario, options: RunOptions) -> tuple[dict[str, float], float]:
    """Per-instance steps (defaults, then scenario, then command line) and the base step;
    UserError unless every step is a positive integer multiple of the smallest."""
    names = [c.name for c in system.components]
    steps = {c.name: c.step for c in system.components}
    for source in (scenario.steps, options.steps):
        for name, value in source.items():
            if name not in steps:
                raise UserError(f"step: unknown instance '{name}'{suggest(name, names)}; instances: {', '.join(names)}")
            seconds = value.value if isinstance(value, Value) else float(value)
            if not (math.isfinite(seconds) and seconds > 0.0):
                raise UserError(f"step.{name} must be a positive number of seconds, got {seconds!r}")
            steps[name] = seconds
    base = min(steps.values())
    for name, h in steps.items():
        ratio = h / base
        if abs(ratio - round(ratio)) > STEP_TOLERANCE * ratio:
            raise UserError(f"step sizes must be integer multiples of the smallest ({base:g} s): "
                            f"{name} has {h:g} s = {ratio:.4g} x {base:g} s")
    return steps, base


@dataclass(frozen=True)
class Timeline:
    """The integer tick grid of a run: every time in it is a count of base steps."""
    stop_time: float
    steps: dict[str, float]
    base: float
    n_ticks: int
    out_ratio: int         # output interval / base


def timeline(system: System, scenario: Scenario, options: RunOptions) -> Timeline:
    """Stop time, steps and output interval of a run (scenario, then options), checked."""
    stop_time = options.stop_time if options.stop_time is not None else scenario.stop_time
    if not (math.isfinite(stop_time) and stop_time > 0.0):
        raise UserError(f"stop time must be > 0 s, got {stop_time!r}")
    steps, base = resolve_steps(system, scenario, options)
    if stop_time / base > MAX_TICKS:
        raise UserError(f"the run would take {stop_time / base:.3g} steps of {base:g} s, more than the {MAX_TICKS:.0e} "
                        "a run may take: shorten the stop time or lengthen the smallest --step")
    grid = Timeline(stop_time, steps, base, _ticks(stop_time, base, "stop time"),
                    _ticks(options.output_interval or scenario.output_interval, base, "output interval"))
    rows = grid.n_ticks // grid.out_ratio + 2
    bound, where = ((MAX_ROWS, "holds in memory (about 1.4 GB)") if options.spool is None
                    else (MAX_SPOOLED_ROWS, "writes (about 14 GB on disk)"))
    if rows > bound:
        raise UserError(f"the run would keep {rows:.3g} rows of results, more than the {bound:.3g} a run {where}: "
                        "shorten the stop time or set a longer '# output_interval' in the scenario")
    return grid


MAX_TICKS = 1e9              # base steps a run may take (11 days at 1 ms; 'forever' otherwise)
MAX_ROWS = 2.5e6             # results rows a run keeps in memory (70 outputs: 1.4 GB; 3600 s at 0.05 s: 72 000)
MAX_SPOOLED_ROWS = 2.5e7     # rows a run spools to disk (RunOptions.spool; 1e6 s at 0.05 s: 2e7)


def _ticks(duration: float, base: float, what: str) -> int:
    """duration / base as an integer, or UserError."""
    n = duration / base
    if abs(n - round(n)) > STEP_TOLERANCE * max(1.0, n) or round(n) < 1:
        raise UserError(f"{what} ({duration:g} s) must be a positive integer multiple of the base step {base:g} s")
    return int(round(n))


def _logger(messages: list[str]):
    """An fmi2 logger callback that keeps the FMU's messages."""
    def log(env, instance, status, category, message):
        text = message.decode("utf-8", "replace") if message else ""
        messages.append(text)
    return fmi2CallbackLoggerTYPE(log)


def _load(system: System, fmu_dir: Path, swapped: dict[str, tuple[Path, str]] | None = None
          ) -> tuple[list[_Instance], dict[str, str]]:
    """Read each component's model description, from `fmu_dir` or, for an instance in
    `swapped`, from the FMU named there (its path and where it was named); UserError for a
    missing or corrupt FMU, or a swapped one whose variables do not fit the connections."""
    instances, paths = [], {}
    swapped = swapped or {}
    unknown = sorted(set(swapped) - {c.name for c in system.components})
    if unknown:
        raise UserError(f"{swapped[unknown[0]][1]}: fmu.{unknown[0]}: no such instance; instances: "
                        f"{', '.join(c.name for c in system.components)}")
    for comp in system.components:
        path, where = swapped.get(comp.name, (fmu_dir / f"{comp.fmu}.fmu", None))
        if not path.exists():
            raise UserError(f"{where + ': ' if where else ''}{path}: FMU not found"
                            + ("" if where else "; build the FMUs with 'python build.py'"))
        try:
            md = read_model_description(str(path))
        except Exception as error:          # fmpy raises bare Exception for a bad model description
            raise UserError(f"{path}: not a valid FMU ({error}); rebuild with 'python build.py --force'") from None
        missing = _missing_files(path, md)
        if missing:                          # loading it would crash the process (seen: a segfault)
            raise UserError(f"{path}: incomplete FMU, {missing} missing; rebuild with 'python build.py --force'")
        if where is not None:
            _check_fits(system, comp.name, md, f"{where}: {path.name}")
        instances.append(_Instance(comp.name, md, {v.name: v for v in md.modelVariables}, comp.step, 1))
        paths[comp.name] = str(path)
    return instances, paths


def _check_fits(system: System, name: str, md, what: str) -> None:
    """UserError naming every variable that instance `name`'s connections need and the
    FMU `md` lacks or has of another causality or type."""
    variables = {v.name: v for v in md.modelVariables}
    needed = ([(c.target.split(".", 1)[1], "input") for c in system.connections if c.target.startswith(name + ".")]
              + [(c.source.split(".", 1)[1], "output") for c in system.connections if c.source.startswith(name + ".")])
    problems = []
    for variable, causality in dict.fromkeys(needed):
        var = variables.get(variable)
        if var is None:
            problems.append(f"no {causality} {variable}")
        elif var.causality != causality or var.type != "Real":
            problems.append(f"{variable} is a {var.type} {var.causality}, not a Real {causality}")
    if problems:
        raise UserError(f"{what} does not fit instance {name}: {'; '.join(problems)}")


def _missing_files(path: Path, md) -> str | None:
    """What a co-simulation FMU from pythonfmu needs and `path` lacks: this platform's binary
    (and, behind the FMI guard, pythonfmu's library), and for a Python FMU the module it
    loads (resources/slavemodule.txt and the script)."""
    import platform
    import zipfile
    folder = {"Linux": "linux64", "Windows": "win64", "Darwin": "darwin64"}.get(platform.system(), "linux64")
    binary = f"binaries/{folder}/{md.coSimulation.modelIdentifier}{'.dll' if folder == 'win64' else '.so' if folder == 'linux64' else '.dylib'}"
    with zipfile.ZipFile(path) as archive:
        names = set(archive.namelist())
        if binary not in names:
            return binary
        if GUARD_MARKER in names and folder == "linux64":
            inner = archive.read(GUARD_MARKER).decode().strip()
            if inner not in names:
                return inner
        if "PythonFMU" in (md.generationTool or ""):
            if "resources/slavemodule.txt" not in names:
                return "resources/slavemodule.txt"
            module = archive.read("resources/slavemodule.txt").decode().strip()
            if f"resources/{module}.py" not in names:
                return f"resources/{module}.py"
    return None


def _variable(instances: dict[str, _Instance], target: str, what: str):
    """(instance, variable) of 'instance.variable', or UserError with a suggestion."""
    inst_name, _, var_name = target.partition(".")
    if inst_name not in instances:
        raise UserError(f"{what}: unknown instance '{inst_name}'{suggest(inst_name, instances)}; "
                        f"instances: {', '.join(instances)}")
    inst = instances[inst_name]
    if var_name not in inst.variables:
        settable = [n for n, v in inst.variables.items() if v.causality in ("parameter", "input")]
        raise UserError(f"{what}: {inst_name} has no variable '{var_name}'{suggest(var_name, settable)}")
    return inst, inst.variables[var_name]


def resolve_parameters(instances: dict[str, _Instance], parameters: dict[str, Value],
                       driven: dict[str, str]) -> tuple[dict[str, dict[str, float]], dict[str, dict[str, str]]]:
    """(instance -> {variable: SI value}, instance -> {variable: where it was set}) for
    parameters and input start values, checked against their ranges (checks.py)."""
    resolved: dict[str, dict[str, float]] = {name: {} for name in instances}
    origins: dict[str, dict[str, str]] = {name: {} for name in instances}
    for target, value in parameters.items():
        inst_name, _, var_name = target.partition(".")
        if inst_name == "*":
            hits = [i for i in instances.values() if var_name in i.variables]
            if not hits:
                raise UserError(f"{value.origin}: no instance has a variable '{var_name}'")
            targets = [f"{i.name}.{var_name}" for i in hits]
        else:
            targets = [target]
        for full in targets:
            inst, var = _variable(instances, full, value.origin)
            if var.causality not in ("parameter", "input"):
                raise UserError(f"{value.origin}: {full} is an {var.causality}, it cannot be set")
            if full in driven:
                raise UserError(f"{value.origin}: {full} is driven by {driven[full]}, it cannot be set")
            if (var.type == "String") != isinstance(value.value, str):
                raise UserError(f"{value.origin}: {full} is a {var.type}, got {value.value!r}")
            if var.type == "String":
                resolved[inst.name][var.name] = value.value
                origins[inst.name][var.name] = value.origin
                continue
            number = convert(f"{value.origin}: {full}", value.value, value.unit, var.unit)
            if var.type == "Integer":
                if number != int(number):
                    raise UserError(f"{value.origin}: {full} is an integer, got {number:g}")
            check_range(var, number, f"{value.origin}: {full}")
            resolved[inst.name][var.name] = number
            origins[inst.name][var.name] = value.origin
    return resolved, origins


def driven_series(scenario: Scenario, options: RunOptions) -> list[Series]:
    """The scenario's input columns, less those the options set to a value (--set on an
    input a column drives replaces the column: the value holds from t = 0)."""
    def overridden(target: str) -> bool:
        return target in options.parameters or f"*.{target.split('.', 1)[1]}" in options.parameters
    return [s for s in scenario.series if not overridden(s.target)]


class Schedule:
    """Scenario columns at an FMU's step starts [SI], one column per (series, variable):
    row j is step j of `count`. Made BLOCK rows at a time when asked for (a whole run's
    table would grow with its stop time: 400 MB a column at 1e6 s and 0.02 s); the values
    are checked against the variables' ranges when the schedule is made."""
    BLOCK = 65536

    def __init__(self, columns: list[tuple[Series, object]], step: float, count: int) -> None:
        self.columns = []
        for series, var in columns:
            values = np.array([convert(series.origin + f": {series.target}", v, series.unit, var.unit)
                               for v in series.values])
            for value, line in zip(values, series.lines):
                check_range(var, float(value), f"{line}: column {series.target}")
            self.columns.append((series, values, float(var.start) if var.start is not None else 0.0))
        self.step, self.count = step, count
        self.first, self.table = 0, np.empty((0, len(columns)))

    def __getitem__(self, j: int) -> np.ndarray:
        if not 0 <= j - self.first < len(self.table):
            self.first = j - j % self.BLOCK
            self.table = self.rows(self.first, min(self.first + self.BLOCK, self.count))
        return self.table[j - self.first]

    def rows(self, start: int, stop: int) -> np.ndarray:
        """Rows start ... stop - 1 as a [step, column] array."""
        times = np.arange(start, stop) * self.step
        out = np.empty((len(times), len(self.columns)))
        for c, (series, values, before) in enumerate(self.columns):
            if series.linear:
                held = np.interp(times, series.times, values)
            else:
                held = values[np.clip(np.searchsorted(series.times, times, side="right") - 1, 0, None)]
            out[:, c] = np.where(times < series.times[0] - STEP_TOLERANCE, before, held)
        return out


class _StepPlan:
    """What the stepping loop needs of one FMU, bound once: its cffi calls (fmi_calls.py)
    with the outputs written straight into the signal vector, the sources of its
    connected inputs, its scheduled inputs, its ratio and step."""
    __slots__ = ("inst", "ratio", "h", "calls", "sources", "n_conn", "n_in", "connected_view", "scheduled_view",
                 "schedule", "held", "held_at", "held_values")

    def __init__(self, inst: _Instance, in_vrs: list[int], signal: np.ndarray, base: float) -> None:
        self.inst, self.ratio, self.h = inst, inst.ratio, inst.ratio * base
        out_vrs = [inst.variables[n].valueReference for n in inst.out_names]
        self.calls = FmiCalls(inst.slave.dll._name, inst.slave.component, in_vrs, signal[inst.out_slice], out_vrs)
        self.sources = np.array(inst.in_sources, dtype=np.intp)
        self.n_conn = len(inst.in_sources)
        self.n_in = len(in_vrs)
        self.connected_view = self.calls.inputs[:self.n_conn]
        self.scheduled_view = self.calls.inputs[self.n_conn:]
        self.schedule = inst.schedule                  # [step, input]
        self.held = False                              # scheduled inputs held at values of the caller's
        self.held_at = np.zeros(0, dtype=np.intp)      # (orchestrator.cosim.stepping): their places, their values
        self.held_values = np.zeros(0)


class CoSimulation:
    """One run's FMUs in its stages: made (the FMUs' model descriptions read, parameters
    resolved and checked, the signal vector laid out, connections and scenario columns
    bound: nothing instantiated), `start`ed (instantiated, parameters set, initialised,
    the initial outputs read), stepped one base tick at a time (`tick`), `close`d
    (terminated and freed, whatever state they are in). `simulate` runs it to the stop
    time; orchestrator.cosim.stepping lets a caller step it."""

    def __init__(self, system: System, scenario: Scenario, fmu_dir: Path, options: RunOptions) -> None:
        self.system, self.options = system, options
        self.coupling = options.coupling or scenario.coupling
        if self.coupling not in COUPLINGS:
            raise UserError(f"coupling must be one of {', '.join(COUPLINGS)}, got '{self.coupling}'")
        if options.zero_start and self.coupling != "jacobi":
            raise UserError("a zero start (fmpy.ssp's convention) exists only with Jacobi coupling")
        self.grid = grid = timeline(system, scenario, options)
        self.instance_list, self.paths = _load(system, Path(fmu_dir), scenario.fmus)
        self.instances = instances = {i.name: i for i in self.instance_list}
        for inst in self.instance_list:
            inst.step = grid.steps[inst.name]
            inst.ratio = int(round(inst.step / grid.base))
        self.driven = driven = system.driven_inputs()
        self.values, self.origins = resolve_parameters(instances, {**scenario.parameters, **options.parameters},
                                                       driven)
        # signal vector: every output of every instance, in system order
        self.columns, self.units, offset = [], {"time": "s"}, 0
        for inst in self.instance_list:
            inst.out_names = [v.name for v in inst.md.modelVariables if v.causality == "output"]
            inst.out_slice = slice(offset, offset + len(inst.out_names))
            offset += len(inst.out_names)
            for n in inst.out_names:
                self.columns.append(f"{inst.name}.{n}")
                self.units[f"{inst.name}.{n}"] = inst.variables[n].unit or "1"
        self.index = index = {name: i for i, name in enumerate(self.columns)}
        for conn in system.connections:
            inst, var = _variable(instances, conn.target, "system connection")
            if conn.source not in index:
                raise UserError(f"system connection: {conn.source} is not an output")
            inst.in_vrs.append(var.valueReference)
            inst.in_sources.append(index[conn.source])
        self.scheduled_vrs: dict[str, list[int]] = {name: [] for name in instances}
        for series in driven_series(scenario, options):
            inst, var = _variable(instances, series.target, series.origin)
            if var.causality != "input":
                raise UserError(f"{series.origin}: column {series.target} is an {var.causality}; "
                                "only inputs can vary in time (set parameters in a '# name = value' line)")
            if series.target in driven:
                raise UserError(f"{series.origin}: column {series.target} is driven by {driven[series.target]}")
            inst.scheduled.append((series, var))
            self.scheduled_vrs[inst.name].append(var.valueReference)
        for inst in self.instance_list:
            if inst.scheduled:
                inst.schedule = Schedule(inst.scheduled, inst.step, math.ceil(grid.n_ticks / inst.ratio))
        self.signal = np.zeros(len(self.columns))       # every FMU's latest outputs
        self.published = np.zeros(len(self.columns))    # Jacobi: the outputs of the steps that have ended
        self.jacobi = self.coupling == "jacobi"
        self.plan: list[_StepPlan] = []
        self.do_steps = 0

    @property
    def visible(self) -> np.ndarray:
        """The outputs as the FMUs' inputs see them between ticks: the published ones
        (Jacobi) or the latest (Gauss-Seidel)."""
        return self.published if self.jacobi else self.signal

    def start(self) -> None:
        """Instantiate every FMU, set its parameters and first scheduled inputs, initialise
        it and read its initial outputs into the signal vector."""
        for inst in self.instance_list:
            inst.slave = FMU2Slave(guid=inst.md.guid, unzipDirectory=str(unpacked(self.paths[inst.name])),
                                   modelIdentifier=inst.md.coSimulation.modelIdentifier, instanceName=inst.name)
            callbacks = fmi2CallbackFunctions()
            callbacks.logger = _logger(inst.messages)
            callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            inst.slave.instantiate(callbacks=callbacks, loggingOn=True)   # else errors are not logged
            inst.slave.setupExperiment(startTime=0.0, stopTime=self.grid.stop_time)
            inst.slave.enterInitializationMode()
            inst.initialized = True
            values = self.values[inst.name]
            reals = {n: v for n, v in values.items() if inst.variables[n].type == "Real"}
            ints = {n: v for n, v in values.items() if inst.variables[n].type == "Integer"}
            first = dict(zip(self.scheduled_vrs[inst.name], inst.schedule[0])) if inst.schedule else {}
            if reals or first:
                inst.slave.setReal([inst.variables[n].valueReference for n in reals] + list(first),
                                   list(reals.values()) + list(first.values()))
            if ints:
                inst.slave.setInteger([inst.variables[n].valueReference for n in ints], [int(v) for v in ints.values()])
            texts = {n: v for n, v in values.items() if inst.variables[n].type == "String"}
            if texts:
                inst.slave.setString([inst.variables[n].valueReference for n in texts], list(texts.values()))
            _initialise(inst, self.origins[inst.name])
        self.plan = [_StepPlan(inst, inst.in_vrs + self.scheduled_vrs[inst.name], self.signal, self.grid.base)
                     for inst in self.instance_list]
        for step in self.plan:                       # the initial outputs, into signal
            if step.calls.get_outputs() > FMI_WARNING:
                raise RunError(_failure(step.inst, 0.0, "fmi2GetReal"))
        if not self.options.zero_start:
            np.copyto(self.published, self.signal)

    def tick(self, k: int) -> None:
        """Base tick k: every FMU due at it steps from k h (module docstring), its inputs set
        from the outputs and its scenario columns (or the values `hold` put in their place);
        Jacobi then publishes the outputs of the steps that end. RunError naming the FMU
        whose call fails."""
        base, n_ticks = self.grid.base, self.grid.n_ticks
        t = k * base
        source = self.published if self.jacobi else self.signal
        warning = FMI_WARNING
        for step in self.plan:
            if k % step.ratio:
                continue
            started = perf_counter()
            calls = step.calls
            if step.n_conn:
                source.take(step.sources, out=step.connected_view)
            if step.schedule is not None:
                step.scheduled_view[:] = step.schedule[k // step.ratio]
                if step.held:
                    step.scheduled_view[step.held_at] = step.held_values
            if step.n_in and calls.set_inputs() > warning:
                raise RunError(_failure(step.inst, t, "fmi2SetReal"))
            h = step.h if k + step.ratio <= n_ticks else (n_ticks - k) * base    # the last may be short
            if calls.do_step(t, h, 1) > warning:
                raise RunError(_failure(step.inst, t, "fmi2DoStep"))
            self.do_steps += 1
            if calls.get_outputs() > warning:        # into signal[inst.out_slice]
                raise RunError(_failure(step.inst, t, "fmi2GetReal"))
            step.inst.busy += perf_counter() - started
        if self.jacobi:
            for inst in self.instance_list:
                if (k + 1) % inst.ratio == 0 or k + 1 == n_ticks:
                    self.published[inst.out_slice] = self.signal[inst.out_slice]

    def check_finite(self, t: float) -> None:
        """RunError naming the first output that is not finite at t [s]."""
        if not np.isfinite(self.signal).all():
            bad = self.columns[int(np.argmin(np.isfinite(self.signal)))]
            raise RunError(f"{bad} is not finite at t = {t:g} s")

    def close(self) -> None:
        """Terminate and free every instantiated FMU (_shutdown)."""
        _shutdown(self.instance_list)


def simulate(system: System, scenario: Scenario, fmu_dir: Path, options: RunOptions | None = None,
             progress: Callable[[int, int], None] | None = None) -> RunResult:
    """Run `scenario` on `system`'s FMUs from `fmu_dir`; see the module docstring."""
    options = options or RunOptions()
    load_start = time.perf_counter()
    sim = CoSimulation(system, scenario, fmu_dir, options)
    grid, instance_list = sim.grid, sim.instance_list
    base, n_ticks, out_ratio = grid.base, grid.n_ticks, grid.out_ratio
    results = ResultRows(sim.columns, options.spool)
    status, error = "ok", None
    sim_start = load_start
    stop = _InterruptFlag()
    try:
        sim.start()
        first_tick, save_at, print_of = _saved_state_plan(options, instance_list, system, grid.steps, sim.coupling,
                                                          sim.values, base, n_ticks, sim.signal, sim.published)
        results.append(first_tick * base, sim.signal)
        sim_start = time.perf_counter()
        source = sim.visible
        for k in range(first_tick, n_ticks):
            if stop.requested:
                raise KeyboardInterrupt
            sim.tick(k)
            if (k + 1) % out_ratio == 0 or k + 1 == n_ticks:
                sim.check_finite((k + 1) * base)
                results.append((k + 1) * base, source)
            if k + 1 == save_at:
                saved_state.write(options.save_state[1], save_at, base, print_of(save_at),
                                  {i.name: i.slave for i in instance_list}, sim.signal, sim.published)
            if progress is not None and k % 1000 == 0:
                progress(k, n_ticks)
        results.store()
    except RunError as failure:
        status, error = "failed", str(failure)
    except KeyboardInterrupt:
        status, error = "interrupted", stop.reason()
    except UserError:                       # a saved state that does not fit: nothing ran
        results.discard()
        raise
    except OSError as failure:              # the result rows could not be stored (a full disk)
        status, error = "failed", f"cannot store the result rows in {options.spool}: {failure.strerror or failure}"
    except Exception as failure:            # an fmpy call that raised: name the instance
        if not any(i.initialized for i in instance_list):
            results.discard()
            raise
        status, error = "failed", f"{failure}; FMU messages: {_messages(instance_list)}"
    finally:
        stop.restore()
        sim_end = time.perf_counter()
        sim.close()
    if status == "failed" and results.count == 0:
        results.discard()
        raise RunError(error)
    return RunResult(columns=results.columns(), rows=results, units=sim.units,
                     status=status, error=error, steps=grid.steps, base_step=base,
                     coupling=sim.coupling, stop_time=grid.stop_time, load_time_s=sim_start - load_start,
                     simulation_time_s=sim_end - sim_start, do_steps=sim.do_steps,
                     parameters=flat_parameters(sim.values),
                     instance_time_s={i.name: i.busy for i in instance_list})


def _saved_state_plan(options: RunOptions, instance_list, system: System, steps, coupling: str, values, base: float,
                      n_ticks: int, signal: np.ndarray, published: np.ndarray):
    """(first tick, tick to save at or None, fingerprint of a tick) of a run with
    --resume / --save-state (saved_state.py); a resumed run's FMUs and signals are set from
    its file here."""
    schedules = {i.name: (i.schedule, i.ratio) for i in instance_list}

    def print_of(tick: int) -> str:
        return saved_state.fingerprint(system.kinds(), steps, coupling, values, schedules, tick)
    save_at = (saved_state.save_tick(options.save_state[0], base, [i.ratio for i in instance_list], n_ticks)
               if options.save_state else None)
    first = 0
    if options.resume is not None:
        document = saved_state.read(options.resume)
        first = saved_state.restore(document, options.resume, print_of(int(document["tick"])),
                                    {i.name: i.slave for i in instance_list}, signal, published)
        if first >= n_ticks:
            raise UserError(f"--resume: {options.resume} was saved at t = {first * base:g} s, at or after this "
                            f"run's stop time {n_ticks * base:g} s")
    if save_at is not None and save_at <= first:
        raise UserError(f"--save-state: t = {save_at * base:g} s is before the resumed state's {first * base:g} s")
    return first, save_at, print_of


class _InterruptFlag:
    """Ctrl-C (SIGINT) and SIGTERM as a flag the stepping loop checks between steps, so that
    a stopped run still writes what it simulated: a KeyboardInterrupt raised inside an
    FMU's Python code would make pythonfmu report fmi2Fatal and leave the FMU unusable.
    Installed only in the main thread (signals are delivered there)."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.requested: int | None = None         # the signal received
        self.previous: dict = {}
        if threading.current_thread() is threading.main_thread():
            self.previous = {s: signal.signal(s, self._handle) for s in self.SIGNALS}

    def _handle(self, signum, frame) -> None:
        self.requested = signum

    def reason(self) -> str:
        """Why the run stopped, for its summary."""
        if self.requested == signal.SIGTERM:
            return "terminated by SIGTERM"
        return "interrupted by the user (Ctrl-C)"

    def restore(self) -> None:
        for signum, handler in self.previous.items():
            signal.signal(signum, handler)
        self.previous = {}


def _call(inst: _Instance, what: str, t: float, fn) -> None:
    """Call an fmpy function, turning its exception into a RunError with the FMU's messages."""
    try:
        fn()
    except Exception as error:
        raise RunError(f"{inst.name}: {what} failed at t = {t:g} s: {_one_line(inst.messages) or error}") from None


def _initialise(inst: _Instance, origins: dict[str, str]) -> None:
    """fmi2ExitInitializationMode; the FMU's refusal of its settings (fmi2Error) as a
    UserError led by where the parameter it names was set, any other failure a RunError."""
    try:
        inst.slave.exitInitializationMode()
    except FMICallException as error:
        detail = _one_line(inst.messages) or str(error)
        if error.status != fmi2Error:
            raise RunError(f"{inst.name}: exitInitializationMode failed: {detail}") from None
        named = [name for name in origins if re.search(rf"\b{name}\b", detail)]
        where = origins[named[0]] if named else ", ".join(sorted(set(origins.values()))) or "the defaults"
        raise UserError(f"{where}: {detail}") from None


def _one_line(messages: list[str]) -> str:
    """The last FMU messages folded into one line."""
    return " ".join("; ".join(messages[-3:]).split())


def _failure(inst: _Instance, t: float, call: str) -> str:
    detail = _one_line(inst.messages) or "no message"
    return f"{inst.name}: {call} from t = {t:g} s failed: {detail}"


def _messages(instances: list[_Instance]) -> str:
    return " ".join("; ".join(f"{i.name}: {m}" for i in instances for m in i.messages[-2:]).split()) or "none"


def _shutdown(instances: list[_Instance]) -> None:
    """terminate and fmi2FreeInstance every instantiated FMU, whatever state it is in.

    The FMU's shared library stays loaded (fmpy's freeInstance would also unload it):
    unloading a pythonfmu 0.7.0 binary while the interpreter lives on corrupts the heap
    now and then ('corrupted double-linked list', seen here; PythonFMU issue #228, and
    FMPy issue #147 for the workaround). A loaded library costs a few hundred kB."""
    for inst in instances:
        if inst.slave is None:
            continue
        try:
            if inst.initialized:
                inst.slave.terminate()
        except Exception:
            pass                    # a failed FMU may refuse terminate; it is freed below all the same
        try:
            inst.slave.fmi2FreeInstance(inst.slave.component)
        except Exception:
            pass
        inst.slave = None

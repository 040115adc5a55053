"""A run's plan, made from the scenario, the system and the command line before any FMU
is touched, the same for the co-simulation master and the monolithic reference: the
integer tick grid (stop time, each instance's step as a multiple of the base step,
the output interval, the bounds on a run's size), the parameters resolved to SI and
checked against their ranges, and the scenario's input columns as schedules at each
instance's step starts."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import UserError, suggest
from ..scenario.files import Scenario, Series, Value
from ..scenario.units import convert
from .checks import check_range
from .system import System


STEP_TOLERANCE = 1e-9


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


def variable_of(instances: dict, target: str, what: str):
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


def resolve_parameters(instances: dict, parameters: dict[str, Value],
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
            inst, var = variable_of(instances, full, value.origin)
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


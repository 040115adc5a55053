"""Shared FMI adapter for the four RoboFish FMUs (shipped inside each FMU).

An FMU class registers the variables that `robofish.interface` lists for it, builds
its physics from the parameter values in `setup` (called at exitInitializationMode)
and advances in `advance`. Parameter records from `robofish.parameters` register
themselves with their units and ranges, so an FMU cannot drift from the library.

Errors: a parameter out of its range is logged with its name and raised at
exitInitializationMode (pythonfmu then returns fmi2Fatal); an invalid input, an
arithmetic error or an output that turns NaN or infinite during a step is logged and
the step returns fmi2Discard.
"""
from __future__ import annotations

import functools
import math
import operator
from typing import Any, Callable, Iterable

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from robofish.interface import COMMUNICATION_STEPS, EXTRA_PARAMETERS, RECORDS
from robofish.parameters import flatten, unflatten

VERSION = "0.1.0"


class FishFmu(Fmi2Slave):
    """Base of the RoboFish FMUs: variable registration, metadata, error handling."""

    author = "RoboFish developers"
    license = "MIT"
    version = VERSION
    copyright = "RoboFish developers"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0,
                                                    step_size=COMMUNICATION_STEPS[type(self).__name__])

    # --- registration -------------------------------------------------------------
    def declare(self, inputs: Iterable[tuple[str, float, str]], outputs: Iterable[tuple[str, str]]) -> None:
        """Register this FMU's records and extra parameters, then `inputs` and `outputs`."""
        kind = type(self).__name__
        for cls in RECORDS[kind]:
            for name, value, meta in flatten(cls()):
                self.parameter(name, value, f"{meta['doc']} [{meta['unit']}]")
        for name, start, description in EXTRA_PARAMETERS[kind]:
            self.parameter(name, start, description)
        for name, start, description in inputs:
            setattr(self, name, float(start))
            self.register_variable(Real(name, causality=Fmi2Causality.input, description=description))
        self.output_names = tuple(name for name, _ in outputs)
        self.output_values = [0.0] * len(self.output_names)   # the outputs, in this order (`publish`)
        for i, (name, description) in enumerate(outputs):
            self.register_variable(Real(name, causality=Fmi2Causality.output, description=description,
                                        getter=lambda i=i: self.output_values[i]))
        self.real_names = {vr: var.name for vr, var in self.vars.items() if isinstance(var, Real)}
        self.output_key = [vr for vr, var in self.vars.items() if var.causality == Fmi2Causality.output]
        self.real_name_lists: dict[tuple[int, ...], tuple[str, ...]] = {}
        self.set_key: list[int] | None = None         # the last set_real's value references, their names
        self.set_names: tuple[str, ...] = ()
        self.get_key: list[int] | None = None         # the last get_real's value references, its reader
        self.get_reader: Callable[[], list[float]] = list

    def parameter(self, name: str, start: float, description: str) -> None:
        """A fixed Real parameter (set before initialisation)."""
        setattr(self, name, float(start))
        self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed, description=description))

    def integer_parameter(self, name: str, start: int, description: str) -> None:
        """A fixed Integer parameter."""
        setattr(self, name, int(start))
        self.register_variable(Integer(name, causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed, description=description))

    def record(self, cls: type) -> Any:
        """The parameter record of type `cls` built from the current parameter values."""
        return unflatten(cls, {name: getattr(self, name) for name, _, _ in flatten(cls())})

    def values(self, names: tuple[str, ...]) -> np.ndarray:
        """The current values of the variables `names` (a tuple) as an array."""
        return np.array(_fetcher(names)(self), dtype=float)

    def publish(self, values: list[float]) -> None:
        """Set every output, in the order of `declare`, as the list `output_values` (the
        outputs are no attributes: one list is what get_real serves); ValueError naming
        the first output that is not finite (the outputs are set all the same, for the
        host to see)."""
        self.output_values = values if type(values) is list else list(values)
        if not math.isfinite(sum(values)):      # a NaN or an infinity makes the sum so (an overflow too)
            name = next((n for n, v in zip(self.output_names, values) if not math.isfinite(v)), None)
            if name is not None:
                raise ValueError(f"output {name} is not finite")

    # --- fast variable access (pythonfmu's loops cost about 1 us a variable) --------------
    # A host asks for the same value references every step: the last call's list is kept
    # and compared, and the outputs in their own order are one list copy.
    def get_real(self, vrs: list[int]) -> list[float]:
        if vrs != self.get_key:
            self.get_key, self.get_reader = list(vrs), self._reader(vrs)
        return self.get_reader()

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        if vrs != self.set_key:
            self.set_key, self.set_names = list(vrs), self._real_names_of(vrs)
        self.__dict__.update(zip(self.set_names, values))

    def _reader(self, vrs: list[int]) -> Callable[[], list[float]]:
        """A function returning the values of the Real variables `vrs` as a list."""
        if vrs == self.output_key:
            return lambda: self.output_values.copy()
        self._real_names_of(vrs)            # TypeError for a variable that is not Real
        getters = [self.vars[vr].getter for vr in vrs]
        return lambda: [get() for get in getters]

    def _real_names_of(self, vrs: list[int]) -> tuple[str, ...]:
        """Names of the Real variables `vrs` (cached); TypeError naming the first that is
        not Real."""
        key = tuple(vrs)
        names = self.real_name_lists.get(key)
        if names is None:
            names = self.real_name_lists[key] = tuple(self._real_name(vr) for vr in key)
        return names

    def _real_name(self, vr: int) -> str:
        """Attribute name of the Real variable with value reference `vr`; TypeError else."""
        if vr not in self.real_names:
            raise TypeError(f"Variable with valueReference={vr} is not of type Real!")
        return self.real_names[vr]

    def check_positive(self, name: str) -> None:
        """ValueError unless parameter `name` is a positive number of seconds."""
        value = getattr(self, name)
        if not value > 0.0:
            raise ValueError(f"parameter {name} must be > 0 s, got {value!r}")

    # --- lifecycle ----------------------------------------------------------------
    def exit_initialization_mode(self) -> None:
        try:
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                self.setup()
        except (ValueError, ArithmeticError) as error:
            self.log(f"{self.instance_name}: {error} at initialisation (check the parameters and start values)",
                     Fmi2Status.error)
            raise

    def do_step(self, current_time: float, step_size: float) -> bool:
        # No np.errstate here (2.5 us a step): the compiled kernels do not touch numpy's
        # error state, and a step that overflows ends in the output check of `publish`.
        try:
            self.advance(current_time, step_size)
        except ArithmeticError as error:
            self.log(f"{self.instance_name}: step to t = {current_time + step_size:g} s failed: {error} "
                     "(state not finite)", Fmi2Status.error)
            return False
        except ValueError as error:
            self.log(f"{self.instance_name}: {error} at t = {current_time + step_size:g} s", Fmi2Status.error)
            return False
        return True

    def setup(self) -> None:
        """Build the physics from the parameters (override); raise ValueError if invalid."""

    def advance(self, current_time: float, step_size: float) -> None:
        """Advance the model over one communication step (override)."""
        raise NotImplementedError


@functools.lru_cache(maxsize=None)
def _fetcher(names: tuple[str, ...]) -> Callable[[Any], tuple]:
    """A function of an object that fetches the attributes `names` as a tuple, in one call."""
    if len(names) == 1:
        return lambda obj: (getattr(obj, names[0]),)
    return operator.attrgetter(*names)

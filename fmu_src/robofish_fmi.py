"""Shared FMI adapter for the four RoboFish FMUs (shipped inside each FMU).

An FMU class lists its variables with `parameters`, `inputs` and `outputs`, builds
its physics from the parameter values in `setup` (called at exitInitializationMode)
and advances in `advance`. Parameter records from `robofish.parameters` register
themselves with their units and ranges, so an FMU cannot drift from the library.

Errors: a parameter out of its range is logged with its name and raised at
exitInitializationMode (pythonfmu then returns fmi2Fatal); an invalid input, an
arithmetic error or an output that turns NaN or infinite during a step is logged and
the step returns fmi2Discard.
"""
from __future__ import annotations

import math
from typing import Any, Iterable

import numpy as np

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from robofish.parameters import flatten, unflatten

VERSION = "0.1.0"

# SNAME names (paper Table I) shared by the FMUs: (name, description, unit).
FORCES = [("X", "surge force", "N"), ("Y", "sway force", "N"), ("Z", "heave force", "N"),
          ("K", "roll moment", "N m"), ("M", "pitch moment", "N m"), ("N", "yaw moment", "N m")]
ETA = [("x", "north position", "m"), ("y", "east position", "m"), ("z", "depth (down)", "m"),
       ("phi", "roll angle", "rad"), ("theta", "pitch angle", "rad"), ("psi", "yaw angle, (-pi, pi]", "rad")]
NU = [("u", "surge velocity", "m/s"), ("v", "sway velocity", "m/s"), ("w", "heave velocity", "m/s"),
      ("p", "roll rate", "rad/s"), ("q", "pitch rate", "rad/s"), ("r", "yaw rate", "rad/s")]


class FishFmu(Fmi2Slave):
    """Base of the RoboFish FMUs: variable registration, metadata, error handling."""

    author = "RoboFish developers"
    license = "MIT"
    version = VERSION
    copyright = "RoboFish developers"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.01)
        self._records: list[type] = []

    # --- registration -------------------------------------------------------------
    def record_parameters(self, *records: type) -> None:
        """Register every field of the parameter records as a fixed parameter."""
        for cls in records:
            self._records.append(cls)
            for name, value, meta in flatten(cls()):
                self.parameter(name, value, f"{meta['doc']} [{meta['unit']}]")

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

    def inputs(self, table: Iterable[tuple[str, float, str]]) -> None:
        """Real inputs from rows (name, start, description with unit)."""
        for name, start, description in table:
            setattr(self, name, float(start))
            self.register_variable(Real(name, causality=Fmi2Causality.input, description=description))

    def outputs(self, table: Iterable[tuple[str, str]]) -> None:
        """Real outputs from rows (name, description with unit), starting at 0."""
        for name, description in table:
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.output, description=description))

    def record(self, cls: type) -> Any:
        """The parameter record of type `cls` built from the current parameter values."""
        return unflatten(cls, {name: getattr(self, name) for name, _, _ in flatten(cls())})

    # --- lifecycle ----------------------------------------------------------------
    def exit_initialization_mode(self) -> None:
        try:
            self.setup()
        except ValueError as error:
            self.log(f"{self.instance_name}: {error}", Fmi2Status.error)
            raise

    def do_step(self, current_time: float, step_size: float) -> bool:
        t_end = current_time + step_size
        try:
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                self.advance(current_time, step_size)
        except (ArithmeticError, ValueError) as error:
            self.log(f"{self.instance_name}: step to t = {t_end:g} s failed: {error} (state not finite)"
                     if isinstance(error, ArithmeticError) else f"{self.instance_name}: {error}", Fmi2Status.error)
            return False
        bad = [name for name, value in self.output_values() if not math.isfinite(value)]
        if bad:
            self.log(f"{self.instance_name}: output {bad[0]} is not finite at t = {t_end:g} s", Fmi2Status.error)
            return False
        return True

    def output_values(self) -> list[tuple[str, float]]:
        """(name, value) of every output."""
        return [(v.name, getattr(self, v.name)) for v in self.vars.values() if v.causality == Fmi2Causality.output]

    def setup(self) -> None:
        """Build the physics from the parameters (override); raise ValueError if invalid."""

    def advance(self, current_time: float, step_size: float) -> None:
        """Advance the model over one communication step (override)."""
        raise NotImplementedError

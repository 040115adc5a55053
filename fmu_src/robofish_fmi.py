"""Shared FMI adapter for the four RoboFish FMUs (shipped inside each FMU).

An FMU class names its spec (robofish_interface: its variables, records, step and model)
and registers exactly its variables, with their units and ranges in the model
description; it builds its model from the variables' values in `setup` (called at
exitInitializationMode) and advances it in `advance`. A sampled component's FMU
(`SampledFmu`) is its spec alone. The Real variables live in one table, each an
attribute by name (robofish_reals), which the FMI guard reads and writes in C.

Errors (FMI status semantics; the FMI guard, fmu_src/guard, turns the worst status
logged during a call into the call's status): nothing a host or a user can cause raises
(pythonfmu would make it fmi2Fatal). A parameter or input out of its range at
exitInitializationMode (the spec's one wording, Component.refusal), an input that is
invalid during a step, a variable set that is
not of the call's type, an output or a fixed parameter set after initialisation: one
message of status error naming the instance, variable, value and rule (fmi2Error). An
arithmetic error or an output that turns NaN or infinite during a step: a message of
status discard, and the step returns fmi2Discard (the host may retry a smaller step
from a saved state).

FMU state (canGetAndSetFMUstate, canSerializeFMUstate): pythonfmu's snapshot holds the
registered variables only; each FMU names in STATE the attributes (dotted paths) of its
model that stepping changes (its state arrays, the body velocity it extrapolates from,
the random generator), and the snapshot carries copies of them as JSON-ready lists under
their last name, so that a run continued from a restored state repeats the original bit
for bit. The physics built at initialisation from the (fixed) parameters is rebuilt if
the instance has none yet.
"""
from __future__ import annotations

import functools
import math
from typing import Any, Iterable

import numpy as np
from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from robofish.integrators import substeps
from robofish.kernels import record_view
from robofish_interface import Component, Variable
from robofish_reals import RealTable, Slot

VERSION = "0.1.0"


class FishFmu(Fmi2Slave):
    """Base of the RoboFish FMUs: variable registration, metadata, error handling."""

    author = "RoboFish developers"
    license = "MIT"
    version = VERSION
    copyright = "RoboFish developers"

    SPEC: Component      # the component this FMU is (robofish_interface)

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=self.SPEC.step)
        self.initialised = False          # set once `setup` has built the physics

    # --- registration -------------------------------------------------------------
    def declare(self, variables: Iterable[Variable]) -> None:
        """Register `variables` in their order (value references follow it), each Real one an
        element of the RealTable `table` (robofish_reals: its attribute a Slot, the values
        served by the guard in C where it can), the others attributes holding their start
        values; the table given to the guard if it offers its handshake now."""
        self.declared = tuple(variables)
        if self.vars:
            raise TypeError(f"{type(self).__name__}: declare registers every variable, from value reference 0")
        self.table = RealTable([v.causality if v.type == "Real" else "other" for v in self.declared])
        for vr, var in enumerate(self.declared):
            if var.type == "Real":
                _install_slot(type(self), var.name, vr)
            if var.causality == "output":
                self.register_variable(_scalar(var, causality=Fmi2Causality.output,
                                               getter=functools.partial(_slot_value, self.table.values, vr)))
                continue
            setattr(self, var.name, var.start if var.type == "String" else TYPES[var.type][1](var.start))
            fixed = {"variability": Fmi2Variability.fixed} if var.causality == "parameter" else {}
            self.register_variable(_scalar(var, causality=Fmi2Causality[var.causality], **fixed))
        self.output_names = tuple(v.name for v in self.declared if v.causality == "output")
        self.output_slots = _slots([vr for vr, v in enumerate(self.declared) if v.causality == "output"])
        self.input_names = tuple(v.name for v in self.declared if v.causality == "input")
        self.input_checks = tuple((vr, *var.closed_range(), var) for vr, var in enumerate(self.declared)
                                  if var.causality == "input" and (var.min is not None or var.max is not None))
        self.vr_of = {var.name: vr for vr, var in enumerate(self.declared)}
        self.output_view: np.ndarray | None = None    # `output_array`'s view of the table, if it gave one
        self.substeps_of: dict[float, int] = {}       # `substeps`, by step size
        self.slots_of: dict[tuple[str, ...], np.ndarray | slice] = {}     # `slots`, by names
        self.last_names: tuple[str, ...] | None = None
        self.last_slots: np.ndarray | slice = slice(0, 0)
        self.set_key: list[int] | None = None         # the last set_real's value references, their slots
        self.set_slots: np.ndarray | slice = slice(0, 0)
        self.set_initialised = False                  # and whether the FMU was initialised then
        self.get_key: list[int] | None = None         # the last get_real's value references, their slots
        self.get_slots: np.ndarray | slice = slice(0, 0)
        self.table.claim(self.resources, self.do_step, self.log_queue)

    def settings(self) -> dict[str, Any]:
        """The current values of the parameters and inputs by name (what the spec's `build`
        and `refusal` take)."""
        return {v.name: getattr(self, v.name) for v in self.declared if v.causality != "output"}

    def values(self, names: tuple[str, ...]) -> np.ndarray:
        """The current values of the Real variables `names` (a tuple) as a new array."""
        return self.table.values[self.slots(names)].copy()

    def slots(self, names: tuple[str, ...]) -> np.ndarray | slice:
        """Where the Real variables `names` (a tuple) are in `table.values` (`_slots`); the
        last tuple asked for is known by identity (a step asks for the same one each time,
        and hashing a tuple of names costs more than the copy)."""
        if names is not self.last_names:
            found = self.slots_of.get(names)
            if found is None:
                found = self.slots_of[names] = _slots([self.vr_of[name] for name in names])
            self.last_names, self.last_slots = names, found
        return self.last_slots

    def record_of(self, names: tuple[str, ...], dtype: np.dtype) -> tuple[np.ndarray, np.recarray]:
        """(an array for the variables `names`, the same memory viewed as one record of
        `dtype`: robofish.kernels.record_view); `fill` refreshes the array."""
        values, record = record_view(dtype)
        if len(values) != len(names):
            raise ValueError(f"{len(names)} variables do not fill a record of {len(values)} numbers")
        return values, record

    def fill(self, names: tuple[str, ...], out: np.ndarray) -> None:
        """The current values of the Real variables `names` into the array `out`."""
        out[:] = self.table.values[self.slots(names)]

    def substeps(self, step_size: float) -> int:
        """RK4 sub-steps of at most the parameter max_substep in a step of `step_size` [s]
        (robofish.integrators.substeps), kept by step size: the parameter is fixed."""
        found = self.substeps_of.get(step_size)
        if found is None:
            found = self.substeps_of[step_size] = substeps(step_size, self.max_substep)
        return found

    def output_array(self) -> np.ndarray:
        """An array of the outputs in their order, for a model to write into and `publish`:
        where they follow one another, a view of the table's own elements (what the model
        writes is what the guard serves, and publishing it copies nothing)."""
        outputs = self.table.values[self.output_slots]
        if isinstance(self.output_slots, slice):
            self.output_view = outputs
        return outputs

    def publish(self, values: list[float] | np.ndarray) -> None:
        """Set every output, in the order of `declare`, from `values` (a list, or an array
        such as `output_array`); FloatingPointError naming the first output that is not
        finite (the outputs are set all the same, for the host to see)."""
        if values is not self.output_view:      # else the model wrote them there
            self.table.values[self.output_slots] = values
        listed = values.tolist() if isinstance(values, np.ndarray) else values
        if not math.isfinite(sum(listed)):      # a NaN or an infinity makes the sum so (an overflow too)
            name = next((n for n, v in zip(self.output_names, listed) if not math.isfinite(v)), None)
            if name is not None:
                raise FloatingPointError(f"output {name} is not finite")

    # --- variable access in Python (where the guard does not serve it in C) --------------
    # A host asks for the same value references every step: the last call's list is kept
    # and compared, with where its values are in the table.
    def get_real(self, vrs: list[int]) -> list[float]:
        if vrs != self.get_key:
            if self._refused("fmi2GetReal", vrs, Real):
                return [math.nan] * len(vrs)
            self.get_key, self.get_slots = list(vrs), _slots(vrs)
        return self.table.values[self.get_slots].tolist()

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        if vrs != self.set_key or self.set_initialised is not self.initialised:
            if self._refused("fmi2SetReal", vrs, Real, values):
                return
            self.set_key, self.set_slots = list(vrs), _slots(vrs)
            self.set_initialised = self.initialised
        self.table.values[self.set_slots] = values

    # pythonfmu's getters and setters of the other types, checked the same way
    def get_integer(self, vrs: list[int]) -> list[int]:
        return [0] * len(vrs) if self._refused("fmi2GetInteger", vrs, Integer) else super().get_integer(vrs)

    def get_boolean(self, vrs: list[int]) -> list[bool]:
        return [False] * len(vrs) if self._refused("fmi2GetBoolean", vrs, Boolean) else super().get_boolean(vrs)

    def get_string(self, vrs: list[int]) -> list[str]:
        return [""] * len(vrs) if self._refused("fmi2GetString", vrs, String) else super().get_string(vrs)

    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        if not self._refused("fmi2SetInteger", vrs, Integer, values):
            super().set_integer(vrs, values)

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        if not self._refused("fmi2SetBoolean", vrs, Boolean, values):
            super().set_boolean(vrs, values)

    def set_string(self, vrs: list[int], values: list[str]) -> None:
        if not self._refused("fmi2SetString", vrs, String, values):
            super().set_string(vrs, values)

    def _refused(self, call: str, vrs: list[int], kind: type, values: list | None = None) -> bool:
        """True, and the reason logged as an error, if `call` may not read (`values` None)
        or set the variables `vrs` (`_access_problem`)."""
        problem = self._access_problem(call, vrs, kind, values)
        if problem:
            self.log(problem, Fmi2Status.error)
        return problem is not None

    def _access_problem(self, call: str, vrs: list[int], kind: type, values: list | None = None) -> str | None:
        """Why `call` may not read (`values` None) or set the variables `vrs`, None if it may:
        a value reference unknown, a variable of another type than `kind`, an output set,
        a fixed parameter set after initialisation."""
        for i, vr in enumerate(vrs):
            var = self.vars.get(vr)
            shown = "" if values is None else f" to {values[i]!r}"
            if var is None:
                return f"{self.instance_name}: {call}: no variable has value reference {vr}"
            if not isinstance(var, kind):
                return (f"{self.instance_name}: {call}{shown}: variable {var.name} is of type "
                        f"{type(var).__name__}, not {kind.__name__}")
            if values is None:
                continue
            if var.causality == Fmi2Causality.output:
                return f"{self.instance_name}: {call}{shown}: variable {var.name} is an output and cannot be set"
            if var.variability == Fmi2Variability.fixed and self.initialised:
                return (f"{self.instance_name}: {call}{shown}: parameter {var.name} is fixed: set it before "
                        "fmi2ExitInitializationMode")
        return None

    def check_inputs(self) -> None:
        """ValueError for the first input outside its range (the commands: frequency,
        undulation angle, the pectoral fins' incidences; Variable.closed_range)."""
        values = self.table.values
        for vr, lo, hi, var in self.input_checks:
            if not lo <= values[vr] <= hi:
                raise ValueError(var.refusal(getattr(self, var.name)))

    # --- lifecycle ----------------------------------------------------------------
    def exit_initialization_mode(self) -> None:
        try:
            problem = self.SPEC.refusal(self.settings())
            if problem:
                raise ValueError(problem)
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                self.setup()
            self.initialised = True
        except (ValueError, ArithmeticError) as error:
            self.log(f"{self.instance_name}: {error} at initialisation (check the parameters and start values)",
                     Fmi2Status.error)

    def do_step(self, current_time: float, step_size: float) -> bool:
        # No np.errstate here (2.5 us a step): the compiled kernels do not touch numpy's
        # error state, and a step that overflows ends in the output check of `publish`.
        try:
            self.advance(current_time, step_size)
        except ArithmeticError as error:
            self.log(f"{self.instance_name}: step to t = {current_time + step_size:g} s failed: {error} "
                     "(state not finite)", Fmi2Status.discard)
            return False
        except ValueError as error:
            self.log(f"{self.instance_name}: {error} at t = {current_time + step_size:g} s", Fmi2Status.error)
            return False
        return True

    # --- FMU state --------------------------------------------------------------
    STATE: tuple[str, ...] = ()      # attributes (dotted paths) that stepping changes (module docstring)

    def _get_fmu_state(self) -> dict[str, Any]:
        snapshot = super()._get_fmu_state()
        model = {"output_values": self.table.values[self.output_slots].tolist()}
        if self.initialised:
            model.update({_key(path): _snapshot(_attribute(self, path)) for path in self.STATE})
        snapshot[MODEL_STATE] = model
        return snapshot

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        state = dict(state)
        model = state.pop(MODEL_STATE, {})
        super()._set_fmu_state(state)
        if len(model) > 1 and not self.initialised:                   # a state of an initialised FMU
            self.setup()
            self.initialised = True
        if "output_values" in model:
            self.table.values[self.output_slots] = model["output_values"]
        for path in self.STATE if len(model) > 1 else ():
            _assign(self, path, _restored(model[_key(path)], _attribute(self, path)))

    def setup(self) -> None:
        """Build the physics from the parameters (override); raise ValueError if invalid."""

    def advance(self, current_time: float, step_size: float) -> None:
        """Advance the model over one communication step (override)."""
        raise NotImplementedError


class SampledFmu(FishFmu):
    """The FMU of a sampled component (robofish_interface.Component.sampled): its model
    built from the variables' values, its outputs before the first step published, each
    step's outputs those of the model's `step` for the inputs."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.declare(self.SPEC.variables)

    def setup(self) -> None:
        self.law = self.SPEC.build(self.settings())
        self.publish(self.law.outputs_before)

    def advance(self, current_time: float, step_size: float) -> None:
        self.publish(self.law.step(current_time, step_size, self.values(self.input_names)))


MODEL_STATE = "__robofish_model_state__"


def _scalar(var: Variable, **kwargs: Any):
    """pythonfmu's variable of `var`'s type, its model description entry carrying the
    unit (Real only: FMI 2.0 gives an Integer none) and the range."""
    scalar = TYPES[var.type][0](var.name, description=var.description, **kwargs)
    scalar.extra = {"unit": var.unit} if var.type == "Real" and var.unit else {}
    for key, bound in (("min", var.min), ("max", var.max)):
        if bound is not None:
            scalar.extra[key] = repr(float(bound)) if var.type == "Real" else str(int(bound))
    return scalar


class _Attributes:
    """A pythonfmu variable that writes the attributes `extra` on its type element
    (pythonfmu 0.7.0 writes no unit, min or max)."""
    extra: dict[str, str]      # set by `_scalar`

    def to_xml(self):
        node = super().to_xml()
        node[0].attrib.update(self.extra)
        return node


# FMI type -> (its variable class, named as pythonfmu's for the messages; its value type)
TYPES = {name: (type(name, (_Attributes, base), {}), cast)
         for name, base, cast in (("Real", Real, float), ("Integer", Integer, int), ("String", String, str))}


def _key(path: str) -> str:
    """The name an attribute's copy has in the snapshot: the last of its dotted path."""
    return path.rsplit(".", 1)[-1]


def _attribute(obj: Any, path: str) -> Any:
    """obj.a.b for the dotted path 'a.b'."""
    return functools.reduce(getattr, path.split("."), obj)


def _assign(obj: Any, path: str, value: Any) -> None:
    """obj.a.b = value for the dotted path 'a.b'."""
    *parents, name = path.split(".")
    setattr(functools.reduce(getattr, parents, obj), name, value)


def _snapshot(value: Any) -> Any:
    """A JSON-ready copy of an attribute's value: arrays as lists, a numpy Generator as its
    bit generator's state, numbers as they are."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.random.Generator):
        return value.bit_generator.state
    return value


def _restored(value: Any, current: Any) -> Any:
    """The attribute value of a snapshot, of the kind `current` is (`_snapshot` reversed)."""
    if isinstance(current, np.ndarray):
        return np.array(value, dtype=current.dtype)
    if isinstance(current, np.random.Generator):
        generator = np.random.default_rng()
        generator.bit_generator.state = value
        return generator
    return value


def _slots(vrs: list[int]) -> np.ndarray | slice:
    """An index of `table.values` for the value references `vrs`: a slice when they follow
    one another (a view, and the cheapest copy), else an index array."""
    if vrs and vrs == list(range(vrs[0], vrs[0] + len(vrs))):
        return slice(vrs[0], vrs[0] + len(vrs))
    return np.array(vrs, dtype=np.intp)


def _slot_value(values: np.ndarray, vr: int) -> float:
    """pythonfmu's getter of an output: its element of `values` as a Python float."""
    return float(values[vr])


def _install_slot(cls: type, name: str, vr: int) -> None:
    """Make the attribute `name` of the FMU class `cls` the Slot of value reference `vr`
    (once per class); TypeError if the name is taken by something else of the class."""
    present = getattr(cls, name, None)
    if isinstance(present, Slot) and present.vr == vr:
        return
    if present is not None:
        raise TypeError(f"{cls.__name__}: variable {name} would hide the attribute {cls.__name__}.{name}")
    setattr(cls, name, Slot(vr))

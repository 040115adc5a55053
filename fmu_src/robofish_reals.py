"""An FMU's Real variables in one float64 array, which the FMI guard reads and writes in C.

Every Real variable (parameter, input, output) lives in `RealTable.values` at its value
reference; its attribute on the FMU object (`Slot`) reads and writes that element, so
the model code keeps using names. The kinds array says what each element is (KINDS).
With the guard in front (fmu_src/guard/fmi2_guard.c), fmi2SetReal of inputs (and of
parameters before initialisation) and fmi2GetReal of any Real variable copy values in C
without entering Python: a step costs one Python call (fmi2DoStep) instead of three.
Whatever the guard does not serve itself (another type, an unknown value reference, an
output set, a fixed parameter set after initialisation) goes the Python way as before,
so values, statuses and messages are the same with and without it.

The handshake: while pythonfmu makes the Python object, the guard offers to take the
arrays by setting `handshake_key(module)` in `sys` to True (module: the module pythonfmu
loads the FMU's class from, named in resources/slavemodule.txt, unique per FMU);
`RealTable.claim` answers with (address of the values, address of the kinds, count, the
object's do_step, its log queue), which the guard reads and removes. The arrays are never
replaced (only written in place), so the addresses stay valid for the object's life; the
guard forgets them when pythonfmu frees or resets it. With do_step and the log queue the
guard steps the object itself (one Python call, not pythonfmu's three: its method looked
up by name, its log queue read through attribute names, its C++ exception guard) and
passes the messages logged during the step on as pythonfmu would. (No ctypes: a
standalone FMU's runtime has no libffi.)
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

# The kinds of element, as the guard's REAL_* (fmi2_guard.c): not a Real variable, a
# fixed parameter, an input, an output.
KINDS = {"other": 0, "parameter": 1, "input": 2, "output": 3}
LAYOUT = 2      # the answer's layout, part of the key: a guard expecting another is not answered


def handshake_key(module: str) -> str:
    """The name in `sys` under which the guard of the FMU whose entry module is `module`
    offers its handshake."""
    return f"_robofish_reals_v{LAYOUT}_{module}"


class RealTable:
    """The values and kinds of an FMU's variables, indexed by value reference (`count`
    of them); non-Real elements stay 0 and are never read."""

    def __init__(self, kinds: list[str]) -> None:
        self.values = np.zeros(len(kinds))
        self.kinds = np.array([KINDS[k] for k in kinds], dtype=np.uint8)

    def claim(self, resources: str, step, messages: list) -> bool:
        """Give the arrays, the FMU's `step` (do_step(t, h) -> bool) and `messages` (the list
        its log appends to) to the guard offering its handshake now for the FMU whose
        resources folder is `resources` (True), or leave them to the Python way (False:
        no guard, or not now)."""
        try:
            module = (Path(resources) / "slavemodule.txt").read_text().strip() if resources else ""
        except OSError:
            return False
        key = handshake_key(module)
        if sys.__dict__.get(key) is not True:
            return False
        setattr(sys, key, (_address(self.values), _address(self.kinds), len(self.values), step, messages))
        return True


def _address(array: np.ndarray) -> int:
    """Where the data of `array` starts in memory."""
    return array.__array_interface__["data"][0]


class Slot:
    """The attribute of a Real variable: its element of the object's `table.values`, as a
    Python float (as pythonfmu's setters would have stored it)."""

    def __init__(self, vr: int) -> None:
        self.vr = vr

    def __get__(self, obj, owner=None):
        return self if obj is None else float(obj.table.values[self.vr])

    def __set__(self, obj, value) -> None:
        obj.table.values[self.vr] = value

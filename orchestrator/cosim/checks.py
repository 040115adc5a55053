"""Range checks of a run's settings before any step, against the FMUs' model
descriptions: a value below a variable's `min` or above its `max` (written at build
time from the parameter records' ranges, orchestrator.hosts.fmu_builder) is one line naming the
file line or option that set it, and exit code 2. What a model description cannot say
(an open bound such as a length > 0, a rule across parameters) the FMU checks itself at
fmi2ExitInitializationMode, and the master relays its error the same way; the master
imports no physics to check."""
from __future__ import annotations

import math

from ..errors import UserError


def check_range(var, value: float, where: str) -> None:
    """UserError if `value` [SI] is not finite or outside the min and max of `var` (an
    fmpy ScalarVariable or one like it), `where` naming its origin and the variable."""
    unit = f" {var.unit}" if var.unit and var.unit != "1" else ""
    if not math.isfinite(value):
        raise UserError(f"{where} must be a finite number, got {value}")
    low = None if var.min is None else float(var.min)
    high = None if var.max is None else float(var.max)
    if low is not None and value < low:
        raise UserError(f"{where} = {value:.10g}{unit} is below its minimum {low:.10g}{unit}")
    if high is not None and value > high:
        raise UserError(f"{where} = {value:.10g}{unit} is above its maximum {high:.10g}{unit}")

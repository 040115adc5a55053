"""Physical-range checks of a run's settings before any FMU is loaded, with the same
rules as the FMUs (the parameter records of robofish.parameters): a user sees one
line naming the file line or option that set the value, and exit code 2."""
from __future__ import annotations

import math
import re

from robofish.controller import MODES
from robofish.interface import EXTRA_PARAMETERS, RECORDS
from robofish.parameters import flatten, unflatten

from .errors import UserError

NAMED = re.compile(r"parameter (\w+)")
# inputs with a physical range: name -> (low, high (excluded), the range in words, SI unit)
INPUT_LIMITS = {"frequency": (0.0, math.inf, ">= 0 Hz", "Hz"),
                "undulation_angle": (0.0, math.pi / 2, "in [0, 90) deg, i.e. [0, pi/2) rad", "rad")}


def check_parameters(kinds: dict[str, str], values: dict[str, dict[str, float]],
                     origins: dict[str, dict[str, str]]) -> None:
    """UserError for the first parameter of any instance outside its physical range."""
    for inst, kind in kinds.items():
        given, where = values.get(inst, {}), origins.get(inst, {})

        def fail(name: str, message: str) -> None:
            raise UserError(f"{where.get(name, 'default')}: {inst}.{message}")

        for cls in RECORDS.get(kind, ()):
            fields = {n: given.get(n, v) for n, v, _ in flatten(cls())}
            try:
                unflatten(cls, fields)
            except ValueError as error:
                named = NAMED.search(str(error))
                name = named.group(1) if named else next(iter(fields))
                fail(name, str(error).replace("parameter ", "", 1))
        for name, _, _ in EXTRA_PARAMETERS.get(kind, []):
            if name in given and not given[name] > 0.0:
                fail(name, f"{name} must be > 0 s, got {given[name]:g}")
        if kind == "FishController" and "mode" in given and int(given["mode"]) not in MODES:
            fail("mode", f"mode must be one of {', '.join(f'{k} ({v})' for k, v in MODES.items())}, "
                         f"got {int(given['mode'])}")


def check_input(name: str, value: float, where: str) -> None:
    """UserError if an input with a physical range (INPUT_LIMITS) gets a value outside it."""
    if name in INPUT_LIMITS:
        low, high, what, unit = INPUT_LIMITS[name]
        if not low <= value < high:
            raise UserError(f"{where}: {name} must be {what}, got {value:.6g} {unit}")

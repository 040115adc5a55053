"""Waypoint files of the path mode (controller mode 5): a CSV named by a scenario's
`# waypoints = survey.csv` line (relative to the scenario), one waypoint a row:

    north [m],east [m],depth [m],speed [m/s]
    0,0,1,0.3
    20,0,1,

`north` and `east` are required, `depth` and `speed` optional (a column may be left
out, a cell empty); units may be any that convert (`[cm]`, `[kn]`). The waypoints
reach the controller FMU as its String parameter `waypoints`
(robofish.controller.format_waypoints); the tail has no depth actuator, so a depth
is recorded but not followed.
"""
from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np

from robofish.controller import WAYPOINT_FIELDS, format_waypoints

from ..errors import UserError
from .units import convert, split_name_unit

UNITS = {"north": "m", "east": "m", "depth": "m", "speed": "m/s"}
MAX_WAYPOINTS = 10_000


def read_waypoints(path: Path) -> np.ndarray:
    """The rows of WAYPOINT_FIELDS [SI] of a waypoint file, NaN where not given; UserError
    naming the file and line of the first problem."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise UserError(f"{path}: no such waypoint file") from None
    except (IsADirectoryError, UnicodeDecodeError, OSError) as error:
        raise UserError(f"{path}: cannot read the waypoint file ({getattr(error, 'strerror', None) or error})") from None
    lines = [(n, line) for n, line in enumerate(text.splitlines(), start=1) if line.strip() and not line.startswith("#")]
    if not lines:
        raise UserError(f"{path}: no waypoints (a header 'north [m],east [m]' and one row a waypoint)")
    (header_line, header), rows = lines[0], lines[1:]
    columns = []
    for cell in next(csv.reader(io.StringIO(header), skipinitialspace=True)):
        try:
            name, unit = split_name_unit(cell)
        except UserError as error:
            raise UserError(f"{path}:{header_line}: {error}") from None
        if name not in UNITS or name in (c for c, _ in columns):
            raise UserError(f"{path}:{header_line}: column '{name}' is not one of {', '.join(UNITS)} "
                            "(each at most once)")
        columns.append((name, unit))
    missing = [n for n in ("north", "east") if n not in (c for c, _ in columns)]
    if missing:
        raise UserError(f"{path}:{header_line}: no {' and no '.join(missing)} column")
    if not rows:
        raise UserError(f"{path}: no waypoints below the header")
    if len(rows) > MAX_WAYPOINTS:
        raise UserError(f"{path}: {len(rows)} waypoints, more than the {MAX_WAYPOINTS} a path may have")
    table = np.full((len(rows), len(WAYPOINT_FIELDS)), math.nan)
    for i, (number, line) in enumerate(rows):
        cells = next(csv.reader(io.StringIO(line), skipinitialspace=True))
        if len(cells) > len(columns):
            raise UserError(f"{path}:{number}: {len(cells)} cells, the header names {len(columns)}")
        for (name, unit), cell in zip(columns, cells + [""] * (len(columns) - len(cells))):
            if not cell.strip():
                if name in ("north", "east"):
                    raise UserError(f"{path}:{number}: {name} is empty")
                continue
            where = f"{path}:{number}: {name}"
            try:
                value = float(cell)
            except ValueError:
                raise UserError(f"{where}: '{cell.strip()}' is not a number") from None
            value = convert(where, value, unit, UNITS[name])
            if not math.isfinite(value) or (name == "speed" and value <= 0.0):
                raise UserError(f"{where}: must be a finite number{' > 0' if name == 'speed' else ''}, got {cell.strip()}")
            table[i, WAYPOINT_FIELDS.index(name)] = value
    return table


def waypoints_parameter(path: Path) -> str:
    """The controller's `waypoints` parameter text of a waypoint file."""
    return format_waypoints(read_waypoints(path))

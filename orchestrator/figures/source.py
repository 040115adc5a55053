"""What the drawing commands (plot, animate, render-video) read from a run folder,
checked: a summary.json that is a JSON object with the records they use and a fish
they can draw, results whose time is finite and never decreases and whose drawn
columns are there with a number in every row. Anything else is a UserError naming the file and what is
wrong (never its content)."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from robofish.parameters import flatten

from . import fishdraw
from ..errors import UserError
from ..results.folder import shown
from ..scenario.inputs import read_input

MAX_SUMMARY_BYTES = 50_000_000      # a summary is a few kB; its parameters and metrics stay far below this
RECORDS = ("scenario", "metrics", "parameters", "parameters_as_written", "steps_s", "versions", "fish")


def run_folder(name: str | Path, needs: tuple[str, ...] = ("results.csv",)) -> Path:
    """`name` as a run directory holding the files `needs`; UserError naming it when it
    does not, or when the system cannot look there (a name too long, a path through a file)."""
    run_dir = Path(name)
    try:
        missing = [file for file in needs if not (run_dir / file).exists()]
    except OSError as error:
        raise UserError(f"{shown(run_dir)}: not a run directory ({error.strerror or error})") from None
    if missing:
        raise UserError(f"{run_dir}: not a run directory (it needs {' and '.join(needs)})")
    return run_dir


def read_summary(run_dir: Path, required: bool = True) -> dict:
    """run_dir/summary.json as a dict ({} when it is missing and not `required`);
    UserError for one that is no JSON object, whose records (RECORDS) are no objects or
    whose fish cannot be drawn."""
    path = Path(run_dir) / "summary.json"
    if not path.exists() and not required:
        return {}
    try:
        summary = json.loads(read_input(path, "run summary", MAX_SUMMARY_BYTES).decode())
    except (OSError, UnicodeDecodeError) as error:
        raise UserError(f"{path}: cannot be read as a run summary ({getattr(error, 'strerror', None) or 'not text'})"
                        ) from None
    except json.JSONDecodeError as error:
        raise UserError(f"{path}: not JSON ({error.msg} at line {error.lineno} column {error.colno})") from None
    if not isinstance(summary, dict):
        raise UserError(f"{path}: a JSON {type(summary).__name__}, not a run summary (an object)")
    for key in RECORDS:
        if summary.get(key) is not None and not isinstance(summary[key], dict):
            raise UserError(f"{path}: its '{key}' is a {type(summary[key]).__name__}, not an object")
    if not all(isinstance(name, str) for name in _list(summary.get("scenario", {}).get("metrics", []))):
        raise UserError(f"{path}: its scenario's 'metrics' is not a list of names")
    _check_fish(summary, path)
    return summary


def _list(value) -> list:
    """`value` if it is a list, else a list that fails read_summary's check."""
    return value if isinstance(value, list) else [None]


def _check_fish(summary: dict, path: Path) -> None:
    """UserError when the summary's fish record (fishdraw.run_fish) is no fish's geometry."""
    try:
        finite = all(np.isfinite(value) for _, value, _ in flatten(fishdraw.run_fish(summary)))
    except (TypeError, ValueError, KeyError, AttributeError):
        finite = False
    if not finite:
        raise UserError(f"{path}: its 'fish' record is not the geometry of a fish")


def check_drawable(table, names, path: Path) -> None:
    """UserError unless `table` (column name -> values) has a finite, non-decreasing time and
    each of `names`, with a number in every row (a drawing interpolates between rows)."""
    time = np.asarray(table["time"], dtype=float)
    if not (np.isfinite(time).all() and (np.diff(time) >= 0).all()):
        raise UserError(f"{path}: its time column does not hold a finite, non-decreasing time in every row")
    for name in names:
        if name not in table:
            raise UserError(f"{path}: no column '{name}' (the drawing needs it)")
        bad = int(np.count_nonzero(~np.isfinite(np.asarray(table[name], dtype=float))))
        if bad:
            raise UserError(f"{path}: column '{name}' has no number in {bad} of its {len(time)} rows")

"""A co-simulation saved at one communication point and resumed from it.

    orchestrator run SCENARIO --save-state T FILE    # write the run's state at t = T [s]
    orchestrator run SCENARIO --resume FILE          # continue a run from that state

The file (JSON, written to a temporary name and renamed) holds every FMU's serialized
state (fmi2SerializeFMUstate: everything its model changes while stepping, see
fmu_src/robofish_fmi.py), the master's signal vectors and the tick, and a fingerprint
of what the continuation depends on: the components, their steps, the coupling, the
parameter values and the scenario's inputs up to T. A resumed run starts at T, from the
restored FMUs, and its results from T on are those of the run that was never stopped,
bit for bit. It may run to another stop time (continue a long run), with another output
interval, or with other inputs after T (fork what-if runs from one state).
"""
from __future__ import annotations

import base64
import hashlib
import json
import math
import os
from pathlib import Path

import numpy as np

from ..errors import UserError

FORMAT = "robofish-saved-state/1"


def save_tick(time: float, base: float, ratios: list[int], n_ticks: int) -> int:
    """The tick of the save time [s]: a communication point of every FMU within the run."""
    tick = round(time / base)
    common = math.lcm(*ratios)
    if not math.isclose(tick * base, time, rel_tol=0.0, abs_tol=1e-9 * max(1.0, time)) or tick % common:
        raise UserError(f"--save-state: t = {time:g} s is not a communication point of every FMU "
                        f"(a multiple of {common * base:g} s)")
    if not 0 < tick <= n_ticks:
        raise UserError(f"--save-state: t = {time:g} s is outside the run (0, {n_ticks * base:g}] s")
    return tick


def fingerprint(kinds: dict[str, str], steps: dict[str, float], coupling: str, values: dict, schedules: dict,
                tick: int) -> str:
    """sha256 of what a continuation from `tick` depends on (module docstring); `schedules`
    maps an instance to (its master.Schedule or None, its ratio)."""
    digest = hashlib.sha256(json.dumps({"kinds": kinds, "steps": steps, "coupling": coupling,
                                        "values": values}, sort_keys=True, default=float).encode())
    for name in sorted(schedules):
        schedule, ratio = schedules[name]
        if schedule is not None:
            digest.update(name.encode() + np.ascontiguousarray(schedule.rows(0, tick // ratio)).tobytes())
    return digest.hexdigest()


def write(path: Path, tick: int, base: float, print_: str, slaves: dict, signal: np.ndarray,
          published: np.ndarray) -> None:
    """The state file of the FMUs `slaves` (instance name -> fmpy FMU2Slave) at `tick`."""
    states = {}
    for name, slave in slaves.items():
        state = slave.getFMUState()
        states[name] = base64.b64encode(bytes(slave.serializeFMUState(state))).decode()
        slave.freeFMUState(state)
    document = {"format": FORMAT, "tick": tick, "time_s": tick * base, "fingerprint": print_,
                "signal": signal.tolist(), "published": published.tolist(), "fmus": states}
    path = Path(path)
    temporary = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        temporary.write_text(json.dumps(document))
        temporary.replace(path)
    except OSError as error:
        temporary.unlink(missing_ok=True)
        raise UserError(f"--save-state: cannot write {path}: {error.strerror or error}") from None


def read(path: Path) -> dict:
    """A state file's document; UserError naming the file and what is wrong."""
    try:
        document = json.loads(Path(path).read_text())
    except OSError as error:
        raise UserError(f"--resume: cannot read {path}: {error.strerror or error}") from None
    except (ValueError, UnicodeDecodeError):
        raise UserError(f"--resume: {path} is not a saved state (not JSON)") from None
    if not isinstance(document, dict) or document.get("format") != FORMAT:
        raise UserError(f"--resume: {path} is not a saved state of this version ({FORMAT})")
    return document


def restore(document: dict, path: Path, print_: str, slaves: dict, signal: np.ndarray,
            published: np.ndarray) -> int:
    """Set every FMU and the signal vectors from a state document; its tick."""
    if document["fingerprint"] != print_:
        raise UserError(f"--resume: {path} was saved from another system, scenario, step, coupling or parameter "
                        "set than this run's")
    if sorted(document["fmus"]) != sorted(slaves) or len(document["signal"]) != len(signal):
        raise UserError(f"--resume: {path} holds other FMUs than this run's")
    for name, slave in slaves.items():
        state = slave.deserializeFMUState(base64.b64decode(document["fmus"][name]))
        slave.setFMUState(state)
        slave.freeFMUState(state)
    signal[:] = document["signal"]
    published[:] = document["published"]
    return int(document["tick"])

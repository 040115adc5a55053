"""The fish's SSP in other co-simulation hosts (fmpy.ssp, ecospy, libcosimpy, the `ecos`
program) and what a host that is not Python needs to load the FMUs.

Every runner returns a table with `time` [s] and the requested `instance.variable`
columns, at the host's communication points, so that runs can be compared row by row
(`agreement`). How each host steps (checked, see ../shared/INTEROP.md):
- all use Jacobi coupling with zero-order hold at one global step;
- fmpy.ssp starts every connector at 0 (the other hosts pass the initial outputs on)
  and labels each row with the start of the step that produced it: its rows are
  returned at the time their values hold (label + step);
- ecospy is stepped by count (`step_until` can stop a step short); libcosim takes
  integer nanoseconds and records from its first step on.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import UserError

NANOSECONDS = 1_000_000_000


def libpython() -> Path:
    """The shared libpython of this interpreter (what a C host must preload)."""
    libdir, name = sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("INSTSONAME")
    path = Path(libdir or "") / (name or "")
    if not sysconfig.get_config_var("Py_ENABLE_SHARED") or not path.is_file():
        raise UserError(f"this Python ({sysconfig.get_config_var('prefix')}) has no shared libpython "
                        "(built without --enable-shared): C hosts cannot load the FMUs with it")
    return path


def ecos_binaries() -> Path | None:
    """The folder of the `ecos` program shipped in the ecospy wheel, if installed."""
    try:
        import ecospy
    except ImportError:
        return None
    folder = Path(ecospy.__file__).parent / "binaries"
    return folder if (folder / "ecos").is_file() else None


def host_environment() -> dict[str, str]:
    """Environment variables a C/C++ host needs to run the FMUs of this environment."""
    paths = dict.fromkeys([sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]])
    # PYTHONHOME: without it the embedded interpreter guesses its home from the first
    # python3 on PATH (seen: a segmentation fault with /usr/bin first)
    env = {"LD_PRELOAD": str(libpython()), "PYTHONHOME": sys.base_prefix, "PYTHONPATH": os.pathsep.join(paths)}
    binaries = ecos_binaries()
    if binaries is not None:
        env["LD_LIBRARY_PATH"] = str(binaries)
    return env


def export_lines() -> list[str]:
    """`orchestrator env`: shell lines that set up a C/C++ host for the FMUs."""
    env = host_environment()
    lines = ["# Preload libpython, give it its home and this environment's packages (numpy, pythonfmu);",
             "# what LD_PRELOAD, PYTHONPATH and LD_LIBRARY_PATH held before stays behind them",
             f"export LD_PRELOAD={env['LD_PRELOAD']}${{LD_PRELOAD:+:$LD_PRELOAD}}",
             f"export PYTHONHOME={env['PYTHONHOME']}",
             f"export PYTHONPATH={env['PYTHONPATH']}${{PYTHONPATH:+:$PYTHONPATH}}"]
    if "LD_LIBRARY_PATH" in env:
        lines += [f"# The ecos program of ecospy ({env['LD_LIBRARY_PATH']}/ecos; the wheel ships it without its run bit)",
                  f"export LD_LIBRARY_PATH={env['LD_LIBRARY_PATH']}${{LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}}"]
    return lines


def _frame(times, rows, names) -> pd.DataFrame:
    frame = pd.DataFrame(np.asarray(rows, dtype=float), columns=list(names))
    frame.insert(0, "time", np.asarray(times, dtype=float))
    return frame


def fmpy_parameter_set(ssp: Path):
    """The SSP's parameter set "default" as fmpy.ssp takes it: simulate_ssp does not
    apply an SSD's parameter bindings itself, and wants "instance.variable" names. It
    sets no String (Real, Integer and Boolean only): a String parameter (the controller's
    waypoints) keeps its FMU's start value."""
    from fmpy.ssp.ssd import Parameter, ParameterSet, read_ssd

    merged = ParameterSet(name="default")
    for component in read_ssd(str(ssp)).system.elements:
        for binding in component.parameterBindings:
            for values in binding.parameterValues:
                if values.name == "default":
                    for p in (p for p in values.parameters if p.type != "String"):
                        merged.parameters.append(Parameter(name=f"{component.name}.{p.name}", type=p.type,
                                                           value=p.value, unit=p.unit))
    return merged


def run_fmpy_ssp(ssp: Path, stop_time: float, step: float, names) -> pd.DataFrame:
    """fmpy.ssp.simulate_ssp with the parameter set "default" (rows at the time their
    values hold, see the module docstring)."""
    from fmpy.ssp.simulation import simulate_ssp

    result = simulate_ssp(str(ssp), stop_time=stop_time, step_size=step, parameter_set=fmpy_parameter_set(ssp))
    keep = result["time"] <= stop_time + 0.5 * step          # fmpy adds up time: it may run one extra step
    return _frame(result["time"][keep] + step, np.column_stack([result[n][keep] for n in names]), names)


def run_ecospy(ssp: Path, stop_time: float, step: float, names) -> pd.DataFrame:
    """ecospy's C++ master on the SSP, with its parameter set "default"."""
    from ecospy import EcosLib, EcosSimulation

    EcosLib.set_log_level("err")
    identifiers = [n.replace(".", "::", 1) for n in names]
    sim = EcosSimulation(step_size=step, ssp_path=str(ssp))
    try:
        if not sim.init(parameter_set="default"):
            raise RuntimeError(f"ecospy could not initialise {ssp}: {EcosLib.get_last_error()}")
        times, rows = [0.0], [[sim.get_real(i) for i in identifiers]]
        for k in range(1, int(round(stop_time / step)) + 1):
            sim.step(1)
            times.append(k * step)
            rows.append([sim.get_real(i) for i in identifiers])
        sim.terminate()
    finally:
        sim.free()
    return _frame(times, rows, names)


def run_libcosimpy(ssp: Path, stop_time: float, step: float, names) -> pd.DataFrame:
    """libcosim (libcosimpy) on the unzipped SSP; each component at its step-size hint
    when it has one, else at `step`."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    folder = Path(tempfile.mkdtemp(prefix="robofish_libcosim_"))
    try:
        with zipfile.ZipFile(ssp) as archive:
            archive.extractall(folder)
        execution = CosimExecution.from_ssp_file(str(folder), step_size=int(round(step * NANOSECONDS)))
        observer = CosimObserver.create_last_value()
        execution.add_observer(observer)
        slaves = {info.name.decode(): info.index for info in execution.slave_infos()}
        reads = []
        for name in names:
            instance, variable = name.split(".", 1)
            refs = {v.name.decode(): v.reference for v in execution.slave_variables(slaves[instance])}
            reads.append((slaves[instance], refs[variable]))
        times, rows = [], []
        for _ in range(int(round(stop_time / step))):
            execution.step(step_count=1)
            times.append(execution.status().current_time / NANOSECONDS)
            rows.append([observer.last_real_values(index, [ref])[0] for index, ref in reads])
        execution.stop()
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return _frame(times, rows, names)


RUNNERS = {"fmpy.ssp": run_fmpy_ssp, "ecospy": run_ecospy, "libcosimpy": run_libcosimpy}


def run_ecos_program(ssp: Path, stop_time: float, step: float, names, workdir: Path) -> pd.DataFrame:
    """The `ecos simulate` program (C++, a non-Python host) on the SSP, with the
    environment of `host_environment`; reads the CSV it writes (6 decimals)."""
    binaries = ecos_binaries()
    if binaries is None:
        raise UserError("the ecos program comes with ecospy: pip install ecospy")
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    program = workdir / "ecos"
    shutil.copy2(binaries / "ecos", program)
    program.chmod(0o755)
    env = {**os.environ, **host_environment()}
    local = workdir / Path(ssp).name
    shutil.copy2(ssp, local)
    done = subprocess.run([str(program), "simulate", "--path", local.name, "--stepSize", repr(step),
                           "--stopTime", repr(stop_time), "--parameterSet", "default", "-l", "err"],
                          cwd=workdir, env=env, capture_output=True, text=True, timeout=600)
    if done.returncode != 0:
        raise RuntimeError(f"ecos exited with {done.returncode}: {(done.stderr or done.stdout).strip()[-500:]}")
    table = pd.read_csv(workdir / f"{local.stem}.csv", skipinitialspace=True)
    table.columns = [c.split("[")[0].replace("::", ".", 1) for c in table.columns]
    return table[["time", *names]]


def _ticks(frame: pd.DataFrame, step: float) -> np.ndarray:
    return np.round(frame["time"].to_numpy() / step).astype(np.int64)


def agreement(reference: pd.DataFrame, other: pd.DataFrame, step: float, names) -> dict[str, float]:
    """Per variable: max |other - reference| / max |reference| over their common times."""
    ref = reference.set_index(_ticks(reference, step))
    oth = other.set_index(_ticks(other, step))
    common = ref.index.intersection(oth.index)
    if len(common) < 2:
        raise RuntimeError("the two runs share fewer than two communication points")
    errors = {}
    for name in names:
        a, b = ref.loc[common, name].to_numpy(), oth.loc[common, name].to_numpy()
        scale = np.abs(a).max()
        errors[name] = float(np.abs(b - a).max() / scale) if scale > 0 else float(np.abs(b - a).max())
    return errors

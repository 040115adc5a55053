"""Where the loading of a run's four FMUs goes, phase by phase, in CPU and wall time:

    python benchmarks/loading.py [--scenario forward] [--repeats 5] [--fmu-dir build]

Each repeat is a fresh process that times, around the orchestrator's and fmpy's own
functions, the phases of `simulate` up to the first step (0.1 s simulated): reading
the model descriptions, listing the archives, the FMU cache (hash, unpack), loading
the libraries, instantiating (the FMUs' Python imported), exitInitializationMode
(where the propulsion FMU fits its gait: robofish.tail.gait_shape), the step plans;
and, before the FMUs, the gait fit alone. Prints the medians. CPU time is what a loaded
machine changes least. Writes nothing (the FMU cache aside, as any run).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def _timing(totals: dict, owner, name: str, label: str) -> None:
    """Wrap owner.name so that its CPU and wall time add up in totals[label]."""
    function = getattr(owner, name)

    def timed(*args, **kwargs):
        cpu, wall = time.process_time(), time.perf_counter()
        try:
            return function(*args, **kwargs)
        finally:
            totals[label][0] += time.process_time() - cpu
            totals[label][1] += time.perf_counter() - wall
    setattr(owner, name, timed)


def once(scenario: str, fmu_dir: Path) -> dict[str, list[float]]:
    """{phase: [cpu, wall]} of one load in this process."""
    totals: dict[str, list[float]] = defaultdict(lambda: [0.0, 0.0])
    cpu, wall = time.process_time(), time.perf_counter()
    from fmpy.fmi2 import FMU2Slave
    from robofish import tail
    from robofish.parameters import Fish, Gait, Servo

    from orchestrator.cosim import master
    from orchestrator.cosim.plan import RunOptions
    from orchestrator.cosim.system import fish_system
    from orchestrator.scenario.files import load_scenario
    totals["imports of the master"] = [time.process_time() - cpu, time.perf_counter() - wall]
    cpu, wall = time.process_time(), time.perf_counter()
    fit = getattr(tail.gait_shape, "__wrapped__", tail.gait_shape)     # uncached, if it is cached
    fit(Fish(), Gait(), Servo().servo_max_angle)
    totals["gait fit alone (robofish.tail.gait_shape)"] = [time.process_time() - cpu, time.perf_counter() - wall]
    for owner, name, label in ((master, "read_model_description", "model descriptions read"),
                               (master, "missing_files", "archives listed (missing files)"),
                               (master, "unpacked", "FMU cache: hash, unpack"),
                               (FMU2Slave, "__init__", "libraries loaded"),
                               (FMU2Slave, "instantiate", "instantiate (the FMUs' Python imported)"),
                               (FMU2Slave, "exitInitializationMode", "exitInitializationMode (gait fit)"),
                               (master._StepPlan, "__init__", "step plans")):
        _timing(totals, owner, name, label)
    result = master.simulate(fish_system(), load_scenario(REPO / "scenarios" / f"{scenario}.csv"), fmu_dir,
                             RunOptions(stop_time=0.1))
    totals["load_time_s (summary's, wall)"] = [float("nan"), result.load_time_s]
    return dict(totals)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="forward")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--fmu-dir", default=str(REPO / "build"))
    parser.add_argument("--once", action="store_true", help=argparse.SUPPRESS)    # a repeat's own process
    args = parser.parse_args()
    if args.once:
        print(json.dumps(once(args.scenario, Path(args.fmu_dir))), flush=True)
        os._exit(0)                     # as the CLI ends: no finalizers of the loaded FMUs (cli.exit_without_finalizers)
    runs = []
    for k in range(args.repeats):
        done = subprocess.run([sys.executable, __file__, "--once", "--scenario", args.scenario, "--fmu-dir",
                               args.fmu_dir], check=True, capture_output=True, text=True, cwd=REPO)
        runs.append(json.loads(done.stdout.strip().splitlines()[-1]))
        print(f"run {k + 1} done", flush=True)
    print(f"\n{'phase (medians of ' + str(args.repeats) + ' processes)':50s}{'CPU [s]':>10s}{'wall [s]':>10s}")
    for phase in runs[0]:
        cpu = statistics.median(run[phase][0] for run in runs)
        wall = statistics.median(run[phase][1] for run in runs)
        print(f"{phase:50s}{cpu:10.3f}{wall:10.3f}")


if __name__ == "__main__":
    main()

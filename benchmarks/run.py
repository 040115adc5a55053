"""Benchmark suite: `python benchmarks/run.py [--quick]`.

For forward, zigzag and trajectory: the whole-process wall time of `orchestrator run`
(a fresh process, FMU loading included) and its peak memory, the simulation-only time,
real-time factor, doStep calls per second, the time per FMU and in the master; the same
scenario with `--monolithic` and in a loop over the same FMU classes without FMI, as
ratios measured in the same run. Also a 3600 s run's peak memory (not with --quick), the
same SSP in ecospy's C++ master against the orchestrator, and a cProfile of the
trajectory run. Prints a table; with `--record` (a full run only) also writes the tracked
benchmarks/results.json, benchmarks/trajectory.prof.txt, a line of benchmarks/history.jsonl
and docs/performance.md; without it nothing tracked changes. `--profile FILE` keeps the
binary cProfile. Timings are measured, never asserted: the machine is shared, compare
ratios within one run.
"""
from __future__ import annotations

import argparse
import cProfile
import io
import json
import os
import platform
import pstats
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from benchmarks.common import phase  # noqa: E402
from benchmarks.inprocess import run_in_process  # noqa: E402
from orchestrator.hosts.fmu_builder import ensure_built  # noqa: E402
from orchestrator.paths import DEFAULT_BUILD_DIR, REPO  # noqa: E402
from orchestrator.process import run_script  # noqa: E402
from orchestrator.cosim.master import simulate  # noqa: E402
from orchestrator.cosim.plan import RunOptions  # noqa: E402
from orchestrator.scenario.files import load_scenario, parse_assignment  # noqa: E402
from orchestrator.cosim.system import fish_system  # noqa: E402

SCENARIOS = ("forward", "zigzag", "trajectory")
QUICK_STOP = 20.0
REPEATS = 3             # process runs per scenario: the median is reported, and the least
# The trajectory at the steps of the other scenarios (tail and body at 100 Hz, the controller
# at 50 Hz, 5 ms body sub-steps), for comparison with its own scenario's (controller and body
# 0.05 s in two sub-steps, propulsion 0.1 s).
TRAJECTORY_AT_100_HZ = ("--step", "body=0.01", "--step", "propulsion=0.01", "--step", "controller=0.02",
                        "--set", "body.max_substep=0.005")      # orchestrator run options
HISTORY = HERE / "history.jsonl"     # one line per recorded run (benchmarks/run.py --record)
KERNEL_MODES = {"compiled": {}, "python": {"ROBOFISH_KERNELS": "python"}}


def timed_process(args: list[str]) -> tuple[float, float, int]:
    """(wall time [s], peak resident memory [MB], exit code) of one command in a child."""
    start = time.perf_counter()
    process = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(process.pid, 0)
    wall = time.perf_counter() - start
    process.returncode = os.waitstatus_to_exitcode(status)
    if process.returncode != 0:
        raise RuntimeError(f"{' '.join(args)} failed: {process.stderr.read().decode()}")
    return wall, usage.ru_maxrss / 1024.0, process.returncode


def orchestrator(*args: str) -> list[str]:
    return [sys.executable, "-m", "orchestrator.cli", *args]


def median_process(args: list[str], repeats: int) -> tuple[float, float, float]:
    """(median wall [s], least wall [s], peak memory [MB]) of `repeats` runs of a command."""
    runs = sorted(timed_process(args)[:2] for _ in range(repeats))
    return runs[len(runs) // 2][0], runs[0][0], max(memory for _, memory in runs)


def bench_scenario(name: str, stop: float | None, out: Path, extra: tuple[str, ...] = (), label: str = "") -> dict:
    run_dir = out / (label or name)
    phase(f"{label or name}: {REPEATS} co-simulation runs and a monolithic one")
    stop_args = ["--stop-time", str(stop)] if stop else []
    wall, least, memory = median_process(orchestrator("run", name, "--out", str(run_dir), "--quiet", "--no-plots",
                                                      *stop_args, *extra), REPEATS)
    summary = json.loads((run_dir / "summary.json").read_text())
    mono_wall, _, _ = timed_process(orchestrator("run", name, "--monolithic", "--out", str(out / f"{name}_mono"),
                                                 "--quiet", "--no-plots", *stop_args, *extra))
    steps = {k: float(v) for k, v in summary["steps_s"].items()}
    simulated = summary["simulated_time_s"]
    sim = summary["simulation_time_s"]
    return {"scenario": label or name, "steps_s": steps, "simulated_s": simulated, "process_wall_s": wall,
            "process_wall_least_s": least,
            "real_time_factor_process": simulated / wall, "load_s": summary["load_time_s"],
            "simulation_s": sim, "real_time_factor_simulation": simulated / sim,
            "do_steps_per_s": summary["do_step_calls"] / sim, "time_per_fmu_s": summary["time_per_instance_s"],
            "master_s": summary["master_time_s"], "peak_memory_mb": memory,
            "monolithic_process_wall_s": mono_wall, "monolithic_over_cosim": mono_wall / wall,
            **fmi_overhead(name, simulated, steps, _settings(extra))}


def _settings(args: tuple[str, ...]) -> dict:
    """The --set assignments among orchestrator run options, as parameter Values."""
    return dict(parse_assignment(value, "benchmark") for flag, value in zip(args[::2], args[1::2]) if flag == "--set")


def fmi_overhead(name: str, simulated: float, steps: dict[str, float], parameters: dict) -> dict:
    """The co-simulation's stepping time over the same FMU classes stepped without FMI, both
    in this process one right after the other (the machine's speed drifts), the median of
    REPEATS such pairs; `parameters` are set on top of the scenario's."""
    scenario = load_scenario(REPO / "scenarios" / f"{name}.csv")
    options = RunOptions(stop_time=simulated, steps=steps, parameters=parameters)
    pairs = []
    for _ in range(REPEATS):
        cosim = simulate(fish_system(), scenario, DEFAULT_BUILD_DIR, options).simulation_time_s
        pairs.append((cosim / run_in_process(fish_system(), scenario, simulated, steps, parameters), cosim))
    ratio, cosim = sorted(pairs)[len(pairs) // 2]
    return {"in_process_no_fmi_s": cosim / ratio, "cosim_over_in_process": ratio}


def kernel_modes(stop: float | None, out: Path) -> list[dict]:
    """The trajectory as a fresh process with the kernels compiled ahead of time and as plain
    Python (robofish.kernels)."""
    stop_args = ["--stop-time", str(stop)] if stop else []
    rows = []
    for mode, env in KERNEL_MODES.items():
        phase(f"trajectory with the kernels {mode}")
        args = orchestrator("run", "trajectory", "--out", str(out / f"mode_{mode}"), "--quiet", "--no-plots",
                            *stop_args)
        with _environment(env):
            timed_process(args)                           # warms the file system's caches
            wall, least, memory = median_process(args, REPEATS)
        summary = json.loads((out / f"mode_{mode}" / "summary.json").read_text())
        rows.append({"mode": mode, "process_wall_s": wall, "process_wall_least_s": least,
                     "load_s": summary["load_time_s"], "simulation_s": summary["simulation_time_s"],
                     "peak_memory_mb": memory})
    return rows


class _environment:
    """Environment variables set for the block (child processes inherit them)."""

    def __init__(self, values: dict[str, str]) -> None:
        self.values, self.saved = values, {}

    def __enter__(self) -> None:
        self.saved = {k: os.environ.get(k) for k in self.values}
        os.environ.update(self.values)

    def __exit__(self, *exc) -> None:
        for key, value in self.saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value


def profile_trajectory(stop: float | None, keep: Path | None = None) -> str:
    """cProfile of the trajectory run in this process; top functions as text (the binary
    profile written to `keep` if given)."""
    scenario = load_scenario(REPO / "scenarios" / "trajectory.csv")
    profiler = cProfile.Profile()
    profiler.enable()
    simulate(fish_system(), scenario, DEFAULT_BUILD_DIR, RunOptions(stop_time=stop))
    profiler.disable()
    if keep is not None:
        profiler.dump_stats(keep)
    text = io.StringIO()
    pstats.Stats(profiler, stream=text).sort_stats("tottime").print_stats(25)
    return text.getvalue()


def ecospy_comparison(stop: float) -> dict:
    """The same single-rate SSP (0.01 s, Jacobi, orchestrator.studies.interop.CASE) in ecospy's C++
    master and in the orchestrator, loading included in both."""
    from orchestrator.hosts import programs as hosts
    from orchestrator.studies.interop import CASE, TRAJECTORY, orchestrator_run
    from orchestrator.hosts.ssp import write_ssp

    system, step = fish_system(), 0.01
    single = {c.name: step for c in system.components}
    with tempfile.TemporaryDirectory(prefix="robofish_bench_ssp_") as tmp:
        ssp = write_ssp(system, DEFAULT_BUILD_DIR, Path(tmp) / "fish.ssp", single, stop, CASE)
        start = time.perf_counter()
        orchestrator_run(system, DEFAULT_BUILD_DIR, stop, single, step)
        ours = time.perf_counter() - start
        start = time.perf_counter()
        hosts.run_ecospy(ssp, stop, step, TRAJECTORY)
        theirs = time.perf_counter() - start
    return {"simulated_s": stop, "orchestrator_wall_s": ours, "ecospy_wall_s": theirs,
            "ecospy_over_orchestrator": theirs / ours}


def history_line(results: dict) -> dict:
    """The headline numbers of one full benchmark run, for benchmarks/history.jsonl."""
    by_name = _by_name(results)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=REPO)
    return {"date": results["date"], "commit": commit.stdout.strip(),
            "python_loop_1e7_s": results["machine"]["python_loop_1e7_s"],
            "trajectory_process_wall_s": by_name["trajectory"]["process_wall_s"],
            "trajectory_rtf_process": by_name["trajectory"]["real_time_factor_process"],
            "forward_process_wall_s": by_name["forward"]["process_wall_s"],
            "cosim_over_no_fmi": [by_name[n]["cosim_over_in_process"] for n in SCENARIOS],
            "long_run_peak_mb": results["long_run_3600_s"]["peak_memory_mb"]}


def history_markdown() -> str:
    """Every full run recorded in benchmarks/history.jsonl, oldest first."""
    lines = ["| date | commit | Python loop probe [s] | trajectory process [s] | RTF | forward process [s] | "
             "co-sim / no-FMI | 3600 s peak MB |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for row in map(json.loads, HISTORY.read_text().splitlines() if HISTORY.exists() else []):
        probe = " / ".join(f"{t:.2f}" for t in row["python_loop_1e7_s"])
        ratios = "-".join(f"{r:.2f}" for r in (min(row["cosim_over_no_fmi"]), max(row["cosim_over_no_fmi"])))
        lines.append(f"| {row['date']} | {row['commit']} | {probe} | {row['trajectory_process_wall_s']:.2f} | "
                     f"{row['trajectory_rtf_process']:.0f} | {row['forward_process_wall_s']:.2f} | {ratios} | "
                     f"{row['long_run_peak_mb']:.0f} |")
    return "\n".join(lines)


def python_loop_s() -> float:
    """Seconds for 10^7 additions in a Python loop: a probe of the machine's speed at the
    moment, to compare runs taken at different times on a shared machine."""
    start, total = time.perf_counter(), 0
    for i in range(10_000_000):
        total += i
    return time.perf_counter() - start


def machine() -> dict:
    cpu = "unknown"
    try:
        cpu = next(line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo") if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(), "platform": platform.platform()}


def markdown(results: dict) -> str:
    rows = results["scenarios"]
    head = ("| scenario | simulated [s] | process wall [s] (least) | RTF (process) | load [s] | RTF (simulation) | "
            "doStep/s | propulsion [s] | body [s] | controller [s] | current [s] | master [s] | peak MB | "
            "monolithic / co-sim | co-sim / no-FMI loop |")
    lines = [head, "|" + " --- |" * (head.count("|") - 1)]
    for r in rows:
        t = r["time_per_fmu_s"]
        lines.append(f"| {r['scenario']} | {r['simulated_s']:g} | {r['process_wall_s']:.2f} "
                     f"({r['process_wall_least_s']:.2f}) | {r['real_time_factor_process']:.1f} | {r['load_s']:.2f} | "
                     f"{r['real_time_factor_simulation']:.1f} | {r['do_steps_per_s']:.0f} | {t['propulsion']:.2f} | "
                     f"{t['body']:.2f} | {t['controller']:.2f} | {t['current']:.2f} | {r['master_s']:.2f} | "
                     f"{r['peak_memory_mb']:.0f} | {r['monolithic_over_cosim']:.2f} | "
                     f"{r['cosim_over_in_process']:.2f} |")
    return "\n".join(lines)


def modes_markdown(rows: list[dict]) -> str:
    lines = ["| kernels | process wall [s] (least) | load [s] | simulation [s] | peak MB |",
             "| --- | --- | --- | --- | --- |"]
    for r in rows:
        lines.append(f"| {r['mode']} | {r['process_wall_s']:.2f} ({r['process_wall_least_s']:.2f}) | "
                     f"{r['load_s']:.2f} | {r['simulation_s']:.2f} | {r['peak_memory_mb']:.0f} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help=f"{QUICK_STOP:g} s runs, no 3600 s memory run")
    parser.add_argument("--rewrite-doc", action="store_true",
                        help="only write docs/performance.md again from benchmarks/results.json (no runs)")
    parser.add_argument("--record", action="store_true",
                        help="write the tracked results, profile text, history line and docs/performance.md")
    parser.add_argument("--profile", type=Path, metavar="FILE", help="keep the trajectory run's binary cProfile")
    args = parser.parse_args()
    if args.record and args.quick:
        parser.error("--record documents a full run: not with --quick")
    if args.rewrite_doc:
        results = json.loads((HERE / "results.json").read_text())
        write_doc(results, markdown(results), (HERE / "trajectory.prof.txt").read_text())
        return
    ensure_built()
    probe_before = python_loop_s()
    stop = QUICK_STOP if args.quick else None
    with tempfile.TemporaryDirectory(prefix="robofish_bench_") as tmp:
        out = Path(tmp)
        rows = [bench_scenario(name, stop, out) for name in SCENARIOS]
        rows.append(bench_scenario("trajectory", stop, out, TRAJECTORY_AT_100_HZ, "trajectory at 100 Hz"))
        modes = kernel_modes(stop, out)
        long_run = None
        if not args.quick:
            phase("3600 s forward run (memory)")
            wall, memory, _ = timed_process(orchestrator("run", "forward", "--stop-time", "3600", "--out",
                                                         str(out / "long"), "--quiet", "--no-plots"))
            long_run = {"simulated_s": 3600.0, "process_wall_s": wall, "peak_memory_mb": memory}
    phase("profiling the trajectory run")
    profile = profile_trajectory(stop, args.profile)
    phase("ecospy against the orchestrator on the SSP")
    ecos = ecospy_comparison(stop or 60.0)
    results = {"machine": {**machine(), "python_loop_1e7_s": [probe_before, python_loop_s()]}, "quick": args.quick, "scenarios": rows, "kernel_modes": modes,
               "long_run_3600_s": long_run, "ecospy": ecos, "date": time.strftime("%Y-%m-%d %H:%M:%S")}
    table = markdown(results)
    print(table)
    print(modes_markdown(modes))
    if long_run:
        print(f"3600 s forward run: {long_run['process_wall_s']:.1f} s, peak {long_run['peak_memory_mb']:.0f} MB")
    print(ecospy_line(ecos))
    if args.record:
        (HERE / "results.json").write_text(json.dumps(results, indent=2) + "\n")
        (HERE / "trajectory.prof.txt").write_text(profile)
        with open(HISTORY, "a") as history:
            history.write(json.dumps(history_line(results)) + "\n")
        write_doc(results, table, profile)
    else:
        print("(nothing recorded: --record writes benchmarks/results.json and docs/performance.md)")


def ecospy_line(ecos: dict) -> str:
    return (f"Same SSP in ecospy ({ecos['simulated_s']:g} s simulated, all FMUs at 0.01 s, Jacobi, loading included): "
            f"ecospy {ecos['ecospy_wall_s']:.2f} s, orchestrator {ecos['orchestrator_wall_s']:.2f} s "
            f"(ecospy / orchestrator = {ecos['ecospy_over_orchestrator']:.2f}).")


# The targets of the performance issue as measured by this benchmark before the compiled
# kernels (docs/performance.md of 2026-12-13 20:18, same machine): history, not recomputed.
BEFORE = {"trajectory_rtf": "17.8 (25.3 s)", "cosim_over_no_fmi": "1.09-1.21", "load_s": "0.07",
          "long_run_mb": "240"}


def targets(results: dict) -> str:
    """The issue's four targets, before and now."""
    by_name = _by_name(results)
    trajectory = by_name["trajectory"]
    ratios = [by_name[name]["cosim_over_in_process"] for name in SCENARIOS]
    long_run = results["long_run_3600_s"]
    rtf = trajectory["real_time_factor_process"]
    best = trajectory["simulated_s"] / trajectory["process_wall_least_s"]
    rows = [
        ("trajectory RTF, whole process (>= 150)", BEFORE["trajectory_rtf"],
         f"{rtf:.0f} median ({trajectory['process_wall_s']:.2f} s), {best:.0f} best of {REPEATS} "
         f"({trajectory['process_wall_least_s']:.2f} s)", "met" if rtf >= 150 else "not met"),
        ("co-sim / in-process loop without FMI (<= 2), forward, zigzag, trajectory", BEFORE["cosim_over_no_fmi"],
         f"{min(ratios):.2f}-{max(ratios):.2f}", "met" if max(ratios) <= 2.0 else "not met"),
        ("FMU loading and initialisation (< 1.5 s)", BEFORE["load_s"],
         f"{max(r['load_s'] for r in results['scenarios']):.2f}",
         "met" if max(r["load_s"] for r in results["scenarios"]) < 1.5 else "not met"),
        ("3600 s run peak memory (< 300 MB)", BEFORE["long_run_mb"],
         f"{long_run['peak_memory_mb']:.0f}" if long_run else "skipped (--quick)",
         ("met" if long_run["peak_memory_mb"] < 300 else "not met") if long_run else "-"),
    ]
    lines = ["| target | before | now | |", "| --- | --- | --- | --- |"]
    lines += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in rows]
    return "\n".join(lines)


def _by_name(results: dict) -> dict:
    return {r["scenario"]: r for r in results["scenarios"]}


def _probe(m: dict) -> str:
    return " and ".join(f"{t:.2f}" for t in m.get("python_loop_1e7_s", [])) or "(not measured)"


def write_doc(results: dict, table: str, profile: str) -> None:
    m = results["machine"]
    long_run = results["long_run_3600_s"]
    top = "\n".join(profile.splitlines()[:40])
    text = f"""# Performance

Generated by `python benchmarks/run.py --record` on {results['date']}; do not edit by
hand. Machine: {m['cpu']}, {m['cores']} cores, Python {m['python']} ({m['platform']}). The machine is
shared and its speed drifts by 2-4x within an hour (seen: the probe below took 0.42 s and 1.95 s forty
minutes apart): every process time is the median of {REPEATS} runs (the least in brackets),
ratios within this page compare like with like, and a probe of the machine's speed, 10^7 additions in
a Python loop, took {_probe(m)} s at the start and at the end of this benchmark.

## Targets

{targets(results)}

## Every full run so far

The same benchmark on the same machine at different times (benchmarks/history.jsonl), with the
commit it measured: between runs of the same code the times follow the machine's speed of the
moment (the probe); the step from 3.6-4.1 s to 1.6-1.7 s is the session-4 changes in the last table.

{history_markdown()}

## The scenarios

{table}

Columns: *process wall* is `orchestrator run SCENARIO --no-plots --quiet` as a fresh process, FMU loading
and writing included; *RTF* the real-time factor (simulated over wall time); *load* reading, extracting and
initialising the four FMUs; *propulsion ... current* the time in each FMU's set, doStep and get; *master*
the rest of the stepping loop; *peak MB* the process's peak resident memory; *monolithic / co-sim* the
`--monolithic` solve_ivp reference's process wall time over the co-simulation's; *co-sim / no-FMI loop*
the co-simulation's stepping time over the same FMU classes stepped in process without FMI
(`benchmarks/inprocess.py`), both in the benchmark's process one right after the other, the median
of {REPEATS} such pairs: the FMI overhead. *trajectory at 100 Hz* is the trajectory at the other
scenarios' steps (body and propulsion 0.01 s with 5 ms body sub-steps, controller 0.02 s) instead of
its scenario's (controller and body 0.05 s in two sub-steps, propulsion 0.1 s). With the physics
compiled, the FMI calls were a large share of a step: pythonfmu's C++ layer acquires the GIL, builds
Python lists of the value references and values and calls a method by name, 2-5 us a call on this
machine, three calls an FMU step; the guard now serves fmi2SetReal and fmi2GetReal in C (0.5 us a
call), so a step enters Python once, in fmi2DoStep. At 100 Hz, where the straight tail's step costs almost
nothing, the co-simulation takes
{_by_name(results)['trajectory at 100 Hz']['cosim_over_in_process']:.2f} times the loop without FMI.

{'3600 s forward run: ' + f"{long_run['process_wall_s']:.1f} s, peak memory {long_run['peak_memory_mb']:.0f} MB." if long_run else 'The 3600 s memory run is skipped with --quick.'}

{ecospy_line(results['ecospy'])} Both hosts spend their time in the same Python FMUs
(pythonfmu runs the model in the host's interpreter); the master's own share is small in both.

## The compiled kernels earn their start-up

The trajectory with the physics kernels (robofish.kernels) compiled ahead of time by `python build.py`
(the default) and as plain Python:

{modes_markdown(results['kernel_modes'])}

## What was changed, and what each change gained (measured while developing)

| change | before | after |
| --- | --- | --- |
| `np.cross` (about 20 us a call in numpy 2) replaced by plain arithmetic | body derivative 278 us | 70 us |
| body derivative, drag strips, servo, gait commands and tail kinematics in plain floats instead of numpy on 3- to 18-element arrays | body 70 us, tail state 43 us, servo derivative 18 us | 25 us, 7.5 us, 8 us |
| coarser internal RK4 sub-steps, propulsion 5 ms (from 2 ms) and body 10 ms (from 5 ms): tried and dropped. The forward run kept its error against the monolithic reference (20 s: position 5.9e-4 m either way), but in the zig-zag either change moved a reversal by one controller sample at 45 s, after which the run leaves the reference | 2.11 s for 20 s of forward | 1.25 s (not kept) |
| master: one batched fmi2SetReal, fmi2DoStep, fmi2GetReal per FMU step on preallocated ctypes buffers, results in a preallocated array | | master time is a few % of the run |
| the FMUs' steps as compiled kernels (numba, nopython, no fastmath), one call per step with in-place RK4 stages and the model constants packed in one array; in the trajectory run | body 215 us, propulsion 262 us a step (FMI included) | 37 us, 48 us |
| kernels compiled ahead of time (numba.pycc) into the FMUs instead of by numba at load | numba import and start 1.0 s, 280 MB | 0.2 s, 138 MB |
| pythonfmu's get_real/set_real loops replaced by one attribute fetch; output check folded into publishing; no np.errstate per step | body do_step 28.6 us | 19 us |
| fmpy's Python wrappers of fmi2SetReal/DoStep/GetReal bypassed (the status is checked in the master) | | about 2 us a call less |
| FMU validation (fmpy, 0.7 s an FMU) only after a build, the SSP rewritten only when stale, scipy imported only for `--monolithic` | 4.2 s before the first step | 0.2 s |
| results.csv written by Arrow's CSV writer (lossless shortest numbers) instead of pandas' to_csv | 0.42 s for 4500 rows of 62 columns | 0.05 s |
| the trajectory scenario's own steps: body with the controller at 0.02 s, propulsion at 0.1 s, the tail held straight; position error against the monolithic reference 7.7e-5 m (1.2e-5 m at 0.02 s for both), yaw 0.006 deg | 117 000 doSteps, 6.6 s simulation | 54 000, 2.8 s |
| *session 4; every pair below is old and new code run alternately in one slow hour (trajectory of 54 000 doSteps, simulation time)* | | |
| the loop's fmi2SetReal/DoStep/GetReal through cffi instead of ctypes, fmi2GetReal writing straight into the signal vector | a set of 21 values 5.4 us; 2.9-3.2 s | 3.8 us; 2.9-3.0 s |
| the controller as one compiled step over a state vector and a ring buffer of yaw samples (was: a deque, a record, two compiled calls) | controller 1.24-1.31 s | 0.73-0.82 s |
| fmi2SetReal of inputs and fmi2GetReal served by the guard in C from the FMU's value table (robofish_reals); a step enters Python once | set 3.7-7.0 us, get 2.5-4.8 us a call | 0.45-0.53 us |
| the compiled steps write into the FMU's own arrays and advance its state in place: a numba.pycc function returning an array costs about 3 us to box it, a tuple of two 5.8 us, against 0.7 us for five arguments in | 2.89-2.94 s | 2.02-2.13 s |
| FMU outputs kept as one list, served by get_real as a copy (was: 19 to 22 attributes set and fetched by name each step); the last call's value-reference list compared, not hashed | 2.42-2.82 s | 2.06-2.50 s |
| the trajectory's controller and body at 20 Hz, the body in two RK4 sub-steps (tracking: path within 1.1 mm and 0.09 deg of the 50 Hz run, RMS errors within 0.1 mm and 0.003 deg; error against the monolithic reference 7.7e-5 -> 7.9e-5 m) | 54 000 doSteps, 2.34 s | 27 000, 1.09 s |

## Profile of the trajectory run (top 25 by own time; `--profile FILE` keeps the full profile)

```text
{top}
```
"""
    (REPO / "docs" / "performance.md").write_text(text)


if __name__ == "__main__":
    run_script(main)   # ends without interpreter finalization (the FMU libraries)

"""Fault injection: a few hundred fault and bad-input cases against the promises of the
README and docs/running.md, each run as a real `orchestrator` process (real files, FIFOs,
signals, full and read-only tmpfs disks, a real designer server on 127.0.0.1).

    python scripts/faults.py [--kind N]... [--list] [--fmu-dir DIR] [--jobs 2]

Kinds (issue 32): 1 file access and the GUI's reads, 2 wrong results with exit 0,
3 computed work lost, 4 signals and temporary files, 5 tracebacks instead of one line,
6 wrong exit code or unclear message, 7 the GUI's processes. Every case gets its own
folder and TMPDIR, a timeout and a 4 GiB address-space limit; the promises every case
is held to (exit code, one line, no echo of a planted secret, no temporary left, no hang)
are in `common_checks`, the case's own in its record. Prints a table by kind and one
line per broken case; exit 0 when nothing broke, 1 otherwise. Mounting needs root:
without it the disk cases are reported as skipped.

This file is the command line: which cases, running each in its folder, the table. The
cases and their parts are in the package scripts/fault_cases/ (its __init__ lists them).
"""
from __future__ import annotations

import argparse
import signal
import sys
import time
from concurrent.futures import ThreadPoolExecutor

from fault_cases.checks import common_checks
from fault_cases.files import kind1_files
from fault_cases.gui import kind1_gui, kind7_gui
from fault_cases.lab import Case, Lab, Outcome, plain
from fault_cases.messages import kind6_commands, kind6_states, kind6_sweeps, kind6_user_fmus, kind6_video_options
from fault_cases.outputs import kind5_damaged, kind5_options, kind5_outputs
from fault_cases.refusals import kind3_refused, kind3_video
from fault_cases.results import kind2_resume, kind2_text, kind2_units
from fault_cases.signals import kind3_signals, kind4_kills_and_pairs, kind4_signals


def run_case(lab: Lab, case: Case, index: int) -> tuple[Case, str, list[str]]:
    """(case, 'held' | 'broken' | 'skipped', what broke) of one case in its own folder."""
    if case.mounts and not lab.can_mount:
        return case, "skipped", ["cannot mount a tmpfs here"]
    folder = lab.root / "cases" / f"{case.kind}-{index:03d}"
    (folder / "tmp").mkdir(parents=True)
    outcome = Outcome(case, folder, lab)
    try:
        for step in case.setup:
            step(lab, outcome)
        (case.driver or plain)(lab, outcome)
        if outcome.note.startswith("skipped"):
            return case, "skipped", [outcome.note]
        broken = [b for check in common_checks(case) + list(case.checks) if (b := check(outcome))]
    except Exception as error:            # a setup or check that cannot run is the script's fault: show it
        broken = [f"the case itself failed: {type(error).__name__}: {error}"]
    finally:
        for folder_ in [m for m in lab.mounted if folder in m.parents]:
            lab.unmount(folder_)
    return case, "broken" if broken else "held", broken


def all_cases() -> list[Case]:
    groups = (kind1_files, kind1_gui, kind2_units, kind2_text, kind2_resume, kind3_refused, kind3_signals, kind3_video,
              kind4_signals, kind4_kills_and_pairs, kind5_damaged, kind5_outputs, kind5_options, kind6_states,
              kind6_sweeps, kind6_user_fmus, kind6_video_options, kind6_commands, kind7_gui)
    return [case for group in groups for case in group()]


# ---- the table ----------------------------------------------------------------------------------------

KIND_NAMES = {1: "file access, GUI reads", 2: "wrong results, exit 0", 3: "computed work lost",
              4: "signals, temporary files", 5: "tracebacks, not one line", 6: "exit code, message",
              7: "GUI processes"}


def table(results: list[tuple[Case, str, list[str]]]) -> str:
    rows = [f"{'kind':4s}  {'':26s} {'cases':>5s} {'held':>5s} {'broken':>6s} {'skipped':>7s}"]
    for kind in sorted({c.kind for c, _, _ in results}):
        mine = [s for c, s, _ in results if c.kind == kind]
        rows.append(f"{kind:4d}  {KIND_NAMES[kind]:26s} {len(mine):5d} {mine.count('held'):5d} "
                    f"{mine.count('broken'):6d} {mine.count('skipped'):7d}")
    states = [s for _, s, _ in results]
    rows.append(f"{'all':4s}  {'':26s} {len(states):5d} {states.count('held'):5d} {states.count('broken'):6d} "
                f"{states.count('skipped'):7d}")
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--kind", type=int, action="append", choices=sorted(KIND_NAMES), help="only this kind")
    parser.add_argument("--list", action="store_true", help="list the cases and exit")
    parser.add_argument("--fmu-dir", help="use these FMUs instead of building them into the temporary folder")
    parser.add_argument("--jobs", type=int, default=2, help="cases run at once (default 2)")
    parser.add_argument("--name", help="only cases whose name contains this")
    args = parser.parse_args(argv)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))      # unmount and remove the lab on SIGTERM too
    cases = [c for c in all_cases() if (not args.kind or c.kind in args.kind)
             and (not args.name or args.name in c.name)]
    if args.list:
        print("\n".join(f"{c.kind} {c.name}" for c in cases))
        return 0
    lab = Lab(args.fmu_dir)
    try:
        lab.prepare()
        began = time.monotonic()
        serial = [c for c in cases if getattr(c.driver, "serial", False)]
        pooled = [c for c in cases if c not in serial]
        with ThreadPoolExecutor(max(1, args.jobs)) as pool:
            results = list(pool.map(lambda item: run_case(lab, item[1], item[0]), enumerate(pooled)))
        results += [run_case(lab, c, len(pooled) + i) for i, c in enumerate(serial)]
    finally:
        lab.cleanup()
    print(table(results))
    print(f"({time.monotonic() - began:.0f} s)")
    for case, state, broken in results:
        if state != "held":
            print(f"{state.upper()} kind {case.kind} {case.name}: {'; '.join(broken)}")
    return 1 if any(state == "broken" for _, state, _ in results) else 0


if __name__ == "__main__":
    sys.exit(main())

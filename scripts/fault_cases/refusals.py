"""Kind 3, computed work lost, by refusals: a refused run leaves the folder's earlier
results, a failed one keeps its own; analyze-video checks where it will write before it
analyses. The signals of kind 3 are in signals.py.
"""
from __future__ import annotations

from .checks import kept, quicker_than_the_analysis
from .lab import RUN, Case
from .setups import copy_run, disk, scenario, write

REFUSED_RUNS = [   # options of a run that must be refused before it touches the folder
    ["--set", "nope.x=1"], ["--set", "body.nope=1"], ["--set", "body.x_0 [deg]=1"], ["--set", "body.body_length=-1"],
    ["--set", "controller.frequency=nan"], ["--set", "body.x_0=inf"], ["--set", "controller.mode=99"],
    ["--set", "body.x_0=abc"], ["--set", "noequals"], ["--set", "controller.frequency=20"],
    ["--step", "body=0"], ["--step", "body=-0.01"], ["--step", "body=0.003"], ["--step", "nope=0.01"],
    ["--step", "body=abc"], ["--step", "body=nan"], ["--step", "body=inf"], ["--step", "body"],
    ["--stop-time", "-1"], ["--stop-time", "0"], ["--stop-time", "0.013"], ["--stop-time", "nan"],
    ["--stop-time", "inf"], ["--stop-time", "1e12"], ["--coupling", "bogus"],
    ["--resume", "{d}/none.json"], ["--resume", "{secret}"],
    ["--save-state", "abc", "{d}/s.json"], ["--save-state", "nan", "{d}/s.json"], ["--save-state", "-1", "{d}/s.json"],
    ["--save-state", "1e308", "{d}/s.json"], ["--save-state", "5", "{d}/s.json"], ["--save-state", "0.013", "{d}/s.json"],
    ["--save-state", "1", "/nonexistent/s.json"], ["--save-state", "1", "{d}"], ["--save-state", "1", "/proc/x/s.json"],
    ["--monolithic", "--save-state", "1", "{d}/s.json"], ["--fmu-dir", "/nonexistent"], ["--fmu-dir", "{secret}"],
]


def kind3_refused() -> list[Case]:
    """A refused run leaves the folder's earlier results; a failed one keeps its own."""
    cases = [Case(3, f"run {' '.join(option)} over earlier results", ["run", "forward", "--stop-time", "2", *option,
                  *RUN], (copy_run(),), expect=frozenset({2, 1}), checks=(kept(),)) for option in REFUSED_RUNS]
    for label, scenario_line in (("a bad column", None), ("an unknown setting", "# nope = 1"),
                                 ("waypoints missing", "# waypoints = nowhere.csv")):
        made = (write("s.csv", "time [s],body.nope [m]\n0,1\n"),) if scenario_line is None else \
            (scenario("s.csv", scenario_line, mode=5),)
        cases.append(Case(3, f"run of a scenario with {label} over earlier results", ["run", "{d}/s.csv", *RUN],
                          (copy_run(),) + made, checks=(kept(),)))
    for label, place in (("a full disk", disk("disk", "64k", full=True)),
                         ("a read-only disk", disk("disk", "64k", readonly=True))):
        cases.append(Case(3, f"--save-state onto {label}", ["run", "forward", "--stop-time", "2", "--save-state",
                          "1", "{d}/disk/s.json", *RUN], (copy_run(), place), expect=frozenset({1, 2}),
                          checks=(kept(),), mounts=True))
    return cases


def kind3_video() -> list[Case]:
    """analyze-video checks where it will write before it analyses."""
    outs = [("--out /proc/x", ["--out", "/proc/x"], ()), ("--out a read-only disk", ["--out", "{d}/disk/v"],
            (disk("disk", "1m", readonly=True),)), ("--out a full disk", ["--out", "{d}/disk/v"],
            (disk("disk", "64k", full=True),)), ("--emit-scenario /proc/x/s.csv", ["--emit-scenario", "/proc/x/s.csv"], ()),
            ("--emit-scenario under a file", ["--emit-scenario", "{d}/file/s.csv"], (write("file", "x"),)),
            ("--emit-scenario on a read-only disk", ["--emit-scenario", "{d}/disk/s.csv"],
             (disk("disk", "1m", readonly=True),)), ("--out under a file", ["--out", "{d}/file/v"],
            (write("file", "x"),)), ("--overlay-video on a full disk", ["--overlay-video", "--out", "{d}/disk/v"],
            (disk("disk", "200k", full=True),))]
    return [Case(3, f"analyze-video {label}", ["analyze-video", "{clip}", *option, *([] if "--out" in option else
                 ["--out", "{d}/v"])], made, expect=frozenset({1, 2}), checks=(quicker_than_the_analysis(),),
                 mounts=bool(made) and "file" not in label, timeout=60) for label, option, made in outs]

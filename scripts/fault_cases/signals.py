"""Kinds 3 and 4, signals: two signals in a row never lose what is on disk (3); a signal
at any moment of run, plot, animate, render-video, analyze-video and sweep ends in
130/143 and one line with no temporary left, a rerun after a SIGKILL cleans up, and two
processes on one folder never share a temporary file (4).
"""
from __future__ import annotations

import signal

from .checks import kept, stopped_whole
from .drivers import killed_then, signals, together
from .lab import RUN, Case
from .setups import copy_run

STEPPING = ("appears", "run/.rows.*/0000.f64")
LONG_RUN = ["run", "forward", "--stop-time", "3000", *RUN]


def kind3_signals() -> list[Case]:
    """A second signal may hurry the exit, never lose what is on disk."""
    int_, term = signal.SIGINT, signal.SIGTERM
    pairs = [((int_, 0), (int_, 0)), ((int_, 0), (int_, 0.01)), ((int_, 0), (int_, 0.05)), ((int_, 0), (int_, 0.2)),
             ((int_, 0), (int_, 0.5)), ((term, 0), (int_, 0)), ((term, 0), (int_, 0.05)), ((term, 0), (int_, 0.2)),
             ((int_, 0), (term, 0)), ((int_, 0), (term, 0.1)), ((term, 0), (term, 0)), ((term, 0), (term, 0.1))]
    cases = []
    for first, second in pairs:
        label = f"{signal.Signals(first[0]).name} then {signal.Signals(second[0]).name} {second[1]:g} s later"
        cases.append(Case(3, f"{label} while stepping", LONG_RUN, driver=signals(STEPPING, first, second),
                          expect=frozenset({130, 143}), checks=(stopped_whole(),), timeout=60))
    writing = ("appears", "run/.results.*.tmp.csv")
    long_write = ["run", "forward", "--stop-time", "900", *RUN]
    for first, second in pairs[:2] + pairs[5:6]:
        label = f"{signal.Signals(first[0]).name} then {signal.Signals(second[0]).name} {second[1]:g} s later"
        cases.append(Case(3, f"{label} while results.csv is written", long_write, driver=signals(writing, first, second),
                          expect=frozenset({130, 143}), checks=(stopped_whole(statuses=("ok",)),), timeout=120))
    for first, second in pairs[:1] + pairs[5:6]:
        label = f"{signal.Signals(first[0]).name} then {signal.Signals(second[0]).name}"
        cases.append(Case(3, f"{label} while the FMUs load", LONG_RUN, (copy_run(),),
                          driver=signals(("claimed", "run/.lock"), first, second), expect=frozenset({130, 143}),
                          checks=(kept(),), timeout=60))
    return cases


RENDERING = ("appears", "run/.animation_*.tmp.*")      # animate's temporary: frames being written


def kind4_signals() -> list[Case]:
    """A signal at any moment ends in 130/143 and one line, and leaves no temporary file."""
    int_, term = signal.SIGINT, signal.SIGTERM
    code = {int_: frozenset({130}), term: frozenset({143})}
    plotted = ["run", "forward", "--stop-time", "2", "--quiet", "--out", "{d}/run"]
    moments = [(f"{s:g} s into the imports", ("into_imports", s), LONG_RUN) for s in (0, 0.02, 0.1, 0.3, 0.6)]
    moments += [("while the FMUs load", ("appears", "run/.lock"), LONG_RUN), ("while stepping", STEPPING, LONG_RUN),
                ("while results.csv is written", ("appears", "run/.results.*.tmp.csv"),
                 ["run", "forward", "--stop-time", "900", *RUN]),
                ("while the figures are drawn", ("appears", "run/*.png"), plotted),
                ("while the last figures are drawn", ("appears", "run/tail.png"), plotted)]
    cases = []
    for number in (int_, term):
        name = signal.Signals(number).name
        cases += [Case(4, f"{name} {label}", argv, driver=signals(moment, (number, 0)), expect=code[number],
                       timeout=120) for label, moment, argv in moments]
        cases += [
            Case(4, f"{name} plot while it draws", ["plot", "{d}/run"], (copy_run(),),
                 driver=signals(("appears", "run/*.png"), (number, 0)), expect=code[number]),
            Case(4, f"{name} plot 0.2 s into its imports", ["plot", "{d}/run"], (copy_run(),),
                 driver=signals(("into_imports", 0.2), (number, 0)), expect=code[number]),
            Case(4, f"{name} animate (gif) while it renders", ["animate", "{d}/run", "--fps", "200"], (copy_run(),),
                 driver=signals(RENDERING, (number, 0)), expect=code[number]),
            Case(4, f"{name} animate (3d mp4) while it renders", ["animate", "{d}/run", "--view", "3d", "--format",
                 "mp4", "--fps", "200"], (copy_run(),), driver=signals(RENDERING, (number, 0)), expect=code[number]),
            Case(4, f"{name} render-video while it renders", ["render-video", "{d}/run", "--out", "{d}/run/f.mp4"],
                 (copy_run(),), driver=signals(("after", 1.5), (number, 0)), expect=code[number]),
            Case(4, f"{name} analyze-video while it analyses", ["analyze-video", "{clip}", "--out", "{d}/v",
                 "--overlay-video"], driver=signals(("after", 1.5), (number, 0)), expect=code[number]),
            Case(4, f"{name} sweep while its points run", ["sweep", "forward", "--grid",
                 "controller.frequency [Hz]=0.5:1:4", "--stop-time", "300", "--workers", "1", "--out", "{d}/sw",
                 "--quiet"], driver=signals(("after", 4.0), (number, 0)), expect=code[number], timeout=90),
        ]
    return cases


def kind4_kills_and_pairs() -> list[Case]:
    """A rerun after a SIGKILL cleans what the killed process left; two processes on one
    folder never share a temporary file."""
    return [
        Case(4, "rerun after SIGKILL while results.csv is written", ["run", "forward", "--stop-time", "900", *RUN],
             driver=killed_then(("appears", "run/.results.*.tmp.csv"), ["run", "forward", "--stop-time", "1", *RUN]),
             expect=frozenset({0}), timeout=120),
        Case(4, "plot after SIGKILL while the figures are drawn", ["run", "forward", "--stop-time", "2", "--quiet",
             "--out", "{d}/run"], driver=killed_then(("appears", "run/*.png"), ["plot", "{d}/run"]),
             expect=frozenset({0}), timeout=60),
        Case(4, "animate after SIGKILL while it renders", ["animate", "{d}/run", "--fps", "200"], (copy_run(),),
             driver=killed_then(RENDERING, ["animate", "{d}/run", "--fps", "5"]), expect=frozenset({0}), timeout=90),
        Case(4, "render-video after SIGKILL while it renders", ["render-video", "{d}/run"], (copy_run(),),
             driver=killed_then(("after", 1.5), ["render-video", "{d}/run", "--duration", "0.5"]),
             expect=frozenset({0}), timeout=90),
        Case(4, "rerun after SIGKILL while stepping", LONG_RUN, driver=killed_then(STEPPING,
             ["run", "forward", "--stop-time", "1", *RUN]), expect=frozenset({0}), timeout=60),
        Case(4, "two animate on one folder", ["animate", "{d}/run", "--fps", "10"], (copy_run(),),
             driver=together(["animate", "{d}/run", "--fps", "10"]), expect=frozenset({0, 2}), timeout=90),
        Case(4, "two animate (top and 3d) on one folder", ["animate", "{d}/run", "--fps", "10"], (copy_run(),),
             driver=together(["animate", "{d}/run", "--fps", "10", "--view", "3d"]), expect=frozenset({0, 2}),
             timeout=90),
        Case(4, "two plot on one folder", ["plot", "{d}/run"], (copy_run(),), driver=together(["plot", "{d}/run"]),
             expect=frozenset({0, 2}), timeout=90),
        Case(4, "two render-video into one file", ["render-video", "{d}/run", "--out", "{d}/f.mp4", "--duration", "1"],
             (copy_run(),), driver=together(["render-video", "{d}/run", "--out", "{d}/f.mp4", "--duration", "1"]),
             expect=frozenset({0, 2}), timeout=90),
    ]

"""Kind 5, tracebacks instead of one line: plot, animate and render-video on spoiled run
folders; outputs with names too long, on full and read-only disks and in /proc; FMU
files that are no FMU; numbers sweep, interop and animate cannot use.
"""
from __future__ import annotations

import json
import os
import zipfile
from typing import Callable

from .lab import Case, Lab, Outcome
from .setups import copy_run, damage, disk

LONG_NAME = "x" * 300
DEEP_PATH = "/".join(["y" * 200] * 25)
DAMAGES = {   # name -> (file, content): a run folder spoiled
    "results.csv with only a time column": ("results.csv", "time [s]\n0\n0.05\n"),
    "an empty results.csv": ("results.csv", ""), "results.csv with a header only": ("results.csv", None),
    "results.csv of random bytes": ("results.csv", bytes(range(256)) * 64),
    "results.csv with text for numbers": ("results.csv", lambda old: old.replace(b"0.", b"ab")),
    "results.csv cut mid-row": ("results.csv", lambda old: old[:len(old) // 2]),
    "results.csv with one row": ("results.csv", lambda old: b"\n".join(old.split(b"\n")[:2]) + b"\n"),
    "summary.json that is not JSON": ("summary.json", "{not json"), "summary.json that is a list": ("summary.json", "[]"),
    "summary.json that is null": ("summary.json", "null"), "summary.json that is {}": ("summary.json", "{}"),
    "summary.json that is a string": ("summary.json", '"ok"'),
    "summary.json without metrics": ("summary.json", lambda old: json.dumps(
        {k: v for k, v in json.loads(old).items() if k != "metrics"})),
}


DRAWABLE = ("results.csv with one row", "summary.json that is {}", "summary.json without metrics")  # other tools' runs


def _damaged(file: str, content) -> tuple[Callable, ...]:
    if content is None:
        content = lambda old: old.split(b"\n")[0] + b"\n"            # noqa: E731 (the header only)
    return copy_run(), damage(f"run/{file}", content)


def kind5_damaged() -> list[Case]:
    """plot, animate and render-video on spoiled run folders: one line, exit 2."""
    commands = {"plot": ["plot", "{d}/run"], "animate": ["animate", "{d}/run", "--fps", "5"],
                "render-video": ["render-video", "{d}/run", "--duration", "0.5"]}
    cases = [Case(5, f"{name} on {label}", argv, _damaged(file, content), timeout=60,
                  expect=frozenset({0, 2}) if label in DRAWABLE else frozenset({2}))
             for label, (file, content) in DAMAGES.items() for name, argv in commands.items()
             if name != "render-video" or file == "summary.json"]
    for name, argv in commands.items():
        cases += [Case(5, f"{name} where results.csv is a folder", argv, (copy_run(), _as_folder("run/results.csv"))),
                  Case(5, f"{name} where summary.json is a folder", argv, (copy_run(), _as_folder("run/summary.json"))),
                  Case(5, f"{name} on a missing folder", [name, "{d}/nowhere"]),
                  Case(5, f"{name} on a full disk", argv, (disk("disk", "1m", run=True, full=True),
                       _moved_to("disk")), expect=frozenset({2}), mounts=True, timeout=60),
                  Case(5, f"{name} on a read-only disk", argv, (disk("disk", "1m", run=True, readonly=True),
                       _moved_to("disk")), expect=frozenset({1, 2}), mounts=True, timeout=60)]
    return cases


def _as_folder(relative: str) -> Callable:
    def setup(lab: Lab, o: Outcome) -> None:
        (o.folder / relative).unlink()
        (o.folder / relative).mkdir()
    return setup


def _moved_to(mount: str) -> Callable:
    """Make {d}/run point at the run inside the mounted folder."""
    def setup(lab: Lab, o: Outcome) -> None:
        os.symlink(o.folder / mount / "run", o.folder / "run")
    return setup


def kind5_outputs() -> list[Case]:
    """Names too long, full and read-only disks, /proc: one line each."""
    cases = []
    for label, path in (("a 300-character name", "{d}/" + LONG_NAME), ("a 5000-character path", "{d}/" + DEEP_PATH),
                        ("/proc/x", "/proc/x")):
        cases += [Case(5, f"run --out {label}", ["run", "forward", "--stop-time", "1", "--no-plots", "--out", path]),
                  Case(5, f"sweep --out {label}", ["sweep", "forward", "--grid", "controller.frequency=1:2:2",
                       "--stop-time", "1", "--out", path], timeout=60),
                  Case(5, f"verify --out {label}", ["verify", "forward", "--stop-time", "1", "--out", path]),
                  Case(5, f"analyze-video --out {label}", ["analyze-video", "{clip}", "--out", path],
                       expect=frozenset({1, 2})),
                  Case(5, f"render-video --out {label}", ["render-video", "{d}/run", "--out", path + ".mp4"],
                       (copy_run(),), expect=frozenset({1, 2})),
                  Case(5, f"plot on {label}", ["plot", path])]
    for name, argv in (("run", ["run", "forward", "--stop-time", "1", "--out", "{d}/disk/run"]),
                       ("sweep", ["sweep", "forward", "--grid", "controller.frequency=1:2:2", "--stop-time", "1",
                                  "--out", "{d}/disk/run"]),
                       ("verify", ["verify", "forward", "--stop-time", "1", "--out", "{d}/disk/run"])):
        cases += [Case(5, f"{name} into a full disk (its lock)", argv, (disk("disk", "64k", full=True),),
                       expect=frozenset({1, 2}), mounts=True, timeout=60),
                  Case(5, f"{name} into a read-only disk", argv, (disk("disk", "64k", readonly=True),),
                       expect=frozenset({1, 2}), mounts=True, timeout=60)]
    for size in ("200k", "2500k"):
        cases.append(Case(5, f"run onto a {size} disk", ["run", "forward", "--stop-time", "10", "--quiet", "--out",
                          "{d}/disk/run"], (disk("disk", size),), expect=frozenset({0, 1}), mounts=True, timeout=60))
    for label, option in (("a full disk", "{d}/disk/f.mp4"), ("a read-only disk", "{d}/ro/f.mp4"),
                          ("/proc/x", "/proc/x.mp4"), ("a PNG folder on a full disk", "{d}/disk/frames")):
        cases.append(Case(5, f"render-video --out {label}", ["render-video", "{d}/run", "--out", option],
                          (copy_run(), disk("disk", "64k", full=True), disk("ro", "64k", readonly=True)),
                          expect=frozenset({1, 2}), mounts=True, timeout=60))
    return cases


def _junk_fmu(kind: str) -> Callable:
    def setup(lab: Lab, o: Outcome) -> None:
        path, real = o.folder / "x.fmu", lab.fmu / "FishBody.fmu"
        if kind == "text":
            path.write_text("not a zip\n")
        elif kind == "empty":
            path.write_bytes(b"")
        elif kind == "folder":
            path.mkdir()
        elif kind == "cut":
            path.write_bytes(real.read_bytes()[:4000])
        else:
            with zipfile.ZipFile(path, "w") as archive:
                if kind == "bad xml":
                    archive.writestr("modelDescription.xml", "<fmiModelDescription")
                else:
                    archive.writestr("readme.txt", "no model description")
    return setup


def kind5_options() -> list[Case]:
    """Numbers and names no command can use: sweep, info, interop, animate --fps."""
    cases = [Case(5, f"info on an FMU that is {kind}", ["info", "{d}/x.fmu"], (_junk_fmu(kind),))
             for kind in ("text", "empty", "folder", "cut", "bad xml", "a zip without a model")]
    cases.append(Case(5, "info on a missing FMU file", ["info", "{d}/nowhere.fmu"]))
    sweep = ["sweep", "forward", "--stop-time", "1", "--out", "{d}/sw", "--quiet"]
    grid = ["--grid", "controller.frequency=1:2:2"]
    bad = [["--samples", "-1", "--random", "controller.frequency=uniform(1,2)"], ["--samples", "0", "--random",
           "controller.frequency=uniform(1,2)"], ["--seed", "-1", "--random", "controller.frequency=uniform(1,2)"],
           ["--seed", str(2 ** 70), "--random", "controller.frequency=uniform(1,2)"], [*grid, "--workers", "0"],
           [*grid, "--workers", "-3"], ["--grid", "x"], ["--grid", "controller.frequency=1:2"],
           ["--grid", "controller.frequency=a:b:2"], ["--grid", "controller.frequency=1:2:0"],
           ["--grid", "controller.frequency=1:2:-1"], ["--grid", "controller.frequency=1:2:1000000"],
           ["--grid", "controller.frequency [xyz]=1:2:2"], ["--grid", "controller.frequency=nan:2:2"],
           ["--random", "controller.frequency=uniform(1)"], ["--random", "controller.frequency=normal(0,-1)"],
           ["--random", "controller.frequency=foo(1,2)"], ["--random", "controller.frequency=loguniform(-1,1)"],
           ["--random", "controller.frequency=choice()"], ["--random", "controller.frequency=uniform(2,1)"],
           ["--random", "controller.frequency=uniform(nan,1)"], ["--random", "nope.x=uniform(1,2)"], []]
    cases += [Case(5, f"sweep {' '.join(option) or 'without an axis'}", sweep + option, timeout=60) for option in bad]
    interop = [["--fmu-dir", "/nonexistent"], ["--fmu-dir", "{secret}"], ["--fmu-dir", "{d}"], ["--step", "nan"],
               ["--step", "inf"], ["--step", "0"], ["--step", "-1"], ["--stop-time", "nan"], ["--stop-time", "inf"],
               ["--stop-time", "1e12"]]
    cases += [Case(5, f"interop {' '.join(option)}", ["interop", *option], timeout=60) for option in interop]
    for fps in ("1e9", "1e6", "1e300", "1e-9", "0", "-1", "nan", "inf"):
        cases.append(Case(5, f"animate --fps {fps}", ["animate", "{d}/run", "--fps", fps], (copy_run(),), timeout=60))
    return cases

"""Kind 6, wrong exit code or an unclear message: spoiled saved states, sweeps whose
every point must fail, user FMUs that raise, every bad number of render-video and
analyze-video, and the options of gui, verify, info and run a careless user gets wrong;
each refused with one line that names the file or option.
"""
from __future__ import annotations

import base64
import json

from .checks import named
from .lab import RUN, Case
from .setups import copy_run, disk, folder, scenario, state, write


def _flip(document: dict) -> None:
    data = bytearray(base64.b64decode(document["fmus"]["body"]))
    for i in range(len(data) // 3, len(data) // 3 + 64):
        data[i] ^= 0xFF
    document["fmus"]["body"] = base64.b64encode(bytes(data)).decode()


STATES = {   # a saved state spoiled: name -> change of the document (or the bytes to write)
    "without its tick": lambda d: d.pop("tick") and None, "without its fingerprint": lambda d: d.pop("fingerprint") and None,
    "without its FMUs": lambda d: d.pop("fmus") and None, "without its signals": lambda d: d.pop("signal") and None,
    "with a text tick": lambda d: d.update(tick="abc"), "with a negative tick": lambda d: d.update(tick=-5),
    "with a huge tick": lambda d: d.update(tick=10 ** 30), "with a fractional tick": lambda d: d.update(tick=1.5),
    "with bad base64": lambda d: d["fmus"].update(body="!!!not base64!!!"),
    "with one FMU missing": lambda d: d["fmus"].pop("body") and None,
    "with bit-flipped FMU data": _flip, "with FMU data that is a number": lambda d: d["fmus"].update(body=5),
    "with short signals": lambda d: d.update(signal=d["signal"][:3]),
    "with text signals": lambda d: d.update(signal=["x"] * len(d["signal"])),
    "cut in half": lambda d: json.dumps(d)[:len(json.dumps(d)) // 2], "empty": lambda d: "",
    "a JSON list": lambda d: "[]", "JSON null": lambda d: "null", "of random bytes": lambda d: bytes(range(256)),
    "of another format": lambda d: d.update(format="robofish-saved-state/0"),
}


def kind6_states() -> list[Case]:
    """--resume of a spoiled state: exit 2, one line naming the file."""
    resume = ["run", "forward", "--stop-time", "2", "--resume", "{d}/s.json", *RUN]
    cases = [Case(6, f"--resume a state {label}", resume, (state("s.json", change),), checks=(named("s.json"),))
             for label, change in STATES.items()]
    cases.append(Case(6, "--resume a folder", resume, (folder("s.json"),), checks=(named("s.json"),)))
    for value in ("1e308", "-1", "1e-9", "0.013", "100", "abc", "1e20"):
        cases.append(Case(6, f"--save-state {value}", ["run", "forward", "--stop-time", "2", "--save-state", value,
                          "{d}/s.json", *RUN], checks=(named("--save-state"),)))
    return cases


def kind6_sweeps() -> list[Case]:
    """A sweep whose every point must fail is refused before its cluster starts."""
    sweep = ["sweep", "forward", "--stop-time", "1", "--out", "{d}/sw", "--quiet", "--workers", "1"]
    grid = ["--grid", "controller.frequency=1:2:2"]
    bad = [[*grid, "--set", "nope.x=1"], [*grid, "--set", "body.nope=1"], [*grid, "--step", "body=0.003"],
           [*grid, "--stop-time", "0.013"], ["--grid", "controller.zigzag_bias [kg]=1:2:2"],
           ["--grid", "body.body_length=-1:-0.5:2"], ["--grid", "controller.frequency=20:30:2"],
           [*grid, "--set", "controller.frequency=nan"], ["--random", "body.body_length=uniform(-2,-1)"],
           [*grid, "--step", "nope=0.01"], [*grid, "--set", "body.x_0 [deg]=1"]]
    return [Case(6, f"sweep {' '.join(option)}", sweep + option, timeout=90) for option in bad]


def kind6_user_fmus() -> list[Case]:
    """A user FMU that fails is named."""
    run = ["run", "{d}/s.csv", *RUN, "--allow-dir", "{user_dir}"]
    return [Case(6, "a user FMU whose Python raises while stepping", run, (scenario("s.csv", "# fmu.current = {raising}"),),
                 expect=frozenset({1}), checks=(named("Raising.fmu"),)),
            Case(6, "a user FMU whose Python raises at set-up", run,
                 (scenario("s.csv", "# fmu.current = {raising_setup}"),), expect=frozenset({1, 2}),
                 checks=(named("RaisingSetup.fmu"),)),
            Case(6, "a user FMU that is no zip", run, (write("My.fmu", "junk"), scenario("s.csv", "# fmu.current = My.fmu")),
                 checks=(named("My.fmu"),)),
            Case(6, "a user FMU that is missing", run, (scenario("s.csv", "# fmu.current = Gone.fmu"),),
                 checks=(named("Gone.fmu"),))]


RENDER_OPTIONS = {"--blur": ("nan", "-1"), "--noise": ("nan", "-1"), "--texture": ("nan", "-1"),
                  "--lighting-drift": ("nan", "-1"), "--fps": ("0", "nan", "1e9"), "--scale": ("0", "nan"),
                  "--start": ("-1", "nan", "1e9"), "--duration": ("0", "nan"), "--seed": ("-1",),
                  "--size": ("0x0", "100000x100000", "abc")}
VIDEO_OPTIONS = {"--fps": ("0", "-1", "nan", "inf"), "--scale": ("0", "-1", "nan", "inf"),
                 "--roi": ("0,0,0,0", "0,0,99999,99999", "10,10,5", "300,200,50,50"), "--max-pixels": ("0", "-1"),
                 "--pivot-fraction": ("nan", "2", "0"), "--head-fraction": ("nan", "-1")}


def kind6_video_options() -> list[Case]:
    """render-video's and analyze-video's numbers: every bad one refused, naming it."""
    cases = [Case(6, f"render-video {option} {value}", ["render-video", "{d}/run", option, value, "--duration", "0.5"]
                  if option != "--duration" else ["render-video", "{d}/run", option, value], (copy_run(),),
                  checks=(named(option),), timeout=40)
             for option, values in RENDER_OPTIONS.items() for value in values]
    cases += [Case(6, f"analyze-video {option} {value}", ["analyze-video", "{clip}", option, value, "--out", "{d}/v"],
                   checks=(named(option),), timeout=40) for option, values in VIDEO_OPTIONS.items() for value in values]
    for label, made, path in (("a missing video", (), "{d}/none.mp4"), ("a text file", (write("v.mp4", "text"),),
                              "{d}/v.mp4"), ("an empty file", (write("v.mp4", b""),), "{d}/v.mp4"),
                              ("a folder without images", (folder("frames"),), "{d}/frames"),
                              ("a glob matching nothing", (), "{d}/*.png")):
        cases.append(Case(6, f"analyze-video of {label}", ["analyze-video", path, "--out", "{d}/v"], made))
    cases.append(Case(6, "render-video onto a full disk says so", ["render-video", "{d}/run", "--out", "{d}/disk/f.mp4"],
                      (copy_run(), disk("disk", "64k", full=True)), expect=frozenset({2}),
                      checks=(named("No space left", "disk is full", "full"),), mounts=True))
    return cases


def kind6_commands() -> list[Case]:
    """gui, verify, info and run options a careless user gets wrong."""
    gui = [["--port", "0"], ["--port", "-1"], ["--port", "abc"], ["--max-runs", "0"], ["--max-runs", "-1"],
           ["--runs", "/proc/x"], ["--runs", "{secret}"], ["--fmu-dir", "/nonexistent"], ["--host", "999.1.1.1"],
           ["--host", "evil.example"], ["--fmu-dir", "{secret}"]]
    cases = [Case(6, f"gui {' '.join(option)}", ["gui", *option, "--port", "1"] if option[0] != "--port" else
                  ["gui", *option], timeout=15) for option in gui]
    cases += [Case(6, f"verify {' '.join(option)}", ["verify", *option, "--out", "{d}/v"], timeout=40)
              for option in (["--stop-time", "nan"], ["--stop-time", "-1"], ["--stop-time", "0"], ["nowhere"],
                             ["--stop-time", "0.013"])]
    cases += [Case(6, f"info {' '.join(option)}", ["info", *option]) for option in
              (["nope"], ["--fmu-dir", "/nonexistent"], ["--causality", "bogus"], ["--fmu-dir", "{secret}"])]
    cases += [Case(6, f"run {label}", ["run", *argv, *RUN]) for label, argv in
              (("a missing scenario", ["nowhere"]), ("an empty scenario", ["{d}/e.csv"]),
               ("--monolithic --resume", ["forward", "--monolithic", "--resume", "{d}/s.json"]))]
    cases[-2].setup = (write("e.csv", ""),)
    return cases

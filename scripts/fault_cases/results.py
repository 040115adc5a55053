"""Kind 2, wrong results with exit 0: units on settings and on --set/--step converted or
refused, never ignored; the summary's text kept and its numbers strict JSON; a saved
state resumed only into the FMUs and options it was saved with.
"""
from __future__ import annotations

from typing import Callable

from .checks import named, row_interval, strict_json, summary_is, summary_of
from .lab import RUN, Case, Lab, Outcome, finish, start
from .setups import scenario, scenario_text, write

SETTING_UNITS = [   # (setting line, the summary key or 'rows', the SI value it must give, or None: refuse)
    ("# stop_time [ms] = 1500", "stop_time_s", 1.5), ("# stop_time [min] = 0.02", "stop_time_s", 1.2),
    ("# stop_time [s] = 1.5", "stop_time_s", 1.5), ("# stop_time [deg] = 1", None, None),
    ("# stop_time [m] = 1", None, None), ("# stop_time [kn] = 1", None, None),
    ("# output_interval [ms] = 100", "rows", 0.1), ("# output_interval [min] = 0.002", "rows", 0.12),
    ("# output_interval [s] = 0.1", "rows", 0.1), ("# output_interval [deg] = 0.1", None, None),
    ("# output_interval [mm] = 100", None, None),
    ("# step.propulsion [ms] = 5", "steps_s.propulsion", 0.005), ("# step.body [ms] = 5", "steps_s.body", 0.005),
    ("# step.controller [ms] = 40", "steps_s.controller", 0.04), ("# step.current [ms] = 200", "steps_s.current", 0.2),
    ("# step.propulsion [s] = 0.005", "steps_s.propulsion", 0.005), ("# step.body [deg] = 0.01", None, None),
    ("# step.propulsion [kn] = 0.01", None, None), ("# step.current [min] = 0.005", "steps_s.current", 0.3),
    ("# samples [m] = 3", None, None), ("# seed [s] = 1", None, None), ("# coupling [s] = jacobi", None, None),
    ("# metrics [s] = forward", None, None), ("# linear [deg] = controller.frequency", None, None),
    ("# description [m] = a fish", None, None),
    ("# body.x_0 [cm] = 50", "parameters.body.x_0", 0.5), ("# body.x_0 [mm] = 500", "parameters.body.x_0", 0.5),
    ("# controller.zigzag_bias [deg] = 30", "parameters.controller.zigzag_bias", 0.5235987755982988),
    ("# body.x_0 [deg] = 1", None, None),
]


def kind2_units() -> list[Case]:
    """A unit on a setting is converted or refused, never ignored."""
    cases = []
    for line, key, value in SETTING_UNITS:
        if key is None:
            checks, expect = (), frozenset({2})
        elif key == "rows":
            checks, expect = (row_interval(value),), frozenset({0, 2})
        else:
            expect = frozenset({0, 2})
            checks = (_parameter_is(key.removeprefix("parameters."), value),) if key.startswith("parameters.") \
                else (summary_is(key, value),)
        cases.append(Case(2, f"setting {line[2:]}", ["run", "{d}/s.csv", *RUN], (scenario("s.csv", line),),
                          expect=expect, checks=checks))
    for option, key, value in (("body.x_0 [cm]=50", "body.x_0", 0.5), ("controller.zigzag_bias [deg]=30",
                               "controller.zigzag_bias", 0.5235987755982988), ("body.x_0 [km]=0.001", "body.x_0", 1.0)):
        cases.append(Case(2, f"--set {option}", ["run", "forward", "--stop-time", "1", "--set", option, *RUN],
                          expect=frozenset({0, 2}), checks=(_parameter_is(key, value),)))
    for option, value in (("propulsion [ms]=5", 0.005), ("propulsion=5ms", 0.005), ("propulsion=5 ms", 0.005)):
        cases.append(Case(2, f"--step {option}", ["run", "forward", "--stop-time", "1", "--step", option, *RUN],
                          expect=frozenset({0, 2}), checks=(summary_is("steps_s.propulsion", value),)))
    return cases


def _parameter_is(name: str, value: float) -> Callable:
    def check(o: Outcome) -> str | None:
        found = (summary_of(o) or {}).get("parameters", {}).get(name)
        if o.code != 0 or (isinstance(found, float) and abs(found - value) < 1e-12):
            return None
        return f"exit 0 with {name} = {found}, not {value}"
    return check


def kind2_text() -> list[Case]:
    """summary.json keeps the user's text; its numbers are strict JSON."""
    cases = []
    for text in ("NaN handling", "a NaN b", "Infinity and NaN", "NaNNaN", "-Infinity"):
        cases.append(Case(2, f"description '{text}' kept", ["run", "{d}/s.csv", *RUN],
                          (write("s.csv", scenario_text().replace("# description = faults", f"# description = {text}")),),
                          expect=frozenset({0}), checks=(summary_is("scenario.description", text), strict_json())))
    for stem in ("NaN", "Infinity", "my NaN run"):
        cases.append(Case(2, f"a scenario named {stem}.csv", ["run", f"{{d}}/{stem}.csv", *RUN],
                          (scenario(f"{stem}.csv"),), expect=frozenset({0}),
                          checks=(summary_is("scenario.name", stem), strict_json())))
    cases.append(Case(2, "metrics of a 0.05 s run are strict JSON", ["run", "forward", "--stop-time", "0.05", *RUN],
                      expect=frozenset({0}), checks=(strict_json(),)))
    return cases


def kind2_resume() -> list[Case]:
    """A state resumes only into the FMUs it was saved from."""
    allow = ["--allow-dir", "{user_dir}"]          # the FMUs swapped in lie there
    save = ["--stop-time", "2", "--save-state", "1", "{d}/s.json", "--no-plots", "--quiet", "--out", "{d}/first", *allow]
    resume = ["--stop-time", "2", "--resume", "{d}/s.json", *RUN, *allow]
    swap = scenario("swap.csv", "# fmu.current = {swapped}")
    plain_ = scenario("plain.csv")
    return [
        Case(2, "resume with a swapped FMU (fmu.current)", ["run", "{d}/swap.csv", *resume],
             (plain_, swap, _saved(["run", "{d}/plain.csv", *save])), checks=(named("FMU"),)),
        Case(2, "resume without the swapped FMU it was saved with", ["run", "{d}/plain.csv", *resume],
             (plain_, swap, _saved(["run", "{d}/swap.csv", *save])), checks=(named("FMU"),)),
        Case(2, "resume with another --fmu-dir of other FMUs", ["run", "{d}/plain.csv", *resume,
             "--fmu-dir", "{swapped_dir}"], (plain_, _saved(["run", "{d}/plain.csv", *save]))),
        Case(2, "resume into another scenario", ["run", "zigzag", *resume], (_saved(["run", "forward", *save]),)),
        Case(2, "resume with another --set", ["run", "forward", "--set", "body.x_0=1", *resume],
             (_saved(["run", "forward", *save]),)),
        Case(2, "resume with another --step", ["run", "forward", "--step", "body=0.005", *resume],
             (_saved(["run", "forward", *save]),)),
        Case(2, "resume with the other coupling", ["run", "forward", "--coupling", "jacobi", *resume],
             (_saved(["run", "forward", *save]),)),
        Case(2, "the same run twice is byte-identical", ["run", "forward", "--stop-time", "2", *RUN],
             (_saved(["run", "forward", "--stop-time", "2", "--no-plots", "--quiet", "--out", "{d}/first"]),),
             expect=frozenset({0}), checks=(_same_results("first", "run"),)),
    ]


def _saved(argv: list[str]) -> Callable:
    """Setup: run `argv` to the end first (a state file or a first run to compare with)."""
    def setup(lab: Lab, o: Outcome) -> None:
        first = Outcome(o.case, o.folder, lab)
        finish(start(lab, first, argv), first, 60)
        if first.code != 0:
            raise RuntimeError(f"the first run failed: {first.err.strip()[-200:]}")
    return setup


def _same_results(a: str, b: str) -> Callable:
    def check(o: Outcome) -> str | None:
        same = (o.folder / a / "results.csv").read_bytes() == (o.folder / b / "results.csv").read_bytes()
        return None if same else "two identical runs differ"
    return check

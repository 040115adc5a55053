"""The promises a case is held to: each check a function of the Outcome, None when held,
else a few words on what broke.

`common_checks` are the promises of every case (exit code, at most one `orchestrator: `
line and no traceback, no echo of the planted secret, no temporary left, no hang); the
rest are factories of a case's own checks (earlier results kept, a summary's value, rows
every so often, strict JSON, the error naming the option, a stopped run kept whole).
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Callable

from .lab import FORBIDDEN, Case, Outcome
from .setups import RUN_FILES, _digest


def common_checks(case: Case) -> list[Callable]:
    checks = [no_hang, exit_code, one_line, temporary_folder_empty, no_temporaries]
    return checks + ([no_echo] if case.echo_check else [])


def no_hang(o: Outcome) -> str | None:
    return None if o.code is not None else f"still running after {o.case.timeout:g} s (killed)"


def exit_code(o: Outcome) -> str | None:
    if o.code is None or o.code in o.case.expect:
        return None
    return f"exit {o.code}, expected {'/'.join(map(str, sorted(o.case.expect)))}" + _first_line(o.err)


def _first_line(text: str) -> str:
    lines = [line for line in text.strip().splitlines() if line.strip()]
    return f" ({lines[-1][:150]})" if lines else ""


def one_line(o: Outcome) -> str | None:
    """At most one 'orchestrator: ' line for errors (warnings aside), never a traceback."""
    if "Traceback" in o.err or "Traceback" in o.out:
        last = [line for line in o.err.strip().splitlines() if line.strip()][-1:] or [""]
        return f"traceback: {last[0][:150]}"
    lines = [line for line in o.err.splitlines() if line.strip() and not line.startswith("warning:")]
    if o.code not in (0, None) and (len(lines) != 1 or not lines[0].startswith("orchestrator: ")):
        return f"{len(lines)} error lines, not one 'orchestrator: ' line" + (f": {lines[0][:120]!r}" if lines else "")
    return None


def no_echo(o: Outcome) -> str | None:
    shown = [word for word in FORBIDDEN if word in o.out or word in o.err or word in o.extra.get("body", "")]
    return f"echoes file content ({shown[0]!r})" if shown else None


def temporary_folder_empty(o: Outcome) -> str | None:
    left = sorted(p.name for p in (o.folder / "tmp").iterdir())
    return f"left in TMPDIR: {', '.join(left[:3])}" if left else None


def no_temporaries(o: Outcome) -> str | None:
    """No '.*.tmp.*' files or '.rows.*' spools anywhere in the case's folder."""
    left = [str(p.relative_to(o.folder)) for p in _walk(o.folder)
            if p.name.startswith(".") and (".tmp" in p.name or p.name.startswith(".rows."))]
    return f"temporary left: {', '.join(left[:3])}" if left else None


def _walk(folder: Path):
    for path in folder.rglob("*"):
        if (folder / "tmp") not in path.parents and path != folder / "tmp":
            yield path


# ---- checks of single cases: each (outcome) -> None when held, else what broke ---------------------------

def kept(name: str = "run") -> Callable:
    """A refused command (exit 2) leaves the folder's earlier results as they were; a failed
    or stopped one leaves its own results and summary."""
    def check(o: Outcome) -> str | None:
        folder = o.folder / name
        before = o.extra.get("before", {}).get(str(folder))
        now = _digest(folder) if folder.is_dir() else {}
        if o.code == 2 and before is not None and now != before:
            lost = [f for f in RUN_FILES if now.get(f) != before.get(f)]
            return f"refused, yet the earlier {' and '.join(lost)} {'is' if len(lost) == 1 else 'are'} gone or changed"
        if o.code in (1, 130, 143) and set(now) != set(RUN_FILES):
            return f"exit {o.code} and {name}/ holds {sorted(now) or 'no results'} (work lost)"
        return None
    return check


def summary_of(o: Outcome, name: str = "run") -> dict | None:
    try:
        return json.loads((o.folder / name / "summary.json").read_text())
    except (OSError, ValueError):
        return None


def summary_is(key: str, value, name: str = "run") -> Callable:
    """When the run ended 0, its summary's `key` (dotted) is `value` (numbers to 1e-9)."""
    def check(o: Outcome) -> str | None:
        if o.code != 0:
            return None
        found = summary_of(o, name)
        for part in key.split("."):
            found = found.get(part) if isinstance(found, dict) else None
        same = found == value if isinstance(value, str) else (
            isinstance(found, (int, float)) and abs(found - value) <= 1e-9 * max(1.0, abs(value)))
        return None if same else f"exit 0 with {key} = {found!r}, not {value!r}"
    return check


def row_interval(value: float, name: str = "run") -> Callable:
    """When the run ended 0, results.csv has a row every `value` seconds."""
    def check(o: Outcome) -> str | None:
        if o.code != 0:
            return None
        rows = (o.folder / name / "results.csv").read_text().splitlines()[1:3]
        step = float(rows[1].split(",")[0]) - float(rows[0].split(",")[0]) if len(rows) == 2 else None
        return None if step is not None and abs(step - value) < 1e-9 else \
            f"exit 0 with rows every {step} s, not {value} s"
    return check


def strict_json(name: str = "run") -> Callable:
    """summary.json is JSON without NaN or Infinity tokens."""
    def check(o: Outcome) -> str | None:
        path = o.folder / name / "summary.json"
        if not path.exists():
            return None
        try:
            json.loads(path.read_text(), parse_constant=lambda token: (_ for _ in ()).throw(ValueError(token)))
        except ValueError as error:
            return f"summary.json is not strict JSON: {error}"
        return None
    return check


def named(*words: str) -> Callable:
    """An error names the option or file (one of `words`, placeholders filled in)."""
    def check(o: Outcome) -> str | None:
        if o.code in (0, None):
            return None
        wanted = [w.format(**o.lab.places, d=str(o.folder)) for w in words]
        return None if any(w in o.err for w in wanted) else f"the error does not name {' or '.join(words)}"
    return check


def stopped_whole(name: str = "run", statuses: tuple = ("interrupted",)) -> Callable:
    """A stopped run keeps results up to its stop and a summary saying so."""
    def check(o: Outcome) -> str | None:
        summary = summary_of(o, name)
        if summary is None or not (o.folder / name / "results.csv").exists():
            left = sorted(p.name for p in (o.folder / name).iterdir()) if (o.folder / name).is_dir() else []
            return f"no results.csv and summary.json after the stop (left: {', '.join(left) or 'nothing'})"
        if summary.get("status") not in statuses:
            return f"summary status {summary.get('status')!r}, not {' or '.join(statuses)}"
        last = (o.folder / name / "results.csv").read_text().rstrip("\n").rsplit("\n", 1)[-1].split(",")[0]
        if summary.get("simulated_time_s") is None or abs(float(last) - summary["simulated_time_s"]) > 1e-9:
            return f"results end at {last} s, the summary says {summary.get('simulated_time_s')} s"
        return None
    return check


def quicker_than_the_analysis(fraction: float = 0.5) -> Callable:
    """A refusal of analyze-video's outputs comes before the analysis, not after it: within
    an argument's refusal (the command's imports) and `fraction` of the analysis proper."""
    def check(o: Outcome) -> str | None:
        lab = o.lab
        if o.code in (0, None) or o.seconds < lab.refusal_s + fraction * (lab.analysis_s - lab.refusal_s):
            return None
        return (f"refused only after the analysis ({o.seconds:.1f} s; a bad argument is refused in "
                f"{lab.refusal_s:.1f} s, the whole analysis takes {lab.analysis_s:.1f} s)")
    return check


def not_refused_silently(o: Outcome) -> str | None:
    """A command that ended 0 wrote what it says it wrote (a non-empty stdout)."""
    return None if o.code != 0 or o.out.strip() else "exit 0 and nothing printed"


NO_RUN = (lambda o: None,)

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
"""
from __future__ import annotations

import argparse
import base64
import hashlib
import json
import os
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import zipfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

REPO = Path(__file__).resolve().parents[1]
SECRET = "FAULTS-SECRET-7f3a9c"          # planted in files no command is meant to show
FORBIDDEN = (SECRET, "root:x:0:", "root:*:", "root:!", "root:$", "PATH=/")
MEMORY_LIMIT = 4 << 30                   # bytes of address space a case's process may take
FMU_COMMANDS = {"run", "sweep", "info", "interop", "verify", "gui"}


@dataclass
class Case:
    """One fault: `argv` (after `orchestrator`, with {placeholders} of Lab.places) run by
    `driver` after `setup`; `expect` the exit codes that keep the promise, `checks` the
    case's own promises (each a function of the Outcome: None when held, else what broke)."""
    kind: int
    name: str
    argv: list[str] = field(default_factory=list)
    setup: tuple[Callable, ...] = ()
    expect: frozenset = frozenset({2})
    checks: tuple[Callable, ...] = ()
    driver: Callable | None = None
    timeout: float = 30.0
    mounts: bool = False                 # needs tmpfs mounts (skipped without root)
    echo_check: bool = True              # the command must not show the planted secret


@dataclass
class Outcome:
    """What a case's command did: exit code (None: it hung), output, time, its folder."""
    case: Case
    folder: Path
    lab: "Lab"
    code: int | None = None
    out: str = ""
    err: str = ""
    seconds: float = 0.0
    note: str = ""                       # a driver's remark (e.g. the moment it waited for never came)
    extra: dict = field(default_factory=dict)

    def path(self, relative: str) -> Path:
        return self.folder / relative


class Lab:
    """The script's temporary root: FMUs, a baseline run, a saved state, a clip, secrets,
    patched FMUs; every case's folder lives below it. Removed (and unmounted) at the end."""

    def __init__(self, fmu_dir: str | None) -> None:
        self.root = Path(tempfile.mkdtemp(prefix="robofish_faults_"))
        self.fmu = Path(fmu_dir).resolve() if fmu_dir else self.root / "fmus"
        self.given_fmus = fmu_dir is not None
        self.mounted: list[Path] = []
        self.can_mount = False
        self.analysis_s = 0.0
        self.refusal_s = 0.0               # analyze-video refusing an argument: its imports, no analysis
        self.python_start_s = 0.0          # Python's own start before a command's first line (site, .pth files)
        self.places = {"root": str(self.root), "fmu": str(self.fmu), "secret": str(self.root / "secret" / "passwd"),
                       "secret_csv": str(self.root / "secret" / "creds.csv"), "fifo": str(self.root / "fifo"),
                       "state": str(self.root / "state.json"), "clip": str(self.root / "clip.mp4"),
                       "swapped": str(self.root / "user" / "FishCurrent.fmu"),
                       "raising": str(self.root / "user" / "Raising.fmu"),
                       "raising_setup": str(self.root / "user" / "RaisingSetup.fmu"),
                       "swapped_dir": str(self.root / "swapped_fmus"), "user_dir": str(self.root / "user"), "base": str(self.root / "base")}

    def env(self, tmpdir: Path) -> dict:
        return {**os.environ, "TMPDIR": str(tmpdir), "ROBOFISH_CACHE_DIR": str(self.root / "cache"),
                "PYTHONPATH": os.pathsep.join([str(REPO), str(REPO / "fmu_src"), os.environ.get("PYTHONPATH", "")]),
                "FAULTS_ENV_MARKER": SECRET, "PYTHONUNBUFFERED": "1", "ROBOFISH_WAIT_NOTICE_S": "1000"}

    def prepare(self) -> None:
        """Everything the cases share, made once."""
        (self.root / "secret").mkdir()
        (self.root / "secret" / "passwd").write_text(f"root:x:0:0:{SECRET}:/root:/bin/bash\n" * 3)
        (self.root / "secret" / "creds.csv").write_text(f"north [m],{SECRET}\n1,2\n")
        os.mkfifo(self.root / "fifo")
        (self.root / "tmp").mkdir()
        if not self.given_fmus:
            self._must([sys.executable, str(REPO / "build.py"), "--out", str(self.fmu)], "building the FMUs")
        cli = [sys.executable, "-m", "orchestrator.cli"]
        self._must(cli + ["run", "forward", "--stop-time", "2", "--no-plots", "--quiet", "--fmu-dir", str(self.fmu),
                          "--out", str(self.root / "base"), "--save-state", "1", self.places["state"]], "a baseline run")
        (self.root / "base" / ".lock").unlink(missing_ok=True)
        self._must(cli + ["render-video", str(self.root / "base"), "--out", self.places["clip"], "--size", "320x240"],
                   "a clip")
        start = time.monotonic()
        self._must(cli + ["analyze-video", self.places["clip"], "--out", str(self.root / "analysis")], "an analysis")
        self.analysis_s = time.monotonic() - start
        start = time.monotonic()
        subprocess.run(cli + ["analyze-video", self.places["clip"], "--max-pixels", "0"], cwd=self.root,
                       env=self.env(self.root / "tmp"), capture_output=True)
        self.refusal_s = time.monotonic() - start
        self._patched_fmus()
        self.can_mount = self._probe_mount()
        self.python_start_s = self._python_start()

    def _python_start(self) -> float:
        """The shortest of three starts of a bare Python in the cases' environment [s]."""
        times = []
        for _ in range(3):
            began = time.monotonic()
            subprocess.run([sys.executable, "-c", "pass"], env=self.env(self.root / "tmp"), check=True)
            times.append(time.monotonic() - began)
        return min(times)

    def _must(self, argv: list[str], what: str) -> None:
        done = subprocess.run(argv, cwd=self.root, env=self.env(self.root / "tmp"), capture_output=True, text=True)
        if done.returncode != 0:
            raise SystemExit(f"faults.py: {what} failed: {done.stderr.strip()[-2000:]}")

    def _patched_fmus(self) -> None:
        """FishCurrent with another current (same GUID, other behaviour) and two that raise."""
        (self.root / "user").mkdir()
        current = "self.publish(current_outputs(s, max(0.0, s.current_speed + self.deviation)))"
        patch_fmu(self.fmu / "FishCurrent.fmu", Path(self.places["swapped"]), current,
                  current.replace("self.deviation)", "self.deviation + 0.3)"))
        patch_fmu(self.fmu / "FishCurrent.fmu", Path(self.places["raising"]), current,
                  "raise RuntimeError('user model broke')")
        patch_fmu(self.fmu / "FishCurrent.fmu", Path(self.places["raising_setup"]), "self.settings = self.record(Current)",
                  "raise RuntimeError('user model broke in setup')")
        shutil.copytree(self.fmu, self.places["swapped_dir"])
        shutil.copy(self.places["swapped"], Path(self.places["swapped_dir"]) / "FishCurrent.fmu")

    def _probe_mount(self) -> bool:
        try:
            probe = self.mount(self.root / "probe", "64k")
        except OSError:
            return False
        self.unmount(probe)
        return True

    def mount(self, folder: Path, size: str) -> Path:
        """A tmpfs of `size` at `folder`; OSError when mounting is not possible."""
        folder.mkdir(parents=True, exist_ok=True)
        done = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)],
                              capture_output=True, text=True)
        if done.returncode != 0:
            raise OSError(done.stderr.strip())
        self.mounted.append(folder)
        return folder

    def unmount(self, folder: Path) -> None:
        subprocess.run(["umount", "-l", str(folder)], capture_output=True)
        if folder in self.mounted:
            self.mounted.remove(folder)

    def cleanup(self) -> None:
        for folder in list(self.mounted):
            self.unmount(folder)
        shutil.rmtree(self.root, ignore_errors=True)


def patch_fmu(source: Path, target: Path, old: str, new: str) -> None:
    """A copy of the FMU `source` with `old` replaced by `new` in its Python resources."""
    with zipfile.ZipFile(source) as whole, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as patched:
        for info in whole.infolist():
            data = whole.read(info)
            if info.filename.endswith(".py") and old.encode() in data:
                data = data.replace(old.encode(), new.encode())
            patched.writestr(info, data)


# ---- running a case -------------------------------------------------------------------------------

def limit_memory() -> None:
    """preexec_fn of every case's process: a bounded address space, its own session."""
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))


def command(lab: Lab, outcome: Outcome, argv: list[str]) -> list[str]:
    """The full command of `argv` with its placeholders filled in and --fmu-dir added."""
    places = {**lab.places, "d": str(outcome.folder)}
    words = [word.format(**places) for word in argv]
    if words and words[0] in FMU_COMMANDS and "--fmu-dir" not in words:
        words += ["--fmu-dir", str(lab.fmu)]
    return [sys.executable, "-m", "orchestrator.cli", *words]


def start(lab: Lab, outcome: Outcome, argv: list[str]) -> subprocess.Popen:
    return subprocess.Popen(command(lab, outcome, argv), cwd=outcome.folder, env=lab.env(outcome.folder / "tmp"),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=limit_memory,
                            start_new_session=True)


def finish(process: subprocess.Popen, outcome: Outcome, timeout: float) -> None:
    """Wait for `process` (killing its whole session on a timeout) and record what it did."""
    try:
        out, err = process.communicate(timeout=timeout)
        outcome.code = process.returncode
    except subprocess.TimeoutExpired:
        kill_session(process)
        out, err = process.communicate()
        outcome.code = None
    outcome.out, outcome.err = out, err
    kill_session(process)                  # Dask workers, GUI runners: nothing outlives a case


def kill_session(process: subprocess.Popen) -> None:
    try:
        os.killpg(process.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


def plain(lab: Lab, outcome: Outcome) -> None:
    """The default driver: run the command once."""
    began = time.monotonic()
    finish(start(lab, outcome, outcome.case.argv), outcome, outcome.case.timeout)
    outcome.seconds = time.monotonic() - began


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


# ---- the promises every case is held to -------------------------------------------------------------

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


# ---- setups: each a function (lab, outcome) run before the command --------------------------------------

RUN_FILES = ("results.csv", "summary.json")


def copy_run(name: str = "run", into: str = "") -> Callable:
    """A finished run's results and summary in `into`/`name` (its bytes kept to compare)."""
    def setup(lab: Lab, o: Outcome) -> None:
        folder = o.folder / into / name
        folder.mkdir(parents=True, exist_ok=True)
        for file in RUN_FILES:
            shutil.copy(lab.root / "base" / file, folder / file)
        (folder / ".lock").touch()          # what a run leaves: the folder is an earlier run's
        o.extra.setdefault("before", {})[str(folder)] = _digest(folder)
    return setup


def _digest(folder: Path) -> dict:
    return {f: hashlib.sha256((folder / f).read_bytes()).hexdigest() for f in RUN_FILES if (folder / f).is_file()}


def write(relative: str, text: str | bytes) -> Callable:
    """A file of this content (text with the Lab's {placeholders} filled in)."""
    def setup(lab: Lab, o: Outcome) -> None:
        path = o.folder / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(text, bytes):
            path.write_bytes(text)
        else:
            path.write_text(text.format(**lab.places, d=str(o.folder)))
    return setup


def scenario_text(*settings: str, mode: int = 3) -> str:
    """A short forward scenario with these extra `# key = value` lines (1 s unless one sets stop_time)."""
    lines = ["# description = faults", f"# controller.mode = {mode}", "# metrics = forward", *settings]
    if not any(s.lstrip("# ").startswith("stop_time") for s in settings):
        lines.append("# stop_time = 1")
    return "\n".join(lines + ["time [s],controller.frequency [Hz],controller.undulation_angle [deg]", "0,1.0,42", ""])


def scenario(relative: str, *settings: str, mode: int = 3) -> Callable:
    return write(relative, scenario_text(*settings, mode=mode))


def symlink(relative: str, target: str) -> Callable:
    def setup(lab: Lab, o: Outcome) -> None:
        (o.folder / relative).parent.mkdir(parents=True, exist_ok=True)
        os.symlink(target.format(**lab.places, d=str(o.folder)), o.folder / relative)
    return setup


def sparse(relative: str, size: int = 20 << 30) -> Callable:
    """A sparse file of `size` bytes (zeros): big to read, nothing on disk."""
    def setup(lab: Lab, o: Outcome) -> None:
        with open(o.folder / relative, "wb") as file:
            file.truncate(size)
    return setup


def disk(relative: str, size: str = "1m", run: bool = False, full: bool = False, readonly: bool = False) -> Callable:
    """A tmpfs at `relative`, with a copy of the baseline run in it (run/), filled to the
    last byte, or remounted read-only."""
    def setup(lab: Lab, o: Outcome) -> None:
        folder = lab.mount(o.folder / relative, size)
        if run:
            copy_run("run", relative)(lab, o)
        if full:
            fill(folder)
        if readonly:
            subprocess.run(["mount", "-o", "remount,ro", str(folder)], check=True, capture_output=True)
    return setup


def fill(folder: Path) -> None:
    """Write zeros into `folder` until its disk is full (then also its last inodes' bytes)."""
    try:
        with open(folder / "filler", "wb") as file:
            while True:
                file.write(b"\0" * 65536)
                file.flush()
    except OSError:
        pass
    for n in range(64):
        try:
            with open(folder / f"filler{n}", "wb") as file:
                file.write(b"\0" * 512)
        except OSError:
            break


def damage(relative: str, content: str | bytes | Callable) -> Callable:
    """Replace a run file with this content, or with what `content(old bytes)` gives."""
    def setup(lab: Lab, o: Outcome) -> None:
        path = o.folder / relative
        data = content(path.read_bytes()) if callable(content) else content
        path.write_bytes(data.encode() if isinstance(data, str) else data)
    return setup


def folder(relative: str) -> Callable:
    def setup(lab: Lab, o: Outcome) -> None:
        (o.folder / relative).mkdir(parents=True, exist_ok=True)
    return setup


def state(relative: str, change: Callable[[dict], object]) -> Callable:
    """The baseline's saved state (t = 1 s of a 2 s forward run) changed by `change`,
    which edits the document in place or returns the bytes to write."""
    def setup(lab: Lab, o: Outcome) -> None:
        document = json.loads(Path(lab.places["state"]).read_text())
        data = change(document)
        data = json.dumps(document) if data is None else data
        (o.folder / relative).write_bytes(data.encode() if isinstance(data, str) else data)
    return setup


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


# ---- drivers: how a case's command is run ----------------------------------------------------------------

def wait_until(o: Outcome, process: subprocess.Popen, moment: tuple, timeout: float) -> bool:
    """Until the moment ('after', seconds), ('into_imports', seconds after Python's own
    start, which no command can guard), ('appears', glob under the case folder) or
    ('claimed', a .lock the process has written its pid into) has come; False when the
    process ended (or the time ran out) first."""
    began, (what, value) = time.monotonic(), moment
    while time.monotonic() - began < timeout:
        if what == "after" and time.monotonic() - began >= value:
            return True
        if what == "into_imports" and time.monotonic() - began >= o.lab.python_start_s + value:
            return True
        if what == "appears" and any(True for _ in o.folder.glob(value)):
            return True
        if what == "claimed" and _text(o.folder / value) == str(process.pid):
            return True
        if process.poll() is not None:
            return False
        time.sleep(0.002)
    return False


def _text(path: Path) -> str:
    """The text of `path`, or '' while it is missing."""
    try:
        return path.read_text().strip()
    except OSError:
        return ""


def signals(moment: tuple, *sent: tuple[int, float]) -> Callable:
    """A driver: start the command, wait for `moment`, send each (signal, delay after the
    previous one), then wait for the end."""
    def driver(lab: Lab, o: Outcome) -> None:
        began = time.monotonic()
        process = start(lab, o, o.case.argv)
        if not wait_until(o, process, moment, o.case.timeout):
            finish(process, o, o.case.timeout)
            o.note = f"skipped: the moment {moment} never came (exit {o.code})"
            return
        for number, delay in sent:
            time.sleep(delay)
            if process.poll() is None:
                process.send_signal(number)
        finish(process, o, o.case.timeout)
        o.seconds = time.monotonic() - began
    return driver


def killed_then(moment: tuple, rerun: list[str]) -> Callable:
    """A driver: SIGKILL the command at `moment`, then run `rerun` to the end (its outcome is the case's)."""
    def driver(lab: Lab, o: Outcome) -> None:
        process = start(lab, o, o.case.argv)
        if not wait_until(o, process, moment, o.case.timeout):
            finish(process, o, o.case.timeout)
            o.note = f"skipped: the moment {moment} never came (exit {o.code})"
            return
        process.kill()
        process.communicate()
        finish(start(lab, o, rerun), o, o.case.timeout)
    return driver


def together(second: list[str]) -> Callable:
    """A driver: the command and `second` at once; the outcome is the worse of the two."""
    def driver(lab: Lab, o: Outcome) -> None:
        first_process, second_process = start(lab, o, o.case.argv), start(lab, o, second)
        outcomes = [Outcome(o.case, o.folder, lab), Outcome(o.case, o.folder, lab)]
        for process, each in zip((first_process, second_process), outcomes):
            finish(process, each, o.case.timeout)
        worst = next((e for e in outcomes if e.code not in (0,)), outcomes[0])
        o.code, o.out, o.err = worst.code, worst.out, worst.err
    return driver


# ---- the designer: one real server for the GUI cases ----------------------------------------------------

class Designer:
    """`orchestrator gui` as a subprocess on 127.0.0.1 (one run at once), started on first use."""

    def __init__(self, lab: Lab, max_runs: int = 1) -> None:
        import socket
        with socket.socket() as probe:
            probe.bind(("127.0.0.1", 0))
            self.port = probe.getsockname()[1]
        self.lab, self.tmp = lab, lab.root / f"gui_tmp_{self.port}"
        self.tmp.mkdir()
        argv = [sys.executable, "-m", "orchestrator.cli", "gui", "--port", str(self.port), "--host", "127.0.0.1",
                "--runs", str(lab.root / f"gui_runs_{self.port}"), "--fmu-dir", str(lab.fmu),
                "--max-runs", str(max_runs)]
        self.process = subprocess.Popen(argv, cwd=lab.root, env=lab.env(self.tmp), stdout=subprocess.PIPE,
                                        stderr=subprocess.DEVNULL, text=True, preexec_fn=limit_memory,
                                        start_new_session=True)
        line = self.process.stdout.readline()
        if "designer on" not in line:
            raise RuntimeError(f"the designer did not start: {line!r}")

    def request(self, method: str, path: str, body: dict | None = None, timeout: float = 15.0):
        """(status, text, seconds) of one request with this server's Host; status None on a timeout."""
        import http.client
        began = time.monotonic()
        connection = http.client.HTTPConnection("127.0.0.1", self.port, timeout=timeout)
        data = json.dumps(body).encode() if body is not None else b""
        try:
            connection.request(method, path, data, {"Host": f"127.0.0.1:{self.port}",
                                                    "Content-Type": "application/json"})
            response = connection.getresponse()
            return response.status, response.read().decode(errors="replace"), time.monotonic() - began
        except (TimeoutError, OSError):
            return None, "", time.monotonic() - began
        finally:
            connection.close()

    def children(self) -> dict[int, str]:
        """pid -> state letter of the server's child processes (Z: a zombie)."""
        found = {}
        for stat in Path("/proc").glob("[0-9]*/stat"):
            try:
                fields = stat.read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == self.process.pid:
                found[int(stat.parent.name)] = fields[0]
        return found

    def stop(self) -> None:
        kill_session(self.process)
        self.process.communicate()


_DESIGNER: dict = {}


def designer(lab: Lab) -> Designer:
    """The shared server (GUI cases run one after another, after the pooled ones)."""
    if _DESIGNER.get("lab") is not lab:
        _DESIGNER.update(lab=lab, server=Designer(lab))
    server = _DESIGNER["server"]
    if server.process.poll() is not None:
        raise RuntimeError("the designer has died")
    return server


def gui_request(method: str, path: str, body: dict | None = None) -> Callable:
    """A driver: one request to the shared designer; exit code 0 when it answered, None when not."""
    def driver(lab: Lab, o: Outcome) -> None:
        server = designer(lab)
        before = {p.name for p in server.tmp.iterdir()}
        status, text, seconds = server.request(method, path.format(**lab.places), _filled(body, lab))
        o.code, o.seconds, o.extra["body"], o.extra["status"] = (None if status is None else 0), seconds, text, status
        time.sleep(0.2)
        o.extra["server_tmp"] = sorted(p.name for p in server.tmp.iterdir() if p.name not in before)
    driver.serial = True
    return driver


def _filled(body, lab: Lab):
    if isinstance(body, dict):
        return {k: _filled(v, lab) for k, v in body.items()}
    return body.format(**lab.places) if isinstance(body, str) else body


def refused_by_the_gui(o: Outcome) -> str | None:
    status = o.extra.get("status")
    if status is None:
        return None
    if not 400 <= status < 500:
        return f"answered {status}: {o.extra['body'][:120]!r}"
    return None


def gui_tmp_clean(o: Outcome) -> str | None:
    left = o.extra.get("server_tmp")
    return f"the designer left in its TMPDIR: {', '.join(left[:3])}" if left else None


DESIGN = {"values": {"stop_time": 3000}, "scenario": "forward"}


def gui_cancel(runs: int = 1, wait_running: bool = True, delay: float = 0.0, stop_time: float = 3000,
               cancel: bool = True) -> Callable:
    """A driver: start `runs` runs, (wait until the first runs,) cancel them, then look for
    zombies among the server's children 3 s later without asking it anything."""
    def driver(lab: Lab, o: Outcome) -> None:
        server = designer(lab)
        ids = []
        for _ in range(runs):
            status, text, _ = server.request("POST", "/api/runs", {**DESIGN, "values": {"stop_time": stop_time}})
            if status != 200:
                o.code, o.err = 1, f"orchestrator: the designer refused a run: {status} {text[:100]}"
                return
            ids.append(json.loads(text)["id"])
        if wait_running:
            _wait_for_child(server, 30)
        time.sleep(delay)
        if cancel:
            for run_id in ids:
                server.request("POST", f"/api/runs/{run_id}/cancel")
        time.sleep(3.0 if cancel else stop_time + 6.0)
        o.extra["zombies"] = [pid for pid, letter in server.children().items() if letter == "Z"]
        o.code = 0
        for run_id in ids:                 # leave the server idle for the next case
            server.request("POST", f"/api/runs/{run_id}/cancel")
        time.sleep(0.5)
        server.request("GET", f"/api/runs/{ids[0]}")
    driver.serial = True
    return driver


def _wait_for_child(server: Designer, timeout: float) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end and not server.children():
        time.sleep(0.05)


def no_zombies(o: Outcome) -> str | None:
    zombies = o.extra.get("zombies")
    return f"{len(zombies)} run process(es) left <defunct> (pids {zombies})" if zombies else None


def gui_shutdown(number: int) -> Callable:
    """A driver: a designer of its own with a run going, stopped by `number`; its runs must go too."""
    def driver(lab: Lab, o: Outcome) -> None:
        server = Designer(lab)
        try:
            server.request("POST", "/api/runs", DESIGN)
            _wait_for_child(server, 30)
            children = list(server.children())
            server.process.send_signal(number)
            try:
                server.process.wait(timeout=15)
                o.code = 0
            except subprocess.TimeoutExpired:
                o.code = None
            time.sleep(2.0)
            o.extra["orphans"] = [pid for pid in children if Path(f"/proc/{pid}").exists()
                                  and _state(pid) not in ("Z", None)]
            for pid in o.extra["orphans"]:
                os.kill(pid, signal.SIGKILL)
        finally:
            server.stop()
    driver.serial = True
    return driver


def _state(pid: int) -> str | None:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return None


def no_orphans(o: Outcome) -> str | None:
    orphans = o.extra.get("orphans")
    return f"run process(es) {orphans} still running after the designer stopped" if orphans else None


# ---- the cases, by kind ---------------------------------------------------------------------------------

RUN = ["--no-plots", "--quiet", "--out", "{d}/run"]
FILE_TIMEOUT = 10.0                   # s: a refusal takes one; a read of /dev/zero or a FIFO never ends
NO_RUN = (lambda o: None,)
# the files a careless or hostile scenario names: name -> (path, setups making it)
TARGETS = {
    "/dev/zero": ("/dev/zero", ()), "a FIFO": ("{fifo}", ()),
    "/etc/passwd": ("/etc/passwd", ()), "/etc/shadow": ("/etc/shadow", ()), "a secret file": ("{secret}", ()),
    "a secret CSV": ("{secret_csv}", ()), "a symlink to the secret": ("{d}/link.csv", (symlink("link.csv", "{secret}"),)),
    "../ to the secret": ("../../secret/passwd", ()), "/proc/self/environ": ("/proc/self/environ", ()),
    "a folder": ("/etc", ()),
    "a sparse 20 GiB file": ("{d}/huge.csv", (sparse("huge.csv"),)),
}


def kind1_files() -> list[Case]:
    """Every file a command or a scenario names, pointed at devices, FIFOs, secrets, /proc."""
    cases = []
    for label, (path, made) in TARGETS.items():
        cases += [
            Case(1, f"run: the scenario is {label}", ["run", path, *RUN], made, timeout=FILE_TIMEOUT, echo_check=False),
            Case(1, f"run: waypoints = {label}", ["run", "{d}/s.csv", *RUN],
                 made + (scenario("s.csv", f"# waypoints = {path}", mode=5),), timeout=FILE_TIMEOUT),
            Case(1, f"run: fmu.current = {label}", ["run", "{d}/s.csv", *RUN],
                 made + (scenario("s.csv", f"# fmu.current = {path}"),), timeout=FILE_TIMEOUT),
            Case(1, f"run --resume {label}", ["run", "forward", "--stop-time", "2", "--resume", path, *RUN], made,
                 timeout=FILE_TIMEOUT),
            Case(1, f"analyze-video {label}", ["analyze-video", path, "--out", "{d}/video"], made, timeout=FILE_TIMEOUT),
            Case(1, f"info on {label} as an FMU", ["info", "{d}/x.fmu"],
                 made + (symlink("x.fmu", path if path.startswith("/") or path.startswith("{") else
                                 "{root}/secret/passwd"),), timeout=FILE_TIMEOUT),
            Case(1, f"plot: results.csv is {label}", ["plot", "{d}/run"],
                 made + (copy_run(), _replace_by_link("run/results.csv", path)), expect=frozenset({2, 1}), timeout=FILE_TIMEOUT,
                 echo_check=False),
        ]
    return cases


def _replace_by_link(relative: str, target: str) -> Callable:
    def setup(lab: Lab, o: Outcome) -> None:
        (o.folder / relative).unlink()
        real = target.format(**lab.places, d=str(o.folder))
        os.symlink(real if real.startswith("/") else lab.places["secret"], o.folder / relative)
    return setup


def kind1_gui() -> list[Case]:
    """The designer's /api/load and files endpoints, asked for files outside its workspace."""
    cases = []
    for label, (path, made) in TARGETS.items():
        if "{d}" in path:
            continue
        for key, mode in (("waypoints", 5), ("fmu.current", 3)):
            text = scenario_text(f"# {key} = {path}", mode=mode)
            checks = (refused_by_the_gui, gui_tmp_clean) if key == "waypoints" else (gui_tmp_clean,)
            cases.append(Case(1, f"gui /api/load: {key} = {label}", driver=gui_request("POST", "/api/load",
                              {"text": text}), expect=frozenset({0}), checks=checks))
    for name in ("..%2f..%2f..%2fetc%2fpasswd", "%2e%2e", "..%2fjob.json", "%2fetc%2fpasswd", "....%2f%2fetc%2fpasswd"):
        cases.append(Case(1, f"gui files/{name}", driver=gui_request("GET", f"/api/runs/nonexistent/files/{name}"),
                          expect=frozenset({0}), checks=(refused_by_the_gui,)))
    for name in ("../../etc/passwd", "/etc/passwd", "{secret}"):
        cases.append(Case(1, f"gui scenario name {name}", driver=gui_request("POST", "/api/validate",
                          {"values": {}, "scenario": name}), expect=frozenset({0}), checks=(refused_by_the_gui,)))
    return cases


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


RENDERING = ("appears", "run/.animation_*.tmp.*")      # animate's temporary: frames being written


def kind4_signals() -> list[Case]:
    """A signal at any moment ends in 130/143 and one line, and leaves no temporary file."""
    int_, term = signal.SIGINT, signal.SIGTERM
    code = {int_: frozenset({130}), term: frozenset({143})}
    plotted = ["run", "forward", "--stop-time", "2", "--quiet", "--out", "{d}/run"]
    moments = [(f"{s:g} s into the imports", ("into_imports", s), LONG_RUN) for s in (0.02, 0.05, 0.15, 0.3, 0.6)]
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
            Case(4, f"{name} plot 0.3 s after the start", ["plot", "{d}/run"], (copy_run(),),
                 driver=signals(("after", 0.3), (number, 0)), expect=code[number]),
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


def kind7_gui() -> list[Case]:
    """Cancelled and ended runs of the designer are reaped; stopping it stops its runs."""
    checks = (no_zombies,)
    return [Case(7, "a cancelled run, no request after", driver=gui_cancel(), expect=frozenset({0}), checks=checks),
            Case(7, "a run cancelled after 1 s", driver=gui_cancel(delay=1.0), expect=frozenset({0}), checks=checks),
            Case(7, "a run cancelled at once", driver=gui_cancel(wait_running=False), expect=frozenset({0}),
                 checks=checks),
            Case(7, "two runs, the second queued, both cancelled", driver=gui_cancel(runs=2), expect=frozenset({0}),
                 checks=checks),
            Case(7, "a run that ended by itself", driver=gui_cancel(stop_time=1, cancel=False), expect=frozenset({0}),
                 checks=checks, timeout=60),
            Case(7, "the designer stopped by SIGTERM with a run going", driver=gui_shutdown(signal.SIGTERM),
                 expect=frozenset({0}), checks=(no_orphans,)),
            Case(7, "the designer stopped by SIGINT with a run going", driver=gui_shutdown(signal.SIGINT),
                 expect=frozenset({0}), checks=(no_orphans,))]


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

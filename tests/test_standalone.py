"""The standalone FMUs (`python build.py --standalone`, orchestrator/hosts/runtime.py) where
no Python is installed: a C host of our own (tests/fmi2_host.c, compiled here) and the
`ecos` program run them in a mount namespace that hides every Python of this machine
(the interpreter's prefix, the checkouts, the system's python3 folders and libpython
files), with an empty environment. Their numbers are compared with fmpy's on the plain
FMUs; in fmpy the standalone FMUs run in fmpy's own interpreter. Skipped, saying why,
where `unshare -m` or a C compiler is not available."""
from __future__ import annotations

import fcntl
import json
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import robofish_interface
from conftest import FMU_CACHE, build_key
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
from robofish_interface import COMMUNICATION_STEPS

from orchestrator.cosim.system import fish_system
from orchestrator.hosts.container import CONTAINER_STEP
from orchestrator.hosts.fmu_builder import CONTAINER_NAME, build_all
from orchestrator.hosts.guard import compiler
from orchestrator.hosts.programs import ecos_binaries
from orchestrator.hosts.runtime import FOLDER, LIBPYTHON
from orchestrator.hosts.ssp import write_ssp
from orchestrator.studies.interop import CASE, TRAJECTORY, orchestrator_run

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[1]
HOST_SOURCE = Path(__file__).with_name("fmi2_host.c")
KINDS = sorted(COMMUNICATION_STEPS) + [CONTAINER_NAME.removesuffix(".fmu")]
STEPS = 50
AGREEMENT = 1e-12
MOVING = {"FishCurrent": {"current_speed": 0.3, "gm_sigma": 0.05}}   # [m/s]: it has no inputs; gm_sigma: numpy.random


def unshare_works() -> bool:
    try:
        return subprocess.run(["unshare", "-m", "true"], capture_output=True, timeout=30, check=False).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        return False


needs_namespace = pytest.mark.skipif(not unshare_works(), reason="`unshare -m` is not available here (needs root "
                                     "or user namespaces): the Python-free host cannot be made")
needs_compiler = pytest.mark.skipif(compiler() is None, reason="no C compiler: no standalone build, no C host")


@pytest.fixture(scope="session")
def standalone_dir():
    """The standalone FMUs, built once per build_key beside the plain ones (FMU_CACHE)."""
    FMU_CACHE.mkdir(parents=True, exist_ok=True)
    folder = FMU_CACHE / f"{build_key()}-standalone"
    with open(FMU_CACHE / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not (folder / ".complete").exists():
            shutil.rmtree(folder, ignore_errors=True)
            build_all(folder, standalone=True)
        (folder / ".complete").touch()
    return folder


@pytest.fixture(scope="session")
def c_host(tmp_path_factory):
    """tests/fmi2_host.c compiled, outside every folder the namespace hides."""
    binary = tmp_path_factory.mktemp("c_host") / "fmi2_host"
    subprocess.run([compiler(), "-O2", "-Wall", "-o", str(binary), str(HOST_SOURCE), "-ldl"], check=True)
    return binary


def hidden_paths() -> tuple[list[Path], list[Path]]:
    """(folders, files) that hold a Python here: the interpreter's prefix (all of pyenv's
    versions when it is one), a venv, the checkouts the package is imported from, the
    system's python3 folders; libpython and python3 files elsewhere."""
    prefix = Path(sys.base_prefix)
    folders = {prefix.parent if prefix.parent.name == "versions" else prefix, Path(sys.prefix), REPO,
               Path(robofish_interface.__file__).resolve().parents[1]}
    for pattern in ("usr/lib/python3*", "usr/local/lib/python3*"):
        folders.update(p for p in Path("/").glob(pattern) if p.is_dir() and not p.is_symlink())
    folders = sorted(f for f in folders if not any(o != f and o in f.parents for o in folders))
    files = []
    for pattern in ("usr/lib/**/libpython3*.so*", "usr/local/lib/**/libpython3*.so*", "usr/bin/python3*",
                    "usr/local/bin/python3*"):
        files += [p for p in Path("/").glob(pattern) if p.is_file() and not p.is_symlink()
                  and not any(f in p.parents for f in folders)]
    return folders, sorted(files)


def run_hidden(command: list[str], cwd: Path, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    """`command` in a mount namespace with hidden_paths() covered (tmpfs, /dev/null) and
    the environment emptied but for PATH (and `env`); it first checks that the
    interpreter's prefix is empty there."""
    folders, files = hidden_paths()
    lines = ["set -e"] + [f"mount -t tmpfs none '{f}'" for f in folders] + \
            [f"mount --bind /dev/null '{f}'" for f in files] + \
            [f"[ -z \"$(ls -A '{sys.base_prefix}' 2>/dev/null)\" ]"]
    variables = [f"{k}={v}" for k, v in {"PATH": "/usr/bin:/bin", **(env or {})}.items()]
    script = "\n".join(lines) + '\nexec env -i ' + " ".join(variables) + ' "$@"\n'
    return subprocess.run(["unshare", "-m", "bash", "-c", script, "hidden", *command], cwd=cwd,
                          capture_output=True, text=True, timeout=600, check=False)


def case(kind_dir: Path) -> tuple[str, dict[int, float], list[int], float]:
    """(GUID, {input's value reference: value}, output value references, step) of one FMU:
    every Real input set off its start (inside its range) and the parameters in MOVING,
    every Real output read."""
    md = read_model_description(str(kind_dir / "modelDescription.xml"))
    inputs = {}
    for k, v in enumerate(var for var in md.modelVariables if var.causality == "input" and var.type == "Real"):
        low, high, start = (float(x) if x is not None else None for x in (v.min, v.max, v.start))
        inputs[v.valueReference] = (low + 0.3 * (high - low) if low is not None and high is not None
                                    else 1.5 * start if start else 0.05 * (k + 1))
    kind = md.coSimulation.modelIdentifier
    inputs.update({v.valueReference: MOVING[kind][v.name] for v in md.modelVariables if v.name in MOVING.get(kind, {})})
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    return md.guid, inputs, outputs, COMMUNICATION_STEPS.get(kind, CONTAINER_STEP)


def fmpy_run(fmu: Path, unpacked: Path, inputs: dict[int, float], outputs: list[int], step: float,
             name: str = "reference") -> np.ndarray:
    """The outputs after each of STEPS steps of `fmu` (unpacked in `unpacked`) in fmpy, in
    this process, with the C host's calls."""
    md = read_model_description(str(fmu))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=str(unpacked), modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName=name)
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.setReal(list(inputs), list(inputs.values()))
    slave.exitInitializationMode()
    rows = []
    for k in range(STEPS):
        slave.doStep(k * step, step)
        rows.append(slave.getReal(outputs))
    slave.terminate()
    slave.freeInstance()
    return np.array(rows)


def host_arguments(unpacked: Path, guid: str, inputs: dict[int, float], outputs: list[int]) -> list[str]:
    identifier = read_model_description(str(unpacked / "modelDescription.xml")).coSimulation.modelIdentifier
    sets = ",".join(f"{vr}={value!r}" for vr, value in inputs.items()) or "-"
    return [str(unpacked), identifier, guid, sets, ",".join(map(str, outputs))]


def host_rows(stdout: str, instance: str) -> np.ndarray:
    return np.array([[float(x) for x in line.split()[2:]] for line in stdout.splitlines()
                     if line.split()[:1] == [instance]])


def unpack(fmu: Path, folder: Path) -> Path:
    if not folder.exists():
        with zipfile.ZipFile(fmu) as z:
            z.extractall(folder)
    return folder


@pytest.fixture(scope="session")
def unpacked(standalone_dir, fmu_dir, tmp_path_factory):
    """unpacked(kind, plain) -> the FMU's folder, unpacked once outside the hidden folders."""
    root = tmp_path_factory.mktemp("unpacked")

    def get(kind: str, plain: bool = False) -> Path:
        source = fmu_dir if plain else standalone_dir
        return unpack(source / f"{kind}.fmu", root / ("plain" if plain else "standalone") / kind)
    return get


@pytest.fixture(scope="session")
def references(fmu_dir, unpacked):
    """{kind: (case, fmpy's outputs of the plain FMU)}."""
    made = {}
    for kind in KINDS:
        plain = unpacked(kind, plain=True)
        _, inputs, outputs, step = case(plain)
        made[kind] = ((inputs, outputs, step), fmpy_run(fmu_dir / f"{kind}.fmu", plain, inputs, outputs, step))
    return made


def test_the_standalone_build_carries_one_runtime_with_its_manifest(standalone_dir, fmu_dir):
    """Each FMU its runtime (libpython, standard library, numpy) and manifest; the
    container one runtime for its four FMUs; the plain FMUs none."""
    for kind in KINDS:
        with zipfile.ZipFile(standalone_dir / f"{kind}.fmu") as z:
            names = z.namelist()
            runtimes = {n.split(f"/{FOLDER}/")[0] for n in names if f"/{FOLDER}/" in n}
            manifest = json.loads(z.read(f"resources/{FOLDER}/manifest.json"))
        assert runtimes == {"resources"}, (kind, runtimes)
        assert f"resources/{FOLDER}/lib/{LIBPYTHON}" in names
        assert set(manifest["files"]) == {n.removeprefix(f"resources/{FOLDER}/") for n in names
                                          if n.startswith(f"resources/{FOLDER}/")} - {"manifest.json"}
        assert manifest["python"] == sys.version.split()[0] and manifest["numpy"] == np.__version__
        assert {"python", "numpy", "numpy.libs"} <= set(manifest["licences"])
        assert not any(n.endswith(".so") and "/_hashlib." in n for n in names)      # OpenSSL left out
        with zipfile.ZipFile(fmu_dir / f"{kind}.fmu") as z:
            assert not any(FOLDER in n for n in z.namelist())
    with zipfile.ZipFile(standalone_dir / CONTAINER_NAME) as z:
        assert sorted(json.loads(z.read(f"resources/{FOLDER}/manifest.json"))["traced"]) == sorted(COMMUNICATION_STEPS)


@needs_namespace
@needs_compiler
def test_the_namespace_hides_every_python(c_host, unpacked, tmp_path):
    """The plain FMU cannot run there (no libpython), as INTEROP.md's fmusim check saw."""
    plain = unpacked("FishBody", plain=True)
    guid, inputs, outputs, _ = case(plain)
    done = run_hidden([str(c_host), "2", "0.01", "0", *host_arguments(plain, guid, inputs, outputs)], tmp_path)
    assert done.returncode == 3, done.stderr
    assert "undefined symbol: _Py_NoneStruct" in done.stderr


@needs_namespace
@needs_compiler
@pytest.mark.parametrize("kind", KINDS)
def test_each_standalone_fmu_runs_in_a_c_host_without_python(kind, c_host, unpacked, references, tmp_path):
    """Instantiate, set, step, get, free in the C host with every Python hidden: fmpy's
    numbers on the plain FMU, to 1e-12."""
    (inputs, outputs, step), expected = references[kind]
    folder = unpacked(kind)
    guid = read_model_description(str(folder / "modelDescription.xml")).guid
    done = run_hidden([str(c_host), str(STEPS), repr(step), "0", *host_arguments(folder, guid, inputs, outputs)],
                      tmp_path)
    assert done.returncode == 0, done.stderr
    rows = host_rows(done.stdout, f"{kind}0")
    assert rows.shape == expected.shape
    assert np.abs(rows - expected).max() <= AGREEMENT * max(1.0, np.abs(expected).max())
    assert np.ptp(expected, axis=0).max() > 0          # the case moves something


@needs_namespace
@needs_compiler
def test_two_fmus_and_two_instances_in_one_c_host_without_python(c_host, unpacked, references, tmp_path):
    """FishBody twice (one with other inputs) and FishPropulsion in one process: each its own
    numbers (fmpy's), then 100 instantiate/free cycles within 10 MB of resident memory."""
    body, propulsion = unpacked("FishBody"), unpacked("FishPropulsion")
    (inputs, outputs, step), expected_body = references["FishBody"]
    (p_inputs, p_outputs, _), expected_propulsion = references["FishPropulsion"]
    other = {vr: 2.0 * value for vr, value in inputs.items()}
    guid = read_model_description(str(body / "modelDescription.xml")).guid
    p_guid = read_model_description(str(propulsion / "modelDescription.xml")).guid
    done = run_hidden([str(c_host), str(STEPS), repr(step), "100", *host_arguments(body, guid, inputs, outputs),
                       *host_arguments(propulsion, p_guid, p_inputs, p_outputs),
                       *host_arguments(body, guid, other, outputs)], tmp_path)
    assert done.returncode == 0, done.stderr
    scale = max(1.0, np.abs(expected_body).max())
    assert np.abs(host_rows(done.stdout, "FishBody0") - expected_body).max() <= AGREEMENT * scale
    assert np.abs(host_rows(done.stdout, "FishPropulsion1") - expected_propulsion).max() <= \
        AGREEMENT * max(1.0, np.abs(expected_propulsion).max())
    second = host_rows(done.stdout, "FishBody2")
    assert np.abs(second - expected_body).max() > 1e-6        # the other inputs, its own state
    first_kb, last_kb = (int(x) for x in done.stdout.splitlines()[-1].split()[1:])
    assert last_kb - first_kb < 10 * 1024, (first_kb, last_kb)


@needs_namespace
@needs_compiler
def test_a_standalone_fmu_without_its_runtime_says_what_is_missing(c_host, unpacked, tmp_path):
    """Its runtime removed, where there is no Python: NULL from fmi2Instantiate and one
    line naming the file it looked for."""
    folder = tmp_path / "FishBody"
    shutil.copytree(unpacked("FishBody"), folder, ignore=shutil.ignore_patterns(FOLDER))
    guid, inputs, outputs, _ = case(folder)
    done = run_hidden([str(c_host), "1", "0.01", "0", *host_arguments(folder, guid, inputs, outputs)], tmp_path)
    assert done.returncode == 3
    assert (f"fmi2Instantiate: the process has no Python and the FMU's runtime is missing: no "
            f"{folder}/resources/{FOLDER}/lib/{LIBPYTHON}") in done.stderr, done.stderr


@pytest.mark.parametrize("kind", KINDS)
def test_standalone_fmus_in_fmpy_use_its_interpreter(kind, fmu_dir, standalone_dir, unpacked, references):
    """In a Python host the standalone FMU loads no second libpython and gives the plain
    FMU's numbers bit for bit."""
    (inputs, outputs, step), expected = references[kind]
    folder = unpacked(kind)
    rows = fmpy_run(standalone_dir / f"{kind}.fmu", folder, inputs, outputs, step, name=f"standalone{kind}")
    assert np.array_equal(rows, expected)
    assert str(folder / "resources" / FOLDER) not in Path("/proc/self/maps").read_text()


@pytest.mark.interop
@needs_namespace
def test_ecos_runs_the_standalone_ssp_without_python(standalone_dir, fmu_dir, tmp_path):
    """The C++ `ecos` program of the ecospy wheel, copied out of the hidden folders, runs
    fish.ssp made of the standalone FMUs with no Python and no LD_PRELOAD: the
    orchestrator's Jacobi trajectory (ecos writes 6 decimals)."""
    folder = ecos_binaries()
    if folder is None:
        pytest.fail("ecospy's `ecos` program is not installed (the interop extra of pyproject.toml)")
    step = 0.01
    steps = {c.name: step for c in fish_system().components}
    write_ssp(fish_system(), standalone_dir, tmp_path / "fish.ssp", steps=steps, stop_time=2.0, parameters=CASE)
    binaries = tmp_path / "ecos_binaries"
    shutil.copytree(folder, binaries)
    (binaries / "ecos").chmod(0o755)
    done = run_hidden([str(binaries / "ecos"), "simulate", "--path", "fish.ssp", "--stepSize", str(step),
                       "--stopTime", "2", "--parameterSet", "default", "-l", "err"], tmp_path,
                      env={"LD_LIBRARY_PATH": str(binaries), "HOME": str(tmp_path), "TMPDIR": str(tmp_path)})
    assert done.returncode == 0, done.stderr + done.stdout
    table = pd.read_csv(tmp_path / "fish.csv", skipinitialspace=True)
    table.columns = [c.split("[")[0].replace("::", ".", 1) for c in table.columns]
    reference = orchestrator_run(fish_system(), fmu_dir, 2.0, steps, step).iloc[:len(table)]
    assert len(table) >= 200
    for name in TRAJECTORY:
        assert np.abs(table[name].to_numpy() - reference[name].to_numpy()).max() <= 5.01e-7, name
    assert np.abs(reference["body.x"]).max() > 0.05

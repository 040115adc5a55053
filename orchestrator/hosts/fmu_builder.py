"""Building the FMUs from `fmu_src/` with pythonfmu, then making them valid FMI 2.0.

pythonfmu 0.7.0 leaves `<ModelStructure><InitialUnknowns>` out, which fmpy's validation
(rightly) reports. The FMUs write each variable's unit, min and max from their specs
(fmu_src/robofish_interface.py, robofish_fmi); `patch_model_description` adds the
InitialUnknowns (every output, depending on everything), empty output dependencies (no
direct feedthrough) and a `<UnitDefinitions>` entry with SI base units for every unit
the variables name. The FMUs are built with
canGetAndSetFMUstate and canSerializeFMUstate (robofish_fmi: FMU state), their
Python modules are named for the build (`_stage`), and the FMI guard (orchestrator.hosts.guard)
is put in front of pythonfmu's Linux binary. With `standalone`, each FMU also carries the
interpreter that built it (orchestrator.hosts.runtime), and FishRobot.fmu one for all.
An FMU whose sources have not changed since its last build is left as it is.
`build_all` then writes `fish.ssp` beside the FMUs (orchestrator.hosts.ssp) and the whole fish
as one FMU, FishRobot.fmu (orchestrator.hosts.container).
"""
from __future__ import annotations

import ast
import hashlib
import os
import re
import subprocess
import sys
import shutil
import tempfile
import time
import zipfile
from dataclasses import dataclass
from typing import Callable
from pathlib import Path
from xml.etree import ElementTree

from ..paths import DEFAULT_BUILD_DIR, FMU_SRC
from .guard import SOURCE as GUARD_SOURCE, entry_members, guard_members
from .model_files import define_units, read_members, write_members

SCRIPTS = {"FishCurrent": "fish_current.py", "FishBody": "fish_body.py",
           "FishPropulsion": "fish_propulsion.py", "FishController": "fish_controller.py"}
HASH_NAME = "resources/source_sha256.txt"
SSP_NAME = "fish.ssp"
GAIT_FITS = "gait_fits.json"       # robofish.tail.SHIPPED_FITS, written into every FMU (gait_fits)
CONTAINER_NAME = "FishRobot.fmu"     # the whole fish as one FMU (orchestrator.hosts.container)
STANDALONE_DIR = "standalone"        # build.py --standalone's folder under DEFAULT_BUILD_DIR


@dataclass(frozen=True)
class BuiltFmu:
    """One FMU that `build_all` made or found up to date."""
    name: str
    path: Path
    variables: int
    size: int
    rebuilt: bool


def source_hash(source: Path = FMU_SRC) -> str:
    """sha256 of every file the FMUs are built from (scripts and project files in `source`)."""
    digest = hashlib.sha256()
    files = [source / s for s in SCRIPTS.values()] + [source / f"{m}.py" for m in ADAPTERS]
    files += sorted((source / "robofish").rglob("*.py"))
    for path in files:
        digest.update(path.relative_to(source).as_posix().encode())
        digest.update(path.read_bytes())
    for guard_file in (GUARD_SOURCE, Path(__file__).with_name("guard.py")):    # the FMI guard and its packing
        digest.update(guard_file.read_bytes())
    compiled = source / "robofish" / "_aot.tag"         # the compiled kernels, when built
    digest.update(compiled.read_bytes() if compiled.exists() else b"no compiled kernels")
    return digest.hexdigest()


def patch_model_description(xml: bytes) -> bytes:
    """A pythonfmu modelDescription.xml made complete: the units its Real variables name,
    with their SI base units (ssp.BASE_UNITS); InitialUnknowns; and empty output
    dependencies: the outputs are those of the last doStep, so no input reaches an output
    directly."""
    root = ElementTree.fromstring(xml)
    define_units(root)
    structure = root.find("ModelStructure")
    outputs = structure.find("Outputs")
    if outputs is not None:
        for output in outputs:
            output.set("dependencies", "")
    if outputs is not None and structure.find("InitialUnknowns") is None:
        initial = ElementTree.SubElement(structure, "InitialUnknowns")
        for unknown_output in outputs:
            ElementTree.SubElement(initial, "Unknown", index=unknown_output.get("index"))
    ElementTree.indent(root)
    return ElementTree.tostring(root, encoding="UTF-8", xml_declaration=True)


def _rewrite(fmu: Path, digest: str, identifier: str, standalone: bool = False) -> None:
    """Patch the model description of `fmu` (model identifier `identifier`) in place and
    stamp the source hash; with `standalone`, add the runtime."""
    members = read_members(fmu)
    description = patch_model_description(members["modelDescription.xml"])
    members["modelDescription.xml"] = description
    members[HASH_NAME] = digest.encode()
    guid = ElementTree.fromstring(description).get("guid")
    members = guard_members(entry_members(members, identifier), guid, identifier)
    if standalone:
        from .runtime import standalone_members
        members = standalone_members(members, guid, identifier)
    write_members(fmu, members)


def _stamp(fmu: Path) -> str | None:
    try:
        with zipfile.ZipFile(fmu) as z:
            return z.read(HASH_NAME).decode()
    except (OSError, KeyError, zipfile.BadZipFile):
        return None


def validation_problems(fmu: Path) -> list[str]:
    """fmpy's validation messages for `fmu` (empty when valid)."""
    from fmpy.validation import validate_fmu
    return list(validate_fmu(str(fmu)))


def fmu_builder():
    """pythonfmu's FmuBuilder, which copies its binaries from beside its own module into
    every FMU. RuntimeError if this process imported pythonfmu from an FMU's unpacked
    resources (an FMU loaded in-process before pythonfmu was imported puts its own copy,
    without the binaries, first: its FMUs would have none); the master imports pythonfmu
    before it loads an FMU (cosim/master.py), so only a process that loads an FMU by other
    means first meets this."""
    from pythonfmu.builder import HERE, FmuBuilder
    if not (HERE / "resources" / "binaries").is_dir():
        raise RuntimeError(f"cannot build FMUs in this process: pythonfmu was imported from {HERE}, an FMU's "
                           "unpacked resources, not from its installed package; build in a fresh process")
    return FmuBuilder


def standalone_hash(digest: str) -> str:
    """The source hash of the standalone FMUs: `digest` and the runtime's loader and
    packing, so that their modules are named apart from the plain FMUs' (_stage)."""
    from .runtime import LOADER
    extra = LOADER.read_bytes() + Path(__file__).with_name("runtime.py").read_bytes()
    return hashlib.sha256(digest.encode() + extra).hexdigest()


def build_all(out_dir: Path = DEFAULT_BUILD_DIR, force: bool = False, source: Path = FMU_SRC,
              progress: Callable[[str], None] | None = None, standalone: bool = False) -> list[BuiltFmu]:
    """Build (or keep, when up to date) every FMU from `source` into `out_dir`, raise if one
    is invalid; then write the system's SSP there. `progress` gets a line per FMU built
    (each takes seconds: a log without them looks hung). `standalone`: FMUs that carry
    their interpreter (orchestrator.hosts.runtime)."""
    from fmpy import read_model_description

    FmuBuilder = fmu_builder()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    if source == FMU_SRC:
        compile_kernels()
    digest = source_hash(source)
    if standalone:
        digest = standalone_hash(digest)
    built = []
    fits = None
    for name, script in SCRIPTS.items():
        target = out_dir / f"{name}.fmu"
        rebuilt = force or _stamp(target) != digest
        if rebuilt:
            start = time.perf_counter()
            fits = fits or gait_fits(source)
            with tempfile.TemporaryDirectory(prefix="robofish_build_") as tmp:
                staged_script, staged_files = _stage(source, script, digest, Path(tmp) / "staged", fits)
                made = FmuBuilder.build_FMU(staged_script, dest=tmp, project_files=staged_files,
                                            canGetAndSetFMUstate=True, canSerializeFMUstate=True)
                _rewrite(Path(made), digest, name, standalone)
                shutil.move(str(made), target)
            problems = validation_problems(target)      # about 0.7 s an FMU: only for a new build
            if problems:
                raise RuntimeError(f"{target}: FMI validation failed: {'; '.join(problems)}")
            if progress is not None:
                progress(f"built {target.name} ({len(built) + 1} of {len(SCRIPTS)}) in {time.perf_counter() - start:.1f} s")
        variables = len(read_model_description(str(target)).modelVariables)
        built.append(BuiltFmu(name, target, variables, target.stat().st_size, rebuilt))
    from .ssp import write_ssp
    from ..cosim.system import fish_system
    write_ssp(fish_system(), out_dir, out_dir / SSP_NAME)
    container = out_dir / CONTAINER_NAME
    if any(fmu.rebuilt for fmu in built) or not container.exists():
        _write_container(out_dir, standalone)
    return built


def _write_container(out_dir: Path, standalone: bool = False) -> None:
    """FishRobot.fmu from the FMUs in `out_dir` (orchestrator.hosts.container), quietly; its
    working folder removed; of standalone FMUs, with one runtime for all."""
    import logging
    from .container import write_container
    from ..cosim.system import fish_system
    for name in ("fmu_manipulation_toolbox", "FMUContainer"):
        logging.getLogger(name).setLevel(logging.ERROR)
    write_container(fish_system(), out_dir)
    if standalone:
        from .runtime import share_runtime
        share_runtime(out_dir / CONTAINER_NAME)
    shutil.rmtree(out_dir / CONTAINER_NAME.replace(".fmu", ".dir"), ignore_errors=True)


ADAPTERS = ("robofish_fmi", "robofish_interface", "robofish_reals")      # the FMUs' modules beside the physics package
IMPORTS = re.compile(r"^(\s*)(from|import) (robofish_fmi|robofish_interface|robofish_reals|robofish_user_law|robofish)\b",
                     re.MULTILINE)
USER_SCRIPT = "user_controller.py"       # the FMU script around a user's controller class
USER_MODULE = "robofish_user_law"        # the name it imports the class's module by


def gait_fits(source: Path) -> str:
    """robofish.tail.default_fits() of the package in `source`, made in a child process so
    that it is that package's code: the fit each FMU then reads instead of making it."""
    child = subprocess.run([sys.executable, "-c", "import sys, robofish.tail as t; sys.stdout.write(t.default_fits())"],
                           capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(source)}, cwd=source)
    if child.returncode != 0:
        raise RuntimeError(f"the gait fit of {source} failed: {child.stderr.strip().splitlines()[-1:]}")
    return child.stdout


def _stage(source: Path, script: str, digest: str, folder: Path, fits: str | None = None) -> tuple[Path, list[Path]]:
    """(script, project files) of one FMU with their modules named for this build: the
    script fish_x_<tag>.py, the package robofish_<tag> and the ADAPTERS <name>_<tag>, tag = the
    source hash's first 12 digits, their imports renamed to match. Two builds loaded in one
    process (two versions of the FMUs, or FMUs and a host that imports robofish itself)
    then never share a module: Python keeps one module per name, and pythonfmu loads each
    FMU's modules by name (PythonFMU issue 228). `fits` (gait_fits) goes into the package:
    every FMU carries it, since the first FMU a process loads supplies the package to all."""
    tag = digest[:12]
    folder.mkdir(parents=True)
    staged = folder / f"{Path(script).stem}_{tag}.py"
    staged.write_text(_renamed((source / script).read_text(), tag))
    adapters = [folder / f"{name}_{tag}.py" for name in ADAPTERS]
    for name, adapter in zip(ADAPTERS, adapters):
        adapter.write_text(_renamed((source / f"{name}.py").read_text(), tag))
    package = folder / f"robofish_{tag}"
    shutil.copytree(source / "robofish", package, ignore=shutil.ignore_patterns("__pycache__", GAIT_FITS))
    if fits is not None:
        (package / GAIT_FITS).write_text(fits)
    return staged, [package, *adapters]


def build_controller(law: Path, out_dir: Path = DEFAULT_BUILD_DIR, name: str | None = None,
                     standalone: bool = False) -> BuiltFmu:
    """A FishController-compatible FMU from the class `Controller` of the Python file
    `law` (fmu_src/user_controller.py), named `name` (default: the file's name in
    CamelCase, my_controller.py -> MyController.fmu), into `out_dir`. ValueError in one
    line for a file that is missing, does not define `Controller` with a `step`, or a name
    that is no identifier or one of the four FMUs'. `standalone`: with its interpreter."""
    FmuBuilder = fmu_builder()
    law = Path(law)
    name = name or "".join(part.capitalize() for part in re.split(r"[^A-Za-z0-9]+", law.stem) if part)
    if not name.isidentifier() or name in SCRIPTS:
        raise ValueError(f"--name {name!r}: the FMU's name must be an identifier other than {', '.join(SCRIPTS)}")
    try:
        text = law.read_text()
    except (OSError, UnicodeDecodeError) as error:
        raise ValueError(f"{law}: cannot read the controller ({getattr(error, 'strerror', None) or error})") from None
    try:
        tree = ast.parse(text, str(law))
    except SyntaxError as error:
        raise ValueError(f"{law}:{error.lineno}: not Python: {error.msg}") from None
    classes = {node.name: node for node in tree.body if isinstance(node, ast.ClassDef)}
    if "Controller" not in classes or not any(getattr(f, "name", "") == "step" for f in classes["Controller"].body):
        raise ValueError(f"{law}: defines no class Controller with a method step(t, dt, inputs) (see "
                         "examples/my_controller.py)")
    compile_kernels()
    digest = hashlib.sha256(source_hash().encode() + (FMU_SRC / USER_SCRIPT).read_bytes() + text.encode()
                            + name.encode()).hexdigest()
    if standalone:
        digest = standalone_hash(digest)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"{name}.fmu"
    with tempfile.TemporaryDirectory(prefix="robofish_build_") as tmp:
        staged_script, staged_files = _stage(FMU_SRC, USER_SCRIPT, digest, Path(tmp) / "staged")
        staged_script.write_text(re.sub(r"\bclass UserController\b", f"class {name}", staged_script.read_text()))
        user_module = staged_script.parent / f"{USER_MODULE}_{digest[:12]}.py"
        user_module.write_text(_renamed(text, digest[:12]))
        made = FmuBuilder.build_FMU(staged_script, dest=tmp, project_files=[*staged_files, user_module],
                                    canGetAndSetFMUstate=True, canSerializeFMUstate=True)
        _rewrite(Path(made), digest, name, standalone)
        shutil.move(str(made), target)
    problems = validation_problems(target)
    if problems:
        raise RuntimeError(f"{target}: FMI validation failed: {'; '.join(problems)}")
    from fmpy import read_model_description
    return BuiltFmu(name, target, len(read_model_description(str(target)).modelVariables), target.stat().st_size,
                    True)


def _renamed(text: str, tag: str) -> str:
    """A module's source with its imports of robofish, the ADAPTERS and the user's law
    renamed to the build's (`_stage`)."""
    return IMPORTS.sub(lambda m: f"{m.group(1)}{m.group(2)} {m.group(3)}_{tag}", text)


def compile_kernels() -> bool:
    """Compile the physics kernels ahead of time (robofish.aot) unless they are current;
    True if compiled. Without a C compiler the FMUs run as plain Python (a warning)."""
    from robofish import aot
    try:
        return aot.ensure_compiled()
    except RuntimeError as error:
        print(f"warning: {error}; the FMUs will compile their kernels when they load", file=sys.stderr)
        return False


def ensure_built(out_dir: Path = DEFAULT_BUILD_DIR, quiet: bool = False) -> None:
    """Build the FMUs and the SSP when any is missing or out of date (saying so, and a
    line per FMU built, on stderr unless `quiet`: a CI log or `tee` sees them too). Up to
    date: every FMU stamped with the current source hash, and the SSP newer than them and
    than the modules it is written from (0.5 s saved on every run)."""
    out_dir = Path(out_dir)
    digest = source_hash()
    fmus = [out_dir / f"{name}.fmu" for name in SCRIPTS]
    ssp = out_dir / SSP_NAME
    inputs = fmus + [Path(__file__).parents[1] / "cosim" / "system.py", Path(__file__).with_name("ssp.py")]
    if (all(_stamp(f) == digest for f in fmus) and ssp.exists() and (out_dir / CONTAINER_NAME).exists()
            and ssp.stat().st_mtime >= max(p.stat().st_mtime for p in inputs)):
        return
    say = None if quiet else (lambda line: print(line, file=sys.stderr, flush=True))
    if say:
        say(f"building the FMUs into {out_dir} (first run, or the sources changed) ...")
    build_all(out_dir, progress=say)

"""`flexfmu build`: FMU definitions in fmus/ -> self-contained FMI 2.0 co-simulation FMUs.

For each definition the pipeline
  1. stages the definition and the runtime part of the library under names unique to this build
     (`<definition>_<key>.py`, package `flexfmu_<key>`), so that two FMUs, or two versions of one,
     never share a module in one Python process;
  2. runs the staged FMU on its model's defaults in a fresh interpreter (probe.py), which stores
     what the model's precomputed functions returned (flexfmu/precompute.py) in the staged package
     and lists the modules it imported;
  3. lets pythonfmu package them (its Python files and modelDescription.xml), byte-compiles every
     Python file it carries (bytecode.py) and completes modelDescription.xml (units,
     descriptions, output dependencies, InitialUnknowns);
  4. puts our runtime in place of pythonfmu's binary: runtime2.c (FMI 2.0) or runtime3.c (FMI 3.0),
     compiled with gcc, which starts the model's Python in hosts that link nothing of Python and
     calls the model's slave directly (runtime.h);
  5. records the build interpreter's site directories, so that a bare host finds numpy & co.;
     or, with `portable`, bundles the interpreter and what the model imports (portable.py), so that
     the FMU runs where no Python is installed.
The key is a hash of everything that goes in; an FMU whose key is unchanged is not rebuilt.
"""

from __future__ import annotations

import ast
import contextlib
import fcntl
import hashlib
import io
import json
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from .. import __version__, project
from ..fmi.dependencies import BUNDLE_FILE, HOST_FILE
from . import bytecode, model_description, model_description3, probe, runpath
from . import portable as bundling

if TYPE_CHECKING:
    from ..model import Model

LIBRARY = project.LIBRARY
PROJECT = project.ROOT  # a checkout, or the installed package's shipped/ (flexfmu/project.py)
DEFAULT_FMUS = project.FMUS
DEFAULT_OUT = project.BUILD / "fmus"
PORTABLE_OUT = project.BUILD / "portable_fmus"
FMI3_OUT = project.BUILD / "fmi3_fmus"
PORTABLE_FMI3_OUT = project.BUILD / "portable_fmi3_fmus"
RUNTIME2 = Path(__file__).resolve().parent / "runtime2.c"  # the FMI 2.0 binary: fmi2Functions.h over the slave
RUNTIME3 = RUNTIME2.with_name("runtime3.c")  # the FMI 3.0 binary: fmi3Functions.h over the model's slave
RUNTIME = {2: RUNTIME2, 3: RUNTIME3}
FMI_VERSIONS = (2, 3)
RUNTIME_HEADERS = (RUNTIME2.with_name("runtime.h"), RUNTIME2.with_name("python_host.h"))  # both include them
BUILD_FORMAT = 6  # bump when the pipeline changes what it writes
RUNTIME_PARTS = (
    "__init__.py",
    "variables.py",
    "model.py",
    "sampling.py",
    "integrate.py",
    "precompute.py",
    "states.py",
    "models",
    "control",
    "physics",
    "gateway",
    "dcp",
    "fmi",
)
RUNTIME_DEPENDENCIES = ("numpy", "scipy", "control")
BUILD_FILE = "flexfmu_build.json"


class BuildError(Exception):
    """An FMU definition could not be built; the message says which and why."""


@dataclass(frozen=True)
class Definition:
    """One FMU definition: a file in fmus/ with one `ModelSlave` subclass."""

    path: Path
    name: str  # the slave class name: modelIdentifier and FMU file name

    def fmu_path(self, out_dir: Path) -> Path:
        return out_dir / f"{self.name}.fmu"


def definition(path: Path) -> Definition:
    """The definition in the file `path`: its one ModelSlave subclass."""
    try:
        tree = ast.parse(path.read_text(), filename=str(path))
    except (OSError, SyntaxError, UnicodeDecodeError) as e:
        raise BuildError(f"{path}: cannot read it as a Python FMU definition: {e}") from None
    classes = [
        n.name
        for n in tree.body
        if isinstance(n, ast.ClassDef) and any(ast.unparse(b).endswith("ModelSlave") for b in n.bases)
    ]
    if len(classes) != 1:
        raise BuildError(f"{path}: an FMU definition holds exactly one ModelSlave subclass; found {classes}")
    return Definition(path.resolve(), classes[0])


def find_definitions(fmus_dir: Path = DEFAULT_FMUS) -> list[Definition]:
    """Every definition in `fmus_dir`, sorted by name."""
    if not fmus_dir.is_dir():
        raise BuildError(f"{fmus_dir}: no such directory of FMU definitions")
    return [definition(path) for path in sorted(fmus_dir.glob("*.py")) if not path.name.startswith("_")]


def select(definitions: list[Definition], names: list[str]) -> list[Definition]:
    """The definitions named by class name or file stem (case-insensitive), or given as the path of
    a definition file (`my_fmus/lag.py`, anywhere); all when `names` is empty."""
    if not names:
        return definitions
    by_name = {}
    for d in definitions:
        by_name[d.name.lower()] = d
        by_name[d.path.stem.lower()] = d
    for n in names:
        if n.endswith(".py") and Path(n).is_file():
            by_name[n.lower()] = definition(Path(n))
    unknown = [n for n in names if n.lower() not in by_name]
    if unknown:
        known = ", ".join(d.name for d in definitions)
        raise BuildError(f"no FMU definition named {', '.join(unknown)}; known: {known}")
    return list(dict.fromkeys(by_name[n.lower()] for n in names))


def _runtime_files() -> list[Path]:
    files = []
    for part in RUNTIME_PARTS:
        p = LIBRARY / part
        files.extend(sorted(p.rglob("*.py")) if p.is_dir() else [p])
    return files


def libpython() -> Path:
    """The shared libpython of this interpreter, which the runtime loads in hosts without Python."""
    name = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY")
    path = Path(sysconfig.get_config_var("LIBDIR") or "") / (name or "")
    if not sysconfig.get_config_var("Py_ENABLE_SHARED") or not path.is_file():
        raise BuildError(
            f"this Python ({sys.executable}) has no shared libpython ({path}); FMUs need one "
            "to load in hosts without Python: use a Python built with --enable-shared"
        )
    return path


def python_installation() -> tuple[Path, Path]:
    """The prefix and the interpreter of the Python installation this one runs on (the base
    installation, not a virtual environment): the runtime pins the interpreter it starts to them."""
    home = Path(sys.base_prefix)
    version = f"python{sys.version_info.major}.{sys.version_info.minor}"
    if not (home / "lib" / version / "os.py").is_file():
        raise BuildError(
            f"the standard library of this Python is not at {home / 'lib' / version}: FMUs pin the "
            "interpreter they start to it; use a Python installed with a lib/pythonX.Y standard library"
        )
    executable = home / "bin" / version
    if not executable.is_file():
        executable = Path(getattr(sys, "_base_executable", sys.executable))
    for path in (home, executable):
        if any(c in str(path) for c in '"\\\n'):
            raise BuildError(
                f"{path}: the Python installation's path holds a quote, backslash or newline; "
                "the FMU's runtime cannot embed it: install Python under a plain path"
            )
    return home, executable


def _pythonfmu_version() -> str:
    from pythonfmu import __version__ as v

    return v


def build_key(definition: Definition, portable: bool = False, fmi: int = 2) -> str:
    """Hash of everything that goes into the FMU."""
    h = hashlib.sha256()
    for tag in (
        str(BUILD_FORMAT),
        __version__,
        sys.version,
        _pythonfmu_version(),
        str(libpython()),
        sys.base_prefix,
        "portable" if portable else "normal",
        *(["fmi3"] if fmi == 3 else []),
        # the values an FMU stores at its build (precompute.py) are computed by numpy's BLAS, whose
        # kernel these choose: built under one kernel, an FMU would not match what another computes
        *(f"{k}={os.environ[k]}" for k in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE") if k in os.environ),
    ):
        h.update(tag.encode() + b"\0")
    pipeline = [
        Path(__file__),
        RUNTIME[fmi],
        *RUNTIME_HEADERS,
        Path(model_description.__file__),
        Path(probe.__file__),
        Path(bytecode.__file__),
    ]
    if fmi == 3:
        pipeline += [Path(model_description3.__file__)]
    if portable:  # and what it bundles comes from the installed distributions: a new numpy, a new bundle
        from importlib.metadata import distributions

        pipeline += [Path(bundling.__file__), Path(runpath.__file__)]
        h.update(" ".join(sorted(f"{d.metadata['Name']}=={d.version}" for d in distributions())).encode())
    for path in [definition.path, *pipeline, *_runtime_files()]:
        h.update(str(path.relative_to(PROJECT) if path.is_relative_to(PROJECT) else path.name).encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:12]


def is_current(definition: Definition, out_dir: Path, portable: bool = False, fmi: int = 2) -> bool:
    """True when the FMU exists and was built from exactly the present sources."""
    fmu = definition.fmu_path(out_dir)
    if not fmu.is_file():
        return False
    try:
        with zipfile.ZipFile(fmu) as z:
            recorded = json.loads(z.read(f"resources/{BUILD_FILE}"))["key"]
    except (KeyError, ValueError, zipfile.BadZipFile):
        return False
    return recorded == build_key(definition, portable, fmi)


@contextlib.contextmanager
def _locked(out_dir: Path) -> Iterator[None]:
    """The build folder, held against other builds; BuildError when it cannot be written."""
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        lock = open(out_dir / ".build.lock", "w")
    except OSError as e:
        raise BuildError(
            f"{out_dir}: cannot write the build folder ({e.strerror or e}). Fix: run 'flexfmu build' "
            "as a user who can write it, or build into a folder of yours with 'flexfmu build --out DIR' "
            "and name those FMUs in the system"
        ) from None
    with lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def build_fmus(
    names: list[str] | None = None,
    out_dir: Path | str | None = None,
    fmus_dir: Path | str = DEFAULT_FMUS,
    force: bool = False,
    progress: Callable[[str], None] | None = None,
    portable: bool = False,
    fmi: int = 2,
) -> list[Path]:
    """Build the named FMU definitions (all when none named); return the FMU paths.

    Only FMUs whose sources changed are rebuilt, unless `force`. `portable` FMUs carry their
    interpreter and packages (default directory build/portable_fmus). `fmi` 3 builds FMI 3.0
    co-simulation FMUs (default directory build/fmi3_fmus, portable build/portable_fmi3_fmus).
    """
    if fmi not in FMI_VERSIONS:
        raise BuildError(f"FMI version {fmi}: flexfmu builds FMI {' or '.join(map(str, FMI_VERSIONS))} FMUs")
    if out_dir is None:
        out_dir = {
            (2, False): DEFAULT_OUT,
            (2, True): PORTABLE_OUT,
            (3, False): FMI3_OUT,
            (3, True): PORTABLE_FMI3_OUT,
        }[(fmi, portable)]
    out_dir, fmus_dir = Path(out_dir), Path(fmus_dir)
    chosen = select(find_definitions(fmus_dir), list(names or []))
    say = progress or (lambda msg: None)
    paths = []
    with _locked(out_dir):
        runtime_binary: Path | None = None
        for d in chosen:
            fmu = d.fmu_path(out_dir)
            if not force and is_current(d, out_dir, portable, fmi):
                say(f"{d.name}: up to date ({fmu})")
            else:
                if runtime_binary is None:
                    runtime_binary = _compile_runtime(out_dir, portable, RUNTIME[fmi])
                kind = (" portable" if portable else "") + (" FMI 3.0" if fmi == 3 else "")
                say(f"{d.name}: building{kind} from {d.path}")
                _build_one(d, fmu, runtime_binary, portable, fmi)
                say(f"{d.name}: wrote {fmu}")
            paths.append(fmu)
    return paths


def _compile_runtime(out_dir: Path, portable: bool = False, source: Path = RUNTIME2) -> Path:
    """The FMU binary from `source` (the FMI 2.0 or the FMI 3.0 runtime), for this Python."""
    import fmpy

    headers = Path(fmpy.__file__).parent / "c-code"
    target = out_dir / ".runtime" / (("portable_" if portable else "") + source.stem + ".so")
    target.parent.mkdir(parents=True, exist_ok=True)
    major, minor = sys.version_info[:2]
    defines = [f'-DFLEXFMU_PYTHON_VERSION="{major}.{minor}."']
    if portable:
        defines += [
            "-DFLEXFMU_PORTABLE",
            f'-DFLEXFMU_LIBPYTHON="{libpython().name}"',
            f'-DFLEXFMU_PYTHON_ZIP="{major}{minor}.zip"',
            f'-DFLEXFMU_PYTHON_DIR="{major}.{minor}"',
        ]
    else:
        home, executable = python_installation()
        defines += [
            f'-DFLEXFMU_LIBPYTHON="{libpython()}"',
            f'-DFLEXFMU_PYTHON_HOME="{home}"',
            f'-DFLEXFMU_PYTHON_EXECUTABLE="{executable}"',
        ]
    cmd = [
        "gcc",
        "-shared",
        "-fPIC",
        "-O2",
        "-Wall",
        *(["-Werror"] if os.environ.get("FLEXFMU_WERROR") == "1" else []),  # the project's own CI and tests
        f"-I{headers}",
        f"-I{sysconfig.get_paths()['include']}",
        *defines,
        "-o",
        str(target),
        str(source),
        "-ldl",
        "-lpthread",
    ]
    try:
        subprocess.run(cmd, check=True, capture_output=True, text=True)
    except FileNotFoundError:
        raise BuildError("gcc was not found: the runtime of every FMU is compiled with gcc; install it") from None
    except subprocess.CalledProcessError as e:
        raise BuildError(f"compiling {source} failed:\n{e.stderr}") from None
    return target


_IMPORT = re.compile(r"^(\s*)(from|import)\s+flexfmu(?=[\s.])", re.MULTILINE)


def _prologue(package: str) -> str:
    """The first lines of every entry module (the same for normal and portable builds, so that line
    numbers in messages agree): find the model's packages (flexfmu/fmi/dependencies.py)."""
    return (
        f"# Generated by flexfmu build: make the model's packages importable ({package}/fmi/dependencies.py).\n"
        f"__import__({package + '.fmi.dependencies'!r}, fromlist=['find']).find(__file__)\n"
    )


def _stage(definition: Definition, key: str, stage: Path, portable: bool = False) -> Path:
    package = f"flexfmu_{key}"
    lib = stage / package
    for path in _runtime_files():
        target = lib / path.relative_to(LIBRARY)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(path, target)
    source = definition.path.read_text()
    if "__future__" in source:
        raise BuildError(f"{definition.path}: FMU definitions may not use __future__ imports")
    rewritten = _IMPORT.sub(lambda m: f"{m.group(1)}{m.group(2)} {package}", source)
    script = stage / f"{definition.path.stem}_{key}.py"
    script.write_text(_prologue(package) + rewritten)
    if portable:
        return script
    host = {
        "packages": list(RUNTIME_DEPENDENCIES),
        "python": sys.executable,
        "python_version": sys.version,
        "libpython": str(libpython()),
        "site_dirs": [
            p for p in sys.path if p and Path(p).is_dir() and Path(p).name in ("site-packages", "dist-packages")
        ],
    }
    (stage / HOST_FILE).write_text(json.dumps(host, indent=2))
    return script


def _model_class(definition: Definition) -> type[Model]:
    """Import the definition against the installed library to read its model's declarations."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(f"_flexfmu_definition_{definition.path.stem}", definition.path)
    if spec is None or spec.loader is None:
        raise BuildError(f"{definition.path}: cannot be imported as a Python file")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    model_class: type[Model] = getattr(module, definition.name).model_class
    return model_class


def _build_one(definition: Definition, fmu: Path, runtime_binary: Path, portable: bool = False, fmi: int = 2) -> None:
    key = build_key(definition, portable, fmi)
    model_class = _model_class(definition)
    with tempfile.TemporaryDirectory(prefix="flexfmu_build_") as tmp:
        stage = Path(tmp) / "stage"
        stage.mkdir()
        script = _stage(definition, key, stage, portable)
        if portable:  # probed as bundled
            (stage / BUNDLE_FILE).write_bytes(bundling.manifest(bundling.Bundle()))
        try:
            modules = probe.run(
                str(stage), f"flexfmu_{key}", script.stem, definition.name, model_class.fixed_step or 0.002
            )
        except probe.ProbeError as e:
            raise BuildError(f"{definition.path}: {e}") from None
        bundle = _bundle(definition, stage, modules, fmi) if portable else None
        project_files = [stage / f"flexfmu_{key}", stage / (BUNDLE_FILE if portable else HOST_FILE)]
        raw = _package(definition, script, Path(tmp) / "raw", project_files, model_class.can_save_state)
        description = (model_class.__doc__ or definition.name).strip().splitlines()[0]
        partial = fmu.with_suffix(".fmu.part")
        if fmi == 3:
            token = model_description3.instantiation_token(key)
            xml = model_description3.model_description(
                model_class, definition.name, description, token, event_mode=True
            )
            _rewrite(raw, partial, definition, model_class, description, runtime_binary, fmi3_description=xml)
        else:
            token = _guid(partial, _rewrite(raw, partial, definition, model_class, description, runtime_binary))
        with zipfile.ZipFile(partial, "a", zipfile.ZIP_DEFLATED) as dst:
            dst.writestr(f"resources/{BUILD_FILE}", _build_record(definition, key, portable, fmi, token))
            if bundle is not None:  # deflate's fastest level: 2.5 times quicker than the default, 11 % larger
                for name, data in bundle.files.items():
                    stored = name.endswith(".zip")  # the standard library's archive is deflated already
                    dst.writestr(name, data, zipfile.ZIP_STORED if stored else zipfile.ZIP_DEFLATED, compresslevel=1)
        os.replace(partial, fmu)


def _package(definition: Definition, script: Path, dest: Path, project_files: list[Path], state: bool = True) -> Path:
    """pythonfmu's FMU of the staged `script`, with this process's imports left as they were."""
    from pythonfmu.builder import FmuBuilder

    saved_path, saved_modules = list(sys.path), set(sys.modules)
    saved_bytecode = sys.dont_write_bytecode
    sys.dont_write_bytecode = True
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            return FmuBuilder.build_FMU(
                script, dest=dest, project_files=project_files, canGetAndSetFMUstate=state, canSerializeFMUstate=state
            )
    except Exception as e:
        raise BuildError(f"{definition.path}: pythonfmu could not package it: {type(e).__name__}: {e}") from e
    finally:
        sys.path[:] = saved_path
        for m in set(sys.modules) - saved_modules:
            del sys.modules[m]
        sys.dont_write_bytecode = saved_bytecode


def _rewrite(
    raw: Path,
    partial: Path,
    definition: Definition,
    model_class: type[Model],
    description: str,
    runtime_binary: Path,
    fmi3_description: bytes | None = None,
) -> bytes:
    """The modelDescription.xml written, of pythonfmu's archive `raw` made ours: the completed modelDescription, `runtime_binary` in place
    of pythonfmu's binary (and no binary for other platforms), lean checked-hash bytecode beside
    every Python file. With an `fmi3_description`, an FMI 3.0 FMU: that description, and the binary
    where FMI 3.0 puts it."""
    written = b""
    with zipfile.ZipFile(raw) as src, zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml" and fmi3_description is not None:
                data = written = fmi3_description
            elif item.filename == "modelDescription.xml":
                data = written = model_description.complete(
                    data,
                    model_class.variables,
                    description,
                    model_class.default_stop_time,
                    model_class.fixed_step,
                    model_class.continuous_states,
                )
            elif item.filename.startswith("binaries/") and not item.filename.startswith("binaries/linux64/"):
                continue  # pythonfmu's stock binaries for other platforms: without our runtime, untested
            elif item.filename == f"binaries/linux64/{definition.name}.so" and fmi3_description is not None:
                dst.writestr(f"binaries/x86_64-linux/{definition.name}.so", runtime_binary.read_bytes())  # FMI 3.0's
                continue
            elif item.filename == f"binaries/linux64/{definition.name}.so":
                data = runtime_binary.read_bytes()
            elif item.filename.startswith("resources/") and item.filename.endswith(".py"):
                if item.filename == "resources/pythonfmu/__init__.py":
                    data = _lean_pythonfmu_init(data)
                dst.writestr(bytecode.cached_name(item.filename), bytecode.compiled(data, item.filename))
            dst.writestr(item.filename, data)
    return written


def _guid(fmu: Path, description: bytes) -> str:
    """The guid in the FMI 2.0 FMU `fmu`'s modelDescription.xml, `description`."""
    import xml.etree.ElementTree as ET

    guid = ET.fromstring(description).get("guid")
    if not guid:
        raise BuildError(f"{fmu}: pythonfmu wrote a modelDescription.xml without a guid")
    return guid


def _build_record(definition: Definition, key: str, portable: bool, fmi: int, token: str) -> str:
    """resources/flexfmu_build.json: what the FMU was built from, for is_current; its guid (FMI
    2.0) or instantiationToken (FMI 3.0), which its runtime checks at each instantiation."""
    record = {
        "key": key,
        "flexfmu": __version__,
        "pythonfmu": _pythonfmu_version(),
        "definition": definition.path.name,
        "package": f"flexfmu_{key}",
        "portable": portable,
        ("instantiationToken" if fmi == 3 else "guid"): token,
    }
    return json.dumps(record, indent=2)


_EAGER_BUILDER = b"from .builder import FmuBuilder\n"
_LAZY_BUILDER = b"""def __getattr__(name):  # flexfmu build: an FMU runs without pythonfmu's builder (20 ms to import)
    if name == "FmuBuilder":
        from .builder import FmuBuilder
        return FmuBuilder
    raise AttributeError(f"module 'pythonfmu' has no attribute {name!r}")
"""


def _lean_pythonfmu_init(data: bytes) -> bytes:
    """The FMU's copy of pythonfmu/__init__.py, importing the builder only on demand (unchanged if
    pythonfmu's file is not the one this knows)."""
    return data.replace(_EAGER_BUILDER, _LAZY_BUILDER) if data.count(_EAGER_BUILDER) == 1 else data


def _bundle(definition: Definition, stage: Path, modules: dict[str, str | None], fmi: int = 2) -> bundling.Bundle:
    """What a portable FMU of `definition` carries: what the probe saw the staged FMU import."""
    try:
        bundle = bundling.collect(modules, stage)
        bundling.interpreter(bundle, libpython(), "binaries/x86_64-linux" if fmi == 3 else "binaries/linux64")
    except bundling.PortableError as e:
        raise BuildError(f"{definition.path}: cannot be built portable: {e}") from None
    (stage / BUNDLE_FILE).write_bytes(bundling.manifest(bundle))
    return bundle


def ensure_built(fmus: Iterable[Path], progress: Callable[[str], None] | None = None) -> list[Path]:
    """Build, in one go, the FMUs among `fmus` that are builds of this project's definitions
    (build/fmus/NAME.fmu) and are missing or stale; return the paths built. `progress` is told of
    each build. Raises BuildError when the build folder cannot be written."""
    try:
        definitions = {d.name: d for f in fmus if (d := project_definition(f)) is not None}
    except BuildError:
        return []
    stale = [name for name, d in definitions.items() if not is_current(d, DEFAULT_OUT)]
    return build_fmus(stale, out_dir=DEFAULT_OUT, progress=progress) if stale else []


def project_definition(fmu: Path) -> Definition | None:
    """The definition in fmus/ that `fmu` is the (normal) build of, when it lies in build/fmus."""
    fmu = Path(fmu).resolve()
    if fmu.parent != DEFAULT_OUT.resolve():
        return None
    return next((d for d in find_definitions() if d.name == fmu.stem), None)


def portable_counterpart(fmu: Path) -> Path:
    """The portable build of `fmu` when it is one of this project's FMUs in build/fmus (built now if
    missing or stale); any other FMU as it is."""
    definition = project_definition(fmu)
    return Path(fmu) if definition is None else build_fmus([definition.name], portable=True)[0]

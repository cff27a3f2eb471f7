"""The Python a portable FMU carries (`flexfmu build --portable`), chosen by what its model imports.

What the model needs is measured, not guessed: flexfmu.packaging.probe imports the staged FMU in a
fresh interpreter, takes it through initialization, steps, a state save and restore and an error
report, and lists every module that loaded (plus the model's declared `runtime_imports`). From
that list the bundle takes:

  binaries/linux64/libpythonX.Y.so.1.0   the interpreter, its RUNPATH set to $ORIGIN, debug symbols
                                         stripped
  resources/python/lib/pythonXY.zip      the standard-library modules and packages it imported
                                         (whole packages; `encodings` always), byte-compiled, no sources
  resources/python/lib/pythonX.Y/lib-dynload/
                                         the standard library's extension modules it imported, and
                                         the non-system libraries they need, RUNPATH $ORIGIN
  resources/python/site-packages/        the third-party packages it imported: whole top-level
                                         packages (scipy by subpackage), their `*.libs` directories,
                                         their dist-info, byte-compiled (unchecked-hash .pyc, so
                                         nothing is recompiled or written at run time)
  resources/flexfmu_portable.json        the bundled third-party packages, for the entry module

No file keeps a path of the build machine: modules are compiled with archive-relative file names,
and RUNPATHs are rewritten. glibc, libstdc++ and libgcc_s are taken from the host (see README).
"""

from __future__ import annotations

import io
import json
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from . import bytecode, runpath

VERSION = f"{sys.version_info.major}.{sys.version_info.minor}"
ZIP_NAME = f"python{sys.version_info.major}{sys.version_info.minor}.zip"
PYTHON_DIR = "resources/python"
# Libraries every Linux host that runs C++ programs has; everything else is bundled.
SYSTEM_LIBRARIES = (
    "libc.so",
    "libm.so",
    "libpthread.so",
    "libdl.so",
    "librt.so",
    "libutil.so",
    "ld-linux",
    "libgcc_s.so",
    "libstdc++.so",
    "linux-vdso",
)
SKIPPED_PACKAGES = (
    "pythonfmu",  # pythonfmu packs its own copy into resources/
    "_distutils_hack",
    "__editable__",
)  # .pth machinery of the build environment
SPLIT_PACKAGES = ("scipy",)  # bundled by subpackage: the whole of scipy is 140 MB
SKIPPED_DIRS = {"tests", "__pycache__"}
SKIPPED_SUFFIXES = (".pyc", ".pyi", ".pxd", ".pyx", ".h", ".c", ".cpp", ".a")
ALWAYS_STDLIB = ("encodings",)
NO_PREFIX = "/nonexistent/flexfmu-portable"  # stands for the build's paths in _sysconfigdata


class PortableError(Exception):
    """The model needs something that cannot be bundled; the message says what."""


@dataclass
class Bundle:
    files: dict[str, bytes] = field(default_factory=dict)  # archive name -> content
    packages: list[str] = field(default_factory=list)  # bundled third-party top-level packages
    binary_packages: dict[str, list[str]] = field(default_factory=dict)  # those with extension modules:
    # top-level name -> [distribution, version]

    def add(self, name: str, data: bytes) -> None:
        self.files[name] = data


def _site_dirs() -> list[Path]:
    return [
        Path(p).resolve()
        for p in sys.path
        if p and Path(p).is_dir() and Path(p).name in ("site-packages", "dist-packages")
    ]


def _stdlib_dir() -> Path:
    return (Path(sys.base_prefix) / "lib" / f"python{VERSION}").resolve()


# Fifteen FMUs bundle much the same numpy and scipy: what one build compiled or stripped, the next
# takes from here while the file is unchanged (same path, size and modification time).
_MADE: dict[tuple[str, str, int, int], bytes] = {}


def _once(kind: str, source: Path, make: Callable[[], bytes]) -> bytes:
    stat = source.stat()
    key = (kind, str(source), stat.st_size, stat.st_mtime_ns)
    if key not in _MADE:
        _MADE[key] = make()
    return _MADE[key]


def _pyc(source: Path, name: str) -> bytes:
    """The unchecked-hash .pyc of a bundled module, compiled as `name` (no build path in it)."""
    return _once(f"pyc:{name}", source, lambda: _compile_bundled(source, name))


def _compile_bundled(source: Path, name: str) -> bytes:
    data = source.read_bytes()
    if source.name.startswith("_sysconfigdata"):  # the build's configuration: its paths are no use here
        text = data.decode()
        for path in _build_paths():
            text = text.replace(path, NO_PREFIX)
        data = text.encode()
    return bytecode.compiled(data, name, checked=False)


def _files(root: Path) -> list[Path]:
    if root.is_file():
        return [root]
    out = []
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = sorted(d for d in dirnames if d not in SKIPPED_DIRS)
        out += [Path(dirpath) / f for f in sorted(filenames) if not f.endswith(SKIPPED_SUFFIXES)]
    return out


def _strip(data: bytes) -> bytes:
    """ELF data without debug symbols (binutils strip), or as it is where strip is missing."""
    strip = shutil.which("strip")
    if strip is None:
        return data
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "lib.so"
        f.write_bytes(data)
        subprocess.run([strip, "--strip-debug", str(f)], check=True, capture_output=True)
        return f.read_bytes()


def _needed(path: Path) -> list[tuple[str, Path | None]]:
    """(soname, resolved path or None) of the libraries `path` needs, from ldd."""
    done = subprocess.run(["ldd", str(path)], capture_output=True, text=True)
    out = []
    for line in done.stdout.splitlines():
        if " => " not in line:
            continue  # the vDSO, the dynamic loader, "statically linked"
        name, _, rest = line.strip().partition(" => ")
        target = rest.split(" (")[0].strip() if rest else ""
        out.append((name.split(" (")[0], Path(target) if target.startswith("/") else None))
    return out


def _build_paths() -> list[str]:
    """Paths of this machine that would otherwise end up in a bundle's byte code."""
    return sorted({sys.base_prefix, sys.prefix}, key=len, reverse=True)


def _is_system(soname: str) -> bool:
    return soname.startswith(SYSTEM_LIBRARIES)


def _native(data: bytes, path: Path, where: str, bundle: Bundle, libdir: str) -> None:
    """Add an extension module or library with RUNPATH $ORIGIN and the non-system libraries it needs."""
    bundle.add(f"{libdir}/{path.name}", _once("native", path, lambda: runpath.set_runpath(_strip(data))))
    for soname, resolved in _needed(path):
        if _is_system(soname) or soname.startswith("libpython"):
            continue
        if resolved is None:
            raise PortableError(f"{path} needs {soname}, which is not found on this machine")
        name = f"{libdir}/{soname}"
        if name not in bundle.files:
            if not runpath.runpaths(data):
                raise PortableError(
                    f"{where} needs {soname} but has no RUNPATH through which a bundled copy could be found"
                )
            bundle.add(name, _once("native", resolved, lambda: runpath.set_runpath(_strip(resolved.read_bytes()))))


def collect(modules: dict[str, str | None], runtime_dir: Path) -> Bundle:
    """The bundle for the modules a probe reported; `runtime_dir` is the staged FMU (left out)."""
    stdlib, dynload = _stdlib_dir(), (_stdlib_dir() / "lib-dynload")
    sites = _site_dirs()
    bundle = Bundle()
    stdlib_roots: set[Path] = {stdlib / n for n in ALWAYS_STDLIB}
    third_party: dict[Path, Path] = {}  # root to copy -> its site directory
    for name, file in sorted(modules.items()):
        if not file:
            continue  # built in or frozen
        path = Path(file).resolve()
        if path.is_relative_to(runtime_dir.resolve()):
            continue
        top = name.split(".")[0]
        if path.is_relative_to(dynload):
            _native(path.read_bytes(), path, name, bundle, f"{PYTHON_DIR}/lib/python{VERSION}/lib-dynload")
            continue
        site = next((s for s in sites if path.is_relative_to(s)), None)
        if site is not None:
            if top.startswith(SKIPPED_PACKAGES):
                continue
            parts = path.relative_to(site).parts
            if parts[0] in SPLIT_PACKAGES:  # its subpackage, and its own top-level modules and binaries
                third_party[site.joinpath(*parts[:2])] = site
                for f in (site / parts[0]).iterdir():
                    if f.is_file():
                        third_party[f] = site
            else:
                third_party[site / parts[0]] = site
            continue
        if path.is_relative_to(stdlib):
            rel = path.relative_to(stdlib).parts
            stdlib_roots.add(stdlib / rel[0])
            continue
        raise PortableError(
            f"module {name} comes from {path}, outside the standard library and the site "
            "packages of this Python: it cannot be bundled"
        )
    _add_stdlib(sorted(stdlib_roots), stdlib, bundle)
    _add_site_packages(third_party, bundle)
    return bundle


def _add_stdlib(roots: list[Path], stdlib: Path, bundle: Bundle) -> None:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as z:
        for root in roots:
            for f in _files(root):
                rel = f.relative_to(stdlib).as_posix()
                if f.suffix == ".py":
                    z.writestr(rel[:-3] + ".pyc", _pyc(f, rel))
                elif root.is_dir():
                    z.write(f, rel)  # a package's data files
    bundle.add(f"{PYTHON_DIR}/lib/{ZIP_NAME}", buffer.getvalue())


def _add_site_packages(roots: dict[Path, Path], bundle: Bundle) -> None:
    from importlib.metadata import packages_distributions, version

    prefix = f"{PYTHON_DIR}/site-packages"
    tag = sys.implementation.cache_tag
    distributions = packages_distributions()
    libs: dict[Path, Path] = {}
    tops: dict[str, Path] = {}  # top-level package -> its site directory
    for root, site in sorted(roots.items()):
        tops[root.relative_to(site).parts[0].removesuffix(".py")] = site
        for f in _files(root):
            rel = f.relative_to(site).as_posix()
            data = f.read_bytes()
            if f.suffix == ".py":
                bundle.add(f"{prefix}/{rel}", data)
                cached = f"{prefix}/{f.parent.relative_to(site).as_posix()}/__pycache__/{f.stem}.{tag}.pyc"
                bundle.add(cached.replace("/./", "/"), _pyc(f, rel))
            elif data[:4] == b"\x7fELF":
                paths = runpath.runpaths(data)
                if any(not v.startswith(b"$ORIGIN") for _, v in paths):  # a wheel builder's leftover
                    data = runpath.set_runpath(data)
                bundle.add(f"{prefix}/{rel}", data)
                for _, value in paths:  # wheels find their *.libs through $ORIGIN
                    for entry in value.decode().split(":"):
                        if entry.startswith("$ORIGIN"):
                            target = (f.parent / entry.replace("$ORIGIN", ".")).resolve()
                            if target.is_dir() and target.is_relative_to(site) and not target.is_relative_to(root):
                                libs[target] = site
            else:
                bundle.add(f"{prefix}/{rel}", data)
    for target, site in libs.items():
        for f in _files(target):
            bundle.add(f"{prefix}/{f.relative_to(site).as_posix()}", f.read_bytes())
    for top, site in sorted(tops.items()):
        for dist in distributions.get(top, []):
            for info in site.glob(f"{dist.replace('-', '_')}-*.dist-info"):
                for f in _files(info):
                    if f.name not in ("RECORD", "direct_url.json", "INSTALLER", "REQUESTED"):
                        bundle.add(f"{prefix}/{f.relative_to(info.parent).as_posix()}", f.read_bytes())
    bundle.packages = sorted(tops)
    for t in sorted(tops):
        if any(n.startswith(f"{prefix}/{t}/") and n.endswith(".so") for n in bundle.files):
            dist = distributions.get(t, [t])[0]
            bundle.binary_packages[t] = [dist, version(dist)]


def interpreter(bundle: Bundle, libpython: Path, binaries: str = "binaries/linux64") -> None:
    """Add libpython itself, beside the FMU's binary (FMI 3.0: in binaries/x86_64-linux)."""
    _native(libpython.read_bytes(), libpython, "libpython", bundle, binaries)


def manifest(bundle: Bundle) -> bytes:
    """resources/flexfmu_portable.json: read by flexfmu/fmi/dependencies.py when the FMU starts."""
    return json.dumps(
        {
            "python": VERSION,
            "stdlib": [f"python/lib/{ZIP_NAME}", f"python/lib/python{VERSION}/lib-dynload"],
            "site_packages": "python/site-packages",
            "packages": bundle.packages,
            "binary_packages": bundle.binary_packages,
        },
        indent=2,
    ).encode()

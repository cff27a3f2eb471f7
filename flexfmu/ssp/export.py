"""`flexfmu export SYSTEM --ssp OUT.ssp`: a system and everything it references as one SSP 1.0 archive.

The archive holds SystemStructure.ssd (the system's own description, its FMU and parameter-set
sources rewritten to resources/, and every connector its connections, bindings and events use,
and every output, declared with kind, type and unit), the FMUs and the .ssv files under resources/. A component with
bound values gets its own copy of its FMU, resources/MODEL_COMPONENT.fmu, whose start values are
those values (flexfmu/ssp/start_values.py), so that tools that read no ParameterBindings run the
same system; the bindings stay, for the tools that read them. It is checked before it is written:
our parser loads it, and fmpy.ssp.ssd.read_ssd reads it against the SSP schema.
"""

from __future__ import annotations

import contextlib
import logging
import os
import re
import tempfile
import zipfile
from collections.abc import Callable
from fractions import Fraction
from pathlib import Path
from typing import Any

from lxml import etree

from ..importer.errors import InputError, Problem
from ..importer.system import SystemDescription
from . import connectors, start_values
from .reading import NS, annotation, resolve_source
from .resolving import load_system

log = logging.getLogger(__name__)


def export_ssp(
    system: str | Path, out: str | Path, fmu_for: Callable[[Path], Path] | None = None, step: Fraction | None = None
) -> Path:
    """Write OUT.ssp. `fmu_for` gives the FMU file to pack for a component's source (the CLI's
    --portable passes the portable builds); `step` (the CLI's --step) is written as the fx:Stepping
    of every component that had none to take."""
    system, out = Path(system), Path(out)
    if system.suffix == ".ssp":  # an archive exported anew: from its own SystemStructure.ssd
        with tempfile.TemporaryDirectory(prefix="flexfmu_reexport_") as folder:
            load_system(system, step=step)  # its problems named as the archive's
            with zipfile.ZipFile(system) as z:
                z.extractall(folder)
            return export_ssp(Path(folder) / "SystemStructure.ssd", out, fmu_for, step)
    desc = load_system(system, step=step)  # valid before anything is written
    for spec in desc.components.values():
        for lost in start_values.lost_by_tools(spec):
            log.warning("%s: %s", system, lost)
    tree = etree.parse(str(system))
    connectors.complete(tree, desc, outputs=True)
    if step is not None:
        _write_steps(tree, desc)
    with tempfile.TemporaryDirectory(prefix="flexfmu_export_") as copies:
        return _write(system, out, desc, tree, Path(copies), fmu_for)


def _write_steps(tree: Any, desc: Any) -> None:
    """An fx:Stepping on each component whose step came from --step (no fx:Stepping, defaultStep or
    DefaultExperiment stepSize gave it one), so that the archive configures the same steps."""
    master = annotation(tree.getroot().find("ssd:System", NS), "Master")
    if master is not None and master.get("defaultStep"):
        return
    for comp in tree.getroot().iter(f"{{{NS['ssd']}}}Component"):
        name = comp.get("name")
        if annotation(comp, "Stepping") is not None or desc.components[name].info.default_step:
            continue
        annotations = comp.find("ssd:Annotations", NS)
        if annotations is None:
            annotations = etree.SubElement(comp, f"{{{NS['ssd']}}}Annotations")
        note = etree.SubElement(annotations, f"{{{NS['ssc']}}}Annotation", type="org.flexfmu")
        etree.SubElement(note, f"{{{NS['fx']}}}Stepping", stepSize=str(desc.components[name].step))


def _write(
    system: Path, out: Path, desc: SystemDescription, tree: Any, copies: Path, fmu_for: Callable[[Path], Path] | None
) -> Path:
    files: dict[Path, str] = {}  # source file -> name in the archive

    def archived(path: Path) -> str:
        path = path.resolve()
        if path not in files:
            name, k = path.name, 1
            while f"resources/{name}" in files.values():
                name, k = f"{path.stem}_{k}{path.suffix}", k + 1
            files[path] = f"resources/{name}"
        return files[path]

    for comp in tree.getroot().iter(f"{{{NS['ssd']}}}Component"):
        source = resolve_source(comp.get("source"), system.parent)
        if fmu_for is not None:
            source = fmu_for(source)
        spec = desc.components[comp.get("name")]
        if spec.info.ours and spec.parameters:  # its own copy, starting from its bound values
            # a file name of its own: fmucontainer tells embedded FMUs apart by file name alone
            name = f"{source.stem}_{re.sub(r'[^A-Za-z0-9_.-]', '_', spec.name)}"
            while f"resources/{name}.fmu" in files.values():
                name += "_"
            copy = start_values.write_copy(source, spec.parameters, copies / f"{name}.fmu")
            files[copy] = f"resources/{name}.fmu"
            comp.set("source", files[copy])
        else:
            comp.set("source", archived(source))
    for binding in tree.getroot().iter(f"{{{NS['ssd']}}}ParameterBinding"):
        if binding.get("source"):
            binding.set("source", archived(resolve_source(binding.get("source"), system.parent)))
    partial = _zip(tree, files, out)
    _check_archive(partial, out)
    os.replace(partial, out)
    return out


def _zip(tree: Any, files: dict[Path, str], out: Path) -> Path:
    """The archive written next to `out` as OUT.ssp.part; InputError when it cannot be written."""
    partial = out.with_suffix(".ssp.part")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("SystemStructure.ssd", etree.tostring(tree, xml_declaration=True, encoding="UTF-8"))
            for path, name in files.items():
                z.write(path, name)
    except OSError as e:
        with contextlib.suppress(OSError):
            partial.unlink(missing_ok=True)
        raise InputError(
            Problem(
                str(out),
                "--ssp",
                f"cannot write the archive: {e.strerror or e}",
                "give --ssp a file in a folder you can write, on a disk with room",
            )
        ) from None
    return partial


def _check_archive(partial: Path, out: Path) -> None:
    """fmpy and our own parser read the written archive; it is removed when either cannot."""
    try:
        from fmpy.ssp.ssd import read_ssd

        read_ssd(str(partial))  # fmpy reads it and checks it against the SSP 1.0 schema
        _load_copy(partial)  # and so does our own parser
    except InputError:
        partial.unlink(missing_ok=True)
        raise
    except Exception as e:
        partial.unlink(missing_ok=True)
        raise InputError(
            Problem(
                str(out),
                "archive",
                f"fmpy cannot read the exported archive: {e}",
                "report this: the export should produce a valid SSP 1.0 archive",
            )
        ) from None


def _load_copy(partial: Path) -> None:
    """load_system recognises archives by their .ssp suffix: check a copy under that name."""
    copy = partial.with_name(partial.name.replace(".part", ".check.ssp"))
    copy.write_bytes(partial.read_bytes())
    try:
        load_system(copy)
    finally:
        copy.unlink(missing_ok=True)

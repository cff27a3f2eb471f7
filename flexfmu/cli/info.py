"""`flexfmu info FMU`: an FMU's variables, with units and output dependencies."""

from __future__ import annotations

import argparse
import sys
import zipfile
from pathlib import Path

from .common import EXIT_OK


def add(sub: argparse._SubParsersAction, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser("info", parents=[common], help="list the variables of an FMU")
    p.add_argument("fmu", help="an .fmu file, or the name of one of this project's FMUs (Sensor), built if missing")
    p.set_defaults(func=command)


def _find(text: str) -> Path:
    """The FMU `text` names: a file, or one of this project's FMUs by name (built when it is
    missing or stale, as `run` builds what a system names)."""
    from .. import project
    from ..importer.errors import InputError, Problem
    from ..packaging import builder

    path = Path(text)
    if path.is_file():
        return path
    names = [d.name for d in builder.find_definitions()]
    stem = path.stem if path.suffix == ".fmu" else path.name
    if stem in names and len(path.parts) == 1:  # built now if missing or stale
        return builder.build_fmus([stem], progress=_say_build)[0]
    found = project.built_fmu(text) if stem in names else None
    if found is not None:  # a path under build/ from another folder: the installed package's build
        print(f"{text}: {found}", file=sys.stderr)
        return found
    fix = f"give the path of an .fmu file, or one of this project's FMUs: {', '.join(names)}"
    raise InputError(Problem(str(path), "file", "is a directory" if path.is_dir() else "no such file", fix))


def _say_build(message: str) -> None:
    if ": up to date" not in message:
        print(f"flexfmu build: {message}", file=sys.stderr)


def command(args: argparse.Namespace) -> int:
    from lxml.etree import XMLSyntaxError

    from ..importer.errors import InputError, Problem
    from ..importer.fmu_info import FmuInfo

    path = _find(args.fmu)
    try:
        info = FmuInfo.read(path)
    except (zipfile.BadZipFile, KeyError, ValueError, OSError, XMLSyntaxError, Exception) as e:
        # fmpy's reader raises a plain Exception for a model description it finds invalid (an illegal
        # causality and variability, found by tests/test_fuzz.py)
        raise InputError(
            Problem(
                str(path),
                "file",
                f"is not an FMI 2.0 or 3.0 co-simulation FMU ({e})",
                "give an .fmu archive of FMI 2.0 or 3.0 co-simulation",
            )
        ) from None
    token = "instantiation token" if info.fmi_version == "3.0" else "guid"
    print(f"{info.path}: {info.model_identifier} (FMI {info.fmi_version} co-simulation, {token} {info.guid})")
    rows = [("name", "causality", "variability", "type", "start", "unit", "depends on", "description")]
    for v in info.variables.values():
        deps = ""
        if v.causality == "output":
            d = info.output_dependencies[v.name]
            deps = "(all inputs)" if d is None else (" ".join(d) or "-")
        rows.append(
            (v.name, v.causality, v.variability, v.fmi_type or v.type, v.start or "", v.unit, deps, v.description)
        )
    for clock in info.clocks:
        interval = f"every {clock.interval:g} s" if clock.interval else "interval from its parameters"
        shift = f", shift {clock.shift:g} s" if clock.shift else ""
        rows.append((clock.name, "input", "discrete", "Clock", "", "", "", f"periodic input clock, {interval}{shift}"))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]) - 1)]
    for r in rows:
        print("  ".join(c.ljust(w) for c, w in zip(r, widths)) + "  " + r[-1])
    return EXIT_OK

"""`flexfmu info FMU`: an FMU's variables, with units and output dependencies."""

from __future__ import annotations

import argparse
import zipfile
from pathlib import Path

from .common import EXIT_OK


def add(sub: argparse._SubParsersAction, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser("info", parents=[common], help="list the variables of an FMU")
    p.add_argument("fmu", help="an .fmu file")
    p.set_defaults(func=command)


def command(args: argparse.Namespace) -> int:
    from lxml.etree import XMLSyntaxError

    from ..master.errors import InputError, Problem
    from ..master.fmu_info import FmuInfo

    path = Path(args.fmu)
    if not path.is_file():
        raise InputError(
            Problem(
                str(path),
                "file",
                "is a directory" if path.is_dir() else "no such file",
                "give the path of an .fmu file",
            )
        )
    try:
        info = FmuInfo.read(path)
    except (zipfile.BadZipFile, KeyError, ValueError, OSError, XMLSyntaxError, Exception) as e:
        # fmpy's reader raises a plain Exception for a model description it finds invalid (an illegal
        # causality and variability, found by tests/test_fuzz.py)
        raise InputError(
            Problem(
                str(path),
                "file",
                f"is not an FMI 2.0 co-simulation FMU ({e})",
                "give an .fmu archive of FMI 2.0 co-simulation",
            )
        ) from None
    print(f"{info.path}: {info.model_identifier} (FMI 2.0 co-simulation, guid {info.guid})")
    rows = [("name", "causality", "variability", "type", "start", "unit", "depends on", "description")]
    for v in info.variables.values():
        deps = ""
        if v.causality == "output":
            d = info.output_dependencies[v.name]
            deps = "(all inputs)" if d is None else (" ".join(d) or "-")
        rows.append((v.name, v.causality, v.variability, v.type, v.start or "", v.unit, deps, v.description))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]) - 1)]
    for r in rows:
        print("  ".join(c.ljust(w) for c, w in zip(r, widths)) + "  " + r[-1])
    return EXIT_OK

"""How an FMU's Python finds the packages its model needs; called first by every FMU entry module.

An FMU built by `flexfmu build` carries resources/flexfmu_host.json: when the interpreter lacks the
runtime dependencies (a C host started a bare interpreter), the site directories of the Python the
FMU was built with are added.

A portable FMU (`flexfmu build --portable`) carries resources/flexfmu_portable.json and its own
standard library and packages under resources/python/. In its own interpreter they are on sys.path
already. Where another FMU started the interpreter (several FMUs in one process), or in a host
Python of the same version (the FMU's runtime checks it), the bundled standard library is added after
what is there, and the bundled packages are used where none of them is importable, or where those
that are importable are the same releases: a bundled package is never mixed with another release
of a package it was built against.
"""

from __future__ import annotations

import importlib.util
import json
import os
import site
import sys
from typing import Any

HOST_FILE = "flexfmu_host.json"
BUNDLE_FILE = "flexfmu_portable.json"


def find(entry_file: str) -> None:
    """Make the model's packages importable for the FMU whose entry module is `entry_file`."""
    here = os.path.dirname(os.path.abspath(entry_file))
    if not os.path.isdir(here):
        # pythonfmu runs the entry module again at each instantiation, in the dict of the module
        # imported the first time: an importer that deleted that first extraction (fmpy's
        # simulate_fmu does) and unzipped the FMU anew leaves `entry_file` naming a folder that is
        # gone. The packages were found then; the slave follows the new folder (fmi/slave.py).
        return
    portable = os.path.join(here, BUNDLE_FILE)
    if os.path.exists(portable):
        with open(portable) as f:
            _use_bundle(here, json.load(f))
    else:
        with open(os.path.join(here, HOST_FILE)) as f:
            _use_build_environment(json.load(f))


def _use_build_environment(host: dict[str, Any]) -> None:
    if all(importlib.util.find_spec(m) is not None for m in host["packages"]):
        return
    for d in reversed(host["site_dirs"]):
        if d not in sys.path:
            sys.path.insert(0, d)
    for d in host["site_dirs"]:
        site.addsitedir(d)


def _release(distribution: str) -> str:
    import importlib.metadata  # here, not at the top: it costs every FMU's start-up 30 ms (email, ...)

    try:
        return importlib.metadata.version(distribution)
    except importlib.metadata.PackageNotFoundError:
        return "of unknown release"


def _use_bundle(here: str, bundle: dict[str, Any]) -> None:
    for d in bundle["stdlib"]:
        if os.path.join(here, d) not in sys.path:
            sys.path.append(os.path.join(here, d))
    missing = [m for m in bundle["packages"] if importlib.util.find_spec(m) is None]
    if not missing:
        return
    for name, (distribution, version) in bundle["binary_packages"].items():
        if name not in missing and _release(distribution) != version:
            raise ImportError(
                f"{distribution} {_release(distribution)} is importable in this process, and this "
                f"portable FMU's bundled {', '.join(missing)} were built against {distribution} "
                f"{version}: it does not mix them; run it in a process without {distribution}, or "
                f"install {', '.join(missing)} for it"
            )
    sys.path.append(os.path.join(here, bundle["site_packages"]))

"""Where the project's FMU definitions, system files and builds live.

In a checkout: its top-level `fmus/`, `systems/` and `build/`. Installed with `pip install`: the
copies of `fmus/` and `systems/` the package carries (`flexfmu/shipped/`), with the builds beside
them in `flexfmu/shipped/build/`, so that the shipped systems' relative FMU paths
(`../../build/fmus/NAME.fmu`) hold there as they do in the checkout.
"""

from __future__ import annotations

from pathlib import Path

LIBRARY = Path(__file__).resolve().parent
_CHECKOUT = LIBRARY.parent
SHIPPED = LIBRARY / "shipped"
ROOT = _CHECKOUT if (_CHECKOUT / "fmus").is_dir() and (_CHECKOUT / "systems").is_dir() else SHIPPED
FMUS = ROOT / "fmus"  # one FMU definition a file
SYSTEMS = ROOT / "systems"  # the shipped system configurations
BUILD = ROOT / "build"  # build/fmus, build/portable_fmus


def shipped_system(name: str) -> Path | None:
    """The shipped system `name` names ('paper_b/experiment1.ssd', with or without 'systems/'), if any."""
    relative = Path(name)
    if relative.is_absolute():
        return None
    if relative.parts[:1] == ("systems",):
        relative = Path(*relative.parts[1:])
    found = SYSTEMS / relative
    return found if found.is_file() else None

"""Where the project's FMU definitions, system files and builds live.

In a checkout: its top-level `fmus/`, `systems/` and `build/`. Installed with `pip install`: the
copies of `fmus/` and `systems/` the package carries (`flexfmu/shipped/`), with the builds in a
per-user cache (`$XDG_CACHE_HOME/flexfmu/build`, or `~/.cache/flexfmu/build`), never inside the
installed package. The shipped systems name their FMUs by relative paths into `shipped/build/`
(`../../build/fmus/NAME.fmu`, as in the checkout); `located` sends such a path to the cache.
"""

from __future__ import annotations

import os
from pathlib import Path

LIBRARY = Path(__file__).resolve().parent
_CHECKOUT = LIBRARY.parent
SHIPPED = LIBRARY / "shipped"
INSTALLED = not ((_CHECKOUT / "fmus").is_dir() and (_CHECKOUT / "systems").is_dir())
ROOT = SHIPPED if INSTALLED else _CHECKOUT
FMUS = ROOT / "fmus"  # one FMU definition a file
SYSTEMS = ROOT / "systems"  # the shipped system configurations


def user_cache() -> Path:
    """This user's cache folder for flexfmu (the XDG base directory rule)."""
    base = os.environ.get("XDG_CACHE_HOME", "")
    return (Path(base) if os.path.isabs(base) else Path.home() / ".cache") / "flexfmu"


BUILD = user_cache() / "build" if INSTALLED else ROOT / "build"  # build/fmus, build/portable_fmus, ...
_SHIPPED_BUILD = SHIPPED / "build"  # where the shipped systems' relative FMU paths point


def located(path: Path) -> Path:
    """`path`, or, in an installed package, the same file in BUILD when `path` points into the
    shipped systems' build folder (which an installed package never writes)."""
    if not INSTALLED:
        return path
    normal = Path(os.path.normpath(path))
    try:
        return BUILD / normal.relative_to(_SHIPPED_BUILD)
    except ValueError:
        return path


def shipped_system(name: str) -> Path | None:
    """The shipped system `name` names ('paper_b/experiment1.ssd', with or without 'systems/'), if any."""
    relative = Path(name)
    if relative.is_absolute():
        return None
    if relative.parts[:1] == ("systems",):
        relative = Path(*relative.parts[1:])
    found = SYSTEMS / relative
    return found if found.is_file() else None


def nearest_shipped_systems(name: str) -> list[str]:
    """The shipped systems whose names are nearest `name`, as `run` takes them ('paper_b/experiment1.ssd')."""
    import difflib

    names = sorted(str(p.relative_to(SYSTEMS)) for p in SYSTEMS.rglob("*.ssd"))
    given = str(Path(*Path(name).parts[1:])) if Path(name).parts[:1] == ("systems",) else name
    by_path = difflib.get_close_matches(given, names, n=3, cutoff=0.6)
    by_file = [
        n
        for n in names
        if n.rsplit("/", 1)[-1]
        in difflib.get_close_matches(Path(name).name, [Path(m).name for m in names], n=3, cutoff=0.6)
    ]
    return list(dict.fromkeys(by_path + by_file))[:3]


def built_fmu(name: str) -> Path | None:
    """The build of this project's FMU `name` ('Sensor', 'Sensor.fmu', or a path under 'build/'
    such as 'build/fmus/Sensor.fmu') in BUILD, if it is there: the FMI 2.0 build first, then the
    FMI 3.0, portable and portable FMI 3.0 builds."""
    relative = Path(name)
    if relative.is_absolute():
        return None
    if relative.parts[:1] == ("build",) and len(relative.parts) > 1:
        found = BUILD / Path(*relative.parts[1:])
        return found if found.is_file() else None
    if len(relative.parts) != 1:
        return None
    file = relative.name if relative.suffix == ".fmu" else f"{relative.name}.fmu"
    for folder in ("fmus", "fmi3_fmus", "portable_fmus", "portable_fmi3_fmus"):
        if (BUILD / folder / file).is_file():
            return BUILD / folder / file
    return None

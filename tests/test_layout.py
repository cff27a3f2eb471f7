"""The house: no import circle between files of flexfmu/ (counting imports inside functions too),
so that every module can be read, tested and imported on its own; and the rooms' layering."""

from __future__ import annotations

import ast
import collections
from pathlib import Path

LIBRARY = Path(__file__).resolve().parent.parent / "flexfmu"


def _module(path: Path) -> str:
    return ".".join(path.relative_to(LIBRARY.parent).with_suffix("").parts).removesuffix(".__init__")


def imports() -> dict[str, set[str]]:
    """Module -> the flexfmu modules it imports (a package's __init__ counts as a module; a module's
    own packages do not)."""
    modules = {_module(p) for p in LIBRARY.rglob("*.py")}
    graph: dict[str, set[str]] = collections.defaultdict(set)
    for path in LIBRARY.rglob("*.py"):
        me = _module(path)
        package = me if path.name == "__init__.py" else me.rsplit(".", 1)[0]
        for node in ast.walk(ast.parse(path.read_text())):
            targets = []
            if isinstance(node, ast.ImportFrom) and node.level:
                parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(parts + ([node.module] if node.module else []))
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names]
            elif isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            graph[me].update(t for t in targets if t in modules and t != me and not me.startswith(t + "."))
    return graph


def test_no_import_circle_between_files():
    graph = imports()
    state: dict[str, int] = {}  # 1 on the path, 2 done
    circles = []

    def visit(module: str, path: list[str]) -> None:
        state[module] = 1
        for other in sorted(graph.get(module, ())):
            if state.get(other) == 1:
                circles.append(path[path.index(other) :] + [other])
            elif other not in state:
                visit(other, path + [other])
        state[module] = 2

    for module in sorted(graph):
        if module not in state:
            visit(module, [module])
    assert circles == [], "import circles: " + "; ".join(" -> ".join(c) for c in circles)
    assert "flexfmu.ssp.resolving" in graph["flexfmu.api"]  # the checker does see imports


def test_the_design_never_imports_the_models():
    """flexfmu/control (the designs) and flexfmu/physics (the arm's equations) sit below the models:
    a model may use a design, never the other way round (the swing calibration runs the models, so it
    lives with them, in flexfmu/models/swing_calibration.py)."""
    graph = imports()
    for module, targets in graph.items():
        if module.startswith(("flexfmu.control", "flexfmu.physics")):
            assert not {t for t in targets if t.startswith("flexfmu.models")}, module
        if module.startswith("flexfmu.physics"):
            assert all(t.startswith("flexfmu.physics") for t in targets), module
    assert "flexfmu.physics.linear_plant" in graph["flexfmu.control.lqg"]  # the design's model, seen


def test_the_master_imports_nothing_of_ssp_or_packaging():
    """flexfmu/master runs a loaded description: reading SSP files (flexfmu/ssp) and building FMUs
    (flexfmu/packaging) happen before, where a command starts (flexfmu/api.py), as in libcosim an
    execution is handed its configuration and never parses."""
    graph = imports()
    for module, targets in graph.items():
        if module.startswith("flexfmu.master"):
            assert not {t for t in targets if t.startswith(("flexfmu.ssp", "flexfmu.packaging"))}, module
    assert "flexfmu.importer.system" in graph["flexfmu.master.algorithm"]  # imports are seen


def test_ssp_and_the_master_meet_only_in_the_importer_room():
    """flexfmu/ssp (reading and writing systems) and flexfmu/master (running them) both build on
    flexfmu/importer (the FMU's interface, the neutral system description, bad input), as
    libcosim's system_structure and model_description sit under both its parser and its execution.
    Neither imports the other, and the importer room imports neither."""
    graph = imports()
    rooms = {"flexfmu.ssp": "flexfmu.master", "flexfmu.master": "flexfmu.ssp"}
    for module, targets in graph.items():
        for room, other in rooms.items():
            if module.startswith(room + ".") or module == room:
                assert not {t for t in targets if t.startswith(other)}, f"{module} imports {other}"
        if module.startswith("flexfmu.importer"):
            assert all(t.startswith("flexfmu.importer") for t in targets), module
    assert "flexfmu.importer.system" in graph["flexfmu.ssp.resolving"]  # the shared room is seen
    assert "flexfmu.importer.fmu_info" in graph["flexfmu.ssp.resolving"]


def test_no_function_over_60_lines_and_no_module_over_600():
    """Small modules with one purpose, and functions that fit on a screen: the report prose too is
    made one function a section."""
    long, big = [], []
    for path in LIBRARY.rglob("*.py"):
        text = path.read_text()
        if len(text.splitlines()) > 600:
            big.append(f"{path.relative_to(LIBRARY.parent)} ({len(text.splitlines())} lines)")
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.end_lineno - node.lineno + 1 > 60:
                long.append(
                    f"{path.relative_to(LIBRARY.parent)}:{node.lineno} {node.name} ({node.end_lineno - node.lineno + 1} lines)"
                )
    assert long == [], "functions over 60 lines: " + "; ".join(sorted(long))
    assert big == [], "modules over 600 lines: " + "; ".join(sorted(big))


def _layout_entries() -> list[str]:
    """The paths docs/architecture.md's Layout block names, one a line (a continuation line names none)."""
    text = (LIBRARY.parent / "docs" / "architecture.md").read_text()
    block = text.split("## Layout", 1)[1].split("```", 2)[1]
    return [line.split()[0] for line in block.splitlines() if line and not line.startswith(" ")]


def test_the_architecture_doc_names_every_room_and_only_rooms_that_exist():
    """Every path the layout names exists, and every package of flexfmu/ and every module at its top
    is named (a new room is documented when it is made)."""
    named = _layout_entries()
    root = LIBRARY.parent
    assert [n for n in named if not (root / n).exists()] == [], "named but absent"
    rooms = [f"flexfmu/{p.name}/" for p in LIBRARY.iterdir() if p.is_dir() and not p.name.startswith(("_", "."))]
    modules = [f"flexfmu/{p.name}" for p in LIBRARY.glob("*.py") if p.name not in ("__init__.py", "__main__.py")]
    assert sorted(set(rooms + modules) - set(named)) == [], "in flexfmu/ but not in docs/architecture.md's layout"
    assert "flexfmu/importer/" in named and len(named) > 20  # the block is read

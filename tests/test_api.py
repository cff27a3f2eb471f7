"""The public API is what __all__ says, and every name in it exists."""

import flexfmu


def test_exported_members():
    assert flexfmu.__all__ == [
        "__version__",
        "build_fmus",
        "build_missing",
        "run_system",
        "load_system",
        "Result",
        "sweep",
    ]
    for name in flexfmu.__all__:
        assert getattr(flexfmu, name) is not None


def test_there_is_one_load_system_and_it_never_builds(tmp_path):
    """A system whose FMU of this project is not built: load_system names the missing file, and
    builds nothing (build_missing, or run_system, would)."""
    import shutil
    from pathlib import Path

    import pytest

    from flexfmu import ssp
    from flexfmu.importer.errors import InputError

    assert flexfmu.load_system is ssp.load_system
    demo = tmp_path / "systems" / "demo"
    demo.mkdir(parents=True)
    shutil.copy(Path(__file__).parent.parent / "systems" / "demo" / "sensor_chain.ssd", demo)
    with pytest.raises(InputError, match="Sensor.fmu"):
        flexfmu.load_system(demo / "sensor_chain.ssd")
    assert not (tmp_path / "build").exists()


def test_runtime_library_uses_relative_imports_only():
    """FMUs carry the library under another package name, so it must never import itself by name."""
    import re

    from flexfmu.packaging import builder

    absolute = re.compile(r"^\s*(from|import)\s+flexfmu\b", re.MULTILINE)
    for path in builder._runtime_files():
        assert not absolute.search(path.read_text()), path

"""The public API is what __all__ says, and every name in it exists."""

import flexfmu


def test_exported_members():
    assert flexfmu.__all__ == ["__version__", "build_fmus", "run_system", "load_system", "Result", "sweep"]
    for name in flexfmu.__all__:
        assert getattr(flexfmu, name) is not None


def test_runtime_library_uses_relative_imports_only():
    """FMUs carry the library under another package name, so it must never import itself by name."""
    import re

    from flexfmu.packaging import builder

    absolute = re.compile(r"^\s*(from|import)\s+flexfmu\b", re.MULTILINE)
    for path in builder._runtime_files():
        assert not absolute.search(path.read_text()), path

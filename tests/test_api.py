"""The public API is what __all__ says, and every name in it exists."""
import flexfmu


def test_exported_members():
    assert flexfmu.__all__ == ["__version__", "build_fmus", "run_system", "load_system", "Result", "sweep"]
    for name in flexfmu.__all__:
        assert getattr(flexfmu, name) is not None


def test_runtime_library_uses_relative_imports_only():
    """FMUs carry the library under another package name, so it must never import itself by name."""
    from flexfmu.build import builder

    for path in builder._runtime_files():
        text = path.read_text()
        assert "from flexfmu" not in text and "import flexfmu" not in text, path

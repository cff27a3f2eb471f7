"""Output paths checked before any work starts: a run that cannot write its results should fail in
its first second with the path and the fix, not after the last step with a traceback."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterable
from pathlib import Path

from ..importer.errors import InputError, Problem


def _problem(path: Path, option: str, what: str, fix: str) -> InputError:
    return InputError(Problem(str(path), option, what, fix))


def output_file(path: str | Path, option: str, inputs: Iterable[str | Path] = (), example: str = "results.csv") -> Path:
    """`path` as a file to write: not a directory, FIFO, device or socket, not one of the `inputs`
    (which it would overwrite), in a folder that exists (it is created) and is writable."""
    path = Path(path)
    if path.is_dir():
        raise _problem(path, option, "is a directory", f"give a file name, such as {path / example}")
    if path.exists() and not path.is_file():  # a FIFO would block the run before its start, a device take anything
        raise _problem(
            path, option, "is not a regular file (a FIFO, a device or a socket)",
            f"give a file's path, such as {example}: what is written may be cut back after a failure",
        )  # fmt: skip
    for source in inputs:
        if Path(source).exists() and path.exists() and os.path.samefile(path, source):
            raise _problem(path, option, f"is the input {source}: writing would destroy it", "give another file name")
    folder = path.parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise _problem(
            path, option, f"cannot create its folder {folder}: {e.strerror}", "give a path in a folder you can write"
        ) from None
    if path.exists() and not os.access(path, os.W_OK):
        raise _problem(path, option, "is not writable", "give a path in a folder you can write")
    try:  # a file made and removed at once: the folder takes new files (os.access passes root anywhere)
        tempfile.TemporaryFile(dir=folder).close()
    except OSError as e:
        raise _problem(
            path, option, f"its folder takes no new file: {e.strerror}", "give a path in a folder you can write"
        ) from None
    return path


def output_folder(path: str | Path, option: str) -> Path:
    """`path` as a folder to write into (created)."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise _problem(
            path, option, "is a file, not a folder", f"give a folder, such as {path.parent / (path.stem + '_out')}"
        )
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise _problem(path, option, f"cannot be created: {e.strerror}", "give a folder you can write") from None
    if not os.access(path, os.W_OK):
        raise _problem(path, option, "is not writable", "give a folder you can write")
    return path


def distinct(paths: dict[str, Path | None]) -> None:
    """No two of the options name the same file (one would overwrite the other)."""
    seen: dict[Path, str] = {}
    for option, path in paths.items():
        if path is None:
            continue
        key = Path(os.path.abspath(path))
        if key in seen:
            raise _problem(
                path,
                option,
                f"is also given as {seen[key]}: one would overwrite the other",
                f"give {option} and {seen[key]} different files",
            )
        seen[key] = option

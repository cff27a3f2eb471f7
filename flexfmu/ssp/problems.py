"""The problem collector of reading and resolving a system: every problem is gathered, so that the
user sees them all at once, each with its file, its element and its fix."""

from __future__ import annotations

from pathlib import Path

from ..importer.errors import InputError, Problem


class ProblemCollector:
    """Problems (which stop the load) and warnings (which do not) found in one system file."""

    def __init__(self, file: Path | str):
        self.file = str(file)
        self.problems: list[Problem] = []
        self.warnings: list[str] = []
        self.files: list[Path] = []  # parameter files read

    def add(self, element: str, problem: str, fix: str) -> None:
        self.problems.append(Problem(self.file, element, problem, fix))

    def warn(self, element: str, message: str) -> None:
        self.warnings.append(f"{self.file}: {element}: {message}")

    def absorb(self, other: ProblemCollector) -> None:
        """Take the problems, warnings and files another collector gathered."""
        self.problems += other.problems
        self.warnings += other.warnings
        self.files += other.files

    def raise_if_any(self) -> None:
        if self.problems:
            raise InputError(self.problems)

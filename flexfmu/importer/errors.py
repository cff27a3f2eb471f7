"""Bad input: what is wrong with a system description, a parameter set, an FMU's description or a
command-line value, named with its file, its element and the fix (exit status 2)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Problem:
    """One thing wrong with an input: where it is, what is wrong and how to fix it."""

    file: str
    element: str
    problem: str
    fix: str

    def __str__(self) -> str:
        return f"{self.file}: {self.element}: {self.problem}. Fix: {self.fix}"


class InputError(Exception):
    """The system description, a parameter set or a command-line value is not usable."""

    def __init__(self, problems: list[Problem] | Problem):
        self.problems = [problems] if isinstance(problems, Problem) else list(problems)
        lines = [str(p) for p in self.problems]
        head = "1 problem" if len(lines) == 1 else f"{len(lines)} problems"
        super().__init__(f"{head} in the input:\n  " + "\n  ".join(lines))

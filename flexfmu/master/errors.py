"""Errors of the master: bad input (exit status 2) and component failures (exit status 1)."""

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


class ComponentFailure(Exception):
    """A component returned Discard, Error or Fatal, raised, or produced a NaN or Inf."""

    def __init__(self, component: str, call: str, time: float, status: str, message: str):
        self.component, self.call, self.time, self.status, self.message = component, call, time, status, message
        super().__init__(f"component {component!r} failed in {call} at t={time:.9g} s with status {status}: {message}")


class OutputFailure(ComponentFailure):
    """Writing the results failed mid-run (a disk that filled): the run stops like for a component
    failure, and the file keeps every whole row written before."""

    def __init__(self, path: object, time: float, why: str):
        super().__init__("output", "write", time, "Error", why)
        self.args = (f"writing {path} failed at t={time:.9g} s: {why}; the rows written before are kept",)

    def __str__(self) -> str:
        return str(self.args[0])

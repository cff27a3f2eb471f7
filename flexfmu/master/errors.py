"""Errors of a run: a component that failed and results that could not be written (exit status 1).
Bad input is flexfmu.importer.errors.InputError (exit status 2)."""

from __future__ import annotations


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

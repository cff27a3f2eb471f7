"""One running FMU instance, through fmpy's FMU2Slave, with the FMI 2.0 status rules applied.

Every call that returns Discard, Error or Fatal raises ComponentFailure with the component, the
call, the time and the FMU's last error message. `release()` then ends the instance as the standard
allows: fmi2Terminate only if no call returned Error or Fatal, fmi2FreeInstance only if none
returned Fatal.

Every FMU is instantiated with logging on, since many (plain pythonfmu ones among them) say
nothing, not even why a step failed, unless it is: messages of status Warning and worse reach the
user and the failure report; OK-status (debug) messages are shown only when `logging_on` (the CLI's
--log-level debug).
"""

from __future__ import annotations

import atexit
import logging
import shutil
import tempfile
from collections.abc import Callable, Sequence
from ctypes import CFUNCTYPE, c_int, c_size_t, c_void_p, cast
from pathlib import Path
from typing import Any

from fmpy import calloc, extract, free
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2Boolean,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Integer,
    fmi2Real,
    fmi2ValueReference,
)

from .errors import ComponentFailure
from .system import ComponentSpec, Value

log = logging.getLogger("flexfmu")

# Each FMU file is unzipped once per process and kept until the process ends: the Python code an
# FMU runs stays imported (under its build's package name) after a run ends, and a module it
# imports later, in another run, must still find its files.
_UNZIPPED: dict[tuple[str, int, int], Path] = {}
_UNZIP_ROOT: Path | None = None


def unzipped(fmu: Path) -> Path:
    """The process-wide extraction of `fmu` (one per file version)."""
    global _UNZIP_ROOT
    st = fmu.stat()
    key = (str(fmu.resolve()), st.st_mtime_ns, st.st_size)
    if key not in _UNZIPPED:
        if _UNZIP_ROOT is None:
            _UNZIP_ROOT = Path(tempfile.mkdtemp(prefix="flexfmu_fmus_"))
            atexit.register(shutil.rmtree, _UNZIP_ROOT, True)
        target = _UNZIP_ROOT / f"{len(_UNZIPPED)}_{fmu.stem}"
        extract(str(fmu), str(target))
        _UNZIPPED[key] = target
    return _UNZIPPED[key]


def remove_unzipped() -> None:
    """Remove this process's FMU extractions now (at exit this happens by itself)."""
    if _UNZIP_ROOT is not None:
        shutil.rmtree(_UNZIP_ROOT, ignore_errors=True)


def bare(function: Any) -> Callable[..., int]:
    """The C function behind fmpy's ctypes `function`, returning an int status, with no argument
    types: call it with ctypes objects only (pointers, sizes, doubles), as the C prototype wants."""
    address = cast(function, c_void_p).value
    if address is None:
        raise ValueError("a NULL FMI function")
    return CFUNCTYPE(c_int)(address)


_KIND = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean", "String": "String"}
_CTYPE = {"Real": fmi2Real, "Integer": fmi2Integer, "Boolean": fmi2Boolean}
_STATUS = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]
_LEVEL = [logging.DEBUG, logging.WARNING, logging.WARNING, logging.ERROR, logging.CRITICAL, logging.INFO]


class Component:
    """A live instance of a component of the system (an FMI 2.0 FMU; FMI 3.0: component3.py)."""

    PREFIX = "fmi2"  # of the FMI calls named in messages

    def __init__(self, spec: ComponentSpec, logging_on: bool = False):
        self.spec = spec
        self.name = spec.name
        self.info = spec.info
        self._logging_on = logging_on
        self._slave: FMU2Slave | None = None
        self._worst = 0  # worst status returned so far
        self._messages: list[str] = []
        self.time = 0.0

    # -- logging -------------------------------------------------------------------------------------
    def _logger(self, env: Any, instance: bytes, status: int, category: bytes, message: bytes) -> None:
        if status < 1 and not self._logging_on:
            return
        text = (message or b"").decode("utf-8", "replace").replace("%%", "%")
        if status >= 2:
            self._messages.append(text)
        log.log(
            _LEVEL[status] if 0 <= status < len(_LEVEL) else logging.ERROR,
            "[%s] %s: %s",
            self.name,
            (category or b"").decode(errors="replace"),
            text,
        )

    def last_message(self) -> str:
        if not self._messages:
            return "(the FMU gave no message)"
        *earlier, last = self._messages
        # pythonfmu reports an exception as "Fatal py exception encountered: [call] ...\n<the
        # exception>", after the model's own report of it where there is one (ours): keep both,
        # the exception's text first
        if last.startswith("Fatal py exception encountered"):
            headline, _, exception = last.partition("\n")
            first = earlier[-1] if earlier else exception.strip() or headline
            return f"{first} [{headline}]" if first != headline else headline
        return last

    # -- calls -----------------------------------------------------------------------------------------
    def _call(self, what: str, fn: Callable[..., Any], *args: Any) -> Any:
        try:
            return fn(*args)
        except Exception as e:  # fmpy raises FMICallException, or a plain Exception (e.g. instantiate)
            raise self.failure(e, what) from None

    def instantiate(self, start_time: float, stop_time: float) -> None:
        info = self.info
        self._slave = FMU2Slave(
            guid=info.guid,
            unzipDirectory=str(unzipped(info.path)),
            modelIdentifier=info.model_identifier,
            instanceName=self.name,
        )
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(self._logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._callbacks = cb  # keep the ctypes callbacks alive
        self.time = start_time
        self._call("fmi2Instantiate", self._slave.instantiate, False, cb, True)
        self._call("fmi2SetupExperiment", self._slave.setupExperiment, None, start_time, stop_time)
        self._call("fmi2EnterInitializationMode", self._slave.enterInitializationMode)

    def exit_initialization(self) -> None:
        self._call("fmi2ExitInitializationMode", self._live().exitInitializationMode)

    def _live(self) -> Any:
        """The instance, once instantiated and until released."""
        if self._slave is None:
            raise RuntimeError(f"{self.name}: not instantiated, or released already")
        return self._slave

    # The algorithm calls these on its hot path, unwrapped, and turns what they raise into a
    # ComponentFailure with `failure`. Each reader and writer moves one fixed set of variables with
    # one FMI call, through buffers allocated once (fmpy's getReal & co. allocate them per call),
    # and calls the FMI function bare: every argument is a ctypes object made once, so that ctypes
    # converts none of them per call (fmpy's functions declare argument types, and converting them
    # was a large part of a call: docs/architecture.md).
    def _raw(self, function: str) -> Callable[..., int] | None:
        raw = getattr(self._slave, "_functions", {}).get(function)  # fmpy's ctypes functions
        return bare(raw) if callable(raw) else None

    def reader(self, type_name: str, vrs: Sequence[int]) -> Callable[[], list[Any]]:
        """A function returning the current values of variables `vrs`, all of type `type_name`."""
        s, kind = self._live(), _KIND[type_name]
        function = f"fmi2Get{kind}"
        raw = self._raw(function)
        if raw is None or kind == "String":
            get, vr_list = getattr(s, f"get{kind}"), list(vrs)
            return lambda: get(vr_list)
        n, component, count = len(vrs), c_void_p(s.component), c_size_t(len(vrs))
        vr, buffer = (fmi2ValueReference * n)(*vrs), (_CTYPE[kind] * n)()

        def read() -> list[Any]:
            status = raw(component, vr, count, buffer)
            if status > 1:
                raise FMICallException(function, status)
            return buffer[:]  # type: ignore[no-any-return]  # a ctypes array slice is a list

        return read

    def writer(self, type_name: str, vrs: Sequence[int]) -> Callable[[Sequence[Any]], None]:
        """A function setting variables `vrs`, all of type `type_name`, to the values it is given."""
        s, kind = self._live(), _KIND[type_name]
        function = f"fmi2Set{kind}"
        raw = self._raw(function)
        if raw is None or kind == "String":
            put, vr_list = getattr(s, f"set{kind}"), list(vrs)
            return lambda values: put(vr_list, values)
        n, component, count = len(vrs), c_void_p(s.component), c_size_t(len(vrs))
        vr, buffer = (fmi2ValueReference * n)(*vrs), (_CTYPE[kind] * n)()

        def write(values: Sequence[Any]) -> None:
            buffer[:] = values
            status = raw(component, vr, count, buffer)
            if status > 1:
                raise FMICallException(function, status)

        return write

    def stepper(self) -> Callable[[float, float], Any]:
        """A function doing fmi2DoStep(t, h) (noSetFMUStatePriorToCurrentPoint true)."""
        raw = self._raw("fmi2DoStep")
        slave = self._live()
        if raw is None:
            do: Callable[[float, float], Any] = slave.doStep
            return do
        component, time, step, no_prior = c_void_p(slave.component), fmi2Real(), fmi2Real(), fmi2Boolean(1)

        def do_step(t: float, h: float) -> None:
            time.value, step.value = t, h
            status = raw(component, time, step, no_prior)
            if status > 1:
                raise FMICallException("fmi2DoStep", status)

        return do_step

    # -- a run's state (snapshot.py) --------------------------------------------------------------------
    _STATE_CALLS = ("fmi2GetFMUstate", "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate", "fmi2SetFMUstate")

    def save_state(self) -> bytes:
        """The FMU's serialized state."""
        slave, (get, serialize, _, _) = self._live(), self._STATE_CALLS
        state = self._call(get, slave.getFMUState)
        try:
            return bytes(self._call(serialize, slave.serializeFMUState, state))
        finally:
            slave.freeFMUState(state)

    def restore_state(self, data: bytes, position: dict[str, Any]) -> None:
        """Set the FMU's state to the serialized `data` (and, FMI 3.0, its clocks to `position`)."""
        slave, (_, _, deserialize, put) = self._live(), self._STATE_CALLS
        state = self._call(deserialize, slave.deserializeFMUState, data)
        try:
            self._call(put, slave.setFMUState, state)
        finally:
            slave.freeFMUState(state)

    def clock_position(self) -> dict[str, Any]:
        """Where the component's clocks are, for a saved state (FMI 2.0: none)."""
        return {}

    def failure(self, error: Exception, call: str = "FMI call") -> ComponentFailure:
        """The ComponentFailure for an exception raised by one of this component's FMI calls."""
        if isinstance(error, FMICallException):
            self._worst = max(self._worst, error.status)
            status = _STATUS[error.status] if 0 <= error.status < len(_STATUS) else str(error.status)
            return ComponentFailure(self.name, error.function, self.time, status, self.last_message())
        self._worst = max(self._worst, 3)
        return ComponentFailure(self.name, call, self.time, "Error", f"{error}; {self.last_message()}")

    def set_values(self, values: dict[str, Value]) -> None:
        """Set variables by name (parameters, start values, events); not on the hot path."""
        by_type: dict[str, tuple[list[int], list[Any]]] = {}
        for name, value in values.items():
            v = self.info.variables[name]
            vrs, vals = by_type.setdefault(v.type, ([], []))
            vrs.append(v.vr)
            vals.append(value)
        for t, (vrs, vals) in by_type.items():
            self._call(f"fmi2Set{_KIND[t]}", getattr(self._slave, f"set{_KIND[t]}"), vrs, vals)

    # -- the end -------------------------------------------------------------------------------------
    def release(self) -> None:
        """Terminate (unless a call returned Error or Fatal) and free (unless Fatal). Never raises."""
        if self._slave is None:
            return
        slave, self._slave = self._slave, None
        try:
            if self._worst < 3:
                slave.terminate()
        except Exception as e:
            log.warning("[%s] %sTerminate failed: %s", self.name, self.PREFIX, e)
        try:
            if self._worst < 4:
                slave.freeInstance()
        except Exception as e:
            log.warning("[%s] %sFreeInstance failed: %s", self.name, self.PREFIX, e)

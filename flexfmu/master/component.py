"""One running FMU instance, through fmpy's FMU2Slave (FMI 3.0: component3.py, over the same base),
with the FMI status rules applied.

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

import logging
from collections.abc import Callable, Mapping, Sequence
from ctypes import CFUNCTYPE, POINTER, c_int, c_size_t, c_void_p
from pathlib import Path
from typing import Any

from fmpy import calloc, free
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

from ..importer.system import ComponentSpec, Value
from .errors import ComponentFailure
from .extractions import Extractions, shared
from .simulator import Reader, Simulator, Stepper, Writer

log = logging.getLogger("flexfmu")


def bind(library: Any, function: str, argtypes: Sequence[Any]) -> Callable[..., int]:
    """`function` of the FMU's loaded shared library (fmpy's FMU2Slave.dll, FMU3Slave.dll) with our
    own prototype: an int status and `argtypes`, declared once. A missing function is an error of
    the FMU's, named."""
    try:
        bound: Callable[..., int] = CFUNCTYPE(c_int, *argtypes)((function, library))
    except AttributeError:
        raise RuntimeError(f"its shared library has no {function}") from None
    return bound


def elf_shortfall(path: Path) -> str:
    """Why the ELF64 shared library at `path` is shorter than its headers say (empty: it is not,
    or it is no ELF64 file, which the loader then refuses by itself)."""
    import struct

    data = path.read_bytes()
    if len(data) < 64 or data[:5] != b"\x7fELF\x02":
        return ""
    phoff, shoff = struct.unpack_from("<QQ", data, 32)
    phentsize, phnum, shentsize, shnum = struct.unpack_from("<HHHH", data, 54)
    needed = max(phoff + phentsize * phnum, shoff + shentsize * shnum)
    if phoff + phentsize * phnum <= len(data):
        for k in range(phnum):
            kind, _, offset, _, _, size = struct.unpack_from("<IIQQQQ", data, phoff + k * phentsize)
            if kind == 1:  # PT_LOAD: mapped from the file
                needed = max(needed, offset + size)
    return f"its headers reach byte {needed}, the file has {len(data)}" if needed > len(data) else ""


def check(function: str, status: int) -> None:
    """Raise for a status worse than Warning, as fmpy does: the one status check of every bound call."""
    if status > 1:
        raise FMICallException(function, status)


_KIND = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean", "String": "String"}
_CTYPE = {"Real": fmi2Real, "Integer": fmi2Integer, "Boolean": fmi2Boolean}
_STATUS = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]
_LEVEL = [logging.DEBUG, logging.WARNING, logging.WARNING, logging.ERROR, logging.CRITICAL, logging.INFO]


class FmuComponent:
    """What FMI 2.0 and FMI 3.0 co-simulation instances share: the status rules, the messages, the
    buffered value calls, the state calls and the release. A subclass gives its calls' names and
    prototypes (`PREFIX`, `_STATE_CALLS`, `_value_call`), `instantiate` and `stepper`."""

    PREFIX = ""  # of the FMI calls named in messages: fmi2, fmi3
    _STATE_CALLS: tuple[str, str, str, str] = ("", "", "", "")  # get, serialize, deserialize, set

    def __init__(self, spec: ComponentSpec, logging_on: bool = False, extractions: Extractions | None = None):
        self.spec = spec
        self._extract = extractions or shared  # where its FMU is unzipped
        self.name = spec.name
        self.info = spec.info
        self._logging_on = logging_on
        self._slave: Any = None  # fmpy's FMU2Slave or FMU3Slave, from instantiate until release
        self._worst = 0  # worst status returned so far
        self._messages: list[str] = []
        self.time = 0.0
        self._initialized = False  # Initialization Mode left: a failure before is said to be in it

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

    def _live(self) -> Any:
        """The instance, once instantiated and until released."""
        if self._slave is None:
            raise RuntimeError(f"{self.name}: not instantiated, or released already")
        return self._slave

    def _load(self, kind: Any) -> Any:
        """fmpy's instance object of class `kind` over the FMU's binary; a binary that does not load
        (truncated, of another platform) is a failure naming why."""
        info = self.info
        folder = self._extract(info.path)

        def load() -> Any:
            for binary in folder.glob(f"binaries/*/{info.model_identifier}.so"):
                short = elf_shortfall(binary)  # mapping a truncated library crashes the process (SIGBUS)
                if short:
                    raise RuntimeError(f"{binary.relative_to(folder)} is truncated: {short}")
            return kind(
                guid=info.guid,
                unzipDirectory=str(folder),
                modelIdentifier=info.model_identifier,
                instanceName=self.name,
            )

        return self._call(f"loading binaries/.../{info.model_identifier}.so", load)

    def _bound(self, function: str, argtypes: Sequence[Any]) -> Callable[..., int]:
        return bind(self._live().dll, function, argtypes)

    def instantiate(self, start_time: float, stop_time: float) -> None:
        raise NotImplementedError

    def exit_initialization(self) -> None:
        self._call(f"{self.PREFIX}ExitInitializationMode", self._live().exitInitializationMode)
        self._initialized = True

    def reader(self, type_name: str, vrs: Sequence[int]) -> Reader:
        raise NotImplementedError

    def writer(self, type_name: str, vrs: Sequence[int]) -> Writer:
        raise NotImplementedError

    def stepper(self) -> Stepper:
        raise NotImplementedError

    def read_call(self, type_name: str) -> str:
        raise NotImplementedError

    # The algorithm calls readers, writers and steppers on its hot path, unwrapped, and turns what
    # they raise into a ComponentFailure with `failure`. Each reader and writer moves one fixed set
    # of variables with one FMI call, through buffers allocated once (fmpy's getReal & co. allocate
    # them per call), bound with our own prototype, every argument a ctypes object made once.
    def _value_call(self, direction: str, kind: str) -> tuple[str, Any, bool] | None:
        """(the function, the ctypes type of its values, whether a count of values follows them) of
        the buffered `direction` (Get, Set) call of FMI type `kind`; None: through fmpy's method."""
        raise NotImplementedError

    def _buffered(
        self, direction: str, kind: str, vrs: Sequence[int]
    ) -> tuple[str, Callable[..., int], list[Any], Any] | None:
        """(the function, the bound call, its arguments, the values' buffer) for `vrs`, or None."""
        shape = self._value_call(direction, kind)
        if shape is None:
            return None
        function, ctype, counted = shape
        n = len(vrs)
        count, buffer = c_size_t(n), (ctype * n)()
        args = [c_void_p(self._live().component), (fmi2ValueReference * n)(*vrs), count, buffer]
        argtypes = [c_void_p, POINTER(fmi2ValueReference), c_size_t, POINTER(ctype)]
        if counted:  # FMI 3.0's nValues
            args.append(count)
            argtypes.append(c_size_t)
        return function, self._bound(function, argtypes), args, buffer

    def _reader_of(self, kind: str, vrs: Sequence[int]) -> Callable[[], list[Any]]:
        buffered = self._buffered("Get", kind, vrs)
        if buffered is None:
            get, vr_list = getattr(self._live(), f"get{kind}"), list(vrs)
            return lambda: get(vr_list)
        function, call, args, buffer = buffered

        def read() -> list[Any]:
            check(function, call(*args))
            return buffer[:]  # type: ignore[no-any-return]  # a ctypes array slice is a list

        return read

    def _writer_of(self, kind: str, vrs: Sequence[int]) -> Callable[[Sequence[Any]], None]:
        buffered = self._buffered("Set", kind, vrs)
        if buffered is None:
            put, vr_list = getattr(self._live(), f"set{kind}"), list(vrs)
            return lambda values: put(vr_list, list(values))
        function, call, args, buffer = buffered

        def write(values: Sequence[Any]) -> None:
            buffer[:] = values
            check(function, call(*args))

        return write

    # -- a run's state (snapshot.py) --------------------------------------------------------------------
    def save_state(self) -> bytes:
        """The FMU's serialized state."""
        slave, (get, serialize, _, _) = self._live(), self._STATE_CALLS
        state = self._call(get, slave.getFMUState)
        try:
            return bytes(self._call(serialize, slave.serializeFMUState, state))
        finally:
            slave.freeFMUState(state)

    def restore_state(self, data: bytes, position: Mapping[str, Any]) -> None:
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
        if isinstance(error, ComponentFailure):
            return error
        if isinstance(error, FMICallException):
            self._worst = max(self._worst, error.status)
            status = _STATUS[error.status] if 0 <= error.status < len(_STATUS) else str(error.status)
            call = error.function if self._initialized else f"{error.function} (in initialization mode)"
            return ComponentFailure(self.name, call, self.time, status, self.last_message())
        self._worst = max(self._worst, 3)
        return ComponentFailure(self.name, call, self.time, "Error", f"{error}; {self.last_message()}")

    def _set_kind(self, type_name: str, fmi_type: str) -> str:
        """The <kind> of the fmpy set<kind> method that sets a variable of these types."""
        raise NotImplementedError

    def set_values(self, values: Mapping[str, Value]) -> None:
        """Set variables by name (parameters, start values, events); not on the hot path."""
        by_kind: dict[str, tuple[list[int], list[Any]]] = {}
        for name, value in values.items():
            v = self.info.variables[name]
            vrs, vals = by_kind.setdefault(self._set_kind(v.type, v.fmi_type), ([], []))
            vrs.append(v.vr)
            vals.append(value)
        for kind, (vrs, vals) in by_kind.items():
            self._call(f"{self.PREFIX}Set{kind}", getattr(self._live(), f"set{kind}"), vrs, vals)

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


class Component(FmuComponent):
    """A live FMI 2.0 co-simulation instance of a component of the system (FMI 3.0: component3.py)."""

    PREFIX = "fmi2"
    _STATE_CALLS = ("fmi2GetFMUstate", "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate", "fmi2SetFMUstate")
    _FMU: Any = FMU2Slave  # fmpy's class of the instance (FMU2Model for Model Exchange)

    def instantiate(self, start_time: float, stop_time: float) -> None:
        self._slave = self._load(self._FMU)
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(self._logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._callbacks = cb  # keep the ctypes callbacks alive
        self.time = start_time
        self._call("fmi2Instantiate", self._slave.instantiate, False, cb, True)
        self._call("fmi2SetupExperiment", self._slave.setupExperiment, None, start_time, stop_time)
        self._call("fmi2EnterInitializationMode", self._slave.enterInitializationMode)

    def _value_call(self, direction: str, kind: str) -> tuple[str, Any, bool] | None:
        return None if kind == "String" else (f"fmi2{direction}{kind}", _CTYPE[kind], False)

    def _set_kind(self, type_name: str, fmi_type: str) -> str:
        return _KIND[type_name]

    def read_call(self, type_name: str) -> str:
        return f"fmi2Get{_KIND[type_name]}"

    def reader(self, type_name: str, vrs: Sequence[int]) -> Reader:
        """A function returning the current values of variables `vrs`, all of type `type_name`."""
        return self._reader_of(_KIND[type_name], vrs)

    def writer(self, type_name: str, vrs: Sequence[int]) -> Writer:
        """A function setting variables `vrs`, all of type `type_name`, to the values it is given."""
        return self._writer_of(_KIND[type_name], vrs)

    def stepper(self) -> Stepper:
        """A function doing fmi2DoStep(t, h) (noSetFMUStatePriorToCurrentPoint true)."""
        call = self._bound("fmi2DoStep", (c_void_p, fmi2Real, fmi2Real, fmi2Boolean))
        component, time, step, no_prior = c_void_p(self._live().component), fmi2Real(), fmi2Real(), fmi2Boolean(1)

        def do_step(t: float, h: float) -> None:
            time.value, step.value = t, h
            check("fmi2DoStep", call(component, time, step, no_prior))

        return do_step


def _is_a_simulator(c: Component) -> Simulator:  # for mypy: Component keeps the Simulator protocol
    return c

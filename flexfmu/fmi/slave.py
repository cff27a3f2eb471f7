"""`ModelSlave`: a pythonfmu slave over one flexfmu `Model`.

A definition in fmus/ is only `class Sensor(ModelSlave): model_class = models.Sensor`. This class
registers the model's variables, calls the model's life cycle, keeps direct-feedthrough outputs
current when inputs change, saves and restores the model's complete state, and turns an exception
of the model's code, in any FMI call, into an error message with the instance name, the exception
type and its text, logged with status Error: the call then returns Error (the FMU's runtime,
flexfmu/packaging/runtime.h, returns the worst status logged), and the importer may still free the
instance or restore a saved state. The variables are declared to pythonfmu, whose packaging writes
the FMU's files; its binary is not used.
"""

from __future__ import annotations

import functools
import json
import operator
import os
import traceback
from collections.abc import Callable, Sequence
from typing import Any, ClassVar, TypeVar

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

from .. import __version__, states
from ..model import Model, StepDiscarded
from ..sampling import SampleClock
from ..variables import START_VALUES_RESOURCE
from . import blas

F = TypeVar("F", bound=Callable[..., Any])
_FMI_TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean, "String": String}
_CONVERT = {"Real": float, "Integer": int, "Boolean": bool, "String": str}


def _follow(resources: str) -> None:
    """Point this package at the FMU's current resources folder when the folder it was imported
    from is gone: an importer that unzips the FMU anew for each run in one process (fmpy's
    simulate_fmu, twice) and deletes the old folder would otherwise find no module imported later,
    no stored value (precompute)."""
    import sys

    root = __name__.split(".", 1)[0]
    old = os.path.dirname(sys.modules[root].__file__ or "")
    new = os.path.join(resources, root)
    if os.path.isdir(old) or not os.path.isdir(new):
        return
    for name, module in list(sys.modules.items()):
        if name == root or name.startswith(root + "."):
            if getattr(module, "__path__", None):
                module.__path__[:] = [p.replace(old, new, 1) for p in module.__path__]
            if isinstance(module.__file__, str):
                module.__file__ = module.__file__.replace(old, new, 1)
    precompute = sys.modules.get(f"{root}.precompute")
    if precompute is not None:
        precompute._HERE = new  # type: ignore[attr-defined]


class _Reported(Exception):
    """An exception of the model's code, already logged by `ModelSlave._report`."""


class _Held:
    """What a sampled model shows between its sample instants: the outputs of the last one, every
    other variable as the model has it."""

    def __init__(self, model: Model, outputs: dict[str, Any]) -> None:
        self.__dict__.update(outputs)
        self._model = model

    def __getattr__(self, name: str) -> Any:
        return getattr(self._model, name)


_EMPTY = {"Real": 0.0, "Integer": 0, "Boolean": False, "String": ""}


def fmi_call(
    name: str,
    fallback: Callable[..., Any] = lambda owner, *args: None,
    slave_of: Callable[[Any], ModelSlave] = lambda owner: owner,
) -> Callable[[F], F]:
    """An exception below an FMI call is logged with status Error by the slave (`slave_of` the
    method's owner: the slave itself, or an Instance over it), naming the instance, the call, the
    time and the line (the runtime then returns Error), and the call returns
    `fallback(owner, *args)`: the instance stays whole, and the message says where the model failed."""

    def wrap(method: F) -> F:
        @functools.wraps(method)
        def guarded(owner: Any, *args: Any) -> Any:
            try:
                return method(owner, *args)
            except _Reported:
                return fallback(owner, *args)
            except Exception as exc:
                slave = slave_of(owner)
                slave._report(exc, name, slave._time)
                return fallback(owner, *args)

        return guarded  # type: ignore[return-value]

    return wrap


# What a message names the FMI call it failed in, by the FMI version of the FMU's runtime
CALLS_FMI2 = {"do_step": "fmi2DoStep"}
CALLS_FMI3 = {
    "do_step": "fmi3DoStep",
    "fmi2Terminate": "fmi3Terminate",
    "fmi2GetReal": "fmi3GetFloat64",
    "fmi2GetInteger": "fmi3GetInt32",
    "fmi2GetBoolean": "fmi3GetBoolean",
    "fmi2GetString": "fmi3GetString",
    "fmi2SetReal": "fmi3SetFloat64",
    "fmi2SetInteger": "fmi3SetInt32",
    "fmi2SetBoolean": "fmi3SetBoolean",
    "fmi2SetString": "fmi3SetString",
    "fmi2ExitInitializationMode": "fmi3ExitInitializationMode",
    "fmi2GetFMUstate": "fmi3GetFMUState",
    "fmi2SetFMUstate": "fmi3SetFMUState",
}


def _zeros(kind: str) -> Callable[..., list[Any]]:
    return lambda owner, vrs, *rest: [_EMPTY[kind]] * len(vrs)


class ModelSlave(Fmi2Slave):
    """FMI 2.0 co-simulation slave over the model class named by `model_class`."""

    model_class: ClassVar[type[Model]]
    author = "flexfmu"
    license = "MIT"
    version = __version__

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        cls = type(self).model_class
        self.modelName = type(self).__name__
        self.description = (cls.__doc__ or cls.__name__).strip().splitlines()[0]
        _follow(self.resources)
        self.model = cls()
        if hasattr(self.model, "resource_dir"):
            self.model.resource_dir = self.resources
        self._apply_start_values(cls)
        self._time = 0.0
        self._start_time = 0.0
        self._inputs_time = 0.0  # when the inputs were last set (Model Exchange: held since)
        self._stale = True  # outputs do not yet reflect the latest inputs or time
        self._initializing = False
        self._has_feedthrough = any(v.depends_on for v in cls.variables)
        self._outputs = tuple(v.name for v in cls.variables if v.causality == "output")
        # a sampled model: its sample instants, and the outputs it shows between them (None: the model's own)
        self._clock: SampleClock | None = None
        self._held: dict[str, Any] | None = None
        self._warned_held = False
        # FMI 3.0 with event mode: the sample instants run at the importer's ticks only, and a step
        # only advances time (the outputs, clocked, keep the last tick's values)
        self.ticks_only = False
        self._warned_missed = False
        self.calls = CALLS_FMI2  # the FMI calls' names in messages (fmi/fmi3.py: CALLS_FMI3)
        for v in cls.variables:
            self.register_variable(self._fmi_variable(v), nested=False)
        # Model Exchange's derivative variables der(x), one per continuous state, after the model's
        self._derivatives = tuple(f"der({name})" for name in cls.continuous_states)
        for name in self._derivatives:
            self.register_variable(
                Real(name, causality=Fmi2Causality.local, variability=Fmi2Variability.continuous,
                     getter=lambda name=name: self._derivative(name)),
                nested=False,
            )  # fmt: skip
        # vr -> (name, is output) per FMI type, and per list of value references the importer asks
        # for, what to read: fmi2Get/fmi2Set run on every step, and pythonfmu's own versions look
        # up and type-check each variable, and refresh once per output, on every call
        self._by_type: dict[str, dict[int, tuple[str, bool]]] = {t: {} for t in _FMI_TYPES}
        for vr, var in self.vars.items():
            self._by_type[type(var).__name__][vr] = (var.name, var.causality == Fmi2Causality.output)
        self._reads: dict[tuple[str, tuple[int, ...]], Callable[[], list[Any]]] = {}
        self._writes: dict[tuple[str, tuple[int, ...]], Callable[[Sequence[Any]], None]] = {}

    def _apply_start_values(self, cls: type[Model]) -> None:
        """Start from the values of resources/START_VALUES_RESOURCE where the FMU has one: a copy of
        this FMU made for one component of a system (flexfmu/ssp/start_values.py)."""
        path = os.path.join(self.resources, START_VALUES_RESOURCE)
        if not os.path.isfile(path):
            return
        with open(path, encoding="utf-8") as f:
            values = json.load(f)
        for name, value in values.items():
            setattr(self.model, name, _CONVERT[cls.variable(name).type_name](value))

    def _fmi_variable(self, v: Any) -> Any:
        convert = _CONVERT[v.type_name]
        model = self.model
        causality = getattr(Fmi2Causality, v.causality)
        variability = getattr(Fmi2Variability, v.variability)
        if v.causality == "output":

            def getter(name: str = v.name) -> Any:
                self._refresh()
                return getattr(self._view(), name)
        else:

            def getter(name: str = v.name) -> Any:
                return getattr(model, name)

        def setter(value: Any, name: str = v.name) -> None:
            setattr(model, name, convert(value))
            self._stale = True
            self._inputs_time = self._time

        start = v.start if v.causality != "output" else None
        return _FMI_TYPES[v.type_name](
            v.name,
            start=start,
            causality=causality,
            variability=variability,
            description=v.description,
            getter=getter,
            setter=None if v.causality == "output" else setter,
        )

    # -- fmi2Get*, fmi2Set* ------------------------------------------------------------------------
    def _reader(self, kind: str, vrs: Sequence[int]) -> Callable[[], list[Any]]:
        """A function of no arguments that reads variables `vrs`, of FMI type `kind`, now (made once
        per list of value references, and kept); TypeError when one is not of that type."""
        key = (kind, tuple(vrs))
        kept = self._reads.get(key)
        if kept is not None:
            return kept
        table = self._by_type[kind]
        try:
            entries = [table[vr] for vr in vrs]
        except KeyError as e:
            raise TypeError(f"Variable with valueReference={e.args[0]} is not of type {kind}!") from None
        if not entries:
            return list
        read = operator.attrgetter(*(name for name, _ in entries))
        single, outputs, convert = len(entries) == 1, any(o for _, o in entries), _CONVERT[kind]
        derivatives = any(name in self._derivatives for name, _ in entries)

        def read_now() -> list[Any]:
            if outputs and self._stale:
                self._refresh()
            if derivatives:
                self._store_derivatives()
            got = read(self._view() if outputs else self.model)
            return [convert(got)] if single else [convert(x) for x in got]

        if len(self._reads) < 1000:
            self._reads[key] = read_now
        return read_now

    def _writer(self, kind: str, vrs: Sequence[int]) -> Callable[[Sequence[Any]], None]:
        """A function setting variables `vrs`, of FMI type `kind`, to the values it is given (made
        once per list of value references, and kept); TypeError when one is not of that type, or
        an output."""
        key = (kind, tuple(vrs))
        kept = self._writes.get(key)
        if kept is not None:
            return kept
        table, names = self._by_type[kind], []
        for vr in vrs:
            entry = table.get(vr)
            if entry is None:
                raise TypeError(f"Variable with valueReference={vr} is not of type {kind}!")
            if entry[1]:
                raise TypeError(f"Variable {entry[0]!r} (valueReference={vr}) is an output: it cannot be set")
            names.append(entry[0])
        convert = _CONVERT[kind]

        def write_now(values: Sequence[Any]) -> None:
            model = self.model
            for name, value in zip(names, values):
                setattr(model, name, convert(value))
            self._stale = True
            self._inputs_time = self._time

        if len(self._writes) < 1000:
            self._writes[key] = write_now
        return write_now

    def _store_derivatives(self) -> None:
        """The model's derivatives now, kept as its attributes der(x), which the readers read."""
        for name, value in zip(self._derivatives, self.model.derivatives(self._time, self._inputs_time)):
            setattr(self.model, name, float(value))

    def _derivative(self, name: str) -> float:
        self._store_derivatives()
        return float(getattr(self.model, name))

    def _view(self) -> Any:
        return self.model if self._held is None else _Held(self.model, self._held)

    def _get(self, kind: str, vrs: Sequence[int]) -> list[Any]:
        return self._reader(kind, vrs)()

    def _set(self, kind: str, vrs: Sequence[int], values: Sequence[Any]) -> None:
        self._writer(kind, vrs)(values)

    def reader(self, kind: str, vrs: Sequence[int]) -> Callable[[], list[Any]]:
        """What the FMU's runtime asks for once per list of value references it reads: a function
        of no arguments reading them now, failing as get_real & co. do (logged, zeros returned)."""
        refs, call, zeros = list(vrs), f"fmi2Get{kind}", [_EMPTY[kind]] * len(vrs)
        plain: Callable[[list[int]], list[Any]] = getattr(self, f"get_{kind.lower()}")
        try:
            read_now = self._reader(kind, refs)
        except Exception:  # not of this type: each call fails as get_real & co. do, and says why
            return lambda: plain(refs)

        def guarded() -> list[Any]:
            try:
                return read_now()
            except Exception as exc:
                self._failed(exc, call)
                return list(zeros)

        return guarded

    def writer(self, kind: str, vrs: Sequence[int]) -> Callable[[Sequence[Any]], None]:
        """What the FMU's runtime asks for once per list of value references it writes: a function
        setting them to the values it is given, failing as set_real & co. do (logged)."""
        refs, call = list(vrs), f"fmi2Set{kind}"
        plain: Callable[[list[int], Sequence[Any]], None] = getattr(self, f"set_{kind.lower()}")
        try:
            write_now = self._writer(kind, refs)
        except Exception:  # not of this type, or an output: each call fails as set_real & co. do
            return lambda values: plain(refs, values)

        def guarded(values: Sequence[Any]) -> None:
            try:
                write_now(values)
            except Exception as exc:
                self._failed(exc, call)

        return guarded

    def _failed(self, exc: Exception, call: str) -> None:
        """Log `exc`, raised in FMI call `call`, with status Error, unless it was already."""
        if not isinstance(exc, _Reported):
            self._report(exc, call, self._time)

    @fmi_call("fmi2GetReal", _zeros("Real"))
    def get_real(self, vrs: list[int]) -> list[float]:
        return self._get("Real", vrs)

    @fmi_call("fmi2GetInteger", _zeros("Integer"))
    def get_integer(self, vrs: list[int]) -> list[int]:
        return self._get("Integer", vrs)

    @fmi_call("fmi2GetBoolean", _zeros("Boolean"))
    def get_boolean(self, vrs: list[int]) -> list[bool]:
        return self._get("Boolean", vrs)

    @fmi_call("fmi2GetString", _zeros("String"))
    def get_string(self, vrs: list[int]) -> list[str]:
        return self._get("String", vrs)

    @fmi_call("fmi2SetReal")
    def set_real(self, vrs: list[int], values: list[float]) -> None:
        self._set("Real", vrs, values)

    @fmi_call("fmi2SetInteger")
    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        self._set("Integer", vrs, values)

    @fmi_call("fmi2SetBoolean")
    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        self._set("Boolean", vrs, values)

    @fmi_call("fmi2SetString")
    def set_string(self, vrs: list[int], values: list[str]) -> None:
        self._set("String", vrs, values)

    # -- life cycle --------------------------------------------------------------------------------
    def setup_experiment(
        self, start_time: float, stop_time: float | None = None, tolerance: float | None = None
    ) -> None:
        self._start_time = self._time = float(start_time)

    def enter_initialization_mode(self) -> None:
        self._initializing = True
        self._stale = True

    @fmi_call("fmi2ExitInitializationMode")
    def exit_initialization_mode(self) -> None:
        self._run("initialize", self.model.initialize, self._start_time)
        if type(self).model_class.sampled:
            self._run("initialize", self._start_clock)
        self._run("initialize", blas.limit)
        self._initializing = False
        self._stale = False

    @fmi_call("fmi2Terminate")
    def terminate(self) -> None:
        self.model.terminate()
        self._pass_warnings()

    def _start_clock(self) -> None:
        self._clock = SampleClock(self._start_time, self.model.sample_period())
        self._held = None

    def _refresh(self) -> None:
        if not self._stale or self._held is not None:  # between sample instants the outputs are held
            return
        if self._initializing:
            self._run("initialize", self.model.initialize, self._start_time)
        elif self._has_feedthrough:
            self._run("update_outputs", self.model.update_outputs, self._time)
        self._stale = False
        self._pass_warnings()

    def _pass_warnings(self) -> None:
        for message in self.model.take_warnings():
            self.log(f"{self.instance_name}: {message}", Fmi2Status.warning)

    def do_step(self, current_time: float, step_size: float) -> bool:
        try:
            clock = self._clock
            if self.ticks_only and clock is not None:
                self._step_between_ticks(clock, current_time, step_size)
            elif clock is None or (self._held is None and clock.one_period(current_time, step_size)):
                # unsampled, or sampled and stepped by its period from a sample instant: a plain step
                self._time = current_time
                if self._stale:
                    self._refresh()
                self.model.step(current_time, step_size)
                self._time = current_time + step_size
                self._stale = True
                if clock is not None:
                    clock.next += 1
            else:
                self._step_sampled(current_time, step_size)
            self._pass_warnings()
            return True
        except _Reported:
            return False
        except StepDiscarded as exc:  # logged with status Discard: the step returns fmi2Discard
            self._report(exc, "do_step", current_time, Fmi2Status.discard)
            return False
        except Exception as exc:  # logged with status Error: the runtime returns Error
            self._report(exc, "do_step", current_time)
            return False

    def _step_sampled(self, current_time: float, step_size: float) -> None:
        """Run the sample instants of [current_time, current_time + step_size) with the inputs held
        (flexfmu/sampling.py); the outputs are then the last instant's until the next one."""
        clock = self._clock
        assert clock is not None
        due = clock.due(current_time, step_size)
        if len(due) > 1 and not self._warned_held:
            self._warned_held = True
            self.log(
                f"{self.instance_name}: a step of {step_size:.6g} s spans {len(due)} samples of "
                f"{clock.period:.6g} s at t={current_time:.9g} s: each ran with the inputs held from the "
                "step's start (warned once)",
                Fmi2Status.warning,
            )
        outputs: dict[str, Any] = {}
        for time in due:
            outputs = self._sample_instant(time, current_time)
        self._time = current_time + step_size
        if clock.at_next(self._time):
            self._held, self._stale = None, True
        elif due:
            self._held = outputs

    def _step_between_ticks(self, clock: SampleClock, current_time: float, step_size: float) -> None:
        """A step of an FMI 3.0 instance with event mode: time advances and every clocked variable
        keeps its value (FMI 3.0: they change at their clock's ticks, in Event Mode, only). A sample
        instant in the step that no tick ran is passed over, with a warning the first time."""
        if self._held is None:  # the values set by initialization or by the last tick
            self._refresh()
            self._held = {name: getattr(self.model, name) for name in self._outputs}
        if clock.none_due(current_time, step_size):  # the usual step: from a tick to the next one
            self._time = current_time + step_size
            return
        missed = clock.due(current_time, step_size)
        if not self._warned_missed:
            self._warned_missed = True
            self.log(
                f"{self.instance_name}: the sample instant at t={missed[0]:.9g} s passed without a tick of "
                "sample_clock: with event mode the model samples only when the importer ticks its clock, in "
                "Event Mode (warned once)",
                Fmi2Status.warning,
            )
        clock.next += len(missed)
        self._time = current_time + step_size

    def _sample_instant(self, time: float, current_time: float) -> dict[str, Any]:
        """Run the next sample instant, at `time`, in a step (or tick) from `current_time`: the
        outputs follow its inputs; returns them as they were at the instant, before its update."""
        clock = self._clock
        assert clock is not None
        self._time = time
        if self._held is not None or time != current_time:
            self._held, self._stale = None, True  # a sample instant: outputs follow its inputs
        self._refresh()
        outputs = {name: getattr(self.model, name) for name in self._outputs}
        self.model.step(time, clock.period)
        clock.next += 1
        return outputs

    def open_sample(self, time: float) -> bool:
        """Open the sample instant at `time` (an FMI 3.0 tick of the model's clock, set in Event
        Mode): until run_sample, the outputs follow the inputs at that instant, as they do at a
        step's start without event mode. False, with the error logged, where no instant falls."""
        try:
            self._check_tick(time)
            if self._held is not None or self._time != time:
                self._held, self._stale = None, True
            self._time = time
            return True
        except Exception as exc:
            self._report(exc, "fmi3SetClock (a tick of sample_clock)", time)
            return False

    def _check_tick(self, time: float) -> None:
        clock = self._clock
        if clock is None:
            raise ValueError(f"{type(self.model).__name__} is not sampled: it has no clock to tick")
        if not clock.at_next(time):
            raise ValueError(
                f"sample_clock ticks next at t={clock.instant(clock.next):.9g} s (period {clock.period:.6g} s), "
                f"not at t={time:.9g} s: set it at its ticks only"
            )

    def run_sample(self, time: float) -> bool:
        """Run the sample instant at `time` now, with the inputs as set, as a step starting there
        would (an FMI 3.0 importer's tick of the model's clock, in Event Mode): the outputs are then
        the instant's until the next one, and the next step only advances time to it."""
        try:
            self._check_tick(time)
            self._held = self._sample_instant(time, time)  # the importer's time, to the bit, as a step's
            self._pass_warnings()
            return True
        except _Reported:
            return False
        except Exception as exc:
            self._report(exc, "fmi3UpdateDiscreteStates (a tick of sample_clock)", time)
            return False

    def _run(self, what: str, fn: Any, *args: Any) -> None:
        try:
            fn(*args)
        except Exception as exc:
            self._report(exc, what, self._time)
            raise _Reported() from exc

    def _report(self, exc: Exception, what: str, time: float, status: Fmi2Status = Fmi2Status.error) -> None:
        where = traceback.extract_tb(exc.__traceback__)[-1]
        what = self.calls.get(what, what)
        self.log(
            f"{self.instance_name}: {type(exc).__name__} in {what} at t={time:.9g} s: {exc} "
            f"({where.filename.rsplit('/', 1)[-1]}:{where.lineno})",
            status,
        )

    # -- complete state ----------------------------------------------------------------------------
    @fmi_call("fmi2GetFMUstate", lambda owner: b"")
    def _get_fmu_state(self) -> bytes:
        slave = {
            "time": self._time,
            "start": self._start_time,
            "stale": self._stale,
            "initializing": self._initializing,
            "clock": self._clock,
            "held": self._held,
            "warned_held": self._warned_held,
        }
        return states.dumps({"model": self.model.get_state(), "slave": slave})

    @fmi_call("fmi2SetFMUstate")
    def _set_fmu_state(self, state: bytes) -> None:
        data = states.loads(state)
        self.model.set_state(data["model"])
        s = data["slave"]
        self._time, self._start_time, self._stale, self._initializing = (
            s["time"],
            s["start"],
            s["stale"],
            s["initializing"],
        )
        self._clock, self._held, self._warned_held = s["clock"], s["held"], s["warned_held"]

    @staticmethod
    def _fmu_state_to_bytes(state: bytes) -> bytes:
        return bytes(state)

    @staticmethod
    def _fmu_state_from_bytes(state: bytes) -> bytes:
        return bytes(state)

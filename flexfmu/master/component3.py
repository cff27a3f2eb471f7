"""One running FMI 3.0 co-simulation FMU instance, without event mode, through fmpy's FMU3Slave:
the rules of the FMI 2.0 `Component` (component.py: failures, messages, release) with FMI 3.0's
calls. The algorithm moves each variable as its FMI 2.0 kind (Real, Integer, Boolean, String);
this component reads and writes it as its own FMI 3.0 type (Float64, Int32, Float32, UInt8, ...)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from ctypes import byref
from typing import Any

from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Float64, fmi3ValueReference

from .component import Component, unzipped
from .system import ComponentSpec, Value

# the types with a buffered fast path (ctypes arrays allocated once per reader or writer)
_BUFFERED = {"Float64": fmi3Float64, "Boolean": fmi3Boolean}
# an FMI 3.0 enumeration's values are Int64s (fmi3GetInt64, fmi3SetInt64)
_CALLED_AS = {"Enumeration": "Int64"}


class Fmu3Component(Component):
    """A live FMI 3.0 co-simulation instance of a component of the system."""

    PREFIX = "fmi3"

    def _logger3(self, env: Any, status: int, category: bytes, message: bytes) -> None:
        self._logger(env, b"", status, category, message)

    def instantiate(self, start_time: float, stop_time: float) -> None:
        info = self.info
        self._slave = FMU3Slave(
            guid=info.guid,
            unzipDirectory=str(unzipped(info.path)),
            modelIdentifier=info.model_identifier,
            instanceName=self.name,
        )
        self.time = start_time
        slave: Any = self._slave
        self._call("fmi3InstantiateCoSimulation", slave.instantiate, False, True, False, False, self._logger3)
        self._call("fmi3EnterInitializationMode", slave.enterInitializationMode, None, start_time, stop_time)

    def exit_initialization(self) -> None:
        self._call("fmi3ExitInitializationMode", self._live().exitInitializationMode)
        self._stepping = True

    def release(self) -> None:
        """As the FMI 2.0 component's, but FMI 3.0 allows fmi3Terminate only once initialized: an
        instance still in initialization mode is only freed."""
        if not getattr(self, "_stepping", False):
            self._worst = max(self._worst, 3)  # no fmi3Terminate
        super().release()

    def _types(self, vrs: Sequence[int]) -> list[str]:
        """The FMI 3.0 type each of `vrs` is read and written as (fmi3Get<type>, fmi3Set<type>)."""
        by_vr = {v.vr: _CALLED_AS.get(v.fmi_type, v.fmi_type) for v in self.info.variables.values()}
        return [by_vr[vr] for vr in vrs]

    def reader(self, type_name: str, vrs: Sequence[int]) -> Callable[[], list[Any]]:
        """A function returning the current values of variables `vrs` (all of the FMI 2.0 kind `type_name`)."""
        s, types = self._live(), self._types(vrs)
        kind = types[0] if types else "Float64"
        if len(set(types)) > 1:  # mixed FMI 3.0 types of one kind: one call per variable
            getters = [(getattr(s, f"get{t}"), [vr]) for t, vr in zip(types, vrs)]
            return lambda: [get(one)[0] for get, one in getters]
        raw = self._raw(f"fmi3Get{kind}")
        if raw is None or kind not in _BUFFERED:
            get, vr_list = getattr(s, f"get{kind}"), list(vrs)
            return lambda: get(vr_list)
        n, instance = len(vrs), s.component
        vr, buffer = (fmi3ValueReference * n)(*vrs), (_BUFFERED[kind] * n)()

        def read() -> list[Any]:
            status = raw(instance, vr, n, buffer, n)
            if status > 1:
                raise FMICallException(f"fmi3Get{kind}", status)
            return buffer[:]  # type: ignore[no-any-return]  # a ctypes array slice is a list

        return read

    def writer(self, type_name: str, vrs: Sequence[int]) -> Callable[[Sequence[Any]], None]:
        """A function setting variables `vrs` (all of the FMI 2.0 kind `type_name`) to the values given."""
        s, types = self._live(), self._types(vrs)
        kind = types[0] if types else "Float64"
        if len(set(types)) > 1:
            setters = [(getattr(s, f"set{t}"), [vr]) for t, vr in zip(types, vrs)]

            def write_each(values: Sequence[Any]) -> None:
                for (put, one), value in zip(setters, values):
                    put(one, [value])

            return write_each
        raw = self._raw(f"fmi3Set{kind}")
        if raw is None or kind not in _BUFFERED:
            put, vr_list = getattr(s, f"set{kind}"), list(vrs)
            return lambda values: put(vr_list, list(values))
        n, instance = len(vrs), s.component
        vr, buffer = (fmi3ValueReference * n)(*vrs), (_BUFFERED[kind] * n)()

        def write(values: Sequence[Any]) -> None:
            buffer[:] = values
            status = raw(instance, vr, n, buffer, n)
            if status > 1:
                raise FMICallException(f"fmi3Set{kind}", status)

        return write

    def stepper(self) -> Callable[[float, float], Any]:
        """A function doing fmi3DoStep(t, h) (noSetFMUStatePriorToCurrentPoint true)."""
        raw = self._raw("fmi3DoStep")
        slave = self._live()
        if raw is None:
            do: Callable[[float, float], Any] = slave.doStep
            return do
        instance = slave.component
        event, terminate, early, last = fmi3Boolean(), fmi3Boolean(), fmi3Boolean(), fmi3Float64()
        refs = (byref(event), byref(terminate), byref(early), byref(last))

        def do_step(t: float, h: float) -> None:
            status = raw(instance, t, h, True, *refs)
            if status > 1:
                raise FMICallException("fmi3DoStep", status)

        return do_step

    def set_values(self, values: dict[str, Value]) -> None:
        """Set variables by name (parameters, start values, events); not on the hot path."""
        by_type: dict[str, tuple[list[int], list[Any]]] = {}
        for name, value in values.items():
            v = self.info.variables[name]
            vrs, vals = by_type.setdefault(_CALLED_AS.get(v.fmi_type, v.fmi_type), ([], []))
            vrs.append(v.vr)
            vals.append(value)
        for t, (vrs, vals) in by_type.items():
            self._call(f"fmi3Set{t}", getattr(self._slave, f"set{t}"), vrs, vals)


def fmu_component(spec: ComponentSpec, logging_on: bool = False) -> Component:
    """The live component of `spec`: an FMI 2.0 or an FMI 3.0 instance, as its FMU is."""
    kind = Fmu3Component if spec.info.fmi_version == "3.0" else Component
    return kind(spec, logging_on)

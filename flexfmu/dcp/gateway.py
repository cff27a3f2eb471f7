"""DcpGateway: stands in for any component by driving a DCP 1.0 slave (a rig, another tool's
slave, or `flexfmu device MODEL --protocol dcp`) as its master, over UDP_IPv4.

Its inputs u_1..u_4 feed the slave's inputs named in `input_signals`, its outputs y_1..y_4 are the
slave's outputs named in `output_signals`, in that order; `slave_description` is the slave's .dcpx
(`host` and `port`, where given, override its control address). At initialization the gateway
registers and configures the slave and runs one initialization loop (its initial outputs follow the
inputs then); while the system is still at its start time, reading the outputs after new inputs
runs the loop again.

In NRT (`mode`, the default) each communication step is one STC_do_step of the step's whole
number of time resolutions, waiting for that step's outputs: the step is made when the outputs
are first read at a communication point, with the inputs of that point (a slave of flexfmu sends
the outputs of a step's start, so direct feedthrough is kept, and the step it then makes is the one
the system makes), and a step of the system whose outputs were not read makes it then. Inputs that
change at a point after its step was made (an importer that reads the outputs before it sets the
inputs) are not taken until the next point, with one warning.

In SRT the slave runs on its own clock from the start (pace the run to wall time: `flexfmu run
--realtime`); the gateway sends its inputs as they change and takes the outputs last received. A
step that receives none within `timeout` is counted in `lost` and handled by `policy`: "hold" keeps
the last outputs (warned once), "discard" fails the step.

A slave that stops answering, refuses a request, or goes to an error state fails the step within
`timeout`, with a message that names the slave, its state, its error code and its last log entry
(where it keeps a log).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..gateway.link import check_link, chosen_signals
from ..model import Model, StepDiscarded
from ..variables import Variable
from . import description
from .constants import OpMode, State
from .master import DcpMaster, SlaveFailure, SlaveTimeout, steps_of

N = 4
_INPUTS = tuple(f"u_{i}" for i in range(1, N + 1))


class SlaveLost(StepDiscarded):
    """The slave's outputs did not come in time (policy 'discard': the step returns fmi2Discard)."""


class DcpGateway(Model):
    """Drives a DCP slave as its master: four inputs and four outputs (hardware in the loop)."""

    can_save_state = False  # DCP 1.0 has no PDU to save or restore a slave's state

    variables = (
        Variable("slave_description", "parameter", "", description="The slave's DCP slave description (.dcpx)"),
        Variable("input_signals", "parameter", "", description="The slave's inputs fed by u_1.., comma-separated"),
        Variable(
            "output_signals", "parameter", "", description="The slave's outputs returned in y_1.., comma-separated"
        ),
        Variable(
            "slave_parameters",
            "parameter",
            "",
            description="'name=value;...': the slave's parameters, set by CFG_parameter",
        ),
        Variable("host", "parameter", "", description="The slave's address ('': its description's Control host)"),
        Variable("port", "parameter", 0, "", "The slave's control port (0: its description's)"),
        Variable(
            "mode", "parameter", "NRT", description="'NRT' (STC_do_step per step) or 'SRT' (the slave's own clock)"
        ),
        Variable("timeout", "parameter", 1.0, "s", "Longest wait for the slave"),
        Variable(
            "policy",
            "parameter",
            "hold",
            description="SRT, outputs not come in time: 'hold' them or 'discard' the step",
        ),
        *(Variable(f"u_{i}", "input", 0.0, "", f"Signal {i} to the slave") for i in range(1, N + 1)),
        *(
            Variable(f"y_{i}", "output", 0.0, "", f"Signal {i} from the slave", depends_on=_INPUTS)
            for i in range(1, N + 1)
        ),
        Variable("lost", "output", 0, "", "SRT steps without new outputs so far", depends_on=_INPUTS),
    )

    def initialize(self, start_time: float) -> None:
        if self.mode not in ("NRT", "SRT"):
            raise ValueError(f"parameter 'mode' = {self.mode!r}: give 'NRT' or 'SRT'")
        check_link(self.policy, self.timeout)
        if not self.slave_description:
            raise ValueError("parameter 'slave_description' is empty: give the slave's .dcpx file")
        path = Path(self.slave_description)
        desc = description.read(path)
        inputs = self._signals(desc, path, "input_signals", "input")
        outputs = self._signals(desc, path, "output_signals", "output")
        mode = OpMode[self.mode]
        if mode not in desc.op_modes:
            raise ValueError(
                f"{path}: the slave {desc.name!r} does not run in {self.mode} (its <OpMode> has "
                f"{', '.join(sorted(m.name for m in desc.op_modes))}): give one of those as 'mode'"
            )
        parameters = self._parameters(desc, path)
        self.close()
        self._master = DcpMaster(
            desc, inputs, outputs, self.host or None, int(self.port) or None, mode, float(self.timeout), 1, parameters
        )
        sizes = {
            "input_signals": sum(map(self._master.size, inputs)),
            "output_signals": sum(map(self._master.size, outputs)),
        }
        for name, n in sizes.items():
            if n > N:
                self.close()
                raise ValueError(
                    f"parameter {name!r} = {getattr(self, name)!r}: {n} values, more than the gateway's {N}"
                )
        self._n_in = sizes["input_signals"]
        self._start, self._stepped_to = start_time, start_time
        self._exchanged: tuple[float, tuple[float, ...]] | None = None
        self._warned_late_inputs = False
        self._h: float | None = None
        try:
            self._take(self._master.start(self._inputs()))
            if mode == OpMode.SRT:
                self._master.run()
        except SlaveFailure as e:
            self.close()
            raise RuntimeError(str(e)) from None

    def _signals(self, desc: description.SlaveDescription, path: Path, name: str, causality: str) -> list:
        chosen = chosen_signals(self, name, N)
        known = [v.name for v in desc.variables if v.causality == causality]
        out = []
        for signal in chosen:
            v = desc.named(signal)
            if v is None or v.causality != causality:
                raise ValueError(
                    f"parameter {name!r}: the slave {desc.name!r} ({path}) has no {causality} {signal!r}; "
                    f"its {causality}s: {', '.join(known) or 'none'}"
                )
            out.append(v)
        return out

    def _parameters(self, desc: description.SlaveDescription, path: Path) -> dict[int, Any]:
        values: dict[int, Any] = {}
        for item in filter(None, (x.strip() for x in self.slave_parameters.split(";"))):
            name, _, text = item.partition("=")
            v = desc.named(name.strip())
            if v is None or v.causality not in ("parameter", "structuralParameter"):
                known = ", ".join(x.name for x in desc.variables if x.causality.endswith("arameter")) or "none"
                raise ValueError(
                    f"parameter 'slave_parameters': the slave {desc.name!r} ({path}) has no parameter "
                    f"{name.strip()!r}; its parameters: {known}"
                )
            try:
                values[v.value_reference] = description.parse_value(v.data_type, text.strip())
            except ValueError:
                raise ValueError(
                    f"parameter 'slave_parameters': {item!r}: {text.strip()!r} is not a {v.data_type.name}"
                ) from None
        return values

    def _inputs(self) -> list[float]:
        return [float(getattr(self, n)) for n in _INPUTS[: self._n_in]]

    def _take(self, values: list[Any]) -> None:
        for i, v in enumerate(values[:N], start=1):
            setattr(self, f"y_{i}", float(v))

    def _failed(self, e: SlaveFailure) -> RuntimeError:
        return RuntimeError(str(e))

    def update_outputs(self, time: float) -> None:
        inputs = tuple(self._inputs())
        if self._master.op_mode == OpMode.SRT:
            self._master.send_inputs(inputs)
            try:
                got = self._master.peek()
            except SlaveFailure as e:
                raise self._failed(e) from None
            if got is not None:
                self._take(got)
            return
        if self._exchanged is not None and self._exchanged[0] == time:
            if self._exchanged[1] != inputs and not self._warned_late_inputs:
                self._warned_late_inputs = True
                self.warn(
                    f"the inputs changed at t={time:.9g} s after the DCP slave made its step from there with the "
                    "inputs set before: its outputs and step keep those (DCP steps once per point; an importer "
                    "that sets the gateway's inputs before reading its outputs, as flexfmu's master does, gets "
                    "the slave's direct feedthrough) (warned once)"
                )
            return
        try:
            if self._h is None:  # still at the start: the initialization loop again
                self._take(self._master.initialize(inputs))
            else:
                self._take(self._master.do_step(steps_of(self._h, self._master.desc.resolution), inputs))
                self._stepped_to = time + self._h
        except SlaveFailure as e:
            raise self._failed(e) from None
        self._exchanged = (time, inputs)

    def step(self, time: float, step_size: float) -> None:
        master = self._master
        if master.op_mode == OpMode.SRT:
            self._srt_step(time, step_size)
            return
        try:
            if self._h is None:
                steps_of(step_size, master.desc.resolution)  # a step the slave can make, or the reason
                master.run()
                self._h = step_size
                self._take(master.do_step(steps_of(step_size, master.desc.resolution), self._inputs()))
                self._stepped_to = time + step_size
            elif abs(self._stepped_to - (time + step_size)) > 1e-9 * max(1.0, abs(time)):
                if abs(step_size - self._h) > 1e-12 * max(1.0, self._h):
                    raise RuntimeError(
                        f"a step of {step_size:.9g} s after steps of {self._h:.9g} s: the DCP gateway in NRT "
                        "steps by one communication step throughout"
                    )
                self._take(master.do_step(steps_of(step_size, master.desc.resolution), self._inputs()))
                self._stepped_to = time + step_size
        except SlaveFailure as e:
            raise self._failed(e) from None
        self._exchanged = None

    def _srt_step(self, time: float, step_size: float) -> None:
        master = self._master
        master.send_inputs(self._inputs())
        try:
            got = master.latest(wait=float(self.timeout))
        except SlaveFailure as e:
            raise self._failed(e) from None
        if got is not None:
            self._take(got)
            return
        self.lost += 1
        why = (
            f"the DCP slave {master.desc.name!r} at udp://{master.slave[0]}:{master.slave[1]} sent no outputs "
            f"within {self.timeout:g} s of t={time:.6g} s (in state {master.state.name})"
        )
        if self.policy == "discard":
            raise SlaveLost(why + " (policy 'discard')")
        if self.lost == 1:
            self.warn(
                why + ": policy 'hold' keeps its last outputs from now on, and 'lost' counts the steps (warned once)"
            )

    def terminate(self) -> None:
        """STC_stop and STC_deregister: the slave is ALIVE again for its next master."""
        self.close()

    def close(self) -> None:
        master: DcpMaster | None = getattr(self, "_master", None)
        if master is None:
            return
        del self._master
        try:
            if master.registered and master.state != State.ALIVE:
                master.stop()
        except SlaveFailure:
            pass
        finally:
            master.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass

    def get_state(self) -> dict[str, Any]:
        raise RuntimeError("a DCP slave's state cannot be saved: DCP 1.0 has no PDU for it")


__all__ = ["DcpGateway", "SlaveTimeout"]

"""The fixed-step, multi-rate co-simulation algorithm (libcosim's fixed_step_algorithm, in spirit).

Time is an integer count n of base ticks. A component whose step is k ticks is due at every n that
k divides. At tick n the algorithm, over the due components,
  1. reads the outputs that depend on no input (they already hold their value at t_n),
  2. in Gauss-Seidel order (sources of direct-feedthrough outputs first) sets each component's
     inputs from the latest values and then reads its direct-feedthrough outputs, which therefore
     reflect inputs of the same tick,
  3. steps every due component from t_n over its own step.
Between its steps a component's outputs and inputs are held. With the Jacobi option every output is
read before any input is set, so feedthrough values arrive one tick late.
The algorithm moves values and steps components; it records nothing and reads no scenario. Its
contract with the execution is `initialize`, `do_step(n, observe)` once per tick, `recorder` (what
the observers read), and `export_state`/`import_state` (a saved run); with the components, the
`Simulator` protocol (simulator.py).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

from ..importer import graph
from ..importer.system import Ref, SystemDescription, Value
from .errors import ComponentFailure
from .simulator import Reader, Simulator, Stepper, Writer


@dataclass(frozen=True, kw_only=True)
class AlgorithmState:
    """What the algorithm holds between ticks, for a saved run: the tick and every moved value."""

    tick: int
    values: tuple[Value, ...]


@dataclass(kw_only=True)
class _Outputs:
    """Outputs of one type of one component, read in one call into their slots."""

    read: Reader
    slots: list[int]
    check_finite: bool
    span: slice | None = None  # the slots, when they are one contiguous run (one slice assignment)

    def __post_init__(self) -> None:
        if self.slots and self.slots == list(range(self.slots[0], self.slots[0] + len(self.slots))):
            self.span = slice(self.slots[0], self.slots[0] + len(self.slots))


@dataclass(kw_only=True)
class _Inputs:
    """Inputs of one type of one component, set in one call from their source slots."""

    slots: list[int] = field(default_factory=list)
    factors: list[float] = field(default_factory=list)
    offsets: list[float] = field(default_factory=list)
    vrs: list[int] = field(default_factory=list)
    write: Writer | None = None  # made once every input of the type is known
    transformed: bool = False


@dataclass(kw_only=True)
class _Plan:
    component: Simulator
    decimation: int
    step: float
    independent: list[_Outputs]
    dependent: list[_Outputs]
    inputs: list[_Inputs]
    do_step: Stepper
    last_from: int  # the tick from which a step would end after the stop time: it is shortened


class FixedStepAlgorithm:
    def __init__(self, system: SystemDescription, components: Mapping[str, Simulator]):
        self.system = system
        self.components = components
        self._tick_num, self._tick_den = system.base_step.numerator, system.base_step.denominator
        self.start = system.start_time
        # the run ends at the stop time exactly: at tick n_end, the first at or after it; a step
        # that would end later is shortened to end there
        self.stop = system.stop_time
        self._on_grid, self.n_end = end_tick(system)
        self.jacobi = system.algorithm == "jacobi"
        # one slot per output; unconnected inputs keep the FMU's own value and get no slot
        self._slot_of: dict[Ref, int] = {}
        for name, spec in system.components.items():
            for out in spec.info.outputs():
                self._slot_of[(name, out)] = len(self._slot_of)
        self._values: list[Value] = [0.0] * len(self._slot_of)
        order = graph.feedthrough_order(system.components, system.connections)
        self._plans = [self._plan(name) for name in order]
        # which components are due repeats with the least common multiple of the decimations
        self._cycle = cycle(system)
        self._due: dict[int, list[_Plan]] = {}

    # -- set-up --------------------------------------------------------------------------------------
    def _plan(self, name: str) -> _Plan:
        spec = self.system.components[name]
        comp = self.components[name]
        info = spec.info
        indep: dict[str, tuple[list[int], list[int]]] = {}
        dep: dict[str, tuple[list[int], list[int]]] = {}
        for out in info.outputs():
            v = info.variables[out]
            if v.type == "String":
                continue
            vrs, slots = (dep if info.depends(out) else indep).setdefault(v.type, ([], []))
            vrs.append(v.vr)
            slots.append(self._slot_of[(name, out)])
        ins: dict[str, _Inputs] = {}
        for cn in self.system.connections:
            if cn.target[0] != name:
                continue
            v = info.variables[cn.target[1]]
            g = ins.setdefault(v.type, _Inputs())
            g.vrs.append(v.vr)
            g.slots.append(self._slot_of[cn.source])
            g.factors.append(cn.factor)
            g.offsets.append(cn.offset)
            g.transformed = g.transformed or (cn.factor, cn.offset) != (1.0, 0.0)
        for t, g in ins.items():
            g.write = comp.writer(t, g.vrs)

        def groups(d: dict[str, tuple[list[int], list[int]]]) -> list[_Outputs]:
            return [
                _Outputs(read=comp.reader(t, vrs), slots=slots, check_finite=t == "Real")
                for t, (vrs, slots) in d.items()
            ]

        decimation = self.system.decimation(name)
        return _Plan(
            component=comp,
            decimation=decimation,
            step=float(spec.step),
            independent=groups(indep),
            dependent=groups(dep),
            inputs=list(ins.values()),
            do_step=comp.stepper(),
            last_from=self.n_end - decimation + (1 if self._on_grid else 0),
        )

    # -- value transfer --------------------------------------------------------------------------------
    def _read(self, groups: list[_Outputs]) -> None:
        values = self._values
        for g in groups:
            got = g.read()
            if g.check_finite and not all(map(math.isfinite, got)):  # type: ignore[arg-type]  # Real
                self._not_finite(g, got)
            if g.span is not None:
                values[g.span] = got
            else:
                for slot, x in zip(g.slots, got):
                    values[slot] = x

    def _not_finite(self, g: _Outputs, got: Sequence[Value]) -> None:
        slot, x = next((s, x) for s, x in zip(g.slots, got) if not math.isfinite(x))  # type: ignore[arg-type]
        ((component, variable),) = [ref for ref, s in self._slot_of.items() if s == slot]
        simulator = self.components[component]
        raise ComponentFailure(
            component, simulator.read_call("Real"), simulator.time, "NaN/Inf", f"output {variable!r} is {x}"
        )

    def _write(self, plan: _Plan) -> None:
        values = self._values
        for g in plan.inputs:
            assert g.write is not None  # made in _plan
            if g.transformed:
                g.write([values[s] * f + o for s, f, o in zip(g.slots, g.factors, g.offsets)])  # type: ignore[operator]  # Real
            else:
                g.write([values[s] for s in g.slots])

    def _exchange(self, due: Sequence[_Plan]) -> None:
        p: _Plan | None = None
        try:
            if self.jacobi:
                for p in due:
                    self._read(p.independent)
                    self._read(p.dependent)
                for p in due:
                    self._write(p)
            else:
                for p in due:
                    self._read(p.independent)
                for p in due:
                    self._write(p)
                    self._read(p.dependent)
        except ComponentFailure:
            raise
        except Exception as e:  # an FMI call returned Discard, Error or Fatal, or fmpy failed
            assert p is not None  # the calls are made for a plan
            raise p.component.failure(e) from None

    def _due_at(self, n: int) -> list[_Plan]:
        phase = n % self._cycle
        due = self._due.get(phase)
        if due is None:
            due = [p for p in self._plans if n % p.decimation == 0]
            if len(self._due) < 100_000:
                self._due[phase] = due
        return due

    # -- the algorithm's contract ----------------------------------------------------------------------
    def time_of(self, n: int) -> float:
        """t_n from the tick count: n * base step is rounded once (integer arithmetic), never
        accumulated; the stop time from tick n_end on."""
        return self.start + (n * self._tick_num) / self._tick_den if n < self.n_end else self.stop

    def initialize(self) -> None:
        """In initialization mode, let initial outputs reach their inputs, then leave it."""
        for _ in range(len(self._plans) + 1):  # Gauss-Seidel order settles in one pass; loops are rejected
            before = list(self._values)
            self._exchange(self._plans)
            if self._values == before:
                break
        for p in self._plans:
            p.component.exit_initialization()

    def do_step(self, n: int, observe: Callable[[float], None] | None = None) -> None:
        """Tick n: move the values of t_n among the components due at n, let `observe(t_n)` read
        them (where any component is due, and at n_end), then step those components over their own
        steps. At n_end there is no step: the values of the stop time are moved and observed."""
        t = self.time_of(n)
        due = self._due_at(n)
        self._exchange(due)
        if observe is not None and (due or n >= self.n_end):
            observe(t)
        if n >= self.n_end:
            return
        for p in due:
            p.component.time = t
            try:
                p.do_step(t, self.stop - t if n >= p.last_from else p.step)
            except Exception as e:
                raise p.component.failure(e) from None

    def recorder(self, names: Sequence[Ref]) -> Callable[[], list[Value]]:
        """A function giving the moved values of the outputs `names`, as of the last tick moved."""
        values, slots = self._values, [self._slot_of[ref] for ref in names]
        return lambda: [values[s] for s in slots]

    def export_state(self, n: int) -> AlgorithmState:
        """The algorithm's state at tick n, once its values have moved."""
        return AlgorithmState(tick=n, values=tuple(self._values))

    def import_state(self, state: AlgorithmState) -> int:
        """Go on from a state exported by a run of the same system; returns its tick."""
        if len(state.values) != len(self._values):
            raise ValueError(f"{len(state.values)} values for the {len(self._values)} outputs of this system")
        self._values[:] = state.values
        return state.tick

    def write(self, target: Ref, value: Value) -> None:
        """Set a variable now (used by manipulators at step start)."""
        self.components[target[0]].set_values({target[1]: value})


def end_tick(system: SystemDescription) -> tuple[bool, int]:
    """(whether the stop time is on the base tick grid, the tick the run ends at: the first at or after it)."""
    span = (system.stop_time - system.start_time) / float(system.base_step)
    on_grid = math.isclose(span, round(span), rel_tol=0, abs_tol=1e-6)
    return on_grid, round(span) if on_grid else math.ceil(span)


def cycle(system: SystemDescription) -> int:
    """Ticks after which the components due repeat (every one is due together): the least common
    multiple of their decimations."""
    return math.lcm(*(system.decimation(n) for n in system.components)) if system.components else 1

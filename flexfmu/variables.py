"""Declarations of a model's interface variables, free of any FMI machinery.

A model lists its parameters, inputs and outputs as `Variable` entries. The FMU wrapper registers
them with pythonfmu and the build step writes their units, descriptions and output dependencies
into the modelDescription.xml.
"""

from __future__ import annotations

from dataclasses import dataclass, field

CAUSALITIES = ("parameter", "input", "output")
TYPES = {float: "Real", int: "Integer", bool: "Boolean", str: "String"}

# An FMU's resources file of start values that differ from its model's declared ones (written by
# `flexfmu export --ssp` for a component's bound values: flexfmu/ssp/start_values.py), applied to
# the model at instantiation (flexfmu/fmi/slave.py).
START_VALUES_RESOURCE = "flexfmu_start_values.json"

# SI base-unit exponents (kg, m, s, A, K, mol, cd, rad) of every unit a flexfmu model may declare.
UNITS: dict[str, dict[str, int]] = {
    "": {},
    "1": {},
    "s": {"s": 1},
    "Hz": {"s": -1},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "kg": {"kg": 1},
    "kg.m2": {"kg": 1, "m": 2},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
}


@dataclass(frozen=True)
class Variable:
    """One scalar interface variable of a model.

    `depends_on` lists, for an output, the inputs it depends on directly (direct feedthrough):
    after those inputs are set, reading the output gives a value that reflects them without a
    step. An output with no such inputs only changes when the model steps.
    """

    name: str
    causality: str
    start: float | int | bool | str = 0.0
    unit: str = ""
    description: str = ""
    tunable: bool = False
    depends_on: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        if not self.name.isidentifier():
            raise ValueError(f"variable name {self.name!r} must be a Python identifier")
        if self.causality not in CAUSALITIES:
            raise ValueError(f"variable {self.name!r}: causality {self.causality!r} is not one of {CAUSALITIES}")
        if type(self.start) not in TYPES:
            raise ValueError(f"variable {self.name!r}: start {self.start!r} has unsupported type")
        if self.unit not in UNITS:
            raise ValueError(f"variable {self.name!r}: unit {self.unit!r} is not in flexfmu.variables.UNITS")
        if not self.description:
            raise ValueError(f"variable {self.name!r} needs a description")
        if self.depends_on and self.causality != "output":
            raise ValueError(f"variable {self.name!r}: only outputs have input dependencies")

    @property
    def type_name(self) -> str:
        """FMI type name: Real, Integer, Boolean or String."""
        return TYPES[type(self.start)]

    @property
    def variability(self) -> str:
        """FMI variability."""
        if self.causality == "parameter":
            return "tunable" if self.tunable else "fixed"
        return "continuous" if self.type_name == "Real" else "discrete"


def check_interface(model_name: str, variables: tuple[Variable, ...], states: tuple[str, ...] = ()) -> None:
    """Raise ValueError when names repeat, an output depends on something that is not an input, or a
    continuous state is not a Real output or local variable."""
    names = [v.name for v in variables]
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise ValueError(f"{model_name}: variables declared twice: {', '.join(repeated)}")
    inputs = {v.name for v in variables if v.causality == "input"}
    for v in variables:
        unknown = [d for d in v.depends_on if d not in inputs]
        if unknown:
            raise ValueError(f"{model_name}.{v.name} depends on {unknown}, which are not inputs")
    kinds = {v.name: (v.type_name, v.causality) for v in variables}
    for name in states:
        if kinds.get(name, ("", ""))[0] != "Real" or kinds[name][1] not in ("output", "local"):
            raise ValueError(f"{model_name}: continuous state {name!r} is not a declared Real output or local variable")

"""`flexfmu export SYSTEM --fmu OUT.fmu [--fmi 3]`: the whole system as one FMI 2.0 (or 3.0)
co-simulation FMU, run by fmpy's container_fmu binary, which serves either interface (nested FMUs
under resources/<component>/, each FMI 2.0 or 3.0 as it is, wiring in container.json).

The container steps every component with one fixed step and moves connected values at its own step
boundaries, so it is offered only for single-rate systems without scaled connections or events;
others are refused with the reason. Two faults of fmpy 0.3.32's container writer are avoided by writing the
configuration here: connection types must be FMI 3 names ("Float64", not "Real"), and value
reference 0 is the container's time, so variables[i] of container.json is value reference i + 1.
Start values in container.json must be strings.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import uuid
import zipfile
from collections.abc import Callable, Sequence
from fractions import Fraction
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

import fmpy

from ..importer.errors import InputError, Problem
from ..importer.fmu_info import FmuInfo, VariableInfo
from ..importer.system import Ref, SystemDescription
from .resolving import load_system

_JSON_TYPE = {"Real": "Float64", "Integer": "Int32", "Enumeration": "Int32", "Boolean": "Boolean", "String": "String"}
_BINARY = Path(fmpy.__file__).parent / "container_fmu" / "binaries" / "x86_64-linux" / "container_fmu.so"


def export_fmu(
    system: str | Path,
    out: str | Path,
    outputs: list[str] | None = None,
    inputs: Sequence[str] = (),
    fmu_for: Callable[[Path], Path] | None = None,
    step: Fraction | None = None,
    fmi: int = 2,
) -> Path:
    """Write OUT.fmu; `outputs` ('component.variable') default to every Real output of the system;
    `inputs` are unconnected inputs of components, exposed as the container's inputs. `fmu_for`
    gives the FMU file to pack for a component's (the CLI's --portable passes the portable builds).
    `fmi` 3 gives the container an FMI 3.0 co-simulation interface."""
    if fmi not in (2, 3):
        raise ValueError(f"fmi={fmi!r}: give 2 or 3")
    system, out = Path(system), Path(out)
    desc = load_system(system, step=step)
    problems = _single_rate_problems(desc, system)
    if problems:
        raise InputError(problems)
    comps = list(desc.components.values())
    index = {c.name: i for i, c in enumerate(comps)}
    if outputs is None:
        outputs = [
            f"{c.name}.{v.name}"
            for c in comps
            for v in c.info.variables.values()
            if v.causality == "output" and v.type == "Real"
        ]
    variables = _variables(desc, system, index, outputs, inputs)
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="flexfmu_container_") as tmp:
        partial = _write_archive(desc, Path(tmp), index, variables, fmu_for, out.with_suffix(".fmu.part"), fmi)
    from fmpy.validation import validate_fmu

    errors = validate_fmu(str(partial))
    if errors:
        partial.unlink(missing_ok=True)
        raise InputError(
            Problem(
                str(out),
                "modelDescription.xml",
                "; ".join(errors),
                "report this: the container export should be standard-clean",
            )
        )
    os.replace(partial, out)
    return out


Variable = tuple[str, str, str, "str | None", tuple[int, int]]  # name, type, causality, start, (component, vr)


def _variables(
    desc: SystemDescription, system: Path, index: dict[str, int], outputs: list[str], inputs: Sequence[str]
) -> list[Variable]:
    """The container's variables: the components' set parameters, the exposed inputs, the outputs."""
    variables: list[Variable] = []
    for c in desc.components.values():
        for name, value in c.parameters.items():
            v = c.info.variables[name]
            if f"{c.name}.{name}" in inputs:
                continue  # exposed as an input below, starting from this value
            variables.append((f"{c.name}.{name}", v.type, "parameter", _text(value), (index[c.name], v.vr)))
    connected = desc.connected_inputs()
    for ref in inputs:
        comp, _, name = ref.partition(".")
        given = desc.components[comp].info.variables.get(name) if comp in index else None
        if given is None or given.causality != "input":
            raise InputError(
                Problem(
                    str(system),
                    f"input {ref!r}",
                    "no such component input",
                    "give component.variable of an input (flexfmu info FMU lists them)",
                )
            )
        if (comp, name) in connected:
            raise InputError(
                Problem(
                    str(system),
                    f"input {ref!r}",
                    "is connected inside the system",
                    "expose only unconnected inputs, or remove the connection",
                )
            )
        v = given
        start = desc.components[comp].parameters.get(name, v.start if v.start is not None else "0")
        variables.append((ref, v.type, "input", _text(start), (index[comp], v.vr)))
    for ref in outputs:
        comp, _, name = ref.partition(".")
        if comp not in index or name not in desc.components[comp].info.variables:
            raise InputError(
                Problem(
                    str(system),
                    f"output {ref!r}",
                    "no such component variable",
                    "give component.variable of an output (flexfmu info FMU lists them)",
                )
            )
        v = desc.components[comp].info.variables[name]
        variables.append((ref, v.type, "output", None, (index[comp], v.vr)))
    return variables


def _write_archive(
    desc: SystemDescription,
    root: Path,
    index: dict[str, int],
    variables: list[Variable],
    fmu_for: Callable[[Path], Path] | None,
    partial: Path,
    fmi: int = 2,
) -> Path:
    """The container FMU, staged in `root` and zipped into `partial`."""
    guid = "{" + str(uuid.uuid4()) + "}"
    comps = list(desc.components.values())
    tokens = {}  # of the FMUs packed, which fmu_for may have made another build of
    for c in comps:
        source = c.info.path if fmu_for is None else fmu_for(c.info.path)
        with zipfile.ZipFile(source) as z:
            z.extractall(root / "resources" / c.name)
        tokens[c.name] = c.info.guid if source == c.info.path else FmuInfo.read(source).guid
    binaries = root / "binaries" / ("x86_64-linux" if fmi == 3 else "linux64")
    binaries.mkdir(parents=True)
    shutil.copyfile(_BINARY, binaries / "container_fmu.so")
    step = float(comps[0].step)  # one rate: checked before
    (root / "resources" / "container.json").write_text(
        json.dumps(_configuration(desc, index, variables, guid, step, tokens), indent=1)
    )
    describe = _model_description3 if fmi == 3 else _model_description
    (root / "modelDescription.xml").write_text(describe(desc, variables, guid, step))
    with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as z:
        for path in sorted(root.rglob("*")):
            if path.is_file():
                z.write(path, path.relative_to(root).as_posix())
    return partial


def _text(value: Any) -> str:
    """A start value as container.json and modelDescription.xml want it."""
    return str(value).lower() if isinstance(value, bool) else repr(value) if isinstance(value, float) else str(value)


def _single_rate_problems(desc: SystemDescription, system: Path) -> list[Problem]:
    problems = []
    steps = {c.step for c in desc.components.values()}
    if len(steps) > 1:
        rates = ", ".join(f"{c.name} {float(c.step):g} s" for c in desc.components.values())
        problems.append(
            Problem(
                str(system),
                "Stepping",
                f"components step at different rates ({rates}); a container "
                "FMU couples all of them with one fixed step",
                "give every component the same stepSize, or export with --ssp",
            )
        )
    for c in desc.connections:
        if (c.factor, c.offset) != (1.0, 0.0):
            problems.append(
                Problem(
                    str(system),
                    c.where or "Connection",
                    "a scaled connection (LinearTransformation) cannot be expressed in a container FMU",
                    "scale inside a component, or use --ssp",
                )
            )
    if desc.events:
        problems.append(
            Problem(
                str(system),
                desc.events[0].where or "events",
                "scenario events cannot be expressed in a container FMU",
                "put them in a Scenario component, or use --ssp",
            )
        )
    return problems


def _configuration(
    desc: SystemDescription,
    index: dict[str, int],
    variables: list[Variable],
    guid: str,
    step: float,
    tokens: dict[str, str],
) -> dict[str, Any]:
    def end(ref: Ref) -> VariableInfo:  # (component, variable) -> its VariableInfo
        return desc.components[ref[0]].info.variables[ref[1]]

    return {
        "containerVersion": "0.1.0",
        "instantiationToken": guid,
        "fixedStepSize": step,
        "parallelDoStep": False,
        "components": [
            {
                "fmiMajorVersion": c.info.fmi_version[0],
                "name": c.name,
                "instantiationToken": tokens[c.name],
                "modelIdentifier": c.info.model_identifier,
                "path": c.name,
            }
            for c in desc.components.values()
        ],
        # variables[i] is value reference i + 1 (0 is time)
        "variables": [
            {"variableType": _JSON_TYPE[t], "mappings": [list(m)], **({"start": [s]} if s is not None else {})}
            for _, t, _, s, m in variables
        ],
        "connections": [
            {
                "variableType": _JSON_TYPE[end(c.source).type],
                "srcComponent": index[c.source[0]],
                "dstComponent": index[c.target[0]],
                "srcValueReferences": [end(c.source).vr],
                "dstValueReferences": [end(c.target).vr],
                "size": 1,
            }
            for c in desc.connections
        ],
    }


def _model_description(desc: SystemDescription, variables: list[Variable], guid: str, step: float) -> str:
    rows = [
        '<ScalarVariable name="time" valueReference="0" causality="independent" variability="continuous">'
        "<Real/></ScalarVariable>"
    ]
    outputs = []
    for i, (name, t, causality, start, _) in enumerate(variables, start=1):
        fmi_type = "Integer" if t == "Enumeration" else t
        if causality == "parameter":
            rows.append(
                f'<ScalarVariable name={quoteattr(name)} valueReference="{i}" causality="parameter" '
                f'variability="fixed" initial="exact"><{fmi_type} start={quoteattr(start or "")}/></ScalarVariable>'
            )
        elif causality == "input":
            rows.append(
                f'<ScalarVariable name={quoteattr(name)} valueReference="{i}" causality="input" '
                f'variability="{"continuous" if fmi_type == "Real" else "discrete"}">'
                f"<{fmi_type} start={quoteattr(start or '')}/></ScalarVariable>"
            )
        else:
            rows.append(
                f'<ScalarVariable name={quoteattr(name)} valueReference="{i}" causality="output" '
                f'variability="{"continuous" if fmi_type == "Real" else "discrete"}"><{fmi_type}/></ScalarVariable>'
            )
            outputs.append(i + 1)  # ModelVariables index (1-based; time is 1)
    unknowns = "".join(f'<Unknown index="{k}"/>' for k in outputs)
    variable = "true" if all(c.info.variable_step for c in desc.components.values()) else "false"
    return (
        f'<?xml version="1.0" encoding="UTF-8"?>\n<fmiModelDescription fmiVersion="2.0" modelName={quoteattr(desc.name)} '
        f'guid="{guid}" generationTool="flexfmu export --fmu (fmpy container_fmu)" variableNamingConvention="structured">\n'
        f'<CoSimulation modelIdentifier="container_fmu" canHandleVariableCommunicationStepSize="{variable}"/>\n'
        f'<DefaultExperiment startTime="{desc.start_time!r}" stopTime="{desc.stop_time!r}" stepSize="{step!r}"/>\n'
        f"<ModelVariables>\n" + "\n".join(rows) + "\n</ModelVariables>\n"
        f"<ModelStructure><Outputs>{unknowns}</Outputs><InitialUnknowns>{unknowns}</InitialUnknowns></ModelStructure>\n"
        "</fmiModelDescription>\n"
    )


def _model_description3(desc: SystemDescription, variables: list[Variable], guid: str, step: float) -> str:
    """The container's FMI 3.0 modelDescription.xml: value reference 0 is time, variables[i] is i + 1."""
    rows = ['<Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>']
    outputs = []
    for i, (name, t, causality, start, _) in enumerate(variables, start=1):
        fmi_type = _JSON_TYPE[t]  # FMI 3.0's type names, as container.json's
        variability = "fixed" if causality == "parameter" else "continuous" if fmi_type == "Float64" else "discrete"
        head = f'<{fmi_type} name={quoteattr(name)} valueReference="{i}" causality="{causality}" variability="{variability}"'
        if causality == "output":
            rows.append(f"{head}/>")
            outputs.append(i)
        elif fmi_type == "String":
            rows.append(f"{head}><Start value={quoteattr(start or '')}/></String>")
        else:
            rows.append(f"{head} start={quoteattr(start or '')}/>")
    structure = "".join(f'<Output valueReference="{i}"/>' for i in outputs) + "".join(
        f'<InitialUnknown valueReference="{i}"/>' for i in outputs
    )
    variable = "true" if all(c.info.variable_step for c in desc.components.values()) else "false"
    return (
        f'<?xml version="1.0" encoding="UTF-8"?>\n<fmiModelDescription fmiVersion="3.0" modelName={quoteattr(desc.name)} '
        f'instantiationToken="{guid}" generationTool="flexfmu export --fmu --fmi 3 (fmpy container_fmu)" '
        'variableNamingConvention="structured">\n'
        f'<CoSimulation modelIdentifier="container_fmu" canHandleVariableCommunicationStepSize="{variable}" '
        f'fixedInternalStepSize="{step!r}"/>\n'
        f'<DefaultExperiment startTime="{desc.start_time!r}" stopTime="{desc.stop_time!r}" stepSize="{step!r}"/>\n'
        f"<ModelVariables>\n" + "\n".join(rows) + "\n</ModelVariables>\n"
        f"<ModelStructure>{structure}</ModelStructure>\n"
        "</fmiModelDescription>\n"
    )

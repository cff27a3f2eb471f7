"""Write small SSP system descriptions (tests, reports and benchmarks build systems with it), with
the connectors they use declared as SSP 1.0 tools need them (flexfmu.ssp.connectors)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

HEAD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription version="1.0" name="{name}"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
    xmlns:fx="https://flexfmu.org/ssp/1">
  <ssd:System name="{name}">
"""


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return f'<ssv:Boolean value="{str(v).lower()}"/>'
    if isinstance(v, int):
        return f'<ssv:Integer value="{v}"/>'
    if isinstance(v, float):
        return f'<ssv:Real value="{v!r}"/>'
    return f'<ssv:String value="{v}"/>'


def component(name: str, fmu: Path, step: str, **params: Any) -> str:
    """A Component element with inline parameter values and a flexfmu stepping annotation."""
    binding = ""
    if params:
        ps = "".join(f'<ssv:Parameter name="{k}">{_value(v)}</ssv:Parameter>' for k, v in params.items())
        binding = (
            f"<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>"
            f'<ssv:ParameterSet version="1.0" name="{name}"><ssv:Parameters>{ps}</ssv:Parameters>'
            f"</ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>"
        )
    return (
        f'    <ssd:Component name="{name}" source="{fmu}">{binding}<ssd:Annotations>'
        f'<ssc:Annotation type="org.flexfmu"><fx:Stepping stepSize="{step}"/></ssc:Annotation>'
        f"</ssd:Annotations></ssd:Component>\n"
    )


def connection(src: str, dst: str) -> str:
    """A Connection element from 'component.output' to 'component.input'."""
    (a, b), (c, d) = src.split("."), dst.split(".")
    return f'      <ssd:Connection startElement="{a}" startConnector="{b}" endElement="{c}" endConnector="{d}"/>\n'


def write(
    path: Path,
    components: Sequence[str],
    connections: Sequence[str] = (),
    stop: float = 1.0,
    start: float = 0.0,
    system_annotations: str = "",
    name: str = "test",
) -> Path:
    """Write an .ssd of `components` and `connections` ('a.out->b.in') to `path`, and declare the
    connectors they use. A system that does not load (tests of bad input) is written as given."""
    text = HEAD.format(name=name) + "    <ssd:Elements>\n" + "".join(components) + "    </ssd:Elements>\n"
    if connections:
        text += (
            "    <ssd:Connections>\n"
            + "".join(connection(*c.split("->")) for c in connections)
            + "    </ssd:Connections>\n"
        )
    if system_annotations:
        text += (
            f'    <ssd:Annotations><ssc:Annotation type="org.flexfmu">{system_annotations}'
            f"</ssc:Annotation></ssd:Annotations>\n"
        )
    text += (
        f'  </ssd:System>\n  <ssd:DefaultExperiment startTime="{start}" stopTime="{stop}"/>\n'
        f"</ssd:SystemStructureDescription>\n"
    )
    path.write_text(text)
    from ..importer.errors import InputError
    from .connectors import complete_file

    try:
        complete_file(path)
    except InputError:
        pass  # the system's own problems are for the reader of the file to report
    return path

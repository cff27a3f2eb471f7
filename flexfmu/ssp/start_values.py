"""FMU copies whose start values are a component's bound parameter values.

SSP tools differ in what they read of a system's parameters: Ecos applies a ParameterSet only when
it is named with `--parameterSet`, FMU-Manipulation-Toolbox's fmucontainer reads no
ParameterBindings at all, libcosim reads them. A tool that reads none runs every FMU on its
defaults, a different system. `flexfmu export --ssp` therefore packs, for every component with
bound values, a copy of its FMU whose defaults are those values:

- modelDescription.xml: each bound variable's `start` is the bound value, and the GUID is derived
  from the original GUID and the values (another XML, another fingerprint);
- resources/flexfmu_start_values.json: the same values, which the FMU's slave applies to its model
  at instantiation (flexfmu.fmi.slave), so the FMU really starts from them;
- resources/flexfmu_build.json: the new GUID, which the FMU's runtime checks at instantiation.

Start values are an FMU's defaults, so the copy is plain FMI 2.0. An FMU that flexfmu did not
build has no such file: its copy would only change what its XML shows, not what its code starts
from, so its bound values travel in the ParameterBindings alone, and `lost_by_tools` names them.
"""

from __future__ import annotations

import json
import uuid
import zipfile
from pathlib import Path
from typing import Any

from lxml import etree

from ..importer.system import ComponentSpec
from ..variables import START_VALUES_RESOURCE

START_VALUES_FILE = f"resources/{START_VALUES_RESOURCE}"
BUILD_RECORD = "resources/flexfmu_build.json"  # flexfmu/packaging/builder.py's BUILD_FILE


def _xml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def token_of(root: Any) -> str:
    """The attribute that names the FMU's build: guid (FMI 2.0), instantiationToken (FMI 3.0)."""
    return "instantiationToken" if root.get("fmiVersion", "").startswith("3") else "guid"


def _set_start(variable: Any, value: Any) -> None:
    """FMI 2.0: the start of the ScalarVariable's type element; FMI 3.0: of the variable itself (a
    String's as its <Start value=.../>)."""
    if variable.tag == "ScalarVariable":
        next(iter(variable)).set("start", _xml_value(value))  # Real, Integer, Boolean, String or Enumeration
    elif variable.tag == "String":
        start = variable.find("Start")
        (start if start is not None else etree.SubElement(variable, "Start")).set("value", _xml_value(value))
    else:
        variable.set("start", _xml_value(value))


def with_start_values(xml: bytes, values: dict[str, Any]) -> bytes:
    """modelDescription.xml (FMI 2.0 or 3.0) with `values` as the start values of those variables,
    and a new guid or instantiationToken derived from the old one and the values."""
    root = etree.fromstring(xml)
    token = token_of(root)
    variables = root.find("ModelVariables")
    found = set()
    for v in variables if variables is not None else ():
        if isinstance(v.tag, str) and v.get("name") in values:
            _set_start(v, values[v.get("name")])
            found.add(v.get("name"))
    missing = set(values) - found
    if missing:
        raise ValueError(f"modelDescription.xml has no variables {sorted(missing)}")
    fingerprint = json.dumps(sorted((k, _xml_value(v)) for k, v in values.items()))
    root.set(token, f"{{{uuid.uuid5(uuid.UUID(root.get(token).strip('{}')), fingerprint)}}}")
    return bytes(etree.tostring(root, xml_declaration=True, encoding="UTF-8"))


def write_copy(source: Path, values: dict[str, Any], out: Path) -> Path:
    """Write to `out` a copy of `source` (one of our FMUs) that starts from `values`, its build
    record holding the copy's GUID (the FMU's runtime checks the GUID it is given against it)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(source) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        description = with_start_values(src.read("modelDescription.xml"), values)
        root = etree.fromstring(description)
        token = token_of(root)
        guid = root.get(token)
        for item in src.infolist():
            if item.filename == START_VALUES_FILE:
                continue
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                data = description
            elif item.filename == BUILD_RECORD:
                data = json.dumps({**json.loads(data), token: guid}, indent=2).encode()
            dst.writestr(item, data)
        dst.writestr(START_VALUES_FILE, json.dumps(values, indent=1, sort_keys=True))
    return out


def lost_by_tools(spec: ComponentSpec) -> list[str]:
    """What tools that read no ParameterBindings would not get of `spec`'s bound values: one line
    per parameter of an FMU that flexfmu did not build."""
    if spec.info.ours or not spec.parameters:
        return []
    return [
        f"{spec.name}.{name} = {value!r}: {spec.source.name} was not built by flexfmu, so its copy cannot "
        "start from this value; it is kept in the ParameterBinding only, and tools that read no bindings "
        "(Ecos without --parameterSet, fmucontainer) run the FMU's own start value"
        for name, value in spec.parameters.items()
    ]

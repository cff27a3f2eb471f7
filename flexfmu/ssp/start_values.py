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


def with_start_values(xml: bytes, values: dict[str, Any]) -> bytes:
    """modelDescription.xml with `values` as the start values of those variables, and a new GUID."""
    root = etree.fromstring(xml)
    found = set()
    for sv in root.iterfind("ModelVariables/ScalarVariable"):
        name = sv.get("name")
        if name in values:
            type_element = next(iter(sv))  # Real, Integer, Boolean, String or Enumeration
            type_element.set("start", _xml_value(values[name]))
            found.add(name)
    missing = set(values) - found
    if missing:
        raise ValueError(f"modelDescription.xml has no variables {sorted(missing)}")
    fingerprint = json.dumps(sorted((k, _xml_value(v)) for k, v in values.items()))
    root.set("guid", f"{{{uuid.uuid5(uuid.UUID(root.get('guid').strip('{}')), fingerprint)}}}")
    return bytes(etree.tostring(root, xml_declaration=True, encoding="UTF-8"))


def write_copy(source: Path, values: dict[str, Any], out: Path) -> Path:
    """Write to `out` a copy of `source` (one of our FMUs) that starts from `values`, its build
    record holding the copy's GUID (the FMU's runtime checks the GUID it is given against it)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(source) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        description = with_start_values(src.read("modelDescription.xml"), values)
        guid = etree.fromstring(description).get("guid")
        for item in src.infolist():
            if item.filename == START_VALUES_FILE:
                continue
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                data = description
            elif item.filename == BUILD_RECORD:
                data = json.dumps({**json.loads(data), "guid": guid}, indent=2).encode()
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

"""The live component of a system's component: the kind its FMU is (FMI 2.0 or 3.0, co-simulation
or Model Exchange)."""

from __future__ import annotations

from ..importer.system import ComponentSpec
from .component import Component, FmuComponent
from .component3 import Fmu3Component
from .extractions import Extractions
from .model_exchange import ModelExchange2, ModelExchange3


def fmu_component(
    spec: ComponentSpec, logging_on: bool = False, extractions: Extractions | None = None
) -> FmuComponent:
    """The live component of `spec`: an FMI 2.0 or an FMI 3.0 instance, as its FMU is, unzipped in
    `extractions` (the process's shared ones by default); an FMU with Model Exchange only is
    integrated by the master (model_exchange.py)."""
    if spec.info.interface == "ModelExchange":
        kind = ModelExchange3 if spec.info.fmi_version == "3.0" else ModelExchange2
        return kind(spec, logging_on, extractions)
    if spec.info.fmi_version == "3.0":
        return Fmu3Component(spec, logging_on, extractions)
    return Component(spec, logging_on, extractions)

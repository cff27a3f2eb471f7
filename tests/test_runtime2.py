"""The FMI 2.0 runtime (flexfmu/packaging/runtime2.c) as an importer meets it through fmpy: what it
refuses and why, the resource URIs it follows, the calls of a step's status, what the FMU carries,
and that loads from fresh folders leave nothing behind (both runtimes)."""

from __future__ import annotations

import ctypes
import tempfile
import zipfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Real
from fmpy.fmi3 import FMU3Slave


@contextmanager
def unzipped(fmu: Path) -> Iterator[tuple[str, Any]]:
    with tempfile.TemporaryDirectory() as folder:
        yield extract(str(fmu), folder), read_model_description(str(fmu))


def slave_of(folder: str, md: Any) -> FMU2Slave:
    return FMU2Slave(
        guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="instance"
    )


def instantiate_raw(slave: FMU2Slave, guid: str, resources: str, fmu_type: int = 1) -> tuple[int | None, list[str]]:
    """fmi2Instantiate called directly: (the component or None, the messages logged)."""
    messages: list[str] = []

    def log(env: Any, name: bytes, status: int, category: bytes, message: bytes) -> None:
        messages.append(f"{status} {category.decode()}: {message.decode()}")

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(log)
    component = slave._functions["fmi2Instantiate"](
        b"instance", fmu_type, guid.encode(), resources.encode(), ctypes.byref(callbacks), 0, 0
    )
    return component, messages


def test_a_guid_not_the_fmus_own_is_refused_with_the_reason(project_fmus):
    with unzipped(project_fmus["Sensor"]) as (folder, md):
        slave = slave_of(folder, md)
        resources = Path(folder, "resources").as_uri()
        component, messages = instantiate_raw(slave, "{00000000-0000-0000-0000-000000000000}", resources)
        assert component is None
        assert messages == [
            "3 logStatusError: instance: instantiation failed: guid '{00000000-0000-0000-0000-000000000000}' is "
            f"not this FMU's '{md.guid}': give the guid of its modelDescription.xml (the FMU and its description "
            "differ)"
        ]
        good, _ = instantiate_raw(slave, md.guid, resources)
        assert good is not None
        slave._functions["fmi2FreeInstance"](good)
        slave.freeLibrary()


def test_a_resource_location_that_is_not_a_uri_and_model_exchange_are_refused(project_fmus):
    with unzipped(project_fmus["Sensor"]) as (folder, md):
        slave = slave_of(folder, md)
        plain_path = str(Path(folder, "resources"))
        component, messages = instantiate_raw(slave, md.guid, plain_path)
        assert component is None
        assert messages == [
            f"3 logStatusError: instance: instantiation failed: fmuResourceLocation {plain_path!r} is not a file: "
            "URI: give file:///path/to/resources"
        ]
        component, messages = instantiate_raw(slave, md.guid, Path(plain_path).as_uri(), fmu_type=0)
        assert component is None
        assert messages == [
            "3 logStatusError: instance: instantiation failed: Sensor declares no continuous states: this FMU is for "
            "co-simulation only (no Model Exchange)"
        ]
        slave.freeLibrary()


def test_a_resource_uri_with_escaped_characters_is_followed(project_fmus, tmp_path):
    """A folder with a space and a percent sign, as file:///...%20...%25...: the model finds its files."""
    folder = tmp_path / "an FMU 100%"
    extract(str(project_fmus["TipController"]), str(folder))
    md = read_model_description(str(project_fmus["TipController"]))
    slave = slave_of(str(folder), md)
    uri = (folder / "resources").as_uri()
    assert "%20" in uri and "%25" in uri
    component, messages = instantiate_raw(slave, md.guid, uri)
    assert component is not None, messages
    slave._functions["fmi2FreeInstance"](component)
    slave.freeLibrary()


def test_after_a_step_the_status_calls_say_where_it_ended(project_fmus):
    with unzipped(project_fmus["Sensor"]) as (folder, md):
        slave = slave_of(folder, md)
        slave.instantiate()
        slave.setupExperiment(startTime=0.5)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        slave.doStep(0.5, 0.125)
        f, c = slave._functions, slave.component
        last, terminated = fmi2Real(), ctypes.c_int(7)
        assert f["fmi2GetRealStatus"](c, 2, ctypes.byref(last)) == 0  # fmi2LastSuccessfulTime
        assert last.value == 0.625
        assert f["fmi2GetBooleanStatus"](c, 3, ctypes.byref(terminated)) == 0  # fmi2Terminated
        assert terminated.value == 0
        status = ctypes.c_int()
        assert f["fmi2GetStatus"](c, 0, ctypes.byref(status)) == 2  # fmi2DoStepStatus: Discard, nothing pending
        slave.terminate()
        slave.freeInstance()
        slave.freeLibrary()


def test_the_cancel_and_derivative_calls_are_refused_with_a_message(project_fmus):
    messages: list[str] = []
    with unzipped(project_fmus["Sensor"]) as (folder, md):
        slave = slave_of(folder, md)
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(
            lambda env, name, status, category, message: messages.append(message.decode())
        )
        slave.instantiate(callbacks=callbacks)
        f, c = slave._functions, slave.component
        assert f["fmi2CancelStep"](c) == 3
        assert messages[-1] == (
            "instance: fmi2CancelStep (every step finishes before fmi2DoStep returns) is not supported by this "
            "FMU (flexfmu FMI 2.0 co-simulation)"
        )
        slave.freeInstance()
        slave.freeLibrary()


@pytest.mark.parametrize("name", ["Sensor", "TipController"])
def test_an_fmi2_fmu_carries_our_runtime_alone(project_fmus, name):
    """One binary, ours: neither pythonfmu's binary nor a loader in front of it."""
    with zipfile.ZipFile(project_fmus[name]) as z:
        binaries = [n for n in z.namelist() if n.startswith("binaries/") and not n.endswith("/")]
        assert binaries == [f"binaries/linux64/{name}.so"]
        assert b"flexfmu FMI 2.0 co-simulation" in z.read(binaries[0])


def test_a_file_uri_with_a_host_is_followed(project_fmus, tmp_path):
    """file://localhost/path names the same folder as file:///path (RFC 8089)."""
    folder = tmp_path / "unzipped"
    extract(str(project_fmus["Sensor"]), str(folder))
    md = read_model_description(str(project_fmus["Sensor"]))
    slave = slave_of(str(folder), md)
    component, messages = instantiate_raw(slave, md.guid, f"file://localhost{folder}/resources")
    assert component is not None, messages
    slave._functions["fmi2FreeInstance"](component)
    slave.freeLibrary()


def test_loading_from_fresh_folders_again_and_again_leaves_nothing_behind(project_fmus, fmi3_fmus):
    """Each load from a new folder, instantiated, freed and unloaded, adds no sys.path entry and no
    module: the runtime's loader is one module per process, shared by every FMU's binary."""
    import sys

    for fmu in (project_fmus["Sensor"], fmi3_fmus["Sensor"]):
        md = read_model_description(str(fmu))
        kind = FMU2Slave if md.fmiVersion.startswith("2") else FMU3Slave
        sizes = []
        for _ in range(4):
            with tempfile.TemporaryDirectory() as folder:
                slave = kind(
                    guid=md.guid,
                    unzipDirectory=extract(str(fmu), folder),
                    modelIdentifier=md.coSimulation.modelIdentifier,
                )
                slave.instantiate()
                slave.terminate()
                slave.freeInstance()
                slave.freeLibrary()
            sizes.append((len(sys.path), len(sys.modules)))
        assert sizes[1:] == sizes[:1] * 3, sizes
        assert len([m for m in sys.modules if m.startswith("_flexfmu_runtime_")]) == 1

"""The DcpGateway FMU in a system, driving `flexfmu device MODEL --protocol dcp`: a shipped
system's component replaced by its DCP twin (the gateway, with the slave serving the component's
model with the component's parameters) gives every signal of the system bit for bit in NRT; bad
descriptions and signal lists are refused before the run; a slave killed mid-run fails the run
within the timeout, naming the slave, with the rows recorded until then."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from dcp_slaves import Slave

from flexfmu import load_system, run_system
from flexfmu.importer.fmu_info import FmuInfo
from flexfmu.importer.system import ComponentSpec, ConnectionSpec, SystemDescription
from flexfmu.master.errors import ComponentFailure

PROJECT = Path(__file__).resolve().parent.parent


def twin(
    desc: SystemDescription, name: str, gateway: Path, dcpx: Path, **extra
) -> tuple[SystemDescription, dict[str, str]]:
    """`desc` with component `name` replaced by a DcpGateway driving the slave of `dcpx`: its
    connected inputs become u_1.., its connected outputs y_1..; returns the system and, for each
    of the component's outputs, the gateway's output that stands for it."""
    spec = desc.components[name]
    inputs = sorted({c.target[1] for c in desc.connections if c.target[0] == name})
    outputs = sorted({c.source[1] for c in desc.connections if c.source[0] == name})
    variables = spec.info.variables
    parameters = {k: v for k, v in spec.parameters.items() if variables[k].causality == "parameter"}
    given = ";".join(f"{k}={_text(v)}" for k, v in parameters.items())
    u = {v: f"u_{i}" for i, v in enumerate(inputs, start=1)}
    y = {v: f"y_{i}" for i, v in enumerate(outputs, start=1)}
    gateway_spec = ComponentSpec(
        name=name,
        source=gateway,
        info=FmuInfo.read(gateway),
        step=spec.step,
        parameters={
            "slave_description": str(dcpx),
            "input_signals": ",".join(inputs),
            "output_signals": ",".join(outputs),
            "slave_parameters": given,
            **extra,
        },
        where=f"the DCP twin of {spec.where}",
    )

    def rewired(c: ConnectionSpec) -> ConnectionSpec:
        source = (name, y[c.source[1]]) if c.source[0] == name else c.source
        target = (name, u[c.target[1]]) if c.target[0] == name else c.target
        return dataclasses.replace(c, source=source, target=target)

    return (
        dataclasses.replace(
            desc, components={**desc.components, name: gateway_spec}, connections=[rewired(c) for c in desc.connections]
        ),
        {f"{name}.{v}": f"{name}.{y[v]}" for v in outputs},
    )


def _text(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


CASES = [
    ("systems/paper_a/step_dynamic.ssd", "vision_position", "Sensor", 2.0),
    ("systems/paper_b/experiment1.ssd", "encoder", "IncrementalEncoder", 2.0),
    ("systems/paper_b/experiment1.ssd", "strain_gauge", "Sensor", 2.0),
]


@pytest.mark.parametrize("system, name, model, stop", CASES, ids=[f"{c[0].split('/')[1]}-{c[1]}" for c in CASES])
def test_a_component_replaced_by_its_dcp_twin_gives_every_signal_bit_for_bit(
    tmp_path, project_fmus, system, name, model, stop
):
    desc = load_system(PROJECT / system, stop_time=stop)
    slave = Slave(tmp_path, model, "--resolution", str(desc.components[name].step))
    try:
        twinned, stands_for = twin(desc, name, project_fmus["DcpGateway"], slave.dcpx)
        original = run_system(desc)
        through_dcp = run_system(twinned)
    finally:
        log = slave.end()
    assert "registered with the master" in log and "deregistered" not in log.replace("STC_deregister", ""), log
    assert np.array_equal(original.time, through_dcp.time) and len(original.time) > 100
    compared = 0
    for signal in original.signals:
        theirs = stands_for.get(signal, signal)
        if signal.startswith(f"{name}.") and signal not in stands_for:
            continue  # an output of the component nothing reads: the twin does not carry it
        assert np.array_equal(original[signal], through_dcp[theirs]), signal
        compared += 1
    assert compared >= 5 and stands_for


def test_a_slave_killed_mid_run_fails_the_run_within_the_timeout_and_keeps_the_rows(tmp_path, project_fmus):
    desc = load_system(PROJECT / "systems/paper_b/experiment1.ssd", stop_time=3.0)
    slave = Slave(tmp_path, "IncrementalEncoder", "--resolution", str(desc.components["encoder"].step))
    twinned, _ = twin(desc, "encoder", project_fmus["DcpGateway"], slave.dcpx, timeout=0.3)
    killed = False

    def kill_at(done: float) -> None:  # the run's progress, 0 to 1
        nonlocal killed
        if done >= 1 / 3 and not killed:
            slave.proc.kill()
            killed = True

    from flexfmu.master.run import execute

    try:
        with pytest.raises(ComponentFailure) as failed:
            execute(twinned, progress=kill_at)
    finally:
        slave.end()
    message = str(failed.value)
    assert "encoder" in message and "the DCP slave 'IncrementalEncoder'" in message and "did not answer" in message, (
        message
    )
    kept = failed.value.result  # type: ignore[attr-defined]
    assert 0.9 <= kept.time[-1] < 1.2


@pytest.mark.parametrize(
    "settings, says",
    [
        ({"input_signals": "no_such"}, "has no input 'no_such'"),
        ({"output_signals": "true_value"}, "has no output 'true_value'"),
        ({"slave_parameters": "gain=abc"}, "'abc' is not a float64"),
        ({"mode": "HRT"}, "give 'NRT' or 'SRT'"),
        ({"slave_description": "missing.dcpx"}, "missing.dcpx: cannot read the slave description"),
    ],
    ids=["unknown input", "an input as output", "bad parameter", "hard real time", "no description"],
)
def test_bad_settings_are_refused_before_the_run_naming_what(tmp_path, project_fmus, settings, says):
    desc = load_system(PROJECT / "systems/paper_b/experiment1.ssd", stop_time=0.1)
    slave = Slave(tmp_path, "Sensor", "--resolution", str(desc.components["strain_gauge"].step))
    try:
        twinned, _ = twin(desc, "strain_gauge", project_fmus["DcpGateway"], slave.dcpx)
        spec = twinned.components["strain_gauge"]
        spec.parameters.update(settings)
        with pytest.raises(ComponentFailure) as failed:
            run_system(twinned)
    finally:
        log = slave.end()
    assert says in str(failed.value) and failed.value.time == 0.0, str(failed.value)
    assert "registered with the master" not in log  # refused before anything was sent

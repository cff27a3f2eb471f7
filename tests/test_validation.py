"""Bad input: every case gets a message naming the file, the element and the fix, exit status 2,
and no FMU is instantiated."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from flexfmu import load_system
from flexfmu.cli import main
from flexfmu.importer.errors import InputError
from flexfmu.master import component as component_module
from flexfmu.ssp import ssd_writer as ssd


@pytest.fixture
def instantiated(monkeypatch):
    names: list[str] = []

    def refuse(self, *args):
        names.append(self.name)
        raise AssertionError("an FMU was instantiated for bad input")

    monkeypatch.setattr(component_module.Component, "instantiate", refuse)
    return names


def base(
    tmp_path: Path,
    fmus: dict,
    test_fmus: dict,
    connections=("src.signal_1->sensor.true_value",),
    annotations: str = "",
    stop: float = 1.0,
    start: float = 0.0,
    sensor_step: str = "0.002",
    **sensor,
) -> Path:
    return ssd.write(
        tmp_path / "system.ssd",
        [
            ssd.component("src", fmus["Scenario"], "0.002"),
            ssd.component("sensor", fmus["Sensor"], sensor_step, **sensor),
            ssd.component("faulty", test_fmus["Faulty"], "0.002", fail_at=2.0),
        ],
        list(connections) + ["src.signal_2->faulty.u"],
        stop=stop,
        start=start,
        system_annotations=annotations,
    )


CASES = {
    "malformed XML": (
        lambda p, f, t: p.write_text(p.read_text().replace("</ssd:Elements>", "</ssd:Elemnts>")),
        "malformed XML",
    ),
    "unknown FMU file": (
        lambda p, f, t: p.write_text(p.read_text().replace("Sensor.fmu", "Sensr.fmu")),
        "Sensr.fmu does not exist",
    ),
    "unknown variable": (
        dict(connections=("src.signal_1->sensor.true_valu",)),
        "component 'sensor' has no variable 'true_valu'",
    ),
    "connection from an input": (
        dict(connections=("sensor.true_value->faulty.mode",)),
        "sensor.true_value is an input; a connection runs from an output into an input",
    ),
    "connection into an output": (
        dict(connections=("src.signal_1->sensor.measured_value",)),
        "sensor.measured_value is an output",
    ),
    "type mismatch": (
        dict(connections=("src.signal_1->sensor.true_value", "src.signal_3->faulty.mode")),
        "type mismatch: Real output into Integer input",
    ),
    "input fed twice": (
        dict(connections=("src.signal_1->sensor.true_value", "src.signal_3->sensor.true_value")),
        "input sensor.true_value is fed by two connections",
    ),
    "step off the tick": (
        dict(annotations='<fx:Master baseStep="0.002"/>', sensor_step="0.003"),
        "step 3/1000 s is not a multiple of the base step 1/500 s",
    ),
    "stop before start": (dict(start=2.0, stop=1.0), "stop time 1.0 is not after start time 2.0"),
    "binding to an output": (dict(measured_value=1.0), "sensor.measured_value is an output, not a parameter"),
    "binding of the wrong type": (dict(seed="many"), "value 'many' for Integer sensor.seed"),
    "algebraic loop": (
        dict(connections=("sensor.measured_value->sensor.true_value",)),
        "algebraic loop: sensor.measured_value -> sensor.true_value -> sensor.measured_value",
    ),
    "event on a connected input": (
        dict(annotations='<fx:Events><fx:Set time="0.5" variable="sensor.true_value" value="1"/></fx:Events>'),
        "events write unconnected inputs and tunable parameters only",
    ),
    "connector of the wrong kind": (
        lambda p, f, t: _swap(
            p, '<ssd:Connector name="true_value" kind="input">', '<ssd:Connector name="true_value" kind="output">'
        ),
        "Component 'sensor' (line 10), Connector 'true_value' (line 10): declared as output but the FMU's variable is input",
    ),
    "connector of the wrong type": (
        lambda p, f, t: _swap(
            p, 'name="true_value" kind="input"><ssc:Real/>', 'name="true_value" kind="input"><ssc:Boolean/>'
        ),
        "declared as Boolean but the FMU's variable is Real. Fix: declare <ssc:Real/>",
    ),
    "connector of the wrong unit": (
        lambda p, f, t: _swap(
            p,
            '<ssd:Connector name="fail_at" kind="parameter"><ssc:Real unit="s"/>',
            '<ssd:Connector name="fail_at" kind="parameter"><ssc:Real unit="rad"/>',
        ),
        "declared with unit 'rad' but the FMU's variable has unit 's'. Fix: declare <ssc:Real unit=\"s\"/>",
    ),
    "undeclared connector": (
        lambda p, f, t: _swap(p, '<ssd:Connector name="signal_1" kind="output"><ssc:Real/></ssd:Connector>', ""),
        "src.signal_1 is not a declared connector of Component 'src' (line 9). Fix: add "
        '<ssd:Connector name="signal_1" kind="output"><ssc:Real/></ssd:Connector> to its '
        "ssd:Connectors, or run 'flexfmu validate",
    ),
    # issue 18: silently wrong before (a typo ignored, a value wrapped, a NaN that disabled events)
    "stop time not finite": (
        lambda p, f, t: _swap(p, 'stopTime="1.0"', 'stopTime="INF"'),
        "start 0.0 and stop inf: a run needs finite times",
    ),
    "too many base steps": (
        dict(stop=1e12),
        "is 5e+14 base steps of 0.002 s, more than the 1e+09 a run may take. Fix: give a shorter stop time, or --force",
    ),
    "attribute typo in an annotation": (
        dict(annotations='<fx:Master basestep="0.002"/>'),
        "attribute 'basestep': The attribute 'basestep' is not allowed. Fix: write "
        "baseStep= (attribute names are case-sensitive)",
    ),
    "unknown annotation element": (
        dict(annotations='<fx:Mastr baseStep="0.002"/>'),
        "<fx:Mastr> is not a flexfmu annotation element",
    ),
    "event at NaN": (
        dict(annotations='<fx:Events><fx:Set time="NaN" variable="faulty.gain" value="2"/></fx:Events>'),
        "time='NaN' is not a finite number of seconds",
    ),
    "infinite offset": (
        lambda p, f, t: _swap(
            p,
            'endConnector="true_value"/>',
            'endConnector="true_value"><ssc:LinearTransformation offset="INF"/></ssd:Connection>',
        ),
        "LinearTransformation factor=None offset='INF': not finite numbers",
    ),
    "integer beyond 32 bits": (dict(seed=4294967297), "'4294967297' does not fit an FMI Integer (32 bits"),
    "dotted component name": (
        lambda p, f, t: _swap(p, 'name="faulty"', 'name="faulty.1"'),
        "the name holds a '.': signals are named component.variable",
    ),
    "step below a nanosecond": (dict(sensor_step="1e-12"), "step '1e-12' is shorter than 1e-09 s"),
}


def _swap(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text, old
    path.write_text(text.replace(old, new, 1))


@pytest.mark.parametrize("case", list(CASES))
def test_bad_input_is_named_with_its_fix_and_exits_2(tmp_path, project_fmus, test_fmus, instantiated, capsys, case):
    change, expected = CASES[case]
    if callable(change):
        path = base(tmp_path, project_fmus, test_fmus)
        change(path, project_fmus, test_fmus)
    else:
        path = base(tmp_path, project_fmus, test_fmus, **change)
    assert main(["run", str(path)]) == 2
    err = capsys.readouterr().err
    assert expected in err
    assert str(path) in err and "Fix:" in err
    assert instantiated == []


def test_every_problem_is_reported_at_once(tmp_path, project_fmus, test_fmus):
    path = base(
        tmp_path, project_fmus, test_fmus, connections=("src.nope->sensor.true_value", "src.signal_1->sensor.nope")
    )
    with pytest.raises(InputError) as info:
        load_system(path)
    assert len(info.value.problems) == 2
    assert all("(line " in p.element for p in info.value.problems)


def test_unconnected_input_is_a_warning_and_uses_its_start_value(tmp_path, project_fmus, test_fmus, capsys):
    path = base(tmp_path, project_fmus, test_fmus, connections=())
    assert main(["validate", str(path)]) == 0
    out = capsys.readouterr().out
    assert "input 'true_value' is not connected: its start value is used" in out
    assert "input 'mode' is not connected" in out


def test_set_on_the_command_line_is_checked(tmp_path, project_fmus, test_fmus, instantiated, capsys):
    path = base(tmp_path, project_fmus, test_fmus)
    assert main(["run", str(path), "--set", "sensor.delay"]) == 2
    assert "not of the form COMPONENT.VARIABLE=VALUE" in capsys.readouterr().err
    assert main(["run", str(path), "--set", "arm.tip_mass=2"]) == 2
    assert "'arm' is not a component of the system" in capsys.readouterr().err


def test_missing_system_file(tmp_path, capsys):
    assert main(["validate", str(tmp_path / "none.ssd")]) == 2
    assert "none.ssd: file: no such file" in capsys.readouterr().err


def test_a_broken_component_gives_one_error_not_a_cascade(tmp_path, project_fmus, test_fmus):
    """A component whose FMU is missing is reported once; its connections and bindings are not
    reported again as naming "no component of the system"."""
    path = base(tmp_path, project_fmus, test_fmus, delay=0.03)
    _swap(path, "Sensor.fmu", "Sensr.fmu")
    with pytest.raises(InputError) as info:
        load_system(path, parameters={"sensor.delay": 0.01})
    assert len(info.value.problems) == 1, info.value
    assert "Sensr.fmu does not exist" in info.value.problems[0].problem


def test_component_without_connectors_is_accepted_with_a_warning(tmp_path, project_fmus, test_fmus, capsys):
    """Files from tools that declare no connectors still load; the warning says how to add them."""
    path = base(tmp_path, project_fmus, test_fmus)
    path.write_text(re.sub(r"<ssd:Connectors>.*?</ssd:Connectors>", "", path.read_text()))
    assert main(["validate", str(path)]) == 0
    out = capsys.readouterr().out
    assert (
        "Component 'src' (line 9): declares no ssd:Connectors; other SSP tools need them for signal_1, "
        f"signal_2: run 'flexfmu validate {path} --add-connectors'" in out
    )


def test_add_connectors_declares_them_in_place_and_keeps_comments(tmp_path, project_fmus, test_fmus, capsys):
    path = base(tmp_path, project_fmus, test_fmus, delay=0.03)
    text = re.sub(r"<ssd:Connectors>.*?</ssd:Connectors>", "", path.read_text())
    text = text.replace("<ssd:Units>", "<!-- a comment that stays -> here --><ssd:Units>")
    path.write_text(text.replace('<ssd:System name="test">', '<!-- top comment -->\n  <ssd:System name="test">'))
    assert main(["validate", str(path), "--add-connectors"]) == 0
    out = capsys.readouterr().out
    assert f"{path}: declared 6 more connectors" in out and "declares no ssd:Connectors" not in out
    after = path.read_text()
    assert "<!-- top comment -->" in after and "<!-- a comment that stays -> here -->" in after
    assert after.startswith('<?xml version="1.0" encoding="UTF-8"?>\n<ssd:SystemStructureDescription version="1.0"')
    assert '<ssd:Connector name="delay" kind="parameter"><ssc:Real unit="s"/></ssd:Connector>' in after
    assert '<ssc:Unit name="s"><ssc:BaseUnit s="1"/></ssc:Unit>' in after
    assert main(["validate", str(path), "--add-connectors"]) == 0
    assert "every connector it uses was declared already" in capsys.readouterr().out


def test_a_default_plot_names_outputs_of_components(tmp_path, project_fmus):
    """fx:Plot names the axes of `flexfmu run --plot`; a name that is no component's output is an
    error that says how to write them, and every shipped system's axes are outputs."""
    from flexfmu import load_system
    from flexfmu.importer.errors import InputError
    from flexfmu.ssp import ssd_writer as ssd

    path = ssd.write(
        tmp_path / "s.ssd",
        [ssd.component("command", project_fmus["Scenario"], "0.01")],
        stop=1.0,
        system_annotations='<fx:Plot signals="command.signal_1+command.signal_2 command.table"/>',
    )
    with pytest.raises(InputError, match=r"'command.table' is not an output of a component.*'\+' between those"):
        load_system(path)
    shipped = load_system(Path(__file__).parent.parent / "systems" / "paper_b" / "experiment1.ssd")
    assert (
        "algebraic.mass_estimate+least_squares.mass_estimate+filtered_least_squares.mass_estimate+arm.actual_tip_mass"
        in shipped.plot
        and shipped.plot_degrees
    )

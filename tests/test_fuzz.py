"""Property-based fuzzing (hypothesis) of every reader of outside input: system files (.ssd), parameter
files (.ssv), .ssp archives, an FMU's modelDescription.xml (FMI 2.0 and 3.0), a saved state's bytes
(flexfmu/states.py), the FXG2 datagrams on both sides, and the command line's --set, --grid,
--metric and --step strings. The inputs are mostly structured
mutations, a valid document with one thing wrong (an attribute's value, an element dropped,
doubled or renamed, a byte changed, the end cut off), besides random bytes. Whatever comes in, a
reader returns or raises the project's own error, never anything else.

The profile is chosen by FLEXFMU_FUZZ (tests/conftest.py): "ci" (the default, a few dozen examples
a reader) or "nightly" (2,000 a reader; `python benchmarks/fuzz.py` runs it and prints the figures).
"""

from __future__ import annotations

import argparse
import copy
import zipfile
from pathlib import Path

import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from lxml import etree

from flexfmu.cli import common, info
from flexfmu.cli.sweep import parse_grid
from flexfmu.gateway import protocol
from flexfmu.gateway.device import Device, Limits, _answer
from flexfmu.importer.errors import InputError
from flexfmu.sweeps import parse_metric

PROJECT = Path(__file__).resolve().parent.parent
DEMO = PROJECT / "systems" / "demo" / "sensor_chain.ssd"
VISION_SSV = PROJECT / "systems" / "paper_a" / "vision_position.ssv"
TRICKY = [
    "", " ", "nan", "inf", "-inf", "-1", "0", "-0", "1e400", "1/0", "1/60", "0x10", "true", "1.5.2", "9" * 40,
    "&", "<", "]]>", "é", "a.b.c", "\\", "..", "/", "file:///nonexistent", "../../x.fmu", "${HOME}",
]  # fmt: skip
TEXTS = st.one_of(st.sampled_from(TRICKY), st.text(max_size=16))
OPERATIONS = ("set", "add", "drop", "double", "rename", "text", "cut", "byte")
MUTATIONS = st.lists(st.tuples(st.sampled_from(OPERATIONS), st.integers(0, 10**6), st.integers(0, 10**6), TEXTS),
                     min_size=1, max_size=3)  # fmt: skip


def mutated(document: bytes, mutations: list[tuple[str, int, int, str]]) -> bytes:
    """`document` (XML) with each mutation applied: one thing wrong at a time, mostly well-formed."""
    for operation, i, j, text in mutations:
        if operation in ("cut", "byte"):
            k = i % max(len(document), 1)
            document = document[:k] if operation == "cut" else document[:k] + bytes([j % 256]) + document[k + 1 :]
            continue
        try:
            root = etree.fromstring(document)
        except etree.XMLSyntaxError:
            continue  # an earlier byte made it malformed: it stays so
        elements = [e for e in root.iter() if isinstance(e.tag, str)]
        el = elements[i % len(elements)]
        try:
            if operation == "set":
                names = list(el.attrib) or ["name"]
                el.set(names[j % len(names)], text)
            elif operation == "add":
                el.set(["stepSize", "stepsize", "source", "kind", "value", "time", "unit"][j % 7], text)
            elif operation == "text":
                el.text = text
            elif el is not root and operation == "drop":
                el.getparent().remove(el)
            elif el is not root and operation == "double":
                el.addnext(copy.deepcopy(el))
            elif operation == "rename":
                namespace = etree.QName(el).namespace
                el.tag = f"{{{namespace}}}X{j % 3}" if namespace else f"X{j % 3}"
        except ValueError:
            assume(False)  # lxml refuses the text itself (a control character): not a document anyone can write
        document = etree.tostring(root, xml_declaration=True, encoding="UTF-8")
    return document


def _absolute_sources(ssd: bytes, base: Path) -> bytes:
    """The system with its FMU and parameter-file sources made absolute, to load from anywhere."""
    root = etree.fromstring(ssd)
    for el in root.iter():
        if isinstance(el.tag, str) and el.get("source") and not el.get("source").startswith("file:"):
            el.set("source", str((base / el.get("source")).resolve()))
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8")


def _loads_or_input_error(path: Path) -> None:
    from flexfmu.ssp import load_system

    try:
        load_system(path)
    except InputError:
        pass


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> Path:
    """A folder with the demo system, its FMUs built, sources made absolute."""
    from flexfmu.packaging import builder

    builder.build_fmus(["Scenario", "Sensor"])
    folder = tmp_path_factory.mktemp("fuzz")
    (folder / "demo.ssd").write_bytes(_absolute_sources(DEMO.read_bytes(), DEMO.parent))
    return folder


@pytest.mark.integration
@given(mutations=MUTATIONS)
def test_a_mutated_system_file_loads_or_is_an_input_error(built, mutations):
    path = built / "mutated.ssd"
    path.write_bytes(mutated((built / "demo.ssd").read_bytes(), mutations))
    _loads_or_input_error(path)


@pytest.mark.integration
@given(mutations=MUTATIONS)
def test_a_mutated_parameter_file_loads_or_is_an_input_error(built, mutations):
    root = etree.fromstring((built / "demo.ssd").read_bytes())
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription"}
    vision = root.find(".//ssd:Component[@name='vision']", ns)
    bindings = vision.find("ssd:ParameterBindings", ns)
    for b in list(bindings):
        bindings.remove(b)
    etree.SubElement(bindings, f"{{{ns['ssd']}}}ParameterBinding", source="params.ssv")
    (built / "with_ssv.ssd").write_bytes(etree.tostring(root, xml_declaration=True, encoding="UTF-8"))
    (built / "params.ssv").write_bytes(mutated(VISION_SSV.read_bytes(), mutations))
    _loads_or_input_error(built / "with_ssv.ssd")


@pytest.mark.integration
@given(mutations=MUTATIONS, entry=st.sampled_from(["SystemStructure.ssd", "resources/Sensor.fmu", "(none)"]))
def test_a_mutated_ssp_archive_loads_or_is_an_input_error(built, tmp_path_factory, mutations, entry):
    archive = built / "demo.ssp"
    if not archive.exists():
        from flexfmu.ssp.export import export_ssp

        export_ssp(DEMO, archive)
    out = built / "mutated.ssp"
    with zipfile.ZipFile(archive) as src, zipfile.ZipFile(out, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == entry:
                data = mutated(data, mutations) if entry.endswith(".ssd") else data[: mutations[0][1] % len(data)]
            dst.writestr(item, data)
    _loads_or_input_error(out)


_MODEL_DESCRIPTION: bytes | None = None


def _model_description() -> bytes:
    """A modelDescription.xml as flexfmu builds them (the Sensor's, written by the build pipeline)."""
    global _MODEL_DESCRIPTION
    if _MODEL_DESCRIPTION is None:
        from flexfmu.models.sensor import Sensor
        from flexfmu.packaging import model_description

        def scalar(k: int, v) -> str:
            variability = (
                "fixed" if v.causality == "parameter" else "continuous" if v.type_name == "Real" else "discrete"
            )
            start = (
                ""
                if v.causality == "output"
                else f' start="{str(v.start).lower() if isinstance(v.start, bool) else v.start}"'
            )
            return (
                f'<ScalarVariable name="{v.name}" valueReference="{k}" causality="{v.causality}" '
                f'variability="{variability}"><{v.type_name}{start}/></ScalarVariable>'
            )

        skeleton = (
            '<fmiModelDescription fmiVersion="2.0" modelName="Sensor" guid="{0}"><CoSimulation '
            'modelIdentifier="Sensor"/><ModelVariables>'
            + "".join(scalar(k, v) for k, v in enumerate(Sensor.variables))
            + "</ModelVariables></fmiModelDescription>"
        ).encode()
        _MODEL_DESCRIPTION = model_description.complete(skeleton, Sensor.variables, "A sensor")
    return _MODEL_DESCRIPTION


def _model_description3() -> bytes:
    """An FMI 3.0 modelDescription.xml as `flexfmu build --fmi 3` writes it: a sampled model's, with
    its clock (the TipController's, whose interval is its sample_time parameter)."""
    from flexfmu.models.tip_controller import TipController
    from flexfmu.packaging import model_description3

    token = model_description3.instantiation_token("0" * 12)
    return model_description3.model_description(TipController, "TipController", "A controller", token, event_mode=True)


DESCRIPTIONS = {  # version: (the description, its model, a name `info` prints, a binary's path)
    "fmi2": (_model_description, "Sensor", "measured_value", None),
    "fmi3": (_model_description3, "TipController", "sample_clock", "binaries/x86_64-linux/TipController.so"),
}


def _fmu_of(folder: Path, version: str, description: bytes) -> Path:
    _, model, _, binary = DESCRIPTIONS[version]
    fmu = folder / f"{model}.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("modelDescription.xml", description)
        if binary:
            z.writestr(binary, b"\x7fELF")
    return fmu


@pytest.mark.parametrize("version", sorted(DESCRIPTIONS))
@given(mutations=MUTATIONS)
def test_a_mutated_model_description_is_read_or_an_input_error(tmp_path_factory, mutations, capsys, version):
    fmu = _fmu_of(tmp_path_factory.mktemp("md"), version, mutated(DESCRIPTIONS[version][0](), mutations))
    try:
        info.command(argparse.Namespace(fmu=str(fmu)))
    except InputError:
        pass


@pytest.mark.parametrize("version", sorted(DESCRIPTIONS))
def test_the_model_description_fuzzed_is_one_info_reads(tmp_path, capsys, version):
    fmu = _fmu_of(tmp_path, version, DESCRIPTIONS[version][0]())
    assert info.command(argparse.Namespace(fmu=str(fmu))) == 0 and DESCRIPTIONS[version][2] in capsys.readouterr().out


def _state() -> bytes:
    """A state as an FMU saves one: a sampled model's (numbers, arrays, a random generator, this
    package's objects) and the slave's (its sample clock)."""
    import numpy as np

    from flexfmu import states
    from flexfmu.models import Sensor
    from flexfmu.sampling import SampleClock

    sensor = Sensor()
    sensor.noise_std, sensor.delay = 0.01, 0.004
    sensor.initialize(0.0)
    sensor.step(0.0, 0.002)
    slave = {"time": 0.002, "clock": SampleClock(0.0, 0.002), "held": None, "table": np.arange(6.0).reshape(2, 3)}
    return states.dumps({"model": sensor.get_state(), "slave": slave})


JSON_VALUES = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(), st.floats(allow_nan=False), TEXTS),
    lambda inner: st.one_of(st.lists(inner, max_size=3), st.dictionaries(TEXTS, inner, max_size=3)),
    max_leaves=8,
)


def _replace_node(tree, i: int, value):
    """`tree` (decoded JSON) with its i-th node, in walking order, replaced by `value`."""
    nodes = []

    def walk(node, parent, key):
        nodes.append((parent, key))
        children = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
        for k, child in list(children):
            walk(child, node, k)

    walk(tree, None, None)
    parent, key = nodes[i % len(nodes)]
    if parent is None:
        return value
    parent[key] = value
    return tree


@given(mutations=st.lists(st.tuples(st.sampled_from(["node", "cut", "byte"]), st.integers(0, 10**6), JSON_VALUES),
                          min_size=1, max_size=3))  # fmt: skip
def test_a_mutated_state_is_read_or_refused(mutations):
    """Whatever the bytes, a state is read, or refused (RefusedState), never anything else."""
    import json

    from flexfmu import states

    data = _state()
    for operation, i, value in mutations:
        body = data[len(states.MAGIC) :]
        if operation == "node":
            try:
                data = states.MAGIC + json.dumps(_replace_node(json.loads(body), i, value)).encode()
            except ValueError:
                pass  # an earlier byte broke the JSON: it stays broken
        elif operation == "cut":
            data = data[: i % max(len(data), 1)]
        else:
            k = i % max(len(data), 1)
            data = data[:k] + bytes([(i // 7) % 256]) + data[k + 1 :]
    try:
        states.loads(data)
    except states.RefusedState:
        pass


def test_the_state_fuzzed_reads_back():
    from flexfmu import states

    assert states.dumps(states.loads(_state())) == _state()


KEY = b"k" * 32
FLOATS = st.floats(allow_nan=True, allow_infinity=True, width=64)
DATAGRAMS = st.builds(
    protocol.Datagram,
    kind=st.integers(0, 255),
    seq=st.integers(0, 2**32 - 1),
    time=FLOATS,
    value=FLOATS,
    values=st.lists(FLOATS, max_size=6).map(tuple),
    text=st.text(max_size=40),
    session=st.integers(0, 2**64 - 1),
)


@given(data=st.binary(max_size=200), keyed=st.booleans())
def test_random_bytes_are_a_datagram_or_refused(data, keyed):
    try:
        protocol.decode(data, KEY if keyed else None)
    except protocol.Refused:
        pass
    assert protocol.session_and_seq(data) is None or len(data) >= 4


@given(d=DATAGRAMS, keyed=st.booleans(), checked=st.booleans(), cut=st.integers(0, 400), at=st.integers(0, 400),
       byte=st.integers(0, 255))  # fmt: skip
def test_a_mutated_datagram_is_a_datagram_or_refused(d, keyed, checked, cut, at, byte):
    data = d.encode(KEY if keyed else None)
    mutants = [data, data[:cut], data[:at] + bytes([byte]) + data[at + 1 :], data + bytes([byte])]
    for m in mutants:
        try:
            got = protocol.decode(m, KEY if checked else None)
        except protocol.Refused:
            continue
        assert got.kind == m[4]


class _Socket:
    def __init__(self) -> None:
        self.sent: list[bytes] = []

    def sendto(self, data: bytes, peer: object) -> None:
        self.sent.append(data)


@given(requests=st.lists(DATAGRAMS, min_size=1, max_size=5), session=st.integers(0, 2**64 - 1))
def test_the_device_answers_any_datagrams_with_a_reply_an_error_or_silence(requests, session):
    """The device side: any sequence of datagrams (a valid INIT first, or not) gets a REPLY or an
    ERROR, or is refused with an ERROR sent; the serving loop never sees an exception."""
    devices: dict[object, Device] = {}
    sock = _Socket()
    first = [protocol.Datagram(protocol.INIT, 1, session=session)] if requests[0].kind != protocol.INIT else []
    for d in [*first, *requests]:
        reply = _answer(sock, d.encode(None), ("peer", 1), None, devices, "sensor", Limits(), None)
        assert reply is None or reply.kind in (protocol.REPLY, protocol.ERROR)
        if reply is not None:
            assert protocol.decode(reply.encode(None)).kind == reply.kind


@given(text=TEXTS)
def test_command_line_strings_are_parsed_or_an_input_error(text):
    for parse in (lambda t: common.parse_sets([t]), lambda t: parse_grid([t]), parse_metric):
        try:
            parse(text)
        except InputError:
            pass
    try:
        assert common.step(text) > 0
    except argparse.ArgumentTypeError:
        pass


@given(key=st.text(min_size=1, max_size=10), value=TEXTS, kind=st.sampled_from(["final", "max", "rms", "median"]))
def test_structured_command_line_strings_are_parsed_or_an_input_error(key, value, kind):
    for items in ([f"{key}={value}"], [f"{key}.x={value}"]):
        try:
            assert all("." in k for k in common.parse_sets(items))
        except InputError:
            pass
        try:
            assert all(len(v) >= 1 for v in parse_grid(items).values())
        except InputError:
            pass
    try:
        name, metric = parse_metric(f"{kind}:{key}")
        assert name == f"{kind}:{key}" and metric.kind == kind
    except InputError:
        pass


def test_the_fuzzed_documents_start_valid():
    """The mutations' starting points are what the readers take whole (a mutant fails by its mutation)."""
    from fmpy.ssp.ssd import read_ssv

    from flexfmu.ssp.reading import read_document

    assert read_document(DEMO).name == "sensor_chain" and not read_document(DEMO).problems.problems
    assert [p.name for p in read_ssv(str(VISION_SSV)).parameters]
    assert protocol.decode(protocol.Datagram(protocol.STEP, 7, 0.0, 0.002, (1.0,)).encode(KEY), KEY).values == (1.0,)

"""Fig. 2 as an SSP 1.0 package of FMUs: the schema, the blocks, the wiring, the parameter
values, fmpy's SSP master and ours, and what the communication step's hold explains."""

import xml.etree.ElementTree as ET
import zipfile

import fmpy
import fmpy.ssp.ssd as ssd
import numpy as np
import pytest
from fmpy.validation import validate_fmu

from fismc.cli import main
from fismc.fmu import (
    BlockComponent,
    FmuError,
    SspError,
    cosimulate,
    export_ssp,
    fmpy_master,
    read_ssp,
    unprefixed,
)
from fismc.fmu.ssp import SSP_NS, _value
from fismc.native.build import compiler
from fismc.systems import case, simulate

pytestmark = pytest.mark.skipif(compiler() is None, reason="needs a C compiler")

T = 2.0
BLOCKS = ["disturbance", "current", "reference", "observer", "controller", "plant",
          "end_effector"]  # fmt: skip


@pytest.fixture(scope="module")
def ssp(tmp_path_factory):
    return export_ssp(case(5, T=T), tmp_path_factory.mktemp("ssp") / "case5.ssp")


def _rezip(source, target, edit, member="SystemStructure.ssd"):
    """A copy of the package with ``member`` edited (text -> text)."""
    with zipfile.ZipFile(source) as old, zipfile.ZipFile(target, "w") as new:
        for item in old.infolist():
            data = old.read(item.filename)
            if item.filename == member:
                data = edit(data.decode()).encode()
            new.writestr(item, data, compress_type=zipfile.ZIP_DEFLATED)
    return target


def test_the_package_validates_against_the_ssp_schema(ssp):
    structure = ssd.read_ssd(str(ssp), validate=True)  # fmpy's copy of the SSP 1.0 schema
    assert [e.name for e in structure.system.elements] == BLOCKS
    values = ssd.read_ssv(str(ssp), resource="resources/case5.ssv", validate=True)
    assert values.parameters
    with zipfile.ZipFile(ssp) as z:
        assert sorted(z.namelist()) == sorted(
            ["SystemStructure.ssd", "resources/case5.ssv"] + [f"resources/{b}.fmu" for b in BLOCKS]
        )


def test_every_block_is_its_own_fmi_2_co_simulation_fmu(ssp, tmp_path):
    loop = case(5, T=T).system
    with zipfile.ZipFile(ssp) as z:
        z.extractall(tmp_path)
    for block in loop.syslist:
        fmu = tmp_path / "resources" / f"{block.name}.fmu"
        assert validate_fmu(str(fmu)) == []
        md = fmpy.read_model_description(str(fmu))
        assert (md.fmiVersion, md.modelExchange) == ("2.0", None) and md.coSimulation
        names = {v.causality: [] for v in md.modelVariables}
        for v in md.modelVariables:
            names[v.causality].append(v.name)
        assert names.get("input", []) == list(block.input_labels)
        assert names["output"] == list(block.output_labels)


def test_the_connections_are_those_of_the_loop(ssp):
    """From python-control's own wiring of case 5 (its connection map), not from names."""
    loop = case(5, T=T).system
    inputs = [(s.name, label) for s in loop.syslist for label in s.input_labels]
    outputs = [(s.name, label) for s in loop.syslist for label in s.output_labels]
    expected = set()
    for i, j in zip(*np.nonzero(loop.connect_map), strict=True):
        assert loop.connect_map[i, j] == 1
        expected.add((outputs[j][0], outputs[j][1], inputs[i][0], inputs[i][1]))
    structure = ssd.read_ssd(str(ssp))
    got = {(c.startElement, c.startConnector, c.endElement, c.endConnector)
           for c in structure.system.connections}  # fmt: skip
    assert got == expected
    assert len(got) == len(inputs)  # every input wired once


def test_the_parameter_values_are_the_cases(ssp):
    loop = case(5, T=T).system
    values = {p.name: float(p.value) for p in ssd.read_ssv(
        str(ssp), resource="resources/case5.ssv").parameters}  # fmt: skip
    expected = {}
    for block in loop.syslist:
        with zipfile.ZipFile(ssp) as z:
            z.extract(f"resources/{block.name}.fmu", ssp.parent / "x")
        md = fmpy.read_model_description(str(ssp.parent / "x" / "resources" / f"{block.name}.fmu"))
        for v in md.modelVariables:
            if v.causality == "parameter" and v.variability == "tunable":
                name, _, index = v.name.partition("[")
                value = np.asarray(block.params[name], dtype=float)
                expected[f"{block.name}.{v.name}"] = float(
                    value[int(index[:-1])] if index else value)  # fmt: skip
    assert values == expected
    assert values["plant.delta"] == 0.1 and values["controller.C1[2]"] == 4.0
    assert values["observer.L"] == 0.1 and values["current.current_velocity[0]"] == 0.1


def _fused(dt):
    return simulate(case(5, T=T), dt=dt, t_out=0.005)


def _error(response, reference, start=0.0, shift=0.0):
    """The largest distance of theta and p from the reference's, after ``start``; the
    response's times moved by ``shift`` (fmpy's master records after the step)."""
    labels = [f"theta[{i}]" for i in range(6)] + [f"p[{i}]" for i in range(3)]
    keep = reference.time >= start
    worst, outputs, rows = 0.0, np.asarray(response.outputs), np.asarray(reference.outputs)
    for label in labels:
        got = np.interp(reference.time, response.time + shift,
                        outputs[response.output_labels.index(label)])  # fmt: skip
        row = rows[reference.output_labels.index(label)]
        worst = max(worst, float(np.abs(got - row)[keep].max()))
    return worst


def test_both_masters_go_to_the_fused_loop_at_first_order_in_the_step(ssp):
    """Each signal is held over a communication step h (and fmpy's master reads outputs
    after the step, from connectors that start at 0): the co-simulation is a first-order
    method in h, so its distance to the fused loop halves with h. A wrong connection, a
    lost parameter or a wrong initial state is an error that does not shrink with h."""
    reference, coarser = _fused(5e-4), _fused(1e-3)
    reference_error = _error(coarser, reference)  # RK4: the finer run's error is far below
    h = 0.01
    ours = [_error(unprefixed(cosimulate(read_ssp(ssp), T, step)), reference)
            for step in (h, h / 2)]  # fmt: skip
    theirs = [_error(unprefixed(fmpy_master(ssp, T, step)), reference, 0.1, step)
              for step in (h, h / 2)]  # fmt: skip
    between = [_error(unprefixed(fmpy_master(ssp, T, step)),
                      unprefixed(cosimulate(read_ssp(ssp), T, step)), 0.1, step)
               for step in (h, h / 2)]  # fmt: skip
    for name, (e1, e2) in (("ours", ours), ("fmpy's", theirs), ("between", between)):
        assert e2 > 100 * reference_error, (name, e2, reference_error)
        # e(h) = C h + O(h^2): the ratio is 2 up to a term of the order of the step
        assert 1.7 < e1 / e2 < 2.3, (name, e1, e2)


def test_our_master_runs_the_ssp_as_it_runs_the_python_blocks(ssp):
    """The same master, the same hold: the FMUs and the python-control blocks differ only by
    the round-off of their compiled code; a parameter change moves both alike."""
    c = case(5, T=0.5)
    offsets = np.cumsum([0] + [s.nstates for s in c.system.syslist])

    def blocks(delta):
        out = []
        for i, block in enumerate(c.system.syslist):
            params = {"delta": delta} if block.name == "plant" else None
            out.append(BlockComponent(block, c.x0[offsets[i] : offsets[i + 1]], step=0.01,
                                      params=params))  # fmt: skip
        return out

    h = 0.01
    python = cosimulate(blocks(0.3), 0.5, h)
    fmus = unprefixed(cosimulate(read_ssp(ssp, parameters={"plant.delta": 0.3}), 0.5, h))
    default = unprefixed(cosimulate(read_ssp(ssp), 0.5, h))
    row = python.output_labels.index("p[2]")
    same = np.abs(fmus.outputs[fmus.output_labels.index("p[2]")] - python.outputs[row]).max()
    moved = np.abs(default.outputs[default.output_labels.index("p[2]")] - python.outputs[row])
    assert same < 1e-6 * moved.max(), (same, moved.max())


def test_read_ssp_takes_parameters_from_the_bindings_then_the_call(ssp):
    components = read_ssp(ssp, parameters={"plant.delta": 0.3})
    by_name = {c.name: c for c in components}
    assert by_name["plant"].start_values["delta"] == 0.3
    assert by_name["controller"].start_values["Kp[4]"] == 10.0
    assert by_name["controller"].input_labels[0] == "reference.theta_d[0]"
    assert by_name["plant"].output_labels[0] == "plant.theta[0]"
    for c in components:
        c.close()
    with pytest.raises(FmuError, match="no component has the parameter 'pump.delta'"):
        read_ssp(ssp, parameters={"pump.delta": 0.3})


def test_the_systems_bindings_take_precedence_over_a_components_own(ssp, tmp_path):
    """SSP 1.0 §5: a binding at a higher level of the hierarchy wins."""
    own = ('<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>'
           '<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/'
           'SystemStructureParameterValues" version="1.0" name="own"><ssv:Parameters>'
           '<ssv:Parameter name="amplitude"><ssv:Real value="0.5" /></ssv:Parameter>'
           "</ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding>"
           "</ssd:ParameterBindings>")  # fmt: skip
    component = '<ssd:Connector name="amplitude" kind="parameter"><ssc:Real /></ssd:Connector>'
    both = _rezip(ssp, tmp_path / "both.ssp",
                  lambda x: x.replace(component + "</ssd:Connectors>",
                                      component + "</ssd:Connectors>" + own))  # fmt: skip
    system = ('<ssv:Parameter name="disturbance.amplitude"><ssv:Real value="1.0" />'
              "</ssv:Parameter>")  # fmt: skip
    alone = _rezip(both, tmp_path / "alone.ssp", lambda x: x.replace(system, ""), _SSV)
    for package, amplitude in ((both, 1.0), (alone, 0.5)):
        components = {c.name: c for c in read_ssp(package)}
        try:
            assert components["disturbance"].start_values["amplitude"] == amplitude
        finally:
            for c in components.values():
                c.close()


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda x: x.replace('endElement="plant" endConnector="tau[0]" />',
                             'endElement="plant" endConnector="tau[0]"><ssc:LinearTransformation'
                             ' factor="2" /></ssd:Connection>'), "has a transformation"),
        (lambda x: x.replace('startElement="controller" startConnector="tau[0]" ', ""),
         "from or to the system's own connectors"),
    ],
)  # fmt: skip
def test_read_ssp_refuses_what_it_does_not_read(edit, message, ssp, tmp_path):
    text = zipfile.ZipFile(ssp).read("SystemStructure.ssd").decode()
    assert edit(text) != text  # the edit found its place
    with pytest.raises(FmuError, match=message):
        read_ssp(_rezip(ssp, tmp_path / "edited.ssp", edit))


_WIRE = (
    '<ssd:Connection startElement="controller" startConnector="tau[0]" endElement="plant" '
    'endConnector="tau[0]" />'
)
_SSV = "resources/case5.ssv"


@pytest.mark.parametrize(
    ("member", "edit", "message"),
    [
        ("SystemStructure.ssd", lambda x: x.replace(_WIRE, _WIRE.replace('endConnector="tau[0]"',
                                                                         'endConnector="tau[9]"')),
         r"the connection controller.tau\[0\] -> plant.tau\[9\] ends at 'tau\[9\]', which is "
         r"not an input of plant \(its inputs: .*tau\[0\]"),
        ("SystemStructure.ssd", lambda x: x.replace(_WIRE, _WIRE.replace('startConnector="tau[0]"',
                                                                         'startConnector="tau[7]"')),
         r"controller.tau\[7\] -> plant.tau\[0\] starts at 'tau\[7\]', which is not an output "
         "of controller"),
        ("SystemStructure.ssd", lambda x: x.replace(_WIRE, _WIRE.replace('startConnector="tau[0]" ',
                                                                         "")),
         r"the connection controller.None -> plant.tau\[0\] names no connector at its start"),
        ("SystemStructure.ssd", lambda x: x.replace(_WIRE, _WIRE.replace('"controller"', '"pump"')),
         r"pump.tau\[0\] -> plant.tau\[0\] names the element 'pump', which is not a component"),
        ("SystemStructure.ssd", lambda x: x.replace(_WIRE, _WIRE + _WIRE.replace(
            'startElement="controller"', 'startElement="reference"').replace(
            'startConnector="tau[0]"', 'startConnector="theta_d[0]"')),
         r"input plant.tau\[0\] is wired twice: controller.tau\[0\] -> plant.tau\[0\] and "
         r"reference.theta_d\[0\] -> plant.tau\[0\]"),
        ("SystemStructure.ssd", lambda x: x.replace('<ssd:Component name="current"',
                                                    '<ssd:Component name="disturbance"'),
         "two components are named 'disturbance'"),
        ("SystemStructure.ssd", lambda x: x.replace(' source="resources/current.fmu"', ""),
         "a component has no source \\(name 'current', source None\\)"),
        ("SystemStructure.ssd", lambda x: x[:-40], "cannot read SystemStructure.ssd"),
        (_SSV, lambda x: x.replace('<ssv:Real value="1.0" />', '<ssv:Real value="abc" />', 1),
         "resources/case5.ssv: parameter disturbance.amplitude has the value 'abc', which is "
         "not a Real"),
        (_SSV, lambda x: x.replace('<ssv:Real value="1.0" />', '<ssv:Real value="nan" />', 1),
         "parameter disturbance.amplitude is nan, not finite"),
        (_SSV, lambda x: x.replace('<ssv:Real value="1.0" />', '<ssv:String value="1" />', 1),
         "parameter disturbance.amplitude is String: only Real, Integer, Boolean parameters"),
        ("SystemStructure.ssd", lambda x: x.replace(
            '<ssd:ParameterBinding source="resources/case5.ssv" />',
            '<ssd:ParameterBinding source="resources/case5.ssv"><ssd:ParameterMapping '
            'source="resources/m.ssm" /></ssd:ParameterBinding>'),
         r"has a ParameterMapping \(\.ssm\), which is not read"),
        (_SSV, lambda x: x.replace("</ssv:ParameterSet>", "<!--" + " " * 33 * 2**20 + "-->"
                                   "</ssv:ParameterSet>"),
         r"resources/case5.ssv is larger than 32 MiB \(fismc.fmu.ssp.MAX_SSP_XML_BYTES\)"),
    ],
)  # fmt: skip
def test_read_ssp_refuses_a_malformed_package_naming_file_element_and_value(
    member, edit, message, ssp, tmp_path
):
    text = zipfile.ZipFile(ssp).read(member).decode()
    assert edit(text) != text  # the edit found its place
    with pytest.raises(SspError, match=message):
        read_ssp(_rezip(ssp, tmp_path / "edited.ssp", edit, member))


def test_an_input_connected_to_nothing_keeps_its_start_value_and_parameters_of_every_type(
    ssp, tmp_path
):
    """As the SSP standard has it (libcosim's demo.ssp leaves inputs unconnected); the
    .ssv's Integer and Boolean parameters are start values of their types."""
    edited = _rezip(ssp, tmp_path / "unwired.ssp", lambda x: x.replace(_WIRE, ""))
    components = {c.name: c for c in read_ssp(edited)}
    try:
        plant = components["plant"]
        assert "controller.tau[0]" not in plant.input_labels
        assert plant.input_labels[0] == "controller.tau[1]"
        assert len(plant.input_labels) == 5 + 6 + 3 + 3  # tau but one, d_tau, u_f, a_f
    finally:
        for c in components.values():
            c.close()
    typed = tmp_path / "typed.ssv"
    typed.write_text(
        '<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"'
        ' version="1.0" name="p"><ssv:Parameters>'
        '<ssv:Parameter name="a.n"><ssv:Integer value="3"/></ssv:Parameter>'
        '<ssv:Parameter name="a.on"><ssv:Boolean value="true"/></ssv:Parameter>'
        '<ssv:Parameter name="a.bad"><ssv:Boolean value="yes"/></ssv:Parameter>'
        '<ssv:Parameter name="a.s"><ssv:String value="x"/></ssv:Parameter>'
        "</ssv:Parameters></ssv:ParameterSet>"
    )
    parameters = ET.fromstring(typed.read_text()).findall(".//ssv:Parameter", SSP_NS)
    assert _value("n", parameters[0]) == 3 and type(_value("n", parameters[0])) is int
    assert _value("on", parameters[1]) is True
    with pytest.raises(SspError, match="bad has the value 'yes', which is not a Boolean"):
        _value("bad", parameters[2])
    with pytest.raises(SspError, match="s is String: only Real, Integer, Boolean parameters"):
        _value("s", parameters[3])


def test_not_an_ssp_is_refused(tmp_path):
    (tmp_path / "x.ssp").write_text("no")
    with pytest.raises(FmuError, match="not an SSP"):
        read_ssp(tmp_path / "x.ssp")
    with pytest.raises(ValueError, match=r"must end in \.ssp"):
        export_ssp(case(5, T=1.0), tmp_path / "x.zip")


def test_the_command_line_exports_a_loop_of_ones_own(tmp_path, monkeypatch, capsys):
    (tmp_path / "my_loops.py").write_text(
        "from fismc.systems import case\n\ndef short():\n    return case(5, T=1.0)\n"
        "\ndef nothing():\n    return 42\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    out = tmp_path / "mine.ssp"
    assert main(["ssp", "export", "--loop", "my_loops:short", "--out", str(out)]) == 0
    assert ssd.read_ssd(str(out), validate=True).system.name == "case5"
    assert "wrote" in capsys.readouterr().out
    with pytest.raises(SystemExit) as stop:  # written once: not replaced without --force
        main(["ssp", "export", "case5", "-o", str(out)])
    assert stop.value.code == 2 and "pass --force" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["ssp", "export", "--loop", "my_loops:nothing", "-o", str(tmp_path / "n.ssp")])
    assert "returned a int, not a case or a loop" in capsys.readouterr().err
    for bad, said in (("my_loops", "takes module:function"), ("no_such_mod:f", "cannot import"),
                      ("my_loops:absent", "has no absent")):  # fmt: skip
        with pytest.raises(SystemExit):
            main(["fmu", "export", "--loop", bad, "-o", str(tmp_path / "n.fmu")])
        assert said in capsys.readouterr().err
    fmu = tmp_path / "mine.fmu"
    assert main(["fmu", "export", "--loop", "my_loops:short", "--kind", "cs", "--out",
                 str(fmu)]) == 0  # fmt: skip
    assert fmpy.read_model_description(str(fmu)).modelName == "fismc_case5"
    with pytest.raises(SystemExit):
        main(["fmu", "export", "plant", "-o", str(fmu)])
    assert "pass --force" in capsys.readouterr().err


def test_every_command_that_writes_takes_out_with_o_as_its_short_form():
    import argparse

    from fismc.cli import build_parser

    def commands(parser, path=()):
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    yield from commands(sub, (*path, name))
        yield path, parser

    writers = []
    for path, parser in commands(build_parser()):
        options = {s: a for a in parser._actions for s in a.option_strings}
        if "--out" in options:
            writers.append(" ".join(path))
            assert options["-o"] is options["--out"], path
    assert {"reproduce", "simulate", "animate", "fmu export", "ssp export",
            "study montecarlo", "study sampled"} <= set(writers)  # fmt: skip

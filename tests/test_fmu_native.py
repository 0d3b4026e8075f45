"""Exported FMUs on their own: no Python inside, every kind in fmpy, rebuilt from sources/,
run by a C host, errors as FMI asks for them, rollback of their state."""

import re
import shutil
import subprocess
import zipfile

import control as ct
import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from fismc import blocks
from fismc.analysis import table3_metrics
from fismc.fmu import CoSimFmu, FmuError, build_block, export_fmu
from fismc.native.build import compiler
from fismc.systems import Evaluator, case, simulate
from fismc.systems._stepping import advance

from .bounds import ivp_tolerance

HOST = __import__("pathlib").Path(__file__).parent / "fmus" / "host.c"


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """``exported(name, **options)``: an FMU exported once per module."""
    folder = tmp_path_factory.mktemp("native_fmus")
    done = {}

    def get(name, **options):
        key = (name, repr(sorted(options.items())))
        if key not in done:
            stem = f"{name}_{len(done)}"
            done[key] = export_fmu(name, folder / f"{stem}.fmu", **options)
        return done[key]

    return get


def torque_inputs(times):
    """A recorded torque (a wobble about the pose's holding torque), set B, the current."""
    return np.array([np.r_[300.0 * np.sin(0.5 * t + np.arange(6)), blocks.set_b(t),
                           0.1, 0, 0, 0.01, 0, 0] for t in times])  # fmt: skip


def block_steps(name, U, h, step, kwargs=None):
    """The block stepped as co-simulation steps it: each input held over its step."""
    block, x0, _ = build_block(name, kwargs)
    ev, x, t, out = Evaluator(block), x0.copy(), 0.0, []
    for u in U:
        x = advance(ev, t, x, u, h, step)
        t += h
        out.append(ev.evaluate(t, x, u, with_outputs=True)[1])
    return np.array(out)


def test_the_binary_needs_no_python_and_exports_only_fmi_functions(exported):
    path = exported("plant")
    with zipfile.ZipFile(path) as fmu:
        names = set(fmu.namelist())
        binary = fmu.read("binaries/linux64/fismc_plant.so")
    expected = {"modelDescription.xml", "documentation/index.html", "sources/model.c",
                "sources/fmi2.c", "sources/fismc_core.c", "sources/fmi2Functions.h"}  # fmt: skip
    assert expected <= names
    so = path.with_suffix(".so")
    so.write_bytes(binary)
    linked = subprocess.run(["ldd", str(so)], capture_output=True, text=True).stdout
    libraries = {line.split()[0] for line in linked.splitlines() if "=>" in line}
    assert libraries <= {"libm.so.6", "libc.so.6"}, linked
    symbols = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True,
                             text=True).stdout.split()  # fmt: skip
    exported_names = [s for s in symbols if s.startswith(("fmi", "fismc", "casadi"))]
    assert exported_names and all(s.startswith("fmi2") for s in exported_names)


@pytest.mark.parametrize("name", ["plant", "observer", "fismc", "pd", "pid_smc", "case1",
                                  "case2", "case3", "case4", "case5"])  # fmt: skip
def test_every_exported_fmu_validates(name, exported):
    assert validate_fmu(str(exported(name))) == []


@pytest.mark.parametrize("kind", ["CoSimulation", "ModelExchange"])
def test_fmpy_runs_both_kinds_of_the_plant_as_the_block_runs(kind, exported):
    path = exported("plant", kwargs={"delta": 0.1})
    plant, x0, _ = build_block("plant", {"delta": 0.1})
    options = {"step_size": 0.01} if kind == "CoSimulation" else {"relative_tolerance": 1e-10}
    result = fmpy.simulate_fmu(str(path), fmi_type=kind, stop_time=2.0, output_interval=0.1,
                               output=["theta[1]", "dtheta[2]"], **options)  # fmt: skip
    # CS: the FMU's RK4 at 0.01 s is the block's RK4 at 0.01 s, the same generated C: round-off
    # of 200 steps (4 flops deep per entry) of the state's size. ME: CVode is held to what it
    # is asked, rtol 1e-10 per step, over the 20 output intervals, against RK4 at 1e-3 s,
    # whose own error is below its distance to RK4 at 2e-3 s (convergence)
    reference = simulate(plant, 2.0, x0=x0, dt=0.01 if kind == "CoSimulation" else 1e-3)
    coarse = simulate(plant, 2.0, x0=x0, dt=2e-3)
    for label in ("theta[1]", "dtheta[2]"):
        row = reference.output_labels.index(label)
        size = np.max(np.abs(reference.outputs[row]))
        if kind == "CoSimulation":
            atol = 200 * 4 * np.finfo(float).eps * np.max(np.abs(reference.states))
        else:
            atol = ivp_tolerance(reference.outputs[row], 2.0, 0.1, rtol=1e-10)
            assert np.max(np.abs(coarse.outputs[row] - reference.outputs[row])) < atol / 10
        assert size > 0.01  # a live signal
        np.testing.assert_allclose(result[label], reference.outputs[row], rtol=0, atol=atol)


def test_a_case_fmu_runs_as_model_exchange_too(exported):
    path = exported("case3")
    result = fmpy.simulate_fmu(str(path), fmi_type="ModelExchange", stop_time=2.0,
                               output_interval=0.1, relative_tolerance=1e-8,
                               output=["p[0]", "p[2]"])  # fmt: skip
    reference = simulate(case(3, T=2.0), dt=1e-3)
    for label in ("p[0]", "p[2]"):
        row = reference.output_labels.index(label)
        # the observer's sign chatters differently under CVode and under fixed-step RK4:
        # measured 6.8e-5 m at 2 s; a wrong derivative would be off by far more
        np.testing.assert_allclose(result[label], reference.outputs[row], rtol=0, atol=2e-4)


@pytest.mark.parametrize("fmi", ["2", "3"])
def test_the_fmu_rebuilt_from_its_sources_behaves_the_same(fmi, exported, tmp_path):
    from fmpy.build import build_platform_binary

    path = exported("fismc", fmi=fmi)
    unzipped = tmp_path / "fismc"
    with zipfile.ZipFile(path) as fmu:
        fmu.extractall(unzipped)
    shutil.rmtree(unzipped / "binaries")
    (tmp_path / "build").mkdir()
    build_platform_binary(unzipped, build_dir=tmp_path / "build")
    folder = "linux64" if fmi == "2" else "x86_64-linux"
    assert (unzipped / "binaries" / folder / "fismc_fismc.so").is_file()
    rebuilt = tmp_path / "rebuilt.fmu"
    with zipfile.ZipFile(rebuilt, "w") as fmu:
        for file in unzipped.rglob("*"):
            if file.is_file():
                fmu.write(file, file.relative_to(unzipped).as_posix())
    u = np.r_[[0, -0.3, 2.25, 0, -1.94, 0], np.full(6, 0.01), np.zeros(6),
              [0.01, -0.29, 2.26, 0, -1.95, 0], np.full(6, 0.02), np.full(6, 0.05),
              0.1, 0, 0, 0.01, 0, 0]  # fmt: skip
    runs = []
    for fmu_path in (path, rebuilt):
        with CoSimFmu(fmu_path) as fmu:
            fmu.reset()
            fmu.set_inputs(u)
            outs = [fmu.outputs()]
            for k in range(5):
                fmu.do_step(0.05 * k, 0.05)
                outs.append(fmu.outputs())
            runs.append(np.array(outs))
    np.testing.assert_array_equal(runs[0], runs[1])  # the same C, another compiler call


@pytest.mark.skipif(compiler() is None, reason="needs a C compiler")
def test_a_c_host_without_python_runs_the_plant_as_the_block_runs(exported, tmp_path):
    path = exported("plant")
    unzipped = tmp_path / "plant"
    with zipfile.ZipFile(path) as fmu:
        fmu.extractall(unzipped)
    host = tmp_path / "host"
    subprocess.run([compiler(), "-O1", "-I", str(unzipped / "sources"), "-o", str(host),
                    str(HOST), "-ldl"], check=True)  # fmt: skip
    md = fmpy.read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    plant, _, _ = build_block("plant")
    h, steps = 0.01, 1000  # 10 s
    U = torque_inputs(h * np.arange(steps))
    args = [
        str(host),
        str(unzipped / "binaries" / "linux64" / "fismc_plant.so"),
        md.guid,
        str(h),
        str(steps),
        str(len(plant.input_labels)),
        str(len(plant.output_labels)),
    ]
    args += [str(vr[n]) for n in plant.input_labels + plant.output_labels]
    text = "\n".join(" ".join(f"{v:.17g}" for v in row) for row in U)
    done = subprocess.run(args, input=text, capture_output=True, text=True, env={})  # no PATH
    assert done.returncode == 0, done.stderr
    got = np.loadtxt(done.stdout.splitlines())
    expected = block_steps("plant", U, h, 0.01)
    scale = np.abs(expected).max(axis=0)
    assert np.all(np.abs(got - expected) <= 1e-9 * np.maximum(scale, 1e-12))  # measured: 0


def test_two_instances_side_by_side_give_identical_results(exported):
    path = exported("plant")
    U = torque_inputs(0.05 * np.arange(20))
    with CoSimFmu(path) as a, CoSimFmu(path) as b:
        a.reset()
        b.reset()
        for k, u in enumerate(U):
            for fmu in (a, b):  # interleaved: no state shared between the two
                fmu.set_inputs(u)
                fmu.do_step(0.05 * k, 0.05)
            np.testing.assert_array_equal(a.outputs(), b.outputs())


def test_variable_communication_steps_match_the_block(exported):
    path = exported("plant")
    steps = [0.01, 0.03, 0.07, 0.015, 0.1, 0.002]
    U = torque_inputs(np.cumsum([0.0] + steps[:-1]))
    block, x0, _ = build_block("plant")
    ev, x, t, expected = Evaluator(block), x0.copy(), 0.0, []
    with CoSimFmu(path) as fmu:
        fmu.reset()
        for u, h in zip(U, steps, strict=True):
            fmu.set_inputs(u)
            fmu.do_step(t, h)
            x = advance(ev, t, x, u, h, 0.01)
            t += h
            expected = ev.evaluate(t, x, u, with_outputs=True)[1]
            np.testing.assert_allclose(fmu.outputs(), expected, rtol=1e-13, atol=1e-13)


def _slave(path, tmp_path):
    unzipped = fmpy.extract(str(path), unzipdir=str(tmp_path / path.stem))
    md = fmpy.read_model_description(str(path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="t")  # fmt: skip
    fmu.instantiate()
    return fmu, {v.name: v.valueReference for v in md.modelVariables}


def _running(path, tmp_path):
    """`_slave` after initialization at t = 0."""
    fmu, vr = _slave(path, tmp_path)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    return fmu, vr


def test_illegal_calls_are_errors_never_crashes(exported, tmp_path):
    fmu, vr = _slave(exported("plant"), tmp_path)
    with pytest.raises(FMICallException):
        fmu.doStep(0.0, 0.01)  # before initialization
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    with pytest.raises(FMICallException):
        fmu.setReal([vr["start.theta[0]"]], [0.5])  # a fixed parameter, after initialization
    with pytest.raises(FMICallException):
        fmu.setReal([10**6], [0.0])  # no such variable
    with pytest.raises(FMICallException):
        fmu.doStep(0.0, -0.01)  # an error: the instance now refuses all but reset and free
    with pytest.raises(FMICallException):
        fmu.doStep(0.0, 0.01)
    fmu.reset()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.doStep(0.0, 0.01)  # back in business
    fmu.terminate()
    fmu.freeInstance()
    fmu.freeLibrary()


def test_a_bad_parameter_fails_initialization_with_its_name(exported):
    path = exported("plant")
    with CoSimFmu(path, start_values={"delta": -2.0}) as fmu:
        with pytest.raises(FmuError, match=r"parameter delta must be in \(-1, inf\), got -2"):
            fmu.reset()
    with CoSimFmu(exported("fismc"), start_values={"alpha2[3]": 1.5}) as fmu:
        with pytest.raises(FmuError, match=r"parameter alpha2\[3\] must be in \(0, 1\), got 1.5"):
            fmu.reset()


def test_a_tunable_parameter_set_between_steps_is_checked_at_once(exported, tmp_path):
    fmu, vr = _running(exported("plant"), tmp_path)
    fmu.setReal([vr["delta"]], [0.3])  # tunable between steps
    with pytest.raises(FMICallException):
        fmu.setReal([vr["delta"]], [-1.0])  # out of range: refused at once, not at the next step
    fmu.freeInstance()
    fmu.freeLibrary()


def test_the_state_rolls_back_and_survives_serialization(exported, tmp_path):
    fmu, vr = _running(exported("plant"), tmp_path)
    outputs = [vr[f"theta[{i}]"] for i in range(6)]
    U = torque_inputs(0.05 * np.arange(6))
    inputs = [vr[n] for n in build_block("plant")[0].input_labels]
    fmu.setReal(inputs, list(U[0]))
    fmu.doStep(0.0, 0.05)
    saved = fmu.getFMUstate()
    blob = fmu.serializeFMUstate(saved)

    def run():
        for k in range(1, 6):
            fmu.setReal(inputs, list(U[k]))
            fmu.doStep(0.05 * k, 0.05)
        return np.array(fmu.getReal(outputs))

    first = run()
    fmu.setFMUstate(saved)
    np.testing.assert_array_equal(run(), first)
    restored = fmu.deSerializeFMUstate(blob)
    fmu.setFMUstate(restored)
    np.testing.assert_array_equal(run(), first)
    fmu.freeFMUstate(saved)
    fmu.terminate()
    fmu.freeInstance()
    fmu.freeLibrary()


@pytest.mark.slow
def test_the_case_5_fmu_over_300_s_gives_table_3_within_half_a_percent(exported):
    path = exported("case5", step=0.05)
    labels = [f"p[{i}]" for i in range(3)] + [f"p_d[{i}]" for i in range(3)]
    labels += [f"d[{i}]" for i in range(6)] + [f"d_hat[{i}]" for i in range(6)]
    result = fmpy.simulate_fmu(str(path), stop_time=300.0, step_size=0.1, output_interval=0.1,
                               output=labels)  # fmt: skip
    reference = simulate(case(5))
    rows = [reference.output_labels.index(n) for n in labels]
    np.testing.assert_allclose(np.array([result[n] for n in labels]), reference.outputs[rows],
                               rtol=0, atol=1e-9)  # fmt: skip
    from_fmu = ct.TimeResponseData(result["time"], np.array([result[n] for n in labels]),
                                   output_labels=labels, issiso=False)  # fmt: skip
    ours, theirs = table3_metrics(reference), table3_metrics(from_fmu, observer=True)
    for key in ("E_x", "E_y", "E_z", "E_t", "E_d"):
        assert getattr(theirs, key) == pytest.approx(getattr(ours, key), rel=5e-3)


# --- FMI 3.0, and what comes back in -------------------------------------------------------


@pytest.mark.parametrize("name", ["plant", "case5"])
def test_fmi3_fmus_validate_and_run_as_their_fmi2_twins(name, exported):
    v2, v3 = exported(name), exported(name, fmi="3")
    assert validate_fmu(str(v3)) == []
    assert fmpy.read_model_description(str(v3)).fmiVersion == "3.0"
    with zipfile.ZipFile(v3) as fmu:
        assert f"binaries/x86_64-linux/fismc_{name}.so" in fmu.namelist()
        assert "sources/buildDescription.xml" in fmu.namelist()
    labels = ["theta[1]", "dtheta[2]"] if name == "plant" else ["p[0]", "tau[1]"]
    for kind in ("CoSimulation", "ModelExchange"):
        if name == "case5" and kind == "ModelExchange":
            continue  # its CVode run is checked with FMI 2.0 above
        runs = [
            fmpy.simulate_fmu(
                str(p),
                fmi_type=kind,
                stop_time=1.0,
                output_interval=0.1,
                output=labels,
                **({"step_size": 0.01} if kind == "CoSimulation" else {}),
            )  # fmt: skip
            for p in (v2, v3)
        ]
        for label in labels:
            np.testing.assert_array_equal(runs[0][label], runs[1][label])


def test_an_fmi3_fmu_comes_in_as_a_block_and_as_a_component(exported):
    from fismc.fmu import fmu_block

    u = torque_inputs([0.0])[0]
    v2, v3 = (
        fmu_block(exported("plant"), kind="me"),
        fmu_block(exported("plant", fmi="3"), kind="me"),
    )
    np.testing.assert_array_equal(v3.dynamics(0.0, v3.x0, u), v2.dynamics(0.0, v2.x0, u))
    with CoSimFmu(exported("plant")) as a, CoSimFmu(exported("plant", fmi="3")) as b:
        for fmu in (a, b):
            fmu.reset()
            fmu.set_inputs(u)
            fmu.do_step(0.0, 0.05)
        np.testing.assert_array_equal(b.outputs(), a.outputs())
    with CoSimFmu(exported("plant", fmi="3"), start_values={"delta": -3.0}) as fmu:
        with pytest.raises(FmuError, match="fmi3ExitInitializationMode failed.*the FMU logged: "
                           r"parameter delta must be in \(-1, inf\), got -3"):  # fmt: skip
            fmu.reset()


def test_a_model_exchange_block_pickles_by_its_path(exported):
    import pickle

    from fismc.fmu import fmu_block

    block = fmu_block(exported("plant"), kind="me", start_values={"delta": 0.05})
    again = pickle.loads(pickle.dumps(block))
    u = torque_inputs([0.3])[0]
    np.testing.assert_array_equal(
        again.dynamics(0.3, block.x0, u), block.dynamics(0.3, block.x0, u)
    )


def test_a_case_fmu_with_a_time_event_runs_in_simulate_as_the_case_does(exported):
    from fismc.fmu import fmu_block

    block = fmu_block(exported("case1"), kind="me")  # disturbance set A switches on at 50 s
    r = simulate(block, 60.0, x0=block.x0)
    assert [(e.time, e.kind) for e in r.events] == [(50.0, "time")]
    reference = simulate(case(1, T=60.0))
    before = r.time < 50.0
    for label in ("p[0]", "p[2]", "tau[1]", "d_hat[3]"):
        ours = r.outputs[r.output_labels.index(label)]
        theirs = reference.outputs[reference.output_labels.index(label)]
        # before the switch, the same RK4 steps of the same C: to the last bits
        scale = np.abs(theirs).max()
        np.testing.assert_allclose(ours[before], theirs[before], rtol=0, atol=4e-13 * scale)

    # from the switch on, the two loops evaluate the step that ends at 50 s differently
    # (the FMU cuts it at the event), and the observer's sign terms carry round-off on:
    # README, benchmarks/roundoff.py, a start moved by 1e-14 moves E_x ... E_t by 1.2 %
    def rms_errors(response):
        signal = {lbl: response.outputs[k] for k, lbl in enumerate(response.output_labels)}
        errors = [signal[f"p[{i}]"] - signal[f"p_d[{i}]"] for i in range(3)]
        return [np.sqrt(np.mean(np.square(e[~before]))) for e in errors]

    np.testing.assert_allclose(rms_errors(r), rms_errors(reference), rtol=0.012)


def test_a_discarded_step_ends_the_cosimulation_with_what_it_computed(exported):
    from fismc.fmu import cosimulate

    with CoSimFmu(exported("case1")) as fmu:
        original = fmu._fmu.doStep

        def stair(currentCommunicationPoint, communicationStepSize):  # stops itself at 0.3 s
            if currentCommunicationPoint >= 0.3 - 1e-9:
                raise FMICallException(function="fmi2DoStep", status=2)
            return original(currentCommunicationPoint=currentCommunicationPoint,
                            communicationStepSize=communicationStepSize)  # fmt: skip

        fmu._fmu.doStep = stair
        response = cosimulate([fmu], 1.0, 0.1)
    assert not response.success and "discarded the step from t = 0.3 s" in response.message
    assert response.time[-1] == pytest.approx(0.3) and np.all(np.isfinite(response.outputs))


def _rezip(source, target, edit):
    with zipfile.ZipFile(source) as src, zipfile.ZipFile(target, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            dst.writestr(item, edit(data) if item.filename == "modelDescription.xml" else data)
    return target


def test_a_discrete_input_is_set_only_at_events(exported, tmp_path):
    from fismc.fmu import fmu_block

    def discrete_tau0(xml):
        head = b'name="tau[0]" valueReference="0" description="joint torques tau = M0 U_omega"'
        return xml.replace(head + b' causality="input" variability="continuous"',
                           head + b' causality="input" variability="discrete"')  # fmt: skip

    edited = _rezip(exported("plant"), tmp_path / "discrete.fmu", discrete_tau0)
    assert b'variability="discrete"' in zipfile.ZipFile(edited).read("modelDescription.xml")
    plain, held = fmu_block(exported("plant"), kind="me"), fmu_block(edited, kind="me")
    assert held.input_labels == [*plain.input_labels[1:], "tau[0]"]  # continuous ones first
    u = torque_inputs([1.0])[0]  # tau[0] = 300 sin(0.5) N m
    a = simulate(plain, 1.0, x0=plain.x0, inputs=u, dt=0.01)
    b = simulate(held, 1.0, x0=held.x0, inputs=np.r_[u[1:], u[0]], dt=0.01)
    # a constant torque: set once, in the input event at t = 0, then the same run
    assert [(e.time, e.kind) for e in b.events] == [(0.0, "input")]
    np.testing.assert_array_equal(a.outputs, b.outputs)


def test_signals_that_are_not_real_come_in_and_a_failing_one_is_named(exported, tmp_path):
    from fismc.fmu import fmu_block

    def integer_output(xml):
        row = (b'<ScalarVariable name="mode" valueReference="9999" causality="output" '
               b'variability="discrete" initial="exact">'
               b'<Integer start="1"/></ScalarVariable>')  # fmt: skip
        return xml.replace(b"</ModelVariables>", row + b"</ModelVariables>")

    edited = _rezip(exported("plant"), tmp_path / "integer.fmu", integer_output)
    block = fmu_block(edited, kind="me")
    assert block.output_labels[-1] == "mode"
    with pytest.raises(FmuError, match=r"fmi2GetInteger failed for 'mode' \(valueReference 9999\)"):
        block.output(0.0, block.x0, np.zeros(block.ninputs))


def test_a_real_output_the_fmu_lacks_is_not_blamed_on_another(exported, tmp_path):
    """A Real output (valueReference 9999) declared but not in the binary, asked with the
    other Real outputs: the failure names it, or (where the FMU refuses every call after
    the first failure, as FMI's error state may) lists what was asked; never another."""
    from fismc.fmu import fmu_block

    def ghost_output(xml):
        row = (b'<ScalarVariable name="ghost" valueReference="9999" causality="output" '
               b'variability="continuous"><Real/></ScalarVariable>')  # fmt: skip
        return xml.replace(b"</ModelVariables>", row + b"</ModelVariables>")

    block = fmu_block(_rezip(exported("plant"), tmp_path / "ghost.fmu", ghost_output), kind="me")
    with pytest.raises(FmuError) as info:
        block.output(0.0, block.x0, np.zeros(block.ninputs))
    message = str(info.value)
    named = re.findall(r"failed for '([^']+)'", message)
    assert named in (["ghost"], []) and "9999" in message
    assert named or "'ghost' (9999); none can be named alone" in message


def test_the_command_line_exports_fmi_3_co_simulation(tmp_path):
    from fismc.cli import main

    out = tmp_path / "pd.fmu"
    assert main(["fmu", "export", "pd", "-o", str(out), "--fmi", "3", "--kind", "cs",
                 "--param", "C1=3"]) == 0  # fmt: skip
    md = fmpy.read_model_description(str(out))
    assert md.fmiVersion == "3.0" and md.coSimulation and md.modelExchange is None
    assert float(next(v for v in md.modelVariables if v.name == "C1[0]").start) == 3.0
    assert validate_fmu(str(out)) == []

"""FMU export (validated and run with fmpy), import of ME and CS FMUs, the co-simulation master."""

import gc
import tempfile
import zipfile

import control as ct
import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

from fismc import blocks
from fismc.analysis import signal, table3_metrics
from fismc.fmu import (
    BlockComponent,
    CoSimFmu,
    FmuError,
    build_block,
    cosimulate,
    export_fmu,
    fmu_block,
    split,
)
from fismc.systems import Evaluator, SimulationError, case, simulate
from fismc.systems._stepping import advance

EXPORTED = ["plant", "observer", "fismc", "pd", "pid_smc", "case5"]


@pytest.fixture(scope="module")
def fmu_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("fmus")


@pytest.fixture(scope="module")
def plant_fmu(fmu_dir):
    return export_fmu("plant", fmu_dir / "plant.fmu", {"delta": 0.1}, step=0.05)


@pytest.mark.parametrize("name", EXPORTED)
def test_exported_fmu_validates_and_runs_in_fmpy(name, fmu_dir):
    path = export_fmu(name, fmu_dir / f"{name}_check.fmu")
    assert validate_fmu(str(path)) == []
    md = fmpy.read_model_description(str(path))
    variables = {v.name: v for v in md.modelVariables}
    block, x0, _ = build_block(name)
    for label in block.input_labels + block.output_labels:
        assert label in variables and variables[label].unit and variables[label].description
    assert variables["step"].causality == "parameter" and variables["step"].unit == "s"
    result = fmpy.simulate_fmu(
        str(path), stop_time=0.5, step_size=0.05, output=block.output_labels[:2]
    )
    assert np.all(np.isfinite(result[block.output_labels[0]]))


def test_fmu_parameters_carry_block_names(fmu_dir):
    path = export_fmu("fismc", fmu_dir / "fismc_params.fmu", {"Kp": 10.0, "Kw": 0.05})
    md = fmpy.read_model_description(str(path))
    params = {v.name: v for v in md.modelVariables if v.causality == "parameter"}
    assert float(params["Kp[3]"].start) == 10.0 and params["Kp[3]"].variability == "tunable"
    assert {"alpha2[0]", "eps[5]", "start.w[2]", "start.integral[0]"} <= set(params)


def _plant_inputs(times):
    """A recorded torque (a wobble about zero), disturbance set B and the paper's current."""
    return np.array(
        [
            np.r_[50.0 * np.sin(0.5 * t + np.arange(6)), blocks.set_b(t), 0.1, 0, 0, 0.01, 0, 0]
            for t in times
        ]
    )


def test_plant_fmu_under_a_recorded_torque_matches_the_block(plant_fmu):
    h = 0.05
    times = np.arange(0.0, 5.0 + h / 2, h)
    U = _plant_inputs(times)
    plant, x0, _ = build_block("plant", {"delta": 0.1})
    signals = np.array(
        [(t, *row) for t, row in zip(times, U, strict=True)],
        dtype=[("time", float)] + [(n, float) for n in plant.input_labels],
    )
    fmu = fmpy.simulate_fmu(
        str(plant_fmu),
        stop_time=times[-1],
        step_size=h,
        output=plant.output_labels,
        input=signals,
        output_interval=h,
    )
    got = np.array([fmu[n] for n in plant.output_labels])
    # the block, stepped as co-simulation steps it: input held over each step (RK4, h);
    # fmpy records the outputs after each doStep, before it sets the next input
    ev, x = Evaluator(plant), x0.copy()
    expected = [ev.evaluate(0.0, x, U[0], with_outputs=True)[1]]
    for k, t in enumerate(times[:-1]):
        x = advance(ev, t, x, U[k], h, h)
        expected.append(ev.evaluate(t + h, x, U[k], with_outputs=True)[1])
    np.testing.assert_allclose(got, np.array(expected).T, rtol=1e-6, atol=1e-9)


def test_controller_fmu_answers_new_inputs_at_once(fmu_dir):
    path = export_fmu("fismc", fmu_dir / "fismc_ft.fmu")
    block, x0, _ = build_block("fismc")
    rng = np.random.default_rng(3)
    u = np.r_[
        0.1 * rng.standard_normal(5 * 6), 0.01 * rng.standard_normal(6), 0.1, 0, 0, 0.01, 0, 0
    ]
    u[:6] += [0, -0.3, 2.25, 0, -1.94, 0]
    u[18:24] = u[:6] + 0.01
    with CoSimFmu(path) as fmu:
        fmu.reset()
        fmu.set_inputs(u)
        np.testing.assert_allclose(fmu.outputs(), block.output(0.0, x0, u), rtol=1e-12)


def test_case_5_through_the_master_with_the_plant_as_fmu(plant_fmu):
    """Issue item 4, shortened to 60 s: FMU plant vs python plant in the same master."""
    T, h = 60.0, 0.05
    c = case(5, T=T)
    plant, plant_x0, rest, rest_x0 = split(c.system, c.x0, "plant")
    control = BlockComponent(rest, rest_x0, step=h)
    with CoSimFmu(plant_fmu) as fmu:
        via_fmu = table3_metrics(cosimulate([control, fmu], T, h, t_out=0.1), n=600)
    via_block = table3_metrics(
        cosimulate([control, BlockComponent(plant, plant_x0, step=h)], T, h, t_out=0.1),
        n=600,
    )
    for key in ("E_x", "E_y", "E_z", "E_t", "E_d"):
        # measured 8.4e-9 relative: the same RK4 inside the FMU and in the block
        assert getattr(via_fmu, key) == pytest.approx(getattr(via_block, key), rel=3e-8)
    reference = table3_metrics(simulate(c), n=600)
    # the 0.05 s hold between controller and plant costs accuracy: measured +29 % in E_t
    assert 1.15 < via_block.E_t / reference.E_t < 1.45


def test_model_exchange_fmu_becomes_a_continuous_block(oscillator_me_fmu):
    osc = fmu_block(oscillator_me_fmu)
    assert isinstance(osc, ct.NonlinearIOSystem) and osc.state_labels == ["x", "v"]
    np.testing.assert_array_equal(osc.x0, [1.0, 0.0])
    t = np.linspace(0, 5, 51)
    resp = ct.input_output_response(
        osc, t, 0.0, osc.x0, solve_ivp_kwargs={"rtol": 1e-10, "atol": 1e-12}
    )
    np.testing.assert_allclose(resp.outputs, np.cos(2 * t), atol=1e-7)  # k = 4


def test_model_exchange_block_in_an_interconnection(oscillator_me_fmu):
    osc = fmu_block(oscillator_me_fmu, name="osc")
    # feedback u = -0.8 x: a stiffer spring, k = 4 + 0.8
    spring = ct.nlsys(
        None, lambda t, x, u, p: [-0.8 * u[0]], inputs=["y"], outputs=["u"], name="spring"
    )
    loop = ct.interconnect([osc, spring], inputs=0, outputs=["y"])
    r = simulate(loop, 3.0, x0=osc.x0, dt=1e-3)
    np.testing.assert_allclose(r.outputs[0], np.cos(np.sqrt(4.8) * r.time), atol=1e-9)


# -- errors --------------------------------------------------------------------------------
def test_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="no FMU at .*absent.fmu"):
        fmu_block(tmp_path / "absent.fmu")


def test_corrupt_file(tmp_path):
    bad = tmp_path / "bad.fmu"
    bad.write_bytes(b"not a zip at all")
    with pytest.raises(FmuError, match="bad.fmu is not an FMU"):
        fmu_block(bad)
    empty = tmp_path / "empty.fmu"
    with zipfile.ZipFile(empty, "w") as z:
        z.writestr("readme.txt", "no model description")
    with pytest.raises(FmuError, match="empty.fmu: cannot read modelDescription.xml"):
        fmu_block(empty)


def test_other_fmi_version(tmp_path, oscillator_me_fmu):
    v3 = tmp_path / "v3.fmu"
    with zipfile.ZipFile(oscillator_me_fmu) as src, zipfile.ZipFile(v3, "w") as dst:
        for name in src.namelist():
            data = src.read(name)
            if name == "modelDescription.xml":
                data = data.replace(b'fmiVersion="2.0"', b'fmiVersion="1.0"')
            dst.writestr(name, data)
    with pytest.raises(FmuError, match="v3.fmu.*FMI version 1.0 is not supported"):
        fmu_block(v3)


def test_kind_the_fmu_does_not_offer(fmu_dir, oscillator_me_fmu):
    cs_only = export_fmu("plant", fmu_dir / "plant_cs.fmu", kind="cs")
    with pytest.raises(FmuError, match="plant_cs.fmu: the FMU has no Model Exchange interface"):
        fmu_block(cs_only, kind="me")
    with pytest.raises(FmuError, match="oscillator.fmu: the FMU has no Co-Simulation"):
        fmu_block(oscillator_me_fmu, kind="cs")


def test_unknown_variable_name(plant_fmu):
    with pytest.raises(FmuError, match="plant.fmu: no variable named 'torque'"):
        CoSimFmu(plant_fmu, start_values={"torque": 1.0})


def test_a_failing_call_names_the_file_the_call_and_what_the_fmu_logged(plant_fmu):
    with CoSimFmu(plant_fmu, start_values={"start.theta[1]": float("nan")}) as fmu:
        with pytest.raises(
            FmuError,
            match=r"plant.fmu: fmi2ExitInitializationMode failed: .*"
            r"the FMU logged: start.theta\[1\] must be finite, got nan",
        ):
            fmu.reset()
    with CoSimFmu(plant_fmu, start_values={"start.theta[1]": 1e7}) as fmu:
        fmu.reset()
        fmu.set_inputs(_plant_inputs([0.0])[0])
        with pytest.raises(
            FmuError,
            match=r"plant.fmu: fmi2DoStep at t = 0 s .*the FMU "
            r"logged: the simulation diverged at t = .* state.theta\[1\]",
        ):
            fmu.do_step(0.0, 0.05)


def test_two_live_instances_and_reloads_of_one_fmu(plant_fmu):
    """An exported FMU can be instantiated again and twice at once in one process."""
    for _ in range(2):
        fmpy.simulate_fmu(str(plant_fmu), stop_time=0.1, step_size=0.05)
    with CoSimFmu(plant_fmu) as first, CoSimFmu(plant_fmu, start_values={"delta": 0.0}) as second:
        for fmu in (first, second):
            fmu.reset()
            fmu.set_inputs(_plant_inputs([0.0])[0])
            fmu.do_step(0.0, 0.05)
        assert not np.allclose(first.outputs()[6:12], second.outputs()[6:12])
    gc.collect()


def test_export_rejects_bad_blocks_and_parameters(tmp_path):
    with pytest.raises(ValueError, match="block must be one of"):
        export_fmu("gearbox", tmp_path / "x.fmu")
    with pytest.raises(ValueError, match="Kp must be > 0"):
        export_fmu("fismc", tmp_path / "x.fmu", {"Kp": -1.0})
    with pytest.raises(ValueError, match="must end in .fmu"):
        export_fmu("plant", tmp_path / "x.zip")


def test_a_reference_on_a_python_path_is_refused_by_name(tmp_path):
    """Only a circle_path runs in the FMU's C; any other path is Python, which it cannot
    carry: refused before anything is compiled."""
    from fismc.manipulator import Manipulator, paper_arm

    arm = Manipulator(paper_arm())
    circle = blocks.circle_path()
    ref = blocks.reference_block(arm, path=lambda t: circle(t), horizon=2.0)
    with pytest.raises(ValueError, match="path is a Python function; an FMU evaluates only"):
        export_fmu(ref, tmp_path / "ref.fmu")
    assert not (tmp_path / "ref.fmu").exists()


def test_cosimulation_wiring_errors():
    lonely = ct.nlsys(None, lambda t, x, u, p: u, inputs=["a"], outputs=["b"], name="lonely")
    with pytest.raises(ValueError, match="input 'a' of lonely is connected to no output"):
        cosimulate([BlockComponent(lonely)], 1.0, 0.1)


def test_a_closed_fmu_refuses_every_call(plant_fmu):
    fmu = CoSimFmu(plant_fmu)
    fmu.reset()
    fmu.close()
    for call, args in (("outputs", ()), ("do_step", (0.0, 0.05)), ("reset", ()),
                       ("set_inputs", (np.zeros(18),))):  # fmt: skip
        with pytest.raises(FmuError, match="is closed"):
            getattr(fmu, call)(*args)
    fmu.close()  # twice is fine


def test_wrong_input_length_and_bad_steps_are_refused(plant_fmu):
    with CoSimFmu(plant_fmu) as fmu:
        fmu.reset()
        with pytest.raises(ValueError, match="takes 18 inputs, got 5"):
            fmu.set_inputs(np.zeros(5))
        for h in (-0.05, 0.0, float("nan")):
            with pytest.raises(ValueError, match="step of .* must be finite and > 0"):
                fmu.do_step(0.0, h)
    block = BlockComponent(ct.ss(-1, 1, 1, 0, inputs="u", outputs="y", name="lag"))
    with pytest.raises(ValueError, match="lag takes 1 inputs, got 2"):
        block.set_inputs([1.0, 2.0])


def _rezip(source, target, drop=(), replace=None):
    with zipfile.ZipFile(source) as src, zipfile.ZipFile(target, "w") as dst:
        for item in src.infolist():
            if any(item.filename.startswith(d) for d in drop):
                continue
            data = src.read(item.filename)
            if replace and item.filename in replace:
                data = replace[item.filename](data)
            dst.writestr(item, data)
    return target


def test_a_missing_binary_is_named_and_leaves_no_extracted_files(
    oscillator_me_fmu, tmp_path, monkeypatch
):
    broken = _rezip(oscillator_me_fmu, tmp_path / "nobinary.fmu", drop=("binaries/",))
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))  # where fmpy extracts
    with pytest.raises(FmuError, match=r"no binary for this platform \(binaries/linux64/"):
        fmu_block(broken)
    assert list(scratch.iterdir()) == []


def test_a_variable_the_binary_does_not_know_is_named(oscillator_me_fmu, tmp_path):
    def extra_output(xml):
        row = (
            b'<ScalarVariable name="ghost" valueReference="99" causality="output" '
            b'variability="continuous" initial="calculated"><Real/></ScalarVariable>'
        )
        xml = xml.replace(b"</ModelVariables>", row + b"</ModelVariables>")
        return xml.replace(b'<Unknown index="8"/></Outputs>',
                           b'<Unknown index="8"/><Unknown index="9"/></Outputs>')  # fmt: skip

    ghost = _rezip(oscillator_me_fmu, tmp_path / "ghost.fmu",
                   replace={"modelDescription.xml": extra_output})  # fmt: skip
    sys = fmu_block(ghost)
    with pytest.raises(FmuError, match=r"fmi2GetReal failed for 'ghost' \(valueReference 99\)"):
        sys.output(0.0, sys.x0, [0.0])
    with pytest.raises(FmuError, match=r"fmi2SetReal failed for 'ghost' \(valueReference 99\)"):
        fmu_block(ghost, start_values={"k": 2.0, "ghost": 1.0})


def test_a_component_failing_mid_run_stops_the_master_with_what_it_computed():
    def update(t, x, u, p):
        if t > 1.0:
            raise RuntimeError("sensor lost")
        return -x + u

    flaky = ct.nlsys(update, None, inputs="u", outputs="y", states=1, name="flaky")
    gain = ct.nlsys(None, lambda t, x, u, p: 1.0 - u, inputs="y", outputs="u", name="gain")
    # the step from t = 1 s asks for t > 1 s (RK4 midpoints): it stops at its start
    with pytest.raises(SimulationError, match=r"t = 1 s in flaky: .*sensor lost") as info:
        cosimulate([BlockComponent(flaky, step=0.05), BlockComponent(gain)], 3.0, 0.1)
    err = info.value
    assert err.signal == "flaky" and err.time == pytest.approx(1.0)
    assert err.response.time[-1] == pytest.approx(1.0) and err.response.outputs.shape == (2, 11)
    assert np.all(np.isfinite(err.response.outputs))


def _controller_inputs(t):
    """Reference, state near the paper's pose, d_hat and the current, moving with t."""
    base = np.zeros(6 * 6)
    q = np.array([0, -0.3, 2.25, 0, -1.94, 0])
    base[:6] = q + 0.01 * np.sin(t)  # theta_d
    base[6:12] = 0.01 * np.cos(t + np.arange(6))  # dtheta_d
    base[12:18] = 0.001 * np.sin(2 * t)  # ddtheta_d
    base[18:24] = q + 0.02 * np.cos(t + np.arange(6))  # theta
    base[24:30] = 0.02 * np.sin(t + np.arange(6))  # dtheta
    base[30:36] = 0.05 * np.cos(0.5 * t + np.arange(6))  # d_hat
    return np.r_[base, 0.1, 0, 0, 0.01, 0, 0]


INPUTS = {
    "plant": lambda t: _plant_inputs([t])[0],
    "observer": lambda t: np.r_[0.02 * np.sin(t + np.arange(6)), 0.01 * np.cos(t + np.arange(6)),
                                0.3 * np.sin(0.7 * t + np.arange(6))],
    "fismc": _controller_inputs,
    "pd": _controller_inputs,
    "pid_smc": _controller_inputs,
}  # fmt: skip


@pytest.mark.parametrize("name", sorted(INPUTS))
def test_every_exported_block_runs_as_its_block_does(name, fmu_dir):
    path = export_fmu(name, fmu_dir / f"{name}_compare.fmu", step=0.01)
    block, x0, _ = build_block(name)
    component = BlockComponent(block, x0, step=0.01)
    h = 0.05
    with CoSimFmu(path) as fmu:
        fmu.reset()
        for k in range(20):
            t = k * h
            u = INPUTS[name](t)
            fmu.set_inputs(u)
            component.set_inputs(u)
            # the same RK4 substeps inside the FMU: measured equal to the last bit
            np.testing.assert_allclose(fmu.outputs(), component.outputs(), rtol=1e-13, atol=1e-13)
            fmu.do_step(t, h)
            component.do_step(t, h)


@pytest.mark.parametrize("number", [1, 2, 3, 4, 5])
def test_every_case_fmu_runs_as_simulate_does(fmu_dir, number):
    path = export_fmu(f"case{number}", fmu_dir / f"case{number}_compare.fmu", step=0.01)
    labels = ["p[0]", "p[2]", "tau[1]", "d_hat[3]", "theta[4]"]
    result = fmpy.simulate_fmu(
        str(path), stop_time=1.0, step_size=0.1, output_interval=0.1, output=labels
    )
    reference = simulate(case(number, T=1.0), dt=0.01)
    for label in labels:
        row = reference.output_labels.index(label)
        # the same RK4 at dt = 0.01 s, its steps cut by the FMU's communication points:
        # measured <= 1.5e-13 of each signal's largest value (tau[1] of case 2), and 1e-15
        # where a signal is nearly 0 (d_hat before set A)
        scale = np.abs(reference.outputs[row]).max()
        np.testing.assert_allclose(
            result[label], reference.outputs[row], rtol=0, atol=4e-13 * scale + 1e-14
        )


def test_a_case_fmu_carries_its_blocks_tunable_parameters_and_applies_them(fmu_dir):
    # python-control 0.10.1 gives an interconnection no params of its own: the FMU must
    # take its blocks'
    path = export_fmu("case5", fmu_dir / "case5_params.fmu", step=0.01)
    variables = fmpy.read_model_description(str(path)).modelVariables
    starts = {v.name: float(v.start) for v in variables if v.variability == "tunable"}
    assert (starts["Kp[0]"], starts["Kw[5]"], starts["L"], starts["delta"],
            starts["current_velocity[0]"]) == (10.0, 0.05, 0.1, 0.1, 0.1)  # fmt: skip
    kp = {f"Kp[{i}]": 12.0 for i in range(6)}
    result = fmpy.simulate_fmu(str(path), stop_time=1.0, step_size=0.1, output_interval=0.1,
                               output=["tau[1]"], start_values=kp)  # fmt: skip
    tau = signal(simulate(case(5, T=1.0), dt=0.01, params={"Kp": 12.0}), "tau")[1]
    default = signal(simulate(case(5, T=1.0), dt=0.01), "tau")[1]
    assert np.abs(tau - default).max() > 1e-6 * np.abs(tau).max()  # Kp moves tau
    # the same RK4 (test above): 4e-13 of the signal's largest value
    np.testing.assert_allclose(result["tau[1]"], tau, rtol=0, atol=4e-13 * np.abs(tau).max())


def test_the_same_export_twice_has_one_token_and_compiles_once(fmu_dir, monkeypatch):
    first = export_fmu("pd", fmu_dir / "pd_a.fmu", {"C1": 2.5})
    import fismc.native.build as build

    def no_compiler(*args, **kwargs):
        raise AssertionError("compiled again")

    monkeypatch.setattr(build.subprocess, "run", no_compiler)
    again = export_fmu("pd", fmu_dir / "pd_b.fmu", {"C1": 2.5})
    monkeypatch.undo()
    other = export_fmu("pd", fmu_dir / "pd_c.fmu", {"C1": 2.5}, stop_time=10.0)
    guid = [fmpy.read_model_description(str(p)).guid for p in (first, again, other)]
    assert guid[0] == guid[1] != guid[2]
    with zipfile.ZipFile(first) as a, zipfile.ZipFile(again) as b:
        so = "binaries/linux64/fismc_pd.so"
        assert a.read(so) == b.read(so) and guid[0].encode() in a.read(so)

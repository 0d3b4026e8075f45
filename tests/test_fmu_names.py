"""FMUs as other tools write them: Modelica-library names (dots, brackets, ``der(...)``,
quotes, spaces) and discrete inputs whose zero is no legal value; built in C here
(tests/hybrid_fmus.py) and run beside fmpy."""

import control as ct
import fmpy
import numpy as np
import pytest

from fismc.fmu import BlockComponent, CoSimFmu, FmuError, TableComponent, cosimulate, fmu_block
from fismc.systems import SimulationError, simulate

VERSIONS = ["2.0", "3.0"]

#: The feedthrough model's variables as a Modelica tool might name them; "body.x" becomes
#: "body_x", which "y_d" already is: the second gets a suffix.
RENAMES = {"u_c": "Input.TLiquid", "u_d": "der(Input.flow)", "k": "'mode k'", "b": "with space",
           "y_c": "Output.y[1]", "y_d": "body_x", "x": "body.x", "der(x)": "der(body.x)",
           "p": "gain.k"}  # fmt: skip
SIGNALS = {"Input.TLiquid": "Input_TLiquid", "der(Input.flow)": "der(Input_flow)",
           "Output.y[1]": "Output_y[1]", "body.x": "body_x_2", "der(body.x)": "der(body_x)",
           "gain.k": "gain_k"}  # fmt: skip


def modelica(fmus, version):
    return fmus("feedthrough", version, model_name="Modelica.Blocks.Math.Add", renames=RENAMES)


def _feed(t):
    """Input.TLiquid, der(Input.flow), 'mode k', with space: the discrete ones step."""
    t = np.asarray(t, dtype=float)
    return np.array([np.sin(t), np.floor(2 * t + 1e-9) / 2, np.floor(t + 1e-9), 0.0 * t])


@pytest.mark.parametrize("version", VERSIONS)
def test_a_modelica_library_fmu_comes_in_as_model_exchange_with_its_own_names(fmus, version):
    path = modelica(fmus, version)
    block = fmu_block(path, kind="me", outputs=["Output.y[1]", "body_x", "body.x"])
    assert block.name == "Modelica_Blocks_Math_Add"
    assert block.input_labels == ["Input_TLiquid", "der(Input_flow)", "'mode k'", "with space"]
    assert block.output_labels == ["Output_y[1]", "body_x", "body_x_2"]
    assert block.state_labels == ["body_x_2"]
    # the signals and the state renamed (der(body.x) and gain.k are no signals of it)
    assert block.fmu_names == {
        k: v for k, v in SIGNALS.items() if k not in ("gain.k", "der(body.x)")
    }
    assert "FMU names: 'Input.TLiquid' -> 'Input_TLiquid'" in repr(block)
    r = simulate(block, 2.0, x0=block.x0, inputs=_feed, dt=0.01, t_out=0.01)
    # y = 2 u_c, y_d = u_d + k held from each input event, x = integral of u_d (held)
    t = r.time
    u_c, u_d, k, _ = _feed(t)
    np.testing.assert_allclose(r.outputs[0], 2.0 * u_c, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(r.outputs[1], u_d + k)
    rows = [(0.0, *_feed(0.0))]
    for s in (0.5, 1.0, 1.5, 2.0):
        rows += [(s, *_feed(s - 1e-6)), (s, *_feed(s))]
    names = ["time", "Input.TLiquid", "der(Input.flow)", "'mode k'", "with space"]
    types = list(zip(names, (float, float, float, np.int32, bool), strict=True))
    table = np.array([(a, b, c, int(d), bool(e)) for a, b, c, d, e in rows], dtype=types)
    theirs = fmpy.simulate_fmu(str(path), fmi_type="ModelExchange", stop_time=2.0,
                               output_interval=0.01, input=table, output=["body_x"])  # fmt: skip
    at = np.searchsorted(theirs["time"], t + 1e-9, side="right") - 1  # after an event
    np.testing.assert_array_equal(r.outputs[1][1:], theirs["body_x"][at][1:])


def test_a_python_control_block_feeds_a_dotted_input_by_its_signal_name(fmus):
    block = fmu_block(modelica(fmus, "2.0"), kind="me", inputs=["Input.TLiquid"],
                      outputs=["Output.y[1]"])  # fmt: skip
    source = ct.nlsys(None, lambda t, x, u, p: [np.cos(t)], inputs=0, outputs=["Input_TLiquid"],
                      name="source")  # fmt: skip
    loop = ct.interconnect([source, block], inputs=[], outputs=["Output_y[1]"])
    r = simulate(loop, 1.0, x0=block.x0, dt=0.01)
    np.testing.assert_allclose(r.outputs[0], 2.0 * np.cos(r.time), rtol=0, atol=1e-15)


@pytest.mark.parametrize("version", VERSIONS)
def test_a_dotted_co_simulation_input_is_fed_by_name_as_fmpy_runs_it(fmus, version):
    path = modelica(fmus, version)
    source = ct.nlsys(None, lambda t, x, u, p: [np.sin(t) + 1.0], inputs=0,
                      outputs=["Input_TLiquid"], name="source")  # fmt: skip
    with CoSimFmu(path, inputs=["Input_TLiquid"], outputs=["Output.y[1]"]) as fmu:
        assert fmu.input_labels == ["Input_TLiquid"] and fmu.output_labels == ["Output_y[1]"]
        assert "'Input.TLiquid' -> 'Input_TLiquid'" in repr(fmu)
        r = cosimulate([BlockComponent(source), fmu], 1.0, 0.1)
    y = r.outputs[r.output_labels.index("Output_y[1]")]
    np.testing.assert_allclose(y, 2.0 * (np.sin(r.time) + 1.0), rtol=1e-14)
    with pytest.raises(FmuError, match="no variable named 'Input.Nothing'"):
        CoSimFmu(path, inputs=["Input.Nothing"])


# -- start values ---------------------------------------------------------------------------


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("kind", ["me", "cs"])
def test_discrete_inputs_start_at_the_descriptions_start_values(fmus, version, kind):
    """mode (an enumeration 1..3) starts at 1, gain at 2.5, on at true: x = 2.5 t, as fmpy
    runs it; the zero a block would set without them is refused by the FMU."""
    path = fmus("modes", version)
    theirs = fmpy.simulate_fmu(str(path), fmi_type="ModelExchange" if kind == "me" else
                               "CoSimulation", stop_time=1.0, output_interval=0.1,
                               output=["x"])  # fmt: skip
    if kind == "me":
        block = fmu_block(path, kind="me")
        np.testing.assert_array_equal(block.u0, [2.5, 1.0, 1.0])
        r = simulate(block, 1.0, x0=block.x0, dt=0.01)
        x = r.outputs[block.output_labels.index("x")]
    else:
        with CoSimFmu(path, inputs=[]) as fmu:
            r = cosimulate([fmu], 1.0, 0.1)
        x = r.outputs[r.output_labels.index("x")]
    np.testing.assert_allclose(x, 2.5 * r.time, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(theirs["x"], 2.5 * theirs["time"], rtol=1e-9, atol=1e-12)


def test_a_start_value_given_by_the_user_wins_and_an_illegal_input_is_named(fmus):
    path = fmus("modes", "3.0", starts={"mode": 2})
    block = fmu_block(path, kind="me")
    r = simulate(block, 1.0, x0=block.x0, dt=0.01)
    np.testing.assert_allclose(r.outputs[block.output_labels.index("x")][-1], 5.0, rtol=1e-12)
    with pytest.raises(Exception, match=r"fmi3SetInt32 failed for 'mode'"):
        simulate(block, 1.0, x0=block.x0, inputs=[2.5, 0.0, 1.0], dt=0.01)


# -- events that cannot be simulated, values that are not numbers -------------------------


@pytest.mark.parametrize("version", VERSIONS)
def test_a_chattering_indicator_stops_the_run_with_a_message_keeping_the_samples(fmus, version):
    block = fmu_block(fmus("chatter", version), kind="me")
    message = r"chatter_?\w* chatters or its events accumulate \(Zeno\) at t = 1(\.0\d*)? s: "
    with pytest.raises(SimulationError, match=message + r"50 events \(indicator 0\)") as caught:
        simulate(block, 3.0, x0=block.x0, dt=0.01)  # was: no end, 1e-10 s an event
    r = caught.value.response
    assert r.time[-1] == pytest.approx(1.0, abs=0.011) and r.time[0] == 0.0
    np.testing.assert_allclose(r.outputs[0], 1.0 - r.time, atol=1e-9)  # x = 1 - t to there
    assert 50 <= len(r.events) <= 60 and {e.kind for e in r.events} == {"state"}


@pytest.mark.parametrize("version", VERSIONS)
def test_a_zeno_ball_is_stopped_where_its_bounces_accumulate_not_below_the_floor(fmus, version):
    """e = 0.5 and no rest: the bounces accumulate at t* = sqrt(2 h0 / g) (1 + 2e / (1 - e))
    = 1.35457 s, as fmpy's CVode keeps the ball at 0; ours stops there, h >= 0 to the end."""
    block = fmu_block(fmus("bouncing_ball", version), kind="me", start_values={"v_min": 0.0})
    with pytest.raises(SimulationError, match="accumulate") as caught:
        simulate(block, 3.0, x0=block.x0, dt=0.01, t_out=0.001)
    t_star = np.sqrt(2 / 9.81) * (1 + 2 * 0.5 / (1 - 0.5))
    assert caught.value.time == pytest.approx(t_star, abs=1e-6)
    h = caught.value.response.outputs[0]
    assert h.min() > -1e-9


@pytest.mark.parametrize(
    ("parameter", "message"),
    [("nan_at", r"event indicator 0 is nan at t = 0\.5"),
     ("nan_derivative_at", r"gave the derivative of x = nan at t = 0\.5"),
     ("nan_output_at", r"gave output y = nan at t = 0\.5")],
)  # fmt: skip
def test_a_nan_indicator_derivative_or_output_is_an_error_naming_it(fmus, parameter, message):
    block = fmu_block(fmus("chatter", "2.0"), kind="me", start_values={parameter: 0.5})
    with pytest.raises(SimulationError, match=message) as caught:
        simulate(block, 0.9, x0=block.x0, dt=0.01, t_out=0.1)
    assert caught.value.time == pytest.approx(0.5, abs=0.011)
    r = caught.value.response  # the samples up to the last before it, the state x = 1 - t
    np.testing.assert_allclose(r.time, [0.0, 0.1, 0.2, 0.3, 0.4], atol=1e-12)
    np.testing.assert_allclose(r.states[0], 1.0 - r.time, atol=1e-12)


# -- tables from other tools -----------------------------------------------------------------
def _rows(*rows, names=("time", "u", "p")):
    return np.array(list(rows), dtype=[(n, object if n == "s" else float) for n in names])


@pytest.mark.parametrize(
    ("rows", "message"),
    [
        (_rows((0.0, 1.0, 2.0), (1.0, np.nan, 2.0)), r"signal 'u' is nan in row 1 \(1 s\)"),
        (_rows((0.0, 1.0, np.inf)), r"signal 'p' is inf in row 0 \(0 s\)"),
        (_rows((0.0, 1.0, 2.0), (np.nan, 1.0, 2.0)), "the times must be finite"),
        (_rows((0.0, 1.0, 2.0), (2.0, 1.0, 2.0), (1.0, 1.0, 2.0)),
         r"must not decrease; row 2 \(1 s\) comes after 2 s"),
        (_rows((0.0, "abc"), names=("time", "s")), "signal 's' is not numbers"),
        (np.zeros(3), "structured array: time, then at least one signal"),
    ],
)  # fmt: skip
def test_a_table_with_a_value_that_is_not_a_finite_number_is_refused_by_name(rows, message):
    with pytest.raises(ValueError, match=message):
        TableComponent(rows)


def test_a_table_refuses_a_time_or_step_that_is_not_finite_and_positive():
    table = TableComponent(_rows((0.0, 1.0, 2.0), (1.0, 3.0, 2.0)), hold=["p"])
    for t0 in (np.nan, np.inf):
        with pytest.raises(ValueError, match=f"the time of table must be finite, got {t0}"):
            table.reset(t0)
    for h in (-0.1, 0.0, np.nan):
        with pytest.raises(ValueError, match=r"communication step of table must be finite and > 0"):
            table.do_step(0.0, h)
    table.reset(0.0)
    table.do_step(0.0, 0.25)
    np.testing.assert_array_equal(table.outputs(), [1.5, 2.0])  # u interpolated, p held

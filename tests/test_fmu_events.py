"""FMUs from other tools: events, signals of every type, FMI 3.0 arrays, stops.

The FMUs are our own small C models (``tests/fmus/hybrid``), built here for FMI 2.0 and
3.0, Model Exchange and Co-Simulation, and checked against the analytic answer and
against ``fmpy.simulate_fmu`` (CVode with root finding for Model Exchange; the same
binary's own steps for Co-Simulation).
"""

import math
import pickle

import control as ct
import fmpy
import numpy as np
import pytest
from scipy.linalg import expm

from fismc.fmu import CoSimFmu, FmuError, TableComponent, cosimulate, fmu_block
from fismc.fmu.model_exchange import MAX_EVENT_ITERATIONS
from fismc.systems import interconnect, simulate
from fismc.systems.hybrid import EVENT_TOLERANCE

VERSIONS = ["2.0", "3.0"]
G, E, V_MIN = 9.81, 0.5, 0.1  # the bouncing ball's parameters (bouncing_ball.c)


def _bounces(h0=1.0):
    """The analytic bounce times and speeds after them, to the one slower than V_MIN."""
    t, v = math.sqrt(2 * h0 / G), E * math.sqrt(2 * G * h0)
    times, speeds = [t], [v]
    while v >= V_MIN:
        t, v = t + 2 * v / G, E * v
        times.append(t)
        speeds.append(v)
    return np.array(times), np.array(speeds)


def _height(t, h0=1.0):
    """The analytic height at times ``t`` (before the ball rests)."""
    times, speeds = _bounces(h0)
    out = np.empty_like(t)
    for i, s in enumerate(t):
        k = np.searchsorted(times, s, side="right")  # bounces before s
        if k == 0:
            out[i] = h0 - G / 2 * s**2
        else:
            d = s - times[k - 1]
            out[i] = speeds[k - 1] * d - G / 2 * d**2
    return out


def _fmpy_at(result, times):
    """fmpy's rows at ``times`` (after the event, where it records one there twice)."""
    i = np.searchsorted(result["time"], np.asarray(times) + 1e-9, side="right") - 1
    np.testing.assert_allclose(result["time"][i], times, atol=1e-9)
    return result[i]


# -- state events and step events: the bouncing ball -----------------------------------------
@pytest.mark.parametrize("version", VERSIONS)
def test_a_bouncing_ball_bounces_where_the_analytic_ball_does(fmus, version):
    ball = fmu_block(fmus("bouncing_ball", version), kind="me")
    assert ball.state_labels == ["h", "v"] and ball.output_labels == [
        "h",
        "v",
        "bounces",
        "resting",
    ]
    r = simulate(ball, 2.0, x0=ball.x0, dt=0.01, t_out=0.01)
    times, speeds = _bounces()
    kinds = [e.kind for e in r.events]
    assert kinds == ["state"] * len(times) + ["step"]
    assert all(e.indicator == 0 and e.block == "bouncing_ball" for e in r.events[:-1])
    # between bounces the flight is a parabola, which RK4 follows exactly; the bisection
    # locates each bounce to EVENT_TOLERANCE late at most, and a bounce late by d leaves
    # the ball faster by e g d, so the next comes (1 + 2e) d = 2 d late: the k-th bounce
    # (from 0) is within (2^(k+1) - 1) EVENT_TOLERANCE
    located = np.array([e.time for e in r.events[:-1]])
    bound = (2.0 ** np.arange(1, times.size + 1) - 1) * EVENT_TOLERANCE
    assert np.all(np.abs(located - times) <= bound + 1e-13)
    # the last bounce is slower than v_min: the ball rests at the next step's end
    rest = r.events[-1].time
    assert times[-1] < rest <= times[-1] + 0.01 + 1e-12
    flying = r.time < times[-1]
    # heights: off by at most |v| <= sqrt(2 g h0) = 4.43 m/s times the events' error
    np.testing.assert_allclose(r.outputs[0, flying], _height(r.time[flying]), rtol=0,
                               atol=4.5 * bound[-1])  # fmt: skip
    after = r.time > rest
    np.testing.assert_array_equal(r.outputs[:2, after], 0.0)
    np.testing.assert_array_equal(r.outputs[2, after], len(times))
    np.testing.assert_array_equal(r.outputs[3], r.time >= rest)
    assert np.all(r.outputs[2, flying] == np.searchsorted(times, r.time[flying], side="right"))


@pytest.mark.parametrize("version", VERSIONS)
def test_the_bouncing_ball_matches_fmpy_and_cvode(fmus, version):
    path = fmus("bouncing_ball", version)
    ball = fmu_block(path, kind="me")
    r = simulate(ball, 2.0, x0=ball.x0, dt=0.01, t_out=0.01)
    rtol = 1e-10
    cvode = fmpy.simulate_fmu(str(path), fmi_type="ModelExchange", stop_time=2.0,
                              output_interval=0.01, relative_tolerance=rtol)  # fmt: skip
    f = _fmpy_at(cvode, r.time)
    # CVode's error follows its tolerance (2e-3 m at its default, 4e-8 at 1e-8, 5e-10 at
    # 1e-10: its own error, ours is at the analytic answer's, test above): 100 rtol
    np.testing.assert_allclose(r.outputs[0], f["h"], rtol=0, atol=100 * rtol * 1.0)
    np.testing.assert_allclose(r.outputs[1], f["v"], rtol=0, atol=100 * rtol * 4.43)
    np.testing.assert_array_equal(r.outputs[2], f["bounces"])
    np.testing.assert_array_equal(r.outputs[3], f["resting"])


def test_a_ball_in_a_loop_of_python_control_blocks(fmus):
    """The FMU's events inside an interconnection: a python-control block integrates h."""
    ball = fmu_block(fmus("bouncing_ball", "2.0"), kind="me", name="ball")
    area = ct.nlsys(lambda t, x, u, p: [u[0]], lambda t, x, u, p: x, inputs=["h"],
                    outputs=["area"], states=1, name="integral")  # fmt: skip
    loop = ct.interconnect([ball, area], inputs=0, outputs=["h", "area"], check_unused=False)
    T = 1.0  # before the ball rests
    r = simulate(loop, T, x0=np.r_[ball.x0, 0.0], dt=0.01, t_out=0.01)
    times, speeds = _bounces()
    # the integral of the analytic parabolas: RK4 is exact for the cubic between events
    edges = np.r_[0.0, times[times < T], T]
    exact = 1.0 * times[0] - G / 6 * times[0] ** 3
    for k in range(1, edges.size - 1):
        d = edges[k + 1] - edges[k]
        exact += speeds[k - 1] * d**2 / 2 - G / 6 * d**3
    assert r.outputs[1, -1] == pytest.approx(exact, abs=1e-9)
    assert [e.block for e in r.events] == ["ball"] * int(np.sum(times < T))


def test_a_ball_in_a_sampled_data_loop(fmus):
    """A discrete block at 0.1 s holds the height it sampled: the ball's events between."""
    ball = fmu_block(fmus("bouncing_ball", "3.0"), kind="me", name="ball")
    sampler = ct.nlsys(lambda t, x, u, p: [u[0]], lambda t, x, u, p: x, inputs=["h"],
                       outputs=["held"], states=1, dt=0.1, name="sampler")  # fmt: skip
    loop = interconnect([ball, sampler], inputs=0, outputs=["h", "held"], check_unused=False)
    r = simulate(loop, 1.0, x0=np.r_[ball.x0, 1.0], dt=0.01, t_out=0.1)
    # held(t_k) = h(t_(k-1)): the sampler's state moves to the height at each sample
    np.testing.assert_allclose(r.outputs[1, 1:], _height(r.time[:-1]), rtol=0, atol=1e-9)
    assert [e.kind for e in r.events] == ["state", "state"]  # 0.45 and 0.90 s


def test_a_second_run_starts_the_fmu_afresh_and_the_block_pickles(fmus):
    ball = fmu_block(fmus("bouncing_ball", "3.0"), kind="me", start_values={"e": 0.6})
    first = simulate(ball, 1.5, x0=ball.x0, dt=0.01)
    again = simulate(ball, 1.5, x0=ball.x0, dt=0.01)
    np.testing.assert_array_equal(first.outputs, again.outputs)
    clone = pickle.loads(pickle.dumps(ball))
    np.testing.assert_array_equal(simulate(clone, 1.5, x0=clone.x0, dt=0.01).outputs,
                                  first.outputs)  # fmt: skip
    assert first.events[1].time - first.events[0].time == pytest.approx(
        2 * 0.6 * math.sqrt(2 * G) / G, abs=1e-9
    )


def test_events_need_a_solver_that_finds_them_and_a_loop_that_settles(fmus, monkeypatch):
    ball = fmu_block(fmus("bouncing_ball", "2.0"), kind="me")
    with pytest.raises(ValueError, match=r"ivp_method must be one of \('BDF', 'Radau'.*'Euler'"):
        simulate(ball, 1.0, x0=ball.x0, method="ivp", ivp_method="Euler")
    with pytest.raises(ValueError, match="solve_ivp_kwargs do not apply to a loop with FMU"):
        simulate(ball, 1.0, x0=ball.x0, method="ivp", solve_ivp_kwargs={"first_step": 1e-3})
    sampler = ct.nlsys(None, lambda t, x, u, p: u, inputs=["h"], outputs=["held"], dt=0.1)
    loop = interconnect([ball, sampler], inputs=0, outputs=["held"], check_unused=False)
    with pytest.raises(
        ValueError,
        match=r"sampled-data loop with FMU events \(bouncing_ball\) "
        r'runs with method="rk4" or "euler", not "ivp"',
    ):
        simulate(loop, 1.0, x0=ball.x0, method="ivp")
    fmu = ball.fmu_events.fmu
    monkeypatch.setattr(fmu, "newDiscreteStates", lambda: (True, False, False, False, False, 0.0))
    with pytest.raises(Exception, match=f"fmi2NewDiscreteStates asks for new discrete states "
                                        f"{MAX_EVENT_ITERATIONS} times") as info:  # fmt: skip
        simulate(ball, 1.0, x0=ball.x0, dt=0.01)
    assert "does not settle" in str(info.value)


# -- time events and stop requests: the stair ------------------------------------------------
@pytest.mark.parametrize("version", VERSIONS)
def test_a_stair_steps_at_its_time_events_and_stops_where_it_asks(fmus, version):
    stair = fmu_block(fmus("stair", version), kind="me")
    r = simulate(stair, 12.0, dt=0.05, t_out=0.05)
    assert r.success and r.message == "stair asked to stop at t = 9 s"
    assert r.time[-1] == 9.0
    # counter = floor(t) + 1, and at 9 s the stop comes instead of the tenth step
    np.testing.assert_array_equal(r.outputs[0], np.minimum(np.floor(r.time + 1e-9) + 1, 9))
    assert [(e.time, e.kind) for e in r.events] == [
        *((float(k), "time") for k in range(1, 10)), (9.0, "stop")]  # fmt: skip
    f = _fmpy_at(fmpy.simulate_fmu(str(fmus("stair", version)), fmi_type="ModelExchange",
                                   stop_time=12.0, output_interval=0.05), r.time)  # fmt: skip
    np.testing.assert_array_equal(r.outputs[0], f["counter"])


@pytest.mark.parametrize("version", VERSIONS)
def test_a_co_simulation_stop_request_ends_the_run_at_the_fmus_time(fmus, version):
    path = fmus("stair", version)
    with CoSimFmu(path) as stair:
        r = cosimulate([stair], 12.0, 0.3)
    function = "terminateSimulation from fmi3DoStep" if version == "3.0" else "fmi2DoStep"
    assert r.success and f"stair asked to stop at t = 9 s ({function}" in r.message
    assert r.time[-1] == pytest.approx(9.0, abs=1e-9) and r.outputs[0, -1] == 9
    assert np.all(np.diff(r.time[:-1]) == pytest.approx(0.3))
    f = fmpy.simulate_fmu(str(path), fmi_type="CoSimulation", stop_time=12.0, output_interval=0.3)
    assert f["time"][-1] == pytest.approx(9.0, abs=1e-9)
    np.testing.assert_array_equal(r.outputs[0], f["counter"][: r.time.size])


def test_a_discard_without_a_stop_fails_the_run_and_names_the_function(fmus, monkeypatch):
    from fmpy.fmi1 import FMICallException

    with CoSimFmu(fmus("stair", "2.0")) as stair:

        def discard(currentCommunicationPoint, communicationStepSize):
            raise FMICallException(function="fmi2DoStep", status=2)

        monkeypatch.setattr(stair._fmu, "doStep", discard)
        r = cosimulate([stair], 1.0, 0.1)
    assert not r.success and "discarded the step from t = 0 s (fmi2DoStep" in r.message


# -- signals of every type, discrete inputs, parameters during a run -------------------------
def _feed(t):
    """u_c, u_d, k, b: u_d and k step on the steps of dt = 0.01 s, b after 1 s."""
    t = np.asarray(t, dtype=float)
    return np.array(
        [np.sin(t), np.floor(2 * t + 1e-9) / 2, 0.9 * np.floor(t + 1e-9), 0.6 * (t > 1.005)]
    )


@pytest.mark.parametrize("version", VERSIONS)
def test_discrete_integer_and_boolean_signals_in_model_exchange(fmus, version):
    path = fmus("feedthrough", version)
    block = fmu_block(path, kind="me", outputs=["y_c", "y_d", "x", "y_k", "y_b", "twice_x", "p"])
    assert block.input_labels == ["u_c", "u_d", "k", "b"]
    r = simulate(block, 2.0, x0=block.x0, inputs=lambda t: _feed(t), dt=0.01, t_out=0.01)
    t = r.time
    u_c, u_d, k, b = _feed(t)
    k = np.rint(k)  # 0.9 floor(t) rounds to floor(t)
    np.testing.assert_allclose(r.outputs[0], 2.0 * u_c, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(r.outputs[1], u_d + k)  # held from the input event on
    x = np.array([np.sum(np.floor(2 * np.arange(0, s - 1e-9, 0.01) + 1e-9) / 2) * 0.01 for s in t])
    np.testing.assert_allclose(r.outputs[2], x, rtol=0, atol=1e-12)  # der(x) = u_d, held
    np.testing.assert_array_equal(r.outputs[3], 2 * k)
    np.testing.assert_array_equal(r.outputs[4], b <= 0.5)  # y_b = not b, b true above 0.5
    np.testing.assert_allclose(r.outputs[5], 2 * r.outputs[2], rtol=0, atol=0)
    np.testing.assert_array_equal(r.outputs[6], 2.0)
    # u_d steps at 0.5, 1, 1.5, 2 s, k at 1 and 2 s, b at the first step after 1.005 s
    changes = [0.5, 1.0, 1.01, 1.5, 2.0]
    np.testing.assert_allclose([e.time for e in r.events], changes, rtol=0, atol=1e-12)
    assert {e.kind for e in r.events} == {"input"}
    # fmpy sets the same discrete inputs at the same instants from a table with steps
    rows = [(0.0, *_feed(0.0))]
    for s in changes:
        rows += [(s, *_feed(s - 1e-6)), (s, *_feed(s))]
    table = np.array([(t, c, d, np.rint(k), b > 0.5) for t, c, d, k, b in rows],
                     dtype=[("time", float), ("u_c", float), ("u_d", float), ("k", np.int32),
                            ("b", bool)])  # fmt: skip
    f = _fmpy_at(fmpy.simulate_fmu(str(path), fmi_type="ModelExchange", stop_time=2.0,
                                   output_interval=0.01, input=table, relative_tolerance=1e-10,
                                   output=["y_d", "y_k", "y_b"]), t)  # fmt: skip
    for label in ("y_d", "y_k", "y_b"):
        np.testing.assert_array_equal(r.outputs[block.output_labels.index(label)], f[label])
    # x is checked against its analytic integral above, not against fmpy's: fmpy 0.3.26's
    # x lags it by up to 0.02 after the input events (0.3.32's agrees to 1e-8)


def test_signals_are_rounded_thresholded_and_range_checked(fmus):
    block = fmu_block(fmus("feedthrough", "3.0"), kind="me")
    r = simulate(block, 0.05, x0=block.x0, inputs=[0.0, 0.0, 2.6, 0.4], dt=0.01)
    assert r.outputs[3, -1] == 6 and r.outputs[4, -1] == 1.0  # k = 3, b false
    with pytest.raises(
        Exception, match=r"k is an Int32 signal in \[-2147483648, 2147483647\]; got 1e\+10"
    ):
        simulate(block, 0.05, x0=block.x0, inputs=[0.0, 0.0, 1e10, 0.0], dt=0.01)


@pytest.mark.parametrize("version", VERSIONS)
def test_a_tunable_parameter_changes_during_a_co_simulation_from_an_input_table(fmus, version):
    path = fmus("feedthrough", version)
    columns = [("time", float), ("u_c", float), ("u_d", float), ("p", float)]
    table = np.array([(0.0, 1.0, 0.5, 2.0), (1.0, 2.0, 0.5, 2.0), (1.0, 2.0, 0.5, 5.0),
                      (2.0, 3.0, 1.5, 5.0)], dtype=columns)  # fmt: skip
    with CoSimFmu(path, inputs=["u_c", "u_d", "p"], outputs=["y_c", "x", "twice_x"]) as fmu:
        assert fmu.held_inputs == ["u_d", "p"]
        r = cosimulate([TableComponent(table, hold=fmu.held_inputs), fmu], 2.0, 0.1)
    t = r.time
    u_c = np.interp(t, [0.0, 1.0, 2.0], [1.0, 2.0, 3.0])
    p = np.where(t < 1.0 - 1e-9, 2.0, 5.0)
    np.testing.assert_allclose(r.outputs[r.output_labels.index("y_c")], p * u_c, rtol=1e-14)
    x = r.outputs[r.output_labels.index("x")]
    np.testing.assert_allclose(x, 0.5 * t, rtol=0, atol=1e-12)  # u_d held at 0.5 to the end
    np.testing.assert_allclose(r.outputs[r.output_labels.index("twice_x")], 2 * x, rtol=0, atol=0)
    f = fmpy.simulate_fmu(str(path), fmi_type="CoSimulation", stop_time=2.0, output_interval=0.1,
                          input=table, output=["y_c", "x"])  # fmt: skip
    np.testing.assert_allclose(x, f["x"], rtol=1e-14, atol=1e-15)
    # fmpy reads y_c after the step, before the next inputs: ours of one point before
    np.testing.assert_allclose(f["y_c"][1:], r.outputs[r.output_labels.index("y_c")][:-1],
                               rtol=1e-14)  # fmt: skip


def test_string_signals_and_fixed_parameters_are_refused_by_name(fmus):
    label = ("label", 12, "String", "input", "discrete", "a", {})
    path = fmus("feedthrough", "2.0", extra_variables=[label])
    for kind in ("me", "cs"):
        with pytest.raises(FmuError, match=r"label is a String input; only Real, Float, "
                                           r"Integer.*inputs=\[\.\.\.\]"):  # fmt: skip
            fmu_block(path, kind=kind)
    block = fmu_block(path, kind="me", inputs=["u_c", "u_d", "k", "b"])
    assert "label" not in block.input_labels
    with pytest.raises(FmuError, match="v_min cannot change during a run"):
        CoSimFmu(fmus("bouncing_ball", "2.0"), inputs=["v_min"])
    with pytest.raises(FmuError, match="no variable named 'nothing'"):
        fmu_block(path, kind="me", outputs=["nothing"], inputs=["u_c"])


# -- FMI 3.0 arrays ----------------------------------------------------------------------------
A = np.array([[-1, 0.5, 0], [0, -2, 1], [0.2, 0, -3]])
B = np.array([[1, 0], [0, 2], [0.5, -1]])
C = np.array([[1, 0, 0], [0, 1, 1]])
X0 = np.array([1, -0.5, 0.25])


def _state_space(t, u, c=C):
    """x(t) = e^{At} x0 + A^-1 (e^{At} - I) B u for a constant u; y = c x."""
    return np.array([c @ (expm(A * s) @ X0 + np.linalg.solve(A, (expm(A * s) - np.eye(3)) @ B @ u))
                     for s in t]).T  # fmt: skip


def test_fmi3_arrays_become_vector_signals_in_model_exchange(fmus):
    path = fmus("state_space", "3.0")
    block = fmu_block(path, kind="me")
    assert block.input_labels == ["u[0]", "u[1]"] and block.output_labels == ["y[0]", "y[1]"]
    assert block.state_labels == ["x[0]", "x[1]", "x[2]"]
    np.testing.assert_array_equal(block.x0, X0)
    u = np.array([1.0, -1.0])
    r = simulate(block, 2.0, x0=block.x0, inputs=u, dt=0.01, t_out=0.1)
    # RK4's global error at dt = 0.01 s on eigenvalues up to 3 1/s: (3 dt)^4 / 120 per unit
    # time, times the 2 s: 1.4e-9 of the state's size (about 1)
    np.testing.assert_allclose(r.outputs, _state_space(r.time, u), rtol=0, atol=1.4e-9)
    table = np.array([(0.0, u), (2.0, u)], dtype=[("time", float), ("u", float, (2,))])
    f = fmpy.simulate_fmu(str(path), fmi_type="ModelExchange", stop_time=2.0, output_interval=0.1,
                          input=table, relative_tolerance=1e-10)  # fmt: skip
    np.testing.assert_allclose(r.outputs.T, f["y"], rtol=0, atol=1e-8)


def test_fmi3_arrays_in_co_simulation_and_as_start_values(fmus):
    path = fmus("state_space", "3.0")
    u = np.array([0.5, 2.0])
    one = ct.nlsys(None, lambda t, x, v, p: u, inputs=0, outputs=["u[0]", "u[1]"], name="u")
    from fismc.fmu import BlockComponent

    with CoSimFmu(path, start_values={"C": np.eye(2, 3)}, outputs=["y", "x"]) as fmu:
        assert fmu.output_labels == ["y[0]", "y[1]", "x[0]", "x[1]", "x[2]"]
        r = cosimulate([BlockComponent(one), fmu], 1.0, 0.1)
    # C = the first two rows of I: y = x[0:2]
    np.testing.assert_array_equal(r.outputs[2:4], r.outputs[4:6])
    # the FMU's own RK4 substeps of 1 ms: (3 ms)^4 / 120 per unit time, below 1e-12
    np.testing.assert_allclose(r.outputs[2:4], _state_space(r.time, u, np.eye(2, 3)), rtol=0,
                               atol=1e-12)  # fmt: skip
    with pytest.raises(FmuError, match="the start value of A needs 9 entries, got 4"):
        fmu_block(path, kind="me", start_values={"A": np.eye(2)})


@pytest.mark.parametrize(
    ("version", "function"),
    [("2.0", "fmi2GetDerivatives"), ("3.0", "fmi3GetContinuousStateDerivatives")],
)
def test_a_failing_call_names_the_versions_own_function(fmus, monkeypatch, version, function):
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Model
    from fmpy.fmi3 import FMU3Model

    def refuse(self, dx, nx):
        raise FMICallException(function=function, status=3)

    cls, name = ((FMU3Model, "getContinuousStateDerivatives") if version == "3.0"
                 else (FMU2Model, "getDerivatives"))  # fmt: skip
    monkeypatch.setattr(cls, name, refuse)
    ball = fmu_block(fmus("bouncing_ball", version), kind="me")
    with pytest.raises(
        FmuError, match=f"bouncing_ball_fmi{version[0]}_mecs.fmu: {function} failed"
    ):
        ball.dynamics(0.0, ball.x0, [])


def test_scheduled_execution_is_named_as_unsupported(fmus):
    path = fmus("stair", "3.0", kinds=("se",))
    for kind in ("auto", "cs"):
        with pytest.raises(FmuError, match="only Scheduled Execution .* fismc does not support"):
            fmu_block(path, kind=kind)


# -- a cascade: one FMU's event changes another's discrete input at the same instant -------
@pytest.mark.parametrize("method", ["rk4", "ivp"])
@pytest.mark.parametrize("stair_first", [True, False])
def test_an_event_in_one_fmu_reaches_the_next_fmus_discrete_inputs_at_that_instant(
    fmus, method, stair_first
):
    """stair.counter = floor(t) + 1 feeds the feedthrough's discrete u_d (der(x) = u_d)
    and k (y_k = 2 k): each time event of the stair is an input event of the feedthrough
    at the same time, whichever comes first in the loop, so x(5) = 1 + 2 + 3 + 4 + 5 = 15
    exactly (a step late would lose dt at each of the four steps)."""
    stair = fmu_block(fmus("stair", "3.0"), kind="me", name="stair")
    feed = fmu_block(fmus("feedthrough", "2.0"), kind="me", name="feed")
    blocks = [stair, feed] if stair_first else [feed, stair]
    loop = ct.interconnect(blocks, connections=[["feed.u_d", "stair.counter"],
                                                ["feed.k", "stair.counter"]],
                           inplist=["feed.u_c", "feed.b"], outlist=["feed.x", "feed.y_k"],
                           outputs=["x", "y_k"], check_unused=False)  # fmt: skip
    r = simulate(loop, 5.0, x0=feed.x0, inputs=[0.0, 0.0], dt=0.05, t_out=0.05,
                 method=method, ivp_method="RK45", ivp_rtol=1e-12, ivp_atol=1e-12)  # fmt: skip
    np.testing.assert_allclose(r.outputs[0, -1], 15.0, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(r.outputs[1], 2 * (np.floor(r.time + 1e-9) + 1))
    for k in range(1, 6):
        at = [(e.block, e.kind) for e in r.events if e.time == float(k)]
        assert ("stair", "time") in at and ("feed", "input") in at

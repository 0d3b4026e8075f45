"""The fixed-step simulator, python-control's solver on the same blocks, and discretize."""

import control as ct
import numpy as np
import pytest

from fismc.systems import SimulationError, SolverOptions, discretize, simulate

from .bounds import ivp_tolerance


def pendulum():
    def f(t, x, u, p):
        return [x[1], -p["g"] * np.sin(x[0]) - 0.3 * x[1] + 0.2 * np.sin(t) + u[0]]

    return ct.nlsys(
        f,
        None,
        states=["q", "dq"],
        inputs=["u"],
        outputs=["q", "dq"],
        params={"g": 9.81},
        name="pendulum",
    )


def test_rk4_agrees_with_input_output_response_on_a_smooth_system():
    sys = pendulum()
    rk4 = simulate(sys, 10.0, x0=[1.0, 0.0], dt=0.001)
    ivp = simulate(sys, 10.0, x0=[1.0, 0.0], method="ivp", dt=0.01)
    ref = ct.input_output_response(
        sys, rk4.time, 0.0, [1.0, 0.0], solve_ivp_kwargs={"rtol": 1e-11, "atol": 1e-12}
    )
    np.testing.assert_allclose(rk4.outputs, ref.outputs, atol=1e-9)  # RK4: O(dt^4)
    np.testing.assert_allclose(ivp.outputs, ref.outputs, atol=1e-3)  # RK45 at its rtol
    assert isinstance(rk4, ct.TimeResponseData) and rk4.output_labels == ["q", "dq"]


def test_euler_converges_at_first_order():
    sys = pendulum()
    exact = simulate(sys, 2.0, x0=[1.0, 0.0], dt=1e-4).outputs[0, -1]
    errors = [
        abs(simulate(sys, 2.0, x0=[1.0, 0.0], method="euler", dt=dt).outputs[0, -1] - exact)
        for dt in (0.01, 0.005)
    ]
    assert errors[0] / errors[1] == pytest.approx(2.0, rel=0.1)


def test_params_reach_the_blocks():
    slow = simulate(pendulum(), 1.0, x0=[1.0, 0.0], params={"g": 1.0}, dt=0.01)
    fast = simulate(pendulum(), 1.0, x0=[1.0, 0.0], dt=0.01)
    assert slow.outputs[0, -1] > fast.outputs[0, -1]


def test_discretize_gives_a_discrete_system_python_control_runs():
    sys = pendulum()
    d = discretize(sys, 0.01)
    assert d.isdtime() and d.dt == 0.01
    t = np.arange(0, 200) * 0.01
    resp = ct.input_output_response(d, t, np.zeros_like(t), [1.0, 0.0])
    ours = simulate(sys, t[-1], x0=[1.0, 0.0], dt=0.01, t_out=0.01)
    np.testing.assert_allclose(resp.outputs, ours.outputs, atol=1e-12)


def test_discretize_rejects_a_bad_step():
    with pytest.raises(ValueError, match="dt must be > 0"):
        discretize(pendulum(), 0.0)


def test_divergence_stops_with_time_signal_and_partial_response():
    unstable = ct.nlsys(
        lambda t, x, u, p: x, None, states=["x"], outputs=["x"], inputs=0, name="unstable"
    )
    with pytest.raises(SimulationError, match=r"diverged at t = 6\.9\d* s: state x") as info:
        simulate(unstable, 20.0, x0=[1.0], dt=0.01, bound=1e3)
    err = info.value
    assert err.signal == "x" and err.time == pytest.approx(np.log(1e3), abs=0.02)
    assert err.response.time[-1] < err.time and err.response.outputs.shape[1] == len(
        err.response.time
    )


def test_a_failing_block_stops_with_the_time_and_the_cause():
    def f(t, x, u, p):
        if t > 0.5:
            raise np.linalg.LinAlgError("singular")
        return [1.0]

    sys = ct.nlsys(f, None, states=1, outputs=1, inputs=0)
    with pytest.raises(SimulationError, match="failed at t = 0.5.*LinAlgError: singular") as info:
        simulate(sys, 1.0, dt=0.01)
    assert info.value.response.time[-1] == pytest.approx(0.5)


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (dict(method="rk45"), "method must be one of"),
        (dict(dt=0.0), "dt must be > 0"),
        (dict(t_out=-0.1), "t_out must be > 0"),
        (dict(bound=-1.0), "bound must be > 0"),
    ],
)
def test_bad_solver_options(options, message):
    with pytest.raises(ValueError, match=message):
        SolverOptions(**options)


def test_wrong_initial_state_length():
    with pytest.raises(ValueError, match=r"initial_state \(x0\) must have 2 entries"):
        simulate(pendulum(), 1.0, x0=[0.0])


def test_a_true_algebraic_loop_stops_with_a_simulation_error_at_the_start():
    a = ct.nlsys(None, lambda t, x, u, p: u, inputs=["y"], outputs=["z"], name="a")
    b = ct.nlsys(None, lambda t, x, u, p: u + 1, inputs=["z"], outputs=["y"], name="b")
    with pytest.raises(SimulationError, match="t = 0.0000 s.*[Aa]lgebraic loop") as info:
        simulate(ct.interconnect([a, b], inputs=0, outputs=["y"]), 1.0)
    assert info.value.time == 0.0 and info.value.response.time.size == 0


def test_scalar_gains_given_at_run_time_reach_every_joint():
    from fismc.systems import case

    c = case(5, T=2.0)
    vector = simulate(c, params={"Kp": np.full(6, 8.0), "eps": np.full(6, 0.2), "C1": [3.0] * 6})
    scalar = simulate(c, params={"Kp": 8.0, "eps": 0.2, "C1": 3.0})
    default = simulate(c)
    np.testing.assert_array_equal(scalar.outputs, vector.outputs)
    assert not np.allclose(scalar.outputs, default.outputs)


def test_ivp_runs_a_paper_case_and_agrees_with_fine_rk4():
    # a system without inputs: python-control is handed no input array
    from fismc.systems import case

    c = case(5, T=1.0)
    fine, finer = simulate(c, dt=1e-3), simulate(c, dt=5e-4)
    ivp = simulate(c, method="ivp")
    assert ivp.outputs.shape == finer.outputs.shape == (c.system.noutputs, 11)
    rows = [i for i, lbl in enumerate(ivp.output_labels) if lbl.startswith(("p[", "theta["))]
    # RK4 converges, so the error of the finer run is below its distance to the fine one;
    # that is far below the accuracy asked of solve_ivp (steps of at most dt = 0.05 s)
    reference_error = np.max(np.abs(fine.outputs[rows] - finer.outputs[rows]))
    atol = ivp_tolerance(finer.outputs[rows], 1.0, 0.05)
    assert reference_error < atol / 10
    np.testing.assert_allclose(ivp.outputs[rows], finer.outputs[rows], rtol=0, atol=atol)

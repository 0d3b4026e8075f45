"""`simulate` called as python-control's ``input_output_response`` is called: positional
arguments in its order, its aliases, its broadcasting, its conversions, and a clear
refusal, by name, of what it takes and `simulate` does not."""

import control as ct
import numpy as np
import pytest

from fismc.systems import SimulationError, simulate

from .bounds import EPS, ivp_tolerance
from .test_conformance import chain_blocks, gain_loop, noisy_loop, stable_mimo

T = np.linspace(0.0, 2.0, 41)
IVP = dict(method="ivp", dt=1e-2, ivp_rtol=1e-9, ivp_atol=1e-12)


def _systems():
    """``(name, system, U, X0)`` over the conformance suite's kinds of system."""
    chain = ct.interconnect(chain_blocks(), inputs=[], outputs="y")
    gain = gain_loop("plant")
    noisy = noisy_loop("nlsys")
    return [
        ("mimo lti with feedthrough", stable_mimo(1),
         np.vstack([np.sin(3 * T), np.cos(2 * T) + 0.5]), np.linspace(-1.0, 1.0, 4)),
        ("first-order lag, scalars", ct.ss(-1, 1, 1, 0), 1.0, 0.0),
        ("nonlinear chain", chain, 0.0, np.zeros(chain.nstates)),
        ("state-dependent gain loop", gain, 0.0, np.full(gain.nstates, 0.5)),
        ("loop with external noise", noisy, np.vstack([np.sin(5 * T)] * noisy.ninputs),
         np.ones(noisy.nstates)),
    ]  # fmt: skip


@pytest.mark.parametrize(("name", "sys", "U", "X0"), _systems(), ids=lambda v: v
                         if isinstance(v, str) else "")  # fmt: skip
def test_positional_calls_mean_what_they_mean_in_python_control(name, sys, U, X0):
    """``simulate(sys, T, U, X0)`` is ``input_output_response(sys, T, U, X0)``: the same as
    the keyword call, and python-control's answer within what both solvers are held to."""
    keywords = simulate(sys, timepts=T, inputs=U, initial_state=X0, **IVP)
    positional = simulate(sys, T, U, X0, **IVP)
    np.testing.assert_array_equal(positional.outputs, keywords.outputs)
    theirs = ct.input_output_response(sys, T, U, X0, solve_ivp_kwargs=dict(
        rtol=IVP["ivp_rtol"], atol=IVP["ivp_atol"], max_step=IVP["dt"]))  # fmt: skip
    y = np.atleast_2d(theirs.outputs)
    tol = ivp_tolerance(y, T[-1], IVP["dt"], rtol=IVP["ivp_rtol"], atol=IVP["ivp_atol"])
    np.testing.assert_allclose(positional.outputs, y, rtol=0, atol=2 * tol)  # two solvers


def test_the_lag_of_the_issue_reads_its_third_argument_as_the_input():
    lag, t = ct.ss(-1, 1, 1, 0), np.linspace(0, 1, 11)
    # RK4 at 1e-3 s on x' = -x + u: global error <= T h^4 / 120 (the fifth derivative is at
    # most 1 here), 8e-15, and round-off of 1000 steps
    bound = 1.0 * 1e-12 / 120 + 1000 * 4 * np.finfo(float).eps
    got = simulate(lag, t, 1.0, dt=1e-3).outputs[0, -1]
    assert abs(got - (1 - np.exp(-1.0))) < bound  # 0.632, not x0 = 1 decaying to 0.368
    assert abs(simulate(lag, t, X0=1.0, dt=1e-3).outputs[0, -1] - np.exp(-1.0)) < bound


def test_aliases_are_python_controls_and_one_name_per_argument():
    lag = ct.ss(-1, 1, 1, 0)
    base = simulate(lag, np.linspace(0, 1, 11), 0.5, 0.2).outputs
    for kwargs in (dict(T=np.linspace(0, 1, 11), U=0.5, X0=0.2),
                   dict(timepts=np.linspace(0, 1, 11), inputs=0.5, x0=0.2)):  # fmt: skip
        np.testing.assert_array_equal(simulate(lag, **kwargs).outputs, base)
    for duplicate, names in ((dict(U=1.0, inputs=1.0), "inputs and U"),
                             (dict(X0=1.0, x0=1.0), "X0 and x0"),
                             (dict(T=1.0, timepts=[0, 1]), "timepts and T")):  # fmt: skip
        with pytest.raises(ValueError, match=f"{names} are the same argument"):
            simulate(lag, **({"timepts": [0, 1]} if "T" not in duplicate else {}), **duplicate)


def test_a_scalar_initial_state_is_broadcast():
    sys = stable_mimo(2)
    a = simulate(sys, T, 0.0, 0.3, dt=1e-3)
    b = simulate(sys, T, 0.0, np.full(sys.nstates, 0.3), dt=1e-3)
    np.testing.assert_array_equal(a.states, b.states)
    assert a.states[:, 0].tolist() == [0.3] * sys.nstates


def test_a_mixed_list_of_arrays_and_scalars_is_one_entry_per_input():
    sys = stable_mimo(3)
    mixed = simulate(sys, T, [np.sin(T), 0.5], 0.0, dt=1e-3)
    full = simulate(sys, T, np.vstack([np.sin(T), np.full(T.size, 0.5)]), 0.0, dt=1e-3)
    np.testing.assert_array_equal(mixed.outputs, full.outputs)
    with pytest.raises(ValueError, match="a list of 2 entries"):
        simulate(sys, T, [np.sin(T), "high"], 0.0)


def test_a_transfer_function_is_converted_as_python_control_converts_it():
    tf = ct.tf([2.0], [1.0, 3.0, 2.0])  # 2 / ((s + 1)(s + 2)): step response 1 - 2e^-t + e^-2t
    got = simulate(tf, T, 1.0, dt=1e-3).outputs[0]
    exact = 1 - 2 * np.exp(-T) + np.exp(-2 * T)
    np.testing.assert_allclose(got, exact, rtol=0, atol=1e-10)  # RK4 at 1e-3 s: ~1e-13


@pytest.mark.parametrize(
    ("kwargs", "said"),
    [
        (dict(return_states=True), "return_states is not supported by simulate: give return_x"),
        (dict(transpose=True), "transpose is not supported"),
        (dict(t_eval=[0.0, 1.0]), "t_eval is not supported: give the output times as timepts"),
        (dict(solve_ivp_kwargs={"rtol": 1e-3}), 'solve_ivp_kwargs go with method="ivp"'),
        (dict(bogus=1), "simulate has no argument 'bogus'; the solver's are bound, dt"),
    ],
)
def test_what_simulate_does_not_take_is_refused_by_name(kwargs, said):
    with pytest.raises(ValueError, match=said.replace("(", r"\(")):
        simulate(ct.ss(-1, 1, 1, 0), 1.0, **kwargs)


def test_return_x_and_squeeze_work_as_in_python_control():
    lag = ct.ss(-1, 1, 1, 0)
    t, y, x = simulate(lag, T, 1.0, return_x=True)
    assert x.shape == (1, T.size) and np.array_equal(x, y)
    assert simulate(lag, T, 1.0, squeeze=True).outputs.shape == (T.size,)
    assert simulate(lag, T, 1.0).outputs.shape == (1, T.size)  # 2-D by default
    ivp = simulate(lag, T, 1.0, method="ivp", solve_ivp_kwargs={"rtol": 1e-10, "atol": 1e-12})
    assert abs(ivp.outputs[0, -1] - (1 - np.exp(-2.0))) < 1e-8


def test_ivp_runs_a_system_without_states():
    wave = ct.nlsys(None, lambda t, x, u, p: [np.sin(t) + u[0]], inputs=1, outputs=1)
    r = simulate(wave, T, 0.5, method="ivp")
    np.testing.assert_allclose(r.outputs[0], np.sin(T) + 0.5, rtol=0, atol=1e-15)


def test_an_algebraic_loop_is_a_simulation_error_on_every_method():
    a = ct.nlsys(None, lambda t, x, u, p: [u[0] + 1.0], inputs="v", outputs="u", name="a")
    b = ct.nlsys(None, lambda t, x, u, p: [2.0 * u[0]], inputs="u", outputs="v", name="b")
    lag = ct.nlsys(lambda t, x, u, p: [-x[0] + u[0]], lambda t, x, u, p: x, states=1,
                   inputs="v", outputs="z", name="lag")  # fmt: skip
    loop = ct.interconnect([a, b, lag], inputs=[], outputs="z")
    for method in ("rk4", "euler", "ivp"):
        with pytest.raises(SimulationError, match="simulation failed at t = 0.0000 s") as err:
            simulate(loop, 1.0, method=method)
        assert err.value.response is not None


def test_a_blocks_update_function_never_serves_stale_parameters():
    """python-control hands ``updfcn`` the params dict; one changed in place is read anew."""
    from fismc.blocks import plant_block
    from fismc.manipulator import Manipulator, paper_arm

    plant = plant_block(Manipulator(paper_arm()))
    x, u = np.r_[0.1 * np.arange(6), 0.2 * np.ones(6)], np.r_[np.ones(6) * 50, np.zeros(12)]
    p = dict(plant.params)
    before = plant.updfcn(0.0, x, u, p)
    p["delta"] = 0.5  # in place: the same dict
    after = plant.updfcn(0.0, x, u, p)
    fresh = plant.updfcn(0.0, x, u, {**plant.params, "delta": 0.5})
    np.testing.assert_array_equal(after, fresh)
    assert np.abs(after - before).max() > 1e-3


def _lag_bound(T, h):
    """RK4 on x' = -x + 1 from 0: each step's error is below h^5 / 120 (every derivative of
    the solution is at most 1) and the step does not grow errors; plus round-off."""
    steps = int(np.ceil(T / h)) + 1
    return T * h**4 / 120 + steps * 4 * np.finfo(float).eps


@pytest.mark.parametrize("T_end", [1.02, 1.03, 0.999])
def test_the_final_time_is_kept_exactly_with_a_last_partial_step(T_end):
    r = simulate(ct.ss(-1, 1, 1, 0), T_end, 1.0, dt=0.05)
    assert r.time[-1] == T_end and r.time[-2] == pytest.approx(np.floor(T_end * 10) / 10)
    exact = 1 - np.exp(-r.time)
    assert np.abs(r.outputs[0] - exact).max() < _lag_bound(T_end, 0.05)


@pytest.mark.parametrize(
    ("times", "dt"),
    [
        (np.array([0.0, 0.13, 0.5, 0.51, 1.7]), 0.01),  # not evenly spaced
        (np.linspace(0.0, 1.0), 0.05),  # 1/49 s apart, with the default dt: one step each
        (np.linspace(0.0, 3.0, 101), 0.03 / 7),  # 7 steps between points
        (np.linspace(0.2, 1.1, 4), 0.05),  # starts after 0, 0.3 s apart: 6 steps each
    ],
)
def test_time_points_set_the_output_grid_and_the_steps_land_on_them(times, dt):
    lag = ct.ss(-1, 1, 1, 0)
    for method in ("rk4", "euler"):
        r = simulate(lag, times, 1.0, method=method, dt=dt)
        np.testing.assert_array_equal(r.time, times)
        exact = 1 - np.exp(-(times - times[0]))
        bound = _lag_bound(times[-1], dt) if method == "rk4" else times[-1] * dt / 2
        assert np.abs(r.outputs[0] - exact).max() < bound  # Euler: |x''| <= 1, h/2 per s


def test_a_loop_of_fismc_blocks_off_the_step_grid_runs_generic_or_says_why():
    from fismc.systems import case

    c = case(5, T=0.3)
    off = np.array([0.0, 0.07, 0.3])
    with pytest.raises(ValueError, match="the output times are not on the steps of dt"):
        simulate(c, off, fused=True, dt=0.01)
    generic = simulate(c, off, dt=0.01)  # steps of 0.01 s cut at 0.07 s: the same steps
    fused = simulate(c, np.array([0.0, 0.07, 0.3]), fused=False, dt=0.01)
    np.testing.assert_array_equal(generic.outputs, fused.outputs)
    on_steps = simulate(c, 0.3, dt=0.01, t_out=0.01)  # the fused path, every step
    k = [0, 7, 30]
    np.testing.assert_allclose(generic.outputs, on_steps.outputs[:, k], rtol=0,
                               atol=1e-9 * np.abs(on_steps.outputs).max())  # fmt: skip


@pytest.mark.parametrize("method", ["rk4", "ivp"])
def test_a_foreign_blocks_parameter_never_becomes_a_fismc_blocks(method):
    """python-control merges the loop's params by name: a block of one's own with
    ``L = -5`` gave the observer (whose L must be > 0) L = -5, and NaN at 0.05 s. fismc's
    blocks keep their own values now; the foreign block reads its own."""
    from fismc.systems import case, closed_loop

    c = case(5, T=0.2)
    mine = ct.nlsys(None, lambda t, x, u, p: [p["L"] * u[0]], inputs=["theta[0]"],
                    outputs=["mine"], params={"L": -5.0}, name="mine")  # fmt: skip
    loop = closed_loop(**{b.name: b for b in c.system.syslist}, extra=[mine])
    # newer python-control merges the blocks' params by name into the loop's (0.10.1 does not)
    options = dict(method=method, dt=0.01)
    r = simulate(loop, 0.2, initial_state=c.x0, **options)
    ref = simulate(c, **options)
    theta = r.outputs[r.output_labels.index("theta[0]")]
    np.testing.assert_allclose(r.outputs[r.output_labels.index("mine")], -5.0 * theta,
                               rtol=1e-15, atol=0)  # fmt: skip
    # the loop without the extra block, on the same method: the observer kept L = 0.1
    expected = ref.outputs[ref.output_labels.index("theta[0]")]
    assert np.abs(theta - expected).max() <= 1e-9 * np.abs(expected).max()


def test_positional_calls_on_the_suites_discrete_systems_are_python_controls():
    """Both step the recurrence itself: the same floats."""
    rng = np.random.default_rng(7)
    lti = ct.ss(0.4 * rng.standard_normal((3, 3)), rng.standard_normal((3, 2)),
                rng.standard_normal((2, 3)), rng.standard_normal((2, 2)), dt=0.2)  # fmt: skip
    logistic = ct.nlsys(lambda t, x, u, p: p["r"] * x * (1 - x) + 0.01 * u, None,
                        inputs=1, states=1, outputs=1, dt=0.2, params={"r": 3.3})  # fmt: skip
    t = np.arange(0.0, 4.0 + 1e-9, 0.2)
    for sys, U, X0 in ((lti, np.vstack([np.sin(t)] * 2), [1.0, -1.0, 0.5]),
                       (logistic, np.sin(t), 0.2)):  # fmt: skip
        ours = simulate(sys, t, U, X0).outputs
        theirs = np.atleast_2d(ct.input_output_response(sys, t, U, X0).outputs)
        scale = np.abs(theirs).max()
        np.testing.assert_allclose(ours, theirs, rtol=0, atol=len(t) * 8 * EPS * scale)

"""`simulate` against python-control's `input_output_response` on systems of every kind.

Each system is run by python-control at tight tolerance (the reference) and by
`simulate` with rk4, euler (looser: first order) and ivp. Discrete systems are
compared with python-control's own discrete simulation, and a continuous plant
under a discrete controller with a zero-order-hold loop written out here.
Tolerances are about 3x the largest difference measured, given in the comments.
"""

import itertools
import math

import control as ct
import numpy as np
import pytest

from fismc.systems import interconnect, simulate

TIGHT = {"rtol": 1e-12, "atol": 1e-14, "method": "DOP853"}
#: method -> (solver options, absolute tolerance) on smooth systems of size ~1; the
#: reference itself is good to about 1.4e-10 (DOP853 against RK4 at dt = 1e-4)
METHODS = {
    "rk4": (dict(method="rk4", dt=1e-3), 5e-10),  # measured <= 1.4e-10
    "euler": (dict(method="euler", dt=1e-4), 7e-4),  # first order: measured <= 2.4e-4
    "ivp": (dict(method="ivp", dt=1e-2), 5e-10),  # RK45, rtol 1e-6, max_step dt: <= 1.4e-10
}


def reference(sys, timepts, U=0.0, x0=0.0, params=None):
    return ct.input_output_response(
        sys, timepts, U, x0, params=params, squeeze=False, solve_ivp_kwargs=TIGHT
    )


def assert_close(resp, ref, atol):
    assert resp.outputs.shape == ref.outputs.shape
    np.testing.assert_allclose(resp.time, ref.time, rtol=0, atol=1e-12)
    np.testing.assert_allclose(resp.outputs, ref.outputs, rtol=0, atol=atol)


# --- linear systems with feedthrough ----------------------------------------------------


def stable_mimo(seed, states=4, outputs=3, inputs=2):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((states, states))
    A -= (np.max(np.linalg.eigvals(A).real) + 0.5) * np.eye(states)  # poles left of -0.5
    return ct.ss(A, rng.standard_normal((states, inputs)), rng.standard_normal((outputs, states)),
                 rng.standard_normal((outputs, inputs)))  # fmt: skip


@pytest.mark.parametrize("seed", [1, 2, 3])
@pytest.mark.parametrize("method", METHODS)
def test_random_stable_mimo_lti_with_feedthrough_under_an_array_input(seed, method):
    sys = stable_mimo(seed)
    t = np.linspace(0.0, 2.0, 41)
    U = np.vstack([np.sin(3 * t), np.cos(2 * t) + 0.5])
    x0 = np.linspace(-1.0, 1.0, 4)
    options, atol = METHODS[method]
    assert_close(simulate(sys, t, x0=x0, inputs=U, **options), reference(sys, t, U, x0), atol)


@pytest.mark.parametrize("method", METHODS)
def test_a_callable_input_is_sampled_where_the_solver_asks(method):
    # u = sin 5t into a lag: the ivp path used to see u only on the 0.1 s grid (2e-2 off)
    sys = ct.ss(-1.0, 1.0, 1.0, 0.0)
    t = np.linspace(0.0, 3.0, 31)
    options, atol = METHODS[method]
    if method == "ivp":  # u is handed to python-control every dt: error O(dt²)
        options, atol = dict(method="ivp", dt=1e-3), 2e-6  # measured 7e-7 (5e-5 at dt = 0.01)
    resp = simulate(sys, 3.0, inputs=lambda s: [np.sin(5 * s)], **options, t_out=0.1)
    # exact: y = (5 e^-t - 5 cos 5t + sin 5t) / 26
    exact = (5 * np.exp(-t) - 5 * np.cos(5 * t) + np.sin(5 * t)) / 26
    np.testing.assert_allclose(resp.outputs[0], exact, rtol=0, atol=atol)


# --- static nonlinear chains in every order ---------------------------------------------


def chain_blocks():
    """source -> deadzone -> lag -> clip, closed through the deadzone's second input."""
    source = ct.nlsys(None, lambda t, x, u, p: [1.5], inputs=0, outputs="r", name="source")
    deadzone = ct.nlsys(
        None,
        lambda t, x, u, p: [np.sign(u[0] - u[1]) * max(abs(u[0] - u[1]) - 0.5, 0.0)],
        inputs=["r", "w"],
        outputs="v",
        name="deadzone",
    )
    lag = ct.nlsys(lambda t, x, u, p: -x + 2 * u, None, inputs="v", outputs="y", states=1,
                   name="lag")  # fmt: skip
    clip = ct.nlsys(None, lambda t, x, u, p: np.clip(u, 0.0, 0.6), inputs="y", outputs="w",
                    name="clip")  # fmt: skip
    return [source, deadzone, lag, clip]


CHAIN_ORDERS = list(itertools.permutations(range(4)))


@pytest.fixture(scope="module")
def chain_reference():
    blocks = chain_blocks()
    loop = ct.interconnect(blocks, inputs=0, outputs=["y", "w", "v"])
    return reference(loop, np.linspace(0.0, 3.0, 31))


@pytest.mark.parametrize("order", CHAIN_ORDERS, ids=lambda o: "".join(map(str, o)))
def test_nonlinear_chain_in_every_block_order(order, chain_reference):
    # the deadzone's flat part at u = 0 hid its feedthrough from the old 1e-3 probe
    blocks = chain_blocks()
    loop = ct.interconnect([blocks[i] for i in order], inputs=0, outputs=["y", "w", "v"])
    resp = simulate(loop, 3.0, dt=1e-3)
    # RK4 across the kinks of clip and deadzone: measured <= 1.3e-8
    assert_close(resp, chain_reference, 4e-8)
    assert resp.outputs[0, -1] > 0.5  # it moved: the old probe gave y = 0 throughout


@pytest.mark.parametrize("method", ["euler", "ivp"])
def test_nonlinear_chain_other_methods(method, chain_reference):
    blocks = chain_blocks()
    loop = ct.interconnect(blocks[::-1], inputs=0, outputs=["y", "w", "v"])
    # measured 3.7e-5 (euler) and 1.9e-9 (ivp)
    options, atol = {
        "euler": (dict(method="euler", dt=1e-4), 1e-4),
        "ivp": (dict(method="ivp", dt=1e-3), 6e-9),
    }[method]
    assert_close(simulate(loop, 3.0, **options), chain_reference, atol)


# --- feedthrough that depends on the state, and per pair --------------------------------


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("first", ["controller", "plant"])
def test_state_dependent_gain_that_starts_at_zero(first, method):
    # u = k y with dk/dt = y^2, k(0) = 0: at t = 0 the controller's output ignores y
    plant = ct.nlsys(lambda t, x, u, p: [-x[0] + u[0] + 1.0], None, inputs="u", outputs="y",
                     states=1, name="plant")  # fmt: skip
    controller = ct.nlsys(
        lambda t, x, u, p: [u[0] ** 2],
        lambda t, x, u, p: [-x[0] * u[0]],
        inputs="y",
        outputs="u",
        states=1,
        name="controller",
    )
    blocks = [controller, plant] if first == "controller" else [plant, controller]
    loop = ct.interconnect(blocks, inputs=0, outputs=["y", "u"])
    t = np.linspace(0.0, 4.0, 41)
    options, atol = METHODS[method]
    assert_close(simulate(loop, 4.0, **options), reference(loop, t), atol)


def noisy_loop(kind):
    """y = x + n with n an external input, fed back through u = -2 y."""
    if kind == "ss":
        plant = ct.ss(-1.0, [[1.0, 0.0]], 1.0, [[0.0, 1.0]], inputs=["u", "n"], outputs="y",
                      name="plant")  # fmt: skip
    else:  # declares nothing: assumed to feed u through too
        plant = ct.nlsys(lambda t, x, u, p: -x + u[0], lambda t, x, u, p: x + u[1],
                         inputs=["u", "n"], outputs="y", states=1, name="plant")  # fmt: skip
    gain = ct.nlsys(None, lambda t, x, u, p: -2.0 * u, inputs="y", outputs="u", name="gain")
    return ct.interconnect([gain, plant], inputs="n", outputs=["y", "u"])


@pytest.mark.parametrize("kind", ["ss", "nlsys"])
@pytest.mark.parametrize("method", METHODS)
def test_feedthrough_per_pair_with_external_noise(kind, method):
    loop = noisy_loop(kind)
    t = np.linspace(0.0, 2.0, 21)
    noise = 0.1 * np.sin(7.0 * t)
    options, atol = METHODS[method]
    resp = simulate(loop, t, x0=[1.0], inputs=noise, **options)
    assert_close(resp, reference(loop, t, noise, [1.0]), atol)


# --- discrete time ----------------------------------------------------------------------


@pytest.mark.parametrize("method", METHODS)
def test_discrete_lti_steps_at_its_own_period(method):
    sys = ct.ss(0.5, 1.0, 1.0, 0.0, dt=0.1)
    resp = simulate(sys, 1.0, x0=[1.0], dt=1e-3, t_out=0.1, method=method)
    np.testing.assert_allclose(resp.outputs[0], 0.5 ** np.arange(11), rtol=1e-15)


@pytest.mark.parametrize("method", METHODS)
def test_discrete_mimo_and_nonlinear_systems_match_python_control(method):
    rng = np.random.default_rng(7)
    A = 0.4 * rng.standard_normal((3, 3))
    lti = ct.ss(A, rng.standard_normal((3, 2)), rng.standard_normal((2, 3)),
                rng.standard_normal((2, 2)), dt=0.2)  # fmt: skip
    logistic = ct.nlsys(lambda t, x, u, p: p["r"] * x * (1 - x) + 0.01 * u, None,
                        inputs=1, states=1, outputs=1, dt=0.2, params={"r": 3.3})  # fmt: skip
    t = np.arange(0.0, 4.0 + 1e-9, 0.2)
    for sys, x0 in ((lti, [1.0, -1.0, 0.5]), (logistic, [0.2])):
        U = np.vstack([np.sin(t)] * sys.ninputs)
        ref = reference(sys, t, U, x0, params={"r": 3.5} if sys is logistic else None)
        params = {"r": 3.5} if sys is logistic else None
        resp = simulate(sys, t, x0=x0, inputs=U, params=params, method=method, dt=0.01)
        np.testing.assert_allclose(resp.outputs, ref.outputs, rtol=1e-13, atol=1e-14)


def test_discrete_output_is_held_between_its_samples():
    sys = ct.ss(0.5, 1.0, 1.0, 0.0, dt=0.2)
    resp = simulate(sys, 1.0, x0=[1.0], dt=0.01, t_out=0.1)
    expected = 0.5 ** np.floor(np.arange(11) / 2 + 1e-9)
    np.testing.assert_allclose(resp.outputs[0], expected, rtol=1e-15)


def sampled_blocks(Ts):
    plant = ct.nlsys(lambda t, x, u, p: [x[1], -2.0 * x[0] - 0.5 * x[1] + u[0]],
                     lambda t, x, u, p: [x[0]], inputs="u", outputs="y", states=2,
                     name="plant")  # fmt: skip
    # a discrete PI controller: integrator state, output -3 y - 0.8 s + 1
    ctrl = ct.nlsys(lambda t, x, u, p: [x[0] + Ts * u[0]],
                    lambda t, x, u, p: [1.0 - 3.0 * u[0] - 0.8 * x[0]],
                    inputs="y", outputs="u", states=1, name="ctrl", dt=Ts)  # fmt: skip
    return plant, ctrl


def zoh_by_hand(Ts, T, x0):
    """The same loop written out: solve the plant exactly over each sample with u held.

    ``x0 = (s, x1, x2)``: the controller's state, then the plant's, as in the loop.
    """
    from scipy.linalg import expm

    A, B = np.array([[0.0, 1.0], [-2.0, -0.5]]), np.array([0.0, 1.0])
    E = expm(np.block([[A, B[:, None]], [np.zeros((1, 3))]]) * Ts)
    Ad, Bd = E[:2, :2], E[:2, 2]
    s, x, ys = x0[0], np.array(x0[1:], float), []
    for _ in range(int(round(T / Ts)) + 1):
        y = x[0]
        ys.append(y)
        u = 1.0 - 3.0 * y - 0.8 * s
        x, s = Ad @ x + Bd * u, s + Ts * y
    return np.array(ys)


@pytest.mark.parametrize("method", ["rk4", "euler", "ivp"])
def test_continuous_plant_under_a_discrete_controller_is_a_zero_order_hold_loop(method):
    Ts, T = 0.1, 5.0
    plant, ctrl = sampled_blocks(Ts)
    loop = interconnect([ctrl, plant], inputs=0, outputs=["y", "u"])
    x0 = [0.2, 1.0, 0.0]  # controller's integrator, then the plant's position and velocity
    dt = {"rk4": 1e-3, "euler": 1e-5, "ivp": 1e-2}[method]
    resp = simulate(loop, T, x0=x0, dt=dt, t_out=Ts, method=method)
    expected = zoh_by_hand(Ts, T, x0)
    tol = {"rk4": 1e-12, "euler": 1.2e-4, "ivp": 3e-12}[method]  # measured 2e-13, 4e-5, 8e-13
    np.testing.assert_allclose(resp.outputs[0], expected, rtol=0, atol=tol)
    # the controller's output is held: constant between samples on a finer output grid
    fine = simulate(loop, 0.3, x0=x0, dt=1e-3, t_out=0.01, method=method)
    u = fine.outputs[1]
    assert np.all(u[1:10] == u[0]) and u[10] != u[9]


def test_sampled_data_loop_errors_name_the_blocks_and_periods():
    plant, ctrl = sampled_blocks(0.1)
    other = ct.nlsys(None, lambda t, x, u, p: u, inputs="u", outputs="v", name="other", dt=0.2)
    with pytest.raises(ValueError, match="ctrl: dt = 0.1, other: dt = 0.2"):
        interconnect([ctrl, plant, other], inputs=0, outputs=["y"])
    loop = interconnect([ctrl, plant], inputs=0, outputs=["y"])
    with pytest.raises(ValueError, match="sample period 0.1 s .* multiple of dt = 0.03 s"):
        simulate(loop, 1.0, dt=0.03, t_out=0.03)
    with pytest.raises(TypeError, match="sampled-data loop"):
        ct.input_output_response(loop, np.linspace(0, 1, 11), 0, [1.0, 0.0, 0.0])


# --- parameters of other systems ---------------------------------------------------------


@pytest.mark.parametrize("method", METHODS)
def test_foreign_params_go_through_unchecked(method):
    # our rules say eps > 0 and L > 0; a user's servo may mean something else by them
    servo = ct.nlsys(lambda t, x, u, p: [-(x[0] - p["L"]) / (1.0 + p["eps"])], None,
                     inputs=0, states=1, outputs=1, params={"eps": 1.0, "L": 1.0})  # fmt: skip
    params = {"eps": 0.0, "L": -1.0}
    options, atol = METHODS[method]
    resp = simulate(servo, 1.0, x0=[0.0], params=params, **options)
    exact = -1.0 * (1.0 - np.exp(-resp.time))
    np.testing.assert_allclose(resp.outputs[0], exact, rtol=0, atol=atol)
    assert servo._current_params == {"eps": 1.0, "L": 1.0}  # put back after the run


def test_systems_without_inputs_run_on_every_method():
    osc = ct.nlsys(lambda t, x, u, p: [x[1], -x[0]], None, states=2, outputs=2, inputs=0)
    # Euler grows the oscillator by (1 + dt²)^(n/2): 1.6e-3 at t = pi
    for method, tol in (("rk4", 1e-9), ("euler", 2e-3), ("ivp", 1e-6)):
        resp = simulate(osc, math.pi, x0=[1.0, 0.0], method=method, dt=1e-3)
        assert resp.outputs.shape == (2, 33)  # 0, 0.1, ..., 3.1 and the final time
        assert resp.time[-1] == pytest.approx(math.pi, abs=1e-3)
        assert resp.outputs[0, -1] == pytest.approx(math.cos(resp.time[-1]), abs=tol)

"""`simulate` against exact solutions and python-control on systems of every kind.

Every reference is exact up to round-off: linear systems under linearly interpolated
inputs through the matrix exponential (`tests.bounds.exact_lti`), nonlinear ones in closed
form, discrete systems by their own recurrence. Every tolerance is an error bound written
beside it: for rk4 and euler the a priori bound of `tests.bounds.linear_rk_bound` or an
analytic one, for ivp the accuracy asked of ``solve_ivp`` (`tests.bounds.ivp_tolerance`).
Where no closed form exists, a convergence test checks the method's order instead.
"""

import itertools
import math

import control as ct
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from fismc.systems import interconnect, simulate

from .bounds import EPS, exact_lti, ivp_tolerance, linear_rk_bound, taylor

#: method -> solver options, and the order of the fixed-step methods
METHODS = {
    "rk4": dict(method="rk4", dt=1e-3),
    "euler": dict(method="euler", dt=1e-4),
    "ivp": dict(method="ivp", dt=1e-2),
}
ORDER = {"rk4": 4, "euler": 1}


def linear_tolerance(method, A, B, C, t, U, x):
    """The error bound of `method` at its options of `METHODS` on ``x' = A x + B u``."""
    if method == "ivp":
        return ivp_tolerance(np.atleast_2d(C) @ x, t[-1] - t[0], METHODS["ivp"]["dt"])
    return linear_rk_bound(A, B, C, t, U, x, METHODS[method]["dt"], ORDER[method])


def assert_close(resp, expected, atol, time=None):
    if time is not None:
        np.testing.assert_allclose(resp.time, time, rtol=0, atol=1e-12)
    assert resp.outputs.shape == np.shape(expected)
    np.testing.assert_allclose(resp.outputs, expected, rtol=0, atol=atol)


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
    x = exact_lti(sys.A, sys.B, t, U, x0)
    y = sys.C @ x + sys.D @ U
    # python-control's own exact answer (matrix exponential) agrees to round-off
    np.testing.assert_allclose(ct.forced_response(sys, t, U, x0).outputs, y, rtol=0, atol=1e-12)
    atol = linear_tolerance(method, sys.A, sys.B, sys.C, t, U, x)
    assert_close(simulate(sys, t, x0=x0, inputs=U, **METHODS[method]), y, atol, time=t)


@pytest.mark.parametrize("method", METHODS)
def test_a_callable_input_is_sampled_where_the_solver_asks(method):
    # u(t) follows sin 5t linearly between knots 0.01 s apart, into a lag: the ivp path
    # used to see u only on the 0.1 s output grid (2e-2 off)
    sys = ct.ss(-1.0, 1.0, 1.0, 0.0)
    knots = np.linspace(0.0, 3.0, 301)
    values = np.sin(5 * knots)
    x = exact_lti(-1.0, 1.0, knots, values, [0.0])
    resp = simulate(sys, 3.0, inputs=lambda s: [np.interp(s, knots, values)],
                    **METHODS[method], t_out=0.1)  # fmt: skip
    atol = linear_tolerance(method, -1.0, 1.0, 1.0, knots, values, x)
    assert_close(resp, x[:, ::10], atol, time=knots[::10])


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


#: the chain's state leaves the first branch (y' = 2 - 3y) for the second (y' = 0.8 - y)
#: where y reaches 0.6: 1 - exp(-3 t) = 0.9
T_KINK = math.log(10.0) / 3.0


def chain_exact(t):
    """(y, w, v) in closed form: w = clip(y) <= 0.6 keeps the deadzone's v = 1 - w."""
    t = np.asarray(t)
    y = np.where(t < T_KINK, 2 / 3 * (1 - np.exp(-3 * t)), 0.8 - 0.2 * np.exp(-(t - T_KINK)))
    w = np.clip(y, 0.0, 0.6)
    return np.vstack([y, w, 1.0 - w])


def chain_tolerance(method, dt, T=3.0):
    """An error bound for the chain; every output is 1-Lipschitz in y.

    On each branch y' = a (y - y*) is linear with |P_p(a h)| <= 1, so the local errors
    ``|exp(a h) - P_p(a h)| |y(t_n) - y*|`` add up without growth. The step across the
    kink adds the jump of the field, ``phi(y) = 2 max(0, 0.6 - y)``, at its stages, which
    lie within ``2 h |y'|`` of 0.6 (|y'| = 0.2 there, growing by at most 3 h |y'| over a
    step): at most ``2 h * 2 (2 h * 0.2 (1 + 3h))`` for the method and as much for the
    exact flow, ``8 h^2 0.2 (1 + 3 h)``, below.
    """
    if method == "ivp":
        return ivp_tolerance(chain_exact([T])[0], T, dt)
    p, h = ORDER[method], dt
    t = np.arange(0.0, T, h)
    first = t < T_KINK
    fixed = np.where(first, 2 / 3, 0.8)
    defect = {a: abs(math.exp(a * h) - taylor(np.array([[a * h]]), p)[0, 0]) for a in (-3, -1)}
    local = np.where(first, defect[-3], defect[-1]) * abs(chain_exact(t)[0] - fixed)
    return 8 * h**2 * 0.2 * (1 + 3 * h) + np.sum(local + 4 * EPS)


CHAIN_TIME = np.linspace(0.0, 3.0, 31)
CHAIN_TOLERANCE_RK4 = chain_tolerance("rk4", 1e-3)


@pytest.mark.parametrize("order", CHAIN_ORDERS, ids=lambda o: "".join(map(str, o)))
def test_nonlinear_chain_in_every_block_order(order):
    # the deadzone's flat part at u = 0 hid its feedthrough from the old 1e-3 probe
    blocks = chain_blocks()
    loop = ct.interconnect([blocks[i] for i in order], inputs=0, outputs=["y", "w", "v"])
    resp = simulate(loop, 3.0, dt=1e-3)
    assert_close(resp, chain_exact(CHAIN_TIME), CHAIN_TOLERANCE_RK4, time=CHAIN_TIME)
    assert resp.outputs[0, -1] > 0.5  # it moved: the old probe gave y = 0 throughout


@pytest.mark.parametrize("method", ["euler", "ivp"])
def test_nonlinear_chain_other_methods(method):
    blocks = chain_blocks()
    loop = ct.interconnect(blocks[::-1], inputs=0, outputs=["y", "w", "v"])
    dt = {"euler": 1e-4, "ivp": 1e-3}[method]
    resp = simulate(loop, 3.0, method=method, dt=dt)
    assert_close(resp, chain_exact(CHAIN_TIME), chain_tolerance(method, dt), time=CHAIN_TIME)


# --- feedthrough that depends on the state, and per pair --------------------------------


def gain_loop(first):
    """u = -k y with dk/dt = y^2, k(0) = 0: at t = 0 the controller's output ignores y."""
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
    return ct.interconnect(blocks, inputs=0, outputs=["y", "u"])


def gain_reference(t, rtol):
    """The same loop as one ODE, (k, y)' = (y^2, 1 - y - k y), by DOP853."""
    sol = solve_ivp(lambda s, z: [z[1] ** 2, 1.0 - z[1] - z[0] * z[1]], (t[0], t[-1]),
                    [0.0, 0.0], method="DOP853", rtol=rtol, atol=rtol * 1e-2, t_eval=t)  # fmt: skip
    k, y = sol.y
    return np.vstack([y, -k * y])


GAIN_TIME = np.linspace(0.0, 4.0, 21)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("first", ["controller", "plant"])
def test_state_dependent_gain_that_starts_at_zero(first, method):
    # No closed form: the fixed-step methods must show their order (a stale or misordered
    # feedthrough would make rk4 first order), ivp the accuracy asked of it.
    loop, ref = gain_loop(first), gain_reference(GAIN_TIME, 1e-13)
    if method == "ivp":
        resp = simulate(loop, 4.0, **METHODS[method], t_out=0.2)
        assert_close(resp, ref, ivp_tolerance(ref, 4.0, METHODS["ivp"]["dt"]), time=GAIN_TIME)
        return
    p = ORDER[method]
    h = {"rk4": 0.04, "euler": 0.01}[method]
    error = [np.max(np.abs(simulate(loop, 4.0, method=method, dt=step, t_out=0.2).outputs - ref))
             for step in (h, h / 2)]  # fmt: skip
    # DOP853 at rtol 1e-13 is off by less than its distance to rtol 1e-11 (convergence),
    # which must be far below the errors whose ratio is taken
    reference_error = np.max(np.abs(ref - gain_reference(GAIN_TIME, 1e-11)))
    assert reference_error < error[1] / 100
    # the error of an order-p method is C h^p + O(h^(p+1)): halving h divides it by ~2^p
    assert 0.7 * 2**p < error[0] / error[1] < 1.4 * 2**p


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
    resp = simulate(loop, t, x0=[1.0], inputs=noise, **METHODS[method])
    # closed: x' = -3 x - 2 n, y = x + n, u = -2 x - 2 n
    C = np.array([[1.0], [-2.0]])
    x = exact_lti(-3.0, -2.0, t, noise, [1.0])
    atol = linear_tolerance(method, -3.0, -2.0, C, t, noise, x)
    assert_close(resp, C @ x + C * noise, atol, time=t)


# --- discrete time ----------------------------------------------------------------------


@pytest.mark.parametrize("method", METHODS)
def test_discrete_lti_steps_at_its_own_period(method):
    sys = ct.ss(0.5, 1.0, 1.0, 0.0, dt=0.1)
    resp = simulate(sys, 1.0, x0=[1.0], dt=1e-3, t_out=0.1, method=method)
    np.testing.assert_allclose(resp.outputs[0], 0.5 ** np.arange(11), rtol=1e-15)


@pytest.mark.parametrize("method", METHODS)
def test_discrete_mimo_and_nonlinear_systems_follow_their_recurrence(method):
    rng = np.random.default_rng(7)
    A = 0.4 * rng.standard_normal((3, 3))
    lti = ct.ss(A, rng.standard_normal((3, 2)), rng.standard_normal((2, 3)),
                rng.standard_normal((2, 2)), dt=0.2)  # fmt: skip
    logistic = ct.nlsys(lambda t, x, u, p: p["r"] * x * (1 - x) + 0.01 * u, None,
                        inputs=1, states=1, outputs=1, dt=0.2, params={"r": 3.3})  # fmt: skip
    t = np.arange(0.0, 4.0 + 1e-9, 0.2)
    U = np.vstack([np.sin(t)] * 2)
    resp = simulate(lti, t, x0=[1.0, -1.0, 0.5], inputs=U, method=method, dt=0.01)
    x, y = np.array([1.0, -1.0, 0.5]), []
    for u in U.T:  # the recurrence itself
        y.append(lti.C @ x + lti.D @ u)
        x = lti.A @ x + lti.B @ u
    # a step's products round off by (n + m) eps of |x| + |u|; max_j |A^j| carries them
    kappa = max(np.linalg.norm(np.linalg.matrix_power(lti.A, j), 2) for j in range(len(t)))
    size = np.max(np.linalg.norm(np.vstack([resp.states, U]), axis=0))
    atol = len(t) * 5 * EPS * size * kappa * np.linalg.norm(lti.C, 2)
    np.testing.assert_allclose(resp.outputs, np.array(y).T, rtol=0, atol=atol)
    resp = simulate(logistic, t, x0=[0.2], inputs=U[:1], params={"r": 3.5}, method=method, dt=0.01)
    x, y = 0.2, []
    for u in U[0]:  # the same expression on the same floats: equal to the bit
        y.append(x)
        x = 3.5 * x * (1 - x) + 0.01 * u
    np.testing.assert_array_equal(resp.outputs[0], y)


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


PLANT_A, PLANT_B = np.array([[0.0, 1.0], [-2.0, -0.5]]), np.array([[0.0], [1.0]])
#: the plant with its held input as a state: (x1, x2, u)' = F (x1, x2, u)
PLANT_F = np.block([[PLANT_A, PLANT_B], [np.zeros((1, 3))]])


def zoh_by_hand(Ts, T, x0, sample):
    """The same loop written out, the plant carried over each sample by ``sample`` (3x3).

    ``sample`` maps (x1, x2, u) over one period with u held: ``expm(Ts F)`` exactly, or
    ``P_p(h F)^(Ts / h)`` for an order-p, p-stage method of step h. ``x0 = (s, x1, x2)``:
    the controller's state, then the plant's, as in the loop. Returns y at every sample
    and max_j |Phi^j| of the closed loop's sampled map Phi, which carries round-off.
    """
    Ad, Bd = sample[:2, :2], sample[:2, 2]
    # (s, x1, x2, 1) -> the next sample, u = 1 - 3 x1 - 0.8 s
    u_row = np.array([-0.8, -3.0, 0.0, 1.0])
    Phi = np.zeros((4, 4))
    Phi[0] = [1.0, Ts, 0.0, 0.0]
    Phi[1:3, 1:3] = Ad
    Phi[1:3] += np.outer(Bd, u_row)
    Phi[3, 3] = 1.0
    z, ys, kappa, power = np.array([*x0, 1.0]), [], 1.0, np.eye(4)
    for _ in range(int(round(T / Ts)) + 1):
        ys.append(z[1])
        z, power = Phi @ z, Phi @ power
        kappa = max(kappa, np.linalg.norm(power[:3, :3], 2))
    return np.array(ys), kappa


@pytest.mark.parametrize("method", ["rk4", "euler", "ivp"])
def test_continuous_plant_under_a_discrete_controller_is_a_zero_order_hold_loop(method):
    Ts, T = 0.1, 5.0
    plant, ctrl = sampled_blocks(Ts)
    loop = interconnect([ctrl, plant], inputs=0, outputs=["y", "u"])
    x0 = [0.2, 1.0, 0.0]  # controller's integrator, then the plant's position and velocity
    dt = {"rk4": 1e-3, "euler": 1e-5, "ivp": 1e-2}[method]
    resp = simulate(loop, T, x0=x0, dt=dt, t_out=Ts, method=method)
    exact, _ = zoh_by_hand(Ts, T, x0, expm(Ts * PLANT_F))
    if method == "ivp":
        atol = ivp_tolerance(exact, T, dt)
        np.testing.assert_allclose(resp.outputs[0], exact, rtol=0, atol=atol)
    else:  # the method's own answer, exactly: P_p(dt F) per step, u held
        steps = int(round(Ts / dt))
        sample = np.linalg.matrix_power(taylor(dt * PLANT_F, ORDER[method]), steps)
        expected, kappa = zoh_by_hand(Ts, T, x0, sample)
        # round-off: 4 (n + m) eps of the state's size per step, carried by the loop
        size = np.max(np.linalg.norm(resp.states, axis=0)) + 1.0
        atol = 4 * 3 * EPS * size * kappa * steps * len(exact)
        np.testing.assert_allclose(resp.outputs[0], expected, rtol=0, atol=atol)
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
    resp = simulate(servo, 1.0, x0=[0.0], params=params, **METHODS[method])
    exact = -1.0 * (1.0 - np.exp(-resp.time))  # x' = -x + L, L = -1 held as an input
    knots = np.array([0.0, 1.0])
    atol = linear_tolerance(method, -1.0, 1.0, 1.0, knots, [-1.0, -1.0],
                            exact_lti(-1.0, 1.0, knots, [-1.0, -1.0], [0.0]))  # fmt: skip
    np.testing.assert_allclose(resp.outputs[0], exact, rtol=0, atol=atol)
    assert servo._current_params == {"eps": 1.0, "L": 1.0}  # put back after the run


@pytest.mark.parametrize("method", METHODS)
def test_systems_without_inputs_run_on_every_method(method):
    osc = ct.nlsys(lambda t, x, u, p: [x[1], -x[0]], None, states=2, outputs=2, inputs=0)
    h = 1e-3
    resp = simulate(osc, math.pi, x0=[1.0, 0.0], method=method, dt=h)
    assert resp.outputs.shape == (2, 33)  # 0, 0.1, ..., 3.1 and the final time
    t_end = resp.time[-1]
    assert t_end == math.pi  # kept: whole steps of h, then one of the rest
    n = int(t_end // h)
    rest = t_end - n * h
    if method == "euler":  # Euler's step is sqrt(1 + h²) times a rotation by atan h
        expected = ((1 + h**2) ** (n / 2) * math.sqrt(1 + rest**2)
                    * math.cos(n * math.atan(h) + math.atan(rest)))  # fmt: skip
        atol = 4 * 2 * EPS * (n + 1) * (1 + h**2) ** (n / 2 + 1)
    else:
        A, knots = np.array([[0.0, 1.0], [-1.0, 0.0]]), np.array([0.0, t_end])
        expected = math.cos(t_end)
        x = np.array([[1.0, math.cos(t_end)], [0.0, -math.sin(t_end)]])
        if method == "ivp":
            atol = ivp_tolerance(x, t_end, h)
        else:
            atol = linear_rk_bound(A, np.zeros((2, 1)), np.eye(2), knots, 0.0, x, h, 4)
    assert resp.outputs[0, -1] == pytest.approx(expected, rel=0, abs=atol)

"""Linearise any loop (issue 39, item 4): exact where the equations are CasADi's, central
differences with an error estimate where a block is Python, combined by the chain rule;
a point within round-off of a switch is refused by name."""

import re

import control as ct
import numpy as np
import pytest

from fismc import blocks
from fismc.blocks.signals import labels
from fismc.manipulator import Manipulator, paper_arm
from fismc.systems import Evaluator, case, closed_loop, initial_state, interconnect, linearize
from fismc.systems.linearize import NONSMOOTH_RTOL, _chain_rule

ARM = Manipulator(paper_arm())
KP = np.array([4e4, 6e4, 3e4, 2e3, 50.0, 5.0])
KD = np.array([8e3, 1.2e4, 6e3, 4e2, 10.0, 1.0])


def pd(t, x, u, p):
    """A PD of one's own: tau = Kp (theta_d - theta) + Kd (dtheta_d - dtheta)."""
    return p["Kp"] * (u[:6] - u[12:18]) + p["Kd"] * (u[6:12] - u[18:24])


def python_pd(t, x, u, p):
    """The same numbers; CasADi cannot trace it (it converts its input to floats)."""
    return pd(t, x, np.asarray(u, dtype=float), p)


def _controller(fn):
    return ct.nlsys(None, fn, name="controller", params={"Kp": KP, "Kd": KD},
                    inputs=labels("theta_d", 6) + labels("dtheta_d", 6) + labels("theta", 6)
                    + labels("dtheta", 6), outputs=labels("tau", 6))  # fmt: skip


def _loop(fn):
    fu = ct.nlsys(None, lambda t, x, u, p: np.zeros(6), name="fu", inputs=0,
                  outputs=labels("Fu", 6))  # fmt: skip
    return closed_loop(reference=blocks.reference_block(ARM, horizon=5.0),
                       plant=blocks.plant_block(ARM, delta=0.1), controller=_controller(fn),
                       observer=blocks.observer_block(6), disturbance=blocks.disturbance_block("B"),
                       current=blocks.current_block(), end_effector=blocks.end_effector_block(ARM),
                       extra=[fu])  # fmt: skip


def _off_the_switches(x0, seed):
    return x0 + 1e-3 * np.random.default_rng(seed).standard_normal(x0.size)


def test_the_chain_rule_is_the_exact_loop_to_round_off():
    """Case 5 off its switches, by its blocks' exact Jacobians and the chain rule against
    CasADi's Jacobian of the whole loop: the same derivatives, combined differently; a
    wrong sign, a transposed map or a missing (I - D M)^-1 moves them by O(1)."""
    c = case(5, T=1.0)
    x = _off_the_switches(c.x0, 3)
    whole = linearize(c, x)
    parts, error = _chain_rule(c.system, x, np.zeros(0), None, 0.0)
    assert error == 0.0 and whole.error_bound == 0.0
    for key in "AC":
        exact, combined = np.asarray(getattr(whole, key)), parts[key]
        # products and sums of O(1e3) entries of each block: round-off, 1e3 eps relative
        np.testing.assert_allclose(combined, exact, rtol=0, atol=1e3 * np.finfo(float).eps
                                   * np.abs(exact).max())  # fmt: skip


def test_a_python_block_is_differenced_within_its_error_bound():
    """The PD alone: central differences (python) against its exact Jacobian (traced),
    entry by entry within the estimate the result carries; D is the gains, unequal."""
    u = np.random.default_rng(4).standard_normal(24)
    exact = linearize(_controller(pd), [], u)
    differenced = linearize(_controller(python_pd), [], u)
    assert exact.error_bound == 0.0 and 0.0 < differenced.error_bound < 1e-6 * KP.max()
    np.testing.assert_array_equal(np.diag(exact.D[:, :6]), KP)
    np.testing.assert_array_equal(np.diag(exact.D[:, 6:12]), KD)
    assert np.abs(differenced.D - exact.D).max() <= differenced.error_bound


def test_a_loop_with_a_python_block_is_linearised():
    """The loop with the Python PD by the chain rule, against the same loop with the PD
    traced (exact throughout); the differenced entries enter A through the plant's
    B = M^-1 / (1 + delta), so A moves by at most the bound times B's row sums."""
    x = _off_the_switches(initial_state(_loop(pd)), 2)
    exact, chained = linearize(_loop(pd), x), linearize(_loop(python_pd), x)
    assert chained.error_bound > 0.0
    with Evaluator(_loop(pd)) as ev:
        plant = next(n for n in ev.nodes if n.sys.name == "plant")
        _, u_sub = ev._signals(0.0, x, np.zeros(0), ev._hold)
        B = linearize(plant.sys, x[plant.xs], u_sub[plant.us]).B[:, :6]
    bound = chained.error_bound * np.abs(B).sum(axis=1).max() * 12  # 12 differenced inputs
    assert np.abs(chained.A - exact.A).max() <= bound
    assert chained.state_labels == exact.state_labels


def test_a_point_within_round_off_of_a_switch_is_refused_naming_signal_and_law():
    """The PD loop at its initial state: the observer's [z0 - omega_e]^(2/3) reads
    dtheta_d, whose joint 2 the inverse kinematics gives as round-off (about 1e-19 rad/s
    beside 1e-2 on the others). Moved off by 1e-6 rad/s it is linearised."""
    loop = _loop(pd)
    x0 = initial_state(loop)
    with Evaluator(loop) as ev:
        y, _ = ev._signals(0.0, x0, np.zeros(0), ev._hold)
    dtheta_d = y[[loop.output_labels.index(f"dtheta_d[{i}]") for i in range(6)]]
    assert np.abs(dtheta_d).min() <= NONSMOOTH_RTOL * np.abs(dtheta_d).max()  # the premise
    with pytest.raises(ValueError) as info:
        linearize(loop, x0)
    message = str(info.value)
    assert re.search(r"fractional power \|\.\|\^0\.6667 .* is (0|\S+, within round-off of 0)",
                     message)  # fmt: skip
    assert "reads dtheta_d, observer_z0, plant_dtheta" in message
    z0 = [i for i, lbl in enumerate(loop.state_labels) if lbl.startswith("observer_z0")]
    moved = x0.copy()
    moved[z0] += 1e-6
    assert np.all(np.isfinite(linearize(loop, moved).A))


def test_case_5_at_its_start_is_refused_as_before_and_a_traced_loop_is_exact():
    c = case(5, T=1.0)
    with pytest.raises(
        ValueError,
        match=r"the base of the fractional power \|\.\|\^0\.7778 "
        r"\(.*\) is 0; it reads plant_theta, theta_d",
    ):
        linearize(c, c.x0)  # zero tracking errors: the surface's powers of theta_e
    with pytest.raises(ValueError, match="x0 must have 42 entries"):
        linearize(c, np.zeros(3))
    osc = ct.nlsys(lambda t, x, u, p: [x[1], -p["w2"] * x[0]], None, states=2, outputs=2,
                   inputs=0, params={"w2": 2.5}, name="osc")  # fmt: skip
    lin = linearize(interconnect([osc], inputs=0, outputs=osc.output_labels), [0.3, -0.1])
    np.testing.assert_array_equal(lin.A, [[0.0, 1.0], [-2.5, 0.0]])
    assert lin.error_bound == 0.0

"""A parameter's range belongs to the law that declares it (issue 39, item 2): the paper's
ranges rule fismc's laws by name, a user's law its own ranges or none."""

import casadi as cs
import numpy as np
import pytest

from fismc import blocks
from fismc.blocks.controller_io import (
    ERRORS_AND_ESTIMATE,
    compiled_controller,
    controller_system,
    gains,
    nominal,
    split_inputs,
)
from fismc.manipulator import THETA0_PAPER, Manipulator, paper_arm
from fismc.model.controllers import controller_model
from fismc.systems import CaseSpec, ControllerSpec, case, simulate

ARM = Manipulator(paper_arm())
#: Values the paper's laws refuse (Kp > 0, L > 0, alpha2 in (0, 1)) that a law of one's
#: own may read as it likes: here Kp and L are signed gains, alpha2 an exponent > 1.
OWN = {"Kp": -5.0, "L": -1.0, "alpha2": 1.5}


def _law(x, e, p, F):
    """U = Kp omega_e + L theta_e (1 + |theta_e|^alpha2) - d_hat - F: a PD whose gains are
    signed (Kp, L < 0 is stable), with a stiffening term."""
    th = e["theta_e"]
    U = p["Kp"] * e["omega_e"] + p["L"] * th * (1 + cs.fabs(th) ** p["alpha2"]) - e["d_hat"] - F
    return None, U, ()


def own_block(arm, Kp, L, alpha2, bounds=None, name="controller"):
    names = ("Kp", "L", "alpha2")
    model = controller_model(f"own_rules_{'b' if bounds else 'n'}", arm,
                             [(n, arm.m) for n in names], 0, _law, bounds)  # fmt: skip
    return compiled_controller(model, arm.m, name, (), (), gains(arm.m, Kp=Kp, L=L, alpha2=alpha2),
                               {"Fu": ERRORS_AND_ESTIMATE})  # fmt: skip


SPEC = CaseSpec(7, ControllerSpec("own_rules", "own", own_block, {7: OWN}), "B", 0.1)


def test_a_law_of_ones_own_takes_values_the_papers_laws_refuse(rng):
    """The block is made with Kp = -5, L = -1, alpha2 = 1.5 (gains() checks no range) and
    computes its law: against numpy at random inputs, per joint with unequal gains."""
    Kp, L, alpha2 = -np.arange(1.0, 7.0), -np.linspace(0.5, 2.0, 6), np.linspace(1.2, 1.7, 6)
    block = own_block(ARM, Kp, L, alpha2)
    theta = THETA0_PAPER + 0.1 * rng.standard_normal(6)
    u = np.r_[theta + 0.05 * rng.standard_normal(6), rng.standard_normal(12), theta,
              rng.standard_normal(12), 0.1, 0.0, 0.0, 0.01, 0.0, 0.0]  # fmt: skip
    inp = split_inputs(u, 6)
    M0, F = nominal(ARM, inp)
    U = Kp * inp.omega_e + L * inp.theta_e * (1 + np.abs(inp.theta_e) ** alpha2) - inp.d_hat - F
    y = block.output(0.0, [], u)
    # two solves of M0 (numpy's, CasADi's), each backward stable: cond(M0) eps |F|
    bound = 64 * np.linalg.cond(M0) * np.finfo(float).eps * np.abs(F).max()
    np.testing.assert_allclose(y[6:12], F + U, rtol=0, atol=bound)


def test_a_loop_with_ones_own_law_runs_and_takes_its_values_at_run_time():
    """The case with the user's law runs, and a run-time Kp = -2 (still its own sign
    convention) is taken and changes the run; the same names on the paper's laws are
    refused by name, at construction and at run time."""
    loop = case(SPEC, T=1.0)
    first = simulate(loop)
    slower = simulate(loop, params={"Kp": -2.0})
    assert first.success and slower.success
    unstable = simulate(loop, params={"Kp": 5.0, "L": 1.0})  # the signs the paper's way
    labels = loop.system.output_labels
    theta, theta_d = (labels.index(f"{name}[0]") for name in ("theta", "theta_d"))

    def error(run):
        e = run.outputs[theta : theta + 6] - run.outputs[theta_d : theta_d + 6]
        return float(np.abs(e).max())

    assert error(first) < 0.2 < 10 * error(first) < error(unstable)
    assert error(slower) != error(first)
    with pytest.raises(ValueError, match=r"Kp must be > 0, got"):
        blocks.fismc_block(ARM, **{**blocks.TABLE2[5], "Kp": -5.0})
    with pytest.raises(ValueError, match=r"alpha2 must be in \(0, 1\), got"):
        blocks.fismc_block(ARM, **{**blocks.TABLE2[5], "alpha2": 1.5})
    with pytest.raises(ValueError, match=r"L must be > 0, got"):
        blocks.observer_block(6, L=-1.0)
    with pytest.raises(ValueError, match=r"Kp must be > 0, got"):
        simulate(case(5, T=1.0), params={"Kp": -5.0})
    with pytest.raises(ValueError, match=r"L must be > 0, got"):
        simulate(loop, params={"L": -1.0})  # the observer's L: the paper's law, shared name


def test_a_law_that_declares_its_ranges_is_held_to_them():
    """A user's law with its own range for Kp, [-10, 0): Kp = 1 refused at construction,
    -20 at run time, -5 taken; a numpy controller's `bounds` likewise."""
    own = {"Kp": (-10.0, 0.0, False, True)}
    with pytest.raises(ValueError, match=r"Kp must be in \[-10, 0\), got \[1\. "):
        own_block(ARM, 1.0, -1.0, 1.5, bounds=own)
    block = own_block(ARM, -5.0, -1.0, 1.5, bounds=own)
    assert block.params["Kp"][0] == -5.0
    spec = CaseSpec(7, ControllerSpec("own_rules_b", "own", own_block,
                                      {7: {**OWN, "bounds": own}}), "B", 0.1)  # fmt: skip
    with pytest.raises(ValueError, match=r"Kp must be in \[-10, 0\), got \[-20\.\]"):
        simulate(case(spec, T=0.5), params={"Kp": -20.0})

    def output(t, x, u, p):
        return np.zeros(12)

    made = controller_system(ARM, "c", None, output, None, (), {"Kp": -5.0}, {"Fu": ()})
    assert made.params == {"Kp": -5.0}
    with pytest.raises(ValueError, match=r"Kp must be in \[-10, 0\), got \[5\.\]"):
        controller_system(ARM, "c", None, output, None, (), {"Kp": 5.0}, {"Fu": ()}, own)


def test_gains_broadcasts_and_names_what_is_not_a_finite_number():
    out = gains(3, Kp=-5.0, alpha2=[1.5, 2.0, 2.5])
    np.testing.assert_array_equal(out["Kp"], [-5.0, -5.0, -5.0])
    np.testing.assert_array_equal(out["alpha2"], [1.5, 2.0, 2.5])
    with pytest.raises(ValueError, match="Kp must be finite"):
        gains(3, Kp=np.nan)
    with pytest.raises(ValueError, match="alpha2 must be a scalar or have 3 entries"):
        gains(3, alpha2=[1.0, 2.0])

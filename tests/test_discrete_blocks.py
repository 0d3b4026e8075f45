"""Discrete blocks fit (issue 39, item 3): `discretize` keeps a block's name, so it keeps
its place in `closed_loop`, and `simulate` with no ``dt`` picks a step that divides the
sample period and the output period, or names the steps that would."""

import control as ct
import numpy as np
import pytest

from fismc import blocks
from fismc.manipulator import Manipulator, paper_arm
from fismc.systems import (
    SolverOptions,
    closed_loop,
    digital_case,
    discretize,
    initial_state,
    interconnect,
    simulate,
)
from fismc.systems.simulate import default_step

ARM = Manipulator(paper_arm())


def _loop(controller, T):
    return closed_loop(
        reference=blocks.reference_block(ARM, horizon=T),
        plant=blocks.plant_block(ARM, delta=0.1),
        controller=controller,
        observer=discretize(blocks.observer_block(6), 0.01),
        disturbance=blocks.disturbance_block("B"),
        current=blocks.current_block(),
        end_effector=blocks.end_effector_block(ARM),
    )


def test_a_discretised_controller_keeps_its_place_and_runs_at_a_step_that_fits():
    """A digital FISMC and observer at 0.01 s wired by hand with closed_loop: no renaming,
    no dt; the step taken is 0.01 s (0.05 does not divide 0.01) and the run is the
    digital case 5 that `digital_case` builds its own way, to the last bit."""
    T = 2.0
    controller = discretize(blocks.fismc_block(ARM, **blocks.TABLE2[5]), 0.01)
    assert controller.name == "controller" and controller.dt == 0.01
    loop = _loop(controller, T)
    run = simulate(loop, T, x0=initial_state(loop))
    assert run.options.dt == 0.01
    digital = digital_case(5, 0.01, T=T)
    theirs = simulate(digital)
    assert theirs.options.dt == 0.01
    mine = {lbl: i for i, lbl in enumerate(loop.output_labels)}
    rows = [mine[lbl] for lbl in digital.system.output_labels]
    np.testing.assert_array_equal(run.outputs[rows], theirs.outputs)
    with pytest.raises(
        ValueError,
        match=r"multiple of dt = 0.05 s: a step that divides it, "
        r"such as dt = 0.01, 0.005, 0.00333333 s, works",
    ):
        simulate(loop, T, x0=initial_state(loop), dt=0.05)


@pytest.mark.parametrize(
    ("period", "t_out", "step"),
    [(0.03, 0.1, 0.01), (0.2, 0.1, 0.05), (0.12, 0.1, 0.02), (0.07, 0.1, 0.01),
     (0.25, 0.5, 0.05), (0.04, 0.1, 0.02), (0.5, 0.5, 0.05)],
)  # fmt: skip
def test_the_default_step_is_the_largest_that_divides_the_period_and_t_out(period, t_out, step):
    plant = ct.nlsys(lambda t, x, u, p: -x + u, None, states=1, inputs="u", outputs="y",
                     name="lag")  # fmt: skip
    ctrl = ct.nlsys(None, lambda t, x, u, p: -2 * u, inputs="y", outputs="u", dt=period,
                    name="gain")  # fmt: skip
    loop = interconnect([plant, ctrl], inputs=0, outputs="y")
    options = SolverOptions(t_out=t_out)
    assert default_step(loop, options) == pytest.approx(step, rel=1e-12)
    for multiple in (period, t_out):  # it divides both
        assert abs(multiple / step - round(multiple / step)) < 1e-9
    assert default_step(plant, options) == 0.05  # continuous: the default
    assert default_step(ct.ss(0.5, 1, 1, 0, dt=period), options) == 0.05  # its own dt rules
    run = simulate(loop, 1.0, x0=[1.0], t_out=t_out)
    assert run.options.dt == default_step(loop, options)
    given = simulate(loop, 1.0, x0=[1.0], t_out=t_out, dt=step / 2)
    assert given.options.dt == step / 2  # a dt given is the dt taken


def test_a_misnamed_block_is_named_with_the_way_out():
    controller = discretize(blocks.fismc_block(ARM, **blocks.TABLE2[5]), 0.01, name="pid")
    with pytest.raises(
        ValueError,
        match=r"controller is named 'pid'; give the factory "
        r"name=\.\.\., or rename\(block, name=\.\.\.\)",
    ):
        _loop(controller, 1.0)

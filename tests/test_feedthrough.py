"""Declared direct feedthrough: our blocks' declarations are true, and the loop uses them.

A declaration is checked against the block itself: an input that an output is
declared not to read is changed, and that output must not move (at random
states); an input it is declared to read must move it somewhere.
"""

import control as ct
import numpy as np
import pytest

from fismc import blocks
from fismc.blocks.declaration import declare_feedthrough, feedthrough, owned
from fismc.systems import PRIVATE_API, Evaluator, case, simulate


def random_inputs(sys, rng):
    u = rng.uniform(-0.5, 0.5, sys.ninputs)
    x = rng.uniform(-0.5, 0.5, sys.nstates)
    return x, u


def our_blocks(paper):
    return {
        "plant": blocks.plant_block(paper, delta=0.1),
        "end_effector": blocks.end_effector_block(paper),
        "observer": blocks.observer_block(6),
        "fismc": blocks.fismc_block(paper, C1=3.0, C2=5.0),
        "pd": blocks.pd_block(paper, C1=3.0, C2=5.0),
        "pid_smc": blocks.pid_smc_block(paper, C1=3.0, C2=5.0, sigma=0.5),
    }


@pytest.mark.parametrize("name", ["plant", "end_effector", "observer", "fismc", "pd", "pid_smc"])
def test_declarations_of_our_blocks_are_true(paper, rng, name):
    sys = our_blocks(paper)[name]
    assert owned(sys)
    F = feedthrough(sys)
    for _ in range(3):
        x, u = random_inputs(sys, rng)
        y = sys.output(0.0, x, u)
        for j in range(sys.ninputs):
            du = u.copy()
            du[j] += 0.3
            moved = changed(sys.output(0.0, x, du), y)
            assert not np.any(moved & ~F[:, j]), (name, sys.input_labels[j])
    # and each declared signal pair (e.g. d <- d_tau) moves somewhere: no dead declaration
    x, u = random_inputs(sys, rng)
    y = sys.output(0.0, x, u)
    seen = np.zeros_like(F)
    for j in range(sys.ninputs):
        du = u.copy()
        du[j] += 0.3
        seen[:, j] = changed(sys.output(0.0, x, du), y)
    assert by_signal(sys, seen) == by_signal(sys, F), name


def changed(y1, y0):
    """Moved by more than round-off (``Fu = F + U`` with ``U = ... - F`` cancels to 1e-16)."""
    return np.abs(y1 - y0) > 1e-9 * (1.0 + np.abs(y0))


def by_signal(sys, matrix):
    """The (output signal, input signal) pairs with any True element."""
    base = lambda lbl: lbl.partition("[")[0]  # noqa: E731
    return {(base(sys.output_labels[i]), base(sys.input_labels[j]))
            for i, j in zip(*np.nonzero(matrix), strict=True)}  # fmt: skip


def test_the_plant_declares_d_as_reading_tau_and_d_tau_only(paper):
    plant = blocks.plant_block(paper, delta=0.1)
    F = feedthrough(plant)
    rows = {lbl: F[i] for i, lbl in enumerate(plant.output_labels)}
    reads = [plant.input_labels[j] for j in np.flatnonzero(rows["d[2]"])]
    assert reads == [f"tau[{i}]" for i in range(6)] + [f"d_tau[{i}]" for i in range(6)]
    assert not rows["theta[0]"].any() and not rows["dtheta[5]"].any()


def test_every_block_of_a_case_runs_once_and_the_plant_twice():
    ev = Evaluator(case(5).system)
    names = [n.sys.name for n, _ in ev.live]
    assert sorted(names) == sorted(
        ["disturbance", "current", "reference", "observer", "controller", "end_effector"]
        + ["plant", "plant"]
    )
    (early,) = [mask for n, mask in ev.live if n.sys.name == "plant" and mask is not None]
    assert early.sum() == 12  # theta, dtheta before tau is known; d after


def test_feedthrough_of_an_interconnection_follows_the_paths():
    a = ct.ss(-1.0, [[1.0, 1.0]], [[1.0], [1.0]], [[0.0, 2.0], [0.0, 0.0]],
              inputs=["u", "v"], outputs=["y", "z"], name="a")  # fmt: skip
    gain = ct.nlsys(None, lambda t, x, u, p: 3 * u, inputs="y", outputs="w", name="gain")
    lag = ct.nlsys(lambda t, x, u, p: -x + u, None, inputs="z", outputs="q", states=1, name="lag")
    inner = ct.interconnect([a, gain, lag], inputs=["u", "v"], outputs=["w", "q", "z"])
    # w = 3 y and y reads v (D = 2); q is a state; z reads nothing
    np.testing.assert_array_equal(
        feedthrough(inner), [[False, True], [False, False], [False, False]]
    )


def test_declare_feedthrough_names_a_missing_signal():
    sys = ct.nlsys(None, lambda t, x, u, p: u, inputs="a", outputs="b", name="blk")
    with pytest.raises(ValueError, match="blk has no input 'c'"):
        declare_feedthrough(sys, {"b": ["c"]})
    with pytest.raises(ValueError, match="blk has no output 'z'"):
        declare_feedthrough(sys, {"z": ["a"]})


def test_a_declaration_removes_the_assumed_cycle():
    # y = x + n declared as reading n only: a static feedback u = -2 y is then no cycle
    plant = ct.nlsys(lambda t, x, u, p: -x + u[0], lambda t, x, u, p: x + u[1],
                     inputs=["u", "n"], outputs="y", states=1, name="plant")  # fmt: skip
    gain = ct.nlsys(None, lambda t, x, u, p: -2.0 * u, inputs="y", outputs="u", name="gain")
    loop = ct.interconnect([gain, plant], inputs="n", outputs=["y"])
    assert Evaluator(loop).generic  # assumed feedthrough: python-control's passes
    declare_feedthrough(plant, {"y": ["n"]})
    assert not Evaluator(loop).generic


def test_run_time_params_are_put_back_on_the_blocks():
    c = case(5, T=0.2)
    controller = [s for s in c.system.syslist if s.name == "controller"][0]
    before = {k: np.copy(v) for k, v in controller._current_params.items()}
    simulate(c, params={"Kp": 8.0, "delta": 0.2})
    after = controller._current_params
    assert set(after) == set(before)
    for k in before:
        np.testing.assert_array_equal(after[k], before[k])


def test_unknown_and_misshapen_params_of_our_blocks_are_refused():
    c = case(5, T=0.2)
    with pytest.raises(ValueError, match="case5 has no parameter 'kp'; its parameters are C1"):
        simulate(c, params={"kp": 100})
    with pytest.raises(ValueError, match=r"Kp must be a scalar or have shape \(6,\)"):
        simulate(c, params={"Kp": [1.0, 2.0, 3.0]})
    with pytest.raises(ValueError, match="delta must be > -1"):
        simulate(c, params={"delta": -2.0})
    with pytest.raises(ValueError, match="eps must be finite"):
        simulate(c, params={"eps": float("nan")})


def test_python_control_private_api_we_use_is_there():
    lag = ct.ss(-1, 1, 1, 0, inputs="u", outputs="y")
    probes = {
        ct.NonlinearIOSystem: ct.nlsys(lambda t, x, u, p: -x, None, states=1, inputs=0),
        ct.InterconnectedSystem: ct.interconnect([lag], inputs="u", outputs="y"),
    }
    for cls, names in PRIVATE_API.items():
        for name in names:
            assert hasattr(probes[cls], name), f"{cls.__name__}.{name}"

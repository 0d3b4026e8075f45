"""A user's blocks beside fismc's (issue 39, item 1): foreign blocks whose Python functions
CasADi can trace are compiled into the fused loop, and every loop below runs fused to the
last bit of the generic path, where each block's Python functions are called."""

import itertools

import control as ct
import numpy as np
import pytest

from fismc import blocks
from fismc.blocks.signals import labels
from fismc.manipulator import Manipulator, paper_arm
from fismc.systems import SimulationError, closed_loop, initial_state, rename, simulate
from fismc.systems.fused import fused_loop
from fismc.systems.traced import clip, traced_model

ARM = Manipulator(paper_arm())
T = 2.0
#: Per joint, below case 5's peaks over its first 2 s (5.9e3, 1.8e4, 6.9e3, 298, 2.9,
#: 0.066 N m): the clip is active on every joint.
LIMIT = np.array([5e3, 1.5e4, 5e3, 250.0, 2.5, 0.05])


def _six(name):
    """The labels of a signal of 6 entries that fismc does not know (labels() refuses it)."""
    return [f"{name}[{i}]" for i in range(6)]


def _loop(controller=None, disturbance=None, extra=(), horizon=T):
    return closed_loop(
        reference=blocks.reference_block(ARM, horizon=horizon),
        plant=blocks.plant_block(ARM, delta=0.1),
        controller=controller
        or rename(blocks.fismc_block(ARM, **blocks.TABLE2[5]), outputs={"tau": "tau_cmd"}),
        observer=blocks.observer_block(6),
        disturbance=disturbance or blocks.disturbance_block("B"),
        current=blocks.current_block(),
        end_effector=blocks.end_effector_block(ARM),
        extra=list(extra),
    )


def _saturation(fn=None, name="saturation", inputs="tau_cmd", outputs="tau"):
    return ct.nlsys(None, fn or (lambda t, x, u, p: np.clip(u, -p["limit"], p["limit"])),
                    name=name, inputs=_six(inputs),
                    outputs=labels(outputs, 6),
                    params={"limit": LIMIT})  # fmt: skip


def _same_as_generic(loop, traced, python=(), **kwargs):
    """The loop fused (or, with blocks that stay in ``python``, partly fused:
    `fismc.systems.partial`), and on the generic path: equal to the last bit."""
    x0 = initial_state(loop)
    run = simulate(loop, T, x0=x0, fused=None if python else True, **kwargs)
    generic = simulate(loop, T, x0=x0, fused=False, **kwargs)
    assert {name for name, how in run.blocks.items() if how == "traced"} == set(traced)
    assert {name for name, how in run.blocks.items() if how == "python"} == set(python)
    assert set(run.blocks.values()) - {"traced", "python"} <= {"fused", "compiled"}
    assert "fused" in run.blocks.values()
    assert set(generic.blocks.values()) <= {"compiled", "python"}
    assert run.success and generic.success
    np.testing.assert_array_equal(run.outputs, generic.outputs)
    np.testing.assert_array_equal(run.states, generic.states)
    return run


def python_only(fn):
    """``fn`` that CasADi cannot trace (it converts its input to floats), same numbers."""

    def untraceable(t, x, u, params):
        return fn(t, x, np.asarray(u, dtype=float), params)

    return untraceable


needs_numpy_dispatch = pytest.mark.skipif(
    isinstance(
        traced_model(ct.nlsys(None, lambda t, x, u, p: np.clip(u, -1, 1), inputs=1, outputs=1)), str
    ),  # fmt: skip
    reason="np.clip on CasADi symbols needs CasADi >= 3.8 (fismc.systems.traced.clip works)",
)


def _clip_limit(t, x, u, p):
    return np.clip(u, -p["limit"], p["limit"])


def _variant(fn, how):
    """``fn`` as it is (traced), or made untraceable (it stays in Python)."""
    return fn if how == "traced" else python_only(fn)


def _expect(how, *names):
    return {"traced": names, "python": ()} if how == "traced" else {"traced": (), "python": names}


@pytest.mark.parametrize("how", [pytest.param("traced", marks=needs_numpy_dispatch), "python"])
def test_the_saturation_loop_of_the_guide(how):
    """docs/blocks.md's saturation, with a per-joint limit as the block's param: the run
    clips (tau differs from tau_cmd), and a run-time limit is taken by both paths."""
    loop = _loop(extra=[_saturation(_variant(_clip_limit, how))])
    run = _same_as_generic(loop, **_expect(how, "saturation"))
    rows = loop.output_labels
    tau, cmd = rows.index("tau[0]"), rows.index("tau_cmd[0]")
    peaks = np.abs(run.outputs[tau : tau + 6]).max(axis=1)
    np.testing.assert_array_equal(peaks, LIMIT)  # every joint reaches its own limit
    assert np.abs(run.outputs[cmd : cmd + 6]).max(axis=1).min() > 1.01 * 0.05
    wider = _same_as_generic(loop, **_expect(how, "saturation"), params={"limit": 2 * LIMIT})
    assert np.abs(wider.outputs[tau : tau + 6]).max() > LIMIT.max()


def test_fismc_clip_traces_on_every_casadi_version():
    loop = _loop(extra=[_saturation(lambda t, x, u, p: clip(u, -p["limit"], p["limit"]))])
    _same_as_generic(loop, ["saturation"])


@pytest.mark.parametrize("how", ["traced", "python"])
@pytest.mark.slow  # compiles loops of their own: the whole suite runs it
def test_a_numpy_controller_replaces_the_fismc(how):
    """A PD of one's own in numpy (no model), gains per joint unequal."""
    Kp = np.array([4e4, 6e4, 3e4, 2e3, 50.0, 5.0])
    Kd = np.array([8e3, 1.2e4, 6e3, 4e2, 10.0, 1.0])

    def pd(t, x, u, p):
        e, de = u[:6] - u[12:18], u[6:12] - u[18:24]  # theta_d - theta, dtheta_d - dtheta
        return p["Kp"] * e + p["Kd"] * de

    controller = ct.nlsys(None, _variant(pd, how), name="controller", params={"Kp": Kp, "Kd": Kd},
                          inputs=labels("theta_d", 6) + labels("dtheta_d", 6)
                          + labels("theta", 6) + labels("dtheta", 6),
                          outputs=labels("tau", 6))  # fmt: skip
    fu = ct.nlsys(None, lambda t, x, u, p: np.zeros(6), name="fu", inputs=0,
                  outputs=labels("Fu", 6))  # the observer reads Fu: none here  # fmt: skip
    expect = _expect(how, "controller")
    expect["traced"] = (*expect["traced"], "fu")
    _same_as_generic(_loop(controller=controller, extra=[fu]), **expect)


@pytest.mark.parametrize("how", ["traced", "python"])
@pytest.mark.slow  # compiles loops of their own: the whole suite runs it
def test_a_foreign_disturbance_source_and_a_block_with_states(how):
    """A disturbance of t (np.sin, unequal per joint) and a first-order actuator lag with a
    time constant per joint (states, outputs = states)."""
    w = np.array([0.3, 0.5, 0.7, 1.1, 1.3, 1.7])
    source = ct.nlsys(None, lambda t, x, u, p: 0.2 * np.sin(w * t) + 0.05 * np.cos(2 * w * t),
                      name="disturbance", inputs=0, outputs=labels("d_tau", 6))  # fmt: skip
    tc = np.array([0.01, 0.02, 0.015, 0.03, 0.05, 0.04])

    def rate(t, x, u, p):
        return (u - x) / p["tc"]

    lag = ct.nlsys(_variant(rate, how), None, name="actuator", params={"tc": tc},
                   states=_six("tau_lag"), inputs=labels("tau_cmd", 6),
                   outputs=labels("tau", 6))  # fmt: skip
    expect = _expect(how, "actuator")
    expect["traced"] = (*expect["traced"], "disturbance")
    run = _same_as_generic(_loop(disturbance=source, extra=[lag]), **expect, dt=0.005)
    assert run.states.shape[0] == initial_state(_loop(extra=[lag])).size


@pytest.mark.parametrize("how", ["traced", "python"])
@pytest.mark.slow  # compiles loops of their own: the whole suite runs it
def test_a_foreign_discrete_block(how):
    """A digital actuator that holds the command it read at the last sample (dt 0.01: the
    run steps at 0.01, `default_step`)."""
    hold = ct.nlsys(_variant(lambda t, x, u, p: u, how), lambda t, x, u, p: x, name="hold",
                    dt=0.01, states=6, inputs=labels("tau_cmd", 6),
                    outputs=labels("tau", 6))  # fmt: skip
    run = _same_as_generic(_loop(extra=[hold]), **_expect(how, "hold"))
    assert run.options.dt == 0.01


ORDERS = [order if k == 0 else pytest.param(order, marks=pytest.mark.slow)
          for k, order in enumerate(itertools.permutations(range(3)))]  # fmt: skip


@pytest.mark.parametrize("order", ORDERS)
def test_an_algebraic_chain_of_foreign_static_blocks_in_every_order(order):
    """tau_cmd -> x0.5 -> a -> x2.04 -> b -> clip -> tau, the blocks listed in every order;
    the middle one stays in Python, so compiled segments run on both sides of it."""
    chain = [
        ct.nlsys(None, lambda t, x, u, p: 0.5 * u, name="half", inputs=labels("tau_cmd", 6),
                 outputs=_six("a")),
        ct.nlsys(None, python_only(lambda t, x, u, p: 2.04 * u), name="gain", inputs=_six("a"),
                 outputs=_six("b")),
        _saturation(lambda t, x, u, p: clip(u, -p["limit"], p["limit"]), inputs="b"),
    ]  # fmt: skip
    _same_as_generic(_loop(extra=[chain[i] for i in order]), ["half", "saturation"], ["gain"])


def test_a_block_that_cannot_be_traced_runs_in_python_and_the_loop_says_why():
    python_max = _saturation(lambda t, x, u, p: [max(min(v, 2e4), -2e4) for v in u])
    loop = _loop(extra=[python_max])
    why = fused_loop(loop)
    assert isinstance(why, str) and "block 'saturation' is not a fismc block" in why
    assert "cannot be traced by CasADi" in why
    run = simulate(loop, 0.5, x0=initial_state(loop))
    assert run.blocks["saturation"] == "python" and run.blocks["plant"] == "fused"
    assert run.blocks["reference"] == "fused"  # tabulated, as on the fused path
    with pytest.raises(ValueError, match="cannot run fused: block 'saturation'"):
        simulate(loop, 0.5, x0=initial_state(loop), fused=True)


def test_a_trace_that_differs_from_the_python_function_is_refused():
    """The probes catch a function that computes one thing on symbols and another on
    numbers, and a clip whose limit only the large probe reaches."""

    def two_faced(t, x, u, p):
        return 2 * u if isinstance(u, np.ndarray) else 3 * u

    assert "differs from the Python function" in traced_model(
        ct.nlsys(None, two_faced, inputs=2, outputs=2))  # fmt: skip

    def clipped_on_numbers_only(t, x, u, p):
        return np.clip(u, -2e4, 2e4) if isinstance(u, np.ndarray) else u

    why = traced_model(ct.nlsys(None, clipped_on_numbers_only, inputs=2, outputs=2))
    assert "differs from the Python function at a probe point (scale 100000)" in why


def test_a_traced_block_with_a_matrix_param_packs_it_by_rows():
    """y = K u + b with K 2x3 (unequal entries, so a transpose shows) and a run-time K."""
    K, b = np.arange(1.0, 7.0).reshape(2, 3), np.array([0.5, -0.25])
    blk = ct.nlsys(None, lambda t, x, u, p: p["K"] @ u + p["b"], inputs=3, outputs=2,
                   params={"K": K, "b": b})  # fmt: skip
    model = traced_model(blk)
    u = np.array([0.3, -1.2, 2.0])
    for values in ({"K": K, "b": b}, {"K": -K.T.reshape(2, 3), "b": b}):
        y = model.out(0.0, [], u, model.pack(values)).full().ravel()
        np.testing.assert_array_equal(y, values["K"] @ u + b)


def test_a_python_block_that_raises_stops_the_run_where_the_generic_path_stops():
    """Called back from the C steps, a block's exception ends the run at its time with the
    response so far, as on the generic path; Ctrl-C inside it is Ctrl-C."""

    def fails_late(t, x, u, p):
        if t > 0.7:
            raise ArithmeticError("the actuator table ends at 0.7 s")
        return np.clip(np.asarray(u, float), -p["limit"], p["limit"])

    loop = _loop(extra=[_saturation(fails_late)])
    x0 = initial_state(loop)
    caught = {}
    for fused in (None, False):
        with pytest.raises(SimulationError) as info:
            simulate(loop, T, x0=x0, fused=fused)
        caught[fused] = info.value
    assert isinstance(caught[None].__cause__, ArithmeticError)
    assert caught[None].time == caught[False].time == pytest.approx(0.7, abs=0.05)
    assert "the actuator table ends at 0.7 s" in str(caught[None])
    np.testing.assert_array_equal(caught[None].response.outputs, caught[False].response.outputs)

    def interrupted(t, x, u, p):
        if t > 0.3:
            raise KeyboardInterrupt
        return np.asarray(u, float)

    with pytest.raises(KeyboardInterrupt):
        simulate(_loop(extra=[_saturation(interrupted)]), T, x0=x0)


@pytest.mark.slow  # compiles loops of their own: the whole suite runs it
def test_runs_of_one_segmented_library_in_two_threads_keep_their_own_blocks():
    """Two loops of one structure whose Python blocks differ (limits 1x and 0.5x), run at
    once in two threads: each run is its own, as alone (the callback is the library's, so
    runs take turns)."""
    from concurrent.futures import ThreadPoolExecutor

    def clip_at(scale):
        return python_only(lambda t, x, u, p: np.clip(u, -scale * LIMIT, scale * LIMIT))

    loops = [_loop(extra=[_saturation(clip_at(s))]) for s in (1.0, 0.5)]
    alone = [simulate(lp, 1.0, x0=initial_state(lp)) for lp in loops]
    with ThreadPoolExecutor(2) as pool:
        together = list(pool.map(lambda lp: simulate(lp, 1.0, x0=initial_state(lp)), loops * 2))
    for a, b in zip(alone * 2, together, strict=True):
        np.testing.assert_array_equal(a.outputs, b.outputs)
    assert not np.array_equal(alone[0].outputs, alone[1].outputs)

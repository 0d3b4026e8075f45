"""The closed loop of Fig. 2 for the paper's cases (conventions §5), at the default solver."""

import control as ct
import numpy as np
import pytest

from fismc import blocks
from fismc.analysis import signal
from fismc.analysis.measures import jump_windows, steady_mask
from fismc.reproduction.claims import BAND, SMALL
from fismc.systems import Evaluator, case, closed_loop, initial_state, rename, simulate

CASES = [1, 2, 3, 4, 5]


@pytest.mark.parametrize("number", CASES)
def test_evaluator_matches_python_control_on_every_case(number, rng):
    c = case(number, T=20.0)
    x = c.x0 + 1e-3 * rng.standard_normal(c.x0.size)
    ev = Evaluator(c.system)
    dx, y = ev.evaluate(7.3, x, np.zeros(0), with_outputs=True)
    np.testing.assert_allclose(dx, c.system.dynamics(7.3, x, []), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(y, c.system.output(7.3, x, []), rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(ev.outputs(7.3, x, np.zeros(0)), y)


def test_every_spec_signal_is_an_output():
    labels = {lbl.partition("[")[0] for lbl in case(2, T=10).system.output_labels}
    spec = {
        "theta_d",
        "dtheta_d",
        "ddtheta_d",
        "theta",
        "dtheta",
        "tau",
        "d_hat",
        "d_tau",
        "u_f",
        "a_f",
        "p",
        "d",
        "s",
    }
    assert spec <= labels


def test_case_object_and_explicit_arguments_give_the_same_run():
    c = case(5, T=2.0)
    a = simulate(c)
    b = simulate(c.system, c.T, x0=c.x0)
    np.testing.assert_array_equal(a.outputs, b.outputs)


@pytest.mark.slow
@pytest.mark.parametrize("number", CASES)
def test_each_case_runs_its_300_s(number, case_response):
    r = case_response(number)
    assert r.time[-1] == pytest.approx(300.0) and len(r.time) == 3001
    assert np.all(np.isfinite(r.outputs))


@pytest.mark.slow
@pytest.mark.parametrize("number", [1, 5])
def test_position_error_stays_in_the_papers_band_after_the_start(number, case_response):
    # The paper's band, ±0.01 m (Sec. 4), at every sample of our stricter steady state
    # (from 20 s on, except 10 s after a jump of d_tau): the claims' own definitions. The
    # numbers themselves are pinned by tests/test_golden.py.
    r = case_response(number)
    keep = steady_mask(number, r.time)
    assert np.abs(signal(r, "p") - signal(r, "p_d"))[:, keep].max() <= BAND


@pytest.mark.slow
def test_observer_of_case_1_follows_the_disturbance(case_response):
    # "small" as the claims define it: below 10 % of what is estimated, here set A's
    # amplitude of 0.1 rad/s² on every joint, at every sample outside the jumps' windows
    r = case_response(1)
    keep = (r.time >= 20.0) & ~jump_windows(1, r.time)
    err = np.abs(signal(r, "d_hat") - signal(r, "d_tau"))[:, keep]
    assert err.max() < SMALL * 0.1


def paper_blocks(arm, **changes):
    parts = dict(
        reference=blocks.reference_block(arm, horizon=2.0),
        plant=blocks.plant_block(arm),
        controller=blocks.fismc_block(arm),
        end_effector=blocks.end_effector_block(arm),
        disturbance=blocks.disturbance_block("A"),
        current=blocks.current_block(),
        observer=blocks.observer_block(6),
    )
    parts.update(changes)
    return parts


def test_an_actuator_saturation_between_controller_and_plant(paper):
    limit = 500.0  # N m: below the torques the start asks for
    saturation = ct.nlsys(None, lambda t, x, u, p: np.clip(u, -limit, limit), name="saturation",
                          inputs=[f"tau_cmd[{i}]" for i in range(6)],
                          outputs=[f"tau[{i}]" for i in range(6)])  # fmt: skip
    controller = rename(blocks.fismc_block(paper), outputs={"tau": "tau_cmd"})
    loop = closed_loop(**paper_blocks(paper, controller=controller), extra=[saturation])
    r = simulate(loop, 1.0, x0=initial_state(loop))
    tau, cmd = signal(r, "tau"), signal(r, "tau_cmd")
    assert np.abs(tau).max() == pytest.approx(limit) and np.abs(cmd).max() > 2 * limit
    np.testing.assert_array_equal(tau, np.clip(cmd, -limit, limit))


def test_sensor_noise_on_theta_reaches_the_controller_not_the_end_effector(paper):
    def noisy(t, x, u, p):
        return u + 1e-3 * np.sin(40.0 * t + np.arange(6))

    sensor = ct.nlsys(None, noisy, name="sensor", inputs=[f"theta_true[{i}]" for i in range(6)],
                      outputs=[f"theta[{i}]" for i in range(6)])  # fmt: skip
    parts = paper_blocks(
        paper,
        plant=rename(blocks.plant_block(paper), outputs={"theta": "theta_true"}),
        end_effector=rename(blocks.end_effector_block(paper), inputs={"theta": "theta_true"}),
    )
    loop = closed_loop(**parts, extra=[sensor])
    r = simulate(loop, 0.5, x0=initial_state(loop))
    measured, true = signal(r, "theta"), signal(r, "theta_true")
    noise = 1e-3 * np.sin(40.0 * r.time + np.arange(6)[:, None])
    np.testing.assert_allclose(measured - true, noise, atol=1e-15)
    p_true = np.array([paper.fk(q)[:3, 3] for q in true.T]).T
    np.testing.assert_allclose(signal(r, "p"), p_true, atol=1e-12)


def test_missing_and_doubly_driven_signals_are_listed(paper):
    renamed = rename(blocks.fismc_block(paper), outputs={"tau": "tau_cmd"})
    with pytest.raises(ValueError, match=r"no block drives: plant reads tau\[0\], tau\[1\]"):
        closed_loop(**paper_blocks(paper, controller=renamed))
    echo = ct.nlsys(None, lambda t, x, u, p: u, name="echo", inputs=["p_d[0]"], outputs=["p[0]"])
    with pytest.raises(
        ValueError, match=r"driven by more than one block: p\[0\] by end_effector, echo"
    ):
        closed_loop(**paper_blocks(paper), extra=[echo])
    with pytest.raises(ValueError, match="echo has no input 'nosuch'"):
        rename(echo, inputs={"nosuch": "x"})


def test_initial_state_finds_the_reference_in_the_loop(paper):
    loop = closed_loop(**paper_blocks(paper))
    x0 = initial_state(loop)
    reference = [s for s in loop.syslist if s.name == "reference"][0]
    np.testing.assert_array_equal(x0, initial_state(loop, reference))
    # states: observer (18), controller (12), then the plant's theta and dtheta
    np.testing.assert_array_equal(x0[30:36], reference.output(0.0, [], [])[:6])
    assert not x0[36:].any() and not x0[:30].any()


def test_simulate_takes_python_control_names():
    c = case(5, T=1.0)
    ours = simulate(c.system, 1.0, x0=c.x0)
    theirs = simulate(c.system, timepts=np.linspace(0, 1, 11), initial_state=c.x0)
    np.testing.assert_array_equal(ours.outputs, theirs.outputs)
    with pytest.raises(TypeError, match="multiple values for argument 'timepts'"):
        simulate(c.system, 1.0, timepts=[0, 1])
    with pytest.raises(ValueError, match="timepts and T are the same argument"):
        simulate(c.system, timepts=[0, 1], T=1.0)


def test_a_discrete_sensor_in_extra_makes_a_sampled_data_loop():
    """closed_loop(..., extra=[sensor_block(...)]) failed with python-control's
    "incompatible timebases"; it builds the sampled-data loop now, the sensor's outputs
    held from one sample to the next."""
    from fismc.blocks import sensor_block

    c = case(5, T=0.5)
    blocks = {b.name: b for b in c.system.syslist}
    loop = closed_loop(**blocks, extra=[sensor_block(6, 0.1, 0.5)])
    r = simulate(loop, 0.5, initial_state=c.x0, dt=0.01, t_out=0.01)
    theta = r.outputs[r.output_labels.index("theta[2]")]
    held = r.outputs[r.output_labels.index("theta_m[2]")]
    for k in range(0, 40, 10):  # samples at 0, 0.1, ...: theta then, until the next
        np.testing.assert_array_equal(held[k : k + 10], theta[k])
    assert np.abs(np.diff(theta[10:20])).max() > 0  # theta moved meanwhile

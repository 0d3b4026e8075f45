"""The fused path (a loop of fismc blocks compiled whole) against the generic path,
`simulate_batch` against `simulate`, and `linearize` against finite differences."""

import control as ct
import numpy as np
import pytest

from fismc import blocks
from fismc.blocks.declaration import discretized
from fismc.manipulator import THETA0_PAPER
from fismc.systems import (
    SimulationError,
    case,
    digital_case,
    discretize,
    fused_loop,
    interconnect,
    linearize,
    simulate,
    simulate_batch,
)
from fismc.systems.fused import FusedLoop


def relative_difference(a, b):
    """Largest difference of each signal (row) relative to its scale, over all rows."""
    scale = np.maximum(np.abs(b).max(axis=1, keepdims=True), 1e-300)
    return float((np.abs(a - b) / scale).max())


def assert_same_response(fused, generic, rtol=1e-12):
    np.testing.assert_array_equal(fused.time, generic.time)
    assert fused.output_labels == generic.output_labels
    assert relative_difference(fused.outputs, generic.outputs) <= rtol
    assert relative_difference(fused.states, generic.states) <= rtol


@pytest.mark.parametrize("number", [1, 2, 3, 4, 5])
@pytest.mark.parametrize("method", ["rk4", "euler"])
def test_every_case_runs_fused_and_agrees_with_the_generic_path(number, method):
    c = case(number, T=20.0)
    assert isinstance(fused_loop(c.system), FusedLoop)
    dt = 0.05 if method == "rk4" else 0.01
    fused = simulate(c, method=method, dt=dt, fused=True)
    generic = simulate(c, method=method, dt=dt, fused=False)
    assert_same_response(fused, generic)  # measured: equal to the last bit


@pytest.mark.slow
@pytest.mark.parametrize("number", [1, 2, 3, 4, 5])
def test_the_full_cases_agree_on_both_paths(number):
    c = case(number)
    assert_same_response(simulate(c), simulate(c, fused=False))  # measured: equal to the bit


def test_run_time_params_reach_the_fused_loop_as_they_reach_the_blocks():
    c = case(5, T=10.0)
    params = {"delta": 0.17, "Kp": [9.0, 10, 11, 10, 10, 12], "amplitude": 0.5,
              "current_velocity": [0.0, 0.3, 0.0], "lambda0": 2.5}  # fmt: skip
    fused, generic = simulate(c, params=params), simulate(c, params=params, fused=False)
    assert_same_response(fused, generic)
    plain = simulate(c)
    assert relative_difference(fused.outputs, plain.outputs) > 1e-3  # they changed something


@pytest.mark.parametrize("Ts, method, dt", [
    (0.1, "rk4", 0.05),
    pytest.param(0.05, "euler", 0.01, marks=pytest.mark.slow),  # a loop of its own to compile
])  # fmt: skip
def test_a_sampled_data_loop_runs_fused_and_agrees_with_the_generic_path(Ts, method, dt):
    """The discrete controller and observer (one step of their method per sample, input
    held) compile into the loop; the generic path (`Evaluator.sample`) is the reference."""
    c = digital_case(5, Ts, T=5.0)
    blocks_ = []
    for block in c.system.syslist:  # the discrete blocks again, by ``method``
        made = discretized(block)
        if made is not None:
            block = discretize(made.source, Ts, method)
            block.name = made.source.name
        blocks_.append(block)
    outlist = [f"{b.name}.{label}" for b in blocks_ for label in b.output_labels]
    outputs = [label for b in blocks_ for label in b.output_labels]
    loop = interconnect(blocks_, outlist=outlist, outputs=outputs, inputs=0, name="sampled")
    assert isinstance(fused_loop(loop), FusedLoop)
    fused = simulate(loop, 5.0, x0=c.x0, dt=dt, t_out=dt, fused=True)
    generic = simulate(loop, 5.0, x0=c.x0, dt=dt, t_out=dt, fused=False)
    assert_same_response(fused, generic)  # measured: equal to the last bit
    held = fused.outputs[fused.output_labels.index("tau[0]")]
    steps = round(Ts / dt)
    assert np.array_equal(held[1:steps], np.repeat(held[0], steps - 1))  # zero-order hold
    assert held[steps] != held[0]


def test_every_sample_period_shares_one_sampled_library():
    one, other = (fused_loop(digital_case(5, Ts, T=1.0).system) for Ts in (0.1, 0.25))
    assert isinstance(one, FusedLoop) and one is other
    r = simulate(digital_case(5, 0.25, T=1.0), dt=0.05, t_out=0.05)
    tau = r.outputs[r.output_labels.index("tau[0]")]
    assert np.array_equal(tau[:5], np.repeat(tau[0], 5)) and tau[5] != tau[0]  # held 0.25 s


def test_a_sampled_loop_with_a_foreign_discrete_block_takes_the_generic_path():
    c = digital_case(5, 0.1, T=1.0, sigma_theta=1e-3)
    reason = fused_loop(c.system)
    assert isinstance(reason, str) and "'sensor'" in reason
    assert simulate(c, dt=0.05).success


def test_divergence_on_the_fused_path_stops_as_on_the_generic_path():
    c = case(5, T=20.0)
    top = np.abs(simulate(c).states).max()
    errors = []
    for fused in (True, False):
        with pytest.raises(SimulationError, match="diverged at t = ") as info:
            simulate(c, bound=0.999 * top, fused=fused)
        errors.append(info.value)
    a, b = errors
    assert (str(a), a.time, a.signal) == (str(b), b.time, b.signal)
    assert_same_response(a.response, b.response)
    assert not a.response.success and a.response.time[-1] < a.time


def test_a_failing_function_of_time_stops_both_paths_at_the_same_time():
    def disturbance(t):
        if t > 1.0:
            raise ValueError("no data after 1 s")
        return np.full(6, 0.01)

    c = case(blocks_case_spec(disturbance), T=3.0)
    errors = []
    for fused in (True, False):
        with pytest.raises(SimulationError, match=r"failed at t = 1\.0000 s: ValueError") as info:
            simulate(c, fused=fused)
        errors.append(info.value)
    a, b = errors
    assert a.time == b.time
    assert_same_response(a.response, b.response)


def blocks_case_spec(disturbance):
    from dataclasses import replace

    from fismc.systems import CASES

    return replace(CASES[5], disturbance=disturbance)


def test_progress_is_reported_on_the_fused_path():
    seen = []
    simulate(case(5, T=5.0), progress=lambda t, T: seen.append((t, T)))
    assert len(seen) > 50 and seen[-1] == (5.0, 5.0)
    assert all(b[0] >= a[0] for a, b in zip(seen, seen[1:], strict=False))


# --- simulate_batch --------------------------------------------------------------------------


def test_each_batch_member_equals_its_own_simulate():
    c = case(5, T=10.0)
    rng = np.random.default_rng(3)
    params = [{"delta": float(rng.uniform(0, 0.2)),
               "current_velocity": [float(rng.uniform(0, 0.3)), 0.0, 0.0]}
              for _ in range(5)]  # fmt: skip
    starts = np.array([c.x0] * 5)
    starts[:, 6:12] = rng.normal(0, 0.01, (5, 6))  # dtheta(0) != 0, one per run
    runs = simulate_batch(c, params=params, x0=starts)
    assert len(runs) == 5
    for p, x0, run in zip(params, starts, runs, strict=True):
        alone = simulate(c, params=p, x0=x0, fused=False)
        assert_same_response(run, alone, rtol=1e-9)  # measured: equal to the bit
    assert relative_difference(runs[0].outputs, runs[1].outputs) > 1e-4


def test_a_diverging_member_is_kept_and_the_others_go_on():
    c = case(5, T=5.0)
    runs = simulate_batch(c, params=[{}, {"delta": 0.1}], x0=[c.x0, c.x0 * 1e7], bound=1e6)
    assert runs[0].success and not runs[1].success and "diverged" in runs[1].message


def test_batch_input_errors_name_what_is_wrong():
    c = case(5, T=1.0)
    with pytest.raises(TypeError, match="list of dicts"):
        simulate_batch(c, params={"delta": 0.1})
    with pytest.raises(ValueError, match="delta must be > -1"):
        simulate_batch(c, params=[{"delta": -2.0}])
    with pytest.raises(ValueError, match="x0 has 3 rows, but there are 2 runs"):
        simulate_batch(c, params=[{}, {}], x0=np.zeros((3, c.system.nstates)))
    with pytest.raises(ValueError, match="workers must be an integer >= 1"):
        simulate_batch(c, params=[{}], workers=0)


def test_a_batch_of_a_system_without_a_fused_form_runs_member_by_member():
    osc = ct.nlsys(lambda t, x, u, p: [x[1], -p["k"] * x[0]], None, states=2, outputs=2,
                   inputs=0, params={"k": 1.0})  # fmt: skip
    runs = simulate_batch(osc, 3.0, params=[{"k": 1.0}, {"k": 4.0}], x0=[1.0, 0.0], dt=1e-3)
    assert runs[0].outputs[0, -1] == pytest.approx(np.cos(3.0), abs=1e-9)  # x = cos(sqrt(k) t)
    assert runs[1].outputs[0, -1] == pytest.approx(np.cos(6.0), abs=1e-9)


# --- linearize -------------------------------------------------------------------------------


def central_differences(f, x, h=1e-7):
    cols = []
    for j in range(x.size):
        e = np.zeros(x.size)
        e[j] = h
        cols.append((f(x + e) - f(x - e)) / (2 * h))
    return np.array(cols).T


def test_the_plant_linearization_matches_finite_differences(paper):
    plant = blocks.plant_block(paper, delta=0.1)
    x0 = np.r_[THETA0_PAPER + [0.1, -0.2, 0.15, 0.3, -0.1, 0.2], [0.05, -0.1, 0.2, 0.1, 0.3, -0.2]]
    u0 = np.r_[[100.0, -2e3, 500, 30, -40, 5], 0.01 * np.arange(6), 0.1, 0.05, 0, 0.01, 0, 0.02]
    lin = linearize(plant, x0, u0)
    assert lin.state_labels == plant.state_labels and lin.input_labels == plant.input_labels
    A = central_differences(lambda x: plant.dynamics(0, x, u0), x0)
    B = central_differences(lambda u: plant.dynamics(0, x0, u), u0)
    C = central_differences(lambda x: plant.output(0, x, u0), x0)
    D = central_differences(lambda u: plant.output(0, x0, u), u0)
    for exact, fd in ((lin.A, A), (lin.B, B), (lin.C, C), (lin.D, D)):
        np.testing.assert_allclose(exact, fd, rtol=0, atol=1e-5 * np.abs(fd).max())
    np.testing.assert_array_equal(lin.A[:6, 6:], np.eye(6))  # d theta / dt = dtheta
    assert np.allclose(ct.linearize(plant, x0, u0).A, lin.A, atol=1e-4 * np.abs(A).max())


def test_the_drag_gives_finite_jacobians_at_zero_relative_flow(paper):
    plant = blocks.plant_block(paper)
    x0 = np.r_[THETA0_PAPER, np.zeros(6)]
    u0 = np.r_[paper.terms(THETA0_PAPER, np.zeros(6), np.zeros(3), np.zeros(3)).H, np.zeros(12)]
    lin = linearize(plant, x0, u0)  # no current, at rest: zero relative flow everywhere
    assert np.all(np.isfinite(lin.A)) and np.all(np.isfinite(lin.B))


def test_a_closed_loop_linearization_at_a_smooth_point_matches_finite_differences():
    c = case(3, T=10.0)  # DO-PD: smooth but for the observer's powers and sign
    run = simulate(c)
    x = run.states[:, 50].copy()
    obs = [i for i, lbl in enumerate(c.system.state_labels) if lbl.startswith("observer_")]
    x[obs] += np.linspace(0.2, 0.5, len(obs))  # observer errors far from 0: a smooth point
    lin = linearize(c, x, t=run.time[50])
    A = central_differences(lambda y: c.system.dynamics(run.time[50], y, []), x, h=1e-6)
    np.testing.assert_allclose(lin.A, A, rtol=0, atol=1e-5 * np.abs(A).max())
    assert lin.nstates == c.system.nstates and lin.ninputs == 0


def test_loops_of_one_structure_run_fused_with_their_own_arms():
    """One compiled loop serves both; each run reads its own arm's numbers."""
    import dataclasses

    from fismc.manipulator import Manipulator, paper_arm

    wide = Manipulator(dataclasses.replace(paper_arm(), radius=0.2, C_D=2.0))
    plain, other = case(5, T=5.0), case(5, arm=wide, T=5.0)
    assert fused_loop(plain.system) is fused_loop(other.system)
    a, b = simulate(plain), simulate(other)
    assert_same_response(b, simulate(other, fused=False))
    assert relative_difference(a.outputs, b.outputs) > 1e-4

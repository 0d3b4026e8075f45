"""Stiff Model-Exchange FMUs with events under a variable-step implicit solver
(``method="ivp"``, ``ivp_method="BDF"`` or ``"Radau"``): Robertson's equations against an
independent solution and against fmpy's CVode, and the event kinds of the fixed-step
loop (state, step, time, stop, Zeno) under the same solver."""

import math

import fmpy
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fismc.fmu import fmu_block
from fismc.systems import SimulationError, simulate

from .test_fmu_events import _bounces, _fmpy_at

VERSIONS = ["2.0", "3.0"]
K1, K2, K3, LEVEL = 0.04, 3e7, 1e4, 0.9  # robertson.c
NOMINAL = np.array([1.0, 1e-5, 1.0])  # y2 stays below 4e-5: errors are measured in these
T_OUT = np.arange(41.0)


def _robertson(t, y):
    return [-K1 * y[0] + K3 * y[1] * y[2], K1 * y[0] - K3 * y[1] * y[2] - K2 * y[1] ** 2,
            K2 * y[1] ** 2]  # fmt: skip


def _jacobian(t, y):
    return [[-K1, K3 * y[2], K3 * y[1]], [K1, -K3 * y[2] - 2 * K2 * y[1], -K3 * y[1]],
            [0.0, 2 * K2 * y[1], 0.0]]  # fmt: skip


@pytest.fixture(scope="module")
def reference():
    """Robertson's y at 0, 1, ..., 40 s and the time y1 falls through 0.9, by SciPy's Radau
    on the equations written here, with the analytic Jacobian, at rtol 1e-13: its own
    error, against BDF at the same tolerance, is 5e-12 (in NOMINAL units) and 3e-11 s."""
    sol = solve_ivp(
        _robertson,
        (0.0, 40.0),
        [1.0, 0.0, 0.0],
        method="Radau",
        jac=_jacobian,
        rtol=1e-13,
        atol=1e-18,
        t_eval=T_OUT,
        events=lambda t, y: y[0] - LEVEL,
    )
    return sol.y, float(sol.t_events[0][0])


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("method", ["BDF", "Radau"])
def test_robertsons_stiff_equations_run_and_match_an_independent_solution(
    fmus, reference, version, method
):
    block = fmu_block(fmus("robertson", version), kind="me")
    rtol = 1e-8
    r = simulate(block, 40.0, x0=block.x0, method="ivp", ivp_method=method, ivp_rtol=rtol,
                 ivp_atol=rtol * NOMINAL[1], dt=40.0, t_out=1.0)  # fmt: skip
    y, crossing = reference
    # a stable stiff problem's global error follows the local tolerance within a small
    # factor (measured 5.0 rtol for BDF, 0.2 for Radau): 10 rtol, in nominal units
    error = np.abs(r.outputs[:3] - y) / NOMINAL[:, None]
    assert error.max() <= 10 * rtol
    # the event: where y1, falling at 0.0165 /s, is off by at most 10 rtol
    assert [(e.kind, e.indicator) for e in r.events] == [("state", 0)]
    assert r.events[0].time == pytest.approx(crossing, abs=10 * rtol / 0.0165)
    np.testing.assert_array_equal(r.outputs[4], r.time > r.events[0].time)  # converted
    np.testing.assert_array_equal(r.outputs[3], r.time > r.events[0].time)  # crossings


def test_robertson_matches_fmpys_cvode_and_fixed_step_rk4_diverges(fmus, reference):
    path = fmus("robertson", "2.0")
    block = fmu_block(path, kind="me")
    rtol = 1e-8
    ours = simulate(block, 40.0, x0=block.x0, method="ivp", ivp_method="BDF", ivp_rtol=rtol,
                    ivp_atol=rtol * NOMINAL[1], dt=40.0, t_out=1.0)  # fmt: skip
    # fmpy's CVode (BDF, root finding) with its absolute tolerance rtol times the nominals
    cvode = _fmpy_at(
        fmpy.simulate_fmu(
            str(path),
            fmi_type="ModelExchange",
            stop_time=40.0,
            output_interval=1.0,
            relative_tolerance=rtol,
        ),
        T_OUT,
    )
    theirs = np.array([cvode["y1"], cvode["y2"], cvode["y3"]])
    y, _ = reference
    assert (np.abs(theirs - y) / NOMINAL[:, None]).max() <= 50 * rtol  # measured 21 rtol
    assert (np.abs(ours.outputs[:3] - theirs) / NOMINAL[:, None]).max() <= 60 * rtol
    np.testing.assert_array_equal(ours.outputs[3], cvode["crossings"])
    np.testing.assert_array_equal(ours.outputs[4], cvode["converted"])
    # the stiffness: eigenvalues to -1e4 /s, past RK4's stability at a step of 0.01 s
    with pytest.raises(SimulationError, match=r"diverged at t = 0\.0100 s: state y1"):
        simulate(block, 40.0, x0=block.x0, dt=0.01)


@pytest.mark.parametrize("method", ["BDF", "Radau"])
def test_the_bouncing_ball_under_a_variable_step_solver(fmus, method):
    """State events on the dense output, the step event that rests the ball at the first
    step's end after its slow bounce, as in fmpy's CVode loop."""
    ball = fmu_block(fmus("bouncing_ball", "3.0"), kind="me")
    r = simulate(ball, 2.0, x0=ball.x0, method="ivp", ivp_method=method, ivp_rtol=1e-10,
                 ivp_atol=1e-12, dt=0.1, t_out=0.01)  # fmt: skip
    times, _ = _bounces()
    assert [e.kind for e in r.events] == ["state"] * times.size + ["step"]
    located = np.array([e.time for e in r.events[:-1]])
    # the flight between bounces is a parabola: the error is the solver's, 1e-10 of
    # heights and speeds of order 1, each bounce's carried to the next (measured 8e-10 s)
    np.testing.assert_allclose(located, times, rtol=0, atol=1e-8)
    rest = r.events[-1].time
    assert times[-1] < rest < times[-1] + 0.1
    after = r.time > rest
    np.testing.assert_array_equal(r.outputs[:2, after], 0.0)
    np.testing.assert_array_equal(r.outputs[3], r.time >= rest)


def test_a_stair_and_a_zeno_ball_under_a_variable_step_solver(fmus):
    stair = fmu_block(fmus("stair", "2.0"), kind="me")
    r = simulate(stair, 12.0, method="ivp", ivp_method="BDF", dt=0.05, t_out=0.05)
    assert r.success and r.message == "stair asked to stop at t = 9 s" and r.time[-1] == 9.0
    np.testing.assert_array_equal(r.outputs[0], np.minimum(np.floor(r.time + 1e-9) + 1, 9))
    assert [(e.time, e.kind) for e in r.events] == [
        *((float(k), "time") for k in range(1, 10)), (9.0, "stop")]  # fmt: skip
    ball = fmu_block(fmus("bouncing_ball", "2.0"), kind="me", start_values={"v_min": 0.0})
    with pytest.raises(SimulationError, match="accumulate") as caught:
        simulate(ball, 3.0, x0=ball.x0, method="ivp", ivp_method="Radau", dt=0.01)
    assert caught.value.time == pytest.approx(3 * math.sqrt(2 / 9.81), abs=1e-6)

"""The closed loop of Fig. 2 for the paper's cases (SPEC §5), at the default solver."""

import numpy as np
import pytest

from fismc.analysis import signal
from fismc.systems import Evaluator, case, simulate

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


def _position_error(r):
    return np.linalg.norm(signal(r, "p") - signal(r, "p_d"), axis=0)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("number", "jumps", "bound"),
    # measured 0.30 mm (case 1) and 0.040 mm (case 5)
    [(1, (50.0, 150.0), 0.9e-3), (5, (), 0.12e-3)],
)
def test_position_error_stays_small_after_the_start(number, jumps, bound, case_response):
    r = case_response(number)
    keep = r.time >= 20.0
    for jump in jumps:
        keep &= ~((r.time >= jump) & (r.time < jump + 10.0))
    assert _position_error(r)[keep].max() < bound


@pytest.mark.slow
def test_observer_of_case_1_follows_the_disturbance(case_response):
    r = case_response(1)
    keep = ((r.time >= 60) & (r.time < 150)) | (r.time >= 160)
    err = np.abs(signal(r, "d_hat") - signal(r, "d_tau"))[:, keep]
    assert err.max() < 7e-4  # measured 2.3e-4

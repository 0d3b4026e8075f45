"""Each block of Fig. 2 alone, through ``dynamics`` and ``output`` on hand-made inputs."""

import control as ct
import numpy as np
import pytest

from fismc import blocks
from fismc.blocks import PathPoint, sat, sat_power, sig
from fismc.manipulator import THETA0_PAPER
from fismc.systems import simulate

CURRENT = np.array([0.1, 0.0, 0.0, 0.01, 0.0, 0.0])


# -- switching functions (conventions §1) -------------------------------------------------------
def test_sig_on_edge_values():
    np.testing.assert_allclose(sig(np.array([-8.0, 0.0, 8.0]), 1 / 3), [-2.0, 0.0, 2.0])
    assert sig(0.0, 0.5) == 0.0


def test_sat_inside_at_and_outside_the_boundary_layer():
    eps = 0.3
    np.testing.assert_allclose(sat([0.0, 0.1, -0.1], eps), np.tanh([0.0, 0.1, -0.1]))
    np.testing.assert_array_equal(sat([eps, -eps, 2.0, -5.0], eps), [1.0, -1.0, 1.0, -1.0])
    just_inside = np.nextafter(eps, 0.0)
    assert sat(just_inside, eps) == pytest.approx(np.tanh(0.3))  # 0.291: the jump of eq. (15)


def test_continuous_sat_is_continuous_at_eps():
    eps = 0.3
    inside = sat(np.nextafter(eps, 0.0), eps, continuous=True)
    assert inside == pytest.approx(1.0, abs=1e-12)
    assert sat(eps, eps, continuous=True) == 1.0


def test_sat_power_uses_sat_for_the_sign():
    assert sat_power(-0.8, 2 / 3, 0.3) == pytest.approx(-(0.8 ** (2 / 3)))
    assert sat_power(0.1, 1 / 3, 0.3) == pytest.approx(0.1 ** (1 / 3) * np.tanh(0.1))


# -- reference -----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def reference(paper):
    return blocks.reference_block(paper, horizon=40.0)


@pytest.mark.parametrize("t", [0.0, 3.1234567, 17.77, 39.99])
def test_reference_is_exact_between_grid_points(reference, paper, t):
    y = reference.output(t, [], [])
    T = paper.fk(y[:6])
    np.testing.assert_allclose(T[:3, 3], y[18:21], atol=1e-8)
    np.testing.assert_allclose(T[:3, :3], np.eye(3), atol=1e-8)
    np.testing.assert_allclose(y[18:21], blocks.circle_path()(t).position)


def test_reference_derivatives_are_consistent(reference):
    t, h = 12.345, 1e-4
    y, yp, ym = (reference.output(s, [], []) for s in (t, t + h, t - h))
    np.testing.assert_allclose(y[6:12], (yp[:6] - ym[:6]) / (2 * h), atol=1e-9)
    np.testing.assert_allclose(y[12:18], (yp[6:12] - ym[6:12]) / (2 * h), atol=1e-9)


def test_reference_follows_a_user_path_with_orientation(paper):
    def path(t):  # straight line, rotating slowly about z
        angle = 0.01 * t
        c, s = np.cos(angle), np.sin(angle)
        return PathPoint(
            position=np.array([10.72 - 0.01 * t, 0.02 * t, 1.0]),
            velocity=np.array([-0.01, 0.02, 0.0]),
            acceleration=np.zeros(3),
            rotation=np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]]),
            angular_velocity=np.array([0, 0, 0.01]),
        )

    ref = blocks.reference_block(paper, path=path, horizon=20.0)
    y = ref.output(13.3, [], [])
    T = paper.fk(y[:6])
    np.testing.assert_allclose(T[:3, 3], path(13.3).position, atol=1e-8)
    np.testing.assert_allclose(T[:3, :3], path(13.3).rotation, atol=1e-8)
    np.testing.assert_allclose(
        paper.jacobian(y[:6]) @ y[6:12], [-0.01, 0.02, 0, 0, 0, 0.01], atol=1e-10
    )


def _paper_circle_in_python(t):
    """The paper's circle as a plain Python path (not a CirclePath): the block evaluates it
    in Python and hands the poses to the compiled loop."""
    w, r = np.pi / 160, 10.0
    c, s = np.cos(w * t), np.sin(w * t)
    return PathPoint(np.array([0.72 + r * c, r * s, 1.0]), r * w * np.array([-s, c, 0.0]),
                     -r * w**2 * np.array([c, s, 0.0]))  # fmt: skip


def test_a_python_path_and_the_compiled_circle_give_one_reference(paper, reference):
    """Two evaluations of the path (numpy's trig and the compiled code's) meet one IK:
    both solve the pose to tol = 1e-12 from seeds as close, so the joints agree to
    2 tol / sigma_min(J) (sigma_min > 0.5 along the path: 4e-12), the positions to the
    round-off of a 10-m circle (1e-14 m)."""
    ref = blocks.reference_block(paper, path=_paper_circle_in_python, horizon=40.0)
    for t in (0.0, 3.1234567, 17.77, 39.99):
        ours, compiled = ref.output(t, [], []), reference.output(t, [], [])
        sigma = np.linalg.svd(paper.jacobian(compiled[:6]))[1].min()
        assert sigma > 0.5
        np.testing.assert_allclose(ours[:6], compiled[:6], rtol=0, atol=2e-12 / sigma)
        np.testing.assert_allclose(ours[18:], compiled[18:], rtol=0, atol=1e-14)


def test_the_reference_loop_runs_the_same_steps_without_a_compiler(paper, monkeypatch):
    """c/reference.h and its Python twin (CasADi's virtual machine, where no compiler is)
    take the same steps: grid and table agree to the last bits of libm's trig."""
    from fismc.blocks.reference import reference_table
    from fismc.native import reference as native

    table = reference_table(blocks.reference_block(paper, horizon=5.0))
    compiled = native.reference_kernel(6)
    monkeypatch.setattr(native, "library", lambda *args, **kwargs: None)
    python = native.ReferenceKernel(6)
    assert compiled.compiled and not python.compiled
    times = np.array([0.0, 0.01, 1.234, 4.99, 5.0])
    rows = [k.table(table.setting, table.grid, table.seeds, table.rates, times)
            for k in (compiled, python)]  # fmt: skip
    assert [r[1] for r in rows] == [0, 0]
    np.testing.assert_allclose(rows[1][0], rows[0][0], rtol=1e-14, atol=1e-14)
    seeds, rates = np.zeros_like(table.seeds), np.zeros_like(table.rates)
    seeds[0] = paper.params.q_start
    status, at, err = python.grid(table.setting, table.grid, seeds, rates, 0, len(seeds))
    assert status == 0 and at == len(seeds) - 1 and err < 1e-12
    np.testing.assert_allclose(seeds, table.seeds, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(rates, table.rates, rtol=1e-14, atol=1e-14)


def test_a_reference_past_its_path_names_the_time_in_the_table(paper, reference):
    from fismc.blocks.declaration import time_table
    from fismc.manipulator import IKError

    rows, failed = time_table(reference)(np.array([1.0, 2.0, 2.0, 41.0, 3.0]))
    assert failed[0] == 3 and isinstance(failed[1], IKError) and "41 s is outside" in str(failed[1])
    np.testing.assert_array_equal(rows[1], rows[2])
    np.testing.assert_array_equal(rows[0], reference.output(1.0, [], []))


# -- plant ---------------------------------------------------------------------------------
def test_plant_feels_the_lumped_disturbance_it_is_given(paper, rng):
    delta = 0.1
    plant = blocks.plant_block(paper, delta=delta)
    q, dq = THETA0_PAPER + 0.1 * rng.standard_normal(6), 0.1 * rng.standard_normal(6)
    tau, d_tau = 1000 * rng.standard_normal(6), 0.1 * rng.standard_normal(6)
    x, u = np.r_[q, dq], np.r_[tau, d_tau, CURRENT]
    ddq = plant.dynamics(0.0, x, u)[6:]
    t = paper.terms(q, dq, CURRENT[:3], CURRENT[3:])
    # eq. (2) with Delta = delta * nominal: (1 + delta)(M0 ddq + H0) = tau + M0 d_tau
    np.testing.assert_allclose((1 + delta) * (t.M @ ddq + t.H), tau + t.M @ d_tau, rtol=1e-9)
    d = plant.output(0.0, x, u)[12:]
    np.testing.assert_allclose(d, ddq - np.linalg.solve(t.M, tau - t.H), atol=1e-9)


# -- observer ------------------------------------------------------------------------------
def _observer_on_integrator(d_of_t):
    """The observer on omega_e' = Fu + d with Fu = 0, in one python-control loop."""
    truth = ct.nlsys(
        lambda t, x, u, p: d_of_t(t),
        lambda t, x, u, p: np.r_[x, d_of_t(t)],
        inputs=0,
        states=["w"],
        outputs=["dtheta[0]", "d[0]"],
        name="truth",
    )
    zero = ct.nlsys(
        None, lambda t, x, u, p: [0.0, 0.0], inputs=0, outputs=["dtheta_d[0]", "Fu[0]"], name="zero"
    )
    obs = blocks.observer_block(m=1)
    return ct.interconnect(
        [truth, zero, obs], inputs=0, outputs=["d[0]", "d_hat[0]", "z0[0]", "z2[0]"]
    )


def test_observer_reaches_a_constant_disturbance_in_finite_time():
    loop = _observer_on_integrator(lambda t: np.array([0.2]))
    r = simulate(loop, 10.0, dt=0.005)
    err = np.abs(r.outputs[1] - r.outputs[0])
    assert err[r.time <= 1.0].max() > 0.05  # it starts far off ...
    converged = r.time[np.flatnonzero(err > 1e-5)[-1] + 1]
    assert converged < 5.0  # ... and is exact (to the step) after a finite time
    assert err[r.time >= 5.0].max() < 1e-5


def test_observer_tracks_a_slow_sinusoid():
    loop = _observer_on_integrator(lambda t: np.array([0.1 * np.sin(0.2 * t)]))
    r = simulate(loop, 40.0, dt=0.005)
    late = r.time >= 20.0
    assert np.abs(r.outputs[1] - r.outputs[0])[late].max() < 1e-4
    np.testing.assert_allclose(r.outputs[3][late], 0.02 * np.cos(0.2 * r.time[late]), atol=1e-3)


# -- controllers ---------------------------------------------------------------------------
def test_computed_torque_when_on_the_reference(paper):
    """With zero errors and d_hat = 0 every law gives tau = M0 ddtheta_d + H0."""
    q, ddq_d = THETA0_PAPER, np.full(6, 0.01)
    u = np.concatenate([q, np.zeros(6), ddq_d, q, np.zeros(6), np.zeros(6), CURRENT])
    t = paper.terms(q, np.zeros(6), CURRENT[:3], CURRENT[3:])
    expected = t.M @ ddq_d + t.H
    for ctrl in (blocks.fismc_block(paper), blocks.pd_block(paper), blocks.pid_smc_block(paper)):
        x = np.zeros(ctrl.nstates)
        np.testing.assert_allclose(ctrl.output(0.0, x, u)[:6], expected, rtol=1e-9)


@pytest.mark.parametrize(
    ("factory", "gain", "value"),
    [
        ("fismc_block", "C1", 0.0),
        ("fismc_block", "C2", -1.0),
        ("fismc_block", "Kp", 0.0),
        ("fismc_block", "Kw", -0.1),
        ("fismc_block", "alpha2", 1.0),
        ("fismc_block", "alpha2", 0.0),
        ("fismc_block", "varpi2", 2.0),
        ("fismc_block", "varpi2", 1.0),
        ("fismc_block", "eps", 0.0),
        ("pd_block", "C1", 0.0),
        ("pid_smc_block", "C2", 0.0),
        ("pid_smc_block", "sigma", -1.0),
        ("pid_smc_block", "eps", -0.3),
    ],
)
def test_bad_gains_name_the_parameter(paper, factory, gain, value):
    with pytest.raises(ValueError, match=gain):
        getattr(blocks, factory)(paper, **{gain: value})


@pytest.mark.parametrize("name", ["L", "lambda0", "lambda2"])
def test_bad_observer_parameters(name):
    with pytest.raises(ValueError, match=name):
        blocks.observer_block(**{name: 0.0})


def test_gains_accept_vectors_and_diagonal_matrices(paper):
    ctrl = blocks.fismc_block(paper, Kp=np.diag([1.0, 2, 3, 4, 5, 6]), C1=[1, 2, 3, 4, 5, 6])
    np.testing.assert_array_equal(ctrl.params["Kp"], [1, 2, 3, 4, 5, 6])
    with pytest.raises(ValueError, match="Kp must have 6 entries|Kp must be a scalar"):
        blocks.fismc_block(paper, Kp=[1.0, 2.0])


# -- disturbance, current, end effector ----------------------------------------------------
def test_disturbance_windows():
    a = blocks.disturbance_block("A")
    assert not a.output(49.9, [], []).any() and not a.output(150.1, [], []).any()
    np.testing.assert_allclose(a.output(100.0, [], []), blocks.set_a(100.0))
    b = blocks.disturbance_block("B")
    np.testing.assert_allclose(b.output(0.0, [], []), [0, 0.1, 0, 0.5, 0, 1.0])


def test_disturbance_rejects_bad_input():
    with pytest.raises(ValueError, match="disturbance must be one of"):
        blocks.disturbance_block("C")
    with pytest.raises(ValueError, match="must return 6 values"):
        blocks.disturbance_block(lambda t: np.zeros(3))


def test_end_effector_block_matches_fk(paper, rng):
    q = rng.uniform(-1, 1, 6)
    np.testing.assert_allclose(
        blocks.end_effector_block(paper).output(0, [], q), paper.fk(q)[:3, 3]
    )


def test_blocks_work_for_another_number_of_joints(second):
    ctrl = blocks.fismc_block(second)
    plant = blocks.plant_block(second)
    assert ctrl.ninputs == 6 * 4 + 6 and plant.nstates == 8


def test_symbolic_switching_matches_the_numpy_definitions(rng):
    import casadi as cs

    from fismc.model import controllers, switching

    x, p, e, c = cs.SX.sym("x"), cs.SX.sym("p"), cs.SX.sym("e"), cs.SX.sym("c")
    sp = cs.Function("sp", [x, p, e, c], [switching.sat_power(x, p, e, c)])
    s = np.r_[rng.normal(0, 0.3, 20), 0.3, -0.3, 0.0, 0.2999, -0.3001]
    for power in (1 / 3, 2 / 3):
        for continuous in (False, True):
            got = np.array([float(sp(v, power, 0.3, continuous)) for v in s])
            np.testing.assert_allclose(got, sat_power(s, power, 0.3, continuous), rtol=1e-14)
    th, om = rng.normal(0, 0.1, 6), rng.normal(0, 0.1, 6)
    rate = cs.Function("rate", [x, e], [controllers.surface_rate(x, e, 3.0, 4.0, 7 / 8, 9 / 8)])
    expected = 4 * (sig(om, 7 / 8) + sig(om, 9 / 8)) + 3 * (sig(th, 7 / 9) + sig(th, 9 / 7))
    got = [float(rate(a, b)) for a, b in zip(th, om, strict=True)]
    np.testing.assert_allclose(got, expected, rtol=1e-14)


def test_integrals_of_different_meaning_have_different_names_and_units(paper):
    from fismc.blocks import SIGNALS

    fismc = blocks.fismc_block(paper)
    pid = blocks.pid_smc_block(paper)
    assert "integral[0]" in fismc.state_labels and "theta_e_integral[0]" in pid.state_labels
    assert SIGNALS["integral"].unit == "rad/s"  # the integral of eq. (4): rad/s
    assert SIGNALS["theta_e_integral"].unit == "rad.s"  # int theta_e dt of eq. (18)
    from fismc.blocks.parameters import DESCRIPTIONS

    assert (
        DESCRIPTIONS["Kp"][0] == "rad^(1/3)/s^(4/3)"
        and DESCRIPTIONS["Kw"][0] == "rad^(2/3)/s^(8/3)"
    )

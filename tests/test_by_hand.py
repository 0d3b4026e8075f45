"""The equations by hand: each expected value is computed here from docs/conventions.md.

Nothing of the package's own helpers (``sig``, ``sat``, the exponent rule) is used
to build an expected value; the gains are unequal (C1 != C2, one per joint) and
the sliding variables fall on both sides of the boundary layer, so a swapped
gain, a wrong exponent or a wrong branch shows.
"""

import control as ct
import numpy as np
import pytest

from fismc import blocks
from fismc.analysis import table3_metrics
from fismc.manipulator import THETA0_PAPER

CURRENT = np.array([0.1, 0.0, 0.0, 0.01, 0.0, 0.0])


def sig(x, p):
    """conventions §1: sign(x) |x|^p."""
    return np.sign(x) * np.abs(x) ** p


def sat(s, eps):
    """conventions §1, eq. (15): tanh(s) inside |s| < eps, sign(s) outside."""
    return np.where(np.abs(s) < eps, np.tanh(s), np.sign(s))


#: per-joint gains, all different, C1 != C2
C1 = np.array([1.5, 2.0, 2.5, 3.0, 3.5, 4.0])
C2 = np.array([6.0, 5.5, 5.0, 4.5, 4.2, 3.9])
KP = np.array([7.0, 8.0, 9.0, 10.0, 11.0, 12.0])
KW = np.array([0.02, 0.03, 0.04, 0.05, 0.06, 0.07])
EPS = 0.3
#: integral states that put s on both sides of eps (|s| = 0.05 ... 1.2)
INTEGRAL = np.array([0.05, -0.1, 0.5, -0.7, 0.2, 1.2])


def controller_inputs(paper, rng):
    q_d = THETA0_PAPER + 0.05 * rng.standard_normal(6)
    parts = dict(
        theta_d=q_d,
        dtheta_d=0.01 * rng.standard_normal(6),
        ddtheta_d=0.001 * rng.standard_normal(6),
        theta=q_d + 0.02 * rng.standard_normal(6),
        dtheta=0.001 * rng.standard_normal(6),
        d_hat=0.05 * rng.standard_normal(6),
    )
    u = np.concatenate([*parts.values(), CURRENT])
    t = paper.terms(parts["theta"], parts["dtheta"], CURRENT[:3], CURRENT[3:])
    F = -np.linalg.solve(t.M, t.H) - parts["ddtheta_d"]  # eq. (6)
    return parts, u, t.M, F


def test_fismc_by_hand_with_per_joint_gains_and_both_branches_of_sat(paper, rng):
    # conventions §2, alpha2 = 0.8, varpi2 = 1.2: alpha1 = 0.8 / 1.2 = 2/3, varpi1 = 1.2 / 0.8 = 3/2
    ctrl = blocks.fismc_block(paper, C1=C1, C2=C2, alpha2=0.8, varpi2=1.2, Kp=KP, Kw=KW, eps=EPS)
    p, u, M0, F = controller_inputs(paper, rng)
    w = np.array([0.01, -0.02, 0.03, -0.04, 0.05, -0.06])
    x = np.r_[INTEGRAL, w]
    th, om = p["theta"] - p["theta_d"], p["dtheta"] - p["dtheta_d"]
    s = om + INTEGRAL  # eq. (4)
    assert np.any(np.abs(s) < EPS) and np.any(np.abs(s) > EPS)
    rate = C2 * (sig(om, 0.8) + sig(om, 1.2)) + C1 * (sig(th, 2 / 3) + sig(th, 1.5))
    U = -rate - p["d_hat"] - F - KP * np.abs(s) ** (2 / 3) * sat(s, EPS) + w  # eqs. (10), (15)
    y = ctrl.output(0.0, x, u)
    np.testing.assert_allclose(y[:6], M0 @ U, rtol=1e-10)
    np.testing.assert_allclose(y[6:12], F + U, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(y[12:18], s, rtol=1e-14)
    dx = ctrl.dynamics(0.0, x, u)
    np.testing.assert_allclose(dx[:6], rate, rtol=1e-12)
    np.testing.assert_allclose(dx[6:], -KW * np.abs(s) ** (1 / 3) * sat(s, EPS), rtol=1e-12)


def test_pid_smc_by_hand_with_per_joint_gains_and_both_branches_of_sat(paper, rng):
    ctrl = blocks.pid_smc_block(paper, C1=C1, C2=C2, sigma=0.7, eps=EPS)
    p, u, M0, F = controller_inputs(paper, rng)
    th, om = p["theta"] - p["theta_d"], p["dtheta"] - p["dtheta_d"]
    s = om + C2 * th + C1 * INTEGRAL  # eq. (18)
    assert np.any(np.abs(s) < EPS) and np.any(np.abs(s) > EPS)
    U = -C2 * om - C1 * th - p["d_hat"] - F - 0.7 * sat(s, EPS)  # eq. (17)
    y = ctrl.output(0.0, INTEGRAL, u)
    np.testing.assert_allclose(y[:6], M0 @ U, rtol=1e-10)
    np.testing.assert_allclose(y[12:18], s, rtol=1e-14)
    np.testing.assert_allclose(ctrl.dynamics(0.0, INTEGRAL, u), th, rtol=1e-14)


def test_pd_by_hand_with_per_joint_gains(paper, rng):
    p, u, M0, F = controller_inputs(paper, rng)
    om, th = p["dtheta"] - p["dtheta_d"], p["theta"] - p["theta_d"]
    U = -C2 * om - C1 * th - p["d_hat"] - F  # eq. (16)
    y = blocks.pd_block(paper, C1=C1, C2=C2).output(0.0, [], u)
    np.testing.assert_allclose(y[:6], M0 @ U, rtol=1e-10)
    np.testing.assert_allclose(y[6:12], F + U, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_observer_eq_8_by_hand_with_fu(seed):
    lam0, lam1, lam2, L = 2.7, 1.3, 0.9, 0.25
    obs = blocks.observer_block(6, lambda0=lam0, lambda1=lam1, lambda2=lam2, L=L)
    rng = np.random.default_rng(seed)
    z0, z1, z2 = (rng.uniform(-0.5, 0.5, 6) for _ in range(3))
    dtheta, dtheta_d, Fu = (
        rng.uniform(-0.3, 0.3, 6),
        rng.uniform(-0.3, 0.3, 6),
        rng.uniform(-2, 2, 6),
    )
    omega_e = dtheta - dtheta_d
    v0 = -lam0 * L ** (1 / 3) * sig(z0 - omega_e, 2 / 3) + z1
    v1 = -lam1 * L ** (1 / 2) * sig(z1 - v0, 1 / 2) + z2
    expected = np.concatenate([v0 + Fu, v1, -lam2 * L * np.sign(z2 - v1)])
    dz = obs.dynamics(0.0, np.concatenate([z0, z1, z2]), np.concatenate([dtheta, dtheta_d, Fu]))
    np.testing.assert_allclose(dz, expected, rtol=1e-13, atol=1e-15)
    np.testing.assert_array_equal(obs.output(0.0, np.r_[z0, z1, z2], np.zeros(18))[6:12], z1)


TIMES = [0.0, 37.3, 50.0, 81.9, 150.0, 150.1, 233.3]


@pytest.mark.parametrize("t", TIMES)
def test_disturbance_sets_against_spec(t):
    on_a = 50.0 <= t <= 150.0
    set_a = np.array([
        0.1 * np.sin(0.15 * t) + 0.03, 0.1 * np.cos(0.2 * t), 0.1 * np.sin(0.2 * t) + 0.01,
        0.1 * np.cos(0.2 * t), 0.1 * np.sin(0.15 * t) + 0.02, 0.1 * np.cos(0.15 * t),
    ]) * on_a  # fmt: skip
    set_b = np.array([
        0.8 * np.sin(0.15 * t), 0.1 * np.cos(0.2 * t), 0.1 * np.sin(0.2 * t),
        0.5 * np.cos(0.2 * t), 0.1 * np.sin(0.2 * t), np.cos(0.15 * t),
    ])  # fmt: skip
    np.testing.assert_allclose(blocks.disturbance_block("A").output(t, [], []), set_a, atol=1e-15)
    np.testing.assert_allclose(blocks.disturbance_block("B").output(t, [], []), set_b, atol=1e-15)


@pytest.fixture(scope="module")
def reference(paper):
    return blocks.reference_block(paper, horizon=300.0)


@pytest.mark.parametrize("t", [0.0, 37.3, 80.0, 160.0, 251.7])
def test_reference_follows_spec_circle(paper, reference, t):
    y = reference.output(t, [], [])
    w = np.pi / 160  # conventions §4
    p_d = np.array([10 * np.cos(w * t) + 0.72, 10 * np.sin(w * t), 1.0])
    v_d = 10 * w * np.array([-np.sin(w * t), np.cos(w * t), 0.0])
    np.testing.assert_allclose(y[18:21], p_d, atol=1e-12)
    np.testing.assert_allclose(paper.fk(y[:6])[:3, 3], p_d, atol=1e-9)  # IK of p_d
    twist = paper.jacobian(y[:6]) @ y[6:12]
    np.testing.assert_allclose(twist, np.r_[v_d, 0, 0, 0], atol=1e-9)


def test_eq_19_on_a_response_built_by_hand():
    t = np.arange(3001) * 0.1
    e_x = 0.01 * np.sin(2 * np.pi * t / 10)  # 30 whole periods in 0 ... 299.9 s: RMS 0.01/sqrt 2
    e_y = np.full(t.size, -0.002)
    e_z = 0.003 * (-1.0) ** np.arange(t.size)
    err = np.zeros((6, t.size))
    err[2], err[5] = 0.03, -0.04  # ||d_hat - d|| = 0.05 at every sample
    d = np.sin(t)[None, :] * np.ones((6, 1))
    labels = ([f"p[{i}]" for i in range(3)] + [f"p_d[{i}]" for i in range(3)]
              + [f"d_hat[{i}]" for i in range(6)] + [f"d[{i}]" for i in range(6)]
              + [f"z0[{i}]" for i in range(6)])  # fmt: skip
    y = np.vstack([e_x + 1.0, e_y + 2.0, e_z + 3.0, np.ones(t.size), 2 * np.ones(t.size),
                   3 * np.ones(t.size), d + err, d, np.zeros((6, t.size))])  # fmt: skip
    row = table3_metrics(ct.TimeResponseData(t, y, output_labels=labels, issiso=False))
    E_x, E_y, E_z = 0.01 / np.sqrt(2), 0.002, 0.003
    assert row.E_x == pytest.approx(E_x, rel=1e-12)
    assert row.E_y == pytest.approx(E_y, rel=1e-12)
    assert row.E_z == pytest.approx(E_z, rel=1e-12)
    assert row.E_t == pytest.approx(np.sqrt(E_x**2 + E_y**2 + E_z**2), rel=1e-12)
    assert row.E_d == pytest.approx(0.05, rel=1e-12)

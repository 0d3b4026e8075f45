"""Rigid-body part of eq. (1) against Pinocchio, and the physics it must obey."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fismc.manipulator import THETA0_PAPER, Manipulator, paper_arm

from .conftest import second_arm_parameters
from .pinocchio_oracle import build, rigid_terms

ARMS = {"paper": paper_arm, "second": second_arm_parameters}


@pytest.mark.parametrize("name", ARMS)
@pytest.mark.parametrize("seed", range(4))
def test_rigid_terms_match_pinocchio(name, seed):
    params = ARMS[name]()
    arm = Manipulator(params)
    oracle = build(params)
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, arm.m)
    dq = rng.uniform(-1.0, 1.0, arm.m)
    M, cdq, G = rigid_terms(oracle, q, dq)
    ours = arm.terms(q, dq)
    np.testing.assert_allclose(ours.M_rb, M, rtol=1e-9, atol=1e-9 * np.abs(M).max())
    np.testing.assert_allclose(ours.Cdq, cdq, rtol=1e-9, atol=1e-9 * np.abs(cdq).max())
    np.testing.assert_allclose(ours.G, G, rtol=1e-9, atol=1e-9 * np.abs(G).max())


def test_spec_checked_facts_at_the_initial_configuration(paper):
    t = paper.terms(THETA0_PAPER, np.zeros(6))
    # conventions §3; the last entry is printed as 0.0437564, the tube formula gives 0.04375595
    diag = [11098.7159, 11204.4101, 2678.4188, 19.8426, 8.8749, 0.0437564]
    np.testing.assert_allclose(np.diag(t.M_rb), diag, rtol=2e-5)
    np.testing.assert_allclose(t.G, [0, 13620.8715, 4895.3975, 169.5455, 0, 0], atol=1e-4)
    np.testing.assert_allclose(t.B, [0, -27239.0878, -9789.8407, -339.0580, 0, 0], atol=1e-4)


@pytest.mark.parametrize("arm_name", ["paper", "second"])
def test_mass_matrix_is_symmetric_positive_definite(arm_name, request, rng):
    arm = request.getfixturevalue(arm_name)
    for _ in range(5):
        M = arm.mass_matrix(rng.uniform(-np.pi, np.pi, arm.m))
        np.testing.assert_allclose(M, M.T, rtol=0, atol=1e-12 * np.abs(M).max())
        assert np.linalg.eigvalsh(M).min() > 0


def _coriolis_matrix(arm, q, dq, h=1e-6):
    """Christoffel-symbol C(q, dq) from finite differences of the rigid M(q)."""
    m = arm.m
    dM = np.empty((m, m, m))  # dM[k] = dM/dq_k
    for k in range(m):
        e = np.zeros(m)
        e[k] = h
        dM[k] = (arm.terms(q + e, dq).M_rb - arm.terms(q - e, dq).M_rb) / (2 * h)
    # C_kj = sum_i ½ (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k) dq_i
    C = 0.5 * (
        np.einsum("ikj,i->kj", dM, dq)
        + np.einsum("jki,i->kj", dM, dq)
        - np.einsum("kij,i->kj", dM, dq)
    )
    return C, np.einsum("ikj,i->kj", dM, dq)


@pytest.mark.parametrize("arm_name", ["paper", "second"])
def test_mdot_minus_2c_is_skew_and_c_matches(arm_name, request, rng):
    arm = request.getfixturevalue(arm_name)
    q = rng.uniform(-np.pi, np.pi, arm.m)
    dq = rng.uniform(-1.0, 1.0, arm.m)
    C, Mdot = _coriolis_matrix(arm, q, dq)
    N = Mdot - 2 * C
    scale = np.abs(Mdot).max()
    np.testing.assert_allclose(N + N.T, 0, atol=1e-6 * scale)
    np.testing.assert_allclose(C @ dq, arm.terms(q, dq).Cdq, atol=1e-6 * scale)


def test_free_motion_conserves_energy_without_fluid_and_gravity():
    arm = Manipulator(paper_arm(rho_w=0.0, g=0.0))
    zero = np.zeros(6)

    def rhs(t, x):
        return np.concatenate([x[6:], arm.forward_dynamics(x[:6], x[6:], zero, zero[:3], zero[:3])])

    x0 = np.concatenate([THETA0_PAPER, [0.05, -0.04, 0.06, 0.3, -0.2, 0.5]])
    sol = solve_ivp(rhs, (0, 10), x0, method="DOP853", rtol=1e-11, atol=1e-12, dense_output=True)
    energies = [arm.energy(x[:6], x[6:]) for x in sol.sol(np.linspace(0, 10, 21)).T]
    assert np.ptp(energies) / energies[0] < 1e-6
    assert np.ptp(sol.y[3]) > 0.1  # it really moved


def test_gravity_is_the_gradient_of_potential_energy(paper, rng):
    q = rng.uniform(-np.pi, np.pi, 6)
    h = 1e-6
    grad = [
        (paper.energy(q + h * e, np.zeros(6)) - paper.energy(q - h * e, np.zeros(6))) / (2 * h)
        for e in np.eye(6)
    ]
    np.testing.assert_allclose(paper.terms(q, np.zeros(6)).G, grad, atol=1e-4)


def test_mass_matrix_and_bias_are_the_sums_of_the_terms(paper, rng):
    q, dq = rng.uniform(-np.pi, np.pi, 6), rng.uniform(-1, 1, 6)
    t = paper.terms(q, dq)
    np.testing.assert_allclose(paper.mass_matrix(q), t.M_rb + t.M_am, rtol=0,
                               atol=1e-14 * np.abs(t.M).max())  # fmt: skip
    np.testing.assert_allclose(paper.bias(q, dq), t.Cdq + t.G + t.B + t.tau_h, rtol=1e-15)
    ddq = paper.forward_dynamics(q, dq, np.zeros(6))
    np.testing.assert_allclose(t.M @ ddq + t.H, 0, atol=1e-8 * np.abs(t.H).max())


def test_the_fast_paths_agree_with_the_terms(paper, rng):
    """``mass_and_bias`` sums the inertias first: the same M to round-off, exactly symmetric."""
    q, dq = rng.uniform(-1, 1, 6), rng.uniform(-1, 1, 6)
    u_f, a_f = np.array([0.1, 0, 0]), np.array([0.01, 0, 0])
    for state in ((q, dq, u_f, a_f), (q + 1e-3, dq, u_f + 0.1, a_f + 0.1)):
        t = paper.terms(*state)
        M, H = paper.mass_and_bias(*state)
        np.testing.assert_allclose(M, t.M, rtol=0, atol=1e-14 * np.abs(t.M).max())
        np.testing.assert_array_equal(M, M.T)
        np.testing.assert_allclose(H, t.H, rtol=0, atol=1e-13 * np.abs(t.H).max())
        np.testing.assert_array_equal(paper.mass_only(state[0]), M)


def test_a_link_without_a_tube_has_no_mass_and_its_centre_of_mass_at_its_origin():
    from fismc.manipulator.bodies import link_bodies

    for _ in range(3):  # fresh arrays each time: uninitialised memory would show
        b = link_bodies(paper_arm())
        assert b.mass[0] == 0.0 and b.mass[1:].min() > 4.0  # link 1 carries no tube
        assert np.array_equal(b.com[0], np.zeros(3)) and np.array_equal(b.cob[0], np.zeros(3))


def test_centres_of_mass_do_not_depend_on_the_density_even_for_light_links():
    import dataclasses

    from fismc.manipulator.bodies import link_bodies

    paper = paper_arm()
    light = dataclasses.replace(paper, density=paper.density / 200)  # links of 0.02-0.5 kg
    heavy, thin = link_bodies(paper), link_bodies(light)
    assert 0 < thin.mass[1:].max() < 1.0
    np.testing.assert_allclose(thin.com, heavy.com, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(thin.mass, heavy.mass / 200, rtol=1e-12)

"""Strip-theory hydrodynamics and buoyancy (SPEC §3) on analytic one-link cases."""

import numpy as np
import pytest

from fismc.manipulator import ArmParameters, Manipulator

RHO, CD, CM, R_OUT = 1025.9, 1.05, 0.8, 0.1
AREA, DIAM = np.pi * R_OUT**2, 2 * R_OUT
STILL = np.zeros(3)


def one_link(alpha0=0.0, length=2.0, **changes):
    """1-DOF arm whose tool tube is the link, lying along x_1."""
    return Manipulator(
        ArmParameters(
            alpha=[alpha0],
            a=[0.0],
            d=[0.0],
            tool_length=length,
            tool_axis=[1.0, 0.0, 0.0],
            **changes,
        )
    )


@pytest.mark.parametrize("omega", [-1.3, 0.4, 2.0])
def test_drag_torque_of_a_spinning_horizontal_link(omega):
    ell = 2.0
    arm = one_link(length=ell)
    tau_h = arm.terms([0.3], [omega], STILL, STILL).tau_h
    expected = 0.5 * RHO * CD * DIAM * omega * abs(omega) * ell**4 / 4
    np.testing.assert_allclose(tau_h, [expected], rtol=1e-12)


def test_added_inertia_about_the_joint():
    ell = 2.0
    arm = one_link(length=ell)
    np.testing.assert_allclose(arm.terms([0.7], [0.0]).M_am, [[RHO * CM * AREA * ell**3 / 3]])


@pytest.mark.parametrize("phi", [0.0, 0.4, -1.1, 2.5])
def test_buoyancy_torque_of_a_tilted_link(phi):
    ell = 1.5
    arm = one_link(alpha0=np.pi / 2, length=ell)  # horizontal joint axis: link tilts by phi
    B = arm.terms([phi], [0.0]).B
    # eq. (1) puts B on the left: the torque buoyancy exerts is -B
    np.testing.assert_allclose(-B, [RHO * 9.81 * AREA * ell * (ell / 2) * np.cos(phi)], rtol=1e-12)


def test_uniform_current_on_a_link_at_rest():
    ell = 2.0
    arm = one_link(length=ell)
    u, a = np.array([0.0, 0.3, 0.0]), np.array([0.0, 0.02, 0.0])
    tau_h = arm.terms([0.0], [0.0], u, a).tau_h  # link along x, flow along y
    drag = 0.5 * RHO * CD * DIAM * 0.3**2 * ell**2 / 2
    inertia = RHO * AREA * (1 + CM) * 0.02 * ell**2 / 2
    np.testing.assert_allclose(tau_h, [-(drag + inertia)], rtol=1e-12)


def test_flow_along_the_axis_exerts_nothing():
    arm = one_link()
    tau_h = arm.terms([0.0], [0.0], np.array([0.5, 0, 0]), np.array([0.1, 0, 0])).tau_h
    np.testing.assert_allclose(tau_h, [0.0], atol=1e-12)


def test_no_water_means_no_fluid_terms():
    arm = one_link(rho_w=0.0)
    t = arm.terms([0.2], [1.0], np.array([0.1, 0.2, 0.0]), np.array([0.0, 0.1, 0.0]))
    assert t.tau_h[0] == 0.0 and t.B[0] == 0.0 and t.M_am[0, 0] == 0.0


def test_total_inertia_with_added_mass_stays_positive_definite(paper, rng):
    for _ in range(5):
        t = paper.terms(rng.uniform(-np.pi, np.pi, 6), np.zeros(6))
        np.testing.assert_allclose(t.M_am, t.M_am.T, atol=1e-9)
        assert np.linalg.eigvalsh(t.M_am).min() > -1e-9
        assert np.linalg.eigvalsh(t.M).min() > 0

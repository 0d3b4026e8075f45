"""A new arm runs as a case: the PUMA 560 preset, named configurations, a path of its own."""

import numpy as np
import pytest

from fismc.analysis import signal
from fismc.manipulator import ArmParameters, Manipulator, puma560_arm
from fismc.systems import case, simulate

INCH = 0.0254
A2, A3, D3, D4 = 17.0 * INCH, 0.8 * INCH, 4.9 * INCH, 17.0 * INCH  # Craig, Table 3.4


def craig_wrist(q):
    """Craig's closed-form position of the PUMA 560's wrist (frames 4-6), eq. (3.14)."""
    c1, s1 = np.cos(q[0]), np.sin(q[0])
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    c23, s23 = np.cos(q[1] + q[2]), np.sin(q[1] + q[2])
    reach = A2 * c2 + A3 * c23 - D4 * s23
    return np.array([c1 * reach - D3 * s1, s1 * reach + D3 * c1, -A3 * s23 - A2 * s2 - D4 * c23])


@pytest.fixture(scope="module")
def puma():
    return Manipulator(puma560_arm())


def test_puma_kinematics_match_craigs_closed_form(puma):
    rng = np.random.default_rng(560)
    for q in [np.zeros(6), *rng.uniform(-np.pi, np.pi, (5, 6))]:
        _, o = puma.frames(q)
        np.testing.assert_allclose(o[3], craig_wrist(q), atol=1e-12)
        np.testing.assert_allclose(o[5], craig_wrist(q), atol=1e-12)  # a spherical wrist


def test_named_configurations_and_the_start(puma):
    arm = puma560_arm()
    np.testing.assert_array_equal(arm.q_start, arm.configurations["qn"])
    np.testing.assert_array_equal(puma560_arm(q_start="qz").q_start, np.zeros(6))
    assert np.linalg.cond(puma.jacobian(arm.q_start)) < 10  # measured 6.6
    with pytest.raises(ValueError, match="q_start 'qx' is not one of the configurations"):
        puma560_arm(q_start="qx")
    with pytest.raises(
        ValueError, match=r"configurations\['qr'\] must be 6 finite angles, got \[0, 1\]"
    ):
        puma560_arm(configurations={"qr": [0, 1]})


def test_the_puma_runs_case_5_on_its_own_path(puma):
    c = case(5, arm=puma, T=10.0)
    r = simulate(c)
    p, p_d = signal(r, "p"), signal(r, "p_d")
    # the default path starts at the hand at q_start: a 5-cm circle, one turn per 32 s
    np.testing.assert_allclose(p_d[:, 0], puma.fk(puma.params.q_start)[:3, 3], atol=1e-12)
    assert np.ptp(p_d[0]) > 0.04
    assert np.linalg.norm(p - p_d, axis=0)[r.time >= 5.0].max() < 3e-3  # measured 1.1 mm


def test_paper_disturbance_sets_need_six_joints():
    table = dict(alpha=[0, np.pi / 2, 0, -np.pi / 2], a=[0, 0.2, 1.5, 0.4], d=[0.5, 0.1, -0.3, 0.8])
    four = Manipulator(ArmParameters(**table, q_start=[0.1, 0.4, 0.8, 0.2]))
    with pytest.raises(ValueError, match="disturbance set A has 6 entries; the arm has m = 4"):
        case(1, arm=four, T=5.0)


def test_a_reference_without_a_start_configuration_says_so():
    from fismc.blocks import PathPoint, reference_block

    arm = Manipulator(puma560_arm(q_start=None))
    path = lambda t: PathPoint(np.zeros(3), np.zeros(3), np.zeros(3))  # noqa: E731
    with pytest.raises(ValueError, match="q_start is needed"):
        reference_block(arm, path=path, horizon=1.0)

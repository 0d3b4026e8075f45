"""Forward/inverse kinematics and Jacobians against conventions §3 facts and finite differences."""

import numpy as np
import pytest

from fismc.manipulator import THETA0_PAPER, IKError, ik_path

T_PATH = np.arange(0.0, 300.0 + 1e-9, 0.5)


def desired_pose(t):
    """conventions §4: circle of radius 10 m at z = 1 m, base orientation."""
    T = np.eye(4)
    T[:3, 3] = [10 * np.cos(np.pi * t / 160) + 0.72, 10 * np.sin(np.pi * t / 160), 1.0]
    return T


def test_fk_of_initial_configuration(paper):
    T = paper.fk(THETA0_PAPER)
    np.testing.assert_allclose(T[:3, 3], [10.72, 0.0, 1.0], atol=1e-8)
    np.testing.assert_allclose(T[:3, :3], np.eye(3), atol=1e-9)


def test_ik_returns_initial_configuration_from_near_the_elbow_branch(paper):
    start = THETA0_PAPER + np.array([0.05, -0.04, 0.06, 0.03, -0.05, 0.02])
    q = paper.ik(desired_pose(0.0), start)
    np.testing.assert_allclose(q, THETA0_PAPER, atol=1e-9)


def test_ik_along_the_paper_path_stays_on_the_branch(paper):
    qs = ik_path(paper.params, [desired_pose(t) for t in T_PATH], THETA0_PAPER)
    np.testing.assert_allclose(qs[:, 3], 0.0, atol=1e-9)
    np.testing.assert_allclose(qs[:, 5], -qs[:, 0], atol=1e-9)
    err = [
        np.linalg.norm(paper.fk(q)[:3, 3] - desired_pose(t)[:3, 3])
        for q, t in zip(qs, T_PATH, strict=True)
    ]
    assert max(err) < 1e-9
    assert np.max(np.abs(np.diff(qs, axis=0))) < 0.05  # continuous: no branch jump


def test_ik_reports_an_unreachable_pose(paper):
    far = desired_pose(0.0)
    far[:3, 3] = [40.0, 0.0, 1.0]
    with pytest.raises(IKError, match="did not converge"):
        paper.ik(far, THETA0_PAPER)


@pytest.mark.parametrize("arm_name", ["paper", "second"])
def test_jacobian_matches_finite_differences_of_fk(arm_name, request, rng):
    arm = request.getfixturevalue(arm_name)
    q = rng.uniform(-np.pi, np.pi, arm.m)
    J = arm.jacobian(q)
    h = 1e-6
    for j in range(arm.m):
        dq = np.zeros(arm.m)
        dq[j] = h
        Tp, Tm = arm.fk(q + dq), arm.fk(q - dq)
        np.testing.assert_allclose(J[:3, j], (Tp[:3, 3] - Tm[:3, 3]) / (2 * h), atol=1e-7)
        dR = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ arm.fk(q)[:3, :3].T
        np.testing.assert_allclose(J[3:, j], [dR[2, 1], dR[0, 2], dR[1, 0]], atol=1e-7)


@pytest.mark.parametrize("arm_name", ["paper", "second"])
def test_jacobian_dot_matches_finite_differences(arm_name, request, rng):
    arm = request.getfixturevalue(arm_name)
    q = rng.uniform(-np.pi, np.pi, arm.m)
    dq = rng.uniform(-1, 1, arm.m)
    h = 1e-6
    numeric = (arm.jacobian(q + h * dq) - arm.jacobian(q - h * dq)) / (2 * h)
    np.testing.assert_allclose(arm.jacobian_dot(q, dq), numeric, atol=1e-6)


def test_wrong_joint_vector_length_is_rejected(paper):
    with pytest.raises(ValueError, match="theta must have 6 entries"):
        paper.fk(np.zeros(5))

"""Inverse kinematics: damped least-squares Newton on the 6-D pose error.

Started from a nearby configuration, the iteration converges quadratically to the
solution on the same branch, so a path is followed continuously by seeding each
point with the previous solution (`ik_path`). The reference block follows its path the
same way, in one compiled loop (`fismc.native.reference`).
"""

import numpy as np

from .kinematics import compiled_kinematics

__all__ = ["ik", "ik_path", "IKError"]


class IKError(RuntimeError):
    """Inverse kinematics did not reach the requested tolerance.

    Examples
    --------
    >>> from fismc.manipulator import paper_arm
    >>> far = np.eye(4)
    >>> far[:3, 3] = [100.0, 0.0, 0.0]  # out of reach
    >>> try:
    ...     ik(paper_arm(), far, np.zeros(6))
    ... except IKError as exc:
    ...     print(type(exc).__name__)
    ...
    IKError
    """


def _newton(params, q0, p_des, R_des, weights, tol, max_iter, damping):
    """Newton-DLS steps (`fismc.model.kinematics.build_inverse_kinematics`) until the weighted
    pose error is below ``tol``; returns ``(q, error norm)``."""
    step = compiled_kinematics(params.m)["ik"]
    chain = params.chain.vector
    q, err = np.asarray(q0, dtype=float), np.inf
    for _ in range(0, max_iter, STEPS):
        q, err = step(q, p_des, R_des, weights, damping, chain)
        q, err = q[:, 0], float(err[0, 0])
        if err < tol:
            break
    return q, err


#: Newton steps per compiled call.
STEPS = 4


def _weights(position_only):
    return np.array([1.0, 1.0, 1.0] + [0.0 if position_only else 1.0] * 3)


def ik(params, T_des, q0, tol=1e-12, max_iter=50, damping=1e-4, position_only=False):
    """Joint angles that put the end effector at the pose ``T_des``.

    Parameters
    ----------
    params : ArmParameters
    T_des : array_like, shape (4, 4)
        Desired homogeneous transform of the end effector.
    q0 : array_like, shape (m,)
        Start of the iteration; the solution lies on its branch.
    tol : float
        Tolerance on the pose error norm (m and rad).
    max_iter : int
    damping : float
        Damping ``lambda`` of the least-squares step ``J^T (J J^T + lambda² I)^-1 e``.
    position_only : bool
        Ignore the orientation (for arms with fewer than 6 joints).

    Returns
    -------
    ndarray, shape (m,)

    Raises
    ------
    IKError
        If the pose error does not fall below ``tol``.

    Examples
    --------
    >>> from fismc.manipulator import paper_arm, end_effector_pose, THETA0_PAPER
    >>> T = end_effector_pose(paper_arm(), THETA0_PAPER)
    >>> q = ik(paper_arm(), T, THETA0_PAPER + 0.05)
    >>> bool(np.allclose(q, THETA0_PAPER, atol=1e-9))
    True
    """
    T_des = np.asarray(T_des, dtype=float)
    if T_des.shape != (4, 4):
        raise ValueError(f"T_des must be a 4 x 4 transform, got shape {T_des.shape}")
    q0 = np.asarray(q0, dtype=float).reshape(-1)
    if q0.shape != (params.m,):
        raise ValueError(f"q0 must have {params.m} entries, got shape {q0.shape}")
    q, err = _newton(params, q0, T_des[:3, 3], T_des[:3, :3], _weights(position_only), tol,
                     max_iter, damping)  # fmt: skip
    if not err < tol:
        raise IKError(f"IK did not converge: pose error {err:.3e} > tol {tol:.1e}")
    return q


def ik_path(params, poses, q0, **options):
    """Follow a path of poses continuously, each solve seeded by the last.

    Parameters
    ----------
    params : ArmParameters
    poses : array_like, shape (N, 4, 4)
    q0 : array_like, shape (m,)
        Configuration near the first pose, on the wanted branch.
    **options
        Passed to `ik`.

    Returns
    -------
    ndarray, shape (N, m)

    Examples
    --------
    >>> from fismc.manipulator import paper_arm, end_effector_pose, THETA0_PAPER
    >>> T = end_effector_pose(paper_arm(), THETA0_PAPER)
    >>> T2 = T.copy()
    >>> T2[0, 3] -= 0.01
    >>> ik_path(paper_arm(), [T, T2], THETA0_PAPER).shape
    (2, 6)
    """
    out = []
    q = np.asarray(q0, dtype=float)
    for T in poses:
        q = ik(params, T, q, **options)
        out.append(q)
    return np.array(out)

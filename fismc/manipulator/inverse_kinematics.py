"""Inverse kinematics: damped least-squares Newton on the 6-D pose error.

Used for the reference of Fig. 2 (``theta_d`` from ``p_d(t)``, SPEC §4). Started
from a nearby configuration, the iteration converges quadratically to the
solution on the same branch, so a path is followed continuously by seeding each
point with the previous solution (`ik_path`).
"""

import numpy as np

from ..compiled import jit as _jit
from .kinematics import frames_kernel, jacobian_dot_kernel, jacobian_kernel

__all__ = ["rotation_log", "ik", "ik_path", "IKError"]


class IKError(RuntimeError):
    """Inverse kinematics did not reach the requested tolerance."""


@_jit
def rotation_log(R):
    """Rotation vector ``w`` (axis * angle) with ``expm([w]x) = R``."""
    c = min(1.0, max(-1.0, 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)))
    angle = np.arccos(c)
    vee = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if angle < 1e-7:
        return vee
    if np.pi - angle > 1e-6:
        return angle / np.sin(angle) * vee
    # near pi: axis from the symmetric part, sign from the largest component
    axis = np.sqrt(np.maximum(0.0, (np.diag(R) + 1.0) * 0.5))
    k = np.argmax(axis)
    for j in range(3):
        if j != k:
            axis[j] = np.copysign(axis[j], R[k, j] + R[j, k])
    return angle * axis / np.linalg.norm(axis)


@_jit
def pose_error(alpha, a, d, q, p_des, R_des, weights):
    R, o = frames_kernel(alpha, a, d, q)
    err = np.empty(6)
    err[0:3] = p_des - o[-1]
    err[3:6] = rotation_log(R_des @ np.ascontiguousarray(R[-1].T))
    return err * weights, R, o


@_jit
def ik_kernel(alpha, a, d, q0, p_des, R_des, weights, tol, max_iter, damping):
    """Newton-DLS iterations; returns ``(q, weighted error norm, iterations)``."""
    q = q0.copy()
    m = q.shape[0]
    for it in range(max_iter):
        err, R, o = pose_error(alpha, a, d, q, p_des, R_des, weights)
        norm = np.sqrt(err @ err)
        if norm < tol:
            return q, norm, it
        J = jacobian_kernel(R, o, o[-1], m - 1)
        for r in range(6):
            J[r] *= weights[r]
        A = J @ J.T + damping * damping * np.eye(6)
        q = q + np.ascontiguousarray(J.T) @ np.linalg.solve(A, err)
    err, R, o = pose_error(alpha, a, d, q, p_des, R_des, weights)
    return q, np.sqrt(err @ err), max_iter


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
    """
    T_des = np.asarray(T_des, dtype=float)
    if T_des.shape != (4, 4):
        raise ValueError(f"T_des must be a 4 x 4 transform, got shape {T_des.shape}")
    q0 = np.asarray(q0, dtype=float).reshape(-1)
    if q0.shape != (params.m,):
        raise ValueError(f"q0 must have {params.m} entries, got shape {q0.shape}")
    q, err, _ = ik_kernel(
        params.alpha,
        params.a,
        params.d,
        q0,
        T_des[:3, 3].copy(),
        T_des[:3, :3].copy(),
        _weights(position_only),
        tol,
        max_iter,
        damping,
    )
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
    """
    out = []
    q = np.asarray(q0, dtype=float)
    for T in poses:
        q = ik(params, T, q, **options)
        out.append(q)
    return np.array(out)


@_jit
def _solve(J, b):
    if J.shape[1] == 6:
        return np.linalg.solve(J, b)
    return np.linalg.lstsq(J, b)[0]


@_jit
def joint_reference_kernel(alpha, a, d, seed, p_des, R_des, twist, accel, weights, tol):
    """``theta_d, dtheta_d, ddtheta_d`` of a pose and its derivatives (SPEC §4).

    ``theta_d`` by Newton-DLS from ``seed``; ``dtheta_d = J^-1 twist`` and
    ``ddtheta_d = J^-1 (accel - dJ dtheta_d)``, rows weighted by ``weights``.
    Returns the three vectors and the final pose error norm.
    """
    m = seed.shape[0]
    q, err, _ = ik_kernel(alpha, a, d, seed, p_des, R_des, weights, tol, 50, 1e-4)
    R, o = frames_kernel(alpha, a, d, q)
    J = jacobian_kernel(R, o, o[-1], m - 1)
    for r in range(6):
        J[r] *= weights[r]
    dq = _solve(J, twist * weights)
    Jd = jacobian_dot_kernel(R, o, o[-1], dq)
    for r in range(6):
        Jd[r] *= weights[r]
    ddq = _solve(J, accel * weights - Jd @ dq)
    return q, dq, ddq, err

"""Forward kinematics, geometric Jacobian and its derivative (modified D-H, Table 1).

``T_{i-1,i} = RotX(alpha_{i-1}) TransX(a_{i-1}) RotZ(theta_i) TransZ(d_i)`` (Craig).
The end effector is the origin and orientation of the last frame. Twists and
Jacobians stack (linear; angular) in the base frame.

The kernels are compiled with numba: they run thousands of times per simulated
second inside the plant, controller and reference blocks.
"""

import numpy as np

from .vec3 import add, axis_z, cross, jit, row, scale, sub

__all__ = ["frames", "jacobian", "jacobian_dot", "end_effector_pose"]


@jit
def frames_into(alpha, a, d, q, R, o):
    """Fill ``R[i]`` (world rotation) and ``o[i]`` (world origin) of frames 1..m."""
    m = q.shape[0]
    for i in range(m):
        ca, sa = np.cos(alpha[i]), np.sin(alpha[i])
        ct, st = np.cos(q[i]), np.sin(q[i])
        # T = RotX(alpha) TransX(a) RotZ(theta) TransZ(d): local rotation
        # [[ct, -st, 0], [ca st, ca ct, -sa], [sa st, sa ct, ca]], origin (a, -sa d, ca d)
        px, py, pz = a[i], -sa * d[i], ca * d[i]
        for r in range(3):
            if i == 0:
                p0 = 1.0 if r == 0 else 0.0
                p1 = 1.0 if r == 1 else 0.0
                p2 = 1.0 if r == 2 else 0.0
                base = 0.0
            else:
                p0, p1, p2 = R[i - 1, r, 0], R[i - 1, r, 1], R[i - 1, r, 2]
                base = o[i - 1, r]
            R[i, r, 0] = p0 * ct + p1 * ca * st + p2 * sa * st
            R[i, r, 1] = -p0 * st + p1 * ca * ct + p2 * sa * ct
            R[i, r, 2] = -p1 * sa + p2 * ca
            o[i, r] = base + p0 * px + p1 * py + p2 * pz


@jit
def frames_kernel(alpha, a, d, q):
    """World rotation ``R[i]`` and origin ``o[i]`` of frames 1..m."""
    m = q.shape[0]
    R = np.empty((m, 3, 3))
    o = np.empty((m, 3))
    frames_into(alpha, a, d, q, R, o)
    return R, o


@jit
def jacobian_kernel(R, o, p, upto):
    """Geometric Jacobian (6 x m) of a point ``p`` moving with link ``upto``."""
    m = R.shape[0]
    J = np.zeros((6, m))
    pt = (p[0], p[1], p[2])
    for j in range(upto + 1):
        z = axis_z(R, j)
        v = cross(z, sub(pt, row(o, j)))
        for r in range(3):
            J[r, j] = v[r]
            J[3 + r, j] = z[r]
    return J


@jit
def jacobian_dot_kernel(R, o, p, dq):
    """Time derivative of the end-point Jacobian along joint velocity ``dq``."""
    m = R.shape[0]
    Jd = np.zeros((6, m))
    pt = (p[0], p[1], p[2])
    p_dot = (0.0, 0.0, 0.0)
    for i in range(m):
        p_dot = add(p_dot, scale(dq[i], cross(axis_z(R, i), sub(pt, row(o, i)))))
    omega = (0.0, 0.0, 0.0)
    for j in range(m):
        oj = row(o, j)
        o_dot = (0.0, 0.0, 0.0)
        for i in range(j):
            o_dot = add(o_dot, scale(dq[i], cross(axis_z(R, i), sub(oj, row(o, i)))))
        z = axis_z(R, j)
        omega = add(omega, scale(dq[j], z))
        z_dot = cross(omega, z)
        v = add(cross(z_dot, sub(pt, oj)), cross(z, sub(p_dot, o_dot)))
        for r in range(3):
            Jd[r, j] = v[r]
            Jd[3 + r, j] = z_dot[r]
    return Jd


def _as_joints(q, m, name="theta"):
    q = np.asarray(q, dtype=float).reshape(-1)
    if q.shape != (m,):
        raise ValueError(f"{name} must have {m} entries, got shape {q.shape}")
    return q


def frames(params, q):
    """Rotation and origin of every frame 1..m in the base frame.

    Parameters
    ----------
    params : ArmParameters
    q : array_like, shape (m,)
        Joint angles, rad.

    Returns
    -------
    R : ndarray, shape (m, 3, 3)
    o : ndarray, shape (m, 3)
    """
    q = _as_joints(q, params.m)
    return frames_kernel(params.alpha, params.a, params.d, q)


def end_effector_pose(params, q):
    """Homogeneous transform (4 x 4) of the end effector (last frame).

    Parameters
    ----------
    params : ArmParameters
    q : array_like, shape (m,)
        Joint angles, rad.

    Returns
    -------
    ndarray, shape (4, 4)

    Examples
    --------
    >>> import numpy as np
    >>> from fismc.manipulator import paper_arm, end_effector_pose
    >>> q0 = np.deg2rad([0, -17.834459611, 129.197233960, 0, -111.362774350, 0])
    >>> np.round(end_effector_pose(paper_arm(), q0)[:3, 3], 6) + 0.0
    array([10.72,  0.  ,  1.  ])
    """
    R, o = frames(params, q)
    T = np.eye(4)
    T[:3, :3] = R[-1]
    T[:3, 3] = o[-1]
    return T


def jacobian(params, q):
    """Geometric Jacobian ``J`` (6 x m) of the end effector: ``[v; omega] = J dq``.

    Parameters
    ----------
    params : ArmParameters
    q : array_like, shape (m,)
        Joint angles, rad.

    Returns
    -------
    ndarray, shape (6, m)
    """
    R, o = frames(params, q)
    return jacobian_kernel(R, o, o[-1], params.m - 1)


def jacobian_dot(params, q, dq):
    """Time derivative ``dJ/dt`` (6 x m) of the end-effector Jacobian.

    Parameters
    ----------
    params : ArmParameters
    q : array_like, shape (m,)
        Joint angles, rad.
    dq : array_like, shape (m,)
        Joint velocities, rad/s.

    Returns
    -------
    ndarray, shape (6, m)
    """
    R, o = frames(params, q)
    dq = _as_joints(dq, params.m, "dtheta")
    return jacobian_dot_kernel(R, o, o[-1], dq)

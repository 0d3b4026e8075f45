"""Forward kinematics of the modified D-H chain (Table 1) as CasADi expressions.

``T_{i-1,i} = RotX(alpha_{i-1}) TransX(a_{i-1}) RotZ(theta_i) TransZ(d_i)`` (Craig).
The end effector is the origin and orientation of the last frame; the
geometric Jacobian stacks (linear; angular) rows in the base frame.
"""

import casadi as cs

__all__ = ["frames", "end_effector", "build_kinematics"]


def frames(alpha, a, d, q):
    """World rotations ``R[i]`` and origins ``o[i]`` of frames 1..m (modified D-H, Table 1).

    ``T_{i-1,i} = RotX(alpha_{i-1}) TransX(a_{i-1}) RotZ(theta_i) TransZ(d_i)``.
    """
    R, o = cs.SX.eye(3), cs.SX.zeros(3, 1)
    Rs, os = [], []
    for i in range(q.shape[0]):
        ca, sa, ct, st = cs.cos(alpha[i]), cs.sin(alpha[i]), cs.cos(q[i]), cs.sin(q[i])
        local = cs.vertcat(
            cs.horzcat(ct, -st, 0),
            cs.horzcat(ca * st, ca * ct, -sa),
            cs.horzcat(sa * st, sa * ct, ca),
        )
        o = o + R @ cs.vertcat(a[i], -sa * d[i], ca * d[i])
        R = R @ local
        Rs.append(R)
        os.append(o)
    return Rs, os


def end_effector(alpha, a, d, q):
    """Position, rotation and geometric Jacobian (6 x m) of the end effector."""
    Rs, os = frames(alpha, a, d, q)
    p = os[-1]
    cols = [cs.vertcat(cs.cross(R[:, 2], p - o), R[:, 2]) for R, o in zip(Rs, os, strict=True)]
    return p, Rs[-1], cs.horzcat(*cols)


def build_kinematics(m):
    """``(q, dq, dh) -> (p, R, J, dJ)`` for m-joint chains; ``dh = (alpha, a, d)``.

    ``dJ = sum_j dJ/dq_j dq_j``, the time derivative of ``J`` along ``dq``.
    """
    q, dq, dh = cs.SX.sym("q", m), cs.SX.sym("dq", m), cs.SX.sym("dh", 3 * m)
    p, R, J = end_effector(dh[:m], dh[m : 2 * m], dh[2 * m :], q)
    dJ = cs.reshape(cs.jtimes(cs.reshape(J, 6 * m, 1), q, dq), 6, m)
    return cs.Function(f"fismc_kinematics_m{m}", [q, dq, dh], [p, R, J, dJ],
                       ["q", "dq", "dh"], ["p", "R", "J", "dJ"])  # fmt: skip

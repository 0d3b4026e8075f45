"""Forward kinematics of a serial chain (`fismc.manipulator.chain`) as CasADi expressions.

``T_{i-1,i} = origin_i RotZ(theta_i)``, with ``origin_i`` a fixed transform: modified
D-H (Table 1) writes it ``RotX(alpha_{i-1}) TransX(a_{i-1}) TransZ(d_i)``, a URDF joint
its origin turned onto its axis. The chain is one vector of ``12 (m + 1)`` numbers: each
joint's rotation (row by row) and translation, then the end effector's (``tip``) in the
last frame. The geometric Jacobian stacks (linear; angular) rows in the base frame.
"""

import casadi as cs

__all__ = [
    "CHAIN",
    "frame_step",
    "frames",
    "end_effector",
    "rotation_log",
    "build_kinematics",
    "build_frames",
    "build_inverse_kinematics",
    "build_reference_steps",
]

#: Numbers per joint (and for the tip) in the chain vector: rotation (9), translation (3).
CHAIN = 12


def _fixed(origin):
    """Rotation and translation of a fixed transform's 12 numbers (`CHAIN`)."""
    return cs.reshape(origin[:9], 3, 3).T, origin[9:12]


def frame_step(R, o, origin, q):
    """Frame ``i``'s world rotation and origin from frame ``i - 1``'s:
    ``T_{i-1,i} = origin_i RotZ(theta_i)``, ``origin`` as `CHAIN` numbers."""
    R0, p0 = _fixed(origin)
    ct, st = cs.cos(q), cs.sin(q)
    local = cs.horzcat(R0[:, 0] * ct + R0[:, 1] * st, R0[:, 1] * ct - R0[:, 0] * st, R0[:, 2])
    return R @ local, o + R @ p0


def frames(chain, q):
    """World rotations ``R[i]`` and origins ``o[i]`` of frames 1..m (`frame_step`)."""
    R, o = cs.SX.eye(3), cs.SX.zeros(3, 1)
    Rs, os = [], []
    for i in range(q.shape[0]):
        R, o = frame_step(R, o, chain[CHAIN * i : CHAIN * (i + 1)], q[i])
        Rs.append(R)
        os.append(o)
    return Rs, os


def end_effector(chain, q):
    """Position, rotation and geometric Jacobian (6 x m) of the end effector (the tip)."""
    m = q.shape[0]
    Rs, os = frames(chain, q)
    R_tip, p_tip = _fixed(chain[CHAIN * m : CHAIN * (m + 1)])
    p = os[-1] + Rs[-1] @ p_tip
    cols = [cs.vertcat(cs.cross(R[:, 2], p - o), R[:, 2]) for R, o in zip(Rs, os, strict=True)]
    return p, Rs[-1] @ R_tip, cs.horzcat(*cols)


def _chain_symbol(m):
    return cs.SX.sym("chain", CHAIN * (m + 1))


def build_kinematics(m):
    """``(q, dq, chain) -> (p, R, J, dJ)`` for m-joint chains.

    ``dJ = sum_j dJ/dq_j dq_j``, the time derivative of ``J`` along ``dq``.
    """
    q, dq, chain = cs.SX.sym("q", m), cs.SX.sym("dq", m), _chain_symbol(m)
    p, R, J = end_effector(chain, q)
    dJ = cs.reshape(cs.jtimes(cs.reshape(J, 6 * m, 1), q, dq), 6, m)
    return cs.Function(f"fismc_kinematics_m{m}", [q, dq, chain], [p, R, J, dJ],
                       ["q", "dq", "chain"], ["p", "R", "J", "dJ"])  # fmt: skip


def rotation_log(R):
    """Rotation vector ``w`` (axis * angle) with ``expm([w]x) = R``, every branch in SX."""
    c = cs.fmin(1.0, cs.fmax(-1.0, 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)))
    angle = cs.acos(c)
    vee = 0.5 * cs.vertcat(R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1])
    # near pi: axis from the symmetric part, sign from its largest component k
    a = [cs.sqrt(cs.fmax(0.0, (R[i, i] + 1.0) * 0.5)) for i in range(3)]
    first = cs.logic_and(a[0] >= a[1], a[0] >= a[2])
    second = cs.logic_and(cs.logic_not(first), a[1] >= a[2])
    axes = []
    for k in range(3):
        axis = cs.vertcat(*(a[j] if j == k else cs.copysign(a[j], R[k, j] + R[j, k])
                            for j in range(3)))  # fmt: skip
        axes.append(angle * axis / cs.norm_2(axis))
    near_pi = cs.if_else(first, axes[0], cs.if_else(second, axes[1], axes[2]))
    regular = angle / cs.sin(angle) * vee
    return cs.if_else(angle < 1e-7, vee, cs.if_else(cs.pi - angle > 1e-6, regular, near_pi))


def _newton_steps(m, q, p_des, R_des, weights, damping, chain, steps):
    """``steps`` damped least-squares Newton steps on the weighted 6-D pose error
    ``q += J^T (J J^T + damping² I)^-1 e``; returns ``q`` and the error norm there."""

    def error(q):
        p, R, J = end_effector(chain, q)
        e = cs.vertcat(p_des - p, rotation_log(R_des @ R.T)) * weights
        return e, J * cs.repmat(weights, 1, m)

    for _ in range(steps):
        e, J = error(q)
        q = q + J.T @ cs.solve(J @ J.T + damping**2 * cs.SX.eye(6), e)
    return q, cs.norm_2(error(q)[0])


def _rates(m, q, twist, accel, weights, chain):
    """``dq = J^-1 twist``, ``ddq = J^-1 (accel - dJ dq)`` on the weighted rows (least
    squares where ``m < 6``, the least-norm rates of a redundant arm where ``m > 6``),
    conventions §4."""
    _, _, J = end_effector(chain, q)
    W = cs.diag(weights)

    def solve(b):
        Jw = W @ J
        if m == 6:
            return cs.solve(Jw, W @ b)
        if m > 6:
            return Jw.T @ cs.solve(Jw @ Jw.T, W @ b)
        return cs.solve(Jw.T @ Jw, Jw.T @ (W @ b))

    dq = solve(twist)
    dJ = cs.reshape(cs.jtimes(cs.reshape(J, 6 * m, 1), q, dq), 6, m)
    return dq, solve(accel - dJ @ dq)


def _reference_symbols(m):
    return {"q": cs.SX.sym("q", m), "p_des": cs.SX.sym("p_des", 3),
            "R_des": cs.SX.sym("R_des", 3, 3), "twist": cs.SX.sym("twist", 6),
            "accel": cs.SX.sym("accel", 6), "weights": cs.SX.sym("weights", 6),
            "damping": cs.SX.sym("damping"), "chain": _chain_symbol(m)}  # fmt: skip


def build_inverse_kinematics(m, steps=4):
    """``(q, p_des, R_des, weights, damping, chain) -> (q_next, err)``: ``steps`` Newton
    steps (`_newton_steps`) and the weighted pose error norm at ``q_next``."""
    s = _reference_symbols(m)
    names = ["q", "p_des", "R_des", "weights", "damping", "chain"]
    q, err = _newton_steps(m, s["q"], s["p_des"], s["R_des"], s["weights"], s["damping"],
                           s["chain"], steps)  # fmt: skip
    return cs.Function(f"fismc_ik_m{m}", [s[n] for n in names], [q, err], names,
                       ["q_next", "err"])  # fmt: skip


def build_reference_steps(m, steps):
    """The reference at one pose of its path (conventions §4): ``(q, pose, weights, chain) ->
    (r, err)``, ``steps`` Newton steps from ``q`` (damping 1e-4), then the rates there;
    ``r = (theta_d, dtheta_d, ddtheta_d)`` and ``err`` the pose error after the steps.
    ``pose`` is laid out as `fismc.model.path.POSE` says."""
    s = _reference_symbols(m)
    pose = cs.SX.sym("pose", 24)
    p_des, R_des, twist, accel = pose[0:3], cs.reshape(pose[3:12], 3, 3), pose[12:18], pose[18:]
    q, err = _newton_steps(m, s["q"], p_des, R_des, s["weights"], 1e-4, s["chain"], steps)
    at = cs.SX.sym("at", m)  # the rates differentiate J along dq: a function of a symbol
    rates = cs.Function("rates", [at, pose, s["weights"], s["chain"]],
                        _rates(m, at, twist, accel, s["weights"], s["chain"]))  # fmt: skip
    dq, ddq = rates(q, pose, s["weights"], s["chain"])
    names = ["q", "pose", "weights", "chain"]
    args = [s["q"], pose, s["weights"], s["chain"]]
    return cs.Function(f"fismc_reference_steps{steps}_m{m}", args, [cs.vertcat(q, dq, ddq), err],
                       names, ["r", "err"])  # fmt: skip


def build_frames(m):
    """``(q, chain) -> (R, o)``: the world rotation of every frame (3 x 3m, side by side)
    and its origin (3 x m)."""
    q, chain = cs.SX.sym("q", m), _chain_symbol(m)
    Rs, os = frames(chain, q)
    return cs.Function(f"fismc_frames_m{m}", [q, chain], [cs.horzcat(*Rs), cs.horzcat(*os)],
                       ["q", "chain"], ["R", "o"])  # fmt: skip

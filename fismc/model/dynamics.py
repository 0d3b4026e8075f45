"""Eq. (1) as CasADi expressions: rigid body, gravity, buoyancy and strip-theory fluid.

``M(theta) ddtheta + C(theta, dtheta) dtheta + G(theta) + B(theta) + tau_h = tau``
(eq. 1 without ``tau_d``), every term on the left-hand side (the torques the
joints must supply), with conventions §3's model: modified D-H kinematics of Table 1;
``M`` the rigid-body plus added-mass inertia; ``tau_h`` the drag, the
Froude-Krylov plus added-mass force of the current's acceleration and the
velocity-product part of the added-mass reaction, ``tau_h = -sum_s J_v(s)^T f(s) w_s``.

The arm's numbers (D-H table, link bodies, strip points, fluid) are one
parameter vector (`fismc.model.layout`), so a compiled function serves every
arm of the same structure: the number of joints and which link each strip
point belongs to.
"""

import casadi as cs

from .kinematics import frames
from .layout import ArmLayout

__all__ = ["build_dynamics", "mass_and_bias"]


def _normal(e, u):
    """``(I - e e^T) u``: the part of ``u`` normal to the tube axis ``e``."""
    return u - cs.dot(e, u) * e


def _mass(Rs, os, spatial):
    """``sum_i J_i^T S_i J_i``, ``J_i`` the link-origin Jacobian in frame ``i``."""
    m = len(Rs)
    M = cs.SX.zeros(m, m)
    for i in range(m):
        cols = []
        for j in range(m):
            if j > i:
                cols.append(cs.SX.zeros(6, 1))
                continue
            z = Rs[j][:, 2]
            lin = Rs[i].T @ cs.cross(z, os[i] - os[j])
            cols.append(cs.vertcat(lin, Rs[i].T @ z))
        J = cs.horzcat(*cols)
        M = M + J.T @ spatial[i] @ J
    return cs.tril(M) + cs.tril(M, False).T  # exactly symmetric, from the lower triangle


def _project(forces, moments, Rs, os):
    """Joint torques of per-link wrenches (force, moment about the base origin)."""
    m = len(Rs)
    tau = [None] * m
    f_sum, n_sum = cs.SX.zeros(3, 1), cs.SX.zeros(3, 1)
    for j in range(m - 1, -1, -1):
        f_sum, n_sum = f_sum + forces[j], n_sum + moments[j]
        tau[j] = cs.dot(Rs[j][:, 2], n_sum - cs.cross(os[j], f_sum))
    return cs.vertcat(*tau)


def _terms(layout, arm, q, dq, u_f, a_f):
    """``M_rb, M_am, C dq, G, B, tau_h`` at ``(q, dq)`` in the current ``(u_f, a_f)``."""
    p = layout.unpack(arm)
    Rs, os = frames(p["alpha"], p["a"], p["d"], q)
    M_rb, M_am = _mass(Rs, os, p["spatial_rb"]), _mass(Rs, os, p["spatial_am"])
    return (M_rb, M_am, *_bias(layout, p, Rs, os, dq, u_f, a_f))


def _bias(layout, p, Rs, os, dq, u_f, a_f):
    """``C dq, G, B, tau_h`` on the frames ``Rs, os``."""
    m = layout.m
    rho_w, c_d, c_m, r_out, g = (p["fluid"][k] for k in range(5))
    area = cs.pi * r_out**2

    # forward recursion: velocities, and accelerations with ddq = 0
    w, v, al, ac, prev = (cs.SX.zeros(3, 1) for _ in range(5))
    omega, vel, acc_ang, acc = [], [], [], []
    for i in range(m):
        step = os[i] - prev
        v = v + cs.cross(w, step)
        ac = ac + cs.cross(al, step) + cs.cross(w, cs.cross(w, step))
        spin = dq[i] * Rs[i][:, 2]
        al = al + cs.cross(w, spin)
        w = w + spin
        prev = os[i]
        omega.append(w)
        vel.append(v)
        acc_ang.append(al)
        acc.append(ac)

    # wrenches the joints must supply, per link: Coriolis, gravity, buoyancy, fluid
    wrenches = {name: ([], []) for name in ("coriolis", "gravity", "buoyancy")}
    for i in range(m):
        R, wi, ali = Rs[i], omega[i], acc_ang[i]
        c = R @ p["com"][i]
        f_in = p["mass"][i] * (acc[i] + cs.cross(ali, c) + cs.cross(wi, cs.cross(wi, c)))
        inertia = R @ p["inertia"][i] @ R.T
        n_in = inertia @ ali + cs.cross(wi, inertia @ wi)
        f_grav = cs.vertcat(0, 0, p["mass"][i] * g)
        f_buoy = cs.vertcat(0, 0, -p["buoyancy"][i])
        for name, f, n in (
            ("coriolis", f_in, n_in + cs.cross(os[i] + c, f_in)),
            ("gravity", f_grav, cs.cross(os[i] + c, f_grav)),
            ("buoyancy", f_buoy, cs.cross(os[i] + R @ p["cob"][i], f_buoy)),
        ):
            wrenches[name][0].append(f)
            wrenches[name][1].append(n)

    # strip theory, segment by segment: a point at r0 + s e moves with V0 + s V1 and
    # accelerates with A0 + s A1; its normal relative flow is u_n = N0 - s N1, so
    # |u_n|^2 = |N0|^2 - 2 s N0.N1 + s^2 |N1|^2 and the sums over the points of
    # w |u_n| u_n and s w |u_n| u_n are N0, N1 times sums of scalars: the per-point
    # work is one speed
    f_fluid = [cs.SX.zeros(3, 1) for _ in range(m)]
    n_fluid = [cs.SX.zeros(3, 1) for _ in range(m)]
    c_drag, c_fk, c_am = 0.5 * rho_w * c_d * 2 * r_out, rho_w * area * (1 + c_m), rho_w * c_m * area
    k = 0
    for g, (i, count) in enumerate(zip(layout.seg_link, layout.seg_points, strict=True)):
        wi, ali = omega[i], acc_ang[i]
        r0, e = Rs[i] @ p["seg_start"][g], Rs[i] @ p["seg_axis"][g]
        V0, V1 = vel[i] + cs.cross(wi, r0), cs.cross(wi, e)
        A0 = acc[i] + cs.cross(ali, r0) + cs.cross(wi, cs.cross(wi, r0))
        A1 = cs.cross(ali, e) + cs.cross(wi, cs.cross(wi, e))
        N0, N1 = _normal(e, u_f - V0), _normal(e, V1)
        nn0, n01, nn1 = cs.dot(N0, N0), 2 * cs.dot(N0, N1), cs.dot(N1, N1)
        # f(s) = w (c_drag |u_n| u_n + G - s H1): Froude-Krylov and added mass
        G, H1 = c_fk * _normal(e, a_f) - c_am * _normal(e, A0), c_am * _normal(e, A1)
        a0 = a1 = a2 = w0 = w1 = w2 = 0  # sums of w |u_n| s^j and of w s^j, j = 0, 1, 2
        for _ in range(count):
            s, w = p["pt_s"][k], p["pt_w"][k]
            s2 = nn0 - s * (n01 - s * nn1)
            speed = cs.if_else(s2 > 0, cs.sqrt(s2), 0)  # finite Jacobians at zero relative flow
            a, ws = w * speed, w * s
            a0, a1, a2 = a0 + a, a1 + a * s, a2 + a * s * s
            w0, w1, w2 = w0 + w, w1 + ws, w2 + ws * s
            k += 1
        drag, drag_s = a0 * N0 - a1 * N1, a1 * N0 - a2 * N1
        force = c_drag * drag + w0 * G - w1 * H1  # sum of f(s)
        force_s = c_drag * drag_s + w1 * G - w2 * H1  # sum of s f(s)
        f_fluid[i] = f_fluid[i] - force
        n_fluid[i] = n_fluid[i] - (cs.cross(os[i] + r0, force) + cs.cross(e, force_s))

    C_dq, G, B = (_project(*wrenches[name], Rs, os) for name in ("coriolis", "gravity", "buoyancy"))
    tau_h = _project(f_fluid, n_fluid, Rs, os)
    return C_dq, G, B, tau_h


def mass_and_bias(layout, arm, q, dq, u_f, a_f):
    """``M = M_rb + M_am`` and ``H = C dq + G + B + tau_h`` of eq. (1), as SX.

    ``M`` sums the rigid and added-mass spatial inertias of each link first,
    one congruence per link instead of two.
    """
    p = layout.unpack(arm)
    Rs, os = frames(p["alpha"], p["a"], p["d"], q)
    spatial = [rb + am for rb, am in zip(p["spatial_rb"], p["spatial_am"], strict=True)]
    C_dq, G, B, tau_h = _bias(layout, p, Rs, os, dq, u_f, a_f)
    return _mass(Rs, os, spatial), C_dq + G + B + tau_h


def build_dynamics(layout):
    """The CasADi functions of eq. (1) for arms of ``layout``'s structure.

    Parameters
    ----------
    layout : ArmLayout

    Returns
    -------
    dict of casadi.Function
        ``"terms"``: ``(q, dq, u_f, a_f, arm) -> (M_rb, M_am, C_dq, G, B, tau_h)``;
        ``"mass_bias"``: ``-> (M, H)`` with ``M = M_rb + M_am`` and
        ``H = C_dq + G + B + tau_h``; ``"mass"``: ``(q, arm) -> M``.
    """
    if not isinstance(layout, ArmLayout):
        raise TypeError(f"layout must be an ArmLayout, got {type(layout).__name__}")
    m = layout.m
    q, dq = cs.SX.sym("q", m), cs.SX.sym("dq", m)
    u_f, a_f = cs.SX.sym("u_f", 3), cs.SX.sym("a_f", 3)
    arm = cs.SX.sym("arm", layout.size)
    M_rb, M_am, C_dq, G, B, tau_h = _terms(layout, arm, q, dq, u_f, a_f)
    args, names = [q, dq, u_f, a_f, arm], ["q", "dq", "u_f", "a_f", "arm"]
    dense = cs.densify
    return {
        "terms": cs.Function(
            "fismc_terms",
            args,
            [dense(M_rb), dense(M_am), dense(C_dq), dense(G), dense(B), dense(tau_h)],
            names,
            ["M_rb", "M_am", "C_dq", "G", "B", "tau_h"],
        ),
        "mass_bias": cs.Function(
            "fismc_mass_bias",
            args,
            [dense(M) for M in mass_and_bias(layout, arm, q, dq, u_f, a_f)],
            names,
            ["M", "H"],
        ),
        "mass": cs.Function(
            "fismc_mass",
            [q, arm],
            [dense(mass_and_bias(layout, arm, q, dq, u_f, a_f)[0])],
            ["q", "arm"],
            ["M"],
        ),  # fmt: skip
    }

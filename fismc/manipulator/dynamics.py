"""Rigid-body, buoyancy and strip-theory hydrodynamic terms of eq. (1).

``M(theta) ddtheta + C(theta, dtheta) dtheta + G(theta) + B(theta) + tau_h = tau``
(eq. 1 without ``tau_d``). ``M`` is the rigid-body plus added-mass inertia;
``tau_h`` collects drag, the Froude-Krylov plus added-mass force of the current
acceleration and the velocity-product part of the added-mass reaction (SPEC §3).
All the terms sit on the left-hand side: they are the torques the joints must
supply, ``tau_h = -sum_s J_v(s)^T f(s) w_s``.

The kernel walks the chain once: a forward recursion of link velocities and
of the accelerations at ``ddtheta = 0``, one wrench per link and per term,
and suffix sums projected on the joint axes. ``M`` comes from the link
Jacobians and the constant spatial inertias of `bodies.LinkBodies`.
"""

import numpy as np

from .kinematics import frames_into
from .vec3 import add, axis_z, cross, dot, jit, rot, rot_t, row, scale, sub

__all__ = ["mass_kernel", "dynamics_kernel"]


@jit
def _accumulate_mass(R, o, spatial, M):
    """``M += sum_i J_i^T S_i J_i`` with ``J_i`` the link-origin Jacobian in frame ``i``."""
    m = R.shape[0]
    cols = np.empty((m, 6))
    s_cols = np.empty((m, 6))
    for i in range(m):
        oi = row(o, i)
        for j in range(i + 1):
            z = axis_z(R, j)
            lin = rot_t(R, i, cross(z, sub(oi, row(o, j))))
            ang = rot_t(R, i, z)
            for r in range(3):
                cols[j, r] = lin[r]
                cols[j, 3 + r] = ang[r]
        for j in range(i + 1):
            for r in range(6):
                acc = 0.0
                for c in range(6):
                    acc += spatial[i, r, c] * cols[j, c]
                s_cols[j, r] = acc
        for j in range(i + 1):
            for k in range(j, i + 1):
                acc = 0.0
                for r in range(6):
                    acc += cols[j, r] * s_cols[k, r]
                M[j, k] += acc
                if k != j:
                    M[k, j] += acc


@jit
def mass_kernel(R, o, spatial_rb, spatial_am):
    """Rigid-body and added-mass inertia matrices ``sum_i J_i^T S_i J_i``."""
    m = R.shape[0]
    M_rb = np.zeros((m, m))
    M_am = np.zeros((m, m))
    _accumulate_mass(R, o, spatial_rb, M_rb)
    _accumulate_mass(R, o, spatial_am, M_am)
    return M_rb, M_am


@jit
def _project(f, n, R, o, tau):
    """Joint torques of per-link wrenches (force, moment about the base origin)."""
    m = R.shape[0]
    f_sum = (0.0, 0.0, 0.0)
    n_sum = (0.0, 0.0, 0.0)
    for j in range(m - 1, -1, -1):
        f_sum = add(f_sum, row(f, j))
        n_sum = add(n_sum, row(n, j))
        tau[j] = dot(axis_z(R, j), sub(n_sum, cross(row(o, j), f_sum)))


@jit
def _normal(e, u):
    """``(I - e e^T) u``: the part of ``u`` normal to the tube axis ``e``."""
    return sub(u, scale(dot(e, u), e))


@jit
def _put(arr, i, v):
    arr[i, 0], arr[i, 1], arr[i, 2] = v[0], v[1], v[2]


@jit
def dynamics_kernel(
    alpha,
    a,
    d,
    mass,
    com,
    inertia,
    spatial_rb,
    spatial_am,
    buoyancy,
    cob,
    pt_link,
    pt_r,
    pt_axis,
    pt_w,
    fluid,
    q,
    dq,
    u_f,
    a_f,
):
    """All terms of eq. (1) at ``(q, dq)`` in the current ``(u_f, a_f)``.

    ``fluid = (rho_w, C_D, C_M, r_out, g)``. Returns
    ``M_rb, M_am, C dq, G, B, tau_h``.
    """
    m = q.shape[0]
    rho_w, c_d, c_m, r_out, g = fluid[0], fluid[1], fluid[2], fluid[3], fluid[4]
    area = np.pi * r_out * r_out
    R = np.empty((m, 3, 3))
    o = np.empty((m, 3))
    frames_into(alpha, a, d, q, R, o)
    M_rb, M_am = mass_kernel(R, o, spatial_rb, spatial_am)

    # forward recursion: velocities, and accelerations with ddq = 0
    omega = np.empty((m, 3))
    vel = np.empty((m, 3))
    acc_ang = np.empty((m, 3))
    acc = np.empty((m, 3))
    w, v, al, ac, op = (
        (0.0, 0.0, 0.0),
        (0.0, 0.0, 0.0),
        (0.0, 0.0, 0.0),
        (0.0, 0.0, 0.0),
        (0.0, 0.0, 0.0),
    )
    for i in range(m):
        oi = row(o, i)
        delta = sub(oi, op)
        v = add(v, cross(w, delta))
        ac = add(ac, add(cross(al, delta), cross(w, cross(w, delta))))
        spin = scale(dq[i], axis_z(R, i))
        al = add(al, cross(w, spin))
        w = add(w, spin)
        op = oi
        _put(omega, i, w)
        _put(vel, i, v)
        _put(acc_ang, i, al)
        _put(acc, i, ac)

    # wrenches the joints must supply, per link: 0 Coriolis, 1 gravity, 2 buoyancy, 3 fluid
    f = np.zeros((4, m, 3))
    n = np.zeros((4, m, 3))
    for i in range(m):
        oi, wi, ali = row(o, i), row(omega, i), row(acc_ang, i)
        c = rot(R, i, row(com, i))
        a_c = add(row(acc, i), add(cross(ali, c), cross(wi, cross(wi, c))))
        f_in = scale(mass[i], a_c)
        # world inertia times a vector: R I R^T v
        Iw_al = rot(R, i, rot(inertia, i, rot_t(R, i, ali)))
        Iw_w = rot(R, i, rot(inertia, i, rot_t(R, i, wi)))
        n_in = add(Iw_al, cross(wi, Iw_w))
        _put(f[0], i, f_in)
        _put(n[0], i, add(n_in, cross(add(oi, c), f_in)))
        f_grav = (0.0, 0.0, mass[i] * g)
        _put(f[1], i, f_grav)
        _put(n[1], i, cross(add(oi, c), f_grav))
        f_buoy = (0.0, 0.0, -buoyancy[i])
        _put(f[2], i, f_buoy)
        _put(n[2], i, cross(add(oi, rot(R, i, row(cob, i))), f_buoy))

    diameter = 2.0 * r_out
    uf = (u_f[0], u_f[1], u_f[2])
    af = (a_f[0], a_f[1], a_f[2])
    for k in range(pt_w.shape[0]):
        i = pt_link[k]
        wi = row(omega, i)
        rr = rot(R, i, row(pt_r, k))
        e = rot(R, i, row(pt_axis, k))
        v_p = add(row(vel, i), cross(wi, rr))
        a_p = add(row(acc, i), add(cross(row(acc_ang, i), rr), cross(wi, cross(wi, rr))))
        u_n = _normal(e, sub(uf, v_p))
        speed = np.sqrt(dot(u_n, u_n))
        f_ext = scale(
            pt_w[k],
            add(
                scale(0.5 * rho_w * c_d * diameter * speed, u_n),
                sub(
                    scale(rho_w * area * (1.0 + c_m), _normal(e, af)),
                    scale(rho_w * c_m * area, _normal(e, a_p)),
                ),
            ),
        )
        _put(f[3], i, sub(row(f[3], i), f_ext))
        _put(n[3], i, sub(row(n[3], i), cross(add(row(o, i), rr), f_ext)))

    out = np.empty((4, m))
    for term in range(4):
        _project(f[term], n[term], R, o, out[term])
    return M_rb, M_am, out[0], out[1], out[2], out[3]

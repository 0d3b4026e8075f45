"""An independent rigid-body model in Pinocchio, built from the D-H table and conventions §3.

The link bodies are derived here from the text of docs/conventions.md (segment ownership, hollow
tube formulas), not from fismc, so that a misread convention on either side shows.
"""

import numpy as np
import pinocchio as pin


def _rot_x(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _tube(mass, r_out, r_in, length, axis, centre):
    """pin.Inertia of a hollow tube: axial m(ro²+ri²)/2, transverse m(3(ro²+ri²)+l²)/12."""
    axial = mass * (r_out**2 + r_in**2) / 2
    transverse = mass * (3 * (r_out**2 + r_in**2) + length**2) / 12
    e = np.asarray(axis, float) / np.linalg.norm(axis)
    inertia = transverse * np.eye(3) + (axial - transverse) * np.outer(e, e)
    return pin.Inertia(mass, np.asarray(centre, float), inertia)


def build(params):
    """Pinocchio model (revolute z joints) of the rigid part of ``params``."""
    model = pin.Model()
    model.gravity.linear = np.array([0.0, 0.0, -params.g])
    r_out, r_in = params.radius, params.radius - params.wall
    per_metre = params.density * np.pi * (r_out**2 - r_in**2)
    parent = 0
    m = params.m
    for i in range(m):
        alpha, a, d = params.alpha[i], params.a[i], params.d[i]
        placement = pin.SE3(_rot_x(alpha), np.array([a, -np.sin(alpha) * d, np.cos(alpha) * d]))
        parent = model.addJoint(parent, pin.JointModelRZ(), placement, f"joint{i + 1}")
        body = pin.Inertia.Zero()
        if i < m - 1:
            a_next, d_next, al_next = params.a[i + 1], params.d[i + 1], params.alpha[i + 1]
            if a_next:
                body += _tube(
                    per_metre * abs(a_next),
                    r_out,
                    r_in,
                    abs(a_next),
                    [1, 0, 0],
                    [a_next / 2, 0, 0],
                )
            if d_next:
                z_next = np.array([0.0, -np.sin(al_next), np.cos(al_next)])
                centre = np.array([a_next, 0, 0]) + z_next * d_next / 2
                body += _tube(per_metre * abs(d_next), r_out, r_in, abs(d_next), z_next, centre)
        else:
            ell, e = params.tool_length, np.asarray(params.tool_axis)
            body += _tube(per_metre * ell, r_out, r_in, ell, e, e * ell / 2)
        model.appendBodyToJoint(parent, body, pin.SE3.Identity())
    return model


def rigid_terms(model, q, dq):
    """``M``, ``C dq`` and ``G`` from CRBA and the recursive Newton-Euler algorithm."""
    data = model.createData()
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    G = pin.computeGeneralizedGravity(model, data, q).copy()
    cdq = pin.nonLinearEffects(model, data, q, dq) - G
    return M, cdq, G

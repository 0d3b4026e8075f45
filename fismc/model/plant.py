"""The uncertain plant of eq. (2) and the disturbance it feels (eq. 3), as CasADi expressions.

conventions §3: ``(1 + delta) (M0 ddtheta + H0) = tau + M0 d_tau`` with ``M0, H0``
of eq. (1) at the true state and current, and the lumped disturbance
``d = ddtheta - M0^-1 (tau - H0) = (d_tau - delta M0^-1 tau) / (1 + delta)``.
"""

import casadi as cs

from .block import block_model
from .dynamics import mass_and_bias
from .kinematics import end_effector
from .layout import arm_layout
from .linalg import spd_solve
from .ranges import paper_bounds

__all__ = ["plant_model", "end_effector_model"]


def plant_model(arm):
    """`BlockModel` of the plant: ``x = (theta, dtheta)``, ``u = (tau, d_tau, u_f, a_f)``,
    ``y = (theta, dtheta, d)``; param ``delta``."""
    layout, vector = arm_layout(arm)
    m = layout.m

    def law(t, x, u, p):
        q, dq = x[:m], x[m:]
        tau, d_tau, u_f, a_f = u[:m], u[m : 2 * m], u[2 * m : 2 * m + 3], u[2 * m + 3 :]
        M0, H0 = mass_and_bias(layout, p["fixed"], q, dq, u_f, a_f)
        delta = p["delta"]
        ddq = spd_solve(M0, (tau + M0 @ d_tau) / (1.0 + delta) - H0)
        d = (d_tau - delta * spd_solve(M0, tau)) / (1.0 + delta)
        return cs.vertcat(dq, ddq), cs.vertcat(q, dq, d)

    return block_model(f"plant_{layout.key}", 2 * m, 2 * m + 6, [("delta", 1)], vector, law,
                       paper_bounds(["delta"]))  # fmt: skip


def end_effector_model(arm):
    """`BlockModel` of the forward kinematics ``theta -> p`` (static)."""
    p = arm.params
    m = p.m

    def law(t, x, u, params):
        return None, end_effector(params["fixed"], u)[0]

    return block_model(f"end_effector_m{m}", 0, m, [], p.chain.vector, law)

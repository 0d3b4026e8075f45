"""The control laws as CasADi expressions: FISMC (eqs. 4, 10, 15), DO-PD (eq. 16) and
DO-PID-SMC (eqs. 17-18).

Every controller reads ``u = (theta_d, dtheta_d, ddtheta_d, theta, dtheta, d_hat,
u_f, a_f)``, computes ``F_omega = -M0^-1 H0 - ddtheta_d`` (eq. 6) and outputs
``tau = M0 U_omega`` and ``Fu = F_omega + U_omega`` first.
"""

import casadi as cs

from .block import block_model
from .dynamics import mass_and_bias
from .layout import arm_layout
from .linalg import spd_solve
from .ranges import paper_bounds
from .switching import sat, sat_power

__all__ = ["controller_model", "fismc_model", "pd_model", "pid_smc_model", "surface_rate"]


def controller_model(kind, arm, params, nx, law, bounds=None):
    """A controller `BlockModel` from its law, e.g. a controller of your own.

    Parameters
    ----------
    kind : str
        A name of the law (with the arm's structure, it names the compiled library).
    arm : Manipulator
        The nominal model ``M0, H0`` of eq. (6).
    params : list of (str, int)
        The law's params and their sizes, in the order ``p`` packs them.
    nx : int
        States of the law.
    law : callable
        ``law(x, e, p, F) -> (dx or None, U, extra outputs)`` on CasADi SX: ``e``
        has ``theta_d, dtheta_d, ddtheta_d, theta, dtheta, d_hat, theta_e,
        omega_e``; ``p`` the params by name; ``F = F_omega`` of eq. (6). The
        block outputs ``tau = M0 U``, ``Fu = F + U`` and the extra outputs.
    bounds : dict, optional
        The allowed ranges of the law's params, name -> ``(low, high, low excluded,
        high excluded)``; default none (the paper's ranges rule only the paper's laws).

    Returns
    -------
    fismc.model.block.BlockModel
    """
    layout, vector = arm_layout(arm)
    m = layout.m

    def full(t, x, u, p):
        parts = [u[k * m : (k + 1) * m] for k in range(6)]
        names = ("theta_d", "dtheta_d", "ddtheta_d", "theta", "dtheta", "d_hat")
        e = dict(zip(names, parts, strict=True))
        e["theta_e"], e["omega_e"] = e["theta"] - e["theta_d"], e["dtheta"] - e["dtheta_d"]
        u_f, a_f = u[6 * m : 6 * m + 3], u[6 * m + 3 :]
        M0, H0 = mass_and_bias(layout, p["fixed"], e["theta"], e["dtheta"], u_f, a_f)
        F = -spd_solve(M0, H0) - e["ddtheta_d"]
        dx, U, extra = law(x, e, p, F)
        return dx, cs.vertcat(M0 @ U, F + U, *extra)

    key = f"{kind}_{layout.key}"
    return block_model(key, nx, 6 * m + 6, params, vector, full, bounds)


def surface_rate(theta_e, omega_e, C1, C2, alpha2, varpi2):
    """``C2([w^a2] + [w^v2]) + C1([th^a1] + [th^v1])``, the integrand of eq. (4), with
    ``a1 = a2 / (2 - a2)``, ``v1 = v2 / (2 - v2)`` (conventions §2)."""
    a1, v1 = alpha2 / (2.0 - alpha2), varpi2 / (2.0 - varpi2)
    w, th = omega_e, theta_e
    return C2 * cs.sign(w) * (cs.fabs(w) ** alpha2 + cs.fabs(w) ** varpi2) + C1 * cs.sign(th) * (
        cs.fabs(th) ** a1 + cs.fabs(th) ** v1
    )


def fismc_model(arm):
    """FISMC: ``x = (integral, w)``; outputs ``tau, Fu, s, w, integral``."""
    m = arm.m
    names = ("C1", "C2", "alpha2", "varpi2", "Kp", "Kw", "eps")

    def law(x, e, p, F):
        integral, w = x[:m], x[m:]
        s = e["omega_e"] + integral
        rate = surface_rate(e["theta_e"], e["omega_e"], p["C1"], p["C2"], p["alpha2"],
                            p["varpi2"])  # fmt: skip
        cont = p["continuous_sat"]
        U = -rate - e["d_hat"] - F - p["Kp"] * sat_power(s, 2 / 3, p["eps"], cont) + w
        dx = cs.vertcat(rate, -p["Kw"] * sat_power(s, 1 / 3, p["eps"], cont))
        return dx, U, (s, w, integral)

    params = [(n, m) for n in names] + [("continuous_sat", 1)]
    return controller_model("fismc", arm, params, 2 * m, law, paper_bounds(names))


def pd_model(arm):
    """DO-PD (eq. 16), static: ``U = -C2 omega_e - C1 theta_e - d_hat - F``."""

    def law(x, e, p, F):
        return None, -p["C2"] * e["omega_e"] - p["C1"] * e["theta_e"] - e["d_hat"] - F, ()

    return controller_model("pd", arm, [("C1", arm.m), ("C2", arm.m)], 0, law,
                            paper_bounds(("C1", "C2")))  # fmt: skip


def pid_smc_model(arm):
    """DO-PID-SMC (eqs. 17-18): ``x = int theta_e dt``; outputs ``tau, Fu, s, x``."""

    def law(x, e, p, F):
        s = e["omega_e"] + p["C2"] * e["theta_e"] + p["C1"] * x
        U = (-p["C2"] * e["omega_e"] - p["C1"] * e["theta_e"] - e["d_hat"] - F
             - p["sigma"] * sat(s, p["eps"], p["continuous_sat"]))  # fmt: skip
        return e["theta_e"], U, (s, x)

    names = ("C1", "C2", "sigma", "eps")
    params = [(n, arm.m) for n in names] + [("continuous_sat", 1)]
    return controller_model("pid_smc", arm, params, arm.m, law, paper_bounds(names))

"""The finite-time disturbance observer of eq. (8) as CasADi expressions (conventions §2).

Per joint, with ``omega_e = dtheta - dtheta_d``:
``v0 = -lambda0 L^(1/3) [(z0 - omega_e)^(2/3)] + z1``, ``dz0 = v0 + Fu``;
``v1 = -lambda1 L^(1/2) [(z1 - v0)^(1/2)] + z2``, ``dz1 = v1``;
``dz2 = -lambda2 L sign(z2 - v1)``.
"""

import casadi as cs

from .block import block_model
from .ranges import paper_bounds
from .switching import sig

__all__ = ["observer_model", "OBSERVER_PARAMS"]

#: The observer's tunable params, one entry per joint each.
OBSERVER_PARAMS = ("lambda0", "lambda1", "lambda2", "L")


def observer_model(m):
    """`BlockModel` of eq. (8): ``u = (dtheta, dtheta_d, Fu)``, ``x = y = (z0, z1, z2)``."""

    def law(t, x, u, p):
        z0, z1, z2 = x[:m], x[m : 2 * m], x[2 * m :]
        omega_e = u[:m] - u[m : 2 * m]
        lam0, lam1, lam2, L = (p[name] for name in OBSERVER_PARAMS)
        v0 = -lam0 * L ** (1 / 3) * sig(z0 - omega_e, 2 / 3) + z1
        v1 = -lam1 * L**0.5 * sig(z1 - v0, 0.5) + z2
        return cs.vertcat(v0 + u[2 * m :], v1, -lam2 * L * cs.sign(z2 - v1)), x

    return block_model(f"observer_m{m}", 3 * m, 3 * m, [(n, m) for n in OBSERVER_PARAMS], [], law,
                       paper_bounds(OBSERVER_PARAMS))  # fmt: skip

"""Plant block of Fig. 2: the true manipulator under uncertainty and disturbance.

The true plant of eq. (2) with the uncertainty of the paper's cases 3-5
(conventions §3): ``(1 + delta) (M0 ddtheta + H0) = tau + M0 d_tau``, with ``M0, H0``
the nominal model of eq. (1) evaluated at the true state and current. It
also outputs the lumped disturbance it actually feels (eq. 3),
``d = ddtheta - M0^-1 (tau - H0) = (d_tau - delta M0^-1 tau) / (1 + delta)``,
so that ``E_d`` of eq. (19) compares the observer with the truth.
"""

import numpy as np

from ..model.plant import plant_model
from .compiled_system import compiled_system
from .parameters import check_params
from .signals import labels

__all__ = ["plant_block"]


def plant_block(arm, delta=0.0, name="plant"):
    """Plant block: states ``theta, dtheta``; inputs ``tau, d_tau, u_f, a_f``.

    Parameters
    ----------
    arm : Manipulator
        Nominal model ``M0, H0`` of eq. (2).
    delta : float
        Relative uncertainty ``Delta M = delta M0`` etc. (block param
        ``delta``, > -1; the paper's cases 3-5 use 0.1).
    name : str

    Returns
    -------
    control.NonlinearIOSystem
        Outputs ``theta[i], dtheta[i], d[i]``.

    Examples
    --------
    >>> import numpy as np
    >>> from fismc.manipulator import Manipulator, paper_arm, THETA0_PAPER
    >>> arm = Manipulator(paper_arm())
    >>> plant = plant_block(arm)
    >>> x0 = np.concatenate([THETA0_PAPER, np.zeros(6)])
    >>> hold = arm.terms(THETA0_PAPER, np.zeros(6)).H  # torque that holds the pose
    >>> u = np.concatenate([hold, np.zeros(6), [0.1, 0, 0], [0.01, 0, 0]])
    >>> bool(np.allclose(plant.dynamics(0, x0, u), 0, atol=1e-9))
    True
    """
    m = arm.m
    check_params({"delta": delta})
    if np.ndim(delta) != 0:
        raise ValueError(f"delta must be a number, got {delta!r}")

    states = labels("theta", m) + labels("dtheta", m)
    return compiled_system(
        plant_model(arm),
        name,
        {"delta": float(delta)},
        states,
        labels("tau", m) + labels("d_tau", m) + labels("u_f", m) + labels("a_f", m),
        states + labels("d", m),
        {"d": ("tau", "d_tau")},  # theta, dtheta are states
    )

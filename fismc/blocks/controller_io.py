"""What the three controllers share: their inputs and the nominal model of eq. (6).

Every controller reads the reference, the measured state, the observer's
``d_hat`` and the current, and computes ``F_omega = -M0^-1 H0 - ddtheta_d``
(eq. 6); it outputs ``tau = M0 U_omega`` and ``Fu = F_omega + U_omega`` for
the observer (eq. 8).
"""

from dataclasses import dataclass

import control as ct
import numpy as np

from .compiled_system import compiled_system
from .declaration import own
from .parameters import check_params, joint_vector
from .signals import labels

__all__ = [
    "ControllerInputs",
    "split_inputs",
    "nominal",
    "controller_system",
    "compiled_controller",
    "gains",
    "ERRORS_AND_ESTIMATE",
]

INPUT_SIGNALS = ("theta_d", "dtheta_d", "ddtheta_d", "theta", "dtheta", "d_hat", "u_f", "a_f")


@dataclass(frozen=True)
class ControllerInputs:
    """The inputs of a controller block, split by signal."""

    theta_d: np.ndarray
    dtheta_d: np.ndarray
    ddtheta_d: np.ndarray
    theta: np.ndarray
    dtheta: np.ndarray
    d_hat: np.ndarray
    u_f: np.ndarray
    a_f: np.ndarray

    @property
    def theta_e(self):
        return self.theta - self.theta_d

    @property
    def omega_e(self):
        return self.dtheta - self.dtheta_d


def split_inputs(u, m):
    """`ControllerInputs` from a controller's input vector.

    Parameters
    ----------
    u : ndarray
        The inputs in the order of `INPUT_SIGNALS` (``6 m + 6`` entries).
    m : int
        Number of joints.

    Returns
    -------
    ControllerInputs

    Examples
    --------
    >>> u = np.arange(6 * 2 + 6, dtype=float)  # m = 2: six joint signals, then the current
    >>> inp = split_inputs(u, 2)
    >>> inp.theta, inp.omega_e, inp.u_f
    (array([6., 7.]), array([6., 6.]), array([12., 13., 14.]))
    """
    k = 6 * m
    return ControllerInputs(
        u[:m],
        u[m : 2 * m],
        u[2 * m : 3 * m],
        u[3 * m : 4 * m],
        u[4 * m : 5 * m],
        u[5 * m : k],
        u[k : k + 3],
        u[k + 3 : k + 6],
    )


def nominal(arm, inp):
    """``M0(theta)`` and ``F_omega = -M0^-1 H0 - ddtheta_d`` of eq. (6).

    Parameters
    ----------
    arm : Manipulator
        The nominal model.
    inp : ControllerInputs

    Returns
    -------
    M0 : ndarray, shape (m, m)
    F : ndarray, shape (m,)

    Examples
    --------
    >>> from fismc.manipulator import Manipulator, paper_arm, THETA0_PAPER
    >>> arm = Manipulator(paper_arm())
    >>> q, zeros = THETA0_PAPER, np.zeros(12)
    >>> u = np.r_[q, zeros, q, zeros, 0.1, 0, 0, 0.01, 0, 0]
    >>> M0, F = nominal(arm, split_inputs(u, 6))
    >>> M0.shape, F.shape
    ((6, 6), (6,))
    """
    M0, H0 = arm.mass_and_bias(inp.theta, inp.dtheta, inp.u_f, inp.a_f)
    return M0, -np.linalg.solve(M0, H0) - inp.ddtheta_d


def gains(m, **values):
    """Each gain broadcast to m entries (a named `ValueError` for a wrong size or a value
    that is not a finite number).

    No range is checked here: a block checks its params against the ranges its law
    declares when it is made (`fismc.blocks.compiled_system.compiled_system`, from
    ``BlockModel.bounds``), so ``Kp = -5`` of a law of your own that declares no range
    is taken, and the same on fismc's FISMC is refused.
    """
    vectors = {name: joint_vector(name, value, m) for name, value in values.items()}
    for name, vector in vectors.items():
        if not np.all(np.isfinite(vector)):
            raise ValueError(f"{name} must be finite, got {vector}")
    return vectors


#: The errors, d_hat: what ``Fu = F_omega + U_omega`` reads (F_omega cancels in it).
ERRORS_AND_ESTIMATE = ("theta_d", "dtheta_d", "theta", "dtheta", "d_hat")


def _labels(m, states, outputs):
    inputs = [lbl for sig in INPUT_SIGNALS for lbl in labels(sig, m)]
    out = labels("tau", m) + labels("Fu", m) + [lbl for sig in outputs for lbl in labels(sig, m)]
    st = [lbl for sig in states for lbl in labels(sig, m)] if states else None
    return inputs, out, st


def compiled_controller(model, m, name, states, outputs, params, reads):
    """A controller block on the compiled functions of ``model`` (`fismc.model.controllers`),
    with the shared inputs and ``tau, Fu`` first; ``reads`` as for `controller_system`."""
    inputs, out, st = _labels(m, states, outputs)
    return compiled_system(model, name, params, st, inputs, out, {"tau": INPUT_SIGNALS, **reads})


def controller_system(arm, name, dynamics, output, states, outputs, params, reads,
                      bounds=None):  # fmt: skip
    """A controller ``NonlinearIOSystem`` of Python functions, with the shared inputs and
    ``tau, Fu`` first (a controller of your own; see `split_inputs` and `nominal`).

    ``reads`` declares, for each output signal but ``tau`` (which reads every
    input), the input signals it reads at the same instant (its direct
    feedthrough); outputs not named are states. ``bounds`` declares the allowed
    ranges of ``params`` (name -> ``(low, high, low excluded, high excluded)``),
    checked now and for values given at run time; default none.
    """
    check_params(params, bounds or {})
    inputs, out, st = _labels(arm.m, states, outputs)
    system = ct.nlsys(
        dynamics if states else None,
        output,
        name=name,
        params=params,
        inputs=inputs,
        outputs=out,
        states=st,
    )
    return own(system, {"tau": INPUT_SIGNALS, **reads}, bounds or {})

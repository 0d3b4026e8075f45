"""DO-PID-SMC controller of case 4, eqs. (17)-(18).

::

    s = ω_e + C₂ θ_e + C₁ ∫₀ᵗ θ_e dt
    U = −C₂ ω_e − C₁ θ_e − d̂ − F_ω − σ sat(s)

with ``sat`` of eq. (15) and ``sigma = max_i(k_wi k_pi) = 0.5`` (conventions §2).
"""

from ..model.controllers import pid_smc_model
from .controller_io import ERRORS_AND_ESTIMATE, compiled_controller, gains

__all__ = ["pid_smc_block"]


def pid_smc_block(arm, C1=4.0, C2=4.0, sigma=0.5, eps=0.3, continuous_sat=False, name="controller"):
    """DO-PID-SMC block (eqs. 17-18).

    Parameters
    ----------
    arm : Manipulator
    C1, C2 : float or array_like of m
        Diagonal gains, > 0.
    sigma : float or array_like
        Switching gain, > 0 (case 4: 0.5).
    eps : float or array_like
        Boundary layer of `sat`, > 0.
    continuous_sat : bool
        Continuous variant of `sat` (conventions §1).
    name : str
        The block's name in a loop.

    Returns
    -------
    control.NonlinearIOSystem
        State ``theta_e_integral[i] = int theta_e dt`` (rad s); outputs ``tau[i], Fu[i],
        s[i], theta_e_integral[i]``.

    Examples
    --------
    >>> from fismc.manipulator import Manipulator, paper_arm
    >>> pid_smc_block(Manipulator(paper_arm())).state_labels[0]
    'theta_e_integral[0]'
    """
    m = arm.m
    params = gains(m, C1=C1, C2=C2, sigma=sigma, eps=eps)
    params["continuous_sat"] = bool(continuous_sat)

    reads = {"Fu": ERRORS_AND_ESTIMATE, "s": ("theta_d", "dtheta_d", "theta", "dtheta")}  # eq. 18
    states, outputs = ("theta_e_integral",), ("s", "theta_e_integral")
    return compiled_controller(pid_smc_model(arm), m, name, states, outputs, params, reads)

"""FISMC of Theorem 1: fractional integral sliding surface (eq. 4) and law (eqs. 10, 15).

::

    s   = ω_e + ∫₀ᵗ C₂([ω_e^α₂] + [ω_e^ϖ₂]) + C₁([θ_e^α₁] + [θ_e^ϖ₁]) dt
    U_ω = −C₂([ω_e^α₂] + [ω_e^ϖ₂]) − C₁([θ_e^α₁] + [θ_e^ϖ₁]) − d̂ − F_ω
          − K_p [s^(2/3)] + w,      ẇ = −K_w [s^(1/3)]

with ``alpha1 = alpha2 / (2 - alpha2)``, ``varpi1 = varpi2 / (2 - varpi2)``
(conventions §2), ``sign`` replaced by ``sat`` of eq. (15) in ``[s^p]``, and the
torque ``tau = M0 U_omega``.
"""

from ..model.controllers import fismc_model
from .controller_io import ERRORS_AND_ESTIMATE, compiled_controller, gains

__all__ = ["fismc_block", "TABLE2"]

#: Table 2 of the paper (conventions §5), by case.
TABLE2 = {
    1: dict(C1=4.0, C2=4.0, alpha2=7 / 8, varpi2=9 / 8, Kp=5.0, Kw=0.1, eps=0.3),
    5: dict(C1=4.0, C2=4.0, alpha2=7 / 8, varpi2=9 / 8, Kp=10.0, Kw=0.05, eps=0.3),
}


def fismc_block(
    arm,
    C1=4.0,
    C2=4.0,
    alpha2=7 / 8,
    varpi2=9 / 8,
    Kp=5.0,
    Kw=0.1,
    eps=0.3,
    continuous_sat=False,
    name="controller",
):
    """FISMC block (eqs. 4, 10, 15); Table 2 "Case 1" gains by default.

    Parameters
    ----------
    arm : Manipulator
        Nominal model ``M0, H0``.
    C1, C2, Kp, Kw : float or array_like of m
        Diagonal gains, > 0.
    alpha2 : float or array_like, in (0, 1)
    varpi2 : float or array_like, in (1, 2)
    eps : float or array_like
        Boundary layer of `sat` (eq. 15), > 0.
    continuous_sat : bool
        Use the continuous variant of `sat` (conventions §1) instead of eq. (15).
    name : str

    Returns
    -------
    control.NonlinearIOSystem
        States ``integral[i]`` (the integral of eq. 4) and ``w[i]`` (eq. 10);
        outputs ``tau[i], Fu[i], s[i], w[i], integral[i]``.

    Examples
    --------
    >>> from fismc.manipulator import Manipulator, paper_arm
    >>> ctrl = fismc_block(Manipulator(paper_arm()), **TABLE2[5])
    >>> ctrl.nstates, ctrl.ninputs, ctrl.noutputs
    (12, 42, 30)
    """
    m = arm.m
    params = gains(m, C1=C1, C2=C2, alpha2=alpha2, varpi2=varpi2, Kp=Kp, Kw=Kw, eps=eps)
    params["continuous_sat"] = bool(continuous_sat)

    reads = {"Fu": ERRORS_AND_ESTIMATE, "s": ("dtheta_d", "dtheta")}  # s = omega_e + integral
    states, outputs = ("integral", "w"), ("s", "w", "integral")
    return compiled_controller(fismc_model(arm), m, name, states, outputs, params, reads)

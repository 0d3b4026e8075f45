"""DO-PD controller of case 3, eq. (16): ``U = -C2 omega_e - C1 theta_e - d_hat - F_omega``."""

from ..model.controllers import pd_model
from .controller_io import ERRORS_AND_ESTIMATE, compiled_controller, gains

__all__ = ["pd_block"]


def pd_block(arm, C1=4.0, C2=4.0, name="controller"):
    """DO-PD block (eq. 16), static; C1 = C2 = 4 as in case 3.

    Parameters
    ----------
    arm : Manipulator
    C1, C2 : float or array_like of m
        Diagonal gains, > 0.
    name : str
        The block's name in a loop.

    Returns
    -------
    control.NonlinearIOSystem
        Outputs ``tau[i], Fu[i]``.

    Examples
    --------
    >>> from fismc.manipulator import Manipulator, paper_arm
    >>> pd_block(Manipulator(paper_arm())).nstates
    0
    """
    m = arm.m
    params = gains(m, C1=C1, C2=C2)

    reads = {"Fu": ERRORS_AND_ESTIMATE}
    return compiled_controller(pd_model(arm), m, name, (), (), params, reads)

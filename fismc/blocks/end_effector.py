"""End-effector block of Fig. 2 (right): forward kinematics ``theta -> p``."""

from ..model.plant import end_effector_model
from .compiled_system import compiled_system
from .signals import labels

__all__ = ["end_effector_block"]


def end_effector_block(arm, name="end_effector"):
    """Static block: input ``theta[i]``, output the end-effector position ``p[0..2]``.

    Parameters
    ----------
    arm : Manipulator
    name : str
        The block's name in a loop.

    Returns
    -------
    control.NonlinearIOSystem

    Examples
    --------
    >>> from fismc.manipulator import Manipulator, paper_arm, THETA0_PAPER
    >>> ee = end_effector_block(Manipulator(paper_arm()))
    >>> ee.output(0, [], THETA0_PAPER).round(9) + 0.0
    array([10.72,  0.  ,  1.  ])
    """
    return compiled_system(
        end_effector_model(arm), name, {}, None, labels("theta", arm.m), labels("p", 3), True
    )

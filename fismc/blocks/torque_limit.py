"""A torque limit between controller and plant: each joint's torque clipped to its effort."""

import casadi as cs
import numpy as np

from ..model.block import block_model
from ..model.ranges import paper_bounds
from .compiled_system import compiled_system
from .parameters import check_params, joint_vector
from .signals import labels

__all__ = ["torque_limit_block"]


def torque_limit_block(arm, effort=None, name="torque_limit"):
    """Static block: ``tau[i] = clip(tau_cmd[i], -effort[i], effort[i])``.

    Compiled like every fismc block, so a loop with it runs fused. Wire it between a
    controller whose ``tau`` is renamed ``tau_cmd`` (`fismc.systems.rename`) and the plant.

    Parameters
    ----------
    arm : Manipulator
    effort : float or array_like of m, optional
        Torque limits, N m, > 0; the arm's (a URDF's ``<limit effort>``) by default.
    name : str

    Returns
    -------
    control.NonlinearIOSystem
        Inputs ``tau_cmd[i]``, outputs ``tau[i]``; param ``effort``.

    Examples
    --------
    >>> from fismc.manipulator import from_urdf
    >>> from fismc.manipulator.urdf import TWO_LINKS
    >>> limit = torque_limit_block(from_urdf(TWO_LINKS, fluid=None))  # efforts 80, 40 N m
    >>> limit.output(0.0, [], [100.0, -10.0])
    array([ 80., -10.])
    """
    m = arm.m
    if effort is None:
        effort = arm.limits.effort
        unlimited = [arm.joint_names[i] for i in np.flatnonzero(~np.isfinite(effort))]
        if unlimited:
            raise ValueError(f"joints {unlimited} have no effort limit: give effort=")
    effort = joint_vector("effort", effort, m)
    check_params({"effort": effort})

    def law(t, x, u, p):
        return None, cs.fmin(cs.fmax(u, -p["effort"]), p["effort"])

    model = block_model(f"torque_limit_m{m}", 0, m, [("effort", m)], [], law,
                        paper_bounds(["effort"]))  # fmt: skip
    return compiled_system(model, name, {"effort": effort}, None, labels("tau_cmd", m),
                           labels("tau", m), True)  # fmt: skip

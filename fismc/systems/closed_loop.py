"""The closed loop of Fig. 2, wired by signal name with ``ct.interconnect``."""

import control as ct
import numpy as np

from ..blocks.declaration import own
from ..blocks.signals import labels

__all__ = ["closed_loop", "no_observer_block", "OUTPUT_SIGNALS"]

#: Outputs of every closed loop, by block (SPEC §7 and the controller's internals).
OUTPUT_SIGNALS = {
    "reference": ("theta_d", "dtheta_d", "ddtheta_d", "p_d"),
    "plant": ("theta", "dtheta", "d"),
    "controller": ("tau", "Fu", "s", "w", "integral"),
    "observer": ("d_hat", "z0", "z2"),
    "disturbance": ("d_tau",),
    "current": ("u_f", "a_f"),
    "end_effector": ("p",),
}


def no_observer_block(m, name="observer"):
    """Stand-in for the observer when there is none (case 2): ``d_hat = 0``."""
    zero = np.zeros(m)
    system = ct.nlsys(
        None, lambda t, x, u, p: zero, name=name, inputs=0, outputs=labels("d_hat", m)
    )
    return own(system, False)


def closed_loop(
    reference,
    plant,
    controller,
    end_effector,
    disturbance,
    current,
    observer=None,
    name="closed_loop",
):
    """Wire the blocks of Fig. 2 into one system, by their signal names.

    Parameters
    ----------
    reference, plant, controller, end_effector, disturbance, current : NonlinearIOSystem
        The blocks of `fismc.blocks`; their names must be the defaults
        (``"reference"``, ``"plant"``, ...), which the outputs refer to.
    observer : NonlinearIOSystem, optional
        The disturbance observer; without it ``d_hat = 0`` (the paper's case 2).
    name : str

    Returns
    -------
    control.InterconnectedSystem
        No external inputs. Outputs: every signal of SPEC §7 that the blocks
        produce (``theta_d, dtheta_d, ddtheta_d, p_d, theta, dtheta, d, tau,
        Fu, d_hat, d_tau, u_f, a_f, p``), and the controller's ``s, w,
        integral`` and the observer's ``z0, z2`` where they have them.
    """
    m = plant.nstates // 2
    if observer is None:
        observer = no_observer_block(m)
    # evaluation needs no particular order; this one reads like Fig. 2, left to right
    blocks = [disturbance, current, reference, observer, controller, plant, end_effector]
    names = [b.name for b in blocks]
    expected = [
        "disturbance",
        "current",
        "reference",
        "observer",
        "controller",
        "plant",
        "end_effector",
    ]
    if names != expected:
        raise ValueError(f"blocks must be named {expected}, got {names}")
    outlist, outputs = [], []
    for blk in blocks:
        have = {lbl.partition("[")[0] for lbl in blk.output_labels}
        for sig in OUTPUT_SIGNALS[blk.name]:
            if sig in have:
                lbls = [lbl for lbl in blk.output_labels if lbl.partition("[")[0] == sig]
                outlist += [f"{blk.name}.{lbl}" for lbl in lbls]
                outputs += lbls
    return ct.interconnect(blocks, outlist=outlist, outputs=outputs, inputs=0, name=name)

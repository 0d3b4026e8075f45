"""The closed loop of Fig. 2, wired by signal name with ``ct.interconnect``.

Any further block (an actuator saturation, a sensor filter, noise) joins the
loop by its signal names: `rename` gives a block's signals other names, so that
a new block can sit between two others (the controller's ``tau`` renamed
``tau_cmd``, a saturation from ``tau_cmd`` to ``tau``).
"""

import copy

from ..blocks.compiled_system import compiled_system
from ..blocks.signals import labels
from ..model.block import zero_model
from .sampled import interconnect

__all__ = ["closed_loop", "no_observer_block", "rename", "PAPER_BLOCKS"]

#: The blocks of Fig. 2, by the names the loop gives them (in the order of Fig. 2).
PAPER_BLOCKS = (
    "disturbance", "current", "reference", "observer", "controller", "plant", "end_effector",
)  # fmt: skip


def no_observer_block(m, name="observer"):
    """Stand-in for the observer when there is none (case 2): ``d_hat = 0``.

    Parameters
    ----------
    m : int
        Number of joints.
    name : str
        The block's name in a loop.

    Returns
    -------
    control.NonlinearIOSystem

    Examples
    --------
    >>> blk = no_observer_block(3)
    >>> blk.output(0.0, [], []), blk.output_labels
    (array([0., 0., 0.]), ['d_hat[0]', 'd_hat[1]', 'd_hat[2]'])
    """
    return compiled_system(zero_model(m), name, {}, None, [], labels("d_hat", m), False)


def rename(sys, inputs=None, outputs=None, name=None):
    """A copy of ``sys`` whose signals carry other names.

    Parameters
    ----------
    sys : control.InputOutputSystem
    inputs, outputs : dict, optional
        Old signal name -> new one; a base name renames every entry (``"tau"``
        renames ``tau[0]``, ``tau[1]``, ...).
    name : str, optional
        A new name for the copy.

    Examples
    --------
    >>> import control as ct
    >>> blk = ct.nlsys(None, lambda t, x, u, p: u, inputs=["tau[0]", "tau[1]"],
    ...                outputs=["y[0]", "y[1]"], name="blk")
    >>> rename(blk, inputs={"tau": "tau_cmd"}).input_labels
    ['tau_cmd[0]', 'tau_cmd[1]']
    """
    new = copy.copy(sys)
    for kind, mapping in (("inputs", inputs), ("outputs", outputs)):
        if not mapping:
            continue
        current = list(getattr(sys, kind[:-1] + "_labels"))
        bases = {lbl.partition("[")[0] for lbl in current}
        unknown = [old for old in mapping if old not in current and old not in bases]
        if unknown:
            raise ValueError(f"{sys.name} has no {kind[:-1]} {unknown[0]!r}; it has {current}")
        renamed = []
        for lbl in current:
            base, bracket, rest = lbl.partition("[")
            if lbl in mapping:
                renamed.append(mapping[lbl])
            elif base in mapping:
                renamed.append(mapping[base] + bracket + rest)
            else:
                renamed.append(lbl)
        getattr(new, "set_" + kind)(renamed)
    if name is not None:
        new.name = name
    return new


def _check_wiring(blocks):
    """`ValueError` listing the signals no block drives, or that two blocks drive."""
    drivers = {}
    for blk in blocks:
        for lbl in blk.output_labels:
            drivers.setdefault(lbl, []).append(blk.name)
    twice = {lbl: names for lbl, names in drivers.items() if len(names) > 1}
    if twice:
        listed = "; ".join(f"{lbl} by {', '.join(names)}" for lbl, names in list(twice.items())[:8])
        raise ValueError(f"signals driven by more than one block: {listed}")
    missing = {}
    for blk in blocks:
        for lbl in blk.input_labels:
            if lbl not in drivers:
                missing.setdefault(blk.name, []).append(lbl)
    if missing:
        listed = "; ".join(f"{name} reads {', '.join(lbls)}" for name, lbls in missing.items())
        raise ValueError(f"signals that no block drives: {listed}")


def closed_loop(
    reference,
    plant,
    controller,
    end_effector,
    disturbance,
    current,
    observer=None,
    extra=(),
    name="closed_loop",
):
    """Wire the blocks of Fig. 2, and any others, into one system by their signal names.

    Parameters
    ----------
    reference, plant, controller, end_effector, disturbance, current : NonlinearIOSystem
        The blocks of `fismc.blocks`; their names must be the defaults
        (``"reference"``, ``"plant"``, ...), which the loop refers to.
    observer : NonlinearIOSystem, optional
        The disturbance observer; without it ``d_hat = 0`` (the paper's case 2).
    extra : sequence of control.InputOutputSystem
        Further blocks (any python-control system with names of its own),
        wired by signal name like the others; `rename` frees a name for them.
        Discrete blocks (a `fismc.blocks.sensor_block`, a digital controller) of
        one sample period make the loop a sampled-data one
        (`fismc.systems.interconnect`): their outputs are held between samples.
    name : str

    Returns
    -------
    control.InterconnectedSystem
        (a `fismc.systems.sampled.SampledDataSystem` with discrete blocks inside).
        No external inputs. Outputs: every output of every block, by its own
        name (``theta_d, ..., p``, the controller's ``s, w, integral``, the
        observer's ``z0, z2`` and the extra blocks' outputs).

    Raises
    ------
    ValueError
        If a block is misnamed, a signal is read that no block drives, or a
        signal is driven by two blocks; the message lists them.

    Examples
    --------
    An actuator saturation between the controller and the plant:

    >>> import numpy as np
    >>> import control as ct
    >>> from fismc import blocks
    >>> from fismc.manipulator import Manipulator, paper_arm
    >>> from fismc.blocks.signals import labels
    >>> arm = Manipulator(paper_arm())
    >>> limit = ct.nlsys(None, lambda t, x, u, p: np.clip(u, -2e4, 2e4), name="saturation",
    ...                  inputs=[f"tau_cmd[{i}]" for i in range(6)], outputs=labels("tau", 6))
    >>> loop = closed_loop(
    ...     reference=blocks.reference_block(arm, horizon=1.0),
    ...     plant=blocks.plant_block(arm),
    ...     controller=rename(blocks.fismc_block(arm), outputs={"tau": "tau_cmd"}),
    ...     end_effector=blocks.end_effector_block(arm),
    ...     disturbance=blocks.disturbance_block("A"),
    ...     current=blocks.current_block(),
    ...     observer=blocks.observer_block(6),
    ...     extra=[limit],
    ... )
    >>> "tau_cmd[0]" in loop.output_labels and "tau[0]" in loop.output_labels
    True
    """
    m = plant.nstates // 2
    if observer is None:
        observer = no_observer_block(m)
    # evaluation needs no particular order; this one reads like Fig. 2, left to right
    paper = [disturbance, current, reference, observer, controller, plant, end_effector]
    names = tuple(b.name for b in paper)
    if names != PAPER_BLOCKS:
        wrong = [f"{role} is named {got!r}" for role, got in zip(PAPER_BLOCKS, names, strict=True)
                 if role != got]  # fmt: skip
        raise ValueError(f"blocks must be named {list(PAPER_BLOCKS)}: {', '.join(wrong)}; "
                         "give the factory name=..., or rename(block, name=...)")  # fmt: skip
    blocks = paper + list(extra)
    clash = sorted({b.name for b in blocks if [c.name for c in blocks].count(b.name) > 1})
    if clash:
        raise ValueError(f"every block needs a name of its own; repeated: {clash}")
    _check_wiring(blocks)
    outlist = [f"{blk.name}.{lbl}" for blk in blocks for lbl in blk.output_labels]
    outputs = [lbl for blk in blocks for lbl in blk.output_labels]
    # a discrete block among them (a sensor, a digital controller) makes a sampled-data loop
    return interconnect(blocks, outlist=outlist, outputs=outputs, inputs=0, name=name)

"""The blocks and cases that can leave as FMUs, by name, with the arguments they take.

`fismc.fmu.export` builds the block with its factory and compiles the same
CasADi expressions the block runs into the FMU.
"""

import inspect
from pathlib import Path

import numpy as np

from .. import blocks
from ..manipulator import Manipulator, paper_arm
from ..systems import arm_case

__all__ = ["EXPORTABLE", "build_block"]


_PAPER_ARM = " (paper's arm, conventions §3)"


def _plant(arm, **kw):
    return blocks.plant_block(arm, **kw), np.r_[arm.params.q_start, np.zeros(arm.m)]


def _observer(arm, **kw):
    obs = blocks.observer_block(arm.m, **kw)
    return obs, blocks.observer_initial_state(obs)


def _controller(factory):
    def build(arm, **kw):
        ctrl = factory(arm, **kw)
        return ctrl, np.zeros(ctrl.nstates)

    return build


def _case(number):
    def build(arm):
        c = arm_case(number, arm)
        return c.system, c.x0

    return build


def _arguments(factory):
    """The keyword arguments of a block factory that an export may set."""
    names = inspect.signature(factory).parameters
    return tuple(p for p in names if p not in ("arm", "m", "name"))


#: name -> (factory returning (block, x0), description, the arguments it takes)
EXPORTABLE = {
    "plant": (
        _plant,
        "underwater manipulator plant of eq. (2)" + _PAPER_ARM,
        _arguments(blocks.plant_block),
    ),
    "observer": (
        _observer,
        "finite-time disturbance observer of eq. (8)",
        _arguments(blocks.observer_block),
    ),
    **{
        name: (_controller(factory), description, _arguments(factory))
        for name, factory, description in (
            ("fismc", blocks.fismc_block, "FISMC of eqs. (4), (10), (15)"),
            ("pd", blocks.pd_block, "DO-PD controller of eq. (16)"),
            ("pid_smc", blocks.pid_smc_block, "DO-PID-SMC controller of eqs. (17)-(18)"),
        )
    },
    **{f"case{n}": (_case(n), f"closed loop of the paper's case {n}", ()) for n in range(1, 6)},
}


def build_block(name, kwargs=None, arm=None):
    """``(block, x0, description)`` of an exportable block.

    Parameters
    ----------
    name : str
        One of `EXPORTABLE`.
    kwargs : dict, optional
        Arguments of the block's factory.
    arm : Manipulator, optional
        The paper's arm by default (a case on another arm: `fismc.systems.arm_case`).

    Returns
    -------
    tuple
        The python-control block, its initial state and a description.

    Raises
    ------
    ValueError
        For an unknown block, or an argument the block does not take (the
        message lists the ones it does).

    Examples
    --------
    >>> block, x0, description = build_block('plant', {'delta': 0.1})
    >>> block.params['delta'], x0.shape, description[:30]
    (0.1, (12,), 'underwater manipulator plant o')
    """
    if name not in EXPORTABLE:
        raise ValueError(f"block must be one of {sorted(EXPORTABLE)}, got {name!r}")
    factory, description, accepted = EXPORTABLE[name]
    kwargs = dict(kwargs or {})
    unknown = sorted(set(kwargs) - set(accepted))
    if unknown:
        takes = ", ".join(accepted) if accepted else "none (set its parameters instead)"
        raise ValueError(f"{name} has no argument {unknown[0]!r}; it takes {takes}")
    arm = Manipulator(paper_arm()) if arm is None else arm
    block, x0 = factory(arm, **kwargs)
    source = getattr(arm.params, "source", "")  # a URDF's
    if source:
        description = description.replace(_PAPER_ARM, f" (the arm of {Path(source).name})")
    return block, np.asarray(x0, dtype=float), description

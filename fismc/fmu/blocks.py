"""The blocks that can leave as FMUs, built from a small JSON-able spec.

An exported FMU carries ``{"block": name, "kwargs": {...}, "step": dt}``;
inside the FMU the same factory rebuilds the block, so the FMU runs exactly
the code of the python-control block.
"""

import numpy as np

from .. import blocks
from ..manipulator import THETA0_PAPER, Manipulator, paper_arm
from ..systems import case

__all__ = ["EXPORTABLE", "build_block"]


def _arm():
    return Manipulator(paper_arm())


def _plant(**kw):
    return blocks.plant_block(_arm(), **kw), np.r_[THETA0_PAPER, np.zeros(6)]


def _observer(**kw):
    obs = blocks.observer_block(6, **kw)
    return obs, blocks.observer_initial_state(obs)


def _controller(factory):
    def build(**kw):
        ctrl = factory(_arm(), **kw)
        return ctrl, np.zeros(ctrl.nstates)

    return build


def _case(number):
    def build(**kw):
        if kw:
            raise ValueError(f"case{number} takes no block arguments; use its parameters")
        c = case(number)
        return c.system, c.x0

    return build


#: name -> (factory returning (block, x0), description)
EXPORTABLE = {
    "plant": (_plant, "underwater manipulator plant of eq. (2) (paper's arm, SPEC §3)"),
    "observer": (_observer, "finite-time disturbance observer of eq. (8)"),
    "fismc": (_controller(blocks.fismc_block), "FISMC of eqs. (4), (10), (15)"),
    "pd": (_controller(blocks.pd_block), "DO-PD controller of eq. (16)"),
    "pid_smc": (_controller(blocks.pid_smc_block), "DO-PID-SMC controller of eqs. (17)-(18)"),
    **{f"case{n}": (_case(n), f"closed loop of the paper's case {n}") for n in range(1, 6)},
}


def build_block(name, kwargs=None):
    """``(block, x0, description)`` of an exportable block."""
    if name not in EXPORTABLE:
        raise ValueError(f"block must be one of {sorted(EXPORTABLE)}, got {name!r}")
    factory, description = EXPORTABLE[name]
    block, x0 = factory(**(kwargs or {}))
    return block, np.asarray(x0, dtype=float), description

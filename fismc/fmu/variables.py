"""The FMU interface of a block, generated from its python-control signals and params.

Inputs, outputs and tunable parameters keep the block's names in FMI structured
naming (``tau[0]``, ``Kp[3]``); units and descriptions come from
`fismc.blocks.signals.SIGNALS` and `fismc.blocks.parameters.DESCRIPTIONS`, so
the FMU and the block cannot drift apart. Initial states are parameters
``start.<state>``, and the internal integration step is the parameter ``step``.
The order is data-driven (inputs, outputs, parameters, starts, step), so the
value references of an FMU change only when the block's signals do.
"""

from dataclasses import dataclass

import numpy as np

from ..blocks.parameters import DESCRIPTIONS
from ..blocks.signals import SIGNALS

__all__ = ["FmuVariable", "block_variables"]


@dataclass(frozen=True)
class FmuVariable:
    """One FMI scalar variable and where its value lives in the block.

    ``role`` is ``"input"``, ``"output"``, ``"param"``, ``"start"`` or
    ``"step"``; ``key`` and ``index`` locate it (signal index, parameter name
    and entry, or state index).
    """

    name: str
    role: str
    unit: str
    description: str
    key: str
    index: int
    start: float | None = None

    @property
    def causality(self):
        return {"input": "input", "output": "output"}.get(self.role, "parameter")


def _signal_info(label):
    base = label.partition("[")[0]
    sig = SIGNALS.get(base)
    return (sig.unit, sig.description) if sig else ("1", label)


def block_variables(block, x0, step):
    """The FMU variables of a python-control block.

    Parameters
    ----------
    block : control.NonlinearIOSystem or InterconnectedSystem
    x0 : array_like
        Initial state, the start values of ``start.<state>``.
    step : float
        Default internal integration step, s.

    Returns
    -------
    list of FmuVariable
    """
    out = []
    for i, label in enumerate(block.input_labels):
        unit, desc = _signal_info(label)
        out.append(FmuVariable(label, "input", unit, desc, label, i, 0.0))
    for i, label in enumerate(block.output_labels):
        unit, desc = _signal_info(label)
        out.append(FmuVariable(label, "output", unit, desc, label, i))
    for name, value in block.params.items():
        if isinstance(value, bool | np.bool_):
            continue
        arr = np.atleast_1d(np.asarray(value, dtype=float))
        unit, desc = DESCRIPTIONS.get(name, ("1", name))
        scalar = np.ndim(value) == 0
        for j, v in enumerate(arr):
            out.append(
                FmuVariable(
                    name if scalar else f"{name}[{j}]",
                    "param",
                    unit,
                    desc,
                    name,
                    -1 if scalar else j,
                    float(v),
                )
            )
    for i, label in enumerate(block.state_labels):
        unit, desc = _signal_info(label)
        out.append(
            FmuVariable(
                f"start.{label}", "start", unit, f"initial value of {desc}", label, i, float(x0[i])
            )
        )
    out.append(
        FmuVariable(
            "step", "step", "s", "internal fixed integration step (RK4)", "step", 0, float(step)
        )
    )
    return out

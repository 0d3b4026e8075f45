"""A python-control block that calls the compiled functions of its `BlockModel`."""

import control as ct
import numpy as np

from ..native._binding import block_functions
from .declaration import declare_model, own
from .parameters import check_params

__all__ = ["compiled_system"]


def compiled_system(model, name, params, states, inputs, outputs, depends):
    """``ct.nlsys`` whose ``updfcn`` and ``outfcn`` run ``model``'s compiled functions.

    Parameters
    ----------
    model : fismc.model.block.BlockModel
    name : str
    params : dict
        The block's params (every name of ``model.params``).
    states, inputs, outputs : list of str or None
        Labels; ``outputs=None`` makes the outputs the states.
    depends
        The direct feedthrough, as `fismc.blocks.declaration.declare_feedthrough` takes it.

    ``p`` is packed from the params python-control passes, again whenever their
    values differ from the last packed ones (a dict changed in place included).

    Raises
    ------
    ValueError
        For a param outside the range ``model``'s law declares (``model.bounds``).
    """
    check_params(params, model.bounds)
    rhs, out = block_functions(model)
    memo = [None, None]

    def packed(values):
        key = _key(values)
        if memo[0] is None or memo[0] != key:
            memo[0], memo[1] = key, model.pack(values)
        return memo[1]

    def dynamics(t, x, u, values):
        return rhs.vector(t, x, u, packed(values))

    def output(t, x, u, values):
        return out.vector(t, x, u, packed(values))

    system = ct.nlsys(
        dynamics if rhs is not None else None,
        output if outputs is not None else None,
        name=name,
        params=params,
        states=states,
        inputs=inputs if inputs else 0,
        outputs=outputs if outputs is not None else states,
    )
    return own(declare_model(system, model), depends)


def _key(values):
    """What the packed ``p`` depends on: every value, an array by its bytes (a few
    microseconds, where comparing arrays one by one took 40)."""
    return [(k, v.tobytes() if isinstance(v, np.ndarray) else v) for k, v in values.items()]

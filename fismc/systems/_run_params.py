"""Parameter values passed at run time, checked against the blocks that declare them.

python-control merges every block's ``params`` into one dict and passes the
values a caller gives at run time to every block. fismc's own blocks
(`fismc.blocks.declaration.owned`) know their parameters, so a value for one
of them must be finite, have the shape of the block's own value and lie in the
range the block's law declares (`fismc.blocks.declaration.bounds_of`: the
paper's for fismc's laws, a user's law's own or none); a name that no block of
an all-fismc system declares is a typo and refused. Other systems' values go
through as python-control passes them, unchecked.
"""

import control as ct
import numpy as np

from ..blocks.declaration import bounds_of, owned, subsystems
from ..blocks.parameters import as_numbers, check_params

__all__ = ["check_run_params"]


def check_run_params(sys, params):
    """Raise a `ValueError` naming any bad run-time parameter of ``sys``.

    Parameters
    ----------
    sys : control.InputOutputSystem
    params : dict or None

    Raises
    ------
    ValueError
        For a name that no block declares when every block is fismc's, or a
        value of a fismc block's parameter outside its range, not finite or of
        the wrong shape.

    Examples
    --------
    >>> from fismc.systems import case
    >>> check_run_params(case(5).system, {"kp": 100})
    Traceback (most recent call last):
    ...
    ValueError: case5 has no parameter 'kp'; its parameters are C1, C2, Kp, Kw, L, alpha2, \
amplitude, continuous_sat, current_acceleration, current_velocity, delta, eps, lambda0, lambda1, \
lambda2, varpi2, z_init
    """
    if not params:
        return
    if not isinstance(params, dict):
        raise TypeError(f"params must be a dict, got {type(params).__name__}")
    blocks = [s for s in subsystems(sys) if not isinstance(s, ct.InterconnectedSystem)]
    declared = {}
    for block in blocks:
        for name in block.params:
            declared.setdefault(name, []).append(block)
    everything_ours = all(owned(b) for b in blocks)
    for name, value in params.items():
        owners = declared.get(name)
        if owners is None:
            if everything_ours:
                raise ValueError(
                    f"{sys.name} has no parameter {name!r}; its parameters are "
                    + ", ".join(sorted(declared))
                )
            continue  # a foreign block may read it, as python-control passes it
        for block in owners:
            if owned(block):
                _check_value(name, value, block.params[name], bounds_of(block))


def _check_value(name, value, like, bounds):
    arr = as_numbers(name, value)
    shape = np.shape(like)
    if arr.shape not in ((), shape):
        raise ValueError(f"{name} must be a scalar or have shape {shape}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {value!r}")
    check_params({name: arr}, bounds)

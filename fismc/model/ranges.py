"""The allowed ranges of the paper's parameters, as the laws that read them declare them.

A law (`fismc.model.block.BlockModel`) carries the ranges of its own parameters
(``BlockModel.bounds``): fismc's laws take theirs from `BOUNDS` by name with
`paper_bounds`; a law of your own declares its own ranges, or none. A range is
``(low, high, low excluded, high excluded)``.
"""

import numpy as np

__all__ = ["BOUNDS", "SHAPES", "paper_bounds"]

#: name -> (low, high, low excluded, high excluded): the allowed range of every entry of
#: the paper's parameters (eqs. 4, 8, 10, 15-18; the plant's delta; the disturbances').
BOUNDS = {
    **{name: (0.0, np.inf, True, True)
       for name in ("C1", "C2", "Kp", "Kw", "eps", "sigma", "lambda0", "lambda1", "lambda2", "L")},
    "alpha2": (0.0, 1.0, True, True),
    "varpi2": (1.0, 2.0, True, True),
    "delta": (-1.0, np.inf, True, True),
    "amplitude": (0.0, np.inf, False, True),
    "sigma_theta": (0.0, np.inf, False, True),
    "sigma_dtheta": (0.0, np.inf, False, True),
    "current_velocity": (-np.inf, np.inf, True, True),
    "current_acceleration": (-np.inf, np.inf, True, True),
    "effort": (0.0, np.inf, True, True),
}  # fmt: skip

#: The entries a parameter must have, where it is not one per joint.
SHAPES = {"current_velocity": (3,), "current_acceleration": (3,)}


def paper_bounds(names):
    """The ranges of `BOUNDS` for the parameters ``names`` that have one (a name without
    a range, such as ``z_init``, is left out)."""
    return {name: BOUNDS[name] for name in names if name in BOUNDS}

"""Rules for the block parameters: each law's ranges, checked by its blocks.

The ranges belong to the law that reads the parameter (``BlockModel.bounds``;
fismc's laws declare the paper's, `fismc.model.ranges.BOUNDS`): a block of
your own with a ``Kp`` of its own is ruled by its own law, not by the paper's.
Blocks keep their tunable values in python-control ``params`` (merged into one
dict by ``ct.interconnect``), so every name is unique across the blocks of a
loop. `check_params` raises a `ValueError` that names the parameter and its
allowed range; the factories call it, and so does `fismc.systems.simulate`
for the values a user passes at run time.
"""

import numpy as np

from ..model.ranges import BOUNDS, SHAPES

__all__ = ["BOUNDS", "RULES", "rule", "range_text", "DESCRIPTIONS", "check_params",
           "joint_vector", "as_numbers"]  # fmt: skip


def range_text(low, high, low_open, high_open):
    """A range as the rules' messages say it: ``"> 0"``, ``"in (0, 1)"``, ``"finite"``."""
    if np.isinf(low) and np.isinf(high):
        return "finite"
    if np.isinf(high):
        return f"{'>' if low_open else '>='} {low:g}"
    return f"in {'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"


def rule(bound, shape=None):
    """``(test on the array value, allowed range as text)`` of the range ``bound``
    (``(low, high, low excluded, high excluded)``, `fismc.model.ranges`), for a value
    of ``shape`` if given."""
    low, high, low_open, high_open = bound

    def test(v):
        if shape is not None and v.shape != shape:
            return False
        above = v > low if low_open else v >= low
        below = v < high if high_open else v <= high
        return bool(np.all(above & below))

    text = range_text(*bound)
    return test, text if shape is None else f"a {text} {shape[0]}-vector"


#: name -> (test on the array value, allowed range as text)
RULES = {name: rule(bound, SHAPES.get(name)) for name, bound in BOUNDS.items()}

#: name -> (SI unit, description), for reports and FMU variables.
DESCRIPTIONS = {
    "C1": ("1/s2", "gain on the theta_e terms (eqs. 4, 10, 16-18)"),
    "C2": ("1/s", "gain on the omega_e terms (eqs. 4, 10, 16-18)"),
    "Kp": ("rad^(1/3)/s^(4/3)", "gain on [s^(2/3)] of eq. (10) (U in rad/s2, s in rad/s)"),
    "Kw": ("rad^(2/3)/s^(8/3)", "gain on [s^(1/3)] of eq. (10) (dw/dt in rad/s3)"),
    "eps": ("rad/s", "boundary layer of sat, eq. (15)"),
    "sigma": ("rad/s2", "switching gain of eq. (17)"),
    "alpha2": ("1", "exponent alpha2 of eq. (4), in (0, 1)"),
    "varpi2": ("1", "exponent varpi2 of eq. (4), in (1, 2)"),
    "lambda0": ("1", "observer coefficient lambda0 of eq. (8)"),
    "lambda1": ("1", "observer coefficient lambda1 of eq. (8)"),
    "lambda2": ("1", "observer coefficient lambda2 of eq. (8)"),
    "L": ("rad/s4", "bound on the second derivative of the disturbance, eq. (8)"),
    "delta": ("1", "relative model uncertainty of the plant (cases 3-5: 0.1)"),
    "z_init": ("1", "initial observer state z(0) = (z0, z1, z2)"),
    "amplitude": ("1", "scale of the paper's disturbance set (1 as printed)"),
    "sigma_theta": ("rad", "standard deviation of the sensor's noise on theta"),
    "sigma_dtheta": ("rad/s", "standard deviation of the sensor's noise on dtheta"),
    "current_velocity": ("m/s", "current velocity u_f in the base frame"),
    "current_acceleration": ("m/s2", "current acceleration a_f in the base frame"),
    "effort": ("N.m", "torque limit of each joint (a URDF's <limit effort>)"),
}


def check_params(params, bounds=None):
    """Raise `ValueError` for any parameter outside its range (or NaN).

    Parameters
    ----------
    params : dict
        Name -> value; names without a range are not checked.
    bounds : dict, optional
        Name -> ``(low, high, low excluded, high excluded)``: the ranges that the law
        reading ``params`` declares (``BlockModel.bounds``). Default: the paper's
        (`BOUNDS`), for fismc's own laws.

    Examples
    --------
    >>> check_params({"alpha2": 1.2})
    Traceback (most recent call last):
    ...
    ValueError: alpha2 must be in (0, 1), got [1.2]
    """
    rules = RULES if bounds is None else {n: rule(b) for n, b in bounds.items()}
    for name, value in params.items():
        if name not in rules:
            continue
        arr = np.atleast_1d(as_numbers(name, value))
        test, allowed = rules[name]
        if not np.all(np.isfinite(arr)) or not test(arr):
            raise ValueError(f"{name} must be {allowed}, got {arr}")


def as_numbers(name, value):
    """``value`` as a float array, or a `ValueError` that names it."""
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number or an array of numbers, got {value!r}") from None


def joint_vector(name, value, m):
    """Broadcast a scalar or length-m gain to a float vector of length m."""
    arr = as_numbers(name, value)
    if arr.ndim == 2 and arr.shape == (m, m):  # a diagonal gain matrix
        if np.any(arr != np.diag(np.diag(arr))):
            raise ValueError(f"{name} must be diagonal (paper: diag[...]), got {arr}")
        arr = np.diag(arr)
    arr = np.broadcast_to(arr, (m,)) if arr.ndim == 0 else arr.reshape(-1)
    if arr.shape != (m,):
        raise ValueError(f"{name} must be a scalar or have {m} entries, got shape {arr.shape}")
    return np.array(arr, dtype=float)

"""Power and switching functions of the control laws (conventions §1, eq. 15), in numpy.

The blocks run the CasADi forms of `fismc.model.switching`; these are for a
controller written in Python, plots and checks.
"""

import numpy as np

__all__ = ["sig", "sat", "sat_power"]


def sig(x, p):
    """``[x^p] = sign(x) |x|^p``, element-wise (the paper's bracket notation).

    Parameters
    ----------
    x : array_like
    p : float
        The power.

    Returns
    -------
    ndarray

    Examples
    --------
    >>> sig(np.array([-8.0, 0.0, 8.0]), 1 / 3).round(6)
    array([-2.,  0.,  2.])
    """
    return np.sign(x) * np.abs(x) ** p


def sat(s, eps, continuous=False):
    """Saturation of eq. (15): ``tanh(s)`` where ``|s| < eps``, ``sign(s)`` elsewhere.

    Parameters
    ----------
    s, eps : array_like
        Sliding variable and boundary-layer width (``eps > 0``), broadcast.
    continuous : bool
        Use ``tanh(s) / tanh(eps)`` inside the layer instead, which is
        continuous at ``|s| = eps``. The paper's discontinuous form is the
        default (conventions §1).

    Examples
    --------
    >>> sat([0.1, 0.3, -2.0], 0.3)
    array([ 0.09966799,  1.        , -1.        ])
    """
    s = np.asarray(s, dtype=float)
    inner = np.tanh(s)
    if continuous:
        inner = inner / np.tanh(eps)
    return np.where(np.abs(s) < eps, inner, np.sign(s))


def sat_power(s, p, eps, continuous=False):
    """``[s^p]`` with ``sign`` replaced by `sat`: ``|s|^p sat(s)`` (conventions §1).

    Parameters
    ----------
    s : array_like
        Sliding variable.
    p : float
        The power.
    eps, continuous
        As for `sat`.

    Returns
    -------
    ndarray

    Examples
    --------
    >>> sat_power(np.array([-1.0, 0.1, 2.0]), 0.5, 0.3).round(4)
    array([-1.    ,  0.0315,  1.4142])
    """
    return np.abs(s) ** p * sat(s, eps, continuous)

"""Power and switching functions of the control laws (SPEC §1, eq. 15)."""

import numpy as np

from ..compiled import jit

__all__ = ["sig", "sat", "sat_power", "sat_power_kernel", "surface_rate_kernel"]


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
        default (SPEC §1).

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
    """``[s^p]`` with ``sign`` replaced by `sat`: ``|s|^p sat(s)`` (SPEC §1).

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
    """
    return np.abs(s) ** p * sat(s, eps, continuous)


@jit
def sat_power_kernel(s, p, eps, continuous):
    """Compiled `sat_power` for the hot loop: ``|s|^p sat(s)`` per entry.

    ``eps`` is a 1-D array of one entry per joint, or of one entry for all.
    """
    out = np.empty_like(s)
    for i in range(s.size):
        e = eps[i % eps.size]
        if abs(s[i]) < e:
            inner = np.tanh(s[i]) / (np.tanh(e) if continuous else 1.0)
        else:
            inner = np.sign(s[i])
        out[i] = abs(s[i]) ** p * inner
    return out


@jit
def surface_rate_kernel(theta_e, omega_e, C1, C2, alpha2, varpi2):
    """``C2([w^a2] + [w^v2]) + C1([th^a1] + [th^v1])``, the rate of eq. (4)'s integral,
    with ``a1 = a2 / (2 - a2)``, ``v1 = v2 / (2 - v2)`` (SPEC §2).

    The gains are 1-D arrays of one entry per joint, or of one entry for all.
    """
    out = np.empty_like(theta_e)
    for i in range(theta_e.size):
        a2, v2 = alpha2[i % alpha2.size], varpi2[i % varpi2.size]
        a1, v1 = a2 / (2.0 - a2), v2 / (2.0 - v2)
        w, th = omega_e[i], theta_e[i]
        out[i] = C2[i % C2.size] * np.sign(w) * (abs(w) ** a2 + abs(w) ** v2) + C1[
            i % C1.size
        ] * np.sign(th) * (abs(th) ** a1 + abs(th) ** v1)
    return out

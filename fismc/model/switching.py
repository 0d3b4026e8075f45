"""Power and switching functions of the control laws as CasADi expressions (eq. 15)."""

import casadi as cs

__all__ = ["sig", "sat", "sat_power"]


def sig(x, p):
    """``[x^p] = sign(x) |x|^p`` (the paper's bracket notation)."""
    return cs.sign(x) * cs.fabs(x) ** p


def sat(s, eps, continuous):
    """Saturation of eq. (15): ``tanh(s)`` where ``|s| < eps``, ``sign(s)`` elsewhere.

    With ``continuous`` (> 0.5) ``tanh(s) / tanh(eps)`` inside the layer instead,
    which is continuous at ``|s| = eps`` (conventions §1).
    """
    inner = cs.tanh(s) / cs.if_else(continuous > 0.5, cs.tanh(eps), 1.0)
    return cs.if_else(cs.fabs(s) < eps, inner, cs.sign(s))


def sat_power(s, p, eps, continuous):
    """``[s^p]`` with ``sign`` replaced by `sat`: ``|s|^p sat(s)`` (conventions §1)."""
    return cs.fabs(s) ** p * sat(s, eps, continuous)

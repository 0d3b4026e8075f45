"""Exact solutions and a priori error bounds, from which the tests take their tolerances.

A tolerance in this suite is never a multiple of a difference once measured: it is the
bound below (or an analytic error term written beside the test), and the reference it is
applied to is exact to round-off.

**Exact solutions of linear systems.** Between two time points, python-control and
SciPy's ``lsim`` interpolate an input array linearly. On such a piece, with the input's
slope ``g``, the state and input together obey the autonomous linear system

    z = (x, u, g),   z' = F z,   F = [[A, B, 0], [0, 0, I], [0, 0, 0]],

so ``z(t + h) = expm(h F) z(t)``: `exact_lti` is exact up to round-off.

**Runge-Kutta on the same system.** An explicit Runge-Kutta method of order p with p
stages (Euler: p = 1, the classical RK4: p = 4) applied to ``z' = F z`` gives
``z_(n+1) = P_p(h F) z_n``, with ``P_p`` the Taylor polynomial of the exponential to degree
p, provided its stages see the input as the line through the piece (the step divides the
pieces). Its local error at step n is therefore ``d_n = [(expm(hF) - P_p(hF)) z(t_n)]_x``,
computed here from the exact solution, and the errors add up through the method's own
propagator ``P_p(hA)`` on the state:

    |x_N - x(t_N)| <= kappa * sum_n (|d_n| + r_n),   kappa = max_j |P_p(hA)^j|,

every norm the spectral norm, kappa from the matrix powers, and ``r_n = 4 (n + m) eps
|z(t_n)|`` the round-off of a step (~4 (n + m) flops per entry). `linear_rk_bound`
returns that bound on the outputs (times ``|C|``; feedthrough adds no error).
"""

import math

import numpy as np
from scipy.linalg import expm

EPS = np.finfo(float).eps


def _augmented(A, B):
    n, m = B.shape
    F = np.zeros((n + 2 * m, n + 2 * m))
    F[:n, :n], F[:n, n : n + m], F[n : n + m, n + m :] = A, B, np.eye(m)
    return F


def _pieces(t, U, m):
    """The input as values ``u_k`` at the time points and slopes ``g_k`` on each piece."""
    U = np.broadcast_to(np.asarray(U, float).reshape(m, -1), (m, len(t)))
    return U, np.diff(U, axis=1) / np.diff(t)


def exact_lti(A, B, t, U, x0):
    """States of ``x' = A x + B u`` at the time points ``t``, ``u`` linear in between.

    ``U`` has one row per input (or is a scalar for one constant input); exact up to
    round-off (one ``expm`` per piece).
    """
    A, B = np.atleast_2d(A).astype(float), np.atleast_2d(B).astype(float)
    n, m = B.shape
    F = _augmented(A, B)
    U, G = _pieces(t, U, m)
    x = np.empty((n, len(t)))
    x[:, 0] = x0
    for k, h in enumerate(np.diff(t)):
        z = np.concatenate([x[:, k], U[:, k], G[:, k]])
        x[:, k + 1] = (expm(h * F) @ z)[:n]
    return x


def taylor(M, p):
    """``sum_(k <= p) M^k / k!``: the propagator of an order-p, p-stage Runge-Kutta method."""
    out, term = np.eye(len(M)), np.eye(len(M))
    for k in range(1, p + 1):
        term = term @ M / k
        out = out + term
    return out


def linear_rk_bound(A, B, C, t, U, x, h, order):
    """Bound on ``max |y_method - y_exact|`` for the fixed-step method of this order.

    Parameters
    ----------
    A, B, C : array_like
        The system's matrices (feedthrough adds no error).
    t : array_like
        Time points of the input pieces; ``h`` must divide each piece.
    U : array_like
        Input values at ``t``, one row per input.
    x : ndarray
        The exact states at ``t`` (`exact_lti`).
    h : float
        The method's step.
    order : {1, 4}
        Euler or the classical RK4.
    """
    A, B = np.atleast_2d(A).astype(float), np.atleast_2d(B).astype(float)
    n, m = B.shape
    F = _augmented(A, B)
    U, G = _pieces(t, U, m)
    step = expm(h * F)
    defect = step - taylor(h * F, order)
    total = 0.0
    for k in range(len(t) - 1):
        z = np.concatenate([x[:, k], U[:, k], G[:, k]])  # the exact solution at t_k
        for _ in range(int(round((t[k + 1] - t[k]) / h))):
            total += np.linalg.norm((defect @ z)[:n]) + 4 * (n + m) * EPS * np.linalg.norm(z)
            z = step @ z
    R, power, kappa = taylor(h * A, order), np.eye(n), 1.0
    for _ in range(int(round((t[-1] - t[0]) / h))):
        power = R @ power
        kappa = max(kappa, np.linalg.norm(power, 2))
    return np.linalg.norm(np.atleast_2d(C), 2) * kappa * total


def ivp_tolerance(y, T, max_step, rtol=1e-6, atol=1e-9):
    """The accuracy ``method="ivp"`` asks of ``solve_ivp``, summed over its steps.

    solve_ivp keeps each step's error estimate below ``atol + rtol |y|`` and takes steps
    of at most ``max_step``; summed without credit for the decay of the systems tested
    here, that is ``(rtol max|y| + atol) T / max_step``. It is the solver's contract, not a
    proof: the estimate itself is a heuristic where a step crosses a kink of the input.
    """
    return (rtol * np.max(np.abs(y)) + atol) * math.ceil(T / max_step - 1e-9)

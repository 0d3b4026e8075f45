"""Lyapunov-function traces of the stability proofs (eq. 11 and eq. A2).

FISMC (Theorem 1): eq. (13) differentiates ``sum ½ w_i²``, so the trace is
(conventions §2)

``V_1 = Σ_i ½ w_i² + Σ_i ¾ k_wi |s_i|^(4/3)``

DO-PID-SMC (appendix): ``V_2 = ½ s^T s``. Their time derivatives are taken
numerically on the sample grid. Once the observer has converged (``e_1 = 0``
after ``T_1``) eq. (13) gives ``dV1/dt = -sum k_wi k_pi |s_i| <= 0`` -- but only
where ``|s_i| >= eps``: inside the boundary layer ``sat(s) = tanh(s)`` replaces
``sign(s)``, the cancellation of eq. (13) is no longer exact and ``dV1/dt`` may
be positive for a while. `lyapunov_summary` reports what does hold: the share
of time with ``dV/dt <= 0``, the peak of V after ``T_1`` and its decay.
"""

from dataclasses import dataclass

import numpy as np

from .metrics import signal

__all__ = [
    "v1_fismc",
    "v2_pid_smc",
    "LyapunovTrace",
    "lyapunov_trace",
    "lyapunov_summary",
    "observer_convergence_time",
]


def v1_fismc(s, w, Kw):
    """``V1 = sum ½ w² + sum ¾ k_w |s|^{4/3}`` (eq. 11, conventions §2) per sample.

    Parameters
    ----------
    s, w : array_like, shape (m, N) or (m,)
    Kw : array_like, shape (m,)

    Examples
    --------
    ½·2² + ¾·0.1·1 + ¾·0.3·8^(4/3) = 2 + 0.075 + 3.6:

    >>> round(float(v1_fismc([1.0, -8.0], [2.0, 0.0], [0.1, 0.3])), 12)
    5.675
    """
    s, w = np.asarray(s, dtype=float), np.asarray(w, dtype=float)
    Kw = np.asarray(Kw, dtype=float).reshape((-1,) + (1,) * (s.ndim - 1))
    return np.sum(0.5 * w**2 + 0.75 * Kw * np.abs(s) ** (4 / 3), axis=0)


def v2_pid_smc(s):
    """``V2 = ½ s^T s`` (eq. A2) per sample."""
    s = np.asarray(s, dtype=float)
    return 0.5 * np.sum(s**2, axis=0)


@dataclass(frozen=True)
class LyapunovTrace:
    """A Lyapunov function along a run.

    Attributes
    ----------
    time, V, dV : ndarray
        Samples, the function and its numerical time derivative.
    estimation_error : ndarray
        ``||d_hat - d||`` (rad/s²) at the same samples.
    name : str
        ``"V1"`` (FISMC) or ``"V2"`` (PID-SMC).
    """

    time: np.ndarray
    V: np.ndarray
    dV: np.ndarray
    estimation_error: np.ndarray
    name: str


def lyapunov_trace(response, controller="fismc", Kw=None):
    """V1 (FISMC, needs ``Kw``) or V2 (PID-SMC) of a closed-loop response.

    Parameters
    ----------
    response : control.TimeResponseData
        With outputs ``s``, ``d_hat``, ``d`` (and ``w`` for FISMC).
    controller : {"fismc", "pid_smc"}
    Kw : array_like, optional
        The FISMC gain ``K_w`` of eq. (10).
    """
    s = signal(response, "s")
    if controller == "fismc":
        if Kw is None:
            raise ValueError("Kw is needed for V1 of the FISMC")
        V, name = v1_fismc(s, signal(response, "w"), Kw), "V1"
    elif controller == "pid_smc":
        V, name = v2_pid_smc(s), "V2"
    else:
        raise ValueError(f"controller must be 'fismc' or 'pid_smc', got {controller!r}")
    t = response.time
    err = np.linalg.norm(signal(response, "d_hat") - signal(response, "d"), axis=0)
    return LyapunovTrace(t, V, np.gradient(V, t), err, name)


def observer_convergence_time(trace, threshold=1e-3):
    """``T_1``: the first time after which ``||d_hat - d||`` stays below ``threshold``.

    Returns NaN if the estimate is above the threshold at the end.
    """
    above = np.flatnonzero(trace.estimation_error >= threshold)
    if above.size == 0:
        return float(trace.time[0])
    if above[-1] == trace.time.size - 1:
        return float("nan")
    return float(trace.time[above[-1] + 1])


@dataclass(frozen=True)
class LyapunovSummary:
    """What holds of a Lyapunov trace after the observer has converged."""

    name: str
    threshold: float
    T1: float
    V_T1: float
    V_peak_after_T1: float
    V_end: float
    decay: float
    share_nonincreasing: float


def lyapunov_summary(trace, threshold=1e-3, tol=0.0):
    """``T_1``, ``V(T_1)``, the peak of V after it, the decay ``V(T_1)/V(end)`` and the
    share of samples after ``T_1`` with ``dV/dt <= tol``.

    All are NaN where the observer never converges below ``threshold``.
    """
    T1 = observer_convergence_time(trace, threshold)
    if np.isnan(T1):
        nan = float("nan")
        return LyapunovSummary(trace.name, threshold, nan, nan, nan, nan, nan, nan)
    after = trace.time >= T1
    V = trace.V[after]
    return LyapunovSummary(
        name=trace.name,
        threshold=threshold,
        T1=T1,
        V_T1=float(V[0]),
        V_peak_after_T1=float(V.max()),
        V_end=float(V[-1]),
        decay=float(V[0] / V[-1]) if V[-1] > 0 else float("inf"),
        share_nonincreasing=float(np.mean(trace.dV[after] <= tol)),
    )

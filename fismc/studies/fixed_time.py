"""The fixed-time bound of Lemma 1 and Theorem 1, computed from the FISMC's gains.

Theorem 1 splits a FISMC run into three phases.

1. *The observer* (eq. 9) converges in a finite time ``T_1`` (Shtessel et al.
   2007). The paper gives no bound on ``T_1``, which depends on the initial
   estimation error; the bound below starts where ``e_1 = 0`` (the proof
   assumes it from ``T_1`` on).
2. *Reaching* (eq. 14): with ``e_1 = 0``, ``s' = -k_p [s^(2/3)] + w``,
   ``w' = -k_w [s^(1/3)]``. This field is homogeneous of degree -1 with
   weights (3, 2) for (s, w): ``(s, w, t) -> (l^3 s, l^2 w, l t)`` maps
   solutions to solutions. From ``w(0) = 0`` (eq. 10's ``w`` starts at 0) the
   time to ``s = w = 0`` is therefore exactly ``T_r(s_0) = tau_r |s_0|^(1/3)``,
   with ``tau_r`` the time from ``(1, 0)``. It grows without bound in ``s_0``:
   the reaching phase is finite-time, not fixed-time. Since eq. (4)'s integral
   starts at 0, ``s(0) = omega_e(0)`` whatever ``theta_e(0)``: an initial
   *position* error adds no reaching time.
3. *Sliding* (eq. 5): ``theta_e'' = -c_2([w^a_2] + [w^v_2]) - c_1([th^a_1] +
   [th^v_1])`` with ``a_1 = a_2/(2 - a_2)``, ``v_1 = v_2/(2 - v_2)`` is Lemma 1
   with n = 2 (its Hurwitz conditions hold for ``c_1, c_2 > 0``). It is
   homogeneous of degree ``a_2 - 1 < 0`` near the origin (weights ``2 - a_2``,
   1 for ``theta_e``, ``omega_e``) and of degree ``v_2 - 1 > 0`` at infinity
   (weights ``2 - v_2``, 1): trajectories come from infinity in a finite time
   and reach the origin in a finite time, so the settling time is bounded over
   all initial states (fixed time). Lemma 1 states the bound exists but not
   its value; `sliding_bound` computes ``T_s = sup T(theta_e, omega_e)``
   from the gains, integrating eq. (5) from the sphere at infinity and from
   the unit spheres in the homogeneous polar coordinates of each limit.

So ``T_max = max_i [tau_r,i |s_0,i|^(1/3) + T_s,i]`` bounds the time ``theta_e``
takes to reach 0 once the observer has converged, with ``sign`` in eq. (10);
with ``sat`` (eq. 15) the reaching bound holds until ``|s| < eps``, inside
which ``s`` decays only asymptotically.
"""

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

__all__ = ["reaching_time", "sliding_bound", "settling_bound"]


_STOP = 200.0  # integrate to log(rho) = -200: what remains is below e^-25 of the time


def _polar(x, y, r1, r2):
    """``(log rho, phi)`` with ``x = rho^r1 cos phi``, ``y = rho^r2 sin phi``."""

    def h(log_rho):
        return (x * math.exp(-r1 * log_rho)) ** 2 + (y * math.exp(-r2 * log_rho)) ** 2 - 1.0

    lo, hi = -150.0, 150.0
    for _ in range(100):  # h decreases in l: bisection on the log of the radius
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if h(mid) > 0 else (lo, mid)
    rho = math.exp(lo)
    return lo, math.atan2(y / rho**r2, x / rho**r1)


def _time_in(field, start, r1, r2, degree, until):
    """Time along ``(x, y)' = field(x, y)`` from polar ``start`` until ``log rho = until``.

    The field is written in the homogeneous polar coordinates of weights
    ``(r1, r2)`` and run in the time ``ds = rho^degree dt``, in which a field
    homogeneous of ``degree`` moves at a rate independent of ``rho``: the
    integration stays well scaled from ``rho = e^200`` to ``e^-200``.
    """

    def rhs(_, z):
        log_rho, phi, _t = z
        rho, c, s = math.exp(log_rho), math.cos(phi), math.sin(phi)
        a, b = field(rho**r1 * c, rho**r2 * s)
        A, B = a / rho**r1, b / rho**r2
        det = r1 * c * c + r2 * s * s
        g = rho**-degree
        return [g * (A * c + B * s) / det, g * (r1 * c * B - r2 * s * A) / det, g]

    def reached(_, z):
        return z[0] - until

    reached.terminal = True
    sol = solve_ivp(rhs, (0.0, 1e6), [*start, 0.0], events=reached, rtol=1e-9, atol=1e-12,
                    method="LSODA")  # fmt: skip
    if sol.status != 1:
        raise RuntimeError(f"the settling-time integration did not converge: {sol.message}")
    log_rho, phi, t = sol.y[:, -1]
    rho = math.exp(log_rho)
    return float(t), (rho**r1 * math.cos(phi), rho**r2 * math.sin(phi))


def _sig(x, p):
    return math.copysign(abs(x) ** p, x)


@functools.lru_cache(maxsize=64)
def reaching_time(Kp, Kw, s0=1.0):
    """Time of eq. (14) from ``(s, w) = (s0, 0)`` to the origin, s.

    Exactly ``reaching_time(Kp, Kw) * |s0|^(1/3)`` by homogeneity (module docstring).

    Parameters
    ----------
    Kp, Kw : float
        One joint's gains of eq. (10), > 0.
    s0 : float

    Examples
    --------
    >>> t1, t8 = reaching_time(10.0, 0.05), reaching_time(10.0, 0.05, 8.0)
    >>> round(t8 / t1, 6)
    2.0
    """
    if not (Kp > 0 and Kw > 0):
        raise ValueError(f"Kp and Kw must be > 0, got Kp = {Kp!r}, Kw = {Kw!r}")
    if s0 == 0:
        return 0.0

    def field(s, w):
        return -Kp * _sig(s, 2 / 3) + w, -Kw * _sig(s, 1 / 3)

    return _time_in(field, _polar(s0, 0.0, 3.0, 2.0), 3.0, 2.0, -1.0, -_STOP)[0]


def _sliding_time(gains, theta, omega, at_infinity=False, phi=0.0):
    """Time of eq. (5) from ``(theta, omega)`` (or from the direction ``phi`` at infinity)."""
    C1, C2, a2, v2 = gains
    a1, v1 = a2 / (2 - a2), v2 / (2 - v2)

    def field(th, w):
        return w, -C2 * (_sig(w, a2) + _sig(w, v2)) - C1 * (_sig(th, a1) + _sig(th, v1))

    near, far = (2 - a2, 1.0, a2 - 1), (2 - v2, 1.0, v2 - 1)
    t = 0.0
    if at_infinity:
        t, (theta, omega) = _time_in(field, (_STOP, phi), *far, until=0.0)
    elif _polar(theta, omega, *far[:2])[0] > 0:
        t, (theta, omega) = _time_in(field, _polar(theta, omega, *far[:2]), *far, until=0.0)
    return t + _time_in(field, _polar(theta, omega, *near[:2]), *near, until=-_STOP)[0]


@functools.lru_cache(maxsize=64)
def sliding_bound(C1, C2, alpha2, varpi2, directions=8):
    """``T_s``: the supremum over all initial states of eq. (5)'s settling time, s.

    The settling time from a direction at infinity bounds the time from any
    state on that ray far enough out; the supremum is taken over ``directions``
    rays at infinity and as many states on the circles of radius 1 and 100. (For
    the Table 2 gains every ray from infinity takes the same time, to 1e-8 s: at
    infinity the flow collapses onto one trajectory.)

    Parameters
    ----------
    C1, C2 : float
        One joint's gains of eq. (4), > 0.
    alpha2, varpi2 : float
        Its exponents, ``0 < alpha2 < 1 < varpi2 < 2``.
    directions : int

    Returns
    -------
    float

    Examples
    --------
    As for ``theta'' + C2 theta' + C1 theta = 0``, doubling the roots' speed
    (C1 x 4, C2 x 2) settles sooner, while doubling both gains does not (a slow
    root); the bound holds from any state:

    >>> b = sliding_bound(4.0, 4.0, 7 / 8, 9 / 8)
    >>> bool(sliding_bound(16.0, 8.0, 7 / 8, 9 / 8) < b < sliding_bound(8.0, 8.0, 7 / 8, 9 / 8))
    True
    >>> bool(_sliding_time((4.0, 4.0, 7 / 8, 9 / 8), 1e3, -1e2) <= b)
    True
    """
    if not (C1 > 0 and C2 > 0):
        raise ValueError(f"C1 and C2 must be > 0, got C1 = {C1!r}, C2 = {C2!r}")
    if not (0 < alpha2 < 1 < varpi2 < 2):
        raise ValueError(f"need 0 < alpha2 < 1 < varpi2 < 2, got {alpha2!r}, {varpi2!r}")
    gains = (C1, C2, alpha2, varpi2)
    phis = np.linspace(0.0, np.pi, directions, endpoint=False)  # odd field: half the circle
    far = [_sliding_time(gains, 0, 0, True, p) for p in phis]
    finite = [_sliding_time(gains, r * np.cos(p), r * np.sin(p)) for r in (1.0, 100.0)
              for p in phis]  # fmt: skip
    return float(max(*far, *finite))


@dataclass(frozen=True)
class Bound:
    """``T_max`` of one start (module docstring): reaching, sliding and their sum, s."""

    reaching: float
    sliding: float
    total: float


def settling_bound(gains, s0):
    """``T_max = max_i [tau_r,i |s_0,i|^(1/3) + T_s,i]`` from a FISMC's gains (eqs. 4, 10).

    Parameters
    ----------
    gains : dict
        ``C1, C2, alpha2, varpi2, Kp, Kw``, scalars or one value per joint
        (``fismc_block`` params, Table 2).
    s0 : array_like
        ``s(0) = omega_e(0)``, one per joint.

    Returns
    -------
    Bound
        Of the joint with the largest sum.

    Examples
    --------
    >>> from fismc.blocks import TABLE2
    >>> b = settling_bound(TABLE2[5], [0.0, 0.01])
    >>> bool(b.total == b.reaching + b.sliding), bool(b.reaching > 0)
    (True, True)
    """
    s0 = np.atleast_1d(np.asarray(s0, float))
    names = ("C1", "C2", "alpha2", "varpi2", "Kp", "Kw")
    per_joint = {n: np.broadcast_to(np.asarray(gains[n], float), s0.shape) for n in names}
    best = None
    for i, s in enumerate(s0):
        g = {n: float(v[i]) for n, v in per_joint.items()}
        reach = reaching_time(g["Kp"], g["Kw"]) * float(abs(s)) ** (1 / 3)
        slide = sliding_bound(g["C1"], g["C2"], g["alpha2"], g["varpi2"])
        if best is None or reach + slide > best.total:
            best = Bound(reach, slide, reach + slide)
    return best

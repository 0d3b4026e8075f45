"""Disturbance and current blocks of Fig. 2: ``d_tau(t)`` and ``u_f(t), a_f(t)``.

The paper's external disturbances (Sec. 4, conventions §5) are sets A and B, each
switched on over a time window. Any function of time can stand in for them.
"""

import casadi as cs
import control as ct
import numpy as np

from ..manipulator import CURRENT_ACCELERATION, CURRENT_VELOCITY
from ..model.block import zero_model
from ..model.disturbances import SETS, WINDOWS, current_model, disturbance_model
from .compiled_system import compiled_system
from .declaration import declare_time_function, own
from .parameters import as_numbers, check_params
from .signals import labels

__all__ = [
    "set_a",
    "set_b",
    "windowed",
    "DISTURBANCES",
    "WINDOWS",
    "jump_times",
    "disturbance_block",
    "current_block",
]

_T = cs.SX.sym("t")
_SET_FUNCTIONS = {name: cs.Function(f"set_{name}", [_T], [fn(_T)]) for name, fn in SETS.items()}


def set_a(t):
    """Disturbance set A of cases 1-2 (rad/s²), without its window (conventions §5).

    Parameters
    ----------
    t : float
        Time, s.

    Returns
    -------
    ndarray, shape (6,)

    Examples
    --------
    >>> set_a(0.0).round(3)
    array([0.03, 0.1 , 0.01, 0.1 , 0.02, 0.1 ])
    """
    return np.array(_SET_FUNCTIONS["A"](t)).reshape(-1)


def set_b(t):
    """Disturbance set B of cases 3-5 (rad/s²), without its window (conventions §5).

    Parameters
    ----------
    t : float
        Time, s.

    Returns
    -------
    ndarray, shape (6,)

    Examples
    --------
    >>> set_b(0.0).round(3)
    array([0. , 0.1, 0. , 0.5, 0. , 1. ])
    """
    return np.array(_SET_FUNCTIONS["B"](t)).reshape(-1)


def windowed(fn, start, stop):
    """``fn(t)`` for ``start <= t <= stop``, zeros elsewhere.

    Parameters
    ----------
    fn : callable
        ``fn(t) -> array``.
    start, stop : float
        The window, s.

    Returns
    -------
    callable

    Examples
    --------
    >>> f = windowed(lambda t: np.ones(2), 1.0, 2.0)
    >>> f(0.5), f(1.5)
    (array([0., 0.]), array([1., 1.]))
    """

    def windowed_fn(t):
        value = np.asarray(fn(t), dtype=float)
        return value if start <= t <= stop else np.zeros_like(value)

    return windowed_fn


#: The paper's disturbances with their windows (conventions §5).
DISTURBANCES = {
    "A": windowed(set_a, *WINDOWS["A"]),
    "B": windowed(set_b, *WINDOWS["B"]),
}


def jump_times(name, T=300.0):
    """Times in ``(0, T)`` where the paper's set ``name`` switches on or off."""
    return tuple(t for t in WINDOWS[name] if 0.0 < t < T)


def disturbance_block(disturbance="A", m=6, amplitude=1.0, name="disturbance"):
    """Block with output ``d_tau[i] = f(t)``.

    Parameters
    ----------
    disturbance : {"A", "B"}, callable or None
        A paper set with its window, ``f(t) -> array of m`` (a pure function of t), or
        None: no disturbance (compiled, for arms of any m).
    m : int
        Number of joints (the paper's sets need 6).
    amplitude : float
        Scale of a paper set (block param ``amplitude``, >= 0; 1 as printed).
    name : str
        The block's name in a loop.

    Returns
    -------
    control.NonlinearIOSystem
        No inputs; outputs ``d_tau[i]``.

    Examples
    --------
    >>> blk = disturbance_block("A")
    >>> blk.output(10.0, [], []), blk.output(60.0, [], [])[1].round(4)
    (array([0., 0., 0., 0., 0., 0.]), np.float64(0.0844))
    """
    outputs = labels("d_tau", m)
    if disturbance is None:
        return compiled_system(zero_model(m), name, {}, None, [], outputs, False)
    if isinstance(disturbance, str):
        if disturbance not in SETS:
            raise ValueError(f"disturbance must be one of {sorted(SETS)} or a callable")
        if m != 6:
            raise ValueError(f"disturbance set {disturbance} has 6 entries; the arm has m = {m}")
        check_params({"amplitude": amplitude})
        if np.ndim(amplitude) != 0:
            raise ValueError(f"amplitude must be a number, got {amplitude!r}")
        params = {"amplitude": float(amplitude)}
        return compiled_system(disturbance_model(disturbance), name, params, None, [], outputs,
                               False)  # fmt: skip
    if not callable(disturbance):
        raise TypeError("disturbance must be 'A', 'B', a callable f(t) or None")
    if amplitude != 1.0:
        raise ValueError("amplitude scales the paper's sets; scale your f(t) itself")
    fn = disturbance
    if np.shape(fn(0.0)) != (m,):
        raise ValueError(f"disturbance(t) must return {m} values, got shape {np.shape(fn(0.0))}")

    def output(t, x, u, params):
        return fn(t)

    system = ct.nlsys(None, output, name=name, inputs=0, outputs=outputs)
    return declare_time_function(own(system, False), lambda t: np.asarray(fn(t), dtype=float))


def current_block(velocity=CURRENT_VELOCITY, acceleration=CURRENT_ACCELERATION, name="current"):
    """Block with outputs ``u_f[0..2], a_f[0..2]``: constant vectors or functions of t.

    Parameters
    ----------
    velocity, acceleration : array_like of 3 or callable
        The current's velocity (m/s) and acceleration (m/s²) in the base frame,
        constant or ``f(t)``.
    name : str
        The block's name in a loop.

    Returns
    -------
    control.NonlinearIOSystem

    The paper's current is constant, (0.1, 0, 0) m/s and (0.01, 0, 0) m/s²,
    as printed (conventions §3), although the two are not each other's derivative.
    A constant current is the block params ``current_velocity`` and
    ``current_acceleration``, which a run can change.

    Examples
    --------
    >>> blk = current_block([0.2, 0.0, 0.0], [0.0, 0.0, 0.0])
    >>> blk.output(0.0, [], []), sorted(blk.params)
    (array([0.2, 0. , 0. , 0. , 0. , 0. ]), ['current_acceleration', 'current_velocity'])
    """

    outputs = labels("u_f", 3) + labels("a_f", 3)
    if not callable(velocity) and not callable(acceleration):
        params = {"current_velocity": _vector(velocity, "velocity"),
                  "current_acceleration": _vector(acceleration, "acceleration")}  # fmt: skip
        return compiled_system(current_model(), name, params, None, [], outputs, False)

    def as_fn(value, what):
        if callable(value):
            return value
        arr = _vector(value, what)
        return lambda t: arr

    vel, acc = as_fn(velocity, "velocity"), as_fn(acceleration, "acceleration")

    def at(t):
        return np.concatenate((vel(t), acc(t))).astype(float)

    def output(t, x, u, params):
        return at(t)

    system = ct.nlsys(None, output, name=name, inputs=0, outputs=outputs)
    return declare_time_function(own(system, False), at)


def _vector(value, what):
    arr = as_numbers(what, value).reshape(-1)
    if arr.shape != (3,):
        raise ValueError(f"{what} must be a 3-vector or a callable, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{what} must be finite, got {arr}")
    return arr

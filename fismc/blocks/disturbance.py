"""Disturbance and current blocks of Fig. 2: ``d_tau(t)`` and ``u_f(t), a_f(t)``.

The paper's external disturbances (Sec. 4, SPEC §5) are sets A and B, each
switched on over a time window. Any function of time can stand in for them.
"""

import control as ct
import numpy as np

from ..manipulator import CURRENT_ACCELERATION, CURRENT_VELOCITY
from .declaration import own
from .parameters import as_numbers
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


def set_a(t):
    """Disturbance set A of cases 1-2 (rad/s²), without its window (SPEC §5).

    Parameters
    ----------
    t : float
        Time, s.

    Returns
    -------
    ndarray, shape (6,)
    """
    return np.array(
        [
            0.1 * np.sin(0.15 * t) + 0.03,
            0.1 * np.cos(0.2 * t),
            0.1 * np.sin(0.2 * t) + 0.01,
            0.1 * np.cos(0.2 * t),
            0.1 * np.sin(0.15 * t) + 0.02,
            0.1 * np.cos(0.15 * t),
        ]
    )


def set_b(t):
    """Disturbance set B of cases 3-5 (rad/s²), without its window (SPEC §5).

    Parameters
    ----------
    t : float
        Time, s.

    Returns
    -------
    ndarray, shape (6,)
    """
    return np.array(
        [
            0.8 * np.sin(0.15 * t),
            0.1 * np.cos(0.2 * t),
            0.1 * np.sin(0.2 * t),
            0.5 * np.cos(0.2 * t),
            0.1 * np.sin(0.2 * t),
            np.cos(0.15 * t),
        ]
    )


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
    """

    def windowed_fn(t):
        value = np.asarray(fn(t), dtype=float)
        return value if start <= t <= stop else np.zeros_like(value)

    return windowed_fn


#: Time windows of the paper's disturbance sets, s (SPEC §5).
WINDOWS = {"A": (50.0, 150.0), "B": (0.0, 300.0)}

#: The paper's disturbances with their windows (SPEC §5).
DISTURBANCES = {
    "A": windowed(set_a, *WINDOWS["A"]),
    "B": windowed(set_b, *WINDOWS["B"]),
}


def jump_times(name, T=300.0):
    """Times in ``(0, T)`` where the paper's set ``name`` switches on or off."""
    return tuple(t for t in WINDOWS[name] if 0.0 < t < T)


def disturbance_block(disturbance="A", m=6, name="disturbance"):
    """Block with output ``d_tau[i] = f(t)``.

    Parameters
    ----------
    disturbance : {"A", "B"} or callable
        A paper set with its window, or ``f(t) -> array of m``.
    m : int
        Number of joints (the paper's sets need 6).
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
    if isinstance(disturbance, str):
        if disturbance not in DISTURBANCES:
            raise ValueError(f"disturbance must be one of {sorted(DISTURBANCES)} or a callable")
        if m != 6:
            raise ValueError(f"disturbance set {disturbance} has 6 entries; the arm has m = {m}")
        fn = DISTURBANCES[disturbance]
    elif callable(disturbance):
        fn = disturbance
        if np.shape(fn(0.0)) != (m,):
            raise ValueError(
                f"disturbance(t) must return {m} values, got shape {np.shape(fn(0.0))}"
            )
    else:
        raise TypeError("disturbance must be 'A', 'B' or a callable f(t)")

    def output(t, x, u, params):
        return fn(t)

    return own(ct.nlsys(None, output, name=name, inputs=0, outputs=labels("d_tau", m)), False)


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
    as printed (SPEC §3), although the two are not each other's derivative.
    """

    def as_fn(value, what):
        if callable(value):
            return value
        arr = as_numbers(what, value).reshape(-1)
        if arr.shape != (3,):
            raise ValueError(f"{what} must be a 3-vector or a callable, got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{what} must be finite, got {arr}")
        return lambda t: arr

    vel, acc = as_fn(velocity, "velocity"), as_fn(acceleration, "acceleration")

    def output(t, x, u, params):
        return np.concatenate((vel(t), acc(t)))

    outputs = labels("u_f", 3) + labels("a_f", 3)
    return own(ct.nlsys(None, output, name=name, inputs=0, outputs=outputs), False)

"""Finite-time disturbance observer of eq. (8) (Shtessel et al. 2007; conventions §2).

Per joint ``i``, with ``omega_e = dtheta - dtheta_d``:

::

    ż₀ = v₀ + F_ω + U_ω,   v₀ = −λ₀ L^(1/3) [(z₀ − ω_e)^(2/3)] + z₁
    ż₁ = v₁,               v₁ = −λ₁ L^(1/2) [(z₁ − v₀)^(1/2)] + z₂
    ż₂ = −λ₂ L sign(z₂ − v₁)

so that ``z0 -> omega_e``, ``d_hat = z1 -> d`` and ``z2 -> dd/dt`` in finite
time when ``|dd d/dt²| <= L`` (eq. 9).
"""

import numpy as np

from ..model.observer import observer_model
from .compiled_system import compiled_system
from .parameters import as_numbers, check_params
from .signals import labels

__all__ = ["observer_block", "observer_initial_state"]


def _coefficient(name, value, n):
    """A number, or one per joint (``n`` of them), as a float or a float array."""
    arr = as_numbers(name, value)
    if arr.ndim == 0:
        return float(arr)
    if arr.shape != (n,):
        raise ValueError(f"{name} must be a number or have {n} entries, got shape {arr.shape}")
    return arr


def observer_block(m=6, lambda0=3.0, lambda1=1.5, lambda2=1.1, L=0.1, z_init=0.0, name="observer"):
    """Disturbance observer block of eq. (8).

    Parameters
    ----------
    m : int
        Number of joints.
    lambda0, lambda1, lambda2 : float or array_like of m
        Observer coefficients (conventions §2: 3, 1.5, 1.1), > 0; one for all joints
        or one per joint.
    L : float or array_like of m
        Bound on ``|dd d/dt²|`` (paper: 0.1), > 0.
    z_init : float or array_like of 3m
        Initial state ``z(0) = (z0, z1, z2)``; read by `observer_initial_state`.
    name : str
        The block's name in a loop.

    Returns
    -------
    control.NonlinearIOSystem
        Inputs ``dtheta[i], dtheta_d[i], Fu[i]``; states and outputs
        ``z0[i], d_hat[i], z2[i]`` (``d_hat = z1``).

    Examples
    --------
    A constant disturbance is recovered after a finite time (Euler, 1 ms):

    >>> import numpy as np
    >>> obs = observer_block(m=1)
    >>> d, omega_e, z = 0.2, 0.0, np.zeros(3)  # the truth: d omega_e/dt = Fu + d, Fu = 0
    >>> for k in range(8000):
    ...     z = z + 1e-3 * obs.dynamics(k * 1e-3, z, [omega_e, 0.0, 0.0])
    ...     omega_e += 1e-3 * d
    >>> round(float(z[1]), 4)  # d_hat after 8 s
    0.2
    """
    params = {
        name: _coefficient(name, value, m)
        for name, value in (("lambda0", lambda0), ("lambda1", lambda1), ("lambda2", lambda2),
                            ("L", L))
    }  # fmt: skip
    check_params(params)
    z_init = _coefficient("z_init", z_init, 3 * m)
    if not np.all(np.isfinite(z_init)):
        raise ValueError(f"z_init must be finite, got {z_init}")
    z_init = np.broadcast_to(z_init, (3 * m,)).copy()

    state = labels("z0", m) + labels("d_hat", m) + labels("z2", m)
    return compiled_system(
        observer_model(m),
        name,
        {**params, "z_init": z_init},
        state,
        labels("dtheta", m) + labels("dtheta_d", m) + labels("Fu", m),
        None,
        False,  # the outputs are the states
    )


def observer_initial_state(observer):
    """``z(0)`` of an observer block, from its ``z_init`` parameter.

    Parameters
    ----------
    observer : control.NonlinearIOSystem
        An `observer_block`.

    Returns
    -------
    ndarray, shape (3 m,)

    Examples
    --------
    >>> observer_initial_state(observer_block(m=1, z_init=[0.0, 0.2, 0.0]))
    array([0. , 0.2, 0. ])
    """
    return np.array(observer.params["z_init"], dtype=float)

"""A sampled joint sensor: ``theta``, ``dtheta`` read every ``Ts`` with Gaussian noise.

Not a box of Fig. 2: it sits between the plant and a digital controller and
observer (`fismc.systems.digital_case`), which then read ``theta_m``,
``dtheta_m`` instead of ``theta``, ``dtheta``.
"""

import math

import control as ct
import numpy as np

from ..model.ranges import paper_bounds
from .declaration import own
from .parameters import check_params
from .signals import labels

__all__ = ["sensor_block"]


def sensor_block(m, Ts, horizon, sigma_theta=0.0, sigma_dtheta=0.0, seed=0, name="sensor"):
    """A discrete block ``theta_m = theta + n_theta[k]``, ``dtheta_m = dtheta + n_dtheta[k]``.

    The noise of sample ``k`` (at ``t = k Ts``) is drawn once, from ``seed``, for
    every sample of ``[0, horizon]``: a run is reproducible, and the same seed
    gives the same noise whatever the solver.

    Parameters
    ----------
    m : int
        Number of joints.
    Ts : float
        Sample period, s (> 0).
    horizon : float
        Last time the sensor is read, s (> 0).
    sigma_theta, sigma_dtheta : float
        Standard deviations of the noise on ``theta`` (rad) and ``dtheta``
        (rad/s), >= 0; tunable as params.
    seed : int
    name : str

    Returns
    -------
    control.NonlinearIOSystem
        Discrete (``dt = Ts``), no states; inputs ``theta, dtheta``, outputs
        ``theta_m, dtheta_m``.

    Raises
    ------
    ValueError
        For a bad ``Ts``, ``horizon`` or standard deviation, or when read after
        ``horizon``.

    Examples
    --------
    >>> blk = sensor_block(2, 0.01, horizon=1.0, sigma_theta=1e-3)
    >>> y = blk.output(0.5, [], [0.1, 0.2, 0.0, 0.0])
    >>> bool(abs(y[0] - 0.1) < 5e-3), y[2:].tolist()
    (True, [0.0, 0.0])
    """
    for pname, value in (("Ts", Ts), ("horizon", horizon)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ValueError(f"{pname} must be a finite time > 0 in s, got {value!r}")
    check_params({"sigma_theta": sigma_theta, "sigma_dtheta": sigma_dtheta})
    sigmas = {"sigma_theta": float(sigma_theta), "sigma_dtheta": float(sigma_dtheta)}
    n = int(math.ceil(horizon / Ts - 1e-9)) + 1
    unit = np.random.default_rng(seed).standard_normal((n, 2 * m))

    def output(t, x, u, params):
        k = int(round(t / Ts))
        if not 0 <= k < n:
            raise ValueError(f"{name} read at t = {t:g} s, outside [0, {horizon:g}] s")
        scale = np.repeat([params["sigma_theta"], params["sigma_dtheta"]], m)
        return np.asarray(u, float) + scale * unit[k]

    blk = ct.nlsys(
        None,
        output,
        inputs=labels("theta", m) + labels("dtheta", m),
        outputs=labels("theta_m", m) + labels("dtheta_m", m),
        params=sigmas,
        dt=Ts,
        name=name,
    )
    return own(blk, {"theta_m": ["theta"], "dtheta_m": ["dtheta"]}, paper_bounds(sigmas))

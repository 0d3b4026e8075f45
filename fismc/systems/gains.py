"""A first set of FISMC gains for any arm: Table 2's, slowed in time until their torques
fit the joints' efforts, as a nominal run measures them.

The FISMC commands accelerations (``tau = M0(theta) U``, eq. 10 with conventions §2), so
Table 2's gains give every arm the same error dynamics as long as the torques they ask
for fit its joints. Where they do not, the loop is slowed by a factor ``k <= 1`` in
time: each gain is scaled by ``k`` to the power of ``1/s`` in its unit
(`fismc.blocks.parameters.DESCRIPTIONS`, `TIME_EXPONENTS`), ``C1 k²``, ``C2 k``,
``Kp k^(4/3)``, ``Kw k^(8/3)``, ``eps k``, the exponents kept. (The surface of eq. (4)
adds two powers of each error, so this scaling is exact only as the exponents tend to 1:
it scales the feedback's torques by about ``k²``, not what holding the arm against
gravity and buoyancy, or following the path, takes.)

``k`` is the largest of `SCALES` at which the nominal loop (no uncertainty, no
disturbance, the paper's current, the observer on) started ``error`` rad off the path on
every joint keeps every ``|tau_i|`` within ``effort_i`` over ``horizon`` s of the arm's
default path. The runs are fused: a few tenths of a second each.
"""

import dataclasses

import numpy as np

from .. import blocks
from .cases import CONTROLLERS, CaseSpec, case
from .simulate import simulate

__all__ = ["arm_gains", "scaled_gains", "TIME_EXPONENTS", "SCALES"]

#: Each FISMC gain's power of 1/s: how it scales when the loop runs k times faster.
TIME_EXPONENTS = {"C1": 2.0, "C2": 1.0, "Kp": 4.0 / 3.0, "Kw": 8.0 / 3.0, "eps": 1.0,
                  "alpha2": 0.0, "varpi2": 0.0}  # fmt: skip

#: The time scales tried, fastest first.
SCALES = (1.0, 0.7, 0.5, 0.35, 0.25, 0.18, 0.125, 0.09, 0.0625)


def scaled_gains(k, base=None):
    """``base`` slowed ``1 / k`` times in time: each gain times ``k ** TIME_EXPONENTS[name]``.

    Parameters
    ----------
    k : float
        The time scale, > 0 (< 1: slower).
    base : dict, optional
        FISMC gains; Table 2's case 5 by default.

    Returns
    -------
    dict

    Examples
    --------
    >>> g = scaled_gains(0.5)
    >>> g["C1"], g["C2"], g["alpha2"]
    (1.0, 2.0, 0.875)
    """
    base = dict(blocks.TABLE2[5] if base is None else base)
    return {name: value * k ** TIME_EXPONENTS[name] for name, value in base.items()}


def _peak_torques(arm, gains, error, horizon, reference):
    """The largest ``|tau_i|`` of the nominal loop with ``gains`` (a `CaseSpec` of FISMC
    + DO, delta = 0, no disturbance), started ``error`` off the path of ``reference``."""
    fismc = dataclasses.replace(CONTROLLERS["fismc"], gains={0: gains})
    c = case(CaseSpec(0, fismc, None, 0.0, horizon=horizon), arm, reference=reference)
    x0 = c.x0.copy()
    x0[[i for i, s in enumerate(c.system.state_labels) if s.startswith("plant_theta[")]] += error
    r = simulate(c.system, horizon, x0=x0)
    rows = [i for i, s in enumerate(r.output_labels) if s.startswith("tau[")]
    return np.abs(r.outputs[rows]).max(axis=1)


def arm_gains(arm, error=0.05, horizon=20.0, base=None):
    """FISMC gains for ``arm``: Table 2's case 5, slowed until their torques fit its efforts.

    Parameters
    ----------
    arm : Manipulator
        With effort limits (``arm.limits``, a URDF's); none: the gains are ``base``.
    error : float
        The start error on every joint, rad, > 0.
    horizon : float
        Of each trial run on the arm's default path, s.
    base : dict, optional
        The gains to scale.

    Returns
    -------
    dict
        ``C1, C2, alpha2, varpi2, Kp, Kw, eps`` for `fismc.blocks.fismc_block`, and
        ``k``, the time scale (1: ``base`` unchanged), and ``peak``, the largest torque
        of each joint in its trial run, N m.

    Raises
    ------
    ValueError
        Where no scale of `SCALES` fits: names the joint and the torque it needed at
        the slowest (mostly what the path and holding the arm take).

    Examples
    --------
    >>> from fismc.manipulator import Manipulator, paper_arm
    >>> arm_gains(Manipulator(paper_arm()))["k"]  # no limits: Table 2 as printed
    1.0
    """
    if not (np.isfinite(error) and error > 0):
        raise ValueError(f"error must be a finite angle > 0 in rad, got {error!r}")
    if not (np.isfinite(horizon) and horizon > 0):
        raise ValueError(f"horizon must be a finite time > 0 in s, got {horizon!r}")
    effort = arm.limits.effort
    if not np.any(np.isfinite(effort)):
        return {**scaled_gains(1.0, base), "k": 1.0, "peak": None}
    reference = blocks.reference_block(arm, horizon=horizon)  # one path for every trial
    for k in SCALES:
        gains = scaled_gains(k, base)
        peak = _peak_torques(arm, gains, error, horizon, reference)
        if np.all(peak <= effort):
            return {**gains, "k": k, "peak": peak}
    i = int(np.argmax(peak / effort))
    raise ValueError(
        f"joint {arm.joint_names[i]!r} needs {peak[i]:.4g} N m even with the gains slowed "
        f"{1 / SCALES[-1]:g} times, over its effort limit {effort[i]:.4g} N m: most of it "
        "holds the arm or follows the path (a slower path, or a smaller start error)"
    )

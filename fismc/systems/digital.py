"""The paper's cases with a digital controller: controller and observer sampled at ``Ts``.

The controller and the observer become discrete blocks through `discretize`
(one RK4 step of their own states per sample, inputs held) and read the plant
at ``t_k = k Ts``; their outputs are held over ``[t_k, t_(k+1))`` (zero-order
hold). An optional `fismc.blocks.sensor_block` adds Gaussian noise to the
``theta``, ``dtheta`` they read. The plant, reference, disturbance and current
stay continuous: `simulate` runs the loop as a sampled-data loop.
"""

import math
from dataclasses import replace

from ..blocks.sensor import sensor_block
from .cases import case
from .closed_loop import rename
from .discretize import discretize
from .sampled import interconnect

__all__ = ["digital_case"]

_SAMPLED = ("controller", "observer")


def digital_case(number, Ts, sigma_theta=0.0, sigma_dtheta=0.0, seed=0, arm=None, T=None,
                 reference=None):  # fmt: skip
    """Case ``number`` with its controller and observer sampled every ``Ts``.

    Parameters
    ----------
    number : int or CaseSpec
        As for `case`.
    Ts : float
        Sample period, s (> 0). `simulate` needs a step ``dt`` that divides it.
    sigma_theta, sigma_dtheta : float
        Standard deviations of the measurement noise on ``theta`` (rad) and
        ``dtheta`` (rad/s); with either > 0 a sensor block reads the plant.
    seed : int
        Of the noise.
    arm, T, reference
        As for `case`.

    Returns
    -------
    Case
        Its system a `SampledDataSystem` with the states of `case` (same order,
        same initial state) and its outputs, plus ``theta_m, dtheta_m`` with noise.

    Raises
    ------
    ValueError
        For a bad ``Ts`` or standard deviation (and as `case` does).

    Examples
    --------
    >>> from fismc.systems import simulate
    >>> c = digital_case(5, 0.05, T=1.0)
    >>> type(c.system).__name__, c.system.nstates
    ('SampledDataSystem', 42)
    >>> float(simulate(c, dt=0.05).time[-1])
    1.0
    """
    if not (isinstance(Ts, (int, float)) and math.isfinite(Ts) and Ts > 0):
        raise ValueError(f"Ts must be a finite sample period > 0 in s, got {Ts!r}")
    c = case(number, arm=arm, T=T, reference=reference)
    noisy = sigma_theta > 0 or sigma_dtheta > 0
    blocks = []
    for sub in c.system.syslist:
        if sub.name in _SAMPLED:
            if noisy:
                reads = {lbl.partition("[")[0] for lbl in sub.input_labels}
                sub = rename(sub, inputs={b: f"{b}_m" for b in ("theta", "dtheta") if b in reads})
            sub = discretize(sub, Ts)
        blocks.append(sub)
    if noisy:
        m = next(b for b in blocks if b.name == "plant").nstates // 2
        blocks.append(sensor_block(m, Ts, c.T, sigma_theta, sigma_dtheta, seed))
    outputs = [lbl for blk in blocks for lbl in blk.output_labels]
    outlist = [f"{blk.name}.{lbl}" for blk in blocks for lbl in blk.output_labels]
    system = interconnect(blocks, outlist=outlist, outputs=outputs, inputs=0,
                          name=f"{c.system.name}_digital")  # fmt: skip
    return replace(c, system=system, title=f"{c.title}, sampled every {Ts:g} s")

"""Sampled-data loops: continuous blocks with discrete blocks of one sample period.

python-control's ``interconnect`` refuses systems of different timebases. A
digital controller on a continuous plant is such a loop; `interconnect` builds
it, and `fismc.systems.simulate` runs it with a zero-order hold: the discrete
blocks read their inputs at ``t_k = k Ts``, hold their outputs over
``[t_k, t_(k+1))`` and move their states to ``x[k+1]``.
"""

import control as ct

from .evaluation import discrete, shared_period

__all__ = ["interconnect", "SampledDataSystem"]


class SampledDataSystem(ct.InterconnectedSystem):
    """An interconnection of continuous and discrete blocks (see `interconnect`).

    python-control would integrate its discrete blocks' difference equations
    as if they were derivatives, so its own evaluation refuses to run;
    simulate it with `fismc.systems.simulate`.

    Examples
    --------
    >>> import control as ct
    >>> plant = ct.nlsys(lambda t, x, u, p: -x + u, None, inputs='u', outputs='y', states=1)
    >>> ctrl = ct.nlsys(None, lambda t, x, u, p: 2 - 2 * u, inputs='y', outputs='u', dt=0.1)
    >>> loop = interconnect([plant, ctrl], inputs=0, outputs='y')
    >>> isinstance(loop, SampledDataSystem), loop.nstates
    (True, 1)
    """

    def _refuse(self, *args, **kwargs):
        raise TypeError(
            f"{self.name} is a sampled-data loop (continuous and discrete blocks); "
            "python-control cannot evaluate it: use fismc.systems.simulate"
        )

    _rhs = _out = _refuse


def interconnect(syslist, **kwargs):
    """``ct.interconnect`` that also accepts a sampled-data loop.

    Parameters
    ----------
    syslist : list of control.InputOutputSystem
        Continuous blocks (``dt = 0``), discrete blocks of one sample period
        ``Ts > 0`` and blocks without a timebase (``dt = None``).
    **kwargs
        As for ``ct.interconnect`` (``connections``, ``inplist``, ``outlist``,
        ``inputs``, ``outputs``, ``name``, ...).

    Returns
    -------
    control.InterconnectedSystem
        ``ct.interconnect``'s own result when the timebases agree; otherwise a
        `SampledDataSystem` (continuous, with discrete blocks inside).

    Raises
    ------
    ValueError
        If discrete blocks have different sample periods, or none (``dt = True``).

    Examples
    --------
    A discrete proportional controller on a continuous lag, sampled every 0.1 s:

    >>> import control as ct
    >>> from fismc.systems import simulate
    >>> plant = ct.nlsys(lambda t, x, u, p: -x + u, None, inputs="u", outputs="y", states=1,
    ...                  name="plant")
    >>> ctrl = ct.nlsys(None, lambda t, x, u, p: 2.0 * (1.0 - u), inputs="y", outputs="u",
    ...                 name="ctrl", dt=0.1)
    >>> loop = interconnect([plant, ctrl], inputs=0, outputs="y")
    >>> resp = simulate(loop, 0.2, dt=0.05, t_out=0.1)

    u = 2 is held on [0, 0.1), so y(0.1) = 2 (1 - e^-0.1); then u = 2 (1 - y(0.1)):

    >>> import math
    >>> y1 = 2 * (1 - math.exp(-0.1))
    >>> y2 = y1 * math.exp(-0.1) + 2 * (1 - y1) * (1 - math.exp(-0.1))
    >>> abs(float(resp.outputs[0, -1]) - y2) < 1e-7  # RK4 at dt = 0.05 s: 1.4e-8
    True
    """
    syslist = [ct.ss(s) if isinstance(s, ct.TransferFunction) else s for s in syslist]
    held = [s for s in syslist if discrete(s)]
    if not held or not any(s.dt == 0 for s in syslist):
        return ct.interconnect(syslist, **kwargs)
    shared_period(syslist)  # one period, given: or a ValueError that names the blocks
    saved = [(s, s.dt) for s in held]
    try:
        for s in held:
            s.dt = None
        loop = ct.interconnect(syslist, **kwargs)
    finally:
        for s, dt in saved:
            s.dt = dt
    loop.__class__ = SampledDataSystem
    return loop

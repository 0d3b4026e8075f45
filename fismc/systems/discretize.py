"""Discrete-time versions of continuous python-control systems (fixed-step maps)."""

import control as ct
import numpy as np

from ..blocks.declaration import declare_discretized, declare_feedthrough, feedthrough
from ._stepping import advance
from .evaluation import Evaluator

__all__ = ["discretize"]


def discretize(sys, dt, method="rk4", name=None):
    """Turn a continuous system into a python-control discrete-time system.

    The state map is one RK4 (or Euler) step of length ``dt`` with the input
    held over the step (zero-order hold); the output map is the system's own.

    Parameters
    ----------
    sys : control.NonlinearIOSystem or InterconnectedSystem
        Continuous-time system.
    dt : float
        Sample period, s, > 0.
    method : {"rk4", "euler"}
    name : str, optional
        The discrete block's name; by default the system's own, so that it keeps
        its place in `fismc.systems.closed_loop` (``"controller"`` stays the
        controller).

    Returns
    -------
    control.NonlinearIOSystem
        Discrete-time (``dt``), with the same name, signals and parameters.

    Examples
    --------
    >>> import control as ct, numpy as np
    >>> lag = ct.nlsys(lambda t, x, u, p: -x + u, None, inputs=1, states=1, outputs=1)
    >>> d = discretize(lag, 0.1)
    >>> resp = ct.input_output_response(d, np.arange(0, 5.05, 0.1), 1.0, [0.0])
    >>> round(float(resp.outputs[-1]), 4)
    0.9933
    """
    if not dt > 0:
        raise ValueError(f"dt must be > 0, got {dt}")
    if method not in ("rk4", "euler"):
        raise ValueError(f"method must be 'rk4' or 'euler', got {method!r}")
    if not sys.isctime():
        raise ValueError(f"{sys.name} is not a continuous-time system")
    ev = Evaluator(sys)

    def update(t, x, u, params):
        ev.set_params(params)
        return advance(ev, t, np.asarray(x, float), np.asarray(u, float), dt, dt, method)

    def output(t, x, u, params):
        ev.set_params(params)
        return ev.outputs(t, np.asarray(x, float), np.asarray(u, float))

    discrete = ct.nlsys(
        update,
        output,
        dt=dt,
        name=sys.name if name is None else name,
        params=dict(sys.params),
        inputs=sys.input_labels,
        outputs=sys.output_labels,
        states=sys.state_labels,
    )
    # the output map is the system's own, so is its direct feedthrough
    return declare_discretized(declare_feedthrough(discrete, feedthrough(sys)), sys, dt, method)

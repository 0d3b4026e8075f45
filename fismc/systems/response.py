"""The response a run records, the limits it is held to, and the error that
keeps it when a run stops early.
"""

import control as ct
import numpy as np

__all__ = ["MAX_STEPS", "MAX_RESPONSE_BYTES", "SimulationError"]


#: The most integration (or sampling) steps one run may take: refused up front above it.
MAX_STEPS = 10**8

#: The most memory the recorded response may take (outputs, states, inputs), bytes.
MAX_RESPONSE_BYTES = 4 * 2**30


class SimulationError(RuntimeError):
    """A simulation stopped early; ``response`` holds what was computed until then.

    Attributes
    ----------
    time : float
        When it stopped, s.
    signal : str or None
        The state that diverged, if that was the cause.
    response : control.TimeResponseData
        Samples up to the last good one.

    Examples
    --------
    >>> import control as ct
    >>> from fismc.systems import simulate
    >>> unstable = ct.nlsys(lambda t, x, u, p: x, None, states=1, outputs=1, inputs=0)
    >>> try:
    ...     simulate(unstable, 10.0, x0=[1.0], bound=100.0)
    ... except SimulationError as exc:
    ...     print(round(exc.time, 2), exc.signal, exc.response.time[-1] < exc.time)
    ...
    4.65 x[0] True
    """

    def __init__(self, message, time, signal, response):
        super().__init__(message)
        self.time, self.signal, self.response = time, signal, response


def _stack(rows, n, count):
    return np.asarray(rows, dtype=float).reshape(count, n).T


def _response(sys, times, outputs, states, inputs, params, message=None):
    """`TimeResponseData` of rows sampled at ``times`` (one row per time)."""
    n = len(times)
    stacked = (_stack(rows, size, n) for rows, size in
               ((outputs, sys.noutputs), (states, sys.nstates), (inputs, sys.ninputs)))  # fmt: skip
    return _labelled(sys, np.asarray(times), *stacked, params, message)


def _labelled(sys, time, outputs, states, inputs, params, message=None):
    """`TimeResponseData` with the system's labels, always 2-D."""
    return ct.TimeResponseData(
        time,
        outputs,
        states,
        inputs,
        issiso=False,
        output_labels=sys.output_labels,
        state_labels=sys.state_labels,
        input_labels=sys.input_labels,
        sysname=sys.name,
        params=params,
        success=message is None,
        message=message,
    )


class _Recorder:
    """Samples of a run, and the checks that stop a diverging one."""

    def __init__(self, sys, params, bound):
        self.sys, self.params, self.bound = sys, params, bound
        self.times, self.ys, self.xs, self.us = [], [], [], []

    def add(self, t, y, x, u):
        self.times.append(t)
        self.ys.append(y)
        self.xs.append(np.array(x, dtype=float))
        self.us.append(u)

    def response(self, message=None):
        return _response(self.sys, self.times, self.ys, self.xs, self.us, self.params, message)

    def check(self, t, x):
        bad = ~np.isfinite(x) | (np.abs(x) > self.bound)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            label = self.sys.state_labels[i]
            msg = (
                f"simulation diverged at t = {t:.4f} s: state {label} = {x[i]:.3g} "
                f"(bound {self.bound:g})"
            )
            raise SimulationError(msg, t, label, self.response(msg))

    def fail(self, t, exc):
        msg = f"simulation failed at t = {t:.4f} s: {type(exc).__name__}: {exc}"
        return SimulationError(msg, t, None, self.response(msg))


def _steps(t0, t_end, t_out, h):
    """``(n_steps, every)``: steps of ``h`` to ``t_end``, and steps per output sample."""
    ratio = t_out / h
    if abs(ratio - round(ratio)) > 1e-9 * ratio:
        raise ValueError(f"the output period {t_out:g} s must be a multiple of dt = {h:g} s")
    return int(round((t_end - t0) / h)), int(round(ratio))

"""The fused path: a loop compiled whole (`fismc.systems.fused`) or in segments around
Python blocks (`fismc.systems.partial`), stepped in C.
"""

import numpy as np

from ..fused import FusedLoop, fused_loop
from ..partial import segmented_loop
from ..response import SimulationError, _labelled, _steps
from .fixed import _per_sample


def _fused(sys, options, inputs, every):
    """The `FusedLoop` (or `fismc.systems.partial.SegmentedLoop`) to run ``sys`` with, or
    None for the generic path (``every``: the steps per output period, None if the output
    times are not on the steps of dt)."""
    if options.fused is False or options.method == "ivp":
        return None
    loop = fused_loop(sys)
    if isinstance(loop, FusedLoop) and inputs is None and every is not None:
        return loop
    if options.fused is None and inputs is None and every is not None:
        return segmented_loop(sys)  # a loop with Python blocks: they are called back from C
    if options.fused:
        why = (loop if isinstance(loop, str) else "inputs were given" if inputs is not None
               else "the output times are not on the steps of dt")  # fmt: skip
        raise ValueError(f"fused=True, but {sys.name} cannot run fused: {why}")
    return None


def _step_times(t0, h, n_steps, rk4):
    """Every time the steps evaluate the loop at: ``t_k`` (and ``t_k + h/2``, ``t_k + h``
    for RK4), and ``t_n`` of the final sample."""
    tk = t0 + np.arange(n_steps + 1) * h  # as t0 + k * h
    if not rk4:
        return tk
    return np.append(np.stack((tk, tk + 0.5 * h, tk + h), axis=1)[:-1].reshape(-1), tk[-1])


def _fused_table(sys, loop, t0, t_end, t_out, options):
    """The time blocks' table for the steps of this run, and where it failed."""
    n_steps, _ = _steps(t0, t_end, t_out, options.dt)
    return loop.model.table(sys, _step_times(t0, options.dt, n_steps, options.method == "rk4"))


def _simulate_fused(sys, loop, t0, t_end, t_out, x0, params, options, progress, table=None):
    """`simulate` of a loop compiled whole: the steps and the sampling run in C.

    ``table`` is `_fused_table`'s, where the caller has it already (a batch).
    """
    h = options.dt
    n_steps, every = _steps(t0, t_end, t_out, h)
    rk4 = options.method == "rk4"
    stages = 3 if rk4 else 1
    table, failed = table or _fused_table(sys, loop, t0, t_end, t_out, options)
    stop = n_steps if failed is None else failed[0] // stages
    p = loop.model.pack(sys, params)
    x, z = np.array(x0, dtype=float), np.zeros(loop.model.nz)
    per_sample = _per_sample(loop.model.period(sys), h)
    size = n_steps // every + 2
    ts, xs, ys = np.zeros(size), np.zeros((size, sys.nstates)), np.zeros((size, sys.noutputs))
    info = np.zeros(3, dtype=np.int64)
    chunk = max(1, n_steps // 100) if progress is not None else n_steps + 1
    status = 0
    for k0 in range(0, stop, chunk):
        k1 = min(k0 + chunk, stop)
        last = n_steps if failed is None else -1  # the final sample, unless cut short
        status = loop.stepper.run(rk4, k0, k1, last, every, per_sample, t0, h, options.bound, x,
                                  z, p, table, ts, xs, ys, info)  # fmt: skip
        if status:
            break
        if progress is not None:
            progress(t0 + k1 * h, t_end)
    if failed is not None and status == 0 and stop % every == 0 and failed[0] % stages:
        # the sample before the failing stage
        loop.stepper.run(rk4, stop, stop, stop, every, per_sample, t0, h, options.bound, x, z,
                         p, table, ts, xs, ys, info)  # fmt: skip
    n = int(info[0])

    def response(message=None):
        return _labelled(sys, ts[:n].copy(), ys[:n].T.copy(), xs[:n].T.copy(),
                         np.zeros((0, n)), params, message)  # fmt: skip

    if status == 1:
        t, i = t0 + int(info[2]) * h + h, int(info[1])
        label = sys.state_labels[i]
        msg = (f"simulation diverged at t = {t:.4f} s: state {label} = {x[i]:.3g} "
               f"(bound {options.bound:g})")  # fmt: skip
        raise SimulationError(msg, t, label, response(msg))
    if status == 2 or failed is not None:
        t = t0 + int(info[2]) * h if status == 2 else t0 + stop * h
        called = getattr(loop.stepper, "error", None)  # a Python block called back
        if isinstance(called, KeyboardInterrupt):
            raise called
        exc = (called or RuntimeError("a compiled function failed")) if status == 2 else failed[1]
        msg = f"simulation failed at t = {t:.4f} s: {type(exc).__name__}: {exc}"
        raise SimulationError(msg, t, None, response(msg)) from (exc if status != 2 or called
                                                                 else None)  # fmt: skip
    return response()

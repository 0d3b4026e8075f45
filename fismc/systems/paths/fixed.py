"""The fixed-step path: RK4 or Euler steps of ``dt`` through the `Evaluator` (the
generic path, the partly compiled one, sampled-data loops), and loops with FMU events.
"""

import math

import numpy as np

from .._stepping import euler_step, rk4_step
from ..evaluation import Evaluator
from ..hybrid import EventRun, VariableStepRun
from ..partial import partial_evaluator
from ..response import SimulationError, _Recorder
from . import ivp


def _integration_times(grid, h):
    """``(times, sample, step_index)``: steps of ``h`` from ``grid[0]``, cut at every output
    time of ``grid`` that falls between two (the last one included); which of them are
    output times; and each one's index ``k`` on the steps ``t0 + k h`` (-1 for a cut)."""
    t0, t_end, tol = grid[0], grid[-1], 1e-9 * h
    steps = t0 + np.arange(int(np.floor((t_end - t0) / h + 1e-9)) + 1) * h  # as t0 + k * h
    k_of = np.rint((grid - t0) / h)
    on_step = np.abs(t0 + k_of * h - grid) <= tol
    extra = grid[~on_step]
    sampled = np.zeros(steps.size, dtype=bool)
    sampled[k_of[on_step].astype(int)] = True
    times = np.concatenate((steps, extra))
    index = np.concatenate((np.arange(steps.size), np.full(extra.size, -1)))
    sample = np.concatenate((sampled, np.ones(extra.size, dtype=bool)))
    order = np.argsort(times, kind="stable")
    return times[order], sample[order], index[order]


def _per_sample(period, h):
    """Steps of ``h`` per sample ``period`` of a loop's discrete blocks (0 without any)."""
    if period is None:
        return 0
    per_sample = int(round(period / h))
    if per_sample < 1 or abs(period / h - per_sample) > 1e-9 * per_sample:
        fits = [period / k for k in range(max(1, math.ceil(period / h - 1e-9)), 10**6)][:3]
        raise ValueError(
            f"the sample period {period:g} s of the discrete blocks must be a "
            f"multiple of dt = {h:g} s: a step that divides it, such as dt = "
            + ", ".join(f"{f:.6g}" for f in fits)
            + " s, works (or give no dt: "
            "fismc.systems.simulate.default_step)"
        )
    return per_sample


def _simulate_events(sys, ev, blocks, grid, x0, params, u_of, options, progress):
    """A loop with the events of FMU blocks (`fismc.systems.hybrid`): fixed steps, or a
    variable-step solver with ``method="ivp"``."""
    rec = _Recorder(sys, params, options.bound)
    if options.method == "ivp":
        if ev.period is not None:
            names = ", ".join(name for name, _, _ in blocks)
            raise ValueError(f"a sampled-data loop with FMU events ({names}) runs with "
                             'method="rk4" or "euler", not "ivp"')  # fmt: skip
        run = VariableStepRun(ev, blocks, rec, u_of, options, ivp.IVP_MAX_STEPS)
        steps = (grid,)  # the solver chooses its own
    else:
        run = EventRun(ev, blocks, rec, u_of, options, _per_sample(ev.period, options.dt))
        steps = _integration_times(grid, options.dt)
    try:
        stopped = run.through(*steps, x0, progress)
    except SimulationError:
        raise
    except Exception as exc:
        error = rec.fail(run.t if run.t is not None else grid[0], exc)
        error.response.events = run.events
        raise error from exc
    response = rec.response(stopped)
    response.success = True  # a stop the FMU asks for is a regular end (FMI)
    response.events = run.events
    if progress is not None:
        progress(grid[-1], grid[-1])
    return response


def _simulate_fixed(sys, ev, grid, x0, params, u_of, options, progress):
    h = options.dt
    times, sample, index = _integration_times(grid, h)
    t_end = times[-1]
    per_sample = _per_sample(ev.period, h)
    report = max(1, times.size // 100)
    step = rk4_step if options.method == "rk4" else euler_step

    def f(s, y):
        return ev.evaluate(s, y, u_of(s))[0]

    rec = _Recorder(sys, params, options.bound)
    x = x0.copy()
    t = times[0]
    ev.prefetch(_stage_times(times, index, h, options.method == "rk4"))
    try:
        for j, t in enumerate(times):
            u = u_of(t)
            k = index[j]
            sampling = per_sample and k >= 0 and k % per_sample == 0
            after = ev.sample(t, x, u) if sampling else None
            k1, y = ev.evaluate(t, x, u, with_outputs=sample[j])
            if sample[j]:
                rec.add(t, y, x, u)
            if j == times.size - 1:
                break
            if after is not None:
                x = after  # the discrete states move to x[k+1] at the sampling instant
            on = k >= 0 and index[j + 1] == k + 1  # a whole step: h itself, as the fused path
            x = step(f, t, x, h if on else times[j + 1] - t, k1)
            rec.check(times[j + 1], x)
            if progress is not None and j % report == 0:
                progress(t, t_end)
    except SimulationError:
        raise
    except Exception as exc:
        raise rec.fail(t, exc) from exc
    if progress is not None:
        progress(t_end, t_end)
    return rec.response()


def _stage_times(times, index, h, rk4):
    """Every time `_simulate_fixed` evaluates the loop at: each of ``times`` and, for RK4,
    ``t + 0.5 h_j`` and ``t + h_j`` of each step, computed as `rk4_step` computes them."""
    steps = np.diff(times)
    whole = (index[:-1] >= 0) & (index[1:] == index[:-1] + 1)
    steps[whole] = h
    if not rk4:
        return times
    return np.concatenate((times, times[:-1] + 0.5 * steps, times[:-1] + steps))


def _evaluator(sys, params, options):
    """The `Evaluator` of a run on the generic path: a `PartialEvaluator` (the compiled
    blocks in segments, `fismc.systems.partial`) where it applies, unless ``fused=False``."""
    partial = None if options.fused is False else partial_evaluator(sys, params)
    return partial if partial is not None else Evaluator(sys, params)

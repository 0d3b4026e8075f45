"""The ``method="ivp"`` path: SciPy's ``solve_ivp`` through python-control, stopped at
the divergence bound; a sampled-data loop integrated between its sampling instants.
"""

import collections

import control as ct
import numpy as np

from ..evaluation import owned_params
from ..response import SimulationError, _labelled, _Recorder, _response

__all__ = ["IVP_MAX_STEPS"]


#: ``method="ivp"`` stops where, at the rate of its last 1000 steps, it would need more
#: steps than this to reach the end (a stiff or chattering loop: rk4 reports those as
#: divergence, solve_ivp would grind on at steps of nanoseconds).
IVP_MAX_STEPS = 10**6


def _divergence_event(bound, t_end):
    """A terminal ``solve_ivp`` event where a state leaves ``[-bound, bound]`` (or is not
    finite), or where the steps have become too small to reach ``t_end`` within
    `IVP_MAX_STEPS`; ``.at`` is then ``(t, x, why)``."""
    recent = collections.deque(maxlen=1001)  # the times of the last 1000 steps

    def diverged(t, x):
        if diverged.at is not None and diverged.at[2] is not None:  # stalled: a root there
            return diverged.at[0] - t
        margin = bound - np.max(np.abs(x)) if np.all(np.isfinite(x)) else -bound
        if margin <= 0:  # outside: the root solver closes in from here
            if diverged.at is None or t < diverged.at[0]:
                diverged.at = (float(t), np.array(x, dtype=float), None)
            return margin
        recent.append(t)
        if len(recent) > 1000:
            span = t - recent[0]
            if span <= 0 or (t_end - t) * 1000 / span > IVP_MAX_STEPS:
                diverged.at = (float(t), np.array(x, dtype=float),
                               f"solve_ivp's steps fell to {span / 1000:.2g} s: at that rate "
                               f"the run needs over {IVP_MAX_STEPS:.0e} steps "
                               "(fismc.systems.paths.ivp.IVP_MAX_STEPS); the loop is "
                               "stiff or chattering there: try method='rk4', or "
                               "ivp_method='LSODA'")  # fmt: skip
                return 0.0
        return margin

    diverged.terminal, diverged.direction, diverged.at = True, -1, None
    return diverged


def _simulate_ivp(sys, ev, grid, x0, params, u_of, options, solve_ivp_kwargs=None):
    """python-control's ``input_output_response``, the inputs given on a fine grid.

    python-control interpolates an input array linearly; the inputs are handed
    over every ``dt``, so a callable input is followed to O(dt²). A
    sampled-data loop, which python-control cannot evaluate, is integrated
    with ``solve_ivp`` from one sampling instant to the next instead; a system
    without states has nothing to integrate: its outputs are evaluated on the grid.
    """
    if ev.period is not None:
        return _simulate_sampled_ivp(sys, ev, grid, x0, params, u_of, options)
    if sys.nstates == 0:
        rec = _Recorder(sys, params, options.bound)
        t = grid[0]
        try:
            for t in grid:
                u = u_of(t)
                rec.add(t, ev.outputs(t, x0, u), x0, u)
        except Exception as exc:
            raise rec.fail(t, exc) from exc
        return rec.response()
    n_fine = max(1, int(np.ceil((grid[-1] - grid[0]) / options.dt - 1e-9)))
    fine = np.linspace(grid[0], grid[-1], n_fine + 1)
    U = np.array([u_of(t) for t in fine]).T if sys.ninputs else 0.0
    kwargs = {"max_step": options.dt, "rtol": options.ivp_rtol, "atol": options.ivp_atol}
    kwargs.update(solve_ivp_kwargs or {})
    diverged = _divergence_event(options.bound, grid[-1])
    kwargs["events"] = [diverged, *np.atleast_1d(kwargs.get("events", []))]
    try:
        with owned_params(sys):  # python-control updates the params: fismc's keep their own
            resp = ct.input_output_response(sys, fine, U, x0, t_eval=grid, params=params,
                                            squeeze=False, solve_ivp_method=options.ivp_method,
                                            solve_ivp_kwargs=kwargs)  # fmt: skip
    except (RuntimeError, ValueError, ArithmeticError) as exc:  # e.g. an algebraic loop
        msg = f"simulation failed at t = {grid[0]:.4f} s: {type(exc).__name__}: {exc}"
        raise SimulationError(
            msg, grid[0], None, _response(sys, [], [], [], [], params, msg)
        ) from exc
    if diverged.at is not None:
        t, x, why = diverged.at
        label = None
        if why is None:
            i = int(np.flatnonzero(~(np.abs(x) <= options.bound))[0])
            label = sys.state_labels[i]
            msg = (f"simulation diverged at t = {t:.4f} s: state {label} = {x[i]:.3g} "
                   f"(bound {options.bound:g})")  # fmt: skip
        else:
            msg = f"simulation stalled at t = {t:.4f} s: {why}"
        raise SimulationError(msg, t, label, _labelled(sys, resp.time, resp.outputs, resp.states,
                                                       resp.inputs, params, msg))  # fmt: skip
    if not resp.success:
        t = float(resp.time[-1]) if np.size(resp.time) else grid[0]
        msg = f"simulation failed at t = {t:.4f} s: solve_ivp: {resp.message}"
        raise SimulationError(msg, t, None, _labelled(sys, resp.time, resp.outputs, resp.states,
                                                      resp.inputs, params, msg))  # fmt: skip
    return _labelled(sys, resp.time, resp.outputs, resp.states, resp.inputs, params)


def _simulate_sampled_ivp(sys, ev, grid, x0, params, u_of, options):
    """A sampled-data loop with ``solve_ivp`` from one sampling instant to the next."""
    from scipy.integrate import solve_ivp

    Ts, t0, t_end = ev.period, grid[0], grid[-1]
    eps = 1e-9 * Ts
    rec = _Recorder(sys, params, options.bound)
    x, k = x0.copy(), 0

    def f(s, y):
        return ev.evaluate(s, y, u_of(s))[0]

    try:
        while True:
            t = t0 + k * Ts
            u = u_of(t)
            after = ev.sample(t, x, u)  # holds the discrete outputs; x[k+1] of their states
            if np.any(np.abs(grid - t) <= eps):
                rec.add(t, ev.outputs(t, x, u), x, u)
            stop = min(t + Ts, t_end)
            if stop <= t + eps:
                break
            between = [s for s in grid if t + eps < s <= stop + eps and s < t + Ts - eps]
            sol = solve_ivp(f, (t, stop), after, t_eval=sorted({*between, stop}),
                            max_step=options.dt, rtol=options.ivp_rtol, atol=options.ivp_atol,
                            method=options.ivp_method)  # fmt: skip
            if not sol.success:
                raise RuntimeError(f"solve_ivp failed: {sol.message}")
            for i, s in enumerate(sol.t):
                if s in between:
                    rec.add(s, ev.outputs(s, sol.y[:, i], u_of(s)), sol.y[:, i], u_of(s))
            x = sol.y[:, -1]
            rec.check(stop, x)
            k += 1
    except SimulationError:
        raise
    except Exception as exc:
        raise rec.fail(t0 + k * Ts, exc) from exc
    return rec.response()

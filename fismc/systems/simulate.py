"""Fixed-step simulation of python-control systems, returning `TimeResponseData`.

The observer's ``sign`` and the fractional powers of the control laws make the
closed loop's right-hand side non-smooth; adaptive RK45 crawls through it.
`simulate` integrates with classical RK4 or explicit Euler at a fixed step
``dt`` and samples the outputs every ``t_out``; ``method="ivp"`` hands the same
system to python-control's ``input_output_response`` instead.
"""

from dataclasses import dataclass

import control as ct
import numpy as np

from ..blocks.parameters import check_params
from .evaluation import Evaluator
from .stepping import euler_step, rk4_step

__all__ = ["SolverOptions", "SimulationError", "simulate", "METHODS"]

METHODS = ("rk4", "euler", "ivp")


@dataclass(frozen=True)
class SolverOptions:
    """How to integrate.

    Attributes
    ----------
    method : {"rk4", "euler", "ivp"}
        Fixed-step RK4, fixed-step explicit Euler, or python-control's
        ``input_output_response`` (``scipy.integrate.solve_ivp``).
    dt : float
        Step of the fixed-step methods, s; ``t_out`` must be a multiple of it.
        With ``"ivp"`` it is the largest step ``solve_ivp`` may take.
    t_out : float
        Output sampling period, s (0.1 s, as the paper's metrics).
    bound : float
        A state whose magnitude exceeds this counts as diverged.
    ivp_method : str
        ``solve_ivp`` method for ``"ivp"``.
    """

    method: str = "rk4"
    dt: float = 0.05
    t_out: float = 0.1
    bound: float = 1e6
    ivp_method: str = "RK45"

    def __post_init__(self):
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {self.method!r}")
        if not self.dt > 0:
            raise ValueError(f"dt must be > 0, got {self.dt}")
        if not self.t_out > 0:
            raise ValueError(f"t_out must be > 0, got {self.t_out}")
        ratio = self.t_out / self.dt
        if self.method != "ivp" and abs(ratio - round(ratio)) > 1e-9 * ratio:
            raise ValueError(f"t_out = {self.t_out} must be a multiple of dt = {self.dt}")
        if not self.bound > 0:
            raise ValueError(f"bound must be > 0, got {self.bound}")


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
    """

    def __init__(self, message, time, signal, response):
        super().__init__(message)
        self.time, self.signal, self.response = time, signal, response


def _stack(rows, n, count):
    return np.asarray(rows, dtype=float).reshape(count, n).T


def _response(sys, times, outputs, states, inputs, params, message=None):
    n = len(times)
    return ct.TimeResponseData(
        np.asarray(times),
        _stack(outputs, sys.noutputs, n),
        _stack(states, sys.nstates, n),
        _stack(inputs, sys.ninputs, n),
        issiso=False,
        output_labels=sys.output_labels,
        state_labels=sys.state_labels,
        input_labels=sys.input_labels,
        sysname=sys.name,
        params=params,
        success=message is None,
        message=message,
    )


def _input_fn(sys, inputs):
    if inputs is None:
        zero = np.zeros(sys.ninputs)
        return lambda t: zero
    if callable(inputs):
        return lambda t: np.asarray(inputs(t), dtype=float).reshape(-1)
    const = np.asarray(inputs, dtype=float).reshape(-1)
    if const.shape != (sys.ninputs,):
        raise ValueError(f"inputs must have {sys.ninputs} values, got shape {const.shape}")
    return lambda t: const


def simulate(sys, T=None, x0=None, params=None, inputs=None, options=None, progress=None, **solver):
    """Simulate a system (or a `Case`) and return its `TimeResponseData`.

    Parameters
    ----------
    sys : control.InputOutputSystem or Case
        A python-control system, or a `case(n)` (which brings ``T`` and ``x0``).
    T : float
        Final time, s.
    x0 : array_like, optional
        Initial state (zeros by default).
    params : dict, optional
        Block parameter values to override (checked like the blocks' own).
    inputs : array_like or callable, optional
        External inputs, constant or ``u(t)``; zeros by default.
    options : SolverOptions, optional
    progress : callable, optional
        Called as ``progress(t, T)`` about every 1 % of the run.
    **solver
        `SolverOptions` fields, e.g. ``method="euler", dt=0.001``.

    Returns
    -------
    control.TimeResponseData
        Outputs, states and inputs at ``t = 0, t_out, ..., T`` (T rounded to a
        multiple of ``dt``; the final time is always kept).

    Raises
    ------
    SimulationError
        If a state becomes NaN/Inf or exceeds ``bound``, or a block fails; the
        partial response is on the exception.

    Examples
    --------
    >>> import control as ct
    >>> osc = ct.nlsys(lambda t, x, u, p: [x[1], -x[0]], None, states=2, outputs=2, inputs=0)
    >>> resp = simulate(osc, 3.14159265, x0=[1, 0], dt=0.001)
    >>> round(float(resp.outputs[0, -1]), 6)
    -1.0
    """
    if hasattr(sys, "system"):  # a Case
        T = sys.T if T is None else T
        x0 = sys.x0 if x0 is None else x0
        sys = sys.system
    if T is None or not T > 0:
        raise ValueError(f"T must be > 0, got {T}")
    if options is None:
        options = SolverOptions(**solver)
    elif solver:
        raise TypeError(f"give either options or solver keywords, not both: {sorted(solver)}")
    if params:
        check_params(params)
    x0 = np.zeros(sys.nstates) if x0 is None else np.asarray(x0, dtype=float).reshape(-1)
    if x0.shape != (sys.nstates,):
        raise ValueError(f"x0 must have {sys.nstates} entries, got shape {x0.shape}")
    u_of = _input_fn(sys, inputs)
    if options.method == "ivp":
        return _simulate_ivp(sys, T, x0, params, u_of, options)
    return _simulate_fixed(sys, T, x0, params, u_of, options, progress)


def _simulate_ivp(sys, T, x0, params, u_of, options):
    n = int(round(T / options.t_out))
    times = np.linspace(0.0, n * options.t_out, n + 1)
    U = np.array([u_of(t) for t in times]).T.reshape(sys.ninputs, -1)
    return ct.input_output_response(
        sys,
        times,
        U,
        x0,
        params=params,
        solve_ivp_method=options.ivp_method,
        solve_ivp_kwargs={"max_step": options.dt},
    )


def _simulate_fixed(sys, T, x0, params, u_of, options, progress):
    ev = Evaluator(sys, params, 0.0, x0)
    h = options.dt
    n_steps = int(round(T / h))
    every = int(round(options.t_out / h))
    report = max(1, n_steps // 100)
    step = rk4_step if options.method == "rk4" else euler_step

    def f(s, y):
        return ev.evaluate(s, y, u_of(s))[0]

    times, ys, xs, us = [], [], [], []
    x = x0.copy()
    k = 0
    try:
        for k in range(n_steps + 1):
            t = k * h
            sample = k % every == 0 or k == n_steps
            u = u_of(t)
            k1, y = ev.evaluate(t, x, u, with_outputs=sample)
            if sample:
                times.append(t)
                ys.append(y)
                xs.append(x.copy())
                us.append(u)
            if k == n_steps:
                break
            x = step(f, t, x, h, k1)
            bad = ~np.isfinite(x) | (np.abs(x) > options.bound)
            if bad.any():
                i = int(np.flatnonzero(bad)[0])
                label = sys.state_labels[i]
                msg = (
                    f"simulation diverged at t = {t + h:.4f} s: state {label} = {x[i]:.3g} "
                    f"(bound {options.bound:g})"
                )
                raise SimulationError(
                    msg, t + h, label, _response(sys, times, ys, xs, us, params, msg)
                )
            if progress is not None and k % report == 0:
                progress(t, T)
    except SimulationError:
        raise
    except Exception as exc:
        msg = f"simulation failed at t = {k * h:.4f} s: {type(exc).__name__}: {exc}"
        raise SimulationError(
            msg, k * h, None, _response(sys, times, ys, xs, us, params, msg)
        ) from exc
    if progress is not None:
        progress(T, T)
    return _response(sys, times, ys, xs, us, params)

"""Fixed-step simulation of python-control systems, returning `TimeResponseData`.

The observer's ``sign`` and the fractional powers of the control laws make the
closed loop's right-hand side non-smooth; adaptive RK45 crawls through it.
`simulate` integrates with classical RK4 or explicit Euler at a fixed step
``dt`` (cut short where an output time falls inside a step) and samples the outputs
every ``t_out`` or at the time points given; ``method="ivp"`` hands the same system
to python-control's ``input_output_response`` instead.

Which systems it takes, and how:

- continuous systems, any python-control ``NonlinearIOSystem``, ``StateSpace``
  or interconnection of them, with inputs constant, ``u(t)``, or an array over
  the time points (interpolated linearly, as python-control does);
- discrete-time systems step exactly at their own ``dt`` (whatever the method;
  ``dt = True`` steps every ``t_out``), their outputs held between samples;
- sampled-data loops (`fismc.systems.interconnect`: continuous blocks and
  discrete blocks of one sample period): at each sampling instant the discrete
  blocks read their inputs, their outputs are held until the next one
  (zero-order hold) and their states move to ``x[k+1]``; the continuous blocks
  are integrated in between, with the sample period a multiple of ``dt``.
"""

import collections
import contextlib
import math
from dataclasses import dataclass, replace
from fractions import Fraction

import control as ct
import numpy as np

from ..blocks.declaration import horizon, subsystems
from .evaluation import Evaluator, discrete, owned_params, shared_period
from .fused import FusedLoop, block_paths, fused_loop
from .hybrid import EventRun, VariableStepRun, event_blocks
from .partial import SegmentedLoop, partial_evaluator, segmented_loop
from .run_params import check_run_params
from .stepping import euler_step, rk4_step

__all__ = [
    "SolverOptions",
    "SimulationError",
    "simulate",
    "default_step",
    "METHODS",
    "MAX_STEPS",
    "MAX_RESPONSE_BYTES",
]

METHODS = ("rk4", "euler", "ivp")
#: The most integration (or sampling) steps one run may take: refused up front above it.
MAX_STEPS = 10**8
#: The most memory the recorded response may take (outputs, states, inputs), bytes.
MAX_RESPONSE_BYTES = 4 * 2**30


@dataclass(frozen=True)
class SolverOptions:
    """How to integrate.

    Attributes
    ----------
    method : {"rk4", "euler", "ivp"}
        Fixed-step RK4, fixed-step explicit Euler, or python-control's
        ``input_output_response`` (``scipy.integrate.solve_ivp``).
    dt : float
        Step of the fixed-step methods, s: steps of ``dt`` from the start, cut short
        where an output time (or the final time) falls between two. With ``"ivp"``
        it is the largest step ``solve_ivp`` may take. Where `simulate` is not given
        a ``dt``, a loop with discrete blocks (a sampled-data loop) runs at the
        largest step up to 0.05 s that divides their sample period and ``t_out``
        (`default_step`); the response's ``options`` says which.
    t_out : float
        Output sampling period, s (0.1 s, as the paper's metrics).
    bound : float
        A state whose magnitude exceeds this counts as diverged.
    ivp_method : str
        ``solve_ivp`` method for ``"ivp"``; "BDF" or "Radau" for a stiff model. A loop
        with FMU events takes one of `fismc.systems.hybrid.IVP_SOLVERS`, which finds
        their events on every accepted step.
    ivp_rtol, ivp_atol : float
        ``solve_ivp`` tolerances for ``"ivp"`` (scipy's own defaults, 1e-3 and
        1e-6, leave errors of order 1e-3).
    fused : bool or None
        Run a loop of fismc blocks compiled whole (`fismc.systems.fused`):
        None where it can (``"rk4"``, ``"euler"``), True to insist (an error
        says why a loop cannot be), False for the generic path. Both give the
        same numbers.

    Examples
    --------
    >>> opts = SolverOptions(method='euler', dt=0.01)
    >>> opts.t_out, opts.fused
    (0.1, None)
    """

    method: str = "rk4"
    dt: float = 0.05
    t_out: float = 0.1
    bound: float = 1e6
    ivp_method: str = "RK45"
    ivp_rtol: float = 1e-6
    ivp_atol: float = 1e-9
    fused: bool | None = None

    def __post_init__(self):
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {self.method!r}")
        if not self.dt > 0:
            raise ValueError(f"dt must be > 0, got {self.dt}")
        if not self.t_out > 0:
            raise ValueError(f"t_out must be > 0, got {self.t_out}")
        if not self.bound > 0:
            raise ValueError(f"bound must be > 0, got {self.bound}")
        for name in ("ivp_rtol", "ivp_atol"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if self.fused not in (None, True, False):
            raise ValueError(f"fused must be None, True or False, got {self.fused!r}")
        if self.fused and self.method == "ivp":
            raise ValueError('fused=True needs method "rk4" or "euler", not "ivp"')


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


def _input_fn(sys, inputs, timepts):
    """``u(t)`` from constant, callable or time-series inputs (python-control's forms)."""
    n = sys.ninputs
    if inputs is None:  # an imported FMU's start values (FmuSystem.u0), else zeros
        start = np.asarray(getattr(sys, "u0", np.zeros(n)), dtype=float).reshape(-1)
        zero = start if start.shape == (n,) else np.zeros(n)
        return lambda t: zero
    if callable(inputs):
        first = np.asarray(inputs(float(timepts[0])), dtype=float).reshape(-1)
        if first.shape != (n,):
            raise ValueError(f"inputs(t) must return {n} values, got shape {first.shape}")
        return lambda t: np.asarray(inputs(t), dtype=float).reshape(-1)
    per_input = isinstance(inputs, (list, tuple)) and len(inputs) == n > 1
    try:
        if per_input and any(np.ndim(e) for e in inputs):  # python-control's mixed lists:
            inputs = [np.broadcast_to(np.asarray(e, dtype=float), timepts.shape)  # one entry
                      if np.ndim(e) == 0 else e for e in inputs]  # per input  # fmt: skip
        arr = np.asarray(inputs, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(
            f"inputs must be constant, a callable u(t), an array of shape ({n}, "
            f"{timepts.size}) or a list of {n} entries, each constant or of {timepts.size} "
            f"values over the time points; got {inputs!r:.80}"
        ) from None
    if arr.ndim == 0 or arr.shape == (n,):
        const = np.broadcast_to(arr, (n,)).copy()
        return lambda t: const
    series = arr.reshape(1, -1) if (n == 1 and arr.ndim == 1) else arr
    if series.shape != (n, timepts.size):
        raise ValueError(
            f"inputs must be constant ({n} values), a callable u(t), or an array of shape "
            f"({n}, {timepts.size}) over the time points; got shape {arr.shape}"
        )

    def interpolated(t):  # python-control's input interpolation (linear, extrapolated)
        i = int(np.clip(np.searchsorted(timepts, t, side="left"), 1, timepts.size - 1))
        w = (t - timepts[i - 1]) / (timepts[i] - timepts[i - 1])
        return series[:, i - 1] * (1.0 - w) + series[:, i] * w

    return interpolated


def _output_times(T, options):
    """The output times: ``0, t_out, ..., T`` (T kept) from a final time, or the time points."""
    arr = np.asarray(T, dtype=float)
    if arr.ndim == 0:
        if not (np.isfinite(arr) and arr > 0):
            raise ValueError(f"timepts (T) must be a finite time > 0, got {T}")
        grid = options.t_out * np.arange(int(np.floor(float(arr) / options.t_out + 1e-9)) + 1)
        if float(arr) - grid[-1] > 1e-9 * options.t_out:
            grid = np.append(grid, float(arr))  # the final time is always kept
        return grid
    if arr.ndim != 1 or arr.size < 2 or not np.all(np.isfinite(arr)):
        raise ValueError("timepts must be a 1-D array of at least 2 finite times")
    if not np.all(np.diff(arr) > 0):
        raise ValueError("timepts must be increasing")
    return arr


def _on_steps(grid, h):
    """Samples per output period if the output times are ``t0 + k every h`` (the last one
    on a step ``t0 + n h``), as the fused stepper samples; None otherwise."""
    t0, span = grid[0], grid[-1] - grid[0]
    every = int(round((grid[1] - t0) / h))
    n = int(round(span / h))
    tol = 1e-9 * h
    if every < 1 or abs(n * h - span) > tol:
        return None
    lattice = t0 + every * h * np.arange(grid.size - 1)
    if np.abs(grid[:-1] - lattice).max() > tol or grid[-1] - lattice[-1] > every * h + tol:
        return None
    return every


def _check_work(sys, grid, options, runs=1):
    """Refuse, before any work, a run past a block's horizon or too large to finish
    (``runs`` of them, for a batch, whose responses are all kept)."""
    t0, t_end = grid[0], grid[-1]
    valid = horizon(sys)
    if t_end > valid + 1e-9:
        raise ValueError(
            f"T = {t_end:g} s is past the horizon of the system's reference, {valid:g} s: "
            f"build it for the whole run, e.g. case(n, T={t_end:g})"
        )
    period = sys.dt if discrete(sys) and sys.dt is not True else None
    step, what = (period, "sample period") if period else (options.dt, "dt")
    steps = (t_end - t0) / step + grid.size
    if steps > MAX_STEPS:
        raise ValueError(
            f"T = {t_end - t0:g} s at {what} = {step:g} s is {steps:.3g} steps; the limit is "
            f"{MAX_STEPS:.3g} (fismc.systems.simulate.MAX_STEPS)"
        )
    size = (grid.size + 1) * (sys.noutputs + sys.nstates + sys.ninputs) * 8 * runs
    if size > MAX_RESPONSE_BYTES:
        what = "response" if runs == 1 else f"{runs} responses"
        fewer = "" if runs == 1 else ", fewer runs per batch"
        raise ValueError(
            f"the {what} of {grid.size} samples over {t_end - t0:g} s would take "
            f"{size / 2**30:.3g} GiB; the limit is {MAX_RESPONSE_BYTES / 2**30:g} GiB "
            f"(fismc.systems.simulate.MAX_RESPONSE_BYTES; a larger t_out records fewer "
            f"samples{fewer})"
        )


def simulate(
    sys,
    timepts=None,
    inputs=None,
    initial_state=None,
    params=None,
    options=None,
    progress=None,
    *,
    return_x=None,
    squeeze=None,
    solve_ivp_kwargs=None,
    t_eval=None,
    **kwargs,
):
    """Simulate a system (or a `Case`) and return its `TimeResponseData`.

    The arguments are python-control's ``input_output_response(sys, timepts, inputs,
    initial_state, params)``, in its order and with its aliases (``T``, ``U``,
    ``X0``; fismc's ``x0`` too), so a positional call means what it means there.

    ====================  ============================  ===============================
    aspect                python-control                fismc
    ====================  ============================  ===============================
    integration           ``solve_ivp``, adaptive       fixed-step RK4 (or Euler) at
                                                        ``dt``; ``method="ivp"`` for
                                                        python-control's own
    ``timepts``           an array of times             evenly spaced times, or a final
                                                        time (outputs every ``t_out``)
    divergence            integrates on                 stops at ``|x| > bound``: a
                                                        `SimulationError` keeps the
                                                        response so far
    discrete blocks       at their own ``dt``           the same, outputs held between
                                                        samples (sampled-data loops)
    ``t_eval``            output times                  refused: give ``timepts``
    ``solve_ivp_kwargs``  to ``solve_ivp``              the same with ``method="ivp"``,
                                                        refused otherwise
    ====================  ============================  ===============================

    Parameters
    ----------
    sys : control.InputOutputSystem or Case
        A python-control system (a transfer function is converted with
        ``ct.ss``, as python-control converts it), or a `case(n)` (which brings
        ``T`` and ``x0``).
    timepts : float or array_like
        Evenly spaced time points, which set the start, the end and the output
        period; or a final time T, s, with outputs every ``t_out`` from 0.
        Aliases: ``T``.
    inputs : array_like or callable, optional
        External inputs: a constant (one value per input, or one for all), ``u(t)``,
        an array of shape (ninputs, number of time points) over the output times
        (or over ``timepts``), or a list of one entry per input, each a constant or
        an array over the time points; interpolated linearly in between as
        python-control does; zeros by default (an imported FMU block's start values,
        its ``u0``). Aliases: ``U``.
    initial_state : array_like or float, optional
        Initial state, one value per state or one for all (zeros by default).
        Aliases: ``X0``, ``x0``.
    params : dict, optional
        Parameter values to override. fismc blocks' values are checked
        against their rules; a name no block of an all-fismc system declares
        is refused; other systems' values go through as python-control's.
    options : SolverOptions, optional
    progress : callable, optional
        Called as ``progress(t, T)`` about every 1 % of the run.
    return_x : bool, optional
        Unpack the response as ``t, y, x`` (python-control's ``return_x``).
    squeeze : bool, optional
        python-control's ``squeeze`` of the response's signals (2-D by default).
    solve_ivp_kwargs : dict, optional
        Extra ``solve_ivp`` arguments, with ``method="ivp"`` only.
    t_eval : None
        Refused: give the output times as ``timepts``.
    **kwargs
        `SolverOptions` fields, e.g. ``method="euler", dt=0.001``, and the
        aliases above.

    Returns
    -------
    control.TimeResponseData
        Outputs (always 2-D), states and inputs at the time points, or at ``0, t_out,
        ..., T`` from a final time. The fixed-step methods take steps of ``dt`` and cut a
        step short where an output time falls inside it: T is kept exactly. Two
        attributes beyond python-control's: ``options``, the `SolverOptions` the run
        took (its ``dt`` where `default_step` chose it), and ``blocks``, how each block
        ran (`fismc.systems.fused.block_paths`: fused, traced, compiled or python).

    Raises
    ------
    ValueError
        For an argument that is not one of the above, or a value out of its range;
        the message names it.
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

    Positional arguments mean what they mean in python-control:

    >>> lag = ct.ss(-1, 1, 1, 0)
    >>> round(float(simulate(lag, [0, 0.5, 1.0], 1.0).outputs[0, -1]), 4)  # u = 1: 1 - e^-1
    0.6321

    A discrete system steps at its own ``dt``, whatever the solver's:

    >>> resp = simulate(ct.ss(0.5, 1, 1, 0, dt=0.1), 1.0, x0=[1], dt=1e-3, t_out=0.1)
    >>> float(resp.outputs[0, -1]) == 0.5**10
    True
    """
    timepts = _alias("timepts", timepts, kwargs, ("T",))
    inputs = _alias("inputs", inputs, kwargs, ("U",))
    initial_state = _alias("initial_state", initial_state, kwargs, ("X0", "x0"))
    if t_eval is not None:
        raise ValueError("t_eval is not supported: give the output times as timepts")
    _check_solver_keywords(kwargs)
    sys, T, x0, options, grid = _setup(sys, timepts, initial_state, options, kwargs)
    if solve_ivp_kwargs is not None and options.method != "ivp":
        raise ValueError(f'solve_ivp_kwargs go with method="ivp", not {options.method!r}')
    check_run_params(sys, params)
    x0 = _initial(sys, x0)
    t0, t_end, every = grid[0], grid[-1], _on_steps(grid, options.dt)
    inputs = _no_inputs(inputs)
    loop, ev = _fused(sys, options, inputs, every), None
    if loop is not None:
        # the Python blocks of a segmented loop read the run's params as python-control's
        segmented = isinstance(loop, SegmentedLoop)
        with Evaluator(sys, params) if segmented else contextlib.nullcontext():
            response = _simulate_fused(sys, loop, t0, t_end, every * options.dt, x0, params,
                                       options, progress)  # fmt: skip
    else:
        u_of = _input_fn(sys, inputs, np.asarray(T, dtype=float) if np.ndim(T) else grid)
        with _evaluator(sys, params, options) as ev:
            blocks = event_blocks(sys)
            if blocks:
                if solve_ivp_kwargs is not None:
                    raise ValueError("solve_ivp_kwargs do not apply to a loop with FMU events: "
                                     "give ivp_method, ivp_rtol and ivp_atol")  # fmt: skip
                response = _simulate_events(sys, ev, blocks, grid, x0, params, u_of, options,
                                            progress)  # fmt: skip
            elif discrete(sys):
                response = _simulate_discrete(sys, ev, grid, x0, params, u_of, options)
            elif options.method == "ivp":
                response = _simulate_ivp(sys, ev, grid, x0, params, u_of, options,
                                         solve_ivp_kwargs)  # fmt: skip
            else:
                response = _simulate_fixed(sys, ev, grid, x0, params, u_of, options, progress)
    if np.ndim(T) and response.time.size == grid.size:
        response.t = grid.copy()  # the time points asked, as python-control returns them
    if return_x is not None:
        response.return_x = bool(return_x)
    if squeeze is not None:
        response.squeeze = bool(squeeze)
    response.options = options  # the step taken, where simulate chose it
    compiled = getattr(loop, "compiled", True) if loop is not None else getattr(ev, "compiled", ())
    response.blocks = block_paths(sys, compiled)
    return response


#: python-control's keyword names that `simulate` has no use for, and what to do instead.
_UNSUPPORTED = {
    "return_states": "give return_x",
    "transpose": "transpose the arrays of the response",
    "ignore_errors": "a failed run raises SimulationError with the response so far on it",
    "solve_ivp_method": 'give method="ivp", ivp_method=...',
    "evaluation_times": "give the output times as timepts",
}


def _alias(name, value, kwargs, aliases):
    """The value of an argument given by its name or by one of its aliases, once."""
    given = [(name, value)] if value is not None else []
    given += [(alias, kwargs.pop(alias)) for alias in aliases if alias in kwargs]
    if len(given) > 1:
        raise ValueError(f"{' and '.join(n for n, _ in given)} are the same argument: give one")
    return given[0][1] if given else None


def _check_solver_keywords(kwargs):
    """A `ValueError` naming a keyword that is neither a `SolverOptions` field nor known."""
    fields = set(SolverOptions.__dataclass_fields__)
    for key in kwargs:
        if key in _UNSUPPORTED:
            raise ValueError(f"{key} is not supported by simulate: {_UNSUPPORTED[key]}")
        if key not in fields:
            raise ValueError(f"simulate has no argument {key!r}; the solver's are "
                             f"{', '.join(sorted(fields))}")  # fmt: skip


def _no_inputs(inputs):
    """None for inputs that are zero and constant (python-control's default 0), so that a
    loop of fismc blocks still runs fused; the inputs otherwise."""
    if inputs is None or callable(inputs):
        return inputs
    try:
        arr = np.asarray(inputs, dtype=float)
    except (TypeError, ValueError):
        return inputs  # a mixed list: `_input_fn` reads it
    return None if arr.ndim == 0 and arr == 0 else inputs


def _setup(sys, T, x0, options, solver, runs=1):
    """What `simulate` and `simulate_batch` share: the system, horizon, options and grid."""
    if hasattr(sys, "system"):  # a Case
        T = sys.T if T is None else T
        x0 = sys.x0 if x0 is None else x0
        sys = sys.system
    if isinstance(sys, ct.TransferFunction):
        sys = ct.ss(sys)  # as python-control simulates a transfer function
    if not isinstance(sys, ct.InputOutputSystem):
        raise ValueError(f"sys must be a python-control system or a case, got "
                         f"{type(sys).__name__}")  # fmt: skip
    if T is None:
        raise ValueError("timepts must be given: time points, or a final time > 0")
    if options is None:
        options = SolverOptions(**solver)
        if "dt" not in solver:
            options = replace(options, dt=default_step(sys, options))
    elif solver:
        raise ValueError(f"give either options or solver keywords, not both: {sorted(solver)}")
    grid = _output_times(T, options)
    _check_work(sys, grid, options, runs)
    return sys, T, x0, options, grid


def _initial(sys, x0):
    """``x0`` as a float vector of the system's states (zeros if None; a scalar for all)."""
    try:
        x0 = np.zeros(sys.nstates) if x0 is None else np.asarray(x0, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"initial_state must be numbers, got {x0!r}") from None
    if x0.ndim == 0:
        x0 = np.full(sys.nstates, float(x0))  # as python-control broadcasts it
    x0 = x0.reshape(-1)
    if x0.shape != (sys.nstates,):
        raise ValueError(f"initial_state (x0) must have {sys.nstates} entries, got shape "
                         f"{x0.shape}")  # fmt: skip
    bad = np.flatnonzero(~np.isfinite(x0))
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"initial_state (x0) must be finite: x0[{i}] (state "
                         f"{sys.state_labels[i]}) = {x0[i]}")  # fmt: skip
    return x0


def _steps(t0, t_end, t_out, h):
    """``(n_steps, every)``: steps of ``h`` to ``t_end``, and steps per output sample."""
    ratio = t_out / h
    if abs(ratio - round(ratio)) > 1e-9 * ratio:
        raise ValueError(f"the output period {t_out:g} s must be a multiple of dt = {h:g} s")
    return int(round((t_end - t0) / h)), int(round(ratio))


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


def _simulate_discrete(sys, ev, grid, x0, params, u_of, options):
    """A discrete-time system: ``x[k+1] = f(t_k, x[k], u(t_k))`` at its own period."""
    Ts = grid[1] - grid[0] if sys.dt is True else float(sys.dt)
    rec = _Recorder(sys, params, options.bound)
    x, k, t0 = x0.copy(), 0, grid[0]
    try:
        for t in grid:
            while t0 + (k + 1) * Ts <= t + 1e-9 * Ts:
                tk = t0 + k * Ts
                x = ev.evaluate(tk, x, u_of(tk))[0]
                k += 1
                rec.check(t0 + k * Ts, x)
            tk = t0 + k * Ts
            u = u_of(tk)
            rec.add(t, ev.outputs(tk, x, u), x, u)
    except SimulationError:
        raise
    except Exception as exc:
        raise rec.fail(t0 + k * Ts, exc) from exc
    return rec.response()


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
                               "(fismc.systems.simulate.IVP_MAX_STEPS); the loop is "
                               "stiff or chattering there: try method='rk4', or "
                               "ivp_method='LSODA'")  # fmt: skip
                return 0.0
        return margin

    diverged.terminal, diverged.direction, diverged.at = True, -1, None
    return diverged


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


def default_step(sys, options):
    """The step `simulate` takes where it is given no ``dt``: ``options.dt`` (0.05 s), or,
    for a continuous loop with discrete blocks, the largest step up to it that divides
    their sample period and the output period ``options.t_out``.

    Examples
    --------
    >>> import control as ct
    >>> from fismc.systems import interconnect
    >>> plant = ct.nlsys(lambda t, x, u, p: -x + u, None, states=1, inputs="u", outputs="y")
    >>> ctrl = ct.nlsys(None, lambda t, x, u, p: -u, inputs="y", outputs="u", dt=0.03)
    >>> loop = interconnect([plant, ctrl], inputs=0, outputs="y")
    >>> round(default_step(loop, SolverOptions()), 12)  # 0.01 divides 0.03 and 0.1
    0.01
    """
    if discrete(sys) or options.method == "ivp":
        return options.dt
    blocks = [s for s in subsystems(sys) if not isinstance(s, ct.InterconnectedSystem)]
    period = shared_period(blocks)
    if period is None or period is True:
        return options.dt
    a, b = (Fraction(v).limit_denominator(10**9) for v in (period, options.t_out))
    common = Fraction(math.gcd(a.numerator * b.denominator, b.numerator * a.denominator),
                      a.denominator * b.denominator)  # fmt: skip
    return float(common / math.ceil(common / Fraction(options.dt).limit_denominator(10**9)))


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
        run = VariableStepRun(ev, blocks, rec, u_of, options, IVP_MAX_STEPS)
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

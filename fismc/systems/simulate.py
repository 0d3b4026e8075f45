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

`simulate` checks its arguments, bounds the work and dispatches to one of the paths
of `fismc.systems.paths` (fused, fixed-step, ``solve_ivp``, discrete); the response
and `SimulationError` are `fismc.systems.response`'s, the options
`fismc.systems.options`'. At about 450 lines this module is the entry point alone:
most of it is `simulate`'s docstring, python-control's arguments point by point.
"""

import contextlib
import math
from dataclasses import replace
from fractions import Fraction

import control as ct
import numpy as np

from ..blocks.declaration import horizon, subsystems
from ._run_params import check_run_params
from .evaluation import Evaluator, discrete, shared_period
from .fused import block_paths
from .hybrid import event_blocks
from .options import METHODS, SolverOptions
from .partial import SegmentedLoop
from .paths.discrete import _simulate_discrete
from .paths.fixed import _evaluator, _simulate_events, _simulate_fixed
from .paths.fused import _fused, _simulate_fused
from .paths.ivp import _simulate_ivp
from .response import MAX_RESPONSE_BYTES, MAX_STEPS

__all__ = ["SolverOptions", "simulate", "default_step", "METHODS"]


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
            f"{MAX_STEPS:.3g} (fismc.systems.response.MAX_STEPS)"
        )
    size = (grid.size + 1) * (sys.noutputs + sys.nstates + sys.ninputs) * 8 * runs
    if size > MAX_RESPONSE_BYTES:
        what = "response" if runs == 1 else f"{runs} responses"
        fewer = "" if runs == 1 else ", fewer runs per batch"
        raise ValueError(
            f"the {what} of {grid.size} samples over {t_end - t0:g} s would take "
            f"{size / 2**30:.3g} GiB; the limit is {MAX_RESPONSE_BYTES / 2**30:g} GiB "
            f"(fismc.systems.response.MAX_RESPONSE_BYTES; a larger t_out records fewer "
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

"""Many runs of one loop, each with its own params and initial state, in compiled code."""

import os
from concurrent.futures import ThreadPoolExecutor, wait

import numpy as np

from ._run_params import check_run_params
from .cluster import check_scheduler, dask_map
from .fused import FusedLoop, block_paths, fused_loop
from .paths.fused import _fused_table, _simulate_fused
from .response import SimulationError
from .simulate import _initial, _on_steps, _setup, simulate

__all__ = ["simulate_batch", "BatchError", "BatchInterrupted"]


class BatchError(RuntimeError):
    """A run of a batch failed other than by diverging (e.g. out of memory); the batch
    stopped there.

    Parameters
    ----------
    message : str
    responses : list
        Each run's response, in the order of ``params``: the finished ones, and None
        for a run that failed or did not run.
    run : int
        The run that failed.

    Examples
    --------
    >>> exc = BatchError("run 1 of 2 failed: MemoryError", ["first", None], 1)
    >>> exc.run, exc.responses
    (1, ['first', None])
    """

    def __init__(self, message, responses, run):
        super().__init__(message)
        self.responses, self.run = responses, run


class BatchInterrupted(KeyboardInterrupt):
    """Ctrl-C during a batch, with the finished runs.

    Parameters
    ----------
    responses : list
        As `BatchError`'s: the finished runs, None for the others.

    Examples
    --------
    >>> str(BatchInterrupted(["first", None, None]))
    'interrupted after 1 of 3 runs'
    """

    def __init__(self, responses):
        super().__init__(f"interrupted after {sum(r is not None for r in responses)} of "
                         f"{len(responses)} runs")  # fmt: skip
        self.responses = responses


def simulate_batch(sys, T=None, params=None, x0=None, options=None, workers=None, progress=None,
                   scheduler="local", address=None, **solver):  # fmt: skip
    """Simulate ``sys`` once per parameter dict; the runs share one compiled loop.

    A loop that runs fused (`fismc.systems.fused`: fismc's blocks and blocks of yours
    that CasADi traces) runs each member in C, on ``workers`` threads at once (the
    compiled calls release the GIL, nothing is pickled); each member equals
    ``simulate(sys, T, params=p, x0=x)``. Any other system is simulated member by
    member with `simulate` (partly fused where it can be). With ``scheduler="dask"``
    the runs go to Dask workers in chunks, the system sent to each worker once
    (`fismc.systems.cluster`); the responses are those of the local run, bit for bit.

    Parameters
    ----------
    sys : control.InputOutputSystem or Case
    T : float or array_like, optional
        As for `simulate` (a `Case` brings its own).
    params : list of dict
        One dict of parameter values per run, e.g. ``{"delta": 0.15,
        "current_velocity": [0.2, 0, 0]}``; an empty dict runs the blocks' own.
    x0 : array_like, optional
        One initial state for all runs, or one per run (shape (runs, nstates)).
    options : SolverOptions, optional
    workers : int, optional
        Threads (the number of CPUs by default).
    progress : callable, optional
        Called as ``progress(done, total)`` after each run (each chunk, on Dask).
    scheduler : {"local", "dask"}
        This process, or Dask workers.
    address : str, optional
        A Dask scheduler (``tcp://HOST:PORT``); without one, the client already open in
        this process or a ``LocalCluster`` started for the batch.
    **solver
        `SolverOptions` fields.

    Returns
    -------
    list of control.TimeResponseData
        In the order of ``params``. A run that diverges or fails is kept as the
        response it computed until then, with ``success=False`` and its
        ``message``; the other runs go on.

    Raises
    ------
    BatchError
        If a run fails other than by diverging; it holds the finished runs.
    BatchInterrupted
        On Ctrl-C (a `KeyboardInterrupt`); it holds the finished runs.
    ValueError
        Before any run, if the responses of all runs would not fit in
        `fismc.systems.response.MAX_RESPONSE_BYTES`.

    Examples
    --------
    >>> from fismc.systems import case
    >>> runs = simulate_batch(case(5, T=2.0), params=[{"delta": 0.0}, {"delta": 0.2}])
    >>> [r.success for r in runs], runs[0].outputs.shape == runs[1].outputs.shape
    ([True, True], True)
    """
    if not isinstance(params, (list, tuple)) or not all(isinstance(p, dict) for p in params):
        raise TypeError("params must be a list of dicts, one per run")
    n = len(params)
    check_scheduler(scheduler, address)
    workers = (os.cpu_count() or 1) if workers is None else workers
    if isinstance(workers, bool) or not (isinstance(workers, int) and workers >= 1):
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    sys, T, x0, options, grid = _setup(sys, T, x0, options, solver, runs=n)
    t0, t_end, every = grid[0], grid[-1], _on_steps(grid, options.dt)
    for p in params:
        check_run_params(sys, p)
    starts = _starts(sys, x0, n)
    if scheduler == "dask":
        return _on_dask(sys, T, params, starts, options, address, progress)
    loop = fused_loop(sys) if options.method != "ivp" and options.fused is not False else None
    if every is None and isinstance(loop, FusedLoop):
        loop = "the output times are not on the steps of dt"
    if not isinstance(loop, FusedLoop):
        if options.fused:
            raise ValueError(f"fused=True, but {sys.name} cannot run fused: {loop}")
        return _each(
            n,
            progress,
            lambda k: simulate(sys, T, initial_state=starts[k], params=params[k], options=options),
        )
    t_out = every * options.dt
    table = _fused_table(sys, loop, t0, t_end, t_out, options)  # one, read by every run

    paths = block_paths(sys, True)

    def one(k):
        response = _simulate_fused(sys, loop, t0, t_end, t_out, starts[k], params[k], options,
                                   None, table)  # fmt: skip
        response.options, response.blocks = options, paths  # as `simulate` gives them
        return response

    with ThreadPoolExecutor(max_workers=workers) as pool:
        return _each(n, progress, one, pool)


def _on_dask(sys, T, params, starts, options, address, progress):
    """The runs in chunks on Dask workers (about 32 chunks), in the order of ``params``."""
    n = len(params)
    size = max(1, n // 32)
    chunks = [range(k, min(k + size, n)) for k in range(0, n, size)]
    out = [None] * n

    def arrived(i, responses):
        for k, response in zip(chunks[i], responses, strict=True):
            out[k] = response
        if progress is not None:
            progress(sum(r is not None for r in out), n)

    tasks = [(T, [params[k] for k in c], np.array([starts[k] for k in c]), options)
             for c in chunks]  # fmt: skip
    try:
        dask_map(_chunk_on_a_worker, tasks, address, shared=(sys,), on_result=arrived)
    except KeyboardInterrupt:
        raise BatchInterrupted(out) from None
    except Exception as exc:
        failed = next(k for k, r in enumerate(out) if r is None)
        raise BatchError(f"a chunk of runs on Dask failed: {type(exc).__name__}: {exc}", out,
                         failed) from exc  # fmt: skip
    return out


def _chunk_on_a_worker(sys, task):
    """One chunk of a batch, on one thread of a Dask worker."""
    T, params, starts, options = task
    return simulate_batch(sys, T, params=params, x0=starts, options=options, workers=1)


def _starts(sys, x0, n):
    """One initial state per run."""
    arr = None if x0 is None else np.asarray(x0, dtype=float)
    if arr is not None and arr.ndim == 2:
        if arr.shape[0] != n:
            raise ValueError(f"x0 has {arr.shape[0]} rows, but there are {n} runs")
        return [_initial(sys, row) for row in arr]
    start = _initial(sys, arr)
    return [start] * n


def _each(n, progress, run, pool=None):
    """``run(k)`` for every run, a diverged run kept as its partial response; any other
    failure, or Ctrl-C, stops the batch with the finished runs on the exception."""
    out = [None] * n

    def kept(k):
        try:
            return run(k)
        except SimulationError as exc:
            return exc.response

    futures = [pool.submit(kept, k) for k in range(n)] if pool is not None else None
    k = 0
    try:
        for k in range(n):
            out[k] = futures[k].result() if futures is not None else kept(k)
            if progress is not None:
                progress(k + 1, n)
    except KeyboardInterrupt:
        raise BatchInterrupted(_finished(out, futures)) from None
    except Exception as exc:
        raise BatchError(f"run {k} of {n} failed: {type(exc).__name__}: {exc}",
                         _finished(out, futures, failed=k), k) from exc  # fmt: skip
    return out


def _finished(out, futures, failed=None):
    """``out`` with every other run that has finished by now; the rest cancelled."""
    if futures is None:
        return out
    for f in futures:
        f.cancel()
    wait([f for f in futures if not f.cancelled()])  # the running ones end in C
    for k, f in enumerate(futures):
        if k != failed and out[k] is None and not f.cancelled() and f.exception() is None:
            out[k] = f.result()
    return out

"""Run the paper's cases and compute everything the report shows.

`run_cases` simulates the chosen cases (in parallel processes where there is
more than one core and more than one case) and returns a `CaseRun` per case:
the response, Table 3 metrics (eq. 19), engineering metrics and the Lyapunov
trace; `gap_hypotheses` tests explanations of the gap to the paper's Table 3.
The paper's claims are checked in `fismc.reproduction.claims`.
"""

import sys
import time
from dataclasses import dataclass

import numpy as np

from ..analysis.lyapunov import lyapunov_summary, lyapunov_trace
from ..analysis.measures import SETTLED
from ..analysis.metrics import (
    TABLE3_PERIOD,
    Table3Row,
    control_metrics,
    sample_indices,
    signal,
    table3_metrics,
)
from ..blocks import reference_block
from ..manipulator import Manipulator, paper_arm
from ..systems import CASES, CaseSpec, SolverOptions, case, simulate
from ..systems._workers import worker_pool

__all__ = [
    "CaseRun",
    "case_run",
    "run_case",
    "run_cases",
    "roundoff_runs",
    "gap_hypotheses",
]


@dataclass
class CaseRun:
    """One simulated case and its numbers.

    Parameters
    ----------
    number : int
    title : str
    response : control.TimeResponseData
    wall : float
        Wall time of the simulation, s.
    table3 : Table3Row
        Eq. (19).
    control : ControlMetrics
    trace, summary : LyapunovTrace, LyapunovSummary or None
        The controller's Lyapunov function along the run, where its proof has one.
    roundoff : tuple of CaseRun
        The same case from starts moved by round-off (`roundoff_runs`): the envelope
        within which a comparison of two cases is a tie (`fismc.reproduction.claims`).

    Examples
    --------
    >>> run = run_case(5, T=1.0)
    >>> isinstance(run, CaseRun), run.number, run.table3.E_t > 0
    (True, 5, True)
    """

    number: int
    title: str
    response: object
    wall: float
    table3: Table3Row
    control: object
    trace: object
    summary: object
    roundoff: tuple = ()


def _progress_printer(number):
    last = [-1]

    def show(t, T):
        pct = int(100 * t / T)
        if pct >= last[0] + 10 or pct == 100:
            last[0] = pct
            print(f"  case {number}: {pct:3d} % (t = {t:5.1f} s)", file=sys.stderr, flush=True)

    return show


def case_run(number, response, wall=float("nan")):
    """A `CaseRun` of case ``number`` (or a `CaseSpec`) from its response.

    Its metrics, and the Lyapunov trace of the controller's proof where it has one.

    Parameters
    ----------
    number : int or CaseSpec
    response : control.TimeResponseData
    wall : float
        Wall time of the simulation, s.

    Returns
    -------
    CaseRun

    Examples
    --------
    >>> from fismc.systems import case, simulate
    >>> run = case_run(5, simulate(case(5, T=1.0)))
    >>> run.title
    'Case 5: FISMC with DO, delta = 0.1, disturbance set B'
    """
    spec = number if isinstance(number, CaseSpec) else CASES[number]
    trace = summary = None
    if spec.controller.lyapunov is not None:
        Kw = spec.gains.get("Kw")
        m = signal(response, "theta").shape[0]
        Kw = None if Kw is None else np.broadcast_to(np.asarray(Kw, dtype=float), (m,))
        trace = lyapunov_trace(response, spec.controller.lyapunov, Kw=Kw)
        summary = lyapunov_summary(trace)
    n = int(round(response.time[-1] / 0.1))  # eq. (19) samples every 0.1 s
    return CaseRun(
        spec.number,
        spec.title,
        response,
        wall,
        table3_metrics(response, n=n),
        control_metrics(response),
        trace,
        summary,
    )


#: Size of the round-off moves of a start (every state by this times N(0, 1)), and the
#: seed of their draws: benchmarks/roundoff.py's method.
ROUNDOFF_SIZE, ROUNDOFF_SEED = 1e-14, 14


def roundoff_runs(c, options, draws, size=ROUNDOFF_SIZE, seed=ROUNDOFF_SEED):
    """``draws`` responses of case ``c`` from its start moved by ``size`` x N(0, 1) in
    every state (seeded): how far round-off alone moves the run.

    A change of the arithmetic (another association of a sum, another compiler) moves a
    loop by as much as such a start; the cases with an observer start with its error at
    zero, where the sign terms of eq. (8) take the sign of round-off.

    Parameters
    ----------
    c : Case
    options : SolverOptions or None
    draws : int
    size : float
    seed : int

    Returns
    -------
    list of control.TimeResponseData

    Examples
    --------
    >>> c = case(2, T=1.0)
    >>> moved = roundoff_runs(c, None, draws=2)
    >>> base = simulate(c).states[:, -1]
    >>> [bool(0 < abs(r.states[:, -1] - base).max() < 1e-9) for r in moved]
    [True, True]
    """
    rng = np.random.default_rng(seed)
    x0 = np.asarray(c.x0, dtype=float)
    return [simulate(c, options=options, x0=x0 + size * rng.standard_normal(x0.size))
            for _ in range(draws)]  # fmt: skip


def run_case(number, options=None, T=300.0, show_progress=False, reference=None, roundoff=0):
    """Simulate case ``number`` and compute its metrics and Lyapunov trace.

    Parameters
    ----------
    number : int
    options : SolverOptions, optional
    T : float
        Horizon, s.
    show_progress : bool
        Print the progress on stderr.
    reference : control.NonlinearIOSystem, optional
        The paper's reference block to share (see `fismc.systems.case`).
    roundoff : int
        Runs from starts moved by round-off to attach (`roundoff_runs`).

    Returns
    -------
    CaseRun

    Examples
    --------
    >>> run = run_case(3, T=1.0, roundoff=2)
    >>> run.number, run.trace is None, len(run.roundoff)  # DO-PD has no Lyapunov function
    (3, True, 2)
    """
    _check_horizon(T)
    c = case(number, T=T, reference=reference)
    options = SolverOptions() if options is None else options
    start = time.perf_counter()
    progress = _progress_printer(number) if show_progress else None
    response = simulate(c, options=options, progress=progress)
    run = case_run(number, response, time.perf_counter() - start)
    run.roundoff = tuple(case_run(number, r) for r in roundoff_runs(c, options, roundoff))
    return run


def _run(args):
    return run_case(*args)


def _check_horizon(T):
    """Refuse, before any run, a horizon shorter than one sample period of eq. (19)."""
    if not T >= TABLE3_PERIOD:
        raise ValueError(f"T must be at least one sample period of Table 3's metrics "
                         f"({TABLE3_PERIOD:g} s), got {T:g} s")  # fmt: skip


def run_cases(
    numbers, options=None, T=300.0, jobs=None, show_progress=True, on_done=None, roundoff=0
):
    """Run several cases, one after the other, or in up to ``jobs`` processes.

    A case on the fused path takes a fraction of a second in this process; processes
    pay off for the solvers that run in Python (``method="ivp"``).

    Parameters
    ----------
    numbers : list of int
    options : SolverOptions, optional
    T : float
        Horizon of each, s.
    jobs : int, optional
        Processes (default 1: in this process; at most one per case).
    show_progress : bool
        Print the progress on stderr.
    on_done : callable, optional
        ``on_done(run)`` with each `CaseRun` as it finishes, in the order of
        ``numbers`` (e.g. to draw its figures while the next case runs).
    roundoff : int
        Runs of each case from starts moved by round-off (`roundoff_runs`), for the
        claims' ties.

    Returns
    -------
    dict
        case number -> `CaseRun`, in the order of ``numbers``.

    Examples
    --------
    >>> runs = run_cases([3, 5], T=1.0, show_progress=False)
    >>> sorted(runs)
    [3, 5]
    """
    for n in numbers:
        if n not in CASES:
            raise ValueError(f"case numbers must be in {sorted(CASES)}, got {n}")
    _check_horizon(T)
    jobs = min(len(numbers), jobs or 1)
    args = [(n, options, T, show_progress, None, roundoff) for n in numbers]
    done = on_done or (lambda run: None)
    runs = {}
    if jobs <= 1:  # one reference for all: tabulated once
        shared = reference_block(Manipulator(paper_arm()), horizon=T)
        for a in args:
            runs[a[0]] = run = run_case(*a[:4], reference=shared, roundoff=roundoff)
            done(run)
    else:
        with worker_pool(jobs) as pool:
            for run in pool.map(_run, args):
                runs[run.number] = run
                done(run)
    return runs


def gap_hypotheses(runs):
    """Test explanations of the paper's near-constant E_x, E_z (conventions §6) on our runs.

    Returns rows ``(hypothesis, case, E_x, E_y, E_z, E_t)`` computed from the
    recorded responses:

    - ours as run;
    - the transient excluded (``t >= 20 s``): how much of E is the start;
    - the error taken against the target one sample (0.1 s) late, as a
      Simulink model comparing ``p(t)`` with a delayed ``p_d`` would: a lag of
      the moving target alone gives E_x, E_y of order 0.01 m, for any controller.

    Parameters
    ----------
    runs : dict
        case number -> `CaseRun`.

    Returns
    -------
    list of tuple

    Examples
    --------
    >>> rows = gap_hypotheses({5: run_case(5, T=30.0)})
    >>> rows[0][:2]
    ('as run', 5)
    """
    rows = []
    for n, run in runs.items():
        r = run.response
        p, p_d = signal(r, "p"), signal(r, "p_d")
        idx = sample_indices(r.time, int(round(r.time[-1] / 0.1)))
        full = np.sqrt(np.mean((p - p_d)[:, idx] ** 2, axis=1))
        late = idx[r.time[idx] >= SETTLED]
        step = int(round(0.1 / (r.time[1] - r.time[0])))
        lagged_target = p_d[:, np.maximum(idx - step, 0)]  # held at p_d(0) for t < 0.1 s
        lagged = np.sqrt(np.mean((p[:, idx] - lagged_target) ** 2, axis=1))
        hypotheses = [("as run", full)]
        if late.size:  # a run shorter than SETTLED has no such samples
            settled = np.sqrt(np.mean((p - p_d)[:, late] ** 2, axis=1))
            hypotheses.append((f"t >= {SETTLED:g} s only", settled))
        hypotheses.append(("target lagged by 0.1 s", lagged))
        for name, E in hypotheses:
            rows.append((name, n, *E, float(np.linalg.norm(E))))
    return rows

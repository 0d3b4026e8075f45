"""Run the paper's cases and compute everything the report shows.

`run_cases` simulates the chosen cases (in parallel processes where there is
more than one core and more than one case) and returns a `CaseRun` per case:
the response, Table 3 metrics (eq. 19), engineering metrics and the Lyapunov
trace. `claims` checks the paper's claims (SPEC §6) on those numbers.
"""

import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

from ..blocks.disturbance import jump_times
from ..systems import CASES, SolverOptions, case, case_title, controller_gains, simulate
from .lyapunov import lyapunov_summary, lyapunov_trace
from .metrics import Table3Row, control_metrics, sample_indices, signal, table3_metrics

__all__ = [
    "PAPER_TABLE3",
    "CaseRun",
    "case_run",
    "run_case",
    "run_cases",
    "claims",
    "Claim",
    "gap_hypotheses",
]

#: Table 3 of the paper (SPEC §6): metres, E_d in rad/s² (SPEC §2).
PAPER_TABLE3 = {
    1: Table3Row(0.0123, 0.0068, 0.0236, 0.0275, 0.0079),
    2: Table3Row(0.0124, 0.0069, 0.0237, 0.0276, None),
    3: Table3Row(0.0124, 0.0141, 0.0227, 0.0295, 0.5815),
    4: Table3Row(0.0129, 0.0102, 0.0251, 0.0300, 0.0974),
    5: Table3Row(0.0123, 0.0069, 0.0231, 0.0270, 0.0949),
}

#: Which Lyapunov function each controller's proof uses.
LYAPUNOV = {"fismc": "fismc", "pid_smc": "pid_smc", "pd": None}

#: "Small" for an estimation error: an order of magnitude below what it estimates.
SMALL = 0.1

#: Position errors count as "steady" from this time on, and from 10 s after a jump of d_tau.
SETTLED = 20.0
AFTER_JUMP = 10.0


def steady_mask(number, time):
    """Samples of case ``number`` that count as steady state (see `SETTLED`)."""
    keep = time >= SETTLED
    for jump in jump_times(CASES[number][3], time[-1]):
        keep &= ~((time >= jump) & (time < jump + AFTER_JUMP))
    return keep


@dataclass
class CaseRun:
    """One simulated case and its numbers."""

    number: int
    title: str
    response: object
    wall: float
    table3: Table3Row
    control: object
    trace: object
    summary: object


def _progress_printer(number):
    last = [-1]

    def show(t, T):
        pct = int(100 * t / T)
        if pct >= last[0] + 10 or pct == 100:
            last[0] = pct
            print(f"  case {number}: {pct:3d} % (t = {t:5.1f} s)", file=sys.stderr, flush=True)

    return show


def case_run(number, response, wall=float("nan")):
    """A `CaseRun` of case ``number`` from its response: metrics and Lyapunov trace."""
    kind = CASES[number][0]
    trace = summary = None
    if LYAPUNOV[kind] is not None:
        Kw = controller_gains(number).get("Kw")
        trace = lyapunov_trace(response, LYAPUNOV[kind], Kw=None if Kw is None else np.full(6, Kw))
        summary = lyapunov_summary(trace)
    n = int(round(response.time[-1] / 0.1))  # eq. (19) samples every 0.1 s
    return CaseRun(
        number,
        case_title(number),
        response,
        wall,
        table3_metrics(response, n=n),
        control_metrics(response),
        trace,
        summary,
    )


def run_case(number, options=None, T=300.0, show_progress=False):
    """Simulate case ``number`` and compute its metrics and Lyapunov trace."""
    c = case(number, T=T)
    start = time.perf_counter()
    progress = _progress_printer(number) if show_progress else None
    response = simulate(
        c, options=SolverOptions() if options is None else options, progress=progress
    )
    return case_run(number, response, time.perf_counter() - start)


def _run(args):
    return run_case(*args)


def run_cases(numbers, options=None, T=300.0, jobs=None, show_progress=True):
    """Run several cases, in up to ``jobs`` processes (default: the number of cores).

    Returns
    -------
    dict
        case number -> `CaseRun`, in the order of ``numbers``.
    """
    for n in numbers:
        if n not in CASES:
            raise ValueError(f"case numbers must be in {sorted(CASES)}, got {n}")
    jobs = min(len(numbers), jobs or os.cpu_count() or 1)
    args = [(n, options, T, show_progress) for n in numbers]
    if jobs <= 1:
        runs = [_run(a) for a in args]
    else:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            runs = list(pool.map(_run, args))
    return {r.number: r for r in runs}


@dataclass(frozen=True)
class Claim:
    """One of the paper's claims and whether our runs reproduce it."""

    text: str
    status: str  # "holds", "does not hold", "not checked"
    evidence: str


def _steady_error(run):
    r = run.response
    e = signal(r, "p") - signal(r, "p_d")
    return np.abs(e[:, steady_mask(run.number, r.time)]).max()


def _paper(keys, numbers, sep=", "):
    """The paper's Table 3 values, e.g. ``_paper(("E_t",), (5, 3))`` -> "0.027, 0.0295"."""
    return sep.join(f"{getattr(PAPER_TABLE3[n], k):g}" for n in numbers for k in keys)


def claims(runs):
    """The paper's claims of SPEC §6, each checked on ``runs`` (a dict of `CaseRun`)."""

    def have(*numbers):
        return all(n in runs for n in numbers)

    def verdict(ok):
        return "holds" if ok else "does not hold"

    def et(n):
        return runs[n].table3.E_t

    out = []
    text = "Case 5 has a lower E_t than cases 3 and 4 (about 0.003 m lower)"
    if have(3, 4, 5):
        ok = et(5) < et(3) and et(5) < et(4)
        out.append(
            Claim(
                text,
                verdict(ok),
                f"E_t = {et(5):.5f} m (case 5), {et(3):.5f} m "
                f"(case 3), {et(4):.5f} m (case 4); paper " + _paper(("E_t",), (5, 3, 4)),
            )
        )
    else:
        out.append(Claim(text, "not checked", "needs cases 3, 4 and 5"))

    text = "E_d of case 3 is the largest of cases 3-5"
    if have(3, 4, 5):
        ed = {n: runs[n].table3.E_d for n in (3, 4, 5)}
        ok = ed[3] > ed[4] and ed[3] > ed[5]
        out.append(
            Claim(
                text,
                verdict(ok),
                f"E_d = {ed[3]:.4f}, {ed[4]:.4f}, {ed[5]:.4f} "
                "rad/s² (cases 3, 4, 5); paper " + _paper(("E_d",), (3, 4, 5)),
            )
        )
    else:
        out.append(Claim(text, "not checked", "needs cases 3, 4 and 5"))

    text = (
        f"E_d of case 1 is small (here: an order of magnitude below the disturbance it "
        f"estimates, E_d < {SMALL:.0%} of the RMS of d)"
    )
    if not have(1):
        out.append(Claim(text, "not checked", "needs case 1"))
    else:
        r = runs[1].response
        idx = sample_indices(r.time, int(round(r.time[-1] / 0.1)))
        rms_d = float(np.sqrt(np.sum(signal(r, "d")[:, idx] ** 2) / idx.size))
        ed, ed_paper = runs[1].table3.E_d, PAPER_TABLE3[1].E_d
        if rms_d == 0.0:
            out.append(Claim(text, "not checked", "d = 0 over the whole run"))
        else:
            out.append(
                Claim(
                    text,
                    verdict(ed < SMALL * rms_d),
                    f"E_d = {ed:.4f} rad/s², RMS of d = {rms_d:.4f} rad/s² (ratio "
                    f"{ed / rms_d:.1%}); paper {ed_paper} ({ed_paper / rms_d:.1%} of our RMS "
                    "of d, the same disturbance set A)",
                )
            )

    text = "Case 2's errors (no DO) are no smaller than case 1's"
    if have(1, 2):
        t1, t2 = runs[1].table3, runs[2].table3
        ok = t2.E_t >= t1.E_t
        out.append(
            Claim(
                text,
                verdict(ok),
                f"E_t = {t2.E_t:.5f} m (case 2) vs {t1.E_t:.5f} m (case 1); paper "
                + _paper(("E_t",), (2, 1), " vs "),
            )
        )
    else:
        out.append(Claim(text, "not checked", "needs cases 1 and 2"))

    text = (
        f"Steady-state position errors stay within about ±0.01 m (here: every axis, from "
        f"t = {SETTLED:g} s, except 10 s after each jump of d_tau)"
    )
    worst = {n: _steady_error(run) for n, run in runs.items()}
    ok = all(v <= 0.01 for v in worst.values())
    out.append(
        Claim(
            text, verdict(ok), ", ".join(f"case {n}: {1000 * v:.2f} mm" for n, v in worst.items())
        )
    )
    return out


def gap_hypotheses(runs):
    """Test explanations of the paper's near-constant E_x, E_z (SPEC §6) on our runs.

    Returns rows ``(hypothesis, case, E_x, E_y, E_z, E_t)`` computed from the
    recorded responses:

    - ours as run;
    - the transient excluded (``t >= 20 s``): how much of E is the start;
    - the error taken against the target one sample (0.1 s) late, as a
      Simulink model comparing ``p(t)`` with a delayed ``p_d`` would: a lag of
      the moving target alone gives E_x, E_y of order 0.01 m, for any controller.
    """
    rows = []
    for n, run in runs.items():
        r = run.response
        p, p_d = signal(r, "p"), signal(r, "p_d")
        idx = sample_indices(r.time, int(round(r.time[-1] / 0.1)))
        full = np.sqrt(np.mean((p - p_d)[:, idx] ** 2, axis=1))
        late = idx[r.time[idx] >= SETTLED]
        settled = np.sqrt(np.mean((p - p_d)[:, late] ** 2, axis=1))
        step = int(round(0.1 / (r.time[1] - r.time[0])))
        lagged_target = p_d[:, np.maximum(idx - step, 0)]  # held at p_d(0) for t < 0.1 s
        lagged = np.sqrt(np.mean((p[:, idx] - lagged_target) ** 2, axis=1))
        for name, E in (
            ("as run", full),
            (f"t >= {SETTLED:g} s only", settled),
            ("target lagged by 0.1 s", lagged),
        ):
            rows.append((name, n, *E, float(np.linalg.norm(E))))
    return rows

"""Monte Carlo robustness study: one case over many drawn plants, currents and starts.

Each run ``k`` draws its inputs from its own generator, ``default_rng([seed, k])``, so a
run's inputs, and the whole ``results.csv``, depend only on the seed: not on the order
the runs finish in, the chunking, the scheduler or the number of workers. Runs go to
`fismc.systems.simulate_batch` in chunks, in this process (``"local"``) or on Dask
distributed workers (``"dask"``, a ``LocalCluster`` or the cluster at ``address``).
"""

import csv
import functools
import math
from dataclasses import dataclass, field

import numpy as np

from ..analysis.metrics import control_metrics, table3_metrics
from ..systems import JOINT_ERROR_UNIT, BatchInterrupted, offset_start, simulate_batch
from ..systems import case as make_case
from ..systems.cluster import check_scheduler, dask_map

__all__ = [
    "MonteCarloResult",
    "montecarlo",
    "draw",
    "quantiles",
    "rerun_command",
    "write_study",
    "COLUMNS",
]

#: The columns of ``results.csv``, in order.
#: The most runs one study takes: its rows are kept in memory, about 1 kB each.
MAX_RUNS = 10**6
COLUMNS = ("run", "delta", "current_speed", "current_heading", "amplitude", "initial_error",
           "E_x", "E_y", "E_z", "E_t", "E_d", "peak_error", "settling_time", "peak_torque",
           "success")  # fmt: skip


def _range(name, value):
    lo, hi = (float(v) for v in value)
    if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
        raise ValueError(f"{name} must be a range LO,HI with LO <= HI, got {value!r}")
    return lo, hi


def draw(k, seed, delta, current, amplitude, initial_error, m=6):
    """The drawn inputs of run ``k``: params for `simulate_batch` and the joint-angle offset.

    The current's speed is uniform in ``current`` (m/s), its heading uniform in the
    horizontal plane, its acceleration a tenth of its speed along it (the paper's
    ratio); the start's joint angles are offset uniformly by up to
    ``initial_error * 0.05`` rad.

    Parameters
    ----------
    k, seed : int
    delta, current, amplitude : (float, float)
    initial_error : float
    m : int

    Returns
    -------
    row : dict
        The drawn values (the first columns of ``results.csv``).
    params : dict
    offset : ndarray, shape (m,)

    Examples
    --------
    >>> row, params, offset = draw(3, 7, (0.0, 0.2), (0.0, 0.2), (1.0, 1.0), 0.0)
    >>> row["run"], 0.0 <= row["delta"] <= 0.2, params["amplitude"], float(abs(offset).max())
    (3, True, 1.0, 0.0)
    """
    rng = np.random.default_rng([seed, k])
    d = rng.uniform(*delta)
    speed, heading = rng.uniform(*current), rng.uniform(0.0, 2 * np.pi)
    scale = rng.uniform(*amplitude)
    offset = initial_error * JOINT_ERROR_UNIT * rng.uniform(-1.0, 1.0, m)
    direction = np.array([np.cos(heading), np.sin(heading), 0.0])
    params = {"delta": d, "current_velocity": (speed * direction).tolist(),
              "current_acceleration": (0.1 * speed * direction).tolist(),
              "amplitude": scale}  # fmt: skip
    row = {"run": k, "delta": d, "current_speed": speed, "current_heading": heading,
           "amplitude": scale, "initial_error": float(np.abs(offset).max())}  # fmt: skip
    return row, params, offset


@functools.lru_cache(maxsize=4)
def _case(number, horizon):
    """One case per process and horizon: its reference is tabulated once for all chunks."""
    return make_case(number, T=horizon)


def _run_chunk(number, horizon, indices, seed, ranges, initial_error, workers=None):
    """Runs ``indices`` of the study: their rows with the metrics (a Dask task, too, on one
    thread: the cluster's workers are the parallelism there)."""
    c = _case(number, horizon)
    drawn = [draw(k, seed, *ranges, initial_error, m=6) for k in indices]
    starts = np.array([offset_start(c, offset) for _, _, offset in drawn])
    try:
        runs = simulate_batch(c, params=[p for _, p, _ in drawn], x0=starts, workers=workers)
    except BatchInterrupted as exc:
        raise _Interrupted(_rows(drawn, exc.responses)) from None
    return _rows(drawn, runs)


class _Interrupted(KeyboardInterrupt):
    """Ctrl-C in a chunk, with the rows of its finished runs."""

    def __init__(self, rows):
        super().__init__()
        self.rows = rows


def _rows(drawn, responses):
    """The rows of the finished runs (a response of None did not finish)."""
    rows = []
    for (row, _, _), response in zip(drawn, responses, strict=True):
        if response is None:
            continue
        row = dict(row)
        if response.success:
            t3, cm = table3_metrics(response), control_metrics(response)
            row.update(t3.as_dict(), peak_error=cm.peak_error, settling_time=cm.settling_time,
                       peak_torque=float(cm.torque_peak.max()), success=True)  # fmt: skip
        else:
            row.update({k: math.nan for k in COLUMNS[6:-1]}, success=False)
        rows.append(row)
    return rows


@dataclass(frozen=True)
class MonteCarloResult:
    """The rows of a study, one per run, sorted by run index.

    Attributes
    ----------
    rows : list of dict
        The `COLUMNS` of each run.
    settings : dict
        What was drawn from, the case, the horizon and the seed.
    interrupted : bool
        Whether the study was stopped before its last run (the rows are the finished ones).

    Examples
    --------
    >>> result = montecarlo(2, horizon=1.0, seed=2)
    >>> result.worst()["run"] in (0, 1), result.column("E_t").shape, result.interrupted
    (True, (2,), False)
    """

    rows: list
    settings: dict = field(default_factory=dict)
    interrupted: bool = False

    def column(self, name):
        """One column as a float array."""
        return np.array([float(r[name]) for r in self.rows])

    def worst(self):
        """The row of the largest ``E_t`` (failed runs first)."""
        failed = [r for r in self.rows if not r["success"]]
        return failed[0] if failed else max(self.rows, key=lambda r: r["E_t"])

    def write_csv(self, path):
        """``results.csv``: a header and a row per run, fixed formatting (byte-identical)."""
        with open(path, "w", newline="") as f:
            out = csv.writer(f, lineterminator="\n")
            out.writerow(COLUMNS)
            for r in self.rows:
                out.writerow([r[c] if c in ("run", "success") else f"{float(r[c]):.10g}"
                              for c in COLUMNS])  # fmt: skip


def montecarlo(runs, horizon=60.0, case=5, delta=(0.0, 0.2), current=(0.0, 0.2),
               amplitude=(1.0, 1.0), initial_error=0.0, seed=0, scheduler="local", address=None,
               chunk=50, progress=None, only=None):  # fmt: skip
    """Run case ``case`` ``runs`` times with drawn δ, current, disturbance scale and start.

    Parameters
    ----------
    runs : int
        Number of runs, 1 to `MAX_RUNS`.
    horizon : float
        Of each run, s.
    case : int
        One of the paper's cases.
    delta, current, amplitude : (float, float)
        Ranges of the plant's uncertainty, the current's speed (m/s) and the
        disturbance scale (1: the paper's).
    initial_error : float
        Scale of the start's joint-angle offsets (0: the paper's start, 1: up to 0.05 rad).
    seed : int
    scheduler : {"local", "dask"}
        This process, or Dask distributed workers.
    address : str, optional
        A Dask scheduler (``tcp://HOST:PORT``); a ``LocalCluster`` is started without one.
    chunk : int
        Runs per `simulate_batch` call (per Dask task).
    progress : callable, optional
        ``progress(done, runs)`` after each chunk.
    only : list of int, optional
        Run just these indices (their draws are those of the full study).

    Returns
    -------
    MonteCarloResult
        Ctrl-C stops it cleanly: the result holds the finished runs and says so.

    Examples
    --------
    >>> result = montecarlo(3, horizon=2.0, seed=1)
    >>> [r["run"] for r in result.rows], all(r["success"] for r in result.rows)
    ([0, 1, 2], True)
    """
    if isinstance(runs, bool) or not (isinstance(runs, int) and 1 <= runs <= MAX_RUNS):
        raise ValueError(f"runs must be an integer in [1, {MAX_RUNS:,}] (MAX_RUNS: the rows "
                         f"are kept in memory, about 1 kB each), got {runs!r}")  # fmt: skip
    if not (math.isfinite(horizon) and horizon > 0):
        raise ValueError(f"horizon must be a finite time > 0 in s, got {horizon!r}")
    check_scheduler(scheduler, address)
    if not (math.isfinite(initial_error) and initial_error >= 0):
        raise ValueError(f"initial_error must be >= 0, got {initial_error!r}")
    ranges = (_range("delta", delta), _range("current", current), _range("amplitude", amplitude))
    if ranges[0][0] <= -1:
        raise ValueError(f"delta must be > -1 (the plant's mass stays positive), got {delta}")
    indices = list(range(runs)) if only is None else sorted({int(k) for k in only})
    if any(not 0 <= k < runs for k in indices):
        raise ValueError(f"only must hold run indices in [0, {runs}), got {only!r}")
    chunks = [indices[k : k + chunk] for k in range(0, len(indices), chunk)]
    settings = {"runs": runs, "horizon": horizon, "case": case, "delta": ranges[0],
                "current": ranges[1], "amplitude": ranges[2], "initial_error": initial_error,
                "seed": seed}  # fmt: skip
    rows, interrupted = [], False
    args = (case, horizon)
    try:
        if scheduler == "local":
            for indices in chunks:
                rows += _run_chunk(*args, indices, seed, ranges, initial_error)
                if progress is not None:
                    progress(len(rows), len(indices))
        else:
            _on_dask(rows, chunks, args, seed, ranges, initial_error, address, progress,
                     len(indices))  # fmt: skip
    except KeyboardInterrupt as exc:
        rows += getattr(exc, "rows", [])  # a local chunk's finished runs
        interrupted = True
    rows.sort(key=lambda r: r["run"])
    return MonteCarloResult(rows, settings, interrupted)


def _on_dask(rows, chunks, args, seed, ranges, initial_error, address, progress, runs):
    """The chunks as Dask tasks; their rows are appended to ``rows`` as they finish."""

    def arrived(_, chunk_rows):
        rows.extend(chunk_rows)
        if progress is not None:
            progress(len(rows), runs)

    dask_map(_chunk_on_a_worker, [(*args, indices, seed, ranges, initial_error)
                                  for indices in chunks], address, on_result=arrived)  # fmt: skip


def _chunk_on_a_worker(task):
    """`_run_chunk` of one Dask task, on one thread of its worker."""
    return _run_chunk(*task, 1)


def quantiles(values):
    """The 5 %, median and 95 % of the finite ``values``, to 4 digits ("—" if none are).

    Examples
    --------
    >>> quantiles(np.array([1.0, 2.0, np.nan, 3.0]))
    ('1.1', '2', '2.9')
    """
    v = values[np.isfinite(values)]
    if not v.size:
        return "—", "—", "—"
    return tuple(f"{q:.4g}" for q in np.quantile(v, [0.05, 0.5, 0.95]))


def rerun_command(command, run):
    """The command line that reruns run ``run`` of the study ``command`` ran, alone.

    Earlier ``--only`` choices are replaced, and the output folder gets ``_run<run>``
    once (a rerun of a rerun keeps its folder's name).

    Examples
    --------
    >>> rerun_command(["fismc", "study", "montecarlo", "--out", "D1"], 9)
    ['fismc', 'study', 'montecarlo', '--out', 'D1_run9', '--only', '9']
    >>> rerun_command(["fismc", "study", "montecarlo", "--out=D1_run9", "--only", "9"], 9)
    ['fismc', 'study', 'montecarlo', '--out', 'D1_run9', '--only', '9']
    """
    import re

    out, kept, words = None, [], iter(command)
    for word in words:
        if word == "--only":
            next(words, None)
        elif word.startswith("--only="):
            continue
        elif word == "--out":
            out = next(words, None)
        elif word.startswith("--out="):
            out = word.split("=", 1)[1]
        else:
            kept.append(word)
    suffix = f"_run{run}"
    if out is not None:
        kept += ["--out", re.sub(r"_run\d+$", "", out) + suffix]
    return [*kept, "--only", str(run)]


def write_study(result, out_dir, command):
    """``results.csv``, ``figures.png`` and ``summary.md`` of a study into ``out_dir``.

    Parameters
    ----------
    result : MonteCarloResult
    out_dir : str or Path
    command : list of str
        The command line that ran the study; the summary gives the one that reruns
        its worst run alone.

    Returns
    -------
    list of Path

    Examples
    --------
    >>> import tempfile
    >>> paths = write_study(montecarlo(2, horizon=1.0), tempfile.mkdtemp(), ["fismc", "study"])
    >>> [p.name for p in paths]
    ['results.csv', 'figures.png', 'summary.md']
    """
    from pathlib import Path

    from matplotlib.figure import Figure

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    result.write_csv(out / "results.csv")
    fig = Figure(figsize=(10, 7.5))
    axes = fig.subplots(2, 2)
    ok = np.array([bool(r["success"]) for r in result.rows])
    for ax, name, unit in ((axes[0, 0], "E_t", "m"), (axes[0, 1], "E_d", "rad/s²")):
        ax.hist(result.column(name)[ok], bins=30, color="tab:blue", alpha=0.8)
        ax.set_xlabel(f"{name} of eq. (19), {unit}")
        ax.set_ylabel("runs")
    for ax, name, unit in ((axes[1, 0], "delta", "1"), (axes[1, 1], "current_speed", "m/s")):
        ax.scatter(result.column(name)[ok], result.column("E_t")[ok], s=8, color="tab:red")
        ax.set_xlabel(f"{name}, {unit}")
        ax.set_ylabel("E_t, m")
    s = result.settings
    fig.suptitle(f"Case {s.get('case')}: {len(result.rows)} runs of {s.get('horizon'):g} s, "
                 f"seed {s.get('seed')}")  # fmt: skip
    fig.tight_layout()
    fig.savefig(out / "figures.png", dpi=110)
    worst = result.worst()
    rerun = rerun_command(command, worst["run"])
    lines = [f"# Monte Carlo study of case {s.get('case')}", "",
             f"{len(result.rows)} of {s.get('runs')} runs"
             + (" (stopped early: the finished runs)" if result.interrupted else "")
             + f", {s.get('horizon'):g} s each, seed {s.get('seed')}; "
             f"{int((~ok).sum())} failed.", "",
             "| metric | 5 % | median | 95 % |", "|---|---|---|---|"]  # fmt: skip
    for name in ("E_x", "E_y", "E_z", "E_t", "E_d", "peak_error", "settling_time", "peak_torque"):
        lines.append(f"| {name} | " + " | ".join(quantiles(result.column(name))) + " |")
    lines += ["", f"Worst run: {worst['run']} (E_t = {float(worst['E_t']):.4g} m, "
              f"delta = {worst['delta']:.4g}, current {worst['current_speed']:.4g} m/s). "
              "Rerun it alone:", "", "```", " ".join(rerun), "```", "",
              "![histograms and scatter plots](figures.png)", ""]  # fmt: skip
    (out / "summary.md").write_text("\n".join(lines))
    return [out / "results.csv", out / "figures.png", out / "summary.md"]

"""Sampled-data control: the controllers and the observer run digitally, every ``Ts``.

Cases 5 (FISMC), 3 (DO-PD) and 4 (DO-PID-SMC) with their controller and
observer sampled at ``Ts`` behind a zero-order hold (`fismc.systems.digital_case`),
optionally reading ``theta``, ``dtheta`` with Gaussian noise, against the
continuous loop. For each ``Ts`` from 1 ms to 100 ms: E_x ... E_t of eq. (19)
over the run, the largest position error after the start (``|e_h|``, h = x, y,
z, from ``settle`` s on) and whether it stays within the paper's ±0.01 m band
(conventions §6).
"""

import functools
import math
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._files import write_rows
from ..analysis.metrics import signal, table3_metrics
from ..blocks import check_params, reference_block
from ..manipulator import Manipulator, paper_arm
from ..reproduction._colours import COLOURS
from ..systems import COMPARED, CONTROLLERS, SimulationError, case, digital_case, simulate
from ..systems._workers import worker_pool
from ..systems.cluster import check_scheduler, dask_map

__all__ = ["PERIODS", "SampledDataResult", "sampled_data", "write_sampled_data"]

#: The sample periods of the study, s.
PERIODS = (0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1)
COLUMNS = ("controller", "Ts", "dt", "success", "E_x", "E_y", "E_z", "E_t", "band_error",
           "in_band", "failed_at")  # fmt: skip
_MAX_STEP = 0.05  # the default step; a longer sample period is cut into steps of at most this


@functools.lru_cache(maxsize=2)
def _reference(horizon):
    return reference_block(Manipulator(paper_arm()), horizon=horizon)


def _step(Ts):
    """The longest step of at most ``_MAX_STEP`` that divides ``Ts``."""
    return Ts / math.ceil(Ts / _MAX_STEP - 1e-9)


def _run(controller, Ts, horizon, noise, seed, settle, band, finest, reference=None):
    """One row: ``Ts = 0`` is the continuous loop, at the finest step of the sampled ones.
    Runs that share ``reference`` share its tables (those of one step)."""
    reference = _reference(horizon) if reference is None else reference
    number = COMPARED[controller]
    if Ts == 0:
        c, dt = case(number, T=horizon, reference=reference), finest
    else:
        c = digital_case(number, Ts, *noise, seed=seed, T=horizon, reference=reference)
        dt = _step(Ts)
    row = {"controller": controller, "Ts": float(Ts), "dt": dt, "success": True, "failed_at": ""}
    try:
        r = simulate(c, dt=dt, t_out=max(dt, 0.1))
    except SimulationError as exc:
        r, row["success"], row["failed_at"] = exc.response, False, f"{exc.time:.4g}"
    time = np.asarray(r.time)
    e = np.abs(signal(r, "p") - signal(r, "p_d"))[:, time >= settle]
    row["band_error"] = float(e.max()) if row["success"] and e.size else float("nan")
    row["in_band"] = bool(row["success"] and row["band_error"] <= band)
    metrics = table3_metrics(r) if row["success"] else None
    for k in ("E_x", "E_y", "E_z", "E_t"):
        row[k] = float(getattr(metrics, k)) if metrics else float("nan")
    return row


@dataclass(frozen=True)
class SampledDataResult:
    """One row per controller and sample period (`COLUMNS`; ``Ts = 0``: continuous).

    Attributes
    ----------
    rows : list of dict
        ``E_*`` in m (NaN if the run failed), ``band_error`` the largest
        ``|e_h|`` from ``settle`` on, ``failed_at`` the time a run diverged.
    settings : dict
    interrupted : bool
        Whether Ctrl-C stopped the study (``rows`` has the finished runs).

    Examples
    --------
    >>> r = sampled_data(periods=[0.05], horizon=2.0, settle=1.0)
    >>> [(row["controller"], row["Ts"]) for row in r.rows][:2]
    [('fismc', 0.0), ('fismc', 0.05)]
    """

    rows: list
    settings: dict
    interrupted: bool = False

    def limit(self, controller):
        """The shortest sample period at which ``controller`` leaves the band, or None."""
        lost = [r["Ts"] for r in self.rows
                if r["controller"] == controller and r["Ts"] > 0 and not r["in_band"]]  # fmt: skip
        return min(lost) if lost else None

    def finding(self, controller):
        """``controller``'s limit in words: the period at which it leaves the band, or
        that it never does among the periods run."""
        Ts, title = self.limit(controller), CONTROLLERS[controller].title
        if Ts is not None:
            return f"{title} leaves the band at Ts = {Ts * 1e3:g} ms"
        longest = max(self.column(controller, "Ts")[0])
        return f"{title} stays within the band up to Ts = {longest * 1e3:g} ms"

    def column(self, controller, name):
        """``name`` of ``controller``'s sampled runs, by ``Ts``, and the periods."""
        rows = [r for r in self.rows if r["controller"] == controller and r["Ts"] > 0]
        return np.array([r["Ts"] for r in rows]), np.array([r[name] for r in rows], float)


def _task(rest, task):
    """`_run` of one Dask task."""
    return _run(*task, *rest)


def sampled_data(periods=PERIODS, horizon=60.0, sigma_theta=0.0, sigma_dtheta=0.0, seed=0,
                 settle=10.0, band=0.01, jobs=1, progress=None, scheduler="local",
                 address=None):  # fmt: skip
    """E_t and the ±0.01 m band against the sample period, for each controller.

    Parameters
    ----------
    periods : sequence of float
        Sample periods, s (> 0); the continuous loop is run as well.
    horizon : float
        Of each run, s.
    sigma_theta, sigma_dtheta : float
        Measurement noise, rad and rad/s (standard deviations).
    seed : int
        Of the noise.
    settle : float
        The band is checked from this time on, s (the start's own transient
        reaches 5 cm).
    band : float
        m.
    jobs : int
        Processes (1: in this one).
    progress : callable, optional
        ``progress(done, total)`` after each run.
    scheduler : {"local", "dask"}
        This process (with ``jobs``), or Dask workers (`fismc.systems.cluster`): the
        same numbers.
    address : str, optional
        A Dask scheduler (``tcp://HOST:PORT``); a ``LocalCluster`` is started without one.

    Returns
    -------
    SampledDataResult

    Examples
    --------
    Over 8 s, from 5 s on, only the FISMC has settled into the band:

    >>> r = sampled_data(periods=[0.05], horizon=8.0, settle=5.0)
    >>> r.limit("fismc") is None, r.limit("pd"), len(r.rows)
    (True, 0.05, 6)
    """
    periods = sorted(float(Ts) for Ts in periods)
    if not periods or not all(math.isfinite(Ts) and Ts > 0 for Ts in periods):
        raise ValueError(f"periods must be sample periods > 0 in s, got {periods!r}")
    check_params({"sigma_theta": sigma_theta, "sigma_dtheta": sigma_dtheta})
    check_scheduler(scheduler, address)
    if not 0 <= settle < horizon:
        raise ValueError(f"settle must be in [0, horizon = {horizon:g}) s, got {settle!r}")
    if periods[-1] > horizon - settle:
        raise ValueError(f"periods must be at most horizon - settle = {horizon - settle:g} s "
                         f"(a controller sampled once a run is not a loop), got "
                         f"{periods[-1]:g} s")  # fmt: skip
    settings = {"periods": periods, "horizon": horizon, "sigma_theta": sigma_theta,
                "sigma_dtheta": sigma_dtheta, "seed": seed, "settle": settle,
                "band": band}  # fmt: skip
    tasks = [(c, Ts) for c in COMPARED for Ts in [0.0, *periods]]
    order = {task: k for k, task in enumerate(tasks)}
    finest = min(_step(Ts) for Ts in periods)
    rest = (horizon, (sigma_theta, sigma_dtheta), seed, settle, band, finest)
    rows, interrupted = [], False
    slowest_first = sorted(tasks, key=lambda task: task[1] or np.inf)
    try:
        noisy = sigma_theta > 0 or sigma_dtheta > 0

        def arrived(_, row):
            rows.append(row)
            if progress is not None:
                progress(len(rows), len(tasks))

        if scheduler == "dask":
            dask_map(_task, slowest_first, address, shared=(rest,), on_result=arrived)
        elif jobs == 1:
            for task in slowest_first:
                rows.append(_run(*task, *rest))
                if progress is not None:
                    progress(len(rows), len(tasks))
        else:
            # without noise every loop runs fused, in C without the GIL: threads, no
            # processes to start, one reference; the noisy sensor's loops run in Python:
            # processes
            shared = () if noisy else (_reference(horizon),)
            with worker_pool(jobs) if noisy else ThreadPoolExecutor(jobs) as pool:
                futures = [pool.submit(_run, *task, *rest, *shared) for task in slowest_first]
                try:
                    for future in as_completed(futures):
                        rows.append(future.result())
                        if progress is not None:
                            progress(len(rows), len(tasks))
                except KeyboardInterrupt:
                    for future in futures:  # the runs not started yet never start
                        future.cancel()
                    raise
    except KeyboardInterrupt:
        interrupted = True
    rows.sort(key=lambda r: order[(r["controller"], r["Ts"])])
    return SampledDataResult(rows, settings, interrupted)


def write_sampled_data(result, out_dir):
    """``results.csv``, ``sampled.png`` and ``summary.md`` into ``out_dir``.

    Parameters
    ----------
    result : SampledDataResult
    out_dir : str or Path

    Returns
    -------
    list of Path

    Examples
    --------
    >>> import tempfile
    >>> r = sampled_data(periods=[0.05], horizon=2.0, settle=1.0)
    >>> [p.name for p in write_sampled_data(r, tempfile.mkdtemp())]
    ['results.csv', 'sampled.png', 'summary.md']
    """
    from matplotlib.figure import Figure

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_rows(out / "results.csv", COLUMNS, result.rows)
    s = result.settings
    fig = Figure(figsize=(11, 4.2))
    axes = fig.subplots(1, 2, sharex=True)
    for name in COMPARED:
        colour = COLOURS[COMPARED[name]]
        for ax, column in ((axes[0], "E_t"), (axes[1], "band_error")):
            Ts, values = result.column(name, column)
            shown = np.isfinite(values) & (values > 0)  # a diverged run has no point on a log scale
            ax.plot(Ts[shown] * 1e3, values[shown], "o-", color=colour,
                    label=CONTROLLERS[name].title)  # fmt: skip
            cont = [r[column] for r in result.rows if r["controller"] == name and r["Ts"] == 0]
            if cont:
                ax.axhline(cont[0], color=colour, ls=":", lw=1)
    axes[1].axhline(s["band"], color="k", ls="--", label=f"±{s['band']:g} m band")
    axes[0].set_ylabel("E_t of eq. (19), m")
    axes[1].set_ylabel(f"largest |e_x|, |e_y|, |e_z| after {s['settle']:g} s, m")
    for ax in axes:
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("sample period Ts, ms")
        ax.grid(alpha=0.3, which="both")
        ax.legend()
    noise = f"noise {s['sigma_theta']:g} rad, {s['sigma_dtheta']:g} rad/s"
    fig.suptitle(f"Digital controller and observer (zero-order hold), {s['horizon']:g}-s runs, "
                 f"{noise}; dotted: continuous")  # fmt: skip
    fig.tight_layout()
    fig.savefig(out / "sampled.png", dpi=110)
    lines = ["# Sampled-data control", "",
             f"Controller and observer sampled every Ts behind a zero-order hold, {noise}, "
             f"{s['horizon']:g}-s runs of cases 5, 3, 4; the band is checked from "
             f"{s['settle']:g} s on." + (" Stopped early: the finished runs." if
                                          result.interrupted else ""), "",
             "| controller | Ts, ms | E_t, m | largest error, m | within ±"
             f"{s['band']:g} m |", "|---|---|---|---|---|"]  # fmt: skip
    for r in result.rows:
        ts = "continuous" if r["Ts"] == 0 else f"{r['Ts'] * 1e3:g}"
        state = "yes" if r["in_band"] else (f"diverged at {r['failed_at']} s" if not r["success"]
                                            else "no")  # fmt: skip
        lines.append(f"| {CONTROLLERS[r['controller']].title} | {ts} | {r['E_t']:.4g} | "
                     f"{r['band_error']:.3g} | {state} |")  # fmt: skip
    lines.append("")
    lines += [f"- {result.finding(name)}." for name in COMPARED]
    lines += ["", "![E_t and the band against Ts](sampled.png)", ""]
    (out / "summary.md").write_text("\n".join(lines))
    return [out / "results.csv", out / "sampled.png", out / "summary.md"]

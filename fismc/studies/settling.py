"""Fixed-time settling: the settling times of the FISMC and its comparators measured against
the scale of the start, per phase, and against the bound (`fismc.studies.fixed_time`).

The measurement
---------------
`settling` starts cases 5 (FISMC), 3 (DO-PD) and 4 (DO-PID-SMC) with joint
errors ``theta_e(0) = k E_0 (1, -1, 1, ...)`` (``E_0 = 0.05`` rad, the unit of
the Monte Carlo study's ``--initial-error``) and velocity errors
``omega_e(0) = k V_0 (1, -1, ...)`` (``V_0 = 0.1`` rad/s, so ``s(0) = omega_e(0)``
spans the decades of ``k``: the reaching phase is exercised) for scales ``k`` over four
decades, and measures when ``|s_i| < eps`` for good (against the reaching bound) and
when ``||p - p_d||`` stays below 1 cm (against ``T_max``). (The paper itself starts on
the reference, ``theta_e(0) = 0``, ``omega_e(0) = -theta_d'(0)``.)

Each run is timed in its two phases: *reaching* (until ``|s_i| < eps`` for good), against
its own bound ``tau_r |s_0|^(1/3)``, and *sliding* (from then until the band), against
Lemma 1's ``T_s``. How each phase's time, and the settling time, grow with ``k`` tells
the kind of convergence only where the runs reject the other kinds
(`fismc.analysis.growth`: a bounded law, a power and a log fitted to the times);
otherwise the verdict says the data are consistent with both, and why.
"""

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._files import write_rows
from ..analysis.growth import growth
from ..analysis.metrics import settling_time, signal
from ..blocks import reference_block
from ..manipulator import Manipulator, paper_arm
from ..reproduction._colours import COLOURS
from ..systems import COMPARED, CONTROLLERS, JOINT_ERROR_UNIT, case, offset_start, simulate_batch
from ..systems.cluster import using
from .fixed_time import Bound, settling_bound

__all__ = ["VELOCITY_UNIT", "PHASES", "SettlingResult", "settling", "write_settling"]


#: V_0 of the starts' velocity errors ``omega_e(0) = k V_0 (1, -1, ...)``, rad/s.
VELOCITY_UNIT = 0.1


def _surface(response, controller, gains):
    """The sliding variable of a run: the controller's own ``s`` (eqs. 4, 18), or for
    DO-PD, which has none, eq. (18)'s ``s`` computed from the run with its C1, C2."""
    if controller != "pd":
        return signal(response, "s")
    from scipy.integrate import cumulative_trapezoid

    theta_e = signal(response, "theta") - signal(response, "theta_d")
    omega_e = signal(response, "dtheta") - signal(response, "dtheta_d")
    integral = cumulative_trapezoid(theta_e, np.asarray(response.time), axis=1, initial=0.0)
    C1, C2 = (np.asarray(gains[n], float).reshape(-1, 1) for n in ("C1", "C2"))
    return omega_e + C2 * theta_e + C1 * integral


COLUMNS = ("controller", "scale", "initial_error", "s0", "success", "layer_time",
           "reach_bound", "sliding_time", "slide_bound", "settle_time", "T_max",
           "peak_error")  # fmt: skip


#: The phases a run is timed in, each by its column of `COLUMNS`.
PHASES = {"reaching": "layer_time", "sliding": "sliding_time", "settling": "settle_time"}


@dataclass(frozen=True)
class SettlingResult:
    """The settling times measured against the scale of the initial error, and the bound.

    Attributes
    ----------
    rows : list of dict
        One per controller and scale (`COLUMNS`): ``initial_error`` in rad, ``s0`` the
        largest ``|s_i(0)| = |omega_e,i(0)|`` in rad/s, ``layer_time`` when
        ``|s_i| < eps_i`` for good (the reaching phase), ``settle_time`` when
        ``||p - p_d|| < band`` for good, ``sliding_time`` the one less the other (the
        sliding phase), s (NaN: never), ``peak_error`` in m, ``reach_bound``,
        ``slide_bound`` and ``T_max`` the FISMC's bounds from that start (NaN for the
        comparators).
    bound : Bound
        ``T_max`` of the FISMC's largest start.
    band : float
        m.
    horizon : float
        s.
    resolution : float
        The runs' output period, s: the step the times are read at.

    Examples
    --------
    >>> r = settling(scales=[1e-3, 1.0], horizon=8.0)
    >>> [row["controller"] for row in r.rows][::2], r.band
    (['fismc', 'pd', 'pid_smc'], 0.01)
    """

    rows: list
    bound: Bound
    band: float
    horizon: float
    resolution: float = 0.1

    def times(self, controller, column="settle_time"):
        """``column`` of ``controller``'s runs, by scale."""
        return np.array([r[column] for r in self.rows if r["controller"] == controller])

    def growths(self, controller):
        """``phase -> Growth`` (`PHASES`) of ``controller``'s times over the scales
        (`fismc.analysis.growth.growth`); the sliding time, a difference of two read
        times, is read to ``sqrt(2)`` times the resolution."""
        scales = [r["scale"] for r in self.rows if r["controller"] == controller]
        return {phase: growth(scales, self.times(controller, column),
                              self.resolution * (math.sqrt(2) if phase == "sliding" else 1))
                for phase, column in PHASES.items()}  # fmt: skip

    def verdict(self):
        """What the settling times show per phase, with the numbers, against the bounds,
        and the kinds of convergence the runs can tell apart."""
        fismc = [r for r in self.rows if r["controller"] == "fismc"]
        parts = []
        if fismc:
            layer, sliding, times = (self.times("fismc", c) for c in PHASES.values())
            reach = np.array([r["reach_bound"] for r in fismc])
            slide = fismc[0]["slide_bound"]
            t_max = np.array([r["T_max"] for r in fismc])
            s0 = np.array([r["s0"] for r in fismc])
            parts.append(
                f"Over starts of {min(r['scale'] for r in fismc):g} to "
                f"{max(r['scale'] for r in fismc):g} x ({JOINT_ERROR_UNIT:g} rad, "
                f"{VELOCITY_UNIT:g} rad/s), |s(0)| {s0.min():.2g}-{s0.max():.2g} rad/s, the "
                f"FISMC's reaching phase (to |s| < eps for good) takes "
                f"{_span(layer, self.horizon)} against its bound tau_r |s(0)|^(1/3) = "
                f"{reach.min():.2f}-{reach.max():.2f} s ("
                + ("within it at every start" if np.all(layer <= reach + 1e-9) else
                   f"past it at {int(np.sum(~(layer <= reach + 1e-9)))} of {layer.size} "
                   "starts: the bound holds once the observer has converged, which the "
                   "runs start without")
                + f"); its sliding phase (from then to ‖e‖ < {self.band * 100:g} cm for "
                f"good) takes {_span(sliding, self.horizon)} against Lemma 1's T_s = "
                f"{slide:.2f} s ("
                + ("below it at every start" if np.all(sliding <= slide) else "NOT always "
                   "below it")
                + f"); it settles in {_span(times, self.horizon)} against T_max "
                f"{t_max.min():.2f}-{t_max.max():.2f} s ("
                + ("below it at every start" if np.all(times <= t_max) else "NOT always "
                   "below it")
                + ").")  # fmt: skip
        for name in dict.fromkeys(r["controller"] for r in self.rows):
            phases = "; ".join(f"{phase}: {_KINDS[g.kind]} ({g.reason})"
                               for phase, g in self.growths(name).items())  # fmt: skip
            parts.append(f"{_title(name)}, how the time grows with the start: {phases}.")
        parts.append(
            "What these runs cannot show: a bound over every start (four decades are not "
            "all of them), nor a law that none of the candidates has the form of; and the "
            "band is reached, not zero: inside sat's boundary layer (eq. 15) the last "
            "approach is asymptotic for every controller here."
        )
        return " ".join(parts)


_KINDS = {
    "fixed-time": "bounded, only a bounded law fits (fixed-time as far as the data go)",
    "finite-time": "a power of the start with no sign of levelling off, only the power "
                   "law fits (finite-time as far as the data go: a bound beyond the largest "
                   "start is not excluded)",
    "asymptotic": "the log of the start, only the log law fits (asymptotic)",
    "unbounded": "unbounded, the power and the log law fit and no bounded one",
    "consistent with both": "consistent with both a bounded and an unbounded law: the "
                            "runs do not tell fixed-time from finite-time",
    "undetermined": "undetermined, too few starts rise above the floor the start itself "
                    "sets",
    "none": "none, some run does not settle (or never enters the layer) within the run",
}  # fmt: skip


def _title(name):
    return CONTROLLERS[name].title if name in CONTROLLERS else name


def _bound(value):
    """A bound, s, or "-" for a controller that has none."""
    return "-" if math.isnan(value) else f"{value:.2f}"


def _time(value):
    return "never" if math.isnan(value) else f"{value:.2f}"


def _span(times, horizon):
    """``"a-b s (+c s)"``, or where a run never settles, says so."""
    if np.isnan(times).all():
        return f"not within the {horizon:g}-s run at any scale"
    if np.isnan(times).any():
        return f"from {np.nanmin(times):.2f} s to not within the {horizon:g}-s run"
    return f"{times.min():.2f}-{times.max():.2f} s (+{times.max() - times.min():.2f} s)"


def _starts(c, scales, reference):
    """The starts of `settling`: ``theta_e(0) = k E_0 p``, ``omega_e(0) = k V_0 p``
    (``p = (1, -1, ...)``), and ``s(0) = omega_e(0)`` of each."""
    m = next(sub for sub in c.system.syslist if sub.name == "plant").nstates // 2
    pattern = np.resize([1.0, -1.0], m)
    start = dict(zip(reference.output_labels, reference.output(0.0, [], []), strict=True))
    dtheta_d = np.array([start[f"dtheta_d[{i}]"] for i in range(m)])
    rows = [i for i, lbl in enumerate(c.system.state_labels) if lbl.startswith("plant_dtheta[")]
    starts, s0 = [], []
    for k in scales:
        x0 = offset_start(c, k * JOINT_ERROR_UNIT * pattern)
        x0[rows] = dtheta_d + k * VELOCITY_UNIT * pattern
        starts.append(x0)
        s0.append(k * VELOCITY_UNIT * pattern)
    return starts, s0


def _runs(spec, scales, horizon, reference, scheduler):
    c = case(spec, T=horizon, reference=reference)
    starts, s0 = _starts(c, scales, reference)
    return c, s0, simulate_batch(c, params=[{}] * len(scales), x0=starts, scheduler=scheduler)


def settling(scales=None, horizon=60.0, band=0.01, progress=None, controllers=None,
             scheduler="local", address=None):  # fmt: skip
    """Settling times of FISMC, DO-PD and DO-PID-SMC against the initial error, and T_max.

    Parameters
    ----------
    scales : sequence of float, optional
        ``k`` of ``theta_e(0) = k E_0 (1, -1, ...)``, ``omega_e(0) = k V_0 (1, -1, ...)``
        (module docstring); by default 9 values from 1e-3 to 10, two per decade.
    horizon : float
        Of each run, s.
    band : float
        The end-effector error that counts as settled, m.
    progress : callable, optional
        ``progress(done, total)`` after each controller.
    controllers : dict, optional
        ``name -> case`` (a number or a `fismc.systems.CaseSpec`) of the controllers to
        start; by default the FISMC's, DO-PD's and DO-PID-SMC's cases (5, 3, 4).
    scheduler : {"local", "dask"}
        This process, or Dask workers (`fismc.systems.cluster`): the same numbers.
    address : str, optional
        A Dask scheduler (``tcp://HOST:PORT``); a ``LocalCluster`` is started without one.

    Returns
    -------
    SettlingResult

    Examples
    --------
    >>> r = settling(scales=[1e-3, 1.0], horizon=8.0)
    >>> bool(np.all(r.times("fismc") <= r.bound.total)), len(r.rows)
    (True, 6)
    """
    scales = np.logspace(-3, 1, 9) if scales is None else np.asarray(scales, float)
    if scales.ndim != 1 or not scales.size or not np.all(np.isfinite(scales) & (scales >= 0)):
        raise ValueError(f"scales must be finite values >= 0, got {scales!r}")
    if not (math.isfinite(band) and band > 0):
        raise ValueError(f"band must be > 0 in m, got {band!r}")
    controllers = dict(COMPARED if controllers is None else controllers)
    reference = reference_block(Manipulator(paper_arm()), horizon=horizon)
    rows, bound = [], None
    with using(scheduler, address):  # one Dask client for the three batches
        for done, (name, spec) in enumerate(controllers.items(), 1):
            c, s0, responses = _runs(spec, scales, horizon, reference, scheduler)
            gains = c.spec.gains
            fismc = c.spec.controller.name == "fismc"
            # DO-PD has no boundary layer of its own: its s is measured against PID-SMC's
            eps = np.asarray(gains.get("eps", CONTROLLERS["pid_smc"].gains[4]["eps"]), float)
            eps = eps.reshape(-1, 1)
            for k, start, r in zip(scales, s0, responses, strict=True):
                time = np.asarray(r.time)
                e = np.linalg.norm(signal(r, "p") - signal(r, "p_d"), axis=0)
                s = np.abs(_surface(r, c.spec.controller.name, gains)) / eps
                own = settling_bound(gains, start) if fismc else None
                if own is not None and (bound is None or own.total > bound.total):
                    bound = own
                nan = float("nan")
                layer, settle = settling_time(time, s.max(axis=0), 1.0), settling_time(
                    time, e, band)  # fmt: skip
                rows.append({"controller": name, "scale": float(k),
                             "initial_error": float(k * JOINT_ERROR_UNIT),
                             "s0": float(np.abs(start).max()), "success": bool(r.success),
                             "layer_time": layer,
                             "reach_bound": own.reaching if own else nan,
                             "sliding_time": nan if math.isnan(layer + settle)
                             else max(settle - layer, 0.0),
                             "slide_bound": own.sliding if own else nan,
                             "settle_time": settle,
                             "T_max": own.total if own else nan,
                             "peak_error": float(e.max())})  # fmt: skip
                resolution = float(time[1] - time[0])
            if progress is not None:
                progress(done, len(controllers))
    return SettlingResult(rows, bound, float(band), float(horizon), resolution)


def write_settling(result, out_dir):
    """``results.csv``, ``settling.png`` and ``summary.md`` into ``out_dir``.

    Parameters
    ----------
    result : SettlingResult
    out_dir : str or Path

    Returns
    -------
    list of Path

    Examples
    --------
    >>> import tempfile
    >>> r = settling(scales=[1e-3, 1.0], horizon=8.0)
    >>> [p.name for p in write_settling(r, tempfile.mkdtemp())]
    ['results.csv', 'settling.png', 'summary.md']
    """
    from matplotlib.figure import Figure

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_rows(out / "results.csv", COLUMNS, result.rows)
    fig = Figure(figsize=(11, 4.2))
    axes = fig.subplots(1, 2, sharex=True)
    for ax, column, label in ((axes[0], "settle_time", f"‖p - p_d‖ < {result.band * 100:g} cm"),
                              (axes[1], "layer_time", "|s| < eps (boundary layer)")):  # fmt: skip
        for name in dict.fromkeys(r["controller"] for r in result.rows):
            scales = [r["scale"] for r in result.rows if r["controller"] == name]
            ax.plot(scales, result.times(name, column), "o-", label=_title(name),
                    color=COLOURS.get(COMPARED.get(name)))  # fmt: skip
        ax.set_xscale("log")
        ax.set_xlabel(f"scale k of the start (k x {JOINT_ERROR_UNIT:g} rad, "
                      f"k x {VELOCITY_UNIT:g} rad/s)")  # fmt: skip
        ax.set_ylabel("time, s")
        ax.set_title(f"time after which {label}")
        ax.grid(alpha=0.3)
    bounds = [(r["scale"], r["T_max"], r["reach_bound"]) for r in result.rows
              if not math.isnan(r["T_max"])]  # fmt: skip
    if bounds:
        k, t_max, reach = zip(*bounds, strict=True)
        axes[0].plot(k, t_max, "--", color="tab:red", label="FISMC T_max")
        axes[1].plot(k, reach, "--", color="tab:red", label="FISMC reaching bound")
    for ax in axes:
        ax.legend()
    fig.tight_layout()
    fig.savefig(out / "settling.png", dpi=110)
    lines = ["# Fixed-time settling", ""]
    b = result.bound
    if b is not None:
        lines += [f"Bound (Lemma 1, Theorem 1; computed from the FISMC's Table 2 gains): "
                  f"reaching (eq. 14) tau_r |s(0)|^(1/3), {b.reaching:.3f} s at the largest "
                  f"start; sliding (eq. 5, sup over all initial states) {b.sliding:.3f} s; "
                  f"T_max = {b.total:.3f} s there, once the observer has converged.",
                  ""]  # fmt: skip
    lines += ["| controller | scale | theta_e(0), rad | \\|s(0)\\|, rad/s | reaching: "
              "\\|s\\| < eps after, s | reaching bound, s | sliding, s | sliding bound, s | "
              f"‖e‖ < {result.band * 100:g} cm after, s | T_max, s | peak ‖e‖, m |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in result.rows:
        lines.append(f"| {_title(r['controller'])} | {r['scale']:.3g} | "
                     f"{r['initial_error']:.3g} | {r['s0']:.3g} | {_time(r['layer_time'])} | "
                     f"{_bound(r['reach_bound'])} | {_time(r['sliding_time'])} | "
                     f"{_bound(r['slide_bound'])} | {_time(r['settle_time'])} | "
                     f"{_bound(r['T_max'])} | {r['peak_error']:.3g} |")  # fmt: skip
    lines += ["", "DO-PD has no sliding surface: its column is eq. (18)'s s evaluated on its run, "
              "which nothing drives to 0 (never: not for good within the run). The bounds are "
              "the FISMC's; the comparators have none (-).", "",
              result.verdict(), "",
              "![settling times](settling.png)", ""]  # fmt: skip
    (out / "summary.md").write_text("\n".join(lines))
    return [out / "results.csv", out / "settling.png", out / "summary.md"]

"""Which unpublished settings reproduce the pattern of the paper's Table 3?

The paper's E_x is about 0.012 m and its E_z about 0.023 m in all five cases, whatever
the controller and the disturbance, while ours differ from case to case and are
smaller. A setting common to every run would leave such a pattern. This study fits
candidate settings, alone and in pairs, to the paper's table by least squares on the
logarithms of its 15 independent cells, E_x, E_y, E_z of five cases (every cell weighs as
much relatively; E_t follows from the other three and is shown, not fitted), and reports
each fit, the one the data support and the residual per cell of that one:

- ``velocity``: an initial joint velocity ``v`` on every joint (a grid of runs);
- ``offset``: a constant offset of the measured point, ``p + o`` against ``p_d`` (3
  numbers, fitted continuously on the runs);
- ``lag``: the target taken ``L`` s late, ``p_d(t - L)`` (fitted continuously);
- ``sampled``: the controller and observer sampled at the paper's 0.1 s
  (`fismc.systems.digital_case`), or not.

Each added setting must earn its place: a fit is compared with each fit it extends by
one setting with the nested-model F-test on the 15 cells, ``F = ((RSS_small - RSS_big) /
df1) / (RSS_big / (15 - k_big))`` (``k``: the fitted numbers, `PARAMETERS`), and the
chosen model is found by forward selection: from the model as specified, take the
extension with the smallest p-value while it is below `ALPHA`. The F-test counts the
grid settings (``velocity``, ``sampled``) as one number each, an approximation. The
chosen model's continuous values come with profile confidence intervals at 1 - `ALPHA`:
each value moved, the others refitted, until ``RSS`` exceeds ``RSS_min (1 + F(1, 15 - k)
/ (15 - k))``. AICc is shown beside them.

It is a study: whatever fits best, the model's defaults stay as the conventions specify
them, and `fismc reproduce` runs those.

At over 400 lines it stays whole: the runs, the fit of each candidate and their report;
the statistics of model selection are `fismc.studies.selection`'s.
"""

import dataclasses
import itertools
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import stats
from scipy.optimize import least_squares

from .._files import write_rows
from ..analysis.metrics import TABLE3_PERIOD, sample_indices, signal
from ..blocks import circle_path, reference_block
from ..manipulator import Manipulator, paper_arm
from ..reproduction.paper import PAPER_TABLE3
from ..systems import case, digital_case, simulate_batch
from ..systems.cluster import using
from .selection import ALPHA, FITTED, Fit, _select, f_test

__all__ = [
    "CANDIDATES",
    "VELOCITIES",
    "Identification",
    "identify",
    "write_identification",
    "identification_lines",
    "check_horizon",
    "MIN_HORIZON",
]


#: The settings a fit may use.
CANDIDATES = ("velocity", "offset", "lag", "sampled")


#: The initial joint velocities of the runs, rad/s.
VELOCITIES = (0.0, 0.25, 0.5, 1.0)


#: The paper's sample period of its controller, s (Sec. 4).
PAPER_PERIOD = 0.1


KEYS = ("E_x", "E_y", "E_z", "E_t")


CASES = (1, 2, 3, 4, 5)


@dataclass(frozen=True)
class Identification:
    """Every candidate's fit, the smallest the data support, and their tests (`identify`).

    Attributes
    ----------
    fits : list of Fit
        Lowest RSS first.
    paper : ndarray, shape (5, 4)
        The table fitted (the paper's Table 3 unless asked otherwise), m.
    horizon : float
        Of each run, s (the paper's 300 s unless asked otherwise).
    velocities : tuple of float
        The initial velocities run, rad/s.
    lost : tuple of (float, bool)
        ``(velocity, sampled)`` of the runs where some case lost the arm (no fit uses
        them).
    chosen : Fit
        The smallest model the data support (forward selection by F-tests), with the
        confidence intervals of its values.
    steps : tuple of FTest
        The forward selection: each step's best extension and its test; the last is the
        one that was not supported (unless every candidate was).

    Examples
    --------
    >>> r = identify(horizon=10.0, velocities=(0.0, 0.5), candidates=("lag",))
    >>> [f.name for f in r.fits], bool(r.fits[0].rss <= r.fit(()).rss)
    (['lag', 'as specified'], True)
    >>> r.steps[0].big, r.chosen.name == ("lag" if r.steps[0].supported else "as specified")
    ('lag', True)
    """

    fits: list
    paper: np.ndarray
    horizon: float
    velocities: tuple = ()
    lost: tuple = ()
    chosen: Fit = None
    steps: tuple = ()

    def fit(self, settings):
        """The fit of exactly ``settings`` (a tuple of `CANDIDATES`)."""
        return next(f for f in self.fits if set(f.settings) == set(settings))

    def tests(self, fit):
        """The F-tests of ``fit`` against each fit it extends by one setting."""
        return [f_test(self.fit(tuple(s for s in fit.settings if s != drop)), fit)
                for drop in fit.settings]  # fmt: skip


#: The shortest run a study of Table 3 takes, s: ten of eq. (19)'s samples, and the
#: scans' longest lag.
MIN_HORIZON = 1.0


def check_horizon(horizon):
    """A `ValueError` unless ``horizon`` is a finite time of at least `MIN_HORIZON` s."""
    if not (isinstance(horizon, (int, float)) and np.isfinite(horizon)
            and horizon >= MIN_HORIZON):  # fmt: skip
        raise ValueError(f"horizon must be a time of at least {MIN_HORIZON:g} s (ten of eq. "
                         f"(19)'s samples), got {horizon!r}")  # fmt: skip


def _sampled(response, period=TABLE3_PERIOD):
    """``p`` at the metric's sample times, and those times (eq. 19)."""
    time = np.asarray(response.time)
    n = int(np.floor((time[-1] - time[0]) / period + 1e-9))
    idx = sample_indices(time, n, period)
    return signal(response, "p")[:, idx], time[idx]


def _table(runs, path, offset, lag):
    """E_x ... E_t of every case from its run, the point offset and the target late."""
    rows = []
    for p, time in runs:
        E = np.sqrt(np.mean((p + np.reshape(offset, (3, 1)) - path.positions(time - lag)) ** 2,
                            axis=1))  # fmt: skip
        rows.append([*E, float(np.sqrt(np.sum(E**2)))])
    return np.array(rows)


def _runs(horizon, velocities, sampled, reference, workers, scheduler="local"):
    """``velocity -> [(p, time)] of cases 1-5`` (None where a case lost the arm): every
    case started at each initial velocity (every joint), sampled or not; one batch of
    runs per case."""
    out = {v: [] for v in velocities}
    for number in CASES:
        c = (digital_case(number, PAPER_PERIOD, T=horizon, reference=reference) if sampled
             else case(number, T=horizon, reference=reference))  # fmt: skip
        rows = [i for i, lbl in enumerate(c.system.state_labels)
                if lbl.startswith("plant_dtheta[")]  # fmt: skip
        starts = []
        for v in velocities:
            x0 = c.x0.copy()
            x0[rows] += v
            starts.append(x0)
        responses = simulate_batch(c, params=[{}] * len(velocities), x0=starts, workers=workers,
                                   scheduler=scheduler)  # fmt: skip
        for v, r in zip(velocities, responses, strict=True):
            if out[v] is not None:
                out[v] = out[v] + [_sampled(r)] if r.success else None  # lost: no fit uses it
    return out


#: The bounds of the continuous candidates' values: offset (m, each of 3), lag (s).
_BOUNDS = {"offset": ([-0.1] * 3, [0.1] * 3), "lag": ([0.0], [5.0])}


def _objective(settings, grid_runs, target, path):
    """``(residual(theta), unpack(theta), low, high)`` of the continuous values of
    ``settings`` on one grid point's runs: the log residuals of the fitted cells."""
    offset_on, lag_on = "offset" in settings, "lag" in settings
    low = [v for name in ("offset", "lag") if name in settings for v in _BOUNDS[name][0]]
    high = [v for name in ("offset", "lag") if name in settings for v in _BOUNDS[name][1]]

    def unpack(theta):
        return (theta[:3] if offset_on else np.zeros(3)), (theta[-1] if lag_on else 0.0)

    def residual(theta):
        table = _table(grid_runs, path, *unpack(theta))
        return (np.log(table[:, :FITTED]) - target[:, :FITTED]).ravel()

    return residual, unpack, np.array(low), np.array(high)


def _names(settings):
    """The names of the continuous values in ``theta``'s order."""
    return ([f"offset[{i}]" for i in range(3)] if "offset" in settings else []) + (
        ["lag"] if "lag" in settings else [])  # fmt: skip


def _fit(settings, runs, paper, path):
    """The best values of ``settings`` given the runs (``runs[(velocity, sampled)]``): the
    grid ones by trying each run, the continuous ones (`_BOUNDS`) by least squares."""
    target = np.log(paper)
    best = None
    for (velocity, sampled), grid_runs in runs.items():
        if (velocity and "velocity" not in settings) or (sampled and "sampled" not in settings):
            continue
        if grid_runs is None:
            continue
        residual, unpack, low, high = _objective(settings, grid_runs, target, path)
        theta = np.zeros(len(low))  # the values as specified: a fit is never worse than them
        if len(low):
            found = least_squares(residual, np.full(len(low), 1e-3), bounds=(low, high)).x
            if np.sum(residual(found) ** 2) < np.sum(residual(theta) ** 2):
                theta = found
        offset, lag = unpack(theta)
        table = _table(grid_runs, path, offset, lag)
        values = {"velocity": velocity, "sampled": sampled}
        if "offset" in settings:
            values["offset"] = tuple(float(v) for v in offset)
        if "lag" in settings:
            values["lag"] = float(lag)
        fit = Fit(tuple(settings), values, table, np.log(table) - target)
        if best is None or fit.rss < best.rss:
            best = fit
    return best


def _theta(fit):
    """The continuous values of ``fit`` in `_names` order."""
    return np.array([*fit.values.get("offset", ()), *([fit.values["lag"]] if "lag" in
                                                      fit.values else [])])  # fmt: skip


def _intervals(fit, runs, paper, path):
    """Profile confidence intervals at 1 - `ALPHA` of ``fit``'s continuous values: each
    moved from its best value, the others refitted, to where the RSS first reaches
    ``RSS (1 + F(1, n - k) / (n - k))`` (steps doubling from 1e-4 of the value's range,
    then bisection to 1e-6 of it); a bound of `_BOUNDS` where the RSS stays below."""
    names = _names(fit.settings)
    if not names:
        return {}
    grid_runs = runs[(fit.values["velocity"], fit.values["sampled"])]
    residual, _, low, high = _objective(fit.settings, grid_runs, np.log(paper), path)
    best = _theta(fit)
    df = fit.cells - fit.parameters
    limit = fit.rss * (1 + stats.f.ppf(1 - ALPHA, 1, df) / df)

    def profile(j, value):
        others = [i for i in range(len(best)) if i != j]

        def rest(free):
            theta = best.copy()
            theta[j], theta[others] = value, free
            return residual(theta)

        if not others:
            return float(np.sum(rest(np.zeros(0)) ** 2))
        free = least_squares(rest, best[others], bounds=(low[others], high[others])).x
        return float(np.sum(rest(free) ** 2))

    out = {}
    for j, name in enumerate(names):
        ends, span = [], high[j] - low[j]
        for edge in (low[j], high[j]):
            # outward in doubling steps to the first value past the limit: the interval
            # is the connected piece around the best value (a sign of o_y that the data
            # cannot tell, say, leaves a mirror piece apart from it)
            inside, step, outside = best[j], 1e-4 * span, None
            while outside is None:
                trial = best[j] + np.sign(edge - best[j]) * step
                if (trial - edge) * np.sign(edge - best[j]) >= 0:
                    trial = edge
                if profile(j, trial) > limit:
                    outside = trial
                elif trial == edge:
                    break
                else:
                    inside, step = trial, 2 * step
            if outside is None:
                ends.append(float(edge))
                continue
            while abs(outside - inside) > 1e-6 * span:
                middle = 0.5 * (inside + outside)
                inside, outside = (middle, outside) if profile(j, middle) <= limit else (
                    inside, middle)  # fmt: skip
            ends.append(float(0.5 * (inside + outside)))
        out[name] = tuple(ends)
    return out


def identify(horizon=300.0, velocities=VELOCITIES, candidates=CANDIDATES, workers=None,
             progress=None, scheduler="local", address=None, paper=None):  # fmt: skip
    """Fit the candidate settings, alone and in pairs, to the paper's Table 3, and choose
    the smallest model the data support.

    Parameters
    ----------
    horizon : float
        Of each run, s; the paper's is 300 s (a shorter one compares a shorter run
        with the paper's numbers, and says so where it is reported).
    velocities : sequence of float
        Initial joint velocities of the runs, rad/s (``velocity``'s grid).
    candidates : sequence of str
        Of `CANDIDATES`; each alone and each pair is fitted.
    workers : int, optional
        Threads of the runs.
    progress : callable, optional
        ``progress(done, total)`` after the continuous runs and after the sampled ones.
    scheduler : {"local", "dask"}
        This process, or Dask workers (`fismc.systems.cluster`): the same numbers.
    address : str, optional
        A Dask scheduler (``tcp://HOST:PORT``); a ``LocalCluster`` is started without one.
    paper : array_like, shape (5, 4), optional
        The table to fit, E_x ... E_t of cases 1-5 in m; the paper's Table 3 by default
        (another one, say one with a lag planted in it, tests the method).

    Returns
    -------
    Identification
        The fits lowest RSS first, the model as specified among them, and the chosen one.

    Examples
    --------
    >>> r = identify(horizon=10.0, velocities=(0.0,), candidates=("offset",))
    >>> r.chosen.name, len(r.chosen.values["offset"]), r.paper.shape
    ('offset', 3, (5, 4))
    >>> sorted(r.chosen.intervals)
    ['offset[0]', 'offset[1]', 'offset[2]']
    """
    candidates = tuple(candidates)
    unknown = [c for c in candidates if c not in CANDIDATES]
    if unknown:
        raise ValueError(f"candidates must be among {list(CANDIDATES)}, got {unknown}")
    velocities = tuple(float(v) for v in velocities)
    if not velocities or not all(np.isfinite(v) and v >= 0 for v in velocities):
        raise ValueError(f"velocities must be finite values >= 0 in rad/s, got {velocities}")
    velocities = tuple(sorted({0.0, *velocities}))  # the model as specified is one of them
    check_horizon(horizon)
    paper = (np.array([[getattr(PAPER_TABLE3[n], k) for k in KEYS] for n in CASES])
             if paper is None else np.asarray(paper, dtype=float))  # fmt: skip
    if paper.shape != (len(CASES), len(KEYS)) or not np.all(np.isfinite(paper) & (paper > 0)):
        raise ValueError(f"paper must be a (5, 4) table of E_x ... E_t > 0 in m, got shape "
                         f"{paper.shape}")  # fmt: skip
    reference = reference_block(Manipulator(paper_arm()), horizon=horizon)
    velocities = velocities if "velocity" in candidates else (0.0,)
    modes = (False, True) if "sampled" in candidates else (False,)
    runs = {}
    with using(scheduler, address):
        for done, sampled in enumerate(modes, 1):
            for v, cases in _runs(horizon, velocities, sampled, reference, workers,
                                  scheduler).items():  # fmt: skip
                runs[(v, sampled)] = cases
            if progress is not None:
                progress(done, len(modes))
    combos = [()] + [(c,) for c in candidates] + list(itertools.combinations(candidates, 2))
    path = circle_path()
    fits = sorted((_fit(c, runs, paper, path) for c in combos), key=lambda f: f.rss)
    chosen, steps = _select(fits)
    chosen_with = dataclasses.replace(chosen, intervals=_intervals(chosen, runs, paper, path))
    fits = [chosen_with if f is chosen else f for f in fits]
    lost = tuple(key for key, cases in runs.items() if cases is None)
    return Identification(fits, paper, float(horizon), velocities, lost, chosen_with, steps)


def write_identification(result, out_dir):
    """``identification.csv`` into ``out_dir``: every fit, its values, statistics and
    tests, and which one was chosen.

    Parameters
    ----------
    result : Identification
    out_dir : str or Path

    Returns
    -------
    Path

    Examples
    --------
    >>> import tempfile
    >>> r = identify(horizon=5.0, velocities=(0.0,), candidates=("lag",))
    >>> write_identification(r, tempfile.mkdtemp()).name
    'identification.csv'
    """
    path = Path(out_dir) / "identification.csv"
    rows = [{"settings": f.name, "chosen": f.name == result.chosen.name,
             "parameters": f.parameters, "rss_log": f"{f.rss:.6g}",
             "rms_log_residual": f"{f.rms:.4g}", "aicc": f"{f.aicc:.4g}",
             "f_tests": "; ".join(str(t) for t in result.tests(f)),
             "velocity_rad_s": f"{f.values['velocity']:g}", "sampled": f.values["sampled"],
             "offset_m": " ".join(f"{v:.4g}" for v in f.values.get("offset", ())),
             "lag_s": f"{f.values['lag']:.4g}" if "lag" in f.values else "",
             "intervals": "; ".join(f"{k} [{lo:.4g}, {hi:.4g}]"
                                    for k, (lo, hi) in f.intervals.items()),
             **{f"{k}_case{n}": f"{f.table[i, j]:.4g}" for i, n in enumerate(CASES)
                for j, k in enumerate(KEYS)}} for f in result.fits]  # fmt: skip
    write_rows(path, list(rows[0]), rows)
    return path


def identification_lines(result):
    """The identification's section of a summary (Markdown lines), the chosen fit first."""
    chosen = result.chosen
    caveat = ("" if result.horizon == 300.0 else f" The runs span {result.horizon:g} s, not "
              "the paper's 300 s: the fit is an indication only.")  # fmt: skip
    lines = ["## Which settings reproduce the paper's table?", "",
             "The paper's E_x is about 0.012 m and its E_z about 0.023 m in all five cases. "
             "Each candidate below, alone and in pairs, is fitted to the paper's table by "
             "least squares on log E of its 15 independent cells (E_x, E_y, E_z of five "
             "cases; E_t follows from them): an initial velocity of every joint "
             f"(runs at {', '.join(f'{v:g}' for v in result.velocities)} rad/s), a constant "
             "offset of the measured point, a lag of the target, the controller and observer "
             f"sampled at the paper's {PAPER_PERIOD:g} s.{caveat} Each added setting must "
             "earn its place: a fit is tested against each fit it extends by one setting "
             f"(nested-model F-test on the 15 cells, at {ALPHA:g}), and the model chosen is "
             "the smallest the data support, found by forward selection from the model as "
             "specified.", "",
             *(["Runs that lost the arm in some case, which no fit uses: "
                + ", ".join(f"{v:g} rad/s{' sampled' if sampled else ''}"
                            for v, sampled in result.lost) + ".", ""] if result.lost else []),
             "| settings | fitted values | numbers | RMS of log(ours / paper's) | AICc | "
             "F-tests against the fits it extends |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    for f in result.fits:
        tests = "; ".join(str(t) for t in result.tests(f)) or "-"
        name = f"**{f.name}** (chosen)" if f.name == chosen.name else f.name
        lines.append(f"| {name} | {_values(f)} | {f.parameters} | {f.rms:.4f} | {f.aicc:.1f} | "
                     f"{tests} |")  # fmt: skip
    lines += ["", "Forward selection: " + "; ".join(
        f"{t.big} {'supported' if t.supported else 'not supported'} ({t})"
        for t in result.steps) + ".", ""]  # fmt: skip
    intervals = ", ".join(f"{k} in [{_shown(k, lo)}, {_shown(k, hi)}]"
                          for k, (lo, hi) in chosen.intervals.items())  # fmt: skip
    lines += [f"Chosen: **{chosen.name}** ({_values(chosen)}), RMS {chosen.rms:.4f}"
              + (f"; {1 - ALPHA:.0%} profile intervals: {intervals}" if intervals else "")
              + ". Its residual per cell, log(ours / paper's):", "",
              "| case | " + " | ".join(KEYS) + " |", "|---|" + "---|" * len(KEYS)]  # fmt: skip
    for i, n in enumerate(CASES):
        lines.append(f"| {n} | " + " | ".join(f"{v:+.3f}" for v in chosen.residual[i]) + " |")
    lines += [
        "",
        "This is a study of the paper's numbers, not a change of the model: its "
        "defaults stay as the conventions specify them, and `fismc reproduce` runs those.",
        "",
    ]
    return lines


def _shown(name, value):
    return f"{value * 1000:.1f} mm" if name.startswith("offset") else f"{value:.3f} s"


def _values(fit):
    parts = []
    if "velocity" in fit.settings:
        parts.append(f"v = {fit.values['velocity']:g} rad/s")
    if "offset" in fit.settings:
        parts.append("o = (" + ", ".join(f"{v * 1000:.2f}" for v in fit.values["offset"]) + ") mm")
    if "lag" in fit.settings:
        parts.append(f"L = {fit.values['lag']:.3f} s")
    if "sampled" in fit.settings:
        parts.append(f"sampled at {PAPER_PERIOD:g} s" if fit.values["sampled"] else "continuous")
    return ", ".join(parts) or "-"

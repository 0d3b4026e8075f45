"""Which unpublished settings reproduce the pattern of the paper's Table 3?

The paper's E_x is about 0.012 m and its E_z about 0.023 m in all five cases, whatever
the controller and the disturbance, while ours differ from case to case and are
smaller. A setting common to every run would leave such a pattern. This study fits
candidate settings, alone and in pairs, to the paper's whole 5 x 4 table of E_x, E_y,
E_z, E_t (eq. 19) by least squares on the logarithms (every cell weighs as much
relatively), and reports each fit and the residual per cell of the best:

- ``velocity``: an initial joint velocity ``v`` on every joint (a grid of runs);
- ``offset``: a constant offset of the measured point, ``p + o`` against ``p_d`` (3
  numbers, fitted continuously on the runs);
- ``lag``: the target taken ``L`` s late, ``p_d(t - L)`` (fitted continuously);
- ``sampled``: the controller and observer sampled at the paper's 0.1 s
  (`fismc.systems.digital_case`), or not.

It is a study: whatever fits best, the model's defaults stay as the conventions specify
them, and `fismc reproduce` runs those.
"""

import itertools
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from ..blocks import circle_path, reference_block
from ..manipulator import Manipulator, paper_arm
from ..systems import case, digital_case, simulate_batch
from ..systems.cluster import using
from .csvfile import write_rows
from .metrics import TABLE3_PERIOD, sample_indices, signal
from .paper import PAPER_TABLE3

__all__ = ["CANDIDATES", "VELOCITIES", "Fit", "Identification", "identify",
           "write_identification", "identification_lines", "check_horizon",
           "MIN_HORIZON"]  # fmt: skip

#: The settings a fit may use.
CANDIDATES = ("velocity", "offset", "lag", "sampled")
#: The initial joint velocities of the runs, rad/s.
VELOCITIES = (0.0, 0.25, 0.5, 1.0)
#: The paper's sample period of its controller, s (Sec. 4).
PAPER_PERIOD = 0.1
KEYS = ("E_x", "E_y", "E_z", "E_t")
CASES = (1, 2, 3, 4, 5)


@dataclass(frozen=True)
class Fit:
    """One candidate's best fit.

    Attributes
    ----------
    settings : tuple of str
        Of `CANDIDATES` (empty: the model as specified).
    values : dict
        The fitted values: ``velocity`` rad/s, ``offset`` m (3), ``lag`` s, ``sampled``.
    table : ndarray, shape (5, 4)
        E_x ... E_t of cases 1-5 with those values, m.
    residual : ndarray, shape (5, 4)
        ``log(ours / paper's)`` per cell.
    """

    settings: tuple
    values: dict
    table: np.ndarray
    residual: np.ndarray

    @property
    def rms(self):
        """The root mean square of the log residuals (0.1: about 10 % per cell)."""
        return float(np.sqrt(np.mean(self.residual**2)))

    @property
    def name(self):
        return " + ".join(self.settings) or "as specified"


@dataclass(frozen=True)
class Identification:
    """Every candidate's fit, best first (`identify`).

    Attributes
    ----------
    fits : list of Fit
    paper : ndarray, shape (5, 4)
        The paper's Table 3, m.
    horizon : float
        Of each run, s (the paper's 300 s unless asked otherwise).
    velocities : tuple of float
        The initial velocities run, rad/s.
    lost : tuple of (float, bool)
        ``(velocity, sampled)`` of the runs where some case lost the arm (no fit uses
        them).

    Examples
    --------
    >>> r = identify(horizon=10.0, velocities=(0.0, 0.5), candidates=("lag",))
    >>> [f.name for f in r.fits], bool(r.best.rms <= r.fit(()).rms)
    (['lag', 'as specified'], True)
    """

    fits: list
    paper: np.ndarray
    horizon: float
    velocities: tuple = ()
    lost: tuple = ()

    @property
    def best(self):
        return self.fits[0]

    def fit(self, settings):
        """The fit of exactly ``settings`` (a tuple of `CANDIDATES`)."""
        return next(f for f in self.fits if set(f.settings) == set(settings))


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


def _fit(settings, runs, paper, path):
    """The best values of ``settings`` given the runs (``runs[(velocity, sampled)]``): the
    grid ones by trying each run, the continuous ones (`_BOUNDS`) by least squares."""
    target = np.log(paper)
    offset_on, lag_on = "offset" in settings, "lag" in settings
    low = [v for name in ("offset", "lag") if name in settings for v in _BOUNDS[name][0]]
    high = [v for name in ("offset", "lag") if name in settings for v in _BOUNDS[name][1]]

    def unpack(theta):
        return (theta[:3] if offset_on else np.zeros(3)), (theta[-1] if lag_on else 0.0)

    best = None
    for (velocity, sampled), grid_runs in runs.items():
        if (velocity and "velocity" not in settings) or (sampled and "sampled" not in settings):
            continue
        if grid_runs is None:
            continue

        def residual(theta, grid_runs=grid_runs):
            return (np.log(_table(grid_runs, path, *unpack(theta))) - target).ravel()

        theta = np.zeros(len(low))  # the values as specified: a fit is never worse than them
        if low:
            found = least_squares(residual, np.full(len(low), 1e-3), bounds=(low, high)).x
            if np.sum(residual(found) ** 2) < np.sum(residual(theta) ** 2):
                theta = found
        offset, lag = unpack(theta)
        table = _table(grid_runs, path, offset, lag)
        values = {"velocity": velocity, "sampled": sampled}
        if offset_on:
            values["offset"] = tuple(float(v) for v in offset)
        if lag_on:
            values["lag"] = float(lag)
        fit = Fit(tuple(settings), values, table, np.log(table) - target)
        if best is None or fit.rms < best.rms:
            best = fit
    return best


def identify(horizon=300.0, velocities=VELOCITIES, candidates=CANDIDATES, workers=None,
             progress=None, scheduler="local", address=None):  # fmt: skip
    """Fit the candidate settings, alone and in pairs, to the paper's Table 3.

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

    Returns
    -------
    Identification
        The fits best first, the model as specified among them.

    Examples
    --------
    >>> r = identify(horizon=10.0, velocities=(0.0,), candidates=("offset",))
    >>> r.best.name, len(r.best.values["offset"]), r.paper.shape
    ('offset', 3, (5, 4))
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
    paper = np.array([[getattr(PAPER_TABLE3[n], k) for k in KEYS] for n in CASES])
    combos = [()] + [(c,) for c in candidates] + list(itertools.combinations(candidates, 2))
    path = circle_path()
    fits = sorted((_fit(c, runs, paper, path) for c in combos), key=lambda f: f.rms)
    lost = tuple(key for key, cases in runs.items() if cases is None)
    return Identification(fits, paper, float(horizon), velocities, lost)


def write_identification(result, out_dir):
    """``identification.csv`` into ``out_dir``: every fit, its values and RMS residual.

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
    rows = [{"settings": f.name, "rms_log_residual": f"{f.rms:.4g}",
             "velocity_rad_s": f"{f.values['velocity']:g}", "sampled": f.values["sampled"],
             "offset_m": " ".join(f"{v:.4g}" for v in f.values.get("offset", ())),
             "lag_s": f"{f.values['lag']:.4g}" if "lag" in f.values else "",
             **{f"{k}_case{n}": f"{f.table[i, j]:.4g}" for i, n in enumerate(CASES)
                for j, k in enumerate(KEYS)}} for f in result.fits]  # fmt: skip
    write_rows(path, list(rows[0]), rows)
    return path


def identification_lines(result):
    """The identification's section of a summary (Markdown lines), best fit first."""
    best = result.best
    caveat = ("" if result.horizon == 300.0 else f" The runs span {result.horizon:g} s, not "
              "the paper's 300 s: the fit is an indication only.")  # fmt: skip
    lines = ["## Which settings reproduce the paper's table?", "",
             "The paper's E_x is about 0.012 m and its E_z about 0.023 m in all five cases. "
             "Each candidate below, alone and in pairs, is fitted to the paper's 5 x 4 table "
             "(least squares on log E, every cell alike): an initial velocity of every joint "
             f"(runs at {', '.join(f'{v:g}' for v in result.velocities)} rad/s), a constant "
             "offset of the measured point, a lag of the target, the controller and observer "
             f"sampled at the paper's {PAPER_PERIOD:g} s.{caveat}", "",
             *(["Runs that lost the arm in some case, which no fit uses: "
                + ", ".join(f"{v:g} rad/s{' sampled' if sampled else ''}"
                            for v, sampled in result.lost) + ".", ""] if result.lost else []),
             "| settings | fitted values | RMS of log(ours / paper's) |",
             "|---|---|---|"]  # fmt: skip
    for f in result.fits:
        lines.append(f"| {f.name} | {_values(f)} | {f.rms:.3f} |")
    lines += ["", f"Best: **{best.name}** ({_values(best)}), RMS {best.rms:.3f}. Its residual "
              "per cell, log(ours / paper's):", "",
              "| case | " + " | ".join(KEYS) + " |", "|---|" + "---|" * len(KEYS)]  # fmt: skip
    for i, n in enumerate(CASES):
        lines.append(f"| {n} | " + " | ".join(f"{v:+.3f}" for v in best.residual[i]) + " |")
    lines += [
        "",
        "This is a study of the paper's numbers, not a change of the model: its "
        "defaults stay as the conventions specify them, and `fismc reproduce` runs those.",
        "",
    ]
    return lines


def _values(fit):
    parts = []
    if "velocity" in fit.settings:
        parts.append(f"v = {fit.values['velocity']:g} rad/s")
    if "offset" in fit.settings:
        parts.append("o = (" + ", ".join(f"{v * 1000:.1f}" for v in fit.values["offset"]) + ") mm")
    if "lag" in fit.settings:
        parts.append(f"L = {fit.values['lag']:.3f} s")
    if "sampled" in fit.settings:
        parts.append(f"sampled at {PAPER_PERIOD:g} s" if fit.values["sampled"] else "continuous")
    return ", ".join(parts) or "-"

"""Sensitivity of Table 3 to the model's settings, published or not (conventions §3, §6).

The tube radius and wall (not published), the drag and added-mass coefficients
(published, Sec. 4: C_D = 1.05, C_M = 0.8), an initial joint velocity, the solver step
and a lag of the target in the metric (none published) are each moved about the model's
value, read from the model itself; the derivatives of E_x, E_y, E_z, E_t (eq. 19) are
central differences of whole runs (the metrics are functionals of a non-smooth
trajectory: the model's exact Jacobians do not carry through the observer's ``sign``).
A scan over a physically plausible range of each then tests, rather than guesses, which
could raise our E_z to the paper's: against the paper's 300-s number, which a run of
another horizon is compared with only as an indication (`SensitivityResult.comparable`).
`fismc.studies.identification` asks the question the whole table raises.
"""

import csv
import dataclasses
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..analysis.metrics import sample_indices, signal
from ..blocks import reference_block
from ..manipulator import Manipulator, paper_arm
from ..reproduction.paper import PAPER_TABLE3
from ..systems import SolverOptions, simulate
from ..systems import case as make_case
from ..systems.cluster import check_scheduler, dask_map
from .identification import check_horizon

__all__ = ["Setting", "SETTINGS", "PAPER_HORIZON", "SensitivityResult", "sensitivity",
           "write_sensitivity"]  # fmt: skip

#: The horizon of the paper's Table 3, s.
PAPER_HORIZON = 300.0


@dataclass(frozen=True)
class Setting:
    """One setting the study moves.

    Attributes
    ----------
    description, unit : str
    published : str
        Where the paper gives its value ("Sec. 4"), or "" where it does not.
    steps : tuple of float
        The two values of the central difference, as multiples of the model's value
        (``relative``) or added to it.
    relative : bool
    scan : tuple of float
        The values scanned: a physically plausible range.

    Examples
    --------
    >>> SETTINGS["C_D"].published, SETTINGS["C_D"].ours, SETTINGS["C_D"].step_values
    ('Sec. 4', 1.05, (0.945, 1.155))
    """

    description: str
    unit: str
    published: str
    steps: tuple
    relative: bool
    scan: tuple
    read: object  # () -> the model's own value

    @property
    def ours(self):
        """The model's value, read from the model (`paper_arm`, `case`, `SolverOptions`)."""
        return float(self.read())

    @property
    def step_values(self):
        v = self.ours
        return tuple(round(v * k if self.relative else v + k, 12) for k in self.steps)


def _arm(name):
    return lambda: getattr(paper_arm(), name)


def _start_velocity():
    """The largest dtheta(0) of the paper's start (0: it starts at rest)."""
    c = make_case(5, T=1.0)
    rows = [i for i, lbl in enumerate(c.system.state_labels) if lbl.startswith("plant_dtheta[")]
    return float(np.abs(c.x0[rows]).max())


SETTINGS = {
    "radius": Setting("outer radius of the link tubes", "m", "", (0.9, 1.1), True,
                      (0.05, 0.1, 0.15, 0.2), _arm("radius")),
    "wall": Setting("wall thickness of the tubes", "m", "", (0.8, 1.2), True,
                    (0.002, 0.01, 0.03, 0.05), _arm("wall")),
    "C_D": Setting("drag coefficient", "1", "Sec. 4", (0.9, 1.1), True,
                   (0.6, 1.05, 1.5, 2.0), _arm("C_D")),
    "C_M": Setting("added-mass coefficient", "1", "Sec. 4", (0.9, 1.1), True,
                   (0.5, 0.8, 1.0, 1.5), _arm("C_M")),
    "initial_velocity": Setting("dtheta(0) of every joint", "rad/s", "", (0.0, 0.01), False,
                                (0.0, 0.1, 0.3, 0.5, 1.0), _start_velocity),
    "dt": Setting("solver step", "s", "", (0.5, 2.0), True, (0.01, 0.025, 0.05, 0.1),
                  lambda: SolverOptions().dt),
    "lag": Setting("lag of the target in the metric", "s", "", (0.0, 0.1), False,
                   (0.0, 0.1, 0.5, 1.0), lambda: 0.0),
}  # fmt: skip
KEYS = ("E_x", "E_y", "E_z", "E_t")


def _metrics(response, lag=0.0, period=0.1):
    """E_x, E_y, E_z, E_t of eq. (19), the target taken ``lag`` s late."""
    time = np.asarray(response.time)
    n = int(np.floor((time[-1] - time[0]) / period + 1e-9))
    idx = sample_indices(time, n, period)
    shift = int(round(lag / period))
    p, p_d = signal(response, "p"), signal(response, "p_d")
    e = p[:, idx] - p_d[:, np.maximum(idx - shift, 0)]
    E = np.sqrt(np.sum(e**2, axis=1) / n)
    return dict(zip(KEYS, (*E, float(np.sqrt(np.sum(E**2)))), strict=True))


def _metrics_of(run, key):
    """``run.metrics(name, value)`` of one Dask task."""
    return run.metrics(*key)


class _Runner:
    """Runs of one case that differ in one setting; the reference is tabulated once, and
    the settings of the metric alone (the lag) reuse the run at the model's settings."""

    def __init__(self, number, horizon):
        self.number, self.horizon = number, horizon
        self.reference = reference_block(Manipulator(paper_arm()), horizon=horizon)
        self._base = None

    def metrics(self, name, value):
        if name == "lag":
            return _metrics(self.response("dt", SETTINGS["dt"].ours), lag=value)
        return _metrics(self.response(name, value))

    def response(self, name, value):
        base = name == "dt" and value == SETTINGS["dt"].ours
        if base and self._base is not None:
            return self._base
        params = paper_arm()
        if name in ("radius", "wall", "C_D", "C_M"):
            params = dataclasses.replace(params, **{name: value})
        c = make_case(self.number, arm=Manipulator(params), T=self.horizon,
                      reference=self.reference)  # fmt: skip
        x0 = c.x0.copy()
        if name == "initial_velocity":
            rows = [i for i, lbl in enumerate(c.system.state_labels)
                    if lbl.startswith("plant_dtheta[")]  # fmt: skip
            x0[rows] += value
        response = simulate(c, x0=x0, dt=value if name == "dt" else SETTINGS["dt"].ours)
        if base:
            self._base = response
        return response


@dataclass(frozen=True)
class SensitivityResult:
    """The base metrics, the derivatives and the scans.

    Attributes
    ----------
    base : dict
        E_x ... E_t at our settings.
    derivatives : dict
        name -> {E_x: dE/dp, ...} (central differences; one-sided from a value at 0).
    low, high : dict
        name -> the metrics at our value minus and plus the step.
    scans : dict
        name -> list of (value, E_z) over the scanned range.
    target : float
        The paper's E_z the scans are tested against, m (over its 300 s).
    horizon : float
        Of each run, s.

    Examples
    --------
    >>> r = sensitivity(5, horizon=5.0, settings=["lag"])
    >>> r.ranking(), r.reaches("lag"), r.target, r.comparable
    (['lag'], False, 0.0231, False)
    """

    base: dict
    derivatives: dict
    low: dict
    high: dict
    scans: dict
    target: float
    horizon: float = PAPER_HORIZON

    @property
    def comparable(self):
        """Whether the runs span the paper's 300 s, so that E_z compares with its number."""
        return self.horizon == PAPER_HORIZON

    def caveat(self):
        """ "" over the paper's horizon, else the sentence that says the comparison is not
        like for like."""
        if self.comparable:
            return ""
        return (
            f"The runs span {self.horizon:g} s, not the paper's {PAPER_HORIZON:g} s: "
            "their E_z is compared with the paper's 300-s number as an indication only."
        )

    def reaches(self, name):
        """Whether some value of the scan of ``name`` brings E_z to the paper's (over the
        paper's horizon only where `comparable`)."""
        return any(ez >= self.target for _, ez in self.scans[name])

    def ranking(self):
        """Settings by the size of their change of E_z over one step, largest first."""
        return sorted(self.derivatives,
                      key=lambda n: -abs(self.high[n]["E_z"] - self.low[n]["E_z"]))  # fmt: skip


def sensitivity(case=5, horizon=PAPER_HORIZON, settings=None, progress=None, scheduler="local",
                address=None):  # fmt: skip
    """Derivatives of Table 3 with respect to the model's settings, and E_z scans.

    Parameters
    ----------
    case : int
        One of the paper's cases.
    horizon : float
        Of each run, s.
    settings : list of str, optional
        Names of `SETTINGS` (all by default).
    progress : callable, optional
        ``progress(done, total)`` after each run.
    scheduler : {"local", "dask"}
        This process, or Dask workers (`fismc.systems.cluster`): the same numbers.
    address : str, optional
        A Dask scheduler (``tcp://HOST:PORT``); a ``LocalCluster`` is started without one.

    Returns
    -------
    SensitivityResult

    Examples
    --------
    >>> r = sensitivity(5, horizon=10.0, settings=["lag", "C_D"])
    >>> sorted(r.derivatives), bool(r.derivatives["lag"]["E_x"] > 0)
    (['C_D', 'lag'], True)
    """
    names = list(SETTINGS) if settings is None else list(settings)
    unknown = [n for n in names if n not in SETTINGS]
    if unknown:
        raise ValueError(f"settings must be among {sorted(SETTINGS)}, got {unknown}")
    check_horizon(horizon)
    check_scheduler(scheduler, address)
    run = _Runner(case, horizon)
    base = run.metrics("dt", SETTINGS["dt"].ours)
    wanted = list(dict.fromkeys((name, v) for name in names
                                for v in (*SETTINGS[name].step_values, *SETTINGS[name].scan)
                                if v != SETTINGS[name].ours))  # fmt: skip
    found = {}

    def arrived(k, metrics):
        found[wanted[k]] = metrics
        if progress is not None:
            progress(len(found), len(wanted))

    if scheduler == "dask":
        dask_map(_metrics_of, wanted, address, shared=(run,), on_result=arrived)
    else:
        # two runs at once: the compiled steps release the GIL
        with ThreadPoolExecutor(max_workers=2) as pool:
            futures = {pool.submit(run.metrics, *key): k for k, key in enumerate(wanted)}
            for future in as_completed(futures):
                arrived(futures[future], future.result())

    def at(name, value):
        return base if value == SETTINGS[name].ours else found[(name, value)]

    derivatives, low, high, scans = {}, {}, {}, {}
    for name in names:
        a, b = SETTINGS[name].step_values
        low[name], high[name] = at(name, a), at(name, b)
        derivatives[name] = {k: (high[name][k] - low[name][k]) / (b - a) for k in KEYS}
        scans[name] = [(v, at(name, v)["E_z"]) for v in SETTINGS[name].scan]
    target = PAPER_TABLE3[case].E_z if case in PAPER_TABLE3 else np.nan
    return SensitivityResult(base, derivatives, low, high, scans, float(target), float(horizon))


def write_sensitivity(result, out_dir, identification=None):
    """``derivatives.csv``, ``tornado.png`` and ``summary.md`` into ``out_dir``, and with an
    ``identification`` its ``identification.csv`` and section of the summary.

    Parameters
    ----------
    result : SensitivityResult
    out_dir : str or Path
    identification : fismc.studies.identification.Identification, optional

    Returns
    -------
    list of Path

    Examples
    --------
    >>> import tempfile
    >>> r = sensitivity(5, horizon=5.0, settings=["lag"])
    >>> [p.name for p in write_sensitivity(r, tempfile.mkdtemp())]
    ['derivatives.csv', 'tornado.png', 'summary.md']
    """
    from matplotlib.figure import Figure

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    names = [n for n in result.ranking() if n in result.derivatives]
    with open(out / "derivatives.csv", "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["setting", "unit", "ours", "published", *(f"d{k}" for k in KEYS),
                    "reaches_paper_E_z", "horizon_s"])  # fmt: skip
        for n in names:
            d = [f"{result.derivatives[n][k]:.6g}" for k in KEYS]
            w.writerow([n, SETTINGS[n].unit, f"{SETTINGS[n].ours:g}",
                        SETTINGS[n].published or "no", *d, result.reaches(n),
                        f"{result.horizon:g}"])  # fmt: skip
    fig = Figure(figsize=(8, 0.6 * len(names) + 1.5))
    ax = fig.subplots()
    base = result.base["E_z"]
    for k, n in enumerate(reversed(names)):
        lo, hi = result.low[n]["E_z"] - base, result.high[n]["E_z"] - base
        ax.barh(k, hi, color="tab:red", alpha=0.8)
        ax.barh(k, lo, color="tab:blue", alpha=0.8)
    ax.set_yticks(range(len(names)), [_label(n) for n in reversed(names)])
    ax.axvline(0, color="k", lw=0.8)
    ax.set_xlabel("change of E_z over one step down (blue) and up (red), m")
    ax.set_title(f"Sensitivity of E_z over {result.horizon:g} s (ours {base:.4g} m; the "
                 f"paper's {result.target:.3g} m over 300 s)")  # fmt: skip
    fig.tight_layout()
    fig.savefig(out / "tornado.png", dpi=110)
    lines = ["# Sensitivity of Table 3 to the model's settings", "",
             f"E_z of case 5 at the model's settings over {result.horizon:g} s: {base:.4g} m; "
             f"the paper's over 300 s: {result.target:.4g} m. {result.caveat()}".rstrip(), "",
             "Each setting's value is read from the model; C_D and C_M are the paper's own "
             "(Sec. 4), the others it does not publish.", "",
             "| setting | ours | published | dE_x | dE_y | dE_z | dE_t | scanned | "
             "largest E_z of the scan | reaches the paper's |",
             "|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for n in names:
        d, st = result.derivatives[n], SETTINGS[n]
        top = max(ez for _, ez in result.scans[n])
        scanned, reaches = f"{min(st.scan):g}-{max(st.scan):g}", result.reaches(n)
        lines.append(f"| {n} ({st.unit}) | {st.ours:g} | {st.published or 'no'} | "
                     + " | ".join(f"{d[k]:.3g}" for k in KEYS)
                     + f" | {scanned} | {top:.4g} | {'yes' if reaches else 'no'} |")  # fmt: skip
    lines += ["", "![tornado chart](tornado.png)", ""]
    paths = [out / "derivatives.csv", out / "tornado.png", out / "summary.md"]
    if identification is not None:
        from .identification import identification_lines, write_identification

        paths.insert(2, write_identification(identification, out))
        lines += identification_lines(identification)
    (out / "summary.md").write_text("\n".join(lines))
    return paths


def _label(name):
    st = SETTINGS[name]
    return f"{name} ({st.description}; {'published' if st.published else 'not published'})"

"""Sensitivity of Table 3 to the settings the paper does not publish (conventions §3, §6).

The tube radius and wall, the drag and added-mass coefficients, an initial joint
velocity, the solver step and a lag of the target in the metric are each moved about
our value; the derivatives of E_x, E_y, E_z, E_t (eq. 19) are central differences of
whole runs (the metrics are functionals of a non-smooth trajectory: the model's exact
Jacobians do not carry through the observer's ``sign``). A scan over a plausible range
of each then tests, rather than guesses, which could raise our E_z to the paper's.
"""

import csv
import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..blocks import reference_block
from ..manipulator import Manipulator, paper_arm
from ..systems import case as make_case
from ..systems import simulate
from .metrics import sample_indices, signal
from .paper import PAPER_TABLE3

__all__ = ["SETTINGS", "SensitivityResult", "sensitivity", "write_sensitivity"]

#: name -> (description, unit, our value, the values of its difference, the scanned values)
SETTINGS = {
    "radius": ("outer radius of the link tubes", "m", 0.10, (0.09, 0.11), (0.05, 0.1, 0.15, 0.2)),
    "wall": ("wall thickness of the tubes", "m", 0.01, (0.008, 0.012), (0.002, 0.01, 0.03, 0.05)),
    "C_D": ("drag coefficient", "1", 1.2, (1.1, 1.3), (0.5, 1.2, 1.8, 2.4)),
    "C_M": ("added-mass coefficient", "1", 0.8, (0.7, 0.9), (0.2, 0.8, 1.2, 1.6)),
    "initial_velocity": ("dtheta(0) of every joint", "rad/s", 0.0, (0.0, 0.01),
                         (0.0, 0.1, 0.3, 0.5)),
    "dt": ("solver step", "s", 0.05, (0.025, 0.1), (0.01, 0.025, 0.05, 0.1)),
    "lag": ("lag of the target in the metric", "s", 0.0, (0.0, 0.1), (0.0, 0.1, 0.5, 1.0)),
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


class _Runner:
    """Runs of one case that differ in one setting; the reference is tabulated once."""

    def __init__(self, number, horizon):
        self.number, self.horizon = number, horizon
        self.reference = reference_block(Manipulator(paper_arm()), horizon=horizon)

    def metrics(self, name, value):
        arm_fields = {"radius", "wall", "C_D", "C_M"}
        params = paper_arm()
        if name in arm_fields:
            params = dataclasses.replace(params, **{name: value})
        c = make_case(self.number, arm=Manipulator(params), T=self.horizon,
                      reference=self.reference)  # fmt: skip
        x0 = c.x0.copy()
        if name == "initial_velocity":
            rows = [i for i, lbl in enumerate(c.system.state_labels)
                    if lbl.startswith("plant_dtheta[")]  # fmt: skip
            x0[rows] += value
        dt = value if name == "dt" else SETTINGS["dt"][2]
        response = simulate(c, x0=x0, dt=dt)
        return _metrics(response, lag=value if name == "lag" else 0.0)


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
        The paper's E_z the scans are tested against, m.

    Examples
    --------
    >>> r = sensitivity(5, horizon=5.0, settings=["lag"])
    >>> r.ranking(), r.reaches("lag"), r.target
    (['lag'], False, 0.0231)
    """

    base: dict
    derivatives: dict
    low: dict
    high: dict
    scans: dict
    target: float

    def reaches(self, name):
        """Whether some value of the scan of ``name`` brings E_z to the paper's."""
        return any(ez >= self.target for _, ez in self.scans[name])

    def ranking(self):
        """Settings by the size of their change of E_z over one step, largest first."""
        return sorted(self.derivatives,
                      key=lambda n: -abs(self.high[n]["E_z"] - self.low[n]["E_z"]))  # fmt: skip


def sensitivity(case=5, horizon=300.0, settings=None):
    """Derivatives of Table 3 with respect to the unpublished settings, and E_z scans.

    Parameters
    ----------
    case : int
        One of the paper's cases.
    horizon : float
        Of each run, s.
    settings : list of str, optional
        Names of `SETTINGS` (all by default).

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
    run = _Runner(case, horizon)
    base = run.metrics("dt", SETTINGS["dt"][2])
    derivatives, low, high, scans = {}, {}, {}, {}
    for name in names:
        _, _, ours, (a, b), scan = SETTINGS[name]
        low[name], high[name] = (base if a == ours else run.metrics(name, a)), run.metrics(name, b)
        derivatives[name] = {k: (high[name][k] - low[name][k]) / (b - a) for k in KEYS}
        scans[name] = [(v, base["E_z"] if v == ours else run.metrics(name, v)["E_z"])
                       for v in scan]  # fmt: skip
    target = PAPER_TABLE3[case].E_z if case in PAPER_TABLE3 else np.nan
    return SensitivityResult(base, derivatives, low, high, scans, float(target))


def write_sensitivity(result, out_dir):
    """``derivatives.csv``, ``tornado.png`` and ``summary.md`` into ``out_dir``.

    Parameters
    ----------
    result : SensitivityResult
    out_dir : str or Path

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
        w.writerow(["setting", "unit", "ours", *(f"d{k}" for k in KEYS), "reaches_paper_E_z"])
        for n in names:
            d = [f"{result.derivatives[n][k]:.6g}" for k in KEYS]
            w.writerow([n, SETTINGS[n][1], SETTINGS[n][2], *d, result.reaches(n)])
    fig = Figure(figsize=(8, 0.6 * len(names) + 1.5))
    ax = fig.subplots()
    base = result.base["E_z"]
    for k, n in enumerate(reversed(names)):
        lo, hi = result.low[n]["E_z"] - base, result.high[n]["E_z"] - base
        ax.barh(k, hi, color="tab:red", alpha=0.8)
        ax.barh(k, lo, color="tab:blue", alpha=0.8)
    ax.set_yticks(range(len(names)), [f"{n} ({SETTINGS[n][0]})" for n in reversed(names)])
    ax.axvline(0, color="k", lw=0.8)
    ax.set_xlabel("change of E_z over one step down (blue) and up (red), m")
    ax.set_title(f"Sensitivity of E_z (ours {base:.4g} m; the paper's {result.target:.3g} m)")
    fig.tight_layout()
    fig.savefig(out / "tornado.png", dpi=110)
    lines = ["# Sensitivity of Table 3 to the unpublished settings", "",
             f"E_z at our settings: {base:.4g} m; the paper's: {result.target:.4g} m.", "",
             "| setting | ours | dE_x | dE_y | dE_z | dE_t | largest E_z of the scan | "
             "reaches the paper's |", "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for n in names:
        d = result.derivatives[n]
        top = max(ez for _, ez in result.scans[n])
        lines.append(f"| {n} ({SETTINGS[n][1]}) | {SETTINGS[n][2]:g} | "
                     + " | ".join(f"{d[k]:.3g}" for k in KEYS)
                     + f" | {top:.4g} | {'yes' if result.reaches(n) else 'no'} |")  # fmt: skip
    lines += ["", "![tornado chart](tornado.png)", ""]
    (out / "summary.md").write_text("\n".join(lines))
    return [out / "derivatives.csv", out / "tornado.png", out / "summary.md"]

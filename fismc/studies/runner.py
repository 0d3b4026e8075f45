"""The robustness studies as sections of the reproduction report (``fismc reproduce --studies``).

Each study writes its own folder under ``studies/`` (CSV, figures, ``summary.md``,
as its ``fismc study`` command does) and gives the report a section: its
finding in numbers, its figure and a pointer to its summary.
"""

import functools
from dataclasses import dataclass
from pathlib import Path

from ..systems import COMPARED
from .identification import identify
from .montecarlo import montecarlo, quantiles, write_study
from .sampled_data import sampled_data, write_sampled_data
from .selection import ALPHA
from .sensitivity import sensitivity, write_sensitivity
from .settling import settling, write_settling

__all__ = ["STUDIES", "StudySection", "run_studies"]


@dataclass(frozen=True)
class StudySection:
    """A study's section of the report.

    Attributes
    ----------
    title : str
    text : str
        Its finding, with the numbers.
    figure : Path
    summary : Path
        Its ``summary.md``.

    Examples
    --------
    >>> StudySection("Fixed-time settling", "T_max = 16.34 s.", Path("s.png"), Path("s.md")).text
    'T_max = 16.34 s.'
    """

    title: str
    text: str
    figure: Path
    summary: Path


def _finished(result):
    """``result``, or Ctrl-C raised again where the study stopped early: the studies of a
    report stop at once, and the report is not written as if complete."""
    if result.interrupted:
        raise KeyboardInterrupt
    return result


def _montecarlo(folder, runs, progress):
    result = _finished(montecarlo(runs, horizon=60.0, case=5, progress=progress))
    paths = write_study(result, folder, ["fismc", "study", "montecarlo", "--runs", str(runs),
                                         "--out", str(folder)])  # fmt: skip
    worst, e_t = result.worst(), "/".join(quantiles(result.column("E_t")))
    text = (f"Case 5 over {runs} runs of 60 s, delta in [0, 0.2] and a current of up to 0.2 m/s "
            f"in a random heading: E_t 5 %/median/95 % = {e_t} m; worst run {worst['run']} "
            f"(E_t = {float(worst['E_t']):.4g} m).")  # fmt: skip
    return StudySection("Monte Carlo over plants and currents", text, paths[1], paths[2])


def _sensitivity(folder, progress):
    # in percent: the sensitivity's runs the first half, the identification's the second
    result = sensitivity(5, horizon=300.0, progress=lambda k, n: progress(50 * k // n, 100))
    fit = identify(300.0, progress=lambda k, n: progress(50 + 50 * k // n, 100))
    paths = write_sensitivity(result, folder, fit)
    ranking = result.ranking()
    reach = [n for n in ranking if result.reaches(n)]
    text = (f"Case 5 over 300 s, E_z = {result.base['E_z']:.4g} m against the paper's "
            f"{result.target:.4g} m. Settings by their effect on E_z: {', '.join(ranking)}. "
            "Within the scanned ranges, "
            + (f"{', '.join(reach)} bring E_z to the paper's." if reach else
               "none brings E_z to the paper's.")
            + f" Fitted to the paper's Table 3, the smallest model the data support (F-tests "
            f"at {ALPHA:g}) is {fit.chosen.name} (RMS of log(ours / paper's) "
            f"{fit.chosen.rms:.3f}, against {fit.fit(()).rms:.3f} as specified); the "
            "model's defaults stay as specified.")  # fmt: skip
    return StudySection("Sensitivity and what reproduces the paper's table", text, paths[1],
                        paths[-1])  # fmt: skip


def _settling(folder, progress):
    result = settling(progress=progress)
    paths = write_settling(result, folder)
    return StudySection("Fixed-time settling", result.verdict(), paths[1], paths[2])


def _sampled(folder, jobs, progress):
    result = _finished(sampled_data(jobs=jobs, progress=progress))
    paths = write_sampled_data(result, folder)
    text = ("Controller and observer sampled behind a zero-order hold (60-s runs, no noise), "
            "against the ±0.01 m band after 10 s: "
            + "; ".join(result.finding(name) for name in COMPARED) + ".")  # fmt: skip
    return StudySection("Sampled-data control", text, paths[1], paths[2])


#: The studies `run_studies` runs, in order.
STUDIES = ("montecarlo", "sensitivity", "settling", "sampled")


def run_studies(out_dir, runs=200, jobs=1, progress=None, only=None):
    """Run the studies into ``out_dir/studies/`` and return their report sections.

    Parameters
    ----------
    out_dir : str or Path
    runs : int
        Of the Monte Carlo study.
    jobs : int
        Processes of the sampled-data study.
    progress : callable, optional
        ``progress(name, done, total)`` as each study starts (``done = 0``) and goes on.
    only : sequence of str, optional
        Names of `STUDIES` to run (all by default; together they take minutes,
        most of it the sampled-data study's 1-ms runs).

    Returns
    -------
    list of StudySection

    Examples
    --------
    >>> import tempfile
    >>> [section] = run_studies(tempfile.mkdtemp(), runs=4, only=["montecarlo"])
    >>> section.title, section.figure.name, section.text.startswith("Case 5 over 4 runs")
    ('Monte Carlo over plants and currents', 'figures.png', True)
    """
    names = list(STUDIES) if only is None else list(only)
    unknown = [n for n in names if n not in STUDIES]
    if unknown:
        raise ValueError(f"only must name studies among {list(STUDIES)}, got {unknown}")
    base = Path(out_dir) / "studies"
    steps = {"montecarlo": lambda each: _montecarlo(base / "montecarlo", runs, each),
             "sensitivity": lambda each: _sensitivity(base / "sensitivity", each),
             "settling": lambda each: _settling(base / "settling", each),
             "sampled": lambda each: _sampled(base / "sampled", jobs, each)}  # fmt: skip
    sections = []
    for name in names:
        each = functools.partial(progress or _quiet, name)
        each(0, 1)
        sections.append(steps[name](each))
    return sections


def _quiet(name, done, total):
    """No progress shown."""

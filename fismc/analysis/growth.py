"""How a settling time grows with the scale of the start: which laws the runs reject.

A fixed-time law (Lemma 1) bounds the settling time over every start; a finite-time law
that is not fixed-time (eq. 14, ``tau_r |s_0|^(1/3)``) grows as a power of the start; an
asymptotic (exponential) law reaches a band in a time that grows as the log of the
start. Times measured at scales ``k`` of the start tell them apart only as far as the
runs reach: over four decades a bounded law like ``3.3 + 10 (1 - e^(-k/10))`` and a
power law trace the same rising curve. So each law's form is fitted to the times above
the floor (the scales where the start itself does not yet count), and a kind is named
only where the others are rejected:

==============  ==============================================  =======================
law             form (k: the scale of the start)                kind
==============  ==============================================  =======================
``saturating``  ``a + b (1 - exp(-k / c))``, b >= 0, c within   bounded (fixed-time)
                the scales run
``power``       ``a + b k^q``, b >= 0, q in [0.1, 3]             unbounded (finite-time)
``log``         ``a + b log k``                                  unbounded (asymptotic)
==============  ==============================================  =======================

No finite set of runs excludes a bound beyond its largest start, nor a bound that a
power's rise hides: so the bounded law must level off within the scales run (its ``c``
among them), and each verdict holds "as far as the data go". A law is rejected when
its residual is more than the measurement error explains: its sum of squares above
``sigma^2 chi2_0.95(n - p)`` (``p`` its numbers), with ``sigma^2`` the larger of the
time resolution's ``resolution^2 / 12`` (times are read off samples) and the best law's
residual variance. The power's exponent is kept in [0.1, 3]: a power of exponent going
to 0 becomes the log, and no run can tell them apart.
"""

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

__all__ = ["LAWS", "BOUNDED", "LawFit", "Growth", "growth", "FLOOR"]

#: The laws, by name (the module docstring's table).
LAWS = ("saturating", "power", "log")
#: The laws whose times are bounded over every start; the others grow without bound.
BOUNDED = ("saturating",)
#: The time by which a start must settle later than the smallest one to be above the
#: floor, s (half the runs' output period of 0.1 s).
FLOOR = 0.05
#: The fewest times above the floor that a three-number law is fitted to.
MIN_POINTS = 5
_EXPONENTS = np.geomspace(0.1, 3.0, 120)


@dataclass(frozen=True)
class LawFit:
    """One law fitted to the times: its numbers, residual and whether it is rejected.

    Attributes
    ----------
    name : str
        Of `LAWS`.
    values : tuple of float
        ``(a, b)`` and ``c`` or ``q`` where the law has it.
    rss : float
        Sum of squared residuals, s².
    rejected : bool
    """

    name: str
    values: tuple
    rss: float
    rejected: bool


@dataclass(frozen=True)
class Growth:
    """What times over scales of the start show (`growth`).

    Attributes
    ----------
    kind : str
        ``"fixed-time"`` (only bounded laws fit), ``"finite-time"`` (only the power),
        ``"asymptotic"`` (only the log), ``"unbounded"`` (the power and the log fit, no
        bounded law), ``"consistent with both"`` (a bounded and an unbounded law fit),
        ``"undetermined"`` (too few times above the floor) or ``"none"`` (a run never
        settles).
    fits : tuple of LawFit
    points : int
        The times above the floor that were fitted.
    reason : str
        Why, in words.
    """

    kind: str
    fits: tuple = ()
    points: int = 0
    reason: str = ""

    def fit(self, name):
        """The `LawFit` of law ``name``."""
        return next(f for f in self.fits if f.name == name)


def _linear(basis, times):
    """Least squares of ``times`` on ``[1, basis]`` with the slope >= 0: ``(a, b, rss)``."""
    A = np.column_stack((np.ones_like(basis), basis))
    (a, b), *_ = np.linalg.lstsq(A, times, rcond=None)
    if b < 0:  # the constraint binds: a constant
        a, b = float(np.mean(times)), 0.0
    return float(a), float(b), float(np.sum((a + b * basis - times) ** 2))


def _fit(name, k, times):
    """``(values, rss)`` of law ``name``: the nonlinear number on a fine grid, the linear
    ones by least squares at each."""
    if name == "log":
        a, b, rss = _linear(np.log(k), times)
        return (a, b), rss
    if name == "saturating":  # levelling off within the scales run
        trials = [(_linear(1.0 - np.exp(-k / c), times), c)
                  for c in np.geomspace(k.min(), k.max(), 240)]  # fmt: skip
    else:  # power
        trials = [(_linear(k**q, times), q) for q in _EXPONENTS]
    (a, b, rss), extra = min(trials, key=lambda t: t[0][2])
    return (a, b, float(extra)), rss


def growth(scales, times, resolution=0.1):
    """Fit each law of `LAWS` to times measured over scales of the start, and name the
    kind of convergence the others' rejection leaves (module docstring).

    Parameters
    ----------
    scales, times : array_like
        Increasing scales ``k > 0``, and the times, s (NaN: never).
    resolution : float
        The step the times are read at, s (the runs' output period).

    Returns
    -------
    Growth

    Examples
    --------
    Times read to 0.1 s over four decades of k: a law bounded at 13.3 s that levels off
    within them, eq. (14)'s cube root, and a bounded law whose bend lies beyond the runs
    (within them it rises as k does, as a power would: no run can see its bound):

    >>> k = np.logspace(-3, 1, 9)
    >>> read = lambda t: np.round(t, 1)
    >>> growth(k, read(3.3 + 10 * (1 - np.exp(-k / 10)))).kind
    'fixed-time'
    >>> growth(k, read(1 + 2 * k ** (1 / 3))).kind
    'finite-time'
    >>> growth(k, read(3.3 + 100 * (1 - np.exp(-k / 100)))).kind
    'finite-time'

    Where the times rise by a few steps of their resolution, a bounded law and a power
    both fit:

    >>> growth(k, read(3.3 + 0.6 * (1 - np.exp(-k / 3)))).kind
    'consistent with both'
    """
    k, t = np.asarray(scales, float), np.asarray(times, float)
    if np.isnan(t).any():
        return Growth("none", reason="a run does not settle within its horizon")
    rising = np.flatnonzero(t > t[0] + FLOOR)
    start = max(int(rising[0]) - 1, 0) if rising.size else k.size
    k, t = k[start:], t[start:]
    if k.size < MIN_POINTS or np.any(k <= 0):
        return Growth("undetermined", points=int(k.size), reason=(
            f"{k.size} times rise above the floor the start itself sets; the laws need "
            f"{MIN_POINTS}"))  # fmt: skip
    found = {name: _fit(name, k, t) for name in LAWS}
    numbers = {name: len(values) for name, (values, _) in found.items()}
    best = min(found, key=lambda name: found[name][1] / (k.size - numbers[name]))
    variance = max(resolution**2 / 12,
                   found[best][1] / (k.size - numbers[best]))  # fmt: skip
    fits = tuple(
        LawFit(name, tuple(float(v) for v in values), rss,
               rss > variance * stats.chi2.ppf(0.95, k.size - numbers[name]))
        for name, (values, rss) in found.items()
    )  # fmt: skip
    alive = {f.name for f in fits if not f.rejected}
    bounded, power, log = bool(alive & set(BOUNDED)), "power" in alive, "log" in alive
    decades = math.log10(k[-1] / k[0])
    if bounded and not (power or log):
        kind = "fixed-time"
    elif bounded:
        kind = "consistent with both"
    elif power and log:
        kind = "unbounded"
    else:
        kind = "finite-time" if power else "asymptotic"
    rejected = [f.name for f in fits if f.rejected]
    reason = (f"{k.size} times over {decades:.1f} decades above the floor, read to "
              f"{resolution:g} s; " + (f"rejected: {', '.join(rejected)}" if rejected else
                                       "no law rejected") + "; fitting: " + ", ".join(
                                           sorted(alive)))  # fmt: skip
    return Growth(kind, fits, int(k.size), reason)
